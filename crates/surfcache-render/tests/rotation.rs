//! Rotated slots and compaction change no pixel: frames rendered with
//! `rotate` and `move_budget` on equal those rendered without them and those
//! rendered with no cache at all, and every surface the cache holds has
//! exactly the texels its key names, wherever the cache put it and however
//! it stored it.
//!
//! The refused-surface fallback is `Direct` (a refused surface is drawn
//! uncached at its own level), so that a frame cannot depend on what the
//! cache decided: rotation and compaction change which surfaces fit, and
//! therefore the hits, misses and rejects, but never a pixel.

use std::sync::OnceLock;

use surfcache::CacheConfig;
use surfcache_render::{
    Cache, Camera, Fallback, Frame, FrameStats, RenderOptions, Renderer, SurfaceKey, Texturing,
    rect_at_mip,
};
use surfcache_texels::{BlendRequest, IlluminationMap, LightSample, Rgb565, blend_reference};
use surfcache_world::tour::scene_tour;
use surfcache_world::{BuiltinOptions, CameraPath, Scene, builtin_scene};

const W: u32 = 160;
const H: u32 = 120;

fn builtin() -> &'static (Scene, CameraPath) {
    static SCENE: OnceLock<(Scene, CameraPath)> = OnceLock::new();
    SCENE.get_or_init(|| builtin_scene(&BuiltinOptions::default()))
}

fn config(bytes: usize, rotate: bool, move_budget: u64) -> CacheConfig {
    CacheConfig {
        rotate,
        move_budget,
        ..CacheConfig::with_budget(bytes)
    }
}

fn direct(texturing: Texturing) -> RenderOptions {
    RenderOptions {
        fallback: Fallback::Direct,
        texturing,
        ..RenderOptions::default()
    }
}

/// Every live surface of `cache` against a blend of what its key names
/// (by the reference blend), read through `Surface::texel`, which knows
/// rotated slots. Returns the surfaces checked and how many were rotated.
fn check_contents(scene: &Scene, cache: &Cache) -> (u64, u64) {
    let unlit = IlluminationMap::uniform(4, 1, 1, LightSample::ONE).unwrap();
    let keys: Vec<(SurfaceKey, bool)> = cache
        .pages()
        .flat_map(|p| p.entries().map(|e| (*e.key, e.rotated)).collect::<Vec<_>>())
        .collect();
    let mut rotated = 0;
    for &(key, was_rotated) in &keys {
        let piece = key.piece() as usize;
        let r = key.rect();
        let level = rect_at_mip(&scene.pieces[piece].rect, key.mip());
        let request = BlendRequest::sub_rect(
            scene.texture_of(&scene.pieces[piece]),
            scene.illumination.get(piece).unwrap_or(&unlit),
            key.mip(),
            (level.su, level.sv),
            (i32::from(r.x), i32::from(r.y)),
            u32::from(r.width),
            u32::from(r.height),
        );
        let (w, h) = (usize::from(r.width), usize::from(r.height));
        let mut want = vec![Rgb565::BLACK; w * h];
        blend_reference(&request, &mut want, w).unwrap();
        let s = cache.peek(&key).expect("a listed key is live");
        assert_eq!(s.placement.rotated, was_rotated);
        if s.placement.rotated {
            rotated += 1;
            assert_eq!((s.placement.width, s.placement.height), (r.height, r.width));
        } else {
            assert_eq!((s.placement.width, s.placement.height), (r.width, r.height));
        }
        for v in 0..r.height {
            for u in 0..r.width {
                assert_eq!(
                    *s.texel(u, v),
                    want[usize::from(v) * w + usize::from(u)],
                    "{key:?} at ({u}, {v}), rotated: {}",
                    s.placement.rotated
                );
            }
        }
    }
    (keys.len() as u64, rotated)
}

/// Renders `frames` frames 1/10 s apart at `w × h`, through a cache of
/// `config` (none: every surface blended uncached). With `check`, every
/// surface in the cache is compared with its key's blend after each frame.
fn fly_through(
    scene: &Scene,
    path: &CameraPath,
    config: Option<CacheConfig>,
    options: RenderOptions,
    frames: usize,
    (w, h): (u32, u32),
    check: bool,
) -> (Vec<Frame>, Vec<FrameStats>) {
    let mut cache = config.map(|c| Cache::new(c).unwrap());
    let mut r = Renderer::new(scene, options).unwrap();
    let (mut out, mut stats) = (Vec::new(), Vec::new());
    let (mut checked, mut rotated) = (0, 0);
    for pose in path.frames(10.0, frames) {
        let mut frame = Frame::new(w, h);
        stats.push(
            r.render(cache.as_mut(), &Camera::new(pose, w, h), &mut frame)
                .unwrap(),
        );
        if check && let Some(c) = &cache {
            let (n, k) = check_contents(scene, c);
            checked += n;
            rotated += k;
        }
        out.push(frame);
    }
    if check {
        assert!(checked > 0, "no surface checked");
        println!("checked {checked} cached surfaces, {rotated} of them rotated");
    }
    (out, stats)
}

fn sum(stats: &[FrameStats], f: fn(&FrameStats) -> u64) -> u64 {
    stats.iter().map(f).sum()
}

