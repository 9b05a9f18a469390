//! The frame watchdog (`--frame-timeout`, issue 25): a frame that never finishes (the
//! `GLOSSY_SIMULATE_HANG` test hook: a fragment shader looping about 2^64 times a pixel) ends
//! `glossy render` and `glossy bench` with exit status 1 and one `error:` line naming the
//! size, view and mode, and leaves none of their output files behind; the viewer's scripted
//! run likewise (under Xvfb, skipped without it). Each child runs under a deadline of the
//! test's own, so a watchdog that does not fire fails the test instead of hanging it. Bad
//! `--frame-timeout` values are refused before any work.

mod common;
use common::{errors, temp_dir};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SIMULATE: &str = "GLOSSY_SIMULATE_HANG";
/// Whole seconds: the error names the timeout as given.
const TIMEOUT_S: &str = "2";
/// The test's own bound on a child: start-up, the scene's upload, the 2 s watchdog and the
/// exit, with room for a loaded machine.
const DEADLINE: Duration = Duration::from_secs(90);

/// Runs `command` to its end, or kills it past [`DEADLINE`] and fails.
fn run_bounded(mut command: Command, name: &str) -> Output {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        command.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    // Its own process group, so that a kill reaches glossy under xvfb-run's shell too.
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run glossy");
    let started = Instant::now();
    loop {
        if child.try_wait().expect("wait for glossy").is_some() {
            break;
        }
        if started.elapsed() > DEADLINE {
            let _ = Command::new("kill")
                .args(["-KILL", &format!("-{}", child.id())])
                .status();
            let _ = child.kill();
            let output = child.wait_with_output().expect("collect glossy");
            panic!(
                "{name}: still running after {} s; the watchdog did not end it: {:?}",
                DEADLINE.as_secs(),
                errors(&output)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().expect("collect glossy")
}

fn hanging(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_glossy"));
    command.env(SIMULATE, "1").args(args);
    command
}

/// Exit status 1, one `error:` line naming every one of `names`, no panic, an empty folder.
fn assert_timed_out(name: &str, output: &Output, names: &[&str], dir: &std::path::Path) {
    let lines = errors(output);
    assert_eq!(output.status.code(), Some(1), "{name}: {lines:?}");
    let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
    assert_eq!(error_lines.len(), 1, "{name}: {lines:?}");
    let line = error_lines[0];
    assert!(
        line.contains(&format!("within {TIMEOUT_S} s")),
        "{name}: `{line}` does not name the timeout"
    );
    for n in names {
        assert!(line.contains(n), "{name}: `{line}` does not name `{n}`");
    }
    assert!(
        !lines.iter().any(|l| l.contains("panicked")),
        "{name}: {lines:?}"
    );
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(left.is_empty(), "{name}: left files behind: {left:?}");
}

#[test]
fn a_hanging_render_ends_with_one_line_and_no_files() {
    let dir = temp_dir("hang_render");
    let out = dir.join("frame.png");
    let stats = dir.join("stats.json");
    let command = hanging(&[
        "render",
        "--view",
        "overview",
        "--size",
        "40x30",
        "--detail",
        "0.25",
        "--mode",
        "mirror",
        "--frame-timeout",
        TIMEOUT_S,
        "--out",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ]);
    let output = run_bounded(command, "render");
    assert_timed_out(
        "render",
        &output,
        &["40x30", "`overview`", "mode mirror"],
        &dir,
    );
}

/// wgpu's GL backend runs the commands in the submission, where llvmpipe blocks: the
/// watchdog's submission thread, not `device.poll`'s timeout, ends this one.
#[test]
fn a_hanging_render_on_gl_ends_with_one_line_and_no_files() {
    let dir = temp_dir("hang_render_gl");
    let out = dir.join("frame.png");
    let args = [
        "render",
        "--backend",
        "gl",
        "--view",
        "paper",
        "--size",
        "33x17",
        "--detail",
        "0.25",
        "--frame-timeout",
        TIMEOUT_S,
        "--out",
        out.to_str().unwrap(),
    ];
    let mut control = Command::new(env!("CARGO_BIN_EXE_glossy"));
    control.env_remove(SIMULATE).args(args);
    let output = run_bounded(control, "gl control");
    if !output.status.success() {
        eprintln!("skipped: no GL adapter here: {:?}", errors(&output));
        return;
    }
    std::fs::remove_file(&out).unwrap();
    let output = run_bounded(hanging(&args), "render gl");
    assert_timed_out(
        "render gl",
        &output,
        &["33x17", "`paper`", "mode glossy"],
        &dir,
    );
}

#[test]
fn a_hanging_bench_ends_with_one_line_and_no_files() {
    let dir = temp_dir("hang_bench");
    let json = dir.join("bench.json");
    let command = hanging(&[
        "bench",
        "--view",
        "paper",
        "--size",
        "40x30",
        "--detail",
        "0.25",
        "--modes",
        "none",
        "--frames",
        "2",
        "--warmup",
        "0",
        "--frame-timeout",
        TIMEOUT_S,
        "--json",
        json.to_str().unwrap(),
    ]);
    let output = run_bounded(command, "bench");
    assert_timed_out("bench", &output, &["40x30", "`paper`", "mode none"], &dir);
}

#[test]
fn without_the_hook_the_same_render_succeeds() {
    // The hook, not the short timeout, is what fails the runs above.
    let dir = temp_dir("hang_control");
    let out = dir.join("frame.png");
    let mut command = Command::new(env!("CARGO_BIN_EXE_glossy"));
    command.env_remove(SIMULATE).args([
        "render",
        "--view",
        "overview",
        "--size",
        "40x30",
        "--detail",
        "0.25",
        "--mode",
        "mirror",
        "--frame-timeout",
        "30",
        "--out",
        out.to_str().unwrap(),
    ]);
    let output = run_bounded(command, "control");
    assert!(output.status.success(), "{:?}", errors(&output));
    assert!(out.is_file());
}

/// The scripted viewer under Xvfb, with the hook: the one `error:` line, and no screenshot.
#[test]
fn a_hanging_scripted_view_ends_with_one_line_and_no_screenshot() {
    let have = |p: &str| {
        Command::new("sh")
            .args(["-c", &format!("command -v {p}")])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if !(have("xvfb-run") && have("Xvfb") && have("xauth")) {
        eprintln!("skipped: xvfb-run, Xvfb or xauth is not installed (apt-get install xvfb xauth)");
        return;
    }
    let dir = temp_dir("hang_view");
    let shot = dir.join("view.png");
    let mut command = Command::new("xvfb-run");
    command
        .args(["-a", "-s", "-screen 0 800x600x24 -nolisten tcp"])
        .arg(env!("CARGO_BIN_EXE_glossy"))
        .args([
            "view",
            "--view",
            "paper",
            "--size",
            "48x36",
            "--detail",
            "0.25",
            "--frames",
            "3",
            "--no-ui",
            "--vsync",
            "off",
            "--frame-timeout",
            TIMEOUT_S,
            "--screenshot",
            shot.to_str().unwrap(),
        ])
        .env(SIMULATE, "1")
        .env_remove("WAYLAND_DISPLAY");
    let output = run_bounded(command, "view");
    assert_timed_out("view", &output, &["48x36", "`paper`", "mode glossy"], &dir);
}

#[test]
fn bad_frame_timeouts_are_refused_with_an_error_line() {
    for command in ["render", "bench", "view"] {
        for bad in ["0", "-1", "soon", "NaN", "100000"] {
            let dir = temp_dir(&format!("bad_timeout_{command}"));
            let out = dir.join("out.png");
            // `=` keeps clap from reading `-1` as a flag.
            let flag = format!("--frame-timeout={bad}");
            let mut args = vec![command, flag.as_str()];
            match command {
                "render" => args.extend(["--out", out.to_str().unwrap()]),
                "view" => args.extend(["--frames", "1", "--screenshot", out.to_str().unwrap()]),
                _ => {}
            }
            let output = run_bounded(
                {
                    let mut c = Command::new(env!("CARGO_BIN_EXE_glossy"));
                    c.args(&args);
                    c
                },
                "bad timeout",
            );
            let lines = errors(&output);
            assert_eq!(output.status.code(), Some(2), "{command} {bad}: {lines:?}");
            let error_lines: Vec<&String> =
                lines.iter().filter(|l| l.starts_with("error")).collect();
            assert_eq!(error_lines.len(), 1, "{command} {bad}: {lines:?}");
            assert!(
                error_lines[0].contains("--frame-timeout"),
                "{command} {bad}: {}",
                error_lines[0]
            );
            let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
            assert!(left.is_empty(), "{command} {bad}: left {left:?}");
        }
    }
}
