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

use crate::args::{BenchArgs, ClockArg, SweepArg};
use crate::render::PendingFile;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glam::Vec3;
use glossy_reflect::{Attenuation, ModelKind, PlaneOrientation};
use glossy_renderer::{
    camera_for_view, Gpu, GpuScene, GpuTimer, Mode, RenderError, RenderOptions, Renderer,
    OFFSCREEN_FORMAT,
};
use glossy_scene::{NamedView, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::time::Instant;

/// A benchmark mode: a name and how it sets the render options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BenchMode {
    /// The name on the command line and in the reports.
    pub name: &'static str,
    /// What the mode is, for `--help` and the markdown table.
    pub description: &'static str,
    mode: Mode,
    /// The reflection model of a glossy mode.
    model: Option<ModelKind>,
    attenuation: Option<Attenuation>,
}

/// Every mode, in report order: the paper's four columns first.
pub const MODES: &[BenchMode] = &[
    BenchMode {
        name: "none",
        description: "no reflection (paper: no mirror)",
        mode: Mode::None,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "mirror",
        description: "perfect mirror, full resolution (paper: perfect mirror)",
        mode: Mode::Mirror,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "glossy-64",
        description: "the paper's glossy reflection, 64 attenuation planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Planes {
            count: 64,
            orientation: PlaneOrientation::Tilted,
        }),
    },
    BenchMode {
        name: "glossy-128",
        description: "the paper's glossy reflection, 128 attenuation planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Planes {
            count: 128,
            orientation: PlaneOrientation::Tilted,
        }),
    },
    BenchMode {
        name: "glossy-analytic",
        description: "glossy reflection, exact per-pixel attenuation instead of planes",
        mode: Mode::Glossy,
        model: Some(ModelKind::Paper),
        attenuation: Some(Attenuation::Analytic),
    },
    BenchMode {
        name: "ggx",
        description: "GGX model: lobe energy per pixel, depth-gated anisotropic filter (--roughness)",
        mode: Mode::Glossy,
        model: Some(ModelKind::Ggx),
        attenuation: None,
    },
    BenchMode {
        name: "mirror-fresnel",
        description: "baseline: sharp full-resolution mirror times the exact Fresnel factor",
        mode: Mode::MirrorFresnel,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "gauss-fullres",
        description: "peer: full-resolution mirror, separable Gaussian (Babylon.js MirrorTexture blurKernel)",
        mode: Mode::GaussFullres,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "kawase-depth",
        description: "peer: half-resolution mirror, Kawase blur, depth-driven mix (drei MeshReflectorMaterial)",
        mode: Mode::KawaseDepth,
        model: None,
        attenuation: None,
    },
    BenchMode {
        name: "accum-16",
        description: "peer: 16 jittered mirrors accumulated (Diefenbach 1996)",
        mode: Mode::Accum16,
        model: None,
        attenuation: None,
    },
];

impl BenchMode {
    /// The mode called `name`.
    pub fn find(name: &str) -> Result<BenchMode, String> {
        MODES
            .iter()
            .find(|m| m.name == name)
            .copied()
            .ok_or_else(|| {
                let names: Vec<&str> = MODES.iter().map(|m| m.name).collect();
                format!("unknown mode `{name}` (expected {})", names.join(", "))
            })
    }

    fn options(&self, base: &RenderOptions) -> RenderOptions {
        let mut options = *base;
        options.mode = self.mode;
        if let Some(model) = self.model {
            options.model = model;
        }
        if let Some(attenuation) = self.attenuation {
            options.paper.attenuation = attenuation;
        }
        options
    }
}

/// `--modes` when not given: every mode.
pub const DEFAULT_MODES: &str =
    "none,mirror,glossy-64,glossy-128,glossy-analytic,ggx,mirror-fresnel,gauss-fullres,kawase-depth,accum-16";

/// The paper's figure 9 in frames per second, for the reference column of the markdown table.
const PAPER_FPS: &[(&str, f64, f64)] = &[
    ("none", 43.0, 20.0),
    ("mirror", 31.0, 13.0),
    ("glossy-64", 30.0, 11.0),
    ("glossy-128", 30.0, 11.0),
];

/// Cathedral details of `--sweep triangles`: about 10k, 40k, 160k and 640k triangles.
const SWEEP_DETAILS: [f32; 4] = [0.25, 1.0, 4.0, 16.0];
/// Image sizes of `--sweep size`.
const SWEEP_SIZES: [[u32; 2]; 4] = [[640, 512], [1280, 1024], [1920, 1536], [2560, 2048]];
/// Reflectors asked for by `--sweep reflectors` (`--plane auto --max-reflectors N`).
const SWEEP_REFLECTORS: [u32; 4] = [1, 2, 4, 8];
/// Reflectors `--sweep reflectors` puts behind the camera in its out-of-view case.
const SWEEP_HIDDEN_REFLECTORS: u32 = 4;

