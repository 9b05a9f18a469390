//! The scene container and the small value types around it: materials, the reflector plane,
//! named camera views and bounding boxes.

use glam::{Mat4, Vec3};

use crate::{Light, Mesh, SceneError, Texture, MAX_LIGHTS};

/// How a mesh is shaded.
///
/// The base colour is `base_color_factor * texture(base_color_uv(uv)) * vertex colour`; lit
/// materials are Lambert-shaded, then the emission `emissive_factor *
/// emissive_texture(emissive_uv(uv))` is added unlit (glTF's emissive, already multiplied by
/// `KHR_materials_emissive_strength`).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Human-readable name, for debugging and error messages.
    pub name: String,
    /// linear RGBA multiplier
    pub base_color_factor: [f32; 4],
    /// Index into [`Scene::textures`] of the base colour texture, if any.
    pub base_color_texture: Option<usize>,
    /// shade without lighting (emitters, markers)
    pub unlit: bool,
    /// Maps the vertex UV to the base colour texture's coordinates (`KHR_texture_transform`).
    pub base_color_uv: UvTransform,
    /// How the base colour texture is sampled.
    pub base_color_sampler: Sampler,
    /// Linear RGB emission added after lighting, in the units of the base colour (1 = as bright
    /// as an unlit white surface); zero for non-emitters.
    pub emissive_factor: [f32; 3],
    /// Index into [`Scene::textures`] of the emissive texture (sRGB), if any.
    pub emissive_texture: Option<usize>,
    /// Maps the vertex UV to the emissive texture's coordinates.
    pub emissive_uv: UvTransform,
    /// How the emissive texture is sampled.
    pub emissive_sampler: Sampler,
    /// How alpha (base colour alpha times vertex alpha) is used.
    pub alpha_mode: AlphaMode,
    /// glTF's `pbrMetallicRoughness` factors where the material came from a glTF file
    /// (`None` for the cathedral and for added ground planes); see [`Scene::floor_pbr`].
    pub metallic_roughness: Option<MetallicRoughness>,
    /// glTF's `normalTexture` (tangent space, +Y up), when it loaded; a floor's reflection
    /// follows it (docs/materials.md), the objects' shading does not.
    pub normal_texture: Option<NormalMap>,
    /// `KHR_materials_clearcoat`'s factors, when the material has the extension; a floor's
    /// reflection takes the coat's lobe over the base's (docs/materials.md).
    pub clearcoat: Option<Clearcoat>,
}

/// A clear coat (`KHR_materials_clearcoat`): a smooth dielectric layer (ior 1.5) over the
/// base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearcoat {
    /// `clearcoatFactor` in [0, 1]: 0 is no coat.
    pub factor: f32,
    /// `clearcoatRoughnessFactor` in [0, 1] (perceptual; GGX alpha is its square).
    pub perceptual_roughness: f32,
}

/// A material's normal map: the texture and glTF's `scale` of its X and Y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMap {
    /// The texture (linear; RGB is the tangent-space normal times 0.5 plus 0.5).
    pub binding: TextureBinding,
    /// `normalTexture.scale`.
    pub scale: f32,
}

impl Default for Material {
    /// A lit, opaque, white, untextured material without emission.
    fn default() -> Self {
        Self {
            name: String::new(),
            base_color_factor: [1.0; 4],
            base_color_texture: None,
            unlit: false,
            base_color_uv: UvTransform::IDENTITY,
            base_color_sampler: Sampler::default(),
            emissive_factor: [0.0; 3],
            emissive_texture: None,
            emissive_uv: UvTransform::IDENTITY,
            emissive_sampler: Sampler::default(),
            alpha_mode: AlphaMode::Opaque,
            metallic_roughness: None,
            normal_texture: None,
            clearcoat: None,
        }
    }
}

impl Material {
    /// A lit material with a white factor and the given texture.
    pub fn textured(name: impl Into<String>, texture: usize) -> Self {
        Self {
            name: name.into(),
            base_color_texture: Some(texture),
            ..Self::default()
        }
    }

    /// Whether the material is drawn in the blended (transparent) group.
    pub fn is_blended(&self) -> bool {
        self.alpha_mode == AlphaMode::Blend
    }

    /// Whether the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emissive_factor.iter().any(|&c| c > 0.0)
    }
}

