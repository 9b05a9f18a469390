//! The paper's test scene: a procedural, cathedral-like hall of columns, arches and a glossy floor.
//!
//! Fuhrmann, Tobler and Maierhofer (2004) evaluate on "a cathedral like formation consisting of
//! columns, arches, and a floor, each textured", 40,250 triangles, rendered at 1280x1024 and seen
//! down the nave (their figures 10-14) and from another angle (figure 15). Their model is not
//! available, so this module builds a basilica of the same character and triangle count:
//!
//! - a nave along -z from the entrance wall at z = 0 to the far wall at z = -[`LENGTH_M`], with two
//!   rows of [`COLUMNS_PER_ROW`] round columns (plinth, torus base, tapering shaft, flared capital,
//!   abacus) [`BAY_M`] apart at x = +-[`ARCADE_X_M`];
//! - round arcade arches between neighbouring columns, walls above them up to
//!   [`NAVE_WALL_TOP_Y_M`], wall shafts rising from the capitals to transverse ribs, and a barrel
//!   vault closing the nave;
//! - side aisles with transverse arches, a flat ceiling, pilasters and round-headed windows of
//!   leaded glass (unlit, so they glow), and end walls (with a rose window at the far end);
//! - one flat floor of polished checkered marble at y = 0: the reflector.
//!
//! The hall is closed, so reflections show architecture rather than the void. Every surface is
//! textured with UVs measured in metres (per-material repeat sizes), so texel density is uniform.
//! The result is deterministic: the same options give bit-identical scenes.
//!
//! Tessellation scales with [`CathedralOptions::detail`]: curved parts are refined in both of
//! their directions by `sqrt(detail)`, so the triangle count grows roughly in proportion.

mod textures;

use std::f32::consts::{FRAC_PI_2, PI};

use glam::Vec3;

use crate::primitives::{
    add_arc_sweep, add_cuboid, add_lathe, add_rect, add_strip, repeats_around, subdivide_polyline,
    ArcSweep, Lathe,
};
use crate::{Material, Mesh, NamedView, Plane, Reflector, Scene, SceneError, Texture};

use textures::{ashlar, checkered_marble, leaded_glass, marble, Ashlar, Marble};

/// The paper's triangle count for its test scene (section 6, figure 9).
pub const PAPER_TRIANGLES: usize = 40_250;

/// Smallest supported [`CathedralOptions::detail`].
pub const MIN_DETAIL: f32 = 0.1;
/// Largest supported [`CathedralOptions::detail`] (about 1.3 million triangles).
pub const MAX_DETAIL: f32 = 32.0;

/// Distance between neighbouring columns along the nave, metres.
pub const BAY_M: f32 = 5.0;
/// Number of bays along the nave; the end walls act as the outermost supports.
pub const BAYS: u32 = 11;
/// Columns in each of the two rows.
pub const COLUMNS_PER_ROW: u32 = BAYS - 1;
/// Length of the hall along -z, metres.
pub const LENGTH_M: f32 = BAY_M * BAYS as f32;
/// Distance of the column axes from the nave's centre line, metres.
pub const ARCADE_X_M: f32 = 4.0;
/// Distance of the aisle walls' inner faces from the centre line, metres.
pub const AISLE_WALL_X_M: f32 = 8.5;
/// Column shaft radius at its foot, metres (about 1 m diameter).
pub const COLUMN_RADIUS_M: f32 = 0.5;
/// Height of the abacus top, where the arches spring, metres.
pub const SPRING_Y_M: f32 = 7.0;
/// Height of the nave walls' top, where the vault springs, metres.
pub const NAVE_WALL_TOP_Y_M: f32 = 12.0;
/// Height of the aisles' flat ceiling, metres.
pub const AISLE_CEILING_Y_M: f32 = 10.5;

/// Half the thickness of the walls above the arcades, metres.
const NAVE_WALL_HALF_THICKNESS_M: f32 = 0.3;
/// Barrel vault radius: it springs from the nave faces of the walls above the arcades.
const VAULT_RADIUS_M: f32 = ARCADE_X_M - NAVE_WALL_HALF_THICKNESS_M;
/// Arcade arch: radius of its centre line (springing on the column axes), radial half-width and
/// half-depth of its band, metres.
const ARCADE_RADIUS_M: f32 = BAY_M * 0.5;
const ARCADE_HALF_WIDTH_M: f32 = 0.3;
const ARCADE_HALF_DEPTH_M: f32 = 0.45;
/// Pilasters on the aisle walls: depth out of the wall and half-width, metres.
const PILASTER_DEPTH_M: f32 = 0.3;
const PILASTER_HALF_WIDTH_M: f32 = 0.4;
/// Aisle windows: half-width, sill height, height where the round head springs, recess depth.
const WINDOW_HALF_WIDTH_M: f32 = 0.8;
const WINDOW_SILL_Y_M: f32 = 3.0;
const WINDOW_SPRING_Y_M: f32 = 6.5;
const WINDOW_RECESS_M: f32 = 0.6;
/// Rose window in the far wall: centre height and inner radius, metres.
const ROSE_CENTER_Y_M: f32 = 11.3;
const ROSE_RADIUS_M: f32 = 2.2;

