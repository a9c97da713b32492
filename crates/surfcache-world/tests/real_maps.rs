//! Every map of OpenArena's `pak1-maps.pk3` is prepared without an error,
//! and every piece is at most 256 × 256. Skipped (with a message) when the
//! OpenArena packages are not installed, failed where `SURFCACHE_REQUIRE_DATA=1`.

mod common;

use std::time::Instant;

use surfcache_world::inspect::InspectReport;
use surfcache_world::test_data::{openarena_base, pak1_maps};
use surfcache_world::{Assets, LoadOptions};

#[test]
fn all_fifty_maps_of_pak1() {
    let Some(base) = openarena_base("all_fifty_maps_of_pak1") else {
        return;
    };
    let t = Instant::now();
    let names = pak1_maps(&base);
    assert_eq!(names.len(), 50, "{names:?}");
    let assets = Assets::open(&base).unwrap();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    let mut total_pieces = 0;
    let mut worst_loss = 0.0f64;
    let mut model_pieces = 0;
    for name in &names {
        let m = assets
            .prepare(name, &options)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = InspectReport::new(&m, 0);
        assert!(r.pieces > 0, "{name}: no pieces");
        for p in &m.pieces {
            assert!(
                (1..=256).contains(&p.rect.width) && (1..=256).contains(&p.rect.height),
                "{name}: {:?}",
                p.rect
            );
            assert!(p.polygon.len() >= 3);
        }
        assert!(
            r.density.max <= 16.0 + 1e-3,
            "{name}: density {}",
            r.density.max
        );
        // No face loses area: the pieces cover the surfaces' triangles.
        let a = &r.polygon_area;
        assert!(a.input > 0.0, "{name}: no polygon area");
        assert_eq!(
            (a.bad, a.dropped_faces),
            (0.0, 0.0),
            "{name}: area dropped: {a:?}"
        );
        // Degenerate and unfittable triangles have (next to) no area.
        assert!(
            a.degenerate + a.unmapped <= 1e-9 * a.input
                && r.polygon_area_lost.abs() <= 1e-6 * a.input,
            "{name}: polygon area {a:?}, lost {}",
            r.polygon_area_lost
        );
        // Brush models (doors, lifts: models 1..) are drawn whatever the
        // world's PVS says: their pieces are free, not in the dummy leaves
        // (cluster 0, out of the tree) the file lists them in.
        let free: std::collections::HashSet<u32> =
            m.visibility.free_pieces.iter().copied().collect();
        for model in m.bsp.models.iter().skip(1) {
            let surfaces =
                model.first_surface as u32..(model.first_surface + model.num_surfaces) as u32;
            for (i, p) in m.pieces.iter().enumerate() {
                if surfaces.contains(&p.surface) {
                    assert!(
                        free.contains(&(i as u32)),
                        "{name}: piece {i} of a brush model culled by the PVS"
                    );
                    model_pieces += 1;
                }
            }
        }
        worst_loss = worst_loss.max(r.polygon_area_lost.abs() / a.input);
        total_pieces += r.pieces;
    }
    assert!(model_pieces > 0, "no brush model on any map");
    println!("worst relative area change over the maps: {worst_loss:.2e}");
    println!(
        "{} maps, {total_pieces} pieces in {:.1} s",
        names.len(),
        t.elapsed().as_secs_f64()
    );
}

#[test]
fn oa_dm1_scene_with_light() {
    let Some(base) = openarena_base("oa_dm1_scene_with_light") else {
        return;
    };
    let assets = Assets::open(&base).unwrap();
    let (scene, warnings) = assets
        .load_scene("oa_dm1", &LoadOptions::default())
        .unwrap();
    assert!(scene.textures.iter().all(|t| t.found), "{warnings:?}");
    common::assert_illumination_grids(&scene);
    // Some light, not all black, not all saturated.
    let mean: f32 = scene
        .illumination
        .iter()
        .flat_map(|l| l.samples().iter().map(|s| s.to_rgb_f32()[1]))
        .sum::<f32>()
        / scene
            .illumination
            .iter()
            .map(|l| l.samples().len())
            .sum::<usize>() as f32;
    assert!(mean > 0.1 && mean < 0.95, "mean light {mean}");
    // Every spawn point is in a leaf with a cluster, and sees some pieces.
    for s in &scene.spawn_points {
        let eye = surfcache_world::glam::Vec3::from(s.origin);
        let leaf = scene.visibility.leaf_at(eye).unwrap();
        assert!(scene.visibility.leafs[leaf].cluster >= 0);
        let visible = scene.visibility.visible_pieces(eye);
        assert!(!visible.is_empty() && visible.len() < scene.pieces.len());
    }
}

/// oa_dm1's torches are `animMap` flames: every frame is loaded, of the
/// first frame's size, and the frames are different images.
#[test]
fn animated_textures_load_every_frame() {
    let Some(scene) = surfcache_world::test_data::openarena_scene("animated_textures", "oa_dm1")
    else {
        return;
    };
    let flame = scene
        .textures
        .iter()
        .find(|t| t.name.eq_ignore_ascii_case("textures/sfx/flame2"))
        .expect("oa_dm1 has the flame shader");
    let a = flame.animation.as_ref().expect("flame2 is an animMap");
    // animMap FREQ flame1 … (the winning definition of the shader): four
    // to eight frames.
    assert!(
        a.frequency > 0.0 && (4..=8).contains(&a.frames.len()),
        "{a:?}"
    );
    let first = scene.textures[a.frames[0].0 as usize]
        .texture
        .level(0)
        .unwrap();
    for f in &a.frames[1..] {
        let t = &scene.textures[f.0 as usize];
        assert!(t.found && t.animation.is_none(), "{}", t.name);
        let l = t.texture.level(0).unwrap();
        assert_eq!((l.width(), l.height()), (first.width(), first.height()));
        assert_ne!(l.texels(), first.texels(), "{}: another image", t.name);
    }
    let period = 1.0 / f64::from(a.frequency);
    assert_eq!(a.frame_at(0.0), 0);
    assert_eq!(a.frame_at(1.5 * period), 1);
    assert_eq!(
        a.frame_at((a.frames.len() as f64 + 0.5) * period),
        0,
        "a cycle"
    );
}
