//! The winit application: window, surface, per-frame rendering, input, the scripted mode, and
//! surviving a lost device.
//!
//! Everything made on the device lives in [`Gfx`], next to the window it draws into; the
//! camera, settings and script live in [`App`]. A lost device (wgpu's device-lost callback,
//! recorded by [`Gpu`]) therefore costs one `Gfx`: it is dropped, surface first, and rebuilt
//! on a new device for the same window, and the run goes on from the same state.
//!
//! A frame the device does not finish within the frame timeout (issue 25) cannot be undone:
//! a scripted run fails with it; an interactive one shows it in the title (and in the panel
//! once the device has caught up), draws nothing until then, and still answers the window.
//! Either way the `Gfx` of a device still running a frame is leaked rather than dropped, since
//! dropping its queue or swapchain waits for the device to go idle.

mod frame;

use crate::blit::Blit;
use crate::camera::{fly_speed_mps, Camera};
use crate::report::{self, DeviceLoss, MemorySample, Messages, RunReport};
use crate::ui::{self, Settings, FRAME_HISTORY};
use crate::{resize_cycle, Outcome, Script, ViewerConfig, ViewerError};
use glossy_renderer::{
    FrameReport, Gpu, GpuScene, GpuTimer, RenderError, Renderer, OFFSCREEN_FORMAT,
};
use glossy_scene::lod::SceneLod;
use glossy_scene::Scene;
use std::collections::{HashSet, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// How long a scripted run waits for the window to take the size it asked for.
const RESIZE_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a scripted run may go without presenting a frame before it gives up.
const STALL_TIMEOUT: Duration = Duration::from_secs(120);
/// Every this many frames the renderer's passes are timed on the GPU: reading the timestamps
/// waits for the frame, so timing every frame would stall the pipeline.
const TIMING_INTERVAL: u64 = 4;
/// Orbit and look speed, radians per pixel of mouse movement.
const TURN_RAD_PER_PX: f32 = 0.005;
/// The frame after which the report's first memory sample is taken: late enough that the
/// start-up allocations (pipelines, scene upload, first targets, allocator pools) are done.
const REPORT_FRAME: u64 = 100;
/// A device lost again within this many frames of being recreated is not usable; the run
/// stops instead of recreating it forever.
const RELOST_FRAMES: u64 = 3;

pub(crate) fn run(config: ViewerConfig) -> (Result<Outcome, ViewerError>, RunReport) {
    let event_loop = match EventLoop::new() {
        Ok(event_loop) => event_loop,
        Err(e) => {
            return (
                Err(ViewerError::NoDisplay(e.to_string())),
                RunReport::default(),
            )
        }
    };
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App::new(config);
    let looped = event_loop
        .run_app(&mut app)
        .map_err(|e| ViewerError::EventLoop(e.to_string()));
    if app.at_end.is_none() {
        app.at_end = app
            .gfx
            .as_ref()
            .map(|g| report::sample(app.frames, &g.gpu.device));
    }
    let report = app.report();
    if app.wedged {
        // Dropping a device that still runs a frame waits for it, forever.
        if let Some(gfx) = app.gfx.take() {
            std::mem::forget(gfx);
        }
    }
    (looped.and_then(|()| app.outcome()), report)
}

/// Progress of a scripted run.
struct ScriptState {
    script: Script,
    /// Frames that count towards `script.frames`.
    counted: u32,
    /// The size asked for and when, until the window has it.
    pending: Option<([u32; 2], Instant)>,
    /// `script.resize_to` was asked for.
    resized_once: bool,
    /// The sizes of `script.resize_every`, and the index of the next one.
    cycle: Vec<[u32; 2]>,
    next_size: usize,
    /// Resizes the window took.
    resizes: u32,
    last_progress: Instant,
    done: bool,
    screenshot_size: Option<[u32; 2]>,
}

/// GPU objects tied to the window.
struct Gfx {
    window: Arc<Window>,
    gpu: Gpu,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    scene_gpu: GpuScene,
    /// Frame of the window's size in the format of `glossy render`.
    offscreen: Option<(wgpu::Texture, wgpu::TextureView)>,
    to_surface: Blit,
    to_frame: Blit,
    egui: Option<EguiGfx>,
    /// GPU timestamp timer of the renderer's passes (the one `glossy bench` uses), where the
    /// adapter has timestamp queries.
    timer: Option<GpuTimer>,
}

struct EguiGfx {
    ctx: egui::Context,
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
}

/// Mouse and keyboard state of the camera controls.
#[derive(Default)]
struct Controls {
    keys: HashSet<KeyCode>,
    shift: bool,
    cursor: Option<[f64; 2]>,
    orbiting: bool,
    looking: bool,
}

struct App {
    config: ViewerConfig,
    scene: Scene,
    /// The scene's reflection LOD chains ([`ViewerConfig::lod`]).
    lod: Option<SceneLod>,
    scene_name: String,
    view_names: Vec<String>,
    camera: Camera,
    settings: Settings,
    show_ui: bool,
    controls: Controls,
    gfx: Option<Gfx>,
    script: Option<ScriptState>,
    error: Option<ViewerError>,
    frames: u64,
    last_frame: Option<Instant>,
    frame_ms: VecDeque<f32>,
    report: Option<FrameReport>,
    /// GPU milliseconds of each pass of the last timed frame, and their span.
    gpu_pass_ms: Vec<(String, f64)>,
    gpu_note: Option<String>,
    message: String,
    screenshot_requested: bool,
    screenshot_counter: u32,
    minimised: bool,
    /// Adapter and backend of the current (or last) device.
    adapter: Option<(String, String)>,
    /// wgpu errors no error scope caught, from every device of the run; wgpu's default
    /// handler would panic.
    gpu_errors: Arc<Mutex<Messages>>,
    /// `config.simulate_device_loss_at` has struck.
    loss_simulated: bool,
    device_losses: Vec<DeviceLoss>,
    /// The panel's line about the last device loss.
    device_note: Option<String>,
    opened_at: Option<Instant>,
    last_presented_at: Option<Instant>,
    at_report_frame: Option<MemorySample>,
    at_end: Option<MemorySample>,
    /// The error of a frame that timed out while the device has not finished it yet.
    stalled: Option<String>,
    /// A frame has timed out on the current device: it must never be dropped.
    wedged: bool,
}

/// The panel's controls for `environment`, switched on.
fn environment_panel(environment: &crate::ViewerEnvironment) -> ui::EnvironmentPanel {
    ui::EnvironmentPanel {
        enabled: true,
        intensity: environment.settings.intensity,
        rotation_deg: environment.settings.rotation_rad.to_degrees(),
    }
}

/// Uploads `scene` with its reflection LOD chains `lod` (as `glossy render` does) and the
/// viewer's environment, prefiltered for this device.
fn upload(
    gpu: &Gpu,
    renderer: &Renderer,
    scene: &Scene,
    lod: Option<&SceneLod>,
    environment: Option<&crate::ViewerEnvironment>,
) -> Result<GpuScene, glossy_renderer::RenderError> {
    let pipelines = renderer.pipelines();
    let mut scene_gpu = match lod {
        Some(lod) => GpuScene::with_lod(&gpu.device, &gpu.queue, pipelines, scene, lod)?,
        None => GpuScene::new(&gpu.device, &gpu.queue, pipelines, scene)?,
    };
    if let Some(env) = environment {
        scene_gpu.set_environment(Some(glossy_renderer::environment::SceneEnvironment::new(
            &gpu.device,
            &gpu.queue,
            renderer.glossy_reflector(),
            &env.texels,
            env.settings,
            env.background,
        )?));
    }
    Ok(scene_gpu)
}

impl App {
    fn new(mut config: ViewerConfig) -> Self {
        let scene = std::mem::replace(&mut config.scene, empty_scene());
        let lod = config.lod.take();
        let script = config.script.clone().map(|script| ScriptState {
            cycle: script
                .resize_every
                .map(|_| resize_cycle(config.window_size))
                .unwrap_or_default(),
            script,
            counted: 0,
            pending: None,
            resized_once: false,
            next_size: 0,
            resizes: 0,
            last_progress: Instant::now(),
            done: false,
            screenshot_size: None,
        });
        Self {
            view_names: scene.view_names(),
            scene_name: config.scene_name.clone(),
            camera: Camera::from_view(&config.view),
            settings: Settings {
                environment: config.environment.as_ref().map(environment_panel),
                ..Settings::new(
                    config.options,
                    config.vsync,
                    config.display,
                    config.show_planes,
                )
            },
            show_ui: config.show_ui,
            scene,
            lod,
            config,
            controls: Controls::default(),
            gfx: None,
            script,
            error: None,
            frames: 0,
            last_frame: None,
            frame_ms: VecDeque::with_capacity(FRAME_HISTORY),
            report: None,
            gpu_pass_ms: Vec::new(),
            gpu_note: None,
            message: String::new(),
            screenshot_requested: false,
            screenshot_counter: 0,
            minimised: false,
            adapter: None,
            gpu_errors: Arc::new(Mutex::new(Messages::default())),
            loss_simulated: false,
            device_losses: Vec::new(),
            device_note: None,
            opened_at: None,
            last_presented_at: None,
            at_report_frame: None,
            at_end: None,
            stalled: None,
            wedged: false,
        }
    }

    /// The run's result once the event loop has ended.
    fn outcome(&mut self) -> Result<Outcome, ViewerError> {
        if let Some(error) = self.error.take() {
            return Err(error);
        }
        let Some((adapter, backend)) = self.adapter.clone() else {
            return Err(ViewerError::Window("the window never opened".into()));
        };
        if let Some(script) = &self.script {
            if !script.done {
                return Err(ViewerError::Script(format!(
                    "the window was closed after {} of {} frames",
                    self.frames, script.script.frames
                )));
            }
        }
        // A run with a report went on after GPU errors so as to count them; it fails now.
        let errors = self
            .gpu_errors
            .lock()
            .map(|m| m.clone())
            .unwrap_or_default();
        if errors.count > 0 {
            return Err(ViewerError::GpuErrors {
                count: errors.count,
                first: errors.first.first().cloned().unwrap_or_default(),
            });
        }
        Ok(Outcome {
            frames: self.frames,
            adapter,
            backend,
            screenshot_size: self.script.as_ref().and_then(|s| s.screenshot_size),
            device_losses: self.device_losses.clone(),
        })
    }

    /// What the run measured so far.
    fn report(&self) -> RunReport {
        let (log_errors, log_warnings, log_counted) = report::log_messages();
        let (adapter, backend) = self.adapter.clone().unwrap_or_default();
        RunReport {
            adapter,
            backend,
            frames: self.frames,
            resizes: self.script.as_ref().map_or(0, |s| s.resizes),
            elapsed_s: match (self.opened_at, self.last_presented_at) {
                (Some(a), Some(b)) => b.duration_since(a).as_secs_f64(),
                _ => 0.0,
            },
            at_frame_100: self.at_report_frame.clone(),
            at_end: self.at_end.clone(),
            gpu_errors: self
                .gpu_errors
                .lock()
                .map(|m| m.clone())
                .unwrap_or_default(),
            log_errors,
            log_warnings,
            log_counted,
            device_losses: self.device_losses.clone(),
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: ViewerError) {
        if self.error.is_none() {
            self.error = Some(error);
        }
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Gfx, ViewerError> {
        let [width, height] = self.config.window_size;
        let attributes = Window::default_attributes()
            .with_title(format!("glossy view: {}", self.scene_name))
            .with_inner_size(PhysicalSize::new(width, height));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| ViewerError::Window(e.to_string()))?,
        );
        self.opened_at = Some(Instant::now());
        self.open_gpu(window)
    }

    /// Everything on the device for `window`: a new device, its surface, pipelines, the scene
    /// upload, the panel's renderer and the timer. Used at the start and after a device loss.
    fn open_gpu(&mut self, window: Arc<Window>) -> Result<Gfx, ViewerError> {
        let mut gpu = Gpu::new(self.config.backend)?;
        gpu.set_frame_timeout(self.config.frame_timeout)?;
        let max = gpu.max_texture_side();
        let sizes = std::iter::once(self.config.window_size)
            .chain(self.script.as_ref().and_then(|s| s.script.resize_to));
        for [width, height] in sizes {
            if width > max || height > max {
                return Err(RenderError::InvalidSize { width, height, max }.into());
            }
        }
        let sink = self.gpu_errors.clone();
        gpu.device
            .on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut errors) = sink.lock() {
                    errors.push(&e.to_string());
                }
            }));
        let surface = gpu
            .instance
            .create_surface(window.clone())
            .map_err(|e| ViewerError::Surface(e.to_string()))?;
        if !gpu.adapter.is_surface_supported(&surface) {
            return Err(ViewerError::Surface(format!(
                "adapter {} ({}) cannot present to this window",
                gpu.info.name,
                gpu.backend_name()
            )));
        }
        let caps = surface.get_capabilities(&gpu.adapter);
        // An sRGB format, so the frame's sRGB values reach the screen unchanged; else the
        // blit encodes them by hand.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| ViewerError::Surface("the surface offers no format".into()))?;
        let alpha_mode = caps
            .alpha_modes
            .first()
            .copied()
            .unwrap_or(wgpu::CompositeAlphaMode::Auto);
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.clamp(1, max),
            height: size.height.clamp(1, max),
            present_mode: present_mode(self.settings.vsync),
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        let renderer = Renderer::new(
            &gpu.device,
            OFFSCREEN_FORMAT,
            self.settings.options.clip_method,
        )?;
        let scene_gpu = upload(
            &gpu,
            &renderer,
            &self.scene,
            self.lod.as_ref(),
            self.config.environment.as_ref(),
        )?;
        let to_surface = Blit::new(&gpu.device, format, "frame to surface");
        let to_frame = Blit::new(&gpu.device, OFFSCREEN_FORMAT, "debug reflection buffer");
        let title = format!(
            "glossy view: {} on {} ({})",
            self.scene_name,
            gpu.info.name,
            gpu.backend_name()
        );
        window.set_title(&title);
        let egui = self.show_ui_needed().then(|| {
            let ctx = egui::Context::default();
            let state = egui_winit::State::new(
                ctx.clone(),
                egui::ViewportId::ROOT,
                &window,
                Some(window.scale_factor() as f32),
                window.theme(),
                Some(gpu.max_texture_side() as usize),
            );
            let renderer = egui_wgpu::Renderer::new(
                &gpu.device,
                OFFSCREEN_FORMAT,
                egui_wgpu::RendererOptions::default(),
            );
            EguiGfx {
                ctx,
                state,
                renderer,
            }
        });
        let timer = GpuTimer::new(&gpu.device, &gpu.queue, GpuTimer::FRAME_CAPACITY);
        self.gpu_note = timer
            .is_none()
            .then(|| "no GPU pass times: the adapter lacks timestamp queries".into());
        self.adapter = Some((gpu.info.name.clone(), gpu.backend_name()));
        let mut gfx = Gfx {
            window,
            gpu,
            surface,
            config,
            renderer,
            scene_gpu,
            offscreen: None,
            to_surface,
            to_frame,
            egui,
            timer,
        };
        if size.width > 0 && size.height > 0 {
            gfx.configure();
        } else {
            self.minimised = true;
        }
        Ok(gfx)
    }

    /// Loses the device at the configured frame, lets wgpu report a loss, and recovers from
    /// one. Runs before each frame, so a frame is always drawn on a live device.
    fn watch_device(&mut self) -> Result<(), ViewerError> {
        let Some(gfx) = &self.gfx else {
            return Ok(());
        };
        if !self.loss_simulated && self.config.simulate_device_loss_at == Some(self.frames) {
            self.loss_simulated = true;
            gfx.gpu.simulate_loss();
        }
        // wgpu runs the device-lost callback from its maintenance; a cheap poll makes that
        // happen now for a loss the driver reported since the last frame.
        let _ = gfx.gpu.device.poll(wgpu::PollType::Poll);
        match gfx.gpu.lost() {
            Some(reason) => self.recover(reason),
            None => Ok(()),
        }
    }

    /// Replaces everything made on the lost device, keeping the window, camera and settings.
    fn recover(&mut self, reason: String) -> Result<(), ViewerError> {
        let frame = self.frames;
        if let Some(last) = self.device_losses.last() {
            if frame < last.frame + RELOST_FRAMES {
                return Err(ViewerError::DeviceLost(format!(
                    "the GPU device was lost again at frame {frame} ({reason}), {} frame(s) \
                     after being recreated",
                    frame - last.frame
                )));
            }
        }
        let Some(old) = self.gfx.take() else {
            return Ok(());
        };
        let window = old.window.clone();
        // All of it, surface included, before the new device's surface claims the window
        // (Vulkan allows one swapchain per window).
        drop(old);
        let gfx = self.open_gpu(window).map_err(|e| {
            ViewerError::DeviceLost(format!(
                "the GPU device was lost at frame {frame} ({reason}) and could not be \
                 recreated: {e}"
            ))
        })?;
        gfx.window.request_redraw();
        self.gfx = Some(gfx);
        let loss = DeviceLoss { frame, reason };
        self.device_note = Some(loss.note());
        log::warn!("{}", loss.note());
        self.device_losses.push(loss);
        Ok(())
    }

    /// egui is set up unless the panel is off for the whole run (scripted `--no-ui`); an
    /// interactive run can switch it on with H.
    fn show_ui_needed(&self) -> bool {
        self.show_ui || self.script.is_none()
    }

    fn go_to_view(&mut self, index: usize) {
        if let Some(view) = self.scene.views.get(index) {
            self.camera = Camera::from_view(view);
            self.message = format!("view {}", view.name);
        }
    }

    /// Adds a reflector in `add`'s plane (the scene's triangles in it, else a quad) or removes
    /// reflector `remove` (its triangles stay, as a plain surface), and uploads the scene again.
    fn edit_reflectors(
        &mut self,
        add: Option<glossy_scene::floor::PlaneChoice>,
        remove: Option<usize>,
    ) {
        let mut scene = self.scene.clone();
        let mut notes = Vec::new();
        if let Some(i) = remove.filter(|&i| i < scene.reflectors.len()) {
            scene.reflectors.remove(i);
            notes.push(format!("removed reflector {}", i + 1));
        }
        if let Some(choice) = add {
            let options = glossy_scene::floor::FloorOptions {
                planes: vec![choice],
                ..Default::default()
            };
            notes.extend(glossy_scene::floor::add_reflectors(&mut scene, &options));
        }
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        let lod = match self.lod.as_ref() {
            Some(lod) => match chains_after_edit(&self.scene, lod, &scene) {
                Ok(lod) => Some(lod),
                Err(e) => {
                    self.message = format!("cannot change the reflectors: {e}");
                    return;
                }
            },
            None => None,
        };
        match upload(
            &gfx.gpu,
            &gfx.renderer,
            &scene,
            lod.as_ref(),
            self.config.environment.as_ref(),
        ) {
            Ok(scene_gpu) => {
                gfx.scene_gpu = scene_gpu;
                self.scene = scene;
                self.lod = lod;
                // The switches follow reflector indices, which an edit moves.
                self.settings.options.disabled_reflectors = 0;
                self.message = notes.join("; ");
            }
            Err(e) => self.message = format!("cannot change the reflectors: {e}"),
        }
    }

    /// The panel's environment controls: a new intensity or rotation is a uniform (no new
    /// prefilter); switching on again prefilters the kept texels.
    fn apply_environment(&mut self, panel: ui::EnvironmentPanel) {
        let Some(environment) = self.config.environment.as_mut() else {
            return;
        };
        environment.settings = glossy_renderer::EnvironmentSettings {
            intensity: panel.intensity,
            rotation_rad: panel.rotation_deg.to_radians(),
        };
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        if !panel.enabled {
            gfx.scene_gpu.set_environment(None);
            return;
        }
        let result = match gfx.scene_gpu.environment_mut() {
            Some(current) => current
                .map
                .set_settings(&gfx.gpu.queue, environment.settings)
                .map_err(glossy_renderer::RenderError::from),
            None => upload(
                &gfx.gpu,
                &gfx.renderer,
                &self.scene,
                self.lod.as_ref(),
                Some(environment),
            )
            .map(|scene_gpu| gfx.scene_gpu = scene_gpu),
        };
        if let Err(e) = result {
            self.message = format!("environment: {e}");
        }
    }

    /// A dropped `.hdr` or `.exr` becomes the environment (intensity, rotation and background
    /// kept), prefiltered for the current scene; it replaces the environment only once it has
    /// loaded, so a bad file changes nothing.
    fn load_environment(&mut self, path: &std::path::Path) {
        let texels = match glossy_renderer::environment::read_equirect(path) {
            Ok(texels) => texels,
            Err(e) => {
                self.message = format!("cannot use `{}`: {e}", path.display());
                return;
            }
        };
        let environment = crate::ViewerEnvironment {
            texels,
            settings: self
                .config
                .environment
                .as_ref()
                .map(|e| e.settings)
                .unwrap_or_default(),
            background: self
                .config
                .environment
                .as_ref()
                .map_or(glossy_renderer::environment::Background::Environment, |e| {
                    e.background
                }),
        };
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        match upload(
            &gfx.gpu,
            &gfx.renderer,
            &self.scene,
            self.lod.as_ref(),
            Some(&environment),
        ) {
            Ok(scene_gpu) => {
                gfx.scene_gpu = scene_gpu;
                self.settings.environment = Some(environment_panel(&environment));
                self.config.environment = Some(environment);
                self.message = format!("environment: {}", path.display());
            }
            Err(e) => self.message = format!("cannot use `{}`: {e}", path.display()),
        }
    }

    fn load_dropped(&mut self, path: &std::path::Path) {
        let is_environment = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("hdr") || e.eq_ignore_ascii_case("exr"));
        if is_environment {
            self.load_environment(path);
            return;
        }
        let Some(loader) = self.config.loader.as_mut() else {
            self.message = format!(
                "cannot load `{}`: this viewer has no loader",
                path.display()
            );
            return;
        };
        let crate::ViewerScene { scene, lod } = match loader(path) {
            Ok(loaded) => loaded,
            Err(e) => {
                self.message = format!("cannot load `{}`: {e}", path.display());
                return;
            }
        };
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        match upload(
            &gfx.gpu,
            &gfx.renderer,
            &scene,
            lod.as_ref(),
            self.config.environment.as_ref(),
        ) {
            Ok(scene_gpu) => {
                gfx.scene_gpu = scene_gpu;
                self.lod = lod;
                self.scene_name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into(),
                );
                gfx.window.set_title(&format!(
                    "glossy view: {} on {} ({})",
                    self.scene_name,
                    gfx.gpu.info.name,
                    gfx.gpu.backend_name()
                ));
                self.view_names = scene.view_names();
                self.scene = scene;
                // A dropped file keeps the panel's choice: its own floor material (textures,
                // normal map, coat) where "floor material from the file" is on, else the
                // panel's values for every reflector.
                if self.scene.views.is_empty() {
                    self.camera.frame(&self.scene.bounds());
                } else {
                    self.go_to_view(0);
                }
                self.message = format!("loaded {}", self.scene_name);
            }
            Err(e) => self.message = format!("cannot load `{}`: {e}", path.display()),
        }
    }

    fn on_key(&mut self, code: KeyCode, pressed: bool, repeat: bool) {
        if pressed {
            self.controls.keys.insert(code);
        } else {
            self.controls.keys.remove(&code);
        }
        if !pressed || repeat {
            return;
        }
        let digit = match code {
            KeyCode::Digit1 => Some(0),
            KeyCode::Digit2 => Some(1),
            KeyCode::Digit3 => Some(2),
            KeyCode::Digit4 => Some(3),
            KeyCode::Digit5 => Some(4),
            KeyCode::Digit6 => Some(5),
            KeyCode::Digit7 => Some(6),
            KeyCode::Digit8 => Some(7),
            KeyCode::Digit9 => Some(8),
            _ => None,
        };
        if let Some(i) = digit {
            self.go_to_view(i);
        }
        match code {
            KeyCode::KeyF => self.camera.frame(&self.scene.bounds()),
            KeyCode::F12 => self.screenshot_requested = true,
            KeyCode::KeyH if self.gfx.as_ref().is_some_and(|g| g.egui.is_some()) => {
                self.show_ui = !self.show_ui;
            }
            _ => {}
        }
    }

    /// Fly mode: held WASD/QE keys move the camera by `dt`.
    fn fly(&mut self, dt_s: f32) {
        let k = &self.controls.keys;
        let axis = |plus: KeyCode, minus: KeyCode| {
            f32::from(u8::from(k.contains(&plus))) - f32::from(u8::from(k.contains(&minus)))
        };
        let forward = axis(KeyCode::KeyW, KeyCode::KeyS);
        let right = axis(KeyCode::KeyD, KeyCode::KeyA);
        let up = axis(KeyCode::KeyE, KeyCode::KeyQ);
        if forward == 0.0 && right == 0.0 && up == 0.0 {
            return;
        }
        let boost = if self.controls.shift { 4.0 } else { 1.0 };
        let step = fly_speed_mps(&self.scene.bounds()) * boost * dt_s.min(0.25);
        self.camera.fly(forward * step, right * step, up * step);
    }

    fn on_cursor(&mut self, x: f64, y: f64) {
        if let Some([px, py]) = self.controls.cursor {
            let (dx, dy) = ((x - px) as f32, (y - py) as f32);
            if self.controls.orbiting {
                self.camera
                    .orbit(-dx * TURN_RAD_PER_PX, dy * TURN_RAD_PER_PX);
            } else if self.controls.looking {
                self.camera
                    .look(-dx * TURN_RAD_PER_PX, -dy * TURN_RAD_PER_PX);
            }
        }
        self.controls.cursor = Some([x, y]);
    }

    /// Counts a presented frame of a scripted run and asks for its resizes: `resize_to` half-way,
    /// or the next size of the cycle every `resize_every` frames.
    fn advance_script(&mut self, size: [u32; 2]) {
        let Some(s) = self.script.as_mut() else {
            return;
        };
        let now = Instant::now();
        s.last_progress = now;
        match s.pending {
            Some((target, _)) => {
                if size == target {
                    s.pending = None;
                    s.resizes += 1;
                    s.counted += 1;
                }
                // Frames at the old size while the window manager catches up do not count.
            }
            None => s.counted += 1,
        }
        if s.pending.is_none() {
            let frames = s.script.frames;
            let next = match (s.script.resize_to, s.script.resize_every) {
                (Some(target), _) => {
                    (!s.resized_once && s.counted >= (frames / 2).max(1)).then(|| {
                        s.resized_once = true;
                        target
                    })
                }
                // The last frames keep the size they reached: no resize is left pending at the
                // end, so the screenshot's frame is counted like any other.
                (None, Some(every)) if s.counted < frames && s.counted % every.max(1) == 0 => {
                    let target = s.cycle.get(s.next_size % s.cycle.len().max(1)).copied();
                    s.next_size += 1;
                    target
                }
                _ => None,
            };
            if let Some(target) = next {
                if target == size {
                    // The window has it already; waiting for a Resized would stall the run.
                    s.resizes += 1;
                } else {
                    s.pending = Some((target, now));
                    if let Some(gfx) = &self.gfx {
                        // `Some` means the size was applied at once; Resized follows either way.
                        let _ = gfx
                            .window
                            .request_inner_size(PhysicalSize::new(target[0], target[1]));
                    }
                }
            }
        }
        if s.screenshot_size.is_some() {
            s.done = true;
        }
    }

    /// Stops a scripted run that is done or stuck.
    fn check_script(&mut self, event_loop: &ActiveEventLoop) {
        let Some(s) = &self.script else {
            return;
        };
        if s.done {
            event_loop.exit();
            return;
        }
        if let Some((target, asked)) = s.pending {
            if asked.elapsed() > RESIZE_TIMEOUT {
                let error = ViewerError::Script(format!(
                    "the window did not take the size {}x{} within {} s",
                    target[0],
                    target[1],
                    RESIZE_TIMEOUT.as_secs()
                ));
                self.fail(event_loop, error);
                return;
            }
        }
        if s.last_progress.elapsed() > STALL_TIMEOUT {
            let error = ViewerError::Script(format!(
                "no frame was presented for {} s (is the window minimised?)",
                STALL_TIMEOUT.as_secs()
            ));
            self.fail(event_loop, error);
        }
    }
}

