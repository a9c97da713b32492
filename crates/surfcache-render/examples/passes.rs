//! Times the renderer's passes on one fly-through, for profiling
//! (`perf record`, `valgrind --tool=callgrind`) and for checking that a
//! change leaves every pixel as it was (the printed hash covers every pixel
//! of every timed frame).
//!
//! `cargo run --release -p surfcache-render --example passes -- [MAP|builtin]
//! [--size WxH] [--frames N] [--cache-mb MB|none] [--threads T]
//! [--rotate] [--move-budget TEXELS] [--row-padding TEXELS] [--laps L]
//! [--frame F]`
//!
//! With `--frame F` only frame `F` of the `N`-frame tour is rendered, every
//! lap: a heavy frame, found in `surfcache run`'s `frames.csv`, profiled alone.
//!
//! With `--laps L` the timed lap is flown `L` times and each frame's stages
//! count at their fastest of the `L`: on a machine shared with other jobs
//! that is what the code costs, the rest being time the others took.

use std::time::Duration;

use surfcache::CacheConfig;
use surfcache_render::{Cache, Camera, Frame, FrameStats, PercentilesMs, RenderOptions, Renderer};
use surfcache_world::tour::scene_tour;
use surfcache_world::{Assets, BuiltinOptions, LoadOptions, builtin_scene, default_base};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut map = "builtin".to_string();
    let (mut w, mut h, mut frames, mut cache_mb, mut threads) = (1920, 1080, 100, Some(32), 0);
    let (mut rotate, mut move_budget, mut laps) = (false, 0, 1usize);
    let mut row_padding = CacheConfig::default().row_padding;
    let mut only: Option<usize> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--size" => {
                let v = value()?;
                let (a, b) = v.split_once('x').ok_or("--size is WIDTHxHEIGHT")?;
                (w, h) = (a.parse()?, b.parse()?);
            }
            "--frames" => frames = value()?.parse()?,
            "--cache-mb" => {
                let v = value()?;
                cache_mb = if v == "none" { None } else { Some(v.parse()?) };
            }
            "--threads" => threads = value()?.parse()?,
            "--rotate" => rotate = true,
            "--move-budget" => move_budget = value()?.parse()?,
            "--row-padding" => row_padding = value()?.parse()?,
            "--laps" => laps = value()?.parse::<usize>()?.max(1),
            "--frame" => only = Some(value()?.parse()?),
            _ if a.starts_with("--") => return Err(format!("unknown flag {a}").into()),
            _ => map = a,
        }
    }
    let (scene, path) = if map == "builtin" {
        builtin_scene(&BuiltinOptions::default())
    } else {
        let base = default_base(None).ok_or("no OpenArena data")?;
        let (scene, _) = Assets::open(base)?.load_scene(&map, &LoadOptions::default())?;
        let (_, path) = scene_tour(&scene)?;
        (scene, path)
    };
    let mut poses = path.frames(30.0, frames);
    if let Some(f) = only {
        let pose = *poses
            .get(f)
            .ok_or(format!("--frame {f}: the tour has {frames} frames"))?;
        poses = vec![pose];
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let mut cache = match cache_mb {
            Some(mb) => Some(Cache::new(CacheConfig {
                rotate,
                move_budget,
                row_padding,
                ..CacheConfig::with_budget(mb << 20)
            })?),
            None => None,
        };
        let mut r = Renderer::new(&scene, RenderOptions::default())?;
        let mut frame = Frame::new(w, h);
        let mut lap = |cache: &mut Option<Cache>, hash: &mut u64| -> Vec<FrameStats> {
            poses
                .iter()
                .map(|&p| {
                    let s = r
                        .render(cache.as_mut(), &Camera::new(p, w, h), &mut frame)
                        .expect("valid camera");
                    // Four pixels a multiply, to keep the hash's share of a
                    // profile small.
                    for px in frame.pixels.chunks(4) {
                        let word = px.iter().fold(0u64, |w, p| w << 16 | u64::from(p.0));
                        *hash = (*hash ^ word).wrapping_mul(0x100_0000_01b3);
                    }
                    s
                })
                .collect()
        };
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        let warm = lap(&mut cache, &mut 0); // warm-up lap
        let mut s = lap(&mut cache, &mut hash);
        for _ in 1..laps {
            for (best, again) in s.iter_mut().zip(lap(&mut cache, &mut 0)) {
                best.visibility = best.visibility.min(again.visibility);
                best.build = best.build.min(again.build);
                best.raster = best.raster.min(again.raster);
                best.total = best.total.min(again.total);
            }
        }
        let rotated: u64 = warm.iter().chain(&s).map(|x| x.rotated).sum();
        let moves: u64 = warm.iter().chain(&s).map(|x| x.moves).sum();
        let n = s.len() as f64;
        let ms = |f: fn(&FrameStats) -> Duration| {
            s.iter().map(|x| f(x).as_secs_f64()).sum::<f64>() * 1e3 / n
        };
        let frame_ms = PercentilesMs::of(s.iter().map(|x| x.total));
        let mut order: Vec<usize> = (0..s.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(s[i].total));
        let slowest = order.first().map_or(0, |&i| only.unwrap_or(i));
        if std::env::var_os("PASSES_SLOWEST").is_some() {
            for &i in order.iter().take(5) {
                let x = &s[i];
                println!(
                    "  frame {i}: {:.3} ms (visibility {:.3}, build {:.3}, raster {:.3}), drawn {}, visible {}, texels built {}",
                    x.total.as_secs_f64() * 1e3,
                    x.visibility.as_secs_f64() * 1e3,
                    x.build.as_secs_f64() * 1e3,
                    x.raster.as_secs_f64() * 1e3,
                    x.drawn,
                    x.visible,
                    x.texels_built,
                );
            }
        }
        println!(
            "frame ms p50 {:.3}, p99 {:.3} ({:.2}x), the slowest frame {}",
            frame_ms.p50,
            frame_ms.p99,
            frame_ms.p99 / frame_ms.p50,
            slowest,
        );
        println!(
            "{map} {w}x{h} {frames} frames, cache {}: {:.1} fps, ms/frame {:.2} (visibility {:.2}, build {:.2}, raster {:.2}), pieces drawn rotated {rotated}, moves {moves}, pixel hash {hash:016x}",
            cache_mb.map_or("none".into(), |mb| format!("{mb} MiB")),
            n / (ms(|x| x.total) * n / 1e3),
            ms(|x| x.total),
            ms(|x| x.visibility),
            ms(|x| x.build),
            ms(|x| x.raster),
        );
        Ok(())
    })
    .map_err(|e| e as Box<dyn std::error::Error>)
}
