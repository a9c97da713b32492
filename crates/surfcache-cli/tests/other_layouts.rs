//! `inspect`, `run` and `trace` on maps laid out as other games ship them:
//! OpenArena's oa_dm1 rewritten by `surfcache_world::fixtures` to external
//! light maps (and deluxe maps), read from a `.pk3dir` folder with its
//! textures as loose files, or given as a `.bsp` file with its light maps
//! beside it; with 512² light maps; with one spawn point. Each must do what
//! it does on the original: the same frames, pixel for pixel, and the same
//! trace. Skipped without the OpenArena data (failed where
//! `SURFCACHE_REQUIRE_DATA=1`).

mod common;

use std::path::{Path, PathBuf};

use common::{ok, scratch, surfcache};
use surfcache_world::Assets;
use surfcache_world::fixtures::{Layout, Rewritten, Spawns, rewrite_map};
use surfcache_world::test_data::openarena_base;

const MAP: &str = "oa_dm1";

fn rewrite(base: &Path, test: &str, layout: Layout, spawns: Spawns) -> Rewritten {
    let assets = Assets::open(base).unwrap();
    rewrite_map(&assets, MAP, &scratch(test).join("base"), layout, spawns).unwrap()
}

/// The frames `run` writes with `--frames 3 --every 1` and `args`.
fn frames(test: &str, args: &[&str]) -> Vec<Vec<u8>> {
    let out = scratch(test).join("run");
    let o = out.to_str().unwrap();
    let mut all = vec!["run", MAP, "--frames", "3", "--every", "1", "--out", o];
    all.extend_from_slice(args);
    ok(&surfcache(&all));
    let mut files: Vec<PathBuf> = std::fs::read_dir(out.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3, "{files:?}");
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

fn json(args: &[&str]) -> serde_json::Value {
    serde_json::from_str(&ok(&surfcache(args))).unwrap()
}

#[test]
fn external_light_maps_from_a_pk3dir_and_loose_files_draw_and_trace_as_the_original() {
    let Some(base) = openarena_base("external_light_maps_draw_as_the_original") else {
        return;
    };
    let b = base.to_str().unwrap();
    let original = frames("layouts-run-original", &["--base", b]);
    let r = rewrite(
        &base,
        "layouts-cli-deluxe",
        Layout::Deluxe { key: false },
        Spawns::All,
    );
    let nb = r.base.to_str().unwrap();
    let rewritten = frames("layouts-run-deluxe", &["--base", nb]);
    for (i, (a, b)) in original.iter().zip(&rewritten).enumerate() {
        assert!(a == b, "frame {i} differs");
    }
    // The same requests, frame for frame.
    let trace = |test: &str, base: &str| {
        let out = scratch(test).join("t.csv");
        let o = out.to_str().unwrap();
        ok(&surfcache(&[
            "trace", MAP, "--base", base, "--frames", "20", "--out", o,
        ]));
        std::fs::read(out).unwrap()
    };
    assert!(trace("layouts-trace-original", b) == trace("layouts-trace-deluxe", nb));
    // What inspect says of it.
    let report = json(&["inspect", MAP, "--base", nb, "--json"]);
    assert_eq!(report["lightmaps"], 0);
    assert_eq!(report["lightmap_source"], "external images");
    assert_eq!(report["lightmap_detail"]["deluxe"], "pattern");
    assert_eq!(report["lightmap_detail"]["missing"], 0);
    assert!(report["texels_per_luxel"]["p50"].as_f64().unwrap() > 1.0);
    let skipped = report["shader_keywords_skipped"].as_object().unwrap();
    assert!(
        skipped.keys().any(|k| k.starts_with("q3map_")),
        "{skipped:?}"
    );
    assert!(report["warnings"].get("missing_lightmap").is_none());
}

#[test]
fn a_bsp_file_finds_its_light_maps_in_the_folder_beside_it() {
    let Some(base) = openarena_base("a_bsp_file_finds_its_light_maps") else {
        return;
    };
    let r = rewrite(&base, "layouts-cli-beside", Layout::External, Spawns::All);
    // maps/oa_dm1.bsp and maps/oa_dm1/lm_*.tga, out of any search path.
    let pack = r.base.join(format!("{MAP}.pk3dir"));
    let bsp = pack.join("maps").join(format!("{MAP}.bsp"));
    let report = json(&["inspect", bsp.to_str().unwrap(), "--json"]);
    assert_eq!(report["lightmap_source"], "external images", "{report}");
    assert_eq!(report["lightmap_detail"]["missing"], 0);
    // Without them, lit flat with a warning naming what was looked for.
    std::fs::remove_dir_all(pack.join("maps").join(MAP)).unwrap();
    let report = json(&["inspect", bsp.to_str().unwrap(), "--json"]);
    assert!(report["warnings"]["missing_lightmap"].as_u64().unwrap() > 0);
    assert!(
        report["warning_examples"]
            .to_string()
            .contains("maps/oa_dm1/lm_0000.tga"),
        "{report}"
    );
}

#[test]
fn light_maps_of_512_prepare_within_the_bounds_and_report_the_light_per_texel() {
    let Some(base) = openarena_base("light_maps_of_512_prepare_within_the_bounds") else {
        return;
    };
    let r = rewrite(
        &base,
        "layouts-cli-512",
        Layout::Scaled { scale: 4 },
        Spawns::All,
    );
    let nb = r.base.to_str().unwrap();
    let report = json(&["inspect", MAP, "--base", nb, "--scene", "--json"]);
    let sizes = report["lightmap_detail"]["sizes"].as_object().unwrap();
    assert_eq!(sizes.keys().collect::<Vec<_>>(), ["512x512"], "{sizes:?}");
    let ratio = report["texels_per_luxel"]["p50"].as_f64().unwrap();
    assert!(ratio > 0.5 && ratio < 8.0, "{ratio}");
    // The preparation's memory bound with four times the light along each
    // axis (its CPU time is measured in release builds, not here).
    let c = &report["preparation"];
    let rss = c["peak_rss_mb"].as_f64().unwrap();
    assert!(rss > 1.0 && rss < 600.0, "{c}");
    let text = ok(&surfcache(&["inspect", MAP, "--base", nb]));
    assert!(text.contains("light to texels"), "{text}");
}

#[test]
fn a_map_with_one_spawn_point_runs_and_says_what_its_tour_is_made_from() {
    let Some(base) = openarena_base("a_map_with_one_spawn_point_runs") else {
        return;
    };
    let r = rewrite(&base, "layouts-cli-one", Layout::External, Spawns::One);
    let out = scratch("layouts-run-one").join("run");
    let run = surfcache(&[
        "run",
        MAP,
        "--base",
        r.base.to_str().unwrap(),
        "--frames",
        "3",
        "--every",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let table = ok(&run);
    assert!(
        table.contains("tour               ") && table.contains("stops made from"),
        "{table}"
    );
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("stats.json")).unwrap()).unwrap();
    assert!(
        stats["tour"].as_str().unwrap().contains("made from"),
        "{stats}"
    );
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("1 of 1 spawn points usable") && err.contains("made from"),
        "{err}"
    );
    let report = json(&[
        "inspect",
        MAP,
        "--base",
        r.base.to_str().unwrap(),
        "--scene",
        "--json",
    ]);
    assert_eq!(report["spawn_points"], 1);
    assert_eq!(report["preparation"]["tour_made_from"], "open_space");
}

/// Address space allowed to one run of a bad light map (KiB): far above
/// what the small map justifies, far below what trusting a header takes.
const MEMORY_KIB: u64 = 2 * 1024 * 1024;

#[test]
fn bad_light_map_files_are_warnings_under_a_memory_cap_never_panics() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input/lightmaps");
    let empty = scratch("layouts-empty-base");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&corpus)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    cases.sort();
    assert!(cases.len() >= 5, "{cases:?}");
    for case in cases {
        let bsp = case.join("maps/small.bsp");
        let script = format!("ulimit -v {MEMORY_KIB}; exec \"$0\" \"$@\"");
        let out = std::process::Command::new("sh")
            .arg("-c")
            .arg(script)
            .arg(env!("CARGO_BIN_EXE_surfcache"))
            .args(["inspect", bsp.to_str().unwrap(), "--json", "--base"])
            .arg(&empty)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{}: {err}", case.display());
        assert!(!err.contains("panicked"), "{}: {err}", case.display());
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            report["warnings"]["bad_lightmap"],
            1,
            "{}: {report}",
            case.display()
        );
        assert!(
            report["warning_examples"].to_string().contains("lm_0000"),
            "{}: {report}",
            case.display()
        );
    }
}