/// How a material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum AlphaMode {
    /// Alpha is ignored; the surface is opaque.
    #[default]
    Opaque,
    /// Fragments with alpha below `cutoff` are discarded (in the main and mirrored pass), the
    /// rest are opaque.
    Mask {
        /// glTF `alphaCutoff` (default 0.5).
        cutoff: f32,
    },
    /// Alpha-blended over what is behind. An approximation (see the renderer): blended
    /// meshes are drawn after the opaque ones, sorted back to front by their centre, without
    /// writing depth; triangles within one mesh are not sorted.
    Blend,
}

/// An affine map of texture coordinates, `uv' = [m00 m01 m02; m10 m11 m12] (u, v, 1)`:
/// `KHR_texture_transform`'s `T * R * S` (translation, rotation, scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// First row: u' = m[0][0] u + m[0][1] v + m[0][2].
    pub rows: [[f32; 3]; 2],
}

impl UvTransform {
    /// The identity.
    pub const IDENTITY: UvTransform = UvTransform {
        rows: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    };

    /// `KHR_texture_transform`: translation `offset`, rotation `rotation_rad` (counter-clockwise
    /// in UV space, i.e. clockwise as seen on an image with v down, as the spec defines), scale.
    pub fn from_offset_rotation_scale(
        offset: [f32; 2],
        rotation_rad: f32,
        scale: [f32; 2],
    ) -> Self {
        let (s, c) = rotation_rad.sin_cos();
        // The spec's matrices: T * R * S with R = [c s; -s c].
        UvTransform {
            rows: [
                [c * scale[0], s * scale[1], offset[0]],
                [-s * scale[0], c * scale[1], offset[1]],
            ],
        }
    }

    /// Applies the map to `uv`.
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let [r0, r1] = self.rows;
        [
            r0[0] * uv[0] + r0[1] * uv[1] + r0[2],
            r1[0] * uv[0] + r1[1] * uv[1] + r1[2],
        ]
    }

    /// Whether this is the identity.
    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }
}

/// How texture coordinates outside [0, 1] are handled (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Wrap {
    /// Tile (glTF's default).
    #[default]
    Repeat,
    /// Use the edge texel.
    ClampToEdge,
    /// Tile, mirroring every other copy.
    MirroredRepeat,
}

/// Texel filter (glTF sampler `magFilter`/`minFilter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Filter {
    /// Nearest texel.
    Nearest,
    /// Bilinear.
    #[default]
    Linear,
}

/// How a texture is sampled. The default is what glTF leaves to the implementation when a
/// sampler is absent: repeat, trilinear.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sampler {
    /// Along u (glTF `wrapS`).
    pub wrap_u: Wrap,
    /// Along v (glTF `wrapT`).
    pub wrap_v: Wrap,
    /// Magnification filter.
    pub mag_filter: Filter,
    /// Minification filter within a mip level.
    pub min_filter: Filter,
    /// Filter between mip levels; `None` samples level 0 only (glTF's `NEAREST`/`LINEAR`
    /// minification without mipmaps).
    pub mipmap_filter: Option<Filter>,
}

impl Default for Sampler {
    fn default() -> Self {
        Self {
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            mag_filter: Filter::Linear,
            min_filter: Filter::Linear,
            mipmap_filter: Some(Filter::Linear),
        }
    }
}

/// glTF's `pbrMetallicRoughness` factors of a material, and its metallic-roughness texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetallicRoughness {
    /// `roughnessFactor` in [0, 1] (perceptual roughness; GGX alpha is its square).
    pub perceptual_roughness: f32,
    /// `metallicFactor` in [0, 1].
    pub metallic: f32,
    /// `metallicRoughnessTexture` (linear; green is roughness, blue metalness, each times its
    /// factor), when it loaded. It reads the vertices' UV set, as the base colour does.
    pub texture: Option<TextureBinding>,
}

/// A material texture: which of [`Scene::textures`], how it is sampled, and how the vertex UVs
/// map to its coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureBinding {
    /// Index into [`Scene::textures`].
    pub texture: usize,
    /// How it is sampled.
    pub sampler: Sampler,
    /// Maps the vertex UV to the texture's coordinates (`KHR_texture_transform`).
    pub uv: UvTransform,
}

