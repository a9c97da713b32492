//! Surfaces that change: animated textures, scrolled stages and a light the
//! camera carries, each a **variant** of a piece's surface with a key of its
//! own ([`crate::key`]), so that the cache keeps or drops each as it keeps
//! or drops any surface.
//!
//! # What changes a surface
//!
//! A piece's texels at a level are `texture × light` over its rectangle.
//! Three things of a frame change them (`SurfaceState`):
//!
//! - **the frame of an animated texture** (`animMap`): frame
//!   `⌊t · frequency⌋ mod n` at the tour's time `t`
//!   ([`surfcache_world::Animation::frame_at`]);
//! - **the phase of a scrolled base stage** (`tcMod scroll`): the texture
//!   moves under the fixed light map by `scroll · t` repeats;
//! - **the phases of a warped base stage** (`tcMod rotate`, `stretch`,
//!   `turb`, with the stage's `scale`s and `scroll`s in their order): the
//!   texture turned, scaled or waved under the light map;
//! - **the value of an `rgbGen wave`** on the base stage: the texture
//!   darkened by it before the light;
//! - **a dynamic light** ([`DynamicLight`]) at the camera, added to the
//!   piece's illumination map where it reaches.
//!
//! The tour's time is the frame number over the run's fps
//! ([`crate::TourClock`]), never the wall clock: a run, its trace and the
//! viewer's autopilot make the same requests.
//!
//! # Scrolled stages: quantized, not keyed every frame
//!
//! A scrolled stage's phase is quantized to whole texels of the surface's
//! own level, modulo the level's size: a surface at level `m` of a texture
//! `W` texels wide scrolling at `s` repeats a second takes a new key every
//! `1 / (s · W / 2^m)` seconds, and a whole cycle is at most `W / 2^m` keys.
//! The choice against keying the phase every frame: a rebuild a frame costs
//! every visible scrolled texel every frame, while the quantized phase
//! costs a rebuild only when the phase crosses a texel, which at the maps'
//! slow scrolls (0.01–0.5 repeats a second) and the levels a frame draws
//! them at is a fraction of the frames, and the picture is the exact
//! texture moved by whole texels of the level drawn (at most one texel of
//! that level behind the unquantized position). Drawing them outside the
//! cache (as Quake drew turbulent water) would blend them every frame too.
//!
//! # Warped stages: the chain, quantized
//!
//! Where a base stage has a `rotate`, `stretch` or `turb` (at most four
//! `tcMod`s, as in Quake 3, [`surfcache_world::SceneTexture::tc_mods`]),
//! each texel of a surface at level `m` is drawn from the texture texel its
//! centre's texture coordinates reach through the stage's `tcMod`s in
//! order, Quake 3's semantics: `scale` multiplies, `scroll` adds
//! `speed · t` (a fraction of a repeat), `rotate` turns about the
//! texture's centre `(0.5, 0.5)` by `−speed · t` degrees, `stretch` scales
//! about it by `1 / wave(t)`, `turb` adds `amp · sin(2π(p / 1024 + phase +
//! t · freq))` to `s` and `t`, `p` being `x + z` and `y` of the texel's
//! world position. The texels are built apart so (`warp`'s
//! `stage_texels`) and lit by the ordinary blend
//! ([`surfcache_texels::blend_texels`]).
//!
//! The state holds each changing `tcMod`'s phase quantized
//! (`SurfaceState::warp`), to steps fixed by the piece, its level and the
//! chain (`Warp::of`), so that equal states are equal texels. The steps
//! are chosen so that each of the `n` changing `tcMod`s puts the picture
//! at most `1/n` texel of the level from where the exact phase would: from
//! a bound `R` on how far the piece's texture coordinates lie from the
//! centre and `g`, how much the `tcMod`s after it magnify, with `L` texels
//! of the level to a repeat,
//!
//! - **rotate**: `N` steps a turn, the power of two at least
//!   `2π · R · g · L · n` (at least 4, so quarter turns are exact);
//! - **stretch**: the factor `1 / wave` (bounded to ±[`MAX_STRETCH`]) in
//!   steps of the power of two at most `1 / (R · g · L · n)`;
//! - **turb**: the phase in `N` steps a period, `N` the power of two at
//!   least `2π · √2 · amp · g · L · n`;
//! - **scroll** (inside such a chain): `1 / N` of a repeat, `N` at least
//!   `√2 · g · L · n`.
//!
//! So a cycle is a finite set of keys: `N` for a rotation, however long
//! the tour. A surface far out from the texture's centre (a floor many
//! repeats wide) needs many steps a turn, and is then rebuilt in most
//! frames it is seen while it turns: more steps than Quake 3's own 1024
//! a turn (its function tables), which puts such a picture several texels
//! off.
//!
//! Quake 3 moves a `turb` at the vertices and interpolates between them;
//! here every texel is moved by its own world position (the limit of a
//! finely divided surface). Its wave functions are 1024-entry tables;
//! here they are evaluated exactly. `tcMod transform` and `entityTranslate`
//! are not drawn.
//!
//! # Stages coloured by a wave
//!
//! An `rgbGen wave` on the base stage scales the texture by its value,
//! clamped to 0..=1, before the blend with the light. The value is
//! quantized to [`TINT_STEPS`] (32) steps, the 5 bits of Rgb565's red and
//! blue (`SurfaceState::tint`), and each channel `c` becomes
//! `(c · k + 16) / 32` for the value `k / 32`. A shader with such a wave is
//! a changing surface at every value, 1 included: a state of its own.
//!
//! # Why quantized, not rebuilt every frame nor drawn apart
//!
//! Rebuilding a changing surface every frame costs each of its visible
//! texels every frame (and a warp costs more than a blend a texel: the
//! chain, and a sine a texel for `turb`); drawing it outside the cache (as
//! Quake drew its turbulent water) costs the same and never hits. The
//! quantized phase costs a rebuild only when the picture would move by
//! about a texel of the level drawn, and a state that comes back (a wave's
//! value, a turn) finds its surface again while the cache keeps it. A
//! motion fast for its surface (a state a frame) costs what rebuilding
//! every frame would, never more. Measured with `surfcache run MAP` (600
//! frames, 30 fps), misses rebuilt because a surface changed, before these
//! motions were drawn and after: oa_dm1 414 → 784 (its torches' flames,
//! an `animMap` with an `rgbGen wave` at 8 Hz: a new value most frames),
//! czest2ctf 143 → 500 (the same flames); oa_dm5 3341 → 3340 and oa_koth1
//! 182 → 186, whose warped stages also scroll fast and so were rebuilt in
//! every frame they were seen already. The plans' steps
//! (`warp_plans_of_real_maps`, an ignored test) go from 256 a cycle (a
//! `turb` of amplitude 0.4 at level 2) to 16 384 a turn (aggressor's
//! teleporter, `rotate 545`, at level 0: a turn in 0.66 s, a state a
//! frame).
//!
//! # Variants
//!
//! A surface's state is not in its key: 8 bits cannot hold a texel phase,
//! a frame and a light. Each piece instead gives its states small numbers,
//! 1 to 255, as they come (`Variants`); the still state is always 0, so
//! a still surface's key is the key of before variants existed, and a scene
//! with nothing that changes (or `--animate false` without a light) makes
//! exactly the requests, and the trace, it made before.
//!
//! A variant number is reused once a piece has had more states than 255 (a
//! light that moves every frame gives every frame a new state), so a key
//! may come back for another state while the cache still holds the texels
//! of the old one. That must never be a hit. `Variants` remembers, for
//! every key it has handed out, the state it was for (`issued`), and holds
//! this invariant: *a key that is in the cache holds the texels of the
//! state recorded for it*. A key is handed out for state `S` only if it is
//! recorded for `S`, or if the cache does not hold it ([`surfcache::SurfaceCache::peek`],
//! which changes nothing); otherwise the state takes another number and
//! the check is made again (and after a few tries the surface is drawn
//! uncached). So no wrap of the numbers, however fast, can turn a stale
//! version into a hit; the stale versions age out of the cache by LRU as
//! any surface does. Records of keys the cache no longer holds are
//! dropped now and then.
//!
//! Each piece keeps at most 255 states; the least recently used gives its
//! number up to a new state, so that a returning animation frame finds its
//! number, and its cached surface, again.
//!
//! # The dynamic light
//!
//! A point light at the camera, of colour `(R, G, B)` (0..=255) and radius
//! `r` world units: at an illumination sample `d` units away it adds
//! `colour / 255 · (1 − d / r)` to the sample's light factor (nothing
//! beyond `r`), before the blend. The sum is kept in the illumination map's
//! over-bright range, up to a factor of 2 ([`LightSample::TWO`]), and the
//! blend then clamps each channel of `texel × light` as it does for every
//! light map (the article's over-bright clamp). A light map's factors are at
//! most 1 (Quake 3's brightening, [`surfcache_world::illumination::overbright`],
//! scales a colour down as a whole, keeping its hue, where a channel passes
//! the top), so the sum of a map and a light of at most 255 stays in range;
//! where it would not (a map brighter than 1 already), it is scaled down as
//! a whole the same way, keeping its hue. A piece is **lit** when one of its samples is nearer
//! than `r` (its bounds are tested first).
//!
//! The light does not stand at the camera in every frame: it is **placed**,
//! and stays where it was placed while the camera is within the light's
//! **tolerance** `δ` of it ([`DynamicLight::tolerance`]), the distance
//! over which moving the light changes any sample's added light by at most
//! one step of the illumination map's 16-bit colour (1/15 in red and blue,
//! 1/30 in green): `δ = min over channels of step · r · 255 / colour`, as
//! the added light falls by `colour / 255 / r` a unit. So every lit sample
//! is within one step of the light exactly at the camera, and a lit
//! surface is rebuilt only when the camera has carried the light further
//! than that, which a brighter or smaller light does sooner. When the
//! camera leaves the tolerance, the light is placed again: at a place it
//! stood before, if one is within `δ` of the camera (its surfaces may still
//! be cached: they hit), else ahead of the camera along its last move, by
//! [`LEAD`] of `δ`, so that a camera going straight crosses nearly twice
//! the tolerance before the next placing. Places are whole eighths of a
//! world unit. A lit piece's state holds the place (and which light, if
//! the light itself is changed): equal states give equal texels, and every
//! piece of a frame is lit from the same place, so neighbours meet without
//! a seam. When the light leaves, the piece is still again, and its
//! ordinary key hits if the cache has kept it.
//!
//! # While a lit surface waits
//!
//! A placing changes the state of every lit surface at once, and within a
//! build budget ([`crate::budget`]) most of them wait. A lit surface that
//! waits at its exact level is drawn from the version of it the cache
//! holds lit from an earlier place of the same light, in the same state
//! otherwise (texture, phases, tint) and of the same rectangle, if that
//! place is within [`STALE_REACH`] tolerances of the camera: every sample
//! is then within that many steps of the light exactly at the camera (the
//! added light changes by one step over a tolerance), against the one step
//! of a version of the current place. Such a version is found through the
//! piece's numbered states and the keys they were handed out for, so it
//! holds exactly the texels of its state (the invariant above), and the
//! nearest place's is drawn.
//!
//! The rebuilds of one placing are then spread over the frames until
//! those versions are out of reach: each waiting surface has the frames in
//! which its version stays within reach if the camera goes on as it went
//! (`PlacedLight::stale_frames`, at most [`REFRESH_FRAMES`], for a camera
//! that stands still), and the frame builds of them the least rate that
//! rebuilds each within its frames ([`crate::FrameBudget::with_deadline`],
//! the frames as deadlines), those with the fewest frames first, then by
//! the pixels they cover. This is apart from the build budget of the
//! other misses, which it neither takes from nor adds to. Before, the
//! frame of a placing rebuilt its lit surfaces up to the whole budget and
//! drew the rest coarser, the frames between built little: the light's
//! cost came in bursts. A surface whose version is out of reach (or that
//! the light has just reached) waits as any miss does, drawn coarser.

