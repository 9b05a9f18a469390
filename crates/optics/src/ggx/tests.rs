//! Tests of the GGX table against an independent oracle, analytic limits and its own convergence.
//!
//! Tolerances come from the oracle's own standard error (4 sigma: a false failure has probability
//! ~6e-5 per comparison, and the seeds are fixed, so the tests are deterministic anyway) plus the table's
//! measured quadrature error; see `docs/ggx.md`.

use super::*;
use std::time::Instant;

const IOR: f64 = 1.5;

fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// One bin evaluated exactly at `theta` with the default grid (what `compute` does per bin), so a
/// comparison with an oracle is not blurred by the interpolation between bins.
fn row(theta: f64, alpha: f64) -> GgxRow {
    let disk = DiskGrid::new(GGX_SAMPLES_PER_BIN);
    let mut s = Scratch::with_capacity(GGX_SAMPLES_PER_BIN);
    lobe_row(theta, alpha, IOR, &disk, &mut s)
}

/// One bin with 16x the default points: for the physics tests, whose claims are about the model, not
/// about the default point count's ~2-3 % quadrature noise in the sigmas.
fn row_fine(theta: f64, alpha: f64) -> GgxRow {
    let n = 16 * GGX_SAMPLES_PER_BIN;
    lobe_row(
        theta,
        alpha,
        IOR,
        &DiskGrid::new(n),
        &mut Scratch::with_capacity(n),
    )
}

fn fresnel(theta: f64) -> f64 {
    fresnel_dielectric(theta.cos(), IOR)
}

// ------------------------------------------------------------------------------------------------
// Building blocks: D, G1, the quantile estimator.

/// `int D(m) cos(theta_m) dm = 1`: the projected microfacet area equals the macro surface.
#[test]
fn ndf_is_normalised() {
    for alpha in [0.02, 0.05, 0.3, 1.0] {
        // Midpoint rule in theta_m; 400k steps resolve the 0.02-wide peak of alpha = 0.02.
        let n = 400_000;
        let h = FRAC_PI_2 / n as f64;
        let integral: f64 = (0..n)
            .map(|k| {
                let t = (k as f64 + 0.5) * h;
                ggx_d(alpha, t.cos()) * t.cos() * t.sin() * 2.0 * PI * h
            })
            .sum();
        assert!((integral - 1.0).abs() < 1e-6, "alpha {alpha}: {integral}");
    }
}

/// Smith's masking identity `G1(o) int max(0, o.m) D(m) dm = cos(theta_o)`: G1 is the masking function
/// that belongs to this D (Heitz 2014, eq. 23), which is what makes the VNDF a probability density.
#[test]
fn smith_g1_satisfies_the_masking_identity() {
    for alpha in [0.05, 0.3, 1.0] {
        for theta_o in [0.0, 40.0, 75.0, 88.0] {
            let (so, co) = deg(theta_o).sin_cos();
            // Stratified sampling of D cos (Walter 2007): tan^2 = a^2 u / (1 - u), phi = 2 pi v; the
            // integral becomes the mean of max(0, o.m) / cos(theta_m).
            // The tail (u -> 1) matters: warp u = 1 - (1 - v)^3 as the table does, with weight 3 (1 - v)^2.
            let n = 1000;
            let (mut sum, mut wsum) = (0.0, 0.0);
            for a in 0..n {
                let v = (a as f64 + 0.5) / n as f64;
                let u = 1.0 - (1.0 - v).powi(3);
                let w = 3.0 * (1.0 - v).powi(2);
                let tan_m = alpha * (u / (1.0 - u)).sqrt();
                let cm = 1.0 / (1.0 + tan_m * tan_m).sqrt();
                let sm = tan_m * cm;
                for b in 0..n {
                    let phi = 2.0 * PI * (b as f64 + 0.5) / n as f64;
                    let o_dot_m = so * sm * phi.cos() + co * cm;
                    sum += w * o_dot_m.max(0.0) / cm;
                    wsum += w;
                }
            }
            let projected = sum / wsum;
            let lhs = smith_g1(alpha, co) * projected;
            // 5e-4: the midpoint rule still truncates GGX's heavy tail beyond the last stratum.
            assert!(
                (lhs - co).abs() < 5e-4,
                "alpha {alpha}, theta_o {theta_o}: {lhs} vs {co}"
            );
        }
    }
}

