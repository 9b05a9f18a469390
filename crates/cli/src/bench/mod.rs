//! `glossy bench`: the paper's figure 9 (no mirror / perfect mirror / glossy with 64 and 128
//! planes) measured on this adapter, with our analytic variant and the techniques users pick
//! today rendered by the same renderer on the same scene and camera path.
//!
//! Every mode renders the same frames of the same camera path, one frame per submission, waiting
//! for each to finish, so a frame's time is all of its work and nothing of the next one. Modes
//! take turns frame by frame (each with its own renderer and scene upload), so a change in the
//! machine's load during the run reaches every mode alike. Pass
//! times come from GPU timestamp queries where the adapter has them, else only the frame's CPU
//! wall time (submit to completion) is known.
//!
//! The submodules: [`modes`] (what each mode sets), [`sweep`] (the configurations and their
//! scenes), [`camera_path`], [`report`] (the samples and their medians) and [`formats`] (the
//! table, markdown, CSV and plot).

mod camera_path;
mod formats;
pub mod modes;
mod report;
mod sweep;

use crate::args::{BenchArgs, ClockArg, SweepArg};
use crate::render::PendingFile;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use camera_path::CameraPath;
use formats::{csv, markdown, plot, text_table};
use glossy_renderer::{
    camera_for_view, Gpu, GpuScene, GpuTimer, RenderError, RenderOptions, Renderer,
    OFFSCREEN_FORMAT,
};
use glossy_scene::Scene;
use indicatif::{ProgressBar, ProgressStyle};
use modes::BenchMode;
use report::{mode_reports, BenchReport, FrameSample, LodReport, RunReport, Samples};
use std::time::Instant;
use sweep::{load_point_scene, sweep_points, Point};

/// Runs `glossy bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let modes = parse_modes(args)?;
    let base_options = scene_args::options(&args.scene);
    base_options.validate()?;
    let is_cathedral = args.scene.scene == "cathedral";
    if args.sweep == Some(SweepArg::Triangles) && !is_cathedral {
        bail!("--sweep triangles regenerates the cathedral; it needs --scene cathedral");
    }
    let outputs = Outputs::claim(args)?;
    let points = sweep_points(args, is_cathedral);

    let mut gpu = Gpu::new(scene_args::backend(&args.scene))?;
    gpu.set_frame_timeout(args.frame_timeout)?;
    check_sizes(&gpu, &points)?;
    let timer = frame_timer(&gpu, args.clock)?;
    let clock = if timer.is_some() {
        "gpu-timestamps"
    } else {
        "cpu"
    };
    eprintln!(
        "adapter: {} ({}, {}), clock: {clock}",
        gpu.info.name,
        gpu.backend_name(),
        gpu.info.driver_info
    );
    let frames_per_mode = u64::from(args.warmup + args.frames);
    let progress = progress_bar(points.len() as u64 * modes.len() as u64 * frames_per_mode);

    // One renderer per mode, so that interleaving modes frame by frame never recreates a
    // reflection target or refits planes that the mode's own previous frame had ready.
    let mut renderers = modes
        .iter()
        .map(|_| Renderer::new(&gpu.device, OFFSCREEN_FORMAT, base_options.clip_method))
        .collect::<Result<Vec<_>, _>>()?;
    let measured = Bench {
        args,
        modes: &modes,
        base_options,
        gpu: &gpu,
        renderers: &mut renderers,
        timer: timer.as_ref(),
        progress: &progress,
        simulate_loss: scene_args::simulate_device_loss(),
    }
    .measure(points);
    let (runs, camera_path) = match measured {
        Ok(measured) => measured,
        Err(FrameFailure::Timeout(error)) => {
            // The device still runs the frame: dropping anything of it would wait for it
            // (Gpu::abandon).
            std::mem::forget((renderers, timer));
            gpu.abandon();
            return Err(error);
        }
        Err(FrameFailure::Other(error)) => return Err(error),
    };
    progress.finish_and_clear();

    let report = BenchReport::new(&gpu, clock, args, camera_path, runs);
    println!("{}", text_table(&report));
    outputs.write(&report)
}