/// The PBR description of the reflector's own material, for a physically based reflection
/// model: where the floor came from glTF triangles, their material's factors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorPbr {
    /// glTF `roughnessFactor` in [0, 1] (perceptual roughness; GGX alpha = its square).
    pub perceptual_roughness: f32,
    /// glTF `metallicFactor` in [0, 1].
    pub metallic: f32,
    /// glTF `baseColorFactor`, linear RGBA (the base colour texture is not folded in).
    pub base_color: [f32; 4],
    /// The metallic-roughness texture, for per-pixel roughness and metalness.
    pub metallic_roughness_texture: Option<TextureBinding>,
    /// The normal map, for the reflection's per-pixel direction.
    pub normal_texture: Option<NormalMap>,
    /// The clear coat, if the material has one.
    pub clearcoat: Option<Clearcoat>,
}

/// An infinite plane: the points `p` with `normal.dot(p) + offset == 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// unit normal
    pub normal: Vec3,
    /// Signed offset in metres: minus the distance of the plane from the origin along `normal`.
    pub offset: f32,
}

// glossy-reflect's `ReflectorPlane` is the same plane with the same maths. Both stay: this
// crate is the GPU-free scene model and must not depend on glossy-reflect (wgpu), glossy-reflect
// takes planes from any engine and must not depend on a scene format, and glossy-optics, the
// one crate below both, is f64 maths without glam. The renderer converts one into the other
// (`glossy_renderer::reflector_plane`); one `Plane` is issue 22's shared-helpers step.
impl Plane {
    /// The horizontal plane at `height_m`, normal +y (a floor seen from above).
    pub fn y(height_m: f32) -> Plane {
        Plane {
            normal: Vec3::Y,
            offset: -height_m,
        }
    }

    /// The plane through `point` with the given normal (normalised here); `None` when the normal
    /// has no direction.
    pub fn from_point_normal(point: Vec3, normal: Vec3) -> Option<Plane> {
        let normal = normal.try_normalize()?;
        Some(Plane {
            normal,
            offset: -normal.dot(point),
        })
    }

    /// Signed height of `p` above the plane in metres (positive on the normal's side).
    pub fn height_of(&self, p: Vec3) -> f32 {
        self.normal.dot(p) + self.offset
    }

    /// The mirror image of `p` in the plane.
    pub fn reflect_point(&self, p: Vec3) -> Vec3 {
        p - 2.0 * self.height_of(p) * self.normal
    }

    /// The affine matrix that mirrors world space in the plane (`M * p` = [`Plane::reflect_point`]).
    /// It flips handedness, so geometry drawn through it needs its front-face winding inverted.
    pub fn reflection_matrix(&self) -> Mat4 {
        let n = self.normal;
        let d = self.offset;
        Mat4::from_cols_array(&[
            1.0 - 2.0 * n.x * n.x,
            -2.0 * n.x * n.y,
            -2.0 * n.x * n.z,
            0.0,
            -2.0 * n.y * n.x,
            1.0 - 2.0 * n.y * n.y,
            -2.0 * n.y * n.z,
            0.0,
            -2.0 * n.z * n.x,
            -2.0 * n.z * n.y,
            1.0 - 2.0 * n.z * n.z,
            0.0,
            -2.0 * d * n.x,
            -2.0 * d * n.y,
            -2.0 * d * n.z,
            1.0,
        ])
    }
}

/// The planar glossy reflector of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reflector {
    /// The reflecting plane; scene content in front of it (on the normal side) is mirrored.
    pub plane: Plane,
    /// index of the mesh that is the reflecting floor (drawn writing the stencil mask, skipped in the mirrored pass)
    pub mesh: usize,
}

/// A named camera: a pinhole looking from `eye` to `target`, +y up.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedView {
    /// Name used on the command line and in golden-image file names.
    pub name: String,
    /// Eye position in metres.
    pub eye: Vec3,
    /// A point the camera looks at, in metres.
    pub target: Vec3,
    /// Vertical field of view in degrees (of a perspective camera; an orthographic one keeps
    /// a field of view for interactive use, e.g. the viewer switching to perspective).
    pub fov_y_deg: f32,
    /// `Some(half height in metres)` for an orthographic camera (glTF `ymag`): the view
    /// volume is `2 * half height` tall, as wide as the image's aspect ratio makes it.
    /// `None`: perspective.
    pub ortho_half_height_m: Option<f32>,
}

