//! Limits a scene must fit before it is uploaded to a GPU: triangle count, texture side and
//! total memory. The importer checks them while loading (so a hostile file cannot make it
//! allocate without bound), and [`fit_to_limits`] checks a finished scene against a device's
//! real limits, downscaling textures that are too large instead of failing.

use crate::{Scene, Texture};
use thiserror::Error;

/// Upper bounds for a scene. The command line fills [`SceneLimits::max_texture_side`] and
/// [`SceneLimits::max_buffer_bytes`] from the adapter (`max_texture_dimension_2d`,
/// `max_buffer_size`); the defaults are what any desktop GPU accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneLimits {
    /// Most triangles in the whole scene.
    pub max_triangles: u64,
    /// Largest texture width or height in pixels; larger textures are downscaled.
    pub max_texture_side: u32,
    /// Largest single GPU buffer in bytes (the scene's vertices share one buffer).
    pub max_buffer_bytes: u64,
    /// Most bytes of vertex, index and texture data (with mip chains) in total.
    pub max_total_bytes: u64,
    /// Largest file (glTF, buffer or image) the importer reads, in bytes.
    pub max_file_bytes: u64,
}

impl Default for SceneLimits {
    fn default() -> Self {
        Self {
            max_triangles: 20_000_000,
            // wgpu's default `max_texture_dimension_2d`.
            max_texture_side: 8192,
            max_buffer_bytes: 1 << 30,
            max_total_bytes: 4 << 30,
            max_file_bytes: 2 << 30,
        }
    }
}

