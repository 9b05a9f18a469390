// The one full-screen triangle of glossy-reflect's post passes (and of anyone's, through
// `glossy_reflect::fullscreen`): three vertices from the vertex index, no vertex buffer. The
// triangle covers the viewport; `uv` is (0, 0) at its top-left corner and (1, 1) at its
// bottom-right, so `textureSample(t, s, uv)` maps a texture onto the target upright. Fragment
// stages read `@location(0) uv: vec2<f32>` or `@builtin(position)`, or both.

struct FullscreenOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) vertex_index: u32) -> FullscreenOut {
    let uv = vec2<f32>(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    var out: FullscreenOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}
