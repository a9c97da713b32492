//! Culling and clipping of one piece: back faces, the view frustum, and
//! the screen-space setup the rasterizer needs.
//!
//! A piece is dropped when the eye is behind its plane (unless it is
//! two-sided), or when nothing of it is left after clipping against the
//! near plane and the four sides of the frustum (a pixel of guard band
//! wide). What is left is projected to the screen, and its plane gives the
//! screen-linear forms of `1/z`, `s/z` and `t/z` (surface texel coordinates
//! over depth) that both passes evaluate at pixel centres. The setup is
//! done in `f64`; the passes run in `f32`.
//!
//! Shared edges of neighbouring pieces are clipped and crossed with their
//! end points in one canonical order, so both sides compute the same
//! numbers and the fill rule leaves no crack and draws no pixel twice.

use surfcache_world::Piece;
use surfcache_world::glam::DVec3;

use crate::camera::{NEAR, View};
use crate::surfaces::UvBounds;

/// A clipped, projected piece, ready for the id and depth pass.
#[derive(Clone, Debug)]
pub(crate) struct ScreenPolygon {
    /// The piece (index into `Scene::pieces`).
    pub piece: u32,
    /// Edges in pixels (of a convex polygon), not horizontal.
    pub edges: Vec<Edge>,
    /// Rows whose centres it may cover: `y0..y1`.
    pub y0: u32,
    /// End of the rows (exclusive).
    pub y1: u32,
    /// `1/z = a·sx + b·sy + c` over the piece's plane.
    pub inv_z: [f32; 3],
    /// Texel-space bounds (mip 0) of the part inside the frustum.
    pub seen: UvBounds,
    /// The plane's `1/z` form in `f64` and the view-space texel gradients,
    /// kept for the texturing setup once the mip level is known.
    pub setup: TexelSetup,
}

#[cfg(test)]
impl ScreenPolygon {
    /// A polygon given on the screen (convex `verts` in pixels) with its
    /// `1/z` form, for tests of the passes.
    pub fn on_screen(piece: u32, verts: &[[f32; 2]], inv_z: [f32; 3], height: u32) -> Self {
        let (ymin, ymax) = verts
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v[1]), hi.max(v[1]))
            });
        let h = height as f32;
        ScreenPolygon {
            piece,
            edges: edges(verts),
            y0: ceil_in(ymin - 0.5, h),
            y1: ceil_in(ymax - 0.5, h),
            inv_z,
            seen: UvBounds {
                u0: 0.0,
                v0: 0.0,
                u1: 0.0,
                v1: 0.0,
            },
            setup: TexelSetup {
                inv_z: [0.0; 3],
                u_eye: 0.0,
                u_lin: [0.0; 3],
                v_eye: 0.0,
                v_lin: [0.0; 3],
            },
        }
    }
}

/// What the texturing setup needs from the piece's plane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TexelSetup {
    inv_z: [f64; 3],
    /// `u` at the eye and the screen-linear form of the view-space `u` gradient.
    u_eye: f64,
    u_lin: [f64; 3],
    v_eye: f64,
    v_lin: [f64; 3],
}

impl TexelSetup {
    /// Screen-linear forms of `s/z` and `t/z`, where `(s, t)` is the texel
    /// of the surface at mip `mip` whose origin is `(su, sv)` in texels of
    /// that level: `s = u · 2^-mip − su`.
    pub fn surface_forms(&self, mip: u32, su: i32, sv: i32) -> ([f32; 3], [f32; 3]) {
        let scale = (-f64::from(mip)).exp2();
        let form = |eye: f64, lin: [f64; 3], origin: i32| {
            let k = eye * scale - f64::from(origin);
            [
                (k * self.inv_z[0] + scale * lin[0]) as f32,
                (k * self.inv_z[1] + scale * lin[1]) as f32,
                (k * self.inv_z[2] + scale * lin[2]) as f32,
            ]
        };
        (
            form(self.u_eye, self.u_lin, su),
            form(self.v_eye, self.v_lin, sv),
        )
    }
}

/// Why a piece was not set up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Culled {
    /// The eye is behind (or in) its plane.
    BackFace,
    /// Nothing of it is inside the frustum, or it covers no pixel centre row.
    Outside,
}

