//! The page on wasm32: the device (WebGPU, else WebGL2 on the canvas), the frame loop's one
//! frame, the camera controls, glTF files from the page, and the test mode's read-back, as the
//! JavaScript API of `www/main.js`.
//!
//! A browser cannot block, so everything that waits on the GPU (opening the device, a frame's
//! completion, mapping the read-back) returns a `Promise` and yields to the browser between
//! polls of the device (which the WebGL2 backend needs to run its callbacks; WebGPU's come by
//! themselves). State sits behind `Rc<RefCell<_>>` borrowed only between awaits, so the panel
//! may change a setting while a frame is in flight.
//!
//! A lost device (wgpu's device-lost callback, recorded by [`Gpu`]) is recovered as the viewer
//! recovers it: the next frame drops everything made on the old device, the canvas's surface
//! first, opens a new one of the same API on the same canvas and rebuilds the surface,
//! pipelines, scene upload (and a glTF scene's studio environment) and frame target, keeping the
//! scene, camera and every setting; the note `device lost at frame N (reason), recreated` goes to
//! the page and the console. A device lost again within [`LOST_AGAIN_FRAMES`] frames of being
//! recreated ends the page with an error. `loseDevice()` (and `lose=N` in the test mode) calls
//! `GPUDevice.destroy()` for the tests.

use crate::config::{BackendPref, PageConfig};
use crate::scene::{self, LoadedScene, PageFile};
use glossy_renderer::blit::{Blit, BlitParams};
use glossy_renderer::camera::{fly_speed_mps, Camera};
use glossy_renderer::{camera_for_view, Gpu, GpuScene, Mode, Readback, Renderer, OFFSCREEN_FORMAT};
use glossy_scene::{NamedView, Scene, SceneLimits};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::{Arc, Mutex};
use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::{future_to_promise, JsFuture};

/// Radians of orbit per pixel dragged.
const ORBIT_RAD_PER_PX: f32 = 0.005;

/// A device lost again within this many frames of being recreated is not usable: the page
/// stops with an error instead of recreating it forever (the viewer's rule).
const LOST_AGAIN_FRAMES: u32 = 3;

/// How long [`App::lose_device`] waits for wgpu to report the destroyed device lost.
const LOSS_REPORT_TIMEOUT_MS: f64 = 10_000.0;

fn js_error(message: impl std::fmt::Display) -> JsValue {
    JsError::new(&message.to_string()).into()
}

/// Rust panics go to the console as one readable error (a bug, which the tests catch), rather
/// than only wasm's `unreachable`.
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        web_sys::console::error_1(&format!("glossy panicked: {info}").into());
    }));
}

/// The names of the reflection modes, in the CLI's order (for the panel).
#[wasm_bindgen(js_name = modeNames)]
pub fn mode_names() -> Vec<String> {
    Mode::ALL.iter().map(|m| m.name().to_owned()).collect()
}

/// Opens the page's renderer on `canvas` with the settings of the URL `query`: a `Promise` of
/// an [`App`], or of an error saying what is missing (no WebGPU and no WebGL2, a bad query).
#[wasm_bindgen]
pub fn open(canvas: web_sys::HtmlCanvasElement, query: String) -> js_sys::Promise {
    future_to_promise(async move {
        let app = App::open(canvas, &query).await.map_err(js_error)?;
        Ok(JsValue::from(app))
    })
}

/// The page's renderer.
#[wasm_bindgen]
pub struct App {
    state: Rc<RefCell<State>>,
    /// `webgpu` or `webgl2`.
    api: &'static str,
}

/// What outlives a device: the canvas, the scene, the camera and the settings.
struct State {
    /// Everything made on the device; `None` only while a lost one is replaced (or after it
    /// could not be).
    gfx: Option<Gfx>,
    canvas: web_sys::HtmlCanvasElement,
    /// The API the page opened, which a recreated device keeps.
    backend: BackendPref,
    scene: Scene,
    /// Whether the scene is lit by and reflects the studio environment (glTF files).
    environment: bool,
    config: PageConfig,
    camera: Camera,
    /// Frames completed on the GPU since the page opened.
    frames_drawn: u32,
    /// The frame at which the device was last recreated.
    recreated_at: Option<u32>,
    /// One note per recovered loss.
    losses: Vec<String>,
}

