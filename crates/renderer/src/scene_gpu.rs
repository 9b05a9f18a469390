//! The scene on the GPU: one vertex and one index buffer for all meshes, mipmapped sRGB
//! textures, a bind group per material (its samplers, UV transforms, alpha mode and emission),
//! and the scene pipelines: main pass with stencil, mirrored pass with flipped winding and
//! clipping, each in an opaque and a blended variant.
//!
//! Alpha BLEND is approximated: blended meshes (the importer gives each blended primitive its
//! own mesh) are drawn after every opaque one, sorted back to front by the distance of their
//! bounding-box centre from the eye (the mirrored eye in the mirrored pass), with depth test
//! but no depth write. Triangles within one mesh are not sorted, so a self-overlapping
//! transparent mesh can show its far side over its near side. In the main pass blended
//! surfaces write the stencil like opaque ones, so the floor's reflection does not show
//! through a transparent object standing in front of it. In the mirrored pass they first mark
//! their pixels covered (the reflection buffer is premultiplied by coverage), so a transparent
//! object reflected over empty space stays transparent.

use crate::culling::Frustum;
use crate::reflection_lod::MirroredLod;
use crate::RenderError;
use glam::Vec3;
use glossy_reflect::{
    ClipMethod, ReflectedView, ReflectorPlane, StencilMask, REFLECTION_DEPTH_FORMAT,
};
use glossy_scene::lod::{SceneLod, MAX_LOD_LEVELS};
use glossy_scene::{AlphaMode, Filter, Material, Sampler, Scene, UvTransform, Vertex, Wrap};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// scene.wgsl, the shader's common half.
const SCENE_WGSL: &str = include_str!("scene.wgsl");
/// The glTF metallic-roughness model (scene_pbr.wgsl), after environment.wgsl's lookup.
const SCENE_PBR_WGSL: &str = include_str!("scene_pbr.wgsl");
/// Its stand-in for scenes lit by the renderer's own light (scene_basic.wgsl).
const SCENE_BASIC_WGSL: &str = include_str!("scene_basic.wgsl");
/// The clip-distance vertex entry point, appended to [`scene_shader`] where supported.
pub const SCENE_CLIP_SHADER: &str = include_str!("scene_clip.wgsl");

/// WGSL of the scene shader. `physical`: with the metallic-roughness model of glTF materials
/// (environment.wgsl's lookup, scene.wgsl, scene_pbr.wgsl), for scenes with lights or an
/// environment; else scene.wgsl with scene_basic.wgsl's stand-in, which the cathedral and
/// light-less scenes draw with. Two modules, not one with a branch: llvmpipe runs both sides
/// of a branch (masked), so the model's code slowed the cathedral's frames tenfold and leaked
/// about 20 MB a frame there even where no material took it (the viewer's soak test).
pub fn scene_shader(physical: bool) -> String {
    if physical {
        format!(
            "{}\n{SCENE_WGSL}\n{SCENE_PBR_WGSL}",
            glossy_reflect::shaders::ENVIRONMENT
        )
    } else {
        format!("{SCENE_WGSL}\n{SCENE_BASIC_WGSL}")
    }
}

/// The scene shader with the hardware clip-distance entry point (needs `CLIP_DISTANCES`);
/// the `enable` directive must come before everything else.
pub fn scene_shader_with_clip_distances(physical: bool) -> String {
    format!(
        "enable clip_distances;\n{}\n{SCENE_CLIP_SHADER}",
        scene_shader(physical)
    )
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
    /// rgb: linear emission; w unused.
    emissive_factor: [f32; 4],
    /// x: unlit; y: alpha mode (0 opaque, 1 mask, 2 blend); z: alpha cutoff.
    flags: [f32; 4],
    base_uv_rows: [[f32; 4]; 2],
    emissive_uv_rows: [[f32; 4]; 2],
    /// x: metallic; y: perceptual roughness; z: 1 for glTF metallic-roughness factors;
    /// w: 1 drawn as a reflector (its glossy reflection is its environment specular).
    pbr: [f32; 4],
}
const _: () = assert!(size_of::<MaterialUniforms>() == 128);

impl MaterialUniforms {
    fn new(material: &Material, reflector: bool) -> Self {
        let rows = |t: &UvTransform| t.rows.map(|[a, b, c]| [a, b, c, 0.0]);
        let (mode, cutoff) = match material.alpha_mode {
            AlphaMode::Opaque => (0.0, 0.0),
            AlphaMode::Mask { cutoff } => (1.0, cutoff),
            AlphaMode::Blend => (2.0, 0.0),
        };
        let [r, g, b] = material.emissive_factor;
        Self {
            base_color_factor: material.base_color_factor,
            emissive_factor: [r, g, b, 0.0],
            flags: [if material.unlit { 1.0 } else { 0.0 }, mode, cutoff, 0.0],
            base_uv_rows: rows(&material.base_color_uv),
            emissive_uv_rows: rows(&material.emissive_uv),
            pbr: match material.metallic_roughness {
                Some(f) => [
                    f.metallic,
                    f.perceptual_roughness,
                    1.0,
                    f32::from(u8::from(reflector)),
                ],
                None => [0.0; 4],
            },
        }
    }
}

/// Format of the main pass's depth-stencil buffer.
pub const MAIN_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

