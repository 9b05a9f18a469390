//! `glossy view` end to end in a real X window (Xvfb) on whatever adapter exists (lavapipe in
//! CI): its scripted `--no-ui` screenshot against `glossy render` of the same view and size,
//! a resize during the run, the panel, a short soak (memory and errors over hundreds of frames
//! and dozens of resizes), a simulated device loss, and bad inputs. Without Xvfb the window
//! tests skip with a message (CI installs it); the bad-input tests need no display.

#[allow(dead_code)]
#[path = "../../reflect/tests/support/golden.rs"]
mod golden;

use golden::{failure_dir, flip_mean};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

/// Mean FLIP (0 identical, 1 maximally different) allowed between the viewer's screenshot and
/// `glossy render`. Both draw with the same `Renderer` into the same `Rgba8UnormSrgb` format
/// from the same eye, target and field of view, and the screenshot reads back the frame that
/// is copied 1:1 onto the surface, so the images should be identical (measured: 0 on
/// lavapipe, byte-identical PNGs). The bound leaves room only for last-bit rounding on another
/// driver; a one-pixel shift of the camera or a lost sRGB conversion is orders of magnitude
/// above it (checked below against a neighbouring view).
const MAX_MEAN_FLIP: f32 = 1e-3;

/// xvfb-run's `-a` picks a free display by probing, which races between parallel tests: one
/// window test at a time.
static DISPLAY: Mutex<()> = Mutex::new(());

fn glossy() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_glossy"));
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        command.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    command
}

