//! Attenuation planes (paper figures 7, 13, 14): fitting straight lines in the view slice to the
//! iso-contours of `A(d, h)`, and evaluating what the GPU does with them.
//!
//! In the slice a plane is the line `h = slope d + height_m`, `h` being the depth of a mirror image
//! below the floor; in 3D it is swept along the horizontal axis perpendicular to the view direction.
//! Every plane surface an eye ray crosses on its way to a reflected point multiplies the reflection by the
//! plane's transmittance, so the product over crossed planes approximates `A`. Rendering them back to
//! front with black colour and alpha `1 - transmittance` is order independent, because the per-plane
//! factors multiply and multiplication commutes.

use crate::attenuation::{attenuation, attenuation_with_tan, OpticsParams};
use crate::error::OpticsError;
use crate::geometry::MIN_DISTANCE_M;

/// Largest accepted plane count.
pub const MAX_PLANES: u32 = 1024;

/// Depth below the reflector onto which a plane is folded where its line would rise above the floor.
///
/// Just below rather than on the floor so that floor-contact geometry (h = 0) is never z-fighting with it.
pub const FOLD_HEIGHT_M: f64 = 1e-3;

/// Distance samples per contour; 64 resolves the fast change near the eye with geometric spacing.
const CONTOUR_SAMPLES: usize = 64;
/// Height samples per distance sample used to invert `A(d, .)` by interpolation.
const HEIGHT_SAMPLES: usize = 256;
/// Side of the regular grid used by [`fit_error`].
pub const ERROR_GRID: usize = 200;

/// Region of the view slice the planes are fitted over.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitDomain {
    /// Nearest horizontal distance from the eye, metres.
    pub d_min_m: f64,
    /// Farthest horizontal distance from the eye, metres.
    pub d_max_m: f64,
    /// Greatest object height above the floor, metres (heights start at 0).
    pub h_max_m: f64,
}

impl FitDomain {
    /// Validated domain.
    pub fn new(d_min_m: f64, d_max_m: f64, h_max_m: f64) -> Result<Self, OpticsError> {
        let dom = Self {
            d_min_m,
            d_max_m,
            h_max_m,
        };
        dom.validate()?;
        Ok(dom)
    }

    /// Checks `0 < d_min_m < d_max_m`, `h_max_m > 0`, all finite.
    pub fn validate(&self) -> Result<(), OpticsError> {
        let err = |reason| OpticsError::InvalidDomain {
            d_min_m: self.d_min_m,
            d_max_m: self.d_max_m,
            h_max_m: self.h_max_m,
            reason,
        };
        if !(self.d_min_m.is_finite() && self.d_max_m.is_finite() && self.h_max_m.is_finite()) {
            return Err(err("bounds must be finite"));
        }
        if self.d_min_m <= 0.0 {
            return Err(err("d_min_m must be > 0"));
        }
        if self.d_max_m <= self.d_min_m {
            return Err(err("d_max_m must be > d_min_m"));
        }
        if self.h_max_m <= 0.0 {
            return Err(err("h_max_m must be > 0"));
        }
        Ok(())
    }
}

impl Default for FitDomain {
    /// `d` in 0.5..60 m, `h` in 0..15 m: the extent of the cathedral test scene (the floor is seen from
    /// half a metre in front of the feet to the far wall, and the vaults are about 15 m high).
    fn default() -> Self {
        Self {
            d_min_m: 0.5,
            d_max_m: 60.0,
            h_max_m: 15.0,
        }
    }
}

/// Orientation of the attenuation planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlaneOrientation {
    /// Figure 14: tilted least-squares lines; captures Fresnel and blur fade together.
    Tilted,
    /// Figure 13: parallel to the floor (slope forced 0); the fade depends on height alone.
    Parallel,
}

/// One attenuation plane in the view slice: the line `h = slope d + height_m`.
///
/// `h` is the height above the floor of the un-mirrored point, equivalently the depth below the floor of
/// its mirror image. Rendered as the surface `h = max(slope d + height_m, FOLD_HEIGHT_M)`: where the line
/// would rise above the reflector it is folded onto (just below) it, because the part between eye and
/// floor must still attenuate every ray through it, and an oblique near plane would clip it away.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttenuationPlane {
    /// Depth gained per metre of horizontal distance (dimensionless).
    pub slope: f64,
    /// Depth of the line at `d = 0`, metres (may be negative: the line then starts above the floor).
    pub height_m: f64,
    /// Fraction of the reflection that survives crossing this plane, in (0, 1].
    pub transmittance: f64,
}

impl AttenuationPlane {
    /// Depth of the rendered (folded) surface at horizontal distance `d_m`.
    pub fn surface_height_m(&self, d_m: f64) -> f64 {
        (self.slope * d_m + self.height_m).max(FOLD_HEIGHT_M)
    }

