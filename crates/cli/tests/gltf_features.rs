//! glTF material and camera features through `glossy render`, each in the main image AND in
//! the floor's reflection. Every test writes its own small glTF (a 20 x 20 m floor at y = 0
//! plus the object under test), renders it at 128x96 in mirror mode with the floor's own
//! colour off (so below the horizon only the reflection shows, on black) and reads pixels at
//! the projections of known world points and of their mirror images (y -> -y).

use glam::{Mat4, Vec3};
use image::RgbImage;
use serde_json::json;
use std::path::Path;

mod common;
use common::{errors, glossy, temp_dir};

#[path = "../../scene/tests/support/gltf_doc.rs"]
mod gltf_doc;
use gltf_doc::{write_png, Doc};

const SIZE: (u32, u32) = (128, 96);
const EYE: Vec3 = Vec3::new(0.0, 0.8, 5.0);
const TARGET: Vec3 = Vec3::new(0.0, 0.2, 0.0);
const FOV_DEG: f32 = 50.0;

/// A document with the floor: a dark quad at y = 0, facing up.
fn with_floor() -> Doc {
    let mut doc = Doc::default();
    let floor = doc.material(json!({
        "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.1, 0.1, 1], "roughnessFactor": 0.3, "metallicFactor": 0.0}
    }));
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
    doc
}

/// A vertical quad facing +z at depth `z`, x in `x`, y in `y`, uv (0, 0) at the top left.
fn wall(
    doc: &mut Doc,
    x: [f32; 2],
    y: [f32; 2],
    z: f32,
    uv_u: [f32; 2],
    material: Option<usize>,
) -> usize {
    doc.quad(
        [
            [x[0], y[0], z],
            [x[1], y[0], z],
            [x[1], y[1], z],
            [x[0], y[1], z],
        ],
        [
            [uv_u[0], 1.0],
            [uv_u[1], 1.0],
            [uv_u[1], 0.0],
            [uv_u[0], 0.0],
        ],
        material,
        json!({}),
    )
}

/// Renders `scene` with the test camera (or the flags in `extra`), asserting success.
fn render(dir: &Path, name: &str, scene: &Path, extra: &[&str]) -> (RgbImage, Vec<String>) {
    let out = dir.join(format!("{name}.png"));
    let size = format!("{}x{}", SIZE.0, SIZE.1);
    let eye = format!("{},{},{}", EYE.x, EYE.y, EYE.z);
    let target = format!("{},{},{}", TARGET.x, TARGET.y, TARGET.z);
    let fov = FOV_DEG.to_string();
    let mut args = vec![
        "render",
        // What the file draws, on the plain background (the default studio environment would
        // add its own light to the floor and the sky).
        "--environment",
        "none",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--size",
        &size,
        "--mode",
        "mirror",
        "--floor-texture",
        "off",
    ];
    if !extra.contains(&"--view") {
        args.extend_from_slice(&["--eye", &eye, "--target", &target, "--fov-deg", &fov]);
    }
    if !extra.contains(&"--shading") {
        args.extend_from_slice(&["--shading", "unlit"]);
    }
    args.extend_from_slice(extra);
    let output = glossy(&args);
    let lines = errors(&output);
    assert!(output.status.success(), "{name}: {lines:?}");
    (image::open(&out).unwrap().to_rgb8(), lines)
}

/// The pixel (column, row) where the test camera (perspective) sees `p`.
fn project(p: Vec3) -> (u32, u32) {
    let aspect = SIZE.0 as f32 / SIZE.1 as f32;
    let clip_from_world = Mat4::perspective_rh(FOV_DEG.to_radians(), aspect, 0.05, 500.0)
        * Mat4::look_at_rh(EYE, TARGET, Vec3::Y);
    to_pixel(clip_from_world.project_point3(p))
}

fn to_pixel(ndc: Vec3) -> (u32, u32) {
    let x = ((ndc.x + 1.0) * 0.5 * SIZE.0 as f32) as u32;
    let y = ((1.0 - ndc.y) * 0.5 * SIZE.1 as f32) as u32;
    (x.min(SIZE.0 - 1), y.min(SIZE.1 - 1))
}

