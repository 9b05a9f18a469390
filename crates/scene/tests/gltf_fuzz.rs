//! A bounded, deterministic mutation fuzzer for the glTF importer: the shared sample and test
//! files (skipped with a message where `../shared/assets/gltf` is absent) with bytes flipped,
//! cut, duplicated and overwritten with extreme values, loaded through the whole pipeline
//! (GLB container, JSON, buffers, accessors, images, hierarchy, floor placement). It asserts
//! that nothing panics; the inputs that fail must fail with a message naming the file. It runs
//! for [`BUDGET`] or [`MAX_CASES`] cases, whichever ends first, and prints how many it ran.

use glossy_scene::floor::{prepare, FloorOptions};
use glossy_scene::gltf::{load_bytes, GltfOptions};
use glossy_scene::SceneLimits;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const BUDGET: Duration = Duration::from_secs(20);
const MAX_CASES: u64 = 300_000;

/// xorshift64*: tiny, seedable, the same sequence on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values that tend to break length and index arithmetic.
const NASTY: [&[u8]; 10] = [
    b"0",
    b"-1",
    b"4294967295",
    b"1e39",
    b"NaN",
    b"null",
    b"[]",
    b"{}",
    b"\"x\"",
    b"99999999",
];

fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut bytes = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        if bytes.is_empty() {
            bytes.push(rng.next() as u8);
            continue;
        }
        let at = rng.below(bytes.len());
        match rng.below(7) {
            0 => bytes[at] ^= 1 << rng.below(8),
            1 => bytes[at] = rng.next() as u8,
            2 => bytes.truncate(at),
            3 => {
                let len = rng.below(64).min(bytes.len() - at);
                let chunk = bytes[at..at + len].to_vec();
                let to = rng.below(bytes.len());
                bytes.splice(to..to, chunk);
            }
            4 => {
                // Overwrite a 4-byte word (lengths, counts and offsets in GLB and buffers).
                let word = [0u32, 1, 0xffff_ffff, 0x7fff_ffff, 0x8000_0000][rng.below(5)];
                for (i, b) in word.to_le_bytes().iter().enumerate() {
                    if let Some(slot) = bytes.get_mut(at + i) {
                        *slot = *b;
                    }
                }
            }
            5 => {
                // Replace a JSON number with a nasty value.
                if let Some(start) = (at..bytes.len()).find(|&i| bytes[i].is_ascii_digit()) {
                    let end = (start..bytes.len())
                        .find(|&i| !bytes[i].is_ascii_digit())
                        .unwrap_or(bytes.len());
                    bytes.splice(start..end, NASTY[rng.below(NASTY.len())].iter().copied());
                }
            }
            _ => {
                let end = (at + 1 + rng.below(16)).min(bytes.len());
                bytes.drain(at..end);
            }
        }
    }
    bytes
}

fn corpus(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "gltf" || e == "glb") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

#[test]
fn mutated_files_never_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/gltf");
    if !root.is_dir() {
        println!("skipped: {} is absent", root.display());
        return;
    }
    let files: Vec<(PathBuf, Vec<u8>)> = corpus(&root)
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        // Large files would spend the budget on a few cases.
        .filter(|(_, b)| b.len() <= 512 * 1024)
        .collect();
    assert!(files.len() > 20, "only {} files to mutate", files.len());
    // Small limits: a mutated count must be refused, not allocated.
    let options = GltfOptions {
        scene: None,
        limits: SceneLimits {
            max_triangles: 1_000_000,
            max_file_bytes: 64 << 20,
            max_total_bytes: 256 << 20,
            ..SceneLimits::default()
        },
        allow_outside_uris: false,
    };
    // Mutation panics would print a backtrace each; the test reports them instead.
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let start = Instant::now();
    let (mut cases, mut loaded, mut failed) = (0u64, 0u64, 0u64);
    let mut panics = Vec::new();
    while cases < MAX_CASES && start.elapsed() < BUDGET {
        let (path, original) = &files[rng.below(files.len())];
        let seed = rng.0;
        let bytes = mutate(&mut rng, original);
        let base = path.parent().unwrap_or(Path::new("."));
        let result = std::panic::catch_unwind(|| {
            load_bytes(&bytes, path, base, &options).map(|mut l| {
                prepare(&mut l.scene, &FloorOptions::default());
                l.scene.validate().map_err(|e| e.to_string())
            })
        });
        cases += 1;
        match result {
            Ok(Ok(Ok(()))) => loaded += 1,
            Ok(Ok(Err(invalid))) => panics.push(format!(
                "{} (seed {seed:#x}): loaded an invalid scene: {invalid}",
                path.display()
            )),
            Ok(Err(error)) => {
                failed += 1;
                let name = path.file_name().unwrap().to_string_lossy();
                let line = error.to_string();
                if !line.contains(name.as_ref()) || line.contains('\n') {
                    panics.push(format!(
                        "{} (seed {seed:#x}): error does not name the file on one line: {line:?}",
                        path.display()
                    ));
                }
            }
            Err(_) => panics.push(format!("{} (seed {seed:#x}): panicked", path.display())),
        }
    }
    let _ = std::panic::take_hook();
    println!(
        "{cases} mutated inputs in {:.1} s: {loaded} loaded, {failed} rejected, {} problems",
        start.elapsed().as_secs_f64(),
        panics.len()
    );
    assert!(cases >= 100, "only {cases} cases ran");
    assert!(
        panics.is_empty(),
        "{}",
        panics[..panics.len().min(20)].join("\n")
    );
}
