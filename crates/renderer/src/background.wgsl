// The environment behind the scene (docs/environment.md): each pixel shows the environment in
// its eye ray's direction (mirrored about `mirror_plane` for a mirrored view), at the prefiltered level of `params.x` (0: sharp). Drawn first in
// the main pass; glossy-reflect's environment.wgsl (group 1) is prepended. Vertex stage: the
// full-screen triangle of fullscreen.wgsl.

// Keep in sync with `BackgroundUniforms` in environment.rs.
struct BackgroundUniforms {
    // The main camera's clip to world.
    world_from_clip: mat4x4<f32>,
    // x: GGX alpha of the level shown.
    params: vec4<f32>,
    // A plane (unit normal, offset) to mirror each pixel's direction about (a mirrored view
    // drawn with the main camera's pixels); a zero normal mirrors nothing.
    mirror_plane: vec4<f32>,
}

@group(0) @binding(0) var<uniform> background: BackgroundUniforms;
// The environment map (glossy-reflect's environment.wgsl lookup).
@group(1) @binding(0) var<uniform> environment: EnvironmentUniforms;
@group(1) @binding(1) var environment_map: texture_2d<f32>;
@group(1) @binding(2) var environment_sampler: sampler;

fn background_unproject(ndc: vec2<f32>, depth: f32) -> vec3<f32> {
    let h = background.world_from_clip * vec4<f32>(ndc, depth, 1.0);
    return h.xyz / h.w;
}

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    var dir = normalize(background_unproject(ndc, 1.0) - background_unproject(ndc, 0.0));
    let n = background.mirror_plane.xyz;
    dir = dir - 2.0 * dot(dir, n) * n;
    return vec4<f32>(environment_radiance(dir, background.params.x), 1.0);
}
