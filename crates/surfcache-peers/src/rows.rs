//! The row scheme of the glyph caches of rusttype (`gpu_cache`) and
//! glyph_brush (`glyph_brush_draw_cache`), described here from what they
//! do and written anew for surfaces:
//!
//! - The atlas is cut into horizontal **rows** as wide as the atlas. A row
//!   is opened for a surface that finds no room and takes exactly that
//!   surface's height; its height never changes.
//! - Inside a row, surfaces are appended left to right at a cursor. Nothing
//!   is ever removed from a row alone: a row lives or dies whole.
//! - Rows are kept in order of last use (a hit on any of its surfaces, or a
//!   surface added, makes a row the most recent).
//! - A surface goes to the **first row, most recent first, that is at least
//!   as tall and has room left** at its cursor. There is no height
//!   tolerance: a 4-texel surface may land in a 256-texel row if that row
//!   comes first. The vertical slack counts as waste.
//! - Failing that, a new row is opened in a free vertical **gap** at least
//!   as tall as the surface (the lowest such gap; the originals take
//!   whichever their hash map yields first).
//! - Failing that, rows are thrown out least recently used first, each with
//!   all its surfaces, merging the freed span with the gaps beside it, until
//!   a gap is tall enough. A row holding a surface used in this frame is
//!   never thrown out; reaching one means every row left is in use, and the
//!   request is rejected. The rows thrown out on the way stay out: their
//!   surfaces are reported as evicted before the reject.
//!
//! What is left out: the originals cache a whole frame's queue at once,
//! tallest first, and when it does not fit they clear the cache and pack
//! the queue again from empty. The replay interface answers one request at
//! a time in trace order, so there is no queue to sort or re-pack; a reject
//! stands in for the clear-and-retry.
//!
//! Cost: a miss walks the rows (at most one per atlas row, in practice a
//! few hundred) and the gaps; an eviction frees a whole row at once.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap;
use surfcache_replay::{Occupancy, PageRow, ReplayAllocator, SideEffect, Spot};

use crate::lru::{Link, Lru};
use crate::size::AtlasSize;

struct Row {
    top: u32,
    height: u32,
    /// Columns used so far (the cursor).
    used: u32,
    /// Our frame counter at the last use of any of its surfaces.
    frame: u64,
    keys: Vec<u64>,
}

/// The glyph-cache row scheme behind [`ReplayAllocator`]. One page: the
/// whole atlas.
pub struct Rows {
    size: AtlasSize,
    rows: Lru<Row>,
    /// Free vertical spans, first row → one past the last.
    gaps: BTreeMap<u32, u32>,
    /// Where each live surface is, and its row.
    surfaces: FxHashMap<u64, (Link, Spot)>,
    /// Counts frames from 1, so that nothing is pinned before the first.
    frame: u64,
    /// Heights of the rows used in this frame.
    pinned_height: u64,
    /// Texels under the rows' cursors: `height × used`, summed.
    allocated: u64,
    /// Areas of live surfaces.
    live: u64,
}

impl Rows {
    /// An empty cache on an atlas of `size`.
    pub fn new(size: AtlasSize) -> Self {
        let mut gaps = BTreeMap::new();
        gaps.insert(0, size.height);
        Rows {
            size,
            rows: Lru::new(),
            gaps,
            surfaces: FxHashMap::default(),
            frame: 0,
            pinned_height: 0,
            allocated: 0,
            live: 0,
        }
    }

    /// The atlas's size.
    pub fn size(&self) -> AtlasSize {
        self.size
    }

    /// Marks `link` used now and makes it the most recent row.
    fn use_row(&mut self, link: Link) {
        self.rows.touch(link);
        let row = self.rows.get_mut(link);
        if row.frame != self.frame {
            row.frame = self.frame;
            self.pinned_height += u64::from(row.height);
        }
    }

