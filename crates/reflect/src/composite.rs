//! The composite's pipelines (composite.wgsl): the one for frames without an environment term,
//! and the one with it (override `ENVIRONMENT`), compiled by the first paper-model frame with an
//! environment, so frames without one never pay for it (docs/environment.md).

use std::sync::OnceLock;

use crate::frame::{CompositeEnvironmentUniforms, MaskUniforms};
use crate::fullscreen::{Fullscreen, FullscreenPipeline};
use crate::{shaders, FloorMask, ReflectorDescriptor};

/// Binding of [`CompositeEnvironmentUniforms`] in group 1 (after the mask's 0, 1 and 2).
pub(crate) const ENVIRONMENT_UNIFORMS_BINDING: u32 = 3;

/// The composite's layouts and pipelines for one descriptor.
#[derive(Debug)]
pub(crate) struct CompositePipelines {
    /// Group 1: the environment term's uniforms, and under [`FloorMask::Depth`] the mask's
    /// uniforms and the main pass's depth.
    pub(crate) frame_layout: wgpu::BindGroupLayout,
    /// Without the environment term.
    pub(crate) plain: wgpu::RenderPipeline,
    /// With it, made by [`ensure_environment`](Self::ensure_environment).
    environment: OnceLock<wgpu::RenderPipeline>,
    spec: Spec,
}

/// What both pipelines are made from.
#[derive(Debug)]
struct Spec {
    module: wgpu::ShaderModule,
    layouts: [wgpu::BindGroupLayout; 3],
    entry: &'static str,
    depth_stencil: Option<wgpu::DepthStencilState>,
    descriptor: ReflectorDescriptor,
}

fn uniform(binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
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

fn depth_texture(binding: u32, multisampled: bool) -> wgpu::BindGroupLayoutEntry {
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

/// Group 1's layout for the descriptor's floor mask and sample count.
fn frame_layout(device: &wgpu::Device, descriptor: &ReflectorDescriptor) -> wgpu::BindGroupLayout {
    let multisampled = descriptor.sample_count > 1;
    let mut entries = vec![uniform(
        ENVIRONMENT_UNIFORMS_BINDING,
        size_of::<CompositeEnvironmentUniforms>(),
    )];
    if let FloorMask::Depth { .. } = descriptor.floor_mask {
        entries.push(uniform(0, size_of::<MaskUniforms>()));
        entries.push(depth_texture(
            if multisampled { 2 } else { 1 },
            multisampled,
        ));
    }
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glossy composite frame"),
        entries: &entries,
    })
}

impl CompositePipelines {
    /// The layouts and the pipeline without the environment term. `sampled_layout` is group
    /// 0 (the reflection), `environment_layout` group 2 (an environment map).
    pub(crate) fn new(
        device: &wgpu::Device,
        fullscreen: &Fullscreen,
        descriptor: &ReflectorDescriptor,
        sampled_layout: &wgpu::BindGroupLayout,
        environment_layout: &wgpu::BindGroupLayout,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("glossy composite"),
            source: wgpu::ShaderSource::Wgsl(shaders::COMPOSITE.into()),
        });
        let (entry, depth_stencil) = match descriptor.floor_mask {
            FloorMask::Stencil(stencil) => (
                "fs_main",
                Some(wgpu::DepthStencilState {
                    format: descriptor.depth_stencil_format,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::Always),
                    stencil: stencil.inside_state(),
                    bias: wgpu::DepthBiasState::default(),
                }),
            ),
            FloorMask::Depth { .. } if descriptor.sample_count > 1 => {
                ("fs_depth_mask_multisampled", None)
            }
            FloorMask::Depth { .. } => ("fs_depth_mask", None),
        };
        let frame_layout = frame_layout(device, descriptor);
        let spec = Spec {
            module,
            layouts: [
                sampled_layout.clone(),
                frame_layout.clone(),
                environment_layout.clone(),
            ],
            entry,
            depth_stencil,
            descriptor: *descriptor,
        };
        Self {
            plain: spec.pipeline(device, fullscreen, false),
            frame_layout,
            environment: OnceLock::new(),
            spec,
        }
    }

    /// The pipeline with the environment term or without;
    /// [`ensure_environment`](Self::ensure_environment) must have run before the one with it
    /// is asked for.
    pub(crate) fn pipeline(&self, environment: bool) -> &wgpu::RenderPipeline {
        if !environment {
            return &self.plain;
        }
        match self.environment.get() {
            Some(pipeline) => pipeline,
            // prepare() compiles it before any frame with an environment records.
            None => unreachable!("the environment's composite is made in prepare"),
        }
    }

    /// Compiles the pipeline with the environment term once.
    pub(crate) fn ensure_environment(&self, device: &wgpu::Device, fullscreen: &Fullscreen) {
        self.environment
            .get_or_init(|| self.spec.pipeline(device, fullscreen, true));
    }
}

impl Spec {
    /// The pipeline with `ENVIRONMENT` set to `environment`.
    fn pipeline(
        &self,
        device: &wgpu::Device,
        fullscreen: &Fullscreen,
        environment: bool,
    ) -> wgpu::RenderPipeline {
        // The reflection is added onto the floor; the target's alpha is kept.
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
        let [a, b, c] = &self.layouts;
        fullscreen.pipeline(
            device,
            &FullscreenPipeline {
                label: if environment {
                    "glossy composite + environment"
                } else {
                    "glossy composite"
                },
                bind_group_layouts: &[a, b, c],
                module: &self.module,
                fragment_entry: self.entry,
                constants: &[("ENVIRONMENT", if environment { 1.0 } else { 0.0 })],
                target: wgpu::ColorTargetState {
                    format: self.descriptor.output_format,
                    blend: Some(add),
                    write_mask: wgpu::ColorWrites::ALL,
                },
                depth_stencil: self.depth_stencil.clone(),
                sample_count: self.descriptor.sample_count,
            },
        )
    }
}