fn run(mut command: Command) -> Output {
    command.output().expect("run glossy")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("view_{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// stderr without the loader's XDG_RUNTIME_DIR noise of headless machines.
fn errors(output: &Output) -> Vec<String> {
    String::from_utf8_lossy(&output.stderr)
        .lines()
        .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
        .map(str::to_owned)
        .collect()
}

fn have(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// `glossy view ARGS` in a fresh X server, or `None` (with a message) where there is none.
fn view_in_xvfb(args: &[&str]) -> Option<Output> {
    view_in_xvfb_with(args, &[])
}

/// As [`view_in_xvfb`], with extra environment variables.
fn view_in_xvfb_with(args: &[&str], env: &[(&str, &str)]) -> Option<Output> {
    if !(have("xvfb-run") && have("Xvfb") && have("xauth")) {
        eprintln!("skipped: xvfb-run, Xvfb or xauth is not installed (apt-get install xvfb xauth)");
        return None;
    }
    let _one_at_a_time = DISPLAY.lock().unwrap_or_else(|e| e.into_inner());
    let mut command = Command::new("xvfb-run");
    command
        .args(["-a", "-s", "-screen 0 800x600x24 -nolisten tcp"])
        .arg(env!("CARGO_BIN_EXE_glossy"))
        .arg("view")
        .args(args);
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        command.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    // The window must not fall back to a Wayland compositor of the machine running the tests.
    command.env_remove("WAYLAND_DISPLAY");
    command.envs(env.iter().copied());
    Some(run(command))
}

fn render(view: &str, size: &str, out: &Path) -> image::RgbaImage {
    render_with(&[], view, size, out)
}

/// `glossy render` of the cathedral's `view` with `extra` flags.
fn render_with(extra: &[&str], view: &str, size: &str, out: &Path) -> image::RgbaImage {
    let mut command = glossy();
    command.args([
        "render",
        "--view",
        view,
        "--size",
        size,
        "--out",
        out.to_str().unwrap(),
    ]);
    command.args(extra);
    let output = run(command);
    assert!(output.status.success(), "render: {:?}", errors(&output));
    image::open(out).unwrap().to_rgba8()
}

/// Asserts a screenshot matches its reference render within [`MAX_MEAN_FLIP`], keeping both
/// images (as `name-*.png`) where it does not.
fn assert_view_matches(
    name: &str,
    label: &str,
    reference: &image::RgbaImage,
    view: &image::RgbaImage,
) {
    let mean = flip_mean(reference, view);
    eprintln!("{label}: mean FLIP {mean:.6}");
    if mean > MAX_MEAN_FLIP {
        keep_failure(name, reference, view);
    }
    assert!(
        mean <= MAX_MEAN_FLIP,
        "{label}: mean FLIP {mean} > {MAX_MEAN_FLIP}"
    );
}

fn keep_failure(name: &str, reference: &image::RgbaImage, test: &image::RgbaImage) {
    let dir = failure_dir();
    if std::fs::create_dir_all(&dir).is_ok() {
        let _ = reference.save(dir.join(format!("{name}-render.png")));
        let _ = test.save(dir.join(format!("{name}-view.png")));
    }
}

#[test]
fn no_ui_screenshot_matches_render() {
    let dir = temp_dir("match");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--view",
        "paper",
        "--size",
        "256x192",
        "--frames",
        "3",
        "--no-ui",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let lines = errors(&output);
    assert!(
        lines.iter().any(|l| l.starts_with("adapter: ")),
        "{lines:?}"
    );
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (256, 192));
    let reference = render("paper", "256x192", &dir.join("render.png"));
    let mean = flip_mean(&reference, &view);
    let identical = reference
        .pixels()
        .zip(view.pixels())
        .filter(|(a, b)| a == b)
        .count();
    eprintln!(
        "view vs render: mean FLIP {mean:.6}, {identical} of {} pixels identical",
        256 * 192
    );
    assert_view_matches("view-match", "view vs render", &reference, &view);
    // Both drew the default `--reflection-lod auto`, coarser levels in the mirrored pass: the
    // full scene's reflection is another image, so the match above is the viewer building and
    // choosing the cathedral's chain as `glossy render` does.
    assert_lod_shows(&dir, &[], "paper", "256x192", &view);
    // The bound tells views apart: another camera is far above it.
    let other = render("low", "256x192", &dir.join("other.png"));
    let other_mean = flip_mean(&other, &view);
    assert!(
        other_mean > 10.0 * MAX_MEAN_FLIP,
        "another view is within {other_mean}"
    );
    // Only the renders and the screenshot: no temporary files.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 4);
}

#[test]
fn gltf_scene_matches_render() {
    let duck = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/assets/gltf/objects/Duck/glTF-Binary/Duck.glb");
    if !duck.exists() {
        eprintln!("skipped: {} is absent", duck.display());
        return;
    }
    let dir = temp_dir("gltf");
    let shot = dir.join("view.png");
    let duck_arg = duck.to_str().unwrap();
    let Some(output) = view_in_xvfb(&[
        "--scene",
        duck_arg,
        "--view",
        "default",
        "--size",
        "160x120",
        "--frames",
        "2",
        "--no-ui",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let view = image::open(&shot).unwrap().to_rgba8();
    let reference_path = dir.join("render.png");
    let mut command = glossy();
    command.args([
        "render",
        "--scene",
        duck_arg,
        "--view",
        "default",
        "--size",
        "160x120",
        "--out",
        reference_path.to_str().unwrap(),
    ]);
    let rendered = run(command);
    assert!(rendered.status.success(), "render: {:?}", errors(&rendered));
    let reference = image::open(&reference_path).unwrap().to_rgba8();
    assert_view_matches("view-gltf", "glTF view vs render", &reference, &view);
    // The match is under the default `auto`: the Duck's simplified levels, which the full
    // reflection (`off`) does not match.
    assert_lod_shows(&dir, &["--scene", duck_arg], "default", "160x120", &view);
}

/// Asserts that `view`, the viewer's screenshot under the default `--reflection-lod` with the
/// scene flags `scene`, is not what `glossy render --reflection-lod off` draws: the default is
/// `auto` and the viewer's mirrored passes drew coarser levels. Only the floor differs (the
/// main pass draws level 0), so by little, but not by nothing.
fn assert_lod_shows(
    dir: &Path,
    scene: &[&str],
    view_name: &str,
    size: &str,
    view: &image::RgbaImage,
) {
    let mut flags = scene.to_vec();
    flags.extend(["--reflection-lod", "off"]);
    let off = render_with(&flags, view_name, size, &dir.join("render-off.png"));
    let differing = off
        .pixels()
        .zip(view.pixels())
        .filter(|(a, b)| a != b)
        .count();
    eprintln!("view (auto) vs render --reflection-lod off: {differing} pixels differ");
    assert!(
        differing > 0,
        "the viewer's default draws the full scene in its mirrored passes, as `off` does"
    );
}

#[test]
fn resize_during_the_run_gives_the_new_size() {
    let dir = temp_dir("resize");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--size",
        "256x192",
        "--resize-to",
        "200x150",
        "--frames",
        "4",
        "--no-ui",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (200, 150));
    // Not stretched: the frame after the resize is the render at the new size.
    let reference = render("paper", "200x150", &dir.join("render.png"));
    assert_view_matches("view-resize", "resized view vs render", &reference, &view);
}

#[test]
fn panel_is_drawn_over_the_left_of_the_frame() {
    let dir = temp_dir("panel");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--size",
        "480x320",
        "--frames",
        "2",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (480, 320));
    let reference = render("paper", "480x320", &dir.join("render.png"));
    let differs = |x0: u32, x1: u32| {
        let mut n = 0u32;
        for y in 0..320 {
            for x in x0..x1 {
                n += u32::from(view.get_pixel(x, y) != reference.get_pixel(x, y));
            }
        }
        n as f32 / ((x1 - x0) * 320) as f32
    };
    // The panel covers the left edge; the scene shows unchanged at the right edge.
    let (left, right) = (differs(0, 60), differs(420, 480));
    assert!(left > 0.5, "panel: only {left} of the left edge differs");
    assert!(
        right < 0.01,
        "{right} of the right edge differs from the render"
    );
}

#[test]
fn reflection_buffer_view_shows_the_quarter_resolution_buffer() {
    let dir = temp_dir("buffer");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--size",
        "256x192",
        "--reflection-scale",
        "0.25",
        "--show",
        "reflection-buffer",
        "--frames",
        "2",
        "--no-ui",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (256, 192));
    // 64x48 texels shown with nearest lookup: every 4x4 block is one colour.
    for by in 0..48 {
        for bx in 0..64 {
            let first = view.get_pixel(4 * bx, 4 * by);
            for (dx, dy) in (0..4).flat_map(|dy| (0..4).map(move |dx| (dx, dy))) {
                assert_eq!(
                    view.get_pixel(4 * bx + dx, 4 * by + dy),
                    first,
                    "block ({bx}, {by}) is not uniform"
                );
            }
        }
    }
    // The mirrored hall fills most of the buffer.
    let lit = view
        .pixels()
        .filter(|p| p.0[0] as u32 + p.0[1] as u32 + p.0[2] as u32 > 30)
        .count();
    assert!(lit > 256 * 192 / 4, "only {lit} pixels show anything");
}

#[test]
fn plane_lines_are_drawn_over_the_scene() {
    let dir = temp_dir("plane_lines");
    let mut shots = Vec::new();
    for (name, extra) in [("plain", None), ("lines", Some("--plane-lines"))] {
        let shot = dir.join(format!("{name}.png"));
        let shot_arg = shot.to_str().unwrap().to_owned();
        // The planes belong to the paper model (the GGX model, the default, has none).
        let mut args = vec![
            "--model",
            "paper",
            "--size",
            "480x320",
            "--frames",
            "2",
            "--screenshot",
            &shot_arg,
        ];
        args.extend(extra);
        let Some(output) = view_in_xvfb(&args) else {
            return;
        };
        assert!(output.status.success(), "view: {:?}", errors(&output));
        shots.push(image::open(&shot).unwrap().to_rgba8());
    }
    // Right of the panel, only the lines differ; the scene is the same.
    let mut differing = 0u32;
    for y in 0..320 {
        for x in 300..480 {
            differing += u32::from(shots[0].get_pixel(x, y) != shots[1].get_pixel(x, y));
        }
    }
    let fraction = differing as f32 / (180.0 * 320.0);
    assert!(
        (0.002..0.5).contains(&fraction),
        "{fraction} of the scene differs with the plane lines"
    );
}

#[test]
fn panel_scales_with_the_display() {
    // winit's X11 scale factor override stands in for a high-DPI screen: the window keeps its
    // size in pixels, the panel doubles in size, and nothing is stretched.
    let dir = temp_dir("hidpi");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb_with(
        &[
            "--size",
            "480x320",
            "--frames",
            "2",
            "--screenshot",
            shot.to_str().unwrap(),
        ],
        &[("WINIT_X11_SCALE_FACTOR", "2")],
    ) else {
        return;
    };
    assert!(output.status.success(), "view: {:?}", errors(&output));
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (480, 320));
    let reference = render("paper", "480x320", &dir.join("render.png"));
    let mut differing = 0u32;
    for y in 0..320 {
        for x in 300..360 {
            differing += u32::from(view.get_pixel(x, y) != reference.get_pixel(x, y));
        }
    }
    // At scale 1 the panel is about 270 px wide and this band is scene (see the test above).
    let fraction = differing as f32 / (60.0 * 320.0);
    assert!(
        fraction > 0.5,
        "the doubled panel covers only {fraction} of x 300..360"
    );
}

