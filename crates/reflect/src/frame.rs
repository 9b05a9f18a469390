//! Per-frame half of a glossy reflector: the reflection targets, the uniforms, the cached plane
//! fit; and the [`PreparedFrame`] that [`ReflectionFrame::prepare`] returns, whose `record`
//! methods encode the passes in the paper's order (recording needs a prepared frame by type,
//! not by a runtime check).

use crate::environment::EnvironmentMap;
use crate::fullscreen::{color_pass, read_only_depth_stencil, ColorTarget};
use crate::ggx::{GgxFrame, GgxInputs};
use crate::view::{CameraView, ClipMethod, ReflectedView, ReflectorPlane};
use crate::{
    Attenuation, FloorMask, GlossyReflector, GlossySettings, ReflectError, ReflectionModel,
    MAX_PLANES, REFLECTION_DEPTH_FORMAT,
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

/// One attenuation plane as the vertex shader reads it: slope, height (m), opacity, padding.
type PlaneInstance = [f32; 4];
const VERTICES_PER_PLANE: u32 = 12;

/// What [`ReflectionFrame::prepare`] needs each frame.
#[derive(Clone, Copy, Debug)]
pub struct FrameInputs<'a> {
    /// The camera of the main pass.
    pub camera: CameraView,
    /// The reflecting plane.
    pub plane: ReflectorPlane,
    /// Size of the main pass's colour target in pixels.
    pub output_size: [u32; 2],
    /// The reflector's settings.
    pub settings: &'a GlossySettings,
    /// How the caller clips geometry below the plane in its mirrored pass.
    pub clip_method: ClipMethod,
    /// What the floor reflects where the mirrored scene holds nothing (GGX model;
    /// docs/environment.md). `None` reflects nothing there, as before the term existed.
    pub environment: Option<&'a EnvironmentMap>,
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
    size: [u32; 2],
    /// Levels 1.. of the colour's mip chain: the level to render and the bind group that
    /// samples the level above it (GGX model).
    mip_chain: Vec<(wgpu::TextureView, wgpu::BindGroup)>,
    ggx_filter: wgpu::BindGroup,
    color: wgpu::TextureView,
    depth: wgpu::TextureView,
    blurred: wgpu::TextureView,
    blur_source: wgpu::BindGroup,
    composite_sharp: wgpu::BindGroup,
    composite_blurred: wgpu::BindGroup,
    analytic: wgpu::BindGroup,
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
/// [`prepare`](Self::prepare) once a frame, then [`PreparedFrame::record`] (or its steps) on
/// what it returns.
#[derive(Debug)]
pub struct ReflectionFrame {
    plane_uniforms: wgpu::Buffer,
    plane_instances: wgpu::Buffer,
    planes_bind_group: wgpu::BindGroup,
    buffers: TargetBuffers,
    mask_uniforms: wgpu::Buffer,
    targets: ReflectionTargets,
    /// The fit as made, at its own eye height.
    fit: Option<(FitKey, PlaneFit)>,
    /// That fit scaled to the last prepared frame's eye height: what the planes' instances hold.
    placed_fit: Option<PlaneFit>,
    settings: GlossySettings,
    background: wgpu::Color,
    /// The environment's bind group of the last prepare, if it had one.
    environment: Option<wgpu::BindGroup>,
    stats: FrameStats,
    placement: Option<AttenuationPlacement>,
    ggx: GgxFrame,
    depth_clip_from_view: Option<Mat4>,
    stencil_reference: Option<u32>,
}

/// Where [`PreparedFrame::record`] writes GPU timestamps: the beginning and end of the `k`-th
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
            settings: GlossySettings::default(),
            background: wgpu::Color::TRANSPARENT,
            environment: None,
            stats: FrameStats::default(),
            placement: None,
            mask_uniforms: uniform_buffer(
                device,
                "glossy depth mask uniforms",
                size_of::<MaskUniforms>(),
            ),
            ggx,
            depth_clip_from_view: None,
            stencil_reference: None,
        }
    }

    /// The projection the main pass's depth buffer was written with, which
    /// [`FloorMask::Depth`] unprojects to find the floor: `None` (the default) for
    /// [`FrameInputs::camera`]'s own `clip_from_view`. An engine whose main pass uses another
    /// depth convention than the [0, 1] finite projection it gives [`FrameInputs::camera`]
    /// (Bevy: reversed z with an infinite far plane, which the GGX filter cannot unproject
    /// its eye rays through) passes its real projection here; its x and y rows must be the
    /// camera's.
    pub fn set_depth_clip_from_view(&mut self, clip_from_view: Option<Mat4>) {
        self.depth_clip_from_view = clip_from_view;
    }

    /// The stencil value this frame's floor was drawn with, which the composite keeps
    /// ([`FloorMask::Stencil`]): `None` (the default) for the reflector's
    /// [`crate::StencilMask::reference`]. Several reflectors in one main pass share the reflector's
    /// pipelines and each give their frame its own reference (1, 2, ... within the
    /// [`crate::StencilMask::write_mask`] bits), so each composite adds only onto its own floor.
    pub fn set_stencil_reference(&mut self, reference: Option<u32>) {
        self.stencil_reference = reference;
    }

    /// Colour the reflection buffer is cleared to, premultiplied by alpha. Alpha is coverage:
    /// with alpha 0 (the default, transparent black) places without mirrored geometry are holes
    /// that the composite fills from their neighbours; with alpha 1 the colour is reflected as a
    /// sky would be.
    pub fn set_background(&mut self, color: wgpu::Color) {
        self.background = color;
    }

    /// The current targets (one texel before the first [`prepare`](Self::prepare)).
    pub fn targets(&self) -> &ReflectionTargets {
        &self.targets
    }

    /// Statistics of the last prepared frame.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// Settings of the last prepared frame (which passes it records follows from them:
    /// [`PreparedFrame::recorded_passes`]).
    pub fn settings(&self) -> &GlossySettings {
        &self.settings
    }

    /// Where the planes of [`plane_fit`](Self::plane_fit) were placed in the last prepared
    /// frame, when the attenuation is `Planes` (for drawing them, e.g. a viewer's debug view).
    pub fn attenuation_placement(&self) -> Option<AttenuationPlacement> {
        match self.settings.attenuation {
            Attenuation::Planes { .. } => self.placement,
            _ => None,
        }
    }

    /// The plane fit in use, when the attenuation is `Planes`: scaled to the last prepared
    /// frame's eye height (its `params.eye_height_m`), as the planes were drawn.
    pub fn plane_fit(&self) -> Option<&PlaneFit> {
        match self.settings.attenuation {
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
    pub fn prepare<'a>(
        &'a mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        reflector: &'a GlossyReflector,
        inputs: &FrameInputs<'_>,
    ) -> Result<PreparedFrame<'a>, ReflectError> {
        let settings = *inputs.settings;
        settings.validate()?;
        let max = device.limits().max_texture_dimension_2d;
        let [width, height] = inputs.output_size;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(ReflectError::InvalidSize { width, height, max });
        }
        let plane = inputs.plane.validated()?;
        let view = ReflectedView::new(&inputs.camera, &plane, inputs.clip_method)?;
        let size = settings.reflection_size(inputs.output_size);
        if self.targets.size != size {
            self.targets = Self::create_targets(device, reflector, size, &self.buffers, &self.ggx);
        }
        let (stats, placement) = match settings.model {
            ReflectionModel::Paper => {
                self.prepare_paper(queue, &settings, &plane, &view, inputs, size)?
            }
            ReflectionModel::Ggx => {
                let prepared = self.ggx.prepare(
                    queue,
                    &GgxInputs {
                        camera: &inputs.camera,
                        view: &view,
                        plane: &plane,
                        material: &settings.ggx,
                        ior: settings.ior,
                        size,
                    },
                )?;
                let ggx = &settings.ggx;
                let mips = if ggx.roughness > 0.0 && !ggx.debug_footprint {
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
            let depth_clip_from_view = self
                .depth_clip_from_view
                .unwrap_or(inputs.camera.clip_from_view);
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
        self.environment = match (settings.model, inputs.environment) {
            (ReflectionModel::Ggx, Some(map)) => {
                reflector
                    .ggx
                    .ensure_environment(device, &reflector.fullscreen);
                Some(map.bind_group().clone())
            }
            _ => None,
        };
        self.settings = settings;
        self.stats = stats;
        self.placement = placement;
        let mut prepared = PreparedFrame {
            frame: self,
            reflector,
            view,
            recorded: Vec::new(),
        };
        prepared.recorded = prepared.list_passes();
        Ok(prepared)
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
        settings: &GlossySettings,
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

/// The targets of the main pass the composite draws into.
#[derive(Clone, Copy, Debug)]
pub struct CompositeTarget<'a> {
    /// The main pass's colour target (multisampled when the descriptor's `sample_count` is).
    pub color: &'a wgpu::TextureView,
    /// Where a multisampled `color` resolves to: the composite is then the last pass that draws
    /// into `color` and resolves it (the main pass stores its multisampled colour and resolves
    /// nothing). `None` when single-sampled, or when the caller resolves later itself.
    pub resolve_target: Option<&'a wgpu::TextureView>,
    /// The main pass's depth-stencil view for [`FloorMask::Stencil`]; a depth-only view of the
    /// same texture (`aspect: DepthOnly`, `TEXTURE_BINDING` usage) for [`FloorMask::Depth`].
    pub depth: &'a wgpu::TextureView,
}

/// A [`ReflectionFrame`] prepared for this frame by [`ReflectionFrame::prepare`]: the mirrored
/// view to draw the scene with, the passes that will run, and the methods that record them.
/// It borrows the frame and its reflector until dropped.
#[derive(Debug)]
pub struct PreparedFrame<'a> {
    frame: &'a ReflectionFrame,
    reflector: &'a GlossyReflector,
    view: ReflectedView,
    recorded: Vec<ReflectionPass>,
}

impl PreparedFrame<'_> {
    /// The mirrored camera and clip state the caller draws its scene with.
    pub fn view(&self) -> &ReflectedView {
        &self.view
    }

    /// Statistics of this frame.
    pub fn stats(&self) -> FrameStats {
        self.frame.stats
    }

    /// The reflection targets of this frame.
    pub fn targets(&self) -> &ReflectionTargets {
        &self.frame.targets
    }

    /// The passes [`record`](Self::record) runs, in order: for the paper model no attenuation
    /// pass when it is `Off` and no blur pass without blur; for the GGX model no mip chain where
    /// its filter reads none. Timers size their queries from it ([`PassTimestamps`]).
    pub fn recorded_passes(&self) -> &[ReflectionPass] {
        &self.recorded
    }

    /// How far around a pixel, in texels of the reflection buffer, the composite's value there
    /// is read from: the paper model's 4x4 blur and the composite's bilinear upsampling reach
    /// 4 texels (2 without blur), the sharp GGX floor (roughness 0) 3. Anything the mirrored
    /// pass draws farther than that outside the floor's screen rectangle is never seen, so a
    /// caller may cull and scissor the mirrored pass to that rectangle grown by this much.
    /// `None` for a rough GGX floor, whose lobe (read from the whole mip chain) has no fixed
    /// reach: cull against the whole mirrored view there.
    pub fn reach_texels(&self) -> Option<u32> {
        let settings = &self.frame.settings;
        match settings.model {
            ReflectionModel::Paper if settings.blur => Some(4),
            ReflectionModel::Paper => Some(2),
            ReflectionModel::Ggx if settings.ggx.roughness == 0.0 => Some(3),
            ReflectionModel::Ggx => None,
        }
    }

    fn list_passes(&self) -> Vec<ReflectionPass> {
        let settings = &self.frame.settings;
        let mips = self.records_mip_chain();
        ReflectionPass::ALL
            .into_iter()
            .filter(|pass| match (settings.model, pass) {
                (_, ReflectionPass::Reflected | ReflectionPass::Composite) => true,
                (ReflectionModel::Paper, ReflectionPass::Attenuation) => {
                    settings.attenuation != Attenuation::Off
                }
                (ReflectionModel::Paper, ReflectionPass::Blur) => settings.blur,
                (ReflectionModel::Ggx, ReflectionPass::MipChain) => mips,
                (ReflectionModel::Ggx, ReflectionPass::Filter) => true,
                _ => false,
            })
            .collect()
    }

    /// The timestamp writes of `pass`, at its place in [`recorded_passes`](Self::recorded_passes).
    fn writes<'q>(
        &self,
        timestamps: Option<&PassTimestamps<'q>>,
        pass: ReflectionPass,
    ) -> Option<wgpu::RenderPassTimestampWrites<'q>> {
        let timestamps = timestamps?;
        let k = self.recorded.iter().position(|p| *p == pass)? as u32;
        let index = timestamps.first_index + 2 * k;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: timestamps.query_set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// Begins the mirrored-scene pass on the reflection targets (colour cleared to the
    /// background, depth to 1). The caller draws its scene into it with [`view`](Self::view).
    pub fn begin_reflected_pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) -> wgpu::RenderPass<'e> {
        let targets = &self.frame.targets;
        color_pass(
            encoder,
            "glossy reflected scene",
            ColorTarget::clear(&targets.color, self.frame.background),
            Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            self.writes(timestamps.as_ref(), ReflectionPass::Reflected),
        )
    }

    /// Fades the reflection: attenuation planes (depth-tested against the mirrored scene) or
    /// the exact per-pixel attenuation. Does nothing when the attenuation is `Off` or the model
    /// is GGX.
    pub fn record_attenuation(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        if frame.settings.model != ReflectionModel::Paper {
            return;
        }
        let timestamp_writes = self.writes(timestamps.as_ref(), ReflectionPass::Attenuation);
        let color = ColorTarget::load(&targets.color);
        match frame.settings.attenuation {
            Attenuation::Off => {}
            Attenuation::Planes { count, .. } => {
                reflector.debug_group(encoder, "glossy attenuation planes", |encoder| {
                    let mut pass = color_pass(
                        encoder,
                        "glossy attenuation planes",
                        color,
                        Some(read_only_depth_stencil(&targets.depth)),
                        timestamp_writes,
                    );
                    pass.set_pipeline(&reflector.planes_pipeline);
                    pass.set_bind_group(0, &frame.planes_bind_group, &[]);
                    pass.set_vertex_buffer(0, frame.plane_instances.slice(..));
                    pass.draw(0..VERTICES_PER_PLANE, 0..count);
                });
            }
            Attenuation::Analytic => {
                reflector.debug_group(encoder, "glossy analytic attenuation", |encoder| {
                    let mut pass = color_pass(
                        encoder,
                        "glossy analytic attenuation",
                        color,
                        None,
                        timestamp_writes,
                    );
                    pass.set_pipeline(&reflector.analytic_pipeline);
                    pass.set_bind_group(0, &targets.analytic, &[]);
                    pass.draw(0..3, 0..1);
                });
            }
        }
    }

    /// Blurs the faded reflection with the 4x4 kernel. Does nothing when blur is off or the
    /// model is GGX.
    pub fn record_blur(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        if frame.settings.model != ReflectionModel::Paper || !frame.settings.blur {
            return;
        }
        reflector.debug_group(encoder, "glossy blur", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy blur 4x4",
                ColorTarget::clear(&targets.blurred, wgpu::Color::BLACK),
                None,
                self.writes(timestamps.as_ref(), ReflectionPass::Blur),
            );
            pass.set_pipeline(&reflector.blur_pipeline);
            pass.set_bind_group(0, &targets.blur_source, &[]);
            pass.draw(0..3, 0..1);
        });
    }

    /// Whether the prepared frame builds the mip chain: the GGX model's filter reads it unless
    /// the floor is smooth or the footprint is shown, and a one-texel buffer has no chain.
    fn records_mip_chain(&self) -> bool {
        let settings = &self.frame.settings;
        let ggx = &settings.ggx;
        settings.model == ReflectionModel::Ggx
            && ggx.roughness > 0.0
            && !ggx.debug_footprint
            && !self.frame.targets.mip_chain.is_empty()
    }

    /// Builds the coverage-premultiplied mip chain of the reflection (GGX model; nothing for the
    /// paper's), one 2x2 box level after the other.
    pub fn record_mip_chain(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let reflector = self.reflector;
        let targets = &self.frame.targets;
        if !self.records_mip_chain() {
            return;
        }
        reflector.debug_group(encoder, "glossy ggx mip chain", |encoder| {
            let last = targets.mip_chain.len() - 1;
            for (i, (level, source)) in targets.mip_chain.iter().enumerate() {
                // One timed span over all levels: the first pass writes its beginning, the last
                // its end, the ones between write nothing (wgpu refuses a write with neither
                // index).
                let timestamp_writes = self
                    .writes(timestamps.as_ref(), ReflectionPass::MipChain)
                    .filter(|_| i == 0 || i == last)
                    .map(|mut writes| {
                        if i != 0 {
                            writes.beginning_of_pass_write_index = None;
                        }
                        if i != last {
                            writes.end_of_pass_write_index = None;
                        }
                        writes
                    });
                let mut pass = color_pass(
                    encoder,
                    "glossy ggx mip level",
                    ColorTarget::clear(level, wgpu::Color::TRANSPARENT),
                    None,
                    timestamp_writes,
                );
                pass.set_pipeline(&reflector.ggx.downsample_pipeline);
                pass.set_bind_group(0, source, &[]);
                pass.draw(0..3, 0..1);
            }
        });
    }

    /// Gathers the GGX lobe from the mip chain into the filtered target (GGX model; nothing for
    /// the paper's).
    pub fn record_filter(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        if frame.settings.model != ReflectionModel::Ggx {
            return;
        }
        reflector.debug_group(encoder, "glossy ggx filter", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy ggx filter",
                ColorTarget::clear(&targets.blurred, wgpu::Color::TRANSPARENT),
                None,
                self.writes(timestamps.as_ref(), ReflectionPass::Filter),
            );
            let environment = frame.environment.as_ref();
            pass.set_pipeline(
                reflector
                    .ggx
                    .filter_for(&frame.settings.ggx, environment.is_some()),
            );
            pass.set_bind_group(0, &targets.ggx_filter, &[]);
            pass.set_bind_group(1, environment.unwrap_or(&reflector.ggx.no_environment), &[]);
            pass.draw(0..3, 0..1);
        });
    }

    /// Adds the reflection onto `target.color` inside the floor's mask (the descriptor's
    /// [`FloorMask`]), resolving into `target.resolve_target` when one is given.
    pub fn record_composite(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &CompositeTarget<'_>,
        timestamps: Option<PassTimestamps<'_>>,
    ) {
        let (frame, reflector) = (self.frame, self.reflector);
        let targets = &frame.targets;
        let depth_mask = reflector.depth_mask_layout.as_ref().map(|layout| {
            let binding = if reflector.descriptor.sample_count > 1 {
                2
            } else {
                1
            };
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("glossy depth mask"),
                layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: frame.mask_uniforms.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding,
                        resource: wgpu::BindingResource::TextureView(target.depth),
                    },
                ],
            })
        });
        reflector.debug_group(encoder, "glossy composite", |encoder| {
            let mut pass = color_pass(
                encoder,
                "glossy composite",
                ColorTarget {
                    resolve_target: target.resolve_target,
                    ..ColorTarget::load(target.color)
                },
                match reflector.descriptor.floor_mask {
                    FloorMask::Stencil(_) => Some(read_only_depth_stencil(target.depth)),
                    FloorMask::Depth { .. } => None,
                },
                self.writes(timestamps.as_ref(), ReflectionPass::Composite),
            );
            pass.set_pipeline(&reflector.composite_pipeline);
            if let FloorMask::Stencil(stencil) = reflector.descriptor.floor_mask {
                pass.set_stencil_reference(frame.stencil_reference.unwrap_or(stencil.reference));
            }
            let filtered = frame.settings.model == ReflectionModel::Ggx || frame.settings.blur;
            let source = if filtered {
                &targets.composite_blurred
            } else {
                &targets.composite_sharp
            };
            pass.set_bind_group(0, source, &[]);
            if let Some(mask) = &depth_mask {
                pass.set_bind_group(1, mask, &[]);
            }
            pass.draw(0..3, 0..1);
        });
    }

    /// Records the whole reflection after the caller's main pass: the mirrored scene (drawn by
    /// `draw_scene` with [`view`](Self::view)), then attenuation and blur (paper model) or the
    /// mip chain and the lobe filter (GGX model), and the composite, each in its own debug
    /// group (see [`DebugGroups`](crate::DebugGroups)).
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &CompositeTarget<'_>,
        timestamps: Option<PassTimestamps<'_>>,
        draw_scene: impl FnOnce(&mut wgpu::RenderPass<'_>, &ReflectedView),
    ) {
        self.reflector
            .debug_group(encoder, "glossy reflected scene", |encoder| {
                let mut pass = self.begin_reflected_pass(encoder, timestamps);
                draw_scene(&mut pass, &self.view);
            });
        self.record_attenuation(encoder, timestamps);
        self.record_blur(encoder, timestamps);
        self.record_mip_chain(encoder, timestamps);
        self.record_filter(encoder, timestamps);
        self.record_composite(device, encoder, target, timestamps);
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
