//! Compaction: moves instead of evictions (the article's "garbage
//! collection" of gaps, and its pages "combined to form a larger page").
//!
//! Across slabs: pages come and go, so the free rows of the cache end up
//! scattered in runs too short for a tall class, while their sum would hold
//! it. Whole pages then move to free rows of other slabs, so that the rows
//! around them join into one run ([`Packer::relocate_for`]).
//!
//! In a page: a page whose gaps are each too narrow for a new surface but add up to
//! enough has its surfaces shifted left, so that its free columns join in
//! one gap at its right end. A move copies texels (a
//! [`SurfaceCache`](crate::SurfaceCache) does it in its arena; an
//! [`Atlas`](crate::Atlas) reports [`Change::Moved`] for its user to copy),
//! which costs far less than blending them again, and the surfaces stay
//! cached. Only pages none of whose surfaces is used in the current frame
//! are compacted, since the frame still reads those; the texels moved in one
//! frame are bounded by [`CacheConfig::move_budget`](crate::CacheConfig::move_budget).
//!
//! Candidates are the class's pages touched least recently, as for the
//! eviction search. Cost: O(entries) per candidate page.

use std::hash::Hash;

use super::ids::{ClassId, PageId, SlabId};
use super::order::Order;
use super::{Change, Division, Packer, Placement};

impl<K: Hash + Eq + Clone> Packer<K> {
    /// Compacts a page of `class` to make a gap `width` wide, if one can be
    /// made within the move budget: `(page, entry position, x)` of the gap.
    pub(crate) fn compact_for(
        &mut self,
        class: ClassId,
        width: u16,
    ) -> Option<(PageId, usize, u16)> {
        if self.move_budget == 0 {
            return None;
        }
        let budget = self.move_budget.saturating_sub(self.moved_this_frame);
        let take = self.candidate_pages();
        let list = self.classes[class.index()].pages;
        let mut chosen = None;
        for page in list.iter(&self.links, Order::Class).take(take) {
            let p = &self.pages[page.index()];
            if p.moved_at > self.frame_start {
                // It and every page after it are in use this frame (the
                // checker holds `moved_at` to rise along the order and to
                // bound each page's stamp).
                break;
            }
            if p.last > self.frame_start {
                continue; // something in it is in use this frame
            }
            let (mut used, mut cost) = (0u32, 0u64);
            for e in &p.entries {
                if u32::from(e.x) != used {
                    cost += e.area();
                }
                used += u32::from(e.width);
            }
            if u32::from(self.width) - used >= u32::from(width) && cost <= budget {
                chosen = Some((page, cost));
                break;
            }
        }
        let (page, cost) = chosen?;
        self.moves_epoch += 1;
        self.moved_this_frame += cost;
        self.counters.moved_texels += cost;
        let mut x = 0u16;
        for i in 0..self.pages[page.index()].entries.len() {
            let e = self.pages[page.index()].entries[i];
            if e.x != x {
                let s = self.slots[e.slot.index()]
                    .as_mut()
                    .expect("entries name live slots");
                let from = s.placement();
                s.x = x;
                let key = s.key.clone();
                self.pages[page.index()].entries[i].x = x;
                self.counters.moves += 1;
                self.changes.push(Change::Moved {
                    key,
                    from,
                    to: Placement { x, ..from },
                });
            }
            x += e.width;
        }
        self.refresh_gap(page);
        let pos = self.pages[page.index()].entries.len();
        Some((page, pos, x))
    }
}

/// A window of a slab's pages to move out of the way: pages `first..last`
/// (exclusive), freeing rows from `start`, at a cost of `texels` moved.
struct Window {
    slab: SlabId,
    first: usize,
    last: usize,
    start: u32,
    texels: u64,
}

impl<K: Hash + Eq + Clone> Packer<K> {
    /// Free rows for a page `rows` tall, made by moving whole pages out of
    /// the way when the cache's free rows add up to enough but no run of
    /// them is that tall (they are scattered over slabs as pages come and
    /// go). In the slabs with the tallest free runs, the window of
    /// neighbouring pages whose removal frees `rows` rows and whose
    /// surfaces are the fewest texels is chosen; none of its pages may be in
    /// use this frame, and each must fit in free rows of another slab. Its
    /// pages move there whole (a `divide` and a `move` per surface), within
    /// the frame's move budget. Returns the freed rows: `(slab, first row)`.
    ///
    /// Cost: O(slabs) to check that the moves fit, O(pages²) per candidate
    /// slab (a slab holds at most 256 / 8 pages).
    pub(crate) fn relocate_for(&mut self, rows: u32) -> Option<(SlabId, u32)> {
        if !self.lazy || self.move_budget == 0 {
            return None;
        }
        if self.free_row_texels < u64::from(rows) * u64::from(self.width) {
            return None;
        }
        let budget = self.move_budget.saturating_sub(self.moved_this_frame);
        let take = self.candidate_slabs();
        let mut best: Option<Window> = None;
        let mut texels = std::mem::take(&mut self.scratch.page_texels);
        let mut room = std::mem::take(&mut self.scratch.room);
        let mut heights = std::mem::take(&mut self.scratch.heights);
        for slab in self.free_rows.largest_first().take(take) {
            let Some(w) = self.cheapest_window(slab, rows, budget, &mut texels) else {
                continue;
            };
            if best.as_ref().is_none_or(|b| w.texels < b.texels)
                && self.moves_fit(&w, &mut room, &mut heights)
            {
                best = Some(w);
            }
        }
        self.scratch.page_texels = texels;
        self.scratch.room = room;
        self.scratch.heights = heights;
        let w = best?;
        // Keep the moves out of the slab being cleared.
        self.free_rows.update(&mut self.slabs, w.slab, 0);
        let mut movers = std::mem::take(&mut self.scratch.pages);
        movers.clear();
        movers.extend_from_slice(&self.slabs[w.slab.index()].pages[w.first..w.last]);
        movers.sort_by_key(|p| std::cmp::Reverse(self.pages[p.index()].height));
        for &page in &movers {
            let height = u32::from(self.pages[page.index()].height);
            let Some((slab, y)) = self.free_rows_for(height) else {
                debug_assert!(false, "moves_fit promised room for every page");
                self.refresh_free_rows(w.slab);
                return None;
            };
            self.move_page(page, slab, y);
        }
        self.scratch.pages = movers;
        self.refresh_free_rows(w.slab);
        Some((w.slab, w.start))
    }

