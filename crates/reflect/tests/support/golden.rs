//! FLIP comparisons and golden images for the workspace's image tests: glossy-reflect's, the
//! renderer's and the CLI's include this one file by path (`#[path = ...] mod golden;`), so
//! they compare and bless the same way. Golden images are re-blessed only deliberately, with
//! `UPDATE_GOLDEN=1`.

use image::RgbaImage;

/// Mean FLIP error and the error map (0 identical, 1 maximally different).
pub fn flip_map(reference: &RgbaImage, test: &RgbaImage) -> (f32, nv_flip::FlipImageFloat) {
    let rgb = |im: &RgbaImage| {
        let data: Vec<u8> = im.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect();
        nv_flip::FlipImageRgb8::with_data(im.width(), im.height(), &data)
    };
    let map = nv_flip::flip(
        rgb(reference),
        rgb(test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mean = nv_flip::FlipPool::from_image(&map).mean();
    (mean, map)
}

/// Mean FLIP error between two images.
pub fn flip_mean(reference: &RgbaImage, test: &RgbaImage) -> f32 {
    flip_map(reference, test).0
}

/// Folder for the images a failing test leaves behind (ignored by git).
pub fn failure_dir() -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/golden-failures");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// Compares `actual` with the golden image at `path` by mean FLIP, panicking above `threshold`
/// with the actual image and the FLIP map left in [`failure_dir`]; with `UPDATE_GOLDEN=1` it
/// writes `actual` there instead. Returns the mean FLIP (0 when re-blessing).
pub fn check_golden(name: &str, path: &std::path::Path, actual: &RgbaImage, threshold: f32) -> f32 {
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        actual.save(path).expect("write golden image");
        eprintln!("re-blessed {}", path.display());
        return 0.0;
    }
    let reference = image::open(path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; create it deliberately with UPDATE_GOLDEN=1",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(
        reference.dimensions(),
        actual.dimensions(),
        "{name}: size changed"
    );
    let (mean, map) = flip_map(&reference, actual);
    if mean > threshold {
        let dir = failure_dir();
        actual.save(dir.join(format!("{name}-actual.png"))).ok();
        let colored = map.apply_color_lut(&nv_flip::magma_lut());
        image::RgbImage::from_raw(actual.width(), actual.height(), colored.to_vec())
            .map(|im| im.save(dir.join(format!("{name}-flip.png"))));
        panic!(
            "{name}: mean FLIP {mean:.4} above {threshold}; see {}",
            dir.display()
        );
    }
    mean
}