/// A scene that does not fit its [`SceneLimits`].
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum LimitError {
    /// More triangles than [`SceneLimits::max_triangles`].
    #[error("{triangles} triangles is above the limit of {max}")]
    TooManyTriangles {
        /// The scene's triangle count (so far, while loading).
        triangles: u64,
        /// The limit.
        max: u64,
    },
    /// The vertex or index buffer would be larger than [`SceneLimits::max_buffer_bytes`].
    #[error("the {what} buffer needs {bytes} bytes, above the device's limit of {max} bytes")]
    BufferTooLarge {
        /// `vertex` or `index`.
        what: &'static str,
        /// Bytes needed.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// All data together is larger than [`SceneLimits::max_total_bytes`].
    #[error("the scene needs {bytes} bytes of GPU memory, above the limit of {max} bytes")]
    TooMuchMemory {
        /// Bytes needed.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// A file is larger than [`SceneLimits::max_file_bytes`].
    #[error("`{file}` is {bytes} bytes, above the limit of {max} bytes")]
    FileTooLarge {
        /// The file.
        file: String,
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
}

/// Bytes of GPU memory the scene needs: vertices, 32-bit indices and RGBA8 textures with full
/// mip chains (4/3 of level 0).
pub fn gpu_bytes(scene: &Scene) -> u64 {
    let vertices: u64 = scene.meshes.iter().map(|m| m.vertices.len() as u64).sum();
    let indices: u64 = scene.meshes.iter().map(|m| m.indices.len() as u64).sum();
    let textures: u64 = scene
        .textures
        .iter()
        .map(|t| t.expected_byte_len() as u64 * 4 / 3)
        .sum();
    vertices * std::mem::size_of::<crate::Vertex>() as u64 + indices * 4 + textures
}

/// Checks `scene` against `limits`: textures larger than [`SceneLimits::max_texture_side`] are
/// downscaled (keeping their aspect ratio) with one warning each; too many triangles or too
/// much memory is an error. Returns the warnings.
pub fn fit_to_limits(scene: &mut Scene, limits: &SceneLimits) -> Result<Vec<String>, LimitError> {
    let triangles = scene.triangle_count() as u64;
    if triangles > limits.max_triangles {
        return Err(LimitError::TooManyTriangles {
            triangles,
            max: limits.max_triangles,
        });
    }
    let mut warnings = Vec::new();
    let max_side = limits.max_texture_side.max(1);
    for texture in &mut scene.textures {
        if texture.width > max_side || texture.height > max_side {
            let (width, height) = (texture.width, texture.height);
            downscale(texture, max_side);
            warnings.push(format!(
                "texture `{}` is {width}x{height}, above the device's {max_side} pixels per side; downscaled to {}x{}",
                texture.name, texture.width, texture.height
            ));
        }
    }
    let vertex_bytes: u64 = scene
        .meshes
        .iter()
        .map(|m| m.vertices.len() as u64 * std::mem::size_of::<crate::Vertex>() as u64)
        .sum();
    let index_bytes: u64 = scene
        .meshes
        .iter()
        .map(|m| m.indices.len() as u64 * 4)
        .sum();
    for (what, bytes) in [("vertex", vertex_bytes), ("index", index_bytes)] {
        if bytes > limits.max_buffer_bytes {
            return Err(LimitError::BufferTooLarge {
                what,
                bytes,
                max: limits.max_buffer_bytes,
            });
        }
    }
    let bytes = gpu_bytes(scene);
    if bytes > limits.max_total_bytes {
        return Err(LimitError::TooMuchMemory {
            bytes,
            max: limits.max_total_bytes,
        });
    }
    Ok(warnings)
}

/// Shrinks `texture` so its larger side is `max_side`, with a triangle filter in sRGB space
/// (cheap; the mip chain the renderer builds from it filters in linear light).
fn downscale(texture: &mut Texture, max_side: u32) {
    let scale = f64::from(max_side) / f64::from(texture.width.max(texture.height));
    let width = ((f64::from(texture.width) * scale).round() as u32).clamp(1, max_side);
    let height = ((f64::from(texture.height) * scale).round() as u32).clamp(1, max_side);
    let Some(image) = image::RgbaImage::from_raw(
        texture.width,
        texture.height,
        std::mem::take(&mut texture.rgba8),
    ) else {
        // A buffer of the wrong size: validation reports it; leave a valid 1x1 grey instead.
        texture.width = 1;
        texture.height = 1;
        texture.rgba8 = vec![128, 128, 128, 255];
        return;
    };
    let resized =
        image::imageops::resize(&image, width, height, image::imageops::FilterType::Triangle);
    texture.width = width;
    texture.height = height;
    texture.rgba8 = resized.into_raw();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Material, Mesh, Vec3};

    fn scene_with(triangles: u32, texture_side: u32) -> Scene {
        let mut mesh = Mesh::new("m", 0);
        for i in 0..triangles {
            let a = mesh.push_vertex(Vec3::new(i as f32, 0.0, 0.0), Vec3::Y, [0.0; 2]);
            let b = mesh.push_vertex(Vec3::new(i as f32, 0.0, 1.0), Vec3::Y, [0.0; 2]);
            let c = mesh.push_vertex(Vec3::new(i as f32 + 1.0, 0.0, 0.0), Vec3::Y, [0.0; 2]);
            mesh.push_triangle(a, b, c);
        }
        Scene {
            name: "t".into(),
            meshes: vec![mesh],
            materials: vec![Material::textured("m", 0)],
            textures: vec![Texture {
                name: "big".into(),
                width: texture_side * 2,
                height: texture_side,
                rgba8: vec![200; (texture_side * 2 * texture_side * 4) as usize],
            }],
            ..Scene::default()
        }
    }

    #[test]
    fn oversized_texture_is_downscaled_with_a_warning() {
        let mut scene = scene_with(1, 64);
        let limits = SceneLimits {
            max_texture_side: 32,
            ..SceneLimits::default()
        };
        let warnings = fit_to_limits(&mut scene, &limits).unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("128x64"), "{}", warnings[0]);
        let texture = &scene.textures[0];
        assert_eq!((texture.width, texture.height), (32, 16));
        assert_eq!(texture.rgba8.len(), 32 * 16 * 4);
        assert!(texture.rgba8.iter().all(|&b| b == 200));
        scene.validate().unwrap();
    }

    #[test]
    fn too_many_triangles_and_too_much_memory_are_errors() {
        let mut scene = scene_with(10, 4);
        let limits = SceneLimits {
            max_triangles: 9,
            ..SceneLimits::default()
        };
        assert_eq!(
            fit_to_limits(&mut scene, &limits),
            Err(LimitError::TooManyTriangles {
                triangles: 10,
                max: 9
            })
        );
        let limits = SceneLimits {
            max_total_bytes: 100,
            ..SceneLimits::default()
        };
        assert!(matches!(
            fit_to_limits(&mut scene, &limits),
            Err(LimitError::TooMuchMemory { .. })
        ));
        let limits = SceneLimits {
            max_buffer_bytes: 100,
            ..SceneLimits::default()
        };
        assert!(matches!(
            fit_to_limits(&mut scene, &limits),
            Err(LimitError::BufferTooLarge { what: "vertex", .. })
        ));
        assert_eq!(
            fit_to_limits(&mut scene, &SceneLimits::default()),
            Ok(vec![])
        );
    }
}
