//! Scale of the glTF importer: a generated binary glTF of distinct spheres loads with every
//! triangle, within a time budget; the million-triangle run is `--ignored` (see the README for
//! its measured load time and memory, and `examples/gltf_million.rs`).

#[path = "support/sphere_field.rs"]
mod sphere_field;

use glossy_scene::floor::{prepare, FloorOptions};
use glossy_scene::gltf::{load, GltfOptions};
use std::time::Instant;

fn load_field(count: u32, segments: u32, rings: u32, budget_s: f64) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("gltf_scale_{count}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("spheres.glb");
    let triangles = sphere_field::write_sphere_field(&path, count, segments, rings).unwrap();
    let start = Instant::now();
    let mut loaded = load(&path, &GltfOptions::default()).unwrap();
    let load_s = start.elapsed().as_secs_f64();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    assert_eq!(loaded.scene.triangle_count() as u64, triangles);
    prepare(&mut loaded.scene, &FloorOptions::default());
    loaded.scene.validate().unwrap();
    let reflector = loaded.scene.reflectors[0];
    // The spheres rest on y = 0 (up to the tessellation's lowest ring).
    assert!(reflector.plane.offset.abs() < 1e-3, "{reflector:?}");
    println!("{triangles} triangles loaded in {load_s:.2} s");
    assert!(
        load_s < budget_s,
        "{triangles} triangles took {load_s:.2} s, budget {budget_s} s"
    );
}

#[test]
fn a_hundred_thousand_triangles_load() {
    // 16 spheres of 100 x 32 quads: 102,400 triangles.
    load_field(16, 100, 32, 10.0);
}

#[test]
#[ignore = "writes a 30 MB file and takes seconds; run with --ignored"]
fn a_million_triangles_load() {
    // 100 spheres of 100 x 50 quads: 1,000,000 triangles.
    load_field(100, 100, 50, 60.0);
}
