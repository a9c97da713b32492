//! The two passes over the frame, each in horizontal bands run in parallel.
//!
//! 1. **Id and depth** (`id_pass`): every clipped piece is scan-converted
//!    into a buffer of polygon indices with a `1/z` depth test. The result is
//!    the article's "realtime visibility set", exact to the pixel: a piece is
//!    visible when it owns at least one pixel, and its nearest visible point is
//!    the largest `1/z` among its pixels (gathered per band, then merged).
//! 2. **Texturing** (`texture_pass`): each row of the id buffer is cut into
//!    runs of one polygon, and each run is textured from its surface: a slot
//!    of the cache (stride 256) or an uncached buffer. Point sampling, with
//!    the texel coordinates clamped to the surface (a pixel centre on the
//!    polygon's edge can map a hair outside its rectangle).
//!
//! # Perspective
//!
//! `1/z`, `s/z` and `t/z` are linear in screen space; the exact texel of a
//! pixel is `(s/z, t/z) / (1/z)` at its centre. [`Texturing::PerPixel`] does
//! that division at every pixel; [`Texturing::Affine16`] does it at every
//! 16th pixel of a run and steps linearly in 16.16 fixed point in between,
//! as Quake did. The error of the latter is measured against the former in
//! the tests and in `BENCHMARKS.md`.
//!
//! Bands share nothing writable: each owns its rows of the id, depth and
//! colour buffers (`par_chunks_mut`), and reads the polygons and surfaces.

use rayon::prelude::*;
use surfcache_texels::Rgb565;

use crate::clip::{ScreenPolygon, span};

/// No polygon at this pixel.
pub(crate) const NONE: u32 = u32::MAX;

/// How texel coordinates are found along a span.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Texturing {
    /// A perspective division at every pixel: exact (the reference).
    PerPixel,
    /// Exact at every 16th pixel, affine in between (Quake's way).
    #[default]
    Affine16,
}

/// What the texturing pass needs to know about one visible polygon.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Draw {
    pub inv_z: [f32; 3],
    pub s_z: [f32; 3],
    pub t_z: [f32; 3],
    /// Which texel buffer: the cache's arena or the uncached one.
    pub source: Source,
    /// Index of texel (0, 0) in that buffer.
    pub offset: usize,
    /// Texels between rows.
    pub stride: usize,
    /// Surface size in texels.
    pub width: u32,
    /// Surface size in texels.
    pub height: u32,
}

/// Where a drawn surface's texels are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    /// A cache slot.
    Arena,
    /// The frame's uncached surfaces.
    Direct,
}

/// Per-polygon visibility from the id pass.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Coverage {
    /// Largest `1/z` over the polygon's pixels (0 when it has none).
    pub max_inv_z: f32,
    /// Pixels it owns.
    pub pixels: u32,
}

/// Rasterizes `polys` into `ids` and `depth` (both `width × height`, row
/// major) in bands of `band_rows`, and returns each polygon's coverage.
pub(crate) fn id_pass(
    polys: &[ScreenPolygon],
    width: u32,
    band_rows: u32,
    ids: &mut [u32],
    depth: &mut [f32],
) -> Vec<Coverage> {
    let w = width as usize;
    let band = band_rows.max(1) as usize * w;
    let per_band: Vec<Vec<(u32, Coverage)>> = ids
        .par_chunks_mut(band)
        .zip(depth.par_chunks_mut(band))
        .enumerate()
        .map(|(b, (ids, depth))| {
            let y_start = (b * band / w) as u32;
            let rows = (ids.len() / w) as u32;
            id_band(polys, width, y_start, rows, ids, depth)
        })
        .collect();
    let mut coverage = vec![Coverage::default(); polys.len()];
    for list in per_band {
        for (i, c) in list {
            let d = &mut coverage[i as usize];
            d.max_inv_z = d.max_inv_z.max(c.max_inv_z);
            d.pixels += c.pixels;
        }
    }
    coverage
}

// Not inlined: bands show up by name in profiles.
#[inline(never)]
fn id_band(
    polys: &[ScreenPolygon],
    width: u32,
    y_start: u32,
    rows: u32,
    ids: &mut [u32],
    depth: &mut [f32],
) -> Vec<(u32, Coverage)> {
    ids.fill(NONE);
    depth.fill(0.0);
    let w = width as usize;
    let y_end = y_start + rows;
    for (i, p) in polys.iter().enumerate() {
        let (r0, r1) = (p.y0.max(y_start), p.y1.min(y_end));
        if r0 >= r1 {
            continue;
        }
        let [a, b, c] = p.inv_z;
        let i = i as u32;
        for y in r0..r1 {
            let (x0, x1) = span(&p.edges, y, width);
            if x0 >= x1 {
                continue;
            }
            let row = (y - y_start) as usize * w;
            let c_row = b * (y as f32 + 0.5) + c;
            let (x0, x1) = (x0 as usize, x1 as usize);
            let ids = &mut ids[row + x0..row + x1];
            let depth = &mut depth[row + x0..row + x1];
            // Branch-free with a bit mask so that it vectorises even without
            // SSE4.1's blend: compare, and, and-not, or.
            for (k, (id, d)) in ids.iter_mut().zip(depth.iter_mut()).enumerate() {
                let iz = a * ((x0 + k) as f32 + 0.5) + c_row;
                let m = 0u32.wrapping_sub(u32::from(iz > *d));
                *d = f32::from_bits((d.to_bits() & !m) | (iz.to_bits() & m));
                *id = (*id & !m) | (i & m);
            }
        }
    }
    gather(polys.len(), ids, depth)
}

