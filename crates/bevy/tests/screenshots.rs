//! The plugin's screenshots on lavapipe (or any adapter): the reflection changes the floor and
//! nothing else, the marker's mirror image lands where the camera and the plane put it, two
//! cameras each get their own reflection, and MSAA 4 antialiases the reflected objects' edges
//! better than MSAA 1.
//!
//! Failing tests write their images to `target/glossy-bevy-tests/` (ignored by git).

use bevy::camera::CameraProjection;
use bevy::math::{UVec2, Vec3, Vec4Swizzles};
use bevy::prelude::Transform;
use glossy_bevy::demo::{self, DemoOptions, MARKER_WORLD};
use image::RgbaImage;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

/// Small, as golden images are: the tests render about ten frames each on the CPU.
const SIZE: UVec2 = UVec2::new(320, 240);
/// A channel difference (of 255) below which two renders count as equal: lavapipe renders the
/// same frame identically, so this only absorbs the resolve's rounding.
const EQUAL_TOLERANCE: u8 = 2;

fn options() -> DemoOptions {
    DemoOptions {
        size: SIZE,
        roughness: 0.03,
        ..DemoOptions::default()
    }
}

/// Renders once per distinct options, one app at a time (Bevy's task pools are global).
fn render(options: &DemoOptions) -> RgbaImage {
    static CACHE: OnceLock<Mutex<HashMap<String, RgbaImage>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    let mut cache = cache.lock().unwrap_or_else(|e| e.into_inner());
    let key = format!("{options:?}");
    cache
        .entry(key)
        .or_insert_with(|| demo::render(options).expect("headless render"))
        .clone()
}

fn output_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/glossy-bevy-tests");
    std::fs::create_dir_all(&dir).expect("test output folder");
    dir
}

fn save(name: &str, image: &RgbaImage) -> PathBuf {
    let path = output_dir().join(name);
    image.save(&path).expect("write test image");
    path
}

fn max_channel_diff(a: &image::Rgba<u8>, b: &image::Rgba<u8>) -> u8 {
    (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0)
}

/// How far from a visible floor pixel an object pixel may receive the reflection: the depth
/// mask (`FloorMask::DEPTH`) takes every surface within 1 cm + 5 mm per metre of the plane for
/// floor, so the bottoms of the objects standing on it, for a few pixels above their contact
/// lines, get it too.
const CONTACT_BAND_PX: u32 = 3;

/// Distance in pixels (Chebyshev) from `(x, y)` to the nearest floor pixel, up to
/// `CONTACT_BAND_PX + 1`.
fn distance_to_floor(floor: &[bool], x: u32, y: u32) -> u32 {
    let r = CONTACT_BAND_PX as i64 + 1;
    let mut best = CONTACT_BAND_PX + 1;
    for dy in -r..=r {
        for dx in -r..=r {
            let (px, py) = (x as i64 + dx, y as i64 + dy);
            if px < 0 || py < 0 || px >= SIZE.x as i64 || py >= SIZE.y as i64 {
                continue;
            }
            if floor[(py * SIZE.x as i64 + px) as usize] {
                best = best.min(dx.unsigned_abs().max(dy.unsigned_abs()) as u32);
            }
        }
    }
    best
}

/// Pixels where the floor is visible: the floor drawn flat magenta against the normal render.
fn floor_mask(base: &DemoOptions, off: &RgbaImage) -> Vec<bool> {
    let mask = render(&DemoOptions {
        floor_mask: true,
        reflector: false,
        ..base.clone()
    });
    off.pixels()
        .zip(mask.pixels())
        .map(|(a, b)| max_channel_diff(a, b) > EQUAL_TOLERANCE)
        .collect()
}

#[test]
fn reflection_changes_only_the_floor() {
    let base = options();
    let on = render(&base);
    let off = render(&DemoOptions {
        reflector: false,
        ..base.clone()
    });
    let floor = floor_mask(&base, &off);
    let floor_pixels = floor.iter().filter(|f| **f).count();
    let mut outside = 0;
    let mut inside = 0;
    let mut far_outside = 0;
    let mut diff = RgbaImage::new(SIZE.x, SIZE.y);
    for (i, ((a, b), on_floor)) in on.pixels().zip(off.pixels()).zip(&floor).enumerate() {
        let d = max_channel_diff(a, b);
        let (x, y) = (i as u32 % SIZE.x, i as u32 / SIZE.x);
        let shade = if *on_floor { 60 } else { 0 };
        diff.put_pixel(x, y, image::Rgba([d.saturating_mul(8), shade, 0, 255]));
        if d > EQUAL_TOLERANCE {
            if *on_floor {
                inside += 1;
            } else {
                outside += 1;
                if distance_to_floor(&floor, x, y) > CONTACT_BAND_PX {
                    far_outside += 1;
                }
            }
        }
    }
    let report = || {
        save("only_floor_on.png", &on);
        save("only_floor_off.png", &off);
        save("only_floor_diff.png", &diff)
    };
    println!(
        "floor {floor_pixels} px, changed on the floor {inside} px, changed elsewhere {outside} px \
         ({far_outside} of them more than {CONTACT_BAND_PX} px from the floor)"
    );
    assert!(
        floor_pixels > (SIZE.x * SIZE.y / 5) as usize,
        "the floor covers only {floor_pixels} px (see {})",
        report().display()
    );
    assert_eq!(
        far_outside,
        0,
        "the reflection changed {far_outside} px off the floor and away from its contact lines \
         (see {})",
        report().display()
    );
    // The boxes, the bottle and the marker stand on a fifth of the floor at most; their
    // reflection must show on at least a tenth of it.
    assert!(
        inside * 10 >= floor_pixels,
        "the reflection changed only {inside} of {floor_pixels} floor px (see {})",
        report().display()
    );
}

