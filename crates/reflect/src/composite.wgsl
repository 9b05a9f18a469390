// Copies the (blurred) reflection into the floor's mask, upscaled bilinearly and added onto what
// the floor already shows (paper section 4, "Combining Reflection and Scene"). The additive
// blend is pipeline state. The mask is the main pass's stencil (`fs_main`, the stencil test is
// pipeline state too) or its depth tested against the reflector plane, the surface lying on it
// and facing along its normal (`fs_depth_mask`, and `fs_depth_mask_multisampled` per sample
// into a multisampled target). Vertex stage: the
// full-screen triangle of fullscreen.wgsl; fresnel.wgsl and environment.wgsl are prepended.
//
// With the override ENVIRONMENT (a specialised pipeline, for the paper model's frames with an
// environment: docs/environment.md), the environment fills what the reflection buffer does not
// cover, attenuated as the paper attenuates a point at infinity. Frames without one run the
// pipeline with ENVIRONMENT false, whose result is the shader's from before the term.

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

// Keep in sync with `CompositeEnvironmentUniforms` in frame.rs.
struct CompositeEnvironmentUniforms {
    // The main camera's inverse view-projection ([0, 1] depth): each pixel's view ray.
    world_from_clip: mat4x4<f32>,
    // Reflector plane (unit normal, offset).
    plane: vec4<f32>,
    // x: GGX alpha of the lookup (the paper's blur cone, or 0 without blur); y: the fade's
    // k tan(alpha) (0: no fade); z: ior; w: 1 to multiply by the Fresnel factor, 0 not to.
    params: vec4<f32>,
}

override ENVIRONMENT: bool = false;

@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var reflection: texture_2d<f32>;
@group(0) @binding(2) var linear_clamp: sampler;

// Group 1 holds the environment term's uniforms (binding 3) in every pipeline, and the mask's
// bindings under the depth mask.
@group(1) @binding(0) var<uniform> mask: MaskUniforms;
// The main pass's depth, bound as unfilterable float (GLSL cannot textureLoad depth textures).
@group(1) @binding(1) var main_depth: texture_2d<f32>;
@group(1) @binding(2) var main_depth_multisampled: texture_multisampled_2d<f32>;
@group(1) @binding(3) var<uniform> sky: CompositeEnvironmentUniforms;

// An `EnvironmentMap`'s bind group (environment.wgsl), or an empty map never read.
@group(2) @binding(0) var<uniform> environment: EnvironmentUniforms;
@group(2) @binding(1) var environment_map: texture_2d<f32>;
@group(2) @binding(2) var environment_sampler: sampler;

// The paper's A(d, h) (analytic.wgsl) for a point at infinity seen at incidence cos_i: as h and
// d grow along the ray, (e + h) / slant -> cos_i and r/d -> tan(alpha) / sin_i.
fn attenuation_at_infinity(cos_i: f32) -> f32 {
    var a = 1.0;
    if sky.params.w > 0.5 {
        a = fresnel_dielectric(cos_i, sky.params.z);
    }
    let sin_i = sqrt(max(1.0 - cos_i * cos_i, 0.0));
    if sky.params.y <= 0.0 {
        return a;
    }
    return a * exp(-sky.params.y / max(sin_i, 1e-4));
}

// The environment the floor at `uv` reflects: the map in the mirror direction, at the width of
// the paper's blur cone, times the attenuation at infinity.
fn environment_term(uv: vec2<f32>) -> vec3<f32> {
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    // Two points of the pixel's ray, both finite whatever the far plane.
    let near = sky.world_from_clip * vec4<f32>(ndc, 0.0, 1.0);
    let mid = sky.world_from_clip * vec4<f32>(ndc, 0.5, 1.0);
    let ray = normalize(mid.xyz / mid.w - near.xyz / near.w);
    let n = sky.plane.xyz;
    let mirrored = reflect(ray, n);
    return environment_radiance(mirrored, sky.params.x)
        * attenuation_at_infinity(abs(dot(ray, n)));
}

fn reflected(uv: vec2<f32>) -> vec4<f32> {
    let c = textureSampleLevel(reflection, linear_clamp, uv + u.params.xy, 0.0);
    // The buffer is premultiplied by coverage: where the mirrored scene has no geometry (above
    // the mirrored horizon, or clipped away) alpha is 0. Dividing by the filtered coverage fills
    // those holes from their covered neighbours instead of letting the blur and the bilinear
    // upscale bleed the clear colour along every contact line between floor and walls, where
    // coverage is about one half. Dividing by less than one half would instead dilate the
    // silhouettes of objects seen against the void into hard-edged halos, so it stops there.
    let rgb = c.rgb / max(c.a, 0.5) * u.params.z;
    if !ENVIRONMENT {
        return vec4<f32>(rgb, 0.0);
    }
    // The reflection above carries weight c.a / max(c.a, 0.5) = min(2 c.a, 1) of its
    // coverage-normalised colour; the environment takes the rest, so the two sum to one and
    // the contact lines the division fills (coverage about one half) show no sky.
    return vec4<f32>(rgb + environment_term(uv) * max(1.0 - 2.0 * c.a, 0.0), 0.0);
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
