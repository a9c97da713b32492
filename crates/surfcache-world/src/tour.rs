//! Camera tours through the playable space of a map.
//!
//! A tour is what a player walking the map would see: it goes from spawn
//! point to spawn point over the floors, at eye height, around walls and
//! pillars, turning at a bounded rate. It is planned on the map's solid
//! space ([`Solid`]: the blocking brushes, the BSP leafs that have a
//! cluster, the jump pads) in five steps:
//!
//! 1. **Floors.** A lattice of vertical lines, [`TourOptions::spacing`]
//!    apart, is cut against the brushes. Where a solid interval's top (a
//!    floor of solid or player clip, not of lava) has room above it, the
//!    point [`TourOptions::eye_height`] above the floor is a *standing
//!    place* if it is inside the map and [`TourOptions::clearance`] away
//!    from every brush. One line gives a standing place per storey.
//! 2. **Steps.** Standing places on neighbouring lines (the 8 around) are
//!    joined both ways where the rise is one a player can walk (a step plus
//!    a 37° slope) and the straight segment between the eyes stays clear;
//!    one way where the lower one is a drop off a ledge (forward at the
//!    upper eye's height, then down, both clear; up to 512 units). A jump
//!    pad adds a one-way chain along the arc the game would throw a player
//!    on (a parabola through its target, under Quake 3's gravity), from the
//!    places around the pad to those where the arc comes down, as long as
//!    eye and feet stay clear. A teleporter adds a one-way *cut* from the
//!    place in its trigger to the place at its destination (the camera
//!    jumps, keeping its view, as a player's would). Each spawn point
//!    stands on the floor below it (the game drops a player there) and is
//!    joined to the places around it.
//! 3. **Order.** Shortest walks (Dijkstra) give the distance from each
//!    spawn point to each other; spawn points at one place count once. All
//!    spawn points that stand in clear space are visited, as a closed loop:
//!    a nearest-neighbour order improved by 2-opt (measured whole, since
//!    drops, throws and teleporters make walks one-way). Where no walk
//!    leads from one spawn point to the next (doors are drawn shut, lifts
//!    are not taken), the camera walks to the farthest place it can reach
//!    and the tour cuts to the next spawn point, as a teleporter would; the
//!    order keeps such cuts as few as it can. A map with fewer than two
//!    spawn points in clear space (one, none, or only another mode's) is
//!    toured by [`plan_any`] through its other named places (intermission
//!    and team points, teleporter destinations) and places spread over its
//!    open space, each the farthest walk from the stops so far
//!    ([`TourSource`]).
//! 4. **Straightening.** Each leg's zig-zag over the lattice is pulled
//!    taut: from each point the walk jumps to the farthest later point that
//!    a clear straight segment reaches without leaving the floor's height
//!    (no point skipped is more than 16 units above or below the segment).
//! 5. **Motion** ([`Tour::camera_path`]). Corners are rounded by quadratic
//!    Bézier arcs (radius up to [`TourOptions::corner_radius`], 16 at a
//!    spawn point so that the arc passes within 8 units of it, halved until
//!    the arc is clear); a corner sharper than about 137°, with no clear
//!    arc, or at a cut is a stop where the camera turns in place. The
//!    camera looks along its motion (the yaw of the path's direction; the
//!    pitch of its slope, smoothed over 64 units and clamped to
//!    [`TourOptions::max_pitch`]); its speed is capped so that it never
//!    turns faster than [`TourOptions::turn_rate`], and changes by at most
//!    [`TourOptions::acceleration`], so it slows into bends and stops. A
//!    cut keeps the view's direction, and the camera then turns in place.
//!
//! ```text
//!   spawn A ─ lattice walk (zig-zag) ─► pulled taut ─► rounded, timed
//!      ·  ·  ·  ·                 A───────┐             A──────╮
//!      ·  ████  ·                      ██ │                 ██ │
//!      ·  ████  ·   ─►                 ██ │    ─►           ██ │
//!      ·  ·  ·  B                         B                    ╰B
//! ```
//!
//! Every point of the resulting path is thus in the map and clear of
//! blocking brushes by half the clearance or more (the full clearance on
//! straight legs); the test `tests/tours.rs` checks this on the 50
//! OpenArena maps against the brushes read anew from each file. What the
//! planner does not know: models (`misc_model` meshes) have no brushes and
//! no collision in the game either, so a camera may graze one where the
//! map's author put no clip brush around it.
//!
//! Cost: one vertical cut per lattice line, one segment test per step, one
//! Dijkstra per spawn point; on the 50 OpenArena maps 20 ms to 1.6 s per map
//! (release build, measured by `tests/tours.rs`; czest2ctf, the largest, is
//! planned at 64-unit spacing to stay within 2^18 lattice lines).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f32::consts::{PI, TAU};
use std::ops::Range;

use glam::{Vec2, Vec3};

use crate::camera::{CameraKey, CameraPath};
use crate::entities::SpawnPoint;
use crate::scene::Scene;
use crate::solid::{JumpPad, STANDABLE, Solid, Span};

/// How a tour is planned and travelled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TourOptions {
    /// Distance between the lattice's vertical lines, world units.
    ///
    /// Default value: 32 (about a player's width).
    pub spacing: f32,
    /// Height of the eye above the floor.
    ///
    /// Default value: 50 (Quake 3's player origin is 24 above the feet, the
    /// eye 26 above the origin).
    pub eye_height: f32,
    /// Distance the eye keeps from every blocking brush on straight legs
    /// (half of it on arcs and the last step to a spawn point).
    ///
    /// Default value: 12 (a player's box is 15 either side of the eye).
    pub clearance: f32,
    /// The fewest spawn points a tour visits where the map has that many.
    ///
    /// Default value: 6.
    pub min_spawns: usize,
    /// Speed on straight legs, world units per second.
    ///
    /// Default value: 200 (between Quake 3's walk and run, 320).
    pub speed: f32,
    /// The fastest the view turns, radians per second.
    ///
    /// Default value: 2 (about 115°/s: half a turn in 1.6 s).
    pub turn_rate: f32,
    /// The largest change of speed, world units per second².
    ///
    /// Default value: 600 (from a stop to full speed in a third of a second).
    pub acceleration: f32,
    /// The largest pitch, radians either way.
    ///
    /// Default value: 0.35 (20°).
    pub max_pitch: f32,
    /// The largest radius of a rounded corner, world units.
    ///
    /// Default value: 64.
    pub corner_radius: f32,
}

impl Default for TourOptions {
    fn default() -> Self {
        TourOptions {
            spacing: 32.0,
            eye_height: 50.0,
            clearance: 12.0,
            min_spawns: 6,
            speed: 200.0,
            turn_rate: 2.0,
            acceleration: 600.0,
            max_pitch: 0.35,
            corner_radius: 64.0,
        }
    }
}

/// What a tour's stops were taken from: the first of these that gives two
/// or more stops in clear space (see [`plan_any`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TourSource {
    /// The map's spawn points (two or more usable).
    SpawnPoints,
    /// The spawn points and the other places the map names for players
    /// and cameras: intermission points, other `info_player_*` and `team_*`
    /// entities, teleporter destinations.
    Entities,
    /// The spawn points and named places that are usable (fewer than
    /// [`TourOptions::min_spawns`]: one, or none) and places spread over
    /// the open space they stand in (else over the largest connected open
    /// space), farthest first.
    OpenSpace,
}

impl std::fmt::Display for TourSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TourSource::SpawnPoints => "spawn points",
            TourSource::Entities => {
                "spawn points, intermission and team points, teleporter destinations"
            }
            TourSource::OpenSpace => {
                "the usable spawn and named points, and places spread over the open space"
            }
        })
    }
}

