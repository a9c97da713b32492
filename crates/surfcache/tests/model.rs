//! Property tests: random frames of gets, inserts and removes against a
//! simple model, with every invariant checked after every step.

use std::collections::{HashMap, HashSet};

use proptest::prelude::*;
use surfcache::{
    Atlas, CacheConfig, Change, GapChoice, InsertError, Layout, Placement, Policy, SurfaceCache,
};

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
        any::<bool>(),
        prop_oneof![Just(0u64), Just(600), Just(1 << 20)],
        prop_oneof![Just(CacheConfig::DEFAULT_ROW_PADDING), Just(0u16), Just(3)],
    )
        .prop_map(
            |(
                layout,
                policy,
                gap_choice,
                search_depth,
                height_step,
                search_pages,
                redivide,
                rotate,
                move_budget,
                row_padding,
            )| {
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
                    rotate,
                    move_budget,
                    row_padding,
                    ..CacheConfig::default()
                }
            },
        )
}

/// Fill value of a key: a hit must return the texels written at insert.
fn texel(key: u16, u: u16, v: u16) -> u16 {
    key.wrapping_mul(31) ^ u.wrapping_mul(7) ^ v.wrapping_mul(13)
}

/// A texel whose default, the arena's initial value, is a sentinel that no
/// surface is ever filled with: padding that still holds it was never
/// written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Tx(u16);

const SENTINEL: Tx = Tx(0xDEAD);

impl Default for Tx {
    fn default() -> Self {
        SENTINEL
    }
}

/// Every padding texel of the arena (the last `stride - page_width` of each
/// row) still holds the sentinel.
fn padding_untouched(cache: &SurfaceCache<u16, Tx>) -> Result<(), String> {
    let (stride, width) = (cache.stride(), usize::from(cache.config().page_width));
    for (row, texels) in cache.arena().chunks(stride).enumerate() {
        if let Some(x) = texels[width..].iter().position(|&t| t != SENTINEL) {
            return Err(format!("padding texel {x} of row {row} was written"));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn padding_is_never_written(config in config(), ops in prop::collection::vec(op(), 1..300)) {
        let mut cache: SurfaceCache<u16, Tx> = SurfaceCache::new(config).unwrap();
        let (stride, width) = (cache.stride(), usize::from(cache.config().page_width));
        prop_assert_eq!(stride, width + usize::from(cache.config().row_padding));
        prop_assert_eq!(cache.arena().len() % stride, 0);
        let mut placed = Vec::new();
        for (i, op) in ops.into_iter().enumerate() {
            match op {
                Op::Frame => {
                    // Fill the frame's placements the renderer's way, page
                    // by page, then begin the next frame.
                    let mut pages = cache.pages_mut();
                    for (key, p) in placed.drain(..) {
                        let p: Placement = p;
                        if let Some(page) = pages.iter_mut().find(|g| g.index == p.page) {
                            page.surface(&p).fill(Tx(key));
                        }
                    }
                    drop(pages);
                    cache.begin_frame();
                }
                Op::Remove { key } => {
                    cache.remove(&key);
                }
                // Every other miss is filled at once, the rest at the frame's end.
                Op::Request { key, width, height } => {
                    if cache.get(&key).is_none() {
                        if i % 2 == 0 {
                            if let Ok(mut s) = cache.insert(key, width, height) {
                                s.fill(Tx(key));
                            }
                        } else if let Ok(p) = cache.place(key, width, height) {
                            placed.retain(|&(k, _)| k != key);
                            placed.push((key, p));
                        }
                        // A placement's moves may have shifted pending ones.
                        for (k, p) in &mut placed {
                            if let Some(s) = cache.peek(k) {
                                *p = s.placement;
                            }
                        }
                        placed.retain(|(k, _)| cache.contains(k));
                    }
                }
            }
            if let Err(e) = padding_untouched(&cache) {
                prop_assert!(false, "{}", e);
            }
        }
    }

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
                        let p = s.placement;
                        let held = if p.rotated { (p.height, p.width) } else { (p.width, p.height) };
                        prop_assert_eq!(held, (w, h));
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
                                let p = slot.placement;
                                prop_assert_eq!(p.rotated, (p.width, p.height) != (width, height));
                                // Stored row r, column c is texel (c, r), or (r, c) rotated.
                                for r in 0..p.height {
                                    for (c, t) in slot.row_mut(r).iter_mut().enumerate() {
                                        let c = c as u16;
                                        *t = if p.rotated { texel(key, r, c) } else { texel(key, c, r) };
                                    }
                                }
                                misses += 1;
                                built += u64::from(width) * u64::from(height);
                                for k in cache.last_evicted() {
                                    prop_assert!(!framed || !this_frame.contains(k), "evicted {} used this frame", k);
                                    prop_assert!(model.remove(k).is_some());
                                    evictions += 1;
                                }
                                for change in cache.last_changes() {
                                    if let Change::Moved { key: k, .. } = change {
                                        prop_assert!(!framed || !this_frame.contains(k), "moved {} used this frame", k);
                                        prop_assert!(model.contains_key(k));
                                    }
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
        let mut reader = Reader::new(atlas.slabs().iter().map(|s| (s.y, s.rows)).collect(), atlas.width());
        for op in ops {
            match op {
                Op::Frame => { cache.begin_frame(); atlas.begin_frame(); }
                Op::Remove { key } => {
                    prop_assert_eq!(cache.remove(&key), atlas.remove(&key));
                    reader.live.remove(&key);
                }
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
                                let changes = alloc.changes.to_vec();
                                let placed = alloc.placement;
                                reader.apply(&changes).map_err(TestCaseError::fail)?;
                                reader.place(key, placed).map_err(TestCaseError::fail)?;
                            }
                            Err(e) => {
                                prop_assert_eq!(Err(e), c);
                                reader.apply(atlas.last_changes()).map_err(TestCaseError::fail)?;
                            }
                        }
                    }
                }
            }
        }
        prop_assert!(atlas.check_invariants().is_ok());
    }
}

