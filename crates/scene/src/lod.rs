//! Levels of detail for the mirrored passes: a chain of coarser index lists for every object of
//! every mesh, each with the geometric error it may show, in metres.
//!
//! [`build_lod`] simplifies each object ([`Mesh::objects`]) with meshoptimizer's edge-collapse
//! simplifier, level by level, each from the one before it at half its triangles: vertex
//! normals, texture coordinates and colours weigh in the error, and attribute seams (vertices
//! split at one position, a UV seam) only collapse along the seam, so textures stay in place.
//! A level keeps the mesh's own vertices (it is an index list into them), so a chain costs
//! index memory only. Its error in metres is the larger of the simplifier's own bound, summed
//! along the chain (each step's is against the level before it), and the largest distance of
//! the full object's vertices (up to 16,384 of them) from the level's triangles, and never less
//! than the level before's, so errors grow with the level.
//! A chain is cut off once a level stops shrinking ([`LodSettings::min_shrink`]). An object
//! that is a translated copy of one simplified before (a glTF mesh placed by many nodes) takes
//! that one's levels instead of being simplified again (`copies`).
//!
//! The cathedral's chain is its own detail levels instead ([`cathedral_lod`]): the same hall
//! built at smaller `detail`, object by object, each level's error measured as the largest
//! distance of the finer object's vertices from the coarser object's triangles.
//!
//! The renderer picks a level per object and per mirrored pass from the error each level would
//! show in the reflection buffer's texels (docs/benchmarks.md, "Reflection LOD").

use crate::{Mesh, Scene, Vertex};
use thiserror::Error;

mod copies;

/// Most levels of a chain, the full mesh (level 0) included.
pub const MAX_LOD_LEVELS: usize = 8;

/// How chains are built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodSettings {
    /// Each level aims at this share of the previous level's triangles, in (0, 1).
    pub level_ratio: f32,
    /// A level is kept only if it has at most this share of the previous level's triangles,
    /// in (0, 1]; the chain ends at the first level that shrinks less.
    pub min_shrink: f32,
    /// Objects with fewer triangles than this are not simplified (their chain is level 0).
    pub min_triangles: usize,
    /// Levels per chain, level 0 included, 1 to [`MAX_LOD_LEVELS`].
    pub max_levels: usize,
}

impl Default for LodSettings {
    fn default() -> Self {
        Self {
            level_ratio: 0.5,
            min_shrink: 0.85,
            min_triangles: 32,
            max_levels: MAX_LOD_LEVELS,
        }
    }
}

/// What is wrong with [`LodSettings`] or with a chain's inputs.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum LodError {
    /// A setting lies outside its range.
    #[error("LOD setting `{field}` is {value}; it must lie in {range}")]
    Setting {
        /// The field's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        range: &'static str,
    },
    /// Building the cathedral at a coarser detail failed.
    #[error("building the cathedral at detail {detail}: {reason}")]
    Cathedral {
        /// The detail.
        detail: f32,
        /// Why.
        reason: String,
    },
}

impl LodSettings {
    /// Checks every field against its range.
    pub fn validate(&self) -> Result<(), LodError> {
        let check = |field, value: f64, ok: bool, range| {
            if ok {
                Ok(())
            } else {
                Err(LodError::Setting {
                    field,
                    value,
                    range,
                })
            }
        };
        let ratio = self.level_ratio;
        check(
            "level_ratio",
            f64::from(ratio),
            ratio > 0.0 && ratio < 1.0,
            "(0, 1)",
        )?;
        let shrink = self.min_shrink;
        check(
            "min_shrink",
            f64::from(shrink),
            shrink > 0.0 && shrink <= 1.0,
            "(0, 1]",
        )?;
        check(
            "max_levels",
            self.max_levels as f64,
            (1..=MAX_LOD_LEVELS).contains(&self.max_levels),
            "1 to 8",
        )
    }
}

/// One coarser level of an object.
#[derive(Clone, Debug, PartialEq)]
pub struct LodLevel {
    /// Three indices per triangle into the mesh's vertices followed by its
    /// [`MeshLod::extra_vertices`].
    pub indices: Vec<u32>,
    /// How far, in metres, this level's surface may lie from the full object's.
    pub error_m: f32,
}

impl LodLevel {
    /// Triangles of this level.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// The coarser levels of one object, finest first (level 1 first; level 0 is the object's own
/// range of [`Mesh::indices`], with error 0). Errors never decrease along the chain.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ObjectLod {
    /// Levels 1, 2, ...; empty where the object is not simplified.
    pub levels: Vec<LodLevel>,
}

/// The chains of one mesh's objects.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MeshLod {
    /// Vertices the levels use beyond the mesh's own (the cathedral's coarser builds; empty
    /// for simplified meshes, whose levels index the mesh's vertices).
    pub extra_vertices: Vec<Vertex>,
    /// One chain per [`Mesh::objects`] entry, in order.
    pub objects: Vec<ObjectLod>,
}