fn mirrored(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.y, p.z)
}

fn at(image: &RgbImage, p: (u32, u32)) -> [u8; 3] {
    image.get_pixel(p.0, p.1).0
}

/// Which of red, green, blue clearly dominates `c` (by 40 levels), if one does.
fn dominant(c: [u8; 3]) -> Option<usize> {
    (0..3).find(|&k| (0..3).all(|j| j == k || i32::from(c[k]) > i32::from(c[j]) + 40))
}

fn red(c: [u8; 3]) -> bool {
    dominant(c) == Some(0)
}

fn blue(c: [u8; 3]) -> bool {
    dominant(c) == Some(2)
}

const NEAREST_REPEAT: u32 = 10497;
const NEAREST: u32 = 9728;
const LINEAR: u32 = 9729;

/// A MASKed quad whose alpha is a 4x4 checker (colour red everywhere, cutoff 0.5): every
/// opaque cell is red and every cut-out shows what is behind (the background above the floor,
/// black in the reflection), at the cell centres in the image and at their mirror images in
/// the reflection. The same file in OPAQUE mode is red in every cell.
#[test]
fn alpha_mask_cuts_out_in_the_image_and_in_the_reflection() {
    let dir = temp_dir("gltf_feature_mask");
    let mut texels = Vec::new();
    for j in 0..4 {
        for i in 0..4 {
            let a = if (i + j) % 2 == 0 { 255 } else { 0 };
            texels.push([230, 20, 20, a]);
        }
    }
    write_png(&dir.join("checker.png"), 4, 4, &texels);
    for (mode, masked) in [("MASK", true), ("OPAQUE", false)] {
        let mut doc = with_floor();
        let texture = doc.texture(
            "checker.png",
            Some(json!({"magFilter": NEAREST, "minFilter": NEAREST})),
        );
        let material = doc.material(json!({
            "alphaMode": mode, "alphaCutoff": 0.5,
            "pbrMetallicRoughness": {"baseColorTexture": {"index": texture}}
        }));
        wall(
            &mut doc,
            [-1.0, 1.0],
            [0.2, 1.2],
            0.0,
            [0.0, 1.0],
            Some(material),
        );
        let scene = doc.write(&dir, mode);
        let (image, _) = render(&dir, mode, &scene, &[]);
        for j in 0..4 {
            for i in 0..4 {
                let p = Vec3::new(
                    -1.0 + 2.0 * (i as f32 + 0.5) / 4.0,
                    1.2 - (j as f32 + 0.5) / 4.0,
                    0.0,
                );
                let opaque = !masked || (i + j) % 2 == 0;
                let main = at(&image, project(p));
                let mirror = at(&image, project(mirrored(p)));
                assert_eq!(
                    red(main),
                    opaque,
                    "{mode} cell ({i}, {j}) in the image: {main:?}"
                );
                assert_eq!(
                    red(mirror),
                    opaque,
                    "{mode} cell ({i}, {j}) in the reflection: {mirror:?}"
                );
            }
        }
    }
}

