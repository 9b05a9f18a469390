//! Single-scatter GGX lobe of a rough dielectric floor, tabulated per incidence angle for the GPU.
//!
//! The paper blurs the mirror image with a cone of constant opening angle. A physically based floor
//! instead reflects into a GGX lobe whose energy and shape depend on the incidence angle `theta`:
//! masking removes energy at grazing angles, and the lobe is narrow across the plane of incidence
//! (`~ cos theta`) but not along it, which gives the vertical streaks of wet streets. [`GgxTable`]
//! tabulates, for one roughness and index of refraction, what a screen-space filter needs per `theta`:
//!
//! - the directional albedo `E` (with and without Fresnel), the energy the reflection carries;
//! - stratified along-streak tap offsets (quantiles of the elevation offset from the mirror direction);
//! - robust across- and along-streak spreads (IQR / 1.349).
//!
//! All of it is one deterministic quadrature over the distribution of visible normals (VNDF, Heitz 2018):
//! with VNDF sampling the estimator of `f_r cos / pdf` reduces to `F(o.m) G1(o)`, which is bounded by 1,
//! so a few thousand low-discrepancy points per bin already give errors far below 1 % (measured in
//! `docs/ggx.md`).
//! [`ggx_albedo_brute_force`] is an independent Monte Carlo oracle (direct BRDF evaluation, no microfacet
//! sampling) for the tests. Conventions: `z` is the floor normal, the eye direction `i` lies in the `x-z`
//! plane at `theta` from `z`, `y` is perpendicular to the plane of incidence.
//!
//! Formulas, sample counts, timings and a comparison with the reference notes: `docs/ggx.md`.

use crate::{fresnel_dielectric, OpticsError};
use std::f64::consts::{FRAC_PI_2, PI};

/// Incidence-angle bins of a [`GgxTable`]: `theta_j = j * (pi/2) / (GGX_THETA_BINS - 1)`,
/// `j = 0..N-1` (the last one is evaluated at `pi/2 - 1e-3` rad to stay finite).
pub const GGX_THETA_BINS: usize = 64;

/// Stratified taps along the streak: quantiles `(k + 0.5) / GGX_ALONG_TAPS` of the along-angle
/// distribution.
pub const GGX_ALONG_TAPS: usize = 8;

/// Low-discrepancy `(u1, u2)` points per incidence bin used by [`GgxTable::compute`] (VNDF samples per
/// bin). Chosen from the measured convergence in `docs/ggx.md` (albedo error ~1e-4 relative, taps and
/// sigmas within about 1 %, at a few ms per table in release).
pub const GGX_SAMPLES_PER_BIN: usize = 1024;

/// How far below `pi/2` the last bin is evaluated: at exactly grazing incidence `cos_i = 0` and the BRDF
/// normalisation `1 / cos_i` is singular (the albedo itself stays finite, but the sampling frame does not).
const GRAZING_EPS_RAD: f64 = 1e-3;

/// Robust sigma from an interquartile range: the IQR of a normal distribution is `1.349 sigma`.
const IQR_PER_SIGMA: f64 = 1.349;

/// The lobe at one incidence angle (one row of a [`GgxTable`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GgxRow {
    /// Incidence angle from the floor normal, radians (the nominal bin angle; for the last bin the
    /// values were evaluated at `pi/2 - 1e-3`). From [`GgxTable::row_at`]: the queried, clamped angle.
    pub theta_rad: f64,
    /// Directional albedo `E(theta, a)` of the reflection lobe: integral of `f_r cos(theta_o)` over the
    /// upper hemisphere, `f_r = F(dot(o, m)) D G / (4 cos_i cos_o)`, exact unpolarised dielectric Fresnel
    /// ([`fresnel_dielectric`]), separable Smith `G = G1(i) G1(o)` (what Mitsuba 3's
    /// roughplastic/roughconductor use). Outgoing directions below the horizon carry nothing.
    pub albedo: f64,
    /// The same with `F := 1` (the masking loss only; for metallic floors).
    pub albedo_no_fresnel: f64,
    /// Along-streak angular offsets in radians, at the quantiles `(k+0.5)/K` of the energy-weighted
    /// (weight `F*G1(o)` per VNDF sample) distribution of `elevation(o) - elevation(mirror direction)`,
    /// `elevation = asin(o.z)` with `z` the floor normal; POSITIVE towards the normal. Sorted ascending.
    pub along_rad: [f64; GGX_ALONG_TAPS],
    /// Across-streak angular spread in radians: energy-weighted IQR / 1.349 of `asin(o.y)` (`y` is
    /// perpendicular to the plane of incidence): the sigma of a Gaussian with that IQR.
    pub across_sigma_rad: f64,
    /// Same robust sigma (IQR / 1.349) for the along angle (for docs, debug views and tests).
    pub along_sigma_rad: f64,
}

