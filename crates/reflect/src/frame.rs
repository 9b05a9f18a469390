//! Per-frame half of a glossy reflector: the reflection targets, the uniforms, the cached plane
//! fit; and the [`PreparedFrame`] that [`ReflectionFrame::prepare`] returns, whose `record`
//! methods encode the passes in the paper's order (recording needs a prepared frame by type,
//! not by a runtime check).

use crate::environment::EnvironmentMap;
use crate::floor_textures::FloorTextures;
use crate::ggx::{GgxFrame, GgxInputs};
use crate::record::PreparedFrame;
use crate::view::{CameraView, ClipMethod, DepthConvention, ReflectedView, ReflectorPlane};
use crate::{
    Attenuation, FloorMask, GgxMaterial, GlossyReflector, PaperModel, ReflectError,
    ReflectionModel, MAX_PLANES, REFLECTION_DEPTH_FORMAT,
};
use glam::{Mat4, Vec3};
use glossy_optics::{
    fit_planes, OpticsParams, PlaneFit, PlaneOrientation, EYE_HEIGHT_REFIT_RATIO, FOLD_HEIGHT_M,
};
// std::time::Instant panics on wasm32; web-time is it on native and the browser clock there.
use web_time::Instant;

/// Keep in sync with `PlaneUniforms` in attenuation.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct PlaneUniforms {
    clip_from_world: [[f32; 4]; 4],
    origin_world: [f32; 4],
    forward_world: [f32; 4],
    side_world: [f32; 4],
    normal_world: [f32; 4],
}
const _: () = assert!(size_of::<PlaneUniforms>() == 128);

/// Keep in sync with `AnalyticUniforms` in analytic.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct AnalyticUniforms {
    world_from_clip: [[f32; 4]; 4],
    eye_world: [f32; 4],
    forward_world: [f32; 4],
    plane: [f32; 4],
    params: [f32; 4],
    target_size: [f32; 4],
}
const _: () = assert!(size_of::<AnalyticUniforms>() == 144);

/// Keep in sync with `BlurUniforms` in blur.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct BlurUniforms {
    texel_uv: [f32; 4],
}
const _: () = assert!(size_of::<BlurUniforms>() == 16);

/// Keep in sync with `CompositeUniforms` in composite.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CompositeUniforms {
    params: [f32; 4],
}
const _: () = assert!(size_of::<CompositeUniforms>() == 16);

/// Keep in sync with `MaskUniforms` in composite.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MaskUniforms {
    world_from_clip: [[f32; 4]; 4],
    plane: [f32; 4],
    eye_world: [f32; 4],
    params: [f32; 4],
}
const _: () = assert!(size_of::<MaskUniforms>() == 112);

/// Keep in sync with `CompositeEnvironmentUniforms` in composite.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CompositeEnvironmentUniforms {
    world_from_clip: [[f32; 4]; 4],
    plane: [f32; 4],
    params: [f32; 4],
}
const _: () = assert!(size_of::<CompositeEnvironmentUniforms>() == 96);

/// One attenuation plane as the vertex shader reads it: slope, height (m), opacity, padding.
type PlaneInstance = [f32; 4];
/// Vertices of one attenuation plane (attenuation.wgsl draws four triangles).
pub(crate) const VERTICES_PER_PLANE: u32 = 12;

