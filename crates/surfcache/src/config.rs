//! How a cache is shaped: page width, largest surface, byte budget, height
//! step, layout and the eviction policies. A [`CacheConfig`] is plain data;
//! [`CacheConfig::validate`] (called by every constructor) checks it once and
//! turns it into the page plan the cache is built from.

use std::fmt;
use std::str::FromStr;

use crate::layout::{PagePlan, plan_pages};

/// The shape of a cache: everything that is fixed when it is built.
///
/// ```
/// use surfcache::{CacheConfig, Layout};
/// let config = CacheConfig {
///     budget_bytes: 8 << 20,
///     layout: Layout::Uniform,
///     ..CacheConfig::default()
/// };
/// assert_eq!(config.page_width, 256);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CacheConfig {
    /// Width of every page in texels. A power of two in 1..=32768.
    /// Default value: 256.
    pub page_width: u16,
    /// Texels of padding after every row of the arena, which no surface
    /// ever holds: the arena's rows are `page_width + row_padding` texels
    /// apart ([`SurfaceCache::stride`](crate::SurfaceCache::stride)), so
    /// that the rows of a column (a sliver stored rotated) do not all fall
    /// in the same few sets of the CPU's L1 data cache, as they do when rows
    /// are 512 bytes apart. In 0..=`page_width`. The budget counts page
    /// texels only: the padding is arena memory beyond it (3.1 % at the
    /// default), and placement is the same at any padding. An
    /// [`Atlas`](crate::Atlas) has no texels and ignores it. Default value:
    /// [`CacheConfig::DEFAULT_ROW_PADDING`].
    pub row_padding: u16,
    /// Widest surface accepted, 1..=`page_width`. Default value: 256.
    pub max_width: u16,
    /// Tallest surface accepted, 1..=32768. Default value: 256.
    pub max_height: u16,
    /// Size of the arena in bytes; the number of texels is this divided by
    /// the texel size (2 bytes for the default `u16` texels and for
    /// [`Atlas`](crate::Atlas)). Default value: 2 MiB.
    pub budget_bytes: usize,
    /// Difference in height between neighbouring height classes of the
    /// built-in layouts: classes are `step, 2·step, …` up to `max_height`.
    /// Default value: 8 (the article's figure).
    pub height_step: u16,
    /// How many pages of each height class the budget is split into.
    /// Default value: [`Layout::default`].
    pub layout: Layout,
    /// What "the oldest combined MRU" of a run of surfaces means.
    /// Default value: [`Policy::default`].
    pub policy: Policy,
    /// Which gap a new surface goes into when several are wide enough.
    /// Default value: [`GapChoice::default`].
    pub gap_choice: GapChoice,
    /// How far the eviction search goes beyond the
    /// [`search_pages`](Self::search_pages) candidates: `Some(n)` looks at
    /// `n` more of the class's pages touched least recently (and as many
    /// more slabs when rows are taken back); `None` searches every page and
    /// slab: exact, the reference the bounded search is tested against, but
    /// its cost grows with the cache. Default value: `Some(0)`.
    pub search_depth: Option<usize>,
    /// How many of the class's pages touched least recently the eviction
    /// search scans for a run of surfaces (ignored when `search_depth` is
    /// `None`); rows to take back are sought in the slabs of the cache's
    /// pages touched least recently that could hold a winning run, up to
    /// four times as many slabs, found in a walk of at most sixteen times as
    /// many pages. This bounds a miss to scanning `search_pages +
    /// search_depth` pages of the class and `4 × (search_pages +
    /// search_depth)` slabs.
    /// Default value: 8 (on six real fly-throughs at 2 to 32 MiB, 8% fewer
    /// misses + rejects than 2, within 1% of 16 and of the exhaustive
    /// search; see `BENCHMARKS.md`).
    pub search_pages: usize,
    /// Pages re-divided by demand (the article's "future work"). The arena
    /// is cut into *slabs* as tall as the tallest class, all rows free at
    /// first; the first time a class needs room and has no gap, free rows
    /// become a page of its height, a page that empties gives its rows back,
    /// and when nothing is free the coldest rows of the cache are taken back
    /// for the class that needs them if everything they hold is older than
    /// what the class would otherwise evict. The layout then only matters
    /// with this off, when the pages are the layout's, fixed for the cache's
    /// life, as in the article. Default value: `true` (on every real and
    /// synthetic trace of `BENCHMARKS.md`, fewer misses + rejects than any
    /// fixed layout, the layout fitted to each trace included).
    pub redivide: bool,
    /// Store a surface with `u` and `v` swapped where its page would waste
    /// less that way (the article's rotated slivers): a 200×3 surface goes
    /// to a 200-tall page as 3×200 instead of wasting five rows of an 8-tall
    /// page. [`Placement::rotated`](crate::Placement::rotated) tells the
    /// reader. Default value: `true` (on the 52 traces of `BENCHMARKS.md`,
    /// fewer misses + rejects at every size, and the article's waste).
    pub rotate: bool,
    /// Texels that compaction may move in one frame (0: none). Two kinds of
    /// move, both instead of evicting, and never of a page used in the
    /// current frame:
    /// - with [`redivide`](Self::redivide), when the free rows of the cache
    ///   add up to a new page but no run of them is tall enough, whole pages
    ///   move to free rows elsewhere so that their rows join;
    /// - a page whose gaps are each too narrow for a new surface but add up
    ///   to enough has its surfaces shifted left.
    ///
    /// A move copies texels, far cheaper than blending them again. Default
    /// value: 65 536 (one slab of 256 × 256 a frame; see `BENCHMARKS.md` for
    /// the measured effect).
    pub move_budget: u64,
}

