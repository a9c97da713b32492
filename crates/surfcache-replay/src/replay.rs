//! The replay loop shared by every allocator, and the files it writes: the
//! pages (`page,y,height,width`), the event log
//! (`event,frame,key,page,x,y,width,height`) and the summary. `FORMATS.md`
//! at the root of the repository is the reference for all three.

use std::io::{self, Write};
use std::time::Instant;

use serde::Serialize;

use crate::trace::Request;

/// Where a surface sits: its page, its place inside the page, its size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Spot {
    /// Page index.
    pub page: u32,
    /// Column inside the page.
    pub x: u32,
    /// Row inside the page or slab: the top row of the page (division) it
    /// lies in, for our pages; any row inside a 2-D atlas page.
    pub y: u32,
    /// Width as stored (swapped with height where stored rotated).
    pub width: u16,
    /// Height as stored.
    pub height: u16,
}

/// One row of the pages file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PageRow {
    /// Page index.
    pub page: u32,
    /// First arena row.
    pub y: u32,
    /// Rows in the page.
    pub height: u32,
    /// Columns in the page.
    pub width: u32,
}

/// Live texels of an allocator, sampled at the end of every frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Occupancy {
    /// Texels wasted (the article's measure; 0 where an allocator has none).
    pub waste: u64,
    /// Texels free for new surfaces.
    pub free: u64,
    /// Texels of the whole cache.
    pub cache: u64,
    /// Texels held by live surfaces beyond their size and not counted as
    /// waste (`pow2`'s rounded-up columns; 0 for the others).
    pub rounding: u64,
}

/// What placing one surface did besides placing it, in the order it
/// happened. The replay loop writes one log line for each, in this order,
/// before the `insert` or `reject` line of the request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideEffect {
    /// The surface of this key was thrown out.
    Evict(u64),
    /// The live surface of this key now sits here (compaction, re-division).
    Move(u64, Spot),
    /// From now on rows `y .. y + height` of slab `slab` form one page of
    /// that height, `width` wide; the pages it overlaps are gone (they held
    /// no live surface).
    Divide {
        /// The slab (a row of the pages file).
        slab: u32,
        /// First row of the page inside the slab.
        y: u32,
        /// Columns of the page (the slab's width).
        width: u32,
        /// Rows of the page.
        height: u32,
    },
}

/// An allocator driven by the replay loop. Every request is a `lookup`,
/// and on a miss an `insert`; `begin_frame` marks frame boundaries for
/// pinning (nothing looked up or inserted in the current frame may be
/// evicted).
pub trait ReplayAllocator {
    /// Name used in tables and summaries.
    fn name(&self) -> String;
    /// Starts frame `frame`.
    fn begin_frame(&mut self, frame: u64);
    /// A hit: where the surface is. Stamps it as used.
    fn lookup(&mut self, key: u64) -> Option<Spot>;
    /// A miss: place the surface, pushing what that did to `effects` in
    /// the order it happened (evictions, moves, divisions). `None` is a
    /// reject: nothing placed, though what `effects` reports did happen (a
    /// peer may evict and still find no room).
    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        effects: &mut Vec<SideEffect>,
    ) -> Option<Spot>;
    /// The pages, for the pages file (empty for allocators with no geometry).
    fn pages(&self) -> Vec<PageRow>;
    /// Waste, free and total texels now.
    fn occupancy(&self) -> Occupancy;
}

/// One line of the event log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// A request found its surface here.
    Hit {
        /// Frame.
        frame: u64,
        /// Key.
        key: u64,
        /// Where.
        spot: Spot,
    },
    /// A request's surface was placed here.
    Insert {
        /// Frame.
        frame: u64,
        /// Key.
        key: u64,
        /// Where.
        spot: Spot,
    },
    /// A surface was thrown out (before the insert that caused it).
    Evict {
        /// Frame.
        frame: u64,
        /// Key.
        key: u64,
    },
    /// Nothing could be placed for a request.
    Reject {
        /// Frame.
        frame: u64,
        /// Key.
        key: u64,
        /// Requested width.
        width: u16,
        /// Requested height.
        height: u16,
    },
    /// A live surface moved (compaction, re-division).
    Move {
        /// Frame.
        frame: u64,
        /// Key.
        key: u64,
        /// New place.
        spot: Spot,
    },
    /// Rows `y .. y + height` of a slab became one page of that height.
    Divide {
        /// Frame.
        frame: u64,
        /// The slab (a row of the pages file).
        slab: u32,
        /// First row of the page inside the slab.
        y: u32,
        /// Columns of the page.
        width: u32,
        /// Rows of the page.
        height: u32,
    },
}

