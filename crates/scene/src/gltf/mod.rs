//! glTF 2.0 import: `.gltf` (with separate or base64-embedded buffers) and `.glb` files become a
//! [`Scene`] in world space.
//!
//! What is read: the node hierarchy's transforms (matrix or TRS; cycles are an error, nodes
//! with several parents are drawn once), triangle primitives (lists, strips and fans, indexed
//! or not), base colour factors and textures (PNG or JPEG, sRGB), `COLOR_0` vertex colours
//! (float or normalized u8/u16, RGB or RGBA), samplers (wrap modes, filters),
//! `KHR_texture_transform` (offset, rotation, scale, texCoord override), alpha modes (MASK with
//! `alphaCutoff`, BLEND as the renderer approximates it), emissive factor and texture with
//! `KHR_materials_emissive_strength`, `KHR_materials_unlit`, `pbrMetallicRoughness`'s metallic
//! and roughness factors (recorded for the reflector, see [`crate::Scene::floor_pbr`]), and
//! perspective and orthographic cameras, which become views named `gltf:N` (N = the camera's
//! index), and `KHR_lights_punctual` lights at their nodes' world transforms (the first
//! [`crate::MAX_LIGHTS`]; a warning names the cap when a file places more). Normals are generated flat when absent; missing texture coordinates read as (0, 0).
//! Vertices carry one UV set: the base colour texture's (or, without one, the emissive's).
//!
//! What is ignored is named in one warning per file (`not supported and ignored: ...`):
//! extensions used but not implemented, normal, occlusion and metallic-roughness textures,
//! double-sided materials, skins, animations, morph targets, an emissive texture on another UV
//! set than the base colour.
//!
//! What is repaired, each with a warning: triangles with vertex indices past the vertex count
//! or with non-finite positions are dropped, non-unit normals renormalised and zero-length ones
//! replaced by face normals, non-triangle primitives skipped. Unsupported extensions that the
//! file only *uses* give a warning; an unsupported extension it *requires* is an error.
//!
//! Containment: buffer and image URIs (percent-decoded, so `a%20b.bin` names `a b.bin`) are
//! read only from the glTF file's folder and its subfolders, judged after `..` and symlinks
//! are resolved; an absolute path, an escape by `..` (also spelled `%2e%2e`) or a symlink
//! leading out is [`GltfError::OutsideFolder`] unless [`GltfOptions::allow_outside_uris`]
//! says the file is trusted. `data:` URIs and GLB chunks are unaffected.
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
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_materials_unlit",
    "KHR_texture_transform",
    "KHR_materials_emissive_strength",
    "KHR_lights_punctual",
    "KHR_materials_clearcoat",
];

/// How to load a glTF file.
#[derive(Clone, Debug, Default)]
pub struct GltfOptions {
    /// The glTF scene to load (index into `scenes`); `None` takes the file's default scene,
    /// or scene 0 when it names none.
    pub scene: Option<usize>,
    /// Size limits enforced while loading.
    pub limits: SceneLimits,
    /// Let buffer and image URIs name files outside the glTF file's folder (absolute paths,
    /// `..`, symlinks leading out). Off by default: a downloaded file must not pull local
    /// files into what glossy renders or exports; trusted asset pipelines turn it on.
    pub allow_outside_uris: bool,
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
/// its folder, and (unless [`GltfOptions::allow_outside_uris`]) must lie inside it or its
/// subfolders after `..` and symlinks are resolved.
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
    let (json_bytes, blob) = split_container(bytes, file, &mut warnings)?;
    let root = parse_json(json_bytes, file, &mut warnings)?;
    check_version(&root, file)?;
    check_required_extensions(&root, file)?;
    let roots = Roots::of(&root, options.scene, file, &mut warnings)?;
    let source = Source {
        root: &root,
        file,
        base_dir,
        blob,
    };
    let scene = build_scene(&source, options, &roots, &mut warnings)?;
    if scene.triangle_count() == 0 && (!roots.nodes.is_empty() || roots.loose_meshes) {
        warnings.push("the scene has no triangles to draw".into());
    }
    scene.validate().map_err(|e| GltfError::Invalid {
        file: file.to_path_buf(),
        problems: e.to_string(),
    })?;
    Ok(Loaded { scene, warnings })
}

