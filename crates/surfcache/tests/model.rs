//! Property tests: random frames of gets, inserts and removes against a
//! simple model, with every invariant checked after every step.

use std::collections::{HashMap, HashSet};

use proptest::prelude::*;
use surfcache::{Atlas, CacheConfig, GapChoice, InsertError, Layout, Policy, SurfaceCache};

#[derive(Clone, Debug)]
enum Op {
    Frame,
    Request { key: u16, width: u16, height: u16 },
    Remove { key: u16 },
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => Just(Op::Frame),
        12 => (0u16..200, 1u16..=256, 1u16..=256).prop_map(|(key, w, h)| Op::Request {
            key,
            // Keys decide sizes, as in a renderer (a key names the surface).
            width: 1 + (w % 96) * ((key % 3) + 1) % 256,
            height: 1 + (h + key) % 128,
        }),
        1 => (0u16..200).prop_map(|key| Op::Remove { key }),
    ]
}

fn config() -> impl Strategy<Value = CacheConfig> {
    (
        prop_oneof![
            Just(Layout::Uniform),
            (0.0f32..3.0).prop_map(|exponent| Layout::Perspective { exponent }),
            Just(Layout::Explicit(vec![(16, 6), (64, 3), (128, 2), (256, 1)])),
        ],
        prop_oneof![
            Just(Policy::Newest),
            Just(Policy::SumOfAges),
            Just(Policy::AreaWeighted)
        ],
        prop_oneof![Just(GapChoice::Smallest), Just(GapChoice::First)],
        prop_oneof![Just(None), Just(Some(0)), Just(Some(1)), Just(Some(8))],
        prop_oneof![Just(8u16), Just(16), Just(32)],
        1usize..4,
        any::<bool>(),
    )
        .prop_map(
            |(layout, policy, gap_choice, search_depth, height_step, search_pages, redivide)| {
                CacheConfig {
                    budget_bytes: 2 * 256 * 1400,
                    max_height: 128,
                    height_step,
                    layout: match layout {
                        Layout::Explicit(_) => Layout::Explicit(vec![(16, 6), (64, 3), (128, 2)]),
                        other => other,
                    },
                    policy,
                    gap_choice,
                    search_depth,
                    search_pages,
                    redivide,
                    ..CacheConfig::default()
                }
            },
        )
}

