//! The peer techniques `glossy bench` compares the paper's method against, in glossy-reflect's
//! shape (a reflector and a frame) and drawn by the renderer with the same scene pipelines, so
//! that only the reflection technique differs (docs/peers.md):
//!
//! - [`PeerTechnique::GaussFullres`]: Babylon.js `MirrorTexture` with `blurKernel`: the mirrored
//!   scene at full resolution, a separable Gaussian (two passes, linear-sampling taps) sized to
//!   the glossiness, composited into the stencil mask;
//! - [`PeerTechnique::KawaseDepth`]: @react-three/drei `MeshReflectorMaterial`: the mirrored scene
//!   at half resolution per axis, five Kawase passes, and a composite that mixes sharp and
//!   blurred by the height of the reflected point (drei's `minDepthThreshold`,
//!   `maxDepthThreshold`, `depthScale`, `depthToBlurRatioBias`);
//! - [`PeerTechnique::Accum16`]: Diefenbach (1996): 16 mirrored renders about planes whose normals
//!   are jittered within the lobe, averaged in a float accumulation buffer, composited.
//!
//! A [`PeerReflector`] holds the immutable pipelines and layouts; a [`PeerFrame`] the per-frame
//! targets and uniforms. [`PeerFrame::record`] validates, uploads and records every pass of one
//! technique; the caller draws its scene in a callback, once per mirrored render.

use glam::{Mat4, Vec2, Vec3};
use glossy_reflect::fullscreen::{
    color_pass, read_only_depth_stencil, ColorTarget, Fullscreen, FullscreenPipeline,
};
use glossy_reflect::{
    CameraView, ClipMethod, PaperModel, ReflectError, ReflectedView, ReflectorPlane, StencilMask,
    REFLECTION_DEPTH_FORMAT,
};

/// Where a pass's GPU timestamps go: the renderer's timer, or anything that hands out timestamp
/// writes by pass name.
pub trait PassTimer {
    /// Timestamp writes for the next pass, registered under `name`; `None` leaves it untimed.
    fn pass_writes(&self, name: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>>;
}

/// Everything that can go wrong when configuring or recording a peer technique.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// glossy-reflect rejected the settings, the camera or the plane.
    #[error(transparent)]
    Reflect(#[from] ReflectError),
    /// The output size is zero or above the device's texture limit.
    #[error("image size {width}x{height} is not within 1..={max} pixels per side on this adapter")]
    InvalidSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// The device's `max_texture_dimension_2d`.
        max: u32,
    },
}

/// WGSL of the separable Gaussian blur (gauss-fullres).
pub const GAUSS_BLUR_SHADER: &str = include_str!("gauss_blur.wgsl");
/// WGSL of one Kawase blur pass (kawase-depth).
pub const KAWASE_BLUR_SHADER: &str = include_str!("kawase_blur.wgsl");
/// WGSL of the weighted accumulation of one jittered render (accum-16).
pub const ACCUMULATE_SHADER: &str = include_str!("accumulate.wgsl");
/// WGSL of the composite shared by the three peers.
pub const PEER_COMPOSITE_SHADER: &str = include_str!("composite.wgsl");
/// Every peer shader with its file name, for validation.
pub const PEER_SHADERS: [(&str, &str); 4] = [
    ("peers/gauss_blur.wgsl", GAUSS_BLUR_SHADER),
    ("peers/kawase_blur.wgsl", KAWASE_BLUR_SHADER),
    ("peers/accumulate.wgsl", ACCUMULATE_SHADER),
    ("peers/composite.wgsl", PEER_COMPOSITE_SHADER),
];

/// Babylon.js's usual cap on `blurKernel`: the Gaussian's full width (6 sigma) in pixels.
pub const GAUSS_MAX_KERNEL_PX: f32 = 64.0;
/// Most taps one Gaussian pass may fetch: the centre plus 16 merged pairs per side, enough for
/// the capped 64-pixel kernel (radius 32 texels).
pub const GAUSS_MAX_TAPS: usize = 33;
/// Height of the reference object whose lobe footprint sizes the Gaussian, as a multiple of the
/// eye height: an object as tall as the eye (1.65 m in the paper's figure 5).
pub const REFERENCE_HEIGHT_RATIO: f32 = 1.0;
/// Resolution of kawase-depth's reflection per axis, relative to the output (drei's
/// `resolution` is absolute; its examples use 1024 to 2048 for screens about twice that).
pub const KAWASE_RESOLUTION_SCALE: f32 = 0.5;
/// Kawase kernel offsets k of the five passes (postprocessing's `KernelSize.LARGE`, drei's
/// `ConvolutionMaterial`): pass i fetches at +-(k_i + 0.5) texels times the scale.
pub const KAWASE_KERNEL: [f32; 5] = [0.0, 1.0, 2.0, 2.0, 3.0];
/// Largest offset scale of the Kawase passes (beyond it the four diagonal taps leave gaps).
pub const KAWASE_MAX_SCALE: f32 = 4.0;
/// drei's `minDepthThreshold`, here as a height above the plane in units of the eye height.
pub const MIN_DEPTH_THRESHOLD: f32 = 0.0;
/// drei's `maxDepthThreshold`, in units of the eye height: fully blurred from the reference
/// height on, where the blurred image has the lobe's size.
pub const MAX_DEPTH_THRESHOLD: f32 = REFERENCE_HEIGHT_RATIO;
/// drei's `depthScale`.
pub const DEPTH_SCALE: f32 = 1.0;
/// drei's `depthToBlurRatioBias` (its default): a floor of blur even at contact points.
pub const DEPTH_TO_BLUR_RATIO_BIAS: f32 = 0.25;
/// Mirrored renders of accum-16.
pub const ACCUM_SAMPLES: usize = 16;
/// Entries of the Fresnel table of the composite, uniformly spaced in cos(theta).
const FRESNEL_TABLE: usize = 64;
/// The golden angle in radians, the angular step of the Vogel (Fibonacci) disc.
const GOLDEN_ANGLE_RAD: f32 = 2.399_963_3;

