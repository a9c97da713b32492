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

/// Runs `surfcache ARGS` in `dir` with stdout on a pipe whose reader is
/// gone before the command starts (`surfcache … | head` after head quit);
/// with `stderr_too`, stderr is that pipe as well (`2>&1 | head`). Returns
/// the exit code and, where stderr is not the pipe, what it said.
pub fn with_closed_pipe(dir: &Path, args: &[&str], stderr_too: bool) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_surfcache"));
    cmd.args(args)
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .stdout(writer.try_clone().expect("a second handle"));
    if stderr_too {
        cmd.stderr(writer);
    } else {
        drop(writer);
        cmd.stderr(std::process::Stdio::piped());
    }
    let out = cmd.output().expect("the surfcache binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
