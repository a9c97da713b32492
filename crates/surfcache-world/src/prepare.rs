//! The preparation step: triangles → convex polygons in texture space →
//! density control → pieces of at most 256 × 256 texels.
//!
//! 1. **Polygons.** A surface arrives as triangles whose vertices carry a
//!    position, texel coordinates (texture coordinates × texture size) and
//!    light-map coordinates. Adjacent triangles that lie in one plane and
//!    share one affine texture and light-map mapping are merged greedily
//!    while the union stays convex (a planar face of a brush comes back
//!    whole; a curved patch stays a strip of small polygons). The cost is
//!    linear in the triangles times the merges, with a hash map of edges.
//! 2. **Mapping.** Each polygon's world→texel map is fitted exactly from its
//!    largest triangle, in `f64`.
//! 3. **Density.** The map's own density is kept ([`DensityMode::Native`]),
//!    or replaced by square texels at one density for every face
//!    ([`DensityMode::Ideal`], the article's reference point). Either way a
//!    face whose mapping is broken (more than [`LoadOptions::max_density`]
//!    texels per unit along an axis) has that axis clamped, and a face whose
//!    rectangle would still exceed [`MAX_FACE_TEXELS`] is scaled down; both
//!    are counted as warnings.
//! 4. **Splitting.** A face whose rectangle exceeds 256 texels in either
//!    axis is clipped along the texel grid lines `u0 + 256k` and `v0 + 256k`
//!    (`u0, v0` its own rectangle's corner, so a face of 300 texels gives two
//!    pieces, not three). Clipping interpolates every vertex attribute
//!    linearly, which is exact because they are affine on the plane.
//!
//! [`LoadOptions::max_density`]: crate::LoadOptions::max_density

use std::collections::HashMap;

use glam::{DVec2, DVec3, Vec3};

use crate::bsp::{Bsp, BspSurface, LIGHTMAP_SIZE, SurfaceType};
use crate::illumination::{self, LightLookup, PieceLight};
use crate::patch::tessellate_surface;
use crate::scene::{MAX_PIECE_SIZE, Piece, Plane, TexelMap, TexelRect, TextureId};
use crate::warnings::{Warning, Warnings};

/// The largest texel area one face may cover at mip 0 before it is scaled
/// down (a warning): 2^26 texels, that is 1024 full pieces.
pub const MAX_FACE_TEXELS: f64 = (1u64 << 26) as f64;

/// The largest world coordinate, texture coordinate (in texels) or
/// light-map coordinate accepted; Quake 3 worlds lie within ±65536 units.
/// Larger (or non-finite) values come only from broken files.
pub const MAX_COORD: f64 = (1u64 << 24) as f64;

/// How faces get their texel density.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum DensityMode {
    /// Keep the map's own texture mapping (default).
    #[default]
    Native,
    /// Re-map every face with square texels at this many texels per world
    /// unit, keeping the direction of the texture's `u` axis and the texel
    /// at the face's centre.
    Ideal(f32),
}

/// A vertex on its way through the preparation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PVert {
    /// World position.
    pub pos: DVec3,
    /// Texel coordinates at mip 0.
    pub uv: DVec2,
    /// Light-map coordinates in light-map texels (0..128).
    pub lm: DVec2,
    /// Vertex colour, 0..=255 per channel (the light of vertex-lit surfaces).
    pub rgb: DVec3,
}

impl PVert {
    fn lerp(&self, o: &PVert, t: f64) -> PVert {
        PVert {
            pos: self.pos.lerp(o.pos, t),
            uv: self.uv.lerp(o.uv, t),
            lm: self.lm.lerp(o.lm, t),
            rgb: self.rgb.lerp(o.rgb, t),
        }
    }
}

/// An affine map on a plane: `value = g · p + offset`, for two channels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Affine {
    pub gu: DVec3,
    pub ou: f64,
    pub gv: DVec3,
    pub ov: f64,
}

impl Affine {
    pub fn apply(&self, p: DVec3) -> DVec2 {
        DVec2::new(self.gu.dot(p) + self.ou, self.gv.dot(p) + self.ov)
    }

    /// Fits the map taking `p[i]` to `t[i]` for a non-degenerate triangle;
    /// the gradients lie in the triangle's plane.
    pub fn fit(p: [DVec3; 3], t: [DVec2; 3]) -> Option<Affine> {
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let (a, b, c) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = a * c - b * b;
        if det.abs() <= 1e-12 * a.max(c).max(1e-30).powi(2) || !det.is_finite() {
            return None;
        }
        let solve = |d1: f64, d2: f64| {
            let x = (d1 * c - d2 * b) / det;
            let y = (a * d2 - b * d1) / det;
            e1 * x + e2 * y
        };
        let (d1, d2) = (t[1] - t[0], t[2] - t[0]);
        let gu = solve(d1.x, d2.x);
        let gv = solve(d1.y, d2.y);
        let m = Affine {
            gu,
            ou: t[0].x - gu.dot(p[0]),
            gv,
            ov: t[0].y - gv.dot(p[0]),
        };
        (m.gu.is_finite() && m.gv.is_finite() && m.ou.is_finite() && m.ov.is_finite()).then_some(m)
    }

    pub fn to_texel_map(self) -> TexelMap {
        TexelMap {
            u_axis: self.gu.as_vec3(),
            u_offset: self.ou as f32,
            v_axis: self.gv.as_vec3(),
            v_offset: self.ov as f32,
        }
    }
}

/// A convex polygon of one surface with its mappings.
#[derive(Clone, Debug)]
pub(crate) struct Face {
    pub verts: Vec<PVert>,
    pub normal: DVec3,
    pub dist: f64,
    pub map: Affine,
}

/// World-space polygon area (square units) through the preparation: what
/// came in as triangles, and where any of it went.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct AreaLoss {
    /// Area of the kept surfaces' triangles as the file (or the patch
    /// tessellation) gives them.
    pub input: f64,
    /// Of that, in triangles with a vertex out of range (dropped).
    pub bad: f64,
    /// In degenerate triangles (a repeated vertex, or under 5·10⁻⁷ square
    /// units; dropped).
    pub degenerate: f64,
    /// In triangles whose mapping could not be fitted (dropped).
    pub unmapped: f64,
    /// In faces dropped by the density control.
    pub dropped_faces: f64,
    /// Area of the pieces, as stored (`f32` vertices).
    pub output: f64,
    /// Area of the convex faces the triangles were merged into.
    pub faces: f64,
}