/// Everything made on one device. Fields drop in order: the canvas's surface first, the device
/// (in `gpu`) last.
struct Gfx {
    surface: wgpu::Surface<'static>,
    surface_format: wgpu::TextureFormat,
    surface_size: [u32; 2],
    renderer: Renderer,
    blit: Blit,
    gpu_scene: GpuScene,
    /// The off-screen frame (as `glossy render` draws it) and its size.
    frame: Option<([u32; 2], wgpu::Texture, wgpu::TextureView)>,
    gpu: Gpu,
}

/// Opens a device: WebGPU where the browser has an adapter (and the page did not ask for
/// WebGL2), else WebGL2, which wgpu can only open on the canvas it will draw to.
async fn open_gpu(
    canvas: &web_sys::HtmlCanvasElement,
    backend: BackendPref,
) -> Result<(Gpu, wgpu::Surface<'static>, &'static str), String> {
    let webgpu = match backend {
        BackendPref::WebGl2 => false,
        BackendPref::WebGpu => true,
        // Asks for an adapter without touching the canvas, which keeps it free for WebGL2.
        BackendPref::Auto => wgpu::util::is_browser_webgpu_supported().await,
    };
    let (backends, api) = if webgpu {
        (wgpu::Backends::BROWSER_WEBGPU, "webgpu")
    } else {
        (wgpu::Backends::GL, "webgl2")
    };
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = backends;
    let instance = wgpu::Instance::new(descriptor);
    let surface = instance
        .create_surface(wgpu::SurfaceTarget::Canvas(canvas.clone()))
        .map_err(|e| format!("cannot use the canvas for {api}: {e}"))?;
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            ..Default::default()
        })
        .await
        .map_err(|e| match backend {
            BackendPref::WebGpu => format!("this browser offers no WebGPU adapter ({e})"),
            _ => format!("this browser offers neither WebGPU nor WebGL2 ({e})"),
        })?;
    let gpu = Gpu::from_adapter(instance, adapter)
        .await
        .map_err(|e| e.to_string())?;
    Ok((gpu, surface, api))
}

impl App {
    async fn open(canvas: web_sys::HtmlCanvasElement, query: &str) -> Result<Self, String> {
        let config = PageConfig::from_query(query).map_err(|e| format!("URL: {e}"))?;
        let (gpu, surface, api) = open_gpu(&canvas, config.backend).await?;
        let LoadedScene { mut scene, .. } = scene::cathedral().map_err(|e| e.to_string())?;
        scene::fit(&mut scene, &adapter_limits(&gpu)).map_err(|e| e.to_string())?;
        let gfx = Gfx::new(gpu, surface, &config, &scene, false)?;
        let view = scene.view(&config.view).map_err(|e| e.to_string())?;
        let camera = Camera::from_view(view);
        let backend = match api {
            "webgpu" => BackendPref::WebGpu,
            _ => BackendPref::WebGl2,
        };
        let state = State {
            gfx: Some(gfx),
            canvas,
            backend,
            scene,
            environment: false,
            config,
            camera,
            frames_drawn: 0,
            recreated_at: None,
            losses: Vec::new(),
        };
        Ok(Self {
            state: Rc::new(RefCell::new(state)),
            api,
        })
    }
}

impl Gfx {
    /// The pipelines, the canvas's format, and `scene` uploaded (with the studio environment
    /// where `environment`), on a device just opened.
    fn new(
        gpu: Gpu,
        surface: wgpu::Surface<'static>,
        config: &PageConfig,
        scene: &Scene,
        environment: bool,
    ) -> Result<Self, String> {
        let caps = surface.get_capabilities(&gpu.adapter);
        // An sRGB format where there is one, else the blit encodes sRGB itself.
        let surface_format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or("the canvas offers no format")?;
        let renderer = Renderer::new(
            &gpu.device,
            OFFSCREEN_FORMAT,
            config.render_options().clip_method,
        )
        .map_err(|e| e.to_string())?;
        let blit = Blit::new(&gpu.device, surface_format, "frame to canvas");
        let gpu_scene = upload(&gpu, &renderer, scene, environment)?;
        Ok(Self {
            surface,
            surface_format,
            surface_size: [0, 0],
            renderer,
            blit,
            gpu_scene,
            frame: None,
            gpu,
        })
    }
}

