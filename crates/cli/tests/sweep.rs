//! Issue 25's sweep: the cathedral rendered, in one process through the renderer's library
//! API (what `glossy render` runs), at many image sizes from many cameras, so that a frame a
//! driver never finishes is found by a test rather than by a user. llvmpipe's anisotropic
//! sampling hung `--view paper --size 223x48` and four more frames (docs/robustness.md).
//!
//! The cameras: every named view of the cathedral and a few seeded random ones. The sizes: a
//! coarse grid of widths and heights from 1 to 320, and the sizes of the viewer's
//! `resize_cycle` for common window sizes. CI runs a subset within about a minute on lavapipe;
//! `GLOSSY_SWEEP=full` (or `cargo test --test sweep -- --ignored`) runs all of it.
//!
//! Every frame must finish within the renderer's frame timeout (the watchdog's typed error,
//! [`RenderError::FrameTimeout`]) and within ten times its camera's median frame time plus a
//! floor; the frames run on a thread of their own, so that a driver blocking past the
//! watchdog fails the test too instead of hanging it. With `GLOSSY_SWEEP_SURVEY=1` a frame
//! past the watchdog does not stop the sweep: its device is abandoned, a new one opened, and
//! the test fails at the end with every such frame listed (to survey a driver, e.g. with
//! `GLOSSY_ANISOTROPY=8`).

use glossy_renderer::{
    camera_for_view, render_to_image, BackendChoice, Gpu, GpuScene, RenderError, RenderOptions,
    Renderer, OFFSCREEN_FORMAT,
};
use glossy_scene::floor::{self, FloorOptions};
use glossy_scene::{NamedView, Scene, Vec3};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The renderer's frame timeout in the sweep: a frame past it fails the sweep at once.
const FRAME_TIMEOUT: Duration = Duration::from_secs(30);
/// Beyond the frame timeout, how long the sweep waits for the thread before calling the
/// driver stuck outside the watchdog's wait (in a submission, say).
const BACKSTOP_GRACE: Duration = Duration::from_secs(30);
/// Each frame must finish within this many times its camera's median...
const MEDIAN_FACTOR: f64 = 10.0;
/// ...plus this floor (the median of tiny frames is a few milliseconds, where a descheduled
/// thread alone would break a bare ratio).
const FLOOR_S: f64 = 3.0;
/// Seed of the random cameras.
const SEED: u64 = 0x2025_0025;
/// Widths and heights of CI's grid: 1 to 320, odd and even, around powers of two, and the
/// issue's 223 and 48.
const GRID_CI: [u32; 14] = [1, 2, 3, 7, 16, 31, 48, 64, 97, 128, 160, 223, 256, 320];
/// Sizes of the grid each random camera renders in CI.
const RANDOM_SIZES_CI: usize = 40;
/// Window sizes whose `resize_cycle` the viewer's soak runs go through (the full run adds
/// 1920x1080).
const WINDOWS: [[u32; 2]; 6] = [
    [256, 192],
    [320, 240],
    [640, 480],
    [800, 600],
    [1280, 720],
    [1920, 1080],
];

/// Widths and heights of the full run's grid: 1 to 8, then every 13th to 320, and CI's.
fn grid_full() -> Vec<u32> {
    let mut sides: Vec<u32> = (1..=8).chain((13..=320).step_by(13)).collect();
    sides.extend(GRID_CI);
    sides.sort_unstable();
    sides.dedup();
    sides
}

/// One frame of the sweep.
#[derive(Clone, Debug)]
struct Case {
    camera: usize,
    size: [u32; 2],
}

/// What the sweep did.
struct Outcome {
    /// Seconds of each case, in order.
    seconds: Vec<f64>,
    wall_s: f64,
}

#[test]
fn every_camera_and_size_finishes_in_ci() {
    let full = std::env::var("GLOSSY_SWEEP").is_ok_and(|v| v == "full");
    run(if full { Plan::Full } else { Plan::Ci });
}