/// The chains of every mesh of a scene, by mesh index.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SceneLod {
    /// One per [`Scene::meshes`] entry.
    pub meshes: Vec<MeshLod>,
}

impl SceneLod {
    /// No coarser level anywhere: what `--reflection-lod off` uploads.
    pub fn none(scene: &Scene) -> Self {
        Self {
            meshes: scene
                .meshes
                .iter()
                .map(|m| MeshLod {
                    extra_vertices: Vec::new(),
                    objects: vec![ObjectLod::default(); m.objects().len()],
                })
                .collect(),
        }
    }

    /// Triangles of each level summed over all objects; an object whose chain ends early counts
    /// its last level for the levels past its end (what drawing everything at that level draws).
    pub fn triangles_per_level(&self, scene: &Scene) -> Vec<u64> {
        let depth = self.depth();
        let mut totals = vec![0u64; depth];
        for (mesh, lod) in scene.meshes.iter().zip(&self.meshes) {
            for (range, object) in mesh.objects().into_iter().zip(&lod.objects) {
                let full = (range.len() / 3) as u64;
                for (level, total) in totals.iter_mut().enumerate() {
                    *total += match level.checked_sub(1) {
                        None => full,
                        Some(k) => object
                            .levels
                            .get(k)
                            .or(object.levels.last())
                            .map_or(full, |l| l.triangle_count() as u64),
                    };
                }
            }
        }
        totals
    }

    /// Levels of the longest chain, level 0 included (1 without any coarser level).
    pub fn depth(&self) -> usize {
        1 + self
            .meshes
            .iter()
            .flat_map(|m| &m.objects)
            .map(|o| o.levels.len())
            .max()
            .unwrap_or(0)
    }
}

/// Where [`build_lod`] stands: `done` of `total` units of work (input triangles of the
/// simplifier's calls, estimated ahead from the levels' ratio).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LodProgress {
    /// Work done.
    pub done: u64,
    /// All the work; `done == total` on the last report.
    pub total: u64,
}

/// Builds the chains of every object of every mesh of `scene`, reporting progress through
/// `progress` (after each level of each object, and once at the end).
pub fn build_lod(
    scene: &Scene,
    settings: &LodSettings,
    progress: &mut dyn FnMut(LodProgress),
) -> Result<SceneLod, LodError> {
    settings.validate()?;
    // Each level reads the one before it: the work is the geometric series of the ratio.
    let series = 1.0 / (1.0 - f64::from(settings.level_ratio));
    let total = (scene.triangle_count() as f64 * series).ceil() as u64;
    let mut done = 0u64;
    let mut step = |work: u64| {
        done = (done + work).min(total);
        progress(LodProgress { done, total });
    };
    let mut originals = copies::Originals::default();
    let meshes = scene
        .meshes
        .iter()
        .map(|mesh| {
            let attributes = MeshAttributes::new(mesh);
            let objects = mesh
                .objects()
                .into_iter()
                .map(|range| {
                    let object = Object {
                        mesh,
                        attributes: &attributes,
                        indices: &mesh.indices[range],
                    };
                    object_chain(&object, settings, &mut originals, &mut step)
                })
                .collect();
            MeshLod {
                extra_vertices: Vec::new(),
                objects,
            }
        })
        .collect();
    progress(LodProgress { done: total, total });
    Ok(SceneLod { meshes })
}

/// One object of a mesh, to simplify.
struct Object<'a> {
    mesh: &'a Mesh,
    attributes: &'a MeshAttributes,
    indices: &'a [u32],
}

/// The chain of `object`: a copy's of an earlier object's levels ([`copies`]), else its own,
/// kept for its copies. `step` takes the progress units done.
fn object_chain(
    object: &Object<'_>,
    settings: &LodSettings,
    originals: &mut copies::Originals,
    step: &mut dyn FnMut(u64),
) -> ObjectLod {
    let (mesh, indices) = (object.mesh, object.indices);
    if indices.len() / 3 < settings.min_triangles {
        // Not simplified: no chain to share.
        return ObjectLod::default();
    }
    let footprint = originals.footprint(indices);
    let size_m = object_size_m(mesh, indices);
    if let Some((chain, work)) = originals.chain_of(mesh, &footprint, size_m) {
        step(work);
        return chain;
    }
    let mut work = 0u64;
    let mut counted = |triangles: usize| {
        work += triangles as u64;
        step(triangles as u64);
    };
    let chain = simplify_object(mesh, object.attributes, indices, settings, &mut counted);
    originals.add(mesh, footprint, &chain, work);
    chain
}

/// The attributes the simplifier weighs, per vertex: normal, texture coordinate, colour.
// wasm32 has no simplifier (meshoptimizer is C++), so there nothing reads them.
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
struct MeshAttributes {
    values: Vec<f32>,
    /// No vertex is locked; one entry per vertex all the same, as the simplifier reads one per
    /// vertex where it is given any (an empty slice would hand it a dangling pointer).
    unlocked: Vec<bool>,
}

