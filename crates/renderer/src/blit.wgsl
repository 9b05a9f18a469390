// Copies a texture onto the render target with nearest-texel lookup (no sampler, so the
// unfilterable fp32 reflection buffer works too): the viewer's frame onto the window's surface
// at 1:1, and the reflection buffer onto the frame, scaled, for its debug view.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// Keep in sync with `BlitUniforms` in blit.rs.
struct BlitUniforms {
    // Source texels per target pixel (x, y); z: 1 to encode sRGB by hand for a surface without
    // an sRGB format, else 0; w: 1 to show the source opaque (alpha set to 1), else 0.
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: BlitUniforms;
@group(0) @binding(1) var source: texture_2d<f32>;

fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let low = c * 12.92;
    let high = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    let texel = clamp(vec2<i32>(floor(position.xy * u.params.xy)), vec2<i32>(0), size - 1);
    var c = textureLoad(source, texel, 0);
    if u.params.w > 0.5 {
        c.a = 1.0;
    }
    if u.params.z > 0.5 {
        c = vec4<f32>(srgb_from_linear(clamp(c.rgb, vec3<f32>(0.0), vec3<f32>(1.0))), c.a);
    }
    return c;
}
