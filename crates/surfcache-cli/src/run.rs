//! `surfcache run [MAP]`: the main job. Flies through a map (or the
//! built-in scene) with the software renderer on the surface cache, and
//! writes what it saw and measured:
//!
//! - `DIR/frames/NNNN.png`, every `--every`-th frame;
//! - `DIR/debugger.png`, the cache's pages at the end (the article's Figure 3);
//! - `DIR/frames.csv`, one row of statistics per frame;
//! - `DIR/stats.json`, the summary; the same summary is printed as a table.
//!
//! `surfcache trace` (in `trace.rs`) flies the same path and writes the
//! requests instead.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use surfcache_render::{
    Cache, Camera, Fallback, Frame, FrameStats, RenderOptions, Renderer, Texturing, fly,
};
use surfcache_texels::Rgb565;
use surfcache_world::{
    Assets, BuiltinOptions, CameraPath, DensityMode, LoadOptions, Scene, builtin_scene,
    default_base,
};

use crate::debugger::write_debugger;
use crate::options::CacheArgs;

/// What to fly through and how: shared by `run` and `trace`.
#[derive(clap::Args, Debug, Clone)]
pub struct FlyArgs {
    /// A map name (`oa_dm1`) looked up as `maps/NAME.bsp` in the base folder,
    /// or a `.bsp` file; without one, the built-in scene.
    pub map: Option<String>,
    /// The folder of `.pk3` files (default: `$SURFCACHE_BASE`, else Debian's
    /// OpenArena folder if it exists).
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// Frames to render.
    #[arg(long, default_value = "600", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: u32,
    /// Frame size, WIDTHxHEIGHT (each 1..=8192).
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    pub size: Size,
    /// Frames per second of the fly-through's clock (the camera moves
    /// 200 units a second): the time step between frames, not a speed limit.
    #[arg(long, default_value = "30", value_parser = parse_fps)]
    pub fps: f32,
    /// Added to log2(texels per pixel) before choosing the mip level:
    /// positive is blurrier and cheaper.
    #[arg(long, default_value = "0", allow_hyphen_values = true, value_parser = parse_bias)]
    pub mip_bias: f32,
    /// Cache only the part of each piece inside the view frustum, widened to
    /// blocks of this many texels (0: whole pieces).
    #[arg(long, default_value = "0", value_parser = clap::value_parser!(u16).range(0..=256))]
    pub visible_block: u16,
    /// When the cache refuses a surface: `coarser[:LEVELS]` tries up to
    /// LEVELS (default 2) coarser mip levels, then blends it uncached;
    /// `direct` blends it uncached at once.
    #[arg(long, default_value = "coarser", value_parser = parse_fallback)]
    pub fallback: Fallback,
    /// Perspective correction: `affine16` (exact every 16 pixels, as Quake)
    /// or `per-pixel`.
    #[arg(long, default_value = "affine16", value_parser = parse_texturing)]
    pub texturing: Texturing,
    /// Texel density: `native` (the map's own mapping) or `ideal:D` (every
    /// face re-mapped to square texels at D texels per world unit, the
    /// article's first lever). The built-in scene has one density of its own.
    #[arg(long, default_value = "native", value_parser = crate::options::parse_density)]
    pub density: DensityMode,
    /// Threads for the parallel stages (0: one per core).
    #[arg(long, default_value = "0", value_parser = clap::value_parser!(u16).range(0..=256))]
    pub threads: u16,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// Flags of `surfcache run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub fly: FlyArgs,
    /// The folder for frames, the debugger picture, the CSV and the JSON.
    #[arg(long, default_value = "surfcache-run")]
    pub out: PathBuf,
    /// Write every K-th frame as a PNG (0: none).
    #[arg(long, default_value = "60")]
    pub every: u32,
    /// Blend every visible surface every frame, without the cache (the
    /// renderer the cache exists to beat).
    #[arg(long)]
    pub no_cache: bool,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Colour of pixels that no polygon and no sky covers (holes), `R,G,B`
    /// (0..=255 each): a garish one makes holes easy to see.
    #[arg(long, default_value = "20,24,40", value_parser = parse_rgb)]
    pub background: [u8; 3],
}

fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let bad = || format!("`{s}` is not a colour R,G,B with each of 0..=255 (e.g. 255,0,255)");
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut c = [0u8; 3];
    for (c, p) in c.iter_mut().zip(&parts) {
        *c = p.trim().parse::<u8>().map_err(|_| bad())?;
    }
    Ok(c)
}

/// A frame size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
}

fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT (e.g. 640x480)"))?;
    let side = |v: &str| -> Result<u32, String> {
        match v.trim().parse::<u32>() {
            Ok(n) if (1..=surfcache_render::camera::MAX_SIZE).contains(&n) => Ok(n),
            _ => Err(format!(
                "`{v}` in `{s}` is not a side of 1..={} pixels",
                surfcache_render::camera::MAX_SIZE
            )),
        }
    };
    Ok(Size {
        width: side(w)?,
        height: side(h)?,
    })
}

fn parse_fps(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (0.1..=10_000.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a frame rate in 0.1..=10000")),
    }
}

fn parse_bias(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (-8.0..=8.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a bias in -8..=8")),
    }
}

fn parse_fallback(s: &str) -> Result<Fallback, String> {
    match s.split_once(':') {
        None if s == "coarser" => Ok(Fallback::default()),
        None if s == "direct" => Ok(Fallback::Direct),
        Some(("coarser", n)) => match n.parse::<u32>() {
            Ok(n) if n <= 15 => Ok(Fallback::Coarser(n)),
            _ => Err(format!("`{n}` is not a number of levels in 0..=15")),
        },
        _ => Err(format!(
            "`{s}` is not a fallback: coarser[:LEVELS] or direct"
        )),
    }
}

fn parse_texturing(s: &str) -> Result<Texturing, String> {
    match s {
        "affine16" => Ok(Texturing::Affine16),
        "per-pixel" => Ok(Texturing::PerPixel),
        _ => Err(format!("`{s}` is not a texturing: affine16 or per-pixel")),
    }
}

/// A loaded scene and its camera path.
pub struct Flight {
    /// The scene.
    pub scene: Scene,
    /// The fly-through.
    pub path: CameraPath,
}

