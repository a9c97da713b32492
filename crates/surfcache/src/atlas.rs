//! Rectangles only: the cache's placement and eviction for GPU atlases.

use std::hash::Hash;

use crate::config::{CacheConfig, ConfigError};
use crate::error::InsertError;
use crate::packer::{Packer, Placement};

/// The same placement, eviction and pinning as
/// [`SurfaceCache`](crate::SurfaceCache), with no texels: a key goes in, a
/// rectangle comes out, and the caller is told which keys were evicted so it
/// can forget them. For glyph, light-map, decal or thumbnail atlases on a GPU.
///
/// The atlas is `page_width` texels wide and as many rows tall as the budget
/// gives at `texel_bytes` bytes per texel; a placement's rectangle in it is
/// `(x, y, width, height)`.
///
/// ```
/// use surfcache::{Atlas, CacheConfig};
///
/// let mut atlas = Atlas::new(CacheConfig::with_budget(1 << 20), 4).unwrap();
/// atlas.begin_frame();
/// let glyph = atlas.insert('a', 12, 17).unwrap();
/// assert!(glyph.evicted.is_empty());
/// let rect = glyph.placement;
/// // As asked or, where a page wastes less that way, rotated: the glyph's
/// // (u, v) is then at (v, u) of the rectangle (`CacheConfig::rotate`).
/// let stored = if rect.rotated { (17, 12) } else { (12, 17) };
/// assert_eq!((rect.width, rect.height), stored);
/// // Upload the glyph's pixels at (rect.x, rect.y) ...
/// assert_eq!(atlas.get(&'a'), Some(rect));
/// ```
pub struct Atlas<K> {
    packer: Packer<K>,
}

/// The result of [`Atlas::insert`].
#[derive(Debug)]
pub struct Allocation<'a, K> {
    /// Where the new rectangle is.
    pub placement: Placement,
    /// Keys thrown out to make room: their rectangles are no longer valid.
    pub evicted: &'a [K],
    /// Everything the placement did besides placing, in order: evictions,
    /// moves (copy each moved rectangle's texels, in this order) and
    /// divisions of slab rows into pages.
    pub changes: &'a [crate::Change<K>],
}

impl<K: Hash + Eq + Clone> Atlas<K> {
    crate::packer::delegate_to_packer!();

    /// An atlas shaped by `config`, whose budget is counted in texels of
    /// `texel_bytes` bytes (4 for RGBA8, 1 for an alpha-only glyph atlas).
    pub fn new(config: CacheConfig, texel_bytes: usize) -> Result<Self, ConfigError> {
        Ok(Atlas {
            packer: Packer::new(&config, texel_bytes)?,
        })
    }

    /// Width of the atlas in texels.
    pub fn width(&self) -> u16 {
        self.packer.page_width()
    }

    /// Height of the atlas in texels (rows used by pages).
    pub fn height(&self) -> u32 {
        self.packer.rows()
    }

    /// Where `key` is, marking it used.
    pub fn get(&mut self, key: &K) -> Option<Placement> {
        self.packer.get(key)
    }

    /// Where `key` is, without marking it used.
    pub fn peek(&self, key: &K) -> Option<Placement> {
        self.packer.peek(key)
    }

    /// Places a rectangle for `key` (replacing one of the same key).
    pub fn insert(
        &mut self,
        key: K,
        width: u16,
        height: u16,
    ) -> Result<Allocation<'_, K>, InsertError> {
        let slot = self.packer.insert(key, width, height)?;
        Ok(Allocation {
            placement: self.packer.placement_of(slot),
            evicted: self.packer.last_evicted(),
            changes: self.packer.last_changes(),
        })
    }
}
