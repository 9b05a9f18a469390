//! The passes of a renderer frame: the main pass with each reflector's stencil reference, a
//! glossy-reflect reflection (its mirrored pass culled and scissored by the reflector set), a
//! peer technique, the environment behind the scene, and the stencil-mask debug view.

use super::{Peers, BACKGROUND};
use crate::culling::Frustum;
use crate::environment::{Background, BackgroundPass, BLURRED_BACKGROUND_ALPHA};
use crate::peers::{PeerInputs, PeerStats};
use crate::reflection_lod::{MirroredLod, ReflectionLod};
use crate::scene_gpu::{DrawCounts, GpuScene, ScenePipelines, ViewUniforms, MAIN_DEPTH_FORMAT};
use crate::timing::GpuTimer;
use crate::RenderError;
use glossy_reflect::fullscreen::{
    color_pass, read_only_depth_stencil, ColorTarget, Fullscreen, FullscreenPipeline,
};
use glossy_reflect::{
    mirrored_frustum, CameraView, ChosenReflector, CompositeTarget, EnvironmentMap, FloorDepth,
    GlossyReflector, NdcRect, PreparedFrame, ReflectionModel, ReflectionRecorder, ReflectorPlane,
    ReflectorSet,
};

/// What the main pass needs.
pub(super) struct MainPass<'a> {
    /// The environment behind the scene: the pass, the map and what to show.
    pub(super) background: Option<(&'a BackgroundPass, &'a EnvironmentMap, Background)>,
    pub(super) pipelines: &'a ScenePipelines,
    pub(super) view: &'a (wgpu::Buffer, wgpu::BindGroup),
    pub(super) scene: &'a GpuScene,
    pub(super) camera: &'a CameraView,
    pub(super) output: &'a wgpu::TextureView,
    pub(super) depth_stencil: &'a wgpu::TextureView,
    pub(super) floor_texture: bool,
    pub(super) stencil_references: &'a [u32],
    pub(super) culling: bool,
}

/// What [`prepare_background`] needs.
pub(super) struct BackgroundInputs<'a> {
    pub(super) device: &'a wgpu::Device,
    pub(super) queue: &'a wgpu::Queue,
    pub(super) reflector: &'a GlossyReflector,
    pub(super) output_format: wgpu::TextureFormat,
    pub(super) scene: &'a GpuScene,
    pub(super) camera: &'a CameraView,
}

/// The background of a scene with an environment: builds the pass on first use and uploads
/// this frame's camera.
pub(super) fn prepare_background<'a>(
    pass: &'a mut Option<BackgroundPass>,
    inputs: &BackgroundInputs<'a>,
) -> Option<(&'a BackgroundPass, &'a EnvironmentMap, Background)> {
    let environment = inputs.scene.environment()?;
    let pass = pass.get_or_insert_with(|| {
        BackgroundPass::new(
            inputs.device,
            inputs.reflector,
            inputs.output_format,
            MAIN_DEPTH_FORMAT,
        )
    });
    let alpha = match environment.background {
        Background::Blurred => BLURRED_BACKGROUND_ALPHA,
        _ => 0.0,
    };
    pass.prepare(
        inputs.queue,
        inputs.camera.clip_from_world().inverse(),
        alpha,
        None,
    );
    Some((pass, &environment.map, environment.background))
}

/// The main pass: the scene, each drawn reflector writing its stencil reference.
pub(super) fn record_main(
    encoder: &mut wgpu::CommandEncoder,
    main: &MainPass<'_>,
    timer: Option<&GpuTimer>,
) -> DrawCounts {
    let clear = match main.background {
        Some((_, _, Background::Color([r, g, b]))) => wgpu::Color {
            r: f64::from(r),
            g: f64::from(g),
            b: f64::from(b),
            a: 1.0,
        },
        _ => BACKGROUND,
    };
    encoder.push_debug_group("main scene");
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("main scene"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: main.output,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: main.depth_stencil,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(0),
                store: wgpu::StoreOp::Store,
            }),
        }),
        timestamp_writes: timer.and_then(|t| t.pass_writes("main")),
        occlusion_query_set: None,
        multiview_mask: None,
    });
    if let Some((pass_state, map, background)) = main.background {
        if !matches!(background, Background::Color(_)) {
            pass_state.draw(&mut pass, map);
        }
    }
    let frustum = main
        .culling
        .then(|| Frustum::from_clip(main.camera.clip_from_world()));
    let counts = main.scene.draw_main(
        &mut pass,
        main.pipelines,
        &main.view.1,
        main.camera.eye_world(),
        main.floor_texture,
        main.stencil_references,
        frustum.as_ref(),
    );
    drop(pass);
    encoder.pop_debug_group();
    counts
}

