//! One frame of the reference renderer, in the paper's order: main pass with each reflector
//! writing its own stencil mask, then (for `mirror` and `glossy`, either model) one reflection
//! from glossy-reflect per reflector, or (for `mirror-fresnel`, `gauss-fullres`,
//! `kawase-depth`, `accum-16`) a peer technique of [`crate::peers`] (the glossy-peers crate),
//! built by the first frame that needs it, for the largest reflector on screen.
//!
//! Several reflectors: glossy-reflect's [`ReflectorSet`] takes the scene's reflectors that are
//! switched on, seen from their front and (with culling) on screen, largest on screen first, at
//! most [`RenderOptions::max_reflectors`]; reflector `k` of that list gets stencil reference
//! `k + 1` and its own [`ReflectionFrame`] (buffer, plane fit, uniforms), kept per scene
//! reflector so a fit is not redone when the order changes. A reflector's mirrored pass draws
//! the other reflectors as plain surfaces: no reflection of a reflection.
//!
//! The modules: [`options`] (what a frame looks like), [`report`] (what it drew), `passes`
//! (the main, reflection, peer and debug passes); this one holds the [`Renderer`] and the
//! order of a frame.

mod options;
mod passes;
mod report;

pub use options::{DebugView, Mode, RenderOptions, SceneMaterials, DEFAULT_MAX_REFLECTORS};
pub use passes::MASK_SHADER;
pub use report::{FrameReport, ReflectorReport};

use crate::culling::world_bounds;
use crate::environment::BackgroundPass;
use crate::peers::{PeerFrame, PeerInputs, PeerReflector};
use crate::reflection_lod::ReflectionLod;
use crate::scene_gpu::{GpuScene, ScenePipelines, ViewUniforms, MAIN_DEPTH_FORMAT};
use crate::timing::GpuTimer;
use crate::RenderError;
use glossy_reflect::{
    CameraView, ClipMethod, DepthConvention, FrameInputs, GlossyReflector, MirrorSurface,
    PaperModel, PreparedFrame, ReflectionFrame, ReflectionModel, ReflectorDescriptor, ReflectorSet,
    SelectionOptions,
};
use passes::{
    mask_pipeline, prepare_background, prepare_mirrored_background, record_mask, record_peer,
    record_reflection, BackgroundInputs, MainPass, PeerPass, ReflectionDraw,
};

/// Direction towards the light of the `lit` shading.
const LIGHT_DIR: [f32; 3] = [0.35, 0.85, 0.4];
/// Linear colour behind everything (and in the mirror where nothing is reflected).
pub const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.55,
    g: 0.65,
    b: 0.8,
    a: 1.0,
};

/// Pipelines, reflector and per-frame state for one output format.
#[derive(Debug)]
pub struct Renderer {
    pipelines: ScenePipelines,
    reflector: GlossyReflector,
    /// One reflection per scene reflector drawn so far (index = the scene's), made on first use.
    reflections: Vec<ReflectionFrame>,
    /// The mirrored view's uniforms, per reflection.
    reflected_views: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    /// The scene reflector drawn first in the last frame (for [`Renderer::reflection`]).
    first_drawn: usize,
    main_view: (wgpu::Buffer, wgpu::BindGroup),
    depth_stencil: Option<([u32; 2], wgpu::TextureView)>,
    mask_pipeline: wgpu::RenderPipeline,
    output_format: wgpu::TextureFormat,
    /// The peer techniques, built by the first frame of a peer mode.
    peers: Option<Peers>,
    /// The environment behind the scene, built by the first frame of a scene with one.
    background: Option<BackgroundPass>,
    /// The environment in a peer technique's mirrored view (its reflection format).
    mirrored_background: Option<BackgroundPass>,
}

/// Pipelines and per-frame state of the peer techniques.
#[derive(Debug)]
pub(super) struct Peers {
    reflector: PeerReflector,
    frame: PeerFrame,
    /// One view uniform per mirrored render of a peer (accum-16 draws 16 in one encoder).
    views: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
}

