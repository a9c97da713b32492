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
use super::{Entry, Packer, Page};
use crate::config::Policy;

/// One item of a scan: a surface along `x` in a page, or a page along `y`
/// in a slab. The scan copies them into a flat array first, so that its
/// inner loop reads one sequential array and nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Item {
    /// First coordinate.
    pub(crate) start: u32,
    /// One past the last.
    pub(crate) end: u32,
    /// MRU stamp (for a page, the newest of its surfaces).
    pub(crate) stamp: u64,
    /// Area, for [`Policy::AreaWeighted`].
    pub(crate) area: u32,
}

/// The items of a scan and the axis they lie on.
pub(crate) struct Axis<'a> {
    pub(crate) items: &'a [Item],
    /// The axis runs from `origin` to `limit`.
    pub(crate) origin: u32,
    /// See `origin`.
    pub(crate) limit: u32,
}

/// Copies the surfaces of a page into `out`.
fn surfaces_of(entries: &[Entry], out: &mut Vec<Item>) {
    out.clear();
    out.extend(entries.iter().map(|e| Item {
        start: u32::from(e.x),
        end: e.end(),
        stamp: e.mru,
        area: u32::from(e.width) * u32::from(e.height),
    }));
}

/// Copies the pages of a slab into `out`.
fn pages_of(ids: &[PageId], pages: &[Page], out: &mut Vec<Item>) {
    out.clear();
    out.extend(ids.iter().map(|id| {
        let p = &pages[id.index()];
        Item {
            start: p.y,
            end: p.y + u32::from(p.height),
            stamp: p.last,
            area: u32::from(p.height),
        }
    }));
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
/// runs of items none of which is stamped after `frame_start` or at or
/// after `bound` (a run must be older than one already found elsewhere:
/// items that young end the windows at once, which prunes most of a scan).
///
/// Two pointers: for each first member `i` the window grows to the shortest
/// run reaching `need` (a run reaches from the end of the item before it to
/// the start of the one after it), then `i` moves on. The window's aggregate
/// is kept incrementally (a monotone queue for the newest stamp, running
/// sums for the others), so the scan is O(items) whatever the sizes.
/// `queue` is scratch.
pub(crate) fn best_run(
    axis: &Axis<'_>,
    need: u32,
    frame_start: u64,
    bound: u64,
    now: u64,
    policy: Policy,
    queue: &mut Vec<usize>,
) -> Option<Run> {
    // An item stamped after `young` is pinned, or too young to win.
    let young = frame_start.min(bound.checked_sub(1)?);
    match policy {
        Policy::Newest => {
            // The default and the hot path of a miss: the queue lives in one
            // slice sized once, so the loop neither grows nor shrinks it.
            queue.clear();
            queue.resize(axis.items.len(), 0);
            let newest = Newest {
                queue,
                head: 0,
                tail: 0,
            };
            scan(axis, need, young, newest)
        }
        Policy::SumOfAges | Policy::AreaWeighted => {
            let sums = Sums {
                now: u128::from(now),
                weighted: policy == Policy::AreaWeighted,
                age: 0,
                weighted_age: 0,
                area: 0,
            };
            scan(axis, need, young, sums)
        }
    }
}

/// What a policy keeps of the window `i..j` as members join at its right
/// and leave at its left, and the cost it makes of them.
trait Aggregate {
    fn clear(&mut self);
    fn push(&mut self, items: &[Item], j: usize);
    /// Drops `i`, the window's first member.
    fn pop(&mut self, items: &[Item], i: usize);
    fn cost(&self, items: &[Item]) -> u128;
}

/// [`Policy::Newest`]: the window's newest stamp, from a queue of falling
/// stamps (`queue[head..tail]`, indices of the items).
struct Newest<'q> {
    queue: &'q mut [usize],
    head: usize,
    tail: usize,
}

