//! Every command that prints ends quietly on a closed pipe: exit code 0, no
//! message, no panic, whether only stdout is closed (`surfcache … | head`
//! after head has quit) or stderr too (`2>&1 | head`).

mod common;

use std::path::Path;

use common::{ok, scratch, surfcache, with_closed_pipe};

/// `surfcache ARGS` in `dir`, once with stdout closed and once with stdout
/// and stderr closed: both must exit 0, the first with nothing on stderr
/// but the notes listed in `notes` (lines that contain one of them).
fn quiet(dir: &Path, args: &[&str], notes: &[&str]) {
    let (code, err) = with_closed_pipe(dir, args, false);
    assert_eq!(code, Some(0), "surfcache {args:?}: exit {code:?}\n{err}");
    for line in err.lines() {
        assert!(
            notes.iter().any(|n| line.contains(n)),
            "surfcache {args:?} said on stderr: {err}"
        );
    }
    let (code, _) = with_closed_pipe(dir, args, true);
    assert_eq!(code, Some(0), "surfcache {args:?} 2>&1: exit {code:?}");
}

fn corpus_map(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/bad-input/maps")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn replay_check_synth_and_trace_end_quietly_on_a_closed_pipe() {
    let dir = scratch("pipes_replay");
    ok(&surfcache(&[
        "synth",
        "--out",
        dir.join("t.csv").to_str().unwrap(),
        "--frames",
        "100",
    ]));
    quiet(&dir, &["synth", "--out", "-", "--frames", "100"], &[]);
    quiet(&dir, &["replay", "t.csv"], &[]);
    quiet(&dir, &["replay", "t.csv", "--json"], &[]);
    ok(&surfcache(&[
        "replay",
        dir.join("t.csv").to_str().unwrap(),
        "--pages",
        dir.join("p.csv").to_str().unwrap(),
        "--log",
        dir.join("l.csv").to_str().unwrap(),
    ]));
    quiet(
        &dir,
        &["check", "t.csv", "--pages", "p.csv", "--log", "l.csv"],
        &[],
    );
    let small = ["--frames", "2", "--size", "64x48"];
    let mut trace = vec!["trace", "--out", "-"];
    trace.extend(small);
    quiet(&dir, &trace, &[]);
    let mut trace = vec!["trace", "--out", "tr.csv"];
    trace.extend(small);
    quiet(&dir, &trace, &["requests over 2 frames"]);
}

#[test]
fn run_inspect_sweep_and_bench_end_quietly_on_a_closed_pipe() {
    let dir = scratch("pipes_run");
    quiet(
        &dir,
        &[
            "run", "--frames", "2", "--size", "64x48", "--out", "r", "--json",
        ],
        &[],
    );
    // A map that loads, with warnings about its broken texture coordinates.
    let map = corpus_map("texcoords-thousands-of-repeats.bsp");
    quiet(&dir, &["inspect", &map], &[]);
    quiet(&dir, &["inspect", &map, "--json"], &[]);
    ok(&surfcache(&[
        "synth",
        "--out",
        dir.join("t.csv").to_str().unwrap(),
        "--frames",
        "60",
        "--surfaces",
        "200",
    ]));
    quiet(
        &dir,
        &[
            "sweep",
            "t.csv",
            "--cache-mb",
            "1",
            "--allocators",
            "kage",
            "--out",
            "s",
        ],
        &["wrote "],
    );
    quiet(&dir, &["bench", "blend", "--min-ms", "1"], &[]);
    quiet(
        &dir,
        &[
            "bench",
            "cache",
            "--workload",
            "small",
            "--cache-mb",
            "1",
            "--json",
        ],
        &[],
    );
}
