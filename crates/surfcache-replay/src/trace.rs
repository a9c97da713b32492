//! The trace contract: CSV `frame,key,width,height` with a header.
//!
//! `frame` never decreases; `key` is an opaque unsigned 64-bit id of one
//! surface at one mip level; `width` and `height` are 1..=256. A key names
//! one surface of one size: a key that comes back with another size is
//! refused, naming the line (the cache would treat it as a changed surface,
//! so a replay of such a trace would not measure what it claims to).
//! `FORMATS.md` at the root of the repository is the reference.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::fmt;
use std::io::{self, BufRead, Read, Write};

/// One request of a trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Request {
    /// Frame of the request (never decreasing along a trace).
    pub frame: u64,
    /// Surface id (a surface at one mip level).
    pub key: u64,
    /// Width in texels, 1..=256.
    pub width: u16,
    /// Height in texels, 1..=256.
    pub height: u16,
}

/// The largest surface side a trace may name.
pub const MAX_SIDE: u16 = 256;

/// What is wrong with a trace, and where.
#[derive(Debug)]
pub enum TraceError {
    /// Reading failed.
    Io(io::Error),
    /// A line is malformed.
    Line {
        /// 1-based line number.
        line: u64,
        /// The field at fault (`frame`, `key`, `width`, `height`, or `row`).
        field: &'static str,
        /// What is wrong.
        why: String,
    },
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TraceError::Io(e) => write!(f, "reading the trace: {e}"),
            TraceError::Line { line, field, why } => {
                write!(f, "trace line {line}, field `{field}`: {why}")
            }
        }
    }
}

impl std::error::Error for TraceError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TraceError::Io(e) => Some(e),
            TraceError::Line { .. } => None,
        }
    }
}

impl From<io::Error> for TraceError {
    fn from(e: io::Error) -> Self {
        TraceError::Io(e)
    }
}

/// The longest line accepted: a real row is under 60 bytes.
const MAX_LINE: usize = 4096;

/// Reads a whole trace. Lines are bounded in length, so memory grows with
/// the number of rows and nothing else.
pub fn read_trace(mut reader: impl BufRead) -> Result<Vec<Request>, TraceError> {
    let mut out = Vec::new();
    let mut buf = Vec::new();
    let mut line_no = 0u64;
    let mut last_frame = 0u64;
    // Each key's size and the line that first gave it.
    let mut sizes: HashMap<u64, (u16, u16, u64)> = HashMap::new();
    loop {
        buf.clear();
        let n = Read::take(reader.by_ref(), MAX_LINE as u64 + 1).read_until(b'\n', &mut buf)?;
        if n == 0 {
            break;
        }
        line_no += 1;
        if buf.len() > MAX_LINE {
            return Err(bad(
                line_no,
                "row",
                format!("line longer than {MAX_LINE} bytes"),
            ));
        }
        let text = std::str::from_utf8(&buf)
            .map_err(|_| bad(line_no, "row", "not UTF-8 text".into()))?
            .trim_end_matches(['\n', '\r']);
        if line_no == 1 {
            if text.trim() != "frame,key,width,height" {
                return Err(bad(
                    line_no,
                    "row",
                    format!(
                        "expected the header `frame,key,width,height`, found {:?}",
                        text.chars().take(60).collect::<String>()
                    ),
                ));
            }
            continue;
        }
        if text.trim().is_empty() {
            continue;
        }
        let mut fields = text.split(',');
        let mut next = |name: &'static str| {
            fields
                .next()
                .map(str::trim)
                .ok_or_else(|| bad(line_no, name, "missing".into()))
        };
        let frame = parse_u64(next("frame")?, line_no, "frame")?;
        let key = parse_u64(next("key")?, line_no, "key")?;
        let width = parse_side(next("width")?, line_no, "width")?;
        let height = parse_side(next("height")?, line_no, "height")?;
        if fields.next().is_some() {
            return Err(bad(line_no, "row", "more than four fields".into()));
        }
        if frame < last_frame {
            return Err(bad(
                line_no,
                "frame",
                format!("frame {frame} comes after frame {last_frame}; frames never decrease"),
            ));
        }
        last_frame = frame;
        match sizes.entry(key) {
            Entry::Vacant(v) => {
                v.insert((width, height, line_no));
            }
            Entry::Occupied(o) => {
                let &(w, h, first) = o.get();
                if (w, h) != (width, height) {
                    return Err(bad(
                        line_no,
                        "width",
                        format!(
                            "key {key} is {width}x{height} here but {w}x{h} on line {first}; \
                             a key names one surface of one size"
                        ),
                    ));
                }
            }
        }
        out.push(Request {
            frame,
            key,
            width,
            height,
        });
    }
    if line_no == 0 {
        return Err(bad(1, "row", "the trace is empty (no header)".into()));
    }
    Ok(out)
}

