//! Building a frame's surfaces: the mip level of each visible piece, its
//! request to the cache, the fallback when the cache says no, and blending
//! the misses in parallel.
//!
//! # Mip level
//!
//! From the depth `z` of the piece's nearest *visible* point (the largest
//! `1/z` among its pixels in the id pass), its texel density `ρ` (texels per
//! world unit at mip 0), the frame width `W`, the horizontal field of view
//! `fov` and the pixel aspect `a`, a pixel covers
//!
//! ```text
//! ratio = ρ · 2 · z · tan(fov / 2) / W · max(1, 1/a)
//! ```
//!
//! texels of mip 0 along its longer side, and the level is
//! `floor(log2(ratio) + bias)`, clamped to the texture's levels
//! ([`surfcache_texels::select_mip`]). Every visible pixel of the piece then
//! gets at least one texel.
//!
//! # The surface at a level
//!
//! A piece covers the rectangle `[u0, u0 + w) × [v0, v0 + h)` of texel space
//! at mip 0. At level `m` its surface is the smallest whole-texel rectangle
//! holding it, `[⌊u0 / 2^m⌋, ⌈(u0 + w) / 2^m⌉)` (likewise in `v`): at most
//! 256 × 256, and only what the piece covers. The illumination map starts
//! at `u0 / 2^m`, which may be a fraction of a texel right of the surface's
//! first column; the light is registered to that column (an offset of less
//! than one texel at level `m`, where a light sample spans `4 / 2^m` texels).
//!
//! # Requests and fallback
//!
//! Requests go in piece order, one lookup each, and a placement on a miss,
//! exactly the replay loop of `surfcache replay`, so a trace of them
//! replays to the same hits, misses and rejects. All misses are placed
//! before any is blended; then the pages that received surfaces are filled
//! in parallel through [`surfcache::SurfaceCache::pages_mut`], one task per
//! page, with no `unsafe`.
//!
//! When placement fails ([`surfcache::InsertError::NoRoom`]: everything that
//! could make room is in use this frame), the piece asks for the next
//! coarser level (each attempt is a request and, if refused, a reject),
//! while [`Fallback::Coarser`] allows. A piece refused at every level it may
//! try is blended *directly*: into a buffer of the frame, outside the cache,
//! and drawn from there. Either way it is drawn, never a hole; the counts are
//! in [`crate::FrameStats`] (`coarser`, `direct`).
//!
//! # Rotated slots
//!
//! With [`surfcache::CacheConfig::rotate`] the cache may store a surface
//! with `u` and `v` swapped ([`surfcache::Placement::rotated`]): texel
//! `(u, v)` at stored column `v`, row `u`. Such a miss is blended as it is
//! (along its long rows, where the blend is fastest) into a scratch buffer
//! of its page's task and written into the slot transposed. The rasterizer
//! reads it with its two texture-coordinate forms and sizes swapped, set up
//! once per polygon, so no pixel loop asks which kind of slot it reads.
//!
//! # Placements held during a frame
//!
//! A placement may change when the cache places another surface: in-page
//! compaction ([`surfcache::CacheConfig::move_budget`]) moves surfaces,
//! copying their texels, and eviction (re-division's included) throws them
//! out. Neither touches a surface used in the current frame, and every
//! placement this module hands on is of a surface used in it (a hit stamps
//! it, a placement is new), so it stays where it is until the frame is
//! drawn. A level only peeked at (the coarser
//! level a deferred surface may be drawn from) is looked up again, with a
//! stamp, when it is chosen.
//!
//! # Within a build budget
//!
//! With a [`crate::BuildBudget`] other than `Unlimited`, every visible piece
//! is looked up at its exact level first, and the misses are then built in
//! the order and within the budget of [`crate::budget`]; the others are
//! drawn from a coarser level (cached, or a stand-in blended now) and built
//! in a later frame. A lit miss whose version lit from an earlier place of
//! the dynamic light is cached is instead drawn from that version at its
//! exact level, and rebuilt at a rate of its own ([`crate::change`], "While
//! a lit surface waits"). The requests are then no longer the replay loop's
//! (a deferred miss is looked up and not placed).

use rayon::prelude::*;
use surfcache::{Placement, SurfaceCache};
use surfcache_texels::{BlendRequest, IlluminationMap, Rgb565, blend, blend_texels};
use surfcache_world::{Scene, TexelRect};

use crate::budget::{Deferrals, FrameBudget, Miss};
use crate::change::{
    Motion, PlacedLight, REFRESH_FRAMES, SurfaceState, Variants, built_apart, lit_map, stage_texels,
};
use crate::key::{MAX_MIPS, SurfaceKey};

/// What a renderer does when the cache refuses a surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fallback {
    /// Ask again up to this many levels coarser (each a request), then
    /// blend the piece uncached. Default value: `Coarser(2)`.
    Coarser(u32),
    /// Blend the piece uncached at once.
    Direct,
}

