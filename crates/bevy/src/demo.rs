//! The scene of the `floor` example and of the plugin's tests, rendered headless: no window and
//! no display, Bevy's cameras render into images and [`Screenshot`] reads them back, so it runs
//! on Mesa's lavapipe as on any GPU.
//!
//! The scene is a dark 12 x 12 m [`GlossyFloor`] with glTF models from the shared test assets
//! loaded by Bevy's own glTF loader (`../shared/assets/gltf` seen from the repository root), or
//! a few primitive shapes when those are absent, a directional light with shadows, and a small
//! unlit green sphere, the marker ([`MARKER_WORLD`]), whose mirror image the tests locate.

use crate::{floor_material, GlossyFloor, GlossyReflectionPlugin};
use bevy::app::{AppExit, ScheduleRunnerPlugin, TerminalCtrlCHandlerPlugin};
use bevy::asset::{LoadState, UntypedAssetId};
use bevy::camera::{Hdr, RenderTarget};
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::prelude::*;
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use bevy::render::settings::{InstanceFlags, RenderCreation, WgpuSettings};
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::render::view::Msaa;
use bevy::render::RenderPlugin;
use bevy::window::ExitCondition;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Where the marker sphere's centre is, world metres (the floor is the plane y = 0).
pub const MARKER_WORLD: Vec3 = Vec3::new(0.9, 0.45, 1.6);
/// Radius of the marker sphere, metres.
pub const MARKER_RADIUS_M: f32 = 0.05;
/// Unlit colour of the marker (linear).
pub const MARKER_COLOR: Color = Color::linear_rgb(0.0, 1.0, 0.0);
/// Frames rendered after every asset has loaded before the screenshot, by default.
pub const DEFAULT_FRAMES: u32 = 4;
/// Frames to wait for the assets before giving up.
const LOAD_TIMEOUT_FRAMES: u32 = 2000;

/// The models of the shared glTF assets the scene places, with position and scale.
const MODELS: [(&str, [f32; 3], f32); 3] = [
    ("objects/Duck/glTF-Binary/Duck.glb", [-1.1, 0.0, 0.2], 0.7),
    (
        "objects/WaterBottle/glTF/WaterBottle.gltf",
        [0.2, 0.13 * 2.5, -0.6],
        2.5,
    ),
    (
        "objects/BoxTextured/glTF-Binary/BoxTextured.glb",
        [1.3, 0.3, -0.3],
        0.6,
    ),
];

/// What to render.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// Image size in pixels (per camera).
    pub size: UVec2,
    /// Frames rendered once everything has loaded, before the screenshot.
    pub frames: u32,
    /// Add the glossy reflection (the plugin) at all.
    pub reflector: bool,
    /// MSAA sample count of the cameras: 1, 2, 4 or 8.
    pub msaa: u32,
    /// GGX roughness of the floor.
    pub roughness: f32,
    /// Number of cameras, side by side in the screenshot (1 or 2): the second looks from the
    /// other side, each has its own mirrored camera.
    pub cameras: u32,
    /// Draw the floor unlit in a flat colour (a mask of where the floor is visible).
    pub floor_mask: bool,
    /// Folder of the shared glTF assets; `None` or a missing folder uses primitive shapes.
    pub gltf_dir: Option<PathBuf>,
    /// Place the marker sphere.
    pub marker: bool,
    /// The primitive shapes instead of the glTF models, unlit in flat colours, in front of an
    /// unlit black backdrop: edges of geometry only, without textures or shading to alias,
    /// and every reflected silhouette against reflected geometry (the MSAA test; see
    /// `docs/bevy.md` on silhouettes against nothing).
    pub flat_shapes: bool,
    /// Install Bevy's log subscriber (once per process: leave it off in tests).
    pub logging: bool,
}

impl Default for DemoOptions {
    fn default() -> Self {
        Self {
            size: UVec2::new(960, 540),
            frames: DEFAULT_FRAMES,
            reflector: true,
            msaa: 4,
            roughness: 0.08,
            cameras: 1,
            floor_mask: false,
            gltf_dir: Some(default_gltf_dir()),
            marker: true,
            flat_shapes: false,
            logging: false,
        }
    }
}

/// The shared glTF assets as seen from this crate: `../shared/assets/gltf` from the repository
/// root, or the folder `GLOSSY_GLTF_DIR` names (a clean clone has no `../shared`; point this at
/// a missing folder to run the tests as there, on primitive shapes).
pub fn default_gltf_dir() -> PathBuf {
    match std::env::var_os("GLOSSY_GLTF_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/gltf"),
    }
}

