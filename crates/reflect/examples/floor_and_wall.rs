//! A second small client of `glossy_reflect`, written from the crate's documentation: a glossy
//! floor and a wall mirror, MSAA 4, the depth floor mask (so the scene's pipelines know
//! nothing of stencils), one shader for every device (the oblique near plane clips below each
//! mirror), no `unsafe`.
//!
//! ```text
//! cargo run -p glossy-reflect --example floor_and_wall -- [OUT.png]
//! ```
//!
//! It borrows the `minimal_floor` example's boxes, shader, device and read-back, adds a wall at
//! z = -4 facing +z, and per frame: asks a [`ReflectorSet`] which mirrors to draw, prepares one
//! [`ReflectionFrame`] per mirror, draws the main pass, then each mirror's chain; the last
//! composite resolves the multisampled target.

#[allow(dead_code)]
#[path = "minimal_floor.rs"]
mod minimal_floor;

use glam::Vec3;
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, DepthConvention, FloorDepth, FloorMask, FrameInputs,
    GgxMaterial, GlossyReflector, MirrorSurface, ReflectionModel, ReflectorDescriptor,
    ReflectorPlane, ReflectorSet, SelectionOptions, WorldBounds, REFLECTION_DEPTH_FORMAT,
};
use minimal_floor::Vertex;
use wgpu::util::DeviceExt;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SAMPLES: u32 = 4;
/// The wall mirror's plane, z = -4 facing +z, and its extent.
const WALL_Z: f32 = -4.0;

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("floor_and_wall.png".into());
    render([960, 540], true)?.save(&out)?;
    println!("wrote {out}");
    Ok(())
}

/// The mirrors: the floor and the wall, and the ranges of their indices.
fn mirrors() -> [(MirrorSurface, std::ops::Range<u32>); 2] {
    let floor = MirrorSurface {
        plane: ReflectorPlane::horizontal(0.0),
        bounds: WorldBounds {
            min: Vec3::new(-10.0, 0.0, -10.0),
            max: Vec3::new(10.0, 0.0, 10.0),
        },
        enabled: true,
    };
    let wall = MirrorSurface {
        plane: ReflectorPlane {
            normal: Vec3::Z,
            offset: -WALL_Z,
        },
        bounds: WorldBounds {
            min: Vec3::new(-3.0, 0.0, WALL_Z),
            max: Vec3::new(3.0, 2.5, WALL_Z),
        },
        enabled: true,
    };
    [(floor, 0..6), (wall, 6..12)]
}

/// The scene: floor (0..6), wall (6..12), boxes (12..).
fn geometry() -> (Vec<Vertex>, Vec<u16>, std::ops::Range<u32>) {
    let (floor_and_boxes, mut indices) = minimal_floor::scene_geometry();
    let wall = [(-3.0, 0.0), (3.0, 0.0), (3.0, 2.5), (-3.0, 2.5)].map(|(x, y)| Vertex {
        position: [x, y, WALL_Z],
        color: [0.04, 0.04, 0.05],
    });
    let base = floor_and_boxes.len() as u16;
    let mut vertices = floor_and_boxes;
    vertices.extend(wall);
    let wall_indices = [0, 1, 2, 0, 2, 3].map(|i| base + i);
    indices.splice(6..6, wall_indices);
    let count = indices.len() as u32;
    (vertices, indices, 12..count)
}