impl Default for Fallback {
    fn default() -> Self {
        Fallback::Coarser(2)
    }
}

/// A rectangle of a piece's surface at one level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelRect {
    /// Texture column of the piece's whole rectangle's first texel at this level.
    pub su: i32,
    /// Texture row of the piece's whole rectangle's first texel at this level.
    pub sv: i32,
    /// Left column of this rectangle inside the piece's (0 for the whole).
    pub x: u16,
    /// Top row of this rectangle inside the piece's (0 for the whole).
    pub y: u16,
    /// Width, `1..=256`.
    pub width: u16,
    /// Height, `1..=256`.
    pub height: u16,
}

/// Bounds in texel space at mip 0 of the part of a piece inside the view
/// frustum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvBounds {
    /// Smallest `u`.
    pub u0: f64,
    /// Smallest `v`.
    pub v0: f64,
    /// Largest `u`.
    pub u1: f64,
    /// Largest `v`.
    pub v1: f64,
}

/// The part of a piece's surface at `mip` that holds `seen` (the texels of
/// the piece inside the view frustum), widened outwards to whole blocks of
/// `block` texels counted from the piece's corner, so that it changes only
/// when the view crosses a block edge. `block == 0` gives the whole
/// rectangle ([`rect_at_mip`]).
pub fn visible_part(rect: &TexelRect, mip: u32, seen: &UvBounds, block: u16) -> LevelRect {
    let full = rect_at_mip(rect, mip);
    if block == 0 {
        return full;
    }
    let scale = (-f64::from(mip.min(30))).exp2();
    let bk = f64::from(block);
    let axis = |lo: f64, hi: f64, origin: i32, size: u16| -> (u16, u16) {
        let size_f = f64::from(size);
        let a = ((lo * scale).floor() - f64::from(origin)) / bk;
        let b = ((hi * scale).ceil() - f64::from(origin)) / bk;
        if !(a.is_finite() && b.is_finite()) {
            return (0, size);
        }
        let a = (a.floor() * bk).clamp(0.0, size_f - 1.0);
        let b = (b.ceil() * bk).clamp(a + 1.0, size_f);
        (a as u16, (b - a) as u16)
    };
    let (x, width) = axis(seen.u0, seen.u1, full.su, full.width);
    let (y, height) = axis(seen.v0, seen.v1, full.sv, full.height);
    LevelRect {
        x,
        y,
        width,
        height,
        ..full
    }
}

/// The surface of a piece covering `rect` at mip 0, at level `mip`
/// (formula in the [module doc](self)).
pub fn rect_at_mip(rect: &TexelRect, mip: u32) -> LevelRect {
    let m = mip.min(30);
    let lo = |a: i32| i64::from(a) >> m;
    let hi = |a: i32, n: u32| -((-(i64::from(a) + i64::from(n))) >> m);
    let su = lo(rect.u0);
    let sv = lo(rect.v0);
    let w = (hi(rect.u0, rect.width) - su).clamp(1, 256) as u16;
    let h = (hi(rect.v0, rect.height) - sv).clamp(1, 256) as u16;
    LevelRect {
        su: su as i32,
        sv: sv as i32,
        x: 0,
        y: 0,
        width: w,
        height: h,
    }
}

/// One request of a frame, as the trace records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SurfaceRequest {
    /// The surface.
    pub key: SurfaceKey,
    /// Width in texels.
    pub width: u16,
    /// Height in texels.
    pub height: u16,
}

/// A surface to blend: where from, where to.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Job {
    pub piece: u32,
    pub mip: u32,
    pub rect: LevelRect,
    /// What its texels are made from: the texture (an animation's frame),
    /// the scroll's phase, the dynamic light ([`crate::change`]).
    pub state: SurfaceState,
    /// Cache placement (for a miss), unused for a direct surface.
    pub placement: Placement,
}

/// How one visible piece will be drawn.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Decision {
    /// From this cache placement (a hit or a miss being built).
    Cached {
        mip: u32,
        rect: LevelRect,
        placement: Placement,
    },
    /// From the frame's direct buffer: job `index` of the direct list.
    Direct {
        mip: u32,
        rect: LevelRect,
        index: usize,
    },
}

impl Decision {
    /// The level it is drawn at.
    pub fn mip(&self) -> u32 {
        match *self {
            Decision::Cached { mip, .. } | Decision::Direct { mip, .. } => mip,
        }
    }
}

