// The GGX model's filter (docs/ggx.md): for every texel of the reflection buffer, the light a
// single-scatter GGX lobe of the floor gathers from the mirrored scene.
//
// Per texel: the true view ray meets the floor at P under the incidence angle theta; the
// reflection's depth gives the reflected point Q and its distance L from P. A lobe direction
// that deviates by an angle delta from the mirror direction reaches a point delta * L away from Q,
// which the eye sees delta * L / (D + L) away on screen (D: eye to P): the projection below
// measures that offset exactly, per texel, for both axes of the lobe. Taps are placed at the
// quantiles of the lobe's along-streak (plane of incidence) distribution from the GgxTable of
// glossy-optics: each of its 8 equal-energy strata is covered by up to 4 fetches from the
// coverage-premultiplied mip chain, at the level whose blur matches the lobe's across-streak
// width. Each stratum is weighted by the depth at its centre (scatter as gather): content nearer
// to the floor than the centre's is seen with a narrower lobe, so it is fetched sharper and
// weighted by that lobe's density at this offset (no halos at contacts, see fs_main).
// The result is scaled by the directional albedo E(theta, a): Fresnel and masking, no height fade.
// With the override ENVIRONMENT (a specialised pipeline), the environment term of
// environment.wgsl fills what the buffer does not cover: (c + env * (1 - coverage)) * E, opaque.
// Vertex stage: the full-screen triangle of fullscreen.wgsl; fresnel.wgsl and environment.wgsl
// are prepended.

// Keep in sync with `GgxUniforms` in ggx.rs.
struct GgxUniforms {
    // Main camera, clip to world: the eye ray of every texel (orthographic cameras too).
    world_from_clip: mat4x4<f32>,
    // Mirrored camera, clip to un-mirrored world: reflection depth to the reflected point Q.
    reflected_world_from_clip: mat4x4<f32>,
    // Main camera, world to clip: projects mirrored points to reflection texels.
    clip_from_world: mat4x4<f32>,
    // Mirror about the reflector plane.
    reflected_from_world: mat4x4<f32>,
    // Reflector plane: normal (towards the eye), offset.
    plane: vec4<f32>,
    // xyz: eye position, w: 1 for a perspective camera, 0 for an orthographic one (no eye
    // distance: the footprint is delta * L).
    eye_world: vec4<f32>,
    // xy: reflection buffer size in texels, zw: its inverse.
    target_size: vec4<f32>,
    // x: metallic, y: highest mip level, z: the floor's index of refraction, w: GGX alpha.
    params: vec4<f32>,
    // rgb: the metal's reflectance (glTF base colour), linear.
    metal_color: vec4<f32>,
}

// Keep in sync with GGX_THETA_BINS, GGX_ALONG_TAPS and `GgxTableUniforms` in ggx.rs. Row j holds
// theta_j = j / (THETA_BINS - 1) * pi / 2 in three vec4: the along quantiles 0..3, 4..7, and
// (albedo, albedo without Fresnel, across sigma, along sigma); angles in radians.
const THETA_BINS: u32 = 64u;
const ALONG_TAPS: u32 = 8u;
const ROW_VEC4S: u32 = 3u;
const HALF_PI: f32 = 1.5707963;
// Texels of mip level L per lobe sigma: a level-L texel averages a box of W = 2^L texels
// (variance W^2 / 12) and bilinear interpolation between its centres adds a tent of half-width
// W (variance W^2 / 6), so one fetch at level L blurs with sigma W / 2.
const LOD_WIDTH_PER_SIGMA: f32 = 2.0;
// sqrt(12): the width of the box with a given standard deviation (the footprint debug colours
// show box widths).
const BOX_FROM_SIGMA: f32 = 3.4641016;
// Angle (radians) by which the footprint's projection is differentiated.
const PROBE_RAD: f32 = 0.01;

struct GgxTableUniforms {
    rows: array<vec4<f32>, 192>,
}

// Whether the frame has an environment map (group 1, environment.wgsl): a pipeline constant, so
// frames without one run exactly the shader they ran before the term existed.
override ENVIRONMENT: bool = false;

@group(0) @binding(0) var<uniform> u: GgxUniforms;
@group(0) @binding(1) var<uniform> table: GgxTableUniforms;
@group(0) @binding(2) var reflection: texture_2d<f32>;
// Bound as unfilterable float: GLSL cannot textureLoad depth textures, and WebGPU allows depth
// formats in unfilterable-float bindings.
@group(0) @binding(3) var reflection_depth: texture_2d<f32>;
@group(0) @binding(4) var trilinear: sampler;
// The environment map (environment.wgsl's lookup): an `EnvironmentMap`'s bind group.
@group(1) @binding(0) var<uniform> environment: EnvironmentUniforms;
@group(1) @binding(1) var environment_map: texture_2d<f32>;
@group(1) @binding(2) var environment_sampler: sampler;

