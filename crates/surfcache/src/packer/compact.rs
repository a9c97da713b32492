//! In-page compaction (the article's "garbage collection" of gaps).
//!
//! A page whose gaps are each too narrow for a new surface but add up to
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

use super::ids::{ClassId, PageId};
use super::order::Order;
use super::{Change, Packer, Placement};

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
        for page in list.iter(&self.pages, Order::Class).take(take) {
            let p = &self.pages[page.index()];
            if p.last > self.frame_start {
                continue; // something in it is in use this frame
            }
            let (mut used, mut cost) = (0u32, 0u64);
            for e in &p.entries {
                if u32::from(e.x) != used {
                    let s = self.slot(e.slot);
                    cost += u64::from(s.width) * u64::from(s.height);
                }
                used += u32::from(e.width);
            }
            if u32::from(self.width) - used >= u32::from(width) && cost <= budget {
                chosen = Some((page, cost));
                break;
            }
        }
        let (page, cost) = chosen?;
        self.moved_this_frame += cost;
        self.counters.moved_texels += cost;
        let y = self.pages[page.index()].y;
        let mut x = 0u16;
        for i in 0..self.pages[page.index()].entries.len() {
            let e = self.pages[page.index()].entries[i];
            if e.x != x {
                let s = self.slots[e.slot.index()]
                    .as_mut()
                    .expect("entries name live slots");
                let from = s.placement(y);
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