/// What [`ReflectionFrame::prepare`] needs each frame: every input of a reflection, none of
/// them sticky.
#[derive(Clone, Copy, Debug)]
pub struct FrameInputs<'a> {
    /// The camera of the main pass, with a finite [0, 1]-depth projection (glam's
    /// `perspective_rh`): the mirrored view is built from it.
    pub camera: CameraView,
    /// How the main pass's depth buffer was written with that camera (what
    /// [`FloorMask::Depth`] reads): [`DepthConvention::Standard`] for the camera's own
    /// projection, or reversed z (Bevy's default) with the same near plane and field of view.
    pub depth: DepthConvention,
    /// The reflecting plane.
    pub plane: ReflectorPlane,
    /// Size of the main pass's colour target in pixels.
    pub output_size: [u32; 2],
    /// The reflection model and its settings.
    pub model: ReflectionModel,
    /// How the caller clips geometry below the plane in its mirrored pass.
    pub clip_method: ClipMethod,
    /// What the floor reflects where the mirrored scene holds nothing (docs/environment.md):
    /// the GGX filter's term, or the paper model's in the composite. `None` reflects nothing
    /// there, as before the term existed.
    pub environment: Option<&'a EnvironmentMap>,
    /// The floor's metallic-roughness texture for per-pixel roughness and metalness (GGX
    /// model with a non-zero alpha; docs/materials.md). `None` is the material's constant
    /// factors, with the filter that ran before textures existed.
    pub floor_textures: Option<&'a FloorTextures>,
    /// The stencil value this floor was drawn with in the main pass, which the composite keeps
    /// under [`FloorMask::Stencil`] (within its mask's `write_mask` bits; several reflectors
    /// in one main pass each have their own: [`crate::ReflectorSet`]). Unused by
    /// [`FloorMask::Depth`].
    pub stencil_reference: u32,
    /// Colour the reflection buffer is cleared to, premultiplied by alpha. Alpha is coverage:
    /// with alpha 0 (transparent black, [`FrameInputs::NO_BACKGROUND`]) places without
    /// mirrored geometry are holes that the composite fills from their neighbours; with alpha
    /// 1 the colour is reflected as a sky would be.
    pub background: wgpu::Color,
}

impl FrameInputs<'_> {
    /// The background that reflects nothing where the mirrored scene is empty.
    pub const NO_BACKGROUND: wgpu::Color = wgpu::Color::TRANSPARENT;
}

/// What the reflector did in the last prepared frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Reflection buffer size in pixels.
    pub reflection_size: [u32; 2],
    /// Attenuation planes drawn (0 unless the attenuation is `Planes`).
    pub planes: u32,
    /// Triangles the reflector itself draws (planes and full-screen passes), not the scene's.
    pub triangles: u64,
    /// CPU time of the plane fit (paper model) or of the lobe table (GGX model) in milliseconds
    /// when this frame had to recompute it; `None` when the cached one was reused.
    pub plane_fit_ms: Option<f64>,
    /// Gain applied in the composite (the planes' base gain, else 1).
    pub gain: f32,
}

/// Where the attenuation planes of the last prepared frame lie in the world (the placement
/// attenuation.wgsl draws them with): plane `h = max(slope d + height, fold_height_m)` of a
/// fit is the surface through `origin_world + forward_world d + side_world s +
/// normal_world h` for `|d|, |s| <= extent_m`, seen through the mirrored camera. For the
/// real camera, the same surface lies at `- normal_world h`, below the reflector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttenuationPlacement {
    /// The eye projected onto the reflector, world metres.
    pub origin_world: Vec3,
    /// Horizontal unit view direction (the slice's `d` axis).
    pub forward_world: Vec3,
    /// Horizontal unit direction across the view.
    pub side_world: Vec3,
    /// Unit reflector normal (the slice's `h` axis).
    pub normal_world: Vec3,
    /// Height the planes are folded onto where they would rise above the reflector, metres.
    pub fold_height_m: f32,
    /// Half extent of the drawn planes along `d` and across, metres.
    pub extent_m: f32,
}

/// Textures of one reflection buffer size, and the bind groups that read them.
#[derive(Debug)]
pub struct ReflectionTargets {
    pub(crate) size: [u32; 2],
    /// Levels 1.. of the colour's mip chain: the level to render and the bind group that
    /// samples the level above it (GGX model).
    pub(crate) mip_chain: Vec<(wgpu::TextureView, wgpu::BindGroup)>,
    pub(crate) ggx_filter: wgpu::BindGroup,
    pub(crate) color: wgpu::TextureView,
    pub(crate) depth: wgpu::TextureView,
    pub(crate) blurred: wgpu::TextureView,
    pub(crate) blur_source: wgpu::BindGroup,
    pub(crate) composite_sharp: wgpu::BindGroup,
    pub(crate) composite_blurred: wgpu::BindGroup,
    pub(crate) analytic: wgpu::BindGroup,
}

impl ReflectionTargets {
    /// Size in pixels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }
    /// The reflection colour target (of [`GlossyReflector::reflection_color_format`]); the
    /// mirrored scene goes here.
    pub fn color_view(&self) -> &wgpu::TextureView {
        &self.color
    }
    /// The reflection depth target ([`REFLECTION_DEPTH_FORMAT`]).
    pub fn depth_view(&self) -> &wgpu::TextureView {
        &self.depth
    }
    /// The blurred reflection (paper model), or the GGX model's filtered one.
    pub fn blurred_view(&self) -> &wgpu::TextureView {
        &self.blurred
    }
}