impl App {
    /// Whether a frame may be drawn: `false` while a frame that timed out still runs on the
    /// device (a non-blocking check; each frame's own wait is bounded where it is submitted).
    fn stall_is_over(&mut self) -> bool {
        let Some(gfx) = &self.gfx else {
            return true;
        };
        if self.stalled.is_some() {
            let polled = gfx.gpu.device.poll(wgpu::PollType::Poll);
            if !polled.is_ok_and(|status| status.is_queue_empty()) {
                return false;
            }
            // The device caught up: drawing resumes, the panel keeps the message.
            self.stalled = None;
            self.wedged = false;
            gfx.window
                .set_title(&format!("glossy view: {}", self.scene_name));
        }
        true
    }

    /// A frame did not finish in time: a scripted run fails with it; an interactive one
    /// shows it and waits for the device ([`stall_is_over`](Self::stall_is_over)).
    fn frame_timed_out(&mut self, error: RenderError) -> Result<(), ViewerError> {
        self.wedged = true;
        if self.script.is_some() {
            return Err(error.into());
        }
        let text = format!("{error}; waiting for the GPU to finish it");
        log::error!("{text}");
        if let Some(gfx) = &self.gfx {
            gfx.window
                .set_title(&format!("glossy view: {}: {text}", self.scene_name));
        }
        self.message = text.clone();
        self.stalled = Some(text);
        Ok(())
    }

