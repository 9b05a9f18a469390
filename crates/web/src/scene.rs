//! The page's scenes: the procedural cathedral (no assets to fetch), or the bytes of a glTF
//! file that was opened or dropped onto the page, with its reflector placed as
//! `glossy render --scene FILE` places it (the auto floor, units normalised, the limits kept).
//!
//! A page has no folder to resolve relative URIs in, so a `.gltf` file's buffers and images
//! must be embedded (`data:` URIs) or the file a `.glb`; anything else is an error naming the
//! URI, from glossy-scene's importer like every other problem with the file.

use glossy_reflect::GgxMaterial;
use glossy_scene::floor::{self, FloorOptions};
use glossy_scene::gltf::{GltfError, GltfOptions};
use glossy_scene::{LimitError, Scene, SceneLimits};
use std::path::Path;

/// Errors of building or loading a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneLoadError {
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
}
