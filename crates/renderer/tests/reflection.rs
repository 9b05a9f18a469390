//! Behaviour of the reflection on lavapipe (or whatever adapter exists): where the mirror image
//! lands, what it may touch, how blurry and how faded it is.

mod common;

use common::*;
use glam::Vec3;
use glossy_reflect::{Attenuation, ClipMethod, PaperModel, PlaneOrientation};
use glossy_renderer::{DebugView, Mode, RenderOptions};
use image::RgbaImage;

fn options(mode: Mode) -> RenderOptions {
    RenderOptions {
        mode,
        ..RenderOptions::default()
    }
}

fn glossy(attenuation: Attenuation) -> RenderOptions {
    RenderOptions {
        mode: Mode::Glossy,
        paper: PaperModel {
            attenuation,
            ..PaperModel::default()
        },
        floor_texture: false,
        ..RenderOptions::default()
    }
}

fn planes(count: u32) -> Attenuation {
    Attenuation::Planes {
        count,
        orientation: PlaneOrientation::Tilted,
    }
}

fn mask_of(scene: &glossy_scene::Scene, view: &glossy_scene::NamedView) -> RgbaImage {
    let opts = RenderOptions {
        debug: DebugView::StencilMask,
        ..RenderOptions::default()
    };
    render(scene, view, SIZE, &opts).0
}

#[test]
fn none_and_mirror_differ_only_inside_the_floor_mask() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let mask = mask_of(scene, view);
    let (none, _) = render(scene, view, SIZE, &options(Mode::None));
    let (mirror, _) = render(scene, view, SIZE, &options(Mode::Mirror));
    let inside = mask.pixels().filter(|p| p.0[0] > 127).count();
    assert!(
        inside > (SIZE[0] * SIZE[1] / 10) as usize,
        "the mask covers only {inside} pixels"
    );
    let (mut outside_diff, mut inside_diff) = (0, 0);
    for (x, y, m) in mask.enumerate_pixels() {
        let differs = none.get_pixel(x, y) != mirror.get_pixel(x, y);
        match (m.0[0] > 127, differs) {
            (false, true) => outside_diff += 1,
            (true, true) => inside_diff += 1,
            _ => {}
        }
    }
    assert_eq!(outside_diff, 0, "pixels outside the mask changed");
    assert!(
        inside_diff > inside / 2,
        "the mirror changed only {inside_diff} of {inside} floor pixels"
    );
}

#[test]
fn a_marker_appears_mirrored_at_its_projected_position() {
    let center = Vec3::new(0.8, 0.9, -6.0);
    let half = Vec3::splat(0.08);
    let view = view(Vec3::new(0.0, 1.65, 0.0), Vec3::new(0.3, 0.3, -6.0));
    let scene = box_scene(
        &[(center - half, center + half, [1.0; 3])],
        vec![view.clone()],
    );
    for clip_method in [ClipMethod::ClipDistance, ClipMethod::ObliqueNearPlane] {
        let opts = RenderOptions {
            clip_method,
            ..options(Mode::Mirror)
        };
        let (image, _) = render(&scene, &view, SIZE, &opts);
        let expected = project(&view, SIZE, mirrored(center));
        let direct = project(&view, SIZE, center);
        assert!(
            (expected[1] - direct[1]).abs() > 20.0,
            "test setup: marker and image overlap"
        );
        let found = bright_centroid(&image, expected, 12.0, 0.5).unwrap_or_else(|| {
            image.save(failure_dir().join("marker.png")).ok();
            panic!("{clip_method:?}: no mirrored marker near {expected:?}")
        });
        let error = (found[0] - expected[0]).hypot(found[1] - expected[1]);
        assert!(
            error <= 2.0,
            "{clip_method:?}: mirrored marker at {found:?}, expected {expected:?} ({error:.2} px)"
        );
    }
}

