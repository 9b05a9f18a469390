//! Physically based lighting of glTF materials (issue 20), the CPU half: the diffuse
//! irradiance of an environment as 9 spherical-harmonic coefficients, the split-sum BRDF
//! table of the specular term, and the uniforms scene.wgsl reads them and the scene's
//! `KHR_lights_punctual` lights from.
//!
//! Irradiance: Ramamoorthi and Hanrahan 2001, "An Efficient Representation for Irradiance
//! Environment Maps": the radiance projected onto the 9 real SH basis functions of bands 0-2,
//! each band scaled by the clamped cosine's coefficient `A_l` (pi, 2pi/3, pi/4). The paper
//! bounds the error of the irradiance at 9 % worst case, 3 % on average, for any lighting.
//! The coefficients here are also divided by pi, so scene.wgsl's sum is directly the radiance
//! a white Lambertian surface reflects (`albedo * E / pi`).
//!
//! Specular: Karis 2013, "Real Shading in Unreal Engine 4": the prefiltered environment
//! (glossy-reflect's map at the lobe's alpha) times `F0 * A + B`, with `A` and `B` the scale
//! and bias of the directional albedo of the GGX lobe. They are tabulated here once per
//! renderer by importance sampling and read with bilinear filtering from a uniform buffer. A
//! table rather than Karis' mobile fit ("Physically Based Shading on Mobile", 2014), because
//! the table is the same GGX model the punctual lights use, height-correlated Smith term
//! included, while the fit was made to UE4's table (Schlick-Smith masking) with a form linear
//! in roughness: against this table it is off by up to 0.2 in A for smooth surfaces
//! (perceptual roughness 0.15, n.v 0.5 to 1, where the fit gives A = 0.92 and the integral
//! 1.0), a fifth of a polished surface's environment reflection. The table costs
//! 32 x 32 x 512 samples once per renderer (milliseconds) and 8 KiB of uniforms.

use crate::environment::EquirectTexels;
use glam::Vec3;
use glossy_scene::{Light, LightKind, MAX_LIGHTS};

/// Side of the split-sum table: n·v along a row, perceptual roughness down the columns.
pub const BRDF_LUT_SIZE: usize = 32;
/// Importance samples per table entry (the table's Monte Carlo noise is about
/// `1 / sqrt(BRDF_LUT_SAMPLES)` of a term's spread; a low-discrepancy sequence does better).
pub const BRDF_LUT_SAMPLES: u32 = 512;

/// The real SH basis of bands 0-2 at unit direction `d`, in the order scene.wgsl sums them.
fn sh_basis(d: Vec3) -> [f32; 9] {
    [
        0.282_095,
        0.488_603 * d.y,
        0.488_603 * d.z,
        0.488_603 * d.x,
        1.092_548 * d.x * d.y,
        1.092_548 * d.y * d.z,
        0.315_392 * (3.0 * d.z * d.z - 1.0),
        1.092_548 * d.x * d.z,
        0.546_274 * (d.x * d.x - d.y * d.y),
    ]
}

/// Fewest samples (columns, rows) the SH projection takes of a map.
const SH_MIN_SAMPLES: [usize; 2] = [256, 128];

/// The band (0, 1 or 2) of each of the 9 basis functions.
const SH_BAND: [usize; 9] = [0, 1, 1, 1, 2, 2, 2, 2, 2];

/// The diffuse irradiance of an environment, divided by pi, as 9 SH coefficients (linear
/// RGB) in the map's own frame (unrotated, intensity 1: scene.wgsl applies both as
/// environment.wgsl does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrradianceSh {
    /// Coefficient `k` of basis function `k` (see [`IrradianceSh::radiance`]).
    pub coefficients_rgb: [[f32; 3]; 9],
}

