//! The solid space of a map: where a camera may stand and move.
//!
//! A Quake 3 map keeps, beside the surfaces it draws, the convex *brushes*
//! it was built from: each is the intersection of the half-spaces behind
//! its sides' planes, and carries the content flags of its shader (solid,
//! player clip, lava, …). The BSP tree splits space into leafs, and a leaf
//! with no cluster (-1) is outside the map or inside structural solid.
//! [`Solid`] keeps both, copied out of the [`Bsp`], and answers three
//! questions exactly (no sampling):
//!
//! - [`Solid::point_clear`]: is a point inside the map and at least `margin`
//!   away from every blocking brush (each brush's planes pushed out by
//!   `margin`, a slightly larger solid than the brush grown by a sphere);
//! - [`Solid::segment_clear`]: the same for every point of a segment: the
//!   segment is clipped against each pushed-out brush (Liang–Barsky over the
//!   planes), and sent down the BSP tree, split at each plane it crosses,
//!   to check that every leaf it passes through has a cluster;
//! - [`Solid::column`]: the solid intervals of a vertical line, for finding
//!   floors and ceilings.
//!
//! It also keeps the map's jump pads ([`JumpPad`]: a `trigger_push` and
//! the target it throws a player at) and teleporters ([`Teleporter`]),
//! which join floors no walk joins.
//!
//! Brushes are found through grids of square cells over `xy`, each cell
//! listing the brushes whose bounds overlap it, so a query looks at the few
//! brushes near it, not the thousands of the map. The grids are levels of
//! 128-unit cells, 1024, 8192 and 65 536: a brush goes to the finest level
//! whose cells are at least an eighth as wide as it is, so it lists in at
//! most 9 × 9 cells and the lists take at most 81 entries a brush, however
//! large the brushes a file declares; a query looks at each level that
//! holds a brush. Brushes and the patches' slabs beyond
//! the world limit (±65536) are left out, so no grid is wider than the
//! world. The blocking contents are
//! [`BLOCKING`]: what is solid to the eye, what is solid to a player
//! (player clip keeps the camera in the space a player can reach), and the
//! liquids that kill. Curved patches collide in the game through their own
//! surfaces, not brushes, and are not in here.

use glam::{Vec2, Vec3};

use crate::bsp::{Bsp, SurfaceType};
use crate::entities::parse_entities;
use crate::patch::tessellate_surface;

/// Content flag: solid to everything (walls, floors).
pub const CONTENTS_SOLID: i32 = 0x1;
/// Content flag: lava.
pub const CONTENTS_LAVA: i32 = 0x8;
/// Content flag: slime.
pub const CONTENTS_SLIME: i32 = 0x10;
/// Content flag: water.
pub const CONTENTS_WATER: i32 = 0x20;
/// Content flag: solid to players only (invisible walls, smooth ramps over
/// stairs).
pub const CONTENTS_PLAYERCLIP: i32 = 0x10000;

/// The contents a camera keeps out of.
pub const BLOCKING: i32 = CONTENTS_SOLID | CONTENTS_PLAYERCLIP | CONTENTS_LAVA | CONTENTS_SLIME;

/// The contents a camera may stand on: solid and player clip (a floor of
/// lava is no floor).
pub const STANDABLE: i32 = CONTENTS_SOLID | CONTENTS_PLAYERCLIP;

/// The cell of the finest grid level, world units.
const CELL: f32 = 128.0;
/// Each grid level's cells are this many times wider than the level below.
const LEVEL_RATIO: f32 = 8.0;
/// The widest brush a level holds, in its cells.
const LEVEL_SPAN: f32 = 8.0;
/// Grid levels: the coarsest (65 536 units a cell) holds a brush as wide
/// as the world.
const LEVELS: usize = 4;
/// Coordinates beyond this are not geometry (Quake 3's world is ±65536).
const WORLD_LIMIT: f32 = 65536.0;

/// A jump pad: a `trigger_push` that throws a player at a target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpPad {
    /// The centre of the trigger's bounds (where the throw starts; a
    /// player's origin, 24 above the feet).
    pub origin: Vec3,
    /// The target: the top of the throw's arc.
    pub apex: Vec3,
}

impl JumpPad {
    /// Quake 3's gravity, units per second².
    pub const GRAVITY: f32 = 800.0;

