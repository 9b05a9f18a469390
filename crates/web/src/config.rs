//! The page's settings: what the URL query (`?view=paper&mode=glossy&size=640x512&frames=3`)
//! and the control panel set, parsed and checked here, without a browser, so the native tests
//! cover them. Every key is `key=value`; the panel sends the same pairs through
//! [`PageConfig::apply`], so the URL and the panel cannot disagree on a name or a range.
//!
//! The defaults are those of `glossy render` (the GGX model, its default roughness, the
//! paper's 64 tilted planes, alpha 5 degrees, eta 1.5, fade rate 30, reflection scale 1/4),
//! so a page without a query shows what `glossy render` writes.

use glossy_reflect::{Attenuation, GgxMaterial, ModelKind, PaperModel, Resolution};
use glossy_renderer::{Mode, RenderOptions};

/// Largest frame count of the test mode: enough for timing, small enough never to hang a test.
pub const MAX_FRAMES: u32 = 1000;

/// Largest canvas side the test mode accepts, in pixels (the renderer checks the adapter's own
/// limit too).
pub const MAX_SIDE_PX: u32 = 8192;

/// Errors in the query or in a panel setting.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The key is not one the page knows.
    #[error("unknown setting `{key}` (expected one of {})", KEYS.join(", "))]
    UnknownKey {
        /// The key as given.
        key: String,
    },
    /// The value does not parse or is out of range for its key.
    #[error("setting `{key}`: {reason}")]
    BadValue {
        /// The key.
        key: &'static str,
        /// What is wrong with the value.
        reason: String,
    },
    /// The settings parse but do not make a valid reflection (glossy-reflect's ranges).
    #[error(transparent)]
    Settings(#[from] glossy_reflect::ReflectError),
}

/// Which browser API to render with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendPref {
    /// WebGPU where the browser has it, else WebGL2.
    #[default]
    Auto,
    /// WebGPU only (an error where the browser lacks it).
    WebGpu,
    /// WebGL2 even where WebGPU exists (the fallback path, on purpose).
    WebGl2,
}

impl BackendPref {
    /// Every choice.
    pub const ALL: [BackendPref; 3] = [BackendPref::Auto, BackendPref::WebGpu, BackendPref::WebGl2];

    /// `auto`, `webgpu` or `webgl2`.
    pub fn name(self) -> &'static str {
        match self {
            BackendPref::Auto => "auto",
            BackendPref::WebGpu => "webgpu",
            BackendPref::WebGl2 => "webgl2",
        }
    }
}

/// The keys the page knows, in the order of the docs.
pub const KEYS: [&str; 11] = [
    "view",
    "mode",
    "model",
    "roughness",
    "planes",
    "alpha",
    "fade",
    "scale",
    "size",
    "frames",
    "lose",
];

/// The key that picks the backend; read once, when the page opens its device.
pub const BACKEND_KEY: &str = "backend";

/// Everything the query and the panel set.
#[derive(Clone, Debug, PartialEq)]
pub struct PageConfig {
    /// Named view of the scene (the cathedral's `paper`, `overview`, ...; a glTF file's own).
    pub view: String,
    /// Reflection mode.
    pub mode: Mode,
    /// The glossy reflection's model.
    pub model: ModelKind,
    /// The paper model's settings (also the peers' material).
    pub paper: PaperModel,
    /// The GGX model's floor material.
    pub ggx: GgxMaterial,
    /// Test mode: the canvas size in pixels (else the canvas fills the window).
    pub size_px: Option<[u32; 2]>,
    /// Test mode: render this many frames, then publish the last (else render continuously).
    pub frames: Option<u32>,
    /// Test mode: destroy the GPU device after this many frames (fewer than `frames`), so
    /// that the next frame recovers from the loss.
    pub lose_after: Option<u32>,
    /// Which browser API to render with.
    pub backend: BackendPref,
}

impl Default for PageConfig {
    fn default() -> Self {
        Self {
            view: "paper".into(),
            mode: Mode::Glossy,
            model: ModelKind::Ggx,
            paper: PaperModel::default(),
            ggx: GgxMaterial::default(),
            size_px: None,
            frames: None,
            lose_after: None,
            backend: BackendPref::Auto,
        }
    }
}

