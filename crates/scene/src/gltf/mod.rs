//! glTF 2.0 import: `.gltf` (with separate or base64-embedded buffers) and `.glb` files become a
//! [`Scene`] in world space.
//!
//! What is read: the node hierarchy's transforms (matrix or TRS; cycles are an error, nodes
//! with several parents are drawn once), triangle primitives (lists, strips and fans, indexed
//! or not), base colour factors and textures (PNG or JPEG, sRGB), `KHR_materials_unlit`, and
//! perspective cameras, which become views named `gltf:N` (N = the camera's index). Normals
//! are generated flat when absent; missing texture coordinates read as (0, 0).
//!
//! What is repaired, each with a warning: triangles with vertex indices past the vertex count
//! or with non-finite positions are dropped, non-unit normals renormalised and zero-length ones
//! replaced by face normals, non-triangle primitives skipped. Unsupported extensions that the
//! file only *uses* give a warning; an unsupported extension it *requires* is an error.
//!
//! Warnings come back as data in [`Loaded::warnings`]; errors as [`GltfError`], each naming the
//! file and the problem. Nothing here panics on malformed input: every offset, count and index
//! from the file is checked where it is followed (the `gltf` crate provides the JSON types;
//! its own validator and readers index without checks, so they are not used), and sizes are
//! bounded by [`SceneLimits`] before anything large is allocated. The reflector is not chosen here (see [`crate::floor`]).

mod build;
mod data;
mod error;
mod glb;
mod images;

pub use error::GltfError;

use crate::{Scene, SceneLimits};
use ::gltf::json;
use std::path::Path;

/// Extensions whose meaning this importer implements.
pub const SUPPORTED_EXTENSIONS: &[&str] = &["KHR_materials_unlit"];

/// How to load a glTF file.
#[derive(Clone, Debug, Default)]
pub struct GltfOptions {
    /// The glTF scene to load (index into `scenes`); `None` takes the file's default scene,
    /// or scene 0 when it names none.
    pub scene: Option<usize>,
    /// Size limits enforced while loading.
    pub limits: SceneLimits,
}

/// A loaded file: the scene (without reflector) and what was repaired or ignored on the way.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The scene in world space; meshes are grouped by material.
    pub scene: Scene,
    /// Human-readable warnings, one sentence each, without the file name.
    pub warnings: Vec<String>,
}

