//! The article's Figure 3: a picture of the cache's pages.
//!
//! Pages are drawn top to bottom at one pixel per texel, in columns of at
//! most `COLUMN_ROWS` rows, each page labelled on its left with its height.
//! Surfaces are outlined in green, the waste above them is red and the
//! free gaps purple. On the right, a graph of use per height class, small
//! pages (left) to large (right): the share of the class's texels holding
//! surfaces (green), wasted (red) and free (purple).

use std::fs::File;
use std::hash::Hash;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use surfcache::{ClassStats, PageView};

const COLUMN_ROWS: u32 = 1024;
const MAX_COLUMNS: u32 = 8;
const LABEL: u32 = 16;
const GAP: u32 = 6;
const GRAPH_W: u32 = 260;

const SURFACE: Rgb<u8> = Rgb([24, 40, 28]);
const OUTLINE: Rgb<u8> = Rgb([60, 220, 90]);
const WASTE: Rgb<u8> = Rgb([200, 40, 40]);
const FREE: Rgb<u8> = Rgb([120, 50, 150]);
const BACKGROUND: Rgb<u8> = Rgb([16, 16, 16]);
const TEXT: Rgb<u8> = Rgb([220, 220, 220]);

/// Draws the pages and the per-class graph as a PNG into `out` (the file at
/// `path`, opened before the work by [`crate::output::create`]).
/// Returns how many pages were drawn (the rest did not fit).
pub fn write_debugger<'a, K: Hash + Eq + Clone + 'a>(
    path: &Path,
    mut out: BufWriter<File>,
    pages: impl Iterator<Item = PageView<'a, K>>,
    classes: impl Iterator<Item = ClassStats>,
) -> Result<usize> {
    let pages: Vec<PageView<'a, K>> = pages.collect();
    let classes: Vec<ClassStats> = classes.collect();
    let page_width = pages.first().map_or(256, |p| u32::from(p.width()));
    // Lay pages out in columns, never splitting a page.
    let mut placed = Vec::new();
    let (mut column, mut row) = (0u32, 0u32);
    for p in &pages {
        let h = u32::from(p.height());
        if row + h > COLUMN_ROWS && row > 0 {
            column += 1;
            row = 0;
        }
        if column >= MAX_COLUMNS {
            break;
        }
        placed.push((column, row));
        row += h + 1;
    }
    let columns = placed.last().map_or(1, |&(c, _)| c + 1);
    let col_w = LABEL + page_width + GAP;
    let width = columns * col_w + GRAPH_W;
    let height = COLUMN_ROWS
        .min(placed.iter().map(|&(_, r)| r).max().unwrap_or(0) + 256)
        .max(160);
    let mut img = RgbImage::from_pixel(width, height, BACKGROUND);
    for (p, &(c, r)) in pages.iter().zip(&placed) {
        let x0 = c * col_w + LABEL;
        let h = u32::from(p.height());
        if r + h > height {
            continue;
        }
        rect(&mut img, x0, r, page_width, h, FREE);
        for e in p.entries() {
            let (x, w, sh) = (x0 + u32::from(e.x), u32::from(e.width), u32::from(e.height));
            rect(&mut img, x, r, w, sh, SURFACE);
            rect(&mut img, x, r + sh, w, h - sh, WASTE);
            outline(&mut img, x, r, w, sh, OUTLINE);
        }
        if h >= 6 {
            text(
                &mut img,
                c * col_w,
                r + (h - 5) / 2,
                &p.height().to_string(),
            );
        }
    }
    // The graph of use per class.
    let gx = columns * col_w + 10;
    let gw = GRAPH_W - 20;
    let gh = 140u32;
    text(&mut img, gx, 4, "USE PER CLASS");
    let n = classes.len().max(1) as u32;
    let bar = (gw / n).max(1);
    for (i, c) in classes.iter().enumerate() {
        let s = &c.stats;
        if s.cache_texels == 0 {
            continue;
        }
        let x = gx + i as u32 * bar;
        let scale = |v: u64| (v as f64 / s.cache_texels as f64 * f64::from(gh)).round() as u32;
        let (used, waste) = (scale(s.used_texels), scale(s.waste_texels));
        let base = 14 + gh;
        rect(&mut img, x, 14, bar.saturating_sub(1).max(1), gh, FREE);
        rect(
            &mut img,
            x,
            base - used,
            bar.saturating_sub(1).max(1),
            used,
            OUTLINE,
        );
        rect(
            &mut img,
            x,
            base - used - waste,
            bar.saturating_sub(1).max(1),
            waste,
            WASTE,
        );
    }
    text(&mut img, gx, 14 + gh + 4, "SMALL");
    text(&mut img, gx + gw - 20, 14 + gh + 4, "LARGE");
    img.write_to(&mut out, image::ImageFormat::Png)
        .and_then(|()| out.flush().map_err(image::ImageError::IoError))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(placed.len())
}

fn rect(img: &mut RgbImage, x: u32, y: u32, w: u32, h: u32, c: Rgb<u8>) {
    for yy in y..(y + h).min(img.height()) {
        for xx in x..(x + w).min(img.width()) {
            img.put_pixel(xx, yy, c);
        }
    }
}

fn outline(img: &mut RgbImage, x: u32, y: u32, w: u32, h: u32, c: Rgb<u8>) {
    if w == 0 || h == 0 {
        return;
    }
    rect(img, x, y, w, 1, c);
    rect(img, x, y + h - 1, w, 1, c);
    rect(img, x, y, 1, h, c);
    rect(img, x + w - 1, y, 1, h, c);
}

/// A 3×5 pixel font: digits and the capitals the picture uses.
fn glyph(ch: char) -> [u8; 5] {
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

fn text(img: &mut RgbImage, x: u32, y: u32, s: &str) {
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    let (px, py) = (x + i as u32 * 4 + col, y + row as u32);
                    if px < img.width() && py < img.height() {
                        img.put_pixel(px, py, TEXT);
                    }
                }
            }
        }
    }
}
