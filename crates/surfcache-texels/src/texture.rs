//! Textures and their mip chains.
//!
//! A [`Texture`] is built once from 8-bit RGB and holds every mip level down to
//! 1×1. Level `m + 1` is made from level `m` by a 2×2 box filter:
//!
//! ```text
//! level m     a b | e         level m+1   avg(a,b,c,d) | avg(e,f)
//!             c d | f                     -------------+---------
//!             ----+--                     avg(g,h)     | g'
//!             g h | g'
//! ```
//!
//! A level of size `n` has a next level of `max(1, ceil(n / 2))`, so odd sizes
//! (real maps have 28×28 and 420×300 textures) are handled: the last column
//! (row) of an odd level is averaged alone, that is, each output texel is the
//! rounded mean of the one, two or four source texels that exist. Filtering
//! works on 8-bit channels (`(sum + count / 2) / count`) and each level is
//! converted to the texel format once, so the rounding of 565 does not pile up
//! from level to level.
//!
//! Limitation: a texture whose size is not a power of two does not tile
//! exactly at the coarser levels (a 5-texel-wide texture is 3 texels wide at
//! mip 1, a period of 6 mip-0 texels). Blending wraps each level at its own
//! size, which is what a renderer sampling that level would do.

use crate::format::{Rgb565, Texel};

/// The largest width or height a texture may have, in texels at mip 0.
///
/// Real map textures go up to 1024; 4096 leaves room and bounds a decoded
/// image to 64 MiB of 8-bit RGB.
pub const MAX_TEXTURE_SIZE: u32 = 4096;

/// Why a texture could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TextureError {
    /// Width or height is zero.
    #[error("texture size {width}x{height} has a zero side")]
    ZeroSize {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
    },
    /// Width or height is above [`MAX_TEXTURE_SIZE`].
    #[error("texture size {width}x{height} is larger than the maximum of {max}x{max}")]
    TooLarge {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
        /// The largest side allowed.
        max: u32,
    },
    /// The pixel data does not have `width * height * 3` bytes.
    #[error("texture data has {actual} bytes, but {width}x{height} RGB needs {expected}")]
    DataLength {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
        /// The bytes needed.
        expected: usize,
        /// The bytes given.
        actual: usize,
    },
}

/// Checks a texture size against the limits.
pub fn check_texture_size(width: u32, height: u32) -> Result<(), TextureError> {
    if width == 0 || height == 0 {
        return Err(TextureError::ZeroSize { width, height });
    }
    if width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
        return Err(TextureError::TooLarge {
            width,
            height,
            max: MAX_TEXTURE_SIZE,
        });
    }
    Ok(())
}

/// The size of the mip level after one of size `n`: `max(1, ceil(n / 2))`.
#[inline]
pub const fn next_mip_size(n: u32) -> u32 {
    if n <= 1 { 1 } else { n.div_ceil(2) }
}

/// The number of mip levels of a texture of `width × height`, down to 1×1.
pub const fn mip_level_count(width: u32, height: u32) -> usize {
    let (mut w, mut h, mut n) = (width, height, 1);
    while w > 1 || h > 1 {
        w = next_mip_size(w);
        h = next_mip_size(h);
        n += 1;
    }
    n
}

/// One mip level: `width × height` texels, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MipLevel<T = Rgb565> {
    width: u32,
    height: u32,
    texels: Vec<T>,
}

impl<T: Texel> MipLevel<T> {
    /// A level of `width × height` texels, row-major, standing alone (a
    /// surface's texels built apart, [`crate::blend::blend_texels`]);
    /// `None` unless both sides are in `1..=`[`MAX_TEXTURE_SIZE`] and there
    /// are `width * height` texels.
    pub fn from_texels(width: u32, height: u32, texels: Vec<T>) -> Option<Self> {
        (check_texture_size(width, height).is_ok()
            && texels.len() == width as usize * height as usize)
            .then_some(MipLevel {
                width,
                height,
                texels,
            })
    }

    /// Width in texels (at least 1).
    #[inline]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in texels (at least 1).
    #[inline]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The texels, row-major: texel `(x, y)` is `texels()[y * width + x]`.
    #[inline]
    pub fn texels(&self) -> &[T] {
        &self.texels
    }

    /// One row of texels.
    ///
    /// # Panics
    /// If `y >= height` (a bug in the caller, not bad data).
    #[inline]
    pub fn row(&self, y: u32) -> &[T] {
        let w = self.width as usize;
        &self.texels[y as usize * w..][..w]
    }

