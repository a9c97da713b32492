//! The two passes over the frame, each in horizontal bands run in parallel.
//!
//! 1. **Id and depth** (`id_pass`): every clipped piece is scan-converted
//!    into a buffer of polygon indices with a `1/z` depth test. The result is
//!    the article's "realtime visibility set", exact to the pixel: a piece is
//!    visible when it owns at least one pixel, and its nearest visible point is
//!    the largest `1/z` among its pixels (gathered per band, then merged).
//! 2. **Texturing** (`texture_pass`): each row of the id buffer is cut into
//!    runs of one polygon, and each run is textured from its surface: a slot
//!    of the cache (its rows the cache's stride apart, 264 texels by
//!    default) or an uncached buffer. Point sampling, with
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
//! Bands share nothing writable. An id band rasterizes into its thread's
//! scratch id and depth buffers (a band of 1920 × 16 pixels is 240 KiB, kept
//! in the core's cache from band to band) and hands on only the band's runs
//! (a few thousand per 1080p frame) and coverage; a texturing band owns its
//! rows of the colour buffer (`par_chunks_mut`) and reads the runs, the
//! polygons and the surfaces. No frame-sized id or depth buffer is written.

use rayon::prelude::*;
use surfcache_texels::Rgb565;
use surfcache_texels::cpu::Isa;

use crate::clip::{ScreenPolygon, spans4};
use crate::pixel::FramePixel;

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

// A run's ends are `u16`: every column of the widest frame fits.
const _: () = assert!(crate::camera::MAX_SIZE <= u16::MAX as u32);

/// One run of a row: pixels `x0..x1` owned by polygon `id` (or [`NONE`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Run {
    pub x0: u16,
    pub x1: u16,
    pub id: u32,
}

/// The id pass's result: every row of the frame cut into runs of one
/// polygon, left to right, covering the row.
#[derive(Clone, Debug, Default)]
pub(crate) struct Runs {
    runs: Vec<Run>,
    /// `runs[rows[y]..rows[y + 1]]` is row `y`.
    rows: Vec<usize>,
}

impl Runs {
    /// The runs of row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> &[Run] {
        &self.runs[self.rows[y]..self.rows[y + 1]]
    }

    /// Rows held.
    pub fn height(&self) -> usize {
        self.rows.len().saturating_sub(1)
    }

    /// Runs from their parts (`rows` as in the field), for tests.
    #[cfg(test)]
    pub fn from_parts(runs: Vec<Run>, rows: Vec<usize>) -> Runs {
        Runs { runs, rows }
    }
}

/// A band's id and depth buffers: scratch that each thread keeps from band
/// to band (and frame to frame), so that it stays in the core's cache
/// instead of a frame-sized buffer going out to memory and back.
struct BandScratch {
    ids: Vec<u32>,
    depth: Vec<f32>,
    /// A coverage entry per polygon of the frame, all zero between bands
    /// (a band clears the entries it touched).
    table: Vec<Coverage>,
}

thread_local! {
    static BAND: std::cell::RefCell<BandScratch> = const {
        std::cell::RefCell::new(BandScratch {
            ids: Vec::new(),
            depth: Vec::new(),
            table: Vec::new(),
        })
    };
}

/// What one band of the id pass found.
struct BandResult {
    coverage: Vec<(u32, Coverage)>,
    runs: Vec<Run>,
    /// Runs in each of the band's rows.
    row_runs: Vec<u32>,
}

/// Rasterizes `polys` into a `width × height` frame of ids with a `1/z`
/// depth test, in bands of `band_rows` run in parallel; writes the frame's
/// runs into `out` and returns each polygon's coverage.
pub(crate) fn id_pass(
    polys: &[ScreenPolygon],
    width: u32,
    height: u32,
    band_rows: u32,
    out: &mut Runs,
) -> Vec<Coverage> {
    id_pass_with(
        Isa::best_of(&BAND_ISAS),
        polys,
        width,
        height,
        band_rows,
        out,
    )
}

/// [`id_pass`] with the band code compiled for `isa`, which this CPU must
/// support.
fn id_pass_with(
    isa: Isa,
    polys: &[ScreenPolygon],
    width: u32,
    height: u32,
    band_rows: u32,
    out: &mut Runs,
) -> Vec<Coverage> {
    let band_rows = band_rows.max(1);
    let bands = height.div_ceil(band_rows);
    let bins = Bins::of(polys, height, band_rows);
    let per_band: Vec<BandResult> = (0..bands)
        .into_par_iter()
        .map(|b| {
            let y_start = b * band_rows;
            let rows = band_rows.min(height - y_start);
            let n = rows as usize * width as usize;
            let run = |s: &mut BandScratch| {
                s.ids.resize(n, NONE);
                s.depth.resize(n, 0.0);
                let (ids, depth) = (&mut s.ids[..n], &mut s.depth[..n]);
                isa::id_band(isa, polys, bins.band(b), width, y_start, rows, ids, depth);
                isa::gather(isa, polys.len(), width as usize, ids, depth, &mut s.table)
            };
            BAND.with(|s| match s.try_borrow_mut() {
                Ok(mut s) => run(&mut s),
                // Only if a band ran inside a band on one thread.
                Err(_) => run(&mut BandScratch {
                    ids: Vec::new(),
                    depth: Vec::new(),
                    table: Vec::new(),
                }),
            })
        })
        .collect();
    let mut coverage = vec![Coverage::default(); polys.len()];
    out.runs.clear();
    out.rows.clear();
    out.rows.push(0);
    for band in per_band {
        for (i, c) in band.coverage {
            let d = &mut coverage[i as usize];
            d.max_inv_z = d.max_inv_z.max(c.max_inv_z);
            d.pixels += c.pixels;
        }
        let mut at = out.runs.len();
        for n in band.row_runs {
            at += n as usize;
            out.rows.push(at);
        }
        out.runs.extend_from_slice(&band.runs);
    }
    coverage
}

/// The polygons that may cover each band's rows, in the polygons' order: a
/// band visits these instead of every polygon of the frame (a heavy frame's
/// polygons, some 170 bytes each, are megabytes that every band read to
/// find the few that reach it).
struct Bins {
    /// `list[starts[b]..starts[b + 1]]` are band `b`'s.
    starts: Vec<usize>,
    list: Vec<u32>,
}

impl Bins {
    fn of(polys: &[ScreenPolygon], height: u32, band_rows: u32) -> Bins {
        let bands = height.div_ceil(band_rows) as usize;
        let reach = |p: &ScreenPolygon| {
            let (y0, y1) = (p.y0.min(height), p.y1.min(height));
            (y0 < y1).then(|| (y0 / band_rows) as usize..((y1 - 1) / band_rows) as usize + 1)
        };
        let mut starts = vec![0usize; bands + 1];
        for p in polys {
            for b in reach(p).into_iter().flatten() {
                starts[b + 1] += 1;
            }
        }
        for b in 0..bands {
            starts[b + 1] += starts[b];
        }
        let mut at = starts.clone();
        let mut list = vec![0u32; starts[bands]];
        for (i, p) in polys.iter().enumerate() {
            for b in reach(p).into_iter().flatten() {
                list[at[b]] = i as u32;
                at[b] += 1;
            }
        }
        Bins { starts, list }
    }

    fn band(&self, b: u32) -> &[u32] {
        &self.list[self.starts[b as usize]..self.starts[b as usize + 1]]
    }
}

