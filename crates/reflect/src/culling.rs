//! Culling of whole objects against a view volume (the paper's section 6: "don't render what
//! the reflection cannot show"), shared by every client of the reflector set
//! ([`crate::ReflectorSet`]).
//!
//! A [`Frustum`] is a set of world-space half-spaces taken from a `clip_from_world` matrix
//! (wgpu's clip volume: `-w <= x, y <= w`, `0 <= z <= w`), optionally narrowed to a rectangle of
//! the screen ([`NdcRect`]) and cut by the reflector's clip plane. An object is culled only when
//! its whole bounding box lies outside one half-space: then every vertex of it is clipped away
//! and it cannot produce a fragment, so culling never changes an image. Bounds are inflated by
//! [`BOUNDS_SLACK_M`] so a vertex on a boundary, where the CPU's and the GPU's rounding could
//! disagree, is kept.

use glam::{Mat4, Vec3, Vec4};

/// Metres (and a relative part of the box's size) added on every side of a bounding box before
/// testing it, against rounding at the boundary.
pub const BOUNDS_SLACK_M: f32 = 1e-3;

/// An axis-aligned box in world space, metres (empty when any `min` exceeds its `max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldBounds {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl WorldBounds {
    /// The box that holds nothing.
    pub const EMPTY: WorldBounds = WorldBounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// Whether it holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Edge lengths in metres (zero for an empty box).
    pub fn size(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }
}

/// A rectangle of normalised device coordinates, `x` and `y` in [-1, 1], `y` up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NdcRect {
    /// Smallest x and y.
    pub min: [f32; 2],
    /// Largest x and y.
    pub max: [f32; 2],
}

impl NdcRect {
    /// The whole screen.
    pub const FULL: NdcRect = NdcRect {
        min: [-1.0, -1.0],
        max: [1.0, 1.0],
    };

    /// This rectangle grown by `margin_px` pixels of a `size` target on every side, clamped to
    /// the screen.
    pub fn expanded(self, margin_px: f32, size: [u32; 2]) -> NdcRect {
        let d = [0, 1].map(|i| 2.0 * margin_px / size[i].max(1) as f32);
        NdcRect {
            min: [0, 1].map(|i| (self.min[i] - d[i]).max(-1.0)),
            max: [0, 1].map(|i| (self.max[i] + d[i]).min(1.0)),
        }
    }

    /// Its area in NDC units (the whole screen is 4).
    pub fn area(self) -> f32 {
        (self.max[0] - self.min[0]).max(0.0) * (self.max[1] - self.min[1]).max(0.0)
    }

    /// The pixels of a `size` target that this rectangle covers, rounded outwards:
    /// `(x, y, width, height)` with y down, as [`wgpu::RenderPass::set_scissor_rect`] takes.
    /// `None` when it covers no pixel.
    pub fn scissor(self, size: [u32; 2]) -> Option<[u32; 4]> {
        let to_px = |ndc: f32, n: u32, flip: bool| {
            let t = (ndc * 0.5 + 0.5).clamp(0.0, 1.0);
            let t = if flip { 1.0 - t } else { t };
            t * n as f32
        };
        let x0 = to_px(self.min[0], size[0], false).floor() as u32;
        let x1 = (to_px(self.max[0], size[0], false).ceil() as u32).min(size[0]);
        let y0 = to_px(self.max[1], size[1], true).floor() as u32;
        let y1 = (to_px(self.min[1], size[1], true).ceil() as u32).min(size[1]);
        (x1 > x0 && y1 > y0).then(|| [x0, y0, x1 - x0, y1 - y0])
    }
}

/// World-space half-spaces `dot(plane.xyz, p) + plane.w >= 0` that a visible object meets.
#[derive(Clone, Debug, PartialEq)]
pub struct Frustum {
    planes: Vec<Vec4>,
}

impl Frustum {
    /// The clip volume of `clip_from_world`.
    pub fn from_clip(clip_from_world: Mat4) -> Self {
        Self::narrowed(clip_from_world, NdcRect::FULL)
    }

