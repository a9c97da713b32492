//! Illumination maps: 16-bit colour light, one map per polygon (piece).
//!
//! As in the article, a map is a low-resolution grid of light samples laid
//! over the polygon's surface at mip 0: with the ratio `R` (4 in KAGE),
//! sample `(i, j)` sits on the corner of surface texel `(i * R, j * R)`. A
//! surface of `W × H` texels therefore needs `ceil(W / R) + 1` by
//! `ceil(H / R) + 1` samples (see [`light_grid_size`]): the extra column and row
//! let bilinear light reach the last texels. One map serves every mip level.
//!
//! # The sample format: [`LightSample`]
//!
//! A sample is 16 bits, laid out like [`Rgb565`](crate::Rgb565): red in bits
//! 15..11, green 10..5, blue 4..0. The numbers are light *factors* with
//! over-bright: a texel channel is multiplied by the factor and clamped.
//!
//! | channel | bits | step  | 1.0 | 2.0 | largest            |
//! |---------|------|-------|-----|-----|--------------------|
//! | red     | 5    | 1/15  | 15  | 30  | 31 = 2.067         |
//! | green   | 6    | 1/30  | 30  | 60  | 63 = 2.1           |
//! | blue    | 5    | 1/15  | 15  | 30  | 31 = 2.067         |
//!
//! Steps of 1/15 and 1/30 (rather than a power of two) are chosen so that 1.0
//! (texel unchanged) and 2.0 (texel doubled) are both exact, with the range
//! reaching a little past 2.0.
//!
//! Blending widens each factor to 16 bits of fixed point before it
//! interpolates (see [`crate::blend`](mod@crate::blend) for the exact arithmetic).
//!
//! # Prepared once: the widened planes
//!
//! An [`IlluminationMap`] is the prepared form of a polygon's light: when it
//! is built it also widens every sample for its ratio, into three planes of
//! 16-bit values (red, green, blue, each `width × height`, row-major), the
//! form the fast blend reads. A blend then copies or interpolates those rows
//! and never widens a sample again, however many surfaces, mip levels and
//! frames use the map. The planes cost 6 bytes a sample on top of the 2 of
//! the sample itself ([`IlluminationMap::heap_bytes`]).

use crate::texture::MAX_TEXTURE_SIZE;

/// The article's ratio of surface texels to light samples, along each axis.
pub const DEFAULT_LIGHT_RATIO: u32 = 4;

/// The largest ratio allowed (Quake's light maps use 16).
pub const MAX_LIGHT_RATIO: u32 = 16;

/// The largest width or height of a sample grid.
pub const MAX_LIGHT_GRID: u32 = MAX_TEXTURE_SIZE + 1;

/// The sample-grid size for a surface of `width × height` texels at mip 0:
/// `(ceil(width / ratio) + 1, ceil(height / ratio) + 1)`.
///
/// `ratio` is clamped to at least 1.
pub const fn light_grid_size(width: u32, height: u32, ratio: u32) -> (u32, u32) {
    let r = if ratio == 0 { 1 } else { ratio };
    (width.div_ceil(r) + 1, height.div_ceil(r) + 1)
}

/// One light sample: 16-bit colour with over-bright (format in the module doc).
#[repr(transparent)]
#[derive(Copy, Clone, Default, PartialEq, Eq, Debug, Hash)]
pub struct LightSample(pub u16);

impl LightSample {
    /// No light: every texel becomes black.
    pub const BLACK: LightSample = LightSample::from_raw(0, 0, 0);
    /// A factor of 1.0 in every channel: texels are unchanged.
    pub const ONE: LightSample = LightSample::from_raw(15, 30, 15);
    /// A factor of 2.0 in every channel: texels are doubled (and clamped).
    pub const TWO: LightSample = LightSample::from_raw(30, 60, 30);

    /// Packs raw channel steps (red and blue in 1/15, green in 1/30); each is
    /// masked to its width.
    #[inline]
    pub const fn from_raw(r5: u16, g6: u16, b5: u16) -> LightSample {
        LightSample(((r5 & 31) << 11) | ((g6 & 63) << 5) | (b5 & 31))
    }

    /// Red steps, 0..=31 (in 1/15).
    #[inline]
    pub const fn r5(self) -> u16 {
        self.0 >> 11
    }

    /// Green steps, 0..=63 (in 1/30).
    #[inline]
    pub const fn g6(self) -> u16 {
        (self.0 >> 5) & 63
    }

    /// Blue steps, 0..=31 (in 1/15).
    #[inline]
    pub const fn b5(self) -> u16 {
        self.0 & 31
    }

