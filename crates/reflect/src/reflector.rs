//! The immutable half of a glossy reflector: pipelines, bind group layouts and the sampler,
//! created once per output format.

use crate::frame::{AnalyticUniforms, BlurUniforms, CompositeUniforms, PlaneUniforms};
use crate::ggx::GgxPipelines;
use crate::{shaders, ReflectError, ReflectionFrame};

/// Colour format of the reflection buffer where the device can blend and filter 32-bit floats
/// (`FLOAT32_BLENDABLE | FLOAT32_FILTERABLE`): up to 1024 planes multiply into it, and half
/// floats drift measurably (12% darker at 1024 planes than at 128 on lavapipe).
pub const REFLECTION_COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Colour format of the reflection buffer on devices without 32-bit float blending.
pub const REFLECTION_COLOR_FORMAT_FALLBACK: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The reflection colour format `device` gets (see [`REFLECTION_COLOR_FORMAT`]); the caller's
/// mirrored-scene pipelines must target it.
pub fn reflection_color_format(device: &wgpu::Device) -> wgpu::TextureFormat {
    let needed = wgpu::Features::FLOAT32_BLENDABLE | wgpu::Features::FLOAT32_FILTERABLE;
    if device.features().contains(needed) {
        REFLECTION_COLOR_FORMAT
    } else {
        REFLECTION_COLOR_FORMAT_FALLBACK
    }
}
/// Depth format of the reflection buffer. It is sampled by the analytic attenuation.
pub const REFLECTION_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Per-instance attributes of a plane: slope, height (m), opacity (attenuation.wgsl).
const PLANE_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32, 1 => Float32, 2 => Float32];

/// Stencil value the reflecting floor writes into the main pass's stencil buffer.
pub const REFLECTOR_STENCIL_REFERENCE: u32 = 1;

/// Stencil state for every opaque pipeline of the caller's main pass: always pass, and replace
/// the stored value with the draw's reference wherever depth passes. Draw the floor with
/// `set_stencil_reference(REFLECTOR_STENCIL_REFERENCE)` and everything else with 0, so an object
/// drawn in front of the floor after it also removes the floor from the mask.
pub fn scene_stencil_state() -> wgpu::StencilState {
    let face = wgpu::StencilFaceState {
        compare: wgpu::CompareFunction::Always,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: wgpu::StencilOperation::Replace,
    };
    wgpu::StencilState {
        front: face,
        back: face,
        read_mask: 0xff,
        write_mask: 0xff,
    }
}

/// What the reflector must know about the caller's main pass.
#[derive(Clone, Copy, Debug)]
pub struct ReflectorDescriptor {
    /// Format of the colour target the reflection is composited onto.
    pub output_format: wgpu::TextureFormat,
    /// Format of the main pass's depth-stencil target (must have a stencil aspect).
    pub depth_stencil_format: wgpu::TextureFormat,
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
    pub(crate) composite_pipeline: wgpu::RenderPipeline,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) color_format: wgpu::TextureFormat,
    pub(crate) ggx: GgxPipelines,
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

pub(crate) fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    source: &str,
    format: wgpu::TextureFormat,
    blend: Option<wgpu::BlendState>,
    depth_stencil: Option<wgpu::DepthStencilState>,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    fullscreen_pipeline_from(
        device,
        label,
        layout,
        &module,
        "fs_main",
        format,
        blend,
        depth_stencil,
    )
}

/// A full-screen-triangle pipeline (`vs_main`) with the fragment entry point `fragment` of
/// `module`.
// The pipeline's parts are independent choices; a struct would only rename the list.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fullscreen_pipeline_from(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    module: &wgpu::ShaderModule,
    fragment: &str,
    format: wgpu::TextureFormat,
    blend: Option<wgpu::BlendState>,
    depth_stencil: Option<wgpu::DepthStencilState>,
) -> wgpu::RenderPipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

impl GlossyReflector {
    /// Creates the pipelines for compositing onto `descriptor.output_format`.
    pub fn new(
        device: &wgpu::Device,
        descriptor: &ReflectorDescriptor,
    ) -> Result<Self, ReflectError> {
        if !descriptor.depth_stencil_format.has_stencil_aspect() {
            return Err(ReflectError::NoStencil(descriptor.depth_stencil_format));
        }
        let color_format = reflection_color_format(device);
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
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: fragment,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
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

        let planes_pipeline = {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("glossy attenuation planes"),
                source: wgpu::ShaderSource::Wgsl(shaders::ATTENUATION.into()),
            });
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("glossy attenuation planes"),
                bind_group_layouts: &[Some(&planes_layout)],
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
                    format: crate::REFLECTION_DEPTH_FORMAT,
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
        };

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
        let analytic_pipeline = fullscreen_pipeline(
            device,
            "glossy analytic attenuation",
            &analytic_layout,
            shaders::ANALYTIC,
            color_format,
            Some(multiply),
            None,
        );
        let blur_pipeline = fullscreen_pipeline(
            device,
            "glossy blur 4x4",
            &sampled_layout,
            shaders::BLUR,
            color_format,
            None,
            None,
        );
        let add = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let mask = wgpu::StencilFaceState {
            compare: wgpu::CompareFunction::Equal,
            fail_op: wgpu::StencilOperation::Keep,
            depth_fail_op: wgpu::StencilOperation::Keep,
            pass_op: wgpu::StencilOperation::Keep,
        };
        let composite_pipeline = fullscreen_pipeline(
            device,
            "glossy composite",
            &sampled_layout,
            shaders::COMPOSITE,
            descriptor.output_format,
            Some(add),
            Some(wgpu::DepthStencilState {
                format: descriptor.depth_stencil_format,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState {
                    front: mask,
                    back: mask,
                    read_mask: 0xff,
                    write_mask: 0,
                },
                bias: wgpu::DepthBiasState::default(),
            }),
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
        let ggx = GgxPipelines::new(device, &sampled_layout, color_format);
        Ok(Self {
            ggx,
            descriptor: *descriptor,
            planes_layout,
            analytic_layout,
            sampled_layout,
            planes_pipeline,
            analytic_pipeline,
            blur_pipeline,
            composite_pipeline,
            sampler,
            color_format,
        })
    }

    /// The descriptor the pipelines were made for.
    pub fn descriptor(&self) -> &ReflectorDescriptor {
        &self.descriptor
    }

    /// Colour format of the reflection buffer: the caller's mirrored pass targets it.
    pub fn reflection_color_format(&self) -> wgpu::TextureFormat {
        self.color_format
    }

    /// Per-frame state for this reflector (one per view that shows the floor).
    pub fn create_frame(&self, device: &wgpu::Device) -> ReflectionFrame {
        ReflectionFrame::new(device, self)
    }
}
