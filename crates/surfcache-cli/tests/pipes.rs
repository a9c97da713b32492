//! Every command that prints survives a closed pipe and a full disk.
//!
//! - A closed pipe ends it quietly: exit code 0, no message, no panic,
//!   whether only stdout is closed (`surfcache … | head` after head has
//!   quit) or stderr too (`2>&1 | head`).
//! - A full stdout (`/dev/full`) fails it cleanly: exit code 1 (a failed
//!   job), one message saying that stdout could not be written, no panic.
//! - An output file that cannot be written (its folder cannot be made or
//!   written, or the file is `/dev/full`) fails it the same way, the
//!   message naming the file, before the work where the file cannot be
//!   created.

mod common;

use std::os::unix::fs::PermissionsExt;
use std::path::Path;

use common::{Stdout, ok, scratch, surfcache, with_stdout, x_or_skip};

/// `surfcache ARGS` in `dir` (after `prefix`), once with stdout closed and
/// once with stdout and stderr closed: both must exit 0, the first with
/// nothing on stderr but the notes listed in `notes` (lines that contain
/// one of them).
fn quiet_with(prefix: &[String], dir: &Path, args: &[&str], notes: &[&str]) {
    let (code, err) = with_stdout(prefix, dir, args, Stdout::ClosedPipe { stderr_too: false });
    assert_eq!(code, Some(0), "surfcache {args:?}: exit {code:?}\n{err}");
    for line in err.lines() {
        assert!(
            notes.iter().any(|n| line.contains(n)),
            "surfcache {args:?} said on stderr: {err}"
        );
    }
    let (code, _) = with_stdout(prefix, dir, args, Stdout::ClosedPipe { stderr_too: true });
    assert_eq!(code, Some(0), "surfcache {args:?} 2>&1: exit {code:?}");
}

fn quiet(dir: &Path, args: &[&str], notes: &[&str]) {
    quiet_with(&[], dir, args, notes);
}

/// `surfcache ARGS` in `dir` (after `prefix`) with stdout on `/dev/full`:
/// exit 1, and an error on stderr that says stdout is full.
fn full_with(prefix: &[String], dir: &Path, args: &[&str]) {
    let (code, err) = with_stdout(prefix, dir, args, Stdout::Full);
    assert_eq!(
        code,
        Some(1),
        "surfcache {args:?} >/dev/full: exit {code:?}\n{err}"
    );
    assert!(
        !err.contains("panicked"),
        "surfcache {args:?} >/dev/full: {err}"
    );
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ")
            && last.contains("writing stdout")
            && last.contains("No space left on device"),
        "surfcache {args:?} >/dev/full said: {err}"
    );
}

/// [`quiet`] and [`full_with`]: a command that prints.
fn prints(dir: &Path, args: &[&str], notes: &[&str]) {
    quiet(dir, args, notes);
    full_with(&[], dir, args);
}

/// `surfcache ARGS` must fail with exit 1 and an error that names `what`
/// and says `why`, without a panic.
fn cannot_write(dir: &Path, args: &[&str], what: &str, why: &str) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_surfcache"));
    let out = cmd.args(args).current_dir(dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "surfcache {args:?}: {err}");
    assert!(!err.contains("panicked"), "surfcache {args:?}: {err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("error: ") && last.contains(what) && last.contains(why),
        "surfcache {args:?} said: {err}"
    );
}

fn corpus_map(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/bad-input/maps")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn replay_check_synth_and_trace_survive_a_closed_pipe_and_a_full_disk() {
    let dir = scratch("pipes_replay");
    ok(&surfcache(&[
        "synth",
        "--out",
        dir.join("t.csv").to_str().unwrap(),
        "--frames",
        "100",
    ]));
    prints(&dir, &["synth", "--out", "-", "--frames", "100"], &[]);
    prints(&dir, &["replay", "t.csv"], &[]);
    // The JSON has no field for the cache's size: a default one is said on
    // stderr.
    prints(&dir, &["replay", "t.csv", "--json"], &["a cache of 2 MiB"]);
    ok(&surfcache(&[
        "replay",
        dir.join("t.csv").to_str().unwrap(),
        "--pages",
        dir.join("p.csv").to_str().unwrap(),
        "--log",
        dir.join("l.csv").to_str().unwrap(),
    ]));
    prints(
        &dir,
        &["check", "t.csv", "--pages", "p.csv", "--log", "l.csv"],
        &[],
    );
    let small = ["--frames", "2", "--size", "64x48"];
    let mut trace = vec!["trace", "--out", "-"];
    trace.extend(small);
    prints(&dir, &trace, &[]);
    let mut trace = vec!["trace", "--out", "tr.csv"];
    trace.extend(small);
    quiet(&dir, &trace, &["requests over 2 frames"]);
}

