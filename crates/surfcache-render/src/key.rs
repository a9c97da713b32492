//! The cache key of a surface: everything that decides its texels.
//!
//! A cached surface's texels are `texture × light` over a rectangle of the
//! piece's texel space at one mip level. The texture, the illumination map
//! and the piece's texel origin follow from the piece; what changes with
//! time (the frame of an animated texture, a scrolled stage's phase, a
//! dynamic light on it) is its **variant** ([`crate::change`]). So the key
//! names
//!
//! - the **variant** (8 bits): 0 for the still surface, the same key as
//!   before variants existed, so a scene without anything that changes
//!   makes the same keys and the same trace;
//! - the **piece** (20 bits: 1 048 576 pieces, the preparation's own
//!   limit, [`surfcache_world::PrepareLimits`]; a scene with more is
//!   refused by the renderer),
//! - the **mip level** (4 bits: textures have at most 13 levels),
//! - the **rectangle** inside the piece's rectangle at that level: its
//!   offset `(x, y)` and size `w × h` (8 bits each; a piece is at most
//!   256 × 256 at mip 0, so its rectangle at any level fits).
//!
//! packed without loss into one `u64`, which is also the trace's key:
//!
//! ```text
//!  63     56 55      36 35  32 31    24 23    16 15     8 7      0
//!  ┌────────┬──────────┬──────┬────────┬────────┬────────┬────────┐
//!  │variant │  piece   │ mip  │   x    │   y    │ w − 1  │ h − 1  │
//!  └────────┴──────────┴──────┴────────┴────────┴────────┴────────┘
//! ```
//!
//! The renderer requests the whole rectangle a piece covers at its level
//! (`x = y = 0`): a rectangle clipped to the part on screen would change
//! with every step of the camera and never hit. The fields are in the key all
//! the same, so that a renderer caching sub-rectangles cannot confuse two.

use std::fmt;

/// Pieces a key can name: `0..MAX_PIECES`.
pub const MAX_PIECES: u32 = 1 << 20;

/// Variants of a surface a key can name: `0..MAX_VARIANTS` (0: still).
pub const MAX_VARIANTS: u32 = 1 << 8;

/// Mip levels a key can name: `0..MAX_MIPS`.
pub const MAX_MIPS: u32 = 16;

/// A rectangle of a piece's surface at one mip level, in texels of that
/// level from the piece's origin there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SurfaceRect {
    /// Left column, `0..=255`.
    pub x: u16,
    /// Top row, `0..=255`.
    pub y: u16,
    /// Width, `1..=256`.
    pub width: u16,
    /// Height, `1..=256`.
    pub height: u16,
}

/// One surface: a rectangle of one piece at one mip level. Packs into a
/// `u64` (see the [module doc](self)); its `Hash` is that of the `u64`, so a
/// cache keyed by it and a cache keyed by [`SurfaceKey::to_u64`] behave the
/// same way.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(transparent)]
pub struct SurfaceKey(u64);

impl SurfaceKey {
    /// The key of `rect` of `piece` at `mip`, still (variant 0), or `None`
    /// if a field is out of range.
    pub fn new(piece: u32, mip: u32, rect: SurfaceRect) -> Option<SurfaceKey> {
        SurfaceKey::with_variant(piece, mip, rect, 0)
    }

    /// The key of `rect` of `piece` at `mip` in `variant` ([`crate::change`]),
    /// or `None` if a field is out of range.
    pub fn with_variant(
        piece: u32,
        mip: u32,
        rect: SurfaceRect,
        variant: u8,
    ) -> Option<SurfaceKey> {
        let ok = piece < MAX_PIECES
            && mip < MAX_MIPS
            && rect.x <= 255
            && rect.y <= 255
            && (1..=256).contains(&rect.width)
            && (1..=256).contains(&rect.height);
        ok.then(|| {
            SurfaceKey(
                (u64::from(variant) << 56)
                    | (u64::from(piece) << 36)
                    | (u64::from(mip) << 32)
                    | (u64::from(rect.x) << 24)
                    | (u64::from(rect.y) << 16)
                    | (u64::from(rect.width - 1) << 8)
                    | u64::from(rect.height - 1),
            )
        })
    }

