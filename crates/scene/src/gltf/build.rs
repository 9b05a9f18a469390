//! From a validated glTF document to world-space meshes: the node hierarchy (cycles refused,
//! shared nodes drawn once), triangle primitives (lists, strips, fans; indexed or not),
//! materials with base colour textures, cameras as named views, and the documented repairs:
//! out-of-range triangles and non-finite positions dropped, bad normals renormalised,
//! missing normals generated flat, non-triangle primitives skipped.

use super::data::Data;
use super::{images, GltfError};
use crate::{
    AlphaMode, Clearcoat, Filter, Light, LightKind, LimitError, Material, Mesh, MetallicRoughness,
    NamedView, NormalMap, Sampler, SceneLimits, Texture, TextureBinding, UvTransform, Vertex, Wrap,
};
use ::gltf::json;
use ::gltf::json::mesh::{Mode, Semantic};
use ::gltf::json::validation::Checked;
use glam::{Mat3, Mat4, Quat, Vec3};
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

/// Field of view kept with an orthographic camera, for the viewer's perspective mode.
const ORTHO_FALLBACK_FOV_DEG: f32 = 45.0;

/// The default material of glTF (white, lit) for primitives without one.
const DEFAULT_MATERIAL: usize = usize::MAX;

/// Accumulates the scene while walking the hierarchy.
pub(super) struct Builder<'a> {
    root: &'a json::Root,
    data: Data<'a>,
    file: &'a Path,
    limits: &'a SceneLimits,
    warnings: Vec<String>,
    warned: BTreeSet<String>,
    /// What the file uses that glossy ignores, named in one warning at the end.
    pub(super) unsupported: BTreeSet<String>,
    /// The UV set each material slot's vertices carry (see [`Builder::material`]).
    uv_sets: Vec<u32>,
    /// glTF material index (or [`DEFAULT_MATERIAL`]) -> index into `materials`/`meshes`.
    material_map: HashMap<usize, usize>,
    pub(super) materials: Vec<Material>,
    /// One mesh per material: every primitive with that material appended to it.
    pub(super) meshes: Vec<Mesh>,
    texture_map: HashMap<usize, usize>,
    pub(super) textures: Vec<Texture>,
    pub(super) views: Vec<NamedView>,
    /// `KHR_lights_punctual` lights placed by nodes, the first [`crate::MAX_LIGHTS`].
    pub(super) lights: Vec<Light>,
    /// Light placements past [`crate::MAX_LIGHTS`], left out.
    pub(super) lights_dropped: usize,
    triangles: u64,
}

/// State of a node in the cycle search.
#[derive(Clone, Copy, PartialEq)]
enum Mark {
    New,
    OnPath,
    Done,
}

impl<'a> Builder<'a> {
    pub(super) fn new(
        root: &'a json::Root,
        data: Data<'a>,
        file: &'a Path,
        limits: &'a SceneLimits,
    ) -> Self {
        Self {
            root,
            data,
            file,
            limits,
            warnings: Vec::new(),
            warned: BTreeSet::new(),
            unsupported: BTreeSet::new(),
            uv_sets: Vec::new(),
            material_map: HashMap::new(),
            materials: Vec::new(),
            meshes: Vec::new(),
            texture_map: HashMap::new(),
            textures: Vec::new(),
            views: Vec::new(),
            lights: Vec::new(),
            lights_dropped: 0,
            triangles: 0,
        }
    }

    /// Records a warning once (instanced meshes would otherwise repeat theirs).
    pub(super) fn warn(&mut self, message: String) {
        if self.warned.insert(message.clone()) {
            self.warnings.push(message);
        }
    }

    /// An error for a dangling reference at JSON path `member`.
    fn dangling(&self, member: String, index: usize, what: &str, count: usize) -> GltfError {
        GltfError::Invalid {
            file: self.file.to_path_buf(),
            problems: format!("{member} is {index}, but the file has {count} {what}"),
        }
    }

    /// The warnings, followed by the one naming everything unsupported the file uses.
    pub(super) fn into_warnings(mut self) -> Vec<String> {
        if !self.unsupported.is_empty() {
            let list: Vec<&str> = self.unsupported.iter().map(String::as_str).collect();
            self.warnings
                .push(format!("not supported and ignored: {}", list.join(", ")));
        }
        self.warnings
    }

    /// Notes, for the one warning of [`Builder::into_warnings`], what the file uses and glossy
    /// ignores.
    pub(super) fn unsupported(&mut self, what: impl Into<String>) {
        self.unsupported.insert(what.into());
    }

    /// Refuses node graphs with a cycle anywhere (iterative depth-first search, so a deep or
    /// cyclic hierarchy cannot overflow the stack).
    pub(super) fn check_cycles(&self) -> Result<(), GltfError> {
        let nodes = &self.root.nodes;
        for (n, node) in nodes.iter().enumerate() {
            for (k, child) in node
                .children
                .as_deref()
                .unwrap_or_default()
                .iter()
                .enumerate()
            {
                if child.value() >= nodes.len() {
                    return Err(self.dangling(
                        format!("nodes[{n}].children[{k}]"),
                        child.value(),
                        "nodes",
                        nodes.len(),
                    ));
                }
            }
            if let Some(mesh) = node.mesh.filter(|m| m.value() >= self.root.meshes.len()) {
                return Err(self.dangling(
                    format!("nodes[{n}].mesh"),
                    mesh.value(),
                    "meshes",
                    self.root.meshes.len(),
                ));
            }
            if let Some(camera) = node.camera.filter(|c| c.value() >= self.root.cameras.len()) {
                return Err(self.dangling(
                    format!("nodes[{n}].camera"),
                    camera.value(),
                    "cameras",
                    self.root.cameras.len(),
                ));
            }
        }
        let mut mark = vec![Mark::New; nodes.len()];
        for start in 0..nodes.len() {
            if mark[start] != Mark::New {
                continue;
            }
            let mut stack = vec![(start, 0usize)];
            mark[start] = Mark::OnPath;
            while let Some(&mut (node, ref mut next)) = stack.last_mut() {
                let children = nodes[node].children.as_deref().unwrap_or_default();
                if let Some(child) = children.get(*next) {
                    *next += 1;
                    let child = child.value();
                    match mark.get(child) {
                        Some(Mark::OnPath) => {
                            return Err(GltfError::NodeCycle {
                                file: self.file.to_path_buf(),
                                node: child,
                            })
                        }
                        Some(Mark::New) => {
                            mark[child] = Mark::OnPath;
                            stack.push((child, 0));
                        }
                        // Done, or a dangling index (validation reports those).
                        _ => {}
                    }
                } else {
                    mark[node] = Mark::Done;
                    stack.pop();
                }
            }
        }
        Ok(())
    }