impl Event {
    /// The frame of the request the event serves.
    pub fn frame(&self) -> u64 {
        match *self {
            Event::Hit { frame, .. }
            | Event::Insert { frame, .. }
            | Event::Evict { frame, .. }
            | Event::Reject { frame, .. }
            | Event::Move { frame, .. }
            | Event::Divide { frame, .. } => frame,
        }
    }
}

/// The summary of one replay; its JSON form is the `--json` contract.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Allocator name.
    pub allocator: String,
    /// Requests replayed.
    pub requests: u64,
    /// Requests found in the cache.
    pub hits: u64,
    /// Requests placed (inserts).
    pub misses: u64,
    /// Requests refused.
    pub rejects: u64,
    /// Surfaces evicted.
    pub evictions: u64,
    /// Moves made by compaction or re-division.
    pub moves: u64,
    /// Texels copied by those moves (the area of each moved surface).
    pub moved_texels: u64,
    /// Pages made by re-division (`divide` lines).
    pub divisions: u64,
    /// hits / requests.
    pub hit_rate: f64,
    /// Waste of live surfaces as % of `cache_texels`, sampled at the end of
    /// every frame and averaged over frames.
    pub mean_waste_pct: f64,
    /// Free texels as % of `cache_texels`, averaged the same way.
    pub mean_free_pct: f64,
    /// Texels in the cache.
    pub cache_texels: u64,
    /// Pages in the cache.
    pub pages: u64,
    /// Sum of the areas of inserted surfaces.
    pub texels_built: u64,
    /// Sum of the areas of rejected requests: what the renderer blends
    /// uncached instead (with `texels_built`, the texels blended in all).
    pub texels_rejected: u64,
    /// Wall time of the replay loop per request, in nanoseconds.
    pub ns_per_request: f64,
    /// Frames in the trace.
    pub frames: u64,
    /// Texels held by live surfaces beyond what they need, besides the
    /// waste (the columns a `pow2` slot has right of its surface), as % of
    /// `cache_texels`, averaged like `mean_waste_pct`; 0 for the others.
    pub mean_rounding_pct: f64,
}

impl Summary {
    /// Every texel held by live surfaces without holding their texels, as %
    /// of the cache: the waste plus `pow2`'s rounding (the two add up to
    /// what a power-of-two cache loses to its rounding, the article's
    /// comparison); the waste alone for every other allocator.
    pub fn held_waste_pct(&self) -> f64 {
        self.mean_waste_pct + self.mean_rounding_pct
    }
}

/// Everything a replay produces.
pub struct Replay {
    /// The summary.
    pub summary: Summary,
    /// The event log (empty unless asked for).
    pub events: Vec<Event>,
}

/// Replays `trace` through `alloc`. With `log`, every event is kept (memory
/// proportional to the trace).
pub fn replay(alloc: &mut dyn ReplayAllocator, trace: &[Request], log: bool) -> Replay {
    let mut events = Vec::with_capacity(if log {
        trace.len() + trace.len() / 4
    } else {
        0
    });
    let mut s = Summary {
        allocator: alloc.name(),
        ..Summary::default()
    };
    let mut effects = Vec::new();
    let mut sums = FrameSums::default();
    let started = Instant::now();
    let mut frame = None;
    for r in trace {
        if frame != Some(r.frame) {
            if frame.is_some() {
                sums.sample(alloc, &mut s);
            }
            frame = Some(r.frame);
            alloc.begin_frame(r.frame);
        }
        s.requests += 1;
        if let Some(spot) = alloc.lookup(r.key) {
            s.hits += 1;
            if log {
                events.push(Event::Hit {
                    frame: r.frame,
                    key: r.key,
                    spot,
                });
            }
            continue;
        }
        effects.clear();
        let placed = alloc.insert(r.key, r.width, r.height, &mut effects);
        for &e in &effects {
            let event = effect_event(r.frame, e, &mut s);
            if log {
                events.push(event);
            }
        }
        let event = answer_event(r, placed, &mut s);
        if log {
            events.push(event);
        }
    }
    if frame.is_some() {
        sums.sample(alloc, &mut s);
    }
    let elapsed = started.elapsed();
    finish_summary(&mut s, alloc, &sums, elapsed);
    Replay { summary: s, events }
}

/// The occupancy percentages sampled at the end of every frame, summed.
#[derive(Default)]
struct FrameSums {
    waste: f64,
    free: f64,
    rounding: f64,
}

