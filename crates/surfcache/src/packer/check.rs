//! The invariant checker: recounts everything from the slabs and pages and
//! compares it with the indexes, orders and statistics. It runs after every
//! mutation with the `checks` feature (tests, fuzzing) and on demand through
//! `check_invariants`. Cost: O(surfaces + pages × page width).

use std::hash::Hash;

use super::gaps::widest_gap;
use super::ids::{ClassId, PageId, SlabId};
use super::order::Order;
use super::{Entry, Packer, Slot};
use crate::stats::Stats;

impl<K: Hash + Eq + Clone> Packer<K> {
    /// Every invariant, one step after another: the slabs, each page and
    /// its entries (recounting the statistics), the slots, the pending
    /// relinks, the free pages, the orders, and each class.
    pub(crate) fn check_invariants(&self) -> Result<(), String> {
        self.check_slabs()?;
        let (live, recount) = self.recount_pages()?;
        self.check_slot_counts(live)?;
        self.check_touches()?;
        for p in &self.free_pages {
            if self.pages[p.index()].alive {
                return Err(format!("free page {} is alive", p.index()));
            }
        }
        let alive = self.pages.iter().filter(|p| p.alive).count();
        self.check_order(None, alive)?;
        self.check_classes(&recount)
    }

    /// Checks every page of every slab ([`Packer::check_page`]); the live
    /// surfaces in all, and per class the statistics recounted.
    fn recount_pages(&self) -> Result<(usize, Vec<Stats>), String> {
        let mut live = 0usize;
        let mut recount = vec![Stats::default(); self.classes.len()];
        for (si, slab) in self.slabs.iter().enumerate() {
            for &page in &slab.pages {
                live += self.check_page(si, page, &mut recount)?;
            }
        }
        Ok((live, recount))
    }

