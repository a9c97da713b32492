//! Errors a person can act on: every flag checked before any work (exit 2,
//! naming the flag), outputs opened before the work in every command, map
//! arguments that say what was given and what was expected, out of memory
//! as an error naming `--cache-mb`.

mod common;

use std::path::Path;
use std::process::Command;

use common::{failed, ok, replay_one_request, scratch, stderr, surfcache, tiny_trace};

/// Exit code 2 and an `error:` line naming `flags`, no panic.
fn usage_error(args: &[&str], flags: &str) -> String {
    let out = surfcache(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "surfcache {args:?}\n{err}");
    assert!(
        err.starts_with(&format!("error: {flags}")),
        "surfcache {args:?}: {err}"
    );
    err
}

/// Exit code 1 and a message containing `expect`, no panic.
fn job_error(args: &[&str], expect: &str) -> String {
    let out = surfcache(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "surfcache {args:?}\n{err}");
    assert!(
        err.starts_with("error:") && err.contains(expect) && !err.contains("panicked"),
        "surfcache {args:?}: expected `{expect}` in {err}"
    );
    err
}

#[test]
fn flag_combinations_are_usage_errors_found_before_any_work() {
    let dir = scratch("flag_combinations");
    let out = dir.join("never");
    let o = out.to_str().unwrap();
    let trace = dir.join("t.csv");
    std::fs::write(&trace, "frame,key,width,height\n0,1,4,4\n").unwrap();
    let t = trace.to_str().unwrap();
    let search = ["--search-pages", "0", "--search-depth", "0"];
    let layout = ["--layout", "explicit:256x100", "--cache-mb", "2"];
    for (extra, flags) in [
        (&search[..], "--search-depth 0 --search-pages 0"),
        (&layout[..], "--cache-mb 2 --layout explicit:256x100"),
    ] {
        // A map that does not exist is not looked at before the flags are.
        for cmd in [
            vec!["run", "no_such_map", "--base", o, "--out", o],
            vec!["trace", "no_such_map", "--base", o, "--out", o],
            vec!["replay", "missing.csv"],
            vec!["replay", t, "--log", o],
        ] {
            let mut args = cmd.clone();
            args.extend(extra.iter());
            usage_error(&args, flags);
        }
    }
    assert!(!out.exists(), "no output was made");
    usage_error(
        &["replay", t, "--allocator", "etagere", "--debugger", o],
        "--debugger with --allocator etagere",
    );
    assert!(!out.exists(), "no output was made");
    // Out-of-range values clap checks, new ones included.
    for (cmd, flag, value) in [
        ("replay", "--cache-mb", "2048"),
        ("inspect", "--ideal-density", "0"),
        ("inspect", "--ideal-density", "nan"),
    ] {
        let out = surfcache(&[cmd, "x", flag, value]);
        assert_eq!(out.status.code(), Some(2), "{cmd} {flag} {value}");
        assert!(stderr(&out).contains(flag), "{}", stderr(&out));
    }
}

#[test]
fn a_cache_the_machine_cannot_hold_is_an_error_naming_the_flag() {
    // Under a 600 MB address-space cap a 2 MiB run works and a 1024 MiB one
    // is refused with a message, not an abort.
    let dir = scratch("out_of_memory");
    let run = |mb: &str| {
        let script = "ulimit -v 600000; exec \"$0\" \"$@\"";
        Command::new("sh")
            .arg("-c")
            .arg(script)
            .arg(env!("CARGO_BIN_EXE_surfcache"))
            .args(["run", "--frames", "1", "--size", "64x48", "--every", "0"])
            .args(["--cache-mb", mb, "--out", dir.to_str().unwrap()])
            .output()
            .unwrap()
    };
    ok(&run("2"));
    let err = failed(&run("1024"), 1);
    assert!(
        err.starts_with("error: --cache-mb 1024: out of memory"),
        "{err}"
    );
}