/// `AVX2`: built into the AVX2 entry only, where the depth test runs on
/// [`isa::depth_avx2`]. `order`: the polygons that may reach the band, in
/// increasing index (their ids).
#[inline(always)]
fn id_band<const AVX2: bool>(
    polys: &[ScreenPolygon],
    order: &[u32],
    width: u32,
    y_start: u32,
    rows: u32,
    ids: &mut [u32],
    depth: &mut [f32],
) {
    ids.fill(NONE);
    depth.fill(0.0);
    let w = width as usize;
    let y_end = y_start + rows;
    for &i in order {
        let p = &polys[i as usize];
        let (r0, r1) = (p.y0.max(y_start), p.y1.min(y_end));
        if r0 >= r1 {
            continue;
        }
        let [a, b, c] = p.inv_z;
        // Spans four rows at a time (`spans4`: the same as `span` row by row).
        let mut spans = [(0, 0); 4];
        for y in r0..r1 {
            let k = ((y - r0) % 4) as usize;
            if k == 0 {
                spans = spans4(&p.edges, y, width);
            }
            let (x0, x1) = spans[k];
            if x0 >= x1 {
                continue;
            }
            let row = (y - y_start) as usize * w;
            let c_row = b * (y as f32 + 0.5) + c;
            let (x0, x1) = (x0 as usize, x1 as usize);
            let ids = &mut ids[row + x0..row + x1];
            let depth = &mut depth[row + x0..row + x1];
            // Branch-free with a bit mask so that it vectorises even without
            // SSE4.1's blend: compare, and, and-not, or. The pixel's column
            // counts in `i32` (exact in `f32` below 2^24, as `usize` is):
            // packed 32-bit conversion exists in SSE2, 64-bit does not.
            let x0 = x0 as i32;
            surfcache_texels::simd! {
                if AVX2 {
                    // SAFETY: `AVX2` is true only in `id_band_avx2`, which
                    // runs only where the CPU has AVX2 (`multiversion!`).
                    #[allow(unsafe_code)]
                    unsafe {
                        isa::depth_avx2(ids, depth, a, x0, c_row, i)
                    };
                    continue;
                }
            }
            for (k, (id, d)) in (0i32..).zip(ids.iter_mut().zip(depth.iter_mut())) {
                let iz = a * ((x0 + k) as f32 + 0.5) + c_row;
                let m = 0u32.wrapping_sub(u32::from(iz > *d));
                *d = f32::from_bits((d.to_bits() & !m) | (iz.to_bits() & m));
                *id = (*id & !m) | (i & m);
            }
        }
    }
}

/// A band's runs and coverage: a dense table, then only the polygons it
/// touched.
///
/// The nearest point of a run (pixels of one polygon in one row) is at one
/// of its two ends: the stored `1/z` along a row of one polygon is
/// `fl(fl(a · fl(x + 0.5)) + c)`, and each of those roundings is monotonic
/// in `x`, so the largest value is at the first or the last pixel. This is
/// exactly the maximum over every pixel of the run (tested against it).
///
/// `table` holds a zero entry per polygon (grown to `polys` here) and is
/// left so: only the entries of the polygons the band touched are written,
/// and they are cleared again, where a fresh table a band was a frame's
/// polygons times the bands of memory to clear.
#[inline(always)]
fn gather(
    polys: usize,
    w: usize,
    ids: &[u32],
    depth: &[f32],
    table: &mut Vec<Coverage>,
) -> BandResult {
    if table.len() < polys {
        table.resize(polys, Coverage::default());
    }
    let mut touched = Vec::new();
    let mut runs = Vec::new();
    let mut row_runs = Vec::with_capacity(ids.len() / w);
    for (ids, depth) in ids.chunks(w).zip(depth.chunks(w)) {
        let before = runs.len();
        let mut x = 0;
        while x < ids.len() {
            let id = ids[x];
            let end = run_end(ids, x);
            runs.push(Run {
                x0: x as u16,
                x1: end as u16,
                id,
            });
            if id != NONE {
                let nearest = 0.0f32.max(depth[x]).max(depth[end - 1]);
                let c = &mut table[id as usize];
                if c.pixels == 0 {
                    touched.push(id);
                }
                c.pixels += (end - x) as u32;
                c.max_inv_z = c.max_inv_z.max(nearest);
            }
            x = end;
        }
        row_runs.push((runs.len() - before) as u32);
    }
    BandResult {
        coverage: touched
            .into_iter()
            .map(|i| (i, std::mem::take(&mut table[i as usize])))
            .collect(),
        runs,
        row_runs,
    }
}

/// What the texturing pass paints a frame with.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Paint<'a> {
    /// Each polygon's draw (`None`: its pixels get `background`).
    pub draws: &'a [Option<Draw>],
    /// The texels of [`Source::Arena`] draws: the cache's.
    pub arena: &'a [Rgb565],
    /// The texels of [`Source::Direct`] draws: the frame's uncached surfaces.
    pub direct: &'a [Rgb565],
    pub texturing: Texturing,
    /// The colour of pixels no polygon covers.
    pub background: Rgb565,
}

/// Textures every pixel of `color` (`width` a row) from the id pass's
/// `runs`, in bands of `band_rows` run in parallel: runs of one polygon
/// are drawn from its [`Draw`]; pixels of no polygon get the background.
/// Each texel goes into `color` as `P` as it is sampled ([`FramePixel`]:
/// RGB565 itself, or a window's `0x00RRGGBB`).
pub(crate) fn texture_pass<P: FramePixel>(
    runs: &Runs,
    paint: &Paint<'_>,
    width: u32,
    band_rows: u32,
    color: &mut [P],
) {
    let w = width as usize;
    let band = band_rows.max(1) as usize * w;
    assert_eq!(runs.height() * w, color.len(), "runs of another frame size");
    // Each surface's texels and window, once a frame rather than once a run.
    let views: Vec<Option<View<'_>>> = paint
        .draws
        .iter()
        .map(|d| d.map(|d| View::of(d, texels_of(&d, paint.arena, paint.direct))))
        .collect();
    let (texturing, background) = (paint.texturing, paint.background);
    color
        .par_chunks_mut(band)
        .enumerate()
        .for_each(|(b, color)| {
            texture_band(runs, &views, w, b * band / w, texturing, background, color)
        });
}

