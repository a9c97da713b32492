//! External light maps of a small map written by hand: found beside the
//! map and read at their own size, and the bad ones of the corpus
//! (`tests/bad-input/lightmaps/`) warned about and lit flat, never a
//! panic or an allocation the file does not justify.

mod common;

use std::path::Path;

use surfcache_world::bsp::Lightmap;
use surfcache_world::fixtures::tga;
use surfcache_world::{Assets, LoadOptions, Warning};

/// The small map with its light map taken out of the lump, as bytes.
fn small_external() -> Vec<u8> {
    let mut bsp = common::small_bsp();
    bsp.lightmaps.clear();
    bsp.to_bytes()
}

/// The corpus of bad light maps: each a folder with `maps/small.bsp` and
/// one bad `maps/small/lm_0000.*` beside it.
fn corpus() -> Vec<(String, Vec<u8>)> {
    let good = tga(&Lightmap::new(4, 4, vec![200; 48]).unwrap());
    let mut huge = good[..18].to_vec();
    huge[12..16].copy_from_slice(&[0, 16, 0, 16]); // 4096 x 4096 in 18 bytes
    let mut wide = good[..18].to_vec();
    wide[12..14].copy_from_slice(&[0xff, 0xff]); // 65535 wide
    let mut zero = good.clone();
    zero[12..14].copy_from_slice(&[0, 0]);
    vec![
        (
            "truncated/maps/small/lm_0000.tga".into(),
            good[..30].to_vec(),
        ),
        ("huge-header/maps/small/lm_0000.tga".into(), huge),
        ("too-wide/maps/small/lm_0000.tga".into(), wide),
        ("zero-width/maps/small/lm_0000.tga".into(), zero),
        (
            "not-an-image/maps/small/lm_0000.png".into(),
            b"this is not a PNG".to_vec(),
        ),
    ]
}

/// Writes `tests/bad-input/lightmaps/` when `SURFCACHE_BLESS=1`; otherwise
/// checks that the committed corpus is what this writes. The CLI's
/// `other_layouts` test runs each through the binary.
#[test]
fn bad_lightmap_corpus_is_current() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input/lightmaps");
    let bsp = small_external();
    let mut files = corpus();
    for case in files.clone() {
        let dir = case.0.split('/').next().unwrap().to_string();
        files.push((format!("{dir}/maps/small.bsp"), bsp.clone()));
    }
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

#[test]
fn light_maps_beside_a_bsp_file_of_any_size_and_bad_ones_lit_flat() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("external-lightmaps");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("small")).unwrap();
    let bsp = dir.join("small.bsp");
    std::fs::write(&bsp, small_external()).unwrap();
    let lump = common::small_bsp().lightmaps[0].clone();
    let assets = Assets::none();
    let options = LoadOptions::default();
    let map = bsp.to_str().unwrap();

    // The lump's light map as a file beside the map: the same scene.
    let (reference, _) = Assets::none()
        .prepare_bsp("small".into(), common::small_bsp(), &options)
        .map(|m| Assets::none().finish(m, &options))
        .unwrap();
    std::fs::write(dir.join("small/lm_0000.tga"), tga(&lump)).unwrap();
    let (scene, warnings) = assets.load_scene(map, &options).unwrap();
    assert_eq!(warnings.count(Warning::MissingLightmap), 0);
    assert_eq!(scene.illumination, reference.illumination);

    // Not square, larger: read at its own size (more samples on a face).
    let wide = Lightmap::new(512, 128, vec![90; 512 * 128 * 3]).unwrap();
    std::fs::write(dir.join("small/lm_0000.tga"), tga(&wide)).unwrap();
    let m = Assets::none().prepare(map, &options).unwrap();
    assert_eq!(m.lightmaps.report.sizes.get("512x128"), Some(&1));
    let (scene, _) = Assets::none().finish(m, &options);
    common::assert_illumination_grids(&scene);

    // Each bad file of the corpus: a warning, lit flat.
    for (name, data) in corpus() {
        std::fs::remove_dir_all(dir.join("small")).unwrap();
        std::fs::create_dir_all(dir.join("small")).unwrap();
        let file = name.rsplit('/').next().unwrap();
        std::fs::write(dir.join("small").join(file), &data).unwrap();
        let (scene, warnings) = Assets::none().load_scene(map, &options).unwrap();
        assert_eq!(
            warnings.count(Warning::BadLightmap),
            1,
            "{name}: {warnings:?}"
        );
        assert!(
            warnings.examples[0].contains("lm_0000"),
            "{name}: {warnings:?}"
        );
        let one = surfcache_texels::LightSample::from_rgb_f32(1.0, 1.0, 1.0);
        assert!(
            scene
                .illumination
                .iter()
                .all(|l| l.samples().iter().all(|&s| s == one)),
            "{name}"
        );
    }
}

