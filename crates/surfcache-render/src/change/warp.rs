//! Stages whose texture coordinates rotate, stretch or turbulate, and
//! stages coloured by a wave: their phases quantized into a piece's state,
//! and the texels of a state (see the [parent module](super)'s doc).

use std::f64::consts::{SQRT_2, TAU};

use surfcache_texels::{MipLevel, Rgb565};
use surfcache_world::{MAX_TC_MODS, Scene, TcMod, Wave};

use super::TexelToWorld;
use crate::surfaces::{LevelRect, rect_at_mip};

/// Phases a chain of [`MAX_TC_MODS`] `tcMod`s can have: two a scroll.
pub(crate) const MAX_PHASES: usize = 2 * MAX_TC_MODS;

/// The most steps a phase is quantized to a cycle: a bound against
/// overflow only (a surface would have to lie some 2^17 texels of its
/// level from the texture's centre to need more).
pub const MAX_STEPS: u32 = 1 << 24;

/// The largest stretch drawn, `|1 / wave|` (a wave through 0 would
/// stretch without bound).
pub const MAX_STRETCH: f64 = 16.0;

/// Steps of an `rgbGen wave`'s value from 0 to 1: Rgb565's 5 bits of red
/// and blue.
pub const TINT_STEPS: u8 = 32;

/// The texture's centre in texture coordinates, about which `rotate` turns
/// and `stretch` scales.
const CENTRE: f64 = 0.5;

/// `x` wrapped into `[0, 1)` (0 where not finite).
fn fract(x: f64) -> f64 {
    if x.is_finite() { x - x.floor() } else { 0.0 }
}

/// A stretch's factor for the wave value `v`: `1 / v`, within
/// `±`[`MAX_STRETCH`].
fn stretch_factor(v: f64) -> f64 {
    if !v.is_finite() {
        return 1.0;
    }
    if v.abs() * MAX_STRETCH <= 1.0 {
        return if v < 0.0 { -MAX_STRETCH } else { MAX_STRETCH };
    }
    1.0 / v
}

/// The largest `|factor|` a stretch by `wave` reaches.
fn stretch_bound(wave: &Wave) -> f64 {
    let (lo, hi) = wave.range();
    if lo <= 0.0 && hi >= 0.0 {
        MAX_STRETCH
    } else {
        (1.0 / lo.abs().min(hi.abs())).min(MAX_STRETCH)
    }
}

/// The smallest power of two at least `x` (at least `min`, at most `max`).
fn steps_for(x: f64, min: u32, max: u32) -> u32 {
    if !x.is_finite() || x >= f64::from(max) {
        return max;
    }
    (x.ceil().max(1.0) as u32)
        .next_power_of_two()
        .clamp(min, max)
}

/// The value of each phase of `mods` at `seconds`, unquantized, in chain
/// order: a scroll's offsets along `s` and `t` (repeats, `[0, 1)`), a
/// rotation's angle (turns, `[0, 1)`), a stretch's factor (`1 / wave`,
/// bounded), a turbulence's phase (periods, `[0, 1)`).
pub(crate) fn phases_at(mods: &[TcMod], seconds: f64) -> [f64; MAX_PHASES] {
    let mut out = [0.0; MAX_PHASES];
    let mut k = 0;
    for m in mods.iter().take(MAX_TC_MODS) {
        match *m {
            TcMod::Scale(_) => {}
            TcMod::Scroll(v) => {
                out[k] = fract(f64::from(v[0]) * seconds);
                out[k + 1] = fract(f64::from(v[1]) * seconds);
                k += 2;
            }
            TcMod::Rotate(d) => {
                // Quake 3 turns by −d·t degrees.
                out[k] = fract(-f64::from(d) * seconds / 360.0);
                k += 1;
            }
            TcMod::Stretch(w) => {
                out[k] = stretch_factor(w.at(seconds));
                k += 1;
            }
            TcMod::Turb(w) => {
                out[k] = fract(f64::from(w.phase) + seconds * f64::from(w.frequency));
                k += 1;
            }
        }
    }
    out
}

/// An `rgbGen wave`'s value at `seconds`, clamped to 0..=1 as Quake 3 does.
pub(crate) fn tint_at(wave: &Wave, seconds: f64) -> f64 {
    let v = wave.at(seconds);
    if v.is_nan() { 1.0 } else { v.clamp(0.0, 1.0) }
}

