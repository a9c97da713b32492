use super::*;
use crate::light::{LightSample, light_grid_size};

fn gradient(w: u32, h: u32) -> Texture<Rgb565> {
    Texture::from_fn(w, h, |x, y| {
        [
            (x * 37 % 256) as u8,
            (y * 23 % 256) as u8,
            ((x + y) * 11 % 256) as u8,
        ]
    })
    .unwrap()
}

/// `n` light samples that vary from texel to texel, blue stepped by
/// `blue_step`.
fn varied_light(n: u32, blue_step: u32) -> Vec<LightSample> {
    (0..n)
        .map(|i| {
            LightSample::from_raw(
                (i * 7 % 32) as u16,
                (i * 13 % 64) as u16,
                (i * blue_step % 32) as u16,
            )
        })
        .collect()
}

fn both(req: &BlendRequest<'_>, stride: usize) -> Vec<Rgb565> {
    let len = (req.height as usize - 1) * stride + req.width as usize;
    let mut a = vec![Rgb565(0xDEAD); len];
    let mut b = vec![Rgb565(0xDEAD); len];
    blend(req, &mut a, stride).unwrap();
    blend_reference(req, &mut b, stride).unwrap();
    assert_eq!(a, b, "fast and reference differ for {req:?}");
    a
}

#[test]
fn light_of_one_copies_the_texture() {
    let tex = gradient(28, 19);
    for mip in 0..4 {
        let light = IlluminationMap::uniform(4, 256, 256, LightSample::ONE).unwrap();
        let req = BlendRequest::whole(&tex, &light, mip, -5, 7, 40, 30);
        let out = both(&req, 256);
        let level = tex.level(mip as usize).unwrap();
        for v in 0..30 {
            for u in 0..40 {
                assert_eq!(
                    out[v * 256 + u],
                    level.texel_wrapped(u as i64 - 5, v as i64 + 7)
                );
            }
        }
    }
}

#[test]
fn light_of_two_doubles_and_clamps() {
    let tex = Texture::from_fn(
        2,
        1,
        |x, _| if x == 0 { [64, 64, 64] } else { [200, 100, 40] },
    )
    .unwrap();
    let light = IlluminationMap::uniform(4, 8, 8, LightSample::TWO).unwrap();
    let out = both(&BlendRequest::whole(&tex, &light, 0, 0, 0, 2, 1), 2);
    let a = Rgb565::from_rgb8(64, 64, 64);
    assert_eq!(
        out[0],
        Rgb565::from_channels(a.r5() * 2, a.g6() * 2, a.b5() * 2)
    );
    let b = Rgb565::from_rgb8(200, 100, 40);
    assert_eq!(out[1], Rgb565::from_channels(31, b.g6() * 2, b.b5() * 2));
}

#[test]
fn bilinear_light_by_hand() {
    // A white texel row lit by samples 0 and 1.0 (red only) 4 texels apart:
    // the light at texel u is u/4, so red = round(31 · u / 4).
    let tex = Texture::from_fn(1, 1, |_, _| [255, 255, 255]).unwrap();
    let samples = vec![
        LightSample::from_raw(0, 0, 0),
        LightSample::from_raw(15, 0, 0),
        LightSample::from_raw(0, 0, 0),
        LightSample::from_raw(15, 0, 0),
    ];
    let light = IlluminationMap::new(2, 2, samples).unwrap();
    let out = both(&BlendRequest::whole(&tex, &light, 0, 0, 0, 6, 1), 6);
    let reds: Vec<u16> = out.iter().map(|t| t.r5()).collect();
    // 0, 7.75, 15.5, 23.25 rounded; past the last sample the light is clamped.
    assert_eq!(reds, [0, 8, 16, 23, 31, 31]);
    assert!(out.iter().all(|t| t.g6() == 0 && t.b5() == 0));
}

