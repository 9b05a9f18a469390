//! Behaviour of the peer techniques (gauss-fullres, kawase-depth, accum-16) on lavapipe: they
//! touch only the floor's stencil mask, they blur (measured as high-frequency energy against the
//! perfect mirror), accum-16 without gloss is the mirror, kawase-depth keeps contact points
//! sharper than tall objects, and the triangle counts add up.

mod common;

use common::*;
use glam::Vec3;
use glossy_reflect::{ClipMethod, PaperModel};
use glossy_renderer::{DebugView, Mode, PeerTechnique, RenderOptions};
use glossy_scene::{NamedView, Scene};
use image::RgbaImage;

const SMALL: [u32; 2] = [160, 128];
const PEERS: [Mode; 3] = [Mode::GaussFullres, Mode::KawaseDepth, Mode::Accum16];

fn options(mode: Mode, alpha_deg: f32, fresnel: bool) -> RenderOptions {
    RenderOptions {
        mode,
        paper: PaperModel {
            alpha_deg,
            fresnel,
            ..PaperModel::default()
        },
        floor_texture: false,
        // Every mirrored render then draws the whole scene: the counts below add up exactly.
        culling: false,
        ..RenderOptions::default()
    }
}

/// Alternating white and dark vertical slats in a row across the view, standing on the
/// floor: their mirror image is full of vertical edges.
fn slats() -> (Scene, NamedView) {
    let boxes: Vec<_> = (0..8)
        .map(|i| {
            let x = -2.0 + 0.5 * i as f32;
            let rgb = if i % 2 == 0 {
                [1.0, 1.0, 1.0]
            } else {
                [0.05, 0.05, 0.05]
            };
            (Vec3::new(x, 0.0, -0.2), Vec3::new(x + 0.5, 1.5, 0.2), rgb)
        })
        .collect();
    let v = view(Vec3::new(0.0, 1.6, 5.0), Vec3::new(0.0, 0.2, 0.0));
    (box_scene(&boxes, vec![v.clone()]), v)
}

/// One light grey pole 2.5 m tall on the floor, in front of a dark wall (so the reflection is
/// covered everywhere and no hole filling brightens the pole's surroundings).
fn pole() -> (Scene, NamedView) {
    let boxes = [
        (
            Vec3::new(-0.15, 0.0, -0.15),
            Vec3::new(0.15, 2.5, 0.15),
            [0.6, 0.6, 0.6],
        ),
        (
            Vec3::new(-20.0, 0.0, -1.2),
            Vec3::new(20.0, 8.0, -1.0),
            [0.02, 0.02, 0.02],
        ),
    ];
    let v = view(Vec3::new(0.0, 1.6, 5.0), Vec3::new(0.0, 0.3, 0.0));
    (box_scene(&boxes, vec![v.clone()]), v)
}

fn mask_of(scene: &Scene, view: &NamedView) -> RgbaImage {
    let opts = RenderOptions {
        debug: DebugView::StencilMask,
        ..RenderOptions::default()
    };
    render(scene, view, SMALL, &opts).0
}

fn inside(mask: &RgbaImage, x: u32, y: u32) -> bool {
    x < mask.width() && y < mask.height() && mask.get_pixel(x, y).0[0] > 127
}

/// Sum of squared differences between horizontal and vertical neighbours, over pixel pairs
/// that both lie inside the mask: the image's high-frequency energy on the floor.
fn floor_gradient_energy(image: &RgbaImage, mask: &RgbaImage) -> f64 {
    let mut energy = 0.0f64;
    for y in 0..image.height() {
        for x in 0..image.width() {
            if !inside(mask, x, y) {
                continue;
            }
            let v = f64::from(value(image, x, y));
            if inside(mask, x + 1, y) {
                energy += (f64::from(value(image, x + 1, y)) - v).powi(2);
            }
            if inside(mask, x, y + 1) {
                energy += (f64::from(value(image, x, y + 1)) - v).powi(2);
            }
        }
    }
    energy
}