/// A tint's value quantized: `0..=`[`TINT_STEPS`] 32nds.
pub(crate) fn quantize_tint(v: f64) -> u8 {
    (v.clamp(0.0, 1.0) * f64::from(TINT_STEPS)).round() as u8
}

/// One `tcMod` planned for a piece at a level: what its phase is
/// quantized to.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Planned {
    /// `(s·S, t·T)`.
    Scale([f64; 2]),
    /// Offsets quantized to `1 / n` of a repeat along `s` and `t`.
    Scroll([u32; 2]),
    /// The angle quantized to `1 / n` of a turn.
    Rotate(u32),
    /// The factor quantized to multiples of this (a power of two).
    Stretch(f64),
    /// The phase quantized to `1 / steps` of a period.
    Turb { amplitude: f64, steps: u32 },
}

/// A warping chain planned for one piece at one level: each `tcMod` with
/// the steps its phase is quantized to (the [parent module](super)'s doc
/// says how they are chosen). It depends on the piece, the level and the
/// chain only, so a state's steps always mean the same texels.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Warp {
    mods: Vec<Planned>,
    /// The level's size in texels.
    size: (f64, f64),
    /// The texture's size at mip 0 (the texel map's units).
    base: (f64, f64),
    /// The chain's scales' product (the texel map holds it).
    scale: [f64; 2],
}

impl Warp {
    /// The plan of piece `piece`'s texture's chain at `mip`; `None`
    /// when its texture does not warp.
    pub fn of(scene: &Scene, piece: u32, mip: u32) -> Option<Warp> {
        let p = scene.pieces.get(piece as usize)?;
        let t = scene.textures.get(p.texture.0 as usize)?;
        if t.tc_mods.is_empty() || t.tc_mods.len() > MAX_TC_MODS {
            return None;
        }
        let level = t.texture.level(mip as usize)?;
        let size = (f64::from(level.width()), f64::from(level.height()));
        let mut scale = [1.0f64; 2];
        for m in &t.tc_mods {
            if let TcMod::Scale(k) = m {
                scale = [scale[0] * f64::from(k[0]), scale[1] * f64::from(k[1])];
            }
        }
        // How far the texture coordinates of the piece's rectangle lie from
        // the centre before the chain (its corners: the rest is between).
        let r = rect_at_mip(&p.rect, mip);
        let (u0, v0) = (f64::from(r.su), f64::from(r.sv));
        let (u1, v1) = (u0 + f64::from(r.width), v0 + f64::from(r.height));
        let mut radius: f64 = [(u0, v0), (u1, v0), (u0, v1), (u1, v1)]
            .iter()
            .map(|&(u, v)| {
                let s = u / size.0 / scale[0] - CENTRE;
                let t = v / size.1 / scale[1] - CENTRE;
                s.hypot(t)
            })
            .fold(0.0, f64::max);
        // How much each mod's output is magnified by the mods after it.
        let gain = |m: &TcMod| match *m {
            TcMod::Scale(k) => f64::from(k[0].abs().max(k[1].abs())),
            TcMod::Stretch(w) => stretch_bound(&w),
            _ => 1.0,
        };
        let n = t.tc_mods.len();
        let mut after = vec![1.0f64; n];
        for i in (0..n.saturating_sub(1)).rev() {
            after[i] = after[i + 1] * gain(&t.tc_mods[i + 1]);
        }
        // Each changing mod may put the picture 1/changing texels off.
        let changing = t.tc_mods.iter().filter(|m| !matches!(m, TcMod::Scale(_)));
        let error = 1.0 / changing.count().max(1) as f64;
        let texels = size.0.max(size.1);
        let mut mods = Vec::with_capacity(n);
        for (m, &g) in t.tc_mods.iter().zip(&after) {
            // Texels of the level the picture moves for a unit of this
            // mod's texture coordinates.
            let reach = texels * g;
            mods.push(match *m {
                TcMod::Scale(k) => {
                    let (kx, ky) = (f64::from(k[0]), f64::from(k[1]));
                    radius = kx.abs().max(ky.abs()) * radius + CENTRE * (kx - 1.0).hypot(ky - 1.0);
                    Planned::Scale([kx, ky])
                }
                TcMod::Scroll(_) => {
                    radius += SQRT_2;
                    let n = |size: f64| steps_for(size * g * SQRT_2 / error, 1, MAX_STEPS);
                    Planned::Scroll([n(size.0), n(size.1)])
                }
                TcMod::Rotate(_) => {
                    Planned::Rotate(steps_for(TAU * radius * reach / error, 4, MAX_STEPS))
                }
                TcMod::Stretch(w) => {
                    // Fine enough to move the picture at most `error`
                    // texels from the rectangle's corner farthest out.
                    let fine = error / (radius * reach).max(1e-9);
                    let step = fine.clamp(1.0 / f64::from(MAX_STEPS), 1.0);
                    radius *= stretch_bound(&w);
                    Planned::Stretch(step.log2().floor().exp2())
                }
                TcMod::Turb(w) => {
                    let a = f64::from(w.amplitude).abs();
                    radius += a * SQRT_2;
                    let steps = steps_for(TAU * SQRT_2 * a * reach / error, 1, MAX_STEPS);
                    Planned::Turb {
                        amplitude: f64::from(w.amplitude),
                        steps,
                    }
                }
            });
        }
        let base = (f64::from(t.texture.width()), f64::from(t.texture.height()));
        Some(Warp {
            mods,
            size,
            base,
            scale,
        })
    }

