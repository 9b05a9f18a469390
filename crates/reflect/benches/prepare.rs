//! CPU cost of [`ReflectionFrame::prepare`], the per-frame preparation of a glossy reflector:
//! validation, the mirrored view, the cached (or refitted) attenuation planes and the uniform
//! uploads. `cargo bench -p glossy-reflect`. Needs an adapter (lavapipe will do); without one it
//! says so and measures nothing.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use glossy_reflect::{
    Attenuation, CameraView, ClipMethod, FrameInputs, GlossyReflector, PaperModel,
    PlaneOrientation, ReflectorDescriptor, ReflectorPlane,
};

fn open_device() -> Option<(wgpu::Device, wgpu::Queue)> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
    // Mesa's lavapipe crashes in vkCmdBeginDebugUtilsLabelEXT, so no debug labels.
    descriptor.flags = wgpu::InstanceFlags::default().with_env() - wgpu::InstanceFlags::DEBUG;
    let instance = wgpu::Instance::new(descriptor);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).ok()?;
    let wanted = wgpu::Features::FLOAT32_BLENDABLE | wgpu::Features::FLOAT32_FILTERABLE;
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("prepare bench device"),
        required_features: adapter.features() & wanted,
        ..Default::default()
    }))
    .ok()
}

fn prepare(c: &mut Criterion) {
    let Some((device, queue)) = open_device() else {
        eprintln!("no Vulkan or GL adapter: skipping the prepare benchmarks");
        return;
    };
    let reflector = match GlossyReflector::new(
        &device,
        &ReflectorDescriptor::new(
            wgpu::TextureFormat::Rgba8UnormSrgb,
            wgpu::TextureFormat::Depth24PlusStencil8,
        ),
    ) {
        Ok(reflector) => reflector,
        Err(error) => {
            eprintln!("cannot create the reflector ({error}): skipping");
            return;
        }
    };
    let mut frame = reflector.create_frame(&device);
    let plane = ReflectorPlane::horizontal(0.0);
    let camera = |eye_height_m: f32| {
        CameraView::look_at(
            Vec3::new(0.0, eye_height_m, -2.0),
            Vec3::new(0.0, 1.0, -40.0),
            60.0,
            1.25,
            0.05,
            500.0,
        )
    };
    for (name, attenuation) in [
        (
            "planes 128",
            Attenuation::Planes {
                count: 128,
                orientation: PlaneOrientation::Tilted,
            },
        ),
        ("analytic", Attenuation::Analytic),
    ] {
        let settings = PaperModel {
            attenuation,
            ..PaperModel::default()
        };
        let inputs = |eye_height_m: f32| FrameInputs {
            camera: camera(eye_height_m),
            depth: glossy_reflect::DepthConvention::Standard,
            plane,
            output_size: [1280, 1024],
            model: glossy_reflect::ReflectionModel::Paper(settings),
            clip_method: ClipMethod::ClipDistance,
            environment: None,
            floor_textures: None,
            stencil_reference: 1,
            background: FrameInputs::NO_BACKGROUND,
        };
        c.bench_function(&format!("prepare/{name}, walking (fit cached)"), |b| {
            b.iter(|| {
                frame
                    .prepare(&device, &queue, &reflector, &inputs(1.65))
                    .map(|prepared| prepared.stats())
            })
        });
        let mut step = 0u32;
        c.bench_function(&format!("prepare/{name}, eye height changing"), |b| {
            b.iter(|| {
                step = step.wrapping_add(1);
                let height = 1.5 + 0.3 * ((step % 64) as f32 / 64.0);
                frame
                    .prepare(&device, &queue, &reflector, &inputs(height))
                    .map(|prepared| prepared.stats())
            })
        });
    }
    // Uploads accumulate in the queue until a submit; flush them.
    queue.submit([]);
}

criterion_group!(benches, prepare);
criterion_main!(benches);
