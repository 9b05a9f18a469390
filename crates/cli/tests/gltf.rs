//! `glossy render --scene FILE.gltf|.glb` end to end on the shared sample files (skipped with a
//! message where `../shared/assets/gltf` is absent): textured and room scenes render, a file
//! camera is a view, repairs are reported as warnings, bad files fail with one `error:` line
//! naming the file, and an object resting on the added ground plane touches its mirror image.

use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{errors as stderr_lines, glossy, temp_dir};

fn shared() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/gltf");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: {} is absent", dir.display());
        None
    }
}

/// Renders `scene` into `dir/NAME.png` (128x96 unless `extra` gives `--size`), returning the
/// output and the PNG path.
fn render(dir: &Path, name: &str, scene: &Path, extra: &[&str]) -> (Output, PathBuf) {
    let out = dir.join(format!("{name}.png"));
    let mut args = vec![
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    if !extra.contains(&"--size") {
        args.extend_from_slice(&["--size", "128x96"]);
    }
    // What the file draws, on the plain background: the default studio environment would add
    // its own light to the floor and the sky (crates/renderer/tests/environment.rs tests it).
    if !extra.contains(&"--environment") {
        args.extend_from_slice(&["--environment", "none"]);
    }
    args.extend_from_slice(extra);
    (glossy(&args), out)
}

#[test]
fn duck_and_cornell_box_render_with_a_reflector() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_render");
    for (file, floor_note) in [
        ("objects/Duck/glTF-Binary/Duck.glb", "added a ground plane"),
        ("objects/Duck/glTF/Duck.gltf", "added a ground plane"),
        (
            "objects/BoxTextured/glTF/BoxTextured.gltf",
            "added a ground plane",
        ),
        ("objects/Box/glTF-Embedded/Box.gltf", "added a ground plane"),
        ("scenes/CornellBox/CornellBox.glb", "the scene's floor"),
    ] {
        let stats = dir.join("stats.json");
        let (output, out) = render(
            &dir,
            "ok",
            &shared.join(file),
            &["--stats", stats.to_str().unwrap()],
        );
        let lines = stderr_lines(&output);
        assert!(output.status.success(), "{file}: {lines:?}");
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("note: ") && l.contains(floor_note)),
            "{file}: no reflector note {floor_note:?}: {lines:?}"
        );
        let image = image::open(&out).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (128, 96));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert!(json["triangles_scene"].as_u64().unwrap() >= 12, "{json}");
        // Something besides the background was drawn.
        let background = image.get_pixel(0, 0);
        let drawn = image.pixels().filter(|p| *p != background).count();
        assert!(drawn > 128 * 96 / 10, "{file}: only {drawn} pixels drawn");
    }
}

#[test]
fn file_cameras_and_scenes_are_selectable() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_views");
    let duck = shared.join("objects/Duck/glTF-Binary/Duck.glb");
    for view in ["gltf:0", "default"] {
        let (output, _) = render(&dir, "view", &duck, &["--view", view]);
        assert!(
            output.status.success(),
            "{view}: {:?}",
            stderr_lines(&output)
        );
    }
    let (output, out) = render(&dir, "no_such_view", &duck, &["--view", "gltf:7"]);
    assert!(!output.status.success());
    let lines = stderr_lines(&output);
    let errors: Vec<_> = lines.iter().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errors.len(), 1, "{lines:?}");
    assert!(
        errors[0].contains("gltf:0"),
        "lists the views: {}",
        errors[0]
    );
    assert!(!out.exists());
    let (output, _) = render(&dir, "no_such_scene", &duck, &["--gltf-scene", "3"]);
    let lines = stderr_lines(&output);
    assert!(!output.status.success());
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("error: ") && l.contains("Duck.glb") && l.contains("scene 3")),
        "{lines:?}"
    );
}