/// Which peer technique.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PeerTechnique {
    /// Full-resolution mirror and a separable Gaussian sized to the glossiness (Babylon.js).
    GaussFullres,
    /// Half-resolution mirror, Kawase passes and a depth-driven sharp/blurred mix (drei).
    KawaseDepth,
    /// 16 jittered mirrors accumulated (Diefenbach 1996).
    Accum16,
}

impl PeerTechnique {
    /// Every technique.
    pub const ALL: [PeerTechnique; 3] = [
        PeerTechnique::GaussFullres,
        PeerTechnique::KawaseDepth,
        PeerTechnique::Accum16,
    ];

    /// `gauss-fullres`, `kawase-depth` or `accum-16`.
    pub fn name(self) -> &'static str {
        match self {
            PeerTechnique::GaussFullres => "gauss-fullres",
            PeerTechnique::KawaseDepth => "kawase-depth",
            PeerTechnique::Accum16 => "accum-16",
        }
    }

    /// Mirrored renders of the scene per frame.
    pub fn reflected_renders(self) -> u32 {
        match self {
            PeerTechnique::Accum16 => ACCUM_SAMPLES as u32,
            _ => 1,
        }
    }

    /// Reflection buffer size for an output of `output_size`.
    pub fn reflection_size(self, output_size: [u32; 2]) -> [u32; 2] {
        match self {
            PeerTechnique::KawaseDepth => output_size
                .map(|v| ((v as f32 * KAWASE_RESOLUTION_SCALE).round() as u32).clamp(1, v.max(1))),
            _ => output_size,
        }
    }

    /// Render passes [`PeerFrame::record`] records, each timed under its name when given a
    /// [`PassTimer`] (size the timer for these plus the caller's own passes).
    pub fn timed_passes(self) -> u32 {
        match self {
            PeerTechnique::GaussFullres => GAUSS_PASSES.len() as u32,
            PeerTechnique::KawaseDepth => KAWASE_PASSES.len() as u32,
            PeerTechnique::Accum16 => 2 * ACCUM_SAMPLES as u32 + 1,
        }
    }

    /// Full-screen triangles the technique's own passes draw (blur, accumulation, composite).
    pub fn own_triangles(self) -> u64 {
        match self {
            PeerTechnique::GaussFullres => 3,
            PeerTechnique::KawaseDepth => KAWASE_KERNEL.len() as u64 + 1,
            PeerTechnique::Accum16 => ACCUM_SAMPLES as u64 + 1,
        }
    }
}

impl std::fmt::Display for PeerTechnique {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What one recorded peer frame did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeerStats {
    /// The technique.
    pub technique: PeerTechnique,
    /// Mirrored renders of the scene (the callback's calls).
    pub reflected_renders: u32,
    /// Size of the mirrored render target in pixels.
    pub reflection_size: [u32; 2],
    /// Triangles of the technique's own passes (full-screen triangles), not the scene's.
    pub triangles: u64,
    /// Render passes recorded, mirrored renders included.
    pub passes: u32,
    /// Gaussian sigma in output pixels that sized the blur (gauss-fullres after Babylon's cap;
    /// kawase-depth the target the offsets were scaled to; accum-16 the disc's equivalent).
    pub blur_sigma_px: f32,
}

/// What [`PeerFrame::record`] needs each frame.
#[derive(Clone, Copy, Debug)]
pub struct PeerInputs<'a> {
    /// Which technique.
    pub technique: PeerTechnique,
    /// The camera of the main pass.
    pub camera: CameraView,
    /// The reflecting plane.
    pub plane: ReflectorPlane,
    /// Size of the main pass's colour target in pixels.
    pub output_size: [u32; 2],
    /// The material: `alpha_deg`, `ior` and `fresnel` are used; the paper's attenuation, fade
    /// rate, blur and reflection scale belong to its technique and are ignored.
    pub settings: &'a PaperModel,
    /// How the caller's mirrored pipeline clips below the plane.
    pub clip_method: ClipMethod,
}

/// Keep in sync with `GaussUniforms` in gauss_blur.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct GaussUniforms {
    step_uv: [f32; 4],
    taps: [[f32; 4]; GAUSS_MAX_TAPS],
}
const _: () = assert!(size_of::<GaussUniforms>() == 16 + 16 * GAUSS_MAX_TAPS);

/// Keep in sync with `KawaseUniforms` in kawase_blur.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct KawaseUniforms {
    texel_uv: [f32; 4],
}
const _: () = assert!(size_of::<KawaseUniforms>() == 16);

/// Keep in sync with `AccumulateUniforms` in accumulate.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct AccumulateUniforms {
    weight: [f32; 4],
}
const _: () = assert!(size_of::<AccumulateUniforms>() == 16);

/// Keep in sync with `CompositeUniforms` in composite.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct CompositeUniforms {
    world_from_clip: [[f32; 4]; 4],
    reflected_world_from_clip: [[f32; 4]; 4],
    eye_world: [f32; 4],
    plane: [f32; 4],
    depth_mix: [f32; 4],
    params: [f32; 4],
    fresnel: [[f32; 4]; FRESNEL_TABLE / 4],
}
const _: () = assert!(size_of::<CompositeUniforms>() == 448);

/// Radius in output pixels of the lobe's footprint for the reference object: a cone of
/// half-angle alpha from the floor point reaches an object of height h with radius
/// r = L tan(alpha), L = h / (e + h) D, with D the eye's distance to the mirror image (paper
/// figure 5, `glossy_optics::relative_blur_radius`). Seen from the eye that is the angle
/// r / D = tan(alpha) h / (e + h), independent of the distance, i.e. tan(alpha) / 2 for
/// h = e; times the focal length in pixels it is the screen radius.
pub fn lobe_radius_px(alpha_deg: f32, focal_px: f32) -> f32 {
    let h = REFERENCE_HEIGHT_RATIO;
    alpha_deg.to_radians().tan() * h / (1.0 + h) * focal_px
}

/// Gaussian sigma of a uniform disc of radius `radius`: the disc's per-axis variance is
/// radius^2 / 4, so matching second moments gives sigma = radius / 2.
pub fn disc_sigma(radius: f32) -> f32 {
    radius / 2.0
}