/// Culls, clips and projects piece `id`.
pub(crate) fn setup(id: u32, piece: &Piece, view: &View) -> Result<ScreenPolygon, Culled> {
    setup_with::<true>(id, piece, view)
}

/// [`setup`], with or without its cull of pieces wholly outside one plane
/// of the frustum before clipping (the tests compare the two).
fn setup_with<const PRECULL: bool>(
    id: u32,
    piece: &Piece,
    view: &View,
) -> Result<ScreenPolygon, Culled> {
    let n = piece.plane.normal.as_dvec3();
    // Signed distance of the eye from the plane; `k = -eye_distance`.
    let eye_distance = n.dot(view.eye) - f64::from(piece.plane.dist);
    let facing = eye_distance > 1e-3;
    let behind = eye_distance < -1e-3;
    if !(facing || (piece.two_sided && behind)) {
        return Err(Culled::BackFace);
    }
    let planes = [
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, view.tan_x),
        DVec3::new(-1.0, 0.0, view.tan_x),
        DVec3::new(0.0, 1.0, view.tan_y),
        DVec3::new(0.0, -1.0, view.tan_y),
    ];
    let offset = |i: usize| if i == 0 { -f64::from(NEAR) } else { 0.0 };
    // Most of a PVS's front faces are outside the frustum. One whose every
    // vertex is outside one plane by more than [`OUTSIDE_MARGIN`] clips to
    // nothing (clipped points are convex combinations of the vertices, so
    // they stay outside that plane, and their rounding is far below the
    // margin): culled here, before clipping.
    let mut near_verts = [DVec3::ZERO; 16];
    let small = piece.polygon.len() <= near_verts.len();
    if small && PRECULL {
        for (v, p) in near_verts.iter_mut().zip(&piece.polygon) {
            *v = view.to_view(p.as_dvec3());
        }
        let verts = &near_verts[..piece.polygon.len()];
        let outside = planes.iter().enumerate().any(|(i, pl)| {
            verts
                .iter()
                .all(|&v| pl.dot(v) + offset(i) < -OUTSIDE_MARGIN)
        });
        if outside && verts.len() >= 3 {
            return Err(Culled::Outside);
        }
    }
    let near = (small && PRECULL).then(|| &near_verts[..piece.polygon.len()]);
    SCRATCH.with(|s| match s.try_borrow_mut() {
        Ok(mut s) => clip_and_project(id, piece, view, eye_distance, &planes, near, &mut s),
        // Only if a setup ran inside a setup on one thread.
        Err(_) => clip_and_project(
            id,
            piece,
            view,
            eye_distance,
            &planes,
            near,
            &mut Scratch::default(),
        ),
    })
}

/// The clipping's buffers, which each thread keeps from piece to piece (and
/// frame to frame) instead of allocating three `Vec`s a piece.
#[derive(Default)]
struct Scratch {
    poly: Vec<DVec3>,
    clipped: Vec<DVec3>,
    verts: Vec<[f32; 2]>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = const {
        std::cell::RefCell::new(Scratch {
            poly: Vec::new(),
            clipped: Vec::new(),
            verts: Vec::new(),
        })
    };
}

