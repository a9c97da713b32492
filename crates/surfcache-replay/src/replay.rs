//! The replay loop shared by every allocator, and the files it writes: the
//! pages (`page,y,height,width`), the event log
//! (`event,frame,key,page,x,y,width,height`) and the summary.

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
    /// Row inside the page (0 in strip pages).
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
    /// A miss: place the surface, pushing the keys it evicted to `evicted`
    /// (in eviction order) and any surfaces it moved to `moved`. `None` is
    /// a reject (nothing placed, nothing evicted).
    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        evicted: &mut Vec<u64>,
        moved: &mut Vec<(u64, Spot)>,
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
    /// Wall time of the replay loop per request, in nanoseconds.
    pub ns_per_request: f64,
    /// Frames in the trace.
    pub frames: u64,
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
    let mut evicted = Vec::new();
    let mut moved = Vec::new();
    let (mut waste_sum, mut free_sum) = (0f64, 0f64);
    let mut sample = |alloc: &dyn ReplayAllocator, s: &mut Summary| {
        let o = alloc.occupancy();
        if o.cache > 0 {
            waste_sum += 100.0 * o.waste as f64 / o.cache as f64;
            free_sum += 100.0 * o.free as f64 / o.cache as f64;
        }
        s.frames += 1;
    };
    let started = Instant::now();
    let mut frame = None;
    for r in trace {
        if frame != Some(r.frame) {
            if frame.is_some() {
                sample(alloc, &mut s);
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
        evicted.clear();
        moved.clear();
        let placed = alloc.insert(r.key, r.width, r.height, &mut evicted, &mut moved);
        s.evictions += evicted.len() as u64;
        s.moves += moved.len() as u64;
        if log {
            events.extend(evicted.iter().map(|&key| Event::Evict {
                frame: r.frame,
                key,
            }));
            events.extend(moved.iter().map(|&(key, spot)| Event::Move {
                frame: r.frame,
                key,
                spot,
            }));
        }
        match placed {
            Some(spot) => {
                s.misses += 1;
                s.texels_built += u64::from(r.width) * u64::from(r.height);
                if log {
                    events.push(Event::Insert {
                        frame: r.frame,
                        key: r.key,
                        spot,
                    });
                }
            }
            None => {
                s.rejects += 1;
                if log {
                    events.push(Event::Reject {
                        frame: r.frame,
                        key: r.key,
                        width: r.width,
                        height: r.height,
                    });
                }
            }
        }
    }
    if frame.is_some() {
        sample(alloc, &mut s);
    }
    let elapsed = started.elapsed();
    let o = alloc.occupancy();
    s.cache_texels = o.cache;
    s.pages = alloc.pages().len() as u64;
    s.hit_rate = ratio(s.hits, s.requests);
    if s.frames > 0 {
        s.mean_waste_pct = waste_sum / s.frames as f64;
        s.mean_free_pct = free_sum / s.frames as f64;
    }
    s.ns_per_request = if s.requests == 0 {
        0.0
    } else {
        elapsed.as_nanos() as f64 / s.requests as f64
    };
    Replay { summary: s, events }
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
