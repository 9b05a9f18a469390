//! One frame of the reference renderer, in the paper's order: main pass with the floor writing
//! the stencil mask, then (for `mirror` and `glossy`, either model) the reflection from
//! glossy-reflect, or (for `mirror-fresnel`, `gauss-fullres`, `kawase-depth`, `accum-16`) a
//! peer technique of [`crate::peers`] (the glossy-peers crate), built by the first frame that
//! needs it.

use crate::culling::{screen_rect, Frustum, NdcRect};
use crate::peers::{PeerFrame, PeerInputs, PeerReflector, PeerStats, PeerTechnique};
use crate::scene_gpu::{DrawCounts, GpuScene, ScenePipelines, ViewUniforms, MAIN_DEPTH_FORMAT};
use crate::timing::GpuTimer;
use crate::RenderError;
use glossy_reflect::fullscreen::{
    color_pass, read_only_depth_stencil, ColorTarget, Fullscreen, FullscreenPipeline,
};
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, FrameInputs, FrameStats, GlossyReflector,
    GlossySettings, ReflectedView, ReflectionFrame, ReflectorDescriptor, ReflectorPlane,
    StencilMask,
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
    /// The floor's stencil mask: white inside, black outside.
    StencilMask,
}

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
        }
    }
}

/// What one frame drew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameReport {
    /// Triangles in the scene.
    pub triangles_scene: u64,
    /// Scene triangles submitted this frame: main pass plus mirrored pass.
    pub triangles_drawn: u64,
    /// The reflector's own statistics (`None` in mode `none`).
    pub reflection: Option<FrameStats>,
    /// How the mirrored pass clipped below the floor.
    pub clip_method: ClipMethod,
    /// The peer technique's statistics (peer modes only; `reflection` then carries its
    /// reflection size and own triangles too).
    pub peer: Option<PeerStats>,
    /// What the main pass drew after culling.
    pub main: DrawCounts,
    /// What the mirrored pass drew after culling, summed over a peer's mirrored renders
    /// (`None` when no mirrored pass ran: mode `none`, or the floor out of view).
    pub reflected: Option<DrawCounts>,
    /// The scissor of the mirrored pass in texels of the reflection buffer, `[x, y, width,
    /// height]` (`None`: the whole buffer).
    pub reflected_scissor: Option<[u32; 4]>,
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
    reflection: ReflectionFrame,
    main_view: (wgpu::Buffer, wgpu::BindGroup),
    reflected_view: (wgpu::Buffer, wgpu::BindGroup),
    depth_stencil: Option<([u32; 2], wgpu::TextureView)>,
    mask_pipeline: wgpu::RenderPipeline,
    output_format: wgpu::TextureFormat,
    /// The peer techniques, built by the first frame of a peer mode.
    peers: Option<Peers>,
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
        let pipelines = ScenePipelines::new(device, output_format, reflection_format, clip_method);
        // The default transparent background: scenes are closed or their sky is not reflected.
        let reflection = reflector.create_frame(device);
        let mask_pipeline = mask_pipeline(device, reflector.fullscreen(), output_format);
        Ok(Self {
            output_format,
            peers: None,
            mask_pipeline,
            main_view: pipelines.create_view(device, "main view"),
            reflected_view: pipelines.create_view(device, "reflected view"),
            pipelines,
            reflector,
            reflection,
            depth_stencil: None,
        })
    }

    /// Pipelines of the scene (for uploading scenes with [`GpuScene::new`]).
    pub fn pipelines(&self) -> &ScenePipelines {
        &self.pipelines
    }

    /// The reflector's per-frame state (plane fit, targets) for inspection.
    pub fn reflection(&self) -> &ReflectionFrame {
        &self.reflection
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

    /// Records one frame into `encoder`, drawing onto `output` (of `size`). With a `timer`
    /// (after its [`GpuTimer::begin_frame`]), every pass is timed under its name: `main`, then
    /// the reflector's `reflected`, `attenuation`, `blur`, `composite` where they run.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        plane: Option<ReflectorPlane>,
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
        let light = glam::Vec3::from(LIGHT_DIR).normalize();
        let light_dir = light.extend(if options.lit { 1.0 } else { 0.0 }).to_array();
        let settings = match options.mode {
            _ if options.debug == DebugView::StencilMask => None,
            Mode::None => None,
            Mode::Mirror => Some(GlossySettings::perfect_mirror()),
            Mode::Glossy => Some(options.glossy),
            Mode::MirrorFresnel | Mode::GaussFullres | Mode::KawaseDepth | Mode::Accum16 => None,
        };
        // The floor's footprint on screen; a floor out of view costs no reflection at all.
        let floor_rect = match (options.culling, plane) {
            (true, Some(_)) => scene
                .reflector_bounds()
                .and_then(|bounds| screen_rect(&bounds, camera.clip_from_world())),
            _ => Some(NdcRect::FULL),
        };
        let plane = plane.filter(|_| floor_rect.is_some());
        let peer_settings = options.mode.peer_settings(&options.glossy);
        let peer = match (options.mode.peer(), plane) {
            (Some(technique), Some(plane)) if options.debug != DebugView::StencilMask => {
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
        // Prepare (and so validate) the reflection before recording anything.
        let reflected = match (settings, plane) {
            (Some(settings), Some(plane)) => {
                let prepared = self.reflection.prepare(
                    device,
                    queue,
                    &self.reflector,
                    &FrameInputs {
                        camera: *camera,
                        plane,
                        output_size: size,
                        settings: &settings,
                        clip_method: self.pipelines.clip_method(),
                    },
                )?;
                Some(prepared)
            }
            _ => None,
        };
        queue.write_buffer(
            &self.main_view.0,
            0,
            bytemuck::bytes_of(&ViewUniforms {
                clip_from_world: camera.clip_from_world().to_cols_array_2d(),
                clip_plane: [0.0; 4],
                light_dir,
            }),
        );

        let main_counts;
        encoder.push_debug_group("main scene");
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: output,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(BACKGROUND),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_stencil,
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
            let frustum = options
                .culling
                .then(|| Frustum::from_clip(camera.clip_from_world()));
            main_counts = scene.draw_main(
                &mut pass,
                &self.pipelines,
                &self.main_view.1,
                camera.eye_world(),
                options.floor_texture,
                reflected.is_some() || peer.is_some() || options.debug == DebugView::StencilMask,
                frustum.as_ref(),
            );
        }
        encoder.pop_debug_group();
        if options.debug == DebugView::StencilMask {
            record_mask(&self.mask_pipeline, encoder, output, &depth_stencil);
        }

        let mut report = FrameReport {
            triangles_scene: scene.triangles(),
            triangles_drawn: main_counts.triangles,
            reflection: None,
            clip_method: self.pipelines.clip_method(),
            peer: None,
            main: main_counts,
            reflected: None,
            reflected_scissor: None,
        };
        if let (Some(inputs), Some(peers)) = (peer, self.peers.as_mut()) {
            let pipelines = &self.pipelines;
            let peer_views = &peers.views;
            let mut next = 0usize;
            let mut counts = DrawCounts::default();
            let stats = peers.frame.record(
                device,
                queue,
                &peers.reflector,
                encoder,
                &inputs,
                output,
                &depth_stencil,
                timer.map(|t| t as &dyn crate::peers::PassTimer),
                |pass, view| {
                    // Each mirrored render gets its own uniform buffer: all of them execute
                    // after every write of this frame (see PeerFrame::record).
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
                            light_dir,
                        }),
                    );
                    // Peers blur at full resolution with wide kernels: cull against the whole
                    // mirrored view only.
                    let frustum = options
                        .culling
                        .then(|| mirrored_frustum(view, NdcRect::FULL));
                    let drawn =
                        scene.draw_reflected(pass, pipelines, bind_group, view, frustum.as_ref());
                    counts = counts + drawn;
                },
            )?;
            report.triangles_drawn += counts.triangles;
            report.reflected = Some(counts);
            report.reflection = Some(FrameStats {
                reflection_size: stats.reflection_size,
                triangles: stats.triangles,
                gain: 1.0,
                ..FrameStats::default()
            });
            report.peer = Some(stats);
        }
        if let Some(prepared) = reflected {
            let view = prepared.view();
            queue.write_buffer(
                &self.reflected_view.0,
                0,
                bytemuck::bytes_of(&ViewUniforms {
                    clip_from_world: view.clip_from_world.to_cols_array_2d(),
                    clip_plane: view.clip_plane_world.to_array(),
                    light_dir,
                }),
            );
            let pipelines = &self.pipelines;
            let view_bind_group = &self.reflected_view.1;
            let timestamps = timer.and_then(|t| t.reflector_timestamps(prepared.recorded_passes()));
            let (rect, scissor) = match (options.culling, floor_rect) {
                (true, Some(floor)) => {
                    let reflection_size = prepared.targets().size();
                    let rect = reach_rect(floor, prepared.reach_texels(), size, reflection_size);
                    (rect, rect.scissor(reflection_size))
                }
                _ => (NdcRect::FULL, None),
            };
            let culled = options.culling.then(|| mirrored_frustum(view, rect));
            let mut counts = DrawCounts::default();
            prepared.record(
                device,
                encoder,
                &CompositeTarget {
                    color: output,
                    resolve_target: None,
                    depth: &depth_stencil,
                },
                timestamps,
                |pass, view| {
                    if let Some([x, y, width, height]) = scissor {
                        pass.set_scissor_rect(x, y, width, height);
                    }
                    counts = scene.draw_reflected(
                        pass,
                        pipelines,
                        view_bind_group,
                        view,
                        culled.as_ref(),
                    );
                },
            );
            report.triangles_drawn += counts.triangles;
            report.reflected = Some(counts);
            report.reflected_scissor = scissor.filter(|s| s[2..] != prepared.targets().size());
            report.reflection = Some(prepared.stats());
        }
        Ok(report)
    }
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

/// Shows the floor's stencil mask: white inside, black outside.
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
    pass.set_stencil_reference(StencilMask::DEFAULT.reference);
    pass.draw(0..3, 0..1);
    drop(pass);
    encoder.pop_debug_group();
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
                stencil: StencilMask::DEFAULT.inside_state(),
                bias: wgpu::DepthBiasState::default(),
            }),
            sample_count: 1,
        },
    )
}
