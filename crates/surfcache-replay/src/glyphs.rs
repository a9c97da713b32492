//! A glyph-atlas workload: a document viewer (or a code editor) scrolling
//! and zooming through real text set in real fonts, requesting every
//! distinct glyph on screen once per frame, as a GPU text renderer asks its
//! glyph atlas before it draws.
//!
//! ## What is on screen
//!
//! In [`GlyphMode::Viewer`] the text is read as a plain-text document and
//! reflowed to the window: paragraphs are separated by blank lines and
//! their words wrapped to the window's width less a margin on each side; a
//! paragraph of one line of at most 64 characters, or a line starting with
//! `#`, is a heading (the bold face, 1.25 times the body's size); a
//! paragraph whose every line is indented by four spaces or more, or lines
//! between ```` ``` ```` fences, are code (the monospace face, one line per
//! line, cut at the window's right edge). In [`GlyphMode::Editor`] every
//! line is a line of code, as a code editor shows a source file. Tabs are
//! four spaces. Glyphs are placed with the fonts' advances and kerning.
//!
//! ## Keys and sizes
//!
//! A glyph's key packs what decides its pixels:
//!
//! ```text
//!  63      56 55              32 31                  8 7      0
//!  ┌────────┬──────────────────┬─────────────────────┬────────┐
//!  │  face  │ size, 1/64 pixel │      glyph id       │  bin   │
//!  └────────┴──────────────────┴─────────────────────┴────────┘
//! ```
//!
//! with face 0 the regular face, 1 the bold, 2 the monospace ([`Face`]);
//! the size is the pixel size ([`ab_glyph::PxScale`]: ascent to descent)
//! in 64ths of a pixel, the glyph is rasterized at that quantized size; the
//! glyph id is the font's; the bin is the horizontal subpixel offset
//! (`round(fract(x) · bins)`, a carry moving the glyph one pixel right).
//! Glyphs sit on whole-pixel baselines, so there is no vertical bin.
//!
//! The size is the glyph's rasterized box at that offset (its pixel bounds:
//! every pixel the outline touches) plus `padding` texels on every side. A
//! glyph with no outline (a space) is drawn by nobody and never requested;
//! a glyph whose padded box is over 256 texels on a side (only at body
//! sizes far beyond the defaults' largest zoom) is not requested either,
//! as a renderer would draw it outside the atlas (a path, or split), and is
//! counted in [`GlyphStats::too_large`]. A key therefore always has one
//! size, and every size is `1..=256`.
//!
//! ## The session
//!
//! One reader at 60 frames a second, its actions drawn from a seeded
//! generator: reading (a pause of 0.5–3 s), a turn of the mouse wheel (one
//! to three notches of three lines, scrolled smoothly over 8 frames a
//! notch), a page down, scrolling back a few lines to re-read, dragging the
//! scroll bar to anywhere in the document, and zooming in or out by one to
//! three notches of Ctrl + wheel, a step a frame (the steps of a web
//! browser, 50 % to 300 %, starting at 100 %), which reflows the text and
//! keeps the reader's place. Zooming changes every key
//! on screen at once; scrolling brings few new ones. Each frame requests
//! each distinct glyph it draws once, in reading order. The trace is the
//! same for the same fonts, text and [`GlyphParams`].

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::str::FromStr;

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};

use crate::synth::Rng;
use crate::trace::{MAX_SIDE, Request};

/// How the text is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GlyphMode {
    /// A document viewer: paragraphs reflowed to the window, headings in
    /// bold, indented or fenced code in monospace.
    #[default]
    Viewer,
    /// A code editor: every line in monospace as it is, cut at the window's
    /// edge.
    Editor,
}

impl GlyphMode {
    /// Every mode, in the order `--help` lists them.
    pub const ALL: [GlyphMode; 2] = [GlyphMode::Viewer, GlyphMode::Editor];

    fn name(self) -> &'static str {
        match self {
            GlyphMode::Viewer => "viewer",
            GlyphMode::Editor => "editor",
        }
    }
}

impl fmt::Display for GlyphMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GlyphMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        GlyphMode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("`{s}` is not a mode: viewer or editor"))
    }
}