/// Renders the scene at `size`, with the reflections or without, and reads it back.
pub fn render(size: [u32; 2], reflect: bool) -> anyhow::Result<image::RgbaImage> {
    let (device, queue) = minimal_floor::open_device()?;
    let (vertices, indices, boxes) = geometry();
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("floor and wall vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("floor and wall indices"),
        contents: bytemuck::cast_slice(&indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    let reflector = GlossyReflector::new(
        &device,
        &ReflectorDescriptor {
            sample_count: SAMPLES,
            floor_mask: FloorMask::DEPTH,
            ..ReflectorDescriptor::new(COLOR_FORMAT, DEPTH_FORMAT)
        },
    )?;
    let scene = ScenePipelines::new(&device, reflector.reflection_color_format());
    let camera = CameraView::look_at(
        Vec3::new(-1.5, 1.8, 7.0),
        Vec3::new(0.0, 0.8, 0.0),
        55.0,
        size[0] as f32 / size[1] as f32,
        0.1,
        100.0,
    );
    let targets = Targets::new(&device, size);
    let mirrors = mirrors();
    let surfaces = mirrors.clone().map(|(surface, _)| surface);
    let set = ReflectorSet::select(
        &surfaces,
        &camera,
        &SelectionOptions {
            max_reflectors: 2,
            culling: true,
        },
    )?;
    // Polished stone on the floor, a sharp metal mirror on the wall.
    let models = [
        ReflectionModel::default(),
        ReflectionModel::Ggx(GgxMaterial {
            alpha: 0.0,
            metallic: 1.0,
            ..GgxMaterial::default()
        }),
    ];
    // One frame and one mirrored view per mirror, prepared before anything is recorded.
    let mut frames = surfaces.map(|_| reflector.create_frame(&device));
    let mut prepared = Vec::new();
    for chosen in set.chosen().iter().filter(|_| reflect) {
        let frame = &mut frames[chosen.index];
        let inputs = FrameInputs {
            camera,
            depth: DepthConvention::Standard,
            plane: surfaces[chosen.index].plane,
            output_size: size,
            model: models[chosen.index],
            clip_method: ClipMethod::ObliqueNearPlane,
            environment: None,
            floor_textures: None,
            stencil_reference: chosen.stencil_reference,
            background: FrameInputs::NO_BACKGROUND,
        };
        let frame_prepared = frame.prepare(&device, &queue, &reflector, &inputs)?;
        let view = scene.view(&device, &format!("mirrored view {}", chosen.index));
        let mirrored = frame_prepared.view();
        let uniforms = minimal_floor::uniforms(mirrored.clip_from_world, mirrored.clip_plane_world);
        queue.write_buffer(&view.0, 0, bytemuck::bytes_of(&uniforms));
        prepared.push((chosen.index, frame_prepared, view));
    }
    let main_view = scene.view(&device, "main view");
    let uniforms = minimal_floor::uniforms(camera.clip_from_world(), glam::Vec4::ZERO);
    queue.write_buffer(&main_view.0, 0, bytemuck::bytes_of(&uniforms));

    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("floor and wall frame"),
    });
    {
        let mut pass = targets.main_pass(&mut encoder, prepared.is_empty());
        pass.set_bind_group(0, &main_view.1, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint16);
        pass.set_pipeline(&scene.floor);
        pass.draw_indexed(0..6, 0, 0..1);
        pass.set_pipeline(&scene.main);
        pass.draw_indexed(6..indices.len() as u32, 0, 0..1);
    }
    let last = prepared.len().saturating_sub(1);
    for (k, (index, frame_prepared, view)) in prepared.iter().enumerate() {
        let recorder = frames[*index].recorder(&reflector, frame_prepared)?;
        let target = CompositeTarget {
            color: &targets.multisampled,
            resolve_target: (k == last).then_some(&targets.resolved),
            floor: FloorDepth::Sampled(&targets.depth_sampled),
        };
        recorder.record(&device, &mut encoder, &target, None, |pass, _| {
            // Everything but this mirror itself (the other mirror shows as a plain surface).
            pass.set_bind_group(0, &view.1, &[]);
            pass.set_vertex_buffer(0, vertex_buffer.slice(..));
            pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint16);
            for (other, (_, range)) in mirrors.iter().enumerate().filter(|(i, _)| i != index) {
                let pipeline = match other {
                    0 => &scene.mirrored_floor,
                    _ => &scene.mirrored,
                };
                pass.set_pipeline(pipeline);
                pass.draw_indexed(range.clone(), 0, 0..1);
            }
            pass.set_pipeline(&scene.mirrored);
            pass.draw_indexed(boxes.clone(), 0, 0..1);
        })?;
    }
    minimal_floor::read_back(&device, &queue, encoder, &targets.resolved_texture)
}