#[test]
fn weighted_quantile_of_known_samples() {
    // 0..=100 with equal weights: the centred cumulative weight makes q = 0.5 exactly the middle, and
    // interpolation is linear in between.
    let v: Vec<(f64, f64)> = (0..=100).map(|k| (k as f64, 1.0)).collect();
    assert!((weighted_quantile(&v, 0.5) - 50.0).abs() < 1e-12);
    let q = weighted_quantile(&v, 0.25);
    assert!((q - 24.75).abs() < 1e-12, "{q}");
    // Doubling one weight is the same as duplicating its sample.
    let w = [(0.0, 1.0), (1.0, 2.0), (2.0, 1.0)];
    let d = [(0.0, 1.0), (1.0, 1.0), (1.0, 1.0), (2.0, 1.0)];
    for q in [0.1, 0.3, 0.5, 0.7, 0.9] {
        assert!((weighted_quantile(&w, q) - weighted_quantile(&d, q)).abs() < 0.26);
    }
    // Ends and degenerate input.
    assert_eq!(weighted_quantile(&v, 0.0), 0.0);
    assert_eq!(weighted_quantile(&v, 1.0), 100.0);
    assert_eq!(weighted_quantile(&[], 0.5), 0.0);
    assert_eq!(weighted_quantile(&[(3.0, 0.0)], 0.5), 0.0);
}

// ------------------------------------------------------------------------------------------------
// Albedo against the brute-force oracle and the analytic limits.

/// The table's E against the brute-force oracle, with and without Fresnel, including grazing angles
/// and the smallest roughnesses. Bound: 4 oracle standard errors (computed by the oracle from its own
/// sample variance) plus 1e-3 relative for the table's quadrature error (measured below 7e-4, test
/// `grid_convergence`). The oracle's relative standard error is required to be below 0.8 %, so the
/// bound is always tighter than 3.3 %, and typically about 1.5 %.
#[test]
fn albedo_matches_brute_force_oracle() {
    let cases = [
        (0.0, 0.1),
        (40.0, 0.05),
        (60.0, 0.1),
        (70.0, 0.3),
        (85.0, 0.02),
        (85.0, 0.05),
        (86.0, 0.3),
        (87.0, 0.1),
        (88.0, 0.05),
        (89.0, 0.02),
        (89.0, 0.1),
        (89.0, 0.3),
    ];
    let mut worst_sigmas: f64 = 0.0;
    for (seed, &(theta_deg, alpha)) in cases.iter().enumerate() {
        let theta = deg(theta_deg);
        let r = row(theta, alpha);
        // The oracle's isotropic cap is mostly empty where the lobe is narrow across (grazing, small
        // alpha): 4x the samples at 85 deg and beyond.
        let samples = if theta_deg >= 85.0 {
            4_000_000
        } else {
            1_000_000
        };
        for (fres, table) in [(true, r.albedo), (false, r.albedo_no_fresnel)] {
            let (mean, se) =
                brute_force_visit(theta, alpha, IOR, fres, samples, seed as u64, |_| {});
            assert!(
                se / mean < 8e-3,
                "oracle too noisy at {theta_deg} deg, a {alpha}: {se} / {mean}"
            );
            let diff = (table - mean).abs();
            let bound = 4.0 * se + 1e-3 * table;
            worst_sigmas = worst_sigmas.max(diff / se);
            println!(
                "theta {theta_deg:4} a {alpha:4} fresnel {fres:5}: table {table:.5} oracle {mean:.5} \
                 +- {se:.5} ({:.2} sigma, rel diff {:.4})",
                diff / se,
                diff / mean
            );
            assert!(
                diff <= bound,
                "{theta_deg} deg, a {alpha}, fresnel {fres}: {table} vs {mean} +- {se}"
            );
        }
    }
    println!("worst deviation: {worst_sigmas:.2} oracle sigmas");
    // The public wrapper returns the same mean.
    let e = ggx_albedo_brute_force(deg(85.0), 0.05, IOR, true, 1000, 7);
    let (m, _) = brute_force_visit(deg(85.0), 0.05, IOR, true, 1000, 7, |_| {});
    assert_eq!(e, m);
}

