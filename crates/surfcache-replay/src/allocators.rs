//! The allocators of this crate behind [`ReplayAllocator`]: ours (`kage`),
//! ours with power-of-two surfaces (`pow2`, the article's comparison), and
//! two references with no geometry at all (`fluid-lru`, `fluid-belady`).

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

use surfcache::{Atlas, CacheConfig, Change, ConfigError, Placement};

use crate::replay::{Occupancy, PageRow, ReplayAllocator, SideEffect, Spot};
use crate::trace::Request;

/// The KAGE cache (rectangles only), 16-bit texels.
///
/// The log shows its slabs as the pages file's rows and its pages as the
/// divisions of those slabs: the cache's [`Change`]s become the log's
/// `evict`, `move` and `divide` lines, in the order they happened. As
/// `pow2`, [`Kage`] keeps the divisions it has reported, to know each
/// surface's page height (its waste).
pub struct Kage {
    atlas: Atlas<u64>,
    name: String,
    /// Per slab, the pages the log has been told of: first row in the slab
    /// → height. A slab starts as one page of its full height.
    divisions: Vec<BTreeMap<u32, u32>>,
    /// First row of each slab, to find a placement's slab from its row
    /// alone (a hit reads nothing of the cache beyond its placement).
    slab_starts: Vec<u32>,
    /// log2 of the rows of every slab, where they are all as tall and that
    /// is a power of two (pages re-divided by demand, by default).
    slab_shift: Option<u32>,
    /// Round sizes up to powers of two, with the live surfaces' real sizes.
    pow2: Option<Pow2>,
}

/// What `pow2` keeps of its live surfaces.
#[derive(Default)]
struct Pow2 {
    /// Key → its real size (as requested), whether its slot is rotated, and
    /// its page's height.
    real: HashMap<u64, Pow2Surface>,
    /// `(H − h) · w` of the real surfaces, as stored.
    waste: u64,
    /// The slot columns right of each real surface, `(slot w − w) · H`.
    rounding: u64,
}

#[derive(Clone, Copy)]
struct Pow2Surface {
    size: (u16, u16),
    rotated: bool,
    page_height: u32,
}

impl Pow2Surface {
    /// The real surface as stored: transposed in a rotated slot.
    fn stored(&self) -> (u16, u16) {
        if self.rotated {
            (self.size.1, self.size.0)
        } else {
            self.size
        }
    }

    /// Texels of (waste, rounding) it stands for: its slot is its stored
    /// size rounded up to powers of two.
    fn cost(&self) -> (u64, u64) {
        let (w, h) = self.stored();
        let h_page = self.page_height;
        (
            u64::from(h_page.saturating_sub(u32::from(h))) * u64::from(w),
            u64::from(w.next_power_of_two() - w) * u64::from(h_page),
        )
    }
}

impl Pow2 {
    fn add(&mut self, key: u64, s: Pow2Surface) {
        let (w, r) = s.cost();
        self.waste += w;
        self.rounding += r;
        self.real.insert(key, s);
    }

    fn remove(&mut self, key: u64) -> Option<Pow2Surface> {
        let s = self.real.remove(&key)?;
        let (w, r) = s.cost();
        self.waste -= w;
        self.rounding -= r;
        Some(s)
    }
}

impl Kage {
    /// Our cache with `config`.
    pub fn new(config: CacheConfig) -> Result<Self, ConfigError> {
        let name = format!(
            "kage({}, {}{})",
            config.layout,
            config.policy,
            if config.redivide { ", redivide" } else { "" }
        );
        let atlas = Atlas::new(config, 2)?;
        let divisions = atlas
            .slabs()
            .iter()
            .map(|s| BTreeMap::from([(0, s.rows)]))
            .collect();
        let slab_starts: Vec<u32> = atlas.slabs().iter().map(|s| s.y).collect();
        let first = atlas.slabs().first().map_or(1, |s| s.rows);
        let slab_shift = atlas
            .slabs()
            .iter()
            .enumerate()
            .all(|(i, s)| s.rows == first && s.y == i as u32 * first)
            .then_some(first)
            .filter(|rows| rows.is_power_of_two())
            .map(u32::trailing_zeros);
        Ok(Kage {
            atlas,
            name,
            divisions,
            slab_starts,
            slab_shift,
            pow2: None,
        })
    }

    /// Our cache with every surface rounded up to power-of-two sides, as
    /// caches before KAGE did. The log shows each surface at its real size
    /// at the corner of its slot; the slot's rows below the surface are
    /// waste, its columns right of it are reported as rounding.
    pub fn pow2(config: CacheConfig) -> Result<Self, ConfigError> {
        let mut k = Kage::new(config)?;
        k.name = "pow2".into();
        k.pow2 = Some(Pow2::default());
        Ok(k)
    }