/// `--modes` as modes, after checking that it names one and that `--frames` measures one.
fn parse_modes(args: &BenchArgs) -> Result<Vec<BenchMode>> {
    let modes: Vec<BenchMode> = args
        .modes
        .iter()
        .map(|name| BenchMode::find(name).map_err(anyhow::Error::msg))
        .collect::<Result<_>>()?;
    if modes.is_empty() {
        bail!("--modes names no mode");
    }
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    Ok(modes)
}

/// Fails where a point's image is larger than the adapter's textures can be.
fn check_sizes(gpu: &Gpu, points: &[Point]) -> Result<()> {
    let max = gpu.max_texture_side();
    for Point { size, .. } in points {
        if size[0] > max || size[1] > max {
            bail!(
                "size {}x{} is above this adapter's limit of {max} pixels per side",
                size[0],
                size[1]
            );
        }
    }
    Ok(())
}

/// The GPU timer `--clock` asks for: none on the CPU clock or where the adapter has no
/// timestamp queries (an error with `--clock gpu`).
fn frame_timer(gpu: &Gpu, clock: ClockArg) -> Result<Option<GpuTimer>> {
    let timer = match clock {
        ClockArg::Cpu => None,
        ClockArg::Auto | ClockArg::Gpu => {
            GpuTimer::new(&gpu.device, &gpu.queue, GpuTimer::FRAME_CAPACITY)
        }
    };
    if clock == ClockArg::Gpu && timer.is_none() {
        bail!(
            "--clock gpu: adapter `{}` has no timestamp queries",
            gpu.info.name
        );
    }
    Ok(timer)
}

/// The progress bar over all `frames` of the run.
fn progress_bar(frames: u64) -> ProgressBar {
    let progress = ProgressBar::new(frames);
    progress.set_style(
        ProgressStyle::with_template("{prefix:>24} [{bar:32}] {pos}/{len} frames, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    progress
}

/// The files `--json`, `--markdown`, `--csv` and `--plot` name, each written only once the run
/// has succeeded.
struct Outputs {
    json: Option<PendingFile>,
    markdown: Option<PendingFile>,
    csv: Option<PendingFile>,
    plot: Option<PendingFile>,
}

impl Outputs {
    /// Claims the files before any work, so an unwritable path fails in a second, not after
    /// minutes of rendering.
    fn claim(args: &BenchArgs) -> Result<Self> {
        let json = args.json.as_deref().map(PendingFile::create).transpose()?;
        let markdown = args
            .markdown
            .as_deref()
            .map(PendingFile::create)
            .transpose()?;
        let csv = args.csv.as_deref().map(PendingFile::create).transpose()?;
        if let Some(plot) = &args.plot {
            if !plot
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("png"))
            {
                bail!("plot `{}` must be a .png file", plot.display());
            }
            if args.sweep.is_none() {
                bail!("--plot draws a sweep; give --sweep triangles, size or reflectors");
            }
        }
        let plot = args.plot.as_deref().map(PendingFile::create).transpose()?;
        Ok(Self {
            json,
            markdown,
            csv,
            plot,
        })
    }

    /// Writes `report` into every claimed file.
    fn write(self, report: &BenchReport) -> Result<()> {
        if let Some(file) = self.json {
            write_text(&file, &(serde_json::to_string_pretty(report)? + "\n"))?;
            file.commit()?;
        }
        if let Some(file) = self.markdown {
            write_text(&file, &markdown(report))?;
            file.commit()?;
        }
        if let Some(file) = self.csv {
            write_text(&file, &csv(report))?;
            file.commit()?;
        }
        if let Some(file) = self.plot {
            plot(report, file.path())?;
            file.commit()?;
        }
        Ok(())
    }
}

fn write_text(file: &PendingFile, text: &str) -> Result<()> {
    std::fs::write(file.path(), text)
        .with_context(|| format!("cannot write `{}`", file.target().display()))
}

/// Why a run's frames stopped.
enum FrameFailure {
    /// A frame did not finish within `--frame-timeout`: the device still runs it, so nothing
    /// of the run may be dropped (the caller abandons the device).
    Timeout(anyhow::Error),
    /// Anything else.
    Other(anyhow::Error),
}

impl From<anyhow::Error> for FrameFailure {
    fn from(error: anyhow::Error) -> Self {
        if is_frame_timeout(&error) {
            FrameFailure::Timeout(error)
        } else {
            FrameFailure::Other(error)
        }
    }
}

/// A point's scene, kept for the next point where only the image size changes.
struct PointScene {
    point: Point,
    scene: Scene,
    /// One upload per mode's renderer.
    gpu_scenes: Vec<GpuScene>,
    lod: Option<LodReport>,
}

/// What measuring a run needs: the arguments, the modes with their renderers, the device.
struct Bench<'a> {
    args: &'a BenchArgs,
    modes: &'a [BenchMode],
    base_options: RenderOptions,
    gpu: &'a Gpu,
    renderers: &'a mut [Renderer],
    timer: Option<&'a GpuTimer>,
    progress: &'a ProgressBar,
    /// Lose the device mid-run (see scene_args).
    simulate_loss: bool,
}

