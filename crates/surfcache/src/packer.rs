//! The placement engine shared by [`SurfaceCache`](crate::SurfaceCache) and
//! [`Atlas`](crate::Atlas): pages, height classes, gaps, the LRU order,
//! eviction, lookup and statistics. It knows rectangles, never texels.
//!
//! # Data
//!
//! ```text
//! page (height H, width W)      entries sorted by x, gaps implicit
//! ┌──────┬────┬───────────┬──────────────┬─────┬───────┐
//! │  A   │ B  │   gap     │      C       │  D  │  gap  │
//! │      ├────┘ (free)    │              ├─────┘ (free)│
//! │      │waste           │              │waste        │
//! └──────┴────────────────┴──────────────┴─────────────┘
//! ```
//!
//! - `slots`: one record per live surface (key, page, x, size, MRU stamp),
//!   recycled through a free list.
//! - `pages`: per page its entries `(x, width, slot, MRU)` sorted by `x`,
//!   its widest gap and the stamp of its last touch.
//! - per class: the LRU order of its surfaces and of its pages (oldest
//!   first, kept lazily: see `LazyLru`), pages bucketed
//!   by widest gap with a bit set of non-empty buckets (smallest-gap search
//!   in O(W/64)), a max-tree over its pages' widest gaps (first-gap search
//!   in O(log pages)), and incrementally kept statistics.
//! - `lookup`: key → slot.
//!
//! # Insertion
//!
//! For a surface of `w × h`: the potential pages are those of the smallest
//! class at least `h` tall. A gap of width `≥ w` is used first. Otherwise
//! the eviction search looks at candidate pages — the pages of the class's
//! `search_depth` least recently used surfaces and its `search_pages` pages
//! touched least recently — and in each slides a window over the entries: every shortest
//! run of neighbouring surfaces (with the gaps between and beside them) at
//! least `w` wide, containing no surface used this frame, is scored by the
//! [`Policy`]; the best run is evicted and the new surface takes its left
//! end. If the class has neither a gap nor a run, the next taller classes
//! are tried in order, then [`InsertError::NoRoom`] is returned.
//!
//! Costs: a hit is a hash lookup, a binary search in its page's entries and
//! two appends to the LRU queues. A miss is
//! O(entries of one page) for a gap, O(`search_depth` × entries per page)
//! for an eviction; neither grows with the number of pages or surfaces.

use std::hash::Hash;

use rustc_hash::FxHashMap;

use crate::config::{CacheConfig, ConfigError, GapChoice, Policy};
use crate::error::InsertError;
use crate::layout::PagePlan;
use crate::stats::{ClassStats, Stats};

/// Where a surface sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Placement {
    /// Index of its page.
    pub page: u32,
    /// Left column inside the page (and the arena).
    pub x: u16,
    /// First arena row of its page (the surface's top row).
    pub y: u32,
    /// Width in texels.
    pub width: u16,
    /// Height in texels.
    pub height: u16,
}

struct Slot<K> {
    key: K,
    page: u32,
    /// Index of its entry in the page, kept current on every shift, so a hit
    /// finds the entry without searching.
    pos: u16,
    x: u16,
    width: u16,
    height: u16,
    mru: u64,
}

/// A surface in its page. The MRU stamp is kept here as well as in the slot
/// so that the eviction scan reads only the page's own array.
#[derive(Clone, Copy, Debug)]
struct Entry {
    x: u16,
    width: u16,
    slot: u32,
    mru: u64,
}

impl Entry {
    fn end(&self) -> u32 {
        u32::from(self.x) + u32::from(self.width)
    }
}

struct Page {
    y: u32,
    height: u16,
    class: u16,
    entries: Vec<Entry>,
    max_gap: u16,
    bucket_pos: u32,
    touched: u64,
    /// The slab whose rows it lies in.
    slab: u32,
    /// Its place in its class's list of pages.
    class_pos: u32,
    /// False once re-division has taken its rows (its index is reused).
    alive: bool,
}

/// A run of arena rows that pages tile: as tall as the tallest class when
/// pages are re-divided by demand, else exactly one page.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slab {
    /// Index of the slab.
    pub index: u32,
    /// Its first arena row.
    pub y: u32,
    /// Its rows.
    pub rows: u32,
}

/// An LRU order kept lazily: every use appends `(index, stamp)`, and an
/// entry is current while its item still carries that stamp (stamps are
/// unique: the access count). Appending is one sequential write, where
/// relinking a doubly linked list touches two random neighbours on every
/// hit. Stale entries are skipped from the front before each search, and
/// the queue is compacted when it grows past three times the items it
/// orders, so its memory stays O(items) and each use costs O(1) amortised.
#[derive(Default)]
struct LazyLru {
    /// Entries, oldest first, from `head` on.
    queue: Vec<(u32, u64)>,
    head: usize,
}

impl LazyLru {
    #[inline]
    fn push(&mut self, index: u32, stamp: u64) {
        self.queue.push((index, stamp));
    }

    fn len(&self) -> usize {
        self.queue.len() - self.head
    }

    /// The entries, oldest first (stale ones included).
    fn iter(&self) -> impl Iterator<Item = &(u32, u64)> {
        self.queue[self.head..].iter()
    }

    /// Drops stale entries: all of them if the queue is over three times
    /// `items` long, else only those at the front.
    fn tidy(&mut self, items: usize, current: impl Fn(u32, u64) -> bool) {
        if self.len() > 3 * items + 64 {
            let head = self.head;
            self.queue.drain(..head);
            self.head = 0;
            self.queue.retain(|&(i, st)| current(i, st));
        } else {
            while let Some(&(i, st)) = self.queue.get(self.head) {
                if current(i, st) {
                    break;
                }
                self.head += 1;
            }
        }
    }
}

struct Class {
    height: u16,
    /// Its pages; a page's `class_pos` is its place here.
    pages: Vec<u32>,
    /// Surfaces of the class, least recently used first.
    lru: LazyLru,
    /// Pages of the class, least recently touched first.
    page_lru: LazyLru,
    buckets: Vec<Vec<u32>>,
    bits: Vec<u64>,
    tree: MaxTree,
    stats: Stats,
}

/// A run chosen for eviction.
#[derive(Clone, Copy, Debug)]
struct Run {
    page: u32,
    first: usize,
    last: usize,
    x: u16,
    span: u32,
    cost: u128,
}

impl Run {
    fn better_than(&self, other: &Run) -> bool {
        (self.cost, self.span, self.last - self.first, self.page)
            < (other.cost, other.span, other.last - other.first, other.page)
    }
}

/// The placement engine. See the module documentation.
pub(crate) struct Packer<K> {
    width: u16,
    max: (u16, u16),
    policy: Policy,
    gap_choice: GapChoice,
    search_depth: Option<usize>,
    search_pages: usize,
    redivide: bool,
    slabs: Vec<Slab>,
    /// Indices of pages taken by re-division, for reuse.
    free_pages: Vec<u32>,
    slots: Vec<Option<Slot<K>>>,
    free_slots: Vec<u32>,
    pages: Vec<Page>,
    classes: Vec<Class>,
    /// Smallest class index whose height is at least `h`, for `h` in 0..=max height.
    class_of_height: Vec<u16>,
    lookup: FxHashMap<K, u32>,
    access_count: u64,
    /// The access count when the current frame began; surfaces stamped
    /// after it are pinned. `u64::MAX` until the first frame: a cache that
    /// never calls `begin_frame` pins nothing and is a plain LRU cache.
    frame_start: u64,
    /// The frame of the last re-division: one a frame at most.
    redivided_in: u64,
    frame: u64,
    rows: u32,
    counters: Stats,
    evicted: Vec<K>,
    candidates: Vec<u32>,
    window: Vec<usize>,
}

