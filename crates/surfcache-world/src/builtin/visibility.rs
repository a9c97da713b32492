//! The built-in scene's visibility: each room and corridor is a leaf (and a
//! cluster) of a kd tree whose planes separate them; the PVS is found by
//! casting [`RAYS`] rays between random points of every pair of cells (a
//! pair is visible when one ray gets through). This is a sampled PVS, not a
//! proof. 48 rays were too few: a corridor's view through a room into the
//! corridor across it, at an angle through two doors, was missed, and the
//! 1280×720 tour showed 20 526 hole pixels in frames 297–299 (the render
//! crate's holes test now checks the tour). With 256 the set of visible
//! pairs stops growing: 1024 and 4096 rays find the same pairs.

use glam::Vec3;
use rayon::prelude::*;

use super::hash;
use super::layout::{Builder, Cell};
use crate::bsp::BspVisibility;
use crate::scene::{Child, Plane, VisLeaf, VisNode, Visibility};

/// Rays cast between two cells before they are taken as hidden.
const RAYS: u32 = 256;

pub(super) fn visibility(b: &Builder, piece_cells: &[usize]) -> Visibility {
    let (leafs, leaf_pieces) = leaves(b, piece_cells);
    Visibility {
        nodes: kd_tree(&b.cells),
        leafs,
        leaf_pieces,
        free_pieces: Vec::new(),
        pvs: Some(sampled_pvs(b)),
    }
}

/// A kd tree whose planes separate the cells, one leaf a cell (no nodes
/// for a single cell).
fn kd_tree(cells: &[Cell]) -> Vec<VisNode> {
    let mut nodes: Vec<VisNode> = Vec::new();
    let root = split(cells, (0..cells.len()).collect(), &mut nodes);
    if let Child::Leaf(_) = root {
        nodes.clear();
    }
    nodes
}

/// The node (or leaf) over `set`: the axis-aligned plane along a cell's
/// face that parts the set most evenly with no cell across it.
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

/// A leaf per cell (its cluster is its index) and the pieces of each, in
/// cell order: `(leafs, leaf_pieces)`.
fn leaves(b: &Builder, piece_cells: &[usize]) -> (Vec<VisLeaf>, Vec<u32>) {
    let mut per_cell: Vec<Vec<u32>> = vec![Vec::new(); b.cells.len()];
    for (p, &c) in piece_cells.iter().enumerate() {
        per_cell[c].push(p as u32);
    }
    let mut leaf_pieces = Vec::new();
    let mut leafs = Vec::with_capacity(b.cells.len());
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
    (leafs, leaf_pieces)
}

/// The sampled PVS: cell `c` is visible from `a` when a ray between them
/// gets through in either direction ([`sees`]).
fn sampled_pvs(b: &Builder) -> BspVisibility {
    let n = b.cells.len();
    let bytes = n.div_ceil(8);
    let rows: Vec<Vec<bool>> = (0..n)
        .into_par_iter()
        .map(|a| (0..n).map(|c| a == c || sees(b, a, c)).collect())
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
    BspVisibility {
        num_clusters: n,
        bytes_per_cluster: bytes,
        bits,
    }
}

/// Whether one of [`RAYS`] rays from a point of cell `a` to a point of
/// cell `c` (the points drawn by the pair's hash) passes no quad.
fn sees(b: &Builder, a: usize, c: usize) -> bool {
    let (ca, cc) = (&b.cells[a], &b.cells[c]);
    let (lo, hi) = if a < c { (a, c) } else { (c, a) };
    (0..RAYS).any(|k| {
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
}