/// The focal length in pixels of `camera` for an image `height_px` tall.
pub fn focal_px(camera: &CameraView, height_px: u32) -> f32 {
    camera.clip_from_view.y_axis.y * height_px as f32 / 2.0
}

/// gauss-fullres's sigma in pixels: the lobe's disc, capped so that Babylon's kernel width
/// (6 sigma) stays within [`GAUSS_MAX_KERNEL_PX`].
pub fn gauss_sigma_px(alpha_deg: f32, focal_px: f32) -> f32 {
    disc_sigma(lobe_radius_px(alpha_deg, focal_px)).min(GAUSS_MAX_KERNEL_PX / 6.0)
}

/// Linear-sampling taps (offset in texels, weight) of a normalised discrete Gaussian of
/// `sigma` texels truncated at 3 sigma (at most 32 texels): the centre texel alone, then each
/// pair of neighbours (i, i + 1) merged into one bilinear fetch at their weighted mean offset.
pub fn gauss_taps(sigma: f32) -> Vec<[f32; 2]> {
    // NaN and tiny sigmas alike mean no blur.
    if sigma.is_nan() || sigma <= 1e-3 {
        return vec![[0.0, 1.0]];
    }
    let radius = ((3.0 * sigma).ceil() as usize).clamp(1, GAUSS_MAX_TAPS - 1);
    let weight = |i: usize| (-((i * i) as f32) / (2.0 * sigma * sigma)).exp();
    let total: f32 = weight(0) + 2.0 * (1..=radius).map(weight).sum::<f32>();
    let mut taps = vec![[0.0, weight(0) / total]];
    let mut i = 1;
    while i <= radius {
        let (w0, w1) = (weight(i), if i < radius { weight(i + 1) } else { 0.0 });
        let w = w0 + w1;
        let offset = (i as f32 * w0 + (i + 1) as f32 * w1) / w;
        taps.push([offset, w / total]);
        taps.push([-offset, w / total]);
        i += 2;
    }
    taps
}

/// Per-axis standard deviation in texels of the five Kawase passes with offsets scaled by
/// `scale`: a pass fetching at +-o averages two bilinear taps, each of variance f (1 - f) for
/// the fractional part f of o, so it adds o^2 + f (1 - f); passes add variances.
pub fn kawase_sigma_texels(scale: f32) -> f32 {
    KAWASE_KERNEL
        .iter()
        .map(|k| {
            let o = scale * (k + 0.5);
            let f = o.fract();
            o * o + f * (1.0 - f)
        })
        .sum::<f32>()
        .sqrt()
}