/// Where the camera sees a world point, in pixels (x right, y down), from Bevy's camera maths
/// (not the plugin's).
fn project(world: Vec3) -> [f32; 2] {
    let (eye, target) = demo::camera_pose(0);
    let view_from_world = Transform::from_translation(eye)
        .looking_at(target, Vec3::Y)
        .to_matrix()
        .inverse();
    let clip =
        demo::camera_projection(SIZE).get_clip_from_view() * view_from_world * world.extend(1.0);
    let ndc = clip.xy() / clip.w;
    [
        (ndc.x * 0.5 + 0.5) * SIZE.x as f32,
        (0.5 - ndc.y * 0.5) * SIZE.y as f32,
    ]
}

#[test]
fn marker_mirror_image_lands_within_two_pixels() {
    // A nearly sharp floor: the GGX lobe's streak would otherwise pull the centroid towards
    // the eye.
    let base = DemoOptions {
        roughness: 0.01,
        ..options()
    };
    let on = render(&base);
    let off = render(&DemoOptions {
        reflector: false,
        ..base.clone()
    });
    let without = |reflector| {
        render(&DemoOptions {
            reflector,
            marker: false,
            ..base.clone()
        })
    };
    let (on_without, off_without) = (without(true), without(false));
    // What the marker adds with the reflection, less what it adds without: its mirror image
    // alone (the box's texture is green too, so the reflection's green alone would not do).
    let mut sum = [0.0f64; 2];
    let mut weight = 0.0f64;
    for (x, y, a) in on.enumerate_pixels() {
        let (b, c, e) = (
            on_without.get_pixel(x, y),
            off.get_pixel(x, y),
            off_without.get_pixel(x, y),
        );
        let d =
            |k: usize| (f64::from(a[k]) - f64::from(b[k])) - (f64::from(c[k]) - f64::from(e[k]));
        let green = d(1) - d(0).max(d(2)).max(0.0);
        if green > 12.0 {
            sum[0] += (f64::from(x) + 0.5) * green;
            sum[1] += (f64::from(y) + 0.5) * green;
            weight += green;
        }
    }
    let mirrored = Vec3::new(MARKER_WORLD.x, -MARKER_WORLD.y, MARKER_WORLD.z);
    let expected = project(mirrored);
    let direct = project(MARKER_WORLD);
    assert!(
        weight > 0.0,
        "no mirror image of the marker found (expected at {expected:?}; see {})",
        save("marker_on.png", &on).display()
    );
    let found = [sum[0] / weight, sum[1] / weight];
    let error = ((found[0] - f64::from(expected[0])).powi(2)
        + (found[1] - f64::from(expected[1])).powi(2))
    .sqrt();
    println!(
        "marker at {direct:?}, its mirror image expected at {expected:?}, found at {found:?}: {error:.2} px off"
    );
    assert!(
        error <= 2.0,
        "the marker's mirror image is {error:.2} px from where it should be \
         (expected {expected:?}, found {found:?}; see {})",
        save("marker_on.png", &on).display()
    );
}

#[test]
fn two_cameras_each_get_their_own_reflection() {
    let single = render(&options());
    let both = render(&DemoOptions {
        cameras: 2,
        ..options()
    });
    let both_off = render(&DemoOptions {
        cameras: 2,
        reflector: false,
        ..options()
    });
    let mut left_differs = 0;
    let mut right_reflects = 0;
    for (x, y, a) in both.enumerate_pixels() {
        if x < SIZE.x {
            if max_channel_diff(a, single.get_pixel(x, y)) > EQUAL_TOLERANCE {
                left_differs += 1;
            }
        } else if max_channel_diff(a, both_off.get_pixel(x, y)) > EQUAL_TOLERANCE {
            right_reflects += 1;
        }
    }
    println!("left camera: {left_differs} px differ from one camera alone; right camera: {right_reflects} px reflect");
    assert_eq!(
        left_differs,
        0,
        "the first camera's picture changed with a second camera (see {})",
        save("two_cameras.png", &both).display()
    );
    assert!(
        right_reflects > (SIZE.x * SIZE.y / 50) as usize,
        "the second camera shows only {right_reflects} reflected px (see {})",
        save("two_cameras.png", &both).display()
    );
}

