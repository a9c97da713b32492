//! The surface cache with its pixel arena.

use std::hash::Hash;

use crate::config::{CacheConfig, ConfigError};
use crate::error::InsertError;
use crate::packer::{Change, Packer, Placement};

/// A cache of lit surfaces in one arena of `T` texels: rows of
/// `page_width` texels, each followed by
/// [`row_padding`](CacheConfig::row_padding) texels that no surface holds.
///
/// Texel `(u, v)` of a surface placed at `(x, y)` is
/// `arena[(y + v) * stride + x + u]` with `stride == page_width +
/// row_padding` ([`SurfaceCache::stride`]). Nothing the cache does writes
/// the padding: only a caller writing past a surface's row can.
/// [How a request is served](crate#how-a-request-is-served), at what cost,
/// is in the crate documentation, with an example.
pub struct SurfaceCache<K, T = u16> {
    packer: Packer<K>,
    arena: Vec<T>,
    config: CacheConfig,
}

/// A cached surface, read-only.
///
/// Texel `(u, v)` is `texels[v * stride + u]`, or `texels[u * stride + v]`
/// where [`Placement::rotated`] says it is stored with `u` and `v` swapped
/// ([`Surface::texel`] does either).
#[derive(Debug)]
pub struct Surface<'a, T> {
    /// Where it is.
    pub placement: Placement,
    /// Distance in texels between vertically neighbouring stored texels.
    pub stride: usize,
    /// The stored texels from the first to the last, row by row.
    pub texels: &'a [T],
}

/// A surface just placed (or looked up for writing), its texels writable.
///
/// A surface may be stored rotated ([`Placement::rotated`], on by default
/// through [`CacheConfig::rotate`]): [`SurfaceMut::texel_mut`],
/// [`SurfaceMut::write_row`] and [`SurfaceMut::fill_with`] take surface
/// coordinates and write wherever the texel is stored, so a writer need not
/// transpose; [`SurfaceMut::row_mut`] hands out a stored row, for a writer
/// that handles rotation itself.
///
/// ```
/// use surfcache::{CacheConfig, SurfaceCache};
///
/// let mut cache: SurfaceCache<u32> = SurfaceCache::new(CacheConfig::default()).unwrap();
/// cache.begin_frame();
/// // A sliver: stored rotated where that wastes less.
/// let mut s = cache.insert(7, 200, 3).unwrap();
/// assert_eq!(s.size(), (200, 3));
/// s.fill_with(|u, v| u * 10 + v);
/// *s.texel_mut(199, 2) = 1;
/// s.write_row(0, &[5; 200]);
/// let s = cache.peek(&7).unwrap();
/// assert_eq!((*s.texel(4, 1), *s.texel(199, 2), *s.texel(9, 0)), (41, 1, 5));
/// ```
///
/// [`CacheConfig::rotate`]: crate::CacheConfig::rotate
#[derive(Debug)]
pub struct SurfaceMut<'a, T> {
    /// Where it is.
    pub placement: Placement,
    /// Distance in texels between vertically neighbouring stored texels.
    pub stride: usize,
    /// The stored texels from the first to the last, row by row: texel
    /// `(u, v)` is `texels[v * stride + u]`, or `texels[u * stride + v]`
    /// where the surface is stored rotated.
    pub texels: &'a mut [T],
}

/// The texels of one page, writable: what [`SurfaceCache::pages_mut`] hands
/// out so that the surfaces of different pages can be filled concurrently.
#[derive(Debug)]
pub struct PageMut<'a, T> {
    /// Index of the page.
    pub index: u32,
    /// First arena row of the page.
    pub y: u32,
    /// Rows in the page.
    pub height: u16,
    /// The page's rows, `stride` texels each (the last `stride −
    /// page_width` of a row are padding).
    pub texels: &'a mut [T],
    /// Texels from a row to the next.
    pub stride: usize,
}

impl<'a, T> PageMut<'a, T> {
    /// The texels of a surface placed in this page, writable.
    ///
    /// # Panics
    /// If `placement` is not in this page.
    pub fn surface(&mut self, placement: &Placement) -> SurfaceMut<'_, T> {
        assert_eq!(placement.page, self.index, "the surface is in another page");
        let start = usize::from(placement.x);
        let len = span(placement, self.stride);
        SurfaceMut {
            placement: *placement,
            stride: self.stride,
            texels: &mut self.texels[start..start + len],
        }
    }
}