/// A face of the workload: the number in the key's top byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Face {
    /// Body text.
    Regular = 0,
    /// Headings.
    Bold = 1,
    /// Code.
    Mono = 2,
}

impl Face {
    /// Every face, by its number.
    pub const ALL: [Face; 3] = [Face::Regular, Face::Bold, Face::Mono];

    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Face::Regular => "regular",
            Face::Bold => "bold",
            Face::Mono => "monospace",
        }
    }
}

/// The font files' bytes, one per [`Face`] (TrueType or OpenType).
#[derive(Clone, Copy, Debug)]
pub struct GlyphFonts<'a> {
    /// Body text.
    pub regular: &'a [u8],
    /// Headings.
    pub bold: &'a [u8],
    /// Code.
    pub mono: &'a [u8],
}

/// Parameters of the session.
#[derive(Clone, Debug, PartialEq)]
pub struct GlyphParams {
    /// Seed of the reader's actions.
    pub seed: u64,
    /// Frames to generate.
    pub frames: u32,
    /// Window width in pixels.
    pub width: u32,
    /// Window height in pixels.
    pub height: u32,
    /// Pixel size of the body text at 100 %.
    pub text_px: f32,
    /// Horizontal subpixel positions a glyph is rasterized at, 1..=16.
    pub subpixel_bins: u8,
    /// Texels of padding on each side of a glyph's box, 0..=16.
    pub padding: u16,
    /// Viewer or editor.
    pub mode: GlyphMode,
}

/// One minute at 60 frames a second of 16-pixel text on a display of
/// twice the pixel density (a 2560×1600 laptop screen at a scale of 2).
impl Default for GlyphParams {
    fn default() -> Self {
        GlyphParams {
            seed: 1,
            frames: 3600,
            width: 2560,
            height: 1600,
            text_px: 32.0,
            subpixel_bins: 4,
            padding: 1,
            mode: GlyphMode::Viewer,
        }
    }
}

/// What the session did, besides its requests.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GlyphStats {
    /// Frames generated.
    pub frames: u32,
    /// Distinct keys requested.
    pub distinct_keys: usize,
    /// Zoom steps taken.
    pub zooms: u32,
    /// Most keys one frame requested.
    pub keys_per_frame_max: usize,
    /// Glyphs on screen (summed over frames, each distinct glyph once a
    /// frame) not requested because their box is over 256 texels.
    pub too_large: u64,
}

/// A generated session.
#[derive(Clone, Debug, PartialEq)]
pub struct GlyphTrace {
    /// The requests, frame by frame.
    pub requests: Vec<Request>,
    /// What the session did.
    pub stats: GlyphStats,
}

/// Why no session could be generated.
#[derive(Clone, Debug, PartialEq)]
pub enum GlyphError {
    /// A font did not parse.
    Font {
        /// The face it was given for.
        face: Face,
        /// The parser's reason.
        why: String,
    },
    /// A parameter is out of its range.
    Param {
        /// The field of [`GlyphParams`].
        field: &'static str,
        /// What is wrong.
        why: String,
    },
    /// Nothing of the text is drawn (no character with an outline).
    Empty,
}

impl fmt::Display for GlyphError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GlyphError::Font { face, why } => {
                write!(f, "the {} font is not a font: {why}", face.name())
            }
            GlyphError::Param { field, why } => write!(f, "`{field}`: {why}"),
            GlyphError::Empty => f.write_str("the text has no character to draw"),
        }
    }
}

impl std::error::Error for GlyphError {}

/// The zoom steps, as a web browser has them.
const ZOOMS: [f32; 12] = [
    0.5, 0.67, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0,
];
/// 100 %.
const START_ZOOM: usize = 4;
/// Headings against the body.
const HEADING_SCALE: f32 = 1.25;
/// The longest one-line paragraph taken for a heading, in characters.
const HEADING_CHARS: usize = 64;
/// Lines one notch of the wheel scrolls.
const WHEEL_LINES: f64 = 3.0;

/// Packs a glyph's key (see the module documentation).
pub fn glyph_key(face: Face, size_64ths: u32, glyph: u16, bin: u8) -> u64 {
    debug_assert!(size_64ths < 1 << 24);
    (face as u64) << 56 | u64::from(size_64ths) << 32 | u64::from(glyph) << 8 | u64::from(bin)
}

