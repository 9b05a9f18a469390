// Copies the mirrored camera's image, which Bevy rendered, into the reflection targets of a
// glossy-reflect frame: the colour as it is (linear HDR, alpha = coverage), the depth converted
// from Bevy's projection (reversed z, infinite far plane, oblique near plane) to the [0, 1]
// projection of the frame's mirrored view, which the GGX filter unprojects.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// Keep in sync with `MirrorUniforms` in render.rs.
struct MirrorUniforms {
    // Bevy's mirrored camera, clip to world.
    bevy_world_from_clip: mat4x4<f32>,
    // The frame's mirrored view, world to clip (PreparedFrame::view().clip_from_world).
    reflect_clip_from_world: mat4x4<f32>,
    // xy: size of Bevy's image in texels, zw: size of the reflection targets in texels.
    sizes: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: MirrorUniforms;
@group(0) @binding(1) var bevy_color: texture_2d<f32>;
// Bound as unfilterable float, as glossy-reflect binds depth.
// Bound as unfilterable float, as glossy-reflect binds depth.
@group(0) @binding(2) var bevy_depth: texture_2d<f32>;
// The same depth when the mirrored camera has MSAA (the camera's own sample count): bound
// instead of binding 2, for fs_main_msaa.
@group(0) @binding(3) var bevy_depth_ms: texture_depth_multisampled_2d;

struct MirrorOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

// The same uv in Bevy's image (nearest texel: the sizes agree but for a resize frame).
fn source_texel(uv: vec2<f32>) -> vec2<i32> {
    return clamp(vec2<i32>(floor(uv * u.sizes.xy)), vec2<i32>(0), vec2<i32>(u.sizes.xy) - 1);
}

// The colour as it is (resolved by Bevy when multisampled) and `bevy`, Bevy's depth there,
// converted.
fn mirror(uv: vec2<f32>, source: vec2<i32>, bevy: f32) -> MirrorOut {
    var out: MirrorOut;
    out.color = textureLoad(bevy_color, source, 0);
    if bevy <= 0.0 {
        // Reversed z cleared to 0: nothing there, the frame's empty depth.
        out.depth = 1.0;
        return out;
    }
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    let h = u.bevy_world_from_clip * vec4<f32>(ndc, bevy, 1.0);
    let world = h.xyz / h.w;
    let clip = u.reflect_clip_from_world * vec4<f32>(world, 1.0);
    // Just below 1: the GGX filter reads 0.999999 and above as empty.
    out.depth = clamp(clip.z / clip.w, 0.0, 0.99999);
    return out;
}

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> MirrorOut {
    let source = source_texel(uv);
    return mirror(uv, source, textureLoad(bevy_depth, source, 0).r);
}

@fragment
fn fs_main_msaa(@location(0) uv: vec2<f32>) -> MirrorOut {
    let source = source_texel(uv);
    // The nearest sample (reversed z: the largest): where a silhouette crosses the texel, the
    // depth of the object in front, not of what lies behind it, or of nothing (which would
    // leave the object's share of the resolved colour without a reflected point).
    var bevy = 0.0;
    for (var i = 0; i < i32(textureNumSamples(bevy_depth_ms)); i++) {
        bevy = max(bevy, textureLoad(bevy_depth_ms, source, i));
    }
    return mirror(uv, source, bevy);
}