impl FlyArgs {
    /// Loads the scene (printing a line about warnings) and its path.
    pub fn load(&self) -> Result<Flight> {
        let Some(map) = &self.map else {
            let (scene, path) = builtin_scene(&BuiltinOptions::default());
            return Ok(Flight { scene, path });
        };
        let assets = match default_base(self.base.as_deref()) {
            Some(base) => Assets::open(&base)
                .with_context(|| format!("opening base folder {}", base.display()))?,
            None if Path::new(map).is_file() => Assets::none(),
            None => bail!(
                "no base folder for map `{map}`: pass --base DIR (the folder of .pk3 files), set \
                 SURFCACHE_BASE, or install the openarena packages"
            ),
        };
        let options = LoadOptions {
            density: self.density,
            ..LoadOptions::default()
        };
        let (scene, warnings) = assets
            .load_scene(map, &options)
            .with_context(|| format!("loading map `{map}`"))?;
        if warnings.total() > 0 {
            eprintln!(
                "{map}: {} warnings while loading ({})",
                warnings.total(),
                warnings
                    .counts
                    .iter()
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let Some(path) = fly::spawn_tour(&scene) else {
            bail!("map `{map}` has fewer than two spawn points: no fly-through to take");
        };
        Ok(Flight { scene, path })
    }

    /// The renderer's options these flags describe.
    pub fn render_options(&self) -> RenderOptions {
        RenderOptions {
            texturing: self.texturing,
            mip_bias: self.mip_bias,
            visible_block: self.visible_block,
            fallback: self.fallback,
            ..RenderOptions::default()
        }
    }

    /// The time of frame `i`, seconds.
    pub fn time(&self, i: u32) -> f64 {
        f64::from(i) / f64::from(self.fps)
    }

    /// The camera of frame `i`.
    pub fn camera(&self, path: &CameraPath, i: u32) -> Camera {
        Camera::new(
            path.sample(i as f32 / self.fps),
            self.size.width,
            self.size.height,
        )
    }

    /// A thread pool of `--threads` threads.
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(usize::from(self.threads))
            .build()
            .context("starting the thread pool")
    }

    /// The cache these flags describe.
    pub fn new_cache(&self) -> Result<Cache> {
        Cache::new(self.cache.config()).context("--cache-mb / --layout / --height-step")
    }
}

/// A progress bar over `frames` frames (hidden when stderr is not a terminal).
pub fn progress(frames: u32, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(u64::from(frames));
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} frames, {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// Texels built per frame, summarised.
#[derive(Serialize, Debug, Clone, Copy)]
pub struct Percentiles {
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Largest.
    pub max: u64,
}

fn percentiles(mut v: Vec<u64>) -> Percentiles {
    v.sort_unstable();
    let at = |q: f64| {
        if v.is_empty() {
            0
        } else {
            v[((v.len() - 1) as f64 * q).round() as usize]
        }
    };
    Percentiles {
        p50: at(0.5),
        p99: at(0.99),
        max: v.last().copied().unwrap_or(0),
    }
}

/// Mean milliseconds per frame of each stage.
#[derive(Serialize, Debug, Clone, Copy)]
pub struct StageMs {
    /// Culling, id and depth pass.
    pub visibility: f64,
    /// Mip levels, requests, placement, blending.
    pub build: f64,
    /// Texturing.
    pub raster: f64,
    /// The whole frame.
    pub total: f64,
}

/// `DIR/stats.json`.
#[derive(Serialize, Debug)]
pub struct RunSummary {
    /// The scene's name.
    pub scene: String,
    /// Pieces in the scene.
    pub pieces: usize,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Threads of the parallel stages.
    pub threads: usize,
    /// Whether surfaces were cached (false with `--no-cache`).
    pub cached: bool,
    /// Frames rendered.
    pub frames: u64,
    /// Frames per second of rendering alone (PNG writing excluded).
    pub fps: f64,
    /// Frames per second after the first tenth of the frames (a warm cache).
    pub fps_warm: f64,
    /// Requests to the cache.
    pub requests: u64,
    /// Requests found.
    pub hits: u64,
    /// Requests built.
    pub misses: u64,
    /// Requests refused.
    pub rejects: u64,
    /// hits / requests.
    pub hit_rate: f64,
    /// Pieces drawn at a coarser level after a reject.
    pub coarser: u64,
    /// Pieces blended uncached.
    pub direct: u64,
    /// Surfaces evicted.
    pub evictions: u64,
    /// Texels blended into the cache per frame.
    pub texels_built_per_frame: Percentiles,
    /// Texels blended outside the cache, all frames.
    pub texels_direct: u64,
    /// Waste as % of the cache's texels, sampled at the end of every frame, averaged.
    pub mean_waste_pct: f64,
    /// Free texels as %, averaged the same way.
    pub mean_free_pct: f64,
    /// Texels in the cache.
    pub cache_texels: u64,
    /// Pages in the cache.
    pub pages: u64,
    /// Mean pieces visible per frame.
    pub mean_visible: f64,
    /// Pixels covered by no polygon and no sky, all frames (0 inside a
    /// closed map).
    pub holes: u64,
    /// Frames with at least one hole pixel.
    pub frames_with_holes: u64,
    /// Pixels of sky (drawn outside the cache), all frames.
    pub sky_pixels: u64,
    /// The texel density: `native` or `ideal:D`.
    pub density: String,
    /// Mean stage times.
    pub ms_per_frame: StageMs,
    /// Share of frame time spent building surfaces, %.
    pub build_share_pct: f64,
}

/// Accumulates per-frame statistics into the summary.
pub struct Tally {
    stats: Vec<FrameStats>,
}

impl Tally {
    /// Empty.
    pub fn new() -> Tally {
        Tally { stats: Vec::new() }
    }

    /// One more frame.
    pub fn push(&mut self, s: FrameStats) {
        self.stats.push(s);
    }

    /// The summary.
    pub fn summary(
        &self,
        scene: &Scene,
        args: &FlyArgs,
        threads: usize,
        cache: Option<&Cache>,
    ) -> RunSummary {
        let f = &self.stats;
        let n = f.len().max(1) as f64;
        let sum = |g: fn(&FrameStats) -> u64| f.iter().map(g).sum::<u64>();
        let secs = |d: &[FrameStats]| d.iter().map(|s| s.total.as_secs_f64()).sum::<f64>();
        let total = secs(f);
        let warm = &f[f.len() / 10..];
        let ms = |g: fn(&FrameStats) -> Duration| {
            f.iter().map(|s| g(s).as_secs_f64()).sum::<f64>() * 1000.0 / n
        };
        let requests = sum(|s| s.requests);
        let hits = sum(|s| s.hits);
        let build = ms(|s| s.build);
        let frame_ms = ms(|s| s.total);
        let cs = cache.map(|c| c.stats());
        RunSummary {
            scene: scene.name.clone(),
            pieces: scene.pieces.len(),
            width: args.size.width,
            height: args.size.height,
            threads,
            cached: cache.is_some(),
            frames: f.len() as u64,
            fps: if total > 0.0 {
                f.len() as f64 / total
            } else {
                0.0
            },
            fps_warm: {
                let t = secs(warm);
                if t > 0.0 { warm.len() as f64 / t } else { 0.0 }
            },
            requests,
            hits,
            misses: sum(|s| s.misses),
            rejects: sum(|s| s.rejects),
            hit_rate: if requests > 0 {
                hits as f64 / requests as f64
            } else {
                0.0
            },
            coarser: sum(|s| s.coarser),
            direct: sum(|s| s.direct),
            evictions: sum(|s| s.evictions),
            texels_built_per_frame: percentiles(f.iter().map(|s| s.texels_built).collect()),
            texels_direct: sum(|s| s.texels_direct),
            mean_waste_pct: f.iter().map(|s| s.waste_pct).sum::<f64>() / n,
            mean_free_pct: f.iter().map(|s| s.free_pct).sum::<f64>() / n,
            cache_texels: cs.map_or(0, |s| s.cache_texels),
            pages: cs.map_or(0, |s| s.pages),
            mean_visible: sum(|s| s.visible) as f64 / n,
            holes: sum(|s| s.holes),
            frames_with_holes: f.iter().filter(|s| s.holes > 0).count() as u64,
            sky_pixels: sum(|s| s.sky_pixels),
            density: crate::options::density_flag(args.density),
            ms_per_frame: StageMs {
                visibility: ms(|s| s.visibility),
                build,
                raster: ms(|s| s.raster),
                total: frame_ms,
            },
            build_share_pct: if frame_ms > 0.0 {
                100.0 * build / frame_ms
            } else {
                0.0
            },
        }
    }
}

const CSV_HEADER: &str = "frame,candidates,back_faces,outside,drawn,visible,pixels_covered,sky_pixels,holes,requests,hits,misses,rejects,coarser,direct,evictions,texels_built,texels_direct,waste_pct,free_pct,visibility_ms,build_ms,raster_ms,total_ms";

fn csv_row(w: &mut impl Write, i: u32, s: &FrameStats) -> std::io::Result<()> {
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    writeln!(
        w,
        "{i},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4}",
        s.candidates,
        s.back_faces,
        s.outside,
        s.drawn,
        s.visible,
        s.pixels_covered,
        s.sky_pixels,
        s.holes,
        s.requests,
        s.hits,
        s.misses,
        s.rejects,
        s.coarser,
        s.direct,
        s.evictions,
        s.texels_built,
        s.texels_direct,
        s.waste_pct,
        s.free_pct,
        ms(s.visibility),
        ms(s.build),
        ms(s.raster),
        ms(s.total)
    )
}

/// Writes a frame as an RGB PNG.
pub fn write_png(path: &Path, frame: &Frame) -> Result<()> {
    let img = image::RgbImage::from_raw(frame.width, frame.height, frame.to_rgb8())
        .context("frame buffer size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs `surfcache run`.
pub fn run(args: Args) -> Result<()> {
    let flight = args.fly.load()?;
    let pool = args.fly.pool()?;
    let threads = pool.current_num_threads();
    let mut cache = if args.no_cache {
        None
    } else {
        Some(args.fly.new_cache()?)
    };
    let frames_dir = args.out.join("frames");
    fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating {}", frames_dir.display()))?;
    let csv_path = args.out.join("frames.csv");
    let mut csv = BufWriter::new(
        File::create(&csv_path).with_context(|| format!("creating {}", csv_path.display()))?,
    );
    writeln!(csv, "{CSV_HEADER}")?;
    let [r, g, b] = args.background;
    let options = RenderOptions {
        background: Rgb565::from_rgb8(r, g, b),
        ..args.fly.render_options()
    };
    let mut renderer = Renderer::new(&flight.scene, options)?;
    let mut frame = Frame::new(args.fly.size.width, args.fly.size.height);
    let mut tally = Tally::new();
    let bar = progress(args.fly.frames, &flight.scene.name);
    for i in 0..args.fly.frames {
        let camera = args.fly.camera(&flight.path, i);
        renderer.set_time(args.fly.time(i));
        let stats = pool.install(|| renderer.render(cache.as_mut(), &camera, &mut frame))?;
        csv_row(&mut csv, i, &stats)?;
        if args.every > 0 && i % args.every == 0 {
            write_png(&frames_dir.join(format!("{i:04}.png")), &frame)?;
        }
        tally.push(stats);
        if i % 8 == 0 {
            bar.set_message(format!(
                "{:.1} ms/frame",
                stats.total.as_secs_f64() * 1000.0
            ));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    csv.flush()?;
    if let Some(c) = &cache {
        write_debugger(&args.out.join("debugger.png"), c.pages(), c.class_stats())?;
    }
    let summary = tally.summary(&flight.scene, &args.fly, threads, cache.as_ref());
    let json_path = args.out.join("stats.json");
    let mut json = BufWriter::new(
        File::create(&json_path).with_context(|| format!("creating {}", json_path.display()))?,
    );
    serde_json::to_writer_pretty(&mut json, &summary)?;
    writeln!(json)?;
    json.flush()?;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &summary)?;
        writeln!(out)?;
    } else {
        print_table(&mut out, &summary, &args.out)?;
    }
    out.flush()?;
    Ok(())
}

fn print_table(out: &mut impl Write, s: &RunSummary, dir: &Path) -> std::io::Result<()> {
    let t = &s.texels_built_per_frame;
    writeln!(
        out,
        "scene              {} ({} pieces), {}x{}, {} threads{}",
        s.scene,
        s.pieces,
        s.width,
        s.height,
        s.threads,
        if s.cached { "" } else { ", no cache" }
    )?;
    writeln!(out, "frames             {}", s.frames)?;
    writeln!(
        out,
        "frames per second  {:.1} ({:.1} warm)",
        s.fps, s.fps_warm
    )?;
    writeln!(
        out,
        "ms per frame       {:.2} (visibility {:.2}, build {:.2}, raster {:.2})",
        s.ms_per_frame.total,
        s.ms_per_frame.visibility,
        s.ms_per_frame.build,
        s.ms_per_frame.raster
    )?;
    writeln!(
        out,
        "hit rate           {:.1} % of {} requests",
        100.0 * s.hit_rate,
        s.requests
    )?;
    writeln!(
        out,
        "texels built/frame median {}, p99 {}, max {}",
        t.p50, t.p99, t.max
    )?;
    writeln!(
        out,
        "holes              {} pixels in {} frames (sky {} pixels)",
        s.holes, s.frames_with_holes, s.sky_pixels
    )?;
    writeln!(out, "waste              {:.2} %", s.mean_waste_pct)?;
    writeln!(out, "free               {:.2} %", s.mean_free_pct)?;
    writeln!(
        out,
        "rejects            {} ({} pieces drawn coarser, {} uncached)",
        s.rejects, s.coarser, s.direct
    )?;
    writeln!(out, "written to         {}", dir.display())?;
    Ok(())
}