fn assert_view_rejected(name: &str, args: &[&str], expect: &str, no_display: bool) {
    let dir = temp_dir(&format!("bad_{name}"));
    let shot = dir.join("shot.png");
    let shot_arg = shot.to_str().unwrap().to_owned();
    let mut all = vec!["view", "--size", "64x48"];
    all.extend_from_slice(args);
    if !args.contains(&"--screenshot") {
        all.extend_from_slice(&["--screenshot", &shot_arg]);
    }
    let mut command = glossy();
    command.args(&all);
    if no_display {
        command.env_remove("DISPLAY").env_remove("WAYLAND_DISPLAY");
    }
    let output = run(command);
    let lines = errors(&output);
    assert!(!output.status.success(), "{name}: succeeded");
    assert!(output.status.code().is_some(), "{name}: killed: {lines:?}");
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
    assert_view_rejected(
        "no_display",
        &["--frames", "2"],
        "cannot open a window",
        true,
    );
    assert_view_rejected("frames0", &["--frames", "0"], "frame count", true);
    assert_view_rejected(
        "not_png",
        &["--frames", "1", "--screenshot", "shot.jpg"],
        ".png",
        true,
    );
    assert_view_rejected(
        "folder",
        &["--frames", "1", "--screenshot", "/nonexistent-folder/s.png"],
        "does not exist",
        true,
    );
    assert_view_rejected("no_frames", &[], "required", true);
    assert_view_rejected(
        "resize0",
        &["--frames", "2", "--resize-to", "0x5"],
        "at least 1 pixel",
        true,
    );
    assert_view_rejected(
        "view",
        &["--frames", "1", "--view", "nowhere"],
        "paper",
        true,
    );
    assert_view_rejected(
        "resize_every0",
        &["--frames", "2", "--resize-every", "0"],
        "frame count",
        true,
    );
    assert_view_rejected(
        "resize_both",
        &["--frames", "4", "--resize-every", "2", "--resize-to", "8x8"],
        "cannot be used with",
        true,
    );
    assert_view_rejected(
        "report_not_json",
        &["--frames", "2", "--report", "report.txt"],
        ".json",
        true,
    );
}

