//! `glossy view`: the interactive viewer (glossy-viewer) with the scene, camera and material
//! flags of `glossy render`, and its scripted mode for tests and demos.

use crate::args::{parse_size, SceneArgs, Switch};
use crate::scene_args;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// `glossy view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Scene, camera and material (all of them can be changed in the window's panel).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Initial size of the window's content in pixels, `WxH`.
    #[arg(long, default_value = "1280x800", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Scripted mode: render this many frames, write --screenshot and exit.
    #[arg(long, value_parser = parse_frames, requires = "screenshot")]
    pub frames: Option<u32>,
    /// PNG the scripted mode writes from its last frame (with --frames); written only once
    /// the run has succeeded.
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Start without the panel (press H to show it; in scripted mode it stays hidden, so the
    /// screenshot is the image `glossy render` would write).
    #[arg(long)]
    pub no_ui: bool,
    /// Scripted mode: after half of --frames, resize the window to `WxH`; the remaining
    /// frames and the screenshot have that size.
    #[arg(long, value_parser = parse_size, requires = "frames")]
    pub resize_to: Option<[u32; 2]>,
    /// Wait for the display's refresh before presenting (also switchable in the panel).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub vsync: Switch,
    /// Folder that F12 screenshots are written to.
    #[arg(long, default_value = ".")]
    pub screenshot_dir: PathBuf,
    /// What the frame shows at the start (also switchable in the panel).
    #[arg(long, value_enum, default_value_t = ShowArg::Image)]
    pub show: ShowArg,
    /// Draw the attenuation planes as lines at the start (part of the panel's drawing, so not
    /// with --no-ui).
    #[arg(long)]
    pub plane_lines: bool,
}

/// What the viewer's frame shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ShowArg {
    /// The final image.
    Image,
    /// The floor's stencil mask, white on black (as --debug-view stencil-mask).
    StencilMask,
    /// The reflection buffer after the attenuation pass, before the blur, at its resolution.
    ReflectionBuffer,
    /// The reflection buffer after the blur.
    BlurredReflection,
}

fn parse_frames(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("frame count `{s}` is not a whole number"))?;
    if !(1..=1_000_000).contains(&n) {
        return Err(format!("frame count {n} is not in 1..=1000000"));
    }
    Ok(n)
}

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
    if !args.screenshot_dir.is_dir() {
        bail!(
            "screenshot folder `{}` does not exist",
            args.screenshot_dir.display()
        );
    }
    let options = scene_args::options(&args.scene);
    options.glossy.validate()?;
    let scene = scene_args::load_scene(&args.scene)?;
    let view = scene_args::view(&args.scene, &scene)?;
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
        scene_args::load_scene(&a).map_err(|e| format!("{e:#}"))
    });
    let script = match (args.frames, &args.screenshot) {
        (Some(frames), Some(screenshot)) => Some(glossy_viewer::Script {
            frames,
            screenshot: screenshot.clone(),
            resize_to: args.resize_to,
        }),
        _ => None,
    };
    let outcome = glossy_viewer::run(glossy_viewer::ViewerConfig {
        scene,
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
    })?;
    eprintln!(
        "adapter: {} ({}); {} frames",
        outcome.adapter, outcome.backend, outcome.frames
    );
    if let (Some(path), Some([w, h])) = (&args.screenshot, outcome.screenshot_size) {
        eprintln!("wrote {} ({w}x{h})", path.display());
    }
    Ok(())
}