/// The GGX lobe of one floor material at [`GGX_THETA_BINS`] incidence angles.
#[derive(Clone, Debug, PartialEq)]
pub struct GgxTable {
    /// GGX alpha (glTF perceptual roughness squared), in `[0, 1]`.
    pub alpha: f64,
    /// Index of refraction of the floor's dielectric coating (finite, `> 1`).
    pub ior: f64,
    /// One row per bin `theta_j = j * (pi/2) / (GGX_THETA_BINS - 1)`, `GGX_THETA_BINS` of them.
    pub rows: Vec<GgxRow>,
}

impl GgxTable {
    /// Tabulates the lobe for GGX alpha `alpha` in `[0, 1]` (glTF perceptual roughness squared) and
    /// index of refraction `ior` (finite, `> 1`).
    ///
    /// `alpha == 0` is exact: `albedo = F(theta)`, `albedo_no_fresnel = 1`, all angles 0. Otherwise each
    /// bin integrates over [`GGX_SAMPLES_PER_BIN`] points of a stratified golden-ratio lattice in the
    /// unit square mapped through VNDF sampling (Heitz 2018), so the result is deterministic (no RNG
    /// state).
    ///
    /// Errors: [`OpticsError::InvalidRoughness`] for NaN, negative or `> 1` alpha,
    /// [`OpticsError::InvalidIor`] for a non-finite or `<= 1` index of refraction.
    pub fn compute(alpha: f64, ior: f64) -> Result<Self, OpticsError> {
        Self::compute_with_samples(alpha, ior, GGX_SAMPLES_PER_BIN)
    }

    /// [`GgxTable::compute`] with a chosen number of points per bin (at least 4); the convergence study
    /// and the tests use it to measure the error of the default [`GGX_SAMPLES_PER_BIN`].
    pub fn compute_with_samples(
        alpha: f64,
        ior: f64,
        samples_per_bin: usize,
    ) -> Result<Self, OpticsError> {
        validate(alpha, ior)?;
        let n = samples_per_bin.max(4);
        let disk = DiskGrid::new(n);
        let mut scratch = Scratch::with_capacity(n);
        let rows = (0..GGX_THETA_BINS)
            .map(|j| {
                let theta_rad = bin_theta(j);
                let eval_theta = theta_rad.min(FRAC_PI_2 - GRAZING_EPS_RAD);
                let mut row = if alpha == 0.0 {
                    mirror_row(eval_theta, ior)
                } else {
                    lobe_row(eval_theta, alpha, ior, &disk, &mut scratch)
                };
                row.theta_rad = theta_rad;
                row
            })
            .collect();
        Ok(Self { alpha, ior, rows })
    }

    /// Linear interpolation between bins at an incidence angle (clamped to `[0, pi/2]`; NaN is treated
    /// as 0). Every field is interpolated, so the along taps stay sorted (a convex combination of two
    /// ascending arrays is ascending); `theta_rad` of the result is the clamped query.
    pub fn row_at(&self, theta_rad: f64) -> GgxRow {
        let theta = if theta_rad.is_nan() {
            0.0
        } else {
            theta_rad.clamp(0.0, FRAC_PI_2)
        };
        let n = self.rows.len();
        if n == 0 {
            // Only reachable for a hand-built empty table; a mirror-like neutral row beats a panic.
            return GgxRow {
                theta_rad: theta,
                albedo: fresnel_dielectric(theta.cos(), self.ior),
                albedo_no_fresnel: 1.0,
                along_rad: [0.0; GGX_ALONG_TAPS],
                across_sigma_rad: 0.0,
                along_sigma_rad: 0.0,
            };
        }
        let x = theta / FRAC_PI_2 * (n - 1) as f64;
        let j = (x.floor() as usize).min(n.saturating_sub(2));
        let t = (x - j as f64).clamp(0.0, 1.0);
        let (a, b) = (&self.rows[j], &self.rows[(j + 1).min(n - 1)]);
        let lerp = |p: f64, q: f64| p + (q - p) * t;
        let mut along_rad = [0.0; GGX_ALONG_TAPS];
        for (k, v) in along_rad.iter_mut().enumerate() {
            *v = lerp(a.along_rad[k], b.along_rad[k]);
        }
        GgxRow {
            theta_rad: theta,
            albedo: lerp(a.albedo, b.albedo),
            albedo_no_fresnel: lerp(a.albedo_no_fresnel, b.albedo_no_fresnel),
            along_rad,
            across_sigma_rad: lerp(a.across_sigma_rad, b.across_sigma_rad),
            along_sigma_rad: lerp(a.along_sigma_rad, b.along_sigma_rad),
        }
    }
}

