//! Exact Fresnel reflectance of a smooth dielectric coating seen from air (paper figure 6).
//!
//! The exact formula is used rather than Schlick's approximation because the attenuation planes are
//! fitted to iso-contours of this function; Schlick's error at intermediate angles would move every contour.

/// Exact unpolarised Fresnel reflectance of a smooth dielectric seen from air (not Schlick).
///
/// With `sin_t = sin_i / ior`:
/// `Rs = ((cos_i - ior cos_t) / (cos_i + ior cos_t))^2`,
/// `Rp = ((cos_t - ior cos_i) / (cos_t + ior cos_i))^2`, `F = (Rs + Rp) / 2`.
///
/// `cos_theta_i` is clamped into `[0, 1]` so callers may pass slightly out-of-range dot products.
/// `F(0°) = 0.04` for `ior = 1.5`; `F -> 1` at grazing incidence; `ior = 1` gives 0.
/// Total internal reflection cannot occur from air when `ior >= 1`; for `ior < 1` beyond the critical
/// angle the result is 1. A NaN argument yields NaN.
pub fn fresnel_dielectric(cos_theta_i: f64, ior: f64) -> f64 {
    let cos_i = cos_theta_i.clamp(0.0, 1.0);
    let sin_i = (1.0 - cos_i * cos_i).max(0.0).sqrt();
    let sin_t = sin_i / ior;
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs_den = cos_i + ior * cos_t;
    let rp_den = cos_t + ior * cos_i;
    // Both denominators vanish only at exact grazing with ior -> infinity; treat that as a perfect mirror.
    if rs_den == 0.0 || rp_den == 0.0 {
        return 1.0;
    }
    let rs = ((cos_i - ior * cos_t) / rs_den).powi(2);
    let rp = ((cos_t - ior * cos_i) / rp_den).powi(2);
    0.5 * (rs + rp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_is_four_percent_for_glass() {
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-12);
    }

    #[test]
    fn grazing_incidence_tends_to_one() {
        assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-12);
        assert!(fresnel_dielectric(1e-4, 1.5) > 0.999);
    }

    #[test]
    fn monotone_in_angle() {
        let mut prev = 0.0;
        for i in 0..=900 {
            let theta_rad = (i as f64 / 10.0).to_radians();
            let f = fresnel_dielectric(theta_rad.cos(), 1.5);
            assert!(
                f >= prev - 1e-15,
                "F not monotone at {} deg",
                i as f64 / 10.0
            );
            prev = f;
        }
    }

    #[test]
    fn hand_computed_value_at_60_deg() {
        // sin_t = (sqrt(3)/2)/1.5 = 0.577350, cos_t = 0.816497;
        // Rs = ((0.5 - 1.224745)/(0.5 + 1.224745))^2 = 0.176571,
        // Rp = ((0.816497 - 0.75)/(0.816497 + 0.75))^2 = 0.001802, F = 0.089187.
        let f = fresnel_dielectric(60f64.to_radians().cos(), 1.5);
        assert!((f - 0.089_187).abs() < 1e-5, "F(60 deg) = {f}");
    }

    #[test]
    fn ior_one_reflects_nothing() {
        for c in [0.1, 0.5, 0.9, 1.0] {
            assert!(fresnel_dielectric(c, 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn out_of_range_cosines_are_clamped() {
        assert_eq!(fresnel_dielectric(1.5, 1.5), fresnel_dielectric(1.0, 1.5));
        assert_eq!(fresnel_dielectric(-0.5, 1.5), fresnel_dielectric(0.0, 1.5));
    }
}
