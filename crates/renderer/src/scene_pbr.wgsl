// The glTF metallic-roughness model of the scene shader (docs/lighting.md), appended to
// scene.wgsl after glossy-reflect's environment.wgsl, for scenes with KHR_lights_punctual
// lights or an environment. It provides `physical_material` and `shade_metallic_roughness`,
// which scene.wgsl's fs_main calls.

// Keep in sync with `GpuLight` in ibl.rs.
struct SceneLight {
    // rgb: colour times intensity (cd, or lux for directional); w: 0 directional, 1 point,
    // 2 spot.
    radiance: vec4<f32>,
    // xyz: world position (m); w: range (m), 0 for unbounded.
    position_range: vec4<f32>,
    // xyz: unit world direction the light travels.
    direction: vec4<f32>,
    // x, y: scale and offset of the spot's cone falloff in cos(angle).
    cone: vec4<f32>,
}

// Keep in sync with `LightingUniforms` in ibl.rs.
struct LightingUniforms {
    // x: light count; y: 1 when glTF materials are shaded physically; z: 1 with an
    // environment (group 3 is then the scene's map, else a black stand-in).
    params: vec4<f32>,
    // Irradiance / pi as 9 SH coefficients (rgb) in the map's frame (ibl.rs).
    irradiance_sh: array<vec4<f32>, 9>,
    lights: array<SceneLight, 16>,
}

// Keep in sync with `BrdfLutUniforms` in ibl.rs: the split-sum table, 32 x 32 (n.v along a
// row, perceptual roughness down), two (A, B) entries per vec4.
struct BrdfLut {
    texels: array<vec4<f32>, 512>,
}

@group(2) @binding(0) var<uniform> lighting: LightingUniforms;
@group(2) @binding(1) var<uniform> brdf_lut: BrdfLut;
@group(3) @binding(0) var<uniform> environment: EnvironmentUniforms;
@group(3) @binding(1) var environment_map: texture_2d<f32>;
@group(3) @binding(2) var environment_sampler: sampler;

// Whether this fragment's material takes the model: glTF factors in a scene with lights or an
// environment.
fn physical_material() -> bool {
    return material.pbr.z > 0.5 && lighting.params.y > 0.5;
}

const PI: f32 = 3.14159265;
const LUT_SIZE: u32 = 32u;

// The eye of `view.clip_from_world`, homogeneous: the world point (w != 0) or, for an
// orthographic camera, the direction (w == 0) that the matrix maps to clip (0, 0, z, 0). It
// is the null vector of the matrix's x, y and w rows (their 4D cross product), so the
// mirrored pass gets the mirrored eye without another uniform; the sign is chosen so that
// clip z grows along it (for an orthographic camera: the viewing direction).
fn eye_homogeneous() -> vec4<f32> {
    let m = view.clip_from_world;
    let r0 = vec4<f32>(m[0].x, m[1].x, m[2].x, m[3].x);
    let r1 = vec4<f32>(m[0].y, m[1].y, m[2].y, m[3].y);
    let r2 = vec4<f32>(m[0].z, m[1].z, m[2].z, m[3].z);
    let r3 = vec4<f32>(m[0].w, m[1].w, m[2].w, m[3].w);
    let e = vec4<f32>(
        dot(r0.yzw, cross(r1.yzw, r3.yzw)),
        -dot(r0.xzw, cross(r1.xzw, r3.xzw)),
        dot(r0.xyw, cross(r1.xyw, r3.xyw)),
        -dot(r0.xyz, cross(r1.xyz, r3.xyz)),
    );
    return select(e, -e, dot(r2, e) < 0.0);
}

// Unit vector from world point `p` towards the eye.
fn to_eye(p: vec3<f32>) -> vec3<f32> {
    let e = eye_homogeneous();
    if e.w != 0.0 {
        return normalize(e.xyz / e.w - p);
    }
    return -normalize(e.xyz);
}

struct Incident {
    // Unit direction towards the light.
    l: vec3<f32>,
    // Illuminance on a surface facing the light (rgb).
    rgb: vec3<f32>,
}

// Light `i` at world point `p`, with KHR_lights_punctual's falloffs (glossy_scene's
// distance_attenuation and spot_attenuation).
fn incident(i: u32, p: vec3<f32>) -> Incident {
    let light = lighting.lights[i];
    var out: Incident;
    if light.radiance.w < 0.5 {
        out.l = -light.direction.xyz;
        out.rgb = light.radiance.rgb;
        return out;
    }
    let d = light.position_range.xyz - p;
    let distance = max(length(d), 1e-3);
    out.l = d / distance;
    var falloff = 1.0 / (distance * distance);
    let range = light.position_range.w;
    if range > 0.0 {
        let x2 = (distance / range) * (distance / range);
        let window = clamp(1.0 - x2 * x2, 0.0, 1.0);
        falloff = falloff * window * window;
    }
    if light.radiance.w > 1.5 {
        let cone = clamp(dot(light.direction.xyz, -out.l) * light.cone.x + light.cone.y, 0.0, 1.0);
        falloff = falloff * cone * cone;
    }
    out.rgb = light.radiance.rgb * falloff;
    return out;
}