/// Fill value of a key: a hit must return the texels written at insert.
fn texel(key: u16, u: u16, v: u16) -> u16 {
    key.wrapping_mul(31) ^ u.wrapping_mul(7) ^ v.wrapping_mul(13)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn cache_agrees_with_the_model(config in config(), ops in prop::collection::vec(op(), 1..400)) {
        let mut cache: SurfaceCache<u16> = SurfaceCache::new(config).unwrap();
        // The model: which keys are cached, their sizes, and the keys used
        // in the current frame.
        let mut model: HashMap<u16, (u16, u16)> = HashMap::new();
        let mut this_frame: HashSet<u16> = HashSet::new();
        // Nothing is pinned before the first frame begins.
        let mut framed = false;
        let (mut hits, mut misses, mut rejects, mut evictions, mut built) = (0u64, 0u64, 0u64, 0u64, 0u64);
        for op in ops {
            match op {
                Op::Frame => {
                    cache.begin_frame();
                    this_frame.clear();
                    framed = true;
                }
                Op::Remove { key } => {
                    prop_assert_eq!(cache.remove(&key), model.remove(&key).is_some());
                    this_frame.remove(&key);
                }
                Op::Request { key, width, height } => {
                    if let Some(&(w, h)) = model.get(&key) {
                        let s = cache.get(&key).expect("model says cached");
                        prop_assert_eq!((s.placement.width, s.placement.height), (w, h));
                        for v in 0..h {
                            for u in 0..w {
                                prop_assert_eq!(*s.texel(u, v), texel(key, u, v));
                            }
                        }
                        hits += 1;
                        this_frame.insert(key);
                    } else {
                        match cache.insert(key, width, height) {
                            Ok(mut slot) => {
                                for v in 0..height {
                                    for (u, t) in slot.row_mut(v).iter_mut().enumerate() {
                                        *t = texel(key, u as u16, v);
                                    }
                                }
                                misses += 1;
                                built += u64::from(width) * u64::from(height);
                                for k in cache.last_evicted() {
                                    prop_assert!(!framed || !this_frame.contains(k), "evicted {} used this frame", k);
                                    prop_assert!(model.remove(k).is_some());
                                    evictions += 1;
                                }
                                model.insert(key, (width, height));
                                this_frame.insert(key);
                            }
                            Err(InsertError::NoRoom) => {
                                prop_assert!(cache.last_evicted().is_empty());
                                rejects += 1;
                            }
                            Err(e) => prop_assert!(false, "unexpected {e}"),
                        }
                    }
                }
            }
            if let Err(e) = cache.check_invariants() {
                prop_assert!(false, "{}", e);
            }
            prop_assert_eq!(cache.len(), model.len());
            for k in model.keys() {
                prop_assert!(cache.contains(k));
            }
            let st = cache.stats();
            prop_assert_eq!((st.hits, st.misses, st.rejects, st.evictions, st.texels_built),
                (hits, misses, rejects, evictions, built));
            prop_assert_eq!(st.used_texels + st.waste_texels + st.free_texels, st.cache_texels);
            // Pages never overlap and lie inside the arena.
            let mut rows = 0;
            for page in cache.pages() {
                // Row order, no overlap (re-division may leave rows unused).
                prop_assert!(page.y() >= rows);
                rows = page.y() + u32::from(page.height());
                let mut end = 0;
                for e in page.entries() {
                    prop_assert!(e.x >= end && e.x + e.width <= page.width() && e.height <= page.height());
                    end = e.x + e.width;
                    prop_assert_eq!(e.pinned, framed && this_frame.contains(e.key));
                }
            }
            prop_assert!(rows as usize * cache.stride() <= cache.arena().len());
        }
    }

    #[test]
    fn atlas_places_what_the_cache_places(config in config(), ops in prop::collection::vec(op(), 1..200)) {
        // Same engine: the atlas and the cache make the same decisions.
        let mut cache: SurfaceCache<u16> = SurfaceCache::new(config.clone()).unwrap();
        let mut atlas: Atlas<u16> = Atlas::new(config, 2).unwrap();
        for op in ops {
            match op {
                Op::Frame => { cache.begin_frame(); atlas.begin_frame(); }
                Op::Remove { key } => prop_assert_eq!(cache.remove(&key), atlas.remove(&key)),
                Op::Request { key, width, height } => {
                    let a = atlas.get(&key);
                    let c = cache.get(&key).map(|s| s.placement);
                    prop_assert_eq!(a, c);
                    if a.is_none() {
                        let c = cache.place(key, width, height);
                        let c_evicted = cache.last_evicted().to_vec();
                        match atlas.insert(key, width, height) {
                            Ok(alloc) => {
                                prop_assert_eq!(Ok(alloc.placement), c);
                                prop_assert_eq!(alloc.evicted, &c_evicted[..]);
                            }
                            Err(e) => prop_assert_eq!(Err(e), c),
                        }
                    }
                }
            }
        }
        prop_assert!(atlas.check_invariants().is_ok());
    }
}

#[test]
fn sizes_are_checked() {
    let mut cache: SurfaceCache<u32> = SurfaceCache::new(CacheConfig::default()).unwrap();
    assert_eq!(
        cache.insert(1, 0, 5).unwrap_err(),
        InsertError::ZeroSize {
            width: 0,
            height: 5
        }
    );
    assert_eq!(
        cache.insert(1, 257, 5).unwrap_err(),
        InsertError::TooLarge {
            width: 257,
            height: 5,
            max: (256, 256)
        }
    );
    assert!(cache.insert(1, 256, 256).is_ok());
    assert!(cache.insert(2, 1, 1).is_ok());
    cache.check_invariants().unwrap();
}

