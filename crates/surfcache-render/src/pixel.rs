//! The pixels a frame can be drawn in: the cache's RGB565, or a window's
//! 32-bit `0x00RRGGBB`.
//!
//! The texturing pass (and the sky's) writes each pixel through
//! [`FramePixel::from_rgb565`] as it samples the texel, so a caller that
//! shows the frame in a window of 32-bit pixels
//! ([`Renderer::render_into`](crate::Renderer::render_into) with `u32`)
//! gets them without a conversion pass over the frame afterwards. Both
//! kinds are the same picture: the `u32` pixel is exactly
//! [`Rgb565::to_rgb8`] of the RGB565 one, packed as `0x00RRGGBB`, which is
//! what `surfcache run` writes to its PNG files.

use surfcache_texels::Rgb565;

/// A pixel the renderer can write.
///
/// - [`Rgb565`]: the texel itself, as [`Renderer::render`](crate::Renderer::render)
///   writes into a [`Frame`](crate::Frame);
/// - `u32`: `0x00RRGGBB` (red in bits 23..16, green 15..8, blue 7..0, the
///   top byte 0), the layout of a window's pixels (softbuffer's, X11's
///   24-bit visuals): [`xrgb8888`], through a table of all 65 536 colours
///   (256 KiB, one load a pixel).
///
/// Sealed: the passes are written for these two.
pub trait FramePixel: Copy + Send + Sync + sealed::Sealed + 'static {
    /// The pixel showing colour `c`.
    fn from_rgb565(c: Rgb565) -> Self;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for surfcache_texels::Rgb565 {}
    impl Sealed for u32 {}
}

impl FramePixel for Rgb565 {
    #[inline(always)]
    fn from_rgb565(c: Rgb565) -> Rgb565 {
        c
    }
}

impl FramePixel for u32 {
    #[inline(always)]
    fn from_rgb565(c: Rgb565) -> u32 {
        XRGB8888[usize::from(c.0)]
    }
}

/// `c` as `0x00RRGGBB`: [`Rgb565::to_rgb8`], packed.
#[inline]
pub fn xrgb8888(c: Rgb565) -> u32 {
    XRGB8888[usize::from(c.0)]
}

const fn pack(c: Rgb565) -> u32 {
    let [r, g, b] = c.to_rgb8();
    ((r as u32) << 16) | ((g as u32) << 8) | b as u32
}

/// Every colour's `0x00RRGGBB`, built when the crate is compiled.
static XRGB8888: [u32; 1 << 16] = {
    let mut table = [0u32; 1 << 16];
    let mut v = 0;
    while v < table.len() {
        table[v] = pack(Rgb565(v as u16));
        v += 1;
    }
    table
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_colour_is_to_rgb8_packed() {
        for v in 0..=u16::MAX {
            let c = Rgb565(v);
            let [r, g, b] = c.to_rgb8();
            let want = (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b);
            assert_eq!(xrgb8888(c), want, "{v:#06x}");
            assert_eq!(u32::from_rgb565(c), want, "{v:#06x}");
            assert_eq!(Rgb565::from_rgb565(c), c);
        }
        assert_eq!(xrgb8888(Rgb565::WHITE), 0x00ff_ffff);
        assert_eq!(xrgb8888(Rgb565::BLACK), 0);
    }
}