/// Floats of [`MeshAttributes`] per vertex.
const ATTRIBUTES: usize = 9;

/// Weight of an attribute that changes by its whole range, as a share of the object's size:
/// a normal turned by a radian, or a UV moved by a texture's width, counts as an error of 2% of
/// the object's largest side. It orders the collapses; the recorded error includes it, so
/// levels err on the fine side.
#[cfg(not(target_arch = "wasm32"))]
const ATTRIBUTE_WEIGHT_PER_SIZE: f32 = 0.02;

impl MeshAttributes {
    fn new(mesh: &Mesh) -> Self {
        let mut values = Vec::with_capacity(mesh.vertices.len() * ATTRIBUTES);
        for v in &mesh.vertices {
            values.extend_from_slice(&v.normal);
            values.extend_from_slice(&v.uv);
            values.extend_from_slice(&v.color_linear());
        }
        Self {
            values,
            unlocked: vec![false; mesh.vertices.len()],
        }
    }
}

/// The object's coarser levels, each from the one before.
fn simplify_object(
    mesh: &Mesh,
    attributes: &MeshAttributes,
    indices: &[u32],
    settings: &LodSettings,
    step: &mut dyn FnMut(usize),
) -> ObjectLod {
    let mut levels: Vec<LodLevel> = Vec::new();
    let size_m = object_size_m(mesh, indices);
    let mut previous = indices.to_vec();
    let (mut error_m, mut estimate_m) = (0.0f32, 0.0f32);
    let mut samples: Option<Vec<u32>> = None;
    while levels.len() + 1 < settings.max_levels {
        let triangles = previous.len() / 3;
        if triangles < settings.min_triangles || size_m <= 0.0 {
            break;
        }
        let target = ((triangles as f32 * settings.level_ratio) as usize).max(1);
        let simplified = simplify(mesh, attributes, &previous, target, size_m);
        step(triangles);
        let Some((next, step_error_m)) = simplified else {
            break;
        };
        let kept = next.len() / 3;
        if kept == 0 || kept as f32 > triangles as f32 * settings.min_shrink {
            break;
        }
        // The simplifier's bound is an estimate from its quadrics, which can fall short of the
        // true distance (by up to 40% on a sphere): the level's error is the larger of the
        // chain's summed bounds and the distance measured from the full object's vertices.
        estimate_m += step_error_m;
        let samples = samples.get_or_insert_with(|| error_samples(indices));
        let measured_m = distance_to_surface_m(&mesh.vertices, samples, &mesh.vertices, &next);
        error_m = error_m.max(estimate_m).max(measured_m);
        levels.push(LodLevel {
            indices: next.clone(),
            error_m,
        });
        previous = next;
    }
    ObjectLod { levels }
}

/// Largest side of the bounds of the vertices `indices` use, in metres.
fn object_size_m(mesh: &Mesh, indices: &[u32]) -> f32 {
    let mut bounds = crate::Aabb::EMPTY;
    for &i in indices {
        if let Some(v) = mesh.vertices.get(i as usize) {
            bounds.extend(v.position());
        }
    }
    bounds.size().max_element()
}

/// One simplifier call: `indices` at about `target` triangles, and the step's error in metres.
#[cfg(not(target_arch = "wasm32"))]
fn simplify(
    mesh: &Mesh,
    attributes: &MeshAttributes,
    indices: &[u32],
    target: usize,
    size_m: f32,
) -> Option<(Vec<u32>, f32)> {
    use meshopt::{SimplifyOptions, VertexDataAdapter};
    let bytes: &[u8] = bytemuck::cast_slice(&mesh.vertices);
    let vertices = VertexDataAdapter::new(bytes, std::mem::size_of::<Vertex>(), 0).ok()?;
    let weight = ATTRIBUTE_WEIGHT_PER_SIZE * size_m;
    let weights = [weight; ATTRIBUTES];
    let mut error_m = 0.0f32;
    let result = meshopt::simplify_with_attributes_and_locks(
        indices,
        &vertices,
        &attributes.values,
        &weights,
        ATTRIBUTES * std::mem::size_of::<f32>(),
        &attributes.unlocked,
        target * 3,
        // No error cap: the level is as coarse as the count asks and its error recorded; the
        // renderer never draws a level whose error would show.
        f32::MAX,
        SimplifyOptions::Sparse | SimplifyOptions::ErrorAbsolute,
        Some(&mut error_m),
    );
    error_m.is_finite().then_some((result, error_m))
}

/// Without meshoptimizer (wasm32) nothing is simplified.
#[cfg(target_arch = "wasm32")]
fn simplify(
    _mesh: &Mesh,
    _attributes: &MeshAttributes,
    _indices: &[u32],
    _target: usize,
    _size_m: f32,
) -> Option<(Vec<u32>, f32)> {
    None
}