impl<K: Hash + Eq + Clone> Packer<K> {
    pub(crate) fn new(config: &CacheConfig, texel_bytes: usize) -> Result<Self, ConfigError> {
        let plan = config.validate(texel_bytes)?;
        Ok(Self::from_plan(config, &plan))
    }

    fn from_plan(config: &CacheConfig, plan: &PagePlan) -> Self {
        let width = config.page_width;
        let words = (usize::from(width) + 1).div_ceil(64);
        let mut classes: Vec<Class> = plan
            .classes
            .iter()
            .map(|&(height, _)| Class {
                height,
                pages: Vec::new(),
                lru: LazyLru::default(),
                page_lru: LazyLru::default(),
                buckets: vec![Vec::new(); usize::from(width) + 1],
                bits: vec![0; words],
                tree: MaxTree::new(0),
                stats: Stats::default(),
            })
            .collect();
        // Which class each page belongs to, in row order, grouped in slabs.
        let slabs: Vec<(u32, Vec<u16>)> = if config.redivide {
            slab_layout(plan)
        } else {
            plan.classes
                .iter()
                .enumerate()
                .flat_map(|(ci, &(h, n))| {
                    std::iter::repeat_n((u32::from(h), vec![ci as u16]), n as usize)
                })
                .collect()
        };
        let mut pages = Vec::new();
        let mut slab_list = Vec::new();
        let mut y = 0u32;
        for (si, (rows, members)) in slabs.iter().enumerate() {
            let slab_y = y;
            for &ci in members {
                let index = pages.len() as u32;
                let c = &mut classes[usize::from(ci)];
                pages.push(Page {
                    y,
                    height: c.height,
                    class: ci,
                    entries: Vec::new(),
                    max_gap: width,
                    bucket_pos: c.buckets[usize::from(width)].len() as u32,
                    touched: 0,
                    slab: si as u32,
                    class_pos: c.pages.len() as u32,
                    alive: true,
                });
                c.buckets[usize::from(width)].push(index);
                set_bit(&mut c.bits, usize::from(width));
                c.pages.push(index);
                c.page_lru.push(index, 0);
                let area = u64::from(c.height) * u64::from(width);
                c.stats.pages += 1;
                c.stats.cache_texels += area;
                c.stats.free_texels += area;
                y += u32::from(c.height);
            }
            slab_list.push(Slab {
                index: si as u32,
                y: slab_y,
                rows: *rows,
            });
            y = slab_y + rows;
        }
        for c in &mut classes {
            c.tree = MaxTree::new(c.pages.len());
            for i in 0..c.pages.len() {
                c.tree.set(i, width);
            }
        }
        let mut class_of_height = vec![u16::MAX; usize::from(config.max_height) + 1];
        for (h, slot) in class_of_height.iter_mut().enumerate() {
            if let Some(ci) = classes.iter().position(|c| usize::from(c.height) >= h) {
                *slot = ci as u16;
            }
        }
        Packer {
            width,
            max: (config.max_width, config.max_height),
            policy: config.policy,
            gap_choice: config.gap_choice,
            search_depth: config.search_depth,
            search_pages: config.search_pages,
            redivide: config.redivide,
            slabs: slab_list,
            free_pages: Vec::new(),
            slots: Vec::new(),
            free_slots: Vec::new(),
            pages,
            classes,
            class_of_height,
            lookup: FxHashMap::default(),
            access_count: 0,
            frame_start: u64::MAX,
            redivided_in: u64::MAX,
            frame: 0,
            rows: y,
            counters: Stats::default(),
            evicted: Vec::new(),
            candidates: Vec::new(),
            window: Vec::new(),
        }
    }

    // ----- queries -------------------------------------------------------

    pub(crate) fn page_width(&self) -> u16 {
        self.width
    }

    pub(crate) fn rows(&self) -> u32 {
        self.rows
    }

    pub(crate) fn access_count(&self) -> u64 {
        self.access_count
    }

    pub(crate) fn frame(&self) -> u64 {
        self.frame
    }

    pub(crate) fn len(&self) -> usize {
        self.lookup.len()
    }

    pub(crate) fn contains(&self, key: &K) -> bool {
        self.lookup.contains_key(key)
    }

    pub(crate) fn last_evicted(&self) -> &[K] {
        &self.evicted
    }

    pub(crate) fn placement_of(&self, slot: u32) -> Placement {
        let s = self.slot(slot);
        Placement {
            page: s.page,
            x: s.x,
            y: self.pages[s.page as usize].y,
            width: s.width,
            height: s.height,
        }
    }

    /// Where `key` is, without stamping it.
    pub(crate) fn peek(&self, key: &K) -> Option<Placement> {
        self.lookup.get(key).map(|&s| self.placement_of(s))
    }

    pub(crate) fn stats(&self) -> Stats {
        let mut total = self.counters;
        for c in &self.classes {
            let mut occupancy = c.stats;
            occupancy.hits = 0;
            occupancy.misses = 0;
            occupancy.rejects = 0;
            occupancy.evictions = 0;
            occupancy.texels_built = 0;
            total.add(&occupancy);
        }
        total
    }

