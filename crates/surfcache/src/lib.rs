//! # surfcache — the KAGE surface cache
//!
//! A software renderer that lights its textures with illumination maps
//! blends every texel of a lit surface once and keeps the result in a
//! *surface cache*, so that later frames texture straight from it. This crate
//! is that cache as Paul Nettle described it for Terminal Reality's KAGE
//! engine (1997), grown into a library:
//!
//! - surfaces of **any size** up to 256×256 (no power-of-two rounding), so
//!   only the texels a polygon covers at its mip level are cached;
//! - **pages** 256 texels wide and of varied heights, surfaces side by side
//!   in a page, so that every surface is addressed with one fixed stride;
//!   the arena's rows are padded to 264 texels
//!   ([`CacheConfig::row_padding`]) so that a column's texels (a sliver
//!   stored rotated) spread over the CPU's L1 cache sets;
//! - **height classes** in steps of 8, their page counts laid out along a
//!   perspective curve ([`Layout`]);
//! - **hash lookup**, **LRU by access count**, **best-fit insertion** that
//!   reuses a gap or evicts the oldest contiguous run of surfaces;
//! - **frame pinning**: nothing used in the current frame is evicted;
//! - **pages re-divided by demand** (the article's future work): the arena
//!   is cut into slabs as tall as the tallest class; free slab rows become a
//!   page of a class the first time it needs room, a page that empties gives
//!   its rows back, and the coldest rows of the whole cache are taken back
//!   for a class when everything they hold is older than what the class
//!   would evict: one LRU decision across classes ([`CacheConfig::redivide`]);
//! - **compaction** and **rotated storage** of slivers, the article's other
//!   future work: whole pages move so that scattered free rows join into a
//!   taller page, gaps of a page join, within a per-frame budget of texels
//!   moved ([`CacheConfig::move_budget`]); a surface is stored with `u` and
//!   `v` swapped where that wastes less ([`CacheConfig::rotate`]); both on
//!   by default and reported as [`Change`]s;
//! - the article's **waste** measure, kept incrementally ([`Stats`]);
//! - a **rectangles-only** [`Atlas`] with the same placement and eviction
//!   for GPU atlases.
//!
//! ## A page
//!
//! ```text
//!  x = 0                                                       x = 255
//!  ┌──────────┬─────┬──────────┬───────────────────┬────────┬──────┐
//!  │ surface  │ srf │   gap    │      surface      │  srf   │ gap  │ page of
//!  │  (16 h)  ├─────┘  free    │       (16 h)      ├────────┘ free │ height 16
//!  │          │ waste          │                   │  waste        │
//!  └──────────┴────────────────┴───────────────────┴───────────────┘
//! ```
//!
//! A surface of `w × h` goes to the pages of the smallest height class `H ≥ h`
//! and wastes `(H − h) · w` texels above it; gaps between surfaces are free,
//! not waste.
//!
//! ## How a request is served
//!
//! **A hit** ([`SurfaceCache::get`], [`Atlas::get`]) is one hash probe from
//! the key to its slot, and writes into its page: the surface's MRU stamp
//! (the cache's access count, bumped) in its entry there, which the slot
//! names, and the page's newest stamp,
//! and on the page's first touch in a frame a note that it moved to the
//! recent end of the LRU orders of pages. The relinks themselves wait for
//! the next insertion, removal or frame, and are made then in the order of
//! the touches. Nothing is done per frame beyond them: a frame's start is a
//! stamp, and a surface is pinned when its stamp is after it.
//!
//! **A miss** ([`SurfaceCache::insert`], [`SurfaceCache::place`],
//! [`Atlas::insert`]) stores the surface rotated where that wastes less
//! ([`CacheConfig::rotate`]), takes the smallest height class at least as
//! tall, and tries in order, the first that succeeds:
//!
//! 1. a gap of width `≥ w` in a page of the class (an index of pages by
//!    widest gap answers in O(page width / 64) or O(log pages));
//! 2. free rows: a slab's free rows become a new page of the class (a
//!    *division*; slabs are indexed by their largest free run);
//! 3. free rows made by moving pages: when the cache's free rows add up to
//!    a page of the class but are scattered, whole pages not used this frame
//!    move to free rows of other slabs so that a run joins, within the
//!    per-frame move budget ([`CacheConfig::move_budget`]);
//! 4. in-page compaction: a page of the class whose gaps add up to `w` has
//!    its surfaces shifted left, within the same budget;
//! 5. eviction, the article's best fit: in the class's pages touched least
//!    recently ([`CacheConfig::search_pages`]), the shortest run of
//!    neighbouring surfaces and gaps at least `w` wide, none used this
//!    frame, whose newest member is oldest ([`Policy`]); or, with
//!    [`CacheConfig::redivide`], rows of a slab taken back (a run of whole
//!    pages none used this frame) if everything they hold is older than that
//!    run, one LRU decision across classes. Where the run holds a surface
//!    the previous frame used, a gap in a class up to twice as tall is taken
//!    first (it wastes rows but evicts nothing);
//! 6. a gap, then a run, in the next taller classes;
//!
//! and otherwise [`InsertError::NoRoom`], a *reject*. A class refused in an
//! epoch (no frame, touch, removal or insertion since) refuses as wide a
//! surface again without a search. Each search keeps such a memo of its own
//! refusals, cleared only by what can change its answer: the run search of
//! a class by a change to that class's pages (a touch, a placement or
//! removal, a page carved or released) or a new frame; the rows search by a
//! page touched, carved, released or moved, or a new frame; the page-move
//! search by a change to the free rows or the pinned pages. A repeated
//! request that cannot be placed (a frame that asks for more than fits)
//! then costs a few comparisons per search. With fixed pages
//! ([`CacheConfig::redivide`] off) steps 2, 3 and the rows of 5 do not
//! exist: the pages are the layout's, for the cache's life, as in the
//! article.
//!
//! **Costs.** A hit: one probe and O(1) writes; its relinks, O(1) each, once
//! per page per frame. A miss: O(entries of the candidate pages + pages of
//! the candidate slabs), a number bounded by the configuration
//! ([`CacheConfig::search_pages`], [`CacheConfig::search_depth`]), flat in
//! the size of the cache; the searches walk the LRU orders from the oldest
//! end and stop at the first page too young to matter. The buffers of the
//! searches are reused, so a miss allocates only when a page's list of
//! surfaces or the hash table grows. `BENCHMARKS.md` ("The cost of a
//! request") has the instruction counts.
//!
//! ## A renderer's use
//!
//! ```
//! use surfcache::{CacheConfig, SurfaceCache};
//!
//! // 2 MiB of 16-bit texels in pages 256 wide, rows 264 apart.
//! let mut cache: SurfaceCache<(u32, u8)> = SurfaceCache::new(CacheConfig::default()).unwrap();
//!
//! cache.begin_frame();
//! let key = (42, 1); // polygon 42 at mip level 1
//! let (surface, hit) = cache
//!     .get_or_insert_with(key, 40, 24, |slot| {
//!         // Blend texture × light into the slot, row by row.
//!         for v in 0..slot.placement.height {
//!             slot.row_mut(v).fill(0x7bef);
//!         }
//!     })
//!     .unwrap();
//! assert!(!hit);
//! // The rasterizer reads texel (u, v) at texels[v * stride + u].
//! assert_eq!(surface.texels[3 * surface.stride + 5], 0x7bef);
//! assert_eq!(surface.stride, 256 + 8); // page width + row padding
//!
//! // Next frame: a hit, no blending.
//! cache.begin_frame();
//! assert!(cache.get(&key).is_some());
//! assert_eq!(cache.stats().hits, 1);
//! ```
//!
//! ## Filling a frame's misses in parallel
//!
//! [`SurfaceCache::place`] places without writing (once a frame has
//! begun, what it places stays where it is until the next
//! [`begin_frame`](SurfaceCache::begin_frame): nothing used in the frame
//! is evicted or moved); [`SurfaceCache::pages_by_index_mut`] then hands
//! out every page's rows as disjoint `&mut` slices, by page index, so the
//! surfaces of different pages can be blended on different threads with no
//! `unsafe` in the caller ([`SurfaceCache::pages_mut`] gives the same pages
//! in row order). Writing through [`SurfaceMut::texel_mut`] or
//! [`SurfaceMut::write_row`], in surface coordinates, a writer need not
//! care whether a surface is stored rotated.
//!
//! ```
//! use surfcache::{CacheConfig, Placement, SurfaceCache};
//!
//! let mut cache: SurfaceCache<u32> = SurfaceCache::new(CacheConfig::default()).unwrap();
//! cache.begin_frame();
//! // 1. Place the frame's misses; nothing is written yet.
//! let mut placed: Vec<(u32, Placement)> = (0..100u32)
//!     .map(|key| {
//!         let (w, h) = (4 + (key % 13) as u16 * 19, 1 + (key % 7) as u16 * 11);
//!         (key, cache.place(key, w, h).unwrap())
//!     })
//!     .collect();
//! // 2. One task per page: the surfaces of a page share its rows.
//! placed.sort_by_key(|(_, p)| (p.page, p.x));
//! let mut pages = cache.pages_by_index_mut();
//! std::thread::scope(|scope| {
//!     for group in placed.chunk_by(|a, b| a.1.page == b.1.page) {
//!         let mut page = pages.take(group[0].1.page).unwrap();
//!         scope.spawn(move || {
//!             for (key, placement) in group {
//!                 let mut surface = page.surface(placement);
//!                 // "Blend" in surface coordinates, rotated or not.
//!                 let (w, _) = surface.size();
//!                 surface.fill_with(|u, v| ((*key as u16) << 8) | ((u ^ v) & 0xff));
//!                 surface.write_row(0, &vec![*key as u16; usize::from(w)]);
//!             }
//!         });
//!     }
//! });
//! // 3. The rasterizer reads them.
//! for (key, _) in &placed {
//!     let s = cache.peek(key).unwrap();
//!     let (w, h) = s.size();
//!     assert_eq!(*s.texel(w - 1, 0), *key as u16);
//!     if h > 1 {
//!         let expected = ((*key as u16) << 8) | (((w - 1) ^ (h - 1)) & 0xff);
//!         assert_eq!(*s.texel(w - 1, h - 1), expected);
//!     }
//! }
//! ```
//!
//! ## Rectangles only
//!
//! See [`Atlas`]: the same placement and eviction, returning rectangles and
//! the keys evicted.
//!
//! ## Limits
//!
//! - A surface larger than `max_width × max_height` is refused
//!   ([`InsertError::TooLarge`]): split polygons first.
//! - When every surface that could make room is pinned by the current frame,
//!   insertion fails with [`InsertError::NoRoom`] (a *reject*); the caller
//!   falls back (a coarser mip, texturing without the cache).
//! - The eviction search is bounded ([`CacheConfig::search_pages`]): it
//!   looks at the class's pages touched least recently and the slabs of the
//!   cache's pages touched least recently, at a cost that does not grow with
//!   the cache; on real fly-throughs it misses within 1 % of the exhaustive
//!   search (`search_depth: None`), which looks at every page and slab.
//! - Rows are taken back a run of whole pages at a time, and only pages
//!   none of whose surfaces was used in the current frame: a frame whose
//!   surfaces are spread over every slab can still be refused room while
//!   gaps stand free in pages of other heights. With `redivide: false`
//!   pages keep their height for the cache's life, as in the article.
#![forbid(unsafe_code)]

mod atlas;
mod cache;
mod config;
mod error;
mod layout;
mod packer;
mod stats;
pub mod units;

pub use atlas::{Allocation, Atlas};
pub use cache::{PageMut, PagesMut, Surface, SurfaceCache, SurfaceMut};
pub use config::{CacheConfig, ConfigError, GapChoice, Layout, ParseError, Policy};
pub use error::InsertError;
pub use layout::{PagePlan, class_heights, plan_pages};
pub use packer::{Change, Division, EntryView, PageView, Placement, Slab};
pub use stats::{ClassStats, Stats, percent};
pub use units::mib;
