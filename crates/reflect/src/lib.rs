//! Glossy reflections on planar surfaces for any wgpu renderer.
//!
//! This crate implements the technique of Fuhrmann, Tobler and Maierhofer, "Real-Time Glossy
//! Reflections on Planar Surfaces" (2004), section 4, on wgpu, and a physically based variant
//! (one GGX alpha, [`ReflectionModel::Ggx`], the default):
//!
//! 1. the caller renders its scene with depth (and stencil, for [`FloorMask::Stencil`]); the
//!    reflecting floor writes the stencil mask ([`StencilMask::scene_state`]), or the composite
//!    later finds the floor in the depth buffer ([`FloorMask::Depth`], nothing asked of the
//!    caller's pipelines);
//! 2. the caller draws its scene once more with the mirrored camera ([`PreparedFrame::view`])
//!    into a reduced-resolution off-screen buffer owned by a [`ReflectionFrame`], with geometry
//!    below the plane clipped;
//! 3. semi-transparent attenuation planes, tilted with the view direction (paper figure 7) and
//!    fitted by least squares to the iso-contours of the combined Fresnel and blur attenuation
//!    (figures 5 and 6), fade the reflection; or the same attenuation is evaluated exactly per
//!    pixel ([`Attenuation::Analytic`]); the GGX model filters a mip chain by the lobe instead;
//! 4. a 4x4 kernel blurs it at that resolution (paper model);
//! 5. it is upscaled bilinearly and added onto the floor inside the mask, into a single- or
//!    multisampled target ([`ReflectorDescriptor::sample_count`]).
//!
//! The crate owns no device, no window and no global state. A [`GlossyReflector`] holds the
//! immutable part (pipelines, layouts, sampler); a [`ReflectionFrame`] holds per-frame data
//! (targets, uniforms, the cached plane fit). [`ReflectionFrame::prepare`] takes every input
//! of the frame ([`FrameInputs`]: camera, depth convention, plane, model, stencil reference,
//! background) and returns a [`PreparedFrame`], an owned value that borrows nothing, so an
//! engine may prepare in one phase and record in another. [`ReflectionFrame::recorder`] turns
//! it into the typed pass chain: an engine that runs its
//! own passes calls [`ReflectionRecorder::begin_reflected_pass`], [`ReflectedPass::finish`],
//! [`ReflectedScene::filter`] and [`FilteredReflection::composite`], each consuming the step
//! before (the passes they record: [`PreparedFrame::recorded_passes`]); everyone else calls
//! [`ReflectionRecorder::record`] with a closure that draws the scene. Nothing can be recorded
//! without a successful prepare, out of order, or twice. Several floors: a [`ReflectorSet`]
//! chooses them, gives their stencil references and culls their mirrored passes.
//!
//! ```no_run
//! # fn demo(device: &wgpu::Device, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder,
//! #         color: &wgpu::TextureView, depth_stencil: &wgpu::TextureView,
//! #         camera: glossy_reflect::CameraView) -> Result<(), glossy_reflect::ReflectError> {
//! use glossy_reflect::*;
//! let reflector = GlossyReflector::new(device, &ReflectorDescriptor::new(
//!     wgpu::TextureFormat::Rgba8UnormSrgb,
//!     wgpu::TextureFormat::Depth24PlusStencil8,
//! ))?;
//! let mut frame = reflector.create_frame(device);
//! // ... main pass drawn by the caller, the floor with stencil reference
//! // StencilMask::DEFAULT.reference, every opaque pipeline with StencilMask::DEFAULT.scene_state()
//! let prepared = frame.prepare(device, queue, &reflector, &FrameInputs {
//!     camera,
//!     depth: DepthConvention::Standard,
//!     plane: ReflectorPlane::horizontal(0.0),
//!     output_size: [1280, 1024],
//!     model: ReflectionModel::default(), // GGX, polished stone
//!     clip_method: ClipMethod::for_device(device),
//!     environment: None,
//!     floor_textures: None,
//!     stencil_reference: StencilMask::DEFAULT.reference,
//!     background: FrameInputs::NO_BACKGROUND,
//! })?;
//! let target = CompositeTarget {
//!     color,
//!     resolve_target: None,
//!     floor: FloorDepth::Stencil(depth_stencil),
//! };
//! frame.recorder(&reflector, &prepared)?.record(device, encoder, &target, None, |pass, view| {
//!     // upload view.clip_from_world, set a pipeline with view.front_face, draw the scene
//! #   let _ = (pass, view);
//! })?;
//! # Ok(()) }
//! ```
//!
//! # Device features
//!
//! Request what the adapter has of `FLOAT32_BLENDABLE | FLOAT32_FILTERABLE` (the reflection
//! buffer is then `Rgba32Float`, else `Rgba16Float`, which drifts with many attenuation planes)
//! and `CLIP_DISTANCES` (else clip with the oblique near plane). Nothing fails without them; it
//! silently takes the fallback, so ask for them:
//!
//! ```no_run
//! # fn demo(adapter: &wgpu::Adapter) {
//! let wanted = wgpu::Features::FLOAT32_BLENDABLE
//!     | wgpu::Features::FLOAT32_FILTERABLE
//!     | wgpu::Features::CLIP_DISTANCES;
//! let descriptor = wgpu::DeviceDescriptor {
//!     required_features: adapter.features() & wanted,
//!     ..Default::default()
//! };
//! # let _ = descriptor; }
//! ```
//!
//! The format your mirrored pipelines target is [`GlossyReflector::reflection_color_format`]
//! (set it with [`ReflectorDescriptor::reflection_format`]); depth is
//! [`REFLECTION_DEPTH_FORMAT`].
//!
//! # Mirrored pass checklist
//!
//! The pass that [`ReflectionRecorder::begin_reflected_pass`] begins (or `record`'s closure gets) is
//! the caller's scene, drawn again; get these right:
//!
//! - **Don't draw the floor** (the reflector itself) in the mirrored pass: it is the mirror.
//! - **Write alpha 1** from every opaque material: the reflection buffer's alpha is coverage
//!   (clear is alpha 0, "nothing reflected here"), and the composite divides by it to fill
//!   holes. Alpha 0 from a material makes it a hole.
//! - **The floor is additive**: the composite adds the reflection onto what the main pass drew
//!   for the floor, so draw the floor's own (diffuse) colour in the main pass, dark enough that
//!   the sum does not clip.
//! - **The main pass must store** what the mask reads: stencil (`stencil_ops: Some(..)` with
//!   `StoreOp::Store`) for [`FloorMask::Stencil`], depth for [`FloorMask::Depth`].
//! - **`front_face` is [`wgpu::FrontFace::Cw`]** for the mirrored pipelines
//!   ([`ReflectedView::front_face`]): a mirror image flips handedness. With back-face culling
//!   and `Ccw`, you see the inside of every object.
//! - **Clip below the plane**, or geometry under the floor shows up in front of the mirror
//!   ([`ClipMethod`]). Start with the oblique near plane: it needs no shader change at all,
//!   only the matrix from the prepared view (it costs some depth precision far away):
//!
//!   ```wgsl
//!   // ClipMethod::ObliqueNearPlane: your ordinary vertex shader, with
//!   // view.clip_from_world = PreparedFrame::view().clip_from_world (oblique already).
//!   out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
//!   ```
//!
//!   Clip distances are exact, but need `enable clip_distances;`, the device feature, and a
//!   second vertex entry point with its own output struct, since naga rejects
//!   `clip_distances` as a fragment input (the fragment stage reads the other fields only):
//!
//!   ```wgsl
//!   enable clip_distances;
//!   struct ClippedOut {
//!       @builtin(position) position: vec4<f32>,
//!       @builtin(clip_distances) clip_distances: array<f32, 1>,
//!       @location(0) color: vec3<f32>,
//!   }
//!   @vertex
//!   fn vs_clipped(in: VertexIn) -> ClippedOut {
//!       var out: ClippedOut;
//!       out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
//!       // view.clip_plane = PreparedFrame::view().clip_plane_world
//!       out.clip_distances[0] = dot(view.clip_plane, vec4<f32>(in.position, 1.0));
//!       out.color = in.color;
//!       return out;
//!   }
//!   ```
//! - **Stencil**: with [`FloorMask::Stencil`], every opaque pipeline of the main pass uses
//!   [`StencilMask::scene_state`] and draws with stencil reference 0, the floor with
//!   [`StencilMask::reference`]. An engine whose pipelines cannot change takes
//!   [`FloorMask::Depth`] instead.
//! - **MSAA**: set [`ReflectorDescriptor::sample_count`] to the main pass's; give the composite
//!   the multisampled colour and your resolve target ([`CompositeTarget::resolve_target`]).
//!
//! # Debug labels on Mesa's lavapipe
//!
//! Mesa 22.3's lavapipe (the software Vulkan driver of Debian 12) segfaults, without a message,
//! in `vkCmdBeginDebugUtilsLabelEXT` when wgpu's `InstanceFlags::DEBUG` is on, which it is by
//! default in debug builds, and a debug group is pushed. The reflector leaves its debug groups
//! out on that driver ([`DebugGroups::Auto`], [`debug_groups_crash`]); labelled passes are
//! harmless there (the `minimal_floor` example and its test run with them, in the debug
//! profile). If your own code pushes debug groups, create the instance with
//! `InstanceFlags::DISCARD_HAL_LABELS` on that driver (validation stays on), or without
//! `DEBUG`:
//!
//! ```no_run
//! # fn demo(adapter_info: &wgpu::AdapterInfo) {
//! let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
//! descriptor.flags = wgpu::InstanceFlags::default().with_env();
//! // An adapter from a first instance told us which driver this is.
//! if glossy_reflect::debug_groups_crash(adapter_info) {
//!     descriptor.flags |= wgpu::InstanceFlags::DISCARD_HAL_LABELS;
//! }
//! let instance = wgpu::Instance::new(descriptor);
//! # let _ = instance; }
//! ```