/// The offset scale that makes the Kawase passes a Gaussian of `sigma_texels` (bisection;
/// the sigma grows with the scale), clamped to [0, KAWASE_MAX_SCALE].
pub fn kawase_scale(sigma_texels: f32) -> f32 {
    if sigma_texels.is_nan() || sigma_texels <= 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f32, KAWASE_MAX_SCALE);
    if kawase_sigma_texels(hi) <= sigma_texels {
        return hi;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if kawase_sigma_texels(mid) < sigma_texels {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// accum-16's jittered plane slopes (in the plane's tangent frame): a Vogel (Fibonacci) disc of
/// [`ACCUM_SAMPLES`] points, uniform in area, of radius tan(alpha / 2). Tilting the mirror by
/// beta turns the reflected ray by 2 beta, so normals within alpha / 2 give reflected rays
/// within the paper's cone of half-angle alpha (figure 3), the cone the other techniques size
/// their blur to.
pub fn accum_slopes(alpha_deg: f32) -> [Vec2; ACCUM_SAMPLES] {
    let radius = (0.5 * alpha_deg.to_radians()).tan();
    std::array::from_fn(|i| {
        let r = ((i as f32 + 0.5) / ACCUM_SAMPLES as f32).sqrt() * radius;
        let theta = i as f32 * GOLDEN_ANGLE_RAD;
        Vec2::new(r * theta.cos(), r * theta.sin())
    })
}

/// The jittered planes of accum-16: each passes through the point of `plane` under the eye and
/// has its normal tilted by one of [`accum_slopes`].
pub fn accum_planes(
    plane: &ReflectorPlane,
    eye_world: Vec3,
    alpha_deg: f32,
) -> Vec<ReflectorPlane> {
    let n = plane.normal.normalize();
    let pivot = eye_world - n * plane.height_of(eye_world);
    let (t1, t2) = n.any_orthonormal_pair();
    accum_slopes(alpha_deg)
        .iter()
        .map(|s| {
            let normal = (n + s.x * t1 + s.y * t2).normalize();
            ReflectorPlane {
                normal,
                offset: -normal.dot(pivot),
            }
        })
        .collect()
}

/// The Fresnel table of the composite: F(cos theta) for cos theta = i / 63 (glossy-optics).
fn fresnel_table(ior: f32) -> [[f32; 4]; FRESNEL_TABLE / 4] {
    let mut table = [[0.0; 4]; FRESNEL_TABLE / 4];
    for i in 0..FRESNEL_TABLE {
        let cos = i as f64 / (FRESNEL_TABLE - 1) as f64;
        table[i / 4][i % 4] =
            glossy_reflect::optics::fresnel_dielectric(cos, f64::from(ior)) as f32;
    }
    table
}

/// The table's linear interpolation at `cos`, as composite.wgsl evaluates it.
pub fn fresnel_interpolated(ior: f32, cos: f32) -> f32 {
    let table = fresnel_table(ior);
    let entry = |i: usize| table[i / 4][i % 4];
    let x = cos.clamp(0.0, 1.0) * (FRESNEL_TABLE - 1) as f32;
    let i = (x as usize).min(FRESNEL_TABLE - 2);
    let f = x - i as f32;
    entry(i) + (entry(i + 1) - entry(i)) * f
}

fn mat(m: Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

/// Pipelines and layouts of the three peers for one output format. Immutable.
#[derive(Debug)]
pub struct PeerReflector {
    sampled_layout: wgpu::BindGroupLayout,
    gauss_layout: wgpu::BindGroupLayout,
    composite_layout: wgpu::BindGroupLayout,
    gauss_pipeline: wgpu::RenderPipeline,
    kawase_pipeline: wgpu::RenderPipeline,
    accumulate_pipeline: wgpu::RenderPipeline,
    /// Indexed by `2 * depth_mix + fresnel` (the composite's override constants).
    composite_pipelines: [wgpu::RenderPipeline; 4],
    sampler: wgpu::Sampler,
    color_format: wgpu::TextureFormat,
}

fn uniform_entry(binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

fn texture_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// Colour += source, alpha left alone (the composite) or added (the accumulation).
fn additive(alpha: bool) -> wgpu::BlendState {
    let one = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    };
    wgpu::BlendState {
        color: one,
        alpha: if alpha {
            one
        } else {
            wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            }
        },
    }
}

impl PeerReflector {
    /// Creates the pipelines for compositing onto `output_format` inside the stencil mask
    /// ([`StencilMask::DEFAULT`]) of a `depth_stencil_format` target (which must have a stencil
    /// aspect), with mirrored renders in `color_format` (the glossy reflector's, so one
    /// mirrored scene pipeline serves both).
    pub fn new(
        device: &wgpu::Device,
        fullscreen: &Fullscreen,
        output_format: wgpu::TextureFormat,
        depth_stencil_format: wgpu::TextureFormat,
        color_format: wgpu::TextureFormat,
    ) -> Result<Self, PeerError> {
        if !depth_stencil_format.has_stencil_aspect() {
            return Err(ReflectError::NoStencil(depth_stencil_format).into());
        }
        // The Kawase passes and the accumulation share a layout: 16 bytes of uniforms, a
        // filterable texture, a sampler (the accumulation loads texels, the sampler is unused).
        let sampled = |label: &str, uniform_bytes: usize| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[
                    uniform_entry(0, uniform_bytes),
                    texture_entry(1, true),
                    sampler_entry(2),
                ],
            })
        };
        let sampled_layout = sampled("peer sampled", size_of::<KawaseUniforms>());
        let gauss_layout = sampled("peer gauss blur", size_of::<GaussUniforms>());
        const _: () = assert!(size_of::<KawaseUniforms>() == size_of::<AccumulateUniforms>());
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("peer composite"),
            entries: &[
                uniform_entry(0, size_of::<CompositeUniforms>()),
                texture_entry(1, true),
                texture_entry(2, true),
                texture_entry(3, false),
                sampler_entry(4),
            ],
        });
        let module = |label: &str, source: &str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
        };
        let pipeline = |label: &str,
                        layout: &wgpu::BindGroupLayout,
                        module: &wgpu::ShaderModule,
                        constants: &[(&str, f64)],
                        target: wgpu::ColorTargetState,
                        depth_stencil: Option<wgpu::DepthStencilState>| {
            fullscreen.pipeline(
                device,
                &FullscreenPipeline {
                    label,
                    bind_group_layouts: &[layout],
                    module,
                    fragment_entry: "fs_main",
                    constants,
                    target,
                    depth_stencil,
                    sample_count: 1,
                },
            )
        };
        let blended =
            |format: wgpu::TextureFormat, blend: Option<wgpu::BlendState>| wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            };
        let gauss_pipeline = pipeline(
            "peer gauss blur",
            &gauss_layout,
            &module("peer gauss blur", GAUSS_BLUR_SHADER),
            &[],
            blended(color_format, None),
            None,
        );
        let kawase_pipeline = pipeline(
            "peer kawase blur",
            &sampled_layout,
            &module("peer kawase blur", KAWASE_BLUR_SHADER),
            &[],
            blended(color_format, None),
            None,
        );
        let accumulate_pipeline = pipeline(
            "peer accumulate",
            &sampled_layout,
            &module("peer accumulate", ACCUMULATE_SHADER),
            &[],
            blended(color_format, Some(additive(true))),
            None,
        );
        let composite_module = module("peer composite", PEER_COMPOSITE_SHADER);
        let composite_pipelines = std::array::from_fn(|i| {
            let (depth_mix, fresnel) = (i / 2, i % 2);
            pipeline(
                &format!("peer composite (depth mix {depth_mix}, fresnel {fresnel})"),
                &composite_layout,
                &composite_module,
                &[("DEPTH_MIX", depth_mix as f64), ("FRESNEL", fresnel as f64)],
                blended(output_format, Some(additive(false))),
                Some(wgpu::DepthStencilState {
                    format: depth_stencil_format,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::Always),
                    stencil: StencilMask::DEFAULT.inside_state(),
                    bias: wgpu::DepthBiasState::default(),
                }),
            )
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("peer linear clamp"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        Ok(Self {
            sampled_layout,
            gauss_layout,
            composite_layout,
            gauss_pipeline,
            kawase_pipeline,
            accumulate_pipeline,
            composite_pipelines,
            sampler,
            color_format,
        })
    }

    /// Per-frame state for these pipelines.
    pub fn create_frame(&self, device: &wgpu::Device) -> PeerFrame {
        PeerFrame::new(device)
    }
}

/// Render targets of one technique at one output size, and the bind groups that read them.
#[derive(Debug)]
struct PeerTargets {
    technique: PeerTechnique,
    output_size: [u32; 2],
    reflection_size: [u32; 2],
    /// The mirrored scene (gauss-fullres: also the vertical pass's output).
    color: wgpu::TextureView,
    depth: wgpu::TextureView,
    /// gauss: horizontal result; kawase: ping; accum: the accumulation buffer.
    a: wgpu::TextureView,
    /// kawase: pong.
    b: Option<wgpu::TextureView>,
    /// Per blur or accumulation pass: the bind group of its source.
    passes: Vec<wgpu::BindGroup>,
    composite: wgpu::BindGroup,
}

/// Per-frame state of the peers: targets (recreated when the technique or the size changes)
/// and uniform buffers.
#[derive(Debug)]
pub struct PeerFrame {
    gauss_uniforms: [wgpu::Buffer; 2],
    kawase_uniforms: Vec<wgpu::Buffer>,
    accumulate_uniforms: wgpu::Buffer,
    composite_uniforms: wgpu::Buffer,
    targets: Option<PeerTargets>,
}

fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Names of the passes (static for the GPU timer).
const GAUSS_PASSES: [&str; 4] = [
    "gauss-fullres reflected scene",
    "gauss-fullres blur horizontal",
    "gauss-fullres blur vertical",
    "gauss-fullres composite",
];
const KAWASE_PASSES: [&str; 7] = [
    "kawase-depth reflected scene",
    "kawase-depth blur 1",
    "kawase-depth blur 2",
    "kawase-depth blur 3",
    "kawase-depth blur 4",
    "kawase-depth blur 5",
    "kawase-depth composite",
];
const ACCUM_REFLECTED_PASS: &str = "accum-16 reflected scene";
const ACCUM_ACCUMULATE_PASS: &str = "accum-16 accumulate";
const ACCUM_COMPOSITE_PASS: &str = "accum-16 composite";
const _: () = assert!(KAWASE_PASSES.len() == KAWASE_KERNEL.len() + 2);

/// The mirrored views a technique draws, in the order [`PeerFrame::record`] calls the scene
/// callback with them.
pub fn reflected_views(
    technique: PeerTechnique,
    camera: &CameraView,
    plane: &ReflectorPlane,
    alpha_deg: f32,
    clip_method: ClipMethod,
) -> Result<Vec<ReflectedView>, PeerError> {
    let mirror = ReflectedView::new(camera, plane, clip_method)?;
    match technique {
        PeerTechnique::Accum16 => accum_planes(plane, mirror.eye_world, alpha_deg)
            .iter()
            .map(|p| ReflectedView::new(camera, p, clip_method).map_err(PeerError::from))
            .collect(),
        _ => Ok(vec![mirror]),
    }
}

impl PeerFrame {
    fn new(device: &wgpu::Device) -> Self {
        Self {
            gauss_uniforms: [
                uniform_buffer(device, "peer gauss horizontal", size_of::<GaussUniforms>()),
                uniform_buffer(device, "peer gauss vertical", size_of::<GaussUniforms>()),
            ],
            kawase_uniforms: (0..KAWASE_KERNEL.len())
                .map(|i| {
                    uniform_buffer(
                        device,
                        &format!("peer kawase pass {}", i + 1),
                        size_of::<KawaseUniforms>(),
                    )
                })
                .collect(),
            accumulate_uniforms: uniform_buffer(
                device,
                "peer accumulate",
                size_of::<AccumulateUniforms>(),
            ),
            composite_uniforms: uniform_buffer(
                device,
                "peer composite",
                size_of::<CompositeUniforms>(),
            ),
            targets: None,
        }
    }

