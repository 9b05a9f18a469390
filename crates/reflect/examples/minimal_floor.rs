//! A minimal headless wgpu program with a glossy floor from `glossy_reflect`.
//!
//! ```text
//! cargo run -p glossy-reflect --example minimal_floor -- [OUT.png]
//! ```
//!
//! It opens its own device (no window), draws a dark checkered 20 x 20 m floor and three
//! coloured boxes with a shader of its own (`minimal_floor.wgsl`), and adds the boxes' glossy
//! reflection to the floor. The steps are the ones the crate documentation describes:
//!
//! 1. the main pass, where every pipeline uses [`scene_stencil_state`] and the floor is drawn
//!    with [`REFLECTOR_STENCIL_REFERENCE`], so the depth-stencil buffer ends up holding the
//!    floor's visible pixels as a mask;
//! 2. [`ReflectionFrame::prepare`], which returns the mirrored camera ([`ReflectedView`]);
//! 3. [`ReflectionFrame::record`], whose closure draws the boxes (not the floor) once more with
//!    that camera, into the reflector's reduced-resolution buffer; the crate then fades, blurs
//!    and composites it into the mask;
//! 4. a read-back of the colour target into a PNG (default `minimal_floor.png`).
//!
//! Geometry below the floor is clipped in the mirrored pass with hardware clip distances where
//! the device has `CLIP_DISTANCES`, otherwise with the oblique near plane the crate builds into
//! the mirrored projection ([`ClipMethod::for_device`]).

use anyhow::{anyhow, Context};
use glam::Vec3;
use glossy_reflect::{
    scene_stencil_state, CameraView, ClipMethod, FrameInputs, GlossyReflector, GlossySettings,
    ReflectedView, ReflectionFrame, ReflectorDescriptor, ReflectorPlane, REFLECTION_DEPTH_FORMAT,
    REFLECTOR_STENCIL_REFERENCE,
};
use wgpu::util::DeviceExt;

const EXTENT: wgpu::Extent3d = wgpu::Extent3d {
    width: 960,
    height: 540,
    depth_or_array_layers: 1,
};
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.25,
    g: 0.35,
    b: 0.5,
    a: 1.0,
};
const OUTPUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
// The stencil aspect is what lets the composite stay inside the floor.
const DEPTH_STENCIL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
// Everything before the marker is plain WGSL; the clip-distance entry point after it needs
// `enable clip_distances;`, which is an error on devices without the feature.
const SHADER: &str = include_str!("minimal_floor.wgsl");
const CLIP_MARKER: &str = "// --- clip distances ---";

/// Keep in sync with `VertexIn` in minimal_floor.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    color: [f32; 3],
}

