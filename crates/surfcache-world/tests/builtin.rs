//! The built-in scene: deterministic, within the limits, lit, culled, and
//! heavy enough for a 2 MB cache.

use surfcache_world::glam::Vec3;
use surfcache_world::{BuiltinOptions, MAX_PIECE_SIZE, builtin_scene};

/// A crude per-frame working set: potentially visible, front-facing pieces
/// within a 90° view cone, each at the mip a 640-wide, 90° view gives its
/// nearest point, in texels.
fn working_set(scene: &surfcache_world::Scene, eye: Vec3, forward: Vec3) -> u64 {
    let mut total = 0u64;
    for id in scene.visibility.visible_pieces(eye) {
        let p = &scene.pieces[id as usize];
        if p.plane.distance(eye) <= 0.0 {
            continue;
        }
        let in_view = p
            .polygon
            .iter()
            .any(|&v| (v - eye).normalize_or_zero().dot(forward) > 0.5);
        if !in_view {
            continue;
        }
        let near = p
            .polygon
            .iter()
            .map(|&v| v.distance(eye))
            .fold(f32::INFINITY, f32::min);
        let texels_per_pixel = p.density * near.max(1.0) / 320.0;
        let mip = texels_per_pixel.max(1.0).log2().floor() as u32;
        let (w, h) = ((p.rect.width >> mip).max(1), (p.rect.height >> mip).max(1));
        total += u64::from(w) * u64::from(h);
    }
    total
}

#[test]
fn builtin_scene_is_deterministic_lit_and_heavy() {
    let t = std::time::Instant::now();
    let (scene, path) = builtin_scene(&BuiltinOptions::default());
    let built = t.elapsed();
    assert!(scene.textures.len() >= 5);
    let npot = scene
        .textures
        .iter()
        .filter(|t| !t.texture.width().is_power_of_two() || !t.texture.height().is_power_of_two())
        .count();
    assert!(npot >= 2, "{npot} textures not a power of two");
    assert_eq!(scene.illumination.len(), scene.pieces.len());
    for (p, l) in scene.pieces.iter().zip(&scene.illumination) {
        assert!(
            (1..=MAX_PIECE_SIZE).contains(&p.rect.width)
                && (1..=MAX_PIECE_SIZE).contains(&p.rect.height)
        );
        assert_eq!(
            (l.width(), l.height()),
            (p.rect.width.div_ceil(4) + 1, p.rect.height.div_ceil(4) + 1)
        );
        assert!(p.polygon.len() >= 3);
    }
    // Shadows and light: samples range from dark to bright.
    let g: Vec<f32> = scene
        .illumination
        .iter()
        .flat_map(|l| l.samples().iter().map(|s| s.to_rgb_f32()[1]))
        .collect();
    let (lo, hi) = g
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo < 0.15 && hi > 1.0, "light from {lo} to {hi}");

    // The camera stays inside rooms and corridors, and the PVS culls.
    let frames = path.frames(30.0, (path.duration() * 30.0) as usize);
    let mut sets = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let inside = scene
            .visibility
            .leafs
            .iter()
            .any(|l| f.position.cmpge(l.mins).all() && f.position.cmple(l.maxs).all());
        assert!(
            inside,
            "frame {k} at {} is outside every room and corridor",
            f.position
        );
        if k % 15 == 0 {
            let visible = scene.visibility.visible_pieces(f.position);
            assert!(visible.len() < scene.pieces.len());
            sets.push(working_set(&scene, f.position, f.forward()));
        }
    }
    sets.sort_unstable();
    let median = sets[sets.len() / 2];
    println!(
        "builtin: {} pieces, {:.1} M texels at mip 0, {} frames, working set median {:.2} M texels (max {:.2} M); built in {:.2} s",
        scene.pieces.len(),
        scene.texel_area() as f64 / 1e6,
        frames.len(),
        median as f64 / 1e6,
        *sets.last().unwrap() as f64 / 1e6,
        built.as_secs_f64()
    );
    // A 2 MB cache of 16-bit texels holds 1 M texels.
    assert!(
        median > 1 << 20,
        "median working set {median} texels does not pressure a 2 MB cache"
    );

    // Deterministic.
    let (again, path2) = builtin_scene(&BuiltinOptions::default());
    assert_eq!(again.pieces, scene.pieces);
    assert_eq!(again.illumination, scene.illumination);
    assert_eq!(path2, path);
}
