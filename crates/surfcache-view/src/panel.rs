//! The live page debugger (Tab): the page view of `replay --debugger`,
//! redrawn every frame, beside the 3D view or in the whole window.
//!
//! ```text
//!  ┌ page debugger ───────────────────────┐
//!  │ counts: pages, MiB, used/waste/free  │
//!  │ use per class (bars)   legend        │
//!  │ pages in columns, scaled to fit      │
//!  │ ┌ details of the clicked surface ┐   │
//!  └─┴────────────────────────────────┴───┘
//! ```
//!
//! Surfaces used this frame are brighter; a surface built this frame
//! flashes yellow and fades over [`FLASH_SECONDS`]. "Built" is found by
//! comparing each frame's surfaces with the last frame's: a key that is
//! new, or that sits elsewhere, was built (or moved) this frame. That
//! comparison costs a pass over the live surfaces, so it runs only while
//! the debugger is shown.
//!
//! A surface's age is the number of frames since it was last used,
//! found from its MRU stamp: the access count at the end of every frame
//! is kept (8 bytes a frame), and the stamp falls in exactly one frame.

use std::collections::HashMap;

use surfcache::PageView;
use surfcache_debugger::text::{LINE, text, text_width};
use surfcache_debugger::{Canvas, Color, PageLayout, Rect, colors, draw_classes};
use surfcache_render::{Cache, SurfaceKey};

/// How long a surface built in a frame stays marked, seconds of the
/// flight's clock.
pub const FLASH_SECONDS: f64 = 0.4;

const HEADER_LINES: i32 = 2;
/// Width of the legend, pixels.
const LEGEND_W: i32 = 150;
const CLASSES_H: u32 = 40 + 26;

/// Where a surface was at the end of a frame: page and column.
type Spot = (u32, u16);

/// The debugger's memory of the flight.
#[derive(Default)]
pub struct LiveDebugger {
    /// Access count at the end of each frame of the current cache.
    frame_ends: Vec<u64>,
    /// Where each surface was at the end of the last tracked frame.
    spots: HashMap<SurfaceKey, Spot>,
    /// When each surface tracked was built: frame and clock.
    born: HashMap<SurfaceKey, (u64, f64)>,
    /// The frame tracking began at (surfaces older are "built before").
    tracked_since: Option<u64>,
    /// The surface shown in the details box.
    selected: Option<SurfaceKey>,
}

impl LiveDebugger {
    /// Forgets everything about the cache (it was replaced).
    pub fn reset(&mut self) {
        *self = LiveDebugger {
            selected: self.selected,
            ..LiveDebugger::default()
        };
    }

    /// Records the end of frame `frame` (0-based, of the current cache) at
    /// `now` on the flight's clock; with `track`, also which surfaces it
    /// built (see the module doc).
    pub fn end_frame(&mut self, cache: &Cache, frame: u64, now: f64, track: bool) {
        if self.frame_ends.len() as u64 == frame {
            self.frame_ends.push(cache.access_count());
        }
        if !track {
            self.tracked_since = None;
            self.spots.clear();
            self.born.clear();
            return;
        }
        // From a cache's first frame, every surface is new; opened later,
        // the first tracked frame only learns where the surfaces are.
        let first = self.tracked_since.is_none() && frame > 0;
        if self.tracked_since.is_none() {
            self.tracked_since = Some(frame);
        }
        let mut spots = HashMap::with_capacity(self.spots.len().max(64));
        for p in cache.pages() {
            for e in p.entries() {
                let spot = (p.index(), e.x);
                if !first && self.spots.get(e.key) != Some(&spot) {
                    self.born.insert(*e.key, (frame, now));
                }
                spots.insert(*e.key, spot);
            }
        }
        self.born.retain(|k, _| spots.contains_key(k));
        self.spots = spots;
    }

    /// The frame in which a surface with MRU stamp `mru` was last used.
    fn last_used(&self, mru: u64) -> Option<u64> {
        let i = self.frame_ends.partition_point(|&end| end < mru);
        (i < self.frame_ends.len()).then_some(i as u64)
    }

    /// The surface selected, if any.
    pub fn selected(&self) -> Option<SurfaceKey> {
        self.selected
    }

    /// Selects a surface by its key (whether or not it is cached now).
    pub fn select(&mut self, key: Option<SurfaceKey>) {
        self.selected = key;
    }

    /// Selects the surface under pixel `(x, y)` of a debugger drawn in
    /// `area` (nothing, if the pixel holds no surface). Returns whether a
    /// surface is selected now.
    pub fn click(&mut self, cache: &Cache, area: Rect, x: i32, y: i32) -> bool {
        let pages: Vec<PageView<'_, SurfaceKey>> = cache.pages().collect();
        let (layout, origin) = pages_layout(&pages, area);
        self.selected = layout
            .hit(&pages, x - origin.0, y - origin.1)
            .and_then(|h| pages[h.page].entries().nth(h.entry))
            .map(|e| *e.key);
        self.selected.is_some()
    }