/// What the reflection adds to each pixel of a render of `options`, in linear light (the mean
/// of the three channels, sRGB decoded): the render with the plugin minus the one without.
fn added(options: &DemoOptions) -> Vec<f32> {
    let linear = |v: u8| {
        let c = f32::from(v) / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let on = render(options);
    let off = render(&DemoOptions {
        reflector: false,
        ..options.clone()
    });
    on.pixels()
        .zip(off.pixels())
        .map(|(a, b)| (0..3).map(|c| linear(a[c]) - linear(b[c])).sum::<f32>() / 3.0)
        .collect()
}

/// The edges of the reflection itself: the reflected objects' silhouettes on the floor, away
/// from the floor's own edges (where the composite's mask, not the mirrored image, makes the
/// edge). The floor is a sharp mirror (roughness 0, the reflection at full resolution), so the
/// edges stay as sharp as the mirrored camera renders them, and the objects are the primitive
/// shapes, unlit in flat colours: MSAA antialiases geometry, not textures or shading, which
/// the glTF models would add to the edges' error at either sample count.
///
/// The reference is the same scene at 4x the size per axis without MSAA, averaged over 4x4
/// pixels: 16 samples per pixel, in a regular grid. The edge pixels are those whose reference
/// lies between 10% and 90% of the largest in its 3x3 neighbourhood, and whose 5x5
/// neighbourhood is all floor. The measure, the aliasing, is the mean absolute difference from
/// the reference over them. MSAA 1 gives each pixel all or nothing there, MSAA 4 five levels:
/// rounding a coverage at a random offset to the nearest of n + 1 levels errs by 1/(4n) of the
/// edge's contrast on average, a quarter as much for 4 as for 1, plus what both share (MSAA
/// resolves before tone mapping, the reference after; the sample patterns differ): below 0.6
/// of MSAA 1 is clearly less. Measured: MSAA 1 0.0212, MSAA 4 0.0044 (21%) over 178 edge px;
/// with the mirrored camera without MSAA, as before, both 0.0212 (100%).
#[test]
fn msaa_4_aliases_reflected_edges_less_than_msaa_1() {
    const SMALL: UVec2 = UVec2::new(256, 192);
    let base = DemoOptions {
        size: SMALL,
        roughness: 0.0,
        msaa: 1,
        flat_shapes: true,
        ..options()
    };
    let fine = added(&DemoOptions {
        size: SMALL * 4,
        ..base.clone()
    });
    let (w, h) = (SMALL.x as usize, SMALL.y as usize);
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
    // The floor: the floor drawn flat magenta against the render without the plugin.
    let off = render(&DemoOptions {
        reflector: false,
        ..base.clone()
    });
    let magenta = render(&DemoOptions {
        floor_mask: true,
        reflector: false,
        ..base.clone()
    });
    let floor: Vec<bool> = off
        .pixels()
        .zip(magenta.pixels())
        .map(|(a, b)| max_channel_diff(a, b) > EQUAL_TOLERANCE)
        .collect();
    let around = |x: usize, y: usize, r: usize, f: &mut dyn FnMut(usize)| {
        for j in y - r..=y + r {
            for i in x - r..=x + r {
                f(j * w + i);
            }
        }
    };
    let mut edges = Vec::new();
    for y in 2..h - 2 {
        for x in 2..w - 2 {
            let mut all_floor = true;
            around(x, y, 2, &mut |i| all_floor &= floor[i]);
            let mut local_max = 0.0f32;
            around(x, y, 1, &mut |i| local_max = local_max.max(reference[i]));
            let r = reference[y * w + x];
            if all_floor && local_max > 0.01 && r > 0.1 * local_max && r < 0.9 * local_max {
                edges.push(y * w + x);
            }
        }
    }
    assert!(
        edges.len() > 100,
        "only {} reflected edge pixels (see {})",
        edges.len(),
        save(
            "msaa_reference_on.png",
            &render(&DemoOptions {
                size: SMALL * 4,
                ..base.clone()
            })
        )
        .display()
    );
    let aliasing = |msaa: u32| {
        let added = added(&DemoOptions {
            msaa,
            ..base.clone()
        });
        edges
            .iter()
            .map(|&i| (added[i] - reference[i]).abs())
            .sum::<f32>()
            / edges.len() as f32
    };
    let (one, four) = (aliasing(1), aliasing(4));
    println!(
        "reflected edges ({} px): mean |error| against 16 samples per pixel: MSAA 1 {one:.5}, \
         MSAA 4 {four:.5} ({:.0}%)",
        edges.len(),
        100.0 * four / one
    );
    assert!(
        four < 0.6 * one,
        "MSAA 4 {four} is not clearly below MSAA 1 {one} (see {})",
        save(
            "msaa4_on.png",
            &render(&DemoOptions {
                msaa: 4,
                ..base.clone()
            })
        )
        .display()
    );
}
