//! The configurations `glossy bench` measures: one plain run, or the points of a `--sweep`,
//! and the scene each point loads.

use crate::args::{BenchArgs, SweepArg};
use crate::scene_args;
use anyhow::Result;
use glossy_scene::Scene;
use serde::Serialize;

/// Cathedral details of `--sweep triangles`: about 10k, 40k, 160k and 640k triangles.
const SWEEP_DETAILS: [f32; 4] = [0.25, 1.0, 4.0, 16.0];
/// Image sizes of `--sweep size`.
const SWEEP_SIZES: [[u32; 2]; 4] = [[640, 512], [1280, 1024], [1920, 1536], [2560, 2048]];
/// Reflectors asked for by `--sweep reflectors` (`--plane auto --max-reflectors N`).
const SWEEP_REFLECTORS: [u32; 4] = [1, 2, 4, 8];
/// Reflectors `--sweep reflectors` puts behind the camera in its out-of-view case.
const SWEEP_HIDDEN_REFLECTORS: u32 = 4;

/// The reflectors of one run of `--sweep reflectors`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ReflectorCase {
    /// `--max-reflectors`: the scene's floor and largest flat regions, up to this many.
    pub asked: u32,
    /// Further reflectors behind the camera, facing it, out of view the whole path.
    pub behind_camera: u32,
}

/// One configuration to measure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Point {
    pub(super) size: [u32; 2],
    pub(super) detail: Option<f32>,
    pub(super) reflectors: Option<ReflectorCase>,
}

/// The configurations `args` asks for: one, or a sweep's.
pub(super) fn sweep_points(args: &BenchArgs, is_cathedral: bool) -> Vec<Point> {
    let detail = is_cathedral.then_some(args.scene.detail);
    let point = |size, detail, reflectors| Point {
        size,
        detail,
        reflectors,
    };
    match args.sweep {
        None => vec![point(args.size, detail, None)],
        Some(SweepArg::Triangles) => SWEEP_DETAILS
            .iter()
            .map(|&d| point(args.size, Some(d), None))
            .collect(),
        Some(SweepArg::Size) => SWEEP_SIZES
            .iter()
            .map(|&s| point(s, detail, None))
            .collect(),
        Some(SweepArg::Reflectors) => SWEEP_REFLECTORS
            .iter()
            .map(|&asked| ReflectorCase {
                asked,
                behind_camera: 0,
            })
            .chain([ReflectorCase {
                asked: 1,
                behind_camera: SWEEP_HIDDEN_REFLECTORS,
            }])
            .map(|case| point(args.size, detail, Some(case)))
            .collect(),
    }
}

/// The scene of `point`: `--scene` at the point's detail, with the point's reflectors (for a
/// reflector sweep, `--plane auto --max-reflectors N`, and upright quads behind the start
/// view's eye facing it, one metre apart, which the camera walks away from).
pub(super) fn load_point_scene(args: &BenchArgs, point: &Point) -> Result<Scene> {
    let mut scene_args = args.scene.clone();
    if let Some(detail) = point.detail {
        scene_args.detail = detail;
    }
    let Some(case) = point.reflectors else {
        return scene_args::load_scene(&scene_args);
    };
    scene_args.reflector_planes = vec![glossy_scene::floor::PlaneChoice::Auto];
    scene_args.max_reflectors = Some(case.asked);
    let mut scene = scene_args::load_scene(&scene_args)?;
    if case.behind_camera > 0 {
        let view = scene_args::view(&args.scene, &scene)?;
        // Upright walls: a floor's mirror never shows what stands upright behind the eye.
        let forward = view.forward();
        let back = -glam::Vec3::new(forward.x, 0.0, forward.z).normalize_or(glam::Vec3::Z);
        let planes = (1..=case.behind_camera)
            .filter_map(|k| {
                let point = view.eye + back * (1.0 + k as f32);
                glossy_scene::Plane::from_point_normal(point, -back)
            })
            .map(glossy_scene::floor::PlaneChoice::Plane)
            .collect();
        let options = glossy_scene::floor::FloorOptions {
            planes,
            ..Default::default()
        };
        glossy_scene::floor::add_reflectors(&mut scene, &options);
    }
    Ok(scene)
}
