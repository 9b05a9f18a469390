//! The GGX model's behaviour on small scenes (docs/ggx.md): at roughness 0 it is the sharp
//! Fresnel mirror, at grazing incidence its blur streaks along the plane of incidence, and a
//! box standing on the floor keeps a clean contact line.

mod common;

use common::*;
use glam::Vec3;
use glossy_reflect::{GgxMaterial, ReflectionModel};
use glossy_renderer::{Mode, RenderOptions};
use image::RgbaImage;

fn ggx(roughness: f32) -> RenderOptions {
    RenderOptions {
        mode: Mode::Glossy,
        floor_texture: false,
        lit: false,
        ..RenderOptions::default()
    }
    .with_model(ReflectionModel::Ggx(GgxMaterial::with_alpha(roughness)))
}

fn mode(mode: Mode) -> RenderOptions {
    RenderOptions { mode, ..ggx(0.0) }
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn luminance(image: &RgbaImage, x: u32, y: u32) -> f32 {
    let p = image.get_pixel(x, y).0;
    0.2126 * srgb_to_linear(p[0]) + 0.7152 * srgb_to_linear(p[1]) + 0.0722 * srgb_to_linear(p[2])
}

/// Mean FLIP over the floor pixels only (where the two images' reflection-free render is black
/// and the reflection is what differs).
fn flip_over_floor(a: &RgbaImage, b: &RgbaImage, floor: &RgbaImage) -> f32 {
    let (_, map) = flip_map(a, b);
    let values = map.to_vec();
    let mut sum = 0.0;
    let mut count = 0usize;
    for (i, p) in floor.pixels().enumerate() {
        if p.0[0] > 127 {
            sum += values[i];
            count += 1;
        }
    }
    assert!(count > 1000, "the floor covers {count} pixels");
    sum / count as f32
}

#[test]
fn roughness_zero_is_the_fresnel_mirror() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let (ggx_image, report) = render(scene, view, SIZE, &ggx(0.0));
    let (mirror_fresnel, _) = render(scene, view, SIZE, &mode(Mode::MirrorFresnel));
    let mask_options = RenderOptions {
        debug: glossy_renderer::DebugView::StencilMask,
        ..ggx(0.0)
    };
    let (mask, _) = render(scene, view, SIZE, &mask_options);
    // A smooth floor renders the reflection at full resolution.
    assert_eq!(report.reflection.unwrap().reflection_size, SIZE);
    // Both are sharp full-resolution mirrors times the exact Fresnel factor of the view ray,
    // by two code paths: GGX's table interpolated in theta (64 bins) against the peers'
    // table in cos(theta) (64 entries). Each interpolates F to better than 1% over the floor's
    // angles, about one 8-bit code at the brightest reflections, which FLIP rates near 0.005;
    // a reflection off by a texel or a Fresnel factor off by 10% gives more than 0.03.
    let flip = flip_over_floor(&mirror_fresnel, &ggx_image, &mask);
    assert!(
        flip < 0.01,
        "ggx at roughness 0 vs mirror-fresnel: floor FLIP {flip}"
    );
    // And it is a reflection at all: the perfect mirror differs by far more (F < 1).
    let (mirror, _) = render(scene, view, SIZE, &mode(Mode::Mirror));
    let far = flip_over_floor(&mirror, &ggx_image, &mask);
    assert!(
        far > 0.1,
        "ggx at roughness 0 vs the unit mirror: floor FLIP {far}"
    );
}

/// The reflection's light (the image minus the reflection-free one, linear luminance) below
/// `row`, summed over rows (a profile across x) and over columns (a profile along y).
fn profiles_below(image: &RgbaImage, none: &RgbaImage, row: u32) -> (Vec<f64>, Vec<f64>) {
    let mut across = vec![0.0; image.width() as usize];
    let mut along = vec![0.0; image.height() as usize];
    for y in row..image.height() {
        for x in 0..image.width() {
            let w = (luminance(image, x, y) - luminance(none, x, y)).max(0.0) as f64;
            across[x as usize] += w;
            along[y as usize] += w;
        }
    }
    (across, along)
}

/// Interquartile range of a profile in pixels (linear within a pixel): like the lobe table's
/// widths (docs/ggx.md), robust to GGX's long tails, which dominate second moments.
fn iqr(profile: &[f64]) -> f64 {
    let total: f64 = profile.iter().sum();
    let quantile = |q: f64| {
        let mut acc = 0.0;
        for (i, &v) in profile.iter().enumerate() {
            if v > 0.0 && acc + v >= q * total {
                return i as f64 + (q * total - acc) / v;
            }
            acc += v;
        }
        profile.len() as f64
    };
    quantile(0.75) - quantile(0.25)
}

