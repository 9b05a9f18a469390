//! One frame of the reference renderer, in the paper's order: main pass with each reflector
//! writing its own stencil mask, then (for `mirror` and `glossy`, either model) one reflection
//! from glossy-reflect per reflector, or (for `mirror-fresnel`, `gauss-fullres`,
//! `kawase-depth`, `accum-16`) a peer technique of [`crate::peers`] (the glossy-peers crate),
//! built by the first frame that needs it, for the largest reflector on screen.
//!
//! Several reflectors: each frame takes the scene's reflectors that are switched on, seen from
//! their front and (with culling) on screen, largest on screen first, at most
//! [`RenderOptions::max_reflectors`]. Reflector `k` of that list gets stencil reference `k + 1`
//! and its own [`ReflectionFrame`] (buffer, plane fit, uniforms), kept per scene reflector so
//! a fit is not redone when the order changes. A reflector's mirrored pass draws the other
//! reflectors as plain surfaces: no reflection of a reflection.

use crate::culling::{screen_rect, Frustum, NdcRect};
use crate::environment::{Background, BackgroundPass, BLURRED_BACKGROUND_ALPHA};
use crate::peers::{PeerFrame, PeerInputs, PeerReflector, PeerStats, PeerTechnique};
use crate::reflection_lod::{MirroredLod, ReflectionLod};
use crate::scene_gpu::{DrawCounts, GpuScene, ScenePipelines, ViewUniforms, MAIN_DEPTH_FORMAT};
use crate::timing::GpuTimer;
use crate::RenderError;
use glossy_reflect::fullscreen::{
    color_pass, read_only_depth_stencil, ColorTarget, Fullscreen, FullscreenPipeline,
};
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, EnvironmentMap, FrameInputs, FrameStats,
    GlossyReflector, GlossySettings, PreparedFrame, ReflectedView, ReflectionFrame,
    ReflectorDescriptor, ReflectorPlane,
};

/// Which reflection the floor shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// No reflection (paper figure 10).
    None,
    /// Perfect full-resolution planar mirror with stencil (figure 11; the paper's baseline).
    Mirror,
    /// The glossy reflection of glossy-reflect in the model of the settings: GGX, or the
    /// paper's (figure 14) with its planes or the analytic variant.
    Glossy,
    /// Baseline: a sharp full-resolution mirror times the exact Fresnel factor of each pixel's
    /// view ray (the peers' composite, no blur), what a GGX floor tends to as its roughness
    /// goes to 0.
    MirrorFresnel,
    /// Peer: full-resolution mirror and a separable Gaussian (Babylon.js; docs/peers.md).
    GaussFullres,
    /// Peer: half-resolution mirror, Kawase blur, depth-driven mix (drei; docs/peers.md).
    KawaseDepth,
    /// Peer: 16 jittered mirrors accumulated (Diefenbach 1996; docs/peers.md).
    Accum16,
}

impl Mode {
    /// Every mode, in the order of the CLI's list.
    pub const ALL: [Mode; 7] = [
        Mode::None,
        Mode::Mirror,
        Mode::Glossy,
        Mode::MirrorFresnel,
        Mode::GaussFullres,
        Mode::KawaseDepth,
        Mode::Accum16,
    ];

    /// `none`, `mirror`, `glossy`, `mirror-fresnel`, `gauss-fullres`, `kawase-depth` or
    /// `accum-16`.
    pub fn name(self) -> &'static str {
        match self {
            Mode::None => "none",
            Mode::Mirror => "mirror",
            Mode::Glossy => "glossy",
            Mode::MirrorFresnel => "mirror-fresnel",
            Mode::GaussFullres => "gauss-fullres",
            Mode::KawaseDepth => "kawase-depth",
            Mode::Accum16 => "accum-16",
        }
    }

    /// The peer technique of this mode, if it is one (`mirror-fresnel` runs gauss-fullres
    /// without blur, see [`peer_settings`](Self::peer_settings)).
    pub fn peer(self) -> Option<PeerTechnique> {
        match self {
            Mode::MirrorFresnel | Mode::GaussFullres => Some(PeerTechnique::GaussFullres),
            Mode::KawaseDepth => Some(PeerTechnique::KawaseDepth),
            Mode::Accum16 => Some(PeerTechnique::Accum16),
            Mode::None | Mode::Mirror | Mode::Glossy => None,
        }
    }

    /// The settings a peer mode runs with: the user's, except for `mirror-fresnel`, which is
    /// gauss-fullres with a zero lobe (its Gaussian passes copy) and the Fresnel factor on.
    pub fn peer_settings(self, settings: &GlossySettings) -> GlossySettings {
        match self {
            Mode::MirrorFresnel => GlossySettings {
                alpha_deg: 0.0,
                fresnel: true,
                ..*settings
            },
            _ => *settings,
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Self::ALL.iter().map(|m| m.name()).collect();
                format!("unknown mode `{s}` (expected one of {})", names.join(", "))
            })
    }
}

