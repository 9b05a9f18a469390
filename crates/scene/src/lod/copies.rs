//! Objects that are translated copies of one another, simplified once and their chains shared.
//!
//! A glTF mesh placed by many nodes reaches the scene as that many objects baked into world
//! space (the sphere field of `scripts/make-big-gltf` is 400 such spheres), and simplifying
//! each copy afresh repeated the same work hundreds of times: 18.7 s of the field's build
//! (docs/benchmarks.md, "Reflection LOD"). An object is a copy of an earlier one when it has the
//! same triangles over the same vertices in the same order (an equal [`Footprint`] pattern) and
//! each of its vertices is the earlier one's moved by one translation, within
//! [`COPY_TOLERANCE`] of the object's size (or [`ROUNDING_STEPS`] float steps of its
//! coordinates, far from the origin), with equal normals, texture coordinates and colours.
//! The copy takes the earlier object's levels, mapped onto its own vertices, with their errors
//! grown by twice the largest deviation from the translation (each of the copy's vertices and
//! each corner of its levels' triangles lie within it of the translated original), so the error
//! stays an upper bound. Copies under a rotation or a scale are not found: they are simplified.

use super::{LodLevel, ObjectLod};
use crate::{Mesh, Vertex};
use std::collections::HashMap;
use std::hash::{Hash, Hasher};

/// Largest deviation from a pure translation, as a share of the object's size, for an object
/// to count as a copy.
const COPY_TOLERANCE: f32 = 1e-5;
/// Also allowed: this many float steps (`f32::EPSILON`) of the largest coordinate, the rounding
/// of a translation baked far from the origin (a 10 cm object 1 km out has steps of 61 um,
/// above its 1 um share). The deviation counts in the copy's errors either way.
const ROUNDING_STEPS: f32 = 4.0;
/// Attributes (normal, UV, colour) may differ by this much between a copy and its original.
const ATTRIBUTE_TOLERANCE: f32 = 1e-5;
/// Earlier objects with the same triangle pattern that a new one is compared with: bounds the
/// cost where many different objects share a pattern (boxes, spheres of other sizes).
const MAX_CANDIDATES: usize = 16;

/// An object's vertices in the order its triangles first use them, and its triangles as
/// places in that order: equal for two copies whatever their place in their meshes.
pub(super) struct Footprint {
    /// The mesh's vertex at each place.
    vertices: Vec<u32>,
    /// Three places per triangle.
    pattern: Vec<u32>,
    /// Hash of `pattern`.
    key: u64,
}

impl Footprint {
    /// The footprint of the object `indices`. `place` is scratch space, each vertex's place
    /// (`u32::MAX` for none), handed back as it came: a dense array rather than a map, as a
    /// map's lookups cost a 1M-triangle object a tenth of a second.
    pub(super) fn new(indices: &[u32], place: &mut Vec<u32>) -> Self {
        let mut vertices = Vec::new();
        let pattern: Vec<u32> = indices
            .iter()
            .map(|&i| {
                let i_us = i as usize;
                if i_us >= place.len() {
                    place.resize(i_us + 1, u32::MAX);
                }
                if place[i_us] == u32::MAX {
                    place[i_us] = vertices.len() as u32;
                    vertices.push(i);
                }
                place[i_us]
            })
            .collect();
        for &v in &vertices {
            place[v as usize] = u32::MAX;
        }
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        pattern.hash(&mut hasher);
        Self {
            vertices,
            pattern,
            key: hasher.finish(),
        }
    }
}

/// An object already simplified: its footprint, its mesh's vertices at its places, and its
/// levels as places.
struct Original {
    footprint: Footprint,
    /// The mesh's vertex at each place.
    at_places: Vec<Vertex>,
    /// Each level's triangles as places, and its error.
    levels: Vec<(Vec<u32>, f32)>,
    /// The progress units its simplification took, which a copy reports at once.
    work: u64,
}

/// The objects simplified so far, by their pattern's hash.
#[derive(Default)]
pub(super) struct Originals {
    by_key: HashMap<u64, Vec<Original>>,
    /// Scratch space of [`Footprint::new`].
    place: Vec<u32>,
}

impl Originals {
    /// The footprint of the object `indices` ([`Footprint::new`]).
    pub(super) fn footprint(&mut self, indices: &[u32]) -> Footprint {
        Footprint::new(indices, &mut self.place)
    }

    /// The chain of the object `footprint` of `mesh` if it is a copy of an earlier one, and the
    /// progress units the earlier one's simplification took.
    pub(super) fn chain_of(
        &self,
        mesh: &Mesh,
        footprint: &Footprint,
        size_m: f32,
    ) -> Option<(ObjectLod, u64)> {
        let candidates = self.by_key.get(&footprint.key)?;
        candidates.iter().find_map(|original| {
            let deviation_m = copy_deviation_m(original, mesh, footprint, size_m)?;
            let levels = original
                .levels
                .iter()
                .map(|(places, error_m)| LodLevel {
                    indices: places
                        .iter()
                        .map(|&p| footprint.vertices[p as usize])
                        .collect(),
                    error_m: error_m + 2.0 * deviation_m,
                })
                .collect();
            Some((ObjectLod { levels }, original.work))
        })
    }

