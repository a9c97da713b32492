//! Corrupt inputs give typed errors, never panics, in bounded time and
//! memory.

mod common;

use std::io::Write;

use surfcache_world::bsp::{Bsp, Lump, SurfaceType};
use surfcache_world::glam::Vec3;
use surfcache_world::tour::scene_tour;
use surfcache_world::{
    Assets, BspError, FileError, LoadOptions, PrepareLimits, ReadLimits, Scene, SearchPath,
    Warning, WorldError,
};

fn set_i32(b: &mut [u8], at: usize, v: i32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn lump_dir(lump: Lump) -> usize {
    8 + lump as usize * 8
}

fn lump_offset(b: &[u8], lump: Lump) -> usize {
    i32::from_le_bytes(b[lump_dir(lump)..lump_dir(lump) + 4].try_into().unwrap()) as usize
}

/// Parses, and if that works the whole preparation: the pieces, `finish`
/// (illumination maps, the solid grid) and the camera tour. Nothing may
/// panic; the scene comes back when there is one.
fn parse_and_prepare(bytes: &[u8]) -> Result<Option<Scene>, BspError> {
    let bsp = Bsp::parse(bytes)?;
    let assets = Assets::none();
    let options = LoadOptions::default();
    let Ok(prepared) = assets.prepare_bsp("corrupt".into(), bsp, &options) else {
        return Ok(None);
    };
    let (scene, _) = assets.finish(prepared, &options);
    let _ = scene_tour(&scene);
    Ok(Some(scene))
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

/// Absurd geometry loads (its far parts left out of the solid grid and the
/// pieces), or, where surfaces share one range hundreds of times, is
/// refused from the surface that passes the limit; the grid of what loads
/// is no wider than the world.
#[test]
fn absurd_geometry_is_bounded_or_refused() {
    for (name, bsp) in absurd_geometry() {
        match parse_and_prepare(&bsp.to_bytes()) {
            Ok(Some(scene)) => {
                let (lo, hi) = scene.solid.bounds();
                assert!(
                    lo.abs().max(hi.abs()).max_element() <= 65536.0 + 2.0,
                    "{name}: solid bounds {lo} {hi}"
                );
                assert!(!name.starts_with("shared-"), "{name} loaded");
            }
            Ok(None) => panic!("{name}: not prepared"),
            Err(BspError::Overshared { what, record, .. }) => {
                assert!(name.starts_with("shared-"), "{name}: {what} at {record}");
                assert_eq!(what, "vertices", "{name}");
            }
            Err(e) => assert!(name.starts_with("patch-65537"), "{name}: {e}"),
        }
    }
    // The far patch's slabs are left out; the map's other surfaces stay.
    let (_, far) = absurd_geometry().swap_remove(0);
    let scene = parse_and_prepare(&far.to_bytes()).unwrap().unwrap();
    assert!(!scene.pieces.is_empty());
    assert!(
        scene.solid.brush_count()
            < parse_and_prepare(&common::small_bsp().to_bytes())
                .unwrap()
                .unwrap()
                .solid
                .brush_count()
    );
}

/// Surfaces sharing one vertex range many times, or one long index list
/// each with vertices of its own, are refused naming the surface where the
/// sum passes the limit; an index list shared as compiled maps share them
/// is read.
#[test]
fn shared_ranges_are_bounded() {
    let mut b = common::small_bsp();
    let copy = b.surfaces[0];
    b.surfaces.extend(std::iter::repeat_n(copy, 20));
    match Bsp::parse(&b.to_bytes()) {
        Err(
            e @ BspError::Overshared {
                what: "vertices",
                record: 7,
                ..
            },
        ) => {
            assert!(e.to_string().starts_with("lump surfaces, record 7"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // A list of 300 indexes (one triangle a hundred times over), used by
    // surfaces of three vertices each.
    let with_lists = |surfaces: usize| {
        let mut b = common::small_bsp();
        let first_index = b.indexes.len() as i32;
        b.indexes.extend([0, 1, 2].repeat(100));
        for _ in 0..surfaces {
            let mut s = b.surfaces[0];
            (s.first_vertex, s.num_vertices) = (b.vertices.len() as i32, 3);
            (s.first_index, s.num_indexes) = (first_index, 300);
            b.vertices.extend(b.vertices[..3].to_vec());
            b.surfaces.push(s);
        }
        Bsp::parse(&b.to_bytes())
    };
    with_lists(1).expect("one surface of a long list");
    assert!(matches!(
        with_lists(10),
        Err(BspError::Overshared {
            what: "indexes",
            ..
        })
    ));
}

/// Images whose 18-byte headers each declare the largest size: the map's
/// textures stay within their budget of texels (the rest are checkers of
/// the placeholder size, warned), and so does what `finish` decodes or
/// puts in their place.
#[test]
fn texture_headers_declaring_the_largest_size_stay_within_the_budget() {
    use surfcache_world::bsp::BspShader;
    use surfcache_world::load::{MAX_TEXTURE_TEXELS, PLACEHOLDER_SIZE};
    let d = temp_dir("texture-budget");
    std::fs::create_dir_all(d.join("textures/huge")).unwrap();
    let mut b = common::small_bsp();
    for i in 0..20 {
        let mut tga = vec![0u8, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0];
        tga.extend_from_slice(&4096u16.to_le_bytes());
        tga.extend_from_slice(&4096u16.to_le_bytes());
        tga.extend_from_slice(&[24, 0x20]);
        std::fs::write(d.join(format!("textures/huge/{i}.tga")), tga).unwrap();
        b.shaders.push(BspShader {
            name: format!("textures/huge/{i}"),
            surface_flags: 0,
            content_flags: 1,
        });
        let mut s = b.surfaces[0];
        s.shader = i + 1;
        s.first_vertex = b.vertices.len() as i32;
        b.vertices.extend(b.vertices[..4].to_vec());
        b.surfaces.push(s);
    }
    let assets = Assets::open(&d).unwrap();
    let options = LoadOptions::default();
    let prepared = assets
        .prepare_bsp("huge".into(), Bsp::parse(&b.to_bytes()).unwrap(), &options)
        .unwrap();
    let area = |w: u32, h: u32| u64::from(w) * u64::from(h);
    let declared: u64 = prepared
        .textures
        .iter()
        .map(|t| area(t.width, t.height))
        .sum();
    assert!(declared <= MAX_TEXTURE_TEXELS, "{declared}");
    let full = prepared.textures.iter().filter(|t| t.width == 4096).count();
    // The small map's own texture (a placeholder) and three of the largest.
    assert_eq!(full, 3);
    assert_eq!(
        prepared
            .textures
            .iter()
            .filter(|t| t.width == PLACEHOLDER_SIZE)
            .count(),
        18
    );
    assert_eq!(prepared.warnings.count(Warning::BadTexture), 17);
    let (scene, _) = assets.finish(prepared, &options);
    let decoded: u64 = scene
        .textures
        .iter()
        .map(|t| area(t.texture.width(), t.texture.height()))
        .sum();
    assert!(decoded <= MAX_TEXTURE_TEXELS, "{decoded}");
    let _ = std::fs::remove_dir_all(&d);
}

/// More pieces or light samples than a map may have is an error naming
/// the map, before any illumination map is built.
#[test]
fn too_many_pieces_or_light_samples_is_an_error_naming_the_map() {
    // Faces 60 000 units square at 1000 repeats: each is scaled down to
    // the face limit, about a thousand pieces.
    let mut b = common::small_bsp();
    for (i, v) in b.vertices[..4].iter_mut().enumerate() {
        let corner = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)][i];
        v.position = Vec3::new(corner.0 * 60000.0, corner.1 * 60000.0, 0.0);
        v.st = [corner.0 * 1000.0, corner.1 * 1000.0].into();
    }
    let (copy, corners) = (b.surfaces[0], b.vertices[..4].to_vec());
    for k in 0..10 {
        let mut s = copy;
        s.first_vertex = b.vertices.len() as i32;
        b.vertices.extend(corners.iter().map(|v| {
            let mut v = *v;
            v.position.z += k as f32 * 64.0;
            v
        }));
        b.surfaces.push(s);
    }
    let assets = Assets::none();
    let prepare = |limits: PrepareLimits| {
        let options = LoadOptions {
            limits,
            ..LoadOptions::default()
        };
        assets.prepare_bsp("many".into(), Bsp::parse(&b.to_bytes()).unwrap(), &options)
    };
    let all = prepare(PrepareLimits::default()).expect("within the default limits");
    let pieces = all.pieces.len();
    assert!(pieces > 10_000, "{pieces}");
    prepare(PrepareLimits {
        pieces,
        ..PrepareLimits::default()
    })
    .expect("at the limit");
    for (what, limits) in [
        (
            "pieces",
            PrepareLimits {
                pieces: pieces / 2,
                ..PrepareLimits::default()
            },
        ),
        (
            "light samples",
            PrepareLimits {
                light_samples: 1000,
                ..PrepareLimits::default()
            },
        ),
    ] {
        match prepare(limits) {
            Err(e @ WorldError::TooLarge { what: w, .. }) => {
                assert_eq!(w, what);
                assert!(e.to_string().starts_with("map `many`: "), "{e}")
            }
            Err(e) => panic!("{e}"),
            Ok(p) => panic!("{what}: {} pieces prepared", p.pieces.len()),
        }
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

/// The small map with one change each that its reader accepts but that
/// describes absurd geometry: a curved patch's control vertex moved far out
/// (the first: the far patch) or to a value that is no number, a
/// patch and a face as wide as the world, copied a hundred times or shared
/// by hundreds of surfaces, a patch of thousands of control points, a face
/// and a spawn point far out.
fn absurd_geometry() -> Vec<(String, Bsp)> {
    let good = common::small_bsp();
    let patch = good
        .surfaces
        .iter()
        .position(|s| s.surface_type == SurfaceType::Patch)
        .expect("the small map has a patch");
    let first = good.surfaces[patch].first_vertex as usize;
    let mut out = Vec::new();
    for (name, p) in [
        ("patch-vertex-at-1e8", Vec3::new(1e8, 1e8, 8.0)),
        ("patch-vertex-at-1e6", Vec3::new(1e6, 1e6, 8.0)),
        ("patch-vertex-at-minus-1e8", Vec3::splat(-1e8)),
        ("patch-vertex-at-3e38", Vec3::new(3e38, -3e38, 3e38)),
        ("patch-vertex-nan", Vec3::new(f32::NAN, 0.0, 8.0)),
        ("patch-vertex-infinite", Vec3::new(f32::INFINITY, 0.0, 8.0)),
    ] {
        let mut b = good.clone();
        b.vertices[first].position = p;
        out.push((name.to_string(), b));
    }
    // The patch's corners at the edges of the world (±60 000, inside its
    // limit), the patch drawn by 400 surfaces that share its vertices.
    let mut b = good.clone();
    for r in 0..3 {
        for c in 0..3 {
            let v = &mut b.vertices[first + r * 3 + c];
            v.position = Vec3::new(c as f32 - 1.0, r as f32 - 1.0, 0.0) * 60000.0
                + Vec3::Z * (r * c) as f32 * 1000.0;
        }
    }
    out.push(("patch-across-the-world".to_string(), b.clone()));
    out.push(("shared-patch-400-surfaces".to_string(), {
        let mut b = b.clone();
        let copy = b.surfaces[patch];
        b.surfaces.extend(std::iter::repeat_n(copy, 400));
        b
    }));
    // 100 more copies of it, each with vertices of its own (each slab as
    // wide as half the world).
    let (copy, control) = (b.surfaces[patch], b.vertices[first..first + 9].to_vec());
    for k in 0..100 {
        let mut s = copy;
        s.first_vertex = b.vertices.len() as i32;
        b.vertices.extend(control.iter().map(|v| {
            let mut v = *v;
            v.position.z += k as f32 * 64.0;
            v
        }));
        b.surfaces.push(s);
    }
    out.push(("patch-across-the-world-100-copies".to_string(), b));
    // A patch of 3 x 1001 control points, a strip 32 000 units long.
    let mut b = good.clone();
    let template = b.vertices[first];
    let strip: Vec<_> = (0..1001)
        .flat_map(|r| {
            (0..3).map(move |c| {
                let mut v = template;
                v.position = Vec3::new(c as f32 * 16.0, r as f32 * 32.0 - 16000.0, 8.0);
                v.st = [c as f32 / 4.0, r as f32 / 4.0].into();
                v
            })
        })
        .collect();
    let s = &mut b.surfaces[patch];
    s.first_vertex = b.vertices.len() as i32;
    s.num_vertices = strip.len() as i32;
    (s.patch_width, s.patch_height) = (3, 1001);
    b.vertices.extend(strip);
    out.push(("patch-3x1001".to_string(), b));
    // A patch whose claimed size overflows 32 bits (refused by the reader).
    let mut b = good.clone();
    (
        b.surfaces[patch].patch_width,
        b.surfaces[patch].patch_height,
    ) = (65537, 65537);
    out.push(("patch-65537x65537".to_string(), b));
    // A planar face with a vertex far out, and the same face drawn by 400
    // surfaces.
    let mut b = good.clone();
    b.vertices[1].position = Vec3::new(1e8, 0.0, 0.0);
    out.push(("face-vertex-at-1e8".to_string(), b));
    let mut b = good.clone();
    for (i, v) in b.vertices[..4].iter_mut().enumerate() {
        let corner = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)][i];
        v.position = Vec3::new(corner.0 * 60000.0, corner.1 * 60000.0, 0.0);
        v.st = [corner.0 * 1000.0, corner.1 * 1000.0].into();
    }
    out.push(("shared-face-400-surfaces".to_string(), {
        let mut b = b.clone();
        let copy = b.surfaces[0];
        b.surfaces.extend(std::iter::repeat_n(copy, 400));
        b
    }));
    let (copy, corners) = (b.surfaces[0], b.vertices[..4].to_vec());
    for k in 0..100 {
        let mut s = copy;
        s.first_vertex = b.vertices.len() as i32;
        b.vertices.extend(corners.iter().map(|v| {
            let mut v = *v;
            v.position.z += k as f32 * 64.0;
            v
        }));
        b.surfaces.push(s);
    }
    out.push(("face-across-the-world-100-copies".to_string(), b));
    // A spawn point far outside the map, one at no number.
    for (name, origin) in [
        ("spawn-at-1e30", "1e30 1e30 24"),
        ("spawn-at-nan", "nan 0 24"),
    ] {
        let mut b = good.clone();
        b.entities = b.entities.replacen("32 32 24", origin, 1);
        assert_ne!(b.entities, good.entities);
        out.push((name.to_string(), b));
    }
    out
}

const README_HEAD: &str = "# Bad input

Files that must end in a clear error or load with a warning, never a panic,
an abort or an allocation the file does not justify. They are written by
`crates/surfcache-world/tests/corrupt.rs` (`bad_input_corpus_is_current`,
with `SURFCACHE_BLESS=1`; this list too) from the small map of its
`tests/common`, and `crates/surfcache-cli/tests/bad_input.rs` runs each
through the `surfcache` binary under a memory cap: every map through
`inspect --json`, `inspect --scene` and a two-frame `run`, every archive
folder as `--base`, every trace through `replay`.

| file | what it is, and what must happen |
|---|---|
";

/// The README line of a corpus file: what is wrong with it and what the
/// commands must make of it.
fn what_it_is(name: &str) -> String {
    let stem = name
        .rsplit('/')
        .next()
        .unwrap()
        .trim_end_matches(".bsp")
        .trim_end_matches(".csv");
    let refused = "refused, naming the file";
    if let Some(len) = stem.strip_prefix("truncated-at-") {
        return format!("the small map cut to its first {len} bytes: {refused}");
    }
    for (suffix, what) in [
        ("-offset-past-end", "starts past the end of the file"),
        ("-huge-length", "claims 2³¹ − 1 bytes"),
        ("-negative-offset", "starts at offset −1"),
    ] {
        if let Some(lump) = stem.strip_suffix(suffix) {
            return format!("the {} lump {what}: {refused}", lump.replace('-', " "));
        }
    }
    let warned = "loads, the bad vertices counted in `inspect`'s warnings";
    let clean = "loads or is refused, never an abort: the solid grid, the pieces \
                 and the tour stay bounded";
    match stem {
        "bad-magic" => format!("does not start with `IBSP`: {refused}"),
        "bad-version" => format!("IBSP version 47 (Quake 3's is 46): {refused}"),
        "surface-negative-shader" => format!("a surface with shader −1: {refused}"),
        "surface-vertices-before-array" => format!("a surface's first vertex at −5: {refused}"),
        "surface-vertices-past-array" => format!("a surface with 2³¹ − 1 vertices: {refused}"),
        "surface-missing-lightmap" => format!("a surface with light map 7 of 1: {refused}"),
        "patch-even-width" => format!("a patch 4 control points wide: {refused}"),
        "leaf-negative-cluster" => format!("a leaf in cluster −7: {refused}"),
        "leaf-surfaces-past-array" => format!("a leaf listing 1000 surfaces of 3: {refused}"),
        "visibility-huge-cluster-count" => {
            format!("visibility claiming 2³¹ − 1 clusters: {refused}")
        }
        "texcoords-thousands-of-repeats" => {
            format!("a vertex's `s` of 10⁷ repeats over a few units: {warned}")
        }
        "texcoords-nan" => format!("a vertex's `s` not a number: {warned}"),
        "patch-vertex-at-1e8" => format!(
            "a patch control vertex moved to (10⁸, 10⁸) (it aborted on a 14 TB solid grid): {clean}"
        ),
        "patch-vertex-at-1e6" => format!("a patch control vertex at (10⁶, 10⁶): {clean}"),
        "patch-vertex-at-minus-1e8" => {
            format!("a patch control vertex at −10⁸ on each axis: {clean}")
        }
        "patch-vertex-at-3e38" => {
            format!("a patch control vertex near the largest float (products overflow): {clean}")
        }
        "patch-vertex-nan" => format!("a patch control vertex with `x` not a number: {clean}"),
        "patch-vertex-infinite" => format!("a patch control vertex with `x` infinite: {clean}"),
        "patch-across-the-world" => {
            format!("a patch whose corners are at ±60 000, the edges of the world: {clean}")
        }
        "patch-across-the-world-100-copies" => {
            format!("that patch and 100 copies above it, each with vertices of its own: {clean}")
        }
        "shared-patch-400-surfaces" => {
            format!("that patch drawn by 400 more surfaces that share its vertices: {refused}")
        }
        "shared-face-400-surfaces" => format!(
            "a face 60 000 units square at 1000 repeats, drawn by 400 more surfaces that share its vertices: {refused}"
        ),
        "patch-3x1001" => format!("a patch of 3 × 1001 control points, 32 000 units long: {clean}"),
        "patch-65537x65537" => {
            format!("a patch claiming 65 537 × 65 537 control points (over 2³² in all): {refused}")
        }
        "face-vertex-at-1e8" => format!("a planar face with a vertex at x = 10⁸: {clean}"),
        "face-across-the-world-100-copies" => {
            format!("a face 60 000 units square at 1000 repeats and 100 copies above it: {clean}")
        }
        "spawn-at-1e30" => format!("a spawn point at (10³⁰, 10³⁰): {clean}"),
        "spawn-at-nan" => format!("a spawn point whose `x` is not a number: {clean}"),
        "pak0.pk3" => match name {
            "pk3/not-a-zip/pak0.pk3" => format!("a `pak0.pk3` that is text, not a zip: {refused}"),
            "pk3/truncated-zip/pak0.pk3" => format!("a zip cut in half: {refused}"),
            "pk3/zip-bomb/pak0.pk3" => {
                format!("a map member claiming 4 GiB uncompressed: {refused} before reading it")
            }
            _ => panic!("{name}: no README line"),
        },
        "empty" => "an empty trace: refused, naming the line".into(),
        "no-header" => "a trace without its header line: refused, naming the line".into(),
        "width-zero" => "a request 0 texels wide: refused, naming the line".into(),
        "height-257" => "a request 257 texels high: refused, naming the line".into(),
        "negative-key" => "a key of −1: refused, naming the line".into(),
        "frames-decrease" => "frame numbers going back: refused, naming the line".into(),
        "missing-field" => "a row of three fields: refused, naming the line".into(),
        "extra-field" => "a row of five fields: refused, naming the line".into(),
        "key-overflows" => "a key of 2⁶⁴: refused, naming the line".into(),
        "endless-line" => "a row of 100 000 digits: refused, naming the line".into(),
        "binary" => "4096 bytes of every value: refused, naming the line".into(),
        _ => panic!("{name}: no README line (add one to `what_it_is`)"),
    }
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
    // Absurd geometry, which the reader accepts: sizes derived from it (the
    // solid grid, the tour's lattice, the pieces and their illumination
    // maps) must be bounded before anything is allocated.
    for (name, bsp) in absurd_geometry() {
        files.push((format!("maps/{name}.bsp"), bsp.to_bytes()));
    }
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

    let mut readme = String::from(README_HEAD);
    for (name, _) in &files {
        readme.push_str(&format!("| `{name}` | {} |\n", what_it_is(name)));
    }
    files.push(("README.md".into(), readme.into_bytes()));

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