/// Everything that can go wrong in a headless render.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// An option is out of range (the message says which).
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// An asset failed to load (path and Bevy's message).
    #[error("cannot load {path}: {message}")]
    Asset {
        /// The asset path.
        path: String,
        /// What Bevy said.
        message: String,
    },
    /// The assets did not finish loading in time.
    #[error("the scene's assets did not load within {0} frames")]
    LoadTimeout(u32),
    /// The app ended without a screenshot (the message says why).
    #[error("no screenshot was captured: {0}")]
    NoScreenshot(String),
}

/// The camera `index` of `cameras`: eye and target in world metres.
pub fn camera_pose(index: u32) -> (Vec3, Vec3) {
    match index {
        0 => (Vec3::new(0.0, 1.3, 5.5), Vec3::new(0.0, 0.4, 0.0)),
        _ => (Vec3::new(3.8, 1.0, 3.8), Vec3::new(0.0, 0.3, 0.0)),
    }
}

/// The projection of every demo camera for an image of `size` pixels.
pub fn camera_projection(size: UVec2) -> PerspectiveProjection {
    PerspectiveProjection {
        fov: 50f32.to_radians(),
        aspect_ratio: size.x as f32 / size.y as f32,
        ..default()
    }
}

impl DemoOptions {
    fn validate(&self) -> Result<(), DemoError> {
        let bad = |m: String| Err(DemoError::InvalidOption(m));
        if self.size.x == 0 || self.size.y == 0 || self.size.x > 8192 || self.size.y > 8192 {
            return bad(format!(
                "size {}x{} is not within 1..=8192",
                self.size.x, self.size.y
            ));
        }
        if ![1, 2, 4, 8].contains(&self.msaa) {
            return bad(format!("msaa {} is not 1, 2, 4 or 8", self.msaa));
        }
        if !(1..=2).contains(&self.cameras) {
            return bad(format!("cameras {} is not 1 or 2", self.cameras));
        }
        if !(0.0..=1.0).contains(&self.roughness) {
            return bad(format!("roughness {} is not in [0, 1]", self.roughness));
        }
        Ok(())
    }

    /// The glTF folder if it exists and is wanted.
    fn gltf_dir(&self) -> Option<PathBuf> {
        self.gltf_dir
            .clone()
            .filter(|dir| !self.flat_shapes && dir.is_dir())
    }
}

#[derive(Resource)]
struct Demo {
    options: DemoOptions,
    targets: Vec<Handle<Image>>,
    /// Assets that must have loaded before frames count.
    pending: Vec<(String, UntypedAssetId)>,
    frames_ready: u32,
    frames_waited: u32,
    shots_requested: bool,
    shots: Arc<Mutex<Shots>>,
}

#[derive(Default)]
struct Shots {
    images: Vec<Option<image::RgbaImage>>,
    error: Option<DemoError>,
}