    /// The clip volume of `clip_from_world` restricted to the screen rectangle `rect`.
    pub fn narrowed(clip_from_world: Mat4, rect: NdcRect) -> Self {
        let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|i| clip_from_world.row(i));
        let planes = vec![
            r0 - r3 * rect.min[0], // x >= min.x * w
            r3 * rect.max[0] - r0, // x <= max.x * w
            r1 - r3 * rect.min[1], // y >= min.y * w
            r3 * rect.max[1] - r1, // y <= max.y * w
            r2,                    // z >= 0 (the near plane; the reflector's when oblique)
            r3 - r2,               // z <= w (far)
        ];
        Self { planes }
    }

    /// This frustum cut by the world-space plane `plane` (`dot(plane.xyz, p) + plane.w >= 0`
    /// kept), as the mirrored pass's clip distance cuts below the reflector.
    pub fn with_plane(mut self, plane: Vec4) -> Self {
        self.planes.push(plane);
        self
    }

    /// Whether any part of `bounds` may lie inside (conservative: `true` when unsure).
    pub fn intersects(&self, bounds: &WorldBounds) -> bool {
        if bounds.is_empty() {
            return false;
        }
        let slack = Vec3::splat(BOUNDS_SLACK_M) + bounds.size() * 1e-4;
        let (min, max) = (bounds.min - slack, bounds.max + slack);
        self.planes.iter().all(|plane| {
            // The corner farthest along the plane's normal: if even it is outside, all are.
            let n = plane.truncate();
            let p = Vec3::select(n.cmpge(Vec3::ZERO), max, min);
            n.dot(p) + plane.w >= 0.0
        })
    }
}

