//! The cache driven by a decoded sequence of operations, re-division,
//! compaction and rotation included; with the `checks` feature every
//! mutation runs the invariant checker (which knows slabs and their
//! divisions), panicking on any broken invariant. The configuration comes from the first bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use surfcache::{Atlas, CacheConfig, GapChoice, Layout, Policy, SurfaceCache};

fuzz_target!(|data: &[u8]| {
    if data.len() < 4 {
        return;
    }
    let (head, ops) = data.split_at(4);
    let config = CacheConfig {
        budget_bytes: (64 + usize::from(head[0]) * 8) << 10,
        page_width: [32, 64, 128, 256][usize::from(head[1] & 3)],
        // Rows padded or not: placement must not depend on it.
        row_padding: [0, 3, 8, 17][usize::from(head[0] >> 6)],
        max_width: [32, 64, 128, 256][usize::from(head[1] & 3)],
        max_height: [16, 64, 128, 256][usize::from(head[1] >> 2 & 3)],
        height_step: 1 + u16::from(head[2] & 15),
        layout: match head[2] >> 4 & 3 {
            0 => Layout::Uniform,
            1 => Layout::Perspective { exponent: f32::from(head[3] & 31) / 8.0 },
            2 => Layout::Explicit(vec![(4, 3), (16, 2)]),
            _ => Layout::default(),
        },
        policy: [Policy::Newest, Policy::SumOfAges, Policy::AreaWeighted][usize::from(head[3] >> 5) % 3],
        gap_choice: if head[3] & 64 == 0 { GapChoice::First } else { GapChoice::Smallest },
        search_depth: if head[3] & 128 == 0 { Some(usize::from(head[0] & 7)) } else { None },
        search_pages: usize::from(head[1] >> 4),
        redivide: head[2] & 0x40 != 0,
        rotate: head[2] & 0x80 != 0,
        move_budget: if head[1] & 0x40 != 0 { 4096 } else { 0 },
    };
    // Invalid configurations must be errors, never panics.
    let Ok(mut cache) = SurfaceCache::<u16, u8>::new(config.clone()) else {
        return;
    };
    let mut atlas = Atlas::<u16>::new(config, 1).expect("same config as the cache");
    for op in ops.chunks(4) {
        let [kind, key, w, h] = match *op {
            [a, b, c, d] => [a, b, c, d],
            _ => return,
        };
        let key = u16::from(key) | u16::from(kind & 0x30) << 4;
        match kind & 7 {
            0 => {
                cache.begin_frame();
                atlas.begin_frame();
            }
            1 => {
                assert_eq!(cache.remove(&key), atlas.remove(&key));
            }
            2 => {
                cache.clear();
                atlas.clear();
            }
            _ => {
                let hit = cache.get(&key).is_some();
                assert_eq!(hit, atlas.get(&key).is_some());
                if !hit {
                    let (w, h) = (u16::from(w) + u16::from(kind >> 7), u16::from(h));
                    let c = cache.place(key, w, h);
                    let c_changes = cache.last_changes().to_vec();
                    let a = atlas.insert(key, w, h).map(|a| a.placement);
                    assert_eq!(c, a);
                    // Divisions, moves and evictions: the same, in the same order.
                    assert_eq!(&c_changes[..], atlas.last_changes());
                }
            }
        }
    }
    cache.check_invariants().expect("invariants hold");
});