/// The reflectors of one run of `--sweep reflectors`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ReflectorCase {
    /// `--max-reflectors`: the scene's floor and largest flat regions, up to this many.
    pub asked: u32,
    /// Further reflectors behind the camera, facing it, out of view the whole path.
    pub behind_camera: u32,
}

/// One configuration to measure.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    size: [u32; 2],
    detail: Option<f32>,
    reflectors: Option<ReflectorCase>,
}

/// Median time of one pass over the measured frames.
#[derive(Clone, Debug, Serialize)]
pub struct PassReport {
    /// The pass's name (`main`, `reflected`, `attenuation`, `blur`, `composite`, ...).
    pub name: String,
    /// Median GPU milliseconds.
    pub ms_median: f64,
}

/// The measurements of one mode.
#[derive(Clone, Debug, Serialize)]
pub struct ModeReport {
    /// Mode name.
    pub name: String,
    /// Scene triangles drawn per frame (main pass plus every mirrored pass).
    pub triangles: u64,
    /// Median frame time in milliseconds, on the run's clock.
    pub frame_ms_median: f64,
    /// Fastest frame.
    pub frame_ms_min: f64,
    /// Slowest frame.
    pub frame_ms_max: f64,
    /// 1000 / median.
    pub fps: f64,
    /// Median CPU wall time from recording to completion (always measured).
    pub cpu_frame_ms_median: f64,
    /// Median frame time over the mirror's, where the mirror ran in the same run.
    pub ratio_to_mirror: Option<f64>,
    /// Reflection buffer size in pixels (absent in mode `none`).
    pub reflection_size: Option<[u32; 2]>,
    /// Attenuation planes drawn.
    pub planes: u32,
    /// Time to fit the attenuation planes, milliseconds (CPU, once per eye height: the path
    /// keeps it constant, so this is the one fit of the warm-up's first frame).
    pub plane_fit_ms: Option<f64>,
    /// Median frame time over `none`'s, where `none` ran in the same run.
    pub ratio_to_none: Option<f64>,
    /// Per-pass medians (empty on the CPU clock).
    pub passes: Vec<PassReport>,
    /// What culling left to draw, averaged over the measured frames.
    pub culling: CullingReport,
}

/// The culling counters of one mode ([`glossy_renderer::culling`]), per frame on average over
/// the measured frames (the camera moves, so they vary).
#[derive(Clone, Debug, Default, Serialize)]
pub struct CullingReport {
    /// `--culling on`.
    pub enabled: bool,
    /// Objects drawn in the main pass.
    pub main_objects: f64,
    /// Objects the main pass could have drawn.
    pub main_objects_total: f64,
    /// Triangles drawn in the main pass.
    pub main_triangles: f64,
    /// Objects drawn in the mirrored pass(es) (accum-16: all 16 renders together).
    pub reflected_objects: f64,
    /// Objects the mirrored pass(es) could have drawn.
    pub reflected_objects_total: f64,
    /// Triangles drawn in the mirrored pass(es).
    pub reflected_triangles: f64,
    /// Share of the frames that ran a mirrored pass at all (0 in mode `none`, and where the
    /// floor is out of view).
    pub reflected_pass_share: f64,
    /// Reflectors drawn per frame.
    pub reflectors_drawn: f64,
    /// Reflectors skipped per frame for being off screen (they cost no pass).
    pub reflectors_hidden: f64,
    /// Reflectors skipped per frame for being seen from behind.
    pub reflectors_behind: f64,
    /// Reflectors skipped per frame past `--max-reflectors`.
    pub reflectors_over_cap: f64,
    /// `draw_indexed` calls of the main pass.
    pub main_draw_calls: f64,
    /// `draw_indexed` calls of the mirrored pass(es).
    pub reflected_draw_calls: f64,
    /// Objects the mirrored pass(es) drew at each level of detail (level 0 first).
    pub reflected_lod_objects: Vec<f64>,
}

impl CullingReport {
    fn of(enabled: bool, frames: &[glossy_renderer::FrameReport]) -> Self {
        let n = frames.len().max(1) as f64;
        let mean = |f: &dyn Fn(&glossy_renderer::FrameReport) -> u64| {
            frames.iter().map(|r| f(r) as f64).sum::<f64>() / n
        };
        let reflected = |f: fn(&glossy_renderer::DrawCounts) -> u64| {
            move |r: &glossy_renderer::FrameReport| r.reflected.as_ref().map_or(0, f)
        };
        Self {
            enabled,
            main_objects: mean(&|r| r.main.objects),
            main_objects_total: mean(&|r| r.main.objects_total),
            main_triangles: mean(&|r| r.main.triangles),
            reflected_objects: mean(&reflected(|c| c.objects)),
            reflected_objects_total: mean(&reflected(|c| c.objects_total)),
            reflected_triangles: mean(&reflected(|c| c.triangles)),
            reflected_pass_share: mean(&|r| u64::from(r.reflected.is_some())),
            reflectors_drawn: mean(&|r| r.reflectors.len() as u64),
            reflectors_hidden: mean(&|r| u64::from(r.reflectors_skipped.hidden)),
            reflectors_behind: mean(&|r| u64::from(r.reflectors_skipped.behind)),
            reflectors_over_cap: mean(&|r| u64::from(r.reflectors_skipped.over_cap)),
            main_draw_calls: mean(&|r| r.main.draw_calls),
            reflected_draw_calls: mean(&reflected(|c| c.draw_calls)),
            reflected_lod_objects: (0..glossy_scene::lod::MAX_LOD_LEVELS)
                .map(|k| mean(&|r| r.reflected.as_ref().map_or(0, |c| c.lod_objects[k])))
                .collect(),
        }
    }
}