/// The JSON and the binary chunk of a GLB file, or the whole of a `.gltf` file as JSON; a
/// `.glb` file without the GLB magic is an error rather than JSON.
fn split_container<'a>(
    bytes: &'a [u8],
    file: &Path,
    warnings: &mut Vec<String>,
) -> Result<(&'a [u8], Option<&'a [u8]>), GltfError> {
    if glb::is_glb(bytes) {
        let glb = glb::parse(bytes).map_err(|reason| GltfError::Glb {
            file: file.to_path_buf(),
            reason,
        })?;
        warnings.extend(glb.warnings);
        Ok((glb.json, glb.bin))
    } else if file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
    {
        Err(GltfError::Glb {
            file: file.to_path_buf(),
            reason: "does not start with the GLB magic `glTF`".into(),
        })
    } else {
        Ok((bytes, None))
    }
}

/// An extension the file requires and this importer does not implement is an error.
fn check_required_extensions(root: &json::Root, file: &Path) -> Result<(), GltfError> {
    match root
        .extensions_required
        .iter()
        .find(|e| !SUPPORTED_EXTENSIONS.contains(&e.as_str()))
    {
        Some(extension) => Err(GltfError::RequiredExtension {
            file: file.to_path_buf(),
            extension: extension.clone(),
        }),
        None => Ok(()),
    }
}

/// What of the file is drawn: the root nodes of one scene, or loose meshes.
struct Roots {
    /// The glTF scene asked for or the file's default, if either is given.
    scene_index: Option<usize>,
    /// Indices of the nodes drawn with their subtrees.
    nodes: Vec<usize>,
    /// The file has neither scenes nor nodes: each mesh is drawn once, untransformed.
    loose_meshes: bool,
}

impl Roots {
    /// The roots of scene `asked` (else the file's default scene, else scene 0); warns where
    /// that scene is empty. A scene asked for that the file lacks is an error.
    fn of(
        root: &json::Root,
        asked: Option<usize>,
        file: &Path,
        warnings: &mut Vec<String>,
    ) -> Result<Self, GltfError> {
        let scene_index = asked.or(root.scene.map(|s| s.value()));
        let scene = match scene_index {
            Some(index) => Some(root.scenes.get(index).ok_or_else(|| GltfError::NoScene {
                file: file.to_path_buf(),
                reason: format!(
                    "scene {index} was asked for but the file has {} scenes",
                    root.scenes.len()
                ),
            })?),
            None => root.scenes.first(),
        };
        let roots = match scene {
            Some(scene) => Self {
                scene_index,
                nodes: scene.nodes.iter().map(|n| n.value()).collect(),
                loose_meshes: false,
            },
            None => Self::without_scenes(root, warnings),
        };
        if roots.nodes.is_empty() && !root.scenes.is_empty() {
            warnings.push(format!(
                "scene {} has no nodes; the scene is empty",
                scene_index.unwrap_or(0)
            ));
        }
        Ok(roots)
    }