    /// Turns an error wgpu reported outside any error scope into the viewer's error, unless
    /// the run has a report: then it goes on, counting them, and fails at its end.
    fn check_gpu_error(&self) -> Result<(), ViewerError> {
        if self.config.report {
            return Ok(());
        }
        let first = self
            .gpu_errors
            .lock()
            .ok()
            .and_then(|errors| errors.first.first().cloned());
        match first {
            Some(e) => Err(ViewerError::Surface(format!("GPU error: {e}"))),
            None => Ok(()),
        }
    }

    /// Whether the current device has been lost (an error of the frame is then its symptom).
    fn device_lost(&self) -> bool {
        self.gfx.as_ref().is_some_and(|g| {
            let _ = g.gpu.device.poll(wgpu::PollType::Poll);
            g.gpu.lost().is_some()
        })
    }
}

impl Gfx {
    fn configure(&mut self) {
        self.surface.configure(&self.gpu.device, &self.config);
    }

    /// The frame texture, (re)created for `size`.
    fn offscreen_view(&mut self, size: [u32; 2]) -> wgpu::TextureView {
        if let Some((texture, view)) = &self.offscreen {
            if texture.width() == size[0] && texture.height() == size[1] {
                return view.clone();
            }
        }
        let texture = glossy_renderer::create_frame_texture(&self.gpu.device, "viewer frame", size);
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.offscreen = Some((texture, view.clone()));
        view
    }
}

