//! A minimal headless wgpu program with a glossy floor from `glossy_reflect`.
//!
//! ```text
//! cargo run -p glossy-reflect --example minimal_floor -- [OUT.png] [--size WxH]
//!     [--msaa 1|4] [--mask stencil|depth] [--reflector on|off] [--sky] [--half-float]
//!     [--eye-height H] [--fit-eye-height H]
//! ```
//!
//! It opens its own device (no window), draws a dark checkered 20 x 20 m floor and three
//! coloured boxes with a shader of its own (`minimal_floor.wgsl`), and adds the boxes' glossy
//! reflection to the floor. The steps are the ones the crate documentation describes:
//!
//! 1. the main pass, where every pipeline uses [`StencilMask::scene_state`] and the floor is
//!    drawn with the mask's reference, so the depth-stencil buffer ends up holding the floor's
//!    visible pixels as a mask (with `--mask depth` the pipelines leave the stencil alone and
//!    the composite finds the floor in the depth buffer);
//! 2. [`ReflectionFrame::prepare`], which returns the prepared frame with the mirrored camera
//!    ([`PreparedFrame::view`]);
//! 3. [`ReflectionRecorder::record`] (from [`ReflectionFrame::recorder`]), whose closure draws
//!    the boxes (not the floor) once more with that camera, into the reflector's
//!    reduced-resolution buffer; the crate then filters it and composites it into the mask
//!    (resolving the multisampled target with `--msaa 4`);
//! 4. a read-back of the colour target into a PNG (default `minimal_floor.png`, 960x540).
//!
//! `--eye-height` sets the camera's height (1.8 m); `--fit-eye-height H` prepares the frame once
//! with the camera at `H` first, as for a camera that moved from there (the crate then scales
//! the plane fit it made at `H` instead of refitting). `--half-float` overrides the reflection
//! format with `Rgba16Float`; `--reflector off` skips
//! steps 2 and 3; `--sky` reflects an opaque white sky instead of the
//! boxes, so that the composite adds the floor mask's coverage (what the crate's MSAA test
//! measures). The instance has wgpu's default flags, debug labels on in a debug build: on
//! Mesa 22's lavapipe this is the configuration that used to segfault in the reflector's debug
//! groups.
//!
//! Geometry below the floor is clipped in the mirrored pass with hardware clip distances where
//! the device has `CLIP_DISTANCES`, otherwise with the oblique near plane the crate builds into
//! the mirrored projection ([`ClipMethod::for_device`]).

use anyhow::{anyhow, bail, Context};
use glam::Vec3;
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, DepthConvention, FloorDepth, FloorMask, FrameInputs,
    GlossyReflector, PaperModel, ReflectionFrame, ReflectionModel, ReflectorDescriptor,
    ReflectorPlane, StencilMask, REFLECTION_DEPTH_FORMAT,
};
use wgpu::util::DeviceExt;

/// What the command line asks for.
#[derive(Clone)]
pub struct Options {
    /// Where the PNG goes.
    pub out: String,
    /// Image size in pixels.
    pub size: [u32; 2],
    /// MSAA sample count of the main pass (1 or 4).
    pub msaa: u32,
    /// How the composite finds the floor.
    pub mask: FloorMask,
    /// Draw the reflection at all.
    pub reflector: bool,
    /// Reflect an opaque white sky instead of the boxes.
    pub sky: bool,
    /// Override of the reflection buffer's format.
    pub reflection_format: Option<wgpu::TextureFormat>,
    /// Height of the eye above the floor, metres.
    pub eye_height: f32,
    /// Prepare the frame with the eye at this height first (a camera that moved from there).
    pub fit_eye_height: Option<f32>,
}

impl Options {
    fn parse() -> anyhow::Result<Self> {
        let mut options = Options {
            out: "minimal_floor.png".into(),
            size: [960, 540],
            msaa: 1,
            mask: FloorMask::default(),
            reflector: true,
            sky: false,
            reflection_format: None,
            eye_height: EYE_HEIGHT_M,
            fit_eye_height: None,
        };
        let mut args = std::env::args().skip(1);
        while let Some(arg) = args.next() {
            let mut value = || args.next().with_context(|| format!("{arg} needs a value"));
            match arg.as_str() {
                "--size" => {
                    let v = value()?;
                    let (w, h) = v.split_once('x').with_context(|| format!("size `{v}`"))?;
                    options.size = [w.parse()?, h.parse()?];
                }
                "--msaa" => options.msaa = value()?.parse()?,
                "--mask" => {
                    options.mask = match value()?.as_str() {
                        "stencil" => FloorMask::default(),
                        "depth" => FloorMask::DEPTH,
                        other => bail!("unknown mask `{other}` (expected stencil or depth)"),
                    }
                }
                "--reflector" => {
                    options.reflector = match value()?.as_str() {
                        "on" => true,
                        "off" => false,
                        other => bail!("--reflector `{other}` (expected on or off)"),
                    }
                }
                "--sky" => options.sky = true,
                "--eye-height" => options.eye_height = value()?.parse()?,
                "--fit-eye-height" => options.fit_eye_height = Some(value()?.parse()?),
                "--half-float" => {
                    options.reflection_format = Some(wgpu::TextureFormat::Rgba16Float)
                }
                flag if flag.starts_with("--") => bail!("unknown flag {flag}"),
                out => options.out = out.into(),
            }
        }
        Ok(options)
    }
}
pub const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.25,
    g: 0.35,
    b: 0.5,
    a: 1.0,
};
/// The camera's default height above the floor, metres.
pub const EYE_HEIGHT_M: f32 = 1.8;
const OUTPUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
// The stencil aspect is what lets the composite stay inside the floor.
const DEPTH_STENCIL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
// Everything before the marker is plain WGSL; the clip-distance entry point after it needs
// `enable clip_distances;`, which is an error on devices without the feature.
pub const SHADER: &str = include_str!("minimal_floor.wgsl");
pub const CLIP_MARKER: &str = "// --- clip distances ---";

