// Copies the (blurred) reflection into the floor's stencil mask, upscaled bilinearly and added
// onto what the floor already shows (paper section 4, "Combining Reflection and Scene"). The
// stencil test and the additive blend are pipeline state; this shader samples and fills holes.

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
    // The buffer is premultiplied by coverage: where the mirrored scene has no geometry (above
    // the mirrored horizon, or clipped away) alpha is 0. Dividing by the filtered coverage fills
    // those holes from their covered neighbours instead of letting the blur and the bilinear
    // upscale bleed the clear colour along every contact line between floor and walls, where
    // coverage is about one half. Dividing by less than one half would instead dilate the
    // silhouettes of objects seen against the void into hard-edged halos, so it stops there.
    return vec4<f32>(c.rgb / max(c.a, 0.5) * u.params.z, 0.0);
}