#[test]
fn geometry_below_the_floor_is_clipped_from_the_reflection() {
    // A green box standing on the floor continues below it as a red box: the red part is hidden
    // by the floor in the main pass and must not show up, mirrored, in the reflection.
    let view = view(Vec3::new(0.0, 1.65, 0.0), Vec3::new(0.0, 0.4, -6.0));
    let scene = box_scene(
        &[
            (
                Vec3::new(-0.5, 0.0, -6.5),
                Vec3::new(0.5, 0.6, -5.5),
                [0.0, 1.0, 0.0],
            ),
            (
                Vec3::new(-0.5, -1.5, -6.5),
                Vec3::new(0.5, 0.0, -5.5),
                [1.0, 0.0, 0.0],
            ),
        ],
        vec![view.clone()],
    );
    for clip_method in [ClipMethod::ClipDistance, ClipMethod::ObliqueNearPlane] {
        for mode in [Mode::Mirror, Mode::Glossy] {
            let opts = RenderOptions {
                clip_method,
                paper: PaperModel {
                    attenuation: Attenuation::Off,
                    ..PaperModel::default()
                },
                ..options(mode)
            };
            let (image, _) = render(&scene, &view, SIZE, &opts);
            let red = image
                .pixels()
                .filter(|p| p.0[0] > 60 && u16::from(p.0[0]) > 2 * u16::from(p.0[1].max(p.0[2])))
                .count();
            let green = image
                .pixels()
                .filter(|p| p.0[1] > 60 && p.0[0] < 30)
                .count();
            if red > 0 {
                image.save(failure_dir().join("clipped.png")).ok();
            }
            assert_eq!(
                red, 0,
                "{clip_method:?} {mode:?}: geometry below the floor reflected"
            );
            assert!(
                green > 200,
                "{clip_method:?} {mode:?}: the box and its reflection are missing"
            );
        }
    }
}

/// Mean squared Laplacian over the mask, relative to the mean squared value there: a
/// brightness-independent measure of high-frequency content.
fn high_frequency(image: &RgbaImage, mask: &RgbaImage) -> f64 {
    let (w, h) = image.dimensions();
    let (mut hf, mut energy) = (0.0f64, 0.0f64);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let inside = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .all(|&(dx, dy)| {
                    mask.get_pixel((x as i32 + dx) as u32, (y as i32 + dy) as u32)
                        .0[0]
                        > 127
                });
            if !inside {
                continue;
            }
            let v = |dx: i32, dy: i32| {
                f64::from(value(image, (x as i32 + dx) as u32, (y as i32 + dy) as u32))
            };
            let lap = 4.0 * v(0, 0) - v(1, 0) - v(-1, 0) - v(0, 1) - v(0, -1);
            hf += lap * lap;
            energy += v(0, 0) * v(0, 0);
        }
    }
    hf / energy.max(1e-12)
}

#[test]
fn glossy_is_blurrier_than_the_mirror_on_the_floor() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let mask = mask_of(scene, view);
    let mirror = RenderOptions {
        floor_texture: false,
        ..options(Mode::Mirror)
    };
    let (mirror_image, _) = render(scene, view, SIZE, &mirror);
    for attenuation in [Attenuation::Off, planes(64)] {
        let (glossy_image, _) = render(scene, view, SIZE, &glossy(attenuation));
        let (m, g) = (
            high_frequency(&mirror_image, &mask),
            high_frequency(&glossy_image, &mask),
        );
        assert!(
            g < 0.5 * m,
            "{attenuation:?}: relative high-frequency energy glossy {g:.5} vs mirror {m:.5}"
        );
    }
}

/// Mean value of the reflection of a white object over a small window around `p_world`'s image.
fn reflection_at(image: &RgbaImage, view: &glossy_scene::NamedView, p_world: Vec3) -> f32 {
    let [px, py] = project(view, SIZE, mirrored(p_world));
    let (mut sum, mut n) = (0.0, 0.0);
    for y in (py as i32 - 1)..=(py as i32 + 1) {
        for x in (px as i32 - 1)..=(px as i32 + 1) {
            if x >= 0 && y >= 0 && (x as u32) < SIZE[0] && (y as u32) < SIZE[1] {
                sum += value(image, x as u32, y as u32);
                n += 1.0;
            }
        }
    }
    sum / n
}