    /// The details of the selected surface: key, size, mip, place, age.
    pub fn details(&self, cache: &Cache, frame: u64) -> Option<Vec<String>> {
        let key = self.selected?;
        let r = key.rect();
        let mut lines = vec![
            format!("surface {:#018x}", key.to_u64()),
            format!(
                "piece {}, mip {}, rect {}x{} at {},{}",
                key.piece(),
                key.mip(),
                r.width,
                r.height,
                r.x,
                r.y
            ),
        ];
        let found = cache.pages().find_map(|p| {
            p.entries()
                .find(|e| *e.key == key)
                .map(|e| (p.index(), p.height(), p.slab(), e))
        });
        let Some((page, height, slab, e)) = found else {
            lines.push("not in the cache now (evicted)".to_string());
            return Some(lines);
        };
        lines.push(format!(
            "{}x{} in page {page} (slab {slab}, height {height}) at x {}",
            e.width, e.height, e.x
        ));
        let used = match self.last_used(e.mru) {
            Some(f) if f == frame => "used this frame".to_string(),
            Some(f) => format!("last used {} frames ago", frame.saturating_sub(f)),
            None => "used this frame".to_string(),
        };
        lines.push(format!("{used} (MRU {})", e.mru));
        lines.push(match (self.born.get(&key), self.tracked_since) {
            (Some(&(f, _)), _) if f == frame => "built this frame".to_string(),
            (Some(&(f, _)), _) => format!("built {} frames ago", frame - f),
            (None, Some(since)) => format!("built before frame {since}, when the debugger opened"),
            (None, None) => "built: not tracked".to_string(),
        });
        Some(lines)
    }

    /// Draws the debugger into `area`: counts, the use per class, the pages
    /// (scaled to fit) with this frame's surfaces marked, and the details
    /// of the selected surface.
    pub fn draw(&self, canvas: &mut Canvas<'_>, area: Rect, cache: &Cache, frame: u64, now: f64) {
        canvas.fill(area, colors::BACKGROUND);
        let st = cache.stats();
        let mib = surfcache::mib(st.cache_texels as usize * 2);
        let (x, mut y) = (area.x + 6, area.y + 4);
        text(
            canvas,
            x,
            y,
            &format!("page debugger, frame {frame}"),
            colors::TEXT,
        );
        y += LINE;
        text(
            canvas,
            x,
            y,
            &format!(
                "{} pages, {mib:.1} MiB: used {:.1} %, waste {:.1} %, free {:.1} %",
                st.pages,
                st.used_pct(),
                st.waste_pct(),
                st.free_pct()
            ),
            colors::TEXT,
        );
        y += LINE + 4;
        let classes: Vec<_> = cache.class_stats().collect();
        let graph_w = 260u32.min(area.w.saturating_sub(12));
        draw_classes(canvas, Rect::new(x, y, graph_w, CLASSES_H), &classes);
        legend(canvas, x + graph_w as i32 + 12, y + 10, area);
        let pages: Vec<PageView<'_, SurfaceKey>> = cache.pages().collect();
        let (layout, origin) = pages_layout(&pages, area);
        layout.draw(
            canvas,
            origin,
            &pages,
            |e| match self.born.get(e.key) {
                Some(&(_, at)) if now - at < FLASH_SECONDS => {
                    colors::BUILT.mix(colors::USED, ((now - at) / FLASH_SECONDS) as f32)
                }
                _ if e.pinned => colors::USED,
                _ => colors::SURFACE,
            },
            self.selected.as_ref(),
        );
        if layout.drawn() < layout.pages() {
            let note = format!("{} of {} pages shown", layout.drawn(), layout.pages());
            text(
                canvas,
                origin.0,
                area.y + area.h as i32 - LINE,
                &note,
                colors::TEXT,
            );
        }
        if let Some(lines) = self.details(cache, frame) {
            let w = lines.iter().map(|l| text_width(l)).max().unwrap_or(0) + 12;
            let h = lines.len() as u32 * LINE as u32 + 8;
            // In the header, right of the legend, where it has room; else
            // over the bottom of the pages.
            let header_x = x + graph_w as i32 + 12 + LEGEND_W;
            let r = if header_x + w as i32 + 6 <= area.x + area.w as i32 {
                Rect::new(header_x, area.y + 4, w, h)
            } else {
                Rect::new(
                    area.x + 6,
                    area.y + area.h as i32 - h as i32 - 6,
                    w.min(area.w.saturating_sub(12)),
                    h,
                )
            };
            canvas.blend(r, Color::rgb(0, 0, 0), 0.8);
            canvas.outline(r, colors::SELECTED);
            for (i, l) in lines.iter().enumerate() {
                text(canvas, r.x + 6, r.y + 4 + i as i32 * LINE, l, colors::TEXT);
            }
        }
    }
}

