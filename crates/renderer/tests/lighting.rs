//! The scene shader's physically based lighting of glTF materials on the GPU (issue 20): a
//! glTF file that requires `KHR_lights_punctual` lights a floor with a point light within its
//! range and not beyond, and a wall with a spot light inside its cone and not outside; a
//! diffuse box under a constant environment of radiance L reflects about L times its albedo;
//! a polished wall shows its highlight where the eye, and in a mirror floor where the mirrored
//! eye, sees the light reflected.

mod common;

use common::gpu;
use glam::Vec3;
use glossy_renderer::environment::{Background, EquirectTexels, SceneEnvironment};
use glossy_renderer::{
    camera_for_view, render_to_image, GpuScene, Mode, RenderOptions, Renderer, OFFSCREEN_FORMAT,
};
use glossy_scene::{primitives, srgb_to_linear, Material, MetallicRoughness, NamedView, Scene};
use image::RgbaImage;

const SIZE: [u32; 2] = [128, 96];

fn options() -> RenderOptions {
    RenderOptions {
        mode: Mode::None,
        lit: true,
        floor_texture: true,
        ..RenderOptions::default()
    }
}

/// Renders `scene` from `view`, with `environment` where given.
fn render(scene: &Scene, view: &NamedView, environment: Option<&EquirectTexels>) -> RgbaImage {
    let gpu = gpu();
    let options = options();
    let mut renderer =
        Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method).expect("renderer");
    let mut gpu_scene =
        GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), scene).expect("upload");
    if let Some(texels) = environment {
        let environment = SceneEnvironment::new(
            &gpu.device,
            &gpu.queue,
            renderer.glossy_reflector(),
            texels,
            Default::default(),
            Background::Environment,
        )
        .expect("environment");
        gpu_scene.set_environment(Some(environment));
    }
    let camera = camera_for_view(view, SIZE);
    render_to_image(gpu, &mut renderer, &gpu_scene, &camera, SIZE, &options)
        .expect("render")
        .0
}

/// Linear red of the pixel where `view`'s camera sees world point `p`.
fn radiance_at(image: &RgbaImage, view: &NamedView, p: Vec3) -> f32 {
    let camera = camera_for_view(view, SIZE);
    let clip = camera.clip_from_world() * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = ((ndc.x * 0.5 + 0.5) * SIZE[0] as f32) as u32;
    let y = ((0.5 - ndc.y * 0.5) * SIZE[1] as f32) as u32;
    assert!(x < SIZE[0] && y < SIZE[1], "{p} is off screen");
    srgb_to_linear(f32::from(image.get_pixel(x, y)[0]) / 255.0)
}

/// A glTF document: a white, rough dielectric floor (y = 0, x in [-4, 4], z in [-4, 1]) and
/// wall (z = -4, facing +z, up to y = 4), a point light of 0.4 cd and range 1.5 m 0.5 m above
/// the floor at (-2, -2), and a spot light of 14 cd at (2, 1.5, -1) looking down -z at the
/// wall (the node's default direction) with cone angles 0.2 and 0.3 rad. The file requires
/// the extension.
fn lit_room_gltf() -> String {
    let quads: [[f32; 3]; 12] = [
        [-4.0, 0.0, 1.0],
        [4.0, 0.0, 1.0],
        [4.0, 0.0, -4.0],
        [-4.0, 0.0, 1.0],
        [4.0, 0.0, -4.0],
        [-4.0, 0.0, -4.0],
        [-4.0, 0.0, -4.0],
        [4.0, 0.0, -4.0],
        [4.0, 4.0, -4.0],
        [-4.0, 0.0, -4.0],
        [4.0, 4.0, -4.0],
        [-4.0, 4.0, -4.0],
    ];
    let bytes: Vec<u8> = quads
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    format!(
        r#"{{"asset":{{"version":"2.0"}},
        "extensionsUsed":["KHR_lights_punctual"],"extensionsRequired":["KHR_lights_punctual"],
        "extensions":{{"KHR_lights_punctual":{{"lights":[
            {{"type":"point","intensity":0.4,"range":1.5}},
            {{"type":"spot","intensity":14,"spot":{{"innerConeAngle":0.2,"outerConeAngle":0.3}}}}]}}}},
        "scene":0,"scenes":[{{"nodes":[0,1,2]}}],
        "nodes":[{{"mesh":0}},
            {{"translation":[-2,0.5,-2],"extensions":{{"KHR_lights_punctual":{{"light":0}}}}}},
            {{"translation":[2,1.5,-1],"extensions":{{"KHR_lights_punctual":{{"light":1}}}}}}],
        "materials":[{{"pbrMetallicRoughness":{{"metallicFactor":0,"roughnessFactor":1}}}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"material":0}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":12,"type":"VEC3",
            "min":[-4,0,-4],"max":[4,4,1]}}],
        "bufferViews":[{{"buffer":0,"byteLength":{len}}}],
        "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}]}}"#,
        len = bytes.len(),
        data = base64_encode(&bytes),
    )
}