/// Texture repeats per metre of each material (the inverse is the repeat size in metres).
const FLOOR_UV_PER_M: f32 = 0.5;
const WALL_UV_PER_M: f32 = 0.5;
const MARBLE_UV_PER_M: f32 = 0.5;
const DARK_STONE_UV_PER_M: f32 = 0.5;
const VAULT_UV_PER_M: f32 = 0.5;
const GLASS_UV_PER_M: f32 = 0.625;

/// Options for [`cathedral`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CathedralOptions {
    /// 1.0 = the paper's 40,250 triangles; triangle count roughly proportional (0.25 ~ 10k, 4 ~ 160k, 16 ~ 640k) by tessellation
    pub detail: f32,
}

impl Default for CathedralOptions {
    fn default() -> Self {
        Self { detail: 1.0 }
    }
}

/// Indices of the cathedral's materials in [`Scene::materials`] (textures use the same order).
pub mod material {
    /// Polished checkered marble floor (the reflector).
    pub const FLOOR: usize = 0;
    /// Sandstone ashlar walls.
    pub const WALL: usize = 1;
    /// Cream veined marble columns and wall shafts.
    pub const MARBLE: usize = 2;
    /// Darker stone: arches, ribs, plinths, abaci.
    pub const DARK_STONE: usize = 3;
    /// Light limestone vault and aisle ceilings.
    pub const VAULT: usize = 4;
    /// Leaded glass windows, unlit so they read as light sources.
    pub const GLASS: usize = 5;
}

/// Index of the floor mesh (the reflector) in [`Scene::meshes`].
pub const FLOOR_MESH: usize = 0;

/// Builds the cathedral. Fails with [`SceneError::InvalidDetail`] when `options.detail` is not
/// finite or lies outside [[`MIN_DETAIL`], [`MAX_DETAIL`]].
pub fn cathedral(options: &CathedralOptions) -> Result<Scene, SceneError> {
    let detail = options.detail;
    if !detail.is_finite() || !(MIN_DETAIL..=MAX_DETAIL).contains(&detail) {
        return Err(SceneError::InvalidDetail {
            detail,
            min: MIN_DETAIL,
            max: MAX_DETAIL,
        });
    }
    let t = Tessellation::new(detail);
    let meshes = vec![
        floor(&t),
        columns(&t),
        column_blocks(),
        arcade_arches(&t),
        aisle_arches(&t),
        nave_walls(&t),
        wall_shafts(&t),
        vault_ribs(&t),
        vault(&t),
        aisle_ceilings(&t),
        aisle_walls(&t),
        pilasters(),
        end_walls(&t),
        rose_moulding(&t),
        windows(&t),
    ];
    debug_assert_eq!(meshes[FLOOR_MESH].name, "floor");
    let scene = Scene {
        name: "cathedral".to_owned(),
        meshes,
        materials: materials(),
        textures: textures(),
        reflectors: vec![Reflector {
            plane: Plane::y(0.0),
            mesh: FLOOR_MESH,
        }],
        views: views(),
        lights: Vec::new(),
    };
    scene.validate()?;
    Ok(scene)
}

/// Tessellation counts for one detail level. Base values are for detail 1.0 and were tuned to
/// give the paper's 40,250 triangles; each scales with `sqrt(detail)` because every part is
/// refined along two directions. The bases are even, so detail 0.25 halves them exactly.
#[derive(Clone, Copy, Debug)]
struct Tessellation {
    /// Segments around a column.
    column_segments: u32,
    /// Pieces of the half-round torus at a column's foot.
    torus_pieces: u32,
    /// Stacks along a column shaft (it tapers, so the profile is curved).
    shaft_stacks: u32,
    /// Pieces of a capital's flaring bell.
    capital_pieces: u32,
    /// Segments along an arcade arch (a semicircle).
    arch_segments: u32,
    /// Segments along an aisle arch.
    aisle_arch_segments: u32,
    /// Segments along a vault rib.
    rib_segments: u32,
    /// Pieces per face and per rounded edge of an arch's or rib's cross-section.
    section_pieces: u32,
    /// Segments around a wall shaft.
    wall_shaft_segments: u32,
    /// Rows of flat strips and grids (walls, floor rows per bay, shaft stacks).
    layers: u32,
    /// Pieces along the bottom edge of a bay of nave wall.
    spandrel_pieces: u32,
    /// Segments across the barrel vault.
    vault_segments: u32,
    /// Floor cells across the hall.
    floor_cells_x: u32,
    /// Pieces around a window head.
    window_pieces: u32,
    /// Pieces across an end wall.
    end_wall_pieces: u32,
    /// Segments around the rose window.
    rose_segments: u32,
}

impl Tessellation {
    fn new(detail: f32) -> Self {
        let q = detail.sqrt();
        let n = |base: f32, min: u32| ((base * q).round() as u32).max(min);
        Self {
            column_segments: n(18.0, 6),
            torus_pieces: n(6.0, 2),
            shaft_stacks: n(6.0, 1),
            capital_pieces: n(4.0, 1),
            arch_segments: n(12.0, 4),
            aisle_arch_segments: n(10.0, 3),
            rib_segments: n(16.0, 4),
            section_pieces: n(2.0, 1),
            wall_shaft_segments: n(12.0, 4),
            layers: n(2.0, 1),
            spandrel_pieces: n(12.0, 4),
            vault_segments: n(24.0, 6),
            floor_cells_x: n(8.0, 2),
            window_pieces: n(8.0, 3),
            end_wall_pieces: n(48.0, 12),
            rose_segments: n(20.0, 8),
        }
    }
}

