//! The typed pass chain refuses what the types cannot: a prepared frame recorded on a frame
//! that was prepared again since, and a composite target whose floor depth is the other mask's.
//! (Order itself is in the types: each step consumes the one before.)

#[allow(dead_code)]
#[path = "../examples/minimal_floor.rs"]
mod minimal_floor;

use glam::Vec3;
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, DepthConvention, FloorDepth, FrameInputs,
    GlossyReflector, ReflectError, ReflectionModel, ReflectorDescriptor, ReflectorPlane,
    StencilMask,
};

const SIZE: [u32; 2] = [64, 48];

fn inputs(eye_height_m: f32) -> FrameInputs<'static> {
    FrameInputs {
        camera: CameraView::look_at(
            Vec3::new(0.0, eye_height_m, 5.0),
            Vec3::ZERO,
            60.0,
            SIZE[0] as f32 / SIZE[1] as f32,
            0.1,
            100.0,
        ),
        depth: DepthConvention::Standard,
        plane: ReflectorPlane::horizontal(0.0),
        output_size: SIZE,
        model: ReflectionModel::default(),
        clip_method: ClipMethod::ObliqueNearPlane,
        environment: None,
        floor_textures: None,
        stencil_reference: StencilMask::DEFAULT.reference,
        background: FrameInputs::NO_BACKGROUND,
    }
}

fn view(device: &wgpu::Device, format: wgpu::TextureFormat) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("pass chain test target"),
            size: wgpu::Extent3d {
                width: SIZE[0],
                height: SIZE[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

#[test]
fn stale_prepares_and_the_other_masks_floor_are_errors() {
    let (device, queue) = minimal_floor::open_device().expect("device");
    let descriptor = ReflectorDescriptor::new(
        wgpu::TextureFormat::Rgba8UnormSrgb,
        wgpu::TextureFormat::Depth24PlusStencil8,
    );
    let reflector = GlossyReflector::new(&device, &descriptor).expect("reflector");
    let mut frame = reflector.create_frame(&device);
    let first = frame
        .prepare(&device, &queue, &reflector, &inputs(1.5))
        .expect("prepare");
    let second = frame
        .prepare(&device, &queue, &reflector, &inputs(1.8))
        .expect("prepare");
    match frame.recorder(&reflector, &first) {
        Err(ReflectError::StalePrepare { prepared, frame }) => {
            assert_eq!((prepared, frame), (1, 2))
        }
        other => panic!("a stale prepare recorded: {other:?}"),
    }
    // Another frame's prepare is refused too.
    let other = reflector.create_frame(&device);
    assert!(matches!(
        other.recorder(&reflector, &second),
        Err(ReflectError::OtherFrame)
    ));

    let color = view(&device, wgpu::TextureFormat::Rgba8UnormSrgb);
    let depth = view(&device, wgpu::TextureFormat::Depth24PlusStencil8);
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("pass chain test"),
    });
    let target = CompositeTarget {
        color: &color,
        resolve_target: None,
        floor: FloorDepth::Sampled(&depth),
    };
    let mut drawn = false;
    let error = frame
        .recorder(&reflector, &second)
        .expect("the last prepare records")
        .record(&device, &mut encoder, &target, None, |_, _| drawn = true)
        .expect_err("the stencil mask's composite given a sampled depth");
    assert!(!drawn, "nothing is recorded before the target is checked");
    assert_eq!(
        error.to_string(),
        "the reflector's floor mask is FloorMask::Stencil, but the composite target's floor is \
         FloorDepth::Sampled"
    );
    // The step-by-step chain checks it at the composite.
    let recorder = frame.recorder(&reflector, &second).expect("recorder");
    let pass = recorder.begin_reflected_pass(&mut encoder, None);
    let filtered = pass.finish().filter(&mut encoder, None);
    assert!(matches!(
        filtered.composite(&device, &mut encoder, &target, None),
        Err(ReflectError::FloorDepth { .. })
    ));
    let good = CompositeTarget {
        floor: FloorDepth::Stencil(&depth),
        ..target
    };
    frame
        .recorder(&reflector, &second)
        .expect("recorder")
        .record(&device, &mut encoder, &good, None, |_, _| drawn = true)
        .expect("record");
    assert!(drawn);
    queue.submit([encoder.finish()]);
    device.poll(wgpu::PollType::wait_indefinitely()).ok();
}