    /// The player origin `t` seconds after the throw: a parabola through
    /// the apex, as the game aims it (the vertical speed that reaches the
    /// apex's height, the horizontal speed that gets there meanwhile).
    /// `None` if the apex is not above the pad.
    pub fn at(&self, t: f32) -> Option<Vec3> {
        let height = self.apex.z - self.origin.z;
        if height.is_nan() || height <= 0.0 {
            return None;
        }
        let rise = (height / (0.5 * Self::GRAVITY)).sqrt();
        let v = Vec3::new(
            (self.apex.x - self.origin.x) / rise,
            (self.apex.y - self.origin.y) / rise,
            Self::GRAVITY * rise,
        );
        Some(self.origin + v * t - Vec3::Z * (0.5 * Self::GRAVITY * t * t))
    }
}

/// A teleporter: a `trigger_teleport` and the place it sends a player to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Teleporter {
    /// The centre of the trigger's bounds.
    pub origin: Vec3,
    /// The destination (a player origin).
    pub destination: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Side {
    normal: Vec3,
    dist: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Brush {
    first: u32,
    count: u32,
    mins: Vec3,
    maxs: Vec3,
    contents: i32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    normal: Vec3,
    dist: f32,
    /// `>= 0` a node, `< 0` the leaf `-(child + 1)`.
    children: [i32; 2],
}

/// One solid interval of a vertical line (see [`Solid::column`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Lowest `z` inside.
    pub bottom: f32,
    /// Highest `z` inside.
    pub top: f32,
    /// Content flags of the brush.
    pub contents: i32,
}

/// The blocking brushes and the leaf clusters of a map (see the
/// [module doc](self)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Solid {
    sides: Vec<Side>,
    brushes: Vec<Brush>,
    nodes: Vec<Node>,
    leaf_clusters: Vec<i32>,
    /// The grid levels that hold a brush, finest first.
    levels: Vec<Grid>,
    jump_pads: Vec<JumpPad>,
    teleporters: Vec<Teleporter>,
}

impl Solid {
    /// The blocking brushes (every model's: doors and platforms are drawn
    /// where they were built, so they block there) and the BSP tree's leaf
    /// clusters. Brushes with no finite bounds are left out.
    pub fn from_bsp(bsp: &Bsp) -> Solid {
        let mut sides = Vec::new();
        let mut brushes = Vec::new();
        for b in &bsp.brushes {
            let contents = bsp
                .shaders
                .get(b.shader as usize)
                .map_or(0, |s| s.content_flags);
            if contents & BLOCKING == 0 || b.num_sides <= 0 {
                continue;
            }
            let first = sides.len();
            for s in &bsp.brush_sides[b.first_side as usize..(b.first_side + b.num_sides) as usize]
            {
                let p = bsp.planes[s.plane as usize];
                if p.normal.is_finite() && p.dist.is_finite() && p.normal.length_squared() > 0.5 {
                    sides.push(Side {
                        normal: p.normal,
                        dist: p.dist,
                    });
                }
            }
            match brush_bounds(&sides[first..]) {
                Some((mins, maxs)) => brushes.push(Brush {
                    first: first as u32,
                    count: (sides.len() - first) as u32,
                    mins,
                    maxs,
                    contents,
                }),
                None => sides.truncate(first),
            }
        }
        for (normal, dist, mins, maxs) in patch_slabs(bsp) {
            let first = sides.len();
            sides.extend(
                normal
                    .iter()
                    .zip(&dist)
                    .map(|(&normal, &dist)| Side { normal, dist }),
            );
            brushes.push(Brush {
                first: first as u32,
                count: (sides.len() - first) as u32,
                mins,
                maxs,
                contents: CONTENTS_SOLID,
            });
        }
        let nodes = bsp
            .nodes
            .iter()
            .map(|n| {
                let p = bsp.planes[n.plane as usize];
                Node {
                    normal: p.normal,
                    dist: p.dist,
                    children: n.children,
                }
            })
            .collect();
        let leaf_clusters = bsp.leafs.iter().map(|l| l.cluster).collect();
        let mut solid = Solid {
            sides,
            brushes,
            nodes,
            leaf_clusters,
            jump_pads: jump_pads(bsp),
            teleporters: teleporters(bsp),
            ..Solid::default()
        };
        solid.build_grid();
        solid
    }