#[test]
fn repairs_are_warnings_and_bad_files_one_error_line_naming_the_file() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_bad");
    let assimp = shared.join("invalid/assimp");
    let repaired = temp_dir("gltf_repaired");
    let (output, _) = render(
        &repaired,
        "repaired",
        &assimp.join("IndexOutOfRange/IndexOutOfRange.gltf"),
        &[],
    );
    let lines = stderr_lines(&output);
    assert!(output.status.success(), "{lines:?}");
    assert!(
        lines.iter().any(|l| l.starts_with("warning: ")
            && l.contains("IndexOutOfRange.gltf")
            && l.contains("dropped 1 of 12")),
        "{lines:?}"
    );
    for (file, problem) in [
        ("MissingBin/BoxTextured.gltf", "BoxTextured0.bin"),
        ("RecursiveNodes/RecursiveNodes.gltf", "cycle"),
        (
            "wrongTypes/badNumber.gltf",
            "materials[0].normalTexture.scale",
        ),
        ("IndexOutOfRange/AllIndicesOutOfRange.gltf", "past its"),
        ("TestNoRootNode/NoScene.gltf", "scene 0"),
    ] {
        let path = assimp.join(file);
        let (output, out) = render(&dir, "bad", &path, &[]);
        let lines = stderr_lines(&output);
        assert!(!output.status.success(), "{file}: {lines:?}");
        let errors: Vec<_> = lines.iter().filter(|l| l.starts_with("error: ")).collect();
        assert_eq!(errors.len(), 1, "{file}: {lines:?}");
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(
            errors[0].contains(name) && errors[0].contains(problem),
            "{file}: {}",
            errors[0]
        );
        assert!(!out.exists(), "{file}: a PNG was left behind");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(leftovers.is_empty(), "files left behind: {leftovers:?}");
}

/// The red Box on the ground plane that `--plane auto` adds at the bottom of its bounds, in
/// mirror mode, seen from low in front: down the middle column, the box and its reflection
/// are one run of red pixels (no floor-coloured gap where they meet), reaching below the
/// contact line.
#[test]
fn an_object_on_the_ground_plane_touches_its_reflection() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_contact");
    let (width, height) = (128u32, 128u32);
    let (eye, target, fov_deg) = (Vec3::new(0.0, 0.1, 3.0), Vec3::new(0.0, -0.4, 0.0), 40.0f32);
    let (output, out) = render(
        &dir,
        "contact",
        &shared.join("objects/Box/glTF-Binary/Box.glb"),
        &[
            "--size",
            "128x128",
            "--mode",
            "mirror",
            "--eye",
            "0,0.1,3",
            "--target",
            "0,-0.4,0",
            "--fov-deg",
            "40",
        ],
    );
    assert!(output.status.success(), "{:?}", stderr_lines(&output));
    let image = image::open(&out).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (width, height));
    // The Box is 1 m wide, centred at the origin, resting on y = -0.5: the middle of its
    // front bottom edge is (0, -0.5, 0.5).
    let clip_from_world = Mat4::perspective_rh(fov_deg.to_radians(), 1.0, 0.05, 500.0)
        * Mat4::look_at_rh(eye, target, Vec3::Y);
    let contact = clip_from_world.project_point3(Vec3::new(0.0, -0.5, 0.5));
    let contact_row = ((1.0 - contact.y) * 0.5 * height as f32) as u32;
    let red = |y: u32| {
        let p = image.get_pixel(width / 2, y);
        i32::from(p[0]) > i32::from(p[1]) + 25 && i32::from(p[0]) > i32::from(p[2]) + 25
    };
    let rows: Vec<u32> = (0..height).filter(|&y| red(y)).collect();
    assert!(!rows.is_empty(), "no red in the middle column");
    let (first, last) = (rows[0], *rows.last().unwrap());
    let gaps: Vec<u32> = (first..=last).filter(|&y| !red(y)).collect();
    assert!(
        gaps.is_empty(),
        "rows {gaps:?} between box and reflection are not red (contact at {contact_row})"
    );
    assert!(
        first + 3 < contact_row,
        "the box starts at row {first}, contact {contact_row}"
    );
    assert!(
        last > contact_row + 3,
        "the red run ends at row {last}, the contact is at {contact_row}: no reflection below it"
    );
}