impl NamedView {
    /// Unit viewing direction.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye).normalize_or_zero()
    }

    /// Right-handed world-to-view matrix (camera looks down -z in view space, +y up).
    pub fn view_matrix(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye, self.target, Vec3::Y)
    }

    /// Checks that the view yields a usable camera.
    pub fn validate(&self) -> Result<(), SceneError> {
        let invalid = |reason: &str| SceneError::InvalidView {
            name: self.name.clone(),
            reason: reason.to_owned(),
        };
        if !self.eye.is_finite() || !self.target.is_finite() || !self.fov_y_deg.is_finite() {
            return Err(invalid("non-finite eye, target or field of view"));
        }
        let forward = self.target - self.eye;
        if forward.length() < 1e-6 {
            return Err(invalid("eye and target coincide"));
        }
        // look_at with +y up degenerates when looking straight up or down.
        if forward.normalize().cross(Vec3::Y).length() < 1e-4 {
            return Err(invalid(
                "looks straight up or down, so +y cannot be the up vector",
            ));
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(invalid("field of view must lie in (0, 180) degrees"));
        }
        if let Some(half_height_m) = self.ortho_half_height_m {
            if !(half_height_m.is_finite() && half_height_m > 0.0) {
                return Err(invalid(
                    "an orthographic camera needs a finite, positive height",
                ));
            }
        }
        Ok(())
    }
}

/// An axis-aligned bounding box in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: Vec3,
    /// Largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (min = +inf, max = -inf), the identity for [`Aabb::extend`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::INFINITY,
        max: Vec3::NEG_INFINITY,
    };

    /// Grows the box to contain `p`.
    pub fn extend(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Grows the box to hold `other` too (nothing for an empty `other`).
    pub fn extend_box(&mut self, other: &Aabb) {
        if !other.is_empty() {
            self.min = self.min.min(other.min);
            self.max = self.max.max(other.max);
        }
    }

    /// Whether the box contains no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Edge lengths in metres (zero for an empty box).
    pub fn size(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Centre point.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Whether `p` lies inside or on the box, with `tolerance_m` slack on every side.
    pub fn contains(&self, p: Vec3, tolerance_m: f32) -> bool {
        p.cmpge(self.min - tolerance_m).all() && p.cmple(self.max + tolerance_m).all()
    }
}

/// A complete scene: geometry, materials, textures, the reflectors and named views.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// Human-readable name.
    pub name: String,
    /// World-space triangle meshes.
    pub meshes: Vec<Mesh>,
    /// Materials, referenced by [`Mesh::material`].
    pub materials: Vec<Material>,
    /// Textures, referenced by [`Material::base_color_texture`].
    pub textures: Vec<Texture>,
    /// The glossy planar reflectors, each with its own mesh; the first is the scene's floor
    /// where it has one (the paper's reflector), the others are further mirrors (a wall, a table
    /// top: see [`crate::floor`]).
    pub reflectors: Vec<Reflector>,
    /// Named cameras; the first one is the default.
    pub views: Vec<NamedView>,
    /// Punctual lights (glTF `KHR_lights_punctual`), at most [`MAX_LIGHTS`]; empty for the
    /// cathedral, which keeps the renderer's own light.
    pub lights: Vec<Light>,
}

/// Largest distance (metres) a reflector vertex may lie off the reflector plane.
const REFLECTOR_PLANARITY_TOLERANCE_M: f32 = 1e-3;

impl Scene {
    /// Total triangle count over all meshes, the reflector included.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    /// The first reflector: the scene's floor where it has one.
    pub fn reflector(&self) -> Option<&Reflector> {
        self.reflectors.first()
    }

    /// Triangle count of all reflector meshes (those with a valid index).
    pub fn reflector_triangle_count(&self) -> usize {
        self.reflectors
            .iter()
            .filter_map(|r| self.meshes.get(r.mesh))
            .map(Mesh::triangle_count)
            .sum()
    }

    /// The first reflector's mesh, if there is a reflector and its index is valid.
    pub fn reflector_mesh(&self) -> Option<&Mesh> {
        self.reflector().and_then(|r| self.meshes.get(r.mesh))
    }

    /// The glTF PBR factors of the first reflector's material ([`Scene::reflector_pbr`] of 0).
    pub fn floor_pbr(&self) -> Option<FloorPbr> {
        self.reflector_pbr(0)
    }