    fn build_grid(&mut self) {
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); LEVELS];
        for (i, b) in self.brushes.iter().enumerate() {
            let extent = (b.maxs - b.mins).truncate().max_element();
            let mut level = 0;
            let mut cell = CELL;
            while level + 1 < LEVELS && extent > LEVEL_SPAN * cell {
                level += 1;
                cell *= LEVEL_RATIO;
            }
            members[level].push(i as u32);
        }
        let mut cell = CELL;
        self.levels.clear();
        for list in members {
            if !list.is_empty() {
                self.levels.push(Grid::new(&self.brushes, list, cell));
            }
            cell *= LEVEL_RATIO;
        }
    }

    /// Calls `f` with every brush whose cell overlaps the `xy` box (a brush
    /// may come more than once) until `f` returns true; whether it did.
    #[inline]
    fn for_brushes_near(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(&Brush) -> bool) -> bool {
        for grid in &self.levels {
            let (x0, y0) = grid.cell_of(lo);
            let (x1, y1) = grid.cell_of(hi);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * grid.dims[0] + x;
                    let list = &grid.brushes[grid.starts[c] as usize..grid.starts[c + 1] as usize];
                    for &b in list {
                        if f(&self.brushes[b as usize]) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// The map's jump pads.
    pub fn jump_pads(&self) -> &[JumpPad] {
        &self.jump_pads
    }

    /// The map's teleporters.
    pub fn teleporters(&self) -> &[Teleporter] {
        &self.teleporters
    }

    /// Number of blocking brushes.
    pub fn brush_count(&self) -> usize {
        self.brushes.len()
    }

    /// Whether there is nothing to collide with (the built-in scene, a map
    /// with no brushes).
    pub fn is_empty(&self) -> bool {
        self.brushes.is_empty()
    }

    /// Bounds of the blocking brushes (zero when there are none).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.brushes.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        self.brushes.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), b| (lo.min(b.mins), hi.max(b.maxs)),
        )
    }

    /// Whether `p` is in a leaf with a cluster (true when the map has no
    /// tree).
    pub fn in_map(&self, p: Vec3) -> bool {
        if self.nodes.is_empty() {
            return true;
        }
        let mut node = 0i32;
        for _ in 0..=self.nodes.len() {
            let n = &self.nodes[node as usize];
            let side = usize::from(n.normal.dot(p) - n.dist < 0.0);
            node = n.children[side];
            if node < 0 {
                return self.cluster_of_leaf(node) >= 0;
            }
        }
        false
    }

    fn cluster_of_leaf(&self, child: i32) -> i32 {
        let leaf = (-(child as i64 + 1)) as usize;
        self.leaf_clusters.get(leaf).copied().unwrap_or(-1)
    }

    /// Whether `p` is in the map and at least `margin` from every blocking
    /// brush.
    pub fn point_clear(&self, p: Vec3, margin: f32) -> bool {
        if !p.is_finite() || !self.in_map(p) {
            return false;
        }
        let m = Vec3::splat(margin);
        !self.for_brushes_near(
            p.truncate() - m.truncate(),
            p.truncate() + m.truncate(),
            |b| {
                p.cmpge(b.mins - m).all()
                    && p.cmple(b.maxs + m).all()
                    && self
                        .sides(b)
                        .iter()
                        .all(|s| s.normal.dot(p) - s.dist < margin)
            },
        )
    }

    /// Whether every point of the segment `a → b` is in the map and at least
    /// `margin` from every blocking brush.
    pub fn segment_clear(&self, a: Vec3, b: Vec3, margin: f32) -> bool {
        // Every brush kept blocks (`from_bsp`).
        self.segment_open(a, b, margin, BLOCKING)
    }

    /// Whether the eye sees along the segment `a → b`: every leaf it
    /// passes through has a cluster, and it enters no brush that is solid
    /// to the eye (`CONTENTS_SOLID`, the curved patches' slabs included;
    /// player clip and liquids hide nothing). What lies beyond solid is
    /// hidden from a camera at `a` whatever the depth buffer would say.
    pub fn segment_sees(&self, a: Vec3, b: Vec3) -> bool {
        self.segment_open(a, b, 0.0, CONTENTS_SOLID)
    }

    /// Whether every point of `a → b` is in the map and at least `margin`
    /// from every brush with a content flag of `contents`.
    fn segment_open(&self, a: Vec3, b: Vec3, margin: f32, contents: i32) -> bool {
        if !a.is_finite() || !b.is_finite() || !self.segment_in_map(a, b) {
            return false;
        }
        let m = Vec3::splat(margin);
        let (lo, hi) = (a.min(b) - m, a.max(b) + m);
        !self.for_brushes_near(lo.truncate(), hi.truncate(), |br| {
            br.contents & contents != 0
                && hi.cmpge(br.mins).all()
                && lo.cmple(br.maxs).all()
                && segment_hits(self.sides(br), a, b, margin)
        })
    }

    /// Whether every leaf the segment passes through has a cluster.
    fn segment_in_map(&self, a: Vec3, b: Vec3) -> bool {
        if self.nodes.is_empty() {
            return true;
        }
        let mut stack = vec![(0i32, a, b)];
        let mut budget = 1usize << 20;
        while let Some((node, p, q)) = stack.pop() {
            if node < 0 {
                if self.cluster_of_leaf(node) < 0 {
                    return false;
                }
                continue;
            }
            budget -= 1;
            if budget == 0 {
                return false;
            }
            let n = &self.nodes[node as usize];
            let dp = n.normal.dot(p) - n.dist;
            let dq = n.normal.dot(q) - n.dist;
            // The front side holds the plane itself (as `in_map`).
            match (dp >= 0.0, dq >= 0.0) {
                (true, true) => stack.push((n.children[0], p, q)),
                (false, false) => stack.push((n.children[1], p, q)),
                (p_front, _) => {
                    let t = dp / (dp - dq);
                    let mid = p.lerp(q, t);
                    let (front, back) = if p_front { (p, q) } else { (q, p) };
                    stack.push((n.children[0], front, mid));
                    stack.push((n.children[1], mid, back));
                }
            }
        }
        true
    }

    /// The blocking brushes cut by the vertical line through `(x, y)`, as
    /// intervals of `z`, sorted by their bottoms (they may overlap). A brush
    /// counts as closed here: a line along its side cuts it.
    pub fn column(&self, x: f32, y: f32) -> Vec<Span> {
        let mut out = Vec::new();
        let p = Vec2::new(x, y);
        self.for_brushes_near(p, p, |b| {
            if p.cmpge(b.mins.truncate()).all() && p.cmple(b.maxs.truncate()).all() {
                let (mut bottom, mut top) = (f32::NEG_INFINITY, f32::INFINITY);
                let mut inside = true;
                for s in self.sides(b) {
                    // n·(x, y, z) < d  ⇔  n.z · z < d − n.xy · (x, y).
                    let rest = s.dist - s.normal.truncate().dot(p);
                    if s.normal.z.abs() < 1e-6 {
                        // A line on the side itself is inside: two brushes
                        // that meet there must not leave a gap between them.
                        if rest < -1e-3 {
                            inside = false;
                            break;
                        }
                    } else if s.normal.z > 0.0 {
                        top = top.min(rest / s.normal.z);
                    } else {
                        bottom = bottom.max(rest / s.normal.z);
                    }
                }
                if inside && bottom < top && bottom.is_finite() && top.is_finite() {
                    out.push(Span {
                        bottom,
                        top,
                        contents: b.contents,
                    });
                }
            }
            false
        });
        out.sort_by(|a, b| a.bottom.total_cmp(&b.bottom).then(a.top.total_cmp(&b.top)));
        out.dedup();
        out
    }

    fn sides(&self, b: &Brush) -> &[Side] {
        &self.sides[b.first as usize..(b.first + b.count) as usize]
    }
}

