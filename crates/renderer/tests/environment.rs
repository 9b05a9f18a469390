//! The environment term on the GPU (docs/environment.md): a map with one bright marked
//! direction shows that direction where the camera projects it in the background, and its
//! mirror image where the floor reflects it, with and without a rotation of the map, under the
//! GGX model and the plain mirror; a constant environment reflects as the lobe's directional
//! albedo times its radiance (GGX), as itself (the mirror) and as the paper's attenuation of a
//! point at infinity (the paper model, planes and analytic).

mod common;

use common::{box_scene, gpu, SIZE};
use glam::{Quat, Vec3};
use glossy_reflect::optics::fresnel_dielectric;
use glossy_reflect::optics::GgxTable;
use glossy_reflect::{Attenuation, EnvironmentSettings, ModelKind};
use glossy_renderer::environment::{Background, EquirectTexels, SceneEnvironment};
use glossy_renderer::{
    camera_for_view, render_to_image, GpuScene, Mode, RenderOptions, Renderer, OFFSCREEN_FORMAT,
};
use glossy_scene::NamedView;
use image::RgbaImage;

const EYE: Vec3 = Vec3::new(0.0, 1.5, 0.0);

fn view() -> NamedView {
    NamedView {
        name: "environment".into(),
        eye: EYE,
        target: Vec3::new(0.0, 0.8, -10.0),
        fov_y_deg: 60.0,
        ortho_half_height_m: None,
    }
}

/// The direction of texel centre (x, y) of a `w` x `h` map (the inverse of environment.wgsl's
/// mapping: u = atan2(x, -z) / 2pi, v = acos(y) / pi).
fn texel_direction(x: u32, y: u32, w: u32, h: u32) -> Vec3 {
    let phi = (x as f32 + 0.5) / w as f32 * std::f32::consts::TAU;
    let theta = (y as f32 + 0.5) / h as f32 * std::f32::consts::PI;
    Vec3::new(
        phi.sin() * theta.sin(),
        theta.cos(),
        -phi.cos() * theta.sin(),
    )
}

/// A dim map (0.02) with a disc of radiance 40 within 5 degrees of `marked`.
fn marked_map(marked: Vec3) -> EquirectTexels {
    let (w, h) = (256, 128);
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let d = texel_direction(x, y, w, h);
            let c = if d.angle_between(marked) < 5f32.to_radians() {
                40.0
            } else {
                0.02
            };
            rgba.extend_from_slice(&[c, c, c, 1.0]);
        }
    }
    EquirectTexels {
        width_px: w,
        height_px: h,
        rgba_linear: rgba,
    }
}

fn sharp_ggx() -> RenderOptions {
    let mut options = RenderOptions {
        mode: Mode::Glossy,
        lit: false,
        floor_texture: true,
        ..RenderOptions::default()
    };
    options.model = ModelKind::Ggx;
    options.ggx.alpha = 0.0;
    options
}

fn render_with(
    texels: &EquirectTexels,
    settings: EnvironmentSettings,
    options: &RenderOptions,
) -> RgbaImage {
    let gpu = gpu();
    let mut renderer =
        Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method).expect("renderer");
    let scene = box_scene(&[], vec![view()]);
    let mut gpu_scene =
        GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &scene).expect("upload");
    let environment = SceneEnvironment::new(
        &gpu.device,
        &gpu.queue,
        renderer.glossy_reflector(),
        texels,
        settings,
        Background::Environment,
    )
    .expect("environment");
    gpu_scene.set_environment(Some(environment));
    let camera = camera_for_view(&view(), SIZE);
    render_to_image(gpu, &mut renderer, &gpu_scene, &camera, SIZE, options)
        .expect("render")
        .0
}

/// Pixel (x, y) where the camera sees direction `d` from the eye.
fn pixel_of(d: Vec3) -> [f32; 2] {
    let camera = camera_for_view(&view(), SIZE);
    let clip = camera.clip_from_world() * (EYE + d * 50.0).extend(1.0);
    let ndc = clip.truncate() / clip.w;
    [
        (ndc.x * 0.5 + 0.5) * SIZE[0] as f32,
        (0.5 - ndc.y * 0.5) * SIZE[1] as f32,
    ]
}