// Not inlined: bands show up by name in profiles. Compiled for the
// baseline only: with AVX2 (as the id pass, [`Isa`]) it executed 7 % more
// instructions (callgrind, oa_dm1 at 1920×1080).
#[inline(never)]
fn texture_band<P: FramePixel>(
    runs: &Runs,
    views: &[Option<View<'_>>],
    w: usize,
    y_start: usize,
    texturing: Texturing,
    background: Rgb565,
    color: &mut [P],
) {
    // Affine rows in two passes: first every stretch's set-up, with a
    // prefetch of the texel line it starts on, then the pixels. A stretch's
    // first texel is a fresh line of the arena almost every time; issued a
    // row ahead, those loads overlap instead of each stalling its stretch.
    let mut plans: Vec<Stretch> = Vec::new();
    for (r, out) in color.chunks_mut(w).enumerate() {
        let y = (y_start + r) as f32 + 0.5;
        let row = runs.row(y_start + r);
        if texturing == Texturing::Affine16 {
            plans.clear();
            for run in row {
                if let Some(Some(v)) = views.get(run.id as usize) {
                    let (x0, x1) = (usize::from(run.x0), usize::from(run.x1));
                    let window = v.window;
                    plan(&v.draw, x0, x1 - x0, y, |st| {
                        if let (true, Some(win)) = (st.inside, window) {
                            win.prefetch(st.s, st.t);
                        }
                        plans.push(st);
                    });
                }
            }
        }
        let mut planned = plans.as_slice();
        for run in row {
            let x = usize::from(run.x0);
            let span = &mut out[x..usize::from(run.x1)];
            match views.get(run.id as usize) {
                Some(Some(v)) => match texturing {
                    Texturing::PerPixel => per_pixel(&v.draw, v.texels, x, y, span),
                    Texturing::Affine16 => {
                        let (these, rest) = planned.split_at(span.len().div_ceil(STEP));
                        draw_stretches(v, these, span);
                        planned = rest;
                    }
                },
                _ => span.fill(P::from_rgb565(background)),
            }
        }
    }
}

/// The texel buffer `d` draws from.
#[inline(always)]
fn texels_of<'a>(d: &Draw, arena: &'a [Rgb565], direct: &'a [Rgb565]) -> &'a [Rgb565] {
    match d.source {
        Source::Arena => arena,
        Source::Direct => direct,
    }
}

/// The end of the run of `ids[x]` that starts at `x`: compares 8 ids at a
/// time (which the compiler vectorises), then finishes one by one.
#[inline(always)]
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

fn per_pixel<P: FramePixel>(d: &Draw, texels: &[Rgb565], x0: usize, y: f32, run: &mut [P]) {
    for (k, px) in run.iter_mut().enumerate() {
        let (s, t) = exact(d, (x0 + k) as f32 + 0.5, y);
        // `as` saturates (NaN gives 0); the clamp does the rest.
        *px = P::from_rgb565(fetch(d, texels, s as i32, t as i32));
    }
}

const STEP: usize = 16;
const ONE: f32 = 65536.0;

/// Affine runs of [`STEP`] pixels along `run` (from column `x0` of row
/// `y`): [`plan`], then [`draw_stretches`].
#[cfg(test)]
fn affine16<P: FramePixel>(d: &Draw, texels: &[Rgb565], x0: usize, y: f32, run: &mut [P]) {
    let mut stretches = Vec::new();
    plan(d, x0, run.len(), y, |st| stretches.push(st));
    draw_stretches(&View::of(*d, texels), &stretches, run);
}

/// Calls `each` with the [`Stretch`] of every [`STEP`] pixels (the last
/// one shorter) of a run of `len` pixels from column `x0` of row `y`,
/// left to right: exact at both ends of each, affine in between.
#[inline(always)]
fn plan(d: &Draw, x0: usize, len: usize, y: f32, mut each: impl FnMut(Stretch)) {
    let (w, h) = (d.width as i32, d.height as i32);
    let (mut s0, mut t0) = exact(d, x0 as f32 + 0.5, y);
    let mut c = 0;
    while c < len {
        let n = (len - c).min(STEP);
        // Columns are below 2^16, so `u32` gives the same `f32` as `usize`
        // with a cheaper conversion.
        let (s1, t1) = exact(d, (x0 + c + n) as u32 as f32 + 0.5, y);
        each(isa::stretch(s0, t0, s1, t1, n, w, h));
        (s0, t0) = (s1, t1);
        c += n;
    }
}

/// Draws `run` from `stretches`, its [`plan`]: one per [`STEP`] pixels,
/// from `view`, the [`View`] of its surface.
#[inline(always)]
fn draw_stretches<P: FramePixel>(view: &View<'_>, stretches: &[Stretch], run: &mut [P]) {
    let View {
        ref draw,
        texels,
        surface,
        window,
    } = *view;
    let d = draw;
    let (w, h) = (d.width as i32, d.height as i32);
    for (chunk, st) in run.chunks_mut(STEP).zip(stretches) {
        let Stretch {
            mut s,
            mut t,
            ds,
            dt,
            inside,
        } = *st;
        if inside && !surface.is_empty() {
            match (window, <&mut [P; STEP]>::try_from(&mut *chunk)) {
                (Some(win), _) => win.sample(chunk, s, t, ds, dt),
                (None, Ok(full)) => sample_inside(full, surface, d.stride, s, t, ds, dt),
                (None, Err(_)) => sample_inside(chunk, surface, d.stride, s, t, ds, dt),
            }
        } else if !surface.is_empty() {
            // Clamped to the surface, so at most its last texel (the `min`
            // only tells the compiler so): `fetch` without the checks.
            let last = surface.len() - 1;
            for px in chunk.iter_mut() {
                let si = (s >> 16).clamp(0, w - 1) as usize;
                let ti = (t >> 16).clamp(0, h - 1) as usize;
                *px = P::from_rgb565(surface[(ti * d.stride + si).min(last)]);
                s = s.wrapping_add(ds);
                t = t.wrapping_add(dt);
            }
        } else {
            for px in chunk.iter_mut() {
                *px = P::from_rgb565(fetch(d, texels, s >> 16, t >> 16));
                s = s.wrapping_add(ds);
                t = t.wrapping_add(dt);
            }
        }
    }
}

/// A polygon's [`Draw`] and what the texturing loop reads its surface
/// through, found once a frame.
#[derive(Clone, Copy)]
struct View<'a> {
    draw: Draw,
    /// The texel buffer it is in.
    texels: &'a [Rgb565],
    /// [`surface`].
    surface: &'a [Rgb565],
    /// [`Window::of`].
    window: Option<Window<'a>>,
}

impl<'a> View<'a> {
    fn of(draw: Draw, texels: &'a [Rgb565]) -> View<'a> {
        View {
            surface: surface(&draw, texels),
            window: Window::of(&draw, texels),
            draw,
            texels,
        }
    }
}

/// The surface's texels, its first to its last (empty if they are not all
/// in `texels`).
#[inline(always)]
fn surface<'a>(d: &Draw, texels: &'a [Rgb565]) -> &'a [Rgb565] {
    texels
        .get(d.offset..d.offset + surface_len(d))
        .unwrap_or(&[])
}

/// Texels from a surface's first to its last.
#[inline(always)]
fn surface_len(d: &Draw) -> usize {
    (d.height as usize - 1) * d.stride + d.width as usize
}

/// One stretch of at most [`STEP`] pixels in 16.16 fixed point: the first
/// pixel's texel coordinates, the step from pixel to pixel, and whether
/// every pixel's texel is inside the surface (so that no clamp is needed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Stretch {
    s: i32,
    t: i32,
    ds: i32,
    dt: i32,
    inside: bool,
}

/// `ONE / n` for the `n` pixels of a stretch, `1..=STEP` (the same `f32`
/// division, done once).
const STEP_RECIP: [f32; STEP + 1] = {
    let mut r = [0.0; STEP + 1];
    let mut n = 1;
    while n <= STEP {
        r[n] = ONE / n as f32;
        n += 1;
    }
    r
};

/// The [`Stretch`] of `n` pixels (`1..=STEP`) from exact texel
/// coordinates `(s0, t0)` at its first pixel to `(s1, t1)` one past its
/// last, on a `w × h` surface: the definition, which [`isa::stretch`]
/// computes four lanes at a time where it can.
#[inline(always)]
#[cfg_attr(not(test), allow(dead_code))] // where `SIMD`, only tests call it
fn stretch_scalar(s0: f32, t0: f32, s1: f32, t1: f32, n: usize, w: i32, h: i32) -> Stretch {
    // `as` saturates (NaN gives 0) far outside the surface, where every
    // texel is clamped anyway.
    let s = (s0 * ONE) as i32;
    let t = (t0 * ONE) as i32;
    let ds = ((s1 - s0) * STEP_RECIP[n]) as i32;
    let dt = ((t1 - t0) * STEP_RECIP[n]) as i32;
    // The coordinates run linearly from the first pixel's to the last's
    // (no wrapping at these increments), so when both ends are inside the
    // surface every pixel is, and the clamps can be skipped.
    let (se, te) = (
        s.wrapping_add(ds.wrapping_mul(n as i32 - 1)),
        t.wrapping_add(dt.wrapping_mul(n as i32 - 1)),
    );
    let within = |v: i32, e: i32, max: i32| v >= 0 && e >= 0 && (v >> 16) < max && (e >> 16) < max;
    let small = ds.unsigned_abs() < 1 << 24 && dt.unsigned_abs() < 1 << 24;
    Stretch {
        s,
        t,
        ds,
        dt,
        inside: small && within(s, se, w) && within(t, te, h),
    }
}

