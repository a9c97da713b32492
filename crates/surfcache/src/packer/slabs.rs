//! Slabs and their division into pages.
//!
//! With pages re-divided by demand the arena is cut into *slabs* as tall as
//! the tallest class. A slab's rows are either in a page or free. Free rows
//! become a page of a class the first time the class needs room and has no
//! gap (a *division*: the log's `divide` event); a page that loses its last
//! surface gives its rows back, and free neighbours join. A cold run of
//! pages can be taken back whole for another class ([`evict`](super::evict)).
//! So the layout is what the requests ask for, not a split made up front.
//!
//! Index: slabs are bucketed by their largest run of free rows, with a bit
//! set of non-empty buckets, so the slab whose largest free run is the
//! smallest that fits is found in O(rows/64) (best fit keeps whole slabs for
//! tall classes). Invariant: a slab's pages are sorted by row and do not
//! overlap; its `max_free` is its largest free run, and it sits in that
//! bucket at `bucket_pos`. Cost: a division or a release is O(pages of the
//! slab).
//!
//! With fixed pages each page of the layout is a slab of its own, divided
//! once when the cache is built and never again.

use std::hash::Hash;

use super::evict::Run;
use super::gaps::{clear_bit, highest_bit_below, lowest_bit_at_least, set_bit};
use super::ids::{ClassId, PageId, SlabId};
use super::order::{Link, Order};
use super::{Change, Division, Packer, Page, Slab};

/// One slab's rows.
pub(crate) struct SlabState {
    pub(crate) y: u32,
    pub(crate) rows: u32,
    /// Its pages, by row.
    pub(crate) pages: Vec<PageId>,
    /// Its largest run of free rows.
    pub(crate) max_free: u32,
    pub(crate) bucket_pos: u32,
    /// The search that last took it as a candidate (see `Packer::searches`).
    pub(crate) seen: u64,
}

impl SlabState {
    /// Its runs of free rows: `(first row, rows)`, top to bottom.
    pub(crate) fn free_runs<'a>(
        &'a self,
        pages: &'a [Page],
    ) -> impl Iterator<Item = (u32, u32)> + 'a {
        let end = self.y + self.rows;
        (0..=self.pages.len()).filter_map(move |i| {
            let start = if i == 0 {
                self.y
            } else {
                let p = &pages[self.pages[i - 1].index()];
                p.y + u32::from(p.height)
            };
            let stop = self.pages.get(i).map_or(end, |p| pages[p.index()].y);
            (stop > start).then_some((start, stop - start))
        })
    }

    pub(crate) fn view(&self, index: SlabId) -> Slab {
        Slab {
            index: index.0,
            y: self.y,
            rows: self.rows,
        }
    }
}

/// Slabs bucketed by their largest free run (see the module documentation).
pub(crate) struct FreeRows {
    buckets: Vec<Vec<SlabId>>,
    bits: Vec<u64>,
}

impl FreeRows {
    pub(crate) fn new(slab_rows: u32) -> Self {
        let n = slab_rows as usize + 1;
        FreeRows {
            buckets: vec![Vec::new(); n],
            bits: vec![0; n.div_ceil(64)],
        }
    }

    pub(crate) fn update(&mut self, slabs: &mut [SlabState], slab: SlabId, new: u32) {
        let old = slabs[slab.index()].max_free;
        if old == new {
            return;
        }
        if old > 0 {
            let pos = slabs[slab.index()].bucket_pos as usize;
            let bucket = &mut self.buckets[old as usize];
            bucket.swap_remove(pos);
            if let Some(&moved) = bucket.get(pos) {
                slabs[moved.index()].bucket_pos = pos as u32;
            }
            if bucket.is_empty() {
                clear_bit(&mut self.bits, old as usize);
            }
        }
        slabs[slab.index()].bucket_pos = u32::MAX;
        if new > 0 {
            let bucket = &mut self.buckets[new as usize];
            slabs[slab.index()].bucket_pos = bucket.len() as u32;
            bucket.push(slab);
            set_bit(&mut self.bits, new as usize);
        }
        slabs[slab.index()].max_free = new;
    }

