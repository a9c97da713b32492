//! Flag values shared by several subcommands, parsed by clap so that a bad
//! value is an error naming the flag (exit code 2), and the checks of flag
//! combinations that clap cannot make, run before any work and reported the
//! same way ([`UsageError`]).

use std::fmt;

use surfcache::{CacheConfig, ConfigError, GapChoice, Layout, Policy};
use surfcache_world::DensityMode;

/// Flags that cannot work together or a value only a later check refuses:
/// reported as `error: FLAGS: MESSAGE` with exit code 2, like clap's own.
#[derive(Debug)]
pub struct UsageError {
    /// The flags at fault, with the values given (`--search-depth 0 --search-pages 0`).
    pub flags: String,
    /// What is wrong and what would do.
    pub message: String,
}

impl UsageError {
    /// A usage error about `flags`.
    pub fn new(flags: impl Into<String>, message: impl Into<String>) -> UsageError {
        UsageError {
            flags: flags.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.flags, self.message)
    }
}

impl std::error::Error for UsageError {}

/// `--density native|ideal:D`: keep the map's texel density, or re-map every
/// face to square texels at D texels per world unit (0 < D <= 16, the
/// largest density the preparation accepts).
pub fn parse_density(s: &str) -> Result<DensityMode, String> {
    match s.split_once(':') {
        None if s == "native" => Ok(DensityMode::Native),
        Some(("ideal", d)) => {
            let max = surfcache_world::LoadOptions::default().max_density;
            match d.parse::<f32>() {
                Ok(v) if v.is_finite() && v > 0.0 && v <= max => Ok(DensityMode::Ideal(v)),
                _ => Err(format!(
                    "`{d}` is not a density in texels per world unit, 0 < D <= {max}"
                )),
            }
        }
        _ => Err(format!(
            "`{s}` is not a density: `native` or `ideal:D` (D texels per world unit)"
        )),
    }
}

/// The flag value of a density, as [`parse_density`] reads it.
pub fn density_flag(d: DensityMode) -> String {
    match d {
        DensityMode::Native => "native".into(),
        DensityMode::Ideal(v) => format!("ideal:{v}"),
    }
}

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
    #[arg(long, default_value_t = CacheConfig::default().layout, value_parser = parse_layout)]
    pub layout: Layout,
    /// What "oldest combined MRU" of a run means: newest, sum-of-ages, area-weighted.
    #[arg(long, default_value_t = CacheConfig::default().policy, value_parser = parse_policy)]
    pub policy: Policy,
    /// Which gap a surface takes: smallest or first.
    #[arg(long, default_value_t = CacheConfig::default().gap_choice, value_parser = parse_gap)]
    pub gap: GapChoice,
    /// Height difference between page classes, 1..=256.
    #[arg(long, default_value_t = CacheConfig::default().height_step, value_parser = clap::value_parser!(u16).range(1..=256))]
    pub height_step: u16,
    /// Candidates the eviction search looks at beyond `--search-pages`, or `all` (every page and slab).
    #[arg(long, default_value_t = Depth(CacheConfig::default().search_depth), value_parser = parse_depth)]
    pub search_depth: Depth,
    /// Candidates of the eviction search: the class's pages touched least recently, and the slabs of the cache's pages touched least recently.
    #[arg(long, default_value_t = default_search_pages(), value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub search_pages: u16,
    /// Pages re-divided by demand (`true` or `false`): slab rows become pages of a class when it first needs room, empty pages give their rows back, and the coldest rows are taken back when they are older than what the class would evict; `false`: the layout's pages, fixed.
    #[arg(long, default_value_t = CacheConfig::default().redivide, action = clap::ArgAction::Set)]
    pub redivide: bool,
    /// Store a surface rotated (u and v swapped) where its page wastes less that way (`true` or `false`).
    #[arg(long, default_value_t = CacheConfig::default().rotate, action = clap::ArgAction::Set)]
    pub rotate: bool,
    /// Texels that in-page compaction may move per frame (0: no compaction).
    #[arg(long, default_value_t = CacheConfig::default().move_budget)]
    pub move_budget: u64,
}

/// `--search-pages`' default: the core's, as a flag value.
fn default_search_pages() -> u16 {
    u16::try_from(CacheConfig::default().search_pages).expect("a default in 0..=1024")
}

/// `--search-depth`: a number or `all`.
#[derive(Clone, Copy, Debug)]
pub struct Depth(pub Option<usize>);

