//! The `minimal_floor` example, run in this test's process (so in the debug profile under a
//! plain `cargo test`, with wgpu's debug labels on, where Mesa 22's lavapipe used to segfault):
//!
//! - its image matches the golden `tests/golden/minimal_floor.png` by FLIP (re-bless only
//!   deliberately: `UPDATE_GOLDEN=1 cargo test --workspace --test minimal_floor golden`);
//! - the depth floor mask agrees with the stencil mask;
//! - MSAA 4 antialiases the reflection's edges (the floor mask's) better than MSAA 1;
//! - a stencil mask on one bit, and a reflection format override, change nothing or little;
//!   a bad sample count is an error, not a wgpu panic.
//!
//! On failure the images go to `target/golden-failures/`.

#[allow(dead_code)]
#[path = "support/golden.rs"]
mod golden;
#[allow(dead_code)]
#[path = "../examples/minimal_floor.rs"]
mod minimal_floor;

use glossy_reflect::{FloorMask, StencilMask};
use golden::{check_golden, failure_dir, flip_mean};
use image::RgbaImage;
use minimal_floor::Options;

const SIZE: [u32; 2] = [256, 192];

fn options(size: [u32; 2]) -> Options {
    Options {
        out: String::new(),
        size,
        msaa: 1,
        mask: FloorMask::default(),
        reflector: true,
        sky: false,
        reflection_format: None,
        eye_height: minimal_floor::EYE_HEIGHT_M,
        fit_eye_height: None,
    }
}

fn render(options: &Options) -> RgbaImage {
    minimal_floor::render(options).unwrap_or_else(|e| panic!("minimal_floor: {e:#}"))
}

#[test]
fn golden() {
    let actual = render(&options(SIZE));
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/minimal_floor.png");
    // Lavapipe renders it bit-exactly run to run; another rasteriser differs at edges.
    let mean = check_golden("minimal_floor", &path, &actual, 0.01);
    eprintln!("minimal_floor golden: mean FLIP {mean:.5}");
}

/// The depth mask adds the reflection where the main pass's depth lies on the plane. It can
/// only differ from the stencil mask on surfaces within the tolerance of the floor: the boxes'
/// bottom rows. The boxes stand about 7 m from the eye, where the tolerance of
/// [`FloorMask::DEPTH`] is 1 cm + 7 x 5 mm = 4.5 cm and a row of pixels 3.3 cm (50 degrees over
/// 192 rows), so one or two rows along bottom edges about 100 pixels long in all: at most some
/// 200 of the 49152 pixels. Were all of them completely different (FLIP 1), the mean FLIP would
/// be 0.0041: the bound is 0.004 (measured: 0.0020 at MSAA 1, 0.0021 at MSAA 4; since the mask
/// also tests the surface's orientation, 0.00048 and 0.00056).
#[test]
fn depth_mask_agrees_with_stencil_mask() {
    for msaa in [1, 4] {
        let stencil = render(&Options {
            msaa,
            ..options(SIZE)
        });
        let depth = render(&Options {
            msaa,
            mask: FloorMask::DEPTH,
            ..options(SIZE)
        });
        let mean = flip_mean(&stencil, &depth);
        let differing = stencil
            .pixels()
            .zip(depth.pixels())
            .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 2))
            .count();
        eprintln!("msaa {msaa}: depth vs stencil mask: mean FLIP {mean:.5}, {differing} pixels differ by more than 2/255");
        if mean > 0.004 {
            let dir = failure_dir();
            stencil
                .save(dir.join(format!("minimal_floor-stencil-msaa{msaa}.png")))
                .ok();
            depth
                .save(dir.join(format!("minimal_floor-depth-msaa{msaa}.png")))
                .ok();
            panic!("msaa {msaa}: depth mask differs from stencil mask by mean FLIP {mean}");
        }
    }
}

/// The depth mask's seam (issue 22): where a box stands on the floor, its bottom rows lie
/// within the mask's tolerance of the plane, and the depth mask used to add the reflection
/// there too, brightening them by about 18%. The mask now also requires the surface to face
/// along the plane's normal (its normal rebuilt from the depth of its neighbours), so the
/// boxes' sides get nothing. Counted here: pixels the depth mask makes more than 5% brighter
/// (linear) than the stencil mask, at 512x384 where the seam was 3 rows high.
#[test]
fn the_depth_mask_adds_nothing_at_the_foot_of_the_boxes() {
    let size = [512, 384];
    for msaa in [1, 4] {
        let stencil = render(&Options {
            msaa,
            ..options(size)
        });
        let depth = render(&Options {
            msaa,
            mask: FloorMask::DEPTH,
            ..options(size)
        });
        let luminance = |p: &image::Rgba<u8>| p.0[..3].iter().map(|&v| linear(v)).sum::<f32>();
        let brighter = stencil
            .pixels()
            .zip(depth.pixels())
            .filter(|(s, d)| luminance(d) > 1.05 * luminance(s) + 1e-3)
            .count();
        eprintln!("msaa {msaa}: {brighter} pixels brighter by more than 5% under the depth mask");
        if brighter > SEAM_PIXELS_MAX {
            let dir = failure_dir();
            stencil
                .save(dir.join(format!("seam-stencil-msaa{msaa}.png")))
                .ok();
            depth
                .save(dir.join(format!("seam-depth-msaa{msaa}.png")))
                .ok();
            panic!("msaa {msaa}: the depth mask brightens {brighter} pixels (at most {SEAM_PIXELS_MAX})");
        }
    }
}

