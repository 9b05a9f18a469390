//! The glTF importer over every file in `../shared/assets/gltf` (skipped with a message where
//! that folder is absent): the sample objects and scenes load, every file of `invalid/` either
//! loads or fails with one line naming the file, within 10 s and without a panic; files the
//! glTF-Validator reports 0 errors for load; the assimp files do what the folder's README says.

use glossy_scene::floor::{prepare, FloorOptions};
use glossy_scene::gltf::{load, GltfError, GltfOptions, Loaded};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const PER_FILE_LIMIT: Duration = Duration::from_secs(10);

fn shared() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/gltf");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: {} is absent", dir.display());
        None
    }
}

fn gltf_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
            {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// What happened to one file.
enum Outcome {
    Loaded(Box<Loaded>),
    Failed(GltfError),
}

/// Loads `path` on a thread, turning a panic or a run past [`PER_FILE_LIMIT`] into `Err`.
fn load_guarded(path: &Path) -> Result<(Outcome, Duration), String> {
    let (send, receive) = mpsc::channel();
    let owned = path.to_path_buf();
    std::thread::spawn(move || {
        let start = Instant::now();
        let result = std::panic::catch_unwind(|| load(&owned, &GltfOptions::default()));
        let _ = send.send((result, start.elapsed()));
    });
    match receive.recv_timeout(PER_FILE_LIMIT) {
        Ok((Ok(Ok(mut loaded)), elapsed)) => {
            // The reflector and default view are part of loading a file for rendering.
            let _notes = prepare(&mut loaded.scene, &FloorOptions::default());
            loaded
                .scene
                .validate()
                .map_err(|e| format!("{}: invalid after placing the floor: {e}", path.display()))?;
            Ok((Outcome::Loaded(Box::new(loaded)), elapsed))
        }
        Ok((Ok(Err(error)), elapsed)) => Ok((Outcome::Failed(error), elapsed)),
        Ok((Err(_), _)) => Err(format!("{}: the loader panicked", path.display())),
        Err(_) => Err(format!(
            "{}: still loading after {PER_FILE_LIMIT:?}",
            path.display()
        )),
    }
}

/// Checks an error is one line naming the file.
fn check_error_line(path: &Path, error: &GltfError, problems: &mut Vec<String>) {
    let line = error.to_string();
    let name = path.file_name().unwrap().to_string_lossy();
    if line.contains('\n') || !line.contains(name.as_ref()) {
        problems.push(format!(
            "{}: error is not one line naming the file: {line:?}",
            path.display()
        ));
    }
}

fn validator_errors(path: &Path) -> Option<u64> {
    let report = PathBuf::from(format!("{}.report.json", path.display()));
    let text = std::fs::read_to_string(report).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    json["issues"]["numErrors"].as_u64()
}

#[test]
fn sample_objects_and_scenes_load_with_triangles_and_a_floor() {
    let Some(dir) = shared() else { return };
    let mut problems = Vec::new();
    let mut count = 0;
    for sub in ["objects", "scenes"] {
        for path in gltf_files(&dir.join(sub)) {
            count += 1;
            match load_guarded(&path) {
                Ok((Outcome::Loaded(loaded), elapsed)) => {
                    let scene = &loaded.scene;
                    println!(
                        "{}: {} triangles, {} textures, {} views, {:?}, warnings {:?}",
                        path.display(),
                        scene.triangle_count(),
                        scene.textures.len(),
                        scene.views.len(),
                        elapsed,
                        loaded.warnings
                    );
                    if scene.triangle_count() <= scene.reflector_triangle_count() {
                        problems.push(format!(
                            "{}: no triangles besides the floor",
                            path.display()
                        ));
                    }
                    if scene.reflectors.is_empty() || scene.view("default").is_err() {
                        problems.push(format!("{}: no reflector or default view", path.display()));
                    }
                }
                Ok((Outcome::Failed(error), _)) => {
                    problems.push(format!("{}: failed: {error}", path.display()))
                }
                Err(problem) => problems.push(problem),
            }
        }
    }
    assert!(count >= 10, "only {count} sample files found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn validator_files_never_panic_and_valid_ones_load() {
    let Some(dir) = shared() else { return };
    let files = gltf_files(&dir.join("invalid/glTF-Validator"));
    let mut problems = Vec::new();
    let (mut valid_loaded, mut valid, mut invalid_rejected, mut invalid_loaded) = (0, 0, 0, 0);
    for path in &files {
        let errors = validator_errors(path);
        match load_guarded(path) {
            Ok((outcome, _)) => match (errors, outcome) {
                (Some(0), Outcome::Loaded(_)) => {
                    valid += 1;
                    valid_loaded += 1;
                }
                (Some(0), Outcome::Failed(error)) => {
                    valid += 1;
                    problems.push(format!(
                        "{}: valid (0 validator errors) but failed: {error}",
                        path.display()
                    ));
                }
                (_, Outcome::Failed(error)) => {
                    invalid_rejected += 1;
                    println!("rejected {}: {error}", path.display());
                    check_error_line(path, &error, &mut problems);
                }
                (_, Outcome::Loaded(loaded)) => {
                    invalid_loaded += 1;
                    println!(
                        "loaded (validator errors {errors:?}) {}: {} triangles, warnings {:?}",
                        path.display(),
                        loaded.scene.triangle_count(),
                        loaded.warnings
                    );
                }
            },
            Err(problem) => problems.push(problem),
        }
    }
    println!(
        "glTF-Validator: {} files; valid controls loaded {valid_loaded}/{valid}; files with errors rejected {invalid_rejected}, loaded safely {invalid_loaded}",
        files.len()
    );
    assert!(
        files.len() >= 50,
        "only {} validator files found",
        files.len()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// What an assimp test file must do (see the shared folder's README).
enum Expect {
    /// Fail with an error whose message contains this text.
    Fail(&'static str),
    /// Load, with a warning containing this text.
    LoadWarning(&'static str),
}

#[test]
fn assimp_files_do_what_the_readme_says() {
    let Some(dir) = shared() else { return };
    let dir = dir.join("invalid/assimp");
    let cases: &[(&str, Expect)] = &[
        (
            "MissingBin/BoxTextured.gltf",
            Expect::Fail("BoxTextured0.bin"),
        ),
        (
            "IndexOutOfRange/AllIndicesOutOfRange.gltf",
            Expect::Fail("past its"),
        ),
        (
            "IndexOutOfRange/IndexOutOfRange.gltf",
            Expect::LoadWarning("dropped 1 of"),
        ),
        (
            "IncorrectVertexArrays/Cube.gltf",
            Expect::LoadWarning("not triangles; skipped"),
        ),
        (
            "wrongTypes/badArray.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "wrongTypes/badExtension.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "wrongTypes/badNumber.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "wrongTypes/badObject.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "wrongTypes/badString.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "wrongTypes/badUint.gltf",
            Expect::Fail("invalid glTF JSON at `"),
        ),
        (
            "SchemaFailures/sceneWrongType.gltf",
            Expect::Fail("invalid glTF JSON at `scene`"),
        ),
        ("RecursiveNodes/RecursiveNodes.gltf", Expect::Fail("cycle")),
        ("TestNoRootNode/NoScene.gltf", Expect::Fail("scene 0")),
        (
            "TestNoRootNode/SceneWithoutNodes.gltf",
            Expect::LoadWarning("empty"),
        ),
        (
            "BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb",
            Expect::LoadWarning("non-finite"),
        ),
        (
            "BoxBadNormals-glTF-Binary/BoxBadNormals.glb",
            Expect::LoadWarning("normals"),
        ),
    ];
    let mut problems = Vec::new();
    for (file, expect) in cases {
        let path = dir.join(file);
        match (load_guarded(&path), expect) {
            (Ok((Outcome::Failed(error), _)), Expect::Fail(text)) => {
                println!("{file}: error: {error}");
                check_error_line(&path, &error, &mut problems);
                if !error.to_string().contains(text) {
                    problems.push(format!("{file}: error {error:?} does not mention {text:?}"));
                }
            }
            (Ok((Outcome::Loaded(loaded), _)), Expect::LoadWarning(text)) => {
                println!(
                    "{file}: loaded {} triangles, warnings {:?}",
                    loaded.scene.triangle_count(),
                    loaded.warnings
                );
                if !loaded.warnings.iter().any(|w| w.contains(text)) {
                    problems.push(format!(
                        "{file}: no warning mentions {text:?}: {:?}",
                        loaded.warnings
                    ));
                }
            }
            (Ok((Outcome::Failed(error), _)), Expect::LoadWarning(_)) => {
                problems.push(format!("{file}: should load but failed: {error}"))
            }
            (Ok((Outcome::Loaded(_), _)), Expect::Fail(_)) => {
                problems.push(format!("{file}: should fail but loaded"))
            }
            (Err(problem), _) => problems.push(problem),
        }
    }
    // Every glTF file of the folder has an expectation.
    for path in gltf_files(&dir) {
        let relative = path
            .strip_prefix(&dir)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if !cases.iter().any(|(file, _)| *file == relative) {
            problems.push(format!("{relative}: no expectation in this test"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
