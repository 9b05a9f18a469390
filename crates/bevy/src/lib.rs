//! Glossy planar reflections for Bevy 0.20, on top of [`glossy_reflect`].
//!
//! Add [`GlossyReflectionPlugin`] to the app and a [`GlossyFloor`] to the entity whose mesh is
//! the reflecting plane (its local +Y is the plane's normal, its translation a point on it). Every
//! active [`Camera3d`] with [`Hdr`] then shows the floor's glossy reflection:
//!
//! ```no_run
//! use bevy::prelude::*;
//! use glossy_bevy::{GlossyFloor, GlossyReflectionPlugin};
//!
//! fn setup(mut commands: Commands, mut meshes: ResMut<Assets<Mesh>>,
//!          mut materials: ResMut<Assets<StandardMaterial>>) {
//!     commands.spawn((Camera3d::default(), bevy::camera::Hdr,
//!                     Transform::from_xyz(0.0, 1.6, 6.0).looking_at(Vec3::Y, Vec3::Y)));
//!     commands.spawn((
//!         Mesh3d(meshes.add(Plane3d::default().mesh().size(20.0, 20.0))),
//!         MeshMaterial3d(materials.add(glossy_bevy::floor_material(Color::srgb(0.05, 0.05, 0.06)))),
//!         GlossyFloor { roughness: 0.05, ..default() },
//!     ));
//! }
//! # fn main() {
//! App::new().add_plugins((DefaultPlugins, GlossyReflectionPlugin::default()))
//!     .add_systems(Startup, setup).run();
//! # }
//! ```
//!
//! # How it works
//!
//! For every pair of a camera and a floor the plugin spawns a mirrored camera
//! ([`GlossyMirrorCamera`]): Bevy's own camera, with the camera's transform reflected about the
//! plane, [`Camera::invert_culling`], an oblique near plane on the floor
//! ([`PerspectiveProjection::near_clip_plane`]), no tone mapping and the camera's [`Msaa`] (so
//! the reflected objects' own edges are antialiased as the camera's are), rendering the scene
//! with Bevy's own pipelines and materials into an `Rgba16Float` image of the reflection's
//! resolution ([`glossy_reflect::ReflectionModel::reflection_size`]). It is ordered before the
//! camera it mirrors. In the render world, right after the camera's main opaque pass
//! (before transparent objects, and before tone mapping, so in linear HDR), a system of Bevy's
//! [`Core3d`](bevy::core_pipeline::schedule::Core3d) schedule copies that image and its depth
//! into a [`glossy_reflect::ReflectionFrame`], runs the model's filter and adds the result onto
//! the camera's HDR target where its depth lies on the plane ([`FloorMask::Depth`], so Bevy's
//! mesh pipelines stay as they are), into the multisampled target with its resolve when the
//! camera has MSAA.
//!
//! # What it asks of the app
//!
//! - Cameras need [`Hdr`]: without it Bevy tone-maps inside its material shaders, and there is
//!   no linear target to add the reflection to (such cameras are left alone, with a warning).
//!   Perspective projections only, full-target viewports.
//! - The floor lives on its own render layer ([`GlossyReflectionPlugin::floor_layer`]): the
//!   plugin moves the [`GlossyFloor`] entity onto it and adds it to every camera it manages, so
//!   that the mirrored cameras do not draw the floor (the mirror itself). Put the component on
//!   the entity that has the floor's [`Mesh3d`].
//! - The reflection is added onto the floor's own shading: give the floor its diffuse colour and
//!   no specular of its own ([`floor_material`]).
//! - The camera's depth texture gets `TEXTURE_BINDING` usage (the plugin sets it), which the
//!   depth mask reads.

pub mod demo;
mod render;
pub use render::MIRROR_SHADER;

use bevy::camera::visibility::{Layer, RenderLayers, VisibilitySystems};
use bevy::camera::{CameraUpdateSystems, Hdr, RenderTarget};
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::prelude::*;
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use bevy::render::view::Msaa;
use bevy::transform::TransformSystems;
pub use glossy_reflect;
use glossy_reflect::{GgxMaterial, ReflectionModel, ReflectorPlane, Resolution, DEFAULT_ALPHA};