impl AreaLoss {
    /// Adds another account.
    pub fn merge(&mut self, o: &AreaLoss) {
        self.input += o.input;
        self.bad += o.bad;
        self.degenerate += o.degenerate;
        self.unmapped += o.unmapped;
        self.dropped_faces += o.dropped_faces;
        self.output += o.output;
        self.faces += o.faces;
    }

    /// The area lost, `input - output` (float rounding aside, 0 when
    /// nothing is lost).
    pub fn lost(&self) -> f64 {
        self.input - self.output
    }

    /// The area lost in what was dropped, by the causes counted: out of
    /// range, degenerate, unmapped, in dropped faces (never negative).
    pub fn accounted(&self) -> f64 {
        self.bad + self.degenerate + self.unmapped + self.dropped_faces
    }

    /// How [`lost`](Self::lost) differs from [`accounted`](Self::accounted),
    /// in words for a report (empty when by less than 0.0005): the pieces'
    /// vertices are stored as `f32`, which moves their area a little either
    /// way, up to a millionth of the total; a larger difference is said to
    /// be unaccounted for.
    pub fn remainder_clause(&self) -> String {
        let rest = self.lost() - self.accounted();
        if rest.abs() < 0.0005 {
            return String::new();
        }
        let rounding = rest.abs() <= 1e-6 * self.input.abs();
        match (rounding, rest > 0.0) {
            (true, true) => {
                format!(
                    "; the pieces hold {rest:.3} less besides, from their f32 vertices' rounding"
                )
            }
            (true, false) => format!(
                "; the pieces hold {:.3} more, from their f32 vertices' rounding",
                -rest
            ),
            (false, true) => format!("; {rest:.3} more lost, unaccounted for"),
            (false, false) => format!("; the pieces hold {:.3} more, unaccounted for", -rest),
        }
    }
}

const PLANE_EPS: f64 = 0.05;
const MAP_EPS: f64 = 0.05;

fn tri_normal(p: [DVec3; 3]) -> DVec3 {
    (p[1] - p[0]).cross(p[2] - p[0])
}

/// What [`build_faces`] gives: the convex faces, and what it counted on
/// the way (each count is said as a warning by the caller).
pub(crate) struct BuiltFaces {
    /// The convex polygons, each with its plane and texture mapping.
    pub faces: Vec<Face>,
    /// Slivers that fit no neighbour and stay faces of their own.
    pub slivers_alone: u64,
    /// Triangles dropped because a vertex's position is out of
    /// [`MAX_COORD`] (or not finite).
    pub bad_triangles: u64,
    /// Vertices whose texture or light-map coordinates were out of
    /// [`MAX_COORD`] (or not finite), given new ones.
    pub remapped_vertices: u64,
}

/// Merges triangles into convex polygons that share a plane and affine
/// mappings (see the module doc). `front` gives, per vertex, a direction the
/// front of the surface faces (vertex normals); triangles are wound
/// counter-clockwise about it. A triangle standing across its vertex
/// normals (more than 60° off) is wound instead as the surface's other
/// triangles are wound about theirs, and is never merged (see
/// [`orient_across`]).
///
/// Slivers (a triangle whose height is under 1/1000 of its longest edge:
/// tessellated patches with collapsed control rows and T-junction fixes
/// make them) have an ill-conditioned normal and texture mapping of their
/// own (millions of texels per unit), but they are part of the surface: a
/// sliver is merged into a neighbour whose plane and mapping its vertices
/// fit (the neighbour's mapping is then used), and only a sliver with no
/// such neighbour stays a face of its own, its mapping clamped by the
/// density control ([`BuiltFaces::slivers_alone`] counts those).
///
/// A vertex whose texture or light-map coordinates are out of
/// [`MAX_COORD`] (or not finite) keeps its place ([`fix_coords`];
/// [`BuiltFaces::remapped_vertices`] counts such vertices). Only triangles
/// with a position out of range (or not finite) are dropped, counted in
/// [`BuiltFaces::bad_triangles`].
///
/// The stages: coordinates fixed, vertices welded, triangles measured and
/// oriented ([`triangles`], [`orient_across`]), merged greedily over
/// shared edges ([`merge_by_edges`]), then by convex hulls
/// ([`merge_by_hulls`]), and each polygon's mapping fitted
/// ([`into_faces`]).
pub(crate) fn build_faces(
    verts: &[PVert],
    front: &[DVec3],
    tris: &[[u32; 3]],
    lost: &mut AreaLoss,
) -> BuiltFaces {
    let fixed = fix_coords(verts, front);
    let (verts, remapped_vertices) = match &fixed {
        Some((fixed, remapped)) => (fixed.as_slice(), *remapped),
        None => (verts, 0),
    };
    let remap = weld(verts);
    let (mut polys, bad_triangles) = triangles(verts, front, tris, &remap, lost);
    merge_by_edges(&mut polys, verts);
    let hulls = merge_by_hulls(&mut polys, verts);
    let slivers_alone = polys.iter().filter(|p| p.alive && p.sliver).count() as u64;
    let faces = into_faces(polys, hulls, verts);
    lost.faces += faces.iter().map(|f| polygon_area(&f.verts)).sum::<f64>();
    BuiltFaces {
        faces,
        slivers_alone,
        bad_triangles,
        remapped_vertices,
    }
}

/// Whether a position is finite and within [`MAX_COORD`].
fn pos_ok(v: &PVert) -> bool {
    v.pos.is_finite() && v.pos.abs().max_element() <= MAX_COORD
}

/// Whether texture or light-map coordinates are finite and within
/// [`MAX_COORD`].
fn coord_ok(c: DVec2) -> bool {
    c.is_finite() && c.abs().max_element() <= MAX_COORD
}

