//! Texels for the KAGE surface cache: the pixels that go into cache slots.
//!
//! The article caches surfaces because "the blending process is not a fast
//! process, especially for true-color illumination maps". This crate is that
//! blending process and what it reads:
//!
//! - [`format`](mod@format): the texel format, [`Rgb565`];
//! - [`texture`]: a [`Texture`] and its mip chain (2×2 box filter, any size);
//! - [`light`]: an [`IlluminationMap`] of 16-bit colour [`LightSample`]s with
//!   over-bright, one per polygon, at a quarter of the surface resolution;
//! - [`blend`](mod@blend): [`blend()`] (fast) and [`blend_reference`] (the
//!   specification) write `texture × bilinear light` into a slot with a stride;
//! - [`cpu`]: the instruction sets code is compiled for, chosen at run
//!   time ([`multiversion!`]), and the `portable` build without them;
//! - [`mip`]: [`select_mip`], the exact mip level for a polygon;
//! - [`measure`]: the blending benchmark behind `surfcache bench blend`;
//! - `decode` (cargo feature `decode`): textures from PNG, JPEG and TGA bytes.
//!
//! ```
//! use surfcache_texels::{blend, BlendRequest, IlluminationMap, LightSample, Rgb565, Texture};
//!
//! let texture = Texture::<Rgb565>::from_fn(28, 28, |x, y| [(x * 9) as u8, (y * 9) as u8, 128])?;
//! let light = IlluminationMap::uniform(4, 64, 32, LightSample::ONE)?;
//! let mut slot = vec![Rgb565::BLACK; 256 * 32]; // a cache page 256 texels wide
//! blend(&BlendRequest::whole(&texture, &light, 0, 0, 0, 64, 32), &mut slot, 256)?;
//! // A light of 1.0 leaves texels unchanged; the texture wraps every 28 texels.
//! assert_eq!(slot[3 * 256 + 30], texture.level(0).unwrap().texel_wrapped(30, 3));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(unsafe_code)]

pub mod blend;
pub mod cpu;
#[cfg(feature = "decode")]
pub mod decode;
pub mod format;
pub mod light;
pub mod measure;
pub mod mip;
pub mod texture;

pub use blend::{
    BlendError, BlendRequest, Kernel, MAX_SURFACE_SIZE, blend, blend_portable, blend_reference,
    blend_texels, blend_texels_reference, blend_with_kernel,
};
pub use format::{Rgb565, Texel};
pub use light::{DEFAULT_LIGHT_RATIO, IlluminationMap, LightError, LightSample, light_grid_size};
pub use mip::{MipChoice, MipParams, select_mip};
pub use texture::{MAX_TEXTURE_SIZE, MipChain, MipLevel, Texture, TextureError};
