//! Loads a glTF file as `glossy render --scene` does (importer, floor, limits) and prints what
//! it found and how long it took; with `--write-spheres N` first writes the scale test's field
//! of N spheres (10,000 triangles each) to the path. For measuring load time and memory:
//!
//!   cargo run --release -p glossy-scene --example gltf_load -- --write-spheres 100 /tmp/1m.glb
//!   /usr/bin/time -v target/release/examples/gltf_load /tmp/1m.glb

#[path = "../tests/support/sphere_field.rs"]
mod sphere_field;

use glossy_scene::floor::{prepare, FloorOptions};
use glossy_scene::gltf::{load, GltfOptions};
use std::time::Instant;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (spheres, path) = match args.as_slice() {
        [flag, n, path] if flag == "--write-spheres" => (n.parse::<u32>().ok(), path),
        [path] => (None, path),
        _ => {
            eprintln!("usage: gltf_load [--write-spheres N] FILE.gltf|FILE.glb");
            return std::process::ExitCode::FAILURE;
        }
    };
    let path = std::path::Path::new(path);
    if let Some(n) = spheres {
        match sphere_field::write_sphere_field(path, n, 100, 50) {
            Ok(triangles) => println!("wrote {} ({triangles} triangles)", path.display()),
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", path.display());
                return std::process::ExitCode::FAILURE;
            }
        }
    }
    let start = Instant::now();
    let mut loaded = match load(path, &GltfOptions::default()) {
        Ok(loaded) => loaded,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let load_s = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let notes = prepare(&mut loaded.scene, &FloorOptions::default());
    let floor_s = start.elapsed().as_secs_f64();
    for warning in &loaded.warnings {
        eprintln!("warning: {warning}");
    }
    for note in notes {
        eprintln!("note: {note}");
    }
    let scene = &loaded.scene;
    println!(
        "{}: {} triangles, {} meshes, {} textures, {} views; load {load_s:.3} s, floor {floor_s:.3} s, {:.1} MB of GPU data",
        path.display(),
        scene.triangle_count(),
        scene.meshes.len(),
        scene.textures.len(),
        scene.views.len(),
        glossy_scene::gpu_bytes(scene) as f64 / 1e6
    );
    std::process::ExitCode::SUCCESS
}