/// Pixels the depth mask may brighten. Before the fix: 434 at MSAA 1 (the boxes' bottom rows).
/// After it: 0 at MSAA 1, and 1 at MSAA 4, where a sample's orientation is rebuilt from the
/// same sample of the neighbouring pixels, which across a silhouette can belong to the other
/// surface. A few such silhouette pixels are allowed, not a row.
const SEAM_PIXELS_MAX: usize = 4;

fn linear(v: u8) -> f32 {
    let c = f32::from(v) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// What the reflection adds, per pixel, in linear green (the sky is white, so any channel
/// would do): the image with the white sky reflected minus the image without the reflector.
fn added(options: &Options) -> Vec<f32> {
    let with = render(&Options {
        sky: true,
        ..options.clone()
    });
    let without = render(&Options {
        reflector: false,
        ..options.clone()
    });
    with.pixels()
        .zip(without.pixels())
        .map(|(a, b)| linear(a.0[1]) - linear(b.0[1]))
        .collect()
}

/// The reflection's edges are the floor mask's: where the boxes stand in front of the floor
/// and along the horizon. With a white sky reflected, what the composite adds is the lobe's
/// albedo (smooth) times the mask's coverage. The reference is the same at 4x the size per
/// axis without MSAA, averaged over 4x4 pixels: 16 coverage levels per pixel. The measure is
/// the mean absolute difference from that reference over the edge pixels (those whose
/// reference lies between 10% and 90% of the largest value in their 3x3 neighbourhood): the
/// aliasing. MSAA 1 can only be all or nothing there; MSAA 4 has 5 levels.
#[test]
fn msaa_4_aliases_reflected_edges_less_than_msaa_1() {
    let big = [SIZE[0] * 4, SIZE[1] * 4];
    let fine = added(&options(big));
    let (w, h) = (SIZE[0] as usize, SIZE[1] as usize);
    let mut reference = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0.0;
            for j in 0..4 {
                for i in 0..4 {
                    sum += fine[(4 * y + j) * 4 * w + 4 * x + i];
                }
            }
            reference[y * w + x] = sum / 16.0;
        }
    }
    let mut edges = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let mut local_max = 0.0f32;
            for j in 0..3 {
                for i in 0..3 {
                    local_max = local_max.max(reference[(y + j - 1) * w + x + i - 1]);
                }
            }
            let r = reference[y * w + x];
            if local_max > 0.02 && r > 0.1 * local_max && r < 0.9 * local_max {
                edges.push(y * w + x);
            }
        }
    }
    assert!(edges.len() > 100, "only {} edge pixels", edges.len());
    let aliasing = |msaa: u32| {
        let added = added(&Options {
            msaa,
            ..options(SIZE)
        });
        edges
            .iter()
            .map(|&i| (added[i] - reference[i]).abs())
            .sum::<f32>()
            / edges.len() as f32
    };
    let (one, four) = (aliasing(1), aliasing(4));
    eprintln!(
        "reflected edges ({} pixels): mean |error| against 16x supersampling: MSAA 1 {one:.5}, MSAA 4 {four:.5} ({:.0}%)",
        edges.len(),
        100.0 * four / one
    );
    assert!(
        four < 0.6 * one,
        "MSAA 4 {four} not clearly below MSAA 1 {one}"
    );
}

/// An engine that gives the reflector one stencil bit gets the same image.
#[test]
fn a_one_bit_stencil_mask_gives_the_same_image() {
    let default = render(&options(SIZE));
    let one_bit = render(&Options {
        mask: FloorMask::Stencil(StencilMask {
            reference: 0x80,
            read_mask: 0x80,
            write_mask: 0x80,
        }),
        ..options(SIZE)
    });
    assert_eq!(flip_mean(&default, &one_bit), 0.0);
}

/// Rgba16Float instead of the device's Rgba32Float: the GGX model's few passes barely drift.
#[test]
fn the_reflection_format_can_be_overridden() {
    let default = render(&options(SIZE));
    let half = render(&Options {
        reflection_format: Some(wgpu::TextureFormat::Rgba16Float),
        ..options(SIZE)
    });
    let mean = flip_mean(&default, &half);
    eprintln!("Rgba16Float reflection: mean FLIP {mean:.5} against the default");
    assert!(mean < 0.005, "mean FLIP {mean}");
}

#[test]
fn a_bad_sample_count_is_an_error() {
    let error = minimal_floor::render(&Options {
        msaa: 3,
        ..options(SIZE)
    })
    .err()
    .map(|e| format!("{e:#}"));
    assert_eq!(
        error.as_deref(),
        Some("sample count 3 is not 1, 2, 4, 8 or 16")
    );
}
