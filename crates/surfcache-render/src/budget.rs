//! A per-frame build budget: how many texels one frame may blend into the
//! cache, which misses are built first, and how long a surface may be drawn
//! coarser than its exact level.
//!
//! A frame that turns a corner asks for many surfaces at once; blending them
//! all in that frame is the hitch a player feels (on the built-in scene the
//! texels built per frame have a median of a few thousand and a p99 of
//! hundreds of thousands). Virtual-texturing renderers bound the work of a
//! frame instead and refine over the following frames. This module does the
//! same with the surface cache, using only its public API (`get`, `peek`,
//! `place`):
//!
//! 1. Every visible surface is looked up at its exact level first, so that
//!    all the frame's hits are pinned before anything is placed.
//! 2. Each miss is a [`Miss`]: its texels, the pixels it covers on screen,
//!    how many frames it has already been drawn coarser (its *age*), and
//!    what drawing it coarser would cost now (nothing when a coarser level
//!    is already cached; the area of a level two steps coarser, blended now,
//!    when none is).
//! 3. [`FrameBudget`] orders the misses, oldest deferral first and then by
//!    screen coverage (the surfaces that fill most of the screen are
//!    sharpened first, as virtual-texturing feedback does), and admits them
//!    while the budget lasts; the rest are drawn coarser this frame, from
//!    the finest coarser level cached, or from a *stand-in* blended two
//!    levels coarser (1/16 of the texels) when none is. A build the cache
//!    refuses costs only what its fallback blended, so the budget goes to
//!    surfaces that can be built.
//!
//! # The guarantee
//!
//! The texels blended by a frame are at most the budget plus one surface
//! (the one that crosses it), as long as the stand-ins the frame may need
//! fit in the budget: they are charged first, since a frame is never drawn
//! with holes. This fails only for budgets far smaller than a frame's
//! stand-ins (a budget of 0 still builds them, and only them). A miss at
//! its texture's coarsest level has nothing coarser to stand in for it and
//! is always built, charged like any other.
//!
//! No bound on the age can hold for every budget (a budget of one texel
//! refines a 256×256 surface in 65 536 frames); oldest-first makes it fair,
//! and [`Deferrals`] measures it, so the budget can be chosen to keep it
//! small. [`BuildBudget::Auto`] is such a choice (the measurement is in
//! `BENCHMARKS.md`).

use std::collections::HashMap;
use std::hash::Hash;

/// How many texels one frame may blend into the cache.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BuildBudget {
    /// No limit: every miss is built in the frame that asks for it (the
    /// article's renderer, and the only mode whose requests replay as a
    /// trace). Default value of [`crate::RenderOptions::build_budget`].
    #[default]
    Unlimited,
    /// At most this many texels a frame (see [the guarantee](self#the-guarantee)).
    Texels(u64),
    /// [`BuildBudget::auto_texels`] of the frame's size, raised where
    /// needed to draw no surface coarser for more than
    /// [`BuildBudget::AUTO_DEADLINE`] frames in a row.
    Auto,
}

impl BuildBudget {
    /// Texels per pixel of the frame that [`BuildBudget::Auto`] allows.
    ///
    /// A frame at exact mip levels asks for one to four texels a pixel (a
    /// level is chosen so that a pixel gets at least one texel per side),
    /// so a whole new view is refined within a few frames at this rate,
    /// while a frame of steady motion (a few percent of its surfaces new)
    /// is never held back.
    pub const AUTO_TEXELS_PER_PIXEL: f64 = 1.0;

    /// The smallest budget [`BuildBudget::Auto`] gives, in texels: one full
    /// 256×256 surface, so that tiny frames still refine.
    pub const AUTO_FLOOR: u64 = 256 * 256;

    /// The most frames in a row `Auto` lets a surface be drawn coarser than
    /// its exact level: the budget of a frame rises above its base where the
    /// misses waiting need it ([`FrameBudget::with_deadline`]).
    pub const AUTO_DEADLINE: u32 = 4;

