//! The built-in scene's geometry: a grid of rooms joined by corridors, as
//! axis-aligned quads, with the boxes of space (cells) they bound and the
//! lights that hang in them.

use glam::{Vec2, Vec3};

use super::hash;
use super::textures::{T_BRICK, T_CRATE, T_PANEL, T_PLASTER, T_STONE, T_TILES};

pub(super) const ROOM: f32 = 512.0;
pub(super) const ROOM_H: f32 = 256.0;
pub(super) const SPACING: f32 = 768.0;
pub(super) const CORRIDOR_W: f32 = 128.0;
pub(super) const CORRIDOR_H: f32 = 160.0;
pub(super) const EYE: f32 = 50.0;

/// An axis-aligned rectangle facing along `axis` (0 = x, 1 = y, 2 = z).
#[derive(Clone, Copy, Debug)]
pub(super) struct Quad {
    pub(super) axis: usize,
    pub(super) coord: f32,
    /// +1 or -1: the side the quad faces.
    pub(super) facing: f32,
    /// Bounds on the other two axes, in axis order.
    pub(super) lo: Vec2,
    pub(super) hi: Vec2,
    pub(super) texture: u32,
    pub(super) cell: usize,
}

impl Quad {
    pub(super) fn others(&self) -> (usize, usize) {
        match self.axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        }
    }

    pub(super) fn normal(&self) -> Vec3 {
        let mut n = Vec3::ZERO;
        n[self.axis] = self.facing;
        n
    }

    /// Whether the open segment a→b crosses the quad.
    pub(super) fn blocks(&self, a: Vec3, b: Vec3) -> bool {
        let (da, db) = (a[self.axis] - self.coord, b[self.axis] - self.coord);
        if da * db >= 0.0 {
            return false;
        }
        let t = da / (da - db);
        let q = a + (b - a) * t;
        let (i, j) = self.others();
        q[i] > self.lo.x && q[i] < self.hi.x && q[j] > self.lo.y && q[j] < self.hi.y
    }

    /// Texture axes (unit): `u` to the right of a viewer facing the quad,
    /// `v` down on walls.
    pub(super) fn texture_axes(&self) -> (Vec3, Vec3) {
        let n = self.normal();
        if self.axis == 2 {
            (Vec3::X, if self.facing > 0.0 { Vec3::Y } else { -Vec3::Y })
        } else {
            ((-n).cross(Vec3::Z), -Vec3::Z)
        }
    }

    pub(super) fn corners(&self) -> [Vec3; 4] {
        let (i, j) = self.others();
        let p = |x: f32, y: f32| {
            let mut v = Vec3::ZERO;
            v[self.axis] = self.coord;
            v[i] = x;
            v[j] = y;
            v
        };
        let c = [
            p(self.lo.x, self.lo.y),
            p(self.hi.x, self.lo.y),
            p(self.hi.x, self.hi.y),
            p(self.lo.x, self.hi.y),
        ];
        let n = (c[1] - c[0]).cross(c[2] - c[1]);
        if n.dot(self.normal()) > 0.0 {
            c
        } else {
            [c[0], c[3], c[2], c[1]]
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Light {
    pub(super) origin: Vec3,
    pub(super) color: Vec3,
    pub(super) radius: f32,
}

/// A box of space: a room or a corridor.
#[derive(Clone, Copy, Debug)]
pub(super) struct Cell {
    pub(super) mins: Vec3,
    pub(super) maxs: Vec3,
}

pub(super) struct Builder {
    pub(super) quads: Vec<Quad>,
    pub(super) cells: Vec<Cell>,
    pub(super) lights: Vec<Light>,
}

/// A wall for [`Builder::wall`]: the plane `axis = coord` (the wall's
/// normal axis), facing `facing`, spanning `span` on the horizontal axis and
/// `[0, height]` in height, with door openings `[d0, d1] × [0, dh]`.
pub(super) struct Wall<'a> {
    pub(super) axis: usize,
    pub(super) coord: f32,
    pub(super) facing: f32,
    pub(super) span: (f32, f32),
    pub(super) height: f32,
    pub(super) doors: &'a [(f32, f32, f32)],
    pub(super) texture: u32,
    pub(super) cell: usize,
}

impl Builder {
    /// Adds `q` unless it is thinner than half a unit either way.
    pub(super) fn quad(&mut self, q: Quad) {
        if q.hi.x - q.lo.x > 0.5 && q.hi.y - q.lo.y > 0.5 {
            self.quads.push(q);
        }
    }

    /// The six faces of a solid box seen from outside (bottom omitted).
    pub(super) fn solid_box(&mut self, mins: Vec3, maxs: Vec3, texture: u32, cell: usize) {
        let face = |axis: usize, coord: f32, facing: f32, lo: Vec2, hi: Vec2| Quad {
            axis,
            coord,
            facing,
            lo,
            hi,
            texture,
            cell,
        };
        for axis in 0..2 {
            let (i, j) = if axis == 0 { (1, 2) } else { (0, 2) };
            let lo = Vec2::new(mins[i], mins[j]);
            let hi = Vec2::new(maxs[i], maxs[j]);
            self.quad(face(axis, mins[axis], -1.0, lo, hi));
            self.quad(face(axis, maxs[axis], 1.0, lo, hi));
        }
        self.quad(face(2, maxs.z, 1.0, mins.truncate(), maxs.truncate()));
    }

    /// A wall's quads: beside and above each door, then to the wall's end.
    pub(super) fn wall(&mut self, w: Wall<'_>) {
        let mut part = |lo: Vec2, hi: Vec2| {
            self.quad(Quad {
                axis: w.axis,
                coord: w.coord,
                facing: w.facing,
                lo,
                hi,
                texture: w.texture,
                cell: w.cell,
            })
        };
        let (a0, a1) = w.span;
        let h = w.height;
        let mut x = a0;
        let mut doors = w.doors.to_vec();
        doors.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (d0, d1, dh) in doors {
            // Beside the door, then above it.
            part(Vec2::new(x, 0.0), Vec2::new(d0, h));
            part(Vec2::new(d0, dh), Vec2::new(d1, h));
            x = d1;
        }
        part(Vec2::new(x, 0.0), Vec2::new(a1, h));
    }
}

pub(super) struct Layout {
    pub(super) nx: u32,
    pub(super) ny: u32,
    /// Connected room pairs ((i, j), (i', j')).
    pub(super) links: Vec<((u32, u32), (u32, u32))>,
    /// The camera's loop over rooms.
    pub(super) tour: Vec<(u32, u32)>,
}

pub(super) fn layout(nx: u32, ny: u32) -> Layout {
    // A Hamiltonian cycle (nx even): row 0 left to right, a serpentine over
    // columns nx-1..1 in rows 1.., then down column 0.
    let mut tour: Vec<(u32, u32)> = (0..nx).map(|i| (i, 0)).collect();
    for (k, i) in (1..nx).rev().enumerate() {
        let rows: Vec<u32> = if k % 2 == 0 {
            (1..ny).collect()
        } else {
            (1..ny).rev().collect()
        };
        tour.extend(rows.into_iter().map(|j| (i, j)));
    }
    tour.extend((1..ny).rev().map(|j| (0, j)));
    let mut links: Vec<((u32, u32), (u32, u32))> = Vec::new();
    let mut add = |a: (u32, u32), b: (u32, u32)| {
        let (a, b) = if a < b { (a, b) } else { (b, a) };
        if !links.contains(&(a, b)) {
            links.push((a, b));
        }
    };
    for k in 0..tour.len() {
        add(tour[k], tour[(k + 1) % tour.len()]);
    }
    for j in 0..ny {
        for i in 0..nx - 1 {
            add((i, j), (i + 1, j));
        }
    }
    Layout {
        nx,
        ny,
        links,
        tour,
    }
}

pub(super) fn room_origin(i: u32, j: u32) -> Vec3 {
    Vec3::new(i as f32 * SPACING, j as f32 * SPACING, 0.0)
}

pub(super) fn room_centre(i: u32, j: u32) -> Vec3 {
    room_origin(i, j) + Vec3::new(ROOM / 2.0, ROOM / 2.0, 0.0)
}

/// The whole scene: every room (row by row), then every corridor, in the
/// order of [`Layout::links`].
pub(super) fn build(l: &Layout) -> Builder {
    let mut b = Builder {
        quads: Vec::new(),
        cells: Vec::new(),
        lights: Vec::new(),
    };
    for j in 0..l.ny {
        for i in 0..l.nx {
            build_room(&mut b, l, i, j);
        }
    }
    for &link in &l.links {
        build_corridor(&mut b, link);
    }
    b
}

/// Room `(i, j)`: its cell, floor, ceiling and walls (with a door towards
/// each linked neighbour), pillars, a crate and two lights.
fn build_room(b: &mut Builder, l: &Layout, i: u32, j: u32) {
    let door0 = (ROOM - CORRIDOR_W) / 2.0;
    let door1 = door0 + CORRIDOR_W;
    let cell = b.cells.len();
    let o = room_origin(i, j);
    b.cells.push(Cell {
        mins: o,
        maxs: o + Vec3::new(ROOM, ROOM, ROOM_H),
    });
    let linked = |di: i32, dj: i32| {
        let (ni, nj) = (i as i32 + di, j as i32 + dj);
        if ni < 0 || nj < 0 {
            return false;
        }
        let (a, c) = ((i, j), (ni as u32, nj as u32));
        let key = if a < c { (a, c) } else { (c, a) };
        l.links.contains(&key)
    };
    let door = |on: bool, base: f32| {
        if on {
            vec![(base + door0, base + door1, CORRIDOR_H)]
        } else {
            vec![]
        }
    };
    // floor, ceiling
    for (z, facing, texture) in [(0.0, 1.0, T_TILES), (ROOM_H, -1.0, T_PLASTER)] {
        b.quad(Quad {
            axis: 2,
            coord: z,
            facing,
            lo: o.truncate(),
            hi: o.truncate() + Vec2::splat(ROOM),
            texture,
            cell,
        });
    }
    // walls: west (x = o.x, faces +x), east, south (y = o.y, faces +y), north
    for (axis, coord, facing, a0, (di, dj)) in [
        (0, o.x, 1.0, o.y, (-1, 0)),
        (0, o.x + ROOM, -1.0, o.y, (1, 0)),
        (1, o.y, 1.0, o.x, (0, -1)),
        (1, o.y + ROOM, -1.0, o.x, (0, 1)),
    ] {
        b.wall(Wall {
            axis,
            coord,
            facing,
            span: (a0, a0 + ROOM),
            height: ROOM_H,
            doors: &door(linked(di, dj), a0),
            texture: T_BRICK,
            cell,
        });
    }
    room_contents(b, i, j, o, cell);
}

/// What stands in room `(i, j)` at `o`: pillars at the quarter points, a
/// crate in a corner, and two lights, warm and cool, varied by room.
fn room_contents(b: &mut Builder, i: u32, j: u32, o: Vec3, cell: usize) {
    for (px, py) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
        let c = o + Vec3::new(ROOM * px, ROOM * py, 0.0);
        b.solid_box(
            c - Vec3::new(24.0, 24.0, 0.0),
            c + Vec3::new(24.0, 24.0, ROOM_H),
            T_STONE,
            cell,
        );
    }
    let corner = match (i + j) % 4 {
        0 => (0.88, 0.88),
        1 => (0.12, 0.88),
        2 => (0.12, 0.12),
        _ => (0.88, 0.12),
    };
    let c = o + Vec3::new(ROOM * corner.0, ROOM * corner.1, 0.0);
    b.solid_box(
        c - Vec3::new(32.0, 32.0, 0.0),
        c + Vec3::new(32.0, 32.0, 64.0),
        T_CRATE,
        cell,
    );
    let tint = hash(i, j, 99);
    b.lights.push(Light {
        origin: o + Vec3::new(ROOM * 0.5, ROOM * 0.3, ROOM_H - 40.0),
        color: Vec3::new(1.0, 0.85 + 0.1 * tint, 0.6),
        radius: 560.0,
    });
    b.lights.push(Light {
        origin: o + Vec3::new(ROOM * 0.4, ROOM * 0.72, ROOM_H - 56.0),
        color: Vec3::new(0.55, 0.7, 1.0 - 0.2 * tint),
        radius: 480.0,
    });
}