impl PageConfig {
    /// The settings of a URL query (`?a=b&c=d`, the `?` optional), on top of the defaults.
    pub fn from_query(query: &str) -> Result<Self, ConfigError> {
        let mut config = Self::default();
        for pair in query.trim_start_matches('?').split('&') {
            if pair.is_empty() {
                continue;
            }
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            config.apply(&percent_decode(key), &percent_decode(value))?;
        }
        if let Some(lose) = config.lose_after {
            // The loss must leave a frame to recover in.
            if config.frames.is_none_or(|frames| lose >= frames) {
                return Err(bad(
                    "lose",
                    format!("`{lose}` must be below `frames` (the test mode's frame count)"),
                ));
            }
        }
        Ok(config)
    }

    /// Sets `key` to `value`; on an error nothing changes.
    pub fn apply(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        let mut next = self.clone();
        next.set(key, value)?;
        next.paper.validate()?;
        next.ggx.validate()?;
        *self = next;
        Ok(())
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        match key {
            "view" => {
                if value.is_empty() {
                    return Err(bad("view", "is empty".into()));
                }
                self.view = value.to_owned();
            }
            "mode" => self.mode = value.parse().map_err(|e| bad("mode", e))?,
            "model" => {
                self.model = value.parse().map_err(|e| bad("model", format!("{e}")))?;
            }
            "roughness" => self.ggx.alpha = number("roughness", value)?,
            "planes" => {
                let count = value
                    .parse::<u32>()
                    .map_err(|_| bad("planes", format!("`{value}` is not a whole number")))?;
                self.paper.attenuation = match self.paper.attenuation {
                    Attenuation::Planes { orientation, .. } => {
                        Attenuation::Planes { count, orientation }
                    }
                    _ => Attenuation::Planes {
                        count,
                        orientation: glossy_reflect::PlaneOrientation::Tilted,
                    },
                };
            }
            "alpha" => self.paper.alpha_deg = number("alpha", value)?,
            "fade" => self.paper.fade_rate = number("fade", value)?,
            "scale" => {
                // As `glossy render --reflection-scale`: both models' resolution.
                let scale = number("scale", value)?;
                self.paper.resolution = Resolution::Scale(scale);
                self.ggx.resolution = Resolution::Scale(scale);
            }
            "size" => self.size_px = Some(parse_size(value)?),
            "frames" => {
                let frames = value
                    .parse::<u32>()
                    .ok()
                    .filter(|n| (1..=MAX_FRAMES).contains(n))
                    .ok_or_else(|| {
                        bad("frames", format!("`{value}` is not in 1..={MAX_FRAMES}"))
                    })?;
                self.frames = Some(frames);
            }
            "lose" => {
                let lose = value
                    .parse::<u32>()
                    .ok()
                    .filter(|n| (1..MAX_FRAMES).contains(n))
                    .ok_or_else(|| bad("lose", format!("`{value}` is not in 1..{MAX_FRAMES}")))?;
                self.lose_after = Some(lose);
            }
            BACKEND_KEY => {
                self.backend = BackendPref::ALL
                    .into_iter()
                    .find(|b| b.name() == value)
                    .ok_or_else(|| {
                        let names: Vec<_> = BackendPref::ALL.iter().map(|b| b.name()).collect();
                        bad(
                            BACKEND_KEY,
                            format!("`{value}` is not one of {}", names.join(", ")),
                        )
                    })?;
            }
            _ => {
                return Err(ConfigError::UnknownKey {
                    key: key.to_owned(),
                })
            }
        }
        Ok(())
    }

    /// Whether the page runs the test mode (a fixed frame count, the result published).
    pub fn test_mode(&self) -> bool {
        self.frames.is_some()
    }

    /// The renderer's options: `glossy render`'s for these settings.
    pub fn render_options(&self) -> RenderOptions {
        RenderOptions {
            mode: self.mode,
            model: self.model,
            paper: self.paper,
            ggx: self.ggx,
            ..RenderOptions::default()
        }
    }
}

fn bad(key: &'static str, reason: String) -> ConfigError {
    ConfigError::BadValue { key, reason }
}

fn number(key: &'static str, value: &str) -> Result<f32, ConfigError> {
    value
        .parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| bad(key, format!("`{value}` is not a finite number")))
}

