//! What texturing a window's 32-bit pixels costs against RGB565: the
//! built-in scene's tour rendered by two renderers, each on its own cache,
//! frame by frame in turn, one into a [`Frame`] (`Renderer::render`, as
//! `surfcache run`), the other into `0x00RRGGBB` pixels
//! (`Renderer::render_into` with `u32`, as `surfcache view`); each frame's
//! stages count at their fastest of the laps.
//!
//! `cargo run --release -p surfcache-render --example window_pixels --
//! [WxH [THREADS [LAPS]]]` (640x480, one thread a core, 5 laps)

use std::time::Duration;

use surfcache::CacheConfig;
use surfcache_render::{Cache, Camera, Frame, RenderOptions, Renderer, xrgb8888};
use surfcache_world::{BuiltinOptions, builtin_scene};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (w, h): (u32, u32) = match args.next() {
        Some(s) => {
            let (a, b) = s.split_once('x').ok_or("size as WxH")?;
            (a.parse()?, b.parse()?)
        }
        None => (640, 480),
    };
    let threads: usize = args.next().map_or(Ok(0), |a| a.parse())?;
    let laps: usize = args.next().map_or(Ok(5), |a| a.parse())?;
    let (scene, path) = builtin_scene(&BuiltinOptions::default());
    let poses = path.frames(30.0, 300);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let new = |o| Renderer::new(&scene, o);
    let (mut rgb565, mut xrgb) = (
        new(RenderOptions::default())?,
        new(RenderOptions::default())?,
    );
    let cache = || Cache::new(CacheConfig::with_budget(32 << 20));
    let (mut c565, mut cx) = (cache()?, cache()?);
    let mut frame = Frame::new(w, h);
    let mut window = vec![0u32; w as usize * h as usize];
    // Per frame, fastest raster and total of each: [RGB565, u32].
    let mut best = vec![[[Duration::MAX; 2]; 2]; poses.len()];
    let mut differ = 0usize;
    pool.install(|| -> Result<(), surfcache_render::RenderError> {
        for lap in 0..=laps {
            for (i, &p) in poses.iter().enumerate() {
                let cam = Camera::new(p, w, h);
                let a = rgb565.render(Some(&mut c565), &cam, &mut frame)?;
                let b = xrgb.render_into(Some(&mut cx), &cam, &mut window)?;
                if lap == 0 {
                    // The warm-up lap: the two are the same picture.
                    differ += (frame.pixels.iter().zip(&window))
                        .filter(|&(&p, &q)| xrgb8888(p) != q)
                        .count();
                    continue;
                }
                for (k, s) in [a, b].iter().enumerate() {
                    best[i][k][0] = best[i][k][0].min(s.raster);
                    best[i][k][1] = best[i][k][1].min(s.total);
                }
            }
        }
        Ok(())
    })?;
    let ms = |k: usize, j: usize| {
        best.iter().map(|x| x[k][j].as_secs_f64()).sum::<f64>() * 1e3 / poses.len() as f64
    };
    println!(
        "{w}x{h}, {} threads, {} frames, fastest of {laps} laps: RGB565 raster {:.3} ms, total {:.3} ms; \
         0x00RRGGBB raster {:.3} ms, total {:.3} ms; {differ} pixels differ",
        pool.current_num_threads(),
        poses.len(),
        ms(0, 0),
        ms(0, 1),
        ms(1, 0),
        ms(1, 1),
    );
    Ok(())
}
