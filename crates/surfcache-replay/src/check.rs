//! The consistency check every allocator's log must pass: the log is read
//! against the trace and the pages, keeping an occupancy bitmap and the
//! division into pages of every slab. `FORMATS.md` at the root of the
//! repository states the rules; in short:
//!
//! - every request is answered by exactly one `hit`, `insert` or `reject`,
//!   in trace order, with its frame and key; `evict`, `move` and `divide`
//!   lines carry the frame of the request they serve and come before its
//!   answer;
//! - a request whose key is live is a `hit` at the place (and stored size)
//!   the surface has; one whose key is not live is an `insert` or a
//!   `reject`;
//! - an inserted or moved surface has the requested size or its transpose
//!   (stored rotated), lies inside its slab and overlaps no live surface;
//! - with [`Geometry::Pages`], a slab is one page of its full height until
//!   a `divide` line makes rows `y .. y + height` of it one page; a divide
//!   replaces the pages it overlaps, which must hold no live surface; a
//!   surface sits at the top row of one page and is no taller than it;
//! - nothing used in the current frame (a hit, an insert or a move's
//!   destination) is evicted or moved;
//! - the waste of the live surfaces, `(H − h) · w` each against the height
//!   `H` of its page, is recounted at the end of every frame, so that the
//!   summary's `mean_waste_pct` can be compared with it
//!   ([`Recount::mean_waste_pct`]).

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::io::BufRead;

use crate::replay::{Event, PageRow, Spot, waste_pct};
use crate::trace::Request;

/// How the rows of a pages file are read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Geometry {
    /// Our pages: each row is a slab that pages tile (one page of its full
    /// height until `divide` lines divide it); a surface sits at the top row
    /// of its page; waste is recounted against the page's height.
    #[default]
    Pages,
    /// Each row is a 2-D atlas (the peers): a surface may sit at any row,
    /// there are no divisions, and waste (the allocator's own rounding) is
    /// not visible in the log, so it is not recounted.
    Atlas,
}

/// What the log adds up to.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Recount {
    /// `hit` lines.
    pub hits: u64,
    /// `insert` lines.
    pub misses: u64,
    /// `reject` lines.
    pub rejects: u64,
    /// `evict` lines.
    pub evictions: u64,
    /// `move` lines.
    pub moves: u64,
    /// Areas of the moved surfaces, summed.
    pub moved_texels: u64,
    /// `divide` lines.
    pub divisions: u64,
    /// Sum of inserted areas.
    pub texels_built: u64,
    /// Inserts stored rotated (width and height swapped, not square).
    pub rotated: u64,
    /// Surfaces live at the end.
    pub live: u64,
    /// Waste of the live surfaces at the end of every frame, in texels
    /// (empty unless the geometry is [`Geometry::Pages`] and there are
    /// pages).
    pub frame_waste: Vec<u64>,
}

impl Recount {
    /// The mean over frames of the waste as a percentage of
    /// `cache_texels`, as the replay's summary computes it; `None` where
    /// waste is not recounted.
    pub fn mean_waste_pct(&self, cache_texels: u64) -> Option<f64> {
        if self.frame_waste.is_empty() {
            return None;
        }
        if cache_texels == 0 {
            return Some(0.0);
        }
        let sum: f64 = self
            .frame_waste
            .iter()
            .map(|&w| waste_pct(w, cache_texels))
            .sum();
        Some(sum / self.frame_waste.len() as f64)
    }
}

/// A line of a log or pages file that is malformed or contradicts the
/// trace, the pages or the log itself (line 0: the file as a whole).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CheckError {
    /// 1-based line of the log file (the header is line 1), 0 at the end.
    pub line: u64,
    /// What is wrong.
    pub why: String,
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            f.write_str(&self.why)
        } else {
            write!(f, "line {}: {}", self.line, self.why)
        }
    }
}

impl std::error::Error for CheckError {}

struct Bitmap {
    width: u32,
    bits: Vec<u64>,
}

impl Bitmap {
    fn new(width: u32, height: u32) -> Self {
        let n = (width as usize * height as usize).div_ceil(64);
        Bitmap {
            width,
            bits: vec![0; n],
        }
    }

    /// Sets (or clears) the rectangle; returns false if, when setting, a bit
    /// was already set. The rectangle is inside the bitmap.
    fn mark(&mut self, s: &Spot, on: bool) -> bool {
        let mut clean = true;
        for y in s.y..s.y + u32::from(s.height) {
            for x in s.x..s.x + u32::from(s.width) {
                let i = y as usize * self.width as usize + x as usize;
                let (w, b) = (i / 64, 1u64 << (i % 64));
                if on {
                    clean &= self.bits[w] & b == 0;
                    self.bits[w] |= b;
                } else {
                    self.bits[w] &= !b;
                }
            }
        }
        clean
    }
}

/// A page of a slab, as the divide lines have made it.
#[derive(Clone, Copy, Debug)]
struct Division {
    height: u32,
    /// Live surfaces in it.
    live: u32,
}