use rustc_hash::FxHashMap;

mod warp;

pub(crate) use warp::{MAX_PHASES, Warp, built_apart, stage_texels};
pub use warp::{MAX_STEPS, MAX_STRETCH, TINT_STEPS};

use surfcache::SurfaceCache;
use surfcache_texels::{IlluminationMap, LightSample, Rgb565, Texture, light_grid_size};
use surfcache_world::glam::{DMat3, DVec3, Vec3};
use surfcache_world::{Piece, Scene, TextureId};

use crate::key::{SurfaceKey, SurfaceRect};

/// A point light the camera carries (`--dlight R,G,B,RADIUS`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicLight {
    /// Colour, each channel 0..=255 (255: a factor of 1 added at the light).
    pub color: [f32; 3],
    /// Radius in world units (positive): nothing is lit beyond it.
    pub radius: f32,
}

impl DynamicLight {
    /// The light, or why not: channels in 0..=255, a radius positive and
    /// finite.
    pub fn new(color: [f32; 3], radius: f32) -> Result<DynamicLight, String> {
        if !color.iter().all(|c| (0.0..=255.0).contains(c)) {
            return Err(format!(
                "colour {},{},{}: each channel must be in 0..=255",
                color[0], color[1], color[2]
            ));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(format!(
                "radius {radius}: must be a positive number of world units"
            ));
        }
        Ok(DynamicLight { color, radius })
    }

