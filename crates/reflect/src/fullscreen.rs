//! Full-screen passes: the one full-screen-triangle vertex shader (`fullscreen.wgsl`), a
//! pipeline helper that pairs it with any fragment stage, and a colour-pass helper for the
//! render pass such a pipeline draws in. glossy-reflect's own post passes use them, and so can
//! a caller's (the renderer's peers and debug views, the viewer's blit).

/// WGSL of the full-screen triangle (entry point [`VERTEX_ENTRY`]); its outputs are
/// `@builtin(position)` and `@location(0) uv` (0 at the top-left corner, 1 at the bottom-right).
pub const SHADER: &str = include_str!("fullscreen.wgsl");
/// The vertex entry point of [`SHADER`].
pub const VERTEX_ENTRY: &str = "vs_fullscreen";

/// The compiled vertex stage of [`SHADER`]; create once, build any number of pipelines.
#[derive(Clone, Debug)]
pub struct Fullscreen {
    module: wgpu::ShaderModule,
}

/// The parts of a full-screen pipeline that vary; the vertex stage and the primitive state
/// (one triangle list, no culling) are fixed.
#[derive(Clone, Debug)]
pub struct FullscreenPipeline<'a> {
    /// Label of the pipeline and its layout.
    pub label: &'a str,
    /// Bind group layouts, in group order.
    pub bind_group_layouts: &'a [&'a wgpu::BindGroupLayout],
    /// The module holding the fragment stage.
    pub module: &'a wgpu::ShaderModule,
    /// The fragment entry point in `module`.
    pub fragment_entry: &'a str,
    /// Values of the fragment stage's pipeline-overridable constants.
    pub constants: &'a [(&'a str, f64)],
    /// The one colour target (format, blend, write mask).
    pub target: wgpu::ColorTargetState,
    /// Depth-stencil state, when the pass has a depth-stencil attachment.
    pub depth_stencil: Option<wgpu::DepthStencilState>,
    /// Sample count of the pass's attachments (1 without MSAA).
    pub sample_count: u32,
}

impl Fullscreen {
    /// Compiles the vertex stage.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("full-screen triangle"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        Self { module }
    }

    /// A pipeline that draws the full-screen triangle (`pass.draw(0..3, 0..1)`) with the
    /// fragment stage of `descriptor`.
    pub fn pipeline(
        &self,
        device: &wgpu::Device,
        descriptor: &FullscreenPipeline<'_>,
    ) -> wgpu::RenderPipeline {
        let layouts: Vec<Option<&wgpu::BindGroupLayout>> = descriptor
            .bind_group_layouts
            .iter()
            .map(|l| Some(*l))
            .collect();
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(descriptor.label),
            bind_group_layouts: &layouts,
            immediate_size: 0,
        });
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(descriptor.label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some(VERTEX_ENTRY),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: descriptor.depth_stencil.clone(),
            multisample: wgpu::MultisampleState {
                count: descriptor.sample_count,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: descriptor.module,
                entry_point: Some(descriptor.fragment_entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: descriptor.constants,
                    ..Default::default()
                },
                targets: &[Some(descriptor.target.clone())],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// [`pipeline`](Self::pipeline) for the entry point `fs_main` of a WGSL `source`, one
    /// colour target of `format` with `blend`, no depth-stencil, single-sampled.
    pub fn simple(
        &self,
        device: &wgpu::Device,
        label: &str,
        bind_group_layouts: &[&wgpu::BindGroupLayout],
        source: &str,
        format: wgpu::TextureFormat,
        blend: Option<wgpu::BlendState>,
    ) -> wgpu::RenderPipeline {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        self.pipeline(
            device,
            &FullscreenPipeline {
                label,
                bind_group_layouts,
                module: &module,
                fragment_entry: "fs_main",
                constants: &[],
                target: wgpu::ColorTargetState {
                    format,
                    blend,
                    write_mask: wgpu::ColorWrites::ALL,
                },
                depth_stencil: None,
                sample_count: 1,
            },
        )
    }
}

/// The colour attachment of a [`color_pass`].
#[derive(Clone, Copy, Debug)]
pub struct ColorTarget<'a> {
    /// The view drawn into.
    pub view: &'a wgpu::TextureView,
    /// Where a multisampled `view` resolves to at the end of the pass.
    pub resolve_target: Option<&'a wgpu::TextureView>,
    /// Clear to a colour, or load what is there.
    pub load: wgpu::LoadOp<wgpu::Color>,
}

impl<'a> ColorTarget<'a> {
    /// `view`, cleared to `color`.
    pub fn clear(view: &'a wgpu::TextureView, color: wgpu::Color) -> Self {
        Self {
            view,
            resolve_target: None,
            load: wgpu::LoadOp::Clear(color),
        }
    }
    /// `view`, loaded.
    pub fn load(view: &'a wgpu::TextureView) -> Self {
        Self {
            view,
            resolve_target: None,
            load: wgpu::LoadOp::Load,
        }
    }
}

/// Begins a render pass with one stored colour attachment, an optional depth-stencil
/// attachment and optional timestamp writes.
pub fn color_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: ColorTarget<'_>,
    depth_stencil: Option<wgpu::RenderPassDepthStencilAttachment<'_>>,
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color.view,
            depth_slice: None,
            resolve_target: color.resolve_target,
            ops: wgpu::Operations {
                load: color.load,
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: depth_stencil,
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A depth-stencil attachment that the pass only reads (no load or store ops).
pub fn read_only_depth_stencil(
    view: &wgpu::TextureView,
) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: None,
        stencil_ops: None,
    }
}