/// A row of the pages file, with what lies in it.
struct Slab {
    width: u32,
    rows: u32,
    bits: Bitmap,
    /// First row → page; rows in no entry belong to no page.
    divisions: BTreeMap<u32, Division>,
}

impl Slab {
    /// The page whose rows hold `row`, as (first row, page).
    fn division_at(&self, row: u32) -> Option<(u32, Division)> {
        let (&y, &d) = self.divisions.range(..=row).next_back()?;
        (row < y + d.height).then_some((y, d))
    }
}

/// A live surface.
#[derive(Clone, Copy)]
struct Live {
    spot: Spot,
    /// The size its requests have.
    asked: (u16, u16),
    /// Height of the page it sits in (0 where pages are not divisions).
    page_height: u32,
}

/// Everything the check keeps while it reads the log.
struct State {
    geometry: Option<Geometry>,
    slabs: HashMap<u32, Slab>,
    live: HashMap<u64, Live>,
    /// Keys used in the current frame, with the line of their first use.
    used: HashMap<u64, u64>,
    /// Waste of the live surfaces now.
    waste: u64,
}

impl State {
    /// Puts `key`'s surface at `spot`: inside its slab, at the top row of
    /// a page (with divisions), on no live surface.
    fn place(&mut self, key: u64, spot: Spot, asked: (u16, u16)) -> Result<(), String> {
        let size = (spot.width, spot.height);
        if size != asked && size != (asked.1, asked.0) {
            return Err(format!(
                "key {key} stored as {}x{}, but it is {}x{} (or {}x{} rotated)",
                spot.width, spot.height, asked.0, asked.1, asked.1, asked.0
            ));
        }
        let mut page_height = 0;
        if let Some(geometry) = self.geometry {
            let Some(slab) = self.slabs.get_mut(&spot.page) else {
                return Err(format!("page {} is not in the pages file", spot.page));
            };
            // In u64: a log may say any u32 for x and y.
            if u64::from(spot.x) + u64::from(spot.width) > u64::from(slab.width)
                || u64::from(spot.y) + u64::from(spot.height) > u64::from(slab.rows)
            {
                return Err(format!(
                    "key {key}: {}x{} at x {} y {} leaves page {} of {}x{}",
                    spot.width, spot.height, spot.x, spot.y, spot.page, slab.width, slab.rows
                ));
            }
            if geometry == Geometry::Pages {
                let here = match slab.division_at(spot.y) {
                    Some((y, d)) if y == spot.y => d,
                    Some((y, d)) => {
                        return Err(format!(
                            "key {key} at row {} of slab {}, inside the page of rows {}..{}, \
                             not at its top row",
                            spot.y,
                            spot.page,
                            y,
                            y + d.height
                        ));
                    }
                    None => {
                        return Err(format!(
                            "key {key} at row {} of slab {}, which no page holds (a divide \
                             took the page these rows were in)",
                            spot.y, spot.page
                        ));
                    }
                };
                if u32::from(spot.height) > here.height {
                    return Err(format!(
                        "key {key}, {} rows tall, in the page of rows {}..{} of slab {}",
                        spot.height,
                        spot.y,
                        spot.y + here.height,
                        spot.page
                    ));
                }
                page_height = here.height;
            }
            // On an overlap the bitmap is left marked: the check stops here.
            if !slab.bits.mark(&spot, true) {
                return Err(format!(
                    "key {key}: {}x{} at page {} x {} y {} overlaps a live surface",
                    spot.width, spot.height, spot.page, spot.x, spot.y
                ));
            }
            if geometry == Geometry::Pages {
                if let Some(d) = slab.divisions.get_mut(&spot.y) {
                    d.live += 1;
                }
                self.waste += waste_of(&spot, page_height);
            }
        }
        self.live.insert(
            key,
            Live {
                spot,
                asked,
                page_height,
            },
        );
        Ok(())
    }

    /// Takes `key`'s surface out; it is live.
    fn unplace(&mut self, key: u64) -> Live {
        let l = self
            .live
            .remove(&key)
            .expect("the caller checked it is live");
        if let Some(slab) = self.slabs.get_mut(&l.spot.page) {
            slab.bits.mark(&l.spot, false);
            if self.geometry == Some(Geometry::Pages) {
                if let Some(d) = slab.divisions.get_mut(&l.spot.y) {
                    d.live -= 1;
                }
                self.waste -= waste_of(&l.spot, l.page_height);
            }
        }
        l
    }