/// Counters of the request loop.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct RequestCounts {
    pub requests: u64,
    pub hits: u64,
    pub misses: u64,
    pub rejects: u64,
    pub direct: u64,
    pub texels_built: u64,
    pub texels_direct: u64,
    pub deferred: u64,
    pub texels_deferred: u64,
    /// Misses of surfaces built before in another state: rebuilt because
    /// they changed.
    pub changed: u64,
    /// Of the deferred misses, lit surfaces drawn lit from an earlier place
    /// of the light while they wait ([`crate::change`]).
    pub stale: u64,
}

/// Texels of a level rectangle.
fn area(r: &LevelRect) -> u64 {
    u64::from(r.width) * u64::from(r.height)
}

/// How a frame names its surfaces: each piece's [`Motion`] at a level is a
/// state, and each state of a piece that changes a variant of its key
/// ([`crate::change`]).
pub(crate) struct Keys<'a> {
    pub scene: &'a Scene,
    pub variants: &'a mut Variants,
    /// The frame's dynamic light: a lit surface waiting for its build may
    /// be drawn lit from one of its earlier places.
    pub light: Option<PlacedLight>,
}

impl Keys<'_> {
    /// The key of piece `piece`'s surface `r` at level `mip`, moving as
    /// `motion`, and its state (`None` past what a key can name).
    fn key_of(
        &mut self,
        cache: &SurfaceCache<SurfaceKey, Rgb565>,
        piece: u32,
        motion: &Motion,
        mip: u32,
        r: &LevelRect,
    ) -> Option<(SurfaceKey, SurfaceState)> {
        let state = motion.state_in(self.scene, piece, mip);
        let rect = crate::key::SurfaceRect {
            x: r.x,
            y: r.y,
            width: r.width,
            height: r.height,
        };
        // A moving piece's state may be its still one at a level (a scroll
        // at a whole turn, or below a texel of a coarse level): its texels
        // are the still surface's, and so is its key.
        let still = state.is_still(motion.animated);
        let key = self.variants.key(cache, piece, mip, rect, state, still)?;
        Some((key, state))
    }
}

/// A visible piece's wish for this frame: its surface at its exact level.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Wanted<'a> {
    /// Its polygon's index in the frame: where its decision goes.
    pub at: usize,
    pub piece: u32,
    /// What changes it this frame.
    pub motion: Motion,
    pub rect: &'a TexelRect,
    pub seen: UvBounds,
    /// The level its pixels ask for.
    pub mip: u32,
    /// Levels of its texture.
    pub levels: u32,
    /// Pixels it owns on screen.
    pub coverage: u64,
}

impl Wanted<'_> {
    /// Its coarsest level: its texture's last, within what a key can name.
    pub fn last_level(&self) -> u32 {
        self.levels.clamp(1, MAX_MIPS) - 1
    }

    /// Its exact level: the one its pixels ask for, within its levels.
    pub fn exact(&self) -> u32 {
        self.mip.min(self.last_level())
    }
}

/// Levels coarser than the exact one at which a deferred surface with
/// nothing cached is blended to stand in for it (1/16 of its texels).
pub const STAND_IN_LEVELS: u32 = 2;

/// What a frame's requests leave behind: the misses to blend into the
/// cache, the surfaces to blend outside it, the requests in order (what
/// `surfcache trace` writes) and their counts. The renderer keeps one from
/// frame to frame, so that its lists are cleared, not reallocated.
#[derive(Debug, Default)]
pub(crate) struct Requested {
    /// Misses placed in the cache, to blend into their slots.
    pub jobs: Vec<Job>,
    /// Surfaces to blend outside the cache; a [`Decision::Direct`]'s
    /// `index` is its place here.
    pub direct: Vec<Job>,
    /// The requests, in order.
    pub trace: Vec<SurfaceRequest>,
    pub counts: RequestCounts,
    /// [`Requests::within_budget`]'s misses, in its order.
    misses: Vec<Miss<usize>>,
    /// [`Requests::within_budget`]'s finest coarser level cached of each
    /// wanted surface (`None`: a hit, or a miss with none cached).
    coarser: Vec<Option<u32>>,
    /// [`Requests::within_budget`]'s lit misses that a version lit from an
    /// earlier place of the light may stand in for, in its order.
    refresh: Vec<Miss<usize>>,
    /// Of each wanted surface, that version's key (`None`: none).
    stale: Vec<Option<SurfaceKey>>,
}

impl Requested {
    /// Empties the lists (keeping their memory) and the counts, for a new
    /// frame.
    pub fn clear(&mut self) {
        self.jobs.clear();
        self.direct.clear();
        self.trace.clear();
        self.counts = RequestCounts::default();
        self.misses.clear();
        self.coarser.clear();
        self.refresh.clear();
        self.stale.clear();
    }

