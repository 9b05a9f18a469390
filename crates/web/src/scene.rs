//! The page's scenes: the procedural cathedral (no assets to fetch), or the bytes of a glTF
//! file that was opened or dropped onto the page, with its reflector placed as
//! `glossy render --scene FILE` places it (the auto floor, units normalised, the limits kept).
//!
//! A page has no folder to resolve relative URIs in: a `.gltf` file's separate buffers and
//! images come with it, as the other files opened or dropped together with it (several files,
//! or a folder), and [`gltf_from_files`] embeds each one its JSON names as a `data:` URI before
//! the importer reads it. A URI that none of the files matches is an error naming the URI and
//! what was given; every other problem with the file is glossy-scene's importer's error.

use glossy_reflect::GgxMaterial;
use glossy_scene::floor::{self, FloorOptions};
use glossy_scene::gltf::{GltfError, GltfOptions};
use glossy_scene::{LimitError, Scene, SceneLimits};
use std::path::Path;

/// Errors of building or loading a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneLoadError {
    /// Among the files opened together there is no `.gltf` or `.glb`, or more than one.
    #[error("{reason}; the files given: {given}")]
    MainFile {
        /// What is wrong.
        reason: String,
        /// The files' names, comma-separated.
        given: String,
    },
    /// A buffer or image of the `.gltf` names a file that was not given with it.
    #[error(
        "{file}: {what} refers to `{uri}`, which is not among the files given ({given}); \
         open or drop it together with the .gltf, or the whole folder"
    )]
    MissingFile {
        /// The `.gltf` file.
        file: String,
        /// `buffer N` or `image N`.
        what: String,
        /// The URI as the JSON writes it.
        uri: String,
        /// The files' names, comma-separated.
        given: String,
    },
    /// The cathedral could not be built.
    #[error("building the cathedral: {0}")]
    Cathedral(#[from] glossy_scene::SceneError),
    /// The file is not a glTF file the importer reads (the message names the file).
    #[error(transparent)]
    Gltf(#[from] GltfError),
    /// The scene does not fit the limits of the page or the adapter.
    #[error("scene `{name}` does not fit: {source}")]
    Limits {
        /// The scene.
        name: String,
        /// Which limit.
        source: LimitError,
    },
}

/// A scene ready to upload, and what the page should tell the user about it.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene, with its reflector.
    pub scene: Scene,
    /// Warnings and notes, one sentence each (repairs, ignored features, the floor chosen).
    pub notes: Vec<String>,
}

/// The paper's cathedral at its default detail (40,250 triangles).
pub fn cathedral() -> Result<LoadedScene, SceneLoadError> {
    let scene = glossy_scene::cathedral::cathedral(&Default::default())?;
    Ok(LoadedScene {
        scene,
        notes: Vec::new(),
    })
}

/// The scene of a glTF or GLB file's `bytes` (`name` is the file name, for messages and to
/// tell `.glb` from `.gltf`), kept within `limits`.
pub fn gltf_from_bytes(
    name: &str,
    bytes: &[u8],
    limits: &SceneLimits,
) -> Result<LoadedScene, SceneLoadError> {
    let options = GltfOptions {
        limits: *limits,
        ..GltfOptions::default()
    };
    // No base folder: only data: URIs and GLB chunks resolve.
    let loaded = glossy_scene::gltf::load_bytes(bytes, Path::new(name), Path::new(""), &options)?;
    let mut notes = loaded.warnings;
    let mut scene = loaded.scene;
    notes.extend(floor::normalize_units(&mut scene));
    notes.extend(floor::prepare(&mut scene, &FloorOptions::default()));
    notes.extend(fit(&mut scene, limits)?);
    Ok(LoadedScene { scene, notes })
}

/// A file opened or dropped onto the page: its path relative to the folder dropped (or just
/// its name), and its bytes.
#[derive(Clone, Debug)]
pub struct PageFile {
    /// `folder/model.gltf`, `model.bin`, ...: `/`-separated, as the browser gives it.
    pub path: String,
    /// The file's content.
    pub bytes: Vec<u8>,
}