// Keep in sync with `FloorMaterialUniforms` in floor_textures.rs (the textured entry point only).
struct FloorMaterialUniforms {
    // Rows of the affine map from a world point on the reflector to the texture's (u, v).
    uv_from_world_u: vec4<f32>,
    uv_from_world_v: vec4<f32>,
    // x: perceptual roughness factor, y: metallic factor, z: roughness table rows - 1.
    params: vec4<f32>,
    // Rows of the affine map from a world point to the normal map's (u, v).
    normal_uv_from_world_u: vec4<f32>,
    normal_uv_from_world_v: vec4<f32>,
    // x: the normal map's scale (glTF normalTexture.scale).
    normal_params: vec4<f32>,
    // x: the coat's factor, y: its perceptual roughness.
    coat: vec4<f32>,
}
// Whether the floor has a clear coat: a pipeline constant of the textured entry point.
override COAT: bool = false;
// Whether the floor has a normal map (groups 2's bindings 2 and 3): a pipeline constant of the
// textured entry point.
override NORMAL_MAP: bool = false;
// The floor's metallic-roughness texture (glTF layout: green roughness, blue metalness) and its
// sampler, the engine's `FloorTextures`; read by `fs_textured` only, so the other entry points'
// pipelines have no groups 2 and 3.
@group(2) @binding(0) var floor_metallic_roughness: texture_2d<f32>;
@group(2) @binding(1) var floor_sampler: sampler;
@group(2) @binding(2) var floor_normal: texture_2d<f32>;
@group(2) @binding(3) var floor_normal_sampler: sampler;
@group(3) @binding(0) var<uniform> floor_material: FloorMaterialUniforms;
// The lobe table over perceptual roughness: row j holds roughness j / (rows - 1), each texel x
// = bin * ROW_VEC4S + k the k-th vec4 of that bin's row in the uniform table's packing.
@group(3) @binding(1) var lobe_tables: texture_2d<f32>;

struct LobeRow {
    along: array<f32, 8>,
    albedo: f32,
    albedo_no_fresnel: f32,
    across_sigma: f32,
    along_sigma: f32,
}

// The material of a texel's lobe: GGX alpha, metalness, and the across-streak sigma of its
// lobe seen head-on (which maps alpha to the environment's prefiltered widths).
struct Lobe {
    alpha: f32,
    metallic: f32,
    head_on_across: f32,
}

// The lobe of the floor's uniform material (`u.params`, the uniform table).
fn uniform_lobe() -> Lobe {
    var lobe: Lobe;
    lobe.alpha = u.params.w;
    lobe.metallic = u.params.x;
    lobe.head_on_across = lobe_row(0.0).across_sigma;
    return lobe;
}

fn lobe_row(theta: f32) -> LobeRow {
    let f = clamp(theta / HALF_PI, 0.0, 1.0) * f32(THETA_BINS - 1u);
    let i0 = min(u32(floor(f)), THETA_BINS - 1u);
    let i1 = min(i0 + 1u, THETA_BINS - 1u);
    let t = f - f32(i0);
    let a0 = mix(table.rows[i0 * ROW_VEC4S], table.rows[i1 * ROW_VEC4S], t);
    let a1 = mix(table.rows[i0 * ROW_VEC4S + 1u], table.rows[i1 * ROW_VEC4S + 1u], t);
    let e = mix(table.rows[i0 * ROW_VEC4S + 2u], table.rows[i1 * ROW_VEC4S + 2u], t);
    var row: LobeRow;
    row.along = array<f32, 8>(a0.x, a0.y, a0.z, a0.w, a1.x, a1.y, a1.z, a1.w);
    row.albedo = e.x;
    row.albedo_no_fresnel = e.y;
    row.across_sigma = e.z;
    row.along_sigma = e.w;
    return row;
}

fn unproject(world_from_clip: mat4x4<f32>, ndc: vec2<f32>, depth: f32) -> vec3<f32> {
    let h = world_from_clip * vec4<f32>(ndc, depth, 1.0);
    return h.xyz / h.w;
}

fn ndc_of(uv: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
}

// Reflection texel coordinates (not rounded) of a mirrored world point.
fn texel_of(p: vec3<f32>) -> vec2<f32> {
    let clip = u.clip_from_world * vec4<f32>(p, 1.0);
    let ndc = clip.xy / clip.w;
    return vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * u.target_size.xy;
}

struct FloorHit {
    ok: bool,
    point: vec3<f32>,
    dir: vec3<f32>,
    // Distance from the eye to the floor point (large for orthographic cameras).
    eye_distance: f32,
}

// Where the eye ray through `uv` meets the reflector.
fn floor_hit(uv: vec2<f32>) -> FloorHit {
    let ndc = ndc_of(uv);
    let near = unproject(u.world_from_clip, ndc, 0.0);
    let far = unproject(u.world_from_clip, ndc, 1.0);
    var hit: FloorHit;
    hit.dir = normalize(far - near);
    let n = u.plane.xyz;
    let along = dot(n, hit.dir);
    hit.ok = along < -1e-6;
    let t = -(dot(n, near) + u.plane.w) / min(along, -1e-6);
    hit.point = near + hit.dir * t;
    hit.eye_distance = 1e9;
    if u.eye_world.w > 0.5 {
        hit.eye_distance = distance(u.eye_world.xyz, hit.point);
    }
    return hit;
}

// Depth beyond which a reflection texel holds no geometry (cleared to 1): the oblique near
// plane skews the far plane, so such depths do not unproject to a usable point.
const EMPTY_DEPTH: f32 = 0.999999;
// Distance (m) standing in for the reflected point of an empty texel: far enough that the lobe's
// footprint there is its angular width, as for a sky at infinity.
const EMPTY_DISTANCE_M: f32 = 1000.0;

struct Reflected {
    // The reflected point, mirrored: where the eye sees it through the floor.
    mirrored: vec3<f32>,
    // Distance L from the floor point to the reflected point.
    distance: f32,
    // L / (D + L): the factor that maps a lobe angle to an angle seen from the eye (L for an
    // orthographic camera, where D is infinite and only ratios of it are used).
    scale: f32,
    // The texel holds no geometry: it reflects the environment (or the background).
    empty: bool,
}

