//! What a renderer draws: textures, pieces and the visibility structure.
//!
//! A [`Scene`] is the output of the article's preparation step. Its
//! [`Piece`]s are convex polygons, each covering at most 256 × 256 texels of
//! its texture at mip 0, each with its own illumination map. The index of a
//! piece in [`Scene::pieces`] is stable for a given input and options, and is
//! what a renderer uses as (part of) its cache key.
//!
//! Texel space: a piece's [`TexelMap`] takes a world position to `(u, v)`
//! in texels of its texture at mip 0. Textures repeat, so `u, v` may lie
//! anywhere; the piece's [`TexelRect`] is the integer rectangle of texel
//! space it covers, and its cached surface is that rectangle's texels (texel
//! `(x, y)` of the surface is texture texel `(u0 + x, v0 + y)`, wrapped). At
//! mip `m` the rectangle and the map scale by `2^-m`.

use glam::{Vec2, Vec3};
use surfcache_texels::{IlluminationMap, Texture};

use std::ops::Range;

use crate::bsp::{Bsp, BspVisibility};
use crate::entities::SpawnPoint;
use crate::shader::{TcMod, Wave};
use crate::solid::Solid;

/// Index of a texture in [`Scene::textures`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(transparent)]
pub struct TextureId(pub u32);

/// The largest side of a piece's texel rectangle at mip 0 (the article's
/// surface limit).
pub const MAX_PIECE_SIZE: u32 = 256;

/// A plane: points `p` with `normal · p = dist`; the front is where
/// `normal · p > dist`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vec3,
    /// Distance from the origin along the normal.
    pub dist: f32,
}

impl Plane {
    /// Signed distance of `p` (positive in front).
    #[inline]
    pub fn distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.dist
    }
}

/// An affine map from world position to texel space at mip 0:
/// `u = u_axis · p + u_offset`, `v = v_axis · p + v_offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelMap {
    /// Gradient of `u` (texels per world unit, in the polygon's plane).
    pub u_axis: Vec3,
    /// `u` at the world origin.
    pub u_offset: f32,
    /// Gradient of `v`.
    pub v_axis: Vec3,
    /// `v` at the world origin.
    pub v_offset: f32,
}

impl TexelMap {
    /// The texel-space position of world point `p` at mip 0.
    #[inline]
    pub fn apply(&self, p: Vec3) -> Vec2 {
        Vec2::new(
            self.u_axis.dot(p) + self.u_offset,
            self.v_axis.dot(p) + self.v_offset,
        )
    }

    /// Texel density: the square root of texels per unit of world area
    /// (texels per world unit for square texels).
    pub fn density(&self) -> f32 {
        self.u_axis.cross(self.v_axis).length().sqrt()
    }
}

/// An integer rectangle of texel space at mip 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TexelRect {
    /// Left edge (may be negative or beyond the texture: textures wrap).
    pub u0: i32,
    /// Top edge.
    pub v0: i32,
    /// Width, `1..=256` for a piece.
    pub width: u32,
    /// Height, `1..=256` for a piece.
    pub height: u32,
}

impl TexelRect {
    /// Texels covered.
    pub fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

/// One cached surface: a convex polygon of one texture, at most 256 × 256
/// texels at mip 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// Its texture.
    pub texture: TextureId,
    /// The polygon in world coordinates, convex, at least 3 vertices,
    /// counter-clockwise seen from the front (right-handed about `plane.normal`).
    pub polygon: Vec<Vec3>,
    /// World position → texel `(u, v)` of the texture at mip 0.
    pub texel_map: TexelMap,
    /// The texels it covers at mip 0 (its cached surface at mip 0).
    pub rect: TexelRect,
    /// Texels per world unit (see [`TexelMap::density`]).
    pub density: f32,
    /// Its plane, for back-face culling.
    pub plane: Plane,
    /// Seen from both sides (a `cull none` shader): skip back-face culling.
    pub two_sided: bool,
    /// The map surface it came from (`u32::MAX` for the built-in scene).
    pub surface: u32,
}

