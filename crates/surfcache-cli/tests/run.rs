//! `surfcache run` and `surfcache trace` end to end on the built-in scene:
//! the outputs are written, and `trace` then `replay` reproduces `run`'s
//! hits, misses and rejects.

mod common;

use common::{assert_trace_replays_to, failed, field, ok, scratch, surfcache, tiny_trace};

#[test]
fn run_writes_its_outputs_and_trace_replays_to_the_same_counts() {
    let dir = scratch("run_and_trace");
    let out = dir.join("run");
    let common = [
        "--frames",
        "24",
        "--size",
        "160x120",
        "--cache-mb",
        "0.5",
        "--fps",
        "10",
    ];
    let mut args = vec![
        "run",
        "--out",
        out.to_str().unwrap(),
        "--every",
        "8",
        "--json",
        // Only without a budget are run's requests the replay loop's.
        "--build-budget",
        "unlimited",
    ];
    args.extend(common);
    let run: serde_json::Value = serde_json::from_str(&ok(&surfcache(&args))).unwrap();
    for f in [
        "debugger.png",
        "frames.csv",
        "stats.json",
        "frames/0000.png",
        "frames/0016.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    assert_eq!(csv.lines().count(), 25);
    // The camera's pose closes every row: it moves at the path's 200 units
    // a second (20 a frame at --fps 10) and its angles are degrees.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header[header.len() - 5..],
        ["cam_x", "cam_y", "cam_z", "yaw", "pitch"]
    );
    let poses: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            v[v.len() - 5..]
                .iter()
                .map(|x| x.parse().unwrap())
                .collect()
        })
        .collect();
    for w in poses.windows(2) {
        let step = (0..3)
            .map(|k| (w[1][k] - w[0][k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(step > 10.0 && step < 21.0, "{step}: {w:?}");
        assert!(w[1][3].abs() <= 180.0 && w[1][4].abs() <= 90.0, "{w:?}");
    }
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats, run);
    for f in [
        "frames",
        "fps",
        "requests",
        "hits",
        "misses",
        "rejects",
        "hit_rate",
        "mean_waste_pct",
        "mean_free_pct",
        "cache_texels",
    ] {
        assert!(!run[f].is_null(), "stats.json lacks {f}");
    }
    for p in ["p50", "p99", "max"] {
        assert!(run["texels_built_per_frame"][p].is_u64());
    }
    assert!(
        field(&run, "rejects") > 0,
        "0.5 MiB should refuse some surfaces"
    );

    // With run's fallback, the trace holds run's requests, coarser retries
    // included.
    assert_trace_replays_to(&dir, &common, &["--cache-mb", "0.5"], &run);
}

#[test]
fn a_trace_is_the_same_at_every_cache_size_by_default() {
    let dir = scratch("trace_default");
    let record = |mb: &str, extra: &[&str]| {
        let path = dir.join(format!("t-{mb}-{}.csv", extra.len()));
        let mut args = vec![
            "trace",
            "--frames",
            "24",
            "--size",
            "160x120",
            "--fps",
            "10",
            "--cache-mb",
            mb,
            "--out",
            path.to_str().unwrap(),
        ];
        args.extend(extra);
        ok(&surfcache(&args));
        std::fs::read_to_string(&path).unwrap()
    };
    // At 0.5 MiB surfaces are refused (see above); the default trace still
    // is what the renderer asks, the same as at 8 MiB.
    let small = record("0.5", &[]);
    assert_eq!(small, record("8", &[]));
    assert!(small.lines().count() > 100, "{small}");
    // `--fallback coarser` records the retries of the cache it ran with.
    let coarser = record("0.5", &["--fallback", "coarser"]);
    assert!(coarser.lines().count() > small.lines().count());
    assert_eq!(coarser, record("0.5", &["--fallback", "coarser:2"]));
    // The help says so.
    let help = ok(&surfcache(&["trace", "--help"]));
    assert!(help.contains("[default: direct]"), "{help}");
}

#[test]
fn run_defaults_to_a_cache_and_a_budget_that_fit_the_frame() {
    let dir = scratch("run_auto");
    let out = dir.join("run");
    let base = [
        "run",
        "--frames",
        "12",
        "--size",
        "160x120",
        "--every",
        "0",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ];
    let auto: serde_json::Value = serde_json::from_str(&ok(&surfcache(&base))).unwrap();
    assert_eq!(auto["cache_auto"], true);
    let density = auto["density"].as_f64().unwrap();
    assert!(density > 0.5, "{auto}");
    // Above the floor of 1 MiB, the size is 2 bytes x 4 x density x pixels.
    let mb = auto["cache_mb"].as_f64().unwrap();
    let rule = (2.0 * 4.0 * density * 160.0 * 120.0 / f64::from(1 << 20)).max(1.0);
    assert!((mb - rule).abs() < 0.01, "{mb} MiB, the rule gives {rule}");
    assert_eq!(auto["build_budget"], "auto");
    assert_eq!(field(&auto, "build_budget_texels"), 65536, "the floor");
    for f in ["deferred", "texels_deferred", "pixels_coarser"] {
        assert!(auto[f].is_u64(), "stats.json lacks {f}");
    }
    assert!(auto["max_deferral_age"].is_u64());
    for p in ["p50", "p99", "max"] {
        assert!(auto["frame_ms"][p].as_f64().unwrap() > 0.0);
        assert!(auto["texels_deferred_per_frame"][p].is_u64());
    }
    let csv = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for c in [
        "texels_built",
        "texels_deferred",
        "deferred",
        "pixels_coarser",
        "deferral_age",
        "build_budget",
    ] {
        assert!(header.contains(&c), "frames.csv lacks {c}");
    }
    let budget = header.iter().position(|c| *c == "build_budget").unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    // Auto raises the base where the deadline needs it (a first frame does).
    let first: u64 = row[budget].parse().unwrap();
    assert!(first >= 65536, "{first}");

    let mut fixed = base.to_vec();
    fixed.extend(["--cache-mb", "3", "--build-budget", "1000"]);
    let fixed: serde_json::Value = serde_json::from_str(&ok(&surfcache(&fixed))).unwrap();
    assert_eq!(fixed["cache_auto"], false);
    assert_eq!(fixed["cache_mb"].as_f64(), Some(3.0));
    assert!(fixed["density"].is_null());
    assert_eq!(field(&fixed, "build_budget_texels"), 1000);
    assert!(field(&fixed, "deferred") > 0, "1000 texels defer surfaces");

    // A command without frames has nothing to size a cache from.
    let trace = dir.join("trace.csv");
    tiny_trace(trace.to_str().unwrap());
    // A usage error (exit 2), found before the trace is read.
    let out = surfcache(&["replay", trace.to_str().unwrap(), "--cache-mb", "auto"]);
    let err = failed(&out, 2);
    assert!(err.contains("--cache-mb auto"), "{err}");
}

#[test]
fn bad_run_flags_are_usage_errors() {
    for (flag, value) in [
        ("--size", "640x0"),
        ("--size", "640"),
        ("--frames", "0"),
        ("--cache-mb", "-1"),
        ("--fallback", "sideways"),
        ("--texturing", "bilinear"),
        ("--build-budget", "lots"),
        ("--build-budget", "-5"),
        ("--cache-mb", "automatic"),
        ("--dlight", "255,220,180,-300"),
        ("--dlight", "255,220,180,NaN"),
        ("--dlight", "255,220,180"),
        ("--dlight", "255,220,180,300,1"),
        ("--dlight", "256,0,0,300"),
        ("--dlight", "red,0,0,300"),
        ("--animate", "maybe"),
    ] {
        let out = surfcache(&["run", flag, value, "--out", "/nonexistent/never"]);
        let err = failed(&out, 2);
        assert!(err.contains(flag), "{flag} {value}: {err}");
    }
    let out = surfcache(&["trace", "--frames", "3"]);
    assert_eq!(out.status.code(), Some(2), "trace needs --out");
}

#[test]
fn a_missing_map_is_an_error_not_a_panic() {
    let dir = scratch("missing_map");
    let out = surfcache(&[
        "run",
        "no_such_map_here",
        "--base",
        dir.to_str().unwrap(),
        "--out",
        dir.join("o").to_str().unwrap(),
    ]);
    failed(&out, 1);
}

#[test]
fn rotate_and_move_budget_reach_the_renderer_and_its_trace() {
    let dir = scratch("run_rotate");
    let common = [
        "--frames",
        "40",
        "--size",
        "160x120",
        "--fps",
        "10",
        "--cache-mb",
        "0.375",
        "--redivide",
        "false",
        "--move-budget",
        "1000000",
        "--build-budget",
        "unlimited",
    ];
    let run = |rotate: &str| -> serde_json::Value {
        let out = dir.join(format!("run-{rotate}"));
        let mut args = vec!["run", "--out", out.to_str().unwrap(), "--every", "0"];
        args.extend(common);
        args.extend(["--json", "--rotate", rotate]);
        serde_json::from_str(&ok(&surfcache(&args))).unwrap()
    };
    let (on, off) = (run("true"), run("false"));
    assert!(field(&on, "rotated") > 0, "--rotate true rotates: {on}");
    assert_eq!(field(&off, "rotated"), 0);
    assert!(
        field(&on, "moves") > 0,
        "--move-budget moves surfaces: {on}"
    );
    // Trace with the same flags, replayed with them: run's counts.
    let mut flags = common.to_vec();
    flags.extend(["--rotate", "true"]);
    let replay = [
        "--cache-mb",
        "0.375",
        "--redivide",
        "false",
        "--move-budget",
        "1000000",
        "--rotate",
        "true",
    ];
    assert_trace_replays_to(&dir, &flags, &replay, &on);
}

/// Whether the file at `path` is a whole PNG (decodes to the end).
fn whole_png(path: &std::path::Path) -> bool {
    image::open(path).is_ok()
}

#[test]
fn a_run_killed_midway_leaves_no_partial_file_under_a_final_name() {
    let dir = scratch("run_killed");
    let out = dir.join("r");
    // An earlier, finished run's outputs in the same folder.
    let small = ["--frames", "3", "--size", "64x48", "--every", "1"];
    let mut args = vec!["run", "--out", out.to_str().unwrap()];
    args.extend(small);
    ok(&surfcache(&args));
    for f in [
        "stats.json",
        "frames.csv",
        "debugger.png",
        "frames/0002.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // A long run into it, killed once it has written a few frames.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_surfcache"))
        .args(["run", "--out", out.to_str().unwrap()])
        .args(["--frames", "100000", "--size", "64x48", "--every", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !out.join("frames/0003.png").exists() {
        assert!(
            started.elapsed().as_secs() < 120,
            "no fourth frame after 2 minutes"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // None of the earlier run's outputs is left beside this run's, and none
    // of this run's is under its final name before it is whole: only its
    // `.partial` files say it did not finish.
    for f in ["stats.json", "frames.csv", "debugger.png"] {
        assert!(!out.join(f).exists(), "{f} is left after a killed run");
    }
    assert!(out.join("frames.csv.partial").is_file());
    assert!(out.join("stats.json.partial").is_file());
    let mut frames = 0;
    for e in std::fs::read_dir(out.join("frames")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".partial") {
            continue;
        }
        assert!(whole_png(&path), "{name} is not a whole PNG");
        frames += 1;
    }
    assert!(frames >= 4, "{frames} frames");
    // A run that finishes there replaces the partial files with whole ones.
    ok(&surfcache(&args));
    for f in ["stats.json", "frames.csv", "debugger.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
        assert!(!out.join(format!("{f}.partial")).exists());
    }
}

#[test]
fn the_carried_light_reaches_the_summary_and_the_trace_replays_to_runs_counts() {
    let dir = scratch("run_dlight");
    let common = [
        "--frames",
        "40",
        "--size",
        "160x120",
        "--fps",
        "10",
        "--cache-mb",
        "1",
        "--build-budget",
        "unlimited",
        "--dlight",
        "255,220,180,200",
    ];
    let out = dir.join("run");
    let mut args = vec![
        "run",
        "--out",
        out.to_str().unwrap(),
        "--every",
        "0",
        "--json",
    ];
    args.extend(common);
    let run: serde_json::Value = serde_json::from_str(&ok(&surfcache(&args))).unwrap();
    assert!(run["lit_per_frame"]["max"].as_u64().unwrap() > 0, "{run}");
    let (changed, new) = (field(&run, "misses_changed"), field(&run, "misses_new"));
    assert!(changed > 0, "lit surfaces are rebuilt: {run}");
    assert_eq!(changed + new, field(&run, "misses"));
    // No build budget: no lit surface waits, none is drawn from an earlier place.
    assert_eq!(field(&run, "stale"), 0);
    // The lit surfaces' keys are ordinary requests of the trace.
    assert_trace_replays_to(&dir, &common, &["--cache-mb", "1"], &run);
    // Without the light, nothing of the built-in scene changes.
    let mut args = vec![
        "run",
        "--out",
        out.to_str().unwrap(),
        "--every",
        "0",
        "--json",
    ];
    args.extend(&common[..common.len() - 2]);
    let still: serde_json::Value = serde_json::from_str(&ok(&surfcache(&args))).unwrap();
    assert_eq!(field(&still, "misses_changed"), 0);
    assert_eq!(still["moving_per_frame"]["max"], 0);
}

#[test]
fn animate_false_traces_a_real_map_as_before_animation() {
    let Some(base) = surfcache_world::test_data::openarena_base("animate_false") else {
        return;
    };
    let dir = scratch("animate_false");
    let trace = |name: &str, extra: &[&str]| -> Vec<(u64, u64, u64, u64)> {
        let t = dir.join(name);
        let mut args = vec![
            "trace",
            "oa_dm1",
            "--base",
            base.to_str().unwrap(),
            "--frames",
            "30",
            "--out",
            t.to_str().unwrap(),
        ];
        args.extend(extra);
        ok(&surfcache(&args));
        std::fs::read_to_string(&t)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<u64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                (v[0], v[1], v[2], v[3])
            })
            .collect()
    };
    let still = trace("still.csv", &["--animate", "false"]);
    let animated = trace("animated.csv", &[]);
    // Still: every key of variant 0 (the keys of before animation).
    assert!(still.iter().all(|r| r.1 >> 56 == 0));
    // Animated: the same requests, some of them of another variant.
    assert!(animated.iter().any(|r| r.1 >> 56 != 0), "oa_dm1 animates");
    assert_eq!(still.len(), animated.len());
    for (a, b) in still.iter().zip(&animated) {
        assert_eq!((a.0, a.1, a.2, a.3), (b.0, b.1 & ((1 << 56) - 1), b.2, b.3));
    }
}