/// BLEND: a half-transparent green quad over the background is neither the opaque green nor
/// the background, in the image and (over the black floor) in the reflection; the file gets
/// one warning describing the approximation. Two overlapping half-transparent quads, the red
/// one in front but listed first in the file, come out sorted back to front: where they
/// overlap red dominates blue, in the image and in the reflection.
#[test]
fn alpha_blend_mixes_and_sorts_back_to_front() {
    let dir = temp_dir("gltf_feature_blend");
    let centre = Vec3::new(0.0, 0.7, 0.0);
    let mut renders = Vec::new();
    for (mode, alpha) in [("BLEND", 0.5), ("OPAQUE", 1.0)] {
        let mut doc = with_floor();
        let material = doc.material(json!({
            "alphaMode": mode,
            "pbrMetallicRoughness": {"baseColorFactor": [0.0, 1.0, 0.0, alpha]}
        }));
        wall(
            &mut doc,
            [-1.0, 1.0],
            [0.2, 1.2],
            0.0,
            [0.0, 1.0],
            Some(material),
        );
        let scene = doc.write(&dir, mode);
        let (image, lines) = render(&dir, mode, &scene, &[]);
        let approximations = lines
            .iter()
            .filter(|l| l.starts_with("warning: ") && l.contains("BLEND is approximated"))
            .count();
        assert_eq!(approximations, usize::from(mode == "BLEND"), "{lines:?}");
        renders.push(image);
    }
    let (blend, opaque) = (&renders[0], &renders[1]);
    let (main, mirror) = (project(centre), project(mirrored(centre)));
    // As i32: the sums below would overflow u8.
    let background = at(blend, (2, 2)).map(i32::from);
    let [b, o] = [at(blend, main), at(opaque, main)].map(|c| c.map(i32::from));
    assert!(
        b[1] > background[1] || b[0] + 30 < background[0],
        "{b:?} vs {background:?}"
    );
    assert!(
        b[0] > o[0] + 30 && b[2] > o[2] + 30,
        "blended {b:?}, opaque {o:?}"
    );
    let [b, o] = [at(blend, mirror), at(opaque, mirror)].map(|c| c.map(i32::from));
    assert!(
        b[1] > 40 && b[1] + 30 < o[1],
        "reflection: blended {b:?}, opaque {o:?}"
    );

    let mut doc = with_floor();
    let red = doc.material(json!({"alphaMode": "BLEND",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 0.5]}}));
    let blue = doc.material(json!({"alphaMode": "BLEND",
        "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 1.0, 0.5]}}));
    wall(
        &mut doc,
        [-1.0, 0.5],
        [0.2, 1.2],
        0.0,
        [0.0, 1.0],
        Some(red),
    );
    wall(
        &mut doc,
        [-0.5, 1.0],
        [0.2, 1.2],
        -0.5,
        [0.0, 1.0],
        Some(blue),
    );
    let scene = doc.write(&dir, "sorted");
    let (image, _) = render(&dir, "sorted", &scene, &[]);
    let overlap = Vec3::new(0.0, 0.7, 0.0);
    for (what, p) in [("image", overlap), ("reflection", mirrored(overlap))] {
        let c = at(&image, project(p)).map(i32::from);
        assert!(
            c[0] > c[2] + 20,
            "{what}: overlap {c:?} is not red over blue"
        );
    }
}

/// `COLOR_0` as float RGB, normalized u8 RGBA and normalized u16 RGB on a white triangle:
/// near each corner the corner's colour (red, green, blue) dominates, in the image and in
/// the reflection.
#[test]
fn vertex_colours_show_in_the_image_and_in_the_reflection() {
    let dir = temp_dir("gltf_feature_colors");
    let corners = [[-1.0f32, 0.2, 0.0], [1.0, 0.2, 0.0], [0.0, 1.4, 0.0]];
    for variant in ["float_rgb", "unorm8_rgba", "unorm16_rgb"] {
        let mut doc = with_floor();
        let colors = match variant {
            "float_rgb" => doc.floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "VEC3", 3),
            "unorm8_rgba" => {
                doc.unorm8(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255], "VEC4", 4)
            }
            _ => doc.unorm16(&[65535, 0, 0, 0, 65535, 0, 0, 0, 65535], "VEC3", 3),
        };
        let position = doc.positions(&corners);
        let indices = doc.indices(&[0, 1, 2]);
        doc.meshes.push(json!({"primitives": [{
            "attributes": {"POSITION": position, "COLOR_0": colors}, "indices": indices
        }]}));
        doc.nodes.push(json!({"mesh": doc.meshes.len() - 1}));
        let scene = doc.write(&dir, variant);
        let (image, _) = render(&dir, variant, &scene, &[]);
        let centroid = corners.iter().map(|&c| Vec3::from(c)).sum::<Vec3>() / 3.0;
        for (k, &corner) in corners.iter().enumerate() {
            let p = centroid + 0.7 * (Vec3::from(corner) - centroid);
            for (what, q) in [("image", p), ("reflection", mirrored(p))] {
                let c = at(&image, project(q));
                assert_eq!(
                    dominant(c),
                    Some(k),
                    "{variant} corner {k} in the {what}: {c:?}"
                );
            }
        }
    }
}