/// The first stage of [`build_faces`]: takes the vertices and their front
/// directions; gives `None` where every vertex with its position in range
/// has its coordinates in range too, else the vertices with those
/// coordinates replaced and how many vertices that was. Texel
/// coordinates become the position projected on the two world axes
/// across its normal's largest component (one texel per unit), light-map
/// coordinates are clamped to the light map, a colour that is not finite
/// becomes black.
fn fix_coords(verts: &[PVert], front: &[DVec3]) -> Option<(Vec<PVert>, u64)> {
    let in_range =
        |v: &PVert| !pos_ok(v) || (coord_ok(v.uv) && coord_ok(v.lm) && v.rgb.is_finite());
    if verts.iter().all(in_range) {
        return None;
    }
    let mut remapped = 0u64;
    let fixed = verts
        .iter()
        .zip(front)
        .map(|(v, n)| {
            let mut v = *v;
            if in_range(&v) {
                return v;
            }
            remapped += 1;
            if !coord_ok(v.uv) {
                let a = n.abs();
                v.uv = if a.z >= a.x && a.z >= a.y {
                    DVec2::new(v.pos.x, v.pos.y)
                } else if a.y >= a.x {
                    DVec2::new(v.pos.x, v.pos.z)
                } else {
                    DVec2::new(v.pos.y, v.pos.z)
                };
            }
            if !coord_ok(v.lm) {
                v.lm = if v.lm.is_finite() {
                    v.lm.clamp(DVec2::ZERO, DVec2::splat(crate::bsp::LIGHTMAP_SIZE as f64))
                } else {
                    DVec2::ZERO
                };
            }
            if !v.rgb.is_finite() {
                v.rgb = DVec3::ZERO;
            }
            v
        })
        .collect();
    Some((fixed, remapped))
}

/// Welds identical vertices so that adjacency is found through indexes:
/// per vertex, the index of the first one with its position and
/// coordinates.
fn weld(verts: &[PVert]) -> Vec<u32> {
    let mut weld: HashMap<[u64; 7], u32> = HashMap::new();
    let mut remap = Vec::with_capacity(verts.len());
    for v in verts {
        let key = [
            v.pos.x.to_bits(),
            v.pos.y.to_bits(),
            v.pos.z.to_bits(),
            v.uv.x.to_bits(),
            v.uv.y.to_bits(),
            v.lm.x.to_bits(),
            v.lm.y.to_bits(),
        ];
        let next = remap.len() as u32;
        remap.push(*weld.entry(key).or_insert(next));
    }
    remap
}

/// A polygon being merged: welded vertex indexes, counter-clockwise about
/// its normal, and its mappings.
struct Poly {
    idx: Vec<u32>,
    normal: DVec3,
    dist: f64,
    map: Affine,
    lm: Affine,
    alive: bool,
    sliver: bool,
    /// A triangle whose normal is more than 60° off its vertex normals.
    across: bool,
}

/// Whether a vertex lies in a polygon's plane and fits its mappings.
fn fits(p: &Poly, v: &PVert) -> bool {
    (p.normal.dot(v.pos) - p.dist).abs() < PLANE_EPS
        && (p.map.apply(v.pos) - v.uv).abs().max_element() < MAP_EPS
        && (p.lm.apply(v.pos) - v.lm).abs().max_element() < MAP_EPS
}

/// Whether the polygon `idx` (of `verts`) is convex about `n`.
fn convex(verts: &[PVert], idx: &[u32], n: DVec3) -> bool {
    let m = idx.len();
    (0..m).all(|k| {
        let a = verts[idx[k] as usize].pos;
        let b = verts[idx[(k + 1) % m] as usize].pos;
        let c = verts[idx[(k + 2) % m] as usize].pos;
        let (e1, e2) = (b - a, c - b);
        e1.cross(e2).dot(n) >= -1e-6 * e1.length() * e2.length()
    })
}

/// The triangles stage of [`build_faces`]: takes the (fixed) vertices,
/// their front directions, the triangles and the welding; gives a polygon
/// per triangle kept, oriented ([`orient_across`] included), and how many
/// were dropped for a vertex out of range. Adds the triangles' area to
/// `lost`, and the area of those dropped to its causes.
fn triangles(
    verts: &[PVert],
    front: &[DVec3],
    tris: &[[u32; 3]],
    remap: &[u32],
    lost: &mut AreaLoss,
) -> (Vec<Poly>, u64) {
    let mut polys: Vec<Poly> = Vec::with_capacity(tris.len());
    let mut bad = 0u64;
    // `max_element` passes over NaN, so finiteness is checked on its own.
    let sane = |v: &PVert| {
        v.pos.is_finite()
            && v.uv.is_finite()
            && v.lm.is_finite()
            && v.rgb.is_finite()
            && v.pos.abs().max_element() <= MAX_COORD
            && v.uv.abs().max_element() <= MAX_COORD
            && v.lm.abs().max_element() <= MAX_COORD
    };
    // How the surface winds its triangles seen from the front, told by its
    // well-shaped ones: Quake 3's files wind clockwise.
    let (mut clockwise, mut counter_clockwise) = (0u64, 0u64);
    for t in tris {
        let mut t = [
            remap[t[0] as usize],
            remap[t[1] as usize],
            remap[t[2] as usize],
        ];
        if !t.iter().all(|&i| sane(&verts[i as usize])) {
            bad += 1;
            let p = t.map(|i| verts[i as usize].pos);
            let a = tri_normal(p).length() * 0.5;
            if a.is_finite() {
                lost.input += a;
                lost.bad += a;
            }
            continue;
        }
        let p = t.map(|i| verts[i as usize].pos);
        let mut n = tri_normal(p);
        let len = n.length();
        lost.input += len * 0.5;
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            lost.degenerate += len * 0.5;
            continue;
        }
        if len.is_nan() || len <= 1e-6 {
            lost.degenerate += len * 0.5;
            continue;
        }
        let longest = (p[1] - p[0])
            .length_squared()
            .max((p[2] - p[1]).length_squared())
            .max((p[0] - p[2]).length_squared());
        let sliver = len < 1e-3 * longest;
        // A triangle standing across its vertex normals is oriented below,
        // by the surface's winding; the triangles that lie in their
        // surface tell that winding.
        let hint: DVec3 = t.iter().map(|&i| front[i as usize]).sum();
        let across = n.dot(hint).abs() < 0.5 * len * hint.length();
        let flip = !across && n.dot(hint) < 0.0;
        if flip {
            t.swap(1, 2);
            n = -n;
        }
        if !sliver && !across {
            *if flip {
                &mut clockwise
            } else {
                &mut counter_clockwise
            } += 1;
        }
        let p = t.map(|i| verts[i as usize].pos);
        let n = n / len;
        let Some(map) = Affine::fit(p, t.map(|i| verts[i as usize].uv)) else {
            lost.unmapped += len * 0.5;
            continue;
        };
        let Some(lm) = Affine::fit(p, t.map(|i| verts[i as usize].lm)) else {
            lost.unmapped += len * 0.5;
            continue;
        };
        polys.push(Poly {
            idx: t.to_vec(),
            normal: n,
            dist: n.dot(p[0]),
            map,
            lm,
            alive: true,
            sliver,
            across,
        });
    }
    orient_across(&mut polys, clockwise >= counter_clockwise);
    (polys, bad)
}

