//! The HUD (F1), its graph of the last seconds, and the key help (H).
//!
//! The HUD is a translucent panel in the top-left corner of the 3D view:
//! frame rate and time, the hit rate of this frame and of the whole
//! flight, the texels built and deferred this frame, rejects, waste and
//! free space, and the cache's size. Below it a graph of the last
//! [`HISTORY_SECONDS`] seconds: frame time as a line, texels built as
//! bars, each scaled to its own largest value, written beside it.

use std::collections::VecDeque;

use surfcache_debugger::text::{LINE, text, text_width};
use surfcache_debugger::{Canvas, Color, Rect};
use surfcache_render::summary::percent;

use crate::flight::HELP;

/// Seconds of history the graph shows.
pub const HISTORY_SECONDS: f64 = 5.0;

const PANEL: Color = Color::rgb(0, 0, 0);
const TEXT: Color = Color::rgb(235, 235, 235);
const DIM: Color = Color::rgb(150, 150, 150);
const FRAME_LINE: Color = Color::rgb(255, 210, 60);
const BUILT_BARS: Color = Color::rgb(70, 150, 230);

/// One frame as the graph remembers it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// When it was shown, seconds since the start.
    pub at: f64,
    /// Its whole time (render, present), milliseconds.
    pub frame_ms: f32,
    /// Texels built into the cache.
    pub texels_built: u64,
}

/// The last seconds of frames.
#[derive(Clone, Debug, Default)]
pub struct History {
    samples: VecDeque<Sample>,
}

impl History {
    /// Adds a frame and forgets those older than [`HISTORY_SECONDS`].
    pub fn push(&mut self, s: Sample) {
        self.samples.push_back(s);
        while self
            .samples
            .front()
            .is_some_and(|f| s.at - f.at > HISTORY_SECONDS)
        {
            self.samples.pop_front();
        }
    }

    /// The frames remembered, oldest first.
    pub fn samples(&self) -> impl ExactSizeIterator<Item = &Sample> {
        self.samples.iter()
    }

    /// Frames per second over the last second (0 before two frames).
    pub fn fps(&self) -> f64 {
        let Some(last) = self.samples.back() else {
            return 0.0;
        };
        let recent: Vec<&Sample> = self
            .samples
            .iter()
            .filter(|s| last.at - s.at <= 1.0)
            .collect();
        let span = last.at - recent[0].at;
        if recent.len() < 2 || span <= 0.0 {
            0.0
        } else {
            (recent.len() - 1) as f64 / span
        }
    }
}

/// What the HUD shows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HudData {
    /// Frames per second (see [`History::fps`]).
    pub fps: f64,
    /// The last frame's whole time, milliseconds.
    pub frame_ms: f64,
    /// Of that, the renderer's, milliseconds.
    pub render_ms: f64,
    /// Requests of the last frame.
    pub requests: u64,
    /// Of those, hits.
    pub hits: u64,
    /// Requests of the flight.
    pub requests_total: u64,
    /// Of those, hits.
    pub hits_total: u64,
    /// Texels built into the cache in the last frame.
    pub texels_built: u64,
    /// Texels whose building the frame's budget put off to a later frame.
    pub texels_deferred: u64,
    /// Requests refused in the last frame.
    pub rejects: u64,
    /// Requests refused in the flight.
    pub rejects_total: u64,
    /// Waste, % of the cache's texels.
    pub waste_pct: f64,
    /// Free texels, %.
    pub free_pct: f64,
    /// The cache's texels.
    pub cache_texels: u64,
    /// Bytes per texel.
    pub texel_bytes: u64,
    /// Pages.
    pub pages: u64,
    /// The 3D view's size.
    pub size: (u32, u32),
    /// Whether the tour flies the camera.
    pub autopilot: bool,
}

/// A count with thin spaces every three digits (`1 234 567`).
pub fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(ch);
    }
    out
}

