//! User-facing settings of a reflection, as one typed value: the [`ReflectionModel`], either
//! the paper's ([`PaperModel`]: which attenuation, how many planes, the material's optics
//! (alpha, eta, fade rate), blur) or GGX ([`GgxMaterial`]: the floor's GGX alpha, eta,
//! metalness), each with its [`Resolution`]. Every range is checked by `validate`, whose errors
//! name the field, its value and the range ([`ReflectError::OutOfRange`]).

use crate::ReflectError;
use glossy_optics::{FitDomain, OpticsParams, PlaneOrientation};

/// Largest supported number of attenuation planes (the instance buffer is sized for it): the
/// optics crate's, the one limit of its fit.
pub use glossy_optics::MAX_PLANES;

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

/// The resolution of the reflection buffer relative to the output, per axis.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Resolution {
    /// The model's own: the paper's fixed quarter ([`PAPER_REFLECTION_SCALE`]), or for GGX one
    /// that follows the alpha ([`ggx_reflection_scale`]).
    #[default]
    Auto,
    /// This scale per axis, in (0, 1].
    Scale(f32),
}

impl Resolution {
    /// The scale per axis: this one's, or `auto` for [`Resolution::Auto`].
    pub fn scale_or(self, auto: f32) -> f32 {
        match self {
            Resolution::Auto => auto,
            Resolution::Scale(scale) => scale,
        }
    }

    fn validate(self, field: &'static str) -> Result<(), ReflectError> {
        match self {
            Resolution::Scale(scale) if !(scale > 0.0 && scale <= 1.0) => {
                Err(out_of_range(field, scale, "(0, 1]"))
            }
            _ => Ok(()),
        }
    }
}

/// The paper's reflection buffer scale per axis (a quarter of the resolution).
pub const PAPER_REFLECTION_SCALE: f32 = 0.25;

fn out_of_range(field: &'static str, value: impl std::fmt::Debug, range: &str) -> ReflectError {
    ReflectError::OutOfRange {
        field,
        value: format!("{value:?}"),
        range: range.to_owned(),
    }
}

/// Which reflection model a reflector runs, with its settings. The default is GGX with
/// [`GgxMaterial::default`] (polished stone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReflectionModel {
    /// Fuhrmann, Tobler, Maierhofer (2004) exactly: attenuation planes (or their analytic
    /// A(d, h)), a 4x4 blur at a fixed resolution, no notion of roughness (docs/model.md).
    Paper(PaperModel),
    /// Physically based: one GGX alpha, the lobe's directional albedo per pixel, and a
    /// depth-gated anisotropic filter sized to the lobe's footprint (docs/ggx.md).
    Ggx(GgxMaterial),
}

impl Default for ReflectionModel {
    fn default() -> Self {
        ReflectionModel::Ggx(GgxMaterial::default())
    }
}

impl ReflectionModel {
    /// The paper's baseline: a perfect full-resolution mirror, no fading, no blur.
    pub fn perfect_mirror() -> Self {
        ReflectionModel::Paper(PaperModel::perfect_mirror())
    }

    /// Which of the two it is.
    pub fn kind(&self) -> ModelKind {
        match self {
            ReflectionModel::Paper(_) => ModelKind::Paper,
            ReflectionModel::Ggx(_) => ModelKind::Ggx,
        }
    }

    /// Index of refraction of the floor's coating.
    pub fn ior(&self) -> f32 {
        match self {
            ReflectionModel::Paper(paper) => paper.ior,
            ReflectionModel::Ggx(ggx) => ggx.ior,
        }
    }

    /// Reflection buffer resolution per axis that the model uses.
    pub fn reflection_scale(&self) -> f32 {
        match self {
            ReflectionModel::Paper(paper) => paper.resolution.scale_or(PAPER_REFLECTION_SCALE),
            ReflectionModel::Ggx(ggx) => ggx.resolution.scale_or(ggx_reflection_scale(ggx.alpha)),
        }
    }

    /// Size in pixels of the reflection buffer for a main pass of `output_size` pixels (the
    /// size [`ReflectionFrame::prepare`](crate::ReflectionFrame::prepare) gives its targets):
    /// [`reflection_scale`](Self::reflection_scale) per axis, rounded, at least 1. An engine
    /// that renders the mirrored scene into a buffer of its own sizes it with this.
    pub fn reflection_size(&self, output_size: [u32; 2]) -> [u32; 2] {
        let scale = self.reflection_scale();
        output_size.map(|v| ((v as f32 * scale).round() as u32).clamp(1, v.max(1)))
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), ReflectError> {
        match self {
            ReflectionModel::Paper(paper) => paper.validate(),
            ReflectionModel::Ggx(ggx) => ggx.validate(),
        }
    }
}

/// The two models by name, without their settings (the CLI's `--model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// [`ReflectionModel::Paper`].
    Paper,
    /// [`ReflectionModel::Ggx`].
    Ggx,
}

