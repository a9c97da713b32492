//! Atlas allocators that place but never evict (etagere's two, guillotiere),
//! turned into caches the way glyphon turns etagere into one: keep the
//! surfaces in LRU order and, when an allocation fails, throw out the least
//! recently used surface not used in this frame and try again, until the
//! allocation succeeds or only pinned surfaces are left.
//!
//! ```text
//! insert(w, h):
//!   w or h larger than the atlas, or pinned + w·h > atlas  → reject, evict nothing
//!   loop: allocate(w, h) succeeds                          → placed
//!         least recently used surface not used this frame → evict it, retry
//!         none                                             → reject
//! ```
//!
//! **Evictions before a reject are real.** The allocators cannot say in
//! advance whether freeing space will make room (fragmentation), so a reject
//! can follow evictions. Those surfaces really are gone: they are pushed to the
//! list of side effects, the replay loop writes their `evict` lines before the
//! `reject` line, and the summary counts them. The cheap test first (pinned
//! texels plus the request against the atlas) avoids the hopeless cases
//! without evicting anything.
//!
//! Cost per miss: one `allocate` per eviction (each walks the allocator's
//! shelves or free lists), as in glyphon; a hit is one hash look-up and a
//! move to the front of the recency list.

use rustc_hash::FxHashMap;
use surfcache_replay::{Occupancy, PageRow, ReplayAllocator, SideEffect, Spot};

use crate::lru::{Link, Lru};
use crate::size::AtlasSize;

/// A 2-D atlas allocator with no eviction of its own.
pub trait Packer {
    /// What the allocator returns to free a rectangle later.
    type Id: Copy;
    /// Name in tables and summaries.
    const NAME: &'static str;
    /// An empty atlas of `size`.
    fn new(size: AtlasSize) -> Self;
    /// Places a `width × height` rectangle: its id, its corner and the area
    /// it took (which may be larger than asked: shelves round heights up).
    fn allocate(&mut self, width: u16, height: u16) -> Option<Placed<Self::Id>>;
    /// Frees what `allocate` returned.
    fn deallocate(&mut self, id: Self::Id);
    /// Texels not available to new rectangles because of live or not yet
    /// reclaimed ones; `reserved` is the sum of the areas `allocate` reported
    /// for the live rectangles.
    fn allocated(&self, reserved: u64) -> u64 {
        reserved
    }
}

/// One successful allocation.
#[derive(Clone, Copy, Debug)]
pub struct Placed<I> {
    /// To free it.
    pub id: I,
    /// Column of the top-left corner.
    pub x: u32,
    /// Row of the top-left corner.
    pub y: u32,
    /// Texels the allocator set aside for it.
    pub area: u64,
}

fn etagere_size(size: AtlasSize) -> etagere::Size {
    // `AtlasSize` keeps both sides under 2^16 - 1, the limit of both crates.
    etagere::size2(size.width as i32, size.height as i32)
}

fn placed<I>(id: I, r: etagere::Rectangle) -> Placed<I> {
    // Rectangles of an atlas whose sides fit in `u16` have non-negative
    // corners inside it.
    Placed {
        id,
        x: r.min.x as u32,
        y: r.min.y as u32,
        area: r.area() as u64,
    }
}

impl Packer for etagere::AtlasAllocator {
    type Id = etagere::AllocId;
    const NAME: &'static str = "etagere";

    fn new(size: AtlasSize) -> Self {
        etagere::AtlasAllocator::new(etagere_size(size))
    }

    fn allocate(&mut self, width: u16, height: u16) -> Option<Placed<Self::Id>> {
        let a = etagere::AtlasAllocator::allocate(
            self,
            etagere::size2(i32::from(width), i32::from(height)),
        )?;
        Some(placed(a.id, a.rectangle))
    }

    fn deallocate(&mut self, id: Self::Id) {
        etagere::AtlasAllocator::deallocate(self, id);
    }
}

impl Packer for etagere::BucketedAtlasAllocator {
    type Id = etagere::AllocId;
    const NAME: &'static str = "etagere-bucketed";

    fn new(size: AtlasSize) -> Self {
        etagere::BucketedAtlasAllocator::new(etagere_size(size))
    }

    fn allocate(&mut self, width: u16, height: u16) -> Option<Placed<Self::Id>> {
        let a = etagere::BucketedAtlasAllocator::allocate(
            self,
            etagere::size2(i32::from(width), i32::from(height)),
        )?;
        Some(placed(a.id, a.rectangle))
    }

    fn deallocate(&mut self, id: Self::Id) {
        etagere::BucketedAtlasAllocator::deallocate(self, id);
    }

    /// A bucket's space comes back only when all of its rectangles are
    /// freed, so the allocator's own count is the truth here.
    fn allocated(&self, _reserved: u64) -> u64 {
        self.allocated_space().max(0) as u64
    }
}

impl Packer for guillotiere::AtlasAllocator {
    type Id = guillotiere::AllocId;
    const NAME: &'static str = "guillotiere";

    fn new(size: AtlasSize) -> Self {
        guillotiere::AtlasAllocator::new(guillotiere::size2(size.width as i32, size.height as i32))
    }

