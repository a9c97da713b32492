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

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use surfcache_render::{
    BuildBudget, Cache, Camera, DynamicLight, Fallback, FlightLog, FlightSummary, Frame,
    FramePixels, FrameRecord, FrameStats, RenderOptions, Renderer, Texturing, TourClock, sizing,
};
use surfcache_texels::Rgb565;
use surfcache_world::tour::{TourSource, scene_tour};
use surfcache_world::{
    Assets, BuiltinOptions, CameraPath, DensityMode, LoadOptions, Scene, builtin_scene,
};

use crate::debugger::write_debugger;
use crate::map::MapArg;
use crate::options::{CacheArgs, CacheMb, mb_to_bytes};
use crate::output::{self, Pending};

/// What to fly through and how: shared by `run` and `trace`.
#[derive(clap::Args, Debug, Clone)]
pub struct FlyArgs {
    /// A map name (`oa_dm1`) looked up as `maps/NAME.bsp` in the base folder
    /// (`surfcache maps` lists them), a `.bsp` file, or `builtin`; without
    /// one, the built-in scene.
    pub map: Option<String>,
    /// The folder of `.pk3` files (default: `$SURFCACHE_BASE`, else Debian's
    /// OpenArena folder if it exists).
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// Frames to render [default: 600; `view`: until the window is closed].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: Option<u32>,
    /// Frame size, WIDTHxHEIGHT (each 1..=8192).
    #[arg(long, default_value = "640x480", value_parser = parse_size)]
    pub size: Size,
    /// Frames per second of the fly-through's clock (the camera moves
    /// 200 units a second): the time step between frames, not a speed limit.
    #[arg(long, default_value = "30", value_parser = parse_fps)]
    pub fps: f32,
    /// Added to log2(texels per pixel) before choosing the mip level:
    /// positive is blurrier and cheaper.
    #[arg(long, default_value_t = RenderOptions::default().mip_bias, allow_hyphen_values = true, value_parser = parse_bias)]
    pub mip_bias: f32,
    /// Cache only the part of each piece inside the view frustum, widened to
    /// blocks of this many texels (0: whole pieces).
    #[arg(long, default_value_t = RenderOptions::default().visible_block, value_parser = clap::value_parser!(u16).range(0..=256))]
    pub visible_block: u16,
    /// Perspective correction: `affine16` (exact every 16 pixels, as Quake)
    /// or `per-pixel`.
    #[arg(long, default_value_t = RenderOptions::default().texturing)]
    pub texturing: Texturing,
    /// Texel density: `native` (the map's own mapping) or `ideal:D` (every
    /// face re-mapped to square texels at D texels per world unit, the
    /// article's first lever). The built-in scene has one density of its own.
    #[arg(long, default_value = "native", value_parser = crate::options::parse_density)]
    pub density: DensityMode,
    /// Threads for the parallel stages (0: one per core; `view` adds its
    /// window thread to them).
    #[arg(long, default_value = "0", value_parser = clap::value_parser!(u16).range(0..=256))]
    pub threads: u16,
    /// Texels the renderer may blend into the cache per frame: a number,
    /// `auto` (one per pixel, at least 65 536; run's default) or `unlimited`
    /// (trace's default: only then do the requests replay to run's counts).
    /// Surfaces past it are drawn coarser and built in later frames, those
    /// covering most pixels first.
    #[arg(long, allow_hyphen_values = true)]
    pub build_budget: Option<BuildBudget>,
    /// When the cache refuses a surface: `coarser[:LEVELS]` (the default
    /// of `run` and `view`) tries up to LEVELS (default 2) coarser mip
    /// levels, then blends it uncached; `direct` (the default of `trace`)
    /// blends it uncached at once, so that a trace is what the renderer
    /// asks for whatever the cache.
    #[arg(long, default_value_t = RenderOptions::default().fallback)]
    pub fallback: Fallback,
    /// Animate what the maps' shaders animate (`true` or `false`): the
    /// frames of `animMap` textures, each its own surface in the cache, the
    /// `tcMod scroll`, `rotate`, `stretch` and `turb` and the `rgbGen wave`
    /// of lit surfaces' base stages, their phases quantized into variants,
    /// at the tour's time (frame / fps); `false` draws every surface still,
    /// the requests of before.
    #[arg(long, default_value_t = RenderOptions::default().animate, action = clap::ArgAction::Set)]
    pub animate: bool,
    /// A point light the camera carries, `R,G,B,RADIUS` (colour 0..=255 a
    /// channel, radius in world units): the surfaces it reaches are lit and
    /// rebuilt while it moves on them, plain cached surfaces again when it
    /// has gone.
    #[arg(long, value_parser = parse_dlight)]
    pub dlight: Option<DynamicLight>,
    #[command(flatten)]
    pub cache: CacheArgs,
}