/// The cathedral's detail levels below `fine_detail` that make its chain: halving it down to
/// [`crate::cathedral::MIN_DETAIL`], with `extra` (a level asked for by name) among them, at
/// most [`MAX_LOD_LEVELS`]` - 1`, finest first.
pub fn cathedral_details(fine_detail: f32, extra: Option<f32>) -> Vec<f32> {
    let mut details = Vec::new();
    let mut detail = fine_detail * 0.5;
    while detail >= crate::cathedral::MIN_DETAIL && details.len() + 1 < MAX_LOD_LEVELS {
        details.push(detail);
        detail *= 0.5;
    }
    if let Some(extra) = extra.filter(|d| *d < fine_detail && !details.contains(d)) {
        details.push(extra);
        details.sort_by(|a, b| b.total_cmp(a));
        details.truncate(MAX_LOD_LEVELS - 1);
    }
    details
}

/// Most vertices of a finer object whose distance from a coarser one is measured (evenly
/// spaced through its vertex list), so that measuring stays linear in the object's size.
const ERROR_SAMPLES: usize = 16384;

/// The cathedral's chain: `fine` with its coarser builds at `details` ([`cathedral_details`])
/// as levels 1, 2, ..., object by object; `build` makes the cathedral at a detail (with the
/// same reflectors as `fine`: [`cathedral_at`] where it has no others). An object's chain ends
/// at the first level that shrinks it less than `settings.min_shrink`.
pub fn cathedral_lod(
    fine: &Scene,
    details: &[f32],
    settings: &LodSettings,
    build: &mut dyn FnMut(f32) -> Result<Scene, String>,
    progress: &mut dyn FnMut(LodProgress),
) -> Result<SceneLod, LodError> {
    settings.validate()?;
    let mut lod = SceneLod::none(fine);
    let mut previous: Vec<Mesh> = fine.meshes.clone();
    let mut ended: Vec<Vec<bool>> = lod
        .meshes
        .iter()
        .map(|m| vec![false; m.objects.len()])
        .collect();
    let total = details.len() as u64;
    for (k, &detail) in details.iter().enumerate() {
        let coarse = build(detail).map_err(|reason| LodError::Cathedral { detail, reason })?;
        for (m, mesh) in fine.meshes.iter().enumerate() {
            let Some(coarse_mesh) = coarse.meshes.get(m) else {
                break;
            };
            let args = LevelArgs {
                fine: mesh,
                finer: &previous[m],
                coarse: coarse_mesh,
                settings,
            };
            add_cathedral_level(&mut lod.meshes[m], &mut ended[m], &args)?;
        }
        previous = coarse.meshes;
        progress(LodProgress {
            done: k as u64 + 1,
            total,
        });
    }
    progress(LodProgress { done: total, total });
    Ok(lod)
}

/// The plain cathedral at `detail` ([`crate::cathedral::cathedral`]), for [`cathedral_lod`].
pub fn cathedral_at(detail: f32) -> Result<Scene, String> {
    crate::cathedral::cathedral(&crate::cathedral::CathedralOptions { detail })
        .map_err(|e| e.to_string())
}

/// One coarser cathedral mesh to add to a chain.
struct LevelArgs<'a> {
    /// The mesh at the chain's own detail (level 0).
    fine: &'a Mesh,
    /// The mesh at the previous level's detail.
    finer: &'a Mesh,
    coarse: &'a Mesh,
    settings: &'a LodSettings,
}

/// Appends `args.coarse`'s objects as the next level of `lod`'s chains (their vertices to its
/// extra vertices), where the chain has not ended.
fn add_cathedral_level(
    lod: &mut MeshLod,
    ended: &mut [bool],
    args: &LevelArgs<'_>,
) -> Result<(), LodError> {
    let coarse_objects = args.coarse.objects();
    let fine_objects = args.fine.objects();
    let finer_objects = args.finer.objects();
    if coarse_objects.len() != fine_objects.len() || finer_objects.len() != fine_objects.len() {
        // A coarser build that splits this mesh into other objects (the aisle walls below
        // detail 0.25) cannot be matched object by object: the mesh's chains end at the last
        // detail that could, as a chain ends where a level stops shrinking.
        ended.fill(true);
        return Ok(());
    }
    let base = (args.fine.vertices.len() + lod.extra_vertices.len()) as u32;
    let mut used = false;
    for (o, chain) in lod.objects.iter_mut().enumerate() {
        let coarse = &args.coarse.indices[coarse_objects[o].clone()];
        let finer_triangles = finer_objects[o].len() / 3;
        if ended[o]
            || coarse.len() / 3 > (finer_triangles as f32 * args.settings.min_shrink) as usize
        {
            ended[o] = true;
            continue;
        }
        let fine_indices = &args.fine.indices[fine_objects[o].clone()];
        let measured_m = distance_to_surface_m(
            &args.fine.vertices,
            &error_samples(fine_indices),
            &args.coarse.vertices,
            coarse,
        );
        let error_m = chain
            .levels
            .last()
            .map_or(0.0, |l| l.error_m)
            .max(measured_m);
        chain.levels.push(LodLevel {
            indices: coarse.iter().map(|&i| i + base).collect(),
            error_m,
        });
        used = true;
    }
    if used {
        lod.extra_vertices.extend_from_slice(&args.coarse.vertices);
    }
    Ok(())
}