    /// The glTF PBR factors of reflector `index`'s material: `Some` where the reflector is made
    /// of a glTF file's own triangles (see [`crate::floor`]), `None` for the cathedral, an added
    /// ground plane, or no such reflector.
    pub fn reflector_pbr(&self, index: usize) -> Option<FloorPbr> {
        let mesh = self.meshes.get(self.reflectors.get(index)?.mesh)?;
        let material = self.materials.get(mesh.material)?;
        let pbr = material.metallic_roughness?;
        Some(FloorPbr {
            perceptual_roughness: pbr.perceptual_roughness,
            metallic: pbr.metallic,
            base_color: material.base_color_factor,
            metallic_roughness_texture: pbr.texture,
            normal_texture: material.normal_texture,
            clearcoat: material.clearcoat,
        })
    }

    /// Bounding box of all vertex positions ([`Aabb::EMPTY`] for a scene without vertices).
    pub fn bounds(&self) -> Aabb {
        let mut bounds = Aabb::EMPTY;
        for vertex in self.meshes.iter().flat_map(|m| &m.vertices) {
            bounds.extend(vertex.position());
        }
        bounds
    }

    /// The names of all views, in scene order.
    pub fn view_names(&self) -> Vec<String> {
        self.views.iter().map(|v| v.name.clone()).collect()
    }

    /// Looks a view up by name; the error lists the available names.
    pub fn view(&self, name: &str) -> Result<&NamedView, SceneError> {
        self.views
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| SceneError::UnknownView {
                name: name.to_owned(),
                available: self.view_names(),
            })
    }

    /// A 64-bit FNV-1a hash of all geometry, material, texture, reflector and view data; equal
    /// scenes hash equal, so it serves determinism checks and caches.
    pub fn content_hash(&self) -> u64 {
        let mut hash = Fnv1a::default();
        hash.write(self.name.as_bytes());
        for mesh in &self.meshes {
            hash.write(mesh.name.as_bytes());
            hash.write(bytemuck::cast_slice(&mesh.vertices));
            hash.write(bytemuck::cast_slice(&mesh.indices));
            hash.write(&(mesh.material as u64).to_le_bytes());
        }
        for material in &self.materials {
            hash.write(material.name.as_bytes());
            hash.write(bytemuck::cast_slice(&material.base_color_factor));
            let texture = material.base_color_texture.map_or(u64::MAX, |t| t as u64);
            hash.write(&texture.to_le_bytes());
            hash.write(&[u8::from(material.unlit)]);
            hash.write(
                format!(
                    "{:?}",
                    (
                        material.base_color_uv,
                        material.base_color_sampler,
                        material.emissive_factor,
                        material.emissive_texture,
                        material.emissive_uv,
                        material.emissive_sampler,
                        material.alpha_mode,
                        material.metallic_roughness,
                    )
                )
                .as_bytes(),
            );
        }
        for texture in &self.textures {
            hash.write(texture.name.as_bytes());
            hash.write(&texture.width.to_le_bytes());
            hash.write(&texture.height.to_le_bytes());
            hash.write(&texture.rgba8);
        }
        for reflector in &self.reflectors {
            hash.write(bytemuck::cast_slice(&reflector.plane.normal.to_array()));
            hash.write(&reflector.plane.offset.to_le_bytes());
            hash.write(&(reflector.mesh as u64).to_le_bytes());
        }
        for view in &self.views {
            hash.write(view.name.as_bytes());
            hash.write(bytemuck::cast_slice(&view.eye.to_array()));
            hash.write(bytemuck::cast_slice(&view.target.to_array()));
            hash.write(&view.fov_y_deg.to_le_bytes());
            if let Some(half_height_m) = view.ortho_half_height_m {
                hash.write(&half_height_m.to_le_bytes());
            }
        }
        for light in &self.lights {
            hash.write(format!("{light:?}").as_bytes());
        }
        hash.0
    }

    /// Checks internal consistency: triangle lists with indices in range, finite vertex data,
    /// valid material and texture indices, texture byte sizes, at most [`MAX_LIGHTS`] lights with
    /// values in their ranges, planar reflectors with valid and
    /// distinct mesh indices and unit normals, and usable, uniquely named views.
    pub fn validate(&self) -> Result<(), SceneError> {
        for texture in &self.textures {
            let expected_bytes = texture.expected_byte_len();
            if expected_bytes == 0 || texture.rgba8.len() != expected_bytes {
                return Err(SceneError::TextureSizeMismatch {
                    texture: texture.name.clone(),
                    width: texture.width,
                    height: texture.height,
                    expected_bytes,
                    actual_bytes: texture.rgba8.len(),
                });
            }
        }
        for material in &self.materials {
            if material
                .base_color_factor
                .iter()
                .chain(&material.emissive_factor)
                .any(|c| !c.is_finite())
            {
                return Err(SceneError::NonFiniteMaterial {
                    material: material.name.clone(),
                });
            }
            for texture in material
                .base_color_texture
                .iter()
                .chain(&material.emissive_texture)
            {
                let texture = *texture;
                if texture >= self.textures.len() {
                    return Err(SceneError::InvalidTextureIndex {
                        material: material.name.clone(),
                        texture,
                        texture_count: self.textures.len(),
                    });
                }
            }
        }
        for mesh in &self.meshes {
            validate_mesh(mesh, self.materials.len())?;
        }
        for (i, reflector) in self.reflectors.iter().enumerate() {
            self.validate_reflector(*reflector)?;
            if self.reflectors[..i]
                .iter()
                .any(|r| r.mesh == reflector.mesh)
            {
                return Err(SceneError::SharedReflectorMesh {
                    mesh: reflector.mesh,
                });
            }
        }
        if self.lights.len() > MAX_LIGHTS {
            return Err(SceneError::TooManyLights {
                count: self.lights.len(),
                max: MAX_LIGHTS,
            });
        }
        for light in &self.lights {
            light.validate()?;
        }
        for (i, view) in self.views.iter().enumerate() {
            view.validate()?;
            if self.views[..i].iter().any(|v| v.name == view.name) {
                return Err(SceneError::DuplicateViewName {
                    name: view.name.clone(),
                });
            }
        }
        Ok(())
    }

    fn validate_reflector(&self, reflector: Reflector) -> Result<(), SceneError> {
        let plane = reflector.plane;
        if !plane.normal.is_finite()
            || !plane.offset.is_finite()
            || (plane.normal.length() - 1.0).abs() > 1e-4
        {
            return Err(SceneError::InvalidReflectorPlane {
                normal: plane.normal.to_array(),
                offset: plane.offset,
            });
        }
        let mesh = self
            .meshes
            .get(reflector.mesh)
            .ok_or(SceneError::InvalidReflectorMesh {
                mesh: reflector.mesh,
                mesh_count: self.meshes.len(),
            })?;
        let distance_m = mesh
            .vertices
            .iter()
            .map(|v| plane.height_of(v.position()).abs())
            .fold(0.0f32, f32::max);
        if distance_m > REFLECTOR_PLANARITY_TOLERANCE_M {
            return Err(SceneError::ReflectorNotPlanar {
                mesh: mesh.name.clone(),
                distance_m,
            });
        }
        Ok(())
    }
}