fn bad(line: u64, field: &'static str, why: String) -> TraceError {
    TraceError::Line { line, field, why }
}

fn parse_u64(s: &str, line: u64, field: &'static str) -> Result<u64, TraceError> {
    s.parse::<u64>().map_err(|_| {
        bad(
            line,
            field,
            format!("`{s}` is not an unsigned 64-bit integer"),
        )
    })
}

fn parse_side(s: &str, line: u64, field: &'static str) -> Result<u16, TraceError> {
    let v = parse_u64(s, line, field)?;
    if v == 0 || v > u64::from(MAX_SIDE) {
        return Err(bad(line, field, format!("{v} is outside 1..={MAX_SIDE}")));
    }
    Ok(v as u16)
}

/// Writes a trace with its header.
pub fn write_trace(mut w: impl Write, requests: &[Request]) -> io::Result<()> {
    writeln!(w, "frame,key,width,height")?;
    for r in requests {
        writeln!(w, "{},{},{},{}", r.frame, r.key, r.width, r.height)?;
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(s: &str) -> Result<Vec<Request>, TraceError> {
        read_trace(s.as_bytes())
    }

    #[test]
    fn round_trip() {
        let reqs = vec![
            Request {
                frame: 0,
                key: 17,
                width: 64,
                height: 32,
            },
            Request {
                frame: 2,
                key: u64::MAX,
                width: 1,
                height: 256,
            },
        ];
        let mut buf = Vec::new();
        write_trace(&mut buf, &reqs).unwrap();
        assert_eq!(read_trace(&buf[..]).unwrap(), reqs);
    }

    #[test]
    fn a_key_keeps_its_size() {
        // The same size again, in any frame, is fine; transposed is not.
        let ok = read("frame,key,width,height\n0,1,4,8\n0,2,8,4\n3,1,4,8\n").unwrap();
        assert_eq!(ok.len(), 3);
        let e = read("frame,key,width,height\n0,1,4,8\n0,2,8,4\n3,1,8,4\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "trace line 4, field `width`: key 1 is 8x4 here but 4x8 on line 2; \
             a key names one surface of one size"
        );
    }

    #[test]
    fn bad_rows_name_line_and_field() {
        let cases = [
            ("", "row"),
            ("frame,key\n", "row"),
            ("frame,key,width,height\n0,1,0,4\n", "width"),
            ("frame,key,width,height\n0,1,4,257\n", "height"),
            ("frame,key,width,height\n0,-1,4,4\n", "key"),
            ("frame,key,width,height\n3,1,4,4\n2,1,4,4\n", "frame"),
            ("frame,key,width,height\n0,1,4\n", "height"),
            ("frame,key,width,height\n0,1,4,4,5\n", "row"),
            ("frame,key,width,height\nx,1,4,4\n", "frame"),
            ("frame,key,width,height\n0,1,4,4\n1,1,4,8\n", "width"),
        ];
        for (text, field) in cases {
            match read(text) {
                Err(TraceError::Line { field: f, .. }) => assert_eq!(f, field, "{text:?}"),
                other => panic!("{text:?}: {other:?}"),
            }
        }
        let e = read("frame,key,width,height\n0,1,4,4\n0,1,4,0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "trace line 3, field `height`: 0 is outside 1..=256"
        );
    }
}
