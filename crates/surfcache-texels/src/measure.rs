//! Measuring the blend: throughput, the ratio to a plain copy, the speed-up
//! over the reference, of every [`Kernel`] this CPU runs side by side, all
//! in one run. This is what `surfcache bench blend`
//! prints and what `BENCHMARKS.md` records; `benches/blend.rs` times the same
//! workload under divan.
//!
//! # Workload
//!
//! A 128×128 procedural texture (the article's typical size) and an
//! illumination map of varied, partly over-bright light at the article's
//! ratio of 4 (and, in three cases each, at 8 and 16: the coarser light of
//! faces whose light-map texels are further apart, one sample every 8 or 16
//! texels). Each case blends one `width × height` surface at one mip level
//! into a slot of a 256-texel-wide page whose rows are [`SLOT_STRIDE`]
//! texels apart (the surface cache's default pitch), with a texture origin
//! that is not aligned (so rows wrap as they do in a real scene). The illumination map is
//! sized for the case (`ceil(width · 2^mip / ratio) + 1` samples across), so a
//! 256×256 request at mip 2 reads real samples all the way.
//!
//! Timing: each variant (each kernel, reference, copy) runs in batches for at least
//! [`MeasureOptions::min_time`]; the best batch (least time per surface) is
//! kept, which filters out interruptions by other processes.

use std::hint::black_box;
use std::time::{Duration, Instant};

use crate::blend::{BlendRequest, Kernel, blend_reference, blend_with_kernel};
use crate::format::Rgb565;
use crate::light::{DEFAULT_LIGHT_RATIO, IlluminationMap, LightSample, light_grid_size};
use crate::texture::Texture;

/// Texels from a row of the destination slot to the next: the surface
/// cache's default row pitch, a page of 256 texels and 8 of padding
/// (`surfcache::CacheConfig::default().stride()`, which a test of this
/// crate checks it equals; this crate does not depend on the cache's).
/// Rows 512 bytes apart would put a 1×256 column's 256 lines in 8 of the
/// 64 sets of this machine's L1 data cache (`examples/column_stores.rs`).
pub const SLOT_STRIDE: usize = 264;

/// One measured case.
#[derive(Debug, Clone, PartialEq)]
pub struct BlendCase {
    /// Name, e.g. `"256x256 mip 0"`.
    pub name: String,
    /// Width of the surface in texels.
    pub width: u32,
    /// Height of the surface in texels.
    pub height: u32,
    /// Mip level.
    pub mip: u32,
    /// Texels per light sample at mip 0.
    pub light_ratio: u32,
    /// Texels blended per second by the fast path ([`Kernel::best`], what
    /// [`blend`](crate::blend()) runs).
    pub texels_per_s: f64,
    /// Time of the fast path over the time of copying the same bytes
    /// (`copy_from_slice` of `width × height` 16-bit texels).
    pub ratio_to_memcpy: f64,
    /// Time of the reference over the time of the fast path.
    pub speedup_over_reference: f64,
    /// CPU cycles per texel at the CPU's nominal frequency, where known.
    pub cycles_per_texel: Option<f64>,
    /// Every kernel this CPU runs, widest first (the first is the fast
    /// path above), timed in the same run.
    pub kernels: Vec<KernelSpeed>,
}

/// One kernel's speed on a case.
#[derive(Debug, Clone, PartialEq)]
pub struct KernelSpeed {
    /// The kernel.
    pub kernel: Kernel,
    /// Texels blended per second.
    pub texels_per_s: f64,
    /// Its time over the time of copying the same bytes.
    pub ratio_to_memcpy: f64,
    /// CPU cycles per texel at the CPU's nominal frequency, where known.
    pub cycles_per_texel: Option<f64>,
}

/// A case to measure: size and mip level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CaseSpec {
    /// Width in texels, 1..=256.
    pub width: u32,
    /// Height in texels, 1..=256.
    pub height: u32,
    /// Mip level of the 128×128 texture, 0..=7.
    pub mip: u32,
    /// Texels per light sample at mip 0: 4 (the article's), 8 or 16.
    pub light_ratio: u32,
}

/// The standard cases: 256×256, 64×64, 16×16, 1×256 and 256×1, at mip 0
/// and mip 2, light at ratio 4; then 256×256 at mip 0 and 2 and 64×64 at
/// mip 0 with light at ratios 8 and 16 (coarser light: 8 and 16
/// texels a sample).
pub fn standard_cases() -> Vec<CaseSpec> {
    let mut cases = Vec::new();
    for mip in [0, 2] {
        for (width, height) in [(256, 256), (64, 64), (16, 16), (1, 256), (256, 1)] {
            cases.push(CaseSpec {
                width,
                height,
                mip,
                light_ratio: DEFAULT_LIGHT_RATIO,
            });
        }
    }
    for light_ratio in [8, 16] {
        for (width, height, mip) in [(256, 256, 0), (64, 64, 0), (256, 256, 2)] {
            cases.push(CaseSpec {
                width,
                height,
                mip,
                light_ratio,
            });
        }
    }
    cases
}