fn reflected_at(texel: vec2<i32>, uv: vec2<f32>, hit: FloorHit) -> Reflected {
    let depth = textureLoad(reflection_depth, texel, 0).r;
    var r: Reflected;
    r.empty = depth >= EMPTY_DEPTH;
    if r.empty {
        r.distance = EMPTY_DISTANCE_M;
        r.mirrored = hit.point + hit.dir * EMPTY_DISTANCE_M;
    } else {
        let q = unproject(u.reflected_world_from_clip, ndc_of(uv), depth);
        r.distance = distance(q, hit.point);
        r.mirrored = (u.reflected_from_world * vec4<f32>(q, 1.0)).xyz;
    }
    r.scale = r.distance / (hit.eye_distance + r.distance);
    if u.eye_world.w < 0.5 {
        r.scale = r.distance;
    }
    return r;
}

// Heights above the reflector of points given in clip space, for the taps: a tap needs only its
// reflected point's height, since the eye, the floor point and the mirrored point lie on one
// line, so L / (D + L) = h_q / (h_eye + h_q) without finding either point.
struct Heights {
    // plane * M and the w row of M: the height of M * v is dot(num, v) / dot(den, v).
    main_num: vec4<f32>,
    main_den: vec4<f32>,
    reflected_num: vec4<f32>,
    reflected_den: vec4<f32>,
    eye: f32,
}

fn heights() -> Heights {
    var h: Heights;
    h.main_num = u.plane * u.world_from_clip;
    h.main_den = vec4<f32>(0.0, 0.0, 0.0, 1.0) * u.world_from_clip;
    h.reflected_num = u.plane * u.reflected_world_from_clip;
    h.reflected_den = vec4<f32>(0.0, 0.0, 0.0, 1.0) * u.reflected_world_from_clip;
    h.eye = dot(u.plane.xyz, u.eye_world.xyz) + u.plane.w;
    return h;
}

// Negative where the eye ray through `uv` descends to the reflector (its far end lies lower
// than its near end), positive above the horizon: height(far) - height(near) times the two
// points' w, which are positive and, for a camera without an oblique projection, constant
// across the image, so this is affine in `uv` and its zero is the horizon line.
fn horizon(h: Heights, uv: vec2<f32>) -> f32 {
    let near = vec4<f32>(ndc_of(uv), 0.0, 1.0);
    let far = vec4<f32>(ndc_of(uv), 1.0, 1.0);
    return dot(h.main_num, far) * dot(h.main_den, near) - dot(h.main_num, near) * dot(h.main_den, far);
}

// The range of lobe offsets (radians, along the streak) whose taps stay on the floor's side of
// the horizon, a texel and a half short of it. The streak's screen direction is linearised at
// the mirror direction; towards the horizon the true mapping saturates (directions nearer to
// the horizontal reach ever farther content, seen ever nearer to the horizon), so a tap the
// line would put beyond it belongs just below it: taps are clamped there, not dropped.
fn floor_side(h: Heights, t: Texel, along_len: f32) -> vec2<f32> {
    let g0 = horizon(h, t.uv);
    let slope = horizon(h, t.uv + t.along * u.target_size.zw) - g0;
    var range = vec2<f32>(-1e9, 1e9);
    if abs(slope) > 1e-12 {
        let crossing = -g0 / slope;
        let margin = 1.5 / max(along_len, 1e-6);
        if slope > 0.0 {
            range.y = max(crossing - margin, 0.0);
        } else {
            range.x = min(crossing + margin, 0.0);
        }
    }
    return range;
}

// The footprint scale (see `Reflected::scale`) of the reflection texel under `uv`, from its
// depth alone. `cos_theta` is the incidence of the eye rays of an orthographic camera, where
// the scale is L = h_q / cos(theta).
fn tap_scale(h: Heights, uv: vec2<f32>, cos_theta: f32) -> f32 {
    let depth = textureLoad(reflection_depth, texel_index(uv), 0).r;
    if u.eye_world.w < 0.5 {
        if depth >= EMPTY_DEPTH {
            return EMPTY_DISTANCE_M;
        }
        let v = vec4<f32>(ndc_of(uv), depth, 1.0);
        return max(dot(h.reflected_num, v) / dot(h.reflected_den, v), 0.0) / max(cos_theta, 1e-3);
    }
    if depth >= EMPTY_DEPTH {
        return 1.0;
    }
    let v = vec4<f32>(ndc_of(uv), depth, 1.0);
    let h_q = max(dot(h.reflected_num, v) / dot(h.reflected_den, v), 0.0);
    return h_q / max(h.eye + h_q, 1e-6);
}

fn texel_index(uv: vec2<f32>) -> vec2<i32> {
    let size = vec2<i32>(u.target_size.xy);
    return clamp(vec2<i32>(floor(uv * u.target_size.xy)), vec2<i32>(0), size - 1);
}


// What every entry point needs about its texel.
struct Texel {
    ok: bool,
    uv: vec2<f32>,
    hit: FloorHit,
    row: LobeRow,
    centre: Reflected,
    // Texels per radian of lobe angle along the streak (a vector) and across it (a length).
    along: vec2<f32>,
    across: f32,
    // Cosine of the view ray's incidence on the floor.
    cos_theta: f32,
    // The texel's (perturbed) reflected ray meets nothing the buffer holds: the environment
    // alone (normal maps, `perturbed`).
    miss: bool,
}

// The texel with the lobe of the floor's uniform material.
fn texel_at(frag: vec4<f32>) -> Texel {
    var t = texel_geometry(frag);
    t.row = lobe_row(acos(t.cos_theta));
    return t;
}

// Everything about the texel but its lobe row.
fn texel_geometry(frag: vec4<f32>) -> Texel {
    let uv = frag.xy * u.target_size.zw;
    return texel_from(uv, floor_hit(uv), vec2<i32>(frag.xy));
}

