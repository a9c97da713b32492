//! Blending a lit surface into a cache slot: texture texel × bilinear light.
//!
//! # What a request names
//!
//! A polygon (piece) has a surface: a rectangle of texture space, at most
//! 256×256 texels at mip 0, lit by one [`IlluminationMap`] that covers the
//! whole surface from its own origin. A [`BlendRequest`] asks for a
//! `width × height` sub-rectangle of that surface at mip level `mip`:
//!
//! ```text
//!   illumination map origin (= surface origin)
//!   +-------------------------------------------+
//!   |        (light_u0, light_v0)               |
//!   |          +-------------+                  |   all coordinates in
//!   |          |  request    | height           |   texels at mip `mip`
//!   |          +-------------+                  |
//!   |              width                        |
//!   +-------------------------------------------+
//! ```
//!
//! - `(u0, v0)`: where the request's first texel is in the texture, in texels
//!   of level `mip`; any value, the texture wraps in both axes.
//! - `(light_u0, light_v0)`: where the same texel is relative to the
//!   illumination map's origin, in texels of level `mip`.
//!
//! Output texel `(u, v)` depends only on the texture texel `(u0 + u, v0 + v)`
//! and the light at `(light_u0 + u, light_v0 + v)`. So if a surface's texture
//! origin at mip `m` is `(su, sv)`, the sub-rectangle at `(x, y)` of that
//! surface is `u0 = su + x, v0 = sv + y, light_u0 = x, light_v0 = y`
//! ([`BlendRequest::sub_rect`] does this), and its texels are exactly those
//! the whole surface has there, at any mip.
//!
//! # The arithmetic (the specification, which [`blend_reference`] spells out)
//!
//! Let the map's ratio be `R = 2^r` (4 in the article) and the level `m`.
//! Light samples are widened (see [`crate::light`]) to `Y = round(raw · 2^(14−2r) / den)`
//! per channel, `den` being 15 for red and blue and 30 for green.
//!
//! - **`m < r`** (sample spacing `S = 2^(r−m)` texels, 4, 2, …): a texel at
//!   light position `(s, t)` has sample `i = s >> (r−m)`, fraction `fx = s mod S`
//!   (likewise `j`, `fy`) and the light
//!   `L = 2^(2m) · Σ weight · Y` over the four corners, the weights being
//!   `(S−fx)(S−fy)`, `fx(S−fy)`, `(S−fx)fy` and `fx·fy`. Corner indices are
//!   clamped to the grid.
//! - **`m ≥ r`** (spacing of one texel or less): there is nothing to
//!   interpolate, and the texel takes the sample at its corner,
//!   `(s · 2^(m−r), t · 2^(m−r))`, clamped: `L = 2^(2r) · Y`. Samples in
//!   between are skipped; the light is not filtered down.
//!
//! Either way `L` has 14 fractional bits (1.0 is 16384) and at most 16 bits in
//! all. Each channel of the texel is then `min(max, (c · L + 2^13) >> 14)`,
//! `max` being 31 or 63: rounded to nearest, over-bright clamped per channel.
//!
//! # The fast path
//!
//! [`blend`] computes the same integers without recomputing the bilinear sum
//! per texel: it interpolates each sample row along `u` once (by stepping
//! within each span of `S` texels, from the samples the
//! [`IlluminationMap`] keeps widened), steps the light down each band of `S`
//! rows by adding a per-column increment, and modulates up to four rows of a
//! band a pass (each channel multiplied where it lies in the texel, one
//! 16-bit multiply-high, rounding and clamp folded into a saturating add) in
//! a kernel that the compiler vectorises. All light values stay in 16 bits; the true value of every
//! intermediate fits, so wrapping arithmetic gives exactly the reference's
//! result. Tests compare the two texel for texel.
//!
//! The fast path is compiled several times for different CPU features (a
//! [`Kernel`] each); [`blend`] runs the widest one the CPU has every feature
//! of, and tests compare each one the test machine can run with the
//! reference.

mod fast;
mod reference;

use crate::format::Rgb565;
use crate::light::IlluminationMap;
use crate::texture::{MipLevel, Texture};

pub use fast::{Kernel, blend, blend_portable, blend_texels, blend_with_kernel};
pub use reference::{blend_reference, blend_texels_reference};

/// The largest width or height of a blended surface (the article's 256).
pub const MAX_SURFACE_SIZE: u32 = 256;

/// A surface rectangle to blend: which texture, light and mip level, where.
///
/// See the [module doc](self) for the coordinate frames.
#[derive(Debug, Clone, Copy)]
pub struct BlendRequest<'a> {
    /// The texture and its mip chain.
    pub texture: &'a Texture<Rgb565>,
    /// The illumination map of the polygon (piece) the surface belongs to.
    pub light: &'a IlluminationMap,
    /// The mip level, `0..texture.level_count()`.
    pub mip: u32,
    /// Texture column of the first texel, in texels at `mip` (wraps).
    pub u0: i32,
    /// Texture row of the first texel, in texels at `mip` (wraps).
    pub v0: i32,
    /// Width in texels, `1..=256`.
    pub width: u32,
    /// Height in texels, `1..=256`.
    pub height: u32,
    /// Column of the first texel relative to the illumination map's origin,
    /// in texels at `mip`.
    pub light_u0: i32,
    /// Row of the first texel relative to the illumination map's origin, in
    /// texels at `mip`.
    pub light_v0: i32,
}