/// `scene` on the device; an open glTF scene (`environment`) reflects and shows the built-in
/// studio, as `glossy render` does by default (docs/environment.md); the cathedral, closed,
/// has none.
fn upload(
    gpu: &Gpu,
    renderer: &Renderer,
    scene: &Scene,
    environment: bool,
) -> Result<GpuScene, String> {
    let mut gpu_scene = GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), scene)
        .map_err(|e| e.to_string())?;
    if environment {
        let studio = glossy_renderer::environment::studio();
        let environment = glossy_renderer::environment::SceneEnvironment::new(
            &gpu.device,
            &gpu.queue,
            renderer.glossy_reflector(),
            &studio,
            glossy_renderer::EnvironmentSettings::default(),
            glossy_renderer::environment::Background::Environment,
        )
        .map_err(|e| e.to_string())?;
        gpu_scene.set_environment(Some(environment));
    }
    Ok(gpu_scene)
}

fn adapter_limits(gpu: &Gpu) -> SceneLimits {
    let limits = gpu.device.limits();
    SceneLimits {
        max_texture_side: limits.max_texture_dimension_2d,
        max_buffer_bytes: limits.max_buffer_size,
        ..SceneLimits::default()
    }
}

impl Gfx {
    /// The frame's size: the test mode's, else the canvas's on-screen size in device pixels.
    fn frame_size(&self, config: &PageConfig, canvas: &web_sys::HtmlCanvasElement) -> [u32; 2] {
        if let Some(size) = config.size_px {
            return size;
        }
        let ratio = web_sys::window().map_or(1.0, |w| w.device_pixel_ratio());
        let side = |css: i32| ((css.max(1) as f64 * ratio).round() as u32).max(1);
        let max = self.gpu.max_texture_side();
        [
            side(canvas.client_width()).min(max),
            side(canvas.client_height()).min(max),
        ]
    }

    fn configure(&mut self, canvas: &web_sys::HtmlCanvasElement, size: [u32; 2]) {
        canvas.set_width(size[0]);
        canvas.set_height(size[1]);
        self.surface.configure(
            &self.gpu.device,
            &wgpu::SurfaceConfiguration {
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                format: self.surface_format,
                width: size[0],
                height: size[1],
                present_mode: wgpu::PresentMode::Fifo,
                desired_maximum_frame_latency: 2,
                alpha_mode: wgpu::CompositeAlphaMode::Opaque,
                view_formats: vec![],
                color_space: wgpu::SurfaceColorSpace::Auto,
            },
        );
        self.surface_size = size;
    }

    fn frame_target(&mut self, size: [u32; 2]) -> wgpu::TextureView {
        if let Some((s, _, view)) = &self.frame {
            if *s == size {
                return view.clone();
            }
        }
        let texture = glossy_renderer::create_frame_texture(&self.gpu.device, "page frame", size);
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.frame = Some((size, texture, view.clone()));
        view
    }
}

impl State {
    /// The device's objects, or the error that they are gone (a loss not recovered from).
    fn gfx(&self) -> Result<&Gfx, String> {
        self.gfx
            .as_ref()
            .ok_or_else(|| "the GPU device was lost and could not be recreated".to_owned())
    }

    /// Why the device was lost, once wgpu has said so.
    fn lost(&self) -> Option<String> {
        self.gfx.as_ref().and_then(|gfx| gfx.gpu.lost())
    }