// The texel whose gather is centred on `uv` (reflection texel `texel`), for the floor point of
// `hit` and the reflected ray that is the mirror image of `hit.dir`.
fn texel_from(uv: vec2<f32>, hit: FloorHit, texel: vec2<i32>) -> Texel {
    var t: Texel;
    t.uv = uv;
    t.hit = hit;
    t.ok = t.hit.ok;
    let n = u.plane.xyz;
    t.cos_theta = clamp(-dot(n, t.hit.dir), 0.0, 1.0);
    t.miss = false;
    t.centre = reflected_at(texel, t.uv, t.hit);
    // The lobe's two axes at the mirrored point: `up` lies in the plane of incidence (a lobe
    // direction with more elevation reaches a point further along -up), `side` across it.
    let up = normalize(n - dot(n, t.hit.dir) * t.hit.dir);
    let side = normalize(cross(t.hit.dir, n));
    let q = t.centre.mirrored;
    let l = t.centre.distance;
    let s0 = texel_of(q);
    t.along = (texel_of(q - up * (PROBE_RAD * l)) - s0) / PROBE_RAD;
    t.across = length(texel_of(q + side * (PROBE_RAD * l)) - s0) / PROBE_RAD;
    return t;
}

// The mirror direction of the eye ray `dir` about the reflector.
fn mirror_direction(dir: vec3<f32>) -> vec3<f32> {
    let n = u.plane.xyz;
    return dir - 2.0 * dot(dir, n) * n;
}

// The environment in the mirror direction of `dir` at the prefiltered width of `alpha` (nothing
// without an environment: the constant folds the lookup away).
fn environment_mirrored(dir: vec3<f32>, alpha: f32) -> vec3<f32> {
    if !ENVIRONMENT {
        return vec3<f32>(0.0);
    }
    return environment_radiance(mirror_direction(dir), alpha);
}

// The reflection `c` (premultiplied by its filtered coverage `c.a`) with `env` filling the rest
// of the lobe; then opaque, so the composite's hole filling (a divide by coverage) keeps it.
fn with_environment(c: vec4<f32>, env: vec3<f32>) -> vec4<f32> {
    if !ENVIRONMENT {
        return c;
    }
    return vec4<f32>(c.rgb + env * clamp(1.0 - c.a, 0.0, 1.0), 1.0);
}

// The environment over the rough lobe of `row` around the mirror direction of `dir`, from the
// same eight equal-energy strata along the plane of incidence as the screen-space gather: the
// table's quantiles carry the lobe's off-specular tilt and its clipping at the horizon, which
// one lookup of the n = v = r prefiltered lobe would miss (at grazing angles half of that lobe
// lies below the floor). Each stratum is looked up at the prefiltered width that matches the
// lobe's across-streak width here: alpha scaled by across sigma(theta) / across sigma(0),
// since the prefiltered levels hold the lobe seen head-on.
fn environment_over_lobe(row: ptr<function, LobeRow>, dir: vec3<f32>, lobe: Lobe) -> vec3<f32> {
    if !ENVIRONMENT {
        return vec3<f32>(0.0);
    }
    let n = u.plane.xyz;
    let r = mirror_direction(dir);
    let towards_normal = normalize(n - dot(n, r) * r);
    let alpha = lobe.alpha * (*row).across_sigma / max(lobe.head_on_across, 1e-6);
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < ALONG_TAPS; k++) {
        let delta = (*row).along[k];
        var d = r * cos(delta) + towards_normal * sin(delta);
        // A direction below the reflector is no reflection: it grazes the horizon instead.
        d = normalize(d - min(dot(d, n), 0.0) * n);
        sum += environment_radiance(d, alpha);
    }
    return sum / f32(ALONG_TAPS);
}

fn energy(row: LobeRow, metallic: f32) -> vec3<f32> {
    let metal = row.albedo_no_fresnel * u.metal_color.rgb;
    return mix(vec3<f32>(row.albedo), metal, metallic);
}

// Most samples per along-streak stratum: the strata in the lobe's tails are wider than its
// across-streak width, and one isotropic mip fetch per stratum would blur them sideways as much
// as along; several fetches at the across width's level keep the streak narrow.
const MAX_SUBTAPS: u32 = 4u;
// Along-streak span (texels) of the whole lobe below which one fetch of the texel itself is the
// lobe: the strata would all land in it.
const SHARP_SPAN_TEXELS: f32 = 0.5;

// The width of stratum k of the along distribution: the distance between the midpoints to its
// neighbouring quantiles (at the ends, one full gap).
fn stratum_width(row: ptr<function, LobeRow>, k: u32) -> f32 {
    if k == 0u {
        return (*row).along[1] - (*row).along[0];
    }
    if k == ALONG_TAPS - 1u {
        return (*row).along[ALONG_TAPS - 1u] - (*row).along[ALONG_TAPS - 2u];
    }
    return 0.5 * ((*row).along[k + 1u] - (*row).along[k - 1u]);
}

// Whether no geometry lies within `extent_texels` of `uv` in the reflection buffer: one fetch of
// the coverage mip level whose bilinear footprint spans that distance (a level-L fetch covers at
// least 2^(L-1) texels to each side). False when no level is coarse enough.
fn nothing_within(uv: vec2<f32>, extent_texels: f32) -> bool {
    let lod = ceil(log2(max(extent_texels, 1.0))) + 1.0;
    if lod > u.params.y {
        return false;
    }
    return textureSampleLevel(reflection, trilinear, uv, lod).a <= 1e-6;
}

// Probes along the streak of an empty texel's lobe (see `nearby_scale`).
const STREAK_PROBES: u32 = 24u;

// Offsets across the streak, in across sigmas of the lobe at the texel's own footprint, at which
// `nearby_scale` also probes (both sides).
const ACROSS_PROBES: array<f32, 3> = array<f32, 3>(0.25, 0.75, 1.5);

