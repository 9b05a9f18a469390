//! The interactive camera of `glossy view` and the web app (crates/web): an eye and a target
//! point in world metres (so a named view is reproduced exactly, as `glossy render` sees it),
//! moved by orbiting around the target, flying (the target travels with the eye), zooming and
//! framing the scene.

use glam::{Quat, Vec3};
use glossy_scene::{Aabb, NamedView};

/// World up: the scenes of glossy stand on a floor whose normal is +y.
const UP: Vec3 = Vec3::Y;
/// Closest the view direction may come to straight up or down, in radians, so orbiting never
/// flips over the pole (where `look_at` would lose its up vector).
const POLE_MARGIN_RAD: f32 = 0.01;
/// Smallest eye-target distance zooming leaves, in metres.
const MIN_DISTANCE_M: f32 = 0.05;
/// Largest eye-target distance zooming leaves, in metres (the renderer's far plane is 500 m).
const MAX_DISTANCE_M: f32 = 400.0;

/// Position and aim of the viewer's camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, world metres.
    pub eye: Vec3,
    /// Point looked at (and orbited around), world metres.
    pub target: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// For an orthographic view (a glTF file's orthographic camera): its half height divided
    /// by the eye-target distance, so zooming (which moves the eye) scales the view as it
    /// does a perspective one. `None`: perspective.
    pub ortho_half_height_per_m: Option<f32>,
}

impl Camera {
    /// The camera of a named view, unchanged.
    pub fn from_view(view: &NamedView) -> Self {
        Self {
            eye: view.eye,
            target: view.target,
            fov_y_deg: view.fov_y_deg,
            ortho_half_height_per_m: view
                .ortho_half_height_m
                .map(|h| h / view.eye.distance(view.target).max(1e-6)),
        }
    }

    /// As a named view (for the renderer's `camera_for_view`).
    pub fn to_view(&self) -> NamedView {
        NamedView {
            name: "viewer".into(),
            eye: self.eye,
            target: self.target,
            fov_y_deg: self.fov_y_deg,
            ortho_half_height_m: self.ortho_half_height_per_m.map(|k| k * self.distance_m()),
        }
    }

    /// Eye-target distance in metres.
    pub fn distance_m(&self) -> f32 {
        (self.target - self.eye).length()
    }

    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        (self.target - self.eye).normalize_or(Vec3::NEG_Z)
    }

    /// Unit direction to the right of the view, horizontal.
    pub fn right(&self) -> Vec3 {
        self.forward().cross(UP).normalize_or(Vec3::X)
    }

    /// Rotates `dir` by `yaw_rad` around world up and `pitch_rad` around the horizontal right
    /// axis, keeping it away from the poles.
    fn turn(dir: Vec3, yaw_rad: f32, pitch_rad: f32) -> Vec3 {
        let pitch_now = dir.y.clamp(-1.0, 1.0).asin();
        let limit = std::f32::consts::FRAC_PI_2 - POLE_MARGIN_RAD;
        let pitch_rad = (pitch_now + pitch_rad).clamp(-limit, limit) - pitch_now;
        let right = dir.cross(UP).normalize_or(Vec3::X);
        let turned = Quat::from_axis_angle(UP, yaw_rad) * Quat::from_axis_angle(right, pitch_rad);
        (turned * dir).normalize_or(dir)
    }

    /// Orbits the eye around the target (mouse drag), angles in radians.
    pub fn orbit(&mut self, yaw_rad: f32, pitch_rad: f32) {
        let distance = self.distance_m();
        // The eye sits behind the target: orbiting turns the direction target -> eye.
        let dir = Self::turn(-self.forward(), yaw_rad, -pitch_rad);
        self.eye = self.target + dir * distance;
    }

    /// Turns the view around the eye (fly mode's mouse look), angles in radians.
    pub fn look(&mut self, yaw_rad: f32, pitch_rad: f32) {
        let distance = self.distance_m();
        let dir = Self::turn(self.forward(), yaw_rad, pitch_rad);
        self.target = self.eye + dir * distance;
    }

    /// Moves eye and target together by `forward`, `right` and `up` metres (fly mode).
    pub fn fly(&mut self, forward_m: f32, right_m: f32, up_m: f32) {
        let step = self.forward() * forward_m + self.right() * right_m + UP * up_m;
        self.eye += step;
        self.target += step;
    }

    /// Moves the eye towards the target (`steps` > 0) or away, by 10 % a step.
    pub fn zoom(&mut self, steps: f32) {
        let distance =
            (self.distance_m() * 0.9f32.powf(steps)).clamp(MIN_DISTANCE_M, MAX_DISTANCE_M);
        self.eye = self.target - self.forward() * distance;
    }

    /// Aims at the centre of `bounds` from the current direction, far enough back that the
    /// bounding sphere fits the vertical field of view. Empty bounds change nothing.
    pub fn frame(&mut self, bounds: &Aabb) {
        if bounds.min.cmpgt(bounds.max).any() {
            return;
        }
        let centre = (bounds.min + bounds.max) * 0.5;
        let radius = ((bounds.max - bounds.min).length() * 0.5).max(MIN_DISTANCE_M);
        let half_fov = (self.fov_y_deg.to_radians() * 0.5).max(1e-3);
        let distance = (radius / half_fov.sin()).clamp(MIN_DISTANCE_M, MAX_DISTANCE_M);
        let forward = self.forward();
        self.target = centre;
        self.eye = centre - forward * distance;
    }
}

