//! Read-only views of the pages for debuggers and tests, and the methods
//! both front ends pass straight to the engine.

use std::hash::Hash;

use super::ids::PageId;
use super::{Packer, Page};

/// The methods [`SurfaceCache`](crate::SurfaceCache) and
/// [`Atlas`](crate::Atlas) pass straight to the engine in their `packer`
/// field: written once here so that the two front ends cannot drift apart.
macro_rules! delegate_to_packer {
    () => {
        /// Starts a frame: what is used from now on is pinned (never
        /// evicted or moved) until the next call, since the frame still
        /// reads it. Before the first call nothing is pinned.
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

        /// Sets the counters (hits, misses, rejects, evictions, texels
        /// built, moves, divisions) back to zero.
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

        /// What the last placement did besides placing: evictions, moves
        /// and divisions, in the order they happened.
        pub fn last_changes(&self) -> &[$crate::Change<K>] {
            self.packer.last_changes()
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
    index: PageId,
}

/// One surface of a [`PageView`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EntryView<'a, K> {
    /// The surface's key.
    pub key: &'a K,
    /// Left column in the page.
    pub x: u16,
    /// Width in texels, as stored.
    pub width: u16,
    /// Height in texels, as stored.
    pub height: u16,
    /// Stored with `u` and `v` swapped.
    pub rotated: bool,
    /// MRU stamp: the access count of its last use.
    pub mru: u64,
    /// Used in the current frame, so it cannot be evicted.
    pub pinned: bool,
}

impl<K: Hash + Eq + Clone> Packer<K> {
    /// Live pages in row order.
    pub(crate) fn pages(&self) -> impl ExactSizeIterator<Item = PageView<'_, K>> + '_ {
        let mut live: Vec<PageId> = self
            .slabs
            .iter()
            .flat_map(|s| s.pages.iter().copied())
            .collect();
        live.sort_unstable_by_key(|&i| self.pages[i.index()].y);
        live.into_iter().map(move |index| PageView {
            packer: self,
            index,
        })
    }
}

impl<'a, K: Hash + Eq + Clone> PageView<'a, K> {
    fn page(&self) -> &'a Page {
        &self.packer.pages[self.index.index()]
    }

    /// Index of the page.
    pub fn index(&self) -> u32 {
        self.index.0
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
        self.page().slab.0
    }

    /// Index of its height class.
    pub fn class(&self) -> usize {
        self.page().class.index()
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
                height: e.height,
                rotated: s.rotated,
                mru: e.mru,
                pinned: e.mru > packer.frame_start,
            }
        })
    }
}