// The largest footprint scale of the geometry that probes of the lobe's reach see from `t`: the
// strata's centres along the streak and a few offsets across it (0 when they see none).
fn nearby_scale(h: Heights, t: Texel, row: ptr<function, LobeRow>, side: vec2<f32>, cos_theta: f32) -> f32 {
    var s = 0.0;
    // Evenly along the whole streak, its tails' outer edges included: the strata's centres
    // alone missed a band of content lying between two of them, and a texel one step on found
    // it, so a rough floor's glow under a floating object broke into blocks and ended in hard
    // edges (docs/environment.md).
    let first = (*row).along[0] - 0.5 * stratum_width(row, 0u);
    let last = (*row).along[ALONG_TAPS - 1u] + 0.5 * stratum_width(row, ALONG_TAPS - 1u);
    for (var k = 0u; k < STREAK_PROBES; k++) {
        let delta = mix(first, last, f32(k) / f32(STREAK_PROBES - 1u));
        let uv = t.uv + clamp(delta, side.x, side.y) * t.along * u.target_size.zw;
        s = max(s, probe_scale(h, uv, cos_theta));
    }
    // Across the streak: perpendicular to it on screen.
    let along_dir = normalize(t.along + vec2<f32>(1e-9, 0.0));
    let across_dir = vec2<f32>(-along_dir.y, along_dir.x) * (*row).across_sigma * t.across;
    for (var k = 0u; k < 3u; k++) {
        let offset = across_dir * ACROSS_PROBES[k] * u.target_size.zw;
        s = max(s, probe_scale(h, t.uv + offset, cos_theta));
        s = max(s, probe_scale(h, t.uv - offset, cos_theta));
    }
    return s;
}

// The footprint scale of the geometry under `uv`, or 0 where the buffer holds none.
fn probe_scale(h: Heights, uv: vec2<f32>, cos_theta: f32) -> f32 {
    if textureLoad(reflection_depth, texel_index(uv), 0).r >= EMPTY_DEPTH {
        return 0.0;
    }
    return tap_scale(h, uv, cos_theta);
}

// The rough floor: each stratum of the lobe's along-streak distribution (equal energy, from the
// table's quantiles) is covered by a few fetches of the mip level that matches the lobe's
// across-streak width, weighted by the depth at the stratum's centre (scatter as gather) and
// scaled by the energy.
@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return rough_floor(frag, texel_at(frag), uniform_lobe());
}

// The rough floor's gather (fs_main) for texel `t_in` with the lobe `lobe`.
fn rough_floor(frag: vec4<f32>, t_in: Texel, lobe: Lobe) -> vec4<f32> {
    var t = t_in;
    if !t.ok {
        return vec4<f32>(0.0);
    }
    var row = t.row;
    var along_len = length(t.along);
    // The across-streak blur as the width of a level-L texel (see LOD_WIDTH_PER_SIGMA).
    var across_box = max(LOD_WIDTH_PER_SIGMA * row.across_sigma * t.across, 1.0);
    let span_texels = (row.along[ALONG_TAPS - 1u] - row.along[0]) * along_len;
    if span_texels < SHARP_SPAN_TEXELS && across_box <= 1.0 {
        // The whole lobe falls inside one texel (a smooth floor, or content touching it).
        let env = environment_mirrored(t.hit.dir, lobe.alpha);
        let color = with_environment(textureLoad(reflection, texel_index(t.uv), 0), env);
        return vec4<f32>(color.rgb * energy(row, lobe.metallic), color.a);
    }
    let h = heights();
    let cos_theta = clamp(-dot(u.plane.xyz, t.hit.dir), 0.0, 1.0);
    var side = floor_side(h, t, along_len);
    if t.centre.empty {
        // The texel reflects the environment: its own footprint is that of a point at infinity,
        // but the buffer adds only light that nearby geometry scatters into it, over that
        // geometry's footprint. With none within the lobe's reach, the environment is all.
        let reach = max(abs(row.along[0] - 0.5 * stratum_width(&row, 0u)),
            abs(row.along[ALONG_TAPS - 1u] + 0.5 * stratum_width(&row, ALONG_TAPS - 1u)));
        if nothing_within(t.uv, reach * along_len + 2.0 * across_box) {
            let color = with_environment(vec4<f32>(0.0), environment_over_lobe(&row, t.hit.dir, lobe));
            return vec4<f32>(color.rgb * energy(row, lobe.metallic), color.a);
        }
        // Otherwise gather at the footprint of the farthest geometry the probes find, the widest
        // that can scatter into this texel (footprints scale with L / (D + L)). Where they find
        // none, the geometry lies off the lobe's axes and its own, narrower footprint does not
        // reach this texel: a gather at the infinite footprint would instead spread it over
        // the coarse levels' blocks (ghosts).
        let scale = nearby_scale(h, t, &row, side, cos_theta);
        if scale <= 0.0 {
            let color = with_environment(vec4<f32>(0.0), environment_over_lobe(&row, t.hit.dir, lobe));
            return vec4<f32>(color.rgb * energy(row, lobe.metallic), color.a);
        }
        if scale < t.centre.scale {
            let shrink = scale / t.centre.scale;
            t.along *= shrink;
            t.across *= shrink;
            t.centre.scale = scale;
            along_len *= shrink;
            across_box = max(across_box * shrink, 1.0);
            side = floor_side(h, t, along_len);
        }
    }
    var sum = vec4<f32>(0.0);
    var weight = 0.0;
    let max_lod = u.params.y;
    for (var k = 0u; k < ALONG_TAPS; k++) {
        let width = stratum_width(&row, k);
        let width_texels = width * along_len;
        let centre_uv = t.uv + clamp(row.along[k], side.x, side.y) * t.along * u.target_size.zw;
        // Scatter as gather, by the depth at the stratum's centre: content seen with a smaller
        // footprint than this texel's (ratio rho < 1: nearer to the floor) spreads its light
        // over a lobe rho times as wide on screen, so it is fetched sharper across and weighted
        // by that narrower lobe's density at this offset, relative to the one the strata
        // sample (a Gaussian of the lobe's along sigma): (1 / rho) exp(-delta^2 (1/rho^2 - 1)
        // / (2 sigma^2)). Farther content (rho > 1) keeps this texel's lobe.
        let rho = clamp(tap_scale(h, centre_uv, cos_theta) / max(t.centre.scale, 1e-6), 1e-3, 1.0);
        let z = row.along[k] / max(row.along_sigma, 1e-6);
        var gate = exp(-0.5 * z * z * (1.0 / (rho * rho) - 1.0)) / rho;
        let tap_across = max(across_box * rho, 1.0);
        let subtaps = u32(clamp(ceil(width_texels / tap_across), 1.0, f32(MAX_SUBTAPS)));
        let lod = clamp(log2(max(tap_across, width_texels / f32(subtaps))), 0.0, max_lod);
        var stratum = vec4<f32>(0.0);
        for (var j = 0u; j < subtaps; j++) {
            let delta = clamp(row.along[k] + width * ((f32(j) + 0.5) / f32(subtaps) - 0.5), side.x, side.y);
            let uv = t.uv + delta * t.along * u.target_size.zw;
            stratum += textureSampleLevel(reflection, trilinear, uv, lod);
        }
        sum += gate / f32(subtaps) * stratum;
        weight += gate;
    }
    var color = sum / max(weight, 1e-6);
    if weight < 1e-3 {
        color = textureSampleLevel(reflection, trilinear, t.uv, 0.0);
    }
    color = with_environment(color, environment_over_lobe(&row, t.hit.dir, lobe));
    return vec4<f32>(color.rgb * energy(row, lobe.metallic), color.a);
}

