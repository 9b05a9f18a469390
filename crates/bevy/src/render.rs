//! The render-world half of the plugin: extraction of the (camera, floor) pairs, and the
//! [`Core3d`] system that turns a mirrored camera's image into a glossy reflection on its
//! camera's HDR target, between the main opaque and transparent passes.

use crate::{floor_plane, to_glam_mat4, GlossyFloor, GlossyLinks, GlossyMirrorCamera};
use bevy::core_pipeline::core_3d::{main_opaque_pass_3d, main_transparent_pass_3d};
use bevy::core_pipeline::schedule::Core3d;
use bevy::core_pipeline::Core3dSystems;
use bevy::platform::collections::hash_map::Entry;
use bevy::platform::collections::{HashMap, HashSet};
use bevy::prelude::*;
use bevy::render::render_asset::RenderAssets;
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::sync_world::RenderEntity;
use bevy::render::texture::GpuImage;
use bevy::render::view::{ExtractedView, ViewDepthStencilTexture, ViewTarget};
use bevy::render::{Extract, ExtractSchedule, RenderApp};
use glossy_reflect::fullscreen::FullscreenPipeline;
use glossy_reflect::{
    CameraView, ClipMethod, CompositeTarget, DepthConvention, FloorDepth, FloorMask, FrameInputs,
    GlossyReflector, ReflectionFrame, ReflectionModel, ReflectorDescriptor, ReflectorPlane,
    REFLECTION_DEPTH_FORMAT,
};
use wgpu::util::DeviceExt;

/// WGSL of the pass that copies a mirrored camera's image into a reflection frame.
pub const MIRROR_SHADER: &str = include_str!("mirror.wgsl");

/// Keep in sync with `MirrorUniforms` in mirror.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct MirrorUniforms {
    bevy_world_from_clip: [[f32; 4]; 4],
    reflect_clip_from_world: [[f32; 4]; 4],
    sizes: [f32; 4],
}
const _: () = assert!(size_of::<MirrorUniforms>() == 144);

/// Identifies the reflection frame of one (camera, floor) pair: main-world entities.
type PairKey = (Entity, Entity);

/// One floor as a view sees it, extracted each frame.
#[derive(Clone, Debug)]
struct ExtractedFloor {
    key: PairKey,
    model: ReflectionModel,
    plane: ReflectorPlane,
    /// The render-world entity of the mirrored camera's view.
    mirror_view: Entity,
    mirror_image: AssetId<Image>,
}

/// The floors of a managed camera's view, with the camera in glossy-reflect's conventions.
#[derive(Component, Clone, Debug)]
struct GlossyViewFloors {
    /// The camera with a [0, 1] finite projection of the same x and y rows and near plane as
    /// Bevy's, whose own (reversed z, infinite far plane: [`DepthConvention::ReverseZInfinite`])
    /// wrote the depth buffer.
    camera: CameraView,
    floors: Vec<ExtractedFloor>,
}

/// The copy pass of mirror.wgsl for one reflection format and mirrored depth (multisampled or
/// not).
struct MirrorPipeline {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

/// A reflector with the frames made from it.
#[derive(Default)]
struct RenderState {
    /// By (HDR format, sample count) of the views.
    reflectors: HashMap<(wgpu::TextureFormat, u32), GlossyReflector>,
    /// By pair, with the key of the reflector they belong to.
    frames: HashMap<PairKey, ((wgpu::TextureFormat, u32), ReflectionFrame)>,
    /// By (reflection format, whether the mirrored camera's depth is multisampled).
    mirror_pipelines: HashMap<(wgpu::TextureFormat, bool), MirrorPipeline>,
    /// Pairs already warned about, so a persistent error logs once.
    warned: HashSet<PairKey>,
}

#[derive(Resource, Default)]
struct GlossyRenderState(RenderState);

pub(crate) fn build(app: &mut App) {
    let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
        return;
    };
    render_app
        .init_resource::<GlossyRenderState>()
        .add_systems(ExtractSchedule, extract_floors)
        .add_systems(
            Core3d,
            glossy_reflections
                .after(main_opaque_pass_3d)
                .before(main_transparent_pass_3d)
                .in_set(Core3dSystems::MainPass),
        );
}