/// What the frame shows instead of the final image, for debugging.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DebugView {
    /// The final image.
    #[default]
    Off,
    /// The reflectors' stencil masks: white inside any, black outside.
    StencilMask,
}

/// Most reflectors one frame draws: their stencil references are 1 to this.
pub const MAX_REFLECTORS: u32 = 16;

/// [`RenderOptions::max_reflectors`] unless told otherwise.
pub const DEFAULT_MAX_REFLECTORS: u32 = 8;

/// Everything that changes how a frame looks, besides scene and camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Reflection mode.
    pub mode: Mode,
    /// Settings of the glossy reflection (used in `Glossy` mode).
    pub glossy: GlossySettings,
    /// Show the floor's texture (the paper omits it in figures 10, 11, 13 and 14).
    pub floor_texture: bool,
    /// Lambert lighting; off, every surface shows its texture colour (for path-traced checks).
    pub lit: bool,
    /// Clip method for the mirrored pass (falls back to the oblique near plane where the
    /// device lacks clip distances).
    pub clip_method: ClipMethod,
    /// Debug view.
    pub debug: DebugView,
    /// Skip what no pass can show: objects outside the view volume in the main pass, outside
    /// the mirrored view (narrowed to the floor's footprint on screen where the reflection's
    /// reach allows) in the mirrored pass, and the whole reflection when the floor is out of
    /// view ([`crate::culling`]). The image is the same either way; off is for comparison.
    pub culling: bool,
    /// Most reflectors drawn per frame, 1 to [`MAX_REFLECTORS`]: the largest on screen (with
    /// culling; in the scene's order without); the others show as plain surfaces and count in
    /// [`ReflectorSkips::over_cap`]. Peer modes reflect only the first.
    pub max_reflectors: u32,
    /// Reflectors shown as plain surfaces, without reflection: bit `i` is the scene's
    /// reflector `i` (the viewer's switches).
    pub disabled_reflectors: u64,
    /// Which levels of detail the glossy reflections' mirrored passes draw, where the scene
    /// was uploaded with chains ([`GpuScene::with_lod`], [`crate::reflection_lod`]); not in
    /// `mirror` mode, whose sharp image would show them, nor in the peers'. The main pass
    /// always draws the full scene.
    pub reflection_lod: ReflectionLod,
    /// Which GGX parameters each reflector takes from its own glTF material
    /// ([`SceneReflector::pbr`]) instead of [`glossy`](Self::glossy), where it has one.
    pub scene_materials: SceneMaterials,
}

/// The GGX parameters a reflector takes from its own glTF material: a table top of polished
/// wood next to a marble floor. Off by default; the CLI turns on what its flags leave open.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SceneMaterials {
    /// Roughness: GGX alpha = the material's perceptual `roughnessFactor` squared.
    pub roughness: bool,
    /// Metalness, with the base colour as the metal's colour.
    pub metallic: bool,
}

impl SceneMaterials {
    /// `settings` with the parts of `pbr` these switches select.
    pub fn apply(
        self,
        settings: &GlossySettings,
        pbr: Option<glossy_scene::FloorPbr>,
    ) -> GlossySettings {
        let mut settings = *settings;
        let Some(pbr) = pbr else {
            return settings;
        };
        if self.roughness {
            settings.ggx.roughness = glossy_reflect::optics::ggx_alpha_from_perceptual(f64::from(
                pbr.perceptual_roughness,
            )) as f32;
        }
        if self.metallic {
            settings.ggx.metallic = pbr.metallic.clamp(0.0, 1.0);
            let [r, g, b, _] = pbr.base_color;
            settings.ggx.metal_color = [r, g, b].map(|c| c.clamp(0.0, 1.0));
        }
        settings
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            mode: Mode::Glossy,
            glossy: GlossySettings::default(),
            floor_texture: true,
            lit: true,
            clip_method: ClipMethod::ClipDistance,
            debug: DebugView::Off,
            culling: true,
            max_reflectors: DEFAULT_MAX_REFLECTORS,
            disabled_reflectors: 0,
            reflection_lod: ReflectionLod::Auto,
            scene_materials: SceneMaterials::default(),
        }
    }
}

