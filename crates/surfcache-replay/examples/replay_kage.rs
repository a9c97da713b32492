//! One trace replayed through the cache alone, for a profiler:
//! `cargo run --release -p surfcache-replay --example replay_kage -- TRACE MB [REPEAT]`.
//!
//! Reads the trace once, then replays it `REPEAT` times (default 1) through
//! a fresh cache of `MB` MiB at the default configuration, and prints the
//! counts of the last replay. Under `valgrind --tool=callgrind` the
//! replay's instructions are those of `surfcache_replay::replay::replay`,
//! apart from the trace's parsing.

use std::fs::File;
use std::io::BufReader;

use surfcache::CacheConfig;
use surfcache_replay::{Kage, read_trace, replay};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(path), Some(mb)) = (args.next(), args.next()) else {
        return Err("usage: replay_kage TRACE MB [REPEAT]".into());
    };
    let mb: f64 = mb.parse()?;
    let repeat: usize = args.next().map_or(Ok(1), |r| r.parse())?;
    let trace = read_trace(BufReader::new(File::open(&path)?))?;
    for _ in 0..repeat {
        let mut kage = Kage::new(CacheConfig::with_budget((mb * 1048576.0) as usize))?;
        let s = replay(&mut kage, &trace, false).summary;
        println!(
            "{path} {mb} MiB: requests {} hits {} misses {} rejects {} evictions {} moves {} ns/request {:.1}",
            s.requests, s.hits, s.misses, s.rejects, s.evictions, s.moves, s.ns_per_request
        );
    }
    Ok(())
}
