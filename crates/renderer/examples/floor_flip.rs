//! Compares two renders of one view on the floor and off it, for the reflection LOD's figures
//! (docs/benchmarks.md, "Reflection LOD"): the mean FLIP inside a stencil-mask image
//! (`glossy render --debug-view stencil-mask`) and the pixels that differ outside it.
//!
//!   cargo run -p glossy-renderer --example floor_flip -- OFF.png AUTO.png MASK.png

use image::RgbaImage;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [reference, test, mask] = args.as_slice() else {
        anyhow::bail!("usage: floor_flip REFERENCE.png TEST.png MASK.png");
    };
    let open = |path: &str| -> anyhow::Result<RgbaImage> {
        Ok(image::open(path)
            .map_err(|e| anyhow::anyhow!("{path}: {e}"))?
            .to_rgba8())
    };
    let (reference, test, mask) = (open(reference)?, open(test)?, open(mask)?);
    let same_size =
        reference.dimensions() == test.dimensions() && reference.dimensions() == mask.dimensions();
    if !same_size {
        anyhow::bail!("the three images must have one size");
    }
    let rgb = |im: &RgbaImage| {
        let data: Vec<u8> = im.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
        nv_flip::FlipImageRgb8::with_data(im.width(), im.height(), &data)
    };
    let map = nv_flip::flip(
        rgb(&reference),
        rgb(&test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let values = map.to_vec();
    let (mut sum, mut floor, mut off_floor) = (0.0f64, 0usize, 0usize);
    for (i, ((m, a), b)) in mask
        .pixels()
        .zip(reference.pixels())
        .zip(test.pixels())
        .enumerate()
    {
        if m.0[0] > 127 {
            sum += f64::from(values[i]);
            floor += 1;
        } else if a != b {
            off_floor += 1;
        }
    }
    println!(
        "floor FLIP {:.4} over {floor} pixels; {off_floor} pixels differ off the floor",
        sum / floor.max(1) as f64
    );
    Ok(())
}
