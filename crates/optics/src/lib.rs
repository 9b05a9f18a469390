//! Optics model of real-time glossy planar reflections after Fuhrmann, Tobler and Maierhofer (2004),
//! "Real-Time Glossy Reflections on Planar Surfaces".
//!
//! Pure `f64` maths, no GPU: the exact Fresnel factor of the floor's coating ([`fresnel_dielectric`],
//! figure 6), the blur radius of the reflection cone ([`relative_blur_radius`], figure 5), the combined
//! attenuation `A(d, h)` ([`attenuation`]), and the attenuation planes that approximate `A` on the GPU
//! ([`fit_planes`], figures 7, 13, 14). See `docs/model.md` for the derivation and measured errors.
//!
//! Beyond the paper: the single-scatter GGX lobe of a rough dielectric floor per incidence angle
//! ([`GgxTable`]: energy, along-streak taps, across/along spreads) for a physically based screen-space
//! filter; see `docs/ggx.md`.

mod attenuation;
mod error;
mod fit;
mod fresnel;
mod geometry;
mod ggx;

pub use attenuation::{attenuation, OpticsParams};
pub use error::OpticsError;
pub use fit::{
    fit_error, fit_planes, AttenuationPlane, FitDomain, FitError, PlaneFit, PlaneOrientation,
    ERROR_GRID, EYE_HEIGHT_REFIT_RATIO, FOLD_HEIGHT_M, MAX_PLANES,
};
pub use fresnel::fresnel_dielectric;
pub use geometry::{floor_point_m, incidence_cos, relative_blur_radius, MIN_DISTANCE_M};
pub use ggx::{
    ggx_albedo_brute_force, ggx_alpha_from_perceptual, perceptual_from_ggx_alpha, GgxRow, GgxTable,
    GGX_ALONG_TAPS, GGX_SAMPLES_PER_BIN, GGX_THETA_BINS,
};
