//! glossy in the browser: the reference renderer of glossy-renderer, the procedural cathedral
//! and the glTF importer of glossy-scene, built for `wasm32-unknown-unknown` by `scripts/web`
//! into a static folder (index.html, the wasm-bindgen JavaScript, the .wasm; nothing fetched
//! from elsewhere). docs/web.md is the user's guide.
//!
//! It renders with WebGPU where the browser has it and falls back to WebGL2 where it lacks it
//! (or where the URL asks for `backend=webgl2`). The fallback is the renderer's own: a device
//! without clip distances gets the oblique near plane for the mirrored pass, one without
//! 32-bit float blending and filtering the `Rgba16Float` reflection buffer, and one without
//! timestamp queries no pass timings (the page shows the frame's wall time either way).
//!
//! Each frame is drawn as `glossy render` draws it, into an off-screen `Rgba8UnormSrgb`
//! texture of the canvas's size, then copied onto the canvas with the renderer's blit, so the
//! page and the command line make the same picture and the test mode can read it back.
//!
//! The test mode (`?view=paper&mode=glossy&size=640x512&frames=3[&backend=webgl2]`, keys in
//! [`config`]) shows only the canvas at (0, 0), renders that many frames, then writes the last
//! as a PNG data URL into `<pre id="result">` and sets `document.title` to `glossy: done` (or
//! `glossy: error: ...`); `scripts/web-test` drives it in headless Chromium.
//!
//! The modules [`config`] and [`scene`] and [`png_data_url`] build and are tested on every
//! target; the page itself (the `app` module: device, canvas, frame loop, the JavaScript API)
//! only on wasm32.

pub mod config;
pub mod scene;

#[cfg(target_arch = "wasm32")]
mod app;

/// Errors of encoding the frame as an image.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode the frame as PNG: {0}")]
pub struct EncodeError(#[from] image::ImageError);

/// `image` as a `data:image/png;base64,...` URL, what the test mode publishes.
pub fn png_data_url(image: &image::RgbaImage) -> Result<String, EncodeError> {
    let mut png = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    Ok(format!("data:image/png;base64,{}", base64::encode(&png)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_data_url_decodes_to_the_same_pixels() {
        let mut image = image::RgbaImage::new(3, 2);
        image.put_pixel(1, 0, image::Rgba([10, 200, 30, 255]));
        image.put_pixel(2, 1, image::Rgba([255, 0, 128, 255]));
        let url = png_data_url(&image).unwrap();
        let payload = url.strip_prefix("data:image/png;base64,").unwrap();
        let png = base64::decode(payload).unwrap();
        let back = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
            .unwrap()
            .to_rgba8();
        assert_eq!(back, image);
    }
}
