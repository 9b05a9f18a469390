//! The `glossy` command end to end: a successful render with its statistics, and every bad
//! input rejected with one line, a non-zero exit and no PNG left behind.

mod common;
use common::{errors, glossy, temp_dir};

#[test]
fn render_writes_a_png_and_stats() {
    let dir = temp_dir("render_ok");
    let out = dir.join("glossy.png");
    let stats = dir.join("stats.json");
    let output = glossy(&[
        "render",
        "--size",
        "256x192",
        "--out",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{:?}", errors(&output));
    assert!(errors(&output).iter().any(|l| l.starts_with("adapter: ")));
    let image = image::open(&out).unwrap();
    assert_eq!((image.width(), image.height()), (256, 192));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for key in [
        "adapter",
        "backend",
        "width",
        "height",
        "mode",
        "planes",
        "triangles_scene",
        "triangles_drawn",
    ] {
        assert!(json.get(key).is_some(), "stats lack `{key}`: {json}");
    }
    assert_eq!(json["mode"], "glossy");
    // The default model is GGX at the polished-stone roughness: no attenuation planes.
    assert_eq!(json["model"], "ggx");
    assert!(
        (json["roughness"].as_f64().unwrap() - 0.05).abs() < 1e-6,
        "{json}"
    );
    assert_eq!(json["planes"], 0);
    let scene = json["triangles_scene"].as_u64().unwrap();
    let drawn = json["triangles_drawn"].as_u64().unwrap();
    assert!(drawn < 2 * scene, "{drawn} vs {scene}");
    // Culling's counters: what the two passes drew is what was drawn.
    let culling = &json["culling"];
    assert_eq!(culling["enabled"], true, "{json}");
    let main = culling["main"]["triangles"].as_u64().unwrap();
    let reflected = culling["reflected"]["triangles"].as_u64().unwrap();
    assert_eq!(main + reflected, drawn, "{json}");
    assert!(main > 0 && reflected > 0 && main <= scene, "{json}");
    // Nothing but the two outputs in the folder: no temporary files left over.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2);
}

fn assert_rejected(name: &str, args: &[&str], expect: &str) {
    let dir = temp_dir(&format!("bad_{name}"));
    let out = dir.join("out.png");
    let mut all = vec!["render"];
    if !args.contains(&"--size") {
        all.extend_from_slice(&["--size", "64x48"]);
    }
    all.extend_from_slice(args);
    let out_arg = out.to_str().unwrap().to_owned();
    if !args.contains(&"--out") {
        all.extend_from_slice(&["--out", &out_arg]);
    }
    let output = glossy(&all);
    let lines = errors(&output);
    assert!(!output.status.success(), "{name}: succeeded");
    assert!(
        output.status.code().is_some(),
        "{name}: killed by a signal: {lines:?}"
    );
    let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
    assert_eq!(error_lines.len(), 1, "{name}: {lines:?}");
    assert!(
        !lines.iter().any(|l| l.contains("panicked")),
        "{name}: panicked: {lines:?}"
    );
    assert!(
        error_lines[0]
            .to_lowercase()
            .contains(&expect.to_lowercase()),
        "{name}: `{}` does not mention `{expect}`",
        error_lines[0]
    );
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "{name}: left files behind: {left:?}");
}

#[test]
fn bad_inputs_fail_with_one_line() {
    assert_rejected("planes0", &["--planes", "0"], "plane count");
    assert_rejected("planes_many", &["--planes", "5000"], "plane count");
    assert_rejected("size0", &["--size", "0x10"], "at least 1 pixel");
    assert_rejected("size_text", &["--size", "big"], "not WxH");
    assert_rejected("size_huge", &["--size", "100000x8"], "limit");
    assert_rejected("alpha_neg", &["--alpha-deg", "-1"], "alpha");
    assert_rejected("alpha_nan", &["--alpha-deg", "NaN"], "alpha");
    assert_rejected("ior", &["--ior", "1.0"], "refraction");
    assert_rejected("scale", &["--reflection-scale", "0"], "reflection scale");
    assert_rejected("view", &["--view", "nowhere"], "paper");
    assert_rejected("lod_word", &["--reflection-lod", "fast"], "auto, off");
    assert_rejected("lod_above", &["--reflection-lod", "2"], "below --detail");
    assert_rejected(
        "missing_scene",
        &["--scene", "no/such/file.gltf"],
        "no/such/file.gltf",
    );
    assert_rejected(
        "below_floor",
        &["--eye", "0,-1,0", "--target", "0,0,-5"],
        "above",
    );
    assert_rejected(
        "same_point",
        &["--eye", "1,1,1", "--target", "1,1,1"],
        "same point",
    );
    assert_rejected("not_png", &["--out", "picture.jpg"], ".png");
    assert_rejected(
        "unwritable",
        &["--out", "/nonexistent-folder/out.png"],
        "does not exist",
    );
}

/// A backend that wgpu does not build on this platform (Metal off Apple, DX12 off Windows)
/// fails `render` and `bench` with one `error:` line naming it, not a panic or a fallback.
#[test]
fn a_backend_missing_on_this_platform_fails_with_one_line() {
    let missing: &[&str] = if cfg!(target_os = "linux") {
        &["metal", "dx12"]
    } else if cfg!(target_os = "macos") {
        &["dx12"]
    } else if cfg!(windows) {
        &["metal"]
    } else {
        &[]
    };
    for &backend in missing {
        assert_rejected(
            &format!("backend_{backend}"),
            &["--backend", backend],
            &format!("the {backend} backend is not available on this platform"),
        );
        let output = glossy(&[
            "bench",
            "--size",
            "64x48",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--backend",
            backend,
        ]);
        let lines = errors(&output);
        assert!(!output.status.success(), "bench {backend}: succeeded");
        let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
        assert_eq!(error_lines.len(), 1, "bench {backend}: {lines:?}");
        assert!(error_lines[0].contains(backend), "{}", error_lines[0]);
    }
}

/// A floor behind the camera (looking up into the vault) records no mirrored pass with culling:
/// the stats JSON's counters say so, and the image is the one without culling.
#[test]
fn a_floor_out_of_view_costs_no_mirrored_pass() {
    let dir = temp_dir("hidden_floor");
    let mut images = Vec::new();
    for culling in ["on", "off"] {
        let out = dir.join(format!("{culling}.png"));
        let stats = dir.join(format!("{culling}.json"));
        let output = glossy(&[
            "render",
            "--size",
            "96x64",
            "--detail",
            "0.25",
            "--eye",
            "0,2,-20",
            "--target",
            "0,20,-20.5",
            "--culling",
            culling,
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{:?}", errors(&output));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let reflected = &json["culling"]["reflected"];
        match culling {
            "on" => assert!(reflected.is_null(), "a mirrored pass ran: {json}"),
            _ => assert!(reflected["triangles"].as_u64().unwrap() > 0, "{json}"),
        }
        images.push(image::open(&out).unwrap().to_rgba8());
    }
    assert!(images[0] == images[1], "culling changed the image");
}

#[test]
fn a_reflector_behind_the_camera_costs_no_pass_and_a_wall_mirror_does() {
    let dir = temp_dir("reflectors");
    // The paper view stands at z = -2 looking down the nave (-z). z = 1 facing -z is behind it;
    // the aisle wall x = -8.5 facing +x is in view.
    let cases: [(&str, &[&str], usize, u64); 3] = [
        ("floor", &[], 1, 0),
        ("behind", &["--plane", "auto", "--plane", "0,0,-1,1"], 1, 1),
        ("wall", &["--plane", "auto", "--plane", "1,0,0,8.5"], 2, 0),
    ];
    for (name, planes, drawn, hidden) in cases {
        let out = dir.join(format!("{name}.png"));
        let stats = dir.join(format!("{name}.json"));
        let mut args = vec![
            "render",
            "--size",
            "96x64",
            "--detail",
            "0.25",
            "--mode",
            "mirror",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ];
        args.extend_from_slice(planes);
        let output = glossy(&args);
        assert!(output.status.success(), "{name}: {:?}", errors(&output));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        let culling = &json["culling"];
        let reflectors = culling["reflectors"].as_array().unwrap();
        assert_eq!(reflectors.len(), drawn, "{name}: {culling}");
        assert_eq!(
            culling["reflectors_skipped"]["hidden"], hidden,
            "{name}: {culling}"
        );
        for r in reflectors {
            assert!(
                r["reflected"]["triangles"].as_u64().unwrap() > 0,
                "{name}: {r}"
            );
        }
    }
    let floor = image::open(dir.join("floor.png")).unwrap().to_rgba8();
    let behind = image::open(dir.join("behind.png")).unwrap().to_rgba8();
    let wall = image::open(dir.join("wall.png")).unwrap().to_rgba8();
    assert!(floor == behind, "a reflector out of view changed the image");
    assert!(floor != wall, "the wall mirror changed nothing");
}

/// `glossy render` of the cathedral's `paper` view at 128x96 with `flags`: the image and stderr.
fn render_paper(
    dir: &std::path::Path,
    name: &str,
    flags: &[&str],
) -> (image::RgbaImage, Vec<String>) {
    let out = dir.join(format!("{name}.png"));
    let mut args = vec!["render", "--view", "paper", "--size", "128x96", "--out"];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(flags);
    let output = glossy(&args);
    assert!(output.status.success(), "{name}: {:?}", errors(&output));
    (image::open(&out).unwrap().to_rgba8(), errors(&output))
}

#[test]
fn reflection_lod_is_auto_by_default_and_only_glossy_reflections_use_it() {
    let dir = temp_dir("reflection_lod_default");
    let (default, lines) = render_paper(&dir, "default", &[]);
    let (auto, _) = render_paper(&dir, "auto", &["--reflection-lod", "auto"]);
    let (off, off_lines) = render_paper(&dir, "off", &["--reflection-lod", "off"]);
    assert!(default == auto, "the default is not `auto`");
    // `auto` builds the chains (and says so); `off` builds none and draws the full scene.
    assert!(
        lines.iter().any(|l| l.starts_with("reflection LOD: ")),
        "{lines:?}"
    );
    assert!(
        off_lines.iter().all(|l| !l.starts_with("reflection LOD")),
        "{off_lines:?}"
    );
    assert!(default != off, "auto drew the full scene's reflection");
    // The main pass and the plain mirror always draw level 0: without a glossy reflection the
    // setting changes nothing, byte for byte.
    for mode in ["none", "mirror"] {
        let (auto, _) = render_paper(&dir, &format!("{mode}-auto"), &["--mode", mode]);
        let (off, _) = render_paper(
            &dir,
            &format!("{mode}-off"),
            &["--mode", mode, "--reflection-lod", "off"],
        );
        assert!(auto == off, "--mode {mode}: auto changed the image");
    }
}