    /// A slab whose largest free run is the smallest at least `rows`.
    fn find(&self, rows: u32) -> Option<SlabId> {
        let b = lowest_bit_at_least(&self.bits, rows as usize)?;
        self.buckets[b].last().copied()
    }

    /// Whether a slab other than `except` has a free run of `rows`.
    pub(crate) fn any_at_least_except(&self, rows: u32, except: SlabId) -> bool {
        let mut from = rows as usize;
        while let Some(b) = lowest_bit_at_least(&self.bits, from) {
            if self.buckets[b].iter().any(|&s| s != except) {
                return true;
            }
            from = b + 1;
        }
        false
    }

    /// The largest free run of every slab but `except` that has free rows,
    /// smallest first, into `out` (from the buckets' bits: O(slabs with
    /// free rows + buckets / 64)).
    pub(crate) fn runs_except(&self, except: SlabId, out: &mut Vec<u32>) {
        out.clear();
        let mut from = 1;
        while let Some(b) = lowest_bit_at_least(&self.bits, from) {
            let others = self.buckets[b].iter().filter(|&&s| s != except).count();
            out.extend(std::iter::repeat_n(b as u32, others));
            from = b + 1;
        }
    }

    /// Slabs with free rows, the tallest largest run first (the empty
    /// buckets skipped by their bits).
    pub(crate) fn largest_first(&self) -> impl Iterator<Item = SlabId> + '_ {
        let mut below = self.buckets.len();
        std::iter::from_fn(move || {
            let b = highest_bit_below(&self.bits, below)?;
            below = b;
            Some(self.buckets[b].iter().rev().copied())
        })
        .flatten()
    }

    /// Whether `slab` is where the index says.
    pub(crate) fn holds(&self, slab: SlabId, s: &SlabState) -> bool {
        if s.max_free == 0 {
            return true;
        }
        self.buckets
            .get(s.max_free as usize)
            .and_then(|b| b.get(s.bucket_pos as usize))
            == Some(&slab)
    }
}

impl<K: Hash + Eq + Clone> Packer<K> {
    /// Adds a slab of `rows` free rows below the others.
    pub(crate) fn add_slab(&mut self, rows: u32) -> SlabId {
        let id = SlabId::new(self.slabs.len());
        self.slabs.push(SlabState {
            y: self.rows,
            rows,
            pages: Vec::new(),
            max_free: 0,
            bucket_pos: u32::MAX,
            seen: 0,
        });
        self.slab_list.push(self.slabs[id.index()].view(id));
        self.rows += rows;
        self.free_row_texels += u64::from(rows) * u64::from(self.width);
        self.moves_epoch += 1;
        if self.lazy {
            self.free_rows.update(&mut self.slabs, id, rows);
        }
        id
    }

    /// Free rows for a page `rows` tall: `(slab, first row)`, the smallest
    /// free run that fits in the slab whose largest run fits most tightly.
    pub(crate) fn free_rows_for(&self, rows: u32) -> Option<(SlabId, u32)> {
        if !self.lazy {
            return None;
        }
        let slab = self.free_rows.find(rows)?;
        let (y, _) = self.slabs[slab.index()]
            .free_runs(&self.pages)
            .filter(|&(_, n)| n >= rows)
            .min_by_key(|&(_, n)| n)?;
        Some((slab, y))
    }

    /// Makes free rows `y ..` of `slab` an empty page of `class`.
    pub(crate) fn carve(&mut self, slab: SlabId, y: u32, class: ClassId) -> PageId {
        let height = self.classes[class.index()].height;
        let page = Page {
            y,
            height,
            class,
            slab,
            entries: Vec::new(),
            texels: 0,
            max_gap: 0,
            bucket_pos: 0,
            last: self.access_count,
            oldest: u64::MAX,
            frame: self.frame,
            moved_at: self.move_stamp(),
            alive: true,
        };
        let id = match self.free_pages.pop() {
            Some(i) => {
                self.pages[i.index()] = page;
                self.links[i.index()] = [Link::default(); 2];
                i
            }
            None => {
                self.pages.push(page);
                self.links.push([Link::default(); 2]);
                PageId::new(self.pages.len() - 1)
            }
        };
        self.link_into_slab(slab, id, y);
        let c = &mut self.classes[class.index()];
        c.version += 1;
        c.pages.push_back(&mut self.links, id, Order::Class);
        self.all_pages.push_back(&mut self.links, id, Order::All);
        c.gaps.update(&mut self.pages, id, 0, self.width);
        let area = u64::from(height) * u64::from(self.width);
        c.stats.pages += 1;
        c.stats.cache_texels += area;
        c.stats.free_texels += area;
        self.free_row_texels -= area;
        self.refresh_free_rows(slab);
        self.counters.divisions += 1;
        self.changes.push(Change::Divided(Division {
            slab: slab.0,
            y,
            height,
        }));
        id
    }

