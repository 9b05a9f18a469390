//! Textures as plain RGBA8 pixel data, and the mip chain the renderer uploads.
//!
//! Pixels are stored sRGB-encoded (as image files and GPU `*Srgb` formats expect), but averaging
//! sRGB values directly darkens every mip level (a black/white checker would turn into sRGB 128,
//! which is 22% grey instead of 50%). So the mip filter decodes to linear light, averages, and
//! re-encodes.

/// A 2D texture: RGBA8, sRGB-encoded colour, linear alpha.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Human-readable name, for debugging and error messages.
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA8, sRGB-encoded, row-major, no padding
    pub rgba8: Vec<u8>,
}

/// One level of a mip chain.
#[derive(Clone, Debug, PartialEq)]
pub struct MipLevel {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGBA8, sRGB-encoded, row-major, no padding (same layout as [`Texture::rgba8`]).
    pub rgba8: Vec<u8>,
}

impl Texture {
    /// Number of bytes the pixel buffer must hold: `width * height * 4`.
    pub fn expected_byte_len(&self) -> usize {
        self.width as usize * self.height as usize * 4
    }

    /// Number of levels in the full mip chain: `floor(log2(max(width, height))) + 1`.
    pub fn mip_level_count(&self) -> u32 {
        let largest = self.width.max(self.height).max(1);
        32 - largest.leading_zeros()
    }

    /// full mip chain down to 1x1, level 0 first, each (width, height, rgba8); box filter done in
    /// linear light (decode sRGB, average, re-encode) so mips do not darken.
    ///
    /// Each level halves both dimensions (rounding down, never below 1). Every destination pixel
    /// averages the 2x2 source block under it; where a dimension is odd or already 1 the block is
    /// clamped to the edge, so the last row or column of an odd-sized level is dropped, which is
    /// what GPUs do for their own mip generation too. Alpha is averaged linearly.
    ///
    /// A texture whose pixel buffer has the wrong size (see [`crate::Scene::validate`]) yields
    /// just level 0 as it is, rather than panicking.
    pub fn mip_chain(&self) -> Vec<MipLevel> {
        self.chain(Encoding::Srgb)
    }

    /// [`Texture::mip_chain`] for data that is not colour (a metallic-roughness or normal
    /// texture, whose bytes are linear values): every channel is averaged as it is stored.
    pub fn linear_mip_chain(&self) -> Vec<MipLevel> {
        self.chain(Encoding::Linear)
    }

    fn chain(&self, encoding: Encoding) -> Vec<MipLevel> {
        let mut levels = vec![MipLevel {
            width: self.width,
            height: self.height,
            rgba8: self.rgba8.clone(),
        }];
        if self.width == 0 || self.height == 0 || self.rgba8.len() != self.expected_byte_len() {
            return levels;
        }
        let decode = match encoding {
            Encoding::Srgb => srgb_decode_table(),
            Encoding::Linear => std::array::from_fn(|v| v as f32 / 255.0),
        };
        while let Some(previous) = levels.last() {
            if previous.width == 1 && previous.height == 1 {
                break;
            }
            let next = downsample(previous, &decode, encoding);
            levels.push(next);
        }
        levels
    }
}

/// How a texture's colour bytes encode their values.
#[derive(Clone, Copy)]
enum Encoding {
    Srgb,
    Linear,
}

/// Halves a level with a 2x2 box filter in linear light.
fn downsample(source: &MipLevel, decode: &[f32; 256], encoding: Encoding) -> MipLevel {
    let (sw, sh) = (source.width as usize, source.height as usize);
    let (dw, dh) = ((sw / 2).max(1), (sh / 2).max(1));
    let mut rgba8 = Vec::with_capacity(dw * dh * 4);
    for y in 0..dh {
        let rows = [(2 * y).min(sh - 1), (2 * y + 1).min(sh - 1)];
        for x in 0..dw {
            let cols = [(2 * x).min(sw - 1), (2 * x + 1).min(sw - 1)];
            let mut linear = [0.0f32; 4];
            for &row in &rows {
                for &col in &cols {
                    let texel = &source.rgba8[(row * sw + col) * 4..][..4];
                    for channel in 0..3 {
                        linear[channel] += decode[texel[channel] as usize];
                    }
                    linear[3] += f32::from(texel[3]) / 255.0;
                }
            }
            for &sum in &linear[..3] {
                rgba8.push(match encoding {
                    Encoding::Srgb => linear_to_srgb8(sum * 0.25),
                    Encoding::Linear => unit_to_u8(sum * 0.25),
                });
            }
            rgba8.push(unit_to_u8(linear[3] * 0.25));
        }
    }
    MipLevel {
        width: dw as u32,
        height: dh as u32,
        rgba8,
    }
}

