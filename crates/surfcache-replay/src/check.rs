//! The consistency check every allocator's log must pass: the log is read
//! against the trace and the pages, with an occupancy bitmap per page.
//!
//! - every request is answered by exactly one `hit`, `insert` or `reject`,
//!   in trace order, with its frame and key; `evict` and `move` lines carry
//!   the frame of the request they serve;
//! - a request whose key is live is a `hit` at the place it was put; one
//!   whose key is not live is an `insert` or a `reject`;
//! - an insert has the requested size (or its transpose), lies inside its
//!   page and overlaps no live surface;
//! - an evicted key is live and was not used in the current frame;
//! - the recount of the log is returned, to compare with the summary.

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::io::BufRead;

use crate::replay::{Event, PageRow, Spot};
use crate::trace::Request;

/// What the log adds up to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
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
    /// Sum of inserted areas.
    pub texels_built: u64,
    /// Surfaces live at the end.
    pub live: u64,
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
    height: u32,
    bits: Vec<u64>,
}

impl Bitmap {
    fn new(width: u32, height: u32) -> Self {
        let n = (width as usize * height as usize).div_ceil(64);
        Bitmap {
            width,
            height,
            bits: vec![0; n],
        }
    }

    /// Sets (or clears) the rectangle; returns false if, when setting, a bit
    /// was already set.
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

/// Checks `events` against `trace` and `pages` (no pages: geometry is not
/// checked, as for the fluid references).
pub fn check_log(
    trace: &[Request],
    pages: &[PageRow],
    events: &[Event],
) -> Result<Recount, CheckError> {
    let mut maps: HashMap<u32, Bitmap> = pages
        .iter()
        .map(|p| (p.page, Bitmap::new(p.width, p.height)))
        .collect();
    if maps.len() != pages.len() {
        return Err(CheckError {
            line: 0,
            why: "the pages file lists a page twice".into(),
        });
    }
    let geometry = !pages.is_empty();
    let mut live: HashMap<u64, Spot> = HashMap::new();
    let mut used: HashSet<u64> = HashSet::new();
    let mut frame = None;
    let mut next = 0usize;
    let mut rc = Recount::default();
    for (i, e) in events.iter().enumerate() {
        let line = i as u64 + 2;
        let err = |why: String| CheckError { line, why };
        let Some(req) = trace.get(next) else {
            return Err(err("more answers than requests in the trace".into()));
        };
        if frame != Some(req.frame) {
            frame = Some(req.frame);
            used.clear();
        }
        let (ev_frame, ev_key) = match *e {
            Event::Hit { frame, key, .. }
            | Event::Insert { frame, key, .. }
            | Event::Evict { frame, key }
            | Event::Reject { frame, key, .. }
            | Event::Move { frame, key, .. } => (frame, key),
        };
        if ev_frame != req.frame {
            return Err(err(format!(
                "frame {ev_frame}, but request {} is in frame {}",
                next + 1,
                req.frame
            )));
        }
        let answers = matches!(
            e,
            Event::Hit { .. } | Event::Insert { .. } | Event::Reject { .. }
        );
        if answers && ev_key != req.key {
            return Err(err(format!(
                "answers key {ev_key}, but request {} asks for key {}",
                next + 1,
                req.key
            )));
        }
        match *e {
            Event::Hit { key, spot, .. } => {
                let Some(at) = live.get(&key) else {
                    return Err(err(format!("hit on key {key}, which is not cached")));
                };
                if (at.page, at.x, at.y) != (spot.page, spot.x, spot.y) {
                    return Err(err(format!(
                        "hit on key {key} at page {} x {} y {}, but it was put at page {} x {} y {}",
                        spot.page, spot.x, spot.y, at.page, at.x, at.y
                    )));
                }
                used.insert(key);
                rc.hits += 1;
                next += 1;
            }
            Event::Insert { key, spot, .. } => {
                if live.contains_key(&key) {
                    return Err(err(format!(
                        "insert of key {key}, which is cached: should be a hit"
                    )));
                }
                let size = (spot.width, spot.height);
                if size != (req.width, req.height) && size != (req.height, req.width) {
                    return Err(err(format!(
                        "insert of {}x{} for a request of {}x{}",
                        spot.width, spot.height, req.width, req.height
                    )));
                }
                if geometry {
                    place(&mut maps, &spot).map_err(err)?;
                }
                live.insert(key, spot);
                used.insert(key);
                rc.misses += 1;
                rc.texels_built += u64::from(req.width) * u64::from(req.height);
                next += 1;
            }
            Event::Reject { key, .. } => {
                if live.contains_key(&key) {
                    return Err(err(format!(
                        "reject of key {key}, which is cached: should be a hit"
                    )));
                }
                rc.rejects += 1;
                next += 1;
            }
            Event::Evict { key, .. } => {
                let Some(at) = live.remove(&key) else {
                    return Err(err(format!("evict of key {key}, which is not cached")));
                };
                if used.contains(&key) {
                    return Err(err(format!("evict of key {key}, used in this frame")));
                }
                if geometry {
                    unplace(&mut maps, &at);
                }
                rc.evictions += 1;
            }
            Event::Move { key, spot, .. } => {
                let Some(at) = live.get(&key).copied() else {
                    return Err(err(format!("move of key {key}, which is not cached")));
                };
                if (spot.width, spot.height) != (at.width, at.height)
                    && (spot.width, spot.height) != (at.height, at.width)
                {
                    return Err(err(format!("move of key {key} changes its size")));
                }
                if geometry {
                    unplace(&mut maps, &at);
                    place(&mut maps, &spot).map_err(err)?;
                }
                live.insert(key, spot);
                rc.moves += 1;
            }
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
    rc.live = live.len() as u64;
    Ok(rc)
}

fn place(maps: &mut HashMap<u32, Bitmap>, s: &Spot) -> Result<(), String> {
    let Some(map) = maps.get_mut(&s.page) else {
        return Err(format!("page {} is not in the pages file", s.page));
    };
    if s.x + u32::from(s.width) > map.width || s.y + u32::from(s.height) > map.height {
        return Err(format!(
            "{}x{} at x {} y {} leaves page {} of {}x{}",
            s.width, s.height, s.x, s.y, s.page, map.width, map.height
        ));
    }
    if !map.mark(s, true) {
        return Err(format!(
            "{}x{} at page {} x {} y {} overlaps a live surface",
            s.width, s.height, s.page, s.x, s.y
        ));
    }
    Ok(())
}

fn unplace(maps: &mut HashMap<u32, Bitmap>, s: &Spot) {
    if let Some(map) = maps.get_mut(&s.page) {
        map.mark(s, false);
    }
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
        let rc = check_log(&trace, &pages, &ok).unwrap();
        assert_eq!((rc.misses, rc.evictions, rc.live), (3, 1, 2));
        // Evicting a surface used in the same frame.
        let mut bad = ok.clone();
        bad[2] = Event::Evict { frame: 0, key: 1 };
        bad.swap(1, 2);
        assert!(check_log(&trace, &pages, &bad).is_err());
        // An overlap.
        let mut bad = ok.clone();
        bad[1] = Event::Insert {
            frame: 0,
            key: 2,
            spot: spot(0, 4),
        };
        assert!(
            check_log(&trace, &pages, &bad)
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
            check_log(&trace, &pages, &bad)
                .unwrap_err()
                .why
                .contains("leaves")
        );
        // A request left unanswered.
        assert!(check_log(&trace, &pages, &ok[..2]).is_err());
    }
}