    /// How often the eye ray from `(0, -e)` to `(d_m, h_m)` crosses this plane's folded surface (0, 1 or 2).
    ///
    /// Along the segment the signed gap `ray depth - surface depth` is an affine function minus a convex
    /// one, hence concave, and negative at the eye; so it has one zero if it is positive at the end, and
    /// two if it is positive only at the fold's kink.
    pub fn crossings(&self, d_m: f64, h_m: f64, eye_height_m: f64) -> u32 {
        let d_m = d_m.max(MIN_DISTANCE_M);
        if h_m > self.surface_height_m(d_m) {
            return 1;
        }
        let md = self.slope * d_m;
        if md == 0.0 {
            return 0;
        }
        let t_kink = (FOLD_HEIGHT_M - self.height_m) / md;
        if t_kink > 0.0 && t_kink < 1.0 {
            let ray_depth_m = -eye_height_m + t_kink * (h_m + eye_height_m);
            if ray_depth_m > FOLD_HEIGHT_M {
                return 2;
            }
        }
        0
    }
}

/// The fitted plane set and the values it was fitted for.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneFit {
    /// Ordered from the nearest to the eye (lowest/first crossed) to the farthest.
    pub planes: Vec<AttenuationPlane>,
    /// Reflection gain applied to every reflected point before any plane is crossed (the value of the
    /// first bin).
    pub base_gain: f64,
    /// Parameters the planes were fitted for.
    pub params: OpticsParams,
    /// Domain the planes were fitted over.
    pub domain: FitDomain,
    /// Orientation of the planes.
    pub orientation: PlaneOrientation,
}

impl PlaneFit {
    /// What the GPU computes for a reflected point at `(d_m, h_m)`: `base_gain` times the product of the
    /// transmittances of every plane surface the eye ray crosses before reaching the point.
    ///
    /// The eye ray in the slice is the segment from `(0, -e)` to `(d, h)`; each folded surface is
    /// unbounded in `d`. A straight line can be crossed at most once, a folded one twice; every crossing
    /// counts, because rasterisation draws both fragments.
    pub fn evaluate(&self, d_m: f64, h_m: f64) -> f64 {
        let e = self.params.eye_height_m;
        let mut gain = self.base_gain;
        for plane in &self.planes {
            match plane.crossings(d_m, h_m, e) {
                0 => {}
                1 => gain *= plane.transmittance,
                _ => gain *= plane.transmittance * plane.transmittance,
            }
        }
        gain
    }
}

impl PlaneFit {
    /// The same planes for an eye `eye_height_m` above the floor, without refitting.
    ///
    /// `A` is scale invariant: the Fresnel cosine `(e + h) / hypot(d, e + h)` and the blur
    /// `r / d = h / (e + h) hypot(d, e + h) tan(alpha) / d` depend on `d / e` and `h / e` only,
    /// so `A(s d, s h; s e) = A(d, h; e)`, and [`fit_planes`] is scale covariant (its samples,
    /// weights and pinned floor points all scale with the domain). Scaling the heights by
    /// `s = eye_height_m / params.eye_height_m` (slopes and transmittances unchanged) therefore
    /// gives the fit that [`fit_planes`] would make for the new eye over the domain scaled by `s`,
    /// which is the returned `domain`: exactly the same function of `(d / e, h / e)`. Only
    /// [`FOLD_HEIGHT_M`], an absolute millimetre, does not scale. Over the original metre
    /// domain the scaled fit is only as good as that domain is covered by the scaled one:
    /// [`EYE_HEIGHT_REFIT_RATIO`] bounds how far engines let it go.
    ///
    /// Returns `self` unchanged for a non-finite or non-positive height.
    pub fn scaled_to_eye_height(&self, eye_height_m: f64) -> PlaneFit {
        if !(eye_height_m.is_finite() && eye_height_m > 0.0) {
            return self.clone();
        }
        let s = eye_height_m / self.params.eye_height_m;
        PlaneFit {
            planes: self
                .planes
                .iter()
                .map(|p| AttenuationPlane {
                    height_m: p.height_m * s,
                    ..*p
                })
                .collect(),
            base_gain: self.base_gain,
            params: OpticsParams {
                eye_height_m,
                ..self.params
            },
            domain: FitDomain {
                d_min_m: self.domain.d_min_m * s,
                d_max_m: self.domain.d_max_m * s,
                h_max_m: self.domain.h_max_m * s,
            },
            orientation: self.orientation,
        }
    }
}

