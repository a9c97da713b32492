//! Texel formats.
//!
//! Everything in this crate stores texels as [`Rgb565`], the 16-bit format of
//! the article's surface cache. The [`Texel`] trait is the little a texture
//! needs from a format (conversion from and to 8-bit RGB), so that a 555 or a
//! 32-bit format can follow without touching the mip-chain code. Blending is
//! written for [`Rgb565`] only: its inner loop depends on the bit layout.

/// A texel format: a `Copy` value convertible from and to 8-bit RGB.
///
/// `from_rgb8(to_rgb8(x)) == x` must hold for every value `x` of the format.
pub trait Texel: Copy + Default + PartialEq + Eq + core::fmt::Debug + core::hash::Hash {
    /// Converts 8-bit red, green and blue to this format, rounding to nearest.
    fn from_rgb8(r: u8, g: u8, b: u8) -> Self;
    /// Converts this texel to 8-bit red, green and blue.
    fn to_rgb8(self) -> [u8; 3];
}

/// A 16-bit texel: red in bits 15..11, green in bits 10..5, blue in bits 4..0.
///
/// Conversions round to nearest in both directions:
///
/// - from 8 bits: `r5 = (r * 31 + 127) / 255`, `g6 = (g * 63 + 127) / 255`,
///   `b5 = (b * 31 + 127) / 255` (the exact quotient is never halfway, so
///   there are no ties to break);
/// - to 8 bits: `r = (r5 * 255 + 15) / 31`, `g = (g6 * 255 + 31) / 63`
///   (within one of the usual bit replication `r5 << 3 | r5 >> 2`, and exact
///   where that is not).
///
/// So `Rgb565::from_rgb8` of `to_rgb8` returns the same value for all 65536
/// texels, and black and white map to `0x0000` and `0xFFFF`.
#[repr(transparent)]
#[derive(Copy, Clone, Default, PartialEq, Eq, Debug, Hash, PartialOrd, Ord)]
pub struct Rgb565(pub u16);

impl Rgb565 {
    /// Black, `0x0000`.
    pub const BLACK: Rgb565 = Rgb565(0);
    /// White, `0xFFFF`.
    pub const WHITE: Rgb565 = Rgb565(0xFFFF);
    /// The largest red or blue channel value (5 bits).
    pub const MAX_RB: u16 = 31;
    /// The largest green channel value (6 bits).
    pub const MAX_G: u16 = 63;

    /// Packs channel values; each is masked to its width (5, 6 and 5 bits).
    #[inline]
    pub const fn from_channels(r5: u16, g6: u16, b5: u16) -> Rgb565 {
        Rgb565(((r5 & 31) << 11) | ((g6 & 63) << 5) | (b5 & 31))
    }

    /// Converts from 8-bit RGB, rounding to nearest (see the type's doc).
    #[inline]
    pub const fn from_rgb8(r: u8, g: u8, b: u8) -> Rgb565 {
        let r5 = (r as u16 * 31 + 127) / 255;
        let g6 = ((g as u32 * 63 + 127) / 255) as u16;
        let b5 = (b as u16 * 31 + 127) / 255;
        Rgb565::from_channels(r5, g6, b5)
    }

    /// Converts to 8-bit RGB, rounding to nearest (see the type's doc).
    #[inline]
    pub const fn to_rgb8(self) -> [u8; 3] {
        let r = (self.r5() as u32 * 255 + 15) / 31;
        let g = (self.g6() as u32 * 255 + 31) / 63;
        let b = (self.b5() as u32 * 255 + 15) / 31;
        [r as u8, g as u8, b as u8]
    }

    /// The red channel, 0..=31.
    #[inline]
    pub const fn r5(self) -> u16 {
        self.0 >> 11
    }

    /// The green channel, 0..=63.
    #[inline]
    pub const fn g6(self) -> u16 {
        (self.0 >> 5) & 63
    }

    /// The blue channel, 0..=31.
    #[inline]
    pub const fn b5(self) -> u16 {
        self.0 & 31
    }
}

impl Texel for Rgb565 {
    #[inline]
    fn from_rgb8(r: u8, g: u8, b: u8) -> Self {
        Rgb565::from_rgb8(r, g, b)
    }

    #[inline]
    fn to_rgb8(self) -> [u8; 3] {
        Rgb565::to_rgb8(self)
    }
}

impl From<Rgb565> for u16 {
    fn from(t: Rgb565) -> u16 {
        t.0
    }
}

impl From<u16> for Rgb565 {
    fn from(v: u16) -> Rgb565 {
        Rgb565(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_all_values() {
        for v in 0..=u16::MAX {
            let t = Rgb565(v);
            let [r, g, b] = t.to_rgb8();
            assert_eq!(Rgb565::from_rgb8(r, g, b), t, "{v:#06x}");
        }
    }

    #[test]
    fn to_rgb8_rounds_to_nearest() {
        for c in 0..32u16 {
            let t = Rgb565::from_channels(c, 0, c);
            let exact = f64::from(c) * 255.0 / 31.0;
            assert!((f64::from(t.to_rgb8()[0]) - exact).abs() <= 0.5);
            assert_eq!(t.to_rgb8()[0], t.to_rgb8()[2]);
            let rep = i32::from((c << 3) | (c >> 2));
            assert!((i32::from(t.to_rgb8()[0]) - rep).abs() <= 1);
        }
        for c in 0..64u16 {
            let exact = f64::from(c) * 255.0 / 63.0;
            let g = Rgb565::from_channels(0, c, 0).to_rgb8()[1];
            assert!((f64::from(g) - exact).abs() <= 0.5);
        }
    }

    #[test]
    fn from_rgb8_rounds_to_nearest() {
        for x in 0..=255u8 {
            let t = Rgb565::from_rgb8(x, x, x);
            let exact5 = f64::from(x) * 31.0 / 255.0;
            let exact6 = f64::from(x) * 63.0 / 255.0;
            assert!((f64::from(t.r5()) - exact5).abs() <= 0.5);
            assert!((f64::from(t.g6()) - exact6).abs() <= 0.5);
            assert_eq!(t.r5(), t.b5());
        }
        assert_eq!(Rgb565::from_rgb8(0, 0, 0), Rgb565::BLACK);
        assert_eq!(Rgb565::from_rgb8(255, 255, 255), Rgb565::WHITE);
        assert_eq!(Rgb565::from_rgb8(255, 0, 0), Rgb565(0xF800));
        assert_eq!(Rgb565::from_rgb8(0, 255, 0), Rgb565(0x07E0));
        assert_eq!(Rgb565::from_rgb8(0, 0, 255), Rgb565(0x001F));
    }
}