/// The render layer floors are moved onto unless the plugin is told another.
pub const DEFAULT_FLOOR_LAYER: Layer = 30;

/// Colour format of the mirrored cameras' images: linear HDR with alpha (coverage).
pub const MIRROR_FORMAT: TextureFormat = TextureFormat::Rgba16Float;

/// How far before the camera it mirrors a mirrored camera is ordered.
const MIRROR_ORDER_OFFSET: isize = 1 << 20;

/// Glossy reflections on every [`GlossyFloor`] for every HDR 3D camera.
#[derive(Clone, Copy, Debug)]
pub struct GlossyReflectionPlugin {
    /// The render layer that only the managed cameras see and the floors are moved onto.
    pub floor_layer: Layer,
}

impl Default for GlossyReflectionPlugin {
    fn default() -> Self {
        Self {
            floor_layer: DEFAULT_FLOOR_LAYER,
        }
    }
}

/// A reflecting plane: put it on the entity with the floor's mesh. The plane goes through the
/// entity's translation with its local +Y as normal (as Bevy's `Plane3d` meshes lie).
///
/// The parameters are those of glossy-reflect's GGX model ([`GgxMaterial`]).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct GlossyFloor {
    /// GGX alpha of the floor's coating, in [0, 1]: 0 is a sharp mirror.
    pub roughness: f32,
    /// Index of refraction of the coating (Fresnel), greater than 1.
    pub ior: f32,
    /// Reflection buffer resolution relative to the camera's, per axis, in (0, 1]; `None`
    /// follows the roughness ([`glossy_reflect::ggx_reflection_scale`]).
    pub resolution: Option<f32>,
}

impl Default for GlossyFloor {
    fn default() -> Self {
        Self {
            roughness: DEFAULT_ALPHA,
            ior: GgxMaterial::default().ior,
            resolution: None,
        }
    }
}

impl GlossyFloor {
    /// The glossy-reflect model of this floor: GGX with its alpha, ior and resolution.
    pub fn model(&self) -> ReflectionModel {
        ReflectionModel::Ggx(GgxMaterial {
            alpha: self.roughness,
            ior: self.ior,
            resolution: self.resolution.map_or(Resolution::Auto, Resolution::Scale),
            ..GgxMaterial::default()
        })
    }
}

/// A standard material for a glossy floor: `base_color` as its diffuse colour, no specular
/// reflectance (the plugin adds the floor's reflection), fully rough.
pub fn floor_material(base_color: Color) -> StandardMaterial {
    StandardMaterial {
        base_color,
        perceptual_roughness: 1.0,
        reflectance: 0.0,
        ..default()
    }
}

/// The reflecting plane of a floor with global transform `transform`.
pub fn floor_plane(transform: &GlobalTransform) -> ReflectorPlane {
    let normal = transform.up().as_vec3();
    let point = transform.translation();
    ReflectorPlane {
        normal: to_glam_vec3(normal),
        offset: -normal.dot(point),
    }
}

/// Marks a camera that the plugin spawned to render the mirrored scene of `main` about `floor`.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct GlossyMirrorCamera {
    /// The camera it mirrors.
    pub main: Entity,
    /// The floor it mirrors about.
    pub floor: Entity,
}

/// One (camera, floor) pair of a managed camera.
#[derive(Clone, Debug)]
pub(crate) struct MirrorLink {
    pub(crate) floor: Entity,
    pub(crate) mirror: Entity,
    pub(crate) image: Handle<Image>,
    pub(crate) size: UVec2,
}

/// The mirrored cameras of a managed camera.
#[derive(Component, Clone, Debug, Default)]
pub(crate) struct GlossyLinks(pub(crate) Vec<MirrorLink>);

/// The floor layer the plugin was built with.
#[derive(Resource, Clone, Copy, Debug)]
struct FloorLayer(Layer);

