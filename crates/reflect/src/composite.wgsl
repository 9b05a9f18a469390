// Copies the (blurred) reflection into the floor's mask, upscaled bilinearly and added onto what
// the floor already shows (paper section 4, "Combining Reflection and Scene"). The additive
// blend is pipeline state. The mask is the main pass's stencil (`fs_main`, the stencil test is
// pipeline state too) or its depth tested against the reflector plane (`fs_depth_mask`, and
// `fs_depth_mask_multisampled` per sample into a multisampled target). Vertex stage: the
// full-screen triangle of fullscreen.wgsl.

// Keep in sync with `CompositeUniforms` in frame.rs.
struct CompositeUniforms {
    // xy: uv shift that undoes the blur's half-texel offset; z: gain (the planes' base gain, or
    // 1); w: unused.
    params: vec4<f32>,
}

// Keep in sync with `MaskUniforms` in frame.rs.
struct MaskUniforms {
    // The main camera's inverse view-projection.
    world_from_clip: mat4x4<f32>,
    // Reflector plane (unit normal, offset): dot(n, p) + w is the height of p above it.
    plane: vec4<f32>,
    // xyz: the eye in world space.
    eye_world: vec4<f32>,
    // x: tolerance in metres; y: extra tolerance per metre from the eye; zw: 1 / output size.
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var reflection: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

@group(1) @binding(0) var<uniform> mask: MaskUniforms;
// The main pass's depth, bound as unfilterable float (GLSL cannot textureLoad depth textures).
@group(1) @binding(1) var main_depth: texture_2d<f32>;
@group(1) @binding(2) var main_depth_multisampled: texture_multisampled_2d<f32>;

fn reflected(uv: vec2<f32>) -> vec4<f32> {
    let c = textureSampleLevel(reflection, linear_clamp, uv + u.params.xy, 0.0);
    // The buffer is premultiplied by coverage: where the mirrored scene has no geometry (above
    // the mirrored horizon, or clipped away) alpha is 0. Dividing by the filtered coverage fills
    // those holes from their covered neighbours instead of letting the blur and the bilinear
    // upscale bleed the clear colour along every contact line between floor and walls, where
    // coverage is about one half. Dividing by less than one half would instead dilate the
    // silhouettes of objects seen against the void into hard-edged halos, so it stops there.
    return vec4<f32>(c.rgb / max(c.a, 0.5) * u.params.z, 0.0);
}

@fragment
fn fs_main(@location(0) uv: vec2<f32>) -> @location(0) vec4<f32> {
    return reflected(uv);
}

// Whether the surface at window position `frag` with depth `depth` lies on the plane.
fn on_plane(frag: vec2<f32>, depth: f32) -> bool {
    if depth >= 1.0 {
        return false; // cleared: no surface
    }
    let ndc = vec2<f32>(frag.x * mask.params.z * 2.0 - 1.0, 1.0 - frag.y * mask.params.w * 2.0);
    let p = mask.world_from_clip * vec4<f32>(ndc, depth, 1.0);
    let world = p.xyz / p.w;
    let height = dot(mask.plane.xyz, world) + mask.plane.w;
    let tolerance = mask.params.x + mask.params.y * distance(world, mask.eye_world.xyz);
    return abs(height) <= tolerance;
}

@fragment
fn fs_depth_mask(
    @builtin(position) frag: vec4<f32>,
    @location(0) uv: vec2<f32>,
) -> @location(0) vec4<f32> {
    if !on_plane(frag.xy, textureLoad(main_depth, vec2<i32>(frag.xy), 0).r) {
        discard;
    }
    return reflected(uv);
}

struct MaskedOut {
    @location(0) color: vec4<f32>,
    @builtin(sample_mask) samples: u32,
}

// One fragment per pixel writes the samples whose depth lies on the plane, so edges of the mask
// get the same coverage as the scene's geometry. Each sample is tested at the pixel centre: the
// height error this makes is within the tolerance's per-metre term (see FloorMask::DEPTH).
@fragment
fn fs_depth_mask_multisampled(
    @builtin(position) frag: vec4<f32>,
    @location(0) uv: vec2<f32>,
) -> MaskedOut {
    let pixel = vec2<i32>(frag.xy);
    var samples = 0u;
    for (var i = 0u; i < textureNumSamples(main_depth_multisampled); i++) {
        if on_plane(frag.xy, textureLoad(main_depth_multisampled, pixel, i32(i)).r) {
            samples |= 1u << i;
        }
    }
    if samples == 0u {
        discard;
    }
    return MaskedOut(reflected(uv), samples);
}