#[test]
#[ignore = "the full sweep takes minutes on lavapipe; CI runs every_camera_and_size_finishes_in_ci"]
fn every_camera_and_size_finishes_full() {
    run(Plan::Full);
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Plan {
    Ci,
    Full,
}

fn run(plan: Plan) {
    let scene = cathedral();
    let cameras = cameras(&scene, if plan == Plan::Full { 6 } else { 3 });
    let cases = cases(&cameras, plan);
    let sizes: std::collections::HashSet<[u32; 2]> = cases.iter().map(|c| c.size).collect();
    eprintln!(
        "sweep ({plan:?}): {} frames, {} distinct sizes, {} cameras ({} named, {} random, seed {SEED:#x})",
        cases.len(),
        sizes.len(),
        cameras.len(),
        scene.views.len(),
        cameras.len() - scene.views.len()
    );
    let outcome = sweep(scene, cameras.clone(), cases.clone());
    check_bounds(&cameras, &cases, &outcome);
}

/// The cathedral as `glossy render` builds it by default: full detail, `--plane auto`.
fn cathedral() -> Scene {
    let mut scene = glossy_scene::cathedral::cathedral(&Default::default()).expect("cathedral");
    floor::add_reflectors(&mut scene, &FloorOptions::default());
    scene
}

/// The scene's named views, then `random` cameras inside it: an eye 1 to 8 m above the floor
/// within the inner 80% of the scene's plan, looking at a point at least 2 m away.
fn cameras(scene: &Scene, random: usize) -> Vec<NamedView> {
    let mut cameras = scene.views.clone();
    let bounds = scene.bounds();
    let mut rng = SplitMix(SEED);
    let point = |rng: &mut SplitMix, y: [f32; 2]| {
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        Vec3::new(
            lerp(bounds.min.x, bounds.max.x, 0.1 + 0.8 * rng.unit()),
            lerp(y[0], y[1], rng.unit()),
            lerp(bounds.min.z, bounds.max.z, 0.1 + 0.8 * rng.unit()),
        )
    };
    while cameras.len() < scene.views.len() + random {
        let eye = point(&mut rng, [1.0, 8.0]);
        let target = point(&mut rng, [0.0, 12.0]);
        if eye.distance(target) < 2.0 {
            continue;
        }
        let k = cameras.len() - scene.views.len();
        cameras.push(NamedView {
            name: format!("random {k} (--eye {} --target {})", csv(eye), csv(target)),
            eye,
            target,
            fov_y_deg: 40.0 + 50.0 * rng.unit(),
            ortho_half_height_m: None,
        });
    }
    cameras
}

fn csv(v: Vec3) -> String {
    format!("{:.2},{:.2},{:.2}", v.x, v.y, v.z)
}

/// The frames of `plan`, each camera's plus the issue's frame: in CI every named view at
/// every size of CI's grid and of the cycles of the windows up to 1280x720, each random camera
/// at [`RANDOM_SIZES_CI`] of those; in the full run every camera at every size of the full
/// grid and of all the cycles.
fn cases(cameras: &[NamedView], plan: Plan) -> Vec<Case> {
    let grid: Vec<u32> = match plan {
        Plan::Full => grid_full(),
        Plan::Ci => GRID_CI.to_vec(),
    };
    let mut grid_sizes: Vec<[u32; 2]> = Vec::new();
    for &w in &grid {
        for &h in &grid {
            grid_sizes.push([w, h]);
        }
    }
    let windows: &[[u32; 2]] = match plan {
        Plan::Full => &WINDOWS,
        Plan::Ci => &WINDOWS[..5],
    };
    let mut cycle_sizes: Vec<[u32; 2]> = Vec::new();
    for &window in windows {
        cycle_sizes.extend(glossy_viewer::resize_cycle(window));
    }
    let mut cases = Vec::new();
    let mut rng = SplitMix(SEED ^ 0x5151);
    for (camera, view) in cameras.iter().enumerate() {
        let random = view.name.starts_with("random");
        let mut sizes: Vec<[u32; 2]> = if plan == Plan::Ci && random {
            // Some of the grid and the cycles per random camera, different for each.
            let all: Vec<[u32; 2]> = grid_sizes.iter().chain(&cycle_sizes).copied().collect();
            (0..RANDOM_SIZES_CI)
                .map(|_| all[rng.below(all.len())])
                .collect()
        } else {
            let mut all = grid_sizes.clone();
            all.extend(cycle_sizes.iter().copied());
            all
        };
        sizes.push([223, 48]);
        let mut seen = std::collections::HashSet::new();
        sizes.retain(|s| seen.insert(*s));
        cases.extend(sizes.into_iter().map(|size| Case { camera, size }));
    }
    cases
}

/// Renders every case on a thread of its own; fails on a frame timeout, on any other error,
/// or when the thread is stuck past the watchdog.
fn sweep(scene: Scene, cameras: Vec<NamedView>, cases: Vec<Case>) -> Outcome {
    let (sender, receiver) = mpsc::channel::<Message>();
    let started = Instant::now();
    let thread_cases = cases.clone();
    let worker = std::thread::Builder::new()
        .name("sweep".into())
        .spawn(move || render_all(&scene, &cameras, &thread_cases, &sender))
        .expect("spawn the sweep's thread");
    let mut seconds = Vec::with_capacity(cases.len());
    let mut hung = Vec::new();
    let mut current = 0usize;
    loop {
        match receiver.recv_timeout(FRAME_TIMEOUT + BACKSTOP_GRACE) {
            Ok(Message::Frame(s)) => {
                seconds.push(s);
                current += 1;
            }
            Ok(Message::Hung(error)) => {
                eprintln!("hung: {error}");
                hung.push(error);
                seconds.push(FRAME_TIMEOUT.as_secs_f64());
                current += 1;
            }
            Ok(Message::Failed(error)) => panic!("{error}"),
            Ok(Message::Done) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => panic!(
                "frame {current} ({:?}) has not finished in {} s, past the watchdog's {} s: \
                 the driver is stuck outside the renderer's wait",
                cases.get(current),
                (FRAME_TIMEOUT + BACKSTOP_GRACE).as_secs(),
                FRAME_TIMEOUT.as_secs()
            ),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                let _ = worker.join();
                panic!("the sweep's thread ended without a result (it panicked)");
            }
        }
    }
    let _ = worker.join();
    assert!(
        hung.is_empty(),
        "{} of {} frames did not finish within {} s: {hung:#?}",
        hung.len(),
        cases.len(),
        FRAME_TIMEOUT.as_secs()
    );
    Outcome {
        seconds,
        wall_s: started.elapsed().as_secs_f64(),
    }
}