impl Plugin for GlossyReflectionPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(FloorLayer(self.floor_layer))
            .add_systems(
                PostUpdate,
                (assign_layers, sync_mirror_cameras)
                    .chain()
                    .after(TransformSystems::Propagate)
                    .before(CameraUpdateSystems)
                    .before(VisibilitySystems::UpdateFrusta),
            );
        render::build(app);
    }
}

type ManagedCamera = (With<Camera3d>, With<Hdr>, Without<GlossyMirrorCamera>);
/// 3D cameras the plugin cannot manage (no HDR target).
type PlainCamera = (With<Camera3d>, Without<Hdr>, Without<GlossyMirrorCamera>);

/// Moves floors onto the floor layer and lets every managed camera see it; warns once about
/// 3D cameras without HDR.
fn assign_layers(
    mut commands: Commands,
    layer: Res<FloorLayer>,
    floors: Query<(Entity, Option<&RenderLayers>), With<GlossyFloor>>,
    mut cameras: Query<(Entity, Option<&RenderLayers>, &mut Camera3d), ManagedCamera>,
    plain: Query<Entity, PlainCamera>,
    mut warned: Local<Vec<Entity>>,
) {
    if floors.is_empty() {
        return;
    }
    let only_floor = RenderLayers::layer(layer.0);
    for (entity, layers) in &floors {
        if layers != Some(&only_floor) {
            commands.entity(entity).insert(only_floor.clone());
        }
    }
    for (entity, layers, mut camera_3d) in &mut cameras {
        let layers = layers.cloned().unwrap_or_default();
        if !layers.iter().any(|l| l == layer.0) {
            commands.entity(entity).insert(layers.with(layer.0));
        }
        let usages = TextureUsages::from(camera_3d.depth_texture_usages);
        if !usages.contains(TextureUsages::TEXTURE_BINDING) {
            camera_3d.depth_texture_usages = (usages | TextureUsages::TEXTURE_BINDING).into();
        }
    }
    for entity in &plain {
        if !warned.contains(&entity) {
            warn!("glossy-bevy: camera {entity} has no Hdr component; it shows no reflections");
            warned.push(entity);
        }
    }
}

