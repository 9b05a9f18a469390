//! Shared helpers of the renderer's GPU tests: one device per test binary, small scenes built
//! from primitives, rendering to images, image statistics and FLIP.
#![allow(dead_code)]

use glam::{Mat4, Vec3};
use glossy_reflect::CameraView;
use glossy_renderer::{
    camera_for_view, render_to_image, BackendChoice, FrameReport, Gpu, GpuScene, RenderOptions,
    Renderer, OFFSCREEN_FORMAT,
};
use glossy_scene::{primitives, Material, NamedView, Plane, Reflector, Scene};
use image::RgbaImage;
use std::sync::OnceLock;

/// Test images are small so the suite stays fast on lavapipe.
pub const SIZE: [u32; 2] = [256, 192];

/// The device shared by the tests of one binary (lavapipe in CI).
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        Gpu::new(BackendChoice::Auto).unwrap_or_else(|e| {
            panic!("the GPU tests need an adapter; install mesa-vulkan-drivers: {e}")
        })
    })
}

/// Renders `scene` from `view` with `options` at `size`.
pub fn render(
    scene: &Scene,
    view: &NamedView,
    size: [u32; 2],
    options: &RenderOptions,
) -> (RgbaImage, FrameReport) {
    let gpu = gpu();
    let mut renderer =
        Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method).expect("renderer");
    let gpu_scene =
        GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), scene).expect("scene upload");
    let camera = camera_for_view(view, size);
    render_to_image(gpu, &mut renderer, &gpu_scene, &camera, size, options).expect("render")
}

/// The cathedral, built once per test binary.
pub fn cathedral() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE
        .get_or_init(|| glossy_scene::cathedral::cathedral(&Default::default()).expect("cathedral"))
}

/// An unlit material of one linear colour.
pub fn flat(name: &str, rgb: [f32; 3]) -> Material {
    Material {
        name: name.into(),
        base_color_factor: [rgb[0], rgb[1], rgb[2], 1.0],
        unlit: true,
        ..Material::default()
    }
}

/// A black 40 x 40 m reflecting floor at y = 0, plus `boxes` (min, max, linear colour), all
/// unlit, seen by `views`.
pub fn box_scene(boxes: &[(Vec3, Vec3, [f32; 3])], views: Vec<NamedView>) -> Scene {
    let mut materials = vec![flat("floor", [0.0; 3])];
    let mut meshes = vec![primitives::quad_y(Vec3::ZERO, 20.0, 20.0, 1.0, 0)];
    for (i, (min, max, rgb)) in boxes.iter().enumerate() {
        materials.push(flat(&format!("box {i}"), *rgb));
        meshes.push(primitives::cuboid(*min, *max, i + 1));
    }
    Scene {
        name: "boxes".into(),
        meshes,
        materials,
        textures: Vec::new(),
        reflectors: vec![Reflector {
            plane: Plane::y(0.0),
            mesh: 0,
        }],
        views,
        lights: Vec::new(),
    }
}

/// A view from `eye` to `target` with a 60 degree field of view.
pub fn view(eye: Vec3, target: Vec3) -> NamedView {
    NamedView {
        name: "test".into(),
        eye,
        target,
        fov_y_deg: 60.0,
        ortho_half_height_m: None,
    }
}

/// Where `p_world` lands in an image of `size` seen by `view`, in pixels (x right, y down).
pub fn project(view: &NamedView, size: [u32; 2], p_world: Vec3) -> [f32; 2] {
    let camera: CameraView = camera_for_view(view, size);
    let clip = camera.clip_from_world() * p_world.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    [
        (ndc.x * 0.5 + 0.5) * size[0] as f32,
        (0.5 - ndc.y * 0.5) * size[1] as f32,
    ]
}

/// The mirror image of `p` in the floor y = 0.
pub fn mirrored(p: Vec3) -> Vec3 {
    Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0)).transform_point3(p)
}

/// Centroid of the pixels brighter than `threshold` within `radius` of `around`.
pub fn bright_centroid(
    image: &RgbaImage,
    around: [f32; 2],
    radius: f32,
    threshold: f32,
) -> Option<[f32; 2]> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for (x, y, _) in image.enumerate_pixels() {
        let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
        if (cx - around[0]).hypot(cy - around[1]) <= radius && value(image, x, y) > threshold {
            sx += cx;
            sy += cy;
            n += 1.0;
        }
    }
    (n > 0.0).then(|| [sx / n, sy / n])
}

/// Luminance-ish value of a pixel in [0, 1] (sRGB-encoded average).
pub fn value(image: &RgbaImage, x: u32, y: u32) -> f32 {
    let p = image.get_pixel(x, y).0;
    (p[0] as f32 + p[1] as f32 + p[2] as f32) / (3.0 * 255.0)
}

#[path = "../../../reflect/tests/support/golden.rs"]
mod golden;
// Each test binary uses a different part of the helpers.
#[allow(unused_imports)]
pub use golden::{check_golden, failure_dir, flip_map, flip_mean};

/// Mean FLIP error over the pixels where `mask` is white.
pub fn flip_mean_masked(reference: &RgbaImage, test: &RgbaImage, mask: &RgbaImage) -> f32 {
    let (_, map) = flip_map(reference, test);
    let values = map.to_vec();
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (i, p) in mask.pixels().enumerate() {
        if p.0[0] > 127 {
            sum += f64::from(values[i]);
            count += 1;
        }
    }
    (sum / count.max(1) as f64) as f32
}
