//! What a newcomer trips on: one name for the built-in scene
//! everywhere, the closest map name and `surfcache maps`, the cache size a
//! replay used, warnings that say what they mean, an error's cause said
//! once, the polygon area with its unit, misses and rejects apart in the
//! sweep's table, and the help and README that say what is there.

mod common;

use std::path::Path;
use std::process::Command;

use common::{failed, json, ok, scratch, stderr, surfcache, tiny_trace, view_under_x, x_or_skip};

/// The counts of a run's JSON summary, which do not depend on timing.
fn counts(run: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    [
        "scene", "pieces", "requests", "hits", "misses", "rejects", "moves",
    ]
    .iter()
    .map(|k| (k.to_string(), run[*k].clone()))
    .collect()
}

#[test]
fn builtin_names_the_built_in_scene_in_every_command() {
    let dir = scratch("builtin_name");
    // A base folder with no maps: `builtin` is never looked up in it.
    let empty = dir.join("empty-base");
    std::fs::create_dir_all(&empty).unwrap();
    let b = empty.to_str().unwrap();
    let small = ["--frames", "3", "--size", "64x48"];
    let run = |map: Option<&str>, out: &str| {
        let out = dir.join(out);
        let mut args = vec!["run"];
        args.extend(map);
        args.extend(small);
        args.extend(["--every", "0", "--json", "--base", b]);
        args.extend(["--out", out.to_str().unwrap()]);
        json(&surfcache(&args))
    };
    // `run builtin` is `run` with no map: the same scene, the same counts.
    let named = run(Some("builtin"), "named");
    let unnamed = run(None, "unnamed");
    assert_eq!(named["scene"], "builtin");
    assert_eq!(counts(&named), counts(&unnamed));
    // `trace builtin` writes the requests `trace` does, byte for byte.
    let trace = |map: Option<&str>, name: &str| {
        let out = dir.join(name);
        let mut args = vec!["trace"];
        args.extend(map);
        args.extend(small);
        args.extend(["--base", b, "--out", out.to_str().unwrap()]);
        ok(&surfcache(&args));
        std::fs::read(out).unwrap()
    };
    assert_eq!(trace(Some("builtin"), "a.csv"), trace(None, "b.csv"));
    // `inspect` knows the name, and says why there is nothing to report.
    let err = failed(&surfcache(&["inspect", "builtin", "--base", b]), 1);
    assert!(
        err.contains("built-in scene") && !err.contains("not in base folder"),
        "{err}"
    );
    // `view builtin` flies the built-in scene too (where there is an X server).
    if let Some(x) = x_or_skip("builtin_names_the_built_in_scene_in_every_command") {
        let out = view_under_x(
            &x,
            &["builtin", "--base", b, "--frames", "3", "--size", "320x240"],
        );
        let text = ok(&out);
        assert!(text.contains("3 frames of 320x240"), "{text}");
    }
}

/// A base folder of loose `maps/NAME.bsp` files (their contents are not
/// read to list or look names up).
fn fake_base(dir: &Path, names: &[&str]) -> String {
    let maps = dir.join("maps");
    std::fs::create_dir_all(&maps).unwrap();
    for n in names {
        std::fs::write(maps.join(format!("{n}.bsp")), "IBSP").unwrap();
    }
    dir.to_str().unwrap().to_string()
}

#[test]
fn a_misspelled_map_gets_the_closest_name_and_maps_lists_them_all() {
    let dir = scratch("misspelled_map");
    // More maps than the old error listed (8), the right one past them.
    let names = [
        "am_galmevish",
        "aggressor",
        "ce1m7",
        "czest1dm",
        "dm4ish",
        "dm6ish",
        "dm7ish",
        "hydronex",
        "kaos2",
        "oa_dm1",
        "oa_dm2",
    ];
    let b = fake_base(&dir.join("base"), &names);
    let out = dir.join("run-out");
    for cmd in ["run", "trace", "inspect"] {
        let mut args = vec![cmd, "oa_dm11", "--base", &b];
        if cmd != "inspect" {
            args.extend(["--out", out.to_str().unwrap()]);
        }
        let err = failed(&surfcache(&args), 1);
        assert!(
            err.starts_with("error: map `oa_dm11` is not in base folder")
                && err.contains("did you mean `oa_dm1`?")
                && err.contains(&format!("`surfcache maps --base {b}` lists the 11 maps")),
            "{cmd}: {err}"
        );
    }
    // Nothing close: no guess, only where to look.
    let err = failed(
        &surfcache(&["inspect", "q3dm17", "--base", &b, "--json"]),
        1,
    );
    assert!(
        !err.contains("did you mean") && err.contains("surfcache maps"),
        "{err}"
    );
    assert!(!out.exists(), "a map that is not there touches no output");
    // `surfcache maps`: one a line, in order; `--json` the same names.
    let listed = ok(&surfcache(&["maps", "--base", &b]));
    let mut sorted = names.to_vec();
    sorted.sort();
    assert_eq!(listed.lines().collect::<Vec<_>>(), sorted);
    let j = json(&surfcache(&["maps", "--base", &b, "--json"]));
    assert_eq!(j["base"], b.as_str());
    assert_eq!(j["maps"], serde_json::json!(sorted));
    // An empty folder lists nothing and says so; a missing one is an error.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let got = surfcache(&["maps", "--base", empty.to_str().unwrap()]);
    assert_eq!(ok(&got), "");
    assert!(
        stderr(&got).contains("holds no maps/*.bsp"),
        "{}",
        stderr(&got)
    );
    let missing = dir.join("nope");
    let err = failed(
        &surfcache(&["maps", "--base", missing.to_str().unwrap()]),
        1,
    );
    assert!(
        err.starts_with("error:") && err.matches("os error").count() == 1,
        "{err}"
    );
    // With the OpenArena data: the real folder and its real maps.
    if let Some(base) = surfcache_world::test_data::openarena_base("misspelled_map") {
        let base = base.to_str().unwrap();
        let err = failed(
            &surfcache(&[
                "run",
                "oa_dm11",
                "--base",
                base,
                "--out",
                out.to_str().unwrap(),
            ]),
            1,
        );
        assert!(err.contains("did you mean `oa_dm1`?"), "{err}");
        let listed = ok(&surfcache(&["maps", "--base", base]));
        assert!(listed.lines().any(|l| l == "oa_dm1"), "{listed}");
    }
}

