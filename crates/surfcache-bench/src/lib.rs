//! The peers our cache is measured against, behind the same
//! [`ReplayAllocator`] interface as `kage`, so that one replay loop, one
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
//! (`kage`, `pow2`) live in `surfcache-replay`; [`peer`] builds only the
//! peers of this crate.
#![forbid(unsafe_code)]

pub mod atlas;
mod lru;
pub mod rows;
mod size;

pub use atlas::{AtlasCache, Etagere, EtagereBucketed, Guillotiere, Packer, Placed};
pub use rows::Rows;
pub use size::{AtlasSize, MAX_SIDE, SizeError};
use surfcache_replay::ReplayAllocator;

/// The names [`peer`] knows, in the order tables list them.
pub const PEERS: [&str; 4] = ["etagere", "etagere-bucketed", "guillotiere", "rows"];

/// The peer called `name` with an atlas of `budget_bytes` of 16-bit
/// texels; `Ok(None)` if `name` is not one of [`PEERS`].
pub fn peer(
    name: &str,
    budget_bytes: usize,
) -> Result<Option<Box<dyn ReplayAllocator>>, SizeError> {
    if !PEERS.contains(&name) {
        return Ok(None);
    }
    let size = AtlasSize::for_budget(budget_bytes)?;
    Ok(Some(match name {
        "etagere" => Box::new(Etagere::new(size)),
        "etagere-bucketed" => Box::new(EtagereBucketed::new(size)),
        "guillotiere" => Box::new(Guillotiere::new(size)),
        _ => Box::new(Rows::new(size)),
    }))
}