/// Keep in sync with `ViewUniforms` in minimal_floor.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniforms {
    clip_from_world: [[f32; 4]; 4],
    clip_plane: [f32; 4],
}

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("minimal_floor.png".into());
    let (device, queue) = open_device()?;
    let clip_method = ClipMethod::for_device(&device);
    println!(
        "adapter features: {:?}; clipping: {clip_method:?}",
        device.features()
    );

    // The scene: floor first (indices 0..6), then the boxes.
    let (vertices, indices) = scene_geometry();
    let vertex_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("scene vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("scene indices"),
        contents: bytemuck::cast_slice(&indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    let (floor, boxes) = (0..6, 6..indices.len() as u32);

    // The clip-distance entry point is compiled in only where the device can run it.
    let (plain, clipped) = SHADER.split_once(CLIP_MARKER).context("shader marker")?;
    let source = match clip_method {
        ClipMethod::ClipDistance => format!("enable clip_distances;\n{plain}{clipped}"),
        ClipMethod::ObliqueNearPlane => plain.to_string(),
    };
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("minimal floor scene"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("view uniforms"),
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
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("scene"),
        bind_group_layouts: &[Some(&view_layout)],
        immediate_size: 0,
    });
    // One view per camera: the main one and the mirrored one.
    let (main_uniforms, main_bind_group) = view_buffer(&device, &view_layout, "main view");
    let (mirror_uniforms, mirror_bind_group) = view_buffer(&device, &view_layout, "mirrored view");

    // The reflector: immutable pipelines, and one frame's worth of targets and uniforms.
    let reflector = GlossyReflector::new(
        &device,
        &ReflectorDescriptor {
            output_format: OUTPUT_FORMAT,
            depth_stencil_format: DEPTH_STENCIL_FORMAT,
        },
    )?;
    let mut frame: ReflectionFrame = reflector.create_frame(&device);

    // Main-pass pipelines write their stencil reference wherever they pass the depth test; the
    // mirrored one targets the reflector's buffers, clips below the floor, and winds clockwise
    // (`ReflectedView::front_face`: a mirror image flips handedness).
    let pipeline = |label: &str, fs: &str, mirrored: bool| {
        let (vs, format, depth_format, stencil, front_face) = if mirrored {
            let vs = match clip_method {
                ClipMethod::ClipDistance => "vs_clipped",
                ClipMethod::ObliqueNearPlane => "vs_main",
            };
            let format = reflector.reflection_color_format();
            let stencil = wgpu::StencilState::default();
            (
                vs,
                format,
                REFLECTION_DEPTH_FORMAT,
                stencil,
                wgpu::FrontFace::Cw,
            )
        } else {
            let stencil = scene_stencil_state();
            (
                "vs_main",
                OUTPUT_FORMAT,
                DEPTH_STENCIL_FORMAT,
                stencil,
                wgpu::FrontFace::Ccw,
            )
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some(vs),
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
                stencil,
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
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
    let floor_pipeline = pipeline("floor", "fs_floor", false);
    let box_pipeline = pipeline("boxes", "fs_main", false);
    let mirror_pipeline = pipeline("mirrored boxes", "fs_main", true);

    let texture = |label, format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: EXTENT,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let color = texture("colour", OUTPUT_FORMAT, usage);
    let color_view = color.create_view(&Default::default());
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
    let depth_stencil = texture("depth-stencil", DEPTH_STENCIL_FORMAT, usage);
    let depth_stencil_view = depth_stencil.create_view(&Default::default());

    // Per frame: the mirrored camera from the real one, and both cameras' uniforms.
    let camera = CameraView::look_at(
        Vec3::new(-1.0, 1.8, 7.0),
        Vec3::new(0.0, 0.6, 0.0),
        50.0,
        EXTENT.width as f32 / EXTENT.height as f32,
        0.1,
        100.0,
    );
    let inputs = FrameInputs {
        camera,
        plane: ReflectorPlane::horizontal(0.0),
        output_size: [EXTENT.width, EXTENT.height],
        settings: &GlossySettings::default(),
        clip_method,
    };
    let view: ReflectedView = frame.prepare(&device, &queue, &reflector, &inputs)?;
    debug_assert_eq!(view.front_face, wgpu::FrontFace::Cw);
    println!("reflection buffer: {:?}", frame.stats().reflection_size);
    let main = uniforms(camera.clip_from_world(), glam::Vec4::ZERO);
    queue.write_buffer(&main_uniforms, 0, bytemuck::bytes_of(&main));
    let mirrored = uniforms(view.clip_from_world, view.clip_plane_world);
    queue.write_buffer(&mirror_uniforms, 0, bytemuck::bytes_of(&mirrored));

    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("frame"),
    });
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("main scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(BACKGROUND),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_stencil_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                // The composite reads this stencil later, so it must be stored.
                stencil_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0),
                    store: wgpu::StoreOp::Store,
                }),
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &main_bind_group, &[]);
        pass.set_vertex_buffer(0, vertex_buffer.slice(..));
        pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint16);
        pass.set_pipeline(&floor_pipeline);
        pass.set_stencil_reference(REFLECTOR_STENCIL_REFERENCE);
        pass.draw_indexed(floor, 0, 0..1);
        // Boxes write 0, so where they stand in front of the floor it gets no reflection.
        pass.set_pipeline(&box_pipeline);
        pass.set_stencil_reference(0);
        pass.draw_indexed(boxes.clone(), 0, 0..1);
    }
    frame.record(
        &reflector,
        &mut encoder,
        &color_view,
        &depth_stencil_view,
        &view,
        None,
        |pass, _view| {
            // The floor itself is not drawn: it is the mirror.
            pass.set_pipeline(&mirror_pipeline);
            pass.set_bind_group(0, &mirror_bind_group, &[]);
            pass.set_vertex_buffer(0, vertex_buffer.slice(..));
            pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint16);
            pass.draw_indexed(boxes, 0, 0..1);
        },
    );

    let image = read_back(&device, &queue, encoder, &color)?;
    image.save(&out).with_context(|| format!("writing {out}"))?;
    println!("wrote {out}");
    Ok(())
}

