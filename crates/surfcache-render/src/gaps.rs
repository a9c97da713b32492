//! Gaps in the map's own geometry, filled from the nearest covered pixel.
//!
//! Some maps leave space between their faces that the compiler never
//! closed: a floor patch whose curved edge stops 16 units short of the
//! curved wall around it (pul1ctf), two arch faces up to 1/8 unit apart
//! (czest2ctf), a ramp with no face on one side (oa_koth1). The eye sees
//! through such a gap into the solid behind it, where the file has no face
//! at all; Quake 3 shows whatever its frame buffer held there (the "hall of
//! mirrors"). The renderer fills each such pixel with the colour of the
//! nearest pixel that a piece or the sky covers, along its row or its
//! column, whichever is nearer: a crack takes the colour of the faces on
//! either side of it. Those pixels are counted apart
//! ([`crate::FrameStats::gap_pixels`]), and only a pixel that nothing
//! covers in its row and its column stays a hole
//! ([`crate::FrameStats::holes`]).
//!
//! The fill only copies colours: it never hides a face the renderer lost.
//! The render crate's `holes` test renders every gap it finds again with
//! the fill off and casts the ray of each gap pixel against every triangle
//! of the map file: a ray that crosses a face is the renderer's hole, and
//! fails the test.
//!
//! The work is done only in frames that have gaps (the id pass counts
//! them), over the rows from the first gap to the last: two passes down and
//! up the columns, each keeping one row of "nearest covered pixel so far".

use crate::raster::{NONE, Runs};

/// What [`fill_gaps`] did: pixels filled, and pixels left as holes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Filled {
    pub gaps: u64,
    pub holes: u64,
}

/// The nearest covered pixel found so far for one gap pixel: its distance
/// in pixels and its colour.
#[derive(Clone, Copy)]
struct Nearest<P> {
    distance: u32,
    color: Option<P>,
}

impl<P: Copy> Nearest<P> {
    const NONE: Self = Nearest {
        distance: u32::MAX,
        color: None,
    };

    /// Keeps the nearer of the two; on a tie, the one found first.
    fn offer(&mut self, distance: u32, color: Option<P>) {
        if color.is_some() && distance < self.distance {
            *self = Nearest { distance, color };
        }
    }
}