    /// Makes rows `y .. y + height` of `slab` one page.
    fn divide(&mut self, slab_index: u32, y: u32, width: u32, height: u32) -> Result<(), String> {
        match self.geometry {
            None => return Ok(()),
            Some(Geometry::Atlas) => {
                return Err("a divide, but the pages are read as 2-D atlases".into());
            }
            Some(Geometry::Pages) => {}
        }
        let Some(slab) = self.slabs.get_mut(&slab_index) else {
            return Err(format!(
                "divide of slab {slab_index}, which is not in the pages file"
            ));
        };
        if height == 0 || u64::from(y) + u64::from(height) > u64::from(slab.rows) {
            return Err(format!(
                "divide of rows {y}..{} of slab {slab_index}, which has {} rows",
                u64::from(y) + u64::from(height),
                slab.rows
            ));
        }
        if width != slab.width {
            return Err(format!(
                "divide {width} wide in slab {slab_index}, which is {} wide: a page spans its slab",
                slab.width
            ));
        }
        let overlapped: Vec<(u32, Division)> = slab
            .divisions
            .range(..y + height)
            .rev()
            .take_while(|&(&start, d)| start + d.height > y)
            .map(|(&start, &d)| (start, d))
            .collect();
        if let Some(&(start, d)) = overlapped.iter().find(|(_, d)| d.live > 0) {
            let key = self
                .live
                .iter()
                .filter(|(_, l)| l.spot.page == slab_index && l.spot.y == start)
                .map(|(k, _)| *k)
                .min();
            return Err(format!(
                "divide of rows {y}..{} of slab {slab_index} cuts the page of rows {start}..{}, \
                 where key {} is live",
                y + height,
                start + d.height,
                key.map_or("?".into(), |k| k.to_string())
            ));
        }
        for (start, _) in overlapped {
            slab.divisions.remove(&start);
        }
        slab.divisions.insert(y, Division { height, live: 0 });
        Ok(())
    }

    /// An error if `key` was used in this frame.
    fn unused(&self, what: &str, key: u64) -> Result<(), String> {
        match self.used.get(&key) {
            Some(line) => Err(format!(
                "{what} of key {key}, used in this frame (line {line})"
            )),
            None => Ok(()),
        }
    }
}

fn waste_of(s: &Spot, page_height: u32) -> u64 {
    u64::from(page_height.saturating_sub(u32::from(s.height))) * u64::from(s.width)
}

/// The slabs of the pages file, each one page of its full height; an error
/// if it lists a page twice or two pages overlap in the arena.
fn slabs_of(pages: &[PageRow]) -> Result<HashMap<u32, Slab>, CheckError> {
    let slabs: HashMap<u32, Slab> = pages
        .iter()
        .map(|p| {
            let mut divisions = BTreeMap::new();
            if p.height > 0 {
                divisions.insert(
                    0,
                    Division {
                        height: p.height,
                        live: 0,
                    },
                );
            }
            let slab = Slab {
                width: p.width,
                rows: p.height,
                bits: Bitmap::new(p.width, p.height),
                divisions,
            };
            (p.page, slab)
        })
        .collect();
    if slabs.len() != pages.len() {
        return Err(CheckError {
            line: 0,
            why: "the pages file lists a page twice".into(),
        });
    }
    // Pages (slabs) are rows of one arena: none overlaps another.
    let mut by_row: Vec<&PageRow> = pages.iter().collect();
    by_row.sort_by_key(|p| p.y);
    for w in by_row.windows(2) {
        if u64::from(w[0].y) + u64::from(w[0].height) > u64::from(w[1].y) {
            return Err(CheckError {
                line: 0,
                why: format!(
                    "pages {} (rows {}..{}) and {} (from row {}) overlap in the arena",
                    w[0].page,
                    w[0].y,
                    u64::from(w[0].y) + u64::from(w[0].height),
                    w[1].page,
                    w[1].y
                ),
            });
        }
    }
    Ok(slabs)
}

/// An error unless `e` serves request `next` (0-based), `req`: it has the
/// request's frame and, if it answers, the request's key.
fn serves(e: &Event, req: &Request, next: usize) -> Result<(), String> {
    if e.frame() != req.frame {
        return Err(format!(
            "frame {}, but request {} is in frame {}",
            e.frame(),
            next + 1,
            req.frame
        ));
    }
    let answer_key = match *e {
        Event::Hit { key, .. } | Event::Insert { key, .. } | Event::Reject { key, .. } => Some(key),
        _ => None,
    };
    if let Some(key) = answer_key
        && key != req.key
    {
        return Err(format!(
            "answers key {key}, but request {} asks for key {}",
            next + 1,
            req.key
        ));
    }
    Ok(())
}