enum Message {
    Frame(f64),
    /// A frame past the watchdog, in a survey.
    Hung(String),
    Failed(String),
    Done,
}

/// A device with the scene uploaded.
struct Device {
    gpu: Gpu,
    renderer: Renderer,
    scene: GpuScene,
}

impl Device {
    fn open(scene: &Scene, options: &RenderOptions) -> Result<Self, String> {
        let mut gpu = Gpu::new(BackendChoice::Auto)
            .map_err(|e| format!("the sweep needs an adapter: {e}"))?;
        gpu.set_frame_timeout(FRAME_TIMEOUT)
            .map_err(|e| e.to_string())?;
        let renderer = Renderer::new(&gpu.device, OFFSCREEN_FORMAT, options.clip_method)
            .map_err(|e| e.to_string())?;
        let scene = GpuScene::new(&gpu.device, &gpu.queue, renderer.pipelines(), scene)
            .map_err(|e| e.to_string())?;
        Ok(Self {
            gpu,
            renderer,
            scene,
        })
    }

    /// Leaks it all: the device still runs a frame, and dropping any of it would wait.
    fn abandon(self) {
        std::mem::forget((self.renderer, self.scene));
        self.gpu.abandon();
    }
}

fn render_all(
    scene: &Scene,
    cameras: &[NamedView],
    cases: &[Case],
    sender: &mpsc::Sender<Message>,
) {
    let survey = std::env::var("GLOSSY_SWEEP_SURVEY").is_ok_and(|v| v == "1");
    let options = RenderOptions::default();
    let mut device = match Device::open(scene, &options) {
        Ok(device) => device,
        Err(e) => {
            let _ = sender.send(Message::Failed(e));
            return;
        }
    };
    let info = &device.gpu.info;
    eprintln!(
        "adapter: {} ({}, {})",
        info.name,
        device.gpu.backend_name(),
        info.driver_info
    );
    for case in cases {
        let view = &cameras[case.camera];
        let camera = camera_for_view(view, case.size);
        let start = Instant::now();
        let Device {
            gpu,
            renderer,
            scene: gpu_scene,
        } = &mut device;
        let rendered = render_to_image(gpu, renderer, gpu_scene, &camera, case.size, &options);
        let seconds = start.elapsed().as_secs_f64();
        let error = match rendered {
            Ok((image, _)) => {
                assert_eq!(image.dimensions(), (case.size[0], case.size[1]));
                let _ = sender.send(Message::Frame(seconds));
                continue;
            }
            Err(error) => error,
        };
        let text = format!(
            "view `{}` at {}x{}: {error}",
            view.name, case.size[0], case.size[1]
        );
        if !matches!(error, RenderError::FrameTimeout { .. }) {
            let _ = sender.send(Message::Failed(text));
            return;
        }
        device.abandon();
        if !survey {
            let _ = sender.send(Message::Failed(text));
            return;
        }
        let _ = sender.send(Message::Hung(text));
        device = match Device::open(scene, &options) {
            Ok(device) => device,
            Err(e) => {
                let _ = sender.send(Message::Failed(e));
                return;
            }
        };
    }
    let _ = sender.send(Message::Done);
}