    /// Puts `page`, starting at row `y`, in `slab`'s list of pages by row.
    pub(crate) fn link_into_slab(&mut self, slab: SlabId, page: PageId, y: u32) {
        self.rows_version += 1;
        let pages = &self.pages;
        let list = &mut self.slabs[slab.index()].pages;
        let at = list.partition_point(|p| pages[p.index()].y < y);
        list.insert(at, page);
    }

    /// Takes `page` out of `slab`'s list of pages.
    pub(crate) fn unlink_from_slab(&mut self, slab: SlabId, page: PageId) {
        self.rows_version += 1;
        let list = &mut self.slabs[slab.index()].pages;
        let at = list
            .iter()
            .position(|&p| p == page)
            .expect("a page is in its slab");
        list.remove(at);
    }

    /// Gives the rows of an empty `page` back to its slab.
    pub(crate) fn release(&mut self, page: PageId) {
        let p = &self.pages[page.index()];
        debug_assert!(p.alive && p.entries.is_empty());
        let (class, slab, height, gap) = (p.class, p.slab, p.height, p.max_gap);
        let c = &mut self.classes[class.index()];
        c.version += 1;
        c.gaps.update(&mut self.pages, page, gap, 0);
        c.pages.unlink(&mut self.links, page, Order::Class);
        self.all_pages.unlink(&mut self.links, page, Order::All);
        let area = u64::from(height) * u64::from(self.width);
        c.stats.pages -= 1;
        c.stats.cache_texels -= area;
        c.stats.free_texels -= area;
        self.free_row_texels += area;
        self.unlink_from_slab(slab, page);
        self.pages[page.index()].alive = false;
        self.free_pages.push(page);
        self.refresh_free_rows(slab);
    }

    /// Evicts everything in the pages of `run` in `slab` and gives their
    /// rows back: the rows `run.start .. run.start + run.span` are then free.
    pub(crate) fn take_rows(&mut self, slab: SlabId, run: &Run) {
        let mut victims = std::mem::take(&mut self.scratch.pages);
        victims.clear();
        victims.extend_from_slice(&self.slabs[slab.index()].pages[run.first..=run.last]);
        for &page in &victims {
            let entries = std::mem::take(&mut self.pages[page.index()].entries);
            for e in &entries {
                self.evict_slot(e.slot);
            }
            let mut entries = entries;
            entries.clear();
            self.pages[page.index()].texels = 0;
            // Keep the allocation for the page that reuses this index.
            self.pages[page.index()].entries = entries;
            self.refresh_gap(page);
            self.release(page);
        }
        self.scratch.pages = victims;
    }

    /// Brings the index of free rows up to date with `slab`'s pages. Every
    /// division, release and page move ends here, so this is also where the
    /// page-move search's memo of refusals is cleared.
    pub(crate) fn refresh_free_rows(&mut self, slab: SlabId) {
        self.moves_epoch += 1;
        if !self.lazy {
            return;
        }
        let max = self.slabs[slab.index()]
            .free_runs(&self.pages)
            .map(|(_, n)| n)
            .max()
            .unwrap_or(0);
        self.free_rows.update(&mut self.slabs, slab, max);
    }

    pub(crate) fn slabs(&self) -> &[Slab] {
        &self.slab_list
    }

    pub(crate) fn slab_of_page(&self, page: u32) -> Slab {
        let slab = self.pages[page as usize].slab;
        self.slabs[slab.index()].view(slab)
    }
}
