//! Cost of the cache's hit and miss paths against cache size.
//!
//! `cargo bench -p surfcache-replay --bench cache`. Each cache is first
//! filled by the `small` workload of `surfcache_replay::measure` (random small
//! surfaces from a pool twice what the cache holds), so at 64 MiB it holds
//! tens of thousands of surfaces. `hit` looks up live keys in a shuffled
//! order; `probe` looks the same keys up in the same order in a bare
//! `FxHashMap` (the cache's map), the floor a hit is measured against;
//! `miss` places a never-seen surface each iteration (evicting, with
//! a new frame every 500 placements); `replay` is one request of the
//! synthetic fly-through (lookup, and placement on a miss).

use divan::Bencher;
use surfcache::{Atlas, CacheConfig};
use surfcache_replay::measure::small_surfaces;
use surfcache_replay::{SynthParams, synth};

fn main() {
    divan::main();
}

const SIZES: [usize; 4] = [2, 8, 16, 64];

fn warm(mb: usize) -> Atlas<u64> {
    let mut atlas = Atlas::new(CacheConfig::with_budget(mb << 20), 2).unwrap();
    let mut frame = u64::MAX;
    for r in small_surfaces(mb, 200_000 + mb * 20_000, 3) {
        if r.frame != frame {
            frame = r.frame;
            atlas.begin_frame();
        }
        if atlas.get(&r.key).is_none() {
            let _ = atlas.insert(r.key, r.width, r.height);
        }
    }
    atlas.begin_frame();
    atlas
}

/// The live keys of `atlas` in a fixed shuffle, so that lookups do not
/// walk memory in page order.
fn shuffled_keys(atlas: &Atlas<u64>) -> Vec<u64> {
    let mut keys: Vec<u64> = atlas
        .pages()
        .flat_map(|p| p.entries().map(|e| *e.key).collect::<Vec<_>>())
        .collect();
    let n = keys.len();
    for i in (1..n).rev() {
        let j = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) as usize % (i + 1);
        keys.swap(i, j);
    }
    keys
}

#[divan::bench(args = SIZES)]
fn hit(bencher: Bencher, mb: usize) {
    let mut atlas = warm(mb);
    let keys = shuffled_keys(&atlas);
    let n = keys.len();
    let mut i = 0;
    bencher.bench_local(|| {
        i = if i + 1 == n { 0 } else { i + 1 };
        divan::black_box(atlas.get(&keys[i]))
    });
}

#[divan::bench(args = SIZES)]
fn probe(bencher: Bencher, mb: usize) {
    let keys = shuffled_keys(&warm(mb));
    let map: rustc_hash::FxHashMap<u64, u32> = keys
        .iter()
        .enumerate()
        .map(|(i, &k)| (k, i as u32))
        .collect();
    let n = keys.len();
    let mut i = 0;
    bencher.bench_local(|| {
        i = if i + 1 == n { 0 } else { i + 1 };
        divan::black_box(map.get(&keys[i]).copied())
    });
}

#[divan::bench(args = SIZES)]
fn miss(bencher: Bencher, mb: usize) {
    let mut atlas = warm(mb);
    let mut key = 1u64 << 40;
    let mut placed = 0u32;
    bencher.bench_local(|| {
        key += 1;
        let h = key.wrapping_mul(0x2545_f491_4f6c_dd1d);
        placed += 1;
        if placed == 500 {
            placed = 0;
            atlas.begin_frame();
        }
        let hit = atlas.get(&key).is_some();
        divan::black_box(hit);
        divan::black_box(
            atlas
                .insert(key, 4 + (h % 29) as u16, 4 + ((h >> 8) % 29) as u16)
                .is_ok(),
        )
    });
}

#[divan::bench(args = [2, 8])]
fn replay(bencher: Bencher, mb: usize) {
    let trace = synth(&SynthParams::default());
    let mut atlas: Atlas<u64> = Atlas::new(CacheConfig::with_budget(mb << 20), 2).unwrap();
    let mut i = 0;
    let mut frame = u64::MAX;
    bencher.bench_local(|| {
        let r = &trace[i];
        i = if i + 1 == trace.len() { 0 } else { i + 1 };
        if r.frame != frame {
            frame = r.frame;
            atlas.begin_frame();
        }
        if atlas.get(&r.key).is_none() {
            let _ = atlas.insert(r.key, r.width, r.height);
        }
    });
}
