//! Command-line surface of `glossy`: subcommands and the flags they share, each value parsed
//! and range-checked here so a bad input fails with one clear line before any GPU work.

use clap::{Args, Parser, Subcommand, ValueEnum};
use glam::Vec3;
use glossy_renderer::Mode;

/// Real-time glossy reflections on planar surfaces (Fuhrmann, Tobler, Maierhofer 2004) on wgpu.
#[derive(Debug, Parser)]
#[command(name = "glossy", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render one frame headless to a PNG (and optionally its statistics to JSON).
    ///
    /// Example, the paper's figure 14 at a quarter of its size:
    ///   glossy render --view paper --size 320x256 --floor-texture off --out fig14.png
    Render(RenderArgs),
    /// Plot the paper's figures 5 (blur radius) and 6 (Fresnel), a figure-7 diagram of the fitted
    /// attenuation planes for a view, and the plane-fit error against the plane count, as PNG + CSV.
    ///
    /// Example: glossy figures --out-dir figures --view paper --planes 32
    ///
    /// With --readme, every README picture from today's defaults instead:
    ///   glossy figures --readme --out-dir docs/images
    Figures(FiguresArgs),
    /// Re-render the paper's image figures 10 to 15 (no reflection, mirror, textured floor,
    /// parallel planes without Fresnel, tilted planes, another view) as PNGs, with a progress bar.
    ///
    /// Example: glossy paper-figures --out-dir paper --thumb-dir docs/images/paper
    PaperFigures(PaperFiguresArgs),
    /// Write the scene as it would be rendered (meshes as PLY with UVs, textures as PNG, camera,
    /// floor plane and material as JSON) for other renderers; see docs/export-format.md.
    ///
    /// Example: glossy export --view paper --size 320x256 --out-dir paper-export
    Export(ExportArgs),
    /// Time every reflection mode along the same camera path: the paper's figure 9 on this
    /// adapter, with per-pass GPU times and the peers' techniques side by side.
    ///
    /// Examples:
    ///   glossy bench --frames 50 --markdown fig9.md --json fig9.json
    ///   glossy bench --sweep triangles --frames 10 --csv tri.csv --plot tri.png
    Bench(BenchArgs),
    /// Open an interactive viewer window: orbit, fly, and change every parameter live.
    ///
    /// Scripted (for tests and demos): render N frames, write a screenshot, exit:
    ///   glossy view --size 256x192 --frames 3 --screenshot view.png --no-ui
    View(ViewArgs),
}

/// On or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl Switch {
    /// `true` for `on`.
    pub fn on(self) -> bool {
        self == Switch::On
    }
}

/// Reflection mode: the renderer's [`Mode`] by its name ([`Mode::name`]), so that the list of
/// modes and their names have one source; only the help texts are the command line's own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModeArg(pub Mode);

impl ModeArg {
    /// Every mode, in [`Mode::ALL`]'s order.
    const ALL: [ModeArg; Mode::ALL.len()] = {
        let mut all = [ModeArg(Mode::None); Mode::ALL.len()];
        let mut i = 0;
        while i < all.len() {
            all[i] = ModeArg(Mode::ALL[i]);
            i += 1;
        }
        all
    };

    /// What `--help` says of the mode.
    fn help(self) -> &'static str {
        match self.0 {
            Mode::None => "No reflection (paper figure 10)",
            Mode::Mirror => "Perfect full-resolution mirror (figure 11; the paper's baseline)",
            Mode::Glossy => {
                "Glossy reflection in the model of `--model` (GGX, or the paper's figure 14)"
            }
            Mode::MirrorFresnel => {
                "Baseline: a sharp full-resolution mirror times the exact Fresnel factor of each \
                 pixel's view ray (what a GGX floor tends to as its roughness goes to 0)"
            }
            Mode::GaussFullres => {
                "Peer: full-resolution mirror and a separable Gaussian sized to the glossiness \
                 (Babylon.js MirrorTexture blurKernel; docs/peers.md)"
            }
            Mode::KawaseDepth => {
                "Peer: half-resolution mirror, five Kawase passes and a depth-driven \
                 sharp/blurred mix (@react-three/drei MeshReflectorMaterial; docs/peers.md)"
            }
            Mode::Accum16 => {
                "Peer: 16 mirrors about jittered planes, accumulated (Diefenbach 1996; \
                 docs/peers.md)"
            }
        }
    }
}