/// z of the `k`-th column (1-based) along the nave.
fn column_z(k: u32) -> f32 {
    -BAY_M * k as f32
}

/// z of the centre of bay `j` (0-based, from the entrance).
fn bay_center_z(j: u32) -> f32 {
    -BAY_M * (j as f32 + 0.5)
}

/// Both sides of the nave: +1 for +x, -1 for -x.
const SIDES: [f32; 2] = [1.0, -1.0];

fn floor(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("floor", material::FLOOR);
    // u along +x and v along -z give the +y normal; the texture seam lies on the centre line.
    add_rect(
        &mut mesh,
        Vec3::new(-AISLE_WALL_X_M, 0.0, 0.0),
        Vec3::X * (2.0 * AISLE_WALL_X_M),
        Vec3::NEG_Z * LENGTH_M,
        [t.floor_cells_x, t.layers * BAYS],
        FLOOR_UV_PER_M,
    );
    mesh
}

/// Column profile heights, metres: plinth top, torus top, shaft top, capital top (abacus bottom).
const PLINTH_TOP_Y_M: f32 = 0.3;
const TORUS_RADIUS_M: f32 = 0.11;
const SHAFT_TOP_Y_M: f32 = 6.3;
const CAPITAL_TOP_Y_M: f32 = 6.75;
const ABACUS_HALF_WIDTH_M: f32 = 0.75;
const PLINTH_HALF_WIDTH_M: f32 = 0.7;

/// Profile runs of one column, `[radius, height]`, bottom to top so the outside is on the right.
fn column_profile(t: &Tessellation) -> Vec<Vec<[f32; 2]>> {
    // Base: a half-round torus sitting on the plinth, ending in a flat ledge onto the shaft.
    let torus_center = [COLUMN_RADIUS_M + 0.06, PLINTH_TOP_Y_M + TORUS_RADIUS_M];
    let mut base: Vec<[f32; 2]> = (0..=t.torus_pieces)
        .map(|i| {
            let a = -FRAC_PI_2 + PI * i as f32 / t.torus_pieces as f32;
            [
                torus_center[0] + TORUS_RADIUS_M * a.cos(),
                torus_center[1] + TORUS_RADIUS_M * a.sin(),
            ]
        })
        .collect();
    let shaft_foot_y = torus_center[1] + TORUS_RADIUS_M;
    base.push([COLUMN_RADIUS_M, shaft_foot_y]);
    // Shaft: tapering towards the top (entasis), smooth normals along it.
    let taper_m = 0.05;
    let shaft: Vec<[f32; 2]> = (0..=t.shaft_stacks)
        .map(|i| {
            let s = i as f32 / t.shaft_stacks as f32;
            [
                COLUMN_RADIUS_M - taper_m * s * s,
                shaft_foot_y + (SHAFT_TOP_Y_M - shaft_foot_y) * s,
            ]
        })
        .collect();
    // Capital: a bell flaring out to carry the abacus.
    let neck = COLUMN_RADIUS_M - taper_m;
    let capital: Vec<[f32; 2]> = (0..=t.capital_pieces)
        .map(|i| {
            let s = i as f32 / t.capital_pieces as f32;
            [
                neck + (ABACUS_HALF_WIDTH_M - 0.03 - neck) * s * s,
                SHAFT_TOP_Y_M + (CAPITAL_TOP_Y_M - SHAFT_TOP_Y_M) * s,
            ]
        })
        .collect();
    vec![base, shaft, capital]
}

/// Both rows of columns, as one marble mesh.
fn column_positions() -> impl Iterator<Item = Vec3> {
    SIDES.into_iter().flat_map(|side| {
        (1..=COLUMNS_PER_ROW).map(move |k| Vec3::new(side * ARCADE_X_M, 0.0, column_z(k)))
    })
}

fn columns(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("columns", material::MARBLE);
    let profile = column_profile(t);
    for base_center in column_positions() {
        mesh.begin_object();
        add_lathe(
            &mut mesh,
            &Lathe {
                base_center,
                runs: &profile,
                segments: t.column_segments,
                u_repeats: repeats_around(COLUMN_RADIUS_M, MARBLE_UV_PER_M),
                v_per_m: MARBLE_UV_PER_M,
            },
        );
    }
    mesh
}

