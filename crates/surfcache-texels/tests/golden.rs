//! Golden image: a fixed procedural texture and illumination map, blended at
//! mips 0, 1 and 2 into one 256-texel-wide cache page, compared exactly with
//! `tests/images/blend/golden.png`.
//!
//! To regenerate after an intended change: `SURFCACHE_BLESS=1 cargo test -p
//! surfcache-texels --test golden`, then look at the image before committing.
//! Without `SURFCACHE_BLESS` a missing picture fails the test.

use std::path::PathBuf;

use surfcache_texels::{
    BlendRequest, IlluminationMap, LightSample, Rgb565, Texture, blend, blend_reference,
    light_grid_size,
};

const PAGE_W: usize = 256;
const PAGE_H: usize = 128 + 64 + 32;

/// 37×29 (odd on purpose): a checker of two colours with a diagonal stripe
/// and a white frame, so wrapping and mip filtering are visible.
fn texture() -> Texture<Rgb565> {
    Texture::from_fn(37, 29, |x, y| {
        if x == 0 || y == 0 {
            [255, 255, 255]
        } else if (x + y) % 12 < 2 {
            [40, 40, 200]
        } else if ((x / 6) + (y / 6)) % 2 == 0 {
            [200, 160, 90]
        } else {
            [90, 130, 70]
        }
    })
    .unwrap()
}

/// Light for a 192×128 surface: a red over-bright spot (up to 2.0), a blue
/// one, and a dim grey floor; exactly 1.0 in the top-left corner sample.
fn light() -> IlluminationMap {
    let (gw, gh) = light_grid_size(192, 128, 4);
    let mut samples = Vec::new();
    for j in 0..gh {
        for i in 0..gw {
            let spot = |cx: f32, cy: f32, r: f32| {
                let d = ((i as f32 - cx).powi(2) + (j as f32 - cy).powi(2)).sqrt() / r;
                (1.0 - d).max(0.0)
            };
            let a = spot(14.0, 12.0, 14.0);
            let b = spot(38.0, 22.0, 12.0);
            let s = if i == 0 && j == 0 {
                LightSample::ONE
            } else {
                LightSample::from_rgb_f32(0.3 + 1.7 * a, 0.3 + 0.8 * a + 0.5 * b, 0.3 + 1.7 * b)
            };
            samples.push(s);
        }
    }
    IlluminationMap::new(gw, gh, samples).unwrap()
}

fn render() -> Vec<Rgb565> {
    let tex = texture();
    let light = light();
    let mut page = vec![Rgb565::BLACK; PAGE_W * PAGE_H];
    let mut row = 0;
    for mip in 0..3u32 {
        let (w, h) = (192 >> mip, 128 >> mip);
        let req = BlendRequest::whole(&tex, &light, mip, 5 >> mip, 3 >> mip, w, h);
        blend(&req, &mut page[row * PAGE_W..], PAGE_W).unwrap();
        // The reference agrees here too (the property tests cover the rest).
        let mut check = vec![Rgb565::BLACK; PAGE_W * h as usize];
        blend_reference(&req, &mut check, PAGE_W).unwrap();
        assert_eq!(&page[row * PAGE_W..(row + h as usize) * PAGE_W], &check[..]);
        row += h as usize;
    }
    page
}

fn to_rgb8(page: &[Rgb565]) -> Vec<u8> {
    page.iter().flat_map(|t| t.to_rgb8()).collect()
}

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/images/blend/golden.png")
}

fn write_png(path: &PathBuf, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), PAGE_W as u32, PAGE_H as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(rgb).unwrap();
}

fn read_png(path: &PathBuf) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn golden_image() {
    let rgb = to_rgb8(&render());
    let path = path();
    // Only an explicit bless writes the picture: a missing one fails, so
    // that a lost file cannot make the test compare the code with itself.
    if std::env::var_os("SURFCACHE_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        write_png(&path, &rgb);
        eprintln!("wrote {}: look at it, then commit it", path.display());
    }
    assert!(
        path.is_file(),
        "{} is missing: run with SURFCACHE_BLESS=1 to write it, look at it, commit it",
        path.display()
    );
    let (w, h, want) = read_png(&path);
    assert_eq!((w as usize, h as usize), (PAGE_W, PAGE_H));
    let bad = rgb.chunks(3).zip(want.chunks(3)).position(|(a, b)| a != b);
    if let Some(i) = bad {
        panic!(
            "blended page differs from {} at ({}, {}): {:?} vs {:?}",
            path.display(),
            i % PAGE_W,
            i / PAGE_W,
            &rgb[i * 3..i * 3 + 3],
            &want[i * 3..i * 3 + 3]
        );
    }
}

#[test]
fn light_of_one_corner_keeps_the_texel() {
    // The first texel sits exactly on the sample of 1.0.
    let page = render();
    assert_eq!(page[0], texture().level(0).unwrap().texel_wrapped(5, 3));
}