fn assert_same(a: &[Frame], b: &[Frame], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let differ = x
            .pixels
            .iter()
            .zip(&y.pixels)
            .filter(|(p, q)| p != q)
            .count();
        assert!(differ == 0, "frame {i}: {differ} pixels differ ({what})");
    }
}

#[test]
fn rotated_slots_draw_the_same_pixels() {
    let (scene, path) = builtin();
    for texturing in [Texturing::Affine16, Texturing::PerPixel] {
        let o = direct(texturing);
        let size = (W, H);
        let (plain, sp) = fly_through(
            scene,
            path,
            Some(config(64 << 20, false, 0)),
            o,
            40,
            size,
            false,
        );
        let (rot, sr) = fly_through(
            scene,
            path,
            Some(config(64 << 20, true, 0)),
            o,
            40,
            size,
            texturing == Texturing::Affine16,
        );
        let (none, _) = fly_through(scene, path, None, o, 40, size, false);
        // Nothing refused: every piece of both runs is drawn from the cache.
        assert_eq!(sum(&sp, |s| s.rejects) + sum(&sr, |s| s.rejects), 0);
        assert_eq!(sum(&sp, |s| s.rotated), 0, "rotate off rotates nothing");
        let drawn_rotated = sum(&sr, |s| s.rotated);
        let drawn = sum(&sr, |s| s.visible);
        println!("{texturing:?}: {drawn_rotated} of {drawn} pieces drawn from rotated slots");
        assert!(
            drawn_rotated * 50 > drawn,
            "too few rotated slots to test: {drawn_rotated} of {drawn}"
        );
        assert_same(&rot, &plain, "rotate on against off");
        assert_same(&rot, &none, "rotate on against no cache");
    }
}

#[test]
fn a_thrashing_rotated_cache_draws_the_same_pixels() {
    let (scene, path) = builtin();
    let o = direct(Texturing::Affine16);
    let (rot, sr) = fly_through(
        scene,
        path,
        Some(config(640 << 10, true, 0)),
        o,
        40,
        (W, H),
        true,
    );
    let (none, _) = fly_through(scene, path, None, o, 40, (W, H), false);
    assert!(
        sum(&sr, |s| s.evictions) > 100,
        "the small cache must thrash"
    );
    assert!(sum(&sr, |s| s.rotated) > 0);
    assert_same(&rot, &none, "small rotated cache against no cache");
}

#[test]
fn compaction_moves_surfaces_without_changing_a_pixel() {
    let (scene, path) = builtin();
    let o = direct(Texturing::Affine16);
    let frames = 150;
    let (none, _) = fly_through(scene, path, None, o, frames, (W, H), false);
    for rotate in [false, true] {
        // Small and with the layout's fixed pages, so that pages fill with
        // gaps that compaction joins (with re-division on, emptied pages
        // give their rows back instead, and moves are rarer still).
        let c = CacheConfig {
            redivide: false,
            ..config(384 << 10, rotate, 1 << 20)
        };
        let (got, stats) = fly_through(scene, path, Some(c), o, frames, (W, H), true);
        let moves = sum(&stats, |s| s.moves);
        let first = stats.iter().position(|s| s.moves > 0);
        let hits_after = first.map_or(0, |i| sum(&stats[i + 1..], |s| s.hits));
        println!("rotate {rotate}: {moves} moves, {hits_after} hits after the first");
        assert!(moves > 0, "compaction must move surfaces");
        assert!(hits_after > 0, "and frames after a move must hit");
        assert_same(&got, &none, "move budget against no cache");
    }
}

#[test]
fn oa_dm1_rotated_draws_the_same_pixels() {
    let Some(scene) = surfcache_world::test_data::openarena_scene(
        "oa_dm1_rotated_draws_the_same_pixels",
        "oa_dm1",
    ) else {
        return;
    };
    let (_, path) = scene_tour(&scene).expect("oa_dm1 has a tour");
    let o = direct(Texturing::Affine16);
    let (size, frames) = ((320, 240), 30);
    let (plain, sp) = fly_through(
        &scene,
        &path,
        Some(config(8 << 20, false, 0)),
        o,
        frames,
        size,
        false,
    );
    // Rotation and compaction together, in a cache small enough to evict
    // (with the layout's fixed pages, as above).
    let c = CacheConfig {
        redivide: false,
        ..config(2 << 20, true, 1 << 20)
    };
    let (rot, sr) = fly_through(&scene, &path, Some(c), o, frames, size, true);
    let (none, _) = fly_through(&scene, &path, None, o, frames, size, false);
    assert_eq!(sum(&sp, |s| s.rotated), 0);
    let (rotated, moves) = (sum(&sr, |s| s.rotated), sum(&sr, |s| s.moves));
    println!(
        "oa_dm1: {rotated} of {} pieces drawn from rotated slots, {moves} moves",
        sum(&sr, |s| s.visible)
    );
    // (Compaction moves few surfaces on this short tour, some frames none:
    // its own test is the built-in scene's above.)
    assert!(rotated > 0, "no rotated slot drawn");
    assert_same(&rot, &plain, "oa_dm1 rotate on against off");
    assert_same(&rot, &none, "oa_dm1 rotate on against no cache");
}