    /// A file without scenes: draw what there is, the root nodes (or, without nodes, every
    /// mesh once), rather than nothing; a warning says which.
    fn without_scenes(root: &json::Root, warnings: &mut Vec<String>) -> Self {
        let mut is_child = vec![false; root.nodes.len()];
        for node in &root.nodes {
            for child in node.children.as_deref().unwrap_or_default() {
                if let Some(flag) = is_child.get_mut(child.value()) {
                    *flag = true;
                }
            }
        }
        let nodes: Vec<usize> = (0..root.nodes.len()).filter(|&n| !is_child[n]).collect();
        let mut loose_meshes = false;
        if !nodes.is_empty() {
            warnings.push(format!(
                "the file has no scenes; drawing its {} root nodes",
                nodes.len()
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
        Self {
            scene_index: None,
            nodes,
            loose_meshes,
        }
    }
}

/// The parsed file and where its external data comes from.
struct Source<'a> {
    root: &'a json::Root,
    /// The file, for messages.
    file: &'a Path,
    /// The folder relative URIs resolve against.
    base_dir: &'a Path,
    /// A GLB file's binary chunk.
    blob: Option<&'a [u8]>,
}

/// Builds the scene of `roots` (without reflector); the builder's warnings, on what was
/// repaired or ignored, follow `warnings`.
fn build_scene(
    source: &Source<'_>,
    options: &GltfOptions,
    roots: &Roots,
    warnings: &mut Vec<String>,
) -> Result<Scene, GltfError> {
    let Source {
        root,
        file,
        base_dir,
        blob,
    } = *source;
    let limits = options.limits;
    let data = data::Data::new(
        root,
        file,
        base_dir,
        blob,
        &limits,
        options.allow_outside_uris,
    );
    let mut builder = build::Builder::new(root, data, file, &limits);
    note_unsupported(&mut builder, root);
    builder.check_cycles()?;
    builder.add_nodes(roots.scene_index.unwrap_or(0), &roots.nodes)?;
    if roots.loose_meshes {
        builder.add_loose_meshes()?;
    }
    let materials = std::mem::take(&mut builder.materials);
    let meshes: Vec<_> = std::mem::take(&mut builder.meshes);
    let textures = std::mem::take(&mut builder.textures);
    let views = std::mem::take(&mut builder.views);
    let lights = std::mem::take(&mut builder.lights);
    if builder.lights_dropped > 0 {
        warnings.push(format!(
            "the file places {} lights; only the first {} (glossy's cap, MAX_LIGHTS) are drawn",
            lights.len() + builder.lights_dropped,
            crate::MAX_LIGHTS
        ));
    }
    warnings.extend(builder.into_warnings());
    Ok(Scene {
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
        reflectors: Vec::new(),
        views,
        lights,
    })
}

/// Names, for the file's one warning on what is ignored, the extensions it uses that are not
/// implemented, its skins and its animations.
fn note_unsupported(builder: &mut build::Builder<'_>, root: &json::Root) {
    for extension in &root.extensions_used {
        if !SUPPORTED_EXTENSIONS.contains(&extension.as_str()) {
            builder.unsupported(format!("extension {extension}"));
        }
    }
    if !root.skins.is_empty() {
        builder.unsupported("skins (meshes are drawn in their bind pose)");
    }
    if !root.animations.is_empty() {
        builder.unsupported("animations (the scene is drawn at rest)");
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A glTF JSON document with one buffer (base64 data URI) holding a unit right triangle in
    /// the xz plane facing +y (positions only), and `extra` spliced into the root object.
    fn triangle_gltf(extra: &str, node: &str) -> String {
        let positions: [f32; 9] = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0];
        let bytes: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
        format!(
            r#"{{"asset":{{"version":"2.0"}},{extra}"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{node}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,{}"}}]}}"#,
            base64::encode(bytes)
        )
    }

    fn load_str(json: &str) -> Result<Loaded, GltfError> {
        load_bytes(
            json.as_bytes(),
            Path::new("test.gltf"),
            Path::new("."),
            &GltfOptions::default(),
        )
    }

    #[test]
    fn data_uri_triangle_gets_a_flat_normal_and_the_node_transform() {
        let loaded = load_str(&triangle_gltf("", r#"{"mesh":0,"translation":[0,2,0]}"#)).unwrap();
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        let mesh = &loaded.scene.meshes[0];
        assert_eq!(mesh.triangle_count(), 1);
        for v in &mesh.vertices {
            assert_eq!(v.position[1], 2.0);
            assert_eq!(v.normal(), glam::Vec3::Y);
            assert_eq!(v.uv, [0.0, 0.0]);
        }
    }

    #[test]
    fn mirroring_transforms_keep_front_faces_outward() {
        let loaded = load_str(&triangle_gltf("", r#"{"mesh":0,"scale":[1,-1,1]}"#)).unwrap();
        let mesh = &loaded.scene.meshes[0];
        let [a, b, c] = [0, 1, 2].map(|k| mesh.vertices[mesh.indices[k] as usize].position());
        // The triangle now faces -y, and its winding and normal agree.
        let face = (b - a).cross(c - a).normalize();
        assert!((face - glam::Vec3::NEG_Y).length() < 1e-6, "{face}");
        assert!((mesh.vertices[0].normal() - face).length() < 1e-6);
    }

    #[test]
    fn jpeg_base_colour_texture_from_a_data_uri_is_decoded() {
        let mut jpeg = Vec::new();
        let pixels = image::RgbImage::from_pixel(8, 4, image::Rgb([200, 40, 40]));
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode_image(&pixels)
            .unwrap();
        let extra = format!(
            r#""materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}},"baseColorFactor":[1,0.5,1,1]}}}}],
            "textures":[{{"source":0}}],"images":[{{"uri":"data:image/jpeg;base64,{}"}}],"#,
            base64::encode(&jpeg)
        );
        let json = triangle_gltf(&extra, r#"{"mesh":0}"#).replace(
            r#""attributes":{"POSITION":0}"#,
            r#""attributes":{"POSITION":0},"material":0"#,
        );
        let loaded = load_str(&json).unwrap();
        let scene = &loaded.scene;
        assert_eq!(scene.textures.len(), 1);
        let texture = &scene.textures[0];
        assert_eq!((texture.width, texture.height), (8, 4));
        let [r, g, b, a] = [0, 1, 2, 3].map(|c| texture.rgba8[c]);
        assert!(r.abs_diff(200) < 8 && g.abs_diff(40) < 8 && b.abs_diff(40) < 8 && a == 255);
        assert_eq!(scene.materials[0].base_color_texture, Some(0));
        assert_eq!(scene.materials[0].base_color_factor, [1.0, 0.5, 1.0, 1.0]);
        // The primitive has no TEXCOORD_0: tolerated, with a warning.
        assert!(
            loaded.warnings.iter().any(|w| w.contains("TEXCOORD_0")),
            "{:?}",
            loaded.warnings
        );
    }

    #[test]
    fn cameras_become_gltf_views() {
        let extra = r#""cameras":[{"type":"perspective","perspective":{"yfov":0.8,"znear":0.1}}],"#;
        let node = r#"{"mesh":0,"children":[1]},{"camera":0,"translation":[0,1,5]}"#;
        let json = triangle_gltf(extra, node);
        let loaded = load_str(&json).unwrap();
        let view = loaded.scene.view("gltf:0").unwrap();
        assert_eq!(view.eye, glam::Vec3::new(0.0, 1.0, 5.0));
        assert!((view.forward() - glam::Vec3::NEG_Z).length() < 1e-6);
        assert!((view.fov_y_deg - 0.8f32.to_degrees()).abs() < 1e-4);
    }

    #[test]
    fn extensions_warn_when_used_and_fail_when_required() {
        let used = triangle_gltf(
            r#""extensionsUsed":["KHR_materials_transmission","KHR_materials_sheen","KHR_texture_transform"],"#,
            r#"{"mesh":0}"#,
        );
        let loaded = load_str(&used).unwrap();
        // One warning names every unsupported extension; supported ones are not in it.
        assert_eq!(loaded.warnings.len(), 1, "{:?}", loaded.warnings);
        assert!(
            loaded.warnings[0].contains("KHR_materials_transmission")
                && loaded.warnings[0].contains("KHR_materials_sheen")
                && !loaded.warnings[0].contains("KHR_texture_transform"),
            "{:?}",
            loaded.warnings
        );
        let required = triangle_gltf(
            r#""extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"],"#,
            r#"{"mesh":0}"#,
        );
        let error = load_str(&required).unwrap_err();
        assert!(
            matches!(error, GltfError::RequiredExtension { .. }),
            "{error}"
        );
        assert!(error.to_string().contains("test.gltf"), "{error}");
        let unlit = triangle_gltf(
            r#""extensionsRequired":["KHR_materials_unlit"],"#,
            r#"{"mesh":0}"#,
        );
        assert!(load_str(&unlit).is_ok());
    }

    /// `lights` as the root's KHR_lights_punctual, required, and `nodes` after the mesh node.
    fn lights_gltf(lights: &str, nodes: &str) -> String {
        let extra = format!(
            r#""extensionsUsed":["KHR_lights_punctual"],"extensionsRequired":["KHR_lights_punctual"],
            "extensions":{{"KHR_lights_punctual":{{"lights":[{lights}]}}}},"#
        );
        triangle_gltf(&extra, &format!(r#"{{"mesh":0}},{nodes}"#))
            .replace(r#""nodes":[0]"#, r#""nodes":[0,1]"#)
    }

    #[test]
    fn punctual_lights_are_placed_at_their_nodes() {
        let lights = r#"{"type":"point","intensity":20,"range":5,"color":[1,0.5,0.25]},
            {"type":"spot","intensity":7,"spot":{"innerConeAngle":0.1,"outerConeAngle":0.3}},
            {"type":"directional","intensity":3}"#;
        // Node 1 at (0, 4, 0) holds the point light and, turned to look down (-90 degrees
        // about x turns -Z into -Y), a child with the spot; node 3 the directional light.
        let nodes = r#"{"translation":[0,4,0],"extensions":{"KHR_lights_punctual":{"light":0}},"children":[2]},
            {"rotation":[-0.70710678,0,0,0.70710678],"scale":[3,3,3],"extensions":{"KHR_lights_punctual":{"light":1}}},
            {"extensions":{"KHR_lights_punctual":{"light":2}}}"#;
        let json = lights_gltf(lights, nodes).replace(r#""nodes":[0,1]"#, r#""nodes":[0,1,3]"#);
        let loaded = load_str(&json).unwrap();
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        let lights = &loaded.scene.lights;
        assert_eq!(lights.len(), 3);
        assert_eq!(lights[0].color_linear, [1.0, 0.5, 0.25]);
        let crate::LightKind::Point {
            intensity_cd,
            position_world_m,
            range_m,
        } = lights[0].kind
        else {
            panic!("{:?}", lights[0]);
        };
        assert_eq!((intensity_cd, range_m), (20.0, Some(5.0)));
        assert_eq!(position_world_m, glam::Vec3::new(0.0, 4.0, 0.0));
        let crate::LightKind::Spot {
            direction_world,
            position_world_m,
            inner_cone_rad,
            outer_cone_rad,
            range_m,
            ..
        } = lights[1].kind
        else {
            panic!("{:?}", lights[1]);
        };
        // The scale of 3 moves nothing and leaves the direction unit.
        assert!(
            (direction_world - glam::Vec3::NEG_Y).length() < 1e-5,
            "{direction_world}"
        );
        assert_eq!(position_world_m, glam::Vec3::new(0.0, 4.0, 0.0));
        assert_eq!((inner_cone_rad, outer_cone_rad, range_m), (0.1, 0.3, None));
        assert!(matches!(
            lights[2].kind,
            crate::LightKind::Directional { intensity_lux, direction_world }
                if intensity_lux == 3.0 && direction_world == glam::Vec3::NEG_Z
        ));
    }

    #[test]
    fn bad_lights_name_the_member_and_too_many_are_capped() {
        let bad = lights_gltf(
            r#"{"type":"spot","spot":{"innerConeAngle":0.5,"outerConeAngle":0.3}}"#,
            r#"{"extensions":{"KHR_lights_punctual":{"light":0}}}"#,
        );
        let error = load_str(&bad).unwrap_err().to_string();
        assert!(
            error.contains("lights[0].spot.innerConeAngle is 0.5"),
            "{error}"
        );
        let dangling = lights_gltf(
            r#"{"type":"point"}"#,
            r#"{"extensions":{"KHR_lights_punctual":{"light":3}}}"#,
        );
        let error = load_str(&dangling).unwrap_err().to_string();
        assert!(error.contains("KHR_lights_punctual.light is 3"), "{error}");
        let count = crate::MAX_LIGHTS + 2;
        let children: Vec<String> = (2..2 + count).map(|n| n.to_string()).collect();
        let placed: Vec<&str> = (0..count)
            .map(|_| r#"{"extensions":{"KHR_lights_punctual":{"light":0}}}"#)
            .collect();
        let nodes = format!(
            r#"{{"children":[{}]}},{}"#,
            children.join(","),
            placed.join(",")
        );
        let many = lights_gltf(r#"{"type":"point"}"#, &nodes);
        let loaded = load_str(&many).unwrap();
        assert_eq!(loaded.scene.lights.len(), crate::MAX_LIGHTS);
        assert!(
            loaded
                .warnings
                .iter()
                .any(|w| w.contains(&format!("{count} lights"))
                    && w.contains(&format!("first {}", crate::MAX_LIGHTS))),
            "{:?}",
            loaded.warnings
        );
    }

    #[test]
    fn broken_documents_name_the_problem() {
        let cycle = triangle_gltf("", r#"{"mesh":0,"children":[0]}"#);
        assert!(matches!(
            load_str(&cycle),
            Err(GltfError::NodeCycle { node: 0, .. })
        ));
        let dangling = triangle_gltf("", r#"{"mesh":4}"#);
        let error = load_str(&dangling).unwrap_err().to_string();
        assert!(error.contains("nodes[0].mesh is 4"), "{error}");
        let wrong_type = triangle_gltf("", r#"{"mesh":"zero"}"#);
        let error = load_str(&wrong_type).unwrap_err().to_string();
        assert!(error.contains("`nodes[0].mesh`"), "{error}");
        let version = triangle_gltf("", r#"{"mesh":0}"#).replace("\"2.0\"", "\"3.0\"");
        assert!(matches!(
            load_str(&version),
            Err(GltfError::UnsupportedVersion { .. })
        ));
        let options = GltfOptions {
            scene: Some(2),
            ..GltfOptions::default()
        };
        let json = triangle_gltf("", r#"{"mesh":0}"#);
        let error = load_bytes(
            json.as_bytes(),
            Path::new("t.gltf"),
            Path::new("."),
            &options,
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.contains("scene 2") && error.contains("1 scenes"),
            "{error}"
        );
    }

    #[test]
    fn triangle_limit_is_enforced_while_loading() {
        let options = GltfOptions {
            scene: None,
            limits: SceneLimits {
                max_triangles: 1,
                ..SceneLimits::default()
            },
            ..GltfOptions::default()
        };
        // Two instances of the one-triangle mesh.
        let json = triangle_gltf("", r#"{"mesh":0,"children":[1]},{"mesh":0}"#);
        let error = load_bytes(
            json.as_bytes(),
            Path::new("t.gltf"),
            Path::new("."),
            &options,
        )
        .unwrap_err();
        assert!(matches!(error, GltfError::Limits { .. }), "{error}");
    }
}