/// Square plinths under and abaci over the columns, imposts for the aisle arches and vault
/// ribs, and responds (flat piers) at the end walls where the outermost arcade arches spring.
fn column_blocks() -> Mesh {
    let mut mesh = Mesh::new("column_blocks", material::DARK_STONE);
    for c in column_positions() {
        mesh.begin_object();
        let plinth = Vec3::new(PLINTH_HALF_WIDTH_M, 0.0, PLINTH_HALF_WIDTH_M);
        add_cuboid(
            &mut mesh,
            c - plinth,
            c + plinth + Vec3::Y * PLINTH_TOP_Y_M,
            1,
            DARK_STONE_UV_PER_M,
        );
        let abacus = Vec3::new(ABACUS_HALF_WIDTH_M, 0.0, ABACUS_HALF_WIDTH_M);
        add_cuboid(
            &mut mesh,
            c - abacus + Vec3::Y * CAPITAL_TOP_Y_M,
            c + abacus + Vec3::Y * SPRING_Y_M,
            1,
            DARK_STONE_UV_PER_M,
        );
    }
    // Imposts: blocks the aisle arches land on at the pilasters, and small capitals on the wall
    // shafts under the vault ribs, so no arch or rib end hangs open in the air.
    for side in SIDES {
        for k in 1..=COLUMNS_PER_ROW {
            mesh.begin_object();
            let z = column_z(k);
            let (xa, xb) = (side * (PILASTER_FACE_X_M - 0.4), side * PILASTER_FACE_X_M);
            add_cuboid(
                &mut mesh,
                Vec3::new(xa.min(xb), CAPITAL_TOP_Y_M, z - PILASTER_HALF_WIDTH_M),
                Vec3::new(xa.max(xb), SPRING_Y_M, z + PILASTER_HALF_WIDTH_M),
                1,
                DARK_STONE_UV_PER_M,
            );
            let (xa, xb) = (side * (VAULT_RADIUS_M - 0.45), side * VAULT_RADIUS_M);
            add_cuboid(
                &mut mesh,
                Vec3::new(xa.min(xb), NAVE_WALL_TOP_Y_M - 0.2, z - 0.3),
                Vec3::new(xa.max(xb), NAVE_WALL_TOP_Y_M, z + 0.3),
                1,
                DARK_STONE_UV_PER_M,
            );
        }
    }
    let respond_depth_m = 0.4;
    for side in SIDES {
        for (z_wall, z_inner) in [
            (0.0, -respond_depth_m),
            (-LENGTH_M, -LENGTH_M + respond_depth_m),
        ] {
            mesh.begin_object();
            let x = side * ARCADE_X_M;
            add_cuboid(
                &mut mesh,
                Vec3::new(x - 0.5, 0.0, z_wall.min(z_inner)),
                Vec3::new(x + 0.5, SPRING_Y_M, z_wall.max(z_inner)),
                1,
                DARK_STONE_UV_PER_M,
            );
        }
    }
    mesh
}

/// Radius of the rounded edges of arches and ribs, metres.
const FILLET_M: f32 = 0.05;

/// Rectangular arch section between radii `inner` and `outer` and depths
/// `-half_depth..half_depth`, with rounded edges, as runs going counter-clockwise in
/// (radial, depth) so every face's right-hand normal points out of the band. The runs alternate
/// flat face (hard-edged) and rounded edge (smooth), starting with the intrados: intrados, edge,
/// -depth side, edge, extrados, edge, +depth side, edge.
fn arch_section(inner: f32, outer: f32, half_depth: f32, t: &Tessellation) -> Vec<Vec<[f32; 2]>> {
    let f = FILLET_M;
    let k = t.section_pieces;
    let faces = [
        [[inner, half_depth - f], [inner, -half_depth + f]],
        [[inner + f, -half_depth], [outer - f, -half_depth]],
        [[outer, -half_depth + f], [outer, half_depth - f]],
        [[outer - f, half_depth], [inner + f, half_depth]],
    ];
    // Each face is followed by the rounded edge that turns onto the next face.
    let edges = [
        ([inner + f, -half_depth + f], PI),
        ([outer - f, -half_depth + f], 1.5 * PI),
        ([outer - f, half_depth - f], 0.0),
        ([inner + f, half_depth - f], FRAC_PI_2),
    ];
    let mut runs = Vec::with_capacity(8);
    for (face, (center, start)) in faces.iter().zip(edges) {
        runs.push(subdivide_polyline(face, k));
        runs.push(
            (0..=k)
                .map(|i| {
                    let a = start + FRAC_PI_2 * i as f32 / k as f32;
                    [center[0] + f * a.cos(), center[1] + f * a.sin()]
                })
                .collect(),
        );
    }
    runs
}

/// Round arches between neighbouring columns (and from the end walls' responds), both rows.
fn arcade_arches(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("arcade_arches", material::DARK_STONE);
    let section = arch_section(
        ARCADE_RADIUS_M - ARCADE_HALF_WIDTH_M,
        ARCADE_RADIUS_M + ARCADE_HALF_WIDTH_M,
        ARCADE_HALF_DEPTH_M,
        t,
    );
    for side in SIDES {
        for j in 0..BAYS {
            mesh.begin_object();
            add_arc_sweep(
                &mut mesh,
                &ArcSweep {
                    center: Vec3::new(side * ARCADE_X_M, SPRING_Y_M, bay_center_z(j)),
                    span_direction: Vec3::Z,
                    start_angle: 0.0,
                    end_angle: PI,
                    segments: t.arch_segments,
                    runs: &section,
                    uv_per_m: DARK_STONE_UV_PER_M,
                },
            );
        }
    }
    mesh
}

/// Inner faces of the pilasters the aisle arches land on.
const PILASTER_FACE_X_M: f32 = AISLE_WALL_X_M - PILASTER_DEPTH_M;