/// `--dlight R,G,B,RADIUS`.
pub fn parse_dlight(s: &str) -> Result<DynamicLight, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(format!(
            "`{s}` is not R,G,B,RADIUS (colour 0..=255 a channel, radius in world units, e.g. 255,220,180,300)"
        ));
    }
    let mut v = [0f32; 4];
    for (v, p) in v.iter_mut().zip(&parts) {
        *v = p
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{p}` in `{s}` is not a number"))?;
    }
    DynamicLight::new([v[0], v[1], v[2]], v[3]).map_err(|e| format!("`{s}`: {e}"))
}

/// Flags of `surfcache run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub fly: FlyArgs,
    /// The folder for frames, the debugger picture, the CSV and the JSON
    /// (created if missing; frames of an earlier run in it are removed).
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
    /// Fill the map's own gaps (pixels where the map file has no face)
    /// from the nearest covered pixel of their row or column (`true`), or
    /// draw them in the background colour (`false`, to see them). Filled,
    /// they are `gap_pixels` in `frames.csv`; drawn, they are `holes`.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub fill_gaps: bool,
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

/// A loaded scene and its camera path.
pub struct Flight {
    /// The scene.
    pub scene: Scene,
    /// The fly-through.
    pub path: CameraPath,
    /// What the tour was made from, where not from two or more spawn
    /// points (a map with one, or none): for the summary.
    pub tour_from: Option<String>,
}

/// Frames of a fly-through without `--frames`.
pub const DEFAULT_FRAMES: u32 = 600;

impl FlyArgs {
    /// `--frames`, or its default.
    pub fn frames(&self) -> u32 {
        self.frames.unwrap_or(DEFAULT_FRAMES)
    }

    /// Checks the flags that clap cannot check alone (the map argument, the
    /// cache's shape), before any work: a bad one is an error naming it.
    pub fn check(&self) -> Result<()> {
        self.cache.check(None)?;
        self.map.as_deref().map(MapArg::parse).transpose()?;
        Ok(())
    }

    /// [`check`](Self::check), then opens what the map needs (its base
    /// folder, which must hold a named map): the last step before work, so
    /// that a map that is not there fails before any output is touched.
    /// `None` is the built-in scene (no map, or `builtin`).
    pub fn open(&self) -> Result<Option<(MapArg, Assets)>> {
        self.check()?;
        let map = self.map.as_deref().map(MapArg::parse).transpose()?;
        let Some(map) = map.filter(|m| *m != MapArg::Builtin) else {
            return Ok(None);
        };
        let assets = map.open_assets(self.base.as_deref())?;
        Ok(Some((map, assets)))
    }

    /// Loads the scene [`open`](Self::open) found (printing a line about
    /// warnings) and its path; `None` is the built-in scene.
    pub fn load(&self, opened: Option<(MapArg, Assets)>) -> Result<Flight> {
        let Some((map, assets)) = opened else {
            let (scene, path) = builtin_scene(&BuiltinOptions::default());
            return Ok(Flight {
                scene,
                path,
                tour_from: None,
            });
        };
        let name = map.as_loader_arg();
        let options = LoadOptions {
            density: self.density,
            ..LoadOptions::default()
        };
        let (scene, warnings) = assets
            .load_scene(&name, &options)
            .with_context(|| format!("loading map `{name}`"))?;
        if warnings.total() > 0 {
            note!(
                "{name}: {} warnings while loading: {}",
                warnings.total(),
                warnings.explained()
            );
        }
        let (tour, path) =
            scene_tour(&scene).with_context(|| format!("map `{name}`: no camera tour"))?;
        match tour.made_from {
            TourSource::SpawnPoints => note!(
                "{name}: the tour visits {} of {} spawn points, {:.0} units a lap ({:.1} s)",
                scene.spawn_points.len() - tour.left_out.len(),
                scene.spawn_points.len(),
                path.length(),
                path.duration()
            ),
            from => note!(
                "{name}: {} of {} spawn points usable: the tour visits {} stops made from {from} ({} spawn points among them), {:.0} units a lap ({:.1} s)",
                scene.spawn_points.len() - tour.left_out.len(),
                scene.spawn_points.len(),
                tour.stops,
                tour.visits.len(),
                path.length(),
                path.duration()
            ),
        }
        let tour_from = (tour.made_from != TourSource::SpawnPoints)
            .then(|| format!("{} stops made from {}", tour.stops, tour.made_from));
        Ok(Flight {
            scene,
            path,
            tour_from,
        })
    }

    /// The renderer's options these flags describe; `budget` is the
    /// command's build budget without `--build-budget` (`run`'s and
    /// `trace`'s differ).
    pub fn render_options(&self, budget: BuildBudget) -> RenderOptions {
        RenderOptions {
            texturing: self.texturing,
            mip_bias: self.mip_bias,
            visible_block: self.visible_block,
            fallback: self.fallback,
            build_budget: self.build_budget.unwrap_or(budget),
            animate: self.animate,
            dlight: self.dlight,
            ..RenderOptions::default()
        }
    }

    /// The tour's clock (`--fps`).
    pub fn clock(&self) -> TourClock {
        TourClock { fps: self.fps }
    }

    /// A frame of `--size`.
    pub fn frame(&self) -> Frame {
        Frame::new(self.size.width, self.size.height)
    }

    /// Flies `--frames` frames of `flight`'s tour with `renderer` on
    /// `cache` in `pool`, handing each to `record`, with a progress bar.
    pub fn fly(
        &self,
        flight: &Flight,
        renderer: &mut Renderer<'_>,
        cache: Option<&mut Cache>,
        pool: &rayon::ThreadPool,
        mut record: impl FnMut(&FrameRecord<'_>) -> Result<()>,
    ) -> Result<()> {
        let bar = progress(self.frames(), &flight.scene.name);
        let mut frame = self.frame();
        let tour = (&flight.path, self.clock());
        let frames = u64::from(self.frames());
        surfcache_render::fly(renderer, cache, tour, frames, &mut frame, pool, |f| {
            record(f)?;
            if f.index % 8 == 0 {
                bar.set_message(format!(
                    "{:.1} ms/frame",
                    f.stats.total.as_secs_f64() * 1000.0
                ));
            }
            bar.inc(1);
            Ok::<(), anyhow::Error>(())
        })?;
        bar.finish_and_clear();
        Ok(())
    }

    /// A thread pool of `--threads` threads.
    pub fn pool(&self) -> Result<rayon::ThreadPool> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(usize::from(self.threads))
            .build()
            .context("starting the thread pool")
    }

    /// The cache these flags describe for `flight`, and how its size was
    /// chosen. `--cache-mb auto` (the default) measures the scene's density
    /// on frames along the path ([`surfcache_render::sizing`]).
    pub fn new_cache(&self, flight: &Flight) -> Result<(Cache, CacheSize)> {
        let size = match self.cache.cache_mb {
            Some(CacheMb::MiB(mb)) => CacheSize {
                bytes: mb_to_bytes(mb),
                auto: false,
                density: None,
            },
            None | Some(CacheMb::Auto) => {
                let mut probe =
                    Renderer::new(&flight.scene, self.render_options(BuildBudget::Unlimited))?;
                let step = (self.frames() / DENSITY_SAMPLES).max(1);
                let (clock, Size { width, height }) = (self.clock(), self.size);
                let cameras: Vec<Camera> = (0..u64::from(self.frames()))
                    .step_by(step as usize)
                    .map(|i| clock.camera(&flight.path, i, width, height))
                    .collect();
                let density = self
                    .pool()?
                    .install(|| sizing::measure_density(&mut probe, &cameras))?;
                CacheSize {
                    bytes: sizing::auto_cache_bytes(self.size.width, self.size.height, density),
                    auto: true,
                    density: Some(density),
                }
            }
        };
        let config = self.cache.checked_bytes(size.bytes)?;
        let cache = Cache::new(config).map_err(|e| self.cache.build_error(e, size.bytes))?;
        Ok((cache, size))
    }
}

/// Frames along the path whose working sets `--cache-mb auto` measures.
pub const DENSITY_SAMPLES: u32 = 64;

/// How the cache's size was chosen.
#[derive(Serialize, Debug, Clone, Copy)]
pub struct CacheSize {
    /// Bytes asked for (the cache holds whole page rows of them).
    pub bytes: usize,
    /// Chosen by `--cache-mb auto`.
    pub auto: bool,
    /// The scene's density that `auto` measured: the largest texels per
    /// pixel among the sampled frames' working sets.
    pub density: Option<f64>,
}

impl CacheSize {
    /// MiB.
    pub fn mb(&self) -> f64 {
        surfcache::mib(self.bytes)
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

/// `DIR/stats.json`: the flight's numbers ([`FlightSummary`], flattened
/// into the object) with what was flown and the cache it was flown on.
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
    /// What the frames did.
    #[serde(flatten)]
    pub flight: FlightSummary,
    /// `--build-budget`: a number, `auto` or `unlimited`.
    pub build_budget: String,
    /// The texels it allows a frame (`null`: no limit); `auto` raises this
    /// base in frames whose waiting surfaces need more to be drawn coarser
    /// for at most 4 frames (each frame's budget is in `frames.csv`).
    pub build_budget_texels: Option<u64>,
    /// The cache's size in MiB (0 with `--no-cache`).
    pub cache_mb: f64,
    /// Whether `--cache-mb auto` chose it.
    pub cache_auto: bool,
    /// The density `auto` measured (texels of a frame's working set per
    /// pixel, the largest of the sampled frames).
    pub density: Option<f64>,
    /// Texels in the cache.
    pub cache_texels: u64,
    /// Bytes of the cache's arena: its page rows and their padding
    /// (`CacheConfig::row_padding`), beyond the budget; printed, not
    /// written to `stats.json`.
    #[serde(skip)]
    pub arena_bytes: usize,
    /// Pages in the cache.
    pub pages: u64,
    /// The texel density of the map (`--density`): `native` or `ideal:D`.
    pub texel_density: String,
    /// What the tour was made from where not from the map's spawn points
    /// (absent for those, and for the built-in scene's own path).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tour: Option<String>,
}

impl RunSummary {
    /// The summary of a flight of `frames` through `scene`.
    pub fn new(
        frames: &[FrameStats],
        scene: &Scene,
        args: &FlyArgs,
        threads: usize,
        cache: Option<(&Cache, CacheSize)>,
        budget: BuildBudget,
    ) -> RunSummary {
        let cs = cache.map(|(c, _)| c.stats());
        let size = cache.map(|(_, s)| s);
        RunSummary {
            scene: scene.name.clone(),
            pieces: scene.pieces.len(),
            width: args.size.width,
            height: args.size.height,
            threads,
            cached: cache.is_some(),
            flight: FlightSummary::of(frames),
            build_budget: budget.to_string(),
            build_budget_texels: budget.texels(args.size.width, args.size.height),
            cache_mb: size.map_or(0.0, |s| s.mb()),
            cache_auto: size.is_some_and(|s| s.auto),
            density: size.and_then(|s| s.density),
            cache_texels: cs.map_or(0, |s| s.cache_texels),
            arena_bytes: cache.map_or(0, |(c, _)| c.arena_bytes()),
            pages: cs.map_or(0, |s| s.pages),
            texel_density: crate::options::density_flag(args.density),
            tour: None,
        }
    }
}

/// Writes a frame as an RGB PNG, whole or not at all.
pub fn write_png(path: &Path, frame: &Frame) -> Result<()> {
    let img = image::RgbImage::from_raw(frame.width, frame.height, frame.to_rgb8())
        .context("frame buffer size")?;
    output::write_png(path, &img)
}

/// Runs `surfcache run`.
pub fn run(args: Args) -> Result<()> {
    // Flags and map, then outputs, then the work: a mistake in any fails
    // before the map is loaded.
    let opened = args.fly.open()?;
    let frames_dir = args.out.join("frames");
    output::create_dir(&frames_dir)?;
    remove_old_frames(&frames_dir)?;
    // Each output under its `.partial` name until complete, and none of
    // an earlier run's left beside them: an interrupted run leaves nothing
    // that looks finished.
    let csv_path = args.out.join("frames.csv");
    let csv_name = format!("writing {}", csv_path.display());
    let mut csv = Pending::create(&csv_path)?;
    let debugger_path = args.out.join("debugger.png");
    let debugger = (!args.no_cache)
        .then(|| Pending::create(&debugger_path))
        .transpose()?;
    let json_path = args.out.join("stats.json");
    let mut json = Pending::create(&json_path)?;
    for p in [&csv_path, &debugger_path, &json_path] {
        output::remove_stale(p)?;
    }
    let flight = args.fly.load(opened)?;
    let pool = args.fly.pool()?;
    let threads = pool.current_num_threads();
    let (mut cache, size) = if args.no_cache {
        (None, None)
    } else {
        let (c, size) = args.fly.new_cache(&flight)?;
        (Some(c), Some(size))
    };
    let mut log = FlightLog::new().with_frames_csv(&csv_name, &mut csv)?;
    let [r, g, b] = args.background;
    let options = RenderOptions {
        background: Rgb565::from_rgb8(r, g, b),
        fill_gaps: args.fill_gaps,
        ..args.fly.render_options(BuildBudget::Auto)
    };
    let mut renderer = Renderer::new(&flight.scene, options)?;
    args.fly
        .fly(&flight, &mut renderer, cache.as_mut(), &pool, |f| {
            log.push(f)?;
            if args.every > 0
                && f.index % u64::from(args.every) == 0
                && let FramePixels::Rgb565(frame) = f.pixels
            {
                write_png(&frames_dir.join(format!("{:04}.png", f.index)), frame)?;
            }
            Ok(())
        })?;
    let frames = log.finish()?;
    csv.commit()?;
    if let (Some(c), Some(out)) = (&cache, debugger) {
        write_debugger(out, c.pages(), c.class_stats())?;
    }
    let mut summary = RunSummary::new(
        &frames,
        &flight.scene,
        &args.fly,
        threads,
        cache.as_ref().zip(size),
        renderer.options().build_budget,
    );
    summary.tour = flight.tour_from.clone();
    serde_json::to_writer_pretty(&mut json, &summary)
        .map_err(std::io::Error::from)
        .and_then(|()| writeln!(json))
        .with_context(|| format!("writing {}", json_path.display()))?;
    json.commit()?;
    let mut out = crate::output::stdout();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &summary)?;
        writeln!(out)?;
    } else {
        print_table(&mut out, &summary, &args.out)?;
    }
    out.flush()?;
    Ok(())
}

