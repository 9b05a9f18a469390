//! Procedural textures of the cathedral: stone blocks with mortar, veined marble, a polished
//! checkered marble floor and leaded glass.
//!
//! Everything is computed from integer-hash noise ([`crate::noise`]), so the pixels are the same
//! on every run. Colours are authored directly in sRGB (as an artist would pick them) and each
//! texture tiles seamlessly, because the scene repeats it every few metres.

use crate::noise::{fbm, hash_unit};
use crate::Texture;

/// An sRGB colour with components in [0, 1].
type Rgb = [f32; 3];

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t)
}

fn scale(c: Rgb, s: f32) -> Rgb {
    c.map(|x| x * s)
}

/// Fills a `size x size` texture by evaluating `color(u, v)` at texel centres (u, v in [0, 1)).
fn generate(name: &str, size: u32, color: impl Fn(f32, f32) -> Rgb) -> Texture {
    let mut rgba8 = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (
                (x as f32 + 0.5) / size as f32,
                (y as f32 + 0.5) / size as f32,
            );
            for channel in color(u, v) {
                rgba8.push((channel.clamp(0.0, 1.0) * 255.0).round() as u8);
            }
            rgba8.push(255);
        }
    }
    Texture {
        name: name.to_owned(),
        width: size,
        height: size,
        rgba8,
    }
}

/// Parameters of an ashlar (cut stone blocks in running bond) texture.
pub(crate) struct Ashlar {
    /// Block courses (rows) per texture tile.
    pub courses: u32,
    /// Blocks per course per texture tile.
    pub blocks_per_course: u32,
    /// Mortar joint half-width as a fraction of the tile.
    pub mortar: f32,
    /// Average stone colour.
    pub stone: Rgb,
    /// Mortar colour.
    pub mortar_color: Rgb,
    /// Relative brightness variation between blocks.
    pub block_variation: f32,
    /// Hash seed, so different stones do not share their pattern.
    pub seed: u32,
}

/// Cut stone blocks with mortar joints, per-block tint, grain and weathering stains.
pub(crate) fn ashlar(name: &str, size: u32, p: &Ashlar) -> Texture {
    let courses = p.courses.max(1) as f32;
    let blocks = p.blocks_per_course.max(1) as f32;
    generate(name, size, |u, v| {
        let row_f = v * courses;
        let row = row_f.floor();
        // Running bond: every other course shifts by half a block.
        let shift = if row as i32 % 2 == 1 { 0.5 } else { 0.0 };
        let col_f = u * blocks + shift;
        let col = col_f.floor().rem_euclid(blocks);
        let (fu, fv) = (col_f.fract(), row_f.fract());
        // Distance to the nearest joint, in tile units, so joints have the same width both ways.
        let joint = ((fu.min(1.0 - fu)) / blocks).min(fv.min(1.0 - fv) / courses);
        let tint =
            1.0 + p.block_variation * (hash_unit(col as i32, row as i32, p.seed) - 0.5) * 2.0;
        let hue = hash_unit(col as i32, row as i32, p.seed ^ 0x5bd1) - 0.5;
        let grain = fbm(u, v, 16, 4, p.seed.wrapping_add(1));
        let stain = fbm(u, v, 3, 3, p.seed.wrapping_add(2));
        let mut stone = scale(p.stone, tint * (0.82 + 0.3 * grain) * (0.9 + 0.2 * stain));
        stone[0] *= 1.0 + 0.06 * hue;
        stone[2] *= 1.0 - 0.06 * hue;
        // Chipped, darker block edges make the joints read from a distance.
        let bevel = (joint / (p.mortar * 3.0)).clamp(0.0, 1.0);
        stone = scale(stone, 0.75 + 0.25 * bevel);
        let ragged = p.mortar * (0.7 + 0.6 * fbm(u, v, 32, 2, p.seed.wrapping_add(3)));
        if joint < ragged {
            scale(p.mortar_color, 0.85 + 0.3 * grain)
        } else {
            stone
        }
    })
}