impl ValueEnum for ModeArg {
    fn value_variants<'a>() -> &'a [Self] {
        &Self::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.0.name()).help(self.help()))
    }
}

/// How the glossy reflection fades.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AttenuationArg {
    /// Semi-transparent attenuation planes fitted to A(d, h) (the paper).
    Planes,
    /// A(d, h) evaluated exactly per pixel.
    Analytic,
    /// No fading (glossy blur only).
    Off,
}

/// Orientation of the attenuation planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OrientationArg {
    /// Tilted with the view direction (figure 14).
    Tilted,
    /// Parallel to the floor (figure 13; pair with --fresnel off).
    Parallel,
}

/// Shading of the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ShadingArg {
    /// Lambert lighting.
    Lit,
    /// Texture colour only (for comparisons with a path tracer's emitting surfaces).
    Unlit,
}

/// Graphics backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// The first of Vulkan, Metal, DX12 and GL that this platform has and offers an adapter.
    Auto,
    /// Vulkan only.
    Vulkan,
    /// Metal only (macOS).
    Metal,
    /// Direct3D 12 only (Windows).
    Dx12,
    /// OpenGL only.
    Gl,
}

/// How the mirrored pass removes geometry below the floor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClipArg {
    /// Clip distances where the adapter has them, else the oblique near plane.
    Auto,
    /// Lengyel's oblique near plane, even where clip distances exist.
    Oblique,
}

/// Debug views.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DebugViewArg {
    /// The final image.
    Off,
    /// The floor's stencil mask, white on black.
    StencilMask,
    /// The GGX model's lobe footprint per floor pixel: red = along-streak width, green =
    /// across, blue = their ratio (16 reflection texels, or a ratio of 16, is full intensity).
    Footprint,
}

/// The reflection model of `--mode glossy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Physically based: one GGX roughness (`--roughness`, `--ior`, `--metallic`), the lobe's
    /// energy per pixel and a depth-gated anisotropic filter (docs/ggx.md).
    Ggx,
    /// Fuhrmann, Tobler, Maierhofer 2004: attenuation planes, `--alpha-deg`, `--fade-rate`,
    /// a 4x4 blur (docs/model.md).
    Paper,
}