/// Fills the pixels of `pixels` (a `width`-wide frame whose rows `runs`
/// describes) that no polygon owns (runs of [`NONE`]) with the colour of the
/// nearest owned pixel in the same row or column. Generic over the pixel
/// type: the fill only copies pixels.
pub(crate) fn fill_gaps<P: Copy>(runs: &Runs, width: usize, pixels: &mut [P]) -> Filled {
    let height = runs.height();
    assert_eq!(pixels.len(), width * height, "runs of another frame size");
    let gap_rows: Vec<usize> = (0..height)
        .filter(|&y| runs.row(y).iter().any(|r| r.id == NONE))
        .collect();
    let (Some(&first), Some(&last)) = (gap_rows.first(), gap_rows.last()) else {
        return Filled::default();
    };

    // Every gap pixel in row-major order, with the nearest covered pixel
    // along its row (the runs either side of its gap).
    let mut gaps: Vec<(usize, Nearest<P>)> = Vec::new();
    for &y in &gap_rows {
        let row = &pixels[y * width..(y + 1) * width];
        for r in runs.row(y).iter().filter(|r| r.id == NONE) {
            let (x0, x1) = (usize::from(r.x0), usize::from(r.x1));
            let left = x0.checked_sub(1).map(|x| row[x]);
            let right = row.get(x1).copied();
            for x in x0..x1 {
                let mut n = Nearest::NONE;
                n.offer((x + 1 - x0) as u32, left);
                n.offer((x1 - x) as u32, right);
                gaps.push((y * width + x, n));
            }
        }
    }

    // Down the columns, then up: `seen[x]` is the nearest covered pixel of
    // column `x` in the rows passed so far, `since[x]` how many rows ago.
    let mut seen: Vec<Option<P>> = vec![None; width];
    let mut since: Vec<u32> = vec![0; width];
    let mut column_pass = |ys: &mut dyn Iterator<Item = usize>,
                           start: Option<usize>,
                           gaps: &mut [(usize, Nearest<P>)],
                           reversed: bool| {
        for x in 0..width {
            seen[x] = start.map(|y| pixels[y * width + x]);
            since[x] = 0;
        }
        let mut g = if reversed { gaps.len() } else { 0 };
        for y in ys {
            let mut x = 0;
            for r in runs.row(y) {
                let (x0, x1) = (usize::from(r.x0), usize::from(r.x1));
                if r.id != NONE {
                    for (xs, s) in (x0..x1).zip(&mut since[x0..x1]) {
                        seen[xs] = Some(pixels[y * width + xs]);
                        *s = 0;
                    }
                } else {
                    for s in &mut since[x0..x1] {
                        *s = s.saturating_add(1);
                    }
                }
                x = x1;
            }
            debug_assert_eq!(x, width, "runs cover the row");
            // This row's gap pixels: a contiguous slice of `gaps`.
            if reversed {
                while g > 0 && gaps[g - 1].0 / width == y {
                    g -= 1;
                    let (i, n) = &mut gaps[g];
                    n.offer(since[*i % width], seen[*i % width]);
                }
            } else {
                while g < gaps.len() && gaps[g].0 / width == y {
                    let (i, n) = &mut gaps[g];
                    n.offer(since[*i % width], seen[*i % width]);
                    g += 1;
                }
            }
        }
    };
    let above = first.checked_sub(1);
    let below = (last + 1 < height).then_some(last + 1);
    column_pass(&mut (first..=last), above, &mut gaps, false);
    column_pass(&mut (first..=last).rev(), below, &mut gaps, true);

    let mut filled = Filled::default();
    for (i, n) in gaps {
        match n.color {
            Some(c) => {
                pixels[i] = c;
                filled.gaps += 1;
            }
            None => filled.holes += 1,
        }
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{Run, Runs};

    /// Runs from a map of ids: `.` is no polygon, a digit a polygon.
    fn runs_of(rows: &[&str]) -> Runs {
        let mut out = Vec::new();
        let mut starts = vec![0];
        for row in rows {
            let ids: Vec<u32> = row
                .bytes()
                .map(|b| if b == b'.' { NONE } else { u32::from(b - b'0') })
                .collect();
            let mut x0 = 0;
            for x in 1..=ids.len() {
                if x == ids.len() || ids[x] != ids[x0] {
                    out.push(Run {
                        x0: x0 as u16,
                        x1: x as u16,
                        id: ids[x0],
                    });
                    x0 = x;
                }
            }
            starts.push(out.len());
        }
        Runs::from_parts(out, starts)
    }

    /// The reference: for every gap pixel, scan the four directions one
    /// pixel at a time; the nearest wins, a tie goes to the first of left,
    /// right, up, down (the order in which the fill offers them).
    fn reference(rows: &[&str], pixels: &[u32]) -> (Vec<u32>, Filled) {
        let (w, h) = (rows[0].len(), rows.len());
        let covered = |x: usize, y: usize| rows[y].as_bytes()[x] != b'.';
        let mut out = pixels.to_vec();
        let mut f = Filled::default();
        for y in 0..h {
            for x in 0..w {
                if covered(x, y) {
                    continue;
                }
                let mut best: Option<(usize, u32)> = None;
                let mut offer = |d: usize, c: u32| {
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, c));
                    }
                };
                if let Some(d) = (1..=x).find(|&d| covered(x - d, y)) {
                    offer(d, pixels[y * w + x - d]);
                }
                if let Some(d) = (1..w - x).find(|&d| covered(x + d, y)) {
                    offer(d, pixels[y * w + x + d]);
                }
                if let Some(d) = (1..=y).find(|&d| covered(x, y - d)) {
                    offer(d, pixels[(y - d) * w + x]);
                }
                if let Some(d) = (1..h - y).find(|&d| covered(x, y + d)) {
                    offer(d, pixels[(y + d) * w + x]);
                }
                match best {
                    Some((_, c)) => {
                        out[y * w + x] = c;
                        f.gaps += 1;
                    }
                    None => f.holes += 1,
                }
            }
        }
        (out, f)
    }

    fn check(rows: &[&str]) {
        let w = rows[0].len();
        let pixels: Vec<u32> = (0..(w * rows.len()) as u32).map(|i| i * 7 + 1).collect();
        let (want, want_f) = reference(rows, &pixels);
        let mut got = pixels.clone();
        let f = fill_gaps(&runs_of(rows), w, &mut got);
        assert_eq!(f, want_f, "{rows:?}");
        assert_eq!(got, want, "{rows:?}");
    }

    #[test]
    fn nothing_to_fill() {
        check(&["1122", "1122"]);
    }

    #[test]
    fn a_crack_takes_its_sides_colour() {
        check(&["11.22", "11.22", "11.22"]);
        check(&["11111", ".....", "22222"]);
        check(&["1111111", "1.....1", "1.....1", "1111111"]);
    }

    #[test]
    fn gaps_at_the_frame_edges() {
        check(&[".1", "..", "2."]);
        check(&["....", "..3.", "...."]);
        check(&["..", ".."]);
    }

    #[test]
    fn against_the_reference_on_random_maps() {
        let mut rng = crate::test_rng::Rng(0x2545_F491_4F6C_DD1D);
        let mut next = || rng.next();
        for _ in 0..400 {
            let (w, h) = (1 + next() as usize % 9, 1 + next() as usize % 7);
            let holes = next() % 100;
            let rows: Vec<String> = (0..h)
                .map(|_| {
                    (0..w)
                        .map(|_| {
                            if next() % 100 < holes {
                                '.'
                            } else {
                                char::from(b'0' + (next() % 3) as u8)
                            }
                        })
                        .collect()
                })
                .collect();
            let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
            check(&rows);
        }
    }
}
