//! Per-pixel roughness from the floor's glTF `metallicRoughnessTexture` (issue 23,
//! docs/materials.md), through `glossy render` with the GGX model. Each test writes its own
//! glTF: a 20 x 20 m floor at y = 0 whose UVs span it once (u = (x + 10) / 20), and a bright
//! bar 1 m high floating behind it (tall enough to stay a few texels high in the quarter-resolution
//! buffer of a rough floor), whose reflection is sharp on a smooth floor and spread on a
//! rough one. Rendered at 128x96 with the floor's own colour off, so below the horizon only the
//! reflection shows, on black.

use glam::{Mat4, Vec2, Vec3};
use image::RgbaImage;
use serde_json::json;
use std::path::{Path, PathBuf};

mod common;
use common::{errors, glossy, temp_dir};

#[path = "../../scene/tests/support/gltf_doc.rs"]
mod gltf_doc;
use gltf_doc::{write_png, Doc};

#[allow(dead_code)]
#[path = "../../reflect/tests/support/golden.rs"]
mod golden;

const SIZE: (u32, u32) = (128, 96);
const EYE: Vec3 = Vec3::new(0.0, 1.2, 6.0);
const TARGET: Vec3 = Vec3::new(0.0, 0.0, 0.0);
const FOV_DEG: f32 = 55.0;
/// Texels of the floor texture across its 20 m (one per 0.3125 m).
const TEXELS: u32 = 64;
/// The rough stripe: texture columns 28..36, world x from -1.25 to 1.25 m.
const STRIPE: std::ops::Range<u32> = 28..36;
/// The smooth part's green byte and the factor: 51 / 255 * 0.625 = 0.125, a row of the lobe
/// table; the stripe's 255 gives perceptual roughness 0.625 (GGX alpha 0.39).
const SMOOTH_GREEN: u8 = 51;
const ROUGHNESS_FACTOR: f32 = 0.625;

/// The floor with `material`, and the bright bar behind it.
fn scene(material: serde_json::Value, texture: Option<&str>) -> Doc {
    scene_with(material, texture, None)
}