// One vec4 of the roughness lobe table: bin i's k-th vec4 in row j.
fn table_texel(j: u32, i: u32, k: u32) -> vec4<f32> {
    return textureLoad(lobe_tables, vec2<i32>(i32(i * ROW_VEC4S + k), i32(j)), 0);
}

// The lobe row at incidence `theta` and perceptual roughness `roughness`: bilinear in the
// theta bins and the table's roughness rows (lobe_row's packing).
fn lobe_row_rough(theta: f32, roughness: f32) -> LobeRow {
    let f = clamp(theta / HALF_PI, 0.0, 1.0) * f32(THETA_BINS - 1u);
    let i0 = min(u32(floor(f)), THETA_BINS - 1u);
    let i1 = min(i0 + 1u, THETA_BINS - 1u);
    let t = f - f32(i0);
    // Rows are even in roughness; between two, the weight is linear in alpha = roughness^2,
    // in which a lobe's angles grow linearly while it is narrow (docs/materials.md).
    let rows = floor_material.params.z;
    let r = clamp(roughness, 0.0, 1.0);
    let last = u32(rows);
    let j0 = min(u32(floor(r * rows)), last);
    let j1 = min(j0 + 1u, last);
    let r0 = f32(j0) / rows;
    let r1 = f32(j1) / rows;
    let s = select(0.0, clamp((r * r - r0 * r0) / max(r1 * r1 - r0 * r0, 1e-12), 0.0, 1.0), j1 > j0);
    var v: array<vec4<f32>, 3>;
    for (var k = 0u; k < ROW_VEC4S; k++) {
        let low = mix(table_texel(j0, i0, k), table_texel(j0, i1, k), t);
        let high = mix(table_texel(j1, i0, k), table_texel(j1, i1, k), t);
        v[k] = mix(low, high, s);
    }
    var row: LobeRow;
    row.along = array<f32, 8>(v[0].x, v[0].y, v[0].z, v[0].w, v[1].x, v[1].y, v[1].z, v[1].w);
    row.albedo = v[2].x;
    row.albedo_no_fresnel = v[2].y;
    row.across_sigma = v[2].z;
    row.along_sigma = v[2].w;
    return row;
}

// A reflection texel's footprint on the floor: where the eye rays through it and through its
// right and lower neighbours meet the reflector (exact for a plane). Computed once per texel
// and mapped into each floor texture's coordinates by that texture's affine map.
struct Footprint {
    centre: vec4<f32>,
    right: vec4<f32>,
    down: vec4<f32>,
}

fn footprint_at(frag: vec2<f32>) -> Footprint {
    let texel = u.target_size.zw;
    var f: Footprint;
    f.centre = vec4<f32>(floor_hit(frag * texel).point, 1.0);
    f.right = vec4<f32>(floor_hit((frag + vec2<f32>(1.0, 0.0)) * texel).point, 1.0);
    f.down = vec4<f32>(floor_hit((frag + vec2<f32>(0.0, 1.0)) * texel).point, 1.0);
    return f;
}

// A footprint in a texture's coordinates: the centre's uv and its change to the neighbours.
struct TextureFootprint {
    uv: vec2<f32>,
    ddx: vec2<f32>,
    ddy: vec2<f32>,
}

fn mapped(f: Footprint, u_row: vec4<f32>, v_row: vec4<f32>) -> TextureFootprint {
    var t: TextureFootprint;
    t.uv = vec2<f32>(dot(u_row, f.centre), dot(v_row, f.centre));
    t.ddx = vec2<f32>(dot(u_row, f.right), dot(v_row, f.right)) - t.uv;
    t.ddy = vec2<f32>(dot(u_row, f.down), dot(v_row, f.down)) - t.uv;
    return t;
}

// Most fetches of the floor texture per texel along the major axis of its footprint.
const MATERIAL_TAPS: u32 = 4u;