/// The main-pass and mirrored-pass pipelines for scene geometry.
#[derive(Debug)]
pub struct ScenePipelines {
    view_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    /// Group 2: a scene's [`LightingUniforms`] and the split-sum table.
    lighting_layout: wgpu::BindGroupLayout,
    /// The split-sum table ([`crate::ibl::brdf_lut`]), computed once per renderer.
    brdf_lut: wgpu::Buffer,
    /// Group 3 for scenes without an environment: a black map of intensity 0.
    no_environment: wgpu::BindGroup,
    /// The pipelines of scenes lit by the renderer's own light.
    basic: PipelineSet,
    /// The pipelines with the metallic-roughness model, built when a scene first needs them.
    physical: std::sync::OnceLock<PipelineSet>,
    /// What building [`ScenePipelines::set`]'s physical pipelines takes.
    targets: PipelineTargets,
    clip_method: ClipMethod,
}

/// The pipelines of one scene shader variant ([`scene_shader`]).
#[derive(Debug)]
struct PipelineSet {
    main: wgpu::RenderPipeline,
    reflected: wgpu::RenderPipeline,
    /// Alpha-blended variants: same shaders, blending "over", no depth write.
    main_blend: wgpu::RenderPipeline,
    /// The mirrored pass's blended meshes mark their pixels covered with this first.
    reflected_coverage: wgpu::RenderPipeline,
    reflected_blend: wgpu::RenderPipeline,
}

/// The device, layout and formats a [`PipelineSet`] is built for.
#[derive(Debug)]
struct PipelineTargets {
    device: wgpu::Device,
    layout: wgpu::PipelineLayout,
    output_format: wgpu::TextureFormat,
    reflection_format: wgpu::TextureFormat,
    clip_distances: bool,
}

impl ScenePipelines {
    /// Pipelines rendering to `output_format`; the mirrored pass clips with clip distances when
    /// the device has them and `clip_method` asks for them. `environment_layout` is
    /// glossy-reflect's ([`glossy_reflect::GlossyReflector::environment_layout`]): the scene's
    /// map is group 3.
    pub fn new(
        device: &wgpu::Device,
        output_format: wgpu::TextureFormat,
        reflection_format: wgpu::TextureFormat,
        clip_method: ClipMethod,
        environment_layout: &wgpu::BindGroupLayout,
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
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let lighting_layout = crate::lighting::lighting_layout(device);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[
                Some(&view_layout),
                Some(&material_layout),
                Some(&lighting_layout),
                Some(environment_layout),
            ],
            immediate_size: 0,
        });
        let targets = PipelineTargets {
            device: device.clone(),
            layout,
            output_format,
            reflection_format,
            clip_distances: clip_method == ClipMethod::ClipDistance,
        };
        Self {
            view_layout,
            material_layout,
            brdf_lut: crate::lighting::brdf_lut_buffer(device),
            no_environment: crate::lighting::no_environment(device, environment_layout),
            lighting_layout,
            basic: PipelineSet::new(&targets, false),
            physical: std::sync::OnceLock::new(),
            targets,
            clip_method,
        }
    }

    /// The pipelines of a scene drawn with (`physical`) or without the metallic-roughness
    /// model.
    fn set(&self, physical: bool) -> &PipelineSet {
        if physical {
            self.physical
                .get_or_init(|| PipelineSet::new(&self.targets, true))
        } else {
            &self.basic
        }
    }

    /// The clip method the mirrored pipeline implements.
    pub fn clip_method(&self) -> ClipMethod {
        self.clip_method
    }

    /// Group 2's layout (a scene's lighting).
    pub(crate) fn lighting_layout(&self) -> &wgpu::BindGroupLayout {
        &self.lighting_layout
    }

    /// The split-sum table every scene's group 2 binds.
    pub(crate) fn brdf_lut(&self) -> &wgpu::Buffer {
        &self.brdf_lut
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

impl PipelineSet {
    /// The main and mirrored pipelines, opaque and blended, of one shader variant.
    fn new(targets: &PipelineTargets, physical: bool) -> Self {
        let name = if physical {
            "scene (physical)"
        } else {
            "scene"
        };
        let device = &targets.device;
        let plain = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(scene_shader(physical).into()),
        });
        let clipped = targets.clip_distances.then(|| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(&format!("{name} with clip distances")),
                source: wgpu::ShaderSource::Wgsl(scene_shader_with_clip_distances(physical).into()),
            })
        });
        let (main, main_blend) = main_pipelines(targets, &plain);
        let (module, entry) = match &clipped {
            Some(module) => (module, "vs_clipped"),
            None => (&plain, "vs_main"),
        };
        let [reflected, reflected_coverage, reflected_blend] =
            reflected_pipelines(targets, module, entry);
        Self {
            main,
            reflected,
            main_blend,
            reflected_coverage,
            reflected_blend,
        }
    }
}

/// What sets one scene pipeline apart from the others ([`scene_pipeline`]).
struct ScenePipelineSpec<'a> {
    label: &'a str,
    module: &'a wgpu::ShaderModule,
    vertex_entry: &'a str,
    format: wgpu::TextureFormat,
    depth: wgpu::DepthStencilState,
    front_face: wgpu::FrontFace,
    fragment_entry: &'a str,
    blend: Option<wgpu::BlendState>,
    write_mask: wgpu::ColorWrites,
}

/// A scene pipeline: [`Vertex`]es, back faces culled, one colour target.
fn scene_pipeline(targets: &PipelineTargets, spec: ScenePipelineSpec<'_>) -> wgpu::RenderPipeline {
    let vertex_layout = wgpu::VertexBufferLayout {
        array_stride: size_of::<Vertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Unorm16x4
        ],
    };
    targets
        .device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(spec.label),
            layout: Some(&targets.layout),
            vertex: wgpu::VertexState {
                module: spec.module,
                entry_point: Some(spec.vertex_entry),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout)],
            },
            primitive: wgpu::PrimitiveState {
                front_face: spec.front_face,
                cull_mode: Some(wgpu::Face::Back),
                ..Default::default()
            },
            depth_stencil: Some(spec.depth),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: spec.module,
                entry_point: Some(spec.fragment_entry),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: spec.format,
                    blend: spec.blend,
                    write_mask: spec.write_mask,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
}