/// Texels in a [`Window`]: more than the largest cache slot spans at the
/// default row pitch ((256 − 1) · 264 + 256 = 67 576).
const WINDOW: usize = 1 << 17;

/// Texels of one surface seen through a window of 2^17 texels from its
/// first, for the texturing loop's fast path. Where the surface fits in
/// the window (`(height − 1) · stride + width ≤ 2^17`: every cache slot)
/// and its rows are less than 2^15 texels apart, a texel's index is
/// `t · stride + s`, which SSE2 computes four pixels at a time with one
/// `pmaddwd` of the interleaved 16-bit `(s, t)` by `(1, stride)` (it has no
/// 32-bit multiply), and an index below the window's size needs no bounds
/// check:
///
/// - *narrow*: a stretch whose every index is below 2^16 (every stretch of
///   a surface of up to 248 rows at the default pitch, and those of the
///   first 248 rows of a taller one) gets its indices out of the register
///   one `pextrw` each, as 16-bit numbers;
/// - *wide*: any other (the last rows of a surface taller than 248 rows)
///   takes them out as 32-bit lanes masked to 17 bits, twice the
///   instructions.
///
/// The window may reach past the surface into its neighbours in the arena;
/// the caller's test that both ends of the stretch are inside the surface
/// keeps every index on it. (A window that could also end at the end of
/// the texels, for the slots in the arena's last 2^17 texels, took 2.5 %
/// more instructions in the texturing loop for its offsets.)
#[derive(Clone, Copy)]
struct Window<'a> {
    texels: &'a [Rgb565; WINDOW],
    /// The words `(1, stride)` of a `pmaddwd` lane, `stride < 2^15`.
    factors: i32,
    /// The largest `t` (16.16) of a narrow stretch: `i32::MAX` where every
    /// stretch is.
    narrow_t: i32,
}

