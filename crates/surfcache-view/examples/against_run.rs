//! The viewer's frame rate against `surfcache run`'s, measured in one run.
//!
//! ```sh
//! xvfb-run -a cargo run --release -p surfcache-view --example against_run [-- FRAMES [WxH [plain|WORKERS]]]
//! ```
//!
//! (600 frames at 640×480 without arguments; after the size, `plain` puts
//! the viewer on a pool of `run`'s kind, its window thread outside, and a
//! number on [`surfcache_view::pool`] of that many workers instead of one
//! per core.)
//!
//! The viewer flies the built-in scene's tour in a window (HUD off), and
//! after each of its frames the recorder renders the same camera again
//! with a second renderer on a second cache, off screen, as `surfcache
//! run` does. The two alternate frame by frame, so that on a machine
//! shared with other work both see the same load, and the ratio is what
//! the load does not change. The viewer's time of a frame is the time from
//! the end of one recorder call to the start of the next: rendering
//! (straight into the window's pixels), the wait for the window's
//! buffer, present and the window's event loop, everything but the
//! measuring itself. `run`'s is the renderer's own time of its frame
//! (`FrameStats::total`, what `run`'s `fps` counts); its loop's is that
//! render with the hand-off to the pool and back (`pool.install`), which
//! `run` pays as well but does not count.

mod common;

use std::cell::RefCell;
use std::time::{Duration, Instant};

use surfcache::CacheConfig;
use surfcache_render::{BuildBudget, Cache, Frame, RenderOptions, Renderer};
use surfcache_view::{CacheSource, FrameRecord, ViewOptions, view};
use surfcache_world::{BuiltinOptions, builtin_scene};

/// Frames at the start left out of both (the cache filling, the window
/// mapping).
const WARM: u64 = 30;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let frames: u32 = args.next().map_or(Ok(600), |a| a.parse())?;
    let (w, h) = common::size_arg(args.next())?;
    let (scene, path) = builtin_scene(&BuiltinOptions::default());
    let options = RenderOptions {
        build_budget: BuildBudget::Auto,
        ..RenderOptions::default()
    };
    // Both caches hold every surface of the tour at this size (as `run`'s
    // `--cache-mb auto` does), so neither renders with rejects.
    let config = CacheConfig::with_budget(32 << 20);
    // `run`'s pool for the render off screen, the viewer's for the window.
    let pool = rayon::ThreadPoolBuilder::new().build()?;
    let view_pool = match args.next().as_deref() {
        Some("plain") => rayon::ThreadPoolBuilder::new().build()?,
        Some(n) => surfcache_view::pool(n.parse()?)?,
        None => surfcache_view::pool(0)?,
    };

    let mut offscreen = Renderer::new(&scene, options)?;
    let mut offscreen_cache = Cache::new(config.clone())?;
    let mut offscreen_frame = Frame::new(w, h);
    let last_end = RefCell::new(None::<Instant>);
    let (mut view_time, mut run_time) = (Duration::ZERO, Duration::ZERO);
    let mut run_loop_time = Duration::ZERO;
    let mut measured = 0u64;
    let mut record = |f: &FrameRecord<'_>| -> Result<(), String> {
        let start = Instant::now();
        let between = last_end.borrow().map(|end| start - end);
        offscreen.set_time(f.index as f64 / 30.0);
        let handed = Instant::now();
        let stats = pool
            .install(|| {
                offscreen.render(Some(&mut offscreen_cache), f.camera, &mut offscreen_frame)
            })
            .map_err(|e| e.to_string())?;
        let back = handed.elapsed();
        if f.index > WARM
            && let Some(between) = between
        {
            view_time += between;
            run_time += stats.total;
            run_loop_time += back;
            measured += 1;
        }
        *last_end.borrow_mut() = Some(Instant::now());
        Ok(())
    };
    let summary = view(
        Renderer::new(&scene, options)?,
        CacheSource::Keep(Box::new(Cache::new(config)?)),
        &|t| path.sample(t),
        &view_pool,
        &mut record,
        ViewOptions {
            size: (w, h),
            autopilot: true,
            frames: Some(frames),
            hud: false,
            ..ViewOptions::default()
        },
    )?;
    let n = measured.max(1) as f64;
    let view_ms = view_time.as_secs_f64() * 1000.0 / n;
    let run_ms = run_time.as_secs_f64() * 1000.0 / n;
    let run_loop_ms = run_loop_time.as_secs_f64() * 1000.0 / n;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "{measured} frames of {w}x{h}, {} threads (the viewer: its window thread one more), load average {}",
        pool.current_num_threads(),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "view {view_ms:.3} ms a frame ({:.0} fps; its renders {:.3} ms, the window's buffer and \
         present {:.3} ms), run {run_ms:.3} ms ({:.0} fps): view at {:.1} % of run's rate",
        1000.0 / view_ms,
        summary.render_seconds * 1000.0 / summary.frames.max(1) as f64,
        summary.present_seconds * 1000.0 / summary.frames.max(1) as f64,
        1000.0 / run_ms,
        100.0 * run_ms / view_ms
    );
    println!(
        "run's loop (the render handed to the pool and back, as `run` does it) {run_loop_ms:.3} ms \
         ({:.0} fps): view at {:.1} % of its rate",
        1000.0 / run_loop_ms,
        100.0 * run_loop_ms / view_ms
    );
    Ok(())
}