/// Sampler wrap modes on a quad whose u runs from -0.5 to 2.5, textured with two texels (red,
/// blue) and nearest filtering: at u = -0.25, 1.25, 1.75 REPEAT gives blue, red, blue,
/// CLAMP_TO_EDGE red, blue, blue and MIRRORED_REPEAT red, blue, red, in the image and in the
/// reflection. Along the middle row, LINEAR magnification blends the texels (purple pixels)
/// where NEAREST shows none.
#[test]
fn sampler_wrap_and_filter_modes_are_honoured() {
    let dir = temp_dir("gltf_feature_wrap");
    write_png(
        &dir.join("rb.png"),
        2,
        1,
        &[[255, 0, 0, 255], [0, 0, 255, 255]],
    );
    let samples = [-0.25f32, 1.25, 1.75];
    for (wrap, name, expected) in [
        (NEAREST_REPEAT, "repeat", [false, true, false]),
        (33071, "clamp", [true, false, false]),
        (33648, "mirrored", [true, false, true]),
    ] {
        let mut doc = with_floor();
        let texture = doc.texture(
            "rb.png",
            Some(json!({"magFilter": NEAREST, "minFilter": NEAREST, "wrapS": wrap, "wrapT": wrap})),
        );
        let material =
            doc.material(json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": texture}}}));
        wall(
            &mut doc,
            [-1.5, 1.5],
            [0.2, 1.2],
            0.0,
            [-0.5, 2.5],
            Some(material),
        );
        let scene = doc.write(&dir, name);
        let (image, _) = render(&dir, name, &scene, &[]);
        for (u, is_red) in samples.iter().zip(expected) {
            let p = Vec3::new(u - 1.0, 0.7, 0.0);
            for (what, q) in [("image", p), ("reflection", mirrored(p))] {
                let c = at(&image, project(q));
                let colour = if is_red { red(c) } else { blue(c) };
                assert!(
                    colour,
                    "{name} at u = {u} in the {what}: {c:?}, expected red {is_red}"
                );
            }
        }
    }
    let mut mixed = Vec::new();
    for (filter, name) in [(NEAREST, "nearest"), (LINEAR, "linear")] {
        let mut doc = with_floor();
        let texture = doc.texture(
            "rb.png",
            Some(json!({"magFilter": filter, "minFilter": filter})),
        );
        let material =
            doc.material(json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": texture}}}));
        wall(
            &mut doc,
            [-1.5, 1.5],
            [0.2, 1.2],
            0.0,
            [0.0, 1.0],
            Some(material),
        );
        let scene = doc.write(&dir, name);
        let (image, _) = render(&dir, name, &scene, &[]);
        let row = project(Vec3::new(0.0, 0.7, 0.0)).1;
        let purple = (0..SIZE.0)
            .filter(|&x| {
                let c = image.get_pixel(x, row).0;
                c[0] > 60 && c[2] > 60 && c[1] < 60
            })
            .count();
        mixed.push(purple);
    }
    assert!(
        mixed[0] <= 1 && mixed[1] >= 6,
        "purple pixels nearest, linear: {mixed:?}"
    );
}

/// Emission is added unlit: a black lit quad stays dark without emission, is orange with
/// emissiveFactor (1, 0.5, 0), and the same orange with (0.5, 0.25, 0) and
/// KHR_materials_emissive_strength 2; an emissive texture (white | black) lights only its
/// white half. Each in the image and in the reflection.
#[test]
fn emission_is_added_unlit_with_factor_texture_and_strength() {
    let dir = temp_dir("gltf_feature_emissive");
    write_png(
        &dir.join("wb.png"),
        2,
        1,
        &[[255, 255, 255, 255], [0, 0, 0, 255]],
    );
    let centre = Vec3::new(0.0, 0.7, 0.0);
    let mut centres = Vec::new();
    for name in ["none", "factor", "strength", "texture"] {
        let mut doc = with_floor();
        let mut material = json!({"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]}});
        match name {
            "factor" => material["emissiveFactor"] = json!([1.0, 0.5, 0.0]),
            "strength" => {
                material["emissiveFactor"] = json!([0.5, 0.25, 0.0]);
                material["extensions"] =
                    json!({"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}});
                doc.extensions_used
                    .push("KHR_materials_emissive_strength".into());
            }
            "texture" => {
                let texture = doc.texture(
                    "wb.png",
                    Some(json!({"magFilter": NEAREST, "minFilter": NEAREST})),
                );
                material["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
                material["emissiveTexture"] = json!({"index": texture});
            }
            _ => {}
        }
        let material = doc.material(material);
        wall(
            &mut doc,
            [-1.0, 1.0],
            [0.2, 1.2],
            0.0,
            [0.0, 1.0],
            Some(material),
        );
        let scene = doc.write(&dir, name);
        let (image, _) = render(&dir, name, &scene, &["--shading", "lit"]);
        for (what, p) in [("image", centre), ("reflection", mirrored(centre))] {
            let left = at(&image, project(p - Vec3::X * 0.5));
            let right = at(&image, project(p + Vec3::X * 0.5));
            match name {
                "none" => assert!(
                    left.iter().chain(&right).all(|&c| c < 40),
                    "{name} {what}: {left:?}"
                ),
                "texture" => {
                    assert!(
                        left.iter().all(|&c| c > 120),
                        "{name} {what}: white half {left:?}"
                    );
                    assert!(
                        right.iter().all(|&c| c < 40),
                        "{name} {what}: black half {right:?}"
                    );
                }
                _ => {
                    assert!(
                        left[0] > 150
                            && left[1] > 60
                            && u16::from(left[1]) + 30 < u16::from(left[0])
                            && left[2] < 40,
                        "{name} {what}: {left:?} is not orange"
                    );
                }
            }
        }
        centres.push(at(&image, project(centre)));
    }
    let (factor, strength) = (centres[1], centres[2]);
    assert!(
        factor
            .iter()
            .zip(&strength)
            .all(|(a, b)| a.abs_diff(*b) <= 3),
        "factor {factor:?} vs factor x strength {strength:?}"
    );
}

/// KHR_texture_transform on a red | blue texture (nearest) over a quad with u from 0 to 1,
/// sampled at u = 0.25 and 0.75: without a transform red, blue; offset 0.5: blue, red;
/// scale 0.5: red, red; rotation pi: blue, red; a texCoord override to TEXCOORD_1 (which runs
/// u backwards): blue, red. The extension listed as required loads. Image and reflection.
#[test]
fn texture_transform_offsets_scales_rotates_and_overrides_the_uv_set() {
    let dir = temp_dir("gltf_feature_transform");
    write_png(
        &dir.join("rb.png"),
        2,
        1,
        &[[255, 0, 0, 255], [0, 0, 255, 255]],
    );
    for (name, transform, expected) in [
        ("none", None, [true, false]),
        ("offset", Some(json!({"offset": [0.5, 0.0]})), [false, true]),
        ("scale", Some(json!({"scale": [0.5, 1.0]})), [true, true]),
        (
            "rotation",
            Some(json!({"rotation": std::f32::consts::PI})),
            [false, true],
        ),
        ("texcoord", Some(json!({"texCoord": 1})), [false, true]),
    ] {
        let mut doc = with_floor();
        let texture = doc.texture(
            "rb.png",
            Some(json!({"magFilter": NEAREST, "minFilter": NEAREST})),
        );
        let mut info = json!({"index": texture});
        if let Some(transform) = transform {
            info["extensions"] = json!({"KHR_texture_transform": transform});
            doc.extensions_used.push("KHR_texture_transform".into());
            doc.extensions_required.push("KHR_texture_transform".into());
        }
        let material = doc.material(json!({"pbrMetallicRoughness": {"baseColorTexture": info}}));
        let uv1 = doc.floats(&[1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0], "VEC2", 2);
        doc.quad(
            [
                [-1.0, 0.2, 0.0],
                [1.0, 0.2, 0.0],
                [1.0, 1.2, 0.0],
                [-1.0, 1.2, 0.0],
            ],
            [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
            Some(material),
            json!({"TEXCOORD_1": uv1}),
        );
        let scene = doc.write(&dir, name);
        let (image, lines) = render(&dir, name, &scene, &[]);
        assert!(
            !lines.iter().any(|l| l.contains("KHR_texture_transform")),
            "{name}: {lines:?}"
        );
        for (x, is_red) in [-0.5f32, 0.5].into_iter().zip(expected) {
            let p = Vec3::new(x, 0.7, 0.0);
            for (what, q) in [("image", p), ("reflection", mirrored(p))] {
                let c = at(&image, project(q));
                let colour = if is_red { red(c) } else { blue(c) };
                assert!(
                    colour,
                    "{name} at x = {x} in the {what}: {c:?}, expected red {is_red}"
                );
            }
        }
    }
}

/// An orthographic file camera (`--view gltf:0`, ymag 1.2) looking down at two equal red
/// quads 4 m apart in depth: both are equally wide in the image (parallel projection), where
/// a perspective camera at the same place makes the far one narrower; and the reflection of
/// each is under it, where the orthographic projection of its mirror image says, with clip
/// distances and with the oblique near plane.
#[test]
fn orthographic_cameras_project_parallel_and_reflect_under_the_object() {
    let dir = temp_dir("gltf_feature_ortho");
    let eye = Vec3::new(0.0, 2.5, 6.0);
    let angle = -(2.5f32 / 6.0).atan();
    let rotation = [(angle / 2.0).sin(), 0.0, 0.0, (angle / 2.0).cos()];
    let quads = [([-1.2f32, -0.4], 0.0f32), ([0.4, 1.2], -4.0)];
    let mut widths = Vec::new();
    for camera in [
        json!({"type": "orthographic", "orthographic": {"xmag": 1.6, "ymag": 1.2, "znear": 0.05, "zfar": 100.0}}),
        json!({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05}}),
    ] {
        let ortho = camera["type"] == "orthographic";
        let mut doc = with_floor();
        let material = doc
            .material(json!({"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.05, 0.05, 1]}}));
        for (x, z) in quads {
            wall(&mut doc, x, [0.2, 1.2], z, [0.0, 1.0], Some(material));
        }
        doc.cameras.push(camera);
        doc.nodes
            .push(json!({"camera": 0, "translation": eye.to_array(), "rotation": rotation}));
        let name = if ortho { "ortho" } else { "perspective" };
        let scene = doc.write(&dir, name);
        let clips: &[&str] = if ortho {
            &["auto", "oblique"]
        } else {
            &["auto"]
        };
        for clip in clips {
            let (image, _) = render(&dir, name, &scene, &["--view", "gltf:0", "--clip", clip]);
            let forward =
                Mat4::from_quat(glam::Quat::from_array(rotation)).transform_vector3(-Vec3::Z);
            let aspect = SIZE.0 as f32 / SIZE.1 as f32;
            let projection = if ortho {
                Mat4::orthographic_rh(-1.2 * aspect, 1.2 * aspect, -1.2, 1.2, 0.05, 500.0)
            } else {
                Mat4::perspective_rh(0.8, aspect, 0.05, 500.0)
            };
            let clip_from_world = projection * Mat4::look_at_rh(eye, eye + forward, Vec3::Y);
            let pixel = |p: Vec3| to_pixel(clip_from_world.project_point3(p));
            let mut quad_widths = Vec::new();
            for (x, z) in quads {
                let centre = Vec3::new(0.5 * (x[0] + x[1]), 0.7, z);
                let (_, row) = pixel(centre);
                let width = (0..SIZE.0)
                    .filter(|&c| {
                        let in_half = (c < SIZE.0 / 2) == (x[0] < 0.0);
                        in_half && red(image.get_pixel(c, row).0)
                    })
                    .count();
                quad_widths.push(width as i32);
                if ortho {
                    let below = at(&image, pixel(mirrored(centre)));
                    assert!(
                        red(below),
                        "{clip}: no reflection under the quad at z = {z}: {below:?}"
                    );
                    let beside = at(
                        &image,
                        pixel(mirrored(centre) + Vec3::X * 0.6 * x[0].signum()),
                    );
                    assert!(
                        !red(beside),
                        "{clip}: reflection beside the quad at z = {z}: {beside:?}"
                    );
                }
            }
            widths.push((name, quad_widths));
        }
    }
    for (name, w) in &widths {
        assert!(w[0] > 10 && w[1] > 5, "{name}: quads too small: {w:?}");
        if *name == "ortho" {
            assert!((w[0] - w[1]).abs() <= 1, "ortho widths differ: {w:?}");
        } else {
            assert!(
                w[0] - w[1] >= 4,
                "perspective: the far quad is not narrower: {w:?}"
            );
        }
    }
}

/// What the renderer does not do is named in one warning per file: an occlusion texture, a
/// double-sided material and an unknown extension all appear in the single
/// `not supported and ignored` line.
#[test]
fn unsupported_features_are_named_in_one_warning() {
    let dir = temp_dir("gltf_feature_unsupported");
    write_png(&dir.join("n.png"), 1, 1, &[[128, 128, 255, 255]]);
    let mut doc = with_floor();
    let texture = doc.texture("n.png", None);
    let material =
        doc.material(json!({"doubleSided": true, "occlusionTexture": {"index": texture}}));
    wall(
        &mut doc,
        [-1.0, 1.0],
        [0.2, 1.2],
        0.0,
        [0.0, 1.0],
        Some(material),
    );
    doc.extensions_used.push("KHR_materials_sheen".into());
    let scene = doc.write(&dir, "unsupported");
    let (_, lines) = render(&dir, "unsupported", &scene, &[]);
    let unsupported: Vec<_> = lines
        .iter()
        .filter(|l| l.starts_with("warning: ") && l.contains("not supported"))
        .collect();
    assert_eq!(unsupported.len(), 1, "{lines:?}");
    for what in ["occlusion textures", "doubleSided", "KHR_materials_sheen"] {
        assert!(unsupported[0].contains(what), "{what}: {}", unsupported[0]);
    }
}

/// `glossy export` bakes what a plain mesh can hold: the texture transform into the PLY's
/// UVs and vertex colours as `r g b a` properties; emission and alpha mode are material
/// entries in scene.json, and the floor's glTF PBR factors are recorded.
#[test]
fn export_bakes_uv_transforms_and_vertex_colours_and_records_emission() {
    let dir = temp_dir("gltf_feature_export");
    write_png(
        &dir.join("rb.png"),
        2,
        1,
        &[[255, 0, 0, 255], [0, 0, 255, 255]],
    );
    let mut doc = with_floor();
    let texture = doc.texture("rb.png", None);
    let material = doc.material(json!({
        "alphaMode": "MASK", "alphaCutoff": 0.25, "emissiveFactor": [0.5, 0.25, 0.0],
        "pbrMetallicRoughness": {"baseColorTexture": {"index": texture,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0], "scale": [2.0, 1.0]}}}}
    }));
    doc.extensions_used.push("KHR_texture_transform".into());
    let colors = doc.floats(
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
        "VEC3",
        3,
    );
    doc.quad(
        [
            [-1.0, 0.2, 0.0],
            [1.0, 0.2, 0.0],
            [1.0, 1.2, 0.0],
            [-1.0, 1.2, 0.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        Some(material),
        json!({"COLOR_0": colors}),
    );
    let scene = doc.write(&dir, "export");
    let out = dir.join("out");
    let output = glossy(&[
        "export",
        // What the file draws, on the plain background (the default studio environment would
        // add its own light to the floor and the sky).
        "--environment",
        "none",
        "--scene",
        scene.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    let materials = json["materials"].as_array().unwrap();
    let m = materials
        .iter()
        .find(|m| m["alpha_mode"] == "mask")
        .expect("the masked material");
    assert_eq!(m["alpha_cutoff"], 0.25);
    assert_eq!(m["emissive_factor"], json!([0.5, 0.25, 0.0]));
    let floor = &json["floor"]["pbr"];
    assert!(
        (floor["perceptual_roughness"].as_f64().unwrap() - 0.3).abs() < 1e-6,
        "{floor}"
    );
    let mesh = json["meshes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["vertex_colors"] == true)
        .expect("a mesh with vertex colours");
    let ply = std::fs::read(out.join(mesh["file"].as_str().unwrap())).unwrap();
    let text = String::from_utf8_lossy(&ply);
    let end = text.find("end_header\n").unwrap() + "end_header\n".len();
    assert!(
        text[..end].contains("property float r\n") && text[..end].contains("property float a\n")
    );
    // 12 floats per vertex: x y z nx ny nz u v r g b a; the first vertex had uv (0, 1),
    // now (0 * 2 + 0.5, 1), and colour red.
    let f = |k: usize| f32::from_le_bytes(ply[end + 4 * k..end + 4 * k + 4].try_into().unwrap());
    let (u, v) = (f(6), f(7));
    assert!(
        (u - 0.5).abs() < 1e-5 && (v - 1.0).abs() < 1e-5,
        "uv ({u}, {v})"
    );
    assert_eq!([f(8), f(9), f(10), f(11)], [1.0, 0.0, 0.0, 1.0]);
}

/// The GGX model takes the glTF floor's own `pbrMetallicRoughness` where no flag sets it: a
/// floor of roughnessFactor 0.5 and metallicFactor 0.25 renders (per `--stats`) at GGX alpha
/// 0.25 (perceptual squared) and metallic 0.25, and `glossy export` records the same in its
/// render options; `--roughness 0.1 --metallic 0` override both; a file without a floor of its
/// own (an added ground plane) keeps the defaults, 0.05 and 0.
#[test]
fn the_gltf_floor_sets_the_ggx_roughness_and_metallic_unless_flags_do() {
    let dir = temp_dir("gltf_feature_floor_pbr");
    let stats = |name: &str, scene: &Path, extra: &[&str]| {
        let out = dir.join(format!("{name}.png"));
        let stats = dir.join(format!("{name}.json"));
        let mut args = vec![
            "render",
            // What the file draws, on the plain background (the default studio environment would
            // add its own light to the floor and the sky).
            "--environment",
            "none",
            "--scene",
            scene.to_str().unwrap(),
            "--size",
            "64x48",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let output = glossy(&args);
        assert!(output.status.success(), "{name}: {:?}", errors(&output));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (
            json["roughness"].as_f64().expect("roughness in the stats"),
            json["metallic"].as_f64().expect("metallic in the stats"),
        )
    };
    let close = |(r, m): (f64, f64), want: (f64, f64), what: &str| {
        assert!(
            (r - want.0).abs() < 1e-6 && (m - want.1).abs() < 1e-6,
            "{what}: roughness {r}, metallic {m}, want {want:?}"
        );
    };

    let mut doc = Doc::default();
    let floor = doc.material(json!({"pbrMetallicRoughness": {
        "baseColorFactor": [0.2, 0.4, 0.6, 1], "roughnessFactor": 0.5, "metallicFactor": 0.25}}));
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
    wall(&mut doc, [-1.0, 1.0], [0.2, 1.2], 0.0, [0.0, 1.0], None);
    let with_floor = doc.write(&dir, "floor");
    close(
        stats("from_file", &with_floor, &[]),
        (0.25, 0.25),
        "the file's floor",
    );
    close(
        stats(
            "flags",
            &with_floor,
            &["--roughness", "0.1", "--metallic", "0"],
        ),
        (0.1, 0.0),
        "flags over the file",
    );

    let out = dir.join("export");
    let output = glossy(&[
        "export",
        // What the file draws, on the plain background (the default studio environment would
        // add its own light to the floor and the sky).
        "--environment",
        "none",
        "--scene",
        with_floor.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("scene.json")).unwrap()).unwrap();
    let render = &json["render"];
    close(
        (
            render["roughness"].as_f64().unwrap(),
            render["metallic"].as_f64().unwrap(),
        ),
        (0.25, 0.25),
        "export",
    );

    let mut doc = Doc::default();
    wall(&mut doc, [-1.0, 1.0], [0.2, 1.2], 0.0, [0.0, 1.0], None);
    let no_floor = doc.write(&dir, "no_floor");
    close(
        stats("ground", &no_floor, &[]),
        (0.05, 0.0),
        "added ground plane",
    );
}