/// What one frame drew.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameReport {
    /// Triangles in the scene.
    pub triangles_scene: u64,
    /// Scene triangles submitted this frame: main pass plus mirrored passes.
    pub triangles_drawn: u64,
    /// The first reflector's own statistics (`None` when no reflection ran: mode `none`, or
    /// no reflector to draw); [`reflectors`](Self::reflectors) has every one.
    pub reflection: Option<FrameStats>,
    /// How the mirrored pass clipped below the floor.
    pub clip_method: ClipMethod,
    /// The peer technique's statistics (peer modes only; `reflection` then carries its
    /// reflection size and own triangles too).
    pub peer: Option<PeerStats>,
    /// What the main pass drew after culling.
    pub main: DrawCounts,
    /// What the mirrored passes drew after culling, summed over the reflectors and a peer's
    /// mirrored renders (`None` when no mirrored pass ran: mode `none`, or no reflector in
    /// view).
    pub reflected: Option<DrawCounts>,
    /// The scissor of the first reflector's mirrored pass in texels of its reflection buffer,
    /// `[x, y, width, height]` (`None`: the whole buffer).
    pub reflected_scissor: Option<[u32; 4]>,
    /// Every reflector drawn, in drawing order (largest on screen first).
    pub reflectors: Vec<ReflectorReport>,
    /// The scene's reflectors that were not drawn, by reason.
    pub reflectors_skipped: ReflectorSkips,
}

/// What one reflector of a frame drew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectorReport {
    /// The scene's reflector ([`glossy_scene::Scene::reflectors`] index).
    pub index: usize,
    /// Its stencil reference in the main pass.
    pub stencil_reference: u32,
    /// Its screen rectangle's share of the screen, 0 to 1 (1 with culling off).
    pub screen_fraction: f32,
    /// Its reflection's statistics (`None` in the stencil debug view).
    pub stats: Option<FrameStats>,
    /// What its mirrored pass drew (`None` when it had none: the stencil debug view).
    pub reflected: Option<DrawCounts>,
    /// Its mirrored pass's scissor, `[x, y, width, height]` in texels (`None`: the whole
    /// buffer).
    pub scissor: Option<[u32; 4]>,
    /// The GGX roughness its reflection used (`None` for the paper's model, the mirror and
    /// the peers): [`RenderOptions::glossy`]'s, or its own material's
    /// ([`RenderOptions::scene_materials`]).
    pub roughness: Option<f32>,
}

