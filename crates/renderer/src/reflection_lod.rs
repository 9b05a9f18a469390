//! Which level of detail each object takes in a mirrored pass ([`glossy_scene::lod`] builds
//! the chains; [`crate::GpuScene::with_lod`] uploads them).
//!
//! A level's geometric error `e` (metres) shows in the reflection buffer as `e f / D` texels
//! for an object at distance `D` from the mirrored eye, `f` the buffer's focal length in
//! texels (`P[1][1] H / 2`, `H` its height; an orthographic camera: `e f`, `f` in texels per
//! metre). An object takes the coarsest level whose error stays within
//! [`LOD_TOLERANCE_TEXELS`] there, plus the blur its reflection already has:
//!
//! - the paper model's 4x4 blur spreads every texel over about two texels each way, so half
//!   of that, [`PAPER_BLUR_TOLERANCE_TEXELS`], is added where the blur is on;
//! - a GGX lobe of roughness `a` spreads a point at height `h` above the plane over a radius
//!   of about `a h` metres at the object (the lobe's median deviation `2 atan(a)`, halved for
//!   the across direction; docs/ggx.md), so a quarter of it at the object's lowest point,
//!   [`GGX_BLUR_SHARE`]` a h_min`, is added in metres.
//!
//! Allowed error: `tolerance f^-1 D + share a h_min`. It grows with distance, roughness and a
//! smaller buffer (a smaller `f`), so a farther object, a rougher floor or a smaller reflection
//! never takes a finer level. The paper model's height fade is not used (it would allow more).
//! The main pass always draws level 0: the main image never changes.

use glam::Vec3;
use glossy_reflect::{ReflectedView, ReflectionModel, ReflectorPlane};
use glossy_scene::Aabb;

/// Error, in texels of the reflection buffer, that a level may show on its own.
pub const LOD_TOLERANCE_TEXELS: f32 = 0.5;
/// Texels the paper model's 4x4 blur adds to [`LOD_TOLERANCE_TEXELS`].
pub const PAPER_BLUR_TOLERANCE_TEXELS: f32 = 1.0;
/// Share of a GGX lobe's blur radius (`a h` metres at height `h`) a level's error may take.
pub const GGX_BLUR_SHARE: f32 = 0.25;

/// Which levels the mirrored passes draw (`--reflection-lod auto|off|D`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReflectionLod {
    /// Level 0 everywhere: the images are those without chains.
    Off,
    /// Each object's level from the error it would show ([module docs](self)).
    #[default]
    Auto,
    /// Level `k` of every chain (its last where shorter); 0 is [`ReflectionLod::Off`].
    Level(usize),
}

/// What one mirrored pass chooses levels by: built from its view, buffer and settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirroredLod {
    /// The policy.
    pub policy: ReflectionLod,
    /// The mirrored eye in world space (objects are drawn unmirrored through the mirrored
    /// camera, so distances are taken from here).
    pub mirrored_eye_world: Vec3,
    /// The buffer's focal length in texels (perspective) or texels per metre (orthographic).
    pub focal_texels: f32,
    /// Whether the camera is orthographic (no distance in the projected error).
    pub orthographic: bool,
    /// Error allowed in texels: [`LOD_TOLERANCE_TEXELS`] plus the paper model's blur.
    pub tolerance_texels: f32,
    /// Error allowed in metres per metre of height above the plane (GGX's blur).
    pub blur_m_per_m: f32,
    /// The reflector's plane (heights are measured from it).
    pub plane: ReflectorPlane,
}

impl MirroredLod {
    /// The inputs of a mirrored pass through `view` into a buffer of `reflection_size`
    /// texels, with the reflector's own `model` (its blur: the paper's 4x4 blur, or its GGX
    /// alpha).
    pub fn new(
        policy: ReflectionLod,
        view: &ReflectedView,
        reflection_size: [u32; 2],
        model: &ReflectionModel,
        plane: ReflectorPlane,
    ) -> Self {
        let projection = view.clip_from_view;
        let (tolerance_texels, blur_m_per_m) = match model {
            ReflectionModel::Paper(paper) if paper.blur => {
                (LOD_TOLERANCE_TEXELS + PAPER_BLUR_TOLERANCE_TEXELS, 0.0)
            }
            ReflectionModel::Paper(_) => (LOD_TOLERANCE_TEXELS, 0.0),
            ReflectionModel::Ggx(ggx) => {
                (LOD_TOLERANCE_TEXELS, GGX_BLUR_SHARE * ggx.alpha.max(0.0))
            }
        };
        Self {
            policy,
            mirrored_eye_world: view.reflected_from_world.transform_point3(view.eye_world),
            focal_texels: projection.y_axis.y.abs() * reflection_size[1] as f32 * 0.5,
            // A perspective projection puts -z into w; an orthographic one keeps w = 1.
            orthographic: projection.w_axis.w != 0.0,
            tolerance_texels,
            blur_m_per_m,
            plane,
        }
    }

    /// The error in metres an object within `bounds` may show.
    pub fn allowed_error_m(&self, bounds: &Aabb) -> f32 {
        // A focal length of 0 or NaN (a degenerate projection) allows no error.
        if bounds.is_empty() || self.focal_texels.is_nan() || self.focal_texels <= 0.0 {
            return 0.0;
        }
        let nearest = self.mirrored_eye_world.clamp(bounds.min, bounds.max);
        let distance_m = nearest.distance(self.mirrored_eye_world);
        let per_texel_m = if self.orthographic {
            1.0 / self.focal_texels
        } else {
            distance_m / self.focal_texels
        };
        let lowest_m = corners(bounds)
            .map(|c| self.plane.height_of(c))
            .into_iter()
            .fold(f32::INFINITY, f32::min)
            .max(0.0);
        let allowed = self.tolerance_texels * per_texel_m + self.blur_m_per_m * lowest_m;
        if allowed.is_finite() {
            allowed
        } else {
            0.0
        }
    }

