//! The gap index of a height class: which of its pages has a gap wide
//! enough for a new surface.
//!
//! A page's gaps are implicit: the columns between its entries (sorted by
//! `x`). Each page records its widest gap, and each class keeps
//!
//! - buckets of pages by widest gap, with a bit set of the non-empty
//!   buckets, so the page whose widest gap is the narrowest that still fits
//!   is found in O(W/64) ([`GapChoice::Smallest`]); or
//! - a max-tree over page ids of the widest gaps, so the lowest page id with
//!   a gap that fits is found in O(log pages) ([`GapChoice::First`], the
//!   default).
//!
//! Each class keeps only the kind its choice reads. Invariant: under
//! buckets, a page with a widest gap `g > 0` is in bucket `g` at its
//! `bucket_pos`; under the tree, the tree holds `g` at its id (0 for a page
//! with no gap, and for ids of other classes or of no page).

use super::ids::PageId;
use super::{Entry, Page};
use crate::config::GapChoice;

/// The gap index of one class (see the module documentation): one of two
/// kinds, as the cache's [`GapChoice`] reads it.
pub(crate) enum GapIndex {
    /// [`GapChoice::Smallest`]: pages by widest gap, and a bit per
    /// non-empty bucket.
    Buckets {
        buckets: Vec<Vec<PageId>>,
        bits: Vec<u64>,
    },
    /// [`GapChoice::First`]: the widest gap of every page id.
    Tree(MaxTree),
}

impl GapIndex {
    pub(crate) fn new(page_width: u16, choice: GapChoice) -> Self {
        match choice {
            GapChoice::Smallest => GapIndex::Buckets {
                buckets: vec![Vec::new(); usize::from(page_width) + 1],
                bits: vec![0; (usize::from(page_width) + 1).div_ceil(64)],
            },
            GapChoice::First => GapIndex::Tree(MaxTree::new(0)),
        }
    }

    /// Records that `page`'s widest gap changed from `old` to `new`.
    pub(crate) fn update(&mut self, pages: &mut [Page], page: PageId, old: u16, new: u16) {
        if old == new {
            return;
        }
        match self {
            GapIndex::Buckets { buckets, bits } => {
                if old > 0 {
                    let pos = pages[page.index()].bucket_pos as usize;
                    let bucket = &mut buckets[usize::from(old)];
                    bucket.swap_remove(pos);
                    if let Some(&moved) = bucket.get(pos) {
                        pages[moved.index()].bucket_pos = pos as u32;
                    }
                    if bucket.is_empty() {
                        clear_bit(bits, usize::from(old));
                    }
                }
                if new > 0 {
                    let bucket = &mut buckets[usize::from(new)];
                    pages[page.index()].bucket_pos = bucket.len() as u32;
                    bucket.push(page);
                    set_bit(bits, usize::from(new));
                }
            }
            GapIndex::Tree(tree) => tree.set(page.index(), new),
        }
        pages[page.index()].max_gap = new;
    }

    /// A page with a gap at least `width` wide: under [`GapChoice::First`]
    /// the lowest page id, else one whose widest gap is the narrowest that
    /// fits.
    pub(crate) fn find(&self, width: u16) -> Option<PageId> {
        match self {
            GapIndex::Buckets { buckets, bits } => {
                let bucket = lowest_bit_at_least(bits, usize::from(width))?;
                buckets[bucket].last().copied()
            }
            GapIndex::Tree(tree) => tree.leftmost_at_least(width).map(PageId::new),
        }
    }

    /// Whether `page` is where the index says its widest gap `gap` is.
    pub(crate) fn holds(&self, page: PageId, bucket_pos: u32, gap: u16) -> bool {
        match self {
            GapIndex::Buckets { buckets, .. } => {
                gap == 0 || buckets[usize::from(gap)].get(bucket_pos as usize) == Some(&page)
            }
            GapIndex::Tree(tree) => tree.get(page.index()) == gap,
        }
    }