    /// Page `page` of slab `si`: its height is its class's, its entries are
    /// sorted, inside it and agree with their slots, and its widest gap is
    /// recorded and indexed. Adds what it holds to its class's `recount`;
    /// returns its number of surfaces.
    fn check_page(&self, si: usize, page: PageId, recount: &mut [Stats]) -> Result<usize, String> {
        let w = u32::from(self.width);
        let p = &self.pages[page.index()];
        let pi = page.index();
        let c = &self.classes[p.class.index()];
        if p.height != c.height {
            return Err(format!(
                "page {pi} is {} tall in a class of {}",
                p.height, c.height
            ));
        }
        if self.lazy && p.entries.is_empty() {
            return Err(format!(
                "page {pi} of slab {si} is empty but keeps its rows"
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
            let s = self.check_entry(page, ei, e)?;
            let st = &mut recount[p.class.index()];
            st.live_surfaces += 1;
            st.used_texels += s.area();
            st.waste_texels += u64::from(p.height - s.height) * u64::from(s.width);
        }
        let texels: u64 = p.entries.iter().map(Entry::area).sum();
        if p.texels != texels {
            return Err(format!(
                "page {pi} records {} texels of surfaces but holds {texels}",
                p.texels
            ));
        }
        let gap = widest_gap(&p.entries, self.width);
        if p.max_gap != gap {
            return Err(format!(
                "page {pi} records widest gap {} but has {gap}",
                p.max_gap
            ));
        }
        if !c.gaps.holds(page, p.bucket_pos, gap) {
            return Err(format!("page {pi} is not where the gap index says"));
        }
        let st = &mut recount[p.class.index()];
        st.pages += 1;
        st.cache_texels += u64::from(p.height) * u64::from(w);
        Ok(p.entries.len())
    }

    /// Entry `ei` of page `page`, `e`: its slot is live and agrees with it,
    /// fits the page, is found by the lookup, and its stamp lies within the
    /// page's bounds. Returns the slot.
    fn check_entry(&self, page: PageId, ei: usize, e: &Entry) -> Result<&Slot<K>, String> {
        let p = &self.pages[page.index()];
        let pi = page.index();
        let Some(s) = self.slots.get(e.slot.index()).and_then(Option::as_ref) else {
            return Err(format!("page {pi} entry {ei} names a free slot"));
        };
        if s.page != page
            || s.x != e.x
            || s.width != e.width
            || s.height != e.height
            || usize::from(s.pos) != ei
        {
            return Err(format!("page {pi} entry {ei} disagrees with its slot"));
        }
        if s.height == 0 || s.height > p.height {
            return Err(format!(
                "page {pi} of height {} holds a surface {} tall",
                p.height, s.height
            ));
        }
        if self.lookup.get(&s.key) != Some(&e.slot) {
            return Err(format!("page {pi} entry {ei}: lookup does not find it"));
        }
        if e.mru > self.access_count || e.mru > p.last {
            return Err(format!(
                "page {pi} entry {ei}: stamp {} after the page's {} or the count {}",
                e.mru, p.last, self.access_count
            ));
        }
        if s.y != p.y {
            return Err(format!(
                "page {pi} entry {ei}: its slot says row {}, the page {}",
                s.y, p.y
            ));
        }
        if e.mru < p.oldest {
            return Err(format!(
                "page {pi} entry {ei}: stamp {} older than the page's bound {}",
                e.mru, p.oldest
            ));
        }
        Ok(s)
    }

    /// The pages' `live` surfaces are the lookup's, and the slots are those
    /// live ones and the free ones.
    fn check_slot_counts(&self, live: usize) -> Result<(), String> {
        if live != self.lookup.len() {
            return Err(format!(
                "pages hold {live} surfaces, lookup {}",
                self.lookup.len()
            ));
        }
        let live_slots = self.slots.iter().filter(|s| s.is_some()).count();
        if live_slots != live || self.slots.len() - live_slots != self.free_slots.len() {
            return Err(format!(
                "{live_slots} live slots and {} free for {live} surfaces",
                self.free_slots.len()
            ));
        }
        Ok(())
    }

    /// Each class: its gap index, its statistics against the `recount`,
    /// and its order of pages.
    fn check_classes(&self, recount: &[Stats]) -> Result<(), String> {
        for (ci, c) in self.classes.iter().enumerate() {
            if !c.gaps.bits_agree() {
                return Err(format!(
                    "class {ci}: a gap bucket's bit (or a node of the gap tree) disagrees"
                ));
            }
            for (g, page) in c.gaps.indexed() {
                let p = &self.pages[page.index()];
                if !p.alive || p.class.index() != ci || p.max_gap != g {
                    return Err(format!(
                        "class {ci}'s gap index holds page {} with gap {g}",
                        page.index()
                    ));
                }
            }
            let r = &recount[ci];
            let st = &c.stats;
            let free = r.cache_texels - r.used_texels - r.waste_texels;
            if st.live_surfaces != r.live_surfaces
                || st.used_texels != r.used_texels
                || st.waste_texels != r.waste_texels
                || st.free_texels != free
                || st.pages != r.pages
                || st.cache_texels != r.cache_texels
            {
                return Err(format!(
                    "class {ci}: statistics {st:?} differ from the recount {r:?}"
                ));
            }
            self.check_order(Some(ClassId::new(ci)), r.pages as usize)?;
        }
        Ok(())
    }

    /// The pages whose relinks wait: live, each once, touched in the
    /// current frame (without frames a hit relinks at once).
    fn check_touches(&self) -> Result<(), String> {
        let mut seen = vec![false; self.pages.len()];
        for page in &self.touched {
            let Some(p) = self.pages.get(page.index()) else {
                return Err(format!("touched page {} does not exist", page.index()));
            };
            if !p.alive || p.frame != self.frame || self.frame_start == u64::MAX {
                return Err(format!(
                    "touched page {} is not live this frame",
                    page.index()
                ));
            }
            if std::mem::replace(&mut seen[page.index()], true) {
                return Err(format!("page {} is noted twice", page.index()));
            }
        }
        Ok(())
    }

    /// Slabs tile the arena; their pages are sorted, inside, apart; free
    /// rows and the index of them agree.
    fn check_slabs(&self) -> Result<(), String> {
        let mut y = 0u32;
        let mut free = 0u64;
        let mut in_slabs = 0usize;
        for (si, slab) in self.slabs.iter().enumerate() {
            if slab.y != y || self.slab_list.get(si) != Some(&slab.view(SlabId::new(si))) {
                return Err(format!("slab {si} starts at row {} not {y}", slab.y));
            }
            y += slab.rows;
            let mut end = slab.y;
            for &page in &slab.pages {
                let p = &self.pages[page.index()];
                if !p.alive || p.slab.index() != si {
                    return Err(format!(
                        "slab {si} lists page {} of another slab",
                        page.index()
                    ));
                }
                if p.y < end || p.y + u32::from(p.height) > slab.y + slab.rows {
                    return Err(format!(
                        "page {} (rows {}+{}) overlaps or leaves slab {si}",
                        page.index(),
                        p.y,
                        p.height
                    ));
                }
                end = p.y + u32::from(p.height);
                in_slabs += 1;
            }
            let max = slab
                .free_runs(&self.pages)
                .map(|(_, n)| n)
                .max()
                .unwrap_or(0);
            free += slab
                .free_runs(&self.pages)
                .map(|(_, n)| u64::from(n))
                .sum::<u64>();
            if self.lazy && (slab.max_free != max || !self.free_rows.holds(SlabId::new(si), slab)) {
                return Err(format!(
                    "slab {si}: largest free run {max}, index says {}",
                    slab.max_free
                ));
            }
        }
        if y != self.rows {
            return Err(format!("slabs cover {y} rows of {}", self.rows));
        }
        if free * u64::from(self.width) != self.free_row_texels {
            return Err(format!(
                "free rows hold {} texels, the count says {}",
                free * u64::from(self.width),
                self.free_row_texels
            ));
        }
        let alive = self.pages.iter().filter(|p| p.alive).count();
        if in_slabs != alive {
            return Err(format!("{alive} live pages, {in_slabs} in slabs"));
        }
        Ok(())
    }

    /// The page order of `class` (or of all pages) holds each of its
    /// `expected` pages once, linked both ways.
    fn check_order(&self, class: Option<ClassId>, expected: usize) -> Result<(), String> {
        let (list, order) = match class {
            Some(c) => (self.classes[c.index()].pages, Order::Class),
            None => (self.all_pages, Order::All),
        };
        let mut seen = 0usize;
        let mut prev = PageId::NONE;
        let mut moved_at = 0u64;
        for page in list.iter(&self.links, order).take(expected + 1) {
            let p = &self.pages[page.index()];
            // The walks stop at the first page moved as late as what they
            // seek: the stamps must rise along the order and bound the page's.
            if p.moved_at < moved_at || p.moved_at > p.last {
                return Err(format!(
                    "{order:?} order of {class:?}: page {} moved at {} after one at {moved_at}, last used {}",
                    page.index(),
                    p.moved_at,
                    p.last
                ));
            }
            moved_at = p.moved_at;
            if !p.alive
                || class.is_some_and(|c| p.class != c)
                || self.links[page.index()][order as usize].prev != prev
            {
                return Err(format!(
                    "{order:?} order of {class:?} is broken at page {}",
                    page.index()
                ));
            }
            prev = page;
            seen += 1;
        }
        if seen != expected || list.len as usize != expected || list.tail != prev {
            return Err(format!(
                "{order:?} order of {class:?} holds {seen} pages (length {}), expected {expected}",
                list.len
            ));
        }
        Ok(())
    }
}