/// Why no tour could be planned.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TourError {
    /// The map names fewer than two spawn points (at distinct places, in
    /// clear space).
    #[error("{0} usable spawn points: a tour needs two or more")]
    TooFewSpawnPoints(usize),
    /// The map has no brushes to find floors on.
    #[error("no blocking brushes: no floors to walk on")]
    NoBrushes,
    /// No two standing places join: nowhere to fly.
    #[error("no open space: {0} standing places, no two of them joined by a walk")]
    NoOpenSpace(usize),
    /// An option is out of its range.
    #[error("invalid tour option: {0}")]
    Option(String),
}

/// A planned tour: the straightened closed route and what it visits.
#[derive(Clone, Debug, PartialEq)]
pub struct Tour {
    /// The route's corners, eye positions, as a closed loop (the last
    /// corner leads back to the first). Starts at the first visited spawn
    /// point.
    pub route: Vec<Vec3>,
    /// Indexes (into the spawn points given) of the spawn points visited,
    /// in the order visited. Of spawn points at one place, only the first
    /// is listed.
    pub visits: Vec<usize>,
    /// Spawn points left out: those not standing in clear space.
    pub left_out: Vec<usize>,
    /// What the stops were taken from.
    pub made_from: TourSource,
    /// Stops the route passes through, spawn points included.
    pub stops: usize,
    /// Standing places on the lattice.
    pub standing_places: usize,
    /// Per corner of `route`, whether it is a spawn point (its arc is kept
    /// within a few units of it).
    pinned: Vec<bool>,
    /// Per corner of `route`, whether the tour cuts from it to the next
    /// (no walk joins them).
    cut_after: Vec<bool>,
    options: TourOptions,
}

impl TourOptions {
    fn check(&self) -> Result<(), TourError> {
        let positive = [
            ("spacing", self.spacing),
            ("speed", self.speed),
            ("turn_rate", self.turn_rate),
            ("acceleration", self.acceleration),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(TourError::Option(format!("{name} {v} must be positive")));
            }
        }
        let non_negative = [
            ("eye_height", self.eye_height),
            ("clearance", self.clearance),
            ("max_pitch", self.max_pitch),
            ("corner_radius", self.corner_radius),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(TourError::Option(format!("{name} {v} must be 0 or more")));
            }
        }
        Ok(())
    }

    /// The rise a walking step of horizontal length `h` may have.
    fn max_rise(&self, h: f32) -> f32 {
        20.0 + 0.75 * h
    }
}

/// The walkable graph: standing places and the steps between them.
struct Graph {
    points: Vec<Vec3>,
    cramped: Vec<bool>,
    /// Steps that are cuts (teleporters), from and to.
    cuts: Vec<(u32, u32)>,
    edges: Vec<Vec<(u32, f32)>>,
}

impl Graph {
    /// A node; a `cramped` one (near a wall) costs more to step through,
    /// so that walks keep to the middle of rooms and corridors.
    fn add(&mut self, p: Vec3, cramped: bool) -> u32 {
        self.points.push(p);
        self.cramped.push(cramped);
        self.edges.push(Vec::new());
        (self.points.len() - 1) as u32
    }

    fn join(&mut self, a: u32, b: u32) {
        self.link(a, b);
        self.link(b, a);
    }

    /// A one-way step (a drop, a throw).
    fn link(&mut self, a: u32, b: u32) {
        let d = self.points[a as usize].distance(self.points[b as usize]);
        let penalty = 1.0
            + CRAMPED_PENALTY
                * (f32::from(u8::from(self.cramped[a as usize]))
                    + f32::from(u8::from(self.cramped[b as usize])));
        self.edges[a as usize].push((b, d * penalty));
    }

    /// Distances and predecessors from `from`.
    fn dijkstra(&self, from: u32) -> (Vec<f32>, Vec<u32>) {
        let n = self.points.len();
        let mut dist = vec![f32::INFINITY; n];
        let mut pred = vec![u32::MAX; n];
        let mut heap = BinaryHeap::new();
        dist[from as usize] = 0.0;
        // Non-negative floats order as their bits.
        heap.push(Reverse((0u32, from)));
        while let Some(Reverse((bits, u))) = heap.pop() {
            let d = f32::from_bits(bits);
            if d > dist[u as usize] {
                continue;
            }
            for &(v, w) in &self.edges[u as usize] {
                let nd = d + w;
                if nd < dist[v as usize] {
                    dist[v as usize] = nd;
                    pred[v as usize] = u;
                    heap.push(Reverse((nd.to_bits(), v)));
                }
            }
        }
        (dist, pred)
    }
}

/// Merges a column's spans into disjoint solid intervals; each keeps the
/// contents of the brush that makes its top.
fn merge_spans(spans: &[Span]) -> Vec<Span> {
    let mut out: Vec<Span> = Vec::new();
    for &s in spans {
        match out.last_mut() {
            Some(last) if s.bottom <= last.top => {
                if s.top > last.top {
                    last.top = s.top;
                    last.contents = s.contents;
                }
            }
            _ => out.push(s),
        }
    }
    out
}

/// The eye positions over each floor of the column at `(x, y)`.
fn standing_places(solid: &Solid, x: f32, y: f32, o: &TourOptions) -> Vec<Vec3> {
    let merged = merge_spans(&solid.column(x, y));
    let mut out = Vec::new();
    for (k, s) in merged.iter().enumerate() {
        if s.contents & STANDABLE == 0 {
            continue;
        }
        let ceiling = merged.get(k + 1).map_or(f32::INFINITY, |c| c.bottom);
        let eye = Vec3::new(x, y, s.top + o.eye_height);
        if eye.z + o.clearance <= ceiling && solid.point_clear(eye, o.clearance) {
            out.push(eye);
        }
    }
    out
}

/// Where the eye of a player put at `origin` (a spawn point, a teleporter's
/// destination) stands: eye height
/// above the floor under it (the game drops a player to the floor), or
/// above the origin if there is no floor within reach. `None` if neither is
/// clear.
fn spawn_eye(solid: &Solid, origin: Vec3, o: &TourOptions) -> Option<Vec3> {
    if !origin.is_finite() {
        return None;
    }
    let merged = merge_spans(&solid.column(origin.x, origin.y));
    let floor = merged
        .iter()
        .filter(|m| m.contents & STANDABLE != 0 && m.top <= origin.z + 1.0)
        .map(|m| m.top)
        .fold(f32::NEG_INFINITY, f32::max);
    let eye = if origin.z - floor <= 256.0 {
        Vec3::new(origin.x, origin.y, floor + o.eye_height)
    } else {
        origin + Vec3::Z * (o.eye_height - 24.0)
    };
    solid.point_clear(eye, o.clearance * 0.5).then_some(eye)
}

/// The default tour of a scene ([`plan_any`]: its spawn points, else its
/// other named places, else its open space) through its solid space with
/// [`TourOptions::default`], and the camera's motion along it.
pub fn scene_tour(scene: &Scene) -> Result<(Tour, CameraPath), TourError> {
    let tour = plan_any(
        &scene.solid,
        &scene.spawn_points,
        &scene.waypoints,
        &TourOptions::default(),
    )?;
    let path = tour.camera_path(&scene.solid);
    Ok((tour, path))
}

/// Plans a tour of `spawns` through `solid` (see the [module doc](self)):
/// an error unless two or more of them stand in clear space.
pub fn plan(
    solid: &Solid,
    spawns: &[SpawnPoint],
    options: &TourOptions,
) -> Result<Tour, TourError> {
    plan_stops(solid, spawns, None, options)
}

/// Plans a tour for any map with room to walk. Where fewer than two of
/// `spawns` stand in clear space (a map with one spawn point, or none, or
/// only those of a mode the map was not made for), the stops are the
/// spawn points, `waypoints` (the other places the map names,
/// [`crate::entities::waypoints`]) and the teleporters' destinations that
/// stand in clear space; where those are fewer than
/// [`TourOptions::min_spawns`], places spread over the open space they
/// stand in (over the largest connected open space where there are none)
/// join them, farthest first. [`Tour::made_from`] says which. With two or
/// more usable spawn points this is [`plan`], stop for stop; it fails only
/// where no two standing places are joined ([`TourError::NoOpenSpace`]) or
/// the map has no brushes.
pub fn plan_any(
    solid: &Solid,
    spawns: &[SpawnPoint],
    waypoints: &[SpawnPoint],
    options: &TourOptions,
) -> Result<Tour, TourError> {
    plan_stops(solid, spawns, Some(waypoints), options)
}