    /// Every page the index holds with a gap, and that gap: for the
    /// checker.
    pub(crate) fn indexed(&self) -> Vec<(u16, PageId)> {
        match self {
            GapIndex::Buckets { buckets, .. } => buckets
                .iter()
                .enumerate()
                .flat_map(|(g, b)| b.iter().map(move |&p| (g as u16, p)))
                .collect(),
            GapIndex::Tree(tree) => (0..tree.size)
                .filter(|&i| tree.get(i) > 0)
                .map(|i| (tree.get(i), PageId::new(i)))
                .collect(),
        }
    }

    /// Whether the bit of every empty bucket is clear (and the tree's
    /// inner nodes are the maxima of their children).
    pub(crate) fn bits_agree(&self) -> bool {
        match self {
            GapIndex::Buckets { buckets, bits } => buckets
                .iter()
                .enumerate()
                .all(|(g, b)| (bits[g / 64] >> (g % 64) & 1 == 1) != b.is_empty()),
            GapIndex::Tree(tree) => (1..tree.size)
                .all(|n| tree.nodes[n] == tree.nodes[2 * n].max(tree.nodes[2 * n + 1])),
        }
    }
}

/// The widest gap of a page (0 when full). A tight loop: it runs on every
/// placement and removal.
pub(crate) fn widest_gap(entries: &[Entry], page_width: u16) -> u16 {
    let (mut end, mut widest) = (0u32, 0u32);
    for e in entries {
        widest = widest.max(u32::from(e.x) - end);
        end = e.end();
    }
    widest.max(u32::from(page_width) - end) as u16
}

/// The gaps of a page: `(insert position, x, width)`, left to right.
pub(crate) fn gaps(
    entries: &[Entry],
    page_width: u16,
) -> impl Iterator<Item = (usize, u16, u32)> + '_ {
    let page_width = u32::from(page_width);
    (0..=entries.len()).filter_map(move |i| {
        let start = if i == 0 { 0 } else { entries[i - 1].end() };
        let end = entries.get(i).map_or(page_width, |e| u32::from(e.x));
        (end > start).then_some((i, start as u16, end - start))
    })
}

/// The gap a surface of `width` takes in a page, as `choice` says:
/// `(insert position, x)`.
pub(crate) fn gap_in(
    entries: &[Entry],
    page_width: u16,
    choice: GapChoice,
    width: u16,
) -> Option<(usize, u16)> {
    let mut best: Option<(usize, u16, u32)> = None;
    for (pos, x, gap) in gaps(entries, page_width) {
        if gap < u32::from(width) {
            continue;
        }
        match choice {
            GapChoice::First => return Some((pos, x)),
            GapChoice::Smallest => {
                if best.is_none_or(|(_, _, g)| gap < g) {
                    best = Some((pos, x, gap));
                }
            }
        }
    }
    best.map(|(pos, x, _)| (pos, x))
}

pub(crate) fn set_bit(bits: &mut [u64], i: usize) {
    bits[i / 64] |= 1 << (i % 64);
}

pub(crate) fn clear_bit(bits: &mut [u64], i: usize) {
    bits[i / 64] &= !(1 << (i % 64));
}