/// The pages' part of a debugger drawn in `area`, and its origin.
fn pages_layout(pages: &[PageView<'_, SurfaceKey>], area: Rect) -> (PageLayout, (i32, i32)) {
    let top = 4 + HEADER_LINES * LINE + 4 + CLASSES_H as i32 + 6;
    let heights: Vec<u16> = pages.iter().map(|p| p.height()).collect();
    let page_width = pages.first().map_or(256, |p| p.width());
    let w = area.w.saturating_sub(8);
    let h = (area.h as i32 - top - 4).max(1) as u32;
    let layout = PageLayout::fit(&heights, page_width, w, h);
    (layout, (area.x + 4, area.y + top))
}

fn legend(canvas: &mut Canvas<'_>, x: i32, y: i32, area: Rect) {
    let items = [
        (colors::USED, "used this frame"),
        (colors::BUILT, "built this frame"),
        (colors::SURFACE, "cached"),
        (colors::WASTE, "waste"),
        (colors::FREE, "free"),
    ];
    if x + LEGEND_W > area.x + area.w as i32 {
        return;
    }
    for (i, (c, label)) in items.iter().enumerate() {
        let ly = y + i as i32 * LINE;
        canvas.fill(Rect::new(x, ly, 8, 7), *c);
        canvas.outline(Rect::new(x, ly, 8, 7), colors::OUTLINE);
        text(canvas, x + 12, ly, label, colors::TEXT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfcache::CacheConfig;
    use surfcache_render::SurfaceRect;

    fn key(piece: u32) -> SurfaceKey {
        let rect = SurfaceRect {
            x: 0,
            y: 0,
            width: 40,
            height: 20,
        };
        SurfaceKey::new(piece, 1, rect).unwrap()
    }

    fn frame(cache: &mut Cache, keys: &[u32]) {
        cache.begin_frame();
        for &k in keys {
            if cache.get(&key(k)).is_none() {
                cache.place(key(k), 40, 20).unwrap();
            }
        }
    }

    #[test]
    fn built_and_last_used_follow_the_frames() {
        let mut cache = Cache::new(CacheConfig::with_budget(1 << 20)).unwrap();
        // One debugger open from the start, one opened at frame 1.
        let (mut dbg, mut late) = (LiveDebugger::default(), LiveDebugger::default());
        frame(&mut cache, &[1, 2]);
        dbg.end_frame(&cache, 0, 0.0, true);
        late.end_frame(&cache, 0, 0.0, false);
        frame(&mut cache, &[2, 3]);
        dbg.end_frame(&cache, 1, 0.1, true);
        late.end_frame(&cache, 1, 0.1, true);
        frame(&mut cache, &[3]);
        dbg.end_frame(&cache, 2, 0.2, true);
        late.end_frame(&cache, 2, 0.2, true);
        let details = |dbg: &mut LiveDebugger, k: u32| {
            dbg.selected = Some(key(k));
            dbg.details(&cache, 2).unwrap().join("\n")
        };
        let d1 = details(&mut dbg, 1);
        assert!(d1.contains("last used 2 frames ago"), "{d1}");
        assert!(d1.contains("built 2 frames ago"), "{d1}");
        assert!(d1.contains("piece 1, mip 1, rect 40x20"), "{d1}");
        let l1 = details(&mut late, 1);
        assert!(l1.contains("last used 2 frames ago"), "{l1}");
        assert!(l1.contains("built before frame 1"), "{l1}");
        // Built in the frame it opened at: before it knew the cache.
        assert!(details(&mut late, 3).contains("built before frame 1"));
        let d3 = details(&mut dbg, 3);
        assert!(d3.contains("used this frame"), "{d3}");
        assert!(d3.contains("built 1 frames ago"), "{d3}");
        let d9 = details(&mut dbg, 9);
        assert!(d9.contains("evicted"), "{d9}");
    }

    #[test]
    fn a_click_on_a_drawn_surface_selects_it() {
        let mut cache = Cache::new(CacheConfig::with_budget(1 << 20)).unwrap();
        frame(&mut cache, &[5]);
        let mut dbg = LiveDebugger::default();
        dbg.end_frame(&cache, 0, 0.0, true);
        let area = Rect::new(100, 0, 400, 500);
        let (w, h) = (500u32, 500u32);
        let mut px = vec![0u32; (w * h) as usize];
        let mut canvas = Canvas::new(&mut px, w, h).unwrap();
        // Past the flash of its building, a used surface is drawn as used.
        dbg.draw(&mut canvas, area, &cache, 0, FLASH_SECONDS + 0.1);
        // Find a pixel painted as a surface used this frame, and click it.
        let (x, y) = (0..h as i32)
            .flat_map(|y| (0..w as i32).map(move |x| (x, y)))
            .find(|&(x, y)| canvas.get(x, y) == Some(colors::USED))
            .expect("the used surface is drawn");
        assert!(area.contains(x, y));
        assert!(dbg.click(&cache, area, x, y));
        assert_eq!(dbg.selected(), Some(key(5)));
        // Off every surface: nothing selected.
        assert!(!dbg.click(&cache, area, area.x + 2, area.y + 2));
    }
}