impl IrradianceSh {
    /// Projects every texel of `texels` (weighted by its solid angle) and applies the cosine
    /// convolution. Non-finite texels count as black.
    pub fn from_texels(texels: &EquirectTexels) -> Self {
        let (w, h) = (texels.width_px as usize, texels.height_px as usize);
        let mut sum = [[0.0f64; 3]; 9];
        if w == 0 || h == 0 || texels.rgba_linear.len() < w * h * 4 {
            return Self::from_sums(&sum);
        }
        // A small map (a constant colour is 4 x 2) is integrated at SH_MIN_SAMPLES, each
        // texel sampled several times as the constant it stands for: at 2 rows the texel
        // centres alone would alias band 2 by 15 %.
        let (sub_x, sub_y) = (SH_MIN_SAMPLES[0].div_ceil(w), SH_MIN_SAMPLES[1].div_ceil(h));
        let (columns, rows) = (w * sub_x, h * sub_y);
        let d_phi = std::f64::consts::TAU / columns as f64;
        let d_theta = std::f64::consts::PI / rows as f64;
        let azimuths: Vec<(f32, f32)> = (0..columns)
            .map(|x| ((x as f64 + 0.5) * d_phi).sin_cos())
            .map(|(s, c)| (s as f32, c as f32))
            .collect();
        for y in 0..rows {
            let theta = (y as f64 + 0.5) * d_theta;
            // The row's exact solid angle per sample, dphi (cos theta0 - cos theta1).
            let band = (y as f64 * d_theta).cos() - ((y + 1) as f64 * d_theta).cos();
            let solid_angle = (d_phi * band) as f32;
            let (sin_theta, cos_theta) = (theta.sin() as f32, theta.cos() as f32);
            let texel_row = (y / sub_y) * w;
            let mut row_sum = [[0.0f32; 3]; 9];
            for (x, &(sin_phi, cos_phi)) in azimuths.iter().enumerate() {
                let i = (texel_row + x / sub_x) * 4;
                let texel = &texels.rgba_linear[i..i + 3];
                // environment.wgsl's mapping: u = atan2(x, -z) / 2pi, v = acos(y) / pi.
                let d = Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi);
                let rgb =
                    [texel[0], texel[1], texel[2]].map(|c| if c.is_finite() { c } else { 0.0 });
                for (k, basis) in sh_basis(d).into_iter().enumerate() {
                    for c in 0..3 {
                        row_sum[k][c] += rgb[c] * basis;
                    }
                }
            }
            for k in 0..9 {
                for c in 0..3 {
                    sum[k][c] += f64::from(row_sum[k][c] * solid_angle);
                }
            }
        }
        Self::from_sums(&sum)
    }

    /// The radiance projections `sum` convolved with the clamped cosine, over pi.
    fn from_sums(sum: &[[f64; 3]; 9]) -> Self {
        // A_l / pi for bands 0, 1, 2.
        let band_scale = [1.0, 2.0 / 3.0, 0.25];
        let mut coefficients_rgb = [[0.0f32; 3]; 9];
        for k in 0..9 {
            for c in 0..3 {
                coefficients_rgb[k][c] = (sum[k][c] * band_scale[SH_BAND[k]]) as f32;
            }
        }
        Self { coefficients_rgb }
    }

    /// Radiance a white Lambertian surface with unit normal `n` (map frame) reflects:
    /// irradiance / pi, clamped at zero (ringing can dip below it).
    pub fn radiance(&self, n: Vec3) -> [f32; 3] {
        let basis = sh_basis(n);
        let mut rgb = [0.0f32; 3];
        for (coefficient, b) in self.coefficients_rgb.iter().zip(basis) {
            for (out, c) in rgb.iter_mut().zip(coefficient) {
                *out += c * b;
            }
        }
        rgb.map(|c| c.max(0.0))
    }
}

/// Radical inverse in base 2: the second coordinate of the Hammersley point set.
fn radical_inverse(i: u32) -> f32 {
    i.reverse_bits() as f32 * (1.0 / 4_294_967_296.0)
}

/// The height-correlated Smith visibility `G / (4 n·l n·v)` of GGX alpha `alpha` (what
/// scene.wgsl's punctual lights use).
fn visibility_ggx(n_dot_l: f32, n_dot_v: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let ggx_v = n_dot_l * (n_dot_v * n_dot_v * (1.0 - a2) + a2).sqrt();
    let ggx_l = n_dot_v * (n_dot_l * n_dot_l * (1.0 - a2) + a2).sqrt();
    let sum = ggx_v + ggx_l;
    if sum > 0.0 {
        0.5 / sum
    } else {
        0.0
    }
}