/// The scene of files opened together: the one `.gltf` or `.glb` among them, with the buffers
/// and images its JSON names taken from the others (matched by their path relative to the
/// `.gltf`'s folder, or by file name where that is unique). Files it does not use get a note.
pub fn gltf_from_files(
    files: &[PageFile],
    limits: &SceneLimits,
) -> Result<LoadedScene, SceneLoadError> {
    let given = || {
        files
            .iter()
            .map(|f| f.path.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let is_model = |f: &&PageFile| {
        let lower = f.path.to_ascii_lowercase();
        lower.ends_with(".gltf") || lower.ends_with(".glb")
    };
    let models: Vec<&PageFile> = files.iter().filter(is_model).collect();
    let main = match models.as_slice() {
        [one] => *one,
        [] => {
            return Err(SceneLoadError::MainFile {
                reason: "no .gltf or .glb file among them".into(),
                given: given(),
            })
        }
        _ => {
            return Err(SceneLoadError::MainFile {
                reason: format!("{} .gltf/.glb files; open one at a time", models.len()),
                given: given(),
            })
        }
    };
    let name = file_name(&main.path);
    let mut used = vec![main.path.as_str()];
    let embedded = if main.path.to_ascii_lowercase().ends_with(".gltf") {
        embed_siblings(main, files, &mut used, &given)?
    } else {
        None
    };
    let bytes = embedded.as_deref().unwrap_or(&main.bytes);
    let mut loaded = gltf_from_bytes(name, bytes, limits)?;
    let unused: Vec<&str> = files
        .iter()
        .map(|f| f.path.as_str())
        .filter(|p| !used.contains(p))
        .collect();
    if !unused.is_empty() {
        loaded.notes.push(format!(
            "{name} does not use {} of the files given: {}",
            unused.len(),
            unused.join(", ")
        ));
    }
    Ok(loaded)
}

/// The `.gltf`'s JSON with every external buffer and image URI replaced by a `data:` URI of
/// the matching file (`None` where the JSON does not parse: the importer then names the
/// problem). `used` gains the files taken.
fn embed_siblings<'a>(
    main: &PageFile,
    files: &'a [PageFile],
    used: &mut Vec<&'a str>,
    given: &dyn Fn() -> String,
) -> Result<Option<Vec<u8>>, SceneLoadError> {
    let Ok(mut json) = serde_json::from_slice::<serde_json::Value>(&main.bytes) else {
        return Ok(None);
    };
    let folder = main.path.rsplit_once('/').map_or("", |(dir, _)| dir);
    for (key, what) in [("buffers", "buffer"), ("images", "image")] {
        let Some(entries) = json.get_mut(key).and_then(|v| v.as_array_mut()) else {
            continue;
        };
        for (index, entry) in entries.iter_mut().enumerate() {
            let Some(uri) = entry.get("uri").and_then(|u| u.as_str()) else {
                continue;
            };
            if uri.starts_with("data:") {
                continue;
            }
            let file =
                find_sibling(files, folder, uri).ok_or_else(|| SceneLoadError::MissingFile {
                    file: main.path.clone(),
                    what: format!("{what} {index}"),
                    uri: uri.to_owned(),
                    given: given(),
                })?;
            used.push(file.path.as_str());
            let data = format!(
                "data:{};base64,{}",
                mime_type(&file.path),
                base64::encode(&file.bytes)
            );
            entry["uri"] = serde_json::Value::String(data);
        }
    }
    // Serialising a Value that was just parsed cannot fail.
    Ok(serde_json::to_vec(&json).ok())
}

/// The file a relative `uri` names: its path under `folder`, else the one file of that name.
fn find_sibling<'a>(files: &'a [PageFile], folder: &str, uri: &str) -> Option<&'a PageFile> {
    let decoded = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
    let relative = decoded.trim_start_matches("./");
    let wanted = match folder {
        "" => relative.to_owned(),
        folder => format!("{folder}/{relative}"),
    };
    if let Some(file) = files.iter().find(|f| f.path == wanted) {
        return Some(file);
    }
    let name = file_name(relative);
    let mut same_name = files.iter().filter(|f| file_name(&f.path) == name);
    match (same_name.next(), same_name.next()) {
        (Some(file), None) => Some(file),
        _ => None,
    }
}