#[test]
fn run_inspect_maps_sweep_and_bench_survive_a_closed_pipe_and_a_full_disk() {
    let dir = scratch("pipes_run");
    for json in [&["--json"][..], &[]] {
        let mut args = vec!["run", "--frames", "2", "--size", "64x48", "--out", "r"];
        args.extend(json);
        prints(&dir, &args, &["removed 1 frames of an earlier run"]);
    }
    // A map that loads, with warnings about its broken texture coordinates.
    let map = corpus_map("texcoords-thousands-of-repeats.bsp");
    prints(&dir, &["inspect", &map], &[]);
    prints(&dir, &["inspect", &map, "--json"], &[]);
    ok(&surfcache(&[
        "synth",
        "--out",
        dir.join("t.csv").to_str().unwrap(),
        "--frames",
        "60",
        "--surfaces",
        "200",
    ]));
    for json in [&["--json"][..], &[]] {
        let mut args = vec![
            "sweep",
            "t.csv",
            "--cache-mb",
            "1",
            "--allocators",
            "kage",
            "--out",
            "s",
        ];
        args.extend(json);
        prints(&dir, &args, &["wrote "]);
    }
    let maps = dir.join("base/maps");
    std::fs::create_dir_all(&maps).unwrap();
    for name in ["a", "b"] {
        std::fs::write(maps.join(format!("{name}.bsp")), "IBSP").unwrap();
    }
    prints(&dir, &["maps", "--base", "base"], &[]);
    prints(&dir, &["maps", "--base", "base", "--json"], &[]);
    prints(&dir, &["bench", "blend", "--min-ms", "1"], &[]);
    prints(&dir, &["bench", "blend", "--min-ms", "1", "--json"], &[]);
    prints(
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

#[cfg(feature = "view")]
#[test]
fn view_survives_a_closed_pipe_and_a_full_disk() {
    let Some(x) = x_or_skip("view_survives_a_closed_pipe_and_a_full_disk") else {
        return;
    };
    let dir = scratch("pipes_view");
    let args = [
        "view",
        "--autopilot",
        "--frames",
        "2",
        "--size",
        "64x48",
        "--hud",
        "off",
    ];
    quiet_with(&x, &dir, &args, &[]);
    full_with(&x, &dir, &args);
}

#[test]
fn outputs_that_cannot_be_written_are_clean_errors() {
    let dir = scratch("pipes_outputs");
    ok(&surfcache(&[
        "synth",
        "--out",
        dir.join("t.csv").to_str().unwrap(),
        "--frames",
        "20",
        "--surfaces",
        "50",
    ]));
    // A folder that cannot be made, whoever runs the test (root writes
    // through a folder's read-only mode, not into /proc).
    let ro = "/proc/surfcache-cannot-write";
    let at = |name: &str| format!("{ro}/{name}");
    let small = ["--frames", "2", "--size", "64x48"];
    let cases: Vec<Vec<String>> = vec![
        vec!["run".into(), "--out".into(), at("r")],
        vec!["trace".into(), "--out".into(), at("t.csv")],
        vec!["synth".into(), "--out".into(), at("t.csv")],
        vec!["replay".into(), "t.csv".into(), "--log".into(), at("l.csv")],
        vec![
            "replay".into(),
            "t.csv".into(),
            "--pages".into(),
            at("p.csv"),
        ],
        vec![
            "replay".into(),
            "t.csv".into(),
            "--debugger".into(),
            at("d.png"),
        ],
        ["sweep", "t.csv", "--cache-mb", "1", "--out"]
            .map(String::from)
            .into_iter()
            .chain([at("s")])
            .collect(),
    ];
    for args in &cases {
        let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
        if matches!(args[0], "run" | "trace") {
            args.extend(small);
        }
        // The message names the folder it could not make.
        cannot_write(&dir, &args, ro, "creating");
    }
    // A full disk: every write to /dev/full fails.
    for args in [
        &["synth", "--out", "/dev/full"][..],
        &[
            "trace",
            "--out",
            "/dev/full",
            "--frames",
            "2",
            "--size",
            "64x48",
        ],
        &["replay", "t.csv", "--log", "/dev/full"],
        &["replay", "t.csv", "--pages", "/dev/full"],
    ] {
        cannot_write(&dir, args, "/dev/full", "No space left on device");
    }
    // A read-only folder, where the test's user is held to its mode.
    let locked = dir.join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mode = |m: u32| std::fs::Permissions::from_mode(m);
    std::fs::set_permissions(&locked, mode(0o555)).unwrap();
    let held = std::fs::File::create(locked.join("probe")).is_err();
    if held {
        let run = ["run", "--out", "locked", "--frames", "2", "--size", "64x48"];
        cannot_write(&dir, &run, "locked", "creating");
        let synth = ["synth", "--out", "locked/t.csv"];
        cannot_write(&dir, &synth, "locked/t.csv", "creating");
    }
    let _ = std::fs::remove_file(locked.join("probe"));
    std::fs::set_permissions(&locked, mode(0o755)).unwrap();
    // Nothing a failed command began is left under a final name.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "t.csv" && n != "locked")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