/// Orients the triangles standing across their vertex normals: turned
/// over where the surface's other triangles are wound `clockwise` (seen
/// from their front, as told by the most of them).
///
/// A triangle lying in its surface is oriented by the vertex normals.
/// One standing across them (q3map2's T-junction fixes add such
/// triangles on a face's edge, up to a neighbour's vertex a fraction of
/// a unit off the plane) cannot be told its front by them: its winding
/// can, and that is what the engine culls by. Oriented by the normals,
/// such a triangle came out facing away from the room or towards it at
/// random, and where it was away, the crack it closes showed (oa_minia:
/// a floor's edge up to 1/8 unit below the wall above it; czest2ctf: a
/// wall's bottom edge zigzagging 1/8 unit off its plane, whose
/// triangles there are 1/8 unit high, too tall to be slivers). A
/// surface of such triangles alone is taken as wound as Quake 3 winds,
/// clockwise.
fn orient_across(polys: &mut [Poly], clockwise: bool) {
    if clockwise {
        for p in polys.iter_mut().filter(|p| p.across) {
            p.idx.swap(1, 2);
            p.normal = -p.normal;
            p.dist = -p.dist;
        }
    }
}

/// The greedy merging stage of [`build_faces`]: each live polygon in
/// turn takes in the neighbours across its edges whose vertices fit its
/// plane and mappings, while the union stays convex. A sliver takes in
/// nothing (its own normal is noise: its vertices decide), and a triangle
/// standing across the surface is taken in by nothing.
fn merge_by_edges(polys: &mut [Poly], verts: &[PVert]) {
    let mut edges: HashMap<(u32, u32), usize> = HashMap::with_capacity(polys.len() * 3);
    for (pi, p) in polys.iter().enumerate() {
        for k in 0..3 {
            edges.insert((p.idx[k], p.idx[(k + 1) % 3]), pi);
        }
    }
    for pi in 0..polys.len() {
        if !polys[pi].alive {
            continue;
        }
        'restart: loop {
            let m = polys[pi].idx.len();
            for k in 0..m {
                let (a, b) = (polys[pi].idx[k], polys[pi].idx[(k + 1) % m]);
                let Some(&qi) = edges.get(&(b, a)) else {
                    continue;
                };
                if qi == pi || !polys[qi].alive {
                    continue;
                }
                let (p, q) = (&polys[pi], &polys[qi]);
                // A sliver's own normal is noise: its vertices decide. One
                // standing across the surface stays a face of its own: its
                // area is across the plane it would be merged into.
                if p.sliver
                    || q.across
                    || (!q.sliver && p.normal.dot(q.normal) < 0.9999)
                    || !q.idx.iter().all(|&i| fits(p, &verts[i as usize]))
                {
                    continue;
                }
                // p rotated to start at b and end at a; q from a round to b.
                let mut merged: Vec<u32> = Vec::with_capacity(p.idx.len() + q.idx.len() - 2);
                merged.extend((0..m).map(|j| p.idx[(k + 1 + j) % m]));
                let qm = q.idx.len();
                let qa = q.idx.iter().position(|&i| i == a).expect("edge of q");
                merged.extend((1..qm - 1).map(|j| q.idx[(qa + j) % qm]));
                let mut sorted = merged.clone();
                sorted.sort_unstable();
                sorted.dedup();
                if sorted.len() != merged.len() || !convex(verts, &merged, p.normal) {
                    continue;
                }
                for j in 0..qm {
                    edges.remove(&(q.idx[j], q.idx[(j + 1) % qm]));
                }
                edges.remove(&(a, b));
                for j in 0..merged.len() {
                    let e = (merged[j], merged[(j + 1) % merged.len()]);
                    if e != (b, a) {
                        edges.insert(e, pi);
                    }
                }
                polys[qi].alive = false;
                polys[pi].idx = merged;
                continue 'restart;
            }
            break;
        }
    }
}

