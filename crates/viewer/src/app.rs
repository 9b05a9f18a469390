//! The winit application: window, surface, per-frame rendering, input and the scripted mode.

use crate::blit::{Blit, BlitParams};
use crate::camera::{fly_speed_mps, Camera};
use crate::planes_overlay;
use crate::screenshot;
use crate::ui::{self, Display, Settings, FRAME_HISTORY};
use crate::{Outcome, Script, ViewerConfig, ViewerError};
use glossy_renderer::{
    camera_for_view, read_texture, reflector_plane, FrameReport, Gpu, GpuScene, GpuTimer, Mode,
    RenderError, Renderer, OFFSCREEN_FORMAT,
};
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
/// Passes the timer has room for: `main` and the reflector's four, or a peer technique's
/// (accum-16 times 33); as many as `glossy bench` allows.
const TIMED_PASSES: u32 = 64;
/// Orbit and look speed, radians per pixel of mouse movement.
const TURN_RAD_PER_PX: f32 = 0.005;

pub(crate) fn run(config: ViewerConfig) -> Result<Outcome, ViewerError> {
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App::new(config);
    event_loop
        .run_app(&mut app)
        .map_err(|e| ViewerError::EventLoop(e.to_string()))?;
    if let Some(error) = app.error.take() {
        return Err(error);
    }
    let (adapter, backend) = match &app.gfx {
        Some(g) => (g.gpu.info.name.clone(), g.gpu.backend_name()),
        None => return Err(ViewerError::Window("the window never opened".into())),
    };
    if let Some(script) = &app.script {
        if !script.done {
            return Err(ViewerError::Script(format!(
                "the window was closed after {} of {} frames",
                app.frames, script.script.frames
            )));
        }
    }
    Ok(Outcome {
        frames: app.frames,
        adapter,
        backend,
        screenshot_size: app.script.as_ref().and_then(|s| s.screenshot_size),
    })
}

/// Progress of a scripted run.
struct ScriptState {
    script: Script,
    /// Frames that count towards `script.frames`.
    counted: u32,
    /// When the resize was asked for, until the window has the new size.
    resize_asked: Option<Instant>,
    resized: bool,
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
    /// The first wgpu error no error scope caught; wgpu's default would panic.
    gpu_error: Arc<Mutex<Option<String>>>,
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
}

impl App {
    fn new(mut config: ViewerConfig) -> Self {
        let scene = std::mem::replace(&mut config.scene, empty_scene());
        let script = config.script.clone().map(|script| ScriptState {
            script,
            counted: 0,
            resize_asked: None,
            resized: false,
            last_progress: Instant::now(),
            done: false,
            screenshot_size: None,
        });
        Self {
            view_names: scene.view_names(),
            scene_name: config.scene_name.clone(),
            camera: Camera::from_view(&config.view),
            settings: Settings::new(
                config.options,
                config.vsync,
                config.display,
                config.show_planes,
            ),
            show_ui: config.show_ui,
            scene,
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
        let gpu = Gpu::new(self.config.backend)?;
        let max = gpu.max_texture_side();
        let sizes = std::iter::once(self.config.window_size)
            .chain(self.script.as_ref().and_then(|s| s.script.resize_to));
        for [width, height] in sizes {
            if width > max || height > max {
                return Err(RenderError::InvalidSize { width, height, max }.into());
            }
        }
        let gpu_error = Arc::new(Mutex::new(None::<String>));
        let sink = gpu_error.clone();
        gpu.device
            .on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut slot) = sink.lock() {
                    slot.get_or_insert_with(|| e.to_string());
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
        let scene_gpu = GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &self.scene)?;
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
        let timer = GpuTimer::new(&gpu.device, &gpu.queue, TIMED_PASSES);
        if timer.is_none() {
            self.gpu_note = Some("no GPU pass times: the adapter lacks timestamp queries".into());
        }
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
            gpu_error,
        };
        if size.width > 0 && size.height > 0 {
            gfx.configure();
        } else {
            self.minimised = true;
        }
        Ok(gfx)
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

