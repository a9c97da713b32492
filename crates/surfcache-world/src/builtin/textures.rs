//! The built-in scene's six procedural textures (four of them not powers
//! of two), from deterministic hash noise.

use surfcache_texels::Texture;

use super::hash;

pub(super) fn shade(c: [f32; 3], k: f32) -> [u8; 3] {
    c.map(|x| (x * k).clamp(0.0, 255.0) as u8)
}

/// Grain: noise over cells (`cell`, in cell coordinates) plus noise per
/// texel, seeded `seed` and `seed + 1`, of amplitudes `amp`.
fn grain(cell: (u32, u32), x: u32, y: u32, seed: u32, amp: [f32; 2]) -> f32 {
    hash(cell.0, cell.1, seed) * amp[0] + hash(x, y, seed + 1) * amp[1]
}

/// The six procedural textures: (name, texture).
pub(super) fn textures() -> Vec<(String, Texture)> {
    let make = |w: u32, h: u32, f: &dyn Fn(u32, u32) -> [u8; 3]| {
        Texture::from_fn(w, h, f).expect("sizes are within limits")
    };
    // One colour with grain over cells of `cw × ch` texels, seeded `seed`.
    let plain = |w, h, (cw, ch), seed, amp, colour, base: f32| {
        make(w, h, &|x, y| {
            shade(colour, base + grain((x / cw, y / ch), x, y, seed, amp))
        })
    };
    vec![
        // Bricks, 192 x 96: 4 courses of 24, bricks 48 long, offset every other course.
        (
            "builtin/brick".into(),
            make(192, 96, &|x, y| {
                let course = y / 24;
                let xo = x + if course % 2 == 1 { 24 } else { 0 };
                let mortar = y % 24 < 2 || xo % 48 < 2;
                let n = grain((xo / 48, course), x, y, 1, [0.25, 0.15]);
                if mortar {
                    shade([190.0, 185.0, 170.0], 0.8 + n)
                } else {
                    shade([150.0, 70.0, 50.0], 0.75 + n)
                }
            }),
        ),
        // Floor tiles, 128 x 128: 2 x 2 tiles with grout.
        (
            "builtin/tiles".into(),
            make(128, 128, &|x, y| {
                let grout = x % 64 < 2 || y % 64 < 2;
                let n = grain((x / 64, y / 64), x, y, 3, [0.2, 0.1]);
                if grout {
                    shade([60.0, 60.0, 60.0], 1.0)
                } else {
                    shade([170.0, 165.0, 150.0], 0.8 + n)
                }
            }),
        ),
        // Ceiling plaster, 100 x 100 (not a power of two), soft noise.
        (
            "builtin/plaster".into(),
            plain(100, 100, (4, 4), 5, [0.15, 0.1], [200.0, 200.0, 195.0], 0.8),
        ),
        // Corridor panels, 96 x 160 (not a power of two): riveted plates.
        (
            "builtin/panel".into(),
            make(96, 160, &|x, y| {
                let seam = x % 48 < 2 || y % 80 < 2;
                let rivet = (x % 48).abs_diff(6) < 2 && (y % 20).abs_diff(10) < 2;
                let n = grain((x / 48, y / 80), x, y, 7, [0.2, 0.08]);
                if seam {
                    shade([40.0, 45.0, 50.0], 1.0)
                } else if rivet {
                    shade([200.0, 205.0, 210.0], 1.0)
                } else {
                    shade([110.0, 120.0, 135.0], 0.8 + n)
                }
            }),
        ),
        // Pillar stone, 64 x 256: vertical grain.
        (
            "builtin/stone".into(),
            plain(64, 256, (2, 16), 9, [0.3, 0.1], [120.0, 115.0, 105.0], 0.7),
        ),
        // Crate wood, 80 x 80 (not a power of two): planks and a frame.
        (
            "builtin/crate".into(),
            make(80, 80, &|x, y| {
                let frame = !(8..72).contains(&x) || !(8..72).contains(&y);
                let gap = y % 16 == 0;
                let n = grain((x / 3, y / 16), x, y, 11, [0.2, 0.1]);
                if frame {
                    shade([90.0, 60.0, 30.0], 0.8 + n)
                } else if gap {
                    shade([40.0, 25.0, 10.0], 1.0)
                } else {
                    shade([160.0, 115.0, 60.0], 0.8 + n)
                }
            }),
        ),
    ]
}

pub(super) const T_BRICK: u32 = 0;
pub(super) const T_TILES: u32 = 1;
pub(super) const T_PLASTER: u32 = 2;
pub(super) const T_PANEL: u32 = 3;
pub(super) const T_STONE: u32 = 4;
pub(super) const T_CRATE: u32 = 5;