impl Peers {
    fn new(
        device: &wgpu::Device,
        reflector: &GlossyReflector,
        pipelines: &ScenePipelines,
        output_format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let peer_reflector = PeerReflector::new(
            device,
            reflector.fullscreen(),
            output_format,
            MAIN_DEPTH_FORMAT,
            reflector.reflection_color_format(),
        )?;
        Ok(Self {
            frame: peer_reflector.create_frame(device),
            reflector: peer_reflector,
            views: (0..crate::peers::ACCUM_SAMPLES)
                .map(|i| pipelines.create_view(device, &format!("peer reflected view {i}")))
                .collect(),
        })
    }
}

impl Renderer {
    /// Creates everything for rendering into `output_format`, but the peer techniques, which
    /// the first frame of a peer mode builds.
    pub fn new(
        device: &wgpu::Device,
        output_format: wgpu::TextureFormat,
        clip_method: ClipMethod,
    ) -> Result<Self, RenderError> {
        let reflector = GlossyReflector::new(
            device,
            &ReflectorDescriptor::new(output_format, MAIN_DEPTH_FORMAT),
        )?;
        let reflection_format = reflector.reflection_color_format();
        let pipelines = ScenePipelines::new(
            device,
            output_format,
            reflection_format,
            clip_method,
            reflector.environment_layout(),
        );
        // The default transparent background: scenes are closed or their sky is not reflected.
        let reflection = reflector.create_frame(device);
        let mask_pipeline = mask_pipeline(device, reflector.fullscreen(), output_format);
        Ok(Self {
            output_format,
            peers: None,
            mask_pipeline,
            main_view: pipelines.create_view(device, "main view"),
            reflected_views: vec![pipelines.create_view(device, "reflected view 0")],
            pipelines,
            reflector,
            reflections: vec![reflection],
            first_drawn: 0,
            depth_stencil: None,
            background: None,
            mirrored_background: None,
        })
    }

    /// The glossy-reflect reflector (for an [`EnvironmentMap`] of this renderer's scenes).
    pub fn glossy_reflector(&self) -> &GlossyReflector {
        &self.reflector
    }

    /// Pipelines of the scene (for uploading scenes with [`GpuScene::new`]).
    pub fn pipelines(&self) -> &ScenePipelines {
        &self.pipelines
    }

    /// The per-frame state (plane fit, targets) of the reflection drawn first in the last
    /// frame, for inspection.
    pub fn reflection(&self) -> &ReflectionFrame {
        self.reflections
            .get(self.first_drawn)
            .unwrap_or(&self.reflections[0])
    }

    /// Makes reflections (and their view uniforms) for scene reflectors `0..count`.
    fn ensure_reflections(&mut self, device: &wgpu::Device, count: usize) {
        while self.reflections.len() < count {
            let i = self.reflections.len();
            self.reflections.push(self.reflector.create_frame(device));
            self.reflected_views.push(
                self.pipelines
                    .create_view(device, &format!("reflected view {i}")),
            );
        }
    }

    /// The reflection buffer's format on this device (`Rgba32Float` with 32-bit float blending
    /// and filtering, else `Rgba16Float`), for reports such as the web page's.
    pub fn reflection_color_format(&self) -> wgpu::TextureFormat {
        self.reflector.reflection_color_format()
    }