    /// The distance the light may move before some sample's added light
    /// changes by more than one step of the illumination map's colour, in
    /// world units (see the [module doc](self)); the radius for a black
    /// light, which adds nothing.
    pub fn tolerance(&self) -> f32 {
        let steps = [1.0 / 15.0, 1.0 / 30.0, 1.0 / 15.0];
        let d = (0..3)
            .filter(|&c| self.color[c] > 0.0)
            .map(|c| steps[c] * self.radius * 255.0 / self.color[c])
            .fold(f32::INFINITY, f32::min);
        d.min(self.radius)
    }
}

/// How far ahead of the camera, as a share of the light's tolerance, a
/// light is placed along the camera's last move (see the [module doc](self)).
pub const LEAD: f32 = 0.9;

/// Places a carried light keeps, to return to (see the [module doc](self)).
const PLACES: usize = 64;

/// Eighths of a world unit: the grid of a light's places.
const PLACE_GRID: f32 = 8.0;

/// Which light lights a surface, and where: its place in eighths of a
/// world unit and the light's own number ([`LightTrail`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct LightCell {
    pub at: [i32; 3],
    pub light: u32,
}

impl LightCell {
    /// The place in world units.
    fn position(&self) -> Vec3 {
        Vec3::from_array(self.at.map(|x| x as f32)) / PLACE_GRID
    }
}

/// A dynamic light placed for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PlacedLight {
    pub light: DynamicLight,
    pub position: Vec3,
    pub cell: LightCell,
    /// The camera's position in this frame.
    pub eye: Vec3,
    /// How far the camera moved since the last frame, in world units.
    pub step: f32,
}

/// How far from the camera, in tolerances, an earlier place of the light
/// may be while a surface lit from it is drawn in place of its version lit
/// from the current place, which waits for the build budget (see the
/// [module doc](self#while-a-lit-surface-waits)).
pub const STALE_REACH: f32 = 3.0;

/// The most frames over which the rebuilds waiting for one placing of the
/// light are spread (see the [module doc](self#while-a-lit-surface-waits)).
pub const REFRESH_FRAMES: u32 = 8;

impl PlacedLight {
    /// The frames left, this one included, in which a surface lit from
    /// `cell` may still be drawn for this light, if the camera keeps its
    /// last move: `None` where `cell` is another light's or more than
    /// [`STALE_REACH`] tolerances from the camera; otherwise 1 to
    /// [`REFRESH_FRAMES`].
    pub fn stale_frames(&self, cell: &LightCell) -> Option<u32> {
        if cell.light != self.cell.light {
            return None;
        }
        let reach = STALE_REACH * self.light.tolerance();
        let slack = reach - cell.position().distance(self.eye);
        if slack.is_nan() || slack < 0.0 {
            return None;
        }
        // Frames until the camera, going on as it went, is out of reach;
        // this one counts.
        let frames = if self.step > 0.0 {
            (slack / self.step).floor().min(REFRESH_FRAMES as f32) as u32 + 1
        } else {
            REFRESH_FRAMES
        };
        Some(frames.min(REFRESH_FRAMES))
    }
}

/// Where the camera's light stands, frame by frame (see the
/// [module doc](self)): the light, its number, the places it has stood.
#[derive(Clone, Debug, Default)]
pub(crate) struct LightTrail {
    /// The light of the last frame that had one; its number moves on when
    /// the light is another, so that no surface lit by one is taken for
    /// one lit by another.
    light: Option<DynamicLight>,
    number: u32,
    /// The places it has stood, the current one last, at most [`PLACES`].
    places: Vec<LightCell>,
    /// The camera's position in the last frame.
    last_eye: Option<Vec3>,
}