    pub(crate) fn class_stats(&self) -> impl ExactSizeIterator<Item = ClassStats> + '_ {
        self.classes.iter().map(|c| ClassStats {
            height: c.height,
            stats: c.stats,
        })
    }

    /// Live pages in row order.
    pub(crate) fn pages(&self) -> impl ExactSizeIterator<Item = PageView<'_, K>> + '_ {
        let mut live: Vec<u32> = (0..self.pages.len() as u32)
            .filter(|&i| self.pages[i as usize].alive)
            .collect();
        live.sort_unstable_by_key(|&i| self.pages[i as usize].y);
        live.into_iter().map(move |index| PageView {
            packer: self,
            index,
        })
    }

    pub(crate) fn slabs(&self) -> &[Slab] {
        &self.slabs
    }

    pub(crate) fn slab_of_page(&self, page: u32) -> Slab {
        self.slabs[self.pages[page as usize].slab as usize]
    }

    // ----- frames and access ----------------------------------------------

    pub(crate) fn begin_frame(&mut self) {
        self.frame_start = self.access_count;
        self.frame += 1;
    }

    /// Looks `key` up and, if present, stamps it as just used.
    pub(crate) fn get(&mut self, key: &K) -> Option<u32> {
        let &slot = self.lookup.get(key)?;
        self.access_count += 1;
        let now = self.access_count;
        let (page, pos) = {
            let s = self.slot_mut(slot);
            s.mru = now;
            (s.page, usize::from(s.pos))
        };
        let p = &mut self.pages[page as usize];
        p.entries[pos].mru = now;
        let class = p.class;
        self.note_use(class, slot, page, now);
        self.counters.hits += 1;
        self.classes[usize::from(class)].stats.hits += 1;
        Some(slot)
    }

    pub(crate) fn remove(&mut self, key: &K) -> bool {
        match self.lookup.get(key) {
            Some(&slot) => {
                self.remove_slot(slot);
                self.after_mutation();
                true
            }
            None => false,
        }
    }

    pub(crate) fn clear(&mut self) {
        let slots: Vec<u32> = self.lookup.values().copied().collect();
        for slot in slots {
            self.remove_slot(slot);
        }
        self.after_mutation();
    }

    pub(crate) fn reset_counters(&mut self) {
        self.counters = Stats::default();
        for c in &mut self.classes {
            c.stats.hits = 0;
            c.stats.misses = 0;
            c.stats.rejects = 0;
            c.stats.evictions = 0;
            c.stats.texels_built = 0;
        }
    }

    // ----- insertion ------------------------------------------------------

    /// Places a surface of `width × height` under `key`, evicting if needed.
    /// An existing surface of the same key is removed first. The keys thrown
    /// out are in [`Packer::last_evicted`] until the next insertion.
    pub(crate) fn insert(&mut self, key: K, width: u16, height: u16) -> Result<u32, InsertError> {
        self.evicted.clear();
        if width == 0 || height == 0 {
            return Err(InsertError::ZeroSize { width, height });
        }
        if width > self.max.0 || height > self.max.1 {
            return Err(InsertError::TooLarge {
                width,
                height,
                max: self.max,
            });
        }
        if let Some(&old) = self.lookup.get(&key) {
            self.remove_slot(old);
        }
        let first_class = self.class_of_height[usize::from(height)];
        if first_class == u16::MAX {
            self.counters.rejects += 1;
            return Err(InsertError::NoRoom);
        }
        for class in first_class..self.classes.len() as u16 {
            if let Some((page, pos, x)) = self.find_gap(class, width) {
                let slot = self.place(key, page, pos, x, width, height);
                self.after_mutation();
                return Ok(slot);
            }
            if let Some(run) = self.find_run(class, width) {
                self.evict_run(&run);
                let slot = self.place(key, run.page, run.first, run.x, width, height);
                self.after_mutation();
                return Ok(slot);
            }
        }
        if self.redivide
            && self.redivided_in != self.frame
            && let Some(slab) = self.slab_to_redivide(first_class)
        {
            self.redivided_in = self.frame;
            self.redivide_slab(slab, first_class);
            if let Some((page, pos, x)) = self.find_gap(first_class, width) {
                let slot = self.place(key, page, pos, x, width, height);
                self.after_mutation();
                return Ok(slot);
            }
        }
        self.counters.rejects += 1;
        self.classes[usize::from(first_class)].stats.rejects += 1;
        Err(InsertError::NoRoom)
    }

    // ----- pages re-divided by demand ---------------------------------------

    /// The slab to re-divide for a surface of `class` that found no room:
    /// tall enough and holding no surface at all, the first such. Measured
    /// on the synthetic and real fly-throughs (`BENCHMARKS.md`), taking
    /// slabs that still held surfaces (the least recently used, none used in
    /// the last two frames) cost up to 40 % more misses at 2 MiB, where a
    /// frame's surfaces overflow the cache; empty slabs only, and one
    /// re-division a frame, gain at 8 and 16 MiB and lose little at 2.
    /// O(pages), on a path that would otherwise reject.
    fn slab_to_redivide(&self, class: u16) -> Option<u32> {
        let height = u32::from(self.classes[usize::from(class)].height);
        let mut occupied = vec![false; self.slabs.len()];
        for p in self
            .pages
            .iter()
            .filter(|p| p.alive && !p.entries.is_empty())
        {
            occupied[p.slab as usize] = true;
        }
        (0..self.slabs.len())
            .find(|&i| self.slabs[i].rows >= height && !occupied[i])
            .map(|i| i as u32)
    }

    /// Divides the rows of an empty `slab` anew: a page of `class` first,
    /// then the classes it held, in their order, as long as they fit, then
    /// pages of the smallest class.
    fn redivide_slab(&mut self, slab: u32, class: u16) {
        let old: Vec<u32> = (0..self.pages.len() as u32)
            .filter(|&p| self.pages[p as usize].alive && self.pages[p as usize].slab == slab)
            .collect();
        let mut old_classes = Vec::with_capacity(old.len());
        for &p in &old {
            old_classes.push(self.pages[p as usize].class);
            self.detach_page(p);
        }
        let Slab { y, rows, .. } = self.slabs[slab as usize];
        let mut layout = vec![class];
        let mut used = u32::from(self.classes[usize::from(class)].height);
        for ci in old_classes {
            let h = u32::from(self.classes[usize::from(ci)].height);
            if used + h <= rows {
                layout.push(ci);
                used += h;
            }
        }
        let smallest = u32::from(self.classes[0].height);
        while used + smallest <= rows {
            layout.push(0);
            used += smallest;
        }
        let mut row = y;
        let mut touched = Vec::new();
        for ci in layout {
            self.attach_page(slab, row, ci);
            row += u32::from(self.classes[usize::from(ci)].height);
            if !touched.contains(&ci) {
                touched.push(ci);
            }
        }
        if self.gap_choice == GapChoice::First {
            for ci in touched {
                self.rebuild_tree(ci);
            }
        }
    }

    /// Takes an empty page out of its class (its index becomes free).
    fn detach_page(&mut self, page: u32) {
        let p = &mut self.pages[page as usize];
        debug_assert!(p.entries.is_empty() && p.alive);
        p.alive = false;
        let (class, pos, gap, bucket_pos, height) = (
            p.class,
            p.class_pos as usize,
            p.max_gap,
            p.bucket_pos as usize,
            p.height,
        );
        let c = &mut self.classes[usize::from(class)];
        c.pages.swap_remove(pos);
        if let Some(&moved) = c.pages.get(pos) {
            self.pages[moved as usize].class_pos = pos as u32;
        }
        if gap > 0 {
            let bucket = &mut c.buckets[usize::from(gap)];
            bucket.swap_remove(bucket_pos);
            if let Some(&moved) = bucket.get(bucket_pos) {
                self.pages[moved as usize].bucket_pos = bucket_pos as u32;
            }
            if bucket.is_empty() {
                clear_bit(&mut c.bits, usize::from(gap));
            }
        }
        let area = u64::from(height) * u64::from(self.width);
        c.stats.pages -= 1;
        c.stats.cache_texels -= area;
        c.stats.free_texels -= area;
        if self.gap_choice == GapChoice::First {
            self.rebuild_tree(class);
        }
        self.free_pages.push(page);
    }

    /// Adds an empty page of `class` at arena row `y` of `slab`.
    fn attach_page(&mut self, slab: u32, y: u32, class: u16) {
        // A fresh stamp: entries left in the page orders under a reused
        // index must not pass for this page's.
        self.access_count += 1;
        let c = &mut self.classes[usize::from(class)];
        let width = self.width;
        let page = Page {
            y,
            height: c.height,
            class,
            entries: Vec::new(),
            max_gap: width,
            bucket_pos: c.buckets[usize::from(width)].len() as u32,
            touched: self.access_count,
            slab,
            class_pos: c.pages.len() as u32,
            alive: true,
        };
        let index = match self.free_pages.pop() {
            Some(i) => {
                self.pages[i as usize] = page;
                i
            }
            None => {
                self.pages.push(page);
                (self.pages.len() - 1) as u32
            }
        };
        c.buckets[usize::from(width)].push(index);
        set_bit(&mut c.bits, usize::from(width));
        c.pages.push(index);
        c.page_lru.push(index, self.access_count);
        let area = u64::from(c.height) * u64::from(width);
        c.stats.pages += 1;
        c.stats.cache_texels += area;
        c.stats.free_texels += area;
    }

    fn rebuild_tree(&mut self, class: u16) {
        let c = &mut self.classes[usize::from(class)];
        c.tree = MaxTree::new(c.pages.len());
        for (i, &p) in c.pages.iter().enumerate() {
            c.tree.set(i, self.pages[p as usize].max_gap);
        }
    }

    fn find_gap(&self, class: u16, width: u16) -> Option<(u32, usize, u16)> {
        let c = &self.classes[usize::from(class)];
        let page = match self.gap_choice {
            GapChoice::Smallest => {
                let bucket = lowest_bit_at_least(&c.bits, usize::from(width))?;
                *c.buckets[bucket].last()?
            }
            GapChoice::First => c.pages[c.tree.leftmost_at_least(width)?],
        };
        let p = &self.pages[page as usize];
        let mut best: Option<(usize, u16, u32)> = None;
        for (pos, x, gap) in gaps(&p.entries, self.width) {
            if gap < u32::from(width) {
                continue;
            }
            match self.gap_choice {
                GapChoice::First => return Some((page, pos, x)),
                GapChoice::Smallest => {
                    if best.is_none_or(|(_, _, g)| gap < g) {
                        best = Some((pos, x, gap));
                    }
                }
            }
        }
        best.map(|(pos, x, _)| (page, pos, x))
    }

    fn find_run(&mut self, class: u16, width: u16) -> Option<Run> {
        self.tidy_lru(class);
        let mut candidates = std::mem::take(&mut self.candidates);
        candidates.clear();
        let c = &self.classes[usize::from(class)];
        match self.search_depth {
            None => candidates.extend(c.pages.iter().copied()),
            Some(depth) => {
                let mut seen = 0;
                for &(slot, stamp) in c.lru.iter() {
                    if seen >= depth || stamp > self.frame_start {
                        break; // everything after this was used this frame
                    }
                    let Some(s) = self.slots[slot as usize]
                        .as_ref()
                        .filter(|s| s.mru == stamp)
                    else {
                        continue; // stale
                    };
                    if !candidates.contains(&s.page) {
                        candidates.push(s.page);
                    }
                    seen += 1;
                }
                for &(page, _) in c
                    .page_lru
                    .iter()
                    .filter(|&&(p, st)| page_current(&self.pages, p, st, class))
                    .take(self.search_pages)
                {
                    if !candidates.contains(&page) {
                        candidates.push(page);
                    }
                }
            }
        }
        let mut best: Option<Run> = None;
        let mut window = std::mem::take(&mut self.window);
        for &page in &candidates {
            if let Some(run) = self.scan_page(page, width, &mut window)
                && best.is_none_or(|b| run.better_than(&b))
            {
                best = Some(run);
            }
        }
        self.candidates = candidates;
        self.window = window;
        best
    }

    /// The best run of `page` at least `width` wide, by the policy.
    ///
    /// Two pointers over the entries: for each first member `i` the window
    /// grows to the shortest run reaching `width` (a run's span reaches from
    /// the end of the surface before it to the start of the one after it),
    /// then `i` moves on. The window's aggregate is kept incrementally (a
    /// monotone queue for the newest stamp, running sums for the others), so
    /// a page costs O(entries) whatever the widths. `queue` is scratch.
    fn scan_page(&self, page: u32, width: u16, queue: &mut Vec<usize>) -> Option<Run> {
        let entries = &self.pages[page as usize].entries;
        let n = entries.len();
        let w = u32::from(width);
        let page_width = u32::from(self.width);
        let frame_start = self.frame_start;
        let now = u128::from(self.access_count);
        let pinned = |i: usize| entries[i].mru > frame_start;
        let left_of = |i: usize| if i == 0 { 0 } else { entries[i - 1].end() };
        let right_of = |j: usize| {
            if j + 1 < n {
                u32::from(entries[j + 1].x)
            } else {
                page_width
            }
        };
        let area = |i: usize| {
            let s = self.slot(entries[i].slot);
            u128::from(s.width) * u128::from(s.height)
        };
        let policy = self.policy;
        let weighted = matches!(policy, Policy::AreaWeighted);
        let summed = !matches!(policy, Policy::Newest);
        // Window members are i..j (j exclusive).
        let (mut i, mut j) = (0usize, 0usize);
        let (mut sum_age, mut sum_weighted, mut sum_area) = (0u128, 0u128, 0u128);
        queue.clear();
        let mut head = 0usize;
        let mut best: Option<Run> = None;
        while i < n {
            if pinned(i) {
                i += 1;
                j = i;
                (sum_age, sum_weighted, sum_area) = (0, 0, 0);
                queue.clear();
                head = 0;
                continue;
            }
            let left = left_of(i);
            while (j == i || right_of(j - 1) - left < w) && j < n && !pinned(j) {
                if summed {
                    let age = now - u128::from(entries[j].mru);
                    sum_age += age;
                    if weighted {
                        let a = area(j);
                        sum_weighted += age * a;
                        sum_area += a;
                    }
                } else {
                    // The newest stamp of the window: a queue of falling stamps.
                    while queue.len() > head
                        && entries[queue[queue.len() - 1]].mru <= entries[j].mru
                    {
                        queue.pop();
                    }
                    queue.push(j);
                }
                j += 1;
            }
            if j == i || right_of(j - 1) - left < w {
                if j == n {
                    break; // later starts only narrow the runs
                }
                // j is pinned: no run starting before it reaches far enough.
                i = j + 1;
                j = i;
                (sum_age, sum_weighted, sum_area) = (0, 0, 0);
                queue.clear();
                head = 0;
                continue;
            }
            let cost = match policy {
                Policy::Newest => u128::from(entries[queue[head]].mru),
                Policy::SumOfAges => u128::MAX - sum_age,
                Policy::AreaWeighted => u128::MAX - sum_weighted / sum_area.max(1),
            };
            // Most windows lose on cost alone: build a run only for the rest.
            if best.is_none_or(|b| cost <= b.cost) {
                let run = Run {
                    page,
                    first: i,
                    last: j - 1,
                    x: left as u16,
                    span: right_of(j - 1) - left,
                    cost,
                };
                if best.is_none_or(|b| run.better_than(&b)) {
                    best = Some(run);
                }
            }
            // Drop i from the window.
            if summed {
                let age = now - u128::from(entries[i].mru);
                sum_age -= age;
                if weighted {
                    let a = area(i);
                    sum_weighted -= age * a;
                    sum_area -= a;
                }
            } else if queue.get(head) == Some(&i) {
                head += 1;
            }
            i += 1;
        }
        best
    }

    fn evict_run(&mut self, run: &Run) {
        let class = usize::from(self.pages[run.page as usize].class);
        for pos in run.first..=run.last {
            let slot = self.pages[run.page as usize].entries[pos].slot;
            let key = self.unlink_slot(slot);
            self.evicted.push(key);
        }
        self.pages[run.page as usize]
            .entries
            .drain(run.first..=run.last);
        let n = (run.last - run.first + 1) as u64;
        self.counters.evictions += n;
        self.classes[class].stats.evictions += n;
        // The caller places the new surface in the run and refreshes the gap.
    }

    fn place(&mut self, key: K, page: u32, pos: usize, x: u16, width: u16, height: u16) -> u32 {
        self.access_count += 1;
        let now = self.access_count;
        let slot = Slot {
            key: key.clone(),
            page,
            pos: pos as u16,
            x,
            width,
            height,
            mru: now,
        };
        let index = match self.free_slots.pop() {
            Some(i) => {
                self.slots[i as usize] = Some(slot);
                i
            }
            None => {
                self.slots.push(Some(slot));
                (self.slots.len() - 1) as u32
            }
        };
        self.lookup.insert(key, index);
        let p = &mut self.pages[page as usize];
        p.entries.insert(
            pos,
            Entry {
                x,
                width,
                slot: index,
                mru: now,
            },
        );
        let class = p.class;
        let page_height = p.height;
        self.renumber(page, pos + 1);
        self.note_use(class, index, page, now);
        self.refresh_gap(page);
        let area = u64::from(width) * u64::from(height);
        self.counters.misses += 1;
        self.counters.texels_built += area;
        let st = &mut self.classes[usize::from(class)].stats;
        st.misses += 1;
        st.texels_built += area;
        st.live_surfaces += 1;
        st.used_texels += area;
        st.waste_texels += u64::from(page_height - height) * u64::from(width);
        st.free_texels -= u64::from(page_height) * u64::from(width);
        index
    }

    /// Removes a surface entirely, its page entry included.
    fn remove_slot(&mut self, slot: u32) {
        let (page, pos) = {
            let s = self.slot(slot);
            (s.page, usize::from(s.pos))
        };
        self.unlink_slot(slot);
        self.pages[page as usize].entries.remove(pos);
        self.renumber(page, pos);
        self.refresh_gap(page);
    }

    /// Brings the slots' entry indices up to date from entry `from` on,
    /// after entries were inserted or removed there. (After an eviction the
    /// placement that follows renumbers the rest.)
    fn renumber(&mut self, page: u32, from: usize) {
        let entries = &self.pages[page as usize].entries;
        for (i, e) in entries.iter().enumerate().skip(from) {
            if let Some(s) = self.slots[e.slot as usize].as_mut() {
                s.pos = i as u16;
            }
        }
    }

    /// Frees a surface's slot, lookup entry, LRU links and statistics, and
    /// returns its key; its page entry is left for the caller to remove.
    fn unlink_slot(&mut self, slot: u32) -> K {
        let s = self.slots[slot as usize]
            .take()
            .expect("slot indices in pages and lookup are live");
        self.free_slots.push(slot);
        self.lookup.remove(&s.key);
        let page = s.page as usize;
        let class = self.pages[page].class;
        // Its LRU entries are stale now that the slot is free.
        let page_height = self.pages[page].height;
        let st = &mut self.classes[usize::from(class)].stats;
        st.live_surfaces -= 1;
        st.used_texels -= u64::from(s.width) * u64::from(s.height);
        st.waste_texels -= u64::from(page_height - s.height) * u64::from(s.width);
        st.free_texels += u64::from(page_height) * u64::from(s.width);
        s.key
    }

    // ----- gap index --------------------------------------------------------

    fn refresh_gap(&mut self, page: u32) {
        let p = &self.pages[page as usize];
        let new = widest_gap(&p.entries, self.width);
        let old = p.max_gap;
        if new == old {
            return;
        }
        let class = usize::from(p.class);
        let c = &mut self.classes[class];
        if old > 0 {
            let pos = self.pages[page as usize].bucket_pos as usize;
            let bucket = &mut c.buckets[usize::from(old)];
            bucket.swap_remove(pos);
            if let Some(&moved) = bucket.get(pos) {
                self.pages[moved as usize].bucket_pos = pos as u32;
            }
            if bucket.is_empty() {
                clear_bit(&mut c.bits, usize::from(old));
            }
        }
        if new > 0 {
            let bucket = &mut c.buckets[usize::from(new)];
            self.pages[page as usize].bucket_pos = bucket.len() as u32;
            bucket.push(page);
            set_bit(&mut c.bits, usize::from(new));
        }
        if self.gap_choice == GapChoice::First {
            c.tree
                .set(self.pages[page as usize].class_pos as usize, new);
        }
        self.pages[page as usize].max_gap = new;
    }

    // ----- lists ------------------------------------------------------------

    fn slot(&self, slot: u32) -> &Slot<K> {
        self.slots[slot as usize]
            .as_ref()
            .expect("slot indices in pages, lists and lookup are live")
    }

    fn slot_mut(&mut self, slot: u32) -> &mut Slot<K> {
        self.slots[slot as usize]
            .as_mut()
            .expect("slot indices in pages, lists and lookup are live")
    }

    /// Records a use of `slot` in `page` at stamp `now` (the page's touch
    /// time is set by the caller's stamp here too).
    fn note_use(&mut self, class: u16, slot: u32, page: u32, now: u64) {
        self.pages[page as usize].touched = now;
        let c = &mut self.classes[usize::from(class)];
        // The surface order is kept only where the search reads it.
        if matches!(self.search_depth, Some(d) if d > 0) {
            c.lru.push(slot, now);
        }
        c.page_lru.push(page, now);
        // A run of hits with no miss must not grow the queues without bound.
        if c.lru.len() > 3 * c.stats.live_surfaces as usize + 64
            || c.page_lru.len() > 3 * c.pages.len() + 64
        {
            self.tidy_lru(class);
        }
    }

    /// Drops stale LRU entries of `class` (see [`LazyLru`]).
    fn tidy_lru(&mut self, class: u16) {
        let c = &mut self.classes[usize::from(class)];
        let slots = &self.slots;
        let pages = &self.pages;
        c.lru.tidy(c.stats.live_surfaces as usize, |i, st| {
            slots[i as usize].as_ref().is_some_and(|s| s.mru == st)
        });
        c.page_lru
            .tidy(c.pages.len(), |p, st| page_current(pages, p, st, class));
    }

    fn after_mutation(&self) {
        #[cfg(feature = "checks")]
        if let Err(e) = self.check_invariants() {
            panic!("surface cache invariant broken: {e}");
        }
    }

    // ----- the invariant checker ----------------------------------------------

    /// Recounts everything from the pages and compares it with the indexes,
    /// lists and statistics. Cost: O(surfaces + pages × page width).
    pub(crate) fn check_invariants(&self) -> Result<(), String> {
        let w = u32::from(self.width);
        let mut live = 0usize;
        let mut class_recount = vec![Stats::default(); self.classes.len()];
        // Live pages tile their slabs without overlap; slabs tile the arena.
        let mut slab_y = 0u32;
        for (si, slab) in self.slabs.iter().enumerate() {
            if slab.y != slab_y || slab.index != si as u32 {
                return Err(format!("slab {si} starts at row {} not {slab_y}", slab.y));
            }
            slab_y += slab.rows;
        }
        if slab_y != self.rows {
            return Err(format!("slabs cover {slab_y} rows of {}", self.rows));
        }
        let mut spans: Vec<(u32, u32, u32, usize)> = self
            .pages
            .iter()
            .enumerate()
            .filter(|(_, p)| p.alive)
            .map(|(i, p)| (p.slab, p.y, u32::from(p.height), i))
            .collect();
        spans.sort_unstable();
        let mut last: Option<(u32, u32)> = None;
        for &(slab, y, h, i) in &spans {
            let sl = self
                .slabs
                .get(slab as usize)
                .ok_or(format!("page {i} in no slab"))?;
            if y < sl.y || y + h > sl.y + sl.rows {
                return Err(format!("page {i} (rows {y}+{h}) leaves slab {slab}"));
            }
            if let Some((ls, end)) = last
                && ls == slab
                && y < end
            {
                return Err(format!("page {i} overlaps another page of slab {slab}"));
            }
            last = Some((slab, y + h));
        }
        for pi in self.free_pages.iter().map(|&i| i as usize) {
            if self.pages.get(pi).is_none_or(|p| p.alive) {
                return Err(format!("free page {pi} is alive"));
            }
        }
        for (pi, p) in self.pages.iter().enumerate() {
            if !p.alive {
                if !p.entries.is_empty() {
                    return Err(format!("taken page {pi} still holds surfaces"));
                }
                continue;
            }
            let c = &self.classes[usize::from(p.class)];
            if c.pages.get(p.class_pos as usize) != Some(&(pi as u32)) {
                return Err(format!("page {pi} is missing from its class's list"));
            }
            if p.height != c.height {
                return Err(format!(
                    "page {pi} is {} tall in a class of {}",
                    p.height, c.height
                ));
            }
            let mut end = 0u32;
            for (ei, e) in p.entries.iter().enumerate() {
                if e.width == 0 || u32::from(e.x) < end || e.end() > w {
                    return Err(format!(
                        "page {pi} entry {ei} at x {} width {} overlaps or leaves the page",
                        e.x, e.width
                    ));
                }
                end = e.end();
                let s = self.slots.get(e.slot as usize).and_then(Option::as_ref);
                let Some(s) = s else {
                    return Err(format!("page {pi} entry {ei} names a free slot"));
                };
                if s.page != pi as u32
                    || usize::from(s.pos) != ei
                    || s.x != e.x
                    || s.width != e.width
                    || s.mru != e.mru
                {
                    return Err(format!("page {pi} entry {ei} disagrees with its slot"));
                }
                if s.height > p.height || s.height == 0 {
                    return Err(format!(
                        "page {pi} of height {} holds a surface {} tall",
                        p.height, s.height
                    ));
                }
                if self.lookup.get(&s.key) != Some(&e.slot) {
                    return Err(format!("page {pi} entry {ei}: lookup does not find it"));
                }
                if s.mru > self.access_count {
                    return Err(format!("page {pi} entry {ei} stamped in the future"));
                }
                let st = &mut class_recount[usize::from(p.class)];
                st.live_surfaces += 1;
                st.used_texels += u64::from(s.width) * u64::from(s.height);
                st.waste_texels += u64::from(p.height - s.height) * u64::from(s.width);
                live += 1;
            }
            let max_gap = gaps(&p.entries, self.width)
                .map(|(_, _, g)| g)
                .max()
                .unwrap_or(0);
            if u32::from(p.max_gap) != max_gap {
                return Err(format!(
                    "page {pi} records widest gap {} but has {max_gap}",
                    p.max_gap
                ));
            }
            let c = &self.classes[usize::from(p.class)];
            if p.max_gap > 0 {
                let bucket = &c.buckets[usize::from(p.max_gap)];
                if bucket.get(p.bucket_pos as usize) != Some(&(pi as u32)) {
                    return Err(format!("page {pi} is missing from its gap bucket"));
                }
            }
            if self.gap_choice == GapChoice::First && c.tree.get(p.class_pos as usize) != p.max_gap
            {
                return Err(format!("page {pi}: gap tree disagrees"));
            }
        }
        if live != self.lookup.len() {
            return Err(format!(
                "pages hold {live} surfaces, lookup {}",
                self.lookup.len()
            ));
        }
        let live_slots = self.slots.iter().filter(|s| s.is_some()).count();
        if live_slots != live {
            return Err(format!("{live_slots} live slots for {live} surfaces"));
        }
        for (ci, c) in self.classes.iter().enumerate() {
            for (g, bucket) in c.buckets.iter().enumerate() {
                let bit = c.bits[g / 64] >> (g % 64) & 1 == 1;
                if bit == bucket.is_empty() {
                    return Err(format!("class {ci} bucket {g}: bit disagrees"));
                }
                for &page in bucket {
                    if usize::from(self.pages[page as usize].max_gap) != g {
                        return Err(format!("class {ci} bucket {g} holds page {page}"));
                    }
                }
            }
            // LRU order: one current entry per live surface, stamps rising
            // (when the search keeps it).
            let surface_order = matches!(self.search_depth, Some(d) if d > 0);
            let mut count = if surface_order {
                0
            } else {
                class_recount[ci].live_surfaces
            };
            let mut last_stamp = 0;
            for &(slot, stamp) in c.lru.iter() {
                let Some(s) = self.slots.get(slot as usize).and_then(Option::as_ref) else {
                    continue;
                };
                if s.mru != stamp {
                    continue;
                }
                if usize::from(self.pages[s.page as usize].class) != ci {
                    return Err(format!(
                        "class {ci}: LRU holds slot {slot} of another class"
                    ));
                }
                if stamp < last_stamp {
                    return Err(format!("class {ci}: LRU out of order at slot {slot}"));
                }
                last_stamp = stamp;
                count += 1;
            }
            let r = &class_recount[ci];
            let st = &c.stats;
            let free = st.cache_texels - r.used_texels - r.waste_texels;
            if count != r.live_surfaces
                || st.live_surfaces != r.live_surfaces
                || st.used_texels != r.used_texels
                || st.waste_texels != r.waste_texels
                || st.free_texels != free
            {
                return Err(format!(
                    "class {ci}: statistics {st:?} differ from the recount {r:?} (LRU holds {count})"
                ));
            }
            let pages_seen = c
                .page_lru
                .iter()
                .filter(|&&(p, st)| page_current(&self.pages, p, st, ci as u16))
                .count();
            if pages_seen != c.pages.len() {
                return Err(format!(
                    "class {ci}: page order holds {pages_seen} of {} pages",
                    c.pages.len()
                ));
            }
            let area = c.pages.len() as u64 * u64::from(c.height) * u64::from(self.width);
            if st.pages != c.pages.len() as u64 || st.cache_texels != area {
                return Err(format!("class {ci}: page count or area is stale"));
            }
        }
        Ok(())
    }
}