/// Transverse arches across the aisles, from each column's abacus to the pilaster opposite.
fn aisle_arches(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("aisle_arches", material::DARK_STONE);
    let center_x = 0.5 * (ARCADE_X_M + PILASTER_FACE_X_M);
    let radius = 0.5 * (PILASTER_FACE_X_M - ARCADE_X_M);
    let section = arch_section(radius - 0.25, radius + 0.25, 0.3, t);
    for side in SIDES {
        for k in 1..=COLUMNS_PER_ROW {
            mesh.begin_object();
            add_arc_sweep(
                &mut mesh,
                &ArcSweep {
                    center: Vec3::new(side * center_x, SPRING_Y_M, column_z(k)),
                    span_direction: Vec3::X,
                    start_angle: 0.0,
                    end_angle: PI,
                    segments: t.aisle_arch_segments,
                    runs: &section,
                    uv_per_m: DARK_STONE_UV_PER_M,
                },
            );
        }
    }
    mesh
}

/// The walls carried by the arcades (spandrels up to the vault's springing), both faces of each
/// bay: their bottom edge follows the arches' extrados.
fn nave_walls(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("nave_walls", material::WALL);
    // The bottom edge sinks into the arch by more than the sagitta of the arch's polygonal
    // extrados, so the two tessellations cannot leave a gap between them.
    let sagitta = (ARCADE_RADIUS_M + ARCADE_HALF_WIDTH_M)
        * (1.0 - (FRAC_PI_2 / t.arch_segments as f32).cos());
    let extrados = ARCADE_RADIUS_M + ARCADE_HALF_WIDTH_M - FILLET_M - sagitta - 0.01;
    let uv = |p: Vec3| [-p.z * WALL_UV_PER_M, p.y * WALL_UV_PER_M];
    for side in SIDES {
        for j in 0..BAYS {
            mesh.begin_object();
            let zc = bay_center_z(j);
            let samples: Vec<(f32, f32)> = (0..=t.spandrel_pieces)
                .map(|i| {
                    let dz = -ARCADE_RADIUS_M + BAY_M * i as f32 / t.spandrel_pieces as f32;
                    (
                        zc + dz,
                        SPRING_Y_M + (extrados * extrados - dz * dz).max(0.0).sqrt(),
                    )
                })
                .collect();
            for face in [-1.0, 1.0] {
                // face -1: towards the nave; +1: towards the aisle.
                let x = side * (ARCADE_X_M + face * NAVE_WALL_HALF_THICKNESS_M);
                let bottom: Vec<Vec3> = samples.iter().map(|&(z, y)| Vec3::new(x, y, z)).collect();
                let top: Vec<Vec3> = samples
                    .iter()
                    .map(|&(z, _)| Vec3::new(x, NAVE_WALL_TOP_Y_M, z))
                    .collect();
                add_strip(
                    &mut mesh,
                    &bottom,
                    &top,
                    t.layers,
                    Vec3::X * side * face,
                    uv,
                );
            }
        }
    }
    mesh
}

/// Slender marble shafts on the nave walls, from each capital up to a vault rib.
fn wall_shafts(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("wall_shafts", material::MARBLE);
    let radius = 0.2;
    let height = NAVE_WALL_TOP_Y_M - SPRING_Y_M;
    let run = subdivide_polyline(&[[radius, 0.0], [radius, height]], t.layers);
    for base in column_positions() {
        mesh.begin_object();
        // Half sunk into the wall, so it reads as engaged.
        let x = base.x.signum() * (VAULT_RADIUS_M - 0.1);
        add_lathe(
            &mut mesh,
            &Lathe {
                base_center: Vec3::new(x, SPRING_Y_M, base.z),
                runs: std::slice::from_ref(&run),
                segments: t.wall_shaft_segments,
                u_repeats: repeats_around(radius, MARBLE_UV_PER_M),
                v_per_m: MARBLE_UV_PER_M,
            },
        );
    }
    mesh
}

/// Transverse ribs under the barrel vault above each column pair. Their back lies on the vault,
/// so only the underside, rounded edges and sides are built.
fn vault_ribs(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("vault_ribs", material::DARK_STONE);
    // The sides reach a little behind the polygonal vault so no gap opens along the rib.
    let closed = arch_section(VAULT_RADIUS_M - 0.4, VAULT_RADIUS_M + 0.08, 0.25, t);
    // +depth side, edge, intrados, edge, -depth side: the extrados and its edges stay hidden.
    let section: Vec<Vec<[f32; 2]>> = [6, 7, 0, 1, 2].iter().map(|&i| closed[i].clone()).collect();
    for k in 1..=COLUMNS_PER_ROW {
        mesh.begin_object();
        add_arc_sweep(
            &mut mesh,
            &ArcSweep {
                center: Vec3::new(0.0, NAVE_WALL_TOP_Y_M, column_z(k)),
                span_direction: Vec3::X,
                start_angle: 0.0,
                end_angle: PI,
                segments: t.rib_segments,
                runs: &section,
                uv_per_m: DARK_STONE_UV_PER_M,
            },
        );
    }
    mesh
}