/// An outside reader of the change stream, as the replay's log checker is:
/// it keeps each slab's divisions and the live rectangles, and holds every
/// placement to lie in one division at its top row, apart from the others,
/// and every division to cut no live rectangle.
/// Rows `(first, count)`.
type Rows = (u32, u32);

struct Reader {
    /// Per slab its rows and its divisions.
    slabs: Vec<(Rows, Vec<Rows>)>,
    live: HashMap<u16, Placement>,
    width: u16,
}

impl Reader {
    fn new(slabs: Vec<(u32, u32)>, width: u16) -> Self {
        // A slab not yet divided is one page of its full height.
        let slabs = slabs.into_iter().map(|s| (s, vec![s])).collect();
        Reader {
            slabs,
            live: HashMap::new(),
            width,
        }
    }

    fn apply(&mut self, changes: &[Change<u16>]) -> Result<(), String> {
        for change in changes {
            match change {
                Change::Evicted(k) => {
                    self.live
                        .remove(k)
                        .ok_or(format!("evicted {k}, not live"))?;
                }
                Change::Moved { key, from, to } => {
                    if self.live.get(key) != Some(from) {
                        return Err(format!("moved {key} from where it is not"));
                    }
                    self.live.remove(key);
                    self.place(*key, *to)?;
                }
                Change::Divided(d) => {
                    let ((sy, rows), divisions) = &mut self.slabs[d.slab as usize];
                    let (y, h) = (d.y, u32::from(d.height));
                    if y < *sy || y + h > *sy + *rows {
                        return Err(format!("division {d:?} leaves its slab"));
                    }
                    for p in self.live.values() {
                        if p.y < y + h
                            && y < p.y + u32::from(p.height)
                            && p.y >= *sy
                            && p.y < *sy + *rows
                        {
                            return Err(format!("division {d:?} cuts a live surface at {p:?}"));
                        }
                    }
                    divisions.retain(|&(dy, dh)| dy + dh <= y || y + h <= dy);
                    divisions.push((y, h));
                }
            }
        }
        Ok(())
    }

