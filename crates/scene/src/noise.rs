//! Deterministic integer-hash noise for procedural textures.
//!
//! No OS randomness and no floating-point hashing: every value derives from integer lattice
//! coordinates through a fixed integer hash, so generated scenes are bit-identical between runs.
//! All noise tiles with a given integer period so textures repeat seamlessly.

/// A well-mixed 32-bit hash of three integers (lowbias32-style finaliser over a combined key).
pub(crate) fn hash3(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

/// [`hash3`] mapped to [0, 1).
pub(crate) fn hash_unit(x: i32, y: i32, seed: u32) -> f32 {
    (hash3(x, y, seed) >> 8) as f32 / (1u32 << 24) as f32
}

/// Value noise in [0, 1] at (x, y) in lattice units, smoothly interpolated, tiling with
/// `period` lattice cells in both directions.
pub(crate) fn value_noise(x: f32, y: f32, period: i32, seed: u32) -> f32 {
    let period = period.max(1);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (ix, iy) = (x0 as i32, y0 as i32);
    let corner = |dx: i32, dy: i32| {
        hash_unit(
            (ix + dx).rem_euclid(period),
            (iy + dy).rem_euclid(period),
            seed,
        )
    };
    // Smoothstep weights remove the grid-aligned creases of plain bilinear interpolation.
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let top = corner(0, 0) + (corner(1, 0) - corner(0, 0)) * sx;
    let bottom = corner(0, 1) + (corner(1, 1) - corner(0, 1)) * sx;
    top + (bottom - top) * sy
}

/// Fractal sum of `octaves` value-noise layers over the unit square (u, v in [0, 1) tile),
/// starting with `base_period` cells per tile and doubling per octave; result in [0, 1].
pub(crate) fn fbm(u: f32, v: f32, base_period: i32, octaves: u32, seed: u32) -> f32 {
    let mut sum = 0.0;
    let mut amplitude = 1.0;
    let mut total = 0.0;
    let mut period = base_period.max(1);
    for octave in 0..octaves {
        let p = period as f32;
        sum += amplitude * value_noise(u * p, v * p, period, seed.wrapping_add(octave * 7919));
        total += amplitude;
        amplitude *= 0.5;
        period *= 2;
    }
    sum / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_deterministic_and_in_range() {
        for i in 0..200 {
            let (u, v) = (i as f32 * 0.0137, i as f32 * 0.0291);
            let a = fbm(u, v, 4, 5, 17);
            assert_eq!(a, fbm(u, v, 4, 5, 17));
            assert!((0.0..=1.0).contains(&a));
        }
    }

    #[test]
    fn noise_tiles_with_its_period() {
        for i in 0..50 {
            let (x, y) = (i as f32 * 0.37, i as f32 * 0.11);
            let a = value_noise(x, y, 8, 3);
            let b = value_noise(x + 8.0, y - 8.0, 8, 3);
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn seeds_differ() {
        assert_ne!(hash3(1, 2, 3), hash3(1, 2, 4));
        assert_ne!(hash3(1, 2, 3), hash3(2, 1, 3));
    }
}
