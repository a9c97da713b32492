//! The fast blend: the same integers as the reference, computed row by row.
//!
//! Rules of the hot path (the row kernel): no branch per texel, no division,
//! 16-bit lanes only, contiguous slices in and out so the compiler
//! vectorises it. Everything that varies at a coarser rate (which texture
//! row, which light samples, wrapping) is decided once per row or per band of
//! rows, outside the kernel.
//!
//! Light, per request at level `m` with sample spacing `S = 2^k` texels:
//!
//! ```text
//!  sample row j   a───────b        H_j[u]   = (S−fx)·a + fx·b      (once per sample row)
//!                 │ texel │        top[u]   = S·H_j[u]
//!  sample row j+1 c───────d        step[u]  = H_{j+1}[u] − H_j[u]
//!                                  light(fy) = top + fy·step        (add step once per row)
//! ```
//!
//! which is the reference's bilinear sum regrouped. `H_j` is made by widening
//! the few samples of row `j` that the request touches and upsampling them by
//! `S` (a loop specialised for each `S`). At levels where a texel is one
//! sample or less apart (`k = 0`), each row's light is the widened samples
//! themselves.
//!
//! Scratch rows live in a thread-local buffer, so a call neither allocates
//! nor clears kilobytes of stack for a small surface.

use std::cell::RefCell;

use super::{BlendError, BlendRequest, MAX_SURFACE_SIZE, validate};
use crate::format::Rgb565;
use crate::light::{IlluminationMap, LightSample, WIDENING, widen_g, widen_rb};
use crate::texture::MipLevel;

const N: usize = MAX_SURFACE_SIZE as usize;
/// Room for a row upsampled from the sample before the request's first texel
/// (up to `S − 1 = 15` texels early) to the one after its last.
const NH: usize = N + 32;

/// Three channels of 16-bit values for a row of texels.
#[derive(Clone)]
struct Rgb16<const M: usize> {
    c: [[u16; M]; 3],
}

impl<const M: usize> Rgb16<M> {
    const fn new() -> Self {
        Rgb16 { c: [[0; M]; 3] }
    }
}

struct Scratch {
    tex: [Rgb565; N],
    /// The second row of a pair, gathered when the texture is narrow.
    tex_b: [Rgb565; N],
    light: Rgb16<N>,
    step: Rgb16<N>,
    /// `H_j` and `H_{j+1}`, used in turn (swapping indices, not kilobytes).
    h: [Rgb16<NH>; 2],
    samples: Rgb16<{ N + 2 }>,
}

thread_local! {
    static SCRATCH: RefCell<Box<Scratch>> = RefCell::new(Box::new(Scratch {
        tex: [Rgb565(0); N],
        tex_b: [Rgb565(0); N],
        light: Rgb16::new(),
        step: Rgb16::new(),
        h: [Rgb16::new(), Rgb16::new()],
        samples: Rgb16::new(),
    }));
}

/// Blends `request` into `dst`: output texel `(u, v)` goes to
/// `dst[v * stride + u]`, so `dst` may be the tail of a larger arena whose
/// rows are `stride` texels apart (256 in the article's cache).
///
/// Texel for texel the same as [`blend_reference`](super::blend_reference);
/// see the [module doc](super) for the formula. Runs the best [`Kernel`] this
/// CPU supports. Nothing is written if the request is refused.
pub fn blend(
    request: &BlendRequest<'_>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    run_kernel(Kernel::best(), request, dst, stride)
}

/// [`blend`] with code generated for the baseline of the target only (SSE2
/// on x86-64), never a CPU-specific variant: [`Kernel::Portable`]. Same
/// texels; there for tests and to measure what the CPU-specific code gains.
pub fn blend_portable(
    request: &BlendRequest<'_>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    run_kernel(Kernel::Portable, request, dst, stride)
}

/// [`blend`] with the given kernel, which this CPU must support
/// ([`Kernel::is_supported`]); otherwise [`BlendError::UnsupportedKernel`] and
/// nothing is written. Every kernel gives the same texels.
pub fn blend_with_kernel(
    kernel: Kernel,
    request: &BlendRequest<'_>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    if !kernel.is_supported() {
        return Err(BlendError::UnsupportedKernel {
            kernel: kernel.name(),
        });
    }
    run_kernel(kernel, request, dst, stride)
}

