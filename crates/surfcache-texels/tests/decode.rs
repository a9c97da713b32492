//! Decoding textures from PNG, JPEG and TGA bytes (feature `decode`).
#![cfg(feature = "decode")]

use surfcache_texels::Rgb565;
use surfcache_texels::Texture;
use surfcache_texels::decode::{DecodeError, ImageFormat, decode_rgb8};

fn png_bytes(w: u32, h: u32, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgb).unwrap();
    out
}

/// An uncompressed true-colour TGA, top-left origin, BGR.
fn tga_bytes(w: u16, h: u16, rgb: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    out.extend_from_slice(&w.to_le_bytes());
    out.extend_from_slice(&h.to_le_bytes());
    out.push(24);
    out.push(0x20); // top-left origin
    for p in rgb.chunks(3) {
        out.extend_from_slice(&[p[2], p[1], p[0]]);
    }
    out
}

const RGB: [u8; 18] = [
    255, 0, 0, 0, 255, 0, 0, 0, 255, //
    10, 20, 30, 200, 100, 50, 255, 255, 255,
];

#[test]
fn png_round_trip() {
    let bytes = png_bytes(3, 2, &RGB);
    assert_eq!(decode_rgb8(&bytes, None).unwrap(), (3, 2, RGB.to_vec()));
    let t = Texture::<Rgb565>::decode(&bytes).unwrap();
    assert_eq!((t.width(), t.height(), t.level_count()), (3, 2, 3));
    assert_eq!(t.level(0).unwrap().texels()[0], Rgb565(0xF800));
}

#[test]
fn tga_by_name() {
    let bytes = tga_bytes(3, 2, &RGB);
    assert_eq!(
        decode_rgb8(&bytes, Some(ImageFormat::Tga)).unwrap(),
        (3, 2, RGB.to_vec())
    );
    assert_eq!(
        Texture::<Rgb565>::decode(&bytes),
        Err(DecodeError::UnknownFormat)
    );
    let t = Texture::<Rgb565>::decode_as(&bytes, ImageFormat::Tga).unwrap();
    assert_eq!(t.level(0).unwrap().texels()[5], Rgb565::WHITE);
}

#[test]
fn jpeg_decodes() {
    let rgb: Vec<u8> = (0..16 * 8).flat_map(|_| [120u8, 60, 200]).collect();
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
        .encode(&rgb, 16, 8, image::ExtendedColorType::Rgb8)
        .unwrap();
    let (w, h, out) = decode_rgb8(&bytes, None).unwrap();
    assert_eq!((w, h), (16, 8));
    for (a, b) in out.iter().zip(&rgb) {
        assert!((i32::from(*a) - i32::from(*b)).abs() <= 4, "{a} vs {b}");
    }
}

#[test]
fn bad_bytes_are_typed_errors() {
    assert_eq!(decode_rgb8(b"", None), Err(DecodeError::UnknownFormat));
    assert_eq!(
        decode_rgb8(b"hello world", None),
        Err(DecodeError::UnknownFormat)
    );

    let bytes = png_bytes(3, 2, &RGB);
    let e = decode_rgb8(&bytes[..bytes.len() - 20], None).unwrap_err();
    assert!(matches!(e, DecodeError::Malformed { .. }), "{e:?}");
    assert!(!e.to_string().is_empty());

    let e = decode_rgb8(&tga_bytes(3, 2, &RGB)[..30], Some(ImageFormat::Tga)).unwrap_err();
    assert!(matches!(e, DecodeError::Malformed { .. }), "{e:?}");

    let e = decode_rgb8(b"\xFF\xD8\xFF\xE0 not really a jpeg", None).unwrap_err();
    assert!(
        matches!(
            e,
            DecodeError::Malformed { .. } | DecodeError::Unsupported { .. }
        ),
        "{e:?}"
    );
}

#[test]
fn huge_images_are_refused_from_the_header() {
    // 5000x1 is over the side limit; refused before the pixels are read.
    let bytes = png_bytes(5000, 1, &vec![0; 5000 * 3]);
    let e = decode_rgb8(&bytes, None).unwrap_err();
    assert!(matches!(e, DecodeError::TooLarge { .. }), "{e:?}");

    // A TGA header that claims 60000x60000 with no pixels after it.
    let mut tga = tga_bytes(1, 1, &[0, 0, 0]);
    tga[12..14].copy_from_slice(&60000u16.to_le_bytes());
    tga[14..16].copy_from_slice(&60000u16.to_le_bytes());
    let e = decode_rgb8(&tga, Some(ImageFormat::Tga)).unwrap_err();
    assert!(matches!(e, DecodeError::TooLarge { .. }), "{e:?}");
}

#[test]
fn extensions() {
    assert_eq!(ImageFormat::from_extension("JPG"), Some(ImageFormat::Jpeg));
    assert_eq!(ImageFormat::from_extension("tga"), Some(ImageFormat::Tga));
    assert_eq!(ImageFormat::from_extension("bmp"), None);
}

#[test]
fn sizes_come_from_the_header_with_the_same_limits() {
    use surfcache_texels::decode::image_size;
    assert_eq!(image_size(&png_bytes(3, 2, &RGB), None), Ok((3, 2)));
    let tga = tga_bytes(3, 2, &RGB);
    assert_eq!(image_size(&tga, Some(ImageFormat::Tga)), Ok((3, 2)));
    // A header alone is enough: the pixels are not read.
    assert_eq!(image_size(&tga[..18], Some(ImageFormat::Tga)), Ok((3, 2)));
    assert_eq!(image_size(&tga, None), Err(DecodeError::UnknownFormat));
    let mut huge = tga.clone();
    huge[12..14].copy_from_slice(&60000u16.to_le_bytes());
    let e = image_size(&huge, Some(ImageFormat::Tga)).unwrap_err();
    assert!(matches!(e, DecodeError::TooLarge { .. }), "{e:?}");
    let e = image_size(&png_bytes(3, 2, &RGB)[..10], None).unwrap_err();
    assert!(matches!(e, DecodeError::Malformed { .. }), "{e:?}");
}
