//! `glossy render`: one frame, headless, to a PNG written atomically.

use crate::args::RenderArgs;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glossy_reflect::{Attenuation, ClipMethod, ModelKind};
use glossy_renderer::{camera_for_view, render_to_image, Gpu, RenderError, Renderer};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A file that becomes `target` only when [`commit`](Self::commit)ted; dropped, it vanishes,
/// so a failed render never leaves a half-written image behind.
pub struct PendingFile {
    temp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl PendingFile {
    /// Creates the temporary file next to `target` now, so an unwritable destination fails
    /// before any work is done.
    pub fn create(target: &Path) -> Result<Self> {
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            bail!(
                "cannot write `{}`: folder `{}` does not exist",
                target.display(),
                dir.display()
            );
        }
        let name = target
            .file_name()
            .with_context(|| format!("`{}` is not a file name", target.display()))?;
        let temp = dir.join(format!(
            ".{}.{}.partial",
            name.to_string_lossy(),
            std::process::id()
        ));
        std::fs::File::create(&temp)
            .with_context(|| format!("cannot write `{}`", target.display()))?;
        Ok(Self {
            temp,
            target: target.to_path_buf(),
            committed: false,
        })
    }

    /// Where to write the content.
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The file it will become.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Moves the finished file into place.
    pub fn commit(mut self) -> Result<()> {
        std::fs::rename(&self.temp, &self.target)
            .with_context(|| format!("cannot write `{}`", self.target.display()))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Runs `glossy render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    let is_png = args
        .out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        bail!("output `{}` must be a .png file", args.out.display());
    }
    let options = scene_args::options(&args.scene);
    options.validate()?;
    let mut scene = scene_args::load_scene(&args.scene)?;
    let view = scene_args::view(&args.scene, &scene)?;
    let options = scene_args::with_floor_pbr(options, &args.scene, &scene);
    options.validate()?;
    let image_file = PendingFile::create(&args.out)?;
    let stats_file = args.stats.as_deref().map(PendingFile::create).transpose()?;

    let mut gpu = Gpu::new(scene_args::backend(&args.scene))?;
    gpu.set_frame_timeout(args.frame_timeout)?;
    eprintln!(
        "adapter: {} ({}, {})",
        gpu.info.name,
        gpu.backend_name(),
        gpu.info.driver_info
    );
    scene_args::fit_to_adapter(&mut scene, &gpu.device.limits())?;
    let max = gpu.max_texture_side();
    let [width, height] = args.size;
    if width > max || height > max {
        bail!("size {width}x{height} is above this adapter's limit of {max} pixels per side");
    }
    let start = Instant::now();
    let mut renderer = Renderer::new(
        &gpu.device,
        glossy_renderer::OFFSCREEN_FORMAT,
        options.clip_method,
    )?;
    let lod = scene_args::build_lod(&scene, &args.scene, args.scene.detail)?;
    scene_args::note_lod(lod.as_ref());
    let gpu_scene = scene_args::upload(&gpu, &renderer, &scene, &args.scene, lod.as_ref())?;
    let setup_ms = start.elapsed().as_secs_f64() * 1e3;
    let camera = camera_for_view(&view, args.size);
    if scene_args::simulate_device_loss() {
        // After the uploads, so the loss strikes a device with everything on it.
        gpu.simulate_loss();
    }
    let start = Instant::now();
    let rendered = render_to_image(
        &gpu,
        &mut renderer,
        &gpu_scene,
        &camera,
        args.size,
        &options,
    );
    let (image, report) = match rendered {
        Ok(rendered) => rendered,
        Err(error) => {
            if matches!(error, RenderError::FrameTimeout { .. }) {
                // The device still runs the frame: dropping anything of it would wait.
                std::mem::forget((renderer, gpu_scene));
                gpu.abandon();
            }
            return Err(anyhow::Error::new(error).context(format!("view `{}`", view.name)));
        }
    };
    let frame_ms = start.elapsed().as_secs_f64() * 1e3;
    image
        .save_with_format(image_file.path(), image::ImageFormat::Png)
        .with_context(|| format!("cannot write `{}`", args.out.display()))?;

    if let Some(stats_file) = stats_file {
        let reflection = report.reflection.unwrap_or_default();
        let glossy = options.mode == glossy_renderer::Mode::Glossy;
        let paper = glossy && options.model == ModelKind::Paper;
        let planes = match options.paper.attenuation {
            Attenuation::Planes { count, .. } if paper => count,
            _ => 0,
        };
        let attenuation = match options.paper.attenuation {
            Attenuation::Off => "off",
            Attenuation::Planes { .. } => "planes",
            Attenuation::Analytic => "analytic",
        };
        let stats = serde_json::json!({
            "adapter": gpu.info.name,
            "backend": gpu.backend_name(),
            "driver": gpu.info.driver_info,
            "width": width,
            "height": height,
            "scene": args.scene.scene,
            "view": {
                "name": view.name,
                "eye": view.eye.to_array(),
                "target": view.target.to_array(),
                "fov_y_deg": view.fov_y_deg,
            },
            "mode": options.mode.name(),
            "model": if glossy { Some(options.model.name()) } else { None },
            "roughness": if glossy && !paper { Some(options.ggx.alpha) } else { None },
            "metallic": if glossy && !paper { Some(options.ggx.metallic) } else { None },
            "attenuation": if paper { attenuation } else { "off" },
            "planes": planes,
            "alpha_deg": options.paper.alpha_deg,
            "ior": options.paper.ior,
            "fade_rate": options.paper.fade_rate,
            "reflection_size": reflection.reflection_size,
            "triangles_scene": report.triangles_scene,
            "triangles_drawn": report.triangles_drawn,
            "triangles_reflector_passes": reflection.triangles,
            "culling": culling_json(options.culling, &report),
            "clip_method": match report.clip_method {
                ClipMethod::ClipDistance => "clip-distances",
                ClipMethod::ObliqueNearPlane => "oblique-near-plane",
            },
            "plane_fit_ms": reflection.plane_fit_ms,
            "setup_ms": setup_ms,
            "frame_ms": frame_ms,
        });
        let text = serde_json::to_string_pretty(&stats)?;
        std::fs::write(stats_file.path(), text + "\n")
            .with_context(|| format!("cannot write `{}`", stats_file.target.display()))?;
        stats_file.commit()?;
    }
    image_file.commit()?;
    eprintln!(
        "wrote {} ({width}x{height}, mode {}, {} triangles drawn)",
        args.out.display(),
        options.mode.name(),
        report.triangles_drawn
    );
    Ok(())
}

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
