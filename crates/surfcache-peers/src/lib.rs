//! The peers our cache is measured against, behind the same
//! [`ReplayAllocator`](surfcache_replay::ReplayAllocator) interface as `kage`, so that one replay loop, one
//! event log and one consistency check serve them all:
//!
//! | name | what | module |
//! |---|---|---|
//! | `etagere` | `etagere::AtlasAllocator` (shelves) with LRU eviction, as glyphon uses it | [`atlas`] |
//! | `etagere-bucketed` | the same on `etagere::BucketedAtlasAllocator` | [`atlas`] |
//! | `guillotiere` | the same on `guillotiere::AtlasAllocator` (guillotine cuts) | [`atlas`] |
//! | `rows` | the row scheme of rusttype's and glyph_brush's glyph caches: whole rows evicted in LRU order | [`rows`] |
//!
//! Each gets one atlas of the bytes our cache gets ([`AtlasSize`]) and
//! reports it as a single page, with every surface at its `x`, `y` inside
//! it. Frame pinning is the same for all: a surface used in the current
//! frame is never evicted, and a request that cannot be placed without
//! evicting one is rejected.
//!
//! The references with no geometry (`fluid-lru`, `fluid-belady`) and ours
//! (`kage`, `pow2`) live in `surfcache-replay`; [`AllocatorKind`] is the one
//! list of all of them, by name, and builds any.
#![forbid(unsafe_code)]

pub mod atlas;
mod kind;
mod lru;
pub mod rows;
mod size;
pub mod sweep;

pub use atlas::{AtlasCache, Etagere, EtagereBucketed, Guillotiere, Packer, Placed};
pub use kind::{AllocatorKind, BuildError, UnknownAllocator};
pub use rows::Rows;
pub use size::{AtlasSize, MAX_SIDE, SizeError};
