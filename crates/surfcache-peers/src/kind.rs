//! The one list of allocators: ours, the references and the peers, by the
//! names the command line, the tables and the plots use.

use std::fmt;
use std::str::FromStr;

use surfcache::{CacheConfig, ConfigError};
use surfcache_replay::{Fluid, FluidOrder, Geometry, Kage, ReplayAllocator, Request};

use crate::{AtlasSize, Etagere, EtagereBucketed, Guillotiere, Rows, SizeError};

/// Every allocator a trace can be replayed through.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AllocatorKind {
    /// Our cache (`surfcache_replay::Kage`).
    Kage,
    /// Our cache with power-of-two slots.
    Pow2,
    /// The fluid LRU reference: bytes, no geometry.
    FluidLru,
    /// The fluid Belady reference: the offline limit of the same budget.
    FluidBelady,
    /// [`Etagere`].
    Etagere,
    /// [`EtagereBucketed`].
    EtagereBucketed,
    /// [`Guillotiere`].
    Guillotiere,
    /// [`Rows`].
    Rows,
}

impl AllocatorKind {
    /// All of them, in the order tables list them: ours, the references,
    /// the peers.
    pub const ALL: [AllocatorKind; 8] = [
        AllocatorKind::Kage,
        AllocatorKind::Pow2,
        AllocatorKind::FluidLru,
        AllocatorKind::FluidBelady,
        AllocatorKind::Etagere,
        AllocatorKind::EtagereBucketed,
        AllocatorKind::Guillotiere,
        AllocatorKind::Rows,
    ];

    /// The name (`kage`, `fluid-belady`, `etagere-bucketed`, …).
    pub const fn name(self) -> &'static str {
        match self {
            AllocatorKind::Kage => "kage",
            AllocatorKind::Pow2 => "pow2",
            AllocatorKind::FluidLru => "fluid-lru",
            AllocatorKind::FluidBelady => "fluid-belady",
            AllocatorKind::Etagere => "etagere",
            AllocatorKind::EtagereBucketed => "etagere-bucketed",
            AllocatorKind::Guillotiere => "guillotiere",
            AllocatorKind::Rows => "rows",
        }
    }

    /// A peer of this crate: one 2-D atlas of the budget's texels.
    pub const fn is_peer(self) -> bool {
        matches!(
            self,
            AllocatorKind::Etagere
                | AllocatorKind::EtagereBucketed
                | AllocatorKind::Guillotiere
                | AllocatorKind::Rows
        )
    }

    /// Our cache (with pages that the debugger draws).
    pub const fn is_kage(self) -> bool {
        matches!(self, AllocatorKind::Kage | AllocatorKind::Pow2)
    }

    /// How `surfcache_replay::check_log` reads its pages.
    pub const fn geometry(self) -> Geometry {
        if self.is_peer() {
            Geometry::Atlas
        } else {
            Geometry::Pages
        }
    }

    /// Our cache of `config`, for [`Kage`] and [`Pow2`](AllocatorKind::Pow2);
    /// `None` for the others.
    pub fn kage(self, config: CacheConfig) -> Option<Result<Kage, ConfigError>> {
        match self {
            AllocatorKind::Kage => Some(Kage::new(config)),
            AllocatorKind::Pow2 => Some(Kage::pow2(config)),
            _ => None,
        }
    }

    /// The allocator with the budget (and, for ours, the shape) of
    /// `config`; Belady reads the `trace` it will replay to know every next
    /// use.
    pub fn build(
        self,
        config: CacheConfig,
        trace: &[Request],
    ) -> Result<Box<dyn ReplayAllocator>, BuildError> {
        let budget = config.budget_bytes;
        let atlas = || AtlasSize::for_budget(budget).map_err(BuildError::Size);
        Ok(match self {
            AllocatorKind::Kage | AllocatorKind::Pow2 => Box::new(
                self.kage(config)
                    .expect("kage or pow2")
                    .map_err(BuildError::Config)?,
            ),
            AllocatorKind::FluidLru => Box::new(Fluid::new(FluidOrder::Lru, budget, trace)),
            AllocatorKind::FluidBelady => Box::new(Fluid::new(FluidOrder::Belady, budget, trace)),
            AllocatorKind::Etagere => Box::new(Etagere::new(atlas()?)),
            AllocatorKind::EtagereBucketed => Box::new(EtagereBucketed::new(atlas()?)),
            AllocatorKind::Guillotiere => Box::new(Guillotiere::new(atlas()?)),
            AllocatorKind::Rows => Box::new(Rows::new(atlas()?)),
        })
    }
}

impl fmt::Display for AllocatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AllocatorKind {
    type Err = UnknownAllocator;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        AllocatorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownAllocator(s.to_string()))
    }
}

/// A name that is not one of [`AllocatorKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownAllocator(pub String);

impl fmt::Display for UnknownAllocator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` is not an allocator: one of ", self.0)?;
        for (i, k) in AllocatorKind::ALL.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(k.name())?;
        }
        Ok(())
    }
}

impl std::error::Error for UnknownAllocator {}

/// Why [`AllocatorKind::build`] failed.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// Our cache refused the configuration (or its memory).
    Config(ConfigError),
    /// A peer's atlas cannot have the budget's size.
    Size(SizeError),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Config(e) => e.fmt(f),
            BuildError::Size(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for BuildError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_list_the_known() {
        for k in AllocatorKind::ALL {
            assert_eq!(k.to_string().parse::<AllocatorKind>(), Ok(k));
        }
        let e = "lru".parse::<AllocatorKind>().unwrap_err().to_string();
        assert!(
            e.contains("`lru`") && e.contains("fluid-belady, etagere"),
            "{e}"
        );
        let peers = AllocatorKind::ALL.iter().filter(|k| k.is_peer()).count();
        assert_eq!(peers, 4);
    }
}