/// What one glossy-reflect reflection's passes need.
pub(super) struct ReflectionDraw<'a> {
    pub(super) device: &'a wgpu::Device,
    pub(super) queue: &'a wgpu::Queue,
    pub(super) pipelines: &'a ScenePipelines,
    pub(super) view: &'a (wgpu::Buffer, wgpu::BindGroup),
    pub(super) scene: &'a GpuScene,
    /// The frame's reflector set, which culls the mirrored pass.
    pub(super) set: &'a ReflectorSet,
    /// The reflector drawn.
    pub(super) chosen: ChosenReflector,
    pub(super) light_dir: [f32; 4],
    pub(super) output: &'a wgpu::TextureView,
    pub(super) depth_stencil: &'a wgpu::TextureView,
    pub(super) size: [u32; 2],
    /// Which levels of detail the mirrored pass draws (issue 24).
    pub(super) lod: ReflectionLod,
    /// The reflector's own model, whose blur a coarser level may hide.
    pub(super) model: ReflectionModel,
}

/// One reflector's mirrored pass (culled and scissored to its footprint grown by the
/// reflection's reach) and the reflection's own passes. Returns what the mirrored pass drew
/// and its scissor where smaller than the buffer.
pub(super) fn record_reflection(
    encoder: &mut wgpu::CommandEncoder,
    prepared: &PreparedFrame,
    recorder: ReflectionRecorder<'_>,
    pass: &ReflectionDraw<'_>,
    timer: Option<&GpuTimer>,
) -> Result<(DrawCounts, Option<[u32; 4]>), RenderError> {
    let view = prepared.view();
    pass.queue.write_buffer(
        &pass.view.0,
        0,
        bytemuck::bytes_of(&ViewUniforms {
            clip_from_world: view.clip_from_world.to_cols_array_2d(),
            clip_plane: view.clip_plane_world.to_array(),
            light_dir: pass.light_dir,
        }),
    );
    let timestamps = timer.and_then(|t| t.reflector_timestamps(prepared.recorded_passes()));
    let reflection_size = prepared.reflection_size();
    let culling = pass.set.mirrored_culling(
        &pass.chosen,
        view,
        prepared.reach_texels(),
        pass.size,
        reflection_size,
    );
    let scissor = culling.as_ref().and_then(|c| c.scissor);
    let culled = culling.map(|c| Frustum::from(c.frustum));
    // Reflection LOD (issue 24): the per-pass inputs of each object's level choice.
    let lod = MirroredLod::new(
        pass.lod,
        view,
        reflection_size,
        &pass.model,
        pass.scene.reflectors()[pass.chosen.index].plane,
    );
    let mut counts = DrawCounts::default();
    recorder.record(
        pass.device,
        encoder,
        &CompositeTarget {
            color: pass.output,
            resolve_target: None,
            floor: FloorDepth::Stencil(pass.depth_stencil),
        },
        timestamps,
        |render_pass, view| {
            if let Some([x, y, width, height]) = scissor {
                render_pass.set_scissor_rect(x, y, width, height);
            }
            counts = pass.scene.draw_reflected(
                render_pass,
                pass.pipelines,
                &pass.view.1,
                view,
                Some(pass.chosen.index),
                culled.as_ref(),
                Some(&lod),
            );
        },
    )?;
    Ok((counts, scissor.filter(|s| s[2..] != reflection_size)))
}

/// What a peer technique's passes need.
pub(super) struct PeerPass<'a> {
    pub(super) inputs: &'a PeerInputs<'a>,
    pub(super) pipelines: &'a ScenePipelines,
    pub(super) scene: &'a GpuScene,
    pub(super) reflector: usize,
    pub(super) light_dir: [f32; 4],
    pub(super) output: &'a wgpu::TextureView,
    pub(super) depth_stencil: &'a wgpu::TextureView,
    pub(super) culling: bool,
    /// The environment, drawn first into each mirrored render (`None`: the scene has none).
    pub(super) sky: Option<(&'a BackgroundPass, &'a EnvironmentMap)>,
}

