//! Scenes as plain CPU data, shared by the command line, the viewer and the tests.
//!
//! A [`Scene`] is a list of world-space triangle [`Mesh`]es, their [`Material`]s and
//! [`Texture`]s, planar [`Reflector`]s (the glossy floor of the paper first, then any further
//! mirrors), punctual [`Light`]s and a set of [`NamedView`]s. Nothing here knows about the GPU beyond the [`Vertex`] layout, so the same data
//! can come from the procedural [`cathedral`] (the test scene of Fuhrmann, Tobler and Maierhofer
//! 2004) or from a glTF 2.0 file ([`gltf`]), which [`floor`] then gives its reflectors.
//!
//! Conventions: metres, right-handed, +y up, counter-clockwise front faces, vertex normals of unit
//! length pointing out of the front face.

pub mod cathedral;
mod error;
pub mod floor;
mod floor_material;
pub mod gltf;
mod light;
mod limits;
pub mod lod;
mod mesh;
mod noise;
pub mod primitives;
mod scene;
mod texture;

pub use error::SceneError;
pub use floor_material::{FloorTextureMap, MappedTexture, MAX_UV_FIT_ERROR_TEXELS};
pub use glam::{Mat4, Vec3};
pub use light::{distance_attenuation, spot_attenuation, Light, LightError, LightKind, MAX_LIGHTS};
pub use limits::{fit_to_limits, gpu_bytes, LimitError, SceneLimits};
pub use mesh::{Mesh, Vertex};
pub use scene::{
    Aabb, AlphaMode, Clearcoat, Filter, FloorPbr, Material, MetallicRoughness, NamedView,
    NormalMap, Plane, Reflector, Sampler, Scene, TextureBinding, UvTransform, Wrap,
};
pub use texture::{
    linear_to_srgb, linear_to_srgb8, solid_color_texture, srgb_to_linear, MipLevel, Texture,
};
