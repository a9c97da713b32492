//! Bitmap text: an 8×8 font for labels and HUDs (printable ASCII, from the
//! `font8x8` crate's public-domain glyphs), and a 3×5 font of digits and a
//! few capitals for page labels, which must fit beside pages 8 rows tall.
//!
//! Text is drawn one pixel per glyph bit, without a background: callers
//! put a [`Canvas::blend`] panel behind it where the picture is busy.

use crate::canvas::{Canvas, Color};

/// Advance of one character of [`text`], pixels.
pub const ADVANCE: i32 = 8;
/// Height of one line of [`text`], with a pixel of leading, pixels.
pub const LINE: i32 = 9;

/// Draws `s` with its top-left at `(x, y)` in the 8×8 font; characters
/// outside printable ASCII show as `?`. Returns the `x` after the last
/// character.
pub fn text(canvas: &mut Canvas<'_>, x: i32, y: i32, s: &str, color: Color) -> i32 {
    let mut cx = x;
    for ch in s.chars() {
        let code = if (' '..='~').contains(&ch) { ch } else { '?' } as usize;
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        for (row, bits) in glyph.iter().enumerate() {
            // Bit 0 is the leftmost pixel.
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    canvas.put(cx + col, y + row as i32, color);
                }
            }
        }
        cx += ADVANCE;
    }
    cx
}

/// Width of `s` in the 8×8 font, pixels.
pub fn text_width(s: &str) -> u32 {
    s.chars().count() as u32 * ADVANCE as u32
}

/// Advance of one character of [`tiny`], pixels.
pub const TINY_ADVANCE: i32 = 4;

/// Draws `s` with its top-left at `(x, y)` in the 3×5 font: digits and the
/// capitals `A C E G L M P R S U`; anything else is blank.
pub fn tiny(canvas: &mut Canvas<'_>, x: i32, y: i32, s: &str, color: Color) {
    for (i, ch) in s.chars().enumerate() {
        for (row, bits) in tiny_glyph(ch).iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    canvas.put(x + i as i32 * TINY_ADVANCE + col, y + row as i32, color);
                }
            }
        }
    }
}

/// Rows of a 3×5 glyph, the high bit of the three leftmost.
fn tiny_glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 3, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'A' => [2, 5, 7, 5, 5],
        'C' => [7, 4, 4, 4, 7],
        'E' => [7, 4, 6, 4, 7],
        'G' => [7, 4, 5, 5, 7],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'P' => [7, 5, 7, 4, 4],
        'R' => [6, 5, 6, 5, 5],
        'S' => [7, 4, 7, 1, 7],
        'U' => [5, 5, 5, 5, 7],
        _ => [0; 5],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lit(px: &[u32], w: usize, x0: usize, x1: usize) -> usize {
        px.chunks(w)
            .map(|row| row[x0..x1].iter().filter(|&&p| p != 0).count())
            .sum()
    }

    #[test]
    fn text_draws_each_glyph_in_its_own_cell() {
        let (w, h) = (24usize, 8usize);
        let mut px = vec![0u32; w * h];
        let mut c = Canvas::new(&mut px, w as u32, h as u32).unwrap();
        let end = text(&mut c, 0, 0, "I I", Color(1));
        assert_eq!(end, 24);
        assert_eq!(text_width("I I"), 24);
        // Two identical glyphs, a blank between them.
        let first = lit(&px, w, 0, 8);
        assert!(first > 0);
        assert_eq!(lit(&px, w, 8, 16), 0);
        assert_eq!(lit(&px, w, 16, 24), first);
    }

    #[test]
    fn tiny_digits_differ() {
        let glyphs: Vec<[u8; 5]> = ('0'..='9').map(tiny_glyph).collect();
        for (i, a) in glyphs.iter().enumerate() {
            for b in &glyphs[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }
}
