//! Flag values shared by several subcommands, parsed by clap so that a bad
//! value is an error naming the flag (exit code 2).

use surfcache::{CacheConfig, GapChoice, Layout, Policy};

/// The cache shape flags.
#[derive(clap::Args, Debug, Clone)]
pub struct CacheArgs {
    /// Cache size in MiB (2^20 bytes) of 16-bit texels, or `auto` (run and
    /// trace: sized from the frame and the scene's density, the default
    /// there); replay's default is 2.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_cache_mb)]
    pub cache_mb: Option<CacheMb>,
    /// Page layout: `perspective[:EXPONENT]`, `uniform`, or
    /// `explicit:HEIGHTxCOUNT,…` (e.g. `explicit:32x40,256x4`).
    #[arg(long, default_value = "perspective", value_parser = parse_layout)]
    pub layout: Layout,
    /// What "oldest combined MRU" of a run means: newest, sum-of-ages, area-weighted.
    #[arg(long, default_value = "newest", value_parser = parse_policy)]
    pub policy: Policy,
    /// Which gap a surface takes: smallest or first.
    #[arg(long, default_value = "first", value_parser = parse_gap)]
    pub gap: GapChoice,
    /// Height difference between page classes, 1..=256.
    #[arg(long, default_value = "8", value_parser = clap::value_parser!(u16).range(1..=256))]
    pub height_step: u16,
    /// Candidates the eviction search looks at beyond `--search-pages`, or `all` (every page and slab).
    #[arg(long, default_value = "0", value_parser = parse_depth)]
    pub search_depth: Depth,
    /// Candidates of the eviction search: the class's pages touched least recently, and the slabs of the cache's pages touched least recently.
    #[arg(long, default_value = "8", value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub search_pages: u16,
    /// Pages re-divided by demand (`true` or `false`): slab rows become pages of a class when it first needs room, empty pages give their rows back, and the coldest rows are taken back when they are older than what the class would evict; `false`: the layout's pages, fixed.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub redivide: bool,
    /// Store a surface rotated (u and v swapped) where its page wastes less that way (`true` or `false`).
    #[arg(long, default_value_t = CacheConfig::default().rotate, action = clap::ArgAction::Set)]
    pub rotate: bool,
    /// Texels that in-page compaction may move per frame (0: no compaction).
    #[arg(long, default_value_t = CacheConfig::default().move_budget)]
    pub move_budget: u64,
}

/// `--search-depth`: a number or `all`.
#[derive(Clone, Copy, Debug)]
pub struct Depth(pub Option<usize>);

/// `--cache-mb`: MiB, or `auto`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CacheMb {
    /// Sized from the frame ([`surfcache_render::sizing`]).
    Auto,
    /// This many MiB.
    MiB(f64),
}

/// The cache size of commands that have no frame to size one from.
pub const DEFAULT_MB: f64 = 2.0;

impl CacheArgs {
    /// The size in MiB for a command without frames: `--cache-mb MB`, 2
    /// without the flag, an error for `auto`.
    pub fn fixed_mb(&self) -> anyhow::Result<f64> {
        match self.cache_mb {
            None => Ok(DEFAULT_MB),
            Some(CacheMb::MiB(mb)) => Ok(mb),
            Some(CacheMb::Auto) => anyhow::bail!(
                "--cache-mb auto sizes a cache from a frame, which only `run` and `trace` \
                 have: give a size in MiB"
            ),
        }
    }

    /// The cache configuration for a command without frames
    /// ([`CacheArgs::fixed_mb`]).
    pub fn config(&self) -> anyhow::Result<CacheConfig> {
        Ok(self.config_bytes(mb_to_bytes(self.fixed_mb()?)))
    }

    /// The cache configuration these flags describe, of `budget_bytes`.
    pub fn config_bytes(&self, budget_bytes: usize) -> CacheConfig {
        CacheConfig {
            budget_bytes,
            height_step: self.height_step,
            layout: self.layout.clone(),
            policy: self.policy,
            gap_choice: self.gap,
            search_depth: self.search_depth.0,
            search_pages: usize::from(self.search_pages),
            redivide: self.redivide,
            rotate: self.rotate,
            move_budget: self.move_budget,
            ..CacheConfig::default()
        }
    }
}

/// Bytes of `mb` MiB.
pub fn mb_to_bytes(mb: f64) -> usize {
    (mb * f64::from(1u32 << 20)) as usize
}

/// `--cache-mb`: `auto` or [`parse_mb`].
pub fn parse_cache_mb(s: &str) -> Result<CacheMb, String> {
    if s == "auto" {
        Ok(CacheMb::Auto)
    } else {
        parse_mb(s).map(CacheMb::MiB)
    }
}

/// A cache size in MiB: positive, at most 4096.
pub fn parse_mb(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of MiB"))?;
    if !(v.is_finite() && v > 0.0 && v <= 4096.0) {
        return Err(format!("{s} MiB is outside the range (0, 4096]"));
    }
    Ok(v)
}

fn parse_layout(s: &str) -> Result<Layout, String> {
    let (name, rest) = s.split_once(':').unwrap_or((s, ""));
    match name {
        "perspective" if rest.is_empty() => Ok(Layout::default()),
        "perspective" => {
            let exponent: f32 = rest
                .parse()
                .map_err(|_| format!("exponent `{rest}` is not a number"))?;
            if !(exponent.is_finite() && (0.0..=4.0).contains(&exponent)) {
                return Err(format!("exponent {exponent} is outside 0..=4"));
            }
            Ok(Layout::Perspective { exponent })
        }
        "uniform" if rest.is_empty() => Ok(Layout::Uniform),
        "explicit" => {
            let mut list = Vec::new();
            for item in rest.split(',') {
                let (h, n) = item
                    .split_once('x')
                    .ok_or_else(|| format!("`{item}` is not HEIGHTxCOUNT"))?;
                let h: u16 = h
                    .parse()
                    .map_err(|_| format!("height `{h}` is not a number"))?;
                let n: u32 = n
                    .parse()
                    .map_err(|_| format!("count `{n}` is not a number"))?;
                list.push((h, n));
            }
            Ok(Layout::Explicit(list))
        }
        _ => Err(format!(
            "`{s}` is not a layout: use perspective[:EXPONENT], uniform or explicit:HxN,…"
        )),
    }
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    match s {
        "newest" => Ok(Policy::Newest),
        "sum-of-ages" => Ok(Policy::SumOfAges),
        "area-weighted" => Ok(Policy::AreaWeighted),
        _ => Err(format!(
            "`{s}` is not a policy: newest, sum-of-ages or area-weighted"
        )),
    }
}

fn parse_gap(s: &str) -> Result<GapChoice, String> {
    match s {
        "smallest" => Ok(GapChoice::Smallest),
        "first" => Ok(GapChoice::First),
        _ => Err(format!("`{s}` is not a gap choice: smallest or first")),
    }
}

fn parse_depth(s: &str) -> Result<Depth, String> {
    if s == "all" {
        return Ok(Depth(None));
    }
    match s.parse::<usize>() {
        Ok(n) => Ok(Depth(Some(n))),
        _ => Err(format!("`{s}` is not a number or `all`")),
    }
}