#[test]
fn zero_roughness_is_the_exact_mirror() {
    let t = GgxTable::compute(0.0, IOR).unwrap();
    for r in &t.rows {
        let f = fresnel(r.theta_rad.min(FRAC_PI_2 - GRAZING_EPS_RAD));
        assert_eq!(r.albedo, f);
        assert_eq!(r.albedo_no_fresnel, 1.0);
        assert_eq!(r.along_rad, [0.0; GGX_ALONG_TAPS]);
        assert_eq!(r.across_sigma_rad, 0.0);
        assert_eq!(r.along_sigma_rad, 0.0);
    }
    assert_eq!(
        ggx_albedo_brute_force(1.0, 0.0, IOR, true, 10, 0),
        fresnel(1.0)
    );
}

/// As alpha -> 0 the lobe tends to the mirror: E -> F(theta) at every bin up to 89 deg, and the error
/// shrinks with alpha (at grazing angles the masking loss is ~ alpha / cos(theta), so 89 deg needs tiny
/// alpha).
#[test]
fn small_roughness_converges_to_smooth_fresnel() {
    let mut prev_err = f64::INFINITY;
    for alpha in [1e-2, 1e-3, 1e-4] {
        let t = GgxTable::compute(alpha, IOR).unwrap();
        let mut worst: f64 = 0.0;
        for r in t.rows.iter().filter(|r| r.theta_rad <= deg(89.0)) {
            worst = worst.max((r.albedo / fresnel(r.theta_rad) - 1.0).abs());
            let angles = r
                .along_rad
                .iter()
                .chain([&r.across_sigma_rad, &r.along_sigma_rad]);
            for a in angles {
                assert!(a.abs() < 40.0 * alpha, "alpha {alpha}: angle {a}");
            }
        }
        println!("alpha {alpha}: max |E/F - 1| up to 89 deg = {worst:.2e}");
        assert!(worst < prev_err, "not converging at alpha {alpha}");
        prev_err = worst;
    }
    assert!(prev_err < 5e-3, "{prev_err}");
}

/// Masking only removes energy: E_noF <= 1 always, and E <= F where masking dominates (theta >= 70 deg).
/// Below that E can exceed F(theta) slightly: F is convex in the facet angle, so the mean of F over the
/// tilted facets is above F at the mean angle (Jensen), by up to ~1-2 % at alpha 0.1-0.3 and 40 deg
/// (the reference notes show the same, E/F = 1.010 at 40 deg, a = 0.1; still 1.001 at 60 deg,
/// a = 0.02). That excess is bounded here.
#[test]
fn albedo_is_bounded_by_fresnel_where_masking_dominates() {
    for alpha in [0.02, 0.05, 0.1, 0.3, 0.6, 1.0] {
        let t = GgxTable::compute(alpha, IOR).unwrap();
        for r in &t.rows {
            let f = fresnel(r.theta_rad.min(FRAC_PI_2 - GRAZING_EPS_RAD));
            assert!(r.albedo_no_fresnel <= 1.0 + 1e-12, "{r:?}");
            assert!(r.albedo > 0.0 && r.albedo_no_fresnel > 0.0);
            if r.theta_rad >= deg(70.0) {
                assert!(
                    r.albedo <= f,
                    "alpha {alpha}: E {} > F {f} at {r:?}",
                    r.albedo
                );
            } else {
                assert!(r.albedo <= 1.05 * f, "alpha {alpha}: E/F {}", r.albedo / f);
            }
        }
    }
}

