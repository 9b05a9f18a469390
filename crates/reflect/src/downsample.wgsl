// One level of the GGX model's filtered chain (docs/ggx.md, "Filtering"): a 2x2 box of the level
// above, one bilinear fetch at the centre of each 2x2 block. The reflection is premultiplied by
// coverage (alpha), so averaging colour and alpha together keeps holes from darkening the chain.
// Vertex stage: the full-screen triangle of fullscreen.wgsl.

@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let source_size = vec2<f32>(textureDimensions(source));
    // Wgpu's mip sizes are max(1, floor(size / 2)): texel x of this level covers source texels
    // 2x and 2x + 1, whose shared corner is at (2x + 1) / source_size.
    let uv = (floor(frag.xy) * 2.0 + 1.0) / source_size;
    return textureSampleLevel(source, linear_clamp, uv, 0.0);
}