impl fmt::Display for Depth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => f.write_str("all"),
        }
    }
}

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
    /// without the flag, a usage error for `auto`.
    pub fn fixed_mb(&self) -> Result<f64, UsageError> {
        match self.cache_mb {
            None => Ok(DEFAULT_MB),
            Some(CacheMb::MiB(mb)) => Ok(mb),
            Some(CacheMb::Auto) => Err(UsageError::new(
                "--cache-mb auto",
                "auto sizes a cache from a frame, which only `run` and `trace` have: give a \
                 size in MiB",
            )),
        }
    }

    /// The cache configuration these flags describe, of `budget_bytes`
    /// (not checked).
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

    /// The configuration of `budget_bytes`, checked as the cache will check
    /// it (for 16-bit texels) without building anything: a combination of
    /// flags that cannot make a cache is a [`UsageError`] naming them.
    pub fn checked_bytes(&self, budget_bytes: usize) -> Result<CacheConfig, UsageError> {
        self.plan(budget_bytes)
            .map(|_| self.config_bytes(budget_bytes))
    }

    /// The checked configuration for a command without frames
    /// ([`CacheArgs::fixed_mb`]).
    pub fn checked_config(&self) -> Result<CacheConfig, UsageError> {
        self.checked_bytes(mb_to_bytes(self.fixed_mb()?))
    }

    /// Checks the flags once per command, before any work: at the size
    /// given, or `default_mb` without `--cache-mb` (`None`: sized later,
    /// from the frame, so checked at the largest size, where only the size
    /// can still be wrong). Says on stderr when an explicit layout leaves
    /// part of a known budget unused.
    pub fn check(&self, default_mb: Option<f64>) -> Result<(), UsageError> {
        let mb = match self.cache_mb {
            Some(CacheMb::MiB(mb)) => Some(mb),
            Some(CacheMb::Auto) => None,
            None => default_mb,
        };
        let Some(mb) = mb else {
            return match self.plan(mb_to_bytes(MAX_MB)) {
                Err(e) if !e.flags.contains("--cache-mb") => Err(e),
                _ => Ok(()),
            };
        };
        let plan = self.plan(mb_to_bytes(mb))?;
        let (used, rows) = (plan.rows_used(), u64::from(plan.budget_rows));
        if matches!(self.layout, Layout::Explicit(_)) && used * 100 < rows * 99 {
            note!(
                "note: --layout {} uses {used} of the {rows} page rows --cache-mb {mb} gives \
                 ({:.0} % unused)",
                self.layout,
                100.0 * (rows - used) as f64 / rows as f64
            );
        }
        Ok(())
    }

    fn plan(&self, budget_bytes: usize) -> Result<surfcache::PagePlan, UsageError> {
        self.config_bytes(budget_bytes)
            .validate(2)
            .map_err(|e| UsageError::new(self.flags_of(&e, budget_bytes), e.to_string()))
    }

    /// The flags, with their values, that an error of the cache's
    /// configuration of `budget_bytes` is about.
    pub fn flags_of(&self, e: &ConfigError, budget_bytes: usize) -> String {
        let given = surfcache::mib(budget_bytes);
        // Without the flag the size is replay's 2 MiB or run's `auto`.
        let mb = match self.cache_mb {
            Some(CacheMb::MiB(mb)) => format!("--cache-mb {mb}"),
            None if given == DEFAULT_MB => format!("--cache-mb {DEFAULT_MB}"),
            _ => format!("--cache-mb auto ({given:.2} MiB)"),
        };
        let layout = format!("--layout {}", self.layout);
        match e {
            ConfigError::HeightStep { .. } => format!("--height-step {}", self.height_step),
            ConfigError::Exponent(_) | ConfigError::ExplicitLayout(_) => layout,
            ConfigError::BudgetTooSmall { .. } => format!("{mb} {layout}"),
            ConfigError::EmptySearch => format!(
                "--search-depth {} --search-pages {}",
                self.search_depth, self.search_pages
            ),
            _ => mb,
        }
    }

    /// An error of building the cache of `budget_bytes` from these flags
    /// (the arena refused, most likely), naming the flag that would fix it.
    pub fn build_error(&self, e: ConfigError, budget_bytes: usize) -> anyhow::Error {
        let flags = self.flags_of(&e, budget_bytes);
        match e {
            ConfigError::OutOfMemory { .. } => {
                anyhow::anyhow!("{flags}: {e}; pass a smaller --cache-mb")
            }
            e => UsageError::new(flags, e.to_string()).into(),
        }
    }
}

/// Bytes of `mb` MiB.
pub fn mb_to_bytes(mb: f64) -> usize {
    (mb * surfcache::units::MIB as f64) as usize
}

/// `--cache-mb`: `auto` or [`parse_mb`].
pub fn parse_cache_mb(s: &str) -> Result<CacheMb, String> {
    if s == "auto" {
        Ok(CacheMb::Auto)
    } else {
        parse_mb(s).map(CacheMb::MiB)
    }
}

/// The largest `--cache-mb`: 1 GiB of texels, hundreds of times what a
/// fly-through of a real map at 640×480 asks for in a frame (about 2.7 MB,
/// see `BENCHMARKS.md`), and memory any machine that runs the renderer has.
pub const MAX_MB: f64 = 1024.0;

/// A cache size in MiB: positive, at most [`MAX_MB`].
pub fn parse_mb(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of MiB"))?;
    if !(v.is_finite() && v > 0.0 && v <= MAX_MB) {
        return Err(format!("{s} MiB is outside the range (0, {MAX_MB}]"));
    }
    Ok(v)
}

fn parse_layout(s: &str) -> Result<Layout, String> {
    s.parse().map_err(|e: surfcache::ParseError| e.why)
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    s.parse().map_err(|e: surfcache::ParseError| e.why)
}

fn parse_gap(s: &str) -> Result<GapChoice, String> {
    s.parse().map_err(|e: surfcache::ParseError| e.why)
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