#[test]
fn sub_rectangles_match_the_whole_surface() {
    let tex = gradient(37, 29);
    let (gw, gh) = light_grid_size(200, 120, 4);
    let samples = varied_light(gw * gh, 3);
    let light = IlluminationMap::new(gw, gh, samples).unwrap();
    for mip in 0..5u32 {
        let (sw, sh) = (200u32.div_ceil(1 << mip), 120u32.div_ceil(1 << mip));
        let whole = both(&BlendRequest::whole(&tex, &light, mip, 11, -3, sw, sh), 256);
        let (x, y) = (sw as i32 / 3, sh as i32 / 2);
        let (w, h) = (sw - x as u32, sh - y as u32);
        let part = both(
            &BlendRequest::sub_rect(&tex, &light, mip, (11, -3), (x, y), w, h),
            256,
        );
        for v in 0..h as usize {
            for u in 0..w as usize {
                assert_eq!(
                    part[v * 256 + u],
                    whole[(v + y as usize) * 256 + u + x as usize],
                    "mip {mip} at ({u}, {v})"
                );
            }
        }
    }
}

#[test]
fn writes_only_inside_the_rectangle() {
    let tex = gradient(16, 16);
    let light = IlluminationMap::uniform(4, 64, 64, LightSample::ONE).unwrap();
    let mut dst = vec![Rgb565(0xBEEF); 10 * 20 + 5];
    let req = BlendRequest::whole(&tex, &light, 0, 0, 0, 5, 11);
    blend(&req, &mut dst, 20).unwrap();
    for (i, t) in dst.iter().enumerate() {
        let inside = i % 20 < 5;
        assert_eq!(*t == Rgb565(0xBEEF), !inside && t.0 == 0xBEEF, "index {i}");
        if !inside {
            assert_eq!(*t, Rgb565(0xBEEF));
        }
    }
}

#[test]
fn bad_requests_are_typed_errors() {
    let tex = gradient(8, 8);
    let light = IlluminationMap::uniform(4, 8, 8, LightSample::ONE).unwrap();
    let mut dst = vec![Rgb565(0); 256 * 256];
    let req = |mip, w, h| BlendRequest::whole(&tex, &light, mip, 0, 0, w, h);
    for f in [blend, blend_reference] {
        assert_eq!(
            f(&req(0, 0, 4), &mut dst, 256),
            Err(BlendError::BadSize {
                width: 0,
                height: 4
            })
        );
        assert_eq!(
            f(&req(0, 257, 4), &mut dst, 512),
            Err(BlendError::BadSize {
                width: 257,
                height: 4
            })
        );
        assert_eq!(
            f(&req(4, 1, 1), &mut dst, 256),
            Err(BlendError::NoSuchMip { mip: 4, levels: 4 })
        );
        assert_eq!(
            f(&req(0, 8, 8), &mut dst, 7),
            Err(BlendError::StrideTooSmall {
                stride: 7,
                width: 8
            })
        );
        assert_eq!(
            f(&req(0, 8, 8), &mut dst[..7 * 256 + 7], 256),
            Err(BlendError::DstTooShort {
                needed: 7 * 256 + 8,
                actual: 7 * 256 + 7
            })
        );
        // Exactly long enough is fine: the tail of an arena.
        assert_eq!(f(&req(0, 8, 8), &mut dst[..7 * 256 + 8], 256), Ok(()));
    }
}

#[test]
fn every_kernel_is_chosen_only_with_all_its_features() {
    // A CPU with every feature runs the widest kernel (where this build has
    // the x86 kernels at all).
    let all = |_: &str| true;
    let widest = if crate::cpu::SIMD {
        Kernel::Avx512
    } else {
        Kernel::Portable
    };
    assert_eq!(best_by(all), widest);
    assert_eq!(best_by(|_: &str| false), Kernel::Portable);
    // Take away any one feature a kernel was compiled with: that kernel is
    // never chosen (the AVX2-only CPU gets AVX2 code, not AVX-512).
    for k in Kernel::ALL {
        for missing in k.features() {
            let chosen = best_by(|f: &str| f != *missing);
            assert_ne!(chosen, k, "{k} chosen without {missing}");
            for f in chosen.features() {
                assert_ne!(f, missing, "{chosen} chosen without {missing}");
            }
        }
    }
    if crate::cpu::SIMD {
        let avx2_only = |f: &str| f == "avx2";
        assert_eq!(best_by(avx2_only), Kernel::Avx2);
    }
    // What this CPU gets is supported, and nothing wider is.
    let best = Kernel::best();
    assert!(best.is_supported());
    let at = Kernel::ALL.iter().position(|&k| k == best).unwrap();
    assert!(Kernel::ALL[..at].iter().all(|k| !k.is_supported()));
}