/// A texture of the scene with its mip chain.
#[derive(Clone, Debug)]
pub struct SceneTexture {
    /// The shader or texture name.
    pub name: String,
    /// The texture (a checker placeholder when `found` is false).
    pub texture: Texture,
    /// Whether the image was found and decoded.
    pub found: bool,
    /// An `animMap` base stage: the frames, this texture first, each a
    /// texture of the scene of this one's size ([`Animation`]). `None`: a
    /// still image (and always for the frames themselves).
    pub animation: Option<Animation>,
    /// The base stage's `tcMod scroll`, texture repeats a second along `u`
    /// and `v` (0, 0: still).
    pub scroll: [f32; 2],
    /// The base stage's `tcMod`s in stage order, when one of them rotates,
    /// stretches or turbulates the texture ([`TcMod::warps`]) and there
    /// are at most [`MAX_TC_MODS`]; empty otherwise (a scroll alone is
    /// [`scroll`](Self::scroll)). The texel map already holds their
    /// `scale`s' product, as it does for every texture.
    pub tc_mods: Vec<TcMod>,
    /// The base stage's `rgbGen wave`: its colour, clamped to 0..1, scales
    /// the texture before the light (`None`: white).
    pub rgb_wave: Option<Wave>,
}

/// The most `tcMod`s a stage applies in Quake 3 (`TR_MAX_TEXMODS`); a
/// base stage with more that warps is drawn as if it had none of its
/// rotations, stretches and turbulences.
pub const MAX_TC_MODS: usize = 4;

/// The `tcMod`s [`SceneTexture::tc_mods`] keeps of a base stage's `mods`.
pub fn warping_tc_mods(mods: &[TcMod]) -> Vec<TcMod> {
    if mods.len() <= MAX_TC_MODS && mods.iter().any(TcMod::warps) {
        mods.to_vec()
    } else {
        Vec::new()
    }
}

impl SceneTexture {
    /// A still texture: no animation, no scroll.
    pub fn still(name: impl Into<String>, texture: Texture, found: bool) -> SceneTexture {
        SceneTexture {
            name: name.into(),
            texture,
            found,
            animation: None,
            scroll: [0.0, 0.0],
            tc_mods: Vec::new(),
            rgb_wave: None,
        }
    }
}

/// The frames of an animated texture (Quake 3's `animMap`): at time `t`
/// seconds it shows frame `⌊t · frequency⌋ mod frames.len()`, as the engine
/// does.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// Frames a second (finite, positive).
    pub frequency: f32,
    /// The frames' textures, the animated texture itself first; at least two.
    pub frames: Vec<TextureId>,
}

impl Animation {
    /// The index in [`frames`](Self::frames) shown at `seconds` (negative
    /// or non-finite times show the first).
    pub fn frame_at(&self, seconds: f64) -> usize {
        let n = self.frames.len().max(1);
        let k = (seconds * f64::from(self.frequency)).floor();
        if k.is_finite() && k >= 0.0 {
            (k % n as f64) as usize
        } else {
            0
        }
    }
}

/// A child of a BSP node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Child {
    /// An inner node (index into [`Visibility::nodes`]).
    Node(u32),
    /// A leaf (index into [`Visibility::leafs`]).
    Leaf(u32),
}

/// An inner node: space split by a plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisNode {
    /// The splitting plane.
    pub plane: Plane,
    /// `[front, back]`: front is where [`Plane::distance`] `>= 0`.
    pub children: [Child; 2],
}

/// A convex cell of space and the pieces that touch it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisLeaf {
    /// Its cluster for the PVS, or -1 (inside solid: sees nothing).
    pub cluster: i32,
    /// Bounds.
    pub mins: Vec3,
    /// Bounds.
    pub maxs: Vec3,
    /// Its pieces: `Visibility::leaf_pieces[first_piece..first_piece + num_pieces]`.
    pub first_piece: u32,
    /// Number of its pieces.
    pub num_pieces: u32,
}

