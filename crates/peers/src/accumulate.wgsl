// accum-16: adds one jittered mirrored render into the accumulation buffer with weight 1/N
// (Diefenbach 1996 used the OpenGL accumulation buffer, glAccum(GL_ACCUM, 1/N)); the additive
// blend is pipeline state. Same size source and target, so texels are loaded, not filtered.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// Keep in sync with `AccumulateUniforms` in peers/mod.rs.
struct AccumulateUniforms {
    // x: weight 1/N of one render; yzw: unused.
    weight: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: AccumulateUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(source, vec2<i32>(frag.xy), 0) * u.weight.x;
}
