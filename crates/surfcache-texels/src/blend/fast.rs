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
//! which is the reference's bilinear sum regrouped. `H_j` is made by
//! upsampling the few samples of row `j` that the request touches by `S` (a
//! loop specialised for each `S`), copied from the map's widened planes
//! (widened once, when the map was built). The kernel reads `H_j` and
//! `H_{j+1}` and makes `step` and the light of up to four rows of a band in
//! registers, a block of texels at a time: no light row is stored. At levels
//! where a texel is one sample or less apart (`k = 0`), each row's light is
//! the widened samples themselves, copied and scaled.
//!
//! Scratch rows live in a thread-local buffer, so a call neither allocates
//! nor clears kilobytes of stack for a small surface.

use std::cell::RefCell;

use super::{BlendError, BlendRequest, MAX_SURFACE_SIZE, validate};
use crate::format::Rgb565;
use crate::light::{IlluminationMap, LightSample, widen_g, widen_rb};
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
    /// Texture rows unwrapped when a request wraps across the texture (four:
    /// a kernel pass may write four rows); the column path gathers a column
    /// into the first and blends it into the second.
    tex: [[Rgb565; N]; 4],
    /// Light samples of one column, before widening (the column path: two
    /// samples a sample row, so widening those is cheaper than three
    /// strided reads of the widened planes).
    raw: [[LightSample; N]; 2],
    light: Rgb16<NH>,
    /// `H_j` and `H_{j+1}`, used in turn (swapping indices, not kilobytes).
    h: [Rgb16<NH>; 2],
    samples: Rgb16<{ N + 2 }>,
}

impl Scratch {
    fn boxed() -> Box<Scratch> {
        Box::new(Scratch {
            tex: [[Rgb565(0); N]; 4],
            raw: [[LightSample(0); N]; 2],
            light: Rgb16::new(),
            h: [Rgb16::new(), Rgb16::new()],
            samples: Rgb16::new(),
        })
    }
}

thread_local! {
    static SCRATCH: RefCell<Box<Scratch>> = RefCell::new(Scratch::boxed());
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

/// [`blend`] with the texture texels taken from `texels` in place of
/// `request.texture`'s level `request.mip`, which is not read: output
/// texel `(u, v)` is `texels`' texel `(u0 + u, v0 + v)` (wrapping) times the
/// light at `(light_u0 + u, light_v0 + v)` of level `mip`, as in every
/// blend. For a surface whose texels are no rectangle of its texture (a
/// rotated or tinted stage), built apart first. Texel for texel the same as
/// [`blend_texels_reference`](super::blend_texels_reference).
pub fn blend_texels(
    request: &BlendRequest<'_>,
    texels: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    super::validate_texels(request, dst.len(), stride)?;
    run_level(Kernel::best(), request, texels, dst, stride);
    Ok(())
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
    run_level(kernel, request, level, dst, stride);
    Ok(())
}

/// Runs `kernel` on a validated request reading `level`.
fn run_level(
    kernel: Kernel,
    request: &BlendRequest<'_>,
    level: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
) {
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut scratch) => dispatch(kernel, request, level, dst, stride, &mut scratch),
        // Only reachable if a blend runs inside a blend on one thread.
        Err(_) => dispatch(kernel, request, level, dst, stride, &mut Scratch::boxed()),
    });
}

/// A compiled variant of the fast blend, named by the instruction set it is
/// compiled for ([`Isa`](crate::cpu::Isa)): the same Rust source, compiled
/// with more CPU features so that the compiler vectorises it with wider
/// registers (the baseline, SSE2 on x86-64, has 8 lanes of 16 bits, AVX2
/// 16, AVX-512 32). Every variant gives the same texels; [`blend`] runs
/// [`Kernel::best`].
pub type Kernel = crate::cpu::Isa;

/// Runs the row path or, for a sliver, the column path, compiled for
/// `kernel`, which the caller made sure this CPU supports.
#[inline]
fn dispatch(
    kernel: Kernel,
    req: &BlendRequest<'_>,
    level: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
    s: &mut Scratch,
) {
    if by_columns(req) {
        columns_with(kernel, req, level, dst, stride, s)
    } else {
        rows_with(kernel, req, level, dst, stride, s)
    }
}

