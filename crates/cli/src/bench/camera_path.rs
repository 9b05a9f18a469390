//! The benchmark's camera path: a walk from the start view that every mode renders alike.

use glam::Vec3;
use glossy_scene::NamedView;

/// The benchmark's camera path: a walk forward along the start view's horizontal direction,
/// swaying sideways, at constant eye height (so the attenuation planes are fitted once, as
/// they would be for a walking viewer).
pub(super) struct CameraPath {
    start: NamedView,
    forward: Vec3,
    side: Vec3,
    walk_m: f32,
    sway_m: f32,
}

impl CameraPath {
    pub(super) fn new(start: &NamedView) -> Self {
        let direction = start.target - start.eye;
        let horizontal = Vec3::new(direction.x, 0.0, direction.z);
        let forward = horizontal.try_normalize().unwrap_or(Vec3::NEG_Z);
        let side = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        // A quarter of the way to the target, at most 10 m; sway a tenth of that.
        let walk_m = (horizontal.length() * 0.25).min(10.0);
        Self {
            start: start.clone(),
            forward,
            side,
            walk_m,
            sway_m: walk_m * 0.1,
        }
    }

    /// The view at `t` in [0, 1].
    pub(super) fn at(&self, t: f32) -> NamedView {
        let offset = self.forward * (self.walk_m * t)
            + self.side * (self.sway_m * (std::f32::consts::TAU * t).sin());
        NamedView {
            eye: self.start.eye + offset,
            target: self.start.target + offset,
            ..self.start.clone()
        }
    }

    pub(super) fn describe(&self) -> String {
        format!(
            "view `{}`: eye {:?} walking {:.1} m towards {:?} with {:.2} m of sideways sway, eye height constant",
            self.start.name,
            self.start.eye.to_array(),
            self.walk_m,
            self.start.target.to_array(),
            self.sway_m
        )
    }
}
