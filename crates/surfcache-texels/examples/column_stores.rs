//! What the page's row pitch costs a sliver: times, in one process, the
//! blend of `256×1` and `1×256` at mip 0 into a page whose rows are 256
//! texels apart (no padding) against `1×256` blended into rows the cache's
//! default pitch apart ([`SLOT_STRIDE`], 264: the benchmark's), and the
//! stores alone of a `1×256` column (256 texels copied a row apart, no
//! blending) at either pitch. `column_stores [ROUNDS]`; each figure is
//! the best of its batches over all rounds, the rounds alternated, in cycles
//! a texel at the nominal clock (2.6 GHz if `/proc/cpuinfo` does not say).
//!
//! Rows 256 texels apart are 512 bytes apart, so the 256 lines a
//! column touches fall in 8 of the 64 sets of a 48 KiB, 12-way L1: at most 96
//! of them stay, and each store of the column misses. Eight texels wider
//! (rows 528 bytes apart), the same 256 lines spread over every set and stay
//! in L1 between calls.

use std::hint::black_box;
use std::time::Instant;

use surfcache_texels::measure::{SLOT_STRIDE, nominal_cpu_hz, workload_light_at, workload_texture};
use surfcache_texels::{BlendRequest, Rgb565, blend};

/// Seconds a call of `f`: the best of `batches` batches of `calls` calls.
fn best(batches: u32, calls: u32, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..calls {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / f64::from(calls));
    }
    best
}

/// `dst[n · stride] = src[n]`: the column's stores, and nothing else.
#[inline(never)]
fn store_column(src: &[Rgb565], dst: &mut [Rgb565], stride: usize) {
    for (n, t) in src.iter().enumerate() {
        dst[n * stride] = *t;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let rounds: u32 = std::env::args().nth(1).map_or(Ok(3), |s| s.parse())?;
    let hz = nominal_cpu_hz().unwrap_or(2.6e9);
    let texture = workload_texture();
    let row_light = workload_light_at(256, 1, 4);
    let column_light = workload_light_at(1, 256, 4);
    let row = BlendRequest::whole(&texture, &row_light, 0, 37, 11, 256, 1);
    let column = BlendRequest::whole(&texture, &column_light, 0, 37, 11, 1, 256);
    let mut row_page = vec![Rgb565(0); 256];
    let mut page = vec![Rgb565(0); 255 * 256 + 1];
    let mut wide_page = vec![Rgb565(0); 255 * SLOT_STRIDE + 1];
    let src = vec![Rgb565(0x1234); 256];

    let names = [
        "blend 256x1 mip 0",
        "blend 1x256 mip 0, rows 256 apart",
        "blend 1x256 mip 0, rows 264 apart",
        "column stores, rows 256 apart",
        "column stores, rows 264 apart",
    ];
    const _: () = assert!(SLOT_STRIDE == 264, "rename the rows above");
    let mut seconds = [f64::INFINITY; 5];
    for _ in 0..rounds {
        let t = [
            best(20, 20_000, || {
                blend(black_box(&row), black_box(&mut row_page), 256).expect("valid request");
            }),
            best(20, 5_000, || {
                blend(black_box(&column), black_box(&mut page), 256).expect("valid request");
            }),
            best(20, 5_000, || {
                blend(black_box(&column), black_box(&mut wide_page), SLOT_STRIDE)
                    .expect("valid request");
            }),
            best(20, 5_000, || {
                store_column(black_box(&src), black_box(&mut page), 256);
            }),
            best(20, 5_000, || {
                store_column(black_box(&src), black_box(&mut wide_page), SLOT_STRIDE);
            }),
        ];
        for (s, t) in seconds.iter_mut().zip(t) {
            *s = s.min(t);
        }
    }
    let per_texel = seconds.map(|s| s * hz / 256.0);
    for (name, c) in names.iter().zip(per_texel) {
        println!(
            "{name:<30} {c:6.2} cycles/texel  ({:.2}x blend 256x1)",
            c / per_texel[0]
        );
    }
    Ok(())
}