/// [`scene`] with the floor's `KHR_materials_clearcoat` object, if any.
fn scene_with(
    material: serde_json::Value,
    texture: Option<&str>,
    coat: Option<serde_json::Value>,
) -> Doc {
    let mut doc = Doc::default();
    let mut pbr = material;
    if let Some(uri) = texture {
        let t = doc.texture(uri, None);
        pbr["metallicRoughnessTexture"] = json!({"index": t});
    }
    let mut floor = json!({ "pbrMetallicRoughness": pbr });
    if let Some(coat) = coat {
        floor["extensions"] = json!({ "KHR_materials_clearcoat": coat });
        doc.extensions_used.push("KHR_materials_clearcoat".into());
    }
    let floor = doc.material(floor);
    doc.quad(
        [
            [-10.0, 0.0, 10.0],
            [10.0, 0.0, 10.0],
            [10.0, 0.0, -10.0],
            [-10.0, 0.0, -10.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        Some(floor),
        json!({}),
    );
    let bar = doc.material(json!({
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.9, 0.6, 1.0]},
    }));
    doc.quad(
        [
            [-10.0, 0.5, -4.0],
            [10.0, 0.5, -4.0],
            [10.0, 1.5, -4.0],
            [-10.0, 1.5, -4.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        Some(bar),
        json!({}),
    );
    doc
}

/// The smooth floor's factors with a texture whose green is `green(column)`.
fn textured_floor(dir: &Path, name: &str, green: impl Fn(u32) -> u8) -> PathBuf {
    let texels: Vec<[u8; 4]> = (0..TEXELS * TEXELS)
        .map(|i| [0, green(i % TEXELS), 0, 255])
        .collect();
    write_png(&dir.join(format!("{name}.png")), TEXELS, TEXELS, &texels);
    let doc = scene(
        json!({"roughnessFactor": ROUGHNESS_FACTOR, "metallicFactor": 0.0}),
        Some(&format!("{name}.png")),
    );
    doc.write(dir, name)
}

/// The floor with a constant roughness and no texture.
fn constant_floor(dir: &Path, name: &str, perceptual_roughness: f32) -> PathBuf {
    let doc = scene(
        json!({"roughnessFactor": perceptual_roughness, "metallicFactor": 0.0}),
        None,
    );
    doc.write(dir, name)
}

fn render(dir: &Path, scene: &Path) -> (RgbaImage, Vec<String>) {
    let out = dir.join(format!(
        "{}.out.png",
        scene.file_stem().unwrap().to_string_lossy()
    ));
    let size = format!("{}x{}", SIZE.0, SIZE.1);
    let eye = format!("{},{},{}", EYE.x, EYE.y, EYE.z);
    let target = format!("{},{},{}", TARGET.x, TARGET.y, TARGET.z);
    let fov = FOV_DEG.to_string();
    let output = glossy(&[
        "render",
        "--environment",
        "none",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--size",
        &size,
        "--floor-texture",
        "off",
        "--shading",
        "unlit",
        "--eye",
        &eye,
        "--target",
        &target,
        "--fov-deg",
        &fov,
    ]);
    let lines = errors(&output);
    assert!(output.status.success(), "{}: {lines:?}", scene.display());
    (image::open(&out).unwrap().to_rgba8(), lines)
}

/// World x of the floor point under pixel `(column, row)`, if the pixel sees the floor in front
/// of the bar's plane.
fn floor_x(column: u32, row: u32) -> Option<f32> {
    let (near, dir) = eye_ray(column, row);
    if dir.y >= -1e-4 {
        return None;
    }
    let p = near + dir * (-near.y / dir.y);
    (p.z > -4.0).then_some(p.x)
}

/// Whether the pixel shows a reflection (the floor's own colour is off: black otherwise).
fn lit(image: &RgbaImage, column: u32, row: u32) -> bool {
    image.get_pixel(column, row).0[..3].iter().any(|&c| c > 16)
}

/// Largest channel difference between two pixels.
fn difference(a: &RgbaImage, b: &RgbaImage, column: u32, row: u32) -> u8 {
    let (p, q) = (a.get_pixel(column, row).0, b.get_pixel(column, row).0);
    (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0)
}

/// Each texture input changes the floor where, and only where, the texture varies: a floor
/// with one rough stripe equals the smooth floor of the same roughness away from the stripe
/// (within 2 of 255: the lobe table's interpolation), and spreads the bar's reflection inside
/// it. The margin beside the stripe is what its lobe reaches: the filter gathers the stripe's
/// reflection over the rough lobe's footprint, which for these texels is up to ~0.6 m across.
#[test]
fn a_rough_stripe_changes_the_floor_where_and_only_where_it_lies() {
    let dir = temp_dir("floor_material_stripe");
    let striped = textured_floor(&dir, "striped", |column| {
        if STRIPE.contains(&column) {
            255
        } else {
            SMOOTH_GREEN
        }
    });
    let smooth = constant_floor(&dir, "smooth", 0.125);
    let (striped, lines) = render(&dir, &striped);
    assert!(
        !lines.iter().any(|l| l.starts_with("warning:")),
        "{lines:?}"
    );
    let (smooth, _) = render(&dir, &smooth);
    let texel_m = 20.0 / TEXELS as f32;
    let stripe_x = [
        -10.0 + STRIPE.start as f32 * texel_m,
        -10.0 + STRIPE.end as f32 * texel_m,
    ];
    let (mut outside, mut inside_changed, mut inside) = (0u32, 0u32, 0u32);
    let mut worst_outside = 0u8;
    for row in 0..SIZE.1 {
        for column in 0..SIZE.0 {
            let Some(x) = floor_x(column, row) else {
                continue;
            };
            let d = difference(&striped, &smooth, column, row);
            if x < stripe_x[0] - 1.0 || x > stripe_x[1] + 1.0 {
                outside += 1;
                worst_outside = worst_outside.max(d);
            } else if x > stripe_x[0] + 0.3 && x < stripe_x[1] - 0.3 && lit(&smooth, column, row) {
                inside += 1;
                inside_changed += u32::from(d > 8);
            }
        }
    }
    assert!(outside > 1000 && inside > 20, "{outside} {inside}");
    assert!(
        worst_outside <= 2,
        "away from the stripe the floor changed by {worst_outside}"
    );
    // The bar's sharp reflection spreads on the rough stripe: most of its pixels change.
    assert!(
        inside_changed * 2 >= inside,
        "only {inside_changed} of {inside} stripe pixels changed"
    );
}

/// A constant texture gives the image of the constant roughness it multiplies out to, within
/// FLIP 0.002 (issue 23's target): the lobe table's rows against the exact table.
#[test]
fn a_constant_texture_equals_the_constant_roughness() {
    let dir = temp_dir("floor_material_constant");
    // Green 204 with the factor 0.625 is perceptual roughness 0.5, between no table rows'
    // worth of error: 0.5 is row 8; and 0.3 (green 122.4, not a row) for the interpolation.
    let mut worst = 0.0f32;
    for (green, roughness) in [(204u8, 0.5f32), (122, 122.0 / 255.0 * ROUGHNESS_FACTOR)] {
        let name = format!("constant-{green}");
        let textured = textured_floor(&dir, &name, |_| green);
        let plain = constant_floor(&dir, &format!("plain-{green}"), roughness);
        let (textured, _) = render(&dir, &textured);
        let (plain, _) = render(&dir, &plain);
        // Not black against black: the rough floor shows the bar's reflection.
        let lit_pixels = (0..SIZE.1)
            .flat_map(|row| (0..SIZE.0).map(move |column| (column, row)))
            .filter(|&(column, row)| floor_x(column, row).is_some() && lit(&plain, column, row))
            .count();
        assert!(
            lit_pixels > 200,
            "green {green}: {lit_pixels} lit floor pixels"
        );
        let flip = golden::flip_mean(&plain, &textured);
        worst = worst.max(flip);
        assert!(flip <= 0.002, "green {green}: FLIP {flip}");
    }
    eprintln!("constant textures: FLIP at most {worst:.5}");
}

/// A floor texture that is missing gives one `warning:` line naming it, and the floor takes
/// its factors: the image equals the untextured floor's.
#[test]
fn a_missing_floor_texture_warns_once_and_keeps_the_factors() {
    let dir = temp_dir("floor_material_missing");
    let doc = scene(
        json!({"roughnessFactor": 0.5, "metallicFactor": 0.0}),
        Some("no-such-texture.png"),
    );
    let missing = doc.write(&dir, "missing");
    let (image, lines) = render(&dir, &missing);
    let warnings: Vec<_> = lines
        .iter()
        .filter(|l| l.contains("metallicRoughnessTexture"))
        .collect();
    assert_eq!(warnings.len(), 1, "{lines:?}");
    assert!(warnings[0].starts_with("warning:"), "{warnings:?}");
    let (plain, _) = render(&dir, &constant_floor(&dir, "plain", 0.5));
    assert_eq!(golden::flip_mean(&plain, &image), 0.0);

    // An image that is not PNG or JPEG: the same.
    std::fs::write(dir.join("garbage.png"), b"not an image").unwrap();
    let doc = scene(
        json!({"roughnessFactor": 0.5, "metallicFactor": 0.0}),
        Some("garbage.png"),
    );
    let (image, lines) = render(&dir, &doc.write(&dir, "garbage"));
    let warnings = lines
        .iter()
        .filter(|l| l.starts_with("warning:") && l.contains("metallicRoughnessTexture"))
        .count();
    assert_eq!(warnings, 1, "{lines:?}");
    assert_eq!(golden::flip_mean(&plain, &image), 0.0);
}

/// The floor with a constant normal map of texel `rgb` (no metallic-roughness texture), GGX
/// alpha 0.0025 (a sharp mirror, at full resolution), and a small marker standing behind it.
fn normal_mapped_floor(dir: &Path, name: &str, rgb: Option<[u8; 3]>) -> PathBuf {
    let mut doc = Doc::default();
    let mut material =
        json!({"pbrMetallicRoughness": {"roughnessFactor": 0.05, "metallicFactor": 0.0}});
    if let Some([r, g, b]) = rgb {
        write_png(
            &dir.join(format!("{name}.png")),
            4,
            4,
            &[[r, g, b, 255]; 16],
        );
        let t = doc.texture(&format!("{name}.png"), None);
        material["normalTexture"] = json!({"index": t});
    }
    let floor = doc.material(material);
    doc.quad(
        [
            [-10.0, 0.0, 10.0],
            [10.0, 0.0, 10.0],
            [10.0, 0.0, -10.0],
            [-10.0, 0.0, -10.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        Some(floor),
        json!({}),
    );
    let marker =
        doc.material(json!({"pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.1, 0.1, 1.0]}}));
    let (x, y, z) = (MARKER_X, MARKER_Y, MARKER_Z);
    doc.quad(
        [
            [x[0], y[0], z],
            [x[1], y[0], z],
            [x[1], y[1], z],
            [x[0], y[1], z],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        Some(marker),
        json!({}),
    );
    doc.write(dir, name)
}

const MARKER_X: [f32; 2] = [-0.3, 0.3];
const MARKER_Y: [f32; 2] = [0.3, 0.9];
const MARKER_Z: f32 = -4.0;

/// The eye ray through the centre of pixel `(column, row)`: its origin and unit direction.
fn eye_ray(column: u32, row: u32) -> (Vec3, Vec3) {
    let aspect = SIZE.0 as f32 / SIZE.1 as f32;
    let clip_from_world = Mat4::perspective_rh(FOV_DEG.to_radians(), aspect, 0.05, 500.0)
        * Mat4::look_at_rh(EYE, TARGET, Vec3::Y);
    let world_from_clip = clip_from_world.inverse();
    let ndc_x = (column as f32 + 0.5) / SIZE.0 as f32 * 2.0 - 1.0;
    let ndc_y = 1.0 - (row as f32 + 0.5) / SIZE.1 as f32 * 2.0;
    let near = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    (near, (far - near).normalize())
}

/// Mean (column, row) of the floor pixels whose ray, reflected about `normal`, meets the
/// marker.
fn predicted_centre(normal: Vec3) -> Vec2 {
    let (mut sum, mut count) = (Vec2::ZERO, 0u32);
    for row in 0..SIZE.1 {
        for column in 0..SIZE.0 {
            let (origin, dir) = eye_ray(column, row);
            if dir.y >= -1e-4 {
                continue;
            }
            let p = origin + dir * (-origin.y / dir.y);
            if p.z < MARKER_Z {
                continue;
            }
            let r = dir - 2.0 * dir.dot(normal) * normal;
            if r.z >= -1e-4 {
                continue;
            }
            let q = p + r * ((MARKER_Z - p.z) / r.z);
            if (MARKER_X[0]..MARKER_X[1]).contains(&q.x)
                && (MARKER_Y[0]..MARKER_Y[1]).contains(&q.y)
            {
                sum += Vec2::new(column as f32, row as f32);
                count += 1;
            }
        }
    }
    assert!(
        count > 10,
        "the marker's predicted reflection has {count} pixels"
    );
    sum / count as f32
}

/// Mean (column, row) of the reflection's marker-red pixels below the horizon.
fn measured_centre(image: &RgbaImage) -> Vec2 {
    let (mut sum, mut count) = (Vec2::ZERO, 0u32);
    for row in 0..SIZE.1 {
        for column in 0..SIZE.0 {
            let (origin, dir) = eye_ray(column, row);
            let on_floor = dir.y < -1e-4 && (origin + dir * (-origin.y / dir.y)).z > MARKER_Z;
            let [r, g, b, _] = image.get_pixel(column, row).0;
            if on_floor && r > 24 && u16::from(g) + u16::from(b) < u16::from(r) {
                sum += Vec2::new(column as f32, row as f32);
                count += 1;
            }
        }
    }
    assert!(count > 10, "the marker's reflection has {count} pixels");
    sum / count as f32
}

/// A normal map tilted by a known angle moves a marker's reflection to where the geometry
/// says, within 2 px: a constant map tilting the normal 4 degrees towards the texture's +Y
/// (world -z here, away from the eye) turns every reflected ray, and the marker's reflection
/// moves towards the eye by several pixels.
#[test]
fn a_tilted_normal_map_moves_the_reflection_where_the_geometry_says() {
    let dir = temp_dir("floor_material_normal");
    let tilt = 4.0f32.to_radians();
    let encode = |v: f32| ((v * 0.5 + 0.5) * 255.0).round() as u8;
    let rgb = [128, encode(tilt.sin()), encode(tilt.cos())];
    // What the shader decodes: the quantised texel, in the frame T = +x (u grows with x),
    // B = N x T = -z, N = +y.
    let decoded = rgb.map(|c| f32::from(c) / 255.0 * 2.0 - 1.0);
    let normal = Vec3::new(decoded[0], decoded[2], -decoded[1]).normalize();
    let (tilted, _) = render(&dir, &normal_mapped_floor(&dir, "tilted", Some(rgb)));
    let (plain, _) = render(&dir, &normal_mapped_floor(&dir, "plain", None));
    let flat_expected = predicted_centre(Vec3::Y);
    let tilted_expected = predicted_centre(normal);
    let (flat_seen, tilted_seen) = (measured_centre(&plain), measured_centre(&tilted));
    eprintln!(
        "marker reflection (column, row): flat {flat_seen:.2} (geometry {flat_expected:.2}), tilted {tilted_seen:.2} (geometry {tilted_expected:.2})"
    );
    assert!(
        tilted_expected.distance(flat_expected) > 4.0,
        "the tilt moves too little to test"
    );
    assert!(
        flat_seen.distance(flat_expected) <= 2.0,
        "flat: {flat_seen} against {flat_expected}"
    );
    assert!(
        tilted_seen.distance(tilted_expected) <= 2.0,
        "tilted: seen at {tilted_seen:.2}, the geometry says {tilted_expected:.2}"
    );
}

/// Mean absolute difference of two images over the floor pixels that show a reflection in
/// either.
fn floor_difference(a: &RgbaImage, b: &RgbaImage) -> f32 {
    let (mut sum, mut count) = (0.0, 0u32);
    for row in 0..SIZE.1 {
        for column in 0..SIZE.0 {
            if floor_x(column, row).is_none() || !(lit(a, column, row) || lit(b, column, row)) {
                continue;
            }
            let (p, q) = (a.get_pixel(column, row).0, b.get_pixel(column, row).0);
            sum += (0..3).map(|c| f32::from(p[c].abs_diff(q[c]))).sum::<f32>() / 3.0;
            count += 1;
        }
    }
    assert!(count > 100, "{count} lit floor pixels");
    sum / count as f32
}

/// A clear coat of factor 0 equals no coat; a smooth coat over a rough floor brings back the
/// sharp reflection of a smooth dielectric floor, with the rough base's glow under it.
#[test]
fn a_clear_coat_of_factor_0_is_no_coat_and_a_smooth_coat_sharpens_a_rough_floor() {
    let dir = temp_dir("floor_material_coat");
    let rough = json!({"roughnessFactor": 0.7, "metallicFactor": 0.0});
    let write = |name: &str, material: &serde_json::Value, coat: Option<serde_json::Value>| {
        scene_with(material.clone(), None, coat).write(&dir, name)
    };
    let (plain, _) = render(&dir, &write("rough", &rough, None));
    let (no_coat, lines) = render(
        &dir,
        &write(
            "coat-0",
            &rough,
            Some(json!({"clearcoatFactor": 0.0, "clearcoatRoughnessFactor": 0.0})),
        ),
    );
    assert!(
        !lines.iter().any(|l| l.contains("KHR_materials_clearcoat")),
        "{lines:?}"
    );
    assert_eq!(
        golden::flip_mean(&plain, &no_coat),
        0.0,
        "a coat of factor 0 changed the floor"
    );
    let (coated, _) = render(
        &dir,
        &write(
            "coat-1",
            &rough,
            Some(json!({"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.0})),
        ),
    );
    let smooth = json!({"roughnessFactor": 0.0, "metallicFactor": 0.0});
    let (mirror, _) = render(&dir, &write("smooth", &smooth, None));
    // In linear light the coated floor is the smooth dielectric's reflection plus the rough
    // base's times what the coat leaves it: more light than the smooth floor, and where the
    // smooth floor shows the bar, nearly the same (the rough base's glow is dim beside it).
    let linear = |image: &RgbaImage, only_lit: Option<&RgbaImage>| -> f32 {
        let mut sum = 0.0;
        for row in 0..SIZE.1 {
            for column in 0..SIZE.0 {
                let lit_there = only_lit.is_none_or(|m| lit(m, column, row));
                if floor_x(column, row).is_some() && lit_there {
                    let p = image.get_pixel(column, row).0;
                    sum += (0..3).map(|c| srgb_to_linear(p[c])).sum::<f32>();
                }
            }
        }
        sum
    };
    let added = linear(&coated, None) / linear(&mirror, None);
    let on_bar = linear(&coated, Some(&mirror)) / linear(&mirror, Some(&mirror));
    eprintln!(
        "coat: light over the smooth floor's x{added:.3}, on its bar reflection x{on_bar:.3}"
    );
    assert!(
        added > 1.0,
        "the rough base adds nothing under the coat (x{added:.3})"
    );
    assert!(
        (0.9..1.3).contains(&on_bar),
        "the coat's sharp reflection of the bar is x{on_bar:.3} the smooth floor's"
    );
    assert!(floor_difference(&coated, &mirror) < floor_difference(&plain, &mirror));
}

fn srgb_to_linear(byte: u8) -> f32 {
    let v = f32::from(byte) / 255.0;
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}
