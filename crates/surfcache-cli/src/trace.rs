//! `surfcache trace [MAP] --out TRACE`: the requests of `surfcache run`'s
//! fly-through, in the trace format of `DESIGN.md`. The same flags give the
//! same frames, the same visible pieces and mip levels, and so the same
//! requests, so `surfcache replay TRACE` with the same cache flags reproduces
//! `run`'s hits, misses and rejects (a reject's fallback to a coarser level
//! is a request of its own, in the order the renderer made it).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use surfcache::Stats;
use surfcache_render::{Frame, Renderer};
use surfcache_replay::{Request, write_trace};

use crate::run::{FlyArgs, progress};

/// Flags of `surfcache trace`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub fly: FlyArgs,
    /// The trace file to write (CSV `frame,key,width,height`).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `surfcache trace`.
pub fn run(args: Args) -> Result<()> {
    let (requests, s) = record(&args.fly)?;
    let file =
        File::create(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut w = BufWriter::new(file);
    write_trace(&mut w, &requests).with_context(|| format!("writing {}", args.out.display()))?;
    w.flush()?;
    eprintln!(
        "{} requests over {} frames ({} hits, {} misses, {} rejects) written to {}",
        requests.len(),
        args.fly.frames,
        s.hits,
        s.misses,
        s.rejects,
        args.out.display()
    );
    Ok(())
}

/// Flies `fly`'s path through its scene and returns every request the
/// renderer made, in order, with the statistics of the cache it used.
pub fn record(fly: &FlyArgs) -> Result<(Vec<Request>, Stats)> {
    let flight = fly.load()?;
    let pool = fly.pool()?;
    let mut cache = fly.new_cache()?;
    let mut renderer = Renderer::new(&flight.scene, fly.render_options())?;
    let mut frame = Frame::new(fly.size.width, fly.size.height);
    let mut requests = Vec::new();
    let bar = progress(fly.frames, &flight.scene.name);
    for i in 0..fly.frames {
        let camera = fly.camera(&flight.path, i);
        renderer.set_time(fly.time(i));
        pool.install(|| renderer.render(Some(&mut cache), &camera, &mut frame))?;
        requests.extend(renderer.requests().iter().map(|r| Request {
            frame: u64::from(i),
            key: r.key.to_u64(),
            width: r.width,
            height: r.height,
        }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok((requests, cache.stats()))
}