/// The split-sum scale and bias (`A`, `B`) at `n_dot_v` and perceptual roughness
/// `perceptual`: the GGX lobe's directional albedo is `F0 * A + B` (Schlick's Fresnel).
pub fn split_sum(n_dot_v: f32, perceptual: f32, samples: u32) -> [f32; 2] {
    let alpha = perceptual * perceptual;
    let v = Vec3::new((1.0 - n_dot_v * n_dot_v).max(0.0).sqrt(), 0.0, n_dot_v);
    let (mut a, mut b) = (0.0f64, 0.0f64);
    for i in 0..samples {
        let (u1, u2) = ((i as f32 + 0.5) / samples as f32, radical_inverse(i));
        // Sample the half vector from the GGX distribution (n = +z).
        let phi = std::f32::consts::TAU * u1;
        let cos_theta = ((1.0 - u2) / (1.0 + (alpha * alpha - 1.0) * u2)).sqrt();
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let h = Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta);
        let v_dot_h = v.dot(h);
        let l = 2.0 * v_dot_h * h - v;
        if l.z <= 0.0 || v_dot_h <= 0.0 {
            continue;
        }
        // f cos / pdf with pdf(l) = D n·h / (4 v·h): the distribution cancels.
        let weight = 4.0 * visibility_ggx(l.z, n_dot_v, alpha) * l.z * v_dot_h / h.z;
        let fresnel = (1.0 - v_dot_h).powi(5);
        a += f64::from((1.0 - fresnel) * weight);
        b += f64::from(fresnel * weight);
    }
    [(a / samples as f64) as f32, (b / samples as f64) as f32]
}

/// The split-sum table, entry `j * BRDF_LUT_SIZE + i` at the centres n·v = (i + 0.5) / size,
/// perceptual roughness (j + 0.5) / size.
pub fn brdf_lut() -> Vec<[f32; 2]> {
    let size = BRDF_LUT_SIZE as f32;
    (0..BRDF_LUT_SIZE * BRDF_LUT_SIZE)
        .map(|k| {
            let (i, j) = (k % BRDF_LUT_SIZE, k / BRDF_LUT_SIZE);
            split_sum(
                (i as f32 + 0.5) / size,
                (j as f32 + 0.5) / size,
                BRDF_LUT_SAMPLES,
            )
        })
        .collect()
}

/// Keep in sync with `BrdfLut` in scene.wgsl: two table entries per vec4 (A, B, A, B).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BrdfLutUniforms {
    texels: [[f32; 4]; BRDF_LUT_SIZE * BRDF_LUT_SIZE / 2],
}
const _: () = assert!(size_of::<BrdfLutUniforms>() == 8192);

impl BrdfLutUniforms {
    /// The packed [`brdf_lut`].
    pub(crate) fn new() -> Self {
        let lut = brdf_lut();
        let mut texels = [[0.0; 4]; BRDF_LUT_SIZE * BRDF_LUT_SIZE / 2];
        for (texel, pair) in texels.iter_mut().zip(lut.chunks_exact(2)) {
            *texel = [pair[0][0], pair[0][1], pair[1][0], pair[1][1]];
        }
        Self { texels }
    }
}

/// Keep in sync with `SceneLight` in scene.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuLight {
    /// rgb: colour times intensity (cd, or lux for directional); w: kind (0 directional,
    /// 1 point, 2 spot).
    radiance: [f32; 4],
    /// xyz: world position in metres; w: range in metres (0: unbounded).
    position_range: [f32; 4],
    /// xyz: unit world direction the light travels; w unused.
    direction: [f32; 4],
    /// x, y: scale and offset of the spot's smooth cone falloff in cos(angle); zw unused.
    cone: [f32; 4],
}

impl GpuLight {
    pub(crate) fn new(light: &Light) -> Self {
        let rgb = |intensity: f32, kind: f32| {
            let [r, g, b] = light.color_linear.map(|c| c * intensity);
            [r, g, b, kind]
        };
        let point = |p: Vec3, range_m: Option<f32>| [p.x, p.y, p.z, range_m.unwrap_or(0.0)];
        let direction = |d: Vec3| [d.x, d.y, d.z, 0.0];
        match light.kind {
            LightKind::Directional {
                intensity_lux,
                direction_world,
            } => Self {
                radiance: rgb(intensity_lux, 0.0),
                direction: direction(direction_world),
                ..Self::default()
            },
            LightKind::Point {
                intensity_cd,
                position_world_m,
                range_m,
            } => Self {
                radiance: rgb(intensity_cd, 1.0),
                position_range: point(position_world_m, range_m),
                ..Self::default()
            },
            LightKind::Spot {
                intensity_cd,
                position_world_m,
                direction_world,
                range_m,
                inner_cone_rad,
                outer_cone_rad,
            } => {
                // KHR_lights_punctual's appendix, as glossy_scene::spot_attenuation.
                let cos_outer = outer_cone_rad.cos();
                let scale = 1.0 / (inner_cone_rad.cos() - cos_outer).max(1e-3);
                Self {
                    radiance: rgb(intensity_cd, 2.0),
                    position_range: point(position_world_m, range_m),
                    direction: direction(direction_world),
                    cone: [scale, -cos_outer * scale, 0.0, 0.0],
                }
            }
        }
    }
}