fn validate_mesh(mesh: &Mesh, material_count: usize) -> Result<(), SceneError> {
    if mesh.material >= material_count {
        return Err(SceneError::InvalidMaterialIndex {
            mesh: mesh.name.clone(),
            material: mesh.material,
            material_count,
        });
    }
    if !mesh.indices.len().is_multiple_of(3) {
        return Err(SceneError::IndexCountNotTriangles {
            mesh: mesh.name.clone(),
            index_count: mesh.indices.len(),
        });
    }
    if let Some(&index) = mesh
        .indices
        .iter()
        .find(|&&i| i as usize >= mesh.vertices.len())
    {
        return Err(SceneError::IndexOutOfRange {
            mesh: mesh.name.clone(),
            index,
            vertex_count: mesh.vertices.len(),
        });
    }
    if let Some(vertex) = mesh.vertices.iter().position(|v| {
        v.position
            .iter()
            .chain(&v.normal)
            .chain(&v.uv)
            .any(|c| !c.is_finite())
    }) {
        return Err(SceneError::NonFiniteVertex {
            mesh: mesh.name.clone(),
            vertex,
        });
    }
    Ok(())
}

/// 64-bit FNV-1a: tiny, dependency-free and stable across platforms and Rust versions (unlike
/// `std`'s `DefaultHasher`, whose algorithm is unspecified).
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        // Separate fields so that ("ab", "c") and ("a", "bc") hash differently.
        self.0 = (self.0 ^ 0xff).wrapping_mul(0x0000_0100_0000_01b3);
    }
}