    fn depth_stencil_view(&mut self, device: &wgpu::Device, size: [u32; 2]) -> wgpu::TextureView {
        if let Some((s, view)) = &self.depth_stencil {
            if *s == size {
                return view.clone();
            }
        }
        let view = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("main depth-stencil"),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: MAIN_DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default());
        self.depth_stencil = Some((size, view.clone()));
        view
    }

    /// Records one frame into `encoder`, drawing onto `output` (of `size`): the scene and the
    /// reflections of its reflectors (see the module's docs on which). With a `timer` (after
    /// its [`GpuTimer::begin_frame`]), every pass is timed under its name: `main`, then each
    /// reflection's `reflected`, `attenuation`, `blur`, `composite` where they run.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        camera: &CameraView,
        output: &wgpu::TextureView,
        size: [u32; 2],
        options: &RenderOptions,
        timer: Option<&GpuTimer>,
    ) -> Result<FrameReport, RenderError> {
        check_size(device, size)?;
        let light_dir = light_dir(options.lit);
        let plan = FramePlan::new(options);
        let set = select_reflectors(scene, camera, options, &plan)?;
        let peer = self.prepare_peer(device, camera, size, &plan, scene, &set)?;
        let depth_stencil = self.depth_stencil_view(device, size);
        let needed = set.chosen().iter().map(|c| c.index + 1).max().unwrap_or(0);
        self.ensure_reflections(device, needed);
        if let Some(first) = set.chosen().first() {
            self.first_drawn = first.index;
        }

        // Prepare (and so validate) every reflection before recording anything.
        let (prepared, roughness) = prepare_reflections(
            &mut self.reflections,
            &ReflectionInputs {
                device,
                queue,
                reflector: &self.reflector,
                clip_method: self.pipelines.clip_method(),
                scene,
                camera,
                size,
                options,
                settings: plan.settings,
                set: &set,
            },
        )?;

        scene.prepare_lighting(queue);
        queue.write_buffer(
            &self.main_view.0,
            0,
            bytemuck::bytes_of(&ViewUniforms {
                clip_from_world: camera.clip_from_world().to_cols_array_2d(),
                clip_plane: [0.0; 4],
                light_dir,
            }),
        );
        let background_inputs = BackgroundInputs {
            device,
            queue,
            reflector: &self.reflector,
            output_format: self.output_format,
            scene,
            camera,
        };
        let background = prepare_background(&mut self.background, &background_inputs);
        let stencil_references = set.stencil_references();
        let main = passes::record_main(
            encoder,
            &MainPass {
                background,
                pipelines: &self.pipelines,
                view: &self.main_view,
                scene,
                camera,
                output,
                depth_stencil: &depth_stencil,
                floor_texture: options.floor_texture,
                stencil_references: &stencil_references,
                culling: options.culling,
            },
            timer,
        );
        if plan.debug_mask {
            record_mask(&self.mask_pipeline, encoder, output, &depth_stencil);
        }

        let mut report = FrameReport::new(scene, &set, main, self.pipelines.clip_method());
        for (k, roughness) in roughness.into_iter().enumerate() {
            report.reflectors[k].roughness = roughness;
        }
        if let (Some(inputs), Some(peers), Some(first)) =
            (peer, self.peers.as_mut(), set.chosen().first())
        {
            let sky = prepare_mirrored_background(
                &mut self.mirrored_background,
                &BackgroundInputs {
                    output_format: self.reflector.reflection_color_format(),
                    ..background_inputs
                },
                scene.reflectors()[first.index].plane,
            );
            let (counts, stats) = record_peer(
                device,
                queue,
                encoder,
                peers,
                &PeerPass {
                    inputs: &inputs,
                    pipelines: &self.pipelines,
                    scene,
                    reflector: first.index,
                    light_dir,
                    output,
                    depth_stencil: &depth_stencil,
                    culling: options.culling,
                    sky,
                },
                timer,
            )?;
            report.add_peer(counts, stats);
        }
        for (k, prepared, model) in prepared {
            let chosen = set.chosen()[k];
            let recorder = self.reflections[chosen.index].recorder(&self.reflector, &prepared)?;
            let (counts, scissor) = record_reflection(
                encoder,
                &prepared,
                recorder,
                &ReflectionDraw {
                    device,
                    queue,
                    pipelines: &self.pipelines,
                    view: &self.reflected_views[chosen.index],
                    scene,
                    set: &set,
                    chosen,
                    light_dir,
                    output,
                    depth_stencil: &depth_stencil,
                    size,
                    // Only the glossy reflections' blur hides a coarser level.
                    lod: if options.mode == Mode::Glossy {
                        options.reflection_lod
                    } else {
                        ReflectionLod::Off
                    },
                    model,
                },
                timer,
            )?;
            report.add_reflected(k, counts, Some(prepared.stats()), scissor);
        }
        Ok(report)
    }

    /// The peer technique's inputs for the first reflector chosen, validated before anything
    /// is recorded, like the glossy path; builds the peers on first use. `None` outside the
    /// peer modes or without a reflector to draw.
    fn prepare_peer<'s>(
        &mut self,
        device: &wgpu::Device,
        camera: &CameraView,
        size: [u32; 2],
        plan: &'s FramePlan,
        scene: &GpuScene,
        set: &ReflectorSet,
    ) -> Result<Option<PeerInputs<'s>>, RenderError> {
        let (Some(technique), Some(first)) = (plan.peer_technique, set.chosen().first()) else {
            return Ok(None);
        };
        let inputs = PeerInputs {
            technique,
            camera: *camera,
            plane: scene.reflectors()[first.index].plane,
            output_size: size,
            settings: &plan.peer_settings,
            clip_method: self.pipelines.clip_method(),
        };
        PeerFrame::validate(device, &inputs)?;
        if self.peers.is_none() {
            self.peers = Some(Peers::new(
                device,
                &self.reflector,
                &self.pipelines,
                self.output_format,
            )?);
        }
        Ok(Some(inputs))
    }
}

