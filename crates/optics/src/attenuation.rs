//! The combined attenuation `A(d, h) = F(theta) * B` of a reflected point (paper figures 5, 6, 8).
//!
//! `F` is the exact Fresnel factor of the coating, `B = exp(-k r/d)` the blur fade: the paper replaces
//! variable blur kernel sizes by fading towards the background as the blur radius grows (figure 8), with
//! a rate "determined experimentally"; `k` is that rate.

use crate::error::OpticsError;
use crate::fresnel::fresnel_dielectric;
use crate::geometry::MIN_DISTANCE_M;

/// Parameters of the attenuation model `A(d, h)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpticsParams {
    /// Height of the eye above the reflecting floor, in metres (paper: 1.65 m).
    pub eye_height_m: f64,
    /// Maximal microfacet deviation alpha, in degrees (paper text: 5 deg, figure 5 caption 0.5 deg).
    /// Default 5.
    pub alpha_deg: f64,
    /// Index of refraction eta of the floor's coating. Default 1.5 (paper figure 6).
    pub ior: f64,
    /// Fade rate k of the blur fading `B = exp(-k r/d)`. Default 30: at alpha 5 deg the asymptotic
    /// `r/d` of a 2.5 m column top seen from 1.65 m is `tan(5 deg) 2.5/4.15 = 0.053`, so it is faded to
    /// `exp(-1.58) = 0.2` — clearly dimmed but still visible, like the column reflections of figure 14.
    pub fade_rate: f64,
    /// Include the Fresnel factor; figure 13 (parallel planes) turns it off.
    pub fresnel: bool,
}

impl OpticsParams {
    /// Default eye height (paper figure 5), metres.
    pub const DEFAULT_EYE_HEIGHT_M: f64 = 1.65;
    /// Default maximal microfacet deviation (paper text), degrees.
    pub const DEFAULT_ALPHA_DEG: f64 = 5.0;
    /// Default index of refraction (paper figure 6).
    pub const DEFAULT_IOR: f64 = 1.5;
    /// Default blur fade rate, see [`OpticsParams::fade_rate`].
    pub const DEFAULT_FADE_RATE: f64 = 30.0;

    /// Validated parameters with the Fresnel factor enabled.
    pub fn new(
        eye_height_m: f64,
        alpha_deg: f64,
        ior: f64,
        fade_rate: f64,
    ) -> Result<Self, OpticsError> {
        let p = Self {
            eye_height_m,
            alpha_deg,
            ior,
            fade_rate,
            fresnel: true,
        };
        p.validate()?;
        Ok(p)
    }

    /// The same parameters with the Fresnel factor switched on or off.
    pub fn with_fresnel(self, fresnel: bool) -> Self {
        Self { fresnel, ..self }
    }

    /// Checks every field; the fields are public, so [`crate::fit_planes`] re-validates.
    pub fn validate(&self) -> Result<(), OpticsError> {
        if !(self.eye_height_m.is_finite() && self.eye_height_m > 0.0) {
            return Err(OpticsError::InvalidEyeHeight {
                eye_height_m: self.eye_height_m,
            });
        }
        if !(self.alpha_deg.is_finite() && self.alpha_deg >= 0.0 && self.alpha_deg < 90.0) {
            return Err(OpticsError::InvalidAlpha {
                alpha_deg: self.alpha_deg,
            });
        }
        if !(self.ior.is_finite() && self.ior > 1.0) {
            return Err(OpticsError::InvalidIor { ior: self.ior });
        }
        if !(self.fade_rate.is_finite() && self.fade_rate >= 0.0) {
            return Err(OpticsError::InvalidFadeRate {
                fade_rate: self.fade_rate,
            });
        }
        Ok(())
    }

    /// Maximal microfacet deviation in radians.
    pub fn alpha_rad(&self) -> f64 {
        self.alpha_deg.to_radians()
    }
}

impl Default for OpticsParams {
    /// Eye 1.65 m, alpha 5 deg, ior 1.5, fade rate 30, Fresnel on.
    fn default() -> Self {
        Self {
            eye_height_m: Self::DEFAULT_EYE_HEIGHT_M,
            alpha_deg: Self::DEFAULT_ALPHA_DEG,
            ior: Self::DEFAULT_IOR,
            fade_rate: Self::DEFAULT_FADE_RATE,
            fresnel: true,
        }
    }
}

/// Combined attenuation `A(d, h) = F(theta(d, h)) * exp(-fade_rate * r/d)`, with `F = 1` when
/// `p.fresnel` is off. Always in `[0, 1]` for valid parameters.
///
/// `h_m <= 0` is treated as 0 (no blur: points below the floor do not exist), `d_m <= 0` as a tiny
/// positive distance.
pub fn attenuation(p: &OpticsParams, d_m: f64, h_m: f64) -> f64 {
    attenuation_with_tan(p, d_m, h_m, p.alpha_rad().tan())
}

