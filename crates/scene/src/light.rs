//! Punctual lights (glTF `KHR_lights_punctual`): directional, point and spot lights in world
//! space, with the falloffs the extension specifies, evaluated here on the CPU for tests and
//! by the renderer's scene shader on the GPU (keep the two in sync).
//!
//! Units follow the extension: point and spot lights have a luminous intensity in candela,
//! directional lights an illuminance in lux. The renderer, like the Khronos glTF Sample
//! Viewer at exposure 1, takes those numbers as its linear radiance units (1 lux falling
//! head-on on a white Lambertian surface gives it radiance 1 / pi).

use glam::Vec3;

/// Most lights a scene may carry: the renderer's light uniform holds this many. The importer
/// keeps the first ones (in node order) and warns about the rest.
pub const MAX_LIGHTS: usize = 16;

/// A punctual light in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// Human-readable name, for messages.
    pub name: String,
    /// Linear RGB colour, a multiplier of the intensity (glTF `color`, each in [0, 1]).
    pub color_linear: [f32; 3],
    /// The kind, with its own intensity unit and geometry.
    pub kind: LightKind,
}

/// What kind of light, with the quantities that kind has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Infinitely far away, lighting everything from one direction.
    Directional {
        /// Illuminance on a surface facing the light, in lux (glTF `intensity`).
        intensity_lux: f32,
        /// Unit direction the light travels in, world space (the node's -Z).
        direction_world: Vec3,
    },
    /// Emits equally in all directions from a point.
    Point {
        /// Luminous intensity in candela (glTF `intensity`).
        intensity_cd: f32,
        /// Position in world space, metres.
        position_world_m: Vec3,
        /// Distance beyond which the light is zero (glTF `range`); `None`: unbounded.
        range_m: Option<f32>,
    },
    /// Emits in a cone about `direction_world` from a point.
    Spot {
        /// Luminous intensity on the cone's axis in candela (glTF `intensity`).
        intensity_cd: f32,
        /// Position in world space, metres.
        position_world_m: Vec3,
        /// Unit direction of the cone's axis, world space (the node's -Z).
        direction_world: Vec3,
        /// Distance beyond which the light is zero (glTF `range`); `None`: unbounded.
        range_m: Option<f32>,
        /// Angle from the axis where the falloff begins (glTF `spot.innerConeAngle`).
        inner_cone_rad: f32,
        /// Angle from the axis where the light reaches zero (glTF `spot.outerConeAngle`).
        outer_cone_rad: f32,
    },
}

/// A light whose values break the extension's ranges: `field` names the member, `range` the
/// values it may take.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("light {light:?}: {field} is {value}, expected {range}")]
pub struct LightError {
    /// The light's name.
    pub light: String,
    /// The offending member (`intensity`, `color`, `range`, `spot.innerConeAngle`, ...).
    pub field: &'static str,
    /// Its value.
    pub value: f32,
    /// What it may be.
    pub range: &'static str,
}

impl Light {
    /// Checks every quantity against the range the extension allows.
    pub fn validate(&self) -> Result<(), LightError> {
        let fail = |field, value, range| LightError {
            light: self.name.clone(),
            field,
            value,
            range,
        };
        for c in self.color_linear {
            if !(c.is_finite() && c >= 0.0) {
                return Err(fail("color", c, "finite and >= 0"));
            }
        }
        let (intensity, range_m) = match self.kind {
            LightKind::Directional {
                intensity_lux,
                direction_world,
            } => {
                check_unit(direction_world).map_err(|v| fail("direction", v, "unit length"))?;
                (intensity_lux, None)
            }
            LightKind::Point {
                intensity_cd,
                position_world_m,
                range_m,
            } => {
                check_position(position_world_m).map_err(|v| fail("position", v, "finite"))?;
                (intensity_cd, range_m)
            }
            LightKind::Spot {
                intensity_cd,
                position_world_m,
                direction_world,
                range_m,
                inner_cone_rad,
                outer_cone_rad,
            } => {
                check_position(position_world_m).map_err(|v| fail("position", v, "finite"))?;
                check_unit(direction_world).map_err(|v| fail("direction", v, "unit length"))?;
                let half_pi = std::f32::consts::FRAC_PI_2;
                if !(outer_cone_rad > 0.0 && outer_cone_rad <= half_pi) {
                    return Err(fail("spot.outerConeAngle", outer_cone_rad, "in (0, pi/2]"));
                }
                if !(inner_cone_rad >= 0.0 && inner_cone_rad < outer_cone_rad) {
                    let range = "in [0, spot.outerConeAngle)";
                    return Err(fail("spot.innerConeAngle", inner_cone_rad, range));
                }
                (intensity_cd, range_m)
            }
        };
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(fail("intensity", intensity, "finite and >= 0"));
        }
        if let Some(range_m) = range_m {
            if !(range_m.is_finite() && range_m > 0.0) {
                return Err(fail("range", range_m, "finite and > 0"));
            }
        }
        Ok(())
    }

    /// Linear RGB illuminance arriving at `point_world_m` on a surface facing the light
    /// (before the cosine and the BRDF), and the unit direction towards the light: what the
    /// scene shader computes per light.
    pub fn illuminance_at(&self, point_world_m: Vec3) -> ([f32; 3], Vec3) {
        let (scale, to_light) = match self.kind {
            LightKind::Directional {
                intensity_lux,
                direction_world,
            } => (intensity_lux, -direction_world),
            LightKind::Point {
                intensity_cd,
                position_world_m,
                range_m,
            } => {
                let d = position_world_m - point_world_m;
                let falloff = distance_attenuation(d.length(), range_m);
                (intensity_cd * falloff, d.normalize_or_zero())
            }
            LightKind::Spot {
                intensity_cd,
                position_world_m,
                direction_world,
                range_m,
                inner_cone_rad,
                outer_cone_rad,
            } => {
                let d = position_world_m - point_world_m;
                let to_light = d.normalize_or_zero();
                let cos_axis = direction_world.dot(-to_light);
                let cone = spot_attenuation(cos_axis, inner_cone_rad, outer_cone_rad);
                let falloff = distance_attenuation(d.length(), range_m);
                (intensity_cd * falloff * cone, to_light)
            }
        };
        (self.color_linear.map(|c| c * scale), to_light)
    }
}

