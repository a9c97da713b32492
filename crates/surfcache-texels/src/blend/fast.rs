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
//! which is the reference's bilinear sum regrouped. At levels where a texel is
//! one sample or less apart (`k = 0`), each row's light is gathered directly.

use super::{BlendError, BlendRequest, MAX_SURFACE_SIZE, validate};
use crate::format::Rgb565;
use crate::light::{IlluminationMap, WIDENING, WideningTables};
use crate::texture::MipLevel;

const N: usize = MAX_SURFACE_SIZE as usize;

/// Three channels of light for up to 256 texels, 14 fractional bits.
struct LightRow {
    r: [u16; N],
    g: [u16; N],
    b: [u16; N],
}

impl LightRow {
    const fn new() -> Self {
        LightRow {
            r: [0; N],
            g: [0; N],
            b: [0; N],
        }
    }
}

/// Blends `request` into `dst`: output texel `(u, v)` goes to
/// `dst[v * stride + u]`, so `dst` may be the tail of a larger arena whose
/// rows are `stride` texels apart (256 in the article's cache).
///
/// Texel for texel the same as [`blend_reference`](super::blend_reference);
/// see the [module doc](super) for the formula. Nothing is written if the
/// request is refused.
pub fn blend(request: &BlendRequest<'_>, dst: &mut [Rgb565], stride: usize) -> Result<(), BlendError> {
    let level = validate(request, dst.len(), stride)?;
    let w = request.width as usize;
    let h = request.height as usize;
    let map = request.light;
    let r = map.ratio_log2();
    let mip = request.mip;
    let tables = &WIDENING[r as usize];

    let mut texrow = [Rgb565(0); N];
    let mut light = LightRow::new();

    if mip >= r {
        // One sample or fewer per texel: gather each row's light.
        let p = mip - r;
        let shift = 2 * r;
        let cols = sample_columns(map, request.light_u0, w, p);
        for v in 0..h {
            let t = i64::from(request.light_v0) + v as i64;
            let j = clamp_index(t << p, map.height());
            let row = &map.samples()[j * map.width() as usize..][..map.width() as usize];
            for (u, &i) in cols[..w].iter().enumerate() {
                let s = row[i as usize];
                light.r[u] = tables.rb[s.r5() as usize] << shift;
                light.g[u] = tables.g[s.g6() as usize] << shift;
                light.b[u] = tables.rb[s.b5() as usize] << shift;
            }
            let tex = texture_row(level, request.u0, request.v0, v, w, &mut texrow);
            kernel(&mut dst[v * stride..][..w], tex, &light, w);
        }
        return Ok(());
    }

    let k = r - mip;
    let size = 1i64 << k;
    let shift = 2 * mip;
    let mut h_top = LightRow::new();
    let mut h_bot = LightRow::new();
    let mut step = LightRow::new();

    let t0 = i64::from(request.light_v0);
    let mut v = 0usize;
    let mut j = t0 >> k;
    let mut fy = t0 & (size - 1);
    interpolate_sample_row(map, tables, shift, k, request.light_u0, w, j, &mut h_top);
    while v < h {
        interpolate_sample_row(map, tables, shift, k, request.light_u0, w, j + 1, &mut h_bot);
        // Start of the band at row fy: light = S·top + fy·(bot − top).
        let fy16 = fy as u16;
        for u in 0..w {
            let (dr, dg, db) = (
                h_bot.r[u].wrapping_sub(h_top.r[u]),
                h_bot.g[u].wrapping_sub(h_top.g[u]),
                h_bot.b[u].wrapping_sub(h_top.b[u]),
            );
            step.r[u] = dr;
            step.g[u] = dg;
            step.b[u] = db;
            light.r[u] = (h_top.r[u] << k).wrapping_add(dr.wrapping_mul(fy16));
            light.g[u] = (h_top.g[u] << k).wrapping_add(dg.wrapping_mul(fy16));
            light.b[u] = (h_top.b[u] << k).wrapping_add(db.wrapping_mul(fy16));
        }
        let rows = ((size - fy) as usize).min(h - v);
        for _ in 0..rows {
            let tex = texture_row(level, request.u0, request.v0, v, w, &mut texrow);
            kernel(&mut dst[v * stride..][..w], tex, &light, w);
            add_step(&mut light, &step, w);
            v += 1;
        }
        core::mem::swap(&mut h_top, &mut h_bot);
        j += 1;
        fy = 0;
    }
    Ok(())
}

