//! Corrupt inputs give typed errors, never panics, in bounded time and
//! memory.

mod common;

use std::io::Write;

use surfcache_world::bsp::{Bsp, Lump};
use surfcache_world::{Assets, BspError, FileError, LoadOptions, ReadLimits, SearchPath};

fn set_i32(b: &mut [u8], at: usize, v: i32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn lump_dir(lump: Lump) -> usize {
    8 + lump as usize * 8
}

fn lump_offset(b: &[u8], lump: Lump) -> usize {
    i32::from_le_bytes(b[lump_dir(lump)..lump_dir(lump) + 4].try_into().unwrap()) as usize
}

/// Parses, and if that works prepares: neither may panic.
fn parse_and_prepare(bytes: &[u8]) -> Result<(), BspError> {
    let bsp = Bsp::parse(bytes)?;
    let assets = Assets::none();
    let _ = assets.prepare_bsp("corrupt".into(), bsp, &LoadOptions::default());
    Ok(())
}

#[test]
fn truncated_at_every_offset() {
    let bytes = common::small_bsp().to_bytes();
    for len in (0..bytes.len()).step_by(7).chain([0, 3, 4, 143, 144, 145]) {
        let r = Bsp::parse(&bytes[..len]);
        assert!(r.is_err(), "truncated to {len} of {} parsed", bytes.len());
    }
    assert!(matches!(
        Bsp::parse(&bytes[..100]),
        Err(BspError::TooShort { len: 100 })
    ));
}

#[test]
fn bad_magic_and_version() {
    let mut b = common::small_bsp().to_bytes();
    b[0] = b'X';
    assert!(matches!(Bsp::parse(&b), Err(BspError::BadMagic { .. })));
    let mut b = common::small_bsp().to_bytes();
    set_i32(&mut b, 4, 47);
    assert!(matches!(
        Bsp::parse(&b),
        Err(BspError::BadVersion { version: 47 })
    ));
}

#[test]
fn lumps_out_of_range_and_huge_counts() {
    let good = common::small_bsp().to_bytes();
    for lump in Lump::ALL {
        for (offset, length) in [
            (-1, 4),
            (0, -4),
            (i32::MAX, 4),
            (0, i32::MAX),
            (good.len() as i32 - 4, 8),
        ] {
            let mut b = good.clone();
            set_i32(&mut b, lump_dir(lump), offset);
            set_i32(&mut b, lump_dir(lump) + 4, length);
            match Bsp::parse(&b) {
                Err(BspError::LumpOutOfFile { lump: l, .. }) => assert_eq!(l, lump),
                other => panic!("{lump}: offset {offset} length {length}: {other:?}"),
            }
        }
        if lump.record_size() > 1 {
            let mut b = good.clone();
            set_i32(&mut b, lump_dir(lump) + 4, lump.record_size() as i32 + 1);
            assert!(
                matches!(
                    Bsp::parse(&b),
                    Err(BspError::LumpNotWhole { .. }) | Err(BspError::LumpOutOfFile { .. })
                ),
                "{lump}"
            );
        }
    }
    // Visibility claiming a huge cluster count.
    let mut b = good.clone();
    let vis = lump_offset(&b, Lump::Visibility);
    set_i32(&mut b, vis, i32::MAX);
    assert!(matches!(
        Bsp::parse(&b),
        Err(BspError::BadVisibility { .. })
    ));
}

#[test]
fn negative_and_out_of_range_indices_name_lump_and_record() {
    let good = common::small_bsp().to_bytes();
    let surfaces = lump_offset(&good, Lump::Surfaces);
    let nodes = lump_offset(&good, Lump::Nodes);
    let leafs = lump_offset(&good, Lump::Leafs);
    let leaf_surfaces = lump_offset(&good, Lump::LeafSurfaces);
    let indexes = lump_offset(&good, Lump::Indexes);
    let cases: Vec<(usize, i32, Lump)> = vec![
        (surfaces, -1, Lump::Surfaces),               // shader
        (surfaces + 104, 99, Lump::Surfaces),         // shader of record 1
        (surfaces + 12, -5, Lump::Surfaces),          // first vertex
        (surfaces + 16, i32::MAX, Lump::Surfaces),    // vertex count
        (surfaces + 104 * 2 + 96, 4, Lump::Surfaces), // patch width
        (nodes, -1, Lump::Nodes),                     // plane
        (nodes + 4, i32::MIN, Lump::Nodes),           // child leaf
        (nodes + 8, 5, Lump::Nodes),                  // child node
        (leafs, -7, Lump::Leafs),                     // cluster
        (leafs + 32, -1, Lump::Leafs),                // first leaf surface
        (leafs + 36, 1000, Lump::Leafs),              // leaf surface count
        (leaf_surfaces, -2, Lump::LeafSurfaces),
        (indexes, 4, Lump::Indexes),
    ];
    for (at, value, lump) in cases {
        let mut b = good.clone();
        set_i32(&mut b, at, value);
        let e = Bsp::parse(&b).expect_err("corrupt index accepted");
        let named = match &e {
            BspError::BadIndex { lump: l, .. } | BspError::BadRange { lump: l, .. } => *l,
            BspError::BadPatch { .. } => Lump::Surfaces,
            other => panic!("{other:?}"),
        };
        assert_eq!(named, lump, "{e}");
        assert!(
            e.to_string().contains(lump.name()) || matches!(e, BspError::BadPatch { .. }),
            "{e}"
        );
    }
}

#[test]
fn random_byte_flips_never_panic() {
    let good = common::small_bsp().to_bytes();
    let mut state = 0x1234_5678_9abc_def0u64;
    for _ in 0..3000 {
        let mut b = good.clone();
        for _ in 0..4 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let at = (state % b.len() as u64) as usize;
            b[at] = (state >> 32) as u8;
        }
        let _ = parse_and_prepare(&b);
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("surfcache-world-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_pk3_that_is_not_a_zip() {
    let d = temp_dir("notzip");
    std::fs::write(d.join("pak0.pk3"), b"this is not a zip archive at all").unwrap();
    match SearchPath::open(&d) {
        Err(FileError::Zip { .. }) => {}
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A one-member stored zip; `claimed` overrides the uncompressed size in
/// both headers.
fn stored_zip(name: &str, data: &[u8], claimed: Option<u32>) -> Vec<u8> {
    let size = claimed.unwrap_or(data.len() as u32);
    let crc = crc32(data);
    let mut z = Vec::new();
    let le16 = |z: &mut Vec<u8>, v: u16| z.extend_from_slice(&v.to_le_bytes());
    let le32 = |z: &mut Vec<u8>, v: u32| z.extend_from_slice(&v.to_le_bytes());
    le32(&mut z, 0x0403_4b50);
    for v in [20u16, 0, 0, 0, 0] {
        le16(&mut z, v);
    }
    le32(&mut z, crc);
    le32(&mut z, data.len() as u32);
    le32(&mut z, size);
    le16(&mut z, name.len() as u16);
    le16(&mut z, 0);
    z.extend_from_slice(name.as_bytes());
    z.extend_from_slice(data);
    let cd = z.len() as u32;
    le32(&mut z, 0x0201_4b50);
    for v in [20u16, 20, 0, 0, 0, 0] {
        le16(&mut z, v);
    }
    le32(&mut z, crc);
    le32(&mut z, data.len() as u32);
    le32(&mut z, size);
    le16(&mut z, name.len() as u16);
    for v in [0u16, 0, 0, 0] {
        le16(&mut z, v);
    }
    le32(&mut z, 0);
    le32(&mut z, 0);
    z.extend_from_slice(name.as_bytes());
    let cd_len = z.len() as u32 - cd;
    le32(&mut z, 0x0605_4b50);
    for v in [0u16, 0, 1, 1] {
        le16(&mut z, v);
    }
    le32(&mut z, cd_len);
    le32(&mut z, cd);
    le16(&mut z, 0);
    z
}

#[test]
fn pk3_members_read_and_huge_claims_refused() {
    let d = temp_dir("zip");
    let bsp = common::small_bsp().to_bytes();
    std::fs::File::create(d.join("pak0.pk3"))
        .unwrap()
        .write_all(&stored_zip("maps/small.bsp", &bsp, None))
        .unwrap();
    std::fs::File::create(d.join("pak9.pk3"))
        .unwrap()
        .write_all(&stored_zip("maps/huge.bsp", b"IBSP", Some(0xFFFF_FFF0)))
        .unwrap();
    let search = SearchPath::with_limits(
        &d,
        ReadLimits {
            max_file_bytes: 1 << 20,
        },
    )
    .unwrap();
    assert_eq!(search.read("MAPS/Small.bsp").unwrap(), bsp);
    match search.read("maps/huge.bsp") {
        Err(FileError::TooLarge { .. }) | Err(FileError::Zip { .. }) => {}
        other => panic!("{other:?}"),
    }
    // The cap applies to true sizes too.
    let tight = SearchPath::with_limits(
        &d,
        ReadLimits {
            max_file_bytes: 100,
        },
    )
    .unwrap();
    assert!(matches!(
        tight.read("maps/small.bsp"),
        Err(FileError::TooLarge { .. })
    ));
    assert!(matches!(
        tight.read("maps/none.bsp"),
        Err(FileError::NotFound { .. })
    ));
    // A map through the search path.
    let assets = Assets::new(search);
    assert_eq!(
        assets.map_names(),
        vec!["huge".to_string(), "small".to_string()]
    );
    let prepared = assets.prepare("small", &LoadOptions::default()).unwrap();
    assert_eq!(prepared.pieces.len(), 4);
    let _ = std::fs::remove_dir_all(&d);
}

/// Writes the bad-input corpus of `tests/bad-input/` (at the repository
/// root) when `SURFCACHE_BLESS=1`; the CLI's `bad_input` test runs every
/// file of it through the `surfcache` binary. Otherwise checks that the
/// committed corpus is what this writes.
#[test]
fn bad_input_corpus_is_current() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input");
    let good = common::small_bsp().to_bytes();
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for len in [
        0,
        3,
        100,
        144,
        good.len() / 3,
        good.len() / 2,
        good.len() - 16,
    ] {
        files.push((format!("maps/truncated-at-{len}.bsp"), good[..len].to_vec()));
    }
    let mut b = good.clone();
    b[0] = b'X';
    files.push(("maps/bad-magic.bsp".into(), b));
    let mut b = good.clone();
    set_i32(&mut b, 4, 47);
    files.push(("maps/bad-version.bsp".into(), b));
    for lump in [
        Lump::Vertices,
        Lump::Surfaces,
        Lump::Lightmaps,
        Lump::Visibility,
    ] {
        let mut b = good.clone();
        set_i32(&mut b, lump_dir(lump), i32::MAX);
        files.push((
            format!("maps/{}-offset-past-end.bsp", lump.name().replace(' ', "-")),
            b,
        ));
        let mut b = good.clone();
        set_i32(&mut b, lump_dir(lump) + 4, i32::MAX);
        files.push((
            format!("maps/{}-huge-length.bsp", lump.name().replace(' ', "-")),
            b,
        ));
        let mut b = good.clone();
        set_i32(&mut b, lump_dir(lump), -1);
        files.push((
            format!("maps/{}-negative-offset.bsp", lump.name().replace(' ', "-")),
            b,
        ));
    }
    let surfaces = lump_offset(&good, Lump::Surfaces);
    let leafs = lump_offset(&good, Lump::Leafs);
    let vis = lump_offset(&good, Lump::Visibility);
    for (name, at, value) in [
        ("surface-negative-shader", surfaces, -1),
        ("surface-vertices-before-array", surfaces + 12, -5),
        ("surface-vertices-past-array", surfaces + 16, i32::MAX),
        ("surface-missing-lightmap", surfaces + 28, 7),
        ("patch-even-width", surfaces + 104 * 2 + 96, 4),
        ("leaf-negative-cluster", leafs, -7),
        ("leaf-surfaces-past-array", leafs + 36, 1000),
        ("visibility-huge-cluster-count", vis, i32::MAX),
    ] {
        let mut b = good.clone();
        set_i32(&mut b, at, value);
        files.push((format!("maps/{name}.bsp"), b));
    }
    // Broken texture coordinates: a vertex's st far out (thousands of
    // repeats over a few units) must be clamped, not turned into texels.
    let verts = lump_offset(&good, Lump::Vertices);
    let mut b = good.clone();
    b[verts + 12..verts + 16].copy_from_slice(&1.0e7f32.to_le_bytes());
    files.push(("maps/texcoords-thousands-of-repeats.bsp".into(), b));
    let mut b = good.clone();
    b[verts + 12..verts + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    files.push(("maps/texcoords-nan.bsp".into(), b));
    // Archives, each in a folder of its own to be used as --base.
    files.push((
        "pk3/not-a-zip/pak0.pk3".into(),
        b"this is not a zip archive".to_vec(),
    ));
    let zip = stored_zip("maps/oa_dm1.bsp", &good, None);
    files.push((
        "pk3/truncated-zip/pak0.pk3".into(),
        zip[..zip.len() / 2].to_vec(),
    ));
    files.push((
        "pk3/zip-bomb/pak0.pk3".into(),
        stored_zip("maps/oa_dm1.bsp", b"IBSP", Some(0xFFFF_FFF0)),
    ));
    // Traces.
    for (name, text) in [
        ("empty", ""),
        ("no-header", "0,1,4,4\n"),
        ("width-zero", "frame,key,width,height\n0,1,0,4\n"),
        ("height-257", "frame,key,width,height\n0,1,4,257\n"),
        ("negative-key", "frame,key,width,height\n0,-1,4,4\n"),
        (
            "frames-decrease",
            "frame,key,width,height\n5,1,4,4\n4,1,4,4\n",
        ),
        ("missing-field", "frame,key,width,height\n0,1,4\n"),
        ("extra-field", "frame,key,width,height\n0,1,4,4,4\n"),
        (
            "key-overflows",
            "frame,key,width,height\n0,18446744073709551616,4,4\n",
        ),
    ] {
        files.push((format!("traces/{name}.csv"), text.as_bytes().to_vec()));
    }
    let mut long = b"frame,key,width,height\n0,".to_vec();
    long.extend(std::iter::repeat_n(b'7', 100_000));
    files.push(("traces/endless-line.csv".into(), long));
    files.push((
        "traces/binary.csv".into(),
        (0..=255u8).cycle().take(4096).collect(),
    ));

    let bless = std::env::var_os("SURFCACHE_BLESS").is_some();
    for (name, data) in &files {
        let path = root.join(name);
        if bless {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, data).unwrap();
        } else {
            let committed = std::fs::read(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (run with SURFCACHE_BLESS=1)", path.display()));
            assert!(
                &committed == data,
                "{name} is stale: run with SURFCACHE_BLESS=1"
            );
        }
    }
}