impl ModelKind {
    /// Every model, in the order of [`name`](Self::name)'s documentation.
    pub const ALL: [ModelKind; 2] = [ModelKind::Ggx, ModelKind::Paper];

    /// `ggx` or `paper` (the CLI's `--model` values).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Paper => "paper",
            ModelKind::Ggx => "ggx",
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = ReflectError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
                out_of_range("ModelKind", s, &names.join(" or "))
            })
    }
}

/// The paper's model. The defaults are the paper's: 64 tilted planes, alpha 5 degrees, eta 1.5,
/// a 4x4 blur at a quarter of the resolution per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperModel {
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
    /// Reflection buffer resolution; `Auto` is [`PAPER_REFLECTION_SCALE`].
    pub resolution: Resolution,
    /// Domain of (d, h) over which the planes are fitted.
    pub fit_domain: FitDomain,
}

impl Default for PaperModel {
    fn default() -> Self {
        Self {
            attenuation: Attenuation::Planes {
                count: 64,
                orientation: PlaneOrientation::Tilted,
            },
            alpha_deg: 5.0,
            ior: 1.5,
            fade_rate: OpticsParams::default().fade_rate as f32,
            fresnel: true,
            blur: true,
            resolution: Resolution::Auto,
            fit_domain: FitDomain::default(),
        }
    }
}