/// [`attenuation`] with `tan(alpha)` precomputed, for the fit's inner loops.
pub(crate) fn attenuation_with_tan(p: &OpticsParams, d_m: f64, h_m: f64, tan_alpha: f64) -> f64 {
    let d_m = d_m.max(MIN_DISTANCE_M);
    let h_m = h_m.max(0.0);
    let e = p.eye_height_m;
    let depth_m = e + h_m;
    let ray_len_m = d_m.hypot(depth_m);
    let fresnel = if p.fresnel {
        fresnel_dielectric(depth_m / ray_len_m, p.ior)
    } else {
        1.0
    };
    // Same expression as `relative_blur_radius`, inlined so the hypot is shared with the Fresnel cosine.
    let r_over_d = h_m / depth_m * ray_len_m * tan_alpha / d_m;
    fresnel * (-p.fade_rate * r_over_d).exp()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fresnel::fresnel_dielectric;
    use crate::geometry::{incidence_cos, relative_blur_radius};

    #[test]
    fn default_fades_tall_column_top_to_about_a_fifth() {
        let p = OpticsParams::default().with_fresnel(false);
        let b = attenuation(&p, 1e4, 2.5);
        assert!((b - 0.2).abs() < 0.01, "B = {b}");
    }

    #[test]
    fn inlined_formula_matches_building_blocks() {
        let p = OpticsParams::default();
        for (d, h) in [(0.5, 0.0), (2.0, 1.0), (30.0, 7.0)] {
            let f = fresnel_dielectric(incidence_cos(d, h, p.eye_height_m), p.ior);
            let b =
                (-p.fade_rate * relative_blur_radius(d, h, p.eye_height_m, p.alpha_rad())).exp();
            assert!((attenuation(&p, d, h) - f * b).abs() < 1e-14);
        }
    }

    #[test]
    fn decreases_with_height_at_fixed_distance() {
        for fresnel in [true, false] {
            let p = OpticsParams::default().with_fresnel(fresnel);
            for d in [0.5, 1.0, 3.0, 10.0, 30.0, 60.0] {
                let mut prev = f64::INFINITY;
                for i in 0..=300 {
                    let a = attenuation(&p, d, i as f64 * 0.05);
                    assert!(a < prev, "d={d} i={i}: {a} !< {prev}");
                    prev = a;
                }
            }
        }
    }

    #[test]
    fn increases_with_distance_at_fixed_height() {
        for fresnel in [true, false] {
            let p = OpticsParams::default().with_fresnel(fresnel);
            for h in [0.0, 0.5, 1.0, 2.5, 5.0, 15.0] {
                let mut prev = -1.0;
                for i in 1..=600 {
                    let a = attenuation(&p, i as f64 * 0.1, h);
                    // With Fresnel off and h = 0 there is neither blur nor Fresnel: A is constant 1.
                    if !fresnel && h == 0.0 {
                        assert_eq!(a, 1.0);
                    } else {
                        assert!(a > prev, "h={h} d={}: {a} !> {prev}", i as f64 * 0.1);
                    }
                    prev = a;
                }
            }
        }
    }

    #[test]
    fn within_unit_interval() {
        let p = OpticsParams::default();
        for i in 0..50 {
            for j in 0..50 {
                let a = attenuation(&p, i as f64 * 1.3 - 2.0, j as f64 * 0.4 - 1.0);
                assert!((0.0..=1.0).contains(&a), "{a}");
            }
        }
    }

    #[test]
    fn below_floor_is_floor() {
        let p = OpticsParams::default();
        assert_eq!(attenuation(&p, 4.0, -2.0), attenuation(&p, 4.0, 0.0));
        assert!(attenuation(&p, -1.0, 1.0).is_finite());
    }

    #[test]
    fn validation_rejects_bad_numbers() {
        assert!(OpticsParams::new(1.65, 5.0, 1.5, 30.0).is_ok());
        assert!(matches!(
            OpticsParams::new(f64::NAN, 5.0, 1.5, 30.0),
            Err(OpticsError::InvalidEyeHeight { .. })
        ));
        assert!(OpticsParams::new(0.0, 5.0, 1.5, 30.0).is_err());
        assert!(OpticsParams::new(-1.0, 5.0, 1.5, 30.0).is_err());
        assert!(matches!(
            OpticsParams::new(1.65, -0.1, 1.5, 30.0),
            Err(OpticsError::InvalidAlpha { .. })
        ));
        assert!(OpticsParams::new(1.65, 90.0, 1.5, 30.0).is_err());
        assert!(OpticsParams::new(1.65, f64::NAN, 1.5, 30.0).is_err());
        assert!(matches!(
            OpticsParams::new(1.65, 5.0, 1.0, 30.0),
            Err(OpticsError::InvalidIor { .. })
        ));
        assert!(OpticsParams::new(1.65, 5.0, f64::NAN, 30.0).is_err());
        assert!(matches!(
            OpticsParams::new(1.65, 5.0, 1.5, -1.0),
            Err(OpticsError::InvalidFadeRate { .. })
        ));
        assert!(OpticsParams::new(1.65, 5.0, 1.5, f64::NAN).is_err());
        assert!(OpticsParams::new(1.65, 5.0, 1.5, f64::INFINITY).is_err());
        assert!(OpticsParams::default().validate().is_ok());
    }
}
