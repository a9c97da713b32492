//! The placement engine shared by [`SurfaceCache`](crate::SurfaceCache) and
//! [`Atlas`](crate::Atlas): slabs, pages, height classes, gaps, the LRU
//! order, eviction, lookup and statistics. It knows rectangles, never texels.
//!
//! # Data
//!
//! ```text
//! slab (256 rows)            page (height H, width W): entries sorted by x
//! ┌───────────────────────┐  ┌──────┬────┬─────────┬──────────┬─────┬─────┐
//! │ page, class 16        │  │  A   │ B  │  gap    │    C     │  D  │ gap │
//! ├───────────────────────┤  │      ├────┘ (free)  │          ├─────┘     │
//! │ page, class 64        │  │      │waste         │          │waste      │
//! │                       │  └──────┴──────────────┴──────────┴───────────┘
//! ├───────────────────────┤
//! │ free rows             │  a slab's free rows become a page of a class
//! ├───────────────────────┤  the first time that class needs room; a page
//! │ page, class 8         │  that empties gives its rows back
//! └───────────────────────┘
//! ```
//!
//! - `slots`: one record per live surface (key, page, x, size, its place
//!   among its page's entries), recycled through a free list; `lookup` maps
//!   a key to its slot.
//! - `pages`: per page its entries `(x, width, height, slot, MRU stamp)`
//!   sorted by `x` (the eviction scan reads one array per page), its
//!   widest gap, the newest stamp of its surfaces and two places in the LRU
//!   order of pages ([`order`]).
//! - `classes`: per height class its pages in LRU order, its gap index
//!   ([`gaps`]) and incrementally kept statistics.
//! - `slabs`: per slab its pages sorted by row, and an index of slabs by
//!   their largest run of free rows ([`slabs`]).
//!
//! # Insertion and costs
//!
//! The order of the steps of a miss, and what a hit and a miss cost, are in
//! the [crate documentation](crate#how-a-request-is-served), where
//! `cargo doc` shows them; each step is one module here: gaps ([`gaps`]),
//! free rows ([`slabs`]), page moves and compaction ([`compact`]),
//! eviction ([`evict`]), the LRU orders ([`order`]), and the checker of
//! every index against a recount ([`check`]).

mod check;
mod compact;
mod evict;
mod gaps;
mod ids;
mod memo;
mod order;
mod slabs;
mod views;

use std::hash::Hash;

use rustc_hash::FxHashMap;

use crate::config::{CacheConfig, ConfigError, GapChoice, Policy};
use crate::error::InsertError;
use crate::layout::PagePlan;
use crate::stats::{ClassStats, Stats};

use evict::Victim;
use gaps::GapIndex;
pub(crate) use ids::{ClassId, PageId, SlabId, SlotId};
use memo::Refusal;
use order::{Links, Order, PageList};
use slabs::{FreeRows, SlabState};
pub(crate) use views::delegate_to_packer;
pub use views::{EntryView, PageView};

/// Where a surface sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Placement {
    /// Index of its page.
    pub page: u32,
    /// Left column inside the page (and the arena).
    pub x: u16,
    /// First arena row of its page (the surface's top row).
    pub y: u32,
    /// Width in texels, as stored (the surface's height when `rotated`).
    pub width: u16,
    /// Height in texels, as stored (the surface's width when `rotated`).
    pub height: u16,
    /// Stored with `u` and `v` swapped: texel `(u, v)` of the surface is at
    /// stored column `v`, row `u`.
    pub rotated: bool,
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

/// Rows of a slab made one page of their height: from now on, arena rows
/// `y .. y + height` form a page (the log's `divide` event).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Division {
    /// The slab.
    pub slab: u32,
    /// First arena row of the new page.
    pub y: u32,
    /// Its height.
    pub height: u16,
}