/// glTF's perceptual roughness to GGX alpha: `a = r^2` (`r` clamped into `[0, 1]` as glTF does; NaN
/// stays NaN, which [`GgxTable::compute`] then rejects).
pub fn ggx_alpha_from_perceptual(r: f64) -> f64 {
    let r = r.clamp(0.0, 1.0);
    r * r
}

/// GGX alpha back to glTF's perceptual roughness: `r = sqrt(a)` (`a` clamped into `[0, 1]`; NaN stays
/// NaN).
pub fn perceptual_from_ggx_alpha(a: f64) -> f64 {
    a.clamp(0.0, 1.0).sqrt()
}

/// The bin angle `theta_j` of row `j`.
fn bin_theta(j: usize) -> f64 {
    j as f64 * FRAC_PI_2 / (GGX_THETA_BINS - 1) as f64
}

fn validate(alpha: f64, ior: f64) -> Result<(), OpticsError> {
    // `!(0..=1).contains` is also true for NaN, which must be rejected too.
    if !(0.0..=1.0).contains(&alpha) {
        return Err(OpticsError::InvalidRoughness { alpha });
    }
    if !ior.is_finite() || ior <= 1.0 {
        return Err(OpticsError::InvalidIor { ior });
    }
    Ok(())
}

/// The exact `a = 0` row: a perfect mirror reflects `F(theta)` into the mirror direction, no masking.
fn mirror_row(theta: f64, ior: f64) -> GgxRow {
    GgxRow {
        theta_rad: theta,
        albedo: fresnel_dielectric(theta.cos(), ior),
        albedo_no_fresnel: 1.0,
        along_rad: [0.0; GGX_ALONG_TAPS],
        across_sigma_rad: 0.0,
        along_sigma_rad: 0.0,
    }
}

/// GGX normal distribution `D(m) = a^2 / (pi ((a^2 - 1) cos^2 + 1)^2)` of the half-vector's cosine.
/// The VNDF quadrature never evaluates D (it cancels), but the tests check that this D and [`smith_g1`]
/// belong together (normalisation, masking identity), which is what the quadrature relies on.
#[cfg_attr(not(test), allow(dead_code))]
fn ggx_d(alpha: f64, cos_m: f64) -> f64 {
    if cos_m <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let t = (a2 - 1.0) * cos_m * cos_m + 1.0;
    a2 / (PI * t * t)
}

/// Smith masking of the isotropic GGX, `G1(v) = 2 / (1 + sqrt(1 + a^2 tan^2 theta_v))`, 0 below the
/// horizon. (The facet-side test `v.m > 0` holds by construction for reflection: `o.m = i.m > 0`.)
fn smith_g1(alpha: f64, cos_v: f64) -> f64 {
    if cos_v <= 0.0 {
        return 0.0;
    }
    let c2 = cos_v * cos_v;
    // a^2 tan^2 = a^2 (1 - c^2) / c^2, written so that cos_v = 1 gives exactly G1 = 1.
    let a2t2 = alpha * alpha * (1.0 - c2).max(0.0) / c2;
    2.0 / (1.0 + (1.0 + a2t2).sqrt())
}

/// The stratified points of the unit square (radially warped, see [`RADIAL_WARP`]), already mapped to
/// the unit disk (`t1 = r cos phi`,
/// `t2 = r sin phi`, `r = sqrt(u1)`, `phi = 2 pi u2`) and with `sqrt(1 - t1^2)`: the part of Heitz's VNDF
/// sampling that does not depend on the view, computed once per table instead of once per bin.
struct DiskGrid {
    t1: Vec<f64>,
    t2: Vec<f64>,
    root: Vec<f64>,
    /// Quadrature weight of each point (`du1/dv` of the radial warp below).
    weight: Vec<f64>,
}