    /// The texel at `(x, y)`, wrapping both coordinates (a texture repeats).
    #[inline]
    pub fn texel_wrapped(&self, x: i64, y: i64) -> T {
        let x = wrap(x, self.width);
        let y = wrap(y, self.height);
        self.texels[y * self.width as usize + x]
    }
}

/// `v.rem_euclid(n)`: a mask where `n` is a power of two (most textures,
/// and a 64-bit division is some 40 cycles on the sky's path, which wraps
/// two coordinates a pixel). A texel coordinate wrapped into a texture
/// `n` texels across.
#[inline]
pub fn wrap(v: i64, n: u32) -> usize {
    if n.is_power_of_two() {
        (v & (i64::from(n) - 1)) as usize
    } else {
        v.rem_euclid(i64::from(n)) as usize
    }
}

/// A texture with its full mip chain, from `width × height` down to 1×1.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture<T = Rgb565> {
    levels: Vec<MipLevel<T>>,
}

/// Another name for [`Texture`]: what it is, as a data structure.
pub type MipChain<T = Rgb565> = Texture<T>;

impl<T: Texel> Texture<T> {
    /// Builds a texture and its mip chain from 8-bit RGB, row-major, 3 bytes a
    /// texel (`width * height * 3` bytes).
    pub fn from_rgb8(width: u32, height: u32, rgb: &[u8]) -> Result<Self, TextureError> {
        check_texture_size(width, height)?;
        let expected = width as usize * height as usize * 3;
        if rgb.len() != expected {
            return Err(TextureError::DataLength {
                width,
                height,
                expected,
                actual: rgb.len(),
            });
        }
        let mut levels = Vec::with_capacity(mip_level_count(width, height));
        let (mut w, mut h) = (width, height);
        let mut current = rgb.to_vec();
        loop {
            levels.push(MipLevel {
                width: w,
                height: h,
                texels: current
                    .chunks_exact(3)
                    .map(|c| T::from_rgb8(c[0], c[1], c[2]))
                    .collect(),
            });
            if w == 1 && h == 1 {
                break;
            }
            let (nw, nh) = (next_mip_size(w), next_mip_size(h));
            current = box_filter_rgb8(&current, w, h, nw, nh);
            (w, h) = (nw, nh);
        }
        Ok(Texture { levels })
    }

    /// Builds a texture from a function of the texel position (handy for
    /// procedural and test textures). `f(x, y)` returns 8-bit RGB.
    pub fn from_fn(
        width: u32,
        height: u32,
        mut f: impl FnMut(u32, u32) -> [u8; 3],
    ) -> Result<Self, TextureError> {
        check_texture_size(width, height)?;
        let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
        for y in 0..height {
            for x in 0..width {
                rgb.extend_from_slice(&f(x, y));
            }
        }
        Self::from_rgb8(width, height, &rgb)
    }

    /// Width at mip 0.
    #[inline]
    pub fn width(&self) -> u32 {
        self.levels[0].width
    }

    /// Height at mip 0.
    #[inline]
    pub fn height(&self) -> u32 {
        self.levels[0].height
    }

    /// The number of mip levels (1 for a 1×1 texture, 9 for 256×256).
    #[inline]
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Mip level `m`, or `None` if the chain is shorter.
    #[inline]
    pub fn level(&self, m: usize) -> Option<&MipLevel<T>> {
        self.levels.get(m)
    }

    /// All levels, mip 0 first.
    #[inline]
    pub fn levels(&self) -> &[MipLevel<T>] {
        &self.levels
    }
}