/// Lookup table from an sRGB byte to linear light in [0, 1]; decoding is the hot path of the mip
/// filter, so it is done once per chain instead of once per texel.
fn srgb_decode_table() -> [f32; 256] {
    let mut table = [0.0f32; 256];
    for (value, entry) in table.iter_mut().enumerate() {
        *entry = srgb_to_linear(value as f32 / 255.0);
    }
    table
}

/// Decodes one sRGB-encoded value in [0, 1] to linear light (IEC 61966-2-1 transfer function).
pub fn srgb_to_linear(encoded: f32) -> f32 {
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

/// Encodes one linear-light value in [0, 1] to sRGB (IEC 61966-2-1 transfer function).
pub fn linear_to_srgb(linear: f32) -> f32 {
    let linear = linear.clamp(0.0, 1.0);
    if linear <= 0.003_130_8 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

/// Encodes linear light in [0, 1] to an sRGB byte, rounding to nearest.
pub fn linear_to_srgb8(linear: f32) -> u8 {
    unit_to_u8(linear_to_srgb(linear))
}

/// Maps [0, 1] to a byte, rounding to nearest and clamping out-of-range values.
fn unit_to_u8(value: f32) -> u8 {
    (value.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// A 1x1 texture of one sRGB-encoded RGBA8 colour, for untextured materials and tests.
pub fn solid_color_texture(name: impl Into<String>, rgba8: [u8; 4]) -> Texture {
    Texture {
        name: name.into(),
        width: 1,
        height: 1,
        rgba8: rgba8.to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(size: u32) -> Texture {
        let mut rgba8 = Vec::new();
        for y in 0..size {
            for x in 0..size {
                let v = if (x + y) % 2 == 0 { 0 } else { 255 };
                rgba8.extend_from_slice(&[v, v, v, 255]);
            }
        }
        Texture {
            name: "checker".into(),
            width: size,
            height: size,
            rgba8,
        }
    }

    #[test]
    fn chain_of_256_has_9_levels_halving_to_1x1() {
        let chain = checker(256).mip_chain();
        assert_eq!(chain.len(), 9);
        assert_eq!(checker(256).mip_level_count(), 9);
        for (level, mip) in chain.iter().enumerate() {
            let expected = 256 >> level;
            assert_eq!(
                (mip.width, mip.height),
                (expected, expected),
                "level {level}"
            );
            assert_eq!(mip.rgba8.len(), (expected * expected * 4) as usize);
        }
    }

    #[test]
    fn non_square_chain_clamps_at_one() {
        let texture = Texture {
            name: "wide".into(),
            width: 8,
            height: 2,
            rgba8: vec![200; 8 * 2 * 4],
        };
        let sizes: Vec<_> = texture
            .mip_chain()
            .iter()
            .map(|m| (m.width, m.height))
            .collect();
        assert_eq!(sizes, vec![(8, 2), (4, 1), (2, 1), (1, 1)]);
        assert_eq!(texture.mip_level_count(), 4);
        // A uniform texture stays uniform through the linear-light round trip.
        assert!(texture
            .mip_chain()
            .iter()
            .all(|m| m.rgba8.iter().all(|&b| b == 200)));
    }

    #[test]
    fn black_white_checker_averages_in_linear_light() {
        let chain = checker(2).mip_chain();
        assert_eq!(chain.len(), 2);
        let texel = &chain[1].rgba8;
        // Half the light of white is sRGB 0.735 = 187.5, not the naive 128.
        for &channel in &texel[..3] {
            assert!((187..=188).contains(&channel), "got {channel}");
        }
        assert_eq!(texel[3], 255);
    }

    #[test]
    fn srgb_round_trips_every_byte() {
        for value in 0..=255u8 {
            let linear = srgb_to_linear(f32::from(value) / 255.0);
            assert_eq!(linear_to_srgb8(linear), value);
        }
    }

    #[test]
    fn wrong_sized_buffer_gives_only_level_zero() {
        let texture = Texture {
            name: "broken".into(),
            width: 4,
            height: 4,
            rgba8: vec![0; 3],
        };
        assert_eq!(texture.mip_chain().len(), 1);
    }

    #[test]
    fn solid_color_is_one_texel() {
        let texture = solid_color_texture("red", [255, 0, 0, 255]);
        assert_eq!((texture.width, texture.height), (1, 1));
        assert_eq!(texture.rgba8, vec![255, 0, 0, 255]);
        assert_eq!(texture.mip_chain().len(), 1);
    }
}