impl FrameSums {
    /// Samples `alloc` at the end of a frame, counting the frame in `s`.
    fn sample(&mut self, alloc: &dyn ReplayAllocator, s: &mut Summary) {
        let o = alloc.occupancy();
        if o.cache > 0 {
            self.waste += waste_pct(o.waste, o.cache);
            self.free += 100.0 * o.free as f64 / o.cache as f64;
            self.rounding += 100.0 * o.rounding as f64 / o.cache as f64;
        }
        s.frames += 1;
    }
}

/// The event of one side effect of an insert in `frame`, counted in `s`.
fn effect_event(frame: u64, e: SideEffect, s: &mut Summary) -> Event {
    match e {
        SideEffect::Evict(key) => {
            s.evictions += 1;
            Event::Evict { frame, key }
        }
        SideEffect::Move(key, spot) => {
            s.moves += 1;
            s.moved_texels += u64::from(spot.width) * u64::from(spot.height);
            Event::Move { frame, key, spot }
        }
        SideEffect::Divide {
            slab,
            y,
            width,
            height,
        } => {
            s.divisions += 1;
            Event::Divide {
                frame,
                slab,
                y,
                width,
                height,
            }
        }
    }
}

/// The answer to a request that missed: an insert where the allocator
/// placed it, else a reject; counted in `s`.
fn answer_event(r: &Request, placed: Option<Spot>, s: &mut Summary) -> Event {
    let area = u64::from(r.width) * u64::from(r.height);
    match placed {
        Some(spot) => {
            s.misses += 1;
            s.texels_built += area;
            Event::Insert {
                frame: r.frame,
                key: r.key,
                spot,
            }
        }
        None => {
            s.rejects += 1;
            s.texels_rejected += area;
            Event::Reject {
                frame: r.frame,
                key: r.key,
                width: r.width,
                height: r.height,
            }
        }
    }
}

/// The summary's figures over the whole replay: the cache's size, the
/// rates, the means over frames and the time per request.
fn finish_summary(
    s: &mut Summary,
    alloc: &dyn ReplayAllocator,
    sums: &FrameSums,
    elapsed: std::time::Duration,
) {
    let o = alloc.occupancy();
    s.cache_texels = o.cache;
    s.pages = alloc.pages().len() as u64;
    s.hit_rate = ratio(s.hits, s.requests);
    if s.frames > 0 {
        s.mean_waste_pct = sums.waste / s.frames as f64;
        s.mean_free_pct = sums.free / s.frames as f64;
        s.mean_rounding_pct = sums.rounding / s.frames as f64;
    }
    s.ns_per_request = if s.requests == 0 {
        0.0
    } else {
        elapsed.as_nanos() as f64 / s.requests as f64
    };
}

/// Waste as a percentage of the cache, the one formula the replay and the
/// check both use, so that their means agree to the last bit when their
/// counts do.
pub(crate) fn waste_pct(waste: u64, cache: u64) -> f64 {
    100.0 * waste as f64 / cache as f64
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Writes the pages file.
pub fn write_pages(mut w: impl Write, pages: &[PageRow]) -> io::Result<()> {
    writeln!(w, "page,y,height,width")?;
    for p in pages {
        writeln!(w, "{},{},{},{}", p.page, p.y, p.height, p.width)?;
    }
    w.flush()
}

/// Writes the event log.
pub fn write_log(mut w: impl Write, events: &[Event]) -> io::Result<()> {
    writeln!(w, "event,frame,key,page,x,y,width,height")?;
    for e in events {
        match *e {
            Event::Hit { frame, key, spot } => {
                writeln!(w, "hit,{frame},{key},{}", spot_fields(&spot))?
            }
            Event::Insert { frame, key, spot } => {
                writeln!(w, "insert,{frame},{key},{}", spot_fields(&spot))?
            }
            Event::Move { frame, key, spot } => {
                writeln!(w, "move,{frame},{key},{}", spot_fields(&spot))?
            }
            Event::Evict { frame, key } => writeln!(w, "evict,{frame},{key},,,,,")?,
            Event::Divide {
                frame,
                slab,
                y,
                width,
                height,
            } => writeln!(w, "divide,{frame},,{slab},0,{y},{width},{height}")?,
            Event::Reject {
                frame,
                key,
                width,
                height,
            } => writeln!(w, "reject,{frame},{key},,,,{width},{height}")?,
        }
    }
    w.flush()
}

fn spot_fields(s: &Spot) -> String {
    format!("{},{},{},{},{}", s.page, s.x, s.y, s.width, s.height)
}