    /// Walks the hierarchy below `roots`, adding every mesh and camera in world space.
    pub(super) fn add_nodes(&mut self, scene: usize, roots: &[usize]) -> Result<(), GltfError> {
        let count = self.root.nodes.len();
        if let Some((k, &node)) = roots.iter().enumerate().find(|(_, &n)| n >= count) {
            return Err(self.dangling(format!("scenes[{scene}].nodes[{k}]"), node, "nodes", count));
        }
        let mut drawn = vec![false; self.root.nodes.len()];
        let mut stack: Vec<(usize, Mat4)> =
            roots.iter().rev().map(|&n| (n, Mat4::IDENTITY)).collect();
        while let Some((index, parent)) = stack.pop() {
            let Some(node) = self.root.nodes.get(index) else {
                continue;
            };
            if std::mem::replace(&mut drawn[index], true) {
                self.warn(format!(
                    "node {index} has more than one parent; it is drawn once, under the first"
                ));
                continue;
            }
            let local = node_transform(node);
            let world = parent * local;
            if !world.is_finite() {
                self.warn(format!(
                    "node {index} has a non-finite transform; it and its children are skipped"
                ));
                continue;
            }
            if let Some(mesh) = node.mesh {
                self.add_mesh(mesh.value(), world)?;
            }
            if let Some(camera) = node.camera {
                self.add_camera(camera.value(), index, world);
            }
            let light = node.extensions.as_ref();
            if let Some(light) = light.and_then(|e| e.khr_lights_punctual.as_ref()) {
                self.add_light(light.light.value(), index, world)?;
            }
            for child in node.children.as_deref().unwrap_or_default().iter().rev() {
                stack.push((child.value(), world));
            }
        }
        Ok(())
    }

    /// Every mesh once, untransformed (for files without scenes and nodes).
    pub(super) fn add_loose_meshes(&mut self) -> Result<(), GltfError> {
        for mesh in 0..self.root.meshes.len() {
            self.add_mesh(mesh, Mat4::IDENTITY)?;
        }
        Ok(())
    }

    /// Places light `light` (of the root's `KHR_lights_punctual.lights`) at node `node`'s
    /// world transform: its position, and its -Z as the direction (the node's scale does not
    /// scale the light, as the extension says).
    fn add_light(&mut self, light: usize, node: usize, world: Mat4) -> Result<(), GltfError> {
        let lights = self
            .root
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .map_or(&[][..], |l| l.lights.as_slice());
        let member = format!("nodes[{node}].extensions.KHR_lights_punctual.light");
        let json = lights
            .get(light)
            .ok_or_else(|| self.dangling(member, light, "lights", lights.len()))?;
        if self.lights.len() >= crate::MAX_LIGHTS {
            self.lights_dropped += 1;
            return Ok(());
        }
        let path = format!("extensions.KHR_lights_punctual.lights[{light}]");
        let invalid = |problem: String| GltfError::Invalid {
            file: self.file.to_path_buf(),
            problems: format!("{path}{problem}"),
        };
        let position_world_m = world.transform_point3(Vec3::ZERO);
        let direction_world = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let range_m = json.range;
        use ::gltf::json::extensions::scene::khr_lights_punctual::Type;
        let kind = match json.type_ {
            Checked::Valid(Type::Directional) => LightKind::Directional {
                intensity_lux: json.intensity,
                direction_world,
            },
            Checked::Valid(Type::Point) => LightKind::Point {
                intensity_cd: json.intensity,
                position_world_m,
                range_m,
            },
            Checked::Valid(Type::Spot) => {
                let spot = json
                    .spot
                    .as_ref()
                    .ok_or_else(|| invalid(".spot is missing; a spot light needs it".into()))?;
                LightKind::Spot {
                    intensity_cd: json.intensity,
                    position_world_m,
                    direction_world,
                    range_m,
                    inner_cone_rad: spot.inner_cone_angle,
                    outer_cone_rad: spot.outer_cone_angle,
                }
            }
            Checked::Invalid => {
                return Err(invalid(
                    ".type is not one of directional, point, spot".into(),
                ))
            }
        };
        let light = Light {
            name: json
                .name
                .clone()
                .unwrap_or_else(|| format!("light {light}")),
            color_linear: json.color,
            kind,
        };
        light
            .validate()
            .map_err(|e| invalid(format!(".{} is {}, expected {}", e.field, e.value, e.range)))?;
        self.lights.push(light);
        Ok(())
    }

