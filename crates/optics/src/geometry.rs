//! Paper figure 4 and figure 5 geometry in the vertical slice that contains the view direction.
//!
//! The eye is at height `e` above the floor, a scene point at height `h` and horizontal distance `d`
//! (measured along the view direction, the paper's distance to a vertical projection plane). Its mirror
//! image lies at depth `h` below the floor; the eye ray to the image meets the floor at `x = d e / (e + h)`
//! with incidence angle `tan(theta) = d / (e + h)` from the normal.

/// Smallest distance used where a formula divides by `d`; keeps `d <= 0` inputs finite.
pub const MIN_DISTANCE_M: f64 = 1e-9;

/// Cosine of the incidence angle (from the floor normal) of the eye ray that sees the mirror image of a
/// point at height `h_m` and distance `d_m`: `cos(theta) = (e + h) / sqrt(d^2 + (e + h)^2)`.
///
/// The Fresnel factor depends on this angle only, so it is constant along one eye ray.
pub fn incidence_cos(d_m: f64, h_m: f64, eye_height_m: f64) -> f64 {
    let depth_m = eye_height_m + h_m;
    depth_m / d_m.hypot(depth_m)
}

/// Horizontal distance from the eye to the floor point where the eye ray to the mirror image of
/// `(d_m, h_m)` meets the floor: `x = d e / (e + h)`.
pub fn floor_point_m(d_m: f64, h_m: f64, eye_height_m: f64) -> f64 {
    d_m * eye_height_m / (eye_height_m + h_m)
}

/// Relative blur radius `r / d` of paper figure 5.
///
/// The reflection cone has its apex at the floor point `x` and half-angle `alpha` (the paper's "opening
/// angle of 2 alpha"); the distance from the floor point to the object is
/// `L = h / (e + h) * sqrt(d^2 + (e + h)^2)` and the cone's radius there is `r = L tan(alpha)`.
/// For large `d` this tends to `tan(alpha) h / (e + h)`, which is why the paper treats the kernel as
/// roughly constant beyond about 5 m.
///
/// Heights below the floor are clamped to 0 (no blur: such points do not exist above a floor), and
/// `d_m <= 0` is replaced by a tiny positive distance so the result stays finite.
pub fn relative_blur_radius(d_m: f64, h_m: f64, eye_height_m: f64, alpha_rad: f64) -> f64 {
    let d_m = d_m.max(MIN_DISTANCE_M);
    let h_m = h_m.max(0.0);
    let depth_m = eye_height_m + h_m;
    let l_m = h_m / depth_m * d_m.hypot(depth_m);
    l_m * alpha_rad.tan() / d_m
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: f64 = 1.65;

    #[test]
    fn incidence_matches_tangent_definition() {
        let c = incidence_cos(3.0, 0.5, E);
        let theta_rad = (3.0f64 / (E + 0.5)).atan();
        assert!((c - theta_rad.cos()).abs() < 1e-12);
        assert!((incidence_cos(0.0, 1.0, E) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn floor_point_lies_on_eye_ray() {
        let (d, h) = (7.0, 2.0);
        let x = floor_point_m(d, h, E);
        // Similar triangles: from the eye (0, -e) through (x, 0) to (d, h) in depth coordinates.
        assert!((x / E - d / (E + h)).abs() < 1e-12);
    }

    #[test]
    fn blur_tends_to_asymptote_at_large_distance() {
        let alpha_rad = 5f64.to_radians();
        for h in [0.5, 1.0, 2.5] {
            let asym = alpha_rad.tan() * h / (E + h);
            let r = relative_blur_radius(200.0, h, E, alpha_rad);
            assert!((r / asym - 1.0).abs() < 0.01, "h={h}: {r} vs {asym}");
        }
    }

    #[test]
    fn taller_objects_blur_more() {
        let alpha_rad = 0.5f64.to_radians();
        for d in [1.0, 5.0, 20.0] {
            let mut prev = -1.0;
            for h in [0.5, 1.0, 1.5, 2.0, 2.5] {
                let r = relative_blur_radius(d, h, E, alpha_rad);
                assert!(r > prev, "d={d} h={h}");
                prev = r;
            }
        }
    }

    #[test]
    fn floor_contact_has_no_blur_and_bad_inputs_stay_finite() {
        assert_eq!(relative_blur_radius(3.0, 0.0, E, 0.1), 0.0);
        assert_eq!(relative_blur_radius(3.0, -1.0, E, 0.1), 0.0);
        assert!(relative_blur_radius(0.0, 1.0, E, 0.1).is_finite());
    }
}
