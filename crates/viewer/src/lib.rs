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
//! the way, write a screenshot and close: the mode the tests and demos use.
//!
//! The crate knows no command line; [`ViewerConfig`] carries everything, including a loader
//! for files dropped on the window.

mod app;
mod blit;
pub mod camera;
pub mod planes_overlay;
mod screenshot;
mod ui;

pub use blit::BLIT_SHADER;
pub use ui::Display;

use glossy_renderer::{BackendChoice, RenderOptions};
use glossy_scene::{NamedView, Scene};
use std::path::{Path, PathBuf};

/// Loads the scene of a file dropped on the window; the error is shown in the panel.
pub type SceneLoader = Box<dyn FnMut(&Path) -> Result<Scene, String>>;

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
}

/// Everything the viewer starts from.
pub struct ViewerConfig {
    /// The scene.
    pub scene: Scene,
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
}

impl std::fmt::Debug for ViewerConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ViewerConfig")
            .field("scene_name", &self.scene_name)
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
}

/// Opens the window and runs until it is closed or the script is done.
pub fn run(config: ViewerConfig) -> Result<Outcome, ViewerError> {
    app::run(config)
}
