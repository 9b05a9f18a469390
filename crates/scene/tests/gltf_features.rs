//! What the importer reads of the glTF features the renderer draws (the pixels are checked
//! by the command line's `tests/gltf_features.rs`): alpha modes, samplers, texture
//! transforms, emission, vertex colours, orthographic cameras, the single warning naming what
//! is unsupported, and the floor's PBR factors that `floor::prepare` exposes.

use glossy_scene::floor::{prepare, FloorOptions};
use glossy_scene::gltf::{load_bytes, GltfOptions, Loaded};
use glossy_scene::{AlphaMode, Filter, FloorPbr, Wrap};
use serde_json::json;
use std::path::Path;

#[path = "support/gltf_doc.rs"]
mod gltf_doc;
use gltf_doc::Doc;

/// A 1x1 PNG as a data URI.
fn png_uri() -> String {
    let mut bytes = Vec::new();
    image::RgbaImage::from_pixel(1, 1, image::Rgba([255, 255, 255, 255]))
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    format!("data:image/png;base64,{}", base64::encode(bytes))
}

fn load(doc: &Doc) -> Loaded {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::encode(&doc.bin)
    );
    load_bytes(
        doc.json(&uri).as_bytes(),
        Path::new("features.gltf"),
        Path::new("."),
        &GltfOptions::default(),
    )
    .unwrap()
}

fn quad(doc: &mut Doc, y: f32, material: Option<usize>) -> usize {
    doc.quad(
        [
            [-1.0, y, 1.0],
            [1.0, y, 1.0],
            [1.0, y, -1.0],
            [-1.0, y, -1.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
        material,
        json!({}),
    )
}

#[test]
fn alpha_modes_samplers_transforms_and_emission_are_read() {
    let mut doc = Doc::default();
    let uri = png_uri();
    let texture = doc.texture(
        &uri,
        Some(json!({"wrapS": 33071, "wrapT": 33648, "magFilter": 9728, "minFilter": 9985})),
    );
    let masked = doc.material(json!({
        "alphaMode": "MASK", "alphaCutoff": 0.3,
        "emissiveFactor": [0.5, 0.25, 1.0],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
        "pbrMetallicRoughness": {"roughnessFactor": 0.2, "metallicFactor": 0.7,
            "baseColorTexture": {"index": texture, "extensions": {"KHR_texture_transform":
                {"offset": [0.5, 0.25], "rotation": 0.0, "scale": [2.0, 3.0], "texCoord": 1}}}}
    }));
    let blended = doc.material(json!({"alphaMode": "BLEND"}));
    doc.extensions_used = vec![
        "KHR_texture_transform".into(),
        "KHR_materials_emissive_strength".into(),
    ];
    doc.extensions_required = vec!["KHR_texture_transform".into()];
    let uv1 = doc.floats(&[0.5; 8], "VEC2", 2);
    doc.quad(
        [
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, 2.0, 0.0],
            [0.0, 2.0, 0.0],
        ],
        [[0.0; 2]; 4],
        Some(masked),
        json!({"TEXCOORD_1": uv1}),
    );
    // Two blended instances: each becomes a mesh of its own, for sorting.
    quad(&mut doc, 3.0, Some(blended));
    quad(&mut doc, 4.0, Some(blended));
    let loaded = load(&doc);
    let scene = &loaded.scene;
    let m = &scene.materials[scene.meshes[0].material];
    assert_eq!(m.alpha_mode, AlphaMode::Mask { cutoff: 0.3 });
    assert_eq!(m.emissive_factor, [2.0, 1.0, 4.0]);
    let pbr = m.metallic_roughness.unwrap();
    assert_eq!((pbr.perceptual_roughness, pbr.metallic), (0.2, 0.7));
    assert_eq!(m.base_color_uv.apply([0.0, 0.0]), [0.5, 0.25]);
    assert_eq!(m.base_color_uv.apply([1.0, 1.0]), [2.5, 3.25]);
    let sampler = m.base_color_sampler;
    assert_eq!(
        (sampler.wrap_u, sampler.wrap_v),
        (Wrap::ClampToEdge, Wrap::MirroredRepeat)
    );
    assert_eq!(sampler.mag_filter, Filter::Nearest);
    assert_eq!(
        (sampler.min_filter, sampler.mipmap_filter),
        (Filter::Linear, Some(Filter::Nearest))
    );
    // texCoord 1 of the transform overrides the info's set 0: the vertices carry TEXCOORD_1.
    assert!(scene.meshes[0].vertices.iter().all(|v| v.uv == [0.5, 0.5]));
    let blended_meshes = scene
        .meshes
        .iter()
        .filter(|mesh| scene.materials[mesh.material].is_blended())
        .count();
    assert_eq!(blended_meshes, 2);
    let blend_warnings = loaded
        .warnings
        .iter()
        .filter(|w| w.contains("BLEND"))
        .count();
    assert_eq!(blend_warnings, 1, "{:?}", loaded.warnings);
    assert!(
        !loaded.warnings.iter().any(|w| w.contains("not supported")),
        "{:?}",
        loaded.warnings
    );
}

#[test]
fn vertex_colours_of_each_encoding_are_read() {
    for encoding in ["float3", "unorm8x4", "unorm16x4"] {
        let mut doc = Doc::default();
        let position = doc.positions(&[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]);
        let color = match encoding {
            "float3" => doc.floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5], "VEC3", 3),
            "unorm8x4" => doc.unorm8(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 128, 51], "VEC4", 4),
            _ => doc.unorm16(
                &[65535, 0, 0, 65535, 0, 65535, 0, 65535, 0, 0, 32768, 13107],
                "VEC4",
                4,
            ),
        };
        doc.meshes.push(
            json!({"primitives": [{"attributes": {"POSITION": position, "COLOR_0": color}}]}),
        );
        doc.nodes.push(json!({"mesh": 0}));
        let loaded = load(&doc);
        let vertices = &loaded.scene.meshes[0].vertices;
        let colors: Vec<[f32; 4]> = vertices.iter().map(|v| v.color_linear()).collect();
        let alpha = if encoding == "float3" { 1.0 } else { 0.2 };
        let expected = [
            [1.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 1.0],
            [0.0, 0.0, 0.5, alpha],
        ];
        for (got, want) in colors.iter().zip(expected) {
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 3e-3, "{encoding}: {got:?} vs {want:?}");
            }
        }
    }
}