    /// The quantized steps of `phases` ([`phases_at`]).
    pub fn quantize(&self, phases: &[f64; MAX_PHASES]) -> [i32; MAX_PHASES] {
        let mut out = [0i32; MAX_PHASES];
        let mut k = 0;
        let cycle = |x: f64, n: u32| -> i32 {
            let q = (x * f64::from(n)).round();
            if q.is_finite() {
                q.rem_euclid(f64::from(n)) as i32
            } else {
                0
            }
        };
        for m in &self.mods {
            match *m {
                Planned::Scale(_) => {}
                Planned::Scroll(n) => {
                    out[k] = cycle(phases[k], n[0]);
                    out[k + 1] = cycle(phases[k + 1], n[1]);
                    k += 2;
                }
                Planned::Rotate(n) | Planned::Turb { steps: n, .. } => {
                    out[k] = cycle(phases[k], n);
                    k += 1;
                }
                Planned::Stretch(step) => {
                    let q = (phases[k].clamp(-MAX_STRETCH, MAX_STRETCH) / step).round();
                    out[k] = if q.is_finite() { q as i32 } else { 0 };
                    k += 1;
                }
            }
        }
        out
    }

    /// How many states a whole cycle of each changing mod can take, in
    /// chain order (a scroll's along `s` times along `t`; a stretch's over
    /// the factors it takes). For tests and measurements.
    #[cfg(test)]
    pub fn steps_per_cycle(&self) -> Vec<u64> {
        self.mods
            .iter()
            .filter_map(|m| match *m {
                Planned::Scale(_) => None,
                Planned::Scroll(n) => Some(u64::from(n[0]) * u64::from(n[1])),
                Planned::Rotate(n) | Planned::Turb { steps: n, .. } => Some(u64::from(n)),
                Planned::Stretch(step) => Some((2.0 * MAX_STRETCH / step) as u64 + 1),
            })
            .collect()
    }

    /// The chain in the state `steps`, each `tcMod`'s values worked out
    /// once for a whole surface (a rotation's sine and cosine, a scroll's
    /// offsets), by the same expressions as texel by texel, so that its
    /// texels are the same.
    fn at_state(&self, steps: &[i32; MAX_PHASES]) -> Vec<Resolved> {
        let mut k = 0;
        let mut out = Vec::with_capacity(self.mods.len());
        for m in &self.mods {
            out.push(match *m {
                Planned::Scale(a) => Resolved::Scale(a),
                Planned::Scroll(n) => {
                    k += 2;
                    Resolved::Scroll([
                        f64::from(steps[k - 2]) / f64::from(n[0]),
                        f64::from(steps[k - 1]) / f64::from(n[1]),
                    ])
                }
                Planned::Rotate(n) => {
                    k += 1;
                    let (sin, cos) = (TAU * f64::from(steps[k - 1]) / f64::from(n)).sin_cos();
                    Resolved::Rotate { sin, cos }
                }
                Planned::Stretch(step) => {
                    k += 1;
                    Resolved::Stretch(f64::from(steps[k - 1]) * step)
                }
                Planned::Turb {
                    amplitude,
                    steps: n,
                } => {
                    k += 1;
                    Resolved::Turb {
                        amplitude,
                        now: f64::from(steps[k - 1]) / f64::from(n),
                    }
                }
            });
        }
        out
    }

