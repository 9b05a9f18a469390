//! `glossy export`: the scene exactly as `glossy render` would draw it, for other renderers
//! (the Mitsuba 3 validation in `validation/`). Format: `docs/export-format.md`.
//!
//! The folder holds `scene.json` (camera, image size, floor plane and material, background,
//! shading, the render options, and the list of meshes and materials), one binary PLY per mesh
//! (positions, normals, UVs, triangles, and vertex colours where a mesh has any) under
//! `meshes/`, and every texture as an sRGB PNG under `textures/`. What the renderer computes
//! per pixel is baked where a plain mesh format can hold it: the base colour's
//! `KHR_texture_transform` into the UVs, `COLOR_0` into the PLY; emission, alpha mode and
//! samplers are material entries (see `docs/export-format.md` for what is not exported). It is written into a temporary sibling folder and renamed into place at the
//! end, so a failure never leaves a partial export.

use crate::args::ExportArgs;
use crate::scene_args;
use anyhow::{bail, Context, Result};
use glossy_reflect::{Attenuation, PlaneOrientation};
use glossy_renderer::{Mode, RenderOptions, BACKGROUND};
use glossy_scene::{
    AlphaMode, Filter, Material, Mesh, NamedView, Sampler, Scene, Texture, UvTransform, Vertex,
    Wrap,
};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the layout in `docs/export-format.md`; bumped on any incompatible change.
pub const FORMAT_VERSION: u32 = 1;

/// Runs `glossy export`.
pub fn run(args: &ExportArgs) -> Result<()> {
    let options = scene_args::options(&args.scene);
    options.validate()?;
    let scene = scene_args::load_scene(&args.scene)?;
    scene.validate().context("the scene is not valid")?;
    let view = scene_args::view(&args.scene, &scene)?;
    let options = scene_args::with_floor_pbr(options, &args.scene, &scene);
    options.validate()?;
    let out = &args.out_dir;
    if out.exists() && !args.overwrite {
        bail!(
            "`{}` already exists; pass --overwrite to replace it",
            out.display()
        );
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        bail!(
            "cannot write `{}`: folder `{}` does not exist",
            out.display(),
            parent.display()
        );
    }
    let name = out
        .file_name()
        .with_context(|| format!("`{}` is not a folder name", out.display()))?
        .to_string_lossy()
        .into_owned();
    let temp = TempDir(parent.join(format!(".{name}.{}.partial", std::process::id())));
    let _ = std::fs::remove_dir_all(&temp.0);
    std::fs::create_dir(&temp.0).with_context(|| format!("cannot write `{}`", out.display()))?;
    write_export(
        &temp.0,
        &scene,
        &view,
        args.size,
        &options,
        &args.scene.scene,
    )?;
    write_environment(&temp.0, &args.scene)?;

    // Swap into place: the old export (with --overwrite) is moved aside first, removed last.
    let old = parent.join(format!(".{name}.{}.old", std::process::id()));
    let had_old = out.exists();
    if had_old {
        std::fs::rename(out, &old)
            .with_context(|| format!("cannot replace `{}`", out.display()))?;
    }
    if let Err(e) = std::fs::rename(&temp.0, out) {
        if had_old {
            let _ = std::fs::rename(&old, out);
        }
        return Err(e).with_context(|| format!("cannot write `{}`", out.display()));
    }
    if had_old {
        let _ = std::fs::remove_dir_all(&old);
    }
    eprintln!(
        "exported {} meshes, {} textures, {} triangles, view `{}` at {}x{} to {}",
        exported_meshes(&scene).len(),
        scene.textures.len(),
        scene.triangle_count(),
        view.name,
        args.size[0],
        args.size[1],
        out.display()
    );
    Ok(())
}

/// Removes the folder on drop unless it was renamed away.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        if self.0.exists() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A file name fragment from a mesh/texture name: ASCII letters, digits, `-` and `_` only.
fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}

fn mode_name(mode: Mode) -> &'static str {
    mode.name()
}