fn check_unit(v: Vec3) -> Result<(), f32> {
    let length = v.length();
    if length.is_finite() && (length - 1.0).abs() < 1e-3 {
        Ok(())
    } else {
        Err(length)
    }
}

fn check_position(p: Vec3) -> Result<(), f32> {
    if p.is_finite() {
        Ok(())
    } else {
        Err(p.length())
    }
}

/// The extension's distance falloff: inverse square, windowed to zero at `range_m` as its
/// recommendation says, `clamp(1 - (d / range)^4, 0, 1)^2 / d^2`; plain `1 / d^2` without a
/// range. The distance is kept above 1 mm so a surface at the light stays finite.
pub fn distance_attenuation(distance_m: f32, range_m: Option<f32>) -> f32 {
    let d = distance_m.max(1e-3);
    let window = match range_m {
        Some(range_m) => (1.0 - (d / range_m).powi(4)).clamp(0.0, 1.0).powi(2),
        None => 1.0,
    };
    window / (d * d)
}

/// The extension's smooth cone falloff (its appendix): 1 inside the inner cone, 0 outside the
/// outer, squared linear ramp in the cosine between them. `cos_axis` is the cosine between
/// the cone's axis and the direction from the light to the lit point.
pub fn spot_attenuation(cos_axis: f32, inner_cone_rad: f32, outer_cone_rad: f32) -> f32 {
    let cos_outer = outer_cone_rad.cos();
    // The spec's guard keeps equal angles from dividing by zero.
    let scale = 1.0 / (inner_cone_rad.cos() - cos_outer).max(1e-3);
    let offset = -cos_outer * scale;
    (cos_axis * scale + offset).clamp(0.0, 1.0).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot(range_m: Option<f32>) -> Light {
        Light {
            name: "s".into(),
            color_linear: [1.0, 0.5, 0.25],
            kind: LightKind::Spot {
                intensity_cd: 4.0,
                position_world_m: Vec3::new(0.0, 2.0, 0.0),
                direction_world: Vec3::NEG_Y,
                range_m,
                inner_cone_rad: 0.2,
                outer_cone_rad: 0.4,
            },
        }
    }

    #[test]
    fn range_window_is_inverse_square_near_and_zero_at_the_range() {
        // At d = range / 4 the window is (1 - 1/256)^2 ~ 0.992.
        let near = distance_attenuation(1.0, Some(4.0));
        assert!(
            (near - (1.0 - 1.0 / 256.0f32).powi(2)).abs() < 1e-6,
            "{near}"
        );
        assert_eq!(distance_attenuation(4.0, Some(4.0)), 0.0);
        assert_eq!(distance_attenuation(5.0, Some(4.0)), 0.0);
        assert_eq!(distance_attenuation(2.0, None), 0.25);
    }

    #[test]
    fn cone_is_one_inside_zero_outside_and_smooth_between() {
        assert_eq!(spot_attenuation(0.1f32.cos(), 0.2, 0.4), 1.0);
        assert_eq!(spot_attenuation(0.5f32.cos(), 0.2, 0.4), 0.0);
        let mid = spot_attenuation(0.3f32.cos(), 0.2, 0.4);
        assert!(mid > 0.0 && mid < 1.0, "{mid}");
    }

    #[test]
    fn spot_lights_below_it_and_not_beside_it() {
        let light = spot(Some(10.0));
        let (below, to_light) = light.illuminance_at(Vec3::ZERO);
        // 4 cd at 2 m: 1 lux, times the colour and a window of (1 - (0.2)^4)^2.
        assert!((below[0] - 0.9968).abs() < 1e-3, "{below:?}");
        assert!((below[1] - 0.5 * below[0]).abs() < 1e-6);
        assert!((to_light - Vec3::Y).length() < 1e-6);
        let (beside, _) = light.illuminance_at(Vec3::new(3.0, 0.0, 0.0));
        assert_eq!(beside, [0.0; 3]);
    }

    #[test]
    fn validation_names_the_field_and_its_range() {
        let mut light = spot(Some(-1.0));
        let error = light.validate().unwrap_err();
        assert_eq!(error.field, "range");
        assert!(error.to_string().contains("> 0"), "{error}");
        light = spot(None);
        assert!(light.validate().is_ok());
        if let LightKind::Spot { inner_cone_rad, .. } = &mut light.kind {
            *inner_cone_rad = 0.5;
        }
        assert_eq!(light.validate().unwrap_err().field, "spot.innerConeAngle");
    }
}