/// How far, as a ratio either way, the eye may move from the height a fit was made for before
/// an engine refits rather than scaling it ([`PlaneFit::scaled_to_eye_height`]).
///
/// The scaled fit covers the fitted metre domain scaled by the ratio, so the scene's far and
/// high points drift out of it (the eye moves down) or the planes spread over more than the
/// scene (the eye moves up). Within 1.25 either way the error against the exact `A` over the
/// original domain stays within 0.025 of a direct fit's at that height (max; measured 0.020)
/// and 0.008 (rms; measured 0.0066), for 16 to 256 tilted or parallel planes, next to the fits'
/// own max errors of 0.08 to 0.49; at twice or half the height it does not
/// (`scaled_fit_stays_close_within_the_refit_ratio`). A camera moving from 1.65 m to 5 m
/// refits 5 times instead of every frame.
pub const EYE_HEIGHT_REFIT_RATIO: f64 = 1.25;

/// Error of a plane fit against the exact attenuation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitError {
    /// Root-mean-square of `evaluate - attenuation` over the grid.
    pub rms: f64,
    /// Largest absolute `evaluate - attenuation` over the grid.
    pub max: f64,
}

/// Error of the plane approximation against the exact `A` over a regular
/// [`ERROR_GRID`] x [`ERROR_GRID`] (200 x 200) grid of the domain.
///
/// Samples sit at cell centres of `[d_min, d_max] x [0, h_max]`: the row `h = 0` is excluded because the
/// folded surface lies `FOLD_HEIGHT_M` below the floor, so floor-contact points (`h < 1 mm`) see no plane
/// at all — a 1 mm band that no pixel resolves but that would dominate the maximum.
pub fn fit_error(fit: &PlaneFit) -> FitError {
    let dom = &fit.domain;
    let n = ERROR_GRID;
    let step_d = (dom.d_max_m - dom.d_min_m) / n as f64;
    let step_h = dom.h_max_m / n as f64;
    let mut sum_sq = 0.0;
    let mut max: f64 = 0.0;
    for i in 0..n {
        let d = dom.d_min_m + (i as f64 + 0.5) * step_d;
        for j in 0..n {
            let h = (j as f64 + 0.5) * step_h;
            let err = (fit.evaluate(d, h) - attenuation(&fit.params, d, h)).abs();
            sum_sq += err * err;
            max = max.max(err);
        }
    }
    FitError {
        rms: (sum_sq / (n * n) as f64).sqrt(),
        max,
    }
}

/// Weighted least-squares sums for one line `h = m d + c`.
#[derive(Clone, Copy, Default)]
struct LineSums {
    samples: u32,
    w: f64,
    wd: f64,
    wh: f64,
    wdd: f64,
    wdh: f64,
}

impl LineSums {
    fn add(&mut self, w: f64, d: f64, h: f64) {
        self.samples += 1;
        self.w += w;
        self.wd += w * d;
        self.wh += w * h;
        self.wdd += w * d * d;
        self.wdh += w * d * h;
    }

    /// Solves for `(slope, intercept)`; `None` when empty or degenerate (all samples at one `d`).
    fn solve(&self, orientation: PlaneOrientation) -> Option<(f64, f64)> {
        if self.w <= 0.0 {
            return None;
        }
        match orientation {
            PlaneOrientation::Parallel => Some((0.0, self.wh / self.w)),
            PlaneOrientation::Tilted => {
                let det = self.w * self.wdd - self.wd * self.wd;
                if det.abs() <= 1e-12 * self.w * self.wdd {
                    return None;
                }
                let m = (self.w * self.wdh - self.wd * self.wh) / det;
                let c = (self.wh - m * self.wd) / self.w;
                Some((m, c))
            }
        }
    }
}