    /// Schedules `w`'s surface at level `mip` for blending outside the
    /// cache.
    pub fn direct(&mut self, scene: &Scene, w: &Wanted<'_>, mip: u32, block: u16) -> Decision {
        let state = w.motion.state_in(scene, w.piece, mip);
        let r = visible_part(w.rect, mip, &w.seen, block);
        self.counts.direct += 1;
        self.counts.texels_direct += area(&r);
        self.direct.push(Job {
            piece: w.piece,
            mip,
            rect: r,
            state,
            placement: Placement {
                page: 0,
                x: 0,
                y: 0,
                width: r.width,
                height: r.height,
                rotated: false,
            },
        });
        Decision::Direct {
            mip,
            rect: r,
            index: self.direct.len() - 1,
        }
    }

    /// One request for `key` (level `mip`, rectangle `r`): counted and
    /// traced, and the cached surface if it is a hit.
    fn look_up(
        &mut self,
        cache: &mut SurfaceCache<SurfaceKey, Rgb565>,
        key: SurfaceKey,
        mip: u32,
        r: LevelRect,
    ) -> Option<Decision> {
        self.count_request(key, &r);
        let s = cache.get(&key)?;
        self.counts.hits += 1;
        Some(Decision::Cached {
            mip,
            rect: r,
            placement: s.placement,
        })
    }

    /// Counts and traces one request for `key`, rectangle `r`.
    fn count_request(&mut self, key: SurfaceKey, r: &LevelRect) {
        self.counts.requests += 1;
        self.trace.push(SurfaceRequest {
            key,
            width: r.width,
            height: r.height,
        });
    }

    /// Texels blended so far, into the cache and outside it.
    fn blended(&self) -> u64 {
        self.counts.texels_built + self.counts.texels_direct
    }
}

/// Whether a request's first level is still to be looked up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum First {
    /// Look it up, as every level after it.
    LookUp,
    /// Looked up already, and missed: placed at once.
    Missed,
}

/// What looking a wanted surface up at its exact level found.
enum Exact {
    /// How it is drawn: a hit, or (when no key can name it) blended
    /// outside the cache.
    Decided(Decision),
    /// A miss of `texels` texels. `coarser` is its finest coarser level
    /// cached, `fallback` the texels that drawing it coarser blends,
    /// `stale` a cached version lit from an earlier place of the light that
    /// may be drawn instead, and for how many frames
    /// ([`crate::change::PlacedLight::stale_frames`]).
    Missed {
        texels: u64,
        coarser: Option<u32>,
        fallback: u64,
        stale: Option<(SurfaceKey, u32)>,
    },
}

/// A frame's requests to its cache: the cache, how surfaces are named and
/// cut ([`visible_part`]), what a refused surface falls back to, and where
/// the requests' results go.
pub(crate) struct Requests<'f> {
    pub cache: &'f mut SurfaceCache<SurfaceKey, Rgb565>,
    pub keys: Keys<'f>,
    /// Blocks of a surface's visible part ([`crate::RenderOptions::visible_block`]).
    pub block: u16,
    pub fallback: Fallback,
    pub out: &'f mut Requested,
}