/// The hull stage of [`build_faces`]: polygons of one plane and mapping
/// whose union is convex (a flat patch, a face cut by T-junctions) become
/// that convex hull; greedy merging cannot join them when they share a
/// chain of edges. Gives the hulls as faces (with the mapping of the
/// polygon they were grouped by) and marks the polygons taken in dead.
fn merge_by_hulls(polys: &mut [Poly], verts: &[PVert]) -> Vec<Face> {
    let mut buckets: HashMap<(i64, i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in polys
        .iter()
        .enumerate()
        .filter(|(_, p)| p.alive && !p.sliver)
    {
        let q = |x: f64, s: f64| (x * s).round() as i64;
        let key = (
            q(p.normal.x, 1e3),
            q(p.normal.y, 1e3),
            q(p.normal.z, 1e3),
            q(p.dist, 10.0),
        );
        buckets.entry(key).or_default().push(i);
    }
    let mut bucket_list: Vec<Vec<usize>> = buckets.into_values().filter(|b| b.len() > 1).collect();
    bucket_list.sort_unstable();
    let mut hulls: Vec<Face> = Vec::new();
    for bucket in bucket_list {
        let mut left: Vec<usize> = bucket;
        while let Some(&first) = left.first() {
            let group: Vec<usize> = left
                .iter()
                .copied()
                .filter(|&j| {
                    polys[j]
                        .idx
                        .iter()
                        .all(|&i| fits(&polys[first], &verts[i as usize]))
                })
                .collect();
            left.retain(|j| !group.contains(j));
            if group.len() < 2 {
                continue;
            }
            let p = &polys[first];
            let area: f64 = group
                .iter()
                .map(|&j| {
                    let pv: Vec<PVert> = polys[j].idx.iter().map(|&i| verts[i as usize]).collect();
                    polygon_area(&pv)
                })
                .sum();
            let points: Vec<PVert> = group
                .iter()
                .flat_map(|&j| polys[j].idx.iter().map(|&i| verts[i as usize]))
                .collect();
            let hull = convex_hull(&points, p.normal);
            if hull.len() >= 3 && (polygon_area(&hull) - area).abs() <= 1e-6 * area.max(1.0) {
                hulls.push(Face {
                    verts: hull,
                    normal: p.normal,
                    dist: p.dist,
                    map: p.map,
                });
                for &j in &group {
                    polys[j].alive = false;
                }
            }
        }
    }
    hulls
}

/// The last stage of [`build_faces`]: the live polygons, then the hulls,
/// as faces, each with its texture mapping fitted anew from its largest
/// fan triangle ([`fit_polygon`]; the mapping it had where that fails).
fn into_faces(polys: Vec<Poly>, hulls: Vec<Face>, verts: &[PVert]) -> Vec<Face> {
    polys
        .into_iter()
        .filter(|p| p.alive)
        .map(|p| Face {
            verts: p.idx.iter().map(|&i| verts[i as usize]).collect(),
            normal: p.normal,
            dist: p.dist,
            map: p.map,
        })
        .chain(hulls)
        .map(|mut face| {
            face.map = fit_polygon(&face.verts, |v| v.uv).unwrap_or(face.map);
            face
        })
        .collect()
}

/// The convex hull of points on a plane, counter-clockwise about `normal`,
/// without collinear points (Andrew's monotone chain in plane coordinates).
fn convex_hull(points: &[PVert], normal: DVec3) -> Vec<PVert> {
    let e1 = normal.any_orthonormal_vector();
    let e2 = normal.cross(e1);
    let mut pts: Vec<(DVec2, PVert)> = points
        .iter()
        .map(|v| (DVec2::new(v.pos.dot(e1), v.pos.dot(e2)), *v))
        .collect();
    pts.sort_by(|a, b| a.0.x.total_cmp(&b.0.x).then(a.0.y.total_cmp(&b.0.y)));
    pts.dedup_by(|a, b| (a.0 - b.0).length_squared() < 1e-12);
    if pts.len() < 3 {
        return Vec::new();
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<(DVec2, PVert)> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(DVec2, PVert)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2].0, hull[hull.len() - 1].0, p.0) <= 1e-9
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    // The points the hull passed over on its edges (within the planes'
    // tolerance, in the plane) go back in, in order along each edge: a
    // vertex there is a neighbour's too (a face's edge shared with another
    // surface, its vertex a fraction of a unit off this plane), and an
    // edge drawn straight past it opens a crack the width of that fraction
    // between the two (fan: 0.03 units, a pixel at 640×480).
    let mut out: Vec<(DVec2, PVert)> = Vec::with_capacity(hull.len());
    for k in 0..hull.len() {
        let (a, b) = (hull[k].0, hull[(k + 1) % hull.len()].0);
        let (d, len2) = (b - a, (b - a).length_squared());
        out.push(hull[k]);
        if len2 <= 0.0 {
            continue;
        }
        let len = len2.sqrt();
        let mut on: Vec<(f64, (DVec2, PVert))> = pts
            .iter()
            .filter_map(|p| {
                let t = (p.0 - a).dot(d) / len2;
                let off = d.perp_dot(p.0 - a).abs() / len;
                (t * len > 1e-6 && (1.0 - t) * len > 1e-6 && off <= PLANE_EPS).then_some((t, *p))
            })
            .collect();
        on.sort_by(|x, y| x.0.total_cmp(&y.0));
        out.extend(on.into_iter().map(|(_, p)| p));
    }
    // e1 × e2 = normal, so counter-clockwise in (e1, e2) is counter-clockwise about normal.
    out.into_iter().map(|(_, v)| v).collect()
}

/// Fits an affine map to a polygon's attribute from its largest fan
/// triangle.
pub(crate) fn fit_polygon(verts: &[PVert], attr: impl Fn(&PVert) -> DVec2) -> Option<Affine> {
    let best = (1..verts.len().saturating_sub(1)).max_by(|&i, &j| {
        let ai = tri_normal([verts[0].pos, verts[i].pos, verts[i + 1].pos]).length_squared();
        let aj = tri_normal([verts[0].pos, verts[j].pos, verts[j + 1].pos]).length_squared();
        ai.total_cmp(&aj)
    })?;
    let tri = [&verts[0], &verts[best], &verts[best + 1]];
    Affine::fit(tri.map(|v| v.pos), tri.map(&attr))
}

/// Density control of one face, in place: re-maps (ideal mode), clamps a
/// broken mapping, bounds the face's texel area. Vertex texel coordinates
/// are recomputed from the final map.
pub(crate) fn control_density(
    face: &mut Face,
    mode: DensityMode,
    max_density: f64,
    warnings: &mut Warnings,
    what: impl Fn() -> String,
) -> bool {
    let n = face.normal;
    let centre = face.verts.iter().map(|v| v.pos).sum::<DVec3>() / face.verts.len() as f64;
    let c_uv = face.map.apply(centre);
    let (mut gu, mut gv) = (face.map.gu, face.map.gv);
    if let DensityMode::Ideal(d) = mode {
        let d = f64::from(d);
        let mut e1 = gu - n * gu.dot(n);
        if e1.length_squared() < 1e-18 {
            e1 = n.any_orthonormal_vector();
        }
        let e1 = e1.normalize();
        let mut e2 = n.cross(e1);
        if gv.dot(e2) < 0.0 {
            e2 = -e2;
        }
        gu = e1 * d;
        gv = e2 * d;
    }
    let (lu, lv) = (gu.length(), gv.length());
    if lu > max_density || lv > max_density {
        warnings.add(Warning::BrokenMapping, || {
            format!(
                "{}: {lu:.1} x {lv:.1} texels per unit, clamped to {max_density}",
                what()
            )
        });
        if lu > max_density {
            gu *= max_density / lu;
        }
        if lv > max_density {
            gv *= max_density / lv;
        }
    }
    let extent = |g: DVec3| {
        let (lo, hi) = face
            .verts
            .iter()
            .map(|v| g.dot(v.pos))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            });
        hi - lo + 1.0
    };
    let area = extent(gu) * extent(gv);
    if area > MAX_FACE_TEXELS {
        let s = (MAX_FACE_TEXELS / area).sqrt();
        warnings.add(Warning::FaceTooLarge, || {
            format!("{}: {area:.0} texels at mip 0, scaled by {s:.4}", what())
        });
        gu *= s;
        gv *= s;
    }
    face.map = Affine {
        gu,
        ou: c_uv.x - gu.dot(centre),
        gv,
        ov: c_uv.y - gv.dot(centre),
    };
    for v in &mut face.verts {
        v.uv = face.map.apply(v.pos);
    }
    let ok = face
        .verts
        .iter()
        .all(|v| v.uv.abs().max_element() <= MAX_COORD);
    if !ok {
        warnings.add(Warning::BadGeometry, || {
            format!("{}: texel coordinates out of range, face dropped", what())
        });
    }
    ok
}