/// Blended surfaces test depth but do not write it, so those behind still show.
fn no_depth_write(mut depth: wgpu::DepthStencilState) -> wgpu::DepthStencilState {
    depth.depth_write_enabled = Some(false);
    depth
}

/// The main pass's opaque and blended pipelines, writing the floor's stencil mask.
fn main_pipelines(
    targets: &PipelineTargets,
    module: &wgpu::ShaderModule,
) -> (wgpu::RenderPipeline, wgpu::RenderPipeline) {
    let depth = wgpu::DepthStencilState {
        format: MAIN_DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: StencilMask::DEFAULT.scene_state(),
        bias: wgpu::DepthBiasState::default(),
    };
    let spec = |label, depth, blend| ScenePipelineSpec {
        label,
        module,
        vertex_entry: "vs_main",
        format: targets.output_format,
        depth,
        front_face: wgpu::FrontFace::Ccw,
        fragment_entry: "fs_main",
        blend,
        write_mask: wgpu::ColorWrites::ALL,
    };
    let main = scene_pipeline(targets, spec("scene main", depth.clone(), None));
    let blend = Some(wgpu::BlendState::ALPHA_BLENDING);
    let main_blend = scene_pipeline(
        targets,
        spec("scene main blended", no_depth_write(depth), blend),
    );
    (main, main_blend)
}

/// The mirrored pass's pipelines: opaque, the blended meshes' coverage, and blended.
fn reflected_pipelines(
    targets: &PipelineTargets,
    module: &wgpu::ShaderModule,
    vertex_entry: &str,
) -> [wgpu::RenderPipeline; 3] {
    let depth = wgpu::DepthStencilState {
        format: REFLECTION_DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: wgpu::StencilState::default(),
        bias: wgpu::DepthBiasState::default(),
    };
    let spec = |label, depth, fragment_entry, blend, write_mask| ScenePipelineSpec {
        label,
        module,
        vertex_entry,
        format: targets.reflection_format,
        depth,
        // A reflection flips handedness (ReflectedView::front_face).
        front_face: wgpu::FrontFace::Cw,
        fragment_entry,
        blend,
        write_mask,
    };
    let reflected = scene_pipeline(
        targets,
        spec(
            "scene reflected",
            depth.clone(),
            "fs_main",
            None,
            wgpu::ColorWrites::ALL,
        ),
    );
    // The reflection buffer is premultiplied by coverage (alpha), and the composite divides
    // by it: a blended surface over a hole (no mirrored geometry behind it) must cover it,
    // or the division would undo its transparency. So the blended meshes first mark their
    // pixels covered (alpha 1, colour untouched), then blend their colour over what is
    // there, leaving alpha as it is.
    let coverage = scene_pipeline(
        targets,
        spec(
            "scene reflected blended coverage",
            no_depth_write(depth.clone()),
            "fs_coverage",
            None,
            wgpu::ColorWrites::ALPHA,
        ),
    );
    let colour_over_alpha_kept = wgpu::BlendState {
        color: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::SrcAlpha,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
        alpha: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Zero,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        },
    };
    let blended = scene_pipeline(
        targets,
        spec(
            "scene reflected blended",
            no_depth_write(depth),
            "fs_main",
            Some(colour_over_alpha_kept),
            wgpu::ColorWrites::ALL,
        ),
    );
    [reflected, coverage, blended]
}

/// One draw: a range of the shared index buffer with its material, made of objects that are
/// culled one by one.
#[derive(Debug, Clone)]
struct Draw {
    /// The mesh's objects ([`glossy_scene::Mesh::objects`]), in index order, tiling the draw.
    objects: Vec<DrawObject>,
    material: usize,
    /// The scene reflector this mesh is ([`Scene::reflectors`] index).
    reflector: Option<usize>,
    /// Alpha-blended: drawn after the opaque draws, back to front.
    blended: bool,
    /// Centre of the mesh's bounding box in world space, the blended draws' sort key.
    center_world: Vec3,
}

/// An object of a [`Draw`]: its range of the index buffer and its world-space bounds.
#[derive(Debug, Clone)]
struct DrawObject {
    indices: std::ops::Range<u32>,
    bounds: glossy_scene::Aabb,
    /// Its coarser levels 1, 2, ... ([`glossy_scene::lod`]), drawn only in mirrored passes.
    levels: Vec<LevelRange>,
}

/// A coarser level of a [`DrawObject`]: its range of the index buffer (after every level 0)
/// and its geometric error.
#[derive(Debug, Clone)]
struct LevelRange {
    indices: std::ops::Range<u32>,
    error_m: f32,
}

/// What one pass drew of the scene, after culling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DrawCounts {
    /// Objects drawn.
    pub objects: u64,
    /// Objects the pass could have drawn (all but its own reflector in a mirrored pass).
    pub objects_total: u64,
    /// Triangles drawn.
    pub triangles: u64,
    /// `draw_indexed` calls issued (adjacent visible objects of one mesh share one).
    pub draw_calls: u64,
    /// Objects drawn at each level of detail (0: full; mirrored passes only go coarser).
    pub lod_objects: [u64; MAX_LOD_LEVELS],
}

/// Counts of several passes together (several reflectors, accum-16's mirrored renders).
impl std::ops::Add for DrawCounts {
    type Output = DrawCounts;
    fn add(self, other: DrawCounts) -> DrawCounts {
        DrawCounts {
            objects: self.objects + other.objects,
            objects_total: self.objects_total + other.objects_total,
            triangles: self.triangles + other.triangles,
            draw_calls: self.draw_calls + other.draw_calls,
            lod_objects: std::array::from_fn(|k| self.lod_objects[k] + other.lod_objects[k]),
        }
    }
}