    /// The base budget `Auto` gives a frame of `width × height` pixels:
    /// `max(AUTO_FLOOR, AUTO_TEXELS_PER_PIXEL · width · height)`, raised in
    /// a frame whose waiting misses need more to meet [`Self::AUTO_DEADLINE`].
    pub fn auto_texels(width: u32, height: u32) -> u64 {
        let pixels = f64::from(width) * f64::from(height);
        ((Self::AUTO_TEXELS_PER_PIXEL * pixels) as u64).max(Self::AUTO_FLOOR)
    }

    /// The texels a frame of `width × height` may build (`None`: no limit);
    /// for `Auto`, the base before the deadline raises it.
    pub fn texels(self, width: u32, height: u32) -> Option<u64> {
        match self {
            BuildBudget::Unlimited => None,
            BuildBudget::Texels(n) => Some(n),
            BuildBudget::Auto => Some(Self::auto_texels(width, height)),
        }
    }
}

/// One surface a frame missed, as [`FrameBudget`] weighs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Miss<T> {
    /// The caller's tag (an index into its own list of misses).
    pub tag: T,
    /// Texels of the surface at its exact level: the cost of building it.
    pub texels: u64,
    /// Pixels it covers on screen this frame: the priority.
    pub coverage: u64,
    /// Frames it has already been drawn coarser than its exact level
    /// ([`Deferrals::age`]).
    pub age: u32,
    /// Texels that drawing it coarser costs this frame: 0 when a coarser
    /// level is cached, the area of the coarser level to blend otherwise.
    /// When this is at least `texels`, deferring saves nothing and the miss
    /// is built.
    pub fallback: u64,
}

/// The build budget of one frame, spent on its misses in priority order.
///
/// [`FrameBudget::new`] orders the misses (oldest deferral first, then most
/// pixels covered, then fewest texels, then tag; misses whose deferral saves
/// nothing go to the front) and charges the fallbacks of all of them. Then,
/// for each miss in that order, the caller asks [`FrameBudget::admits`]: if
/// yes, it builds the miss and reports the texels it actually blended with
/// [`FrameBudget::spend`] (a build the cache refused costs only what its own
/// fallback blended); if no, it draws the miss coarser.
///
/// A miss is admitted while the texels charged are below the budget, so the
/// frame blends at most the budget plus one surface, as long as the
/// fallbacks charged at the start fit in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameBudget {
    budget: u64,
    charged: u64,
}

impl FrameBudget {
    /// [`FrameBudget::new`] with the budget raised, where needed, so that no
    /// miss stays coarser for more than `deadline` frames in a row if the
    /// frames after this one ask for nothing new: a miss of age `a` has
    /// `deadline + 1 − a` frames left (this one included) to be built, and
    /// the budget becomes the larger of `base` and the least rate that
    /// meets every deadline, `max over k of (texels of the misses with at
    /// most k frames left) / k`, plus the fallbacks charged. This is what
    /// [`BuildBudget::Auto`] does: a frame that turns a corner spreads its
    /// new surfaces evenly over the frames the deadline allows instead of
    /// blending them at once or leaving them coarse.
    pub fn with_deadline<T: Ord + Copy>(
        base: u64,
        deadline: u32,
        misses: &mut [Miss<T>],
    ) -> FrameBudget {
        let mut b = FrameBudget::new(base, misses);
        let frames_left = |m: &Miss<T>| {
            if m.forced() {
                1
            } else {
                u64::from((deadline + 1).saturating_sub(m.age).max(1))
            }
        };
        // Ordered by age, oldest first: frames left only grow along the list.
        let (mut cumulative, mut rate) = (0u64, 0u64);
        for (i, m) in misses.iter().enumerate() {
            cumulative = cumulative.saturating_add(m.texels);
            let k = frames_left(m);
            if misses.get(i + 1).is_none_or(|n| frames_left(n) != k) {
                rate = rate.max(cumulative.div_ceil(k));
            }
        }
        b.budget = base.max(rate.saturating_add(b.charged));
        b
    }

    /// Orders `misses` by priority and charges their fallbacks.
    pub fn new<T: Ord + Copy>(budget: u64, misses: &mut [Miss<T>]) -> FrameBudget {
        misses.sort_unstable_by(|a, b| {
            b.forced()
                .cmp(&a.forced())
                .then(b.age.cmp(&a.age))
                .then(b.coverage.cmp(&a.coverage))
                .then(a.texels.cmp(&b.texels))
                .then(a.tag.cmp(&b.tag))
        });
        let charged = misses
            .iter()
            .filter(|m| !m.forced())
            .map(|m| m.fallback)
            .sum();
        FrameBudget { budget, charged }
    }

