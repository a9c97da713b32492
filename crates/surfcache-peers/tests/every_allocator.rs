//! Every allocator, ours, the references and the peers, replays the same
//! small fly-through; its event log must pass the one consistency check and
//! its summary must equal the recount of its log.

use surfcache::CacheConfig;
use surfcache_peers::AllocatorKind;
use surfcache_replay::{ReplayAllocator, Request, SynthParams, check_log, replay, synth};

/// Every allocator at its defaults, ours with fixed pages (every slab one
/// page, never divided) and with neither rotation nor moves, with the names
/// the assertions use.
fn cases() -> Vec<(String, AllocatorKind, CacheConfig)> {
    let mut v: Vec<_> = AllocatorKind::ALL
        .into_iter()
        .map(|k| (k.to_string(), k, CacheConfig::default()))
        .collect();
    v.push((
        "kage-fixed".into(),
        AllocatorKind::Kage,
        CacheConfig {
            redivide: false,
            ..CacheConfig::default()
        },
    ));
    // Nothing rotated and no moves, whatever the defaults.
    v.push((
        "kage-plain".into(),
        AllocatorKind::Kage,
        CacheConfig {
            rotate: false,
            move_budget: 0,
            ..CacheConfig::default()
        },
    ));
    v
}

fn peers() -> impl Iterator<Item = AllocatorKind> {
    AllocatorKind::ALL.into_iter().filter(|k| k.is_peer())
}

fn peer(kind: AllocatorKind, budget: usize) -> Box<dyn ReplayAllocator> {
    kind.build(CacheConfig::with_budget(budget), &[])
        .unwrap_or_else(|e| panic!("{kind} at {budget} bytes: {e}"))
}

fn small_trace() -> Vec<Request> {
    synth(&SynthParams {
        seed: 7,
        frames: 150,
        surfaces: 600,
    })
}

#[test]
fn every_log_passes_the_check_and_matches_its_summary() {
    let trace = small_trace();
    assert!(trace.len() > 10_000, "the trace exercises the caches");
    for (name, kind, config) in cases() {
        // The trace's surfaces add up to ~0.7 MiB: the two smaller budgets
        // make everyone evict (and some reject), 1 MiB holds nearly all.
        for budget in [256 << 10, 512 << 10, 1 << 20] {
            let config = CacheConfig {
                budget_bytes: budget,
                ..config.clone()
            };
            let mut alloc = kind.build(config.clone(), &trace).unwrap();
            let r = replay(alloc.as_mut(), &trace, true);
            let pages = alloc.pages();
            let rc = check_log(&trace, &pages, &r.events, kind.geometry())
                .unwrap_or_else(|e| panic!("{name} at {budget} bytes: {e}"));
            let s = &r.summary;
            let at = format!("{name} at {budget} bytes");
            assert_eq!(s.requests, trace.len() as u64, "{at}");
            assert_eq!(s.hits, rc.hits, "{at}");
            assert_eq!(s.misses, rc.misses, "{at}");
            assert_eq!(s.rejects, rc.rejects, "{at}");
            assert_eq!(s.evictions, rc.evictions, "{at}");
            assert_eq!(s.moves, rc.moves, "{at}");
            assert_eq!(s.moved_texels, rc.moved_texels, "{at}");
            assert_eq!(s.divisions, rc.divisions, "{at}");
            if !pages.is_empty() {
                let paged: u64 = pages
                    .iter()
                    .map(|p| u64::from(p.width) * u64::from(p.height))
                    .sum();
                assert_eq!(paged, s.cache_texels, "{at}: the pages are the cache");
            }
            // Waste is recounted from the log wherever pages are divisions:
            // ours and the fluid references (no pages, no waste).
            match rc.mean_waste_pct(s.cache_texels) {
                Some(recount) => assert!(
                    (recount - s.mean_waste_pct).abs() < 1e-9,
                    "{at}: waste {} recounted {recount}",
                    s.mean_waste_pct
                ),
                None => assert!(
                    kind.is_peer() || s.mean_waste_pct == 0.0,
                    "{at}: waste {} not recounted",
                    s.mean_waste_pct
                ),
            }
            match name.as_str() {
                "kage" => assert!(s.divisions > 0, "{at}: pages divided by demand"),
                "kage-fixed" => assert_eq!(s.divisions, 0, "{at}: fixed pages"),
                _ => {}
            }
            // Slivers are stored rotated where the configuration allows it;
            // the peers and pow2's rounded sizes never are.
            if config.rotate && name.starts_with("kage") {
                assert!(rc.rotated > 0, "{at}: slivers stored rotated");
            } else if !config.rotate || kind.is_peer() {
                assert_eq!(rc.rotated, 0, "{at}: nothing rotated");
            }
            if config.move_budget == 0 {
                assert_eq!(s.moves, 0, "{at}: no moves without a budget");
            }
            assert_eq!(s.texels_built, rc.texels_built, "{at}");
            assert_eq!(s.hits + s.misses + s.rejects, s.requests, "{at}");
            assert!(s.misses > 0 && s.hits > 0, "{at}");
            assert!(
                (0.0..=100.0).contains(&s.mean_waste_pct)
                    && (0.0..=100.0).contains(&s.mean_free_pct)
                    && s.mean_waste_pct + s.mean_free_pct <= 100.0 + 1e-9,
                "{at}: waste {} free {}",
                s.mean_waste_pct,
                s.mean_free_pct
            );
            if kind.is_peer() {
                assert_eq!(pages.len(), 1, "{at}: one atlas page");
                assert_eq!(
                    u64::from(pages[0].width) * u64::from(pages[0].height),
                    s.cache_texels,
                    "{at}"
                );
                assert!(s.evictions > 0 || budget == 1 << 20, "{at} evicts");
            }
        }
    }
}

#[test]
fn tiny_and_huge_budgets_do_not_panic() {
    let trace = small_trace();
    let short = &trace[..2_000];
    for kind in peers() {
        // 64 KiB: 128 × 256 texels, most surfaces rejected; 8 bytes: 2 × 2.
        for budget in [64 << 10, 8, 2] {
            let mut alloc = peer(kind, budget);
            let r = replay(alloc.as_mut(), short, true);
            check_log(short, &alloc.pages(), &r.events, kind.geometry())
                .unwrap_or_else(|e| panic!("{kind} at {budget} bytes: {e}"));
        }
        let build = |budget| kind.build(CacheConfig::with_budget(budget), &[]);
        assert!(build(1).is_err(), "{kind}: no texel is an error");
        assert!(build(8 << 30).is_err(), "{kind}: too large is an error");
    }
}

#[test]
fn a_frame_that_needs_more_than_the_atlas_is_rejected_without_evicting_its_own() {
    // 2 MiB = 1024 × 1024 texels: 16 surfaces of 256 × 256 fill it. Frame 0
    // asks for 20 of them, frame 1 for 20 others.
    let mut trace = Vec::new();
    for frame in 0..2u64 {
        for k in 0..20 {
            trace.push(Request {
                frame,
                key: frame * 100 + k,
                width: 256,
                height: 256,
            });
        }
    }
    for kind in peers() {
        let mut alloc = peer(kind, 2 << 20);
        let r = replay(alloc.as_mut(), &trace, true);
        let rc = check_log(&trace, &alloc.pages(), &r.events, kind.geometry())
            .unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(rc.misses, 32, "{kind}: 16 per frame fit");
        assert_eq!(rc.rejects, 8, "{kind}");
        assert_eq!(rc.evictions, 16, "{kind}: frame 1 replaces frame 0");
    }
}