/// The rest of [`setup_with`] for a piece that faces the eye: clipped
/// against the frustum's `planes` (the near plane first), projected, and
/// its screen forms. `near` is its vertices in view space when the cull
/// before clipping computed them.
fn clip_and_project(
    id: u32,
    piece: &Piece,
    view: &View,
    eye_distance: f64,
    planes: &[DVec3; 5],
    near: Option<&[DVec3]>,
    s: &mut Scratch,
) -> Result<ScreenPolygon, Culled> {
    let n = piece.plane.normal.as_dvec3();
    let offset = |i: usize| if i == 0 { -f64::from(NEAR) } else { 0.0 };
    let (mut poly, mut scratch) = (&mut s.poly, &mut s.clipped);
    poly.clear();
    match near {
        Some(near) => poly.extend_from_slice(near),
        None => poly.extend(piece.polygon.iter().map(|p| view.to_view(p.as_dvec3()))),
    }
    if poly.len() < 3 || poly.iter().any(|v| !v.is_finite()) {
        return Err(Culled::Outside);
    }
    for (i, pl) in planes.iter().enumerate() {
        let offset = offset(i);
        clip(poly, scratch, |v| pl.dot(v) + offset);
        std::mem::swap(&mut poly, &mut scratch);
        if poly.len() < 3 {
            return Err(Culled::Outside);
        }
    }
    let verts = &mut s.verts;
    verts.clear();
    verts.extend(poly.iter().map(|&v| {
        let (x, y) = view.project(v);
        [x as f32, y as f32]
    }));
    let (ymin, ymax) = verts
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v[1]), hi.max(v[1]))
        });
    let h = view.height as f32;
    let y0 = ceil_in(ymin - 0.5 - CRACK_GUARD, h);
    let y1 = ceil_in(ymax - 0.5 + CRACK_GUARD, h);
    if y0 >= y1 {
        return Err(Culled::Outside);
    }

    // The plane in view space: n_v · V = k.
    let k = -eye_distance;
    let n_v = view.dir_to_view(n);
    let lin = view.screen_linear(n_v);
    let inv_z = [lin[0] / k, lin[1] / k, lin[2] / k];
    let tm = &piece.texel_map;
    let ua = tm.u_axis.as_dvec3();
    let va = tm.v_axis.as_dvec3();
    let setup = TexelSetup {
        inv_z,
        u_eye: ua.dot(view.eye) + f64::from(tm.u_offset),
        u_lin: view.screen_linear(view.dir_to_view(ua)),
        v_eye: va.dot(view.eye) + f64::from(tm.v_offset),
        v_lin: view.screen_linear(view.dir_to_view(va)),
    };
    let mut seen = UvBounds {
        u0: f64::INFINITY,
        v0: f64::INFINITY,
        u1: f64::NEG_INFINITY,
        v1: f64::NEG_INFINITY,
    };
    for v in poly.iter() {
        let world = view.eye + view.right * v.x + view.up * v.y + view.forward * v.z;
        let (u, t) = (
            ua.dot(world) + f64::from(tm.u_offset),
            va.dot(world) + f64::from(tm.v_offset),
        );
        seen.u0 = seen.u0.min(u);
        seen.u1 = seen.u1.max(u);
        seen.v0 = seen.v0.min(t);
        seen.v1 = seen.v1.max(t);
    }
    Ok(ScreenPolygon {
        piece: id,
        seen,
        edges: edges(verts),
        y0,
        y1,
        inv_z: [inv_z[0] as f32, inv_z[1] as f32, inv_z[2] as f32],
        setup,
    })
}

/// How far outside one frustum plane (world units, along its unnormalised
/// normal) every vertex of a piece must be for [`setup`] to cull it
/// before clipping: far above the rounding of a clipped point's distance
/// (about 1e-11 on maps some 10^4 units across), far below a pixel.
const OUTSIDE_MARGIN: f64 = 1e-6;

/// Sutherland–Hodgman: the part of convex `poly` where `dist(v) >= 0`.
fn clip(poly: &[DVec3], out: &mut Vec<DVec3>, dist: impl Fn(DVec3) -> f64) {
    out.clear();
    let n = poly.len();
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let (da, db) = (dist(a), dist(b));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            // Canonical order: the same edge walked either way gives the
            // same point.
            let (p, q, dp, dq) = if lex_less(a, b) {
                (a, b, da, db)
            } else {
                (b, a, db, da)
            };
            let t = dp / (dp - dq);
            out.push(p + (q - p) * t);
        }
    }
}

fn lex_less(a: DVec3, b: DVec3) -> bool {
    (a.x, a.y, a.z) < (b.x, b.y, b.z)
}

/// An edge of a screen polygon, top to bottom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Edge {
    /// Its upper end (smaller `y`).
    y_top: f32,
    /// The rows it bounds: centres in `y_from..y_to`, its own extent
    /// widened by [`CRACK_GUARD`] at both ends (so that a centre just past
    /// an exactly horizontal edge, which bounds nothing, still finds the
    /// polygon's sides).
    y_from: f32,
    y_to: f32,
    /// `x` at `y_top`.
    x_top: f32,
    /// `dx / dy`.
    slope: f32,
    /// How far a span crossing this edge is widened, in pixels along `x`:
    /// [`CRACK_GUARD`] measured across the edge.
    widen: f32,
    /// The edge's own extent along `x`, widened by [`CRACK_GUARD`]: a
    /// widened crossing never reaches past it. (Across a nearly horizontal
    /// edge the guard is many pixels along `x`; a row centre within the
    /// guard of such an edge's end would otherwise take pixels up to that
    /// far beyond the polygon's corner.)
    x_min: f32,
    x_max: f32,
}