/// The scene's reflectors that a frame did not draw, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReflectorSkips {
    /// Off screen (culling on): no pass at all.
    pub hidden: u32,
    /// Seen from behind, the eye on the side facing away from its normal: a one-sided
    /// mirror shows nothing there. (When every reflector switched on is, the frame fails with
    /// [`glossy_reflect::ReflectError::EyeBelowPlane`] instead.)
    pub behind: u32,
    /// Past [`RenderOptions::max_reflectors`] (or past the first, in peer modes).
    pub over_cap: u32,
    /// Switched off by [`RenderOptions::disabled_reflectors`].
    pub disabled: u32,
}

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
struct Peers {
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
        let max = device.limits().max_texture_dimension_2d;
        if size[0] == 0 || size[1] == 0 || size[0] > max || size[1] > max {
            return Err(RenderError::InvalidSize {
                width: size[0],
                height: size[1],
                max,
            });
        }
        if !(1..=MAX_REFLECTORS).contains(&options.max_reflectors) {
            return Err(RenderError::MaxReflectors {
                value: options.max_reflectors,
                max: MAX_REFLECTORS,
            });
        }
        let light = glam::Vec3::from(LIGHT_DIR).normalize();
        let light_dir = light.extend(if options.lit { 1.0 } else { 0.0 }).to_array();
        let debug_mask = options.debug == DebugView::StencilMask;
        let settings = match options.mode {
            _ if debug_mask => None,
            Mode::Mirror => Some(GlossySettings::perfect_mirror()),
            Mode::Glossy => Some(options.glossy),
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
            _ => options.max_reflectors as usize,
        };
        let (chosen, skipped) = choose_reflectors(scene, camera, options, cap);
        // A reflection asked for with every reflector facing away is the caller's mistake (an
        // eye under the only floor), as glossy-reflect says; one of several is just skipped.
        let switched_on = scene.reflectors().len() as u32 - skipped.disabled;
        let reflecting = settings.is_some() || peer_technique.is_some();
        if reflecting && skipped.behind > 0 && skipped.behind == switched_on {
            let height_m = scene
                .reflectors()
                .iter()
                .map(|r| r.plane.height_of(camera.eye_world()))
                .find(|h| !faces(*h))
                .unwrap_or(f32::NAN);
            return Err(glossy_reflect::ReflectError::EyeBelowPlane { height_m }.into());
        }
        let planes: Vec<ReflectorPlane> = chosen
            .iter()
            .map(|c| scene.reflectors()[c.index].plane)
            .collect();
        let peer_settings = options.mode.peer_settings(&options.glossy);
        let peer = match (peer_technique, planes.first()) {
            (Some(technique), Some(&plane)) => {
                let inputs = PeerInputs {
                    technique,
                    camera: *camera,
                    plane,
                    output_size: size,
                    settings: &peer_settings,
                    clip_method: self.pipelines.clip_method(),
                };
                // Validate before recording anything, like the glossy path.
                PeerFrame::validate(device, &inputs)?;
                if self.peers.is_none() {
                    self.peers = Some(Peers::new(
                        device,
                        &self.reflector,
                        &self.pipelines,
                        self.output_format,
                    )?);
                }
                Some(inputs)
            }
            _ => None,
        };
        let depth_stencil = self.depth_stencil_view(device, size);
        let needed = chosen.iter().map(|c| c.index + 1).max().unwrap_or(0);
        self.ensure_reflections(device, needed);
        if let Some(first) = chosen.first() {
            self.first_drawn = first.index;
        }
        let mut stencil_references = vec![0u32; scene.reflectors().len()];
        for (k, c) in chosen.iter().enumerate() {
            stencil_references[c.index] = k as u32 + 1;
        }