/// Renders the scene headless and returns the screenshot: the cameras side by side, RGBA8 in
/// sRGB as tone-mapped by Bevy.
pub fn render(options: &DemoOptions) -> Result<image::RgbaImage, DemoError> {
    options.validate()?;
    let shots = Arc::new(Mutex::new(Shots {
        images: vec![None; options.cameras as usize],
        error: None,
    }));
    let mut app = App::new();
    let mut plugins = DefaultPlugins.build();
    if !options.logging {
        plugins = plugins.disable::<bevy::log::LogPlugin>();
    }
    let asset_dir = options
        .gltf_dir()
        .unwrap_or_else(|| std::env::temp_dir().join("glossy-bevy-no-assets"));
    if options.gltf_dir().is_none() && !options.flat_shapes {
        eprintln!(
            "glossy-bevy demo: no glTF assets at {:?}; using primitive shapes",
            options.gltf_dir
        );
    }
    // Debug labels reach the driver only for GPU debuggers; Mesa 22's lavapipe crashes in them
    // (glossy_reflect::debug_groups_crash), and Bevy's own passes push some.
    let wgpu = WgpuSettings {
        instance_flags: InstanceFlags::from_build_config().with_env()
            | InstanceFlags::DISCARD_HAL_LABELS,
        ..default()
    };
    app.add_plugins(
        plugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .set(AssetPlugin {
                file_path: asset_dir.to_string_lossy().into_owned(),
                ..default()
            })
            .set(RenderPlugin {
                render_creation: RenderCreation::Automatic(Box::new(wgpu)),
                // Every pipeline is ready in the frame that first needs it, so that a fixed
                // number of frames gives the same picture on any machine.
                synchronous_pipeline_compilation: true,
                ..default()
            })
            // A second app in the process (the tests) would set a second handler.
            .disable::<TerminalCtrlCHandlerPlugin>(),
    );
    // With bevy_window (which Bevy's cameras need) DefaultPlugins has no runner of its own.
    app.add_plugins(ScheduleRunnerPlugin::run_loop(Duration::ZERO));
    if options.reflector {
        app.add_plugins(GlossyReflectionPlugin::default());
    }
    app.insert_resource(Demo {
        options: options.clone(),
        targets: Vec::new(),
        pending: Vec::new(),
        frames_ready: 0,
        frames_waited: 0,
        shots_requested: false,
        shots: shots.clone(),
    })
    .add_systems(Startup, setup)
    .add_systems(Update, advance);
    app.run();
    let mut shots = shots
        .lock()
        .map_err(|_| DemoError::NoScreenshot("poisoned".into()))?;
    if let Some(error) = shots.error.take() {
        return Err(error);
    }
    let images: Vec<image::RgbaImage> = shots.images.drain(..).flatten().collect();
    if images.len() != options.cameras as usize {
        return Err(DemoError::NoScreenshot("the app exited early".into()));
    }
    let (w, h) = (options.size.x, options.size.y);
    let mut out = image::RgbaImage::new(w * options.cameras, h);
    for (i, shot) in images.iter().enumerate() {
        image::imageops::replace(&mut out, shot, i64::from(w) * i as i64, 0);
    }
    Ok(out)
}