/// Issues `draw`'s objects that `frustum` keeps (all without one), each at the level `lod`
/// chooses (level 0 without), merging runs of adjacent ranges into one `draw_indexed`, and
/// counts them into `counts`.
fn draw_culled(
    pass: &mut wgpu::RenderPass<'_>,
    draw: &Draw,
    frustum: Option<&Frustum>,
    lod: Option<&MirroredLod>,
    counts: &mut DrawCounts,
) {
    let mut run: Option<std::ops::Range<u32>> = None;
    for object in &draw.objects {
        counts.objects_total += 1;
        if frustum.is_some_and(|f| !f.intersects(&object.bounds)) {
            if let Some(range) = run.take() {
                pass.draw_indexed(range, 0, 0..1);
                counts.draw_calls += 1;
            }
            continue;
        }
        let level = lod.map_or(0, |l| {
            l.level(&object.bounds, object.levels.iter().map(|r| r.error_m))
        });
        let range = match level.checked_sub(1) {
            Some(k) => object.levels[k].indices.clone(),
            None => object.indices.clone(),
        };
        counts.objects += 1;
        counts.lod_objects[level.min(MAX_LOD_LEVELS - 1)] += 1;
        counts.triangles += u64::from((range.end - range.start) / 3);
        run = match run {
            Some(r) if r.end == range.start => Some(r.start..range.end),
            Some(r) => {
                pass.draw_indexed(r, 0, 0..1);
                counts.draw_calls += 1;
                Some(range)
            }
            None => Some(range),
        };
    }
    if let Some(range) = run {
        pass.draw_indexed(range, 0, 0..1);
        counts.draw_calls += 1;
    }
}

/// A scene's buffers' contents and its draws: every mesh's vertices and level-0 indices in
/// the scene's order (the same buffers as without chains), then the chains' extra vertices
/// and coarser levels.
struct Geometry {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    draws: Vec<Draw>,
    reflectors: Vec<SceneReflector>,
}

impl Geometry {
    fn new(scene: &Scene, lod: Option<&SceneLod>) -> Result<Self, RenderError> {
        let mut geometry = Geometry {
            vertices: Vec::new(),
            indices: Vec::new(),
            draws: Vec::new(),
            reflectors: scene
                .reflectors
                .iter()
                .enumerate()
                .map(|(i, r)| SceneReflector {
                    plane: ReflectorPlane {
                        normal: r.plane.normal,
                        offset: r.plane.offset,
                    },
                    bounds: glossy_scene::Aabb::EMPTY,
                    triangles: 0,
                    pbr: scene.reflector_pbr(i),
                })
                .collect(),
        };
        let mut bases = Vec::with_capacity(scene.meshes.len());
        for (i, mesh) in scene.meshes.iter().enumerate() {
            bases.push(geometry.push_mesh(scene, i, mesh)?);
        }
        if let Some(lod) = lod {
            if lod.meshes.len() != scene.meshes.len() {
                return Err(RenderError::Scene(format!(
                    "LOD chains for {} meshes, but the scene has {}",
                    lod.meshes.len(),
                    scene.meshes.len()
                )));
            }
            for (i, mesh) in scene.meshes.iter().enumerate() {
                geometry.push_levels(i, mesh, &lod.meshes[i], bases[i])?;
            }
        }
        Ok(geometry)
    }

    /// Appends mesh `i`'s vertices and indices and its draw; returns its first vertex.
    fn push_mesh(
        &mut self,
        scene: &Scene,
        i: usize,
        mesh: &glossy_scene::Mesh,
    ) -> Result<u32, RenderError> {
        let base = u32::try_from(self.vertices.len())
            .map_err(|_| RenderError::Scene("more than 2^32 vertices".into()))?;
        let start = self.indices.len() as u32;
        self.vertices.extend_from_slice(&mesh.vertices);
        self.indices
            .extend(mesh.indices.iter().map(|&ix| ix + base));
        let mut bounds = glossy_scene::Aabb::EMPTY;
        let objects: Vec<DrawObject> = mesh
            .objects()
            .into_iter()
            .map(|range| {
                let mut object_bounds = glossy_scene::Aabb::EMPTY;
                for &ix in &mesh.indices[range.clone()] {
                    if let Some(v) = mesh.vertices.get(ix as usize) {
                        object_bounds.extend(v.position());
                    }
                }
                bounds.extend_box(&object_bounds);
                DrawObject {
                    indices: start + range.start as u32..start + range.end as u32,
                    bounds: object_bounds,
                    levels: Vec::new(),
                }
            })
            .collect();
        let reflector = scene.reflectors.iter().position(|r| r.mesh == i);
        if let Some(r) = reflector.and_then(|r| self.reflectors.get_mut(r)) {
            r.bounds = bounds;
            r.triangles = mesh.triangle_count() as u64;
        }
        self.draws.push(Draw {
            objects,
            material: mesh.material,
            reflector,
            blended: scene
                .materials
                .get(mesh.material)
                .is_some_and(Material::is_blended),
            center_world: if bounds.is_empty() {
                Vec3::ZERO
            } else {
                bounds.center()
            },
        });
        Ok(base)
    }