    /// Checks the inputs without recording anything: size within the device's limits, eye
    /// above the plane, a sane camera, alpha in [0, 45) degrees and ior > 1.
    pub fn validate(device: &wgpu::Device, inputs: &PeerInputs<'_>) -> Result<(), PeerError> {
        let max = device.limits().max_texture_dimension_2d;
        let [width, height] = inputs.output_size;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(PeerError::InvalidSize { width, height, max });
        }
        let view = ReflectedView::new(&inputs.camera, &inputs.plane, inputs.clip_method)?;
        let eye_height_m = inputs.plane.height_of(view.eye_world) / inputs.plane.normal.length();
        inputs
            .settings
            .optics(eye_height_m)?
            .validate()
            .map_err(ReflectError::from)?;
        Ok(())
    }

    fn create_targets(
        &self,
        device: &wgpu::Device,
        reflector: &PeerReflector,
        technique: PeerTechnique,
        output_size: [u32; 2],
    ) -> PeerTargets {
        let size = technique.reflection_size(output_size);
        let texture = |label: &str, format: wgpu::TextureFormat| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                        | wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let name = technique.name();
        let color = texture(&format!("{name} reflection colour"), reflector.color_format);
        let depth = texture(&format!("{name} reflection depth"), REFLECTION_DEPTH_FORMAT);
        let a = texture(
            &format!(
                "{name} {}",
                match technique {
                    PeerTechnique::GaussFullres => "horizontal blur",
                    PeerTechnique::KawaseDepth => "blur ping",
                    PeerTechnique::Accum16 => "accumulation",
                }
            ),
            reflector.color_format,
        );
        let b = (technique == PeerTechnique::KawaseDepth)
            .then(|| texture(&format!("{name} blur pong"), reflector.color_format));
        let sampled = |label: &str, uniforms: &wgpu::Buffer, view: &wgpu::TextureView| {
            let layout = if technique == PeerTechnique::GaussFullres {
                &reflector.gauss_layout
            } else {
                &reflector.sampled_layout
            };
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&reflector.sampler),
                    },
                ],
            })
        };
        let passes = match (technique, &b) {
            (PeerTechnique::GaussFullres, _) => vec![
                sampled(GAUSS_PASSES[1], &self.gauss_uniforms[0], &color),
                sampled(GAUSS_PASSES[2], &self.gauss_uniforms[1], &a),
            ],
            (PeerTechnique::KawaseDepth, Some(b)) => (0..KAWASE_KERNEL.len())
                .map(|i| {
                    // color -> a -> b -> a -> b -> a: the last pass writes `a`.
                    let source = match i {
                        0 => &color,
                        i if i % 2 == 1 => &a,
                        _ => b,
                    };
                    sampled(KAWASE_PASSES[i + 1], &self.kawase_uniforms[i], source)
                })
                .collect(),
            _ => vec![sampled(
                ACCUM_ACCUMULATE_PASS,
                &self.accumulate_uniforms,
                &color,
            )],
        };
        // What the composite reads: gauss-fullres's vertical pass writes back into `color`;
        // kawase-depth's last pass (odd count) ends in `a`; accum-16 accumulates into `a`.
        let (sharp, blurred) = match technique {
            PeerTechnique::GaussFullres => (&color, &color),
            PeerTechnique::KawaseDepth => (&color, &a),
            PeerTechnique::Accum16 => (&a, &a),
        };
        let composite = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{name} composite")),
            layout: &reflector.composite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.composite_uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(sharp),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(blurred),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&depth),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&reflector.sampler),
                },
            ],
        });
        PeerTargets {
            technique,
            output_size,
            reflection_size: size,
            color,
            depth,
            a,
            b,
            passes,
            composite,
        }
    }

    /// Validates `inputs`, (re)creates the targets for the technique and size, uploads this
    /// frame's uniforms and records every pass of the technique after the caller's main pass:
    /// the mirrored scene (`draw_scene` is called once per mirrored render, with that render's
    /// view: 16 times for accum-16, in the order of [`reflected_views`]), the blur or
    /// accumulation passes, and the composite onto `output` inside the stencil mask of
    /// `depth_stencil` (the floor drawn with the reference of [`StencilMask::DEFAULT`]). Each pass has its
    /// own debug group and, with a `timer`, its own timestamps. Nothing is recorded on error.
    ///
    /// The callback must bind a view uniform per call if it uses uniforms: every call records
    /// into the same command encoder, so a buffer rewritten between calls holds its last value
    /// for all of them.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &PeerReflector,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &PeerInputs<'_>,
        output: &wgpu::TextureView,
        depth_stencil: &wgpu::TextureView,
        timer: Option<&dyn PassTimer>,
        mut draw_scene: impl FnMut(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) -> Result<PeerStats, PeerError> {
        Self::validate(device, inputs)?;
        let technique = inputs.technique;
        let views = reflected_views(
            technique,
            &inputs.camera,
            &inputs.plane,
            inputs.settings.alpha_deg,
            inputs.clip_method,
        )?;
        let mirror = ReflectedView::new(&inputs.camera, &inputs.plane, inputs.clip_method)?;
        self.ensure_targets(device, reflector, technique, inputs.output_size);
        let Some(targets) = self.targets.as_ref() else {
            unreachable!("targets were just created");
        };
        let reflection_size = targets.reflection_size;
        let blur_sigma_px = self.write_blur_uniforms(queue, inputs, reflection_size);
        self.write_composite_uniforms(queue, inputs, &mirror);
        let reflection_passes = match technique {
            PeerTechnique::GaussFullres => {
                targets.record_gauss(encoder, reflector, &views[0], timer, &mut draw_scene)
            }
            PeerTechnique::KawaseDepth => {
                targets.record_kawase(encoder, reflector, &views[0], timer, &mut draw_scene)
            }
            PeerTechnique::Accum16 => {
                targets.record_accum(encoder, reflector, &views, timer, &mut draw_scene)
            }
        };
        targets.record_composite(
            encoder,
            reflector,
            inputs.settings.fresnel,
            output,
            depth_stencil,
            timer,
        );
        Ok(PeerStats {
            technique,
            reflected_renders: views.len() as u32,
            reflection_size,
            triangles: technique.own_triangles(),
            passes: reflection_passes + 1,
            blur_sigma_px,
        })
    }

    /// (Re)creates the targets where the technique or the output size changed.
    fn ensure_targets(
        &mut self,
        device: &wgpu::Device,
        reflector: &PeerReflector,
        technique: PeerTechnique,
        output_size: [u32; 2],
    ) {
        let key = (technique, output_size);
        if self.targets.as_ref().map(|t| (t.technique, t.output_size)) != Some(key) {
            self.targets = Some(self.create_targets(device, reflector, technique, output_size));
        }
    }

    /// Uploads the uniforms of the technique's own blur or accumulation passes, for a mirrored
    /// render of `reflection_size` pixels; returns the Gaussian sigma in output pixels that
    /// sized the blur (see [`PeerStats::blur_sigma_px`]).
    fn write_blur_uniforms(
        &self,
        queue: &wgpu::Queue,
        inputs: &PeerInputs<'_>,
        reflection_size: [u32; 2],
    ) -> f32 {
        let alpha_deg = inputs.settings.alpha_deg;
        let texel_uv = [
            1.0 / reflection_size[0] as f32,
            1.0 / reflection_size[1] as f32,
        ];
        let focal = focal_px(&inputs.camera, inputs.output_size[1]);
        match inputs.technique {
            PeerTechnique::GaussFullres => {
                let sigma = gauss_sigma_px(alpha_deg, focal);
                let taps = gauss_taps(sigma);
                let mut uniforms = GaussUniforms {
                    step_uv: [0.0; 4],
                    taps: [[0.0; 4]; GAUSS_MAX_TAPS],
                };
                for (slot, tap) in uniforms.taps.iter_mut().zip(&taps) {
                    *slot = [tap[0], tap[1], 0.0, 0.0];
                }
                let count = taps.len() as f32;
                uniforms.step_uv = [texel_uv[0], 0.0, count, 0.0];
                queue.write_buffer(&self.gauss_uniforms[0], 0, bytemuck::bytes_of(&uniforms));
                uniforms.step_uv = [0.0, texel_uv[1], count, 0.0];
                queue.write_buffer(&self.gauss_uniforms[1], 0, bytemuck::bytes_of(&uniforms));
                sigma
            }
            PeerTechnique::KawaseDepth => {
                let sigma = disc_sigma(lobe_radius_px(alpha_deg, focal));
                // The offsets are in texels of the smaller mirrored render.
                let sigma_texels = sigma * reflection_size[1] as f32 / inputs.output_size[1] as f32;
                let scale = kawase_scale(sigma_texels);
                for (buffer, k) in self.kawase_uniforms.iter().zip(KAWASE_KERNEL) {
                    let uniforms = KawaseUniforms {
                        texel_uv: [texel_uv[0], texel_uv[1], scale * (k + 0.5), 0.0],
                    };
                    queue.write_buffer(buffer, 0, bytemuck::bytes_of(&uniforms));
                }
                sigma
            }
            PeerTechnique::Accum16 => {
                queue.write_buffer(
                    &self.accumulate_uniforms,
                    0,
                    bytemuck::bytes_of(&AccumulateUniforms {
                        weight: [1.0 / ACCUM_SAMPLES as f32, 0.0, 0.0, 0.0],
                    }),
                );
                // Mirror tilts within alpha / 2 turn rays within alpha: the same disc.
                disc_sigma(lobe_radius_px(alpha_deg, focal))
            }
        }
    }

    /// Uploads the composite's uniforms: the main and `mirror` cameras, the plane, the eye's
    /// height above it (which scales kawase-depth's depth mix) and the Fresnel table.
    fn write_composite_uniforms(
        &self,
        queue: &wgpu::Queue,
        inputs: &PeerInputs<'_>,
        mirror: &ReflectedView,
    ) {
        let plane_normal = inputs.plane.normal.normalize();
        let plane_offset = inputs.plane.offset / inputs.plane.normal.length();
        let eye_height_m = plane_normal.dot(mirror.eye_world) + plane_offset;
        let [width_px, height_px] = inputs.output_size;
        queue.write_buffer(
            &self.composite_uniforms,
            0,
            bytemuck::bytes_of(&CompositeUniforms {
                world_from_clip: mat(inputs.camera.clip_from_world().inverse()),
                reflected_world_from_clip: mat(mirror.clip_from_world.inverse()),
                eye_world: mirror.eye_world.extend(eye_height_m).to_array(),
                plane: plane_normal.extend(plane_offset).to_array(),
                depth_mix: [
                    MIN_DEPTH_THRESHOLD * eye_height_m,
                    MAX_DEPTH_THRESHOLD * eye_height_m,
                    DEPTH_SCALE,
                    DEPTH_TO_BLUR_RATIO_BIAS,
                ],
                params: [0.0, 0.0, width_px as f32, height_px as f32],
                fresnel: fresnel_table(inputs.settings.ior),
            }),
        );
    }
}