crate::multiversion! {
    /// [`run`] (the row path) compiled for `isa`.
    fn rows_with(
        req: &BlendRequest<'_>,
        level: &MipLevel<Rgb565>,
        dst: &mut [Rgb565],
        stride: usize,
        s: &mut Scratch,
    ) = run;
    Avx2: rows_avx2 = run,
    Avx512: rows_avx512 = run,
}

crate::multiversion! {
    /// [`run_columns`] compiled for `isa`: a function of its own in each
    /// variant, out of line (inlined beside the row path, a change to it
    /// changed the row path's code as well).
    fn columns_with(
        req: &BlendRequest<'_>,
        level: &MipLevel<Rgb565>,
        dst: &mut [Rgb565],
        stride: usize,
        s: &mut Scratch,
    ) = run_columns;
    Avx2: columns_avx2 = run_columns,
    Avx512: columns_avx512 = run_columns,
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
    debug_assert!(!by_columns(req), "a sliver goes to run_columns");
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
            let row = widened_row(map, t << p);
            gather_widened(row, i64::from(req.light_u0), w, p, shift, &mut s.light);
            let tex = rows.next_row();
            blend_rows::<1, false>(
                [&mut dst[v * stride..][..w]],
                [tex],
                rows.x0,
                &mut s.tex,
                &BandLight::flat(&s.light, 0),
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
    horizontal(map, j, ls, w, k, shift, &mut s.samples, &mut s.h[top]);
    while v < h {
        horizontal(
            map,
            j + 1,
            ls,
            w,
            k,
            shift,
            &mut s.samples,
            &mut s.h[1 - top],
        );
        let band_rows = ((size - fy) as usize).min(h - v);
        let mut f = fy as u16;
        let mut left = band_rows;
        // Up to four rows a kernel pass, the light of each made in
        // registers from the two sample rows: nothing is stored but texels.
        while left > 0 {
            let n = left.min(4);
            let light = BandLight {
                top: s.h[top].c.each_ref().map(|c| &c[fx0..]),
                bot: s.h[1 - top].c.each_ref().map(|c| &c[fx0..]),
                k,
                fy: f,
            };
            let d = &mut dst[v * stride..];
            let x0 = rows.x0;
            match n {
                4 => {
                    let t = [(); 4].map(|_| rows.next_row());
                    blend_rows::<4, true>(rows_mut(d, stride, w), t, x0, &mut s.tex, &light)
                }
                3 => {
                    let t = [(); 3].map(|_| rows.next_row());
                    blend_rows::<3, true>(rows_mut(d, stride, w), t, x0, &mut s.tex, &light)
                }
                2 => {
                    let t = [(); 2].map(|_| rows.next_row());
                    blend_rows::<2, true>(rows_mut(d, stride, w), t, x0, &mut s.tex, &light)
                }
                _ => {
                    let t = [rows.next_row()];
                    blend_rows::<1, true>(rows_mut(d, stride, w), t, x0, &mut s.tex, &light)
                }
            }
            v += n;
            left -= n;
            f += n as u16;
        }
        top = 1 - top;
        j += 1;
        fy = 0;
    }
}

/// Requests at most this wide and taller than wide are blended column by
/// column ([`run_columns`]): a row of one texel costs a whole row's set-up.
const MAX_COLUMNS_WIDTH: usize = 4;

/// Whether `req` is blended column by column ([`run_columns`]) rather than
/// row by row ([`run`]).
#[inline(always)]
fn by_columns(req: &BlendRequest<'_>) -> bool {
    let (w, h) = (req.width as usize, req.height as usize);
    w <= MAX_COLUMNS_WIDTH && h > w
}

/// The transposed path for slivers (`1×N`): each column of the request is
/// blended as if it were a row. The light down a column is the same
/// two-stage interpolation as across a row, in the other order: first the
/// column's value `H_j` in each sample row (`(S−fx)·a + fx·b`), then those
/// upsampled by `S` down the column (`(S−fy)·H_j + fy·H_{j+1}`, which is the
/// row path's `S·H_j + fy·step` regrouped, so the same integers).
///
/// A column touches one or two samples of each sample row, at the same
/// index in every row: those are copied out first (the only loads a row
/// apart), then widened and interpolated in loops over the column that the
/// compiler vectorises like the row path's. The column's texels are
/// gathered into a row, run through the kernel, and scattered into the
/// destination.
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
    let start = TextureRows::new(level, req.u0, req.v0);
    let (tw, th) = (level.width() as usize, level.height() as usize);
    let [column, blended, ..] = &mut s.tex;
    for c in 0..w {
        // The texels of column `c`, wrapping down the texture.
        let x = (start.x0 + c) % tw;
        let texels = level.texels();
        // A column taller than the texture repeats itself every `th` rows:
        // those are gathered once (strided loads, a line each) and copied.
        let once = h.min(th);
        let mut y = start.y as usize;
        let mut filled = 0;
        while filled < once {
            let n = (th - y).min(once - filled);
            strided::gather(&texels[y * tw + x..], tw, &mut column[filled..filled + n]);
            filled += n;
            y = 0;
        }
        while filled < h {
            let n = once.min(h - filled);
            column.copy_within(..n, filled);
            filled += n;
        }
        let u = i64::from(req.light_u0) + c as i64;
        let at = if mip >= r {
            // One sample or fewer per texel: the column's light is the
            // widened sample at its corner in every row.
            let p = mip - r;
            let raw = &mut s.raw[0][..h];
            column_samples(map, map.samples(), u << p, t0 << p, 1 << p, raw);
            let [lr, lg, lb] = s.light.channels_mut();
            for (((s, lr), lg), lb) in raw
                .iter()
                .zip(&mut lr[..h])
                .zip(&mut lg[..h])
                .zip(&mut lb[..h])
            {
                [*lr, *lg, *lb] = widen(*s, r, 2 * r);
            }
            0
        } else {
            let k = r - mip;
            let size = 1usize << k;
            let shift = 2 * mip;
            let fx = (u & (size as i64 - 1)) as u16;
            let fy0 = (t0 & (size as i64 - 1)) as usize;
            let blocks = (fy0 + h).div_ceil(size);
            let [ra, rb] = &mut s.raw;
            let (ra, rb) = (&mut ra[..blocks + 1], &mut rb[..blocks + 1]);
            column_samples(map, map.samples(), u >> k, t0 >> k, 1, ra);
            column_samples(map, map.samples(), (u >> k) + 1, t0 >> k, 1, rb);
            let [cr, cg, cb] = s.samples.channels_mut();
            for ((((a, b), cr), cg), cb) in ra
                .iter()
                .zip(rb.iter())
                .zip(&mut cr[..blocks + 1])
                .zip(&mut cg[..blocks + 1])
                .zip(&mut cb[..blocks + 1])
            {
                let (a, b) = (widen(*a, r, shift), widen(*b, r, shift));
                let lerp = |a: u16, b: u16| {
                    a.wrapping_mul(size as u16 - fx)
                        .wrapping_add(b.wrapping_mul(fx))
                };
                (*cr, *cg, *cb) = (lerp(a[0], b[0]), lerp(a[1], b[1]), lerp(a[2], b[2]));
            }
            for ch in 0..3 {
                upsample_by(
                    k,
                    &s.samples.c[ch][..blocks + 1],
                    &mut s.light.c[ch][..blocks * size],
                );
            }
            fy0
        };
        kernel_rows::<1, false>(
            [&mut blended[..h]],
            [&column[..h]],
            &BandLight::flat(&s.light, at),
        );
        strided::scatter(&blended[..h], &mut dst[c..], stride);
    }
}