    /// The cache inside.
    pub fn atlas(&self) -> &Atlas<u64> {
        &self.atlas
    }

    /// A placement as the log reports it: its slab is the page of the log,
    /// `y` its row inside the slab.
    fn spot_of(&self, p: Placement) -> Spot {
        let slab = match self.slab_shift {
            Some(shift) => p.y >> shift,
            None => self.slab_starts.partition_point(|&y| y <= p.y) as u32 - 1,
        };
        Spot {
            page: slab,
            x: u32::from(p.x),
            y: p.y - self.slab_starts[slab as usize],
            width: p.width,
            height: p.height,
        }
    }

    /// Turns the cache's last changes into the log's side effects.
    fn report(&mut self, effects: &mut Vec<SideEffect>) {
        for change in self.atlas.last_changes() {
            match *change {
                Change::Evicted(k) => {
                    if let Some(p) = &mut self.pow2 {
                        p.remove(k);
                    }
                    effects.push(SideEffect::Evict(k));
                }
                Change::Moved { key, to, .. } => {
                    let mut s = self.spot_of(to);
                    if let Some(p2) = &mut self.pow2 {
                        let mut surface = p2.real[&key];
                        p2.remove(key);
                        surface.rotated = to.rotated;
                        surface.page_height = page_height(&self.divisions, &s);
                        p2.add(key, surface);
                        (s.width, s.height) = surface.stored();
                    }
                    effects.push(SideEffect::Move(key, s));
                }
                Change::Divided(d) => {
                    let slab = self.atlas.slabs()[d.slab as usize];
                    let (y, height) = (d.y - slab.y, u32::from(d.height));
                    if self.pow2.is_some() {
                        divide(&mut self.divisions[d.slab as usize], y, height);
                    }
                    effects.push(SideEffect::Divide {
                        slab: d.slab,
                        y,
                        width: u32::from(self.atlas.width()),
                        height,
                    });
                }
            }
        }
    }
}

/// The height of the page `s` sits at the top of, as the log has it.
fn page_height(divisions: &[BTreeMap<u32, u32>], s: &Spot) -> u32 {
    divisions[s.page as usize]
        .get(&s.y)
        .copied()
        .unwrap_or(u32::from(s.height))
}

/// Makes rows `y .. y + height` one page in `known`, dropping the pages it
/// overlaps.
fn divide(known: &mut BTreeMap<u32, u32>, y: u32, height: u32) {
    let gone: Vec<u32> = known
        .range(..y + height)
        .rev()
        .take_while(|&(&start, &h)| start + h > y)
        .map(|(&start, _)| start)
        .collect();
    for start in gone {
        known.remove(&start);
    }
    known.insert(y, height);
}

impl ReplayAllocator for Kage {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn begin_frame(&mut self, _frame: u64) {
        self.atlas.begin_frame();
    }

    fn lookup(&mut self, key: u64) -> Option<Spot> {
        let p = self.atlas.get(&key)?;
        let mut s = self.spot_of(p);
        if let Some(p2) = &self.pow2 {
            (s.width, s.height) = p2.real[&key].stored();
        }
        Some(s)
    }

    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        effects: &mut Vec<SideEffect>,
    ) -> Option<Spot> {
        let (w, h) = match self.pow2 {
            Some(_) => (width.next_power_of_two(), height.next_power_of_two()),
            None => (width, height),
        };
        let placed = self.atlas.insert(key, w, h).map(|a| a.placement);
        // What the cache did is reported whether or not it then found room.
        self.report(effects);
        let placement = placed.ok()?;
        let mut s = self.spot_of(placement);
        if let Some(p2) = &mut self.pow2 {
            let surface = Pow2Surface {
                size: (width, height),
                rotated: placement.rotated,
                page_height: page_height(&self.divisions, &s),
            };
            p2.add(key, surface);
            (s.width, s.height) = surface.stored();
        }
        Some(s)
    }

    fn pages(&self) -> Vec<PageRow> {
        self.atlas
            .slabs()
            .iter()
            .map(|s| PageRow {
                page: s.index,
                y: s.y,
                height: s.rows,
                width: u32::from(self.atlas.width()),
            })
            .collect()
    }

    /// The cache is every row of the slabs: rows that no page holds are
    /// free.
    fn occupancy(&self) -> Occupancy {
        let s = self.atlas.stats();
        let cache = u64::from(self.atlas.height()) * u64::from(self.atlas.width());
        let unpaged = cache.saturating_sub(s.cache_texels);
        match &self.pow2 {
            None => Occupancy {
                waste: s.waste_texels,
                free: s.free_texels + unpaged,
                cache,
                rounding: 0,
            },
            Some(p2) => Occupancy {
                waste: p2.waste,
                free: s.free_texels + unpaged,
                cache,
                rounding: p2.rounding,
            },
        }
    }
}