#[test]
fn a_shader_that_draws_a_light_map_file_lights_its_surfaces_from_it() {
    // q3map2's shaders for external light maps in Quake 3: the light stage
    // is the file with tcGen lightmap, the surface's index says vertex.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("shader-lightmaps");
    let _ = std::fs::remove_dir_all(&dir);
    for d in ["maps/small", "scripts", "textures/test"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    let options = LoadOptions::default();
    let reference = common::small_bsp();
    let (lit, _) = Assets::none()
        .prepare_bsp("small".into(), reference.clone(), &options)
        .map(|m| Assets::none().finish(m, &options))
        .unwrap();
    let mut bsp = reference;
    let lump = bsp.lightmaps[0].clone();
    bsp.lightmaps.clear();
    for s in &mut bsp.surfaces {
        s.lightmap = -3;
    }
    std::fs::write(dir.join("maps/small.bsp"), bsp.to_bytes()).unwrap();
    std::fs::write(dir.join("maps/small/lm_0000.tga"), tga(&lump)).unwrap();
    std::fs::write(
        dir.join("textures/test/base.tga"),
        // The placeholder's size, so that the pieces are the reference's.
        tga(&Lightmap::new(128, 128, vec![77; 128 * 128 * 3]).unwrap()),
    )
    .unwrap();
    std::fs::write(
        dir.join("scripts/q3map2_small.shader"),
        "textures/test/floor\n{\n\tdpReflectCube env/x\n\t{\n\t\tmap maps/small/lm_0000.tga\n\t\ttcGen lightmap\n\t\trgbGen identity\n\t}\n\t{\n\t\tmap textures/test/base.tga\n\t\tblendFunc GL_DST_COLOR GL_ZERO\n\t}\n}\n",
    )
    .unwrap();
    let assets = Assets::open(&dir).unwrap();
    let info = assets.shaders().get("textures/test/floor").unwrap();
    assert_eq!(
        info.lightmap_image.as_deref(),
        Some("maps/small/lm_0000.tga")
    );
    assert_eq!(info.image.as_deref(), Some("textures/test/base.tga"));
    assert_eq!(info.skipped, ["dpreflectcube"]);
    let m = assets.prepare("small", &options).unwrap();
    assert_eq!(
        m.textures[0].file.as_deref(),
        Some("textures/test/base.tga")
    );
    assert_eq!(m.skipped_keywords.get("dpreflectcube"), Some(&1));
    assert_eq!(m.lightmaps.report.external_read, 1);
    let (scene, warnings) = assets.finish(m, &options);
    assert_eq!(warnings.total(), 0, "{warnings:?}");
    assert_eq!(scene.pieces, lit.pieces);
    assert!(scene.illumination == lit.illumination, "the lump's light");
}

/// A zip archive of stored (uncompressed) files.
fn pk3(files: &[(&str, &[u8])]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut zip = zip::ZipWriter::new(&mut out);
    let options =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, data) in files {
        zip.start_file(*name, options).unwrap();
        std::io::Write::write_all(&mut zip, data).unwrap();
    }
    zip.finish().unwrap();
    out.into_inner()
}

#[test]
fn archives_of_any_name_and_pk3dir_folders_override_in_engine_order() {
    use surfcache_world::SearchPath;
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("search-order");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("Mid.pk3dir/textures")).unwrap();
    std::fs::create_dir_all(dir.join("textures")).unwrap();
    // data.pk3 < Mid.pk3dir < textures.pk3 < ZZZ-patch.pk3 (case folded),
    // then the loose folders over all.
    std::fs::write(
        dir.join("data.pk3"),
        pk3(&[
            ("textures/a.tga", b"data"),
            ("textures/b.tga", b"data"),
            ("textures/c.tga", b"data"),
            ("textures/d.tga", b"data"),
            ("textures/e.tga", b"data"),
        ]),
    )
    .unwrap();
    std::fs::write(dir.join("Mid.pk3dir/textures/b.tga"), b"mid").unwrap();
    std::fs::write(dir.join("Mid.pk3dir/textures/c.tga"), b"mid").unwrap();
    std::fs::write(
        dir.join("textures.pk3"),
        pk3(&[
            ("textures/c.tga", b"textures"),
            ("textures/d.tga", b"textures"),
        ]),
    )
    .unwrap();
    std::fs::write(
        dir.join("ZZZ-patch.pk3"),
        pk3(&[("textures/d.tga", b"zzz"), ("textures/e.tga", b"zzz")]),
    )
    .unwrap();
    std::fs::write(dir.join("textures/e.tga"), b"loose").unwrap();
    let search = SearchPath::open(&dir).unwrap();
    let read = |f: &str| String::from_utf8(search.read(f).unwrap()).unwrap();
    assert_eq!(read("textures/a.tga"), "data");
    assert_eq!(read("textures/b.tga"), "mid");
    assert_eq!(read("textures/c.tga"), "textures");
    assert_eq!(read("TEXTURES\\D.tga"), "zzz");
    assert_eq!(read("textures/e.tga"), "loose");
    // A .pk3dir's files are at their paths inside it, not under its name.
    assert!(!search.contains("mid.pk3dir/textures/b.tga"));
    assert_eq!(search.archives().count(), 3);
}
