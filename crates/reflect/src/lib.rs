//! Glossy reflections on planar surfaces for any wgpu renderer.
//!
//! This crate implements the technique of Fuhrmann, Tobler and Maierhofer, "Real-Time Glossy
//! Reflections on Planar Surfaces" (2004), section 4, on wgpu:
//!
//! 1. the caller renders its scene with depth and stencil; the reflecting floor writes the
//!    stencil mask ([`scene_stencil_state`], [`REFLECTOR_STENCIL_REFERENCE`]);
//! 2. the caller draws its scene once more with the mirrored camera ([`ReflectedView`]) into a
//!    reduced-resolution off-screen buffer owned by a [`ReflectionFrame`], with geometry below
//!    the plane clipped (clip distances where the adapter has them, else an oblique near plane);
//! 3. semi-transparent attenuation planes, tilted with the view direction (paper figure 7) and
//!    fitted by least squares to the iso-contours of the combined Fresnel and blur attenuation
//!    (figures 5 and 6), fade the reflection; or the same attenuation is evaluated exactly per
//!    pixel ([`Attenuation::Analytic`]);
//! 4. a 4x4 kernel blurs it at that resolution;
//! 5. it is upscaled bilinearly and added onto the floor inside the stencil mask.
//!
//! The crate owns no device, no window and no global state. A [`GlossyReflector`] holds the
//! immutable part (pipelines, layouts, sampler); a [`ReflectionFrame`] holds per-frame data
//! (targets, uniforms, the cached plane fit). An engine that runs its own passes can call the
//! steps one by one ([`ReflectionFrame::begin_reflected_pass`],
//! [`ReflectionFrame::record_attenuation`], [`ReflectionFrame::record_blur`],
//! [`ReflectionFrame::record_composite`]); everyone else calls [`ReflectionFrame::record`] with a
//! closure that draws the scene.
//!
//! ```no_run
//! # fn demo(device: &wgpu::Device, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder,
//! #         color: &wgpu::TextureView, depth_stencil: &wgpu::TextureView,
//! #         camera: glossy_reflect::CameraView) -> Result<(), glossy_reflect::ReflectError> {
//! use glossy_reflect::*;
//! let reflector = GlossyReflector::new(device, &ReflectorDescriptor {
//!     output_format: wgpu::TextureFormat::Rgba8UnormSrgb,
//!     depth_stencil_format: wgpu::TextureFormat::Depth24PlusStencil8,
//! })?;
//! let mut frame = reflector.create_frame(device);
//! // ... main pass drawn by the caller, floor with stencil reference REFLECTOR_STENCIL_REFERENCE ...
//! let view = frame.prepare(device, queue, &reflector, &FrameInputs {
//!     camera,
//!     plane: ReflectorPlane::horizontal(0.0),
//!     output_size: [1280, 1024],
//!     settings: &GlossySettings::default(),
//!     clip_method: ClipMethod::for_device(device),
//! })?;
//! frame.record(&reflector, encoder, color, depth_stencil, &view, None, |pass, view| {
//!     // upload view.clip_from_world, set a pipeline with view.front_face, draw the scene
//! #   let _ = (pass, view);
//! });
//! # Ok(()) }
//! ```

mod frame;
mod ggx;
mod reflector;
mod settings;
mod view;

pub use frame::{
    AttenuationPlacement, FrameInputs, FrameStats, PassTimestamps, ReflectionFrame, ReflectionPass,
    ReflectionTargets,
};
pub use ggx::MAX_MIP_LEVELS;
pub use glossy_optics as optics;
pub use glossy_optics::{FitDomain, PlaneOrientation};
pub use reflector::{
    reflection_color_format, scene_stencil_state, GlossyReflector, ReflectorDescriptor,
    REFLECTION_COLOR_FORMAT, REFLECTION_COLOR_FORMAT_FALLBACK, REFLECTION_DEPTH_FORMAT,
    REFLECTOR_STENCIL_REFERENCE,
};
pub use settings::{
    ggx_reflection_scale, Attenuation, GgxMaterial, GlossySettings, ReflectionModel,
    DEFAULT_ROUGHNESS, FULL_RESOLUTION_BELOW, HALF_RESOLUTION_BELOW, MAX_PLANES,
};
pub use view::{CameraView, ClipMethod, ReflectedView, ReflectorPlane};

/// WGSL sources of the crate, for validation without a GPU and for users who want to read them.
pub mod shaders {
    /// Attenuation planes (paper figure 7), drawn into the reflection buffer.
    pub const ATTENUATION: &str = include_str!("attenuation.wgsl");
    /// Exact per-pixel attenuation A(d, h) over the reflection buffer.
    pub const ANALYTIC: &str = include_str!("analytic.wgsl");
    /// The 4x4 blur at reflection resolution.
    pub const BLUR: &str = include_str!("blur.wgsl");
    /// Bilinear upscale and additive composite into the stencil mask.
    pub const COMPOSITE: &str = include_str!("composite.wgsl");
    /// One 2x2 level of the GGX model's mip chain.
    pub const DOWNSAMPLE: &str = include_str!("downsample.wgsl");
    /// The GGX model's lobe filter and energy.
    pub const GGX_FILTER: &str = include_str!("ggx_filter.wgsl");
    /// Every shader with its name.
    pub const ALL: [(&str, &str); 6] = [
        ("attenuation.wgsl", ATTENUATION),
        ("analytic.wgsl", ANALYTIC),
        ("blur.wgsl", BLUR),
        ("composite.wgsl", COMPOSITE),
        ("downsample.wgsl", DOWNSAMPLE),
        ("ggx_filter.wgsl", GGX_FILTER),
    ];
}

/// Everything that can go wrong when configuring or preparing a reflection.
#[derive(Debug, thiserror::Error)]
pub enum ReflectError {
    /// A setting is out of its documented range (the message names it and the range).
    #[error("invalid setting: {0}")]
    InvalidSettings(String),
    /// The optics model rejected its parameters (eye height, alpha, ior, plane count, ...).
    #[error(transparent)]
    Optics(#[from] glossy_optics::OpticsError),
    /// The depth-stencil format given for the main pass has no stencil aspect, so the floor
    /// cannot mask the composite.
    #[error("depth-stencil format {0:?} has no stencil aspect; use Depth24PlusStencil8 or Depth32FloatStencil8")]
    NoStencil(wgpu::TextureFormat),
    /// The output size is zero or larger than the device allows.
    #[error("output size {width}x{height} is not within 1..={max} pixels per side")]
    InvalidSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
    /// The camera or the reflector plane is degenerate (non-finite matrix, zero normal).
    #[error("degenerate camera or plane: {0}")]
    Degenerate(String),
    /// The eye is on or below the reflecting plane: there is nothing to reflect.
    #[error("the eye is {height_m} m from the reflector plane; it must be above it")]
    EyeBelowPlane {
        /// Signed height of the eye above the plane in metres.
        height_m: f32,
    },
}