/// Standard base64 (the test writes its own buffer; no dependency for 150 bytes).
fn base64_encode(bytes: &[u8]) -> String {
    const TABLE: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(TABLE[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn room_view() -> NamedView {
    NamedView {
        name: "room".into(),
        eye: Vec3::new(0.0, 2.5, 3.0),
        target: Vec3::new(0.0, 0.5, -3.0),
        fov_y_deg: 60.0,
        ortho_half_height_m: None,
    }
}

/// What the scene's lights give a white Lambertian surface at `p` with normal `n`: the
/// illuminance (glossy-scene's own falloffs) times the cosine, over pi.
fn lambert_expected(scene: &Scene, p: Vec3, n: Vec3) -> f32 {
    scene
        .lights
        .iter()
        .map(|light| {
            let (rgb, to_light) = light.illuminance_at(p);
            rgb[0] * n.dot(to_light).max(0.0) / std::f32::consts::PI
        })
        .sum()
}

#[test]
fn point_and_spot_lights_light_within_their_range_and_cone_only() {
    let dir = std::env::temp_dir().join(format!("glossy-lights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("room.gltf");
    std::fs::write(&path, lit_room_gltf()).expect("write glTF");
    let loaded = glossy_scene::gltf::load(&path, &Default::default()).expect("loads");
    std::fs::remove_dir_all(&dir).ok();
    let scene = loaded.scene;
    assert_eq!(scene.lights.len(), 2);
    let view = room_view();
    let image = render(&scene, &view, None);
    // Points on the floor (+y) and the wall (+z), with what they must show. Lit ones sit
    // where the light varies slowly (under the point light, on the spot's axis), so the
    // pixel's own point is lit like `p` to well under 1 %.
    let below_point = Vec3::new(-2.0, 0.0, -2.0);
    // 1.87 m from the point light, beyond its 1.5 m range; the spot's cone never reaches
    // the floor (its lowest ray meets the wall at y = 0.57 m).
    let beyond_range = Vec3::new(-0.2, 0.0, -2.0);
    let spot_axis = Vec3::new(2.0, 1.5, -4.0);
    // 0.41 rad off the spot's axis, outside its 0.3 rad outer cone; 2 m or more from the
    // point light.
    let outside_cone = Vec3::new(3.3, 1.5, -4.0);
    // 0.25 rad off the axis: on the smooth falloff between the cones.
    let on_falloff = Vec3::new(2.0 + 3.0 * 0.25f32.tan(), 1.5, -4.0);
    for (p, n) in [(below_point, Vec3::Y), (spot_axis, Vec3::Z)] {
        let expected = lambert_expected(&scene, p, n);
        let measured = radiance_at(&image, &view, p);
        eprintln!("{p}: radiance {measured}, Lambert {expected}");
        // The shader's diffuse is Lambert times (1 - F) (F ~ F0 = 0.04 head-on, a little
        // more off it), its GGX specular at roughness 1 adds about 1 %, and 8-bit sRGB
        // output rounds by under 0.5 % at these levels: within [0.93, 1.03] of Lambert.
        assert!(
            expected > 0.3 && measured > 0.93 * expected && measured < 1.03 * expected,
            "{p}: radiance {measured}, Lambert {expected}"
        );
    }
    for p in [beyond_range, outside_cone] {
        assert_eq!(lambert_expected(&scene, p, Vec3::Y + Vec3::Z), 0.0);
        assert_eq!(radiance_at(&image, &view, p), 0.0, "{p} must be dark");
    }
    let centre = radiance_at(&image, &view, spot_axis);
    let falloff = radiance_at(&image, &view, on_falloff);
    eprintln!("between the cones {falloff}, on the axis {centre}");
    assert!(
        falloff > 0.05 * centre && falloff < 0.9 * centre,
        "between the cones {falloff}, on the axis {centre}"
    );
}

#[test]
fn a_diffuse_box_under_a_constant_sky_reflects_radiance_times_albedo() {
    const RADIANCE: f32 = 0.8;
    const ALBEDO: f32 = 0.5;
    let material = Material {
        name: "grey".into(),
        base_color_factor: [ALBEDO, ALBEDO, ALBEDO, 1.0],
        metallic_roughness: Some(MetallicRoughness {
            perceptual_roughness: 1.0,
            metallic: 0.0,
            texture: None,
        }),
        ..Material::default()
    };
    let scene = Scene {
        name: "box".into(),
        meshes: vec![primitives::cuboid(Vec3::splat(-0.5), Vec3::splat(0.5), 0)],
        materials: vec![material],
        textures: vec![glossy_scene::solid_color_texture("white", [255; 4])],
        ..Scene::default()
    };
    let view = NamedView {
        name: "box".into(),
        eye: Vec3::new(1.6, 1.4, 2.0),
        target: Vec3::ZERO,
        fov_y_deg: 45.0,
        ortho_half_height_m: None,
    };
    let sky = EquirectTexels {
        width_px: 4,
        height_px: 2,
        rgba_linear: [RADIANCE, RADIANCE, RADIANCE, 1.0].repeat(8),
    };
    let image = render(&scene, &view, Some(&sky));
    for (face, n) in [(Vec3::Y, "top"), (Vec3::X, "right"), (Vec3::Z, "front")] {
        let measured = radiance_at(&image, &view, face * 0.5);
        // Under a constant sky every term sees L: the diffuse takes albedo (1 - E) of it and
        // the specular E, the rough lobe's albedo F0 A + B (0.02 to 0.06 at these faces'
        // n.v of 0.4 to 0.6), so the face shows L (albedo + E (1 - albedo)): up to 6 % above
        // L albedo. The SH of a constant map is exact to 1e-4 and 8-bit sRGB rounds by under
        // 0.5 %: within [0.99, 1.07] of L albedo.
        let expected = RADIANCE * ALBEDO;
        eprintln!("{n} face: {measured}, L albedo {expected}");
        assert!(
            measured > 0.99 * expected && measured < 1.07 * expected,
            "{n} face: {measured}, L albedo {expected}"
        );
    }
}

/// The centroid of the pixels in `rows` and `columns` at least half as bright (linear red)
/// as the brightest there.
fn highlight(
    image: &RgbaImage,
    rows: std::ops::Range<u32>,
    columns: std::ops::Range<u32>,
) -> [f32; 2] {
    let red = |x: u32, y: u32| srgb_to_linear(f32::from(image.get_pixel(x, y)[0]) / 255.0);
    let peak = rows
        .clone()
        .flat_map(|y| columns.clone().map(move |x| (x, y)))
        .map(|(x, y)| red(x, y))
        .fold(0.0f32, f32::max);
    assert!(peak > 0.05, "no highlight in rows {rows:?}");
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for y in rows {
        for x in columns.clone() {
            let w = red(x, y);
            if w >= 0.5 * peak {
                sx += w * (x as f32 + 0.5);
                sy += w * (y as f32 + 0.5);
                n += w;
            }
        }
    }
    [sx / n, sy / n]
}

fn pixel_of(view: &NamedView, p: Vec3) -> [f32; 2] {
    let camera = camera_for_view(view, SIZE);
    let clip = camera.clip_from_world() * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    [
        (ndc.x * 0.5 + 0.5) * SIZE[0] as f32,
        (0.5 - ndc.y * 0.5) * SIZE[1] as f32,
    ]
}

/// A polished metal wall (z = -4, facing the camera) above a mirror floor, lit by a point
/// light 2 m in front of it. The wall's highlight sits where the light reflects towards the
/// eye: seen directly at (0, 0.7, -4), and in the floor's reflection where it reflects towards
/// the *mirrored* eye, at (0, 0.2, -4), which the floor shows at its mirror image
/// (0, -0.2, -4). The mirrored pass draws with the same shader, and takes its eye from the
/// mirrored camera; with the real eye its highlight would sit at the direct one's mirror
/// image, (0, -0.7, -4), 6.6 pixels lower (measured: both highlights within 0.1 px of where
/// they belong).
#[test]
fn the_mirrored_pass_lights_the_materials_from_the_mirrored_eye() {
    let view = NamedView {
        name: "wall".into(),
        eye: Vec3::new(0.0, 1.0, 2.0),
        target: Vec3::new(0.0, 0.3, -4.0),
        fov_y_deg: 60.0,
        ortho_half_height_m: None,
    };
    let mut scene = common::box_scene(&[], vec![view.clone()]);
    scene.materials.push(Material {
        name: "polished metal".into(),
        metallic_roughness: Some(MetallicRoughness {
            perceptual_roughness: 0.15,
            metallic: 1.0,
            texture: None,
        }),
        ..Material::default()
    });
    let metal = scene.materials.len() - 1;
    scene.meshes.push(primitives::cuboid(
        Vec3::new(-3.0, 0.0, -4.1),
        Vec3::new(3.0, 3.0, -4.0),
        metal,
    ));
    scene.lights.push(glossy_scene::Light {
        name: "bulb".into(),
        color_linear: [1.0; 3],
        kind: glossy_scene::LightKind::Point {
            intensity_cd: 0.02,
            position_world_m: Vec3::new(0.0, 0.6, -2.0),
            range_m: None,
        },
    });
    let gpu = gpu();
    let options = RenderOptions {
        mode: Mode::Mirror,
        lit: true,
        floor_texture: false,
        ..RenderOptions::default()
    };
    let mut renderer =
        Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method).expect("renderer");
    let gpu_scene =
        GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &scene).expect("upload");
    let camera = camera_for_view(&view, SIZE);
    let image = render_to_image(gpu, &mut renderer, &gpu_scene, &camera, SIZE, &options)
        .expect("render")
        .0;
    // The wall meets the floor on this row: the wall above it, its reflection below. The
    // windows keep to the wall (2 m up, 1.5 m either side) and its reflection, away from the
    // background around them.
    let row = |y: f32| pixel_of(&view, Vec3::new(0.0, y, -4.0))[1] as u32;
    let columns = pixel_of(&view, Vec3::new(-1.5, 0.0, -4.0))[0] as u32
        ..pixel_of(&view, Vec3::new(1.5, 0.0, -4.0))[0] as u32;
    let horizon = row(0.0);
    let direct = highlight(&image, row(2.0)..horizon, columns.clone());
    let reflected = highlight(&image, horizon + 1..row(-2.0), columns);
    eprintln!("direct highlight at {direct:?}, reflected at {reflected:?}");
    let near = |found: [f32; 2], p: Vec3| {
        let expected = pixel_of(&view, p);
        let error = (found[0] - expected[0]).hypot(found[1] - expected[1]);
        // The lobe (alpha 0.02) peaks within a pixel of the mirror point; the falloff
        // 1 / d^2 and the cosines skew its centroid by well under 2 pixels here.
        assert!(
            error < 2.5,
            "highlight at {found:?}, expected {expected:?} ({p})"
        );
    };
    near(direct, Vec3::new(0.0, 0.7, -4.0));
    near(reflected, Vec3::new(0.0, -0.2, -4.0));
}