/// The integer texel rectangle around a set of vertices.
pub(crate) fn rect_of(verts: &[PVert]) -> (i64, i64, i64, i64) {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for v in verts {
        lo = lo.min(v.uv);
        hi = hi.max(v.uv);
    }
    let (u0, v0) = (lo.x.floor() as i64, lo.y.floor() as i64);
    let (u1, v1) = (
        (hi.x.ceil() as i64).max(u0 + 1),
        (hi.y.ceil() as i64).max(v0 + 1),
    );
    (u0, v0, u1, v1)
}

/// Keeps the part of a convex polygon where `f(v) >= 0` (Sutherland–Hodgman
/// against one line). A vertex on the line is kept once: a crossing is
/// only made where the two ends lie strictly on opposite sides, so the
/// result has no repeated vertex.
fn clip(poly: &[PVert], f: impl Fn(&PVert) -> f64) -> Vec<PVert> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for k in 0..poly.len() {
        let (a, b) = (&poly[k], &poly[(k + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(*a);
        }
        if (fa > 0.0 && fb < 0.0) || (fa < 0.0 && fb > 0.0) {
            out.push(a.lerp(b, fa / (fa - fb)));
        }
    }
    out
}

/// One piece of a face after splitting.
pub(crate) struct PieceGeom {
    pub verts: Vec<PVert>,
    pub rect: TexelRect,
}

/// Splits a face along the texel grid into pieces of at most 256 × 256.
pub(crate) fn split_face(face: &Face) -> Vec<PieceGeom> {
    let (u0, v0, u1, v1) = rect_of(&face.verts);
    let s = i64::from(MAX_PIECE_SIZE);
    let mut out = Vec::new();
    let mut cu = u0;
    while cu < u1 {
        let strip = if u1 - u0 <= s {
            face.verts.clone()
        } else {
            let a = clip(&face.verts, |v| v.uv.x - cu as f64);
            clip(&a, |v| (cu + s) as f64 - v.uv.x)
        };
        let mut cv = v0;
        while cv < v1 && strip.len() >= 3 {
            let cell = if v1 - v0 <= s {
                strip.clone()
            } else {
                let a = clip(&strip, |v| v.uv.y - cv as f64);
                clip(&a, |v| (cv + s) as f64 - v.uv.y)
            };
            if cell.len() >= 3 && polygon_area(&cell) > 1e-9 {
                let (a0, b0, a1, b1) = rect_of(&cell);
                // Clamp to the grid cell: float noise must not make 257.
                let (a0, b0) = (a0.max(cu), b0.max(cv));
                let (a1, b1) = (a1.min(cu + s).max(a0 + 1), b1.min(cv + s).max(b0 + 1));
                out.push(PieceGeom {
                    verts: cell,
                    rect: TexelRect {
                        u0: a0 as i32,
                        v0: b0 as i32,
                        width: (a1 - a0) as u32,
                        height: (b1 - b0) as u32,
                    },
                });
            }
            cv += s;
        }
        cu += s;
    }
    out
}

/// The area of a polygon: the length of its vector area (for a planar
/// polygon, its area; for a face that the map compiler left a hair off
/// planar, its area projected on its best plane).
pub(crate) fn polygon_area(p: &[PVert]) -> f64 {
    let mut n = DVec3::ZERO;
    for k in 1..p.len().saturating_sub(1) {
        n += tri_normal([p[0].pos, p[k].pos, p[k + 1].pos]);
    }
    n.length() * 0.5
}

/// Drops repeated vertices (a vertex within 1/10000 of a unit of the one
/// before it), keeping at least 3.
///
/// Vertices that lie on the segment between their neighbours are kept:
/// they are where a neighbouring face's corner meets this face's edge (the
/// map compiler put them there to avoid T-junctions), and a shared edge
/// is drawn without a crack only when both faces have the same vertices on
/// it. (Dropping them also dropped both copies of a repeated vertex, and
/// with them a triangle of the face: a hole in the frame.)
pub(crate) fn drop_repeated(verts: Vec<PVert>) -> Vec<PVert> {
    const EPS2: f64 = 1e-8;
    let mut out: Vec<PVert> = Vec::with_capacity(verts.len());
    for v in &verts {
        if out
            .last()
            .is_none_or(|l| (l.pos - v.pos).length_squared() > EPS2)
        {
            out.push(*v);
        }
    }
    while out.len() > 1 && (out[0].pos - out[out.len() - 1].pos).length_squared() <= EPS2 {
        out.pop();
    }
    if out.len() >= 3 { out } else { verts }
}

/// The plane of a face as the scene stores it.
pub(crate) fn plane_of(face: &Face) -> Plane {
    Plane {
        normal: face.normal.as_vec3(),
        dist: face.dist as f32,
    }
}

/// The area of a polygon given as `f32` positions (computed in `f64`, as
/// the preparation's own area sum does).
pub fn area_of(polygon: &[Vec3]) -> f64 {
    let mut n = DVec3::ZERO;
    for k in 1..polygon.len().saturating_sub(1) {
        let (a, b, c) = (
            polygon[0].as_dvec3(),
            polygon[k].as_dvec3(),
            polygon[k + 1].as_dvec3(),
        );
        n += (b - a).cross(c - a);
    }
    n.length() * 0.5
}

/// Converts positions for the scene.
pub(crate) fn positions(verts: &[PVert]) -> Vec<Vec3> {
    verts.iter().map(|v| v.pos.as_vec3()).collect()
}

// ---- One BSP surface through the steps above ----

/// What one surface prepares into: its pieces with how each is lit, and
/// what was counted on the way.
pub(crate) struct SurfaceOut {
    pub(crate) pieces: Vec<Piece>,
    pub(crate) lights: Vec<PieceLight>,
    pub(crate) faces: u64,
    pub(crate) faces_split: u64,
    pub(crate) texel_area_before: u64,
    pub(crate) densities: Vec<f32>,
    /// Per light-mapped face, texels at mip 0 per light-map texel.
    pub(crate) texels_per_luxel: Vec<f32>,
    pub(crate) area: AreaLoss,
    pub(crate) warnings: Warnings,
}

/// A surface's triangles: vertices (texel coordinates = texture
/// coordinates × `texture_size`, light-map texels = light-map coordinates ×
/// `lm_scale`, the size of its light map), per-vertex front directions,
/// indexes. Patches are tessellated.
pub(crate) fn surface_triangles(
    bsp: &Bsp,
    s: &BspSurface,
    texture_size: DVec2,
    lm_scale: DVec2,
) -> (Vec<PVert>, Vec<DVec3>, Vec<[u32; 3]>) {
    let to_pvert = |position: Vec3, st: glam::Vec2, lm: glam::Vec2, rgb: Vec3| PVert {
        pos: position.as_dvec3(),
        uv: st.as_dvec2() * texture_size,
        lm: lm.as_dvec2() * lm_scale,
        rgb: rgb.as_dvec3(),
    };
    match s.surface_type {
        SurfaceType::Patch => {
            let t = tessellate_surface(bsp, s);
            (
                t.vertices
                    .iter()
                    .map(|v| to_pvert(v.position, v.st, v.lightmap, v.color))
                    .collect(),
                t.vertices.iter().map(|v| v.normal.as_dvec3()).collect(),
                t.triangles,
            )
        }
        _ => {
            let vs = bsp.surface_vertices(s);
            let idx = bsp.surface_indexes(s);
            (
                vs.iter()
                    .map(|v| {
                        to_pvert(
                            v.position,
                            v.st,
                            v.lightmap,
                            Vec3::new(
                                f32::from(v.color[0]),
                                f32::from(v.color[1]),
                                f32::from(v.color[2]),
                            ),
                        )
                    })
                    .collect(),
                vs.iter().map(|v| v.normal.as_dvec3()).collect(),
                idx.chunks_exact(3)
                    .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
                    .collect(),
            )
        }
    }
}

/// How a surface is lit, as the preparation needs to know it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum SurfaceLight {
    /// From its light map: its key in the map's
    /// [`LightmapSet`](crate::lightmaps::LightmapSet) and its size in
    /// texels.
    Lightmap { key: u32, size: DVec2 },
    /// Its light map is missing: flat.
    Missing,
    /// From its vertex colours.
    Vertex,
}