/// Keep in sync with `VertexIn` in minimal_floor.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// Linear RGB.
    pub color: [f32; 3],
}

/// Keep in sync with `ViewUniforms` in minimal_floor.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ViewUniforms {
    clip_from_world: [[f32; 4]; 4],
    clip_plane: [f32; 4],
}

fn main() -> anyhow::Result<()> {
    let options = Options::parse()?;
    let out = &options.out;
    let image = render(&options)?;
    image.save(out).with_context(|| format!("writing {out}"))?;
    println!("wrote {out}");
    Ok(())
}

/// Renders the scene as `options` say (all but `out`) and reads the image back. The crate's
/// test `minimal_floor` calls this too.
pub fn render(options: &Options) -> anyhow::Result<image::RgbaImage> {
    let extent = wgpu::Extent3d {
        width: options.size[0],
        height: options.size[1],
        depth_or_array_layers: 1,
    };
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
            sample_count: options.msaa,
            floor_mask: options.mask,
            reflection_format: options.reflection_format,
            ..ReflectorDescriptor::new(OUTPUT_FORMAT, DEPTH_STENCIL_FORMAT)
        },
    )?;
    let mut frame: ReflectionFrame = reflector.create_frame(&device);
    // The stencil writes of the main pass: the mask's state, or none for the depth mask.
    let stencil_mask = match options.mask {
        FloorMask::Stencil(mask) => Some(mask),
        FloorMask::Depth { .. } => None,
    };

    // Main-pass pipelines write their stencil reference wherever they pass the depth test; the
    // mirrored one targets the reflector's buffers, clips below the floor, and winds clockwise
    // (`ReflectedView::front_face`: a mirror image flips handedness).
    let pipeline = |label: &str, fs: &str, mirrored: bool| {
        let (vs, format, depth_format, stencil, front_face, samples) = if mirrored {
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
                1,
            )
        } else {
            let stencil = stencil_mask.map_or(wgpu::StencilState::default(), |m| m.scene_state());
            (
                "vs_main",
                OUTPUT_FORMAT,
                DEPTH_STENCIL_FORMAT,
                stencil,
                wgpu::FrontFace::Ccw,
                options.msaa,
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
            multisample: wgpu::MultisampleState {
                count: samples,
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
    let floor_pipeline = pipeline("floor", "fs_floor", false);
    let box_pipeline = pipeline("boxes", "fs_main", false);
    let mirror_pipeline = pipeline("mirrored boxes", "fs_main", true);

    let texture = |label, format, usage, sample_count| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: extent,
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    // With MSAA the main pass draws into a multisampled colour target, and the composite
    // resolves it into the single-sampled one that is read back.
    let copied = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let color = texture("colour", OUTPUT_FORMAT, copied, 1);
    let color_view = color.create_view(&Default::default());
    let multisampled = (options.msaa > 1).then(|| {
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        texture("colour multisampled", OUTPUT_FORMAT, usage, options.msaa)
            .create_view(&Default::default())
    });
    // The depth mask samples the depth buffer, so it needs TEXTURE_BINDING and a depth-only view.
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let depth_stencil = texture("depth-stencil", DEPTH_STENCIL_FORMAT, usage, options.msaa);
    let depth_stencil_view = depth_stencil.create_view(&Default::default());
    let depth_only_view = depth_stencil.create_view(&wgpu::TextureViewDescriptor {
        label: Some("depth only"),
        aspect: wgpu::TextureAspect::DepthOnly,
        ..Default::default()
    });
    // The main pass draws into the multisampled target when there is one; whoever draws into
    // it last resolves it.
    let (main_target, main_resolve) = match &multisampled {
        Some(view) => (view, (!options.reflector).then_some(&color_view)),
        None => (&color_view, None),
    };

    // Per frame: the mirrored camera from the real one, and both cameras' uniforms.
    let camera_at = |eye_height: f32| {
        CameraView::look_at(
            Vec3::new(-1.0, eye_height, 7.0),
            Vec3::new(0.0, 0.6, 0.0),
            50.0,
            extent.width as f32 / extent.height as f32,
            0.1,
            100.0,
        )
    };
    let camera = camera_at(options.eye_height);
    let inputs = FrameInputs {
        camera,
        depth: DepthConvention::Standard,
        plane: ReflectorPlane::horizontal(0.0),
        output_size: options.size,
        model: ReflectionModel::Paper(PaperModel::default()),
        clip_method,
        environment: None,
        floor_textures: None,
        // The value the floor writes in the main pass below.
        stencil_reference: stencil_mask.map_or(0, |m: StencilMask| m.reference),
        background: match options.sky {
            true => wgpu::Color::WHITE,
            false => FrameInputs::NO_BACKGROUND,
        },
    };
    if let (Some(height), true) = (options.fit_eye_height, options.reflector) {
        let earlier = FrameInputs {
            camera: camera_at(height),
            ..inputs
        };
        frame.prepare(&device, &queue, &reflector, &earlier)?;
    }
    let prepared = match options.reflector {
        true => Some(frame.prepare(&device, &queue, &reflector, &inputs)?),
        false => None,
    };
    let main = uniforms(camera.clip_from_world(), glam::Vec4::ZERO);
    queue.write_buffer(&main_uniforms, 0, bytemuck::bytes_of(&main));
    if let Some(prepared) = &prepared {
        let view = prepared.view();
        debug_assert_eq!(view.front_face, wgpu::FrontFace::Cw);
        println!("reflection buffer: {:?}", prepared.stats().reflection_size);
        let mirrored = uniforms(view.clip_from_world, view.clip_plane_world);
        queue.write_buffer(&mirror_uniforms, 0, bytemuck::bytes_of(&mirrored));
    }

    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("frame"),
    });
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("main scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: main_target,
                depth_slice: None,
                resolve_target: main_resolve,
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
        pass.set_stencil_reference(stencil_mask.map_or(0, |m: StencilMask| m.reference));
        pass.draw_indexed(floor, 0, 0..1);
        // Boxes write 0, so where they stand in front of the floor it gets no reflection.
        pass.set_pipeline(&box_pipeline);
        pass.set_stencil_reference(0);
        pass.draw_indexed(boxes.clone(), 0, 0..1);
    }
    if let Some(prepared) = &prepared {
        let target = CompositeTarget {
            color: main_target,
            resolve_target: main_resolve.or(multisampled.as_ref().map(|_| &color_view)),
            floor: match options.mask {
                FloorMask::Stencil(_) => FloorDepth::Stencil(&depth_stencil_view),
                FloorMask::Depth { .. } => FloorDepth::Sampled(&depth_only_view),
            },
        };
        let recorder = frame.recorder(&reflector, prepared)?;
        recorder.record(&device, &mut encoder, &target, None, |pass, _view| {
            // The floor itself is not drawn: it is the mirror. With --sky nothing is: the
            // reflection is the opaque clear colour.
            if options.sky {
                return;
            }
            pass.set_pipeline(&mirror_pipeline);
            pass.set_bind_group(0, &mirror_bind_group, &[]);
            pass.set_vertex_buffer(0, vertex_buffer.slice(..));
            pass.set_index_buffer(index_buffer.slice(..), wgpu::IndexFormat::Uint16);
            pass.draw_indexed(boxes, 0, 0..1);
        })?;
    }

    read_back(&device, &queue, encoder, &color)
}

/// A device on the first Vulkan or GL adapter, with clip distances and 32-bit float blending
/// and filtering where the adapter has them (the reflector degrades gracefully without).
pub fn open_device() -> anyhow::Result<(wgpu::Device, wgpu::Queue)> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    // wgpu's defaults: debug labels on in a debug build. The reflector's debug groups stay off
    // on Mesa 22's lavapipe, which segfaults on them (DebugGroups::Auto); this program's pass
    // labels are harmless there, and it pushes no debug groups of its own.
    descriptor.flags = wgpu::InstanceFlags::default().with_env();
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
pub fn uniforms(clip_from_world: glam::Mat4, clip_plane: glam::Vec4) -> ViewUniforms {
    ViewUniforms {
        clip_from_world: clip_from_world.to_cols_array_2d(),
        clip_plane: clip_plane.to_array(),
    }
}

/// The uniform buffer of one camera and its bind group.
pub fn view_buffer(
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
pub fn scene_geometry() -> (Vec<Vertex>, Vec<u16>) {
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
pub fn read_back(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut encoder: wgpu::CommandEncoder,
    texture: &wgpu::Texture,
) -> anyhow::Result<image::RgbaImage> {
    let [width, height] = [texture.width(), texture.height()];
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
