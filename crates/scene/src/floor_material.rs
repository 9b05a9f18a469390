//! The floor's per-pixel material (docs/materials.md): where a reflector is made of a glTF
//! file's own triangles and its material has a `metallicRoughnessTexture` or a
//! `normalTexture`, the affine map from a world point on the reflector to each texture's
//! coordinates, fitted to the mesh's vertices (a floor's UVs are affine in its plane: a planar
//! quad, a tiled grid), and the range of roughness and metalness the texture holds. The
//! renderer binds the textures with these maps for the GGX filter; a floor whose UVs are not
//! affine keeps its factors, with one warning.

use crate::{Sampler, Scene, Vec3};

/// A texture mapped onto a reflector's plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappedTexture {
    /// Index into [`Scene::textures`] (linear data).
    pub texture: usize,
    /// How it is sampled.
    pub sampler: Sampler,
    /// The texture's coordinates of a world point `p` on the reflector: `u = dot(rows[0],
    /// (p, 1))`, `v = dot(rows[1], (p, 1))` (the vertex UVs and the texture transform).
    pub uv_from_world: [[f32; 4]; 2],
}

/// A reflector's metallic-roughness texture and normal map, mapped onto its plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorTextureMap {
    /// The metallic-roughness texture (green roughness, blue metalness), if the floor has one.
    pub metallic_roughness: Option<MappedTexture>,
    /// The smallest and largest green value of that texture, in [0, 1] (`[1, 1]` without one:
    /// the factor everywhere).
    pub roughness_range: [f32; 2],
    /// The smallest and largest blue value (metalness), in [0, 1] (`[1, 1]` without one).
    pub metallic_range: [f32; 2],
    /// The normal map and its `scale`, if the floor has one.
    pub normal: Option<(MappedTexture, f32)>,
}

/// Largest error of the affine fit at a vertex, in texels of the texture's larger side: within
/// half a texel, the map puts every vertex's texel where its own UVs do.
pub const MAX_UV_FIT_ERROR_TEXELS: f32 = 0.5;

impl Scene {
    /// The metallic-roughness texture and normal map of reflector `index`, mapped onto its
    /// plane: `Ok(None)` where its material has neither, `Err` (a message for a warning) where
    /// its UVs are not affine in its plane or its vertices do not span it.
    pub fn floor_texture_map(&self, index: usize) -> Result<Option<FloorTextureMap>, String> {
        let Some(pbr) = self.reflector_pbr(index) else {
            return Ok(None);
        };
        if pbr.metallic_roughness_texture.is_none() && pbr.normal_texture.is_none() {
            return Ok(None);
        }
        let Some(reflector) = self.reflectors.get(index) else {
            return Ok(None);
        };
        let mesh = &self.meshes[reflector.mesh];
        let map = |binding: crate::TextureBinding| -> Result<Option<MappedTexture>, String> {
            let Some(texture) = self.textures.get(binding.texture) else {
                return Ok(None);
            };
            let points: Vec<(Vec3, [f32; 2])> = mesh
                .vertices
                .iter()
                .map(|v| (Vec3::from(v.position), binding.uv.apply(v.uv)))
                .collect();
            let rows = fit_affine(&points, reflector.plane.normal).ok_or_else(|| {
                format!(
                    "the floor `{}` has vertices that do not span its plane; its textures are not used",
                    mesh.name
                )
            })?;
            let error = max_error(&points, &rows) * texture.width.max(texture.height) as f32;
            // NaN (a degenerate fit) fails too.
            if error.is_nan() || error > MAX_UV_FIT_ERROR_TEXELS {
                return Err(format!(
                    "the floor `{}` has UVs that are not an affine function of position (a vertex is {error:.1} texels off the best affine map, above {MAX_UV_FIT_ERROR_TEXELS}); its metallic-roughness and normal textures are not used, the floor takes its factors",
                    mesh.name
                ));
            }
            Ok(Some(MappedTexture {
                texture: binding.texture,
                sampler: binding.sampler,
                uv_from_world: rows,
            }))
        };
        let metallic_roughness = match pbr.metallic_roughness_texture {
            Some(binding) => map(binding)?,
            None => None,
        };
        let normal = match pbr.normal_texture {
            Some(n) => map(n.binding)?.map(|m| (m, n.scale)),
            None => None,
        };
        let texels = metallic_roughness.map(|m| &self.textures[m.texture].rgba8);
        Ok(Some(FloorTextureMap {
            metallic_roughness,
            roughness_range: texels.map_or([1.0, 1.0], |t| channel_range(t, 1)),
            metallic_range: texels.map_or([1.0, 1.0], |t| channel_range(t, 2)),
            normal,
        }))
    }
}