/// Spans are widened by this many pixels across each edge (1/512).
///
/// Neighbouring pieces that share an edge compute it from the same end
/// points and meet exactly. But where one face's edge has a vertex in its
/// middle that its neighbour's lacks (a T-junction: a face split along a
/// texel grid line meeting an unsplit neighbour, or the map's own), the two
/// sides round differently, by a few ulps, and a pixel centre that falls in
/// between belongs to neither: a crack through which the background (a hole)
/// shows, about one pixel in a few hundred frames. Widening every span by
/// a 1/512 pixel closes such cracks; a centre that lands within the guard of
/// a shared edge is claimed by both sides and the depth test keeps one, so
/// nothing is drawn twice.
pub(crate) const CRACK_GUARD: f32 = 1.0 / 512.0;

/// The non-horizontal edges of convex `verts`, each oriented top to bottom
/// (so that an edge shared with a neighbour gives the same numbers).
pub(crate) fn edges(verts: &[[f32; 2]]) -> Vec<Edge> {
    let n = verts.len();
    // At most one edge a vertex: allocated once (a filtered iterator's
    // `collect` would start small and grow).
    let mut out = Vec::with_capacity(n);
    out.extend((0..n).filter_map(|i| {
        let a = verts[i];
        let b = verts[(i + 1) % n];
        let (p, q) = if a[1] < b[1] {
            (a, b)
        } else if b[1] < a[1] {
            (b, a)
        } else {
            return None;
        };
        let slope = (q[0] - p[0]) / (q[1] - p[1]);
        Some(Edge {
            y_top: p[1],
            y_from: p[1] - CRACK_GUARD,
            y_to: q[1] + CRACK_GUARD,
            x_top: p[0],
            slope,
            widen: CRACK_GUARD * (1.0 + slope * slope).sqrt(),
            x_min: p[0].min(q[0]) - CRACK_GUARD,
            x_max: p[0].max(q[0]) + CRACK_GUARD,
        })
    }));
    out
}

/// The pixels of row `y` whose centres are inside the convex polygon of
/// `edges`: `x0..x1`, clamped to `0..width`. Empty when `x0 >= x1`.
///
/// Fill rule: a centre on a left or top edge is inside, on a right or
/// bottom edge outside, each edge widened by [`CRACK_GUARD`] (so pieces
/// sharing an edge may both claim a centre on it; the depth test keeps one).
#[inline]
#[cfg_attr(not(test), allow(dead_code))] // where `SIMD`, only tests call it
pub(crate) fn span(edges: &[Edge], y: u32, width: u32) -> (u32, u32) {
    let yc = y as f32 + 0.5;
    let (mut xl, mut xr) = (f32::INFINITY, f32::NEG_INFINITY);
    for e in edges {
        if e.y_from <= yc && yc < e.y_to {
            let x = e.x_top + (yc - e.y_top) * e.slope;
            xl = xl.min((x - e.widen).max(e.x_min));
            xr = xr.max((x + e.widen).min(e.x_max));
        }
    }
    if xl >= xr {
        return (0, 0);
    }
    let w = width as f32;
    (ceil_in(xl - 0.5, w), ceil_in(xr - 0.5, w))
}

/// [`span`] of the four rows `y..y + 4` at once, one row a lane (rows past
/// the frame's are computed and meaningless): the same operations on the
/// same `f32`s, so the same pixels. One row's edges make a chain of
/// dependent `min`s and `max`s; four rows share the chain's latency.
#[inline(always)]
pub(crate) fn spans4(edges: &[Edge], y: u32, width: u32) -> [(u32, u32); 4] {
    spans4_impl::spans4(edges, y, width)
}