/// Removes the frames (`NNNN.png`, and `NNNN.png.partial` of a killed run)
/// an earlier run left in `dir`, so that a reused `--out` holds this run's
/// frames only; other files are left alone.
fn remove_old_frames(dir: &Path) -> Result<()> {
    let mut removed = 0;
    for entry in fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry
            .with_context(|| format!("reading {}", dir.display()))?
            .path();
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let name = name.strip_suffix(".partial").unwrap_or(&name);
        let is_frame = name
            .strip_suffix(".png")
            .is_some_and(|s| s.len() >= 4 && s.bytes().all(|b| b.is_ascii_digit()));
        if is_frame && path.is_file() {
            fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
            removed += 1;
        }
    }
    if removed > 0 {
        note!(
            "removed {removed} frames of an earlier run from {}",
            dir.display()
        );
    }
    Ok(())
}

fn print_table(out: &mut impl Write, summary: &RunSummary, dir: &Path) -> std::io::Result<()> {
    let (r, s) = (summary, &summary.flight);
    let t = &s.texels_built_per_frame;
    writeln!(
        out,
        "scene              {} ({} pieces), {}x{}, {} threads{}",
        r.scene,
        r.pieces,
        r.width,
        r.height,
        r.threads,
        if r.cached { "" } else { ", no cache" }
    )?;
    if let Some(tour) = &r.tour {
        writeln!(out, "tour               {tour}")?;
    }
    writeln!(out, "frames             {}", s.frames)?;
    if r.cached {
        let arena = surfcache::mib(r.arena_bytes);
        match r.density {
            Some(d) if r.cache_auto => writeln!(
                out,
                "cache              {:.2} MiB (auto: {d:.2} texels per pixel; arena {arena:.2} MiB with the rows' padding)",
                r.cache_mb
            )?,
            _ => writeln!(
                out,
                "cache              {:.2} MiB (arena {arena:.2} MiB with the rows' padding)",
                r.cache_mb
            )?,
        }
    }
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
        "frame time         median {:.2} ms, p99 {:.2} ms, max {:.2} ms (build p99 {:.2} ms, max {:.2} ms)",
        s.frame_ms.p50, s.frame_ms.p99, s.frame_ms.max, s.build_ms.p99, s.build_ms.max
    )?;
    writeln!(
        out,
        "frame CPU time     median {:.2} ms, p99 {:.2} ms (every thread's: the work alone)",
        s.frame_cpu_ms.p50, s.frame_cpu_ms.p99
    )?;
    writeln!(
        out,
        "texels built/frame median {}, p99 {}, max {}",
        t.p50, t.p99, t.max
    )?;
    if s.moving_per_frame.max > 0 || s.misses_changed > 0 {
        writeln!(
            out,
            "changing surfaces  {} misses rebuilt because they changed, {} new; pieces changing/frame median {}, max {} (lit by the carried light: median {}, max {}; {} drawn lit from an earlier place while they waited)",
            s.misses_changed,
            s.misses_new,
            s.moving_per_frame.p50,
            s.moving_per_frame.max,
            s.lit_per_frame.p50,
            s.lit_per_frame.max,
            s.stale
        )?;
    }
    writeln!(
        out,
        "holes              {} pixels in {} frames; the map's gaps: {} pixels in {} frames, filled (sky {} pixels)",
        s.holes, s.frames_with_holes, s.gap_pixels, s.frames_with_gaps, s.sky_pixels
    )?;
    if r.cached {
        let d = &s.texels_deferred_per_frame;
        match r.build_budget_texels {
            Some(b) => writeln!(
                out,
                "build budget       {b} texels/frame ({}): {} deferred, texels deferred/frame p99 {}, max {}; longest coarse run {} frames",
                r.build_budget, s.deferred, d.p99, d.max, s.max_deferral_age
            )?,
            None => writeln!(out, "build budget       unlimited")?,
        }
        writeln!(
            out,
            "drawn coarser      {:.2} % of covered pixels",
            s.pixels_coarser_pct
        )?;
    }
    if s.moves > 0 || s.rotated > 0 {
        writeln!(
            out,
            "moves, rotated     {} surfaces moved; {} pieces drawn from rotated slots",
            s.moves, s.rotated
        )?;
    }
    writeln!(out, "waste              {:.2} %", s.mean_waste_pct)?;
    writeln!(out, "free               {:.2} %", s.mean_free_pct)?;
    writeln!(
        out,
        "rejects            {} ({:.2} % of requests; {} uncached)",
        s.rejects, s.reject_pct, s.direct
    )?;
    writeln!(out, "written to         {}", dir.display())?;
    Ok(())
}