/// `kernel` must be supported: every caller checked, or got it from
/// [`Kernel::best`].
fn run_kernel(
    kernel: Kernel,
    request: &BlendRequest<'_>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    let level = validate(request, dst.len(), stride)?;
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut scratch) => dispatch::run(kernel, request, level, dst, stride, &mut scratch),
        // Only reachable if a blend runs inside a blend on one thread.
        Err(_) => dispatch::run(kernel, request, level, dst, stride, &mut new_scratch()),
    });
    Ok(())
}

/// A compiled variant of the fast blend: the same safe Rust, compiled for a
/// set of CPU features so that the compiler vectorises it with wider
/// registers. Every variant gives the same texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Kernel {
    /// The target's baseline (SSE2 on x86-64, 8 lanes of 16 bits): runs
    /// everywhere.
    Portable,
    /// x86-64 with AVX2 (16 lanes of 16 bits): Intel since Haswell, AMD
    /// since Zen.
    Avx2,
    /// x86-64 with AVX2 and AVX-512 F, BW and VL (32 lanes of 16 bits).
    Avx512,
}

impl Kernel {
    /// Every variant, from the most preferred (widest) to the baseline.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2, Kernel::Portable];

    /// The CPU features its code is compiled with: exactly those the CPU
    /// must have for [`Kernel::is_supported`]. The same list is what the
    /// variant's `#[target_feature]` enables (both are written from one
    /// list, in `dispatch`).
    pub fn features(self) -> &'static [&'static str] {
        match self {
            Kernel::Portable => &[],
            Kernel::Avx2 => dispatch::AVX2,
            Kernel::Avx512 => dispatch::AVX512,
        }
    }

    /// Whether this CPU has every feature of [`Kernel::features`] (detected
    /// once, then cached by std). Always false for the x86 variants on other
    /// architectures.
    pub fn is_supported(self) -> bool {
        self.supported_by(dispatch::detected)
    }

    /// The first of [`Kernel::ALL`] this CPU supports: what [`blend`] runs.
    pub fn best() -> Kernel {
        Kernel::best_by(dispatch::detected)
    }

    /// Its name: `portable`, `avx2`, `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Portable => "portable",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    fn supported_by(self, has: impl Fn(&str) -> bool) -> bool {
        let arch_ok = match self {
            Kernel::Portable => true,
            Kernel::Avx2 | Kernel::Avx512 => cfg!(target_arch = "x86_64"),
        };
        arch_ok && self.features().iter().all(|f| has(f))
    }

    fn best_by(has: impl Fn(&str) -> bool) -> Kernel {
        Kernel::ALL
            .into_iter()
            .find(|k| k.supported_by(&has))
            .unwrap_or(Kernel::Portable)
    }
}

/// [`Kernel::best`] for a CPU whose features `has` reports (for tests).
#[cfg(test)]
pub(super) fn best_by(has: impl Fn(&str) -> bool) -> Kernel {
    Kernel::best_by(has)
}