mod bindings;
mod composite;
pub mod culling;
mod environment;
mod floor_textures;
mod frame;
pub mod fullscreen;
mod ggx;
#[cfg(test)]
mod layout_check;
mod record;
mod reflector;
mod selection;
mod settings;
mod view;

pub use culling::{Frustum, NdcRect, WorldBounds};
pub use environment::{
    EnvironmentMap, EnvironmentSettings, EquirectImage, ENVIRONMENT_FORMAT, ENVIRONMENT_LEVELS,
    MAX_ENVIRONMENT_SIDE, PREFILTER_SAMPLES,
};
pub use floor_textures::{FloorNormalMap, FloorTextures, FloorTexturesDescriptor, ROUGHNESS_ROWS};
pub use frame::{
    AttenuationPlacement, FrameInputs, FrameStats, PassTimestamps, ReflectionFrame, ReflectionPass,
    ReflectionTargets,
};
pub use ggx::MAX_MIP_LEVELS;
pub use glossy_optics as optics;
pub use glossy_optics::{FitDomain, PlaneOrientation};
pub use record::{
    CompositeTarget, FilteredReflection, FloorDepth, PreparedFrame, ReflectedPass, ReflectedScene,
    ReflectionRecorder,
};
pub use reflector::{
    debug_groups_crash, DebugGroups, FloorMask, GlossyReflector, ReflectorDescriptor, StencilMask,
    REFLECTION_DEPTH_FORMAT,
};
pub use selection::{
    mirrored_frustum, reach_rect, ChosenReflector, MirrorSurface, MirroredCulling, ReflectorSet,
    ReflectorSkips, SelectionOptions, MAX_REFLECTORS,
};
pub use settings::{
    ggx_alpha_from_perceptual, ggx_reflection_scale, Attenuation, CoatLayer, GgxMaterial,
    ModelKind, PaperModel, ReflectionModel, Resolution, DEFAULT_ALPHA, FULL_RESOLUTION_BELOW,
    HALF_RESOLUTION_BELOW, MAX_PLANES, PAPER_REFLECTION_SCALE,
};
pub use view::{CameraView, ClipMethod, DepthConvention, ReflectedView, ReflectorPlane};