impl<T> Surface<'_, T> {
    /// The surface's width and height as it was asked for (surface
    /// coordinates), whether or not it is stored rotated.
    pub fn size(&self) -> (u16, u16) {
        surface_size(&self.placement)
    }

    /// Texel `(u, v)` of the surface, rotated or not.
    pub fn texel(&self, u: u16, v: u16) -> &T {
        let (col, row) = if self.placement.rotated {
            (v, u)
        } else {
            (u, v)
        };
        debug_assert!(col < self.placement.width && row < self.placement.height);
        &self.texels[usize::from(row) * self.stride + usize::from(col)]
    }

    /// Stored row `v`, `width` texels.
    pub fn row(&self, v: u16) -> &[T] {
        let start = usize::from(v) * self.stride;
        &self.texels[start..start + usize::from(self.placement.width)]
    }
}

impl<T: Copy> SurfaceMut<'_, T> {
    /// Stored row `v`, `placement.width` texels, writable: row `v` of the
    /// surface, or its column `v` where it is stored rotated (see
    /// [`SurfaceMut::write_row`] for a row in surface coordinates).
    pub fn row_mut(&mut self, v: u16) -> &mut [T] {
        let start = usize::from(v) * self.stride;
        &mut self.texels[start..start + usize::from(self.placement.width)]
    }

    /// Sets every texel of the surface to `value`.
    pub fn fill(&mut self, value: T) {
        for v in 0..self.placement.height {
            self.row_mut(v).fill(value);
        }
    }

    /// The surface's width and height as it was asked for (surface
    /// coordinates), whether or not it is stored rotated.
    pub fn size(&self) -> (u16, u16) {
        surface_size(&self.placement)
    }

    /// Texel `(u, v)` of the surface (surface coordinates), writable,
    /// wherever it is stored: at stored column `v`, row `u` where the
    /// surface is rotated.
    ///
    /// # Panics
    /// If `(u, v)` is outside the surface's [`size`](SurfaceMut::size).
    pub fn texel_mut(&mut self, u: u16, v: u16) -> &mut T {
        let (w, h) = self.size();
        assert!(
            u < w && v < h,
            "texel ({u}, {v}) is outside the {w}x{h} surface"
        );
        let (col, row) = if self.placement.rotated {
            (v, u)
        } else {
            (u, v)
        };
        &mut self.texels[usize::from(row) * self.stride + usize::from(col)]
    }

    /// Writes row `v` of the surface (surface coordinates), `src` being its
    /// texels from `u = 0`: one stored row, or one stored column where the
    /// surface is rotated.
    ///
    /// # Panics
    /// If `v` is not a row of the surface or `src` is not as long as the
    /// surface is wide.
    pub fn write_row(&mut self, v: u16, src: &[T]) {
        let (w, h) = self.size();
        assert!(v < h, "row {v} is outside the {w}x{h} surface");
        assert_eq!(
            src.len(),
            usize::from(w),
            "a row of the {w}x{h} surface is {w} texels"
        );
        if self.placement.rotated {
            let column = self.texels[usize::from(v)..]
                .iter_mut()
                .step_by(self.stride);
            for (out, &t) in column.zip(src) {
                *out = t;
            }
        } else {
            self.row_mut(v).copy_from_slice(src);
        }
    }

    /// Sets every texel `(u, v)` of the surface (surface coordinates) to
    /// `f(u, v)`, visiting them in the order they are stored.
    pub fn fill_with(&mut self, mut f: impl FnMut(u16, u16) -> T) {
        let (width, height, rotated) = (
            self.placement.width,
            self.placement.height,
            self.placement.rotated,
        );
        for row in 0..height {
            let start = usize::from(row) * self.stride;
            let stored = &mut self.texels[start..start + usize::from(width)];
            for (col, out) in (0..width).zip(stored) {
                *out = if rotated { f(row, col) } else { f(col, row) };
            }
        }
    }
}

/// A placement's size in surface coordinates.
fn surface_size(p: &Placement) -> (u16, u16) {
    if p.rotated {
        (p.height, p.width)
    } else {
        (p.width, p.height)
    }
}

/// Every page's texels, writable and disjoint, reached by page index
/// ([`Placement::page`]): what [`SurfaceCache::pages_by_index_mut`] returns.
/// [`PagesMut::take`] moves a page out, so that each page can go to a
/// thread of its own.
#[derive(Debug)]
pub struct PagesMut<'a, T> {
    /// Slot `i` holds page `i`, unless it is not a live page or was taken.
    pages: Vec<Option<PageMut<'a, T>>>,
}