/// [`plan`] and [`plan_any`] (`waypoints` given: the fallback asked for):
/// steps 1 to 4 of the [module doc](self), one [`Planner`] method each
/// (step 2 in four: walking steps, jump pads, teleporters, the stops'
/// places), then the route and what it visits as a [`Tour`].
fn plan_stops(
    solid: &Solid,
    spawns: &[SpawnPoint],
    waypoints: Option<&[SpawnPoint]>,
    options: &TourOptions,
) -> Result<Tour, TourError> {
    options.check()?;
    if spawns.len() < 2 && waypoints.is_none() {
        return Err(TourError::TooFewSpawnPoints(spawns.len()));
    }
    if solid.is_empty() {
        return Err(TourError::NoBrushes);
    }
    let mut planner = Planner::floors(solid, options);
    planner.walking_steps();
    planner.jump_pads();
    planner.teleporters();
    let candidates = planner.candidates(spawns, waypoints)?;
    let order = planner.order(&candidates)?;
    let route = planner.straighten(&candidates, &order);

    let stops: Vec<usize> = order.sequence.iter().map(|&a| order.usable[a]).collect();
    let left_out = (0..spawns.len())
        .filter(|&i| !stops.contains(&order.same_as[i]))
        .collect();
    let visits = stops
        .iter()
        .copied()
        .filter(|&i| i < spawns.len())
        .collect();
    Ok(Tour {
        route: route.corners,
        visits,
        left_out,
        made_from: candidates.made_from,
        stops: stops.len(),
        standing_places: planner.standing,
        pinned: route.pinned,
        cut_after: route.cut_after,
        options: *options,
    })
}

/// The lattice of vertical lines the floors are found on (step 1), and per
/// line where its standing places are among the graph's nodes.
struct Lattice {
    /// The solid space's lower corner.
    lo: Vec3,
    /// Distance between lines: [`TourOptions::spacing`], doubled until
    /// there are at most 2^18 lines (a map wider than 16 000 units gets
    /// wider spacing).
    spacing: f32,
    nx: usize,
    ny: usize,
    /// Per line, row by row: the first of its standing places in
    /// [`Graph::points`] and how many it has.
    lines: Vec<(u32, u32)>,
}

impl Lattice {
    /// The `(x, y)` of the line in column `i`, row `j`.
    fn line(&self, i: usize, j: usize) -> Vec2 {
        Vec2::new(
            self.lo.x + (i as f32 + 0.5) * self.spacing,
            self.lo.y + (j as f32 + 0.5) * self.spacing,
        )
    }

    /// The standing places of the line in column `i`, row `j`.
    fn places(&self, i: usize, j: usize) -> Range<u32> {
        let (first, count) = self.lines[j * self.nx + i];
        first..first + count
    }

    /// The places on the lattice lines within `r` lines of `p`.
    fn around(&self, p: Vec3, r: isize) -> Vec<u32> {
        let (nx, ny) = (self.nx, self.ny);
        // Clamped to just outside the lattice, so that a place far off it
        // (a spawn point at 10³⁰) finds nothing rather than overflows.
        let line_of = |x: f32, n: usize| {
            x.floor()
                .clamp(-(r as f32) - 2.0, (n as isize + r + 1) as f32) as isize
        };
        let ci = line_of((p.x - self.lo.x) / self.spacing - 0.5, nx);
        let cj = line_of((p.y - self.lo.y) / self.spacing - 0.5, ny);
        let mut out = Vec::new();
        for j in cj - r..=cj + 1 + r {
            for i in ci - r..=ci + 1 + r {
                if i >= 0 && j >= 0 && i < nx as isize && j < ny as isize {
                    out.extend(self.places(i as usize, j as usize));
                }
            }
        }
        out
    }
}

/// What the planning steps share: the solid space and the options, the
/// lattice, and the walkable graph built on it.
struct Planner<'a> {
    solid: &'a Solid,
    o: &'a TourOptions,
    lattice: Lattice,
    graph: Graph,
    /// How many of the graph's first nodes are the lattice's standing
    /// places (the nodes added later are drops, arcs and places off the
    /// lattice).
    standing: usize,
}

/// The places a tour may stop at, one per candidate: the spawn points
/// first, then (where a fallback is asked for and needed) the map's other
/// named places, the teleporters' destinations and places over its open
/// space.
struct Candidates {
    /// Where each candidate is (a spawn point's origin, not its eye).
    origins: Vec<Vec3>,
    /// Each candidate's node in the graph; `None` where it does not stand
    /// in clear space.
    nodes: Vec<Option<u32>>,
    /// What the candidates beyond the spawn points were taken from.
    made_from: TourSource,
}

/// A stop's shortest-walk tree: the distances to the other stops, the
/// farthest place it reaches, the predecessors (4 bytes a node, kept for
/// every stop).
struct Tree {
    to_spawn: Vec<f32>,
    farthest: u32,
    pred: Vec<u32>,
}

/// What step 3 gives: the stops, the walks between them, and the order
/// they are visited in.
struct Order {
    /// Per candidate, the first candidate at its place (itself if it is
    /// the first): spawn points at one place (a deathmatch and a team
    /// spawn point, say) are one stop.
    same_as: Vec<usize>,
    /// The candidates that are stops: in clear space, the first at their
    /// place.
    usable: Vec<usize>,
    /// Per stop (index into `usable`), its shortest-walk tree.
    trees: Vec<Tree>,
    /// Indexes into `usable` in the order visited, a closed loop.
    sequence: Vec<usize>,
}

impl Order {
    /// The walk from stop `a` to stop `b` (indexes into `usable`);
    /// infinite where none leads there.
    fn reach(&self, a: usize, b: usize) -> f32 {
        self.trees[a].to_spawn[b]
    }
}

/// What step 4 gives, per corner of the route: its eye position, whether
/// it is a stop (pinned), whether the tour cuts from it to the next.
#[derive(Default)]
struct Route {
    corners: Vec<Vec3>,
    pinned: Vec<bool>,
    cut_after: Vec<bool>,
}

impl Route {
    fn push(&mut self, p: Vec3, pinned: bool, cut_after: bool) {
        self.corners.push(p);
        self.pinned.push(pinned);
        self.cut_after.push(cut_after);
    }
}

/// Which of the candidates (`origins` with their `nodes`) stand in clear
/// space, of those at one place only the first.
fn distinct_usable(origins: &[Vec3], nodes: &[Option<u32>]) -> Vec<usize> {
    (0..origins.len())
        .filter(|&i| nodes[i].is_some() && !(0..i).any(|j| origins[j].distance(origins[i]) < 1.0))
        .collect()
}