/// The methods [`SurfaceCache`](crate::SurfaceCache) and
/// [`Atlas`](crate::Atlas) pass straight to the engine in their `packer`
/// field: written once here so that the two front ends cannot drift apart.
macro_rules! delegate_to_packer {
    () => {
        /// Starts a frame: what is used from now on is pinned (never
        /// evicted) until the next call, since the frame still reads it.
        /// Before the first call nothing is pinned.
        pub fn begin_frame(&mut self) {
            self.packer.begin_frame();
        }

        /// Frames begun so far.
        pub fn frame(&self) -> u64 {
            self.packer.frame()
        }

        /// The access count: bumped on every hit and every placement.
        pub fn access_count(&self) -> u64 {
            self.packer.access_count()
        }

        /// Removes `key`; returns whether it was there.
        pub fn remove(&mut self, key: &K) -> bool {
            self.packer.remove(key)
        }

        /// Removes everything (counters are kept).
        pub fn clear(&mut self) {
            self.packer.clear();
        }

        /// Sets hits, misses, rejects, evictions and texels built back to zero.
        pub fn reset_counters(&mut self) {
            self.packer.reset_counters();
        }

        /// Number of surfaces held.
        pub fn len(&self) -> usize {
            self.packer.len()
        }

        /// Whether nothing is held.
        pub fn is_empty(&self) -> bool {
            self.packer.len() == 0
        }

        /// Whether `key` is held (no stamp).
        pub fn contains(&self, key: &K) -> bool {
            self.packer.contains(key)
        }

        /// Counters and occupancy, in O(height classes).
        pub fn stats(&self) -> $crate::Stats {
            self.packer.stats()
        }

        /// Statistics per height class, small to large.
        pub fn class_stats(&self) -> impl ExactSizeIterator<Item = $crate::ClassStats> + '_ {
            self.packer.class_stats()
        }

        /// Every page, top to bottom, with its surfaces: for debuggers and tests.
        pub fn pages(&self) -> impl ExactSizeIterator<Item = $crate::PageView<'_, K>> + '_ {
            self.packer.pages()
        }

        /// The slabs that the pages tile (one per page unless pages are
        /// re-divided by demand, see [`CacheConfig::redivide`](crate::CacheConfig::redivide)).
        pub fn slabs(&self) -> &[$crate::Slab] {
            self.packer.slabs()
        }

        /// The slab that page `page` lies in.
        pub fn slab_of_page(&self, page: u32) -> $crate::Slab {
            self.packer.slab_of_page(page)
        }

        /// Keys evicted by the last placement.
        pub fn last_evicted(&self) -> &[K] {
            self.packer.last_evicted()
        }

        /// Recounts everything and compares it with the indexes, lists and
        /// statistics; `Err` names the first disagreement. O(surfaces + pages).
        pub fn check_invariants(&self) -> Result<(), String> {
            self.packer.check_invariants()
        }
    };
}
pub(crate) use delegate_to_packer;

