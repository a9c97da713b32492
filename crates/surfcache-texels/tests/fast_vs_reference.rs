//! The fast blend gives exactly the reference's texels, on random requests,
//! with every kernel this CPU can run.

use proptest::prelude::*;
use surfcache_texels::{
    BlendRequest, IlluminationMap, Kernel, LightSample, Rgb565, Texture, blend, blend_reference,
    blend_with_kernel,
};

/// A texture of any size from a seed: every channel value occurs.
fn texture(w: u32, h: u32, seed: u32) -> Texture<Rgb565> {
    Texture::from_fn(w, h, |x, y| {
        let v = (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503) ^ seed).rotate_left(7);
        [v as u8, (v >> 8) as u8, (v >> 16) as u8]
    })
    .unwrap()
}

/// Light samples over the whole range, over-bright included.
fn light(ratio: u32, gw: u32, gh: u32, seed: u32, bright: bool) -> IlluminationMap {
    let samples = (0..gw * gh)
        .map(|i| {
            let v = i
                .wrapping_mul(2_246_822_519)
                .wrapping_add(seed)
                .rotate_left(13);
            if bright {
                LightSample::from_raw(
                    31 - (v & 3) as u16,
                    63 - ((v >> 2) & 7) as u16,
                    28 + ((v >> 5) & 3) as u16,
                )
            } else {
                LightSample(v as u16)
            }
        })
        .collect();
    IlluminationMap::with_ratio(ratio, gw, gh, samples).unwrap()
}

fn size() -> impl Strategy<Value = (u32, u32)> {
    prop_oneof![
        3 => (1u32..=256, 1u32..=256),
        1 => Just((1, 256)),
        // Slivers, blended column by column.
        2 => (1u32..=4, 5u32..=256),
        1 => Just((256, 1)),
        1 => Just((256, 256)),
        2 => (1u32..=8, 1u32..=8),
    ]
}

fn check(req: &BlendRequest<'_>, stride: usize) -> Result<(), TestCaseError> {
    let len = (req.height as usize - 1) * stride + req.width as usize;
    let mut reference = vec![Rgb565(0x5A5A); len];
    blend_reference(req, &mut reference, stride).unwrap();
    let mut fast = vec![Rgb565(0x5A5A); len];
    blend(req, &mut fast, stride).unwrap();
    compare("blend", &fast, &reference, stride)?;
    for kernel in Kernel::testable(&Kernel::ALL) {
        let mut out = vec![Rgb565(0x5A5A); len];
        blend_with_kernel(kernel, req, &mut out, stride).unwrap();
        compare(kernel.name(), &out, &reference, stride)?;
    }
    Ok(())
}

fn compare(
    what: &str,
    got: &[Rgb565],
    reference: &[Rgb565],
    stride: usize,
) -> Result<(), TestCaseError> {
    if let Some(i) = (0..got.len()).find(|&i| got[i] != reference[i]) {
        return Err(TestCaseError::fail(format!(
            "texel ({}, {}): {what} {:?}, reference {:?}",
            i % stride,
            i / stride,
            got[i],
            reference[i]
        )));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn fast_equals_reference(
        (tw, th) in (1u32..=300, 1u32..=300),
        (w, h) in size(),
        mip_pick in 0u32..16,
        ratio_log2 in prop_oneof![6 => Just(2u32), 1 => 0u32..=4],
        u0 in -100_000i32..100_000,
        v0 in -100_000i32..100_000,
        light_off in (-3i32..40, -3i32..40),
        grid_extra in (0u32..3, 0u32..3),
        seed in any::<u32>(),
        bright in any::<bool>(),
        extra_stride in 0usize..20,
    ) {
        let tex = texture(tw, th, seed);
        let mip = mip_pick % tex.level_count() as u32;
        let ratio = 1 << ratio_log2;
        // Sized for the light positions the request reaches, a little more or
        // less at random so that clamping at the edges is exercised too.
        let reach_u = (i64::from(light_off.0) + i64::from(w)).max(1) << mip;
        let reach_v = (i64::from(light_off.1) + i64::from(h)).max(1) << mip;
        let gw = ((reach_u as u32).div_ceil(ratio) + grid_extra.0).clamp(1, 4097);
        let gh = ((reach_v as u32).div_ceil(ratio) + grid_extra.1).clamp(1, 4097);
        let map = light(ratio, gw, gh, seed, bright);
        let req = BlendRequest {
            texture: &tex,
            light: &map,
            mip,
            u0,
            v0,
            width: w,
            height: h,
            light_u0: light_off.0,
            light_v0: light_off.1,
        };
        check(&req, w as usize + extra_stride)?;
    }

    #[test]
    fn every_mip_of_an_odd_texture(
        (w, h) in size(),
        u0 in any::<i32>(),
        v0 in any::<i32>(),
        seed in any::<u32>(),
    ) {
        let tex = texture(131, 77, seed);
        let map = light(4, 66, 66, seed, seed % 2 == 0);
        for mip in 0..tex.level_count() as u32 {
            let req = BlendRequest::whole(&tex, &map, mip, u0, v0, w, h);
            check(&req, 256)?;
        }
    }
}