#[test]
fn orthographic_cameras_become_views_with_their_height() {
    let mut doc = Doc::default();
    quad(&mut doc, 0.0, None);
    doc.cameras.push(json!({"type": "orthographic",
        "orthographic": {"xmag": 2.0, "ymag": 1.5, "znear": 0.01, "zfar": 50.0}}));
    doc.nodes
        .push(json!({"camera": 0, "translation": [0, 1, 5]}));
    let loaded = load(&doc);
    let view = loaded.scene.view("gltf:0").unwrap();
    assert_eq!(view.ortho_half_height_m, Some(1.5));
    assert_eq!(view.eye, glam::Vec3::new(0.0, 1.0, 5.0));
}

#[test]
fn what_is_unsupported_is_named_in_one_warning() {
    let mut doc = Doc::default();
    let uri = png_uri();
    let texture = doc.texture(&uri, None);
    let material = doc.material(json!({
        "doubleSided": true,
        "normalTexture": {"index": texture},
        "occlusionTexture": {"index": texture},
        "pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": texture}}
    }));
    quad(&mut doc, 0.0, Some(material));
    doc.extensions_used = vec!["KHR_materials_sheen".into(), "EXT_foo".into()];
    let loaded = load(&doc);
    let unsupported: Vec<_> = loaded
        .warnings
        .iter()
        .filter(|w| w.contains("not supported"))
        .collect();
    assert_eq!(unsupported.len(), 1, "{:?}", loaded.warnings);
    for what in [
        "occlusion textures",
        "doubleSided",
        "KHR_materials_sheen",
        "EXT_foo",
    ] {
        assert!(unsupported[0].contains(what), "{what}: {}", unsupported[0]);
    }
    // The metallic-roughness and normal textures are read (a floor's reflection uses them,
    // docs/materials.md).
    assert!(
        !unsupported[0].contains("metallic-roughness"),
        "{}",
        unsupported[0]
    );
    let pbr = loaded.scene.materials[0]
        .metallic_roughness
        .expect("factors");
    assert!(pbr.texture.is_some(), "{pbr:?}");
}

/// The reflector's glTF PBR factors: a file's own floor gives its material's roughness,
/// metallic and base colour factors; a ground plane added under a floorless object gives
/// `None`, and so does the cathedral.
#[test]
fn the_floor_pbr_factors_come_from_the_gltf_floor_only() {
    let mut doc = Doc::default();
    let floor = doc.material(json!({"pbrMetallicRoughness": {
        "baseColorFactor": [0.2, 0.3, 0.4, 1.0], "roughnessFactor": 0.35, "metallicFactor": 0.1}}));
    quad(&mut doc, 0.0, Some(floor));
    let mut loaded = load(&doc);
    prepare(&mut loaded.scene, &FloorOptions::default());
    assert_eq!(
        loaded.scene.floor_pbr(),
        Some(FloorPbr {
            perceptual_roughness: 0.35,
            metallic: 0.1,
            base_color: [0.2, 0.3, 0.4, 1.0],
            metallic_roughness_texture: None,
            normal_texture: None,
            clearcoat: None,
        })
    );

    let mut doc = Doc::default();
    // A box-like object without a floor: a single tilted quad.
    doc.quad(
        [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, -1.0],
            [0.0, 1.0, -1.0],
        ],
        [[0.0; 2]; 4],
        None,
        json!({}),
    );
    let mut loaded = load(&doc);
    prepare(&mut loaded.scene, &FloorOptions::default());
    assert!(!loaded.scene.reflectors.is_empty());
    assert_eq!(loaded.scene.floor_pbr(), None);

    let cathedral = glossy_scene::cathedral::cathedral(&Default::default()).unwrap();
    assert_eq!(cathedral.floor_pbr(), None);
}