impl Default for CacheConfig {
    fn default() -> Self {
        CacheConfig {
            page_width: 256,
            row_padding: Self::DEFAULT_ROW_PADDING,
            max_width: 256,
            max_height: 256,
            budget_bytes: 2 << 20,
            height_step: 8,
            layout: Layout::default(),
            policy: Policy::default(),
            gap_choice: GapChoice::default(),
            search_depth: Some(0),
            search_pages: 8,
            redivide: true,
            rotate: true,
            move_budget: 65_536,
        }
    }
}

/// How the budget is divided into pages of each height class.
///
/// See [`plan_pages`] for the exact rule.
#[derive(Clone, Debug, PartialEq)]
pub enum Layout {
    /// The article's "curve similar to the perspective curve": the number of
    /// pages of height `h` is proportional to `h^-exponent`, so there are few
    /// full-height pages and many small ones. With `exponent = 1` every class
    /// gets the same number of rows; larger exponents favour small pages.
    Perspective {
        /// The power of the curve, finite and in `0.0..=4.0`.
        exponent: f32,
    },
    /// The same number of pages in every height class.
    Uniform,
    /// Exactly these pages: `(height, count)` pairs, heights in
    /// 1..=`max_height`, each height once. The classes are the listed heights;
    /// rows the list does not use stay unused.
    Explicit(Vec<(u16, u32)>),
}

impl Layout {
    /// The default perspective exponent, 1.5: on the synthetic fly-through it
    /// gives the fewest misses + rejects at 2 and 16 MiB of the exponents
    /// 0.5, 1, 1.5 and 2, and is second at 8 MiB (see `BENCHMARKS.md`).
    pub const DEFAULT_EXPONENT: f32 = 1.5;
}

impl Default for Layout {
    fn default() -> Self {
        Layout::Perspective {
            exponent: Self::DEFAULT_EXPONENT,
        }
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Layout::Perspective { exponent } => write!(f, "perspective:{exponent}"),
            Layout::Uniform => f.write_str("uniform"),
            Layout::Explicit(list) => {
                f.write_str("explicit:")?;
                for (i, (h, n)) in list.iter().enumerate() {
                    if i > 0 {
                        f.write_str(",")?;
                    }
                    write!(f, "{h}x{n}")?;
                }
                Ok(())
            }
        }
    }
}

/// What "the oldest combined MRU" of a run of neighbouring surfaces means when
/// the cache must evict to make room.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Policy {
    /// A run is as young as its most recently used member: the run whose
    /// newest member is oldest is evicted. Evicting it throws out nothing
    /// newer than necessary. The default: fewer misses on the synthetic and
    /// real traces (see `BENCHMARKS.md`).
    #[default]
    Newest,
    /// A run's age is the sum of its members' ages (access count minus MRU),
    /// compared among the shortest runs that are wide enough; the run with
    /// the largest sum is evicted.
    SumOfAges,
    /// A run's age is the mean age of its texels (each member's age weighted
    /// by its area); the oldest is evicted.
    AreaWeighted,
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Policy::Newest => "newest",
            Policy::SumOfAges => "sum-of-ages",
            Policy::AreaWeighted => "area-weighted",
        })
    }
}

