//! The attenuation-planes debug view: each fitted plane (paper figure 7) as lines in the
//! window, where the mirrored camera sees it.
//!
//! glossy-reflect draws plane i as the surface `h = max(slope d + height, fold height)` in
//! the vertical slice along the horizontal view direction, swept across it, and renders it
//! with the mirrored camera (attenuation.wgsl). Seen from the real camera that surface lies
//! below the floor: the point at distance `d`, across offset `s` and depth `h` is
//! `origin + forward d + side s - normal h`, `origin` being the eye projected onto the floor.
//! Each plane is drawn as its outline over the fit domain's distances, with the fold as a
//! cross line, so the planes show as nested wedges in the mirror.

use glam::{Vec3, Vec4};
use glossy_optics::{PlaneFit, FOLD_HEIGHT_M};
use glossy_reflect::{CameraView, ReflectorPlane};

/// Most planes drawn; with more, every k-th is drawn so the lines stay readable.
pub const MAX_DRAWN_PLANES: usize = 32;

/// One line segment in window pixels (origin top left, y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start, pixels.
    pub a_px: [f32; 2],
    /// End, pixels.
    pub b_px: [f32; 2],
    /// Position of the plane from nearest (0) to farthest (1).
    pub depth_rank: f32,
    /// Opacity of the plane, `1 - transmittance`.
    pub opacity: f32,
}

/// The view direction projected onto the plane, normalised; looking straight down, the
/// camera's up vector stands in for it. The same rule as glossy-reflect's plane placement
/// (`horizontal_forward` in its frame.rs), so the lines sit where the planes are drawn.
fn horizontal_forward(camera: &CameraView, normal: Vec3) -> Vec3 {
    let world_from_view = camera.view_from_world.inverse();
    let project = |v: Vec3| v - normal * normal.dot(v);
    let forward = project(world_from_view.transform_vector3(Vec3::NEG_Z));
    if forward.length_squared() > 1e-8 {
        return forward.normalize();
    }
    let up = project(world_from_view.transform_vector3(Vec3::Y));
    if up.length_squared() > 1e-8 {
        return up.normalize();
    }
    normal.any_orthonormal_vector()
}

/// Clips the clip-space segment `a`-`b` to the near half-space `z >= 0` (wgpu's depth range)
/// and returns it in pixels; `None` when it lies wholly behind the near plane.
fn project_segment(a: Vec4, b: Vec4, size: [u32; 2]) -> Option<([f32; 2], [f32; 2])> {
    let (mut a, mut b) = (a, b);
    const EPS: f32 = 1e-6;
    if a.z < EPS && b.z < EPS {
        return None;
    }
    if a.z < EPS {
        a = a.lerp(b, (EPS - a.z) / (b.z - a.z));
    } else if b.z < EPS {
        b = b.lerp(a, (EPS - b.z) / (a.z - b.z));
    }
    let to_px = |p: Vec4| {
        let ndc = p / p.w;
        [
            (ndc.x * 0.5 + 0.5) * size[0] as f32,
            (0.5 - ndc.y * 0.5) * size[1] as f32,
        ]
    };
    let (pa, pb) = (to_px(a), to_px(b));
    pa.iter()
        .chain(&pb)
        .all(|v| v.is_finite())
        .then_some((pa, pb))
}

