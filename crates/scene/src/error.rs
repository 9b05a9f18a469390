//! The error type of this crate: everything that can go wrong when building, looking up or
//! validating a scene. Scenes come from code today and from files (glTF) later, so every check on
//! input-driven data reports through [`SceneError`] instead of panicking.

use thiserror::Error;

/// Everything that can go wrong with a scene.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SceneError {
    /// A light has a value outside the range `KHR_lights_punctual` allows.
    #[error(transparent)]
    InvalidLight(#[from] crate::LightError),

    /// More lights than the renderer draws.
    #[error("the scene has {count} lights; at most {max} are supported")]
    TooManyLights {
        /// The scene's light count.
        count: usize,
        /// [`crate::MAX_LIGHTS`].
        max: usize,
    },

    /// A named view was asked for that the scene does not have; `available` lists the names it has,
    /// so a command line can tell the user what to type instead.
    #[error("unknown view {name:?}; available views: {}", available.join(", "))]
    UnknownView {
        /// The name that was asked for.
        name: String,
        /// The names of all views the scene has, in scene order.
        available: Vec<String>,
    },

    /// The cathedral's detail factor is not finite or lies outside the supported range.
    #[error(
        "cathedral detail {detail} is out of range; expected a finite value in [{min}, {max}]"
    )]
    InvalidDetail {
        /// The detail factor that was given.
        detail: f32,
        /// Smallest supported detail factor.
        min: f32,
        /// Largest supported detail factor.
        max: f32,
    },

    /// A mesh's index count is not a multiple of three, so it is not a triangle list.
    #[error("mesh {mesh:?} has {index_count} indices, which is not a multiple of 3")]
    IndexCountNotTriangles {
        /// Name of the offending mesh.
        mesh: String,
        /// Its index count.
        index_count: usize,
    },

    /// A mesh index points past the end of the mesh's vertex list.
    #[error("mesh {mesh:?} has index {index} but only {vertex_count} vertices")]
    IndexOutOfRange {
        /// Name of the offending mesh.
        mesh: String,
        /// The out-of-range index value.
        index: u32,
        /// The mesh's vertex count.
        vertex_count: usize,
    },

    /// A vertex has a position, normal or texture coordinate that is NaN or infinite.
    #[error("mesh {mesh:?} vertex {vertex} has a non-finite attribute")]
    NonFiniteVertex {
        /// Name of the offending mesh.
        mesh: String,
        /// Index of the offending vertex.
        vertex: usize,
    },

    /// A mesh refers to a material the scene does not have.
    #[error("mesh {mesh:?} uses material {material} but the scene has {material_count} materials")]
    InvalidMaterialIndex {
        /// Name of the offending mesh.
        mesh: String,
        /// The material index it uses.
        material: usize,
        /// The scene's material count.
        material_count: usize,
    },

    /// A material refers to a texture the scene does not have.
    #[error(
        "material {material:?} uses texture {texture} but the scene has {texture_count} textures"
    )]
    InvalidTextureIndex {
        /// Name of the offending material.
        material: String,
        /// The texture index it uses.
        texture: usize,
        /// The scene's texture count.
        texture_count: usize,
    },

    /// A material's base colour or emissive factor is not finite.
    #[error("material {material:?} has a non-finite base colour or emissive factor")]
    NonFiniteMaterial {
        /// Name of the offending material.
        material: String,
    },

    /// A texture's pixel buffer does not hold exactly `width * height * 4` bytes, or it has a zero
    /// dimension.
    #[error(
        "texture {texture:?} is {width}x{height} and needs {expected_bytes} RGBA8 bytes, but has {actual_bytes}"
    )]
    TextureSizeMismatch {
        /// Name of the offending texture.
        texture: String,
        /// Its declared width in pixels.
        width: u32,
        /// Its declared height in pixels.
        height: u32,
        /// `width * height * 4`, or 0 when a dimension is zero.
        expected_bytes: usize,
        /// The length of its pixel buffer.
        actual_bytes: usize,
    },

    /// The reflector refers to a mesh the scene does not have.
    #[error("reflector uses mesh {mesh} but the scene has {mesh_count} meshes")]
    InvalidReflectorMesh {
        /// The mesh index the reflector uses.
        mesh: usize,
        /// The scene's mesh count.
        mesh_count: usize,
    },

    /// Two reflectors use the same mesh: each needs its own, as its mesh writes its own mask
    /// and is left out of its own mirrored pass only.
    #[error("two reflectors use mesh {mesh}; each reflector needs its own mesh")]
    SharedReflectorMesh {
        /// The mesh index both use.
        mesh: usize,
    },
    /// The reflector plane's normal is not a finite unit vector or its offset is not finite.
    #[error("reflector plane normal {normal:?} / offset {offset} is not a finite unit normal and offset")]
    InvalidReflectorPlane {
        /// The plane normal.
        normal: [f32; 3],
        /// The plane offset.
        offset: f32,
    },

    /// Some vertex of the reflector mesh lies off the reflector plane, so the mirrored pass would
    /// not match the geometry drawn into the stencil mask.
    #[error("reflector mesh {mesh:?} has a vertex {distance_m} m off the reflector plane")]
    ReflectorNotPlanar {
        /// Name of the reflector mesh.
        mesh: String,
        /// Largest distance of one of its vertices from the plane, in metres.
        distance_m: f32,
    },

    /// A named view cannot produce a camera: non-finite values, eye equal to target, or a field of
    /// view outside (0, 180) degrees.
    #[error("view {name:?} is invalid: {reason}")]
    InvalidView {
        /// Name of the offending view.
        name: String,
        /// What is wrong with it.
        reason: String,
    },

    /// Two named views share a name, so lookup by name would be ambiguous.
    #[error("view name {name:?} is used more than once")]
    DuplicateViewName {
        /// The duplicated name.
        name: String,
    },
}