/// The BSP tree, leafs with clusters, the potentially visible set and which
/// pieces each leaf holds.
///
/// To cull: find the camera's leaf with [`Visibility::leaf_at`], and draw a
/// leaf's pieces when [`Visibility::cluster_visible`] says its cluster is
/// potentially visible from the camera's. A piece may be listed by several
/// leafs. [`Visibility::free_pieces`] (doors, platforms: models other than
/// the world) belong to no leaf and are always candidates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Visibility {
    /// Inner nodes; node 0 is the root. Empty: the single leaf 0 (if any)
    /// is all of space.
    pub nodes: Vec<VisNode>,
    /// Leafs.
    pub leafs: Vec<VisLeaf>,
    /// Piece ids listed by leafs.
    pub leaf_pieces: Vec<u32>,
    /// Pieces in no leaf.
    pub free_pieces: Vec<u32>,
    /// Cluster-to-cluster visibility; `None`: every cluster sees every other.
    pub pvs: Option<BspVisibility>,
}

impl Visibility {
    /// The leaf containing `p`, or `None` if there are no leafs.
    pub fn leaf_at(&self, p: Vec3) -> Option<usize> {
        if self.nodes.is_empty() {
            return (!self.leafs.is_empty()).then_some(0);
        }
        let mut node = 0usize;
        // A valid tree is acyclic; the bound guards a hand-made one.
        for _ in 0..=self.nodes.len() {
            let n = &self.nodes[node];
            let side = if n.plane.distance(p) >= 0.0 { 0 } else { 1 };
            match n.children[side] {
                Child::Node(i) => node = i as usize,
                Child::Leaf(l) => return Some(l as usize),
            }
        }
        None
    }

    /// Whether cluster `to` may be visible from cluster `from`. A negative
    /// cluster (solid) sees and is seen by nothing; without a PVS every
    /// other pair is visible.
    pub fn cluster_visible(&self, from: i32, to: i32) -> bool {
        if from < 0 || to < 0 {
            return false;
        }
        match &self.pvs {
            Some(v) => v.can_see(from, to),
            None => true,
        }
    }

    /// The pieces listed by leaf `leaf`.
    pub fn pieces_of_leaf(&self, leaf: usize) -> &[u32] {
        let l = &self.leafs[leaf];
        &self.leaf_pieces[l.first_piece as usize..(l.first_piece + l.num_pieces) as usize]
    }

    /// The potentially visible pieces from `eye`, sorted and without
    /// duplicates (the free pieces included). When `eye` is in solid or
    /// outside the tree, every piece of every leaf is returned.
    pub fn visible_pieces(&self, eye: Vec3) -> Vec<u32> {
        let cluster = self.leaf_at(eye).map_or(-1, |l| self.leafs[l].cluster);
        let mut listed: Vec<u32> = self.free_pieces.clone();
        for (i, leaf) in self.leafs.iter().enumerate() {
            if cluster < 0 || self.cluster_visible(cluster, leaf.cluster) {
                listed.extend_from_slice(self.pieces_of_leaf(i));
            }
        }
        // A piece is listed by every leaf it touches: several times over
        // (some 4× on real maps). A bit per piece id, read back in order,
        // sorts and deduplicates in two linear passes, where sorting the
        // list took milliseconds on the frames that enter a new cluster.
        let Some(&max) = listed.iter().max() else {
            return listed;
        };
        let mut seen = vec![0u64; max as usize / 64 + 1];
        for &p in &listed {
            seen[p as usize / 64] |= 1 << (p % 64);
        }
        let mut out = Vec::with_capacity(listed.len().min(max as usize + 1));
        for (w, &bits) in seen.iter().enumerate() {
            let mut bits = bits;
            while bits != 0 {
                out.push(w as u32 * 64 + bits.trailing_zeros());
                bits &= bits - 1;
            }
        }
        out
    }
}