// GGX normal distribution of `alpha`.
fn d_ggx(n_dot_h: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let f = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * f * f);
}

// Height-correlated Smith visibility G / (4 n.l n.v) (ibl.rs tabulates the same).
fn v_ggx(n_dot_l: f32, n_dot_v: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let ggx_v = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    let ggx_l = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    let sum = ggx_v + ggx_l;
    return select(0.0, 0.5 / sum, sum > 0.0);
}

fn lut_entry(x: u32, y: u32) -> vec2<f32> {
    let k = y * LUT_SIZE + x;
    let texel = brdf_lut.texels[k / 2u];
    return select(texel.zw, texel.xy, (k & 1u) == 0u);
}

// The split-sum scale and bias (A, B), bilinear between the table's entry centres.
fn split_sum(n_dot_v: f32, perceptual: f32) -> vec2<f32> {
    let last = f32(LUT_SIZE - 1u);
    let x = clamp(n_dot_v * f32(LUT_SIZE) - 0.5, 0.0, last);
    let y = clamp(perceptual * f32(LUT_SIZE) - 0.5, 0.0, last);
    let x0 = u32(x);
    let y0 = u32(y);
    let x1 = min(x0 + 1u, LUT_SIZE - 1u);
    let y1 = min(y0 + 1u, LUT_SIZE - 1u);
    let fx = x - f32(x0);
    let top = mix(lut_entry(x0, y0), lut_entry(x1, y0), fx);
    let bottom = mix(lut_entry(x0, y1), lut_entry(x1, y1), fx);
    return mix(top, bottom, y - f32(y0));
}

// Irradiance / pi at world normal `n` from the SH coefficients (ibl.rs's basis order), with
// the map's rotation and intensity applied as environment.wgsl applies them.
fn diffuse_environment(n_world: vec3<f32>) -> vec3<f32> {
    let c = environment.params.y;
    let s = environment.params.z;
    let n = vec3<f32>(c * n_world.x - s * n_world.z, n_world.y, s * n_world.x + c * n_world.z);
    let sh = lighting.irradiance_sh;
    let e = sh[0].rgb * 0.282095
        + sh[1].rgb * (0.488603 * n.y)
        + sh[2].rgb * (0.488603 * n.z)
        + sh[3].rgb * (0.488603 * n.x)
        + sh[4].rgb * (1.092548 * n.x * n.y)
        + sh[5].rgb * (1.092548 * n.y * n.z)
        + sh[6].rgb * (0.315392 * (3.0 * n.z * n.z - 1.0))
        + sh[7].rgb * (1.092548 * n.x * n.z)
        + sh[8].rgb * (0.546274 * (n.x * n.x - n.y * n.y));
    return max(e, vec3<f32>(0.0)) * environment.params.x;
}

// Radiance leaving world point `p` (unit normal `n`) of a metallic-roughness material of base
// colour `base`: Lambert diffuse (1 - F) (1 - metallic) base / pi and GGX specular for each
// punctual light, then the environment: SH irradiance times the diffuse colour, and the
// prefiltered map times the split sum. The two environment terms share the lobe's energy
// (the diffuse gets 1 - (F0 A + B)), so a white dielectric under a constant sky reflects
// the sky's radiance. A reflector leaves the environment specular to its glossy reflection.
fn shade_metallic_roughness(base: vec3<f32>, n: vec3<f32>, p: vec3<f32>) -> vec3<f32> {
    let v = to_eye(p);
    let metallic = clamp(material.pbr.x, 0.0, 1.0);
    let perceptual = clamp(material.pbr.y, 0.0, 1.0);
    let alpha = perceptual * perceptual;
    // The highlight of a perfectly smooth surface under a point light is a delta; keep it
    // a (very) narrow lobe.
    let alpha_light = max(alpha, 1e-3);
    let f0 = mix(vec3<f32>(0.04), base, metallic);
    let c_diff = base * (1.0 - metallic);
    let n_dot_v = clamp(dot(n, v), 1e-4, 1.0);
    var color = vec3<f32>(0.0);
    let count = min(u32(lighting.params.x), 16u);
    for (var i = 0u; i < count; i = i + 1u) {
        let light = incident(i, p);
        let n_dot_l = dot(n, light.l);
        if n_dot_l <= 0.0 {
            continue;
        }
        let h = normalize(light.l + v);
        let v_dot_h = clamp(dot(v, h), 0.0, 1.0);
        let n_dot_h = clamp(dot(n, h), 0.0, 1.0);
        let f = f0 + (1.0 - f0) * pow(1.0 - v_dot_h, 5.0);
        let diffuse = (1.0 - f) * c_diff / PI;
        let specular = f * v_ggx(n_dot_l, n_dot_v, alpha_light) * d_ggx(n_dot_h, alpha_light);
        color = color + light.rgb * n_dot_l * (diffuse + specular);
    }
    if lighting.params.z > 0.5 {
        let ab = split_sum(n_dot_v, perceptual);
        let lobe = f0 * ab.x + ab.y;
        color = color + c_diff * (1.0 - lobe) * diffuse_environment(n);
        if material.pbr.w < 0.5 {
            color = color + environment_radiance(reflect(-v, n), alpha) * lobe;
        }
    }
    return color;
}
