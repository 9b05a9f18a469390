//! The mirrored camera: reflection about the floor plane, flipped winding, and the two ways of
//! clipping away geometry below the plane (clip distances, or Lengyel's oblique near plane).

use crate::ReflectError;
use glam::{Mat4, Vec3, Vec4};

/// A camera as the caller renders with it. Depth is the wgpu convention: 0 at the near plane,
/// 1 at the far plane, right-handed view space looking down -z (glam's `perspective_rh`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraView {
    /// World to view (camera) space.
    pub view_from_world: Mat4,
    /// View to clip space (a perspective projection).
    pub clip_from_view: Mat4,
}

impl CameraView {
    /// A perspective camera at `eye_world` looking at `target_world` with +y up.
    pub fn look_at(
        eye_world: Vec3,
        target_world: Vec3,
        fov_y_deg: f32,
        aspect: f32,
        near_m: f32,
        far_m: f32,
    ) -> Self {
        let forward = (target_world - eye_world).normalize_or_zero();
        // Looking straight up or down makes +y degenerate as the up vector.
        let up = if forward.cross(Vec3::Y).length_squared() < 1e-8 {
            Vec3::NEG_Z
        } else {
            Vec3::Y
        };
        Self {
            view_from_world: Mat4::look_at_rh(eye_world, target_world, up),
            clip_from_view: Mat4::perspective_rh(fov_y_deg.to_radians(), aspect, near_m, far_m),
        }
    }

    /// World to clip space.
    pub fn clip_from_world(&self) -> Mat4 {
        self.clip_from_view * self.view_from_world
    }

    /// The eye position in world space.
    pub fn eye_world(&self) -> Vec3 {
        self.view_from_world.inverse().transform_point3(Vec3::ZERO)
    }

    /// The unit viewing direction in world space.
    pub fn forward_world(&self) -> Vec3 {
        self.view_from_world
            .inverse()
            .transform_vector3(Vec3::NEG_Z)
            .normalize_or_zero()
    }
}

/// How the main pass's depth buffer maps view-space depth to [0, 1], for the passes that read
/// it ([`crate::FloorMask::Depth`]). The camera given to the reflection
/// ([`crate::FrameInputs::camera`]) always has a finite standard projection (the mirrored view
/// and the filters are built from it); an engine whose main pass uses reversed z gives that
/// camera and says so here. Formulas: docs/model.md, "Depth conventions".
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepthConvention {
    /// The camera's own projection: 0 at the near plane, 1 at the far plane.
    #[default]
    Standard,
    /// Reversed z with the camera's near and far planes: 1 at the near plane, 0 at the far.
    ReverseZ,
    /// Reversed z with the camera's near plane and no far plane (Bevy's default, glam's
    /// `perspective_infinite_reverse_rh`): depth `near / -z_view`.
    ReverseZInfinite,
}

impl DepthConvention {
    /// The projection the depth buffer was written with, from the camera's standard
    /// `clip_from_view` (its x, y and w rows are kept). Errors when that projection has no
    /// finite near plane to take (an orthographic or degenerate matrix, for the reversed
    /// infinite convention).
    pub fn depth_clip_from_view(self, clip_from_view: Mat4) -> Result<Mat4, ReflectError> {
        let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|i| clip_from_view.row(i));
        let z_row = match self {
            DepthConvention::Standard => return Ok(clip_from_view),
            // z' = w - z maps [0, 1] to [1, 0] at every point.
            DepthConvention::ReverseZ => r3 - r2,
            DepthConvention::ReverseZInfinite => {
                // Standard: z_clip = a z + b with a = f / (n - f), b = n f / (n - f), so n = b / a.
                let near_m = r2.w / r2.z;
                // A perspective camera's w is -z_view (up to scale): w = 0 at the eye.
                let perspective = r3.z < 0.0 && r3.w == 0.0;
                if !(perspective && near_m.is_finite() && near_m > 0.0) {
                    return Err(ReflectError::Degenerate(format!(
                        "DepthConvention::ReverseZInfinite needs a perspective camera with a \
                         finite near plane; its projection's depth row {r2} gives {near_m} m"
                    )));
                }
                Vec4::new(0.0, 0.0, 0.0, near_m)
            }
        };
        Ok(Mat4::from_cols(r0, r1, z_row, r3).transpose())
    }
}