impl Aggregate for Newest<'_> {
    fn clear(&mut self) {
        (self.head, self.tail) = (0, 0);
    }

    fn push(&mut self, items: &[Item], j: usize) {
        let stamp = items[j].stamp;
        while self.tail > self.head && items[self.queue[self.tail - 1]].stamp <= stamp {
            self.tail -= 1;
        }
        self.queue[self.tail] = j;
        self.tail += 1;
    }

    fn pop(&mut self, _: &[Item], i: usize) {
        if self.head < self.tail && self.queue[self.head] == i {
            self.head += 1;
        }
    }

    fn cost(&self, items: &[Item]) -> u128 {
        u128::from(items[self.queue[self.head]].stamp)
    }
}

/// [`Policy::SumOfAges`] and [`Policy::AreaWeighted`]: running sums of the
/// members' ages (weighted by area for the latter); older scores lower.
struct Sums {
    now: u128,
    weighted: bool,
    age: u128,
    weighted_age: u128,
    area: u128,
}

impl Sums {
    fn add(&mut self, item: &Item, joins: bool) {
        let age = self.now - u128::from(item.stamp);
        let area = u128::from(item.area);
        if joins {
            self.age += age;
            if self.weighted {
                self.weighted_age += age * area;
                self.area += area;
            }
        } else {
            self.age -= age;
            if self.weighted {
                self.weighted_age -= age * area;
                self.area -= area;
            }
        }
    }
}

impl Aggregate for Sums {
    fn clear(&mut self) {
        (self.age, self.weighted_age, self.area) = (0, 0, 0);
    }

    fn push(&mut self, items: &[Item], j: usize) {
        self.add(&items[j], true);
    }

    fn pop(&mut self, items: &[Item], i: usize) {
        self.add(&items[i], false);
    }

    fn cost(&self, _: &[Item]) -> u128 {
        if self.weighted {
            u128::MAX - self.weighted_age / self.area.max(1)
        } else {
            u128::MAX - self.age
        }
    }
}

/// The two-pointer scan of [`best_run`] for one policy's aggregate.
fn scan(axis: &Axis<'_>, need: u32, young: u64, mut window: impl Aggregate) -> Option<Run> {
    let items = axis.items;
    let n = items.len();
    let left_of = |i: usize| {
        if i == 0 {
            axis.origin
        } else {
            items[i - 1].end
        }
    };
    let right_of = |j: usize| items.get(j + 1).map_or(axis.limit, |r| r.start);
    // Window members are i..j (j exclusive).
    let (mut i, mut j) = (0usize, 0usize);
    let mut best: Option<Run> = None;
    while i < n {
        if items[i].stamp > young {
            i += 1;
            j = i;
            window.clear();
            continue;
        }
        let left = left_of(i);
        while j < n && items[j].stamp <= young && (j == i || right_of(j - 1) - left < need) {
            window.push(items, j);
            j += 1;
        }
        if j == i || right_of(j - 1) - left < need {
            if j == n {
                break; // later starts only narrow the runs
            }
            // j is pinned: no run starting before it reaches far enough.
            i = j + 1;
            j = i;
            window.clear();
            continue;
        }
        let cost = window.cost(items);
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
        window.pop(items, i);
        i += 1;
    }
    best
}

/// What a miss evicts.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Victim {
    /// A run of surfaces in a page of the class, and its newest stamp.
    Run { page: PageId, run: Run, newest: u64 },
    /// A run of pages in a slab, taken back for a new page.
    Rows { slab: SlabId, run: Run },
}

impl<K: Hash + Eq + Clone> Packer<K> {
    /// The best run for a surface `width` wide among the candidate pages of
    /// `class`, and its newest member's stamp; no search where the class's
    /// memo of refusals (`run_refused`) already says there is none.
    pub(crate) fn find_run(&mut self, class: ClassId, width: u16) -> Option<(PageId, Run, u64)> {
        let state = (self.frame, self.classes[class.index()].version);
        if self.classes[class.index()]
            .run_refused
            .refuses(state, width)
        {
            // Debug builds search anyway ([`memo`](super::memo)).
            debug_assert!(
                self.search_run(class, width).is_none(),
                "class {} refused a run, yet has one {width} wide",
                class.index()
            );
            return None;
        }
        let found = self.search_run(class, width);
        if found.is_none() {
            self.classes[class.index()].run_refused.record(state, width);
        }
        found
    }

