//! The crate's error type: every constructor and fit validates its numbers and reports what was wrong
//! instead of panicking, because parameters come from user input (CLI flags, UI sliders).

use thiserror::Error;

/// Why a parameter set, a fit domain or a plane count was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum OpticsError {
    /// The number of attenuation planes must lie in `1..=MAX_PLANES` (1024): zero planes cannot
    /// represent any attenuation, and more than 1024 is far beyond what the paper needed (64–128).
    #[error("invalid attenuation plane count {count}: must be in 1..={max}")]
    InvalidPlaneCount {
        /// The rejected count.
        count: u32,
        /// The largest accepted count.
        max: u32,
    },
    /// The index of refraction must be finite and greater than 1: at 1 there is no reflection at all,
    /// below 1 the coating would be optically thinner than air.
    #[error("invalid index of refraction {ior}: must be finite and > 1")]
    InvalidIor {
        /// The rejected index of refraction.
        ior: f64,
    },
    /// The maximal microfacet deviation must be finite and in `[0, 90)` degrees.
    #[error("invalid microfacet deviation alpha {alpha_deg} deg: must be finite and in [0, 90)")]
    InvalidAlpha {
        /// The rejected angle in degrees.
        alpha_deg: f64,
    },
    /// The GGX alpha (glTF perceptual roughness squared) must lie in `[0, 1]`: 0 is a perfect mirror,
    /// 1 the roughest surface glTF can describe; NaN is rejected too.
    #[error("invalid GGX roughness alpha {alpha}: must be in [0, 1]")]
    InvalidRoughness {
        /// The rejected alpha.
        alpha: f64,
    },
    /// The eye must be strictly above the reflector (finite, positive height).
    #[error("invalid eye height {eye_height_m} m: must be finite and > 0")]
    InvalidEyeHeight {
        /// The rejected eye height in metres.
        eye_height_m: f64,
    },
    /// The blur fade rate must be finite and non-negative (0 turns the blur fade off).
    #[error("invalid fade rate {fade_rate}: must be finite and >= 0")]
    InvalidFadeRate {
        /// The rejected fade rate.
        fade_rate: f64,
    },
    /// The fit domain must satisfy `0 < d_min_m < d_max_m` and `h_max_m > 0`, all finite.
    #[error("invalid fit domain d in [{d_min_m}, {d_max_m}] m, h in [0, {h_max_m}] m: {reason}")]
    InvalidDomain {
        /// The rejected nearest distance.
        d_min_m: f64,
        /// The rejected farthest distance.
        d_max_m: f64,
        /// The rejected largest height.
        h_max_m: f64,
        /// Which condition failed.
        reason: &'static str,
    },
}