/// Scene, camera and material flags shared by the commands that render.
#[derive(Clone, Debug, Args)]
pub struct SceneArgs {
    /// Scene: `cathedral` (the paper's procedural hall) or a path to a glTF 2.0 file (`.gltf`
    /// with separate or embedded buffers, or `.glb`).
    #[arg(long, default_value = "cathedral")]
    pub scene: String,
    /// glTF files: which of the file's scenes to load, by index (default: the file's default
    /// scene, else scene 0).
    #[arg(long)]
    pub gltf_scene: Option<usize>,
    /// A reflector's plane; repeat for several (a floor, a wall mirror, a table top). `auto`:
    /// the scene's floor (the cathedral's own; a glTF file's largest upward-facing flat region
    /// at the bottom, or where it has none a ground plane touching the bottom of its bounds),
    /// and with --max-reflectors N its next largest flat regions up to N reflectors; `y=H`:
    /// the horizontal plane at height H metres; `a,b,c,d`: the plane ax + by + cz + d = 0,
    /// reflecting on the side (a, b, c) points to. Scene triangles lying in the plane become
    /// the reflector, else a square is added in it.
    #[arg(long = "plane", default_value = "auto", value_parser = parse_plane, allow_hyphen_values = true)]
    pub reflector_planes: Vec<glossy_scene::floor::PlaneChoice>,
    /// At most N reflectors (1 to 16): `--plane auto` fills the scene up to N with its largest
    /// flat regions (without this flag, the floor alone), and each frame draws the N largest on
    /// screen (without it, up to 8); the others show as plain surfaces.
    #[arg(long, value_parser = parse_max_reflectors)]
    pub max_reflectors: Option<u32>,
    /// glTF files: sRGB colour `r,g,b` (each in [0, 1]) of a ground plane that --plane adds.
    #[arg(long, default_value = "0.12,0.12,0.13", value_parser = parse_color)]
    pub floor_color: [f32; 3],
    /// glTF files: let buffer and image URIs name files outside the file's folder and its
    /// subfolders (absolute paths, `..`, symlinks leading out). Only for trusted files.
    #[arg(long)]
    pub allow_outside_uris: bool,
    /// Levels of detail in the glossy reflections' mirrored passes, whose blur and lower
    /// resolution hide coarser geometry (only the glossy modes; mode mirror and the peers draw
    /// the full scene; the main image never changes). `auto` (the default) builds a chain of
    /// simplified levels for every mesh at load (the cathedral: its own coarser details; a
    /// progress bar from 100,000 triangles) and draws each object, in each mirrored pass, at the
    /// coarsest level whose error stays within half a texel of the reflection buffer plus the
    /// blur the reflection already has. `off` builds nothing and draws the full scene (the
    /// images of before issue 24, byte for byte). A number D (cathedral only, below --detail)
    /// draws the cathedral at detail D in every mirrored pass. `glossy render`, `view`, `bench`
    /// and `paper-figures` build and choose the same way (docs/benchmarks.md, "Reflection LOD").
    #[arg(long, default_value = "auto", value_parser = parse_reflection_lod)]
    pub reflection_lod: ReflectionLodArg,
    /// What the floor reflects where the mirrored scene holds nothing, and what shows behind
    /// the scene: an equirectangular linear HDR file (Radiance `.hdr` or OpenEXR `.exr`; +Y up
    /// in the top row, -Z at the left edge, +Z in the centre column), `studio` (built in), `color:r,g,b`
    /// (a constant linear radiance) or `none`. Default: `studio` for glTF files, `none` for the
    /// cathedral (a closed hall). GGX model only (docs/environment.md).
    #[arg(long, value_parser = parse_environment)]
    pub environment: Option<glossy_renderer::environment::EnvironmentSource>,
    /// Linear factor on the environment's radiance (>= 0).
    #[arg(long, default_value_t = 1.0, value_parser = parse_intensity)]
    pub environment_intensity: f32,
    /// Rotation of the environment about +Y in degrees (right-handed: positive turns the map's -Z
    /// edge towards -X, as Mitsuba's `rotate([0, 1, 0], D)`).
    #[arg(long, default_value_t = 0.0, value_parser = parse_rotation, allow_hyphen_values = true)]
    pub environment_rotation_deg: f32,
    /// Behind the scene, with an environment: `environment` (sharp), `blurred` (the map at
    /// GGX alpha 0.25) or `color:r,g,b` (linear). Default: `environment`. Without an
    /// environment the background is the renderer's plain colour.
    #[arg(long, value_parser = parse_background)]
    pub background: Option<glossy_renderer::environment::Background>,
    /// Tessellation of the cathedral: 1 is the paper's 40,250 triangles, roughly proportional.
    #[arg(long, default_value_t = 1.0, value_parser = parse_detail)]
    pub detail: f32,
    /// Named view of the scene (cathedral: paper, overview, ...; glTF files: `gltf:N` for the
    /// file's camera N, `default` framing the scene from eye height, which is also what the
    /// default `paper` means there unless the file has cameras: then it is its first camera).
    /// Ignored with --eye/--target.
    #[arg(long, default_value = "paper")]
    pub view: String,
    /// Eye position in metres, `x,y,z` (with --target instead of --view).
    #[arg(long, value_parser = parse_vec3, requires = "target", allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// Point looked at in metres, `x,y,z` (with --eye).
    #[arg(long, value_parser = parse_vec3, requires = "eye", allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// Vertical field of view in degrees with --eye/--target (default: the named view's).
    #[arg(long, value_parser = parse_fov)]
    pub fov_deg: Option<f32>,
    /// Reflection mode.
    #[arg(long, value_enum, default_value_t = ModeArg(Mode::Glossy))]
    pub mode: ModeArg,
    /// Reflection model of `--mode glossy`: `ggx` (physically based, one roughness) or
    /// `paper` (the 2004 method; the flags from --attenuation to --blur configure it).
    #[arg(long, value_enum, default_value_t = ModelArg::Ggx)]
    pub model: ModelArg,
    /// GGX roughness alpha of the floor in [0, 1] (ggx model): glTF's perceptual roughness
    /// squared (perceptual 0.22 gives 0.05); 0 is a sharp Fresnel mirror. Default: where the
    /// floor is a glTF file's own triangles, their material's roughnessFactor squared; else
    /// 0.05 (polished stone).
    #[arg(long, value_parser = parse_unit_roughness, allow_hyphen_values = true)]
    pub roughness: Option<f32>,
    /// glTF metallic factor of the floor in [0, 1] (ggx model): 1 reflects like a white metal
    /// (the lobe's masking loss only), 0 like a dielectric of --ior. Default: where the floor
    /// is a glTF file's own triangles, their material's metallicFactor (its baseColorFactor
    /// the metal's colour); else 0.
    #[arg(long, value_parser = parse_unit_metallic, allow_hyphen_values = true)]
    pub metallic: Option<f32>,
    /// Fading of the glossy reflection (paper model).
    #[arg(long, value_enum, default_value_t = AttenuationArg::Planes)]
    pub attenuation: AttenuationArg,
    /// Number of attenuation planes, 1 to 1024 (the paper: 64 or 128).
    #[arg(long, default_value_t = 64, value_parser = parse_planes)]
    pub planes: u32,
    /// Orientation of the attenuation planes.
    #[arg(long, value_enum, default_value_t = OrientationArg::Tilted)]
    pub orientation: OrientationArg,
    /// Maximal microfacet deviation alpha in degrees, [0, 45) (paper text: 5; figure 5: 0.5).
    #[arg(long, default_value_t = 5.0, value_parser = parse_alpha, allow_hyphen_values = true)]
    pub alpha_deg: f32,
    /// Index of refraction eta of the floor's coating, > 1.
    #[arg(long, default_value_t = 1.5, value_parser = parse_ior, allow_hyphen_values = true)]
    pub ior: f32,
    /// Blur fade rate k in exp(-k r/d), >= 0 (0: fade by Fresnel only).
    #[arg(long, default_value_t = 30.0, value_parser = parse_fade_rate, allow_hyphen_values = true)]
    pub fade_rate: f32,
    /// Include the Fresnel factor in the attenuation.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub fresnel: Switch,
    /// Run the 4x4 blur.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub blur: Switch,
    /// Reflection buffer resolution relative to the image, per axis, (0, 1]. Default: 0.25
    /// for the paper model; for ggx it follows the roughness (1 below 0.005, 0.5 below 0.03,
    /// else 0.25).
    #[arg(long, value_parser = parse_scale, allow_hyphen_values = true)]
    pub reflection_scale: Option<f32>,
    /// Show the floor's texture (the paper leaves it out in figures 10, 11, 13, 14).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub floor_texture: Switch,
    /// Shading of the scene.
    #[arg(long, value_enum, default_value_t = ShadingArg::Lit)]
    pub shading: ShadingArg,
    /// Graphics backend.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Clipping of the mirrored pass below the floor.
    #[arg(long, value_enum, default_value_t = ClipArg::Auto)]
    pub clip: ClipArg,
    /// Show a debug view instead of the image.
    #[arg(long, value_enum, default_value_t = DebugViewArg::Off)]
    pub debug_view: DebugViewArg,
    /// Skip objects no pass can show (outside the view, or outside the floor's footprint in
    /// the mirrored pass) and the whole reflection when the floor is out of view. The image is
    /// the same; `off` draws everything, for comparison.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub culling: Switch,
}