/// Something an insertion did besides placing its surface, in the order it
/// happened: a renderer forgets what was evicted and re-reads what moved.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Change<K> {
    /// The surface of this key was thrown out.
    Evicted(K),
    /// A live surface was moved by compaction, keeping its texels (a
    /// [`SurfaceCache`](crate::SurfaceCache) copies them; an
    /// [`Atlas`](crate::Atlas) user copies the rectangle, in this order).
    Moved {
        /// Its key.
        key: K,
        /// Where it was.
        from: Placement,
        /// Where it is now.
        to: Placement,
    },
    /// Rows of a slab became a new page.
    Divided(Division),
}

pub(crate) struct Slot<K> {
    key: K,
    page: PageId,
    /// First arena row of its page, kept here so that a hit builds its
    /// placement from the slot alone.
    y: u32,
    x: u16,
    width: u16,
    height: u16,
    rotated: bool,
    /// Its index in its page's entries, where its stamp is: kept when
    /// entries are inserted or removed before it.
    pos: u16,
}

impl<K> Slot<K> {
    /// Its texels as stored (what a move copies).
    fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }

    /// Where it is.
    fn placement(&self) -> Placement {
        Placement {
            page: self.page.0,
            x: self.x,
            y: self.y,
            width: self.width,
            height: self.height,
            rotated: self.rotated,
        }
    }
}

/// A surface in its page: where, how large (as stored), its slot, and its
/// stamp, so that the searches read a page's surfaces from one array.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    x: u16,
    width: u16,
    height: u16,
    slot: SlotId,
    /// The access count of its last use.
    mru: u64,
}

impl Entry {
    fn end(&self) -> u32 {
        u32::from(self.x) + u32::from(self.width)
    }

