//! `glossy render --mode` with the peer techniques (docs/peers.md): each renders, and its
//! statistics count every mirrored render of the scene.

mod common;
use common::{glossy, temp_dir};

#[test]
fn every_peer_mode_renders_and_counts_its_mirrored_renders() {
    let dir = temp_dir("peer_modes");
    let mut mirror_reflected = None;
    for (mode, renders, reflection_size) in [
        ("mirror", 1u64, [96u64, 64]),
        ("gauss-fullres", 1, [96, 64]),
        ("kawase-depth", 1, [48, 32]),
        ("accum-16", 16, [96, 64]),
    ] {
        let out = dir.join(format!("{mode}.png"));
        let stats = dir.join(format!("{mode}.json"));
        // Culling off: every mirrored render then draws the whole scene but the floor, so the
        // counts add up exactly.
        let output = glossy(&[
            "render",
            "--culling",
            "off",
            "--mode",
            mode,
            "--size",
            "96x64",
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert!(
            output.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let image = image::open(&out).unwrap();
        assert_eq!((image.width(), image.height()), (96, 64));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(json["mode"], mode, "{json}");
        let scene = json["triangles_scene"].as_u64().unwrap();
        let drawn = json["triangles_drawn"].as_u64().unwrap();
        let reflected = (drawn - scene) / renders;
        assert_eq!(scene + renders * reflected, drawn, "{mode}: {json}");
        // Every technique mirrors the same scene: the mirror's per-render count.
        assert_eq!(
            *mirror_reflected.get_or_insert(reflected),
            reflected,
            "{mode}"
        );
        assert!(reflected > 0 && reflected < scene);
        let size: Vec<u64> = json["reflection_size"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(size, reflection_size, "{mode}");
    }
}

#[test]
fn a_misspelt_peer_mode_is_rejected_with_the_valid_names() {
    let dir = temp_dir("peer_bad_mode");
    let out = dir.join("x.png");
    let output = glossy(&[
        "render",
        "--mode",
        "accum16",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("accum-16"),
        "the valid values are listed: {stderr}"
    );
    assert!(!out.exists());
}