/// The sky of a scene: the polygons of its sky surfaces and what they show.
///
/// Sky surfaces carry no cached surface: a renderer draws them apart (by
/// view direction, not by texture mapping), and counts their pixels as
/// covered.
#[derive(Clone, Debug)]
pub struct Sky {
    /// The sky shader's name.
    pub shader: String,
    /// Convex polygons of the sky surfaces, in world coordinates.
    pub polygons: Vec<Vec<Vec3>>,
    /// The six far-box images, in the order right, back, left, front, up,
    /// down (`_rt _bk _lf _ft _up _dn`), when the shader names a far box and
    /// all six were found.
    pub far_box: Option<Box<[Texture; 6]>>,
    /// The cloud layer: its texture, `tcMod scale` and `tcMod scroll`
    /// (repeats per second), when the shader has a cloud stage.
    pub clouds: Option<SkyClouds>,
    /// The cloud height of `skyParms` (world units).
    pub cloud_height: f32,
}

/// A cloud layer of a sky (see [`Sky`]).
#[derive(Clone, Debug)]
pub struct SkyClouds {
    /// The cloud image.
    pub texture: Texture,
    /// `tcMod scale`.
    pub scale: [f32; 2],
    /// `tcMod scroll`, texture repeats per second.
    pub scroll: [f32; 2],
}

/// A whole scene, ready for a renderer.
#[derive(Clone, Debug)]
pub struct Scene {
    /// A name for reports (`oa_dm1`, `builtin`).
    pub name: String,
    /// Textures, indexed by [`TextureId`].
    pub textures: Vec<SceneTexture>,
    /// Pieces, indexed by their number (the `u32` a surface's key holds:
    /// the same piece, the same number, in every run of the same map).
    pub pieces: Vec<Piece>,
    /// One illumination map per piece (same index), covering the piece's
    /// rectangle from its origin at one sample every 4, 8 or 16 texels (its
    /// face's ratio, see [`crate::illumination`]). Empty when
    /// the scene was loaded without light ([`crate::LoadOptions::illumination`]).
    pub illumination: Vec<IlluminationMap>,
    /// Culling structure.
    pub visibility: Visibility,
    /// Where players start (camera paths go through them).
    pub spawn_points: Vec<SpawnPoint>,
    /// Other places the map names for players and cameras (intermission
    /// points, `info_player_*` and `team_*` entities that are not spawn
    /// points): a tour's stops where the spawn points are too few
    /// ([`crate::entities::waypoints`]).
    pub waypoints: Vec<SpawnPoint>,
    /// The sky, if the scene has sky surfaces.
    pub sky: Option<Sky>,
    /// The solid space a camera keeps out of (empty for the built-in scene,
    /// which has a path of its own).
    pub solid: Solid,
    /// Bounds of all pieces.
    pub mins: Vec3,
    /// Bounds of all pieces.
    pub maxs: Vec3,
}

impl Scene {
    /// The texture of a piece.
    pub fn texture_of(&self, piece: &Piece) -> &Texture {
        &self.textures[piece.texture.0 as usize].texture
    }

    /// Sum of the pieces' texel areas at mip 0.
    pub fn texel_area(&self) -> u64 {
        self.pieces.iter().map(|p| p.rect.area()).sum()
    }
}