impl Requests<'_> {
    /// Asks the cache for `w`'s surface at its exact level, falling back as
    /// `fallback` says; misses go to the jobs, uncached surfaces to the
    /// direct list.
    pub fn request(&mut self, w: &Wanted<'_>) -> Decision {
        self.request_from(w, w.mip, First::LookUp)
    }

    /// Asks the cache for every wanted surface within a build budget of
    /// `budget` texels ([`crate::budget`]): all exact lookups first
    /// (pinning the frame's hits), then the misses in [`FrameBudget`]'s
    /// order, built while it admits them; the others are drawn from the
    /// finest coarser level cached, or from a stand-in blended
    /// [`STAND_IN_LEVELS`] coarser. With a `deadline`, the budget rises
    /// where the misses waiting need it ([`FrameBudget::with_deadline`]).
    /// The lit misses with a version lit from an earlier place of the light
    /// are decided apart, first ([`Requests::refresh`]). Decides every
    /// wanted surface `w` into `decisions[w.at]` and returns the frame's
    /// budget, the two together.
    pub fn within_budget(
        &mut self,
        wanted: &[Wanted<'_>],
        budget: u64,
        deadline: Option<u32>,
        ages: &Deferrals<u32>,
        decisions: &mut [Option<Decision>],
    ) -> u64 {
        self.out.misses.clear();
        self.out.coarser.clear();
        self.out.refresh.clear();
        self.out.stale.clear();
        for (i, w) in wanted.iter().enumerate() {
            match self.look_up_exact(w) {
                Exact::Decided(d) => {
                    decisions[w.at] = Some(d);
                    self.out.coarser.push(None);
                    self.out.stale.push(None);
                }
                Exact::Missed {
                    texels,
                    coarser,
                    fallback,
                    stale,
                } => {
                    self.out.coarser.push(coarser);
                    self.out.stale.push(stale.map(|(k, _)| k));
                    let miss = Miss {
                        tag: i,
                        texels,
                        coverage: w.coverage,
                        age: ages.age(w.piece),
                        fallback,
                    };
                    match stale {
                        // Its frames left as an age against the refresh's
                        // deadline: the fewer, the sooner.
                        Some((_, frames)) => self.out.refresh.push(Miss {
                            age: REFRESH_FRAMES - frames,
                            fallback: 0,
                            ..miss
                        }),
                        None => self.out.misses.push(miss),
                    }
                }
            }
        }
        let refreshed = self.refresh(wanted, decisions);
        let mut spend = match deadline {
            Some(d) => FrameBudget::with_deadline(budget, d, &mut self.out.misses),
            None => FrameBudget::new(budget, &mut self.out.misses),
        };
        for k in 0..self.out.misses.len() {
            let m = self.out.misses[k];
            let w = &wanted[m.tag];
            let before = self.out.blended();
            if spend.admits(&m) {
                decisions[w.at] = Some(self.request_from(w, w.mip, First::Missed));
                spend.spend(&m, self.out.blended() - before);
            } else {
                decisions[w.at] = Some(self.defer(w, m.texels, self.out.coarser[m.tag]));
                spend.defer(&m, self.out.blended() - before);
            }
        }
        spend.budget().saturating_add(refreshed)
    }

    /// The lit misses that a version lit from an earlier place may stand
    /// in for: built at the least rate that rebuilds each before that
    /// version is out of reach ([`FrameBudget::with_deadline`], the frames
    /// left as deadlines), soonest out of reach first, then by coverage;
    /// the others drawn from that version. Returns the texels this allowed.
    fn refresh(&mut self, wanted: &[Wanted<'_>], decisions: &mut [Option<Decision>]) -> u64 {
        let mut spend = FrameBudget::with_deadline(0, REFRESH_FRAMES - 1, &mut self.out.refresh);
        for k in 0..self.out.refresh.len() {
            let m = self.out.refresh[k];
            let w = &wanted[m.tag];
            let before = self.out.blended();
            let stale = self.out.stale[m.tag];
            let d = match stale {
                Some(key) if !spend.admits(&m) => self.draw_stale(w, key, m.texels),
                _ => None,
            };
            decisions[w.at] = Some(match d {
                Some(d) => d,
                None => self.request_from(w, w.mip, First::Missed),
            });
            spend.spend(&m, self.out.blended() - before);
        }
        spend.budget()
    }

    /// Draws `w`'s surface at its exact level from `key`, its version lit
    /// from an earlier place, while the version of this frame's place
    /// waits (a deferred miss of `texels`); `None` if a build of this frame
    /// has evicted it since it was found.
    fn draw_stale(&mut self, w: &Wanted<'_>, key: SurfaceKey, texels: u64) -> Option<Decision> {
        let r = visible_part(w.rect, w.exact(), &w.seen, self.block);
        let placement = self.cache.get(&key)?.placement;
        self.out.count_request(key, &r);
        let n = &mut self.out.counts;
        n.hits += 1;
        n.deferred += 1;
        n.texels_deferred += texels;
        n.stale += 1;
        Some(Decision::Cached {
            mip: w.exact(),
            rect: r,
            placement,
        })
    }

    /// The first request of a wanted surface within a budget: at its exact
    /// level, and on a miss, what the budget weighs.
    fn look_up_exact(&mut self, w: &Wanted<'_>) -> Exact {
        let m = w.exact();
        let Some((r, key, state)) = self.key_of(w, m) else {
            return Exact::Decided(self.direct(w, m));
        };
        if let Some(hit) = self.out.look_up(self.cache, key, m, r) {
            return Exact::Decided(hit);
        }
        let texels = area(&r);
        let stale = self.keys.light.as_ref().and_then(|light| {
            let rect = crate::key::SurfaceRect {
                x: r.x,
                y: r.y,
                width: r.width,
                height: r.height,
            };
            (self.keys.variants).stale(self.cache, w.piece, m, rect, state, light)
        });
        if stale.is_some() {
            return Exact::Missed {
                texels,
                coarser: None,
                fallback: 0,
                stale,
            };
        }
        let last = w.last_level();
        let coarser = (m + 1..=last).find(|&c| {
            self.key_of(w, c)
                .is_some_and(|(_, k, _)| self.cache.peek(&k).is_some())
        });
        let fallback = match coarser {
            Some(_) => 0,
            None if m >= last => texels,
            None => area(&visible_part(
                w.rect,
                (m + STAND_IN_LEVELS).min(last),
                &w.seen,
                self.block,
            )),
        };
        Exact::Missed {
            texels,
            coarser,
            fallback,
            stale: None,
        }
    }

    /// A miss of `texels` texels the budget leaves for a later frame: drawn
    /// from the finest coarser level cached (found before as `coarser`,
    /// unless a build of this frame has evicted it since), or else from a
    /// stand-in [`STAND_IN_LEVELS`] coarser.
    fn defer(&mut self, w: &Wanted<'_>, texels: u64, coarser: Option<u32>) -> Decision {
        self.out.counts.deferred += 1;
        self.out.counts.texels_deferred += texels;
        let last = w.last_level();
        let cached = (coarser.unwrap_or(last + 1)..=last).find_map(|c| {
            let (r, key, _) = self.key_of(w, c)?;
            let placement = self.cache.get(&key)?.placement;
            Some((c, r, key, placement))
        });
        match cached {
            Some((c, r, key, placement)) => {
                self.out.count_request(key, &r);
                self.out.counts.hits += 1;
                Decision::Cached {
                    mip: c,
                    rect: r,
                    placement,
                }
            }
            None => self.request_from(w, (w.mip + STAND_IN_LEVELS).min(last), First::LookUp),
        }
    }

    /// Asks the cache for `w`'s surface at `mip`, then at coarser levels
    /// while `fallback` allows and the cache refuses to place it; blends it
    /// outside the cache when every level is refused. `first` says whether
    /// the first level is still to be looked up.
    fn request_from(&mut self, w: &Wanted<'_>, mip: u32, first: First) -> Decision {
        let extra = match self.fallback {
            Fallback::Coarser(k) => k,
            Fallback::Direct => 0,
        };
        let start = mip.min(w.last_level());
        let last = start.saturating_add(extra).min(w.last_level());
        for m in start..=last {
            let Some((r, key, state)) = self.key_of(w, m) else {
                break;
            };
            if !(first == First::Missed && m == start)
                && let Some(hit) = self.out.look_up(self.cache, key, m, r)
            {
                return hit;
            }
            if let Some(placed) = self.place(w, m, r, key, state) {
                return placed;
            }
        }
        self.direct(w, start)
    }

    /// Places `w`'s surface `r` at level `mip` under `key`, to be built in
    /// `state` this frame (a miss); `None` if the cache refuses it (a
    /// reject).
    fn place(
        &mut self,
        w: &Wanted<'_>,
        mip: u32,
        r: LevelRect,
        key: SurfaceKey,
        state: SurfaceState,
    ) -> Option<Decision> {
        let still = key.variant() == 0;
        let changed = self.keys.variants.changed(self.cache, key, state, still);
        let Ok(placement) = self.cache.place(key, r.width, r.height) else {
            self.out.counts.rejects += 1;
            return None;
        };
        let n = &mut self.out.counts;
        n.misses += 1;
        n.texels_built += area(&r);
        if changed {
            n.changed += 1;
        }
        self.keys.variants.built(key, state, still);
        self.out.jobs.push(Job {
            piece: w.piece,
            mip,
            rect: r,
            state,
            placement,
        });
        Some(Decision::Cached {
            mip,
            rect: r,
            placement,
        })
    }

    /// `w`'s surface at level `mip`, scheduled for blending outside the
    /// cache.
    fn direct(&mut self, w: &Wanted<'_>, mip: u32) -> Decision {
        self.out.direct(self.keys.scene, w, mip, self.block)
    }

    /// The visible part of `w`'s surface at level `mip`, its key and its
    /// state (`None` past what a key can name).
    fn key_of(
        &mut self,
        w: &Wanted<'_>,
        mip: u32,
    ) -> Option<(LevelRect, SurfaceKey, SurfaceState)> {
        let r = visible_part(w.rect, mip, &w.seen, self.block);
        let (key, state) = self.keys.key_of(self.cache, w.piece, &w.motion, mip, &r)?;
        Some((r, key, state))
    }
}

/// What blending needs of the scene.
pub(crate) struct Sources<'a> {
    /// The scene (every piece's texture id checked against its textures).
    pub scene: &'a Scene,
    /// The light of pieces without an illumination map.
    pub unlit: &'a IlluminationMap,
    /// The frame's dynamic light, for the surfaces it lights.
    pub dlight: Option<PlacedLight>,
}

