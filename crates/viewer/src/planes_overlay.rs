//! The attenuation-planes debug view: each fitted plane (paper figure 7) as lines in the
//! window, where the mirrored camera sees it.
//!
//! glossy-reflect draws plane i as the surface `h = max(slope d + height, fold height)` in
//! the vertical slice along the horizontal view direction, swept across it, and renders it
//! with the mirrored camera (attenuation.wgsl), placed as its
//! [`AttenuationPlacement`](glossy_reflect::AttenuationPlacement) says. Seen from the real
//! camera that surface lies below the floor: the point at distance `d`, across offset `s` and
//! depth `h` is `origin + forward d + side s - normal h`.
//! Each plane is drawn as its outline over the fit domain's distances, with the fold as a
//! cross line, so the planes show as nested wedges in the mirror.

use glam::Vec4;
use glossy_optics::PlaneFit;
use glossy_reflect::{AttenuationPlacement, CameraView};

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

/// The segments of the planes of `fit`, placed at `at`, as seen by `camera` in an image of
/// `size` pixels.
pub fn segments(
    fit: &PlaneFit,
    at: &AttenuationPlacement,
    camera: &CameraView,
    size: [u32; 2],
) -> Vec<Segment> {
    let clip_from_world = camera.clip_from_world();
    let fold_m = f64::from(at.fold_height_m);
    let (d_min, d_max) = (fit.domain.d_min_m as f32, fit.domain.d_max_m as f32);
    // Wide enough to read as a plane, narrow enough that the outline stays on screen.
    let half_width_m = (0.25 * d_max).min(at.extent_m);
    let count = fit.planes.len();
    let stride = count.div_ceil(MAX_DRAWN_PLANES).max(1);
    let mut out = Vec::new();
    for (i, p) in fit.planes.iter().enumerate().step_by(stride) {
        let depth = |d: f32| (p.slope as f32 * d + p.height_m as f32).max(at.fold_height_m);
        let point = |d: f32, s: f32| {
            let w = at.origin_world + at.forward_world * d + at.side_world * s
                - at.normal_world * depth(d);
            clip_from_world * w.extend(1.0)
        };
        // Distances along the outline: the domain's ends and the fold between them.
        let mut ds = vec![d_min];
        if p.slope.abs() > 1e-9 {
            let d_fold = ((fold_m - p.height_m) / p.slope) as f32;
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
    use glam::Vec3;
    use glossy_optics::{fit_planes, FitDomain, OpticsParams, PlaneOrientation, FOLD_HEIGHT_M};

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
        // glossy-reflect's placement for this camera over the floor y = 0.
        let at = AttenuationPlacement {
            origin_world: Vec3::ZERO,
            forward_world: Vec3::NEG_Z,
            side_world: Vec3::Y.cross(Vec3::NEG_Z),
            normal_world: Vec3::Y,
            fold_height_m: FOLD_HEIGHT_M as f32,
            extent_m: 1000.0,
        };
        let segs = segments(&fit, &at, &camera, size);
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
