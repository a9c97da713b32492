//! The page view: every page of the cache, top to bottom, in columns.
//!
//! ```text
//!  label  page (width × scale)        gap   next column …
//!   32   ┌──────┬────┬───────────┐
//!        │ surf │surf│   free    │
//!        │ ──── │waste           │
//!   16   ├──────┴──┬─┴───────────┤
//!        │  surf   │    free     │
//! ```
//!
//! A page is drawn `height × scale` pixels tall (at least one) and
//! `width × scale` wide, with a pixel between pages and each page's height
//! written on its left where it is 6 pixels tall or more. Surfaces sit at
//! the top of their page and are outlined; the rows of the page below a
//! surface are its waste (red), the gaps between surfaces are free
//! (purple). A [`PageLayout`] is computed once per picture from the page
//! heights alone, so it also answers which surface lies under a pixel
//! ([`PageLayout::hit`]), for live views that select a surface by a click.

use std::hash::Hash;

use surfcache::{EntryView, PageView};

use crate::canvas::{Canvas, Color, Rect};
use crate::text::tiny;

/// Width of the column of page labels, pixels.
pub const LABEL: u32 = 16;
/// Pixels between columns.
pub const GAP: u32 = 6;

/// The colours of the page view.
pub mod colors {
    use crate::canvas::Color;

    /// A surface's texels.
    pub const SURFACE: Color = Color::rgb(24, 40, 28);
    /// A surface used in the current frame.
    pub const USED: Color = Color::rgb(40, 96, 56);
    /// A surface built in the current frame (live views fade it to `USED`).
    pub const BUILT: Color = Color::rgb(250, 230, 80);
    /// The outline of a surface.
    pub const OUTLINE: Color = Color::rgb(60, 220, 90);
    /// The outline of the selected surface.
    pub const SELECTED: Color = Color::rgb(255, 255, 255);
    /// Waste: rows of a page below a surface.
    pub const WASTE: Color = Color::rgb(200, 40, 40);
    /// Free texels: gaps.
    pub const FREE: Color = Color::rgb(120, 50, 150);
    /// Behind everything.
    pub const BACKGROUND: Color = Color::rgb(16, 16, 16);
    /// Labels.
    pub const TEXT: Color = Color::rgb(220, 220, 220);
}

/// Where one page is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PagePlace {
    /// The page's position in the list the layout was made from.
    pub page: usize,
    /// Its pixels, relative to the layout's origin.
    pub rect: Rect,
    /// Its column.
    pub column: u32,
}

/// Pages placed in columns at one scale.
#[derive(Clone, Debug, PartialEq)]
pub struct PageLayout {
    scale: f32,
    page_width: u16,
    places: Vec<PagePlace>,
    pages: usize,
    width: u32,
    height: u32,
}

/// A surface found under a pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Hit {
    /// The page's position in the list.
    pub page: usize,
    /// The surface's position among the page's entries.
    pub entry: usize,
}

fn page_px(h: u16, scale: f32) -> u32 {
    ((f32::from(h) * scale).round() as u32).max(1)
}

impl PageLayout {
    /// Lays out pages of these heights (in order), `page_width` texels wide,
    /// at `scale` pixels per texel, in columns of at most `column_px`
    /// pixels and at most `max_columns` columns; a page that would pass the
    /// last column is left out (see [`PageLayout::drawn`]). A page is never
    /// split between columns.
    pub fn new(
        heights: &[u16],
        page_width: u16,
        scale: f32,
        column_px: u32,
        max_columns: u32,
    ) -> PageLayout {
        let scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
        let col_w = Self::column_width(page_width, scale);
        let inner = ((f32::from(page_width) * scale).round() as u32).max(1);
        let mut places = Vec::with_capacity(heights.len());
        let (mut column, mut y) = (0u32, 0u32);
        let mut height = 0u32;
        for (i, &h) in heights.iter().enumerate() {
            let hp = page_px(h, scale);
            if y + hp > column_px && y > 0 {
                column += 1;
                y = 0;
            }
            if column >= max_columns {
                break;
            }
            let rect = Rect::new((column * col_w + LABEL) as i32, y as i32, inner, hp);
            places.push(PagePlace {
                page: i,
                rect,
                column,
            });
            height = height.max(y + hp);
            y += hp + 1;
        }
        let columns = places.last().map_or(0, |p| p.column + 1);
        PageLayout {
            scale,
            page_width,
            places,
            pages: heights.len(),
            width: columns * col_w,
            height,
        }
    }

