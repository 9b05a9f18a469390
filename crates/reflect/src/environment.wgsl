// The environment term's shared half (docs/environment.md): the equirectangular mapping of a
// world direction, and the lookup of the prefiltered map at a GGX lobe's width. Prepended to
// every shader that reads an `EnvironmentMap` (the GGX filter and the composite here, a renderer's background
// and image-based lighting), which declares the map's bindings (see below).
//
// Mapping (Mitsuba's `envmap`, +Y up): u = atan2(x, -z) / 2pi (wrapped to [0, 1)), v = acos(y) / pi,
// so the top row is +Y, the left edge looks down -Z, the centre column down +Z. The rotation
// turns the map about +Y by `rotation` radians (Mitsuba: `to_world = rotate([0, 1, 0], deg)`).

// Keep in sync with `EnvironmentUniforms` in environment.rs.
struct EnvironmentUniforms {
    // x: intensity (a linear factor), y: cos(rotation), z: sin(rotation), w: the highest
    // prefiltered level.
    params: vec4<f32>,
}

// The includer declares the three bindings (binding 0, 1, 2 of whichever group it gives the
// map; `GlossyReflector::environment_layout` is that group's layout):
//   @group(G) @binding(0) var<uniform> environment: EnvironmentUniforms;
//   @group(G) @binding(1) var environment_map: texture_2d<f32>;
//   @group(G) @binding(2) var environment_sampler: sampler;

const ENV_PI: f32 = 3.14159265;

// The map's texture coordinates of world direction `d` (unit length).
fn environment_uv(d: vec3<f32>) -> vec2<f32> {
    let c = environment.params.y;
    let s = environment.params.z;
    // The inverse rotation about +Y takes the world direction into the map's frame.
    let x = c * d.x - s * d.z;
    let z = s * d.x + c * d.z;
    let u = atan2(x, -z) / (2.0 * ENV_PI);
    return vec2<f32>(u - floor(u), acos(clamp(d.y, -1.0, 1.0)) / ENV_PI);
}

// The prefiltered level of GGX alpha `alpha`: level k holds perceptual roughness k / (L - 1),
// alpha = perceptual^2 (the glTF Sample Viewer's spacing).
fn environment_lod(alpha: f32) -> f32 {
    return sqrt(clamp(alpha, 0.0, 1.0)) * environment.params.w;
}

// Radiance arriving from direction `d`, averaged over a GGX lobe of `alpha` around it.
fn environment_radiance(d: vec3<f32>, alpha: f32) -> vec3<f32> {
    let rgb = textureSampleLevel(environment_map, environment_sampler, environment_uv(d),
        environment_lod(alpha)).rgb;
    return rgb * environment.params.x;
}