/// The uniform buffers that the targets' bind groups read.
#[derive(Debug)]
struct TargetBuffers {
    analytic: wgpu::Buffer,
    blur: wgpu::Buffer,
    composite: wgpu::Buffer,
}

/// What a plane fit depends on, but the eye height: `A` is a function of distance and height in
/// units of the eye height, so a fit is scaled to a new eye height rather than redone
/// ([`PlaneFit::scaled_to_eye_height`]) while the height stays within
/// [`EYE_HEIGHT_REFIT_RATIO`] of the one it was made for.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FitKey {
    /// The parameters with `eye_height_m` set to 1.
    params: OpticsParams,
    count: u32,
    orientation: PlaneOrientation,
    domain: glossy_optics::FitDomain,
}

/// Per-frame state of one reflector: create with [`GlossyReflector::create_frame`], call
/// [`prepare`](Self::prepare) once a frame, then [`recorder`](Self::recorder) with what it
/// returns, and [`ReflectionRecorder::record`](crate::ReflectionRecorder::record) (or its steps).
#[derive(Debug)]
pub struct ReflectionFrame {
    plane_uniforms: wgpu::Buffer,
    pub(crate) plane_instances: wgpu::Buffer,
    pub(crate) planes_bind_group: wgpu::BindGroup,
    buffers: TargetBuffers,
    pub(crate) mask_uniforms: wgpu::Buffer,
    /// The paper model's environment term in the composite (composite.wgsl).
    pub(crate) composite_environment: wgpu::Buffer,
    pub(crate) targets: ReflectionTargets,
    /// The fit as made, at its own eye height.
    fit: Option<(FitKey, PlaneFit)>,
    /// That fit scaled to the last prepared frame's eye height: what the planes' instances hold.
    placed_fit: Option<PlaneFit>,
    pub(crate) model: ReflectionModel,
    pub(crate) background: wgpu::Color,
    /// The environment's bind group of the last prepare, if it had one.
    pub(crate) environment: Option<wgpu::BindGroup>,
    /// The floor textures' bind group of the last prepare, if it filtered with them, and
    /// whether they hold a normal map.
    pub(crate) floor_textures: Option<(wgpu::BindGroup, crate::ggx::FloorTexturing)>,
    pub(crate) stats: FrameStats,
    placement: Option<AttenuationPlacement>,
    pub(crate) ggx: GgxFrame,
    pub(crate) stencil_reference: u32,
    /// How many times [`prepare`](Self::prepare) succeeded: a [`PreparedFrame`] records only
    /// on the frame state it was prepared with.
    pub(crate) generation: u64,
}

/// Where [`ReflectionRecorder::record`](crate::ReflectionRecorder::record) writes GPU timestamps: the beginning and end of the `k`-th
/// pass of [`PreparedFrame::recorded_passes`] at `first_index + 2 k` and `+ 1`.
#[derive(Clone, Copy, Debug)]
pub struct PassTimestamps<'a> {
    /// A timestamp query set with at least `first_index + 2 * recorded_passes().len()` queries.
    pub query_set: &'a wgpu::QuerySet,
    /// Index of the first query to use.
    pub first_index: u32,
}

/// The passes of a reflection, in recording order. The paper model runs `Reflected`,
/// `Attenuation`, `Blur`, `Composite`; the GGX model `Reflected`, `MipChain`, `Filter`,
/// `Composite` ([`PreparedFrame::recorded_passes`] says which for the prepared settings).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReflectionPass {
    /// The caller's scene, mirrored.
    Reflected,
    /// Attenuation planes or the analytic attenuation (paper model).
    Attenuation,
    /// The 4x4 blur (paper model).
    Blur,
    /// The coverage-premultiplied mip chain of the reflection (GGX model; one render pass per
    /// level, timed as one).
    MipChain,
    /// The GGX lobe filter (GGX model).
    Filter,
    /// Upscale and add into the stencil mask.
    Composite,
}

