//! `glossy figures --readme`: every picture of the README rendered from today's defaults, so none
//! can go stale. Each picture is one `glossy render` command line ([`PICTURES`]) or one of the
//! paper's figures ([`crate::paper_figures::FIGURES`], rendered at 1280x1024 and reduced to
//! 640x512 as `glossy paper-figures --thumb-dir` does), run in this one process.
//!
//! `crates/cli/tests/readme_pictures.rs` runs it into a temporary folder and compares each
//! picture with the committed one by FLIP, so a default that changes the look fails the tests
//! until the pictures are regenerated (`scripts/figures`, which also makes the pictures of the
//! Bevy example, the viewer and the web page).
//!
//! Pictures that read `../shared` (`--shared`) are skipped with a `note:` line where it is
//! absent.

use crate::args::{Cli, Command, FiguresArgs};
use anyhow::{bail, Context, Result};
use clap::Parser;
use std::path::Path;

/// One README picture rendered by `glossy render`.
pub struct ReadmePicture {
    /// File under the output folder (`docs/images` for the README).
    pub file: &'static str,
    /// `glossy render` flags (without `--size` and `--out`); `{shared}` stands for `--shared`.
    pub args: &'static [&'static str],
}

/// Size of the README's pictures.
pub const PICTURE_SIZE: [u32; 2] = [640, 512];
/// Size the paper's figures are rendered at before being reduced to [`PICTURE_SIZE`].
pub const PAPER_FIGURE_SIZE: [u32; 2] = [1280, 1024];
/// Folder of the paper's figures under the output folder.
pub const PAPER_DIR: &str = "paper";

/// The README's `glossy render` pictures, each from the defaults but for the flags named.
pub const PICTURES: [ReadmePicture; 4] = [
    ReadmePicture {
        file: "cathedral-ggx.png",
        args: &["--view", "paper"],
    },
    ReadmePicture {
        file: "overview-glossy.png",
        args: &["--view", "overview"],
    },
    ReadmePicture {
        file: "gltf-duck-glossy.png",
        args: &[
            "--scene",
            "{shared}/assets/gltf/objects/Duck/glTF-Binary/Duck.glb",
            "--view",
            "default",
        ],
    },
    ReadmePicture {
        file: "gltf-duck-sunset.png",
        args: &[
            "--scene",
            "{shared}/assets/gltf/objects/Duck/glTF-Binary/Duck.glb",
            "--view",
            "default",
            "--environment",
            "{shared}/assets/env/sunset.hdr",
        ],
    },
];

/// Runs `glossy figures --readme`.
pub fn run(args: &FiguresArgs) -> Result<()> {
    refuse_scene_flags(args)?;
    let out = args.out_dir.as_path();
    std::fs::create_dir_all(out.join(PAPER_DIR))
        .with_context(|| format!("cannot create `{}`", out.join(PAPER_DIR).display()))?;
    let shared = args.shared.to_string_lossy();
    let mut written = 0;
    for picture in &PICTURES {
        let picture_args: Vec<String> = picture
            .args
            .iter()
            .map(|a| a.replace("{shared}", &shared))
            .collect();
        // The files it reads from ../shared: the arguments that name one.
        let missing = picture
            .args
            .iter()
            .zip(&picture_args)
            .find(|(raw, path)| raw.starts_with("{shared}") && !Path::new(path).is_file());
        if let Some((_, path)) = missing {
            eprintln!("note: {} skipped: `{path}` is absent", picture.file);
            continue;
        }
        let target = out.join(picture.file);
        let mut argv = vec!["glossy".to_owned(), "render".to_owned()];
        argv.extend(picture_args);
        argv.extend(["--size".to_owned(), size_arg(PICTURE_SIZE)]);
        argv.extend(["--out".to_owned(), target.to_string_lossy().into_owned()]);
        dispatch(&argv).with_context(|| format!("rendering {}", picture.file))?;
        written += 1;
    }
    written += paper_figures(out)?;
    eprintln!(
        "figures: wrote {written} README pictures into {}",
        out.display()
    );
    Ok(())
}

/// The paper's figures, as `glossy paper-figures --thumb-dir OUT/paper` writes them; the
/// full-size renders go to a temporary folder.
fn paper_figures(out: &Path) -> Result<usize> {
    let full = std::env::temp_dir().join(format!("glossy-readme-{}", std::process::id()));
    let argv: Vec<String> = [
        "glossy",
        "paper-figures",
        "--out-dir",
        &full.to_string_lossy(),
        "--thumb-dir",
        &out.join(PAPER_DIR).to_string_lossy(),
        "--size",
        &size_arg(PAPER_FIGURE_SIZE),
        "--thumb-size",
        &size_arg(PICTURE_SIZE),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let result = dispatch(&argv).context("rendering the paper's figures");
    let _ = std::fs::remove_dir_all(&full);
    result.map(|()| crate::paper_figures::FIGURES.len())
}

/// Parses `argv` as a `glossy` command line and runs it (only `render` and `paper-figures`).
fn dispatch(argv: &[String]) -> Result<()> {
    let cli = Cli::try_parse_from(argv)
        .with_context(|| format!("bad picture command line `{}`", argv.join(" ")))?;
    match cli.command {
        Command::Render(args) => crate::render::run(&args),
        Command::PaperFigures(args) => crate::paper_figures::run(&args),
        _ => bail!("a README picture is a render or the paper's figures"),
    }
}

fn size_arg([width, height]: [u32; 2]) -> String {
    format!("{width}x{height}")
}

/// `--readme` renders from the defaults: any scene, view or model flag would be ignored, so it
/// is refused (clap fills defaults, so a flag shows as a difference from a parse without it).
fn refuse_scene_flags(args: &FiguresArgs) -> Result<()> {
    let plain = Cli::try_parse_from(["glossy", "figures", "--out-dir", "."])
        .context("parsing the default flags")?;
    let Command::Figures(plain) = plain.command else {
        bail!("parsing the default flags gave another command");
    };
    if format!("{:?}", plain.scene) != format!("{:?}", args.scene) {
        bail!(
            "--readme renders every README picture from the defaults; it takes only --out-dir \
             and --shared, no scene, view or model flags"
        );
    }
    Ok(())
}