    fn add_camera(&mut self, camera: usize, node: usize, world: Mat4) {
        let name = format!("gltf:{camera}");
        if self.views.iter().any(|v| v.name == name) {
            self.warn(format!(
                "camera {camera} is used by more than one node; view {name} uses the first"
            ));
            return;
        }
        let Some(json) = self.root.cameras.get(camera) else {
            return;
        };
        // An orthographic camera keeps its height (`ymag`, half the view volume's height);
        // its width follows the image's aspect ratio, as for perspective cameras, and the
        // viewer falls back to this field of view if it switches to perspective.
        let (fov_y_deg, ortho_half_height_m) = match (&json.perspective, &json.orthographic) {
            (Some(perspective), _) => (perspective.yfov.to_degrees(), None),
            (None, Some(ortho)) => (ORTHO_FALLBACK_FOV_DEG, Some(ortho.ymag.abs())),
            (None, None) => {
                self.warn(format!(
                    "camera {camera} (node {node}) is neither perspective nor orthographic; it is not offered as a view"
                ));
                return;
            }
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let view = NamedView {
            name: name.clone(),
            eye,
            target: eye + forward,
            fov_y_deg,
            ortho_half_height_m,
        };
        match view.validate() {
            Ok(()) => self.views.push(view),
            Err(e) => self.warn(format!(
                "camera {camera} (node {node}) cannot be a view: {e}"
            )),
        }
    }

    fn add_mesh(&mut self, mesh: usize, world: Mat4) -> Result<(), GltfError> {
        let Some(json) = self.root.meshes.get(mesh) else {
            return Ok(());
        };
        for (primitive, json) in json.primitives.iter().enumerate() {
            self.add_primitive(mesh, primitive, json, world)?;
        }
        Ok(())
    }

    /// The material slot for glTF material `index`, created (texture included) on first use.
    fn material(&mut self, index: Option<usize>) -> Result<usize, GltfError> {
        let key = index.unwrap_or(DEFAULT_MATERIAL);
        if let Some(&slot) = self.material_map.get(&key) {
            return Ok(slot);
        }
        if let Some(i) = index.filter(|&i| i >= self.root.materials.len()) {
            return Err(self.dangling(
                "a primitive's material".to_string(),
                i,
                "materials",
                self.root.materials.len(),
            ));
        }
        let json = index.and_then(|i| self.root.materials.get(i));
        let mut material = Material {
            name: json
                .and_then(|m| m.name.clone())
                .unwrap_or_else(|| match index {
                    Some(i) => format!("material {i}"),
                    None => "default".into(),
                }),
            ..Material::default()
        };
        let mut uv_set = 0;
        if let Some(json) = json {
            let m = index.unwrap_or_default();
            let factor = json.pbr_metallic_roughness.base_color_factor.0;
            if factor.iter().all(|c| c.is_finite()) {
                material.base_color_factor = factor.map(|c| c.clamp(0.0, 1.0));
            } else {
                self.warn(format!(
                    "material {m} has a non-finite baseColorFactor; white is used"
                ));
            }
            material.unlit = json.extensions.as_ref().is_some_and(|e| e.unlit.is_some());
            let pbr = &json.pbr_metallic_roughness;
            let unit = |v: f32, default: f32| {
                if v.is_finite() {
                    v.clamp(0.0, 1.0)
                } else {
                    default
                }
            };
            material.metallic_roughness = Some(MetallicRoughness {
                perceptual_roughness: unit(pbr.roughness_factor.0, 1.0),
                metallic: unit(pbr.metallic_factor.0, 1.0),
                texture: None,
            });
            material.alpha_mode = match json.alpha_mode {
                Checked::Valid(json::material::AlphaMode::Mask) => AlphaMode::Mask {
                    cutoff: json
                        .alpha_cutoff
                        .map(|c| c.0)
                        .filter(|c| c.is_finite())
                        .unwrap_or(0.5)
                        .max(0.0),
                },
                Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
                _ => AlphaMode::Opaque,
            };
            if material.alpha_mode == AlphaMode::Blend {
                // One message for the whole file (warn() drops repeats).
                self.warn(
                    "alpha mode BLEND is approximated: blended meshes are drawn after the opaque ones, sorted back to front by their centres, without depth writes; triangles within a mesh are not sorted".into(),
                );
            }
            let strength = json
                .extensions
                .as_ref()
                .and_then(|e| e.emissive_strength.as_ref())
                .map_or(1.0, |s| s.emissive_strength.0);
            let emissive = json.emissive_factor.0.map(|c| c * strength);
            if emissive.iter().all(|c| c.is_finite()) {
                material.emissive_factor = emissive.map(|c| c.max(0.0));
            } else {
                self.warn(format!(
                    "material {m} has a non-finite emissive factor or strength; it does not emit"
                ));
            }
            if let Some(info) = &pbr.base_color_texture {
                let member = format!("materials[{m}].pbrMetallicRoughness.baseColorTexture");
                if let Some((texture, sampler, uv, set)) = self.texture_info(info, &member)? {
                    material.base_color_texture = Some(texture);
                    material.base_color_sampler = sampler;
                    material.base_color_uv = uv;
                    uv_set = set;
                }
            }
            if let Some(info) = &json.emissive_texture {
                let member = format!("materials[{m}].emissiveTexture");
                if let Some((texture, sampler, uv, set)) = self.texture_info(info, &member)? {
                    if material.base_color_texture.is_some() && set != uv_set {
                        // Vertices carry one UV set, the base colour's.
                        self.unsupported(format!(
                            "an emissive texture on another TEXCOORD set than the base colour (material {m}; it uses TEXCOORD_{uv_set})"
                        ));
                    } else {
                        uv_set = set;
                    }
                    material.emissive_texture = Some(texture);
                    material.emissive_sampler = sampler;
                    material.emissive_uv = uv;
                }
            }
            if let Some(info) = &pbr.metallic_roughness_texture {
                let texture = self.metallic_roughness_texture(m, info, uv_set)?;
                if let (Some(texture), Some(pbr)) = (texture, &mut material.metallic_roughness) {
                    pbr.texture = Some(texture);
                }
            }
            material.clearcoat = self.clearcoat(m, json);
            if let Some(normal) = &json.normal_texture {
                let info = json::texture::Info {
                    index: normal.index,
                    tex_coord: normal.tex_coord,
                    extensions: None,
                    extras: Default::default(),
                };
                let member = format!("materials[{m}].normalTexture");
                if let Some(binding) = self.optional_texture(&member, &info, uv_set)? {
                    let scale = if normal.scale.is_finite() {
                        normal.scale
                    } else {
                        self.warn(format!("{member}.scale is not finite; 1 is used"));
                        1.0
                    };
                    material.normal_texture = Some(NormalMap { binding, scale });
                }
            }
            if json.occlusion_texture.is_some() {
                self.unsupported("occlusion textures");
            }
            if json.double_sided {
                self.unsupported("doubleSided materials (back faces are culled)");
            }
        }
        let slot = self.materials.len();
        self.materials.push(material);
        self.uv_sets.push(uv_set);
        self.meshes
            .push(Mesh::new(self.materials[slot].name.clone(), slot));
        self.material_map.insert(key, slot);
        Ok(slot)
    }

    /// The texture of a material's `info` (JSON path `member`): its slot in the scene's
    /// textures, its sampler, its `KHR_texture_transform` and the UV set it reads (the
    /// extension's `texCoord` overrides the info's). `None` when the texture has no PNG or
    /// JPEG source.
    fn texture_info(
        &mut self,
        info: &json::texture::Info,
        member: &str,
    ) -> Result<Option<(usize, Sampler, UvTransform, u32)>, GltfError> {
        let t = info.index.value();
        let Some(texture) = self.root.textures.get(t) else {
            return Err(self.dangling(
                format!("{member}.index"),
                t,
                "textures",
                self.root.textures.len(),
            ));
        };
        let image = texture.source.value();
        if image == u32::MAX as usize {
            // No `source`: the image comes from an extension (KTX2, WebP, DDS).
            self.warn(format!(
                "texture {t} has no PNG or JPEG source; {member} is ignored"
            ));
            return Ok(None);
        }
        if image >= self.root.images.len() {
            return Err(self.dangling(
                format!("textures[{t}].source"),
                image,
                "images",
                self.root.images.len(),
            ));
        }
        let sampler = match texture.sampler {
            None => Sampler::default(),
            Some(s) => match self.root.samplers.get(s.value()) {
                Some(json) => sampler(json),
                None => {
                    return Err(self.dangling(
                        format!("textures[{t}].sampler"),
                        s.value(),
                        "samplers",
                        self.root.samplers.len(),
                    ))
                }
            },
        };
        let (uv, set) = match info
            .extensions
            .as_ref()
            .and_then(|e| e.texture_transform.as_ref())
        {
            Some(transform) => {
                let uv = UvTransform::from_offset_rotation_scale(
                    transform.offset.0,
                    transform.rotation.0,
                    transform.scale.0,
                );
                let uv = if uv.rows.iter().flatten().all(|v| v.is_finite()) {
                    uv
                } else {
                    self.warn(format!(
                        "{member}: KHR_texture_transform is not finite; ignored"
                    ));
                    UvTransform::IDENTITY
                };
                (uv, transform.tex_coord.unwrap_or(info.tex_coord))
            }
            None => (UvTransform::IDENTITY, info.tex_coord),
        };
        Ok(Some((self.texture(image)?, sampler, uv, set)))
    }

    /// Material `m`'s `KHR_materials_clearcoat` factors, if it has the extension. Its textures
    /// are named in the unsupported warning: the factors apply alone.
    fn clearcoat(&mut self, m: usize, json: &json::Material) -> Option<Clearcoat> {
        let coat = json
            .extensions
            .as_ref()?
            .others
            .get("KHR_materials_clearcoat")?;
        let factor = |key: &str| {
            let value = coat.get(key).and_then(|v| v.as_f64()).unwrap_or(0.0) as f32;
            if value.is_finite() {
                value.clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let textures = [
            "clearcoatTexture",
            "clearcoatRoughnessTexture",
            "clearcoatNormalTexture",
        ];
        if textures.iter().any(|t| coat.get(t).is_some()) {
            self.unsupported("KHR_materials_clearcoat textures (the factors apply)");
        }
        if !coat.is_object() {
            self.warn(format!(
                "materials[{m}].extensions.KHR_materials_clearcoat is not an object; no coat"
            ));
            return None;
        }
        Some(Clearcoat {
            factor: factor("clearcoatFactor"),
            perceptual_roughness: factor("clearcoatRoughnessFactor"),
        })
    }

    /// Material `m`'s metallic-roughness texture, read on the vertices' UV set `uv_set`.
    /// A texture that is missing or cannot be decoded is one warning, and the material keeps
    /// its factors: per-pixel roughness is a refinement, unlike a base colour.
    fn metallic_roughness_texture(
        &mut self,
        m: usize,
        info: &json::texture::Info,
        uv_set: u32,
    ) -> Result<Option<TextureBinding>, GltfError> {
        let member = format!("materials[{m}].pbrMetallicRoughness.metallicRoughnessTexture");
        self.optional_texture(&member, info, uv_set)
    }

    /// A texture that refines a material (metallic-roughness, normal) at JSON path `member`:
    /// a missing or undecodable image, or another UV set than the vertices carry, is one
    /// warning and `None`.
    fn optional_texture(
        &mut self,
        member: &str,
        info: &json::texture::Info,
        uv_set: u32,
    ) -> Result<Option<TextureBinding>, GltfError> {
        let found = match self.texture_info(info, member) {
            Ok(found) => found,
            // A missing or undecodable image; a dangling index or a path outside the folder is
            // a broken file, refused as for any texture.
            Err(e @ (GltfError::Io { .. } | GltfError::Image { .. })) => {
                self.warn(format!("{member}: {e}; it is not used"));
                return Ok(None);
            }
            Err(e) => return Err(e),
        };
        let Some((texture, sampler, uv, set)) = found else {
            return Ok(None);
        };
        if set != uv_set {
            self.warn(format!(
                "{member} reads TEXCOORD_{set}, but the vertices carry TEXCOORD_{uv_set}; it is not used"
            ));
            return Ok(None);
        }
        Ok(Some(TextureBinding {
            texture,
            sampler,
            uv,
        }))
    }

    fn texture(&mut self, image: usize) -> Result<usize, GltfError> {
        if let Some(&slot) = self.texture_map.get(&image) {
            return Ok(slot);
        }
        let texture = images::load_image(self.root, &mut self.data, self.file, image, self.limits)?;
        self.textures.push(texture);
        self.texture_map.insert(image, self.textures.len() - 1);
        Ok(self.textures.len() - 1)
    }

    fn attribute(&self, primitive: &json::mesh::Primitive, semantic: Semantic) -> Option<usize> {
        primitive
            .attributes
            .get(&Checked::Valid(semantic))
            .map(|a| a.value())
    }

    fn add_primitive(
        &mut self,
        mesh: usize,
        index: usize,
        primitive: &json::mesh::Primitive,
        world: Mat4,
    ) -> Result<(), GltfError> {
        let what = format!("mesh {mesh} primitive {index}");
        let Some(mode) = self.primitive_mode(&what, primitive) else {
            return Ok(());
        };
        self.check_references(mesh, index, primitive)?;
        let Some(position_accessor) = self.attribute(primitive, Semantic::Positions) else {
            self.warn(format!("{what}: has no POSITION attribute; skipped"));
            return Ok(());
        };
        let positions = self.data.read_f32(position_accessor, 3)?;
        let positions: Vec<Vec3> = positions.chunks_exact(3).map(Vec3::from_slice).collect();
        let vertex_count = positions.len();
        let normals = self.read_normals(&what, primitive, vertex_count)?;
        let material = self.material(primitive.material.map(|m| m.value()))?;
        let textured = self.materials[material].base_color_texture.is_some()
            || self.materials[material].emissive_texture.is_some();
        let uv_set = self.uv_sets[material];
        let colors = self.vertex_colors(primitive, &what, vertex_count)?;
        if primitive.targets.as_ref().is_some_and(|t| !t.is_empty()) {
            self.unsupported("morph targets");
        }
        let uvs = self.read_uvs(&what, primitive, uv_set, vertex_count, textured)?;
        let place = (mesh, index);
        let Some(mut triangles) =
            self.primitive_triangles(&what, place, mode, primitive, &positions)?
        else {
            return Ok(());
        };
        let linear = Mat3::from_mat4(world);
        let determinant = linear.determinant();
        if determinant.abs() < 1e-30 || !determinant.is_finite() {
            self.warn(format!("{what}: its node transform is singular; skipped"));
            return Ok(());
        }
        let normal_matrix = linear.inverse().transpose();
        // A mirroring transform turns counter-clockwise into clockwise (glTF 3.7.4).
        if determinant < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let world_positions: Vec<Vec3> = positions
            .iter()
            .map(|&p| world.transform_point3(p))
            .collect();
        // Blended primitives each get a mesh of their own, which the renderer sorts back to
        // front; opaque ones share their material's mesh, one draw per material.
        let target = if self.materials[material].is_blended() {
            let name = format!(
                "{} (mesh {mesh} primitive {index})",
                self.materials[material].name
            );
            self.meshes.push(Mesh::new(name, material));
            self.meshes.len() - 1
        } else {
            material
        };
        let vertices = PrimitiveVertices {
            triangles: &triangles,
            world_positions: &world_positions,
            normals: normals.as_deref(),
            normal_matrix,
            uvs: uvs.as_deref(),
            colors: colors.as_deref(),
        };
        self.append_primitive(&what, target, &vertices);
        Ok(())
    }

    /// The primitive's mode where it is made of triangles (`None`, with a warning, for points,
    /// lines and unknown modes: skipped).
    fn primitive_mode(&mut self, what: &str, primitive: &json::mesh::Primitive) -> Option<Mode> {
        match primitive.mode {
            Checked::Valid(mode @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => {
                Some(mode)
            }
            Checked::Valid(other) => {
                self.warn(format!("{what}: mode {other:?} is not triangles; skipped"));
                None
            }
            Checked::Invalid => {
                self.warn(format!("{what}: unknown mode; skipped"));
                None
            }
        }
    }

    /// Checks the primitive's material, attribute and index references.
    fn check_references(
        &self,
        mesh: usize,
        index: usize,
        primitive: &json::mesh::Primitive,
    ) -> Result<(), GltfError> {
        if let Some(m) = primitive
            .material
            .filter(|m| m.value() >= self.root.materials.len())
        {
            return Err(self.dangling(
                format!("meshes[{mesh}].primitives[{index}].material"),
                m.value(),
                "materials",
                self.root.materials.len(),
            ));
        }
        for (semantic, accessor) in &primitive.attributes {
            if accessor.value() >= self.root.accessors.len() {
                let name = match semantic {
                    Checked::Valid(s) => s.to_string(),
                    Checked::Invalid => "?".into(),
                };
                return Err(self.dangling(
                    format!("meshes[{mesh}].primitives[{index}].attributes.{name}"),
                    accessor.value(),
                    "accessors",
                    self.root.accessors.len(),
                ));
            }
        }
        if let Some(a) = primitive
            .indices
            .filter(|a| a.value() >= self.root.accessors.len())
        {
            return Err(self.dangling(
                format!("meshes[{mesh}].primitives[{index}].indices"),
                a.value(),
                "accessors",
                self.root.accessors.len(),
            ));
        }
        Ok(())
    }

    /// `NORMAL` of a primitive; `None` without it or when it does not match the vertex count
    /// (with a warning: normals are generated).
    fn read_normals(
        &mut self,
        what: &str,
        primitive: &json::mesh::Primitive,
        vertex_count: usize,
    ) -> Result<Option<Vec<Vec3>>, GltfError> {
        Ok(match self.attribute(primitive, Semantic::Normals) {
            Some(accessor) => {
                let normals = self.data.read_f32(accessor, 3)?;
                if normals.len() / 3 == vertex_count {
                    Some(
                        normals
                            .chunks_exact(3)
                            .map(Vec3::from_slice)
                            .collect::<Vec<_>>(),
                    )
                } else {
                    self.warn(format!(
                        "{what}: NORMAL has {} elements but POSITION has {vertex_count}; normals are generated instead",
                        normals.len() / 3
                    ));
                    None
                }
            }
            None => None,
        })
    }

    /// `TEXCOORD_n` of a primitive (the set its material reads); `None` without it or when it
    /// does not match the vertex count (with a warning).
    fn read_uvs(
        &mut self,
        what: &str,
        primitive: &json::mesh::Primitive,
        uv_set: u32,
        vertex_count: usize,
        textured: bool,
    ) -> Result<Option<Vec<[f32; 2]>>, GltfError> {
        Ok(
            match self.attribute(primitive, Semantic::TexCoords(uv_set)) {
                Some(accessor) => {
                    let uvs = self.data.read_f32(accessor, 2)?;
                    if uvs.len() / 2 == vertex_count {
                        Some(
                            uvs.chunks_exact(2)
                                .map(|c| [c[0], c[1]])
                                .collect::<Vec<_>>(),
                        )
                    } else {
                        self.warn(format!(
                        "{what}: TEXCOORD_{uv_set} has {} elements but POSITION has {vertex_count}; ignored",
                        uvs.len() / 2
                    ));
                        None
                    }
                }
                None => {
                    if textured {
                        self.warn(format!(
                        "{what}: textured material without TEXCOORD_{uv_set}; the texture is sampled at (0, 0)"
                    ));
                    }
                    None
                }
            },
        )
    }

    /// The primitive's triangles, with those past its vertices or at non-finite positions
    /// dropped (with warnings), counted against the limits; `None` where none is left.
    fn primitive_triangles(
        &mut self,
        what: &str,
        (mesh, index): (usize, usize),
        mode: Mode,
        primitive: &json::mesh::Primitive,
        positions: &[Vec3],
    ) -> Result<Option<Vec<[u32; 3]>>, GltfError> {
        let vertex_count = positions.len();
        let indices = match primitive.indices {
            Some(accessor) => self.data.read_indices(accessor.value())?,
            None => (0..vertex_count as u32).collect(),
        };
        let (mut triangles, leftover) = assemble(mode, &indices);
        if leftover > 0 {
            self.warn(format!(
                "{what}: {} {} is not a whole number of triangles; the last {leftover} are ignored",
                indices.len(),
                if primitive.indices.is_some() {
                    "indices"
                } else {
                    "vertices"
                }
            ));
        }
        let total = triangles.len();
        triangles.retain(|t| t.iter().all(|&i| (i as usize) < vertex_count));
        let out_of_range = total - triangles.len();
        if out_of_range > 0 && triangles.is_empty() {
            return Err(GltfError::AllIndicesOutOfRange {
                file: self.file.to_path_buf(),
                mesh,
                primitive: index,
                triangles: total,
                vertex_count,
            });
        }
        if out_of_range > 0 {
            self.warn(format!(
                "{what}: dropped {out_of_range} of {total} triangles whose vertex indices are past its {vertex_count} vertices"
            ));
        }
        let before = triangles.len();
        triangles.retain(|t| t.iter().all(|&i| positions[i as usize].is_finite()));
        let non_finite = before - triangles.len();
        if non_finite > 0 {
            self.warn(format!(
                "{what}: dropped {non_finite} of {before} triangles with non-finite (NaN or infinite) positions"
            ));
        }
        if triangles.is_empty() {
            if total > 0 {
                self.warn(format!("{what}: no triangles left; skipped"));
            }
            return Ok(None);
        }
        self.triangles += triangles.len() as u64;
        if self.triangles > self.limits.max_triangles {
            return Err(GltfError::Limits {
                file: self.file.to_path_buf(),
                source: LimitError::TooManyTriangles {
                    triangles: self.triangles,
                    max: self.limits.max_triangles,
                },
            });
        }
        Ok(Some(triangles))
    }

    /// Appends the primitive's vertices (smooth where it has normals, flat where not) and
    /// triangles to mesh `target`, with their vertex colours.
    fn append_primitive(&mut self, what: &str, target: usize, p: &PrimitiveVertices<'_>) {
        let vertex_count = p.world_positions.len();
        let uv = |i: u32| {
            p.uvs.map_or([0.0; 2], |uvs| {
                let [u, v] = uvs[i as usize];
                if u.is_finite() && v.is_finite() {
                    [u, v]
                } else {
                    [0.0; 2]
                }
            })
        };
        let (triangles, world_positions) = (p.triangles, p.world_positions);
        let first_vertex = self.meshes[target].vertices.len();
        // For each vertex appended, the primitive's vertex it came from (for COLOR_0).
        let mut source: Vec<u32> = Vec::new();
        let out = &mut self.meshes[target];
        match p.normals {
            Some(normals) => {
                let (vertices, indices, repaired) =
                    smooth_vertices(triangles, world_positions, normals, p.normal_matrix, uv);
                source = used_vertices(triangles, vertex_count);
                if repaired.renormalised + repaired.replaced > 0 {
                    let message = format!(
                        "{what}: renormalised {} non-unit normals and replaced {} zero-length or non-finite normals with face normals",
                        repaired.renormalised, repaired.replaced
                    );
                    let base = out.vertices.len() as u32;
                    out.vertices.extend(vertices);
                    out.indices.extend(indices.iter().map(|i| i + base));
                    self.warn(message);
                } else {
                    let base = out.vertices.len() as u32;
                    out.vertices.extend(vertices);
                    out.indices.extend(indices.iter().map(|i| i + base));
                }
            }
            None => {
                // glTF 3.7.2.1: without normals, flat normals.
                for t in triangles {
                    let [a, b, c] = t.map(|i| world_positions[i as usize]);
                    let normal = (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Y);
                    for &i in t {
                        let n = out.push_vertex(world_positions[i as usize], normal, uv(i));
                        out.indices.push(n);
                        source.push(i);
                    }
                }
            }
        }
        if let Some(colors) = p.colors {
            let out = &mut self.meshes[target];
            for (vertex, &i) in out.vertices[first_vertex..].iter_mut().zip(&source) {
                vertex.color = colors[i as usize];
            }
        }
    }

    /// `COLOR_0` of a primitive, encoded for [`Vertex::color`]: RGB or RGBA, float or
    /// normalized unsigned byte or short (glTF 3.7.2.1); `None` without it or when it does not
    /// match the vertex count (with a warning).
    fn vertex_colors(
        &mut self,
        primitive: &json::mesh::Primitive,
        what: &str,
        vertex_count: usize,
    ) -> Result<Option<Vec<[u16; 4]>>, GltfError> {
        let Some(accessor) = self.attribute(primitive, Semantic::Colors(0)) else {
            return Ok(None);
        };
        let components = match self.root.accessors.get(accessor).map(|a| a.type_) {
            Some(Checked::Valid(json::accessor::Type::Vec3)) => 3,
            Some(Checked::Valid(json::accessor::Type::Vec4)) => 4,
            _ => {
                self.warn(format!(
                    "{what}: COLOR_0 is neither VEC3 nor VEC4; vertex colours are ignored"
                ));
                return Ok(None);
            }
        };
        let values = self.data.read_f32(accessor, components)?;
        if values.len() / components != vertex_count {
            self.warn(format!(
                "{what}: COLOR_0 has {} elements but POSITION has {vertex_count}; vertex colours are ignored",
                values.len() / components
            ));
            return Ok(None);
        }
        Ok(Some(
            values
                .chunks_exact(components)
                .map(|c| Vertex::encode_color([c[0], c[1], c[2], c.get(3).copied().unwrap_or(1.0)]))
                .collect(),
        ))
    }
}

/// The primitive's vertices in the order [`smooth_vertices`] compacts them to (first use).
/// A primitive's vertex data, ready to append to a mesh.
struct PrimitiveVertices<'a> {
    triangles: &'a [[u32; 3]],
    world_positions: &'a [Vec3],
    /// In the primitive's own space (`normal_matrix` takes them to world space).
    normals: Option<&'a [Vec3]>,
    normal_matrix: Mat3,
    uvs: Option<&'a [[f32; 2]]>,
    colors: Option<&'a [[u16; 4]]>,
}

fn used_vertices(triangles: &[[u32; 3]], vertex_count: usize) -> Vec<u32> {
    let mut seen = vec![false; vertex_count];
    let mut used = Vec::new();
    for &i in triangles.iter().flatten() {
        if !std::mem::replace(&mut seen[i as usize], true) {
            used.push(i);
        }
    }
    used
}

/// Our sampler for a glTF sampler: wraps and filters; invalid enum values keep the defaults
/// (glTF's validator reports them, and repeat/linear is what a viewer does without a sampler).
fn sampler(json: &json::texture::Sampler) -> Sampler {
    use json::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |mode: Checked<WrappingMode>| match mode {
        Checked::Valid(WrappingMode::ClampToEdge) => Wrap::ClampToEdge,
        Checked::Valid(WrappingMode::MirroredRepeat) => Wrap::MirroredRepeat,
        _ => Wrap::Repeat,
    };
    let mag_filter = match json.mag_filter {
        Some(Checked::Valid(MagFilter::Nearest)) => Filter::Nearest,
        _ => Filter::Linear,
    };
    let (min_filter, mipmap_filter) = match json.min_filter {
        Some(Checked::Valid(MinFilter::Nearest)) => (Filter::Nearest, None),
        Some(Checked::Valid(MinFilter::Linear)) => (Filter::Linear, None),
        Some(Checked::Valid(MinFilter::NearestMipmapNearest)) => {
            (Filter::Nearest, Some(Filter::Nearest))
        }
        Some(Checked::Valid(MinFilter::LinearMipmapNearest)) => {
            (Filter::Linear, Some(Filter::Nearest))
        }
        Some(Checked::Valid(MinFilter::NearestMipmapLinear)) => {
            (Filter::Nearest, Some(Filter::Linear))
        }
        _ => (Filter::Linear, Some(Filter::Linear)),
    };
    Sampler {
        wrap_u: wrap(json.wrap_s),
        wrap_v: wrap(json.wrap_t),
        mag_filter,
        min_filter,
        mipmap_filter,
    }
}

/// How many normals were repaired.
#[derive(Default)]
struct Repairs {
    renormalised: usize,
    replaced: usize,
}

/// The vertices the triangles use (compacted, so dropped vertices with non-finite positions do
/// not survive), with transformed, unit normals; zero or non-finite normals become the
/// area-weighted average of the faces around the vertex.
fn smooth_vertices(
    triangles: &[[u32; 3]],
    positions: &[Vec3],
    normals: &[Vec3],
    normal_matrix: Mat3,
    uv: impl Fn(u32) -> [f32; 2],
) -> (Vec<Vertex>, Vec<u32>, Repairs) {
    let mut remap = vec![u32::MAX; positions.len()];
    let mut used = Vec::new();
    let mut indices = Vec::with_capacity(triangles.len() * 3);
    for t in triangles {
        for &i in t {
            let slot = &mut remap[i as usize];
            if *slot == u32::MAX {
                *slot = used.len() as u32;
                used.push(i);
            }
            indices.push(*slot);
        }
    }
    let mut repairs = Repairs::default();
    let mut bad = vec![false; used.len()];
    let mut vertices: Vec<Vertex> = used
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            let local = normals[i as usize];
            let length = local.length();
            let normal = if !local.is_finite() || length < 1e-6 {
                repairs.replaced += 1;
                bad[k] = true;
                Vec3::ZERO
            } else {
                if (length - 1.0).abs() > 1e-3 {
                    repairs.renormalised += 1;
                }
                (normal_matrix * local).try_normalize().unwrap_or(Vec3::Y)
            };
            Vertex::new(positions[i as usize], normal, uv(i))
        })
        .collect();
    if repairs.replaced > 0 {
        let mut sums = vec![Vec3::ZERO; used.len()];
        for t in indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| vertices[i as usize].position());
            // Not normalised: the cross product's length weights by area.
            let face = (b - a).cross(c - a);
            for &i in t {
                sums[i as usize] += face;
            }
        }
        for (k, vertex) in vertices.iter_mut().enumerate() {
            if bad[k] {
                vertex.normal = sums[k].try_normalize().unwrap_or(Vec3::Y).to_array();
            }
        }
    }
    (vertices, indices, repairs)
}