    /// The key a `u64` packs (every `u64` is a valid key).
    pub const fn from_u64(v: u64) -> SurfaceKey {
        SurfaceKey(v)
    }

    /// The packed form: the trace's key.
    pub const fn to_u64(self) -> u64 {
        self.0
    }

    /// The piece.
    pub const fn piece(self) -> u32 {
        ((self.0 >> 36) & (MAX_PIECES as u64 - 1)) as u32
    }

    /// The variant (0: the still surface).
    pub const fn variant(self) -> u8 {
        (self.0 >> 56) as u8
    }

    /// The same surface, still (variant 0).
    pub const fn still(self) -> SurfaceKey {
        SurfaceKey(self.0 & ((1 << 56) - 1))
    }

    /// The mip level.
    pub const fn mip(self) -> u32 {
        ((self.0 >> 32) & 0xf) as u32
    }

    /// The rectangle.
    pub const fn rect(self) -> SurfaceRect {
        SurfaceRect {
            x: ((self.0 >> 24) & 0xff) as u16,
            y: ((self.0 >> 16) & 0xff) as u16,
            width: ((self.0 >> 8) & 0xff) as u16 + 1,
            height: (self.0 & 0xff) as u16 + 1,
        }
    }
}

impl fmt::Debug for SurfaceKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.rect();
        write!(
            f,
            "SurfaceKey(piece {}, variant {}, mip {}, {}x{} at {},{})",
            self.piece(),
            self.variant(),
            self.mip(),
            r.width,
            r.height,
            r.x,
            r.y
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hash::{BuildHasher, BuildHasherDefault, DefaultHasher};

    #[test]
    fn round_trip_and_ranges() {
        let rect = SurfaceRect {
            x: 255,
            y: 7,
            width: 256,
            height: 1,
        };
        let k = SurfaceKey::new(MAX_PIECES - 1, 15, rect).unwrap();
        assert_eq!(k.piece(), MAX_PIECES - 1);
        assert_eq!(k.mip(), 15);
        assert_eq!(k.rect(), rect);
        assert_eq!(SurfaceKey::from_u64(k.to_u64()), k);
        assert_eq!(k.variant(), 0);
        let v = SurfaceKey::with_variant(MAX_PIECES - 1, 15, rect, 255).unwrap();
        assert_eq!(
            (v.piece(), v.mip(), v.rect(), v.variant()),
            (MAX_PIECES - 1, 15, rect, 255)
        );
        assert_eq!(v.still(), k);
        // Variant 0 is the key of before variants: piece at bit 36.
        let old =
            (u64::from(MAX_PIECES - 1) << 36) | (15 << 32) | (255 << 24) | (7 << 16) | (255 << 8);
        assert_eq!(k.to_u64(), old);
        assert!(SurfaceKey::new(MAX_PIECES, 0, rect).is_none());
        assert!(SurfaceKey::new(0, 16, rect).is_none());
        assert!(SurfaceKey::new(0, 0, SurfaceRect { width: 0, ..rect }).is_none());
        assert!(
            SurfaceKey::new(
                0,
                0,
                SurfaceRect {
                    height: 257,
                    ..rect
                }
            )
            .is_none()
        );
    }

    #[test]
    fn distinct_fields_give_distinct_keys() {
        let r = SurfaceRect {
            x: 0,
            y: 0,
            width: 10,
            height: 20,
        };
        let a = SurfaceKey::new(5, 1, r).unwrap();
        assert_ne!(a, SurfaceKey::new(5, 2, r).unwrap());
        assert_ne!(a, SurfaceKey::new(6, 1, r).unwrap());
        assert_ne!(a, SurfaceKey::new(5, 1, SurfaceRect { x: 1, ..r }).unwrap());
        assert_ne!(
            a,
            SurfaceKey::new(5, 1, SurfaceRect { width: 11, ..r }).unwrap()
        );
    }

    #[test]
    fn hashes_like_its_u64() {
        let h = BuildHasherDefault::<DefaultHasher>::default();
        let k = SurfaceKey::from_u64(0x1234_5678_9abc_def0);
        assert_eq!(h.hash_one(k), h.hash_one(k.to_u64()));
    }
}
