//! The immutable half of a glossy reflector: pipelines, bind group layouts and the sampler,
//! created once per output format.

use crate::composite::CompositePipelines;
use crate::frame::{AnalyticUniforms, BlurUniforms, CompositeUniforms, PlaneUniforms};
use crate::fullscreen::Fullscreen;
use crate::ggx::GgxPipelines;
use crate::{shaders, ReflectError, ReflectionFrame};

/// Colour format of the reflection buffer where the device can blend and filter 32-bit floats
/// (`FLOAT32_BLENDABLE | FLOAT32_FILTERABLE`): up to 1024 planes multiply into it, and half
/// floats drift measurably (12% darker at 1024 planes than at 128 on lavapipe).
const FULL_FLOAT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Colour format of the reflection buffer on devices without 32-bit float blending.
const HALF_FLOAT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Depth format of the reflection buffer. It is sampled by the analytic attenuation.
pub const REFLECTION_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Per-instance attributes of a plane: slope, height (m), opacity (attenuation.wgsl).
const PLANE_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32, 1 => Float32, 2 => Float32];

/// How the floor's stencil mask is written and read ([`FloorMask::Stencil`]): the floor's
/// pipeline writes `reference` through `write_mask`, the composite keeps the pixels whose
/// stencil value, through `read_mask`, equals `reference` through `read_mask`. The default is
/// reference 1 with full masks; an engine that keeps other data in its stencil buffer gives the
/// reflector one bit, e.g. reference, read and write mask all `0x80`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StencilMask {
    /// The value the floor writes.
    pub reference: u32,
    /// Bits the composite compares.
    pub read_mask: u32,
    /// Bits the scene's pipelines write ([`scene_state`](Self::scene_state)).
    pub write_mask: u32,
}

impl StencilMask {
    /// Reference 1, read and write masks `0xff`.
    pub const DEFAULT: StencilMask = StencilMask {
        reference: 1,
        read_mask: 0xff,
        write_mask: 0xff,
    };

    /// Stencil state for every opaque pipeline of the caller's main pass: always pass, and
    /// replace the stored bits of `write_mask` with the draw's reference wherever depth passes.
    /// Draw the floor with `set_stencil_reference(mask.reference)` and everything else with 0,
    /// so an object drawn in front of the floor after it also removes the floor from the mask.
    pub fn scene_state(&self) -> wgpu::StencilState {
        let face = wgpu::StencilFaceState {
            compare: wgpu::CompareFunction::Always,
            fail_op: wgpu::StencilOperation::Keep,
            depth_fail_op: wgpu::StencilOperation::Keep,
            pass_op: wgpu::StencilOperation::Replace,
        };
        wgpu::StencilState {
            front: face,
            back: face,
            read_mask: self.read_mask,
            write_mask: self.write_mask,
        }
    }

    /// Stencil state of a full-screen pass that draws only inside the floor's mask (the
    /// composite, a debug view of the mask): equal to the reference, nothing written.
    pub fn inside_state(&self) -> wgpu::StencilState {
        let face = wgpu::StencilFaceState {
            compare: wgpu::CompareFunction::Equal,
            fail_op: wgpu::StencilOperation::Keep,
            depth_fail_op: wgpu::StencilOperation::Keep,
            pass_op: wgpu::StencilOperation::Keep,
        };
        wgpu::StencilState {
            front: face,
            back: face,
            read_mask: self.read_mask,
            write_mask: 0,
        }
    }
}