/// Containment through the command line: the shared Box with its buffer moved out of the
/// glTF file's folder and the URI rewritten to reach it (`../outside/Box0.bin`, and the same
/// spelled `%2e%2e`), and with an absolute URI. `render` and `export` each end with one
/// `error:` line naming the URI and write nothing; `--allow-outside-uris` renders it.
#[test]
fn uris_escaping_the_folder_are_refused_unless_allowed() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_containment");
    let box_dir = shared.join("objects/Box/glTF");
    let json = std::fs::read_to_string(box_dir.join("Box.gltf")).unwrap();
    let model = dir.join("model");
    let outside = dir.join("outside");
    std::fs::create_dir_all(&model).unwrap();
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::copy(box_dir.join("Box0.bin"), outside.join("Box0.bin")).unwrap();
    let absolute = outside.join("Box0.bin").display().to_string();
    for uri in ["../outside/Box0.bin", "%2e%2e/outside/Box0.bin", &absolute] {
        let scene = model.join("escape.gltf");
        std::fs::write(&scene, json.replace("\"Box0.bin\"", &format!("\"{uri}\""))).unwrap();
        let (output, out) = render(&dir, "escape", &scene, &[]);
        let lines = stderr_lines(&output);
        assert!(!output.status.success(), "{uri}: {lines:?}");
        let errors: Vec<_> = lines.iter().filter(|l| l.starts_with("error: ")).collect();
        assert_eq!(errors.len(), 1, "{uri}: {lines:?}");
        assert!(
            errors[0].contains(&format!("`{uri}`")) && errors[0].contains("outside"),
            "{uri}: {}",
            errors[0]
        );
        assert!(!out.exists(), "{uri}: a PNG was written");
        let export_dir = dir.join("export");
        let output = glossy(&[
            "export",
            "--scene",
            scene.to_str().unwrap(),
            "--out-dir",
            export_dir.to_str().unwrap(),
        ]);
        let lines = stderr_lines(&output);
        assert!(!output.status.success(), "export {uri}: {lines:?}");
        assert_eq!(
            lines.iter().filter(|l| l.starts_with("error: ")).count(),
            1,
            "export {uri}: {lines:?}"
        );
        assert!(!export_dir.exists(), "export {uri}: a folder was written");
        let (output, out) = render(&dir, "allowed", &scene, &["--allow-outside-uris"]);
        assert!(
            output.status.success(),
            "{uri} with --allow-outside-uris: {:?}",
            stderr_lines(&output)
        );
        assert!(out.exists());
    }
}

/// The mean linear red of the `size` x `size` blocks in the two bottom corners of `image`.
fn bottom_corners_linear(image: &image::RgbImage, size: u32) -> f64 {
    let (w, h) = image.dimensions();
    let mut sum = 0.0;
    for y in h - size..h {
        for x in (0..size).chain(w - size..w) {
            let c = f64::from(image.get_pixel(x, y)[0]) / 255.0;
            sum += if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            };
        }
    }
    sum / f64::from(2 * size * size)
}

/// Issue 20: with an environment, the floor of an open glTF scene under the plain mirror and
/// the paper model shows the sky where nothing is mirrored (docs/environment.md); without one
/// it stays black there. The floor is black and unlit, so its pixels hold only the reflection.
#[test]
fn the_mirror_and_the_paper_model_reflect_the_sky_where_nothing_is_mirrored() {
    let Some(shared) = shared() else { return };
    let dir = temp_dir("gltf_sky");
    let duck = shared.join("objects/Duck/glTF-Binary/Duck.glb");
    let corners = |extra: &[&str]| {
        let mut args = vec!["--floor-texture", "off", "--shading", "unlit"];
        args.extend_from_slice(extra);
        let (output, out) = render(&dir, "sky", &duck, &args);
        assert!(
            output.status.success(),
            "{extra:?}: {:?}",
            stderr_lines(&output)
        );
        bottom_corners_linear(&image::open(&out).unwrap().to_rgb8(), 12)
    };
    let sky = ["--environment", "color:0.5,0.5,0.5"];
    let unlit_sky = corners(&["--mode", "mirror", "--environment", "none"]);
    assert!(unlit_sky < 0.005, "no environment: {unlit_sky:.4}");
    // The plain mirror reflects everything: the sky's radiance, to 8-bit sRGB.
    let mirror = corners(&[&["--mode", "mirror"][..], &sky].concat());
    assert!(
        (mirror - 0.5).abs() < 0.01,
        "mirror: {mirror:.4} against 0.5"
    );
    // The paper model without fade: the Fresnel factor of a dielectric of eta 1.5, 0.04 head-on
    // and under 0.2 up to 72 degrees, which the bottom rows of this view stay below.
    let paper = corners(
        &[
            &["--mode", "glossy", "--model", "paper", "--fade-rate", "0"][..],
            &sky,
        ]
        .concat(),
    );
    assert!(
        (0.5 * 0.04..0.5 * 0.2).contains(&paper),
        "paper: {paper:.4} against 0.5 F(theta)"
    );
}