/// The features detection knows (for tests).
#[cfg(test)]
pub(super) fn dispatch_detectable() -> &'static [&'static str] {
    dispatch::DETECTABLE
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Choosing the instruction set at run time.
///
/// The rule that keeps this sound: a variant runs only on a CPU that has
/// every feature its code was compiled with. Each variant's feature list is
/// written once, in `kernel!`, which makes from it both the
/// `#[target_feature(enable = ..)]` attributes of the function and the list
/// [`Kernel::features`] that detection checks; `detected` knows each
/// feature by name and says no to a name it does not know.
mod dispatch {
    #![allow(unsafe_code)]

    use super::{BlendRequest, Kernel, MipLevel, Rgb565, Scratch};

    /// A variant compiled with `features`: the function and its list.
    macro_rules! kernel {
        ($name:ident, $list:ident = [$($feature:literal),+]) => {
            pub(super) const $list: &[&str] = &[$($feature),+];

            #[cfg(target_arch = "x86_64")]
            $(#[target_feature(enable = $feature)])+
            fn $name(
                req: &BlendRequest<'_>,
                level: &MipLevel<Rgb565>,
                dst: &mut [Rgb565],
                stride: usize,
                s: &mut Scratch,
            ) {
                super::run(req, level, dst, stride, s)
            }
        };
    }

    kernel!(run_avx2, AVX2 = ["avx2"]);
    kernel!(
        run_avx512,
        AVX512 = ["avx2", "avx512f", "avx512bw", "avx512vl"]
    );

    /// The features `detected` knows (and every one it knows).
    #[cfg(test)]
    pub(super) const DETECTABLE: &[&str] = &["avx2", "avx512f", "avx512bw", "avx512vl"];

    /// Whether the CPU has `feature`; false for a name not listed here.
    pub(super) fn detected(feature: &str) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match feature {
                "avx2" => std::arch::is_x86_feature_detected!("avx2"),
                "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
                "avx512bw" => std::arch::is_x86_feature_detected!("avx512bw"),
                "avx512vl" => std::arch::is_x86_feature_detected!("avx512vl"),
                _ => false,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = feature;
            false
        }
    }

    /// Runs `kernel`, which the caller made sure this CPU supports.
    #[inline]
    pub(super) fn run(
        kernel: Kernel,
        req: &BlendRequest<'_>,
        level: &MipLevel<Rgb565>,
        dst: &mut [Rgb565],
        stride: usize,
        s: &mut Scratch,
    ) {
        debug_assert!(kernel.is_supported(), "{kernel} is not supported here");
        match kernel {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: callers run only a kernel that `is_supported()`: the
            // CPU has every feature in `AVX2`, which are exactly the features
            // `run_avx2` is compiled with (both come from one `kernel!` list).
            Kernel::Avx2 => unsafe { run_avx2(req, level, dst, stride, s) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above, with `AVX512` and `run_avx512`.
            Kernel::Avx512 => unsafe { run_avx512(req, level, dst, stride, s) },
            _ => super::run(req, level, dst, stride, s),
        }
    }
}

fn new_scratch() -> Box<Scratch> {
    Box::new(Scratch {
        tex: [Rgb565(0); N],
        tex_b: [Rgb565(0); N],
        light: Rgb16::new(),
        step: Rgb16::new(),
        h: [Rgb16::new(), Rgb16::new()],
        samples: Rgb16::new(),
    })
}

/// Walks the texture rows of a request, wrapping without a division per row.
struct TextureRows<'t> {
    level: &'t MipLevel<Rgb565>,
    x0: usize,
    y: u32,
}

impl<'t> TextureRows<'t> {
    fn new(level: &'t MipLevel<Rgb565>, u0: i32, v0: i32) -> Self {
        TextureRows {
            level,
            x0: i64::from(u0).rem_euclid(i64::from(level.width())) as usize,
            y: i64::from(v0).rem_euclid(i64::from(level.height())) as u32,
        }
    }

    /// The current row, then moves down one.
    #[inline]
    fn next_row(&mut self) -> &'t [Rgb565] {
        let row = self.level.row(self.y);
        self.y += 1;
        if self.y == self.level.height() {
            self.y = 0;
        }
        row
    }
}

