//! The reference renderer of glossy: draws a [`glossy_scene::Scene`] with the reflections of
//! [`glossy_reflect`], headless (for the command line and the tests) or into a window's surface
//! (for the viewer).
//!
//! It is also the worked example of integrating glossy-reflect into a renderer: the scene's
//! pipelines use [`glossy_reflect::StencilMask::scene_state`] so the floor writes the mask, and the
//! mirrored pass uses flipped winding and clip distances (`scene_clip.wgsl`) or the oblique near
//! plane.

pub mod blit;
pub mod camera;
pub mod culling;
pub mod driver;
pub mod environment;
mod frame;
mod gpu;
pub mod ibl;
// The uniform layout checks of glossy-reflect's tests, the same file compiled into ours: its
// helpers are crate-private test support, which another crate's tests cannot reach, and
// making them public would put naga test helpers into the library's API.
#[cfg(test)]
#[path = "../../reflect/src/layout_check.rs"]
mod layout_check;
mod lighting;
mod offscreen;
pub mod reflection_lod;
mod scene_gpu;
pub mod timing;
pub mod watchdog;

pub use frame::{
    DebugView, FrameReport, Mode, ReflectorReport, RenderOptions, Renderer, SceneMaterials,
    BACKGROUND, DEFAULT_MAX_REFLECTORS, MASK_SHADER,
};
/// The peer techniques (the glossy-peers crate), which the renderer draws in its peer modes.
pub use glossy_peers as peers;
pub use glossy_reflect::EnvironmentSettings;
/// The reflector set's cap and skip counters, which [`FrameReport`] carries.
pub use glossy_reflect::{ReflectorSkips, MAX_REFLECTORS};
pub use gpu::{BackendChoice, Gpu};
pub use offscreen::{
    create_frame_texture, read_texture, render_to_image, Readback, OFFSCREEN_FORMAT,
};
pub use peers::{PeerFrame, PeerInputs, PeerReflector, PeerStats, PeerTechnique};
pub use reflection_lod::ReflectionLod;
pub use scene_gpu::{
    scene_shader, scene_shader_with_clip_distances, DrawCounts, GpuScene, ScenePipelines,
    SceneReflector, MAIN_DEPTH_FORMAT, SCENE_CLIP_SHADER,
};
pub use timing::{FrameTimings, GpuTimer, PassTime};
pub use watchdog::{FrameWatch, DEFAULT_FRAME_TIMEOUT};

use glossy_reflect::{CameraView, ReflectorPlane};
use glossy_scene::{NamedView, Scene};

/// Near plane of the renderer's cameras in metres.
pub const NEAR_M: f32 = 0.05;
/// Far plane of the renderer's cameras in metres.
pub const FAR_M: f32 = 500.0;

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A peer technique rejected its inputs.
    #[error(transparent)]
    Peer(#[from] glossy_peers::PeerError),
    /// No adapter could be opened on the requested backends (each attempt's reason given).
    #[error("no usable GPU adapter ({0}); on a machine without a GPU install Mesa's lavapipe (apt-get install mesa-vulkan-drivers libvulkan1)")]
    NoAdapter(String),
    /// The backend asked for is not in this build of wgpu on this platform.
    #[error(
        "the {backend} backend is not available on this platform (this build has {available})"
    )]
    BackendUnavailable {
        /// The backend asked for (`metal`, `dx12`, ...).
        backend: &'static str,
        /// The backends this build has, comma-separated.
        available: String,
    },
    /// The output size is zero or above the device's texture limit.
    #[error("image size {width}x{height} is not within 1..={max} pixels per side on this adapter")]
    InvalidSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The adapter's `max_texture_dimension_2d`.
        max: u32,
    },
    /// [`RenderOptions::max_reflectors`] is outside 1 to [`MAX_REFLECTORS`].
    #[error("at most {value} reflectors per frame is not within 1..={max}")]
    MaxReflectors {
        /// The value asked for.
        value: u32,
        /// [`MAX_REFLECTORS`].
        max: u32,
    },
    /// The scene is invalid or does not fit the device.
    #[error("scene: {0}")]
    Scene(String),
    /// An environment file could not be used (the reason says what to do).
    #[error("environment {}: {reason}", path.display())]
    Environment {
        /// The file given.
        path: std::path::PathBuf,
        /// What is wrong with it, and what to do.
        reason: String,
    },
    /// The reflection could not be set up.
    #[error(transparent)]
    Reflect(#[from] glossy_reflect::ReflectError),
    /// The GPU failed while reading back or waiting.
    #[error("GPU: {0}")]
    Gpu(String),
    /// [`driver::ANISOTROPY_ENV`] is set to something other than a whole number in range.
    #[error("{env} `{value}` is not a whole number within 1..={max}", env = driver::ANISOTROPY_ENV)]
    Anisotropy {
        /// The variable's value.
        value: String,
        /// [`driver::MAX_ANISOTROPY`].
        max: u16,
    },
    /// A frame's work did not finish on the device within the frame timeout
    /// ([`Gpu::set_frame_timeout`]); the device still runs it, so it can only be abandoned
    /// ([`Gpu::abandon`]).
    #[error("the frame of {width}x{height} pixels in mode {mode} did not finish on the GPU within {timeout_s} s")]
    FrameTimeout {
        /// The frame's width in pixels.
        width: u32,
        /// Its height.
        height: u32,
        /// Its mode.
        mode: &'static str,
        /// The timeout in seconds.
        timeout_s: f64,
    },
    /// A frame timeout of zero was asked for.
    #[error("frame timeout {seconds} s is not above 0 s")]
    FrameTimeoutRange {
        /// The timeout asked for in seconds.
        seconds: f64,
    },
    /// The device was lost (driver reset, GPU removed, or `Device::destroy`); nothing made on
    /// it works any more.
    #[error("the GPU device was lost ({0})")]
    DeviceLost(String),
}

/// The camera of a named view for an image of `size`: perspective, or orthographic where the
/// view has [`NamedView::ortho_half_height_m`] (its width then follows the image's aspect
/// ratio). Both use [`NEAR_M`] and [`FAR_M`]; the mirrored camera of glossy-reflect is the same
/// projection behind the reflected view matrix, so reflections work under either.
pub fn camera_for_view(view: &NamedView, size: [u32; 2]) -> CameraView {
    let aspect = size[0] as f32 / size[1].max(1) as f32;
    let camera = CameraView::look_at(view.eye, view.target, view.fov_y_deg, aspect, NEAR_M, FAR_M);
    match view.ortho_half_height_m {
        Some(half_height_m) => CameraView {
            clip_from_view: glam::Mat4::orthographic_rh(
                -half_height_m * aspect,
                half_height_m * aspect,
                -half_height_m,
                half_height_m,
                NEAR_M,
                FAR_M,
            ),
            ..camera
        },
        None => camera,
    }
}

/// The reflector plane of a scene, as glossy-reflect takes it.
pub fn reflector_plane(scene: &Scene) -> Option<ReflectorPlane> {
    scene.reflector().map(|r| ReflectorPlane {
        normal: r.plane.normal,
        offset: r.plane.offset,
    })
}