/// Which gap takes a new surface when more than one is wide enough.
///
/// Measured on the synthetic fly-through (`BENCHMARKS.md`): the two differ
/// by under 0.5 % in misses; `First` had slightly fewer at 2 and 8 MiB, so it
/// is the default. `First` packs surfaces towards the low pages, leaving the
/// later pages' gaps whole for wide surfaces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum GapChoice {
    /// The narrowest gap that is wide enough, in the page whose widest gap is
    /// narrowest: keeps wide gaps for wide surfaces.
    Smallest,
    /// The leftmost wide-enough gap of the first page (in page order) that
    /// has one. The default.
    #[default]
    First,
}

impl fmt::Display for GapChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GapChoice::Smallest => "smallest",
            GapChoice::First => "first",
        })
    }
}

/// A [`Layout`], [`Policy`] or [`GapChoice`] that does not parse: what was
/// given and what is accepted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// The text given.
    pub given: String,
    /// What is wrong, and what would parse.
    pub why: String,
}

impl ParseError {
    fn new(given: &str, why: impl Into<String>) -> ParseError {
        ParseError {
            given: given.to_string(),
            why: why.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.given, self.why)
    }
}

impl std::error::Error for ParseError {}

/// The text of [`Layout`]'s `Display`: `perspective[:EXPONENT]` (exponent
/// in `0..=4`, default [`Layout::DEFAULT_EXPONENT`]), `uniform`, or
/// `explicit:HEIGHTxCOUNT,…`. Every valid layout parses back from its
/// `Display` to itself.
///
/// ```
/// use surfcache::Layout;
/// let l: Layout = "explicit:32x40,256x4".parse().unwrap();
/// assert_eq!(l, Layout::Explicit(vec![(32, 40), (256, 4)]));
/// assert_eq!(l.to_string().parse::<Layout>(), Ok(l));
/// assert_eq!("perspective".parse::<Layout>(), Ok(Layout::default()));
/// ```
impl FromStr for Layout {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |why: String| ParseError::new(s, why);
        let (name, rest) = match s.split_once(':') {
            Some((name, rest)) => (name, Some(rest)),
            None => (s, None),
        };
        match (name, rest) {
            ("perspective", None) => Ok(Layout::default()),
            ("perspective", Some(e)) => {
                let exponent: f32 = e
                    .parse()
                    .map_err(|_| err(format!("exponent `{e}` is not a number")))?;
                if !(exponent.is_finite() && (0.0..=4.0).contains(&exponent)) {
                    return Err(err(format!("exponent {exponent} is outside 0..=4")));
                }
                Ok(Layout::Perspective { exponent })
            }
            ("uniform", None) => Ok(Layout::Uniform),
            ("explicit", Some(list)) => list
                .split(',')
                .map(|item| {
                    let (h, n) = item
                        .split_once('x')
                        .ok_or_else(|| err(format!("`{item}` is not HEIGHTxCOUNT")))?;
                    let h: u16 = h
                        .parse()
                        .map_err(|_| err(format!("height `{h}` is not a number")))?;
                    let n: u32 = n
                        .parse()
                        .map_err(|_| err(format!("count `{n}` is not a number")))?;
                    Ok((h, n))
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Layout::Explicit),
            _ => Err(err(
                "not a layout: perspective[:EXPONENT], uniform or explicit:HxN,…".into(),
            )),
        }
    }
}

/// The text of [`Policy`]'s `Display`: `newest`, `sum-of-ages` or
/// `area-weighted`.
impl FromStr for Policy {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [Policy::Newest, Policy::SumOfAges, Policy::AreaWeighted]
            .into_iter()
            .find(|p| p.to_string() == s)
            .ok_or_else(|| ParseError::new(s, "not a policy: newest, sum-of-ages or area-weighted"))
    }
}

/// The text of [`GapChoice`]'s `Display`: `smallest` or `first`.
impl FromStr for GapChoice {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [GapChoice::Smallest, GapChoice::First]
            .into_iter()
            .find(|g| g.to_string() == s)
            .ok_or_else(|| ParseError::new(s, "not a gap choice: smallest or first"))
    }
}