/// A case's name: `"256x256 mip 0"`, with `" light 8"` after it where the
/// light ratio is not 4.
pub fn case_name(width: u32, height: u32, mip: u32, light_ratio: u32) -> String {
    if light_ratio == DEFAULT_LIGHT_RATIO {
        format!("{width}x{height} mip {mip}")
    } else {
        format!("{width}x{height} mip {mip} light {light_ratio}")
    }
}

/// How long to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeasureOptions {
    /// Least time spent on each variant of each case. Default value: 200 ms.
    pub min_time: Duration,
}

impl Default for MeasureOptions {
    fn default() -> Self {
        MeasureOptions {
            min_time: Duration::from_millis(200),
        }
    }
}

/// The workload's texture: 128×128, smooth colour gradients with a brick-like
/// pattern, so that every channel takes many values.
pub fn workload_texture() -> Texture<Rgb565> {
    Texture::from_fn(128, 128, |x, y| {
        let mortar = (y % 16 == 0) || ((x + if (y / 16) % 2 == 0 { 0 } else { 16 }) % 32 == 0);
        if mortar {
            [200, 200, 190]
        } else {
            [
                (120 + (x * 7 + y * 3) % 100) as u8,
                (40 + (x * 5 + y * 11) % 80) as u8,
                (20 + (x * 13 + y) % 60) as u8,
            ]
        }
    })
    .expect("128x128 is a valid texture size")
}

/// The workload's light for a surface of `width × height` texels at mip 0:
/// a warm spot light with over-bright up to about 2.0, and a cool fill, one
/// sample every 4 texels.
pub fn workload_light(width: u32, height: u32) -> IlluminationMap {
    workload_light_at(width, height, DEFAULT_LIGHT_RATIO)
}

/// [`workload_light`] with one sample every `ratio` texels (a power of two,
/// 1..=16).
///
/// # Panics
/// If `ratio` is not one (a bug in the caller).
pub fn workload_light_at(width: u32, height: u32, ratio: u32) -> IlluminationMap {
    let (gw, gh) = light_grid_size(width, height, ratio);
    let mut samples = Vec::with_capacity(gw as usize * gh as usize);
    let (cx, cy) = (gw as f32 * 0.35, gh as f32 * 0.4);
    let radius = (gw.max(gh) as f32) * 0.5;
    for j in 0..gh {
        for i in 0..gw {
            let d = ((i as f32 - cx).powi(2) + (j as f32 - cy).powi(2)).sqrt() / radius;
            let spot = (1.0 - d).max(0.0);
            let r = 0.15 + 1.9 * spot;
            let g = 0.2 + 1.6 * spot;
            let b = 0.35 + 0.9 * spot + 0.1 * ((i + j) % 3) as f32;
            samples.push(LightSample::from_rgb_f32(r, g, b));
        }
    }
    IlluminationMap::with_ratio(ratio, gw, gh, samples)
        .expect("a valid ratio, and the grid sized by light_grid_size")
}

/// Measures `cases` (see the [module doc](self) for the workload).
pub fn run_blend_cases(cases: &[CaseSpec], options: &MeasureOptions) -> Vec<BlendCase> {
    let texture = workload_texture();
    let hz = nominal_cpu_hz();
    let mut out = Vec::with_capacity(cases.len());
    for case in cases {
        let mip = case.mip.min(texture.level_count() as u32 - 1);
        let (w, h) = (case.width.clamp(1, 256), case.height.clamp(1, 256));
        let light = workload_light_at(w << mip, h << mip, case.light_ratio);
        let request = BlendRequest::whole(&texture, &light, mip, 37, 11, w, h);
        let stride = SLOT_STRIDE;
        let mut dst = vec![Rgb565(0); (h as usize - 1) * stride + w as usize];
        let texels = f64::from(w) * f64::from(h);

        let kernels: Vec<(Kernel, f64)> = Kernel::ALL
            .into_iter()
            .filter(|k| k.is_supported())
            .map(|k| {
                let t = time_per_call(options.min_time, || {
                    blend_with_kernel(k, black_box(&request), black_box(&mut dst), stride)
                        .expect("valid request, supported kernel");
                });
                (k, t)
            })
            .collect();
        let fast = kernels[0].1;
        let reference = time_per_call(options.min_time, || {
            blend_reference(black_box(&request), black_box(&mut dst), stride)
                .expect("valid request");
        });
        let src = vec![Rgb565(0x1234); w as usize * h as usize];
        let mut copy_dst = vec![Rgb565(0); w as usize * h as usize];
        let copy = time_per_call(options.min_time, || {
            black_box(&mut copy_dst[..]).copy_from_slice(black_box(&src[..]));
        });

        out.push(BlendCase {
            name: case_name(w, h, mip, case.light_ratio),
            width: w,
            height: h,
            mip,
            light_ratio: case.light_ratio,
            texels_per_s: texels / fast,
            ratio_to_memcpy: fast / copy,
            speedup_over_reference: reference / fast,
            cycles_per_texel: hz.map(|hz| fast * hz / texels),
            kernels: kernels
                .into_iter()
                .map(|(kernel, t)| KernelSpeed {
                    kernel,
                    texels_per_s: texels / t,
                    ratio_to_memcpy: t / copy,
                    cycles_per_texel: hz.map(|hz| t * hz / texels),
                })
                .collect(),
        });
    }
    out
}

