//! User-facing settings of a reflection: which model (the paper's or GGX), and for the paper's
//! model which attenuation, how many planes, the material's optics (alpha, eta, fade rate), blur
//! and reflection resolution; for the GGX model the floor's roughness, metalness and resolution.

use crate::ReflectError;
use glossy_optics::{FitDomain, OpticsParams, PlaneOrientation};

/// Largest supported number of attenuation planes (the instance buffer is sized for it).
pub const MAX_PLANES: u32 = 1024;

/// How the reflection is faded with distance and height (paper section 3, "Fading").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attenuation {
    /// No fading at all: a perfect mirror of reflectance one.
    Off,
    /// The paper's semi-transparent attenuation planes, fitted to A(d, h).
    Planes {
        /// Number of planes, 1 to 1024 (the paper uses 64 or 128).
        count: u32,
        /// Tilted with the view direction (figure 14) or parallel to the floor (figure 13).
        orientation: PlaneOrientation,
    },
    /// The same A(d, h) evaluated exactly for every pixel of the reflection buffer.
    Analytic,
}

/// Which reflection model a reflector runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ReflectionModel {
    /// Fuhrmann, Tobler, Maierhofer (2004) exactly: attenuation planes (or their analytic
    /// A(d, h)), a 4x4 blur at a fixed resolution, no notion of roughness (docs/model.md).
    Paper,
    /// Physically based: one GGX roughness, the lobe's directional albedo per pixel, and a
    /// depth-gated anisotropic filter sized to the lobe's footprint (docs/ggx.md).
    Ggx,
}

impl ReflectionModel {
    /// Every model, in the order of [`name`](Self::name)'s documentation.
    pub const ALL: [ReflectionModel; 2] = [ReflectionModel::Ggx, ReflectionModel::Paper];

    /// `ggx` or `paper` (the CLI's `--model` values).
    pub fn name(self) -> &'static str {
        match self {
            ReflectionModel::Paper => "paper",
            ReflectionModel::Ggx => "ggx",
        }
    }
}

impl std::str::FromStr for ReflectionModel {
    type Err = ReflectError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
                ReflectError::InvalidSettings(format!(
                    "unknown reflection model `{s}` (expected {})",
                    names.join(" or ")
                ))
            })
    }
}

/// GGX roughness of the default floor: polished stone (glTF perceptual roughness 0.22), a
/// clearly visible, slightly blurred reflection.
pub const DEFAULT_ROUGHNESS: f32 = 0.05;

/// The floor material of the GGX model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GgxMaterial {
    /// GGX alpha in [0, 1]: glTF's perceptual roughness squared
    /// ([`glossy_optics::ggx_alpha_from_perceptual`]). 0 is a sharp Fresnel mirror.
    pub roughness: f32,
    /// glTF's metallic factor in [0, 1]: 0 is a dielectric coating of the settings' `ior`, 1 a
    /// metal reflecting `metal_color` (with the lobe's masking loss); in between they mix.
    pub metallic: f32,
    /// Linear RGB reflectance of the metal (glTF base colour); used where `metallic > 0`.
    pub metal_color: [f32; 3],
    /// Reflection buffer resolution per axis in (0, 1]; `None` follows the roughness
    /// ([`ggx_reflection_scale`]).
    pub reflection_scale: Option<f32>,
    /// Show the lobe's footprint as colours instead of the reflection (red: along-streak box
    /// width, green: across, blue: their ratio; 16 texels or 16 is full intensity).
    pub debug_footprint: bool,
}

impl Default for GgxMaterial {
    fn default() -> Self {
        Self {
            roughness: DEFAULT_ROUGHNESS,
            metallic: 0.0,
            metal_color: [1.0; 3],
            reflection_scale: None,
            debug_footprint: false,
        }
    }
}

/// GGX roughness below which the reflection is rendered at full resolution.
pub const FULL_RESOLUTION_BELOW: f32 = 0.005;
/// GGX roughness below which it is rendered at half resolution (quarter above).
pub const HALF_RESOLUTION_BELOW: f32 = 0.03;

/// Reflection buffer scale per axis for a GGX roughness: the lobe's along-streak width is about
/// 2.3 a radians (IQR, docs/ggx.md), which at a typical footprint scale L / (D + L) = 0.1 and
/// 15 pixels per degree (1280x1024, 60 degree field of view) covers 2 output pixels at a = 0.005,
/// 12 at 0.03: a smooth floor needs every pixel (a sharp Fresnel mirror), a rough one a quarter.
pub fn ggx_reflection_scale(roughness: f32) -> f32 {
    if roughness < FULL_RESOLUTION_BELOW {
        1.0
    } else if roughness < HALF_RESOLUTION_BELOW {
        0.5
    } else {
        0.25
    }
}