/// The culling counters of one frame, for `glossy render --stats`.
pub fn culling_json(enabled: bool, report: &glossy_renderer::FrameReport) -> serde_json::Value {
    let counts = |c: &glossy_renderer::DrawCounts| {
        serde_json::json!({
            "objects": c.objects,
            "objects_total": c.objects_total,
            "triangles": c.triangles,
            "draw_calls": c.draw_calls,
            "lod_objects": c.lod_objects,
        })
    };
    let reflectors: Vec<serde_json::Value> = report
        .reflectors
        .iter()
        .map(|r| {
            serde_json::json!({
                "index": r.index,
                "stencil_reference": r.stencil_reference,
                "screen_fraction": r.screen_fraction,
                "reflection_size": r.stats.map(|s| s.reflection_size),
                "reflected": r.reflected.as_ref().map(counts),
                "reflected_scissor": r.scissor,
                "roughness": r.roughness,
            })
        })
        .collect();
    let skipped = report.reflectors_skipped;
    serde_json::json!({
        "enabled": enabled,
        "main": counts(&report.main),
        "reflected": report.reflected.as_ref().map(counts),
        "reflected_scissor": report.reflected_scissor,
        "reflectors": reflectors,
        "reflectors_skipped": {
            "hidden": skipped.hidden,
            "behind": skipped.behind,
            "over_cap": skipped.over_cap,
            "disabled": skipped.disabled,
        },
    })
}

/// One measured configuration: a scene at a size, every mode.
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    /// Image size.
    pub size: [u32; 2],
    /// Cathedral detail (absent for glTF scenes).
    pub detail: Option<f32>,
    /// The reflectors of a `--sweep reflectors` run.
    pub reflectors: Option<ReflectorCase>,
    /// Reflectors in the scene.
    pub reflectors_scene: usize,
    /// Triangles in the scene.
    pub triangles_scene: u64,
    /// The reflection LOD chains' build (absent with `--reflection-lod off`).
    pub lod: Option<LodReport>,
    /// One entry per mode.
    pub modes: Vec<ModeReport>,
}

/// What building a run's reflection LOD chains took and gave.
#[derive(Clone, Debug, Serialize)]
pub struct LodReport {
    /// Wall time of the build, seconds (once per scene, before the frames).
    pub build_s: f64,
    /// Triangles of the whole scene at each level, level 0 first.
    pub triangles_per_level: Vec<u64>,
}

/// The machine-readable result of `glossy bench`.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Adapter name.
    pub adapter: String,
    /// Backend (`Vulkan`, `Gl`, ...).
    pub backend: String,
    /// Driver and its version.
    pub driver: String,
    /// `gpu-timestamps` or `cpu`: what `frame_ms_*` measure.
    pub clock: String,
    /// Scene given to `--scene`.
    pub scene: String,
    /// The camera path, in words.
    pub camera_path: String,
    /// Frames measured per mode.
    pub frames: u32,
    /// Frames rendered before measuring.
    pub warmup: u32,
    /// Image size of the plain run (the first run's).
    pub size: [u32; 2],
    /// Triangles of the plain run's scene.
    pub triangles_scene: u64,
    /// The plain run's modes (for a sweep: the first point's).
    pub modes: Vec<ModeReport>,
    /// `triangles`, `size` or `reflectors` for a sweep.
    pub sweep: Option<String>,
    /// Every run of the sweep (one for a plain run).
    pub runs: Vec<RunReport>,
}