impl ReflectionPass {
    /// Every pass in recording order.
    pub const ALL: [ReflectionPass; 6] = [
        ReflectionPass::Reflected,
        ReflectionPass::Attenuation,
        ReflectionPass::Blur,
        ReflectionPass::MipChain,
        ReflectionPass::Filter,
        ReflectionPass::Composite,
    ];
    /// A short name (`reflected`, `attenuation`, `blur`, `mips`, `filter`, `composite`).
    pub fn name(self) -> &'static str {
        match self {
            ReflectionPass::Reflected => "reflected",
            ReflectionPass::Attenuation => "attenuation",
            ReflectionPass::Blur => "blur",
            ReflectionPass::MipChain => "mips",
            ReflectionPass::Filter => "filter",
            ReflectionPass::Composite => "composite",
        }
    }
}

fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn mat(m: Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

impl ReflectionFrame {
    pub(crate) fn new(device: &wgpu::Device, reflector: &GlossyReflector) -> Self {
        let plane_uniforms =
            uniform_buffer(device, "glossy plane uniforms", size_of::<PlaneUniforms>());
        let plane_instances = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glossy plane instances"),
            size: (MAX_PLANES as usize * size_of::<PlaneInstance>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let planes_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glossy attenuation planes"),
            layout: &reflector.planes_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: plane_uniforms.as_entire_binding(),
            }],
        });
        let buffers = TargetBuffers {
            analytic: uniform_buffer(
                device,
                "glossy analytic uniforms",
                size_of::<AnalyticUniforms>(),
            ),
            blur: uniform_buffer(device, "glossy blur uniforms", size_of::<BlurUniforms>()),
            composite: uniform_buffer(
                device,
                "glossy composite uniforms",
                size_of::<CompositeUniforms>(),
            ),
        };
        let ggx = GgxFrame::new(device);
        // One texel until the first prepare sizes them.
        let targets = Self::create_targets(device, reflector, [1, 1], &buffers, &ggx);
        Self {
            plane_uniforms,
            plane_instances,
            planes_bind_group,
            buffers,
            targets,
            fit: None,
            placed_fit: None,
            model: ReflectionModel::default(),
            background: FrameInputs::NO_BACKGROUND,
            environment: None,
            floor_textures: None,
            stats: FrameStats::default(),
            placement: None,
            mask_uniforms: uniform_buffer(
                device,
                "glossy depth mask uniforms",
                size_of::<MaskUniforms>(),
            ),
            composite_environment: uniform_buffer(
                device,
                "glossy composite environment uniforms",
                size_of::<CompositeEnvironmentUniforms>(),
            ),
            ggx,
            stencil_reference: 0,
            generation: 0,
        }
    }

    /// The current targets (one texel before the first [`prepare`](Self::prepare)).
    pub fn targets(&self) -> &ReflectionTargets {
        &self.targets
    }

    /// Statistics of the last prepared frame.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// The model of the last prepared frame (which passes it records follows from it:
    /// [`PreparedFrame::recorded_passes`]).
    pub fn model(&self) -> &ReflectionModel {
        &self.model
    }

    /// The paper model's settings of the last prepared frame, if it ran that model.
    pub(crate) fn paper(&self) -> Option<&PaperModel> {
        match &self.model {
            ReflectionModel::Paper(paper) => Some(paper),
            ReflectionModel::Ggx(_) => None,
        }
    }

    /// Where the planes of [`plane_fit`](Self::plane_fit) were placed in the last prepared
    /// frame, when the attenuation is `Planes` (for drawing them, e.g. a viewer's debug view).
    pub fn attenuation_placement(&self) -> Option<AttenuationPlacement> {
        match self.paper()?.attenuation {
            Attenuation::Planes { .. } => self.placement,
            _ => None,
        }
    }

    /// The plane fit in use, when the attenuation is `Planes`: scaled to the last prepared
    /// frame's eye height (its `params.eye_height_m`), as the planes were drawn.
    pub fn plane_fit(&self) -> Option<&PlaneFit> {
        match self.paper()?.attenuation {
            Attenuation::Planes { .. } => self.placed_fit.as_ref(),
            _ => None,
        }
    }

    /// Validates the inputs, (re)creates targets for the output size, refits the attenuation
    /// planes when a parameter changed or the eye height moved beyond
    /// [`EYE_HEIGHT_REFIT_RATIO`] of the fit's (else scales the fit to it), and uploads this
    /// frame's uniforms.
    /// Returns the prepared frame: the mirrored view the caller draws its scene with
    /// ([`PreparedFrame::view`]) and the methods that record the passes.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &GlossyReflector,
        inputs: &FrameInputs<'_>,
    ) -> Result<PreparedFrame, ReflectError> {
        // A constant texture is the constant material it multiplies out to; per-pixel
        // roughness only where the floor is rough at all (alpha 0 is every texel's factor).
        let (model, textures) = match (inputs.model, inputs.floor_textures) {
            (ReflectionModel::Ggx(ggx), Some(t)) if ggx.gathers() && !ggx.debug_footprint => {
                match t.constant_material(&ggx) {
                    Some(constant) if constant.coat.factor == 0.0 => {
                        (ReflectionModel::Ggx(constant), None)
                    }
                    _ => (inputs.model, Some(t)),
                }
            }
            // A coat needs the textured filter (two lobes from the roughness table): an
            // untextured floor binds the reflector's white texture, its factors everywhere.
            (ReflectionModel::Ggx(ggx), None) if ggx.coat.factor > 0.0 && !ggx.debug_footprint => {
                (inputs.model, Some(reflector.ggx.untextured(device, queue)))
            }
            (model, _) => (model, None),
        };
        model.validate()?;
        if let FloorMask::Stencil(mask) = reflector.descriptor.floor_mask {
            let reference = inputs.stencil_reference;
            if reference > 0xff || reference & !mask.write_mask != 0 {
                return Err(ReflectError::OutOfRange {
                    field: "FrameInputs::stencil_reference",
                    value: reference.to_string(),
                    range: format!("0..=255 within the write mask {:#04x}", mask.write_mask),
                });
            }
        }
        let max = device.limits().max_texture_dimension_2d;
        let [width, height] = inputs.output_size;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(ReflectError::InvalidSize { width, height, max });
        }
        let plane = inputs.plane.validated()?;
        let view = ReflectedView::new(&inputs.camera, &plane, inputs.clip_method)?;
        let size = match (&model, textures) {
            (ReflectionModel::Ggx(ggx), Some(t)) => {
                // The smoothest texel sizes the buffer, as a floor of that alpha would, and a
                // coat's lobe counts as one more.
                let coat = if ggx.coat.factor > 0.0 {
                    ggx.coat.alpha
                } else {
                    1.0
                };
                let smoothest = GgxMaterial {
                    alpha: t.smoothest_alpha(ggx).min(coat),
                    ..*ggx
                };
                ReflectionModel::Ggx(smoothest).reflection_size(inputs.output_size)
            }
            _ => model.reflection_size(inputs.output_size),
        };
        if self.targets.size != size {
            self.targets = Self::create_targets(device, reflector, size, &self.buffers, &self.ggx);
        }
        let (stats, placement) = match &model {
            ReflectionModel::Paper(paper) => {
                self.prepare_paper(queue, paper, &plane, &view, inputs, size)?
            }
            ReflectionModel::Ggx(ggx) => {
                let prepared = self.ggx.prepare(
                    device,
                    queue,
                    &GgxInputs {
                        camera: &inputs.camera,
                        view: &view,
                        plane: &plane,
                        material: ggx,
                        ior: ggx.ior,
                        size,
                        floor_textures: textures,
                    },
                )?;
                let mips = if ggx.gathers() && !ggx.debug_footprint {
                    crate::ggx::mip_levels(size) - 1
                } else {
                    0
                };
                let stats = FrameStats {
                    reflection_size: size,
                    gain: 1.0,
                    // Downsampled levels, the filter and the composite: one triangle each.
                    triangles: u64::from(mips) + 2,
                    plane_fit_ms: prepared.table_ms,
                    ..FrameStats::default()
                };
                self.write_composite_uniforms(queue, [0.0, 0.0], 1.0);
                (stats, None)
            }
        };
        if let FloorMask::Depth {
            tolerance_m,
            tolerance_per_m,
        } = reflector.descriptor.floor_mask
        {
            let depth_clip_from_view = inputs
                .depth
                .depth_clip_from_view(inputs.camera.clip_from_view)?;
            let uniforms = MaskUniforms {
                world_from_clip: mat(
                    (depth_clip_from_view * inputs.camera.view_from_world).inverse()
                ),
                plane: plane.as_vec4().to_array(),
                eye_world: view.eye_world.extend(1.0).to_array(),
                params: [
                    tolerance_m,
                    tolerance_per_m,
                    1.0 / width as f32,
                    1.0 / height as f32,
                ],
            };
            queue.write_buffer(&self.mask_uniforms, 0, bytemuck::bytes_of(&uniforms));
        }
        self.environment = inputs.environment.map(|map| {
            match &model {
                ReflectionModel::Ggx(_) => reflector
                    .ggx
                    .ensure_environment(device, &reflector.fullscreen),
                ReflectionModel::Paper(paper) => {
                    reflector
                        .composite
                        .ensure_environment(device, &reflector.fullscreen);
                    let uniforms = paper_environment(paper, &inputs.camera, &plane);
                    queue.write_buffer(
                        &self.composite_environment,
                        0,
                        bytemuck::bytes_of(&uniforms),
                    );
                }
            }
            map.bind_group().clone()
        });
        self.floor_textures = textures.map(|t| {
            reflector.ggx.ensure_textured(device, &reflector.fullscreen);
            let texturing = crate::ggx::FloorTexturing {
                normal_map: t.has_normal_map(),
            };
            (t.bind_group.clone(), texturing)
        });
        self.model = model;
        self.background = inputs.background;
        self.stencil_reference = inputs.stencil_reference;
        self.stats = stats;
        self.placement = placement;
        self.generation += 1;
        Ok(PreparedFrame {
            recorded: crate::record::list_passes(self),
            reach_texels: crate::record::reach_texels(&self.model),
            reflection_size: size,
            stats,
            view,
            generation: self.generation,
            frame_id: self.mask_uniforms.clone(),
        })
    }

    fn write_composite_uniforms(&self, queue: &wgpu::Queue, shift_uv: [f32; 2], gain: f32) {
        queue.write_buffer(
            &self.buffers.composite,
            0,
            bytemuck::bytes_of(&CompositeUniforms {
                params: [shift_uv[0], shift_uv[1], gain, 0.0],
            }),
        );
    }

    /// The paper model's part of [`prepare`](Self::prepare): the plane fit (cached), or the
    /// analytic attenuation's uniforms, and the blur's.
    fn prepare_paper(
        &mut self,
        queue: &wgpu::Queue,
        settings: &PaperModel,
        plane: &ReflectorPlane,
        view: &ReflectedView,
        inputs: &FrameInputs<'_>,
        size: [u32; 2],
    ) -> Result<(FrameStats, Option<AttenuationPlacement>), ReflectError> {
        let eye_height_m = plane.height_of(view.eye_world);
        let forward = horizontal_forward(&inputs.camera, plane.normal);
        let side = plane.normal.cross(forward);
        let origin = view.eye_world - plane.normal * eye_height_m;
        let params = settings.optics(eye_height_m)?;

        let mut placement = None;
        let mut stats = FrameStats {
            reflection_size: size,
            gain: 1.0,
            ..FrameStats::default()
        };
        match settings.attenuation {
            Attenuation::Off => {}
            Attenuation::Planes { count, orientation } => {
                let key = FitKey {
                    params: OpticsParams {
                        eye_height_m: 1.0,
                        ..params
                    },
                    count,
                    orientation,
                    domain: settings.fit_domain,
                };
                let reusable = self.fit.as_ref().is_some_and(|(k, fit)| {
                    let ratio = params.eye_height_m / fit.params.eye_height_m;
                    *k == key
                        && (1.0 / EYE_HEIGHT_REFIT_RATIO..=EYE_HEIGHT_REFIT_RATIO).contains(&ratio)
                });
                if !reusable {
                    let start = Instant::now();
                    let fit = fit_planes(&params, count, &settings.fit_domain, orientation)?;
                    stats.plane_fit_ms = Some(start.elapsed().as_secs_f64() * 1e3);
                    self.fit = Some((key, fit));
                    self.placed_fit = None;
                }
                let placed_at = self.placed_fit.as_ref().map(|f| f.params.eye_height_m);
                let to_place = match &self.fit {
                    Some((_, fit)) if placed_at != Some(params.eye_height_m) => Some(fit),
                    _ => None,
                };
                if let Some(fit) = to_place {
                    // Only the heights scale, so a moving eye costs this small upload, not a fit.
                    let placed = fit.scaled_to_eye_height(params.eye_height_m);
                    // Back to front: the farthest plane first (see attenuation.wgsl on order).
                    let instances: Vec<PlaneInstance> = placed
                        .planes
                        .iter()
                        .rev()
                        .map(|p| {
                            [
                                p.slope as f32,
                                p.height_m as f32,
                                (1.0 - p.transmittance).clamp(0.0, 1.0) as f32,
                                0.0,
                            ]
                        })
                        .collect();
                    queue.write_buffer(&self.plane_instances, 0, bytemuck::cast_slice(&instances));
                    self.placed_fit = Some(placed);
                }
                let fit = self.placed_fit.as_ref();
                stats.gain = fit.map_or(1.0, |f| f.base_gain as f32);
                stats.planes = count;
                stats.triangles = 4 * u64::from(count);
                let extent_m = (4.0 * settings.fit_domain.d_max_m as f32).max(1000.0);
                placement = Some(AttenuationPlacement {
                    origin_world: origin,
                    forward_world: forward,
                    side_world: side,
                    normal_world: plane.normal,
                    fold_height_m: FOLD_HEIGHT_M as f32,
                    extent_m,
                });
                let uniforms = PlaneUniforms {
                    clip_from_world: mat(view.clip_from_world),
                    origin_world: origin.extend(extent_m).to_array(),
                    forward_world: forward.extend(extent_m).to_array(),
                    side_world: side.extend(0.0).to_array(),
                    normal_world: plane.normal.extend(FOLD_HEIGHT_M as f32).to_array(),
                };
                queue.write_buffer(&self.plane_uniforms, 0, bytemuck::bytes_of(&uniforms));
            }
            Attenuation::Analytic => {
                stats.triangles = 1;
                let uniforms = AnalyticUniforms {
                    world_from_clip: mat(view.clip_from_world.inverse()),
                    eye_world: view.eye_world.extend(eye_height_m).to_array(),
                    forward_world: forward.extend(0.0).to_array(),
                    plane: plane.as_vec4().to_array(),
                    params: [
                        settings.alpha_deg.to_radians().tan(),
                        settings.ior,
                        settings.fade_rate,
                        if settings.fresnel { 1.0 } else { 0.0 },
                    ],
                    target_size: [size[0] as f32, size[1] as f32, 0.0, 0.0],
                };
                queue.write_buffer(&self.buffers.analytic, 0, bytemuck::bytes_of(&uniforms));
            }
        }
        let texel = [1.0 / size[0] as f32, 1.0 / size[1] as f32];
        queue.write_buffer(
            &self.buffers.blur,
            0,
            bytemuck::bytes_of(&BlurUniforms {
                texel_uv: [texel[0], texel[1], 0.0, 0.0],
            }),
        );
        // The blurred texel x holds the kernel centred half a texel further on (blur.wgsl).
        let shift = if settings.blur { -0.5 } else { 0.0 };
        self.write_composite_uniforms(queue, [shift * texel[0], shift * texel[1]], stats.gain);
        if settings.blur {
            stats.triangles += 1;
        }
        stats.triangles += 1; // composite
        Ok((stats, placement))
    }

    fn create_targets(
        device: &wgpu::Device,
        reflector: &GlossyReflector,
        size: [u32; 2],
        buffers: &TargetBuffers,
        ggx_frame: &GgxFrame,
    ) -> ReflectionTargets {
        let texture = |label: &str, format: wgpu::TextureFormat, mip_level_count: u32| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let whole = wgpu::TextureViewDescriptor::default();
        // The GGX model filters from the colour's mip chain; the paper's passes use level 0.
        let levels = crate::ggx::mip_levels(size);
        let color_texture = texture("glossy reflection colour", reflector.color_format, levels);
        let level_view = |level: u32| {
            color_texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("glossy reflection colour level"),
                base_mip_level: level,
                mip_level_count: Some(1),
                ..Default::default()
            })
        };
        let color = level_view(0);
        let color_chain = color_texture.create_view(&whole);
        let depth =
            texture("glossy reflection depth", REFLECTION_DEPTH_FORMAT, 1).create_view(&whole);
        let blurred =
            texture("glossy reflection blurred", reflector.color_format, 1).create_view(&whole);
        let sampled = |label: &str, uniforms: &wgpu::Buffer, view: &wgpu::TextureView| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &reflector.sampled_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&reflector.sampler),
                    },
                ],
            })
        };
        let analytic = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glossy analytic attenuation"),
            layout: &reflector.analytic_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffers.analytic.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&depth),
                },
            ],
        });
        let mip_chain = (1..levels)
            .map(|level| {
                let source = level_view(level - 1);
                let bind_group = sampled("glossy ggx mip source", &buffers.blur, &source);
                (level_view(level), bind_group)
            })
            .collect();
        let ggx = &reflector.ggx;
        let ggx_filter = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glossy ggx filter"),
            layout: &ggx.filter_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ggx_frame.uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: ggx_frame.table.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&color_chain),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&depth),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&ggx.trilinear),
                },
            ],
        });
        ReflectionTargets {
            size,
            mip_chain,
            ggx_filter,
            blur_source: sampled("glossy blur source", &buffers.blur, &color),
            composite_sharp: sampled("glossy composite sharp", &buffers.composite, &color),
            composite_blurred: sampled("glossy composite blurred", &buffers.composite, &blurred),
            analytic,
            color,
            depth,
            blurred,
        }
    }
}

