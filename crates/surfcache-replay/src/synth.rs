//! A synthetic fly-through: a camera moving through a field of surfaces of
//! realistic sizes, each requested at the mip level its distance gives.
//!
//! The field is a strip of ground `length × 2·half_width` world units with
//! surfaces scattered on it. Sizes at mip 0 follow what real maps show:
//! most surfaces small to medium (sides log-uniform in 4..=128), some
//! slivers (one side 1..=8, the other 32..=256) and a tenth near full size
//! (200..=256 each side). The camera walks along the strip, swaying and
//! turning; a surface is requested when it lies in the 90° view cone within
//! the view distance, at mip `floor(log2(density · distance / focal))`
//! (texels per pixel, with `focal` the pixels per world unit at distance 1
//! for a 640-pixel-wide view), its size halved per level. Keys are
//! `surface · 16 + mip`. Deterministic for a seed.

use crate::trace::Request;

/// Parameters of the fly-through.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthParams {
    /// Seed of the generator.
    pub seed: u64,
    /// Frames to generate.
    pub frames: u32,
    /// Surfaces in the field.
    pub surfaces: u32,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            seed: 1,
            frames: 2000,
            surfaces: 40_000,
        }
    }
}

/// SplitMix64: small, fast and good enough to scatter a test field.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: u32, hi: u32) -> u16 {
        (lo + (self.next() % u64::from(hi - lo + 1)) as u32) as u16
    }

    fn log_uniform(&mut self, lo: f64, hi: f64) -> u16 {
        (lo * (hi / lo).powf(self.unit())).round() as u16
    }
}

struct Placed {
    x: f64,
    z: f64,
    width: u16,
    height: u16,
}

/// Walking speed, world units per frame (about 320 units/s at 60 Hz).
const SPEED: f64 = 5.0;
/// How far the camera sees.
const VIEW_DISTANCE: f64 = 1500.0;
/// Pixels per world unit at distance 1: 320 / tan(45°) for 640 pixels.
const FOCAL: f64 = 320.0;
/// Texels per world unit (the median of real maps).
const DENSITY: f64 = 2.0;
/// Half the width of the strip.
const HALF_WIDTH: f64 = 800.0;

/// Generates the trace.
pub fn synth(p: &SynthParams) -> Vec<Request> {
    let mut rng = Rng(p.seed);
    let length = f64::from(p.frames) * SPEED + VIEW_DISTANCE;
    let field: Vec<Placed> = (0..p.surfaces)
        .map(|_| {
            let kind = rng.unit();
            let (width, height) = if kind < 0.10 {
                (rng.range(200, 256), rng.range(200, 256))
            } else if kind < 0.25 {
                let long = rng.range(32, 256);
                let thin = rng.range(1, 8);
                if rng.next() & 1 == 0 { (long, thin) } else { (thin, long) }
            } else {
                (rng.log_uniform(4.0, 128.0), rng.log_uniform(4.0, 128.0))
            };
            Placed {
                x: rng.unit() * length,
                z: (rng.unit() * 2.0 - 1.0) * HALF_WIDTH,
                width,
                height,
            }
        })
        .collect();
    // Sort by x so each frame scans only the surfaces within view distance.
    let mut order: Vec<u32> = (0..p.surfaces).collect();
    order.sort_by(|&a, &b| field[a as usize].x.total_cmp(&field[b as usize].x));
    let mut out = Vec::new();
    let mut first = 0usize;
    for frame in 0..p.frames {
        let t = f64::from(frame);
        let cx = t * SPEED;
        let cz = 0.5 * HALF_WIDTH * (t / 400.0).sin();
        let yaw = 0.7 * (t / 170.0).sin();
        let (dir_x, dir_z) = (yaw.cos(), yaw.sin());
        while first < order.len() && field[order[first] as usize].x < cx - VIEW_DISTANCE {
            first += 1;
        }
        for &id in &order[first..] {
            let s = &field[id as usize];
            if s.x > cx + VIEW_DISTANCE {
                break;
            }
            let (dx, dz) = (s.x - cx, s.z - cz);
            let depth = dx * dir_x + dz * dir_z;
            let side = -dx * dir_z + dz * dir_x;
            if depth <= 1.0 || depth > VIEW_DISTANCE || side.abs() > depth * 1.05 {
                continue;
            }
            let ratio = DENSITY * depth / FOCAL;
            let mip = if ratio <= 1.0 { 0 } else { (ratio.log2().floor() as u32).min(8) };
            let width = (u32::from(s.width) >> mip).max(1) as u16;
            let height = (u32::from(s.height) >> mip).max(1) as u16;
            out.push(Request {
                frame: u64::from(frame),
                key: u64::from(id) * 16 + u64::from(mip),
                width,
                height,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_in_range() {
        let p = SynthParams {
            frames: 50,
            surfaces: 2000,
            ..SynthParams::default()
        };
        let a = synth(&p);
        assert_eq!(a, synth(&p));
        assert!(!a.is_empty());
        assert!(a.iter().all(|r| (1..=256).contains(&r.width) && (1..=256).contains(&r.height)));
        assert!(a.windows(2).all(|w| w[0].frame <= w[1].frame));
    }
}
