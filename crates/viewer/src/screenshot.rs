//! Screenshots: PNGs written atomically (a temporary file beside the target, renamed once
//! complete), so a failure never leaves half an image behind.

use std::path::{Path, PathBuf};

/// Writes `image` to `path` as PNG via a temporary file in the same folder.
pub fn write_png(image: &image::RgbaImage, path: &Path) -> Result<(), String> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| "not a file name".to_string())?;
    let temp = dir.join(format!(
        ".{}.{}.partial",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = image
        .save_with_format(&temp, image::ImageFormat::Png)
        .map_err(|e| e.to_string())
        .and_then(|()| std::fs::rename(&temp, path).map_err(|e| e.to_string()));
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// A fresh name for an F12 screenshot in `dir`: `glossy-view-<unix seconds>-<n>.png`.
pub fn next_path(dir: &Path, counter: &mut u32) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    loop {
        *counter += 1;
        let path = dir.join(format!("glossy-view-{secs}-{counter}.png"));
        if !path.exists() {
            return path;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_atomically_and_fails_cleanly() {
        let dir = std::env::temp_dir().join(format!("glossy-viewer-shot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let image = image::RgbaImage::from_pixel(3, 2, image::Rgba([10, 20, 30, 255]));
        let mut n = 0;
        let path = next_path(&dir, &mut n);
        write_png(&image, &path).unwrap();
        let back = image::open(&path).unwrap().to_rgba8();
        assert_eq!(back, image);
        let bad = dir.join("missing-folder").join("x.png");
        assert!(write_png(&image, &bad).is_err());
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".partial"))
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