/// Loads a `.gltf` or `.glb` file; buffers and images it references are resolved relative to
/// its folder.
pub fn load(path: &Path, options: &GltfOptions) -> Result<Loaded, GltfError> {
    let io = |source| GltfError::Io {
        file: path.to_path_buf(),
        what: path.to_path_buf(),
        source,
    };
    let metadata = std::fs::metadata(path).map_err(io)?;
    if metadata.len() > options.limits.max_file_bytes {
        return Err(GltfError::Limits {
            file: path.to_path_buf(),
            source: crate::LimitError::FileTooLarge {
                file: path.display().to_string(),
                bytes: metadata.len(),
                max: options.limits.max_file_bytes,
            },
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    load_bytes(&bytes, path, base_dir, options)
}

/// Loads glTF or GLB `bytes` read from `file` (used in messages); relative URIs resolve
/// against `base_dir`.
pub fn load_bytes(
    bytes: &[u8],
    file: &Path,
    base_dir: &Path,
    options: &GltfOptions,
) -> Result<Loaded, GltfError> {
    let mut warnings = Vec::new();
    let (json_bytes, blob) = if glb::is_glb(bytes) {
        let glb = glb::parse(bytes).map_err(|reason| GltfError::Glb {
            file: file.to_path_buf(),
            reason,
        })?;
        warnings.extend(glb.warnings);
        (glb.json, glb.bin)
    } else if file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
    {
        return Err(GltfError::Glb {
            file: file.to_path_buf(),
            reason: "does not start with the GLB magic `glTF`".into(),
        });
    } else {
        (bytes, None)
    };
    let root = parse_json(json_bytes, file, &mut warnings)?;
    check_version(&root, file)?;
    for extension in &root.extensions_required {
        if !SUPPORTED_EXTENSIONS.contains(&extension.as_str()) {
            return Err(GltfError::RequiredExtension {
                file: file.to_path_buf(),
                extension: extension.clone(),
            });
        }
    }
    for extension in &root.extensions_used {
        if !SUPPORTED_EXTENSIONS.contains(&extension.as_str()) {
            warnings.push(format!(
                "extension {extension} is not supported; what it adds is ignored"
            ));
        }
    }
    let scene_index = match options.scene {
        Some(index) => Some(index),
        None => root.scene.map(|s| s.value()),
    };
    let mut loose_meshes = false;
    let roots: Vec<usize> = match scene_index {
        Some(index) => {
            let scene = root.scenes.get(index).ok_or_else(|| GltfError::NoScene {
                file: file.to_path_buf(),
                reason: format!(
                    "scene {index} was asked for but the file has {} scenes",
                    root.scenes.len()
                ),
            })?;
            scene.nodes.iter().map(|n| n.value()).collect()
        }
        None => match root.scenes.first() {
            Some(scene) => scene.nodes.iter().map(|n| n.value()).collect(),
            // No scenes: draw what there is, the root nodes (or, without nodes, every mesh
            // once), rather than nothing.
            None => {
                let mut is_child = vec![false; root.nodes.len()];
                for node in &root.nodes {
                    for child in node.children.as_deref().unwrap_or_default() {
                        if let Some(flag) = is_child.get_mut(child.value()) {
                            *flag = true;
                        }
                    }
                }
                let roots: Vec<usize> = (0..root.nodes.len()).filter(|&n| !is_child[n]).collect();
                if !roots.is_empty() {
                    warnings.push(format!(
                        "the file has no scenes; drawing its {} root nodes",
                        roots.len()
                    ));
                } else if !root.meshes.is_empty() {
                    warnings.push(format!(
                        "the file has no scenes or nodes; drawing each of its {} meshes once",
                        root.meshes.len()
                    ));
                    loose_meshes = true;
                } else {
                    warnings.push("the file has no scenes; nothing to draw".into());
                }
                roots
            }
        },
    };
    if roots.is_empty() && !root.scenes.is_empty() {
        warnings.push(format!(
            "scene {} has no nodes; the scene is empty",
            scene_index.unwrap_or(0)
        ));
    }

    let limits = options.limits;
    let data = data::Data::new(&root, file, base_dir, blob, &limits);
    let mut builder = build::Builder::new(&root, data, file, &limits);
    builder.check_cycles()?;
    builder.add_nodes(scene_index.unwrap_or(0), &roots)?;
    if loose_meshes {
        builder.add_loose_meshes()?;
    }
    let materials = std::mem::take(&mut builder.materials);
    let meshes: Vec<_> = std::mem::take(&mut builder.meshes);
    let textures = std::mem::take(&mut builder.textures);
    let views = std::mem::take(&mut builder.views);
    warnings.extend(builder.into_warnings());
    let scene = Scene {
        name: file
            .file_stem()
            .map_or_else(|| "gltf".into(), |s| s.to_string_lossy().into_owned()),
        // Materials whose primitives were all dropped keep an empty mesh; leave those out.
        meshes: meshes
            .into_iter()
            .filter(|m| !m.indices.is_empty())
            .collect(),
        materials,
        textures,
        reflector: None,
        views,
    };
    if scene.triangle_count() == 0 && (!roots.is_empty() || loose_meshes) {
        warnings.push("the scene has no triangles to draw".into());
    }
    scene.validate().map_err(|e| GltfError::Invalid {
        file: file.to_path_buf(),
        problems: e.to_string(),
    })?;
    Ok(Loaded { scene, warnings })
}

/// Parses the JSON, naming the member when a value has the wrong type.
fn parse_json(
    bytes: &[u8],
    file: &Path,
    warnings: &mut Vec<String>,
) -> Result<json::Root, GltfError> {
    let json_error = |member: String, message: String| GltfError::Json {
        file: file.to_path_buf(),
        member,
        message,
    };
    let mut value: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| json_error(".".into(), e.to_string()))?;
    if !value.is_object() {
        return Err(json_error(
            ".".into(),
            "the document is not a JSON object".into(),
        ));
    }
    // glTF 2.0 makes `scene.nodes` optional, the `gltf` crate requires it: an empty scene is
    // an empty list.
    if let Some(scenes) = value.get_mut("scenes").and_then(|s| s.as_array_mut()) {
        for (i, scene) in scenes.iter_mut().enumerate() {
            if let Some(scene) = scene.as_object_mut() {
                if !scene.contains_key("nodes") {
                    scene.insert("nodes".into(), serde_json::Value::Array(Vec::new()));
                    warnings.push(format!("scene {i} has no nodes property; it is empty"));
                }
            }
        }
    }
    if let Some((member, message)) = check_extension_objects(&value, &mut String::new()) {
        return Err(json_error(member, message));
    }
    serde_path_to_error::deserialize::<_, json::Root>(value).map_err(|e| {
        let member = e.path().to_string();
        json_error(member, e.into_inner().to_string())
    })
}

/// glTF requires every `extensions` member, and each extension in it, to be a JSON object;
/// the `gltf` crate skips extensions it does not know without looking, so this walk names the
/// first member that is not. (serde_json limits nesting to 128 levels, which bounds the
/// recursion.)
fn check_extension_objects(
    value: &serde_json::Value,
    path: &mut String,
) -> Option<(String, String)> {
    use serde_json::Value;
    match value {
        Value::Object(members) => {
            for (key, member) in members {
                let length = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
                if key == "extensions" {
                    let Value::Object(extensions) = member else {
                        return Some((
                            path.clone(),
                            format!("expected an object, found {}", kind(member)),
                        ));
                    };
                    for (name, extension) in extensions {
                        if !extension.is_object() {
                            return Some((
                                format!("{path}.{name}"),
                                format!("expected an extension object, found {}", kind(extension)),
                            ));
                        }
                    }
                }
                if key != "extras" {
                    if let Some(found) = check_extension_objects(member, path) {
                        return Some(found);
                    }
                }
                path.truncate(length);
            }
            None
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let length = path.len();
                path.push_str(&format!("[{i}]"));
                if let Some(found) = check_extension_objects(item, path) {
                    return Some(found);
                }
                path.truncate(length);
            }
            None
        }
        _ => None,
    }
}

/// The JSON type of `value`, for messages.
fn kind(value: &serde_json::Value) -> &'static str {
    use serde_json::Value;
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn check_version(root: &json::Root, file: &Path) -> Result<(), GltfError> {
    let major = root.asset.version.split('.').next().unwrap_or_default();
    if major != "2" {
        return Err(GltfError::UnsupportedVersion {
            file: file.to_path_buf(),
            version: root.asset.version.clone(),
        });
    }
    Ok(())
}