pub(crate) fn lowest_bit_at_least(bits: &[u64], from: usize) -> Option<usize> {
    let mut word = from / 64;
    if word >= bits.len() {
        return None;
    }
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

/// The highest set bit below `until`.
pub(crate) fn highest_bit_below(bits: &[u64], until: usize) -> Option<usize> {
    if until == 0 {
        return None;
    }
    let last = (until - 1).min(bits.len() * 64 - 1);
    let mut word = last / 64;
    let mut mask = !0u64 >> (63 - last % 64);
    loop {
        let w = bits[word] & mask;
        if w != 0 {
            return Some(word * 64 + 63 - w.leading_zeros() as usize);
        }
        if word == 0 {
            return None;
        }
        word -= 1;
        mask = !0;
    }
}

/// A max segment tree: finds the leftmost index whose value is at least
/// `w` in O(log n). Grows on demand (indices are page ids).
pub(crate) struct MaxTree {
    size: usize,
    nodes: Vec<u16>,
}

impl MaxTree {
    pub(crate) fn new(n: usize) -> Self {
        let size = n.max(1).next_power_of_two();
        MaxTree {
            size,
            nodes: vec![0; 2 * size],
        }
    }

    pub(crate) fn get(&self, i: usize) -> u16 {
        if i < self.size {
            self.nodes[self.size + i]
        } else {
            0
        }
    }

    pub(crate) fn set(&mut self, i: usize, v: u16) {
        if i >= self.size {
            if v == 0 {
                return;
            }
            self.grow(i + 1);
        }
        let mut n = self.size + i;
        self.nodes[n] = v;
        while n > 1 {
            n /= 2;
            let max = self.nodes[2 * n].max(self.nodes[2 * n + 1]);
            if self.nodes[n] == max {
                break; // and so every node above
            }
            self.nodes[n] = max;
        }
    }

    fn grow(&mut self, n: usize) {
        let mut bigger = MaxTree::new(n.max(2 * self.size));
        for i in 0..self.size {
            let v = self.nodes[self.size + i];
            bigger.nodes[bigger.size + i] = v;
        }
        for n in (1..bigger.size).rev() {
            bigger.nodes[n] = bigger.nodes[2 * n].max(bigger.nodes[2 * n + 1]);
        }
        *self = bigger;
    }

    pub(crate) fn leftmost_at_least(&self, w: u16) -> Option<usize> {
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
    use crate::packer::ids::SlotId;

    fn e(x: u16, width: u16) -> Entry {
        Entry {
            x,
            width,
            height: 1,
            slot: SlotId(0),
            mru: 0,
        }
    }

    #[test]
    fn gaps_of_a_page() {
        let entries = [e(4, 10), e(14, 2), e(20, 236)];
        let g: Vec<_> = gaps(&entries, 256).collect();
        assert_eq!(g, vec![(0, 0, 4), (2, 16, 4)]);
        assert_eq!(gaps(&[], 256).collect::<Vec<_>>(), vec![(0, 0, 256)]);
        assert_eq!(gaps(&[e(0, 256)], 256).count(), 0);
        assert_eq!(widest_gap(&entries, 256), 4);
        assert_eq!(gap_in(&entries, 256, GapChoice::First, 3), Some((0, 0)));
        assert_eq!(gap_in(&entries, 256, GapChoice::Smallest, 5), None);
    }

    #[test]
    fn bit_search() {
        let mut bits = vec![0u64; 5];
        set_bit(&mut bits, 3);
        set_bit(&mut bits, 200);
        assert_eq!(lowest_bit_at_least(&bits, 0), Some(3));
        assert_eq!(lowest_bit_at_least(&bits, 4), Some(200));
        assert_eq!(lowest_bit_at_least(&bits, 201), None);
        assert_eq!(lowest_bit_at_least(&bits, 1000), None);
        assert_eq!(highest_bit_below(&bits, 320), Some(200));
        assert_eq!(highest_bit_below(&bits, 201), Some(200));
        assert_eq!(highest_bit_below(&bits, 200), Some(3));
        assert_eq!(highest_bit_below(&bits, 3), None);
        assert_eq!(highest_bit_below(&bits, 0), None);
        clear_bit(&mut bits, 3);
        assert_eq!(lowest_bit_at_least(&bits, 0), Some(200));
    }

    #[test]
    fn max_tree_finds_leftmost_and_grows() {
        let mut t = MaxTree::new(5);
        for (i, v) in [3, 9, 2, 9, 1].into_iter().enumerate() {
            t.set(i, v);
        }
        assert_eq!(t.leftmost_at_least(1), Some(0));
        assert_eq!(t.leftmost_at_least(4), Some(1));
        assert_eq!(t.leftmost_at_least(10), None);
        t.set(1, 0);
        assert_eq!(t.leftmost_at_least(4), Some(3));
        t.set(100, 50);
        assert_eq!(t.leftmost_at_least(10), Some(100));
        assert_eq!(t.get(3), 9);
        assert_eq!(t.get(1000), 0);
    }
}