/// `out[n] = row (first_row + n)[first]` of a plane of the map (`width ×
/// height`, row-major), both clamped to the grid, rows `row_step` apart: the
/// samples down one column.
#[inline(always)]
fn column_samples<T: Copy>(
    map: &IlluminationMap,
    plane: &[T],
    first: i64,
    first_row: i64,
    row_step: i64,
    out: &mut [T],
) {
    let width = map.width() as usize;
    let i = first.clamp(0, width as i64 - 1) as usize;
    let height = i64::from(map.height());
    let column = &plane[i..];
    // Rows above the grid take its first row, rows below its last; the
    // ones in between are `row_step · width` samples apart.
    let above = if first_row >= 0 {
        0
    } else {
        ((-first_row + row_step - 1) / row_step).min(out.len() as i64) as usize
    };
    // The first row inside (if any is), and how many follow it inside.
    let j0 = first_row + above as i64 * row_step;
    let inside = ((height - j0 + row_step - 1) / row_step).clamp(0, (out.len() - above) as i64);
    let (top, rest) = out.split_at_mut(above);
    let (mid, bottom) = rest.split_at_mut(inside as usize);
    top.fill(column[0]);
    if !mid.is_empty() {
        strided::gather(
            &column[j0 as usize * width..],
            row_step as usize * width,
            mid,
        );
    }
    bottom.fill(column[(height as usize - 1) * width]);
}