impl LightTrail {
    /// Places `light` (none: no light this frame) for a camera at `eye`.
    pub fn place(&mut self, light: Option<DynamicLight>, eye: Vec3) -> Option<PlacedLight> {
        let moved = self.last_eye.map(|last| eye - last);
        self.last_eye = Some(eye);
        let light = light?;
        if self.light != Some(light) {
            self.light = Some(light);
            self.number = self.number.wrapping_add(1);
            self.places.clear();
        }
        let reach = light.tolerance();
        let near = |c: &LightCell| c.position().distance(eye) <= reach;
        if !self.places.last().is_some_and(near) {
            let back = (self.places.iter().enumerate())
                .filter(|(_, c)| near(c))
                .min_by(|a, b| {
                    let d = |c: &LightCell| c.position().distance_squared(eye);
                    d(a.1).total_cmp(&d(b.1))
                })
                .map(|(i, _)| i);
            let cell = match back {
                Some(i) => self.places.remove(i),
                None => {
                    let ahead = moved
                        .and_then(|m| m.try_normalize())
                        .map_or(Vec3::ZERO, |dir| dir * (LEAD * reach));
                    let snap = |x: f32| (x * PLACE_GRID).round().clamp(-1e9, 1e9) as i32;
                    let to = eye + ahead;
                    LightCell {
                        at: [snap(to.x), snap(to.y), snap(to.z)],
                        light: self.number,
                    }
                }
            };
            if self.places.len() == PLACES {
                self.places.remove(0);
            }
            self.places.push(cell);
        }
        let cell = *self.places.last()?;
        Some(PlacedLight {
            light,
            position: cell.position(),
            cell,
            eye,
            step: moved.map_or(0.0, Vec3::length),
        })
    }

    /// Where the light stood in the last frame it was on.
    pub fn position(&self) -> Option<Vec3> {
        self.places.last().map(LightCell::position)
    }
}

/// What decides a surface's texels at one level, beyond its piece and
/// rectangle (see the [module doc](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(crate) struct SurfaceState {
    /// The texture drawn: an animation's frame (the piece's own texture
    /// when still).
    pub texture: u32,
    /// The scroll's phase: texels of the level, `0..width`, `0..height`.
    pub scroll: (u16, u16),
    /// The dynamic light on it (`None`: not lit).
    pub light: Option<LightCell>,
    /// A warping stage's quantized phases, each a number of its steps
    /// ([`Warp`]); `None`: no warp.
    pub warp: Option<[i32; MAX_PHASES]>,
    /// An `rgbGen wave`'s value in 32nds, `0..=32` (`None`: white).
    pub tint: Option<u8>,
}

impl SurfaceState {
    /// Whether its texels are the piece's still surface's.
    pub fn is_still(&self, animated: bool) -> bool {
        !animated
            && self.scroll == (0, 0)
            && self.light.is_none()
            && self.warp.is_none()
            && self.tint.is_none()
    }
}

/// What changes a piece in one frame, whatever its level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Motion {
    /// The texture drawn (an animation's frame).
    pub texture: TextureId,
    /// Whether `texture` is not the piece's own.
    pub animated: bool,
    /// The scroll's offset in texels of level 0 (`None`: not scrolled).
    pub scroll: Option<(f64, f64)>,
    /// The dynamic light where it reaches the piece.
    pub light: Option<LightCell>,
    /// A warping stage's phases, unquantized (`None`: no warp).
    pub warp: Option<[f64; MAX_PHASES]>,
    /// An `rgbGen wave`'s value, 0..=1 (`None`: white).
    pub tint: Option<f64>,
}

impl Motion {
    /// A piece that does not change.
    pub fn still(piece: &Piece) -> Motion {
        Motion {
            texture: piece.texture,
            animated: false,
            scroll: None,
            light: None,
            warp: None,
            tint: None,
        }
    }

    /// Whether nothing changes the piece: its state is still at every level.
    pub fn is_still(&self) -> bool {
        !self.animated
            && self.scroll.is_none()
            && self.light.is_none()
            && self.warp.is_none()
            && self.tint.is_none()
    }

    /// The state of piece `piece` moving so at `mip` in `scene`: its
    /// phases quantized (see the [module doc](self)).
    pub fn state_in(&self, scene: &Scene, piece: u32, mip: u32) -> SurfaceState {
        let Some(t) = scene.textures.get(self.texture.0 as usize) else {
            return SurfaceState {
                texture: self.texture.0,
                ..SurfaceState::default()
            };
        };
        let mut s = self.state(mip, &t.texture);
        s.warp = self
            .warp
            .and_then(|phases| Some(Warp::of(scene, piece, mip)?.quantize(&phases)));
        s.tint = self.tint.map(warp::quantize_tint);
        s
    }

    /// The state at `mip` (quantized scroll: whole texels of the level,
    /// modulo its size), `texture` being [`Motion::texture`]'s.
    pub fn state(&self, mip: u32, texture: &Texture) -> SurfaceState {
        let scroll = match (self.scroll, texture.level(mip as usize)) {
            (Some((u, v)), Some(level)) => {
                let k = (-f64::from(mip.min(30))).exp2();
                let q = |x: f64, n: u32| -> u16 {
                    let t = (x * k).floor();
                    if t.is_finite() {
                        t.rem_euclid(f64::from(n)) as u16
                    } else {
                        0
                    }
                };
                (q(u, level.width()), q(v, level.height()))
            }
            _ => (0, 0),
        };
        SurfaceState {
            texture: self.texture.0,
            scroll,
            light: self.light,
            ..SurfaceState::default()
        }
    }
}

/// What changes a piece in the frame at `seconds`, with `animate` (the
/// animations and scrolls) and the dynamic light `light`.
pub(crate) fn motion_of(
    scene: &Scene,
    id: u32,
    seconds: f64,
    animate: bool,
    light: Option<&PlacedLight>,
) -> Motion {
    let piece = &scene.pieces[id as usize];
    let mut m = Motion::still(piece);
    if animate && let Some(t) = scene.textures.get(piece.texture.0 as usize) {
        if let Some(a) = &t.animation
            && let Some(&f) = a.frames.get(a.frame_at(seconds))
        {
            m.texture = f;
            m.animated = f != piece.texture;
        }
        if !t.tc_mods.is_empty() {
            // A warping chain holds its scrolls among its phases.
            m.warp = Some(warp::phases_at(&t.tc_mods, seconds));
        } else if t.scroll != [0.0, 0.0] {
            let (w, h) = (t.texture.width(), t.texture.height());
            m.scroll = Some((
                f64::from(t.scroll[0]) * seconds * f64::from(w),
                f64::from(t.scroll[1]) * seconds * f64::from(h),
            ));
        }
        if let Some(w) = &t.rgb_wave {
            m.tint = Some(warp::tint_at(w, seconds));
        }
    }
    if let Some(l) = light
        && reaches(piece, scene.illumination.get(id as usize), l)
    {
        m.light = Some(l.cell);
    }
    m
}