/// One level of the brush grid: square cells of one size over the bounds
/// of the brushes it holds, each listing those whose `xy` bounds overlap it.
#[derive(Clone, Debug, Default, PartialEq)]
struct Grid {
    origin: Vec2,
    cell: f32,
    dims: [usize; 2],
    /// Per cell, where its list starts in `brushes`; one more than the cells.
    starts: Vec<u32>,
    brushes: Vec<u32>,
}

impl Grid {
    /// The grid of `cell`-unit cells over the brushes `members` of `all`,
    /// each at most [`LEVEL_SPAN`] cells wide (so in at most 9 × 9) and within
    /// the world limit (so the grid is at most as wide as the world).
    fn new(all: &[Brush], members: Vec<u32>, cell: f32) -> Grid {
        let (lo, hi) = members.iter().fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), &b| {
                let b = &all[b as usize];
                (lo.min(b.mins.truncate()), hi.max(b.maxs.truncate()))
            },
        );
        let mut grid = Grid {
            origin: lo,
            cell,
            dims: [
                (((hi.x - lo.x) / cell).ceil() as usize).max(1),
                (((hi.y - lo.y) / cell).ceil() as usize).max(1),
            ],
            ..Grid::default()
        };
        // Counted first, then filled: no list of its own per cell.
        let cells = grid.dims[0] * grid.dims[1];
        let mut counts = vec![0u32; cells + 1];
        let each = |grid: &Grid, b: &Brush, f: &mut dyn FnMut(usize)| {
            let (x0, y0) = grid.cell_of(b.mins.truncate());
            let (x1, y1) = grid.cell_of(b.maxs.truncate());
            for y in y0..=y1 {
                for x in x0..=x1 {
                    f(y * grid.dims[0] + x);
                }
            }
        };
        for &b in &members {
            each(&grid, &all[b as usize], &mut |c| counts[c + 1] += 1);
        }
        for c in 0..cells {
            counts[c + 1] += counts[c];
        }
        let mut next = counts.clone();
        let mut brushes = vec![0u32; counts[cells] as usize];
        for &b in &members {
            each(&grid, &all[b as usize], &mut |c| {
                brushes[next[c] as usize] = b;
                next[c] += 1;
            });
        }
        grid.starts = counts;
        grid.brushes = brushes;
        grid
    }

    fn cell_of(&self, p: Vec2) -> (usize, usize) {
        // Truncation is the floor here: below 0 is clamped to 0 either way.
        let c = (p - self.origin) / self.cell;
        (
            (c.x.max(0.0) as usize).min(self.dims[0] - 1),
            (c.y.max(0.0) as usize).min(self.dims[1] - 1),
        )
    }
}