#[test]
fn each_peer_draws_only_inside_the_stencil_mask() {
    let (scene, view) = slats();
    let mask = mask_of(&scene, &view);
    let (none, _) = render(&scene, &view, SMALL, &options(Mode::None, 5.0, true));
    let floor = mask.pixels().filter(|p| p.0[0] > 127).count();
    assert!(
        floor > (SMALL[0] * SMALL[1] / 10) as usize,
        "mask of {floor} pixels"
    );
    for mode in PEERS {
        let (image, _) = render(&scene, &view, SMALL, &options(mode, 5.0, true));
        let (mut outside, mut changed) = (0, 0);
        for (x, y, p) in image.enumerate_pixels() {
            let differs = p != none.get_pixel(x, y);
            match (inside(&mask, x, y), differs) {
                (false, true) => outside += 1,
                (true, true) => changed += 1,
                _ => {}
            }
        }
        assert_eq!(
            outside,
            0,
            "{}: pixels outside the mask changed",
            mode.name()
        );
        assert!(
            changed > floor / 10,
            "{}: only {changed} of {floor} floor pixels show a reflection",
            mode.name()
        );
    }
}

#[test]
fn each_peer_blurs_the_mirror() {
    let (scene, view) = slats();
    let mask = mask_of(&scene, &view);
    // Without Fresnel every technique reflects at full strength, so energy compares blur only.
    let (mirror, _) = render(&scene, &view, SMALL, &options(Mode::Mirror, 8.0, false));
    let mirror_energy = floor_gradient_energy(&mirror, &mask);
    assert!(
        mirror_energy > 1.0,
        "the mirror shows no edges: {mirror_energy}"
    );
    for mode in PEERS {
        let (image, _) = render(&scene, &view, SMALL, &options(mode, 8.0, false));
        let energy = floor_gradient_energy(&image, &mask);
        let ratio = energy / mirror_energy;
        println!(
            "{}: high-frequency energy {energy:.2} vs mirror {mirror_energy:.2} ({ratio:.3})",
            mode.name()
        );
        assert!(ratio < 0.6, "{}: energy ratio {ratio:.3}", mode.name());
        // Still a reflection, not a uniform smear: at least a fiftieth of the mirror's energy.
        assert!(ratio > 0.02, "{}: energy ratio {ratio:.3}", mode.name());
        // And more gloss blurs more.
        let (sharper, _) = render(&scene, &view, SMALL, &options(mode, 2.0, false));
        let sharper_energy = floor_gradient_energy(&sharper, &mask);
        assert!(
            sharper_energy > energy,
            "{}: alpha 2 has energy {sharper_energy:.2}, alpha 8 {energy:.2}",
            mode.name()
        );
    }
}

#[test]
fn without_gloss_accum_16_and_gauss_fullres_are_the_mirror() {
    let (scene, view) = slats();
    let (mirror, _) = render(&scene, &view, SMALL, &options(Mode::Mirror, 0.0, false));
    for mode in [Mode::Accum16, Mode::GaussFullres] {
        let (image, _) = render(&scene, &view, SMALL, &options(mode, 0.0, false));
        let mut worst = 0u8;
        let mut total = 0u64;
        for (a, b) in image.pixels().zip(mirror.pixels()) {
            for c in 0..3 {
                let d = a.0[c].abs_diff(b.0[c]);
                worst = worst.max(d);
                total += u64::from(d);
            }
        }
        let mean = total as f64 / (3 * SMALL[0] * SMALL[1]) as f64;
        println!("{}: worst {worst}/255, mean {mean:.4}/255", mode.name());
        assert!(worst <= 2, "{}: worst difference {worst}/255", mode.name());
        assert!(mean < 0.05, "{}: mean difference {mean}/255", mode.name());
    }
}