/// `glossy render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Scene, camera and material.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Image size in pixels, `WxH` (the paper: 1280x1024).
    #[arg(long, default_value = "1280x1024", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Output PNG file; written only once the render has succeeded.
    #[arg(long, default_value = "glossy.png")]
    pub out: std::path::PathBuf,
    /// Also write statistics (adapter, backend, triangles, timings) to this JSON file.
    #[arg(long)]
    pub stats: Option<std::path::PathBuf>,
    /// Seconds a frame may take on the GPU before the run gives up on it with an error
    /// (above 0; a driver that never finishes a frame would otherwise hang the run).
    #[arg(long, value_name = "S", default_value = "60", value_parser = parse_frame_timeout)]
    pub frame_timeout: std::time::Duration,
}

/// What `glossy bench --sweep` varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SweepArg {
    /// The cathedral at about 10k, 40k, 160k and 640k triangles (at --size).
    Triangles,
    /// Image sizes 640x512, 1280x1024, 1920x1536 and 2560x2048.
    Size,
    /// Reflectors: `--plane auto --max-reflectors N` for N = 1, 2, 4, 8 (the scene's floor and
    /// largest flat regions), then the floor with 4 more reflectors behind the camera, out of
    /// view.
    Reflectors,
}

impl SweepArg {
    /// `triangles` or `size`.
    pub fn name(self) -> &'static str {
        match self {
            SweepArg::Triangles => "triangles",
            SweepArg::Size => "size",
            SweepArg::Reflectors => "reflectors",
        }
    }
}