/// E (with Fresnel) falls with alpha at grazing angles. E without Fresnel does not have to: at 88-89 deg
/// and small alpha the lobe straddles the horizon and loses its lower part, so E_noF has a minimum near
/// a = 0.05 there (0.887 at 88 deg, against 0.902 at a = 0.02 and 0.898 at a = 0.1, confirmed with 16x the
/// points); it is asserted to fall with alpha from a = 0.1 on.
#[test]
fn albedo_decreases_with_roughness_at_grazing() {
    let alphas = [0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0];
    for theta_deg in [75.0, 80.0, 85.0, 88.0, 89.0] {
        let mut prev = (f64::INFINITY, f64::INFINITY);
        for alpha in alphas {
            let r = row(deg(theta_deg), alpha);
            assert!(r.albedo < prev.0, "{theta_deg} deg, alpha {alpha}");
            assert!(
                alpha <= 0.1 || r.albedo_no_fresnel < prev.1,
                "{theta_deg} deg, alpha {alpha}"
            );
            prev = (r.albedo, r.albedo_no_fresnel);
        }
    }
}

/// At normal incidence almost nothing is masked and F barely varies over the facets: E/F ~ 1.
#[test]
fn normal_incidence_keeps_fresnel() {
    for (alpha, tol) in [(0.02, 2e-3), (0.05, 4e-3), (0.1, 0.015), (0.3, 0.15)] {
        let r = row(0.0, alpha);
        let ratio = r.albedo / fresnel(0.0);
        assert!((ratio - 1.0).abs() < tol, "alpha {alpha}: E/F = {ratio}");
    }
}

// ------------------------------------------------------------------------------------------------
// Lobe shape.