/// The reflecting plane: points `p` with `normal · p + offset = 0`; `normal` points to the side
/// the viewer is on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectorPlane {
    /// Unit normal pointing up, out of the floor.
    pub normal: Vec3,
    /// Signed offset so that `normal · p + offset = 0` on the plane.
    pub offset: f32,
}

// glossy-scene's `Plane` carries the same maths; both stay because neither crate may depend
// on the other (this library takes planes from any engine, the scene crate is GPU-free), and
// glossy-optics, below both, has no glam (see the comment at `glossy_scene::Plane`).
impl ReflectorPlane {
    /// The horizontal plane `y = height_m` with normal +y.
    pub fn horizontal(height_m: f32) -> Self {
        Self {
            normal: Vec3::Y,
            offset: -height_m,
        }
    }

    /// Signed height of `p` above the plane in metres.
    pub fn height_of(&self, p: Vec3) -> f32 {
        self.normal.dot(p) + self.offset
    }

    /// The plane as the vector `(normal, offset)`, so `plane · (p, 1)` is the height of `p`.
    pub fn as_vec4(&self) -> Vec4 {
        self.normal.extend(self.offset)
    }

    /// The affine reflection about the plane: `p - 2 (n · p + w) n`.
    pub fn reflected_from_world(&self) -> Mat4 {
        let n = self.normal;
        let linear = glam::Mat3::IDENTITY - 2.0 * glam::Mat3::from_cols(n * n.x, n * n.y, n * n.z);
        let translation = -2.0 * self.offset * n;
        Mat4::from_cols(
            linear.x_axis.extend(0.0),
            linear.y_axis.extend(0.0),
            linear.z_axis.extend(0.0),
            translation.extend(1.0),
        )
    }

    pub(crate) fn validated(&self) -> Result<Self, ReflectError> {
        let len = self.normal.length();
        if !len.is_finite() || len < 1e-6 || !self.offset.is_finite() {
            return Err(ReflectError::Degenerate(format!(
                "reflector plane normal {:?} offset {}",
                self.normal, self.offset
            )));
        }
        Ok(Self {
            normal: self.normal / len,
            offset: self.offset / len,
        })
    }
}

/// How the reflected pass removes geometry that lies below the reflector (it would otherwise
/// appear, mirrored, in front of the mirror).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClipMethod {
    /// Hardware clip distances (`wgpu::Features::CLIP_DISTANCES`): the caller's vertex shader
    /// writes `dot(clip_plane_world, vec4(world_position, 1))` to `@builtin(clip_distances)[0]`.
    ClipDistance,
    /// Lengyel's oblique near plane: the projection's near plane is replaced by the reflector, so
    /// nothing in the caller's shader changes. Costs some depth precision far away.
    ObliqueNearPlane,
}

impl ClipMethod {
    /// Clip distances when the device has them enabled, else the oblique near plane.
    pub fn for_device(device: &wgpu::Device) -> Self {
        if device.features().contains(wgpu::Features::CLIP_DISTANCES) {
            Self::ClipDistance
        } else {
            Self::ObliqueNearPlane
        }
    }
}

/// Everything the caller needs to draw its scene into the reflection buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectedView {
    /// World to clip space of the mirrored camera (oblique when `clip_method` says so).
    pub clip_from_world: Mat4,
    /// World to view space of the mirrored camera (`view_from_world * reflected_from_world`).
    pub view_from_world: Mat4,
    /// View to clip space actually used (oblique or the camera's own).
    pub clip_from_view: Mat4,
    /// The reflection about the plane.
    pub reflected_from_world: Mat4,
    /// Keep a world point `p` iff `clip_plane_world · (p, 1) >= 0`.
    pub clip_plane_world: Vec4,
    /// How clipping happens in this frame.
    pub clip_method: ClipMethod,
    /// The real eye in world space (for lighting: reflected geometry is lit as seen from here).
    pub eye_world: Vec3,
    /// Front face winding to use: a reflection flips handedness, so counter-clockwise
    /// triangles arrive clockwise.
    pub front_face: wgpu::FrontFace,
}

