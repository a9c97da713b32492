//! The per-frame build budget on the built-in scene: the cap holds, deferred
//! surfaces are built within four frames, the pixels drawn coarser are
//! counted exactly, and `sizing` gives a cache that takes a frame whole.

use std::sync::OnceLock;

use surfcache::CacheConfig;
use surfcache_render::{
    BuildBudget, Cache, Camera, Frame, FrameStats, RenderOptions, Renderer, sizing,
};
use surfcache_world::{BuiltinOptions, CameraPath, CameraPose, Scene, builtin_scene};

const W: u32 = 320;
const H: u32 = 240;
/// The largest surface: the most a build can cross the budget by.
const ONE_SURFACE: u64 = 256 * 256;

fn builtin() -> &'static (Scene, CameraPath) {
    static SCENE: OnceLock<(Scene, CameraPath)> = OnceLock::new();
    SCENE.get_or_init(|| builtin_scene(&BuiltinOptions::default()))
}

fn big_cache() -> Cache {
    Cache::new(CacheConfig::with_budget(64 << 20)).unwrap()
}

fn options(budget: BuildBudget) -> RenderOptions {
    RenderOptions {
        build_budget: budget,
        ..RenderOptions::default()
    }
}

/// Renders `poses` in order with one renderer and cache.
fn render_all(
    scene: &Scene,
    cache: &mut Cache,
    budget: BuildBudget,
    poses: &[CameraPose],
) -> Vec<FrameStats> {
    let mut r = Renderer::new(scene, options(budget)).unwrap();
    let mut frame = Frame::new(W, H);
    poses
        .iter()
        .map(|p| {
            r.render(Some(cache), &Camera::new(*p, W, H), &mut frame)
                .unwrap()
        })
        .collect()
}

fn built(s: &FrameStats) -> u64 {
    s.texels_built + s.texels_direct
}

#[test]
fn no_frame_builds_more_than_the_budget_and_one_surface() {
    let (scene, path) = builtin();
    let poses = path.frames(30.0, 120);
    let free = render_all(scene, &mut big_cache(), BuildBudget::Unlimited, &poses);
    let n = 40_000;
    let peak = free.iter().map(built).max().unwrap();
    assert!(
        peak > n + ONE_SURFACE,
        "the fly-through must need more than the budget: {peak}"
    );
    let capped = render_all(scene, &mut big_cache(), BuildBudget::Texels(n), &poses);
    for (i, s) in capped.iter().enumerate() {
        assert!(built(s) <= n + ONE_SURFACE, "frame {i}: {s:?}");
        assert_eq!(s.build_budget, Some(n));
    }
    assert!(capped.iter().map(|s| s.deferred).sum::<u64>() > 0);
    // Without a budget nothing is deferred.
    assert!(
        free.iter()
            .all(|s| s.deferred == 0 && s.build_budget.is_none())
    );
}

#[test]
fn deferred_surfaces_are_built_within_four_frames() {
    // A scripted workload: the camera holds still for 6 frames, jumps
    // to another part of the path (a whole new view), and holds again.
    let (scene, path) = builtin();
    let (a, b) = (path.sample(1.0), path.sample(9.0));
    let poses: Vec<CameraPose> = [a; 6].into_iter().chain([b; 6]).collect();
    let free = render_all(scene, &mut big_cache(), BuildBudget::Unlimited, &poses);
    let (need_a, need_b) = (built(&free[0]), built(&free[6]));
    // A budget of a third of either view's surfaces.
    let n = need_a.min(need_b) / 3;
    let s = render_all(scene, &mut big_cache(), BuildBudget::Texels(n), &poses);
    for (start, need) in [(0, need_a), (6, need_b)] {
        assert!(need > 2 * n, "view at frame {start}: {need} texels");
        assert!(s[start].deferred > 0, "frame {start}: {:?}", s[start]);
        // Within four frames every surface is at its exact level, and stays.
        for (i, f) in s.iter().enumerate().skip(start).take(6) {
            assert!(f.deferral_age <= 4, "frame {i}: {f:?}");
            if i >= start + 4 {
                assert_eq!(
                    (f.deferred, f.pixels_coarser, f.deferral_age),
                    (0, 0, 0),
                    "frame {i}"
                );
            }
        }
    }
    // Auto, whose base is below the need here, raises the budget where the
    // deadline needs it: every view is exact within four frames.
    let base = BuildBudget::auto_texels(W, H);
    assert!(
        need_a.min(need_b) > 2 * base,
        "the base alone would be late"
    );
    let auto = render_all(scene, &mut big_cache(), BuildBudget::Auto, &poses);
    for start in [0, 6] {
        assert!(auto[start].deferred > 0);
        for (i, f) in auto.iter().enumerate().skip(start).take(6) {
            assert!(f.deferral_age <= 4, "frame {i}: {f:?}");
            assert!(f.build_budget.unwrap() >= base);
            if i >= start + 4 {
                assert_eq!((f.deferred, f.pixels_coarser), (0, 0), "frame {i}");
            }
        }
    }
    // The exact surfaces built add up to what the unlimited renderer built
    // (stand-ins aside): the budget spreads the work, it does not drop any.
    assert!(s.iter().map(built).sum::<u64>() >= need_a + need_b);
}