/// Along and across IQR of an oracle's weighted directions, over `batches` independent seeds: the mean
/// and standard error of (along IQR, across IQR, ratio) and the mean along quantiles.
struct OracleShape {
    along_iqr: (f64, f64),
    across_iqr: (f64, f64),
    ratio: (f64, f64),
    along_q: [f64; GGX_ALONG_TAPS],
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

fn oracle_shape(theta: f64, alpha: f64, samples: u32, batches: u64) -> OracleShape {
    let mirror_elevation = FRAC_PI_2 - theta;
    let (mut along_iqr, mut across_iqr, mut ratio) = (vec![], vec![], vec![]);
    let mut along_q = [0.0; GGX_ALONG_TAPS];
    for seed in 0..batches {
        let (mut along, mut across) = (vec![], vec![]);
        brute_force_visit(theta, alpha, IOR, true, samples, 1000 + seed, |s| {
            if s.weight > 0.0 {
                along.push((s.o[2].asin() - mirror_elevation, s.weight));
                across.push((s.o[1].asin(), s.weight));
            }
        });
        sort_by_value(&mut along);
        sort_by_value(&mut across);
        let iqr = |v: &[(f64, f64)]| weighted_quantile(v, 0.75) - weighted_quantile(v, 0.25);
        let (al, ac) = (iqr(&along), iqr(&across));
        along_iqr.push(al);
        across_iqr.push(ac);
        ratio.push(al / ac);
        for (k, q) in along_q.iter_mut().enumerate() {
            *q += weighted_quantile(&along, (k as f64 + 0.5) / GGX_ALONG_TAPS as f64)
                / batches as f64;
        }
    }
    OracleShape {
        along_iqr: mean_se(&along_iqr),
        across_iqr: mean_se(&across_iqr),
        ratio: mean_se(&ratio),
        along_q,
    }
}

/// The table's lobe shape against the brute-force oracle's directions weighted by `f_r cos / pdf`:
/// along IQR, across IQR and their ratio within 4 standard errors of the oracle's batch mean (8 seeds)
/// plus 4 % (the table's measured sigma error is below 3.2 %, `grid_convergence`; a batch's sample
/// quantile also has a small O(1/n) bias).
#[test]
fn lobe_shape_matches_brute_force_directions() {
    let cases = [
        (20.0, 0.05),
        (40.0, 0.05),
        (60.0, 0.1),
        (75.0, 0.05),
        (80.0, 0.05),
        (85.0, 0.1),
        (88.0, 0.05),
        (70.0, 0.3),
    ];
    for (theta_deg, alpha) in cases {
        let theta = deg(theta_deg);
        let r = row(theta, alpha);
        let o = oracle_shape(theta, alpha, 250_000, 8);
        let table = [
            ("along IQR", r.along_sigma_rad * IQR_PER_SIGMA, o.along_iqr),
            (
                "across IQR",
                r.across_sigma_rad * IQR_PER_SIGMA,
                o.across_iqr,
            ),
            ("ratio", r.along_sigma_rad / r.across_sigma_rad, o.ratio),
        ];
        for (name, t, (m, se)) in table {
            println!(
                "theta {theta_deg:4} a {alpha:4} {name:10}: table {t:.5} oracle {m:.5} +- {se:.5} \
                 (rel {:+.4})",
                t / m - 1.0
            );
            assert!(
                (t - m).abs() <= 4.0 * se + 0.04 * m,
                "{theta_deg} deg, a {alpha}, {name}: {t} vs {m} +- {se}"
            );
        }
        // Taps: the table's measured tap error is below 3.6 % of the IQR; allow 6 % for the oracle.
        for k in 0..GGX_ALONG_TAPS {
            let d = (r.along_rad[k] - o.along_q[k]).abs();
            assert!(
                d <= 0.06 * o.along_iqr.0,
                "{theta_deg} deg, a {alpha}, tap {k}: {} vs {}",
                r.along_rad[k],
                o.along_q[k]
            );
        }
    }
}

/// Small-alpha analytic limits at moderate angles. A facet tilted in the plane of incidence by delta
/// turns the reflection by 2 delta along the streak; the GGX slope marginal is a Student t with 2 degrees
/// of freedom, quartiles at +-a/sqrt(3), so the along IQR -> 4 atan(a/sqrt(3)) ~ 2.309 a. Across, the
/// reflection moves by 2 cos(theta) times the perpendicular slope, so the across IQR -> 2.309 a cos(theta)
/// and the ratio -> 1/cos(theta).
#[test]
fn small_roughness_lobe_matches_the_slope_distribution() {
    for alpha in [0.005, 0.01, 0.02] {
        let along_iqr = 4.0 * (alpha / 3f64.sqrt()).atan();
        for theta_deg in [30.0, 40.0, 60.0] {
            let theta = deg(theta_deg);
            let r = row_fine(theta, alpha);
            let al = r.along_sigma_rad * IQR_PER_SIGMA;
            let ac = r.across_sigma_rad * IQR_PER_SIGMA;
            assert!(
                (al / along_iqr - 1.0).abs() < 0.02,
                "{theta_deg} {alpha}: along {al} vs {along_iqr}"
            );
            let across = along_iqr * theta.cos();
            assert!(
                (ac / across - 1.0).abs() < 0.02,
                "{theta_deg} {alpha}: across {ac} vs {across}"
            );
        }
    }
}

/// The along spread is proportional to alpha at small alpha, at every angle up to grazing: sigma / a
/// agrees within 3 % between a0 / 4, a0 / 2 and a0. "Small" depends on the angle: the lobe is linear in
/// alpha while a tan(theta) << 1 (beyond that the horizon and the VNDF's skew bend it), so
/// a0 = min(0.02, 0.1 cos theta).
#[test]
fn along_spread_is_proportional_to_alpha() {
    for theta_deg in [30.0, 60.0, 75.0, 85.0, 88.0] {
        let a0 = (0.1 * deg(theta_deg).cos()).min(0.02);
        let s: Vec<f64> = [0.25 * a0, 0.5 * a0, a0]
            .iter()
            .map(|&a| row_fine(deg(theta_deg), a).along_sigma_rad / a)
            .collect();
        for v in &s {
            assert!(
                (v / s[0] - 1.0).abs() < 0.03,
                "{theta_deg} deg: sigma/a = {s:?}"
            );
        }
    }
}

/// Anisotropy along/across, `ratio = along_sigma / across_sigma`. What is asserted, for a = 0.02 .. 0.3:
/// - it grows with theta, checked every 15 deg from 15 to 75 deg (finer steps near normal incidence,
///   where 1/cos barely changes, would only test the quadrature noise);
/// - `ratio * cos(theta) <= 1.03` at every bin: in the small-alpha limit the ratio is exactly 1/cos(theta)
///   (`small_roughness_lobe_matches_the_slope_distribution`), and roughness only lowers it;
/// - it saturates at grazing: `ratio * cos(theta)` falls from 80 deg to 89 deg and is below 0.75 at
///   89 deg. The across spread cannot shrink below O(a^2) (facets tilted both ways), so the footprint
///   never collapses to a line; the onset moves to smaller angles as a grows (cos(theta) ~ a).
#[test]
fn anisotropy_grows_then_saturates_below_inverse_cosine() {
    for alpha in [0.02, 0.05, 0.1, 0.3] {
        let ratio_cos = |theta_deg: f64| {
            let r = row_fine(deg(theta_deg), alpha);
            (r.along_sigma_rad / r.across_sigma_rad, deg(theta_deg).cos())
        };
        let mut prev = 0.0;
        for theta_deg in [15.0, 30.0, 45.0, 60.0, 75.0] {
            let (ratio, _) = ratio_cos(theta_deg);
            assert!(
                ratio > prev,
                "a {alpha}: ratio {ratio} not growing at {theta_deg} deg"
            );
            prev = ratio;
        }
        let t = GgxTable::compute(alpha, IOR).unwrap();
        for r in t.rows.iter().skip(1) {
            let theta = r.theta_rad.min(FRAC_PI_2 - GRAZING_EPS_RAD);
            let x = r.along_sigma_rad / r.across_sigma_rad * theta.cos();
            assert!(x <= 1.03, "a {alpha}: ratio * cos = {x} at {theta}");
        }
        let (r80, c80) = ratio_cos(80.0);
        let (r89, c89) = ratio_cos(89.0);
        println!(
            "a {alpha}: ratio*cos at 80 deg {:.3}, at 89 deg {:.3}",
            r80 * c80,
            r89 * c89
        );
        assert!(
            r89 * c89 < r80 * c80 && r89 * c89 < 0.75,
            "a {alpha}: not saturating"
        );
    }
}

// ------------------------------------------------------------------------------------------------
// Table mechanics.

#[test]
fn along_taps_are_sorted_and_straddle_the_mirror() {
    for alpha in [0.01, 0.05, 0.3, 1.0] {
        let t = GgxTable::compute(alpha, IOR).unwrap();
        assert_eq!(t.rows.len(), GGX_THETA_BINS);
        for (j, r) in t.rows.iter().enumerate() {
            assert_eq!(r.theta_rad, bin_theta(j));
            assert!(r.along_rad.windows(2).all(|w| w[0] < w[1]), "{r:?}");
            assert!(r.along_sigma_rad > 0.0 && r.across_sigma_rad > 0.0);
            // Away from normal incidence (where elevation folds at 90 deg) the taps lie on both sides
            // of the mirror direction.
            // (At grazing the horizon cuts the lower side off, so all taps may be positive.)
            if r.theta_rad > deg(20.0) && r.theta_rad < deg(75.0) && alpha <= 0.05 {
                assert!(
                    r.along_rad[0] < 0.0 && r.along_rad[GGX_ALONG_TAPS - 1] > 0.0,
                    "{r:?}"
                );
            }
        }
    }
}

#[test]
fn row_at_interpolates_between_bins() {
    let t = GgxTable::compute(0.1, IOR).unwrap();
    // At a bin it is that bin (theta_rad aside, which is the query).
    for j in [0, 17, GGX_THETA_BINS - 1] {
        assert_eq!(t.row_at(bin_theta(j)), t.rows[j]);
    }
    // Halfway between two bins it is the mean of both, taps still sorted.
    let (a, b) = (&t.rows[40], &t.rows[41]);
    let mid = t.row_at(0.5 * (a.theta_rad + b.theta_rad));
    assert!((mid.albedo - 0.5 * (a.albedo + b.albedo)).abs() < 1e-12);
    assert!((mid.across_sigma_rad - 0.5 * (a.across_sigma_rad + b.across_sigma_rad)).abs() < 1e-12);
    for k in 0..GGX_ALONG_TAPS {
        assert!((mid.along_rad[k] - 0.5 * (a.along_rad[k] + b.along_rad[k])).abs() < 1e-12);
    }
    assert!(mid.along_rad.windows(2).all(|w| w[0] < w[1]));
    // Clamping and NaN.
    assert_eq!(t.row_at(-1.0), t.row_at(0.0));
    assert_eq!(t.row_at(5.0).albedo, t.rows[GGX_THETA_BINS - 1].albedo);
    assert_eq!(t.row_at(f64::NAN), t.row_at(0.0));
    // Interpolation error against a direct evaluation is small below grazing (1.43 deg bins).
    for theta_deg in [33.3, 71.1, 84.2] {
        let direct = row(deg(theta_deg), 0.1);
        let interp = t.row_at(deg(theta_deg));
        assert!(
            (interp.albedo / direct.albedo - 1.0).abs() < 5e-3,
            "{theta_deg}"
        );
    }
}

#[test]
fn invalid_input_is_an_error_not_a_panic() {
    for alpha in [f64::NAN, -0.1, 1.0 + 1e-9, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            GgxTable::compute(alpha, IOR),
            Err(OpticsError::InvalidRoughness { .. })
        ));
        assert!(ggx_albedo_brute_force(0.5, alpha, IOR, true, 10, 0).is_nan());
    }
    for ior in [f64::NAN, 1.0, 0.5, -2.0, f64::INFINITY] {
        assert!(matches!(
            GgxTable::compute(0.1, ior),
            Err(OpticsError::InvalidIor { .. })
        ));
        assert!(ggx_albedo_brute_force(0.5, 0.1, ior, true, 10, 0).is_nan());
    }
    for theta in [f64::NAN, -0.1, 2.0] {
        assert!(ggx_albedo_brute_force(theta, 0.1, IOR, true, 10, 0).is_nan());
    }
    assert!(ggx_albedo_brute_force(0.5, 0.1, IOR, true, 0, 0).is_nan());
    // The extremes of the valid range work.
    assert!(GgxTable::compute(1.0, 1.0 + 1e-9).is_ok());
    assert!(GgxTable::compute(1e-12, 100.0).is_ok());
    let msg = GgxTable::compute(2.0, IOR).unwrap_err().to_string();
    assert!(msg.contains("roughness") && msg.contains('2'), "{msg}");
}