/// The vertices `indices` use whose distance from a coarser level is measured: at most
/// [`ERROR_SAMPLES`] of them, evenly spaced through the sorted list. The same for every level
/// of an object, so taken once (sorting a 1M-triangle object's indices took 6% of its build).
fn error_samples(indices: &[u32]) -> Vec<u32> {
    let mut points: Vec<u32> = indices.to_vec();
    points.sort_unstable();
    points.dedup();
    let stride = points.len().div_ceil(ERROR_SAMPLES).max(1);
    points.into_iter().step_by(stride).collect()
}

/// Largest distance in metres from the vertices `points` of `fine` ([`error_samples`]) to the
/// triangles `coarse_indices` of `coarse`.
fn distance_to_surface_m(
    fine: &[Vertex],
    points: &[u32],
    coarse: &[Vertex],
    coarse_indices: &[u32],
) -> f32 {
    let triangles: Vec<[glam::Vec3; 3]> = coarse_indices
        .chunks_exact(3)
        .filter_map(|t| {
            let p = |i: u32| coarse.get(i as usize).map(Vertex::position);
            Some([p(t[0])?, p(t[1])?, p(t[2])?])
        })
        .collect();
    let grid = TriangleGrid::new(&triangles);
    let mut worst = 0.0f32;
    for &i in points {
        if let Some(p) = fine.get(i as usize).map(Vertex::position) {
            let nearest = grid.distance_m(p, &triangles);
            if nearest.is_finite() {
                worst = worst.max(nearest);
            }
        }
    }
    worst
}

/// Most cells of a [`TriangleGrid`] (a dense array of them).
const MAX_GRID_CELLS: f32 = 2_097_152.0;

/// Triangles binned into a uniform grid of cubes by their bounds (a dense array of cells,
/// each a range of `entries`), for nearest-triangle queries.
struct TriangleGrid {
    origin: glam::Vec3,
    cell_m: f32,
    /// Cells per axis.
    dims: glam::IVec3,
    /// Cell `i`'s triangles are `entries[starts[i]..starts[i + 1]]`.
    starts: Vec<u32>,
    entries: Vec<u32>,
}

impl TriangleGrid {
    fn new(triangles: &[[glam::Vec3; 3]]) -> Self {
        let mut bounds = crate::Aabb::EMPTY;
        for t in triangles {
            t.iter().for_each(|&p| bounds.extend(p));
        }
        let origin = if bounds.is_empty() {
            glam::Vec3::ZERO
        } else {
            bounds.min
        };
        let size = bounds.size().max(glam::Vec3::splat(1e-6));
        // A surface of T triangles crosses about n^2 cells of an n^3 grid: n = sqrt(T) along
        // the largest side puts about one triangle in each; coarser where the cells would
        // exceed the cap.
        let n = (triangles.len() as f32).sqrt().max(1.0);
        let mut cell_m = size.max_element() / n;
        let volume = size.x * size.y * size.z;
        if volume / cell_m.powi(3) > MAX_GRID_CELLS {
            cell_m = (volume / MAX_GRID_CELLS).cbrt();
        }
        let cell_m = cell_m.max(1e-6);
        let dims = (size / cell_m).floor().as_ivec3() + 1;
        let mut grid = Self {
            origin,
            cell_m,
            dims,
            starts: Vec::new(),
            entries: Vec::new(),
        };
        grid.fill(triangles);
        grid
    }

    fn cell_of(&self, p: glam::Vec3) -> glam::IVec3 {
        ((p - self.origin) / self.cell_m).floor().as_ivec3()
    }

    fn index(&self, c: glam::IVec3) -> Option<usize> {
        let inside = c.cmpge(glam::IVec3::ZERO).all() && c.cmplt(self.dims).all();
        inside.then(|| (c.x + self.dims.x * (c.y + self.dims.y * c.z)) as usize)
    }

    /// Each cell's triangles, counted, then placed (a compressed sparse row layout).
    fn fill(&mut self, triangles: &[[glam::Vec3; 3]]) {
        let cells = (self.dims.x * self.dims.y * self.dims.z) as usize;
        let mut counts = vec![0u32; cells + 1];
        let ranges: Vec<(glam::IVec3, glam::IVec3)> = triangles
            .iter()
            .map(|t| {
                let lo = self
                    .cell_of(t[0].min(t[1]).min(t[2]))
                    .max(glam::IVec3::ZERO);
                let hi = self.cell_of(t[0].max(t[1]).max(t[2])).min(self.dims - 1);
                (lo, hi)
            })
            .collect();
        let each = |lo: glam::IVec3, hi: glam::IVec3, f: &mut dyn FnMut(usize)| {
            for z in lo.z..=hi.z {
                for y in lo.y..=hi.y {
                    for x in lo.x..=hi.x {
                        if let Some(i) = self.index(glam::IVec3::new(x, y, z)) {
                            f(i);
                        }
                    }
                }
            }
        };
        for &(lo, hi) in &ranges {
            each(lo, hi, &mut |i| counts[i + 1] += 1);
        }
        for i in 0..cells {
            counts[i + 1] += counts[i];
        }
        let mut next = counts.clone();
        let mut entries = vec![0u32; counts[cells] as usize];
        for (k, &(lo, hi)) in ranges.iter().enumerate() {
            each(lo, hi, &mut |i| {
                entries[next[i] as usize] = k as u32;
                next[i] += 1;
            });
        }
        self.starts = counts;
        self.entries = entries;
    }