    /// The lowest gap at least `height` tall.
    fn gap_for(&self, height: u32) -> Option<u32> {
        self.gaps
            .iter()
            .find(|&(&start, &end)| end - start >= height)
            .map(|(&start, _)| start)
    }

    /// Opens a row of `height` at the top of the gap starting at `start`.
    fn open_row(&mut self, start: u32, height: u32) -> Link {
        let end = self.gaps.remove(&start).expect("the gap exists");
        if start + height < end {
            self.gaps.insert(start + height, end);
        }
        let link = self.rows.push(Row {
            top: start,
            height,
            used: 0,
            frame: self.frame,
            keys: Vec::new(),
        });
        self.pinned_height += u64::from(height);
        link
    }

    /// Throws out the least recently used row unless it is in use this
    /// frame; returns the gap its span joined, or `None`.
    fn evict_row(&mut self, effects: &mut Vec<SideEffect>) -> Option<(u32, u32)> {
        let link = self.rows.least()?;
        if self.rows.get(link).frame == self.frame {
            return None;
        }
        let row = self.rows.remove(link);
        self.allocated -= u64::from(row.height) * u64::from(row.used);
        for key in row.keys {
            if let Some((_, s)) = self.surfaces.remove(&key) {
                self.live -= u64::from(s.width) * u64::from(s.height);
            }
            effects.push(SideEffect::Evict(key));
        }
        let (mut start, mut end) = (row.top, row.top + row.height);
        if let Some(after) = self.gaps.remove(&end) {
            end = after;
        }
        if let Some((&before, &before_end)) = self.gaps.range(..start).next_back()
            && before_end == start
        {
            self.gaps.remove(&before);
            start = before;
        }
        self.gaps.insert(start, end);
        Some((start, end))
    }
}

impl ReplayAllocator for Rows {
    fn name(&self) -> String {
        "rows".into()
    }

    fn begin_frame(&mut self, _frame: u64) {
        self.frame += 1;
        self.pinned_height = 0;
    }

    fn lookup(&mut self, key: u64) -> Option<Spot> {
        let &(link, spot) = self.surfaces.get(&key)?;
        self.use_row(link);
        Some(spot)
    }

    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        effects: &mut Vec<SideEffect>,
    ) -> Option<Spot> {
        if self.surfaces.contains_key(&key) {
            // Only a failed look-up leads here; answer a repeat as a hit.
            return self.lookup(key);
        }
        let (w, h) = (u32::from(width), u32::from(height));
        if w == 0 || h == 0 || w > self.size.width || h > self.size.height {
            return None;
        }
        let room = self.rows.newest_first().find(|&l| {
            let r = self.rows.get(l);
            r.height >= h && self.size.width - r.used >= w
        });
        let link = match room {
            Some(link) => link,
            None => {
                // A new row needs `h` rows of atlas besides the pinned ones.
                if self.pinned_height + u64::from(h) > u64::from(self.size.height) {
                    return None;
                }
                let start = match self.gap_for(h) {
                    Some(start) => start,
                    None => loop {
                        let (start, end) = self.evict_row(effects)?;
                        if end - start >= h {
                            break start;
                        }
                    },
                };
                self.open_row(start, h)
            }
        };
        self.use_row(link);
        let row = self.rows.get_mut(link);
        let spot = Spot {
            page: 0,
            x: row.used,
            y: row.top,
            width,
            height,
        };
        row.used += w;
        row.keys.push(key);
        self.allocated += u64::from(row.height) * u64::from(w);
        self.live += u64::from(w) * u64::from(h);
        self.surfaces.insert(key, (link, spot));
        Some(spot)
    }

    fn pages(&self) -> Vec<PageRow> {
        vec![self.size.page()]
    }

    /// Waste is the height of each row above its surfaces; free is every
    /// texel right of a row's cursor and in the gaps.
    fn occupancy(&self) -> Occupancy {
        let cache = self.size.texels();
        Occupancy {
            waste: self.allocated - self.live,
            free: cache - self.allocated,
            cache,
            rounding: 0,
        }
    }
}