fn file_name(path: &str) -> &str {
    path.rsplit_once('/').map_or(path, |(_, name)| name)
}

/// The MIME type of a `data:` URI for `path` (the importer decodes images by their content).
fn mime_type(path: &str) -> &'static str {
    let lower = path.to_ascii_lowercase();
    if lower.ends_with(".png") {
        "image/png"
    } else if lower.ends_with(".jpg") || lower.ends_with(".jpeg") {
        "image/jpeg"
    } else {
        "application/octet-stream"
    }
}

/// Downscales textures beyond `limits` (with a note each) or fails where the scene cannot fit.
pub fn fit(scene: &mut Scene, limits: &SceneLimits) -> Result<Vec<String>, SceneLoadError> {
    glossy_scene::fit_to_limits(scene, limits).map_err(|source| SceneLoadError::Limits {
        name: scene.name.clone(),
        source,
    })
}

/// `settings` with the GGX material of the scene's own floor, as `glossy render` takes it for
/// a glTF file without `--roughness`/`--metallic`: GGX alpha = perceptual roughness squared,
/// the metallic factor, the base colour as the metal's colour. The cathedral keeps `settings`.
pub fn with_floor_material(mut settings: GgxMaterial, scene: &Scene) -> GgxMaterial {
    if let Some(pbr) = scene.floor_pbr() {
        settings.alpha = glossy_reflect::ggx_alpha_from_perceptual(pbr.perceptual_roughness);
        settings.metallic = pbr.metallic.clamp(0.0, 1.0);
        let [r, g, b, _] = pbr.base_color;
        settings.metal_color = [r, g, b].map(|c| c.clamp(0.0, 1.0));
    }
    settings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cathedral_has_the_paper_view_and_a_reflector() {
        let loaded = cathedral().unwrap();
        assert!(loaded.scene.view("paper").is_ok());
        assert!(!loaded.scene.reflectors.is_empty());
    }

    #[test]
    fn a_bad_file_is_an_error_naming_it() {
        for (name, bytes) in [
            ("broken.gltf", &b"{ this is not json"[..]),
            ("broken.glb", &b"glTF\x02\x00\x00\x00\xff"[..]),
            ("empty.glb", &b""[..]),
        ] {
            let error = gltf_from_bytes(name, bytes, &SceneLimits::default()).unwrap_err();
            assert!(error.to_string().contains(name), "{name}: {error}");
        }
    }

    #[test]
    fn an_external_uri_is_an_error_not_a_read() {
        let json = br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"mesh.bin","byteLength":36}],
            "bufferViews":[{"buffer":0,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
              "min":[0,0,0],"max":[1,1,0]}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
            "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;
        let error = gltf_from_bytes("external.gltf", json, &SceneLimits::default()).unwrap_err();
        assert!(error.to_string().contains("mesh.bin"), "{error}");
    }

    #[test]
    fn an_embedded_file_loads_with_a_floor() {
        // One triangle, its positions in a base64 data URI: 3 x vec3<f32> = 36 bytes.
        let floats: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let bytes: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"data:application/octet-stream;base64,{}","byteLength":36}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
              "min":[0,0,0],"max":[1,1,0]}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#,
            base64::encode(&bytes)
        );
        let loaded =
            gltf_from_bytes("triangle.gltf", json.as_bytes(), &SceneLimits::default()).unwrap();
        assert!(!loaded.scene.reflectors.is_empty());
        assert!(!loaded.scene.views.is_empty());
    }

    /// A textured triangle whose buffer and image are separate files: `bin_uri` and `png_uri`
    /// as the JSON writes them, and the bytes of each.
    fn three_files(bin_uri: &str, png_uri: &str) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
        let floats: [f32; 15] = [
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, // positions
            0.0, 0.0, 1.0, 0.0, 0.0, 1.0, // uvs
        ];
        let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"uri":"{bin_uri}","byteLength":60}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
              "min":[0,0,0],"max":[1,1,0]}},{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}}],
            "images":[{{"uri":"{png_uri}"}}],"textures":[{{"source":0}}],
            "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"material":0}}]}}],
            "nodes":[{{"mesh":0}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#
        );
        let mut png = Vec::new();
        image::RgbaImage::from_pixel(2, 2, image::Rgba([0, 255, 0, 255]))
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        (json.into_bytes(), bin, png)
    }

    fn file(path: &str, bytes: &[u8]) -> PageFile {
        PageFile {
            path: path.into(),
            bytes: bytes.to_vec(),
        }
    }

    #[test]
    fn a_gltf_takes_its_buffer_and_image_from_the_files_given() {
        let (json, bin, png) = three_files("mesh.bin", "green%20tex.png");
        let files = [
            file("model.gltf", &json),
            file("mesh.bin", &bin),
            file("green tex.png", &png),
        ];
        let loaded = gltf_from_files(&files, &SceneLimits::default()).unwrap();
        assert_eq!(loaded.scene.textures.len(), 1, "{:?}", loaded.notes);
        assert_eq!(&loaded.scene.textures[0].rgba8[..4], &[0, 255, 0, 255]);
        assert!(!loaded.scene.reflectors.is_empty());
        assert!(!loaded.notes.iter().any(|n| n.contains("does not use")));
    }

    #[test]
    fn a_dropped_folder_resolves_paths_under_the_gltf() {
        let (json, bin, png) = three_files("./buffers/mesh.bin", "textures/a.png");
        let files = [
            file("Model/scene.gltf", &json),
            file("Model/buffers/mesh.bin", &bin),
            file("Model/textures/a.png", &png),
            // Same name elsewhere: the path under the .gltf's folder decides.
            file("Other/textures/a.png", b"not a png"),
            file("Model/README.txt", b"notes"),
        ];
        let loaded = gltf_from_files(&files, &SceneLimits::default()).unwrap();
        assert_eq!(&loaded.scene.textures[0].rgba8[..4], &[0, 255, 0, 255]);
        let unused = loaded
            .notes
            .iter()
            .find(|n| n.contains("does not use"))
            .unwrap();
        assert!(unused.contains("2 of the files") && unused.contains("Model/README.txt"));
    }

    #[test]
    fn a_missing_sibling_is_an_error_naming_the_uri_and_the_files() {
        let (json, bin, _) = three_files("mesh.bin", "tex.png");
        let files = [file("model.gltf", &json), file("mesh.bin", &bin)];
        let error = gltf_from_files(&files, &SceneLimits::default()).unwrap_err();
        let text = error.to_string();
        assert!(
            matches!(error, SceneLoadError::MissingFile { .. }),
            "{text}"
        );
        assert!(
            text.contains("image 0") && text.contains("`tex.png`"),
            "{text}"
        );
        assert!(text.contains("model.gltf, mesh.bin"), "{text}");
    }

    #[test]
    fn the_files_need_exactly_one_model() {
        let none = [file("mesh.bin", b"1234")];
        let error = gltf_from_files(&none, &SceneLimits::default()).unwrap_err();
        assert!(error.to_string().contains("no .gltf or .glb"), "{error}");
        let two = [file("a.gltf", b"{}"), file("b.GLB", b"glTF")];
        let error = gltf_from_files(&two, &SceneLimits::default()).unwrap_err();
        assert!(error.to_string().contains("2 .gltf/.glb files"), "{error}");
    }

    #[test]
    fn a_broken_gltf_among_files_is_the_importers_error() {
        let files = [file("bad.gltf", b"{ not json"), file("mesh.bin", b"1234")];
        let error = gltf_from_files(&files, &SceneLimits::default()).unwrap_err();
        assert!(matches!(error, SceneLoadError::Gltf(_)), "{error}");
        assert!(error.to_string().contains("bad.gltf"), "{error}");
    }
}
