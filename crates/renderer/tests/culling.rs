//! Culling (issue 13) is invisible and it culls: on every named view of the cathedral and on
//! views chosen to cut the scene or the floor, every mode and model renders the same bytes with
//! culling on and off, while drawing fewer objects; a floor out of view costs no mirrored pass.

mod common;

use common::*;
use glam::Vec3;
use glossy_reflect::{Attenuation, GgxMaterial, PaperModel, PlaneOrientation, ReflectionModel};
use glossy_renderer::{
    camera_for_view, render_to_image, FrameReport, GpuScene, Mode, RenderOptions, Renderer,
    OFFSCREEN_FORMAT,
};
use glossy_scene::NamedView;
use image::RgbaImage;

/// Small: every case renders twice.
const CULL_SIZE: [u32; 2] = [160, 128];

/// Every mode, the glossy one in both models (the paper's with planes and analytic, GGX
/// rough and smooth).
fn cases() -> Vec<(String, RenderOptions)> {
    let mut cases: Vec<(String, RenderOptions)> = Mode::ALL
        .into_iter()
        .filter(|m| *m != Mode::Glossy)
        .map(|mode| {
            let options = RenderOptions {
                mode,
                ..RenderOptions::default()
            };
            (mode.name().to_string(), options)
        })
        .collect();
    let glossy = |model: ReflectionModel| {
        RenderOptions {
            mode: Mode::Glossy,
            ..RenderOptions::default()
        }
        .with_model(model)
    };
    let paper = |attenuation| {
        ReflectionModel::Paper(PaperModel {
            attenuation,
            ..PaperModel::default()
        })
    };
    let ggx = |alpha| ReflectionModel::Ggx(GgxMaterial::with_alpha(alpha));
    let planes = Attenuation::Planes {
        count: 64,
        orientation: PlaneOrientation::Tilted,
    };
    cases.push(("glossy paper planes".into(), glossy(paper(planes))));
    cases.push((
        "glossy paper analytic".into(),
        glossy(paper(Attenuation::Analytic)),
    ));
    cases.push(("glossy ggx 0.05".into(), glossy(ggx(0.05))));
    cases.push(("glossy ggx 0.3".into(), glossy(ggx(0.3))));
    cases.push(("glossy ggx 0".into(), glossy(ggx(0.0))));
    cases
}

/// The named views, and views that cut the scene: into a corner, at the floor from above, and
/// up into the vault with no floor in sight.
fn views() -> Vec<NamedView> {
    let mut views = cathedral().views.clone();
    views.push(view(Vec3::new(5.0, 1.7, -8.0), Vec3::new(9.0, 1.0, -14.0)));
    views.push(view(
        Vec3::new(0.0, 12.0, -20.0),
        Vec3::new(0.5, 0.0, -24.0),
    ));
    views.push(vault_view());
    views
}

/// Looking straight up from the nave: the floor is behind the camera.
fn vault_view() -> NamedView {
    view(Vec3::new(0.0, 2.0, -20.0), Vec3::new(0.0, 20.0, -20.5))
}

struct Bench {
    renderer: Renderer,
    scene: GpuScene,
}

impl Bench {
    fn new() -> Self {
        let gpu = gpu();
        let options = RenderOptions::default();
        let renderer =
            Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method).expect("renderer");
        let scene = GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), cathedral())
            .expect("scene upload");
        Self { renderer, scene }
    }

    fn render(&mut self, view: &NamedView, options: &RenderOptions) -> (RgbaImage, FrameReport) {
        let camera = camera_for_view(view, CULL_SIZE);
        render_to_image(
            gpu(),
            &mut self.renderer,
            &self.scene,
            &camera,
            CULL_SIZE,
            options,
        )
        .expect("render")
    }
}

#[test]
fn culling_changes_no_pixel_and_draws_less() {
    let mut bench = Bench::new();
    let mut culled_main = 0u64;
    let mut culled_reflected = 0u64;
    let views = views();
    // Cases outer: a GGX case computes its lobe table once, not once per view.
    for (name, options) in cases() {
        for view in &views {
            let on = RenderOptions {
                culling: true,
                ..options
            };
            let off = RenderOptions {
                culling: false,
                ..options
            };
            let (image_on, report_on) = bench.render(view, &on);
            let (image_off, report_off) = bench.render(view, &off);
            let differing = image_on
                .pixels()
                .zip(image_off.pixels())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(
                differing, 0,
                "view `{}`, {name}: {differing} pixels differ with culling",
                view.name
            );
            assert_eq!(report_off.main.objects, report_off.main.objects_total);
            assert!(report_on.main.objects <= report_on.main.objects_total);
            culled_main += report_off.main.triangles - report_on.main.triangles;
            if let (Some(on), Some(off)) = (report_on.reflected, report_off.reflected) {
                assert!(
                    on.triangles <= off.triangles,
                    "{name}: culling added triangles"
                );
                culled_reflected += off.triangles - on.triangles;
            }
        }
    }
    assert!(culled_main > 0, "the main pass culled nothing on any view");
    assert!(
        culled_reflected > 0,
        "the mirrored pass culled nothing on any view"
    );
}

#[test]
fn a_floor_out_of_view_records_no_mirrored_pass() {
    let mut bench = Bench::new();
    let view = vault_view();
    for (name, options) in cases() {
        if options.mode == Mode::None {
            continue;
        }
        let (_, on) = bench.render(&view, &options);
        assert_eq!(on.reflected, None, "{name}: a mirrored pass ran");
        assert_eq!(on.reflection, None, "{name}: the reflector ran");
        let off = RenderOptions {
            culling: false,
            ..options
        };
        let (_, off) = bench.render(&view, &off);
        assert!(
            off.reflected.is_some(),
            "{name}: no mirrored pass without culling"
        );
    }
}

#[test]
fn the_paper_model_scissors_the_mirrored_pass_to_the_floor() {
    let mut bench = Bench::new();
    // From above at an angle, the floor fills only part of the screen.
    let view = view(Vec3::new(0.0, 12.0, 6.0), Vec3::new(0.0, 0.0, -30.0));
    let options = RenderOptions {
        mode: Mode::Glossy,
        ..RenderOptions::default()
    };
    let (_, report) = bench.render(&view, &options);
    let reflection = report.reflection.expect("reflection");
    let [_, _, width, height] = report.reflected_scissor.expect("a scissor");
    let area = u64::from(width) * u64::from(height);
    let full = u64::from(reflection.reflection_size[0]) * u64::from(reflection.reflection_size[1]);
    assert!(
        area < full,
        "scissor {width}x{height} of {:?}",
        reflection.reflection_size
    );
}