/// Half the thickness of the slab that stands for a patch's triangle.
const PATCH_HALF_THICKNESS: f32 = 2.0;

/// The curved patches that block, as thin convex slabs, one per triangle of
/// a tessellation at half the drawn one's resolution: the triangle's plane
/// pushed both ways by [`PATCH_HALF_THICKNESS`] and its three edges' planes
/// (normals, distances, bounds).
#[allow(clippy::type_complexity)]
fn patch_slabs(bsp: &Bsp) -> Vec<([Vec3; 5], [f32; 5], Vec3, Vec3)> {
    let mut out = Vec::new();
    for s in &bsp.surfaces {
        let blocks = bsp
            .shaders
            .get(s.shader as usize)
            .is_some_and(|sh| sh.content_flags & BLOCKING != 0);
        if s.surface_type != SurfaceType::Patch || !blocks {
            continue;
        }
        let t = tessellate_surface(bsp, s);
        // Every other vertex each way (the drawn grid has an odd count).
        let (cols, rows) = (t.columns.div_ceil(2), t.rows.div_ceil(2));
        let at = |c: usize, r: usize| t.vertices[(2 * r) * t.columns + 2 * c].position;
        for r in 0..rows - 1 {
            for c in 0..cols - 1 {
                let (a, b, cc, d) = (at(c, r), at(c + 1, r), at(c + 1, r + 1), at(c, r + 1));
                for tri in [[a, b, cc], [a, cc, d]] {
                    // Beyond the world limit is not geometry (as for brushes).
                    out.extend(slab(tri).filter(|&(_, _, lo, hi)| {
                        lo.abs().max(hi.abs()).max_element() <= WORLD_LIMIT
                    }));
                }
            }
        }
    }
    out
}

