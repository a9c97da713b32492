//! `surfcache trace [MAP] --out TRACE`: the requests of `surfcache run`'s
//! fly-through, in the trace format of `FORMATS.md`.
//!
//! A trace is what the renderer asks for, so by default a surface the cache
//! refuses is one request (`--fallback direct`: blended uncached) and never
//! followed by requests for coarser levels, which would depend on the cache
//! the trace was recorded with: the trace is then the same at every
//! `--cache-mb`, and replaying it at another size is what a run at that size
//! asks. With `--fallback coarser` (`run`'s default), `--build-budget` as
//! the run had it (`trace` builds without a budget by default, `run` with
//! `auto`) and the same flags as a `run`, the trace holds that run's requests, coarser retries included, in
//! the order the renderer made them, and `surfcache replay TRACE` with the
//! same cache flags reproduces the run's hits, misses and rejects.

use std::path::PathBuf;

use anyhow::Result;
use surfcache::Stats;
use surfcache_render::{BuildBudget, Recorder, Renderer};
use surfcache_replay::Request;

use surfcache_world::Assets;

use crate::map::MapArg;
use crate::output::Output;
use crate::run::FlyArgs;

/// Flags of `surfcache trace`: `run`'s, but `--fallback direct` by default.
#[derive(clap::Args, Debug)]
#[command(mut_arg("fallback", |a| a.default_value("direct")))]
pub struct Args {
    #[command(flatten)]
    pub fly: FlyArgs,
    /// The trace file to write (CSV `frame,key,width,height`; `-`: stdout).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `surfcache trace`.
pub fn run(args: Args) -> Result<()> {
    let opened = args.fly.open()?;
    let w = Output::open(&args.out)?;
    let shown = Output::describe(&args.out);
    let (requests, s) = record(&args.fly, opened)?;
    w.write_trace(&shown, &requests)?;
    note!(
        "{} requests over {} frames ({} hits, {} misses, {} rejects) written to {shown}",
        requests.len(),
        args.fly.frames(),
        s.hits,
        s.misses,
        s.rejects,
    );
    Ok(())
}

/// Flies `fly`'s path through the scene [`FlyArgs::open`] found and returns
/// every request the renderer made, in order, with the statistics of the
/// cache it used.
pub fn record(fly: &FlyArgs, opened: Option<(MapArg, Assets)>) -> Result<(Vec<Request>, Stats)> {
    let flight = fly.load(opened)?;
    let pool = fly.pool()?;
    let (mut cache, _) = fly.new_cache(&flight)?;
    let mut renderer = Renderer::new(&flight.scene, fly.render_options(BuildBudget::Unlimited))?;
    let mut recorder = Recorder::new();
    fly.fly(&flight, &mut renderer, Some(&mut cache), &pool, |f| {
        recorder.record(f);
        Ok(())
    })?;
    Ok((recorder.into_parts().0, cache.stats()))
}
