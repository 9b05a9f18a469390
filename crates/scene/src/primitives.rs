//! Mesh builders for tests and small scenes.
//!
//! The `Mesh`-returning functions ([`quad_y`], [`cuboid`], [`cylinder`]) build one part each; the
//! `add_*` functions append to an existing mesh so a scene can batch many parts with one material
//! into one draw call. All output is in world space with counter-clockwise front faces and unit
//! normals. Texture coordinates are measured in metres times a `uv_per_m` factor (texture repeats
//! per metre), so texel density is the same on every surface.

use std::f32::consts::TAU;

use glam::Vec3;

use crate::Mesh;

/// An upward-facing (normal +y) rectangle centred on `center`, spanning `2 * half_extent_x` by
/// `2 * half_extent_z` metres. `uv_scale` is texture repeats per metre; uv is anchored at the world
/// origin (u along +x, v along -z) so neighbouring quads continue each other's texture.
pub fn quad_y(
    center: Vec3,
    half_extent_x: f32,
    half_extent_z: f32,
    uv_scale: f32,
    material: usize,
) -> Mesh {
    let mut mesh = Mesh::new("quad", material);
    add_rect(
        &mut mesh,
        center + Vec3::new(-half_extent_x, 0.0, half_extent_z),
        Vec3::new(2.0 * half_extent_x, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -2.0 * half_extent_z),
        [1, 1],
        uv_scale,
    );
    mesh
}

/// An axis-aligned box from `min` to `max` with outward faces, flat normals and one texture
/// repeat per metre.
pub fn cuboid(min: Vec3, max: Vec3, material: usize) -> Mesh {
    let mut mesh = Mesh::new("cuboid", material);
    add_cuboid(&mut mesh, min, max, 1, 1.0);
    mesh
}

/// A closed cylinder standing on `base_center` (axis +y) with `segments` sides (at least 3),
/// smooth side normals, flat caps, and texture repeats sized to about one per metre.
pub fn cylinder(
    base_center: Vec3,
    radius: f32,
    height: f32,
    segments: u32,
    material: usize,
) -> Mesh {
    let mut mesh = Mesh::new("cylinder", material);
    let segments = segments.max(3);
    let u_repeats = repeats_around(radius, 1.0);
    add_lathe(
        &mut mesh,
        &Lathe {
            base_center,
            runs: &[vec![[radius, 0.0], [radius, height]]],
            segments,
            u_repeats,
            v_per_m: 1.0,
        },
    );
    add_disc(&mut mesh, base_center, radius, segments, false, 1.0);
    add_disc(
        &mut mesh,
        base_center + Vec3::Y * height,
        radius,
        segments,
        true,
        1.0,
    );
    mesh
}

/// Whole number of texture repeats around a circle of `radius_m` (at least one) closest to one
/// repeat per `1 / uv_per_m` metres, so the wrap-around seam does not break the texture.
pub fn repeats_around(radius_m: f32, uv_per_m: f32) -> f32 {
    (TAU * radius_m * uv_per_m).round().max(1.0)
}

/// Appends a flat rectangle with corner `origin` and edge vectors `u` and `v`, subdivided into
/// `subdivisions[0] x subdivisions[1]` quads. The front face (and the normal) is along `u x v`.
/// UVs are the world position projected on the edge directions, times `uv_per_m`.
pub fn add_rect(
    mesh: &mut Mesh,
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    subdivisions: [u32; 2],
    uv_per_m: f32,
) {
    let normal = u.cross(v).normalize_or_zero();
    let (u_dir, v_dir) = (u.normalize_or_zero(), v.normalize_or_zero());
    let [nu, nv] = subdivisions.map(|n| n.max(1));
    mesh.push_grid(nu, nv, |i, j| {
        let p = origin + u * (i as f32 / nu as f32) + v * (j as f32 / nv as f32);
        (
            p,
            normal,
            [p.dot(u_dir) * uv_per_m, p.dot(v_dir) * uv_per_m],
        )
    });
}

/// Appends an axis-aligned box from `min` to `max` with outward flat faces, each face split into
/// `subdivisions` x `subdivisions` quads.
pub fn add_cuboid(mesh: &mut Mesh, min: Vec3, max: Vec3, subdivisions: u32, uv_per_m: f32) {
    let d = max - min;
    let n = [subdivisions; 2];
    let (dx, dy, dz) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    // Each face: corner, then edge vectors ordered so that u x v is the outward normal.
    let faces = [
        (Vec3::new(max.x, min.y, max.z), -dz, dy), // +x
        (min, dz, dy),                             // -x
        (Vec3::new(min.x, max.y, max.z), dx, -dz), // +y
        (min, dx, dz),                             // -y
        (Vec3::new(min.x, min.y, max.z), dx, dy),  // +z
        (Vec3::new(max.x, min.y, min.z), -dx, dy), // -z
    ];
    for (origin, u, v) in faces {
        add_rect(mesh, origin, u, v, n, uv_per_m);
    }
}