    /// Appends mesh `i`'s chains: its extra vertices, then level by level its objects'
    /// ranges (so that neighbouring objects at one level share a draw call). Indices below
    /// the mesh's vertex count are its own vertices (from `base`), the others its extra ones.
    fn push_levels(
        &mut self,
        i: usize,
        mesh: &glossy_scene::Mesh,
        lod: &glossy_scene::lod::MeshLod,
        base: u32,
    ) -> Result<(), RenderError> {
        let draw = &mut self.draws[i];
        if lod.objects.len() != draw.objects.len() {
            return Err(RenderError::Scene(format!(
                "LOD chains for {} objects of mesh `{}`, which has {}",
                lod.objects.len(),
                mesh.name,
                draw.objects.len()
            )));
        }
        let own = mesh.vertices.len() as u32;
        let extra_base = u32::try_from(self.vertices.len())
            .map_err(|_| RenderError::Scene("more than 2^32 vertices".into()))?;
        let count = own as usize + lod.extra_vertices.len();
        self.vertices.extend_from_slice(&lod.extra_vertices);
        let depth = lod
            .objects
            .iter()
            .map(|o| o.levels.len())
            .max()
            .unwrap_or(0);
        for level in 0..depth.min(MAX_LOD_LEVELS - 1) {
            for (object, chain) in draw.objects.iter_mut().zip(&lod.objects) {
                let Some(l) = chain.levels.get(level) else {
                    continue;
                };
                if let Some(&bad) = l.indices.iter().find(|&&ix| ix as usize >= count) {
                    return Err(RenderError::Scene(format!(
                        "a LOD level of mesh `{}` uses vertex {bad} of its {count}",
                        mesh.name
                    )));
                }
                let start = self.indices.len() as u32;
                self.indices.extend(l.indices.iter().map(|&ix| {
                    if ix < own {
                        base + ix
                    } else {
                        extra_base + (ix - own)
                    }
                }));
                object.levels.push(LevelRange {
                    indices: start..self.indices.len() as u32,
                    error_m: l.error_m,
                });
            }
        }
        Ok(())
    }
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
    reflectors: Vec<SceneReflector>,
    /// Levels of the longest chain, level 0 included ([`GpuScene::with_lod`]; 1 without).
    lod_depth: usize,
    /// What the floors reflect where the mirrored scene is empty, and the background
    /// ([`GpuScene::set_environment`]).
    environment: Option<crate::environment::SceneEnvironment>,
    /// The scene's lights, its lighting uniforms (rewritten each frame, as the environment
    /// may change) and group 2.
    lighting: crate::lighting::SceneLighting,
    /// Reflector meshes' materials in the main pass, by material: without the environment
    /// specular, which their glossy reflection supplies.
    reflector_materials: HashMap<usize, wgpu::BindGroup>,
    /// Whether any material has glTF metallic-roughness factors.
    gltf_materials: bool,
    /// Per reflector, its metallic-roughness texture bound for per-pixel roughness.
    floor_textures: Vec<Option<glossy_reflect::FloorTextures>>,
}

/// A reflector of an uploaded scene, in glossy-reflect's terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneReflector {
    /// Its plane.
    pub plane: ReflectorPlane,
    /// World-space bounds of its triangles (empty for a reflector without triangles).
    pub bounds: glossy_scene::Aabb,
    /// Its triangles.
    pub triangles: u64,
    /// Its own glTF material's PBR factors ([`Scene::reflector_pbr`]), which
    /// [`crate::RenderOptions::scene_materials`] may give its reflection.
    pub pbr: Option<glossy_scene::FloorPbr>,
}