/// Speed of fly mode for a scene of `bounds`: its diagonal in about eight seconds, in m/s.
pub fn fly_speed_mps(bounds: &Aabb) -> f32 {
    if bounds.min.cmpgt(bounds.max).any() {
        return 1.0;
    }
    ((bounds.max - bounds.min).length() / 8.0).clamp(0.5, 50.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: Vec3::new(0.0, 2.0, 10.0),
            target: Vec3::new(0.0, 1.0, 0.0),
            fov_y_deg: 60.0,
            ortho_half_height_per_m: None,
        }
    }

    #[test]
    fn named_view_round_trips_exactly() {
        let view = NamedView {
            name: "paper".into(),
            eye: Vec3::new(1.5, 1.7, -3.25),
            target: Vec3::new(0.0, 0.5, 8.0),
            fov_y_deg: 55.0,
            ortho_half_height_m: None,
        };
        let back = Camera::from_view(&view).to_view();
        assert_eq!(
            (back.eye, back.target, back.fov_y_deg),
            (view.eye, view.target, view.fov_y_deg)
        );
    }

    #[test]
    fn orbit_keeps_distance_and_target() {
        let mut c = camera();
        let d = c.distance_m();
        c.orbit(0.7, 0.3);
        assert!((c.distance_m() - d).abs() < 1e-4);
        assert_eq!(c.target, Vec3::new(0.0, 1.0, 0.0));
        assert!(
            c.eye.x.abs() > 1.0,
            "yaw moved the eye sideways: {:?}",
            c.eye
        );
        // Dragging up a lot stops short of the pole instead of flipping over.
        c.orbit(0.0, 10.0);
        assert!(c.forward().y.abs() < 1.0 - 1e-5);
        assert!((c.distance_m() - d).abs() < 1e-3);
    }

    #[test]
    fn look_keeps_eye_and_fly_moves_both() {
        let mut c = camera();
        let eye = c.eye;
        c.look(0.5, -0.2);
        assert_eq!(c.eye, eye);
        let before = c.clone();
        c.fly(1.0, 2.0, 0.5);
        let expected = before.forward() * 1.0 + before.right() * 2.0 + UP * 0.5;
        assert!((c.eye - before.eye - expected).length() < 1e-4);
        assert!(((c.target - c.eye) - (before.target - before.eye)).length() < 1e-4);
    }

    #[test]
    fn zoom_and_frame_stay_in_range() {
        let mut c = camera();
        let d = c.distance_m();
        c.zoom(1.0);
        assert!((c.distance_m() - 0.9 * d).abs() < 1e-4);
        c.zoom(1000.0);
        assert!((c.distance_m() - MIN_DISTANCE_M).abs() < 1e-4);
        let bounds = Aabb {
            min: Vec3::new(-10.0, 0.0, -20.0),
            max: Vec3::new(10.0, 8.0, 20.0),
        };
        c.frame(&bounds);
        assert_eq!(c.target, Vec3::new(0.0, 4.0, 0.0));
        let radius = (bounds.max - bounds.min).length() * 0.5;
        assert!(c.distance_m() >= radius);
        // Empty bounds leave the camera as it was.
        let before = c.clone();
        c.frame(&Aabb::EMPTY);
        assert_eq!(c, before);
    }
}