/// Why a [`CacheConfig`] cannot be built.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `budget_bytes` is zero.
    ZeroBudget,
    /// `page_width` is zero, not a power of two, or above 32768.
    PageWidth(u16),
    /// `row_padding` is wider than a page.
    RowPadding {
        /// The configured padding.
        row_padding: u16,
        /// The page width.
        page_width: u16,
    },
    /// `max_width` is zero or wider than a page.
    MaxWidth {
        /// The configured largest width.
        max_width: u16,
        /// The page width.
        page_width: u16,
    },
    /// `max_height` is zero or above 32768.
    MaxHeight(u16),
    /// `height_step` is zero or above `max_height`.
    HeightStep {
        /// The configured step.
        step: u16,
        /// The configured largest height.
        max_height: u16,
    },
    /// The perspective exponent is not finite or outside `0.0..=4.0`.
    Exponent(f32),
    /// An explicit layout is empty, repeats a height, or names a height
    /// outside 1..=`max_height` or a count of zero.
    ExplicitLayout(String),
    /// The budget cannot hold the layout: one page of the tallest class, or an
    /// explicit list of pages.
    BudgetTooSmall {
        /// Rows of `page_width` texels the layout needs at least.
        needed_rows: u64,
        /// Rows the budget gives.
        budget_rows: u64,
    },
    /// `search_depth` is `Some(0)` and `search_pages` is 0: the eviction
    /// search would have no candidate and nothing could ever be evicted.
    EmptySearch,
    /// The budget gives more rows than a 32-bit row index can address.
    BudgetTooLarge {
        /// Rows the budget gives.
        budget_rows: u64,
    },
    /// The memory for the arena could not be had: the allocator refused
    /// `bytes` (the budget, rounded down to whole page rows, and the rows'
    /// padding).
    OutOfMemory {
        /// Bytes asked for.
        bytes: usize,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::ZeroBudget => f.write_str("the cache budget is zero bytes"),
            ConfigError::PageWidth(w) => write!(
                f,
                "page width {w} is not a power of two between 1 and 32768"
            ),
            ConfigError::RowPadding {
                row_padding,
                page_width,
            } => write!(
                f,
                "row padding {row_padding} must be between 0 and the page width {page_width}"
            ),
            ConfigError::MaxWidth {
                max_width,
                page_width,
            } => write!(
                f,
                "largest surface width {max_width} must be between 1 and the page width {page_width}"
            ),
            ConfigError::MaxHeight(h) => {
                write!(f, "largest surface height {h} must be between 1 and 32768")
            }
            ConfigError::HeightStep { step, max_height } => write!(
                f,
                "height step {step} must be between 1 and the largest surface height {max_height}"
            ),
            ConfigError::Exponent(e) => write!(
                f,
                "perspective exponent {e} must be a finite number between 0 and 4"
            ),
            ConfigError::ExplicitLayout(why) => write!(f, "explicit layout: {why}"),
            ConfigError::BudgetTooSmall {
                needed_rows,
                budget_rows,
            } => write!(
                f,
                "the budget gives {budget_rows} page rows but the layout needs at least {needed_rows}"
            ),
            ConfigError::EmptySearch => f.write_str(
                "the eviction search looks at no page: search_depth 0 needs search_pages of at least 1",
            ),
            ConfigError::BudgetTooLarge { budget_rows } => write!(
                f,
                "the budget gives {budget_rows} page rows, more than a 32-bit row index addresses"
            ),
            ConfigError::OutOfMemory { bytes } => write!(
                f,
                "out of memory: the arena of {bytes} bytes ({:.1} MiB) could not be allocated",
                crate::units::mib(*bytes)
            ),
        }
    }
}

impl std::error::Error for ConfigError {}

impl CacheConfig {
    /// The default [`row_padding`](Self::row_padding): 8 texels, so that
    /// rows of 2-byte texels are 528 bytes apart and the 256 rows of a
    /// column fall in all 64 sets of a 48 KiB, 12-way L1 data cache instead
    /// of 8 of them; a sliver's blend (a column) then stores at about a
    /// cycle a texel instead of five (`BENCHMARKS.md`, "The sliver and the
    /// page's rows").
    pub const DEFAULT_ROW_PADDING: u16 = 8;