surfcache_texels::simd! {
    mod spans4_impl {
        #![allow(unsafe_code)]

        use super::Edge;

        /// SSE2 (the x86-64 baseline, outside the `portable` build). Where
        /// `span` takes `f32::max` and `min` with an edge's `x_min` and
        /// `x_max`, `maxps` and `minps` give
        /// the same value: those bounds are never NaN (a vertex's `x` is finite
        /// or infinite), and both return the bound for a NaN first operand; they
        /// may differ only in a zero's sign, which neither the emptiness test
        /// nor the ceiling sees. The running `min` and `max` take operands that
        /// are never NaN, so `minps`/`maxps` are theirs too. The ceiling clamps
        /// to `0..=width` (below 2^16) before truncating, as `ceil_in` does.
        #[inline(always)]
        pub(super) fn spans4(edges: &[Edge], y: u32, width: u32) -> [(u32, u32); 4] {
            use std::arch::x86_64::{
                _mm_add_ps, _mm_and_ps, _mm_andnot_ps, _mm_andnot_si128, _mm_castps_si128,
                _mm_cmpge_ps, _mm_cmple_ps, _mm_cmplt_ps, _mm_cvtepi32_ps, _mm_cvttps_epi32,
                _mm_max_ps, _mm_min_ps, _mm_mul_ps, _mm_or_ps, _mm_set1_ps, _mm_setr_ps,
                _mm_storeu_si128, _mm_sub_epi32, _mm_sub_ps,
            };
            let row = |k: u32| y.wrapping_add(k) as f32 + 0.5;
            let (mut x0, mut x1) = ([0i32; 4], [0i32; 4]);
            // SAFETY: these intrinsics need SSE2, which this module is only
            // built with (`simd!`: x86-64 with SSE2); the two stores write
            // the local arrays of four `i32`s, unaligned stores of 16 bytes.
            unsafe {
                let yc = _mm_setr_ps(row(0), row(1), row(2), row(3));
                let (inf, neg_inf) = (_mm_set1_ps(f32::INFINITY), _mm_set1_ps(f32::NEG_INFINITY));
                let (mut xl, mut xr) = (inf, neg_inf);
                for e in edges {
                    let bounds = _mm_and_ps(
                        _mm_cmple_ps(_mm_set1_ps(e.y_from), yc),
                        _mm_cmplt_ps(yc, _mm_set1_ps(e.y_to)),
                    );
                    let x = _mm_add_ps(
                        _mm_set1_ps(e.x_top),
                        _mm_mul_ps(_mm_sub_ps(yc, _mm_set1_ps(e.y_top)), _mm_set1_ps(e.slope)),
                    );
                    let widen = _mm_set1_ps(e.widen);
                    let l = _mm_max_ps(_mm_sub_ps(x, widen), _mm_set1_ps(e.x_min));
                    let r = _mm_min_ps(_mm_add_ps(x, widen), _mm_set1_ps(e.x_max));
                    // A row the edge does not bound: the identity of min / max.
                    let l = _mm_or_ps(_mm_and_ps(bounds, l), _mm_andnot_ps(bounds, inf));
                    let r = _mm_or_ps(_mm_and_ps(bounds, r), _mm_andnot_ps(bounds, neg_inf));
                    xl = _mm_min_ps(l, xl);
                    xr = _mm_max_ps(r, xr);
                }
                let empty = _mm_castps_si128(_mm_cmpge_ps(xl, xr));
                let (half, zero, w) = (
                    _mm_set1_ps(0.5),
                    _mm_set1_ps(0.0),
                    _mm_set1_ps(width as f32),
                );
                let ceil = |v| {
                    let v = _mm_min_ps(_mm_max_ps(_mm_sub_ps(v, half), zero), w);
                    let i = _mm_cvttps_epi32(v);
                    // i + 1 where i < v (the compare's all ones is −1).
                    let up = _mm_castps_si128(_mm_cmplt_ps(_mm_cvtepi32_ps(i), v));
                    _mm_andnot_si128(empty, _mm_sub_epi32(i, up))
                };
                _mm_storeu_si128(x0.as_mut_ptr().cast(), ceil(xl));
                _mm_storeu_si128(x1.as_mut_ptr().cast(), ceil(xr));
            }
            std::array::from_fn(|k| (x0[k] as u32, x1[k] as u32))
        }
    }
}

surfcache_texels::portable! {
    mod spans4_impl {
        use super::{Edge, span};

        /// Row by row where there is no SSE2 (or in the `portable` build).
        #[inline(always)]
        pub(super) fn spans4(edges: &[Edge], y: u32, width: u32) -> [(u32, u32); 4] {
            std::array::from_fn(|k| span(edges, y.wrapping_add(k as u32), width))
        }
    }
}

