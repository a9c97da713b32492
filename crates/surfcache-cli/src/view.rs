//! `surfcache view [MAP]`: the renderer in a window, flown by hand or on
//! `run`'s tour, with the HUD and the live page debugger (the
//! `surfcache-view` crate). This module only maps flags and writes what
//! the flight records: its requests as a trace (`--record`) and its
//! frames' statistics and cameras (`--camera-out`).

#[cfg(feature = "view")]
pub use enabled::{Args, run};

#[cfg(not(feature = "view"))]
pub use disabled::{Args, run};

#[cfg(feature = "view")]
mod enabled {
    use std::io::Write;
    use std::path::PathBuf;

    use anyhow::{Context, Result};
    use surfcache_render::summary::percent;
    use surfcache_render::{BuildBudget, Cache, FlightLog, Renderer, sizing};
    use surfcache_view::{CacheSource, DebuggerMode, FrameRecord, ViewOptions};

    use crate::output::Pending;
    use crate::run::FlyArgs;

    /// Flags of `surfcache view`.
    #[derive(clap::Args, Debug)]
    pub struct Args {
        #[command(flatten)]
        pub fly: FlyArgs,
        /// Start on the tour of `surfcache run` (P toggles it).
        #[arg(long)]
        pub autopilot: bool,
        /// After the last of `--frames` frames, write the window's pixels to
        /// this PNG and exit.
        #[arg(long, requires = "frames")]
        pub screenshot: Option<PathBuf>,
        /// The HUD at start, `on` or `off` (F1 toggles it).
        #[arg(long, default_value = "on", value_parser = parse_on_off, action = clap::ArgAction::Set)]
        pub hud: bool,
        /// The page debugger at start: `off`, `side` (beside the view) or
        /// `full` (the whole window); Tab cycles.
        #[arg(long, default_value = "off")]
        pub debugger: DebuggerMode,
        /// After the last of `--frames` frames, a click at window pixel X,Y
        /// (selects a surface in the debugger, for scripted screenshots).
        #[arg(long, requires = "frames", value_parser = parse_point)]
        pub click: Option<(u32, u32)>,
        /// Show the details of the surface of this key in the debugger from
        /// the start (a key of a trace, decimal or 0x hex).
        #[arg(long, value_parser = parse_key)]
        pub select: Option<u64>,
        /// Write the flight's requests as a trace (the format of `surfcache
        /// trace`), to replay or sweep a path flown by hand.
        #[arg(long)]
        pub record: Option<PathBuf>,
        /// Write every frame's statistics and camera, as `run`'s
        /// `frames.csv`.
        #[arg(long)]
        pub camera_out: Option<PathBuf>,
    }

    fn parse_on_off(s: &str) -> Result<bool, String> {
        match s {
            "on" => Ok(true),
            "off" => Ok(false),
            _ => Err(format!("`{s}` is not on or off")),
        }
    }

    fn parse_key(s: &str) -> Result<u64, String> {
        match s.strip_prefix("0x") {
            Some(hex) => u64::from_str_radix(hex, 16),
            None => s.parse(),
        }
        .map_err(|_| format!("`{s}` is not a surface key (decimal, or hex after 0x)"))
    }

    fn parse_point(s: &str) -> Result<(u32, u32), String> {
        let bad = || format!("`{s}` is not X,Y (window pixels, e.g. 200,300)");
        let (x, y) = s.split_once(',').ok_or_else(bad)?;
        Ok((
            x.trim().parse().map_err(|_| bad())?,
            y.trim().parse().map_err(|_| bad())?,
        ))
    }

    /// Runs `surfcache view`.
    pub fn run(args: Args) -> Result<()> {
        // Flags and map, then outputs, then the work, as `run`.
        let opened = args.fly.open()?;
        // Each written under its `.partial` name until the flight ends.
        let mut record_out = args.record.as_deref().map(Pending::create).transpose()?;
        let mut camera_out = args
            .camera_out
            .as_deref()
            .map(Pending::create)
            .transpose()?;
        let mut log = FlightLog::new();
        if let Some(w) = &mut record_out {
            log = log.with_trace("--record", w)?;
        }
        if let Some(w) = &mut camera_out {
            log = log.with_frames_csv("--camera-out", w)?;
        }
        let flight = args.fly.load(opened)?;
        let pool = surfcache_view::pool(usize::from(args.fly.threads))
            .context("starting the thread pool")?;
        let (cache, size) = args.fly.new_cache(&flight)?;
        let renderer = Renderer::new(&flight.scene, args.fly.render_options(BuildBudget::Auto))?;
        // `--cache-mb auto` follows the window: the size for each new render
        // size by the same rule, with the scene's density measured once.
        let flags = &args.fly.cache;
        let source = match size.density {
            Some(density) if size.auto => CacheSource::FollowSize(Box::new(move |w, h| {
                let bytes = sizing::auto_cache_bytes(w, h, density);
                let config = flags.checked_bytes(bytes).map_err(|e| e.to_string())?;
                Cache::new(config).map_err(|e| format!("{:#}", flags.build_error(e, bytes)))
            })),
            _ => CacheSource::Keep(Box::new(cache)),
        };
        let mut record = |f: &FrameRecord<'_>| log.push(f).map_err(|e| e.to_string());
        let options = ViewOptions {
            size: (args.fly.size.width, args.fly.size.height),
            fps: args.fly.fps,
            autopilot: args.autopilot,
            frames: args.fly.frames,
            screenshot: args.screenshot.clone(),
            hud: args.hud,
            debugger: args.debugger,
            click: args.click,
            select: args.select,
            title: format!("surfcache view: {}", flight.scene.name),
        };
        let path = &flight.path;
        let summary = surfcache_view::view(
            renderer,
            source,
            &|t| path.sample(t),
            &pool,
            &mut record,
            options,
        )?;
        log.finish()?;
        for w in [record_out, camera_out].into_iter().flatten() {
            w.commit()?;
        }
        let n = summary.frames.max(1) as f64;
        let mut out = crate::output::stdout();
        writeln!(
            out,
            "{} frames of {}x{} in {:.2} s: {:.1} fps (render {:.2} ms a frame; the window's \
             buffer, HUD and present {:.2} ms); hits {:.1} % of {} requests, {} rejects",
            summary.frames,
            summary.width,
            summary.height,
            summary.seconds,
            summary.fps(),
            summary.render_seconds * 1000.0 / n,
            summary.present_seconds * 1000.0 / n,
            percent(summary.hits, summary.requests),
            summary.requests,
            summary.rejects
        )?;
        if let Some(p) = &args.screenshot {
            writeln!(out, "screenshot written to {}", p.display())?;
        }
        out.flush()?;
        Ok(())
    }
}

#[cfg(not(feature = "view"))]
mod disabled {
    use anyhow::{Result, bail};

    /// Flags of `surfcache view` (this build has no viewer).
    #[derive(clap::Args, Debug)]
    pub struct Args {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
        rest: Vec<String>,
    }

    /// Says how to get the viewer.
    pub fn run(_: Args) -> Result<()> {
        bail!(
            "this surfcache was built without the viewer: rebuild with `--features view` \
             (the default)"
        )
    }
}