    /// The nearest sample to a float factor per channel; values below 0 (and
    /// NaN) become 0, values above the largest become the largest.
    pub fn from_rgb_f32(r: f32, g: f32, b: f32) -> LightSample {
        fn q(x: f32, steps: f32, max: u16) -> u16 {
            let v = (x * steps).round();
            if v.is_nan() || v <= 0.0 {
                0
            } else if v >= f32::from(max) {
                max
            } else {
                v as u16
            }
        }
        LightSample::from_raw(q(r, 15.0, 31), q(g, 30.0, 63), q(b, 15.0, 31))
    }

    /// The factors as floats.
    pub fn to_rgb_f32(self) -> [f32; 3] {
        [
            f32::from(self.r5()) / 15.0,
            f32::from(self.g6()) / 30.0,
            f32::from(self.b5()) / 15.0,
        ]
    }
}

/// Why an illumination map could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LightError {
    /// The grid has a zero side.
    #[error("illumination map size {width}x{height} has a zero side")]
    ZeroSize {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
    },
    /// The grid is larger than [`MAX_LIGHT_GRID`] on a side.
    #[error("illumination map size {width}x{height} is larger than the maximum of {max}x{max}")]
    TooLarge {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
        /// The largest side allowed.
        max: u32,
    },
    /// The number of samples is not `width * height`.
    #[error("illumination map has {actual} samples, but {width}x{height} needs {expected}")]
    SampleCount {
        /// The width given.
        width: u32,
        /// The height given.
        height: u32,
        /// The samples needed.
        expected: usize,
        /// The samples given.
        actual: usize,
    },
    /// The ratio is not a power of two in `1..=16`.
    #[error("light ratio {0} is not a power of two from 1 to {MAX_LIGHT_RATIO}")]
    BadRatio(u32),
}

/// The light of one polygon (piece): a grid of [`LightSample`]s and the ratio
/// of surface texels (at mip 0) to samples, with the samples also kept
/// widened for blending (the [module doc](self)'s planes): build it once per
/// polygon and blend from it as often as needed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IlluminationMap {
    width: u32,
    height: u32,
    ratio_log2: u32,
    samples: Vec<LightSample>,
    /// Red, green and blue widened for the ratio (`widen_rb`, `widen_g`), one
    /// plane after the other, each `width × height` and row-major. A function
    /// of `samples` and the ratio, so the derived equality still compares maps.
    widened: Box<[u16]>,
}

impl IlluminationMap {
    /// A map of `width × height` samples, row-major, at the article's ratio
    /// of 4 texels a sample.
    pub fn new(width: u32, height: u32, samples: Vec<LightSample>) -> Result<Self, LightError> {
        Self::with_ratio(DEFAULT_LIGHT_RATIO, width, height, samples)
    }

    /// A map of `width × height` samples, row-major, one sample every `ratio`
    /// texels at mip 0 (a power of two, 1..=16).
    pub fn with_ratio(
        ratio: u32,
        width: u32,
        height: u32,
        samples: Vec<LightSample>,
    ) -> Result<Self, LightError> {
        if !ratio.is_power_of_two() || ratio > MAX_LIGHT_RATIO {
            return Err(LightError::BadRatio(ratio));
        }
        if width == 0 || height == 0 {
            return Err(LightError::ZeroSize { width, height });
        }
        if width > MAX_LIGHT_GRID || height > MAX_LIGHT_GRID {
            return Err(LightError::TooLarge {
                width,
                height,
                max: MAX_LIGHT_GRID,
            });
        }
        let expected = width as usize * height as usize;
        if samples.len() != expected {
            return Err(LightError::SampleCount {
                width,
                height,
                expected,
                actual: samples.len(),
            });
        }
        let ratio_log2 = ratio.trailing_zeros();
        let widened = widen_planes(&samples, ratio_log2);
        Ok(IlluminationMap {
            width,
            height,
            ratio_log2,
            samples,
            widened,
        })
    }

    /// A map from float factors (`[r, g, b]` a sample, row-major), rounded to
    /// the nearest [`LightSample`].
    pub fn from_rgb_f32(
        ratio: u32,
        width: u32,
        height: u32,
        light: &[[f32; 3]],
    ) -> Result<Self, LightError> {
        let samples = light
            .iter()
            .map(|&[r, g, b]| LightSample::from_rgb_f32(r, g, b))
            .collect();
        Self::with_ratio(ratio, width, height, samples)
    }