    /// The turbulences of `chain` along the row of texel `(x, y)` of the
    /// level, from that texel on, into `out` (cleared first): each one's
    /// two waves, whose angles grow by the same step from one texel of the
    /// row to the next, since its world position does.
    fn turbulence(
        &self,
        chain: &[Resolved],
        x: i64,
        y: i64,
        world: &TexelToWorld,
        out: &mut Vec<Turbulence>,
    ) {
        out.clear();
        let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
        // The texel's centre at mip 0 (the texel map's units), and how far
        // one texel of the level moves it.
        let at = world.at(
            cx / self.size.0 * self.base.0,
            cy / self.size.1 * self.base.1,
        );
        let du = world.du * (self.base.0 / self.size.0);
        for m in chain {
            if let Resolved::Turb { now, .. } = *m {
                out.push(Turbulence {
                    s: Turning::new(
                        TAU * ((at.x + at.z) / 1024.0 + now),
                        TAU * ((du.x + du.z) / 1024.0),
                    ),
                    t: Turning::new(TAU * (at.y / 1024.0 + now), TAU * (du.y / 1024.0)),
                });
            }
        }
    }

    /// The texel of the level that texel `(x, y)` of the level shows in
    /// the state `chain` ([`Warp::at_state`]), `turbulence` being its
    /// turbulences' waves at this texel ([`Warp::turbulence`]; empty where
    /// the piece has no texel space in the world: they are left out).
    fn source(&self, chain: &[Resolved], x: i64, y: i64, turbulence: &[Turbulence]) -> (i64, i64) {
        // The texel's centre in texture coordinates before the chain.
        let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
        let (mut s, mut t) = (
            cx / self.size.0 / self.scale[0],
            cy / self.size.1 / self.scale[1],
        );
        let mut waves = turbulence.iter();
        for m in chain {
            match *m {
                Resolved::Scale(a) => {
                    s *= a[0];
                    t *= a[1];
                }
                Resolved::Scroll(d) => {
                    s += d[0];
                    t += d[1];
                }
                Resolved::Rotate { sin, cos } => {
                    let (ds, dt) = (s - CENTRE, t - CENTRE);
                    s = CENTRE + cos * ds - sin * dt;
                    t = CENTRE + sin * ds + cos * dt;
                }
                Resolved::Stretch(p) => {
                    s = CENTRE + p * (s - CENTRE);
                    t = CENTRE + p * (t - CENTRE);
                }
                Resolved::Turb { amplitude, .. } => {
                    if let Some(w) = waves.next() {
                        s += amplitude * w.s.sin;
                        t += amplitude * w.t.sin;
                    }
                }
            }
        }
        let q = |x: f64, n: f64| -> i64 {
            let v = (x * n).floor();
            if v.is_finite() {
                v.clamp(-1e15, 1e15) as i64
            } else {
                0
            }
        };
        (q(s, self.size.0), q(t, self.size.1))
    }
}

/// `sin(a + k·step)` for `k = 0, 1, …`: the sine and cosine turned by
/// `step` at each [`Turning::turn`], four products a texel instead of a
/// sine (the row's first texel has the sine itself; the turns drift from
/// the exact sines by a few units in the last place over a row of 256).
#[derive(Clone, Copy, Debug)]
struct Turning {
    sin: f64,
    cos: f64,
    step_sin: f64,
    step_cos: f64,
}

impl Turning {
    fn new(a: f64, step: f64) -> Turning {
        let (sin, cos) = a.sin_cos();
        let (step_sin, step_cos) = step.sin_cos();
        Turning {
            sin,
            cos,
            step_sin,
            step_cos,
        }
    }

    fn turn(&mut self) {
        let (s, c) = (self.sin, self.cos);
        self.sin = s * self.step_cos + c * self.step_sin;
        self.cos = c * self.step_cos - s * self.step_sin;
    }
}

/// A `turb`'s two waves at one texel: along `s` (by the world's `x + z`)
/// and along `t` (by `y`).
#[derive(Clone, Copy, Debug)]
struct Turbulence {
    s: Turning,
    t: Turning,
}

/// One `tcMod` of a [`Warp`] in one state: what it does to every texel of
/// a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Resolved {
    Scale([f64; 2]),
    /// Offsets along `s` and `t`, in repeats.
    Scroll([f64; 2]),
    Rotate {
        sin: f64,
        cos: f64,
    },
    /// The factor about the centre.
    Stretch(f64),
    /// The phase, a fraction of a period.
    Turb {
        amplitude: f64,
        now: f64,
    },
}

/// Whether a state's texels are built apart before the light
/// ([`stage_texels`]): a warped or tinted stage.
pub(crate) fn built_apart(state: &super::SurfaceState) -> bool {
    state.warp.is_some() || state.tint.is_some()
}