/// A band's coverage, run by run: a dense table, then only the polygons it
/// touched.
#[inline(never)]
fn gather(polys: usize, ids: &[u32], depth: &[f32]) -> Vec<(u32, Coverage)> {
    let mut table = vec![Coverage::default(); polys];
    let mut touched = Vec::new();
    let mut x = 0;
    while x < ids.len() {
        let id = ids[x];
        let end = run_end(ids, x);
        if id != NONE {
            let nearest = depth[x..end].iter().fold(0.0f32, |m, &d| m.max(d));
            let c = &mut table[id as usize];
            if c.pixels == 0 {
                touched.push(id);
            }
            c.pixels += (end - x) as u32;
            c.max_inv_z = c.max_inv_z.max(nearest);
        }
        x = end;
    }
    touched
        .into_iter()
        .map(|i| (i, table[i as usize]))
        .collect()
}

/// Textures every pixel of `color` from `ids`: runs of one polygon are drawn
/// from its [`Draw`]; pixels of no polygon get `background`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn texture_pass(
    ids: &[u32],
    draws: &[Option<Draw>],
    arena: &[Rgb565],
    direct: &[Rgb565],
    width: u32,
    band_rows: u32,
    texturing: Texturing,
    background: Rgb565,
    color: &mut [Rgb565],
) {
    let w = width as usize;
    let band = band_rows.max(1) as usize * w;
    color
        .par_chunks_mut(band)
        .zip(ids.par_chunks(band))
        .enumerate()
        .for_each(|(b, (color, ids))| {
            texture_band(
                ids,
                draws,
                arena,
                direct,
                w,
                b * band / w,
                texturing,
                background,
                color,
            )
        });
}

#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn texture_band(
    ids: &[u32],
    draws: &[Option<Draw>],
    arena: &[Rgb565],
    direct: &[Rgb565],
    w: usize,
    y_start: usize,
    texturing: Texturing,
    background: Rgb565,
    color: &mut [Rgb565],
) {
    for (r, (out, ids)) in color.chunks_mut(w).zip(ids.chunks(w)).enumerate() {
        let y = (y_start + r) as f32 + 0.5;
        let mut x = 0;
        while x < w {
            let id = ids[x];
            let end = run_end(ids, x);
            let run = &mut out[x..end];
            match draws.get(id as usize).copied().flatten() {
                Some(d) => {
                    let texels = match d.source {
                        Source::Arena => arena,
                        Source::Direct => direct,
                    };
                    match texturing {
                        Texturing::PerPixel => per_pixel(&d, texels, x, y, run),
                        Texturing::Affine16 => affine16(&d, texels, x, y, run),
                    }
                }
                None => run.fill(background),
            }
            x = end;
        }
    }
}

/// The end of the run of `ids[x]` that starts at `x`: compares 8 ids at a
/// time (which the compiler vectorises), then finishes one by one.
#[inline]
fn run_end(ids: &[u32], x: usize) -> usize {
    let id = ids[x];
    let mut end = x + 1;
    while let Some(block) = ids.get(end..end + 8) {
        if block.iter().fold(false, |any, &v| any | (v != id)) {
            break;
        }
        end += 8;
    }
    end + ids[end..].iter().take_while(|&&v| v == id).count()
}

/// The exact texel coordinates at pixel centre `(xc, y)`.
#[inline]
fn exact(d: &Draw, xc: f32, y: f32) -> (f32, f32) {
    let iz = d.inv_z[0] * xc + d.inv_z[1] * y + d.inv_z[2];
    let z = 1.0 / iz;
    let s = (d.s_z[0] * xc + d.s_z[1] * y + d.s_z[2]) * z;
    let t = (d.t_z[0] * xc + d.t_z[1] * y + d.t_z[2]) * z;
    (s, t)
}