    /// Its texels as stored (what a move copies).
    fn area(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

pub(crate) struct Page {
    y: u32,
    height: u16,
    class: ClassId,
    slab: SlabId,
    entries: Vec<Entry>,
    /// Texels of its surfaces as stored (what moving the page copies).
    texels: u64,
    max_gap: u16,
    bucket_pos: u32,
    /// The newest stamp of its surfaces (an upper bound once the newest is
    /// gone): whether it is pinned, and its age when rows are taken back.
    last: u64,
    /// At most the oldest stamp of its surfaces: set exactly when the
    /// eviction search reads the page, lowered by a placement, never touched
    /// by a hit (a hit only raises a stamp, so the bound stays true). A page
    /// whose bound is as young as the best run found elsewhere, or younger
    /// than the frame's start, holds no run that can win, and is skipped
    /// unread.
    oldest: u64,
    /// The frame of its last move in the page orders.
    frame: u64,
    /// When it last moved to the back of the orders ([`Packer::move_stamp`]):
    /// at most the stamp of any surface used since, and never more than
    /// that of a page behind it, so a walk of an order can stop at the
    /// first page this young.
    moved_at: u64,
    /// False once its rows went back to its slab (its index is reused).
    alive: bool,
}

struct Class {
    height: u16,
    /// Its pages, least recently touched first.
    pages: PageList,
    gaps: GapIndex,
    stats: Stats,
    /// Counts the changes that can change the run search's answer in this
    /// class ([`Packer::find_run`]): a page of the class touched (its order),
    /// its entries changed (a placement, removal, eviction or compaction:
    /// every one ends in [`Packer::refresh_gap`]), a page carved or
    /// released (a page moved to other rows keeps its entries, and the
    /// search reads no rows). A new frame changes it too, through
    /// `run_refused`'s frame.
    version: u64,
    /// The run search's refusals in this class, in the state `(frame,
    /// version)`, by width ([`memo`]).
    run_refused: Refusal<u16>,
}

/// The buffers of the searches (kept apart from the cache's state: what
/// they hold means nothing between two searches).
#[derive(Default)]
struct Scratch {
    /// The class's candidate pages of the run search, each with the bound
    /// of its oldest stamp.
    candidates: Vec<(u64, PageId)>,
    /// The run scan's queue of falling stamps.
    queue: Vec<usize>,
    /// The items of one scan.
    items: Vec<evict::Item>,
    /// The candidate slabs of the rows search.
    slab_candidates: Vec<SlabId>,
    /// The page-move search: texels of each page of a slab.
    page_texels: Vec<u64>,
    /// Pages to move or to take back.
    pages: Vec<PageId>,
    /// The page-move search: free runs of the other slabs, and the heights
    /// of the pages to place in them.
    room: Vec<u32>,
    heights: Vec<u32>,
}

/// The placement engine. See the module documentation.
pub(crate) struct Packer<K> {
    width: u16,
    max: (u16, u16),
    policy: Policy,
    gap_choice: GapChoice,
    search_depth: Option<usize>,
    search_pages: usize,
    /// Pages divided by demand (else the layout's pages, fixed).
    lazy: bool,
    rotate: bool,
    /// Texels compaction may move in one frame.
    move_budget: u64,
    moved_this_frame: u64,
    slots: Vec<Option<Slot<K>>>,
    free_slots: Vec<SlotId>,
    pages: Vec<Page>,
    /// Each page's places in its class's order and in the order of all
    /// pages ([`order`]).
    links: Vec<Links>,
    free_pages: Vec<PageId>,
    classes: Vec<Class>,
    /// Smallest class whose height is at least `h`, for `h` in 0..=max height.
    class_of_height: Vec<ClassId>,
    slabs: Vec<SlabState>,
    /// The slabs as the public sees them (fixed when the cache is built).
    slab_list: Vec<Slab>,
    free_rows: FreeRows,
    /// Every page, least recently touched first.
    all_pages: PageList,
    lookup: FxHashMap<K, SlotId>,
    access_count: u64,
    /// The access count when the current frame began; surfaces stamped
    /// after it are pinned. `u64::MAX` until the first frame: a cache that
    /// never calls `begin_frame` pins nothing and is a plain LRU cache.
    frame_start: u64,
    frame: u64,
    /// `frame_start` of the frame before (0 before the second frame).
    prev_frame_start: u64,
    rows: u32,
    counters: Stats,
    /// Texels of slab rows in no page.
    free_row_texels: u64,
    /// Pages touched by hits whose relinks in the page orders wait, in the
    /// order of the touches ([`Packer::settle_touches`]).
    touched: Vec<PageId>,
    evicted: Vec<K>,
    changes: Vec<Change<K>>,
    /// Buffers the searches reuse, so that a miss allocates nothing once
    /// they have grown; nothing in them outlives a search.
    scratch: Scratch,
    /// Searches for rows so far: a slab whose `seen` equals it is already a
    /// candidate of the current one.
    searches: u64,
    /// Counts the changes that can make room: a new frame, a page touched
    /// (the orders the searches walk), a surface removed, an insertion.
    epoch: u64,
    /// Per class, the insertions refused in the state `(epoch, 0)`, by
    /// width ([`memo`]).
    refused: Vec<Refusal<u16>>,
    /// Counts the changes that can change the page-move search's answer
    /// ([`Packer::relocate_for`]): a new frame (the pinned pages and the
    /// move budget), a division, release or move (the slabs' pages and free
    /// rows), a page's first touch in the frame (it becomes pinned) if its
    /// slab has free rows (the search reads no other slab's pages; a slab
    /// gains free rows by a release, which counts), a surface removed (its
    /// page's texels). An eviction is always followed
    /// by a placement in the same page (its first touch, unless it was
    /// pinned already) or by the page's release; compaction only spends
    /// budget, which can only turn a window down.
    moves_epoch: u64,
    /// Per class, the page-move search's refusal for its height, in the
    /// state `(moves_epoch, 0)` ([`memo`]).
    moves_refused: Vec<Refusal<()>>,
    /// Counts the changes that can change the answer of the rows search
    /// ([`Packer::find_rows`]): a page touched (the order of all pages, and
    /// its newest stamp becoming young: a hit or placement that only makes
    /// a page younger that is young already changes nothing the search
    /// reads), carved, released or moved (the slabs' pages). A new frame
    /// changes it too, through `rows_refused`'s frame.
    rows_version: u64,
    /// The rows search's refusals without a bound, in the state `(frame,
    /// rows_version)`, by rows ([`memo`]).
    rows_refused: Refusal<u32>,
}

impl<K: Hash + Eq + Clone> Packer<K> {
    pub(crate) fn new(config: &CacheConfig, texel_bytes: usize) -> Result<Self, ConfigError> {
        let plan = config.validate(texel_bytes)?;
        Ok(Self::from_plan(config, &plan))
    }

    fn from_plan(config: &CacheConfig, plan: &PagePlan) -> Self {
        let width = config.page_width;
        let classes: Vec<Class> = plan
            .classes
            .iter()
            .map(|&(height, _)| Class {
                height,
                pages: PageList::default(),
                gaps: GapIndex::new(width, config.gap_choice),
                stats: Stats::default(),
                version: 0,
                run_refused: Refusal::none(u16::MAX),
            })
            .collect();
        let mut class_of_height = vec![ClassId::NONE; usize::from(config.max_height) + 1];
        for (h, slot) in class_of_height.iter_mut().enumerate() {
            if let Some(ci) = classes.iter().position(|c| usize::from(c.height) >= h) {
                *slot = ClassId::new(ci);
            }
        }
        let slab_rows = plan.classes.last().map_or(1, |&(h, _)| u32::from(h));
        let mut packer = Packer {
            width,
            max: (config.max_width, config.max_height),
            policy: config.policy,
            gap_choice: config.gap_choice,
            search_depth: config.search_depth,
            search_pages: config.search_pages,
            lazy: config.redivide,
            rotate: config.rotate,
            move_budget: config.move_budget,
            moved_this_frame: 0,
            slots: Vec::new(),
            free_slots: Vec::new(),
            pages: Vec::new(),
            links: Vec::new(),
            free_pages: Vec::new(),
            classes,
            class_of_height,
            slabs: Vec::new(),
            slab_list: Vec::new(),
            free_rows: FreeRows::new(slab_rows),
            all_pages: PageList::default(),
            lookup: FxHashMap::default(),
            access_count: 0,
            frame_start: u64::MAX,
            frame: 0,
            prev_frame_start: 0,
            rows: 0,
            counters: Stats::default(),
            free_row_texels: 0,
            touched: Vec::new(),
            evicted: Vec::new(),
            changes: Vec::new(),
            scratch: Scratch::default(),
            searches: 0,
            epoch: 0,
            refused: Vec::new(),
            moves_epoch: 0,
            moves_refused: Vec::new(),
            rows_version: 0,
            rows_refused: Refusal::none(u32::MAX),
        };
        packer.refused = vec![Refusal::none(u16::MAX); packer.classes.len()];
        packer.moves_refused = vec![Refusal::none(()); packer.classes.len()];
        if config.redivide {
            // Slabs as tall as the tallest class, all rows free.
            for _ in 0..plan.budget_rows / slab_rows {
                packer.add_slab(slab_rows);
            }
        } else {
            // The layout's pages, each a slab of its own, for good.
            for (ci, &(height, count)) in plan.classes.iter().enumerate() {
                for _ in 0..count {
                    let slab = packer.add_slab(u32::from(height));
                    let y = packer.slabs[slab.index()].y;
                    packer.carve(slab, y, ClassId::new(ci));
                }
            }
            packer.changes.clear();
            packer.counters.divisions = 0;
        }
        packer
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

    pub(crate) fn last_changes(&self) -> &[Change<K>] {
        &self.changes
    }

    pub(crate) fn placement_of(&self, slot: SlotId) -> Placement {
        self.slot(slot).placement()
    }

    /// How many of a class's pages, least recently touched first, a search
    /// for a run (or a page to compact) looks at.
    fn candidate_pages(&self) -> usize {
        match self.search_depth {
            None => usize::MAX,
            Some(depth) => self.search_pages + depth,
        }
    }

    /// How many slabs a search for rows to take back (or to clear by moving
    /// pages) looks at: four per candidate page. Rows are scattered over
    /// slabs where a class's pages are packed together, so the slabs need
    /// the wider net: on the 52 traces at 2 to 32 MiB, 32 slabs instead of
    /// one cut misses + rejects by 2 to 15 % (BENCHMARKS.md).
    fn candidate_slabs(&self) -> usize {
        self.candidate_pages().saturating_mul(4)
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
        total.free_texels += self.free_row_texels;
        total.cache_texels += self.free_row_texels;
        total
    }

    pub(crate) fn class_stats(&self) -> impl ExactSizeIterator<Item = ClassStats> + '_ {
        self.classes.iter().map(|c| ClassStats {
            height: c.height,
            stats: c.stats,
        })
    }

    // ----- frames and access ----------------------------------------------

    pub(crate) fn begin_frame(&mut self) {
        self.settle_touches();
        self.prev_frame_start = if self.frame_start == u64::MAX {
            0
        } else {
            self.frame_start
        };
        self.frame_start = self.access_count;
        self.frame += 1;
        self.moved_this_frame = 0;
        self.epoch += 1;
        self.moves_epoch += 1;
    }

    /// Looks `key` up and, if present, stamps it as just used: one probe,
    /// the slot, the stamps of its entry and of its page, and at most one
    /// relink of the page a frame (every time when frames are not used).
    #[inline]
    pub(crate) fn get(&mut self, key: &K) -> Option<Placement> {
        self.get_sized(key, None)
    }

    /// [`Packer::get`], but only if the surface is `size` (unrotated) when
    /// a size is given: a key held at another size is no hit.
    ///
    /// Within frames a hit writes its entry's stamp and its page's, and on
    /// the page's first touch in the frame notes the page in `touched`: its
    /// relinks in the two page orders wait until something reads the
    /// orders ([`Packer::settle_touches`]).
    #[inline]
    pub(crate) fn get_sized(&mut self, key: &K, size: Option<(u16, u16)>) -> Option<Placement> {
        let &slot = self.lookup.get(key)?;
        let s = self.slots[slot.index()]
            .as_ref()
            .expect("lookup names live slots");
        if let Some(size) = size {
            let held = if s.rotated {
                (s.height, s.width)
            } else {
                (s.width, s.height)
            };
            if held != size {
                return None;
            }
        }
        self.access_count += 1;
        let now = self.access_count;
        let placement = s.placement();
        let (page, pos) = (s.page, s.pos);
        self.counters.hits += 1;
        let p = &mut self.pages[page.index()];
        p.entries[usize::from(pos)].mru = now;
        p.last = now;
        if self.frame_start == u64::MAX {
            // No frames: every hit moves its page, at once.
            let class = p.class;
            self.touch(page, class);
        } else if p.frame != self.frame {
            p.frame = self.frame;
            self.touched.push(page);
        }
        Some(placement)
    }

    /// Moves the pages noted since the last call to the recent end of both
    /// page orders, in the order of their first touches: exactly what the
    /// hits would have done at once. Called before anything reads the
    /// orders: an insertion, a removal, a new frame. O(pages noted).
    fn settle_touches(&mut self) {
        for i in 0..self.touched.len() {
            let page = self.touched[i];
            let class = self.pages[page.index()].class;
            self.touch(page, class);
        }
        self.touched.clear();
    }

    /// Moves `page` to the recent end of both orders.
    fn touch(&mut self, page: PageId, class: ClassId) {
        self.epoch += 1;
        let stamp = self.move_stamp();
        let p = &mut self.pages[page.index()];
        p.moved_at = stamp;
        if self.slabs[p.slab.index()].max_free > 0 {
            // The page may be in a window of the page-move search, which
            // only looks at slabs with free rows: pinned now (or, without
            // frames, holding other texels), it can change the answer.
            self.moves_epoch += 1;
        }
        self.rows_version += 1;
        let c = &mut self.classes[class.index()];
        c.version += 1;
        c.pages.move_to_back(&mut self.links, page, Order::Class);
        self.all_pages
            .move_to_back(&mut self.links, page, Order::All);
    }

    /// The stamp of a page moved to the back of the orders now: the first
    /// stamp of the current frame (every use in the frame is at least it),
    /// or without frames the access count. It never decreases, so the
    /// pages' `moved_at` rise along the orders.
    fn move_stamp(&self) -> u64 {
        if self.frame_start == u64::MAX {
            self.access_count
        } else {
            self.frame_start + 1
        }
    }

    pub(crate) fn remove(&mut self, key: &K) -> bool {
        self.settle_touches();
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
        self.settle_touches();
        let slots: Vec<SlotId> = self.lookup.values().copied().collect();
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

    /// How a surface of `width × height` is stored: `(width, height,
    /// rotated)`. Rotated where that is allowed and wastes strictly less.
    fn orientation(&self, width: u16, height: u16) -> (u16, u16, bool) {
        if !self.rotate || height > self.max.0 || width > self.max.1 {
            return (width, height, false);
        }
        let waste = |w: u16, h: u16| {
            let c = self.class_of_height[usize::from(h)];
            if c.is_none() {
                u32::MAX
            } else {
                u32::from(self.classes[c.index()].height - h) * u32::from(w)
            }
        };
        if waste(height, width) < waste(width, height) {
            (height, width, true)
        } else {
            (width, height, false)
        }
    }

    /// Places a surface of `width × height` under `key`, evicting if needed.
    /// An existing surface of the same key is removed first (a changed
    /// surface). What else happened is in [`Packer::last_changes`] until the
    /// next insertion.
    pub(crate) fn insert(
        &mut self,
        key: K,
        width: u16,
        height: u16,
    ) -> Result<SlotId, InsertError> {
        self.evicted.clear();
        self.changes.clear();
        self.settle_touches();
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
        let (w, h, rotated) = self.orientation(width, height);
        let first = self.class_of_height[usize::from(h)];
        if first.is_none() {
            self.counters.rejects += 1;
            return Err(InsertError::NoRoom);
        }
        let state = (self.epoch, 0);
        let spot = if self.refused[first.index()].refuses(state, w) {
            // Debug builds search anyway ([`memo`]).
            debug_assert!(
                self.make_room(first, w).is_none(),
                "class {} refused in this epoch, yet has room for {w}",
                first.index()
            );
            None
        } else {
            self.make_room(first, w)
        };
        let Some((page, pos, x)) = spot else {
            self.refused[first.index()].record(state, w);
            self.counters.rejects += 1;
            self.classes[first.index()].stats.rejects += 1;
            self.after_mutation();
            return Err(InsertError::NoRoom);
        };
        self.epoch += 1;
        let slot = self.place(key, (page, pos, x), (w, h, rotated));
        self.after_mutation();
        Ok(slot)
    }

    /// Finds or makes room for a surface `w` wide of class `first` (see
    /// the module documentation for the order): `(page, entry position, x)`.
    fn make_room(&mut self, first: ClassId, w: u16) -> Option<(PageId, usize, u16)> {
        if let Some(spot) = self.find_gap(first, w) {
            return Some(spot);
        }
        let height = u32::from(self.classes[first.index()].height);
        if let Some((slab, y)) = self.free_rows_for(height) {
            let page = self.carve(slab, y, first);
            return Some((page, 0, 0));
        }
        if let Some((slab, y)) = self.relocate_unless_refused(first, height) {
            let page = self.carve(slab, y, first);
            return Some((page, 0, 0));
        }
        if let Some(spot) = self.compact_for(first, w) {
            return Some(spot);
        }
        let victim = self.choose_victim(first, w);
        if let Some(Victim::Run { newest, .. }) = victim
            && newest > self.prev_frame_start
        {
            // The run holds a surface the last frame used, so the next
            // frames will likely ask for it again: a gap in a page up to
            // twice as tall wastes rows, but evicts nothing.
            let limit = 2 * u32::from(self.classes[first.index()].height);
            if let Some(spot) = self.taller_gap(first, w, limit) {
                return Some(spot);
            }
        }
        match victim {
            Some(Victim::Run { page, run, .. }) => {
                self.evict_run(page, &run);
                return Some((page, run.first, run.start as u16));
            }
            Some(Victim::Rows { slab, run }) => {
                self.take_rows(slab, &run);
                let page = self.carve(slab, run.start, first);
                return Some((page, 0, 0));
            }
            None => {}
        }
        if let Some(spot) = self.taller_gap(first, w, u32::MAX) {
            return Some(spot);
        }
        for class in (first.index() + 1..self.classes.len()).map(ClassId::new) {
            if let Some((page, run, _)) = self.find_run(class, w) {
                self.evict_run(page, &run);
                return Some((page, run.first, run.start as u16));
            }
        }
        None
    }

    /// [`Packer::relocate_for`] for the height of `class`, unless it found
    /// nothing since the last change that can change its answer ([`memo`]).
    fn relocate_unless_refused(&mut self, class: ClassId, height: u32) -> Option<(SlabId, u32)> {
        let state = (self.moves_epoch, 0);
        if self.moves_refused[class.index()].refuses(state, ()) {
            // Debug builds search anyway ([`memo`]).
            debug_assert!(
                self.relocate_for(height).is_none(),
                "the page-move search refused {height} rows in this epoch, yet finds them"
            );
            return None;
        }
        let found = self.relocate_for(height);
        if found.is_none() {
            self.moves_refused[class.index()].record(state, ());
        }
        found
    }

    /// A gap `width` wide in the lowest class taller than `first` that has
    /// one, among the classes at most `limit` rows tall.
    fn taller_gap(&self, first: ClassId, width: u16, limit: u32) -> Option<(PageId, usize, u16)> {
        (first.index() + 1..self.classes.len())
            .map(ClassId::new)
            .take_while(|c| u32::from(self.classes[c.index()].height) <= limit)
            .find_map(|c| self.find_gap(c, width))
    }

    fn find_gap(&self, class: ClassId, width: u16) -> Option<(PageId, usize, u16)> {
        let page = self.classes[class.index()].gaps.find(width)?;
        let entries = &self.pages[page.index()].entries;
        let (pos, x) = gaps::gap_in(entries, self.width, self.gap_choice, width)?;
        Some((page, pos, x))
    }

    /// Evicts the surfaces of `run` in `page`; the caller places the new
    /// surface in the room and so refreshes the page's gap and the places
    /// of the entries after it.
    fn evict_run(&mut self, page: PageId, run: &evict::Run) {
        for pos in run.first..=run.last {
            let slot = self.pages[page.index()].entries[pos].slot;
            self.evict_slot(slot);
        }
        let p = &mut self.pages[page.index()];
        p.texels -= p.entries[run.first..=run.last]
            .iter()
            .map(Entry::area)
            .sum::<u64>();
        p.entries.drain(run.first..=run.last);
    }

    /// Throws a surface out: its slot, lookup entry and statistics (its
    /// page entry is left to the caller).
    fn evict_slot(&mut self, slot: SlotId) {
        let class = self.pages[self.slot(slot).page.index()].class;
        let key = self.unlink_slot(slot);
        self.counters.evictions += 1;
        self.classes[class.index()].stats.evictions += 1;
        self.changes.push(Change::Evicted(key.clone()));
        self.evicted.push(key);
    }

    /// Stores `key`'s surface at `(page, pos, x)` (what [`Packer::make_room`]
    /// found: its page, its entry's position there and its column), with
    /// the size and rotation `(width, height, rotated)` of
    /// [`Packer::orientation`].
    fn place(
        &mut self,
        key: K,
        (page, pos, x): (PageId, usize, u16),
        (width, height, rotated): (u16, u16, bool),
    ) -> SlotId {
        self.access_count += 1;
        let now = self.access_count;
        let slot = Slot {
            key: key.clone(),
            page,
            y: self.pages[page.index()].y,
            x,
            width,
            height,
            rotated,
            pos: pos as u16,
        };
        let index = match self.free_slots.pop() {
            Some(i) => {
                self.slots[i.index()] = Some(slot);
                i
            }
            None => {
                self.slots.push(Some(slot));
                SlotId::new(self.slots.len() - 1)
            }
        };
        self.lookup.insert(key, index);
        let p = &mut self.pages[page.index()];
        p.entries.insert(
            pos,
            Entry {
                x,
                width,
                height,
                slot: index,
                mru: now,
            },
        );
        self.renumber(page, pos + 1);
        let p = &mut self.pages[page.index()];
        p.texels += u64::from(width) * u64::from(height);
        p.last = now;
        p.oldest = p.oldest.min(now);
        let class = p.class;
        let page_height = p.height;
        if p.frame != self.frame || self.frame_start == u64::MAX {
            p.frame = self.frame;
            self.touch(page, class);
        }
        self.refresh_gap(page);
        let area = u64::from(width) * u64::from(height);
        self.counters.misses += 1;
        self.counters.texels_built += area;
        let st = &mut self.classes[class.index()].stats;
        st.misses += 1;
        st.texels_built += area;
        st.live_surfaces += 1;
        st.used_texels += area;
        st.waste_texels += u64::from(page_height - height) * u64::from(width);
        st.free_texels -= u64::from(page_height) * u64::from(width);
        index
    }

    /// Removes a surface entirely, its page entry included; a page left
    /// empty gives its rows back to its slab.
    fn remove_slot(&mut self, slot: SlotId) {
        self.epoch += 1;
        self.moves_epoch += 1;
        let (page, pos) = {
            let s = self.slot(slot);
            (s.page, usize::from(s.pos))
        };
        self.unlink_slot(slot);
        let entries = &mut self.pages[page.index()].entries;
        debug_assert_eq!(entries[pos].slot, slot, "a slot knows its entry");
        let gone = entries.remove(pos);
        self.pages[page.index()].texels -= gone.area();
        self.renumber(page, pos);
        self.refresh_gap(page);
        if self.lazy && self.pages[page.index()].entries.is_empty() {
            self.release(page);
        }
    }

    /// Tells the surfaces of `page`'s entries from `from` on where their
    /// entries now are (after an insertion or removal before them).
    fn renumber(&mut self, page: PageId, from: usize) {
        let entries = &self.pages[page.index()].entries;
        for (i, e) in entries.iter().enumerate().skip(from) {
            self.slots[e.slot.index()]
                .as_mut()
                .expect("entries name live slots")
                .pos = i as u16;
        }
    }

    /// Frees a surface's slot, lookup entry and statistics, and returns its
    /// key; its page entry is left for the caller to remove.
    fn unlink_slot(&mut self, slot: SlotId) -> K {
        let s = self.slots[slot.index()]
            .take()
            .expect("slot indices in pages and lookup are live");
        self.free_slots.push(slot);
        self.lookup.remove(&s.key);
        let p = &self.pages[s.page.index()];
        let st = &mut self.classes[p.class.index()].stats;
        st.live_surfaces -= 1;
        st.used_texels -= s.area();
        st.waste_texels -= u64::from(p.height - s.height) * u64::from(s.width);
        st.free_texels += u64::from(p.height) * u64::from(s.width);
        s.key
    }

    /// Brings the gap index up to date with `page`'s entries.
    fn refresh_gap(&mut self, page: PageId) {
        let p = &self.pages[page.index()];
        let new = gaps::widest_gap(&p.entries, self.width);
        let (old, class) = (p.max_gap, p.class);
        let c = &mut self.classes[class.index()];
        c.version += 1;
        c.gaps.update(&mut self.pages, page, old, new);
    }

    fn slot(&self, slot: SlotId) -> &Slot<K> {
        self.slots[slot.index()]
            .as_ref()
            .expect("slot indices in pages and lookup are live")
    }

    fn after_mutation(&self) {
        #[cfg(feature = "checks")]
        if let Err(e) = self.check_invariants() {
            panic!("surface cache invariant broken: {e}");
        }
    }
}