impl Default for StencilMask {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Which pixels of the main pass are floor, where the reflection is added.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorMask {
    /// The floor writes a stencil mask in the main pass (the paper's way): every opaque
    /// pipeline of the caller uses [`StencilMask::scene_state`], and the main pass stores its
    /// stencil. Exact at every pixel; needs the engine's pipelines.
    Stencil(StencilMask),
    /// The composite reads the main pass's depth and keeps the pixels whose surface lies on
    /// the reflector plane: within `tolerance_m + tolerance_per_m * distance` of it, the
    /// distance from the eye in metres. Needs nothing from the caller's pipelines; the main
    /// pass stores depth, and [`ReflectionTargets`](crate::ReflectionTargets) aside the caller
    /// passes `record_composite` a depth-only view of its depth buffer, created with
    /// `TEXTURE_BINDING` usage. The surface must also face along the plane's normal (within
    /// 45 degrees; its normal is rebuilt from the neighbouring pixels' depths), so the foot of
    /// a wall or a box standing on the floor, within the tolerance of the plane but facing
    /// sideways, receives nothing; a sloped surface within the tolerance would.
    Depth {
        /// Distance from the plane that still counts as floor, metres.
        tolerance_m: f32,
        /// Extra tolerance per metre of distance from the eye: depth precision falls with
        /// distance, and a pixel's depth samples a footprint that grows with it.
        tolerance_per_m: f32,
    },
}

impl FloorMask {
    /// [`FloorMask::Depth`] with 1 cm and 5 mm per metre: the depth of a floor pixel seen at a
    /// grazing angle varies across the pixel by about half its angular size times the
    /// distance (2.7 mm per metre at 192 rows and a 60 degree field of view).
    pub const DEPTH: FloorMask = FloorMask::Depth {
        tolerance_m: 0.01,
        tolerance_per_m: 0.005,
    };
}

impl Default for FloorMask {
    fn default() -> Self {
        FloorMask::Stencil(StencilMask::DEFAULT)
    }
}

/// Whether the reflector's passes are wrapped in debug groups (`push_debug_group`).
///
/// Mesa 22.3's lavapipe (Debian 12's software Vulkan) segfaults in
/// `vkCmdBeginDebugUtilsLabelEXT` when wgpu's `InstanceFlags::DEBUG` is on (the default in
/// debug builds) and a debug group is pushed; labelled passes alone are fine. `Auto` leaves the
/// groups out on a lavapipe whose driver reports Mesa 22 ([`debug_groups_crash`]). The caller's
/// own debug groups reach the driver too: the workaround for those is an instance with
/// `InstanceFlags::DISCARD_HAL_LABELS` (or without `DEBUG`) there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DebugGroups {
    /// On, except on a driver known to crash on them ([`debug_groups_crash`]).
    #[default]
    Auto,
    /// Always on.
    On,
    /// Always off.
    Off,
}

/// Whether `info` names a driver known to crash in debug labels: lavapipe (Vulkan on the CPU)
/// of Mesa 22.
pub fn debug_groups_crash(info: &wgpu::AdapterInfo) -> bool {
    info.backend == wgpu::Backend::Vulkan
        && info.device_type == wgpu::DeviceType::Cpu
        && info.driver_info.contains("Mesa 22.")
}

/// What the reflector must know about the caller's main pass. [`ReflectorDescriptor::new`]
/// gives the defaults for everything but the two formats.
#[derive(Clone, Copy, Debug)]
pub struct ReflectorDescriptor {
    /// Format of the colour target the reflection is composited onto.
    pub output_format: wgpu::TextureFormat,
    /// Format of the main pass's depth-stencil target (with a stencil aspect for
    /// [`FloorMask::Stencil`], a depth aspect for [`FloorMask::Depth`]).
    pub depth_stencil_format: wgpu::TextureFormat,
    /// Sample count of the main pass's colour and depth targets: 1, or 4 as every WebGPU
    /// device renders (2, 8 and 16 where the adapter's format features allow). With more
    /// than one the composite draws into the multisampled colour target and resolves it.
    pub sample_count: u32,
    /// How the composite finds the floor.
    pub floor_mask: FloorMask,
    /// Colour format of the reflection buffer, or `None` for the best the device blends and
    /// filters (`Rgba32Float` with `FLOAT32_BLENDABLE | FLOAT32_FILTERABLE`, else
    /// `Rgba16Float`). It needs an alpha channel (coverage) and must be blendable and
    /// filterable on the device.
    pub reflection_format: Option<wgpu::TextureFormat>,
    /// Debug groups around the reflector's passes.
    pub debug_groups: DebugGroups,
}

impl ReflectorDescriptor {
    /// Single-sampled, stencil mask with [`StencilMask::DEFAULT`], the device's best reflection
    /// format, [`DebugGroups::Auto`].
    pub fn new(
        output_format: wgpu::TextureFormat,
        depth_stencil_format: wgpu::TextureFormat,
    ) -> Self {
        Self {
            output_format,
            depth_stencil_format,
            sample_count: 1,
            floor_mask: FloorMask::default(),
            reflection_format: None,
            debug_groups: DebugGroups::Auto,
        }
    }
}