/// Read-only view of one page, for debuggers and tests.
pub struct PageView<'a, K> {
    packer: &'a Packer<K>,
    index: u32,
}

/// One surface of a [`PageView`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EntryView<'a, K> {
    /// The surface's key.
    pub key: &'a K,
    /// Left column in the page.
    pub x: u16,
    /// Width in texels.
    pub width: u16,
    /// Height in texels.
    pub height: u16,
    /// MRU stamp: the access count of its last use.
    pub mru: u64,
    /// Used in the current frame, so it cannot be evicted.
    pub pinned: bool,
}

impl<'a, K: Hash + Eq + Clone> PageView<'a, K> {
    fn page(&self) -> &'a Page {
        &self.packer.pages[self.index as usize]
    }

    /// Index of the page.
    pub fn index(&self) -> u32 {
        self.index
    }

    /// First arena row.
    pub fn y(&self) -> u32 {
        self.page().y
    }

    /// Height of the page (of its class).
    pub fn height(&self) -> u16 {
        self.page().height
    }

    /// Width of the page.
    pub fn width(&self) -> u16 {
        self.packer.width
    }

    /// The slab it lies in.
    pub fn slab(&self) -> u32 {
        self.page().slab
    }

    /// Index of its height class.
    pub fn class(&self) -> usize {
        usize::from(self.page().class)
    }

    /// Its widest gap.
    pub fn widest_gap(&self) -> u16 {
        self.page().max_gap
    }

    /// Its surfaces, sorted by `x`.
    pub fn entries(&self) -> impl ExactSizeIterator<Item = EntryView<'a, K>> + 'a {
        let packer = self.packer;
        self.page().entries.iter().map(move |e| {
            let s = packer.slot(e.slot);
            EntryView {
                key: &s.key,
                x: e.x,
                width: e.width,
                height: s.height,
                mru: s.mru,
                pinned: s.mru > packer.frame_start,
            }
        })
    }
}

