//! The scene on the GPU: one vertex and one index buffer for all meshes, mipmapped sRGB
//! textures, a bind group per material, and the two scene pipelines (main pass with stencil,
//! mirrored pass with flipped winding and clipping).

use crate::RenderError;
use glossy_reflect::{ClipMethod, ReflectedView, StencilMask, REFLECTION_DEPTH_FORMAT};
use glossy_scene::{Scene, Vertex};
use wgpu::util::DeviceExt;

/// WGSL of the scene shader.
pub const SCENE_SHADER: &str = include_str!("scene.wgsl");
/// The clip-distance vertex entry point, appended to [`SCENE_SHADER`] where supported.
pub const SCENE_CLIP_SHADER: &str = include_str!("scene_clip.wgsl");

/// The scene shader with the hardware clip-distance entry point (needs `CLIP_DISTANCES`).
pub fn scene_shader_with_clip_distances() -> String {
    format!("enable clip_distances;\n{SCENE_SHADER}\n{SCENE_CLIP_SHADER}")
}

/// Keep in sync with `ViewUniforms` in scene.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ViewUniforms {
    /// World to clip space.
    pub clip_from_world: [[f32; 4]; 4],
    /// Keep points with `clip_plane · (p, 1) >= 0`.
    pub clip_plane: [f32; 4],
    /// Direction towards the light; w = 1 lit, 0 unlit.
    pub light_dir: [f32; 4],
}
const _: () = assert!(size_of::<ViewUniforms>() == 96);

/// Keep in sync with `MaterialUniforms` in scene.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialUniforms {
    base_color_factor: [f32; 4],
    flags: [f32; 4],
}
const _: () = assert!(size_of::<MaterialUniforms>() == 32);

/// Format of the main pass's depth-stencil buffer.
pub const MAIN_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

/// The main-pass and mirrored-pass pipelines for scene geometry.
#[derive(Debug)]
pub struct ScenePipelines {
    view_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    main: wgpu::RenderPipeline,
    reflected: wgpu::RenderPipeline,
    clip_method: ClipMethod,
}

impl ScenePipelines {
    /// Pipelines rendering to `output_format`; the mirrored pass clips with clip distances when
    /// the device has them and `clip_method` asks for them.
    pub fn new(
        device: &wgpu::Device,
        output_format: wgpu::TextureFormat,
        reflection_format: wgpu::TextureFormat,
        clip_method: ClipMethod,
    ) -> Self {
        let clip_method = if device.features().contains(wgpu::Features::CLIP_DISTANCES) {
            clip_method
        } else {
            ClipMethod::ObliqueNearPlane
        };
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<ViewUniforms>() as u64),
                },
                count: None,
            }],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene material"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            size_of::<MaterialUniforms>() as u64
                        ),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&view_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let plain = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene"),
            source: wgpu::ShaderSource::Wgsl(SCENE_SHADER.into()),
        });
        let clipped = (clip_method == ClipMethod::ClipDistance).then(|| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("scene with clip distances"),
                source: wgpu::ShaderSource::Wgsl(scene_shader_with_clip_distances().into()),
            })
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
        };
        let pipeline = |label: &str,
                        module: &wgpu::ShaderModule,
                        entry: &str,
                        format: wgpu::TextureFormat,
                        depth: wgpu::DepthStencilState,
                        front_face: wgpu::FrontFace| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                primitive: wgpu::PrimitiveState {
                    front_face,
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(depth),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(format.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let main = pipeline(
            "scene main",
            &plain,
            "vs_main",
            output_format,
            wgpu::DepthStencilState {
                format: MAIN_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: StencilMask::DEFAULT.scene_state(),
                bias: wgpu::DepthBiasState::default(),
            },
            wgpu::FrontFace::Ccw,
        );
        let (module, entry) = match &clipped {
            Some(module) => (module, "vs_clipped"),
            None => (&plain, "vs_main"),
        };
        let reflected = pipeline(
            "scene reflected",
            module,
            entry,
            reflection_format,
            wgpu::DepthStencilState {
                format: REFLECTION_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            },
            // A reflection flips handedness (ReflectedView::front_face).
            wgpu::FrontFace::Cw,
        );
        Self {
            view_layout,
            material_layout,
            main,
            reflected,
            clip_method,
        }
    }

    /// The clip method the mirrored pipeline implements.
    pub fn clip_method(&self) -> ClipMethod {
        self.clip_method
    }

    /// A view uniform buffer and its bind group.
    pub fn create_view(
        &self,
        device: &wgpu::Device,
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
            layout: &self.view_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        (buffer, bind_group)
    }
}

/// One draw: a range of the shared index buffer with its material.
#[derive(Debug, Clone)]
struct Draw {
    indices: std::ops::Range<u32>,
    material: usize,
    is_reflector: bool,
}

/// A scene uploaded to the GPU.
#[derive(Debug)]
pub struct GpuScene {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    draws: Vec<Draw>,
    materials: Vec<wgpu::BindGroup>,
    /// Stands in for the floor's material when the floor texture is switched off: black, so
    /// only the reflection shows (the paper's figures 10, 11, 13, 14).
    black_floor: wgpu::BindGroup,
    triangles: u64,
    reflector_triangles: u64,
}

