//! Frames per second of the renderer, cached against blending every visible
//! surface every frame, at 1 and 2 threads, on the built-in scene and on
//! oa_dm1 (when OpenArena is installed). A plain timing loop (`harness =
//! false`): whole frames are milliseconds long, and the ratios are what
//! matter, measured in one run on the same frames.
//!
//! `cargo bench -p surfcache-render [-- [--size WxH] [--cache-mb A,B] FRAMES
//! [MAP…]]` (defaults: 640x480, 2 and 8 MiB, 300 frames, builtin and
//! oa_dm1); prints Markdown.

use surfcache::CacheConfig;
use surfcache_render::{
    Cache, Camera, FlightSummary, Frame, FrameStats, RenderOptions, Renderer, Texturing,
};
use surfcache_world::tour::scene_tour;
use surfcache_world::{
    Assets, BuiltinOptions, CameraPose, LoadOptions, Scene, builtin_scene, default_base,
};

struct Run {
    fps: f64,
    vis: f64,
    build: f64,
    raster: f64,
    hit_rate: f64,
    rejects: u64,
    built: f64,
}

fn measure(
    (w, h): (u32, u32),
    scene: &Scene,
    poses: &[CameraPose],
    cache_mb: Option<usize>,
    options: RenderOptions,
    threads: usize,
) -> Run {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut cache = cache_mb.map(|mb| Cache::new(CacheConfig::with_budget(mb << 20)).unwrap());
        let mut r = Renderer::new(scene, options).unwrap();
        let mut frame = Frame::new(w, h);
        let mut go = |cache: &mut Option<Cache>| -> Vec<FrameStats> {
            poses
                .iter()
                .map(|&p| {
                    r.render(cache.as_mut(), &Camera::new(p, w, h), &mut frame)
                        .unwrap()
                })
                .collect()
        };
        go(&mut cache); // warm-up lap: the cache fills, buffers grow
        let s = go(&mut cache);
        let f = FlightSummary::of(&s);
        Run {
            fps: f.fps,
            vis: f.ms_per_frame.visibility,
            build: f.ms_per_frame.build,
            raster: f.ms_per_frame.raster,
            hit_rate: f.hit_rate,
            rejects: f.rejects,
            built: s
                .iter()
                .map(|x| (x.texels_built + x.texels_direct) as f64)
                .sum::<f64>()
                / s.len() as f64,
        }
    })
}

/// Share of pixels that differ between affine-16 and per-pixel texturing,
/// and the mean difference of the differing ones in 8-bit RGB units.
fn texturing_error((w, h): (u32, u32), scene: &Scene, poses: &[CameraPose]) -> (f64, f64) {
    let mut cache = Cache::new(CacheConfig::with_budget(64 << 20)).unwrap();
    let mut fast = Renderer::new(scene, RenderOptions::default()).unwrap();
    let mut exact = Renderer::new(
        scene,
        RenderOptions {
            texturing: Texturing::PerPixel,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let (mut a, mut b) = (Frame::new(w, h), Frame::new(w, h));
    let (mut differ, mut total, mut diff_sum) = (0u64, 0u64, 0f64);
    for &p in poses.iter().step_by(10) {
        let c = Camera::new(p, w, h);
        fast.render(Some(&mut cache), &c, &mut a).unwrap();
        exact.render(Some(&mut cache), &c, &mut b).unwrap();
        for (x, y) in a.pixels.iter().zip(&b.pixels) {
            total += 1;
            if x != y {
                differ += 1;
                let (x, y) = (x.to_rgb8(), y.to_rgb8());
                diff_sum += (0..3)
                    .map(|i| (f64::from(x[i]) - f64::from(y[i])).abs())
                    .sum::<f64>()
                    / 3.0;
            }
        }
    }
    (
        100.0 * differ as f64 / total.max(1) as f64,
        diff_sum / differ.max(1) as f64,
    )
}

fn main() {
    let mut size = (640, 480);
    let mut caches = vec![2usize, 8];
    let mut args = Vec::new();
    let mut it = std::env::args().skip(1).filter(|a| a != "--bench");
    while let Some(a) = it.next() {
        match a.as_str() {
            "--size" => {
                let v = it.next().expect("--size WIDTHxHEIGHT");
                let (w, h) = v.split_once('x').expect("--size WIDTHxHEIGHT");
                size = (w.parse().expect("a width"), h.parse().expect("a height"));
            }
            "--cache-mb" => {
                let v = it.next().expect("--cache-mb A,B");
                caches = v.split(',').map(|m| m.parse().expect("MiB")).collect();
            }
            _ => args.push(a),
        }
    }
    let frames: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(300);
    let mut maps: Vec<String> = args.iter().skip(1).cloned().collect();
    if maps.is_empty() {
        maps = vec!["builtin".into(), "oa_dm1".into()];
    }
    println!("{}x{}, {frames} frames", size.0, size.1);
    println!(
        "| scene | cache | threads | fps | vis ms | build ms | raster ms | build share | hit rate | rejects/frame | texels blended/frame |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for map in &maps {
        let (scene, path) = if map == "builtin" {
            builtin_scene(&BuiltinOptions::default())
        } else {
            let Some(base) = default_base(None) else {
                println!("| {map} | skipped: no OpenArena data |");
                continue;
            };
            let (scene, _) = Assets::open(base)
                .unwrap()
                .load_scene(map, &LoadOptions::default())
                .unwrap();
            let (_, path) = scene_tour(&scene).unwrap();
            (scene, path)
        };
        let poses = path.frames(30.0, frames);
        for threads in [1, 2] {
            let mut cached_fps = Vec::new();
            let configs = caches.iter().map(|&mb| Some(mb)).chain([None]);
            for cache in configs {
                let r = measure(
                    size,
                    &scene,
                    &poses,
                    cache,
                    RenderOptions::default(),
                    threads,
                );
                let label = cache.map_or("none: blend every frame".to_string(), |mb| {
                    format!("{mb} MiB")
                });
                let total = r.vis + r.build + r.raster;
                println!(
                    "| {map} | {label} | {threads} | {:.0} | {:.2} | {:.2} | {:.2} | {:.0} % | {:.1} % | {:.1} | {:.0} |",
                    r.fps,
                    r.vis,
                    r.build,
                    r.raster,
                    100.0 * r.build / total,
                    100.0 * r.hit_rate,
                    r.rejects as f64 / frames as f64,
                    r.built
                );
                match cache {
                    Some(_) => cached_fps.push(r.fps),
                    None => println!(
                        "| {map} | speed-up of the cache | {threads} | {} |",
                        cached_fps
                            .iter()
                            .zip(&caches)
                            .map(|(f, mb)| format!("{:.2}× ({mb} MiB)", f / r.fps))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                }
            }
        }
        let (pct, mean) = texturing_error(size, &scene, &poses);
        println!(
            "| {map} | affine-16 vs per-pixel: {pct:.2} % of pixels differ, by {mean:.1}/255 on average |"
        );
    }
}
