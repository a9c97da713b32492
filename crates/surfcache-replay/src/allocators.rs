//! The allocators of this crate behind [`ReplayAllocator`]: ours (`kage`),
//! ours with power-of-two surfaces (`pow2`, the article's comparison), and
//! two references with no geometry at all (`fluid-lru`, `fluid-belady`).

use std::collections::{BTreeSet, HashMap, HashSet};

use surfcache::{Atlas, CacheConfig, ConfigError};

use crate::replay::{Occupancy, PageRow, ReplayAllocator, Spot};
use crate::trace::Request;

/// The KAGE cache (rectangles only), 16-bit texels.
pub struct Kage {
    atlas: Atlas<u64>,
    name: String,
    /// Round sizes up to powers of two; live surfaces' real sizes.
    pow2: Option<HashMap<u64, (u16, u16)>>,
    rounding_waste: u64,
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
        Ok(Kage {
            atlas: Atlas::new(config, 2)?,
            name,
            pow2: None,
            rounding_waste: 0,
        })
    }

    /// Our cache with every surface rounded up to power-of-two sides, as
    /// caches before KAGE did. The rounding counts as waste.
    pub fn pow2(config: CacheConfig) -> Result<Self, ConfigError> {
        let mut k = Kage::new(config)?;
        k.name = "pow2".into();
        k.pow2 = Some(HashMap::new());
        Ok(k)
    }

    /// The cache inside.
    pub fn atlas(&self) -> &Atlas<u64> {
        &self.atlas
    }
}

/// A placement as the log reports it: its slab is the page (one slab per
/// page unless pages are re-divided), `y` its row inside the slab.
fn spot_of(atlas: &Atlas<u64>, p: surfcache::Placement) -> Spot {
    let slab = atlas.slab_of_page(p.page);
    Spot {
        page: slab.index,
        x: u32::from(p.x),
        y: p.y - slab.y,
        width: p.width,
        height: p.height,
    }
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
        let mut s = spot_of(&self.atlas, p);
        if let Some(real) = &self.pow2 {
            (s.width, s.height) = real[&key];
        }
        Some(s)
    }

    fn insert(
        &mut self,
        key: u64,
        width: u16,
        height: u16,
        evicted: &mut Vec<u64>,
        _moved: &mut Vec<(u64, Spot)>,
    ) -> Option<Spot> {
        let (w, h) = match self.pow2 {
            Some(_) => (width.next_power_of_two(), height.next_power_of_two()),
            None => (width, height),
        };
        let a = self.atlas.insert(key, w, h).ok()?;
        evicted.extend_from_slice(a.evicted);
        let placement = a.placement;
        let mut s = spot_of(&self.atlas, placement);
        if let Some(real) = &mut self.pow2 {
            for k in evicted.iter() {
                if let Some((ew, eh)) = real.remove(k) {
                    let (pw, ph) = (ew.next_power_of_two(), eh.next_power_of_two());
                    self.rounding_waste -= area(pw, ph) - area(ew, eh);
                }
            }
            real.insert(key, (width, height));
            self.rounding_waste += area(w, h) - area(width, height);
            (s.width, s.height) = (width, height);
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

    fn occupancy(&self) -> Occupancy {
        let s = self.atlas.stats();
        Occupancy {
            waste: s.waste_texels + self.rounding_waste,
            free: s.free_texels,
            cache: s.cache_texels,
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
        evicted: &mut Vec<u64>,
        _moved: &mut Vec<(u64, Spot)>,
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
            evicted.push(k);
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
        }
    }
}