/// WGSL sources of the crate, for validation without a GPU and for users who want to read them.
pub mod shaders {
    /// Attenuation planes (paper figure 7), drawn into the reflection buffer.
    pub const ATTENUATION: &str = include_str!("attenuation.wgsl");
    /// Exact per-pixel attenuation A(d, h) over the reflection buffer.
    pub const ANALYTIC: &str = concat!(include_str!("fresnel.wgsl"), include_str!("analytic.wgsl"));
    /// The 4x4 blur at reflection resolution.
    pub const BLUR: &str = include_str!("blur.wgsl");
    /// Bilinear upscale and additive composite into the floor's mask (stencil or depth).
    /// With the override `ENVIRONMENT`, the paper model's environment term.
    pub const COMPOSITE: &str = concat!(
        include_str!("fresnel.wgsl"),
        include_str!("environment.wgsl"),
        include_str!("composite.wgsl")
    );
    /// The full-screen triangle, the vertex stage of every other shader here but attenuation.
    pub const FULLSCREEN: &str = crate::fullscreen::SHADER;
    /// One 2x2 level of the GGX model's mip chain.
    pub const DOWNSAMPLE: &str = include_str!("downsample.wgsl");
    /// The GGX model's lobe filter and energy.
    pub const GGX_FILTER: &str = concat!(
        include_str!("fresnel.wgsl"),
        include_str!("environment.wgsl"),
        include_str!("ggx_filter.wgsl")
    );
    /// The environment lookup: prepend it to a shader of your own (a background, image-based
    /// lighting) that declares the map's three bindings in a group of its choice, bound to an
    /// [`EnvironmentMap`](crate::EnvironmentMap)'s bind group (the file says how).
    pub const ENVIRONMENT: &str = include_str!("environment.wgsl");
    /// The environment map's GGX prefilter and its f32 upload.
    pub const PREFILTER: &str = include_str!("prefilter.wgsl");
    /// Every shader with its name.
    pub const ALL: [(&str, &str); 8] = [
        ("fullscreen.wgsl", FULLSCREEN),
        ("attenuation.wgsl", ATTENUATION),
        ("analytic.wgsl", ANALYTIC),
        ("blur.wgsl", BLUR),
        ("composite.wgsl", COMPOSITE),
        ("downsample.wgsl", DOWNSAMPLE),
        ("ggx_filter.wgsl", GGX_FILTER),
        ("prefilter.wgsl", PREFILTER),
    ];
}