#[test]
fn pixels_drawn_coarser_are_counted_exactly() {
    let (scene, path) = builtin();
    let pose = path.sample(2.5);
    let camera = Camera::new(pose, W, H);
    let mut cache = big_cache();
    let mut r = Renderer::new(scene, options(BuildBudget::Texels(0))).unwrap();
    let mut frame = Frame::new(W, H);
    // Frame 1 blends stand-ins only (a budget of 0); frame 2 builds nothing
    // and draws every piece from them.
    let first = r.render(Some(&mut cache), &camera, &mut frame).unwrap();
    assert_eq!(first.hits, 0);
    assert!(first.texels_built > 0 && first.deferred == first.misses);
    let second = r.render(Some(&mut cache), &camera, &mut frame).unwrap();
    assert_eq!(second.texels_built, 0);
    // The scene is closed and no visible piece is at its texture's last
    // level here, so every covered pixel is drawn coarser.
    assert_eq!(second.pixels_covered, u64::from(W * H));
    assert_eq!(second.pixels_coarser, second.pixels_covered);
    assert_eq!(second.coarser, second.visible);
    assert_eq!(second.deferred, second.visible);
    assert_eq!(second.deferral_age, 2);
    // Lift the budget: exactly the deferred texels are built, and nothing
    // is drawn coarser any more.
    r.set_options(options(BuildBudget::Unlimited));
    let third = r.render(Some(&mut cache), &camera, &mut frame).unwrap();
    assert_eq!(third.texels_built, second.texels_deferred);
    assert_eq!(third.misses, second.deferred);
    assert_eq!((third.pixels_coarser, third.coarser), (0, 0));
    assert_eq!(third.deferral_age, 0);
    // And the picture is the one an unlimited renderer draws at once.
    let mut fresh = Renderer::new(scene, options(BuildBudget::Unlimited)).unwrap();
    let mut exact = Frame::new(W, H);
    fresh
        .render(Some(&mut big_cache()), &camera, &mut exact)
        .unwrap();
    assert!(frame == exact);
}

#[test]
fn an_auto_sized_cache_takes_the_frame_whole() {
    let (scene, path) = builtin();
    let poses = path.frames(30.0, 90);
    let cameras: Vec<Camera> = poses.iter().map(|p| Camera::new(*p, W, H)).collect();
    let mut probe = Renderer::new(scene, RenderOptions::default()).unwrap();
    let sampled: Vec<Camera> = cameras.iter().step_by(6).copied().collect();
    let density = sizing::measure_density(&mut probe, &sampled).unwrap();
    assert!(density > 0.5, "{density}");
    let ws = probe.working_set(&cameras[0]).unwrap();
    assert_eq!(ws.pixels, u64::from(W * H));
    assert!(ws.texels >= ws.pixels_covered, "a texel per pixel at least");
    let bytes = sizing::auto_cache_bytes(W, H, density);
    let mut cache = Cache::new(CacheConfig::with_budget(bytes)).unwrap();
    let s = render_all(scene, &mut cache, BuildBudget::Unlimited, &poses);
    let requests: u64 = s.iter().map(|s| s.requests).sum();
    let rejects: u64 = s.iter().map(|s| s.rejects).sum();
    assert!(
        rejects * 100 < requests,
        "{rejects} rejects of {requests} requests in {bytes} bytes"
    );
    // A quarter of it refuses more: the rule is not oversized by far.
    let mut half = Cache::new(CacheConfig::with_budget(bytes / 4)).unwrap();
    let s = render_all(scene, &mut half, BuildBudget::Unlimited, &poses);
    assert!(s.iter().map(|s| s.rejects).sum::<u64>() > rejects);
}