impl State {
    /// Applies log line `line`, `e`, which serves `req`, to the state and
    /// to `rc`; true when it answers the request.
    fn apply(
        &mut self,
        e: &Event,
        req: &Request,
        line: u64,
        rc: &mut Recount,
    ) -> Result<bool, String> {
        match *e {
            Event::Hit { key, spot, .. } => {
                let Some(at) = self.live.get(&key) else {
                    return Err(format!("hit on key {key}, which is not cached"));
                };
                if at.spot != spot {
                    let (s, a) = (spot, at.spot);
                    return Err(format!(
                        "hit on key {key} at page {} x {} y {} ({}x{}), but it is at page {} x {} \
                         y {} ({}x{})",
                        s.page, s.x, s.y, s.width, s.height, a.page, a.x, a.y, a.width, a.height
                    ));
                }
                self.used.entry(key).or_insert(line);
                rc.hits += 1;
                Ok(true)
            }
            Event::Insert { key, spot, .. } => {
                if self.live.contains_key(&key) {
                    return Err(format!(
                        "insert of key {key}, which is cached: should be a hit"
                    ));
                }
                self.place(key, spot, (req.width, req.height))?;
                self.used.entry(key).or_insert(line);
                if req.width != req.height && spot.width == req.height {
                    rc.rotated += 1;
                }
                rc.misses += 1;
                rc.texels_built += u64::from(req.width) * u64::from(req.height);
                Ok(true)
            }
            Event::Reject { key, .. } => {
                if self.live.contains_key(&key) {
                    return Err(format!(
                        "reject of key {key}, which is cached: should be a hit"
                    ));
                }
                rc.rejects += 1;
                Ok(true)
            }
            Event::Evict { key, .. } => {
                if !self.live.contains_key(&key) {
                    return Err(format!("evict of key {key}, which is not cached"));
                }
                self.unused("evict", key)?;
                self.unplace(key);
                rc.evictions += 1;
                Ok(false)
            }
            Event::Move { key, spot, .. } => {
                if !self.live.contains_key(&key) {
                    return Err(format!("move of key {key}, which is not cached"));
                }
                self.unused("move", key)?;
                let old = self.unplace(key);
                // A move is no use: nothing reads the surface for it, so
                // it may be evicted or moved again in the same frame.
                self.place(key, spot, old.asked)?;
                rc.moves += 1;
                rc.moved_texels += u64::from(spot.width) * u64::from(spot.height);
                Ok(false)
            }
            Event::Divide {
                slab,
                y,
                width,
                height,
                ..
            } => {
                self.divide(slab, y, width, height)?;
                rc.divisions += 1;
                Ok(false)
            }
        }
    }
}

/// Checks `events` against `trace` and `pages`, reading the pages as
/// `geometry` says (no pages: places are not checked, as for the fluid
/// references).
pub fn check_log(
    trace: &[Request],
    pages: &[PageRow],
    events: &[Event],
    geometry: Geometry,
) -> Result<Recount, CheckError> {
    let mut st = State {
        geometry: (!pages.is_empty()).then_some(geometry),
        slabs: slabs_of(pages)?,
        live: HashMap::new(),
        used: HashMap::new(),
        waste: 0,
    };
    let recount_waste = st.geometry == Some(Geometry::Pages);
    let mut frame = None;
    let mut next = 0usize;
    let mut rc = Recount::default();
    for (i, e) in events.iter().enumerate() {
        let line = i as u64 + 2;
        let err = |why: String| CheckError { line, why };
        let Some(req) = trace.get(next) else {
            return Err(err("a line after every request was answered".into()));
        };
        if frame != Some(req.frame) {
            if frame.is_some() && recount_waste {
                rc.frame_waste.push(st.waste);
            }
            frame = Some(req.frame);
            st.used.clear();
        }
        serves(e, req, next).map_err(err)?;
        if st.apply(e, req, line, &mut rc).map_err(err)? {
            next += 1;
        }
    }
    if next != trace.len() {
        return Err(CheckError {
            line: 0,
            why: format!(
                "{} of {} requests have no answer",
                trace.len() - next,
                trace.len()
            ),
        });
    }
    if frame.is_some() && recount_waste {
        rc.frame_waste.push(st.waste);
    }
    rc.live = st.live.len() as u64;
    Ok(rc)
}

/// The most texels the pages file may describe in all: the checker keeps a
/// bit per texel, so a file of a few bytes must not claim more.
const MAX_PAGE_TEXELS: u64 = 1 << 31;

/// The longest line the log and pages readers take.
const MAX_LINE: usize = 4096;

/// Calls `row` with the fields and line number of every non-empty line after
/// the header, which must be `header`; each line must have `n` fields.
fn read_rows(
    mut reader: impl BufRead,
    header: &str,
    n: usize,
    mut row: impl FnMut(&[&str], u64) -> Result<(), CheckError>,
) -> Result<(), CheckError> {
    let mut buf = Vec::new();
    let mut line_no = 0u64;
    loop {
        buf.clear();
        line_no += 1;
        let err = |why: String| CheckError { line: line_no, why };
        let read = std::io::Read::take(reader.by_ref(), MAX_LINE as u64 + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| err(e.to_string()))?;
        if read == 0 {
            if line_no == 1 {
                return Err(err(format!("empty file: expected the header `{header}`")));
            }
            return Ok(());
        }
        if buf.len() > MAX_LINE {
            return Err(err(format!("line longer than {MAX_LINE} bytes")));
        }
        let line = std::str::from_utf8(&buf).map_err(|_| err("not UTF-8 text".into()))?;
        let line = line.trim_end_matches(['\n', '\r']);
        if line_no == 1 {
            expect_header(line, header, line_no)?;
        } else if !line.trim().is_empty() {
            row(&fields(line, n, line_no)?, line_no)?;
        }
    }
}

