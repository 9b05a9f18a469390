//! Checks of the procedural cathedral against the paper's description and the renderer's needs.

use glossy_scene::cathedral::{
    cathedral, CathedralOptions, AISLE_WALL_X_M, FLOOR_MESH, LENGTH_M, PAPER_TRIANGLES, SPRING_Y_M,
};
use glossy_scene::{Scene, SceneError, Vec3};

fn build(detail: f32) -> Scene {
    cathedral(&CathedralOptions { detail }).expect("cathedral builds")
}

fn breakdown(scene: &Scene) -> String {
    scene
        .meshes
        .iter()
        .map(|m| format!("{}={}", m.name, m.triangle_count()))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn default_detail_matches_the_papers_triangle_count_within_one_percent() {
    let scene = cathedral(&CathedralOptions::default()).unwrap();
    let count = scene.triangle_count();
    let tolerance = PAPER_TRIANGLES / 100;
    assert!(
        count.abs_diff(PAPER_TRIANGLES) <= tolerance,
        "{count} triangles, want {PAPER_TRIANGLES} +- {tolerance}: {}",
        breakdown(&scene)
    );
}

#[test]
fn generation_is_deterministic() {
    let (a, b) = (build(1.0), build(1.0));
    assert_eq!(a.content_hash(), b.content_hash());
    assert!(a == b);
    // The hash really covers vertex and texel bytes.
    let mut c = b.clone();
    c.meshes[3].vertices[7].position[1] += 1e-3;
    assert_ne!(a.content_hash(), c.content_hash());
    let mut d = b.clone();
    d.textures[2].rgba8[100] ^= 1;
    assert_ne!(a.content_hash(), d.content_hash());
}

#[test]
fn scene_validates() {
    for detail in [0.1, 0.25, 1.0, 2.0] {
        build(detail).validate().unwrap();
    }
}

#[test]
fn every_mesh_is_textured() {
    let scene = build(1.0);
    for mesh in &scene.meshes {
        let material = &scene.materials[mesh.material];
        let texture = material
            .base_color_texture
            .unwrap_or_else(|| panic!("{} has untextured material {}", mesh.name, material.name));
        let texture = &scene.textures[texture];
        assert!(
            texture.width >= 256 && texture.height >= 256,
            "{}",
            texture.name
        );
        assert_eq!(material.base_color_factor, [1.0; 4]);
        assert!(mesh.triangle_count() > 0, "{} is empty", mesh.name);
    }
    // Texture coordinates vary across every mesh (so the textures are actually mapped).
    for mesh in &scene.meshes {
        let first = mesh.vertices[0].uv;
        assert!(mesh.vertices.iter().any(|v| v.uv != first), "{}", mesh.name);
    }
}

#[test]
fn floor_is_the_flat_upward_reflector_covering_the_hall() {
    let scene = build(1.0);
    let reflector = *scene.reflector().expect("has a reflector");
    assert_eq!(reflector.mesh, FLOOR_MESH);
    assert_eq!(reflector.plane.normal, Vec3::Y);
    assert_eq!(reflector.plane.offset, 0.0);
    let floor = &scene.meshes[reflector.mesh];
    assert_eq!(floor.name, "floor");
    assert_eq!(scene.reflector_triangle_count(), floor.triangle_count());
    let mut floor_bounds = glossy_scene::Aabb::EMPTY;
    for v in &floor.vertices {
        assert_eq!(v.position[1], 0.0);
        assert_eq!(v.normal, [0.0, 1.0, 0.0]);
        floor_bounds.extend(v.position());
    }
    // The floor reaches the walls on every side.
    assert!((floor_bounds.min.x + AISLE_WALL_X_M).abs() < 1e-4);
    assert!((floor_bounds.max.x - AISLE_WALL_X_M).abs() < 1e-4);
    assert!(floor_bounds.max.z.abs() < 1e-4);
    assert!((floor_bounds.min.z + LENGTH_M).abs() < 1e-3);
    // Nothing but the floor lies below it.
    assert!(scene.bounds().min.y >= -1e-4);
    // The floor is moderately tessellated: big quads, not one quad and not a fine mesh.
    assert!(
        (50..=2000).contains(&floor.triangle_count()),
        "{}",
        floor.triangle_count()
    );
}

/// For every triangle the winding normal agrees with the average vertex normal, and every
/// normal has unit length.
#[test]
fn winding_agrees_with_normals() {
    for detail in [0.25, 1.0] {
        let scene = build(detail);
        for mesh in &scene.meshes {
            for v in &mesh.vertices {
                assert!(
                    (v.normal().length() - 1.0).abs() < 1e-4,
                    "{} normal {:?}",
                    mesh.name,
                    v.normal
                );
            }
            let mut backwards = 0;
            let mut degenerate = 0;
            for tri in mesh.indices.chunks_exact(3) {
                let v = [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize]);
                let face =
                    (v[1].position() - v[0].position()).cross(v[2].position() - v[0].position());
                if face.length() < 1e-9 {
                    degenerate += 1;
                    continue;
                }
                let average = v[0].normal() + v[1].normal() + v[2].normal();
                if face.normalize().dot(average.normalize()) <= 0.0 {
                    backwards += 1;
                }
            }
            assert_eq!(
                backwards, 0,
                "{}: {backwards} triangles wind against their normals",
                mesh.name
            );
            assert_eq!(
                degenerate, 0,
                "{}: {degenerate} degenerate triangles",
                mesh.name
            );
        }
    }
}