/// Fits `count` attenuation planes to the iso-contours of `A` over `domain`.
///
/// `[A_min, A_max]` over the domain is split into `count + 1` equal bins; the contour levels are the
/// inner bin boundaries and each bin is represented by its midpoint `v_j` (`v_0` the highest), so
/// `base_gain = v_0` and plane `i` has transmittance `v_i / v_{i-1}`. Each contour is sampled at 64
/// geometrically spaced distances (they bend fastest near the eye) by inverting a tabulated `A(d_j, .)`,
/// and a line is fitted by least squares to the samples where the contour lies inside the domain,
/// weighted by the distance each sample stands for (so the fit is uniform in `d`, like [`fit_error`]) and,
/// for tilted planes, by `|dA/dh|` at the sample (so it minimises the error in `A`, not in depth).
/// A tilted line whose contour meets the floor inside the domain is pinned to that floor point, so that
/// it is folded onto the floor exactly where `A(d, 0)` is below its level.
///
/// Errors: invalid parameters or domain, or `count` outside `1..=MAX_PLANES`.
pub fn fit_planes(
    p: &OpticsParams,
    count: u32,
    domain: &FitDomain,
    orientation: PlaneOrientation,
) -> Result<PlaneFit, OpticsError> {
    p.validate()?;
    domain.validate()?;
    if count == 0 || count > MAX_PLANES {
        return Err(OpticsError::InvalidPlaneCount {
            count,
            max: MAX_PLANES,
        });
    }
    let n = count as usize;
    let tan_alpha = p.alpha_rad().tan();

    let ratio = domain.d_max_m / domain.d_min_m;
    let d_samples: Vec<f64> = (0..CONTOUR_SAMPLES)
        .map(|j| domain.d_min_m * ratio.powf(j as f64 / (CONTOUR_SAMPLES - 1) as f64))
        .collect();
    // Weight = length of the d interval a sample stands for (midpoint rule), i.e. uniform in d.
    let weights: Vec<f64> = (0..CONTOUR_SAMPLES)
        .map(|j| {
            let lo = if j == 0 {
                d_samples[0]
            } else {
                0.5 * (d_samples[j - 1] + d_samples[j])
            };
            let hi = if j + 1 == CONTOUR_SAMPLES {
                d_samples[j]
            } else {
                0.5 * (d_samples[j] + d_samples[j + 1])
            };
            hi - lo
        })
        .collect();
    let h_step = domain.h_max_m / (HEIGHT_SAMPLES - 1) as f64;

    let mut table = vec![0.0; CONTOUR_SAMPLES * HEIGHT_SAMPLES];
    let (mut a_min, mut a_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for (j, &d) in d_samples.iter().enumerate() {
        let row = &mut table[j * HEIGHT_SAMPLES..(j + 1) * HEIGHT_SAMPLES];
        for (k, a) in row.iter_mut().enumerate() {
            *a = attenuation_with_tan(p, d, k as f64 * h_step, tan_alpha);
            a_min = a_min.min(*a);
            a_max = a_max.max(*a);
        }
    }

    let bin_width = (a_max - a_min) / (n + 1) as f64;
    let level = |i: usize| a_max - i as f64 * bin_width;
    let value = |j: usize| a_max - (j as f64 + 0.5) * bin_width;

    let mut inside = vec![LineSums::default(); n];
    let mut clamped = vec![LineSums::default(); n];
    for (j, &d) in d_samples.iter().enumerate() {
        let row = &table[j * HEIGHT_SAMPLES..(j + 1) * HEIGHT_SAMPLES];
        let w = weights[j];
        // Levels descend with i and A descends with h, so the crossing index only moves forward.
        let mut k = 0;
        for i in 0..n {
            let lv = level(i + 1);
            if row[0] < lv {
                clamped[i].add(w, d, 0.0);
                continue;
            }
            if row[HEIGHT_SAMPLES - 1] > lv {
                clamped[i].add(w, d, domain.h_max_m);
                continue;
            }
            while k + 1 < HEIGHT_SAMPLES && row[k + 1] >= lv {
                k += 1;
            }
            let h = if k + 1 < HEIGHT_SAMPLES {
                let (a0, a1) = (row[k], row[k + 1]);
                let t = if a0 > a1 { (a0 - lv) / (a0 - a1) } else { 0.0 };
                (k as f64 + t) * h_step
            } else {
                domain.h_max_m
            };
            // An error dh in a contour's depth costs |dA/dh| dh in A over a band of width
            // bin_width / |dA/dh|, so the grid error of one contour is ~ |dA/dh| dh^2: weight by |dA/dh|.
            // Parallel planes cannot follow the contours anyway; there the plain mean depth fits better.
            let wa = match orientation {
                PlaneOrientation::Tilted if k + 1 < HEIGHT_SAMPLES => {
                    w * (row[k] - row[k + 1]) / h_step
                }
                _ => w,
            };
            inside[i].add(wa, d, h);
            clamped[i].add(wa, d, h);
        }
    }

    let mut planes = Vec::with_capacity(n);
    for i in 0..n {
        let lv = level(i + 1);
        let line = match floor_crossing_m(p, &d_samples, &table, lv, tan_alpha) {
            Some(d_floor_m) => pinned_line(&inside[i], d_floor_m, p.eye_height_m, orientation),
            None => if inside[i].samples >= 2 {
                inside[i].solve(orientation)
            } else {
                None
            }
            .or_else(|| clamped[i].solve(orientation)),
        };
        // Unreachable with 64 distinct distances; a flat plane on the floor is the harmless fallback.
        let (slope, mut height_m) = line.unwrap_or((0.0, 0.0));
        // Parallel depths are means over different d ranges per level and need not come out sorted;
        // nested slabs must be, or a deeper point would skip a plane it lies behind.
        if let (PlaneOrientation::Parallel, Some(prev)) = (orientation, planes.last()) {
            let prev: &AttenuationPlane = prev;
            height_m = height_m.max(prev.height_m);
        }
        let prev = value(i);
        let transmittance = if prev > 0.0 {
            (value(i + 1) / prev).clamp(f64::MIN_POSITIVE, 1.0)
        } else {
            1.0
        };
        planes.push(AttenuationPlane {
            slope,
            height_m,
            transmittance,
        });
    }

    Ok(PlaneFit {
        planes,
        base_gain: value(0),
        params: *p,
        domain: *domain,
        orientation,
    })
}

/// Distance at which the contour of level `lv` meets the floor, if it does so inside the sampled range.
///
/// Nearer than this `A(d, 0) < lv`: the whole reflection there is below the level, so the plane must lie
/// above the floor (be folded onto it) for every nearer distance, or near reflections are not attenuated
/// at all. `A(d, 0)` is increasing in `d` (Fresnel only), so the crossing is bracketed on the table's
/// `h = 0` column and refined by bisection on the exact function.
fn floor_crossing_m(
    p: &OpticsParams,
    d_samples: &[f64],
    table: &[f64],
    lv: f64,
    tan_alpha: f64,
) -> Option<f64> {
    let floor = |j: usize| table[j * HEIGHT_SAMPLES];
    if floor(0) >= lv {
        return None;
    }
    let j = (1..d_samples.len()).find(|&j| floor(j) >= lv)?;
    let (mut lo, mut hi) = (d_samples[j - 1], d_samples[j]);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if attenuation_with_tan(p, mid, 0.0, tan_alpha) < lv {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Least-squares line through the floor crossing `(d_floor_m, 0)`: only the slope is free.
///
/// Pinning matters more than the freedom of the intercept: a free line fitted to the samples beyond the
/// crossing extrapolates below the floor nearer the eye, and then near reflections whose Fresnel factor is
/// below the level cross no plane at all (measured: maximum error 0.43 instead of 0.12 at 16 planes).
fn pinned_line(
    s: &LineSums,
    d_floor_m: f64,
    eye_height_m: f64,
    orientation: PlaneOrientation,
) -> Option<(f64, f64)> {
    if orientation == PlaneOrientation::Parallel {
        return s.solve(orientation);
    }
    let sxx = s.wdd - 2.0 * d_floor_m * s.wd + d_floor_m * d_floor_m * s.w;
    let sxy = s.wdh - d_floor_m * s.wh;
    let m = if s.samples >= 1 && sxx > 0.0 {
        sxy / sxx
    } else {
        0.0
    };
    // The eye ray through the floor crossing has slope e / d_floor; a steeper plane would be re-crossed
    // from below by rays that already crossed its folded part, attenuating them twice. The true contour
    // cannot be steeper there (every point on a ray through a nearer floor point is below the level).
    let m = m.min(eye_height_m / d_floor_m);
    Some((m, -m * d_floor_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    const TABLE_COUNTS: [u32; 4] = [16, 64, 128, 256];

    fn default_fit(count: u32, orientation: PlaneOrientation) -> PlaneFit {
        let fit = fit_planes(
            &OpticsParams::default(),
            count,
            &FitDomain::default(),
            orientation,
        );
        match fit {
            Ok(f) => f,
            Err(e) => panic!("default fit with {count} planes failed: {e}"),
        }
    }

    #[test]
    fn plane_count_limits() {
        let p = OpticsParams::default();
        let dom = FitDomain::default();
        for orientation in [PlaneOrientation::Tilted, PlaneOrientation::Parallel] {
            for n in [1, MAX_PLANES] {
                let fit = fit_planes(&p, n, &dom, orientation);
                assert_eq!(fit.map(|f| f.planes.len()), Ok(n as usize));
            }
            for n in [0, MAX_PLANES + 1] {
                assert_eq!(
                    fit_planes(&p, n, &dom, orientation),
                    Err(OpticsError::InvalidPlaneCount {
                        count: n,
                        max: MAX_PLANES
                    })
                );
            }
        }
    }

    #[test]
    fn bad_parameters_and_domains_are_rejected() {
        let dom = FitDomain::default();
        let t = PlaneOrientation::Tilted;
        let good = OpticsParams::default();
        let bad = [
            OpticsParams {
                eye_height_m: f64::NAN,
                ..good
            },
            OpticsParams {
                eye_height_m: -1.0,
                ..good
            },
            OpticsParams {
                alpha_deg: -5.0,
                ..good
            },
            OpticsParams {
                alpha_deg: f64::NAN,
                ..good
            },
            OpticsParams { ior: 0.9, ..good },
            OpticsParams {
                ior: f64::NAN,
                ..good
            },
            OpticsParams {
                fade_rate: -1.0,
                ..good
            },
            OpticsParams {
                fade_rate: f64::NAN,
                ..good
            },
        ];
        for p in bad {
            assert!(fit_planes(&p, 64, &dom, t).is_err(), "{p:?}");
        }
        for (a, b, c) in [
            (0.0, 60.0, 15.0),
            (-1.0, 60.0, 15.0),
            (10.0, 5.0, 15.0),
            (0.5, 60.0, 0.0),
            (0.5, f64::NAN, 15.0),
            (0.5, f64::INFINITY, 15.0),
        ] {
            let bad_dom = FitDomain {
                d_min_m: a,
                d_max_m: b,
                h_max_m: c,
            };
            assert!(FitDomain::new(a, b, c).is_err());
            assert!(matches!(
                fit_planes(&good, 64, &bad_dom, t),
                Err(OpticsError::InvalidDomain { .. })
            ));
        }
    }

    #[test]
    fn parallel_planes_are_flat() {
        let fit = default_fit(64, PlaneOrientation::Parallel);
        assert!(fit.planes.iter().all(|pl| pl.slope == 0.0));
        let tilted = default_fit(64, PlaneOrientation::Tilted);
        assert!(tilted.planes.iter().all(|pl| pl.slope > 0.0));
    }

    #[test]
    fn planes_are_ordered_and_transmittances_valid() {
        for orientation in [PlaneOrientation::Tilted, PlaneOrientation::Parallel] {
            for n in [1, 16, 128, 1024] {
                let fit = default_fit(n, orientation);
                assert!(fit.base_gain > 0.0 && fit.base_gain <= 1.0);
                for pl in &fit.planes {
                    assert!(pl.transmittance > 0.0 && pl.transmittance <= 1.0, "{pl:?}");
                    assert!(pl.slope.is_finite() && pl.height_m.is_finite());
                }
                // Nearer planes (higher levels) lie shallower than farther ones across the middle of the
                // domain; independently fitted lines may cross near its ends (measured at 1024 planes).
                for d in [10.0, 20.0, 30.0, 40.0] {
                    for w in fit.planes.windows(2) {
                        let (a, b) = (w[0].surface_height_m(d), w[1].surface_height_m(d));
                        assert!(a <= b + 1e-9, "{orientation:?} n={n} d={d}: {a} > {b}");
                    }
                }
            }
        }
    }

    #[test]
    fn error_falls_with_plane_count() {
        let errs: Vec<FitError> = TABLE_COUNTS
            .iter()
            .map(|&n| fit_error(&default_fit(n, PlaneOrientation::Tilted)))
            .collect();
        for w in errs.windows(2) {
            assert!(w[0].rms > w[1].rms, "rms does not fall: {errs:?}");
            assert!(w[0].max > w[1].max, "max does not fall: {errs:?}");
        }
        // Guard the absolute level too, so a regression of the fit cannot hide behind monotonicity.
        assert!(errs[1].rms < 0.02, "{errs:?}");
        assert!(errs[3].max < 0.11, "{errs:?}");
    }

    #[test]
    fn evaluate_matches_attenuation_at_a_few_points() {
        let p = OpticsParams::default();
        let fit = default_fit(128, PlaneOrientation::Tilted);
        let bin = fit.base_gain * 2.0 / (2 * 128 + 1) as f64;
        // Away from the worst band (h < 3 m, 5..30 m), the plane set is within a few bins of A.
        for (d, h, bins) in [
            (0.6, 5.0, 2.0),
            (2.0, 1.0, 2.0),
            (3.0, 10.0, 2.0),
            (40.0, 8.0, 2.0),
            (59.0, 14.0, 2.0),
            (12.0, 0.3, 16.0),
        ] {
            let got = fit.evaluate(d, h);
            let want = attenuation(&p, d, h);
            assert!(
                (got - want).abs() <= bins * bin,
                "({d}, {h}): {got} vs {want}, bin {bin}"
            );
        }
    }

    #[test]
    fn evaluate_counts_fold_crossings() {
        let e = 1.65;
        // A plane folded near the eye: line h = 0.1 (d - 10).
        let pl = AttenuationPlane {
            slope: 0.1,
            height_m: -1.0,
            transmittance: 0.5,
        };
        // Point behind the tilted part.
        assert_eq!(pl.crossings(20.0, 5.0, e), 1);
        // Point just below the fold, near the eye.
        assert_eq!(pl.crossings(2.0, 0.5, e), 1);
        // This line is flatter than any ray through its fold, so no ray can come back out of it.
        assert_eq!(pl.crossings(20.0, 2.0, e), 1);
        // Point on the floor in front of everything.
        assert_eq!(pl.crossings(30.0, 0.0, e), 0);
        // A steep plane, h = 0.5 (d - 10): the ray to (20, 2) meets the floor at 9.0 m, inside the fold,
        // then passes above the tilted part again (depth 5 at 20 m): in, then out.
        let steep = AttenuationPlane {
            slope: 0.5,
            height_m: -5.0,
            transmittance: 0.5,
        };
        assert_eq!(steep.crossings(20.0, 2.0, e), 2);
        assert_eq!(steep.crossings(20.0, 6.0, e), 1);
        let pl = steep;
        let fit = PlaneFit {
            planes: vec![pl],
            base_gain: 0.8,
            params: OpticsParams::default(),
            domain: FitDomain::default(),
            orientation: PlaneOrientation::Tilted,
        };
        assert!((fit.evaluate(20.0, 2.0) - 0.2).abs() < 1e-12);
        assert!((fit.evaluate(20.0, 6.0) - 0.4).abs() < 1e-12);
        assert!((fit.evaluate(30.0, 0.0) - 0.8).abs() < 1e-12);
    }

    #[test]
    fn paper_range_is_fitted_closely() {
        // The paper says the contours are "nearly straight and nearly equidistant" over its figure range
        // (d up to about 20 m, objects up to 2.5 m); there the straight lines fit markedly better than
        // over our whole cathedral domain. The spacing of the lines is printed, not asserted: with equal
        // bins in A it is not even (levels bunch where A changes slowly), see docs/model.md.
        let p = OpticsParams::default();
        let paper = FitDomain::new(0.5, 20.0, 2.5).unwrap_or_default();
        let t = PlaneOrientation::Tilted;
        let small = fit_planes(&p, 64, &paper, t).unwrap_or_else(|e| panic!("{e}"));
        let err_small = fit_error(&small);
        let err_full = fit_error(&default_fit(64, t));
        println!("64 planes: paper range {err_small:?}, full domain {err_full:?}");
        assert!(
            err_small.max < 0.5 * err_full.max,
            "{err_small:?} vs {err_full:?}"
        );
        // Spacing of the lines at d = 10 m where their contours are inside the paper range.
        let depths: Vec<f64> = small
            .planes
            .iter()
            .map(|pl| pl.slope * 10.0 + pl.height_m)
            .filter(|&h| h > 0.05 && h < 2.0)
            .collect();
        let gaps: Vec<f64> = depths.windows(2).map(|w| w[1] - w[0]).collect();
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        let max_gap = gaps.iter().copied().fold(0.0, f64::max);
        println!(
            "line spacing at 10 m: mean {mean:.4} m, max {max_gap:.4} m over {} gaps",
            gaps.len()
        );
        assert!(gaps.len() > 10);
    }

    #[test]
    fn attenuation_without_fade_or_fresnel_is_constant() {
        let p = OpticsParams {
            fade_rate: 0.0,
            fresnel: false,
            ..OpticsParams::default()
        };
        let fit = fit_planes(&p, 8, &FitDomain::default(), PlaneOrientation::Tilted);
        let fit = fit.unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(fit_error(&fit).max, 0.0);
    }

    #[test]
    fn fit_error_table() {
        // `quant_rms` is what equal bins alone would cost (bin width / sqrt 12) with perfectly shaped
        // planes; the rest of `rms` is the straight lines missing the curved contours.
        println!("orientation  fresnel  N     rms        max        quant_rms");
        for (orientation, fresnel) in [
            (PlaneOrientation::Tilted, true),
            (PlaneOrientation::Parallel, false),
        ] {
            let p = OpticsParams::default().with_fresnel(fresnel);
            for n in TABLE_COUNTS {
                let fit = fit_planes(&p, n, &FitDomain::default(), orientation);
                let fit = fit.unwrap_or_else(|e| panic!("{e}"));
                let err = fit_error(&fit);
                let bin_width = fit.base_gain * 2.0 / (2 * n + 1) as f64;
                println!(
                    "{:<12} {:<8} {:<5} {:.6}   {:.6}   {:.6}",
                    format!("{orientation:?}"),
                    fresnel,
                    n,
                    err.rms,
                    err.max,
                    bin_width / 12f64.sqrt()
                );
            }
        }
    }

    #[test]
    fn attenuation_depends_on_distance_and_height_in_eye_heights_only() {
        for fresnel in [true, false] {
            let p = OpticsParams::default().with_fresnel(fresnel);
            for s in [0.3, 0.8, 1.25, 4.0] {
                let q = OpticsParams {
                    eye_height_m: p.eye_height_m * s,
                    ..p
                };
                for (d, h) in [(0.5, 0.0), (2.0, 1.0), (30.0, 7.0), (60.0, 15.0)] {
                    let (a, b) = (attenuation(&p, d, h), attenuation(&q, d * s, h * s));
                    assert!((a - b).abs() < 1e-12, "s={s} ({d}, {h}): {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn a_scaled_fit_is_the_fit_over_the_scaled_domain() {
        let dom = FitDomain::default();
        for orientation in [PlaneOrientation::Tilted, PlaneOrientation::Parallel] {
            let p = OpticsParams::default().with_fresnel(orientation == PlaneOrientation::Tilted);
            let fit = fit_planes(&p, 64, &dom, orientation).unwrap_or_else(|e| panic!("{e}"));
            for s in [0.5, 0.8, 1.25, 3.0] {
                let q = OpticsParams {
                    eye_height_m: p.eye_height_m * s,
                    ..p
                };
                let scaled = fit.scaled_to_eye_height(q.eye_height_m);
                let direct = fit_planes(&q, 64, &scaled.domain, orientation);
                let direct = direct.unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(scaled.params, direct.params);
                assert!((scaled.base_gain - direct.base_gain).abs() < 1e-12);
                for (a, b) in scaled.planes.iter().zip(&direct.planes) {
                    // Bisection to 2^-40 of a sample interval, and rounding elsewhere.
                    assert!(
                        (a.slope - b.slope).abs() < 1e-9,
                        "{orientation:?} s={s}: {a:?} {b:?}"
                    );
                    assert!(
                        (a.height_m - b.height_m).abs() < 1e-9 * q.eye_height_m,
                        "{a:?} {b:?}"
                    );
                    assert!(
                        (a.transmittance - b.transmittance).abs() < 1e-12,
                        "{a:?} {b:?}"
                    );
                }
            }
        }
    }

    /// The error of a fit scaled by `s` (over the metre domain it was made for) and of a direct
    /// fit at the scaled eye height, both against the exact `A` over that metre domain.
    fn scaled_and_direct_errors(
        p: &OpticsParams,
        n: u32,
        orientation: PlaneOrientation,
        s: f64,
    ) -> (FitError, FitError) {
        let dom = FitDomain::default();
        let fit = fit_planes(p, n, &dom, orientation).unwrap_or_else(|e| panic!("{e}"));
        let q = OpticsParams {
            eye_height_m: p.eye_height_m * s,
            ..*p
        };
        let scaled = PlaneFit {
            domain: dom,
            ..fit.scaled_to_eye_height(q.eye_height_m)
        };
        let direct = fit_planes(&q, n, &dom, orientation).unwrap_or_else(|e| panic!("{e}"));
        (fit_error(&scaled), fit_error(&direct))
    }

    #[test]
    fn scaled_fit_stays_close_within_the_refit_ratio() {
        // Measured worst cases over these: max +0.0197 (tilted, 16 planes, s = 1.25), rms
        // +0.0066 (parallel, 64 planes, s = 0.8); the fits' own max errors are 0.08 to 0.49.
        for (orientation, fresnel) in [
            (PlaneOrientation::Tilted, true),
            (PlaneOrientation::Parallel, false),
        ] {
            let p = OpticsParams::default().with_fresnel(fresnel);
            for n in [16, 64, 256] {
                for s in [1.0 / EYE_HEIGHT_REFIT_RATIO, EYE_HEIGHT_REFIT_RATIO] {
                    let (scaled, direct) = scaled_and_direct_errors(&p, n, orientation, s);
                    println!(
                        "{orientation:?} n={n} s={s:.2}: scaled {scaled:?}, direct {direct:?}"
                    );
                    assert!(
                        scaled.max <= direct.max + 0.025 && scaled.rms <= direct.rms + 0.008,
                        "{orientation:?} n={n} s={s}: scaled {scaled:?}, direct {direct:?}"
                    );
                }
            }
        }
        // Twice as far either way it no longer holds: hence the refit.
        let p = OpticsParams::default();
        let (up, up_direct) = scaled_and_direct_errors(&p, 64, PlaneOrientation::Tilted, 2.0);
        let (down, down_direct) = scaled_and_direct_errors(&p, 64, PlaneOrientation::Tilted, 0.5);
        println!("s=2: {up:?} vs {up_direct:?}; s=0.5: {down:?} vs {down_direct:?}");
        assert!(up.max > up_direct.max + 0.025, "{up:?} vs {up_direct:?}");
        assert!(
            down.rms > down_direct.rms + 0.008,
            "{down:?} vs {down_direct:?}"
        );
    }

    #[test]
    fn fit_time_128() {
        let p = OpticsParams::default();
        let dom = FitDomain::default();
        let reps = 50;
        let start = Instant::now();
        for _ in 0..reps {
            let fit = fit_planes(&p, 128, &dom, PlaneOrientation::Tilted);
            assert!(fit.is_ok());
        }
        let per_fit = start.elapsed() / reps;
        println!(
            "fit_planes(128, Tilted): {per_fit:?} per fit (mean of {reps}, this build profile)"
        );
    }
}