/// Errors unless `size` is within the device's texture limit.
fn check_size(device: &wgpu::Device, size: [u32; 2]) -> Result<(), RenderError> {
    let max = device.limits().max_texture_dimension_2d;
    if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
        return Err(RenderError::InvalidSize {
            width: size[0],
            height: size[1],
            max,
        });
    }
    Ok(())
}

/// The view uniforms' light: the direction towards it, and 1 for lit shading (0 unlit).
fn light_dir(lit: bool) -> [f32; 4] {
    let light = glam::Vec3::from(LIGHT_DIR).normalize();
    light.extend(if lit { 1.0 } else { 0.0 }).to_array()
}

/// What a frame's options ask of it.
struct FramePlan {
    /// The stencil debug view: masks, no reflection.
    debug_mask: bool,
    /// The glossy-reflect model of every reflection (`None`: no glossy-reflect pass).
    settings: Option<ReflectionModel>,
    /// The peer technique (`None`: not a peer mode, or the debug view).
    peer_technique: Option<crate::peers::PeerTechnique>,
    /// The settings the peer runs with.
    peer_settings: PaperModel,
    /// Reflectors chosen at most (0: none is drawn).
    cap: u32,
}

impl FramePlan {
    fn new(options: &RenderOptions) -> Self {
        let debug_mask = options.debug == DebugView::StencilMask;
        let settings = match options.mode {
            _ if debug_mask => None,
            Mode::Mirror => Some(ReflectionModel::perfect_mirror()),
            Mode::Glossy => Some(options.reflection_model()),
            Mode::None
            | Mode::MirrorFresnel
            | Mode::GaussFullres
            | Mode::KawaseDepth
            | Mode::Accum16 => None,
        };
        let peer_technique = options.mode.peer().filter(|_| !debug_mask);
        let cap = match options.mode {
            Mode::None if !debug_mask => 0,
            _ if peer_technique.is_some() => 1,
            _ => options.max_reflectors,
        };
        Self {
            debug_mask,
            settings,
            peer_technique,
            peer_settings: options.mode.peer_settings(&options.paper),
            cap,
        }
    }

    /// Whether any reflection is asked for.
    fn reflecting(&self) -> bool {
        self.settings.is_some() || self.peer_technique.is_some()
    }
}

/// The scene's reflectors as glossy-reflect's surfaces: bit `i` of
/// [`RenderOptions::disabled_reflectors`] switches off reflector `i`.
fn surfaces(scene: &GpuScene, options: &RenderOptions) -> Vec<MirrorSurface> {
    scene
        .reflectors()
        .iter()
        .enumerate()
        .map(|(index, r)| MirrorSurface {
            plane: r.plane,
            bounds: world_bounds(&r.bounds),
            enabled: !(index < 64 && options.disabled_reflectors & (1 << index) != 0),
        })
        .collect()
}