/// The paper model's environment term (docs/environment.md): the lookup at the blur cone's
/// width, GGX alpha `tan(alpha)` (the paper's alpha as the median microfacet deviation, as the
/// validation maps it) or 0 without blur, and the attenuation A(d, h) at infinity: no fade and
/// no Fresnel when the attenuation is `Off` (the perfect mirror reflects everything).
fn paper_environment(
    paper: &PaperModel,
    camera: &CameraView,
    plane: &ReflectorPlane,
) -> CompositeEnvironmentUniforms {
    let tan_alpha = paper.alpha_deg.to_radians().tan();
    let lookup_alpha = if paper.blur { tan_alpha } else { 0.0 };
    let attenuated = paper.attenuation != Attenuation::Off;
    let (fade, fresnel) = if attenuated {
        (
            paper.fade_rate * tan_alpha,
            if paper.fresnel { 1.0 } else { 0.0 },
        )
    } else {
        (0.0, 0.0)
    };
    CompositeEnvironmentUniforms {
        world_from_clip: mat((camera.clip_from_view * camera.view_from_world).inverse()),
        plane: plane.as_vec4().to_array(),
        params: [lookup_alpha, fade, paper.ior, fresnel],
    }
}

/// The view direction projected onto the plane, normalised. Looking straight down, the
/// camera's up vector (projected) stands in for it.
fn horizontal_forward(camera: &CameraView, normal: Vec3) -> Vec3 {
    let world_from_view = camera.view_from_world.inverse();
    let project = |v: Vec3| v - normal * normal.dot(v);
    let forward = project(world_from_view.transform_vector3(Vec3::NEG_Z));
    if forward.length_squared() > 1e-8 {
        return forward.normalize();
    }
    let up = project(world_from_view.transform_vector3(Vec3::Y));
    if up.length_squared() > 1e-8 {
        return up.normalize();
    }
    normal.any_orthonormal_vector()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout_check::assert_uniform_layout;
    use crate::shaders;

    #[test]
    fn uniforms_match_their_wgsl() {
        assert_uniform_layout!(
            PlaneUniforms,
            shaders::ATTENUATION,
            "PlaneUniforms",
            [
                clip_from_world,
                origin_world,
                forward_world,
                side_world,
                normal_world
            ]
        );
        assert_uniform_layout!(
            AnalyticUniforms,
            shaders::ANALYTIC,
            "AnalyticUniforms",
            [
                world_from_clip,
                eye_world,
                forward_world,
                plane,
                params,
                target_size
            ]
        );
        assert_uniform_layout!(BlurUniforms, shaders::BLUR, "BlurUniforms", [texel_uv]);
        assert_uniform_layout!(
            CompositeUniforms,
            shaders::COMPOSITE,
            "CompositeUniforms",
            [params]
        );
        assert_uniform_layout!(
            CompositeEnvironmentUniforms,
            shaders::COMPOSITE,
            "CompositeEnvironmentUniforms",
            [world_from_clip, plane, params]
        );
        assert_uniform_layout!(
            MaskUniforms,
            shaders::COMPOSITE,
            "MaskUniforms",
            [world_from_clip, plane, eye_world, params]
        );
    }
}