/// Whether a page-order entry `(page, stamp)` is current for `class`: the
/// page is alive, in that class, and last touched at that stamp.
fn page_current(pages: &[Page], page: u32, stamp: u64, class: u16) -> bool {
    let p = &pages[page as usize];
    p.alive && p.class == class && p.touched == stamp
}

/// Lays the planned pages out in slabs as tall as the tallest class, for
/// pages re-divided by demand: first-fit decreasing (tallest pages first,
/// each into the first slab with room), as many slabs as the budget holds;
/// a slab's rows left over go to pages of the smallest class, a slab no
/// page reached stays empty, and pages that fit no slab are dropped.
/// Returns each slab's rows and classes.
fn slab_layout(plan: &PagePlan) -> Vec<(u32, Vec<u16>)> {
    let Some(&(slab_rows, _)) = plan.classes.last() else {
        return Vec::new();
    };
    let slab_rows = u32::from(slab_rows);
    let count = (plan.budget_rows / slab_rows.max(1)) as usize;
    let mut slabs: Vec<(u32, Vec<u16>)> = vec![(0, Vec::new()); count];
    for (ci, &(h, n)) in plan.classes.iter().enumerate().rev() {
        for _ in 0..n {
            if let Some(slab) = slabs
                .iter_mut()
                .find(|(used, _)| used + u32::from(h) <= slab_rows)
            {
                slab.0 += u32::from(h);
                slab.1.push(ci as u16);
            }
        }
    }
    let smallest = u32::from(plan.classes[0].0);
    // A slab no planned page reached stays empty, for re-division to use.
    for (used, members) in slabs.iter_mut().filter(|(_, m)| !m.is_empty()) {
        while *used + smallest <= slab_rows {
            *used += smallest;
            members.push(0);
        }
    }
    for slab in &mut slabs {
        slab.0 = slab_rows;
    }
    slabs
}