/// The main pass's targets: multisampled colour and depth (sampled by the depth mask), and the
/// resolved colour that is read back.
struct Targets {
    multisampled: wgpu::TextureView,
    depth: wgpu::TextureView,
    depth_sampled: wgpu::TextureView,
    resolved_texture: wgpu::Texture,
    resolved: wgpu::TextureView,
}

impl Targets {
    fn new(device: &wgpu::Device, size: [u32; 2]) -> Self {
        let texture = |label, format, usage, sample_count| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let multisampled = texture("colour (MSAA 4)", COLOR_FORMAT, attachment, SAMPLES);
        let sampled = attachment | wgpu::TextureUsages::TEXTURE_BINDING;
        let depth = texture("depth (MSAA 4)", DEPTH_FORMAT, sampled, SAMPLES);
        let copied = attachment | wgpu::TextureUsages::COPY_SRC;
        let resolved_texture = texture("colour", COLOR_FORMAT, copied, 1);
        Self {
            multisampled: multisampled.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            depth_sampled: depth.create_view(&wgpu::TextureViewDescriptor {
                aspect: wgpu::TextureAspect::DepthOnly,
                ..Default::default()
            }),
            resolved: resolved_texture.create_view(&Default::default()),
            resolved_texture,
        }
    }

    /// The main pass; it resolves itself when no composite follows (`resolve`).
    fn main_pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        resolve: bool,
    ) -> wgpu::RenderPass<'e> {
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("floor and wall main pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.multisampled,
                depth_slice: None,
                resolve_target: resolve.then_some(&self.resolved),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(minimal_floor::BACKGROUND),
                    store: wgpu::StoreOp::Store,
                },
            })],
            // The depth mask reads this depth later, so it must be stored.
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }
}

/// The scene's pipelines: the main pass's (MSAA 4) and the mirrored one (single-sampled, in the
/// reflection's formats, clockwise: a mirror image flips handedness).
struct ScenePipelines {
    layout: wgpu::BindGroupLayout,
    floor: wgpu::RenderPipeline,
    main: wgpu::RenderPipeline,
    mirrored_floor: wgpu::RenderPipeline,
    mirrored: wgpu::RenderPipeline,
}

impl ScenePipelines {
    fn new(device: &wgpu::Device, reflection_format: wgpu::TextureFormat) -> Self {
        // The plain part of the shader: the oblique near plane needs no clip distances.
        let (plain, _) = minimal_floor::SHADER
            .split_once(minimal_floor::CLIP_MARKER)
            .expect("the shader's marker");
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("floor and wall scene"),
            source: wgpu::ShaderSource::Wgsl(plain.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("floor and wall view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("floor and wall scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |label, fs, format, depth_format, front_face, count| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    front_face,
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: depth_format,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: wgpu::StencilState::default(),
                    bias: wgpu::DepthBiasState::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState::from(format))],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let ccw = wgpu::FrontFace::Ccw;
        Self {
            floor: pipeline(
                "floor",
                "fs_floor",
                COLOR_FORMAT,
                DEPTH_FORMAT,
                ccw,
                SAMPLES,
            ),
            main: pipeline(
                "wall and boxes",
                "fs_main",
                COLOR_FORMAT,
                DEPTH_FORMAT,
                ccw,
                SAMPLES,
            ),
            mirrored_floor: pipeline(
                "mirrored floor",
                "fs_floor",
                reflection_format,
                REFLECTION_DEPTH_FORMAT,
                wgpu::FrontFace::Cw,
                1,
            ),
            mirrored: pipeline(
                "mirrored scene",
                "fs_main",
                reflection_format,
                REFLECTION_DEPTH_FORMAT,
                wgpu::FrontFace::Cw,
                1,
            ),
            layout,
        }
    }

    /// A camera's uniform buffer and bind group.
    fn view(&self, device: &wgpu::Device, label: &str) -> (wgpu::Buffer, wgpu::BindGroup) {
        minimal_floor::view_buffer(device, &self.layout, label)
    }
}
