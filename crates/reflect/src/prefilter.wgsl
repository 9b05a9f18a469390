// Prefiltering of an equirectangular environment map (docs/environment.md), one level per draw:
// each texel of level k is the radiance over a GGX lobe of alpha_k around its direction (with
// n = v = r, as split-sum prefiltering assumes), estimated by importance sampling the lobe with
// a Hammersley set and filtered importance sampling (Krivanek and Colbert 2008): each sample
// reads the source's mip chain at the level whose texels cover the sample's share of the lobe,
// so a small, very bright sun is spread over the samples instead of hitting a few of them (a
// plain box chain rings, and point samples flicker). `fs_convert` copies the f32 upload into
// the filterable f16 source. Vertex stage: the full-screen triangle of fullscreen.wgsl.

// Keep in sync with `PrefilterUniforms` in environment.rs.
struct PrefilterUniforms {
    // x: GGX alpha of this level, y: samples, z: the source's highest mip level, w: unused.
    params: vec4<f32>,
    // xy: the source's level-0 size in texels, zw: the target level's size.
    sizes: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: PrefilterUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var source_sampler: sampler;

const PI: f32 = 3.14159265;

fn direction_of(uv: vec2<f32>) -> vec3<f32> {
    let phi = uv.x * 2.0 * PI;
    let theta = uv.y * PI;
    return vec3<f32>(sin(phi) * sin(theta), cos(theta), -cos(phi) * sin(theta));
}

fn uv_of(d: vec3<f32>) -> vec2<f32> {
    let u = atan2(d.x, -d.z) / (2.0 * PI);
    return vec2<f32>(u - floor(u), acos(clamp(d.y, -1.0, 1.0)) / PI);
}

fn hammersley(i: u32, n: u32) -> vec2<f32> {
    return vec2<f32>((f32(i) + 0.5) / f32(n), f32(reverseBits(i)) * 2.3283064e-10);
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let n = direction_of(frag.xy / u.sizes.zw);
    let alpha = u.params.x;
    let a2 = alpha * alpha;
    // A tangent frame around n (any: the lobe is isotropic about n = v).
    var helper = vec3<f32>(0.0, 1.0, 0.0);
    if abs(n.y) > 0.999 {
        helper = vec3<f32>(1.0, 0.0, 0.0);
    }
    let t = normalize(cross(helper, n));
    let b = cross(n, t);
    let count = u32(u.params.y);
    // Solid angle of a level-0 source texel on the equator; times sin(theta) elsewhere.
    let texel_sr = (2.0 * PI / u.sizes.x) * (PI / u.sizes.y);
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var i = 0u; i < count; i++) {
        let xi = hammersley(i, count);
        let cos_h = sqrt((1.0 - xi.y) / (1.0 + (a2 - 1.0) * xi.y));
        let sin_h = sqrt(max(1.0 - cos_h * cos_h, 0.0));
        let phi = 2.0 * PI * xi.x;
        let h = t * (sin_h * cos(phi)) + b * (sin_h * sin(phi)) + n * cos_h;
        let l = 2.0 * cos_h * h - n;
        let n_dot_l = dot(n, l);
        if n_dot_l <= 0.0 {
            continue;
        }
        // pdf of l: D(h) (n.h) / (4 v.h) = D(h) / 4 with v = n.
        let denom = cos_h * cos_h * (a2 - 1.0) + 1.0;
        let pdf = a2 / (PI * denom * denom) / 4.0;
        let sample_sr = 1.0 / (f32(count) * pdf);
        let sin_theta = max(sqrt(max(1.0 - l.y * l.y, 0.0)), 1e-3);
        let lod = clamp(0.5 * log2(sample_sr / (texel_sr * sin_theta)) + 1.0, 0.0, u.params.z);
        sum += textureSampleLevel(source, source_sampler, uv_of(l), lod).rgb * n_dot_l;
        weight += n_dot_l;
    }
    return vec4<f32>(sum / max(weight, 1e-6), 1.0);
}

// The f32 upload (unfilterable everywhere without FLOAT32_FILTERABLE) into the f16 source.
@fragment
fn fs_convert(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let rgb = textureLoad(source, vec2<i32>(frag.xy), 0).rgb;
    // Half floats end at 65504; brighter texels would turn infinite.
    return vec4<f32>(min(rgb, vec3<f32>(65504.0)), 1.0);
}