/// The nave's semicircular barrel vault, seen from below.
fn vault(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("vault", material::VAULT);
    let pieces = t.layers * BAYS;
    // One grid per bay (an object each), positions as of one grid over the whole length. i runs
    // along +z and j over the arc from +x over the top to -x, so dP/di x dP/dj points towards
    // the axis: the inside faces the nave.
    for bay in 0..BAYS {
        mesh.begin_object();
        mesh.push_grid(t.layers, t.vault_segments, |i, j| {
            let i = bay * t.layers + i;
            let z = -LENGTH_M + LENGTH_M * i as f32 / pieces as f32;
            let angle = PI * j as f32 / t.vault_segments as f32;
            let (sin, cos) = angle.sin_cos();
            let position = Vec3::new(
                VAULT_RADIUS_M * cos,
                NAVE_WALL_TOP_Y_M + VAULT_RADIUS_M * sin,
                z,
            );
            let normal = Vec3::new(-cos, -sin, 0.0);
            let uv = [-z * VAULT_UV_PER_M, angle * VAULT_RADIUS_M * VAULT_UV_PER_M];
            (position, normal, uv)
        });
    }
    mesh
}

/// Flat ceilings over both aisles, facing down.
fn aisle_ceilings(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("aisle_ceilings", material::VAULT);
    let inner = ARCADE_X_M + NAVE_WALL_HALF_THICKNESS_M;
    for side in SIDES {
        let (x0, x1) = if side > 0.0 {
            (inner, AISLE_WALL_X_M)
        } else {
            (-AISLE_WALL_X_M, -inner)
        };
        // One rectangle (an object) per bay; u along +x, v along +z: u x v = -y.
        for bay in 0..BAYS {
            mesh.begin_object();
            let bay_length_m = LENGTH_M / BAYS as f32;
            add_rect(
                &mut mesh,
                Vec3::new(x0, AISLE_CEILING_Y_M, -LENGTH_M + bay as f32 * bay_length_m),
                Vec3::X * (x1 - x0),
                Vec3::Z * bay_length_m,
                [t.layers, t.layers],
                VAULT_UV_PER_M,
            );
        }
    }
    mesh
}

/// Height of a window's round head above its springing at offset `dz` from its centre line.
fn window_head(dz: f32) -> f32 {
    WINDOW_SPRING_Y_M + (WINDOW_HALF_WIDTH_M.powi(2) - dz * dz).max(0.0).sqrt()
}

/// z samples across a window opening, `pieces + 1` of them, evenly spaced in angle around the
/// round head (from -z to +z) so they meet the head's recess sweep vertex for vertex.
fn window_samples(zc: f32, pieces: u32) -> Vec<f32> {
    (0..=pieces)
        .map(|i| zc - WINDOW_HALF_WIDTH_M * (PI * i as f32 / pieces as f32).cos())
        .collect()
}

/// Appends a wall rectangle in the plane `x`, spanning `z0..z1` (z0 < z1) and `y0..y1`, facing
/// `facing_x` (+1 or -1) along x.
fn add_x_wall(
    mesh: &mut Mesh,
    x: f32,
    [z0, z1]: [f32; 2],
    [y0, y1]: [f32; 2],
    facing_x: f32,
    pieces: [u32; 2],
) {
    let (origin, u) = if facing_x > 0.0 {
        // u along -z, v along +y: u x v = +x.
        (Vec3::new(x, y0, z1), Vec3::NEG_Z * (z1 - z0))
    } else {
        (Vec3::new(x, y0, z0), Vec3::Z * (z1 - z0))
    };
    add_rect(mesh, origin, u, Vec3::Y * (y1 - y0), pieces, WALL_UV_PER_M);
}

/// The aisles' outer walls, pierced by one round-headed window per bay, with the window recesses.
fn aisle_walls(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("aisle_walls", material::WALL);
    let p = t.layers;
    for side in SIDES {
        let x = side * AISLE_WALL_X_M;
        let x_back = side * (AISLE_WALL_X_M + WINDOW_RECESS_M);
        let inward = -side;
        let uv = |q: Vec3| [-q.z * WALL_UV_PER_M, q.y * WALL_UV_PER_M];
        for j in 0..BAYS {
            mesh.begin_object();
            let zc = bay_center_z(j);
            let (z0, z1) = (zc - 0.5 * BAY_M, zc + 0.5 * BAY_M);
            let (w0, w1) = (zc - WINDOW_HALF_WIDTH_M, zc + WINDOW_HALF_WIDTH_M);
            // Wall around the opening: below, left, right, and above the round head.
            add_x_wall(
                &mut mesh,
                x,
                [z0, z1],
                [0.0, WINDOW_SILL_Y_M],
                inward,
                [2 * p, p],
            );
            add_x_wall(
                &mut mesh,
                x,
                [z0, w0],
                [WINDOW_SILL_Y_M, AISLE_CEILING_Y_M],
                inward,
                [p, 2 * p],
            );
            add_x_wall(
                &mut mesh,
                x,
                [w1, z1],
                [WINDOW_SILL_Y_M, AISLE_CEILING_Y_M],
                inward,
                [p, 2 * p],
            );
            let zs = window_samples(zc, t.window_pieces);
            let head: Vec<Vec3> = zs
                .iter()
                .map(|&z| Vec3::new(x, window_head(z - zc), z))
                .collect();
            let top: Vec<Vec3> = zs
                .iter()
                .map(|&z| Vec3::new(x, AISLE_CEILING_Y_M, z))
                .collect();
            add_strip(&mut mesh, &head, &top, t.layers, Vec3::X * inward, uv);
            // Recess: sill facing up, jambs facing the opening's centre, and the round head.
            let (xa, xb) = (x.min(x_back), x.max(x_back));
            add_rect(
                &mut mesh,
                Vec3::new(xa, WINDOW_SILL_Y_M, w1),
                Vec3::X * (xb - xa),
                Vec3::NEG_Z * (w1 - w0),
                [1, p],
                WALL_UV_PER_M,
            );
            let jamb_height = Vec3::Y * (WINDOW_SPRING_Y_M - WINDOW_SILL_Y_M);
            // Jamb at w0 faces +z: u = +x, v = +y. Jamb at w1 faces -z: u = -x, v = +y.
            add_rect(
                &mut mesh,
                Vec3::new(xa, WINDOW_SILL_Y_M, w0),
                Vec3::X * (xb - xa),
                jamb_height,
                [1, p],
                WALL_UV_PER_M,
            );
            add_rect(
                &mut mesh,
                Vec3::new(xb, WINDOW_SILL_Y_M, w1),
                Vec3::NEG_X * (xb - xa),
                jamb_height,
                [1, p],
                WALL_UV_PER_M,
            );
            // The depth axis of a sweep spanning +z is +z x y = -x, so with the centre at x = 0
            // the depth coordinate is w = -x. The run goes from high to low w so its right-hand
            // normal points at the arc centre (into the opening).
            let depth = [-xa, -xb];
            add_arc_sweep(
                &mut mesh,
                &ArcSweep {
                    center: Vec3::new(0.0, WINDOW_SPRING_Y_M, zc),
                    span_direction: Vec3::Z,
                    start_angle: 0.0,
                    end_angle: PI,
                    segments: t.window_pieces,
                    runs: &[vec![
                        [WINDOW_HALF_WIDTH_M, depth[0]],
                        [WINDOW_HALF_WIDTH_M, depth[1]],
                    ]],
                    uv_per_m: WALL_UV_PER_M,
                },
            );
        }
    }
    mesh
}

