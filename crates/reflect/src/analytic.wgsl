// Exact per-pixel attenuation A(d, h) (docs/model.md; paper figures 4, 5, 6) over the reflection
// buffer: each pixel's un-mirrored world point is reconstructed from the reflection depth, and
// the colour already in the buffer is multiplied by A through the blend state.
//
// Keep the formulas in sync with glossy-optics (`attenuation`, `fresnel_dielectric`,
// `relative_blur_radius`).
// Vertex stage: the full-screen triangle of fullscreen.wgsl; fresnel.wgsl is prepended.

// Keep in sync with `AnalyticUniforms` in frame.rs.
struct AnalyticUniforms {
    // Inverse of the mirrored camera's clip_from_world: clip space to un-mirrored world.
    world_from_clip: mat4x4<f32>,
    // Eye in world space; w: eye height above the reflector in metres.
    eye_world: vec4<f32>,
    // Horizontal unit view direction.
    forward_world: vec4<f32>,
    // Reflector plane (normal, offset).
    plane: vec4<f32>,
    // x: tan(alpha), y: ior, z: fade rate, w: 1 to include Fresnel, 0 to leave it out.
    params: vec4<f32>,
    // xy: reflection buffer size in pixels.
    target_size: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: AnalyticUniforms;
// Bound as unfilterable float rather than texture_depth_2d: GLSL cannot textureLoad depth
// textures, and WebGPU allows depth formats in unfilterable-float bindings.
@group(0) @binding(1) var reflection_depth: texture_2d<f32>;

fn attenuation(d_in: f32, h_in: f32, e: f32) -> f32 {
    let d = max(d_in, 1e-3);
    let h = max(h_in, 0.0);
    let eh = e + h;
    let slant = sqrt(d * d + eh * eh);
    var a = 1.0;
    if u.params.w > 0.5 {
        a = fresnel_dielectric(eh / slant, u.params.y);
    }
    // r/d: cone of half-angle alpha from the floor point to the object (figure 5).
    let r_over_d = u.params.x * h * slant / (d * eh);
    return a * exp(-u.params.z * r_over_d);
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let pixel = vec2<i32>(frag.xy);
    let depth = textureLoad(reflection_depth, pixel, 0).r;
    let ndc = vec2<f32>(frag.x / u.target_size.x * 2.0 - 1.0, 1.0 - frag.y / u.target_size.y * 2.0);
    let world_h = u.world_from_clip * vec4<f32>(ndc, depth, 1.0);
    // Degenerate w only happens for points at infinity: treat them as fully faded.
    if abs(world_h.w) < 1e-12 {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let world = world_h.xyz / world_h.w;
    let d = dot(world - u.eye_world.xyz, u.forward_world.xyz);
    let h = dot(u.plane.xyz, world) + u.plane.w;
    let a = attenuation(d, h, u.eye_world.w);
    // Blend: dst = dst * src.
    return vec4<f32>(a, a, a, 1.0);
}
