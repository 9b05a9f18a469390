//! Nearest-texel copies between textures of any size and format (blit.wgsl): the frame onto
//! the viewer's window surface or the web app's canvas, and (in the viewer) the reflection
//! buffer onto the frame for its debug view.

use glossy_reflect::fullscreen::{Fullscreen, FullscreenPipeline};

/// WGSL of the blit.
pub const BLIT_SHADER: &str = include_str!("blit.wgsl");

/// Keep in sync with `BlitUniforms` in blit.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct BlitUniforms {
    params: [f32; 4],
}
const _: () = assert!(size_of::<BlitUniforms>() == 16);

/// How a blit treats the source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlitParams {
    /// Source texels per target pixel, per axis.
    pub scale: [f32; 2],
    /// Show the source with alpha 1 (the reflection buffer's alpha is coverage).
    pub opaque: bool,
}

/// A blit pipeline for one target format.
#[derive(Debug)]
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    encode_srgb: bool,
    label: String,
}

impl Blit {
    /// A blit onto targets of `format`. A non-sRGB target gets its values sRGB-encoded by the
    /// shader, so the picture looks the same on either kind of surface.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, label: &str) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(BLIT_SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let pipeline = Fullscreen::new(device).pipeline(
            device,
            &FullscreenPipeline {
                label,
                bind_group_layouts: &[&layout],
                module: &module,
                fragment_entry: "fs_main",
                constants: &[],
                target: format.into(),
                depth_stencil: None,
                sample_count: 1,
            },
        );
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size_of::<BlitUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            pipeline,
            layout,
            uniforms,
            encode_srgb: !format.is_srgb(),
            label: label.to_owned(),
        }
    }

    /// Records a pass (and debug group) named after the pipeline that overwrites `target`
    /// with `source`. One blit per pipeline per submission: the uniforms are written through
    /// the queue.
    pub fn record(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        source: &wgpu::TextureView,
        target: &wgpu::TextureView,
        params: BlitParams,
    ) {
        let label = self.label.as_str();
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        queue.write_buffer(
            &self.uniforms,
            0,
            bytemuck::bytes_of(&BlitUniforms {
                params: [
                    params.scale[0],
                    params.scale[1],
                    flag(self.encode_srgb),
                    flag(params.opaque),
                ],
            }),
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(source),
                },
            ],
        });
        encoder.push_debug_group(label);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        encoder.pop_debug_group();
    }
}