    /// Records and submits one frame onto the canvas; `false` where the canvas had no texture
    /// to give this time (the frame is skipped, as a hidden tab's are) or the device is lost
    /// (the next frame recreates it).
    fn render(&mut self) -> Result<bool, String> {
        let Self {
            gfx,
            canvas,
            config,
            camera,
            ..
        } = self;
        let gfx = gfx
            .as_mut()
            .ok_or("the GPU device was lost and could not be recreated")?;
        if gfx.gpu.lost().is_some() {
            return Ok(false);
        }
        let size = gfx.frame_size(config, canvas);
        if size != gfx.surface_size {
            gfx.configure(canvas, size);
        }
        let surface_texture = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(false)
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                gfx.configure(canvas, size);
                return Ok(false);
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err("validation error while acquiring the canvas texture".into())
            }
        };
        let frame_view = gfx.frame_target(size);
        let camera = camera_for_view(&camera.to_view(), size);
        let options = config.render_options();
        let device = &gfx.gpu.device;
        let queue = &gfx.gpu.queue;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("page frame"),
        });
        gfx.renderer
            .render(
                device,
                queue,
                &mut encoder,
                &gfx.gpu_scene,
                &camera,
                &frame_view,
                size,
                &options,
                None,
            )
            .map_err(|e| e.to_string())?;
        let canvas_view = surface_texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        gfx.blit.record(
            device,
            queue,
            &mut encoder,
            &frame_view,
            &canvas_view,
            BlitParams {
                scale: [1.0, 1.0],
                opaque: true,
            },
        );
        queue.submit([encoder.finish()]);
        queue.present(surface_texture);
        Ok(true)
    }

    fn set_view(&mut self, view: &NamedView) {
        self.camera = Camera::from_view(view);
    }

    /// Uploads a loaded glTF scene and makes it the page's, at its first view with its floor's
    /// material; returns its notes, one per line. On an error the scene stays as it was.
    fn show(&mut self, loaded: LoadedScene) -> Result<String, String> {
        let gfx = self.gfx()?;
        let gpu_scene = upload(&gfx.gpu, &gfx.renderer, &loaded.scene, true)?;
        let view = loaded
            .scene
            .views
            .first()
            .cloned()
            .ok_or_else(|| format!("{}: the scene has no view", loaded.scene.name))?;
        self.config.ggx = scene::with_floor_material(self.config.ggx, &loaded.scene);
        self.config.view = view.name.clone();
        self.set_view(&view);
        self.scene = loaded.scene;
        self.environment = true;
        if let Some(gfx) = self.gfx.as_mut() {
            gfx.gpu_scene = gpu_scene;
        }
        Ok(loaded.notes.join("\n"))
    }
}

/// Replaces everything made on the lost device, keeping the canvas, scene, camera and
/// settings (see the module's docs); an error where it is lost again too soon or cannot be
/// recreated.
async fn recover(state: &Rc<RefCell<State>>, reason: &str) -> Result<(), String> {
    let (canvas, backend, frame) = {
        let mut state = state.borrow_mut();
        let frame = state.frames_drawn;
        if let Some(at) = state.recreated_at {
            if frame - at < LOST_AGAIN_FRAMES {
                return Err(format!(
                    "the GPU device was lost again at frame {frame} ({reason}), {} frame(s) \
                     after being recreated",
                    frame - at
                ));
            }
        }
        // Everything made on the old device goes first, the canvas's surface before the device.
        state.gfx = None;
        (state.canvas.clone(), state.backend, frame)
    };
    let cannot = |e: String| {
        format!(
            "the GPU device was lost at frame {frame} ({reason}) and could not be recreated: {e}"
        )
    };
    let (gpu, surface, _) = open_gpu(&canvas, backend).await.map_err(cannot)?;
    let mut state = state.borrow_mut();
    let gfx =
        Gfx::new(gpu, surface, &state.config, &state.scene, state.environment).map_err(cannot)?;
    state.gfx = Some(gfx);
    state.recreated_at = Some(frame);
    let note = format!("device lost at frame {frame} ({reason}), recreated");
    web_sys::console::warn_1(&note.clone().into());
    state.losses.push(note);
    Ok(())
}

/// Waits, yielding to the browser, until `done` holds a value (`None` if the device is lost
/// first); polls the device between yields (the WebGL2 backend runs its callbacks there; on
/// WebGPU it does nothing).
async fn wait_for<T>(
    state: &Rc<RefCell<State>>,
    device: &wgpu::Device,
    done: &Arc<Mutex<Option<T>>>,
) -> Result<Option<T>, String> {
    loop {
        let _ = device.poll(wgpu::PollType::Poll);
        if let Some(value) = done.lock().map_err(|e| e.to_string())?.take() {
            return Ok(Some(value));
        }
        if state.borrow().lost().is_some() {
            return Ok(None);
        }
        yield_to_browser().await?;
    }
}