/// What a surface is drawn with, as [`surface_pieces`] needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SurfaceLook {
    /// Its texture's id.
    pub(crate) texture: u32,
    /// The texture's size in texels at mip 0, times its `tcMod scale`.
    pub(crate) texture_size: DVec2,
    /// How it is lit.
    pub(crate) light: SurfaceLight,
    /// Whether its shader draws both sides.
    pub(crate) two_sided: bool,
}

/// One surface → its pieces: steps 1 to 4 of the module doc, then a light
/// lookup per piece (its face's ratio, see [`crate::illumination`]).
pub(crate) fn surface_pieces(
    bsp: &Bsp,
    si: usize,
    look: SurfaceLook,
    density: DensityMode,
    max_density: f64,
) -> SurfaceOut {
    let s = &bsp.surfaces[si];
    let lm_scale = match look.light {
        SurfaceLight::Lightmap { size, .. } => size,
        _ => DVec2::splat(LIGHTMAP_SIZE as f64),
    };
    let (verts, front, tris) = surface_triangles(bsp, s, look.texture_size, lm_scale);
    let mut out = SurfaceOut {
        pieces: Vec::new(),
        lights: Vec::new(),
        faces: 0,
        faces_split: 0,
        texel_area_before: 0,
        densities: Vec::new(),
        texels_per_luxel: Vec::new(),
        area: AreaLoss::default(),
        warnings: Warnings::default(),
    };
    let shader = &bsp.shaders[s.shader as usize].name;
    let built = build_faces(&verts, &front, &tris, &mut out.area);
    warn_about_faces(&mut out.warnings, &built, si, shader);
    for mut face in built.faces {
        if !control_density(&mut face, density, max_density, &mut out.warnings, || {
            format!("surface {si} ({shader})")
        }) {
            out.area.dropped_faces += polygon_area(&face.verts);
            continue;
        }
        face_pieces(&mut out, &face, si, look, lm_scale);
    }
    out
}

/// The warnings of surface `si`'s faces as [`build_faces`] made them:
/// coordinates given anew, slivers alone, triangles dropped.
fn warn_about_faces(warnings: &mut Warnings, built: &BuiltFaces, si: usize, shader: &str) {
    let remapped = built.remapped_vertices;
    if remapped > 0 {
        warnings.add(Warning::BadTexcoords, || {
            format!(
                "surface {si} ({shader}): {remapped} vertices with texture or light-map coordinates out of range; projected on their plane at 1 texel per unit"
            )
        });
    }
    for _ in 0..built.slivers_alone {
        warnings.add(Warning::SliverAlone, || {
            format!(
                "surface {si} ({shader}): a sliver triangle fits no neighbour; kept with its own mapping"
            )
        });
    }
    for _ in 0..built.bad_triangles {
        warnings.add(Warning::BadGeometry, || {
            format!("surface {si} ({shader}): a triangle out of range dropped")
        });
    }
}

