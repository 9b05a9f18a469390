//! `glossy bench` in its short form (as CI runs it): the JSON has every mode with sane numbers,
//! and bad inputs fail at once with one line and no files left behind.

mod common;
use common::{errors, glossy, temp_dir};

const ALL_MODES: [&str; 10] = [
    "none",
    "mirror",
    "glossy-64",
    "glossy-128",
    "glossy-analytic",
    "ggx",
    "mirror-fresnel",
    "gauss-fullres",
    "kawase-depth",
    "accum-16",
];

fn number(value: &serde_json::Value, key: &str) -> f64 {
    value
        .get(key)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("`{key}` is not a number in {value}"))
}

#[test]
fn short_bench_reports_every_mode_sanely() {
    let dir = temp_dir("bench_short");
    let json_path = dir.join("bench.json");
    let markdown_path = dir.join("bench.md");
    // Culling and reflection LOD off: every mode then draws the whole scene, so the counts
    // below are exact (`auto` would draw coarser levels in the glossy modes' mirrored passes).
    let output = glossy(&[
        "bench",
        "--culling",
        "off",
        "--reflection-lod",
        "off",
        "--size",
        "128x96",
        "--detail",
        "0.25",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--json",
        json_path.to_str().unwrap(),
        "--markdown",
        markdown_path.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    for key in ["adapter", "backend", "clock", "size", "modes"] {
        assert!(json.get(key).is_some(), "report lacks `{key}`");
    }
    assert_eq!(json["size"], serde_json::json!([128, 96]));
    let scene_triangles = number(&json, "triangles_scene");
    assert!(scene_triangles > 1000.0);
    let modes = json["modes"].as_array().expect("modes is an array");
    let names: Vec<&str> = modes.iter().filter_map(|m| m["name"].as_str()).collect();
    assert_eq!(names, ALL_MODES, "modes in report order");
    let gpu_clock = json["clock"] == "gpu-timestamps";
    for mode in modes {
        let name = mode["name"].as_str().unwrap();
        let median = number(mode, "frame_ms_median");
        let min = number(mode, "frame_ms_min");
        let max = number(mode, "frame_ms_max");
        assert!(
            min > 0.0 && min <= median && median <= max,
            "{name}: {min} {median} {max}"
        );
        assert!((number(mode, "fps") - 1e3 / median).abs() < 1e-6 * number(mode, "fps"));
        let passes = mode["passes"].as_array().expect("passes is an array");
        if gpu_clock {
            assert!(!passes.is_empty(), "{name} has no pass times");
            assert_eq!(passes[0]["name"], "main", "{name}: main pass first");
            for pass in passes {
                assert!(number(pass, "ms_median") >= 0.0, "{name}: {pass}");
            }
            let sum: f64 = passes.iter().map(|p| number(p, "ms_median")).sum();
            // Medians of parts need not sum to the median of the whole, but cannot exceed
            // it by much: the span includes every pass.
            assert!(
                sum <= 1.5 * max + 0.5,
                "{name}: passes {sum} ms, frame max {max} ms"
            );
        }
    }
    let triangles = |name: &str| {
        number(
            modes.iter().find(|m| m["name"] == name).unwrap(),
            "triangles",
        )
    };
    assert_eq!(triangles("none"), scene_triangles);
    for mode in modes {
        let culling = &mode["culling"];
        assert_eq!(culling["enabled"], false, "{mode}");
        assert_eq!(
            culling["main_objects"], culling["main_objects_total"],
            "{mode}"
        );
    }
    // The mirror draws the scene twice, less the floor in its own reflection.
    let mirror = triangles("mirror") / scene_triangles;
    assert!(
        (1.8..=2.0).contains(&mirror),
        "mirror draws {mirror}x the scene"
    );
    for glossy in [
        "glossy-64",
        "glossy-128",
        "glossy-analytic",
        "ggx",
        "mirror-fresnel",
        "gauss-fullres",
        "kawase-depth",
    ] {
        assert_eq!(triangles(glossy), triangles("mirror"), "{glossy}");
    }
    let accum = (triangles("accum-16") - scene_triangles) / (triangles("mirror") - scene_triangles);
    assert!(
        (accum - 16.0).abs() < 1e-9,
        "accum-16 draws {accum} reflections"
    );
    let markdown = std::fs::read_to_string(&markdown_path).unwrap();
    assert!(markdown.contains("| `glossy-128` |"), "{markdown}");
    assert!(markdown.contains("GeForce 4 Ti"), "{markdown}");
}

#[test]
fn sweep_writes_csv_and_plot() {
    let dir = temp_dir("bench_sweep");
    let csv = dir.join("sweep.csv");
    let plot = dir.join("sweep.png");
    let output = glossy(&[
        "bench",
        "--sweep",
        "size",
        "--size",
        "64x48",
        "--detail",
        "0.1",
        "--modes",
        "none,glossy-64",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows.len(), 1 + 4 * 2, "{text}");
    assert!(rows[1].starts_with("640,512,"), "{text}");
    assert!(rows[8].starts_with("2560,2048,"), "{text}");
    let image = image::open(&plot).unwrap();
    assert!(image.width() > 100 && image.height() > 100);
}

#[test]
fn bad_bench_inputs_fail_with_one_line_and_no_files() {
    let dir = temp_dir("bench_bad");
    let json = dir.join("out.json");
    let json = json.to_str().unwrap();
    let plot = dir.join("p.png");
    let plot = plot.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--modes", "glossy-65"], "unknown mode `glossy-65`"),
        (&["--frames", "0"], "--frames"),
        (&["--plot", plot], "--sweep"),
        (&["--sweep", "size", "--plot", "p.svg"], ".png"),
        (
            &["--markdown", "/nonexistent-folder/b.md"],
            "does not exist",
        ),
        (&["--size", "0x10"], "at least 1 pixel"),
        (
            &["--sweep", "triangles", "--scene", "Cargo.toml"],
            "--scene cathedral",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["bench", "--frames", "1", "--json", json];
        if !extra.contains(&"--size") {
            args.extend_from_slice(&["--size", "64x48"]);
        }
        args.extend_from_slice(extra);
        let output = glossy(&args);
        let lines = errors(&output);
        assert!(!output.status.success(), "{extra:?} succeeded");
        let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
        assert_eq!(error_lines.len(), 1, "{extra:?}: {lines:?}");
        assert!(
            lines.join("\n").contains(expected),
            "{extra:?}: expected `{expected}` in {lines:?}"
        );
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(left.is_empty(), "{extra:?} left {left:?}");
    }
}

/// With culling (the default) the bench's counters show what each pass drew: fewer triangles
/// than the scene, a mirrored pass in every frame of the mirror and none in mode `none`.
#[test]
fn bench_reports_culling_counters() {
    let dir = temp_dir("bench_culling");
    let json_path = dir.join("bench.json");
    let output = glossy(&[
        "bench",
        "--modes",
        "none,mirror",
        "--size",
        "96x64",
        "--detail",
        "0.25",
        "--frames",
        "2",
        "--warmup",
        "0",
        "--json",
        json_path.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    let scene = json["triangles_scene"].as_f64().unwrap();
    let modes = json["modes"].as_array().unwrap();
    let (none, mirror) = (&modes[0]["culling"], &modes[1]["culling"]);
    assert_eq!(none["enabled"], true);
    assert_eq!(none["reflected_pass_share"], 0.0);
    assert_eq!(mirror["reflected_pass_share"], 1.0);
    let main = mirror["main_triangles"].as_f64().unwrap();
    let reflected = mirror["reflected_triangles"].as_f64().unwrap();
    assert!(main > 0.0 && main < scene, "{mirror}");
    assert!(reflected > 0.0 && reflected < scene, "{mirror}");
}

#[test]
fn sweep_reflectors_adds_visible_reflectors_and_hidden_ones_cost_no_pass() {
    let dir = temp_dir("bench_reflectors");
    let json_path = dir.join("bench.json");
    let output = glossy(&[
        "bench",
        "--modes",
        "none,glossy-128",
        "--size",
        "64x48",
        "--detail",
        "0.25",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--sweep",
        "reflectors",
        "--json",
        json_path.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(json["sweep"], "reflectors");
    let runs = json["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5, "1, 2, 4, 8 and the hidden case");
    let drawn: Vec<f64> = runs
        .iter()
        .map(|run| number(&run["modes"][1]["culling"], "reflectors_drawn"))
        .collect();
    // More reflectors asked for never draws fewer; 8 asked draws more than 1.
    assert!(drawn[..4].windows(2).all(|w| w[0] <= w[1]), "{drawn:?}");
    assert!(drawn[3] > drawn[0], "{drawn:?}");
    let hidden = &runs[4];
    assert_eq!(hidden["reflectors"]["behind_camera"], 4);
    let culling = &hidden["modes"][1]["culling"];
    assert_eq!(number(culling, "reflectors_drawn"), 1.0, "{culling}");
    assert_eq!(number(culling, "reflectors_hidden"), 4.0, "{culling}");
    // `none` draws no reflector at all.
    assert_eq!(
        number(&hidden["modes"][0]["culling"], "reflectors_drawn"),
        0.0
    );
}