impl<'a> Planner<'a> {
    /// Step 1, floors: takes the solid space and the options; gives the
    /// lattice and a graph of its standing places, with no steps yet.
    fn floors(solid: &'a Solid, o: &'a TourOptions) -> Planner<'a> {
        let (lo, hi) = solid.bounds();
        // The lattice: at most 2^18 lines.
        let mut spacing = o.spacing;
        while ((hi.x - lo.x) / spacing + 1.0) * ((hi.y - lo.y) / spacing + 1.0) > (1 << 18) as f32 {
            spacing *= 2.0;
        }
        let nx = ((hi.x - lo.x) / spacing) as usize + 1;
        let ny = ((hi.y - lo.y) / spacing) as usize + 1;
        let mut lattice = Lattice {
            lo,
            spacing,
            nx,
            ny,
            lines: Vec::with_capacity(nx * ny),
        };
        let mut graph = Graph {
            points: Vec::new(),
            cramped: Vec::new(),
            cuts: Vec::new(),
            edges: Vec::new(),
        };
        for j in 0..ny {
            for i in 0..nx {
                let p = lattice.line(i, j);
                let first = graph.points.len() as u32;
                for eye in standing_places(solid, p.x, p.y, o) {
                    graph.add(eye, !solid.point_clear(eye, ROOMY * o.clearance));
                }
                lattice
                    .lines
                    .push((first, graph.points.len() as u32 - first));
            }
        }
        let standing = graph.points.len();
        Planner {
            solid,
            o,
            lattice,
            graph,
            standing,
        }
    }

    /// Step 2, steps on the lattice: joins the standing places of
    /// neighbouring lines both ways where a player walks between them, and
    /// one way, through a node over the lower one, where the lower one is a
    /// drop off a ledge.
    fn walking_steps(&mut self) {
        let (solid, o) = (self.solid, self.o);
        let (nx, ny) = (self.lattice.nx, self.lattice.ny);
        let graph = &mut self.graph;
        let mut drops: Vec<(u32, u32)> = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                for (di, dj) in [(1isize, 0isize), (0, 1), (1, 1), (-1, 1)] {
                    let (ni, nj) = (i as isize + di, j as isize + dj);
                    if ni < 0 || ni >= nx as isize || nj >= ny as isize {
                        continue;
                    }
                    for a in self.lattice.places(i, j) {
                        for b in self.lattice.places(ni as usize, nj as usize) {
                            let (pa, pb) = (graph.points[a as usize], graph.points[b as usize]);
                            let h = pa.truncate().distance(pb.truncate());
                            if (pa.z - pb.z).abs() <= o.max_rise(h) {
                                if solid.segment_clear(pa, pb, o.clearance) {
                                    graph.join(a, b);
                                }
                            } else if (pa.z - pb.z).abs() <= MAX_DROP {
                                // Off a ledge: forward at the upper eye's
                                // height, then down.
                                let (hi_, lo_) = if pa.z > pb.z { (a, b) } else { (b, a) };
                                drops.push((hi_, lo_));
                            }
                        }
                    }
                }
            }
        }
        for (hi_, lo_) in drops {
            let (ph, pl) = (graph.points[hi_ as usize], graph.points[lo_ as usize]);
            let over = Vec3::new(pl.x, pl.y, ph.z);
            if solid.segment_clear(ph, over, o.clearance)
                && solid.segment_clear(over, pl, o.clearance)
            {
                let w = graph.add(over, false);
                graph.link(hi_, w);
                graph.link(w, lo_);
            }
        }
    }

    /// Step 2, jump pads: from the places around each pad, along the
    /// throw's arc, to the places where it lands ([`Planner::throw`]).
    fn jump_pads(&mut self) {
        let solid = self.solid;
        for pad in solid.jump_pads() {
            self.throw(pad);
        }
    }

    /// Adds a jump pad's arc to the graph: the places around the pad lead
    /// to the arc's start, the arc's points lead one to the next while both
    /// the eye and the feet stay clear, and its last point leads to the
    /// places where it comes down.
    fn throw(&mut self, pad: &JumpPad) {
        let (solid, o) = (self.solid, self.o);
        let eye_above_origin = o.eye_height - 24.0;
        let feet = |p: Vec3| p - Vec3::Z * (o.eye_height - 6.0);
        let mut arc: Vec<Vec3> = Vec::new();
        let mut t = 0.0f32;
        while t < 4.0 {
            let Some(p) = pad.at(t) else { return };
            let eye = p + Vec3::Z * eye_above_origin;
            if let Some(&prev) = arc.last() {
                if !(solid.segment_clear(prev, eye, o.clearance * 0.5)
                    && solid.segment_clear(feet(prev), feet(eye), 2.0))
                {
                    break;
                }
            } else if !solid.point_clear(eye, o.clearance * 0.5) {
                return;
            }
            arc.push(eye);
            t += THROW_STEP;
        }
        if arc.len() < 3 {
            return;
        }
        let graph = &mut self.graph;
        let nodes: Vec<u32> = arc.iter().map(|&p| graph.add(p, false)).collect();
        for w in nodes.windows(2) {
            graph.link(w[0], w[1]);
        }
        let start = arc[0];
        for b in self.lattice.around(start, 1) {
            let pb = graph.points[b as usize];
            if (pb.z - start.z).abs() <= o.max_rise(pb.truncate().distance(start.truncate()))
                && solid.segment_clear(pb, start, o.clearance * 0.5)
            {
                graph.link(b, nodes[0]);
            }
        }
        let end = *arc.last().expect("three or more");
        for b in self.lattice.around(end, 1) {
            let pb = graph.points[b as usize];
            if pb.z <= end.z + 24.0
                && end.z - pb.z <= MAX_DROP
                && solid.segment_clear(end, pb, o.clearance * 0.5)
            {
                graph.link(*nodes.last().expect("three or more"), b);
            }
        }
    }

    /// Step 2, teleporters: from the place in each trigger to the place at
    /// its destination, a cut (where both stand in clear space).
    fn teleporters(&mut self) {
        let (solid, o) = (self.solid, self.o);
        for t in solid.teleporters() {
            if let (Some(from), Some(to)) = (
                spawn_eye(solid, t.origin, o),
                spawn_eye(solid, t.destination, o),
            ) {
                let (a, b) = (self.attach(from), self.attach(to));
                self.graph.edges[a as usize].push((b, TELEPORT_COST));
                self.graph.cuts.push((a, b));
            }
        }
    }

    /// A standing place off the lattice, joined both ways to those around
    /// it: its node.
    fn attach(&mut self, eye: Vec3) -> u32 {
        let (solid, o) = (self.solid, self.o);
        let node = self.graph.add(eye, false);
        for b in self.lattice.around(eye, 1) {
            let pb = self.graph.points[b as usize];
            let h = eye.truncate().distance(pb.truncate());
            if (eye.z - pb.z).abs() <= o.max_rise(h)
                && solid.segment_clear(eye, pb, o.clearance * 0.5)
            {
                self.graph.join(node, b);
            }
        }
        node
    }

    /// The node of a player put at `origin` ([`spawn_eye`], [`attach`](Self::attach)),
    /// `None` where it does not stand in clear space.
    fn place(&mut self, origin: Vec3) -> Option<u32> {
        spawn_eye(self.solid, origin, self.o).map(|eye| self.attach(eye))
    }

    /// Step 2, spawn points, and step 3's fallback: takes the spawn points
    /// and, where a fallback is asked for, the map's other named places;
    /// gives the candidate stops, each joined to the places around it.
    /// The spawn points come first; where fewer than two are usable and a
    /// fallback is asked for, [`Planner::fallback`] adds more.
    fn candidates(
        &mut self,
        spawns: &[SpawnPoint],
        waypoints: Option<&[SpawnPoint]>,
    ) -> Result<Candidates, TourError> {
        let mut nodes: Vec<Option<u32>> = Vec::with_capacity(spawns.len());
        for s in spawns {
            nodes.push(self.place(Vec3::from(s.origin)));
        }
        let mut c = Candidates {
            origins: spawns.iter().map(|s| Vec3::from(s.origin)).collect(),
            nodes,
            made_from: TourSource::SpawnPoints,
        };
        if let Some(waypoints) = waypoints
            && distinct_usable(&c.origins, &c.nodes).len() < 2
        {
            self.fallback(waypoints, &mut c)?;
        }
        Ok(c)
    }

    /// Step 3's fallback, for fewer than two usable spawn points: adds to
    /// `c` the map's other places (`waypoints`, the teleporters'
    /// destinations), then, where those are too few for a tour of
    /// [`TourOptions::min_spawns`], places over the open space, farthest
    /// first. An error where still fewer than two are usable.
    fn fallback(&mut self, waypoints: &[SpawnPoint], c: &mut Candidates) -> Result<(), TourError> {
        let (solid, o) = (self.solid, self.o);
        c.made_from = TourSource::Entities;
        let extra = waypoints
            .iter()
            .map(|w| Vec3::from(w.origin))
            .chain(solid.teleporters().iter().map(|t| t.destination));
        for origin in extra {
            c.nodes.push(self.place(origin));
            c.origins.push(origin);
        }
        let seeds: Vec<u32> = distinct_usable(&c.origins, &c.nodes)
            .iter()
            .filter_map(|&i| c.nodes[i])
            .collect();
        if seeds.len() < o.min_spawns.max(2) {
            let min_gap = 2.0 * std::f32::consts::SQRT_2 * self.lattice.spacing;
            let more = open_space_stops(
                &self.graph,
                self.standing,
                &seeds,
                o.min_spawns.max(2),
                min_gap,
            );
            if !more.is_empty() {
                c.made_from = TourSource::OpenSpace;
            }
            for node in more {
                c.nodes.push(Some(node));
                c.origins.push(self.graph.points[node as usize]);
            }
        }
        if distinct_usable(&c.origins, &c.nodes).len() < 2 {
            return Err(TourError::NoOpenSpace(self.standing));
        }
        Ok(())
    }

    /// Step 3, order: takes the candidates; gives the stops among them,
    /// the shortest walks (Dijkstra) from each, and a closed visiting
    /// order. Where no walk leads from one stop to the next, the tour cuts
    /// (as a teleporter would); the order keeps cuts few. An error where
    /// fewer than two candidates are usable.
    fn order(&self, c: &Candidates) -> Result<Order, TourError> {
        let origins = &c.origins;
        let same_as: Vec<usize> = (0..origins.len())
            .map(|i| {
                (0..i)
                    .find(|&j| origins[j].distance(origins[i]) < 1.0)
                    .unwrap_or(i)
            })
            .collect();
        let usable: Vec<usize> = (0..origins.len())
            .filter(|&i| c.nodes[i].is_some() && same_as[i] == i)
            .collect();
        let mut trees: Vec<Tree> = Vec::with_capacity(usable.len());
        for &i in &usable {
            let start = c.nodes[i].expect("usable");
            let (dist, pred) = self.graph.dijkstra(start);
            let farthest = (0..dist.len())
                .filter(|&n| dist[n].is_finite())
                .max_by(|&x, &y| dist[x].total_cmp(&dist[y]))
                .map_or(start, |n| n as u32);
            let to_spawn = usable
                .iter()
                .map(|&j| dist[c.nodes[j].expect("usable") as usize])
                .collect();
            trees.push(Tree {
                to_spawn,
                farthest,
                pred,
            });
        }
        if usable.len() < 2 {
            return Err(TourError::TooFewSpawnPoints(usable.len()));
        }
        let cost = |a: usize, b: usize| {
            let d = trees[a].to_spawn[b];
            if d.is_finite() { d } else { CUT_COST }
        };
        let all: Vec<usize> = (0..usable.len()).collect();
        let sequence = closed_order(&all, &cost);
        Ok(Order {
            same_as,
            usable,
            trees,
            sequence,
        })
    }

    /// Step 4, straightening: takes the candidates and the order; gives
    /// the route, each leg's walk along the lattice pulled taut
    /// ([`Planner::leg`]). Before a cut, the camera walks to the farthest
    /// place it can reach (so that a spawn point shut in by doors is still
    /// walked from).
    fn straighten(&self, c: &Candidates, order: &Order) -> Route {
        let mut route = Route::default();
        let n = order.sequence.len();
        for k in 0..n {
            let (a, b) = (order.sequence[k], order.sequence[(k + 1) % n]);
            let pred = &order.trees[a].pred;
            let start = c.nodes[order.usable[a]].expect("usable");
            let cut = !order.reach(a, b).is_finite();
            let end = if cut {
                order.trees[a].farthest
            } else {
                c.nodes[order.usable[b]].expect("usable")
            };
            if end == start {
                route.push(self.graph.points[start as usize], true, true);
                continue;
            }
            let mut walk = vec![end];
            while *walk.last().expect("non-empty") != start {
                walk.push(pred[*walk.last().expect("non-empty") as usize]);
            }
            walk.reverse();
            self.leg(&walk, cut, &mut route);
        }
        route
    }

    /// One leg of step 4: `walk` (nodes from a stop) in pieces split at
    /// teleporters, each pulled taut, added to `route`. The last point of
    /// the last piece is the next leg's first, so it is left out unless
    /// the leg ends in a cut.
    fn leg(&self, walk: &[u32], cut: bool, route: &mut Route) {
        let graph = &self.graph;
        let mut pieces: Vec<Vec<Vec3>> = vec![Vec::new()];
        for (i, &n) in walk.iter().enumerate() {
            pieces
                .last_mut()
                .expect("non-empty")
                .push(graph.points[n as usize]);
            if walk
                .get(i + 1)
                .is_some_and(|&m| graph.cuts.contains(&(n, m)))
            {
                pieces.push(Vec::new());
            }
        }
        let count = pieces.len();
        for (pi, piece) in pieces.iter().enumerate() {
            let last_piece = pi + 1 == count;
            let taut = pull_taut(
                self.solid,
                piece,
                &[ROOMY * self.o.clearance, self.o.clearance],
            );
            for (qi, &p) in taut.iter().enumerate() {
                let last_point = qi + 1 == taut.len();
                if last_piece && last_point && !cut {
                    break;
                }
                route.push(p, pi == 0 && qi == 0, last_point && (!last_piece || cut));
            }
        }
    }
}