/// The corridor between two linked rooms: its cell, floor, ceiling, side
/// walls and light.
fn build_corridor(b: &mut Builder, ((i0, j0), (i1, j1)): ((u32, u32), (u32, u32))) {
    let cell = b.cells.len();
    let a = room_origin(i0, j0);
    let door0 = (ROOM - CORRIDOR_W) / 2.0;
    // The corridor runs along x (between the rooms' east and west walls)
    // or along y; its side walls face across it.
    let (x0, x1, y0, y1, wall_axis, walls, along) = if j0 == j1 {
        let (x0, x1) = (a.x + ROOM, room_origin(i1, j1).x);
        let (y0, y1) = (a.y + door0, a.y + door0 + CORRIDOR_W);
        (x0, x1, y0, y1, 1, (y0, y1), (x0, x1))
    } else {
        let (y0, y1) = (a.y + ROOM, room_origin(i1, j1).y);
        let (x0, x1) = (a.x + door0, a.x + door0 + CORRIDOR_W);
        (x0, x1, y0, y1, 0, (x0, x1), (y0, y1))
    };
    b.cells.push(Cell {
        mins: Vec3::new(x0, y0, 0.0),
        maxs: Vec3::new(x1, y1, CORRIDOR_H),
    });
    let panel = |axis: usize, coord: f32, facing: f32, lo: Vec2, hi: Vec2| Quad {
        axis,
        coord,
        facing,
        lo,
        hi,
        texture: T_PANEL,
        cell,
    };
    for (z, facing) in [(0.0, 1.0), (CORRIDOR_H, -1.0)] {
        b.quad(panel(2, z, facing, Vec2::new(x0, y0), Vec2::new(x1, y1)));
    }
    for (w, facing) in [(walls.0, 1.0), (walls.1, -1.0)] {
        let (lo, hi) = (Vec2::new(along.0, 0.0), Vec2::new(along.1, CORRIDOR_H));
        b.quad(panel(wall_axis, w, facing, lo, hi));
    }
    b.lights.push(Light {
        origin: Vec3::new((x0 + x1) / 2.0, (y0 + y1) / 2.0, CORRIDOR_H - 24.0),
        color: Vec3::new(0.9, 1.0, 0.8),
        radius: 300.0,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_a_cycle_through_every_room() {
        let l = layout(4, 3);
        assert_eq!(l.tour.len(), 12);
        let mut seen = l.tour.clone();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 12);
        for k in 0..l.tour.len() {
            let (a, b) = (l.tour[k], l.tour[(k + 1) % 12]);
            assert_eq!(a.0.abs_diff(b.0) + a.1.abs_diff(b.1), 1, "{a:?} {b:?}");
        }
    }

    #[test]
    fn quad_winding_matches_normal() {
        let q = Quad {
            axis: 0,
            coord: 5.0,
            facing: -1.0,
            lo: Vec2::ZERO,
            hi: Vec2::ONE * 10.0,
            texture: 0,
            cell: 0,
        };
        let c = q.corners();
        assert!((c[1] - c[0]).cross(c[2] - c[1]).normalize().dot(q.normal()) > 0.99);
        assert!(q.blocks(Vec3::new(0.0, 5.0, 5.0), Vec3::new(10.0, 5.0, 5.0)));
        assert!(!q.blocks(Vec3::new(0.0, 15.0, 5.0), Vec3::new(10.0, 15.0, 5.0)));
    }
}
