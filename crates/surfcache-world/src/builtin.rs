//! The built-in scene: rooms and corridors, made from nothing.
//!
//! A grid of `rooms_x × rooms_y` rooms (512 × 512 × 256 units) joined by
//! corridors (128 wide, 160 high, 256 long), each room with four pillars and
//! a crate, lit by point lights (two per room, one per corridor). Every
//! surface is an axis-aligned rectangle ("quad"), textured in world
//! coordinates at one density, so textures run on seamlessly across
//! pieces. Six procedural textures, four of them not powers of two.
//!
//! Light is baked by ray casting: each illumination sample is lit by each
//! light within its radius whose segment to the sample crosses no quad
//! (hard shadows from pillars, crates and walls). Samples are computed in
//! parallel with rayon; the result depends on nothing but the options.
//!
//! Visibility: each room and corridor is a leaf (and a cluster) of a kd
//! tree whose planes separate them; the PVS is found by casting 48 rays
//! between random points of every pair of cells (a pair is visible when one
//! ray gets through). This is a sampled PVS, not a proof, but the grid's
//! lines of sight through doors are wide and are found.

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use surfcache_texels::{IlluminationMap, LightSample, Texture, light_grid_size};

use crate::bsp::BspVisibility;
use crate::camera::{CameraPath, PathOptions};
use crate::entities::SpawnPoint;
use crate::illumination::LIGHT_RATIO;
use crate::prepare::{self, Affine, Face, PVert};
use crate::scene::{
    Child, Piece, Plane, Scene, SceneTexture, TextureId, VisLeaf, VisNode, Visibility,
};
use crate::solid::Solid;

const ROOM: f32 = 512.0;
const ROOM_H: f32 = 256.0;
const SPACING: f32 = 768.0;
const CORRIDOR_W: f32 = 128.0;
const CORRIDOR_H: f32 = 160.0;
const EYE: f32 = 50.0;

/// Options of the built-in scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuiltinOptions {
    /// Rooms along `x` (even, at least 2, so that the camera's loop exists).
    ///
    /// Default value: 4.
    pub rooms_x: u32,
    /// Rooms along `y` (at least 2).
    ///
    /// Default value: 3.
    pub rooms_y: u32,
    /// Texels per world unit on every surface.
    ///
    /// Default value: 2 (the median of the OpenArena maps).
    pub density: f32,
}

impl Default for BuiltinOptions {
    fn default() -> Self {
        BuiltinOptions {
            rooms_x: 4,
            rooms_y: 3,
            density: 2.0,
        }
    }
}

/// An axis-aligned rectangle facing along `axis` (0 = x, 1 = y, 2 = z).
#[derive(Clone, Copy, Debug)]
struct Quad {
    axis: usize,
    coord: f32,
    /// +1 or -1: the side the quad faces.
    facing: f32,
    /// Bounds on the other two axes, in axis order.
    lo: Vec2,
    hi: Vec2,
    texture: u32,
    cell: usize,
}