    /// Whether `miss` is built now: always when its deferral saves nothing,
    /// otherwise while the texels charged are below the budget.
    pub fn admits<T>(&self, miss: &Miss<T>) -> bool {
        miss.forced() || self.charged < self.budget
    }

    /// `miss` was built (admitted), blending `texels` in all (its exact
    /// level, or what its fallback blended when the cache refused it): they
    /// replace its charged fallback.
    pub fn spend<T>(&mut self, miss: &Miss<T>, texels: u64) {
        let fallback = if miss.forced() { 0 } else { miss.fallback };
        self.charged = (self.charged - fallback).saturating_add(texels);
    }

    /// `miss` was drawn coarser, blending `texels` for it (0 when a coarser
    /// level was cached): they replace its charged fallback.
    pub fn defer<T>(&mut self, miss: &Miss<T>, texels: u64) {
        self.spend(miss, texels);
    }

    /// Texels charged: those spent, plus the fallbacks of the misses not yet
    /// decided.
    pub fn charged(&self) -> u64 {
        self.charged
    }

    /// The budget of the frame.
    pub fn budget(&self) -> u64 {
        self.budget
    }
}

impl<T> Miss<T> {
    /// Deferring it saves nothing: its fallback costs as much as itself.
    pub fn forced(&self) -> bool {
        self.fallback >= self.texels
    }
}

/// How many misses of `misses` [`FrameBudget`] builds within `budget` when
/// every build succeeds at its exact level: orders `misses` as
/// [`FrameBudget::new`] does and returns the length of the prefix to build.
pub fn plan_builds<T: Ord + Copy>(budget: u64, misses: &mut [Miss<T>]) -> usize {
    let mut b = FrameBudget::new(budget, misses);
    let mut built = 0;
    for m in misses.iter() {
        if !b.admits(m) {
            break;
        }
        b.spend(m, m.texels);
        built += 1;
    }
    built
}

/// How many consecutive frames each surface has been drawn coarser than its
/// exact level.
///
/// Call [`Deferrals::mark`] for every surface drawn coarser this frame, then
/// [`Deferrals::end_frame`]; a surface not marked in a frame (drawn at its
/// exact level, or not visible) starts again from 0.
#[derive(Clone, Debug)]
pub struct Deferrals<Id> {
    /// Ages after the last finished frame.
    ages: HashMap<Id, u32>,
    /// Ages of the frame being drawn.
    next: HashMap<Id, u32>,
    /// Largest age marked in the frame being drawn.
    frame_max: u32,
    /// Largest age ever marked.
    max: u32,
}

impl<Id: Hash + Eq + Copy> Default for Deferrals<Id> {
    fn default() -> Self {
        Deferrals {
            ages: HashMap::new(),
            next: HashMap::new(),
            frame_max: 0,
            max: 0,
        }
    }
}

impl<Id: Hash + Eq + Copy> Deferrals<Id> {
    /// No surface deferred.
    pub fn new() -> Self {
        Self::default()
    }

    /// Frames `id` has been drawn coarser, up to the last finished frame.
    pub fn age(&self, id: Id) -> u32 {
        self.ages.get(&id).copied().unwrap_or(0)
    }

    /// `id` is drawn coarser in this frame; returns its age counting this
    /// frame (1 the first time).
    pub fn mark(&mut self, id: Id) -> u32 {
        let age = self.age(id) + 1;
        self.next.insert(id, age);
        self.frame_max = self.frame_max.max(age);
        self.max = self.max.max(age);
        age
    }

    /// Ends the frame; returns the largest age marked in it (0: every
    /// surface was drawn at its exact level).
    pub fn end_frame(&mut self) -> u32 {
        std::mem::swap(&mut self.ages, &mut self.next);
        self.next.clear();
        std::mem::take(&mut self.frame_max)
    }

    /// Surfaces drawn coarser in the last finished frame.
    pub fn len(&self) -> usize {
        self.ages.len()
    }

    /// Whether every surface of the last finished frame was drawn exact.
    pub fn is_empty(&self) -> bool {
        self.ages.is_empty()
    }

