// Copies the (blurred) reflection into the floor's stencil mask, upscaled bilinearly and added
// onto what the floor already shows (paper section 4, "Combining Reflection and Scene"). The
// stencil test and the additive blend are pipeline state; this shader only samples.

// Keep in sync with `CompositeUniforms` in frame.rs.
struct CompositeUniforms {
    // xy: uv shift that undoes the blur's half-texel offset; z: gain (the planes' base gain, or
    // 1); w: unused.
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var reflection: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> VertexOut {
    let uv = vec2<f32>(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    var out: VertexOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let c = textureSampleLevel(reflection, linear_clamp, in.uv + u.params.xy, 0.0);
    return vec4<f32>(c.rgb * u.params.z, 0.0);
}