/// The fields of a key made by [`glyph_key`]: face number, size in 64ths of
/// a pixel, glyph id, subpixel bin.
pub fn unpack_glyph_key(key: u64) -> (u8, u32, u16, u8) {
    (
        (key >> 56) as u8,
        ((key >> 32) & 0xff_ffff) as u32,
        ((key >> 8) & 0xffff) as u16,
        key as u8,
    )
}

/// Generates the session's requests: `text` laid out in `fonts` and read as
/// `p` says.
pub fn glyphs(
    fonts: GlyphFonts<'_>,
    text: &str,
    p: &GlyphParams,
) -> Result<GlyphTrace, GlyphError> {
    check(p)?;
    let parse = |face: Face, data| {
        FontRef::try_from_slice(data).map_err(|e| GlyphError::Font {
            face,
            why: e.to_string(),
        })
    };
    let faces = [
        parse(Face::Regular, fonts.regular)?,
        parse(Face::Bold, fonts.bold)?,
        parse(Face::Mono, fonts.mono)?,
    ];
    let blocks = blocks(text, p.mode);
    let mut setter = Setter {
        faces,
        p,
        boxes: HashMap::new(),
    };
    let mut layouts: Vec<Option<Layout>> = vec![None; ZOOMS.len()];
    let mut reader = Reader::new(p);
    let mut out = Vec::new();
    let mut stats = GlyphStats {
        frames: p.frames,
        ..GlyphStats::default()
    };
    let mut seen = HashSet::new();
    let mut distinct = HashSet::new();
    for frame in 0..p.frames {
        let zoom = reader.zoom;
        reader.step(layouts[zoom].get_or_insert_with(|| setter.layout(&blocks, ZOOMS[zoom])));
        // A zoom chosen this frame: the reader's place in the new layout.
        let zoom = reader.zoom;
        let layout = layouts[zoom].get_or_insert_with(|| setter.layout(&blocks, ZOOMS[zoom]));
        let top = reader.top(layout);
        seen.clear();
        let first = layout.lines.partition_point(|l| l.bottom <= top);
        let bottom = top + p.height;
        for line in layout.lines[first..].iter().take_while(|l| l.top < bottom) {
            for &key in &line.keys {
                if !seen.insert(key) {
                    continue;
                }
                match setter.boxes[&key] {
                    GlyphBox::Fits(width, height) => {
                        distinct.insert(key);
                        out.push(Request {
                            frame: u64::from(frame),
                            key,
                            width,
                            height,
                        });
                    }
                    GlyphBox::TooLarge => stats.too_large += 1,
                    GlyphBox::Blank => {}
                }
            }
        }
        stats.keys_per_frame_max = stats.keys_per_frame_max.max(
            out.iter()
                .rev()
                .take_while(|r| r.frame == u64::from(frame))
                .count(),
        );
    }
    stats.zooms = reader.zooms;
    stats.distinct_keys = distinct.len();
    if distinct.is_empty() && stats.too_large == 0 {
        return Err(GlyphError::Empty);
    }
    Ok(GlyphTrace {
        requests: out,
        stats,
    })
}

fn check(p: &GlyphParams) -> Result<(), GlyphError> {
    let bad = |field, why: String| Err(GlyphError::Param { field, why });
    if p.frames == 0 {
        return bad("frames", "at least one frame".into());
    }
    for (field, v) in [("width", p.width), ("height", p.height)] {
        if !(1..=16_384).contains(&v) {
            return bad(field, format!("{v} pixels is outside 1..=16384"));
        }
    }
    if !(p.text_px.is_finite() && (1.0..=256.0).contains(&p.text_px)) {
        return bad(
            "text_px",
            format!("{} pixels is outside 1..=256", p.text_px),
        );
    }
    if !(1..=16).contains(&p.subpixel_bins) {
        return bad(
            "subpixel_bins",
            format!("{} is outside 1..=16", p.subpixel_bins),
        );
    }
    if p.padding > 16 {
        return bad("padding", format!("{} texels is outside 0..=16", p.padding));
    }
    Ok(())
}

/// A block of the document.
#[derive(Clone, Debug, PartialEq)]
enum Block {
    /// Words wrapped to the window.
    Paragraph(Face, String),
    /// Lines as they are.
    Code(Vec<String>),
}

