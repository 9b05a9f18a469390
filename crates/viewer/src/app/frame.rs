//! One frame of the viewer, step by step: the clock and the fly controls, the device's health,
//! the surface, the scene, the debug views of the reflection buffer, the panel, the copy onto
//! the window, a screenshot or the submission, the GPU pass times, presenting, then what the
//! panel asked for and the script's progress.
//!
//! [`App::frame`] runs the steps in that order. The drawing steps get the window's GPU objects
//! ([`Gfx`]) next to the app's state, since each borrows from both at once.

use super::{present_mode, App, EguiGfx, Gfx, REPORT_FRAME, TIMING_INTERVAL};
use crate::blit::BlitParams;
use crate::planes_overlay;
use crate::report;
use crate::screenshot;
use crate::ui::{self, Display, FRAME_HISTORY};
use crate::ViewerError;
use glossy_reflect::CameraView;
use glossy_renderer::{
    camera_for_view, read_texture, FrameReport, FrameWatch, Gpu, GpuTimer, Mode, RenderError,
    RenderOptions, OFFSCREEN_FORMAT,
};
use std::time::Instant;

/// What a frame draws into and with, fixed from the acquired surface texture to presenting.
struct Target {
    /// The frame texture's view, of the window's size in [`OFFSCREEN_FORMAT`].
    view: wgpu::TextureView,
    /// The frame's size in pixels.
    size: [u32; 2],
    camera: CameraView,
    options: RenderOptions,
    /// The renderer's passes are timed on the GPU this frame.
    timed: bool,
}

impl App {
    /// Draws and presents one frame, then applies what the panel asked for in it and counts it
    /// for the script. A frame with nothing to draw into (minimised window, surface texture not
    /// ready, a timed-out frame still on the device) is skipped.
    pub(super) fn frame(&mut self) -> Result<(), ViewerError> {
        let dt_s = self.tick_clock();
        self.fly(dt_s);
        self.watch_device()?;
        if !self.stall_is_over() {
            return Ok(());
        }
        // Out of `self` while the frame is drawn, so the steps can borrow it next to the app's
        // state; back in before anything else happens, errors included.
        let Some(mut gfx) = self.gfx.take() else {
            return Ok(());
        };
        let drawn = self.draw(&mut gfx);
        self.gfx = Some(gfx);
        let Some((actions, size)) = drawn? else {
            return Ok(());
        };
        self.apply_actions(actions);
        self.advance_script(size);
        if self.script.as_ref().is_some_and(|s| s.done) {
            if let Some(gfx) = &self.gfx {
                self.at_end = Some(report::sample(self.frames, &gfx.gpu.device));
            }
        }
        Ok(())
    }

    /// Starts the frame's clock and keeps the panel's history of frame times; returns the
    /// seconds since the last frame (0 for the first).
    fn tick_clock(&mut self) -> f32 {
        let now = Instant::now();
        let Some(last) = self.last_frame.replace(now) else {
            return 0.0;
        };
        let dt = now.duration_since(last);
        if self.frame_ms.len() == FRAME_HISTORY {
            self.frame_ms.pop_front();
        }
        self.frame_ms.push_back(dt.as_secs_f32() * 1e3);
        dt.as_secs_f32()
    }