impl<'a> BlendRequest<'a> {
    /// A whole surface at `mip`: its texture origin at that level is
    /// `(u0, v0)` and its size `width × height`.
    #[allow(clippy::too_many_arguments)]
    pub fn whole(
        texture: &'a Texture<Rgb565>,
        light: &'a IlluminationMap,
        mip: u32,
        u0: i32,
        v0: i32,
        width: u32,
        height: u32,
    ) -> Self {
        Self::sub_rect(texture, light, mip, (u0, v0), (0, 0), width, height)
    }

    /// The sub-rectangle at `(x, y)` (texels at `mip`, from the surface's
    /// origin) of a surface whose texture origin at `mip` is `surface_origin`.
    pub fn sub_rect(
        texture: &'a Texture<Rgb565>,
        light: &'a IlluminationMap,
        mip: u32,
        surface_origin: (i32, i32),
        (x, y): (i32, i32),
        width: u32,
        height: u32,
    ) -> Self {
        BlendRequest {
            texture,
            light,
            mip,
            u0: surface_origin.0.wrapping_add(x),
            v0: surface_origin.1.wrapping_add(y),
            width,
            height,
            light_u0: x,
            light_v0: y,
        }
    }
}

/// Why a blend request was refused (nothing was written).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BlendError {
    /// Width or height outside `1..=256`.
    #[error("surface size {width}x{height} is outside 1x1..=256x256")]
    BadSize {
        /// The width asked for.
        width: u32,
        /// The height asked for.
        height: u32,
    },
    /// The texture has no such mip level.
    #[error("mip level {mip} does not exist: the texture has {levels} levels")]
    NoSuchMip {
        /// The level asked for.
        mip: u32,
        /// The levels the texture has.
        levels: usize,
    },
    /// The stride is smaller than the width.
    #[error("stride {stride} is smaller than the surface width {width}")]
    StrideTooSmall {
        /// The stride given.
        stride: usize,
        /// The width asked for.
        width: u32,
    },
    /// The destination slice is too short for `(height - 1) * stride + width`.
    #[error("destination holds {actual} texels, but the surface needs {needed}")]
    DstTooShort {
        /// The texels needed.
        needed: usize,
        /// The texels given.
        actual: usize,
    },
    /// [`blend_with_kernel`] was asked for a kernel this CPU cannot run.
    #[error("the {kernel} blend kernel needs CPU features this machine lacks")]
    UnsupportedKernel {
        /// The kernel's name.
        kernel: &'static str,
    },
}

/// Checks a request against its destination and returns the mip level.
fn validate<'a>(
    req: &BlendRequest<'a>,
    dst_len: usize,
    stride: usize,
) -> Result<&'a MipLevel<Rgb565>, BlendError> {
    check_size(req)?;
    let level = req
        .texture
        .level(req.mip as usize)
        .ok_or(BlendError::NoSuchMip {
            mip: req.mip,
            levels: req.texture.level_count(),
        })?;
    check_dst(req, dst_len, stride)?;
    Ok(level)
}

/// Checks a request whose texels come from a level of their own
/// ([`blend_texels`]): its size and destination (its texture's levels are
/// not read).
fn validate_texels(
    req: &BlendRequest<'_>,
    dst_len: usize,
    stride: usize,
) -> Result<(), BlendError> {
    check_size(req)?;
    check_dst(req, dst_len, stride)
}

/// The request's size is a surface's.
fn check_size(req: &BlendRequest<'_>) -> Result<(), BlendError> {
    let (w, h) = (req.width, req.height);
    if !(1..=MAX_SURFACE_SIZE).contains(&w) || !(1..=MAX_SURFACE_SIZE).contains(&h) {
        return Err(BlendError::BadSize {
            width: w,
            height: h,
        });
    }
    Ok(())
}

/// The destination holds the request.
fn check_dst(req: &BlendRequest<'_>, dst_len: usize, stride: usize) -> Result<(), BlendError> {
    let (w, h) = (req.width, req.height);
    if stride < w as usize {
        return Err(BlendError::StrideTooSmall { stride, width: w });
    }
    let needed = (h as usize - 1) * stride + w as usize;
    if dst_len < needed {
        return Err(BlendError::DstTooShort {
            needed,
            actual: dst_len,
        });
    }
    Ok(())
}

/// One channel of a texel times a light with 14 fractional bits, rounded and
/// clamped to `max`.
#[inline(always)]
fn modulate_channel(c: u16, light: u16, max: u16) -> u16 {
    let v = ((u32::from(c) * u32::from(light) + (1 << 13)) >> 14) as u16;
    v.min(max)
}

#[cfg(test)]
mod tests;