/// `ceil(v)` clamped to `0..=max` (without a libm call: the baseline x86-64
/// target has no rounding instruction).
#[inline]
pub(crate) fn ceil_in(v: f32, max: f32) -> u32 {
    let v = v.clamp(0.0, max);
    let i = v as u32; // NaN gives 0
    if (i as f32) < v { i + 1 } else { i }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_spans_at_once_equal_span_row_by_row() {
        let mut rng = crate::test_rng::Rng(0x2545_F491_4F6C_DD1Du64);
        let mut next = |lo: f32, hi: f32| rng.f(lo, hi);
        let mut filled = 0;
        for case in 0..3_000 {
            let width = 1 + next(0.0, 1999.0) as u32;
            let h = next(1.0, 1200.0);
            // Convex polygons (points on an ellipse, in order), some tiny,
            // some far larger than the frame, some with horizontal or nearly
            // horizontal edges (shared corners on a row centre).
            let n = 3 + (next(0.0, 9.0) as usize);
            let (cx, cy) = (next(-0.5, 1.5) * width as f32, next(-0.5, 1.5) * h);
            let scale = [0.3, 4.0, 300.0, 5000.0][case % 4];
            let (rx, ry) = (next(0.0, scale), next(0.0, scale));
            let turn = next(0.0, std::f32::consts::TAU);
            let mut verts: Vec<[f32; 2]> = (0..n)
                .map(|k| {
                    let a = turn + k as f32 * std::f32::consts::TAU / n as f32;
                    [cx + rx * a.cos(), cy + ry * a.sin()]
                })
                .collect();
            if case % 5 == 0 {
                // Snap to row centres and pixel edges.
                for v in &mut verts {
                    *v = [v[0].round(), v[1].round() + 0.5];
                }
            }
            let edges = edges(&verts);
            let y0 = next(0.0, h) as u32;
            for y in (y0..y0 + 40).step_by(4) {
                let four = spans4(&edges, y, width);
                for (k, got) in four.into_iter().enumerate() {
                    let want = span(&edges, y + k as u32, width);
                    assert_eq!(got, want, "case {case}, row {}", y + k as u32);
                    filled += usize::from(want.0 < want.1);
                }
            }
        }
        assert!(filled > 10_000, "{filled} rows with pixels");
    }

    #[test]
    fn culling_before_clipping_changes_nothing() {
        use surfcache_world::glam::Vec3;
        use surfcache_world::{CameraPose, Plane, TexelMap, TexelRect, TextureId};

        use crate::camera::Camera;

        let mut rng = crate::test_rng::Rng(0x9E37_79B9_7F4A_7C15u64);
        let mut next = |lo: f32, hi: f32| rng.f(lo, hi);
        let (mut culled, mut kept, mut precull) = (0, 0, 0);
        for _ in 0..20_000 {
            // A convex polygon (a regular one, squashed and turned) in a
            // random plane, somewhere around a random camera; sometimes
            // tiny or far, sometimes with its plane through the eye.
            let centre = Vec3::new(
                next(-900.0, 900.0),
                next(-900.0, 900.0),
                next(-300.0, 300.0),
            );
            let (u, v) = (
                Vec3::new(next(-1.0, 1.0), next(-1.0, 1.0), next(-1.0, 1.0)),
                Vec3::new(next(-1.0, 1.0), next(-1.0, 1.0), next(-1.0, 1.0)),
            );
            let Some(normal) = u.cross(v).try_normalize() else {
                continue;
            };
            let u = u.normalize();
            let v = normal.cross(u);
            let size = if next(0.0, 1.0) < 0.2 {
                0.01
            } else {
                next(1.0, 600.0)
            };
            let n = 3 + (next(0.0, 6.0) as usize);
            let polygon: Vec<Vec3> = (0..n)
                .map(|k| {
                    let a = k as f32 * std::f32::consts::TAU / n as f32;
                    centre + (u * a.cos() * 1.7 + v * a.sin()) * size
                })
                .collect();
            let piece = Piece {
                texture: TextureId(0),
                polygon: polygon.clone(),
                texel_map: TexelMap {
                    u_axis: u,
                    u_offset: 3.0,
                    v_axis: v,
                    v_offset: -5.0,
                },
                rect: TexelRect {
                    u0: 0,
                    v0: 0,
                    width: 64,
                    height: 64,
                },
                density: 1.0,
                plane: Plane {
                    normal,
                    dist: normal.dot(polygon[0]),
                },
                two_sided: next(0.0, 1.0) < 0.5,
                surface: 0,
            };
            let pose = CameraPose {
                position: Vec3::new(next(-200.0, 200.0), next(-200.0, 200.0), next(-50.0, 50.0)),
                yaw: next(-3.2, 3.2),
                pitch: next(-1.4, 1.4),
            };
            let view = Camera::new(pose, 320, 200).view();
            let fast = setup_with::<true>(7, &piece, &view);
            let slow = setup_with::<false>(7, &piece, &view);
            match (&fast, &slow) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(format!("{a:?}"), format!("{b:?}"));
                    kept += 1;
                }
                (Err(a), Err(b)) => {
                    assert_eq!(a, b);
                    culled += 1;
                }
                _ => panic!("{fast:?} against {slow:?}"),
            }
            // How many the cull before clipping takes (without a second
            // code path to count them: the pieces outside one plane).
            let pts: Vec<DVec3> = polygon.iter().map(|p| view.to_view(p.as_dvec3())).collect();
            let outside_one = [
                (DVec3::new(0.0, 0.0, 1.0), -f64::from(NEAR)),
                (DVec3::new(1.0, 0.0, view.tan_x), 0.0),
                (DVec3::new(-1.0, 0.0, view.tan_x), 0.0),
                (DVec3::new(0.0, 1.0, view.tan_y), 0.0),
                (DVec3::new(0.0, -1.0, view.tan_y), 0.0),
            ]
            .iter()
            .any(|&(pl, off)| pts.iter().all(|&p| pl.dot(p) + off < -OUTSIDE_MARGIN));
            precull += usize::from(outside_one && !matches!(slow, Err(Culled::BackFace)));
        }
        assert!(
            kept > 1000 && culled > 1000 && precull > 1000,
            "{kept} kept, {culled} culled, {precull} before clipping"
        );
    }

    #[test]
    fn shared_edge_no_gap_overlap_only_within_the_guard() {
        // Two triangles splitting a quad along a diagonal: every centre
        // inside is covered, once, except centres within the crack guard of
        // the diagonal, which both may claim.
        let a = [[10.3, 5.2], [90.7, 5.2], [90.7, 60.9]];
        let b = [[10.3, 5.2], [90.7, 60.9], [10.3, 60.9]];
        for y in 0..70 {
            let (a0, a1) = span(&edges(&a), y, 100);
            let (b0, b1) = span(&edges(&b), y, 100);
            let mut covered = [0u8; 100];
            for x in a0..a1 {
                covered[x as usize] += 1;
            }
            for x in b0..b1 {
                covered[x as usize] += 1;
            }
            let yc = y as f32 + 0.5;
            for (x, &c) in covered.iter().enumerate() {
                let xc = x as f32 + 0.5;
                let inside = (5.2..60.9).contains(&yc) && (10.3..90.7).contains(&xc);
                // Distance of the centre from the shared diagonal, pixels.
                let (dx, dy) = (90.7f32 - 10.3, 60.9f32 - 5.2);
                let off = ((xc - 10.3) * dy - (yc - 5.2) * dx).abs() / dx.hypot(dy);
                let expected = if !inside {
                    0
                } else if off <= 1.5 * CRACK_GUARD {
                    c.max(1) // either side, or both
                } else {
                    1
                };
                assert_eq!(c, expected, "pixel {x},{y}");
            }
        }
    }

    /// Signed distance of `p` from the line `a → b`, in pixels (positive on
    /// its left as the screen shows it, `y` down).
    fn side(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx) / dx.hypot(dy)
    }

    #[test]
    fn a_shared_edge_covers_every_pixel_at_any_angle() {
        // Two triangles `a b c` and `b a d` on the two sides of their shared
        // edge `a b`, at many angles and sub-pixel offsets. Half of the
        // edges start at a pixel centre and step by whole pixels, so that
        // centres lie exactly on them: each must still be covered. Every
        // centre inside the union is covered at least once, exactly once
        // beyond the crack guard of the shared edge, never more than twice,
        // and none outside the union beyond the guard.
        let mut rng = crate::test_rng::Rng(0x2545_F491_4F6C_DD1D);
        let mut next = || rng.unit();
        let (w, h) = (64u32, 48u32);
        let guard = 2.0 * f64::from(CRACK_GUARD);
        let mut on_edge = 0;
        for case in 0..2000 {
            let angle = next() * std::f64::consts::TAU;
            let (a, b) = if case % 2 == 0 {
                let a = [
                    (8.0 + (next() * 40.0).floor()) + 0.5,
                    (8.0 + (next() * 30.0).floor()) + 0.5,
                ];
                let step = [(angle.cos() * 4.0).round(), (angle.sin() * 4.0).round()];
                if step == [0.0, 0.0] {
                    continue;
                }
                let k = 1.0 + (next() * 5.0).floor();
                (a, [a[0] + step[0] * k, a[1] + step[1] * k])
            } else {
                let a = [8.0 + next() * 48.0, 8.0 + next() * 32.0];
                let len = 3.0 + next() * 40.0;
                (a, [a[0] + angle.cos() * len, a[1] + angle.sin() * len])
            };
            // Apexes on either side of the edge, anywhere along it.
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let apex = |t: f64, off: f64| [a[0] + dx * t - dy * off, a[1] + dy * t + dx * off];
            let c = apex(next() * 1.4 - 0.2, 0.05 + next());
            let d = apex(next() * 1.4 - 0.2, -(0.05 + next()));
            let f = |p: [f64; 2]| [p[0] as f32, p[1] as f32];
            let one = edges(&[f(a), f(b), f(c)]);
            let two = edges(&[f(b), f(a), f(d)]);
            // Distance inside the triangle (negative: outside, at least
            // that far).
            let inside = |t: [[f64; 2]; 3], p: [f64; 2]| {
                let o = side(t[0], t[1], t[2]).signum();
                (0..3)
                    .map(|k| o * side(t[k], t[(k + 1) % 3], p))
                    .fold(f64::INFINITY, f64::min)
            };
            for y in 0..h {
                let mut covered = vec![0u8; w as usize];
                for e in [&one, &two] {
                    let (x0, x1) = span(e, y, w);
                    for x in x0..x1 {
                        covered[x as usize] += 1;
                    }
                }
                for (x, &n) in covered.iter().enumerate() {
                    let p = [x as f64 + 0.5, f64::from(y) + 0.5];
                    let (ia, ib) = (inside([a, b, c], p), inside([b, a, d], p));
                    let shared = side(a, b, p).abs();
                    // Between a and b along the edge (with a margin).
                    let t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy);
                    let along = t > 1e-3 && t < 1.0 - 1e-3;
                    let at = || format!("case {case} pixel {x},{y}: {a:?} {b:?} {c:?} {d:?}");
                    assert!(n <= 2, "{}: covered {n} times", at());
                    if shared == 0.0 && along {
                        on_edge += 1;
                        assert!(n >= 1, "{}: a centre on the shared edge is missed", at());
                    }
                    if ia > guard || ib > guard {
                        assert!(n >= 1, "{}: a centre inside is missed", at());
                    }
                    if (ia > guard || ib > guard) && shared > guard {
                        assert_eq!(n, 1, "{}: covered {n} times", at());
                    }
                    if ia < -guard && ib < -guard {
                        assert_eq!(n, 0, "{}: a centre outside is covered", at());
                    }
                }
            }
        }
        assert!(
            on_edge > 1000,
            "only {on_edge} centres fell on shared edges"
        );
    }

    #[test]
    fn clip_keeps_the_inside() {
        let poly = [
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(-1.0, 1.0, 0.0),
        ];
        let mut out = Vec::new();
        clip(&poly, &mut out, |v| v.x);
        assert_eq!(out.len(), 4);
        assert!(out.iter().all(|v| v.x >= 0.0));
        let mut reversed = poly;
        reversed.reverse();
        let mut out2 = Vec::new();
        clip(&reversed, &mut out2, |v| v.x);
        // The same crossing points whichever way the polygon runs.
        for p in &out {
            assert!(out2.contains(p));
        }
    }
}
