//! `glossy view`: the interactive viewer (glossy-viewer) with the scene, camera and material
//! flags of `glossy render`, and its scripted mode for tests, demos and soak runs (many
//! frames, resizes every few frames, a JSON report of memory and errors, a simulated device
//! loss).

use crate::args::{ShowArg, ViewArgs};
use crate::render::PendingFile;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glossy_viewer::report::{MemorySample, Messages};
use glossy_viewer::RunReport;
use std::path::Path;

/// Fails unless `path` is a `.png` in an existing folder.
fn check_png_target(path: &Path) -> Result<()> {
    let is_png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        bail!("screenshot `{}` must be a .png file", path.display());
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "cannot write `{}`: folder `{}` does not exist",
            path.display(),
            dir.display()
        );
    }
    Ok(())
}

/// Runs `glossy view`.
pub fn run(args: &ViewArgs) -> Result<()> {
    if let Some(path) = &args.screenshot {
        check_png_target(path)?;
    }
    let report_file = match &args.report {
        Some(path)
            if !path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("json")) =>
        {
            bail!("report `{}` must be a .json file", path.display())
        }
        Some(path) => Some(PendingFile::create(path)?),
        None => None,
    };
    if !args.screenshot_dir.is_dir() {
        bail!(
            "screenshot folder `{}` does not exist",
            args.screenshot_dir.display()
        );
    }
    let options = scene_args::options(&args.scene);
    options.validate()?;
    let scene = scene_args::load_scene(&args.scene)?;
    let view = scene_args::view(&args.scene, &scene)?;
    // The chains `glossy render` builds for the same flags, through the same function, so that
    // the window's mirrored passes choose the same levels.
    let lod = scene_args::build_lod(&scene, &args.scene, args.scene.detail)?;
    scene_args::note_lod(lod.as_ref());
    let options = scene_args::with_floor_pbr(options, &args.scene, &scene);
    options.validate()?;
    let view_name = view.name.clone();
    let scene_name = if args.scene.scene == "cathedral" {
        "cathedral".to_string()
    } else {
        Path::new(&args.scene.scene)
            .file_name()
            .map_or_else(|| args.scene.scene.clone(), |n| n.to_string_lossy().into())
    };
    // Dropped files load exactly as `--scene FILE` would.
    let loader_args = args.scene.clone();
    let loader: glossy_viewer::SceneLoader = Box::new(move |path: &Path| {
        let mut a = loader_args.clone();
        a.scene = path.to_string_lossy().into_owned();
        let load = || -> Result<glossy_viewer::ViewerScene> {
            let scene = scene_args::load_scene(&a)?;
            let lod = scene_args::build_lod(&scene, &a, a.detail)?;
            scene_args::note_lod(lod.as_ref());
            Ok(glossy_viewer::ViewerScene {
                scene,
                lod: lod.map(|b| b.lod),
            })
        };
        load().map_err(|e| format!("{e:#}"))
    });
    let script = match (args.frames, &args.screenshot) {
        (Some(frames), Some(screenshot)) => Some(glossy_viewer::Script {
            frames,
            screenshot: screenshot.clone(),
            resize_to: args.resize_to,
            resize_every: args.resize_every,
        }),
        _ => None,
    };
    if report_file.is_some() {
        // wgpu's validation and driver messages arrive as log records: count them.
        glossy_viewer::report::install_log_counter();
    }
    let environment = scene_args::environment_texels(&args.scene)?.map(|texels| {
        glossy_viewer::ViewerEnvironment {
            texels,
            settings: scene_args::environment_settings(&args.scene),
            background: args
                .scene
                .background
                .unwrap_or(glossy_renderer::environment::Background::Environment),
        }
    });
    let (outcome, report) = glossy_viewer::run_reporting(glossy_viewer::ViewerConfig {
        scene,
        lod: lod.map(|b| b.lod),
        environment,
        scene_name,
        view,
        options,
        backend: scene_args::backend(&args.scene),
        window_size: args.size,
        vsync: args.vsync.on(),
        show_ui: !args.no_ui,
        script,
        loader: Some(loader),
        screenshot_dir: args.screenshot_dir.clone(),
        display: match args.show {
            ShowArg::Image => glossy_viewer::Display::Image,
            ShowArg::StencilMask => glossy_viewer::Display::StencilMask,
            ShowArg::ReflectionBuffer => glossy_viewer::Display::ReflectionBuffer,
            ShowArg::BlurredReflection => glossy_viewer::Display::BlurredReflection,
        },
        show_planes: args.plane_lines,
        simulate_device_loss_at: args.simulate_device_loss_at,
        report: report_file.is_some(),
        frame_timeout: args.frame_timeout,
    });
    for loss in &report.device_losses {
        eprintln!("{}", loss.note());
    }
    if let Some(file) = report_file {
        let json = report_json(args, &report, outcome.as_ref().err());
        std::fs::write(file.path(), serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("cannot write `{}`", file.target().display()))?;
        file.commit()?;
    }
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err(
            error @ glossy_viewer::ViewerError::Render(glossy_renderer::RenderError::FrameTimeout {
                ..
            }),
        ) => return Err(anyhow::Error::new(error).context(format!("view `{view_name}`"))),
        Err(error) => return Err(error.into()),
    };
    eprintln!(
        "adapter: {} ({}); {} frames",
        outcome.adapter, outcome.backend, outcome.frames
    );
    if let (Some(path), Some([w, h])) = (&args.screenshot, outcome.screenshot_size) {
        eprintln!("wrote {} ({w}x{h})", path.display());
    }
    Ok(())
}