/// One step of the 2×2 box filter on 8-bit RGB (see the module doc).
fn box_filter_rgb8(src: &[u8], w: u32, h: u32, nw: u32, nh: u32) -> Vec<u8> {
    let (w, h) = (w as usize, h as usize);
    let mut out = Vec::with_capacity(nw as usize * nh as usize * 3);
    for oy in 0..nh as usize {
        let y0 = (2 * oy).min(h - 1);
        let y1 = (2 * oy + 1).min(h - 1);
        let rows: &[usize] = if y1 == y0 { &[y0][..] } else { &[y0, y1][..] };
        for ox in 0..nw as usize {
            let x0 = (2 * ox).min(w - 1);
            let x1 = (2 * ox + 1).min(w - 1);
            let cols: &[usize] = if x1 == x0 { &[x0][..] } else { &[x0, x1][..] };
            let count = (rows.len() * cols.len()) as u32;
            for c in 0..3 {
                let mut sum = 0u32;
                for &y in rows {
                    for &x in cols {
                        sum += u32::from(src[(y * w + x) * 3 + c]);
                    }
                }
                out.push(((sum + count / 2) / count) as u8);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_of_the_chain() {
        assert_eq!(mip_level_count(1, 1), 1);
        assert_eq!(mip_level_count(256, 256), 9);
        assert_eq!(mip_level_count(28, 28), 6); // 28 14 7 4 2 1
        assert_eq!(mip_level_count(420, 300), 10); // 420 210 105 53 27 14 7 4 2 1

        let t = Texture::<Rgb565>::from_fn(420, 300, |_, _| [1, 2, 3]).unwrap();
        let sizes: Vec<_> = t.levels().iter().map(|l| (l.width(), l.height())).collect();
        assert_eq!(
            sizes,
            [
                (420, 300),
                (210, 150),
                (105, 75),
                (53, 38),
                (27, 19),
                (14, 10),
                (7, 5),
                (4, 3),
                (2, 2),
                (1, 1)
            ]
        );
        let t = Texture::<Rgb565>::from_fn(5, 1, |_, _| [1, 2, 3]).unwrap();
        let sizes: Vec<_> = t.levels().iter().map(|l| (l.width(), l.height())).collect();
        assert_eq!(sizes, [(5, 1), (3, 1), (2, 1), (1, 1)]);
    }

    #[test]
    fn checked_sizes() {
        assert!(matches!(
            Texture::<Rgb565>::from_rgb8(0, 4, &[]),
            Err(TextureError::ZeroSize { .. })
        ));
        assert!(matches!(
            Texture::<Rgb565>::from_rgb8(4097, 1, &[]),
            Err(TextureError::TooLarge { .. })
        ));
        let e = Texture::<Rgb565>::from_rgb8(2, 2, &[0; 11]).unwrap_err();
        assert_eq!(
            e,
            TextureError::DataLength {
                width: 2,
                height: 2,
                expected: 12,
                actual: 11
            }
        );
        assert!(e.to_string().contains("needs 12"));
    }

    #[test]
    fn exact_values_by_hand() {
        // 3×1 in grey levels 0, 100, 255 (as red only, green and blue 0):
        // mip 1 is 2×1: (0+100+1)/2 = 50, then 255 alone; mip 2: (50+255+1)/2 = 153.
        let rgb = [0, 0, 0, 100, 0, 0, 255, 0, 0];
        let t = Texture::<Rgb565>::from_rgb8(3, 1, &rgb).unwrap();
        let m1 = t.level(1).unwrap();
        assert_eq!(
            m1.texels(),
            &[Rgb565::from_rgb8(50, 0, 0), Rgb565::from_rgb8(255, 0, 0)]
        );
        assert_eq!(
            t.level(2).unwrap().texels(),
            &[Rgb565::from_rgb8(153, 0, 0)]
        );
        assert!(t.level(3).is_none());

        // 2×2 averaging with rounding: (10 + 20 + 30 + 41 + 2) / 4 = 25.
        let rgb = [10, 0, 0, 20, 0, 0, 30, 0, 0, 41, 0, 0];
        let t = Texture::<Rgb565>::from_rgb8(2, 2, &rgb).unwrap();
        assert_eq!(t.level(1).unwrap().texels(), &[Rgb565::from_rgb8(25, 0, 0)]);
    }

    #[test]
    fn constant_texture_stays_constant() {
        for &(w, h) in &[(1, 1), (7, 3), (28, 28), (64, 1), (33, 65)] {
            let c = [200, 31, 77];
            let t = Texture::<Rgb565>::from_fn(w, h, |_, _| c).unwrap();
            let want = Rgb565::from_rgb8(c[0], c[1], c[2]);
            for level in t.levels() {
                assert!(level.texels().iter().all(|&x| x == want));
            }
        }
    }

    #[test]
    fn wrapping_lookup() {
        let t =
            Texture::<Rgb565>::from_fn(3, 2, |x, y| [(x * 80) as u8, (y * 200) as u8, 0]).unwrap();
        let l = t.level(0).unwrap();
        assert_eq!(l.texel_wrapped(-1, 0), l.texel_wrapped(2, 0));
        assert_eq!(l.texel_wrapped(3, 5), l.texel_wrapped(0, 1));
        assert_eq!(l.texel_wrapped(-7, -3), l.texel_wrapped(2, 1));
        // The mask of a power of two is the Euclidean remainder.
        for n in [1u32, 2, 3, 4, 5, 64, 100, 256, 1 << 20] {
            for v in [
                -1i64 << 40,
                -257,
                -256,
                -65,
                -64,
                -1,
                0,
                1,
                63,
                64,
                255,
                256,
                1 << 40,
            ] {
                assert_eq!(
                    wrap(v, n),
                    v.rem_euclid(i64::from(n)) as usize,
                    "{v} wrapped by {n}"
                );
            }
        }
    }
}
