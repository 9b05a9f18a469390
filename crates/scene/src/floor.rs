//! The reflectors of a loaded scene, and a default camera for it.
//!
//! [`add_reflectors`] places one reflector per [`PlaneChoice`]. [`PlaneChoice::Auto`] is the
//! scene's floor, i.e. the largest horizontal, upward-facing planar region at the bottom of the
//! bounds; where there is none (a product without a floor), a ground quad exactly at the bottom
//! of the bounds, so objects resting on it touch their reflections. With
//! [`FloorOptions::max_reflectors`] above 1, `Auto` then adds the scene's next largest flat
//! regions of any orientation (walls, table tops), each covering at least
//! [`FLOOR_MIN_COVERAGE`] of the bounds' largest face. An explicit plane uses the scene's
//! triangles that lie in it, or a quad in it. Each reflector's triangles move into their own
//! mesh, which the renderer draws into that reflector's mask and leaves out of its mirrored
//! pass (other reflectors show in it as plain surfaces).
//!
//! [`prepare`] also adds the view `default`, which frames the scene's bounds from eye height
//! (1.6 m above the floor, lower for small objects) and comes after the file's own cameras.

use crate::{srgb_to_linear, Aabb, Material, Mesh, NamedView, Plane, Reflector, Scene, Vec3};
use std::collections::HashMap;

/// Where a reflector goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlaneChoice {
    /// The scene's floor, or a ground plane under its bounds (then, with
    /// [`FloorOptions::max_reflectors`], its largest flat regions).
    Auto,
    /// The horizontal plane y = height, in metres, facing +y.
    Height(f32),
    /// Any plane; its normal is the side that reflects.
    Plane(Plane),
}

impl std::str::FromStr for PlaneChoice {
    type Err = String;

    /// `auto`, `y=H` (the horizontal plane at H metres, facing up) or `a,b,c,d` (the plane
    /// ax + by + cz + d = 0, facing (a, b, c); normalised here).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let number = |part: &str, what: &str| -> Result<f32, String> {
            match part.trim().parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(format!("{what} `{part}` is not finite")),
                Err(_) => Err(format!("{what} `{part}` is not a number")),
            }
        };
        let s = s.trim();
        if s == "auto" {
            return Ok(PlaneChoice::Auto);
        }
        if let Some(height) = s.strip_prefix("y=") {
            return Ok(PlaneChoice::Height(number(height, "plane height")?));
        }
        let parts: Vec<&str> = s.split(',').collect();
        if parts.len() != 4 {
            return Err(format!("plane `{s}` is not `auto`, `y=H` or `a,b,c,d`"));
        }
        let mut v = [0.0f32; 4];
        for (slot, part) in v.iter_mut().zip(parts) {
            *slot = number(part, "plane coefficient")?;
        }
        let normal = Vec3::new(v[0], v[1], v[2]);
        let length = normal.length();
        if !(length > 1e-6 && length.is_finite()) {
            return Err(format!("plane `{s}`: (a, b, c) must not be zero"));
        }
        Ok(PlaneChoice::Plane(Plane {
            normal: normal / length,
            offset: v[3] / length,
        }))
    }
}

/// How to place the reflectors.
#[derive(Clone, Debug, PartialEq)]
pub struct FloorOptions {
    /// One reflector per entry, in order (duplicates of a plane already a reflector are
    /// skipped with a note).
    pub planes: Vec<PlaneChoice>,
    /// How many reflectors [`PlaneChoice::Auto`] fills the scene up to: `None` is the floor
    /// alone.
    pub max_reflectors: Option<usize>,
    /// sRGB colour in [0, 1] of an added ground plane (a file's own floor keeps its material).
    pub color_srgb: [f32; 3],
}

impl Default for FloorOptions {
    fn default() -> Self {
        Self {
            planes: vec![PlaneChoice::Auto],
            max_reflectors: None,
            color_srgb: DEFAULT_FLOOR_SRGB,
        }
    }
}