#[allow(clippy::type_complexity)]
fn extract_floors(
    mut commands: Commands,
    mut state: ResMut<GlossyRenderState>,
    previous: Query<Entity, With<GlossyViewFloors>>,
    cameras: Extract<
        Query<(
            Entity,
            RenderEntity,
            &Camera,
            &GlobalTransform,
            &Projection,
            &GlossyLinks,
        )>,
    >,
    mirrors: Extract<Query<&RenderEntity, With<GlossyMirrorCamera>>>,
    floors: Extract<Query<(&GlossyFloor, &GlobalTransform)>>,
) {
    for entity in &previous {
        commands.entity(entity).remove::<GlossyViewFloors>();
    }
    let mut live = HashSet::new();
    for (main, render_entity, camera, transform, projection, links) in &cameras {
        let Projection::Perspective(perspective) = projection else {
            continue;
        };
        if !camera.is_active {
            continue;
        }
        let floors: Vec<ExtractedFloor> = links
            .0
            .iter()
            .filter_map(|link| {
                let (glossy, floor_transform) = floors.get(link.floor).ok()?;
                let mirror_view = mirrors.get(link.mirror).ok()?.id();
                let key = (main, link.floor);
                live.insert(key);
                Some(ExtractedFloor {
                    key,
                    model: glossy.model(),
                    plane: floor_plane(floor_transform),
                    mirror_view,
                    mirror_image: link.image.id(),
                })
            })
            .collect();
        if floors.is_empty() {
            continue;
        }
        let camera_view = CameraView {
            view_from_world: to_glam_mat4(transform.to_matrix().inverse()),
            clip_from_view: glam::Mat4::perspective_rh(
                perspective.fov,
                perspective.aspect_ratio,
                perspective.near,
                perspective.far,
            ),
        };
        commands.entity(render_entity).insert(GlossyViewFloors {
            camera: camera_view,
            floors,
        });
    }
    let state = &mut state.0;
    state.frames.retain(|key, _| live.contains(key));
    state.warned.retain(|key| live.contains(key));
}

fn mirror_pipeline(
    device: &wgpu::Device,
    reflector: &GlossyReflector,
    format: wgpu::TextureFormat,
    multisampled: bool,
) -> MirrorPipeline {
    let texture = |binding: u32| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    };
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("glossy-bevy mirrored image"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: wgpu::BufferSize::new(size_of::<MirrorUniforms>() as u64),
                },
                count: None,
            },
            texture(1),
            if multisampled {
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: true,
                    },
                    count: None,
                }
            } else {
                texture(2)
            },
        ],
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("glossy-bevy mirrored image"),
        source: wgpu::ShaderSource::Wgsl(MIRROR_SHADER.into()),
    });
    let pipeline = reflector.fullscreen().pipeline(
        device,
        &FullscreenPipeline {
            label: "glossy-bevy mirrored image",
            bind_group_layouts: &[&layout],
            module: &module,
            fragment_entry: if multisampled {
                "fs_main_msaa"
            } else {
                "fs_main"
            },
            constants: &[],
            target: wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: REFLECTION_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            sample_count: 1,
        },
    );
    MirrorPipeline { layout, pipeline }
}

fn depth_only(texture: &wgpu::Texture) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("glossy-bevy depth only"),
        aspect: wgpu::TextureAspect::DepthOnly,
        ..Default::default()
    })
}

