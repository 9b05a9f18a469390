//! The page on wasm32: the device (WebGPU, else WebGL2 on the canvas), the frame loop's one
//! frame, the camera controls, glTF files from the page, and the test mode's read-back, as the
//! JavaScript API of `www/main.js`.
//!
//! A browser cannot block, so everything that waits on the GPU (opening the device, a frame's
//! completion, mapping the read-back) returns a `Promise` and yields to the browser between
//! polls of the device (which the WebGL2 backend needs to run its callbacks; WebGPU's come by
//! themselves). State sits behind `Rc<RefCell<_>>` borrowed only between awaits, so the panel
//! may change a setting while a frame is in flight.

use crate::config::{BackendPref, PageConfig};
use crate::scene::{self, LoadedScene};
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
    device: wgpu::Device,
    /// `webgpu` or `webgl2`.
    api: &'static str,
}

struct State {
    gpu: Gpu,
    surface: wgpu::Surface<'static>,
    surface_format: wgpu::TextureFormat,
    surface_size: [u32; 2],
    canvas: web_sys::HtmlCanvasElement,
    renderer: Renderer,
    blit: Blit,
    scene: Scene,
    gpu_scene: GpuScene,
    config: PageConfig,
    camera: Camera,
    /// The off-screen frame (as `glossy render` draws it) and its size.
    frame: Option<([u32; 2], wgpu::Texture, wgpu::TextureView)>,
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
        let LoadedScene { mut scene, .. } = scene::cathedral().map_err(|e| e.to_string())?;
        scene::fit(&mut scene, &adapter_limits(&gpu)).map_err(|e| e.to_string())?;
        let gpu_scene = GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &scene)
            .map_err(|e| e.to_string())?;
        let view = scene.view(&config.view).map_err(|e| e.to_string())?;
        let camera = Camera::from_view(view);
        let device = gpu.device.clone();
        let state = State {
            gpu,
            surface,
            surface_format,
            surface_size: [0, 0],
            canvas,
            renderer,
            blit,
            scene,
            gpu_scene,
            config,
            camera,
            frame: None,
        };
        Ok(Self {
            state: Rc::new(RefCell::new(state)),
            device,
            api,
        })
    }
}

fn adapter_limits(gpu: &Gpu) -> SceneLimits {
    let limits = gpu.device.limits();
    SceneLimits {
        max_texture_side: limits.max_texture_dimension_2d,
        max_buffer_bytes: limits.max_buffer_size,
        ..SceneLimits::default()
    }
}

impl State {
    /// The frame's size: the test mode's, else the canvas's on-screen size in device pixels.
    fn frame_size(&self) -> [u32; 2] {
        if let Some(size) = self.config.size_px {
            return size;
        }
        let ratio = web_sys::window().map_or(1.0, |w| w.device_pixel_ratio());
        let side = |css: i32| ((css.max(1) as f64 * ratio).round() as u32).max(1);
        let max = self.gpu.max_texture_side();
        [
            side(self.canvas.client_width()).min(max),
            side(self.canvas.client_height()).min(max),
        ]
    }

