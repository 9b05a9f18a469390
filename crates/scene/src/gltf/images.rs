//! Base colour images: read from a buffer view, a data URI or a file beside the glTF, and
//! decoded (PNG or JPEG) to sRGB RGBA8 under a memory limit, so a decompression bomb is an error
//! and not an allocation of gigabytes.

use super::data::{Data, UriError};
use super::GltfError;
use crate::{SceneLimits, Texture};
use ::gltf::json;
use std::path::Path;

/// Largest image side the decoder accepts before [`crate::fit_to_limits`] downscales it.
const MAX_DECODE_SIDE: u32 = 32768;

/// Reads and decodes image `index` of the document.
pub(super) fn load_image(
    root: &json::Root,
    data: &mut Data<'_>,
    file: &Path,
    index: usize,
    limits: &SceneLimits,
) -> Result<Texture, GltfError> {
    let error = |reason: String| GltfError::Image {
        file: file.to_path_buf(),
        image: index,
        reason,
    };
    let image = root
        .images
        .get(index)
        .ok_or_else(|| error("does not exist".into()))?;
    let bytes: Vec<u8> = match (&image.uri, image.buffer_view) {
        (Some(uri), _) => data
            .read_uri(uri)
            .map_err(|e: UriError| e.into_gltf(file, uri, error))?,
        (None, Some(view)) => data.view(view.value())?.0.to_vec(),
        (None, None) => return Err(error("has neither a uri nor a bufferView".into())),
    };
    let format = image::guess_format(&bytes)
        .map_err(|_| error("is neither PNG nor JPEG (unrecognised data)".into()))?;
    if !matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg) {
        return Err(error(format!(
            "is {format:?}; glTF base colour images must be PNG or JPEG"
        )));
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
    let mut decode_limits = image::Limits::default();
    decode_limits.max_image_width = Some(MAX_DECODE_SIDE);
    decode_limits.max_image_height = Some(MAX_DECODE_SIDE);
    decode_limits.max_alloc = Some(limits.max_total_bytes.min(u64::from(u32::MAX)));
    reader.limits(decode_limits);
    let decoded = reader
        .decode()
        .map_err(|e| error(format!("cannot be decoded: {e}")))?;
    let rgba = decoded.to_rgba8();
    let name = image
        .name
        .clone()
        .or_else(|| {
            image
                .uri
                .as_ref()
                .filter(|u| !u.starts_with("data:"))
                .cloned()
        })
        .unwrap_or_else(|| format!("image {index}"));
    Ok(Texture {
        name,
        width: rgba.width(),
        height: rgba.height(),
        rgba8: rgba.into_raw(),
    })
}