/// The chains of `edited`, a reflector edit of `scene` whose chains are `lod`. An edit that
/// leaves `scene`'s meshes as they were (a reflector removed, a ground quad added) keeps them,
/// and a new mesh has level 0 only, as `glossy render` would build for a quad (too few
/// triangles to simplify). One that takes triangles out of a mesh into a new reflector changes
/// the objects the chains index, so the edited scene is simplified afresh
/// ([`glossy_scene::lod::build_lod`], the cathedral included: there is no `glossy render`
/// command for an edited scene to match).
fn chains_after_edit(
    scene: &Scene,
    lod: &SceneLod,
    edited: &Scene,
) -> Result<SceneLod, glossy_scene::lod::LodError> {
    let kept = edited.meshes.len() >= scene.meshes.len()
        && lod.meshes.len() == scene.meshes.len()
        && edited.meshes[..scene.meshes.len()] == scene.meshes[..];
    if !kept {
        let settings = glossy_scene::lod::LodSettings::default();
        return glossy_scene::lod::build_lod(edited, &settings, &mut |_| {});
    }
    let mut chains = lod.clone();
    let added = glossy_scene::lod::SceneLod::none(edited);
    chains
        .meshes
        .extend(added.meshes.into_iter().skip(scene.meshes.len()));
    Ok(chains)
}