#[test]
fn perceptual_roughness_round_trips() {
    for r in [0.0, 0.1, 0.5, 0.9, 1.0] {
        let a = ggx_alpha_from_perceptual(r);
        assert!((a - r * r).abs() < 1e-15);
        assert!((perceptual_from_ggx_alpha(a) - r).abs() < 1e-15);
    }
    assert_eq!(ggx_alpha_from_perceptual(2.0), 1.0);
    assert_eq!(ggx_alpha_from_perceptual(-1.0), 0.0);
    assert_eq!(perceptual_from_ggx_alpha(-1.0), 0.0);
    assert!(ggx_alpha_from_perceptual(f64::NAN).is_nan());
}

#[test]
fn deterministic() {
    assert_eq!(GgxTable::compute(0.07, IOR), GgxTable::compute(0.07, IOR));
}

// ------------------------------------------------------------------------------------------------
// Measurements for docs/ggx.md (printed with --nocapture).

/// Error of the default point count against 65,536 points per bin, over all bins and several
/// roughnesses: E (relative), the along taps (relative to the along IQR) and the sigmas (relative).
#[test]
fn grid_convergence() {
    for n in [256, 512, GGX_SAMPLES_PER_BIN, 2048, 4096] {
        let (mut e_err, mut q_err, mut s_err): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for alpha in [0.02, 0.1, 0.3] {
            let t = GgxTable::compute_with_samples(alpha, IOR, n).unwrap();
            let fine = GgxTable::compute_with_samples(alpha, IOR, 65_536).unwrap();
            for (r, f) in t.rows.iter().zip(&fine.rows) {
                e_err = e_err.max((r.albedo / f.albedo - 1.0).abs());
                e_err = e_err.max((r.albedo_no_fresnel / f.albedo_no_fresnel - 1.0).abs());
                let iqr = f.along_sigma_rad * IQR_PER_SIGMA;
                for k in 0..GGX_ALONG_TAPS {
                    q_err = q_err.max((r.along_rad[k] - f.along_rad[k]).abs() / iqr);
                }
                s_err = s_err.max((r.along_sigma_rad / f.along_sigma_rad - 1.0).abs());
                s_err = s_err.max((r.across_sigma_rad / f.across_sigma_rad - 1.0).abs());
            }
        }
        println!(
            "{n:5} samples/bin: max rel E error {e_err:.2e}, max tap error {q_err:.2e} IQR, \
             max rel sigma error {s_err:.2e}"
        );
        if n == GGX_SAMPLES_PER_BIN {
            assert!(e_err < 1e-3, "{e_err}");
            assert!(q_err < 0.05, "{q_err}");
            assert!(s_err < 0.05, "{s_err}");
        }
    }
}

