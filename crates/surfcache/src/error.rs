//! Errors of insertion.

use std::fmt;

/// Why a surface could not be placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum InsertError {
    /// The surface is zero texels wide or tall.
    ZeroSize {
        /// Requested width.
        width: u16,
        /// Requested height.
        height: u16,
    },
    /// The surface is larger than the cache's largest surface.
    TooLarge {
        /// Requested width.
        width: u16,
        /// Requested height.
        height: u16,
        /// The largest width and height the cache takes.
        max: (u16, u16),
    },
    /// Nothing can be evicted to make room: every surface that could be
    /// thrown out was used in the current frame (or no page is tall enough).
    /// The caller decides what to do (a coarser mip, an uncached path).
    NoRoom,
}

impl fmt::Display for InsertError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            InsertError::ZeroSize { width, height } => {
                write!(f, "a surface of {width}x{height} texels has no area")
            }
            InsertError::TooLarge { width, height, max } => write!(
                f,
                "a surface of {width}x{height} texels is larger than the {}x{} the cache takes; split the polygon",
                max.0, max.1
            ),
            InsertError::NoRoom => {
                f.write_str("no room: every surface that could be evicted is in use this frame")
            }
        }
    }
}

impl std::error::Error for InsertError {}