/// Appends a flat disc (triangle fan, `segments` triangles) in the horizontal plane through
/// `center`, facing up (`facing_up`) or down.
pub fn add_disc(
    mesh: &mut Mesh,
    center: Vec3,
    radius: f32,
    segments: u32,
    facing_up: bool,
    uv_per_m: f32,
) {
    let segments = segments.max(3);
    let normal = if facing_up { Vec3::Y } else { Vec3::NEG_Y };
    let uv = |p: Vec3| [p.x * uv_per_m, -p.z * uv_per_m];
    let hub = mesh.push_vertex(center, normal, uv(center));
    let ring: Vec<u32> = (0..segments)
        .map(|i| {
            let angle = TAU * i as f32 / segments as f32;
            let p = center + radius * Vec3::new(angle.cos(), 0.0, -angle.sin());
            mesh.push_vertex(p, normal, uv(p))
        })
        .collect();
    for i in 0..segments as usize {
        let (a, b) = (ring[i], ring[(i + 1) % segments as usize]);
        // Increasing angle runs counter-clockwise seen from above.
        if facing_up {
            mesh.push_triangle(hub, a, b);
        } else {
            mesh.push_triangle(hub, b, a);
        }
    }
}

/// A surface of revolution about the vertical axis through `base_center`.
#[derive(Clone, Copy, Debug)]
pub struct Lathe<'a> {
    /// Point on the axis at profile height 0.
    pub base_center: Vec3,
    /// Profile runs of `[radius_m, height_m]` points. Within a run normals are smooth; between
    /// runs the edge is hard. Each run must go "upwards" in the sense that the outward side is on
    /// its right in the (radius, height) plane: `(d height, -d radius)` is the outward normal.
    /// Radii must be positive (close a pole with [`add_disc`]).
    pub runs: &'a [Vec<[f32; 2]>],
    /// Segments around the axis (at least 3).
    pub segments: u32,
    /// Texture repeats around the full circle (use [`repeats_around`] for a seamless wrap).
    pub u_repeats: f32,
    /// Texture repeats per metre along the profile.
    pub v_per_m: f32,
}

/// Appends a [`Lathe`] surface: `segments x (points - 1)` quads per run.
pub fn add_lathe(mesh: &mut Mesh, lathe: &Lathe) {
    let segments = lathe.segments.max(3);
    let mut profile_length = 0.0;
    for run in lathe.runs.iter().filter(|run| run.len() >= 2) {
        let normals = polyline_normals(run);
        let lengths = cumulative_lengths(run, profile_length);
        profile_length = *lengths.last().unwrap_or(&profile_length);
        mesh.push_grid(segments, run.len() as u32 - 1, |i, j| {
            // Angle grows counter-clockwise seen from above (from +x towards -z), which with the
            // profile going up makes dP/di x dP/dj point outwards.
            let angle = TAU * i as f32 / segments as f32;
            let (sin, cos) = angle.sin_cos();
            let [radius, height] = run[j as usize];
            let [n_radial, n_up] = normals[j as usize];
            let position = lathe.base_center + Vec3::new(radius * cos, height, -radius * sin);
            let normal = Vec3::new(n_radial * cos, n_up, -n_radial * sin);
            let uv = [
                lathe.u_repeats * i as f32 / segments as f32,
                lengths[j as usize] * lathe.v_per_m,
            ];
            (position, normal, uv)
        });
    }
}

/// A band swept along a circular arc in a vertical plane: arches, ribs, window heads.
#[derive(Clone, Copy, Debug)]
pub struct ArcSweep<'a> {
    /// Centre of the arc (the springing centre of an arch).
    pub center: Vec3,
    /// Horizontal unit direction at angle 0; the arc turns from it towards +y.
    pub span_direction: Vec3,
    /// Start angle in radians (0 = along `span_direction`, pi/2 = straight up).
    pub start_angle: f32,
    /// End angle in radians; must be greater than `start_angle`.
    pub end_angle: f32,
    /// Segments along the arc (at least 1).
    pub segments: u32,
    /// Cross-section runs of `[radial_m, depth_m]` points: radial distance from the arc centre
    /// and offset along `span_direction x Y`. Within a run normals are smooth, between runs hard.
    /// The outward normal of a run is on its right, `(d depth, -d radial)`.
    pub runs: &'a [Vec<[f32; 2]>],
    /// Texture repeats per metre (along the arc and across the section).
    pub uv_per_m: f32,
}

