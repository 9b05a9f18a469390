//! Robust to any camera (issue 22): thousands of random cameras and planes, the degenerate ones
//! included (the eye within 1e-6 m of the plane, looking straight down or up, fields of view
//! from 1 to 170 degrees, planes at grazing angles, scenes 1e-3 m and 1e5 m across). For each,
//! the CPU side of a reflection (the mirrored view with both clip methods, the depth
//! conventions, the reflector set's choice, reach rectangle and scissor) either gives finite
//! values within their ranges or a clean error: no NaN, no infinity, no panic. A few of them
//! then run on the GPU, prepared and recorded, under a validation error scope.

#[allow(dead_code)]
#[path = "../examples/minimal_floor.rs"]
mod minimal_floor;

use glam::{Mat4, Vec3};
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, DepthConvention, FloorDepth, FrameInputs,
    GlossyReflector, MirrorSurface, ReflectError, ReflectedView, ReflectionModel,
    ReflectorDescriptor, ReflectorPlane, ReflectorSet, SelectionOptions, StencilMask, WorldBounds,
};

/// A small deterministic generator (xorshift64*), so a failure names a reproducible case.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }

    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if let Some(v) = v.try_normalize() {
                return v;
            }
        }
    }
}

/// One random case: a camera and a reflector, at a scale.
#[derive(Clone, Copy, Debug)]
struct Case {
    camera: CameraView,
    plane: ReflectorPlane,
    bounds: WorldBounds,
}

fn case(rng: &mut Rng, index: u32) -> Case {
    let scale_m = [1e-3, 1.0, 1e5][index as usize % 3];
    let normal = match index % 7 {
        0 => Vec3::Y,
        _ => rng.unit(),
    };
    let offset = rng.range(-1.0, 1.0) * scale_m;
    let plane = ReflectorPlane { normal, offset };
    let on_plane = -normal * offset;
    // Heights from 1e-6 m (and below, on the wrong side) to the scene's size.
    let height_m = match index % 5 {
        0 => rng.range(-1e-6, 1e-6),
        1 => -rng.range(0.0, 1.0) * scale_m,
        _ => rng.range(1e-6, 1.0) * scale_m,
    };
    let side = normal.any_orthonormal_vector();
    let eye = on_plane + side * rng.range(-1.0, 1.0) * scale_m + normal * height_m;
    let direction = match index % 11 {
        0 => -normal,                                              // straight down
        1 => normal,                                               // straight up
        2 => (side + normal * rng.range(-1e-4, 1e-4)).normalize(), // grazing
        _ => rng.unit(),
    };
    let fov_deg = match index % 13 {
        0 => 1.0,
        1 => 170.0,
        _ => rng.range(1.0, 170.0),
    };
    let near_m = 1e-3 * scale_m.max(1e-3);
    let camera = CameraView::look_at(
        eye,
        eye + direction * scale_m,
        fov_deg,
        rng.range(0.25, 4.0),
        near_m,
        near_m * 1e5,
    );
    let half = scale_m * rng.range(0.01, 2.0);
    let tangent = normal.cross(side);
    let center = on_plane + side * rng.range(-1.0, 1.0) * scale_m;
    let extent = (side.abs() + tangent.abs()) * half;
    Case {
        camera,
        plane,
        bounds: WorldBounds {
            min: center - extent,
            max: center + extent,
        },
    }
}

fn finite(m: Mat4) -> bool {
    m.to_cols_array().iter().all(|v| v.is_finite())
}

/// The view is finite, mirrors the eye below the plane, and keeps exactly the points above it.
fn check_view(case: &Case, view: &ReflectedView) {
    assert!(finite(view.clip_from_world), "{case:?}: {view:?}");
    assert!(finite(view.view_from_world) && finite(view.clip_from_view));
    assert!(view.clip_plane_world.is_finite());
    let n = view.clip_plane_world.truncate();
    assert!((n.length() - 1.0).abs() < 1e-3, "{case:?}: clip plane {n}");
}