/// A `setTimeout(0)`: lets the browser run its tasks (the GPU's promises among them).
async fn yield_to_browser() -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        // A failed setTimeout leaves the promise pending; it cannot fail with a valid callback.
        let _ = window.set_timeout_with_callback_and_timeout_and_arguments_0(&resolve, 0);
    });
    JsFuture::from(promise)
        .await
        .map(|_| ())
        .map_err(|e| format!("{e:?}"))
}

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

#[wasm_bindgen]
impl App {
    /// `webgpu` or `webgl2`.
    #[wasm_bindgen(getter)]
    pub fn api(&self) -> String {
        self.api.to_owned()
    }

    /// The adapter's name and driver.
    #[wasm_bindgen(getter)]
    pub fn adapter(&self) -> String {
        let state = self.state.borrow();
        let Ok(gfx) = state.gfx() else {
            return String::new();
        };
        let info = &gfx.gpu.info;
        // Browsers may withhold the adapter's name (WebGPU's adapter info is opt-in).
        let name = match info.name.trim() {
            "" => "unnamed adapter",
            name => name,
        };
        match info.driver_info.trim() {
            "" => name.to_owned(),
            driver => format!("{name} ({driver})"),
        }
    }

    /// How the mirrored pass clips below the floor: `clip-distances` or `oblique-near-plane`.
    #[wasm_bindgen(getter, js_name = clipMethod)]
    pub fn clip_method(&self) -> String {
        let state = self.state.borrow();
        match state.gfx().map(|g| g.renderer.pipelines().clip_method()) {
            Ok(glossy_reflect::ClipMethod::ClipDistance) => "clip-distances".into(),
            Ok(glossy_reflect::ClipMethod::ObliqueNearPlane) => "oblique-near-plane".into(),
            Err(_) => String::new(),
        }
    }

    /// The reflection buffer's format (`Rgba32Float`, or `Rgba16Float` without 32-bit float
    /// blending and filtering).
    #[wasm_bindgen(getter, js_name = reflectionFormat)]
    pub fn reflection_format(&self) -> String {
        let state = self.state.borrow();
        state.gfx().map_or(String::new(), |g| {
            format!("{:?}", g.renderer.reflection_color_format())
        })
    }

    /// Whether the device has timestamp queries.
    #[wasm_bindgen(getter)]
    pub fn timestamps(&self) -> bool {
        let state = self.state.borrow();
        state.gfx().is_ok_and(|g| {
            g.gpu
                .device
                .features()
                .contains(wgpu::Features::TIMESTAMP_QUERY)
        })
    }

    /// Test mode: the frame count of the URL (0 outside the test mode).
    #[wasm_bindgen(getter)]
    pub fn frames(&self) -> u32 {
        self.state.borrow().config.frames.unwrap_or(0)
    }

    /// Test mode: the canvas size of the URL, `[w, h]` (empty outside the test mode).
    #[wasm_bindgen(getter)]
    pub fn size(&self) -> Vec<u32> {
        self.state
            .borrow()
            .config
            .size_px
            .map(|s| s.to_vec())
            .unwrap_or_default()
    }

    /// The names of the scene's views.
    #[wasm_bindgen(getter)]
    pub fn views(&self) -> Vec<String> {
        let state = self.state.borrow();
        state.scene.views.iter().map(|v| v.name.clone()).collect()
    }

    /// The scene's name.
    #[wasm_bindgen(getter, js_name = sceneName)]
    pub fn scene_name(&self) -> String {
        self.state.borrow().scene.name.clone()
    }

