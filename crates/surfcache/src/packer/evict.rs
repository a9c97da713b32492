//! Where a miss chooses what to evict.
//!
//! When a surface of `w × h` finds no gap in its class, no free rows and
//! nothing to compact, two kinds of victim compete:
//!
//! - a **run** (the article's best fit): in a page of the surface's class,
//!   a shortest run of neighbouring surfaces, with the gaps between and
//!   beside them, at least `w` wide, none used this frame. Runs are scored by
//!   the [`Policy`]; the candidates are the class's pages touched least
//!   recently (`search_pages` of them, or all with `search_depth: None`).
//! - **rows** (a slab taken back): in a slab, a shortest run of neighbouring
//!   pages, with the free rows between and beside them, at least `H` rows
//!   tall (the class's height), none touched this frame. The candidates are
//!   the slabs of the pages touched least recently in the whole cache.
//!
//! Both are the same search — a window over items sorted along one axis
//! (surfaces along `x` in a page, pages along `y` in a slab) — written once
//! in [`best_run`]. The rows win when everything they hold is older than the
//! best run's newest surface: one LRU decision across classes, so memory
//! follows demand instead of a fixed quota per class. A run evicts about
//! `w × H` texels, rows evict up to a slab; the rest of the rows taken back
//! stay free for the next misses of any class.
//!
//! Cost: O(entries) per candidate page and O(pages) per candidate slab, a
//! bounded number of each: flat in the size of the cache.

use std::hash::Hash;

use super::ids::{ClassId, PageId, SlabId};
use super::order::Order;
use super::{Entry, Packer, Page, Slot};
use crate::config::Policy;

/// Items sorted along one axis, for [`best_run`].
pub(crate) trait Items {
    /// Number of items.
    fn count(&self) -> usize;
    /// First coordinate of item `i`.
    fn start(&self, i: usize) -> u32;
    /// One past its last coordinate.
    fn end(&self, i: usize) -> u32;
    /// Its MRU stamp (the newest of what it holds).
    fn stamp(&self, i: usize) -> u64;
    /// Its area, for [`Policy::AreaWeighted`].
    fn area(&self, i: usize) -> u128;
    /// The axis runs from `origin` to `limit`.
    fn origin(&self) -> u32;
    /// See [`Items::origin`].
    fn limit(&self) -> u32;
}

/// The surfaces of a page, along `x`.
pub(crate) struct Surfaces<'a, K> {
    pub(crate) entries: &'a [Entry],
    pub(crate) slots: &'a [Option<Slot<K>>],
    pub(crate) width: u16,
}

impl<K> Surfaces<'_, K> {
    fn slot(&self, i: usize) -> &Slot<K> {
        self.slots[self.entries[i].slot.index()]
            .as_ref()
            .expect("page entries name live slots")
    }
}

impl<K> Items for Surfaces<'_, K> {
    fn count(&self) -> usize {
        self.entries.len()
    }
    fn start(&self, i: usize) -> u32 {
        u32::from(self.entries[i].x)
    }
    fn end(&self, i: usize) -> u32 {
        self.entries[i].end()
    }
    fn stamp(&self, i: usize) -> u64 {
        self.slot(i).mru
    }
    fn area(&self, i: usize) -> u128 {
        let s = self.slot(i);
        u128::from(s.width) * u128::from(s.height)
    }
    fn origin(&self) -> u32 {
        0
    }
    fn limit(&self) -> u32 {
        u32::from(self.width)
    }
}

/// The pages of a slab, along `y`.
pub(crate) struct SlabPages<'a> {
    pub(crate) ids: &'a [PageId],
    pub(crate) pages: &'a [Page],
    pub(crate) y: u32,
    pub(crate) rows: u32,
}

impl Items for SlabPages<'_> {
    fn count(&self) -> usize {
        self.ids.len()
    }
    fn start(&self, i: usize) -> u32 {
        self.pages[self.ids[i].index()].y
    }
    fn end(&self, i: usize) -> u32 {
        let p = &self.pages[self.ids[i].index()];
        p.y + u32::from(p.height)
    }
    fn stamp(&self, i: usize) -> u64 {
        self.pages[self.ids[i].index()].last
    }
    fn area(&self, i: usize) -> u128 {
        u128::from(self.pages[self.ids[i].index()].height)
    }
    fn origin(&self) -> u32 {
        self.y
    }
    fn limit(&self) -> u32 {
        self.y + self.rows
    }
}

/// A run of items chosen for eviction: items `first..=last`, spanning
/// `start .. start + span` (the free space beside them included).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Run {
    pub(crate) first: usize,
    pub(crate) last: usize,
    pub(crate) start: u32,
    pub(crate) span: u32,
    /// The policy's score: lower is evicted first.
    pub(crate) cost: u128,
}

