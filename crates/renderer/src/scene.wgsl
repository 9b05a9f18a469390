// The reference renderer's scene shader: textured, lit triangles with vertex colours, alpha
// mask/blend and emission. Lit two ways: the renderer's own light (one direction plus
// ambient, Lambert) for the cathedral, materials without glTF factors and glTF scenes without
// lights or environment; and, for glTF materials where the scene has `KHR_lights_punctual`
// lights or an environment, the glTF Sample Viewer's metallic-roughness model: scene_pbr.wgsl
// (after glossy-reflect's environment.wgsl), or its stand-in scene_basic.wgsl, follows this
// file (scene_shader() in scene_gpu.rs says why two modules). Used for the main pass and, with the mirrored camera,
// for the reflected pass, so every material feature looks the same in the mirror;
// `scene_clip.wgsl` adds the vertex entry point that clips below the reflector with hardware clip
// distances (keep its outputs in sync with `VertexOut` here).

// Keep in sync with `ViewUniforms` in scene_gpu.rs.
struct ViewUniforms {
    clip_from_world: mat4x4<f32>,
    // Keep a world point p iff dot(clip_plane, vec4(p, 1)) >= 0 (reflected pass only).
    clip_plane: vec4<f32>,
    // xyz: unit direction towards the light; w: 1 lit, 0 unlit.
    light_dir: vec4<f32>,
}

// Keep in sync with `MaterialUniforms` in scene_gpu.rs.
struct MaterialUniforms {
    // Linear RGBA multiplier of the base colour texture.
    base_color_factor: vec4<f32>,
    // rgb: linear emission added after lighting; w unused.
    emissive_factor: vec4<f32>,
    // x: 1 when the material is unlit (emitters, markers); y: alpha mode (0 opaque, 1 mask,
    // 2 blend); z: alpha cutoff of mask mode.
    flags: vec4<f32>,
    // Rows of the 2x3 UV transforms (KHR_texture_transform): uv' = (dot(r0, (u, v, 1)), dot(r1, ...)).
    base_uv_row0: vec4<f32>,
    base_uv_row1: vec4<f32>,
    emissive_uv_row0: vec4<f32>,
    emissive_uv_row1: vec4<f32>,
    // x: metallic, y: perceptual roughness, z: 1 for a glTF metallic-roughness material,
    // w: 1 when drawn as a reflector (its glossy reflection is its environment specular).
    pbr: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: ViewUniforms;
@group(1) @binding(0) var<uniform> material: MaterialUniforms;
@group(1) @binding(1) var base_color: texture_2d<f32>;
@group(1) @binding(2) var base_sampler: sampler;
@group(1) @binding(3) var emissive_texture: texture_2d<f32>;
@group(1) @binding(4) var emissive_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // Linear RGBA vertex colour (glTF COLOR_0; white without one).
    @location(3) color: vec4<f32>,
}

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal_world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) position_world: vec3<f32>,
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
    out.normal_world = in.normal;
    out.uv = in.uv;
    out.color = in.color;
    out.position_world = in.position;
    return out;
}

const AMBIENT: f32 = 0.35;
const ALPHA_MASK: f32 = 1.0;
const ALPHA_BLEND: f32 = 2.0;

fn transform_uv(row0: vec4<f32>, row1: vec4<f32>, uv: vec2<f32>) -> vec2<f32> {
    let p = vec3<f32>(uv, 1.0);
    return vec2<f32>(dot(row0.xyz, p), dot(row1.xyz, p));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // Both samples come first, in uniform control flow (before the mask's discard), so their
    // implicit derivatives are defined.
    let texel = textureSample(base_color, base_sampler,
        transform_uv(material.base_uv_row0, material.base_uv_row1, in.uv));
    let emissive_texel = textureSample(emissive_texture, emissive_sampler,
        transform_uv(material.emissive_uv_row0, material.emissive_uv_row1, in.uv));
    let base = texel * material.base_color_factor * in.color;
    let alpha_mode = material.flags.y;
    if alpha_mode == ALPHA_MASK && base.a < material.flags.z {
        discard;
    }
    var color = base.rgb;
    if view.light_dir.w > 0.5 && material.flags.x < 0.5 {
        // Lit in world space, so a mirrored object is lit exactly like the object itself.
        let n = normalize(in.normal_world);
        if physical_material() {
            color = shade_metallic_roughness(color, n, in.position_world);
        } else {
            let diffuse = max(dot(n, view.light_dir.xyz), 0.0);
            color = color * (AMBIENT + (1.0 - AMBIENT) * diffuse);
        }
    }
    // Emission is added unlit (glTF: emissive is not affected by lighting).
    color = color + emissive_texel.rgb * material.emissive_factor.rgb;
    var alpha = 1.0;
    if alpha_mode == ALPHA_BLEND {
        alpha = base.a;
    }
    return vec4<f32>(color, alpha);
}

// The mirrored pass's blended surfaces mark their pixels covered (the pipeline writes alpha
// only) before their colour is blended: the reflection buffer is premultiplied by coverage,
// and a transparent surface over a hole must not be divided back to opaque by the composite.
@fragment
fn fs_coverage(in: VertexOut) -> @location(0) vec4<f32> {
    let texel = textureSample(base_color, base_sampler,
        transform_uv(material.base_uv_row0, material.base_uv_row1, in.uv));
    if (texel * material.base_color_factor * in.color).a <= 0.0 {
        discard;
    }
    return vec4<f32>(0.0, 0.0, 0.0, 1.0);
}
