//! [`Atlas<K>`](surfcache::Atlas) as the glyph cache of a GPU text
//! renderer: the loop a renderer runs every frame, and what it sends to the
//! GPU.
//!
//! For every glyph a frame draws: look it up; on a miss, allocate a
//! rectangle, and apply what the allocation did, in order: forget the
//! evicted glyphs, copy the moved rectangles to their new place on the GPU,
//! then rasterize the new glyph and upload it to its rectangle (transposed
//! where the atlas stored it rotated). A glyph the atlas has no room for
//! (everything it could evict is drawn in this frame) is drawn without the
//! atlas this once.
//!
//! The glyphs' sizes and pixels are made up here from the character and
//! the pixel size, so that the example needs no font; a real renderer asks
//! its rasterizer (`surfcache glyphs` lays out real text in real fonts).
//! The GPU texture is a `Vec<u8>` here, written as a renderer would write
//! the texture: `Upload` and `Copy` are where `queue.write_texture` and
//! `copy_texture_to_texture` go.
//!
//! ```text
//! cargo run -p surfcache --example glyph_atlas [FRAMES]
//! ```

use std::collections::HashMap;

use surfcache::{Atlas, CacheConfig, Change, Placement};

/// What decides a glyph's pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GlyphKey {
    /// The character.
    pub ch: char,
    /// Pixel size.
    pub px: u16,
    /// Horizontal subpixel offset, in quarters of a pixel.
    pub bin: u8,
}

/// What the renderer does to the GPU's atlas texture, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuOp {
    /// The glyph is no longer in the atlas: forget its rectangle.
    Forget(GlyphKey),
    /// Copy the glyph's texels from one rectangle to another.
    Copy {
        /// The glyph.
        key: GlyphKey,
        /// Where it was.
        from: Placement,
        /// Where it is now.
        to: Placement,
    },
    /// Rasterize the glyph and upload it to this rectangle.
    Upload(GlyphKey, Placement),
    /// No room this frame: drawn without the atlas.
    Uncached(GlyphKey),
}

/// One frame's work.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Glyphs found in the atlas.
    pub hits: usize,
    /// What was sent to the GPU, in order.
    pub ops: Vec<GpuOp>,
}

/// A glyph cache on an [`Atlas`]: the atlas decides where glyphs go and
/// which are thrown out; the renderer keeps the rectangles it draws from
/// and the texture.
pub struct GlyphCache {
    atlas: Atlas<GlyphKey>,
    /// The rectangle of every glyph the renderer may draw from the atlas
    /// (its texture coordinates), kept by the atlas's reports alone.
    rects: HashMap<GlyphKey, Placement>,
    /// The atlas texture.
    texture: Texture,
}

impl GlyphCache {
    /// An alpha-only atlas (one byte a texel) of `budget_bytes`.
    pub fn new(budget_bytes: usize) -> GlyphCache {
        let atlas = Atlas::new(CacheConfig::with_budget(budget_bytes), 1)
            .expect("a budget of whole page rows");
        let atlas_width = atlas.width();
        let texels = usize::from(atlas_width) * atlas.height() as usize;
        GlyphCache {
            atlas,
            rects: HashMap::new(),
            texture: Texture {
                width: atlas_width,
                texels: vec![0; texels],
            },
        }
    }

    /// Texel `(u, v)` of the glyph at `rect` in the texture (what a shader
    /// samples: at `(v, u)` of the rectangle where it is stored rotated).
    pub fn texel(&self, rect: &Placement, u: u16, v: u16) -> u8 {
        let (col, row) = if rect.rotated { (v, u) } else { (u, v) };
        self.texture.texels[self.texture.index(rect.x + col, rect.y + u32::from(row))]
    }

    /// The atlas.
    pub fn atlas(&self) -> &Atlas<GlyphKey> {
        &self.atlas
    }

    /// The rectangles the renderer holds.
    pub fn rects(&self) -> &HashMap<GlyphKey, Placement> {
        &self.rects
    }