/// Exponent of the radial warp `u1 = 1 - (1 - v)^p` of the lattice (`v` at the strata midpoints).
/// The VNDF maps `u1 -> 1` to the steep facets of GGX's heavy tail, and those are the ones that reflect
/// below the horizon: at normal incidence and a = 0.1 the whole 1 % masking loss comes from the last
/// 1 % of `u1`, which an unwarped 32 x 32 grid never reaches (measured: 1.2 % albedo error, against
/// 2e-4 with the warp). With `p = 3` the outermost point sits at `1 - u1 = (1/2n)^3`.
const RADIAL_WARP: i32 = 3;

impl DiskGrid {
    fn new(samples: usize) -> Self {
        let n = samples;
        let (mut t1, mut t2, mut root, mut weight) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for k in 0..n {
            // Golden-ratio rank-1 lattice: v at the midpoints of n equal strata, u2 = frac((k + 1/2) / phi).
            // Unlike a square grid, every point has its own radius, so a quantity that depends on the
            // radius only (the along angle at normal incidence does) still gets n distinct values and
            // its quantiles resolve to 1/n instead of 1/sqrt(n).
            let v = (k as f64 + 0.5) / n as f64;
            let u2 = ((k as f64 + 0.5) * INV_GOLDEN).fract();
            let u1 = 1.0 - (1.0 - v).powi(RADIAL_WARP);
            weight.push(RADIAL_WARP as f64 * (1.0 - v).powi(RADIAL_WARP - 1));
            let r = u1.sqrt();
            // Only the half disk t1 >= 0 (phi in (-pi/2, pi/2)): T1 is the y axis, and the lobe is
            // mirror-symmetric in y, so the other half repeats every along value and weight with o.y
            // negated. Sampling one half with n points is as accurate as the whole disk with 2n.
            let (s, c) = (PI * (u2 - 0.5)).sin_cos();
            let x = r * c;
            t1.push(x);
            t2.push(r * s);
            root.push((1.0 - x * x).max(0.0).sqrt());
        }
        Self {
            t1,
            t2,
            root,
            weight,
        }
    }
}

/// `1 / phi`, the golden ratio's inverse: the most irrational rotation, hence the most even lattice.
const INV_GOLDEN: f64 = 0.618_033_988_749_894_8;

/// Reused per-bin buffers of (value, weight) pairs for the weighted quantiles.
struct Scratch {
    along: Vec<(f64, f64)>,
    across: Vec<(f64, f64)>,
}

impl Scratch {
    fn with_capacity(n: usize) -> Self {
        Self {
            along: Vec::with_capacity(n),
            across: Vec::with_capacity(n),
        }
    }
}

