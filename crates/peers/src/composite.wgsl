// Composite of the three peer techniques: the (blurred) reflection is added onto the floor
// inside the stencil mask, exactly like glossy-reflect's composite (additive blend and stencil
// test are pipeline state), optionally times the Fresnel factor of the view ray, and for
// kawase-depth mixed between sharp and blurred by the height of the reflected point.
//
// The two switches are pipeline-overridable constants, one pipeline per combination, rather than
// uniforms: a software rasteriser (lavapipe) cannot know a uniform branch is uniform and pays for
// both sides, which tripled this pass's time there and would have skewed the benchmark.
// Vertex stage: glossy-reflect's full-screen triangle (fullscreen.wgsl).

// 1: multiply by the Fresnel factor of the view ray.
override FRESNEL: bool = true;
// 1: mix sharp and blurred by the height of the reflected point (kawase-depth); 0: blurred only.
override DEPTH_MIX: bool = false;

// Keep in sync with `CompositeUniforms` in peers/mod.rs.
struct CompositeUniforms {
    // Inverse of the main camera's clip_from_world (for the view ray of each pixel).
    world_from_clip: mat4x4<f32>,
    // Inverse of the mirrored camera's clip_from_world: reflection depth to un-mirrored world.
    reflected_world_from_clip: mat4x4<f32>,
    // Eye in world space; w: eye height above the reflector in metres.
    eye_world: vec4<f32>,
    // Reflector plane (normal, offset).
    plane: vec4<f32>,
    // drei's depth mix: x min threshold (m), y max threshold (m), z depth scale, w bias.
    depth_mix: vec4<f32>,
    // xy: unused; zw: output size in pixels.
    params: vec4<f32>,
    // Fresnel reflectance F(cos theta) at cos theta = i / 63, i = 0..63, four per vector
    // (computed by glossy-optics' `fresnel_dielectric`).
    fresnel: array<vec4<f32>, 16>,
}

@group(0) @binding(0) var<uniform> u: CompositeUniforms;
@group(0) @binding(1) var sharp: texture_2d<f32>;
@group(0) @binding(2) var blurred: texture_2d<f32>;
// Unfilterable float view of the Depth32Float reflection depth (loaded, never filtered).
@group(0) @binding(3) var reflection_depth: texture_2d<f32>;
@group(0) @binding(4) var linear_clamp: sampler;

fn fresnel_entry(i: u32) -> f32 {
    let v = u.fresnel[i / 4u];
    switch i % 4u {
        case 0u: { return v.x; }
        case 1u: { return v.y; }
        case 2u: { return v.z; }
        default: { return v.w; }
    }
}

// Linear interpolation in the 64-entry table.
fn fresnel(cos_theta: f32) -> f32 {
    let x = clamp(cos_theta, 0.0, 1.0) * 63.0;
    let i = min(u32(x), 62u);
    let f = x - f32(i);
    return mix(fresnel_entry(i), fresnel_entry(i + 1u), f);
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = frag.xy / u.params.zw;
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    var c = textureSampleLevel(blurred, linear_clamp, uv, 0.0);
    if DEPTH_MIX {
        // Height of the reflected point above the plane, from the reflection depth at the
        // nearest reflection texel (drei reads its depth texture the same way).
        let size = vec2<f32>(textureDimensions(reflection_depth));
        let texel = min(vec2<i32>(uv * size), vec2<i32>(size) - 1);
        let depth = textureLoad(reflection_depth, texel, 0).r;
        let p = u.reflected_world_from_clip * vec4<f32>(ndc, depth, 1.0);
        var h = 1e9;
        if abs(p.w) > 1e-12 {
            h = dot(u.plane.xyz, p.xyz / p.w) + u.plane.w;
        }
        let t = clamp(u.depth_mix.z * smoothstep(u.depth_mix.x, u.depth_mix.y, h) + u.depth_mix.w, 0.0, 1.0);
        c = mix(textureSampleLevel(sharp, linear_clamp, uv, 0.0), c, t);
    }
    var gain = 1.0;
    if FRESNEL {
        let far = u.world_from_clip * vec4<f32>(ndc, 1.0, 1.0);
        let dir = normalize(far.xyz / far.w - u.eye_world.xyz);
        gain = fresnel(abs(dot(dir, u.plane.xyz)));
    }
    // Premultiplied by coverage: fill holes from covered neighbours up to half coverage, as
    // glossy-reflect's composite.wgsl does, so the techniques differ only in their filtering.
    return vec4<f32>(c.rgb / max(c.a, 0.5) * gain, 0.0);
}