/// Dark polished stone: dark enough that the reflection reads clearly.
pub const DEFAULT_FLOOR_SRGB: [f32; 3] = [0.12, 0.12, 0.13];

/// Human eye height above the floor, in metres, for the default view.
pub const EYE_HEIGHT_M: f32 = 1.6;

/// Vertical field of view of the default view in degrees.
pub const DEFAULT_FOV_DEG: f32 = 45.0;

/// A face counts as facing the plane's normal when the angle between them is below this
/// (cos 2 degrees).
const FACING_COS: f32 = 0.999_4;

/// Largest distance of a triangle's vertices from the plane, in metres, for it to count as in
/// the plane (half the scene validation's planarity tolerance).
const IN_PLANE_M: f32 = 0.5e-3;

/// Fraction of the bounds' footprint a region must cover to count as the floor, and of the
/// bounds' largest face for a further flat region to become a reflector.
pub const FLOOR_MIN_COVERAGE: f32 = 0.1;

/// Gives `scene` its reflectors per `options` ([`add_reflectors`]) and appends the `default`
/// view. Returns notes on what was chosen, for the user.
pub fn prepare(scene: &mut Scene, options: &FloorOptions) -> Vec<String> {
    // The scene's own bounds: an added ground quad is not part of what the view frames.
    let bounds = scene.bounds();
    let notes = add_reflectors(scene, options);
    if !bounds.is_empty() && !scene.views.iter().any(|v| v.name == "default") {
        let floor_y = scene
            .reflector()
            .filter(|r| r.plane.normal.y > FACING_COS)
            .map_or(bounds.min.y, |r| -r.plane.offset);
        if let Some(view) = frame_bounds(&bounds, floor_y) {
            scene.views.push(view);
        }
    }
    notes
}

/// Adds a reflector to `scene` for each of `options.planes` that is not one already (the
/// cathedral comes with its floor, which `Auto` then is). Returns notes on what was chosen.
pub fn add_reflectors(scene: &mut Scene, options: &FloorOptions) -> Vec<String> {
    let mut notes = Vec::new();
    let bounds = scene.bounds();
    if bounds.is_empty() {
        notes.push("the scene is empty; it has no floor and no reflector".into());
        return notes;
    }
    // The ground quad spans eight times the bounds; coordinates near f32::MAX would overflow.
    if !(bounds.size() * 8.0).is_finite() {
        notes.push("the scene's bounds are too large to place a floor; no reflector".into());
        return notes;
    }
    for choice in &options.planes {
        let plane = match *choice {
            PlaneChoice::Auto => {
                if scene.reflectors.is_empty() {
                    add_floor(scene, &bounds, options, &mut notes);
                }
                let wanted = options.max_reflectors.unwrap_or(1);
                add_flat_regions(scene, &bounds, wanted, &mut notes);
                continue;
            }
            PlaneChoice::Height(height_m) => Plane::y(height_m),
            PlaneChoice::Plane(plane) => plane,
        };
        if let Some(i) = scene
            .reflectors
            .iter()
            .position(|r| same_plane(r.plane, plane))
        {
            notes.push(format!(
                "reflector: the plane {} is reflector {} already",
                describe(plane),
                i + 1
            ));
            continue;
        }
        match explicit(scene, &bounds, plane, options, &mut notes) {
            Some(mesh) => scene.reflectors.push(Reflector { plane, mesh }),
            None => notes.push(far_from_origin_note()),
        }
    }
    notes
}