impl GpuScene {
    /// Uploads `scene` after checking it fits the device's limits, without levels of detail.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &ScenePipelines,
        scene: &Scene,
    ) -> Result<Self, RenderError> {
        Self::upload(device, queue, pipelines, scene, None)
    }

    /// Uploads `scene` with the level-of-detail chains `lod` ([`glossy_scene::lod`]) for its
    /// mirrored passes ([`crate::reflection_lod`]); the main pass draws the full scene.
    pub fn with_lod(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &ScenePipelines,
        scene: &Scene,
        lod: &SceneLod,
    ) -> Result<Self, RenderError> {
        Self::upload(device, queue, pipelines, scene, Some(lod))
    }

    fn upload(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &ScenePipelines,
        scene: &Scene,
        lod: Option<&SceneLod>,
    ) -> Result<Self, RenderError> {
        scene
            .validate()
            .map_err(|e| RenderError::Scene(e.to_string()))?;
        let Geometry {
            vertices,
            indices,
            draws,
            reflectors,
        } = Geometry::new(scene, lod)?;
        let lod_depth = lod.map_or(1, |l| l.depth().min(MAX_LOD_LEVELS));
        let (vertex_buffer, index_buffer) = upload_geometry(device, vertices, indices)?;

        // llvmpipe hangs in some frames with anisotropic filtering (issue 25): 1 there.
        let anisotropy = crate::driver::scene_anisotropy(&device.adapter_info())?;
        let binder = MaterialBinder::new(device, queue, pipelines, scene, anisotropy)?;
        let materials = scene
            .materials
            .iter()
            .map(|m| binder.bind(m, false))
            .collect();
        let reflector_materials = binder.reflector_materials(&scene.materials, &draws);
        let black_floor = binder.bind(
            &Material {
                name: "floor without texture".into(),
                base_color_factor: [0.0, 0.0, 0.0, 1.0],
                unlit: true,
                ..Material::default()
            },
            false,
        );
        let lighting = crate::lighting::SceneLighting::new(device, pipelines, &scene.lights);
        let floor_textures = upload_floor_textures(device, queue, scene, anisotropy)?;
        Ok(Self {
            floor_textures,
            vertices: vertex_buffer,
            indices: index_buffer,
            draws,
            materials,
            black_floor,
            triangles: scene.triangle_count() as u64,
            reflectors,
            lod_depth,
            environment: None,
            lighting,
            reflector_materials,
            gltf_materials: scene
                .materials
                .iter()
                .any(|m| m.metallic_roughness.is_some()),
        })
    }

    /// Writes this frame's lighting uniforms (the lights, and the environment's irradiance
    /// where it has one); the renderer calls it before recording a frame.
    pub fn prepare_lighting(&self, queue: &wgpu::Queue) {
        let irradiance = self.environment.as_ref().map(|e| &e.irradiance);
        self.lighting.write(queue, irradiance);
    }

    /// Whether the scene draws with the metallic-roughness model: it has glTF materials and
    /// lights or an environment.
    fn physical(&self) -> bool {
        self.gltf_materials && (self.lighting.has_lights() || self.environment.is_some())
    }

    /// Binds groups 2 and 3: the lighting and the environment map (a black stand-in without
    /// one, which the lighting uniforms then say not to read).
    fn bind_lighting(&self, pass: &mut wgpu::RenderPass<'_>, pipelines: &ScenePipelines) {
        pass.set_bind_group(2, self.lighting.bind_group(), &[]);
        let map = self.environment.as_ref().map(|e| e.map.bind_group());
        pass.set_bind_group(3, map.unwrap_or(&pipelines.no_environment), &[]);
    }

    /// Triangles of the whole scene.
    pub fn triangles(&self) -> u64 {
        self.triangles
    }

    /// Sets what the scene's floors reflect where their mirrored scene is empty, and what the
    /// main pass shows behind the scene (`None`: nothing reflected there, and the plain
    /// background colour, as before environments existed).
    pub fn set_environment(&mut self, environment: Option<crate::environment::SceneEnvironment>) {
        self.environment = environment;
    }

    /// The scene's environment, if it has one.
    pub fn environment(&self) -> Option<&crate::environment::SceneEnvironment> {
        self.environment.as_ref()
    }

    /// The scene's environment, to change its intensity or rotation.
    pub fn environment_mut(&mut self) -> Option<&mut crate::environment::SceneEnvironment> {
        self.environment.as_mut()
    }

    /// Levels of detail of the longest chain, level 0 included: 1 for a scene uploaded
    /// without chains ([`GpuScene::new`]).
    pub fn lod_depth(&self) -> usize {
        self.lod_depth
    }

    /// Reflector `index`'s metallic-roughness texture for per-pixel roughness, if it has one.
    pub fn floor_textures(&self, index: usize) -> Option<&glossy_reflect::FloorTextures> {
        self.floor_textures.get(index)?.as_ref()
    }

    /// The scene's reflectors, in the scene's order.
    pub fn reflectors(&self) -> &[SceneReflector] {
        &self.reflectors
    }

    /// Triangles of reflector `index`'s mirrored pass (a reflector is not drawn into its own
    /// mirror).
    pub fn reflected_triangles(&self, index: usize) -> u64 {
        self.triangles - self.reflectors.get(index).map_or(0, |r| r.triangles)
    }

    /// The draws in drawing order for an eye at `eye_world`: the opaque ones as the scene
    /// lists them, then the blended ones from the farthest to the nearest.
    fn ordered(&self, eye_world: Vec3) -> impl Iterator<Item = &Draw> {
        let mut blended: Vec<&Draw> = self.draws.iter().filter(|d| d.blended).collect();
        blended.sort_by(|a, b| {
            let distance = |d: &Draw| d.center_world.distance_squared(eye_world);
            distance(b).total_cmp(&distance(a))
        });
        self.draws.iter().filter(|d| !d.blended).chain(blended)
    }

    /// Draws the scene in the main pass, seen from `eye_world` (the blended meshes' order):
    /// reflector `i` with stencil reference `stencil_references[i]` (0 past the slice's end:
    /// no mask), everything else with 0; objects outside `frustum` are skipped.
    #[allow(clippy::too_many_arguments)]
    pub fn draw_main(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &ScenePipelines,
        view: &wgpu::BindGroup,
        eye_world: Vec3,
        floor_texture: bool,
        stencil_references: &[u32],
        frustum: Option<&Frustum>,
    ) -> DrawCounts {
        let set = pipelines.set(self.physical());
        pass.set_pipeline(&set.main);
        pass.set_bind_group(0, view, &[]);
        self.bind_lighting(pass, pipelines);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        let mut counts = DrawCounts::default();
        let mut blending = false;
        for draw in self.ordered(eye_world) {
            if draw.blended && !blending {
                pass.set_pipeline(&set.main_blend);
                blending = true;
            }
            let material = match draw.reflector {
                Some(_) if !floor_texture => &self.black_floor,
                Some(_) => self
                    .reflector_materials
                    .get(&draw.material)
                    .unwrap_or(&self.materials[draw.material]),
                None => &self.materials[draw.material],
            };
            let reference = draw
                .reflector
                .and_then(|r| stencil_references.get(r).copied())
                .unwrap_or(0);
            pass.set_stencil_reference(reference);
            pass.set_bind_group(1, material, &[]);
            draw_culled(pass, draw, frustum, None, &mut counts);
        }
        counts
    }

    /// Draws everything but reflector `reflector` (where `Some`) into its mirrored pass (the
    /// other reflectors show as plain surfaces); objects outside `frustum`
    /// (in world space, unmirrored: the mirrored view's volume through
    /// `view.clip_from_world`) are skipped, the others drawn at the level `lod` chooses
    /// (level 0 without, or where the scene was uploaded without chains).
    #[allow(clippy::too_many_arguments)]
    pub fn draw_reflected(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &ScenePipelines,
        view_bind_group: &wgpu::BindGroup,
        view: &ReflectedView,
        reflector: Option<usize>,
        frustum: Option<&Frustum>,
        lod: Option<&MirroredLod>,
    ) -> DrawCounts {
        debug_assert_eq!(view.front_face, wgpu::FrontFace::Cw);
        let set = pipelines.set(self.physical());
        pass.set_pipeline(&set.reflected);
        pass.set_bind_group(0, view_bind_group, &[]);
        self.bind_lighting(pass, pipelines);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        // Drawing the unmirrored geometry through the mirrored camera is the same as seeing
        // it from the mirrored eye: that is the blended meshes' sort key here.
        let mirrored_eye = view.reflected_from_world.transform_point3(view.eye_world);
        let mut counts = DrawCounts::default();
        let mut blending = false;
        let drawn = |d: &&Draw| reflector.is_none() || d.reflector != reflector;
        for draw in self.ordered(mirrored_eye).filter(drawn) {
            if draw.blended && !blending {
                // Coverage of every blended mesh first (see `reflected_coverage`); not
                // counted, it draws the blended objects a second time.
                pass.set_pipeline(&set.reflected_coverage);
                let mut coverage = DrawCounts::default();
                for d in self.draws.iter().filter(|d| d.blended).filter(drawn) {
                    pass.set_bind_group(1, &self.materials[d.material], &[]);
                    draw_culled(pass, d, frustum, lod, &mut coverage);
                }
                pass.set_pipeline(&set.reflected_blend);
                blending = true;
            }
            pass.set_bind_group(1, &self.materials[draw.material], &[]);
            draw_culled(pass, draw, frustum, lod, &mut counts);
        }
        counts
    }
}

