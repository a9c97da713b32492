//! A map written by a test helper is read back exactly and prepared.

mod common;

use surfcache_world::bsp::Bsp;
use surfcache_world::glam::Vec3;
use surfcache_world::{Assets, LoadOptions};

#[test]
fn written_map_reads_back_exactly() {
    let bsp = common::small_bsp();
    bsp.validate().unwrap();
    let bytes = bsp.to_bytes();
    let back = Bsp::parse(&bytes).unwrap();
    assert_eq!(back, bsp);
    assert_eq!(back.to_bytes(), bytes);
}

#[test]
fn small_map_prepares_into_pieces_with_light() {
    let assets = Assets::none();
    let prepared = assets
        .prepare_bsp("small".into(), common::small_bsp(), &LoadOptions::default())
        .unwrap();
    // The missing texture is counted and stands in at 128 x 128.
    assert_eq!(
        prepared
            .warnings
            .count(surfcache_world::Warning::MissingTexture),
        1
    );
    assert_eq!(prepared.textures.len(), 1);
    // Quad A (128 x 128 texels) is one piece; quad B (320 x 32) two; the flat
    // patch merges into one polygon of 64 x 64 texels.
    assert_eq!(prepared.stats.faces, 3);
    assert_eq!(prepared.pieces.len(), 4);
    let areas: u64 = prepared.pieces.iter().map(|p| p.rect.area()).sum();
    assert_eq!(areas, 128 * 128 + 320 * 32 + 64 * 64);
    for p in &prepared.pieces {
        assert!(p.rect.width <= 256 && p.rect.height <= 256);
        assert!(p.plane.normal.dot(Vec3::Z) > 0.999);
        // Every vertex maps inside the piece's rectangle.
        for &v in &p.polygon {
            let uv = p.texel_map.apply(v);
            assert!(
                uv.x >= p.rect.u0 as f32 - 0.01
                    && uv.x <= (p.rect.u0 + p.rect.width as i32) as f32 + 0.01
            );
            assert!(
                uv.y >= p.rect.v0 as f32 - 0.01
                    && uv.y <= (p.rect.v0 + p.rect.height as i32) as f32 + 0.01
            );
        }
    }
    let (scene, _) = assets.finish(prepared, &LoadOptions::default());
    common::assert_illumination_grids(&scene);
    // Light-map texel (x, y) is (x, y, 32): ×4 over-bright, hue kept.
    let first = scene.illumination[0].samples()[0].to_rgb_f32();
    assert!(first[2] > 0.4 && first[2] < 0.6, "{first:?}");
    // Visibility: leaf 1 (x < 100 is the back of plane x = 100) holds quads A, B.
    let v = &scene.visibility;
    assert_eq!(v.leaf_at(Vec3::new(10.0, 10.0, 0.0)), Some(0));
    assert_eq!(v.leaf_at(Vec3::new(200.0, 10.0, 0.0)), Some(1));
    assert!(v.cluster_visible(0, 1) && !v.cluster_visible(0, 2) && !v.cluster_visible(-1, 0));
    assert_eq!(v.visible_pieces(Vec3::new(10.0, 10.0, 0.0)).len(), 4);
    assert_eq!(scene.spawn_points.len(), 2);
}

#[test]
fn ideal_density_remaps_every_face() {
    let assets = Assets::none();
    let options = LoadOptions {
        density: surfcache_world::DensityMode::Ideal(1.0),
        ..LoadOptions::default()
    };
    let prepared = assets
        .prepare_bsp("small".into(), common::small_bsp(), &options)
        .unwrap();
    for p in &prepared.pieces {
        assert!((p.density - 1.0).abs() < 1e-4);
    }
    // Quad A: 64 x 64 units at 1 texel per unit.
    assert_eq!(prepared.pieces[0].rect.area(), 64 * 64);
}