/// Everything that can go wrong when configuring or preparing a reflection.
#[derive(Debug, thiserror::Error)]
pub enum ReflectError {
    /// A setting is out of its documented range (the message names it and the range).
    #[error("invalid setting: {0}")]
    InvalidSettings(String),
    /// An input is outside its allowed range.
    #[error("{field} is {value}, outside {range}")]
    OutOfRange {
        /// The input, as `Type::field`.
        field: &'static str,
        /// Its value, as given.
        value: String,
        /// What it may be.
        range: String,
    },
    /// The optics model rejected its parameters (eye height, alpha, ior, plane count, ...).
    #[error(transparent)]
    Optics(#[from] glossy_optics::OpticsError),
    /// The depth-stencil format given for the main pass has no stencil aspect, so the floor
    /// cannot mask the composite.
    #[error("depth-stencil format {0:?} has no stencil aspect; use Depth24PlusStencil8 or Depth32FloatStencil8")]
    NoStencil(wgpu::TextureFormat),
    /// The depth mask ([`FloorMask::Depth`]) was asked for with a format without depth.
    #[error("depth-stencil format {0:?} has no depth aspect, which the depth floor mask reads")]
    NoDepth(wgpu::TextureFormat),
    /// The composite was given the main pass's depth in the form of the other floor mask.
    #[error("the reflector's floor mask is {mask}, but the composite target's floor is {given}")]
    FloorDepth {
        /// The reflector's [`FloorMask`].
        mask: &'static str,
        /// The [`FloorDepth`] given.
        given: &'static str,
    },
    /// A [`PreparedFrame`] was recorded on a frame other than the one it was prepared on, or
    /// after a later prepare of that frame.
    #[error("the prepared frame is prepare number {prepared}, but the frame is at prepare number {frame}: record what its last prepare returned")]
    StalePrepare {
        /// The prepare count the prepared frame was made at.
        prepared: u64,
        /// The frame's prepare count now.
        frame: u64,
    },
    /// A [`PreparedFrame`] was recorded on another [`ReflectionFrame`] than the one that
    /// prepared it.
    #[error("the prepared frame was prepared by another reflection frame")]
    OtherFrame,
    /// The sample count is not 1, 2, 4, 8 or 16.
    #[error("sample count {0} is not 1, 2, 4, 8 or 16")]
    SampleCount(u32),
    /// The reflection format override cannot hold the reflection: it needs four channels
    /// (alpha is coverage) and must render, blend and filter on the device.
    #[error("reflection format {0:?} is not a four-channel colour format that this device renders, blends and filters")]
    ReflectionFormat(wgpu::TextureFormat),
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