#[test]
fn attenuation_fades_tall_parts_and_keeps_grazing_reflections() {
    // A tall white wall across the view: its reflection must darken with height (blur fade,
    // figure 5) and brighten with distance at the same height (Fresnel, figure 6).
    let near = view(Vec3::new(0.0, 1.65, 0.0), Vec3::new(0.0, 0.0, -8.0));
    let wall = |z: f32| {
        (
            Vec3::new(-30.0, 0.0, z - 0.2),
            Vec3::new(30.0, 6.0, z),
            [1.0; 3],
        )
    };
    for attenuation in [planes(128), Attenuation::Analytic] {
        let opts = glossy(attenuation);
        let scene = box_scene(&[wall(-8.0)], vec![near.clone()]);
        let (image, _) = render(&scene, &near, SIZE, &opts);
        let low = reflection_at(&image, &near, Vec3::new(0.0, 0.4, -8.0));
        let high = reflection_at(&image, &near, Vec3::new(0.0, 2.0, -8.0));
        assert!(
            low > high + 0.02,
            "{attenuation:?}: reflection at 0.4 m {low:.3}, at 2 m {high:.3}"
        );

        let far_scene = box_scene(&[wall(-24.0)], vec![near.clone()]);
        let (far_image, _) = render(&far_scene, &near, SIZE, &opts);
        let far_low = reflection_at(&far_image, &near, Vec3::new(0.0, 0.4, -24.0));
        assert!(
            far_low > low + 0.02,
            "{attenuation:?}: reflection at 24 m {far_low:.3}, at 8 m {low:.3}"
        );
    }
}

#[test]
fn planes_approach_the_analytic_attenuation() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let mask = mask_of(scene, view);
    let (analytic, _) = render(scene, view, SIZE, &glossy(Attenuation::Analytic));
    let error = |count: u32| {
        let (image, _) = render(scene, view, SIZE, &glossy(planes(count)));
        flip_mean_masked(&analytic, &image, &mask)
    };
    let (e16, e128) = (error(16), error(128));
    eprintln!("floor FLIP against analytic: 16 planes {e16:.4}, 128 planes {e128:.4}");
    assert!(
        e128 < e16,
        "128 planes ({e128:.4}) not closer than 16 ({e16:.4})"
    );
    // The bound comes from the fit, not from this render: straight planes leave an error floor
    // of RMS 0.014 and max 0.10 in A that more planes do not remove (docs/model.md), which
    // shows as the planes' floor being darker near column bases. 0.075 keeps 128 planes well
    // below the visibly stepped 16-plane result (0.113 measured) while allowing that floor
    // (0.063 measured on lavapipe); a regression in plane placement or blending exceeds it.
    assert!(
        e128 < 0.075,
        "128 planes differ from analytic by FLIP {e128:.4}"
    );
}

#[test]
fn rendering_is_deterministic() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let opts = options(Mode::Glossy);
    let (a, _) = render(scene, view, SIZE, &opts);
    let (b, _) = render(scene, view, SIZE, &opts);
    assert!(a == b, "two renders of the same frame differ");
}

#[test]
fn triangle_counts_include_the_mirrored_pass() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let unculled = |mode| RenderOptions {
        culling: false,
        ..options(mode)
    };
    let (_, none) = render(scene, view, SIZE, &unculled(Mode::None));
    let (_, mirror) = render(scene, view, SIZE, &unculled(Mode::Mirror));
    assert_eq!(none.triangles_drawn, scene.triangle_count() as u64);
    assert_eq!(
        mirror.triangles_drawn,
        2 * scene.triangle_count() as u64 - scene.reflector_triangle_count() as u64
    );
    // With culling, the count is what the two passes drew, and less.
    let (_, culled) = render(scene, view, SIZE, &options(Mode::Mirror));
    let reflected = culled.reflected.expect("a mirrored pass");
    assert_eq!(
        culled.triangles_drawn,
        culled.main.triangles + reflected.triangles
    );
    assert!(culled.triangles_drawn < mirror.triangles_drawn);
}

#[test]
fn bad_sizes_are_errors_not_panics() {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let gpu = gpu();
    let mut renderer = glossy_renderer::Renderer::new(
        &gpu.device,
        glossy_renderer::OFFSCREEN_FORMAT,
        ClipMethod::ClipDistance,
    )
    .unwrap();
    let gpu_scene =
        glossy_renderer::GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), scene)
            .unwrap();
    let camera = glossy_renderer::camera_for_view(view, SIZE);
    for size in [[0, 10], [10, 0], [gpu.max_texture_side() + 1, 8]] {
        let result = glossy_renderer::render_to_image(
            gpu,
            &mut renderer,
            &gpu_scene,
            &camera,
            size,
            &options(Mode::Glossy),
        );
        assert!(
            matches!(
                result,
                Err(glossy_renderer::RenderError::InvalidSize { .. })
            ),
            "{size:?}"
        );
    }
}