/// The document's blocks, by the rules of the module documentation.
fn blocks(text: &str, mode: GlyphMode) -> Vec<Block> {
    let lines = text.lines().map(|l| l.replace('\t', "    "));
    if mode == GlyphMode::Editor {
        return vec![Block::Code(lines.collect())];
    }
    let mut out = Vec::new();
    let mut para: Vec<String> = Vec::new();
    let mut fence: Option<Vec<String>> = None;
    let flush = |para: &mut Vec<String>, out: &mut Vec<Block>| {
        if para.is_empty() {
            return;
        }
        let code = para.iter().all(|l| l.starts_with("    "));
        if code {
            out.push(Block::Code(
                para.iter().map(|l| l[4..].to_string()).collect(),
            ));
        } else if para.len() == 1 && para[0].trim().chars().count() <= HEADING_CHARS {
            out.push(Block::Paragraph(Face::Bold, para[0].trim().to_string()));
        } else {
            out.push(Block::Paragraph(Face::Regular, para.join(" ")));
        }
        para.clear();
    };
    for line in lines {
        if line.trim_start().starts_with("```") {
            match fence.take() {
                Some(code) => out.push(Block::Code(code)),
                None => {
                    flush(&mut para, &mut out);
                    fence = Some(Vec::new());
                }
            }
            continue;
        }
        if let Some(code) = fence.as_mut() {
            code.push(line);
        } else if line.trim().is_empty() {
            flush(&mut para, &mut out);
        } else if let Some(heading) = line.trim_start().strip_prefix('#') {
            flush(&mut para, &mut out);
            out.push(Block::Paragraph(
                Face::Bold,
                heading.trim_start_matches('#').trim().to_string(),
            ));
        } else {
            para.push(line);
        }
    }
    flush(&mut para, &mut out);
    if let Some(code) = fence {
        out.push(Block::Code(code));
    }
    out
}

/// What a key's glyph is in the atlas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GlyphBox {
    /// No outline: nothing to keep.
    Blank,
    /// Its padded box is over 256 texels on a side.
    TooLarge,
    /// Its padded box.
    Fits(u16, u16),
}

/// The document laid out at one zoom.
#[derive(Clone, Debug)]
struct Layout {
    /// Top to bottom.
    lines: Vec<Line>,
    /// Document height in pixels.
    height: u32,
    /// The body's line height (what the wheel scrolls by).
    body_line: u32,
}

#[derive(Clone, Debug)]
struct Line {
    top: u32,
    bottom: u32,
    /// The distinct keys of the line's glyphs inside the window, left to
    /// right.
    keys: Vec<u64>,
}

/// Lays text out and measures glyphs.
struct Setter<'f, 'p> {
    faces: [FontRef<'f>; 3],
    p: &'p GlyphParams,
    /// Every key met, with its box.
    boxes: HashMap<u64, GlyphBox>,
}

/// A face at one size, with the pen of the line being set.
struct Pen {
    face: Face,
    size_64ths: u32,
    x: f32,
    prev: Option<GlyphId>,
    keys: Vec<u64>,
    on_line: HashSet<u64>,
}

impl Setter<'_, '_> {
    fn layout(&mut self, blocks: &[Block], zoom: f32) -> Layout {
        let body = self.p.text_px * zoom;
        // Two body sizes, at most a tenth of the window.
        let margin = (2.0 * body).min(0.1 * self.p.width as f32).round();
        let right = (self.p.width as f32 - margin).max(margin + 1.0);
        let mut lines = Vec::new();
        let mut y = margin as u32;
        let body_line = self.line_height(Face::Regular, size_64ths(body));
        for block in blocks {
            match block {
                Block::Paragraph(face, words) => {
                    let px = if *face == Face::Bold {
                        body * HEADING_SCALE
                    } else {
                        body
                    };
                    let size = size_64ths(px);
                    let line_h = self.line_height(*face, size);
                    let mut pen = Pen::new(*face, size, margin);
                    let space = self.scaled(*face, size).h_advance(self.id(*face, ' '));
                    for word in words.split_whitespace() {
                        let w = self.measure(*face, size, word);
                        if pen.x > margin && pen.x + space + w > right {
                            push_line(&mut lines, &mut y, line_h, &mut pen, margin);
                        } else if pen.x > margin {
                            pen.x += space;
                            pen.prev = None;
                        }
                        for c in word.chars() {
                            self.set(&mut pen, c);
                        }
                    }
                    push_line(&mut lines, &mut y, line_h, &mut pen, margin);
                    y += body_line / 2;
                }
                Block::Code(code) => {
                    let size = size_64ths(body);
                    let line_h = self.line_height(Face::Mono, size);
                    let mut pen = Pen::new(Face::Mono, size, margin);
                    for text in code {
                        for c in text.chars() {
                            self.set(&mut pen, c);
                        }
                        push_line(&mut lines, &mut y, line_h, &mut pen, margin);
                    }
                    y += body_line / 2;
                }
            }
        }
        Layout {
            lines,
            height: y + margin as u32,
            body_line,
        }
    }

