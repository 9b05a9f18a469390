// kawase-depth: one Kawase blur pass (Kawase, GDC 2003; the ConvolutionMaterial of
// @react-three/drei's MeshReflectorMaterial): four bilinear fetches at the diagonal offsets
// (+-o, +-o) texels, averaged. Each fetch at a half-texel offset averages a 2x2 block, so a pass
// with offset o = k + 0.5 spreads over texels -k-1, -k, k, k+1 per axis; five passes with
// k = 0, 1, 2, 2, 3 approximate a 35-texel Gaussian. peers/mod.rs scales the offsets to the
// material's glossiness (`kawase_scale`).
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// Keep in sync with `KawaseUniforms` in peers/mod.rs.
struct KawaseUniforms {
    // xy: one source texel in uv units; z: this pass's offset o in texels; w: unused.
    texel_uv: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: KawaseUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    let d = u.texel_uv.xy * u.texel_uv.z;
    let sum = textureSampleLevel(source, linear_clamp, uv + vec2<f32>(-d.x, d.y), 0.0)
        + textureSampleLevel(source, linear_clamp, uv + vec2<f32>(d.x, d.y), 0.0)
        + textureSampleLevel(source, linear_clamp, uv + vec2<f32>(d.x, -d.y), 0.0)
        + textureSampleLevel(source, linear_clamp, uv + vec2<f32>(-d.x, -d.y), 0.0);
    return sum * 0.25;
}
