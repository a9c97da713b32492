//! Helpers shared by the CLI's integration tests.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `surfcache` binary with `args`.
pub fn surfcache(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfcache"))
        .args(args)
        .output()
        .expect("the surfcache binary runs")
}

/// A fresh directory per test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The stdout of a run that must have succeeded (else its output, shown).
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// Where [`with_stdout`] points a command's stdout.
#[derive(Clone, Copy, Debug)]
pub enum Stdout {
    /// A pipe whose reader is gone before the command starts (`surfcache …
    /// | head` after head quit); with `stderr_too`, stderr is that pipe as
    /// well (`2>&1 | head`).
    ClosedPipe { stderr_too: bool },
    /// `/dev/full`: every write fails, the disk is full.
    Full,
}

/// The `surfcache` binary as a command, run by `prefix` (a command such as
/// `xvfb-run -a` and its arguments; empty: run directly).
fn surfcache_after(prefix: &[String]) -> Command {
    let bin = env!("CARGO_BIN_EXE_surfcache");
    match prefix.split_first() {
        Some((first, rest)) => {
            let mut c = Command::new(first);
            c.args(rest).arg(bin);
            c
        }
        None => Command::new(bin),
    }
}

/// Runs `surfcache ARGS` in `dir` with stdout as `to` says, after `prefix`
/// (a command that runs it, such as `xvfb-run -a`; empty: none). Returns
/// the exit code and, where stderr is not the pipe, what it said.
pub fn with_stdout(
    prefix: &[String],
    dir: &Path,
    args: &[&str],
    to: Stdout,
) -> (Option<i32>, String) {
    let mut cmd = surfcache_after(prefix);
    cmd.args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    match to {
        Stdout::ClosedPipe { stderr_too } => {
            let (reader, writer) = std::io::pipe().expect("a pipe");
            drop(reader);
            cmd.stdout(writer.try_clone().expect("a second handle"));
            if stderr_too {
                cmd.stderr(writer);
            }
        }
        Stdout::Full => {
            let full = std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .expect("/dev/full opens");
            cmd.stdout(full);
        }
    }
    let out = cmd.output().expect("the surfcache binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// What a run wrote to stderr.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The stderr of a run that must have exited with `code` without a panic.
pub fn failed(out: &Output, code: i32) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The JSON a run that must have succeeded printed.
pub fn json(out: &Output) -> serde_json::Value {
    serde_json::from_str(&ok(out)).expect("the command prints JSON")
}

/// A whole number of a JSON object.
pub fn field(json: &serde_json::Value, name: &str) -> u64 {
    json[name]
        .as_u64()
        .unwrap_or_else(|| panic!("no `{name}` in {json}"))
}

/// Writes a two-frame trace of the built-in scene at 64×48 to `out`.
pub fn tiny_trace(out: &str) {
    ok(&surfcache(&[
        "trace", "--frames", "2", "--size", "64x48", "--out", out,
    ]));
}

/// Records a trace with `flags` and run's fallback, replays it with
/// `replay_flags`, and checks that the replay counts what `run` (its
/// `--json`) did.
pub fn assert_trace_replays_to(
    dir: &Path,
    flags: &[&str],
    replay_flags: &[&str],
    run: &serde_json::Value,
) {
    let trace = dir.join("trace.csv");
    let t = trace.to_str().unwrap();
    let mut args = vec!["trace", "--out", t, "--fallback", "coarser"];
    args.extend(flags);
    ok(&surfcache(&args));
    let mut args = vec!["replay", t, "--json"];
    args.extend(replay_flags);
    let replayed = json(&surfcache(&args));
    for f in ["requests", "hits", "misses", "rejects", "moves"] {
        assert_eq!(field(&replayed, f), field(run, f), "{f}");
    }
}

/// `surfcache replay` of a one-request trace (written in a fresh
/// directory `name`) with `--layout layout`; and the trace.
pub fn replay_one_request(name: &str, layout: &str) -> (Output, PathBuf) {
    let trace = scratch(name).join("t.csv");
    std::fs::write(&trace, "frame,key,width,height\n0,1,4,4\n").unwrap();
    let out = surfcache(&["replay", trace.to_str().unwrap(), "--layout", layout]);
    (out, trace)
}

/// The command prefix that gives a command an X server, if one can be had.
pub fn x_server() -> Option<Vec<String>> {
    let has_xvfb = Command::new("xvfb-run")
        .arg("--help")
        .output()
        .is_ok_and(|o| o.status.success());
    if has_xvfb {
        let args = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"];
        return Some(args.iter().map(|s| s.to_string()).collect());
    }
    std::env::var("DISPLAY")
        .ok()
        .filter(|d| !d.is_empty())
        .map(|_| Vec::new())
}

pub fn x_or_skip(test: &str) -> Option<Vec<String>> {
    let x = x_server();
    if x.is_none() {
        assert!(
            std::env::var_os("SURFCACHE_REQUIRE_X").is_none(),
            "{test}: SURFCACHE_REQUIRE_X is set but there is no xvfb-run and no DISPLAY \
             (apt-get install xvfb)"
        );
        eprintln!("{test}: skipped, no X server (install xvfb, or set DISPLAY)");
    }
    x
}

/// Runs `surfcache view ARGS` under the X server prefix `x` (from
/// [`x_or_skip`]; empty where `DISPLAY` is set).
pub fn view_under_x(x: &[String], args: &[&str]) -> Output {
    let mut cmd = surfcache_after(x);
    cmd.arg("view")
        .args(args)
        .output()
        .expect("the viewer runs")
}