/// One bin: VNDF quadrature of `E = E_vndf[F(o.m) G1(o)]` and the weighted along/across distributions.
fn lobe_row(theta: f64, alpha: f64, ior: f64, disk: &DiskGrid, s: &mut Scratch) -> GgxRow {
    let (sin_i, cos_i) = theta.sin_cos();
    let wi = [sin_i, 0.0, cos_i];
    let mirror_elevation = FRAC_PI_2 - theta;
    // Heitz 2018, section 4: the view in the hemisphere configuration (stretched by alpha), and the
    // orthonormal basis (T1, T2) around it. The view lies in the x-z plane, so Vh.y = 0.
    let vh = normalize([alpha * wi[0], 0.0, wi[2]]);
    // T1 = (-Vh.y, Vh.x, 0) / |.| = (0, 1, 0); T2 = Vh x T1 = (-Vh.z, 0, Vh.x). At normal incidence
    // Heitz picks T1 = x; any tangent frame is valid there (the VNDF is rotation-symmetric), and keeping
    // T1 = y keeps the half-disk symmetry argument of `DiskGrid` true at every theta.
    let (t1_dir, t2_dir) = ([0.0, 1.0, 0.0], [-vh[2], 0.0, vh[0]]);
    let blend = 0.5 * (1.0 + vh[2]);

    s.along.clear();
    s.across.clear();
    let (mut sum_f, mut sum_nf, mut sum_w) = (0.0, 0.0, 0.0);
    for k in 0..disk.t1.len() {
        let dens = disk.weight[k];
        sum_w += dens;
        let t1 = disk.t1[k];
        // Warp the disk's lower half so that the projected-area density of visible normals is matched.
        let t2 = (1.0 - blend) * disk.root[k] + blend * disk.t2[k];
        let tz = (1.0 - t1 * t1 - t2 * t2).max(0.0).sqrt();
        let nh = [
            t1 * t1_dir[0] + t2 * t2_dir[0] + tz * vh[0],
            t1 * t1_dir[1] + t2 * t2_dir[1] + tz * vh[1],
            t1 * t1_dir[2] + t2 * t2_dir[2] + tz * vh[2],
        ];
        // Unstretch back to the ellipsoid configuration: the microfacet normal m.
        let m = normalize([alpha * nh[0], alpha * nh[1], nh[2].max(0.0)]);
        let i_dot_m = wi[0] * m[0] + wi[2] * m[2];
        if i_dot_m <= 0.0 {
            // Measure zero for exact VNDF samples; only rounding at the disk's rim gets here.
            continue;
        }
        let o = [
            2.0 * i_dot_m * m[0] - wi[0],
            2.0 * i_dot_m * m[1],
            2.0 * i_dot_m * m[2] - wi[2],
        ];
        // With VNDF sampling, f_r cos_o / pdf(o) = F(i.m) G1(o): D, G1(i), cos_i and the 4 (i.m) Jacobian
        // cancel. Below the horizon G1(o) = 0: those directions carry nothing.
        let g1o = smith_g1(alpha, o[2]);
        if g1o <= 0.0 {
            continue;
        }
        let w = dens * fresnel_dielectric(i_dot_m, ior) * g1o;
        sum_f += w;
        sum_nf += dens * g1o;
        // Quantiles commute with the monotone asin, so the distributions are kept in o.z and o.y and
        // only the ten quantiles are converted (two asin per sample were a third of the time).
        s.along.push((o[2], w));
        s.across.push((o[1].abs(), w));
    }
    // G1(i) is already inside the VNDF's normalisation (D_i(m) = G1(i) max(0, i.m) D(m) / cos_i
    // integrates to 1 over m), so E is the weighted mean of F G1(o) over the points. Dividing by the sum
    // of the weights instead of N^2 makes the rule exact for a constant integrand.
    let albedo = sum_f / sum_w;
    let albedo_no_fresnel = sum_nf / sum_w;

    sort_by_value(&mut s.along);
    sort_by_value(&mut s.across);
    let angle = |v: &[(f64, f64)], q: f64| weighted_quantile(v, q).clamp(-1.0, 1.0).asin();
    let along = |q: f64| angle(&s.along, q) - mirror_elevation;
    let mut along_rad = [0.0; GGX_ALONG_TAPS];
    for (k, v) in along_rad.iter_mut().enumerate() {
        *v = along((k as f64 + 0.5) / GGX_ALONG_TAPS as f64);
    }
    GgxRow {
        theta_rad: theta,
        albedo,
        albedo_no_fresnel,
        along_rad,
        // Symmetric in y: the quartiles of asin(o.y) are -+ the median of asin|o.y|.
        across_sigma_rad: 2.0 * angle(&s.across, 0.5) / IQR_PER_SIGMA,
        along_sigma_rad: (along(0.75) - along(0.25)) / IQR_PER_SIGMA,
    }
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / len, v[1] / len, v[2] / len]
}

fn sort_by_value(v: &mut [(f64, f64)]) {
    v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
}

/// Quantile `q` of a weighted sample sorted by value. Each sample's weight is centred on its value
/// (cumulative weight at sample `i` = weights before it + half its own), and the quantile is linearly
/// interpolated between neighbouring samples: a smooth estimate instead of a step function, so the
/// quantiles of a stratified point set converge quickly and move continuously with `theta` and `alpha`.
pub(crate) fn weighted_quantile(sorted: &[(f64, f64)], q: f64) -> f64 {
    let total: f64 = sorted.iter().map(|p| p.1).sum();
    if sorted.is_empty() || total <= 0.0 {
        return 0.0;
    }
    let target = q.clamp(0.0, 1.0) * total;
    let mut before = 0.0;
    let mut prev: Option<(f64, f64)> = None; // (centred cumulative weight, value)
    for &(value, w) in sorted {
        let centre = before + 0.5 * w;
        if centre >= target {
            return match prev {
                Some((pc, pv)) if centre > pc => pv + (value - pv) * (target - pc) / (centre - pc),
                _ => value,
            };
        }
        prev = Some((centre, value));
        before += w;
    }
    sorted[sorted.len() - 1].0
}

