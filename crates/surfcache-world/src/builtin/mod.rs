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
//! tree whose planes separate them; the PVS is found by casting 256 rays
//! between random points of every pair of cells (a pair is visible when one
//! ray gets through). This is a sampled PVS, not a proof; with 256 rays the
//! set of visible pairs stops growing (`visibility`).
//!
//! One file a stage: `textures` (procedural images), `layout` (rooms,
//! corridors, quads, cells, lights), `light` (ray-cast illumination maps),
//! `visibility` (kd tree and sampled PVS); this module turns quads into
//! pieces and puts the scene and its camera path together.

mod layout;
mod light;
mod textures;
mod visibility;

use glam::Vec3;

use crate::camera::{CameraPath, PathOptions};
use crate::entities::SpawnPoint;
use crate::prepare::{self, Affine, Face, PVert};
use crate::scene::{Piece, Plane, Scene, SceneTexture, TexelRect, TextureId};
use crate::solid::Solid;
use layout::{Builder, EYE, build, layout, room_centre};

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

/// Deterministic hash noise in 0..1.
fn hash(x: u32, y: u32, seed: u32) -> f32 {
    let mut h =
        x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841) ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xffff) as f32 / 65535.0
}

/// The built-in scene and its scripted camera path.
pub fn builtin_scene(options: &BuiltinOptions) -> (Scene, CameraPath) {
    let nx = options.rooms_x.max(2).next_multiple_of(2);
    let ny = options.rooms_y.max(2);
    let d = options.density.clamp(0.125, 16.0);
    let l = layout(nx, ny);
    let b = build(&l);
    let made = pieces_of(&b, d);
    let lit: Vec<(TexelRect, usize)> = made.iter().map(|m| (m.piece.rect, m.quad)).collect();
    let illumination = light::illumination(&b, &lit, d);
    let pieces: Vec<Piece> = made.iter().map(|m| m.piece.clone()).collect();
    let piece_cells: Vec<usize> = made.iter().map(|m| b.quads[m.quad].cell).collect();
    let visibility = visibility::visibility(&b, &piece_cells);
    let (mins, maxs) = crate::load::bounds(&pieces);
    let spawn_points: Vec<SpawnPoint> = l
        .tour
        .iter()
        .map(|&(i, j)| SpawnPoint {
            origin: (room_centre(i, j) + Vec3::Z * (EYE - 26.0)).to_array(),
            angle: 0.0,
        })
        .collect();
    let textures = textures::textures()
        .into_iter()
        .map(|(name, texture)| SceneTexture::still(name, texture, true))
        .collect();
    (
        Scene {
            name: "builtin".into(),
            textures,
            pieces,
            illumination,
            visibility,
            spawn_points,
            waypoints: Vec::new(),
            sky: None,
            solid: Solid::default(),
            mins,
            maxs,
        },
        tour_path(&l.tour),
    )
}

/// A piece of the scene and the quad it was cut from.
struct Made {
    piece: Piece,
    quad: usize,
}

/// The pieces of every quad at `d` texels a unit, quad by quad (each quad
/// split as a map's faces are, so that no surface exceeds the cache's
/// largest).
fn pieces_of(b: &Builder, d: f32) -> Vec<Made> {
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
    made
}

/// The camera's loop through the rooms of `tour`, at eye height, through
/// the middle of each corridor between them.
fn tour_path(tour: &[(u32, u32)]) -> CameraPath {
    let mut waypoints = Vec::new();
    for k in 0..tour.len() {
        let a = room_centre(tour[k].0, tour[k].1) + Vec3::Z * EYE;
        let n = tour[(k + 1) % tour.len()];
        let c = room_centre(n.0, n.1) + Vec3::Z * EYE;
        waypoints.push(a);
        // Through the middle of the corridor, so the spline keeps to it.
        waypoints.push(a.lerp(c, 0.35));
        waypoints.push(a.lerp(c, 0.65));
    }
    CameraPath::through(
        &waypoints,
        PathOptions {
            eye_height: 0.0,
            ..PathOptions::default()
        },
    )
    .expect("the tour has at least four rooms")
}