#[inline(always)]
fn run(
    req: &BlendRequest<'_>,
    level: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
    s: &mut Scratch,
) {
    let w = req.width as usize;
    let h = req.height as usize;
    if w <= MAX_COLUMNS_WIDTH && h > w {
        return run_columns(req, level, dst, stride, s);
    }
    let map = req.light;
    let r = map.ratio_log2();
    let mip = req.mip;
    let mut rows = TextureRows::new(level, req.u0, req.v0);

    if mip >= r {
        // One sample or fewer per texel: each row's light is widened samples.
        let p = mip - r;
        let shift = 2 * r;
        for v in 0..h {
            let t = i64::from(req.light_v0) + v as i64;
            let row = sample_row(map, t << p);
            gather_widened(row, i64::from(req.light_u0), w, p, r, shift, &mut s.light);
            let tex = rows.next_row();
            blend_row::<false>(
                &mut dst[v * stride..][..w],
                tex,
                rows.x0,
                &mut s.tex,
                &mut s.light,
                &s.step,
            );
        }
        return;
    }

    let k = r - mip;
    let size = 1i64 << k;
    let shift = 2 * mip;
    let ls = i64::from(req.light_u0);
    let fx0 = (ls & (size - 1)) as usize;
    let t0 = i64::from(req.light_v0);
    let mut j = t0 >> k;
    let mut fy = t0 & (size - 1);
    let mut v = 0usize;
    let mut top = 0;
    horizontal(map, j, ls, w, k, r, shift, &mut s.samples, &mut s.h[top]);
    while v < h {
        horizontal(
            map,
            j + 1,
            ls,
            w,
            k,
            r,
            shift,
            &mut s.samples,
            &mut s.h[1 - top],
        );
        band_start(
            &s.h[top],
            &s.h[1 - top],
            fx0,
            w,
            k,
            fy as u16,
            &mut s.light,
            &mut s.step,
        );
        let band_rows = ((size - fy) as usize).min(h - v);
        // Two rows a kernel pass: the light is loaded and stored once for
        // both (the second row's is the first's plus the step).
        for _ in 0..band_rows / 2 {
            let tex_a = rows.next_row();
            let tex_b = rows.next_row();
            let (a, b) = dst[v * stride..].split_at_mut(stride);
            blend_two_rows(
                &mut a[..w],
                &mut b[..w],
                tex_a,
                tex_b,
                rows.x0,
                &mut s.tex,
                &mut s.tex_b,
                &mut s.light,
                &s.step,
            );
            v += 2;
        }
        if band_rows % 2 == 1 {
            let tex = rows.next_row();
            blend_row::<true>(
                &mut dst[v * stride..][..w],
                tex,
                rows.x0,
                &mut s.tex,
                &mut s.light,
                &s.step,
            );
            v += 1;
        }
        top = 1 - top;
        j += 1;
        fy = 0;
    }
}

/// Requests at most this wide and taller than wide are blended column by
/// column ([`run_columns`]): a row of one texel costs a whole row's set-up.
const MAX_COLUMNS_WIDTH: usize = 4;

/// The transposed path for slivers (`1×N`): each column of the request is
/// blended as if it were a row. The light down a column is the same
/// two-stage interpolation as across a row, in the other order: first the
/// column's value `H_j` in each sample row (`(S−fx)·a + fx·b`), then those
/// upsampled by `S` down the column (`(S−fy)·H_j + fy·H_{j+1}`, which is the
/// row path's `S·H_j + fy·step` regrouped, so the same integers). The
/// column's texels are gathered into a row, run through the kernel, and
/// scattered into the destination.
#[inline(always)]
fn run_columns(
    req: &BlendRequest<'_>,
    level: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
    s: &mut Scratch,
) {
    let (w, h) = (req.width as usize, req.height as usize);
    let map = req.light;
    let r = map.ratio_log2();
    let mip = req.mip;
    let t0 = i64::from(req.light_v0);
    for c in 0..w {
        // The texels of column `c`, wrapping down the texture.
        let rows = TextureRows::new(level, req.u0, req.v0);
        let tw = level.width() as usize;
        let x = (rows.x0 + c) % tw;
        let texels = level.texels();
        let mut y = rows.y as usize;
        let mut filled = 0;
        while filled < h {
            let n = (level.height() as usize - y).min(h - filled);
            for (t, row) in s.tex[filled..filled + n]
                .iter_mut()
                .zip(texels[y * tw + x..].chunks(tw))
            {
                *t = row[0];
            }
            filled += n;
            y = 0;
        }
        let u = i64::from(req.light_u0) + c as i64;
        if mip >= r {
            let p = mip - r;
            let shift = 2 * r;
            let [lr, lg, lb] = s.light.channels_mut();
            for v in 0..h {
                let row = sample_row(map, (t0 + v as i64) << p);
                let i = (u << p).clamp(0, row.len() as i64 - 1) as usize;
                let [x, y, z] = widen_lookup(row[i], r, shift);
                (lr[v], lg[v], lb[v]) = (x, y, z);
            }
        } else {
            let k = r - mip;
            let size = 1usize << k;
            let shift = 2 * mip;
            let (i, fx) = (u >> k, (u & (size as i64 - 1)) as u16);
            let fy0 = (t0 & (size as i64 - 1)) as usize;
            let blocks = (fy0 + h).div_ceil(size);
            let j0 = t0 >> k;
            let col = &mut s.samples;
            for n in 0..=blocks {
                let row = sample_row(map, j0 + n as i64);
                let last = row.len() as i64 - 1;
                let a = widen_lookup(row[i.clamp(0, last) as usize], r, shift);
                let b = widen_lookup(row[(i + 1).clamp(0, last) as usize], r, shift);
                for ch in 0..3 {
                    col.c[ch][n] = a[ch]
                        .wrapping_mul(size as u16 - fx)
                        .wrapping_add(b[ch].wrapping_mul(fx));
                }
            }
            let up = &mut s.h[0];
            for ch in 0..3 {
                let a = &col.c[ch][..blocks + 1];
                let o = &mut up.c[ch][..blocks * size];
                match k {
                    1 => upsample::<2>(a, o),
                    2 => upsample::<4>(a, o),
                    3 => upsample::<8>(a, o),
                    _ => upsample::<16>(a, o),
                }
                s.light.c[ch][..h].copy_from_slice(&up.c[ch][fy0..fy0 + h]);
            }
        }
        kernel::<false>(&mut s.tex_b[..h], &s.tex[..h], &mut s.light, &s.step, 0);
        for (v, t) in s.tex_b[..h].iter().enumerate() {
            dst[v * stride + c] = *t;
        }
    }
}