impl GpuScene {
    /// Uploads `scene` after checking it fits the device's limits.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &ScenePipelines,
        scene: &Scene,
    ) -> Result<Self, RenderError> {
        scene
            .validate()
            .map_err(|e| RenderError::Scene(e.to_string()))?;
        let limits = device.limits();
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut draws = Vec::new();
        let reflector_mesh = scene.reflector.as_ref().map(|r| r.mesh);
        for (i, mesh) in scene.meshes.iter().enumerate() {
            let base = u32::try_from(vertices.len())
                .map_err(|_| RenderError::Scene("more than 2^32 vertices".into()))?;
            let start = indices.len() as u32;
            vertices.extend_from_slice(&mesh.vertices);
            indices.extend(mesh.indices.iter().map(|&ix| ix + base));
            draws.push(Draw {
                indices: start..indices.len() as u32,
                material: mesh.material,
                is_reflector: Some(i) == reflector_mesh,
            });
        }
        let bytes = (vertices.len() * size_of::<Vertex>()) as u64;
        if bytes > limits.max_buffer_size || indices.len() as u64 * 4 > limits.max_buffer_size {
            return Err(RenderError::Scene(format!(
                "scene needs a {bytes}-byte vertex buffer, above the device's {} bytes",
                limits.max_buffer_size
            )));
        }
        // wgpu rejects empty buffers in draws; keep one degenerate element so an empty scene
        // still renders its background.
        if vertices.is_empty() {
            vertices.push(bytemuck::Zeroable::zeroed());
        }
        if indices.is_empty() {
            indices.extend([0, 0, 0]);
        }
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

        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("scene trilinear repeat"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: 8,
            ..Default::default()
        });
        let max_side = limits.max_texture_dimension_2d;
        let mut textures = Vec::with_capacity(scene.textures.len());
        for texture in &scene.textures {
            if texture.width > max_side || texture.height > max_side {
                return Err(RenderError::Scene(format!(
                    "texture `{}` is {}x{}, above the device's {max_side}",
                    texture.name, texture.width, texture.height
                )));
            }
            textures.push(upload_texture(device, queue, texture));
        }
        let white = upload_texture(
            device,
            queue,
            &glossy_scene::solid_color_texture("white", [255, 255, 255, 255]),
        );
        let material_group =
            |label: &str, factor: [f32; 4], unlit: bool, view: &wgpu::TextureView| {
                let uniforms = MaterialUniforms {
                    base_color_factor: factor,
                    flags: [if unlit { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0],
                };
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::bytes_of(&uniforms),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(label),
                    layout: &pipelines.material_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(view),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Sampler(&sampler),
                        },
                    ],
                })
            };
        let materials = scene
            .materials
            .iter()
            .map(|m| {
                let view = m
                    .base_color_texture
                    .and_then(|t| textures.get(t))
                    .unwrap_or(&white);
                material_group(&m.name, m.base_color_factor, m.unlit, view)
            })
            .collect();
        let black_floor =
            material_group("floor without texture", [0.0, 0.0, 0.0, 1.0], true, &white);
        Ok(Self {
            vertices: vertex_buffer,
            indices: index_buffer,
            draws,
            materials,
            black_floor,
            triangles: scene.triangle_count() as u64,
            reflector_triangles: scene.reflector_triangle_count() as u64,
        })
    }

    /// Triangles of the whole scene.
    pub fn triangles(&self) -> u64 {
        self.triangles
    }

    /// Triangles of the mirrored pass (the reflector itself is not drawn into its mirror).
    pub fn reflected_triangles(&self) -> u64 {
        self.triangles - self.reflector_triangles
    }

    /// Draws the scene in the main pass: the reflector with stencil reference
    /// [`StencilMask::DEFAULT`]'s reference when `mask_reflector`, everything else with 0.
    pub fn draw_main(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &ScenePipelines,
        view: &wgpu::BindGroup,
        floor_texture: bool,
        mask_reflector: bool,
    ) {
        pass.set_pipeline(&pipelines.main);
        pass.set_bind_group(0, view, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        for draw in &self.draws {
            let material = if draw.is_reflector && !floor_texture {
                &self.black_floor
            } else {
                &self.materials[draw.material]
            };
            let reference = if draw.is_reflector && mask_reflector {
                StencilMask::DEFAULT.reference
            } else {
                0
            };
            pass.set_stencil_reference(reference);
            pass.set_bind_group(1, material, &[]);
            pass.draw_indexed(draw.indices.clone(), 0, 0..1);
        }
    }

    /// Draws everything but the reflector into the mirrored pass.
    pub fn draw_reflected(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &ScenePipelines,
        view_bind_group: &wgpu::BindGroup,
        view: &ReflectedView,
    ) {
        debug_assert_eq!(view.front_face, wgpu::FrontFace::Cw);
        pass.set_pipeline(&pipelines.reflected);
        pass.set_bind_group(0, view_bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        for draw in self.draws.iter().filter(|d| !d.is_reflector) {
            pass.set_bind_group(1, &self.materials[draw.material], &[]);
            pass.draw_indexed(draw.indices.clone(), 0, 0..1);
        }
    }
}

fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &glossy_scene::Texture,
) -> wgpu::TextureView {
    let mips = texture.mip_chain();
    let gpu = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&texture.name),
        size: wgpu::Extent3d {
            width: texture.width,
            height: texture.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: mips.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, mip) in mips.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &gpu,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &mip.rgba8,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * mip.width),
                rows_per_image: Some(mip.height),
            },
            wgpu::Extent3d {
                width: mip.width,
                height: mip.height,
                depth_or_array_layers: 1,
            },
        );
    }
    gpu.create_view(&wgpu::TextureViewDescriptor::default())
}