/// Parameters of a veined marble.
pub(crate) struct Marble {
    /// Ground colour.
    pub ground: Rgb,
    /// Vein colour.
    pub vein: Rgb,
    /// Whole number of vein bands across the tile along u and v (integers keep it tiling).
    pub bands: [f32; 2],
    /// How strongly noise bends the veins.
    pub turbulence: f32,
    /// Hash seed.
    pub seed: u32,
}

/// Marble intensity at (u, v): ground colour with sharp, noise-bent veins.
fn marble_color(u: f32, v: f32, p: &Marble) -> Rgb {
    let warp = fbm(u, v, 4, 5, p.seed);
    let phase = std::f32::consts::TAU * (u * p.bands[0] + v * p.bands[1] + p.turbulence * warp);
    let vein = (1.0 - phase.sin().abs()).powi(6);
    let fine = (1.0
        - (phase * 3.0 + 5.0 * fbm(u, v, 8, 3, p.seed + 9))
            .sin()
            .abs())
    .powi(10);
    let cloud = fbm(u, v, 6, 4, p.seed + 17);
    let ground = scale(p.ground, 0.9 + 0.15 * cloud);
    mix(mix(ground, p.vein, vein * 0.85), p.vein, fine * 0.35)
}

/// A veined marble texture.
pub(crate) fn marble(name: &str, size: u32, p: &Marble) -> Texture {
    generate(name, size, |u, v| marble_color(u, v, p))
}

/// Polished floor: a 2x2 checker of white and dark marble tiles with thin grout joints.
pub(crate) fn checkered_marble(name: &str, size: u32) -> Texture {
    let white = Marble {
        ground: [0.93, 0.91, 0.87],
        vein: [0.45, 0.45, 0.48],
        bands: [1.0, 2.0],
        turbulence: 1.6,
        seed: 101,
    };
    let dark = Marble {
        ground: [0.10, 0.11, 0.13],
        vein: [0.78, 0.74, 0.66],
        bands: [2.0, -1.0],
        turbulence: 1.9,
        seed: 202,
    };
    generate(name, size, |u, v| {
        let (tu, tv) = ((u * 2.0).floor(), (v * 2.0).floor());
        let (fu, fv) = ((u * 2.0).fract(), (v * 2.0).fract());
        let joint = fu.min(1.0 - fu).min(fv.min(1.0 - fv));
        if joint < 0.006 {
            return [0.32, 0.30, 0.28];
        }
        // Each tile gets its own offset into the marble so neighbours do not repeat exactly.
        let offset = hash_unit(tu as i32, tv as i32, 77);
        let (mu, mv) = ((u + offset).fract(), (v + 0.5 * offset).fract());
        if (tu + tv) as i32 % 2 == 0 {
            marble_color(mu, mv, &white)
        } else {
            marble_color(mu, mv, &dark)
        }
    })
}

/// Leaded glass: diamond panes of saturated colours between dark lead cames.
pub(crate) fn leaded_glass(name: &str, size: u32) -> Texture {
    const PALETTE: [Rgb; 6] = [
        [0.15, 0.35, 0.85],
        [0.80, 0.15, 0.12],
        [0.95, 0.75, 0.25],
        [0.20, 0.60, 0.35],
        [0.55, 0.25, 0.70],
        [0.85, 0.88, 0.95],
    ];
    const DIAMONDS: f32 = 4.0;
    generate(name, size, |u, v| {
        // Rotated 45 degrees; whole numbers of diamonds per tile keep it seamless.
        let (a, b) = ((u + v) * DIAMONDS, (u - v) * DIAMONDS);
        let (fa, fb) = (a - a.floor(), b - b.floor());
        let lead = fa.min(1.0 - fa).min(fb.min(1.0 - fb));
        if lead < 0.05 {
            return [0.08, 0.08, 0.09];
        }
        let pick = hash_unit(a.floor() as i32, b.floor() as i32, 303);
        let pane = PALETTE[((pick * PALETTE.len() as f32) as usize).min(PALETTE.len() - 1)];
        let streak = fbm(u, v, 8, 3, 304);
        scale(pane, 0.75 + 0.35 * streak)
    })
}