// (perceptual roughness, metalness) of the floor under the texel of footprint `f`: the
// texture's mean over the footprint, times the factors. Towards the horizon the footprint is long and
// thin, so the mean is taken anisotropically here, by up to MATERIAL_TAPS fetches along its
// major axis at the minor axis's level, rather than left to the sampler (whose anisotropy
// is 1 on drivers where 8x hangs, and which would then blur a texel's roughness over its
// footprint's long side: a rough stripe's roughness bleeding sideways near the horizon).
fn floor_material_at(f: Footprint) -> vec2<f32> {
    let t = mapped(f, floor_material.uv_from_world_u, floor_material.uv_from_world_v);
    let uv = t.uv;
    let lx = length(t.ddx);
    let ly = length(t.ddy);
    let major = select(t.ddy, t.ddx, lx >= ly);
    let minor = select(t.ddx, t.ddy, lx >= ly);
    let taps = u32(clamp(ceil(length(major) / max(length(minor), 1e-12)), 1.0, f32(MATERIAL_TAPS)));
    let step = major / f32(taps);
    var sum = vec4<f32>(0.0);
    for (var k = 0u; k < taps; k++) {
        let offset = (f32(k) + 0.5) / f32(taps) - 0.5;
        sum += textureSampleGrad(floor_metallic_roughness, floor_sampler, uv + major * offset, step, minor);
    }
    let s = sum / f32(taps);
    return clamp(vec2<f32>(s.g, s.b) * floor_material.params.xy, vec2<f32>(0.0), vec2<f32>(1.0));
}

// The floor's perturbed normal (world space) under the texel of footprint `f`: the normal map's mean
// over the texel's footprint, scaled as glTF says (X and Y by `scale`), in the frame the Khronos
// sample viewer builds without tangents: T along increasing u in the plane, B = N x T.
fn floor_normal_at(f: Footprint) -> vec3<f32> {
    let t = mapped(f, floor_material.normal_uv_from_world_u, floor_material.normal_uv_from_world_v);
    let c = textureSampleGrad(floor_normal, floor_normal_sampler, t.uv, t.ddx, t.ddy).xyz * 2.0 - 1.0;
    let tangent_space = vec3<f32>(c.xy * floor_material.normal_params.x, max(c.z, 1e-3));
    let n = u.plane.xyz;
    // dP/du within the plane: orthogonal to the gradient of v, one unit of u along it.
    let grad_u = floor_material.normal_uv_from_world_u.xyz;
    let grad_v = floor_material.normal_uv_from_world_v.xyz;
    let across_v = cross(n, grad_v - n * dot(n, grad_v));
    let tangent = normalize(across_v * sign(dot(grad_u, across_v)) + vec3<f32>(1e-12, 0.0, 0.0));
    let bitangent = cross(n, tangent);
    return normalize(mat3x3<f32>(tangent, bitangent, n) * tangent_space);
}

// Depth of a (mirrored) world point along the main camera's view: clip w for a perspective
// camera, clip z for an orthographic one; either is affine along a ray.
fn view_depth(p: vec3<f32>) -> f32 {
    let clip = u.clip_from_world * vec4<f32>(p, 1.0);
    return select(clip.z, clip.w, u.eye_world.w > 0.5);
}

// Steps of the search along the perturbed ray (see `perturbed`), evenly spaced on screen.
const NORMAL_STEPS: u32 = 24u;

// How far behind the buffer's content the ray may be at the crossing, as a fraction of its
// depth, for the crossing to be a hit rather than the ray passing behind a silhouette.
const HIT_THICKNESS: f32 = 0.1;

// The ray's depth behind the buffer's content where its point at distance `s` projects
// (negative in front; -1 where the buffer holds nothing).
fn ray_gap(hit: FloorHit, s: f32) -> f32 {
    let point = hit.point + hit.dir * s;
    let uv = texel_of(point) * u.target_size.zw;
    let seen = reflected_at(texel_index(uv), uv, hit);
    if seen.empty {
        return -1.0;
    }
    return view_depth(point) - view_depth(seen.mirrored);
}

// Bisection steps that narrow the bracket of a crossing before its secant.
const REFINE_STEPS: u32 = 4u;

// The crossing of the ray with the buffer's content between distances `low` (in front) and
// `high` (behind): bisection, then the secant's zero in the last bracket.
fn refined(hit: FloorHit, low_in: f32, high_in: f32) -> f32 {
    var low = low_in;
    var high = high_in;
    for (var k = 0u; k < REFINE_STEPS; k++) {
        let mid = 0.5 * (low + high);
        if ray_gap(hit, mid) >= 0.0 {
            high = mid;
        } else {
            low = mid;
        }
    }
    let gap_low = min(ray_gap(hit, low), 0.0);
    let gap_high = max(ray_gap(hit, high), 0.0);
    return mix(low, high, clamp(-gap_low / max(gap_high - gap_low, 1e-9), 0.0, 1.0));
}