    /// The largest scale, at most 1, at which every page fits in
    /// `width × height` pixels (or, if none does, the smallest tried,
    /// 1/64, with the pages that fit).
    pub fn fit(heights: &[u16], page_width: u16, width: u32, height: u32) -> PageLayout {
        let at = |s: f32| {
            let cols = (width + GAP) / Self::column_width(page_width, s).max(1);
            PageLayout::new(heights, page_width, s, height, cols)
        };
        let best = at(1.0);
        if best.drawn() == heights.len() {
            return best;
        }
        // Fits at `lo`, not at `hi`: bisect (rounding makes it nearly but
        // not exactly monotone, which is harmless for a picture).
        let (mut lo, mut hi) = (1.0f32 / 64.0, 1.0f32);
        if at(lo).drawn() < heights.len() {
            return at(lo);
        }
        for _ in 0..16 {
            let mid = 0.5 * (lo + hi);
            if at(mid).drawn() == heights.len() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        at(lo)
    }

    fn column_width(page_width: u16, scale: f32) -> u32 {
        LABEL + ((f32::from(page_width) * scale).round() as u32).max(1) + GAP
    }

    /// Pixels per texel.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Pages placed (the first `drawn` of the list).
    pub fn drawn(&self) -> usize {
        self.places.len()
    }

    /// Pages in the list the layout was made from.
    pub fn pages(&self) -> usize {
        self.pages
    }

    /// Where each placed page is.
    pub fn places(&self) -> &[PagePlace] {
        &self.places
    }

    /// Width and height of what is drawn, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The surface under pixel `(x, y)` (relative to the layout's origin)
    /// of `pages`, the list the layout was made from: a click on a
    /// surface or on the waste below it finds it; a gap finds nothing.
    pub fn hit<K: Hash + Eq + Clone>(
        &self,
        pages: &[PageView<'_, K>],
        x: i32,
        y: i32,
    ) -> Option<Hit> {
        let place = self.places.iter().find(|p| p.rect.contains(x, y))?;
        let page = pages.get(place.page)?;
        let u = ((x - place.rect.x) as f32 / self.scale) as u32;
        let entry = page
            .entries()
            .position(|e| (u32::from(e.x)..u32::from(e.x) + u32::from(e.width)).contains(&u))?;
        Some(Hit {
            page: place.page,
            entry,
        })
    }

    /// Where surface `e` of a placed page is drawn (its texels, without
    /// the waste), relative to the layout's origin.
    pub fn surface_rect<K>(
        &self,
        place: &PagePlace,
        page_height: u16,
        e: &EntryView<'_, K>,
    ) -> Rect {
        let x0 = ((f32::from(e.x) * self.scale).floor()) as i32;
        let x1 = ((f32::from(e.x + e.width) * self.scale).floor()) as i32;
        let w = (x1 - x0).max(1) as u32;
        let h = if e.height >= page_height {
            place.rect.h
        } else {
            page_px(e.height, self.scale).min(place.rect.h)
        };
        Rect::new(place.rect.x + x0, place.rect.y, w, h)
    }

    /// Draws the pages at `origin`: `fill` gives each surface's colour (a
    /// figure uses [`colors::SURFACE`]; a live view marks those used or
    /// built this frame); `selected`, if it is drawn, gets a white outline.
    pub fn draw<K: Hash + Eq + Clone>(
        &self,
        canvas: &mut Canvas<'_>,
        origin: (i32, i32),
        pages: &[PageView<'_, K>],
        fill: impl Fn(&EntryView<'_, K>) -> Color,
        selected: Option<&K>,
    ) {
        let mut selected_rect = None;
        for place in &self.places {
            let Some(p) = pages.get(place.page) else {
                continue;
            };
            debug_assert_eq!(p.width(), self.page_width);
            let r = Rect::new(
                origin.0 + place.rect.x,
                origin.1 + place.rect.y,
                place.rect.w,
                place.rect.h,
            );
            canvas.fill(r, colors::FREE);
            for e in p.entries() {
                let s = self.surface_rect(place, p.height(), &e);
                let s = Rect::new(origin.0 + s.x, origin.1 + s.y, s.w, s.h);
                canvas.fill(s, fill(&e));
                canvas.fill(
                    Rect::new(s.x, s.y + s.h as i32, s.w, r.h - s.h),
                    colors::WASTE,
                );
                canvas.outline(s, colors::OUTLINE);
                if selected == Some(e.key) {
                    selected_rect = Some(s);
                }
            }
            if r.h >= 6 {
                let label = p.height().to_string();
                tiny(
                    canvas,
                    origin.0 + place.rect.x - LABEL as i32,
                    r.y + (r.h as i32 - 5) / 2,
                    &label,
                    colors::TEXT,
                );
            }
        }
        if let Some(s) = selected_rect {
            // Two pixels out, so that it shows on the smallest surface.
            canvas.outline(
                Rect::new(s.x - 1, s.y - 1, s.w + 2, s.h + 2),
                colors::SELECTED,
            );
            canvas.outline(
                Rect::new(s.x - 2, s.y - 2, s.w + 4, s.h + 4),
                colors::SELECTED,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfcache::{CacheConfig, Layout, SurfaceCache};

    fn cache() -> SurfaceCache<u32, u16> {
        let config = CacheConfig {
            layout: Layout::Explicit(vec![(16, 2), (32, 2)]),
            redivide: false,
            ..CacheConfig::with_budget(96 * 256 * 2)
        };
        SurfaceCache::new(config).unwrap()
    }

    fn heights<K: Hash + Eq + Clone>(pages: &[PageView<'_, K>]) -> Vec<u16> {
        pages.iter().map(|p| p.height()).collect()
    }

    #[test]
    fn at_scale_one_pages_stack_with_a_pixel_between() {
        let c = cache();
        let pages: Vec<_> = c.pages().collect();
        let l = PageLayout::new(&heights(&pages), 256, 1.0, 1024, 8);
        assert_eq!(l.drawn(), pages.len());
        let ys: Vec<i32> = l.places().iter().map(|p| p.rect.y).collect();
        let mut expect = Vec::new();
        let mut y = 0;
        for p in &pages {
            expect.push(y);
            y += i32::from(p.height()) + 1;
        }
        assert_eq!(ys, expect);
        assert_eq!(l.size().0, LABEL + 256 + GAP);
    }

    #[test]
    fn columns_break_between_pages_and_stop_at_the_last() {
        let l = PageLayout::new(&[32, 32, 32], 256, 1.0, 70, 2);
        let cols: Vec<u32> = l.places().iter().map(|p| p.column).collect();
        assert_eq!(cols, vec![0, 0, 1]);
        let l = PageLayout::new(&[32, 32, 32], 256, 1.0, 40, 2);
        assert_eq!(l.drawn(), 2, "the third page has no column left");
    }

    #[test]
    fn fit_shrinks_until_everything_fits() {
        let hs = vec![32u16; 40];
        let l = PageLayout::fit(&hs, 256, 400, 300);
        assert_eq!(l.drawn(), 40);
        assert!(l.scale() < 1.0);
        let (w, h) = l.size();
        assert!(w <= 400 + GAP && h <= 300, "{w}x{h}");
        // A little larger no longer fits.
        let bigger = PageLayout::new(
            &hs,
            256,
            l.scale() * 1.2,
            300,
            (400 + GAP) / (LABEL + 256 + GAP),
        );
        assert!(bigger.drawn() < 40 || bigger.size().0 > 400 + GAP);
        // Room enough: scale 1.
        assert_eq!(PageLayout::fit(&[16, 16], 256, 1000, 1000).scale(), 1.0);
    }

    #[test]
    fn a_click_finds_the_surface_under_it() {
        let mut c = cache();
        c.begin_frame();
        let a = c.place(7, 40, 10).unwrap();
        let b = c.place(8, 20, 10).unwrap();
        let pages: Vec<_> = c.pages().collect();
        for scale in [1.0, 0.5] {
            let l = PageLayout::new(&heights(&pages), 256, scale, 1024, 8);
            let place = l.places().iter().find(|p| p.page as u32 == a.page).unwrap();
            let hit = |u: f32, v: i32| {
                l.hit(&pages, place.rect.x + (u * scale) as i32, place.rect.y + v)
                    .map(|h| *pages[h.page].entries().nth(h.entry).unwrap().key)
            };
            assert_eq!(hit(f32::from(a.x) + 1.0, 0), Some(7));
            assert_eq!(hit(f32::from(b.x) + 1.0, 0), Some(8));
            // The waste below a surface belongs to it; the gap after does not.
            assert_eq!(hit(f32::from(a.x) + 1.0, place.rect.h as i32 - 1), Some(7));
            assert_eq!(hit(f32::from(b.x + b.width) + 4.0, 0), None);
        }
    }

    #[test]
    fn draw_paints_surfaces_waste_and_free() {
        let mut c = cache();
        c.begin_frame();
        let a = c.place(7, 40, 10).unwrap();
        let pages: Vec<_> = c.pages().collect();
        let l = PageLayout::new(&heights(&pages), 256, 1.0, 1024, 8);
        let (w, h) = l.size();
        let mut px = vec![0u32; (w * h) as usize];
        let mut canvas = Canvas::new(&mut px, w, h).unwrap();
        l.draw(&mut canvas, (0, 0), &pages, |_| colors::USED, Some(&7));
        let place = l.places().iter().find(|p| p.page as u32 == a.page).unwrap();
        let (x, y) = (place.rect.x + i32::from(a.x), place.rect.y);
        assert_eq!(canvas.get(x + 5, y + 5), Some(colors::USED));
        assert_eq!(canvas.get(x, y), Some(colors::OUTLINE));
        assert_eq!(canvas.get(x + 5, y + 12), Some(colors::WASTE));
        assert_eq!(canvas.get(x + 100, y + 2), Some(colors::FREE));
        assert_eq!(canvas.get(x - 1, y + 5), Some(colors::SELECTED));
    }
}