/// Appends an [`ArcSweep`]: `segments x (points - 1)` quads per cross-section run. The ends are
/// left open because arches end on capitals or inside walls.
pub fn add_arc_sweep(mesh: &mut Mesh, sweep: &ArcSweep) {
    let h = sweep.span_direction.normalize_or_zero();
    // With e = radial, t = tangent (increasing angle) and d = h x Y we have e x t = d, so the
    // sweep tangent crossed with a section direction gives the section's right-hand normal.
    let depth_axis = h.cross(Vec3::Y);
    let segments = sweep.segments.max(1);
    let mut section_length = 0.0;
    for run in sweep.runs.iter().filter(|run| run.len() >= 2) {
        let normals = polyline_normals(run);
        let lengths = cumulative_lengths(run, section_length);
        section_length = *lengths.last().unwrap_or(&section_length);
        mesh.push_grid(segments, run.len() as u32 - 1, |i, j| {
            let angle = sweep.start_angle
                + (sweep.end_angle - sweep.start_angle) * i as f32 / segments as f32;
            let radial = h * angle.cos() + Vec3::Y * angle.sin();
            let [rho, w] = run[j as usize];
            let [n_radial, n_depth] = normals[j as usize];
            let position = sweep.center + radial * rho + depth_axis * w;
            let normal = (radial * n_radial + depth_axis * n_depth).normalize_or_zero();
            let uv = [
                angle * rho * sweep.uv_per_m,
                lengths[j as usize] * sweep.uv_per_m,
            ];
            (position, normal, uv)
        });
    }
}

/// Appends a flat strip of quads between two matching polylines (`bottom[i]` to `top[i]`), split
/// into `layers` rows (at least one), all with normal `facing`; the winding of each triangle is
/// chosen to face that way. Degenerate triangles (where bottom and top meet) are skipped. `uv_of`
/// maps a position to its uv.
pub fn add_strip(
    mesh: &mut Mesh,
    bottom: &[Vec3],
    top: &[Vec3],
    layers: u32,
    facing: Vec3,
    uv_of: impl Fn(Vec3) -> [f32; 2],
) {
    const EPSILON_M2: f32 = 1e-10;
    let facing = facing.normalize_or_zero();
    let count = bottom.len().min(top.len());
    let layers = layers.max(1);
    let rows: Vec<Vec<u32>> = (0..=layers)
        .map(|l| {
            let s = l as f32 / layers as f32;
            (0..count)
                .map(|i| {
                    let p = bottom[i].lerp(top[i], s);
                    mesh.push_vertex(p, facing, uv_of(p))
                })
                .collect()
        })
        .collect();
    for pair in rows.windows(2) {
        let (lower, upper) = (&pair[0], &pair[1]);
        for i in 1..count {
            let (b0, b1, t0, t1) = (lower[i - 1], lower[i], upper[i - 1], upper[i]);
            for [a, b, c] in [[b0, b1, t1], [b0, t1, t0]] {
                let [pa, pb, pc] = [a, b, c].map(|k| mesh.vertices[k as usize].position());
                if (pb - pa).cross(pc - pa).length_squared() > EPSILON_M2 {
                    mesh.push_triangle_facing(a, b, c, facing);
                }
            }
        }
    }
}

/// Splits every segment of a 2D polyline into `pieces` equal parts.
pub fn subdivide_polyline(points: &[[f32; 2]], pieces: u32) -> Vec<[f32; 2]> {
    let pieces = pieces.max(1);
    let mut out = Vec::with_capacity(points.len() * pieces as usize);
    for pair in points.windows(2) {
        let ([x0, y0], [x1, y1]) = (pair[0], pair[1]);
        for k in 0..pieces {
            let t = k as f32 / pieces as f32;
            out.push([x0 + (x1 - x0) * t, y0 + (y1 - y0) * t]);
        }
    }
    out.extend(points.last().copied());
    out
}