impl Quad {
    fn others(&self) -> (usize, usize) {
        match self.axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        }
    }

    fn normal(&self) -> Vec3 {
        let mut n = Vec3::ZERO;
        n[self.axis] = self.facing;
        n
    }

    /// Whether the open segment a→b crosses the quad.
    fn blocks(&self, a: Vec3, b: Vec3) -> bool {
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
    fn texture_axes(&self) -> (Vec3, Vec3) {
        let n = self.normal();
        if self.axis == 2 {
            (Vec3::X, if self.facing > 0.0 { Vec3::Y } else { -Vec3::Y })
        } else {
            ((-n).cross(Vec3::Z), -Vec3::Z)
        }
    }

    fn corners(&self) -> [Vec3; 4] {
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
struct Light {
    origin: Vec3,
    color: Vec3,
    radius: f32,
}

/// A box of space: a room or a corridor.
#[derive(Clone, Copy, Debug)]
struct Cell {
    mins: Vec3,
    maxs: Vec3,
}

struct Builder {
    quads: Vec<Quad>,
    cells: Vec<Cell>,
    lights: Vec<Light>,
}

impl Builder {
    #[allow(clippy::too_many_arguments)]
    fn quad(
        &mut self,
        axis: usize,
        coord: f32,
        facing: f32,
        lo: Vec2,
        hi: Vec2,
        texture: u32,
        cell: usize,
    ) {
        if hi.x - lo.x > 0.5 && hi.y - lo.y > 0.5 {
            self.quads.push(Quad {
                axis,
                coord,
                facing,
                lo,
                hi,
                texture,
                cell,
            });
        }
    }

    /// The six faces of a solid box seen from outside (bottom omitted).
    fn solid_box(&mut self, mins: Vec3, maxs: Vec3, texture: u32, cell: usize) {
        for axis in 0..2 {
            let (i, j) = if axis == 0 { (1, 2) } else { (0, 2) };
            let lo = Vec2::new(mins[i], mins[j]);
            let hi = Vec2::new(maxs[i], maxs[j]);
            self.quad(axis, mins[axis], -1.0, lo, hi, texture, cell);
            self.quad(axis, maxs[axis], 1.0, lo, hi, texture, cell);
        }
        self.quad(
            2,
            maxs.z,
            1.0,
            mins.truncate(),
            maxs.truncate(),
            texture,
            cell,
        );
    }

    /// A wall along `axis` (the wall's normal axis) spanning `[a0, a1]` on
    /// the horizontal axis and `[0, h]` in height, with optional door
    /// openings `[d0, d1] × [0, dh]`.
    #[allow(clippy::too_many_arguments)]
    fn wall(
        &mut self,
        axis: usize,
        coord: f32,
        facing: f32,
        a0: f32,
        a1: f32,
        h: f32,
        doors: &[(f32, f32, f32)],
        texture: u32,
        cell: usize,
    ) {
        let mut x = a0;
        let mut doors = doors.to_vec();
        doors.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (d0, d1, dh) in doors {
            self.quad(
                axis,
                coord,
                facing,
                Vec2::new(x, 0.0),
                Vec2::new(d0, h),
                texture,
                cell,
            );
            self.quad(
                axis,
                coord,
                facing,
                Vec2::new(d0, dh),
                Vec2::new(d1, h),
                texture,
                cell,
            );
            x = d1;
        }
        self.quad(
            axis,
            coord,
            facing,
            Vec2::new(x, 0.0),
            Vec2::new(a1, h),
            texture,
            cell,
        );
    }
}

/// Deterministic hash noise in 0..1.
fn hash(x: u32, y: u32, seed: u32) -> f32 {
    let mut h =
        x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xffff) as f32 / 65535.0
}

fn shade(c: [f32; 3], k: f32) -> [u8; 3] {
    c.map(|x| (x * k).clamp(0.0, 255.0) as u8)
}

/// The six procedural textures: (name, texture).
fn textures() -> Vec<(String, Texture)> {
    let make = |w: u32, h: u32, f: &dyn Fn(u32, u32) -> [u8; 3]| {
        Texture::from_fn(w, h, f).expect("sizes are within limits")
    };
    vec![
        // Bricks, 192 x 96: 4 courses of 24, bricks 48 long, offset every other course.
        (
            "builtin/brick".into(),
            make(192, 96, &|x, y| {
                let course = y / 24;
                let xo = x + if course % 2 == 1 { 24 } else { 0 };
                let mortar = y % 24 < 2 || xo % 48 < 2;
                let n = hash(xo / 48, course, 1) * 0.25 + hash(x, y, 2) * 0.15;
                if mortar {
                    shade([190.0, 185.0, 170.0], 0.8 + n)
                } else {
                    shade([150.0, 70.0, 50.0], 0.75 + n)
                }
            }),
        ),
        // Floor tiles, 128 x 128: 2 x 2 tiles with grout.
        (
            "builtin/tiles".into(),
            make(128, 128, &|x, y| {
                let grout = x % 64 < 2 || y % 64 < 2;
                let n = hash(x / 64, y / 64, 3) * 0.2 + hash(x, y, 4) * 0.1;
                if grout {
                    shade([60.0, 60.0, 60.0], 1.0)
                } else {
                    shade([170.0, 165.0, 150.0], 0.8 + n)
                }
            }),
        ),
        // Ceiling plaster, 100 x 100 (not a power of two), soft noise.
        (
            "builtin/plaster".into(),
            make(100, 100, &|x, y| {
                let n = hash(x / 4, y / 4, 5) * 0.15 + hash(x, y, 6) * 0.1;
                shade([200.0, 200.0, 195.0], 0.8 + n)
            }),
        ),
        // Corridor panels, 96 x 160 (not a power of two): riveted plates.
        (
            "builtin/panel".into(),
            make(96, 160, &|x, y| {
                let seam = x % 48 < 2 || y % 80 < 2;
                let rivet = (x % 48).abs_diff(6) < 2 && (y % 20).abs_diff(10) < 2;
                let n = hash(x / 48, y / 80, 7) * 0.2 + hash(x, y, 8) * 0.08;
                if seam {
                    shade([40.0, 45.0, 50.0], 1.0)
                } else if rivet {
                    shade([200.0, 205.0, 210.0], 1.0)
                } else {
                    shade([110.0, 120.0, 135.0], 0.8 + n)
                }
            }),
        ),
        // Pillar stone, 64 x 256: vertical grain.
        (
            "builtin/stone".into(),
            make(64, 256, &|x, y| {
                let n = hash(x / 2, y / 16, 9) * 0.3 + hash(x, y, 10) * 0.1;
                shade([120.0, 115.0, 105.0], 0.7 + n)
            }),
        ),
        // Crate wood, 80 x 80 (not a power of two): planks and a frame.
        (
            "builtin/crate".into(),
            make(80, 80, &|x, y| {
                let frame = !(8..72).contains(&x) || !(8..72).contains(&y);
                let gap = y % 16 == 0;
                let n = hash(x / 3, y / 16, 11) * 0.2 + hash(x, y, 12) * 0.1;
                if frame {
                    shade([90.0, 60.0, 30.0], 0.8 + n)
                } else if gap {
                    shade([40.0, 25.0, 10.0], 1.0)
                } else {
                    shade([160.0, 115.0, 60.0], 0.8 + n)
                }
            }),
        ),
    ]
}

const T_BRICK: u32 = 0;
const T_TILES: u32 = 1;
const T_PLASTER: u32 = 2;
const T_PANEL: u32 = 3;
const T_STONE: u32 = 4;
const T_CRATE: u32 = 5;

struct Layout {
    nx: u32,
    ny: u32,
    /// Connected room pairs ((i, j), (i', j')).
    links: Vec<((u32, u32), (u32, u32))>,
    /// The camera's loop over rooms.
    tour: Vec<(u32, u32)>,
}

fn layout(nx: u32, ny: u32) -> Layout {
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

fn room_origin(i: u32, j: u32) -> Vec3 {
    Vec3::new(i as f32 * SPACING, j as f32 * SPACING, 0.0)
}

fn room_centre(i: u32, j: u32) -> Vec3 {
    room_origin(i, j) + Vec3::new(ROOM / 2.0, ROOM / 2.0, 0.0)
}

fn build(l: &Layout) -> Builder {
    let mut b = Builder {
        quads: Vec::new(),
        cells: Vec::new(),
        lights: Vec::new(),
    };
    let door0 = (ROOM - CORRIDOR_W) / 2.0;
    let door1 = door0 + CORRIDOR_W;
    for j in 0..l.ny {
        for i in 0..l.nx {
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
            b.quad(
                2,
                0.0,
                1.0,
                o.truncate(),
                o.truncate() + Vec2::splat(ROOM),
                T_TILES,
                cell,
            );
            b.quad(
                2,
                ROOM_H,
                -1.0,
                o.truncate(),
                o.truncate() + Vec2::splat(ROOM),
                T_PLASTER,
                cell,
            );
            // walls: west (x = o.x, faces +x), east, south (y = o.y, faces +y), north
            b.wall(
                0,
                o.x,
                1.0,
                o.y,
                o.y + ROOM,
                ROOM_H,
                &door(linked(-1, 0), o.y),
                T_BRICK,
                cell,
            );
            b.wall(
                0,
                o.x + ROOM,
                -1.0,
                o.y,
                o.y + ROOM,
                ROOM_H,
                &door(linked(1, 0), o.y),
                T_BRICK,
                cell,
            );
            b.wall(
                1,
                o.y,
                1.0,
                o.x,
                o.x + ROOM,
                ROOM_H,
                &door(linked(0, -1), o.x),
                T_BRICK,
                cell,
            );
            b.wall(
                1,
                o.y + ROOM,
                -1.0,
                o.x,
                o.x + ROOM,
                ROOM_H,
                &door(linked(0, 1), o.x),
                T_BRICK,
                cell,
            );
            // pillars at the quarter points, a crate in a corner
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
            // two lights, warm and cool, varied by room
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
    }
    for &((i0, j0), (i1, j1)) in &l.links {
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
        for (z, facing) in [(0.0, 1.0), (CORRIDOR_H, -1.0)] {
            b.quad(
                2,
                z,
                facing,
                Vec2::new(x0, y0),
                Vec2::new(x1, y1),
                T_PANEL,
                cell,
            );
        }
        for (w, facing) in [(walls.0, 1.0), (walls.1, -1.0)] {
            b.quad(
                wall_axis,
                w,
                facing,
                Vec2::new(along.0, 0.0),
                Vec2::new(along.1, CORRIDOR_H),
                T_PANEL,
                cell,
            );
        }
        b.lights.push(Light {
            origin: Vec3::new((x0 + x1) / 2.0, (y0 + y1) / 2.0, CORRIDOR_H - 24.0),
            color: Vec3::new(0.9, 1.0, 0.8),
            radius: 300.0,
        });
    }
    b
}

/// The light factor at `p` on a surface facing `n`.
fn light_at(p: Vec3, n: Vec3, lights: &[(Light, Vec<usize>)], quads: &[Quad], skip: usize) -> Vec3 {
    let mut c = Vec3::splat(0.08);
    let from = p + n * 0.5;
    for (l, near) in lights {
        let d = l.origin - from;
        let dist = d.length();
        if dist >= l.radius || dist < 1e-3 {
            continue;
        }
        let ndotl = n.dot(d) / dist;
        if ndotl <= 0.0 {
            continue;
        }
        if near
            .iter()
            .any(|&q| q != skip && quads[q].blocks(from, l.origin))
        {
            continue;
        }
        let fall = 1.0 - dist / l.radius;
        c += l.color * (1.9 * ndotl * fall * fall);
    }
    c
}

/// The built-in scene and its scripted camera path.
pub fn builtin_scene(options: &BuiltinOptions) -> (Scene, CameraPath) {
    let nx = options.rooms_x.max(2).next_multiple_of(2);
    let ny = options.rooms_y.max(2);
    let d = options.density.clamp(0.125, 16.0);
    let l = layout(nx, ny);
    let b = build(&l);

    // Pieces, quad by quad.
    struct Made {
        piece: Piece,
        quad: usize,
    }
    let mut made: Vec<Made> = Vec::new();
    for (qi, q) in b.quads.iter().enumerate() {
        let (ru, rv) = q.texture_axes();
        let map = Affine {
            gu: (ru * d).as_dvec3(),
            ou: 0.0,
            gv: (rv * d).as_dvec3(),
            ov: 0.0,
        };
        let verts: Vec<PVert> = q
            .corners()
            .iter()
            .map(|&c| PVert {
                pos: c.as_dvec3(),
                uv: map.apply(c.as_dvec3()),
                lm: glam::DVec2::ZERO,
                rgb: glam::DVec3::ZERO,
            })
            .collect();
        let n = q.normal();
        let face = Face {
            verts,
            normal: n.as_dvec3(),
            dist: f64::from(q.coord * q.facing),
            map,
        };
        let plane = Plane {
            normal: n,
            dist: q.coord * q.facing,
        };
        for g in prepare::split_face(&face) {
            made.push(Made {
                piece: Piece {
                    texture: TextureId(q.texture),
                    polygon: prepare::positions(&g.verts),
                    texel_map: map.to_texel_map(),
                    rect: g.rect,
                    density: d,
                    plane,
                    two_sided: false,
                    surface: u32::MAX,
                },
                quad: qi,
            });
        }
    }

    // Lights with the quads near enough to shadow them.
    let lights: Vec<(Light, Vec<usize>)> = b
        .lights
        .iter()
        .map(|l| {
            let near = b
                .quads
                .iter()
                .enumerate()
                .filter(|(_, q)| {
                    let (i, j) = q.others();
                    (q.coord - l.origin[q.axis]).abs() < l.radius
                        && l.origin[i] > q.lo.x - l.radius
                        && l.origin[i] < q.hi.x + l.radius
                        && l.origin[j] > q.lo.y - l.radius
                        && l.origin[j] < q.hi.y + l.radius
                })
                .map(|(k, _)| k)
                .collect();
            (*l, near)
        })
        .collect();

    let illumination: Vec<IlluminationMap> = made
        .par_iter()
        .map(|m| {
            let q = &b.quads[m.quad];
            let (ru, rv) = q.texture_axes();
            let n = q.normal();
            let (i, j) = q.others();
            let rect = m.piece.rect;
            let (w, h) = light_grid_size(rect.width, rect.height, LIGHT_RATIO);
            let mut samples = Vec::with_capacity((w * h) as usize);
            for sj in 0..h {
                for si in 0..w {
                    let u = (rect.u0 + (si * LIGHT_RATIO) as i32) as f32 / d;
                    let v = (rect.v0 + (sj * LIGHT_RATIO) as i32) as f32 / d;
                    let mut p = ru * u + rv * v;
                    p[q.axis] = q.coord;
                    p[i] = p[i].clamp(q.lo.x + 0.5, q.hi.x - 0.5);
                    p[j] = p[j].clamp(q.lo.y + 0.5, q.hi.y - 0.5);
                    let c = light_at(p, n, &lights, &b.quads, m.quad);
                    samples.push(LightSample::from_rgb_f32(c.x, c.y, c.z));
                }
            }
            IlluminationMap::new(w, h, samples).expect("grid sized for a piece")
        })
        .collect();

    let pieces: Vec<Piece> = made.iter().map(|m| m.piece.clone()).collect();
    let piece_cells: Vec<usize> = made.iter().map(|m| b.quads[m.quad].cell).collect();
    let visibility = visibility(&b, &piece_cells);
    let (mins, maxs) = crate::load::bounds(&pieces);

    let spawn_points: Vec<SpawnPoint> = l
        .tour
        .iter()
        .map(|&(i, j)| SpawnPoint {
            origin: (room_centre(i, j) + Vec3::Z * (EYE - 26.0)).to_array(),
            angle: 0.0,
        })
        .collect();
    let mut waypoints = Vec::new();
    for k in 0..l.tour.len() {
        let a = room_centre(l.tour[k].0, l.tour[k].1) + Vec3::Z * EYE;
        let n = l.tour[(k + 1) % l.tour.len()];
        let c = room_centre(n.0, n.1) + Vec3::Z * EYE;
        waypoints.push(a);
        // Through the middle of the corridor, so the spline keeps to it.
        waypoints.push(a.lerp(c, 0.35));
        waypoints.push(a.lerp(c, 0.65));
    }
    let path = CameraPath::through(
        &waypoints,
        PathOptions {
            eye_height: 0.0,
            ..PathOptions::default()
        },
    )
    .expect("the tour has at least four rooms");

    let textures = textures()
        .into_iter()
        .map(|(name, texture)| SceneTexture {
            name,
            texture,
            found: true,
        })
        .collect();
    (
        Scene {
            name: "builtin".into(),
            textures,
            pieces,
            illumination,
            visibility,
            spawn_points,
            sky: None,
            solid: Solid::default(),
            mins,
            maxs,
        },
        path,
    )
}

fn visibility(b: &Builder, piece_cells: &[usize]) -> Visibility {
    let n = b.cells.len();
    // kd tree over the cells.
    let mut nodes: Vec<VisNode> = Vec::new();
    fn split(cells: &[Cell], set: Vec<usize>, nodes: &mut Vec<VisNode>) -> Child {
        if set.len() == 1 {
            return Child::Leaf(set[0] as u32);
        }
        let mut best: Option<(usize, f32, usize)> = None;
        for axis in 0..3 {
            for &c in &set {
                let x = cells[c].maxs[axis];
                let front = set.iter().filter(|&&k| cells[k].mins[axis] >= x).count();
                let back = set.iter().filter(|&&k| cells[k].maxs[axis] <= x).count();
                if front + back == set.len() && front > 0 && back > 0 {
                    let balance = front.abs_diff(back);
                    if best.is_none_or(|(_, _, b)| balance < b) {
                        best = Some((axis, x, balance));
                    }
                }
            }
        }
        let Some((axis, x, _)) = best else {
            return Child::Leaf(set[0] as u32);
        };
        let (front, back): (Vec<usize>, Vec<usize>) =
            set.iter().partition(|&&k| cells[k].mins[axis] >= x);
        let index = nodes.len();
        let mut normal = Vec3::ZERO;
        normal[axis] = 1.0;
        nodes.push(VisNode {
            plane: Plane { normal, dist: x },
            children: [Child::Leaf(0), Child::Leaf(0)],
        });
        let f = split(cells, front, nodes);
        let bk = split(cells, back, nodes);
        nodes[index].children = [f, bk];
        Child::Node(index as u32)
    }
    let root = split(&b.cells, (0..n).collect(), &mut nodes);
    if let Child::Leaf(_) = root {
        nodes.clear();
    }

    let mut per_cell: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (p, &c) in piece_cells.iter().enumerate() {
        per_cell[c].push(p as u32);
    }
    let mut leaf_pieces = Vec::new();
    let mut leafs = Vec::with_capacity(n);
    for (c, cell) in b.cells.iter().enumerate() {
        let first = leaf_pieces.len() as u32;
        leaf_pieces.extend_from_slice(&per_cell[c]);
        leafs.push(VisLeaf {
            cluster: c as i32,
            mins: cell.mins,
            maxs: cell.maxs,
            first_piece: first,
            num_pieces: per_cell[c].len() as u32,
        });
    }

    // Sampled PVS.
    let bytes = n.div_ceil(8);
    let rows: Vec<Vec<bool>> = (0..n)
        .into_par_iter()
        .map(|a| {
            (0..n)
                .map(|c| {
                    if a == c {
                        return true;
                    }
                    let (ca, cc) = (&b.cells[a], &b.cells[c]);
                    let (lo, hi) = if a < c { (a, c) } else { (c, a) };
                    (0..48u32).any(|k| {
                        let pick = |cell: &Cell, s: u32| {
                            let t = Vec3::new(hash(k, s, 1), hash(k, s, 2), hash(k, s, 3));
                            cell.mins + Vec3::ONE + (cell.maxs - cell.mins - Vec3::splat(2.0)) * t
                        };
                        let (p, q) = if a == lo {
                            (
                                pick(ca, lo as u32 * 977 + hi as u32),
                                pick(cc, hi as u32 * 131 + lo as u32),
                            )
                        } else {
                            (
                                pick(ca, lo as u32 * 131 + hi as u32),
                                pick(cc, hi as u32 * 977 + lo as u32),
                            )
                        };
                        !b.quads.iter().any(|quad| quad.blocks(p, q))
                    })
                })
                .collect()
        })
        .collect();
    let mut bits = vec![0u8; n * bytes];
    for a in 0..n {
        for c in 0..n {
            // Symmetric: visible if either direction found a ray.
            if rows[a][c] || rows[c][a] {
                bits[a * bytes + c / 8] |= 1 << (c % 8);
            }
        }
    }
    Visibility {
        nodes,
        leafs,
        leaf_pieces,
        free_pieces: Vec::new(),
        pvs: Some(BspVisibility {
            num_clusters: n,
            bytes_per_cluster: bytes,
            bits,
        }),
    }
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