impl Run {
    fn better_than(&self, other: &Run) -> bool {
        (self.cost, self.span, self.last - self.first)
            < (other.cost, other.span, other.last - other.first)
    }
}

/// The best run of `items` at least `need` long, by `policy`, among the
/// runs of items none of which is stamped after `frame_start`.
///
/// Two pointers: for each first member `i` the window grows to the shortest
/// run reaching `need` (a run reaches from the end of the item before it to
/// the start of the one after it), then `i` moves on. The window's aggregate
/// is kept incrementally (a monotone queue for the newest stamp, running
/// sums for the others), so the scan is O(items) whatever the sizes.
/// `queue` is scratch.
pub(crate) fn best_run(
    items: &impl Items,
    need: u32,
    frame_start: u64,
    now: u64,
    policy: Policy,
    queue: &mut Vec<usize>,
) -> Option<Run> {
    let n = items.count();
    let now = u128::from(now);
    let pinned = |i: usize| items.stamp(i) > frame_start;
    let left_of = |i: usize| {
        if i == 0 {
            items.origin()
        } else {
            items.end(i - 1)
        }
    };
    let right_of = |j: usize| {
        if j + 1 < n {
            items.start(j + 1)
        } else {
            items.limit()
        }
    };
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
        while (j == i || right_of(j - 1) - left < need) && j < n && !pinned(j) {
            if summed {
                let age = now - u128::from(items.stamp(j));
                sum_age += age;
                if weighted {
                    let a = items.area(j);
                    sum_weighted += age * a;
                    sum_area += a;
                }
            } else {
                // The newest stamp of the window: a queue of falling stamps.
                while queue.len() > head && items.stamp(queue[queue.len() - 1]) <= items.stamp(j) {
                    queue.pop();
                }
                queue.push(j);
            }
            j += 1;
        }
        if j == i || right_of(j - 1) - left < need {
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
            Policy::Newest => u128::from(items.stamp(queue[head])),
            Policy::SumOfAges => u128::MAX - sum_age,
            Policy::AreaWeighted => u128::MAX - sum_weighted / sum_area.max(1),
        };
        // Most windows lose on cost alone: build a run only for the rest.
        if best.is_none_or(|b| cost <= b.cost) {
            let run = Run {
                first: i,
                last: j - 1,
                start: left,
                span: right_of(j - 1) - left,
                cost,
            };
            if best.is_none_or(|b| run.better_than(&b)) {
                best = Some(run);
            }
        }
        // Drop i from the window.
        if summed {
            let age = now - u128::from(items.stamp(i));
            sum_age -= age;
            if weighted {
                let a = items.area(i);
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

/// What a miss evicts.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Victim {
    /// A run of surfaces in a page of the class.
    Run { page: PageId, run: Run },
    /// A run of pages in a slab, taken back for a new page.
    Rows { slab: SlabId, run: Run },
}

impl<K: Hash + Eq + Clone> Packer<K> {
    /// The best run for a surface `width` wide among the candidate pages of
    /// `class`, and its newest member's stamp.
    pub(crate) fn find_run(&mut self, class: ClassId, width: u16) -> Option<(PageId, Run, u64)> {
        let mut candidates = std::mem::take(&mut self.candidates);
        candidates.clear();
        let list = self.classes[class.index()].pages;
        let take = match self.search_depth {
            None => usize::MAX,
            Some(depth) => self.search_pages + depth,
        };
        candidates.extend(list.iter(&self.pages, Order::Class).take(take));
        let mut best: Option<(PageId, Run)> = None;
        let mut queue = std::mem::take(&mut self.queue);
        for &page in &candidates {
            let items = Surfaces {
                entries: &self.pages[page.index()].entries,
                slots: &self.slots,
                width: self.width,
            };
            let found = best_run(
                &items,
                u32::from(width),
                self.frame_start,
                self.access_count,
                self.policy,
                &mut queue,
            );
            if let Some(run) = found
                && best.is_none_or(|(p, b)| run.better_than(&b) || (run == b && page < p))
            {
                best = Some((page, run));
            }
        }
        self.candidates = candidates;
        self.queue = queue;
        let (page, run) = best?;
        let entries = &self.pages[page.index()].entries;
        let newest = entries[run.first..=run.last]
            .iter()
            .map(|e| self.slot(e.slot).mru)
            .max()
            .unwrap_or(0);
        Some((page, run, newest))
    }

    /// The best run of pages at least `rows` tall in the slabs of the pages
    /// touched least recently, by the newest stamp it holds.
    pub(crate) fn find_rows(&mut self, rows: u32) -> Option<(SlabId, Run)> {
        let mut slabs: Vec<SlabId> = Vec::new();
        let take = match self.search_depth {
            None => usize::MAX,
            Some(depth) => self.search_pages + depth,
        };
        for page in self.all_pages.iter(&self.pages, Order::All) {
            let slab = self.pages[page.index()].slab;
            if !slabs.contains(&slab) {
                slabs.push(slab);
                if slabs.len() >= take {
                    break;
                }
            }
        }
        let mut queue = std::mem::take(&mut self.queue);
        let mut best: Option<(SlabId, Run)> = None;
        for slab in slabs {
            let s = &self.slabs[slab.index()];
            let items = SlabPages {
                ids: &s.pages,
                pages: &self.pages,
                y: s.y,
                rows: s.rows,
            };
            let found = best_run(
                &items,
                rows,
                self.frame_start,
                self.access_count,
                Policy::Newest,
                &mut queue,
            );
            if let Some(run) = found
                && best.is_none_or(|(_, b)| run.better_than(&b))
            {
                best = Some((slab, run));
            }
        }
        self.queue = queue;
        best
    }

    /// The victim for a surface `width` wide in `class`: the class's best
    /// run, unless rows of the whole cache hold only older surfaces.
    pub(crate) fn choose_victim(&mut self, class: ClassId, width: u16) -> Option<Victim> {
        let run = self.find_run(class, width);
        let rows = if self.lazy {
            self.find_rows(u32::from(self.classes[class.index()].height))
        } else {
            None
        };
        match (run, rows) {
            (Some((_, _, newest)), Some((slab, rows))) if rows.cost < u128::from(newest) => {
                Some(Victim::Rows { slab, run: rows })
            }
            (Some((page, run, _)), _) => Some(Victim::Run { page, run }),
            (None, Some((slab, run))) => Some(Victim::Rows { slab, run }),
            (None, None) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Items given as `(start, end, stamp)`.
    struct Plain(Vec<(u32, u32, u64)>, u32);

    impl Items for Plain {
        fn count(&self) -> usize {
            self.0.len()
        }
        fn start(&self, i: usize) -> u32 {
            self.0[i].0
        }
        fn end(&self, i: usize) -> u32 {
            self.0[i].1
        }
        fn stamp(&self, i: usize) -> u64 {
            self.0[i].2
        }
        fn area(&self, i: usize) -> u128 {
            u128::from(self.0[i].1 - self.0[i].0)
        }
        fn origin(&self) -> u32 {
            0
        }
        fn limit(&self) -> u32 {
            self.1
        }
    }

    /// The run search as the article states it, by brute force: every
    /// shortest run of unpinned neighbours (per first member) at least
    /// `need` long, its cost computed from scratch.
    fn reference(
        items: &Plain,
        need: u32,
        frame_start: u64,
        now: u64,
        policy: Policy,
    ) -> Option<Run> {
        let n = items.count();
        let mut best: Option<Run> = None;
        for i in 0..n {
            let left = if i == 0 { 0 } else { items.end(i - 1) };
            for j in i..n {
                if items.stamp(j) > frame_start {
                    break;
                }
                let right = if j + 1 < n {
                    items.start(j + 1)
                } else {
                    items.limit()
                };
                if right - left < need {
                    continue;
                }
                let members = i..=j;
                let now = u128::from(now);
                let cost = match policy {
                    Policy::Newest => members.map(|m| u128::from(items.stamp(m))).max().unwrap(),
                    Policy::SumOfAges => {
                        u128::MAX
                            - members
                                .map(|m| now - u128::from(items.stamp(m)))
                                .sum::<u128>()
                    }
                    Policy::AreaWeighted => {
                        let (mut w, mut a) = (0u128, 0u128);
                        for m in members {
                            w += (now - u128::from(items.stamp(m))) * items.area(m);
                            a += items.area(m);
                        }
                        u128::MAX - w / a.max(1)
                    }
                };
                let run = Run {
                    first: i,
                    last: j,
                    start: left,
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

    use proptest::prelude::*;

    proptest! {
        #[test]
        fn incremental_scan_equals_brute_force(
            widths in prop::collection::vec((0u32..20, 1u32..60, 0u64..50), 0..24),
            need in 1u32..300,
            frame_start in 0u64..60,
            policy in prop_oneof![Just(Policy::Newest), Just(Policy::SumOfAges), Just(Policy::AreaWeighted)],
        ) {
            let mut items = Vec::new();
            let mut at = 0;
            for (gap, len, stamp) in widths {
                if at + gap + len > 256 { break; }
                items.push((at + gap, at + gap + len, stamp));
                at += gap + len;
            }
            let items = Plain(items, 256);
            let mut queue = Vec::new();
            let fast = best_run(&items, need, frame_start, 60, policy, &mut queue);
            prop_assert_eq!(fast, reference(&items, need, frame_start, 60, policy));
        }
    }
}