impl HudData {
    /// The HUD's lines.
    pub fn lines(&self) -> Vec<String> {
        let mib = surfcache::mib((self.cache_texels * self.texel_bytes) as usize);
        vec![
            format!(
                "{:.0} fps  {:.2} ms/frame (render {:.2})",
                self.fps, self.frame_ms, self.render_ms
            ),
            format!(
                "hits {:.1} % this frame, {:.1} % overall",
                percent(self.hits, self.requests),
                percent(self.hits_total, self.requests_total)
            ),
            format!(
                "built {} texels, deferred {}",
                grouped(self.texels_built),
                grouped(self.texels_deferred)
            ),
            format!(
                "rejects {} this frame, {} overall",
                grouped(self.rejects),
                grouped(self.rejects_total)
            ),
            format!("waste {:.1} %  free {:.1} %", self.waste_pct, self.free_pct),
            format!("cache {mib:.1} MiB, {} pages", grouped(self.pages)),
            format!(
                "{}x{}  {}",
                self.size.0,
                self.size.1,
                if self.autopilot {
                    "autopilot"
                } else {
                    "by hand"
                }
            ),
        ]
    }
}

/// Height of the graph, pixels.
const GRAPH_H: u32 = 48;

/// Draws the HUD in the top-left corner of `view`.
pub fn draw_hud(canvas: &mut Canvas<'_>, view: Rect, data: &HudData, history: &History) {
    let lines = data.lines();
    let text_w = lines.iter().map(|l| text_width(l)).max().unwrap_or(0);
    let w = (text_w + 8).max(240).min(view.w.saturating_sub(8));
    let h = lines.len() as u32 * LINE as u32 + 8 + GRAPH_H + 2 * LINE as u32 + 6;
    let panel = Rect::new(view.x + 4, view.y + 4, w, h.min(view.h.saturating_sub(8)));
    canvas.blend(panel, PANEL, 0.6);
    let mut y = panel.y + 4;
    for l in &lines {
        text(canvas, panel.x + 4, y, l, TEXT);
        y += LINE;
    }
    let graph = Rect::new(panel.x + 4, y + 2, panel.w.saturating_sub(8), GRAPH_H);
    draw_graph(canvas, graph, history);
}

/// The graph of the last seconds: texels built as bars, frame time as a
/// line, each against its own largest value (written below).
fn draw_graph(canvas: &mut Canvas<'_>, r: Rect, history: &History) {
    canvas.blend(r, Color::rgb(40, 40, 40), 0.5);
    let samples: Vec<&Sample> = history.samples().collect();
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return;
    };
    let max_ms = samples.iter().map(|s| s.frame_ms).fold(0.0f32, f32::max);
    let max_tex = samples.iter().map(|s| s.texels_built).max().unwrap_or(0);
    // Time runs left to right, the newest frame at the right edge.
    let x_of = |at: f64| {
        let back = (last.at - at) / HISTORY_SECONDS;
        r.x + r.w as i32 - 1 - (back * f64::from(r.w - 1)).round() as i32
    };
    let bottom = r.y + r.h as i32 - 1;
    if max_tex > 0 {
        for s in &samples {
            let h = (s.texels_built as f64 / max_tex as f64 * f64::from(r.h)).round() as u32;
            canvas.fill(
                Rect::new(x_of(s.at), bottom + 1 - h as i32, 1, h),
                BUILT_BARS,
            );
        }
    }
    if max_ms > 0.0 {
        let y_of = |ms: f32| bottom - ((ms / max_ms) * (r.h - 1) as f32).round() as i32;
        let mut prev = (x_of(first.at), y_of(first.frame_ms));
        for s in &samples[1..] {
            let p = (x_of(s.at), y_of(s.frame_ms));
            canvas.line(prev, p, FRAME_LINE);
            prev = p;
        }
    }
    let y = r.y + r.h as i32 + 2;
    text(
        canvas,
        r.x,
        y,
        &format!("frame time, max {max_ms:.1} ms"),
        FRAME_LINE,
    );
    text(
        canvas,
        r.x,
        y + LINE,
        &format!("texels built, max {}", grouped(max_tex)),
        BUILT_BARS,
    );
}