    fn font(&self, face: Face) -> &FontRef<'_> {
        &self.faces[face as usize]
    }

    fn scaled(&self, face: Face, size: u32) -> ab_glyph::PxScaleFont<&FontRef<'_>> {
        self.font(face).as_scaled(PxScale::from(px_of(size)))
    }

    fn id(&self, face: Face, c: char) -> GlyphId {
        self.font(face).glyph_id(c)
    }

    fn line_height(&self, face: Face, size: u32) -> u32 {
        let s = self.scaled(face, size);
        (s.height() + s.line_gap()).ceil().max(1.0) as u32
    }

    /// The advance of `word` with its kerning.
    fn measure(&self, face: Face, size: u32, word: &str) -> f32 {
        let s = self.scaled(face, size);
        let mut prev = None;
        let mut w = 0.0;
        for c in word.chars() {
            let id = s.glyph_id(c);
            if let Some(p) = prev {
                w += s.kern(p, id);
            }
            w += s.h_advance(id);
            prev = Some(id);
        }
        w
    }

    /// Sets `c` at the pen and moves it on; a glyph left of the window's
    /// right edge joins the line's keys.
    fn set(&mut self, pen: &mut Pen, c: char) {
        let (face, size) = (pen.face, pen.size_64ths);
        let s = self.scaled(face, size);
        let id = s.glyph_id(c);
        if let Some(p) = pen.prev {
            pen.x += s.kern(p, id);
        }
        let advance = s.h_advance(id);
        let bins = self.p.subpixel_bins;
        let mut whole = pen.x.floor();
        let mut bin = ((pen.x - whole) * f32::from(bins)).round() as u8;
        if bin == bins {
            whole += 1.0;
            bin = 0;
        }
        pen.x += advance;
        pen.prev = Some(id);
        if whole >= self.p.width as f32 {
            return;
        }
        let key = glyph_key(face, size, id.0, bin);
        if !self.boxes.contains_key(&key) {
            let b = self.glyph_box(face, size, id, bin);
            self.boxes.insert(key, b);
        }
        if pen.on_line.insert(key) {
            pen.keys.push(key);
        }
    }

    fn glyph_box(&self, face: Face, size: u32, id: GlyphId, bin: u8) -> GlyphBox {
        let offset = f32::from(bin) / f32::from(self.p.subpixel_bins);
        let glyph = id.with_scale_and_position(PxScale::from(px_of(size)), point(offset, 0.0));
        let Some(outlined) = self.font(face).outline_glyph(glyph) else {
            return GlyphBox::Blank;
        };
        let r = outlined.px_bounds();
        let (w, h) = (r.width().max(0.0) as u32, r.height().max(0.0) as u32);
        if w == 0 || h == 0 {
            return GlyphBox::Blank;
        }
        let pad = 2 * u32::from(self.p.padding);
        let (w, h) = (w + pad, h + pad);
        if w > u32::from(MAX_SIDE) || h > u32::from(MAX_SIDE) {
            return GlyphBox::TooLarge;
        }
        GlyphBox::Fits(w as u16, h as u16)
    }
}

impl Pen {
    fn new(face: Face, size_64ths: u32, x: f32) -> Pen {
        Pen {
            face,
            size_64ths,
            x,
            prev: None,
            keys: Vec::new(),
            on_line: HashSet::new(),
        }
    }
}