/// `WxH` in pixels, each side in 1..=[`MAX_SIDE_PX`].
fn parse_size(value: &str) -> Result<[u32; 2], ConfigError> {
    let side = |s: &str| {
        s.parse::<u32>()
            .ok()
            .filter(|n| (1..=MAX_SIDE_PX).contains(n))
    };
    value
        .split_once('x')
        .and_then(|(w, h)| Some([side(w)?, side(h)?]))
        .ok_or_else(|| {
            bad(
                "size",
                format!("`{value}` is not WxH with sides in 1..={MAX_SIDE_PX}"),
            )
        })
}

/// Decodes `%XX` escapes and `+` (a query's space); malformed escapes stay as they are.
fn percent_decode(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' if i + 2 < bytes.len() => {
                let hex = std::str::from_utf8(&bytes[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok());
                match hex {
                    Some(b) => {
                        out.push(b);
                        i += 3;
                    }
                    None => {
                        out.push(b'%');
                        i += 1;
                    }
                }
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            b => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_glossy_renders() {
        let config = PageConfig::from_query("").unwrap();
        assert_eq!(config.view, "paper");
        assert_eq!(config.mode, Mode::Glossy);
        assert_eq!(config.model, ModelKind::Ggx);
        assert_eq!(config.ggx.alpha, glossy_reflect::DEFAULT_ALPHA);
        assert!(!config.test_mode());
        assert_eq!(config.backend, BackendPref::Auto);
    }

    #[test]
    fn the_issues_test_query_parses() {
        let config =
            PageConfig::from_query("?view=paper&mode=glossy&size=640x512&frames=3&backend=webgl2")
                .unwrap();
        assert_eq!(config.size_px, Some([640, 512]));
        assert_eq!(config.frames, Some(3));
        assert_eq!(config.backend, BackendPref::WebGl2);
        assert!(config.test_mode());
    }

    #[test]
    fn panel_settings_reach_the_render_options() {
        let mut config = PageConfig::default();
        config.apply("model", "paper").unwrap();
        config.apply("planes", "128").unwrap();
        config.apply("alpha", "2.5").unwrap();
        config.apply("scale", "0.5").unwrap();
        config.apply("mode", "kawase-depth").unwrap();
        let options = config.render_options();
        assert_eq!(options.mode, Mode::KawaseDepth);
        assert_eq!(options.model, ModelKind::Paper);
        assert!(matches!(
            options.paper.attenuation,
            Attenuation::Planes { count: 128, .. }
        ));
        assert_eq!(options.paper.alpha_deg, 2.5);
        assert_eq!(options.paper.resolution, Resolution::Scale(0.5));
        assert_eq!(options.ggx.resolution, Resolution::Scale(0.5));
    }

    #[test]
    fn bad_values_are_errors_and_change_nothing() {
        let mut config = PageConfig::default();
        let before = config.clone();
        for (key, value) in [
            ("roughness", "2"),
            ("roughness", "NaN"),
            ("planes", "0"),
            ("planes", "many"),
            ("scale", "0"),
            ("size", "640"),
            ("size", "0x10"),
            ("frames", "0"),
            ("lose", "0"),
            ("lose", "soon"),
            ("mode", "shiny"),
            ("model", "phong"),
            ("backend", "vulkan"),
            ("view", ""),
        ] {
            let error = config.apply(key, value).unwrap_err();
            assert!(!error.to_string().is_empty(), "{key}={value}");
            assert_eq!(config, before, "{key}={value} changed the settings");
        }
        assert!(matches!(
            PageConfig::from_query("colour=red"),
            Err(ConfigError::UnknownKey { .. })
        ));
    }

    #[test]
    fn a_device_loss_needs_a_frame_after_it() {
        let config = PageConfig::from_query("frames=3&lose=1").unwrap();
        assert_eq!(config.lose_after, Some(1));
        for query in ["frames=3&lose=3", "lose=1", "lose=2&frames=2"] {
            let error = PageConfig::from_query(query).unwrap_err();
            assert!(error.to_string().contains("lose"), "{query}: {error}");
        }
    }

    #[test]
    fn query_escapes_are_decoded() {
        let config = PageConfig::from_query("view=gltf%3A0&mode=mirror+").unwrap_err();
        // `mirror ` (with the decoded space) is no mode: the error names it as given.
        assert!(config.to_string().contains("mirror "), "{config}");
        let config = PageConfig::from_query("view=gltf%3A0").unwrap();
        assert_eq!(config.view, "gltf:0");
        assert_eq!(percent_decode("100%"), "100%");
        assert_eq!(percent_decode("%zz"), "%zz");
    }
}