/// Unit right-hand normals `(dy, -dx)` of a 2D polyline, averaged at interior points so the run
/// shades smoothly.
fn polyline_normals(points: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let segment_normal = |a: [f32; 2], b: [f32; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = (dx * dx + dy * dy).sqrt().max(f32::MIN_POSITIVE);
        [dy / length, -dx / length]
    };
    (0..points.len())
        .map(|i| {
            let before = (i > 0).then(|| segment_normal(points[i - 1], points[i]));
            let after = (i + 1 < points.len()).then(|| segment_normal(points[i], points[i + 1]));
            let [x, y] = match (before, after) {
                (Some(a), Some(b)) => [a[0] + b[0], a[1] + b[1]],
                (Some(n), None) | (None, Some(n)) => n,
                (None, None) => [0.0, 1.0],
            };
            let length = (x * x + y * y).sqrt().max(f32::MIN_POSITIVE);
            [x / length, y / length]
        })
        .collect()
}

/// Running arc length along a 2D polyline, starting at `start`.
fn cumulative_lengths(points: &[[f32; 2]], start: f32) -> Vec<f32> {
    let mut total = start;
    let mut out = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            total += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
        }
        out.push(total);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's winding normal agrees with its vertices' average normal.
    fn assert_winding(mesh: &Mesh) {
        for tri in mesh.indices.chunks_exact(3) {
            let v = [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize]);
            let face = (v[1].position() - v[0].position()).cross(v[2].position() - v[0].position());
            let average = v[0].normal() + v[1].normal() + v[2].normal();
            assert!(
                face.dot(average) > 0.0,
                "{}: triangle {tri:?} winds backwards",
                mesh.name
            );
        }
    }

    #[test]
    fn quad_faces_up() {
        let mesh = quad_y(Vec3::new(1.0, 2.0, 3.0), 2.0, 1.0, 1.0, 0);
        assert_eq!(mesh.triangle_count(), 2);
        assert!(mesh
            .vertices
            .iter()
            .all(|v| v.normal == [0.0, 1.0, 0.0] && v.position[1] == 2.0));
        assert_winding(&mesh);
    }

    #[test]
    fn cuboid_faces_outwards() {
        let mesh = cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0), 0);
        assert_eq!(mesh.triangle_count(), 12);
        assert_winding(&mesh);
        let center = Vec3::new(0.5, 1.0, 1.5);
        for v in &mesh.vertices {
            assert!((v.position() - center).dot(v.normal()) > 0.0);
        }
    }

    #[test]
    fn cylinder_faces_outwards() {
        let mesh = cylinder(Vec3::ZERO, 0.5, 2.0, 16, 0);
        assert_eq!(mesh.triangle_count(), 2 * 16 + 2 * 16);
        assert_winding(&mesh);
        for v in &mesh.vertices {
            assert!((v.normal().length() - 1.0).abs() < 1e-5);
            assert!((v.position() - Vec3::Y).dot(v.normal()) > 0.0);
        }
    }

    #[test]
    fn arc_sweep_faces_outwards() {
        let section = [vec![
            [1.0, 0.2],
            [1.0, -0.2],
            [1.4, -0.2],
            [1.4, 0.2],
            [1.0, 0.2],
        ]];
        for span_direction in [Vec3::X, Vec3::NEG_Z, Vec3::new(0.6, 0.0, 0.8)] {
            let mut mesh = Mesh::new("arc", 0);
            add_arc_sweep(
                &mut mesh,
                &ArcSweep {
                    center: Vec3::ZERO,
                    span_direction,
                    start_angle: 0.0,
                    end_angle: std::f32::consts::PI,
                    segments: 12,
                    runs: &section,
                    uv_per_m: 1.0,
                },
            );
            assert_winding(&mesh);
            // Points on the intrados (radius 1) face the centre, on the extrados away from it.
            for v in &mesh.vertices {
                let radial = v.position().length();
                let outward = v.position().normalize().dot(v.normal());
                if (radial - 1.0).abs() < 0.02 && outward.abs() > 0.9 {
                    assert!(outward < 0.0);
                }
            }
        }
    }

    #[test]
    fn strip_faces_requested_side() {
        let mut mesh = Mesh::new("strip", 0);
        let bottom = [
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(0.0, 0.0, -2.0),
        ];
        let top = bottom.map(|p| p + Vec3::Y * 2.0);
        add_strip(&mut mesh, &bottom, &top, 2, Vec3::X, |p| [p.z, p.y]);
        assert_eq!(mesh.triangle_count(), 8);
        assert_winding(&mesh);
    }

    #[test]
    fn subdivide_splits_segments() {
        let out = subdivide_polyline(&[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]], 2);
        assert_eq!(
            out,
            vec![[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]
        );
    }
}