/// Copies to and from every `stride`-th element of a slice: the column
/// path's loads and stores a row apart, where a bounds check per element
/// was a third of the loop's instructions (callgrind: 8 instructions a
/// texel for the scatter, 6 without), checked once per call instead.
mod strided {
    #![allow(unsafe_code)]

    /// `out[n] = src[n · stride]` for every `n < out.len()`.
    ///
    /// Panics if `src` is too short for that.
    #[inline(always)]
    pub(super) fn gather<T: Copy>(src: &[T], stride: usize, out: &mut [T]) {
        let Some(last) = out.len().checked_sub(1) else {
            return;
        };
        assert!(last.checked_mul(stride).is_some_and(|i| i < src.len()));
        let p = src.as_ptr();
        // Four a pass: the loop's own counting is most of the instructions
        // of one element a pass.
        let mut quads = out.chunks_exact_mut(4);
        let mut n = 0;
        for o in &mut quads {
            // SAFETY: n + 3 ≤ last, so every index is at most last · stride
            // < src.len() (asserted above, without overflow).
            unsafe {
                o[0] = *p.add(n * stride);
                o[1] = *p.add((n + 1) * stride);
                o[2] = *p.add((n + 2) * stride);
                o[3] = *p.add((n + 3) * stride);
            }
            n += 4;
        }
        for o in quads.into_remainder() {
            // SAFETY: n ≤ last, so n · stride < src.len() (as above).
            *o = unsafe { *p.add(n * stride) };
            n += 1;
        }
    }

    /// `dst[n · stride] = src[n]` for every `n < src.len()`.
    ///
    /// Panics if `dst` is too short for that.
    #[inline(always)]
    pub(super) fn scatter<T: Copy>(src: &[T], dst: &mut [T], stride: usize) {
        let Some(last) = src.len().checked_sub(1) else {
            return;
        };
        assert!(last.checked_mul(stride).is_some_and(|i| i < dst.len()));
        let p = dst.as_mut_ptr();
        let mut quads = src.chunks_exact(4);
        let mut n = 0;
        for s in &mut quads {
            // SAFETY: n + 3 ≤ last, so every index is at most last · stride
            // < dst.len() (asserted above, without overflow); `dst` is
            // borrowed mutably for the whole call.
            unsafe {
                *p.add(n * stride) = s[0];
                *p.add((n + 1) * stride) = s[1];
                *p.add((n + 2) * stride) = s[2];
                *p.add((n + 3) * stride) = s[3];
            }
            n += 4;
        }
        for s in quads.remainder() {
            // SAFETY: n ≤ last, so n · stride < dst.len() (as above).
            unsafe { *p.add(n * stride) = *s };
            n += 1;
        }
    }
}

/// Widens one sample, shifted up by `shift` (the column path, which widens
/// the two samples a sample row it reads).
#[inline(always)]
fn widen(s: LightSample, r: u32, shift: u32) -> [u16; 3] {
    [
        widen_rb(s.r5(), r) << shift,
        widen_g(s.g6(), r) << shift,
        widen_rb(s.b5(), r) << shift,
    ]
}

/// Row `j` of the map's widened planes (red, green, blue), clamped.
#[inline(always)]
fn widened_row(map: &IlluminationMap, j: i64) -> [&[u16]; 3] {
    let width = map.width() as usize;
    let j = j.clamp(0, i64::from(map.height()) - 1) as usize;
    map.widened().map(|p| &p[j * width..][..width])
}