fn present_mode(vsync: bool) -> wgpu::PresentMode {
    if vsync {
        wgpu::PresentMode::AutoVsync
    } else {
        wgpu::PresentMode::AutoNoVsync
    }
}

/// Placeholder while the scene lives in `App::scene`.
fn empty_scene() -> Scene {
    Scene {
        name: String::new(),
        meshes: Vec::new(),
        materials: Vec::new(),
        textures: Vec::new(),
        reflectors: Vec::new(),
        views: Vec::new(),
        lights: Vec::new(),
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(gfx) => {
                gfx.window.request_redraw();
                self.gfx = Some(gfx);
                if let Err(e) = self.check_gpu_error() {
                    self.fail(event_loop, e);
                }
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let consumed = match self.gfx.as_mut() {
            Some(Gfx {
                window,
                egui: Some(egui_gfx),
                ..
            }) if self.show_ui => egui_gfx.state.on_window_event(window, &event).consumed,
            _ => false,
        };
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                self.minimised = size.width == 0 || size.height == 0;
                if let Some(gfx) = self.gfx.as_mut() {
                    if !self.minimised {
                        let max = gfx.gpu.max_texture_side();
                        gfx.config.width = size.width.min(max);
                        gfx.config.height = size.height.min(max);
                        gfx.configure();
                    }
                    gfx.window.request_redraw();
                }
            }
            WindowEvent::ScaleFactorChanged { .. } => {
                if let Some(gfx) = &self.gfx {
                    gfx.window.request_redraw();
                }
            }
            WindowEvent::DroppedFile(path) => self.load_dropped(&path),
            WindowEvent::ModifiersChanged(m) => self.controls.shift = m.state().shift_key(),
            WindowEvent::KeyboardInput { event, .. } if !consumed => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    self.on_key(code, event.state == ElementState::Pressed, event.repeat);
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let pressed = state == ElementState::Pressed;
                // Presses over the panel belong to it; releases always end a drag.
                if !pressed || !consumed {
                    match button {
                        MouseButton::Left => self.controls.orbiting = pressed,
                        MouseButton::Right => self.controls.looking = pressed,
                        _ => {}
                    }
                }
            }
            WindowEvent::CursorMoved { position, .. } => self.on_cursor(position.x, position.y),
            WindowEvent::CursorLeft { .. } => self.controls.cursor = None,
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                self.camera.zoom(steps);
            }
            WindowEvent::Focused(false) => {
                self.controls.keys.clear();
                self.controls.orbiting = false;
                self.controls.looking = false;
            }
            WindowEvent::RedrawRequested => {
                let result = match self.frame() {
                    // First: the device-lost check polls the device, which on GL waits for
                    // the submission a timed-out frame is stuck in.
                    Err(ViewerError::Render(e @ RenderError::FrameTimeout { .. })) => {
                        self.frame_timed_out(e)
                    }
                    // The device went while the frame was drawn: the next frame recovers and
                    // draws it again (a scripted run counts only presented frames).
                    Err(_) if self.device_lost() => self.watch_device(),
                    other => other,
                };
                if let Err(e) = result.and_then(|()| self.check_gpu_error()) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.check_script(event_loop);
        if self.minimised || self.stalled.is_some() {
            // Nothing to draw; wake up now and then for the script's time-outs.
            event_loop.set_control_flow(ControlFlow::WaitUntil(
                Instant::now() + Duration::from_millis(100),
            ));
        } else {
            event_loop.set_control_flow(ControlFlow::Poll);
            if let Some(gfx) = &self.gfx {
                gfx.window.request_redraw();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::chains_after_edit;
    use glossy_scene::floor::{self, FloorOptions, PlaneChoice};
    use glossy_scene::lod::{build_lod, LodSettings, SceneLod};
    use glossy_scene::Scene;

    fn cathedral() -> (Scene, SceneLod) {
        let options = glossy_scene::cathedral::CathedralOptions { detail: 0.25 };
        let scene = glossy_scene::cathedral::cathedral(&options).unwrap();
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        assert!(lod.depth() > 1, "the test needs coarser levels");
        (scene, lod)
    }

    #[test]
    fn an_edit_that_keeps_the_meshes_keeps_the_chains() {
        let (scene, lod) = cathedral();
        let mut removed = scene.clone();
        removed.reflectors.clear();
        assert_eq!(chains_after_edit(&scene, &lod, &removed).unwrap(), lod);
        // A plane with no triangles of the scene in it gets a ground quad: one more mesh, with
        // level 0 only.
        let mut added = scene.clone();
        let options = FloorOptions {
            planes: vec![PlaneChoice::Height(-3.0)],
            ..Default::default()
        };
        floor::add_reflectors(&mut added, &options);
        assert_eq!(added.meshes.len(), scene.meshes.len() + 1);
        let chains = chains_after_edit(&scene, &lod, &added).unwrap();
        assert_eq!(chains.meshes.len(), added.meshes.len());
        assert_eq!(chains.meshes[..lod.meshes.len()], lod.meshes[..]);
        assert!(chains
            .meshes
            .last()
            .unwrap()
            .objects
            .iter()
            .all(|o| o.levels.is_empty()));
    }

    #[test]
    fn an_edit_that_changes_a_mesh_simplifies_the_edited_scene() {
        let (scene, lod) = cathedral();
        let mut edited = scene.clone();
        let mesh = edited
            .meshes
            .iter_mut()
            .max_by_key(|m| m.indices.len())
            .unwrap();
        let keep = mesh.indices.len() / 2 / 3 * 3;
        mesh.indices.truncate(keep);
        let chains = chains_after_edit(&scene, &lod, &edited).unwrap();
        let fresh = build_lod(&edited, &LodSettings::default(), &mut |_| {}).unwrap();
        assert_eq!(chains, fresh);
    }
}