/// How `glossy bench` times frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ClockArg {
    /// GPU timestamp queries where the adapter has them, else CPU wall time.
    Auto,
    /// GPU timestamp queries; an error where the adapter lacks them.
    Gpu,
    /// CPU wall time from recording to completion of each frame (no per-pass times).
    Cpu,
}

/// `glossy bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scene, camera (the start of the camera path) and material. --mode, --attenuation and
    /// --planes are set by each of --modes.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Modes to time, comma-separated, in report order: none, mirror, glossy-64, glossy-128
    /// (the paper's figure 9), glossy-analytic, and the peers gauss-fullres, kawase-depth,
    /// accum-16.
    #[arg(long, value_delimiter = ',', default_value = crate::bench::modes::DEFAULT_MODES)]
    pub modes: Vec<String>,
    /// Frames measured per mode.
    #[arg(long, default_value_t = 100)]
    pub frames: u32,
    /// Frames rendered per mode before measuring.
    #[arg(long, default_value_t = 10)]
    pub warmup: u32,
    /// Image size in pixels, `WxH` (the paper: 1280x1024).
    #[arg(long, default_value = "1280x1024", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Vary the work: scene triangles or image size.
    #[arg(long, value_enum)]
    pub sweep: Option<SweepArg>,
    /// Clock for frame times.
    #[arg(long, value_enum, default_value_t = ClockArg::Auto)]
    pub clock: ClockArg,
    /// Write everything machine-readable to this JSON file.
    #[arg(long)]
    pub json: Option<std::path::PathBuf>,
    /// Write a markdown table shaped like the paper's figure 9.
    #[arg(long)]
    pub markdown: Option<std::path::PathBuf>,
    /// Write one CSV row per run and mode.
    #[arg(long)]
    pub csv: Option<std::path::PathBuf>,
    /// Plot the sweep's frame time per mode to this PNG (with --sweep).
    #[arg(long)]
    pub plot: Option<std::path::PathBuf>,
    /// Seconds a frame may take on the GPU before the run gives up on it with an error
    /// (above 0; a driver that never finishes a frame would otherwise hang the run).
    #[arg(long, value_name = "S", default_value = "60", value_parser = parse_frame_timeout)]
    pub frame_timeout: std::time::Duration,
}