/// Surfaces face the hall: from the nave's centre line, walls, vault and ceilings are seen from
/// their front side.
#[test]
fn enclosing_surfaces_face_inwards() {
    let scene = build(1.0);
    for name in ["vault", "end_walls", "aisle_ceilings"] {
        let mesh = scene.meshes.iter().find(|m| m.name == name).unwrap();
        for v in &mesh.vertices {
            let axis_point = Vec3::new(0.0, 6.0, v.position[2].clamp(-LENGTH_M + 1.0, -1.0));
            assert!(
                (axis_point - v.position()).dot(v.normal()) > 0.0,
                "{name} vertex {:?} faces away",
                v.position
            );
        }
    }
}

#[test]
fn bounds_are_sane() {
    let scene = build(1.0);
    let b = scene.bounds();
    assert!(b.min.y.abs() < 1e-4, "floor at y = 0");
    assert!(b.max.y > 14.0 && b.max.y < 20.0, "vault crown {}", b.max.y);
    assert!(b.max.z < 0.5 && b.min.z > -LENGTH_M - 0.5, "{b:?}");
    assert!(
        b.max.x > AISLE_WALL_X_M && b.max.x < AISLE_WALL_X_M + 1.0,
        "{b:?}"
    );
    // Columns stand on the floor inside the walls, arches and ceiling above them.
    let columns = scene.meshes.iter().find(|m| m.name == "columns").unwrap();
    let column_top = columns
        .vertices
        .iter()
        .map(|v| v.position[1])
        .fold(f32::MIN, f32::max);
    let column_bottom = columns
        .vertices
        .iter()
        .map(|v| v.position[1])
        .fold(f32::MAX, f32::min);
    assert!(column_bottom >= 0.0 && column_top > 6.0 && column_top <= SPRING_Y_M);
    for v in &columns.vertices {
        assert!(
            v.position[0].abs() < AISLE_WALL_X_M
                && v.position[2] < 0.0
                && v.position[2] > -LENGTH_M
        );
    }
    let ceiling_low = ["vault", "aisle_ceilings"]
        .iter()
        .map(|name| scene.meshes.iter().find(|m| &m.name == name).unwrap())
        .flat_map(|m| &m.vertices)
        .map(|v| v.position[1])
        .fold(f32::MAX, f32::min);
    assert!(
        ceiling_low > column_top + 2.0,
        "ceiling {ceiling_low} above columns {column_top}"
    );
    let arches = scene
        .meshes
        .iter()
        .find(|m| m.name == "arcade_arches")
        .unwrap();
    assert!(arches
        .vertices
        .iter()
        .all(|v| v.position[1] >= SPRING_Y_M - 1e-4));
}

#[test]
fn views_exist_and_lookup_reports_names() {
    let scene = build(1.0);
    let paper = scene.view("paper").unwrap();
    assert!((paper.eye.y - 1.65).abs() < 1e-6);
    assert!(paper.forward().z < -0.95, "looks down the nave (-z)");
    assert!(
        paper.target.y < paper.eye.y,
        "tilted a little down to show the floor"
    );
    let overview = scene.view("overview").unwrap();
    assert!(overview.eye.y > 3.0 && overview.forward().x.abs() > 0.2);
    let low = scene.view("low").unwrap();
    assert!((low.eye.y - 0.5).abs() < 1e-6);
    let bounds = scene.bounds();
    for view in &scene.views {
        assert!(
            bounds.contains(view.eye, 0.0),
            "{} eye inside the hall",
            view.name
        );
    }
    match scene.view("nave") {
        Err(SceneError::UnknownView { name, available }) => {
            assert_eq!(name, "nave");
            assert_eq!(available, scene.view_names());
            assert!(
                available.contains(&"paper".to_owned())
                    && available.contains(&"overview".to_owned())
            );
        }
        other => panic!("expected UnknownView, got {other:?}"),
    }
    let message = scene.view("nave").unwrap_err().to_string();
    assert!(
        message.contains("paper") && message.contains("overview"),
        "{message}"
    );
}