impl ReflectedView {
    /// Mirrors `camera` about `plane` and sets up clipping with `clip_method`.
    pub fn new(
        camera: &CameraView,
        plane: &ReflectorPlane,
        clip_method: ClipMethod,
    ) -> Result<Self, ReflectError> {
        let plane = plane.validated()?;
        let finite = |m: &Mat4| m.to_cols_array().iter().all(|v| v.is_finite());
        if !finite(&camera.view_from_world) || !finite(&camera.clip_from_view) {
            return Err(ReflectError::Degenerate(
                "camera matrix is not finite".into(),
            ));
        }
        let eye_world = camera.eye_world();
        let eye_height_m = plane.height_of(eye_world);
        if eye_height_m.is_nan() || eye_height_m <= 0.0 {
            return Err(ReflectError::EyeBelowPlane {
                height_m: eye_height_m,
            });
        }
        let reflected_from_world = plane.reflected_from_world();
        let view_from_world = camera.view_from_world * reflected_from_world;
        let clip_plane_world = plane.as_vec4();
        let clip_from_view = match clip_method {
            ClipMethod::ClipDistance => camera.clip_from_view,
            ClipMethod::ObliqueNearPlane => {
                // The plane in mirrored view space: points v = V M p, so C = (V M)^-T plane.
                let plane_view = view_from_world.inverse().transpose() * clip_plane_world;
                oblique_near_plane(camera.clip_from_view, plane_view)
            }
        };
        Ok(Self {
            clip_from_world: clip_from_view * view_from_world,
            view_from_world,
            clip_from_view,
            reflected_from_world,
            clip_plane_world,
            clip_method,
            eye_world,
            front_face: wgpu::FrontFace::Cw,
        })
    }
}