    /// A map of one light everywhere, sized for a surface of
    /// `surface_width × surface_height` texels at mip 0.
    pub fn uniform(
        ratio: u32,
        surface_width: u32,
        surface_height: u32,
        light: LightSample,
    ) -> Result<Self, LightError> {
        let (w, h) = light_grid_size(surface_width, surface_height, ratio);
        Self::with_ratio(ratio, w, h, vec![light; w as usize * h as usize])
    }

    /// Width of the grid in samples.
    #[inline]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height of the grid in samples.
    #[inline]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Surface texels (at mip 0) per sample, along each axis.
    #[inline]
    pub fn ratio(&self) -> u32 {
        1 << self.ratio_log2
    }

    /// `log2` of [`ratio`](Self::ratio).
    #[inline]
    pub fn ratio_log2(&self) -> u32 {
        self.ratio_log2
    }

    /// The samples, row-major.
    #[inline]
    pub fn samples(&self) -> &[LightSample] {
        &self.samples
    }

    /// The sample at `(i, j)`, with both indices clamped to the grid.
    #[inline]
    pub fn sample_clamped(&self, i: i64, j: i64) -> LightSample {
        let i = i.clamp(0, i64::from(self.width) - 1) as usize;
        let j = j.clamp(0, i64::from(self.height) - 1) as usize;
        self.samples[j * self.width as usize + i]
    }

    /// The bytes the map holds on the heap: 2 a sample for the samples and 6
    /// for the widened planes the blend reads.
    pub fn heap_bytes(&self) -> usize {
        std::mem::size_of_val(&self.samples[..]) + std::mem::size_of_val(&self.widened[..])
    }

    /// The widened planes, red, green, blue: `width × height` values each,
    /// row-major (the [module doc](self)).
    #[inline]
    pub(crate) fn widened(&self) -> [&[u16]; 3] {
        let n = self.samples.len();
        let (r, gb) = self.widened.split_at(n);
        let (g, b) = gb.split_at(n);
        [r, g, b]
    }
}

/// The three widened planes of `samples` for a ratio of `2^r`, one after the
/// other.
fn widen_planes(samples: &[LightSample], r: u32) -> Box<[u16]> {
    let n = samples.len();
    let mut out = vec![0u16; 3 * n].into_boxed_slice();
    let (pr, gb) = out.split_at_mut(n);
    let (pg, pb) = gb.split_at_mut(n);
    let t = &WIDENING[r as usize];
    for (((s, pr), pg), pb) in samples.iter().zip(pr).zip(pg).zip(pb) {
        *pr = t.rb[s.r5() as usize];
        *pg = t.g[s.g6() as usize];
        *pb = t.rb[s.b5() as usize];
    }
    out
}

/// Fixed-point bits of the interpolated light that blending multiplies by:
/// 1.0 is `1 << LIGHT_FRAC_BITS`.
pub(crate) const LIGHT_FRAC_BITS: u32 = 14;

/// Widening tables: for a ratio of `2^r`, a raw step count becomes
/// `round(raw * 2^(14 - 2r) / 15)` (red, blue) or `... / 30` (green), so that a
/// bilinear blend with weights summing to `2^(2r)` lands on `2^14` for 1.0.
pub(crate) struct WideningTables {
    pub(crate) rb: [u16; 32],
    pub(crate) g: [u16; 64],
}

/// Widens a red or blue step count for a ratio of `2^r`:
/// `round(raw · 2^(14 − 2r) / 15)`. Division by a constant, so it vectorises.
#[inline(always)]
pub(crate) const fn widen_rb(raw: u16, r: u32) -> u16 {
    ((raw as u32 * (2 << (LIGHT_FRAC_BITS - 2 * r)) + 15) / 30) as u16
}

/// Widens a green step count for a ratio of `2^r`: `round(raw · 2^(14 − 2r) / 30)`.
#[inline(always)]
pub(crate) const fn widen_g(raw: u16, r: u32) -> u16 {
    ((raw as u32 * (2 << (LIGHT_FRAC_BITS - 2 * r)) + 30) / 60) as u16
}

const fn widening(r: u32) -> WideningTables {
    let mut rb = [0u16; 32];
    let mut g = [0u16; 64];
    let mut i = 0;
    while i < 64 {
        if i < 32 {
            rb[i] = widen_rb(i as u16, r);
        }
        g[i] = widen_g(i as u16, r);
        i += 1;
    }
    WideningTables { rb, g }
}