/// One face of surface `si` (its density controlled) → its pieces and
/// their light look-ups in `out`, with the face's counts: steps 3 and 4 of
/// the module doc. `lm_scale` is the size of the surface's light map.
fn face_pieces(out: &mut SurfaceOut, face: &Face, si: usize, look: SurfaceLook, lm_scale: DVec2) {
    let (u0, v0, u1, v1) = rect_of(&face.verts);
    out.faces += 1;
    out.texel_area_before += ((u1 - u0) * (v1 - v0)) as u64;
    let d = face.map.gu.cross(face.map.gv).length().sqrt() as f32;
    out.densities.push(d);
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for v in &face.verts {
        lo = lo.min(v.lm);
        hi = hi.max(v.lm);
    }
    let (lo, hi) = (lo.floor().max(DVec2::ZERO), hi.ceil().min(lm_scale));
    // One light ratio for the whole face, so that its pieces' samples lie on
    // one grid (vertex-lit and flat light is linear: the coarsest).
    let ratio = if let SurfaceLight::Lightmap { .. } = look.light {
        let lookup = LightLookup::new(&face.verts, lo, hi);
        out.texels_per_luxel
            .extend(illumination::texels_per_luxel(&lookup));
        illumination::face_ratio(&lookup)
    } else {
        illumination::MAX_FACE_RATIO
    };
    let split = split_face(face);
    if split.len() > 1 {
        out.faces_split += 1;
    }
    let plane = plane_of(face);
    let texel_map = face.map.to_texel_map();
    for g in split {
        let verts = drop_repeated(g.verts);
        let lookup = LightLookup::new(&verts, lo, hi).with_ratio(ratio);
        out.lights.push(match look.light {
            SurfaceLight::Lightmap { key, .. } => PieceLight::Lightmap { key, lookup },
            SurfaceLight::Missing => PieceLight::Flat { lookup },
            SurfaceLight::Vertex => PieceLight::Vertex { lookup },
        });
        let polygon = positions(&verts);
        out.area.output += area_of(&polygon);
        out.pieces.push(Piece {
            texture: TextureId(look.texture),
            polygon,
            texel_map,
            rect: g.rect,
            density: d,
            plane,
            two_sided: look.two_sided,
            surface: si as u32,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pv(x: f64, y: f64, scale: f64) -> PVert {
        PVert {
            pos: DVec3::new(x, y, 0.0),
            uv: DVec2::new(x * scale, y * scale),
            lm: DVec2::new(x / 16.0, y / 16.0),
            rgb: DVec3::splat(128.0),
        }
    }

    #[test]
    fn quad_of_two_triangles_merges() {
        let v = [
            pv(0.0, 0.0, 1.0),
            pv(100.0, 0.0, 1.0),
            pv(100.0, 50.0, 1.0),
            pv(0.0, 50.0, 1.0),
        ];
        let front = [DVec3::Z; 4];
        let BuiltFaces { faces, .. } = build_faces(
            &v,
            &front,
            &[[0, 1, 2], [0, 2, 3]],
            &mut AreaLoss::default(),
        );
        assert_eq!(faces.len(), 1);
        assert_eq!(faces[0].verts.len(), 4);
        assert!((faces[0].normal - DVec3::Z).length() < 1e-9);
        assert!((faces[0].map.gu - DVec3::X).length() < 1e-9);
    }

    #[test]
    fn l_shape_stays_convex_pieces() {
        // An L of three squares: no convex union of all three.
        let mut v = Vec::new();
        for (x, y) in [
            (0.0, 0.0),
            (1.0, 0.0),
            (2.0, 0.0),
            (0.0, 1.0),
            (1.0, 1.0),
            (2.0, 1.0),
            (0.0, 2.0),
            (1.0, 2.0),
        ] {
            v.push(pv(x * 10.0, y * 10.0, 1.0));
        }
        let tris = [
            [0, 1, 4],
            [0, 4, 3],
            [1, 2, 5],
            [1, 5, 4],
            [3, 4, 7],
            [3, 7, 6],
        ];
        let BuiltFaces { faces, .. } =
            build_faces(&v, &[DVec3::Z; 8], &tris, &mut AreaLoss::default());
        assert!(faces.len() >= 2 && faces.len() <= 3);
        let total: f64 = faces.iter().map(|f| polygon_area(&f.verts)).sum();
        assert!((total - 300.0).abs() < 1e-6);
    }

    #[test]
    fn split_into_grid_cells() {
        let v = [
            pv(0.0, 0.0, 1.0),
            pv(600.0, 0.0, 1.0),
            pv(600.0, 300.0, 1.0),
            pv(0.0, 300.0, 1.0),
        ];
        let BuiltFaces { faces, .. } = build_faces(
            &v,
            &[DVec3::Z; 4],
            &[[0, 1, 2], [0, 2, 3]],
            &mut AreaLoss::default(),
        );
        let pieces = split_face(&faces[0]);
        assert_eq!(pieces.len(), 3 * 2);
        let area: u64 = pieces.iter().map(|p| p.rect.area()).sum();
        assert_eq!(area, 600 * 300);
        assert!(
            pieces
                .iter()
                .all(|p| p.rect.width <= 256 && p.rect.height <= 256)
        );
    }

    #[test]
    fn an_area_difference_of_rounding_is_said_as_such_never_as_a_negative_loss() {
        let a = |input: f64, dropped: f64, output: f64| AreaLoss {
            input,
            dropped_faces: dropped,
            output,
            ..AreaLoss::default()
        };
        // Exact: nothing more to say.
        assert_eq!(a(1e6, 2.0, 1e6 - 2.0).remainder_clause(), "");
        // The pieces' f32 vertices hold a hundredth more than came in.
        let more = a(1e6, 0.0, 1e6 + 0.01);
        assert_eq!(more.accounted(), 0.0);
        let clause = more.remainder_clause();
        assert!(
            clause.contains("0.010 more") && clause.contains("rounding"),
            "{clause}"
        );
        assert!(!clause.contains('-'), "{clause}");
        // Beyond a millionth of the area it is not rounding.
        assert!(
            a(1e3, 0.0, 1e3 - 0.5)
                .remainder_clause()
                .contains("unaccounted")
        );
    }

    #[test]
    fn broken_mapping_is_clamped() {
        let v = [
            pv(0.0, 0.0, 1000.0),
            pv(10.0, 0.0, 1000.0),
            pv(10.0, 10.0, 1000.0),
        ];
        let BuiltFaces { mut faces, .. } =
            build_faces(&v, &[DVec3::Z; 3], &[[0, 1, 2]], &mut AreaLoss::default());
        let mut w = Warnings::default();
        control_density(&mut faces[0], DensityMode::Native, 16.0, &mut w, || {
            "t".into()
        });
        assert_eq!(w.count(Warning::BrokenMapping), 1);
        assert!((faces[0].map.gu.length() - 16.0).abs() < 1e-9);
    }

    #[test]
    fn ideal_density_gives_square_texels() {
        let v = [pv(0.0, 0.0, 3.0), pv(10.0, 0.0, 3.0), pv(10.0, 10.0, 3.0)];
        let BuiltFaces { mut faces, .. } =
            build_faces(&v, &[DVec3::Z; 3], &[[0, 1, 2]], &mut AreaLoss::default());
        let mut w = Warnings::default();
        control_density(&mut faces[0], DensityMode::Ideal(2.0), 16.0, &mut w, || {
            "t".into()
        });
        let m = faces[0].map;
        assert!((m.gu.length() - 2.0).abs() < 1e-9 && (m.gv.length() - 2.0).abs() < 1e-9);
        assert!(m.gu.dot(m.gv).abs() < 1e-9);
        assert!(w.counts.is_empty());
    }
}
