//! The measurement behind `surfcache sweep`: every allocator asked for, at
//! every cache size, on one trace, keeping the fastest of a few replays
//! (the counts are the same every time; only the wall time varies).

use surfcache::CacheConfig;
use surfcache_replay::{Request, Summary, replay};

use crate::{AllocatorKind, BuildError};

/// One allocator at one size.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    /// The allocator.
    pub kind: AllocatorKind,
    /// Its budget.
    pub budget_bytes: usize,
    /// The replay with the smallest `ns_per_request` of the repeats.
    pub summary: Summary,
}

/// Why a sweep stopped: the allocator and budget that could not be built.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepError {
    /// The allocator.
    pub kind: AllocatorKind,
    /// The budget it was asked for.
    pub budget_bytes: usize,
    /// What went wrong.
    pub error: BuildError,
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} at {} bytes: {}",
            self.kind, self.budget_bytes, self.error
        )
    }
}

impl std::error::Error for SweepError {}

/// Builds every allocator at every configuration on no trace: the check to
/// make before a long sweep, so that a size a peer cannot have fails at once.
pub fn check(kinds: &[AllocatorKind], configs: &[CacheConfig]) -> Result<(), SweepError> {
    for config in configs {
        for &kind in kinds {
            kind.build(config.clone(), &[])
                .map_err(|error| SweepError {
                    kind,
                    budget_bytes: config.budget_bytes,
                    error,
                })?;
        }
    }
    Ok(())
}

/// Replays `trace` through every allocator of `kinds` at every one of
/// `configs` (sizes outer, allocators inner), each `repeat` times (at least
/// once), keeping the fastest; `step` is called before each point (for
/// progress).
pub fn sweep(
    trace: &[Request],
    kinds: &[AllocatorKind],
    configs: &[CacheConfig],
    repeat: u32,
    mut step: impl FnMut(AllocatorKind, &CacheConfig),
) -> Result<Vec<SweepPoint>, SweepError> {
    let mut points = Vec::with_capacity(kinds.len() * configs.len());
    for config in configs {
        for &kind in kinds {
            step(kind, config);
            let mut best: Option<Summary> = None;
            for _ in 0..repeat.max(1) {
                let mut alloc = kind
                    .build(config.clone(), trace)
                    .map_err(|error| SweepError {
                        kind,
                        budget_bytes: config.budget_bytes,
                        error,
                    })?;
                let s = replay(alloc.as_mut(), trace, false).summary;
                best = Some(match best {
                    Some(b) if b.ns_per_request <= s.ns_per_request => b,
                    _ => s,
                });
            }
            points.push(SweepPoint {
                kind,
                budget_bytes: config.budget_bytes,
                summary: best.expect("at least one replay"),
            });
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfcache_replay::{SynthParams, synth};

    #[test]
    fn every_point_is_measured_in_order_and_the_counts_are_the_replays() {
        let trace = synth(&SynthParams {
            seed: 5,
            frames: 30,
            surfaces: 200,
        });
        let configs: Vec<_> = [256 << 10, 1 << 20].map(CacheConfig::with_budget).to_vec();
        let kinds = [AllocatorKind::Kage, AllocatorKind::FluidBelady];
        let mut steps = 0;
        let points = sweep(&trace, &kinds, &configs, 2, |_, _| steps += 1).unwrap();
        assert_eq!(steps, 4);
        let order: Vec<_> = points.iter().map(|p| (p.budget_bytes, p.kind)).collect();
        assert_eq!(
            order,
            [
                (256 << 10, AllocatorKind::Kage),
                (256 << 10, AllocatorKind::FluidBelady),
                (1 << 20, AllocatorKind::Kage),
                (1 << 20, AllocatorKind::FluidBelady),
            ]
        );
        for p in &points {
            let mut once = p
                .kind
                .build(CacheConfig::with_budget(p.budget_bytes), &trace)
                .unwrap();
            let s = replay(once.as_mut(), &trace, false).summary;
            assert_eq!(
                (s.misses, s.rejects, s.hits),
                (p.summary.misses, p.summary.rejects, p.summary.hits)
            );
        }
        let e = check(&[AllocatorKind::Etagere], &[CacheConfig::with_budget(1)]).unwrap_err();
        assert_eq!(e.kind, AllocatorKind::Etagere);
    }
}