    /// Keeps the object `footprint` of `mesh`, simplified into `lod` in `work` progress units,
    /// for its copies.
    pub(super) fn add(&mut self, mesh: &Mesh, footprint: Footprint, lod: &ObjectLod, work: u64) {
        let candidates = self.by_key.entry(footprint.key).or_default();
        if candidates.len() >= MAX_CANDIDATES {
            return;
        }
        let place: HashMap<u32, u32> = footprint
            .vertices
            .iter()
            .enumerate()
            .map(|(p, &v)| (v, p as u32))
            .collect();
        // A level's vertices are among the object's (the simplifier only drops vertices);
        // one that is not cannot be shared.
        let levels: Option<Vec<(Vec<u32>, f32)>> = lod
            .levels
            .iter()
            .map(|level| {
                let places: Option<Vec<u32>> = level
                    .indices
                    .iter()
                    .map(|i| place.get(i).copied())
                    .collect();
                Some((places?, level.error_m))
            })
            .collect();
        let at_places: Option<Vec<Vertex>> = footprint
            .vertices
            .iter()
            .map(|&v| mesh.vertices.get(v as usize).copied())
            .collect();
        if let (Some(levels), Some(at_places)) = (levels, at_places) {
            candidates.push(Original {
                footprint,
                at_places,
                levels,
                work,
            });
        }
    }
}

/// The largest distance of the object's vertices from `original`'s moved by one translation,
/// if it is a copy of it (same pattern, within the tolerances).
fn copy_deviation_m(
    original: &Original,
    mesh: &Mesh,
    footprint: &Footprint,
    size_m: f32,
) -> Option<f32> {
    if original.footprint.pattern != footprint.pattern {
        return None;
    }
    let vertex = |p: usize| mesh.vertices.get(footprint.vertices[p] as usize);
    let first = vertex(0)?;
    // In f64, where the difference of two f32 coordinates is exact: in f32, `(a + y) - y` gives
    // back `a` and would hide the rounding of a copy far out.
    let at = |v: &Vertex| v.position().as_dvec3();
    let shift = at(first) - at(original.at_places.first()?);
    let reach_m = at(first).abs().max_element() as f32;
    let limit_m = (COPY_TOLERANCE * size_m).max(ROUNDING_STEPS * f32::EPSILON * reach_m);
    let mut deviation_m = 0.0f64;
    for (p, from) in original.at_places.iter().enumerate() {
        let to = vertex(p)?;
        deviation_m = deviation_m.max((at(to) - at(from) - shift).abs().max_element());
        let same =
            close(&to.normal, &from.normal) && close(&to.uv, &from.uv) && to.color == from.color;
        if deviation_m > f64::from(limit_m) || !same {
            return None;
        }
    }
    // Per axis above; the distance is at most sqrt(3) times that.
    Some((deviation_m * 3f64.sqrt()) as f32)
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= ATTRIBUTE_TOLERANCE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lod::{build_lod, LodSettings};
    use crate::{Material, Scene};
    use glam::Vec3;

    /// A bumpy grid of `n` x `n` quads, moved by `by` after turning it by `turn_rad` about +y.
    fn sheet(n: u32, by: Vec3, turn_rad: f32) -> Mesh {
        let mut mesh = Mesh::default();
        let turn = glam::Quat::from_rotation_y(turn_rad);
        for j in 0..=n {
            for i in 0..=n {
                let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
                let y = 0.1 * (7.0 * x).sin() * (5.0 * z).cos();
                let p = turn * Vec3::new(x, y, z) + by;
                mesh.push_vertex(p, Vec3::Y, [x, z]);
            }
        }
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                mesh.push_triangle(a, a + n + 1, a + 1);
                mesh.push_triangle(a + 1, a + n + 1, a + n + 2);
            }
        }
        mesh
    }

    #[test]
    fn only_translated_copies_share_a_chain() {
        let original = sheet(16, Vec3::ZERO, 0.0);
        let scene = Scene {
            meshes: vec![original.clone()],
            materials: vec![Material::default()],
            ..Scene::default()
        };
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        let chain = &lod.meshes[0].objects[0];
        assert!(!chain.levels.is_empty());
        let mut originals = Originals::default();
        let footprint = originals.footprint(&original.indices);
        originals.add(&original, footprint, chain, 7);
        let mut found = |mesh: &Mesh| {
            let footprint = originals.footprint(&mesh.indices);
            originals.chain_of(mesh, &footprint, 1.0)
        };

        let copy = sheet(16, Vec3::new(40.0, 1.5, -3.0), 0.0);
        let (shared, work) = found(&copy).expect("a translated copy is found");
        assert_eq!(work, 7);
        assert_eq!(shared.levels.len(), chain.levels.len());
        for (a, b) in chain.levels.iter().zip(&shared.levels) {
            assert_eq!(a.indices, b.indices);
            assert!(b.error_m >= a.error_m && b.error_m < a.error_m + 1e-4);
        }
        // Far from the origin, where the baked coordinates round to steps above the share of the
        // size: still a copy, its errors grown by the rounding.
        let far = sheet(16, Vec3::new(5000.3, 1000.1, 3000.7), 0.0);
        let (far_shared, _) = found(&far).expect("a copy far out is found");
        let grown = far_shared.levels[0].error_m - chain.levels[0].error_m;
        assert!(grown > 0.0 && grown < 0.01, "{grown}");
        // Turned, or with other texture coordinates: not a copy.
        assert!(found(&sheet(16, Vec3::ZERO, 0.3)).is_none());
        let mut recoloured = copy.clone();
        recoloured.vertices[5].uv[0] += 0.5;
        assert!(found(&recoloured).is_none());
        // Another pattern (other triangles): not looked at.
        assert!(found(&sheet(15, Vec3::ZERO, 0.0)).is_none());
    }
}