impl Bench<'_> {
    /// Every point's run, and the camera path (the last point's) in words.
    fn measure(&mut self, points: Vec<Point>) -> Result<(Vec<RunReport>, String), FrameFailure> {
        let mut runs = Vec::new();
        let mut camera_path = String::new();
        let mut cached: Option<PointScene> = None;
        for point in points {
            let reuse = matches!(&cached, Some(c) if c.point.detail == point.detail && c.point.reflectors == point.reflectors);
            if !reuse {
                // Free the previous scene's uploads before making the next.
                drop(cached.take());
                cached = Some(self.load(point).map_err(FrameFailure::Other)?);
            }
            let Some(loaded) = &cached else {
                unreachable!("the scene was just loaded")
            };
            let start_view = scene_args::view(&self.args.scene, &loaded.scene)?;
            let path = CameraPath::new(&start_view);
            camera_path = path.describe();
            let target = Target::new(&self.gpu.device, point.size);
            match self.measure_point(&point, loaded, &path, &target) {
                Ok(run) => runs.push(run),
                Err(FrameFailure::Timeout(error)) => {
                    // The device still runs the frame: dropping anything of it would wait for
                    // it (Gpu::abandon).
                    std::mem::forget((cached, target));
                    let error = error.context(format!("view `{}`", start_view.name));
                    return Err(FrameFailure::Timeout(error));
                }
                Err(other) => return Err(other),
            }
        }
        Ok((runs, camera_path))
    }

    /// Loads, fits, simplifies and uploads (once per mode's renderer) the scene of `point`.
    fn load(&self, point: Point) -> Result<PointScene> {
        let args = self.args;
        let mut scene = load_point_scene(args, &point)?;
        scene_args::fit_to_adapter(&mut scene, &self.gpu.device.limits())?;
        let detail = point.detail.unwrap_or(args.scene.detail);
        let lod = scene_args::build_lod(&scene, &args.scene, detail)?;
        let gpu_scenes = self
            .renderers
            .iter()
            .map(|r| scene_args::upload(self.gpu, r, &scene, &args.scene, lod.as_ref()))
            .collect::<Result<Vec<_>, _>>()?;
        let lod = lod.map(|b| LodReport {
            build_s: b.seconds,
            triangles_per_level: b.triangles_per_level,
        });
        Ok(PointScene {
            point,
            scene,
            gpu_scenes,
            lod,
        })
    }

    /// Every mode's frames at `point`, summarised.
    fn measure_point(
        &mut self,
        point: &Point,
        loaded: &PointScene,
        path: &CameraPath,
        target: &Target,
    ) -> Result<RunReport, FrameFailure> {
        let scene = &loaded.scene;
        self.progress.set_prefix(format!(
            "{}x{} {}k triangles",
            point.size[0],
            point.size[1],
            scene.triangle_count() / 1000
        ));
        let options = self.point_options(point, scene)?;
        let samples = self.measure_frames(&loaded.gpu_scenes, path, target, &options)?;
        Ok(RunReport {
            size: point.size,
            detail: point.detail,
            reflectors: point.reflectors,
            reflectors_scene: scene.reflectors.len(),
            triangles_scene: scene.triangle_count() as u64,
            lod: loaded.lod.clone(),
            modes: mode_reports(self.modes, samples, &options)?,
        })
    }

    /// Each mode's render options at `point`.
    fn point_options(&self, point: &Point, scene: &Scene) -> Result<Vec<RenderOptions>> {
        let mut scene_options =
            scene_args::with_floor_pbr(self.base_options, &self.args.scene, scene);
        if let Some(case) = point.reflectors {
            scene_options.max_reflectors = case.asked + case.behind_camera;
        }
        scene_options.validate()?;
        Ok(self
            .modes
            .iter()
            .map(|m| m.options(&scene_options))
            .collect())
    }

    /// The warm-up and measured frames of every mode.
    fn measure_frames(
        &mut self,
        gpu_scenes: &[GpuScene],
        path: &CameraPath,
        target: &Target,
        options: &[RenderOptions],
    ) -> Result<Vec<Samples>, FrameFailure> {
        let args = self.args;
        let frames = args.warmup + args.frames;
        let mut samples: Vec<Samples> = self.modes.iter().map(|_| Samples::default()).collect();
        // Frame by frame, every mode in turn: a change in the machine's load (other processes,
        // clocks) then touches all modes alike instead of whichever ran at the time.
        for frame in 0..frames {
            for (i, mode) in self.modes.iter().enumerate() {
                if self.simulate_loss && frame == 1.min(frames - 1) && i == 0 {
                    // Mid-run, after every mode has rendered a frame (see scene_args).
                    self.gpu.simulate_loss();
                }
                let sample = render_frame(
                    self.gpu,
                    &mut self.renderers[i],
                    &gpu_scenes[i],
                    path,
                    target,
                    &options[i],
                    frame,
                    args,
                    self.timer,
                )
                .with_context(|| format!("mode {}", mode.name))?;
                self.progress.inc(1);
                if frame >= args.warmup {
                    samples[i].add(sample);
                } else {
                    samples[i].warmup(&sample);
                }
            }
        }
        Ok(samples)
    }
}