/// The centroid of the pixels brighter than 200 (of 255) in rows `rows`, and their count.
fn bright_centroid(image: &RgbaImage, rows: std::ops::Range<u32>) -> Option<[f32; 2]> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for y in rows {
        for x in 0..image.width() {
            if image.get_pixel(x, y)[0] > 200 {
                sx += x as f32 + 0.5;
                sy += y as f32 + 0.5;
                n += 1.0;
            }
        }
    }
    (n > 0.0).then(|| [sx / n, sy / n])
}

fn assert_near(found: Option<[f32; 2]>, expected: [f32; 2], what: &str) {
    let found = found.unwrap_or_else(|| panic!("{what}: no bright pixel at all"));
    let error = ((found[0] - expected[0]).powi(2) + (found[1] - expected[1]).powi(2)).sqrt();
    // The disc is 10 degrees wide, about 32 px here; its centroid is within a few pixels of its
    // centre's projection (perspective skews it by well under one).
    assert!(
        error < 3.0,
        "{what}: bright centroid at {found:?}, expected {expected:?} ({error:.1} px off)"
    );
}

/// The plain mirror (the paper model, attenuation off), unlit.
fn mirror() -> RenderOptions {
    RenderOptions {
        mode: Mode::Mirror,
        ..sharp_ggx()
    }
}

fn check_marked(rotation_deg: f32) {
    check_marked_with(rotation_deg, &sharp_ggx());
}

fn check_marked_with(rotation_deg: f32, options: &RenderOptions) {
    let marked = Vec3::new(0.3, 0.25, -1.0).normalize();
    let texels = marked_map(marked);
    let settings = EnvironmentSettings {
        intensity: 1.0,
        rotation_rad: rotation_deg.to_radians(),
    };
    let image = render_with(&texels, settings, options);
    // Where the marked direction ends up in the world: the map turned about +Y.
    let world = Quat::from_rotation_y(rotation_deg.to_radians()) * marked;
    let background = pixel_of(world);
    let mirrored = pixel_of(Vec3::new(world.x, -world.y, world.z));
    let horizon = pixel_of(Vec3::new(world.x, 0.0, world.z))[1] as u32;
    assert_near(
        bright_centroid(&image, 0..horizon),
        background,
        &format!("background, map turned {rotation_deg} degrees"),
    );
    assert_near(
        bright_centroid(&image, horizon..SIZE[1]),
        mirrored,
        &format!("reflection, map turned {rotation_deg} degrees"),
    );
}

#[test]
fn a_marked_direction_lands_in_the_background_and_in_the_reflection() {
    check_marked(0.0);
}

#[test]
fn a_turned_map_moves_the_mark_in_both() {
    // Positive turns -Z towards -X: the mark moves left, well inside the frame.
    check_marked(20.0);
}

#[test]
fn a_constant_environment_reflects_as_the_lobe_albedo() {
    let radiance = 0.5;
    let texels = EquirectTexels {
        width_px: 8,
        height_px: 4,
        rgba_linear: [radiance, radiance, radiance, 1.0].repeat(32),
    };
    let alpha = 0.2;
    let mut options = sharp_ggx();
    options.ggx.alpha = alpha;
    let image = render_with(&texels, EnvironmentSettings::default(), &options);
    let table = GgxTable::compute(f64::from(alpha), f64::from(options.ggx.ior)).expect("table");
    // Pixels down the centre column of the floor, each against E(theta, a) * L.
    let camera = camera_for_view(&view(), SIZE);
    let world_from_clip = camera.clip_from_world().inverse();
    let mut worst = 0.0f64;
    for y in (SIZE[1] / 2 + 20..SIZE[1] - 4).step_by(12) {
        let ndc_y = 1.0 - (y as f32 + 0.5) / SIZE[1] as f32 * 2.0;
        let near = world_from_clip.project_point3(Vec3::new(0.0, ndc_y, 0.0));
        let far = world_from_clip.project_point3(Vec3::new(0.0, ndc_y, 1.0));
        let dir = (far - near).normalize();
        let theta = f64::from((-dir.y).clamp(-1.0, 1.0).acos());
        let expected = table.row_at(theta).albedo * f64::from(radiance);
        let pixel = image.get_pixel(SIZE[0] / 2, y)[0];
        let linear = srgb_to_linear(pixel);
        let relative = (linear - expected).abs() / expected;
        worst = worst.max(relative);
        // 8-bit sRGB quantises to under 1% here; the prefiltered constant is exact, so what is
        // left is the table's interpolation and the reflection's bilinear upscale.
        assert!(
            relative < 0.05,
            "row {y} (theta {:.1} deg): {linear:.4} against E * L = {expected:.4}",
            theta.to_degrees()
        );
    }
    eprintln!("constant environment: worst relative error {worst:.4}");
}

