//! The `surfcache` binary end to end: synth, replay, check, and bad input.

mod common;

use common::{failed, ok, replay_one_request, scratch, surfcache};

#[test]
fn replay_logs_are_consistent_with_pages_and_summary() {
    let dir = scratch("replay_logs");
    let trace = dir.join("synth.csv");
    let t = trace.to_str().unwrap();
    ok(&surfcache(&[
        "synth", "--out", t, "--frames", "300", "--seed", "7",
    ]));
    let peers = ["etagere", "etagere-bucketed", "guillotiere", "rows"];
    for allocator in ["kage", "pow2", "fluid-lru", "fluid-belady"]
        .into_iter()
        .chain(peers)
    {
        for mb in ["2", "8"] {
            let pages = dir.join(format!("{allocator}-{mb}.pages.csv"));
            let log = dir.join(format!("{allocator}-{mb}.log.csv"));
            let json = dir.join(format!("{allocator}-{mb}.json"));
            let summary = ok(&surfcache(&[
                "replay",
                t,
                "--cache-mb",
                mb,
                "--allocator",
                allocator,
                "--pages",
                pages.to_str().unwrap(),
                "--log",
                log.to_str().unwrap(),
                "--json",
            ]));
            let v: serde_json::Value = serde_json::from_str(&summary).unwrap();
            for field in [
                "requests",
                "hits",
                "misses",
                "rejects",
                "evictions",
                "hit_rate",
                "mean_waste_pct",
                "mean_free_pct",
                "cache_texels",
                "pages",
                "texels_built",
                "ns_per_request",
            ] {
                assert!(
                    v.get(field).is_some(),
                    "{allocator} {mb}: no `{field}` in {summary}"
                );
            }
            std::fs::write(&json, &summary).unwrap();
            let mut check = vec![
                "check",
                t,
                "--pages",
                pages.to_str().unwrap(),
                "--log",
                log.to_str().unwrap(),
                "--summary",
                json.to_str().unwrap(),
            ];
            if peers.contains(&allocator) {
                check.push("--atlas");
            }
            let checked = ok(&surfcache(&check));
            assert!(checked.starts_with("ok:"), "{checked}");
            if allocator == "kage" {
                assert!(v["divisions"].as_u64().unwrap() > 0, "{summary}");
                // The waste is recounted: a summary that claims other waste
                // fails, naming the field.
                let mut wrong = v.clone();
                wrong["mean_waste_pct"] = (v["mean_waste_pct"].as_f64().unwrap() + 0.01).into();
                std::fs::write(&json, wrong.to_string()).unwrap();
                let out = surfcache(&check);
                let err = failed(&out, 1);
                assert!(err.contains("field `mean_waste_pct`"), "{err}");
            }
            // Every request answered once, in order.
            let log_text = std::fs::read_to_string(&log).unwrap();
            let answers = log_text
                .lines()
                .filter(|l| {
                    l.starts_with("hit,") || l.starts_with("insert,") || l.starts_with("reject,")
                })
                .count();
            assert_eq!(answers as u64, v["requests"].as_u64().unwrap());
        }
    }
}

/// `surfcache check` of a trace, one page of 16 rows and a log it must
/// refuse: the stderr (exit 1).
fn check_refuses(name: &str, trace: &str, log: &str) -> String {
    let dir = scratch(name);
    let files = [
        ("t.csv", trace),
        ("p.csv", "page,y,height,width\n0,0,16,256\n"),
        ("l.csv", log),
    ];
    for (file, body) in files {
        std::fs::write(dir.join(file), body).unwrap();
    }
    let path = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let (t, p, l) = (path("t.csv"), path("p.csv"), path("l.csv"));
    failed(&surfcache(&["check", &t, "--pages", &p, "--log", &l]), 1)
}

#[test]
fn a_tampered_log_fails_the_check() {
    // Key 2 overlaps key 1 in the only page.
    let err = check_refuses(
        "tampered",
        "frame,key,width,height\n0,1,200,16\n0,2,200,16\n1,1,200,16\n",
        "event,frame,key,page,x,y,width,height\ninsert,0,1,0,0,0,200,16\ninsert,0,2,0,50,0,200,16\nhit,1,1,0,0,0,200,16\n",
    );
    assert!(
        err.contains("l.csv: line 3") && err.contains("overlaps"),
        "{err}"
    );
}

#[test]
fn a_division_over_a_live_surface_fails_the_check() {
    let err = check_refuses(
        "division",
        "frame,key,width,height\n0,1,8,4\n1,2,8,8\n",
        "event,frame,key,page,x,y,width,height\ndivide,0,,0,0,0,256,4\ninsert,0,1,0,0,0,8,4\n\
         divide,1,,0,0,0,256,8\ninsert,1,2,0,0,0,8,8\n",
    );
    assert!(
        err.contains("l.csv: line 4") && err.contains("where key 1 is live"),
        "{err}"
    );
}

#[test]
fn bad_trace_rows_name_line_and_field() {
    let dir = scratch("bad_trace");
    for (body, expect) in [
        ("frame,key,width,height\n0,1,0,4\n", "line 2, field `width`"),
        (
            "frame,key,width,height\n0,1,4,257\n",
            "line 2, field `height`",
        ),
        (
            "frame,key,width,height\n0,1,4,4\n0,x,4,4\n",
            "line 3, field `key`",
        ),
        (
            "frame,key,width,height\n5,1,4,4\n4,1,4,4\n",
            "line 3, field `frame`",
        ),
        ("nonsense\n", "line 1"),
        (
            "frame,key,width,height\n0,1,4,4\n1,1,4,8\n",
            "line 3, field `width`: key 1 is 4x8 here but 4x4 on line 2",
        ),
    ] {
        let trace = dir.join("t.csv");
        std::fs::write(&trace, body).unwrap();
        let out = surfcache(&["replay", trace.to_str().unwrap()]);
        let err = failed(&out, 1);
        assert!(err.contains(expect), "{body:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = surfcache(&["replay", dir.join("missing.csv").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    for (flag, value) in [
        ("--cache-mb", "0"),
        ("--cache-mb", "-3"),
        ("--layout", "spiral"),
        ("--policy", "random"),
        ("--allocator", "nonesuch"),
        ("--height-step", "0"),
    ] {
        let out = surfcache(&["replay", "t.csv", flag, value]);
        let err = failed(&out, 2);
        assert!(err.contains(flag), "{flag} {value}: {err}");
    }
    // A layout the budget cannot hold is a clear error too.
    let err = failed(&replay_one_request("bad_layout", "explicit:256x100").0, 2);
    assert!(
        err.contains("--cache-mb 2 --layout explicit:256x100") && err.contains("layout needs"),
        "{err}"
    );
}

#[test]
fn sweep_of_a_real_map_prints_the_table_and_writes_the_plot() {
    if surfcache_world::test_data::openarena_base("sweep_of_a_real_map").is_none() {
        return;
    }
    let dir = scratch("sweep_map");
    let out = ok(&surfcache(&[
        "sweep",
        "oa_dm1",
        "--cache-mb",
        "2,8",
        "--allocators",
        "kage,etagere,fluid-belady",
        "--out",
        dir.to_str().unwrap(),
    ]));
    for name in ["kage", "etagere", "fluid-belady"] {
        assert!(out.contains(name), "{out}");
    }
    let png = std::fs::read(dir.join("sweep-oa_dm1.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    assert!(dir.join("sweep-oa_dm1.csv").is_file());
}
