//! A flight's frames summed up: the numbers `surfcache run` prints and
//! writes to `stats.json`, from the [`FrameStats`] of each frame, so that
//! the CLI, the benches and the tests count a flight one way.
//!
//! Percentiles are nearest-rank on the sorted values (the value at
//! `round((n - 1) × q)`); means are over every frame; rates are of the
//! renderer's own time ([`FrameStats::total`]), nothing around it.

use std::time::Duration;

use serde::Serialize;

use crate::FrameStats;

/// `100 × part / whole`, 0 for an empty whole: every percentage of a
/// summary, a HUD or a sweep's table (the core's, re-exported).
pub use surfcache::percent;

/// A per-frame count, summarised.
#[derive(Serialize, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Percentiles {
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Largest.
    pub max: u64,
}

impl Percentiles {
    /// Of `values` (in any order); zeros for none.
    pub fn of(mut values: Vec<u64>) -> Percentiles {
        values.sort_unstable();
        let at = |q: f64| {
            if values.is_empty() {
                0
            } else {
                values[((values.len() - 1) as f64 * q).round() as usize]
            }
        };
        Percentiles {
            p50: at(0.5),
            p99: at(0.99),
            max: values.last().copied().unwrap_or(0),
        }
    }
}

/// Milliseconds per frame, summarised.
#[derive(Serialize, Debug, Clone, Copy, Default, PartialEq)]
pub struct PercentilesMs {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl PercentilesMs {
    /// Of `times` (nanosecond resolution).
    pub fn of(times: impl IntoIterator<Item = Duration>) -> PercentilesMs {
        let ns = Percentiles::of(times.into_iter().map(|d| d.as_nanos() as u64).collect());
        let ms = |n: u64| n as f64 / 1e6;
        PercentilesMs {
            p50: ms(ns.p50),
            p99: ms(ns.p99),
            max: ms(ns.max),
        }
    }
}

/// Mean milliseconds per frame of each stage.
#[derive(Serialize, Debug, Clone, Copy, Default, PartialEq)]
pub struct StageMs {
    /// Culling, id and depth pass.
    pub visibility: f64,
    /// Mip levels, requests, placement, blending.
    pub build: f64,
    /// Texturing.
    pub raster: f64,
    /// The whole frame.
    pub total: f64,
}

/// What a flight's frames did, summed over them (the fields of
/// `stats.json` that come from the frames).
#[derive(Serialize, Debug, Clone, Default, PartialEq)]
pub struct FlightSummary {
    /// Frames rendered.
    pub frames: u64,
    /// Frames per second of rendering alone.
    pub fps: f64,
    /// Frames per second after the first tenth of the frames (a warm cache).
    pub fps_warm: f64,
    /// Requests to the cache.
    pub requests: u64,
    /// Requests found.
    pub hits: u64,
    /// Requests built.
    pub misses: u64,
    /// Requests refused.
    pub rejects: u64,
    /// Of the misses, surfaces rebuilt because they changed (built before
    /// in another state: an animation's other frame, another scroll phase,
    /// with or without the dynamic light; [`FrameStats::changed`]).
    pub misses_changed: u64,
    /// The other misses: surfaces built for the first time in their state,
    /// or again after the cache let them go.
    pub misses_new: u64,
    /// Visible pieces drawn in a changing state (animated, scrolled, lit)
    /// per frame ([`FrameStats::moving`]).
    pub moving_per_frame: Percentiles,
    /// Visible pieces the dynamic light reached per frame ([`FrameStats::lit`]).
    pub lit_per_frame: Percentiles,
    /// rejects / requests, %.
    pub reject_pct: f64,
    /// hits / requests.
    pub hit_rate: f64,
    /// Pieces drawn at a level coarser than their exact one (after a
    /// reject, or deferred by the build budget), summed over frames.
    pub coarser: u64,
    /// Their pixels, summed over frames.
    pub pixels_coarser: u64,
    /// pixels_coarser / pixels covered, %.
    pub pixels_coarser_pct: f64,
    /// Pieces blended uncached.
    pub direct: u64,
    /// Surfaces evicted.
    pub evictions: u64,
    /// Surfaces the cache moved to join gaps.
    pub moves: u64,
    /// Pieces drawn from slots stored rotated, summed over frames.
    pub rotated: u64,
    /// Texels blended into the cache per frame.
    pub texels_built_per_frame: Percentiles,
    /// Pieces rasterized by the id and depth pass per frame
    /// ([`FrameStats::drawn`]): with [`Self::visible_per_frame`], what makes
    /// a frame heavier than the median one.
    pub drawn_per_frame: Percentiles,
    /// Pieces owning a pixel per frame ([`FrameStats::visible`]).
    pub visible_per_frame: Percentiles,
    /// Misses left for a later frame by the budget, summed over frames.
    pub deferred: u64,
    /// Of those, lit surfaces drawn lit from an earlier place of the light
    /// ([`crate::FrameStats::stale`]), summed over frames.
    pub stale: u64,
    /// Their texels at their exact levels, summed over frames.
    pub texels_deferred: u64,
    /// The same per frame.
    pub texels_deferred_per_frame: Percentiles,
    /// The most consecutive frames a visible piece was drawn coarser than
    /// its exact level.
    pub max_deferral_age: u32,
    /// Milliseconds per frame (rendering alone).
    pub frame_ms: PercentilesMs,
    /// Milliseconds of the process's CPU time per frame, every thread's
    /// ([`FrameStats::cpu`]): the frames' work, which other processes on
    /// the machine do not inflate as they do `frame_ms`.
    pub frame_cpu_ms: PercentilesMs,
    /// Milliseconds per frame of the build stage (requests, placement,
    /// blending): the part the build budget bounds.
    pub build_ms: PercentilesMs,
    /// Texels blended outside the cache, all frames.
    pub texels_direct: u64,
    /// Waste as % of the cache's texels, sampled at the end of every
    /// frame, averaged.
    pub mean_waste_pct: f64,
    /// Free texels as %, averaged the same way.
    pub mean_free_pct: f64,
    /// Mean pieces visible per frame.
    pub mean_visible: f64,
    /// Pixels covered by no polygon and no sky, all frames (0 inside a
    /// closed map).
    pub holes: u64,
    /// Frames with at least one hole pixel.
    pub frames_with_holes: u64,
    /// Pixels of the map's own gaps, filled from their neighbours
    /// ([`crate::FrameStats::gap_pixels`]), all frames.
    pub gap_pixels: u64,
    /// Frames with at least one gap pixel.
    pub frames_with_gaps: u64,
    /// Pixels of sky (drawn outside the cache), all frames.
    pub sky_pixels: u64,
    /// Mean stage times.
    pub ms_per_frame: StageMs,
    /// Share of frame time spent building surfaces, %.
    pub build_share_pct: f64,
}

/// Frames per second over `frames`, 0 for no time.
fn rate(frames: &[FrameStats]) -> f64 {
    let t: f64 = frames.iter().map(|s| s.total.as_secs_f64()).sum();
    if t > 0.0 {
        frames.len() as f64 / t
    } else {
        0.0
    }
}

impl FlightSummary {
    /// The summary of `frames`, in the order they were rendered.
    pub fn of(frames: &[FrameStats]) -> FlightSummary {
        let f = frames;
        let n = f.len().max(1) as f64;
        let sum = |g: fn(&FrameStats) -> u64| f.iter().map(g).sum::<u64>();
        let ms = |g: fn(&FrameStats) -> Duration| {
            f.iter().map(|s| g(s).as_secs_f64()).sum::<f64>() * 1000.0 / n
        };
        let requests = sum(|s| s.requests);
        let hits = sum(|s| s.hits);
        let rejects = sum(|s| s.rejects);
        let misses = sum(|s| s.misses);
        let changed = sum(|s| s.changed);
        let pixels_coarser = sum(|s| s.pixels_coarser);
        let build = ms(|s| s.build);
        let total = ms(|s| s.total);
        FlightSummary {
            frames: f.len() as u64,
            fps: rate(f),
            fps_warm: rate(&f[f.len() / 10..]),
            requests,
            hits,
            misses,
            rejects,
            misses_changed: changed,
            misses_new: misses - changed.min(misses),
            moving_per_frame: Percentiles::of(f.iter().map(|s| s.moving).collect()),
            lit_per_frame: Percentiles::of(f.iter().map(|s| s.lit).collect()),
            reject_pct: percent(rejects, requests),
            hit_rate: percent(hits, requests) / 100.0,
            coarser: sum(|s| s.coarser),
            pixels_coarser,
            pixels_coarser_pct: percent(pixels_coarser, sum(|s| s.pixels_covered)),
            direct: sum(|s| s.direct),
            evictions: sum(|s| s.evictions),
            moves: sum(|s| s.moves),
            rotated: sum(|s| s.rotated),
            texels_built_per_frame: Percentiles::of(f.iter().map(|s| s.texels_built).collect()),
            drawn_per_frame: Percentiles::of(f.iter().map(|s| s.drawn).collect()),
            visible_per_frame: Percentiles::of(f.iter().map(|s| s.visible).collect()),
            deferred: sum(|s| s.deferred),
            stale: sum(|s| s.stale),
            texels_deferred: sum(|s| s.texels_deferred),
            texels_deferred_per_frame: Percentiles::of(
                f.iter().map(|s| s.texels_deferred).collect(),
            ),
            max_deferral_age: f.iter().map(|s| s.deferral_age).max().unwrap_or(0),
            frame_ms: PercentilesMs::of(f.iter().map(|s| s.total)),
            frame_cpu_ms: PercentilesMs::of(f.iter().map(|s| s.cpu)),
            build_ms: PercentilesMs::of(f.iter().map(|s| s.build)),
            texels_direct: sum(|s| s.texels_direct),
            mean_waste_pct: f.iter().map(|s| s.waste_pct).sum::<f64>() / n,
            mean_free_pct: f.iter().map(|s| s.free_pct).sum::<f64>() / n,
            mean_visible: sum(|s| s.visible) as f64 / n,
            holes: sum(|s| s.holes),
            frames_with_holes: f.iter().filter(|s| s.holes > 0).count() as u64,
            gap_pixels: sum(|s| s.gap_pixels),
            frames_with_gaps: f.iter().filter(|s| s.gap_pixels > 0).count() as u64,
            sky_pixels: sum(|s| s.sky_pixels),
            ms_per_frame: StageMs {
                visibility: ms(|s| s.visibility),
                build,
                raster: ms(|s| s.raster),
                total,
            },
            build_share_pct: if total > 0.0 {
                100.0 * build / total
            } else {
                0.0
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        assert_eq!(Percentiles::of(Vec::new()), Percentiles::default());
        let p = Percentiles::of((1..=200).rev().collect());
        assert_eq!((p.p50, p.p99, p.max), (101, 198, 200));
        let ms = PercentilesMs::of([Duration::from_millis(3), Duration::from_millis(1)]);
        assert_eq!((ms.p50, ms.max), (3.0, 3.0));
    }

    #[test]
    fn a_flight_sums_its_frames() {
        let frame = |hits, total_ms| FrameStats {
            requests: 10,
            hits,
            misses: 10 - hits,
            total: Duration::from_millis(total_ms),
            build: Duration::from_millis(1),
            ..FrameStats::default()
        };
        let frames: Vec<_> = (0..10).map(|i| frame(i, 2)).collect();
        let s = FlightSummary::of(&frames);
        assert_eq!((s.frames, s.requests, s.hits, s.misses), (10, 100, 45, 55));
        assert!((s.fps - 500.0).abs() < 1e-9 && (s.fps_warm - 500.0).abs() < 1e-9);
        assert!((s.hit_rate - 0.45).abs() < 1e-12);
        assert!((s.build_share_pct - 50.0).abs() < 1e-9);
        assert_eq!(FlightSummary::of(&[]).fps, 0.0);
    }
}