/// `glossy figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Folder for the PNG charts and CSV tables (created if missing; files in it are replaced).
    #[arg(long)]
    pub out_dir: std::path::PathBuf,
    /// Instead of the plots: render every picture of the README from today's defaults into
    /// --out-dir (`--out-dir docs/images` refreshes them; scripts/figures adds the Bevy, viewer
    /// and web pictures). Takes no scene, view or model flag.
    #[arg(long)]
    pub readme: bool,
    /// With --readme: the shared assets folder (glTF models, HDR maps); pictures that need a
    /// file absent there are skipped with a note.
    #[arg(long, requires = "readme", default_value = "../shared")]
    pub shared: std::path::PathBuf,
    /// Scene and view (for figure 7 and the fit error: the view's eye height above the floor) and
    /// the model: --alpha-deg, --ior (figures 5 and 6 too), --fade-rate, --fresnel, --planes,
    /// --orientation. Rendering flags (--mode, --shading, --backend, ...) are ignored.
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `glossy paper-figures`.
#[derive(Debug, Args)]
pub struct PaperFiguresArgs {
    /// Folder for fig10-no-reflection.png ... fig15-another-view.png (created if missing).
    #[arg(long)]
    pub out_dir: std::path::PathBuf,
    /// Image size in pixels, `WxH` (the paper: 1280x1024).
    #[arg(long, default_value = "1280x1024", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Also write copies reduced to --thumb-size (Lanczos) into this folder, e.g. for docs.
    #[arg(long)]
    pub thumb_dir: Option<std::path::PathBuf>,
    /// Size of the reduced copies, `WxH`.
    #[arg(long, default_value = "640x512", value_parser = parse_size)]
    pub thumb_size: [u32; 2],
    /// Scene, view (figures 10-14; 15 uses the scene's `overview`) and model flags. Each figure
    /// sets --mode, --orientation, --fresnel and --floor-texture itself; the rest apply to all.
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `glossy export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Scene, camera and material, exactly as for `glossy render`.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Image size in pixels, `WxH`, recorded with the camera.
    #[arg(long, default_value = "1280x1024", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Folder to create (written to a temporary folder, renamed into place when complete).
    #[arg(long)]
    pub out_dir: std::path::PathBuf,
    /// Replace --out-dir if it already exists.
    #[arg(long)]
    pub overwrite: bool,
}

fn parse_f32(s: &str, what: &str) -> Result<f32, String> {
    let v: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("{what} `{s}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{what} `{s}` is not finite"));
    }
    Ok(v)
}

/// `WxH`, each side at least 1 (the adapter's upper limit is checked once it is known).
pub fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size `{s}` is not WxH, e.g. 1280x1024"))?;
    let side = |v: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("size `{s}`: `{v}` is not a whole number of pixels"))?;
        if n == 0 {
            return Err(format!("size `{s}`: sides must be at least 1 pixel"));
        }
        Ok(n)
    };
    Ok([side(w)?, side(h)?])
}

/// The longest `--frame-timeout`: a day.
const MAX_FRAME_TIMEOUT_S: f64 = 86_400.0;

/// `--frame-timeout`: seconds, above 0 and at most a day.
pub fn parse_frame_timeout(s: &str) -> Result<std::time::Duration, String> {
    let v = parse_f32(s, "frame timeout")? as f64;
    if !(v > 0.0 && v <= MAX_FRAME_TIMEOUT_S) {
        return Err(format!(
            "frame timeout {v} s is not in (0, {MAX_FRAME_TIMEOUT_S}] seconds"
        ));
    }
    Ok(std::time::Duration::from_secs_f64(v))
}

/// `x,y,z` in metres, finite.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("`{s}` is not x,y,z"));
    }
    let mut v = [0.0f32; 3];
    for (slot, part) in v.iter_mut().zip(parts) {
        *slot = parse_f32(part, "coordinate")?;
    }
    Ok(Vec3::from(v))
}

fn parse_planes(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("plane count `{s}` is not a whole number"))?;
    if !(1..=glossy_reflect::MAX_PLANES).contains(&n) {
        return Err(format!(
            "plane count {n} is not in 1..={}",
            glossy_reflect::MAX_PLANES
        ));
    }
    Ok(n)
}

fn parse_max_reflectors(s: &str) -> Result<u32, String> {
    let n: u32 = s
        .trim()
        .parse()
        .map_err(|_| format!("reflector count `{s}` is not a whole number"))?;
    let max = glossy_renderer::MAX_REFLECTORS;
    if !(1..=max).contains(&n) {
        return Err(format!("reflector count {n} is not in 1..={max}"));
    }
    Ok(n)
}