/// The widest gap of a page (0 when full). A tight loop: it runs on every
/// placement and removal.
fn widest_gap(entries: &[Entry], page_width: u16) -> u16 {
    let (mut end, mut widest) = (0u16, 0u16);
    for e in entries {
        widest = widest.max(e.x - end);
        end = e.x + e.width;
    }
    // A page 32768 wide ends at 32768, which fits a u16 only as the bound.
    widest.max((u32::from(page_width) - u32::from(end)) as u16)
}

/// The gaps of a page: `(insert position, x, width)`, left to right.
fn gaps(entries: &[Entry], page_width: u16) -> impl Iterator<Item = (usize, u16, u32)> + '_ {
    let page_width = u32::from(page_width);
    (0..=entries.len()).filter_map(move |i| {
        let start = if i == 0 { 0 } else { entries[i - 1].end() };
        let end = entries.get(i).map_or(page_width, |e| u32::from(e.x));
        (end > start).then_some((i, start as u16, end - start))
    })
}

fn set_bit(bits: &mut [u64], i: usize) {
    bits[i / 64] |= 1 << (i % 64);
}

fn clear_bit(bits: &mut [u64], i: usize) {
    bits[i / 64] &= !(1 << (i % 64));
}

fn lowest_bit_at_least(bits: &[u64], from: usize) -> Option<usize> {
    let mut word = from / 64;
    let mut mask = !0u64 << (from % 64);
    while word < bits.len() {
        let w = bits[word] & mask;
        if w != 0 {
            return Some(word * 64 + w.trailing_zeros() as usize);
        }
        word += 1;
        mask = !0;
    }
    None
}