/// Reads a pages file (`page,y,height,width`).
pub fn read_pages(reader: impl BufRead) -> Result<Vec<PageRow>, CheckError> {
    let mut out = Vec::new();
    let mut texels = 0u64;
    read_rows(reader, "page,y,height,width", 4, |f, line_no| {
        let n = |j: usize| number::<u32>(f[j], line_no);
        let p = PageRow {
            page: n(0)?,
            y: n(1)?,
            height: n(2)?,
            width: n(3)?,
        };
        texels += u64::from(p.width) * u64::from(p.height);
        if texels > MAX_PAGE_TEXELS {
            return Err(CheckError {
                line: line_no,
                why: format!("the pages add up to more than {MAX_PAGE_TEXELS} texels"),
            });
        }
        out.push(p);
        Ok(())
    })?;
    Ok(out)
}

/// Reads an event log (`event,frame,key,page,x,y,width,height`).
pub fn read_log(reader: impl BufRead) -> Result<Vec<Event>, CheckError> {
    let mut out = Vec::new();
    read_rows(
        reader,
        "event,frame,key,page,x,y,width,height",
        8,
        |f, line_no| {
            let frame = number::<u64>(f[1], line_no)?;
            if f[0] == "divide" {
                let bad = |why: String| CheckError { line: line_no, why };
                if !f[2].is_empty() {
                    return Err(bad(format!("divide with key `{}`: its key is empty", f[2])));
                }
                let x: u32 = number(f[4], line_no)?;
                if x != 0 {
                    return Err(bad(format!(
                        "divide at x {x}: a page starts at column 0 of its slab"
                    )));
                }
                out.push(Event::Divide {
                    frame,
                    slab: number(f[3], line_no)?,
                    y: number(f[5], line_no)?,
                    width: number(f[6], line_no)?,
                    height: number(f[7], line_no)?,
                });
                return Ok(());
            }
            let key = number::<u64>(f[2], line_no)?;
            let spot = || -> Result<Spot, CheckError> {
                Ok(Spot {
                    page: number(f[3], line_no)?,
                    x: number(f[4], line_no)?,
                    y: number(f[5], line_no)?,
                    width: number(f[6], line_no)?,
                    height: number(f[7], line_no)?,
                })
            };
            out.push(match f[0] {
                "hit" => Event::Hit {
                    frame,
                    key,
                    spot: spot()?,
                },
                "insert" => Event::Insert {
                    frame,
                    key,
                    spot: spot()?,
                },
                "move" => Event::Move {
                    frame,
                    key,
                    spot: spot()?,
                },
                "evict" => Event::Evict { frame, key },
                "reject" => Event::Reject {
                    frame,
                    key,
                    width: number(f[6], line_no)?,
                    height: number(f[7], line_no)?,
                },
                other => {
                    return Err(CheckError {
                        line: line_no,
                        why: format!("unknown event `{other}`"),
                    });
                }
            });
            Ok(())
        },
    )?;
    Ok(out)
}

fn expect_header(line: &str, header: &str, line_no: u64) -> Result<(), CheckError> {
    if line.trim() == header {
        Ok(())
    } else {
        Err(CheckError {
            line: line_no,
            why: format!("expected the header `{header}`"),
        })
    }
}

fn fields(line: &str, n: usize, line_no: u64) -> Result<Vec<&str>, CheckError> {
    let f: Vec<&str> = line.split(',').map(str::trim).collect();
    if f.len() != n {
        return Err(CheckError {
            line: line_no,
            why: format!("{} fields, expected {n}", f.len()),
        });
    }
    Ok(f)
}

