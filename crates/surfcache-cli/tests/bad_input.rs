//! Every file of the bad-input corpus (`tests/bad-input/` at the repository
//! root, written by the world crate's `bad_input_corpus_is_current` test)
//! through the `surfcache` binary: each must end in a clear error — exit
//! code 1, a message starting `error:`, no panic — or load with its damage
//! counted, within a time limit and under a cap on the memory the process
//! may take. Every map goes through the whole preparation too (`inspect
//! --scene`: textures, illumination maps, the solid grid, the tour) and the
//! first frames of `run`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space allowed to one run (KiB): far above what these tiny inputs
/// justify, far below what trusting a header's claim would take.
const MEMORY_KIB: u64 = 2 * 1024 * 1024;
/// CPU seconds allowed to one run (`ulimit -t`: the kernel ends it with
/// SIGXCPU, an exit with no code): a hang or a runaway loop is caught by
/// the work it does, whatever else the machine runs. The slowest input
/// takes about 5 s of CPU in a debug build.
const CPU_SECONDS: u64 = 30;
/// Wall-clock time before the test gives up on a run that does not end
/// and takes no CPU either (blocked): long, since on a loaded machine the
/// CPU limit comes first.
const TIME_LIMIT: Duration = Duration::from_secs(300);

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

fn files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(corpus().join(dir))
        .unwrap_or_else(|e| panic!("{dir}: {e}"))
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// Address space allowed to the whole preparation and a frame (KiB): the
/// issue's bound (`ulimit -v 4000000`), room for the render threads.
const SCENE_MEMORY_KIB: u64 = 4_000_000;

/// Runs `surfcache ARGS` under the memory cap and the CPU and time limits;
/// returns the exit code (`None`: killed, by a limit among others) and
/// stderr.
fn run_capped(args: &[&str]) -> (Option<i32>, String) {
    run_capped_at(MEMORY_KIB, args)
}