    /// The largest age ever marked.
    pub fn max_age(&self) -> u32 {
        self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn miss(tag: u32, texels: u64, coverage: u64, age: u32, fallback: u64) -> Miss<u32> {
        Miss {
            tag,
            texels,
            coverage,
            age,
            fallback,
        }
    }

    #[test]
    fn coverage_decides_then_age_goes_first() {
        let mut m = vec![
            miss(0, 1000, 10, 0, 0),
            miss(1, 1000, 500, 0, 0),
            miss(2, 1000, 50, 2, 0),
            miss(3, 1000, 100, 0, 0),
        ];
        let n = plan_builds(2000, &mut m);
        let order: Vec<u32> = m.iter().map(|m| m.tag).collect();
        assert_eq!(order, [2, 1, 3, 0]);
        assert_eq!(n, 2);
    }

    #[test]
    fn the_budget_is_crossed_by_one_surface_at_most() {
        let mut m: Vec<_> = (0..10)
            .map(|i| miss(i, 300, 100 - u64::from(i), 0, 0))
            .collect();
        // 1000 texels: 300, 600, 900 are below; the fourth crosses to 1200.
        assert_eq!(plan_builds(1000, &mut m), 4);
        assert_eq!(plan_builds(0, &mut m), 0);
        assert_eq!(plan_builds(u64::MAX, &mut m), 10);
    }

    #[test]
    fn fallbacks_are_charged_first_and_forced_misses_built() {
        // Two need a 100-texel stand-in if deferred; one cannot be drawn
        // coarser at all (its fallback is its own size).
        let mut m = vec![
            miss(0, 1600, 90, 0, 100),
            miss(1, 1600, 80, 0, 100),
            miss(2, 40, 1, 0, 40),
        ];
        // 200 of stand-ins charged: with 250, the first is built (its stand-in
        // given back), the second is not.
        assert_eq!(plan_builds(250, &mut m), 2);
        assert_eq!(m[0].tag, 2, "the forced miss goes first");
        assert_eq!(m[1].tag, 0);
        // A budget below the stand-ins builds only the forced miss.
        assert_eq!(plan_builds(150, &mut m), 1);
    }

    #[test]
    fn a_deadline_spreads_a_burst_over_the_frames_it_allows() {
        // Ten new misses of 1000 texels (5 frames left each) and one of age
        // 3 (2 frames left): the rate is max(1000 / 2, 11 000 / 5) = 2200.
        let mut m: Vec<_> = (0..10).map(|i| miss(i, 1000, 50, 0, 0)).collect();
        m.push(miss(10, 1000, 1, 3, 0));
        let b = FrameBudget::with_deadline(500, 4, &mut m);
        assert_eq!(b.budget(), 2200);
        assert_eq!(m[0].tag, 10, "the oldest first");
        // A base above the need stays.
        assert_eq!(FrameBudget::with_deadline(5000, 4, &mut m).budget(), 5000);
        // One of age 4 must be built now, with all that is older or as old.
        m.push(miss(11, 3000, 1, 4, 0));
        let b = FrameBudget::with_deadline(500, 4, &mut m);
        assert_eq!(b.budget(), 14_000_u64.div_ceil(5).max(3000));
        // Fallbacks charged are added on top.
        let mut f = vec![miss(0, 1600, 1, 0, 100), miss(1, 1600, 1, 0, 100)];
        assert_eq!(FrameBudget::with_deadline(0, 4, &mut f).budget(), 640 + 200);
    }

    #[test]
    fn ages_count_consecutive_coarse_frames() {
        let mut d = Deferrals::new();
        assert_eq!(d.mark(7u32), 1);
        assert_eq!(d.mark(8), 1);
        assert_eq!(d.end_frame(), 1);
        assert_eq!(d.age(7), 1);
        assert_eq!(d.mark(7), 2);
        assert_eq!(d.end_frame(), 2);
        // 8 was drawn exact in that frame: it starts again.
        assert_eq!(d.age(8), 0);
        assert_eq!(d.len(), 1);
        assert_eq!(d.end_frame(), 0);
        assert!(d.is_empty());
        assert_eq!(d.max_age(), 2);
    }
}