/// [`Kernel::best`] for a CPU whose features `has` reports.
fn best_by(has: impl Fn(&str) -> bool) -> Kernel {
    Kernel::ALL
        .into_iter()
        .find(|&k| crate::cpu::supported_by(k, &has))
        .unwrap_or(Kernel::Portable)
}

#[test]
fn every_supported_kernel_matches_the_reference() {
    let tex = gradient(37, 29);
    let (gw, gh) = light_grid_size(256, 256, 4);
    let samples = varied_light(gw * gh, 3);
    let light = IlluminationMap::new(gw, gh, samples).unwrap();
    let testable = Kernel::testable(&Kernel::ALL);
    let mut ran = Vec::new();
    for k in Kernel::ALL {
        let mut dst = vec![Rgb565(0); 256 * 256];
        if !testable.contains(&k) {
            let req = BlendRequest::whole(&tex, &light, 0, 0, 0, 4, 4);
            assert_eq!(
                blend_with_kernel(k, &req, &mut dst, 256),
                Err(BlendError::UnsupportedKernel { kernel: k.name() })
            );
            assert!(dst.iter().all(|&t| t == Rgb565(0)), "{k} wrote texels");
            continue;
        }
        ran.push(k);
        for mip in 0..5 {
            for (w, h) in [
                (256, 256),
                (1, 256),
                (256, 1),
                (17, 5),
                (3, 200),
                (4, 256),
                (2, 3),
                (5, 9),
            ] {
                let req = BlendRequest::whole(&tex, &light, mip, -7, 13, w, h);
                let mut want = vec![Rgb565(0); 256 * 256];
                dst.fill(Rgb565(0));
                blend_with_kernel(k, &req, &mut dst, 256).unwrap();
                blend_reference(&req, &mut want, 256).unwrap();
                assert!(dst == want, "{k} differs at mip {mip}, {w}x{h}");
            }
        }
    }
    eprintln!("kernels run on this CPU: {ran:?}");
    assert!(ran.contains(&Kernel::Portable));
}