    /// The level an object within `bounds` takes, of a chain whose levels 1, 2, ... have
    /// the errors `errors_m` (level 0 has none).
    pub fn level(&self, bounds: &Aabb, errors_m: impl Iterator<Item = f32>) -> usize {
        match self.policy {
            ReflectionLod::Off => 0,
            ReflectionLod::Level(k) => k.min(errors_m.count()),
            ReflectionLod::Auto => {
                let allowed_m = self.allowed_error_m(bounds);
                // The coarsest level within the allowance (errors grow along a chain).
                let mut chosen = 0;
                for (k, error_m) in errors_m.enumerate() {
                    if error_m <= allowed_m {
                        chosen = k + 1;
                    }
                }
                chosen
            }
        }
    }
}

/// The eight corners of a box.
fn corners(b: &Aabb) -> [Vec3; 8] {
    let (lo, hi) = (b.min, b.max);
    [0, 1, 2, 3, 4, 5, 6, 7].map(|k| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ERRORS_M: [f32; 5] = [0.001, 0.004, 0.016, 0.064, 0.25];

    fn lod(focal_texels: f32, blur_m_per_m: f32) -> MirroredLod {
        MirroredLod {
            policy: ReflectionLod::Auto,
            mirrored_eye_world: Vec3::new(0.0, -1.65, 0.0),
            focal_texels,
            orthographic: false,
            tolerance_texels: LOD_TOLERANCE_TEXELS,
            blur_m_per_m,
            plane: ReflectorPlane {
                normal: Vec3::Y,
                offset: 0.0,
            },
        }
    }

    fn object(distance_m: f32, height_m: f32) -> Aabb {
        let c = Vec3::new(0.0, height_m, -distance_m);
        Aabb {
            min: c - Vec3::splat(0.25).with_y(0.0),
            max: c + Vec3::splat(0.25),
        }
    }

    fn level(lod: &MirroredLod, bounds: &Aabb) -> usize {
        lod.level(bounds, ERRORS_M.iter().copied())
    }

    #[test]
    fn farther_rougher_or_smaller_never_picks_a_finer_level() {
        let distances = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0];
        let roughnesses = [0.0, 0.01, 0.05, 0.1, 0.2, 0.5, 1.0];
        let heights = [0.0, 0.5, 2.0];
        let focals = [1200.0, 600.0, 300.0, 150.0, 75.0];
        let mut levels_seen = std::collections::BTreeSet::new();
        for &height in &heights {
            for &focal in &focals {
                for &a in &roughnesses {
                    let mut last = 0;
                    for &d in &distances {
                        let k = level(&lod(focal, GGX_BLUR_SHARE * a), &object(d, height));
                        assert!(k >= last, "farther: {k} < {last} at {d} m");
                        last = k;
                        levels_seen.insert(k);
                    }
                }
                for &d in &distances {
                    let mut last = 0;
                    for &a in &roughnesses {
                        let k = level(&lod(focal, GGX_BLUR_SHARE * a), &object(d, height));
                        assert!(k >= last, "rougher: {k} < {last} at a = {a}");
                        last = k;
                    }
                }
            }
            for &d in &distances {
                for &a in &roughnesses {
                    let mut last = 0;
                    for &focal in &focals {
                        let k = level(&lod(focal, GGX_BLUR_SHARE * a), &object(d, height));
                        assert!(k >= last, "smaller buffer: {k} < {last} at f = {focal}");
                        last = k;
                    }
                }
            }
        }
        // The sweep is not trivially constant: it reaches every level.
        assert_eq!(levels_seen.len(), ERRORS_M.len() + 1, "{levels_seen:?}");
    }

    #[test]
    fn the_error_shown_stays_within_the_tolerance() {
        let lod = lod(300.0, 0.0);
        for d in [1.0, 3.0, 10.0, 40.0] {
            let bounds = object(d, 0.0);
            let k = level(&lod, &bounds);
            let distance = lod.mirrored_eye_world.clamp(bounds.min, bounds.max);
            let distance_m = distance.distance(lod.mirrored_eye_world);
            if k > 0 {
                let shown = ERRORS_M[k - 1] * lod.focal_texels / distance_m;
                assert!(
                    shown <= LOD_TOLERANCE_TEXELS + 1e-6,
                    "{shown} texels at {d} m"
                );
            }
            if k < ERRORS_M.len() {
                let next = ERRORS_M[k] * lod.focal_texels / distance_m;
                assert!(
                    next > LOD_TOLERANCE_TEXELS,
                    "level {} would do at {d} m",
                    k + 1
                );
            }
        }
    }

    #[test]
    fn off_and_fixed_levels() {
        let mut lod = lod(300.0, 0.0);
        lod.policy = ReflectionLod::Off;
        assert_eq!(level(&lod, &object(100.0, 0.0)), 0);
        lod.policy = ReflectionLod::Level(2);
        assert_eq!(level(&lod, &object(0.1, 0.0)), 2);
        lod.policy = ReflectionLod::Level(9);
        assert_eq!(level(&lod, &object(0.1, 0.0)), ERRORS_M.len());
        // An eye inside the object's bounds: distance 0, level 0.
        lod.policy = ReflectionLod::Auto;
        let around = Aabb {
            min: Vec3::splat(-10.0),
            max: Vec3::splat(10.0),
        };
        assert_eq!(level(&lod, &around), 0);
        assert_eq!(level(&lod, &Aabb::EMPTY), 0);
    }
}