    /// The cheapest window of `slab`'s pages that frees `rows` rows, within
    /// `budget` texels and with no page in use this frame. `texels` is
    /// scratch.
    fn cheapest_window(
        &self,
        slab: SlabId,
        rows: u32,
        budget: u64,
        texels: &mut Vec<u64>,
    ) -> Option<Window> {
        let s = &self.slabs[slab.index()];
        let ids = &s.pages;
        let page = |i: usize| &self.pages[ids[i].index()];
        // The texels a move of each page copies (`IN_USE`: it may not
        // move), counted the first time a window reaches the page.
        const UNKNOWN: u64 = u64::MAX - 1;
        const IN_USE: u64 = u64::MAX;
        texels.clear();
        texels.resize(ids.len(), UNKNOWN);
        let mut cost = |i: usize| {
            if texels[i] == UNKNOWN {
                let p = page(i);
                texels[i] = if p.last > self.frame_start {
                    IN_USE
                } else {
                    p.texels
                };
            }
            texels[i]
        };
        let left_of = |i: usize| {
            if i == 0 {
                s.y
            } else {
                let p = page(i - 1);
                p.y + u32::from(p.height)
            }
        };
        let right_of = |j: usize| {
            if j < ids.len() {
                page(j).y
            } else {
                s.y + s.rows
            }
        };
        let mut best: Option<Window> = None;
        for first in 0..ids.len() {
            let mut sum = 0u64;
            for last in first..ids.len() {
                let t = cost(last);
                if t == IN_USE {
                    break;
                }
                sum += t;
                if sum > budget || best.as_ref().is_some_and(|b| sum >= b.texels) {
                    break;
                }
                if right_of(last + 1) - left_of(first) >= rows {
                    best = Some(Window {
                        slab,
                        first,
                        last: last + 1,
                        start: left_of(first),
                        texels: sum,
                    });
                    break;
                }
            }
        }
        best
    }

    /// Whether every page of `w` fits in free rows of other slabs, placed
    /// tallest first as [`relocate_for`](Self::relocate_for) places them.
    /// Each other slab is modelled by its largest free run alone; the real
    /// placement takes the smallest run that fits in the same slab, so it
    /// leaves at least as much room, and succeeds where this does.
    /// `room` and `heights` are scratch.
    fn moves_fit(&self, w: &Window, room: &mut Vec<u32>, heights: &mut Vec<u32>) -> bool {
        let pages = &self.slabs[w.slab.index()].pages[w.first..w.last];
        let tallest = pages
            .iter()
            .map(|p| u32::from(self.pages[p.index()].height))
            .max()
            .unwrap_or(0);
        // Most windows fail here, from the index alone: the tallest page
        // fits in no other slab's largest free run (found without the list
        // of heights below, which this case never needs).
        if !self.free_rows.any_at_least_except(tallest, w.slab) {
            return false;
        }
        self.free_rows.runs_except(w.slab, room);
        heights.clear();
        heights.extend(
            pages
                .iter()
                .map(|p| u32::from(self.pages[p.index()].height)),
        );
        heights.sort_unstable_by(|a, b| b.cmp(a));
        for &h in heights.iter() {
            let at = room.partition_point(|&r| r < h);
            if at == room.len() {
                return false;
            }
            room[at] -= h;
            room.sort_unstable();
        }
        true
    }

    /// Moves `page` whole to free rows `y ..` of `slab`: a division there,
    /// then a move per surface (same columns, new rows).
    fn move_page(&mut self, page: PageId, slab: SlabId, y: u32) {
        let (old_slab, height) = {
            let p = &self.pages[page.index()];
            (p.slab, p.height)
        };
        self.unlink_from_slab(old_slab, page);
        self.link_into_slab(slab, page, y);
        self.pages[page.index()].slab = slab;
        self.pages[page.index()].y = y;
        self.counters.divisions += 1;
        self.changes.push(Change::Divided(Division {
            slab: slab.0,
            y,
            height,
        }));
        for i in 0..self.pages[page.index()].entries.len() {
            let e = self.pages[page.index()].entries[i];
            let s = self.slots[e.slot.index()]
                .as_mut()
                .expect("entries name live slots");
            let from = s.placement();
            s.y = y;
            let area = s.area();
            let key = s.key.clone();
            self.counters.moves += 1;
            self.counters.moved_texels += area;
            self.moved_this_frame += area;
            self.changes.push(Change::Moved {
                key,
                from,
                to: Placement { y, ..from },
            });
        }
        self.refresh_free_rows(slab);
    }
}