/// The `--report` file's content.
fn report_json(
    args: &ViewArgs,
    report: &RunReport,
    error: Option<&glossy_viewer::ViewerError>,
) -> serde_json::Value {
    let sample = |m: &Option<MemorySample>| {
        m.as_ref().map(|m| {
            serde_json::json!({
                "frame": m.frame,
                "rss_bytes": m.rss_bytes,
                "peak_rss_bytes": m.peak_rss_bytes,
                "allocator": m.allocator.map(|a| serde_json::json!({
                    "allocated_bytes": a.allocated_bytes,
                    "reserved_bytes": a.reserved_bytes,
                    "allocations": a.allocations,
                    "blocks": a.blocks,
                })),
            })
        })
    };
    let messages = |m: &Messages| serde_json::json!({ "count": m.count, "first": m.first });
    let rss = |m: &Option<MemorySample>| m.as_ref().and_then(|m| m.rss_bytes);
    // End against frame 100, the soak's bound.
    let growth = match (rss(&report.at_frame_100), rss(&report.at_end)) {
        (Some(a), Some(b)) if a > 0 => Some(b as f64 / a as f64 - 1.0),
        _ => None,
    };
    let mut errors = report.gpu_errors.clone();
    errors.count += report.log_errors.count;
    errors.first.extend(report.log_errors.first.iter().cloned());
    errors.first.truncate(glossy_viewer::report::KEPT_MESSAGES);
    serde_json::json!({
        "succeeded": error.is_none(),
        "error": error.map(|e| e.to_string()),
        "adapter": report.adapter,
        "backend": report.backend,
        "size": args.size,
        "frames_asked": args.frames,
        "resize_every": args.resize_every,
        "frames": report.frames,
        "resizes": report.resizes,
        "elapsed_s": report.elapsed_s,
        "frames_per_s": if report.elapsed_s > 0.0 { Some(report.frames as f64 / report.elapsed_s) } else { None },
        "rss_bytes_frame_100": rss(&report.at_frame_100),
        "rss_bytes_end": rss(&report.at_end),
        "rss_growth_frame_100_to_end": growth,
        "peak_rss_bytes": report.at_end.as_ref().and_then(|m| m.peak_rss_bytes),
        "at_frame_100": sample(&report.at_frame_100),
        "at_end": sample(&report.at_end),
        "errors": messages(&errors),
        "gpu_errors": messages(&report.gpu_errors),
        "log_errors": messages(&report.log_errors),
        "log_warnings": messages(&report.log_warnings),
        "log_counted": report.log_counted,
        "device_losses": report.device_losses.iter().map(|l| serde_json::json!({
            "frame": l.frame,
            "reason": l.reason,
        })).collect::<Vec<_>>(),
    })
}