        // Prepare (and so validate) every reflection before recording anything.
        let mut prepared: Vec<(usize, PreparedFrame<'_>)> = Vec::new();
        let mut roughness: Vec<Option<f32>> = vec![None; chosen.len()];
        // Each drawn reflector's own settings, for its reflection LOD (issue 24).
        let mut own_settings: Vec<GlossySettings> = vec![options.glossy; chosen.len()];
        if let Some(settings) = settings {
            for (i, frame) in self.reflections.iter_mut().enumerate() {
                let Some(k) = chosen.iter().position(|c| c.index == i) else {
                    continue;
                };
                frame.set_stencil_reference(Some(k as u32 + 1));
                let own = match options.mode {
                    Mode::Glossy => options
                        .scene_materials
                        .apply(&settings, scene.reflectors()[i].pbr),
                    _ => settings,
                };
                if options.mode == Mode::Glossy && own.model == glossy_reflect::ReflectionModel::Ggx
                {
                    roughness[k] = Some(own.ggx.roughness);
                }
                own_settings[k] = own;
                let inputs = FrameInputs {
                    camera: *camera,
                    plane: planes[k],
                    output_size: size,
                    settings: &own,
                    clip_method: self.pipelines.clip_method(),
                    environment: scene.environment().map(|e| &e.map),
                };
                prepared.push((k, frame.prepare(device, queue, &self.reflector, &inputs)?));
            }
            prepared.sort_by_key(|(k, _)| *k);
        }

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
        let background = prepare_background(
            &mut self.background,
            &BackgroundInputs {
                device,
                queue,
                reflector: &self.reflector,
                output_format: self.output_format,
                scene,
                camera,
            },
        );
        let main = record_main(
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
        if debug_mask {
            record_mask(&self.mask_pipeline, encoder, output, &depth_stencil);
        }

        let mut report = FrameReport {
            triangles_scene: scene.triangles(),
            triangles_drawn: main.triangles,
            reflection: None,
            clip_method: self.pipelines.clip_method(),
            peer: None,
            main,
            reflected: None,
            reflected_scissor: None,
            reflectors: chosen
                .iter()
                .enumerate()
                .map(|(k, c)| ReflectorReport {
                    index: c.index,
                    stencil_reference: k as u32 + 1,
                    screen_fraction: c.floor_rect.area() / NdcRect::FULL.area(),
                    stats: None,
                    reflected: None,
                    scissor: None,
                    roughness: roughness[k],
                })
                .collect(),
            reflectors_skipped: skipped,
        };
        if let (Some(inputs), Some(peers), Some(first)) =
            (peer, self.peers.as_mut(), chosen.first())
        {
            let sky = prepare_mirrored_background(
                &mut self.mirrored_background,
                &BackgroundInputs {
                    device,
                    queue,
                    reflector: &self.reflector,
                    output_format: self.reflector.reflection_color_format(),
                    scene,
                    camera,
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
            let frame_stats = FrameStats {
                reflection_size: stats.reflection_size,
                triangles: stats.triangles,
                gain: 1.0,
                ..FrameStats::default()
            };
            report.add_reflected(0, counts, Some(frame_stats), None);
            report.peer = Some(stats);
        }
        for (k, prepared) in prepared {
            let c = chosen[k];
            let (counts, scissor) = record_reflection(
                encoder,
                &prepared,
                &ReflectionDraw {
                    device,
                    queue,
                    pipelines: &self.pipelines,
                    view: &self.reflected_views[c.index],
                    scene,
                    reflector: c.index,
                    floor_rect: c.floor_rect,
                    light_dir,
                    output,
                    depth_stencil: &depth_stencil,
                    size,
                    culling: options.culling,
                    settings: own_settings[k],
                    // Only the glossy reflections' blur hides a coarser level.
                    lod: if options.mode == Mode::Glossy {
                        options.reflection_lod
                    } else {
                        ReflectionLod::Off
                    },
                },
                timer,
            );
            report.add_reflected(k, counts, Some(prepared.stats()), scissor);
        }
        Ok(report)
    }
}

impl FrameReport {
    /// Records what the `k`-th reflector drawn drew, into its entry and the frame's totals.
    fn add_reflected(
        &mut self,
        k: usize,
        counts: DrawCounts,
        stats: Option<FrameStats>,
        scissor: Option<[u32; 4]>,
    ) {
        self.triangles_drawn += counts.triangles;
        self.reflected = Some(self.reflected.unwrap_or_default() + counts);
        if k == 0 {
            self.reflection = stats;
            self.reflected_scissor = scissor;
        }
        if let Some(entry) = self.reflectors.get_mut(k) {
            entry.reflected = Some(counts);
            entry.stats = stats;
            entry.scissor = scissor;
        }
    }
}

/// A reflector a frame draws: its index in the scene and its screen rectangle (the whole
/// screen with culling off).
#[derive(Clone, Copy, Debug)]
struct Chosen {
    index: usize,
    floor_rect: NdcRect,
}

/// The scene's reflectors this frame draws, largest on screen first (a stable sort: the
/// scene's order where equal, as with culling off), at most `cap`, and why the others are not.
fn choose_reflectors(
    scene: &GpuScene,
    camera: &CameraView,
    options: &RenderOptions,
    cap: usize,
) -> (Vec<Chosen>, ReflectorSkips) {
    let mut skipped = ReflectorSkips::default();
    if cap == 0 {
        return (Vec::new(), skipped);
    }
    let eye_world = camera.eye_world();
    let mut chosen = Vec::new();
    for (index, reflector) in scene.reflectors().iter().enumerate() {
        if index < 64 && options.disabled_reflectors & (1 << index) != 0 {
            skipped.disabled += 1;
            continue;
        }
        if !faces(reflector.plane.height_of(eye_world)) {
            skipped.behind += 1;
            continue;
        }
        let floor_rect = if options.culling {
            match screen_rect(&reflector.bounds, camera.clip_from_world()) {
                Some(rect) => rect,
                None => {
                    skipped.hidden += 1;
                    continue;
                }
            }
        } else {
            NdcRect::FULL
        };
        chosen.push(Chosen { index, floor_rect });
    }
    chosen.sort_by(|a, b| b.floor_rect.area().total_cmp(&a.floor_rect.area()));
    if chosen.len() > cap {
        skipped.over_cap = (chosen.len() - cap) as u32;
        chosen.truncate(cap);
    }
    (chosen, skipped)
}

/// Whether an eye `height_m` above a reflector's plane sees its front (a NaN height does not).
fn faces(height_m: f32) -> bool {
    height_m > 0.0
}

/// What the main pass needs.
struct MainPass<'a> {
    /// The environment behind the scene: the pass, the map and what to show.
    background: Option<(&'a BackgroundPass, &'a EnvironmentMap, Background)>,
    pipelines: &'a ScenePipelines,
    view: &'a (wgpu::Buffer, wgpu::BindGroup),
    scene: &'a GpuScene,
    camera: &'a CameraView,
    output: &'a wgpu::TextureView,
    depth_stencil: &'a wgpu::TextureView,
    floor_texture: bool,
    stencil_references: &'a [u32],
    culling: bool,
}

/// What [`prepare_background`] needs.
struct BackgroundInputs<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    reflector: &'a GlossyReflector,
    output_format: wgpu::TextureFormat,
    scene: &'a GpuScene,
    camera: &'a CameraView,
}

/// The background of a scene with an environment: builds the pass on first use and uploads
/// this frame's camera.
fn prepare_background<'a>(
    pass: &'a mut Option<BackgroundPass>,
    inputs: &BackgroundInputs<'a>,
) -> Option<(&'a BackgroundPass, &'a EnvironmentMap, Background)> {
    let environment = inputs.scene.environment()?;
    let pass = pass.get_or_insert_with(|| {
        BackgroundPass::new(
            inputs.device,
            inputs.reflector,
            inputs.output_format,
            MAIN_DEPTH_FORMAT,
        )
    });
    let alpha = match environment.background {
        Background::Blurred => BLURRED_BACKGROUND_ALPHA,
        _ => 0.0,
    };
    pass.prepare(
        inputs.queue,
        inputs.camera.clip_from_world().inverse(),
        alpha,
        None,
    );
    Some((pass, &environment.map, environment.background))
}