/// [`run_capped`] with a cap of `kib`.
fn run_capped_at(kib: u64, args: &[&str]) -> (Option<i32>, String) {
    let bin = env!("CARGO_BIN_EXE_surfcache");
    let script = format!("ulimit -v {kib}; ulimit -t {CPU_SECONDS}; exec \"$0\" \"$@\"");
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err);
        }
        if started.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            panic!("surfcache {args:?} ran longer than {TIME_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Whether a corpus map is one the reader accepts (its README line says
/// it loads): broken texture coordinates, absurd but readable geometry.
fn loads(name: &str) -> bool {
    [
        "texcoords-",
        "patch-vertex-",
        "patch-across-",
        "patch-3x",
        "face-",
        "spawn-",
    ]
    .iter()
    .any(|p| name.starts_with(p))
}

fn assert_clean_error(args: &[&str]) -> String {
    let (code, err) = run_capped(args);
    assert_eq!(code, Some(1), "surfcache {args:?}: exit {code:?}\n{err}");
    assert!(err.starts_with("error:"), "surfcache {args:?}: {err}");
    assert!(!err.contains("panicked"), "surfcache {args:?}: {err}");
    err
}

#[test]
fn corrupt_maps_are_clear_errors() {
    let maps = files("maps");
    assert!(maps.len() >= 20, "corpus too small: {}", maps.len());
    for map in maps {
        let name = map.file_name().unwrap().to_string_lossy().to_string();
        let (code, err) = run_capped(&["inspect", map.to_str().unwrap(), "--json"]);
        // A light map that is nowhere (not in the lump, no image beside
        // the map) is lit flat with a warning naming the files looked for.
        if name == "surface-missing-lightmap.bsp" {
            assert_eq!(code, Some(0), "{name}: {err}");
            let out = Command::new(env!("CARGO_BIN_EXE_surfcache"))
                .args(["inspect", map.to_str().unwrap(), "--json"])
                .output()
                .unwrap();
            let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(
                report["warnings"]["missing_lightmap"], 1,
                "{name}: {report}"
            );
            let examples = report["warning_examples"].to_string();
            assert!(examples.contains("lm_0007.tga"), "{name}: {examples}");
            continue;
        }
        // Broken texture coordinates are clamped or re-projected with a
        // warning, absurd geometry is left out or scaled down: the map
        // loads. Everything else is refused, naming what is wrong.
        if loads(&name) && !name.starts_with("texcoords-") {
            assert_eq!(code, Some(0), "{name}: {err}");
            continue;
        }
        if name.starts_with("texcoords-") {
            assert_eq!(code, Some(0), "{name}: {err}");
            let out = Command::new(env!("CARGO_BIN_EXE_surfcache"))
                .args(["inspect", map.to_str().unwrap(), "--json"])
                .output()
                .unwrap();
            let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let warnings = &report["warnings"];
            assert!(
                warnings.get("bad_geometry").is_some()
                    || warnings.get("broken_mapping").is_some()
                    || warnings.get("bad_texcoords").is_some(),
                "{name}: the broken coordinates must be counted: {warnings}"
            );
            continue;
        }
        assert_eq!(code, Some(1), "{name}: exit {code:?}\n{err}");
        assert!(
            err.starts_with("error:") && !err.contains("panicked"),
            "{name}: {err}"
        );
        assert!(
            err.contains(&name),
            "{name}: the error should name the file: {err}"
        );
    }
}

/// The whole preparation to a rendered frame on every map of the corpus:
/// `inspect --scene` and a two-frame `run` at 64×48, each under
/// [`SCENE_MEMORY_KIB`]. Either the map is refused with a message naming
/// it (exit 1) or it loads and draws (exit 0); an abort (134), a panic
/// (101) or a kill by the cap fails.
#[test]
fn every_map_prepares_to_a_frame_or_a_clear_error() {
    let out = std::env::temp_dir().join(format!("surfcache-bad-input-run-{}", std::process::id()));
    let mut loaded = 0;
    for map in files("maps") {
        let name = map.file_name().unwrap().to_string_lossy().to_string();
        let stem = name.trim_end_matches(".bsp");
        let path = map.to_str().unwrap();
        let runs: [&[&str]; 2] = [
            &["inspect", path, "--scene"],
            &[
                "run",
                path,
                "--size",
                "64x48",
                "--frames",
                "2",
                "--out",
                out.to_str().unwrap(),
            ],
        ];
        for args in runs {
            let (code, err) = run_capped_at(SCENE_MEMORY_KIB, args);
            assert!(!err.contains("panicked"), "{name} {}: {err}", args[0]);
            match code {
                Some(0) => loaded += 1,
                // `run` may have printed its progress before the error.
                Some(1) => assert!(
                    err.lines()
                        .any(|l| l.starts_with("error:") && l.contains(stem)),
                    "{name} {}: the error should name the map: {err}",
                    args[0]
                ),
                other => panic!("{name} {}: exit {other:?}\n{err}", args[0]),
            }
        }
        // Patches as wide as the world (and a hundred of them) load and
        // fly: the solid grid stays small. (The far patch's slabs are left
        // out of it, which leaves the small map nothing to walk on: a clear
        // error, checked above.)
        if stem.starts_with("patch-across-") || stem.starts_with("patch-3x") {
            let (code, err) = run_capped_at(SCENE_MEMORY_KIB, runs[0]);
            assert_eq!(code, Some(0), "{name}: {err}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(loaded >= 10, "only {loaded} of the runs loaded");
}

#[test]
fn broken_archives_are_clear_errors() {
    for dir in files("pk3") {
        let err = assert_clean_error(&["inspect", "oa_dm1", "--base", dir.to_str().unwrap()]);
        assert!(
            err.contains("pak0.pk3") || err.contains("oa_dm1"),
            "{}: {err}",
            dir.display()
        );
    }
}

#[test]
fn bad_traces_are_clear_errors() {
    for trace in files("traces") {
        let err = assert_clean_error(&["replay", trace.to_str().unwrap()]);
        assert!(
            err.contains("line") || err.contains("trace"),
            "{}: {err}",
            trace.display()
        );
    }
}