/// The scene's vertex and index buffers, after checking they fit the device.
fn upload_geometry(
    device: &wgpu::Device,
    mut vertices: Vec<Vertex>,
    mut indices: Vec<u32>,
) -> Result<(wgpu::Buffer, wgpu::Buffer), RenderError> {
    let limits = device.limits();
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
    Ok((vertex_buffer, index_buffer))
}

/// A scene's uploaded textures and samplers, from which its materials' bind groups are made.
struct MaterialBinder<'a> {
    device: &'a wgpu::Device,
    pipelines: &'a ScenePipelines,
    textures: Vec<wgpu::TextureView>,
    white: wgpu::TextureView,
    black: wgpu::TextureView,
    samplers: HashMap<Sampler, wgpu::Sampler>,
    default_sampler: wgpu::Sampler,
}

impl<'a> MaterialBinder<'a> {
    /// Uploads every texture of `scene` (after checking it fits the device) and makes the
    /// samplers its materials name.
    fn new(
        device: &'a wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: &'a ScenePipelines,
        scene: &Scene,
        anisotropy: u16,
    ) -> Result<Self, RenderError> {
        let mut samplers: HashMap<Sampler, wgpu::Sampler> = HashMap::new();
        for m in &scene.materials {
            for key in [m.base_color_sampler, m.emissive_sampler] {
                samplers
                    .entry(key)
                    .or_insert_with(|| create_sampler(device, &key, anisotropy));
            }
        }
        let default_sampler = create_sampler(device, &Sampler::default(), anisotropy);
        let max_side = device.limits().max_texture_dimension_2d;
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
        let black = upload_texture(
            device,
            queue,
            &glossy_scene::solid_color_texture("black", [0, 0, 0, 255]),
        );
        Ok(Self {
            device,
            pipelines,
            textures,
            white,
            black,
            samplers,
            default_sampler,
        })
    }

    /// The bind group of `material`; `reflector`: drawn as a reflector in the main pass.
    fn bind(&self, material: &Material, reflector: bool) -> wgpu::BindGroup {
        let base = pick(&self.textures, material.base_color_texture, &self.white);
        // Without an emissive texture the emission is the factor alone (times white).
        let no_emissive_texture = if material.is_emissive() {
            &self.white
        } else {
            &self.black
        };
        let emissive = pick(
            &self.textures,
            material.emissive_texture,
            no_emissive_texture,
        );
        let sampler = |key| self.samplers.get(key).unwrap_or(&self.default_sampler);
        let buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&material.name),
                contents: bytemuck::bytes_of(&MaterialUniforms::new(material, reflector)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&material.name),
            layout: &self.pipelines.material_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(base),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(sampler(&material.base_color_sampler)),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(emissive),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(sampler(&material.emissive_sampler)),
                },
            ],
        })
    }

    /// The reflector draws' materials as bound in the main pass, by material index.
    fn reflector_materials(
        &self,
        materials: &[Material],
        draws: &[Draw],
    ) -> HashMap<usize, wgpu::BindGroup> {
        let mut bound = HashMap::new();
        for draw in draws.iter().filter(|d| d.reflector.is_some()) {
            if let Some(material) = materials.get(draw.material) {
                bound
                    .entry(draw.material)
                    .or_insert_with(|| self.bind(material, true));
            }
        }
        bound
    }
}

/// Texture `index` of the scene's uploaded `textures`, or `fallback` without one.
fn pick<'a>(
    textures: &'a [wgpu::TextureView],
    index: Option<usize>,
    fallback: &'a wgpu::TextureView,
) -> &'a wgpu::TextureView {
    index.and_then(|t| textures.get(t)).unwrap_or(fallback)
}