fn area(w: u16, h: u16) -> u64 {
    u64::from(w) * u64::from(h)
}

/// Which surface a fluid reference throws out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluidOrder {
    /// The least recently used.
    Lru,
    /// The one whose next use is furthest away (Belady's choice).
    Belady,
}

/// A cache with no geometry and no packing loss: a budget of texels, any
/// surface fits while the sum of areas does; evicts by [`FluidOrder`], never
/// a surface used in the current frame. The limit a packing cache is
/// measured against.
pub struct Fluid {
    order: FluidOrder,
    capacity: u64,
    used: u64,
    pinned: u64,
    /// key → (size, rank): rank is the last-use stamp (LRU) or the
    /// position of the next use (Belady).
    live: HashMap<u64, ((u16, u16), u64)>,
    by_rank: BTreeSet<(u64, u64)>,
    this_frame: HashSet<u64>,
    next_use: Vec<u64>,
    position: usize,
    clock: u64,
}

impl Fluid {
    /// A fluid cache of `budget_bytes` of 16-bit texels. Belady needs the
    /// whole `trace` it will replay (to know every next use).
    pub fn new(order: FluidOrder, budget_bytes: usize, trace: &[Request]) -> Self {
        let next_use = match order {
            FluidOrder::Lru => Vec::new(),
            FluidOrder::Belady => {
                let mut next = vec![u64::MAX; trace.len()];
                let mut seen: HashMap<u64, usize> = HashMap::new();
                for (i, r) in trace.iter().enumerate().rev() {
                    if let Some(&j) = seen.get(&r.key) {
                        next[i] = j as u64;
                    }
                    seen.insert(r.key, i);
                }
                next
            }
        };
        Fluid {
            order,
            capacity: budget_bytes as u64 / 2,
            used: 0,
            pinned: 0,
            live: HashMap::new(),
            by_rank: BTreeSet::new(),
            this_frame: HashSet::new(),
            next_use,
            position: 0,
            clock: 0,
        }
    }

    fn rank(&mut self) -> u64 {
        match self.order {
            FluidOrder::Lru => {
                self.clock += 1;
                self.clock
            }
            FluidOrder::Belady => self
                .next_use
                .get(self.position - 1)
                .copied()
                .unwrap_or(u64::MAX),
        }
    }

    fn pin(&mut self, key: u64, area: u64) {
        if self.this_frame.insert(key) {
            self.pinned += area;
        }
    }
}

impl ReplayAllocator for Fluid {
    fn name(&self) -> String {
        match self.order {
            FluidOrder::Lru => "fluid-lru".into(),
            FluidOrder::Belady => "fluid-belady".into(),
        }
    }

    fn begin_frame(&mut self, _frame: u64) {
        self.this_frame.clear();
        self.pinned = 0;
    }

    fn lookup(&mut self, key: u64) -> Option<Spot> {
        self.position += 1;
        let &((width, height), old) = self.live.get(&key)?;
        let rank = self.rank();
        self.by_rank.remove(&(old, key));
        self.by_rank.insert((rank, key));
        self.live.insert(key, ((width, height), rank));
        self.pin(key, area(width, height));
        Some(Spot {
            page: 0,
            x: 0,
            y: 0,
            width,
            height,
        })
    }

    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        effects: &mut Vec<SideEffect>,
    ) -> Option<Spot> {
        let need = area(width, height);
        if self.pinned + need > self.capacity {
            return None;
        }
        while self.used + need > self.capacity {
            // Belady throws out the furthest next use, LRU the oldest stamp.
            let victim = match self.order {
                FluidOrder::Lru => self
                    .by_rank
                    .iter()
                    .find(|(_, k)| !self.this_frame.contains(k))
                    .copied(),
                FluidOrder::Belady => self
                    .by_rank
                    .iter()
                    .rev()
                    .find(|(_, k)| !self.this_frame.contains(k))
                    .copied(),
            };
            let (rank, k) = victim.expect("unpinned texels cover the shortfall");
            self.by_rank.remove(&(rank, k));
            let ((w, h), _) = self.live.remove(&k).expect("ranked keys are live");
            self.used -= area(w, h);
            effects.push(SideEffect::Evict(k));
        }
        let rank = self.rank();
        self.live.insert(key, ((width, height), rank));
        self.by_rank.insert((rank, key));
        self.used += need;
        self.pin(key, need);
        Some(Spot {
            page: 0,
            x: 0,
            y: 0,
            width,
            height,
        })
    }

    fn pages(&self) -> Vec<PageRow> {
        Vec::new()
    }

    fn occupancy(&self) -> Occupancy {
        Occupancy {
            waste: 0,
            free: self.capacity - self.used,
            cache: self.capacity,
            rounding: 0,
        }
    }
}
