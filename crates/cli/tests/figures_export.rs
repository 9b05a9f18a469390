//! `glossy figures`, `glossy paper-figures` and `glossy export` run as a user would: the files they
//! promise exist and decode, bad inputs give one `error:` line and a non-zero exit, and nothing
//! half-written is left behind.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn glossy(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glossy"))
        .args(args)
        .env(
            "XDG_RUNTIME_DIR",
            std::env::var("XDG_RUNTIME_DIR").unwrap_or_else(|_| "/tmp".into()),
        )
        .output()
        .expect("the glossy binary runs")
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("glossy-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn assert_one_error_line(out: &Output) {
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
}

#[test]
fn figures_writes_every_chart_and_its_data() {
    let dir = fresh_dir("figures");
    let out = glossy(&[
        "figures",
        "--out-dir",
        dir.to_str().unwrap(),
        "--planes",
        "16",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stems = [
        "fig5-blur-radius",
        "fig6-fresnel",
        "fig7-planes",
        "fit-error",
    ];
    let mut expected: Vec<String> = stems
        .iter()
        .flat_map(|s| [format!("{s}.csv"), format!("{s}.png")])
        .collect();
    expected.sort();
    assert_eq!(names(&dir), expected);
    for s in stems {
        let img = image::open(dir.join(format!("{s}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (960, 640));
        let csv = std::fs::read_to_string(dir.join(format!("{s}.csv"))).unwrap();
        assert!(
            csv.starts_with("series,"),
            "{s}: {}",
            &csv[..40.min(csv.len())]
        );
        assert!(csv.lines().count() > 10);
    }
    // Figure 5 at d = 20 m for h = 2.5 m: tan(5 deg) 2.5 / 4.15 ... 2 % above the asymptote.
    let fig5 = std::fs::read_to_string(dir.join("fig5-blur-radius.csv")).unwrap();
    let last: Vec<&str> = fig5
        .lines()
        .rfind(|l| l.starts_with("h = 2.5 m,20,"))
        .unwrap()
        .split(',')
        .collect();
    let r: f64 = last[2].parse().unwrap();
    let limit = 5f64.to_radians().tan() * 2.5 / 4.15;
    assert!(r > limit && r < 1.05 * limit, "r/d {r}, limit {limit}");
    // The diagram has the requested number of planes.
    let fig7 = std::fs::read_to_string(dir.join("fig7-planes.csv")).unwrap();
    assert!(fig7.contains("attenuation planes (16)"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn figures_rejects_an_unusable_out_dir() {
    let dir = fresh_dir("figures-bad");
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    assert_one_error_line(&glossy(&["figures", "--out-dir", file.to_str().unwrap()]));
    assert_one_error_line(&glossy(&[
        "figures",
        "--out-dir",
        dir.to_str().unwrap(),
        "--view",
        "nowhere",
    ]));
    assert_eq!(names(&dir), ["a-file"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_the_documented_layout_atomically() {
    let dir = fresh_dir("export");
    let target = dir.join("paper");
    let t = target.to_str().unwrap();
    let args = [
        "export",
        "--size",
        "64x48",
        "--shading",
        "unlit",
        "--floor-texture",
        "off",
        "--out-dir",
        t,
    ];
    let out = glossy(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(target.join("scene.json")).unwrap()).unwrap();
    assert_eq!(doc["format"], "glossy-export");
    assert_eq!(doc["version"], 1);
    assert_eq!(doc["camera"]["width"], 64);
    assert_eq!(doc["camera"]["view"], "paper");
    assert_eq!(doc["render"]["shading"], "unlit");
    assert_eq!(doc["render"]["floor_texture"], false);
    let meshes = doc["meshes"].as_array().unwrap();
    assert!(!meshes.is_empty());
    assert_eq!(
        meshes.iter().filter(|m| m["is_floor"] == true).count(),
        1,
        "exactly one floor mesh"
    );
    let mut triangles = 0;
    for m in meshes {
        let bytes = std::fs::read(target.join(m["file"].as_str().unwrap())).unwrap();
        assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
        triangles += m["triangles"].as_u64().unwrap();
    }
    assert_eq!(doc["scene"]["triangles"].as_u64().unwrap(), triangles);
    for mat in doc["materials"].as_array().unwrap() {
        if let Some(tex) = mat["texture"].as_str() {
            image::open(target.join(tex)).unwrap();
        }
    }
    assert_eq!(names(&dir), ["paper"], "no temporary folder left behind");

    // Existing folder: refused without --overwrite, replaced with it.
    assert_one_error_line(&glossy(&args));
    let mut again = args.to_vec();
    again.push("--overwrite");
    again[2] = "80x60";
    assert!(glossy(&again).status.success());
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(target.join("scene.json")).unwrap()).unwrap();
    assert_eq!(doc["camera"]["width"], 80);
    assert_eq!(names(&dir), ["paper"]);

    // A missing parent or a bad view fails with one line and writes nothing.
    let missing = dir.join("no/such/export");
    assert_one_error_line(&glossy(&["export", "--out-dir", missing.to_str().unwrap()]));
    let bad_view = dir.join("bad");
    assert_one_error_line(&glossy(&[
        "export",
        "--view",
        "nowhere",
        "--out-dir",
        bad_view.to_str().unwrap(),
    ]));
    assert_eq!(names(&dir), ["paper"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn paper_figures_renders_all_six_with_reduced_copies() {
    let dir = fresh_dir("paper-figures");
    let full = dir.join("full");
    let small = dir.join("small");
    let out = glossy(&[
        "paper-figures",
        "--size",
        "96x72",
        "--thumb-size",
        "48x36",
        "--out-dir",
        full.to_str().unwrap(),
        "--thumb-dir",
        small.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = [
        "fig10-no-reflection.png",
        "fig11-perfect-mirror.png",
        "fig12-textured-floor.png",
        "fig13-parallel-planes.png",
        "fig14-tilted-planes.png",
        "fig15-another-view.png",
    ];
    assert_eq!(names(&full), expected);
    assert_eq!(names(&small), expected);
    let load = |p: PathBuf| image::open(p).unwrap().to_rgb8();
    let none = load(full.join(expected[0]));
    let mirror = load(full.join(expected[1]));
    assert_eq!(none.dimensions(), (96, 72));
    assert_eq!(load(small.join(expected[0])).dimensions(), (48, 36));
    // The mirror adds light to the floor (lower half); no reflection leaves it darker.
    let lower_sum = |img: &image::RgbImage| -> u64 {
        img.enumerate_pixels()
            .filter(|(_, y, _)| *y >= 54)
            .map(|(_, _, p)| p.0.iter().map(|&c| u64::from(c)).sum::<u64>())
            .sum()
    };
    assert!(lower_sum(&mirror) > lower_sum(&none));
    std::fs::remove_dir_all(&dir).unwrap();
}
