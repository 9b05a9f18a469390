//! What `glossy bench` measured: the frames of each mode as they come, and their medians in
//! the report that the formats write.

use super::modes::BenchMode;
use super::sweep::ReflectorCase;
use crate::args::BenchArgs;
use anyhow::{bail, Result};
use glossy_renderer::{Gpu, RenderOptions};
use serde::Serialize;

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

/// What one frame of one mode measured.
pub(super) struct FrameSample {
    pub(super) report: glossy_renderer::FrameReport,
    pub(super) cpu_ms: f64,
    pub(super) timings: Option<glossy_renderer::FrameTimings>,
}

/// The measured frames of one mode.
#[derive(Default)]
pub(super) struct Samples {
    gpu_ms: Vec<f64>,
    cpu_ms: Vec<f64>,
    passes: Vec<(String, Vec<f64>)>,
    last_report: Option<glossy_renderer::FrameReport>,
    reports: Vec<glossy_renderer::FrameReport>,
    plane_fit_ms: Option<f64>,
}

impl Samples {
    pub(super) fn warmup(&mut self, sample: &FrameSample) {
        self.plane_fit_ms = self
            .plane_fit_ms
            .or(sample.report.reflection.and_then(|r| r.plane_fit_ms));
    }

    pub(super) fn add(&mut self, sample: FrameSample) {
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

/// Each mode's report from its samples, with its ratios to the mirror's and to `none`'s
/// median where those ran.
pub(super) fn mode_reports(
    modes: &[BenchMode],
    samples: Vec<Samples>,
    options: &[RenderOptions],
) -> Result<Vec<ModeReport>> {
    let mut reports: Vec<ModeReport> = modes
        .iter()
        .zip(samples)
        .zip(options)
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
    Ok(reports)
}

impl BenchReport {
    /// The report of `runs` on `gpu`, whose frame times are on `clock`; its top-level `size`,
    /// `triangles_scene` and `modes` are the first run's.
    pub(super) fn new(
        gpu: &Gpu,
        clock: &str,
        args: &BenchArgs,
        camera_path: String,
        runs: Vec<RunReport>,
    ) -> Self {
        let first = &runs[0];
        let (size, triangles_scene, modes) =
            (first.size, first.triangles_scene, first.modes.clone());
        BenchReport {
            adapter: gpu.info.name.clone(),
            backend: gpu.backend_name(),
            driver: gpu.info.driver_info.clone(),
            clock: clock.into(),
            scene: args.scene.scene.clone(),
            camera_path,
            frames: args.frames,
            warmup: args.warmup,
            size,
            triangles_scene,
            modes,
            sweep: args.sweep.map(|s| s.name().to_string()),
            runs,
        }
    }
}

/// Median of `values` (the mean of the middle two for an even count); 0 when empty.
fn median(values: &[f64]) -> f64 {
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