/// `Auto`'s first reflector: the scene's floor, else a ground quad under the bounds.
fn add_floor(scene: &mut Scene, bounds: &Aabb, options: &FloorOptions, notes: &mut Vec<String>) {
    if let Some((plane, triangles)) = find_floor(scene, bounds) {
        let mesh = extract(scene, &triangles, "floor");
        notes.push(format!(
            "reflector: the scene's floor at y = {:.4} m ({} triangles)",
            -plane.offset,
            triangles.len()
        ));
        scene.reflectors.push(Reflector { plane, mesh });
        return;
    }
    let plane = Plane::y(bounds.min.y);
    match add_quad(scene, bounds, plane, options) {
        Some(mesh) => {
            notes.push(format!(
                "reflector: no floor in the scene; added a ground plane at y = {:.4} m under its bounds",
                bounds.min.y
            ));
            scene.reflectors.push(Reflector { plane, mesh });
        }
        None => notes.push(far_from_origin_note()),
    }
}

fn far_from_origin_note() -> String {
    "reflector: the scene lies too far from the origin to hold a plane to a millimetre; no reflector".into()
}

/// Whether two planes are the same to the in-plane tolerance (same side facing).
fn same_plane(a: Plane, b: Plane) -> bool {
    a.normal.dot(b.normal) > FACING_COS && (a.offset - b.offset).abs() <= IN_PLANE_M
}

/// `n . p + d = 0` with three decimals, for notes.
fn describe(plane: Plane) -> String {
    let n = plane.normal;
    format!("{:.3},{:.3},{:.3},{:.3}", n.x, n.y, n.z, plane.offset)
}

/// Fills `scene` up to `wanted` reflectors with its largest flat regions not yet reflectors,
/// each at least [`FLOOR_MIN_COVERAGE`] of the bounds' largest face.
fn add_flat_regions(scene: &mut Scene, bounds: &Aabb, wanted: usize, notes: &mut Vec<String>) {
    if scene.reflectors.len() >= wanted {
        return;
    }
    let size = bounds.size();
    let largest_face = (size.x * size.y).max(size.y * size.z).max(size.x * size.z);
    let min_area = FLOOR_MIN_COVERAGE * largest_face;
    let mut found = 0;
    for (plane, area) in flat_regions(scene) {
        if scene.reflectors.len() >= wanted || area < min_area {
            break;
        }
        if scene.reflectors.iter().any(|r| same_plane(r.plane, plane)) {
            continue;
        }
        let triangles = triangles_in_plane(scene, plane);
        if triangles.is_empty() {
            continue;
        }
        let name = format!("mirror {}", scene.reflectors.len() + 1);
        let mesh = extract(scene, &triangles, &name);
        notes.push(format!(
            "reflector {}: the flat region {} ({area:.2} m², {} triangles)",
            scene.reflectors.len() + 1,
            describe(plane),
            triangles.len()
        ));
        scene.reflectors.push(Reflector { plane, mesh });
        found += 1;
    }
    if scene.reflectors.len() < wanted {
        notes.push(format!(
            "reflectors: {} of the {wanted} asked for ({found} flat regions of at least {min_area:.2} m², {:.0}% of the bounds' largest face)",
            scene.reflectors.len(),
            100.0 * FLOOR_MIN_COVERAGE
        ));
    }
}

