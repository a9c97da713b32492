//! The writers in surface coordinates (`SurfaceMut::texel_mut`,
//! `write_row`, `fill_with`) and the pages by index, against a model: every
//! live surface's texels, by `(u, v)`, whatever the cache stored rotated,
//! moved or evicted.

use std::collections::HashMap;

use proptest::prelude::*;
use surfcache::{CacheConfig, Change, Placement, SurfaceCache, SurfaceMut};

/// How a surface's texels are written.
#[derive(Clone, Copy, Debug)]
enum Writer {
    TexelMut,
    WriteRow,
    FillWith,
    /// Placed, then written through `pages_by_index_mut`.
    Pages,
    /// Placed, then written through `page_mut`.
    Page,
}

#[derive(Clone, Debug)]
enum Op {
    Frame,
    Insert {
        key: u8,
        width: u16,
        height: u16,
        writer: Writer,
    },
}

fn op() -> impl Strategy<Value = Op> {
    let writer = prop_oneof![
        Just(Writer::TexelMut),
        Just(Writer::WriteRow),
        Just(Writer::FillWith),
        Just(Writer::Pages),
        Just(Writer::Page),
    ];
    prop_oneof![
        1 => Just(Op::Frame),
        8 => (1u8..120, 1u16..=256, 1u16..=64, any::<bool>(), writer).prop_map(
            |(key, long, short, wide, writer)| {
                // Slivers both ways, so that some are stored rotated.
                let short = short % 12 + 1;
                let (width, height) = if wide { (long, short) } else { (short, long) };
                Op::Insert { key, width, height, writer }
            }
        ),
    ]
}

/// The texel the model holds at `(u, v)` of `key`'s surface, written on
/// the `salt`-th insertion: unique over keys, salts and coordinates.
fn texel(key: u8, salt: u32, u: u16, v: u16) -> u32 {
    (salt & 0xff) << 24 | u32::from(key) << 16 | u32::from(u) << 8 | u32::from(v)
}

fn write(s: &mut SurfaceMut<'_, u32>, writer: Writer, key: u8, salt: u32) {
    let (w, h) = s.size();
    match writer {
        Writer::TexelMut => {
            for v in 0..h {
                for u in 0..w {
                    *s.texel_mut(u, v) = texel(key, salt, u, v);
                }
            }
        }
        Writer::WriteRow | Writer::Pages | Writer::Page => {
            for v in 0..h {
                let row: Vec<u32> = (0..w).map(|u| texel(key, salt, u, v)).collect();
                s.write_row(v, &row);
            }
        }
        Writer::FillWith => s.fill_with(|u, v| texel(key, salt, u, v)),
    }
}