fn parse_alpha(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "alpha")?;
    if !(0.0..45.0).contains(&v) {
        return Err(format!("alpha {v} degrees is not in [0, 45)"));
    }
    Ok(v)
}

fn parse_unit(s: &str, what: &str) -> Result<f32, String> {
    let v = parse_f32(s, what)?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("{what} {v} is not in [0, 1]"));
    }
    Ok(v)
}

fn parse_unit_roughness(s: &str) -> Result<f32, String> {
    parse_unit(s, "roughness")
}

fn parse_unit_metallic(s: &str) -> Result<f32, String> {
    parse_unit(s, "metallic")
}

fn parse_ior(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "index of refraction")?;
    if v <= 1.0 {
        return Err(format!("index of refraction {v} must be greater than 1"));
    }
    Ok(v)
}

fn parse_fade_rate(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "fade rate")?;
    if v < 0.0 {
        return Err(format!("fade rate {v} must not be negative"));
    }
    Ok(v)
}

fn parse_scale(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "reflection scale")?;
    if !(v > 0.0 && v <= 1.0) {
        return Err(format!("reflection scale {v} is not in (0, 1]"));
    }
    Ok(v)
}

fn parse_fov(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "field of view")?;
    if !(v > 0.0 && v < 180.0) {
        return Err(format!("field of view {v} degrees is not in (0, 180)"));
    }
    Ok(v)
}

/// `auto`, `y=H` or `a,b,c,d` (see `--plane`).
pub fn parse_plane(s: &str) -> Result<glossy_scene::floor::PlaneChoice, String> {
    s.parse()
}

/// `r,g,b`, each in [0, 1].
fn parse_color(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("colour `{s}` is not r,g,b"));
    }
    let mut v = [0.0f32; 3];
    for (slot, part) in v.iter_mut().zip(parts) {
        *slot = parse_f32(part, "colour component")?;
        if !(0.0..=1.0).contains(slot) {
            return Err(format!("colour `{s}`: components must lie in [0, 1]"));
        }
    }
    Ok(v)
}

fn parse_detail(s: &str) -> Result<f32, String> {
    let v = parse_f32(s, "detail")?;
    if !(0.1..=32.0).contains(&v) {
        return Err(format!("detail {v} is not in [0.1, 32]"));
    }
    Ok(v)
}

/// `--reflection-lod`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReflectionLodArg {
    /// Each object's level from the error it would show.
    Auto,
    /// The full scene.
    Off,
    /// The cathedral at this detail.
    Detail(f32),
}

fn parse_reflection_lod(s: &str) -> Result<ReflectionLodArg, String> {
    match s {
        "auto" => Ok(ReflectionLodArg::Auto),
        "off" => Ok(ReflectionLodArg::Off),
        _ => parse_detail(s)
            .map(ReflectionLodArg::Detail)
            .map_err(|e| format!("{e}; --reflection-lod takes auto, off or a cathedral detail")),
    }
}

fn parse_environment(s: &str) -> Result<glossy_renderer::environment::EnvironmentSource, String> {
    s.parse()
}

fn parse_background(s: &str) -> Result<glossy_renderer::environment::Background, String> {
    s.parse()
}

fn parse_intensity(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "the environment intensity {v} must be finite and >= 0"
        ))
    }
}

