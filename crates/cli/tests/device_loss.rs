//! `glossy render` and `glossy bench` on a device that is lost part-way (the
//! `GLOSSY_SIMULATE_DEVICE_LOSS` test hook: `Device::destroy` after the uploads, or after the
//! first frame of every mode): each ends with exit status 1 and one `error:` line naming the
//! loss, without a panic, and leaves none of its output files behind. The viewer's side, which
//! survives a loss, is in `view.rs`.

mod common;
use common::{errors, temp_dir};
use std::process::{Command, Output};

const SIMULATE: &str = "GLOSSY_SIMULATE_DEVICE_LOSS";

/// `glossy ARGS`, with the loss simulated or not.
fn glossy_losing(args: &[&str], lose: bool) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_glossy"));
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        command.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    if lose {
        command.env(SIMULATE, "1");
    } else {
        command.env_remove(SIMULATE);
    }
    command.args(args).output().expect("run glossy")
}

/// Exit status 1, one `error:` line that names the loss, no panic, and an empty folder.
fn assert_lost(name: &str, output: &Output, dir: &std::path::Path) {
    let lines = errors(output);
    assert_eq!(output.status.code(), Some(1), "{name}: {lines:?}");
    let error_lines: Vec<&String> = lines.iter().filter(|l| l.starts_with("error")).collect();
    assert_eq!(error_lines.len(), 1, "{name}: {lines:?}");
    assert!(
        error_lines[0].contains("GPU device was lost"),
        "{name}: `{}` does not name the loss",
        error_lines[0]
    );
    assert!(
        !lines.iter().any(|l| l.contains("panicked")),
        "{name}: {lines:?}"
    );
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(left.is_empty(), "{name}: left files behind: {left:?}");
}

#[test]
fn render_on_a_lost_device_fails_with_one_line_and_no_files() {
    let dir = temp_dir("loss_render");
    let out = dir.join("frame.png");
    let stats = dir.join("stats.json");
    let args = [
        "render",
        "--size",
        "96x64",
        "--detail",
        "0.25",
        "--out",
        out.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ];
    let output = glossy_losing(&args, true);
    assert_lost("render", &output, &dir);
    // The same command without the hook writes both files: the failure is the loss's.
    let output = glossy_losing(&args, false);
    assert!(output.status.success(), "{:?}", errors(&output));
    assert!(out.is_file() && stats.is_file());
}

#[test]
fn bench_on_a_lost_device_fails_with_one_line_and_no_files() {
    let dir = temp_dir("loss_bench");
    let files: Vec<String> = ["bench.json", "bench.md", "bench.csv"]
        .iter()
        .map(|f| dir.join(f).to_str().unwrap().to_owned())
        .collect();
    let args = [
        "bench",
        "--size",
        "64x48",
        "--detail",
        "0.25",
        "--modes",
        "none,glossy-64",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--json",
        &files[0],
        "--markdown",
        &files[1],
        "--csv",
        &files[2],
    ];
    let output = glossy_losing(&args, true);
    assert_lost("bench", &output, &dir);
    // Nothing of the table either: it is printed only once every frame has been measured.
    assert!(output.stdout.is_empty(), "{:?}", output.stdout);
    let output = glossy_losing(&args, false);
    assert!(output.status.success(), "{:?}", errors(&output));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
}