/// The texture texels of `rect` of piece `piece`'s surface at `mip` in
/// `state`, row by row (`None` without a texture or level): its scrolled,
/// warped or tinted texture, ready for the light
/// ([`surfcache_texels::blend_texels`]).
pub(crate) fn stage_texels(
    scene: &Scene,
    piece: u32,
    mip: u32,
    rect: &LevelRect,
    state: &super::SurfaceState,
) -> Option<MipLevel<Rgb565>> {
    let p = scene.pieces.get(piece as usize)?;
    let texture = &scene.textures.get(state.texture as usize)?.texture;
    let level = texture.level(mip as usize)?;
    let warp = match state.warp {
        Some(steps) => {
            let plan = Warp::of(scene, piece, mip)?;
            let chain = plan.at_state(&steps);
            Some((plan, chain))
        }
        None => None,
    };
    let world = TexelToWorld::of(p);
    let (w, h) = (u32::from(rect.width), u32::from(rect.height));
    let (x0, y0) = (
        i64::from(rect.su) + i64::from(rect.x),
        i64::from(rect.sv) + i64::from(rect.y),
    );
    let tint = state.tint.map(u16::from);
    let mut texels = Vec::with_capacity(w as usize * h as usize);
    let mut turbulence = Vec::new();
    for j in 0..i64::from(h) {
        let y = y0 + j;
        if let (Some((plan, chain)), Some(world)) = (&warp, &world) {
            plan.turbulence(chain, x0, y, world, &mut turbulence);
        }
        for i in 0..i64::from(w) {
            let x = x0 + i;
            let (sx, sy) = match &warp {
                Some((plan, chain)) => {
                    let at = plan.source(chain, x, y, &turbulence);
                    for t in &mut turbulence {
                        t.s.turn();
                        t.t.turn();
                    }
                    at
                }
                None => (x + i64::from(state.scroll.0), y + i64::from(state.scroll.1)),
            };
            let c = level.texel_wrapped(sx, sy);
            texels.push(match tint {
                Some(k) => tinted(c, k),
                None => c,
            });
        }
    }
    MipLevel::from_texels(w, h, texels)
}