    fn allocate(&mut self, width: u16, height: u16) -> Option<Placed<Self::Id>> {
        let a = guillotiere::AtlasAllocator::allocate(
            self,
            guillotiere::size2(i32::from(width), i32::from(height)),
        )?;
        let r = a.rectangle;
        Some(Placed {
            id: a.id,
            x: r.min.x as u32,
            y: r.min.y as u32,
            area: r.area() as u64,
        })
    }

    fn deallocate(&mut self, id: Self::Id) {
        guillotiere::AtlasAllocator::deallocate(self, id);
    }
}

struct Entry<I> {
    key: u64,
    id: I,
    spot: Spot,
    /// Area the allocator set aside.
    area: u64,
    /// Our frame counter at the last use.
    frame: u64,
}

/// A [`Packer`] with LRU eviction, behind [`ReplayAllocator`]. One page: the
/// whole atlas.
pub struct AtlasCache<P: Packer> {
    packer: P,
    size: AtlasSize,
    by_key: FxHashMap<u64, Link>,
    recency: Lru<Entry<P::Id>>,
    /// Counts frames from 1, so that nothing is pinned before the first.
    frame: u64,
    /// Areas (as asked) of the surfaces used in this frame.
    pinned: u64,
    /// Areas the allocator set aside for live surfaces.
    reserved: u64,
    /// Areas asked for by live surfaces.
    live: u64,
}

/// etagere's shelf allocator as a cache.
pub type Etagere = AtlasCache<etagere::AtlasAllocator>;
/// etagere's bucketed shelf allocator as a cache.
pub type EtagereBucketed = AtlasCache<etagere::BucketedAtlasAllocator>;
/// guillotiere's allocator as a cache.
pub type Guillotiere = AtlasCache<guillotiere::AtlasAllocator>;

impl<P: Packer> AtlasCache<P> {
    /// An empty cache on an atlas of `size`.
    pub fn new(size: AtlasSize) -> Self {
        AtlasCache {
            packer: P::new(size),
            size,
            by_key: FxHashMap::default(),
            recency: Lru::new(),
            frame: 0,
            pinned: 0,
            reserved: 0,
            live: 0,
        }
    }

    /// The atlas's size.
    pub fn size(&self) -> AtlasSize {
        self.size
    }

    /// Throws out the least recently used surface if it was not used in
    /// this frame; false when there is none.
    fn evict_one(&mut self, effects: &mut Vec<SideEffect>) -> bool {
        let Some(link) = self.recency.least() else {
            return false;
        };
        if self.recency.get(link).frame == self.frame {
            // Every surface after it in the list was used later: all pinned.
            return false;
        }
        let e = self.recency.remove(link);
        self.by_key.remove(&e.key);
        self.packer.deallocate(e.id);
        self.reserved -= e.area;
        self.live -= area(e.spot.width, e.spot.height);
        effects.push(SideEffect::Evict(e.key));
        true
    }
}

fn area(w: u16, h: u16) -> u64 {
    u64::from(w) * u64::from(h)
}

impl<P: Packer> ReplayAllocator for AtlasCache<P> {
    fn name(&self) -> String {
        P::NAME.into()
    }

    fn begin_frame(&mut self, _frame: u64) {
        self.frame += 1;
        self.pinned = 0;
    }

    fn lookup(&mut self, key: u64) -> Option<Spot> {
        let link = *self.by_key.get(&key)?;
        self.recency.touch(link);
        let e = self.recency.get_mut(link);
        if e.frame != self.frame {
            e.frame = self.frame;
            self.pinned += area(e.spot.width, e.spot.height);
        }
        Some(e.spot)
    }

    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        effects: &mut Vec<SideEffect>,
    ) -> Option<Spot> {
        if self.by_key.contains_key(&key) {
            // The replay loop inserts only after a failed look-up; answer a
            // repeated insert as the hit it is.
            return self.lookup(key);
        }
        let need = area(width, height);
        if width == 0
            || height == 0
            || u32::from(width) > self.size.width
            || u32::from(height) > self.size.height
            || self.pinned + need > self.size.texels()
        {
            return None;
        }
        let placed = loop {
            if let Some(p) = self.packer.allocate(width, height) {
                break p;
            }
            if !self.evict_one(effects) {
                return None;
            }
        };
        let spot = Spot {
            page: 0,
            x: placed.x,
            y: placed.y,
            width,
            height,
        };
        let link = self.recency.push(Entry {
            key,
            id: placed.id,
            spot,
            area: placed.area,
            frame: self.frame,
        });
        self.by_key.insert(key, link);
        self.pinned += need;
        self.reserved += placed.area;
        self.live += need;
        Some(spot)
    }

    fn pages(&self) -> Vec<PageRow> {
        vec![self.size.page()]
    }

    /// Waste is what the allocator set aside beyond the asked areas (shelf
    /// heights rounded up, buckets not yet reclaimed); free is the rest of
    /// the atlas, whether or not a surface could use it.
    fn occupancy(&self) -> Occupancy {
        let cache = self.size.texels();
        let allocated = self.packer.allocated(self.reserved).min(cache);
        Occupancy {
            waste: allocated.saturating_sub(self.live),
            free: cache - allocated,
            cache,
            rounding: 0,
        }
    }
}
