// gauss-fullres: one axis of the separable Gaussian blur of the full-resolution mirror image
// (Babylon.js MirrorTexture.blurKernel, a BlurPostProcess per axis). Adjacent discrete taps are
// merged into one bilinear fetch at their weighted mean offset ("linear sampling"), so a kernel
// of 2n + 1 texels costs n + 1 fetches. Offsets and weights come from peers/mod.rs
// (`gauss_taps`); the buffer is premultiplied by coverage, so blurring it blurs coverage too.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// Keep in sync with `GaussUniforms` in peers/mod.rs.
struct GaussUniforms {
    // xy: one source texel along the blurred axis, in uv units; z: number of taps used.
    step_uv: vec4<f32>,
    // x: offset in texels along the axis (may be fractional), y: weight; the weights sum to 1.
    taps: array<vec4<f32>, 33>,
}

@group(0) @binding(0) var<uniform> u: GaussUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    let count = u32(u.step_uv.z);
    var sum = vec4<f32>(0.0);
    for (var i = 0u; i < count; i = i + 1u) {
        let tap = u.taps[i];
        sum = sum + tap.y * textureSampleLevel(source, linear_clamp, uv + tap.x * u.step_uv.xy, 0.0);
    }
    return sum;
}