/// The texel at integer coordinates, clamped to the surface. (Truncation
/// towards zero and then the clamp give what `floor` and the clamp give.)
#[inline]
fn fetch(d: &Draw, texels: &[Rgb565], s: i32, t: i32) -> Rgb565 {
    let s = s.clamp(0, d.width as i32 - 1) as usize;
    let t = t.clamp(0, d.height as i32 - 1) as usize;
    texels
        .get(d.offset + t * d.stride + s)
        .copied()
        .unwrap_or(Rgb565::BLACK)
}

fn per_pixel(d: &Draw, texels: &[Rgb565], x0: usize, y: f32, run: &mut [Rgb565]) {
    for (k, px) in run.iter_mut().enumerate() {
        let (s, t) = exact(d, (x0 + k) as f32 + 0.5, y);
        // `as` saturates (NaN gives 0); the clamp does the rest.
        *px = fetch(d, texels, s as i32, t as i32);
    }
}

const STEP: usize = 16;
const ONE: f32 = 65536.0;

fn affine16(d: &Draw, texels: &[Rgb565], x0: usize, y: f32, run: &mut [Rgb565]) {
    // The surface's texels: its first to its last.
    let span = (d.height as usize - 1) * d.stride + d.width as usize;
    let surface = texels.get(d.offset..d.offset + span).unwrap_or(&[]);
    let (w, h) = (d.width as i32, d.height as i32);
    let (mut s0, mut t0) = exact(d, x0 as f32 + 0.5, y);
    for (c, chunk) in run.chunks_mut(STEP).enumerate() {
        let n = chunk.len();
        let (s1, t1) = exact(d, (x0 + c * STEP + n) as f32 + 0.5, y);
        // 16.16 fixed point; `as` saturates far outside the surface, where
        // every texel is clamped anyway.
        let mut s = (s0 * ONE) as i32;
        let mut t = (t0 * ONE) as i32;
        let ds = ((s1 - s0) * (ONE / n as f32)) as i32;
        let dt = ((t1 - t0) * (ONE / n as f32)) as i32;
        // The coordinates run linearly from the first pixel's to the last's
        // (no wrapping at these increments), so when both ends are inside
        // the surface every pixel is, and the clamps can be skipped.
        let (se, te) = (
            s.wrapping_add(ds.wrapping_mul(n as i32 - 1)),
            t.wrapping_add(dt.wrapping_mul(n as i32 - 1)),
        );
        let inside =
            |v: i32, e: i32, max: i32| v >= 0 && e >= 0 && (v >> 16) < max && (e >> 16) < max;
        let small = ds.unsigned_abs() < 1 << 24 && dt.unsigned_abs() < 1 << 24;
        if small && inside(s, se, w) && inside(t, te, h) && !surface.is_empty() {
            for px in chunk.iter_mut() {
                let i = (t >> 16) as usize * d.stride + (s >> 16) as usize;
                *px = surface.get(i).copied().unwrap_or(Rgb565::BLACK);
                s = s.wrapping_add(ds);
                t = t.wrapping_add(dt);
            }
        } else {
            for px in chunk.iter_mut() {
                *px = fetch(d, texels, s >> 16, t >> 16);
                s = s.wrapping_add(ds);
                t = t.wrapping_add(dt);
            }
        }
        (s0, t0) = (s1, t1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draw(w: u32, h: u32) -> Draw {
        // A plane receding to the right: 1/z falls with x, s grows with x.
        Draw {
            inv_z: [-0.001, 0.0, 1.0],
            s_z: [0.4, 0.0, 0.0],
            t_z: [0.0, 0.3, 0.0],
            source: Source::Direct,
            offset: 0,
            stride: w as usize,
            width: w,
            height: h,
        }
    }

    #[test]
    fn affine_runs_stay_within_a_texel_of_exact() {
        let d = draw(256, 256);
        let texels: Vec<Rgb565> = (0..256 * 256).map(|i| Rgb565((i % 256) as u16)).collect();
        let mut exact_run = vec![Rgb565::BLACK; 600];
        let mut affine_run = vec![Rgb565::BLACK; 600];
        per_pixel(&d, &texels, 3, 10.5, &mut exact_run);
        affine16(&d, &texels, 3, 10.5, &mut affine_run);
        let worst = exact_run
            .iter()
            .zip(&affine_run)
            .map(|(a, b)| (i32::from(a.0) - i32::from(b.0)).abs())
            .max()
            .unwrap();
        assert!(worst <= 1, "affine is {worst} texels off");
    }

    #[test]
    fn degenerate_forms_never_read_outside() {
        let mut d = draw(4, 4);
        d.inv_z = [0.0, 0.0, 0.0]; // 1/z = 0: infinite coordinates
        let texels = vec![Rgb565::WHITE; 16];
        let mut run = vec![Rgb565::BLACK; 40];
        per_pixel(&d, &texels, 0, 0.5, &mut run);
        affine16(&d, &texels, 0, 0.5, &mut run);
        assert!(run.iter().all(|&p| p == Rgb565::WHITE));
    }
}