#[test]
fn grazing_blur_streaks_along_the_plane_of_incidence() {
    // A bright bar hanging 1 to 2 m above the floor, 15 m away, seen from 0.4 m above the
    // floor: the floor points that reflect it are seen at 81 to 85 degrees from the normal,
    // about 11 m from the bar, so the lobe's footprint is large (a bar standing on the floor
    // would stay nearly sharp: its floor points are close to it). 0.6 m wide: three texels
    // of the quarter-resolution reflection.
    let bar_min = Vec3::new(-0.3, 1.0, -15.0);
    let bar_max = Vec3::new(0.3, 2.0, -14.9);
    let view = view(Vec3::new(0.0, 0.4, 0.0), Vec3::new(0.0, 0.2, -15.0));
    let scene = box_scene(&[(bar_min, bar_max, [1.0, 1.0, 1.0])], vec![view.clone()]);
    let size = [512, 384];
    let (none, _) = render(&scene, &view, size, &mode(Mode::None));
    let (sharp, _) = render(&scene, &view, size, &mode(Mode::MirrorFresnel));
    let (rough, report) = render(&scene, &view, size, &ggx(0.1));
    assert_eq!(report.reflection.unwrap().reflection_size, [128, 96]);
    // The reflection lies below the horizon (the eye's height on screen).
    let horizon_row = project(&view, size, Vec3::new(0.0, 0.4, -1e4))[1].ceil() as u32;
    let (sharp_x, sharp_y) = profiles_below(&sharp, &none, horizon_row);
    let (rough_x, rough_y) = profiles_below(&rough, &none, horizon_row);
    let (sharp_energy, rough_energy) = (sharp_x.iter().sum::<f64>(), rough_x.iter().sum::<f64>());
    assert!(
        sharp_energy > 10.0 && rough_energy > 0.3 * sharp_energy,
        "reflected light: sharp {sharp_energy}, rough {rough_energy}"
    );
    // The rough floor widens the sharp image by the lobe's footprint: compare the added IQR
    // (in quadrature, as for convolved distributions).
    let added = |rough: f64, sharp: f64| (rough * rough - sharp * sharp).max(0.0).sqrt();
    let across = added(iqr(&rough_x), iqr(&sharp_x));
    let along = added(iqr(&rough_y), iqr(&sharp_y));
    eprintln!(
        "added IQR: along {along:.2} px, across {across:.2} px (sharp image {:.2} x {:.2} px)",
        iqr(&sharp_x),
        iqr(&sharp_y)
    );
    assert!(
        along > 3.0,
        "the rough floor barely blurs: along {along} px"
    );
    assert!(
        along >= 2.0 * across,
        "the streak is not vertical: along {along} px, across {across} px"
    );
}

#[test]
fn a_box_on_the_floor_has_no_halo_at_its_contact() {
    // A grey box on the black floor in front of a bright far wall: a blurred wall reflection
    // that bled into the box's sharp reflection would light the contact line.
    let boxes = [
        (
            Vec3::new(-0.5, 0.0, -4.5),
            Vec3::new(0.5, 1.0, -3.5),
            [0.35, 0.35, 0.35],
        ),
        (
            Vec3::new(-10.0, 0.0, -15.0),
            Vec3::new(10.0, 6.0, -14.5),
            [0.95, 0.95, 0.9],
        ),
    ];
    let view = view(Vec3::new(0.0, 1.2, 1.0), Vec3::new(0.0, 0.3, -4.0));
    let scene = box_scene(&boxes, vec![view.clone()]);
    let size = [256, 192];
    for roughness in [0.05, 0.2] {
        let (image, _) = render(&scene, &view, size, &ggx(roughness));
        let contact = project(&view, size, Vec3::new(0.0, 0.0, -3.5));
        let left = project(&view, size, Vec3::new(-0.4, 0.0, -3.5))[0].ceil() as u32;
        let right = project(&view, size, Vec3::new(0.4, 0.0, -3.5))[0].floor() as u32;
        let row = contact[1].round() as u32;
        assert!(left + 4 < right, "the box is too small on screen");
        for x in left..=right {
            for y in row - 3..=row + 3 {
                let (up, here, down) = (
                    value(&image, x, y - 1),
                    value(&image, x, y),
                    value(&image, x, y + 1),
                );
                assert!(
                    here <= up.max(down) + 1.5 / 255.0,
                    "roughness {roughness}: halo at ({x}, {y}): {here} above {up} and {down}"
                );
            }
        }
    }
}

#[test]
fn odd_sized_reflections_stay_in_place() {
    // Two bright posts standing symmetrically about the camera's axis, far enough that the
    // rough floor fetches deep mip levels: the reflection must stay left-right symmetric. At
    // 300x228 the quarter-resolution reflection is 75x57, odd at every level, where a mip chain
    // of plain 2x2 blocks shifts its content towards the left edge by a texel per level.
    let posts = [
        (
            Vec3::new(-3.0, 0.0, -12.0),
            Vec3::new(-2.0, 4.0, -11.0),
            [1.0, 0.9, 0.7],
        ),
        (
            Vec3::new(2.0, 0.0, -12.0),
            Vec3::new(3.0, 4.0, -11.0),
            [1.0, 0.9, 0.7],
        ),
    ];
    let view = view(Vec3::new(0.0, 1.5, 0.0), Vec3::new(0.0, 0.5, -12.0));
    let scene = box_scene(&posts, vec![view.clone()]);
    let size = [300, 228];
    let (image, report) = render(&scene, &view, size, &ggx(0.2));
    assert_eq!(report.reflection.unwrap().reflection_size, [75, 57]);
    let horizon_row = project(&view, size, Vec3::new(0.0, 1.5, -1e4))[1].ceil() as u32;
    let (mut total, mut asymmetry) = (0.0, 0.0);
    for y in horizon_row..size[1] {
        for x in 0..size[0] / 2 {
            let (left, right) = (
                luminance(&image, x, y),
                luminance(&image, size[0] - 1 - x, y),
            );
            total += (left + right) as f64;
            asymmetry += (left - right).abs() as f64;
        }
    }
    let ratio = asymmetry / total.max(1e-9);
    eprintln!("reflection asymmetry {ratio:.4} of its light");
    assert!(total > 50.0, "the posts barely reflect: {total}");
    // Symmetric content renders symmetric up to rasterisation (0.0003 measured); the drifting
    // chain gave 0.069.
    assert!(
        ratio < 0.02,
        "the reflection is lopsided: {ratio:.4} of its light"
    );
}
