//! Flag values shared by several subcommands, parsed by clap so that a bad
//! value is an error naming the flag (exit code 2).

use surfcache::{CacheConfig, GapChoice, Layout, Policy};
use surfcache_world::DensityMode;

/// `--density native|ideal:D`: keep the map's texel density, or re-map every
/// face to square texels at D texels per world unit (0 < D <= 16, the
/// largest density the preparation accepts).
pub fn parse_density(s: &str) -> Result<DensityMode, String> {
    match s.split_once(':') {
        None if s == "native" => Ok(DensityMode::Native),
        Some(("ideal", d)) => match d.parse::<f32>() {
            Ok(v) if v.is_finite() && v > 0.0 && v <= 16.0 => Ok(DensityMode::Ideal(v)),
            _ => Err(format!(
                "`{d}` is not a density in texels per world unit, 0 < D <= 16"
            )),
        },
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
    /// Cache size in MiB (2^20 bytes) of 16-bit texels.
    #[arg(long, default_value = "2", allow_hyphen_values = true, value_parser = parse_mb)]
    pub cache_mb: f64,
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
    /// LRU surfaces whose pages the eviction search looks at, or `all` (every page).
    #[arg(long, default_value = "0", value_parser = parse_depth)]
    pub search_depth: Depth,
    /// Least recently touched pages the eviction search looks at too.
    #[arg(long, default_value = "2", value_parser = clap::value_parser!(u16).range(0..=1024))]
    pub search_pages: u16,
    /// Pages re-divided by demand (`true` or `false`): a surface that finds
    /// no room in its class takes an empty slab, divided anew for its class.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub redivide: bool,
}

/// `--search-depth`: a number or `all`.
#[derive(Clone, Copy, Debug)]
pub struct Depth(pub Option<usize>);

impl CacheArgs {
    /// The cache configuration these flags describe.
    pub fn config(&self) -> CacheConfig {
        CacheConfig {
            budget_bytes: (self.cache_mb * f64::from(1u32 << 20)) as usize,
            height_step: self.height_step,
            layout: self.layout.clone(),
            policy: self.policy,
            gap_choice: self.gap,
            search_depth: self.search_depth.0,
            search_pages: usize::from(self.search_pages),
            redivide: self.redivide,
            ..CacheConfig::default()
        }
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