    /// The current value of a panel setting, as the panel shows it.
    pub fn value(&self, key: &str) -> String {
        let state = self.state.borrow();
        let config = &state.config;
        let glossy = &config.paper;
        match key {
            "view" => config.view.clone(),
            "mode" => config.mode.name().to_owned(),
            "model" => config.model.name().to_owned(),
            "roughness" => config.ggx.alpha.to_string(),
            "planes" => match glossy.attenuation {
                glossy_reflect::Attenuation::Planes { count, .. } => count.to_string(),
                _ => String::new(),
            },
            "alpha" => glossy.alpha_deg.to_string(),
            "fade" => glossy.fade_rate.to_string(),
            "scale" => config
                .ggx
                .resolution
                .scale_or(
                    glossy
                        .resolution
                        .scale_or(glossy_reflect::PAPER_REFLECTION_SCALE),
                )
                .to_string(),
            _ => String::new(),
        }
    }

    /// Sets a panel setting (the URL's keys and ranges); a new `view` moves the camera there.
    pub fn set(&self, key: &str, value: &str) -> Result<(), JsValue> {
        let mut state = self.state.borrow_mut();
        if key == "view" {
            let view = state.scene.view(value).map_err(js_error)?.clone();
            state.set_view(&view);
        }
        state.config.apply(key, value).map_err(js_error)
    }

    /// Orbits the camera around its target by a drag of `dx_px`, `dy_px` pixels.
    pub fn orbit(&self, dx_px: f32, dy_px: f32) {
        self.state
            .borrow_mut()
            .camera
            .orbit(-dx_px * ORBIT_RAD_PER_PX, -dy_px * ORBIT_RAD_PER_PX);
    }

    /// Turns the view around the eye (fly mode's look) by a drag of `dx_px`, `dy_px` pixels.
    pub fn look(&self, dx_px: f32, dy_px: f32) {
        self.state
            .borrow_mut()
            .camera
            .look(-dx_px * ORBIT_RAD_PER_PX, -dy_px * ORBIT_RAD_PER_PX);
    }

    /// Zooms by wheel `steps` (positive: closer).
    pub fn zoom(&self, steps: f32) {
        self.state.borrow_mut().camera.zoom(steps);
    }

    /// Flies for `dt_s` seconds along the view (`forward`, `right`, `up` in -1..=1) at the
    /// scene's fly speed.
    pub fn fly(&self, forward: f32, right: f32, up: f32, dt_s: f32) {
        let mut state = self.state.borrow_mut();
        let step = fly_speed_mps(&state.scene.bounds()) * dt_s.clamp(0.0, 0.25);
        state.camera.fly(forward * step, right * step, up * step);
    }

    /// Back to the current named view.
    #[wasm_bindgen(js_name = resetView)]
    pub fn reset_view(&self) -> Result<(), JsValue> {
        let mut state = self.state.borrow_mut();
        let view = state
            .scene
            .view(&state.config.view)
            .map_err(js_error)?
            .clone();
        state.set_view(&view);
        Ok(())
    }

    /// Replaces the scene by the glTF or GLB file among the files opened or dropped together
    /// (`paths[i]` relative to the folder dropped, or the file's name; `contents[i]` its bytes
    /// as a `Uint8Array`), a `.gltf`'s buffers and images taken from the others; returns its
    /// notes, one per line. On an error (which names the file and the problem) the scene stays
    /// as it was.
    #[wasm_bindgen(js_name = loadFiles)]
    pub fn load_files(
        &self,
        paths: Vec<String>,
        contents: js_sys::Array,
    ) -> Result<String, JsValue> {
        if paths.len() != contents.length() as usize {
            return Err(js_error(format!(
                "loadFiles: {} paths for {} contents",
                paths.len(),
                contents.length()
            )));
        }
        let files: Vec<PageFile> = paths
            .into_iter()
            .zip(contents.iter())
            .map(|(path, bytes)| PageFile {
                path,
                bytes: js_sys::Uint8Array::new(&bytes).to_vec(),
            })
            .collect();
        let mut state = self.state.borrow_mut();
        let limits = adapter_limits(&state.gfx().map_err(js_error)?.gpu);
        let loaded = scene::gltf_from_files(&files, &limits).map_err(js_error)?;
        state.show(loaded).map_err(js_error)
    }