/// The screen rectangle that `bounds` covers through `clip_from_world` (conservative: the
/// rectangle of its corners and of its edges' crossings of the near plane), or `None` when it
/// lies wholly outside the clip volume.
pub fn screen_rect(bounds: &WorldBounds, clip_from_world: Mat4) -> Option<NdcRect> {
    if !Frustum::from_clip(clip_from_world).intersects(bounds) {
        return None;
    }
    let corners: Vec<Vec4> = (0..8)
        .map(|i| {
            let pick = |bit: u32, lo: f32, hi: f32| if i & bit == 0 { lo } else { hi };
            let p = Vec3::new(
                pick(1, bounds.min.x, bounds.max.x),
                pick(2, bounds.min.y, bounds.max.y),
                pick(4, bounds.min.z, bounds.max.z),
            );
            clip_from_world * p.extend(1.0)
        })
        .collect();
    // Points in front of the near plane (z >= 0): the corners there, and where an edge (corners
    // differing in one bit) crosses it.
    let mut front: Vec<Vec4> = corners.iter().copied().filter(|c| c.z >= 0.0).collect();
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            let j = i | bit;
            if j == i {
                continue;
            }
            let (a, b) = (corners[i], corners[j]);
            if (a.z >= 0.0) != (b.z >= 0.0) {
                front.push(a.lerp(b, a.z / (a.z - b.z)));
            }
        }
    }
    let mut rect = NdcRect {
        min: [f32::INFINITY; 2],
        max: [f32::NEG_INFINITY; 2],
    };
    for c in &front {
        if c.w <= 1e-6 {
            // On the near plane at the eye (w = 0 with z = 0 only for a degenerate projection):
            // no finite position, so the box may cover anything.
            return Some(NdcRect::FULL);
        }
        for (axis, v) in [c.x / c.w, c.y / c.w].into_iter().enumerate() {
            rect.min[axis] = rect.min[axis].min(v);
            rect.max[axis] = rect.max[axis].max(v);
        }
    }
    let rect = NdcRect {
        min: rect.min.map(|v| v.max(-1.0)),
        max: rect.max.map(|v| v.min(1.0)),
    };
    (rect.min[0] <= rect.max[0] && rect.min[1] <= rect.max[1]).then_some(rect)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CameraView;

    fn camera() -> Mat4 {
        CameraView::look_at(
            Vec3::new(0.0, 1.0, 5.0),
            Vec3::ZERO,
            60.0,
            4.0 / 3.0,
            0.1,
            100.0,
        )
        .clip_from_world()
    }

    fn cube(center: Vec3, half: f32) -> WorldBounds {
        WorldBounds {
            min: center - half,
            max: center + half,
        }
    }

    #[test]
    fn boxes_in_front_are_kept_and_boxes_behind_or_aside_are_culled() {
        let frustum = Frustum::from_clip(camera());
        assert!(frustum.intersects(&cube(Vec3::ZERO, 0.5)));
        assert!(
            !frustum.intersects(&cube(Vec3::new(0.0, 1.0, 10.0), 0.5)),
            "behind"
        );
        assert!(
            !frustum.intersects(&cube(Vec3::new(40.0, 0.0, 0.0), 0.5)),
            "right"
        );
        assert!(
            !frustum.intersects(&cube(Vec3::new(0.0, 0.0, -200.0), 0.5)),
            "far"
        );
        assert!(!frustum.intersects(&WorldBounds::EMPTY));
        // A box around the eye is kept: part of it is in front.
        assert!(frustum.intersects(&cube(Vec3::new(0.0, 1.0, 5.0), 1.0)));
    }

    #[test]
    fn a_narrowed_frustum_culls_what_projects_outside_its_rectangle() {
        let clip = camera();
        let left_half = NdcRect {
            min: [-1.0, -1.0],
            max: [0.0, 1.0],
        };
        let frustum = Frustum::narrowed(clip, left_half);
        assert!(frustum.intersects(&cube(Vec3::new(-1.0, 0.0, 0.0), 0.2)));
        assert!(!frustum.intersects(&cube(Vec3::new(1.0, 0.0, 0.0), 0.2)));
        let below = frustum.with_plane(Vec4::new(0.0, -1.0, 0.0, 0.0)); // keeps y <= 0
        assert!(!below.intersects(&cube(Vec3::new(-1.0, 1.0, 0.0), 0.2)));
    }

    #[test]
    fn screen_rect_contains_every_projected_corner_and_clips_at_the_near_plane() {
        let clip = camera();
        let b = cube(Vec3::new(0.5, 0.0, 0.0), 0.5);
        let rect = screen_rect(&b, clip).expect("visible");
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let ndc = clip.project_point3(p);
            assert!(ndc.x >= rect.min[0] - 1e-5 && ndc.x <= rect.max[0] + 1e-5);
            assert!(ndc.y >= rect.min[1] - 1e-5 && ndc.y <= rect.max[1] + 1e-5);
        }
        assert!(rect.min[0] > -0.2 && rect.max[0] < 1.0, "{rect:?}");
        // A floor reaching behind the eye covers the bottom of the screen, not all of it.
        let floor = WorldBounds {
            min: Vec3::new(-3.0, 0.0, -20.0),
            max: Vec3::new(3.0, 0.0, 20.0),
        };
        let rect = screen_rect(&floor, clip).expect("visible");
        assert_eq!(rect.min[1], -1.0);
        assert!(rect.max[1] < 0.5, "{rect:?}");
        assert!(screen_rect(&cube(Vec3::new(0.0, 1.0, 10.0), 0.5), clip).is_none());
    }

    #[test]
    fn scissor_rounds_outwards_with_y_down() {
        let rect = NdcRect {
            min: [-1.0, 0.0],
            max: [0.01, 1.0],
        };
        assert_eq!(rect.scissor([100, 50]), Some([0, 0, 51, 25]));
        assert_eq!(NdcRect::FULL.scissor([7, 5]), Some([0, 0, 7, 5]));
        let grown = rect.expanded(2.0, [100, 50]);
        assert_eq!(grown.scissor([100, 50]), Some([0, 0, 53, 27]));
    }
}