/// A wgpu sampler for a material's [`Sampler`]. Anisotropic filtering (`anisotropy`, from
/// [`crate::driver::scene_anisotropy`]: 8x where the driver is sound, as before samplers were
/// read) only where every filter is linear: wgpu requires that.
fn create_sampler(device: &wgpu::Device, key: &Sampler, anisotropy: u16) -> wgpu::Sampler {
    let address = |wrap: Wrap| match wrap {
        Wrap::Repeat => wgpu::AddressMode::Repeat,
        Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
        Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
    };
    let filter = |f: Filter| match f {
        Filter::Nearest => wgpu::FilterMode::Nearest,
        Filter::Linear => wgpu::FilterMode::Linear,
    };
    let mipmap_filter = match key.mipmap_filter {
        Some(Filter::Linear) => wgpu::MipmapFilterMode::Linear,
        _ => wgpu::MipmapFilterMode::Nearest,
    };
    let trilinear = key.mag_filter == Filter::Linear
        && key.min_filter == Filter::Linear
        && key.mipmap_filter == Some(Filter::Linear);
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("scene material"),
        address_mode_u: address(key.wrap_u),
        address_mode_v: address(key.wrap_v),
        address_mode_w: wgpu::AddressMode::Repeat,
        mag_filter: filter(key.mag_filter),
        min_filter: filter(key.min_filter),
        mipmap_filter,
        // Without mipmaps (glTF minFilter NEAREST or LINEAR) only level 0 is read.
        lod_max_clamp: if key.mipmap_filter.is_some() {
            32.0
        } else {
            0.0
        },
        anisotropy_clamp: if trilinear { anisotropy } else { 1 },
        ..Default::default()
    })
}

fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &glossy_scene::Texture,
) -> wgpu::TextureView {
    upload_texture_as(device, queue, texture, wgpu::TextureFormat::Rgba8UnormSrgb)
}

/// Every reflector's metallic-roughness texture and normal map where it has them and they map
/// onto its plane ([`Scene::floor_texture_map`]; the CLI warns where they do not), uploaded as
/// linear data and bound for glossy-reflect's per-pixel roughness and normals.
fn upload_floor_textures(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    scene: &Scene,
    anisotropy: u16,
) -> Result<Vec<Option<glossy_reflect::FloorTextures>>, RenderError> {
    let mut floors = Vec::with_capacity(scene.reflectors.len());
    for index in 0..scene.reflectors.len() {
        let floor = match scene.floor_texture_map(index).ok().flatten() {
            Some(map) => Some(bind_floor_textures(device, queue, scene, &map, anisotropy)?),
            None => None,
        };
        floors.push(floor);
    }
    Ok(floors)
}

/// One reflector's textures bound for glossy-reflect: a floor with a normal map and no
/// metallic-roughness texture gets a white one (the factors everywhere).
fn bind_floor_textures(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    scene: &Scene,
    map: &glossy_scene::FloorTextureMap,
    anisotropy: u16,
) -> Result<glossy_reflect::FloorTextures, RenderError> {
    let linear = |m: &glossy_scene::MappedTexture| {
        let texture = &scene.textures[m.texture];
        (
            upload_texture_as(device, queue, texture, wgpu::TextureFormat::Rgba8Unorm),
            create_sampler(device, &m.sampler, anisotropy),
        )
    };
    let white = glossy_scene::solid_color_texture("floor factors", [255, 255, 255, 255]);
    let (mr_view, mr_sampler) = match &map.metallic_roughness {
        Some(m) => linear(m),
        None => (
            upload_texture_as(device, queue, &white, wgpu::TextureFormat::Rgba8Unorm),
            create_sampler(device, &Sampler::default(), anisotropy),
        ),
    };
    let normal = map
        .normal
        .map(|(m, scale)| (linear(&m), m.uv_from_world, scale));
    let label = map
        .metallic_roughness
        .or(map.normal.map(|(m, _)| m))
        .map_or("floor textures", |m| {
            scene.textures[m.texture].name.as_str()
        });
    glossy_reflect::FloorTextures::new(
        device,
        &glossy_reflect::FloorTexturesDescriptor {
            label,
            metallic_roughness: &mr_view,
            sampler: &mr_sampler,
            uv_from_world: map
                .metallic_roughness
                .map_or([[0.0; 4]; 2], |m| m.uv_from_world),
            roughness_range: map.roughness_range,
            metallic_range: map.metallic_range,
            normal: normal
                .as_ref()
                .map(
                    |((view, sampler), uv_from_world, scale)| glossy_reflect::FloorNormalMap {
                        view,
                        sampler,
                        uv_from_world: *uv_from_world,
                        scale: *scale,
                    },
                ),
        },
    )
    .map_err(|e| RenderError::Scene(format!("floor texture `{label}`: {e}")))
}

/// Uploads `texture` with its mip chain in `format`: sRGB colour (the chain averages linear
/// light) or linear data (the chain averages the bytes).
fn upload_texture_as(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &glossy_scene::Texture,
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    let mips = if format.is_srgb() {
        texture.mip_chain()
    } else {
        texture.linear_mip_chain()
    };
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
        format,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn material_uniforms_match_the_wgsl() {
        let (span, offsets) =
            crate::layout_check::wgsl_layout(&scene_shader(true), "MaterialUniforms");
        assert_eq!(span, size_of::<MaterialUniforms>());
        let expected = [
            ("base_color_factor", 0),
            ("emissive_factor", 16),
            ("flags", 32),
            ("base_uv_row0", 48),
            ("base_uv_row1", 64),
            ("emissive_uv_row0", 80),
            ("emissive_uv_row1", 96),
            ("pbr", 112),
        ];
        let expected: Vec<(String, u32)> =
            expected.iter().map(|(n, o)| (n.to_string(), *o)).collect();
        assert_eq!(offsets, expected);
        crate::layout_check::assert_uniform_layout!(
            ViewUniforms,
            &scene_shader(false),
            "ViewUniforms",
            [clip_from_world, clip_plane, light_dir]
        );
    }
}