fn parse_rotation(s: &str) -> Result<f32, String> {
    let v: f32 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of degrees"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("the environment rotation {v} must be finite"))
    }
}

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
    pub screenshot: Option<std::path::PathBuf>,
    /// Start without the panel (press H to show it; in scripted mode it stays hidden, so the
    /// screenshot is the image `glossy render` would write).
    #[arg(long)]
    pub no_ui: bool,
    /// Scripted mode: after half of --frames, resize the window to `WxH`; the remaining
    /// frames and the screenshot have that size.
    #[arg(long, value_parser = parse_size, requires = "frames")]
    pub resize_to: Option<[u32; 2]>,
    /// Scripted mode (soak): after every K frames, resize the window to the next size of a
    /// fixed cycle of nine sizes within --size, odd, thin and 1x1 among them; (N-1)/K resizes
    /// in all. Frames at a stale size while the window catches up are not counted.
    #[arg(long, value_name = "K", value_parser = parse_frames, requires = "frames", conflicts_with = "resize_to")]
    pub resize_every: Option<u32>,
    /// Scripted mode: write a JSON report of the run to this file (atomically, also when the
    /// run fails): resident memory (now and peak) and wgpu's allocator totals at frame 100 and
    /// at the end, frames, resizes, time, the GPU errors and error/warning log messages seen,
    /// and the device losses survived. GPU errors then no longer stop the run at once; it
    /// fails at its end.
    #[arg(long, value_name = "FILE.json", requires = "frames")]
    pub report: Option<std::path::PathBuf>,
    /// For tests: lose the GPU device (`Device::destroy`) after this many frames; the viewer
    /// recreates it and goes on.
    #[arg(long, value_name = "N")]
    pub simulate_device_loss_at: Option<u64>,
    /// Wait for the display's refresh before presenting (also switchable in the panel).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    pub vsync: Switch,
    /// Folder that F12 screenshots are written to.
    #[arg(long, default_value = ".")]
    pub screenshot_dir: std::path::PathBuf,
    /// What the frame shows at the start (also switchable in the panel).
    #[arg(long, value_enum, default_value_t = ShowArg::Image)]
    pub show: ShowArg,
    /// Draw the attenuation planes as lines at the start (part of the panel's drawing, so not
    /// with --no-ui).
    #[arg(long)]
    pub plane_lines: bool,
    /// Seconds a frame may take on the GPU (above 0). A frame past it: the window shows the
    /// error in its panel and goes on, on a new device; a scripted run fails with it.
    #[arg(long, value_name = "S", default_value = "60", value_parser = parse_frame_timeout)]
    pub frame_timeout: std::time::Duration,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsers_accept_good_and_reject_bad_values() {
        assert_eq!(parse_size("256x192"), Ok([256, 192]));
        assert_eq!(
            parse_frame_timeout("2.5"),
            Ok(std::time::Duration::from_millis(2500))
        );
        for bad in ["0", "-1", "abc", "inf", "NaN", "86401"] {
            assert!(parse_frame_timeout(bad).is_err(), "{bad}");
        }
        assert!(parse_size("0x10").is_err());
        assert!(parse_size("10").is_err());
        assert!(parse_size("-3x4").is_err());
        assert_eq!(parse_vec3("1,-2,3.5"), Ok(Vec3::new(1.0, -2.0, 3.5)));
        assert!(parse_vec3("1,2").is_err());
        assert!(parse_vec3("1,NaN,2").is_err());
        assert!(parse_planes("0").is_err());
        assert!(parse_planes("1025").is_err());
        assert_eq!(parse_planes("1024"), Ok(1024));
        assert!(parse_alpha("-1").is_err());
        assert!(parse_alpha("NaN").is_err());
        assert!(parse_ior("1").is_err());
        assert!(parse_ior("0.5").is_err());
        assert!(parse_scale("0").is_err());
        assert!(parse_scale("1.5").is_err());
        assert!(parse_fov("180").is_err());
        use glossy_scene::floor::PlaneChoice;
        assert_eq!(parse_plane("auto"), Ok(PlaneChoice::Auto));
        assert_eq!(parse_plane("y=-0.5"), Ok(PlaneChoice::Height(-0.5)));
        assert_eq!(
            parse_plane("0,2,0,-1"),
            Ok(PlaneChoice::Plane(glossy_scene::Plane::y(0.5)))
        );
        assert!(parse_plane("0,0,0,1").is_err());
        assert!(parse_plane("y=up").is_err());
        assert!(parse_plane("1,2,3").is_err());
        assert_eq!(parse_color("0,0.5,1"), Ok([0.0, 0.5, 1.0]));
        assert!(parse_color("0,2,1").is_err());
        assert!(parse_color("0,1").is_err());
    }
}