impl Sources<'_> {
    /// The blend of `job`, with `lit` its illumination map with the
    /// dynamic light added (for a lit job).
    fn request<'s>(&'s self, job: &Job, lit: Option<&'s IlluminationMap>) -> BlendRequest<'s> {
        let p = job.piece as usize;
        let texture = match self.scene.textures.get(job.state.texture as usize) {
            Some(t) => &t.texture,
            None => self.scene.texture_of(&self.scene.pieces[p]),
        };
        let light = lit.unwrap_or_else(|| self.scene.illumination.get(p).unwrap_or(self.unlit));
        // A scrolled stage: the texture moved under the fixed light.
        let (du, dv) = job.state.scroll;
        BlendRequest::sub_rect(
            texture,
            light,
            job.mip,
            (
                job.rect.su.wrapping_add(i32::from(du)),
                job.rect.sv.wrapping_add(i32::from(dv)),
            ),
            (i32::from(job.rect.x), i32::from(job.rect.y)),
            u32::from(job.rect.width),
            u32::from(job.rect.height),
        )
    }

    /// Blends into `dst`; a refused blend (which valid pieces never cause)
    /// leaves a flat grey surface and counts one error.
    fn blend_into(&self, job: &Job, dst: &mut [Rgb565], stride: usize) -> u64 {
        let lit = match (job.state.light, &self.dlight) {
            (Some(_), Some(l)) => {
                let p = job.piece as usize;
                lit_map(&self.scene.pieces[p], self.scene.illumination.get(p), l)
            }
            _ => None,
        };
        let req = self.request(job, lit.as_ref());
        let done = if built_apart(&job.state) {
            // A warped or tinted stage: its texels built apart, then lit.
            match stage_texels(self.scene, job.piece, job.mip, &job.rect, &job.state) {
                Some(texels) => {
                    let req = BlendRequest {
                        u0: 0,
                        v0: 0,
                        ..req
                    };
                    blend_texels(&req, &texels, dst, stride).map_err(|_| ())
                }
                None => Err(()),
            }
        } else {
            blend(&req, dst, stride).map_err(|_| ())
        };
        match done {
            Ok(()) => 0,
            Err(_) => {
                for v in 0..usize::from(job.rect.height) {
                    let row = v * stride;
                    if let Some(r) = dst.get_mut(row..row + usize::from(job.rect.width)) {
                        r.fill(Rgb565::from_rgb8(128, 128, 128));
                    }
                }
                1
            }
        }
    }

    /// Blends `job` into `scratch` (resized) and writes it transposed into
    /// the rotated slot `dst`: the blend runs along the surface's long rows,
    /// as it does fastest, and the slot gets texel `(u, v)` at stored column
    /// `v`, row `u` ([`surfcache::Placement::rotated`]).
    fn blend_rotated(
        &self,
        job: &Job,
        scratch: &mut Vec<Rgb565>,
        dst: &mut [Rgb565],
        stride: usize,
    ) -> u64 {
        let (w, h) = (usize::from(job.rect.width), usize::from(job.rect.height));
        // The blend writes every texel: only growth is filled.
        scratch.resize(w * h, Rgb565::BLACK);
        let errors = self.blend_into(job, scratch, w);
        transpose(scratch, w, h, dst, stride);
        errors
    }
}