fn options_json(o: &RenderOptions) -> serde_json::Value {
    let (attenuation, planes, orientation) = match o.paper.attenuation {
        Attenuation::Off => ("off", 0, None),
        Attenuation::Analytic => ("analytic", 0, None),
        Attenuation::Planes { count, orientation } => (
            "planes",
            count,
            Some(match orientation {
                PlaneOrientation::Tilted => "tilted",
                PlaneOrientation::Parallel => "parallel",
            }),
        ),
    };
    json!({
        "mode": mode_name(o.mode),
        "model": o.model.name(),
        "roughness": o.ggx.alpha,
        "metallic": o.ggx.metallic,
        "attenuation": attenuation,
        "planes": planes,
        "orientation": orientation,
        "alpha_deg": o.paper.alpha_deg,
        "ior": o.paper.ior,
        "fade_rate": o.paper.fade_rate,
        "fresnel": o.paper.fresnel,
        "blur": o.paper.blur,
        "reflection_scale": o.paper.resolution.scale_or(glossy_reflect::PAPER_REFLECTION_SCALE),
        "floor_texture": o.floor_texture,
        "shading": if o.lit { "lit" } else { "unlit" },
    })
}

/// Writes the whole export into `dir` (which exists and is empty).
pub fn write_export(
    dir: &Path,
    scene: &Scene,
    view: &NamedView,
    size: [u32; 2],
    options: &RenderOptions,
    source: &str,
) -> Result<()> {
    std::fs::create_dir(dir.join("meshes"))?;
    std::fs::create_dir(dir.join("textures"))?;
    let mut texture_files = Vec::new();
    for (i, t) in scene.textures.iter().enumerate() {
        let file = format!("textures/{i:03}-{}.png", slug(&t.name));
        write_texture(&dir.join(&file), t)
            .with_context(|| format!("writing texture `{}`", t.name))?;
        texture_files.push(file);
    }
    let exported = exported_meshes(scene);
    let floor_mesh = scene
        .reflector()
        .and_then(|r| exported.iter().position(|&m| m == r.mesh));
    let mut meshes = Vec::new();
    for (i, m) in exported.iter().map(|&m| &scene.meshes[m]).enumerate() {
        let file = format!("meshes/{i:03}-{}.ply", slug(&m.name));
        let uv = scene
            .materials
            .get(m.material)
            .map_or(UvTransform::IDENTITY, |material| material.base_color_uv);
        write_ply(&dir.join(&file), m, &uv)
            .with_context(|| format!("writing mesh `{}`", m.name))?;
        meshes.push(json!({
            "name": m.name,
            "file": file,
            "material": m.material,
            "vertices": m.vertices.len(),
            "triangles": m.triangle_count(),
            "is_floor": Some(i) == floor_mesh,
            "vertex_colors": has_vertex_colors(m),
        }));
    }
    let materials: Vec<_> = scene
        .materials
        .iter()
        .map(|m| {
            let (alpha_mode, alpha_cutoff) = match m.alpha_mode {
                AlphaMode::Opaque => ("opaque", None),
                AlphaMode::Mask { cutoff } => ("mask", Some(cutoff)),
                AlphaMode::Blend => ("blend", None),
            };
            json!({
                "name": m.name,
                "base_color_factor": m.base_color_factor,
                "texture": m.base_color_texture.and_then(|t| texture_files.get(t)),
                "unlit": m.unlit,
                "sampler": sampler_json(&m.base_color_sampler),
                "emissive_factor": m.emissive_factor,
                "emissive_texture": m.emissive_texture.and_then(|t| texture_files.get(t)),
                "emissive_sampler": sampler_json(&m.emissive_sampler),
                "emissive_uv_transform": emissive_uv_relative(m).map(|t| t.rows),
                "alpha_mode": alpha_mode,
                "alpha_cutoff": alpha_cutoff,
                "metallic_roughness": m.metallic_roughness.map(|p| json!({
                    "perceptual_roughness": p.perceptual_roughness,
                    "metallic": p.metallic,
                })),
            })
        })
        .collect();
    let floor = scene.reflector().map(|r| {
        json!({
            "mesh": floor_mesh,
            "plane": { "normal": r.plane.normal.to_array(), "offset": r.plane.offset },
            "eye_height_m": r.plane.height_of(view.eye),
            "material": {
                "model": "smooth or rough dielectric coating over a perfect absorber",
                "ior": options.paper.ior,
                "alpha_deg": options.paper.alpha_deg,
                "fade_rate": options.paper.fade_rate,
                "fresnel": options.paper.fresnel,
            },
            "texture_shown": options.floor_texture,
            "pbr": scene.floor_pbr().map(|p| json!({
                "perceptual_roughness": p.perceptual_roughness,
                "metallic": p.metallic,
                "base_color": p.base_color,
                "metallic_roughness_texture": floor_texture_json(scene, &texture_files),
                "normal_texture": floor_normal_json(scene, &texture_files),
            })),
        })
    });
    let aspect = size[0] as f32 / size[1].max(1) as f32;
    let doc = json!({
        "format": "glossy-export",
        "version": FORMAT_VERSION,
        "scene": { "name": scene.name, "source": source, "content_hash": format!("{:016x}", scene.content_hash()),
                   "triangles": scene.triangle_count() },
        "units": "metres, right-handed, +y up, counter-clockwise front faces",
        "camera": {
            "view": view.name,
            "eye": view.eye.to_array(),
            "target": view.target.to_array(),
            "up": [0.0, 1.0, 0.0],
            "fov_y_deg": view.fov_y_deg,
            "projection": if view.ortho_half_height_m.is_some() { "orthographic" } else { "perspective" },
            "ortho_half_height_m": view.ortho_half_height_m,
            "width": size[0],
            "height": size[1],
            "aspect": aspect,
            "near_m": glossy_renderer::NEAR_M,
            "far_m": glossy_renderer::FAR_M,
        },
        "background_linear_rgb": [BACKGROUND.r, BACKGROUND.g, BACKGROUND.b],
        "floor": floor,
        "render": options_json(options),
        "materials": materials,
        "meshes": meshes,
    });
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    std::fs::write(dir.join("scene.json"), text)?;
    Ok(())
}