/// Every live surface holds the model's texels, read both through
/// `Surface::texel` and from the arena by the placement's rule; the rows'
/// padding holds nothing.
fn check(cache: &SurfaceCache<u8, u32>, model: &HashMap<u8, (u16, u16, u32)>) {
    assert_eq!(cache.len(), model.len());
    let stride = cache.stride();
    let arena = cache.arena();
    for (&key, &(w, h, salt)) in model {
        let s = cache.peek(&key).expect("a live key");
        assert_eq!(s.size(), (w, h), "key {key}");
        let p: Placement = s.placement;
        for v in 0..h {
            for u in 0..w {
                let want = texel(key, salt, u, v);
                assert_eq!(*s.texel(u, v), want, "key {key} ({u}, {v}) of {p:?}");
                let (col, row) = if p.rotated { (v, u) } else { (u, v) };
                let at = (p.y as usize + usize::from(row)) * stride + usize::from(p.x + col);
                assert_eq!(arena[at], want, "key {key} ({u}, {v}) in the arena");
            }
        }
    }
    let width = usize::from(cache.config().page_width);
    for row in arena.chunks(stride) {
        assert!(row[width..].iter().all(|&t| t == 0), "padding written");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn writers_in_surface_coordinates_match_a_model(
        ops in proptest::collection::vec(op(), 1..60)
    ) {
        let mut cache: SurfaceCache<u8, u32> =
            SurfaceCache::new(CacheConfig::with_budget(512 << 10)).unwrap();
        let mut model: HashMap<u8, (u16, u16, u32)> = HashMap::new();
        cache.begin_frame();
        for (salt, op) in ops.into_iter().enumerate() {
            let salt = salt as u32;
            let Op::Insert { key, width, height, writer } = op else {
                cache.begin_frame();
                continue;
            };
            let placed = match writer {
                Writer::Pages | Writer::Page => cache.place(key, width, height).ok(),
                _ => cache.insert(key, width, height).ok().map(|mut s| {
                    write(&mut s, writer, key, salt);
                    s.placement
                }),
            };
            // What the placement threw out; refused, the key's old surface
            // is kept or gone as the cache says.
            if placed.is_some() || !cache.contains(&key) {
                model.remove(&key);
            }
            for change in cache.last_changes() {
                if let Change::Evicted(gone) = change {
                    model.remove(gone);
                }
            }
            let Some(p) = placed else { continue };
            match writer {
                Writer::Pages => {
                    let mut pages = cache.pages_by_index_mut();
                    let mut s = pages.surface(&p).expect("its page");
                    write(&mut s, writer, key, salt);
                    // A page taken is gone from the collection.
                    prop_assert!(pages.take(p.page).is_some());
                    prop_assert!(pages.take(p.page).is_none());
                    prop_assert!(pages.surface(&p).is_none());
                }
                Writer::Page => {
                    let mut page = cache.page_mut(p.page).expect("its page");
                    write(&mut page.surface(&p), writer, key, salt);
                }
                _ => {}
            }
            let stored = if p.rotated { (height, width) } else { (width, height) };
            prop_assert_eq!((p.width, p.height), stored);
            model.insert(key, (width, height, salt));
            check(&cache, &model);
        }
    }
}

#[test]
fn a_sliver_is_stored_rotated_by_default_and_written_in_surface_coordinates() {
    let mut cache: SurfaceCache<u8, u32> = SurfaceCache::new(CacheConfig::default()).unwrap();
    cache.begin_frame();
    // A wide sliver goes to a tall page standing up (CacheConfig::rotate).
    let p = cache.place(1, 200, 3).unwrap();
    assert!(p.rotated, "{p:?}");
    assert_eq!((p.width, p.height), (3, 200));
    let mut page = cache.page_mut(p.page).unwrap();
    let mut s = page.surface(&p);
    assert_eq!(s.size(), (200, 3));
    let row: Vec<u32> = (1..=200).collect();
    s.write_row(2, &row);
    *s.texel_mut(199, 0) = 5;
    let s = cache.peek(&1).unwrap();
    assert_eq!(
        (*s.texel(0, 2), *s.texel(199, 2), *s.texel(199, 0)),
        (1, 200, 5)
    );
    // The surface's row 2 is stored column 2: texel (u, 2) at row u.
    assert_eq!(s.texels[2], 1);
    assert_eq!(s.texels[199 * s.stride + 2], 200);
    assert_eq!(s.texels[199 * s.stride], 5);
}

#[test]
fn pages_by_index_are_the_pages_in_row_order() {
    let mut cache: SurfaceCache<u32, u16> = SurfaceCache::new(CacheConfig::default()).unwrap();
    cache.begin_frame();
    for key in 0..300u32 {
        let _ = cache.place(key, 1 + (key * 37 % 200) as u16, 1 + (key * 11 % 90) as u16);
    }
    let rows: Vec<(u32, u32, u16)> = cache
        .pages_mut()
        .iter()
        .map(|p| (p.index, p.y, p.height))
        .collect();
    assert!(rows.len() > 3);
    for &(index, y, height) in &rows {
        let page = cache.page_mut(index).unwrap();
        assert_eq!((page.index, page.y, page.height), (index, y, height));
        assert_eq!(page.texels.len(), usize::from(height) * page.stride);
    }
    let mut by_index: Vec<_> = cache
        .pages_by_index_mut()
        .into_pages()
        .map(|p| (p.index, p.y, p.height))
        .collect();
    assert!(by_index.windows(2).all(|w| w[0].0 < w[1].0));
    by_index.sort_by_key(|p| p.1);
    assert_eq!(by_index, rows);
    let missing = rows.iter().map(|r| r.0).max().unwrap() + 1;
    assert!(cache.page_mut(missing).is_none());
    assert!(cache.pages_by_index_mut().get_mut(missing).is_none());
}
