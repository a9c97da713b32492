//! The glyph-atlas example's loop, checked against what it reports: a model
//! of the GPU texture's rectangles kept from the example's operations alone
//! must agree with the atlas after every frame, and the example's texture
//! must hold every live glyph's pixels where the atlas has it.

#[allow(dead_code)]
#[path = "../examples/glyph_atlas.rs"]
mod glyph_atlas;

use std::collections::HashMap;

use glyph_atlas::{GlyphCache, GlyphKey, GpuOp, glyph_size, rasterize, session};
use surfcache::Placement;

/// The rectangles a GPU texture holds, from the operations alone.
#[derive(Default)]
struct Texture {
    live: HashMap<GlyphKey, Placement>,
    forgotten: u64,
    copied: u64,
    uploaded: u64,
    uncached: u64,
}

impl Texture {
    fn apply(&mut self, op: &GpuOp) {
        match *op {
            GpuOp::Forget(key) => {
                // Reported once: a glyph is forgotten only while it is live.
                assert!(self.live.remove(&key).is_some(), "{key:?} forgotten twice");
                self.forgotten += 1;
            }
            GpuOp::Copy { key, from, to } => {
                assert_eq!(
                    self.live.get(&key),
                    Some(&from),
                    "{key:?} moved from elsewhere"
                );
                self.live.insert(key, to);
                self.copied += 1;
            }
            GpuOp::Upload(key, rect) => {
                assert!(!self.live.contains_key(&key), "{key:?} uploaded while live");
                let (w, h) = glyph_size(key);
                let stored = if rect.rotated { (h, w) } else { (w, h) };
                assert_eq!((rect.width, rect.height), stored, "{key:?}");
                self.live.insert(key, rect);
                self.uploaded += 1;
            }
            GpuOp::Uncached(_) => self.uncached += 1,
        }
    }

    /// No two live rectangles share a texel, and all are inside the atlas.
    fn assert_disjoint(&self, width: u16, height: u32) {
        let (w, h) = (usize::from(width), height as usize);
        let mut owner: Vec<Option<GlyphKey>> = vec![None; w * h];
        for (&key, r) in &self.live {
            let (x0, y0) = (usize::from(r.x), r.y as usize);
            assert!(
                x0 + usize::from(r.width) <= w && y0 + usize::from(r.height) <= h,
                "{key:?} at {r:?} is outside the {w}x{h} atlas"
            );
            for y in y0..y0 + usize::from(r.height) {
                for x in x0..x0 + usize::from(r.width) {
                    if let Some(other) = owner[y * w + x].replace(key) {
                        panic!("{key:?} at {r:?} overlaps {other:?} at ({x}, {y})");
                    }
                }
            }
        }
    }
}

#[test]
fn the_example_reports_every_change_of_the_atlas() {
    let mut cache = GlyphCache::new(64 << 10);
    let mut texture = Texture::default();
    let mut hits = 0;
    for glyphs in session(900) {
        let frame = cache.frame(&glyphs);
        hits += frame.hits;
        for op in &frame.ops {
            texture.apply(op);
        }
        let atlas = cache.atlas();
        texture.assert_disjoint(atlas.width(), atlas.height());
        // Every glyph the texture holds is in the atlas, where it says,
        // and the atlas holds nothing else.
        for (key, rect) in &texture.live {
            assert_eq!(atlas.peek(key), Some(*rect), "{key:?}");
        }
        assert_eq!(atlas.len(), texture.live.len());
        assert_eq!(cache.rects(), &texture.live);
        // The texture holds every live glyph's pixels where the atlas has
        // it: uploads transposed where rotated, moves copied in order.
        for (&key, rect) in &texture.live {
            let (w, h) = glyph_size(key);
            let pixels = rasterize(key);
            for v in 0..h {
                for u in 0..w {
                    let want = pixels[usize::from(v) * usize::from(w) + usize::from(u)];
                    assert_eq!(
                        cache.texel(rect, u, v),
                        want,
                        "{key:?} ({u}, {v}) at {rect:?}"
                    );
                }
            }
        }
        // Every glyph of the frame is drawn: from the atlas or uncached.
        let uncached = frame
            .ops
            .iter()
            .filter(|op| matches!(op, GpuOp::Uncached(_)))
            .count();
        let drawn = glyphs.iter().filter(|g| atlas.peek(g).is_some()).count();
        assert_eq!(drawn + uncached, glyphs.len());
        atlas.check_invariants().unwrap();
    }
    // The session is one that evicts, and the atlas is mostly hit.
    assert!(texture.forgotten > 1000, "{} forgotten", texture.forgotten);
    assert!(texture.copied > 100, "{} copied", texture.copied);
    assert!(
        texture.live.values().any(|r| r.rotated),
        "some glyphs stored rotated"
    );
    assert!(
        hits as u64 > 4 * texture.uploaded,
        "{hits} hits, {} uploads",
        texture.uploaded
    );
}