/// Sharpness of the brightest feature in row `y`: the largest step between neighbours divided
/// by the row's peak (1 for a hard edge, small for a smooth one).
fn row_sharpness(image: &RgbaImage, y: u32) -> f32 {
    let row: Vec<f32> = (0..image.width()).map(|x| value(image, x, y)).collect();
    let peak = row.iter().cloned().fold(0.0, f32::max);
    let step = row
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f32::max);
    step / peak.max(1e-3)
}

#[test]
fn kawase_depth_blurs_tall_objects_more_than_contact_points() {
    let (scene, view) = pole();
    let row = |h: f32| project(&view, SMALL, mirrored(Vec3::new(0.0, h, 0.15)))[1].round() as u32;
    let (contact, top) = (row(0.15), row(2.0));
    assert!(contact < top && top < SMALL[1], "rows {contact}, {top}");
    // The height comes from the reflection depth: with the oblique near plane that depth is
    // the oblique projection's, so both clip methods must reconstruct it.
    for clip_method in [ClipMethod::ClipDistance, ClipMethod::ObliqueNearPlane] {
        let opts = |mode| RenderOptions {
            clip_method,
            ..options(mode, 8.0, false)
        };
        let (kawase, _) = render(&scene, &view, SMALL, &opts(Mode::KawaseDepth));
        let (gauss, _) = render(&scene, &view, SMALL, &opts(Mode::GaussFullres));
        let (k_contact, k_top) = (row_sharpness(&kawase, contact), row_sharpness(&kawase, top));
        let (g_contact, g_top) = (row_sharpness(&gauss, contact), row_sharpness(&gauss, top));
        println!("{clip_method:?}: kawase-depth sharpness: contact {k_contact:.3}, top {k_top:.3}");
        println!(
            "{clip_method:?}: gauss-fullres sharpness: contact {g_contact:.3}, top {g_top:.3}"
        );
        assert!(
            k_contact > 1.5 * k_top,
            "{clip_method:?}: kawase-depth contact {k_contact:.3} is not sharper than the top {k_top:.3}"
        );
        // The depth mix is what makes the difference: the uniform Gaussian's rows are closer.
        assert!(
            k_contact / k_top > g_contact / g_top,
            "{clip_method:?}: kawase {:.3} vs gauss {:.3}",
            k_contact / k_top,
            g_contact / g_top
        );
    }
}

#[test]
fn triangle_counts_and_statistics() {
    let (scene, view) = slats();
    let reflected = scene.triangle_count() as u64 - scene.reflector_triangle_count() as u64;
    for (mode, technique, renders, own, size) in [
        (
            Mode::GaussFullres,
            PeerTechnique::GaussFullres,
            1u64,
            3u64,
            SMALL,
        ),
        (
            Mode::KawaseDepth,
            PeerTechnique::KawaseDepth,
            1,
            6,
            [80, 64],
        ),
        (Mode::Accum16, PeerTechnique::Accum16, 16, 17, SMALL),
    ] {
        let (_, report) = render(&scene, &view, SMALL, &options(mode, 5.0, true));
        assert_eq!(report.triangles_scene, scene.triangle_count() as u64);
        assert_eq!(
            report.triangles_drawn,
            report.triangles_scene + renders * reflected,
            "{}",
            mode.name()
        );
        let peer = report.peer.expect("peer statistics");
        assert_eq!(peer.technique, technique);
        assert_eq!(u64::from(peer.reflected_renders), renders);
        assert_eq!(peer.triangles, own);
        assert_eq!(peer.reflection_size, size);
        assert_eq!(peer.passes, technique.timed_passes());
        let reflection = report.reflection.expect("reflection statistics");
        assert_eq!(reflection.reflection_size, size);
        assert_eq!(reflection.triangles, own);
        assert_eq!(mode.name(), technique.name());
        assert_eq!(mode.name().parse::<Mode>(), Ok(mode));
    }
}

