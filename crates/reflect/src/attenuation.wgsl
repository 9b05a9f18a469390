// Attenuation planes (paper figure 7), drawn into the reflection buffer after the mirrored scene.
//
// Plane i is, in the vertical slice along the view direction, the line h = slope * d + height,
// where d is the distance from the eye along the horizontal view direction and h the height of
// the un-mirrored point above the reflector (the depth of its mirror image below it). The line
// is swept along the horizontal axis perpendicular to the view. Where it would rise above the
// reflector it is folded onto it (h = fold height): that part lies between eye and floor and must
// attenuate every ray through it, and an oblique near plane would clip it away.
//
// Each instance draws two quads (fold part, tilted part) from six-vertex corner tables. The
// planes are black and blended multiplicatively, dst *= (1 - opacity), which commutes, so the
// back-to-front order the paper prescribes is kept but not relied upon.

// Keep in sync with `PlaneUniforms` in frame.rs.
struct PlaneUniforms {
    // World to clip of the mirrored camera: the planes are defined on the un-mirrored side, like
    // the geometry they attenuate.
    clip_from_world: mat4x4<f32>,
    // The eye projected onto the reflector; w: half extent of the planes along d, in metres.
    origin_world: vec4<f32>,
    // Horizontal unit view direction; w: half extent across, in metres.
    forward_world: vec4<f32>,
    // Horizontal unit direction across the view.
    side_world: vec4<f32>,
    // Unit reflector normal; w: fold height in metres.
    normal_world: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: PlaneUniforms;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) opacity: f32,
}

// Vertex attributes of an instance: slope (m/m), height (m), opacity in [0, 1].
@vertex
fn vs_main(
    @builtin(vertex_index) vertex_index: u32,
    @location(0) slope: f32,
    @location(1) height_m: f32,
    @location(2) opacity: f32,
) -> VertexOut {
    let extent_d = u.origin_world.w;
    let extent_s = u.forward_world.w;
    let fold_m = u.normal_world.w;
    // Where the line meets the fold height; a flat line is entirely fold or entirely line.
    var d_fold = 0.0;
    if abs(slope) > 1e-9 {
        d_fold = clamp((fold_m - height_m) / slope, -extent_d, extent_d);
    }
    let quad = vertex_index / 6u;
    let corner = vertex_index % 6u;
    // Two triangles: (0,0) (1,0) (1,1) / (0,0) (1,1) (0,1) in (along d, across).
    var along = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var across = array<f32, 6>(0.0, 0.0, 1.0, 0.0, 1.0, 1.0);
    var d_start = -extent_d;
    var d_end = d_fold;
    if quad == 1u {
        d_start = d_fold;
        d_end = extent_d;
    }
    let d = mix(d_start, d_end, along[corner]);
    let s = mix(-extent_s, extent_s, across[corner]);
    let h = max(slope * d + height_m, fold_m);
    let world = u.origin_world.xyz + u.forward_world.xyz * d + u.side_world.xyz * s
        + u.normal_world.xyz * h;
    var out: VertexOut;
    out.position = u.clip_from_world * vec4<f32>(world, 1.0);
    out.opacity = opacity;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // Blend: dst.rgb = dst.rgb * (1 - src.a); the colour is unused.
    return vec4<f32>(0.0, 0.0, 0.0, in.opacity);
}
