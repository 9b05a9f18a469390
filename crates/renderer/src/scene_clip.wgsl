// Appended to scene.wgsl (after `enable clip_distances;`) where the device has
// `Features::CLIP_DISTANCES`: the mirrored pass's vertex entry point, which clips away every
// point below the reflector so nothing under the floor shows up in front of the mirror. Its
// outputs match scene.wgsl's `VertexOut` location for location, so the same `fs_main` (vertex
// colours, UV transforms, alpha mask and blend, emission) shades both passes.

struct ClippedVertexOut {
    @builtin(position) position: vec4<f32>,
    @builtin(clip_distances) clip_distances: array<f32, 1>,
    @location(0) normal_world: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) position_world: vec3<f32>,
}

@vertex
fn vs_clipped(in: VertexIn) -> ClippedVertexOut {
    var out: ClippedVertexOut;
    out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
    out.clip_distances[0] = dot(view.clip_plane, vec4<f32>(in.position, 1.0));
    out.normal_world = in.normal;
    out.uv = in.uv;
    out.color = in.color;
    out.position_world = in.position;
    return out;
}