/// The main pass: the scene, each drawn reflector writing its stencil reference.
fn record_main(
    encoder: &mut wgpu::CommandEncoder,
    main: &MainPass<'_>,
    timer: Option<&GpuTimer>,
) -> DrawCounts {
    let clear = match main.background {
        Some((_, _, Background::Color([r, g, b]))) => wgpu::Color {
            r: f64::from(r),
            g: f64::from(g),
            b: f64::from(b),
            a: 1.0,
        },
        _ => BACKGROUND,
    };
    encoder.push_debug_group("main scene");
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("main scene"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: main.output,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: main.depth_stencil,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0),
                store: wgpu::StoreOp::Store,
            }),
        }),
        timestamp_writes: timer.and_then(|t| t.pass_writes("main")),
        occlusion_query_set: None,
        multiview_mask: None,
    });
    if let Some((pass_state, map, background)) = main.background {
        if !matches!(background, Background::Color(_)) {
            pass_state.draw(&mut pass, map);
        }
    }
    let frustum = main
        .culling
        .then(|| Frustum::from_clip(main.camera.clip_from_world()));
    let counts = main.scene.draw_main(
        &mut pass,
        main.pipelines,
        &main.view.1,
        main.camera.eye_world(),
        main.floor_texture,
        main.stencil_references,
        frustum.as_ref(),
    );
    drop(pass);
    encoder.pop_debug_group();
    counts
}

/// What one glossy-reflect reflection's passes need.
struct ReflectionDraw<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    pipelines: &'a ScenePipelines,
    view: &'a (wgpu::Buffer, wgpu::BindGroup),
    scene: &'a GpuScene,
    reflector: usize,
    floor_rect: NdcRect,
    light_dir: [f32; 4],
    output: &'a wgpu::TextureView,
    depth_stencil: &'a wgpu::TextureView,
    size: [u32; 2],
    culling: bool,
    /// Which levels of detail the mirrored pass draws (issue 24).
    lod: ReflectionLod,
    /// The reflector's settings, whose blur a coarser level may hide.
    settings: GlossySettings,
}