// ---------------------------------------------------------------------------------------------------
// Independent oracle.

/// splitmix64 (Steele, Lea, Flood 2014): a tiny, well-mixed PRNG for the oracle, so the crate needs no
/// `rand` dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Share of the oracle's samples drawn uniformly over the whole upper hemisphere; the rest are uniform
/// in an ellipse around the mirror direction. The hemisphere part keeps the estimator unbiased everywhere
/// (the mixture pdf is positive on the whole hemisphere); the ellipse only reduces the variance.
const ORACLE_HEMISPHERE_SHARE: f64 = 0.25;
/// Along-streak half-width of the oracle's ellipse (tangent of the angle from the mirror direction) in
/// units of alpha, capped at 3 (72 deg). 10 alpha covers slopes up to about 5 alpha, i.e. all but about
/// 4 % of the GGX slope distribution; the heavy tail beyond comes from the hemisphere part.
const ORACLE_ELLIPSE_PER_ALPHA: f64 = 10.0;

/// One weighted sample of the oracle: the outgoing direction and `f_r cos_o / pdf(o)` (read by the
/// lobe-shape tests, which weight the oracle's directions).
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) struct OracleSample {
    pub o: [f64; 3],
    pub weight: f64,
}

/// Brute-force Monte Carlo over outgoing directions, evaluating the BRDF directly (no microfacet
/// sampling, no VNDF): calls `visit` for every sample with its estimator weight `f_r cos_o / pdf`.
/// Returns the mean and its standard error. NaN for invalid input or `samples == 0`.
pub(crate) fn brute_force_visit(
    theta_rad: f64,
    alpha: f64,
    ior: f64,
    fresnel: bool,
    samples: u32,
    seed: u64,
    mut visit: impl FnMut(OracleSample),
) -> (f64, f64) {
    if validate(alpha, ior).is_err() || !(0.0..=FRAC_PI_2).contains(&theta_rad) || samples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let theta = theta_rad.min(FRAC_PI_2 - GRAZING_EPS_RAD);
    let (sin_i, cos_i) = theta.sin_cos();
    if alpha == 0.0 {
        // A delta lobe cannot be hit by sampling directions; its albedo is known exactly.
        let e = if fresnel {
            fresnel_dielectric(cos_i, ior)
        } else {
            1.0
        };
        return (e, 0.0);
    }
    let wi = [sin_i, 0.0, cos_i];
    // Frame around the mirror direction r: r, an in-plane tangent, and y.
    let r = [-sin_i, 0.0, cos_i];
    let t = [cos_i, 0.0, sin_i];
    // An ellipse in the plane tangent to r (gnomonic: o = normalize(r + x t + z y)), narrower across by
    // max(cos theta, 3a): the across spread shrinks like cos theta and saturates at O(a^2), so an
    // isotropic cap would be almost empty at grazing angles (measured: 1.1 % standard error at 89 deg,
    // a = 0.02, with 4e6 samples).
    let ell_t = (ORACLE_ELLIPSE_PER_ALPHA * alpha).min(3.0);
    let ell_y = ell_t * cos_i.max(3.0 * alpha).min(1.0);
    let ell_area = PI * ell_t * ell_y;
    let hemi_pdf = 1.0 / (2.0 * PI);

    // The oracle's own D and G1, in the tan-theta / Lambda form (Walter et al. 2007), not the
    // functions the table uses, so a slip in either shows up as a disagreement.
    let a2 = alpha * alpha;
    let d_tan = |cos_m: f64| {
        if cos_m <= 0.0 {
            return 0.0;
        }
        let c2 = cos_m * cos_m;
        let tan2 = (1.0 - c2) / c2;
        let k = 1.0 + tan2 / a2;
        1.0 / (PI * a2 * c2 * c2 * k * k)
    };
    let lambda = |cos_v: f64| {
        let c2 = cos_v * cos_v;
        let tan2 = (1.0 - c2) / c2;
        0.5 * (-1.0 + (1.0 + a2 * tan2).sqrt())
    };
    let g1_i = 1.0 / (1.0 + lambda(cos_i));

    let mut rng = SplitMix64(seed ^ 0xD1B5_4A32_D192_ED03);
    let (mut sum, mut sum2) = (0.0, 0.0);
    for _ in 0..samples {
        let pick = rng.next_f64();
        let (u1, u2) = (rng.next_f64(), rng.next_f64());
        let o = if pick < ORACLE_HEMISPHERE_SHARE {
            // Uniform on the upper hemisphere: z uniform in (0, 1].
            let z = 1.0 - u1;
            let s = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * u2;
            [s * phi.cos(), s * phi.sin(), z]
        } else {
            // Uniform in the ellipse.
            let rad = u1.sqrt();
            let (sp, cp) = (2.0 * PI * u2).sin_cos();
            let (x, z) = (rad * cp * ell_t, rad * sp * ell_y);
            normalize([r[0] + x * t[0], z, r[2] + x * t[2]])
        };
        let mut weight = 0.0;
        if o[2] > 0.0 {
            // The ellipse's density in solid angle: uniform 1/area in the tangent plane times the
            // gnomonic Jacobian 1/(o.r)^3; zero outside the ellipse and behind the tangent plane.
            let o_dot_r = o[0] * r[0] + o[2] * r[2];
            let ell_pdf = if o_dot_r > 0.0 {
                let x = (o[0] * t[0] + o[2] * t[2]) / o_dot_r;
                let z = o[1] / o_dot_r;
                if (x / ell_t).powi(2) + (z / ell_y).powi(2) <= 1.0 {
                    1.0 / (ell_area * o_dot_r.powi(3))
                } else {
                    0.0
                }
            } else {
                0.0
            };
            let pdf =
                ORACLE_HEMISPHERE_SHARE * hemi_pdf + (1.0 - ORACLE_HEMISPHERE_SHARE) * ell_pdf;
            let h = normalize([wi[0] + o[0], wi[1] + o[1], wi[2] + o[2]]);
            let i_dot_h = wi[0] * h[0] + wi[2] * h[2];
            let f = if fresnel {
                fresnel_dielectric(i_dot_h, ior)
            } else {
                1.0
            };
            let g = g1_i / (1.0 + lambda(o[2]));
            let brdf = f * d_tan(h[2]) * g / (4.0 * cos_i * o[2]);
            weight = brdf * o[2] / pdf;
        }
        sum += weight;
        sum2 += weight * weight;
        visit(OracleSample { o, weight });
    }
    let n = samples as f64;
    let mean = sum / n;
    let var = (sum2 / n - mean * mean).max(0.0);
    (mean, (var / n).sqrt())
}