/// Time of one `compute` with the default grid (mean of 20) in this build profile. Reproduce with
/// `cargo test -p glossy-optics [--release] -- --nocapture ggx_compute_time`.
#[test]
fn ggx_compute_time() {
    let reps = 20;
    let start = Instant::now();
    for k in 0..reps {
        let t = GgxTable::compute(0.05 + 0.01 * k as f64, IOR);
        assert!(t.is_ok());
    }
    println!(
        "GgxTable::compute ({GGX_SAMPLES_PER_BIN} samples x {GGX_THETA_BINS} bins): {:?} per table",
        start.elapsed() / reps
    );
}

/// The rows at the reference notes' angles (for the comparison table in docs/ggx.md).
#[test]
fn print_reference_angles() {
    for alpha in [0.02, 0.05, 0.1] {
        for theta_deg in [40.0, 60.0, 70.0, 75.0, 80.0, 83.0, 85.0, 87.0, 88.0, 89.0] {
            let theta = deg(theta_deg);
            let r = row(theta, alpha);
            let (so, sm) = (theta.sin(), 1.0 / IQR_PER_SIGMA);
            println!(
                "a {alpha:4} theta {theta_deg:4}: F {:.4} E/F {:.3} along IQR {:.2} deg across IQR \
                 {:.2} deg (/sin theta: {:.2}) ratio {:.2} 1/cos {:.2} [{sm:.3}]",
                fresnel(theta),
                r.albedo / fresnel(theta),
                (r.along_sigma_rad * IQR_PER_SIGMA).to_degrees(),
                (r.across_sigma_rad * IQR_PER_SIGMA).to_degrees(),
                (r.across_sigma_rad * IQR_PER_SIGMA / so).to_degrees(),
                r.along_sigma_rad / r.across_sigma_rad,
                1.0 / theta.cos()
            );
        }
    }
}