/// `out[c][n] = row[c][clamp((first + n) << p)] << shift` for `n < count`:
/// the contiguous, unclamped stretch in a loop the compiler vectorises, the
/// rest one by one.
#[inline(always)]
fn gather_widened<const M: usize>(
    row: [&[u16]; 3],
    first: i64,
    count: usize,
    p: u32,
    shift: u32,
    out: &mut Rgb16<M>,
) {
    let [yr, yg, yb] = row;
    let last = yr.len() as i64 - 1;
    let [or, og, ob] = out.channels_mut();
    if p == 0 && first >= 0 && first + count as i64 - 1 <= last {
        let i = first as usize;
        let (yr, yg, yb) = (&yr[i..][..count], &yg[i..][..count], &yb[i..][..count]);
        for (n, ((r, g), b)) in or[..count]
            .iter_mut()
            .zip(&mut og[..count])
            .zip(&mut ob[..count])
            .enumerate()
        {
            (*r, *g, *b) = (yr[n] << shift, yg[n] << shift, yb[n] << shift);
        }
        return;
    }
    for n in 0..count {
        let i = ((first + n as i64) << p).clamp(0, last) as usize;
        (or[n], og[n], ob[n]) = (yr[i] << shift, yg[i] << shift, yb[i] << shift);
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
    shift: u32,
    samples: &mut Rgb16<M>,
    out: &mut Rgb16<NH>,
) {
    let size = 1usize << k;
    let fx0 = (ls & (size as i64 - 1)) as usize;
    let blocks = (fx0 + w).div_ceil(size);
    // The samples are copied (scaled, clamped) into `samples` first, rather
    // than upsampled straight from the map's planes: from a fixed-size
    // scratch row the compiler vectorises the upsampling for every length
    // (callgrind: 64×64 mip 0 read 19 % more instructions from the planes).
    gather_widened(widened_row(map, j), ls >> k, blocks + 1, 0, shift, samples);
    for c in 0..3 {
        upsample_by(
            k,
            &samples.c[c][..blocks + 1],
            &mut out.c[c][..blocks * size],
        );
    }
}

/// [`upsample`] by `S = 2^k`, `k` in `1..=4`, with `S` a constant in each arm.
#[inline(always)]
fn upsample_by(k: u32, a: &[u16], out: &mut [u16]) {
    match k {
        1 => upsample::<2>(a, out),
        2 => upsample::<4>(a, out),
        3 => upsample::<8>(a, out),
        _ => upsample::<16>(a, out),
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

/// The light a kernel pass reads: the two upsampled sample rows of a band,
/// `top = H_j` and `bot = H_{j+1}` (scaled by `S = 2^k`, the texel's
/// column at index 0), and the band row `fy` of the pass's first row. Row
/// `fy + i` is lit by `S·top + (fy + i)·(bot − top)`, the module doc's
/// regrouped bilinear sum. With `INTERP` false (`flat`), the light is `top`
/// itself, the same for every row.
struct BandLight<'a> {
    top: [&'a [u16]; 3],
    bot: [&'a [u16]; 3],
    k: u32,
    fy: u16,
}

impl<'a> BandLight<'a> {
    /// The light of `light`'s rows from column `at` on, as it is.
    fn flat(light: &'a Rgb16<NH>, at: usize) -> Self {
        let top = light.c.each_ref().map(|c| &c[at..]);
        BandLight {
            top,
            bot: top,
            k: 0,
            fy: 0,
        }
    }
}

/// `R` consecutive rows of `w` texels of `dst`, `stride` apart.
#[inline(always)]
fn rows_mut<const R: usize>(dst: &mut [Rgb565], stride: usize, w: usize) -> [&mut [Rgb565]; R] {
    let mut rest = dst;
    std::array::from_fn(|i| {
        let taken = std::mem::take(&mut rest);
        if i + 1 < R {
            let (row, tail) = taken.split_at_mut(stride);
            rest = tail;
            &mut row[..w]
        } else {
            &mut taken[..w]
        }
    })
}

/// `R` output rows of a band (consecutive, so they start at the same
/// texture column `x0` and wrap at the same place) in one [`kernel`] pass:
/// straight from the texture rows when the request does not wrap across
/// them, else from copies of them unwrapped into `scratch` (a copy is a few
/// instructions a texel; a pass per wrapped piece paid the kernel's partial
/// last block once per piece).
#[inline(always)]
fn blend_rows<const R: usize, const INTERP: bool>(
    dst: [&mut [Rgb565]; R],
    tex_rows: [&[Rgb565]; R],
    x0: usize,
    scratch: &mut [[Rgb565; N]],
    light: &BandLight<'_>,
) {
    let w = dst[0].len();
    let tw = tex_rows[0].len();
    if x0 + w <= tw {
        kernel_rows::<R, INTERP>(dst, tex_rows.map(|t| &t[x0..]), light);
        return;
    }
    let (scratch, _) = scratch.split_at_mut(R);
    let mut filled = 0;
    let mut x = x0;
    while filled < w {
        let n = (tw - x).min(w - filled);
        for (s, t) in scratch.iter_mut().zip(tex_rows) {
            s[filled..filled + n].copy_from_slice(&t[x..x + n]);
        }
        filled += n;
        x = 0;
    }
    let tex = std::array::from_fn(|i| &scratch[i][..]);
    kernel_rows::<R, INTERP>(dst, tex, light);
}

/// The kernel's block: texels a pass of its loop, a whole number of vector
/// registers of 16-bit lanes for every kernel (4 SSE2, 2 AVX2, 1 AVX-512).
const B: usize = 32;

/// `mulhi(a, b)`: the high half of the 32-bit product, one instruction a
/// vector (`pmulhuw`).
#[inline(always)]
fn mulhi(a: u16, b: u16) -> u16 {
    ((u32::from(a) * u32::from(b)) >> 16) as u16
}

/// One texel times its light, per channel, rounded and clamped, repacked:
/// `min(max, (c · L + 2^13) >> 14)` for each channel `c` (the module doc's
/// formula), without unpacking the texel.
///
/// Each channel is multiplied where it lies, moved to the top bits: red
/// (bits 15..11) as `t & 0xF800 = r·2^11`, blue as `t << 11 = b·2^11`,
/// green as `t & 0x07E0 = g·2^5`. The high half of the product is
/// `floor(r·L / 2^5)` (green: `floor(g·L / 2^11)`), and `floor((floor(x /
/// 2^a) + 2^(13−a)) / 2^(14−a)) = floor((x + 2^13) / 2^14)`, so adding
/// `2^8` (green: `2^2`) and dropping 9 (green: 3) more bits rounds exactly.
/// The clamp is a saturating add: with `0xC000` (green: `0xFE00`) added as
/// well, a result past 31 (63) overflows and saturates to all ones, which
/// reads as 31 (63) once the added bits are dropped, and the bits left in
/// place are the channel already shifted to its field.
#[inline(always)]
fn modulate(t: u16, lr: u16, lg: u16, lb: u16) -> u16 {
    let hr = mulhi(t & 0xF800, lr);
    let hg = mulhi(t & 0x07E0, lg);
    let hb = mulhi(t << 11, lb);
    let r = (hr.saturating_add(0xC100) << 2) & 0xF800;
    let g = (hg.saturating_add(0xFE04) & 0x01F8) << 2;
    let b = (hb.saturating_add(0xC100) << 2) >> 11;
    r | g | b
}

/// [`kernel`] for the rows of an array: the rows as separate arguments,
/// which is what lets the compiler take them for distinct slices when it
/// vectorises the kernel (through an array it cannot; measured: scalar code).
/// Rows past `R` are empty stand-ins.
#[inline(always)]
fn kernel_rows<const R: usize, const INTERP: bool>(
    dst: [&mut [Rgb565]; R],
    tex: [&[Rgb565]; R],
    light: &BandLight<'_>,
) {
    let (mut dst, mut tex) = (dst.into_iter(), tex.into_iter());
    let mut next = || {
        (
            dst.next().unwrap_or_default(),
            tex.next().unwrap_or_default(),
        )
    };
    let (a, ta) = next();
    let (b, tb) = next();
    let (c, tc) = next();
    let (d, td) = next();
    kernel::<R, INTERP>([a, b, c, d], [ta, tb, tc, td], light);
}

/// The row kernel, for `R` rows of a band at once (1 to 4): `dst[i][u] =
/// tex[i][u] × light(fy + i)[u]` per channel, rounded and clamped, the
/// [`BandLight`] made once a block for all the rows (the first row's, then
/// one add of the step a row). Only the first `R` of the rows are used.
///
/// `tex[i]` may be longer than `dst[i]`. It runs in whole blocks of [`B`]
/// texels, then one of `B / 2` if that many are left; a last, partial block
/// of `B / 2` reads its texels from a copy (unless the texture rows reach
/// that far) and writes its output to one, and reads the light past the
/// row's end (the scratch rows have room).
#[inline(always)]
fn kernel<const R: usize, const INTERP: bool>(
    [a, b, c, d]: [&mut [Rgb565]; 4],
    tex: [&[Rgb565]; 4],
    light: &BandLight<'_>,
) {
    const { assert!(R >= 1 && R <= 4) };
    let n = a.len();
    // The rows past `R` as empty slices, so that the compiler knows every
    // one it writes is distinct (separate bindings, not an array).
    let (b, c, d) = (
        if R >= 2 { &mut b[..n] } else { &mut b[..0] },
        if R >= 3 { &mut c[..n] } else { &mut c[..0] },
        if R >= 4 { &mut d[..n] } else { &mut d[..0] },
    );
    let mut u = 0;
    while u + B <= n {
        pass::<B, R, INTERP>(a, b, c, d, tex, light, u, None);
        u += B;
    }
    if n - u >= B / 2 {
        pass::<{ B / 2 }, R, INTERP>(a, b, c, d, tex, light, u, None);
        u += B / 2;
    }
    if u < n {
        pass::<{ B / 2 }, R, INTERP>(a, b, c, d, tex, light, u, Some(n - u));
    }
}

/// One block of `L` texels at `u` of the [`kernel`]'s rows; with `partial =
/// Some(rest)`, only `rest < L` texels are left: the texels are read from
/// copies if the rows are too short for a block, and the output goes to a
/// copy first.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pass<const L: usize, const R: usize, const INTERP: bool>(
    a: &mut [Rgb565],
    b: &mut [Rgb565],
    c: &mut [Rgb565],
    d: &mut [Rgb565],
    tex: [&[Rgb565]; 4],
    light: &BandLight<'_>,
    u: usize,
    partial: Option<usize>,
) {
    let top = light.top.map(|c| block::<_, L>(c, u));
    let bot = light.bot.map(|c| block::<_, L>(c, u));
    let Some(rest) = partial else {
        let mut none = [[Rgb565(0); L]; 3];
        let [nb, nc, nd] = &mut none;
        let none_t = [Rgb565(0); L];
        let (ob, tb) = if R >= 2 {
            (block_mut(b, u), block(tex[1], u))
        } else {
            (nb, &none_t)
        };
        let (oc, tc) = if R >= 3 {
            (block_mut(c, u), block(tex[2], u))
        } else {
            (nc, &none_t)
        };
        let (od, td) = if R >= 4 {
            (block_mut(d, u), block(tex[3], u))
        } else {
            (nd, &none_t)
        };
        let [tr, tg, tbl] = top;
        let [br, bg, bbl] = bot;
        let (k, fy) = (light.k, light.fy);
        kernel_block::<L, R, INTERP>(
            block_mut(a, u),
            ob,
            oc,
            od,
            block(tex[0], u),
            tb,
            tc,
            td,
            tr,
            tg,
            tbl,
            br,
            bg,
            bbl,
            k,
            fy,
        );
        return;
    };
    let mut out = [[Rgb565(0); L]; 4];
    let mut copies = [[Rgb565(0); L]; 4];
    // The texture rows often reach a block past the request (a scratch row
    // always does): read them there rather than copy.
    let t: [&[Rgb565; L]; 4] = if tex[..R].iter().all(|t| t.len() >= u + L) {
        std::array::from_fn(|i| if i < R { block(tex[i], u) } else { &copies[i] })
    } else {
        for (copy, t) in copies.iter_mut().zip(&tex[..R]) {
            copy[..rest].copy_from_slice(&t[u..u + rest]);
        }
        copies.each_ref()
    };
    let [oa, ob, oc, od] = &mut out;
    let [ta, tb, tc, td] = t;
    let [tr, tg, tbl] = top;
    let [br, bg, bbl] = bot;
    let (k, fy) = (light.k, light.fy);
    kernel_block::<L, R, INTERP>(
        oa, ob, oc, od, ta, tb, tc, td, tr, tg, tbl, br, bg, bbl, k, fy,
    );
    for (row, o) in [a, b, c, d].into_iter().zip(&out).take(R) {
        row[u..].copy_from_slice(&o[..rest]);
    }
}

/// `s[u..u + L]` as an array.
#[inline(always)]
fn block<T, const L: usize>(s: &[T], u: usize) -> &[T; L] {
    s[u..u + L].try_into().expect("a block is L long")
}

/// `s[u..u + L]` as an array, mutably.
#[inline(always)]
fn block_mut<T, const L: usize>(s: &mut [T], u: usize) -> &mut [T; L] {
    (&mut s[u..u + L]).try_into().expect("a block is L long")
}

/// [`kernel`] on one block of `L` texels: fixed-size arrays, so that the
/// loop is a few whole vectors with nothing left over. The light of the
/// first row is `S·top + fy·step`, `step = bot − top` (or `top` itself
/// without `INTERP`), and each row after adds the step.
///
/// Every row, texture row and light row is its own argument, and the rows
/// are written to a local block first, then copied out whole: with the rows
/// written in place, the compiler checked them against each other and the
/// light for overlaps at run time, every block (195 instructions a block of
/// four rows, callgrind), separate arguments or not.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn kernel_block<const L: usize, const R: usize, const INTERP: bool>(
    a: &mut [Rgb565; L],
    b: &mut [Rgb565; L],
    c: &mut [Rgb565; L],
    d: &mut [Rgb565; L],
    ta: &[Rgb565; L],
    tb: &[Rgb565; L],
    tc: &[Rgb565; L],
    td: &[Rgb565; L],
    tr: &[u16; L],
    tg: &[u16; L],
    tbl: &[u16; L],
    br: &[u16; L],
    bg: &[u16; L],
    bbl: &[u16; L],
    k: u32,
    fy: u16,
) {
    // The rows are written to a local block first and copied out whole: the
    // local cannot overlap anything the loop reads, so the compiler needs no
    // proof about the rows (written in place, it checked them for overlaps
    // at run time, every block).
    let mut out = [[Rgb565(0); L]; 4];
    let [oa, ob, oc, od] = &mut out;
    for u in 0..L {
        let (mut lr, mut lg, mut lb) = (tr[u], tg[u], tbl[u]);
        let (mut sr, mut sg, mut sb) = (0, 0, 0);
        if INTERP {
            (sr, sg, sb) = (
                br[u].wrapping_sub(lr),
                bg[u].wrapping_sub(lg),
                bbl[u].wrapping_sub(lb),
            );
            lr = (lr << k).wrapping_add(sr.wrapping_mul(fy));
            lg = (lg << k).wrapping_add(sg.wrapping_mul(fy));
            lb = (lb << k).wrapping_add(sb.wrapping_mul(fy));
        }
        let mut row = |out: &mut Rgb565, t: Rgb565| {
            *out = Rgb565(modulate(t.0, lr, lg, lb));
            lr = lr.wrapping_add(sr);
            lg = lg.wrapping_add(sg);
            lb = lb.wrapping_add(sb);
        };
        row(&mut oa[u], ta[u]);
        if R >= 2 {
            row(&mut ob[u], tb[u]);
        }
        if R >= 3 {
            row(&mut oc[u], tc[u]);
        }
        if R >= 4 {
            row(&mut od[u], td[u]);
        }
    }
    *a = out[0];
    if R >= 2 {
        *b = out[1];
    }
    if R >= 3 {
        *c = out[2];
    }
    if R >= 4 {
        *d = out[3];
    }
}