/// Standing places (indexes of `graph`, among its first `standing`: the
/// lattice's) spread over the open space that `seeds` (stops already
/// chosen) stand in, or where there are none over the largest set of
/// places joined by steps (either way), until there are `count` stops with
/// the seeds: each next the place whose walk from the stops so far is
/// longest. Fewer where the space runs out (no place farther than
/// `min_gap` from a stop).
fn open_space_stops(
    graph: &Graph,
    standing: usize,
    seeds: &[u32],
    count: usize,
    min_gap: f32,
) -> Vec<u32> {
    let mut stops: Vec<u32> = Vec::new();
    let mut from: Vec<u32> = seeds.to_vec();
    if from.is_empty() {
        match largest_space(graph, standing) {
            Some(x) => {
                stops.push(x);
                from.push(x);
            }
            None => return stops,
        }
    }
    // The walk from the nearest stop so far, per place.
    let mut nearest = vec![f32::INFINITY; graph.points.len()];
    for &s in &from {
        let (d, _) = graph.dijkstra(s);
        for (m, dn) in nearest.iter_mut().zip(d) {
            *m = m.min(dn);
        }
    }
    while seeds.len() + stops.len() < count {
        let far = (0..standing)
            .filter(|&n| nearest[n].is_finite())
            .max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]).then(b.cmp(&a)));
        let Some(far) = far else { break };
        if nearest[far] <= min_gap {
            break;
        }
        stops.push(far as u32);
        let (d, _) = graph.dijkstra(far as u32);
        for (m, dn) in nearest.iter_mut().zip(d) {
            *m = m.min(dn);
        }
    }
    // Seeds shut in a space too small for a second stop (a teleporter's
    // destination in a closet): the largest space as well, which the tour
    // cuts to.
    if !seeds.is_empty() && seeds.len() + stops.len() < 2 {
        let rest = count.saturating_sub(seeds.len()).max(1);
        stops.extend(
            open_space_stops(graph, standing, &[], rest, min_gap)
                .into_iter()
                .filter(|s| !seeds.contains(s)),
        );
    }
    stops
}