/// Runs for every view with floors: for each, copy the mirrored camera's image into the frame,
/// filter, and composite onto the view's HDR target.
#[allow(clippy::too_many_arguments)]
fn glossy_reflections(
    view: ViewQuery<(&ViewTarget, &ViewDepthStencilTexture, &GlossyViewFloors)>,
    mirrors: Query<(&ExtractedView, &ViewDepthStencilTexture)>,
    images: Res<RenderAssets<GpuImage>>,
    mut state: ResMut<GlossyRenderState>,
    render_device: Res<RenderDevice>,
    render_queue: Res<RenderQueue>,
    mut ctx: RenderContext,
) {
    let (target, depth, view_floors) = view.into_inner();
    let device = render_device.wgpu_device();
    let queue: &wgpu::Queue = &render_queue;
    let depth_texture: &wgpu::Texture = depth.texture();
    let sample_count = depth_texture.sample_count();
    let size = depth_texture.size();
    let output_format = target.main_texture_format();
    let reflector_key = (output_format, sample_count);
    let RenderState {
        reflectors,
        frames,
        mirror_pipelines,
        warned,
    } = &mut state.0;
    let reflector = match reflectors.entry(reflector_key) {
        Entry::Occupied(slot) => slot.into_mut(),
        Entry::Vacant(slot) => {
            let mut descriptor = ReflectorDescriptor::new(output_format, depth_texture.format());
            descriptor.sample_count = sample_count;
            descriptor.floor_mask = FloorMask::DEPTH;
            match GlossyReflector::new(device, &descriptor) {
                Ok(reflector) => slot.insert(reflector),
                Err(error) => {
                    if warned.insert((Entity::PLACEHOLDER, Entity::PLACEHOLDER)) {
                        error!("glossy-bevy: cannot create the reflector: {error}");
                    }
                    return;
                }
            }
        }
    };
    let reflector = &*reflector;
    let color_format = reflector.reflection_color_format();
    let main_depth = depth_only(depth_texture);
    let (color, resolve_target) = match target.sampled_main_texture_view() {
        Some(multisampled) => (&**multisampled, Some(&**target.main_texture_view())),
        None => (&**target.main_texture_view(), None),
    };
    for floor in &view_floors.floors {
        let (Ok((mirror_view, mirror_depth)), Some(mirror_image)) = (
            mirrors.get(floor.mirror_view),
            images.get(floor.mirror_image),
        ) else {
            // The mirrored camera has not rendered yet (its first frame).
            continue;
        };
        let entry = frames
            .entry(floor.key)
            .or_insert_with(|| (reflector_key, reflector.create_frame(device)));
        if entry.0 != reflector_key {
            *entry = (reflector_key, reflector.create_frame(device));
        }
        let frame = &mut entry.1;
        let prepared = match frame.prepare(
            device,
            queue,
            reflector,
            &FrameInputs {
                camera: view_floors.camera,
                // Bevy's perspective projections are all reversed z with an infinite far plane.
                depth: DepthConvention::ReverseZInfinite,
                plane: floor.plane,
                output_size: [size.width, size.height],
                model: floor.model,
                clip_method: ClipMethod::ObliqueNearPlane,
                environment: None,
                floor_textures: None,
                // The depth mask: no stencil.
                stencil_reference: 0,
                background: FrameInputs::NO_BACKGROUND,
            },
        ) {
            Ok(prepared) => prepared,
            Err(error) => {
                if warned.insert(floor.key) {
                    warn!(
                        "glossy-bevy: no reflection for floor {}: {error}",
                        floor.key.1
                    );
                }
                continue;
            }
        };
        let bevy_world_from_clip = to_glam_mat4(
            mirror_view.world_from_view.to_matrix() * mirror_view.clip_from_view.inverse(),
        );
        let source_size = mirror_image.texture.size();
        let reflection_size = prepared.reflection_size();
        let uniforms = MirrorUniforms {
            bevy_world_from_clip: bevy_world_from_clip.to_cols_array_2d(),
            reflect_clip_from_world: prepared.view().clip_from_world.to_cols_array_2d(),
            sizes: [
                source_size.width as f32,
                source_size.height as f32,
                reflection_size[0] as f32,
                reflection_size[1] as f32,
            ],
        };
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("glossy-bevy mirror uniforms"),
            contents: bytemuck::bytes_of(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let source_depth = depth_only(mirror_depth.texture());
        // The mirrored camera has the camera's MSAA (lib.rs), so its depth is multisampled then.
        let multisampled = mirror_depth.texture().sample_count() > 1;
        let mirror = mirror_pipelines
            .entry((color_format, multisampled))
            .or_insert_with(|| mirror_pipeline(device, reflector, color_format, multisampled));
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("glossy-bevy mirrored image"),
            layout: &mirror.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&mirror_image.texture_view),
                },
                wgpu::BindGroupEntry {
                    binding: if multisampled { 3 } else { 2 },
                    resource: wgpu::BindingResource::TextureView(&source_depth),
                },
            ],
        });
        let encoder = ctx.command_encoder();
        let composite = frame.recorder(reflector, &prepared).and_then(|recorder| {
            // The mirrored pass (cleared to the transparent background, depth 1) is the copy of
            // the mirrored camera's image.
            let mut pass = recorder.begin_reflected_pass(encoder, None);
            pass.set_pipeline(&mirror.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
            pass.finish().filter(encoder, None).composite(
                device,
                encoder,
                &CompositeTarget {
                    color,
                    resolve_target,
                    floor: FloorDepth::Sampled(&main_depth),
                },
                None,
            )
        });
        if let Err(error) = composite {
            if warned.insert(floor.key) {
                warn!(
                    "glossy-bevy: no reflection for floor {}: {error}",
                    floor.key.1
                );
            }
        }
    }
}