/// Sample row `j` of the map, clamped.
#[inline(always)]
fn sample_row(map: &IlluminationMap, j: i64) -> &[LightSample] {
    let width = map.width() as usize;
    let j = j.clamp(0, i64::from(map.height()) - 1) as usize;
    &map.samples()[j * width..][..width]
}

/// Widens one sample, shifted up by `shift`.
#[inline(always)]
fn widen(s: LightSample, r: u32, shift: u32) -> [u16; 3] {
    [
        widen_rb(s.r5(), r) << shift,
        widen_g(s.g6(), r) << shift,
        widen_rb(s.b5(), r) << shift,
    ]
}

/// [`widen`] by table, for one sample at a time (the computed form is for
/// loops the compiler vectorises).
#[inline(always)]
fn widen_lookup(s: LightSample, r: u32, shift: u32) -> [u16; 3] {
    let t = &WIDENING[r as usize];
    [
        t.rb[s.r5() as usize] << shift,
        t.g[s.g6() as usize] << shift,
        t.rb[s.b5() as usize] << shift,
    ]
}

/// `out[c][n] = widened(row[clamp((first + n) << p)])` for `n < count`: the
/// contiguous, unclamped stretch in a loop the compiler vectorises, the rest
/// one by one.
#[inline(always)]
fn gather_widened<const M: usize>(
    row: &[LightSample],
    first: i64,
    count: usize,
    p: u32,
    r: u32,
    shift: u32,
    out: &mut Rgb16<M>,
) {
    let last = row.len() as i64 - 1;
    let [or, og, ob] = out.channels_mut();
    if p == 0 && first >= 0 && first + count as i64 - 1 <= last {
        let src = &row[first as usize..][..count];
        for (((s, r_), g), b) in src
            .iter()
            .zip(&mut or[..count])
            .zip(&mut og[..count])
            .zip(&mut ob[..count])
        {
            let [x, y, z] = widen(*s, r, shift);
            *r_ = x;
            *g = y;
            *b = z;
        }
        return;
    }
    for n in 0..count {
        let i = ((first + n as i64) << p).clamp(0, last) as usize;
        let [x, y, z] = widen(row[i], r, shift);
        or[n] = x;
        og[n] = y;
        ob[n] = z;
    }
}

impl<const M: usize> Rgb16<M> {
    #[inline]
    fn channels_mut(&mut self) -> [&mut [u16]; 3] {
        let [a, b, c] = &mut self.c;
        [&mut a[..], &mut b[..], &mut c[..]]
    }
}

/// `H_j` for the request, scaled by `S = 2^k`, starting at the sample at or
/// before the first texel: `out[fx0 + u]` is texel `u`'s value.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn horizontal<const M: usize>(
    map: &IlluminationMap,
    j: i64,
    ls: i64,
    w: usize,
    k: u32,
    r: u32,
    shift: u32,
    samples: &mut Rgb16<M>,
    out: &mut Rgb16<NH>,
) {
    let size = 1usize << k;
    let fx0 = (ls & (size as i64 - 1)) as usize;
    let blocks = (fx0 + w).div_ceil(size);
    let row = sample_row(map, j);
    gather_widened(row, ls >> k, blocks + 1, 0, r, shift, samples);
    for c in 0..3 {
        let a = &samples.c[c][..blocks + 1];
        let o = &mut out.c[c][..blocks * size];
        match k {
            1 => upsample::<2>(a, o),
            2 => upsample::<4>(a, o),
            3 => upsample::<8>(a, o),
            _ => upsample::<16>(a, o),
        }
    }
}