/// Clamps a sample index to `0..len`.
#[inline]
fn clamp_index(i: i64, len: u32) -> usize {
    i.clamp(0, i64::from(len) - 1) as usize
}

/// For point-sampled levels: the sample column of each texel of the row.
fn sample_columns(map: &IlluminationMap, light_u0: i32, w: usize, p: u32) -> [u32; N] {
    let mut cols = [0u32; N];
    for (u, c) in cols[..w].iter_mut().enumerate() {
        *c = clamp_index((i64::from(light_u0) + u as i64) << p, map.width()) as u32;
    }
    cols
}

/// The light along sample row `j` (clamped) at each texel of the request,
/// scaled by the spacing `S = 2^k`: `(S − fx)·a + fx·b`, stepped within each
/// span between two samples.
#[allow(clippy::too_many_arguments)]
fn interpolate_sample_row(
    map: &IlluminationMap,
    tables: &WideningTables,
    shift: u32,
    k: u32,
    light_u0: i32,
    w: usize,
    j: i64,
    out: &mut LightRow,
) {
    let size = 1i64 << k;
    let width = map.width();
    let row = &map.samples()[clamp_index(j, map.height()) * width as usize..][..width as usize];
    let widen = |i: i64| {
        let s = row[clamp_index(i, width)];
        [
            tables.rb[s.r5() as usize] << shift,
            tables.g[s.g6() as usize] << shift,
            tables.rb[s.b5() as usize] << shift,
        ]
    };
    let mut u = 0usize;
    let mut s = i64::from(light_u0);
    while u < w {
        let i = s >> k;
        let fx = s & (size - 1);
        let n = ((size - fx) as usize).min(w - u);
        let a = widen(i);
        let b = widen(i + 1);
        for c in 0..3 {
            let d = b[c].wrapping_sub(a[c]);
            let mut x = (a[c] << k).wrapping_add(d.wrapping_mul(fx as u16));
            let dst = match c {
                0 => &mut out.r[u..u + n],
                1 => &mut out.g[u..u + n],
                _ => &mut out.b[u..u + n],
            };
            for o in dst {
                *o = x;
                x = x.wrapping_add(d);
            }
        }
        u += n;
        s += n as i64;
    }
}

/// Row `v` of the request in the texture, wrapped: a slice of the level when
/// it does not cross the texture's right edge, else gathered into `scratch`.
#[inline]
fn texture_row<'t>(
    level: &'t MipLevel<Rgb565>,
    u0: i32,
    v0: i32,
    v: usize,
    w: usize,
    scratch: &'t mut [Rgb565; N],
) -> &'t [Rgb565] {
    let tw = level.width() as usize;
    let y = (i64::from(v0) + v as i64).rem_euclid(i64::from(level.height()));
    let row = level.row(y as u32);
    let x0 = i64::from(u0).rem_euclid(tw as i64) as usize;
    if x0 + w <= tw {
        return &row[x0..x0 + w];
    }
    let mut filled = 0;
    let mut x = x0;
    while filled < w {
        let n = (tw - x).min(w - filled);
        scratch[filled..filled + n].copy_from_slice(&row[x..x + n]);
        filled += n;
        x = 0;
    }
    &scratch[..w]
}

/// `light += step`, per channel, wrapping.
#[inline]
fn add_step(light: &mut LightRow, step: &LightRow, w: usize) {
    for (l, s) in light.r[..w].iter_mut().zip(&step.r[..w]) {
        *l = l.wrapping_add(*s);
    }
    for (l, s) in light.g[..w].iter_mut().zip(&step.g[..w]) {
        *l = l.wrapping_add(*s);
    }
    for (l, s) in light.b[..w].iter_mut().zip(&step.b[..w]) {
        *l = l.wrapping_add(*s);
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

/// The row kernel: `dst[u] = texel[u] × light[u]` per channel, clamped.
#[inline]
fn kernel(dst: &mut [Rgb565], tex: &[Rgb565], light: &LightRow, w: usize) {
    let dst = &mut dst[..w];
    let tex = &tex[..w];
    let (lr, lg, lb) = (&light.r[..w], &light.g[..w], &light.b[..w]);
    for u in 0..w {
        let t = tex[u].0;
        let r = mul_round(t >> 11, lr[u]).min(31);
        let g = mul_round((t >> 5) & 63, lg[u]).min(63);
        let b = mul_round(t & 31, lb[u]).min(31);
        dst[u] = Rgb565((r << 11) | (g << 5) | b);
    }
}
