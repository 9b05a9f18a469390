//! Containment of buffer and image URIs: a glTF file reads files only from its own folder and
//! its subfolders, judged after `..` and symlinks are resolved. Each test writes a small
//! one-triangle file whose buffer (or image) URI is the case under test, beside an `outside`
//! folder holding the same bytes, so a refused URI would otherwise load.

use glossy_scene::gltf::{load, GltfError, GltfOptions};
use std::path::{Path, PathBuf};

/// The bytes of one triangle's positions (unit right triangle in the xz plane).
fn triangle_bytes() -> Vec<u8> {
    [0.0f32, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect()
}

/// A glTF document with one triangle whose buffer is `uri` (and, with `image_uri`, a base
/// colour texture read from that URI).
fn gltf_json(uri: &str, image_uri: Option<&str>) -> String {
    let material = match image_uri {
        Some(image) => format!(
            r#","materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
            "textures":[{{"source":0}}],"images":[{{"uri":"{image}"}}]"#
        ),
        None => String::new(),
    };
    let primitive_material = if image_uri.is_some() {
        r#","material":0"#
    } else {
        ""
    };
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}{primitive_material}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"byteLength":36,"uri":"{uri}"}}]{material}}}"#
    )
}

/// A fresh tree: `root/model/` (where the glTF goes) with `sub/tri.bin`, `with space.bin`
/// and `tex.png`; `root/outside/` with `tri.bin` and `tex.png`; and in `model/` the symlinks
/// `link_out.bin` -> `../outside/tri.bin` and `linkdir` -> `../outside`.
fn tree(name: &str) -> (PathBuf, PathBuf) {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&root);
    let model = root.join("model");
    let outside = root.join("outside");
    std::fs::create_dir_all(model.join("sub")).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    let png = {
        let mut bytes = Vec::new();
        image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 10, 10, 255]))
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        bytes
    };
    for dir in [&model, &outside] {
        std::fs::write(dir.join("tex.png"), &png).unwrap();
    }
    std::fs::write(model.join("sub/tri.bin"), triangle_bytes()).unwrap();
    std::fs::write(model.join("with space.bin"), triangle_bytes()).unwrap();
    std::fs::write(outside.join("tri.bin"), triangle_bytes()).unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("../outside/tri.bin", model.join("link_out.bin")).unwrap();
        std::os::unix::fs::symlink("../outside", model.join("linkdir")).unwrap();
        std::os::unix::fs::symlink("sub/tri.bin", model.join("link_in.bin")).unwrap();
    }
    (model, outside)
}

fn load_with(model: &Path, json: &str, allow_outside_uris: bool) -> Result<usize, GltfError> {
    let file = model.join("model.gltf");
    std::fs::write(&file, json).unwrap();
    let options = GltfOptions {
        allow_outside_uris,
        ..GltfOptions::default()
    };
    load(&file, &options).map(|l| l.scene.triangle_count())
}

#[test]
fn uris_inside_the_folder_load() {
    let (model, _) = tree("containment_inside");
    let mut inside = vec![
        "sub/tri.bin",
        "with%20space.bin",
        "./sub/tri.bin",
        // Down and back up again stays inside.
        "sub/..//with%20space.bin",
        // Percent-encoded letters and separators decode like any other.
        "sub%2Ftri.bin",
    ];
    if cfg!(unix) {
        // A symlink that stays inside is fine.
        inside.push("link_in.bin");
    }
    for uri in inside {
        let triangles = load_with(&model, &gltf_json(uri, None), false)
            .unwrap_or_else(|e| panic!("{uri}: {e}"));
        assert_eq!(triangles, 1, "{uri}");
    }
    // An image inside the folder loads as a texture.
    let file = model.join("model.gltf");
    std::fs::write(&file, gltf_json("sub/tri.bin", Some("tex.png"))).unwrap();
    let loaded = load(&file, &GltfOptions::default()).unwrap();
    assert_eq!(loaded.scene.textures.len(), 1);
}

#[test]
fn escaping_uris_are_refused_naming_the_uri_and_allowed_with_the_option() {
    let (model, outside) = tree("containment_escape");
    let absolute = outside.join("tri.bin").display().to_string();
    let mut escaping = vec![
        (absolute.as_str(), "absolute"),
        ("../outside/tri.bin", "climb"),
        ("sub/../../outside/tri.bin", "climb"),
        // `%2e%2e` is `..` once decoded, and must not slip past the check.
        ("%2e%2e/outside/tri.bin", "climb"),
        ("%2E%2E%2Foutside%2Ftri.bin", "climb"),
    ];
    if cfg!(unix) {
        escaping.push(("link_out.bin", "symlink"));
        escaping.push(("linkdir/tri.bin", "symlink"));
    }
    for (uri, why) in escaping {
        let error = load_with(&model, &gltf_json(uri, None), false).unwrap_err();
        assert!(
            matches!(error, GltfError::OutsideFolder { .. }),
            "{uri}: {error}"
        );
        let message = error.to_string();
        assert!(message.contains(&format!("`{uri}`")), "{message}");
        assert!(message.contains("model.gltf"), "{message}");
        assert!(!message.contains('\n'), "one line: {message}");
        let expected = match why {
            "absolute" => "absolute path",
            "climb" => "climb above",
            _ => "symlink",
        };
        assert!(message.contains(expected), "{uri}: {message}");
        // A trusted pipeline may reach outside.
        let triangles = load_with(&model, &gltf_json(uri, None), true)
            .unwrap_or_else(|e| panic!("{uri} with allow_outside_uris: {e}"));
        assert_eq!(triangles, 1, "{uri}");
    }
}

#[test]
fn escaping_image_uris_are_refused_too_and_data_uris_are_unaffected() {
    let (model, _) = tree("containment_image");
    let error = load_with(
        &model,
        &gltf_json("sub/tri.bin", Some("../outside/tex.png")),
        false,
    )
    .unwrap_err();
    assert!(
        matches!(error, GltfError::OutsideFolder { ref uri, .. } if uri == "../outside/tex.png"),
        "{error}"
    );
    assert!(load_with(
        &model,
        &gltf_json("sub/tri.bin", Some("../outside/tex.png")),
        true
    )
    .is_ok());
    // A data URI is not a path at all.
    let data = format!(
        "data:application/octet-stream;base64,{}",
        base64_encode(&triangle_bytes())
    );
    assert_eq!(
        load_with(&model, &gltf_json(&data, None), false).unwrap(),
        1
    );
}

#[test]
fn a_missing_file_inside_is_still_named_as_missing() {
    let (model, _) = tree("containment_missing");
    let error = load_with(&model, &gltf_json("sub/absent.bin", None), false).unwrap_err();
    assert!(matches!(error, GltfError::Io { .. }), "{error}");
    assert!(error.to_string().contains("absent.bin"), "{error}");
}

/// Standard base64 with padding (the test crate has no base64 dependency of its own).
fn base64_encode(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