    /// Draws one frame's glyphs (each distinct glyph once).
    pub fn frame(&mut self, glyphs: &[GlyphKey]) -> Frame {
        let mut out = Frame::default();
        self.atlas.begin_frame();
        for &key in glyphs {
            if let Some(rect) = self.atlas.get(&key) {
                debug_assert_eq!(self.rects.get(&key), Some(&rect));
                out.hits += 1;
                continue;
            }
            let (width, height) = glyph_size(key);
            let Ok(allocation) = self.atlas.insert(key, width, height) else {
                // No room (or, from another rasterizer, a glyph over 256
                // texels): draw it as a path this frame.
                out.ops.push(GpuOp::Uncached(key));
                continue;
            };
            for change in allocation.changes {
                match *change {
                    Change::Evicted(gone) => {
                        self.rects.remove(&gone);
                        out.ops.push(GpuOp::Forget(gone));
                    }
                    Change::Moved { key, from, to } => {
                        self.texture.copy(&from, &to);
                        self.rects.insert(key, to);
                        out.ops.push(GpuOp::Copy { key, from, to });
                    }
                    // Rows of the atlas became a page: nothing to do on the GPU.
                    Change::Divided(_) => {}
                }
            }
            let rect = allocation.placement;
            self.texture.upload(&rect, &rasterize(key), width);
            self.rects.insert(key, rect);
            out.ops.push(GpuOp::Upload(key, rect));
        }
        out
    }
}

/// The atlas texture, one byte of coverage a texel, row by row.
struct Texture {
    width: u16,
    texels: Vec<u8>,
}

impl Texture {
    fn index(&self, x: u16, y: u32) -> usize {
        y as usize * usize::from(self.width) + usize::from(x)
    }

    /// Writes a rasterized glyph (`width × height` coverage, row by row)
    /// to its rectangle, transposed where the atlas stored it rotated.
    fn upload(&mut self, rect: &Placement, pixels: &[u8], width: u16) {
        for (i, &p) in pixels.iter().enumerate() {
            let (u, v) = (
                (i % usize::from(width)) as u16,
                (i / usize::from(width)) as u16,
            );
            let (col, row) = if rect.rotated { (v, u) } else { (u, v) };
            let at = self.index(rect.x + col, rect.y + u32::from(row));
            self.texels[at] = p;
        }
    }

    /// Copies a moved rectangle's texels (through a staging copy, as a GPU
    /// copy between overlapping regions needs).
    fn copy(&mut self, from: &Placement, to: &Placement) {
        let w = usize::from(from.width);
        let mut staging = Vec::with_capacity(w * usize::from(from.height));
        for row in 0..u32::from(from.height) {
            let at = self.index(from.x, from.y + row);
            staging.extend_from_slice(&self.texels[at..at + w]);
        }
        for (row, line) in (0..u32::from(to.height)).zip(staging.chunks(w)) {
            let at = self.index(to.x, to.y + row);
            self.texels[at..at + w].copy_from_slice(line);
        }
    }
}

/// A made-up rasterized box: as wide as the character's advance, as tall
/// as its ink (x-height, ascender, descender), one texel of padding around.
pub fn glyph_size(g: GlyphKey) -> (u16, u16) {
    let px = f32::from(g.px);
    let width = match g.ch {
        'i' | 'l' | 'j' | '.' | ',' | '\'' | '!' | '|' => 0.25,
        'm' | 'w' | 'M' | 'W' | '@' => 0.8,
        c if c.is_ascii_uppercase() => 0.65,
        c if c.is_ascii_digit() => 0.55,
        _ => 0.5,
    } * px;
    let height = match g.ch {
        'b' | 'd' | 'f' | 'h' | 'k' | 'l' | 't' | 'i' => 0.75,
        'g' | 'j' | 'p' | 'q' | 'y' => 0.7,
        '.' | ',' | '\'' | '-' => 0.15,
        c if c.is_ascii_lowercase() => 0.55,
        _ => 0.75,
    } * px;
    // A glyph at a subpixel offset may touch one more column.
    let bleed = u16::from(g.bin != 0);
    let side = |v: f32| (v.ceil() as u16).clamp(1, 254);
    (side(width) + bleed + 2, side(height) + 2)
}