/// An independent Monte Carlo estimate of the directional albedo `E` (the tests' oracle).
///
/// Brute force over outgoing directions: a seeded splitmix64 draws `o` uniformly over the upper
/// hemisphere (a quarter of the samples) or uniformly in an ellipse around the mirror direction (the
/// rest; in the tangent plane, half-widths `min(10 alpha, 3)` along and that times
/// `max(cos theta, 3 alpha)` across), and the BRDF `F D G1(i) G1(o) / (4 cos_i cos_o)` is evaluated
/// directly, divided by the mixture pdf. The ellipse is only variance reduction: pure hemisphere
/// sampling would need ~10^8 samples for 1 % at `alpha = 0.02`. Nothing here shares code with the VNDF
/// quadrature of [`GgxTable::compute`] except [`fresnel_dielectric`].
///
/// `fresnel = false` sets `F := 1`. `alpha == 0` returns the exact mirror value. Invalid input (alpha
/// outside `[0, 1]`, bad `ior`, `theta_rad` outside `[0, pi/2]`, NaN, `samples == 0`) returns NaN.
/// Like the table, `theta_rad` above `pi/2 - 1e-3` is evaluated at `pi/2 - 1e-3`.
pub fn ggx_albedo_brute_force(
    theta_rad: f64,
    alpha: f64,
    ior: f64,
    fresnel: bool,
    samples: u32,
    seed: u64,
) -> f64 {
    brute_force_visit(theta_rad, alpha, ior, fresnel, samples, seed, |_| {}).0
}

#[cfg(test)]
mod tests;