/// Seconds per call of `f`: the best of batches run for at least `min_time`.
fn time_per_call(min_time: Duration, mut f: impl FnMut()) -> f64 {
    // Size a batch to about 1/20 of the time budget (at least one call).
    let start = Instant::now();
    f();
    let once = start.elapsed().max(Duration::from_nanos(20));
    let batch = ((min_time.as_secs_f64() / 20.0) / once.as_secs_f64()).clamp(1.0, 1e7) as u64;
    let mut best = f64::INFINITY;
    let begin = Instant::now();
    loop {
        let t = Instant::now();
        for _ in 0..batch {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() / batch as f64);
        if begin.elapsed() >= min_time {
            break;
        }
    }
    best
}

/// The CPU's nominal clock in Hz, from `/proc/cpuinfo` (the `@ 2.60GHz` of
/// the model name, else the first `cpu MHz`); `None` where that is unknown.
pub fn nominal_cpu_hz() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    parse_cpu_hz(&info)
}

fn parse_cpu_hz(info: &str) -> Option<f64> {
    let from_model = info
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.rsplit_once('@'))
        .and_then(|(_, f)| f.trim().strip_suffix("GHz"))
        .and_then(|f| f.trim().parse::<f64>().ok())
        .map(|ghz| ghz * 1e9);
    from_model
        .or_else(|| {
            info.lines()
                .find(|l| l.starts_with("cpu MHz"))
                .and_then(|l| l.split_once(':'))
                .and_then(|(_, f)| f.trim().parse::<f64>().ok())
                .map(|mhz| mhz * 1e6)
        })
        .filter(|hz| hz.is_finite() && *hz > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_frequency_parsing() {
        let a = "model name\t: Intel(R) Core(TM) i7 CPU @ 2.60GHz\ncpu MHz\t\t: 800.0\n";
        assert_eq!(parse_cpu_hz(a), Some(2.6e9));
        let b = "model name\t: Intel(R) Xeon(R) Processor\ncpu MHz\t\t: 2599.998\n";
        assert!((parse_cpu_hz(b).unwrap() - 2_599_998_000.0).abs() < 1.0);
        assert_eq!(parse_cpu_hz("nothing here"), None);
    }

    #[test]
    fn a_quick_run() {
        let cases = [
            CaseSpec {
                width: 16,
                height: 16,
                mip: 2,
                light_ratio: 4,
            },
            CaseSpec {
                width: 16,
                height: 16,
                mip: 0,
                light_ratio: 16,
            },
        ];
        let r = run_blend_cases(
            &cases,
            &MeasureOptions {
                min_time: Duration::from_millis(5),
            },
        );
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].name, "16x16 mip 2");
        assert_eq!(r[1].name, "16x16 mip 0 light 16");
        assert!(r[0].texels_per_s > 0.0 && r[0].ratio_to_memcpy > 0.0);
        // Every kernel this CPU runs, the best first, the portable last.
        let ran: Vec<Kernel> = r[0].kernels.iter().map(|k| k.kernel).collect();
        let supported: Vec<Kernel> = Kernel::ALL
            .into_iter()
            .filter(|k| k.is_supported())
            .collect();
        assert_eq!(ran, supported);
        assert_eq!(ran[0], Kernel::best());
        assert_eq!(ran.last(), Some(&Kernel::Portable));
        assert_eq!(r[0].kernels[0].texels_per_s, r[0].texels_per_s);
    }
}