#[test]
fn a_pinned_frame_rejects_instead_of_evicting() {
    // One page per class: the 256 class holds one full-size surface.
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(256, 1)]),
        redivide: false,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u32> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    cache.insert(1, 256, 200).unwrap();
    assert_eq!(cache.insert(2, 256, 10).unwrap_err(), InsertError::NoRoom);
    assert_eq!(cache.stats().rejects, 1);
    cache.begin_frame();
    cache.insert(2, 256, 10).unwrap();
    assert_eq!(cache.last_evicted(), &[1]);
}

#[test]
fn gaps_are_used_before_evicting_and_runs_by_age() {
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(16, 1)]),
        max_height: 16,
        redivide: false,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u32> = SurfaceCache::new(config).unwrap();
    // Fill the page with eight 32-wide surfaces, oldest first.
    for k in 0..8 {
        cache.begin_frame();
        let s = cache.insert(k, 32, 16).unwrap();
        assert_eq!(s.placement.x as u32, 32 * k);
    }
    cache.remove(&3);
    // A 20-wide surface takes the gap left by 3, evicting nothing.
    cache.begin_frame();
    let p = cache.place(100, 20, 16).unwrap();
    assert_eq!((p.x, cache.last_evicted().len()), (96, 0));
    // Touch 0 and 1: now the oldest run 64 wide is [2, 100+gap] … or [4, 5].
    cache.begin_frame();
    cache.get(&0);
    cache.get(&1);
    cache.begin_frame();
    let p = cache.place(200, 64, 8).unwrap();
    // Candidates: [2 + 100 + gap] has newest member 100 (the youngest);
    // [4, 5] has newest 5: older, so it goes, and the new surface starts at
    // the left end of the run, the 12-texel gap before 4 included.
    assert_eq!(p.x, 116);
    let mut evicted = cache.last_evicted().to_vec();
    evicted.sort();
    assert_eq!(evicted, vec![4, 5]);
    cache.check_invariants().unwrap();
}

#[test]
fn without_frames_nothing_is_pinned() {
    // A cache that never calls begin_frame is a plain LRU cache: when full,
    // it evicts rather than refusing.
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(256, 1)]),
        redivide: false,
        ..CacheConfig::default()
    };
    let mut atlas: Atlas<u32> = Atlas::new(config, 2).unwrap();
    atlas.insert(1, 256, 200).unwrap();
    let a = atlas.insert(2, 256, 10).unwrap();
    assert_eq!(a.evicted, &[1]);
    assert!(atlas.pages().all(|p| p.entries().all(|e| !e.pinned)));
}

#[test]
fn redivision_makes_room_where_a_fixed_layout_refuses() {
    let run = |redivide: bool| {
        let config = CacheConfig {
            redivide,
            ..CacheConfig::default()
        };
        let mut cache: SurfaceCache<u32> = SurfaceCache::new(config).unwrap();
        // Fill the small classes first, in an old frame.
        cache.begin_frame();
        for k in 0..400 {
            let _ = cache.insert(1000 + k, 24, 8 + (k % 3) as u16 * 8);
        }
        // Each frame asks for the same four full-size surfaces; re-division
        // makes at most one new page a frame.
        let mut cached = 0;
        for _ in 0..4 {
            cache.begin_frame();
            cached = (0..4)
                .filter(|&k| cache.get(&k).is_some() || cache.insert(k, 256, 256).is_ok())
                .count();
            cache.check_invariants().unwrap();
        }
        (cached, cache.slabs().len())
    };
    let (fixed, _) = run(false);
    let (adaptive, slabs) = run(true);
    assert!(fixed < 4, "the fixed layout has {fixed} full-size pages");
    assert_eq!(
        adaptive, 4,
        "re-division should make room for all four in time"
    );
    assert_eq!(slabs, 16, "2 MiB of 16-bit texels is 16 slabs of 256 rows");
}