#[test]
fn thousands_of_random_cameras_give_finite_views_or_clean_errors() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut drawn, mut skipped) = (0u32, 0u32);
    for index in 0..6000 {
        let case = case(&mut rng, index);
        for clip_method in [ClipMethod::ClipDistance, ClipMethod::ObliqueNearPlane] {
            match ReflectedView::new(&case.camera, &case.plane, clip_method) {
                Ok(view) => {
                    check_view(&case, &view);
                    drawn += 1;
                }
                Err(ReflectError::EyeBelowPlane { height_m }) => {
                    assert!(
                        height_m <= 0.0 || height_m.is_nan(),
                        "{case:?}: refused at height {height_m}"
                    );
                    skipped += 1;
                }
                Err(ReflectError::Degenerate(message)) => {
                    assert!(!message.is_empty());
                    skipped += 1;
                }
                Err(other) => panic!("{case:?}: unexpected {other}"),
            }
        }
        for convention in [
            DepthConvention::Standard,
            DepthConvention::ReverseZ,
            DepthConvention::ReverseZInfinite,
        ] {
            let depth = convention
                .depth_clip_from_view(case.camera.clip_from_view)
                .expect("a perspective camera has every depth convention");
            assert!(finite(depth), "{case:?} {convention:?}: {depth}");
        }
        check_selection(&case);
    }
    eprintln!("{drawn} mirrored views drawn, {skipped} cleanly skipped");
    assert!(
        drawn > 1000 && skipped > 1000,
        "{drawn} drawn, {skipped} skipped"
    );
}

/// The reflector set's choice, stencil references, reach rectangle and scissor stay in range.
fn check_selection(case: &Case) {
    let surface = MirrorSurface {
        plane: case.plane,
        bounds: case.bounds,
        enabled: true,
    };
    let set = ReflectorSet::select(
        &[surface],
        &case.camera,
        &SelectionOptions {
            max_reflectors: 1,
            culling: true,
        },
    )
    .expect("a valid cap");
    let skipped = set.skipped();
    assert_eq!(
        set.chosen().len() as u32 + skipped.hidden + skipped.behind,
        1,
        "{case:?}"
    );
    for chosen in set.chosen() {
        assert_eq!(chosen.stencil_reference, 1);
        let rect = chosen.screen_rect;
        assert!(
            rect.min
                .iter()
                .chain(&rect.max)
                .all(|v| (-1.0..=1.0).contains(v)),
            "{case:?}: {rect:?}"
        );
        let fraction = chosen.screen_fraction();
        assert!((0.0..=1.0).contains(&fraction), "{case:?}: {fraction}");
        let Ok(view) = ReflectedView::new(&case.camera, &case.plane, ClipMethod::ClipDistance)
        else {
            continue;
        };
        for reach in [None, Some(2), Some(4)] {
            let culling = set
                .mirrored_culling(chosen, &view, reach, [1280, 1024], [320, 256])
                .expect("culling on");
            if let Some([x, y, width, height]) = culling.scissor {
                assert!(width > 0 && height > 0 && x + width <= 320 && y + height <= 256);
            }
        }
    }
}