#[test]
fn triangle_count_scales_roughly_with_detail() {
    let base = build(1.0).triangle_count() as f64;
    for detail in [0.25f32, 4.0, 16.0] {
        let scene = build(detail);
        let ratio = scene.triangle_count() as f64 / (base * f64::from(detail));
        assert!(
            (0.75..=1.25).contains(&ratio),
            "detail {detail}: {} triangles, {ratio:.3} of proportional: {}",
            scene.triangle_count(),
            breakdown(&scene)
        );
    }
}

#[test]
fn bad_detail_is_an_error() {
    for detail in [f32::NAN, f32::INFINITY, -1.0, 0.0, 0.05, 33.0] {
        match cathedral(&CathedralOptions { detail }) {
            Err(SceneError::InvalidDetail { .. }) => {}
            other => panic!(
                "detail {detail}: expected InvalidDetail, got {:?}",
                other.map(|s| s.triangle_count())
            ),
        }
    }
    assert!(cathedral(&CathedralOptions { detail: 0.1 }).is_ok());
}

#[test]
fn textures_have_full_mip_chains_that_keep_their_brightness() {
    let scene = build(1.0);
    for texture in &scene.textures {
        let chain = texture.mip_chain();
        assert_eq!(
            chain.len() as u32,
            texture.width.ilog2() + 1,
            "{}",
            texture.name
        );
        let last = chain.last().unwrap();
        assert_eq!((last.width, last.height), (1, 1));
        // Linear-light averaging: the 1x1 mip's light matches the texture's mean light.
        let mean_linear = |bytes: &[u8]| {
            let n = bytes.len() / 4;
            (0..n)
                .map(|i| glossy_scene::srgb_to_linear(f32::from(bytes[4 * i + 1]) / 255.0))
                .sum::<f32>()
                / n as f32
        };
        let (top, bottom) = (mean_linear(&texture.rgba8), mean_linear(&last.rgba8));
        assert!(
            (top - bottom).abs() < 0.01,
            "{}: {top} vs {bottom}",
            texture.name
        );
    }
}

#[test]
fn floor_texture_has_contrast() {
    let scene = build(1.0);
    let floor = &scene.textures[scene.materials[scene.meshes[FLOOR_MESH].material]
        .base_color_texture
        .unwrap()];
    let luminance: Vec<u8> = floor.rgba8.chunks_exact(4).map(|p| p[1]).collect();
    let dark = luminance.iter().filter(|&&l| l < 60).count();
    let bright = luminance.iter().filter(|&&l| l > 180).count();
    let n = luminance.len();
    assert!(
        dark > n / 5 && bright > n / 5,
        "dark {dark}, bright {bright} of {n}"
    );
}

/// Writes every texture and its 1x1 mip to target/scene-textures/ for a look:
/// `cargo test -p glossy-scene -- --ignored dump_textures`.
#[test]
#[ignore]
fn dump_textures() {
    let scene = build(1.0);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/scene-textures");
    std::fs::create_dir_all(&dir).unwrap();
    for texture in &scene.textures {
        let path = dir.join(format!("{}.png", texture.name));
        image::save_buffer(
            &path,
            &texture.rgba8,
            texture.width,
            texture.height,
            image::ExtendedColorType::Rgba8,
        )
        .unwrap();
        println!("wrote {}", path.display());
    }
    println!("{}", breakdown(&scene));
}

/// Prints the triangle breakdown per detail level: `cargo test -p glossy-scene -- --ignored --nocapture print_triangle_counts`.
#[test]
#[ignore]
fn print_triangle_counts() {
    for detail in [0.25, 1.0, 4.0, 16.0] {
        let scene = build(detail);
        println!(
            "detail {detail}: {} triangles: {}",
            scene.triangle_count(),
            breakdown(&scene)
        );
    }
}

/// Nearest hit of a ray against all triangles: (distance, whether the hit face is front-facing).
fn cast(scene: &Scene, origin: Vec3, dir: Vec3) -> Option<(f32, bool, String)> {
    let mut best: Option<(f32, bool, String)> = None;
    for mesh in &scene.meshes {
        for tri in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize].position());
            // Moller-Trumbore.
            let (e1, e2) = (b - a, c - a);
            let p = dir.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-12 {
                continue;
            }
            let inv = 1.0 / det;
            let s = origin - a;
            let u = s.dot(p) * inv;
            if !(0.0..=1.0).contains(&u) {
                continue;
            }
            let q = s.cross(e1);
            let v = dir.dot(q) * inv;
            if v < 0.0 || u + v > 1.0 {
                continue;
            }
            let t = e2.dot(q) * inv;
            if t > 1e-4 && best.as_ref().is_none_or(|(bt, _, _)| t < *bt) {
                best = Some((t, e1.cross(e2).dot(dir) < 0.0, mesh.name.clone()));
            }
        }
    }
    best
}