    /// [`Packer::find_run`]'s search.
    fn search_run(&mut self, class: ClassId, width: u16) -> Option<(PageId, Run, u64)> {
        let mut candidates = std::mem::take(&mut self.scratch.candidates);
        candidates.clear();
        let list = self.classes[class.index()].pages;
        let take = self.candidate_pages();
        // Each candidate with the bound of its oldest stamp; a page whose
        // bound is younger than the frame's start holds nothing old enough
        // to be evicted, and is left out at once.
        for page in list.iter(&self.links, Order::Class).take(take) {
            let oldest = self.pages[page.index()].oldest;
            if oldest <= self.frame_start {
                candidates.push((oldest, page));
            }
        }
        if self.policy == Policy::Newest {
            // Oldest first: the first pages read hold the oldest runs, and
            // the bound they set skips the rest unread. The choice is the
            // same in any order (stamps are unique, and a tie of equal runs
            // goes to the lower page).
            candidates.sort_unstable();
        }
        let mut best: Option<(PageId, Run)> = None;
        let mut queue = std::mem::take(&mut self.scratch.queue);
        let mut items = std::mem::take(&mut self.scratch.items);
        for &(oldest, page) in &candidates {
            // Nothing in the page is old enough to win.
            let bound = match (self.policy, best) {
                (Policy::Newest, Some((_, b))) => b.cost as u64,
                _ => u64::MAX,
            };
            if oldest >= bound {
                continue;
            }
            surfaces_of(&self.pages[page.index()].entries, &mut items);
            self.pages[page.index()].oldest =
                items.iter().map(|i| i.stamp).min().unwrap_or(u64::MAX);
            let axis = Axis {
                items: &items,
                origin: 0,
                limit: u32::from(self.width),
            };
            // Under `Newest` a run elsewhere must be older than the best so
            // far (`bound`, above).
            let found = best_run(
                &axis,
                u32::from(width),
                self.frame_start,
                bound,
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
        self.scratch.candidates = candidates;
        self.scratch.queue = queue;
        self.scratch.items = items;
        let (page, run) = best?;
        let entries = &self.pages[page.index()].entries;
        let newest = entries[run.first..=run.last]
            .iter()
            .map(|e| e.mru)
            .max()
            .unwrap_or(0);
        Some((page, run, newest))
    }

    /// The best run of pages at least `rows` tall in the slabs of the pages
    /// touched least recently, by the newest stamp it holds, which must be
    /// below `bound`; without a bound (`u64::MAX`), no search where the memo
    /// of refusals (`rows_refused`) already says there is none.
    pub(crate) fn find_rows(&mut self, rows: u32, bound: u64) -> Option<(SlabId, Run)> {
        if bound != u64::MAX {
            return self.search_rows(rows, bound);
        }
        let state = (self.frame, self.rows_version);
        if self.rows_refused.refuses(state, rows) {
            // Debug builds search anyway ([`memo`](super::memo)).
            debug_assert!(
                self.search_rows(rows, bound).is_none(),
                "the rows search refused, yet finds {rows} rows"
            );
            return None;
        }
        let found = self.search_rows(rows, bound);
        if found.is_none() {
            self.rows_refused.record(state, rows);
        }
        found
    }

    /// [`Packer::find_rows`]'s search.
    fn search_rows(&mut self, rows: u32, bound: u64) -> Option<(SlabId, Run)> {
        // The slabs of the oldest pages that could be in a winning run (a
        // page as young as `bound` cannot), from a bounded walk of the order;
        // it ends once every slab of the cache is a candidate.
        let walk = self.candidate_slabs().saturating_mul(4);
        let take = self.candidate_slabs().min(self.slabs.len());
        let mut slabs = std::mem::take(&mut self.scratch.slab_candidates);
        slabs.clear();
        self.searches += 1;
        for (i, page) in self.all_pages.iter(&self.links, Order::All).enumerate() {
            if i == walk {
                break;
            }
            let p = &self.pages[page.index()];
            if p.moved_at >= bound || p.moved_at > self.frame_start {
                // Every page from here on was used at or after `moved_at`:
                // none is old enough (or it is pinned). Debug builds walk
                // on and check it.
                debug_assert!(
                    self.all_pages
                        .iter(&self.links, Order::All)
                        .skip(i)
                        .take(walk - i)
                        .map(|q| self.pages[q.index()].last)
                        .all(|last| last >= bound || last > self.frame_start),
                    "a page after the walk's stop could hold rows to take back"
                );
                break;
            }
            let seen = &mut self.slabs[p.slab.index()].seen;
            if p.last >= bound || p.last > self.frame_start || *seen == self.searches {
                continue;
            }
            *seen = self.searches;
            slabs.push(p.slab);
            if slabs.len() >= take {
                break;
            }
        }
        let mut queue = std::mem::take(&mut self.scratch.queue);
        let mut best: Option<(SlabId, Run)> = None;
        let mut items = std::mem::take(&mut self.scratch.items);
        for &slab in &slabs {
            let s = &self.slabs[slab.index()];
            pages_of(&s.pages, &self.pages, &mut items);
            let axis = Axis {
                items: &items,
                origin: s.y,
                limit: s.y + s.rows,
            };
            let bound = best.map_or(bound, |(_, b)| b.cost as u64);
            let found = best_run(
                &axis,
                rows,
                self.frame_start,
                bound,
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
        self.scratch.queue = queue;
        self.scratch.items = items;
        self.scratch.slab_candidates = slabs;
        best
    }

    /// The victim for a surface `width` wide in `class`: the class's best
    /// run, unless rows of the whole cache hold only older surfaces.
    pub(crate) fn choose_victim(&mut self, class: ClassId, width: u16) -> Option<Victim> {
        let run = self.find_run(class, width);
        let rows = if self.lazy {
            let bound = run.map_or(u64::MAX, |(_, _, newest)| newest);
            self.find_rows(u32::from(self.classes[class.index()].height), bound)
        } else {
            None
        };
        match (run, rows) {
            (Some((_, _, newest)), Some((slab, rows))) if rows.cost < u128::from(newest) => {
                Some(Victim::Rows { slab, run: rows })
            }
            (Some((page, run, newest)), _) => Some(Victim::Run { page, run, newest }),
            (None, Some((slab, run))) => Some(Victim::Rows { slab, run }),
            (None, None) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The run search as the article states it, by brute force: every
    /// shortest run of unpinned neighbours (per first member) at least
    /// `need` long, its cost computed from scratch.
    fn reference(
        axis: &Axis<'_>,
        need: u32,
        frame_start: u64,
        now: u64,
        policy: Policy,
    ) -> Option<Run> {
        let items = axis.items;
        let n = items.len();
        let now = u128::from(now);
        let mut best: Option<Run> = None;
        for i in 0..n {
            let left = if i == 0 {
                axis.origin
            } else {
                items[i - 1].end
            };
            for j in i..n {
                if items[j].stamp > frame_start {
                    break;
                }
                let right = if j + 1 < n {
                    items[j + 1].start
                } else {
                    axis.limit
                };
                if right - left < need {
                    continue;
                }
                let members = &items[i..=j];
                let cost = match policy {
                    Policy::Newest => members.iter().map(|m| u128::from(m.stamp)).max().unwrap(),
                    Policy::SumOfAges => {
                        u128::MAX
                            - members
                                .iter()
                                .map(|m| now - u128::from(m.stamp))
                                .sum::<u128>()
                    }
                    Policy::AreaWeighted => {
                        let (mut w, mut a) = (0u128, 0u128);
                        for m in members {
                            w += (now - u128::from(m.stamp)) * u128::from(m.area);
                            a += u128::from(m.area);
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
                items.push(Item { start: at + gap, end: at + gap + len, stamp, area: len });
                at += gap + len;
            }
            let axis = Axis { items: &items, origin: 0, limit: 256 };
            let mut queue = Vec::new();
            let fast = best_run(&axis, need, frame_start, u64::MAX, 60, policy, &mut queue);
            prop_assert_eq!(fast, reference(&axis, need, frame_start, 60, policy));
            // A bound prunes exactly the runs holding a stamp at or above it.
            let bounded = best_run(&axis, need, frame_start, 30, 60, policy, &mut queue);
            prop_assert_eq!(bounded, reference(&axis, need, frame_start.min(29), 60, policy));
        }
    }
}