/// Flat pilasters on the aisle walls opposite each column, carrying the aisle arches.
fn pilasters() -> Mesh {
    let mut mesh = Mesh::new("pilasters", material::WALL);
    for side in SIDES {
        for k in 1..=COLUMNS_PER_ROW {
            mesh.begin_object();
            let z = column_z(k);
            let (xa, xb) = (side * PILASTER_FACE_X_M, side * AISLE_WALL_X_M);
            add_cuboid(
                &mut mesh,
                Vec3::new(xa.min(xb), 0.0, z - PILASTER_HALF_WIDTH_M),
                Vec3::new(xa.max(xb), AISLE_CEILING_Y_M, z + PILASTER_HALF_WIDTH_M),
                1,
                WALL_UV_PER_M,
            );
        }
    }
    mesh
}

/// Height of the hall's ceiling at lateral position `x`: the vault over the nave, the nave walls'
/// top above the arcades, the flat ceiling over the aisles.
fn ceiling_height(x: f32) -> f32 {
    let ax = x.abs();
    if ax <= VAULT_RADIUS_M {
        NAVE_WALL_TOP_Y_M + (VAULT_RADIUS_M * VAULT_RADIUS_M - ax * ax).max(0.0).sqrt()
    } else if ax <= ARCADE_X_M + NAVE_WALL_HALF_THICKNESS_M {
        NAVE_WALL_TOP_Y_M
    } else {
        AISLE_CEILING_Y_M
    }
}

