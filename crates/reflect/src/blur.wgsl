// The paper's small blur kernel at reflection resolution: 4x4 taps with binomial weights
// [1 3 3 1]/8 per axis, gathered with four bilinear fetches. A box of the same size would show
// its square footprint once upscaled four times. An even kernel has no centre texel: output
// pixel x holds the kernel centred half a texel to its right and below, which the composite
// undoes with `uv_offset`. Vertex stage: fullscreen.wgsl.

// Keep in sync with `BlurUniforms` in frame.rs.
struct BlurUniforms {
    // xy: one texel of the source in uv units.
    texel_uv: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: BlurUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    // Texels x-1, x (weights 1, 3) meet at x + 0.25 texels from the left edge of texel x;
    // texels x+1, x+2 (3, 1) at x + 1.75; relative to the pixel centre: -0.25 and +1.25.
    let t = u.texel_uv.xy;
    let lo = uv - 0.25 * t;
    let hi = uv + 1.25 * t;
    let sum = textureSampleLevel(source, linear_clamp, vec2<f32>(lo.x, lo.y), 0.0)
        + textureSampleLevel(source, linear_clamp, vec2<f32>(hi.x, lo.y), 0.0)
        + textureSampleLevel(source, linear_clamp, vec2<f32>(lo.x, hi.y), 0.0)
        + textureSampleLevel(source, linear_clamp, vec2<f32>(hi.x, hi.y), 0.0);
    return sum * 0.25;
}
