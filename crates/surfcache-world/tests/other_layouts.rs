//! Maps as other games on the engine ship them, made from OpenArena's
//! oa_dm1 by [`surfcache_world::fixtures`]: light maps as images beside the
//! map (q3map2's `-external`), with deluxe direction maps between them
//! (`-deluxe`, told by the worldspawn key or by the pattern), at 512², or
//! missing; the map in a `.pk3dir` folder and its textures as loose files;
//! one spawn point or none. Skipped (with a message) without the OpenArena
//! data, failed where `SURFCACHE_REQUIRE_DATA=1`.

use std::path::PathBuf;

use surfcache_world::fixtures::{Layout, Spawns, rewrite_map};
use surfcache_world::inspect::InspectReport;
use surfcache_world::lightmaps::Deluxe;
use surfcache_world::test_data::openarena_base;
use surfcache_world::tour::{TourSource, scene_tour};
use surfcache_world::{Assets, LoadOptions, Scene, Warnings};

const MAP: &str = "oa_dm1";

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The map rewritten as `layout` says into a fresh folder, opened.
fn rewritten(original: &Assets, test: &str, layout: Layout, spawns: Spawns) -> Assets {
    let out = scratch(test);
    let r = rewrite_map(original, MAP, &out, layout, spawns).unwrap();
    assert!(r.copied > 10, "{r:?}");
    let assets = Assets::open(&r.base).unwrap();
    assert_eq!(
        assets.search_path().archives().count(),
        0,
        "loose files and a .pk3dir only"
    );
    assets
}

/// Every warning kind of `new` is one `old` has, no more often.
fn no_new_warnings(old: &Warnings, new: &Warnings) {
    for (kind, &n) in &new.counts {
        assert!(
            n <= old.count(*kind),
            "{kind}: {n} after the rewrite, {} before: {:?}",
            old.count(*kind),
            new.examples
        );
    }
}

/// What the renderer draws from: the same pieces, light and textures.
fn same_scene(a: &Scene, b: &Scene) {
    assert_eq!(a.pieces, b.pieces);
    assert_eq!(a.illumination.len(), b.illumination.len());
    for (i, (x, y)) in a.illumination.iter().zip(&b.illumination).enumerate() {
        assert!(x == y, "piece {i}: illumination differs");
    }
    assert_eq!(a.textures.len(), b.textures.len());
    for (x, y) in a.textures.iter().zip(&b.textures) {
        assert_eq!((&x.name, x.found), (&y.name, y.found));
        assert!(x.texture == y.texture, "{}", x.name);
    }
    assert_eq!(a.spawn_points, b.spawn_points);
    assert_eq!(
        a.sky
            .as_ref()
            .map(|s| (s.far_box.is_some(), s.clouds.is_some())),
        b.sky
            .as_ref()
            .map(|s| (s.far_box.is_some(), s.clouds.is_some()))
    );
}

#[test]
fn external_and_deluxe_light_maps_load_as_the_lump_does() {
    let Some(base) = openarena_base("external_and_deluxe_light_maps_load_as_the_lump_does") else {
        return;
    };
    let original = Assets::open(&base).unwrap();
    let options = LoadOptions::default();
    let (scene, warnings) = original.load_scene(MAP, &options).unwrap();
    let lump = original.read_bsp(MAP).unwrap().1.lightmaps.len() as u64;
    assert!(lump > 1);
    for (test, layout, deluxe) in [
        ("layout-external", Layout::External, None),
        (
            "layout-deluxe-key",
            Layout::Deluxe { key: true },
            Some(Deluxe::WorldspawnKey),
        ),
        (
            "layout-deluxe-pattern",
            Layout::Deluxe { key: false },
            Some(Deluxe::Pattern),
        ),
    ] {
        let assets = rewritten(&original, test, layout, Spawns::All);
        let prepared = assets.prepare(MAP, &options).unwrap();
        assert!(
            prepared.bsp.lightmaps.is_empty(),
            "{test}: the lump is empty"
        );
        let report = InspectReport::new(&prepared, 0);
        let l = &report.lightmap_detail;
        assert_eq!(report.lightmap_source, "external images", "{test}");
        assert_eq!(l.deluxe, deluxe, "{test}");
        assert_eq!(l.missing, 0, "{test}");
        assert_eq!(
            l.direction_maps,
            if deluxe.is_some() { lump } else { 0 },
            "{test}"
        );
        assert_eq!(l.sizes.get("128x128"), Some(&l.used), "{test}");
        let (new, new_warnings) = assets.finish(prepared, &options);
        no_new_warnings(&warnings, &new_warnings);
        same_scene(&scene, &new);
    }
}

