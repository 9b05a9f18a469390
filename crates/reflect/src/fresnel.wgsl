// Exact unpolarised Fresnel reflectance of a dielectric of index `ior` seen from air: prepended
// to the shaders that use it (`shaders::ANALYTIC`, `shaders::GGX_FILTER`), the one copy of it.

fn fresnel_dielectric(cos_i_in: f32, ior: f32) -> f32 {
    let cos_i = clamp(cos_i_in, 0.0, 1.0);
    let sin_t2 = (1.0 - cos_i * cos_i) / (ior * ior);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let cos_t = sqrt(1.0 - sin_t2);
    let rs = (cos_i - ior * cos_t) / (cos_i + ior * cos_t);
    let rp = (cos_t - ior * cos_i) / (cos_t + ior * cos_i);
    return 0.5 * (rs * rs + rp * rp);
}