/// World positions of a piece's texel space: `p(u, v) = origin + u·du + v·dv`
/// on its plane (`None` for a degenerate mapping).
#[derive(Clone, Copy, Debug)]
struct TexelToWorld {
    origin: DVec3,
    du: DVec3,
    dv: DVec3,
}

impl TexelToWorld {
    fn of(piece: &Piece) -> Option<TexelToWorld> {
        let d = |v: Vec3| v.as_dvec3();
        let t = &piece.texel_map;
        let rows = DMat3::from_cols(d(t.u_axis), d(t.v_axis), d(piece.plane.normal)).transpose();
        let det = rows.determinant();
        // NaN included: a mapping that is not finite has no inverse either.
        if det.is_nan() || det.abs() <= 1e-12 {
            return None;
        }
        let inv = rows.inverse();
        Some(TexelToWorld {
            origin: inv
                * DVec3::new(
                    -f64::from(t.u_offset),
                    -f64::from(t.v_offset),
                    f64::from(piece.plane.dist),
                ),
            du: inv * DVec3::X,
            dv: inv * DVec3::Y,
        })
    }

    fn at(&self, u: f64, v: f64) -> DVec3 {
        self.origin + self.du * u + self.dv * v
    }
}

/// The grid of a piece's illumination samples: `(width, height, ratio)`.
fn grid(piece: &Piece, base: Option<&IlluminationMap>) -> (u32, u32, u32) {
    match base {
        Some(m) => (m.width(), m.height(), m.ratio()),
        None => {
            let r = surfcache_texels::light::DEFAULT_LIGHT_RATIO;
            let (w, h) = light_grid_size(piece.rect.width, piece.rect.height, r);
            (w, h, r)
        }
    }
}

/// Calls `f(i, j, d)` for each illumination sample of `piece` that may be
/// within the light's radius, `d` its distance to `light`, until `f`
/// returns `false`. A sample plainly beyond the radius (its squared
/// distance past the radius's, with a margin for rounding) is passed over
/// without its square root; `f` still decides the ones at the edge.
fn each_sample(
    piece: &Piece,
    base: Option<&IlluminationMap>,
    light: &PlacedLight,
    mut f: impl FnMut(u32, u32, f64) -> bool,
) {
    let Some(world) = TexelToWorld::of(piece) else {
        return;
    };
    let (w, h, r) = grid(piece, base);
    let at = light.position.as_dvec3();
    let beyond = (f64::from(light.light.radius) * (1.0 + 1e-9)).powi(2);
    for j in 0..h {
        for i in 0..w {
            let u = f64::from(piece.rect.u0) + f64::from(i * r);
            let v = f64::from(piece.rect.v0) + f64::from(j * r);
            let d2 = world.at(u, v).distance_squared(at);
            if d2 <= beyond && !f(i, j, d2.sqrt()) {
                return;
            }
        }
    }
}

/// Whether `light` reaches `piece`: one of its illumination samples is
/// nearer than the radius (the polygon's bounds are tested first).
pub(crate) fn reaches(piece: &Piece, base: Option<&IlluminationMap>, light: &PlacedLight) -> bool {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &p in &piece.polygon {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let nearest = light.position.clamp(lo, hi);
    // The samples lie on the piece's rectangle, a texel or so beyond the
    // polygon: the bounds are widened by a margin before they rule out.
    let margin = 4.0 * surfcache_texels::light::MAX_LIGHT_RATIO as f32 / piece.density.max(1e-3);
    if nearest.distance(light.position) > light.light.radius + margin {
        return false;
    }
    let radius = f64::from(light.light.radius);
    let mut lit = false;
    each_sample(piece, base, light, |_, _, d| {
        lit = d < radius;
        !lit
    });
    lit
}

/// The largest factor the carried light brings a sample to (the article's
/// over-bright range: twice the texture's brightness).
const OVERBRIGHT_TOP: f32 = 2.0;

/// The over-bright clamp of a light factor (see the [module doc](self)):
/// `c` scaled down as a whole where its largest channel passes `top`.
pub(crate) fn clamp_keeping_hue(c: [f32; 3], top: f32) -> [f32; 3] {
    let max = c[0].max(c[1]).max(c[2]);
    if max > top {
        let k = top / max;
        c.map(|x| x * k)
    } else {
        c
    }
}

/// `piece`'s illumination map (`base`, or the identity light without one)
/// with `light` added (see the [module doc](self)).
pub(crate) fn lit_map(
    piece: &Piece,
    base: Option<&IlluminationMap>,
    light: &PlacedLight,
) -> Option<IlluminationMap> {
    let (w, h, ratio) = grid(piece, base);
    let mut samples: Vec<LightSample> = match base {
        Some(m) => m.samples().to_vec(),
        None => vec![LightSample::ONE; w as usize * h as usize],
    };
    let (radius, color) = (f64::from(light.light.radius), light.light.color);
    each_sample(piece, base, light, |i, j, d| {
        if d < radius {
            let s = &mut samples[(j * w + i) as usize];
            let f = s.to_rgb_f32();
            let k = (1.0 - d / radius) as f32;
            let sum = std::array::from_fn(|c| f[c] + color[c] / 255.0 * k);
            let top = f[0].max(f[1]).max(f[2]).max(OVERBRIGHT_TOP);
            let [r, g, b] = clamp_keeping_hue(sum, top);
            *s = LightSample::from_rgb_f32(r, g, b);
        }
        true
    });
    IlluminationMap::with_ratio(ratio, w, h, samples).ok()
}

/// Frames between two sweeps of the records of keys the cache let go.
const SWEEP_FRAMES: u64 = 64;

/// States a piece keeps a number for before it has not used one for this
/// many frames.
const FORGET_FRAMES: u64 = 4096;

/// One piece's numbered states.
#[derive(Clone, Debug, Default)]
struct PieceStates {
    /// `(state, variant, frame last used)`, at most 255.
    slots: Vec<(SurfaceState, u8, u64)>,
    /// The next number to try.
    next: u8,
}

impl PieceStates {
    /// The number of `state`, given one if it has none.
    fn variant(&mut self, state: SurfaceState, now: u64) -> u8 {
        if let Some(s) = self.slots.iter_mut().find(|s| s.0 == state) {
            s.2 = now;
            return s.1;
        }
        let v = self.fresh(state);
        self.slots.push((state, v, now));
        v
    }

    /// The first number from `next` on that `ok` takes, preferring one no
    /// other state holds; a state that held it loses it (it is given
    /// another when it comes back).
    fn find(&mut self, ok: impl Fn(u8) -> bool) -> Option<u8> {
        let mut held = [false; 256];
        for s in &self.slots {
            held[usize::from(s.1)] = true;
        }
        let start = u16::from(self.next.max(1)) - 1;
        let order = || (0..255u16).map(|k| ((start + k) % 255 + 1) as u8);
        let v = order()
            .find(|&v| !held[usize::from(v)] && ok(v))
            .or_else(|| order().find(|&v| ok(v)))?;
        self.slots.retain(|s| s.1 != v);
        self.next = v % 255 + 1;
        Some(v)
    }

    /// A number no state holds, from `next` on; with every number held,
    /// the least recently used state's (never `keep`'s: it has none here).
    fn fresh(&mut self, keep: SurfaceState) -> u8 {
        let mut held = [false; 256];
        for s in &self.slots {
            held[usize::from(s.1)] = true;
        }
        for k in 0..255u16 {
            let v = ((u16::from(self.next.max(1)) - 1 + k) % 255 + 1) as u8;
            if !held[usize::from(v)] {
                self.next = v % 255 + 1;
                return v;
            }
        }
        let (i, _) = self
            .slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.0 != keep)
            .min_by_key(|(_, s)| s.2)
            .expect("255 numbers held by other states");
        self.slots.swap_remove(i).1
    }
}

