//! The interactive viewer of glossy: a winit window with a wgpu surface, the scene drawn by
//! glossy-renderer's [`Renderer`](glossy_renderer::Renderer), and an egui panel where every
//! reflection parameter is live.
//!
//! Each frame is rendered into an off-screen texture of the window's size in the format of
//! `glossy render` ([`glossy_renderer::OFFSCREEN_FORMAT`]), the panel is drawn on top, and the
//! texture is copied 1:1 onto the surface. Screenshots read that texture back, so they are
//! exactly what the window shows and, without the panel, exactly what `glossy render` writes
//! for the same camera and size.
//!
//! A [`Script`] makes the viewer render a number of frames, optionally resize its window on
//! the way (once, or every few frames through [`resize_cycle`] for soak runs), write a
//! screenshot and close: the mode the tests and demos use. [`run_reporting`] also hands back a
//! [`RunReport`]: resident memory and wgpu's allocator totals at frame 100 and at the end, the
//! GPU errors and log messages seen, and the device losses survived.
//!
//! A lost GPU device (driver reset, GPU removed; `ViewerConfig::simulate_device_loss_at` for
//! tests) is survived: the viewer opens a new device and rebuilds the surface, pipelines, scene
//! upload, panel renderer and frame state on the same window, goes on from the same camera and
//! settings, and says so in the panel.
//!
//! The crate knows no command line; [`ViewerConfig`] carries everything, including a loader
//! for files dropped on the window.

mod app;
// The blit and the camera live in the renderer, which the web app shares them from.
use glossy_renderer::blit;
pub use glossy_renderer::camera;
pub mod planes_overlay;
pub mod report;
mod screenshot;
mod ui;

pub use blit::BLIT_SHADER;
pub use report::{DeviceLoss, RunReport};
pub use ui::Display;

use glossy_renderer::{BackendChoice, RenderOptions};
use glossy_scene::lod::SceneLod;
use glossy_scene::{NamedView, Scene};
use std::path::{Path, PathBuf};

/// A scene with the reflection LOD chains its mirrored passes choose from, as `glossy render`
/// builds them for the same flags (`None` where none are built: `--reflection-lod off`).
pub struct ViewerScene {
    /// The scene.
    pub scene: Scene,
    /// Its chains.
    pub lod: Option<SceneLod>,
}

/// Loads the scene of a file dropped on the window, with its chains; the error is shown in
/// the panel.
pub type SceneLoader = Box<dyn FnMut(&Path) -> Result<ViewerScene, String>>;

/// A scripted run: frames, an optional resize, a screenshot, then exit.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// Frames to render and present (at least 1). With a resize, half of them come before
    /// it, the rest at the new size.
    pub frames: u32,
    /// PNG written from the last frame.
    pub screenshot: PathBuf,
    /// Window size in pixels to ask for after half of the frames.
    pub resize_to: Option<[u32; 2]>,
    /// Soak runs: after every this many counted frames, ask for the next size of
    /// [`resize_cycle`] of the initial size (the last frames keep the size they reached).
    /// Frames at a stale size while the window catches up are presented but not counted.
    pub resize_every: Option<u32>,
}

/// The window sizes a `resize_every` script cycles through, for an initial size of `base`:
/// fixed and deterministic, none larger than `base`, odd and even, square and thin, down to
/// 1x1, so that every size-dependent target (reflection buffer at a fraction of the frame,
/// blur, readback row padding) is rebuilt at the sizes most likely to break it. Consecutive
/// sizes differ, also from the last back to the first.
pub fn resize_cycle(base: [u32; 2]) -> Vec<[u32; 2]> {
    let [w, h] = [base[0].max(1), base[1].max(1)];
    // The odd number at or just below `v` (at least 1).
    let odd = |v: u32| {
        if v.is_multiple_of(2) {
            v.saturating_sub(1).max(1)
        } else {
            v
        }
    };
    let sizes = [
        [odd(w * 3 / 4), odd(h * 3 / 4)],
        [1, 1],
        [(w / 2).max(1), (h / 2).max(1)],
        [3.min(w), 5.min(h)],
        [w, 1],
        [1, h],
        [odd(w / 3), odd(h / 5)],
        [odd(w - w / 8), (h / 4).max(1)],
        [w, h],
    ];
    let mut cycle: Vec<[u32; 2]> = Vec::with_capacity(sizes.len());
    for size in sizes {
        // Tiny bases make some entries coincide; a resize to the current size never arrives.
        if cycle.last() != Some(&size) {
            cycle.push(size);
        }
    }
    if cycle.len() > 1 && cycle.first() == cycle.last() {
        cycle.pop();
    }
    cycle
}

/// The viewer's environment: decoded texels (prefiltered on each device the viewer opens),
/// their intensity and rotation, and the background.
#[derive(Clone, Debug)]
pub struct ViewerEnvironment {
    /// The equirectangular texels.
    pub texels: glossy_renderer::environment::EquirectTexels,
    /// Intensity and rotation.
    pub settings: glossy_renderer::EnvironmentSettings,
    /// What shows behind the scene.
    pub background: glossy_renderer::environment::Background,
}