    /// Distance from `p` to the nearest triangle: the shells of cells around `p`'s cell are
    /// searched outwards until the nearest found lies within the shells searched.
    fn distance_m(&self, p: glam::Vec3, triangles: &[[glam::Vec3; 3]]) -> f32 {
        let c = self.cell_of(p);
        let reach = self.dims.max_element() + c.abs().max_element() + 1;
        let mut best = f32::INFINITY;
        for ring in 0..=reach {
            for z in -ring..=ring {
                for y in -ring..=ring {
                    // Inside the shell only its two x faces; on its y or z faces every x.
                    let on_face = z.abs() == ring || y.abs() == ring;
                    let step = if on_face { 1 } else { (2 * ring).max(1) };
                    let mut x = -ring;
                    while x <= ring {
                        if let Some(i) = self.index(c + glam::IVec3::new(x, y, z)) {
                            let cell = self.starts[i] as usize..self.starts[i + 1] as usize;
                            for &k in &self.entries[cell] {
                                best = best.min(distance_to_triangle_m(p, &triangles[k as usize]));
                            }
                        }
                        x += step;
                    }
                }
            }
            // Everything within `ring` cells of p's cell has been searched.
            if best <= ring as f32 * self.cell_m {
                break;
            }
        }
        best
    }
}