#[test]
fn replay_says_the_cache_size_it_used() {
    let dir = scratch("replay_size");
    let trace = dir.join("t.csv");
    let t = trace.to_str().unwrap();
    tiny_trace(t);
    let text = ok(&surfcache(&["replay", t]));
    assert!(
        text.contains("cache size       2 MiB, the default (--cache-mb MB sets it)"),
        "{text}"
    );
    let text = ok(&surfcache(&["replay", t, "--cache-mb", "0.5"]));
    assert!(
        text.contains("cache size       0.5 MiB (--cache-mb)"),
        "{text}"
    );
    // The JSON summary is a fixed format: the size goes to stderr, and only
    // when nobody asked for it.
    let got = surfcache(&["replay", t, "--json"]);
    let summary = json(&got);
    assert!(summary.get("cache_mb").is_none(), "{summary}");
    assert!(
        stderr(&got).contains("a cache of 2 MiB, the default"),
        "{}",
        stderr(&got)
    );
    let got = surfcache(&["replay", t, "--json", "--cache-mb", "2"]);
    json(&got);
    assert_eq!(stderr(&got), "");
}

#[test]
fn load_warnings_say_what_they_mean() {
    // A map whose texture coordinates are broken loads with warnings: each
    // kind printed in words with what was done, never by its JSON key.
    let map =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input/maps/texcoords-nan.bsp");
    let dir = scratch("warnings_words");
    let keys: Vec<&str> = surfcache_world::Warning::ALL
        .iter()
        .map(|w| w.name())
        .collect();
    let check = |err: &str| {
        let line = err
            .lines()
            .find(|l| l.contains("warnings while loading"))
            .unwrap_or_else(|| panic!("no warnings line: {err}"));
        assert!(line.contains(" ("), "{line}");
        for k in &keys {
            assert!(!line.contains(k), "{k} in {line}");
        }
        line.to_string()
    };
    // `run MAP [ARGS]` for one small frame.
    let run = |map_and_args: &[&str]| {
        let mut args = vec!["run"];
        args.extend_from_slice(map_and_args);
        let out = dir.to_str().unwrap();
        args.extend(["--frames", "1", "--size", "64x48", "--every", "0"]);
        args.extend(["--cache-mb", "2", "--out", out]);
        surfcache(&args)
    };
    check(&stderr(&run(&[map.to_str().unwrap()])));
    let Some(base) = surfcache_world::test_data::openarena_base("warnings_words") else {
        return;
    };
    let b = base.to_str().unwrap();
    let out = run(&["oa_dm1", "--base", b]);
    ok(&out);
    let line = check(&stderr(&out));
    assert!(
        line.contains("densities clamped") && line.contains("nothing broken"),
        "{line}"
    );
    let text = ok(&surfcache(&["inspect", "oa_dm1", "--base", b]));
    let w = text.lines().find(|l| l.starts_with("warnings: ")).unwrap();
    assert!(
        w.contains("densities clamped") && !w.contains("broken_mapping"),
        "{w}"
    );
    // The JSON keeps its keys.
    let j = json(&surfcache(&["inspect", "oa_dm1", "--base", b, "--json"]));
    assert!(j["warnings"]["broken_mapping"].as_u64().unwrap() > 0, "{j}");
}