/// The peers' sky: the environment drawn into their mirrored view as their own engines do
/// (three.js Reflector, drei, UE's planar reflections), each pixel the main camera's ray
/// mirrored about `plane` (the mirrored view has the main camera's pixels).
pub(super) fn prepare_mirrored_background<'a>(
    pass: &'a mut Option<BackgroundPass>,
    inputs: &BackgroundInputs<'a>,
    plane: ReflectorPlane,
) -> Option<(&'a BackgroundPass, &'a EnvironmentMap)> {
    let environment = inputs.scene.environment()?;
    let pass = pass.get_or_insert_with(|| {
        BackgroundPass::new(
            inputs.device,
            inputs.reflector,
            inputs.output_format,
            glossy_reflect::REFLECTION_DEPTH_FORMAT,
        )
    });
    pass.prepare(
        inputs.queue,
        inputs.camera.clip_from_world().inverse(),
        0.0,
        Some(plane.as_vec4()),
    );
    Some((pass, &environment.map))
}

/// A peer technique on one reflector. Returns what its mirrored renders drew, summed, and its
/// statistics.
pub(super) fn record_peer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    encoder: &mut wgpu::CommandEncoder,
    peers: &mut Peers,
    pass: &PeerPass<'_>,
    timer: Option<&GpuTimer>,
) -> Result<(DrawCounts, PeerStats), RenderError> {
    let peer_views = &peers.views;
    let mut next = 0usize;
    let mut counts = DrawCounts::default();
    let stats = peers.frame.record(
        device,
        queue,
        &peers.reflector,
        encoder,
        pass.inputs,
        pass.output,
        pass.depth_stencil,
        timer.map(|t| t as &dyn crate::peers::PassTimer),
        |render_pass, view| {
            // Each mirrored render gets its own uniform buffer: all of them execute after
            // every write of this frame (see PeerFrame::record).
            let Some((buffer, bind_group)) = peer_views.get(next) else {
                return;
            };
            next += 1;
            queue.write_buffer(
                buffer,
                0,
                bytemuck::bytes_of(&ViewUniforms {
                    clip_from_world: view.clip_from_world.to_cols_array_2d(),
                    clip_plane: view.clip_plane_world.to_array(),
                    light_dir: pass.light_dir,
                }),
            );
            if let Some((sky, map)) = pass.sky {
                sky.draw(render_pass, map);
            }
            // Peers blur at full resolution with wide kernels: cull against the whole
            // mirrored view only.
            let frustum = pass
                .culling
                .then(|| Frustum::from(mirrored_frustum(view, NdcRect::FULL)));
            let drawn = pass.scene.draw_reflected(
                render_pass,
                pass.pipelines,
                bind_group,
                view,
                Some(pass.reflector),
                frustum.as_ref(),
                None,
            );
            counts = counts + drawn;
        },
    )?;
    Ok((counts, stats))
}

/// Shows the reflectors' stencil masks: white inside any, black outside.
pub(super) fn record_mask(
    pipeline: &wgpu::RenderPipeline,
    encoder: &mut wgpu::CommandEncoder,
    output: &wgpu::TextureView,
    depth_stencil: &wgpu::TextureView,
) {
    encoder.push_debug_group("debug stencil mask");
    let mut pass = color_pass(
        encoder,
        "debug stencil mask",
        ColorTarget::clear(output, wgpu::Color::BLACK),
        Some(read_only_depth_stencil(depth_stencil)),
        None,
    );
    pass.set_pipeline(pipeline);
    pass.set_stencil_reference(0);
    pass.draw(0..3, 0..1);
    drop(pass);
    encoder.pop_debug_group();
}

/// Stencil state that passes inside every reflector's mask (a stencil value other than the
/// reference 0 that everything else writes), writing nothing.
fn any_reflector_stencil() -> wgpu::StencilState {
    let face = wgpu::StencilFaceState {
        compare: wgpu::CompareFunction::NotEqual,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: wgpu::StencilOperation::Keep,
    };
    wgpu::StencilState {
        front: face,
        back: face,
        read_mask: glossy_reflect::StencilMask::DEFAULT.read_mask,
        write_mask: 0,
    }
}

/// WGSL of the stencil-mask debug view.
pub const MASK_SHADER: &str = include_str!("mask.wgsl");

pub(super) fn mask_pipeline(
    device: &wgpu::Device,
    fullscreen: &Fullscreen,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("debug stencil mask"),
        source: wgpu::ShaderSource::Wgsl(MASK_SHADER.into()),
    });
    fullscreen.pipeline(
        device,
        &FullscreenPipeline {
            label: "debug stencil mask",
            bind_group_layouts: &[],
            module: &module,
            fragment_entry: "fs_main",
            constants: &[],
            target: format.into(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: MAIN_DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: any_reflector_stencil(),
                bias: wgpu::DepthBiasState::default(),
            }),
            sample_count: 1,
        },
    )
}
