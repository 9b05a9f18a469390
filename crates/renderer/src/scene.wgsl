// The reference renderer's scene shader: textured, optionally Lambert-lit triangles. Used for the
// main pass and, with the mirrored camera, for the reflected pass; `scene_clip.wgsl` adds the
// vertex entry point that clips below the reflector with hardware clip distances.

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
    // x: 1 when the material is unlit (emitters, markers).
    flags: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: ViewUniforms;
@group(1) @binding(0) var<uniform> material: MaterialUniforms;
@group(1) @binding(1) var base_color: texture_2d<f32>;
@group(1) @binding(2) var base_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal_world: vec3<f32>,
    @location(1) uv: vec2<f32>,
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
    out.normal_world = in.normal;
    out.uv = in.uv;
    return out;
}

const AMBIENT: f32 = 0.35;

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let texel = textureSample(base_color, base_sampler, in.uv);
    var color = texel.rgb * material.base_color_factor.rgb;
    if view.light_dir.w > 0.5 && material.flags.x < 0.5 {
        // Lit in world space, so a mirrored object is lit exactly like the object itself.
        let n = normalize(in.normal_world);
        let diffuse = max(dot(n, view.light_dir.xyz), 0.0);
        color = color * (AMBIENT + (1.0 - AMBIENT) * diffuse);
    }
    return vec4<f32>(color, 1.0);
}
