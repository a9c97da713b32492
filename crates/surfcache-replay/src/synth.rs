//! A synthetic fly-through: a camera moving through a field of surfaces of
//! realistic sizes, each requested at the mip level its distance gives.
//! Real fly-throughs come from the renderer (`surfcache trace`); this one
//! exercises the cache without a map.
//!
//! The field is a square of ground 3200 world units on a side with surfaces
//! scattered on it. Sizes at mip 0 follow what real maps show:
//! most surfaces small to medium (sides log-uniform in 4..=128), some
//! slivers (one side 1..=8, the other 32..=256) and a tenth near full size
//! (200..=256 each side). The camera walks a loop, swaying and turning
//! (see [`synth`]); a surface is requested when it lies in the 90° view cone within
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
            surfaces: 3_300,
        }
    }
}

/// SplitMix64: small, fast and good enough to scatter a test field.
pub(crate) struct Rng(pub(crate) u64);

impl Rng {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(crate) fn range(&mut self, lo: u32, hi: u32) -> u16 {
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
/// Half the side of the square field.
const HALF_SIDE: f64 = 1600.0;
/// Radius of the camera's loop around the field's centre.
const LOOP_RADIUS: f64 = 900.0;

/// Generates the trace.
///
/// The camera walks a loop of radius 900 around the field's centre (about
/// 1130 frames a lap), looking along its path with a slow sway of the head
/// and now and then a look towards the centre, so surfaces come back every
/// lap at new distances and mips: a cache that holds a lap's surfaces hits,
/// a smaller one must choose what to keep.
pub fn synth(p: &SynthParams) -> Vec<Request> {
    let mut rng = Rng(p.seed);
    let field: Vec<Placed> = (0..p.surfaces)
        .map(|_| {
            let kind = rng.unit();
            let (width, height) = if kind < 0.10 {
                (rng.range(200, 256), rng.range(200, 256))
            } else if kind < 0.25 {
                let long = rng.range(32, 256);
                let thin = rng.range(1, 8);
                if rng.next() & 1 == 0 {
                    (long, thin)
                } else {
                    (thin, long)
                }
            } else {
                (rng.log_uniform(4.0, 128.0), rng.log_uniform(4.0, 128.0))
            };
            Placed {
                x: (rng.unit() * 2.0 - 1.0) * HALF_SIDE,
                z: (rng.unit() * 2.0 - 1.0) * HALF_SIDE,
                width,
                height,
            }
        })
        .collect();
    let mut out = Vec::new();
    for frame in 0..p.frames {
        let t = f64::from(frame);
        let angle = t * SPEED / LOOP_RADIUS;
        let (cx, cz) = (LOOP_RADIUS * angle.cos(), LOOP_RADIUS * angle.sin());
        // Along the path (the tangent), swaying, and every ~700 frames a
        // glance towards the centre.
        let glance = (t / 110.0).sin().max(0.0).powi(8) * 1.4;
        let yaw = angle + std::f64::consts::FRAC_PI_2 + 0.5 * (t / 90.0).sin() + glance;
        let (dir_x, dir_z) = (yaw.cos(), yaw.sin());
        for (id, s) in field.iter().enumerate() {
            let (dx, dz) = (s.x - cx, s.z - cz);
            let depth = dx * dir_x + dz * dir_z;
            if depth <= 1.0 || depth > VIEW_DISTANCE {
                continue;
            }
            let side = -dx * dir_z + dz * dir_x;
            if side.abs() > depth * 1.05 {
                continue;
            }
            let ratio = DENSITY * depth / FOCAL;
            let mip = if ratio <= 1.0 {
                0
            } else {
                (ratio.log2().floor() as u32).min(8)
            };
            let width = (u32::from(s.width) >> mip).max(1) as u16;
            let height = (u32::from(s.height) >> mip).max(1) as u16;
            out.push(Request {
                frame: u64::from(frame),
                key: id as u64 * 16 + u64::from(mip),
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
        assert!(
            a.iter()
                .all(|r| (1..=256).contains(&r.width) && (1..=256).contains(&r.height))
        );
        assert!(a.windows(2).all(|w| w[0].frame <= w[1].frame));
    }
}
