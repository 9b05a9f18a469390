//! Golden images of the three modes (the paper model for glossy) and of the GGX model,
//! compared with FLIP against references committed under `tests/golden/`. On failure the
//! actual image and the FLIP map go to `target/golden-failures/`. Re-bless only deliberately,
//! one test at a time: `UPDATE_GOLDEN=1 cargo test --test golden NAME`.

mod common;

use common::*;
use glossy_renderer::{Mode, RenderOptions};

fn check(name: &str, options: &RenderOptions, threshold: f32) {
    let scene = cathedral();
    let view = scene.view("paper").unwrap();
    let (actual, _) = render(scene, view, SIZE, options);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    check_golden(name, &path, &actual, threshold);
}

// Thresholds: lavapipe renders these bit-exactly run to run (see rendering_is_deterministic);
// a different rasteriser (llvmpipe GL, a real GPU) differs in texture filtering and edge
// rules by about 0.01-0.02 mean FLIP. The mirror is the sharpest image and so the most
// sensitive to such differences. The references are lavapipe's with the scene samplers'
// anisotropy at 1 (llvmpipe hangs some frames with more, issue 25): paper-none, the one with
// the textured floor at grazing angles, was 0.042 from its 8x render and was re-blessed; a
// driver filtering at 8x may differ from it by about that much.

#[test]
fn golden_none() {
    let options = RenderOptions {
        mode: Mode::None,
        ..RenderOptions::default()
    };
    check("paper-none", &options, 0.03);
}

#[test]
fn golden_mirror() {
    let options = RenderOptions {
        mode: Mode::Mirror,
        floor_texture: false,
        ..RenderOptions::default()
    };
    check("paper-mirror", &options, 0.04);
}

#[test]
fn golden_glossy() {
    let options = RenderOptions {
        mode: Mode::Glossy,
        floor_texture: false,
        ..RenderOptions::default()
    };
    check("paper-glossy", &options, 0.03);
}

/// The GGX model (docs/ggx.md) at a near-smooth and a rough floor: the two resolutions
/// (half and quarter) and both ends of the footprint. Same determinism as above; the
/// filter's trilinear fetches make a different rasteriser differ a little more than the
/// paper's 4x4 blur, as much as the mirror does.
fn ggx(roughness: f32) -> RenderOptions {
    RenderOptions {
        mode: Mode::Glossy,
        floor_texture: false,
        ..RenderOptions::default()
    }
    .with_model(glossy_reflect::ReflectionModel::Ggx(
        glossy_reflect::GgxMaterial::with_alpha(roughness),
    ))
}

#[test]
fn golden_ggx_smooth() {
    check("paper-ggx-0.02", &ggx(0.02), 0.04);
}

#[test]
fn golden_ggx_rough() {
    check("paper-ggx-0.2", &ggx(0.2), 0.04);
}