/// Indices of the meshes that are exported: those with triangles. A glTF material whose
/// triangles all became the reflector keeps a mesh with vertices and no faces (see
/// glossy_scene::floor), which draws nothing, and a PLY without faces makes Mitsuba refuse
/// the whole scene.
fn exported_meshes(scene: &Scene) -> Vec<usize> {
    (0..scene.meshes.len())
        .filter(|&m| scene.meshes[m].triangle_count() > 0)
        .collect()
}

/// A texture as an sRGB RGBA8 PNG, bytes unchanged.
fn write_texture(path: &Path, t: &Texture) -> Result<()> {
    let img = image::RgbaImage::from_raw(t.width, t.height, t.rgba8.clone())
        .context("pixel buffer does not match width x height x 4")?;
    img.save_with_format(path, image::ImageFormat::Png)?;
    Ok(())
}

/// Whether any vertex of `m` has a colour other than white (only then does its PLY carry
/// colours, so files of uncoloured scenes stay as they were).
fn has_vertex_colors(m: &Mesh) -> bool {
    m.vertices.iter().any(|v| v.color != Vertex::WHITE)
}

/// The sampler of a texture as `scene.json` spells it.
fn sampler_json(s: &Sampler) -> serde_json::Value {
    let wrap = |w: Wrap| match w {
        Wrap::Repeat => "repeat",
        Wrap::ClampToEdge => "clamp_to_edge",
        Wrap::MirroredRepeat => "mirrored_repeat",
    };
    let filter = |f: Filter| match f {
        Filter::Nearest => "nearest",
        Filter::Linear => "linear",
    };
    json!({
        "wrap_u": wrap(s.wrap_u),
        "wrap_v": wrap(s.wrap_v),
        "mag_filter": filter(s.mag_filter),
        "min_filter": filter(s.min_filter),
        "mipmap_filter": s.mipmap_filter.map(filter),
    })
}