/// Every frame within [`MEDIAN_FACTOR`] times its camera's median plus [`FLOOR_S`].
fn check_bounds(cameras: &[NamedView], cases: &[Case], outcome: &Outcome) {
    let mut slow = Vec::new();
    for (k, view) in cameras.iter().enumerate() {
        let mine: Vec<(usize, f64)> = cases
            .iter()
            .zip(&outcome.seconds)
            .enumerate()
            .filter(|(_, (c, _))| c.camera == k)
            .map(|(i, (_, &s))| (i, s))
            .collect();
        let times: Vec<f64> = mine.iter().map(|&(_, s)| s).collect();
        let median = median(&times);
        let bound = MEDIAN_FACTOR * median + FLOOR_S;
        let max = times.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "  {}: {} frames, median {:.0} ms, slowest {:.0} ms (bound {:.1} s)",
            view.name,
            times.len(),
            median * 1e3,
            max * 1e3,
            bound
        );
        for &(i, s) in &mine {
            if s > bound {
                slow.push(format!(
                    "view `{}` at {}x{}: {s:.1} s, above {bound:.1} s",
                    view.name, cases[i].size[0], cases[i].size[1]
                ));
            }
        }
    }
    eprintln!(
        "sweep: {} frames in {:.1} s",
        outcome.seconds.len(),
        outcome.wall_s
    );
    assert!(slow.is_empty(), "frames slower than their bound: {slow:#?}");
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    match sorted.len() {
        0 => 0.0,
        n if n % 2 == 0 => (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0,
        n => sorted[n / 2],
    }
}

/// SplitMix64: seeded and portable, so every run sweeps the same cameras.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in 0..n.
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn the_plans_cover_the_issue_frame_and_the_viewer_cycles() {
    let views = vec![NamedView {
        name: "paper".into(),
        eye: Vec3::new(0.0, 1.7, 0.0),
        target: Vec3::new(0.0, 1.0, -10.0),
        fov_y_deg: 50.0,
        ortho_half_height_m: None,
    }];
    for plan in [Plan::Ci, Plan::Full] {
        let cases = cases(&views, plan);
        let has = |size: [u32; 2]| cases.iter().any(|c| c.size == size);
        assert!(has([223, 48]) && has([1, 1]) && has([320, 320]), "{plan:?}");
        for size in glossy_viewer::resize_cycle([256, 192]) {
            assert!(has(size), "{plan:?} lacks {size:?}");
        }
    }
    assert!(cases(&views, Plan::Full).len() > cases(&views, Plan::Ci).len());
}