/// Runs `glossy bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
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
    let base_options = scene_args::options(&args.scene);
    base_options.validate()?;
    let is_cathedral = args.scene.scene == "cathedral";
    if args.sweep == Some(SweepArg::Triangles) && !is_cathedral {
        bail!("--sweep triangles regenerates the cathedral; it needs --scene cathedral");
    }
    // Files are claimed before any work, so an unwritable path fails in a second, not after
    // minutes of rendering.
    let json_file = args.json.as_deref().map(PendingFile::create).transpose()?;
    let markdown_file = args
        .markdown
        .as_deref()
        .map(PendingFile::create)
        .transpose()?;
    let csv_file = args.csv.as_deref().map(PendingFile::create).transpose()?;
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
    let plot_file = args.plot.as_deref().map(PendingFile::create).transpose()?;

    let points = sweep_points(args, is_cathedral);

    let mut gpu = Gpu::new(scene_args::backend(&args.scene))?;
    gpu.set_frame_timeout(args.frame_timeout)?;
    let simulate_loss = scene_args::simulate_device_loss();
    let max = gpu.max_texture_side();
    for Point { size, .. } in &points {
        if size[0] > max || size[1] > max {
            bail!(
                "size {}x{} is above this adapter's limit of {max} pixels per side",
                size[0],
                size[1]
            );
        }
    }
    let timer = match args.clock {
        ClockArg::Cpu => None,
        ClockArg::Auto | ClockArg::Gpu => {
            GpuTimer::new(&gpu.device, &gpu.queue, GpuTimer::FRAME_CAPACITY)
        }
    };
    if args.clock == ClockArg::Gpu && timer.is_none() {
        bail!(
            "--clock gpu: adapter `{}` has no timestamp queries",
            gpu.info.name
        );
    }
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
    let progress = ProgressBar::new(points.len() as u64 * modes.len() as u64 * frames_per_mode);
    progress.set_style(
        ProgressStyle::with_template("{prefix:>24} [{bar:32}] {pos}/{len} frames, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );

    // One renderer per mode, so that interleaving modes frame by frame never recreates a
    // reflection target or refits planes that the mode's own previous frame had ready.
    let mut renderers = modes
        .iter()
        .map(|_| Renderer::new(&gpu.device, OFFSCREEN_FORMAT, base_options.clip_method))
        .collect::<Result<Vec<_>, _>>()?;
    let mut runs = Vec::new();
    let mut camera_path = String::new();
    let mut cached: Option<(Point, Scene, Vec<GpuScene>, Option<LodReport>)> = None;
    for point in points {
        let Point {
            size,
            detail,
            reflectors,
        } = point;
        let reuse =
            matches!(&cached, Some((p, ..)) if p.detail == detail && p.reflectors == reflectors);
        if !reuse {
            // Free the previous scene's uploads before making the next.
            drop(cached.take());
            let mut scene = load_point_scene(args, &point)?;
            scene_args::fit_to_adapter(&mut scene, &gpu.device.limits())?;
            let detail = point.detail.unwrap_or(args.scene.detail);
            let lod = scene_args::build_lod(&scene, &args.scene, detail)?;
            let gpu_scenes = renderers
                .iter()
                .map(|r| scene_args::upload(&gpu, r, &scene, &args.scene, lod.as_ref()))
                .collect::<Result<Vec<_>, _>>()?;
            let lod = lod.map(|b| LodReport {
                build_s: b.seconds,
                triangles_per_level: b.triangles_per_level,
            });
            cached = Some((point, scene, gpu_scenes, lod));
        }
        let Some((_, scene, gpu_scenes, lod)) = &cached else {
            unreachable!("the scene was just loaded")
        };
        let start_view = scene_args::view(&args.scene, scene)?;
        let path = CameraPath::new(&start_view);
        camera_path = path.describe();
        let target = Target::new(&gpu.device, size);
        progress.set_prefix(format!(
            "{}x{} {}k triangles",
            size[0],
            size[1],
            scene.triangle_count() / 1000
        ));
        let mut samples: Vec<Samples> = modes.iter().map(|_| Samples::default()).collect();
        let mut scene_options = scene_args::with_floor_pbr(base_options, &args.scene, scene);
        if let Some(case) = reflectors {
            scene_options.max_reflectors = case.asked + case.behind_camera;
        }
        scene_options.validate()?;
        let options: Vec<RenderOptions> = modes.iter().map(|m| m.options(&scene_options)).collect();
        // Frame by frame, every mode in turn: a change in the machine's load (other processes,
        // clocks) then touches all modes alike instead of whichever ran at the time.
        for frame in 0..args.warmup + args.frames {
            for (i, mode) in modes.iter().enumerate() {
                if simulate_loss && frame == 1.min(args.warmup + args.frames - 1) && i == 0 {
                    // Mid-run, after every mode has rendered a frame (see scene_args).
                    gpu.simulate_loss();
                }
                let sampled = render_frame(
                    &gpu,
                    &mut renderers[i],
                    &gpu_scenes[i],
                    &path,
                    &target,
                    &options[i],
                    frame,
                    args,
                    timer.as_ref(),
                )
                .with_context(|| format!("mode {}", mode.name));
                let sample = match sampled {
                    Ok(sample) => sample,
                    Err(error) if is_frame_timeout(&error) => {
                        // The device still runs the frame: dropping anything of it would
                        // wait for it (Gpu::abandon).
                        std::mem::forget((renderers, cached, timer, target));
                        gpu.abandon();
                        return Err(error.context(format!("view `{}`", start_view.name)));
                    }
                    Err(error) => return Err(error),
                };
                progress.inc(1);
                if frame >= args.warmup {
                    samples[i].add(sample);
                } else {
                    samples[i].warmup(&sample);
                }
            }
        }
        let mut reports: Vec<ModeReport> = modes
            .iter()
            .zip(samples)
            .zip(&options)
            .map(|((mode, samples), options)| samples.summarise(mode, options.culling))
            .collect::<Result<_>>()?;
        let mirror_ms = reports
            .iter()
            .find(|r| r.name == "mirror")
            .map(|r| r.frame_ms_median);
        let none_ms = reports
            .iter()
            .find(|r| r.name == "none")
            .map(|r| r.frame_ms_median);
        for r in &mut reports {
            r.ratio_to_mirror = mirror_ms.map(|m| r.frame_ms_median / m);
            r.ratio_to_none = none_ms.map(|m| r.frame_ms_median / m);
        }
        runs.push(RunReport {
            size,
            detail,
            reflectors,
            reflectors_scene: scene.reflectors.len(),
            triangles_scene: scene.triangle_count() as u64,
            lod: lod.clone(),
            modes: reports,
        });
    }
    progress.finish_and_clear();

    let first = &runs[0];
    let report = BenchReport {
        adapter: gpu.info.name.clone(),
        backend: gpu.backend_name(),
        driver: gpu.info.driver_info.clone(),
        clock: clock.into(),
        scene: args.scene.scene.clone(),
        camera_path,
        frames: args.frames,
        warmup: args.warmup,
        size: first.size,
        triangles_scene: first.triangles_scene,
        modes: first.modes.clone(),
        sweep: args.sweep.map(|s| s.name().to_string()),
        runs: runs.clone(),
    };
    println!("{}", text_table(&report));
    if let Some(file) = json_file {
        write_text(&file, &(serde_json::to_string_pretty(&report)? + "\n"))?;
        file.commit()?;
    }
    if let Some(file) = markdown_file {
        write_text(&file, &markdown(&report))?;
        file.commit()?;
    }
    if let Some(file) = csv_file {
        write_text(&file, &csv(&report))?;
        file.commit()?;
    }
    if let Some(file) = plot_file {
        plot(&report, file.path())?;
        file.commit()?;
    }
    Ok(())
}

fn write_text(file: &PendingFile, text: &str) -> Result<()> {
    std::fs::write(file.path(), text)
        .with_context(|| format!("cannot write `{}`", file.target().display()))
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

/// The benchmark's camera path: a walk forward along the start view's horizontal direction,
/// swaying sideways, at constant eye height (so the attenuation planes are fitted once, as
/// they would be for a walking viewer).
struct CameraPath {
    start: NamedView,
    forward: Vec3,
    side: Vec3,
    walk_m: f32,
    sway_m: f32,
}

impl CameraPath {
    fn new(start: &NamedView) -> Self {
        let direction = start.target - start.eye;
        let horizontal = Vec3::new(direction.x, 0.0, direction.z);
        let forward = horizontal.try_normalize().unwrap_or(Vec3::NEG_Z);
        let side = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        // A quarter of the way to the target, at most 10 m; sway a tenth of that.
        let walk_m = (horizontal.length() * 0.25).min(10.0);
        Self {
            start: start.clone(),
            forward,
            side,
            walk_m,
            sway_m: walk_m * 0.1,
        }
    }

    /// The view at `t` in [0, 1].
    fn at(&self, t: f32) -> NamedView {
        let offset = self.forward * (self.walk_m * t)
            + self.side * (self.sway_m * (std::f32::consts::TAU * t).sin());
        NamedView {
            eye: self.start.eye + offset,
            target: self.start.target + offset,
            ..self.start.clone()
        }
    }

    fn describe(&self) -> String {
        format!(
            "view `{}`: eye {:?} walking {:.1} m towards {:?} with {:.2} m of sideways sway, eye height constant",
            self.start.name,
            self.start.eye.to_array(),
            self.walk_m,
            self.start.target.to_array(),
            self.sway_m
        )
    }
}

/// What one frame of one mode measured.
struct FrameSample {
    report: glossy_renderer::FrameReport,
    cpu_ms: f64,
    timings: Option<glossy_renderer::FrameTimings>,
}

/// The measured frames of one mode.
#[derive(Default)]
struct Samples {
    gpu_ms: Vec<f64>,
    cpu_ms: Vec<f64>,
    passes: Vec<(String, Vec<f64>)>,
    last_report: Option<glossy_renderer::FrameReport>,
    reports: Vec<glossy_renderer::FrameReport>,
    plane_fit_ms: Option<f64>,
}

impl Samples {
    fn warmup(&mut self, sample: &FrameSample) {
        self.plane_fit_ms = self
            .plane_fit_ms
            .or(sample.report.reflection.and_then(|r| r.plane_fit_ms));
    }

    fn add(&mut self, sample: FrameSample) {
        self.warmup(&sample);
        self.cpu_ms.push(sample.cpu_ms);
        if let Some(timings) = sample.timings {
            self.gpu_ms.push(timings.span_ms);
            // A pass recorded several times a frame (accum-16's mirrored renders) counts as
            // their sum: the frame's cost of that step.
            let mut frame_passes: Vec<(&str, f64)> = Vec::new();
            for pass in &timings.passes {
                match frame_passes.iter_mut().find(|(name, _)| *name == pass.name) {
                    Some((_, ms)) => *ms += pass.ms,
                    None => frame_passes.push((pass.name, pass.ms)),
                }
            }
            for (name, ms) in frame_passes {
                match self.passes.iter_mut().find(|(n, _)| n == name) {
                    Some((_, times)) => times.push(ms),
                    None => self.passes.push((name.to_string(), vec![ms])),
                }
            }
        }
        self.last_report = Some(sample.report.clone());
        self.reports.push(sample.report);
    }

    fn summarise(self, mode: &BenchMode, culling: bool) -> Result<ModeReport> {
        let Some(report) = self.last_report else {
            bail!("mode {}: no frame was measured", mode.name);
        };
        let frame_ms = if self.gpu_ms.is_empty() {
            &self.cpu_ms
        } else {
            &self.gpu_ms
        };
        let median_ms = median(frame_ms);
        let reflection = report.reflection;
        Ok(ModeReport {
            name: mode.name.to_string(),
            triangles: report.triangles_drawn,
            frame_ms_median: median_ms,
            frame_ms_min: frame_ms.iter().copied().fold(f64::INFINITY, f64::min),
            frame_ms_max: frame_ms.iter().copied().fold(0.0, f64::max),
            fps: 1e3 / median_ms.max(1e-9),
            cpu_frame_ms_median: median(&self.cpu_ms),
            ratio_to_mirror: None,
            ratio_to_none: None,
            reflection_size: reflection.map(|r| r.reflection_size),
            planes: reflection.map_or(0, |r| r.planes),
            plane_fit_ms: self.plane_fit_ms,
            passes: self
                .passes
                .into_iter()
                .map(|(name, times)| PassReport {
                    name,
                    ms_median: median(&times),
                })
                .collect(),
            culling: CullingReport::of(culling, &self.reports),
        })
    }
}

/// The configurations `args` asks for: one, or a sweep's.
fn sweep_points(args: &BenchArgs, is_cathedral: bool) -> Vec<Point> {
    let detail = is_cathedral.then_some(args.scene.detail);
    let point = |size, detail, reflectors| Point {
        size,
        detail,
        reflectors,
    };
    match args.sweep {
        None => vec![point(args.size, detail, None)],
        Some(SweepArg::Triangles) => SWEEP_DETAILS
            .iter()
            .map(|&d| point(args.size, Some(d), None))
            .collect(),
        Some(SweepArg::Size) => SWEEP_SIZES
            .iter()
            .map(|&s| point(s, detail, None))
            .collect(),
        Some(SweepArg::Reflectors) => SWEEP_REFLECTORS
            .iter()
            .map(|&asked| ReflectorCase {
                asked,
                behind_camera: 0,
            })
            .chain([ReflectorCase {
                asked: 1,
                behind_camera: SWEEP_HIDDEN_REFLECTORS,
            }])
            .map(|case| point(args.size, detail, Some(case)))
            .collect(),
    }
}

/// The scene of `point`: `--scene` at the point's detail, with the point's reflectors (for a
/// reflector sweep, `--plane auto --max-reflectors N`, and upright quads behind the start
/// view's eye facing it, one metre apart, which the camera walks away from).
fn load_point_scene(args: &BenchArgs, point: &Point) -> Result<Scene> {
    let mut scene_args = args.scene.clone();
    if let Some(detail) = point.detail {
        scene_args.detail = detail;
    }
    let Some(case) = point.reflectors else {
        return scene_args::load_scene(&scene_args);
    };
    scene_args.reflector_planes = vec![glossy_scene::floor::PlaneChoice::Auto];
    scene_args.max_reflectors = Some(case.asked);
    let mut scene = scene_args::load_scene(&scene_args)?;
    if case.behind_camera > 0 {
        let view = scene_args::view(&args.scene, &scene)?;
        // Upright walls: a floor's mirror never shows what stands upright behind the eye.
        let forward = view.forward();
        let back = -glam::Vec3::new(forward.x, 0.0, forward.z).normalize_or(glam::Vec3::Z);
        let planes = (1..=case.behind_camera)
            .filter_map(|k| {
                let point = view.eye + back * (1.0 + k as f32);
                glossy_scene::Plane::from_point_normal(point, -back)
            })
            .map(glossy_scene::floor::PlaneChoice::Plane)
            .collect();
        let options = glossy_scene::floor::FloorOptions {
            planes,
            ..Default::default()
        };
        glossy_scene::floor::add_reflectors(&mut scene, &options);
    }
    Ok(scene)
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

/// Median of `values` (the mean of the middle two for an even count); 0 when empty.
pub fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    if sorted.len() % 2 == 0 {
        (sorted[mid - 1] + sorted[mid]) / 2.0
    } else {
        sorted[mid]
    }
}

fn passes_text(mode: &ModeReport) -> String {
    mode.passes
        .iter()
        .map(|p| format!("{} {:.2}", p.name, p.ms_median))
        .collect::<Vec<_>>()
        .join(", ")
}

fn ratio_text(ratio: Option<f64>) -> String {
    ratio.map_or_else(|| "-".into(), |r| format!("{r:.3}"))
}

/// `, reflectors: ...` for a run of `--sweep reflectors`, else nothing.
fn reflectors_text(run: &RunReport) -> String {
    match run.reflectors {
        Some(case) if case.behind_camera > 0 => format!(
            ", reflectors: the floor and {} behind the camera ({} in the scene)",
            case.behind_camera, run.reflectors_scene
        ),
        Some(case) => format!(
            ", reflectors: up to {} ({} in the scene)",
            case.asked, run.reflectors_scene
        ),
        None => String::new(),
    }
}

/// The run as a plain-text table for the terminal.
fn text_table(report: &BenchReport) -> String {
    let mut out = format!(
        "{} ({}), clock {}, {} frames after {} warm-up\n",
        report.adapter, report.backend, report.clock, report.frames, report.warmup
    );
    for run in &report.runs {
        out += &format!(
            "\n{}x{}, {} scene triangles{}\n{:<16} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>10} {:>10}  passes (ms)\n",
            run.size[0],
            run.size[1],
            run.triangles_scene,
            reflectors_text(run),
            "mode",
            "fps",
            "median ms",
            "min ms",
            "max ms",
            "x none",
            "x mirror",
            "triangles",
            "reflectors"
        );
        for m in &run.modes {
            out += &format!(
                "{:<16} {:>8.1} {:>9.2} {:>9.2} {:>9.2} {:>8} {:>8} {:>10} {:>10.2}  {}\n",
                m.name,
                m.fps,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                ratio_text(m.ratio_to_none),
                ratio_text(m.ratio_to_mirror),
                m.triangles,
                m.culling.reflectors_drawn,
                passes_text(m)
            );
        }
        out += &lod_table(run, false);
    }
    out
}

/// The run as markdown, the paper's four columns next to its figure 9.
fn markdown(report: &BenchReport) -> String {
    let mut out = format!(
        "Adapter: **{}** ({}, {}); clock: {}; scene `{}`; {} frames after {} warm-up; camera path: {}.\n",
        report.adapter,
        report.backend,
        report.driver,
        report.clock,
        report.scene,
        report.frames,
        report.warmup,
        report.camera_path
    );
    for run in &report.runs {
        out += &format!(
            "\n**{}x{}, {} scene triangles{}**\n\n| mode | fps | frame ms (median) | min | max | × none | × mirror | triangles drawn | reflectors drawn | paper GeForce 4 Ti fps | paper GeForce 2 Go fps | per-pass ms (median) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
            run.size[0], run.size[1], run.triangles_scene, reflectors_text(run)
        );
        for m in &run.modes {
            let paper = PAPER_FPS.iter().find(|(name, _, _)| *name == m.name);
            let (gf4, gf2) = paper.map_or(("".to_string(), "".to_string()), |(_, a, b)| {
                (format!("{a}"), format!("{b}"))
            });
            out += &format!(
                "| `{}` | {:.1} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {:.2} | {} | {} | {} |\n",
                m.name,
                m.fps,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                ratio_text(m.ratio_to_none),
                ratio_text(m.ratio_to_mirror),
                m.triangles,
                m.culling.reflectors_drawn,
                gf4,
                gf2,
                passes_text(m)
            );
        }
        out += &lod_table(run, true);
    }
    out
}

/// Per pass and mode: triangles, draw calls and the objects drawn at each level of detail,
/// after the chains' build time (issue 24).
fn lod_table(run: &RunReport, markdown: bool) -> String {
    let mut out = match &run.lod {
        Some(lod) => format!(
            "\nreflection LOD: {} levels of {:?} triangles, built in {:.2} s\n",
            lod.triangles_per_level.len(),
            lod.triangles_per_level,
            lod.build_s
        ),
        None => "\nreflection LOD: off\n".to_string(),
    };
    let rows = run.modes.iter().map(|m| {
        let c = &m.culling;
        let depth = run.lod.as_ref().map_or(1, |l| l.triangles_per_level.len());
        let levels: Vec<String> = c.reflected_lod_objects
            [..depth.min(c.reflected_lod_objects.len())]
            .iter()
            .map(|n| format!("{n:.0}"))
            .collect();
        [
            m.name.clone(),
            format!("{:.0}", c.main_triangles),
            format!("{:.1}", c.main_draw_calls),
            format!("{:.0}", c.reflected_triangles),
            format!("{:.1}", c.reflected_draw_calls),
            levels.join(" / "),
        ]
    });
    let header = [
        "mode",
        "main triangles",
        "main draws",
        "mirrored triangles",
        "mirrored draws",
        "mirrored objects per level",
    ];
    if markdown {
        out += &format!(
            "\n| {} |\n|---|---:|---:|---:|---:|---|\n",
            header.join(" | ")
        );
        for row in rows {
            out += &format!("| {} |\n", row.join(" | "));
        }
    } else {
        let line = |r: &[String]| {
            format!(
                "{:<16} {:>14} {:>10} {:>18} {:>14}  {}\n",
                r[0], r[1], r[2], r[3], r[4], r[5]
            )
        };
        out += &line(&header.map(String::from));
        for row in rows {
            out += &line(&row);
        }
    }
    out
}

/// One CSV row per run and mode.
fn csv(report: &BenchReport) -> String {
    let mut out = String::from(
        "width,height,detail,reflectors_asked,reflectors_behind_camera,triangles_scene,mode,triangles,reflectors_drawn,frame_ms_median,frame_ms_min,frame_ms_max,fps,cpu_frame_ms_median,ratio_to_mirror,ratio_to_none\n",
    );
    for run in &report.runs {
        for m in &run.modes {
            out += &format!(
                "{},{},{},{},{},{},{},{},{:.3},{:.4},{:.4},{:.4},{:.3},{:.4},{},{}\n",
                run.size[0],
                run.size[1],
                run.detail.map_or_else(String::new, |d| d.to_string()),
                run.reflectors
                    .map_or_else(String::new, |c| c.asked.to_string()),
                run.reflectors
                    .map_or_else(String::new, |c| c.behind_camera.to_string()),
                run.triangles_scene,
                m.name,
                m.triangles,
                m.culling.reflectors_drawn,
                m.frame_ms_median,
                m.frame_ms_min,
                m.frame_ms_max,
                m.fps,
                m.cpu_frame_ms_median,
                m.ratio_to_mirror
                    .map_or_else(String::new, |r| format!("{r:.4}")),
                m.ratio_to_none
                    .map_or_else(String::new, |r| format!("{r:.4}"))
            );
        }
    }
    out
}

/// Frame time per mode against the sweep's variable (for `reflectors`, the reflectors the
/// run's modes drew per frame, on the visible runs; the out-of-view run is in the table).
fn plot(report: &BenchReport, path: &std::path::Path) -> Result<()> {
    let sweep = report.sweep.as_deref();
    let mut names: Vec<&str> = Vec::new();
    for run in &report.runs {
        for m in &run.modes {
            if !names.contains(&m.name.as_str()) {
                names.push(&m.name);
            }
        }
    }
    let x_of = |run: &RunReport| match sweep {
        Some("size") => Some(f64::from(run.size[0]) * f64::from(run.size[1]) / 1e6),
        Some("reflectors") => run.reflectors.filter(|c| c.behind_camera == 0).map(|_| {
            run.modes
                .iter()
                .map(|m| m.culling.reflectors_drawn)
                .fold(0.0, f64::max)
        }),
        _ => Some(run.triangles_scene as f64 / 1e3),
    };
    let series: Vec<glossy_plot::Series> = names
        .iter()
        .map(|name| {
            glossy_plot::Series::new(
                *name,
                report.runs.iter().filter_map(|run| {
                    let m = run.modes.iter().find(|m| m.name == *name)?;
                    Some((x_of(run)?, m.frame_ms_median))
                }),
            )
        })
        .collect();
    let frame_ms = "median frame time (ms)";
    let (variable, x_axis, y_axis) = match sweep {
        Some("size") => (
            "image size",
            glossy_plot::Axis::log("megapixels"),
            glossy_plot::Axis::log(frame_ms),
        ),
        // Times within a factor of two: a linear axis, starting at zero, reads better.
        Some("reflectors") => (
            "reflectors",
            glossy_plot::Axis::linear("reflectors drawn per frame (glossy modes)"),
            glossy_plot::Axis::linear(frame_ms),
        ),
        _ => (
            "scene triangles",
            glossy_plot::Axis::log("scene triangles (thousands)"),
            glossy_plot::Axis::log(frame_ms),
        ),
    };
    // The adapter's name without its parenthesised details keeps the title inside the image.
    let adapter = report.adapter.split(" (").next().unwrap_or(&report.adapter);
    let chart = glossy_plot::Chart::new(
        format!("glossy bench, {adapter}: frame time against {variable}"),
        x_axis,
        y_axis,
    );
    glossy_plot::line_chart_png(path, &chart, &series).context("drawing the plot")
}
