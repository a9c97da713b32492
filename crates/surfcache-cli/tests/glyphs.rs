//! `surfcache glyphs` end to end, on Debian's fonts and licence text: the
//! trace is the same for the same flags, every row is valid, and every
//! allocator's replay of it passes `surfcache check`.

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{Stdout, failed, field, json, ok, scratch, surfcache, with_stdout};
use surfcache_world::test_data::REQUIRE_DATA_ENV;

const FILES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
    "/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf",
    "/usr/share/common-licenses/GPL-3",
];

/// Whether the default fonts and text are there; else a line on stderr, or
/// a panic where the data is required (CI installs `fonts-dejavu-core`).
fn have_files(test: &str) -> bool {
    let missing: Vec<&str> = FILES
        .into_iter()
        .filter(|f| !Path::new(f).is_file())
        .collect();
    if missing.is_empty() {
        return true;
    }
    let required = std::env::var_os(REQUIRE_DATA_ENV).is_some_and(|v| v == "1");
    assert!(
        !required,
        "{test}: {REQUIRE_DATA_ENV}=1 but {missing:?} are missing (apt-get install fonts-dejavu-core)"
    );
    eprintln!("{test} skipped: {missing:?} not found; apt-get install fonts-dejavu-core");
    false
}

/// The rows of a trace file, checked for the contract's rules here too.
fn rows(path: &Path) -> Vec<(u64, u64, u16, u16)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,key,width,height"));
    let mut sizes = HashMap::new();
    let mut last = 0;
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let row = (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            );
            let (frame, key, w, h) = row;
            assert!(frame >= last, "{l}");
            last = frame;
            assert!((1..=256).contains(&w) && (1..=256).contains(&h), "{l}");
            assert_eq!(*sizes.entry(key).or_insert((w, h)), (w, h), "{l}");
            row
        })
        .collect()
}

#[test]
fn glyph_traces_are_deterministic_valid_and_replay_to_checked_logs() {
    if !have_files("glyph_traces") {
        return;
    }
    let dir = scratch("glyphs_trace");
    let a = dir.join("a.csv");
    let b = dir.join("b.csv");
    let c = dir.join("c.csv");
    let write = |out: &Path, seed: &str| {
        ok(&surfcache(&[
            "glyphs",
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "400",
            "--seed",
            seed,
        ]))
    };
    write(&a, "1");
    write(&b, "1");
    write(&c, "2");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
    let trace = rows(&a);
    assert!(trace.len() > 40_000, "{} requests", trace.len());
    assert_eq!(trace.last().unwrap().0, 399);
    let t = a.to_str().unwrap();
    // Every allocator at a size that evicts and rejects and at one that
    // holds nearly all: the logs pass the check.
    let peers = ["etagere", "etagere-bucketed", "guillotiere", "rows"];
    for allocator in ["kage", "pow2", "fluid-lru", "fluid-belady"]
        .into_iter()
        .chain(peers)
    {
        for mb in ["0.25", "1"] {
            let pages = dir.join(format!("{allocator}-{mb}.pages.csv"));
            let log = dir.join(format!("{allocator}-{mb}.log.csv"));
            let summary = dir.join(format!("{allocator}-{mb}.json"));
            let (p, l) = (pages.to_str().unwrap(), log.to_str().unwrap());
            let out = surfcache(&[
                "replay",
                t,
                "--cache-mb",
                mb,
                "--allocator",
                allocator,
                "--pages",
                p,
                "--log",
                l,
                "--json",
            ]);
            let v = json(&out);
            assert_eq!(field(&v, "requests"), trace.len() as u64);
            if mb == "0.25" {
                assert!(field(&v, "evictions") > 0, "{allocator}: {v}");
            }
            std::fs::write(&summary, ok(&out)).unwrap();
            let mut check = vec!["check", t, "--pages", p, "--log", l];
            check.extend(["--summary", summary.to_str().unwrap()]);
            if peers.contains(&allocator) {
                check.push("--atlas");
            }
            let checked = ok(&surfcache(&check));
            assert!(checked.starts_with("ok:"), "{allocator} {mb}: {checked}");
        }
    }
    // A sweep takes fractions of a MiB.
    let out = json(&surfcache(&[
        "sweep",
        t,
        "--cache-mb",
        "0.25,0.5",
        "--allocators",
        "kage,etagere",
        "--out",
        dir.to_str().unwrap(),
        "--json",
    ]));
    let sizes: Vec<f64> = out["traces"][0]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["cache_mb"].as_f64().unwrap())
        .collect();
    assert_eq!(sizes, [0.25, 0.25, 0.5, 0.5]);
}

#[test]
fn glyphs_as_an_editor_and_bad_input() {
    if !have_files("glyphs_editor") {
        return;
    }
    let dir = scratch("glyphs_editor");
    // A source file, as a code editor shows it: monospace only.
    let src = dir.join("main.rs");
    std::fs::write(&src, "fn main() {\n\tprintln!(\"hello, glyphs\");\n}\n").unwrap();
    let out = dir.join("editor.csv");
    ok(&surfcache(&[
        "glyphs",
        "--out",
        out.to_str().unwrap(),
        "--text",
        src.to_str().unwrap(),
        "--mode",
        "editor",
        "--frames",
        "50",
    ]));
    let trace = rows(&out);
    assert!(!trace.is_empty());
    assert!(
        trace.iter().all(|r| r.1 >> 56 == 2),
        "every glyph monospace"
    );
    // A closed pipe ends it quietly.
    let (code, err) = with_stdout(
        &[],
        &dir,
        &["glyphs", "--out", "-", "--frames", "30"],
        Stdout::ClosedPipe { stderr_too: false },
    );
    assert_eq!((code, err.as_str()), (Some(0), ""));
    // Bad input: named, no panic.
    let missing = dir.join("missing.txt");
    let err = failed(
        &surfcache(&["glyphs", "--out", "-", "--text", missing.to_str().unwrap()]),
        1,
    );
    assert!(err.contains("missing.txt"), "{err}");
    let err = failed(
        &surfcache(&["glyphs", "--out", "-", "--bold-font", src.to_str().unwrap()]),
        1,
    );
    assert!(
        err.contains("main.rs") && err.contains("not a font"),
        "{err}"
    );
    let blank = dir.join("blank.txt");
    std::fs::write(&blank, " \n\n\t\n").unwrap();
    let err = failed(
        &surfcache(&["glyphs", "--out", "-", "--text", blank.to_str().unwrap()]),
        1,
    );
    assert!(err.contains("no character to draw"), "{err}");
    for flags in [
        ["--size", "0x100"],
        ["--subpixel-bins", "0"],
        ["--text-px", "300"],
        ["--mode", "slides"],
    ] {
        let mut args = vec!["glyphs", "--out", "-"];
        args.extend(flags);
        failed(&surfcache(&args), 2);
    }
}