/// The segments of the planes of `fit` as seen by `camera` in an image of `size` pixels.
pub fn segments(
    fit: &PlaneFit,
    camera: &CameraView,
    plane: &ReflectorPlane,
    size: [u32; 2],
) -> Vec<Segment> {
    let normal = plane.normal.normalize_or(Vec3::Y);
    let eye = camera.eye_world();
    let height_m = plane.height_of(eye) / plane.normal.length().max(1e-12);
    let origin = eye - normal * height_m;
    let forward = horizontal_forward(camera, normal);
    let side = normal.cross(forward);
    let clip_from_world = camera.clip_from_world();
    let (d_min, d_max) = (fit.domain.d_min_m as f32, fit.domain.d_max_m as f32);
    // Wide enough to read as a plane, narrow enough that the outline stays on screen.
    let half_width_m = 0.25 * d_max;
    let count = fit.planes.len();
    let stride = count.div_ceil(MAX_DRAWN_PLANES).max(1);
    let mut out = Vec::new();
    for (i, p) in fit.planes.iter().enumerate().step_by(stride) {
        let depth = |d: f32| (p.slope as f32 * d + p.height_m as f32).max(FOLD_HEIGHT_M as f32);
        let point = |d: f32, s: f32| {
            let w = origin + forward * d + side * s - normal * depth(d);
            clip_from_world * w.extend(1.0)
        };
        // Distances along the outline: the domain's ends and the fold between them.
        let mut ds = vec![d_min];
        if p.slope.abs() > 1e-9 {
            let d_fold = ((FOLD_HEIGHT_M - p.height_m) / p.slope) as f32;
            if d_fold > d_min && d_fold < d_max {
                ds.push(d_fold);
            }
        }
        ds.push(d_max);
        let mut lines: Vec<(Vec4, Vec4)> = Vec::new();
        for s in [-half_width_m, half_width_m] {
            for pair in ds.windows(2) {
                lines.push((point(pair[0], s), point(pair[1], s)));
            }
        }
        for &d in &ds {
            lines.push((point(d, -half_width_m), point(d, half_width_m)));
        }
        let rank = if count > 1 {
            i as f32 / (count - 1) as f32
        } else {
            0.0
        };
        for (a, b) in lines {
            if let Some((a_px, b_px)) = project_segment(a, b, size) {
                out.push(Segment {
                    a_px,
                    b_px,
                    depth_rank: rank,
                    opacity: (1.0 - p.transmittance).clamp(0.0, 1.0) as f32,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glossy_optics::{fit_planes, FitDomain, OpticsParams, PlaneOrientation};

    #[test]
    fn planes_project_below_the_horizon_into_the_image() {
        let params = OpticsParams::new(1.7, 5.0, 1.5, 30.0).unwrap();
        let domain = FitDomain::new(0.5, 40.0, 20.0).unwrap();
        let fit = fit_planes(&params, 16, &domain, PlaneOrientation::Tilted).unwrap();
        let size = [256, 192];
        let camera = CameraView::look_at(
            Vec3::new(0.0, 1.7, 0.0),
            Vec3::new(0.0, 0.5, -10.0),
            60.0,
            256.0 / 192.0,
            0.05,
            500.0,
        );
        let segs = segments(&fit, &camera, &ReflectorPlane::horizontal(0.0), size);
        // Every plane gives at least its two rails and two cross lines.
        assert!(segs.len() >= 16 * 4, "{} segments", segs.len());
        // The mirrored planes lie below the floor, so where they are on screen they are below
        // the horizon (the row of a far point at eye height straight ahead).
        let far = camera.clip_from_world() * Vec4::new(0.0, 1.7, -1e4, 1.0);
        let horizon_px = (0.5 - 0.5 * far.y / far.w) * 192.0;
        let mut visible = 0;
        for s in &segs {
            let samples = (0..=10).map(|i| {
                let t = i as f32 / 10.0;
                [
                    s.a_px[0] + t * (s.b_px[0] - s.a_px[0]),
                    s.a_px[1] + t * (s.b_px[1] - s.a_px[1]),
                ]
            });
            let inside: Vec<[f32; 2]> = samples
                .filter(|[x, y]| (0.0..256.0).contains(x) && (0.0..192.0).contains(y))
                .collect();
            assert!(
                inside.iter().all(|p| p[1] >= horizon_px - 0.5),
                "{s:?} rises above the horizon at row {horizon_px}"
            );
            visible += usize::from(!inside.is_empty());
        }
        assert!(
            visible > segs.len() / 2,
            "{visible} of {} segments on screen",
            segs.len()
        );
        assert!(segs.iter().all(|s| (0.0..=1.0).contains(&s.opacity)));
    }

    #[test]
    fn segments_behind_the_eye_are_clipped() {
        let a = Vec4::new(0.0, 0.0, -1.0, 1.0);
        let b = Vec4::new(0.0, 0.0, -0.5, 1.0);
        assert_eq!(project_segment(a, b, [10, 10]), None);
        let c = Vec4::new(1.0, 1.0, 0.5, 1.0);
        let (pa, pb) = project_segment(a, c, [10, 10]).unwrap();
        assert!(pa.iter().chain(&pb).all(|v| v.is_finite()));
        assert_eq!(pb, [10.0, 0.0]);
    }
}