/// Pipelines and layouts of the technique. Immutable and cheap to share; per-frame state lives
/// in [`ReflectionFrame`].
#[derive(Debug)]
pub struct GlossyReflector {
    pub(crate) descriptor: ReflectorDescriptor,
    pub(crate) planes_layout: wgpu::BindGroupLayout,
    pub(crate) analytic_layout: wgpu::BindGroupLayout,
    pub(crate) sampled_layout: wgpu::BindGroupLayout,
    pub(crate) planes_pipeline: wgpu::RenderPipeline,
    pub(crate) analytic_pipeline: wgpu::RenderPipeline,
    pub(crate) blur_pipeline: wgpu::RenderPipeline,
    pub(crate) composite: CompositePipelines,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) color_format: wgpu::TextureFormat,
    pub(crate) ggx: GgxPipelines,
    pub(crate) fullscreen: Fullscreen,
    debug_groups: bool,
}

/// A fragment-stage texture read with `textureLoad` (an unfilterable float: depth too).
fn unfilterable(binding: u32, multisampled: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled,
        },
        count: None,
    }
}

fn uniform_entry(size: usize, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

/// The reflection format for `descriptor` on `device`, checked.
fn reflection_format(
    device: &wgpu::Device,
    descriptor: &ReflectorDescriptor,
) -> Result<wgpu::TextureFormat, ReflectError> {
    let features = device.features();
    let Some(format) = descriptor.reflection_format else {
        let needed = wgpu::Features::FLOAT32_BLENDABLE | wgpu::Features::FLOAT32_FILTERABLE;
        return Ok(if features.contains(needed) {
            FULL_FLOAT_FORMAT
        } else {
            HALF_FLOAT_FORMAT
        });
    };
    let guaranteed = format.guaranteed_format_features(features);
    let needed =
        wgpu::TextureFormatFeatureFlags::BLENDABLE | wgpu::TextureFormatFeatureFlags::FILTERABLE;
    let has_alpha = format.components() == 4;
    if guaranteed.flags.contains(needed)
        && guaranteed
            .allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING)
        && has_alpha
        && format.has_color_aspect()
    {
        Ok(format)
    } else {
        Err(ReflectError::ReflectionFormat(format))
    }
}

impl GlossyReflector {
    /// Creates the pipelines for compositing onto `descriptor.output_format`.
    pub fn new(
        device: &wgpu::Device,
        descriptor: &ReflectorDescriptor,
    ) -> Result<Self, ReflectError> {
        validate_descriptor(descriptor)?;
        let color_format = reflection_format(device, descriptor)?;
        let debug_groups = match descriptor.debug_groups {
            DebugGroups::On => true,
            DebugGroups::Off => false,
            DebugGroups::Auto => !debug_groups_crash(&device.adapter_info()),
        };
        let fullscreen = Fullscreen::new(device);
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let planes_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy attenuation planes"),
            entries: &[uniform_entry(
                size_of::<PlaneUniforms>(),
                wgpu::ShaderStages::VERTEX,
            )],
        });
        let analytic_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy analytic attenuation"),
            entries: &[
                uniform_entry(size_of::<AnalyticUniforms>(), fragment),
                unfilterable(1, false),
            ],
        });
        // Blur and composite share a layout: uniforms, a filterable texture, a sampler.
        debug_assert_eq!(size_of::<BlurUniforms>(), size_of::<CompositeUniforms>());
        let sampled_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glossy sampled reflection"),
            entries: &[
                uniform_entry(size_of::<BlurUniforms>(), fragment),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: fragment,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: fragment,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });

        let planes_pipeline = planes_pipeline(device, &planes_layout, color_format);

        let multiply = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::Src,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let analytic_pipeline = fullscreen.simple(
            device,
            "glossy analytic attenuation",
            &[&analytic_layout],
            shaders::ANALYTIC,
            color_format,
            Some(multiply),
        );
        let blur_pipeline = fullscreen.simple(
            device,
            "glossy blur 4x4",
            &[&sampled_layout],
            shaders::BLUR,
            color_format,
            None,
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("glossy linear clamp"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Nearest,
            ..Default::default()
        });
        let ggx = GgxPipelines::new(device, &fullscreen, &sampled_layout, color_format);
        let composite = CompositePipelines::new(
            device,
            &fullscreen,
            descriptor,
            &sampled_layout,
            &ggx.environment_layout,
        );
        Ok(Self {
            ggx,
            descriptor: *descriptor,
            planes_layout,
            analytic_layout,
            sampled_layout,
            planes_pipeline,
            analytic_pipeline,
            blur_pipeline,
            composite,
            sampler,
            color_format,
            fullscreen,
            debug_groups,
        })
    }

    /// The descriptor the pipelines were made for.
    pub fn descriptor(&self) -> &ReflectorDescriptor {
        &self.descriptor
    }

    /// Colour format of the reflection buffer (the descriptor's override, else the device's
    /// best): the caller's mirrored-scene pipelines target it. The one way to ask for it.
    pub fn reflection_color_format(&self) -> wgpu::TextureFormat {
        self.color_format
    }

    /// Group 1 of a shader that includes [`shaders::ENVIRONMENT`]: what
    /// [`EnvironmentMap::bind_group`](crate::EnvironmentMap::bind_group) binds.
    pub fn environment_layout(&self) -> &wgpu::BindGroupLayout {
        &self.ggx.environment_layout
    }

    /// The full-screen-triangle vertex stage the reflector's own passes use, for the caller's.
    pub fn fullscreen(&self) -> &Fullscreen {
        &self.fullscreen
    }

    /// Whether the reflector wraps its passes in debug groups (see [`DebugGroups`]).
    pub fn debug_groups(&self) -> bool {
        self.debug_groups
    }

    /// Runs `record` inside a debug group `label` when debug groups are on.
    pub(crate) fn debug_group<R>(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        label: &str,
        record: impl FnOnce(&mut wgpu::CommandEncoder) -> R,
    ) -> R {
        if self.debug_groups {
            encoder.push_debug_group(label);
        }
        let result = record(encoder);
        if self.debug_groups {
            encoder.pop_debug_group();
        }
        result
    }

    /// Per-frame state for this reflector (one per view that shows the floor).
    pub fn create_frame(&self, device: &wgpu::Device) -> ReflectionFrame {
        ReflectionFrame::new(device, self)
    }
}