impl<'a, T> PagesMut<'a, T> {
    /// Page `page`, writable; `None` if there is no such page or it was
    /// taken.
    pub fn get_mut(&mut self, page: u32) -> Option<&mut PageMut<'a, T>> {
        self.pages.get_mut(page as usize)?.as_mut()
    }

    /// Moves page `page` out (to hand it to another thread); `None` if
    /// there is no such page or it was taken before.
    pub fn take(&mut self, page: u32) -> Option<PageMut<'a, T>> {
        self.pages.get_mut(page as usize)?.take()
    }

    /// The texels of the surface at `placement`, writable; `None` if its
    /// page was taken.
    pub fn surface(&mut self, placement: &Placement) -> Option<SurfaceMut<'_, T>> {
        Some(self.get_mut(placement.page)?.surface(placement))
    }

    /// The pages not taken, by index.
    pub fn into_pages(self) -> impl Iterator<Item = PageMut<'a, T>> {
        self.pages.into_iter().flatten()
    }
}

/// Texels from a surface's first to its last, with the stride.
fn span(p: &Placement, stride: usize) -> usize {
    (usize::from(p.height) - 1) * stride + usize::from(p.width)
}

fn start(p: &Placement, stride: usize) -> usize {
    p.y as usize * stride + usize::from(p.x)
}

impl<K: Hash + Eq + Clone, T: Copy + Default> SurfaceCache<K, T> {
    crate::packer::delegate_to_packer!();

    /// A cache shaped by `config`; the arena of `budget_bytes / size_of::<T>()`
    /// texels (rounded down to whole page rows), and the rows' padding, is
    /// allocated here ([`SurfaceCache::arena_bytes`]), and
    /// [`ConfigError::OutOfMemory`] returned if the allocator refuses it.
    pub fn new(config: CacheConfig) -> Result<Self, ConfigError> {
        let packer = Packer::new(&config, size_of::<T>())?;
        let texels = (packer.rows() as usize).saturating_mul(config.stride());
        // A budget the machine cannot hold is an error, not an abort.
        let mut arena = Vec::new();
        arena
            .try_reserve_exact(texels)
            .map_err(|_| ConfigError::OutOfMemory {
                bytes: texels.saturating_mul(size_of::<T>()),
            })?;
        arena.resize(texels, T::default());
        Ok(SurfaceCache {
            packer,
            arena,
            config,
        })
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &CacheConfig {
        &self.config
    }

    /// Texels between vertically neighbouring texels: the page width and
    /// the row padding ([`CacheConfig::stride`]).
    pub fn stride(&self) -> usize {
        self.config.stride()
    }

    /// Bytes of the arena: the budget's page rows and their padding.
    pub fn arena_bytes(&self) -> usize {
        self.arena.len() * size_of::<T>()
    }

    /// The whole arena, `stride` texels per row (padding included).
    pub fn arena(&self) -> &[T] {
        &self.arena
    }

    /// Looks up `key` and stamps it as used (a hit).
    pub fn get(&mut self, key: &K) -> Option<Surface<'_, T>> {
        let p = self.packer.get(key)?;
        Some(self.view(p))
    }