/// The least-squares affine map from points on the plane of `normal` to their UVs, as two rows
/// over world coordinates; `None` when the points do not span the plane.
fn fit_affine(points: &[(Vec3, [f32; 2])], normal: Vec3) -> Option<[[f32; 4]; 2]> {
    if points.len() < 3 {
        return None;
    }
    let n = normal.normalize_or_zero();
    let e1 = n.any_orthonormal_vector();
    let e2 = n.cross(e1);
    // In f64, centred on the mean: floors far from the origin keep their precision.
    let count = points.len() as f64;
    let centre = points
        .iter()
        .map(|(p, _)| p.as_dvec3())
        .sum::<glam::DVec3>()
        / count;
    let (e1, e2) = (e1.as_dvec3(), e2.as_dvec3());
    let coords: Vec<[f64; 2]> = points
        .iter()
        .map(|(p, _)| {
            let d = p.as_dvec3() - centre;
            [d.dot(e1), d.dot(e2)]
        })
        .collect();
    // Normal equations of uv = a s + b t + c.
    let mut m = glam::DMat3::ZERO;
    let mut rhs = [glam::DVec3::ZERO; 2];
    for (st, (_, uv)) in coords.iter().zip(points) {
        let x = glam::DVec3::new(st[0], st[1], 1.0);
        m += glam::DMat3::from_cols(x * x.x, x * x.y, x * x.z);
        for (k, r) in rhs.iter_mut().enumerate() {
            *r += x * f64::from(uv[k]);
        }
    }
    let scale = m.x_axis.x.max(m.y_axis.y).max(1e-30);
    if m.determinant().abs() <= 1e-9 * scale * scale * count {
        return None;
    }
    let inverse = m.inverse();
    let row = |r: glam::DVec3| {
        let [a, b, c] = (inverse * r).to_array();
        let axis = e1 * a + e2 * b;
        let offset = c - axis.dot(centre);
        [axis.x as f32, axis.y as f32, axis.z as f32, offset as f32]
    };
    Some([row(rhs[0]), row(rhs[1])])
}

/// The largest distance in UV units between a point's UV and the map's.
fn max_error(points: &[(Vec3, [f32; 2])], rows: &[[f32; 4]; 2]) -> f32 {
    let eval = |row: &[f32; 4], p: Vec3| row[0] * p.x + row[1] * p.y + row[2] * p.z + row[3];
    points
        .iter()
        .map(|(p, uv)| {
            let du = eval(&rows[0], *p) - uv[0];
            let dv = eval(&rows[1], *p) - uv[1];
            (du * du + dv * dv).sqrt()
        })
        .fold(0.0, f32::max)
}

/// The smallest and largest byte of `channel` of RGBA8 texels, in [0, 1] ([0, 1] when empty).
fn channel_range(rgba8: &[u8], channel: usize) -> [f32; 2] {
    let greens = rgba8.chunks_exact(4).map(|t| t[channel]);
    match (greens.clone().min(), greens.max()) {
        (Some(low), Some(high)) => [f32::from(low) / 255.0, f32::from(high) / 255.0],
        _ => [0.0, 1.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_affine_floor_is_fitted_exactly_and_a_folded_one_is_refused() {
        // A floor at y = 0.5 with u = 2 x + 1, v = -0.5 z, a metre off the origin.
        let uv = |p: Vec3| [2.0 * p.x + 1.0, -0.5 * p.z];
        let points: Vec<(Vec3, [f32; 2])> = [(0.0, 0.0), (3.0, 0.0), (0.0, 2.0), (3.0, 2.0)]
            .iter()
            .map(|&(x, z)| Vec3::new(x + 1.0, 0.5, z - 7.0))
            .map(|p| (p, uv(p)))
            .collect();
        let rows = fit_affine(&points, Vec3::Y).expect("fit");
        assert!(max_error(&points, &rows) < 1e-5, "{rows:?}");
        let mid = Vec3::new(2.2, 0.5, -6.1);
        let [u, v] = uv(mid);
        assert!((rows[0][0] * mid.x + rows[0][2] * mid.z + rows[0][3] - u).abs() < 1e-4);
        assert!((rows[1][1] * mid.y + rows[1][2] * mid.z + rows[1][3] - v).abs() < 1e-4);
        // A UV that folds (mirrored islands) is not affine.
        let mut folded = points.clone();
        folded[3].1 = [0.0, 0.0];
        let rows = fit_affine(&folded, Vec3::Y).expect("fit");
        assert!(max_error(&folded, &rows) > 0.1);
        // Collinear vertices do not span the plane.
        let line: Vec<_> = (0..4)
            .map(|i| (Vec3::new(i as f32, 0.0, 0.0), [i as f32, 0.0]))
            .collect();
        assert_eq!(fit_affine(&line, Vec3::Y), None);
    }

    #[test]
    fn the_green_and_blue_ranges_are_roughness_and_metalness() {
        let texels = [0, 51, 0, 255, 9, 204, 255, 255];
        assert_eq!(channel_range(&texels, 1), [0.2, 0.8]);
        assert_eq!(channel_range(&texels, 2), [0.0, 1.0]);
        assert_eq!(channel_range(&[], 1), [0.0, 1.0]);
    }
}