fn setup(
    mut commands: Commands,
    mut demo: ResMut<Demo>,
    asset_server: Res<AssetServer>,
    mut images: ResMut<Assets<Image>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let options = demo.options.clone();
    let floor = if options.floor_mask {
        StandardMaterial {
            base_color: Color::linear_rgb(1.0, 0.0, 1.0),
            unlit: true,
            ..default()
        }
    } else {
        floor_material(Color::srgb(0.05, 0.05, 0.06))
    };
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(12.0, 12.0))),
        MeshMaterial3d(materials.add(floor)),
        GlossyFloor {
            roughness: options.roughness,
            ..default()
        },
        Name::new("glossy floor"),
    ));
    if options.marker {
        commands.spawn((
            Mesh3d(meshes.add(Sphere::new(MARKER_RADIUS_M).mesh().uv(24, 12))),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: MARKER_COLOR,
                unlit: true,
                ..default()
            })),
            Transform::from_translation(MARKER_WORLD),
            Name::new("marker"),
        ));
    }
    commands.spawn((
        DirectionalLight {
            illuminance: 8000.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(3.0, 6.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 300.0,
        ..default()
    });
    if options.gltf_dir().is_some() {
        for (path, position, scale) in MODELS {
            let scene: Handle<WorldAsset> =
                asset_server.load(GltfAssetLabel::Scene(0).from_asset(path));
            demo.pending.push((path.to_string(), scene.id().untyped()));
            commands.spawn((
                WorldAssetRoot(scene),
                Transform::from_translation(Vec3::from_array(position))
                    .with_scale(Vec3::splat(scale)),
            ));
        }
    } else {
        let shapes: [(Mesh, Vec3, Color); 3] = [
            (
                Cuboid::new(0.8, 0.8, 0.8).into(),
                Vec3::new(-1.1, 0.4, 0.2),
                Color::srgb(0.8, 0.2, 0.15),
            ),
            (
                Sphere::new(0.45).mesh().uv(48, 24),
                Vec3::new(0.2, 0.45, -0.6),
                Color::srgb(0.2, 0.4, 0.85),
            ),
            (
                Cylinder::new(0.3, 1.0).into(),
                Vec3::new(1.3, 0.5, -0.3),
                Color::srgb(0.9, 0.8, 0.3),
            ),
        ];
        if options.flat_shapes {
            // Black, but geometry: the mirrored image's alpha (coverage) is 1 behind the
            // shapes, so the composite does not divide their edges by a partial coverage.
            commands.spawn((
                Mesh3d(meshes.add(Plane3d::new(Vec3::Z, Vec2::new(5.0, 1.5)).mesh())),
                MeshMaterial3d(materials.add(StandardMaterial {
                    base_color: Color::BLACK,
                    unlit: true,
                    ..default()
                })),
                Transform::from_xyz(0.0, 1.5, -2.5),
                Name::new("backdrop"),
            ));
        }
        for (mesh, position, color) in shapes {
            let material = StandardMaterial {
                base_color: color,
                unlit: options.flat_shapes,
                ..default()
            };
            commands.spawn((
                Mesh3d(meshes.add(mesh)),
                MeshMaterial3d(materials.add(material)),
                Transform::from_translation(position),
            ));
        }
    }
    for index in 0..options.cameras {
        let mut target = Image::new_target_texture(
            options.size.x,
            options.size.y,
            TextureFormat::Rgba8UnormSrgb,
            None,
        );
        target.texture_descriptor.usage |= TextureUsages::COPY_SRC;
        let target = images.add(target);
        demo.targets.push(target.clone());
        let (eye, look_at) = camera_pose(index);
        commands.spawn((
            Camera3d::default(),
            Camera {
                order: index as isize,
                clear_color: ClearColorConfig::Custom(Color::srgb(0.55, 0.65, 0.8)),
                ..default()
            },
            RenderTarget::Image(target.into()),
            Hdr,
            Tonemapping::TonyMcMapface,
            msaa(options.msaa),
            Projection::Perspective(camera_projection(options.size)),
            Transform::from_translation(eye).looking_at(look_at, Vec3::Y),
        ));
    }
}

fn msaa(samples: u32) -> Msaa {
    match samples {
        2 => Msaa::Sample2,
        4 => Msaa::Sample4,
        8 => Msaa::Sample8,
        _ => Msaa::Off,
    }
}

/// Waits for the assets, counts frames, requests the screenshots, exits when they are in.
fn advance(
    mut commands: Commands,
    mut demo: ResMut<Demo>,
    asset_server: Res<AssetServer>,
    mut exit: MessageWriter<AppExit>,
) {
    let finish = |demo: &Demo, error: Option<DemoError>| {
        if let (Some(error), Ok(mut shots)) = (error, demo.shots.lock()) {
            shots.error = Some(error);
        }
    };
    if demo.shots_requested {
        let done = demo
            .shots
            .lock()
            .map(|shots| shots.error.is_some() || shots.images.iter().all(Option::is_some))
            .unwrap_or(true);
        if done {
            exit.write(AppExit::Success);
        }
        return;
    }
    for (path, id) in &demo.pending {
        if let Some(LoadState::Failed(error)) = asset_server.get_load_state(*id) {
            finish(
                &demo,
                Some(DemoError::Asset {
                    path: path.clone(),
                    message: error.to_string(),
                }),
            );
            exit.write(AppExit::error());
            return;
        }
    }
    let loaded = demo
        .pending
        .iter()
        .all(|(_, id)| asset_server.is_loaded_with_dependencies(*id));
    if !loaded {
        demo.frames_waited += 1;
        if demo.frames_waited > LOAD_TIMEOUT_FRAMES {
            finish(&demo, Some(DemoError::LoadTimeout(LOAD_TIMEOUT_FRAMES)));
            exit.write(AppExit::error());
        }
        return;
    }
    demo.frames_ready += 1;
    if demo.frames_ready < demo.options.frames.max(1) {
        return;
    }
    demo.shots_requested = true;
    for (index, target) in demo.targets.iter().enumerate() {
        let shots = demo.shots.clone();
        commands.spawn(Screenshot::image(target.clone())).observe(
            move |captured: On<ScreenshotCaptured>| {
                let image = to_rgba8(&captured.image);
                if let Ok(mut shots) = shots.lock() {
                    match image {
                        Ok(image) => shots.images[index] = Some(image),
                        Err(error) => shots.error = Some(error),
                    }
                }
            },
        );
    }
}

/// A captured RGBA8 image as an `image` buffer.
fn to_rgba8(captured: &Image) -> Result<image::RgbaImage, DemoError> {
    let (w, h) = (captured.width(), captured.height());
    let data = captured
        .data
        .clone()
        .ok_or_else(|| DemoError::NoScreenshot("the capture holds no data".into()))?;
    let format = captured.texture_descriptor.format;
    let mut pixels = image::RgbaImage::from_raw(w, h, data).ok_or_else(|| {
        DemoError::NoScreenshot(format!("capture of {w}x{h} in {format:?} is not RGBA8"))
    })?;
    if matches!(
        format,
        TextureFormat::Bgra8Unorm | TextureFormat::Bgra8UnormSrgb
    ) {
        for pixel in pixels.pixels_mut() {
            pixel.0.swap(0, 2);
        }
    }
    Ok(pixels)
}
