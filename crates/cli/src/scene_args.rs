//! Turning the shared scene and camera flags into a scene (the cathedral, or a glTF file with
//! its reflector), a camera and render options.

use crate::args::{
    AttenuationArg, BackendArg, ClipArg, DebugViewArg, ModelArg, OrientationArg, ReflectionLodArg,
    SceneArgs, ShadingArg,
};
use anyhow::{bail, Context, Result};
use glossy_reflect::{
    Attenuation, ClipMethod, GgxMaterial, ModelKind, PaperModel, PlaneOrientation, Resolution,
    DEFAULT_ALPHA,
};
use glossy_renderer::{BackendChoice, DebugView, RenderOptions, DEFAULT_MAX_REFLECTORS};
use glossy_scene::floor::{self, FloorOptions};
use glossy_scene::gltf::GltfOptions;
use glossy_scene::{NamedView, Scene, SceneLimits, Vec3};
use std::path::Path;

/// Field of view of `--eye/--target` cameras when `--fov-deg` is not given.
use glossy_renderer::environment::{self, Background, EnvironmentSource, SceneEnvironment};

const DEFAULT_FOV_DEG: f32 = 60.0;

/// Builds or loads the scene named by `--scene`: the cathedral, or a glTF file with a
/// `default` view; either with its reflectors placed per `--plane` and `--max-reflectors`. Warnings about the file (repairs,
/// ignored extensions) go to stderr as `warning: FILE: ...` lines, the reflector choice as a
/// `note:` line. Textures are kept within [`SceneLimits::default`] (8192 pixels per side, what
/// every desktop adapter takes); [`fit_to_adapter`] then checks the scene against the adapter.
pub fn load_scene(args: &SceneArgs) -> Result<Scene> {
    let floor = floor_options(args);
    if args.scene == "cathedral" {
        if args.gltf_scene.is_some() {
            bail!("--gltf-scene applies to glTF files; the cathedral is one scene");
        }
        if let ReflectionLodArg::Detail(d) = args.reflection_lod {
            if d >= args.detail {
                bail!(
                    "--reflection-lod {d} must lie below --detail {}",
                    args.detail
                );
            }
        }
        let scene = cathedral(args.detail, &floor, true)?;
        warn_over_cap(&scene, args);
        return Ok(scene);
    }
    if let ReflectionLodArg::Detail(d) = args.reflection_lod {
        bail!(
            "--reflection-lod {d} names a detail level of the cathedral; a glTF file takes auto \
             (its meshes simplified at load) or off"
        );
    }
    let path = Path::new(&args.scene);
    if !path.exists() {
        bail!(
            "scene `{}` is neither `cathedral` nor an existing file",
            args.scene
        );
    }
    let is_gltf = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
    if !is_gltf {
        bail!(
            "scene file `{}`: only glTF 2.0 files (.gltf, .glb) are supported",
            path.display()
        );
    }
    let options = GltfOptions {
        scene: args.gltf_scene,
        limits: SceneLimits::default(),
        allow_outside_uris: args.allow_outside_uris,
    };
    // The error names the file and the problem.
    let loaded = glossy_scene::gltf::load(path, &options)?;
    for warning in &loaded.warnings {
        eprintln!("warning: {}: {warning}", path.display());
    }
    let mut scene = loaded.scene;
    if let Some(note) = floor::normalize_units(&mut scene) {
        eprintln!("warning: {}: {note}", path.display());
    }
    for note in floor::prepare(&mut scene, &floor) {
        eprintln!("note: {}: {note}", path.display());
    }
    fit(&mut scene, &SceneLimits::default())?;
    for index in 0..scene.reflectors.len() {
        // The renderer binds the texture where this succeeds, and keeps the factors otherwise.
        if let Err(warning) = scene.floor_texture_map(index) {
            eprintln!("warning: {}: {warning}", path.display());
        }
    }
    warn_over_cap(&scene, args);
    Ok(scene)
}

/// The reflector flags.
fn floor_options(args: &SceneArgs) -> FloorOptions {
    FloorOptions {
        planes: args.reflector_planes.clone(),
        max_reflectors: args.max_reflectors.map(|n| n as usize),
        color_srgb: args.floor_color,
    }
}

/// The cathedral at `detail` with the reflectors of `floor` (notes on stderr with `notes`).
fn cathedral(detail: f32, floor: &FloorOptions, notes: bool) -> Result<Scene> {
    let options = glossy_scene::cathedral::CathedralOptions { detail };
    let mut scene =
        glossy_scene::cathedral::cathedral(&options).context("building the cathedral")?;
    for note in floor::add_reflectors(&mut scene, floor) {
        if notes {
            eprintln!("note: cathedral: {note}");
        }
    }
    Ok(scene)
}