impl Visibility {
    /// The visibility structure of a map: its BSP tree and PVS as stored,
    /// with each leaf's surfaces replaced by their pieces
    /// (`surface_pieces[s]`: the pieces of surface `s`); pieces of surfaces
    /// no leaf of the tree names (brush models' surfaces among them) are
    /// [`free_pieces`](Visibility::free_pieces).
    pub(crate) fn from_bsp(bsp: &Bsp, surface_pieces: &[Range<u32>]) -> Visibility {
        let plane = |i: i32| {
            let p = &bsp.planes[i as usize];
            Plane {
                normal: p.normal,
                dist: p.dist,
            }
        };
        let child = |c: i32| {
            if c >= 0 {
                Child::Node(c as u32)
            } else {
                Child::Leaf((-(c as i64 + 1)) as u32)
            }
        };
        let nodes = bsp
            .nodes
            .iter()
            .map(|n| VisNode {
                plane: plane(n.plane),
                children: [child(n.children[0]), child(n.children[1])],
            })
            .collect();
        // Only leaves of the tree place surfaces. A Quake 3 file also holds
        // a leaf per brush model (doors, lifts, platforms: models 1..), out
        // of the tree, with zero bounds and cluster 0; the engine draws
        // those models as entities, whatever the world's PVS says, so their
        // surfaces are free pieces here (ctf_gate1's lift floor was culled
        // as cluster 0, a hole of 1.5 % of a frame).
        let mut in_tree = vec![bsp.nodes.is_empty(); bsp.leafs.len()];
        for n in &bsp.nodes {
            for &c in &n.children {
                if c < 0
                    && let Some(t) = in_tree.get_mut((-(i64::from(c) + 1)) as usize)
                {
                    *t = true;
                }
            }
        }
        let mut in_leaf = vec![false; bsp.surfaces.len()];
        let mut leaf_pieces = Vec::new();
        let mut leafs = Vec::with_capacity(bsp.leafs.len());
        for (li, l) in bsp.leafs.iter().enumerate() {
            let first = leaf_pieces.len() as u32;
            let refs = if in_tree[li] {
                &bsp.leaf_surfaces[l.first_leaf_surface as usize
                    ..(l.first_leaf_surface + l.num_leaf_surfaces) as usize]
            } else {
                &[]
            };
            for &s in refs {
                in_leaf[s as usize] = true;
                leaf_pieces.extend(surface_pieces[s as usize].clone());
            }
            leafs.push(VisLeaf {
                cluster: l.cluster,
                mins: Vec3::from(l.mins.map(|x| x as f32)),
                maxs: Vec3::from(l.maxs.map(|x| x as f32)),
                first_piece: first,
                num_pieces: leaf_pieces.len() as u32 - first,
            });
        }
        let free_pieces = surface_pieces
            .iter()
            .enumerate()
            .filter(|(s, _)| !in_leaf[*s])
            .flat_map(|(_, r)| r.clone())
            .collect();
        Visibility {
            nodes,
            leafs,
            leaf_pieces,
            free_pieces,
            pvs: bsp.visibility.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `visible_pieces` against the plain definition: every piece of every
    /// leaf whose cluster the eye's cluster sees, plus the free pieces,
    /// sorted, without duplicates.
    #[test]
    fn visible_pieces_are_the_sorted_union_of_the_seen_leafs() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = |n: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % n
        };
        for case in 0..200 {
            let clusters = 1 + next(12) as usize;
            let bytes = clusters.div_ceil(8);
            let bits: Vec<u8> = (0..clusters * bytes).map(|_| next(256) as u8).collect();
            let pieces = 1 + next(300);
            let (mut leafs, mut leaf_pieces) = (Vec::new(), Vec::new());
            for _ in 0..1 + next(40) {
                let first = leaf_pieces.len() as u32;
                let n = next(20) as u32;
                leaf_pieces.extend((0..n).map(|_| next(pieces) as u32));
                leafs.push(VisLeaf {
                    cluster: next(clusters as u64 + 1) as i32 - 1,
                    mins: Vec3::splat(-1.0),
                    maxs: Vec3::splat(1.0),
                    first_piece: first,
                    num_pieces: n,
                });
            }
            // No nodes: the eye is in leaf 0, whatever its position.
            let v = Visibility {
                nodes: Vec::new(),
                leafs,
                leaf_pieces,
                free_pieces: (0..next(4)).map(|_| next(pieces) as u32).collect(),
                pvs: Some(BspVisibility {
                    num_clusters: clusters,
                    bytes_per_cluster: bytes,
                    bits,
                }),
            };
            let cluster = v.leafs[0].cluster;
            let mut want = v.free_pieces.clone();
            for (i, leaf) in v.leafs.iter().enumerate() {
                if cluster < 0 || v.cluster_visible(cluster, leaf.cluster) {
                    want.extend_from_slice(v.pieces_of_leaf(i));
                }
            }
            want.sort_unstable();
            want.dedup();
            assert_eq!(v.visible_pieces(Vec3::ZERO), want, "case {case}");
        }
    }
}