/// One reflector's mirrored pass (culled and scissored to its footprint grown by the
/// reflection's reach) and the reflection's own passes. Returns what the mirrored pass drew
/// and its scissor where smaller than the buffer.
fn record_reflection(
    encoder: &mut wgpu::CommandEncoder,
    prepared: &PreparedFrame<'_>,
    pass: &ReflectionDraw<'_>,
    timer: Option<&GpuTimer>,
) -> (DrawCounts, Option<[u32; 4]>) {
    let view = prepared.view();
    pass.queue.write_buffer(
        &pass.view.0,
        0,
        bytemuck::bytes_of(&ViewUniforms {
            clip_from_world: view.clip_from_world.to_cols_array_2d(),
            clip_plane: view.clip_plane_world.to_array(),
            light_dir: pass.light_dir,
        }),
    );
    let timestamps = timer.and_then(|t| t.reflector_timestamps(prepared.recorded_passes()));
    let reflection_size = prepared.targets().size();
    let (rect, scissor) = if pass.culling {
        let rect = reach_rect(
            pass.floor_rect,
            prepared.reach_texels(),
            pass.size,
            reflection_size,
        );
        (rect, rect.scissor(reflection_size))
    } else {
        (NdcRect::FULL, None)
    };
    let culled = pass.culling.then(|| mirrored_frustum(view, rect));
    // Reflection LOD (issue 24): the per-pass inputs of each object's level choice.
    let lod = MirroredLod::new(
        pass.lod,
        view,
        reflection_size,
        &pass.settings,
        pass.scene.reflectors()[pass.reflector].plane,
    );
    let mut counts = DrawCounts::default();
    prepared.record(
        pass.device,
        encoder,
        &CompositeTarget {
            color: pass.output,
            resolve_target: None,
            depth: pass.depth_stencil,
        },
        timestamps,
        |render_pass, view| {
            if let Some([x, y, width, height]) = scissor {
                render_pass.set_scissor_rect(x, y, width, height);
            }
            counts = pass.scene.draw_reflected(
                render_pass,
                pass.pipelines,
                &pass.view.1,
                view,
                Some(pass.reflector),
                culled.as_ref(),
                Some(&lod),
            );
        },
    );
    (counts, scissor.filter(|s| s[2..] != reflection_size))
}

/// What a peer technique's passes need.
struct PeerPass<'a> {
    inputs: &'a PeerInputs<'a>,
    pipelines: &'a ScenePipelines,
    scene: &'a GpuScene,
    reflector: usize,
    light_dir: [f32; 4],
    output: &'a wgpu::TextureView,
    depth_stencil: &'a wgpu::TextureView,
    culling: bool,
    /// The environment, drawn first into each mirrored render (`None`: the scene has none).
    sky: Option<(&'a BackgroundPass, &'a EnvironmentMap)>,
}

/// The peers' sky: the environment drawn into their mirrored view as their own engines do
/// (three.js Reflector, drei, UE's planar reflections), each pixel the main camera's ray
/// mirrored about `plane` (the mirrored view has the main camera's pixels).
fn prepare_mirrored_background<'a>(
    pass: &'a mut Option<BackgroundPass>,
    inputs: &BackgroundInputs<'a>,
    plane: ReflectorPlane,
) -> Option<(&'a BackgroundPass, &'a EnvironmentMap)> {
    let environment = inputs.scene.environment()?;
    let pass = pass.get_or_insert_with(|| {
        BackgroundPass::new(
            inputs.device,
            inputs.reflector,
            inputs.output_format,
            glossy_reflect::REFLECTION_DEPTH_FORMAT,
        )
    });
    pass.prepare(
        inputs.queue,
        inputs.camera.clip_from_world().inverse(),
        0.0,
        Some(plane.as_vec4()),
    );
    Some((pass, &environment.map))
}