/// The emissive texture's UV transform relative to the exported (already base-transformed)
/// UVs: `emissive_uv * base_color_uv^-1`; `None` when it is the identity or the base
/// transform cannot be inverted (a zero scale).
/// The floor's metallic-roughness texture as the reference needs it: its file, and its UV
/// transform relative to the PLY's UVs (which carry the base colour's); `null` without one, or
/// where its UVs are not affine in the plane (glossy then uses the factors too).
fn floor_texture_json(scene: &Scene, texture_files: &[String]) -> serde_json::Value {
    let Ok(Some(map)) = scene.floor_texture_map(0) else {
        return serde_json::Value::Null;
    };
    let Some(mapped) = map.metallic_roughness else {
        return serde_json::Value::Null;
    };
    let Some(material) = scene
        .reflector_mesh()
        .and_then(|m| scene.materials.get(m.material))
    else {
        return serde_json::Value::Null;
    };
    let binding = material.metallic_roughness.and_then(|p| p.texture);
    let relative = binding.and_then(|b| uv_relative(material.base_color_uv, b.uv));
    json!({
        "file": texture_files.get(mapped.texture),
        "uv_transform": relative.map(|t| t.rows),
        "roughness_range": map.roughness_range,
        "metallic_range": map.metallic_range,
    })
}

/// The floor's normal map as the reference needs it: its file, `scale`, and its UV transform
/// relative to the PLY's UVs; `null` without one, or where glossy does not use it.
fn floor_normal_json(scene: &Scene, texture_files: &[String]) -> serde_json::Value {
    let Ok(Some(map)) = scene.floor_texture_map(0) else {
        return serde_json::Value::Null;
    };
    let (Some((mapped, scale)), Some(material)) = (
        map.normal,
        scene
            .reflector_mesh()
            .and_then(|m| scene.materials.get(m.material)),
    ) else {
        return serde_json::Value::Null;
    };
    let relative = material
        .normal_texture
        .and_then(|n| uv_relative(material.base_color_uv, n.binding.uv));
    json!({
        "file": texture_files.get(mapped.texture),
        "scale": scale,
        "uv_transform": relative.map(|t| t.rows),
    })
}

fn emissive_uv_relative(m: &Material) -> Option<UvTransform> {
    let relative = uv_relative(m.base_color_uv, m.emissive_uv)?;
    let identity = relative
        .rows
        .iter()
        .flatten()
        .zip(UvTransform::IDENTITY.rows.iter().flatten())
        .all(|(x, y)| (x - y).abs() < 1e-6);
    (!identity).then_some(relative)
}

/// `other` after the inverse of `base`: the map from UVs that carry `base` to `other`'s
/// coordinates; `None` where `base` is singular.
fn uv_relative(base: UvTransform, other: UvTransform) -> Option<UvTransform> {
    let [[a, b, c], [d, e, f]] = base.rows;
    let det = a * e - b * d;
    if det.abs() < 1e-12 {
        return None;
    }
    // Inverse of the affine map [a b c; d e f].
    let inv = [
        [e / det, -b / det, (b * f - c * e) / det],
        [-d / det, a / det, (c * d - a * f) / det],
    ];
    let [[p, q, r], [s, t, u]] = other.rows;
    Some(UvTransform {
        rows: [
            [
                p * inv[0][0] + q * inv[1][0],
                p * inv[0][1] + q * inv[1][1],
                p * inv[0][2] + q * inv[1][2] + r,
            ],
            [
                s * inv[0][0] + t * inv[1][0],
                s * inv[0][1] + t * inv[1][1],
                s * inv[0][2] + t * inv[1][2] + u,
            ],
        ],
    })
}

