//! User-facing settings of a reflection: which attenuation, how many planes, the material's
//! optics (alpha, eta, fade rate), blur and reflection resolution.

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

/// Settings of one glossy reflector. The defaults are the paper's: 64 tilted planes, alpha 5
/// degrees, eta 1.5, a 4x4 blur at a quarter of the resolution per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlossySettings {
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