/// Checks the descriptor's floor mask against its depth format, and its sample count.
fn validate_descriptor(descriptor: &ReflectorDescriptor) -> Result<(), ReflectError> {
    let depth_format = descriptor.depth_stencil_format;
    match descriptor.floor_mask {
        FloorMask::Stencil(_) if !depth_format.has_stencil_aspect() => {
            return Err(ReflectError::NoStencil(depth_format));
        }
        FloorMask::Depth { .. } if !depth_format.has_depth_aspect() => {
            return Err(ReflectError::NoDepth(depth_format));
        }
        FloorMask::Depth {
            tolerance_m,
            tolerance_per_m,
        } if !(tolerance_m.is_finite()
            && tolerance_per_m.is_finite()
            && tolerance_m >= 0.0
            && tolerance_per_m >= 0.0) =>
        {
            return Err(ReflectError::InvalidSettings(format!(
                "depth mask tolerances must be finite and >= 0, got {tolerance_m} m and \
                 {tolerance_per_m} per m"
            )));
        }
        _ => {}
    }
    if ![1, 2, 4, 8, 16].contains(&descriptor.sample_count) {
        return Err(ReflectError::SampleCount(descriptor.sample_count));
    }
    Ok(())
}

/// The attenuation planes' pipeline (attenuation.wgsl): instanced quads depth-tested against
/// the mirrored scene, multiplying the reflection by their transmittance.
fn planes_pipeline(
    device: &wgpu::Device,
    planes_layout: &wgpu::BindGroupLayout,
    color_format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("glossy attenuation planes"),
        source: wgpu::ShaderSource::Wgsl(shaders::ATTENUATION.into()),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("glossy attenuation planes"),
        bind_group_layouts: &[Some(planes_layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("glossy attenuation planes"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<[f32; 4]>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &PLANE_ATTRIBUTES,
            })],
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: REFLECTION_DEPTH_FORMAT,
            depth_write_enabled: Some(false),
            // Equal depth happens where geometry rests on the floor: attenuate it too.
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: color_format,
                blend: Some(wgpu::BlendState {
                    color: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::Zero,
                        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                        operation: wgpu::BlendOperation::Add,
                    },
                    alpha: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::Zero,
                        dst_factor: wgpu::BlendFactor::One,
                        operation: wgpu::BlendOperation::Add,
                    },
                }),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}