/// The output texture every mode renders into.
struct Target {
    size: [u32; 2],
    view: wgpu::TextureView,
}

impl Target {
    fn new(device: &wgpu::Device, size: [u32; 2]) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bench colour"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        Self {
            size,
            view: texture.create_view(&wgpu::TextureViewDescriptor::default()),
        }
    }
}
/// Renders frame `frame` of the path (warm-up frames stand at its start) and waits for it.
#[allow(clippy::too_many_arguments)]
fn render_frame(
    gpu: &Gpu,
    renderer: &mut Renderer,
    gpu_scene: &GpuScene,
    path: &CameraPath,
    target: &Target,
    options: &RenderOptions,
    frame: u32,
    args: &BenchArgs,
    timer: Option<&GpuTimer>,
) -> Result<FrameSample> {
    let t = if args.frames > 1 {
        frame.saturating_sub(args.warmup) as f32 / (args.frames - 1) as f32
    } else {
        0.0
    };
    let camera = camera_for_view(&path.at(t), target.size);
    let start = Instant::now();
    let watch = gpu.frame_watch(target.size, options.mode.name());
    if let Some(timer) = timer {
        timer.begin_frame();
    }
    let mut encoder = gpu
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("bench frame"),
        });
    let report = renderer.render(
        &gpu.device,
        &gpu.queue,
        &mut encoder,
        gpu_scene,
        &camera,
        &target.view,
        target.size,
        options,
        timer,
    )?;
    glossy_renderer::watchdog::record_simulated_hang(
        &gpu.device,
        &mut encoder,
        &target.view,
        OFFSCREEN_FORMAT,
    );
    if let Some(timer) = timer {
        timer.resolve(&mut encoder);
    }
    let submission = watch.submit(&gpu.queue, encoder.finish())?;
    let waited = match timer {
        Some(timer) => timer.read(&gpu.device, &watch).map(Some),
        None => watch.wait(&gpu.device, Some(submission)).map(|()| None),
    };
    // A lost device fails the wait vaguely or not at all (its timestamps then read as zeros),
    // so the loss is named before either result is used.
    gpu.check_lost()?;
    let timings = waited?;
    Ok(FrameSample {
        report,
        cpu_ms: start.elapsed().as_secs_f64() * 1e3,
        timings,
    })
}

/// Whether `error` is a frame that did not finish within `--frame-timeout`.
fn is_frame_timeout(error: &anyhow::Error) -> bool {
    error
        .chain()
        .any(|cause| matches!(cause.downcast_ref(), Some(RenderError::FrameTimeout { .. })))
}