    /// Texels between vertically neighbouring texels of the arena:
    /// `page_width + row_padding`.
    pub fn stride(&self) -> usize {
        usize::from(self.page_width) + usize::from(self.row_padding)
    }

    /// A default configuration with the given budget in bytes.
    pub fn with_budget(budget_bytes: usize) -> Self {
        CacheConfig {
            budget_bytes,
            ..CacheConfig::default()
        }
    }

    /// Checks every field and plans the pages for texels of `texel_bytes`
    /// bytes each.
    pub fn validate(&self, texel_bytes: usize) -> Result<PagePlan, ConfigError> {
        if self.budget_bytes == 0 {
            return Err(ConfigError::ZeroBudget);
        }
        if self.page_width == 0 || !self.page_width.is_power_of_two() || self.page_width > 32768 {
            return Err(ConfigError::PageWidth(self.page_width));
        }
        if self.row_padding > self.page_width {
            return Err(ConfigError::RowPadding {
                row_padding: self.row_padding,
                page_width: self.page_width,
            });
        }
        if self.max_width == 0 || self.max_width > self.page_width {
            return Err(ConfigError::MaxWidth {
                max_width: self.max_width,
                page_width: self.page_width,
            });
        }
        if self.max_height == 0 || self.max_height > 32768 {
            return Err(ConfigError::MaxHeight(self.max_height));
        }
        if self.height_step == 0 || self.height_step > self.max_height {
            return Err(ConfigError::HeightStep {
                step: self.height_step,
                max_height: self.max_height,
            });
        }
        if let Layout::Perspective { exponent } = self.layout
            && !(exponent.is_finite() && (0.0..=4.0).contains(&exponent))
        {
            return Err(ConfigError::Exponent(exponent));
        }
        if self.search_depth == Some(0) && self.search_pages == 0 {
            return Err(ConfigError::EmptySearch);
        }
        let texels = (self.budget_bytes / texel_bytes.max(1)) as u64;
        let budget_rows = texels / u64::from(self.page_width);
        if budget_rows > u64::from(u32::MAX) {
            return Err(ConfigError::BudgetTooLarge { budget_rows });
        }
        plan_pages(self, budget_rows as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_policies_and_gap_choices_round_trip_through_display() {
        for l in [
            Layout::default(),
            Layout::Perspective { exponent: 0.0 },
            Layout::Perspective { exponent: 2.75 },
            Layout::Uniform,
            Layout::Explicit(vec![(8, 100), (256, 3)]),
        ] {
            assert_eq!(l.to_string().parse::<Layout>(), Ok(l.clone()), "{l}");
        }
        for p in [Policy::Newest, Policy::SumOfAges, Policy::AreaWeighted] {
            assert_eq!(p.to_string().parse::<Policy>(), Ok(p));
        }
        for g in [GapChoice::Smallest, GapChoice::First] {
            assert_eq!(g.to_string().parse::<GapChoice>(), Ok(g));
        }
        for (bad, why) in [
            ("spiral", "not a layout"),
            ("perspective:5", "outside 0..=4"),
            ("perspective:x", "not a number"),
            ("uniform:2", "not a layout"),
            ("explicit:16", "not HEIGHTxCOUNT"),
            ("explicit:16xz", "count `z`"),
        ] {
            let e = bad.parse::<Layout>().unwrap_err();
            assert!(e.to_string().contains(why), "{bad}: {e}");
        }
        assert!("random".parse::<Policy>().is_err());
        assert!("last".parse::<GapChoice>().is_err());
    }

    #[test]
    fn row_padding_is_checked_and_adds_to_the_stride_only() {
        let config = CacheConfig::default();
        assert_eq!(config.stride(), 256 + 8);
        let plan = config.validate(2).unwrap();
        let unpadded = CacheConfig {
            row_padding: 0,
            ..CacheConfig::default()
        };
        assert_eq!(unpadded.stride(), 256);
        assert_eq!(
            unpadded.validate(2).unwrap(),
            plan,
            "the budget counts page texels only"
        );
        let wide = CacheConfig {
            row_padding: 257,
            ..CacheConfig::default()
        };
        let e = wide.validate(2).unwrap_err();
        assert_eq!(
            e,
            ConfigError::RowPadding {
                row_padding: 257,
                page_width: 256
            }
        );
        assert!(e.to_string().contains("row padding 257"), "{e}");
    }
}
