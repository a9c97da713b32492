//! Cost of the cache's operations against its size, without a harness, so
//! that `surfcache bench cache` can print them anywhere.
//!
//! Two workloads:
//! - `synthetic`: the fly-through of [`synth`](crate::synth), replayed as a
//!   renderer would (lookup, then place on a miss);
//! - `small`: uniformly random keys from a pool twice as large as the cache
//!   holds, each a small surface (4..=32 texels a side, from the key), so a
//!   64 MiB cache holds about 100 000 surfaces and misses all the time.
//!
//! Each request is timed on its own with `Instant` (whose cost, measured
//! here as the median of an empty interval, is subtracted); hits and misses
//! are reported separately as median and 99th percentile. Misses count
//! placement only: no texel is written. Beside the hit, the floor it is
//! measured against: a bare probe of a hash map (the cache's, `FxHashMap`)
//! holding the cache's live keys at the end, looked up in a shuffled order,
//! timed the same way.

use std::time::Instant;

use surfcache::{Atlas, CacheConfig};

use crate::synth::{Rng, SynthParams, synth};
use crate::trace::Request;

/// The figures of one cache size and workload.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CacheCost {
    /// Workload name.
    pub workload: String,
    /// Cache size in MiB.
    pub cache_mb: usize,
    /// Live surfaces at the end.
    pub live_surfaces: usize,
    /// Requests timed.
    pub requests: usize,
    /// Hit rate of the timed requests.
    pub hit_rate: f64,
    /// Median cost of a hit (lookup + stamp), ns.
    pub hit_ns_p50: f64,
    /// 99th percentile of a hit, ns.
    pub hit_ns_p99: f64,
    /// Median cost of a miss (failed lookup + placement, evictions included), ns.
    pub miss_ns_p50: f64,
    /// 99th percentile of a miss, ns.
    pub miss_ns_p99: f64,
    /// Requests per second over the timed run, measured untimed per request.
    pub requests_per_s: f64,
    /// Median cost of a bare `FxHashMap<u64, u32>` probe of the live keys, ns.
    pub hashmap_ns_p50: f64,
}

/// The `small` workload for a cache of `mb` MiB: `n` requests.
pub fn small_surfaces(mb: usize, n: usize, seed: u64) -> Vec<Request> {
    let texels = (mb << 20) / 2;
    let pool = (2 * texels / 324).max(64) as u64; // mean area of 4..=32 squared ≈ 324
    let mut rng = Rng(seed);
    (0..n)
        .map(|i| {
            let key = rng.next() % pool;
            let h = key.wrapping_mul(0x2545_f491_4f6c_dd1d);
            Request {
                frame: (i / 500) as u64,
                key,
                width: 4 + (h % 29) as u16,
                height: 4 + ((h >> 8) % 29) as u16,
            }
        })
        .collect()
}

/// The workload by name (`synthetic` or `small`) for a cache of `mb` MiB.
pub fn workload(name: &str, mb: usize) -> Option<Vec<Request>> {
    match name {
        "synthetic" => Some(synth(&SynthParams::default())),
        "small" => Some(small_surfaces(mb, 3_000_000, 1)),
        _ => None,
    }
}

/// Measures a cache of `mb` MiB (default configuration) on `trace`: the
/// first third warms it, the rest is timed.
pub fn measure(workload: &str, mb: usize, trace: &[Request]) -> CacheCost {
    let config = CacheConfig::with_budget(mb << 20);
    let run = |timed: bool| {
        let mut atlas: Atlas<u64> = Atlas::new(config.clone(), 2).expect("default config is valid");
        let warm = trace.len() / 3;
        let mut frame = u64::MAX;
        let mut hits = Vec::new();
        let mut misses = Vec::new();
        let mut hit_count = 0usize;
        let started = Instant::now();
        for (i, r) in trace.iter().enumerate() {
            if i == warm {
                hit_count = 0;
            }
            if r.frame != frame {
                frame = r.frame;
                atlas.begin_frame();
            }
            let t0 = timed.then(Instant::now);
            let hit = atlas.get(&r.key).is_some();
            if !hit {
                let _ = atlas.insert(r.key, r.width, r.height);
            }
            if let Some(t0) = t0
                && i >= warm
            {
                let ns = t0.elapsed().as_nanos() as f64;
                if hit { hits.push(ns) } else { misses.push(ns) }
            }
            hit_count += usize::from(hit);
        }
        let keys: Vec<u64> = atlas
            .pages()
            .flat_map(|p| p.entries().map(|e| *e.key).collect::<Vec<_>>())
            .collect();
        (keys, hits, misses, hit_count, started.elapsed())
    };
    let (_, mut hits, mut misses, hit_count, _) = run(true);
    let (keys, _, _, _, untimed) = run(false);
    let live = keys.len();
    let overhead = timer_overhead();
    let mut probes = hashmap_probes(&keys);
    let timed = trace.len() - trace.len() / 3;
    CacheCost {
        workload: workload.to_string(),
        cache_mb: mb,
        live_surfaces: live,
        requests: timed,
        hit_rate: hit_count as f64 / timed.max(1) as f64,
        hit_ns_p50: percentile(&mut hits, 0.50, overhead),
        hit_ns_p99: percentile(&mut hits, 0.99, overhead),
        miss_ns_p50: percentile(&mut misses, 0.50, overhead),
        miss_ns_p99: percentile(&mut misses, 0.99, overhead),
        requests_per_s: trace.len() as f64 / untimed.as_secs_f64(),
        hashmap_ns_p50: percentile(&mut probes, 0.50, overhead),
    }
}

/// Times a probe of each of `keys` (then again, 200 000 at least) in a
/// bare `FxHashMap` holding them, in a fixed shuffled order so that the
/// probes do not walk memory in insertion order.
fn hashmap_probes(keys: &[u64]) -> Vec<f64> {
    let map: rustc_hash::FxHashMap<u64, u32> = keys
        .iter()
        .enumerate()
        .map(|(i, &k)| (k, i as u32))
        .collect();
    let n = keys.len();
    if n == 0 {
        return Vec::new();
    }
    let rounds = 200_000usize.div_ceil(n).max(2);
    let mut found = 0u64;
    let mut samples = Vec::with_capacity(rounds * n);
    for r in 0..rounds * n {
        let k = keys[(r as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) as usize % n];
        let t0 = Instant::now();
        found += u64::from(*std::hint::black_box(&map).get(&k).expect("a live key") > 0);
        samples.push(t0.elapsed().as_nanos() as f64);
    }
    std::hint::black_box(found);
    samples
}

fn timer_overhead() -> f64 {
    let mut samples: Vec<f64> = (0..100_000)
        .map(|_| {
            let t0 = Instant::now();
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    percentile(&mut samples, 0.5, 0.0)
}

fn percentile(samples: &mut [f64], q: f64, overhead: f64) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    let i = ((samples.len() - 1) as f64 * q).round() as usize;
    let (_, v, _) = samples.select_nth_unstable_by(i, f64::total_cmp);
    (*v - overhead).max(0.0)
}
