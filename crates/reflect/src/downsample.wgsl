// One level of the GGX model's filtered chain (docs/ggx.md, "Filtering"): the box of the level
// above under each texel, as four bilinear fetches. The reflection is premultiplied by coverage
// (alpha), so averaging colour and alpha together keeps holes from darkening the chain.
// Vertex stage: the full-screen triangle of fullscreen.wgsl.

@group(0) @binding(1) var source: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    // Wgpu's mip sizes are max(1, floor(size / 2)), and the filter samples every level by the
    // same normalised coordinates, so a texel must average what lies under it in those: for an
    // odd size that is 2 + 1/floor(size / 2) source texels, not the 2x2 block at 2x (which
    // drifts by a texel per level towards the far edge: 20% of the width at level 4 of a
    // 60-texel side). Four fetches a quarter texel from the centre are that box for even sizes
    // (each lands on a source texel centre) and its bilinear approximation for odd ones.
    let size = max(floor(vec2<f32>(textureDimensions(source)) / 2.0), vec2<f32>(1.0));
    let centre = frag.xy / size;
    let q = 0.25 / size;
    return 0.25 * (textureSampleLevel(source, linear_clamp, centre + vec2<f32>(-q.x, -q.y), 0.0)
        + textureSampleLevel(source, linear_clamp, centre + vec2<f32>(q.x, -q.y), 0.0)
        + textureSampleLevel(source, linear_clamp, centre + vec2<f32>(-q.x, q.y), 0.0)
        + textureSampleLevel(source, linear_clamp, centre + vec2<f32>(q.x, q.y), 0.0));
}