/// Replaces the near plane of the [0, 1]-depth projection `clip_from_view` by `plane_view`
/// (Lengyel, "Oblique View Frustum Depth Projection and Clipping", 2005), scaled so that the
/// far plane still passes through the frustum corner opposite the near plane. `plane_view`
/// must have the eye on its negative side; points with `plane_view · v >= 0` stay visible.
pub fn oblique_near_plane(clip_from_view: Mat4, plane_view: Vec4) -> Mat4 {
    let corner_clip = Vec4::new(plane_view.x.signum(), plane_view.y.signum(), 1.0, 1.0);
    let corner_view = clip_from_view.inverse() * corner_clip;
    let w_row = clip_from_view.row(3);
    let denom = plane_view.dot(corner_view);
    if denom.abs() < 1e-12 {
        return clip_from_view;
    }
    let scale = w_row.dot(corner_view) / denom;
    let z_row = plane_view * scale;
    // glam stores columns; rewrite row 2 element by element.
    let mut cols = clip_from_view.to_cols_array_2d();
    for (c, col) in cols.iter_mut().enumerate() {
        col[2] = z_row[c];
    }
    Mat4::from_cols_array_2d(&cols)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraView {
        CameraView::look_at(
            Vec3::new(0.3, 1.65, 2.0),
            Vec3::new(0.0, 1.0, -10.0),
            60.0,
            1.25,
            0.05,
            200.0,
        )
    }

    #[test]
    fn reflection_mirrors_points_and_is_an_involution() {
        let plane = ReflectorPlane::horizontal(0.5);
        let m = plane.reflected_from_world();
        let p = Vec3::new(1.0, 2.0, 3.0);
        let q = m.transform_point3(p);
        assert!((q - Vec3::new(1.0, -1.0, 3.0)).length() < 1e-6, "{q}");
        assert!((m * m - Mat4::IDENTITY).abs_diff_eq(Mat4::ZERO, 1e-6));
        let tilted = ReflectorPlane {
            normal: Vec3::new(0.0, 1.0, 1.0).normalize(),
            offset: 0.2,
        };
        let q = tilted.reflected_from_world().transform_point3(p);
        assert!((tilted.height_of(q) + tilted.height_of(p)).abs() < 1e-5);
    }

    #[test]
    fn oblique_near_plane_clips_exactly_at_the_reflector() {
        let cam = camera();
        let plane = ReflectorPlane::horizontal(0.0);
        let view = ReflectedView::new(&cam, &plane, ClipMethod::ObliqueNearPlane).unwrap();
        // Points in front of the camera, on both sides of the plane.
        for (y, visible) in [(0.3, true), (0.01, true), (-0.01, false), (-0.5, false)] {
            let p = Vec3::new(0.5, y, -8.0);
            let clip = view.clip_from_world * p.extend(1.0);
            let z_ndc = clip.z / clip.w;
            assert_eq!(
                z_ndc >= 0.0,
                visible,
                "y = {y}: z_ndc = {z_ndc}, clip = {clip}"
            );
            // x and y are unchanged by the oblique projection.
            let plain = ReflectedView::new(&cam, &plane, ClipMethod::ClipDistance).unwrap();
            let clip_plain = plain.clip_from_world * p.extend(1.0);
            assert!((clip.x - clip_plain.x).abs() < 1e-4 && (clip.w - clip_plain.w).abs() < 1e-4);
        }
        // A far point above the plane still lies within the depth range.
        let far = view.clip_from_world * Vec3::new(0.0, 3.0, -100.0).extend(1.0);
        assert!(far.z / far.w <= 1.0 && far.z / far.w >= 0.0);
    }

    #[test]
    fn every_depth_convention_unprojects_to_the_same_point() {
        let (near_m, far_m) = (0.05, 200.0);
        let cam = camera();
        let standard = cam.clip_from_view;
        let infinite = DepthConvention::ReverseZInfinite
            .depth_clip_from_view(standard)
            .unwrap();
        let glam_infinite = Mat4::perspective_infinite_reverse_rh(60f32.to_radians(), 1.25, near_m);
        assert!(
            infinite.abs_diff_eq(glam_infinite, 1e-5),
            "{infinite} {glam_infinite}"
        );
        for convention in [
            DepthConvention::Standard,
            DepthConvention::ReverseZ,
            DepthConvention::ReverseZInfinite,
        ] {
            let depth = convention.depth_clip_from_view(standard).unwrap();
            let inverse = depth.inverse();
            for z in [-near_m * 1.01, -1.0, -17.0, -far_m * 0.99] {
                let v = Vec3::new(0.3 * z, -0.2 * z, z);
                let clip = depth * v.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                assert!((0.0..=1.0).contains(&ndc.z), "{convention:?} z {z}: {ndc}");
                let back = inverse.project_point3(ndc);
                assert!(
                    (back - v).length() < 1e-3 * v.length(),
                    "{convention:?}: {back} != {v}"
                );
            }
        }
        let near_side = |c: DepthConvention| {
            let clip =
                c.depth_clip_from_view(standard).unwrap() * Vec4::new(0.0, 0.0, -near_m, 1.0);
            clip.z / clip.w
        };
        assert!(near_side(DepthConvention::Standard).abs() < 1e-4);
        assert!((near_side(DepthConvention::ReverseZ) - 1.0).abs() < 1e-4);
        assert!((near_side(DepthConvention::ReverseZInfinite) - 1.0).abs() < 1e-4);
        let orthographic = Mat4::orthographic_rh(-1.0, 1.0, -1.0, 1.0, 0.1, 10.0);
        assert!(DepthConvention::ReverseZInfinite
            .depth_clip_from_view(orthographic)
            .is_err());
    }

    #[test]
    fn eye_below_plane_is_an_error() {
        let cam = camera();
        let err = ReflectedView::new(
            &cam,
            &ReflectorPlane::horizontal(2.0),
            ClipMethod::ClipDistance,
        );
        assert!(matches!(err, Err(ReflectError::EyeBelowPlane { .. })));
        let zero = ReflectorPlane {
            normal: Vec3::ZERO,
            offset: 0.0,
        };
        assert!(ReflectedView::new(&cam, &zero, ClipMethod::ClipDistance).is_err());
    }
}