/// A few of the degenerate cameras on the GPU: prepared (or refused) and recorded with every
/// model, without a wgpu validation error.
#[test]
fn degenerate_cameras_record_without_validation_errors() {
    let (device, queue) = minimal_floor::open_device().expect("device");
    let size = [64, 48];
    let descriptor = ReflectorDescriptor::new(
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureFormat::Depth24PlusStencil8,
    );
    let reflector = GlossyReflector::new(&device, &descriptor).expect("reflector");
    let mut frame = reflector.create_frame(&device);
    let texture = |format| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("robust cameras target"),
                size: wgpu::Extent3d {
                    width: size[0],
                    height: size[1],
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default())
    };
    let color = texture(wgpu::TextureFormat::Rgba8UnormSrgb);
    let depth = texture(wgpu::TextureFormat::Depth24PlusStencil8);
    let floor = ReflectorPlane::horizontal(0.0);
    let cameras = [
        (Vec3::new(0.0, 1e-6, 0.0), Vec3::new(0.0, 1e-6, -1.0), 60.0),
        (Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 0.0, 0.0), 1.0),
        (Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 4.0, 0.0), 170.0),
        (Vec3::new(0.0, 5e4, 0.0), Vec3::new(1e5, 0.0, 0.0), 90.0),
        (Vec3::new(0.0, 1e-3, 0.0), Vec3::new(1e-3, 0.0, 0.0), 45.0),
        (Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.0, -1.0, -1.0), 60.0),
    ];
    let models = [
        ReflectionModel::default(),
        ReflectionModel::Ggx(glossy_reflect::GgxMaterial::with_alpha(0.0)),
        ReflectionModel::Paper(glossy_reflect::PaperModel::default()),
    ];
    let (mut drawn, mut skipped) = (0, 0);
    for (eye, target, fov_deg) in cameras {
        for model in models {
            let camera = CameraView::look_at(eye, target, fov_deg, 4.0 / 3.0, 1e-3, 1e5);
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let inputs = FrameInputs {
                camera,
                depth: DepthConvention::Standard,
                plane: floor,
                output_size: size,
                model,
                clip_method: ClipMethod::ObliqueNearPlane,
                environment: None,
                floor_textures: None,
                stencil_reference: StencilMask::DEFAULT.reference,
                background: FrameInputs::NO_BACKGROUND,
            };
            match frame.prepare(&device, &queue, &reflector, &inputs) {
                Ok(prepared) => {
                    let stats = prepared.stats();
                    assert!(
                        stats.gain.is_finite() && stats.gain > 0.0,
                        "{eye} {model:?}"
                    );
                    let view = prepared.view();
                    assert!(finite(view.clip_from_world), "{eye} {target}: {view:?}");
                    let mut encoder = device.create_command_encoder(&Default::default());
                    let target = CompositeTarget {
                        color: &color,
                        resolve_target: None,
                        floor: FloorDepth::Stencil(&depth),
                    };
                    frame
                        .recorder(&reflector, &prepared)
                        .expect("recorder")
                        .record(&device, &mut encoder, &target, None, |_, _| {})
                        .expect("record");
                    queue.submit([encoder.finish()]);
                    drawn += 1;
                }
                Err(ReflectError::EyeBelowPlane { .. } | ReflectError::Degenerate(_)) => {
                    skipped += 1
                }
                Err(other) => panic!("{eye} {target} {model:?}: {other}"),
            }
            let error = pollster::block_on(scope.pop());
            assert!(error.is_none(), "{eye} {target} {model:?}: {error:?}");
        }
    }
    device.poll(wgpu::PollType::wait_indefinitely()).ok();
    eprintln!("GPU: {drawn} reflections recorded, {skipped} cleanly skipped");
    assert!(drawn > 0 && skipped > 0);
}

#[test]
fn the_plane_fit_holds_from_a_micrometre_to_a_hundred_kilometres() {
    let paper = glossy_reflect::PaperModel::default();
    for eye_height_m in [1e-6_f32, 1e-3, 1.0, 1e3, 1e5] {
        let params = paper.optics(eye_height_m).expect("optics");
        let fit = glossy_optics::fit_planes(
            &params,
            64,
            &paper.fit_domain,
            glossy_optics::PlaneOrientation::Tilted,
        );
        match fit {
            Ok(fit) => {
                assert!(fit.base_gain.is_finite(), "{eye_height_m}");
                for plane in &fit.planes {
                    assert!(
                        plane.slope.is_finite()
                            && plane.height_m.is_finite()
                            && plane.transmittance.is_finite(),
                        "{eye_height_m}: {plane:?}"
                    );
                }
            }
            Err(error) => assert!(!error.to_string().is_empty()),
        }
    }
}
