//! Culling of the renderer's objects (issue 13; the paper's section 6: "don't render what the
//! reflection cannot show"), on glossy-reflect's [`glossy_reflect::culling`]: that module holds
//! the maths (the frustum's half-spaces, the screen rectangle, the slack at the boundary) and
//! the reflector set built on it; this one only tests the scene's own boxes
//! ([`glossy_scene::Aabb`]) against it. Culling never changes an image (the tests compare images
//! with culling on and off byte for byte).

use glam::Mat4;
use glossy_reflect::WorldBounds;
use glossy_scene::Aabb;

/// A view volume that the scene's objects are tested against ([`glossy_reflect::Frustum`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Frustum(glossy_reflect::Frustum);

impl Frustum {
    /// The clip volume of `clip_from_world`.
    pub fn from_clip(clip_from_world: Mat4) -> Self {
        Self(glossy_reflect::Frustum::from_clip(clip_from_world))
    }

    /// Whether any part of `bounds` may lie inside (conservative: `true` when unsure).
    pub fn intersects(&self, bounds: &Aabb) -> bool {
        self.0.intersects(&world_bounds(bounds))
    }
}

impl From<glossy_reflect::Frustum> for Frustum {
    fn from(frustum: glossy_reflect::Frustum) -> Self {
        Self(frustum)
    }
}

/// A scene box as glossy-reflect's.
pub fn world_bounds(bounds: &Aabb) -> WorldBounds {
    WorldBounds {
        min: bounds.min,
        max: bounds.max,
    }
}
