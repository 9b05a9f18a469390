//! Fuzz target: arbitrary bytes through the glTF/GLB importer, then, for what loads, the
//! reflector placement, the unit normalisation and the adapter-limit fitting that every
//! command runs next. Any panic, hang or runaway allocation is a bug (the importer's contract
//! is an error, never a panic). What it finds becomes a regression test in
//! crates/scene/tests/gltf_fuzz_regressions.rs (no crash found so far; docs/fuzzing.md).

#![no_main]

use glossy_scene::floor::{normalize_units, prepare, FloorOptions};
use glossy_scene::gltf::{load_bytes, GltfOptions};
use glossy_scene::{fit_to_limits, SceneLimits};
use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// An empty folder for relative URIs to resolve in: inputs name files, and containment keeps
/// them inside this folder, where none exist.
fn base_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("glossy-fuzz-empty-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    // Limits well below the defaults, so a mutated count is refused instead of allocating
    // gigabytes (libFuzzer's -rss_limit_mb would report that as a crash).
    let options = GltfOptions {
        limits: SceneLimits {
            max_triangles: 200_000,
            max_file_bytes: 16 << 20,
            max_total_bytes: 128 << 20,
            max_texture_side: 1024,
            ..SceneLimits::default()
        },
        ..GltfOptions::default()
    };
    // The file name decides whether non-GLB bytes are JSON (.gltf) or a broken .glb.
    for name in ["fuzz.gltf", "fuzz.glb"] {
        if let Ok(mut loaded) = load_bytes(data, Path::new(name), base_dir(), &options) {
            let _ = normalize_units(&mut loaded.scene);
            let _ = prepare(&mut loaded.scene, &FloorOptions::default());
            let _ = fit_to_limits(&mut loaded.scene, &options.limits);
            let _ = loaded.scene.validate();
            let _ = loaded.scene.floor_pbr();
        }
    }
});