impl<'a> Window<'a> {
    /// `None` where the fast path does not apply: no SSE2 (or the
    /// `portable` build), or where [`Window::fit`] finds none.
    #[inline]
    fn of(d: &Draw, texels: &'a [Rgb565]) -> Option<Window<'a>> {
        if !isa::HAS_WINDOW {
            return None;
        }
        Window::fit(d, texels)
    }

    /// The window of a surface, in any build: `None` for a stride of 2^15
    /// or more, a surface larger than the window, or less than a window
    /// left in `texels`.
    #[inline]
    fn fit(d: &Draw, texels: &'a [Rgb565]) -> Option<Window<'a>> {
        let span = surface_len(d);
        if d.stride >= 1 << 15 || span > WINDOW {
            return None;
        }
        let texels = texels.get(d.offset..d.offset + WINDOW)?.try_into().ok()?;
        let stride = d.stride as u32;
        let narrow_t = if span <= 1 << 16 {
            i32::MAX
        } else {
            // The last row whose every texel is below 2^16: t · stride +
            // width − 1 < 2^16 (a division only for a surface this tall,
            // whose stride is then above 2^16 / 256).
            let last = ((1 << 16) - d.width) / stride;
            (((last + 1) << 16) - 1) as i32
        };
        Some(Window {
            texels,
            factors: ((stride << 16) | 1) as i32,
            narrow_t,
        })
    }

    /// [`sample_inside`] for `out.len() <= STEP` pixels that the caller
    /// checked are inside the surface.
    #[inline(always)]
    fn sample<P: FramePixel>(self, out: &mut [P], s: i32, t: i32, ds: i32, dt: i32) {
        // The largest t of the stretch is at one of its ends (t only grows
        // or only falls along it).
        let narrow = self.narrow_t == i32::MAX || {
            let end = t.wrapping_add(dt.wrapping_mul(out.len() as i32 - 1));
            t.max(end) <= self.narrow_t
        };
        if narrow {
            isa::sample_window::<P, false>(self.texels, self.factors, out, s, t, ds, dt);
        } else {
            isa::sample_window::<P, true>(self.texels, self.factors, out, s, t, ds, dt);
        }
    }

    /// Asks for the cache line of texel `(s >> 16, t >> 16)`, which must be
    /// inside the surface, ahead of its load (a hint: no effect on what is
    /// read).
    #[inline(always)]
    fn prefetch(self, s: i32, t: i32) {
        let at = ((t >> 16) as u32)
            .wrapping_mul((self.factors >> 16) as u32)
            .wrapping_add((s >> 16) as u32);
        isa::prefetch(&self.texels[at as usize & (WINDOW - 1)]);
    }
}

/// Samples `out.len() <= STEP` pixels stepping `(s, t)` by `(ds, dt)` (16.16
/// fixed point), every one inside the surface: first the texel indices, in
/// a loop of plain integer lanes the compiler vectorises, then one load and
/// store per pixel. The same texels as stepping pixel by pixel (wrapping
/// sums are the same however they are grouped).
#[inline(always)]
fn sample_inside<P: FramePixel, O: AsMut<[P]> + ?Sized>(
    out: &mut O,
    surface: &[Rgb565],
    stride: usize,
    s: i32,
    t: i32,
    ds: i32,
    dt: i32,
) {
    let out = out.as_mut();
    // Every index is inside (the caller checked both ends); the `min` only
    // tells the compiler so.
    let last = surface.len() - 1;
    let mut index = [0u32; STEP];
    let stride = stride as u32;
    let (mut sk, mut tk) = (s, t);
    for i in &mut index {
        *i = ((tk >> 16) as u32)
            .wrapping_mul(stride)
            .wrapping_add((sk >> 16) as u32);
        sk = sk.wrapping_add(ds);
        tk = tk.wrapping_add(dt);
    }
    for (px, &i) in out.iter_mut().zip(&index) {
        *px = P::from_rgb565(surface[(i as usize).min(last)]);
    }
}

/// The instruction sets the id pass's band functions are compiled for
/// (widest first): the same code, which the compiler vectorises 4 lanes
/// wide for the x86-64 baseline (SSE2) and 8 wide with AVX2 (the depth
/// test, the run search). Every variant gives the same ids and depths: the
/// same IEEE operations in wider registers (Rust never fuses a multiply and
/// an add on its own).
const BAND_ISAS: [Isa; 2] = [Isa::Avx2, Isa::Portable];

/// The band functions once per instruction set of [`BAND_ISAS`], each a
/// thin entry (not inlined, so that bands show up by name in profiles)
/// around the same inlined body, written by `surfcache_texels`'
/// `multiversion!` (which keeps them sound: a variant runs only where the
/// CPU has every feature it is compiled with); and the SSE2 helpers of the
/// texturing loop beside the plain code that stands in for them where
/// there is no SSE2 or in the `portable` build (`simd!`, `portable!`).
mod isa {
    #![allow(unsafe_code)]

    use super::{FramePixel, Rgb565, ScreenPolygon};

    surfcache_texels::simd! {
        /// The depth test of one span in AVX2: eight pixels at a time, each the
        /// scalar loop's `a · (x + 0.5) + c_row` and `>`, blended and stored
        /// whole (the scratch is the thread's own; a masked store, which the
        /// compiler makes of the scalar loop, cannot forward to the next
        /// polygon's load of the same pixels), then the last pixels one by one.
        #[target_feature(enable = "avx2")]
        pub(super) fn depth_avx2(
            ids: &mut [u32],
            depth: &mut [f32],
            a: f32,
            x0: i32,
            c_row: f32,
            id: u32,
        ) {
            use std::arch::x86_64::{
                _CMP_GT_OQ, _mm256_add_epi32, _mm256_add_ps, _mm256_blendv_ps,
                _mm256_castsi256_ps, _mm256_cmp_ps, _mm256_cvtepi32_ps, _mm256_loadu_ps,
                _mm256_mul_ps, _mm256_set1_epi32, _mm256_set1_ps, _mm256_setr_epi32,
                _mm256_storeu_ps,
            };
            let full = ids.len() / 8 * 8;
            let (ids8, ids_rest) = ids.split_at_mut(full);
            let (depth8, depth_rest) = depth.split_at_mut(full);
            let (av, cv, half) = (
                _mm256_set1_ps(a),
                _mm256_set1_ps(c_row),
                _mm256_set1_ps(0.5),
            );
            let idv = _mm256_castsi256_ps(_mm256_set1_epi32(id as i32));
            let mut x = _mm256_add_epi32(
                _mm256_set1_epi32(x0),
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            );
            let eight = _mm256_set1_epi32(8);
            for (ic, dc) in ids8.chunks_exact_mut(8).zip(depth8.chunks_exact_mut(8)) {
                // SAFETY: each chunk is 8 elements of 4 bytes, read and written
                // unaligned (`loadu`/`storeu`); `u32` and `f32` share the bits.
                unsafe {
                    let iz = _mm256_add_ps(
                        _mm256_mul_ps(av, _mm256_add_ps(_mm256_cvtepi32_ps(x), half)),
                        cv,
                    );
                    let d = _mm256_loadu_ps(dc.as_ptr());
                    let m = _mm256_cmp_ps::<_CMP_GT_OQ>(iz, d);
                    _mm256_storeu_ps(dc.as_mut_ptr(), _mm256_blendv_ps(d, iz, m));
                    let old = _mm256_loadu_ps(ic.as_ptr().cast::<f32>());
                    _mm256_storeu_ps(ic.as_mut_ptr().cast::<f32>(), _mm256_blendv_ps(old, idv, m));
                }
                x = _mm256_add_epi32(x, eight);
            }
            let x0 = x0 + full as i32;
            for (k, (i, d)) in (0i32..).zip(ids_rest.iter_mut().zip(depth_rest.iter_mut())) {
                let iz = a * ((x0 + k) as f32 + 0.5) + c_row;
                if iz > *d {
                    *d = iz;
                    *i = id;
                }
            }
        }
    }

    /// Whether the texturing loop takes its windows (with SSE2, the x86-64
    /// baseline, outside the `portable` build).
    pub(super) const HAS_WINDOW: bool = surfcache_texels::cpu::SIMD;

    surfcache_texels::simd! {
        /// Samples `out` (at most 16 pixels) from `texels` at `(s, t)` stepped
        /// by `(ds, dt)` (16.16 fixed point), texel `(s, t)` being
        /// `texels[t · stride + s]`, four pixels at a time; `factors` holds the
        /// 16-bit words `(1, stride)`. The caller checked that every pixel's
        /// texel is in the window and that the integer parts of `s` and `t`
        /// and `stride` are below 2^15 (positive 16-bit words);
        /// and, unless `WIDE`, that every index is below 2^16: then each is
        /// one `pextrw` (17-bit indices take twice the instructions to get out
        /// of the register and mask).
        #[inline(always)]
        pub(super) fn sample_window<P: FramePixel, const WIDE: bool>(
            texels: &[Rgb565; super::WINDOW],
            factors: i32,
            out: &mut [P],
            s: i32,
            t: i32,
            ds: i32,
            dt: i32,
        ) {
            use std::arch::x86_64::{
                __m128i, _mm_add_epi32, _mm_and_si128, _mm_cvtsi128_si64, _mm_extract_epi16,
                _mm_madd_epi16, _mm_or_si128, _mm_set1_epi32, _mm_setr_epi32, _mm_shuffle_epi32,
                _mm_slli_epi32, _mm_slli_si128, _mm_srli_epi32, _mm_unpackhi_epi64,
            };
            // SAFETY: these intrinsics need SSE2, which this function is only
            // built with (`simd!`: x86-64 with SSE2, its baseline); they
            // touch no memory.
            unsafe {
                // Lane k holds pixel k of a group of four. Wrapping sums are the
                // same however they are grouped, so these are the coordinates
                // of stepping pixel by pixel.
                // From [s, t, ds, dt] in one register: a coordinate's four
                // lanes are its value plus [0, d, 2d, 3d], the prefix sums of
                // [0, d, d, d].
                let v = _mm_setr_epi32(s, t, ds, dt);
                let lanes = |v: __m128i, d: __m128i| {
                    let y = _mm_slli_si128::<4>(d);
                    let ramp = _mm_add_epi32(
                        _mm_add_epi32(y, _mm_slli_si128::<4>(y)),
                        _mm_slli_si128::<8>(y),
                    );
                    _mm_add_epi32(v, ramp)
                };
                let (dsv, dtv) = (
                    _mm_shuffle_epi32::<0b10_10_10_10>(v),
                    _mm_shuffle_epi32::<0b11_11_11_11>(v),
                );
                let mut sv = lanes(_mm_shuffle_epi32::<0>(v), dsv);
                let mut tv = lanes(_mm_shuffle_epi32::<0b01_01_01_01>(v), dtv);
                let (s4, t4) = (_mm_slli_epi32::<2>(dsv), _mm_slli_epi32::<2>(dtv));
                // The words of each lane: (1, stride).
                let factors = _mm_set1_epi32(factors);
                let high = _mm_set1_epi32(0xFFFF_0000_u32 as i32);
                // Each lane's words: the integer parts of s (low) and t (high),
                // so that `pmaddwd` gives s + t · stride.
                let index = |sv: __m128i, tv: __m128i| {
                    _mm_madd_epi16(
                        _mm_or_si128(_mm_srli_epi32::<16>(sv), _mm_and_si128(tv, high)),
                        factors,
                    )
                };
                if WIDE {
                    // The four lanes as two 64-bit halves, each index masked to
                    // the window (below 2^17 already: the mask only tells the
                    // compiler so).
                    let wide = |at: __m128i| {
                        let lo = _mm_cvtsi128_si64(at) as u64;
                        let hi = _mm_cvtsi128_si64(_mm_unpackhi_epi64(at, at)) as u64;
                        [lo, lo >> 32, hi, hi >> 32].map(|i| i as usize & (super::WINDOW - 1))
                    };
                    let mut quads = out.chunks_exact_mut(4);
                    for quad in &mut quads {
                        let [a, b, c, d] = wide(index(sv, tv));
                        quad[0] = P::from_rgb565(texels[a]);
                        quad[1] = P::from_rgb565(texels[b]);
                        quad[2] = P::from_rgb565(texels[c]);
                        quad[3] = P::from_rgb565(texels[d]);
                        sv = _mm_add_epi32(sv, s4);
                        tv = _mm_add_epi32(tv, t4);
                    }
                    let rest = quads.into_remainder();
                    if !rest.is_empty() {
                        for (px, i) in rest.iter_mut().zip(wide(index(sv, tv))) {
                            *px = P::from_rgb565(texels[i]);
                        }
                    }
                } else {
                    for quad in out.chunks_mut(4) {
                        let at = index(sv, tv);
                        // The low 16 bits of each lane: the index, below 2^16.
                        let index = [
                            _mm_extract_epi16::<0>(at),
                            _mm_extract_epi16::<2>(at),
                            _mm_extract_epi16::<4>(at),
                            _mm_extract_epi16::<6>(at),
                        ];
                        for (px, &i) in quad.iter_mut().zip(&index) {
                            *px = P::from_rgb565(texels[usize::from(i as u16)]);
                        }
                        sv = _mm_add_epi32(sv, s4);
                        tv = _mm_add_epi32(tv, t4);
                    }
                }
            }
        }
    }

    surfcache_texels::simd! {
        /// [`super::stretch_scalar`], the same bits, in SSE2 (the x86-64
        /// baseline): the four fixed-point values in one register and their
        /// saturating conversions at once, the two ends and both steps tested
        /// in lanes, one branch for the answer. What the scalar code spends on
        /// conversions that saturate (a compare and two selects each) and on
        /// eight compare-and-branch tests is most of a stretch's set-up.
        #[inline(always)]
        pub(super) fn stretch(
            s0: f32,
            t0: f32,
            s1: f32,
            t1: f32,
            n: usize,
            w: i32,
            h: i32,
        ) -> super::Stretch {
            use std::arch::x86_64::{
                _mm_add_epi32, _mm_and_si128, _mm_castps_si128, _mm_cmpge_ps,
                _mm_cmpgt_epi32, _mm_cmplt_epi32, _mm_cmpord_ps, _mm_cvtsi128_si32,
                _mm_cvttps_epi32, _mm_movemask_epi8, _mm_mul_epu32, _mm_mul_ps, _mm_or_si128,
                _mm_set1_epi32, _mm_set1_ps, _mm_setr_epi32, _mm_setr_ps, _mm_shuffle_epi32,
                _mm_srai_epi32, _mm_sub_ps, _mm_unpacklo_epi64, _mm_xor_si128,
            };
            let r = super::STEP_RECIP[n];
            // SAFETY: these intrinsics need SSE2, which this function is only
            // built with (`simd!`: x86-64 with SSE2, its baseline); they
            // touch no memory.
            unsafe {
                // [s0, t0, s1 - s0, t1 - t0] (`x - 0.0` is `x`, signed zeros
                // and NaN included), scaled: the four products of the scalar
                // code, rounded the same.
                let f = _mm_mul_ps(
                    _mm_sub_ps(_mm_setr_ps(s0, t0, s1, t1), _mm_setr_ps(0.0, 0.0, s0, t0)),
                    _mm_setr_ps(super::ONE, super::ONE, r, r),
                );
                // `as i32`: truncation gives i32::MIN for NaN and for anything
                // out of range; at or above 2^31 that becomes i32::MAX (the xor
                // with all ones), and NaN 0.
                let big = _mm_castps_si128(_mm_cmpge_ps(f, _mm_set1_ps(2_147_483_648.0)));
                let num = _mm_castps_si128(_mm_cmpord_ps(f, f));
                let v = _mm_and_si128(_mm_xor_si128(_mm_cvttps_epi32(f), big), num);
                // The last pixel's coordinates, s + ds·(n − 1) and t + dt·(n − 1)
                // wrapping: the low halves of unsigned 32 × 32 products are the
                // wrapping products (lanes 0 and 2 multiply).
                let steps = _mm_shuffle_epi32::<0b11_11_11_10>(v);
                let k = _mm_set1_epi32(n as i32 - 1);
                let prod = _mm_shuffle_epi32::<0b10_00_10_00>(_mm_mul_epu32(steps, k));
                let ends = _mm_unpacklo_epi64(v, _mm_add_epi32(v, prod));
                // [s, t, se, te]: each ≥ 0 and its texel below the size.
                let size = _mm_setr_epi32(w, h, w, h);
                let within = _mm_and_si128(
                    _mm_cmpgt_epi32(ends, _mm_set1_epi32(-1)),
                    _mm_cmpgt_epi32(size, _mm_srai_epi32::<16>(ends)),
                );
                // |ds|, |dt| < 2^24 (lanes 2 and 3; lanes 0 and 1 pass).
                let small = _mm_or_si128(
                    _mm_and_si128(
                        _mm_cmpgt_epi32(v, _mm_set1_epi32(-(1 << 24))),
                        _mm_cmplt_epi32(v, _mm_set1_epi32(1 << 24)),
                    ),
                    _mm_setr_epi32(-1, -1, 0, 0),
                );
                let inside = _mm_movemask_epi8(_mm_and_si128(within, small)) == 0xFFFF;
                super::Stretch {
                    s: _mm_cvtsi128_si32(v),
                    t: _mm_cvtsi128_si32(_mm_shuffle_epi32::<0b01_01_01_01>(v)),
                    ds: _mm_cvtsi128_si32(_mm_shuffle_epi32::<0b10_10_10_10>(v)),
                    dt: _mm_cvtsi128_si32(_mm_shuffle_epi32::<0b11_11_11_11>(v)),
                    inside,
                }
            }
        }
    }

    surfcache_texels::portable! {
        /// [`super::stretch_scalar`] where there is no SSE2.
        #[inline(always)]
        pub(super) fn stretch(
            s0: f32,
            t0: f32,
            s1: f32,
            t1: f32,
            n: usize,
            w: i32,
            h: i32,
        ) -> super::Stretch {
            super::stretch_scalar(s0, t0, s1, t1, n, w, h)
        }
    }

    surfcache_texels::simd! {
        /// Asks for the cache line of `texel` ahead of its use (SSE's
        /// prefetch).
        #[inline(always)]
        pub(super) fn prefetch(texel: &Rgb565) {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            // SAFETY: SSE is enabled (the x86-64 baseline, which `simd!`
            // requires); a prefetch reads nothing into the program and cannot
            // fault, and the pointer comes from a reference anyway.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(std::ptr::from_ref(texel).cast::<i8>()) };
        }
    }

    surfcache_texels::portable! {
        /// Nothing where there is no SSE: a prefetch is only a hint.
        #[inline(always)]
        pub(super) fn prefetch(texel: &Rgb565) {
            let _ = texel;
        }

        /// [`sample_window_scalar`] where there is no SSE2.
        #[inline(always)]
        pub(super) fn sample_window<P: FramePixel, const WIDE: bool>(
            texels: &[Rgb565; super::WINDOW],
            factors: i32,
            out: &mut [P],
            s: i32,
            t: i32,
            ds: i32,
            dt: i32,
        ) {
            sample_window_scalar(texels, factors, out, s, t, ds, dt)
        }
    }

    /// `sample_window`'s texels, one pixel at a time in plain integers: the
    /// same index `t · stride + s` of the integer parts, masked to the
    /// window (the caller checked that it is inside).
    #[inline(always)]
    #[cfg_attr(not(test), allow(dead_code))] // where `SIMD`, only tests call it
    pub(super) fn sample_window_scalar<P: FramePixel>(
        texels: &[Rgb565; super::WINDOW],
        factors: i32,
        out: &mut [P],
        s: i32,
        t: i32,
        ds: i32,
        dt: i32,
    ) {
        let stride = (factors >> 16) as u32;
        let (mut s, mut t) = (s, t);
        for px in out {
            let at = ((t >> 16) as u32)
                .wrapping_mul(stride)
                .wrapping_add((s >> 16) as u32);
            *px = P::from_rgb565(texels[at as usize & (super::WINDOW - 1)]);
            s = s.wrapping_add(ds);
            t = t.wrapping_add(dt);
        }
    }

    surfcache_texels::multiversion! {
        /// [`super::id_band`] compiled for `isa`.
        pub(super) fn id_band(
            polys: &[ScreenPolygon],
            order: &[u32],
            width: u32,
            y_start: u32,
            rows: u32,
            ids: &mut [u32],
            depth: &mut [f32],
        ) = super::id_band::<false>;
        Avx2: id_band_avx2 = super::id_band::<true>,
    }

    surfcache_texels::multiversion! {
        /// [`super::gather`] compiled for `isa`.
        pub(super) fn gather(
            polys: usize,
            w: usize,
            ids: &[u32],
            depth: &[f32],
            table: &mut Vec<super::Coverage>,
        ) -> super::BandResult = super::gather;
        Avx2: gather_avx2 = super::gather,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::span;

    /// The id pass by its definition, pixel by pixel over a frame-sized
    /// buffer: every polygon in order, a pixel taken when its `1/z` is
    /// larger; coverage from every pixel. What the banded pass must equal.
    fn reference_ids(
        polys: &[ScreenPolygon],
        width: u32,
        height: u32,
    ) -> (Vec<u32>, Vec<Coverage>) {
        let w = width as usize;
        let mut ids = vec![NONE; w * height as usize];
        let mut depth = vec![0.0f32; w * height as usize];
        for (i, p) in polys.iter().enumerate() {
            for y in p.y0..p.y1.min(height) {
                let (x0, x1) = span(&p.edges, y, width);
                for x in x0..x1 {
                    let iz = p.inv_z[0] * (x as f32 + 0.5)
                        + (p.inv_z[1] * (y as f32 + 0.5) + p.inv_z[2]);
                    let at = y as usize * w + x as usize;
                    if iz > depth[at] {
                        depth[at] = iz;
                        ids[at] = i as u32;
                    }
                }
            }
        }
        let mut coverage = vec![Coverage::default(); polys.len()];
        for (&id, &d) in ids.iter().zip(&depth) {
            if id != NONE {
                let c = &mut coverage[id as usize];
                c.pixels += 1;
                c.max_inv_z = c.max_inv_z.max(d);
            }
        }
        (ids, coverage)
    }

    /// Texturing by its definition: each maximal stretch of one id in a row
    /// of a frame-sized id buffer.
    fn reference_texture(
        ids: &[u32],
        draws: &[Option<Draw>],
        texels: &[Rgb565],
        width: u32,
        texturing: Texturing,
        background: Rgb565,
        color: &mut [Rgb565],
    ) {
        let w = width as usize;
        for (r, (out, ids)) in color.chunks_mut(w).zip(ids.chunks(w)).enumerate() {
            let y = r as f32 + 0.5;
            let mut x = 0;
            while x < w {
                let mut end = x + 1;
                while end < w && ids[end] == ids[x] {
                    end += 1;
                }
                let run = &mut out[x..end];
                match draws.get(ids[x] as usize).copied().flatten() {
                    Some(d) => match texturing {
                        Texturing::PerPixel => per_pixel(&d, texels, x, y, run),
                        Texturing::Affine16 => reference_affine16(&d, texels, x, y, run),
                    },
                    None => run.fill(background),
                }
                x = end;
            }
        }
    }

    /// Affine runs of 16 stepped pixel by pixel, every texel clamped: what
    /// `affine16` computes with its unclamped stretches.
    fn reference_affine16(d: &Draw, texels: &[Rgb565], x0: usize, y: f32, run: &mut [Rgb565]) {
        let (mut s0, mut t0) = exact(d, x0 as f32 + 0.5, y);
        for (c, chunk) in run.chunks_mut(STEP).enumerate() {
            let n = chunk.len();
            let (s1, t1) = exact(d, (x0 + c * STEP + n) as f32 + 0.5, y);
            let mut s = (s0 * ONE) as i32;
            let mut t = (t0 * ONE) as i32;
            let ds = ((s1 - s0) * (ONE / n as f32)) as i32;
            let dt = ((t1 - t0) * (ONE / n as f32)) as i32;
            for px in chunk.iter_mut() {
                *px = fetch(d, texels, s >> 16, t >> 16);
                s = s.wrapping_add(ds);
                t = t.wrapping_add(dt);
            }
            (s0, t0) = (s1, t1);
        }
    }

    use crate::test_rng::Rng;

    #[test]
    fn banded_passes_equal_the_reference() {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        // More than a texturing window, so that slots near the end are
        // drawn through a window that ends at the end of the texels.
        let texels: Vec<Rgb565> = (0..264 * 560)
            .map(|i| Rgb565((i * 7919 % 65536) as u16))
            .collect();
        let mut covered = 0;
        for case in 0..60 {
            let (width, height) = (1 + (rng.next() % 300) as u32, 1 + (rng.next() % 200) as u32);
            let n = (rng.next() % 40) as usize;
            let (wf, hf) = (width as f32, height as f32);
            let polys: Vec<ScreenPolygon> = (0..n)
                .map(|i| {
                    // Triangles (always convex), partly off screen, and
                    // planes that sometimes pass through 1/z = 0, with shared
                    // depths now and then so that ties are decided too.
                    let verts: Vec<[f32; 2]> = (0..3)
                        .map(|_| [rng.f(-0.3 * wf, 1.3 * wf), rng.f(-0.3 * hf, 1.3 * hf)])
                        .collect();
                    let inv_z = if rng.next().is_multiple_of(4) {
                        [0.0, 0.0, 0.5]
                    } else {
                        [rng.f(-0.01, 0.01), rng.f(-0.01, 0.01), rng.f(-0.5, 2.0)]
                    };
                    ScreenPolygon::on_screen(i as u32, &verts, inv_z, height)
                })
                .collect();
            let (want_ids, want_cov) = reference_ids(&polys, width, height);
            let band = 1 + (rng.next() % 20) as u32;
            // Every instruction set this CPU runs gives the same runs and
            // coverage; the best one's are checked against the reference.
            let isas = Isa::testable(&BAND_ISAS);
            let mut runs = Runs::default();
            let cov = id_pass(&polys, width, height, band, &mut runs);
            for &isa in &isas {
                let mut again = Runs::default();
                let c = id_pass_with(isa, &polys, width, height, band, &mut again);
                assert_eq!(again.runs, runs.runs, "case {case}: {isa:?} runs");
                assert_eq!(again.rows, runs.rows, "case {case}: {isa:?} rows");
                for (a, b) in c.iter().zip(&cov) {
                    assert_eq!(
                        (a.pixels, a.max_inv_z.to_bits()),
                        (b.pixels, b.max_inv_z.to_bits())
                    );
                }
            }
            let mut ids = Vec::new();
            for y in 0..height as usize {
                for r in runs.row(y) {
                    ids.extend(std::iter::repeat_n(r.id, usize::from(r.x1 - r.x0)));
                }
            }
            assert_eq!(ids, want_ids, "case {case}: ids");
            covered += ids.iter().filter(|&&i| i != NONE).count();
            for (i, (a, b)) in cov.iter().zip(&want_cov).enumerate() {
                assert_eq!(a.pixels, b.pixels, "case {case}: pixels of {i}");
                assert_eq!(
                    a.max_inv_z.to_bits(),
                    b.max_inv_z.to_bits(),
                    "case {case}: nearest of {i}"
                );
            }
            // Texturing from the runs against texturing from the ids.
            let draws: Vec<Option<Draw>> = (0..n)
                .map(|_| {
                    (!rng.next().is_multiple_of(5)).then(|| {
                        let (w, h) = (1 + (rng.next() % 256) as u32, 1 + (rng.next() % 256) as u32);
                        // The cache's strides (unpadded, the default pitch)
                        // and an uncached surface's own width.
                        let stride = [256, 264, 300, w as usize][(rng.next() % 4) as usize];
                        let span = (h as usize - 1) * stride + w as usize;
                        Draw {
                            inv_z: [rng.f(-0.01, 0.01), rng.f(-0.01, 0.01), rng.f(0.1, 2.0)],
                            s_z: [rng.f(-1.0, 1.0), rng.f(-1.0, 1.0), rng.f(-50.0, 300.0)],
                            t_z: [rng.f(-1.0, 1.0), rng.f(-1.0, 1.0), rng.f(-50.0, 300.0)],
                            source: Source::Arena,
                            // Anywhere, a few slots running past the end of
                            // the texels (the clamped path).
                            offset: (rng.next() % (texels.len() - span + 2_000) as u64) as usize,
                            stride,
                            width: w,
                            height: h,
                        }
                    })
                })
                .collect();
            for texturing in [Texturing::Affine16, Texturing::PerPixel] {
                let bg = Rgb565(0x1234);
                let mut want = vec![Rgb565::BLACK; ids.len()];
                reference_texture(&want_ids, &draws, &texels, width, texturing, bg, &mut want);
                let mut got = vec![Rgb565::BLACK; ids.len()];
                let band = 1 + (rng.next() % 20) as u32;
                let paint = Paint {
                    draws: &draws,
                    arena: &texels,
                    direct: &[],
                    texturing,
                    background: bg,
                };
                texture_pass(&runs, &paint, width, band, &mut got);
                assert!(got == want, "case {case}: {texturing:?} pixels differ");
                // The same pass writing a window's 32-bit pixels: exactly
                // the RGB565 ones through the table.
                let mut xrgb = vec![7u32; ids.len()];
                texture_pass(&runs, &paint, width, band, &mut xrgb);
                let converted: Vec<u32> = got.iter().map(|&c| crate::pixel::xrgb8888(c)).collect();
                assert!(
                    xrgb == converted,
                    "case {case}: {texturing:?} 32-bit pixels differ"
                );
            }
        }
        assert!(covered > 100_000, "the cases cover {covered} pixels");
    }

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
    fn stretch_set_up_equals_its_definition() {
        // Values near every boundary the set-up decides on: the ends of the
        // surface, 2^24 steps, i32's range (saturation), and the special
        // values (NaN gives 0, infinities saturate).
        let special = [
            0.0,
            -0.0,
            1e-9,
            -1e-9,
            0.999_99,
            1.0,
            15.999,
            16.0,
            255.99998,
            256.0,
            -0.5,
            32_767.0,
            32_768.0,
            -32_768.0,
            -32_769.0,
            1e9,
            -1e9,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MAX,
            f32::MIN,
        ];
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let value = |rng: &mut Rng| match rng.next() % 4 {
            0 => special[(rng.next() % special.len() as u64) as usize],
            1 => rng.f(-4.0, 300.0),
            2 => rng.f(-40_000.0, 40_000.0),
            _ => f32::from_bits(rng.next() as u32),
        };
        let mut inside = 0;
        for _ in 0..400_000 {
            let (s0, t0) = (value(&mut rng), value(&mut rng));
            // Often a plausible stretch's other end, sometimes anything.
            let (s1, t1) = if rng.next().is_multiple_of(2) {
                (s0 + rng.f(-20.0, 20.0), t0 + rng.f(-20.0, 20.0))
            } else {
                (value(&mut rng), value(&mut rng))
            };
            let n = 1 + (rng.next() % STEP as u64) as usize;
            let (w, h) = (1 + (rng.next() % 256) as i32, 1 + (rng.next() % 256) as i32);
            let want = stretch_scalar(s0, t0, s1, t1, n, w, h);
            let got = isa::stretch(s0, t0, s1, t1, n, w, h);
            assert_eq!(got, want, "{s0} {t0} {s1} {t1} n {n} {w}x{h}");
            inside += usize::from(want.inside);
        }
        assert!(inside > 10_000, "{inside} stretches inside");
    }

    #[test]
    fn the_best_instruction_set_is_supported() {
        let best = Isa::best_of(&BAND_ISAS);
        assert!(best.is_supported());
        assert_eq!(Isa::testable(&BAND_ISAS)[0], best);
        if Isa::Avx2.is_supported() {
            assert_eq!(best, Isa::Avx2);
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

    #[test]
    fn the_window_samples_what_plain_indexing_does() {
        // Windows are made here in any build (`fit`), so that the portable
        // build's plain sampling is checked too.
        let mut rng = Rng(0x2545_F491_4F6C_DD1D);
        let texels: Vec<Rgb565> = (0..300_000u32)
            .map(|i| Rgb565((i.wrapping_mul(40_503) >> 3) as u16))
            .collect();
        let mut tall = 0;
        for case in 0..4_000 {
            let (w, h) = (1 + (rng.next() % 256) as u32, 1 + (rng.next() % 256) as u32);
            // The default pitch, no padding, and any stride a surface has.
            let stride = [264, 256, w as usize, 255 + (rng.next() % 700) as usize]
                [(rng.next() % 4) as usize];
            let span = (h as usize - 1) * stride + w as usize;
            // Every eighth slot near the end of the texels.
            let offset = if case % 8 == 0 {
                texels.len() - span - (rng.next() % 1_000) as usize
            } else {
                (rng.next() % (texels.len() - span) as u64) as usize
            };
            let d = Draw {
                offset,
                stride,
                width: w,
                height: h,
                ..draw(w, h)
            };
            let Some(win) = Window::fit(&d, &texels) else {
                assert!(
                    span > WINDOW || offset + WINDOW > texels.len(),
                    "case {case}: no window for {w}x{h} at stride {stride}"
                );
                continue;
            };
            tall += usize::from(win.narrow_t != i32::MAX);
            // A stretch from one texel inside the surface to another: on
            // a surface of more than 2^16 texels, some of them in its last
            // rows (the wide indices).
            let n = 1 + (rng.next() % STEP as u64) as usize;
            let pick = |rng: &mut Rng, max: u32| (rng.next() % (u64::from(max) << 16)) as i32;
            let (s0, t0) = (pick(&mut rng, w), pick(&mut rng, h));
            let (s1, t1) = (pick(&mut rng, w), pick(&mut rng, h));
            let steps = (n as i32 - 1).max(1);
            let (ds, dt) = ((s1 - s0) / steps, (t1 - t0) / steps);
            let mut want = [Rgb565::BLACK; STEP];
            sample_inside(&mut want[..n], surface(&d, &texels), stride, s0, t0, ds, dt);
            let mut got = [Rgb565::WHITE; STEP];
            win.sample(&mut got[..n], s0, t0, ds, dt);
            assert_eq!(
                got[..n],
                want[..n],
                "case {case}: {w}x{h} at stride {stride}, offset {offset}"
            );
            let mut plain = [Rgb565::WHITE; STEP];
            isa::sample_window_scalar(win.texels, win.factors, &mut plain[..n], s0, t0, ds, dt);
            assert_eq!(plain[..n], want[..n], "case {case}: plain window");
        }
        assert!(tall > 100, "{tall} surfaces of more than 2^16 texels");
    }
}
