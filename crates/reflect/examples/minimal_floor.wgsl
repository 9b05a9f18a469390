// The minimal_floor example's own scene shader: vertex-coloured boxes and a checkered floor.
// The example compiles the part after the `clip distances` marker (with `enable clip_distances;`
// in front) only where the device supports hardware clip distances.

// Keep in sync with `ViewUniforms` in minimal_floor.rs.
struct ViewUniforms {
    clip_from_world: mat4x4<f32>,
    // Keep a world point p iff dot(clip_plane, vec4(p, 1)) >= 0 (mirrored pass only).
    clip_plane: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: ViewUniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) color: vec3<f32>,
}

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) color: vec3<f32>,
}

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
    out.world = in.position;
    out.color = in.color;
    return out;
}

// Cubes: the (linear) vertex colour, fully opaque. Alpha 1 matters in the mirrored pass: the
// reflection buffer treats alpha as coverage.
@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, 1.0);
}

// Floor: a dark 1 m checker from the world position. It stays dark because the reflection is
// added on top of it.
@fragment
fn fs_floor(in: VertexOut) -> @location(0) vec4<f32> {
    let cell = floor(in.world.xz);
    let odd = (i32(cell.x) + i32(cell.y)) & 1;
    let shade = select(0.02, 0.05, odd == 1);
    return vec4<f32>(in.color * shade, 1.0);
}

// --- clip distances ---
// The mirrored pass's vertex entry point where the device has `CLIP_DISTANCES`: hardware
// clipping removes everything below the floor, which would otherwise show up, mirrored, in
// front of the mirror.

struct ClippedOut {
    @builtin(position) position: vec4<f32>,
    @builtin(clip_distances) clip_distances: array<f32, 1>,
    @location(0) world: vec3<f32>,
    @location(1) color: vec3<f32>,
}

@vertex
fn vs_clipped(in: VertexIn) -> ClippedOut {
    var out: ClippedOut;
    out.position = view.clip_from_world * vec4<f32>(in.position, 1.0);
    out.clip_distances[0] = dot(view.clip_plane, vec4<f32>(in.position, 1.0));
    out.world = in.position;
    out.color = in.color;
    return out;
}