// Texel `t` seen through the perturbed normal `normal`: the reflected ray r' of the view ray
// about it reaches the mirrored scene elsewhere than the plane's mirror ray, by an offset that
// grows with the reflected point's distance. In the mirrored scene the ray is P + s m (m the
// mirror image of r'), and it is searched as screen-space reflections search: at points evenly
// spaced along its projection on screen up to the environment's distance (clip coordinates
// are affine in the distance s, so s = sigma w0 / (1 - sigma dw) puts sigma evenly on screen),
// the first point whose depth lies behind what the buffer holds where it projects brackets the
// hit, and bisection then a secant step within the bracket place it (depth is affine along
// the ray). Doubling steps in distance instead skipped thin content: a sample before it
// projected onto nothing, the next beyond it. The gather is centred there, with the lobe's axes following r'.
// Without a hit (the ray leaves the screen or passes behind everything) the texel reflects the
// environment alone (`Texel::miss`).
fn perturbed(t: Texel, normal: vec3<f32>) -> Texel {
    let n = u.plane.xyz;
    let d = t.hit.dir;
    var r = d - 2.0 * dot(d, normal) * normal;
    // A ray turned below the floor grazes it instead.
    r = normalize(r + n * max(1e-3 - dot(r, n), 0.0));
    var hit = t.hit;
    // The eye ray whose mirror image is r': the filter's geometry follows it.
    hit.dir = r - 2.0 * dot(r, n) * n;
    var before = 0.0;
    var found = false;
    var along = 0.0;
    let w0 = (u.clip_from_world * vec4<f32>(hit.point, 1.0)).w;
    let dw = (u.clip_from_world * vec4<f32>(hit.dir, 0.0)).w;
    let far = EMPTY_DISTANCE_M / (w0 + EMPTY_DISTANCE_M * dw);
    for (var k = 1u; k <= NORMAL_STEPS && !found; k++) {
        let sigma = far * f32(k) / f32(NORMAL_STEPS);
        let s = sigma * w0 / max(1.0 - sigma * dw, 1e-6);
        let point = hit.point + hit.dir * s;
        let uv = texel_of(point) * u.target_size.zw;
        if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) {
            break;
        }
        let seen = reflected_at(texel_index(uv), uv, hit);
        let depth = view_depth(point);
        if !seen.empty {
            let gap = depth - view_depth(seen.mirrored);
            if gap >= 0.0 {
                along = refined(hit, before, s);
                found = gap <= HIT_THICKNESS * depth || k == 1u;
            }
        }
        before = s;
    }
    var uv = texel_of(hit.point + hit.dir * EMPTY_DISTANCE_M) * u.target_size.zw;
    if found {
        uv = texel_of(hit.point + hit.dir * along) * u.target_size.zw;
    }
    var out = texel_from(uv, hit, texel_index(uv));
    out.miss = !found;
    return out;
}

// The rough floor with per-pixel roughness and metalness (docs/materials.md): each texel takes
// its own lobe, footprint, mip level and E(theta, a), from the floor texture under it.
@fragment
fn fs_textured(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let geometric = texel_geometry(frag);
    let footprint = footprint_at(frag.xy);
    let material = floor_material_at(footprint);
    var t = geometric;
    var cos_theta = t.cos_theta;
    if NORMAL_MAP && t.ok {
        let normal = floor_normal_at(footprint);
        // Fresnel and the lobe see the view ray against the perturbed normal.
        cos_theta = clamp(-dot(t.hit.dir, normal), 0.0, 1.0);
        t = perturbed(t, normal);
    }
    let base = lobe_of(frag, t, cos_theta, material.x, material.y);
    if !COAT {
        return base;
    }
    // The clear coat: its own lobe on the geometric normal (glTF's default without a coat
    // normal map), a dielectric; the base keeps what the coat does not reflect.
    let coat_roughness = floor_material.coat.y;
    let coat = lobe_of(frag, geometric, geometric.cos_theta, coat_roughness, 0.0);
    let factor = floor_material.coat.x;
    let coat_albedo = lobe_row_rough(acos(geometric.cos_theta), coat_roughness).albedo;
    let kept = 1.0 - factor * coat_albedo;
    return vec4<f32>(coat.rgb * factor + base.rgb * kept, max(coat.a, base.a));
}

// The reflection of texel `t` through a lobe of perceptual roughness `roughness` at
// incidence `cos_theta` (the view ray against the normal the lobe sits on), scaled by the
// lobe's directional albedo for `metallic`.
fn lobe_of(frag: vec4<f32>, t_in: Texel, cos_theta: f32, roughness: f32, metallic: f32) -> vec4<f32> {
    var t = t_in;
    t.row = lobe_row_rough(acos(cos_theta), roughness);
    var lobe: Lobe;
    lobe.alpha = roughness * roughness;
    lobe.metallic = metallic;
    lobe.head_on_across = lobe_row_rough(0.0, roughness).across_sigma;
    if t.miss {
        var row = t.row;
        let color = with_environment(vec4<f32>(0.0), environment_over_lobe(&row, t.hit.dir, lobe));
        return vec4<f32>(color.rgb * energy(row, lobe.metallic), color.a);
    }
    return rough_floor(frag, t, lobe);
}

// The smooth floor (roughness 0): the sharp mirror times the exact Fresnel factor of the view
// ray (a smooth lobe's albedo is F itself, so no table interpolation), or the metal's colour.
@fragment
fn fs_sharp(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = frag.xy * u.target_size.zw;
    let hit = floor_hit(uv);
    if !hit.ok {
        return vec4<f32>(0.0);
    }
    let f = fresnel_dielectric(-dot(u.plane.xyz, hit.dir), u.params.z);
    let env = environment_mirrored(hit.dir, 0.0);
    let color = with_environment(textureLoad(reflection, vec2<i32>(frag.xy), 0), env);
    return vec4<f32>(color.rgb * mix(vec3<f32>(f), u.metal_color.rgb, u.params.x), color.a);
}

// Footprint debug colours: red = along-streak box width, green = across (in texels, 16 =
// full), blue = anisotropy along / across (16 = full).
@fragment
fn fs_footprint(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let t = texel_at(frag);
    if !t.ok {
        return vec4<f32>(0.0);
    }
    let along_box = BOX_FROM_SIGMA * t.row.along_sigma * length(t.along);
    let across_box = BOX_FROM_SIGMA * t.row.across_sigma * t.across;
    let anisotropy = along_box / max(across_box, 1e-3);
    return vec4<f32>(along_box / 16.0, across_box / 16.0, anisotropy / 16.0, 1.0);
}
