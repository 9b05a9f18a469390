//! The paper model's plane fit follows a camera moving up and down without refitting: `A` is a
//! function of distance and height in units of the eye height, so `ReflectionFrame::prepare`
//! scales the fit it made to the new eye height (`PlaneFit::scaled_to_eye_height`) while the
//! height stays within `EYE_HEIGHT_REFIT_RATIO` of the fit's, and refits beyond.
//!
//! - no refit (`plane_fit_ms` is `None`) after the first frame while the camera moves within
//!   the ratio, the planes' heights scaled, and one refit when it leaves it;
//! - the image with the scaled fit matches the image with a direct fit at that height by FLIP.
//!
//! On failure the images go to `target/golden-failures/`.

#[allow(dead_code)]
#[path = "support/golden.rs"]
mod golden;
#[allow(dead_code)]
#[path = "../examples/minimal_floor.rs"]
mod minimal_floor;

use glam::Vec3;
use glossy_optics::{fit_planes, EYE_HEIGHT_REFIT_RATIO};
use glossy_reflect::{
    Attenuation, CameraView, ClipMethod, FrameInputs, GlossyReflector, PaperModel,
    ReflectorDescriptor, ReflectorPlane,
};
use golden::{failure_dir, flip_mean};
use minimal_floor::{Options, EYE_HEIGHT_M};

const SIZE: [u32; 2] = [256, 192];

fn camera(eye_height: f32) -> CameraView {
    CameraView::look_at(
        Vec3::new(-1.0, eye_height, 7.0),
        Vec3::new(0.0, 0.6, 0.0),
        50.0,
        SIZE[0] as f32 / SIZE[1] as f32,
        0.1,
        100.0,
    )
}

#[test]
fn a_camera_moving_in_height_scales_the_fit_instead_of_refitting() {
    let (device, queue) = minimal_floor::open_device().expect("device");
    let reflector = GlossyReflector::new(
        &device,
        &ReflectorDescriptor::new(
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureFormat::Depth24PlusStencil8,
        ),
    )
    .expect("reflector");
    let mut frame = reflector.create_frame(&device);
    let settings = PaperModel::default();
    let mut prepare = |eye_height: f32| {
        let prepared = frame
            .prepare(
                &device,
                &queue,
                &reflector,
                &FrameInputs {
                    camera: camera(eye_height),
                    depth: glossy_reflect::DepthConvention::Standard,
                    plane: ReflectorPlane::horizontal(0.0),
                    output_size: SIZE,
                    model: glossy_reflect::ReflectionModel::Paper(settings),
                    clip_method: ClipMethod::ObliqueNearPlane,
                    environment: None,
                    floor_textures: None,
                    stencil_reference: 1,
                    background: FrameInputs::NO_BACKGROUND,
                },
            )
            .expect("prepare");
        let stats = prepared.stats();
        drop(prepared);
        (stats, frame.plane_fit().cloned().expect("a plane fit"))
    };
    let (first, fitted) = prepare(EYE_HEIGHT_M);
    assert!(first.plane_fit_ms.is_some(), "the first frame fits");
    // The eye height as prepare finds it (from the view matrix, in f32), not the nominal one.
    let e0 = fitted.params.eye_height_m;
    // Up and down within the ratio (1.44 to 2.25 m for 1.8 m), frame by frame.
    let heights = [1.85, 1.95, 2.1, 2.24, 2.0, 1.7, 1.5, 1.45, 1.8];
    for height in heights {
        let (stats, placed) = prepare(height);
        assert_eq!(stats.plane_fit_ms, None, "refitted at {height} m");
        let e = placed.params.eye_height_m;
        assert!(
            (e - f64::from(height)).abs() < 1e-5,
            "placed at {e} m for {height} m"
        );
        for (a, b) in placed.planes.iter().zip(&fitted.planes) {
            assert_eq!(a.slope, b.slope);
            assert!(
                (a.height_m - b.height_m * e / e0).abs() < 1e-12,
                "{a:?} {b:?}"
            );
        }
    }
    // Beyond the ratio: one refit, a direct fit at the new height, then scaling again.
    let beyond = EYE_HEIGHT_M * EYE_HEIGHT_REFIT_RATIO as f32 * 1.02;
    let (stats, refitted) = prepare(beyond);
    assert!(stats.plane_fit_ms.is_some(), "no refit at {beyond} m");
    let params = settings
        .optics(refitted.params.eye_height_m as f32)
        .expect("optics");
    let Attenuation::Planes { count, orientation } = settings.attenuation else {
        panic!("the default settings have planes");
    };
    let direct = fit_planes(&params, count, &settings.fit_domain, orientation).expect("fit");
    assert_eq!(refitted, direct);
    assert_eq!(prepare(beyond * 1.1).0.plane_fit_ms, None);
}

fn options(eye_height: f32, fit_eye_height: Option<f32>) -> Options {
    Options {
        out: String::new(),
        size: SIZE,
        msaa: 1,
        mask: Default::default(),
        reflector: true,
        sky: false,
        reflection_format: None,
        eye_height,
        fit_eye_height,
    }
}

/// The camera at the top of the ratio, with the fit made at 1.8 m scaled to it, against a fit
/// made there. Scaled or direct, the planes differ in attenuation by at most 0.025 (max) and
/// 0.008 (rms) more than a fit's own error (glossy-optics'
/// `scaled_fit_stays_close_within_the_refit_ratio`), a few per cent of the reflection, so the
/// images may differ by at most a tenth of what the whole reflection changes (the mean FLIP of
/// the direct fit's image against the image without the reflector).
#[test]
fn the_scaled_fit_renders_like_a_direct_fit() {
    let render = |options: &Options| {
        minimal_floor::render(options).unwrap_or_else(|e| panic!("minimal_floor: {e:#}"))
    };
    let top = EYE_HEIGHT_M * EYE_HEIGHT_REFIT_RATIO as f32 * 0.99;
    let direct = render(&options(top, None));
    let scaled = render(&options(top, Some(EYE_HEIGHT_M)));
    let without = render(&Options {
        reflector: false,
        ..options(top, None)
    });
    let mean = flip_mean(&direct, &scaled);
    let reflection = flip_mean(&direct, &without);
    let differing = direct
        .pixels()
        .zip(scaled.pixels())
        .filter(|(a, b)| a.0.iter().zip(b.0).any(|(x, y)| x.abs_diff(y) > 2))
        .count();
    eprintln!(
        "eye {top} m, fit scaled from {EYE_HEIGHT_M} m against fitted there: mean FLIP {mean:.5} \
         ({differing} px differ by more than 2/255); the reflection itself: mean FLIP {reflection:.5}"
    );
    assert!(
        reflection > 0.01,
        "the reflection shows too little: {reflection}"
    );
    if mean > 0.1 * reflection {
        let dir = failure_dir();
        direct.save(dir.join("eye_height-direct.png")).ok();
        scaled.save(dir.join("eye_height-scaled.png")).ok();
        panic!(
            "the scaled fit's image differs from a direct fit's by mean FLIP {mean}, more than \
             a tenth of the reflection's {reflection}"
        );
    }
}
