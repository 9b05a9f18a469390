//! The README's pictures cannot go stale: `glossy figures --readme` renders each one from
//! today's defaults, at the size it is committed at, and each must be within a mean FLIP of
//! [`STALE_FLIP`] of the committed picture. A default that changes the look (the GGX roughness,
//! the glTF environment, ...) fails here until `scripts/figures` regenerates them. Every
//! `docs/images` picture the README shows is either rendered here or one of [`SCRIPT_ONLY`].
//! The pictures that read `../shared` are skipped with a message where it is absent.

mod common;
#[allow(dead_code)]
#[path = "../../reflect/tests/support/golden.rs"]
mod golden;

use common::{errors, glossy, temp_dir};
use golden::{failure_dir, flip_map};
use std::path::{Path, PathBuf};

/// Largest mean FLIP between a render and the committed picture. docs/figures.md has the
/// measurements behind it (lavapipe): a rerun is byte-identical (0.0000), while the smallest
/// default change measured, the GGX roughness 0.05 to 0.06, gives 0.0100 on the cathedral
/// (0.04: 0.0105; the glTF environment's intensity 1 to 0.9: 0.127 on the Duck). Renders at
/// another size cannot be compared: 320x256 against the committed 640x512 reduced gives 0.036
/// to 0.079 from the textures' aliasing alone, as much as a roughness change (0.066).
const STALE_FLIP: f32 = 0.005;

/// README pictures made by `scripts/figures` outside this check (the Bevy example needs its
/// own toolchain, the viewer an X server, the web page Chromium).
const SCRIPT_ONLY: [&str; 3] = ["bevy-floor.png", "viewer.png", "web.png"];

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn pngs(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            pngs(&path, found);
        } else if path.extension().is_some_and(|e| e == "png") {
            found.push(path);
        }
    }
}

/// The README's `docs/images/...png` links, relative to docs/images.
fn readme_pictures() -> Vec<String> {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let mut found: Vec<String> = readme
        .split("](docs/images/")
        .skip(1)
        .filter_map(|rest| rest.split_once(')'))
        .map(|(file, _)| file.to_owned())
        .filter(|file| file.ends_with(".png"))
        .collect();
    found.sort();
    found.dedup();
    found
}

#[test]
fn readme_pictures_match_the_defaults() {
    let out = temp_dir("readme-pictures");
    let shared = repo().join("../shared");
    let output = glossy(&[
        "figures",
        "--readme",
        "--out-dir",
        out.to_str().unwrap(),
        "--shared",
        shared.to_str().unwrap(),
    ]);
    let stderr = errors(&output);
    assert!(
        output.status.success(),
        "glossy figures --readme: {stderr:#?}"
    );
    let skipped: Vec<&String> = stderr.iter().filter(|l| l.contains(" skipped: ")).collect();
    for line in &skipped {
        eprintln!("readme pictures: {line} (../shared is absent)");
    }

    let mut rendered = Vec::new();
    pngs(&out, &mut rendered);
    rendered.sort();
    assert!(
        rendered.len() >= 8,
        "too few pictures rendered: {rendered:?}"
    );
    let images = repo().join("docs/images");
    let mut stale = Vec::new();
    let mut names = Vec::new();
    for path in &rendered {
        let name = path
            .strip_prefix(&out)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let committed = image::open(images.join(&name))
            .unwrap_or_else(|e| panic!("docs/images/{name}: {e} (run scripts/figures)"))
            .to_rgba8();
        let actual = image::open(path).unwrap().to_rgba8();
        assert_eq!(
            committed.dimensions(),
            actual.dimensions(),
            "docs/images/{name}: size changed (run scripts/figures)"
        );
        let (mean, map) = flip_map(&committed, &actual);
        eprintln!("readme pictures: {name}: mean FLIP {mean:.4} (limit {STALE_FLIP})");
        if mean > STALE_FLIP {
            let stem = format!("readme-{}", name.replace('/', "-").trim_end_matches(".png"));
            let dir = failure_dir();
            actual.save(dir.join(format!("{stem}-actual.png"))).unwrap();
            save_map(&map, &dir.join(format!("{stem}-flip.png")));
            stale.push(format!("{name}: {mean:.4}"));
        }
        names.push(name);
    }
    assert!(
        stale.is_empty(),
        "README pictures no longer match the defaults (mean FLIP above {STALE_FLIP}): {stale:?}; \
         regenerate them with scripts/figures (renders in target/golden-failures/)"
    );

    // Every picture the README shows is made by the command (or skipped for ../shared) or by
    // scripts/figures.
    for picture in readme_pictures() {
        let covered = names.contains(&picture)
            || SCRIPT_ONLY.contains(&picture.as_str())
            || skipped
                .iter()
                .any(|l| l.contains(&format!("{picture} skipped")));
        assert!(
            covered,
            "README shows docs/images/{picture}, which no command regenerates"
        );
    }
}

fn save_map(map: &nv_flip::FlipImageFloat, path: &Path) {
    let colored = map.apply_color_lut(&nv_flip::magma_lut());
    let rgb = image::RgbImage::from_raw(map.width(), map.height(), colored.to_vec()).unwrap();
    rgb.save(path).unwrap();
}

#[test]
fn readme_refuses_scene_flags() {
    let out = temp_dir("readme-refuses");
    let output = glossy(&[
        "figures",
        "--readme",
        "--out-dir",
        out.to_str().unwrap(),
        "--roughness",
        "0.2",
    ]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = errors(&output);
    assert!(
        stderr.iter().any(|l| l.starts_with("error: --readme")),
        "{stderr:#?}"
    );
    let mut left = Vec::new();
    pngs(&out, &mut left);
    assert!(left.is_empty(), "wrote {left:?}");
}