/// The reflectors this frame draws ([`ReflectorSet`]); none where the plan draws none (mode
/// `none`). Errors when the options' cap is out of range, or a reflection is asked for with
/// every reflector switched on seen from behind.
fn select_reflectors(
    scene: &GpuScene,
    camera: &CameraView,
    options: &RenderOptions,
    plan: &FramePlan,
) -> Result<ReflectorSet, RenderError> {
    if !(1..=glossy_reflect::MAX_REFLECTORS).contains(&options.max_reflectors) {
        return Err(RenderError::MaxReflectors {
            value: options.max_reflectors,
            max: glossy_reflect::MAX_REFLECTORS,
        });
    }
    let surfaces = if plan.cap == 0 {
        Vec::new()
    } else {
        surfaces(scene, options)
    };
    let set = ReflectorSet::select(
        &surfaces,
        camera,
        &SelectionOptions {
            max_reflectors: plan.cap.max(1),
            culling: options.culling,
        },
    )?;
    if plan.reflecting() {
        set.require_front()?;
    }
    Ok(set)
}

/// What [`prepare_reflections`] needs.
struct ReflectionInputs<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    reflector: &'a GlossyReflector,
    clip_method: ClipMethod,
    scene: &'a GpuScene,
    camera: &'a CameraView,
    size: [u32; 2],
    options: &'a RenderOptions,
    settings: Option<ReflectionModel>,
    set: &'a ReflectorSet,
}

/// A chosen reflector's prepared reflection: its drawing order `k`, the frame, and the model
/// it was prepared with (the reflector's own, which its reflection LOD reads).
type PreparedReflection = (usize, PreparedFrame, ReflectionModel);

/// The prepared reflection of every chosen reflector, by drawing order `k`, and the GGX
/// roughness each used (`None` for the paper's model and the mirror).
fn prepare_reflections(
    reflections: &mut [ReflectionFrame],
    inputs: &ReflectionInputs<'_>,
) -> Result<(Vec<PreparedReflection>, Vec<Option<f32>>), RenderError> {
    let chosen = inputs.set.chosen();
    let mut roughness = vec![None; chosen.len()];
    let Some(settings) = inputs.settings else {
        return Ok((Vec::new(), roughness));
    };
    let options = inputs.options;
    let mut prepared = Vec::new();
    for (i, frame) in reflections.iter_mut().enumerate() {
        let Some(k) = chosen.iter().position(|c| c.index == i) else {
            continue;
        };
        let surface = &inputs.scene.reflectors()[i];
        let model = match (options.mode, settings) {
            (Mode::Glossy, ReflectionModel::Ggx(ggx)) => {
                let own = options.scene_materials.apply(&ggx, surface.pbr);
                roughness[k] = Some(own.alpha);
                ReflectionModel::Ggx(own)
            }
            _ => settings,
        };
        // The texture scales both factors, so it applies where both come from the file.
        let floor_textures = match model {
            ReflectionModel::Ggx(_) if options.scene_materials.textures() => {
                inputs.scene.floor_textures(i)
            }
            _ => None,
        };
        let frame_inputs = FrameInputs {
            camera: *inputs.camera,
            depth: DepthConvention::Standard,
            plane: surface.plane,
            output_size: inputs.size,
            model,
            clip_method: inputs.clip_method,
            environment: inputs.scene.environment().map(|e| &e.map),
            floor_textures,
            stencil_reference: chosen[k].stencil_reference,
            // The default transparent background: scenes are closed or their sky is not
            // reflected (the GGX model's environment term fills the holes).
            background: FrameInputs::NO_BACKGROUND,
        };
        prepared.push((
            k,
            frame.prepare(inputs.device, inputs.queue, inputs.reflector, &frame_inputs)?,
            model,
        ));
    }
    prepared.sort_by_key(|(k, _, _)| *k);
    Ok((prepared, roughness))
}