    fn configure(&mut self, size: [u32; 2]) {
        self.canvas.set_width(size[0]);
        self.canvas.set_height(size[1]);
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

    /// Records and submits one frame onto the canvas; `false` where the canvas had no texture
    /// to give this time (the frame is skipped, as a hidden tab's are).
    fn render(&mut self) -> Result<bool, String> {
        self.gpu.check_lost().map_err(|e| e.to_string())?;
        let size = self.frame_size();
        if size != self.surface_size {
            self.configure(size);
        }
        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(false)
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.configure(size);
                return Ok(false);
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err("validation error while acquiring the canvas texture".into())
            }
        };
        let frame_view = self.frame_target(size);
        let camera = camera_for_view(&self.camera.to_view(), size);
        let options = self.config.render_options();
        let device = &self.gpu.device;
        let queue = &self.gpu.queue;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("page frame"),
        });
        self.renderer
            .render(
                device,
                queue,
                &mut encoder,
                &self.gpu_scene,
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
        self.blit.record(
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
}

/// Waits, yielding to the browser, until `done` holds a value; polls the device between
/// yields (the WebGL2 backend runs its callbacks there; on WebGPU it does nothing).
async fn wait_for<T>(device: &wgpu::Device, done: &Arc<Mutex<Option<T>>>) -> Result<T, String> {
    loop {
        let _ = device.poll(wgpu::PollType::Poll);
        if let Some(value) = done.lock().map_err(|e| e.to_string())?.take() {
            return Ok(value);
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
        let info = &state.gpu.info;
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
        match self.state.borrow().renderer.pipelines().clip_method() {
            glossy_reflect::ClipMethod::ClipDistance => "clip-distances".into(),
            glossy_reflect::ClipMethod::ObliqueNearPlane => "oblique-near-plane".into(),
        }
    }

    /// The reflection buffer's format (`Rgba32Float`, or `Rgba16Float` without 32-bit float
    /// blending and filtering).
    #[wasm_bindgen(getter, js_name = reflectionFormat)]
    pub fn reflection_format(&self) -> String {
        format!(
            "{:?}",
            self.state.borrow().renderer.reflection_color_format()
        )
    }

    /// Whether the device has timestamp queries.
    #[wasm_bindgen(getter)]
    pub fn timestamps(&self) -> bool {
        self.device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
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

    /// Replaces the scene by the glTF or GLB file `name` with `bytes`; returns its notes, one
    /// per line. On an error (which names the file and the problem) the scene stays as it was.
    #[wasm_bindgen(js_name = loadGltf)]
    pub fn load_gltf(&self, name: &str, bytes: &[u8]) -> Result<String, JsValue> {
        let mut state = self.state.borrow_mut();
        let limits = adapter_limits(&state.gpu);
        let loaded = scene::gltf_from_bytes(name, bytes, &limits).map_err(js_error)?;
        let mut gpu_scene = GpuScene::new(
            &state.gpu.device,
            &state.gpu.queue,
            state.renderer.pipelines(),
            &loaded.scene,
        )
        .map_err(js_error)?;
        // An open glTF scene reflects and shows the built-in studio, as `glossy render` does
        // by default (docs/environment.md); the cathedral, closed, has none.
        let studio = glossy_renderer::environment::studio();
        let environment = glossy_renderer::environment::SceneEnvironment::new(
            &state.gpu.device,
            &state.gpu.queue,
            state.renderer.glossy_reflector(),
            &studio,
            glossy_renderer::EnvironmentSettings::default(),
            glossy_renderer::environment::Background::Environment,
        )
        .map_err(js_error)?;
        gpu_scene.set_environment(Some(environment));
        let view = loaded
            .scene
            .views
            .first()
            .cloned()
            .ok_or_else(|| js_error(format!("{name}: the scene has no view")))?;
        let ggx = scene::with_floor_material(state.config.ggx, &loaded.scene);
        state.config.ggx = ggx;
        state.config.view = view.name.clone();
        state.set_view(&view);
        state.scene = loaded.scene;
        state.gpu_scene = gpu_scene;
        Ok(loaded.notes.join("\n"))
    }

    /// Renders one frame onto the canvas: a `Promise` of its time in milliseconds, from the
    /// start of recording to the GPU's completion (`null` where the canvas skipped it).
    pub fn frame(&self) -> js_sys::Promise {
        let state = self.state.clone();
        let device = self.device.clone();
        future_to_promise(async move {
            let start = now_ms();
            let (drawn, queue) = {
                let mut state = state.borrow_mut();
                let drawn = state.render().map_err(js_error)?;
                (drawn, state.gpu.queue.clone())
            };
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
            wait_for(&device, &done).await.map_err(js_error)?;
            state.borrow().gpu.check_lost().map_err(js_error)?;
            Ok(JsValue::from_f64(now_ms() - start))
        })
    }

    /// The last frame as a `data:image/png;base64,...` URL: a `Promise` of the string.
    pub fn capture(&self) -> js_sys::Promise {
        let state = self.state.clone();
        let device = self.device.clone();
        future_to_promise(async move {
            let readback = {
                let state = state.borrow();
                let (size, texture, _) = state
                    .frame
                    .as_ref()
                    .ok_or_else(|| js_error("no frame has been rendered yet"))?;
                let mut encoder =
                    state
                        .gpu
                        .device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("page capture"),
                        });
                let readback = Readback::record(&state.gpu.device, &mut encoder, texture, *size);
                state.gpu.queue.submit([encoder.finish()]);
                readback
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
            wait_for(&device, &done)
                .await
                .map_err(js_error)?
                .map_err(js_error)?;
            let image = readback.to_image().map_err(js_error)?;
            let url = crate::png_data_url(&image).map_err(js_error)?;
            Ok(JsValue::from_str(&url))
        })
    }
}
