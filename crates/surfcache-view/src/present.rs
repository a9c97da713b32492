//! The renderer's RGB565 frame into the window's `0x00RRGGBB` pixels.
//!
//! A table of all 65 536 colours, built once from [`Rgb565::to_rgb8`],
//! turns each pixel into one load: exactly the colours `surfcache run`
//! writes to its PNG files, which is what lets a screenshot be compared
//! with `run`'s frame pixel for pixel. A 640×480 frame takes about 0.15 ms
//! on one core of the machine of `BENCHMARKS.md` (the table stays in L2;
//! the arithmetic of `to_rgb8`, vectorised, measured no faster there).

use rayon::prelude::*;
use surfcache_render::Frame;
use surfcache_texels::Rgb565;

/// The RGB565 → `0x00RRGGBB` table.
pub struct Palette {
    table: Vec<u32>,
}

impl Default for Palette {
    fn default() -> Self {
        Palette::new()
    }
}

impl Palette {
    /// The table (256 KiB).
    pub fn new() -> Palette {
        let table = (0..=u16::MAX)
            .map(|v| {
                let [r, g, b] = Rgb565(v).to_rgb8();
                (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
            })
            .collect();
        Palette { table }
    }

    /// One colour.
    pub fn get(&self, p: Rgb565) -> u32 {
        self.table[usize::from(p.0)]
    }

    /// Writes `frame` into the top-left corner of `dst`, a buffer
    /// `dst_width` pixels wide (at least the frame's width) and tall enough
    /// for the frame's rows; columns and rows of `dst` beyond the frame are
    /// left as they are. `parallel`: rows in bands on the current rayon
    /// pool; else on this thread.
    pub fn convert(&self, frame: &Frame, dst: &mut [u32], dst_width: usize, parallel: bool) {
        let fw = frame.width as usize;
        if fw == 0 || dst_width < fw {
            return;
        }
        let table = &self.table;
        let row = |(d, s): (&mut [u32], &[Rgb565])| {
            for (d, s) in d[..fw].iter_mut().zip(s) {
                *d = table[usize::from(s.0)];
            }
        };
        if parallel {
            dst.par_chunks_mut(dst_width)
                .zip(frame.pixels.par_chunks(fw))
                .with_min_len(8)
                .for_each(row);
        } else {
            dst.chunks_mut(dst_width)
                .zip(frame.pixels.chunks(fw))
                .for_each(row);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_colour_is_the_pngs() {
        let p = Palette::new();
        for v in 0..=u16::MAX {
            let [r, g, b] = Rgb565(v).to_rgb8();
            let c = p.get(Rgb565(v));
            assert_eq!(
                [(c >> 16) as u8, (c >> 8) as u8, c as u8],
                [r, g, b],
                "{v:#06x}"
            );
            assert_eq!(c >> 24, 0);
        }
    }

    #[test]
    fn convert_fills_the_corner_only() {
        let mut frame = Frame::new(3, 2);
        for (i, px) in frame.pixels.iter_mut().enumerate() {
            *px = Rgb565(i as u16 * 4099);
        }
        let p = Palette::new();
        for parallel in [false, true] {
            let mut dst = vec![7u32; 5 * 3];
            p.convert(&frame, &mut dst, 5, parallel);
            for y in 0..3 {
                for x in 0..5 {
                    let want = if x < 3 && y < 2 {
                        p.get(frame.pixels[y * 3 + x])
                    } else {
                        7
                    };
                    assert_eq!(dst[y * 5 + x], want, "({x}, {y}), parallel {parallel}");
                }
            }
        }
    }
}