#[test]
fn map_arguments_say_what_was_given_and_what_was_expected() {
    let dir = scratch("map_arguments");
    let txt = dir.join("notes.txt");
    std::fs::write(&txt, "not a map").unwrap();
    let empty_base = dir.join("base");
    std::fs::create_dir_all(&empty_base).unwrap();
    let b = empty_base.to_str().unwrap();
    let out = dir.join("run-out");
    for cmd in ["inspect", "run"] {
        let mut base = vec!["--base", b];
        if cmd == "run" {
            base.extend(["--out", out.to_str().unwrap()]);
        }
        for (given, expect) in [
            (dir.join("missing.bsp"), "missing.bsp: no such file"),
            (dir.clone(), "is a folder, not a map"),
            ("/dev/null".into(), "/dev/null is not a regular file"),
            (txt.clone(), "notes.txt is not a `.bsp` file"),
        ] {
            let mut args = vec![cmd, given.to_str().unwrap()];
            args.extend(&base);
            let err = job_error(&args, expect);
            assert!(!err.contains("search path"), "{err}");
        }
        let mut args = vec![cmd, "oa_nope"];
        args.extend(&base);
        job_error(&args, "map `oa_nope` is not in base folder");
    }
    assert!(!out.exists(), "a map that is not there touches no output");
    // Without a base folder, a map name gets the same hint everywhere
    // (where Debian's folder is there, the name is found instead).
    if !Path::new(surfcache_world::load::DEFAULT_BASE).is_dir() {
        for args in [
            vec!["inspect", "oa_dm1"],
            vec!["run", "oa_dm1", "--out", out.to_str().unwrap()],
        ] {
            let got = Command::new(env!("CARGO_BIN_EXE_surfcache"))
                .args(&args)
                .env("SURFCACHE_BASE", "")
                .output()
                .unwrap();
            assert_eq!(got.status.code(), Some(1), "{args:?}");
            assert!(stderr(&got).contains("pass --base DIR"), "{}", stderr(&got));
        }
    }
    // A missing base folder: the OS error once.
    let err = job_error(
        &[
            "inspect",
            "oa_dm1",
            "--base",
            dir.join("nope").to_str().unwrap(),
        ],
        "No such file or directory",
    );
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn outputs_are_made_before_the_work_the_same_way_everywhere() {
    let dir = scratch("outputs");
    let d = |p: &str| dir.join(p).to_string_lossy().into_owned();
    // Missing folders are created, for every output of every command.
    ok(&surfcache(&[
        "synth",
        "--out",
        &d("a/t.csv"),
        "--frames",
        "50",
    ]));
    ok(&surfcache(&[
        "replay",
        &d("a/t.csv"),
        "--pages",
        &d("b/p.csv"),
        "--log",
        &d("c/l.csv"),
        "--debugger",
        &d("d/d.png"),
    ]));
    tiny_trace(&d("e/t.csv"));
    for f in ["b/p.csv", "c/l.csv", "d/d.png", "e/t.csv"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // An output that cannot be made fails before the input is even read:
    // the error is about the output, not about the missing trace or map.
    std::fs::write(dir.join("file"), "").unwrap();
    let blocked = d("file/x.png");
    job_error(
        &["replay", &d("missing.csv"), "--debugger", &blocked],
        "file",
    );
    let broken_map = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/bad-input/maps/bad-magic.bsp")
        .to_string_lossy()
        .into_owned();
    for cmd in ["trace", "run"] {
        let err = job_error(&[cmd, &broken_map, "--out", &blocked], "creating");
        assert!(!err.contains("IBSP"), "{cmd}: {err}");
    }
    // `-` is stdout, not a file named `-`.
    let out = Command::new(env!("CARGO_BIN_EXE_surfcache"))
        .args(["synth", "--out", "-", "--frames", "10"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let text = ok(&out);
    assert!(text.starts_with("frame,key,width,height\n0,"), "{text}");
    assert!(!dir.join("-").exists());
}

#[test]
fn a_reused_run_folder_holds_only_the_new_frames() {
    let dir = scratch("reused_out");
    let o = dir.to_str().unwrap();
    let run = |every: &str| {
        ok(&surfcache(&[
            "run", "--frames", "4", "--size", "64x48", "--every", every, "--out", o,
        ]))
    };
    run("1");
    std::fs::write(dir.join("frames/mine.txt"), "kept").unwrap();
    run("2");
    let mut left: Vec<String> = std::fs::read_dir(dir.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["0000.png", "0002.png", "mine.txt"]);
}

#[test]
fn sweep_refuses_what_it_cannot_sweep_and_says_what_it_takes() {
    let dir = scratch("sweep_inputs");
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "frame,key,width,height\n").unwrap();
    let o = dir.join("out");
    let args = |t: &str| {
        vec![
            "sweep".to_string(),
            t.to_string(),
            "--cache-mb".into(),
            "1".into(),
            "--allocators".into(),
            "kage".into(),
            "--out".into(),
            o.to_string_lossy().into_owned(),
        ]
    };
    let run = |t: &str| {
        let a = args(t);
        surfcache(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let out = run(empty.to_str().unwrap());
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no requests"), "{}", stderr(&out));
    // A `.bsp` is a map to fly through, never read as a trace.
    let bsp =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input/maps/bad-magic.bsp");
    let out = run(bsp.to_str().unwrap());
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("IBSP") && !err.contains("UTF-8"), "{err}");
    assert!(!o.join("sweep-empty.png").exists());
}

#[test]
fn an_explicit_layout_that_leaves_the_budget_unused_says_so() {
    let (out, trace) = replay_one_request("explicit_layout", "explicit:1x1");
    ok(&out);
    let err = stderr(&out);
    assert!(
        err.contains("--layout explicit:1x1 uses 1 of the 4096 page rows")
            && err.contains("100 % unused"),
        "{err}"
    );
    let out = surfcache(&["replay", trace.to_str().unwrap()]);
    assert!(ok(&out).contains("requests"));
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}