/// A max segment tree over the widest gaps of a class's pages: finds the
/// leftmost page whose widest gap is at least `w` in O(log pages).
struct MaxTree {
    size: usize,
    nodes: Vec<u16>,
}

impl MaxTree {
    fn new(n: usize) -> Self {
        let size = n.max(1).next_power_of_two();
        MaxTree {
            size,
            nodes: vec![0; 2 * size],
        }
    }

    fn get(&self, i: usize) -> u16 {
        self.nodes[self.size + i]
    }

    fn set(&mut self, i: usize, v: u16) {
        let mut n = self.size + i;
        self.nodes[n] = v;
        while n > 1 {
            n /= 2;
            self.nodes[n] = self.nodes[2 * n].max(self.nodes[2 * n + 1]);
        }
    }

    fn leftmost_at_least(&self, w: u16) -> Option<usize> {
        if self.nodes[1] < w {
            return None;
        }
        let mut n = 1;
        while n < self.size {
            n = if self.nodes[2 * n] >= w {
                2 * n
            } else {
                2 * n + 1
            };
        }
        Some(n - self.size)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Layout;
    use proptest::prelude::*;

    /// The run search as the article states it, by brute force: every
    /// shortest run of unpinned neighbours (per first member) at least
    /// `width` wide, its cost computed from scratch.
    fn scan_page_reference<K: Hash + Eq + Clone>(
        p: &Packer<K>,
        page: u32,
        width: u16,
    ) -> Option<Run> {
        let entries = &p.pages[page as usize].entries;
        let n = entries.len();
        let now = u128::from(p.access_count);
        let mut best: Option<Run> = None;
        for i in 0..n {
            let left = if i == 0 { 0 } else { entries[i - 1].end() };
            for j in i..n {
                if entries[j].mru > p.frame_start {
                    break;
                }
                let right = entries
                    .get(j + 1)
                    .map_or(u32::from(p.width), |e| u32::from(e.x));
                if right - left < u32::from(width) {
                    continue;
                }
                let members = &entries[i..=j];
                let cost = match p.policy {
                    Policy::Newest => members.iter().map(|e| u128::from(e.mru)).max().unwrap(),
                    Policy::SumOfAges => {
                        u128::MAX
                            - members
                                .iter()
                                .map(|e| now - u128::from(e.mru))
                                .sum::<u128>()
                    }
                    Policy::AreaWeighted => {
                        let (mut w, mut a) = (0u128, 0u128);
                        for e in members {
                            let s = p.slot(e.slot);
                            let area = u128::from(s.width) * u128::from(s.height);
                            w += (now - u128::from(e.mru)) * area;
                            a += area;
                        }
                        u128::MAX - w / a.max(1)
                    }
                };
                let run = Run {
                    page,
                    first: i,
                    last: j,
                    x: left as u16,
                    span: right - left,
                    cost,
                };
                if best.is_none_or(|b| run.better_than(&b)) {
                    best = Some(run);
                }
                break; // the shortest run from i
            }
        }
        best
    }

    proptest! {
        #[test]
        fn incremental_scan_equals_brute_force(
            ops in prop::collection::vec((0u32..60, 1u16..=64, 0u8..8), 1..300),
            policy in prop_oneof![Just(Policy::Newest), Just(Policy::SumOfAges), Just(Policy::AreaWeighted)],
        ) {
            let config = CacheConfig {
                layout: Layout::Explicit(vec![(16, 3)]),
                max_height: 16,
                policy,
                ..CacheConfig::default()
            };
            let mut p: Packer<u32> = Packer::new(&config, 2).unwrap();
            let mut queue = Vec::new();
            for (key, width, action) in ops {
                match action {
                    0 => p.begin_frame(),
                    1 => { p.get(&key); }
                    2 => { p.remove(&key); }
                    _ => { let _ = p.insert(key, width, 1 + (key % 16) as u16); }
                }
                for page in 0..3 {
                    for w in [1u16, 7, 33, 100, 256] {
                        let fast = p.scan_page(page, w, &mut queue).map(|r| (r.first, r.last, r.x, r.span, r.cost));
                        let slow = scan_page_reference(&p, page, w).map(|r| (r.first, r.last, r.x, r.span, r.cost));
                        prop_assert_eq!(fast, slow, "page {} width {}", page, w);
                    }
                }
            }
        }
    }

    #[test]
    fn gaps_of_a_page() {
        let e = |x, width| Entry {
            x,
            width,
            slot: 0,
            mru: 0,
        };
        let entries = [e(4, 10), e(14, 2), e(20, 236)];
        let g: Vec<_> = gaps(&entries, 256).collect();
        assert_eq!(g, vec![(0, 0, 4), (2, 16, 4)]);
        assert_eq!(gaps(&[], 256).collect::<Vec<_>>(), vec![(0, 0, 256)]);
        let full = [e(0, 256)];
        assert_eq!(gaps(&full, 256).count(), 0);
    }

    #[test]
    fn bit_search() {
        let mut bits = vec![0u64; 5];
        set_bit(&mut bits, 3);
        set_bit(&mut bits, 200);
        assert_eq!(lowest_bit_at_least(&bits, 0), Some(3));
        assert_eq!(lowest_bit_at_least(&bits, 4), Some(200));
        assert_eq!(lowest_bit_at_least(&bits, 201), None);
        clear_bit(&mut bits, 3);
        assert_eq!(lowest_bit_at_least(&bits, 0), Some(200));
    }

    #[test]
    fn max_tree_finds_leftmost() {
        let mut t = MaxTree::new(5);
        for (i, v) in [3, 9, 2, 9, 1].into_iter().enumerate() {
            t.set(i, v);
        }
        assert_eq!(t.leftmost_at_least(1), Some(0));
        assert_eq!(t.leftmost_at_least(4), Some(1));
        assert_eq!(t.leftmost_at_least(10), None);
        t.set(1, 0);
        assert_eq!(t.leftmost_at_least(4), Some(3));
    }
}
