//! Misses + rejects of the synthetic fly-through for eviction-search bounds:
//! `cargo run --release -p surfcache-replay --example search_bounds`.
//! Prints one line per (cache size, LRU surfaces, LRU pages).

use surfcache::CacheConfig;
use surfcache_replay::{Kage, SynthParams, replay, synth};

fn main() {
    let trace = synth(&SynthParams::default());
    for mb in [2usize, 8, 16] {
        for (depth, pages) in [
            (Some(0), 1),
            (Some(0), 2),
            (Some(1), 1),
            (Some(1), 2),
            (Some(1), 4),
            (Some(8), 1),
            (None, 0),
        ] {
            let config = CacheConfig {
                search_depth: depth,
                search_pages: pages,
                ..CacheConfig::with_budget(mb << 20)
            };
            let mut kage = Kage::new(config).expect("valid");
            let s = replay(&mut kage, &trace, false).summary;
            println!(
                "{mb:>3} MiB  surfaces {:>4}  pages {pages}  misses+rejects {:>6}  rejects {:>5}  ns/request {:.0}",
                depth.map_or("all".to_string(), |d| d.to_string()),
                s.misses + s.rejects,
                s.rejects,
                s.ns_per_request
            );
        }
    }
}