#[test]
fn an_error_says_each_cause_once() {
    let dir = scratch("cause_once");
    // A folder where a trace was expected: the OS's words once.
    for args in [
        vec!["replay", dir.to_str().unwrap()],
        vec![
            "sweep",
            dir.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ],
    ] {
        let err = failed(&surfcache(&args), 1);
        assert!(err.starts_with("error:"), "{err}");
        assert!(err.matches("os error").count() <= 1, "{args:?}: {err}");
        assert!(
            err.matches("Is a directory").count() <= 1,
            "{args:?}: {err}"
        );
    }
    let err = failed(&surfcache(&["replay", dir.to_str().unwrap()]), 1);
    assert_eq!(
        err.matches("Is a directory (os error 21)").count(),
        1,
        "{err}"
    );
    // A check of a log that is a folder, another command's reader.
    let trace = dir.join("t.csv");
    tiny_trace(trace.to_str().unwrap());
    let err = failed(
        &surfcache(&[
            "check",
            trace.to_str().unwrap(),
            "--pages",
            dir.to_str().unwrap(),
            "--log",
            dir.to_str().unwrap(),
        ]),
        1,
    );
    assert!(err.matches("os error").count() <= 1, "{err}");
}

#[test]
fn inspect_gives_the_polygon_area_with_its_unit_and_no_negative_loss() {
    let Some(base) = surfcache_world::test_data::openarena_base("polygon_area") else {
        return;
    };
    let text = ok(&surfcache(&[
        "inspect",
        "oa_dm1",
        "--base",
        base.to_str().unwrap(),
    ]));
    let line = text
        .lines()
        .find(|l| l.starts_with("polygon area"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        line.starts_with("polygon area, square world units: "),
        "{line}"
    );
    assert!(!line.contains('-'), "{line}");
}

#[test]
fn the_sweep_table_has_misses_and_rejects_apart() {
    let dir = scratch("sweep_columns");
    let trace = dir.join("s.csv");
    ok(&surfcache(&[
        "synth",
        "--out",
        trace.to_str().unwrap(),
        "--frames",
        "60",
    ]));
    let o = dir.join("out");
    let args = [
        "sweep",
        trace.to_str().unwrap(),
        "--cache-mb",
        "0.25,1",
        "--allocators",
        "kage,fluid-belady",
        "--out",
        o.to_str().unwrap(),
    ];
    let table = ok(&surfcache(&args));
    let mut lines = table.lines();
    let title = lines.next().unwrap();
    let requests: f64 = title.split_whitespace().nth(1).unwrap().parse().unwrap();
    let header = lines.next().unwrap();
    assert!(
        header.contains("miss %") && header.contains("reject %"),
        "{header}"
    );
    let rows: Vec<Vec<&str>> = lines
        .take_while(|l| !l.is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 4, "{table}");
    for r in &rows {
        // MiB, allocator, miss %, reject %, misses, rejects, …
        let pct = |i: usize| r[i].parse::<f64>().unwrap();
        let n = |i: usize| r[i].parse::<f64>().unwrap();
        assert!((pct(2) - 100.0 * n(4) / requests).abs() < 1e-3, "{r:?}");
        assert!((pct(3) - 100.0 * n(5) / requests).abs() < 1e-3, "{r:?}");
    }
    // The CSV and the JSON keep misses plus rejects in `miss_pct`.
    let csv = std::fs::read_to_string(o.join("sweep-s.csv")).unwrap();
    assert!(
        csv.starts_with("cache_mb,allocator,miss_pct,misses,rejects,built_pct,"),
        "{csv}"
    );
    let mut args = args.to_vec();
    args.push("--json");
    let j = json(&surfcache(&args));
    for run in j["traces"][0]["runs"].as_array().unwrap() {
        let sum = run["misses"].as_f64().unwrap() + run["rejects"].as_f64().unwrap();
        assert!((run["miss_pct"].as_f64().unwrap() - 100.0 * sum / requests).abs() < 1e-9);
    }
}

#[test]
fn help_gitignore_and_readme_say_what_is_there() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // `run`'s default output folder is not something to commit.
    let help = ok(&surfcache(&["run", "--help"]));
    assert!(help.contains("[default: surfcache-run]"), "{help}");
    let ignore = std::fs::read_to_string(root.join(".gitignore")).unwrap();
    assert!(
        ignore
            .lines()
            .any(|l| ["surfcache-run", "surfcache-run/", "/surfcache-run/"].contains(&l.trim())),
        "{ignore}"
    );
    // `bench` says both of its measurements.
    // Wide enough that no description wraps, whatever the terminal.
    let help = ok(&Command::new(env!("CARGO_BIN_EXE_surfcache"))
        .arg("--help")
        .env("COLUMNS", "1000")
        .output()
        .unwrap());
    let bench = help
        .lines()
        .find(|l| l.trim_start().starts_with("bench"))
        .unwrap();
    assert!(
        bench.contains("blend") && bench.contains("cache"),
        "{bench}"
    );
    // Every subcommand is in the README, and how to get the binary.
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        // A command's line is indented by two spaces; a description that
        // wraps (at the terminal's width) goes on further in.
        .filter(|l| l.starts_with("  ") && !l[2..].starts_with(' '))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.contains(&"maps"), "{help}");
    for c in commands {
        assert!(
            readme.contains(&format!("surfcache {c}")),
            "`surfcache {c}` not in README.md"
        );
    }
    assert!(readme.contains("cargo install --path crates/surfcache-cli"));
    let quick = readme.find("## Quick start").unwrap();
    let first_picture = readme.find("![").unwrap();
    assert!(quick < first_picture, "the quick start comes first");
}