    fn place(&mut self, key: u16, p: Placement) -> Result<(), String> {
        let in_division = self.slabs.iter().any(|(_, ds)| {
            ds.iter()
                .any(|&(y, h)| y == p.y && u32::from(p.height) <= h)
        });
        if !in_division || p.x + p.width > self.width {
            return Err(format!("{key} at {p:?} is at the top of no division"));
        }
        for (k, q) in &self.live {
            let apart = p.x + p.width <= q.x
                || q.x + q.width <= p.x
                || p.y + u32::from(p.height) <= q.y
                || q.y + u32::from(q.height) <= p.y;
            if !apart {
                return Err(format!("{key} at {p:?} overlaps {k} at {q:?}"));
            }
        }
        self.live.insert(key, p);
        Ok(())
    }
}

#[test]
fn a_key_asked_for_at_another_size_is_a_changed_surface() {
    let config = CacheConfig {
        rotate: false,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u32> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    let (_, hit) = cache.get_or_insert_with(7, 10, 4, |s| s.fill(1)).unwrap();
    assert!(!hit);
    let (s, hit) = cache.get_or_insert_with(7, 12, 4, |s| s.fill(2)).unwrap();
    assert!(!hit, "another size is a miss, never the old slot");
    assert_eq!((s.placement.width, s.placement.height), (12, 4));
    assert_eq!(*s.texel(11, 3), 2);
    let (_, hit) = cache.get_or_insert_with(7, 12, 4, |s| s.fill(3)).unwrap();
    assert!(hit);
    assert_eq!(cache.len(), 1);
    assert_eq!(cache.stats().misses, 2);
    cache.check_invariants().unwrap();
}

#[test]
fn rotation_stores_slivers_across_and_reads_them_back() {
    let config = CacheConfig {
        rotate: true,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u16> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    // 200×3 wastes 5 rows of an 8-tall page; 3×200 wastes nothing in a 200-tall one.
    let mut slot = cache.insert(1, 200, 3).unwrap();
    let p = slot.placement;
    assert!(p.rotated);
    assert_eq!((p.width, p.height), (3, 200));
    for r in 0..p.height {
        for (c, t) in slot.row_mut(r).iter_mut().enumerate() {
            *t = texel(1, r, c as u16);
        }
    }
    let s = cache.get(&1).unwrap();
    for v in 0..3 {
        for u in 0..200 {
            assert_eq!(*s.texel(u, v), texel(1, u, v));
        }
    }
    assert_eq!(cache.stats().waste_texels, 0);
    // A square surface is never rotated.
    assert!(!cache.insert(2, 20, 20).unwrap().placement.rotated);
}

#[test]
fn scattered_free_rows_join_by_moving_pages() {
    // Two slabs of 256 rows, each divided into two pages 128 tall.
    let config = CacheConfig {
        budget_bytes: 2 * 256 * 256 * 2,
        layout: Layout::Uniform,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u16> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    for k in 0..4u16 {
        cache.insert(k, 200, 128).unwrap().fill(k);
    }
    // One page of each slab empties: 256 free rows in all, 128 in a run.
    let slab_of = |cache: &SurfaceCache<u16>, k: u16| cache.peek(&k).unwrap().placement.y / 256;
    let first = slab_of(&cache, 0);
    let other = (0..4u16).find(|&k| slab_of(&cache, k) != first).unwrap();
    let kept = (0..4u16)
        .find(|&k| k != 0 && slab_of(&cache, k) == first)
        .unwrap();
    let moving_slab_mate = (0..4u16)
        .find(|&k| k != other && slab_of(&cache, k) != first)
        .unwrap();
    cache.remove(&0);
    cache.remove(&moving_slab_mate);
    cache.begin_frame();
    // A surface 256 tall needs a whole slab: a page moves instead of
    // anything being evicted.
    let placed = cache.place(100, 256, 256).unwrap();
    assert_eq!(cache.last_evicted(), &[] as &[u16], "moved, not evicted");
    let changes = cache.last_changes().to_vec();
    let moved: Vec<u16> = changes
        .iter()
        .filter_map(|c| match c {
            Change::Moved { key, .. } => Some(*key),
            _ => None,
        })
        .collect();
    assert_eq!(moved.len(), 1, "{changes:?}");
    assert!(moved[0] == kept || moved[0] == other);
    // The moved page's division comes before its move, the new page's last.
    assert!(matches!(changes.first(), Some(Change::Divided(d)) if d.height == 128));
    assert!(matches!(changes.last(), Some(Change::Divided(d)) if d.height == 256));
    assert_eq!(placed.y % 256, 0);
    for k in [kept, other] {
        let s = cache.peek(&k).unwrap();
        let p = s.placement;
        assert!(
            (0..p.height).all(|v| s.row(v).iter().all(|&t| t == k)),
            "{k} kept its texels"
        );
    }
    let st = cache.stats();
    assert_eq!((st.moves, st.moved_texels), (1, 200 * 128));
    cache.check_invariants().unwrap();
}

#[test]
fn compaction_joins_gaps_and_keeps_texels() {
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(8, 1)]),
        max_height: 8,
        redivide: false,
        move_budget: 1 << 20,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u16> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    // Eight surfaces 32 wide fill the page; every other one is removed,
    // leaving four gaps of 32: none fits 64 until the page is compacted.
    for k in 0..8u16 {
        cache.insert(k, 32, 8).unwrap().fill(k);
    }
    for k in (0..8u16).step_by(2) {
        cache.remove(&k);
    }
    cache.begin_frame();
    let placed = cache.place(100, 64, 8).unwrap();
    assert_eq!(
        cache.last_evicted(),
        &[] as &[u16],
        "compaction instead of eviction"
    );
    let moves: Vec<u16> = cache
        .last_changes()
        .iter()
        .filter_map(|c| match c {
            Change::Moved { key, .. } => Some(*key),
            _ => None,
        })
        .collect();
    assert_eq!(moves, vec![1, 3, 5, 7]);
    assert_eq!(placed.x, 128);
    for k in [1u16, 3, 5, 7] {
        let s = cache.peek(&k).unwrap();
        let p = s.placement;
        assert!(
            (0..p.height).all(|v| s.row(v).iter().all(|&t| t == k)),
            "{k} kept its texels"
        );
    }
    let st = cache.stats();
    assert_eq!((st.moves, st.moved_texels), (4, 4 * 32 * 8));
    cache.check_invariants().unwrap();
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
    // One page per class: the 256 class holds one full-size surface (and
    // unrotated, the next one finds no gap beside it).
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(256, 1)]),
        redivide: false,
        rotate: false,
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
fn a_refusal_holds_only_until_room_can_appear() {
    // A class refused in a frame is refused again for as wide a surface
    // (without a search); a removal, a narrower surface or a new frame can
    // find room again.
    let config = CacheConfig {
        layout: Layout::Explicit(vec![(64, 2)]),
        redivide: false,
        rotate: false,
        max_width: 256,
        max_height: 64,
        ..CacheConfig::default()
    };
    let mut cache: SurfaceCache<u32> = SurfaceCache::new(config).unwrap();
    cache.begin_frame();
    for key in 0..6 {
        cache.insert(key, 80, 64).unwrap();
    }
    assert_eq!(cache.insert(10, 80, 64).unwrap_err(), InsertError::NoRoom);
    assert_eq!(cache.insert(11, 96, 64).unwrap_err(), InsertError::NoRoom);
    // 16 columns are left in each page: a narrower surface still fits.
    cache.insert(12, 16, 64).unwrap();
    assert_eq!(cache.insert(13, 80, 64).unwrap_err(), InsertError::NoRoom);
    assert!(cache.remove(&3));
    cache.insert(13, 80, 64).unwrap();
    assert_eq!(cache.insert(14, 80, 64).unwrap_err(), InsertError::NoRoom);
    assert_eq!(cache.stats().rejects, 4);
    cache.begin_frame();
    cache.insert(14, 80, 64).unwrap();
    assert_eq!(cache.last_evicted().len(), 1);
    cache.check_invariants().unwrap();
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
        rotate: false,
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
