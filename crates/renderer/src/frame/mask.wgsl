// Debug view of the floor's stencil mask: white wherever the stencil test (pipeline state)
// passes, over a black clear.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

@fragment
fn fs_main() -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 1.0, 1.0, 1.0);
}