/// Ends the pen's line at `y` (an empty line too: a blank line of code).
fn push_line(lines: &mut Vec<Line>, y: &mut u32, line_h: u32, pen: &mut Pen, margin: f32) {
    lines.push(Line {
        top: *y,
        bottom: *y + line_h,
        keys: std::mem::take(&mut pen.keys),
    });
    pen.on_line.clear();
    pen.x = margin;
    pen.prev = None;
    *y += line_h;
}

/// A pixel size in 64ths, at least one pixel.
fn size_64ths(px: f32) -> u32 {
    ((px * 64.0).round() as u32).clamp(64, (1 << 24) - 1)
}

fn px_of(size_64ths: u32) -> f32 {
    size_64ths as f32 / 64.0
}

/// What the reader is doing.
#[derive(Clone, Copy, Debug)]
enum Action {
    /// Nothing moves for these frames.
    Pause(u32),
    /// Scrolling from `from` to `to` (fractions of the document) over
    /// `frames`, `done` of them gone.
    Scroll {
        from: f64,
        to: f64,
        frames: u32,
        done: u32,
    },
    /// One zoom step a frame in direction `dir`, `left` steps to go.
    Zoom { dir: i64, left: u32 },
}

/// The reader: a zoom step and a place in the document, moved by actions.
struct Reader {
    rng: Rng,
    zoom: usize,
    /// Scroll position as a fraction of the document's height, so that a
    /// zoom keeps the reader's place.
    at: f64,
    action: Action,
    zooms: u32,
    /// The window's height.
    view: f64,
}

impl Reader {
    fn new(p: &GlyphParams) -> Reader {
        Reader {
            rng: Rng(p.seed ^ 0x676c_7970_6873),
            zoom: START_ZOOM,
            at: 0.0,
            action: Action::Pause(30),
            zooms: 0,
            view: f64::from(p.height),
        }
    }

    /// Advances one frame over `layout`, the current zoom's.
    fn step(&mut self, layout: &Layout) {
        match self.action {
            Action::Pause(0) => self.choose(layout),
            Action::Pause(n) => self.action = Action::Pause(n - 1),
            Action::Zoom { dir, left } => {
                let next = self.zoom as i64 + dir;
                let more = left > 1 && (0..ZOOMS.len() as i64).contains(&(next + dir));
                if (0..ZOOMS.len() as i64).contains(&next) {
                    self.zoom = next as usize;
                    self.zooms += 1;
                }
                self.action = if more {
                    Action::Zoom {
                        dir,
                        left: left - 1,
                    }
                } else {
                    // Reading at the new size.
                    Action::Pause(u32::from(self.rng.range(20, 90)))
                };
            }
            Action::Scroll {
                from,
                to,
                frames,
                done,
            } => {
                let done = done + 1;
                let t = f64::from(done) / f64::from(frames);
                let eased = t * t * (3.0 - 2.0 * t);
                self.at = (from + (to - from) * eased).clamp(0.0, 1.0);
                self.action = if done >= frames {
                    Action::Pause(0)
                } else {
                    Action::Scroll {
                        from,
                        to,
                        frames,
                        done,
                    }
                };
            }
        }
    }

    /// The window's top row in `layout`.
    fn top(&self, layout: &Layout) -> u32 {
        let span = (f64::from(layout.height) - self.view).max(0.0);
        (self.at * span).round() as u32
    }