    /// Looks up `key` without stamping it or counting a hit.
    pub fn peek(&self, key: &K) -> Option<Surface<'_, T>> {
        self.packer.peek(key).map(|p| self.view(p))
    }

    /// The texels of a cached surface, writable, without stamping it.
    pub fn peek_mut(&mut self, key: &K) -> Option<SurfaceMut<'_, T>> {
        let p = self.packer.peek(key)?;
        Some(self.view_mut(p))
    }

    /// Places a surface of `width × height` for `key` (replacing one of the
    /// same key), evicting the best-fit run if there is no gap, and returns
    /// its texels to fill. The texels hold whatever was there before. The
    /// evicted keys are in [`SurfaceCache::last_evicted`].
    pub fn insert(
        &mut self,
        key: K,
        width: u16,
        height: u16,
    ) -> Result<SurfaceMut<'_, T>, InsertError> {
        let p = self.place(key, width, height)?;
        Ok(self.view_mut(p))
    }

    /// Like [`SurfaceCache::insert`] but returns only where the surface went,
    /// so that a frame's misses can all be placed first and then filled
    /// together through [`SurfaceCache::pages_mut`].
    pub fn place(&mut self, key: K, width: u16, height: u16) -> Result<Placement, InsertError> {
        let slot = self.packer.insert(key, width, height);
        self.apply_moves();
        Ok(self.packer.placement_of(slot?))
    }

    /// Copies the texels of the surfaces the last placement moved
    /// (compaction shifts surfaces left within their page, in order, so
    /// each copy reads texels no earlier copy wrote).
    fn apply_moves(&mut self) {
        let stride = self.stride();
        for change in self.packer.last_changes() {
            if let Change::Moved { from, to, .. } = change {
                for v in 0..usize::from(from.height) {
                    let src = start(from, stride) + v * stride;
                    let dst = start(to, stride) + v * stride;
                    self.arena
                        .copy_within(src..src + usize::from(from.width), dst);
                }
            }
        }
    }

    /// A hit, or on a miss a placement filled by `fill`. Returns the surface
    /// and whether it was a hit. The key must name everything that decides
    /// the texels; a key held at another size is a changed surface: it is
    /// replaced, never handed back at its old size. `fill` writes the
    /// stored texels: see [`Placement::rotated`].
    pub fn get_or_insert_with(
        &mut self,
        key: K,
        width: u16,
        height: u16,
        fill: impl FnOnce(&mut SurfaceMut<'_, T>),
    ) -> Result<(Surface<'_, T>, bool), InsertError> {
        if let Some(p) = self.packer.get_sized(&key, Some((width, height))) {
            return Ok((self.view(p), true));
        }
        let p = self.place(key, width, height)?;
        fill(&mut self.view_mut(p));
        Ok((self.view(p), false))
    }

    /// Every page's texels, writable and disjoint, top to bottom (in row
    /// order, not by page index: see [`SurfaceCache::pages_by_index_mut`]
    /// to reach a placement's page): fill the surfaces of different pages
    /// in parallel with no `unsafe`.
    pub fn pages_mut(&mut self) -> Vec<PageMut<'_, T>> {
        let stride = self.stride();
        // Row order (pages() gives it), skipping rows no page holds.
        let spans: Vec<(u32, u32, u16)> = self
            .packer
            .pages()
            .map(|p| (p.index(), p.y(), p.height()))
            .collect();
        let mut rest: &mut [T] = &mut self.arena;
        let mut row = 0u32;
        let mut out = Vec::with_capacity(spans.len());
        for (index, y, height) in spans {
            let skip = (y - row) as usize * stride;
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(skip);
            let (block, tail) = tail.split_at_mut(usize::from(height) * stride);
            rest = tail;
            row = y + u32::from(height);
            out.push(PageMut {
                index,
                y,
                height,
                texels: block,
                stride,
            });
        }
        out
    }

    /// Every page's texels, writable and disjoint, by page index: the page
    /// of a [`Placement`] is `pages.get_mut(placement.page)`, or
    /// [`PagesMut::take`] to move it to another thread. The crate
    /// documentation shows a frame's misses placed and then filled in
    /// parallel this way.
    pub fn pages_by_index_mut(&mut self) -> PagesMut<'_, T> {
        let pages = self.pages_mut();
        let n = pages
            .iter()
            .map(|p| p.index as usize + 1)
            .max()
            .unwrap_or(0);
        let mut slots: Vec<Option<PageMut<'_, T>>> = (0..n).map(|_| None).collect();
        for p in pages {
            let i = p.index as usize;
            slots[i] = Some(p);
        }
        PagesMut { pages: slots }
    }

    /// The texels of page `page`, writable; `None` if there is no such
    /// live page. O(pages): for one page now and then; a frame's fill takes
    /// [`SurfaceCache::pages_by_index_mut`] once.
    pub fn page_mut(&mut self, page: u32) -> Option<PageMut<'_, T>> {
        let (y, height) = self
            .packer
            .pages()
            .find(|p| p.index() == page)
            .map(|p| (p.y(), p.height()))?;
        let stride = self.stride();
        let start = y as usize * stride;
        Some(PageMut {
            index: page,
            y,
            height,
            texels: &mut self.arena[start..start + usize::from(height) * stride],
            stride,
        })
    }

    fn view(&self, p: Placement) -> Surface<'_, T> {
        let stride = self.stride();
        let s = start(&p, stride);
        Surface {
            placement: p,
            stride,
            texels: &self.arena[s..s + span(&p, stride)],
        }
    }

    fn view_mut(&mut self, p: Placement) -> SurfaceMut<'_, T> {
        let stride = self.stride();
        let s = start(&p, stride);
        SurfaceMut {
            placement: p,
            stride,
            texels: &mut self.arena[s..s + span(&p, stride)],
        }
    }
}