#[test]
fn eye_below_the_floor_fails_a_scripted_run() {
    let dir = temp_dir("below");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--size",
        "64x48",
        "--eye",
        "0,-1,0",
        "--target",
        "0,0,-5",
        "--frames",
        "2",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    let lines = errors(&output);
    assert!(!output.status.success(), "succeeded: {lines:?}");
    let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
    assert_eq!(error_lines.len(), 1, "{lines:?}");
    assert!(error_lines[0].contains("above"), "{}", error_lines[0]);
    assert!(!shot.exists());
}

#[test]
fn sizes_above_the_adapter_limit_fail_with_one_line() {
    let dir = temp_dir("huge");
    let shot = dir.join("view.png");
    let shot_arg = shot.to_str().unwrap().to_owned();
    let cases: [&[&str]; 2] = [
        &["--size", "40000x10"],
        &["--size", "64x48", "--resize-to", "20000x10"],
    ];
    for extra in cases {
        let mut args = vec!["--frames", "2", "--screenshot", &shot_arg];
        args.extend_from_slice(extra);
        let Some(output) = view_in_xvfb(&args) else {
            return;
        };
        let lines = errors(&output);
        assert!(!output.status.success(), "{extra:?} succeeded: {lines:?}");
        let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
        assert_eq!(error_lines.len(), 1, "{lines:?}");
        assert!(
            error_lines[0].contains("pixels per side"),
            "{}",
            error_lines[0]
        );
        assert!(!lines.iter().any(|l| l.contains("panicked")), "{lines:?}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Allowed growth of the resident memory from frame 100 to the end of the short soak, as a
/// fraction: the bound.
const SOAK_GROWTH: f64 = 0.05;

/// The CI soak: the paper model, whose memory is flat on lavapipe.
#[test]
fn short_soak_keeps_memory_flat_without_errors() {
    short_soak("soak", &["--model", "paper"], &[]);
}

/// The same soak with the default GGX model (roughness 0.05). It fails on lavapipe 22.3:
/// llvmpipe leaks about 1.4 MB a frame running the GGX filter's `fs_main` on its default
/// 256-bit path (279 MB at frame 100, 912 MB at frame 522), and nothing on its 128-bit path
/// (`LP_NATIVE_VECTOR_WIDTH=128`, measured headless with `glossy bench`), where the viewer in
/// turn crashes at its first present, and wgpu's GL backend cannot present under Xvfb: no
/// leak-free way to run it here (docs/robustness.md). Run it with `--ignored` on a newer Mesa.
/// It was not stuck in one of llvmpipe's hanging frames (issue 25): after that fix it runs in
/// 16 s and still grows from 327 MB at frame 100 to 1,107 MB.
#[test]
#[ignore = "Mesa 22.3 llvmpipe leaks ~1.4 MB/frame in the GGX filter at 256-bit vectors; its 128-bit path crashes presenting (docs/robustness.md)"]
fn short_soak_of_the_ggx_model_keeps_memory_flat() {
    short_soak("soak_ggx", &[], &[]);
}

/// 521 frames of `glossy view` with a resize after every 10, with `model` flags: no error,
/// memory flat from frame 100 to the end, and the last frame equal to `glossy render`.
fn short_soak(name: &str, model: &[&str], env: &[(&str, &str)]) {
    // 521 frames, a resize after every 10: 52 resizes through the cycle of nine sizes within
    // 160x120 (119x89, 1x1, 80x60, 3x5, 160x1, 1x120, 53x23, 139x30, 160x120), ending on the
    // 52nd, 53x23. The full target (10,000 frames, 1,000 resizes) is in the README.
    let dir = temp_dir(name);
    let shot = dir.join("view.png");
    let report_path = dir.join("report.json");
    let started = std::time::Instant::now();
    let mut args = vec![
        "--size",
        "160x120",
        // A quarter of the cathedral's detail keeps the run to about a minute on lavapipe in
        // a debug build (full detail: about 5 minutes); the resizes and the frame loop are
        // the same.
        "--detail",
        "0.25",
        "--frames",
        "521",
        "--resize-every",
        "10",
        "--vsync",
        "off",
        "--no-ui",
        "--report",
        report_path.to_str().unwrap(),
        "--screenshot",
        shot.to_str().unwrap(),
    ];
    args.extend_from_slice(model);
    let Some(output) = view_in_xvfb_with(&args, env) else {
        return;
    };
    eprintln!("short soak: {:.1} s", started.elapsed().as_secs_f64());
    let lines = errors(&output);
    let report = read_json(&report_path);
    eprintln!("{report:#}");
    assert!(output.status.success(), "view: {lines:?}");
    assert_eq!(report["succeeded"], true);
    // Every counted frame, and only stale frames on top.
    let frames = report["frames"].as_u64().unwrap();
    assert!((521..=521 + 52 * 3).contains(&frames), "{frames} frames");
    assert_eq!(report["resizes"], 52);
    // No GPU error, no error-level log record (wgpu's validation reports through both).
    assert_eq!(report["log_counted"], true);
    assert_eq!(report["errors"]["count"], 0, "{:#}", report["errors"]);
    assert_eq!(report["gpu_errors"]["count"], 0);
    assert!(report["device_losses"].as_array().unwrap().is_empty());
    // Memory: flat from frame 100 to the end.
    let rss_100 = report["rss_bytes_frame_100"]
        .as_u64()
        .expect("RSS at frame 100");
    let rss_end = report["rss_bytes_end"].as_u64().expect("RSS at the end");
    let peak = report["peak_rss_bytes"].as_u64().expect("peak RSS");
    assert!(peak >= rss_end && peak >= rss_100, "{report:#}");
    assert!(
        rss_end as f64 <= rss_100 as f64 * (1.0 + SOAK_GROWTH),
        "resident memory grew from {rss_100} to {rss_end} bytes"
    );
    // The allocator's report, where the backend has one, is also flat.
    if let (Some(a), Some(b)) = (
        report["at_frame_100"]["allocator"]["allocated_bytes"].as_u64(),
        report["at_end"]["allocator"]["allocated_bytes"].as_u64(),
    ) {
        assert!(
            b as f64 <= a as f64 * (1.0 + SOAK_GROWTH),
            "GPU allocations grew from {a} to {b} bytes"
        );
    }
    // The last frame has the last size asked for, and is the render of that size: dozens of
    // resizes left nothing stale behind.
    let view = image::open(&shot).unwrap().to_rgba8();
    assert_eq!(view.dimensions(), (53, 23));
    let reference_path = dir.join("render.png");
    let mut command = glossy();
    command
        .args([
            "render",
            "--detail",
            "0.25",
            "--size",
            "53x23",
            "--out",
            reference_path.to_str().unwrap(),
        ])
        .args(model)
        .envs(env.iter().copied());
    let rendered = run(command);
    assert!(rendered.status.success(), "render: {:?}", errors(&rendered));
    let reference = image::open(&reference_path).unwrap().to_rgba8();
    assert_view_matches(name, "soak's last frame vs render", &reference, &view);
}

/// `glossy view --no-ui --frames 6` of the paper view at 200x150, with `extra` flags.
fn six_frames(dir: &Path, name: &str, extra: &[&str]) -> Option<(Output, image::RgbaImage)> {
    let shot = dir.join(format!("{name}.png"));
    let shot_arg = shot.to_str().unwrap().to_owned();
    let mut args = vec![
        "--size",
        "200x150",
        "--frames",
        "6",
        "--no-ui",
        "--screenshot",
        &shot_arg,
    ];
    args.extend_from_slice(extra);
    let output = view_in_xvfb(&args)?;
    assert!(output.status.success(), "{name}: {:?}", errors(&output));
    let image = image::open(&shot).unwrap().to_rgba8();
    Some((output, image))
}

#[test]
fn viewer_survives_a_device_loss_and_draws_the_same_frame() {
    let dir = temp_dir("device_loss");
    let report_path = dir.join("report.json");
    let Some((lost, after_loss)) = six_frames(
        &dir,
        "lost",
        &[
            "--simulate-device-loss-at",
            "3",
            "--report",
            report_path.to_str().unwrap(),
        ],
    ) else {
        return;
    };
    let lines = errors(&lost);
    assert!(
        lines
            .iter()
            .any(|l| l == "device lost at frame 3 (destroyed), recreated"),
        "{lines:?}"
    );
    assert!(lines.iter().all(|l| !l.starts_with("error")), "{lines:?}");
    let report = read_json(&report_path);
    assert_eq!(
        report["device_losses"],
        serde_json::json!([{ "frame": 3, "reason": "destroyed" }])
    );
    // It went on: all six frames, three of them on the new device, and no GPU error.
    assert_eq!(report["frames"], 6);
    assert_eq!(report["gpu_errors"]["count"], 0, "{report:#}");
    let Some((_, unbroken)) = six_frames(&dir, "unbroken", &[]) else {
        return;
    };
    // The same frame without a loss: the new device draws what the old one would have (the
    // bound is the one against `glossy render`; both are the same renderer on the same
    // adapter, so the images are expected identical).
    assert_view_matches(
        "device-loss",
        "after loss vs unbroken",
        &unbroken,
        &after_loss,
    );
}

#[test]
fn panel_comes_back_after_a_device_loss() {
    // The panel's renderer, fonts included, is rebuilt on the new device: the frame after the
    // loss still has the panel over its left edge and the scene at its right.
    let dir = temp_dir("device_loss_panel");
    let shot = dir.join("view.png");
    let Some(output) = view_in_xvfb(&[
        "--size",
        "480x320",
        "--frames",
        "4",
        "--simulate-device-loss-at",
        "2",
        "--screenshot",
        shot.to_str().unwrap(),
    ]) else {
        return;
    };
    let lines = errors(&output);
    assert!(output.status.success(), "view: {lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("device lost at frame 2")),
        "{lines:?}"
    );
    let view = image::open(&shot).unwrap().to_rgba8();
    let reference = render("paper", "480x320", &dir.join("render.png"));
    let differs = |x0: u32, x1: u32| {
        let mut n = 0u32;
        for y in 0..320 {
            for x in x0..x1 {
                n += u32::from(view.get_pixel(x, y) != reference.get_pixel(x, y));
            }
        }
        n as f32 / ((x1 - x0) * 320) as f32
    };
    let (left, right) = (differs(0, 60), differs(420, 480));
    assert!(left > 0.5, "panel: only {left} of the left edge differs");
    assert!(right < 0.01, "{right} of the right edge differs");
}