/// Settings of one glossy reflector. The defaults are the paper's: 64 tilted planes, alpha 5
/// degrees, eta 1.5, a 4x4 blur at a quarter of the resolution per axis. [`GlossySettings::ggx`]
/// gives the physically based model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlossySettings {
    /// Which model: the fields from `attenuation` to `fit_domain` below configure `Paper`, `ggx`
    /// configures `Ggx`; `ior` is shared.
    pub model: ReflectionModel,
    /// The floor material of the GGX model.
    pub ggx: GgxMaterial,
    /// Fading method.
    pub attenuation: Attenuation,
    /// Maximal deviation of the microfacet normals in degrees (the paper's alpha: 5 in its
    /// text, 0.5 in the caption of figure 5). Must be in [0, 45).
    pub alpha_deg: f32,
    /// Index of refraction of the floor's coating; must be greater than 1.
    pub ior: f32,
    /// Rate k of the blur fading exp(-k r/d); 0 disables blur fading.
    pub fade_rate: f32,
    /// Multiply by the Fresnel factor (figure 13 shows the effect of leaving it out).
    pub fresnel: bool,
    /// Run the 4x4 blur.
    pub blur: bool,
    /// Reflection buffer resolution relative to the output, per axis, in (0, 1].
    pub reflection_scale: f32,
    /// Domain of (d, h) over which the planes are fitted.
    pub fit_domain: FitDomain,
}

impl Default for GlossySettings {
    fn default() -> Self {
        Self {
            model: ReflectionModel::Paper,
            ggx: GgxMaterial::default(),
            attenuation: Attenuation::Planes {
                count: 64,
                orientation: PlaneOrientation::Tilted,
            },
            alpha_deg: 5.0,
            ior: 1.5,
            fade_rate: OpticsParams::default().fade_rate as f32,
            fresnel: true,
            blur: true,
            reflection_scale: 0.25,
            fit_domain: FitDomain::default(),
        }
    }
}

impl GlossySettings {
    /// The GGX model with a floor of GGX alpha `roughness`, eta 1.5, resolution following the
    /// roughness.
    pub fn ggx(roughness: f32) -> Self {
        Self {
            model: ReflectionModel::Ggx,
            ggx: GgxMaterial {
                roughness,
                ..GgxMaterial::default()
            },
            ..Self::default()
        }
    }

    /// Reflection buffer resolution per axis that the model uses.
    pub fn effective_reflection_scale(&self) -> f32 {
        match self.model {
            ReflectionModel::Paper => self.reflection_scale,
            ReflectionModel::Ggx => self
                .ggx
                .reflection_scale
                .unwrap_or_else(|| ggx_reflection_scale(self.ggx.roughness)),
        }
    }

    /// Size in pixels of the reflection buffer for a main pass of `output_size` pixels (the
    /// size [`ReflectionFrame::prepare`](crate::ReflectionFrame::prepare) gives its targets):
    /// [`effective_reflection_scale`](Self::effective_reflection_scale) per axis, rounded, at
    /// least 1. An engine that renders the mirrored scene into a buffer of its own sizes it
    /// with this.
    pub fn reflection_size(&self, output_size: [u32; 2]) -> [u32; 2] {
        let scale = self.effective_reflection_scale();
        output_size.map(|v| ((v as f32 * scale).round() as u32).clamp(1, v.max(1)))
    }

    /// The paper's baseline: a perfect full-resolution mirror, no fading, no blur.
    pub fn perfect_mirror() -> Self {
        Self {
            attenuation: Attenuation::Off,
            blur: false,
            reflection_scale: 1.0,
            ..Self::default()
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), ReflectError> {
        let bad = |msg: String| Err(ReflectError::InvalidSettings(msg));
        if !(self.reflection_scale > 0.0 && self.reflection_scale <= 1.0) {
            return bad(format!(
                "reflection scale {} is not in (0, 1]",
                self.reflection_scale
            ));
        }
        let unit = |v: f32| (0.0..=1.0).contains(&v);
        let g = &self.ggx;
        if !unit(g.roughness) {
            return bad(format!("GGX roughness {} is not in [0, 1]", g.roughness));
        }
        if !unit(g.metallic) {
            return bad(format!("metallic {} is not in [0, 1]", g.metallic));
        }
        if !g.metal_color.iter().all(|&c| c.is_finite() && c >= 0.0) {
            return bad(format!(
                "metal colour {:?} is not finite and >= 0",
                g.metal_color
            ));
        }
        if let Some(scale) = g.reflection_scale {
            if !(scale > 0.0 && scale <= 1.0) {
                return bad(format!("GGX reflection scale {scale} is not in (0, 1]"));
            }
        }
        if let Attenuation::Planes { count, .. } = self.attenuation {
            if !(1..=MAX_PLANES).contains(&count) {
                return bad(format!("plane count {count} is not in 1..={}", MAX_PLANES));
            }
        }
        // Eye height is only known per frame; validate the rest with a nominal one.
        self.optics(1.65)?.validate()?;
        Ok(())
    }

    /// The optics model parameters for an eye `eye_height_m` above the plane.
    pub fn optics(&self, eye_height_m: f32) -> Result<OpticsParams, ReflectError> {
        let mut params = OpticsParams::new(
            f64::from(eye_height_m),
            f64::from(self.alpha_deg),
            f64::from(self.ior),
            f64::from(self.fade_rate),
        )?;
        params.fresnel = self.fresnel;
        Ok(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_size_scales_rounds_and_stays_positive() {
        let paper = GlossySettings::default();
        assert_eq!(paper.reflection_scale, 0.25);
        assert_eq!(paper.reflection_size([1280, 1024]), [320, 256]);
        assert_eq!(paper.reflection_size([3, 1]), [1, 1]);
        assert_eq!(paper.reflection_size([322, 6]), [81, 2]);
        let sharp = GlossySettings::ggx(0.0);
        assert_eq!(sharp.effective_reflection_scale(), 1.0);
        assert_eq!(sharp.reflection_size([257, 193]), [257, 193]);
    }
}
