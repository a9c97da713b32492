//! Drives a cache with a fixed workload, for instruction counts under
//! `valgrind --tool=callgrind`: `ops MB HITS MISSES`. Fills the cache with
//! small surfaces, then does HITS lookups of live keys and MISSES
//! placements of new ones; the difference of two runs gives the cost of one
//! operation.

use surfcache::{Atlas, CacheConfig};

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers: MB HITS MISSES"))
        .collect();
    let [mb, hits, misses] = args[..] else {
        panic!("usage: ops MB HITS MISSES");
    };
    let mut atlas: Atlas<u64> =
        Atlas::new(CacheConfig::with_budget((mb as usize) << 20), 2).unwrap();
    let size = |k: u64| {
        let h = k.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (4 + (h % 29) as u16, 4 + ((h >> 8) % 29) as u16)
    };
    let fill = (mb << 20) / 2 / 300;
    for k in 0..fill {
        if k % 500 == 0 {
            atlas.begin_frame();
        }
        let (w, h) = size(k);
        let _ = atlas.insert(k, w, h);
    }
    atlas.begin_frame();
    let live: Vec<u64> = (0..fill).filter(|k| atlas.peek(k).is_some()).collect();
    let mut found = 0u64;
    for i in 0..hits {
        let k = live[(i.wrapping_mul(0x9e37_79b9) % live.len() as u64) as usize];
        found += u64::from(atlas.get(&k).is_some());
    }
    for i in 0..misses {
        if i % 500 == 0 {
            atlas.begin_frame();
        }
        let k = (1 << 40) + i;
        let (w, h) = size(k);
        found += u64::from(atlas.get(&k).is_some());
        let _ = atlas.insert(k, w, h);
    }
    println!("{found} {}", atlas.len());
}
