//! Bézier patches: tessellation at a fixed level.
//!
//! A Quake 3 patch is a grid of `width × height` control points (both odd),
//! read as `(width − 1)/2 × (height − 1)/2` biquadratic Bézier patches that
//! share their edge rows and columns. Every 3 × 3 sub-patch is cut into
//! [`PATCH_LEVEL`] × [`PATCH_LEVEL`] quads, each two triangles. Position,
//! texture and light-map coordinates are all evaluated with the same
//! basis, so a flat patch tessellates into coplanar triangles with an exact
//! affine texture mapping, and the polygon builder merges them back into
//! large polygons.
//!
//! A fixed level (rather than the game's error-driven one) keeps the piece
//! list independent of the viewer and of float noise: the same file always
//! gives the same pieces.

use glam::{Vec2, Vec3};

use crate::bsp::{Bsp, BspSurface, BspVertex};

/// Quads along each side of one 3 × 3 sub-patch.
pub const PATCH_LEVEL: usize = 4;

/// The vertex attributes the tessellator carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchVertex {
    /// Position.
    pub position: Vec3,
    /// Texture coordinates (repeats).
    pub st: Vec2,
    /// Light-map coordinates (0..1).
    pub lightmap: Vec2,
    /// Normal (not normalised after blending).
    pub normal: Vec3,
    /// Vertex colour (RGB, 0..=255).
    pub color: Vec3,
}

impl From<&BspVertex> for PatchVertex {
    fn from(v: &BspVertex) -> Self {
        PatchVertex {
            position: v.position,
            st: v.st,
            lightmap: v.lightmap,
            normal: v.normal,
            color: Vec3::new(
                f32::from(v.color[0]),
                f32::from(v.color[1]),
                f32::from(v.color[2]),
            ),
        }
    }
}

impl PatchVertex {
    fn blend3(a: &Self, b: &Self, c: &Self, t: f32) -> Self {
        let (wa, wb, wc) = ((1.0 - t) * (1.0 - t), 2.0 * t * (1.0 - t), t * t);
        PatchVertex {
            position: a.position * wa + b.position * wb + c.position * wc,
            st: a.st * wa + b.st * wb + c.st * wc,
            lightmap: a.lightmap * wa + b.lightmap * wb + c.lightmap * wc,
            normal: a.normal * wa + b.normal * wb + c.normal * wc,
            color: a.color * wa + b.color * wb + c.color * wc,
        }
    }
}

/// A tessellated patch: a grid of vertices and its triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct Tessellation {
    /// Vertices across.
    pub columns: usize,
    /// Vertices down.
    pub rows: usize,
    /// `columns × rows` vertices, row-major.
    pub vertices: Vec<PatchVertex>,
    /// Triangles as indexes into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Tessellates a `width × height` control grid (row-major, both odd, at
/// least 3, as [`crate::bsp::Bsp::parse`] guarantees).
///
/// # Panics
/// If the grid does not have `width × height` points or a side is even or
/// below 3 (a bug in the caller: parsed files are checked).
pub fn tessellate(control: &[PatchVertex], width: usize, height: usize) -> Tessellation {
    assert!(width >= 3 && height >= 3 && width % 2 == 1 && height % 2 == 1);
    assert_eq!(control.len(), width * height);
    let (px, py) = ((width - 1) / 2, (height - 1) / 2);
    let columns = px * PATCH_LEVEL + 1;
    let rows = py * PATCH_LEVEL + 1;
    // First along each control row (u), then down the columns (v).
    let mut across = Vec::with_capacity(columns * height);
    for r in 0..height {
        let row = &control[r * width..(r + 1) * width];
        for c in 0..columns {
            let (patch, step) = ((c / PATCH_LEVEL).min(px - 1), c as f32 / PATCH_LEVEL as f32);
            let t = step - patch as f32;
            let k = patch * 2;
            across.push(PatchVertex::blend3(&row[k], &row[k + 1], &row[k + 2], t));
        }
    }
    let mut vertices = Vec::with_capacity(columns * rows);
    for r in 0..rows {
        let (patch, step) = ((r / PATCH_LEVEL).min(py - 1), r as f32 / PATCH_LEVEL as f32);
        let t = step - patch as f32;
        let k = patch * 2;
        for c in 0..columns {
            vertices.push(PatchVertex::blend3(
                &across[k * columns + c],
                &across[(k + 1) * columns + c],
                &across[(k + 2) * columns + c],
                t,
            ));
        }
    }
    let mut triangles = Vec::with_capacity((columns - 1) * (rows - 1) * 2);
    for r in 0..rows - 1 {
        for c in 0..columns - 1 {
            let i = (r * columns + c) as u32;
            let right = i + 1;
            let down = i + columns as u32;
            let diag = down + 1;
            triangles.push([i, down, right]);
            triangles.push([right, down, diag]);
        }
    }
    Tessellation {
        columns,
        rows,
        vertices,
        triangles,
    }
}

/// Tessellates patch surface `s` of `bsp`: its stored control grid (which
/// [`crate::bsp::Bsp::parse`] checked), through [`tessellate`].
pub fn tessellate_surface(bsp: &Bsp, s: &BspSurface) -> Tessellation {
    let control: Vec<PatchVertex> = bsp
        .surface_vertices(s)
        .iter()
        .map(PatchVertex::from)
        .collect();
    tessellate(&control, s.patch_width as usize, s.patch_height as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_grid(w: usize, h: usize) -> Vec<PatchVertex> {
        let mut v = Vec::new();
        for r in 0..h {
            for c in 0..w {
                v.push(PatchVertex {
                    position: Vec3::new(c as f32 * 10.0, r as f32 * 10.0, 0.0),
                    st: Vec2::new(c as f32, r as f32),
                    lightmap: Vec2::ZERO,
                    normal: Vec3::Z,
                    color: Vec3::ONE,
                });
            }
        }
        v
    }

    #[test]
    fn flat_patch_stays_flat_and_hits_corners() {
        let t = tessellate(&flat_grid(5, 3), 5, 3);
        assert_eq!(t.columns, 2 * PATCH_LEVEL + 1);
        assert_eq!(t.rows, PATCH_LEVEL + 1);
        assert_eq!(t.triangles.len(), (t.columns - 1) * (t.rows - 1) * 2);
        assert!(t.vertices.iter().all(|v| v.position.z == 0.0));
        assert_eq!(t.vertices[0].position, Vec3::ZERO);
        assert_eq!(
            t.vertices.last().unwrap().position,
            Vec3::new(40.0, 20.0, 0.0)
        );
        // A linear grid stays linear: the middle vertex is at the middle.
        let mid = t.vertices[PATCH_LEVEL / 2 * t.columns + PATCH_LEVEL];
        assert!((mid.position - Vec3::new(20.0, 10.0, 0.0)).length() < 1e-4);
        assert!((mid.st - Vec2::new(2.0, 1.0)).length() < 1e-5);
    }
}