#[test]
fn fresnel_darkens_the_peers_like_the_paper() {
    let (scene, view) = slats();
    let mask = mask_of(&scene, &view);
    let mean = |image: &RgbaImage| {
        let (mut sum, mut n) = (0.0f64, 0usize);
        for (x, y, _) in image.enumerate_pixels() {
            if inside(&mask, x, y) {
                sum += f64::from(value(image, x, y));
                n += 1;
            }
        }
        sum / n.max(1) as f64
    };
    for mode in PEERS {
        let (with, _) = render(&scene, &view, SMALL, &options(mode, 5.0, true));
        let (without, _) = render(&scene, &view, SMALL, &options(mode, 5.0, false));
        let (w, wo) = (mean(&with), mean(&without));
        // At these angles (about 60 to 75 degrees from the normal) F is 0.09 to 0.3 for
        // ior 1.5: after sRGB encoding well under 0.8 of the full reflection.
        assert!(
            w < 0.8 * wo && w > 0.0,
            "{}: {w:.4} vs {wo:.4}",
            mode.name()
        );
    }
}

#[test]
fn an_eye_below_the_floor_is_an_error_not_a_panic() {
    let (scene, _) = slats();
    let below = view(Vec3::new(0.0, -1.0, 5.0), Vec3::new(0.0, 0.5, 0.0));
    let gpu = gpu();
    let mut renderer = glossy_renderer::Renderer::new(
        &gpu.device,
        glossy_renderer::OFFSCREEN_FORMAT,
        glossy_reflect::ClipMethod::ClipDistance,
    )
    .expect("renderer");
    let gpu_scene =
        glossy_renderer::GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &scene)
            .expect("scene");
    for mode in PEERS {
        let result = glossy_renderer::render_to_image(
            gpu,
            &mut renderer,
            &gpu_scene,
            &glossy_renderer::camera_for_view(&below, SMALL),
            SMALL,
            &options(mode, 5.0, true),
        );
        assert!(result.is_err(), "{}: no error", mode.name());
    }
}

#[test]
fn every_peer_pass_is_timed_under_its_name() {
    let gpu = gpu();
    let Some(timer) = glossy_renderer::GpuTimer::new(&gpu.device, &gpu.queue, 64) else {
        println!("skipped: the adapter has no TIMESTAMP_QUERY");
        return;
    };
    let (scene, view) = slats();
    let mut renderer = glossy_renderer::Renderer::new(
        &gpu.device,
        glossy_renderer::OFFSCREEN_FORMAT,
        glossy_reflect::ClipMethod::ClipDistance,
    )
    .expect("renderer");
    let gpu_scene =
        glossy_renderer::GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), &scene)
            .expect("scene");
    let output = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("peer timing output"),
        size: wgpu::Extent3d {
            width: SMALL[0],
            height: SMALL[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: glossy_renderer::OFFSCREEN_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let output_view = output.create_view(&wgpu::TextureViewDescriptor::default());
    for (mode, technique) in PEERS.into_iter().zip(PeerTechnique::ALL) {
        timer.begin_frame();
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("peer timing"),
            });
        renderer
            .render(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &gpu_scene,
                &glossy_renderer::camera_for_view(&view, SMALL),
                &output_view,
                SMALL,
                &options(mode, 5.0, true),
                Some(&timer),
            )
            .expect("render");
        timer.resolve(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        let watch = gpu.frame_watch(SMALL, mode.name());
        let timings = timer.read(&gpu.device, &watch).expect("timings");
        let ours: Vec<_> = timings
            .passes
            .iter()
            .filter(|p| p.name.starts_with(mode.name()))
            .collect();
        assert_eq!(
            ours.len() as u32,
            technique.timed_passes(),
            "{}: {:?}",
            mode.name(),
            timings.passes
        );
        assert!(ours.iter().all(|p| p.ms.is_finite() && p.ms >= 0.0));
        assert!(ours.last().is_some_and(|p| p.name.ends_with("composite")));
    }
}