impl PeerTargets {
    /// gauss-fullres: the mirrored scene, then the horizontal and the vertical Gaussian (back
    /// into the colour target); returns the passes recorded.
    fn record_gauss(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        reflector: &PeerReflector,
        view: &ReflectedView,
        timer: Option<&dyn PassTimer>,
        draw_scene: &mut impl FnMut(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) -> u32 {
        scene_pass(
            encoder,
            GAUSS_PASSES[0],
            &self.color,
            &self.depth,
            timer,
            view,
            draw_scene,
        );
        fullscreen_pass(
            encoder,
            GAUSS_PASSES[1],
            &self.a,
            None,
            &reflector.gauss_pipeline,
            &self.passes[0],
            timer,
        );
        fullscreen_pass(
            encoder,
            GAUSS_PASSES[2],
            &self.color,
            None,
            &reflector.gauss_pipeline,
            &self.passes[1],
            timer,
        );
        3
    }

    /// kawase-depth: the mirrored scene, then the Kawase passes, ping-ponging between `a` and
    /// `b`; returns the passes recorded.
    fn record_kawase(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        reflector: &PeerReflector,
        view: &ReflectedView,
        timer: Option<&dyn PassTimer>,
        draw_scene: &mut impl FnMut(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) -> u32 {
        scene_pass(
            encoder,
            KAWASE_PASSES[0],
            &self.color,
            &self.depth,
            timer,
            view,
            draw_scene,
        );
        let Some(b) = self.b.as_ref() else {
            unreachable!("kawase targets have a pong buffer");
        };
        for (i, bind_group) in self.passes.iter().enumerate() {
            let destination = if i % 2 == 0 { &self.a } else { b };
            fullscreen_pass(
                encoder,
                KAWASE_PASSES[i + 1],
                destination,
                None,
                &reflector.kawase_pipeline,
                bind_group,
                timer,
            );
        }
        1 + self.passes.len() as u32
    }

    /// accum-16: each of the jittered mirrored renders, each added into the accumulation
    /// buffer; returns the passes recorded.
    fn record_accum(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        reflector: &PeerReflector,
        views: &[ReflectedView],
        timer: Option<&dyn PassTimer>,
        draw_scene: &mut impl FnMut(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) -> u32 {
        for (i, view) in views.iter().enumerate() {
            scene_pass(
                encoder,
                ACCUM_REFLECTED_PASS,
                &self.color,
                &self.depth,
                timer,
                view,
                draw_scene,
            );
            // The first render clears the accumulation buffer, the others add.
            let load = if i == 0 {
                wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
            } else {
                wgpu::LoadOp::Load
            };
            fullscreen_pass(
                encoder,
                ACCUM_ACCUMULATE_PASS,
                &self.a,
                Some(load),
                &reflector.accumulate_pipeline,
                &self.passes[0],
                timer,
            );
        }
        2 * views.len() as u32
    }

    /// The composite of these targets' technique onto `output`, inside the stencil mask of
    /// `depth_stencil`, with or without `fresnel`.
    fn record_composite(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        reflector: &PeerReflector,
        fresnel: bool,
        output: &wgpu::TextureView,
        depth_stencil: &wgpu::TextureView,
        timer: Option<&dyn PassTimer>,
    ) {
        let name = match self.technique {
            PeerTechnique::GaussFullres => GAUSS_PASSES[3],
            PeerTechnique::KawaseDepth => KAWASE_PASSES[6],
            PeerTechnique::Accum16 => ACCUM_COMPOSITE_PASS,
        };
        let depth_mix = self.technique == PeerTechnique::KawaseDepth;
        encoder.push_debug_group(name);
        {
            let mut pass = color_pass(
                encoder,
                name,
                ColorTarget::load(output),
                Some(read_only_depth_stencil(depth_stencil)),
                timer.and_then(|t| t.pass_writes(name)),
            );
            let variant = 2 * usize::from(depth_mix) + usize::from(fresnel);
            pass.set_pipeline(&reflector.composite_pipelines[variant]);
            pass.set_stencil_reference(StencilMask::DEFAULT.reference);
            pass.set_bind_group(0, &self.composite, &[]);
            pass.draw(0..3, 0..1);
        }
        encoder.pop_debug_group();
    }
}

/// One mirrored render: colour cleared to transparent (alpha is coverage, as in
/// glossy-reflect), depth to 1, the caller draws the scene.
fn scene_pass(
    encoder: &mut wgpu::CommandEncoder,
    name: &'static str,
    color: &wgpu::TextureView,
    depth: &wgpu::TextureView,
    timer: Option<&dyn PassTimer>,
    view: &ReflectedView,
    draw_scene: &mut impl FnMut(&mut wgpu::RenderPass<'_>, &ReflectedView),
) {
    encoder.push_debug_group(name);
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timer.and_then(|t| t.pass_writes(name)),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        draw_scene(&mut pass, view);
    }
    encoder.pop_debug_group();
}

/// A full-screen pass drawing one triangle with `pipeline` into `target` (cleared unless
/// `load` says otherwise).
fn fullscreen_pass(
    encoder: &mut wgpu::CommandEncoder,
    name: &'static str,
    target: &wgpu::TextureView,
    load: Option<wgpu::LoadOp<wgpu::Color>>,
    pipeline: &wgpu::RenderPipeline,
    bind_group: &wgpu::BindGroup,
    timer: Option<&dyn PassTimer>,
) {
    encoder.push_debug_group(name);
    {
        let load = load.unwrap_or(wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT));
        let mut pass = color_pass(
            encoder,
            name,
            ColorTarget {
                view: target,
                resolve_target: None,
                load,
            },
            None,
            timer.and_then(|t| t.pass_writes(name)),
        );
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
    encoder.pop_debug_group();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_taps_are_normalised_and_match_the_discrete_variance() {
        for sigma in [0.5f32, 1.0, 2.4, 5.0, 10.0, 64.0 / 6.0] {
            let taps = gauss_taps(sigma);
            assert!(
                taps.len() <= GAUSS_MAX_TAPS,
                "sigma {sigma}: {} taps",
                taps.len()
            );
            let sum: f32 = taps.iter().map(|t| t[1]).sum();
            assert!(
                (sum - 1.0).abs() < 1e-5,
                "sigma {sigma}: weights sum to {sum}"
            );
            // Each merged pair's second moment differs from the discrete one by the bilinear
            // fetch's own variance w f (1 - f), so compare the mean and a loose variance.
            let mean: f32 = taps.iter().map(|t| t[0] * t[1]).sum();
            assert!(mean.abs() < 1e-5);
            let var: f32 = taps.iter().map(|t| t[0] * t[0] * t[1]).sum();
            let rel = var.sqrt() / sigma;
            assert!(
                (0.85..1.02).contains(&rel),
                "sigma {sigma}: tap sigma {}",
                var.sqrt()
            );
        }
        assert_eq!(gauss_taps(0.0), vec![[0.0, 1.0]]);
    }

    #[test]
    fn gauss_sigma_follows_the_lobe_and_is_capped_like_babylon() {
        // 1024 px tall, 60 degree field of view: focal 887 px.
        let focal = 1024.0 / 2.0 / 30f32.to_radians().tan();
        let radius = lobe_radius_px(5.0, focal);
        assert!((radius - 0.5 * 5f32.to_radians().tan() * focal).abs() < 1e-3);
        assert!((gauss_sigma_px(5.0, focal) - 64.0 / 6.0).abs() < 1e-4);
        assert!((gauss_sigma_px(0.5, focal) - radius / 20.0).abs() < 0.05);
        assert_eq!(gauss_sigma_px(0.0, focal), 0.0);
    }

    #[test]
    fn kawase_scale_inverts_the_kawase_sigma() {
        assert!((kawase_sigma_texels(1.0) - 28.5f32.sqrt()).abs() < 1e-4);
        for target in [0.7f32, 2.0, 5.0, 9.0] {
            let s = kawase_scale(target);
            assert!(
                (kawase_sigma_texels(s) - target).abs() < 0.05,
                "{target}: {s}"
            );
        }
        assert_eq!(kawase_scale(0.0), 0.0);
        assert_eq!(kawase_scale(1e6), KAWASE_MAX_SCALE);
    }

    #[test]
    fn accum_planes_tilt_within_half_alpha_about_the_point_under_the_eye() {
        let plane = ReflectorPlane::horizontal(0.2);
        let eye = Vec3::new(1.0, 1.85, -3.0);
        let planes = accum_planes(&plane, eye, 10.0);
        assert_eq!(planes.len(), ACCUM_SAMPLES);
        let pivot = Vec3::new(1.0, 0.2, -3.0);
        let mut mean = Vec3::ZERO;
        for p in &planes {
            assert!(p.height_of(pivot).abs() < 1e-5);
            let tilt_deg = p.normal.angle_between(Vec3::Y).to_degrees();
            assert!(tilt_deg <= 5.0 + 1e-3, "tilt {tilt_deg}");
            assert!(p.height_of(eye) > 0.0);
            mean += p.normal;
        }
        // The Vogel disc is nearly centred: the mean normal stays close to the floor's.
        let mean_tilt_deg = mean.angle_between(Vec3::Y).to_degrees();
        assert!(mean_tilt_deg < 0.5, "mean tilt {mean_tilt_deg}");
        for p in accum_planes(&plane, eye, 0.0) {
            assert!((p.normal - Vec3::Y).length() < 1e-6 && (p.offset + 0.2).abs() < 1e-6);
        }
    }

    #[test]
    fn the_fresnel_table_follows_glossy_optics() {
        let mut worst = 0.0f64;
        for i in 0..=1000 {
            let cos = i as f32 / 1000.0;
            let exact = glossy_reflect::optics::fresnel_dielectric(f64::from(cos), 1.5);
            worst = worst.max((f64::from(fresnel_interpolated(1.5, cos)) - exact).abs());
        }
        assert!(worst < 0.02, "worst table error {worst}");
        assert!((fresnel_interpolated(1.5, 1.0) - 0.04).abs() < 1e-3);
    }

    #[test]
    fn names_and_counts() {
        let names: Vec<_> = PeerTechnique::ALL.iter().map(|t| t.name()).collect();
        assert_eq!(names, ["gauss-fullres", "kawase-depth", "accum-16"]);
        assert_eq!(PeerTechnique::Accum16.reflected_renders(), 16);
        let timed: Vec<_> = PeerTechnique::ALL
            .iter()
            .map(|t| t.timed_passes())
            .collect();
        assert_eq!(timed, [4, 7, 33]);
        assert_eq!(
            PeerTechnique::KawaseDepth.reflection_size([160, 128]),
            [80, 64]
        );
        assert_eq!(
            PeerTechnique::GaussFullres.reflection_size([160, 128]),
            [160, 128]
        );
    }
}