/// A peer technique on one reflector. Returns what its mirrored renders drew, summed, and its
/// statistics.
fn record_peer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    peers: &mut Peers,
    pass: &PeerPass<'_>,
    timer: Option<&GpuTimer>,
) -> Result<(DrawCounts, PeerStats), RenderError> {
    let peer_views = &peers.views;
    let mut next = 0usize;
    let mut counts = DrawCounts::default();
    let stats = peers.frame.record(
        device,
        queue,
        &peers.reflector,
        encoder,
        pass.inputs,
        pass.output,
        pass.depth_stencil,
        timer.map(|t| t as &dyn crate::peers::PassTimer),
        |render_pass, view| {
            // Each mirrored render gets its own uniform buffer: all of them execute after
            // every write of this frame (see PeerFrame::record).
            let Some((buffer, bind_group)) = peer_views.get(next) else {
                return;
            };
            next += 1;
            queue.write_buffer(
                buffer,
                0,
                bytemuck::bytes_of(&ViewUniforms {
                    clip_from_world: view.clip_from_world.to_cols_array_2d(),
                    clip_plane: view.clip_plane_world.to_array(),
                    light_dir: pass.light_dir,
                }),
            );
            if let Some((sky, map)) = pass.sky {
                sky.draw(render_pass, map);
            }
            // Peers blur at full resolution with wide kernels: cull against the whole
            // mirrored view only.
            let frustum = pass.culling.then(|| mirrored_frustum(view, NdcRect::FULL));
            let drawn = pass.scene.draw_reflected(
                render_pass,
                pass.pipelines,
                bind_group,
                view,
                Some(pass.reflector),
                frustum.as_ref(),
                None,
            );
            counts = counts + drawn;
        },
    )?;
    Ok((counts, stats))
}

/// The mirrored view's volume through `rect` of the screen, cut below the reflector.
fn mirrored_frustum(view: &ReflectedView, rect: NdcRect) -> Frustum {
    Frustum::narrowed(view.clip_from_world, rect).with_plane(view.clip_plane_world)
}

/// The floor's screen rectangle `floor` grown by the reflection's reach (`reach_texels` texels
/// of a `reflection_size` buffer under a `size` screen, plus a pixel for rounding), or the
/// whole screen where the reach has no bound.
fn reach_rect(
    floor: NdcRect,
    reach_texels: Option<u32>,
    size: [u32; 2],
    reflection_size: [u32; 2],
) -> NdcRect {
    let Some(texels) = reach_texels else {
        return NdcRect::FULL;
    };
    let px_per_texel = (0..2)
        .map(|i| size[i] as f32 / reflection_size[i].max(1) as f32)
        .fold(1.0, f32::max);
    floor.expanded(texels as f32 * px_per_texel + 1.0, size)
}

/// Shows the reflectors' stencil masks: white inside any, black outside.
fn record_mask(
    pipeline: &wgpu::RenderPipeline,
    encoder: &mut wgpu::CommandEncoder,
    output: &wgpu::TextureView,
    depth_stencil: &wgpu::TextureView,
) {
    encoder.push_debug_group("debug stencil mask");
    let mut pass = color_pass(
        encoder,
        "debug stencil mask",
        ColorTarget::clear(output, wgpu::Color::BLACK),
        Some(read_only_depth_stencil(depth_stencil)),
        None,
    );
    pass.set_pipeline(pipeline);
    pass.set_stencil_reference(0);
    pass.draw(0..3, 0..1);
    drop(pass);
    encoder.pop_debug_group();
}

/// Stencil state that passes inside every reflector's mask (a stencil value other than the
/// reference 0 that everything else writes), writing nothing.
fn any_reflector_stencil() -> wgpu::StencilState {
    let face = wgpu::StencilFaceState {
        compare: wgpu::CompareFunction::NotEqual,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: wgpu::StencilOperation::Keep,
    };
    wgpu::StencilState {
        front: face,
        back: face,
        read_mask: glossy_reflect::StencilMask::DEFAULT.read_mask,
        write_mask: 0,
    }
}

/// WGSL of the stencil-mask debug view.
pub const MASK_SHADER: &str = include_str!("mask.wgsl");

fn mask_pipeline(
    device: &wgpu::Device,
    fullscreen: &Fullscreen,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("debug stencil mask"),
        source: wgpu::ShaderSource::Wgsl(MASK_SHADER.into()),
    });
    fullscreen.pipeline(
        device,
        &FullscreenPipeline {
            label: "debug stencil mask",
            bind_group_layouts: &[],
            module: &module,
            fragment_entry: "fs_main",
            constants: &[],
            target: format.into(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: MAIN_DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: any_reflector_stencil(),
                bias: wgpu::DepthBiasState::default(),
            }),
            sample_count: 1,
        },
    )
}
