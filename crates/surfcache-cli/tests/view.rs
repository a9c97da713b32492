//! `surfcache view` in a real window under Xvfb: its screenshot is `run`'s
//! frame pixel for pixel, its recording is `trace`'s trace, its camera
//! file has `frames.csv`'s rows, and without a display it says so.
//!
//! The window tests need an X server: `xvfb-run` (Debian's `xvfb`), or a
//! `DISPLAY`. Where neither can be had they skip with a message, unless
//! `SURFCACHE_REQUIRE_X` is set (as CI sets it), where they fail.
#![cfg(feature = "view")]

mod common;

use std::path::Path;
use std::process::Command;

use common::{failed, ok, scratch, surfcache, view_under_x, x_or_skip};

struct Picture {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Picture {
    fn open(path: &Path) -> Picture {
        let img = image::open(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .to_rgb8();
        Picture {
            width: img.width(),
            height: img.height(),
            rgb: img.into_raw(),
        }
    }

    fn px(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y * self.width + x) as usize * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Pixels of the `w × h` rectangle at `(x0, y0)` that differ from
    /// `other`'s at `(0, 0)`.
    fn differences(&self, x0: u32, y0: u32, other: &Picture) -> usize {
        let mut n = 0;
        for y in 0..other.height {
            for x in 0..other.width {
                n += usize::from(self.px(x0 + x, y0 + y) != other.px(x, y));
            }
        }
        n
    }

    fn count(&self, c: [u8; 3]) -> usize {
        self.rgb.chunks(3).filter(|p| *p == c).count()
    }
}

const FRAMES: &str = "12";
/// The flight of every command here, every choice that decides its frames
/// and requests explicit (`run` and `trace` differ in some defaults).
const FLIGHT: [&str; 10] = [
    "--frames",
    FRAMES,
    "--size",
    "320x240",
    "--fallback",
    "coarser",
    "--cache-mb",
    "0.5",
    "--build-budget",
    "auto",
];

#[test]
fn the_viewer_shows_runs_frames_and_records_traces_frames() {
    let Some(x) = x_or_skip("the_viewer_shows_runs_frames_and_records_traces_frames") else {
        return;
    };
    let dir = scratch("view_window");
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let run_dir = p("run");
    let mut args = vec!["run", "--out", &run_dir, "--every", "11"];
    args.extend(FLIGHT);
    ok(&surfcache(&args));
    let run_frame = Picture::open(&dir.join("run/frames/0011.png"));

    // The 3D view alone: run's last frame, pixel for pixel.
    let (shot, trace, cams) = (p("view.png"), p("view-trace.csv"), p("view-cams.csv"));
    let mut args = vec!["--autopilot", "--hud", "off", "--screenshot", &shot];
    args.extend(["--record", &trace, "--camera-out", &cams]);
    args.extend(FLIGHT);
    let out = ok(&view_under_x(&x, &args));
    assert!(out.contains("12 frames of 320x240"), "{out}");
    let v = Picture::open(Path::new(&shot));
    assert_eq!((v.width, v.height), (320, 240));
    assert_eq!(
        v.differences(0, 0, &run_frame),
        0,
        "the screenshot is run's frame 11"
    );

    // Its requests are trace's, byte for byte.
    let trace2 = p("trace.csv");
    let mut args = vec!["trace", "--out", &trace2];
    args.extend(FLIGHT);
    ok(&surfcache(&args));
    assert_eq!(
        std::fs::read_to_string(&trace).unwrap(),
        std::fs::read_to_string(&trace2).unwrap()
    );

    // Its camera file is frames.csv, times aside.
    let frames_csv = std::fs::read_to_string(dir.join("run/frames.csv")).unwrap();
    let cams = std::fs::read_to_string(&cams).unwrap();
    let (run_lines, cam_lines): (Vec<&str>, Vec<&str>) =
        (frames_csv.lines().collect(), cams.lines().collect());
    assert_eq!(cam_lines.len(), run_lines.len());
    assert_eq!(cam_lines[0], run_lines[0]);
    let timed: Vec<usize> = (run_lines[0].split(','))
        .enumerate()
        .filter(|(_, c)| c.ends_with("_ms"))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(timed.len(), 5, "{}", run_lines[0]);
    let timeless = |l: &str| {
        (l.split(',').enumerate())
            .filter(|(i, _)| !timed.contains(i))
            .map(|(_, v)| v.to_string())
            .collect::<Vec<_>>()
    };
    for (a, b) in run_lines[1..].iter().zip(&cam_lines[1..]) {
        assert_eq!(timeless(a), timeless(b));
    }

    // With the HUD, its panel at the top changes and the rest does not.
    let hud = p("hud.png");
    let mut args = vec!["--autopilot", "--screenshot", &hud];
    args.extend(FLIGHT);
    ok(&view_under_x(&x, &args));
    let h = Picture::open(Path::new(&hud));
    assert!(h.differences(0, 0, &run_frame) > 500, "the HUD is drawn");
    let below = (180..240)
        .flat_map(|y| (0..320).map(move |x| (x, y)))
        .filter(|&(x, y)| h.px(x, y) != run_frame.px(x, y))
        .count();
    assert_eq!(below, 0, "below the HUD's panel, the frame is untouched");

    // The debugger beside: the window grows, the view is still run's frame,
    // and the pages are drawn.
    let side = p("side.png");
    let mut args = vec![
        "--autopilot",
        "--hud",
        "off",
        "--debugger",
        "side",
        "--screenshot",
        &side,
    ];
    args.extend(FLIGHT);
    ok(&view_under_x(&x, &args));
    let s = Picture::open(Path::new(&side));
    assert_eq!((s.width, s.height), (320 + 400, 240));
    assert_eq!(s.differences(0, 0, &run_frame), 0);
    assert!(s.count([60, 220, 90]) > 100, "surfaces outlined in green");

    // Full window, then a click on a surface used in the last frame: its
    // details appear, framed in white.
    let full = p("full.png");
    let mut args = vec!["--autopilot", "--debugger", "full", "--screenshot", &full];
    args.extend(FLIGHT);
    ok(&view_under_x(&x, &args));
    let f = Picture::open(Path::new(&full));
    let used = [40, 96, 56];
    let (cx, cy) = (0..f.height)
        .flat_map(|y| (0..f.width).map(move |x| (x, y)))
        .find(|&(x, y)| f.px(x, y) == used && y > 100)
        .expect("a surface used in the last frame is drawn");
    let clicked = p("clicked.png");
    let at = format!("{cx},{cy}");
    let mut args = vec!["--autopilot", "--debugger", "full", "--click", &at];
    args.extend(["--screenshot", &clicked]);
    args.extend(FLIGHT);
    ok(&view_under_x(&x, &args));
    let c = Picture::open(Path::new(&clicked));
    let white = [255, 255, 255];
    assert!(
        c.count(white) > f.count(white) + 100,
        "the details box and the selection are drawn"
    );
}

#[test]
fn without_a_display_the_viewer_says_what_to_do() {
    let out = Command::new(env!("CARGO_BIN_EXE_surfcache"))
        .args(["view", "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    let err = failed(&out, 1);
    assert!(err.contains("cannot open a window"), "{err}");
    assert!(
        err.contains("xvfb-run") && err.contains("apt-get install"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_view_flags_are_usage_errors() {
    for (args, what) in [
        (vec!["view", "--screenshot", "x.png"], "--frames"),
        (vec!["view", "--hud", "maybe"], "on or off"),
        (vec!["view", "--debugger", "left"], "off, side or full"),
        (vec!["view", "--frames", "2", "--click", "3"], "X,Y"),
    ] {
        let out = surfcache(&args);
        let err = failed(&out, 2);
        assert!(err.contains(what), "{args:?}: {err}");
    }
}

/// `view` reads oa_dm1 rewritten as another game ships it (external light
/// maps with deluxe maps between them, textures as loose files in a
/// `.pk3dir`) and shows what it shows of the original, pixel for pixel.
#[test]
fn the_viewer_shows_a_rewritten_map_as_the_original() {
    let test = "the_viewer_shows_a_rewritten_map_as_the_original";
    let Some(base) = surfcache_world::test_data::openarena_base(test) else {
        return;
    };
    let Some(x) = x_or_skip(test) else {
        return;
    };
    let dir = scratch("view_rewritten");
    let assets = surfcache_world::Assets::open(&base).unwrap();
    let rewritten = surfcache_world::fixtures::rewrite_map(
        &assets,
        "oa_dm1",
        &dir.join("base"),
        surfcache_world::fixtures::Layout::Deluxe { key: false },
        surfcache_world::fixtures::Spawns::All,
    )
    .unwrap();
    let shot = |b: &Path, name: &str| {
        let path = dir.join(name);
        let args = [
            "oa_dm1",
            "--base",
            b.to_str().unwrap(),
            "--autopilot",
            "--hud",
            "off",
            "--frames",
            "3",
            "--size",
            "160x120",
            "--screenshot",
            path.to_str().unwrap(),
        ];
        ok(&view_under_x(&x, &args));
        Picture::open(&path)
    };
    let original = shot(&base, "original.png");
    let other = shot(&rewritten.base, "rewritten.png");
    assert_eq!((other.width, other.height), (160, 120));
    assert_eq!(other.differences(0, 0, &original), 0);
}