/// The scene's flat regions, largest first: triangles grouped by their plane (normal to 1/256,
/// offset to [`IN_PLANE_M`]), with each group's area-weighted plane and area (counting the
/// neighbouring offset bins, so a plane on a bin's edge is not split in two).
fn flat_regions(scene: &Scene) -> Vec<(Plane, f32)> {
    #[derive(Default)]
    struct Group {
        area: f64,
        normal: glam::DVec3,
        centroid: glam::DVec3,
    }
    let mut groups: HashMap<[i64; 4], Group> = HashMap::new();
    for (m, mesh) in scene.meshes.iter().enumerate() {
        if scene.reflectors.iter().any(|r| r.mesh == m) {
            continue;
        }
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = triangle(scene, m, t);
            let cross = (b - a).cross(c - a);
            let Some(normal) = cross.try_normalize() else {
                continue;
            };
            let offset = -normal.dot(a);
            let q = |x: f32| (x * 256.0).round() as i64;
            let key = [
                q(normal.x),
                q(normal.y),
                q(normal.z),
                (offset / (2.0 * IN_PLANE_M)).round() as i64,
            ];
            let area = 0.5 * f64::from(cross.length());
            let group = groups.entry(key).or_default();
            group.area += area;
            group.normal += normal.as_dvec3() * area;
            group.centroid += ((a + b + c) / 3.0).as_dvec3() * area;
        }
    }
    // Largest first; equal areas (a symmetric scene's two walls) in the order of their keys,
    // as the map's order is not the same from one run to the next.
    let mut keys: Vec<&[i64; 4]> = groups.keys().collect();
    keys.sort_unstable();
    let mut regions: Vec<(Plane, f32)> = keys
        .into_iter()
        .filter_map(|key| {
            let group = &groups[key];
            let neighbours: f64 = [-1, 1]
                .iter()
                .filter_map(|d| groups.get(&[key[0], key[1], key[2], key[3] + d]))
                .map(|g| g.area)
                .sum();
            let normal = group.normal.try_normalize()?.as_vec3();
            let point = (group.centroid / group.area).as_vec3();
            let plane = Plane::from_point_normal(point, normal)?;
            Some((plane, (group.area + neighbours) as f32))
        })
        .collect();
    regions.sort_by(|x, y| y.1.total_cmp(&x.1));
    regions
}

/// Largest scene extent in metres the renderer frames well (its far plane is at 500 m).
pub const MAX_EXTENT_M: f32 = 50.0;
/// Smallest scene extent in metres the renderer frames well (its near plane is at 5 cm).
pub const MIN_EXTENT_M: f32 = 0.1;

/// glTF's unit is the metre, but many files are modelled in centimetres or millimetres (or
/// are tiny). A scene whose largest extent lies outside [[`MIN_EXTENT_M`], [`MAX_EXTENT_M`]]
/// is scaled about the origin by a power of ten that brings it inside, so the renderer's fixed
/// near and far planes and the eye-height camera suit it. Returns a note saying so.
pub fn normalize_units(scene: &mut Scene) -> Option<String> {
    let extent = scene.bounds().size().max_element();
    if !(extent.is_finite() && extent > 0.0) {
        return None;
    }
    let mut factor = 1.0f32;
    while extent * factor > MAX_EXTENT_M {
        factor /= 10.0;
    }
    while extent * factor < MIN_EXTENT_M {
        factor *= 10.0;
    }
    if factor == 1.0 {
        return None;
    }
    for vertex in scene.meshes.iter_mut().flat_map(|m| m.vertices.iter_mut()) {
        vertex.position = (vertex.position() * factor).to_array();
    }
    for view in &mut scene.views {
        view.eye *= factor;
        view.target *= factor;
    }
    for reflector in &mut scene.reflectors {
        reflector.plane.offset *= factor;
    }
    for light in &mut scene.lights {
        scale_light(light, factor);
    }
    Some(format!(
        "the scene is {extent} units across, outside {MIN_EXTENT_M}..{MAX_EXTENT_M} m; scaled by {factor} (positions in flags are in the scaled units)"
    ))
}

/// Scales a point or spot light's position and range by `factor`, and its intensity by
/// `factor^2`, so the scaled surfaces receive the illuminance the file gave them (a light
/// 10 units from a wall lights it alike after the scene shrinks to 1 m). Directional lights
/// are unchanged.
fn scale_light(light: &mut crate::Light, factor: f32) {
    use crate::LightKind;
    match &mut light.kind {
        LightKind::Directional { .. } => {}
        LightKind::Point {
            intensity_cd,
            position_world_m,
            range_m,
        }
        | LightKind::Spot {
            intensity_cd,
            position_world_m,
            range_m,
            ..
        } => {
            *intensity_cd *= factor * factor;
            *position_world_m *= factor;
            if let Some(range_m) = range_m {
                *range_m *= factor;
            }
        }
    }
}