fn number<T: std::str::FromStr>(s: &str, line_no: u64) -> Result<T, CheckError> {
    s.parse().map_err(|_| CheckError {
        line: line_no,
        why: format!("`{s}` is not a valid number here"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::{write_log, write_pages};

    fn spot(page: u32, x: u32) -> Spot {
        Spot {
            page,
            x,
            y: 0,
            width: 8,
            height: 4,
        }
    }

    #[test]
    fn log_and_pages_round_trip() {
        let events = vec![
            Event::Insert {
                frame: 0,
                key: 1,
                spot: spot(0, 0),
            },
            Event::Hit {
                frame: 1,
                key: 1,
                spot: spot(0, 0),
            },
            Event::Evict { frame: 2, key: 1 },
            Event::Move {
                frame: 2,
                key: 3,
                spot: spot(1, 16),
            },
            Event::Divide {
                frame: 2,
                slab: 1,
                y: 8,
                width: 256,
                height: 24,
            },
            Event::Reject {
                frame: 2,
                key: 2,
                width: 9,
                height: 9,
            },
        ];
        let mut buf = Vec::new();
        write_log(&mut buf, &events).unwrap();
        assert_eq!(read_log(&buf[..]).unwrap(), events);
        let pages = vec![PageRow {
            page: 0,
            y: 0,
            height: 8,
            width: 256,
        }];
        let mut buf = Vec::new();
        write_pages(&mut buf, &pages).unwrap();
        assert_eq!(read_pages(&buf[..]).unwrap(), pages);
    }

    #[test]
    fn bad_files_name_the_line() {
        let e =
            read_log(&b"event,frame,key,page,x,y,width,height\nhit,0,1,0,0,0,8\n"[..]).unwrap_err();
        assert_eq!(e.line, 2);
        let e = read_log(&b"event,frame,key,page,x,y,width,height\nfly,0,1,0,0,0,8,4\n"[..])
            .unwrap_err();
        assert!(e.why.contains("unknown event"));
        let e = read_pages(&b"page,y,height,width\n0,0,40000,40000\n1,0,40000,40000\n"[..])
            .unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(read_pages(&b""[..]).is_err());
        let mut long = b"page,y,height,width\n".to_vec();
        long.extend(std::iter::repeat_n(b'1', 10_000));
        assert!(read_pages(&long[..]).unwrap_err().why.contains("longer"));
    }

    #[test]
    fn the_check_catches_what_a_log_must_not_do() {
        let trace = [
            Request {
                frame: 0,
                key: 1,
                width: 8,
                height: 4,
            },
            Request {
                frame: 0,
                key: 2,
                width: 8,
                height: 4,
            },
            Request {
                frame: 1,
                key: 3,
                width: 8,
                height: 4,
            },
        ];
        let pages = [PageRow {
            page: 0,
            y: 0,
            height: 4,
            width: 16,
        }];
        let ok = vec![
            Event::Insert {
                frame: 0,
                key: 1,
                spot: spot(0, 0),
            },
            Event::Insert {
                frame: 0,
                key: 2,
                spot: spot(0, 8),
            },
            Event::Evict { frame: 1, key: 1 },
            Event::Insert {
                frame: 1,
                key: 3,
                spot: spot(0, 0),
            },
        ];
        let rc = check_log(&trace, &pages, &ok, Geometry::Pages).unwrap();
        assert_eq!((rc.misses, rc.evictions, rc.live), (3, 1, 2));
        // Evicting a surface used in the same frame.
        let mut bad = ok.clone();
        bad[2] = Event::Evict { frame: 0, key: 1 };
        bad.swap(1, 2);
        assert!(check_log(&trace, &pages, &bad, Geometry::Pages).is_err());
        // An overlap.
        let mut bad = ok.clone();
        bad[1] = Event::Insert {
            frame: 0,
            key: 2,
            spot: spot(0, 4),
        };
        assert!(
            check_log(&trace, &pages, &bad, Geometry::Pages)
                .unwrap_err()
                .why
                .contains("overlaps")
        );
        // A surface leaving its page.
        let mut bad = ok.clone();
        bad[1] = Event::Insert {
            frame: 0,
            key: 2,
            spot: spot(0, 12),
        };
        assert!(
            check_log(&trace, &pages, &bad, Geometry::Pages)
                .unwrap_err()
                .why
                .contains("leaves")
        );
        // A request left unanswered.
        assert!(check_log(&trace, &pages, &ok[..2], Geometry::Pages).is_err());
    }

    // ----- handcrafted logs: one that keeps every rule, then one broken
    // copy per rule, each failing on the line that breaks it.

    /// Two slabs of 32 × 64.
    const PAGES: &str = "page,y,height,width\n0,0,64,32\n1,64,64,32\n";

    const TRACE: &str = "frame,key,width,height
0,1,8,4
0,2,16,8
0,3,4,12
1,1,8,4
1,4,8,4
2,5,30,30
2,3,4,12
";

    /// Divisions, a rotated surface, a move into a divided slab, evictions
    /// that empty two pages and a division that joins them. The waste at the
    /// end of each frame is in `good_log_waste_is_recounted`.
    const LOG: &str = "event,frame,key,page,x,y,width,height
divide,0,,0,0,0,32,16
divide,0,,0,0,16,32,8
insert,0,1,0,0,16,8,4
insert,0,2,0,8,16,16,8
insert,0,3,0,0,0,12,4
hit,1,1,0,0,16,8,4
divide,1,,1,0,0,32,4
move,1,3,1,0,0,12,4
insert,1,4,0,0,0,8,4
evict,2,2,,,,,
evict,2,1,,,,,
evict,2,4,,,,,
divide,2,,0,0,0,32,32
insert,2,5,0,0,0,30,30
hit,2,3,1,0,0,12,4
";

    fn run(log: &str, geometry: Geometry) -> Result<Recount, CheckError> {
        let trace = crate::trace::read_trace(TRACE.as_bytes()).unwrap();
        let pages = read_pages(PAGES.as_bytes()).unwrap();
        let events = read_log(log.as_bytes())?;
        check_log(&trace, &pages, &events, geometry)
    }

    /// `LOG` with line `n` (1-based, the header is 1) replaced by `text`.
    fn with_line(n: usize, text: &str) -> String {
        edit(|lines| lines[n - 1] = text.to_string())
    }

    fn edit(f: impl FnOnce(&mut Vec<String>)) -> String {
        let mut lines: Vec<String> = LOG.lines().map(String::from).collect();
        f(&mut lines);
        lines.join("\n") + "\n"
    }

    /// Checks `log` fails on `line` with a message containing `why`.
    fn fails(log: &str, line: u64, why: &str) {
        let e = run(log, Geometry::Pages).unwrap_err();
        assert_eq!(e.line, line, "{e}");
        assert!(e.why.contains(why), "{e}");
    }

    #[test]
    fn a_good_log_with_divisions_moves_and_rotation_passes() {
        let rc = run(LOG, Geometry::Pages).unwrap();
        assert_eq!(
            (rc.hits, rc.misses, rc.rejects, rc.evictions, rc.live),
            (2, 5, 0, 3, 2)
        );
        assert_eq!((rc.moves, rc.moved_texels, rc.divisions), (1, 48, 4));
        assert_eq!(rc.texels_built, 32 + 128 + 48 + 32 + 900);
        assert_eq!(rc.rotated, 1, "key 3, 4x12 stored 12x4");
    }

    #[test]
    fn good_log_waste_is_recounted() {
        let rc = run(LOG, Geometry::Pages).unwrap();
        // Frame 0: key 1 (8x4 in 8 rows) 32, key 2 (16x8 in 8) 0, key 3
        // rotated 12x4 in 16 rows 144. Frame 1: key 3 moved into a page of
        // 4 rows (0), key 4 8x4 in 16 rows 96. Frame 2: key 5 30x30 in 32
        // rows 60, key 3 still 0.
        assert_eq!(rc.frame_waste, vec![176, 32 + 96, 60]);
        let cache = 2 * 32 * 64;
        let mean = rc.mean_waste_pct(cache).unwrap();
        let by_hand = (176.0 + 128.0 + 60.0) / 3.0 * 100.0 / cache as f64;
        assert!((mean - by_hand).abs() < 1e-12, "{mean} {by_hand}");
    }

    #[test]
    fn a_surface_sits_at_the_top_row_of_its_page() {
        fails(
            &with_line(10, "insert,1,4,0,0,2,8,4"),
            10,
            "inside the page of rows 0..16, not at its top row",
        );
    }

    #[test]
    fn a_surface_lies_in_a_page() {
        // The divide on line 14 left rows 32..64 of slab 0 in no page.
        fails(
            &with_line(15, "insert,2,5,0,0,32,30,30"),
            15,
            "which no page holds",
        );
    }

    #[test]
    fn a_surface_is_no_taller_than_its_page() {
        fails(
            &with_line(6, "insert,0,3,0,24,16,4,12"),
            6,
            "12 rows tall, in the page of rows 16..24",
        );
    }

    #[test]
    fn a_surface_stays_inside_its_slab() {
        fails(&with_line(5, "insert,0,2,0,20,16,16,8"), 5, "leaves page 0");
    }

    #[test]
    fn a_division_cuts_no_live_surface() {
        // The division of line 14 before key 4, in rows 0..16, is evicted.
        let log = edit(|l| l.swap(12, 13));
        fails(&log, 13, "cuts the page of rows 0..16, where key 4 is live");
        // Also where the division is the same page again (keys 1 and 2 are
        // live in it; the smallest is named).
        let log = edit(|l| l.insert(5, "divide,0,,0,0,16,32,8".into()));
        fails(&log, 6, "where key 1 is live");
    }

    #[test]
    fn pages_do_not_overlap_in_the_arena() {
        let trace = crate::trace::read_trace(TRACE.as_bytes()).unwrap();
        let pages = read_pages(&b"page,y,height,width\n0,0,64,32\n1,63,64,32\n"[..]).unwrap();
        let events = read_log(LOG.as_bytes()).unwrap();
        let e = check_log(&trace, &pages, &events, Geometry::Pages).unwrap_err();
        assert_eq!(e.line, 0);
        assert!(
            e.why
                .contains("pages 0 (rows 0..64) and 1 (from row 63) overlap"),
            "{e}"
        );
    }

    #[test]
    fn places_far_out_of_range_are_errors_not_overflows() {
        let far = u32::MAX;
        fails(
            &with_line(4, &format!("insert,0,1,0,{far},16,8,4")),
            4,
            "leaves page 0",
        );
        fails(
            &with_line(4, &format!("insert,0,1,0,0,{far},8,4")),
            4,
            "leaves page 0",
        );
        fails(
            &with_line(3, &format!("divide,0,,0,0,{far},32,8")),
            3,
            "which has 64 rows",
        );
        fails(
            &with_line(3, &format!("divide,0,,0,0,16,32,{far}")),
            3,
            "which has 64 rows",
        );
    }

    #[test]
    fn a_division_spans_its_slab_and_fits_in_it() {
        fails(
            &with_line(2, "divide,0,,0,0,0,16,16"),
            2,
            "a page spans its slab",
        );
        fails(
            &with_line(3, "divide,0,,0,0,60,32,8"),
            3,
            "which has 64 rows",
        );
        fails(&with_line(3, "divide,0,,7,0,16,32,8"), 3, "slab 7");
    }

    #[test]
    fn no_two_surfaces_overlap() {
        fails(&with_line(5, "insert,0,2,0,4,16,16,8"), 5, "overlaps");
        // A move onto a live surface.
        fails(&with_line(9, "move,1,3,0,8,16,12,4"), 9, "overlaps");
    }

    #[test]
    fn nothing_used_this_frame_is_evicted() {
        fails(
            &with_line(8, "evict,1,1,,,,,"),
            8,
            "evict of key 1, used in this frame (line 7)",
        );
    }

    #[test]
    fn nothing_used_this_frame_is_moved() {
        fails(
            &with_line(9, "move,1,1,1,0,0,8,4"),
            9,
            "move of key 1, used in this frame (line 7)",
        );
        // A move is no use: the surface may move again in the same frame.
        let log = edit(|l| {
            l.insert(9, "move,1,3,1,12,0,12,4".into());
            l.insert(10, "move,1,3,1,0,0,12,4".into());
        });
        run(&log, Geometry::Pages).unwrap();
        // In the next frame it may move again.
        let log = edit(|l| l.insert(11, "move,2,3,1,12,0,12,4".into()))
            .replace("hit,2,3,1,0,0,12,4", "hit,2,3,1,12,0,12,4");
        run(&log, Geometry::Pages).unwrap();
    }

    #[test]
    fn a_hit_reports_where_the_surface_is() {
        fails(
            &with_line(7, "hit,1,1,0,1,16,8,4"),
            7,
            "but it is at page 0 x 0 y 16 (8x4)",
        );
        fails(&with_line(7, "hit,1,1,0,0,16,4,8"), 7, "(4x8), but it is");
        // A moved surface is found where it moved to.
        fails(
            &with_line(16, "hit,2,3,0,0,0,12,4"),
            16,
            "but it is at page 1 x 0 y 0",
        );
    }

    #[test]
    fn a_stored_size_is_the_request_or_its_transpose() {
        fails(
            &with_line(4, "insert,0,1,0,0,16,8,3"),
            4,
            "key 1 stored as 8x3, but it is 8x4",
        );
        fails(
            &with_line(9, "move,1,3,1,0,0,6,8"),
            9,
            "key 3 stored as 6x8, but it is 4x12",
        );
        // Rotated back on a move is fine.
        let log = with_line(8, "divide,1,,1,0,0,32,12");
        let log = log
            .replace("move,1,3,1,0,0,12,4", "move,1,3,1,0,0,4,12")
            .replace("hit,2,3,1,0,0,12,4", "hit,2,3,1,0,0,4,12");
        run(&log, Geometry::Pages).unwrap();
    }

    #[test]
    fn every_request_is_answered_once_in_order() {
        fails(&with_line(7, "insert,1,1,0,8,0,8,4"), 7, "should be a hit");
        fails(&with_line(4, "insert,0,2,0,0,16,16,8"), 4, "asks for key 1");
        fails(
            &with_line(4, "insert,1,1,0,0,16,8,4"),
            4,
            "request 1 is in frame 0",
        );
        let log = edit(|l| l.push("hit,2,5,0,0,0,30,30".into()));
        fails(&log, 17, "after every request was answered");
        let log = edit(|l| {
            l.pop();
        });
        let e = run(&log, Geometry::Pages).unwrap_err();
        assert_eq!(
            (e.line, e.why.as_str()),
            (0, "1 of 7 requests have no answer")
        );
    }

    #[test]
    fn a_2d_atlas_takes_any_row_and_no_division() {
        let pages = read_pages(&b"page,y,height,width\n0,0,64,64\n"[..]).unwrap();
        let trace = crate::trace::read_trace(&b"frame,key,width,height\n0,1,8,4\n"[..]).unwrap();
        let log = read_log(&b"event,frame,key,page,x,y,width,height\ninsert,0,1,0,3,5,8,4\n"[..])
            .unwrap();
        let rc = check_log(&trace, &pages, &log, Geometry::Atlas).unwrap();
        assert!(rc.frame_waste.is_empty() && rc.mean_waste_pct(4096).is_none());
        let e = check_log(&trace, &pages, &log, Geometry::Pages).unwrap_err();
        assert!(e.why.contains("not at its top row"), "{e}");
        let e = run(LOG, Geometry::Atlas).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.why.contains("2-D atlases"), "{e}");
    }

    #[test]
    fn a_divide_line_has_no_key_and_starts_at_column_0() {
        let e = read_log(with_line(2, "divide,0,9,0,0,0,32,16").as_bytes()).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.why.contains("its key is empty"), "{e}");
        let e = read_log(with_line(3, "divide,0,,0,4,16,32,8").as_bytes()).unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.why.contains("column 0"), "{e}");
    }
}