/// The variants of the pieces that change (see the [module doc](self)),
/// and what each key handed out stands for.
#[derive(Clone, Debug, Default)]
pub(crate) struct Variants {
    // Looked up for every changing surface of every frame, hits included:
    // a fast hash of the small keys, not the default SipHash.
    pieces: FxHashMap<u32, PieceStates>,
    /// The state each key handed out (variant ≠ 0) was for.
    issued: FxHashMap<SurfaceKey, SurfaceState>,
    /// The state each surface (its still key) was last built in, for the
    /// surfaces that have changed at least once.
    built: FxHashMap<SurfaceKey, SurfaceState>,
    frame: u64,
}

impl Variants {
    /// The key of `rect` of `piece` at `mip` in `state` (`still`: the
    /// piece's still state), or `None` where no key can name it (out of a
    /// key's range, or no number free of a stale version in `cache`).
    pub fn key(
        &mut self,
        cache: &SurfaceCache<SurfaceKey, Rgb565>,
        piece: u32,
        mip: u32,
        rect: SurfaceRect,
        state: SurfaceState,
        still: bool,
    ) -> Option<SurfaceKey> {
        if still {
            return SurfaceKey::new(piece, mip, rect);
        }
        let now = self.frame;
        let states = self.pieces.entry(piece).or_default();
        let (issued, held) = (&self.issued, |k: &SurfaceKey| cache.peek(k).is_some());
        // A key may be handed out for `state` if it stands for it, or if
        // the cache holds no version of it (the invariant of the module doc).
        let free = |v: u8| -> Option<SurfaceKey> {
            let k = SurfaceKey::with_variant(piece, mip, rect, v)?;
            match issued.get(&k) {
                Some(s) if *s != state && held(&k) => None,
                _ => Some(k),
            }
        };
        let v = states.variant(state, now);
        let k = match free(v) {
            Some(k) => k,
            // Its number is taken in the cache by another state's texels:
            // another number, one that is free.
            None => {
                states.slots.retain(|s| s.0 != state);
                let v = states.find(|v| free(v).is_some())?;
                states.slots.push((state, v, now));
                free(v)?
            }
        };
        self.issued.insert(k, state);
        Some(k)
    }

    /// A version of `rect` of `piece` at `mip` that `cache` holds, in
    /// `state` but lit from an earlier place of `light` that may still be
    /// drawn while `state`'s own version waits
    /// ([`PlacedLight::stale_frames`]): its key and the frames it may still
    /// be drawn, of the nearest such place (the most frames). `None` for a
    /// state the light does not reach.
    pub fn stale(
        &self,
        cache: &SurfaceCache<SurfaceKey, Rgb565>,
        piece: u32,
        mip: u32,
        rect: SurfaceRect,
        state: SurfaceState,
        light: &PlacedLight,
    ) -> Option<(SurfaceKey, u32)> {
        state.light?;
        let states = self.pieces.get(&piece)?;
        let candidates = states.slots.iter().filter_map(|&(s, v, _)| {
            let cell = s.light?;
            let relit = SurfaceState {
                light: state.light,
                ..s
            };
            if s == state || relit != state {
                return None;
            }
            let frames = light.stale_frames(&cell)?;
            let k = SurfaceKey::with_variant(piece, mip, rect, v)?;
            // The invariant of the module doc: a key the cache holds has
            // the texels of the state recorded for it.
            (self.issued.get(&k) == Some(&s) && cache.peek(&k).is_some()).then_some((k, frames))
        });
        candidates.max_by_key(|&(_, frames)| frames)
    }

    /// Whether a miss of `key` in `state` is a surface rebuilt because it
    /// changed: the same piece, level and rectangle was cached before in
    /// another state (it is, still, in `cache`; or it was built last in
    /// another state), not a new surface.
    pub fn changed(
        &self,
        cache: &SurfaceCache<SurfaceKey, Rgb565>,
        key: SurfaceKey,
        state: SurfaceState,
        still: bool,
    ) -> bool {
        let base = key.still();
        match self.built.get(&base) {
            Some(s) => *s != state,
            None => !still && cache.peek(&base).is_some(),
        }
    }