#[test]
fn light_maps_of_512_put_more_light_on_each_texel() {
    let Some(base) = openarena_base("light_maps_of_512_put_more_light_on_each_texel") else {
        return;
    };
    let original = Assets::open(&base).unwrap();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    let before = InspectReport::new(&original.prepare(MAP, &options).unwrap(), 0);
    let assets = rewritten(
        &original,
        "layout-512",
        Layout::Scaled { scale: 4 },
        Spawns::All,
    );
    let m = assets.prepare(MAP, &options).unwrap();
    let after = InspectReport::new(&m, 0);
    let l = &after.lightmap_detail;
    assert_eq!(l.sizes.get("512x512"), Some(&l.used), "{:?}", l.sizes);
    assert!(l.used > 0 && l.missing == 0);
    // The same faces over four times the light-map texels along each axis.
    let (b, a) = (before.texels_per_luxel.p50, after.texels_per_luxel.p50);
    assert!((a * 4.0 - b).abs() <= 0.01 * b, "p50 {b} -> {a}");
    assert_eq!(after.pieces, before.pieces);
    let text = after.to_text();
    assert!(text.contains("light to texels"), "{text}");
    assert!(text.contains("512x512"), "{text}");
}

#[test]
fn missing_light_maps_are_lit_flat_with_a_warning_naming_the_files() {
    let Some(base) = openarena_base("missing_light_maps_are_lit_flat") else {
        return;
    };
    let original = Assets::open(&base).unwrap();
    let assets = rewritten(&original, "layout-missing", Layout::Missing, Spawns::All);
    let (scene, warnings) = assets.load_scene(MAP, &LoadOptions::default()).unwrap();
    let used = original
        .prepare(MAP, &LoadOptions::default())
        .unwrap()
        .lightmaps
        .report
        .used;
    assert_eq!(
        warnings.count(surfcache_world::Warning::MissingLightmap),
        used
    );
    let first = &warnings.examples[0];
    assert!(
        first.contains(&format!("maps/{MAP}/lm_0000.tga")) && first.contains(".jpg"),
        "{first}"
    );
    // Every light-mapped piece at the identity light: a factor of one.
    let bsp = assets.read_bsp(MAP).unwrap().1;
    let one = surfcache_texels::LightSample::from_rgb_f32(1.0, 1.0, 1.0);
    let mut flat = 0;
    for (p, l) in scene.pieces.iter().zip(&scene.illumination) {
        if bsp.surfaces[p.surface as usize].lightmap >= 0 {
            assert!(l.samples().iter().all(|&s| s == one));
            flat += 1;
        }
    }
    assert!(flat > 100, "{flat}");
}

#[test]
fn maps_with_one_spawn_point_or_none_tour_from_what_they_have() {
    let Some(base) = openarena_base("maps_with_one_spawn_point_or_none_tour") else {
        return;
    };
    let original = Assets::open(&base).unwrap();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    for (test, spawns, count) in [
        ("spawns-one", Spawns::One, 1),
        ("spawns-none", Spawns::None, 0),
    ] {
        let assets = rewritten(&original, test, Layout::External, spawns);
        let (scene, _) = assets.load_scene(MAP, &options).unwrap();
        assert_eq!(scene.spawn_points.len(), count, "{test}");
        let (tour, path) = scene_tour(&scene).unwrap_or_else(|e| panic!("{test}: {e}"));
        assert_ne!(tour.made_from, TourSource::SpawnPoints, "{test}");
        assert!(tour.stops >= 2, "{test}: {} stops", tour.stops);
        assert_eq!(
            tour.visits.len(),
            count,
            "{test}: the spawn point is a stop"
        );
        assert!(path.length() > 500.0, "{test}: {}", path.length());
        // Every pose in the map's open space, clear of its brushes.
        for k in 0..200 {
            let pose = path.sample(path.duration() * k as f32 / 200.0);
            assert!(
                scene.solid.point_clear(pose.position, 5.0),
                "{test}: {:?}",
                pose.position
            );
        }
    }
}
