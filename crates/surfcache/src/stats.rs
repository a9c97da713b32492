//! Statistics, kept up to date on every mutation so that reading them costs
//! O(height classes).

/// Counters and occupancy of a cache, or of one of its height classes.
///
/// Texel counts are in texels (not bytes). Occupancy always adds up:
/// `used + waste + free == cache` for every class and for the whole.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Successful [`get`](crate::SurfaceCache::get)s.
    pub hits: u64,
    /// Surfaces placed (each request that had to be built).
    pub misses: u64,
    /// Placements refused with [`InsertError::NoRoom`](crate::InsertError::NoRoom).
    pub rejects: u64,
    /// Surfaces thrown out to make room (not counting `remove` and `clear`).
    pub evictions: u64,
    /// Sum of the areas of the placed surfaces: the texels a renderer built.
    pub texels_built: u64,
    /// Surfaces in the cache now.
    pub live_surfaces: u64,
    /// Texels covered by live surfaces.
    pub used_texels: u64,
    /// The article's waste: for each live surface of `w × h` in a page of
    /// height `H`, `(H − h) · w` texels, above the surface and unusable.
    pub waste_texels: u64,
    /// Texels in gaps: free for future surfaces.
    pub free_texels: u64,
    /// Texels in all pages.
    pub cache_texels: u64,
    /// Number of pages.
    pub pages: u64,
    /// Surfaces moved by compaction.
    pub moves: u64,
    /// Texels those moves copied.
    pub moved_texels: u64,
    /// Pages made from free slab rows (re-division by demand).
    pub divisions: u64,
}

impl Stats {
    /// `waste_texels` as a percentage of `cache_texels`.
    pub fn waste_pct(&self) -> f64 {
        percent(self.waste_texels, self.cache_texels)
    }

    /// `free_texels` as a percentage of `cache_texels`.
    pub fn free_pct(&self) -> f64 {
        percent(self.free_texels, self.cache_texels)
    }

    /// `used_texels` as a percentage of `cache_texels`.
    pub fn used_pct(&self) -> f64 {
        percent(self.used_texels, self.cache_texels)
    }

    /// Hits over hits + misses + rejects (0 before any request).
    pub fn hit_rate(&self) -> f64 {
        let requests = self.hits + self.misses + self.rejects;
        if requests == 0 {
            0.0
        } else {
            self.hits as f64 / requests as f64
        }
    }

    pub(crate) fn add(&mut self, o: &Stats) {
        self.hits += o.hits;
        self.misses += o.misses;
        self.rejects += o.rejects;
        self.evictions += o.evictions;
        self.texels_built += o.texels_built;
        self.live_surfaces += o.live_surfaces;
        self.used_texels += o.used_texels;
        self.waste_texels += o.waste_texels;
        self.free_texels += o.free_texels;
        self.cache_texels += o.cache_texels;
        self.pages += o.pages;
        self.moves += o.moves;
        self.moved_texels += o.moved_texels;
        self.divisions += o.divisions;
    }
}

/// Statistics of one height class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClassStats {
    /// Height of the class's pages.
    pub height: u16,
    /// The class's counters and occupancy (`hits` counts hits on surfaces
    /// that live in this class; `rejects` counts refusals of surfaces whose
    /// smallest fitting class is this one).
    pub stats: Stats,
}

/// `100 × part / whole`, 0 for an empty whole: every percentage of the
/// statistics (and of the renderer's summaries, which use this one).
pub fn percent(part: u64, whole: u64) -> f64 {
    if whole == 0 {
        0.0
    } else {
        100.0 * part as f64 / whole as f64
    }
}