/// An explicit plane: the scene's triangles in it, else a quad in it.
fn explicit(
    scene: &mut Scene,
    bounds: &Aabb,
    plane: Plane,
    options: &FloorOptions,
    notes: &mut Vec<String>,
) -> Option<usize> {
    let triangles = triangles_in_plane(scene, plane);
    let number = scene.reflectors.len() + 1;
    if triangles.is_empty() {
        notes.push(format!(
            "reflector {number}: no scene triangles lie in the plane {}; added a quad in it",
            describe(plane)
        ));
        add_quad(scene, bounds, plane, options)
    } else {
        notes.push(format!(
            "reflector {number}: {} scene triangles lie in the plane {}",
            triangles.len(),
            describe(plane)
        ));
        let name = if number == 1 {
            "reflector".to_string()
        } else {
            format!("mirror {number}")
        };
        Some(extract(scene, &triangles, &name))
    }
}

/// (mesh, triangle) pairs.
type TriangleRefs = Vec<(usize, usize)>;

fn triangle(scene: &Scene, mesh: usize, t: usize) -> [Vec3; 3] {
    let m = &scene.meshes[mesh];
    [0, 1, 2].map(|k| m.vertices[m.indices[t * 3 + k] as usize].position())
}

/// Triangles facing along `plane.normal` with all vertices within [`IN_PLANE_M`] of it, not
/// already a reflector's.
fn triangles_in_plane(scene: &Scene, plane: Plane) -> TriangleRefs {
    let mut found = Vec::new();
    for (m, mesh) in scene.meshes.iter().enumerate() {
        // Another reflector's triangles stay its own.
        if scene.reflectors.iter().any(|r| r.mesh == m) {
            continue;
        }
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = triangle(scene, m, t);
            let facing = (b - a)
                .cross(c - a)
                .try_normalize()
                .is_some_and(|n| n.dot(plane.normal) > FACING_COS);
            if facing
                && [a, b, c]
                    .iter()
                    .all(|&p| plane.height_of(p).abs() <= IN_PLANE_M)
            {
                found.push((m, t));
            }
        }
    }
    found
}