/// A mesh as binary little-endian PLY: `x y z nx ny nz u v` floats per vertex (with `uv`, the
/// material's base colour `KHR_texture_transform`, applied to the UVs), then, where the mesh
/// has vertex colours, `r g b a` floats (linear, in [0, 1]); `uchar int` index lists of 3 per
/// face.
pub fn write_ply(path: &Path, m: &Mesh, uv: &UvTransform) -> Result<()> {
    let colors = has_vertex_colors(m);
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment glossy export: {}\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float u\nproperty float v\n{}\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.name.replace(['\n', '\r'], " "),
        m.vertices.len(),
        if colors {
            "property float r\nproperty float g\nproperty float b\nproperty float a\n"
        } else {
            ""
        },
        m.triangle_count()
    );
    let mut bytes = Vec::with_capacity(header.len() + m.vertices.len() * 48 + m.indices.len() * 5);
    bytes.extend_from_slice(header.as_bytes());
    for v in &m.vertices {
        let uv = uv.apply(v.uv);
        for x in v.position.iter().chain(&v.normal).chain(&uv) {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        if colors {
            for x in v.color_linear() {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    for tri in m.indices.chunks_exact(3) {
        bytes.push(3);
        for &i in tri {
            let i = i32::try_from(i).context("vertex index above 2^31")?;
            bytes.extend_from_slice(&i.to_le_bytes());
        }
    }
    let mut f = std::fs::File::create(path)?;
    f.write_all(&bytes)?;
    Ok(())
}

/// The scene's environment for the path tracer (docs/export-format.md): `environment.json`
/// says what it is, a constant radiance or an equirectangular map, which is written beside it
/// (`environment.hdr`: the file's texels, or the built-in studio's), with the intensity and the
/// rotation. Nothing is written for `none`: the background colour is then the environment.
fn write_environment(dir: &Path, args: &crate::args::SceneArgs) -> Result<()> {
    use glossy_renderer::environment::{self, EnvironmentSource};
    let source = scene_args::environment_source(args);
    let doc = match &source {
        EnvironmentSource::None => return Ok(()),
        EnvironmentSource::Color(rgb) => serde_json::json!({
            "type": "constant",
            "radiance_linear_rgb": rgb.map(|c| c * args.environment_intensity),
        }),
        EnvironmentSource::Studio | EnvironmentSource::File(_) => {
            let texels = environment::load(&source)?.context("an environment map has texels")?;
            write_hdr(&dir.join("environment.hdr"), &texels)?;
            serde_json::json!({
                "type": "envmap",
                "file": "environment.hdr",
                "source": source.to_string(),
                "intensity": args.environment_intensity,
                "rotation_deg": args.environment_rotation_deg,
                "mapping": "u = atan2(x, -z) / 2pi, v = acos(y) / pi (Mitsuba envmap), +Y up",
            })
        }
    };
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    std::fs::write(dir.join("environment.json"), text)?;
    Ok(())
}

/// Linear texels as a Radiance RGBE file.
fn write_hdr(path: &Path, texels: &glossy_renderer::environment::EquirectTexels) -> Result<()> {
    let pixels: Vec<image::Rgb<f32>> = texels
        .rgba_linear
        .chunks_exact(4)
        .map(|t| image::Rgb([t[0], t[1], t[2]]))
        .collect();
    let file = std::fs::File::create(path)
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(file))
        .encode(&pixels, texels.width_px as usize, texels.height_px as usize)
        .with_context(|| format!("cannot write `{}`", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn ply_has_header_and_exact_binary_payload() {
        let mut m = Mesh::new("tri \"a\"", 0);
        let a = m.push_vertex(Vec3::ZERO, Vec3::Y, [0.0, 0.0]);
        let b = m.push_vertex(Vec3::X, Vec3::Y, [1.0, 0.0]);
        let c = m.push_vertex(Vec3::Z, Vec3::Y, [0.0, 1.0]);
        m.push_triangle(a, b, c);
        let dir = std::env::temp_dir().join(format!("glossy-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.ply");
        write_ply(&p, &m, &UvTransform::IDENTITY).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let end = text.find("end_header\n").unwrap() + "end_header\n".len();
        assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
        assert!(text[..end].contains("element vertex 3\n"));
        assert!(text[..end].contains("element face 1\n"));
        assert_eq!(bytes.len() - end, 3 * 32 + 13);
        // Second vertex: position (1, 0, 0), normal (0, 1, 0), uv (1, 0).
        let f =
            |k: usize| f32::from_le_bytes(bytes[end + 4 * k..end + 4 * k + 4].try_into().unwrap());
        assert_eq!((f(8), f(9), f(10), f(12), f(14)), (1.0, 0.0, 0.0, 1.0, 1.0));
        let face = &bytes[end + 96..];
        assert_eq!(face[0], 3);
        assert_eq!(i32::from_le_bytes(face[9..13].try_into().unwrap()), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A cube (material 0) on a floor quad of its own material 1: glossy_scene::floor moves
    /// every triangle of the quad into the reflector, leaving material 1's mesh with vertices
    /// and no faces.
    fn cube_on_its_own_floor() -> Scene {
        let mut floor = Mesh::new("floor quad", 1);
        for (x, z) in [(-2.0, 2.0), (2.0, 2.0), (2.0, -2.0), (-2.0, -2.0)] {
            floor.push_vertex(Vec3::new(x, 0.0, z), Vec3::Y, [0.0; 2]);
        }
        floor.push_triangle(0, 1, 2);
        floor.push_triangle(0, 2, 3);
        let mut scene = Scene {
            name: "cube".into(),
            meshes: vec![
                glossy_scene::primitives::cuboid(Vec3::ZERO, Vec3::ONE, 0),
                floor,
            ],
            materials: vec![Material::default(), Material::default()],
            ..Scene::default()
        };
        glossy_scene::floor::prepare(&mut scene, &Default::default());
        assert_eq!(scene.meshes[1].triangle_count(), 0, "the test's premise");
        assert!(!scene.meshes[1].vertices.is_empty(), "the test's premise");
        scene
    }

    fn export_of(scene: &Scene, name: &str) -> (PathBuf, serde_json::Value) {
        let dir = std::env::temp_dir().join(format!("glossy-export-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let view = scene.views.first().cloned().unwrap_or(NamedView {
            name: "v".into(),
            eye: Vec3::new(0.0, 2.0, 6.0),
            target: Vec3::ZERO,
            fov_y_deg: 50.0,
            ortho_half_height_m: None,
        });
        write_export(
            &dir,
            scene,
            &view,
            [32, 24],
            &RenderOptions::default(),
            "test",
        )
        .unwrap();
        let doc = serde_json::from_str(&std::fs::read_to_string(dir.join("scene.json")).unwrap())
            .unwrap();
        (dir, doc)
    }

    /// Faces declared in a PLY's header.
    fn ply_faces(path: &Path) -> usize {
        let bytes = std::fs::read(path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let line = text
            .lines()
            .find(|l| l.starts_with("element face "))
            .unwrap();
        line["element face ".len()..].parse().unwrap()
    }

    #[test]
    fn meshes_left_without_triangles_are_not_exported() {
        let scene = cube_on_its_own_floor();
        let (dir, doc) = export_of(&scene, "emptied");
        let meshes = doc["meshes"].as_array().unwrap();
        // The cube and the reflector; not the emptied quad.
        assert_eq!(meshes.len(), scene.meshes.len() - 1, "{meshes:?}");
        for (i, m) in meshes.iter().enumerate() {
            assert!(m["triangles"].as_u64().unwrap() > 0, "{m}");
            assert!(ply_faces(&dir.join(m["file"].as_str().unwrap())) > 0, "{m}");
            assert!(m["file"]
                .as_str()
                .unwrap()
                .starts_with(&format!("meshes/{i:03}-")));
        }
        // The floor's index follows the renumbering.
        let floor = doc["floor"]["mesh"].as_u64().unwrap() as usize;
        assert_eq!(meshes[floor]["is_floor"], true);
        assert_eq!(meshes.iter().filter(|m| m["is_floor"] == true).count(), 1);
        let reflector = &scene.meshes[scene.reflectors[0].mesh];
        assert_eq!(meshes[floor]["name"], reflector.name.as_str());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn slugs_are_safe_file_names() {
        assert_eq!(slug("nave/floor 1"), "nave_floor_1");
        assert_eq!(slug(""), "unnamed");
        assert_eq!(slug("../x"), "___x");
    }
}