/// The entrance and far walls, closing the whole cross-section up to the ceiling profile.
fn end_walls(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("end_walls", material::WALL);
    // Sample x evenly, plus the profile's corners so the outline is exact.
    let mut xs: Vec<f32> = (0..=t.end_wall_pieces)
        .map(|i| -AISLE_WALL_X_M + 2.0 * AISLE_WALL_X_M * i as f32 / t.end_wall_pieces as f32)
        .collect();
    let inner = ARCADE_X_M + NAVE_WALL_HALF_THICKNESS_M;
    xs.extend([-inner, -VAULT_RADIUS_M, VAULT_RADIUS_M, inner]);
    xs.sort_by(f32::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
    for (z, facing) in [(0.0, Vec3::NEG_Z), (-LENGTH_M, Vec3::Z)] {
        mesh.begin_object();
        // At a profile step, two samples share x: one below and one above the step.
        let mut bottom = Vec::new();
        let mut top = Vec::new();
        for &x in &xs {
            let heights = [ceiling_height(x - 1e-4), ceiling_height(x + 1e-4)];
            for h in heights {
                if top
                    .last()
                    .is_some_and(|p: &Vec3| (p.x - x).abs() < 1e-6 && (p.y - h).abs() < 1e-6)
                {
                    continue;
                }
                bottom.push(Vec3::new(x, 0.0, z));
                top.push(Vec3::new(x, h, z));
            }
        }
        let uv = move |p: Vec3| [p.x * facing.z * WALL_UV_PER_M, p.y * WALL_UV_PER_M];
        add_strip(&mut mesh, &bottom, &top, t.layers, facing, uv);
    }
    mesh
}

/// The moulded ring framing the rose window, standing out of the far wall.
fn rose_moulding(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("rose_moulding", material::DARK_STONE);
    let ring = arch_section(ROSE_RADIUS_M, ROSE_RADIUS_M + 0.3, 0.15, t);
    add_arc_sweep(
        &mut mesh,
        &ArcSweep {
            center: Vec3::new(0.0, ROSE_CENTER_Y_M, -LENGTH_M + 0.1),
            span_direction: Vec3::X,
            start_angle: 0.0,
            end_angle: 2.0 * PI,
            segments: t.rose_segments,
            runs: &ring,
            uv_per_m: WALL_UV_PER_M,
        },
    );
    mesh
}

/// The glass of the aisle windows (at the back of their recesses) and of the rose window.
fn windows(t: &Tessellation) -> Mesh {
    let mut mesh = Mesh::new("windows", material::GLASS);
    for side in SIDES {
        let x = side * (AISLE_WALL_X_M + WINDOW_RECESS_M);
        let uv = |p: Vec3| [-p.z * GLASS_UV_PER_M, p.y * GLASS_UV_PER_M];
        for j in 0..BAYS {
            mesh.begin_object();
            let zc = bay_center_z(j);
            let zs = window_samples(zc, t.window_pieces);
            let sill: Vec<Vec3> = zs
                .iter()
                .map(|&z| Vec3::new(x, WINDOW_SILL_Y_M, z))
                .collect();
            let head: Vec<Vec3> = zs
                .iter()
                .map(|&z| Vec3::new(x, window_head(z - zc), z))
                .collect();
            add_strip(&mut mesh, &sill, &head, t.layers, Vec3::X * -side, uv);
        }
    }
    // Rose: a fan of triangles facing into the hall, just in front of the far wall.
    let center = Vec3::new(0.0, ROSE_CENTER_Y_M, -LENGTH_M + 0.05);
    let uv = |p: Vec3| [p.x * GLASS_UV_PER_M, p.y * GLASS_UV_PER_M];
    let hub = mesh.push_vertex(center, Vec3::Z, uv(center));
    let rim: Vec<u32> = (0..t.rose_segments)
        .map(|i| {
            let a = 2.0 * PI * i as f32 / t.rose_segments as f32;
            let p = center + (ROSE_RADIUS_M + 0.05) * Vec3::new(a.cos(), a.sin(), 0.0);
            mesh.push_vertex(p, Vec3::Z, uv(p))
        })
        .collect();
    for i in 0..rim.len() {
        mesh.push_triangle_facing(hub, rim[i], rim[(i + 1) % rim.len()], Vec3::Z);
    }
    mesh
}

fn materials() -> Vec<Material> {
    let mut list = vec![
        Material::textured("floor_marble", material::FLOOR),
        Material::textured("wall_sandstone", material::WALL),
        Material::textured("column_marble", material::MARBLE),
        Material::textured("dark_stone", material::DARK_STONE),
        Material::textured("vault_limestone", material::VAULT),
        Material::textured("leaded_glass", material::GLASS),
    ];
    list[material::GLASS].unlit = true;
    list
}

fn textures() -> Vec<Texture> {
    vec![
        checkered_marble("floor_checkered_marble", 512),
        ashlar(
            "wall_sandstone_ashlar",
            512,
            &Ashlar {
                courses: 4,
                blocks_per_course: 2,
                mortar: 0.004,
                stone: [0.78, 0.68, 0.52],
                mortar_color: [0.55, 0.52, 0.47],
                block_variation: 0.12,
                seed: 11,
            },
        ),
        marble(
            "column_marble",
            256,
            &Marble {
                ground: [0.90, 0.86, 0.78],
                vein: [0.55, 0.42, 0.35],
                bands: [1.0, 3.0],
                turbulence: 1.3,
                seed: 23,
            },
        ),
        ashlar(
            "dark_stone_voussoirs",
            256,
            &Ashlar {
                courses: 2,
                blocks_per_course: 4,
                mortar: 0.006,
                stone: [0.42, 0.38, 0.34],
                mortar_color: [0.25, 0.23, 0.21],
                block_variation: 0.15,
                seed: 37,
            },
        ),
        ashlar(
            "vault_limestone",
            256,
            &Ashlar {
                courses: 5,
                blocks_per_course: 2,
                mortar: 0.005,
                stone: [0.86, 0.84, 0.78],
                mortar_color: [0.66, 0.64, 0.60],
                block_variation: 0.06,
                seed: 53,
            },
        ),
        leaded_glass("leaded_glass", 256),
    ]
}

/// The named views. `paper` matches the paper's figures 10-14 (eye height 1.65 m looking down
/// the nave); `overview` is a second, raised diagonal view like figure 15.
fn views() -> Vec<NamedView> {
    let view = |name: &str, eye: [f32; 3], target: [f32; 3]| NamedView {
        name: name.to_owned(),
        eye: Vec3::from_array(eye),
        target: Vec3::from_array(target),
        fov_y_deg: 60.0,
        ortho_half_height_m: None,
    };
    vec![
        view("paper", [0.0, 1.65, -2.0], [0.0, 1.0, -40.0]),
        view("overview", [7.2, 5.5, -1.2], [-4.0, 1.5, -24.0]),
        view("aisle", [6.2, 1.65, -1.0], [6.2, 1.3, -40.0]),
        view("low", [0.0, 0.5, -2.0], [0.0, 0.9, -40.0]),
        view("back", [0.0, 1.65, -53.0], [0.0, 1.2, -15.0]),
    ]
}
