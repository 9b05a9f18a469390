//! `glossy paper-figures`: the paper's image figures 10 to 15 re-rendered with one scene, one GPU
//! and one renderer, each written atomically as PNG (and optionally a reduced copy for docs).
//!
//! | file | paper | what |
//! |---|---|---|
//! | `fig10-no-reflection.png` | 10 | no reflection, floor texture off |
//! | `fig11-perfect-mirror.png` | 11 | perfect full-resolution mirror, floor texture off |
//! | `fig12-textured-floor.png` | 12 | glossy (tilted planes, Fresnel) over the floor texture |
//! | `fig13-parallel-planes.png` | 13 | glossy, planes parallel to the floor, no Fresnel, texture off |
//! | `fig14-tilted-planes.png` | 14 | glossy, tilted planes with Fresnel, floor texture off |
//! | `fig15-another-view.png` | 15 | glossy over the floor texture from the `overview` view |
//!
//! The paper omits the floor texture in 10, 11, 13 and 14 "for better visibility". Every other
//! flag (`--planes`, `--alpha-deg`, `--fade-rate`, `--detail`, `--shading`, `--backend`, ...)
//! applies to all figures as given.

use crate::args::PaperFiguresArgs;
use crate::render::PendingFile;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glossy_reflect::{Attenuation, ModelKind, PaperModel, PlaneOrientation};
use glossy_renderer::{
    camera_for_view, render_to_image, Gpu, Mode, RenderError, RenderOptions, Renderer,
};
use indicatif::{ProgressBar, ProgressStyle};

/// One figure: file stem, caption, and how it differs from the base options.
pub struct PaperFigure {
    /// File name without `.png`.
    pub stem: &'static str,
    /// The paper's caption, shortened.
    pub caption: &'static str,
    /// Named view to render from; `None`: the one given by `--view` or `--eye/--target`.
    pub view: Option<&'static str>,
    /// Reflection mode.
    pub mode: Mode,
    /// Planes' orientation (glossy only).
    pub orientation: PlaneOrientation,
    /// Fresnel term in the attenuation (glossy only).
    pub fresnel: bool,
    /// Floor texture shown.
    pub floor_texture: bool,
}

/// Figures 10 to 15 in the paper's order of discussion.
pub const FIGURES: [PaperFigure; 6] = [
    PaperFigure {
        stem: "fig10-no-reflection",
        caption: "Fig. 10: the test scene without reflections",
        view: None,
        mode: Mode::None,
        orientation: PlaneOrientation::Tilted,
        fresnel: true,
        floor_texture: false,
    },
    PaperFigure {
        stem: "fig11-perfect-mirror",
        caption: "Fig. 11: perfect reflections",
        view: None,
        mode: Mode::Mirror,
        orientation: PlaneOrientation::Tilted,
        fresnel: true,
        floor_texture: false,
    },
    PaperFigure {
        stem: "fig12-textured-floor",
        caption: "Fig. 12: a textured floor masks approximations in the glossy reflection",
        view: None,
        mode: Mode::Glossy,
        orientation: PlaneOrientation::Tilted,
        fresnel: true,
        floor_texture: true,
    },
    PaperFigure {
        stem: "fig13-parallel-planes",
        caption: "Fig. 13: attenuation planes parallel to the floor, no Fresnel term",
        view: None,
        mode: Mode::Glossy,
        orientation: PlaneOrientation::Parallel,
        fresnel: false,
        floor_texture: false,
    },
    PaperFigure {
        stem: "fig14-tilted-planes",
        caption: "Fig. 14: tilted attenuation planes (Fresnel and blur fade)",
        view: None,
        mode: Mode::Glossy,
        orientation: PlaneOrientation::Tilted,
        fresnel: true,
        floor_texture: false,
    },
    PaperFigure {
        stem: "fig15-another-view",
        caption: "Fig. 15: another view of the scene",
        view: Some("overview"),
        mode: Mode::Glossy,
        orientation: PlaneOrientation::Tilted,
        fresnel: true,
        floor_texture: true,
    },
];

impl PaperFigure {
    /// The base options with this figure's mode, planes and floor.
    pub fn options(&self, base: &RenderOptions) -> RenderOptions {
        let mut o = *base;
        o.mode = self.mode;
        // The paper's figures show the paper's model, whatever the default model is.
        o.model = ModelKind::Paper;
        o.floor_texture = self.floor_texture;
        o.paper.fresnel = self.fresnel;
        // Planes are the paper's technique; keep --planes, force the figure's orientation.
        let count = match (base.paper.attenuation, PaperModel::default().attenuation) {
            (Attenuation::Planes { count, .. }, _) | (_, Attenuation::Planes { count, .. }) => {
                count
            }
            _ => 64,
        };
        o.paper.attenuation = Attenuation::Planes {
            count,
            orientation: self.orientation,
        };
        o
    }
}

