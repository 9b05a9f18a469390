//! A glTF scene on a glossy floor, with Bevy's PBR materials, MSAA, an HDR camera and tone
//! mapping, rendered headless to a PNG (no window, no display: it runs on lavapipe):
//!
//! ```text
//! cargo run -p glossy-bevy --example floor -- [--frames N] [--screenshot F.png]
//!     [--reflector on|off] [--size WxH] [--msaa 1|2|4|8] [--roughness R] [--cameras 1|2]
//! ```
//!
//! The models are the shared glTF test assets (`../shared/assets/gltf` from the repository
//! root) loaded by Bevy's glTF loader; without them it says so and uses primitive shapes.

use anyhow::{bail, Context};
use bevy::math::UVec2;
use clap::Parser;
use glossy_bevy::demo::{self, DemoOptions};
use std::path::PathBuf;

/// Render the glossy-bevy demo scene headless.
#[derive(Parser, Debug)]
struct Args {
    /// Frames to render once the scene has loaded, before the screenshot.
    #[arg(long, default_value_t = demo::DEFAULT_FRAMES)]
    frames: u32,
    /// Where the PNG goes.
    #[arg(long, default_value = "glossy-bevy-floor.png")]
    screenshot: PathBuf,
    /// Whether the glossy reflection is on.
    #[arg(long, default_value = "on", value_parser = ["on", "off"])]
    reflector: String,
    /// Image size per camera, WIDTHxHEIGHT.
    #[arg(long, default_value = "960x540")]
    size: String,
    /// MSAA samples.
    #[arg(long, default_value_t = 4)]
    msaa: u32,
    /// GGX roughness of the floor.
    #[arg(long, default_value_t = 0.08)]
    roughness: f32,
    /// Cameras, side by side in the PNG.
    #[arg(long, default_value_t = 1)]
    cameras: u32,
    /// Folder of the glTF models (default: the shared test assets).
    #[arg(long)]
    gltf_dir: Option<PathBuf>,
}

fn parse_size(text: &str) -> anyhow::Result<UVec2> {
    let Some((w, h)) = text.split_once('x') else {
        bail!("size {text:?} is not WIDTHxHEIGHT");
    };
    let parse = |v: &str| v.parse::<u32>().with_context(|| format!("size {text:?}"));
    Ok(UVec2::new(parse(w)?, parse(h)?))
}

fn run(args: Args) -> anyhow::Result<()> {
    let options = DemoOptions {
        size: parse_size(&args.size)?,
        frames: args.frames,
        reflector: args.reflector == "on",
        msaa: args.msaa,
        roughness: args.roughness,
        cameras: args.cameras,
        floor_mask: false,
        gltf_dir: Some(args.gltf_dir.unwrap_or_else(demo::default_gltf_dir)),
        marker: true,
        flat_shapes: false,
        logging: true,
    };
    let image = demo::render(&options)?;
    image
        .save(&args.screenshot)
        .with_context(|| format!("cannot write {}", args.screenshot.display()))?;
    println!("wrote {}", args.screenshot.display());
    Ok(())
}

fn main() {
    if let Err(error) = run(Args::parse()) {
        eprintln!("error: {error:#}");
        std::process::exit(1);
    }
}