/// A place (among the first `standing` of `graph`) of the largest set of
/// places joined by steps, taken either way; `None` where no two places
/// are joined.
fn largest_space(graph: &Graph, standing: usize) -> Option<u32> {
    let n = graph.points.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for (a, edges) in graph.edges.iter().enumerate() {
        for &(b, _) in edges {
            let (ra, rb) = (root(&mut parent, a as u32), root(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    let mut size = vec![0u32; n];
    for x in 0..standing as u32 {
        let r = root(&mut parent, x);
        size[r as usize] += 1;
    }
    let best = (0..n).max_by_key(|&r| (size[r], Reverse(r)))?;
    if size[best] < 2 {
        return None;
    }
    (0..standing as u32).find(|&x| root(&mut parent, x) == best as u32)
}

/// A closed visiting order of `members` (indexes into the distance
/// function): nearest neighbour from the first, then 2-opt.
fn closed_order(members: &[usize], dist: &dyn Fn(usize, usize) -> f32) -> Vec<usize> {
    let mut left: Vec<usize> = members[1..].to_vec();
    let mut order = vec![members[0]];
    while !left.is_empty() {
        let here = *order.last().expect("non-empty");
        let (k, _) = left
            .iter()
            .enumerate()
            .min_by(|x, y| dist(here, *x.1).total_cmp(&dist(here, *y.1)))
            .expect("non-empty");
        order.push(left.swap_remove(k));
    }
    let n = order.len();
    // 2-opt: reverse order[i+1..=j] while that shortens the loop. Walks
    // need not be the same both ways (drops and jump pads are one-way), so
    // the loop is measured whole.
    let lap = |o: &[usize]| {
        (0..o.len())
            .map(|k| dist(o[k], o[(k + 1) % o.len()]))
            .sum::<f32>()
    };
    let mut best = lap(&order);
    let mut improved = n >= 3;
    let mut rounds = 0;
    while improved && rounds < 50 {
        improved = false;
        rounds += 1;
        for i in 0..n - 1 {
            for j in i + 1..n {
                order[i + 1..=j].reverse();
                let l = lap(&order);
                if l + 1e-3 < best {
                    best = l;
                    improved = true;
                } else {
                    order[i + 1..=j].reverse();
                }
            }
        }
    }
    order
}

/// The walk `points` with every point dropped that a clear straight
/// segment can skip without leaving the floor's height: clear by the first
/// of `clearances` that lets the walk skip a point at all.
fn pull_taut(solid: &Solid, points: &[Vec3], clearances: &[f32]) -> Vec<Vec3> {
    const REACH: usize = 48;
    let mut out = vec![points[0]];
    let mut i = 0;
    while i + 1 < points.len() {
        let mut j = i + 1;
        for &clearance in clearances {
            for k in i + 2..points.len().min(i + REACH + 1) {
                if follows_floor(&points[i..=k])
                    && solid.segment_clear(points[i], points[k], clearance)
                {
                    j = k;
                } else {
                    break;
                }
            }
            if j > i + 1 {
                break;
            }
        }
        out.push(points[j]);
        i = j;
    }
    out
}

/// Whether every inner point of `run` is within 16 units of height of the
/// straight segment from its first to its last point.
fn follows_floor(run: &[Vec3]) -> bool {
    let (a, b) = (run[0], run[run.len() - 1]);
    let ab = (b - a).truncate();
    let len2 = ab.length_squared();
    run[1..run.len() - 1].iter().all(|p| {
        let t = if len2 > 0.0 {
            ((p.truncate() - a.truncate()).dot(ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a.z + (b.z - a.z) * t - p.z).abs() <= 16.0
    })
}

/// Wraps an angle difference into `(-π, π]`.
fn wrap(a: f32) -> f32 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

impl Tour {
    /// Length of the route's corners joined straight (cuts left out),
    /// world units.
    pub fn route_length(&self) -> f32 {
        let n = self.route.len();
        (0..n)
            .filter(|&k| !self.cut_after[k])
            .map(|k| self.route[k].distance(self.route[(k + 1) % n]))
            .sum()
    }

    /// How many times the tour cuts from one place to another (where no
    /// walk joins two spawn points: doors drawn shut, lifts, teleporters).
    pub fn cuts(&self) -> usize {
        self.cut_after.iter().filter(|&&c| c).count()
    }

    /// The camera's motion along the route (step 5 of the [module
    /// doc](self)). `solid` must be the one the tour was planned on: the
    /// rounded corners are checked against it.
    pub fn camera_path(&self, solid: &Solid) -> CameraPath {
        let corners: Vec<Corner> = (0..self.route.len())
            .map(|k| self.corner(solid, k))
            .collect();
        let pts = self.dense_points(&corners);
        let views = Views::along(&pts, &self.options);
        let speeds = views.speeds(&pts, &self.options);
        let keys = views.keys(&pts, &speeds, &self.options);
        let length = views.len.iter().sum();
        CameraPath::from_keys(keys, self.route.clone(), length)
    }

    /// Step 5, corners: takes corner `k` of the route; gives where its arc
    /// starts and ends (the largest radius whose arc is clear, halved from
    /// [`TourOptions::corner_radius`]), or a stop where it is a cut, too
    /// sharp, or has no clear arc.
    fn corner(&self, solid: &Solid, k: usize) -> Corner {
        let (o, q, cut) = (&self.options, &self.route, &self.cut_after);
        let n = q.len();
        let km = (k + n - 1) % n;
        let (a, c, b) = (q[km], q[k], q[(k + 1) % n]);
        let at_corner = |stop| Corner {
            start: c,
            end: c,
            stop,
        };
        if cut[k] || cut[km] {
            return at_corner(true);
        }
        let (din, dout) = ((c - a).normalize_or_zero(), (b - c).normalize_or_zero());
        let angle = din.dot(dout).clamp(-1.0, 1.0).acos();
        if angle < 1e-3 {
            return at_corner(false);
        }
        if angle > 2.4 {
            return at_corner(true);
        }
        let mut r = o
            .corner_radius
            .min(0.45 * c.distance(a))
            .min(0.45 * c.distance(b));
        if self.pinned[k] {
            // The arc passes within r/2 of its corner.
            r = r.min(PINNED_RADIUS);
        }
        while r >= 4.0 {
            let (p0, p2) = (c - din * r, c + dout * r);
            let arc: Vec<Vec3> = (0..=ARC_STEPS).map(|s| bezier(p0, c, p2, s)).collect();
            if arc
                .windows(2)
                .all(|w| solid.segment_clear(w[0], w[1], o.clearance * 0.5))
            {
                return Corner {
                    start: p0,
                    end: p2,
                    stop: false,
                };
            }
            r *= 0.5;
        }
        at_corner(true)
    }

    /// Step 5, the dense path: takes the corners; gives points along the
    /// rounded route, at most 4 units apart, each marked a stop or the
    /// start of a cut, without repeated points.
    fn dense_points(&self, corners: &[Corner]) -> Vec<Pt> {
        let (q, cut) = (&self.route, &self.cut_after);
        let n = q.len();
        let mut pts: Vec<Pt> = Vec::new();
        for k in 0..n {
            let Corner {
                start: p0,
                end: p2,
                stop,
            } = corners[k];
            if stop || p0 == p2 {
                pts.push(Pt {
                    p: q[k],
                    stop,
                    cut: cut[k],
                });
            } else {
                for s in 0..ARC_STEPS {
                    pts.push(Pt {
                        p: bezier(p0, q[k], p2, s),
                        stop: false,
                        cut: false,
                    });
                }
            }
            if cut[k] {
                continue;
            }
            // The straight part to the next corner's start.
            let from = if stop || p0 == p2 { q[k] } else { p2 };
            let to = corners[(k + 1) % n].start;
            let steps = (from.distance(to) / 4.0).ceil() as usize;
            for s in 1..steps {
                pts.push(Pt {
                    p: from.lerp(to, s as f32 / steps as f32),
                    stop: false,
                    cut: false,
                });
            }
        }
        pts.dedup_by(|b, a| {
            let same = !a.cut && a.p.distance(b.p) < 1e-3;
            if same {
                a.stop |= b.stop;
                a.cut |= b.cut;
            }
            same
        });
        pts
    }
}

/// A rounded corner of the route: where its arc starts and ends (both the
/// corner itself where it has no arc), or a stop.
#[derive(Clone, Copy, Debug)]
struct Corner {
    start: Vec3,
    end: Vec3,
    /// The camera stops at the corner and turns in place.
    stop: bool,
}

/// Per point of the dense path: the chord leaving it and the view along
/// it.
struct Views {
    /// Length of the chord leaving each point (0 for a cut).
    len: Vec<f32>,
    /// The yaw of the path's direction, unwrapped along the path.
    yaw: Vec<f32>,
    /// The pitch of the path's slope, clamped and smoothed.
    pitch: Vec<f32>,
}

impl Views {
    /// Step 5, the view: takes the dense path; gives its chords and the
    /// view along each. The view looks along the chord leaving a point;
    /// across a cut, and up or down a vertical chord, the last direction
    /// is kept. The pitch is smoothed over ±16 points (±64 units).
    fn along(pts: &[Pt], o: &TourOptions) -> Views {
        let m = pts.len();
        let next = |i: usize| (i + 1) % m;
        let len: Vec<f32> = (0..m)
            .map(|i| {
                if pts[i].cut {
                    0.0
                } else {
                    pts[i].p.distance(pts[next(i)].p)
                }
            })
            .collect();
        let mut dir_yaw: Vec<Option<f32>> = vec![None; m];
        let mut raw_pitch = vec![0.0f32; m];
        for i in 0..m {
            let d = pts[next(i)].p - pts[i].p;
            let flat = d.truncate().length();
            if !pts[i].cut {
                if flat > 1e-3 {
                    dir_yaw[i] = Some(d.y.atan2(d.x));
                }
                raw_pitch[i] = d.z.atan2(flat.max(1e-6)).clamp(-o.max_pitch, o.max_pitch);
            }
        }
        let first = dir_yaw.iter().position(Option::is_some);
        let mut yaw = vec![0.0f32; m];
        if let Some(f) = first {
            let mut last = dir_yaw[f].expect("found");
            for k in 0..m {
                let i = (f + k) % m;
                let y = dir_yaw[i].unwrap_or(last);
                yaw[i] = y;
                last = y;
            }
        }
        for i in 1..m {
            yaw[i] = yaw[i - 1] + wrap(yaw[i] - yaw[i - 1]);
        }
        const W: usize = 16;
        let pitch: Vec<f32> = (0..m)
            .map(|i| {
                // `i + k − W` modulo `m`, which may be below `W`: a tour
                // of a few points.
                (0..=2 * W)
                    .map(|k| raw_pitch[(i + k + W * (m - 1)) % m])
                    .sum::<f32>()
                    / (2 * W + 1) as f32
            })
            .collect();
        Views { len, yaw, pitch }
    }

    /// Step 5, speeds: takes the dense path and its views; gives the
    /// speed at each point: capped by the turn rate over the chords on
    /// either side, zero at stops, then limited by the acceleration.
    fn speeds(&self, pts: &[Pt], o: &TourOptions) -> Vec<f32> {
        let Views { len, yaw, pitch } = self;
        let m = pts.len();
        let next = |i: usize| (i + 1) % m;
        let turn = |i: usize| -> f32 {
            let j = next(i);
            if pts[j].stop {
                0.0
            } else {
                let dy = wrap(yaw[j] - yaw[i]);
                let dp = pitch[j] - pitch[i];
                (dy * dy + dp * dp).sqrt()
            }
        };
        let cap = |i: usize| -> f32 {
            let t = turn(i);
            if t > 1e-6 {
                o.speed.min(o.turn_rate * len[i] / t)
            } else {
                o.speed
            }
        };
        let mut v: Vec<f32> = (0..m)
            .map(|i| {
                if pts[i].stop {
                    0.0
                } else {
                    cap(i).min(cap((i + m - 1) % m))
                }
            })
            .collect();
        let a2 = 2.0 * o.acceleration;
        for _ in 0..2 {
            for i in 0..m {
                let j = next(i);
                v[j] = v[j].min((v[i] * v[i] + a2 * len[i]).sqrt());
            }
            for i in (0..m).rev() {
                let j = next(i);
                v[i] = v[i].min((v[j] * v[j] + a2 * len[i]).sqrt());
            }
        }
        v
    }

    /// Step 5, keys: takes the dense path, its views and speeds; gives the
    /// camera's keys: a point's pose; a stop holds its position while it
    /// turns; a cut is two keys at one time.
    fn keys(&self, pts: &[Pt], v: &[f32], o: &TourOptions) -> Vec<CameraKey> {
        let Views { len, yaw, pitch } = self;
        let m = pts.len();
        let mut keys: Vec<CameraKey> = Vec::with_capacity(m + 8);
        let mut t = 0.0f32;
        let mut last_yaw = yaw[0];
        let mut last_pitch = pitch[0];
        for i in 0..=m {
            let k = i % m;
            let Pt { p, stop, .. } = pts[k];
            // `yaw` is unwrapped along the loop; coming back to the start,
            // its yaw is taken to the nearest turn of the lap's end.
            let y = last_yaw + wrap(yaw[k] - last_yaw);
            let rot = (wrap(y - last_yaw).powi(2) + (pitch[k] - last_pitch).powi(2)).sqrt();
            if i > 0 && !pts[i - 1].cut {
                let prev = i - 1;
                let mean = 0.5 * (v[prev] + v[k]);
                let travel = len[prev] / mean.max(1.0);
                let turning = if stop { 0.0 } else { rot / o.turn_rate };
                t += travel.max(len[prev] / o.speed).max(turning);
            }
            if stop && i > 0 {
                // Arrive looking the old way, then turn in place.
                keys.push(CameraKey {
                    time: t,
                    position: p,
                    yaw: last_yaw,
                    pitch: last_pitch,
                });
                t += rot / o.turn_rate;
            }
            keys.push(CameraKey {
                time: t,
                position: p,
                yaw: y,
                pitch: pitch[k],
            });
            last_yaw = y;
            last_pitch = pitch[k];
        }
        keys
    }
}

/// A point of the camera's dense path.
#[derive(Clone, Copy, Debug)]
struct Pt {
    p: Vec3,
    /// The camera stops here (and turns in place).
    stop: bool,
    /// The chord leaving this point is a cut.
    cut: bool,
}

const ARC_STEPS: usize = 12;
/// A standing place closer than this many clearances to a brush is
/// cramped; taut walks keep this far from brushes where they can.
const ROOMY: f32 = 2.0;
/// The extra cost of a step per cramped end.
const CRAMPED_PENALTY: f32 = 0.5;
/// What a cut counts as in the visiting order, world units: more than any
/// walk, so that the order takes as few as it can.
const CUT_COST: f32 = 1e7;
/// What stepping through a teleporter counts as in a walk, world units.
const TELEPORT_COST: f32 = 128.0;
/// The highest drop off a ledge that the tour takes.
const MAX_DROP: f32 = 512.0;
/// Time step along a jump pad's arc, seconds.
const THROW_STEP: f32 = 0.05;

/// The largest corner radius at a spawn point.
const PINNED_RADIUS: f32 = 16.0;

fn bezier(p0: Vec3, c: Vec3, p2: Vec3, s: usize) -> Vec3 {
    let t = s as f32 / ARC_STEPS as f32;
    p0 * ((1.0 - t) * (1.0 - t)) + c * (2.0 * t * (1.0 - t)) + p2 * (t * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tour_walks_around_a_wall_between_two_spawn_points() {
        // A floor 1024 × 512; a wall across it from y = 0 to 400, leaving a
        // gap of 112 at the far side; a spawn point on either side.
        let wall = (Vec3::new(496.0, 0.0, 0.0), Vec3::new(528.0, 400.0, 256.0));
        let solid = crate::solid::tests::boxes(&[
            (Vec3::new(0.0, 0.0, -16.0), Vec3::new(1024.0, 512.0, 0.0)),
            wall,
        ]);
        let spawn = |x: f32| SpawnPoint {
            origin: [x, 100.0, 24.0],
            angle: 0.0,
        };
        let spawns = [spawn(256.0), spawn(768.0)];
        let o = TourOptions::default();
        let tour = plan(&solid, &spawns, &o).unwrap();
        assert_eq!(tour.visits, vec![0, 1]);
        assert!(tour.left_out.is_empty());
        assert_eq!(tour.cuts(), 0);
        let path = tour.camera_path(&solid);
        let pieces = path.pieces();
        assert_eq!(pieces.len(), 1);
        let lap = &pieces[0];
        // Around the wall through the gap, never into it, at eye height.
        assert!(lap.iter().any(|p| p.y > 400.0));
        for w in lap.windows(2) {
            assert!(
                solid.segment_clear(w[0], w[1], o.clearance * 0.5 - 0.01),
                "{w:?}"
            );
        }
        assert!(lap.iter().all(|p| (p.z - o.eye_height).abs() < 1e-3));
        // Both spawn points passed, within 8 units.
        for s in &spawns {
            let at = Vec3::from(s.origin).truncate();
            assert!(lap.iter().any(|p| p.truncate().distance(at) <= 8.0));
        }
        // The view never turns faster than the turn rate, at 60 fps.
        let poses = path.frames(60.0, (path.duration() * 60.0) as usize);
        for w in poses.windows(2) {
            let turn = wrap(w[1].yaw - w[0].yaw).abs();
            assert!(turn * 60.0 <= o.turn_rate * 1.01 + 1e-3, "{turn}");
        }
        // The lap is longer than the straight line there and back.
        assert!(
            path.length() > 2.0 * 512.0 + 2.0 * 300.0,
            "{}",
            path.length()
        );
    }

    #[test]
    fn sealed_rooms_are_joined_by_cuts_that_keep_the_view() {
        // The same floor with the wall all the way across: no walk joins
        // the two spawn points.
        let solid = crate::solid::tests::boxes(&[
            (Vec3::new(0.0, 0.0, -16.0), Vec3::new(1024.0, 512.0, 0.0)),
            (Vec3::new(496.0, 0.0, 0.0), Vec3::new(528.0, 512.0, 256.0)),
        ]);
        let spawn = |x: f32| SpawnPoint {
            origin: [x, 100.0, 24.0],
            angle: 0.0,
        };
        let o = TourOptions::default();
        let tour = plan(&solid, &[spawn(256.0), spawn(768.0)], &o).unwrap();
        assert_eq!(tour.cuts(), 2);
        let path = tour.camera_path(&solid);
        // Each side is walked (to its farthest place) before the cut.
        let pieces = path.pieces();
        assert!(pieces.len() >= 2);
        for piece in &pieces {
            let side = piece[0].x < 512.0;
            assert!(piece.iter().all(|p| (p.x < 512.0) == side), "{piece:?}");
            for w in piece.windows(2) {
                assert!(solid.segment_clear(w[0], w[1], o.clearance * 0.5 - 0.01));
            }
        }
        assert!(pieces.iter().filter(|p| p.len() > 10).count() >= 2);
        // A cut moves the camera, not its view.
        let poses = path.frames(60.0, (path.duration() * 60.0) as usize);
        for w in poses.windows(2) {
            assert!(wrap(w[1].yaw - w[0].yaw).abs() * 60.0 <= o.turn_rate * 1.01 + 1e-3);
        }
        assert!(
            poses
                .windows(2)
                .any(|w| w[0].position.distance(w[1].position) > 100.0)
        );
    }

    #[test]
    fn too_few_spawn_points_and_no_brushes_are_errors() {
        let s = SpawnPoint {
            origin: [0.0, 0.0, 24.0],
            angle: 0.0,
        };
        let o = TourOptions::default();
        assert_eq!(
            plan(&Solid::default(), &[s], &o),
            Err(TourError::TooFewSpawnPoints(1))
        );
        assert_eq!(
            plan(&Solid::default(), &[s, s], &o),
            Err(TourError::NoBrushes)
        );
        let bad = TourOptions {
            turn_rate: 0.0,
            ..o
        };
        assert!(matches!(
            plan(&Solid::default(), &[s, s], &bad),
            Err(TourError::Option(_))
        ));
    }

    #[test]
    fn one_spawn_point_named_places_or_none_still_give_a_tour() {
        // The room of the test above: one spawn point, then none, then an
        // intermission point and a flag instead.
        let solid = crate::solid::tests::boxes(&[
            (Vec3::new(0.0, 0.0, -16.0), Vec3::new(1024.0, 512.0, 0.0)),
            (Vec3::new(496.0, 0.0, 0.0), Vec3::new(528.0, 400.0, 256.0)),
        ]);
        let at = |x: f32, y: f32| SpawnPoint {
            origin: [x, y, 24.0],
            angle: 0.0,
        };
        let o = TourOptions::default();
        assert_eq!(
            plan(&solid, &[at(256.0, 100.0)], &o),
            Err(TourError::TooFewSpawnPoints(1))
        );
        for (spawns, named, from, visits) in [
            (vec![at(256.0, 100.0)], vec![], TourSource::OpenSpace, 1),
            (vec![], vec![], TourSource::OpenSpace, 0),
            (
                vec![at(256.0, 100.0)],
                vec![at(768.0, 100.0)],
                TourSource::OpenSpace,
                1,
            ),
            (
                vec![],
                (0..6)
                    .map(|k| at(100.0 + 160.0 * k as f32, 460.0))
                    .collect(),
                TourSource::Entities,
                0,
            ),
        ] {
            let tour = plan_any(&solid, &spawns, &named, &o).unwrap();
            assert_eq!(tour.made_from, from, "{spawns:?} {named:?}");
            assert_eq!(tour.visits.len(), visits);
            assert!(tour.stops >= 2 && tour.stops <= o.min_spawns.max(named.len()));
            // Stops on both sides of the wall, every leg walked.
            let lap = &tour.camera_path(&solid).pieces()[0];
            assert!(lap.iter().any(|p| p.x < 496.0) && lap.iter().any(|p| p.x > 528.0));
            assert_eq!(tour.cuts(), 0);
        }
        // With two spawn points, plan_any is plan.
        let two = [at(256.0, 100.0), at(768.0, 100.0)];
        assert_eq!(
            plan_any(&solid, &two, &[at(100.0, 460.0)], &o),
            plan(&solid, &two, &o)
        );
        // A floor too small to stand on: an error, not a panic.
        let tiny =
            crate::solid::tests::boxes(&[(Vec3::new(0.0, 0.0, -16.0), Vec3::new(8.0, 8.0, 0.0))]);
        assert!(matches!(
            plan_any(&tiny, &[], &[], &o),
            Err(TourError::NoOpenSpace(_))
        ));
    }

    #[test]
    fn wrap_is_into_half_open_range() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-5);
        assert!((wrap(-PI) - PI).abs() < 1e-5);
        assert!((wrap(0.5) - 0.5).abs() < 1e-6);
        assert!((wrap(-TAU + 0.5) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn two_opt_untangles_a_crossed_loop() {
        // Corners of a square, visited crosswise by nearest neighbour ties.
        let p = [
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(0.0, 10.0),
        ];
        let d = |a: usize, b: usize| p[a].distance(p[b]);
        let order = closed_order(&[0, 1, 2, 3], &d);
        let lap: f32 = (0..4).map(|k| d(order[k], order[(k + 1) % 4])).sum();
        assert!((lap - 40.0).abs() < 1e-3, "{order:?} {lap}");
    }

    #[test]
    fn pulled_taut_only_where_the_floor_stays() {
        let solid = Solid::default();
        let flat: Vec<Vec3> = (0..10)
            .map(|i| Vec3::new(i as f32 * 32.0, 0.0, 50.0))
            .collect();
        assert_eq!(pull_taut(&solid, &flat, &[12.0]), vec![flat[0], flat[9]]);
        // A dip of 40 units in the middle: the walk keeps to it.
        let mut dip = flat.clone();
        dip[5].z = 10.0;
        let t = pull_taut(&solid, &dip, &[24.0, 12.0]);
        assert!(t.contains(&dip[5]), "{t:?}");
    }
}