/// Linear upsampling by `S`: `out[n·S + f] = (S − f)·a[n] + f·a[n+1]`.
///
/// Written with an index and a constant `S` so that the compiler sees an
/// interleaved store group and vectorises it.
#[inline(always)]
fn upsample<const S: usize>(a: &[u16], out: &mut [u16]) {
    let blocks = out.len() / S;
    let a = &a[..blocks + 1];
    let out = &mut out[..blocks * S];
    for n in 0..blocks {
        let (x, y) = (a[n], a[n + 1]);
        for f in 0..S {
            out[n * S + f] = x
                .wrapping_mul((S - f) as u16)
                .wrapping_add(y.wrapping_mul(f as u16));
        }
    }
}

/// Light and step at row `fy` of a band: `S·top + fy·step`, `bot − top`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn band_start(
    top: &Rgb16<NH>,
    bot: &Rgb16<NH>,
    fx0: usize,
    w: usize,
    k: u32,
    fy: u16,
    light: &mut Rgb16<N>,
    step: &mut Rgb16<N>,
) {
    for c in 0..3 {
        let t = &top.c[c][fx0..fx0 + w];
        let b = &bot.c[c][fx0..fx0 + w];
        for (((l, s), t), b) in light.c[c][..w]
            .iter_mut()
            .zip(&mut step.c[c][..w])
            .zip(t)
            .zip(b)
        {
            let d = b.wrapping_sub(*t);
            *s = d;
            *l = (t << k).wrapping_add(d.wrapping_mul(fy));
        }
    }
}

/// One output row: splits the wrapped texture row into contiguous pieces
/// (or gathers it when the texture is narrow) and runs the kernel on each.
#[inline(always)]
fn blend_row<const STEP: bool>(
    dst: &mut [Rgb565],
    tex_row: &[Rgb565],
    x0: usize,
    scratch: &mut [Rgb565; N],
    light: &mut Rgb16<N>,
    step: &Rgb16<N>,
) {
    let w = dst.len();
    let tw = tex_row.len();
    if x0 + w <= tw {
        kernel::<STEP>(dst, &tex_row[x0..x0 + w], light, step, 0);
        return;
    }
    if tw < 32 {
        let mut filled = 0;
        let mut x = x0;
        while filled < w {
            let n = (tw - x).min(w - filled);
            scratch[filled..filled + n].copy_from_slice(&tex_row[x..x + n]);
            filled += n;
            x = 0;
        }
        kernel::<STEP>(dst, &scratch[..w], light, step, 0);
        return;
    }
    let mut u = 0;
    let mut x = x0;
    while u < w {
        let n = (tw - x).min(w - u);
        kernel::<STEP>(&mut dst[u..u + n], &tex_row[x..x + n], light, step, u);
        u += n;
        x = 0;
    }
}

/// Two output rows of a band, `a` and the one below it `b`, whose texture
/// rows start at the same column `x0` (so they wrap at the same place):
/// [`blend_row`] for both in one pass of [`kernel_two`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blend_two_rows(
    a: &mut [Rgb565],
    b: &mut [Rgb565],
    tex_a: &[Rgb565],
    tex_b: &[Rgb565],
    x0: usize,
    scratch_a: &mut [Rgb565; N],
    scratch_b: &mut [Rgb565; N],
    light: &mut Rgb16<N>,
    step: &Rgb16<N>,
) {
    let w = a.len();
    let tw = tex_a.len();
    if x0 + w <= tw {
        kernel_two(a, b, &tex_a[x0..x0 + w], &tex_b[x0..x0 + w], light, step, 0);
        return;
    }
    if tw < 32 {
        let mut filled = 0;
        let mut x = x0;
        while filled < w {
            let n = (tw - x).min(w - filled);
            scratch_a[filled..filled + n].copy_from_slice(&tex_a[x..x + n]);
            scratch_b[filled..filled + n].copy_from_slice(&tex_b[x..x + n]);
            filled += n;
            x = 0;
        }
        kernel_two(a, b, &scratch_a[..w], &scratch_b[..w], light, step, 0);
        return;
    }
    let mut u = 0;
    let mut x = x0;
    while u < w {
        let n = (tw - x).min(w - u);
        kernel_two(
            &mut a[u..u + n],
            &mut b[u..u + n],
            &tex_a[x..x + n],
            &tex_b[x..x + n],
            light,
            step,
            u,
        );
        u += n;
        x = 0;
    }
}