impl PaperModel {
    /// The paper's baseline: a perfect full-resolution mirror, no fading, no blur.
    pub fn perfect_mirror() -> Self {
        Self {
            attenuation: Attenuation::Off,
            blur: false,
            resolution: Resolution::Scale(1.0),
            ..Self::default()
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), ReflectError> {
        self.resolution.validate("PaperModel::resolution")?;
        if let Attenuation::Planes { count, .. } = self.attenuation {
            if !(1..=MAX_PLANES).contains(&count) {
                return Err(out_of_range(
                    "Attenuation::Planes::count",
                    count,
                    &format!("1..={MAX_PLANES}"),
                ));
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

/// GGX alpha of the default floor: polished stone (glTF perceptual roughness 0.22), a clearly
/// visible, slightly blurred reflection.
pub const DEFAULT_ALPHA: f32 = 0.05;

/// The floor material of the GGX model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GgxMaterial {
    /// GGX alpha in [0, 1]: glTF's perceptual roughness squared
    /// ([`ggx_alpha_from_perceptual`](crate::ggx_alpha_from_perceptual)). 0 is a sharp Fresnel
    /// mirror.
    pub alpha: f32,
    /// Index of refraction of the dielectric coating; must be greater than 1.
    pub ior: f32,
    /// glTF's metallic factor in [0, 1]: 0 is a dielectric coating of `ior`, 1 a metal
    /// reflecting `metal_color` (with the lobe's masking loss); in between they mix.
    pub metallic: f32,
    /// Linear RGB reflectance of the metal (glTF base colour); used where `metallic > 0`.
    pub metal_color: [f32; 3],
    /// Reflection buffer resolution; `Auto` follows the alpha ([`ggx_reflection_scale`]).
    pub resolution: Resolution,
    /// Show the lobe's footprint as colours instead of the reflection (red: along-streak box
    /// width, green: across, blue: their ratio; 16 texels or 16 is full intensity).
    pub debug_footprint: bool,
    /// A clear coat over the floor (glTF's `KHR_materials_clearcoat`): factor 0 is none.
    pub coat: CoatLayer,
}

/// A clear coat: a dielectric layer of the floor's `ior` over its base, with its own GGX
/// lobe. The reflection is the coat's lobe times `factor`, plus the base's times what the coat
/// leaves it (1 - factor times the coat's directional albedo): docs/materials.md.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoatLayer {
    /// `clearcoatFactor` in [0, 1]; 0 is no coat.
    pub factor: f32,
    /// The coat's GGX alpha in [0, 1] (`clearcoatRoughnessFactor` squared).
    pub alpha: f32,
}

impl Default for GgxMaterial {
    fn default() -> Self {
        Self {
            alpha: DEFAULT_ALPHA,
            ior: 1.5,
            metallic: 0.0,
            metal_color: [1.0; 3],
            resolution: Resolution::Auto,
            debug_footprint: false,
            coat: CoatLayer::default(),
        }
    }
}

/// GGX alpha below which the reflection is rendered at full resolution.
pub const FULL_RESOLUTION_BELOW: f32 = 0.005;
/// GGX alpha below which it is rendered at half resolution (quarter above).
pub const HALF_RESOLUTION_BELOW: f32 = 0.03;

/// Reflection buffer scale per axis for a GGX alpha: the lobe's along-streak width is about
/// 2.3 a radians (IQR, docs/ggx.md), which at a typical footprint scale L / (D + L) = 0.1 and
/// 15 pixels per degree (1280x1024, 60 degree field of view) covers 2 output pixels at a = 0.005,
/// 12 at 0.03: a smooth floor needs every pixel (a sharp Fresnel mirror), a rough one a quarter.
pub fn ggx_reflection_scale(alpha: f32) -> f32 {
    if alpha < FULL_RESOLUTION_BELOW {
        1.0
    } else if alpha < HALF_RESOLUTION_BELOW {
        0.5
    } else {
        0.25
    }
}

/// GGX alpha from glTF's perceptual roughness (its `roughnessFactor`): the square.
pub fn ggx_alpha_from_perceptual(perceptual_roughness: f32) -> f32 {
    glossy_optics::ggx_alpha_from_perceptual(f64::from(perceptual_roughness)) as f32
}

impl GgxMaterial {
    /// Whether the filter gathers a lobe: the floor is rough or has a coat (a smooth floor
    /// without one is the sharp Fresnel mirror).
    pub fn gathers(&self) -> bool {
        self.alpha > 0.0 || self.coat.factor > 0.0
    }

    /// The default material with GGX alpha `alpha`.
    pub fn with_alpha(alpha: f32) -> Self {
        Self {
            alpha,
            ..Self::default()
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), ReflectError> {
        let unit = |v: f32| (0.0..=1.0).contains(&v);
        if !unit(self.alpha) {
            return Err(out_of_range("GgxMaterial::alpha", self.alpha, "[0, 1]"));
        }
        if !(self.ior > 1.0 && self.ior.is_finite()) {
            return Err(out_of_range("GgxMaterial::ior", self.ior, "(1, inf)"));
        }
        if !unit(self.metallic) {
            return Err(out_of_range(
                "GgxMaterial::metallic",
                self.metallic,
                "[0, 1]",
            ));
        }
        if !self.metal_color.iter().all(|&c| c.is_finite() && c >= 0.0) {
            return Err(out_of_range(
                "GgxMaterial::metal_color",
                self.metal_color,
                "finite and >= 0",
            ));
        }
        if !unit(self.coat.factor) {
            return Err(out_of_range(
                "CoatLayer::factor",
                self.coat.factor,
                "[0, 1]",
            ));
        }
        if !unit(self.coat.alpha) {
            return Err(out_of_range("CoatLayer::alpha", self.coat.alpha, "[0, 1]"));
        }
        self.resolution.validate("GgxMaterial::resolution")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflection_size_scales_rounds_and_stays_positive() {
        let paper = ReflectionModel::Paper(PaperModel::default());
        assert_eq!(paper.reflection_scale(), 0.25);
        assert_eq!(paper.reflection_size([1280, 1024]), [320, 256]);
        assert_eq!(paper.reflection_size([3, 1]), [1, 1]);
        assert_eq!(paper.reflection_size([322, 6]), [81, 2]);
        let sharp = ReflectionModel::Ggx(GgxMaterial::with_alpha(0.0));
        assert_eq!(sharp.reflection_scale(), 1.0);
        assert_eq!(sharp.reflection_size([257, 193]), [257, 193]);
    }

    #[test]
    fn the_default_is_ggx() {
        assert_eq!(ReflectionModel::default().kind(), ModelKind::Ggx);
        assert_eq!(
            ReflectionModel::default(),
            ReflectionModel::Ggx(GgxMaterial::default())
        );
    }

    #[test]
    fn errors_name_the_field_the_value_and_the_range() {
        let cases: [(ReflectionModel, &str); 5] = [
            (
                ReflectionModel::Ggx(GgxMaterial::with_alpha(1.5)),
                "GgxMaterial::alpha is 1.5, outside [0, 1]",
            ),
            (
                ReflectionModel::Ggx(GgxMaterial {
                    resolution: Resolution::Scale(0.0),
                    ..GgxMaterial::default()
                }),
                "GgxMaterial::resolution is 0.0, outside (0, 1]",
            ),
            (
                ReflectionModel::Ggx(GgxMaterial {
                    ior: 1.0,
                    ..GgxMaterial::default()
                }),
                "GgxMaterial::ior is 1.0, outside (1, inf)",
            ),
            (
                ReflectionModel::Paper(PaperModel {
                    attenuation: Attenuation::Planes {
                        count: 0,
                        orientation: PlaneOrientation::Tilted,
                    },
                    ..PaperModel::default()
                }),
                "Attenuation::Planes::count is 0, outside 1..=1024",
            ),
            (
                ReflectionModel::Paper(PaperModel {
                    resolution: Resolution::Scale(f32::NAN),
                    ..PaperModel::default()
                }),
                "PaperModel::resolution is NaN, outside (0, 1]",
            ),
        ];
        for (model, message) in cases {
            assert_eq!(model.validate().unwrap_err().to_string(), message);
        }
        assert!(ReflectionModel::default().validate().is_ok());
        assert!(ReflectionModel::perfect_mirror().validate().is_ok());
    }
}