#[test]
fn the_mirror_reflects_a_marked_direction_where_nothing_is_mirrored() {
    check_marked_with(0.0, &mirror());
}

/// The view ray's incidence cosine on the floor at centre-column row `y`.
fn incidence_cos(y: u32) -> f64 {
    let camera = camera_for_view(&view(), SIZE);
    let world_from_clip = camera.clip_from_world().inverse();
    let ndc_y = 1.0 - (y as f32 + 0.5) / SIZE[1] as f32 * 2.0;
    let near = world_from_clip.project_point3(Vec3::new(0.0, ndc_y, 0.0));
    let far = world_from_clip.project_point3(Vec3::new(0.0, ndc_y, 1.0));
    f64::from((-(far - near).normalize().y).clamp(0.0, 1.0))
}

/// Renders a constant environment of `radiance` with `options` and checks the floor's centre
/// column against `reflectance(cos_i) * radiance`, where nothing is mirrored.
fn check_constant(options: &RenderOptions, radiance: f32, reflectance: impl Fn(f64) -> f64) {
    let texels = EquirectTexels {
        width_px: 8,
        height_px: 4,
        rgba_linear: [radiance, radiance, radiance, 1.0].repeat(32),
    };
    let image = render_with(&texels, EnvironmentSettings::default(), options);
    for y in (SIZE[1] / 2 + 20..SIZE[1] - 4).step_by(12) {
        let expected = reflectance(incidence_cos(y)) * f64::from(radiance);
        let linear = srgb_to_linear(image.get_pixel(SIZE[0] / 2, y)[0]);
        // The shader evaluates the same closed form on the same ray, and the prefiltered
        // constant is exact at every level: what is left is 8-bit sRGB, whose half step is
        // under 1.5% of every expected value here (all above 0.08), and f32.
        assert!(
            expected > 0.08 && (linear - expected).abs() < 0.02 * expected,
            "row {y}: {linear:.4} against {expected:.4}"
        );
    }
}

#[test]
fn the_mirror_reflects_a_constant_environment_unattenuated() {
    check_constant(&mirror(), 0.5, |_| 1.0);
}

/// The paper's A(d, h) (docs/model.md) of a point at infinity seen at incidence `cos_i`:
/// F(theta) exp(-k tan(alpha) / sin(theta)).
fn paper_at_infinity(options: &RenderOptions, cos_i: f64) -> f64 {
    let paper = &options.paper;
    let tan_alpha = f64::from(paper.alpha_deg).to_radians().tan();
    let sin_i = (1.0 - cos_i * cos_i).sqrt();
    fresnel_dielectric(cos_i, f64::from(paper.ior))
        * (-f64::from(paper.fade_rate) * tan_alpha / sin_i).exp()
}

#[test]
fn the_paper_model_reflects_a_constant_environment_as_its_attenuation_at_infinity() {
    for attenuation in [
        Attenuation::Analytic,
        RenderOptions::default().paper.attenuation,
    ] {
        let mut options = RenderOptions {
            mode: Mode::Glossy,
            ..sharp_ggx()
        };
        options.model = ModelKind::Paper;
        options.paper.attenuation = attenuation;
        // A fade the 8-bit image can resolve: the paper's own 30 leaves the sky under 7%.
        options.paper.fade_rate = 5.0;
        check_constant(&options, 2.0, |cos_i| paper_at_infinity(&options, cos_i));
    }
}

fn srgb_to_linear(v: u8) -> f64 {
    let c = f64::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
