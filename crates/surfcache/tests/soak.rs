//! Soak: long runs of random frames, lookups, placements and removals over
//! several configurations, with the invariant checker every few thousand
//! steps and a final recount against a shadow model.
//!
//! The short form runs with the tests; the long form (tens of millions of
//! operations) is `cargo test --release -p surfcache --test soak -- --ignored soak`.

use std::collections::{HashMap, HashSet};

use surfcache::{Atlas, CacheConfig, GapChoice, InsertError, Layout, Policy, SurfaceCache};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn configs() -> Vec<(&'static str, CacheConfig)> {
    let base = CacheConfig::with_budget(1 << 20);
    vec![
        ("default", base.clone()),
        (
            "uniform-smallest",
            CacheConfig {
                layout: Layout::Uniform,
                gap_choice: GapChoice::Smallest,
                height_step: 16,
                budget_bytes: 3 << 20,
                ..base.clone()
            },
        ),
        (
            "steep-sum",
            CacheConfig {
                layout: Layout::Perspective { exponent: 2.5 },
                policy: Policy::SumOfAges,
                ..base.clone()
            },
        ),
        (
            "area-exhaustive",
            CacheConfig {
                policy: Policy::AreaWeighted,
                search_depth: None,
                budget_bytes: 2 << 20,
                ..base.clone()
            },
        ),
        (
            "narrow-pages",
            CacheConfig {
                page_width: 64,
                max_width: 64,
                max_height: 64,
                height_step: 4,
                search_depth: Some(3),
                search_pages: 1,
                ..base.clone()
            },
        ),
        (
            "redivide",
            CacheConfig {
                redivide: true,
                budget_bytes: 2 << 20,
                ..base.clone()
            },
        ),
        (
            "redivide-narrow",
            CacheConfig {
                redivide: true,
                page_width: 128,
                max_width: 128,
                max_height: 128,
                height_step: 16,
                gap_choice: GapChoice::Smallest,
                ..base.clone()
            },
        ),
        (
            "explicit",
            CacheConfig {
                layout: Layout::Explicit(vec![(8, 40), (32, 12), (100, 4), (256, 2)]),
                budget_bytes: 2 << 20,
                ..base
            },
        ),
    ]
}

/// Drives one cache for `steps` operations; returns (placements, evictions, rejects).
fn soak(
    name: &str,
    config: CacheConfig,
    steps: u64,
    check_every: u64,
    seed: u64,
) -> (u64, u64, u64) {
    let max = (config.max_width, config.max_height);
    let mut cache: SurfaceCache<u32, u32> = SurfaceCache::new(config.clone()).unwrap();
    let mut atlas: Atlas<u32> = Atlas::new(config, 4).unwrap();
    let mut rng = Rng(seed);
    let mut model: HashMap<u32, (u16, u16)> = HashMap::new();
    let mut frame: HashSet<u32> = HashSet::new();
    // The soak begins its first frame at once: pinning is what it checks.
    cache.begin_frame();
    atlas.begin_frame();
    let (mut placed, mut evicted, mut rejected) = (0u64, 0u64, 0u64);
    // A working set that drifts: keys near a moving centre, like a camera.
    for step in 0..steps {
        if rng.below(300) == 0 {
            cache.begin_frame();
            atlas.begin_frame();
            frame.clear();
        }
        let centre = (step / 2000) as u32 * 37;
        let key = centre + rng.below(3000) as u32;
        match rng.below(100) {
            0 => {
                let was = model.remove(&key).is_some();
                assert_eq!(cache.remove(&key), was);
                assert_eq!(atlas.remove(&key), was);
                frame.remove(&key);
            }
            _ => {
                let h = u64::from(key).wrapping_mul(0x2545_f491_4f6c_dd1d);
                // Mostly small, some slivers, a few large; sizes from the key.
                let (w, hh) = match h % 10 {
                    0 => (1 + (h >> 8) % u64::from(max.0), 1 + (h >> 20) % 4),
                    1 => (1 + (h >> 8) % 4, 1 + (h >> 20) % u64::from(max.1)),
                    2 => (
                        u64::from(max.0) - (h >> 8) % 16,
                        u64::from(max.1) - (h >> 20) % 16,
                    ),
                    _ => (1 + (h >> 8) % 40, 1 + (h >> 20) % 40),
                };
                let (w, hh) = (
                    w.min(u64::from(max.0)) as u16,
                    hh.min(u64::from(max.1)) as u16,
                );
                let hit = cache.get(&key).is_some();
                assert_eq!(
                    hit,
                    atlas.get(&key).is_some(),
                    "{name}: atlas and cache disagree"
                );
                assert_eq!(
                    hit,
                    model.contains_key(&key),
                    "{name}: model disagrees at step {step}"
                );
                if !hit {
                    let a = atlas
                        .insert(key, w, hh)
                        .map(|a| (a.placement, a.evicted.to_vec()));
                    match cache.insert(key, w, hh) {
                        Ok(mut slot) => {
                            slot.fill(key);
                            let p = slot.placement;
                            placed += 1;
                            for k in cache.last_evicted() {
                                assert!(!frame.contains(k), "{name}: evicted {k}, used this frame");
                                assert!(model.remove(k).is_some());
                                evicted += 1;
                            }
                            let (ap, ae) = a.expect("atlas placed too");
                            assert_eq!((ap, &ae[..]), (p, cache.last_evicted()));
                            model.insert(key, (w, hh));
                        }
                        Err(InsertError::NoRoom) => {
                            assert!(a.is_err());
                            rejected += 1;
                        }
                        Err(e) => panic!("{name}: {e}"),
                    }
                }
                if model.contains_key(&key) {
                    frame.insert(key);
                }
            }
        }
        if step % check_every == 0 {
            cache
                .check_invariants()
                .unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
            atlas
                .check_invariants()
                .unwrap_or_else(|e| panic!("{name} step {step}: {e}"));
        }
    }
    // Final recount: every cached surface still holds the texels written at
    // its placement, and the statistics add up.
    cache.check_invariants().unwrap();
    assert_eq!(cache.len(), model.len());
    for (&k, &(w, h)) in &model {
        let s = cache.peek(&k).expect("model key cached");
        // Stored with u and v swapped where the cache rotated it.
        let stored = if s.placement.rotated { (h, w) } else { (w, h) };
        assert_eq!((s.placement.width, s.placement.height), stored);
        for v in 0..stored.1 {
            assert!(
                s.row(v).iter().all(|&t| t == k),
                "{name}: texels of {k} overwritten"
            );
        }
    }
    let st = cache.stats();
    assert_eq!(st.misses, placed);
    assert_eq!(st.evictions, evicted);
    assert_eq!(st.rejects, rejected);
    assert_eq!(
        st.used_texels + st.waste_texels + st.free_texels,
        st.cache_texels
    );
    (placed, evicted, rejected)
}

#[test]
fn soak_short() {
    for (i, (name, config)) in configs().into_iter().enumerate() {
        let (placed, evicted, _) = soak(name, config, 100_000, 2_000, i as u64 + 1);
        assert!(
            placed > 1000 && evicted > 100,
            "{name}: the soak must exercise eviction"
        );
    }
}

#[test]
#[ignore = "long: run with --release -- --ignored soak"]
fn soak_long() {
    for (i, (name, config)) in configs().into_iter().enumerate() {
        let (placed, evicted, rejected) = soak(name, config, 5_000_000, 250_000, 100 + i as u64);
        eprintln!("{name}: {placed} placed, {evicted} evicted, {rejected} rejected");
    }
}