/// A device on the first Vulkan or GL adapter, with clip distances and 32-bit float blending
/// and filtering where the adapter has them (the reflector degrades gracefully without).
fn open_device() -> anyhow::Result<(wgpu::Device, wgpu::Queue)> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    // Mesa's lavapipe crashes in vkCmdBeginDebugUtilsLabelEXT, so no debug labels unless asked.
    descriptor.flags = wgpu::InstanceFlags::default().with_env();
    if std::env::var_os("WGPU_DEBUG").is_none() {
        descriptor.flags -= wgpu::InstanceFlags::DEBUG;
    }
    let instance = wgpu::Instance::new(descriptor);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .context("no Vulkan or GL adapter")?;
    let info = adapter.get_info();
    println!(
        "adapter: {} ({:?}, {})",
        info.name, info.backend, info.driver
    );
    let wanted = wgpu::Features::CLIP_DISTANCES
        | wgpu::Features::FLOAT32_BLENDABLE
        | wgpu::Features::FLOAT32_FILTERABLE;
    let device = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("minimal floor device"),
        required_features: adapter.features() & wanted,
        required_limits: adapter.limits(),
        ..Default::default()
    }))?;
    Ok(device)
}

/// One camera's uniforms.
fn uniforms(clip_from_world: glam::Mat4, clip_plane: glam::Vec4) -> ViewUniforms {
    ViewUniforms {
        clip_from_world: clip_from_world.to_cols_array_2d(),
        clip_plane: clip_plane.to_array(),
    }
}

/// The uniform buffer of one camera and its bind group.
fn view_buffer(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    label: &str,
) -> (wgpu::Buffer, wgpu::BindGroup) {
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size_of::<ViewUniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    (buffer, bind_group)
}

/// The floor quad (y = 0, facing up) followed by three boxes standing on it. Faces wind
/// counter-clockwise seen from outside; shading is baked into the vertex colours.
fn scene_geometry() -> (Vec<Vertex>, Vec<u16>) {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    let mut quad = |corners: [Vec3; 4], color: Vec3| {
        let base = vertices.len() as u16;
        vertices.extend(corners.map(|p| Vertex {
            position: p.into(),
            color: color.into(),
        }));
        indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    };
    let h = 10.0;
    let floor = [(-h, -h), (-h, h), (h, h), (h, -h)].map(|(x, z)| Vec3::new(x, 0.0, z));
    quad(floor, Vec3::ONE);
    let light = Vec3::new(0.4, 1.0, 0.6).normalize();
    // (centre, half size, colour) in metres and linear RGB.
    let boxes: [([f32; 3], [f32; 3], [f32; 3]); 3] = [
        ([-1.6, 0.5, 0.0], [0.5, 0.5, 0.5], [0.9, 0.1, 0.08]),
        ([0.3, 1.0, -1.2], [0.35, 1.0, 0.35], [0.1, 0.8, 0.2]),
        ([1.8, 0.35, 0.8], [0.35, 0.35, 0.35], [0.15, 0.3, 1.0]),
    ];
    for (center, half, color) in
        boxes.map(|(c, h, k)| (Vec3::from(c), Vec3::from(h), Vec3::from(k)))
    {
        // (normal, u, v) with u x v = normal, so the corners below run counter-clockwise.
        for (n, u, v) in [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (Vec3::NEG_X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (Vec3::NEG_Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (Vec3::NEG_Z, Vec3::Y, Vec3::X),
        ] {
            let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(s, t)| center + half * (n + s * u + t * v));
            quad(corners, color * (0.3 + 0.7 * n.dot(light).max(0.0)));
        }
    }
    (vertices, indices)
}

/// Submits `encoder` with a copy of `texture` (RGBA8) into a buffer and returns its pixels.
fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> anyhow::Result<image::RgbaImage> {
    let (width, height) = (EXTENT.width, EXTENT.height);
    // Buffer rows must be multiples of 256 bytes; the padding is dropped below.
    let row = 4 * width;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(padded * height),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |result| {
        let _ = sender.send(result);
    });
    device.poll(wgpu::PollType::wait_indefinitely())?;
    receiver.recv()??;
    let mapped = buffer.get_mapped_range(..)?;
    let pixels = mapped
        .chunks_exact(padded as usize)
        .flat_map(|r| &r[..row as usize]);
    let pixels: Vec<u8> = pixels.copied().collect();
    image::RgbaImage::from_raw(width, height, pixels).ok_or_else(|| anyhow!("readback size"))
}