/// The reflection LOD chains of a scene and what building them took.
pub struct LodBuild {
    /// The chains.
    pub lod: glossy_scene::lod::SceneLod,
    /// Wall time of the build, seconds.
    pub seconds: f64,
    /// Triangles of the whole scene at each level (level 0 first).
    pub triangles_per_level: Vec<u64>,
}

/// Scenes from this many triangles show a progress bar while their chains are built.
const LOD_PROGRESS_TRIANGLES: usize = 100_000;

/// Builds the chains `--reflection-lod` asks for (`None` for `off`), once per scene: glTF
/// meshes simplified ([`glossy_scene::lod::build_lod`]), the cathedral (built at `detail`)
/// from its coarser details with the same reflector flags. Large scenes show a progress bar.
pub fn build_lod(scene: &Scene, args: &SceneArgs, detail: f32) -> Result<Option<LodBuild>> {
    use glossy_scene::lod;
    let extra = match args.reflection_lod {
        ReflectionLodArg::Off => return Ok(None),
        ReflectionLodArg::Auto => None,
        ReflectionLodArg::Detail(d) => Some(d),
    };
    let bar = if scene.triangle_count() >= LOD_PROGRESS_TRIANGLES {
        indicatif::ProgressBar::new(1)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("reflection LOD {bar:30} {percent}% {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut progress = |p: lod::LodProgress| {
        bar.set_length(p.total.max(1));
        bar.set_position(p.done);
    };
    let settings = lod::LodSettings::default();
    let start = std::time::Instant::now();
    let chains = if args.scene == "cathedral" {
        let floor = floor_options(args);
        let details = lod::cathedral_details(detail, extra);
        let mut build = |d: f32| cathedral(d, &floor, false).map_err(|e| format!("{e:#}"));
        lod::cathedral_lod(scene, &details, &settings, &mut build, &mut progress)?
    } else {
        lod::build_lod(scene, &settings, &mut progress)?
    };
    bar.finish_and_clear();
    Ok(Some(LodBuild {
        seconds: start.elapsed().as_secs_f64(),
        triangles_per_level: chains.triangles_per_level(scene),
        lod: chains,
    }))
}

/// The `reflection LOD:` line on stderr for the chains `build_lod` built (none for `off`).
pub fn note_lod(build: Option<&LodBuild>) {
    if let Some(build) = build {
        eprintln!(
            "reflection LOD: {} levels of {:?} triangles, built in {:.2} s",
            build.triangles_per_level.len(),
            build.triangles_per_level,
            build.seconds
        );
    }
}

/// The level `--reflection-lod` names for the renderer: `D` is its place among the
/// cathedral's coarser details ([`glossy_scene::lod::cathedral_details`]) below `detail`.
pub fn reflection_lod(args: &SceneArgs, detail: f32) -> glossy_renderer::ReflectionLod {
    use glossy_renderer::ReflectionLod;
    match args.reflection_lod {
        ReflectionLodArg::Off => ReflectionLod::Off,
        ReflectionLodArg::Auto => ReflectionLod::Auto,
        ReflectionLodArg::Detail(d) => glossy_scene::lod::cathedral_details(detail, Some(d))
            .iter()
            .position(|&x| x == d)
            .map_or(ReflectionLod::Off, |k| ReflectionLod::Level(k + 1)),
    }
}

/// Uploads `scene` for `renderer`, with its reflection LOD chains where `lod` has them
/// ([`build_lod`]), and its environment ([`environment_source`]), prefiltered once.
pub fn upload(
    gpu: &glossy_renderer::Gpu,
    renderer: &glossy_renderer::Renderer,
    scene: &Scene,
    args: &SceneArgs,
    lod: Option<&LodBuild>,
) -> Result<glossy_renderer::GpuScene> {
    let mut gpu_scene = upload_geometry(gpu, renderer, scene, lod)?;
    gpu_scene.set_environment(scene_environment(gpu, renderer, args)?);
    Ok(gpu_scene)
}

/// Uploads `scene` with its chains where `lod` has them, without an environment.
pub fn upload_geometry(
    gpu: &glossy_renderer::Gpu,
    renderer: &glossy_renderer::Renderer,
    scene: &Scene,
    lod: Option<&LodBuild>,
) -> Result<glossy_renderer::GpuScene> {
    let pipelines = renderer.pipelines();
    Ok(match lod {
        Some(build) => glossy_renderer::GpuScene::with_lod(
            &gpu.device,
            &gpu.queue,
            pipelines,
            scene,
            &build.lod,
        )?,
        None => glossy_renderer::GpuScene::new(&gpu.device, &gpu.queue, pipelines, scene)?,
    })
}

/// The environment `--environment` names, else the default: `studio` for glTF files, `none`
/// for the closed cathedral.
pub fn environment_source(args: &SceneArgs) -> EnvironmentSource {
    match &args.environment {
        Some(source) => source.clone(),
        None if args.scene == "cathedral" => EnvironmentSource::None,
        None => EnvironmentSource::Studio,
    }
}

/// `--environment-intensity` and `--environment-rotation-deg` as glossy-reflect takes them.
pub fn environment_settings(args: &SceneArgs) -> glossy_renderer::EnvironmentSettings {
    glossy_renderer::EnvironmentSettings {
        intensity: args.environment_intensity,
        rotation_rad: args.environment_rotation_deg.to_radians(),
    }
}

/// The texels of the scene's environment (`None` for `none`), for the viewer, which
/// prefilters them on each device it opens.
pub fn environment_texels(args: &SceneArgs) -> Result<Option<environment::EquirectTexels>> {
    let source = environment_source(args);
    let texels = environment::load(&source)?;
    if texels.is_none() && args.background.is_some() {
        bail!("--background needs an environment (this scene's is `none`)");
    }
    Ok(texels)
}

/// The scene's environment on the GPU (`None` for `none`). A file that cannot be read ends
/// with one error naming it and what to do.
fn scene_environment(
    gpu: &glossy_renderer::Gpu,
    renderer: &glossy_renderer::Renderer,
    args: &SceneArgs,
) -> Result<Option<SceneEnvironment>> {
    let Some(texels) = environment_texels(args)? else {
        return Ok(None);
    };
    let environment = SceneEnvironment::new(
        &gpu.device,
        &gpu.queue,
        renderer.glossy_reflector(),
        &texels,
        environment_settings(args),
        args.background.unwrap_or(Background::Environment),
    )?;
    Ok(Some(environment))
}

/// The most reflectors a frame draws: `--max-reflectors`, else the renderer's default.
pub fn max_reflectors(args: &SceneArgs) -> u32 {
    args.max_reflectors.unwrap_or(DEFAULT_MAX_REFLECTORS)
}

/// Warns when the scene has more reflectors than a frame draws.
fn warn_over_cap(scene: &Scene, args: &SceneArgs) {
    let cap = max_reflectors(args);
    if scene.reflectors.len() > cap as usize {
        eprintln!(
            "warning: scene `{}` has {} reflectors; each frame draws the {cap} largest on screen (--max-reflectors), the others show as plain surfaces",
            scene.name,
            scene.reflectors.len()
        );
    }
}

/// Checks `scene` against the adapter's limits (texture side, buffer size) before upload:
/// textures above `max_texture_dimension_2d` are downscaled with a warning, a scene with too
/// many triangles or too much data is an error.
pub fn fit_to_adapter(scene: &mut Scene, limits: &wgpu::Limits) -> Result<()> {
    fit(
        scene,
        &SceneLimits {
            max_texture_side: limits.max_texture_dimension_2d,
            max_buffer_bytes: limits.max_buffer_size,
            ..SceneLimits::default()
        },
    )
}

fn fit(scene: &mut Scene, limits: &SceneLimits) -> Result<()> {
    let warnings = glossy_scene::fit_to_limits(scene, limits)
        .with_context(|| format!("scene `{}` does not fit", scene.name))?;
    for warning in warnings {
        eprintln!("warning: scene `{}`: {warning}", scene.name);
    }
    Ok(())
}

/// The camera given by `--view` or `--eye/--target [--fov-deg]`.
pub fn view(args: &SceneArgs, scene: &Scene) -> Result<NamedView> {
    let mut view = match (args.eye, args.target) {
        (Some(eye), Some(target)) => NamedView {
            name: "custom".into(),
            eye,
            target,
            fov_y_deg: DEFAULT_FOV_DEG,
            ortho_half_height_m: None,
        },
        // A file's scene has no `paper` view: the flag's default then means the scene's first
        // view (its first camera, else `default`).
        _ if args.view == "paper" && scene.view("paper").is_err() => match scene.views.first() {
            Some(view) => view.clone(),
            None => NamedView {
                name: "empty".into(),
                eye: Vec3::new(0.0, 1.6, 4.0),
                target: Vec3::ZERO,
                fov_y_deg: DEFAULT_FOV_DEG,
                ortho_half_height_m: None,
            },
        },
        _ => scene.view(&args.view)?.clone(),
    };
    if let Some(fov) = args.fov_deg {
        view.fov_y_deg = fov;
    }
    if (view.target - view.eye).length() < 1e-6 {
        bail!("the eye and the target are the same point");
    }
    Ok(view)
}

/// Render options from the flags.
pub fn options(args: &SceneArgs) -> RenderOptions {
    let attenuation = match args.attenuation {
        AttenuationArg::Planes => Attenuation::Planes {
            count: args.planes,
            orientation: match args.orientation {
                OrientationArg::Tilted => PlaneOrientation::Tilted,
                OrientationArg::Parallel => PlaneOrientation::Parallel,
            },
        },
        AttenuationArg::Analytic => Attenuation::Analytic,
        AttenuationArg::Off => Attenuation::Off,
    };
    let resolution = args
        .reflection_scale
        .map_or(Resolution::Auto, Resolution::Scale);
    RenderOptions {
        mode: args.mode.0,
        model: match args.model {
            ModelArg::Ggx => ModelKind::Ggx,
            ModelArg::Paper => ModelKind::Paper,
        },
        ggx: GgxMaterial {
            alpha: args.roughness.unwrap_or(DEFAULT_ALPHA),
            ior: args.ior,
            metallic: args.metallic.unwrap_or(0.0),
            resolution,
            debug_footprint: args.debug_view == DebugViewArg::Footprint,
            ..GgxMaterial::default()
        },
        paper: PaperModel {
            attenuation,
            alpha_deg: args.alpha_deg,
            ior: args.ior,
            fade_rate: args.fade_rate,
            fresnel: args.fresnel.on(),
            blur: args.blur.on(),
            resolution,
            ..PaperModel::default()
        },
        floor_texture: args.floor_texture.on(),
        lit: args.shading == ShadingArg::Lit,
        clip_method: match args.clip {
            ClipArg::Auto => ClipMethod::ClipDistance,
            ClipArg::Oblique => ClipMethod::ObliqueNearPlane,
        },
        debug: match args.debug_view {
            DebugViewArg::Off | DebugViewArg::Footprint => DebugView::Off,
            DebugViewArg::StencilMask => DebugView::StencilMask,
        },
        culling: args.culling.on(),
        max_reflectors: max_reflectors(args),
        disabled_reflectors: 0,
        reflection_lod: reflection_lod(args, args.detail),
        // Set where the scene is known: with_floor_pbr.
        scene_materials: glossy_renderer::SceneMaterials::default(),
    }
}

/// `options` with the GGX material of the scene's own floor where the flags leave it open:
/// a floor made of a glTF file's triangles ([`Scene::floor_pbr`]) gives the roughness (GGX
/// alpha = its perceptual `roughnessFactor` squared) where there is no `--roughness`, and its
/// `metallicFactor` (with its base colour as the metal's colour) where there is no
/// `--metallic`. The cathedral and an added ground plane keep the flags' defaults. Every
/// further reflector does the same with its own material ([`glossy_renderer::SceneMaterials`]).
pub fn with_floor_pbr(
    mut options: RenderOptions,
    args: &SceneArgs,
    scene: &Scene,
) -> RenderOptions {
    // Every further reflector made of a file's triangles takes the same from its own material
    // (in the renderer); the floor's goes into the options, for the reports too.
    options.scene_materials = glossy_renderer::SceneMaterials {
        roughness: args.roughness.is_none(),
        metallic: args.metallic.is_none(),
    };
    options.ggx = options
        .scene_materials
        .apply(&options.ggx, scene.floor_pbr());
    options
}

/// The backend choice from `--backend`.
pub fn backend(args: &SceneArgs) -> BackendChoice {
    match args.backend {
        BackendArg::Auto => BackendChoice::Auto,
        BackendArg::Vulkan => BackendChoice::Vulkan,
        BackendArg::Metal => BackendChoice::Metal,
        BackendArg::Dx12 => BackendChoice::Dx12,
        BackendArg::Gl => BackendChoice::Gl,
    }
}

/// Environment variable that makes `glossy render` and `glossy bench` lose their GPU device on
/// purpose (`Device::destroy`) part-way, for the tests of how they fail: with one `error:` line
/// and no output files. Not for use otherwise; `glossy view` has `--simulate-device-loss-at`.
pub const SIMULATE_DEVICE_LOSS_ENV: &str = "GLOSSY_SIMULATE_DEVICE_LOSS";

/// Whether [`SIMULATE_DEVICE_LOSS_ENV`] asks for a simulated device loss (set and not `0`).
pub fn simulate_device_loss() -> bool {
    std::env::var_os(SIMULATE_DEVICE_LOSS_ENV).is_some_and(|v| !v.is_empty() && v != "0")
}