/// The thin convex slab around a triangle, `None` if it is degenerate.
fn slab(t: [Vec3; 3]) -> Option<([Vec3; 5], [f32; 5], Vec3, Vec3)> {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    if !n.is_finite() || n.length() < 1e-3 {
        return None;
    }
    let n = n.normalize();
    let d = n.dot(t[0]);
    let h = PATCH_HALF_THICKNESS;
    let mut normals = [n, -n, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO];
    let mut dists = [d + h, -d + h, 0.0, 0.0, 0.0];
    for k in 0..3 {
        let (a, b, other) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        let mut e = (b - a).cross(n).normalize_or_zero();
        if e.dot(other - a) > 0.0 {
            e = -e;
        }
        if e == Vec3::ZERO {
            return None;
        }
        normals[2 + k] = e;
        dists[2 + k] = e.dot(a);
    }
    let lo = t[0].min(t[1]).min(t[2]) - Vec3::splat(h);
    let hi = t[0].max(t[1]).max(t[2]) + Vec3::splat(h);
    Some((normals, dists, lo, hi))
}

/// The `trigger_push` entities whose model and target exist.
fn jump_pads(bsp: &Bsp) -> Vec<JumpPad> {
    let entities = parse_entities(&bsp.entities);
    entities
        .iter()
        .filter(|e| e.classname().eq_ignore_ascii_case("trigger_push"))
        .filter_map(|e| {
            let model: usize = e.get("model")?.strip_prefix('*')?.parse().ok()?;
            let m = bsp.models.get(model)?;
            let target = e.get("target")?;
            let apex = entities
                .iter()
                .find(|t| t.get("targetname") == Some(target))?
                .origin()?;
            let origin = (m.mins + m.maxs) * 0.5;
            (origin.is_finite() && apex.is_finite()).then_some(JumpPad { origin, apex })
        })
        .collect()
}

/// The `trigger_teleport` entities whose model and target exist.
fn teleporters(bsp: &Bsp) -> Vec<Teleporter> {
    let entities = parse_entities(&bsp.entities);
    entities
        .iter()
        .filter(|e| e.classname().eq_ignore_ascii_case("trigger_teleport"))
        .filter_map(|e| {
            let model: usize = e.get("model")?.strip_prefix('*')?.parse().ok()?;
            let m = bsp.models.get(model)?;
            let target = e.get("target")?;
            let destination = entities
                .iter()
                .find(|t| t.get("targetname") == Some(target))?
                .origin()?;
            let origin = (m.mins + m.maxs) * 0.5;
            (origin.is_finite() && destination.is_finite()).then_some(Teleporter {
                origin,
                destination,
            })
        })
        .collect()
}