/// The floor: among upward-facing horizontal triangles near the bottom of the bounds, the
/// height with the largest area, if it covers enough of the footprint.
fn find_floor(scene: &Scene, bounds: &Aabb) -> Option<(Plane, TriangleRefs)> {
    let size = bounds.size();
    let footprint = size.x * size.z;
    // "At the bottom": within 2% of the height (and at least the in-plane tolerance).
    let bottom_band = (0.02 * size.y).max(2.0 * IN_PLANE_M);
    let mut candidates: Vec<(f32, f32, usize, usize)> = Vec::new(); // (height, area, mesh, tri)
    for (m, mesh) in scene.meshes.iter().enumerate() {
        for t in 0..mesh.triangle_count() {
            let [a, b, c] = triangle(scene, m, t);
            let cross = (b - a).cross(c - a);
            let area = 0.5 * cross.length();
            let Some(normal) = cross.try_normalize() else {
                continue;
            };
            let (low, high) = (a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y));
            if normal.y > FACING_COS
                && high - low <= IN_PLANE_M
                && low - bounds.min.y <= bottom_band
            {
                candidates.push(((a.y + b.y + c.y) / 3.0, area, m, t));
            }
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Group runs of heights no more than IN_PLANE_M apart; keep the run with the most area.
    let mut best: Option<(f32, std::ops::Range<usize>)> = None;
    let mut start = 0;
    while start < candidates.len() {
        let mut end = start + 1;
        while end < candidates.len() && candidates[end].0 - candidates[start].0 <= IN_PLANE_M {
            end += 1;
        }
        let area: f32 = candidates[start..end].iter().map(|c| c.1).sum();
        if best.as_ref().is_none_or(|(a, _)| area > *a) {
            best = Some((area, start..end));
        }
        start = end;
    }
    let (area, range) = best?;
    if area < FLOOR_MIN_COVERAGE * footprint {
        return None;
    }
    let run = &candidates[range];
    let triangles: TriangleRefs = run.iter().map(|c| (c.2, c.3)).collect();
    // The middle of the run's vertex heights: every vertex lies within IN_PLANE_M of it, as
    // triangle means lie within IN_PLANE_M of each other and vertices within IN_PLANE_M of
    // their triangle's mean.
    let (low, high) = triangles
        .iter()
        .flat_map(|&(m, t)| triangle(scene, m, t))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    Some((Plane::y(0.5 * (low + high)), triangles))
}

/// Moves `triangles` out of their meshes into a new mesh (with the material of the mesh that
/// gave the most of them) and returns its index.
fn extract(scene: &mut Scene, triangles: &TriangleRefs, name: &str) -> usize {
    let mut per_mesh = vec![0usize; scene.meshes.len()];
    for &(m, _) in triangles {
        per_mesh[m] += 1;
    }
    let material = per_mesh
        .iter()
        .enumerate()
        .max_by_key(|&(_, n)| *n)
        .map_or(0, |(m, _)| scene.meshes[m].material);
    let mut floor = Mesh::new(name, material);
    let mut removed = vec![Vec::new(); scene.meshes.len()];
    for &(m, t) in triangles {
        removed[m].push(t);
        let mesh = &scene.meshes[m];
        for k in 0..3 {
            floor
                .vertices
                .push(mesh.vertices[mesh.indices[t * 3 + k] as usize]);
            floor.indices.push(floor.vertices.len() as u32 - 1);
        }
    }
    for (mesh, mut gone) in scene.meshes.iter_mut().zip(removed) {
        if gone.is_empty() {
            continue;
        }
        gone.sort_unstable();
        let mut next = gone.iter().peekable();
        let mut kept = Vec::with_capacity(mesh.indices.len());
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            if next.peek() == Some(&&t) {
                next.next();
            } else {
                kept.extend_from_slice(tri);
            }
        }
        mesh.indices = kept;
    }
    scene.meshes.push(floor);
    scene.meshes.len() - 1
}

/// Adds a square in `plane`, centred under the bounds and eight times their largest extent
/// on each side (the far edge then sits near the horizon of the default view), with the floor colour; returns its mesh index.
fn add_quad(
    scene: &mut Scene,
    bounds: &Aabb,
    plane: Plane,
    options: &FloorOptions,
) -> Option<usize> {
    let n = plane.normal;
    let center = bounds.center();
    let center = center - plane.height_of(center) * n;
    let half = 8.0 * bounds.size().max_element().max(0.1);
    // Tangents u, v with u x v = n, so the quad is counter-clockwise seen from the normal side.
    let helper = if n.y.abs() < 0.9 { Vec3::Y } else { Vec3::Z };
    let u = helper.cross(n).normalize();
    let v = n.cross(u);
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(s, t)| {
        let p = center + (u * s + v * t) * half;
        // One more projection step removes most of the rounding of the first.
        (p - plane.height_of(p) * n, [s * half, t * half])
    });
    // Far from the origin f32 cannot hold a plane to a millimetre: no quad then.
    if corners
        .iter()
        .any(|(p, _)| !p.is_finite() || plane.height_of(*p).abs() > IN_PLANE_M)
    {
        return None;
    }
    let material = scene.materials.len();
    scene.materials.push(Material {
        name: "ground".into(),
        base_color_factor: [
            srgb_to_linear(options.color_srgb[0]),
            srgb_to_linear(options.color_srgb[1]),
            srgb_to_linear(options.color_srgb[2]),
            1.0,
        ],
        ..Material::default()
    });
    let mut mesh = Mesh::new("ground", material);
    for (p, uv) in corners {
        mesh.push_vertex(p, n, uv);
    }
    mesh.push_triangle(0, 1, 2);
    mesh.push_triangle(0, 2, 3);
    scene.meshes.push(mesh);
    Some(scene.meshes.len() - 1)
}