    /// A miss of `key` in `state` was placed: remembers the state it is
    /// built in (for the surfaces that change; a still surface only once
    /// it has changed).
    pub fn built(&mut self, key: SurfaceKey, state: SurfaceState, still: bool) {
        let base = key.still();
        if !still {
            self.built.insert(base, state);
        } else if let Some(s) = self.built.get_mut(&base) {
            *s = state;
        }
    }

    /// The end of a frame: now and then, forgets the keys `cache` no
    /// longer holds and the states not used for long.
    pub fn end_frame(&mut self, cache: &SurfaceCache<SurfaceKey, Rgb565>) {
        self.frame += 1;
        if self.frame.is_multiple_of(SWEEP_FRAMES) {
            self.issued.retain(|k, _| cache.peek(k).is_some());
            let now = self.frame;
            self.pieces.retain(|_, p| {
                p.slots.retain(|s| now - s.2 < FORGET_FRAMES);
                !p.slots.is_empty()
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;
    use surfcache::CacheConfig;

    fn state(texture: u32) -> SurfaceState {
        SurfaceState {
            texture,
            ..SurfaceState::default()
        }
    }

    const RECT: SurfaceRect = SurfaceRect {
        x: 0,
        y: 0,
        width: 8,
        height: 8,
    };

    #[test]
    fn a_state_keeps_its_number_and_a_still_key_is_the_old_key() {
        let cache =
            SurfaceCache::<SurfaceKey, Rgb565>::new(CacheConfig::with_budget(1 << 20)).unwrap();
        let mut v = Variants::default();
        let still = v.key(&cache, 3, 1, RECT, state(0), true).unwrap();
        assert_eq!(still, SurfaceKey::new(3, 1, RECT).unwrap());
        let a = v.key(&cache, 3, 1, RECT, state(7), false).unwrap();
        let b = v.key(&cache, 3, 1, RECT, state(8), false).unwrap();
        assert_ne!(a, b);
        assert_ne!(a.variant(), 0);
        assert_eq!(v.key(&cache, 3, 1, RECT, state(7), false), Some(a));
        assert_eq!(a.still(), still);
    }

    /// 255 numbers and a thousand states: a key handed out for a state is
    /// never one the cache holds for another.
    #[test]
    fn a_reused_number_never_hits_a_stale_version() {
        let mut cache =
            SurfaceCache::<SurfaceKey, Rgb565>::new(CacheConfig::with_budget(8 << 20)).unwrap();
        let mut v = Variants::default();
        let mut holds: HashMap<SurfaceKey, SurfaceState> = HashMap::new();
        let (mut hits, mut uncached) = (0, 0);
        for frame in 0..1000i32 {
            cache.begin_frame();
            // A light that moves every frame, and comes back now and then.
            let s = SurfaceState {
                light: Some(LightCell {
                    at: [frame % 300 - (frame / 300) * 7, 0, 0],
                    light: 0,
                }),
                ..state(0)
            };
            let Some(k) = v.key(&cache, 0, 0, RECT, s, false) else {
                // Every number is held by a stale version: drawn uncached.
                uncached += 1;
                continue;
            };
            if cache.get(&k).is_some() {
                assert_eq!(holds[&k], s, "frame {frame}: a stale version was hit");
                hits += 1;
            } else {
                cache.place(k, 8, 8).unwrap();
                holds.insert(k, s);
            }
            v.end_frame(&cache);
        }
        assert!(
            uncached > 0,
            "the numbers ran out in a cache that evicts nothing"
        );
        let _ = hits;
    }

    #[test]
    fn builds_of_a_changed_surface_are_told_from_new_ones() {
        let mut cache =
            SurfaceCache::<SurfaceKey, Rgb565>::new(CacheConfig::with_budget(1 << 20)).unwrap();
        let mut v = Variants::default();
        let k = SurfaceKey::new(1, 0, RECT).unwrap();
        let a = SurfaceKey::with_variant(1, 0, RECT, 1).unwrap();
        let build = |v: &mut Variants, c: &mut SurfaceCache<_, _>, k, s, still| {
            let changed = v.changed(c, k, s, still);
            c.place(k, 8, 8).unwrap();
            v.built(k, s, still);
            changed
        };
        assert!(
            !v.changed(&cache, a, state(5), false),
            "nothing cached yet: new"
        );
        assert!(
            !build(&mut v, &mut cache, k, state(0), true),
            "a new surface"
        );
        assert!(
            build(&mut v, &mut cache, a, state(5), false),
            "the still one is cached"
        );
        let b = SurfaceKey::with_variant(1, 0, RECT, 2).unwrap();
        assert!(
            build(&mut v, &mut cache, b, state(6), false),
            "built again in another state"
        );
        let other = SurfaceKey::new(2, 0, RECT).unwrap();
        assert!(
            !build(&mut v, &mut cache, other, state(0), true),
            "another surface"
        );
        assert!(
            v.changed(&cache, k, state(0), true),
            "the still one again, after a change"
        );
    }

    #[test]
    fn light_is_clamped_keeping_its_hue() {
        assert_eq!(clamp_keeping_hue([0.5, 0.25, 0.0], 1.0), [0.5, 0.25, 0.0]);
        let c = clamp_keeping_hue([2.0, 1.0, 0.5], 1.0);
        assert_eq!(c, [1.0, 0.5, 0.25]);
        assert!(DynamicLight::new([255.0, 0.0, 0.0], -1.0).is_err());
        assert!(DynamicLight::new([256.0, 0.0, 0.0], 1.0).is_err());
        assert!(DynamicLight::new([255.0, 0.0, 0.0], f32::NAN).is_err());
        assert!(DynamicLight::new([255.0, 10.0, 0.0], 100.0).is_ok());
    }

    #[test]
    fn the_tolerance_is_the_move_of_one_light_step() {
        let warm = DynamicLight::new([255.0, 220.0, 180.0], 300.0).unwrap();
        // Green's step (1/30) at 220: 300 / 30 · 255 / 220.
        assert!((warm.tolerance() - 300.0 / 30.0 * 255.0 / 220.0).abs() < 1e-3);
        let red = DynamicLight::new([255.0, 0.0, 0.0], 300.0).unwrap();
        assert!((red.tolerance() - 20.0).abs() < 1e-3);
        let black = DynamicLight::new([0.0, 0.0, 0.0], 50.0).unwrap();
        assert_eq!(black.tolerance(), 50.0);
    }

    /// A light placed anywhere within its tolerance of the camera gives
    /// every sample of every piece it reaches within one step of the light
    /// exactly at the camera; one placed within [`STALE_REACH`]
    /// tolerances, within that many steps.
    #[test]
    fn a_placed_light_is_within_its_steps_of_the_exact_one() {
        let (scene, path) = surfcache_world::builtin_scene(&Default::default());
        let light = DynamicLight::new([255.0, 220.0, 180.0], 120.0).unwrap();
        let exact = |at: Vec3| PlacedLight {
            light,
            position: at,
            cell: LightCell {
                at: [0; 3],
                light: 0,
            },
            eye: at,
            step: 0.0,
        };
        let eye = path.sample(2.0).position;
        let t = light.tolerance();
        for (reach, steps) in [(1.0, 1), (STALE_REACH, STALE_REACH as u16)] {
            let (mut compared, mut differ) = (0, 0);
            for dir in [
                Vec3::X,
                Vec3::Y,
                Vec3::Z,
                Vec3::new(1.0, -1.0, 1.0).normalize(),
            ] {
                let (at, moved) = (exact(eye), exact(eye + dir * t * reach));
                for (id, piece) in scene.pieces.iter().enumerate() {
                    let base = scene.illumination.get(id);
                    if !reaches(piece, base, &at) && !reaches(piece, base, &moved) {
                        continue;
                    }
                    let (Some(a), Some(b)) =
                        (lit_map(piece, base, &at), lit_map(piece, base, &moved))
                    else {
                        continue;
                    };
                    for (x, y) in a.samples().iter().zip(b.samples()) {
                        let near = |p: u16, q: u16| p.abs_diff(q) <= steps;
                        assert!(
                            near(x.r5(), y.r5()) && near(x.g6(), y.g6()) && near(x.b5(), y.b5()),
                            "piece {id}, {reach} tolerances: {x:?} against {y:?}"
                        );
                        compared += 1;
                        differ += usize::from(x.g6().abs_diff(y.g6()) == steps);
                    }
                }
            }
            assert!(
                compared > 1000 && differ > 0,
                "{compared} samples, {differ} moved by {steps} steps"
            );
        }
    }

    /// A place's version may be drawn while the camera, going on as it
    /// went, stays within reach of it: the frames counted so, for this
    /// light only.
    #[test]
    fn an_earlier_place_counts_the_frames_it_stays_in_reach() {
        let light = DynamicLight::new([255.0, 255.0, 255.0], 300.0).unwrap();
        let t = light.tolerance();
        let cell = |x: f32, light: u32| LightCell {
            at: [(x * PLACE_GRID) as i32, 0, 0],
            light,
        };
        let now = |eye: f32, step: f32| PlacedLight {
            light,
            position: Vec3::new(eye, 0.0, 0.0),
            cell: cell(eye, 1),
            eye: Vec3::new(eye, 0.0, 0.0),
            step,
        };
        // 2.5 tolerances left at 1 tolerance a frame: this frame and 2 more.
        let reach = STALE_REACH * t;
        assert_eq!(now(reach - 2.5 * t, t).stale_frames(&cell(0.0, 1)), Some(3));
        assert_eq!(now(reach, t).stale_frames(&cell(0.0, 1)), Some(1));
        assert_eq!(now(reach + 0.5, t).stale_frames(&cell(0.0, 1)), None);
        assert_eq!(now(t, t).stale_frames(&cell(0.0, 2)), None, "another light");
        // A camera standing still: the most frames.
        assert_eq!(
            now(t, 0.0).stale_frames(&cell(0.0, 1)),
            Some(REFRESH_FRAMES)
        );
        assert_eq!(
            now(t, 1e-3).stale_frames(&cell(0.0, 1)),
            Some(REFRESH_FRAMES)
        );
    }

    #[test]
    fn the_light_stays_until_the_camera_leaves_its_tolerance_and_comes_back() {
        let light = DynamicLight::new([255.0, 255.0, 255.0], 300.0).unwrap();
        let t = light.tolerance();
        let mut trail = LightTrail::default();
        let first = trail.place(Some(light), Vec3::ZERO).unwrap();
        assert_eq!(first.position, Vec3::ZERO, "no motion yet: at the camera");
        let mut eye = Vec3::ZERO;
        let mut places = vec![first.cell];
        for _ in 0..100 {
            eye.x += 1.0;
            let p = trail.place(Some(light), eye).unwrap();
            assert!(p.position.distance(eye) <= t, "within the tolerance");
            if p.cell != *places.last().unwrap() {
                // Placed again: ahead of the camera along its move.
                assert!((p.position.x - (eye.x + LEAD * t)).abs() <= 1.0 / PLACE_GRID);
                places.push(p.cell);
            }
        }
        // 100 units at a place every (1 + LEAD) tolerances or so.
        let expected = 100.0 / ((1.0 + LEAD) * t);
        assert!(
            (places.len() as f32 - expected).abs() <= 2.0,
            "{} places",
            places.len()
        );
        // Back at the start: the first place again.
        let back = trail.place(Some(light), Vec3::ZERO).unwrap();
        assert_eq!(back.cell, first.cell);
        // Another light: another number, placed anew.
        let other = DynamicLight::new([255.0, 0.0, 0.0], 300.0).unwrap();
        let p = trail.place(Some(other), Vec3::ZERO).unwrap();
        assert_ne!(p.cell.light, first.cell.light);
        assert_eq!(trail.place(None, Vec3::ZERO), None);
    }
}
