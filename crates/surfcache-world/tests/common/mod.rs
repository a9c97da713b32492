//! A small map written by hand: two planar quads (one wider than 256
//! texels), one 3 × 3 patch, one light map, a two-leaf BSP tree, two
//! clusters that see each other and one that is hidden.

#![allow(dead_code)]

use surfcache_world::Scene;
use surfcache_world::bsp::*;
use surfcache_world::glam::{Vec2, Vec3};

/// Every piece has an illumination map, one sample every 4 texels (the
/// article's) or coarser, where the light map is coarser than that
/// (illumination's `face_ratio`), over its whole rectangle.
pub fn assert_illumination_grids(scene: &Scene) {
    assert_eq!(scene.illumination.len(), scene.pieces.len());
    for (p, l) in scene.pieces.iter().zip(&scene.illumination) {
        assert!([4, 8, 16].contains(&l.ratio()), "ratio {}", l.ratio());
        assert_eq!(
            (l.width(), l.height()),
            (
                p.rect.width.div_ceil(l.ratio()) + 1,
                p.rect.height.div_ceil(l.ratio()) + 1
            )
        );
    }
}

pub fn vertex(p: [f32; 3], st: [f32; 2], lm: [f32; 2]) -> BspVertex {
    BspVertex {
        position: Vec3::from(p),
        st: Vec2::from(st),
        lightmap: Vec2::from(lm),
        normal: Vec3::Z,
        color: [255, 255, 255, 255],
    }
}

fn surface(
    ty: SurfaceType,
    first_vertex: i32,
    num_vertices: i32,
    first_index: i32,
    num_indexes: i32,
) -> BspSurface {
    BspSurface {
        shader: 0,
        fog: -1,
        surface_type: ty,
        first_vertex,
        num_vertices,
        first_index,
        num_indexes,
        lightmap: 0,
        lightmap_origin_xy: [0, 0],
        lightmap_size: [0, 0],
        lightmap_origin: Vec3::ZERO,
        lightmap_vecs: [Vec3::X, Vec3::Y, Vec3::Z],
        patch_width: 0,
        patch_height: 0,
    }
}

pub fn small_bsp() -> Bsp {
    let mut vertices = Vec::new();
    // Quad A: 64 x 64 units, texture 1/64 repeats per unit: 128 texels at 128².
    for (x, y) in [(0.0, 0.0), (64.0, 0.0), (64.0, 64.0), (0.0, 64.0)] {
        vertices.push(vertex(
            [x, y, 0.0],
            [x / 64.0, y / 64.0],
            [x / 256.0, y / 256.0],
        ));
    }
    // Quad B: 320 x 32 units at 1 texel per unit on a 128² texture: 320 texels wide.
    for (x, y) in [(0.0, 100.0), (320.0, 100.0), (320.0, 132.0), (0.0, 132.0)] {
        vertices.push(vertex(
            [x, y, 0.0],
            [x / 128.0, y / 128.0],
            [0.5 + x / 1024.0, 0.5 + (y - 100.0) / 1024.0],
        ));
    }
    // Patch: a flat 3 x 3 grid, 32 units square.
    for r in 0..3 {
        for c in 0..3 {
            let (x, y) = (200.0 + c as f32 * 16.0, r as f32 * 16.0);
            vertices.push(vertex(
                [x, y, 8.0],
                [c as f32 / 4.0, r as f32 / 4.0],
                [0.75 + c as f32 / 64.0, 0.75 + r as f32 / 64.0],
            ));
        }
    }
    let indexes = vec![0, 1, 2, 0, 2, 3, 0, 1, 2, 0, 2, 3];
    let mut patch = surface(SurfaceType::Patch, 8, 9, 12, 0);
    patch.patch_width = 3;
    patch.patch_height = 3;
    let mut lm = vec![0u8; LIGHTMAP_BYTES];
    for (i, px) in lm.chunks_exact_mut(3).enumerate() {
        px.copy_from_slice(&[(i % 128) as u8, (i / 128) as u8, 32]);
    }
    Bsp {
        entities: "{\n\"classname\" \"worldspawn\"\n}\n{\n\"classname\" \"info_player_deathmatch\"\n\"origin\" \"32 32 24\"\n\"angle\" \"90\"\n}\n{\n\"classname\" \"info_player_deathmatch\"\n\"origin\" \"160 116 24\"\n}\n".into(),
        shaders: vec![BspShader {
            name: "textures/test/floor".into(),
            surface_flags: 0,
            content_flags: 1,
        }],
        planes: vec![BspPlane { normal: Vec3::X, dist: 100.0 }],
        nodes: vec![BspNode {
            plane: 0,
            children: [-2, -1],
            mins: [-10, -10, -10],
            maxs: [400, 200, 50],
        }],
        leafs: vec![
            BspLeaf {
                cluster: 0,
                area: 0,
                mins: [-10, -10, -10],
                maxs: [100, 200, 50],
                first_leaf_surface: 0,
                num_leaf_surfaces: 2,
                first_leaf_brush: 0,
                num_leaf_brushes: 0,
            },
            BspLeaf {
                cluster: 1,
                area: 0,
                mins: [100, -10, -10],
                maxs: [400, 200, 50],
                first_leaf_surface: 1,
                num_leaf_surfaces: 2,
                first_leaf_brush: 0,
                num_leaf_brushes: 0,
            },
        ],
        leaf_surfaces: vec![0, 1, 2],
        leaf_brushes: vec![],
        models: vec![BspModel {
            mins: Vec3::splat(-10.0),
            maxs: Vec3::new(400.0, 200.0, 50.0),
            first_surface: 0,
            num_surfaces: 3,
            first_brush: 0,
            num_brushes: 0,
        }],
        brushes: vec![],
        brush_sides: vec![],
        vertices,
        indexes,
        fogs: vec![],
        surfaces: vec![
            surface(SurfaceType::Planar, 0, 4, 0, 6),
            surface(SurfaceType::Planar, 4, 4, 6, 6),
            patch,
        ],
        lightmaps: vec![Lightmap::from_lump(lm).unwrap()],
        light_grid: vec![1, 2, 3, 4, 5, 6, 7, 8],
        visibility: Some(BspVisibility {
            num_clusters: 3,
            bytes_per_cluster: 1,
            bits: vec![0b011, 0b011, 0b100],
        }),
    }
}
