//! Helpers shared by the `glossy` command's integration tests: run the binary, a fresh folder per
//! test, and stderr without the Vulkan loader's noise.

// Each test crate uses its own subset of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `glossy` with `args` and waits for it.
pub fn glossy(args: &[&str]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_glossy"));
    // Headless machines have no XDG runtime folder; the Vulkan loader complains without one.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        command.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
    command.args(args).output().expect("run glossy")
}

/// An empty folder `name` under cargo's per-target temporary folder.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// stderr's lines without the loader's XDG_RUNTIME_DIR noise of headless machines.
pub fn errors(output: &Output) -> Vec<String> {
    String::from_utf8_lossy(&output.stderr)
        .lines()
        .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
        .map(str::to_owned)
        .collect()
}