/// Blends the frame's misses into their slots, one parallel task per page.
/// Returns the number of refused blends.
pub(crate) fn blend_misses(
    cache: &mut SurfaceCache<SurfaceKey, Rgb565>,
    jobs: &mut [Job],
    src: &Sources<'_>,
) -> u64 {
    if jobs.is_empty() {
        return 0;
    }
    jobs.sort_unstable_by_key(|j| (j.placement.page, j.placement.x));
    let mut pages = cache.pages_mut();
    pages.sort_unstable_by_key(|p| p.index);
    let mut work = Vec::new();
    let mut rest: &[Job] = jobs;
    let mut pages = pages.into_iter();
    while let Some(first) = rest.first() {
        let page = first.placement.page;
        let n = rest.iter().take_while(|j| j.placement.page == page).count();
        let (mine, tail) = rest.split_at(n);
        rest = tail;
        if let Some(p) = pages.by_ref().find(|p| p.index == page) {
            work.push((p, mine));
        }
    }
    work.into_par_iter()
        .map(|(mut page, mine)| {
            let mut errors = 0;
            // Rotated surfaces of this page, blended as they are and then
            // written transposed.
            let mut scratch = Vec::new();
            for j in mine {
                let s = page.surface(&j.placement);
                errors += if j.placement.rotated {
                    src.blend_rotated(j, &mut scratch, s.texels, s.stride)
                } else {
                    src.blend_into(j, s.texels, s.stride)
                };
            }
            errors
        })
        .sum()
}

/// Writes the `width × height` texels of `src` (row by row, `width` apart)
/// into `dst` transposed: texel `(u, v)` to `dst[u * stride + v]`, so that
/// `dst` holds `width` rows of `height` texels, `stride` apart.
///
/// Row by row of `dst`: each stored row is written once, contiguously, and
/// read from `src` `width` apart; `src` is one surface (at most 128 KiB,
/// mostly a sliver of a few KiB) and stays in the core's cache.
pub(crate) fn transpose<T: Copy>(
    src: &[T],
    width: usize,
    height: usize,
    dst: &mut [T],
    stride: usize,
) {
    assert!(src.len() >= width * height && height <= stride);
    assert!(width == 0 || dst.len() >= (width - 1) * stride + height);
    for (u, row) in dst.chunks_mut(stride).take(width).enumerate() {
        for (out, &t) in row[..height].iter_mut().zip(src[u..].iter().step_by(width)) {
            *out = t;
        }
    }
}