/// Draws the key help, centred in `area`.
pub fn draw_help(canvas: &mut Canvas<'_>, area: Rect) {
    let key_w = HELP.iter().map(|(k, _)| text_width(k)).max().unwrap_or(0);
    let desc_w = HELP.iter().map(|(_, d)| text_width(d)).max().unwrap_or(0);
    let title = "surfcache view: keys";
    let w = key_w + 16 + desc_w + 16;
    let h = (HELP.len() as u32 + 3) * LINE as u32 + 8;
    let x = area.x + (area.w as i32 - w as i32) / 2;
    let y = area.y + (area.h as i32 - h as i32) / 2;
    canvas.blend(Rect::new(x, y, w, h), PANEL, 0.75);
    let mut ly = y + 8;
    text(canvas, x + 8, ly, title, TEXT);
    ly += 2 * LINE;
    for (k, d) in HELP {
        text(canvas, x + 8, ly, k, FRAME_LINE);
        text(canvas, x + 8 + key_w as i32 + 16, ly, d, TEXT);
        ly += LINE;
    }
    text(canvas, x + 8, ly, "H hides this", DIM);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_keeps_the_last_seconds_and_counts_fps() {
        let mut h = History::default();
        for i in 0..=600 {
            h.push(Sample {
                at: f64::from(i) / 100.0,
                frame_ms: 10.0,
                texels_built: i as u64,
            });
        }
        let ats: Vec<f64> = h.samples().map(|s| s.at).collect();
        assert!(
            ats[0] >= 6.0 - HISTORY_SECONDS - 1e-9 && ats[0] < 1.02,
            "{}",
            ats[0]
        );
        assert!((h.fps() - 100.0).abs() < 1e-6, "{}", h.fps());
        assert_eq!(History::default().fps(), 0.0);
    }

    #[test]
    fn lines_say_what_the_frame_did() {
        let d = HudData {
            fps: 99.6,
            frame_ms: 10.04,
            render_ms: 8.0,
            requests: 200,
            hits: 150,
            requests_total: 1000,
            hits_total: 900,
            texels_built: 1_234_567,
            rejects: 0,
            rejects_total: 12,
            cache_texels: 1 << 20,
            texel_bytes: 2,
            pages: 88,
            size: (640, 480),
            ..HudData::default()
        };
        let l = d.lines().join("\n");
        for want in [
            "100 fps",
            "10.04 ms",
            "75.0 % this frame, 90.0 % overall",
            "built 1 234 567 texels, deferred 0",
            "rejects 0 this frame, 12 overall",
            "cache 2.0 MiB, 88 pages",
            "640x480",
        ] {
            assert!(l.contains(want), "{want:?} in\n{l}");
        }
    }

    #[test]
    fn the_hud_and_help_draw_inside_the_canvas() {
        let (w, h) = (320u32, 240u32);
        let mut px = vec![0x00ff_ffffu32; (w * h) as usize];
        let mut c = Canvas::new(&mut px, w, h).unwrap();
        let mut hist = History::default();
        for i in 0..50 {
            hist.push(Sample {
                at: f64::from(i) * 0.01,
                frame_ms: 5.0 + (i % 7) as f32,
                texels_built: (i % 3) as u64 * 1000,
            });
        }
        draw_hud(&mut c, Rect::new(0, 0, w, h), &HudData::default(), &hist);
        // The panel darkens the corner, and leaves the far corner alone.
        assert_ne!(c.get(6, 6), Some(Color(0x00ff_ffff)));
        assert_eq!(c.get(w as i32 - 1, h as i32 - 1), Some(Color(0x00ff_ffff)));
        let before: Vec<u32> = c.pixels().to_vec();
        draw_help(&mut c, Rect::new(0, 0, w, h));
        assert_ne!(before, c.pixels());
    }
}