    /// Draws and presents one frame with `gfx`: the panel's actions and the frame's size, or
    /// `None` when there was nothing to draw into.
    fn draw(&mut self, gfx: &mut Gfx) -> Result<Option<(ui::Actions, [u32; 2])>, ViewerError> {
        let Some(size) = gfx.fit_surface(self.settings.vsync) else {
            return Ok(None);
        };
        let Some(surface_texture) = gfx.acquire()? else {
            return Ok(None);
        };
        let target = Target {
            view: gfx.offscreen_view(size),
            size,
            camera: camera_for_view(&self.camera.to_view(), size),
            options: self.settings.render_options(),
            // Only where the panel can show the times.
            timed: self.show_ui && self.frames.is_multiple_of(TIMING_INTERVAL),
        };
        let mut encoder = gfx
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("viewer frame"),
            });
        let report = self.render_scene(gfx, &mut encoder, &target)?;
        glossy_renderer::watchdog::record_simulated_hang(
            &gfx.gpu.device,
            &mut encoder,
            &target.view,
            OFFSCREEN_FORMAT,
        );
        let watch = gfx.gpu.frame_watch(size, target.options.mode.name());
        if let Some(t) = gfx.frame_timer(target.timed) {
            t.resolve(&mut encoder);
        }
        let reflecting = report.reflection.is_some();
        self.report = Some(report);
        self.show_reflection_buffer(gfx, &mut encoder, &target, reflecting);
        let actions = self.draw_panel(gfx, &mut encoder, &target, reflecting);
        gfx.blit_to_surface(&mut encoder, &target.view, &surface_texture);
        self.end_commands(gfx, encoder, &watch, size, actions.screenshot)?;
        self.read_pass_times(gfx, &watch, target.timed)?;
        gfx.window.pre_present_notify();
        gfx.gpu.queue.present(surface_texture);
        self.frames += 1;
        self.last_presented_at = Some(Instant::now());
        if self.frames == REPORT_FRAME {
            self.at_report_frame = Some(report::sample(self.frames, &gfx.gpu.device));
        }
        Ok(Some((actions, size)))
    }

    /// Records the scene into the frame texture. The eye under the floor, or a setting out of
    /// range: interactively, the frame without reflection and the reason in the panel; a
    /// scripted run fails instead, since its screenshot must be the image asked for.
    fn render_scene(
        &mut self,
        gfx: &mut Gfx,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target,
    ) -> Result<FrameReport, ViewerError> {
        match gfx.render(encoder, target, &target.options) {
            Ok(report) => {
                if self.message.starts_with("no reflection") {
                    self.message.clear();
                }
                Ok(report)
            }
            Err(RenderError::Reflect(e)) if self.script.is_none() => {
                self.message = format!("no reflection: {e}");
                let fallback = RenderOptions {
                    mode: Mode::None,
                    ..target.options
                };
                Ok(gfx.render(encoder, target, &fallback)?)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// The debug views of the reflection buffer replace the frame.
    fn show_reflection_buffer(
        &mut self,
        gfx: &mut Gfx,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target,
        reflecting: bool,
    ) {
        let display = self.settings.display;
        if !matches!(
            display,
            Display::ReflectionBuffer | Display::BlurredReflection
        ) {
            return;
        }
        if !reflecting {
            self.message = "no reflection buffer in this mode".into();
            return;
        }
        let targets = gfx.renderer.reflection().targets();
        let options = &target.options;
        // Only a glossy frame with the blur has a blurred buffer; else the sharp one.
        let source = if display == Display::BlurredReflection
            && options.paper.blur
            && options.mode == Mode::Glossy
        {
            targets.blurred_view()
        } else {
            targets.color_view()
        };
        let buffer_size = targets.size();
        let size = target.size;
        gfx.to_frame.record(
            &gfx.gpu.device,
            &gfx.gpu.queue,
            encoder,
            source,
            &target.view,
            BlitParams {
                scale: [
                    buffer_size[0] as f32 / size[0] as f32,
                    buffer_size[1] as f32 / size[1] as f32,
                ],
                opaque: true,
            },
        );
    }

    /// Draws the panel over the frame, where it is shown, and returns what it asked for
    /// (nothing without it).
    fn draw_panel(
        &mut self,
        gfx: &mut Gfx,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target,
        reflecting: bool,
    ) -> ui::Actions {
        let mut actions = ui::Actions::default();
        if !self.show_ui || gfx.egui.is_none() {
            return actions;
        }
        let segments = self.plane_segments(gfx, target, reflecting);
        let eye_height_m = self.eye_height_m(gfx);
        let adapter = gfx.gpu.info.name.clone();
        let backend = gfx.gpu.backend_name();
        let reflector_planes: Vec<glossy_scene::Plane> =
            self.scene.reflectors.iter().map(|r| r.plane).collect();
        let info = ui::Info {
            adapter: &adapter,
            backend: &backend,
            scene: &self.scene_name,
            triangles: self.scene.triangle_count() as u64,
            views: &self.view_names,
            eye_height_m,
            size: target.size,
            frame_ms: &self.frame_ms,
            gpu_pass_ms: &self.gpu_pass_ms,
            gpu_note: self.gpu_note.as_deref(),
            device_note: self.device_note.as_deref(),
            report: self.report.as_ref(),
            message: &self.message,
            plane_segments: &segments,
            reflectors: &reflector_planes,
        };
        let Some(egui_gfx) = gfx.egui.as_mut() else {
            return actions;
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
        paint_panel(
            egui_gfx,
            &gfx.gpu,
            encoder,
            &target.view,
            target.size,
            output,
        );
        actions
    }

    /// The lines of the attenuation's planes for the panel to draw, where they are asked for
    /// and this glossy frame has them.
    fn plane_segments(
        &self,
        gfx: &Gfx,
        target: &Target,
        reflecting: bool,
    ) -> Vec<planes_overlay::Segment> {
        let reflection = gfx.renderer.reflection();
        match (reflection.plane_fit(), reflection.attenuation_placement()) {
            (Some(fit), Some(at))
                if self.settings.show_planes
                    && reflecting
                    && target.options.mode == Mode::Glossy =>
            {
                planes_overlay::segments(fit, &at, &target.camera, target.size)
            }
            _ => Vec::new(),
        }
    }

    /// The eye's height in metres above the reflector drawn first (the largest on screen),
    /// else above the scene's first reflector, else above y = 0.
    fn eye_height_m(&self, gfx: &Gfx) -> f32 {
        let reflectors = gfx.scene_gpu.reflectors();
        let plane = self
            .report
            .as_ref()
            .and_then(|r| r.reflectors.first())
            .and_then(|r| reflectors.get(r.index))
            .or(reflectors.first())
            .map(|r| r.plane);
        match plane {
            Some(p) => p.height_of(self.camera.eye),
            None => self.camera.eye.y,
        }
    }

    /// Ends the frame's commands: read back as a screenshot where one is due (the script's
    /// last frame, F12, the panel's button), else submitted and waited for.
    fn end_commands(
        &mut self,
        gfx: &Gfx,
        encoder: wgpu::CommandEncoder,
        watch: &FrameWatch,
        size: [u32; 2],
        panel_screenshot: bool,
    ) -> Result<(), ViewerError> {
        let script_last = self.script.as_ref().is_some_and(|s| {
            s.counted + 1 >= s.script.frames
                && s.pending.is_none()
                && (s.script.resize_to.is_none() || s.resized_once)
        });
        let want_shot = panel_screenshot || self.screenshot_requested || script_last;
        self.screenshot_requested = false;
        if !want_shot {
            let submission = watch.submit(&gfx.gpu.queue, encoder.finish())?;
            // Before presenting: lavapipe's present to an X window waits for the frame itself,
            // without a bound. (It costs the overlap of one frame's CPU and GPU work.)
            watch.wait(&gfx.gpu.device, Some(submission))?;
            return Ok(());
        }
        let texture = gfx
            .offscreen
            .as_ref()
            .map(|(t, _)| t.clone())
            .ok_or_else(|| ViewerError::Surface("no frame texture".into()))?;
        let image = read_texture(&gfx.gpu, encoder, &texture, watch)?;
        if script_last {
            self.write_script_screenshot(&image, size)
        } else {
            self.write_screenshot(&image);
            Ok(())
        }
    }

    /// The scripted run's screenshot, of its last frame; failing to write it fails the run.
    fn write_script_screenshot(
        &mut self,
        image: &image::RgbaImage,
        size: [u32; 2],
    ) -> Result<(), ViewerError> {
        let path = self.script.as_ref().map(|s| s.script.screenshot.clone());
        if let Some(path) = path {
            screenshot::write_png(image, &path)
                .map_err(|reason| ViewerError::Screenshot { path, reason })?;
        }
        if let Some(s) = self.script.as_mut() {
            s.screenshot_size = Some(size);
        }
        Ok(())
    }

    /// An interactive screenshot, numbered in the screenshot folder; the panel says where it
    /// went or why it did not.
    fn write_screenshot(&mut self, image: &image::RgbaImage) {
        let path = screenshot::next_path(&self.config.screenshot_dir, &mut self.screenshot_counter);
        self.message = match screenshot::write_png(image, &path) {
            Ok(()) => format!("screenshot {}", path.display()),
            Err(e) => format!("cannot write screenshot `{}`: {e}", path.display()),
        };
    }

    /// The GPU pass times of a timed frame, for the panel. A frame timeout is the frame's
    /// error; any other failure only a note in the panel.
    fn read_pass_times(
        &mut self,
        gfx: &Gfx,
        watch: &FrameWatch,
        timed: bool,
    ) -> Result<(), ViewerError> {
        let Some(timer) = gfx.frame_timer(timed) else {
            return Ok(());
        };
        match timer.read(&gfx.gpu.device, watch) {
            Ok(timings) => {
                self.gpu_pass_ms = timings
                    .passes
                    .iter()
                    .map(|p| (p.name.to_string(), p.ms))
                    .collect();
                self.gpu_pass_ms.push(("span".into(), timings.span_ms));
            }
            Err(e @ RenderError::FrameTimeout { .. }) => return Err(e.into()),
            Err(e) => self.gpu_note = Some(format!("no GPU pass times: {e}")),
        }
        Ok(())
    }

    /// What the panel asked for during the frame, applied once the frame is presented.
    fn apply_actions(&mut self, actions: ui::Actions) {
        if let Some(i) = actions.view {
            self.go_to_view(i);
        }
        if actions.frame_scene {
            self.camera.frame(&self.scene.bounds());
        }
        if let Some(note) = actions.note {
            self.message = note;
        }
        if let Some(panel) = actions.environment {
            self.apply_environment(panel);
        }
        if actions.add_reflector.is_some() || actions.remove_reflector.is_some() {
            self.edit_reflectors(actions.add_reflector, actions.remove_reflector);
        }
    }
}

impl Gfx {
    /// Keeps the surface's present mode and size up with the settings and the window (at most
    /// the device's largest texture); the frame's size, or `None` while the window is minimised.
    fn fit_surface(&mut self, vsync: bool) -> Option<[u32; 2]> {
        if self.config.present_mode != present_mode(vsync) {
            self.config.present_mode = present_mode(vsync);
            self.configure();
        }
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return None;
        }
        let max = self.gpu.max_texture_side();
        let size = [size.width.min(max), size.height.min(max)];
        if [self.config.width, self.config.height] != size {
            self.config.width = size[0];
            self.config.height = size[1];
            self.configure();
        }
        Some(size)
    }

    /// The surface's next texture, or `None` for a frame to skip: none ready yet, or the
    /// surface had to be configured again.
    fn acquire(&mut self) -> Result<Option<wgpu::SurfaceTexture>, ViewerError> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => Ok(Some(t)),
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => Ok(Some(t)),
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.configure();
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Validation => Err(ViewerError::Surface(
                "validation error while acquiring the next frame".into(),
            )),
        }
    }

    /// The pass timer, on the frames that are `timed` (reading the timestamps waits for the
    /// frame, so only every [`TIMING_INTERVAL`]th is).
    fn frame_timer(&self, timed: bool) -> Option<&GpuTimer> {
        self.timer.as_ref().filter(|_| timed)
    }

    /// Records the renderer's frame of `target` with `options`, its passes timed where the
    /// frame is.
    fn render(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &Target,
        options: &RenderOptions,
    ) -> Result<FrameReport, RenderError> {
        let timer = self.timer.as_ref().filter(|_| target.timed);
        if let Some(t) = timer {
            t.begin_frame();
        }
        self.renderer.render(
            &self.gpu.device,
            &self.gpu.queue,
            encoder,
            &self.scene_gpu,
            &target.camera,
            &target.view,
            target.size,
            options,
            timer,
        )
    }

    /// Copies the frame texture 1:1 onto the window's `surface_texture`.
    fn blit_to_surface(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        frame_view: &wgpu::TextureView,
        surface_texture: &wgpu::SurfaceTexture,
    ) {
        let surface_view = surface_texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        self.to_surface.record(
            &self.gpu.device,
            &self.gpu.queue,
            encoder,
            frame_view,
            &surface_view,
            BlitParams {
                scale: [1.0, 1.0],
                opaque: false,
            },
        );
    }
}

/// Paints the panel's `output` over the frame texture (`frame_view`, of `size`): its texture
/// updates, its buffers, and a render pass that keeps the frame under it.
fn paint_panel(
    egui_gfx: &mut EguiGfx,
    gpu: &Gpu,
    encoder: &mut wgpu::CommandEncoder,
    frame_view: &wgpu::TextureView,
    size: [u32; 2],
    mut output: egui::FullOutput,
) {
    let (device, queue) = (&gpu.device, &gpu.queue);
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
    let extra = egui_gfx
        .renderer
        .update_buffers(device, queue, encoder, &primitives, &screen);
    encoder.push_debug_group("egui panel");
    {
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui panel"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: frame_view,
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