#[test]
fn every_supported_kernel_matches_the_reference_on_slivers_at_every_ratio() {
    // The column path (at most 4 wide, taller than wide) and the row path
    // beside it, at every light ratio, with the light's origin before, on
    // and after the grid (clamped rows and columns), heights that are not a
    // multiple of the copy loops' four, and textures narrower and shorter
    // than the request (wrapping down a column).
    let textures = [gradient(37, 29), gradient(3, 7), gradient(128, 128)];
    let sizes = [
        (1, 256),
        (1, 255),
        (2, 97),
        (3, 5),
        (4, 256),
        (4, 5),
        (1, 2),
        (5, 6),
        (256, 1),
        (6, 5),
    ];
    for ratio_log2 in 0..=4u32 {
        let ratio = 1 << ratio_log2;
        let (gw, gh) = light_grid_size(300, 300, ratio);
        let samples = varied_light(gw * gh, 29);
        let light = IlluminationMap::with_ratio(ratio, gw, gh, samples).unwrap();
        for k in Kernel::testable(&Kernel::ALL) {
            for (t, tex) in textures.iter().enumerate() {
                for mip in 0..tex.level_count() as u32 {
                    for (w, h) in sizes {
                        for (lu, lv) in [(0, 0), (-9, -23), (1, 3), (250, 290)] {
                            let req = BlendRequest {
                                texture: tex,
                                light: &light,
                                mip,
                                u0: 11 - lu,
                                v0: -5 + lv,
                                width: w,
                                height: h,
                                light_u0: lu,
                                light_v0: lv,
                            };
                            let stride = w.max(7) as usize;
                            let len = (h as usize - 1) * stride + w as usize;
                            let mut got = vec![Rgb565(0xDEAD); len];
                            let mut want = got.clone();
                            blend_with_kernel(k, &req, &mut got, stride).unwrap();
                            blend_reference(&req, &mut want, stride).unwrap();
                            assert!(
                                got == want,
                                "{k}: ratio {ratio}, texture {t}, mip {mip}, {w}x{h} at ({lu}, {lv})"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn every_kernel_reads_every_widened_value_as_the_reference_widens_it() {
    // The fast path reads the map's widened planes (made once, when the map
    // is built); the reference widens each raw sample by table. A map that
    // holds every raw value of every channel, blended at every ratio, at
    // levels that interpolate (`mip < r`), and at those that take each
    // sample as it is (`mip ≥ r`), rows and slivers, must come out the same.
    let tex = Texture::from_fn(16, 16, |x, y| {
        [
            (x * 16 + 15) as u8,
            255 - (y * 16) as u8,
            ((x ^ y) * 16) as u8,
        ]
    })
    .unwrap();
    let samples: Vec<LightSample> = (0..64u16 * 64)
        .map(|i| LightSample::from_raw(i % 32, (i / 64 + i) % 64, (i / 32 + 7 * i) % 32))
        .collect();
    for ratio_log2 in 0..=4u32 {
        let light = IlluminationMap::with_ratio(1 << ratio_log2, 64, 64, samples.clone()).unwrap();
        for k in Kernel::testable(&Kernel::ALL) {
            for mip in 0..5u32 {
                for (w, h) in [(64, 64), (256, 3), (1, 200), (3, 64)] {
                    let req = BlendRequest::whole(&tex, &light, mip, 3, -2, w, h);
                    let len = (h as usize - 1) * 256 + w as usize;
                    let mut got = vec![Rgb565(0xDEAD); len];
                    let mut want = got.clone();
                    blend_with_kernel(k, &req, &mut got, 256).unwrap();
                    blend_reference(&req, &mut want, 256).unwrap();
                    assert!(
                        got == want,
                        "{k}: ratio {}, mip {mip}, {w}x{h}",
                        1 << ratio_log2
                    );
                }
            }
        }
    }
}

/// Texels of a level of their own blend as the texture's own would: the
/// level itself given apart gives every surface's texels, and the fast and
/// reference blends of texels apart agree.
#[test]
fn texels_given_apart_blend_as_the_texture_level() {
    let tex = gradient(37, 29);
    let (gw, gh) = light_grid_size(200, 120, 4);
    let light = IlluminationMap::new(gw, gh, varied_light(gw * gh, 5)).unwrap();
    for mip in 0..5u32 {
        let level = tex.level(mip as usize).unwrap();
        let apart =
            MipLevel::from_texels(level.width(), level.height(), level.texels().to_vec()).unwrap();
        let (sw, sh) = (200u32.div_ceil(1 << mip), 120u32.div_ceil(1 << mip));
        let req = BlendRequest::sub_rect(&tex, &light, mip, (11, -3), (3, 2), sw - 3, sh - 2);
        let want = both(&req, 256);
        let len = want.len();
        let (mut a, mut b) = (vec![Rgb565(0xDEAD); len], vec![Rgb565(0xDEAD); len]);
        blend_texels(&req, &apart, &mut a, 256).unwrap();
        blend_texels_reference(&req, &apart, &mut b, 256).unwrap();
        assert_eq!(a, want, "mip {mip}: fast, texels apart");
        assert_eq!(b, want, "mip {mip}: reference, texels apart");
    }
    // Sizes are checked, the texture's levels are not read.
    let one = MipLevel::from_texels(1, 1, vec![Rgb565(0xFFFF)]).unwrap();
    let req = BlendRequest::whole(&tex, &light, 40, 0, 0, 4, 4);
    let mut out = vec![Rgb565::BLACK; 4 * 4];
    blend_texels(&req, &one, &mut out, 4).unwrap();
    assert_eq!(
        blend_texels(&req, &one, &mut out[..3], 4),
        Err(BlendError::DstTooShort {
            needed: 16,
            actual: 3
        })
    );
    assert!(MipLevel::from_texels(2, 2, vec![Rgb565::BLACK; 3]).is_none());
    assert!(MipLevel::<Rgb565>::from_texels(0, 1, Vec::new()).is_none());
}
