//! # surfcache-debugger — the cache's pages, drawn
//!
//! The article's Figure 3 is a screen capture of the KAGE cache debugger:
//! every page with its surfaces, the waste and the free space. This crate
//! draws that picture into any buffer of 32-bit pixels (`0x00RRGGBB`, the
//! layout window buffers present), so one drawing serves a PNG written at
//! the end of a run and a live view updated every frame.
//!
//! - [`canvas`]: the pixel buffer and its shapes;
//! - [`text`]: bitmap text, an 8×8 font and a 3×5 one for page labels;
//! - [`pages`]: the page view, laid out at any scale, with hit testing;
//! - [`draw_classes`]: the use of each height class, as bars;
//! - [`figure`]: the whole picture as `surfcache run` and `surfcache
//!   replay --debugger` write it.
//!
//! ```
//! use surfcache::{CacheConfig, SurfaceCache};
//!
//! let mut cache: SurfaceCache<u32, u16> = SurfaceCache::new(CacheConfig::with_budget(1 << 20))?;
//! cache.begin_frame();
//! cache.place(1, 64, 30)?;
//! let pages: Vec<_> = cache.pages().collect();
//! let classes: Vec<_> = cache.class_stats().collect();
//! let fig = surfcache_debugger::figure(&pages, &classes);
//! assert_eq!(fig.pixels.len(), (fig.width * fig.height) as usize);
//! assert_eq!(fig.drawn, pages.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

use std::hash::Hash;

use surfcache::{ClassStats, PageView};

pub mod canvas;
pub mod pages;
pub mod text;

pub use canvas::{Canvas, Color, Rect};
pub use pages::{Hit, PageLayout, PagePlace, colors};

/// Rows of a column of pages in a [`figure`].
pub const FIGURE_COLUMN_ROWS: u32 = 1024;
/// Columns of pages in a [`figure`] at most.
pub const FIGURE_MAX_COLUMNS: u32 = 8;
/// Width of the class graph beside a [`figure`]'s pages.
pub const FIGURE_GRAPH_WIDTH: u32 = 260;

/// Draws the use of each height class into `r`, small pages on the left:
/// for each class a bar of its texels, holding surfaces (green) from the
/// bottom, wasted (red) above them, free (purple) at the top. The title
/// and the ends of the axis are written above and below the bars, so `r`
/// needs 26 pixels more than the bars.
pub fn draw_classes(canvas: &mut Canvas<'_>, r: Rect, classes: &[ClassStats]) {
    text::tiny(canvas, r.x, r.y, "USE PER CLASS", colors::TEXT);
    let bars_h = r.h.saturating_sub(26);
    let top = r.y + 10;
    let n = classes.len().max(1) as u32;
    let bar = (r.w / n).max(1);
    let bar_w = bar.saturating_sub(1).max(1);
    for (i, c) in classes.iter().enumerate() {
        let s = &c.stats;
        if s.cache_texels == 0 {
            continue;
        }
        let x = r.x + (i as u32 * bar) as i32;
        let scale = |v: u64| (v as f64 / s.cache_texels as f64 * f64::from(bars_h)).round() as u32;
        let (used, waste) = (scale(s.used_texels), scale(s.waste_texels));
        let base = top + bars_h as i32;
        canvas.fill(Rect::new(x, top, bar_w, bars_h), colors::FREE);
        canvas.fill(
            Rect::new(x, base - used as i32, bar_w, used),
            colors::OUTLINE,
        );
        canvas.fill(
            Rect::new(x, base - (used + waste) as i32, bar_w, waste),
            colors::WASTE,
        );
    }
    let below = top + bars_h as i32 + 4;
    text::tiny(canvas, r.x, below, "SMALL", colors::TEXT);
    text::tiny(canvas, r.x + r.w as i32 - 20, below, "LARGE", colors::TEXT);
}

/// A picture of the cache: pixels `0x00RRGGBB`, row major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Figure {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub pixels: Vec<u32>,
    /// Pages drawn (the rest did not fit).
    pub drawn: usize,
}

impl Figure {
    /// The pixels as 8-bit RGB, row major (for PNG files).
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|&p| Color(p).channels())
            .collect()
    }
}

/// The page debugger at one pixel per texel: pages top to bottom in
/// columns of [`FIGURE_COLUMN_ROWS`] rows (at most
/// [`FIGURE_MAX_COLUMNS`]), each labelled with its height, and on the
/// right the use per class ([`draw_classes`]).
pub fn figure<K: Hash + Eq + Clone>(pages: &[PageView<'_, K>], classes: &[ClassStats]) -> Figure {
    let heights: Vec<u16> = pages.iter().map(|p| p.height()).collect();
    let page_width = pages.first().map_or(256, |p| p.width());
    let layout = PageLayout::new(
        &heights,
        page_width,
        1.0,
        FIGURE_COLUMN_ROWS,
        FIGURE_MAX_COLUMNS,
    );
    let (pages_w, pages_h) = layout.size();
    // At least one column, so that an empty cache still has its graph.
    let pages_w = pages_w.max(pages::LABEL + u32::from(page_width) + pages::GAP);
    let width = pages_w + FIGURE_GRAPH_WIDTH;
    let height = FIGURE_COLUMN_ROWS.min(pages_h + 256).max(160);
    let mut pixels = vec![colors::BACKGROUND.0; width as usize * height as usize];
    let mut canvas = Canvas::new(&mut pixels, width, height).expect("sized above");
    layout.draw(&mut canvas, (0, 0), pages, |_| colors::SURFACE, None);
    draw_classes(
        &mut canvas,
        Rect::new(pages_w as i32 + 10, 4, FIGURE_GRAPH_WIDTH - 20, 140 + 26),
        classes,
    );
    Figure {
        width,
        height,
        pixels,
        drawn: layout.drawn(),
    }
}
