// Copies the (blurred) reflection into the floor's mask, upscaled bilinearly and added onto what
// the floor already shows (paper section 4, "Combining Reflection and Scene"). The additive
// blend is pipeline state. The mask is the main pass's stencil (`fs_main`, the stencil test is
// pipeline state too) or its depth tested against the reflector plane, the surface lying on it
// and facing along its normal (`fs_depth_mask`, and `fs_depth_mask_multisampled` per sample
// into a multisampled target). Vertex stage: the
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

// The world position of the surface at window position `frag` with depth `depth`.
fn world_at(frag: vec2<f32>, depth: f32) -> vec3<f32> {
    let ndc = vec2<f32>(frag.x * mask.params.z * 2.0 - 1.0, 1.0 - frag.y * mask.params.w * 2.0);
    let p = mask.world_from_clip * vec4<f32>(ndc, depth, 1.0);
    return p.xyz / p.w;
}

// Whether the surface at window position `frag` with depth `depth` lies on the plane.
fn on_plane(frag: vec2<f32>, depth: f32) -> bool {
    if depth >= 1.0 {
        return false; // cleared: no surface
    }
    let world = world_at(frag, depth);
    let height = dot(mask.plane.xyz, world) + mask.plane.w;
    let tolerance = mask.params.x + mask.params.y * distance(world, mask.eye_world.xyz);
    return abs(height) <= tolerance;
}

// Of the two neighbours `a` and `b` of `center` along one screen axis, the step to the one on
// the same surface: the nearer in world space (across an edge the other is far), from `a`
// towards `b`. A cleared neighbour (depth 1) is never nearer.
fn tangent(center: vec3<f32>, a: vec3<f32>, a_depth: f32, b: vec3<f32>, b_depth: f32) -> vec3<f32> {
    let to_a = center - a;
    let to_b = b - center;
    if b_depth >= 1.0 || (a_depth < 1.0 && dot(to_a, to_a) < dot(to_b, to_b)) {
        return to_a;
    }
    return to_b;
}

// Whether the surface at window position `frag` faces along the plane's normal, within 45
// degrees: its normal rebuilt from its neighbours' depths `left`, `right`, `up` and `down`
// (one pixel away). The foot of a box or a pillar standing on the floor lies within the
// tolerance of the plane, but faces sideways: without this it would receive the reflection,
// a bright seam along every contact. With no neighbour on an axis (both cleared), it may.
fn faces_plane(frag: vec2<f32>, depth: f32, left: f32, right: f32, up: f32, down: f32) -> bool {
    if (left >= 1.0 && right >= 1.0) || (up >= 1.0 && down >= 1.0) {
        return true;
    }
    let center = world_at(frag, depth);
    let along_x = tangent(
        center,
        world_at(frag - vec2<f32>(1.0, 0.0), left),
        left,
        world_at(frag + vec2<f32>(1.0, 0.0), right),
        right,
    );
    let along_y = tangent(
        center,
        world_at(frag - vec2<f32>(0.0, 1.0), up),
        up,
        world_at(frag + vec2<f32>(0.0, 1.0), down),
        down,
    );
    let normal = cross(along_x, along_y);
    let length = max(length(normal), 1e-30);
    return abs(dot(normal, mask.plane.xyz)) >= 0.70710677 * length;
}

// The pixel `pixel + offset`, clamped to the depth buffer of size `size`.
fn neighbour(pixel: vec2<i32>, offset: vec2<i32>, size: vec2<u32>) -> vec2<i32> {
    return clamp(pixel + offset, vec2<i32>(0), vec2<i32>(size) - 1);
}

@fragment
fn fs_depth_mask(
    @builtin(position) frag: vec4<f32>,
    @location(0) uv: vec2<f32>,
) -> @location(0) vec4<f32> {
    let pixel = vec2<i32>(frag.xy);
    let depth = textureLoad(main_depth, pixel, 0).r;
    if !on_plane(frag.xy, depth) {
        discard;
    }
    let size = textureDimensions(main_depth);
    let left = textureLoad(main_depth, neighbour(pixel, vec2<i32>(-1, 0), size), 0).r;
    let right = textureLoad(main_depth, neighbour(pixel, vec2<i32>(1, 0), size), 0).r;
    let up = textureLoad(main_depth, neighbour(pixel, vec2<i32>(0, -1), size), 0).r;
    let down = textureLoad(main_depth, neighbour(pixel, vec2<i32>(0, 1), size), 0).r;
    if !faces_plane(frag.xy, depth, left, right, up, down) {
        discard;
    }
    return reflected(uv);
}

struct MaskedOut {
    @location(0) color: vec4<f32>,
    @builtin(sample_mask) samples: u32,
}

// One fragment per pixel writes the samples whose depth lies on the plane and faces along it, so
// edges of the mask get the same coverage as the scene's geometry. Each sample is tested at the
// pixel centre: the height error this makes is within the tolerance's per-metre term (see
// FloorMask::DEPTH).
@fragment
fn fs_depth_mask_multisampled(
    @builtin(position) frag: vec4<f32>,
    @location(0) uv: vec2<f32>,
) -> MaskedOut {
    let pixel = vec2<i32>(frag.xy);
    let size = textureDimensions(main_depth_multisampled);
    let left = neighbour(pixel, vec2<i32>(-1, 0), size);
    let right = neighbour(pixel, vec2<i32>(1, 0), size);
    let up = neighbour(pixel, vec2<i32>(0, -1), size);
    let down = neighbour(pixel, vec2<i32>(0, 1), size);
    var samples = 0u;
    for (var i = 0u; i < textureNumSamples(main_depth_multisampled); i++) {
        let s = i32(i);
        let depth = textureLoad(main_depth_multisampled, pixel, s).r;
        // The sample's orientation from the same sample of the neighbouring pixels.
        if on_plane(frag.xy, depth) && faces_plane(
            frag.xy,
            depth,
            textureLoad(main_depth_multisampled, left, s).r,
            textureLoad(main_depth_multisampled, right, s).r,
            textureLoad(main_depth_multisampled, up, s).r,
            textureLoad(main_depth_multisampled, down, s).r,
        ) {
            samples |= 1u << i;
        }
    }
    if samples == 0u {
        discard;
    }
    return MaskedOut(reflected(uv), samples);
}