/// One texel times its light, per channel, rounded and clamped, repacked.
#[inline(always)]
fn modulate(t: u16, lr: u16, lg: u16, lb: u16) -> Rgb565 {
    let r = mul_round(t >> 11, lr).min(31);
    let g = mul_round((t >> 5) & 63, lg).min(63);
    let b = mul_round(t & 31, lb).min(31);
    Rgb565((r << 11) | (g << 5) | b)
}

/// [`kernel`] with `STEP` for two rows: `a` with the light, `b` with the
/// light plus the step; the light moves on by two steps.
#[inline(always)]
fn kernel_two(
    a: &mut [Rgb565],
    b: &mut [Rgb565],
    tex_a: &[Rgb565],
    tex_b: &[Rgb565],
    light: &mut Rgb16<N>,
    step: &Rgb16<N>,
    at: usize,
) {
    let n = a.len();
    let [lr, lg, lb] = &mut light.c;
    let (lr, lg, lb) = (
        &mut lr[at..at + n],
        &mut lg[at..at + n],
        &mut lb[at..at + n],
    );
    let (sr, sg, sb) = (
        &step.c[0][at..at + n],
        &step.c[1][at..at + n],
        &step.c[2][at..at + n],
    );
    let (b, tex_a, tex_b) = (&mut b[..n], &tex_a[..n], &tex_b[..n]);
    for u in 0..n {
        let (r0, g0, b0) = (lr[u], lg[u], lb[u]);
        let (r1, g1, b1) = (
            r0.wrapping_add(sr[u]),
            g0.wrapping_add(sg[u]),
            b0.wrapping_add(sb[u]),
        );
        a[u] = modulate(tex_a[u].0, r0, g0, b0);
        b[u] = modulate(tex_b[u].0, r1, g1, b1);
        lr[u] = r1.wrapping_add(sr[u]);
        lg[u] = g1.wrapping_add(sg[u]);
        lb[u] = b1.wrapping_add(sb[u]);
    }
}

/// `(c · light + 2^13) >> 14` with 16-bit lanes: `4c · light` split into its
/// high half plus the carry of adding 2^15 to its low half.
#[inline(always)]
fn mul_round(c: u16, light: u16) -> u16 {
    let c4 = c << 2;
    let hi = ((u32::from(c4) * u32::from(light)) >> 16) as u16;
    let lo = c4.wrapping_mul(light);
    hi + (lo >> 15)
}

/// The row kernel: `dst[u] = tex[u] × light[at + u]` per channel, clamped;
/// with `STEP`, also `light += step` for the next row.
#[inline(always)]
fn kernel<const STEP: bool>(
    dst: &mut [Rgb565],
    tex: &[Rgb565],
    light: &mut Rgb16<N>,
    step: &Rgb16<N>,
    at: usize,
) {
    let n = dst.len();
    let [lr, lg, lb] = &mut light.c;
    let (lr, lg, lb) = (
        &mut lr[at..at + n],
        &mut lg[at..at + n],
        &mut lb[at..at + n],
    );
    let (sr, sg, sb) = (
        &step.c[0][at..at + n],
        &step.c[1][at..at + n],
        &step.c[2][at..at + n],
    );
    let tex = &tex[..n];
    for u in 0..n {
        dst[u] = modulate(tex[u].0, lr[u], lg[u], lb[u]);
        if STEP {
            lr[u] = lr[u].wrapping_add(sr[u]);
            lg[u] = lg[u].wrapping_add(sg[u]);
            lb[u] = lb[u].wrapping_add(sb[u]);
        }
    }
}
