//! Blending throughput under divan: fast path, reference and a copy of the
//! same output bytes, for the standard cases (`measure::standard_cases`), into a slot whose rows are
//! the cache's default pitch apart (`measure::SLOT_STRIDE`). After divan's table, the
//! ratios measured in this same run are printed (see `surfcache_texels::measure`).
//!
//! `cargo bench -p surfcache-texels --bench blend` (with `BLEND_RATIOS_ONLY=1`
//! set, only the ratio table).

use std::hint::black_box;
use std::time::Duration;

use divan::Bencher;
use surfcache_texels::measure::{self, MeasureOptions, SLOT_STRIDE};
use surfcache_texels::{BlendRequest, Rgb565, blend, blend_reference};

const SIZES: [(u32, u32); 5] = [(256, 256), (64, 64), (16, 16), (1, 256), (256, 1)];
const MIPS: [u32; 2] = [0, 2];

fn main() {
    // `BLEND_RATIOS_ONLY=1` skips divan's table and prints only the ratios.
    if std::env::var_os("BLEND_RATIOS_ONLY").is_none() {
        divan::main();
    }
    let rows = measure::run_blend_cases(
        &measure::standard_cases(),
        &MeasureOptions {
            min_time: Duration::from_millis(300),
        },
    );
    println!("\nratios measured in this run (fast path):");
    println!(
        "{:<22} {:>12} {:>10} {:>12} {:>14}",
        "case", "Mtexels/s", "/memcpy", "x reference", "cycles/texel"
    );
    for r in rows {
        println!(
            "{:<22} {:>12.1} {:>10.2} {:>12.1} {:>14}",
            r.name,
            r.texels_per_s / 1e6,
            r.ratio_to_memcpy,
            r.speedup_over_reference,
            r.cycles_per_texel.map_or("-".into(), |c| format!("{c:.2}"))
        );
    }
}

struct Setup {
    texture: surfcache_texels::Texture<Rgb565>,
    light: surfcache_texels::IlluminationMap,
    dst: Vec<Rgb565>,
    w: u32,
    h: u32,
    mip: u32,
}

fn setup(w: u32, h: u32, mip: u32) -> Setup {
    Setup {
        texture: measure::workload_texture(),
        light: measure::workload_light(w << mip, h << mip),
        dst: vec![Rgb565(0); (h as usize - 1) * SLOT_STRIDE + w as usize],
        w,
        h,
        mip,
    }
}

fn name((w, h): (u32, u32), mip: u32) -> String {
    format!("{w}x{h}/mip{mip}")
}

#[divan::bench(args = cases())]
fn fast(bencher: Bencher, case: &Case) {
    let mut s = setup(case.0, case.1, case.2);
    let req = BlendRequest::whole(&s.texture, &s.light, s.mip, 37, 11, s.w, s.h);
    bencher
        .counter(divan::counter::ItemsCount::new(s.w as usize * s.h as usize))
        .bench_local(|| blend(black_box(&req), black_box(&mut s.dst), SLOT_STRIDE).unwrap());
}

#[divan::bench(args = cases())]
fn reference(bencher: Bencher, case: &Case) {
    let mut s = setup(case.0, case.1, case.2);
    let req = BlendRequest::whole(&s.texture, &s.light, s.mip, 37, 11, s.w, s.h);
    bencher
        .counter(divan::counter::ItemsCount::new(s.w as usize * s.h as usize))
        .bench_local(|| {
            blend_reference(black_box(&req), black_box(&mut s.dst), SLOT_STRIDE).unwrap()
        });
}

#[divan::bench(args = cases())]
fn memcpy(bencher: Bencher, case: &Case) {
    let n = case.0 as usize * case.1 as usize;
    let src = vec![Rgb565(0x1234); n];
    let mut dst = vec![Rgb565(0); n];
    bencher
        .counter(divan::counter::ItemsCount::new(n))
        .bench_local(|| black_box(&mut dst[..]).copy_from_slice(black_box(&src[..])));
}

/// `(width, height, mip)`, printed as `WxH/mipM`.
#[derive(Clone, Copy)]
struct Case(u32, u32, u32);

impl std::fmt::Display for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&name((self.0, self.1), self.2))
    }
}

fn cases() -> Vec<Case> {
    MIPS.iter()
        .flat_map(|&m| SIZES.iter().map(move |&(w, h)| Case(w, h, m)))
        .collect()
}