    fn load_dropped(&mut self, path: &std::path::Path) {
        let Some(loader) = self.config.loader.as_mut() else {
            self.message = format!(
                "cannot load `{}`: this viewer has no loader",
                path.display()
            );
            return;
        };
        let scene = match loader(path) {
            Ok(scene) => scene,
            Err(e) => {
                self.message = format!("cannot load `{}`: {e}", path.display());
                return;
            }
        };
        let Some(gfx) = self.gfx.as_mut() else {
            return;
        };
        match GpuScene::new(
            &gfx.gpu.device,
            &gfx.gpu.queue,
            gfx.renderer.pipelines(),
            &scene,
        ) {
            Ok(scene_gpu) => {
                gfx.scene_gpu = scene_gpu;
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

    fn frame(&mut self) -> Result<(), ViewerError> {
        let now = Instant::now();
        let dt_s = self
            .last_frame
            .map_or(0.0, |t| now.duration_since(t).as_secs_f32());
        if let Some(last) = self.last_frame {
            if self.frame_ms.len() == FRAME_HISTORY {
                self.frame_ms.pop_front();
            }
            self.frame_ms
                .push_back(now.duration_since(last).as_secs_f32() * 1e3);
        }
        self.last_frame = Some(now);
        self.fly(dt_s);

        let Some(gfx) = self.gfx.as_mut() else {
            return Ok(());
        };
        if gfx.config.present_mode != present_mode(self.settings.vsync) {
            gfx.config.present_mode = present_mode(self.settings.vsync);
            gfx.configure();
        }
        let size = gfx.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(());
        }
        let max = gfx.gpu.max_texture_side();
        let size = [size.width.min(max), size.height.min(max)];
        if [gfx.config.width, gfx.config.height] != size {
            gfx.config.width = size[0];
            gfx.config.height = size[1];
            gfx.configure();
        }
        let surface_texture = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => t,
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(())
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.configure();
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(ViewerError::Surface(
                    "validation error while acquiring the next frame".into(),
                ))
            }
        };
        let frame_view = gfx.offscreen_view(size);
        let device = &gfx.gpu.device;
        let queue = &gfx.gpu.queue;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("viewer frame"),
        });

        // The scene.
        let camera = camera_for_view(&self.camera.to_view(), size);
        let plane = reflector_plane(&self.scene);
        let options = self.settings.render_options();
        // Time this frame's passes when the panel can show them.
        let timer = gfx
            .timer
            .as_ref()
            .filter(|_| self.show_ui && self.frames.is_multiple_of(TIMING_INTERVAL));
        if let Some(t) = timer {
            t.begin_frame();
        }
        let result = gfx.renderer.render(
            device,
            queue,
            &mut encoder,
            &gfx.scene_gpu,
            plane,
            &camera,
            &frame_view,
            size,
            &options,
            timer,
        );
        let report = match result {
            Ok(report) => {
                if self.message.starts_with("no reflection") {
                    self.message.clear();
                }
                report
            }
            // The eye under the floor, or a setting out of range: interactively, the frame
            // without reflection and the reason in the panel; a scripted run fails instead,
            // since its screenshot must be the image asked for.
            Err(RenderError::Reflect(e)) if self.script.is_none() => {
                self.message = format!("no reflection: {e}");
                let fallback = glossy_renderer::RenderOptions {
                    mode: Mode::None,
                    ..options
                };
                if let Some(t) = timer {
                    t.begin_frame();
                }
                gfx.renderer.render(
                    device,
                    queue,
                    &mut encoder,
                    &gfx.scene_gpu,
                    plane,
                    &camera,
                    &frame_view,
                    size,
                    &fallback,
                    timer,
                )?
            }
            Err(e) => return Err(e.into()),
        };
        if let Some(t) = timer {
            t.resolve(&mut encoder);
        }
        let reflecting = report.reflection.is_some();
        self.report = Some(report);

        // Debug views of the reflection buffer replace the frame.
        if matches!(
            self.settings.display,
            Display::ReflectionBuffer | Display::BlurredReflection
        ) {
            match (reflecting, gfx.renderer.reflection().targets()) {
                (true, targets) => {
                    let source = if self.settings.display == Display::BlurredReflection
                        && options.glossy.blur
                        && options.mode == Mode::Glossy
                    {
                        targets.blurred_view()
                    } else {
                        targets.color_view()
                    };
                    let t = targets.size();
                    gfx.to_frame.record(
                        device,
                        queue,
                        &mut encoder,
                        source,
                        &frame_view,
                        BlitParams {
                            scale: [t[0] as f32 / size[0] as f32, t[1] as f32 / size[1] as f32],
                            opaque: true,
                        },
                    );
                }
                _ => self.message = "no reflection buffer in this mode".into(),
            }
        }

        // The panel.
        let mut actions = ui::Actions::default();
        if let (Some(egui_gfx), true) = (gfx.egui.as_mut(), self.show_ui) {
            let reflection = gfx.renderer.reflection();
            let segments = match (reflection.plane_fit(), reflection.attenuation_placement()) {
                (Some(fit), Some(at))
                    if self.settings.show_planes && reflecting && options.mode == Mode::Glossy =>
                {
                    planes_overlay::segments(fit, &at, &camera, size)
                }
                _ => Vec::new(),
            };
            let eye_height_m = match plane {
                Some(p) => p.height_of(self.camera.eye),
                None => self.camera.eye.y,
            };
            let adapter = gfx.gpu.info.name.clone();
            let backend = gfx.gpu.backend_name();
            let info = ui::Info {
                adapter: &adapter,
                backend: &backend,
                scene: &self.scene_name,
                triangles: self.scene.triangle_count() as u64,
                views: &self.view_names,
                eye_height_m,
                size,
                frame_ms: &self.frame_ms,
                gpu_pass_ms: &self.gpu_pass_ms,
                gpu_note: self.gpu_note.as_deref(),
                report: self.report.as_ref(),
                message: &self.message,
                plane_segments: &segments,
            };
            let raw = egui_gfx.state.take_egui_input(&gfx.window);
            let ppp = egui_gfx.ctx.pixels_per_point();
            let settings = &mut self.settings;
            let cam = &mut self.camera;
            let mut output = egui_gfx.ctx.run_ui(raw, |ui| {
                actions = ui::panel(ui, settings, cam, &info, ppp);
            });
            egui_gfx
                .state
                .handle_platform_output(&gfx.window, std::mem::take(&mut output.platform_output));
            let primitives = egui_gfx
                .ctx
                .tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
            let screen = egui_wgpu::ScreenDescriptor {
                size_in_pixels: size,
                pixels_per_point: output.pixels_per_point,
            };
            for (id, deltas) in &output.textures_delta.set {
                for delta in deltas {
                    egui_gfx.renderer.update_texture(device, queue, *id, delta);
                }
            }
            let extra =
                egui_gfx
                    .renderer
                    .update_buffers(device, queue, &mut encoder, &primitives, &screen);
            encoder.push_debug_group("egui panel");
            {
                let mut pass = encoder
                    .begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("egui panel"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view: &frame_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Load,
                                store: wgpu::StoreOp::Store,
                            },
                        })],
                        depth_stencil_attachment: None,
                        timestamp_writes: None,
                        occlusion_query_set: None,
                        multiview_mask: None,
                    })
                    .forget_lifetime();
                egui_gfx.renderer.render(&mut pass, &primitives, &screen);
            }
            encoder.pop_debug_group();
            if !extra.is_empty() {
                queue.submit(extra);
            }
            for id in &output.textures_delta.free {
                egui_gfx.renderer.free_texture(id);
            }
            // Every delta is applied above; egui checks that none is dropped unhandled.
            output.textures_delta.clear();
        }

        // Onto the window.
        let surface_view = surface_texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        gfx.to_surface.record(
            device,
            queue,
            &mut encoder,
            &frame_view,
            &surface_view,
            BlitParams {
                scale: [1.0, 1.0],
                opaque: false,
            },
        );

        let script_last = self.script.as_ref().is_some_and(|s| {
            s.counted + 1 >= s.script.frames && (s.script.resize_to.is_none() || s.resized)
        });
        let want_shot = actions.screenshot || self.screenshot_requested || script_last;
        self.screenshot_requested = false;
        if want_shot {
            let texture = gfx
                .offscreen
                .as_ref()
                .map(|(t, _)| t.clone())
                .ok_or_else(|| ViewerError::Surface("no frame texture".into()))?;
            let image = read_texture(&gfx.gpu, encoder, &texture, size)?;
            if script_last {
                let path = self.script.as_ref().map(|s| s.script.screenshot.clone());
                if let Some(path) = path {
                    screenshot::write_png(&image, &path)
                        .map_err(|reason| ViewerError::Screenshot { path, reason })?;
                }
                if let Some(s) = self.script.as_mut() {
                    s.screenshot_size = Some(size);
                }
            } else {
                let path = screenshot::next_path(
                    &self.config.screenshot_dir,
                    &mut self.screenshot_counter,
                );
                self.message = match screenshot::write_png(&image, &path) {
                    Ok(()) => format!("screenshot {}", path.display()),
                    Err(e) => format!("cannot write screenshot `{}`: {e}", path.display()),
                };
            }
        } else {
            queue.submit([encoder.finish()]);
        }
        if let Some(t) = timer {
            match t.read(&gfx.gpu.device) {
                Ok(timings) => {
                    self.gpu_pass_ms = timings
                        .passes
                        .iter()
                        .map(|p| (p.name.to_string(), p.ms))
                        .collect();
                    self.gpu_pass_ms.push(("span".into(), timings.span_ms));
                }
                Err(e) => self.gpu_note = Some(format!("no GPU pass times: {e}")),
            }
        }
        gfx.window.pre_present_notify();
        queue.present(surface_texture);
        self.frames += 1;

        if let Some(i) = actions.view {
            self.go_to_view(i);
        }
        if actions.frame_scene {
            self.camera.frame(&self.scene.bounds());
        }
        self.advance_script(size);
        Ok(())
    }

    /// Counts a presented frame of a scripted run and asks for the resize half-way.
    fn advance_script(&mut self, size: [u32; 2]) {
        let Some(s) = self.script.as_mut() else {
            return;
        };
        s.last_progress = Instant::now();
        match s.script.resize_to {
            Some(target) if !s.resized => {
                if s.resize_asked.is_some() {
                    if size == target {
                        s.resized = true;
                        s.counted += 1;
                    }
                    // Frames at the old size while the window manager catches up do not count.
                } else {
                    s.counted += 1;
                    if s.counted >= (s.script.frames / 2).max(1) {
                        s.resize_asked = Some(Instant::now());
                        if let Some(gfx) = &self.gfx {
                            // `Some` means the size was applied at once; Resized follows either way.
                            let _ = gfx
                                .window
                                .request_inner_size(PhysicalSize::new(target[0], target[1]));
                        }
                    }
                }
            }
            _ => s.counted += 1,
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
        if let Some(asked) = s.resize_asked {
            if !s.resized && asked.elapsed() > RESIZE_TIMEOUT {
                let target = s.script.resize_to.unwrap_or_default();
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
    /// Turns an error wgpu reported outside any error scope into the viewer's error.
    fn check_gpu_error(&self) -> Result<(), ViewerError> {
        let Some(gfx) = &self.gfx else {
            return Ok(());
        };
        let error = gfx.gpu_error.lock().ok().and_then(|mut slot| slot.take());
        match error {
            Some(e) => Err(ViewerError::Surface(format!(
                "GPU error: {}",
                e.split_whitespace().collect::<Vec<_>>().join(" ")
            ))),
            None => Ok(()),
        }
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
        let texture = self.gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer frame"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.offscreen = Some((texture, view.clone()));
        view
    }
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
        reflector: None,
        views: Vec::new(),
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
                let result = self.frame().and_then(|()| self.check_gpu_error());
                if let Err(e) = result {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        self.check_script(event_loop);
        if self.minimised {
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