/// Whether the segment `a → b` enters the brush whose planes are pushed out
/// by `margin`: the segment's parameter range is narrowed plane by plane.
fn segment_hits(sides: &[Side], a: Vec3, b: Vec3, margin: f32) -> bool {
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for s in sides {
        let da = s.normal.dot(a) - s.dist - margin;
        let db = s.normal.dot(b) - s.dist - margin;
        match (da >= 0.0, db >= 0.0) {
            (true, true) => return false,
            (false, false) => {}
            (true, false) => t0 = t0.max(da / (da - db)),
            (false, true) => t1 = t1.min(da / (da - db)),
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Bounds of a convex brush: from its axial sides where it has all six (the
/// map compiler writes them first), else from the corners where three
/// planes meet inside all the others.
fn brush_bounds(sides: &[Side]) -> Option<(Vec3, Vec3)> {
    let mut lo = [None::<f32>; 3];
    let mut hi = [None::<f32>; 3];
    for s in sides {
        for axis in 0..3 {
            let n = s.normal[axis];
            let others = s.normal.length_squared() - n * n;
            if others < 1e-10 {
                if n > 0.0 {
                    hi[axis] = Some(hi[axis].map_or(s.dist, |h: f32| h.min(s.dist)));
                } else {
                    lo[axis] = Some(lo[axis].map_or(-s.dist, |l: f32| l.max(-s.dist)));
                }
            }
        }
    }
    let (mins, maxs) = if let ([Some(a), Some(b), Some(c)], [Some(d), Some(e), Some(f)]) = (lo, hi)
    {
        (Vec3::new(a, b, c), Vec3::new(d, e, f))
    } else {
        corner_bounds(sides)?
    };
    let ok = mins.is_finite()
        && maxs.is_finite()
        && mins.cmple(maxs).all()
        && mins.abs().max_element() <= WORLD_LIMIT
        && maxs.abs().max_element() <= WORLD_LIMIT;
    ok.then_some((mins, maxs))
}

fn corner_bounds(sides: &[Side]) -> Option<(Vec3, Vec3)> {
    if sides.len() > 64 {
        return None;
    }
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for i in 0..sides.len() {
        for j in i + 1..sides.len() {
            for k in j + 1..sides.len() {
                let (a, b, c) = (sides[i], sides[j], sides[k]);
                let det = a.normal.dot(b.normal.cross(c.normal));
                if det.abs() < 1e-6 {
                    continue;
                }
                let p = (b.normal.cross(c.normal) * a.dist
                    + c.normal.cross(a.normal) * b.dist
                    + a.normal.cross(b.normal) * c.dist)
                    / det;
                if sides.iter().all(|s| s.normal.dot(p) - s.dist <= 0.01) {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
    }
    lo.is_finite().then_some((lo, hi))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A solid of axis-aligned boxes, no tree.
    pub(crate) fn boxes(list: &[(Vec3, Vec3)]) -> Solid {
        let mut s = Solid::default();
        for &(lo, hi) in list {
            let first = s.sides.len() as u32;
            for axis in 0..3 {
                let mut n = Vec3::ZERO;
                n[axis] = 1.0;
                s.sides.push(Side {
                    normal: n,
                    dist: hi[axis],
                });
                s.sides.push(Side {
                    normal: -n,
                    dist: -lo[axis],
                });
            }
            s.brushes.push(Brush {
                first,
                count: 6,
                mins: lo,
                maxs: hi,
                contents: CONTENTS_SOLID,
            });
        }
        s.build_grid();
        s
    }

    #[test]
    fn points_segments_and_columns_against_a_box() {
        let s = boxes(&[(Vec3::new(0.0, 0.0, 0.0), Vec3::new(100.0, 100.0, 10.0))]);
        assert!(!s.point_clear(Vec3::new(50.0, 50.0, 5.0), 0.0));
        assert!(s.point_clear(Vec3::new(50.0, 50.0, 30.0), 12.0));
        assert!(!s.point_clear(Vec3::new(50.0, 50.0, 20.0), 12.0));
        // Over the box, through it, beside it.
        assert!(s.segment_clear(
            Vec3::new(-50.0, 50.0, 40.0),
            Vec3::new(150.0, 50.0, 40.0),
            12.0
        ));
        assert!(!s.segment_clear(
            Vec3::new(-50.0, 50.0, 5.0),
            Vec3::new(150.0, 50.0, 5.0),
            0.0
        ));
        assert!(!s.segment_clear(
            Vec3::new(-50.0, -50.0, 20.0),
            Vec3::new(150.0, 150.0, 0.0),
            0.0
        ));
        assert!(s.segment_clear(
            Vec3::new(-50.0, -20.0, 5.0),
            Vec3::new(150.0, -20.0, 5.0),
            12.0
        ));
        assert!(!s.segment_clear(
            Vec3::new(-50.0, -5.0, 5.0),
            Vec3::new(150.0, -5.0, 5.0),
            12.0
        ));
        let c = s.column(50.0, 50.0);
        assert_eq!(c.len(), 1);
        assert_eq!((c[0].bottom, c[0].top), (0.0, 10.0));
        assert!(s.column(150.0, 50.0).is_empty());
    }

    /// The grid levels answer every query as looking at every brush does,
    /// on boxes from a few units to the width of the world.
    #[test]
    fn the_grid_levels_answer_as_every_brush_does() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |scale: f32| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0) * scale
        };
        let mut list = Vec::new();
        for i in 0..300 {
            // Mostly small boxes, some as wide as a level's cells, a few
            // across the world.
            let size = [40.0, 300.0, 3000.0, 60000.0][[0, 0, 0, 1, 1, 2, 3][i % 7]];
            let c = Vec3::new(
                next(WORLD_LIMIT / 2.0),
                next(WORLD_LIMIT / 2.0),
                next(500.0),
            );
            let h = Vec3::new(next(size).abs(), next(size).abs(), next(200.0).abs()) + 1.0;
            list.push((c - h, c + h));
        }
        let grid = boxes(&list);
        assert!(grid.levels.len() > 2, "{} levels", grid.levels.len());
        assert!(grid.levels.iter().map(|g| g.brushes.len()).sum::<usize>() <= 81 * list.len());
        // One level of one cell: every query looks at every brush.
        let reference = Solid {
            levels: vec![Grid::new(
                &grid.brushes,
                (0..grid.brushes.len() as u32).collect(),
                f32::INFINITY,
            )],
            ..grid.clone()
        };
        assert_eq!(reference.levels[0].dims, [1, 1]);
        let mut differ = 0;
        for _ in 0..3000 {
            let a = Vec3::new(
                next(WORLD_LIMIT / 2.0),
                next(WORLD_LIMIT / 2.0),
                next(600.0),
            );
            let reach = [10.0, 500.0, 20000.0][(next(1.0).abs() * 2.99) as usize];
            let b = a + Vec3::new(next(reach), next(reach), next(100.0));
            let margin = next(20.0).abs();
            assert_eq!(
                grid.point_clear(a, margin),
                reference.point_clear(a, margin)
            );
            assert_eq!(
                grid.segment_clear(a, b, margin),
                reference.segment_clear(a, b, margin)
            );
            assert_eq!(grid.segment_sees(a, b), reference.segment_sees(a, b));
            assert_eq!(grid.column(a.x, a.y), reference.column(a.x, a.y));
            differ += usize::from(grid.point_clear(a, margin) != grid.point_clear(b, margin));
        }
        // The queries meet brushes, not only empty space.
        assert!(differ > 100, "{differ}");
    }

    #[test]
    fn a_jump_pad_throws_through_its_apex() {
        let pad = JumpPad {
            origin: Vec3::new(0.0, 0.0, 0.0),
            apex: Vec3::new(300.0, 0.0, 200.0),
        };
        let rise = (200.0f32 / 400.0).sqrt();
        assert!(pad.at(0.0).unwrap().distance(pad.origin) < 1e-4);
        assert!(pad.at(rise).unwrap().distance(pad.apex) < 1e-2);
        // Symmetric about the apex, and lower on either side of it.
        let (a, b) = (pad.at(rise - 0.1).unwrap(), pad.at(rise + 0.1).unwrap());
        assert!((a.z - b.z).abs() < 1e-2 && a.z < 200.0);
        let flat = JumpPad {
            apex: Vec3::new(300.0, 0.0, -10.0),
            ..pad
        };
        assert_eq!(flat.at(0.5), None);
    }

    #[test]
    fn a_patch_triangle_is_a_thin_slab() {
        let (normals, dists, lo, hi) = slab([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(100.0, 0.0, 0.0),
            Vec3::new(0.0, 100.0, 0.0),
        ])
        .unwrap();
        let inside = |p: Vec3| normals.iter().zip(&dists).all(|(n, &d)| n.dot(p) - d < 0.0);
        assert!(inside(Vec3::new(10.0, 10.0, 1.0)));
        assert!(inside(Vec3::new(10.0, 10.0, -1.0)));
        assert!(!inside(Vec3::new(10.0, 10.0, 3.0)));
        assert!(!inside(Vec3::new(60.0, 60.0, 0.0)));
        assert!(!inside(Vec3::new(-1.0, 10.0, 0.0)));
        assert_eq!((lo.z, hi.z), (-2.0, 2.0));
        assert!(slab([Vec3::ZERO, Vec3::X, Vec3::X * 2.0]).is_none());
    }

    #[test]
    fn bounds_without_axial_sides_come_from_the_corners() {
        // A tetrahedron x, y, z ≥ 0, x + y + z ≤ 1, with no +x, +y, +z side.
        let n = Vec3::ONE.normalize();
        let sides = [
            Side {
                normal: -Vec3::X,
                dist: 0.0,
            },
            Side {
                normal: -Vec3::Y,
                dist: 0.0,
            },
            Side {
                normal: -Vec3::Z,
                dist: 0.0,
            },
            Side {
                normal: n,
                dist: n.x,
            },
        ];
        let (lo, hi) = brush_bounds(&sides).unwrap();
        assert!(lo.abs().max_element() < 1e-5);
        assert!((hi - Vec3::ONE).abs().max_element() < 1e-5);
    }
}