/// Distance from `p` to the triangle `t` (Ericson, Real-Time Collision Detection, 5.1.5).
fn distance_to_triangle_m(p: glam::Vec3, t: &[glam::Vec3; 3]) -> f32 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return p.distance(a + ab * (d1 / (d1 - d3)));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return p.distance(a + ac * (d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return p.distance(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = va + vb + vc;
    if denom.abs() < f32::MIN_POSITIVE {
        // A degenerate (zero-area) triangle: its nearest corner.
        return p.distance(a).min(p.distance(b)).min(p.distance(c));
    }
    let (v, w) = (vb / denom, vc / denom);
    p.distance(a + ab * v + ac * w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Material, Scene};
    use glam::Vec3;
    use std::f32::consts::PI;

    /// A UV sphere of radius `radius_m` with a UV seam at u = 0 = 1 (duplicated vertices).
    fn sphere(radius_m: f32, nu: u32, nv: u32) -> Mesh {
        let mut mesh = Mesh::new("sphere", 0);
        mesh.push_grid(nu, nv, |i, j| {
            let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
            let (theta, phi) = (PI * (1.0 - v), 2.0 * PI * u);
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                -theta.sin() * phi.sin(),
            );
            (n * radius_m, n, [u, v])
        });
        mesh
    }

    fn scene_of(mesh: Mesh) -> Scene {
        Scene {
            meshes: vec![mesh],
            materials: vec![Material::default()],
            ..Scene::default()
        }
    }

    #[test]
    fn a_sphere_gets_a_chain_of_shrinking_levels_with_growing_errors() {
        let scene = scene_of(sphere(1.0, 64, 32));
        let mut reports = Vec::new();
        let lod = build_lod(&scene, &LodSettings::default(), &mut |p| reports.push(p)).unwrap();
        let chain = &lod.meshes[0].objects[0];
        assert!(chain.levels.len() >= 4, "{} levels", chain.levels.len());
        let mut triangles = scene.triangle_count();
        let mut error_m = 0.0;
        for level in &chain.levels {
            assert!(level.triangle_count() as f32 <= triangles as f32 * 0.85);
            assert!(level.error_m >= error_m && level.error_m.is_finite());
            let vertices = scene.meshes[0].vertices.len() as u32;
            assert!(level.indices.iter().all(|&i| i < vertices));
            triangles = level.triangle_count();
            error_m = level.error_m;
        }
        // The first level drops half the triangles of a smooth sphere: its error is a small
        // share of the radius, the last one's a large one.
        assert!(
            chain.levels[0].error_m < 0.02,
            "{}",
            chain.levels[0].error_m
        );
        assert!(error_m > chain.levels[0].error_m * 4.0);
        assert_eq!(
            reports.last().map(|p| p.done),
            reports.last().map(|p| p.total)
        );
        assert!(reports.windows(2).all(|w| w[0].done <= w[1].done));
        assert_eq!(lod.depth(), chain.levels.len() + 1);
    }

    #[test]
    fn a_level_moves_no_point_farther_than_its_error() {
        let scene = scene_of(sphere(2.0, 48, 24));
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        let mesh = &scene.meshes[0];
        for level in &lod.meshes[0].objects[0].levels {
            // Every vertex against every triangle, without the grid or the sampling.
            let measured_m = mesh
                .vertices
                .iter()
                .map(|v| {
                    level
                        .indices
                        .chunks_exact(3)
                        .map(|t| {
                            let p = |i: u32| mesh.vertices[i as usize].position();
                            distance_to_triangle_m(v.position(), &[p(t[0]), p(t[1]), p(t[2])])
                        })
                        .fold(f32::INFINITY, f32::min)
                })
                .fold(0.0f32, f32::max);
            assert!(
                measured_m <= level.error_m * 1.01 + 1e-5,
                "{measured_m} m from a level of error {} m",
                level.error_m
            );
        }
    }

    #[test]
    fn the_uv_seam_is_kept() {
        // No triangle of any level joins a vertex on one side of the seam (u < 1/4) with one
        // on the other (u > 3/4): the texture is not stretched back across it. The poles'
        // vertices (v = 0 or 1: one position, every u) are left out.
        let scene = scene_of(sphere(1.0, 64, 32));
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        let mesh = &scene.meshes[0];
        for level in &lod.meshes[0].objects[0].levels {
            for t in level.indices.chunks_exact(3) {
                let uvs: Vec<[f32; 2]> = t
                    .iter()
                    .map(|&i| mesh.vertices[i as usize].uv)
                    .filter(|uv| uv[1] > 0.0 && uv[1] < 1.0)
                    .collect();
                let low = uvs.iter().any(|uv| uv[0] < 0.25);
                let high = uvs.iter().any(|uv| uv[0] > 0.75);
                assert!(!(low && high), "a triangle crosses the seam: {uvs:?}");
            }
        }
    }

    /// `mesh` moved by `by`, and scaled by `scale` about the origin first.
    fn moved(mesh: &Mesh, scale: f32, by: Vec3) -> Mesh {
        let mut mesh = mesh.clone();
        for v in &mut mesh.vertices {
            v.position = (v.position() * scale + by).to_array();
        }
        mesh
    }

    /// The largest distance of `mesh`'s vertices from `level`'s triangles, every vertex against
    /// every triangle.
    fn brute_distance_m(mesh: &Mesh, level: &LodLevel) -> f32 {
        let p = |i: u32| mesh.vertices[i as usize].position();
        mesh.vertices
            .iter()
            .map(|v| {
                level
                    .indices
                    .chunks_exact(3)
                    .map(|t| distance_to_triangle_m(v.position(), &[p(t[0]), p(t[1]), p(t[2])]))
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0f32, f32::max)
    }

    #[test]
    fn a_translated_copy_shares_the_original_s_levels() {
        let original = sphere(1.0, 48, 24);
        let copy = moved(&original, 1.0, Vec3::new(37.25, 0.5, -12.125));
        let mut scene = scene_of(original);
        scene.meshes.push(copy);
        let mut reports = Vec::new();
        let lod = build_lod(&scene, &LodSettings::default(), &mut |p| reports.push(p)).unwrap();
        let (first, second) = (&lod.meshes[0].objects[0], &lod.meshes[1].objects[0]);
        assert!(first.levels.len() >= 3);
        assert_eq!(first.levels.len(), second.levels.len());
        for (a, b) in first.levels.iter().zip(&second.levels) {
            // The same triangles over the copy's own vertices (here at the same indices), with
            // an error at least the original's and still an upper bound of the true distance.
            assert_eq!(a.indices, b.indices);
            assert!(b.error_m >= a.error_m && b.error_m <= a.error_m + 1e-4);
            let measured_m = brute_distance_m(&scene.meshes[1], b);
            assert!(
                measured_m <= b.error_m * 1.01 + 1e-5,
                "{measured_m} > {}",
                b.error_m
            );
        }
        // The copy's share of the progress is reported too.
        assert_eq!(
            reports.last().map(|p| p.done),
            reports.last().map(|p| p.total)
        );
        assert!(reports.windows(2).all(|w| w[0].done <= w[1].done));
    }

    #[test]
    fn a_scaled_object_of_the_same_pattern_is_simplified_on_its_own() {
        let original = sphere(1.0, 48, 24);
        let bigger = moved(&original, 3.0, Vec3::new(10.0, 0.0, 0.0));
        let mut scene = scene_of(original);
        scene.meshes.push(bigger);
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        let (first, second) = (&lod.meshes[0].objects[0], &lod.meshes[1].objects[0]);
        for (a, b) in first.levels.iter().zip(&second.levels) {
            // Three times the size: about three times the error, measured on its own.
            assert!(
                b.error_m > 2.0 * a.error_m,
                "{} vs {}",
                b.error_m,
                a.error_m
            );
            let measured_m = brute_distance_m(&scene.meshes[1], b);
            assert!(
                measured_m <= b.error_m * 1.01 + 1e-5,
                "{measured_m} > {}",
                b.error_m
            );
        }
    }

    #[test]
    fn small_objects_and_bad_settings() {
        let scene = scene_of(sphere(1.0, 4, 2));
        let lod = build_lod(&scene, &LodSettings::default(), &mut |_| {}).unwrap();
        assert!(lod.meshes[0].objects[0].levels.is_empty());
        assert_eq!(lod.depth(), 1);
        for (settings, field) in [
            (
                LodSettings {
                    level_ratio: 1.0,
                    ..LodSettings::default()
                },
                "level_ratio",
            ),
            (
                LodSettings {
                    min_shrink: 0.0,
                    ..LodSettings::default()
                },
                "min_shrink",
            ),
            (
                LodSettings {
                    max_levels: 9,
                    ..LodSettings::default()
                },
                "max_levels",
            ),
        ] {
            let error = build_lod(&scene, &settings, &mut |_| {}).unwrap_err();
            assert!(error.to_string().contains(field), "{error}");
        }
    }

    #[test]
    fn a_coarser_cathedral_with_other_objects_ends_that_meshs_chains() {
        // A coarser build that splits a mesh into other objects (seen: the aisle walls with
        // reflectors carved out, below detail 0.25) ends that mesh's chains at the last level
        // that matched; the other meshes' go on. Here the mesh with the most objects becomes
        // one object from detail 0.25 down.
        let fine = cathedral_at(1.0).unwrap();
        let details = cathedral_details(1.0, None);
        let (merged, _) = fine
            .meshes
            .iter()
            .enumerate()
            .map(|(m, mesh)| (m, mesh.objects().len()))
            .max_by_key(|&(_, n)| n)
            .unwrap();
        assert!(fine.meshes[merged].objects().len() > 1);
        let mut build = |detail: f32| {
            let mut scene = cathedral_at(detail)?;
            if detail <= 0.25 {
                scene.meshes[merged].object_starts.clear();
            }
            Ok(scene)
        };
        let settings = LodSettings::default();
        let lod = cathedral_lod(&fine, &details, &settings, &mut build, &mut |_| {}).unwrap();
        // Level 1 (detail 0.5) matched, level 2 (0.25) did not: at most one level each.
        assert!(lod.meshes[merged]
            .objects
            .iter()
            .all(|o| o.levels.len() <= 1));
        let others = (0..fine.meshes.len()).filter(|&m| m != merged);
        let deepest = others
            .map(|m| {
                lod.meshes[m]
                    .objects
                    .iter()
                    .map(|o| o.levels.len())
                    .max()
                    .unwrap_or(0)
            })
            .max()
            .unwrap_or(0);
        assert!(
            deepest >= 2,
            "the other meshes' chains stopped too: {deepest}"
        );
    }

    #[test]
    fn the_cathedral_chain_is_its_detail_levels() {
        let fine = crate::cathedral::cathedral(&Default::default()).unwrap();
        let details = cathedral_details(1.0, Some(0.25));
        assert_eq!(details, vec![0.5, 0.25, 0.125]);
        let settings = LodSettings::default();
        let lod =
            cathedral_lod(&fine, &details, &settings, &mut cathedral_at, &mut |_| {}).unwrap();
        let per_level = lod.triangles_per_level(&fine);
        assert_eq!(per_level[0], fine.triangle_count() as u64);
        assert!(per_level.windows(2).all(|w| w[1] < w[0]), "{per_level:?}");
        // The columns (mesh 1): a 0.5 m shaft of 18 segments drawn with 13 sags by
        // 0.5 (1 - cos(pi / 13)) = 14 mm at most, plus its other parts' coarsening.
        let columns = &lod.meshes[1];
        let first = &columns.objects[0].levels[0];
        assert!(
            first.error_m > 0.002 && first.error_m < 0.1,
            "{}",
            first.error_m
        );
        let count = fine.meshes[1].vertices.len() + columns.extra_vertices.len();
        for object in &columns.objects {
            assert!(object
                .levels
                .windows(2)
                .all(|w| w[0].error_m <= w[1].error_m));
            assert!(object
                .levels
                .iter()
                .all(|l| l.indices.iter().all(|&i| (i as usize) < count)));
        }
    }

    #[test]
    fn the_distance_to_a_triangle() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!((distance_to_triangle_m(Vec3::new(0.2, 0.2, 0.5), &t) - 0.5).abs() < 1e-6);
        assert!((distance_to_triangle_m(Vec3::new(-1.0, 0.0, 0.0), &t) - 1.0).abs() < 1e-6);
        assert!(
            (distance_to_triangle_m(Vec3::new(1.0, 1.0, 0.0), &t) - 0.5f32.sqrt()).abs() < 1e-6
        );
        assert!((distance_to_triangle_m(Vec3::new(0.5, -2.0, 0.0), &t) - 2.0).abs() < 1e-6);
    }
}