/// Blends the uncached surfaces into `buffer` (resized), each at its own
/// offset with its width as stride, in parallel. Writes each one's offset
/// into `offsets` (cleared first) and returns the number of refused blends.
pub(crate) fn blend_direct(
    jobs: &[Job],
    offsets: &mut Vec<usize>,
    buffer: &mut Vec<Rgb565>,
    src: &Sources<'_>,
) -> u64 {
    offsets.clear();
    let mut total = 0usize;
    for j in jobs {
        offsets.push(total);
        total += usize::from(j.rect.width) * usize::from(j.rect.height);
    }
    buffer.clear();
    buffer.resize(total, Rgb565::BLACK);
    let mut slices = Vec::with_capacity(jobs.len());
    let mut rest: &mut [Rgb565] = buffer;
    for j in jobs {
        let (mine, tail) =
            rest.split_at_mut(usize::from(j.rect.width) * usize::from(j.rect.height));
        slices.push(mine);
        rest = tail;
    }
    jobs.par_iter()
        .zip(slices.into_par_iter())
        .map(|(j, dst)| src.blend_into(j, dst, usize::from(j.rect.width)))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(u0: i32, v0: i32, width: u32, height: u32) -> TexelRect {
        TexelRect {
            u0,
            v0,
            width,
            height,
        }
    }

    #[test]
    fn transpose_moves_each_texel_to_its_swapped_place() {
        for (w, h) in [(1, 1), (5, 3), (3, 5), (256, 1), (1, 256), (17, 9)] {
            let src: Vec<u32> = (0..w * h).map(|i| i as u32).collect();
            let stride = 256;
            let mut dst = vec![u32::MAX; (w - 1) * stride + h + 7];
            transpose(&src, w, h, &mut dst, stride);
            for u in 0..w {
                for v in 0..h {
                    assert_eq!(dst[u * stride + v], src[v * w + u], "{w}x{h} at ({u}, {v})");
                }
                // Nothing beyond the stored row is touched.
                if u + 1 < w {
                    assert!(
                        dst[u * stride + h..(u + 1) * stride]
                            .iter()
                            .all(|&t| t == u32::MAX)
                    );
                }
            }
            assert!(dst[(w - 1) * stride + h..].iter().all(|&t| t == u32::MAX));
        }
    }

    #[test]
    fn level_rects_cover_the_piece() {
        let r = rect(-5, 7, 256, 3);
        assert_eq!(
            rect_at_mip(&r, 0),
            LevelRect {
                su: -5,
                sv: 7,
                x: 0,
                y: 0,
                width: 256,
                height: 3
            }
        );
        // [-5, 251) at level 2: [-2, 63), 65 wide; [7, 10): [1, 3).
        assert_eq!(
            rect_at_mip(&r, 2),
            LevelRect {
                su: -2,
                sv: 1,
                x: 0,
                y: 0,
                width: 65,
                height: 2
            }
        );
        let tiny = rect_at_mip(&rect(i32::MAX - 3, i32::MIN, 256, 256), 12);
        assert_eq!((tiny.width, tiny.height), (2, 1));
        let r = rect_at_mip(&rect(1000, 1000, 1, 1), 40);
        assert_eq!((r.width, r.height), (1, 1));
    }

    #[test]
    fn visible_parts_are_whole_blocks_inside_the_piece() {
        let r = rect(100, -40, 256, 200);
        let seen = UvBounds {
            u0: 170.2,
            v0: -100.0,
            u1: 201.0,
            v1: -30.5,
        };
        // Level 1: the piece is [50, 178) x [-20, 80); seen [85, 101) x [-50, -15).
        let p = visible_part(&r, 1, &seen, 16);
        assert_eq!((p.su, p.sv), (50, -20));
        assert_eq!((p.x, p.width), (32, 32));
        assert_eq!((p.y, p.height), (0, 16));
        assert_eq!(visible_part(&r, 1, &seen, 0), rect_at_mip(&r, 1));
        let nan = UvBounds {
            u0: f64::NAN,
            ..seen
        };
        let p = visible_part(&r, 0, &nan, 16);
        assert_eq!((p.x, p.width), (0, 256));
        // Seen entirely off the piece: still one texel at least, inside.
        let off = UvBounds {
            u0: 9000.0,
            v0: 9000.0,
            u1: 9001.0,
            v1: 9001.0,
        };
        let p = visible_part(&r, 0, &off, 16);
        assert!(p.width >= 1 && u32::from(p.x) + u32::from(p.width) <= 256);
    }
}