/// The `default` view: looks at (a little below) the centre of `bounds` from the front, 20 degrees to the right (+z, +x), far enough
/// for the bounding sphere to fit the vertical field of view, from eye height above the floor
/// (or from 25 degrees above for objects too small for a standing viewer).
pub fn frame_bounds(bounds: &Aabb, floor_y: f32) -> Option<NamedView> {
    if bounds.is_empty() || !bounds.min.is_finite() || !bounds.max.is_finite() {
        return None;
    }
    let center = bounds.center();
    let radius = (0.5 * bounds.size().length()).max(1e-3);
    let half_fov = (0.5 * DEFAULT_FOV_DEG).to_radians();
    let distance = 1.3 * radius / half_fov.sin();
    let rise = (distance * 25f32.to_radians().sin()).min(floor_y + EYE_HEIGHT_M - center.y);
    let rise = rise.clamp(-0.8 * distance, 0.8 * distance);
    let horizontal = (distance * distance - rise * rise).sqrt();
    let direction = Vec3::new(20f32.to_radians().sin(), 0.0, 20f32.to_radians().cos());
    let view = NamedView {
        name: "default".into(),
        eye: center + direction * horizontal + Vec3::Y * rise,
        // A little below the centre, so the reflection under the object is in the picture.
        target: center - Vec3::Y * (0.25 * bounds.size().y),
        fov_y_deg: DEFAULT_FOV_DEG,
        ortho_half_height_m: None,
    };
    view.validate().ok().map(|()| view)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives;

    fn cube_scene(bottom: f32) -> Scene {
        let mesh = primitives::cuboid(
            Vec3::new(-0.5, bottom, -0.5),
            Vec3::new(0.5, bottom + 1.0, 0.5),
            0,
        );
        Scene {
            name: "cube".into(),
            meshes: vec![mesh],
            materials: vec![Material::textured("m", 0)],
            textures: vec![crate::solid_color_texture("white", [255; 4])],
            ..Scene::default()
        }
    }

    #[test]
    fn object_without_floor_gets_a_ground_plane_touching_its_bottom() {
        let mut scene = cube_scene(0.25);
        let notes = prepare(&mut scene, &FloorOptions::default());
        let reflector = scene.reflectors[0];
        assert_eq!(reflector.plane, Plane::y(0.25), "{notes:?}");
        assert_eq!(scene.meshes[reflector.mesh].name, "ground");
        // The cube is untouched: its bottom still lies on the plane, so it touches its mirror.
        assert_eq!(scene.meshes[0].triangle_count(), 12);
        scene.validate().unwrap();
        let view = scene.view("default").unwrap();
        assert!(
            view.eye.y > 0.25 && view.eye.y <= 0.25 + EYE_HEIGHT_M + 1e-4,
            "{view:?}"
        );
    }

    #[test]
    fn a_floor_in_the_scene_becomes_the_reflector() {
        let mut scene = cube_scene(0.0);
        // A 4 m x 4 m floor quad at y = 0 under the cube.
        let mut floor = Mesh::new("floor quad", 0);
        for (x, z) in [(-2.0, 2.0), (2.0, 2.0), (2.0, -2.0), (-2.0, -2.0)] {
            floor.push_vertex(Vec3::new(x, 0.0, z), Vec3::Y, [0.0; 2]);
        }
        floor.push_triangle(0, 1, 2);
        floor.push_triangle(0, 2, 3);
        scene.meshes.push(floor);
        prepare(&mut scene, &FloorOptions::default());
        let reflector = scene.reflectors[0];
        assert_eq!(reflector.plane, Plane::y(0.0));
        assert_eq!(scene.meshes[reflector.mesh].triangle_count(), 2);
        assert_eq!(
            scene.meshes[1].triangle_count(),
            0,
            "moved out of the source mesh"
        );
        assert_eq!(
            scene.meshes[0].triangle_count(),
            12,
            "the cube's bottom faces down"
        );
        scene.validate().unwrap();
    }

    #[test]
    fn explicit_planes_use_triangles_in_them_or_a_quad() {
        let mut scene = cube_scene(0.0);
        prepare(
            &mut scene,
            &FloorOptions {
                planes: vec![PlaneChoice::Height(1.0)],
                ..FloorOptions::default()
            },
        );
        // The cube's top face lies in y = 1 and faces up.
        let reflector = scene.reflectors[0];
        assert_eq!(scene.meshes[reflector.mesh].triangle_count(), 2);
        assert_eq!(scene.meshes[0].triangle_count(), 10);
        scene.validate().unwrap();

        let mut scene = cube_scene(0.0);
        let plane = Plane::from_point_normal(Vec3::new(0.0, 0.0, -3.0), Vec3::Z).unwrap();
        prepare(
            &mut scene,
            &FloorOptions {
                planes: vec![PlaneChoice::Plane(plane)],
                ..FloorOptions::default()
            },
        );
        let reflector = scene.reflectors[0];
        assert_eq!(scene.meshes[reflector.mesh].name, "ground");
        scene.validate().unwrap();
        for v in &scene.meshes[reflector.mesh].vertices {
            assert!(plane.height_of(v.position()).abs() < 1e-5);
            assert_eq!(v.normal(), Vec3::Z);
        }
    }

    #[test]
    fn millimetre_and_tiny_scenes_are_scaled_by_powers_of_ten() {
        let mut scene = cube_scene(0.0);
        for v in &mut scene.meshes[0].vertices {
            v.position = (v.position() * 550.0).to_array();
        }
        let note = normalize_units(&mut scene).expect("scaled");
        assert!(note.contains("0.01"), "{note}");
        assert!((scene.bounds().size().y - 5.5).abs() < 1e-4);
        let mut scene = cube_scene(0.0);
        for v in &mut scene.meshes[0].vertices {
            v.position = (v.position() * 0.06).to_array();
        }
        normalize_units(&mut scene).expect("scaled");
        assert!((scene.bounds().size().y - 0.6).abs() < 1e-5);
        let mut scene = cube_scene(0.0);
        assert_eq!(normalize_units(&mut scene), None);
    }

    #[test]
    fn scaling_the_units_keeps_what_the_lights_give_each_surface() {
        let mut scene = cube_scene(0.0);
        for vertex in scene.meshes.iter_mut().flat_map(|m| m.vertices.iter_mut()) {
            vertex.position = (vertex.position() * 1000.0).to_array();
        }
        scene.lights.push(crate::Light {
            name: "bulb".into(),
            color_linear: [1.0; 3],
            kind: crate::LightKind::Point {
                intensity_cd: 4.0e6,
                position_world_m: Vec3::new(0.0, 2000.0, 0.0),
                range_m: Some(5000.0),
            },
        });
        let top = Vec3::new(0.0, 1000.0, 0.0);
        let (before, _) = scene.lights[0].illuminance_at(top);
        assert!(normalize_units(&mut scene).is_some());
        let (after, _) = scene.lights[0].illuminance_at(top * 0.01);
        assert!(
            (after[0] / before[0] - 1.0).abs() < 1e-4,
            "{before:?} {after:?}"
        );
        let crate::LightKind::Point { range_m, .. } = scene.lights[0].kind else {
            panic!();
        };
        assert_eq!(range_m, Some(50.0));
    }

    #[test]
    fn empty_scene_gets_no_reflector() {
        let mut scene = Scene::default();
        let notes = prepare(&mut scene, &FloorOptions::default());
        assert!(scene.reflectors.is_empty());
        assert_eq!(notes.len(), 1);
    }
}
