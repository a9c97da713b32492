//! The atlas a peer gets for a byte budget.
//!
//! A budget of `B` bytes of 16-bit texels is `B / 2` texels. The atlas is as
//! wide as the largest power of two whose square fits in that, and as tall
//! as the rest of the budget allows (between one and two times its width):
//! 2 MiB → 1024 × 1024, 8 MiB → 2048 × 2048, 16 MiB → 2048 × 4096,
//! 32 MiB → 4096 × 4096. Why this shape: GPU atlases are power-of-two
//! squares or 1:2 rectangles, shelf allocators want the shelves wide
//! compared with the 256-texel surfaces, and the whole budget (to within one
//! row) is used, so every peer has the bytes our cache has.

use std::fmt;

use surfcache_replay::PageRow;

/// The largest side either etagere or guillotiere accepts (etagere keeps
/// coordinates in `u16` and refuses `u16::MAX` itself).
pub const MAX_SIDE: u32 = u16::MAX as u32 - 1;

/// Width and height of an atlas in texels, both in `1..=MAX_SIDE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtlasSize {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// A budget no atlas of this crate can have.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SizeError {
    /// Less than one texel.
    TooSmall {
        /// The budget asked for.
        budget_bytes: usize,
    },
    /// A side would pass [`MAX_SIDE`].
    TooLarge {
        /// The budget asked for.
        budget_bytes: usize,
    },
}

impl fmt::Display for SizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SizeError::TooSmall { budget_bytes } => {
                write!(
                    f,
                    "a budget of {budget_bytes} bytes holds no 16-bit texel: give at least 2 bytes"
                )
            }
            SizeError::TooLarge { budget_bytes } => write!(
                f,
                "a budget of {budget_bytes} bytes needs an atlas side over {MAX_SIDE} texels, \
                 the limit of etagere and guillotiere: give at most {} MiB",
                (u64::from(MAX_SIDE / 2 + 1) * u64::from(MAX_SIDE) * 2) >> 20
            ),
        }
    }
}

impl std::error::Error for SizeError {}

impl AtlasSize {
    /// The atlas for `budget_bytes` of 16-bit texels (see the module doc).
    pub fn for_budget(budget_bytes: usize) -> Result<AtlasSize, SizeError> {
        let texels = budget_bytes as u64 / 2;
        if texels == 0 {
            return Err(SizeError::TooSmall { budget_bytes });
        }
        // Largest power of two w with w² ≤ texels.
        let mut width = 1u64;
        while (width * 2) * (width * 2) <= texels {
            width *= 2;
        }
        let height = texels / width;
        if width > u64::from(MAX_SIDE) || height > u64::from(MAX_SIDE) {
            return Err(SizeError::TooLarge { budget_bytes });
        }
        Ok(AtlasSize {
            width: width as u32,
            height: height as u32,
        })
    }

    /// Texels in the atlas.
    pub fn texels(self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// The atlas as the one page of the pages file.
    pub fn page(self) -> PageRow {
        PageRow {
            page: 0,
            y: 0,
            height: self.height,
            width: self.width,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_of_the_usual_budgets() {
        let mib = |m: usize| AtlasSize::for_budget(m << 20).unwrap();
        assert_eq!((mib(2).width, mib(2).height), (1024, 1024));
        assert_eq!((mib(8).width, mib(8).height), (2048, 2048));
        assert_eq!((mib(16).width, mib(16).height), (2048, 4096));
        assert_eq!((mib(32).width, mib(32).height), (4096, 4096));
        assert_eq!(mib(16).texels(), 8 << 20);
    }

    #[test]
    fn odd_budgets_use_all_but_one_row() {
        let s = AtlasSize::for_budget(3 << 20).unwrap();
        assert_eq!(s.width, 1024);
        assert!((3 << 19) - s.texels() < u64::from(s.width));
    }

    #[test]
    fn budgets_out_of_range_are_errors() {
        assert!(matches!(
            AtlasSize::for_budget(1),
            Err(SizeError::TooSmall { .. })
        ));
        assert_eq!(
            AtlasSize::for_budget(2).unwrap(),
            AtlasSize {
                width: 1,
                height: 1
            }
        );
        assert!(matches!(
            AtlasSize::for_budget(4096 << 20),
            Err(SizeError::TooLarge { .. })
        ));
        assert!(AtlasSize::for_budget(2048 << 20).is_ok());
    }
}