/// `c` with each channel scaled by `k / 32`, rounded.
pub(crate) fn tinted(c: Rgb565, k: u16) -> Rgb565 {
    let s = |x: u16| (x * k + 16) >> 5;
    Rgb565::from_channels(s(c.r5()), s(c.g6()), s(c.b5()))
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;
    use surfcache_world::{BuiltinOptions, WaveFunc, builtin_scene};

    fn wave(func: WaveFunc, base: f32, amplitude: f32, frequency: f32) -> Wave {
        Wave {
            func,
            base,
            amplitude,
            phase: 0.0,
            frequency,
        }
    }

    /// A cycle of each warp, sampled finely, takes no more states than its
    /// plan's steps, and comes back to its first state a period later.
    #[test]
    fn a_cycle_takes_a_bounded_set_of_states() {
        let (base, _) = builtin_scene(&BuiltinOptions::default());
        let chains: [(Vec<TcMod>, f64); 4] = [
            (vec![TcMod::Rotate(90.0)], 4.0),
            (
                vec![TcMod::Stretch(wave(WaveFunc::Sin, 1.0, 0.2, 0.5))],
                2.0,
            ),
            (vec![TcMod::Turb(wave(WaveFunc::Sin, 0.0, 0.05, 0.25))], 4.0),
            (
                vec![
                    TcMod::Scale([2.0, 2.0]),
                    TcMod::Rotate(-45.0),
                    TcMod::Scroll([0.5, 0.0]),
                ],
                8.0,
            ),
        ];
        for (mods, period) in chains {
            let mut scene = base.clone();
            let t = scene.pieces[0].texture;
            scene.textures[t.0 as usize].tc_mods = mods.clone();
            let levels = scene.textures[t.0 as usize].texture.level_count() as u32;
            for (id, _) in scene
                .pieces
                .iter()
                .enumerate()
                .filter(|(_, p)| p.texture == t)
            {
                for mip in 0..levels {
                    let plan = Warp::of(&scene, id as u32, mip).unwrap();
                    let bound: u64 = plan.steps_per_cycle().iter().product();
                    let mut seen = HashSet::new();
                    for k in 0..1000 {
                        let s = period * f64::from(k) / 1000.0;
                        seen.insert(plan.quantize(&phases_at(&mods, s)));
                    }
                    assert!(
                        (seen.len() as u64) <= bound,
                        "{mods:?}, piece {id} mip {mip}: {} states, {bound} steps",
                        seen.len()
                    );
                    let at = |s| plan.quantize(&phases_at(&mods, s));
                    assert_eq!(at(0.3), at(0.3 + period), "{mods:?}");
                }
            }
        }
    }

    /// A row of turns stays on the exact sines: 256 texels, at angles and
    /// steps as large as the maps' (a world position of tens of thousands
    /// of units over 1024, a texel of up to 16 units).
    #[test]
    fn turns_follow_the_exact_sine_along_a_row() {
        let mut worst = 0.0f64;
        for (a, step) in [(0.0, 0.01), (1.0e2, 0.1), (-3.0e2, 0.098), (7.0, -1e-4)] {
            let mut t = Turning::new(a, step);
            for k in 0..256 {
                let exact = (a + f64::from(k) * step).sin();
                worst = worst.max((t.sin - exact).abs());
                t.turn();
            }
        }
        assert!(worst < 1e-12, "{worst}");
    }

    #[test]
    fn phases_wrap_and_bound() {
        let mods = [
            TcMod::Scroll([0.25, -0.5]),
            TcMod::Rotate(90.0),
            TcMod::Stretch(wave(WaveFunc::Square, 0.0, 0.0, 1.0)),
            TcMod::Turb(wave(WaveFunc::Sin, 0.0, 0.1, 0.5)),
        ];
        let p = phases_at(&mods, 3.0);
        // 0.75 and -1.5 repeats, -270 degrees (0.25 of a turn), a wave of 0
        // (the largest stretch), 1.5 periods.
        assert_eq!(p, [0.75, 0.5, 0.25, MAX_STRETCH, 0.5, 0.0, 0.0, 0.0]);
        assert_eq!(phases_at(&mods, f64::NAN)[..2], [0.0, 0.0]);
        assert_eq!(stretch_factor(-0.01), -MAX_STRETCH);
        assert_eq!(stretch_factor(0.5), 2.0);
        assert_eq!(stretch_bound(&wave(WaveFunc::Sin, 1.0, 0.5, 1.0)), 2.0);
        assert_eq!(
            stretch_bound(&wave(WaveFunc::Sin, 0.5, 1.0, 1.0)),
            MAX_STRETCH
        );
        assert_eq!(
            (quantize_tint(0.8), quantize_tint(2.0), quantize_tint(-1.0)),
            (26, 32, 0)
        );
        let c = Rgb565::from_channels(31, 63, 1);
        assert_eq!(tinted(c, 32), c);
        assert_eq!(tinted(c, 16), Rgb565::from_channels(16, 32, 1));
        assert_eq!(tinted(c, 0), Rgb565::BLACK);
    }
}

/// The plans of a real map's warping and tinted stages: `cargo test -p
/// surfcache-render --lib warp_plans_of_real_maps -- --ignored --nocapture`.
#[cfg(test)]
mod measure {
    use super::*;

    #[test]
    #[ignore = "a measurement: prints the steps of some maps' warped stages"]
    fn warp_plans_of_real_maps() {
        for map in ["oa_dm1", "oa_dm5", "oa_koth1", "aggressor", "czest2ctf"] {
            plans_of(map);
        }
    }

    fn plans_of(map: &str) {
        let Some(scene) = surfcache_world::test_data::openarena_scene("warp_plans", map) else {
            return;
        };
        println!("{map}:");
        for (i, t) in scene.textures.iter().enumerate() {
            if (t.tc_mods.is_empty() && t.rgb_wave.is_none()) || t.name.contains("(frame") {
                continue;
            }
            let pieces: Vec<u32> = (0..scene.pieces.len() as u32)
                .filter(|&p| scene.pieces[p as usize].texture.0 as usize == i)
                .collect();
            println!(
                "{}: {:?} {:?}, {} pieces",
                t.name,
                t.tc_mods,
                t.rgb_wave,
                pieces.len()
            );
            for mip in 0..3 {
                let steps: Vec<Vec<u64>> = pieces
                    .iter()
                    .filter_map(|&p| Warp::of(&scene, p, mip))
                    .map(|w| w.steps_per_cycle())
                    .collect();
                let most = steps.iter().flatten().max();
                let least = steps.iter().flatten().min();
                println!("  mip {mip}: steps a cycle {least:?}..={most:?}");
            }
        }
    }
}