/// Runs `glossy paper-figures`.
pub fn run(args: &PaperFiguresArgs) -> Result<()> {
    let base = scene_args::options(&args.scene);
    base.validate()?;
    let mut scene = scene_args::load_scene(&args.scene)?;
    let views = FIGURES
        .iter()
        .map(|f| match f.view {
            Some(name) => scene
                .view(name)
                .cloned()
                .with_context(|| format!("{}: the scene has no `{name}` view", f.stem)),
            None => scene_args::view(&args.scene, &scene),
        })
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create `{}`", args.out_dir.display()))?;
    if let Some(dir) = &args.thumb_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create `{}`", dir.display()))?;
    }
    // Every destination is claimed before any GPU work, so an unwritable one fails at once.
    let mut pending = Vec::new();
    for f in &FIGURES {
        let full = PendingFile::create(&args.out_dir.join(format!("{}.png", f.stem)))?;
        let thumb = args
            .thumb_dir
            .as_ref()
            .map(|d| PendingFile::create(&d.join(format!("{}.png", f.stem))))
            .transpose()?;
        pending.push((full, thumb));
    }

    let gpu = Gpu::new(scene_args::backend(&args.scene))?;
    eprintln!(
        "adapter: {} ({}, {})",
        gpu.info.name,
        gpu.backend_name(),
        gpu.info.driver_info
    );
    let max = gpu.max_texture_side();
    let [width, height] = args.size;
    if width > max || height > max {
        bail!("size {width}x{height} is above this adapter's limit of {max} pixels per side");
    }
    scene_args::fit_to_adapter(&mut scene, &gpu.device.limits())?;
    let mut renderer = Renderer::new(
        &gpu.device,
        glossy_renderer::OFFSCREEN_FORMAT,
        base.clip_method,
    )?;
    // The chains `glossy render` builds for the same flags: the figures' glossy reflections
    // choose their levels as its images do (`--reflection-lod off` draws the full scene).
    let lod = scene_args::build_lod(&scene, &args.scene, args.scene.detail)?;
    let gpu_scene = scene_args::upload_geometry(&gpu, &renderer, &scene, lod.as_ref())?;

    let bar = ProgressBar::new(FIGURES.len() as u64).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut done = Vec::new();
    for ((figure, view), (full, thumb)) in FIGURES.iter().zip(&views).zip(pending) {
        bar.set_message(figure.stem);
        let options = figure.options(&base);
        let camera = camera_for_view(view, args.size);
        let rendered = render_to_image(
            &gpu,
            &mut renderer,
            &gpu_scene,
            &camera,
            args.size,
            &options,
        );
        let (image, _) = match rendered {
            Ok(rendered) => rendered,
            Err(error) => {
                if matches!(error, RenderError::FrameTimeout { .. }) {
                    // The device still runs the frame: dropping anything of it would wait
                    // (Gpu::abandon).
                    std::mem::forget((renderer, gpu_scene));
                    gpu.abandon();
                }
                return Err(anyhow::Error::new(error).context(format!("rendering {}", figure.stem)));
            }
        };
        image
            .save_with_format(full.path(), image::ImageFormat::Png)
            .with_context(|| format!("cannot write {}.png", figure.stem))?;
        if let Some(thumb) = &thumb {
            let [tw, th] = args.thumb_size;
            let small =
                image::imageops::resize(&image, tw, th, image::imageops::FilterType::Lanczos3);
            small
                .save_with_format(thumb.path(), image::ImageFormat::Png)
                .with_context(|| format!("cannot write the reduced {}.png", figure.stem))?;
        }
        done.push((full, thumb));
        bar.inc(1);
    }
    bar.finish_and_clear();
    // All rendered: move every file into place.
    eprintln!("wrote {} images at {width}x{height}:", FIGURES.len());
    for (figure, (full, thumb)) in FIGURES.iter().zip(done) {
        eprintln!("  {}  {}", full.target().display(), figure.caption);
        full.commit()?;
        if let Some(thumb) = thumb {
            thumb.commit()?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_follow_the_paper() {
        let base = RenderOptions::default();
        let by = |stem: &str| FIGURES.iter().find(|f| f.stem.starts_with(stem)).unwrap();
        assert_eq!(by("fig10").options(&base).mode, Mode::None);
        assert_eq!(by("fig11").options(&base).mode, Mode::Mirror);
        let f13 = by("fig13").options(&base);
        assert!(!f13.paper.fresnel && !f13.floor_texture);
        assert!(matches!(
            f13.paper.attenuation,
            Attenuation::Planes {
                orientation: PlaneOrientation::Parallel,
                ..
            }
        ));
        let f14 = by("fig14").options(&base);
        assert!(f14.paper.fresnel && !f14.floor_texture);
        assert!(by("fig12").options(&base).floor_texture);
        assert_eq!(by("fig15").view, Some("overview"));
    }
}