    /// Renders one frame onto the canvas: a `Promise` of its time in milliseconds, from the
    /// start of recording to the GPU's completion (`null` where the canvas skipped it or the
    /// device was lost during it). A device lost before is recreated first (the module's docs).
    pub fn frame(&self) -> js_sys::Promise {
        let state = self.state.clone();
        future_to_promise(async move {
            let lost = state.borrow().lost();
            if let Some(reason) = lost {
                recover(&state, &reason).await.map_err(js_error)?;
            }
            let start = now_ms();
            let (drawn, gpu) = {
                let mut state = state.borrow_mut();
                let drawn = state.render().map_err(js_error)?;
                let gpu = state.gfx().map_err(js_error)?;
                (drawn, (gpu.gpu.device.clone(), gpu.gpu.queue.clone()))
            };
            let (device, queue) = gpu;
            if !drawn {
                return Ok(JsValue::NULL);
            }
            let done = Arc::new(Mutex::new(None));
            let signal = done.clone();
            queue.on_submitted_work_done(move || {
                if let Ok(mut slot) = signal.lock() {
                    *slot = Some(());
                }
            });
            if wait_for(&state, &device, &done)
                .await
                .map_err(js_error)?
                .is_none()
            {
                return Ok(JsValue::NULL);
            }
            state.borrow_mut().frames_drawn += 1;
            Ok(JsValue::from_f64(now_ms() - start))
        })
    }

    /// The last frame as a `data:image/png;base64,...` URL: a `Promise` of the string.
    pub fn capture(&self) -> js_sys::Promise {
        let state = self.state.clone();
        future_to_promise(async move {
            let (readback, device) = {
                let state = state.borrow();
                let gfx = state.gfx().map_err(js_error)?;
                let (size, texture, _) = gfx
                    .frame
                    .as_ref()
                    .ok_or_else(|| js_error("no frame has been rendered yet"))?;
                let device = &gfx.gpu.device;
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("page capture"),
                });
                let readback = Readback::record(device, &mut encoder, texture, *size);
                gfx.gpu.queue.submit([encoder.finish()]);
                (readback, device.clone())
            };
            let done = Arc::new(Mutex::new(None));
            let signal = done.clone();
            readback
                .buffer()
                .map_async(wgpu::MapMode::Read, .., move |result| {
                    if let Ok(mut slot) = signal.lock() {
                        *slot = Some(result);
                    }
                });
            wait_for(&state, &device, &done)
                .await
                .map_err(js_error)?
                .ok_or_else(|| js_error("the GPU device was lost before the frame was read"))?
                .map_err(js_error)?;
            let image = readback.to_image().map_err(js_error)?;
            let url = crate::png_data_url(&image).map_err(js_error)?;
            Ok(JsValue::from_str(&url))
        })
    }

    /// For tests: destroys the device (`GPUDevice.destroy()`), as a driver reset would lose
    /// it; a `Promise` resolved once wgpu has reported the loss, so that the next frame
    /// recreates everything.
    #[wasm_bindgen(js_name = loseDevice)]
    pub fn lose_device(&self) -> js_sys::Promise {
        let state = self.state.clone();
        future_to_promise(async move {
            let device = state.borrow().gfx().map_err(js_error)?.gpu.device.clone();
            device.destroy();
            let deadline = now_ms() + LOSS_REPORT_TIMEOUT_MS;
            while state.borrow().lost().is_none() {
                if now_ms() > deadline {
                    return Err(js_error(format!(
                        "the destroyed device was not reported lost within {} s",
                        LOSS_REPORT_TIMEOUT_MS / 1000.0
                    )));
                }
                let _ = device.poll(wgpu::PollType::Poll);
                yield_to_browser().await.map_err(js_error)?;
            }
            Ok(JsValue::UNDEFINED)
        })
    }

    /// One note per lost device recovered from (`device lost at frame N (reason), recreated`).
    #[wasm_bindgen(getter)]
    pub fn losses(&self) -> Vec<String> {
        self.state.borrow().losses.clone()
    }

    /// Test mode: destroy the device after this many frames (`lose` in the URL; 0: never).
    #[wasm_bindgen(getter, js_name = loseAfter)]
    pub fn lose_after(&self) -> u32 {
        self.state.borrow().config.lose_after.unwrap_or(0)
    }
}