/// Triangles of a list, strip or fan (glTF 3.7.2.1), and how many trailing indices are left
/// over in a list.
fn assemble(mode: Mode, indices: &[u32]) -> (Vec<[u32; 3]>, usize) {
    match mode {
        Mode::TriangleStrip => {
            let triangles = (0..indices.len().saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [indices[i], indices[i + 1], indices[i + 2]]
                    } else {
                        [indices[i + 1], indices[i], indices[i + 2]]
                    }
                })
                .collect();
            (triangles, 0)
        }
        Mode::TriangleFan => {
            let triangles = (1..indices.len().saturating_sub(1))
                .map(|i| [indices[0], indices[i], indices[i + 1]])
                .collect();
            (triangles, 0)
        }
        _ => {
            let chunks = indices.chunks_exact(3);
            let leftover = chunks.remainder().len();
            (chunks.map(|c| [c[0], c[1], c[2]]).collect(), leftover)
        }
    }
}

/// A node's local transform: its matrix, or translation * rotation * scale.
fn node_transform(node: &json::Node) -> Mat4 {
    if let Some(matrix) = node.matrix {
        return Mat4::from_cols_array(&matrix);
    }
    let translation = node.translation.map_or(Vec3::ZERO, Vec3::from_array);
    let rotation = node
        .rotation
        .map(|r| Quat::from_array(r.0))
        .and_then(|q| {
            let length = q.length();
            (length.is_finite() && length > 1e-6).then(|| q / length)
        })
        .unwrap_or(Quat::IDENTITY);
    let scale = node.scale.map_or(Vec3::ONE, Vec3::from_array);
    Mat4::from_scale_rotation_translation(scale, rotation, translation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_keep_counter_clockwise_winding() {
        let (strip, _) = assemble(Mode::TriangleStrip, &[0, 1, 2, 3]);
        assert_eq!(strip, vec![[0, 1, 2], [2, 1, 3]]);
        let (fan, _) = assemble(Mode::TriangleFan, &[0, 1, 2, 3]);
        assert_eq!(fan, vec![[0, 1, 2], [0, 2, 3]]);
        let (list, leftover) = assemble(Mode::Triangles, &[0, 1, 2, 3, 4]);
        assert_eq!((list, leftover), (vec![[0, 1, 2]], 2));
        assert_eq!(
            assemble(Mode::TriangleStrip, &[0]).0,
            Vec::<[u32; 3]>::new()
        );
    }

    #[test]
    fn zero_and_long_normals_are_repaired() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let normals = [Vec3::ZERO, Vec3::Y * 3.0, Vec3::new(f32::NAN, 0.0, 0.0)];
        // Counter-clockwise seen from +y: 0, 2, 1.
        let (vertices, indices, repairs) =
            smooth_vertices(&[[0, 2, 1]], &positions, &normals, Mat3::IDENTITY, |_| {
                [0.0; 2]
            });
        assert_eq!(indices, vec![0, 1, 2]);
        assert_eq!((repairs.renormalised, repairs.replaced), (1, 2));
        for v in &vertices {
            assert!((v.normal() - Vec3::Y).length() < 1e-6, "{:?}", v.normal);
        }
    }
}