    /// Picks the next action.
    fn choose(&mut self, layout: &Layout) {
        let doc = f64::from(layout.height);
        let span = (doc - self.view).max(1.0);
        let line = f64::from(layout.body_line) / span;
        let r = self.rng.unit();
        let scroll = |from: f64, to: f64, frames: u32| Action::Scroll {
            from,
            to: to.clamp(0.0, 1.0),
            frames,
            done: 0,
        };
        self.action = if r < 0.25 {
            Action::Pause(u32::from(self.rng.range(30, 180)))
        } else if r < 0.55 {
            if self.at >= 1.0 {
                // At the end: back to the top, as a reader starts over.
                scroll(self.at, 0.0, 30)
            } else {
                let notches = u32::from(self.rng.range(1, 3));
                let by = f64::from(notches) * WHEEL_LINES * line;
                scroll(self.at, self.at + by, 8 * notches)
            }
        } else if r < 0.65 {
            scroll(self.at, self.at + 0.9 * self.view / span, 15)
        } else if r < 0.72 {
            let lines = f64::from(self.rng.range(3, 15));
            scroll(self.at, self.at - lines * line, 12)
        } else if r < 0.90 {
            // One to three notches of Ctrl + wheel, a step a frame; back
            // towards 100 % as often as away from it, so that the reader
            // wanders over the steps and returns.
            let towards = match self.zoom.cmp(&START_ZOOM) {
                std::cmp::Ordering::Less => 1,
                std::cmp::Ordering::Greater => -1,
                std::cmp::Ordering::Equal => 0,
            };
            let away = if self.rng.next() & 1 == 0 { 1 } else { -1 };
            let dir = if towards != 0 && self.rng.unit() < 0.5 {
                towards
            } else {
                away
            };
            Action::Zoom {
                dir,
                left: u32::from(self.rng.range(1, 3)),
            }
        } else {
            let to = self.rng.unit();
            scroll(self.at, to, 20)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# A heading\n\n\
        The cache keeps every glyph a frame draws, and a zoom asks for \
        all of them again at another size. Scrolling brings a few new \
        lines, whose glyphs are mostly those already kept.\n\n\
        A second paragraph, quite long, so that it wraps over several \
        lines of the window at every zoom: the quick brown fox jumps over \
        the lazy dog, THE QUICK BROWN FOX JUMPS OVER THE LAZY DOG, 0123456789.\n\n\
        \x20   fn main() {\n\
        \x20       println!(\"code in monospace\");\n\
        \x20   }\n";

    fn fonts() -> GlyphFonts<'static> {
        GlyphFonts {
            regular: dejavu::sans::regular(),
            bold: dejavu::sans::bold(),
            mono: dejavu::sans_mono::regular(),
        }
    }

    fn long_text() -> String {
        (0..40)
            .map(|i| format!("{TEXT}\nParagraph {i}.\n\n"))
            .collect()
    }

    fn params(frames: u32) -> GlyphParams {
        GlyphParams {
            frames,
            width: 640,
            height: 400,
            text_px: 16.0,
            ..GlyphParams::default()
        }
    }

    fn frames(t: &GlyphTrace) -> Vec<HashSet<u64>> {
        let n = t.stats.frames as usize;
        let mut out = vec![HashSet::new(); n];
        for r in &t.requests {
            assert!(out[r.frame as usize].insert(r.key), "key twice in a frame");
        }
        out
    }

    #[test]
    fn deterministic_and_valid() {
        let text = long_text();
        let p = params(600);
        let a = glyphs(fonts(), &text, &p).unwrap();
        assert_eq!(a, glyphs(fonts(), &text, &p).unwrap());
        assert!(a.requests.len() > 10_000, "{}", a.requests.len());
        assert!(a.requests.windows(2).all(|w| w[0].frame <= w[1].frame));
        let mut sizes = HashMap::new();
        for r in &a.requests {
            assert!((1..=256).contains(&r.width) && (1..=256).contains(&r.height));
            let s = *sizes.entry(r.key).or_insert((r.width, r.height));
            assert_eq!(s, (r.width, r.height), "key {:x}", r.key);
        }
        assert_eq!(sizes.len(), a.stats.distinct_keys);
        // Every frame draws something, each key once.
        assert!(frames(&a).iter().all(|f| !f.is_empty()));
        // Three faces, several sizes, several bins.
        let fields: Vec<_> = sizes.keys().map(|&k| unpack_glyph_key(k)).collect();
        let faces: HashSet<u8> = fields.iter().map(|f| f.0).collect();
        assert_eq!(faces, HashSet::from([0, 1, 2]));
        let bins: HashSet<u8> = fields.iter().map(|f| f.3).collect();
        assert_eq!(bins, HashSet::from([0, 1, 2, 3]));
        assert!(a.stats.zooms > 0);
        // Another seed, another session.
        let b = glyphs(fonts(), &text, &GlyphParams { seed: 2, ..p }).unwrap();
        assert_ne!(a.requests, b.requests);
    }

    #[test]
    fn zoom_changes_the_keys_and_scroll_reuses_them() {
        let text = long_text();
        let t = glyphs(fonts(), &text, &params(2000)).unwrap();
        let f = frames(&t);
        // The faces and sizes a frame draws.
        let sizes = |f: &HashSet<u64>| -> HashSet<(u8, u32)> {
            f.iter()
                .map(|&k| {
                    let (face, size, _, _) = unpack_glyph_key(k);
                    (face, size)
                })
                .collect()
        };
        let (mut zooms, mut scrolls) = (0, 0);
        for w in f.windows(2) {
            if sizes(&w[0]).is_disjoint(&sizes(&w[1])) {
                // A zoom: every key of the new frame is new.
                zooms += 1;
                assert!(w[1].is_disjoint(&w[0]));
            } else if w[0] != w[1] {
                // A scroll: most keys stay.
                scrolls += 1;
                let kept = w[1].intersection(&w[0]).count();
                assert!(kept * 2 > w[1].len(), "{kept} of {}", w[1].len());
            }
        }
        assert_eq!(zooms, t.stats.zooms);
        assert!(zooms > 0 && scrolls > 0, "{zooms} zooms, {scrolls} scrolls");
    }

    #[test]
    fn sizes_are_the_fonts_boxes_padded() {
        let p = GlyphParams {
            frames: 1,
            subpixel_bins: 1,
            padding: 2,
            ..params(1)
        };
        let t = glyphs(fonts(), "H", &p).unwrap();
        assert_eq!(t.requests.len(), 1);
        let r = t.requests[0];
        let font = FontRef::try_from_slice(dejavu::sans::bold()).unwrap();
        let id = font.glyph_id('H');
        assert_eq!(r.key, glyph_key(Face::Bold, 16 * 64 * 5 / 4, id.0, 0));
        let g = font
            .outline_glyph(id.with_scale_and_position(20.0, point(0.0, 0.0)))
            .unwrap();
        let b = g.px_bounds();
        assert_eq!(
            (r.width, r.height),
            (b.width() as u16 + 4, b.height() as u16 + 4)
        );
    }

    #[test]
    fn spaces_and_oversized_glyphs_are_not_requested() {
        let p = GlyphParams {
            text_px: 256.0,
            padding: 16,
            ..params(5)
        };
        // Brackets reach from above the capitals to below the baseline.
        let t = glyphs(fonts(), "a (b) [c]\n\nsome more words here", &p).unwrap();
        assert!(t.stats.too_large > 0);
        assert!(t.requests.iter().all(|r| r.width <= 256 && r.height <= 256));
        assert_eq!(
            glyphs(fonts(), " \n\t\n", &params(3)),
            Err(GlyphError::Empty)
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let bad = GlyphFonts {
            mono: b"not a font",
            ..fonts()
        };
        assert!(matches!(
            glyphs(bad, TEXT, &params(1)),
            Err(GlyphError::Font {
                face: Face::Mono,
                ..
            })
        ));
        for p in [
            GlyphParams {
                frames: 0,
                ..params(1)
            },
            GlyphParams {
                subpixel_bins: 0,
                ..params(1)
            },
            GlyphParams {
                text_px: f32::NAN,
                ..params(1)
            },
            GlyphParams {
                width: 0,
                ..params(1)
            },
        ] {
            assert!(matches!(
                glyphs(fonts(), TEXT, &p),
                Err(GlyphError::Param { .. })
            ));
        }
    }

    #[test]
    fn blocks_follow_the_rules() {
        let b = blocks(
            "Title\n\nSome words\nwrapped here.\n\n    code\n      more\n\n```\nx\n```\n",
            GlyphMode::Viewer,
        );
        assert_eq!(
            b,
            vec![
                Block::Paragraph(Face::Bold, "Title".into()),
                Block::Paragraph(Face::Regular, "Some words wrapped here.".into()),
                Block::Code(vec!["code".into(), "  more".into()]),
                Block::Code(vec!["x".into()]),
            ]
        );
        assert_eq!(
            blocks("a\n\tb\n", GlyphMode::Editor),
            vec![Block::Code(vec!["a".into(), "    b".into()])]
        );
    }
}