/// A made-up rasterized glyph: `glyph_size(g)` coverage values, row by
/// row, different for every glyph, texel and row.
pub fn rasterize(g: GlyphKey) -> Vec<u8> {
    let (w, h) = glyph_size(g);
    let seed = u32::from(g.ch) * 31 + u32::from(g.px) * 7 + u32::from(g.bin);
    (0..u32::from(h))
        .flat_map(|v| (0..u32::from(w)).map(move |u| (seed + u * 3 + v * 101) as u8 | 1))
        .collect()
}

/// The glyphs of a document scrolled and zoomed over `frames` frames: each
/// frame's distinct glyphs, in reading order.
pub fn session(frames: u32) -> Vec<Vec<GlyphKey>> {
    const TEXT: &str = "The surface cache keeps what a frame draws and throws out \
        what no frame has drawn for longest. A glyph atlas is the same \
        problem without the pixels' meaning: keys in, rectangles out, the \
        oldest rectangles making room. Zooming asks for every glyph again at \
        another size; scrolling brings a few new ones. 0123456789 (QUICK \
        BROWN FOX) jumps over the lazy dog, WITH MANY WIDE M AND W.";
    // Browser zoom steps over a 16-pixel body text.
    const SIZES: [u16; 7] = [12, 16, 20, 24, 32, 40, 48];
    let words: Vec<&str> = TEXT.split_whitespace().collect();
    let mut out = Vec::new();
    for frame in 0..frames {
        // A zoom step every 60 frames, up and back down.
        let step = (frame / 60) as usize % (2 * SIZES.len() - 2);
        let px = SIZES[if step < SIZES.len() {
            step
        } else {
            2 * SIZES.len() - 2 - step
        }];
        // Scrolling: the first word on screen moves on every 4 frames.
        let first = (frame / 4) as usize;
        let shown = 24 * 16 / usize::from(px);
        let mut seen = std::collections::HashSet::new();
        let mut keys = Vec::new();
        let mut x = 0u32;
        for i in 0..shown {
            let word = words[(first + i) % words.len()];
            for ch in word.chars() {
                // x in quarters of a pixel: the glyph's bin is its fraction.
                let key = GlyphKey {
                    ch,
                    px,
                    bin: (x % 4) as u8,
                };
                if seen.insert(key) {
                    keys.push(key);
                }
                x += u32::from(glyph_size(key).0) * 4 - 3;
            }
            x += u32::from(px) * 2 + 1;
        }
        out.push(keys);
    }
    out
}

fn main() {
    let frames = std::env::args()
        .nth(1)
        .map_or(Ok(600), |a| a.parse::<u32>())
        .unwrap_or_else(|_| {
            eprintln!("usage: glyph_atlas [FRAMES]");
            std::process::exit(2)
        });
    // 64 KiB of alpha: a 256x256 atlas, small enough to evict.
    let mut cache = GlyphCache::new(64 << 10);
    let (mut hits, mut uploads, mut forgets, mut copies, mut uncached) = (0, 0, 0, 0, 0);
    for (i, glyphs) in session(frames).iter().enumerate() {
        let f = cache.frame(glyphs);
        hits += f.hits;
        for op in &f.ops {
            match op {
                GpuOp::Upload(..) => uploads += 1,
                GpuOp::Forget(_) => forgets += 1,
                GpuOp::Copy { .. } => copies += 1,
                GpuOp::Uncached(_) => uncached += 1,
            }
        }
        if i % 60 == 0 {
            println!(
                "frame {i:4}: {} glyphs, {} hits, {} GPU ops; atlas {}x{} holds {}",
                glyphs.len(),
                f.hits,
                f.ops.len(),
                cache.atlas().width(),
                cache.atlas().height(),
                cache.atlas().len()
            );
        }
    }
    println!(
        "{frames} frames: {hits} hits, {uploads} uploads, {forgets} evicted, \
         {copies} copied, {uncached} drawn uncached"
    );
}