/// Keep in sync with `LightingUniforms` in scene.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct LightingUniforms {
    /// x: light count; y: 1 when glTF materials are shaded physically (the scene has lights
    /// or an environment), 0 for the renderer's own light; z: 1 with an environment.
    params: [f32; 4],
    /// [`IrradianceSh`], rgb per basis function.
    irradiance_sh: [[f32; 4]; 9],
    lights: [GpuLight; MAX_LIGHTS],
}
const _: () = assert!(size_of::<LightingUniforms>() == 16 + 9 * 16 + MAX_LIGHTS * 64);

impl LightingUniforms {
    /// The lighting of a scene with `lights` (at most [`MAX_LIGHTS`] are used: the scene
    /// validated that) and the environment's irradiance where it has one.
    pub(crate) fn new(lights: &[GpuLight], irradiance: Option<&IrradianceSh>) -> Self {
        let mut packed = [GpuLight::default(); MAX_LIGHTS];
        let count = lights.len().min(MAX_LIGHTS);
        packed[..count].copy_from_slice(&lights[..count]);
        let mut irradiance_sh = [[0.0; 4]; 9];
        if let Some(sh) = irradiance {
            for (out, [r, g, b]) in irradiance_sh.iter_mut().zip(sh.coefficients_rgb) {
                *out = [r, g, b, 0.0];
            }
        }
        let physical = count > 0 || irradiance.is_some();
        Self {
            params: [
                count as f32,
                f32::from(u8::from(physical)),
                f32::from(u8::from(irradiance.is_some())),
                0.0,
            ],
            irradiance_sh,
            lights: packed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width_px: u32, height_px: u32, radiance: impl Fn(Vec3) -> f32) -> EquirectTexels {
        let mut rgba_linear = Vec::new();
        for y in 0..height_px {
            let theta = (y as f32 + 0.5) / height_px as f32 * std::f32::consts::PI;
            for x in 0..width_px {
                let phi = (x as f32 + 0.5) / width_px as f32 * std::f32::consts::TAU;
                let d = Vec3::new(
                    theta.sin() * phi.sin(),
                    theta.cos(),
                    -theta.sin() * phi.cos(),
                );
                let l = radiance(d);
                rgba_linear.extend_from_slice(&[l, l, l, 1.0]);
            }
        }
        EquirectTexels {
            width_px,
            height_px,
            rgba_linear,
        }
    }

    /// Irradiance / pi at `n` by brute force over the texels.
    fn brute_force(texels: &EquirectTexels, n: Vec3) -> f32 {
        let (w, h) = (texels.width_px, texels.height_px);
        let mut sum = 0.0;
        for y in 0..h {
            let theta = (y as f32 + 0.5) / h as f32 * std::f32::consts::PI;
            let solid_angle =
                std::f32::consts::TAU / w as f32 * std::f32::consts::PI / h as f32 * theta.sin();
            for x in 0..w {
                let phi = (x as f32 + 0.5) / w as f32 * std::f32::consts::TAU;
                let d = Vec3::new(
                    theta.sin() * phi.sin(),
                    theta.cos(),
                    -theta.sin() * phi.cos(),
                );
                let l = texels.rgba_linear[((y * w + x) * 4) as usize];
                sum += l * n.dot(d).max(0.0) * solid_angle;
            }
        }
        sum / std::f32::consts::PI
    }

    #[test]
    fn a_constant_environment_gives_its_radiance_for_every_normal() {
        // Also the 4 x 2 map of a constant colour. At 128 sample rows the midpoint rule
        // leaves bands 1 and 2 below 1e-4 of band 0.
        for (w, h) in [(64, 32), (4, 2)] {
            let sh = IrradianceSh::from_texels(&map(w, h, |_| 0.7));
            for n in [Vec3::X, Vec3::NEG_Y, Vec3::new(0.6, 0.0, 0.8)] {
                let [r, g, b] = sh.radiance(n);
                assert!(
                    (r - 0.7).abs() < 1e-4 && r == g && g == b,
                    "{w}x{h} {n}: {r}"
                );
            }
        }
    }

    #[test]
    fn a_sky_matches_brute_force_within_the_papers_bound() {
        // A bright upper hemisphere over a dark ground, with a hot spot: far from band 2.
        let texels = map(128, 64, |d| {
            let sun = if d.dot(Vec3::new(0.5, 0.7, 0.5).normalize()) > 0.95 {
                20.0
            } else {
                0.0
            };
            if d.y > 0.0 {
                1.0 + sun
            } else {
                0.2
            }
        });
        let sh = IrradianceSh::from_texels(&texels);
        let peak = brute_force(&texels, Vec3::new(0.5, 0.7, 0.5).normalize());
        for n in [
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::X,
            Vec3::new(0.5, 0.7, 0.5).normalize(),
        ] {
            let exact = brute_force(&texels, n);
            let approx = sh.radiance(n)[0];
            // Ramamoorthi and Hanrahan's worst case: 9 % of the largest irradiance.
            assert!(
                (approx - exact).abs() < 0.09 * peak,
                "{n}: {approx} vs {exact}"
            );
        }
    }

    /// The split sum by brute force: D V F cos over a fine grid of light directions (not
    /// importance sampled, so it checks the sampling and its weights too).
    fn split_sum_grid(n_dot_v: f32, perceptual: f32) -> [f32; 2] {
        let alpha = perceptual * perceptual;
        let a2 = alpha * alpha;
        let v = Vec3::new((1.0 - n_dot_v * n_dot_v).sqrt(), 0.0, n_dot_v);
        let (rows, cols) = (512, 1024);
        let (d_theta, d_phi) = (
            std::f32::consts::FRAC_PI_2 / rows as f32,
            std::f32::consts::TAU / cols as f32,
        );
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for y in 0..rows {
            let theta = (y as f32 + 0.5) * d_theta;
            for x in 0..cols {
                let phi = (x as f32 + 0.5) * d_phi;
                let l = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                let h = (l + v).normalize();
                let f = h.z * h.z * (a2 - 1.0) + 1.0;
                let d = a2 / (std::f32::consts::PI * f * f);
                let integrand =
                    d * visibility_ggx(l.z, n_dot_v, alpha) * l.z * theta.sin() * d_theta * d_phi;
                let fresnel = (1.0 - v.dot(h)).powi(5);
                a += f64::from((1.0 - fresnel) * integrand);
                b += f64::from(fresnel * integrand);
            }
        }
        [a as f32, b as f32]
    }

    #[test]
    fn the_split_sum_table_conserves_energy_and_matches_brute_force() {
        for (k, [a, b]) in brdf_lut().iter().enumerate() {
            // A white lobe (F0 = 1) reflects A + B: at most everything, never negative.
            assert!(
                *a >= 0.0 && *b >= 0.0 && a + b <= 1.0 + 1e-3,
                "{k}: {a} {b}"
            );
        }
        // Rough enough lobes for the grid (its step, 0.18 degrees, is a tenth of the
        // narrowest lobe's width here); 512 Hammersley samples of these smooth integrands
        // are good to a few thousandths.
        for (n_dot_v, perceptual) in [(0.5, 0.5), (0.9, 0.3), (0.2, 0.8), (0.7, 1.0), (0.1, 0.4)] {
            let [a, b] = split_sum(n_dot_v, perceptual, BRDF_LUT_SAMPLES);
            let [ga, gb] = split_sum_grid(n_dot_v, perceptual);
            assert!(
                (a - ga).abs() < 0.01 && (b - gb).abs() < 0.01,
                "n.v {n_dot_v}, roughness {perceptual}: ({a}, {b}) vs grid ({ga}, {gb})"
            );
        }
        // A smooth lobe seen head-on reflects all but Fresnel's F0 share: A ~ 1, B ~ 0.
        let [a, b] = brdf_lut()[BRDF_LUT_SIZE - 1];
        assert!(a > 0.95 && b < 0.01, "{a} {b}");
    }
}