/// Everything the viewer starts from.
pub struct ViewerConfig {
    /// The scene.
    pub scene: Scene,
    /// Its reflection LOD chains (`None`: none; the mirrored passes draw level 0), built by the
    /// caller as `glossy render` builds them, so that both choose the same levels. They are
    /// uploaded again with the scene after a device loss; a reflector edit in the panel keeps
    /// them where it leaves the meshes as they were and simplifies the edited scene afresh
    /// otherwise.
    pub lod: Option<SceneLod>,
    /// What the floors reflect where their mirrored scene is empty, and the background
    /// (`None`: nothing; docs/environment.md). Kept for every scene the viewer loads.
    pub environment: Option<ViewerEnvironment>,
    /// Its name in the title and panel.
    pub scene_name: String,
    /// The initial camera.
    pub view: NamedView,
    /// The initial render options (all of them editable in the panel).
    pub options: RenderOptions,
    /// Which backend to open.
    pub backend: BackendChoice,
    /// Initial size of the window's content in physical pixels.
    pub window_size: [u32; 2],
    /// Present with vsync.
    pub vsync: bool,
    /// Show the egui panel (toggled with H).
    pub show_ui: bool,
    /// A scripted run instead of an interactive one.
    pub script: Option<Script>,
    /// Loader for dropped files; `None` answers drops with a message.
    pub loader: Option<SceneLoader>,
    /// Folder that F12 screenshots go to.
    pub screenshot_dir: PathBuf,
    /// What the frame shows at the start (a stencil-mask `options.debug` also selects it).
    pub display: Display,
    /// Draw the attenuation planes as lines at the start (with the panel).
    pub show_planes: bool,
    /// Lose the device (`Device::destroy`) when this many frames have been presented, to test
    /// that the viewer survives it.
    pub simulate_device_loss_at: Option<u64>,
    /// A run report is wanted: a scripted run then goes on after a GPU error instead of
    /// stopping at the first, so that the report counts them all, and fails at its end.
    pub report: bool,
    /// How long a frame may take on the GPU. Past it a scripted run fails with
    /// [`glossy_renderer::RenderError::FrameTimeout`]; an interactive one shows the error
    /// (title and panel) and stops drawing until the device has finished the frame, keeping
    /// the window responsive.
    pub frame_timeout: std::time::Duration,
}

impl std::fmt::Debug for ViewerConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ViewerConfig")
            .field("scene_name", &self.scene_name)
            .field("lod", &self.lod.as_ref().map(SceneLod::depth))
            .field("view", &self.view)
            .field("options", &self.options)
            .field("backend", &self.backend)
            .field("window_size", &self.window_size)
            .field("vsync", &self.vsync)
            .field("show_ui", &self.show_ui)
            .field("script", &self.script)
            .field("loader", &self.loader.is_some())
            .field("screenshot_dir", &self.screenshot_dir)
            .field("display", &self.display)
            .field("show_planes", &self.show_planes)
            .field("simulate_device_loss_at", &self.simulate_device_loss_at)
            .field("report", &self.report)
            .finish_non_exhaustive()
    }
}

/// What a run of the viewer did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Frames presented.
    pub frames: u64,
    /// Adapter name.
    pub adapter: String,
    /// Backend name (`vulkan`, `gl`, ...).
    pub backend: String,
    /// Size of the scripted screenshot, when one was written.
    pub screenshot_size: Option<[u32; 2]>,
    /// Device losses survived, in order.
    pub device_losses: Vec<DeviceLoss>,
}

/// Everything that can stop the viewer.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No windowing system could be reached (no X server, no `DISPLAY`).
    #[error("cannot open a window: {0} (on a machine without a screen, run it under xvfb-run)")]
    NoDisplay(String),
    /// The window could not be created.
    #[error("cannot create the window: {0}")]
    Window(String),
    /// The adapter cannot present to the window's surface, or the surface failed.
    #[error("window surface: {0}")]
    Surface(String),
    /// The renderer failed (no adapter, scene does not fit, ...).
    #[error(transparent)]
    Render(#[from] glossy_renderer::RenderError),
    /// A screenshot could not be written.
    #[error("cannot write screenshot `{path}`: {reason}")]
    Screenshot {
        /// The PNG path.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A scripted run could not finish (window closed early, resize never applied, ...).
    #[error("scripted run: {0}")]
    Script(String),
    /// The event loop failed.
    #[error("event loop: {0}")]
    EventLoop(String),
    /// The device was lost and could not be replaced, or was lost again at once.
    #[error("{0}")]
    DeviceLost(String),
    /// A run with a report went on after GPU errors; it fails at its end.
    #[error("{count} GPU error(s) during the run; the first: {first}")]
    GpuErrors {
        /// How many.
        count: u64,
        /// The first one.
        first: String,
    },
}

/// Opens the window and runs until it is closed or the script is done.
pub fn run(config: ViewerConfig) -> Result<Outcome, ViewerError> {
    app::run(config).0
}

/// As [`run`], and what the run measured, whether it succeeded or not.
pub fn run_reporting(config: ViewerConfig) -> (Result<Outcome, ViewerError>, RunReport) {
    app::run(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resize_cycle_is_varied_and_never_repeats_a_size() {
        for base in [[320, 240], [256, 192], [1, 1], [2, 3], [7, 1], [4096, 17]] {
            let cycle = resize_cycle(base);
            assert!(!cycle.is_empty(), "{base:?}");
            for (i, size) in cycle.iter().enumerate() {
                let next = cycle[(i + 1) % cycle.len()];
                assert!(cycle.len() == 1 || *size != next, "{base:?}: {cycle:?}");
                assert!(size[0] >= 1 && size[1] >= 1, "{base:?}: {cycle:?}");
                assert!(
                    size[0] <= base[0] && size[1] <= base[1],
                    "{base:?}: {cycle:?}"
                );
            }
        }
        let cycle = resize_cycle([320, 240]);
        assert!(cycle.contains(&[1, 1]));
        assert!(cycle.contains(&[320, 240]));
        assert!(cycle
            .iter()
            .any(|s| s[0] % 2 == 1 && s[1] % 2 == 1 && s[0] > 100));
        assert!(cycle.iter().any(|s| s[0] == 1 && s[1] == 240));
        assert_eq!(cycle.len(), 9);
    }
}