/// The hall is closed and everything seen from inside is a front face: rays from inside in all
/// directions hit geometry within the hall, and the nearest hit faces the viewer (so back-face
/// culling would not open holes).
#[test]
fn hall_is_closed_and_seen_from_the_front() {
    let scene = build(0.25);
    let bounds = scene.bounds();
    let eyes = [
        Vec3::new(0.0, 1.65, -2.0),
        Vec3::new(7.2, 5.5, -1.2),
        Vec3::new(6.2, 1.65, -30.0),
        Vec3::new(0.0, 13.0, -27.0),
        Vec3::new(-2.0, 0.5, -50.0),
    ];
    let rays = 600;
    let mut problems = Vec::new();
    for eye in eyes {
        for i in 0..rays {
            // Fibonacci sphere: deterministic, evenly spread directions.
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / rays as f32;
            let r = (1.0 - y * y).sqrt();
            let phi = i as f32 * 2.399_963;
            let dir = Vec3::new(r * phi.cos(), y, r * phi.sin());
            match cast(&scene, eye, dir) {
                None => problems.push(format!("{eye} dir {dir}: escapes")),
                Some((t, front, name)) => {
                    if !bounds.contains(eye + dir * t, 1e-3) {
                        problems.push(format!("{eye} dir {dir}: hit outside bounds"));
                    }
                    if !front {
                        problems.push(format!("{eye} dir {dir}: back face of {name} at {t}"));
                    }
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "{} problems:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

/// Ray-cast previews of the views (textured, simple n.l shading, no reflections) in
/// target/scene-previews/ (brute force, so use release):
/// `cargo test -p glossy-scene --release -- --ignored dump_view_previews`.
#[test]
#[ignore]
fn dump_view_previews() {
    let scene = build(0.25);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/scene-previews");
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (200u32, 160u32);
    for view in &scene.views {
        let forward = view.forward();
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        let tan_half = (view.fov_y_deg.to_radians() * 0.5).tan();
        let mut pixels = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let sx = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * tan_half * w as f32 / h as f32;
                let sy = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * tan_half;
                let dir = (forward + right * sx + up * sy).normalize();
                let mut best: Option<(f32, usize, [u32; 3], f32, f32)> = None;
                for (m, mesh) in scene.meshes.iter().enumerate() {
                    for tri in mesh.indices.chunks_exact(3) {
                        let [a, b, c] =
                            [tri[0], tri[1], tri[2]].map(|i| mesh.vertices[i as usize].position());
                        let (e1, e2) = (b - a, c - a);
                        let p = dir.cross(e2);
                        let det = e1.dot(p);
                        if det.abs() < 1e-12 {
                            continue;
                        }
                        let s = view.eye - a;
                        let u = s.dot(p) / det;
                        let q = s.cross(e1);
                        let v = dir.dot(q) / det;
                        let t = e2.dot(q) / det;
                        if u >= 0.0
                            && v >= 0.0
                            && u + v <= 1.0
                            && t > 1e-4
                            && best.is_none_or(|b| t < b.0)
                        {
                            best = Some((t, m, [tri[0], tri[1], tri[2]], u, v));
                        }
                    }
                }
                let color = match best {
                    None => [255, 0, 255],
                    Some((_, m, tri, u, v)) => {
                        let mesh = &scene.meshes[m];
                        let [a, b, c] = tri.map(|i| mesh.vertices[i as usize]);
                        let bary = [1.0 - u - v, u, v];
                        let mut uv = [0.0f32; 2];
                        let mut n = Vec3::ZERO;
                        for (vert, wgt) in [a, b, c].iter().zip(bary) {
                            uv[0] += vert.uv[0] * wgt;
                            uv[1] += vert.uv[1] * wgt;
                            n += vert.normal() * wgt;
                        }
                        let material = &scene.materials[mesh.material];
                        let tex = &scene.textures[material.base_color_texture.unwrap()];
                        let tx = (uv[0].rem_euclid(1.0) * tex.width as f32) as usize
                            % tex.width as usize;
                        let ty = (uv[1].rem_euclid(1.0) * tex.height as f32) as usize
                            % tex.height as usize;
                        let texel = &tex.rgba8[(ty * tex.width as usize + tx) * 4..][..3];
                        let light = if material.unlit {
                            1.0
                        } else {
                            0.35 + 0.65
                                * n.normalize()
                                    .dot(Vec3::new(0.3, 0.8, 0.5).normalize())
                                    .abs()
                        };
                        [0, 1, 2].map(|i| (f32::from(texel[i]) * light) as u8)
                    }
                };
                pixels.extend_from_slice(&color);
            }
        }
        let path = dir.join(format!("{}.png", view.name));
        image::save_buffer(&path, &pixels, w, h, image::ExtendedColorType::Rgb8).unwrap();
        println!("wrote {}", path.display());
    }
}