/// Spawns, moves and despawns the mirrored cameras so that there is one per (managed camera,
/// floor), with this frame's reflected transform and oblique near plane.
#[allow(clippy::type_complexity)]
fn sync_mirror_cameras(
    mut commands: Commands,
    layer: Res<FloorLayer>,
    mut images: ResMut<Assets<Image>>,
    floors: Query<(Entity, &GlossyFloor, &GlobalTransform), Without<GlossyMirrorCamera>>,
    mut cameras: Query<
        (
            Entity,
            &Camera,
            &GlobalTransform,
            &Projection,
            &Msaa,
            Option<&RenderLayers>,
            Option<&mut GlossyLinks>,
        ),
        ManagedCamera,
    >,
    mut mirrors: Query<
        (
            Entity,
            &GlossyMirrorCamera,
            &mut Camera,
            &mut Transform,
            &mut GlobalTransform,
            &mut Projection,
            &mut RenderTarget,
            &mut Msaa,
        ),
        Without<GlossyFloor>,
    >,
) {
    for (main, camera, camera_transform, projection, msaa, layers, links) in &mut cameras {
        let Some(target_size) = camera.physical_target_size() else {
            continue;
        };
        let Projection::Perspective(perspective) = projection else {
            continue;
        };
        let mut links = match links {
            Some(links) => links.0.clone(),
            None => Vec::new(),
        };
        links.retain(|link| {
            let keep = floors.contains(link.floor);
            if !keep {
                commands.entity(link.mirror).despawn();
            }
            keep
        });
        let mirror_layers = layers.cloned().unwrap_or_default().without(layer.0);
        for (floor, glossy, floor_transform) in &floors {
            let size = glossy.model().reflection_size(target_size.to_array());
            let size = UVec2::from_array(size);
            let plane = floor_plane(floor_transform);
            let eye = camera_transform.translation();
            let above = plane.height_of(to_glam_vec3(eye)) > 0.0;
            let world_from_view =
                from_glam_mat4(plane.reflected_from_world()) * camera_transform.to_matrix();
            let transform = Transform::from_matrix(world_from_view);
            // The floor plane in the mirrored camera's view space, normal towards the scene:
            // for a view point v, the world point is M v, so the plane is M^T (n, offset).
            let plane_view =
                world_from_view.transpose() * to_bevy_vec3(plane.normal).extend(plane.offset);
            let near_clip_plane = plane_view / plane_view.truncate().length();
            let mirror_projection = Projection::Perspective(PerspectiveProjection {
                near_clip_plane,
                ..perspective.clone()
            });
            let order = camera.order.saturating_sub(MIRROR_ORDER_OFFSET);
            let is_active = camera.is_active && above;
            match links.iter_mut().find(|link| link.floor == floor) {
                Some(link) => {
                    let Ok((
                        _,
                        _,
                        mut m_camera,
                        mut m_transform,
                        mut m_global,
                        mut m_projection,
                        mut m_target,
                        mut m_msaa,
                    )) = mirrors.get_mut(link.mirror)
                    else {
                        continue;
                    };
                    if link.size != size {
                        link.image = images.add(mirror_image(size));
                        link.size = size;
                        *m_target = RenderTarget::Image(link.image.clone().into());
                    }
                    *m_transform = transform;
                    *m_global = GlobalTransform::from(transform);
                    *m_projection = mirror_projection;
                    // Written only when it differs, so Bevy's change detection sees no change
                    // every frame.
                    if *m_msaa != *msaa {
                        *m_msaa = *msaa;
                    }
                    if m_camera.is_active != is_active || m_camera.order != order {
                        m_camera.is_active = is_active;
                        m_camera.order = order;
                    }
                }
                None => {
                    let image = images.add(mirror_image(size));
                    let mirror = commands
                        .spawn((
                            Camera3d {
                                depth_texture_usages: (TextureUsages::RENDER_ATTACHMENT
                                    | TextureUsages::TEXTURE_BINDING)
                                    .into(),
                                ..default()
                            },
                            Camera {
                                order,
                                is_active,
                                // Alpha is coverage: 0 where nothing is reflected.
                                clear_color: ClearColorConfig::Custom(Color::NONE),
                                invert_culling: true,
                                ..default()
                            },
                            RenderTarget::Image(image.clone().into()),
                            Hdr,
                            Tonemapping::None,
                            DebandDither::Disabled,
                            *msaa,
                            transform,
                            GlobalTransform::from(transform),
                            mirror_projection,
                            mirror_layers.clone(),
                            GlossyMirrorCamera { main, floor },
                            Name::new("glossy mirrored camera"),
                        ))
                        .id();
                    links.push(MirrorLink {
                        floor,
                        mirror,
                        image,
                        size,
                    });
                }
            }
        }
        commands.entity(main).insert(GlossyLinks(links));
    }
    // Mirrors of cameras that are gone (or no longer managed).
    for (entity, link, ..) in &mirrors {
        if !cameras.contains(link.main) {
            commands.entity(entity).despawn();
        }
    }
}

/// A render target for a mirrored camera.
fn mirror_image(size: UVec2) -> Image {
    let mut image = Image::new_target_texture(size.x, size.y, MIRROR_FORMAT, None);
    image.texture_descriptor.label = Some("glossy mirrored scene");
    image
}

pub(crate) fn to_glam_vec3(v: Vec3) -> glam::Vec3 {
    glam::Vec3::from_array(v.to_array())
}

pub(crate) fn to_bevy_vec3(v: glam::Vec3) -> Vec3 {
    Vec3::from_array(v.to_array())
}

pub(crate) fn to_glam_mat4(m: Mat4) -> glam::Mat4 {
    glam::Mat4::from_cols_array(&m.to_cols_array())
}

pub(crate) fn from_glam_mat4(m: glam::Mat4) -> Mat4 {
    Mat4::from_cols_array(&m.to_cols_array())
}
