//! Textures from PNG, JPEG and TGA bytes (cargo feature `decode`).
//!
//! Decoding is done by the `image` crate with limits set before it reads any
//! pixel: no side above [`MAX_TEXTURE_SIZE`] and at most
//! [`DECODE_BYTE_BUDGET`] bytes allocated, so a file that declares a huge
//! image is refused from its header. Alpha is dropped; 16-bit and grey
//! images are converted to 8-bit RGB first.

use std::io::Cursor;

use crate::format::Texel;
use crate::texture::{MAX_TEXTURE_SIZE, Texture, TextureError};

/// The most bytes the decoder may allocate for one image: room for a
/// 4096×4096 image of 16-bit RGBA plus the decoder's own buffers.
pub const DECODE_BYTE_BUDGET: u64 = 160 << 20;

/// A file format that textures come in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// PNG.
    Png,
    /// JPEG (baseline and progressive).
    Jpeg,
    /// Truevision TGA (which has no signature: name it when decoding).
    Tga,
}

impl ImageFormat {
    /// The format of a file extension (`"png"`, `"jpg"`, `"jpeg"`, `"tga"`,
    /// any case), if it is one of ours.
    pub fn from_extension(ext: &str) -> Option<ImageFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "png" => Some(ImageFormat::Png),
            "jpg" | "jpeg" => Some(ImageFormat::Jpeg),
            "tga" => Some(ImageFormat::Tga),
            _ => None,
        }
    }

    fn to_image(self) -> image::ImageFormat {
        match self {
            ImageFormat::Png => image::ImageFormat::Png,
            ImageFormat::Jpeg => image::ImageFormat::Jpeg,
            ImageFormat::Tga => image::ImageFormat::Tga,
        }
    }
}

/// Why image bytes could not become a texture.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// The bytes start with no signature we know (PNG, JPEG); TGA files must
    /// be decoded with [`ImageFormat::Tga`] named.
    #[error("unknown image format (not PNG or JPEG; name TGA explicitly)")]
    UnknownFormat,
    /// The file is damaged or truncated.
    #[error("malformed {format:?} image: {message}")]
    Malformed {
        /// The format it was read as.
        format: Option<ImageFormat>,
        /// What the decoder said.
        message: String,
    },
    /// The file uses a feature of its format that the decoder does not read.
    #[error("unsupported image: {message}")]
    Unsupported {
        /// What the decoder said.
        message: String,
    },
    /// The image is larger than the limits (checked from its header).
    #[error(
        "image exceeds the limits ({MAX_TEXTURE_SIZE}x{MAX_TEXTURE_SIZE}, {DECODE_BYTE_BUDGET} bytes): {message}"
    )]
    TooLarge {
        /// What the decoder said.
        message: String,
    },
    /// The decoded image is not a valid texture (for example a zero side).
    #[error(transparent)]
    Texture(#[from] TextureError),
}

/// An `image` reader over bytes in memory.
type Reader<'a> = image::ImageReader<Cursor<&'a [u8]>>;

/// A reader of `bytes` with the format named or guessed, and the limits set.
fn reader(
    bytes: &[u8],
    format: Option<ImageFormat>,
) -> Result<(Reader<'_>, ImageFormat), DecodeError> {
    let format = match format {
        Some(f) => f,
        None => match image::guess_format(bytes) {
            Ok(image::ImageFormat::Png) => ImageFormat::Png,
            Ok(image::ImageFormat::Jpeg) => ImageFormat::Jpeg,
            _ => return Err(DecodeError::UnknownFormat),
        },
    };
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format.to_image());
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIZE);
    limits.max_image_height = Some(MAX_TEXTURE_SIZE);
    limits.max_alloc = Some(DECODE_BYTE_BUDGET);
    reader.limits(limits);
    Ok((reader, format))
}

/// The width and height an image's header declares, checked against the
/// limits and the texture size rules, without decoding a pixel (how a
/// scene is laid out before any texture is decoded).
///
/// With `format` `None` the format is guessed from the signature (PNG, JPEG).
pub fn image_size(bytes: &[u8], format: Option<ImageFormat>) -> Result<(u32, u32), DecodeError> {
    let (reader, format) = reader(bytes, format)?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| from_image_error(e, Some(format)))?;
    crate::texture::check_texture_size(w, h)?;
    Ok((w, h))
}

/// Decodes image bytes to 8-bit RGB: `(width, height, rgb)`.
///
/// With `format` `None` the format is guessed from the signature (PNG, JPEG).
pub fn decode_rgb8(
    bytes: &[u8],
    format: Option<ImageFormat>,
) -> Result<(u32, u32, Vec<u8>), DecodeError> {
    let (reader, format) = reader(bytes, format)?;
    let image = reader
        .decode()
        .map_err(|e| from_image_error(e, Some(format)))?;
    let rgb = image.into_rgb8();
    let (w, h) = rgb.dimensions();
    crate::texture::check_texture_size(w, h)?;
    Ok((w, h, rgb.into_raw()))
}

fn from_image_error(e: image::ImageError, format: Option<ImageFormat>) -> DecodeError {
    use image::ImageError as E;
    match e {
        E::Limits(l) => DecodeError::TooLarge {
            message: l.to_string(),
        },
        E::Unsupported(u) => DecodeError::Unsupported {
            message: u.to_string(),
        },
        E::Decoding(d) => DecodeError::Malformed {
            format,
            message: d.to_string(),
        },
        // Reading from memory only fails when the data ends early.
        E::IoError(io) => DecodeError::Malformed {
            format,
            message: io.to_string(),
        },
        other => DecodeError::Malformed {
            format,
            message: other.to_string(),
        },
    }
}

impl<T: Texel> Texture<T> {
    /// Decodes a PNG or JPEG (guessed from its signature) into a texture
    /// with its mip chain. For TGA use [`decode_as`](Self::decode_as).
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let (w, h, rgb) = decode_rgb8(bytes, None)?;
        Ok(Texture::from_rgb8(w, h, &rgb)?)
    }

    /// Decodes bytes of a named format into a texture with its mip chain.
    pub fn decode_as(bytes: &[u8], format: ImageFormat) -> Result<Self, DecodeError> {
        let (w, h, rgb) = decode_rgb8(bytes, Some(format))?;
        Ok(Texture::from_rgb8(w, h, &rgb)?)
    }
}