/// One table per ratio `2^r`, `r` in `0..=4`.
pub(crate) static WIDENING: [WideningTables; 5] = [
    widening(0),
    widening(1),
    widening(2),
    widening(3),
    widening(4),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_size() {
        assert_eq!(light_grid_size(256, 256, 4), (65, 65));
        assert_eq!(light_grid_size(1, 256, 4), (2, 65));
        assert_eq!(light_grid_size(10, 13, 4), (4, 5));
        assert_eq!(light_grid_size(10, 13, 16), (2, 2));
    }

    #[test]
    fn float_conversion() {
        assert_eq!(LightSample::from_rgb_f32(1.0, 1.0, 1.0), LightSample::ONE);
        assert_eq!(LightSample::from_rgb_f32(2.0, 2.0, 2.0), LightSample::TWO);
        assert_eq!(
            LightSample::from_rgb_f32(-1.0, f32::NAN, 0.0),
            LightSample::BLACK
        );
        assert_eq!(
            LightSample::from_rgb_f32(9.0, 9.0, 9.0),
            LightSample::from_raw(31, 63, 31)
        );
        assert_eq!(LightSample::TWO.to_rgb_f32(), [2.0, 2.0, 2.0]);
    }

    #[test]
    fn widening_rounds_to_nearest() {
        for (r, t) in WIDENING.iter().enumerate() {
            let one = f64::from(1u32 << (LIGHT_FRAC_BITS - 2 * r as u32));
            for raw in 0..32u16 {
                let exact = f64::from(raw) * one / 15.0;
                assert!((f64::from(t.rb[raw as usize]) - exact).abs() <= 0.5);
            }
            for raw in 0..64u16 {
                let exact = f64::from(raw) * one / 30.0;
                assert!((f64::from(t.g[raw as usize]) - exact).abs() <= 0.5);
            }
        }
    }

    #[test]
    fn widening_is_exact_at_one_and_two() {
        for (r, t) in WIDENING.iter().enumerate() {
            let one = 1u16 << (LIGHT_FRAC_BITS - 2 * r as u32);
            assert_eq!((t.rb[15], t.g[30]), (one, one), "ratio 2^{r}");
            assert_eq!((t.rb[30], t.g[60]), (2 * one, 2 * one), "ratio 2^{r}");
            // The top of the range, fully scaled, still fits 16 bits.
            assert!(u32::from(t.g[63]) << (2 * r) <= u32::from(u16::MAX));
            assert!(u32::from(t.rb[31]) << (2 * r) <= u32::from(u16::MAX));
        }
    }

    #[test]
    fn the_widened_planes_are_the_tables() {
        for ratio in [1, 2, 4, 8, 16] {
            let samples: Vec<LightSample> = (0..64u16 * 3)
                .map(|i| LightSample::from_raw(i % 32, (i * 5) % 64, (i * 7 + 3) % 32))
                .collect();
            let m = IlluminationMap::with_ratio(ratio, 8, 24, samples.clone()).unwrap();
            let t = &WIDENING[m.ratio_log2() as usize];
            let [r, g, b] = m.widened();
            for (n, s) in samples.iter().enumerate() {
                assert_eq!(r[n], t.rb[s.r5() as usize]);
                assert_eq!(g[n], t.g[s.g6() as usize]);
                assert_eq!(b[n], t.rb[s.b5() as usize]);
                assert_eq!(r[n], widen_rb(s.r5(), m.ratio_log2()));
                assert_eq!(g[n], widen_g(s.g6(), m.ratio_log2()));
            }
            assert_eq!(m.heap_bytes(), 8 * samples.len());
        }
    }

    #[test]
    fn checked_construction() {
        assert!(matches!(
            IlluminationMap::new(0, 1, vec![]),
            Err(LightError::ZeroSize { .. })
        ));
        assert!(matches!(
            IlluminationMap::new(2, 2, vec![LightSample::ONE; 3]),
            Err(LightError::SampleCount {
                expected: 4,
                actual: 3,
                ..
            })
        ));
        assert!(matches!(
            IlluminationMap::with_ratio(3, 1, 1, vec![LightSample::ONE]),
            Err(LightError::BadRatio(3))
        ));
        assert!(matches!(
            IlluminationMap::with_ratio(32, 1, 1, vec![LightSample::ONE]),
            Err(LightError::BadRatio(32))
        ));
        let m = IlluminationMap::uniform(4, 10, 13, LightSample::ONE).unwrap();
        assert_eq!((m.width(), m.height(), m.ratio()), (4, 5, 4));
        assert_eq!(m.sample_clamped(-5, 99), LightSample::ONE);
    }
}
