//! The renderer end to end: the cache never changes a pixel, a golden image
//! of the built-in scene, the requests replay to the same counts, and a
//! real map renders when OpenArena is installed.

use std::path::PathBuf;
use std::sync::OnceLock;

use surfcache::CacheConfig;
use surfcache_render::{
    Cache, Camera, Fallback, Frame, FrameStats, Recorder, RenderError, RenderOptions, Renderer,
    xrgb8888,
};
use surfcache_replay::{Kage, Request, replay};
use surfcache_world::tour::scene_tour;
use surfcache_world::{BuiltinOptions, CameraPath, Scene, builtin_scene};

const W: u32 = 160;
const H: u32 = 120;

fn builtin() -> &'static (Scene, CameraPath) {
    static SCENE: OnceLock<(Scene, CameraPath)> = OnceLock::new();
    SCENE.get_or_init(|| builtin_scene(&BuiltinOptions::default()))
}

fn cache(bytes: usize) -> Cache {
    Cache::new(CacheConfig::with_budget(bytes)).unwrap()
}

/// Renders `frames` frames 1/10 s apart; returns the frames and their stats.
fn fly_through(
    scene: &Scene,
    path: &CameraPath,
    mut cache: Option<&mut Cache>,
    options: RenderOptions,
    frames: usize,
) -> (Vec<Frame>, Vec<FrameStats>, Vec<Request>) {
    let mut r = Renderer::new(scene, options).unwrap();
    let (mut out, mut recorder) = (Vec::new(), Recorder::new());
    for pose in path.frames(10.0, frames) {
        let mut frame = Frame::new(W, H);
        let stats = r
            .render(cache.as_deref_mut(), &Camera::new(pose, W, H), &mut frame)
            .unwrap();
        recorder.push(&r, stats);
        out.push(frame);
    }
    let (trace, stats) = recorder.into_parts();
    (out, stats, trace)
}

fn sum(stats: &[FrameStats], f: fn(&FrameStats) -> u64) -> u64 {
    stats.iter().map(f).sum()
}

#[test]
fn caching_never_changes_a_pixel() {
    let (scene, path) = builtin();
    // Uncached fallback: a refused surface is drawn at its own level, so the
    // pixels cannot depend on the cache.
    let options = RenderOptions {
        fallback: Fallback::Direct,
        ..RenderOptions::default()
    };
    let mut huge = cache(64 << 20);
    let mut small = cache(640 << 10);
    let (a, sa, _) = fly_through(scene, path, Some(&mut huge), options, 40);
    let (b, sb, _) = fly_through(scene, path, Some(&mut small), options, 40);
    let (c, _, _) = fly_through(scene, path, None, options, 40);
    assert_eq!(sum(&sa, |s| s.rejects), 0);
    assert!(
        sum(&sb, |s| s.evictions) > 100,
        "the small cache must thrash"
    );
    println!(
        "huge: {} misses; small: {} misses, {} evictions, {} rejects",
        sum(&sa, |s| s.misses),
        sum(&sb, |s| s.misses),
        sum(&sb, |s| s.evictions),
        sum(&sb, |s| s.rejects)
    );
    assert!(sum(&sb, |s| s.misses) > sum(&sa, |s| s.misses));
    assert!(sum(&sb, |s| s.rejects) > 0, "and refuse some surfaces");
    for (i, ((a, b), c)) in a.iter().zip(&b).zip(&c).enumerate() {
        assert!(a == b, "frame {i}: small cache differs from huge");
        assert!(a == c, "frame {i}: uncached differs from cached");
    }
    // Every pixel is drawn from some piece: the built-in scene is closed.
    assert!(sa.iter().all(|s| s.pixels_covered == u64::from(W * H)));
}

fn png_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/images/builtin_160x120.png")
}

fn read_png(path: &PathBuf) -> Option<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).ok()?));
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()?];
    let info = reader.next_frame(&mut buf).ok()?;
    buf.truncate(info.buffer_size());
    Some((info.width, info.height, buf))
}

fn write_png(path: &PathBuf, frame: &Frame) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), frame.width, frame.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .unwrap()
        .write_image_data(&frame.to_rgb8())
        .unwrap();
}

/// The built-in scene 2.5 s into its path. Set `SURFCACHE_BLESS=1` to
/// rewrite the image (then look at it).
#[test]
fn golden_builtin_frame() {
    let (scene, path) = builtin();
    let mut c = cache(64 << 20);
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let mut frame = Frame::new(W, H);
    let stats = r
        .render(
            Some(&mut c),
            &Camera::new(path.sample(2.5), W, H),
            &mut frame,
        )
        .unwrap();
    assert!(stats.visible > 10 && stats.rejects == 0);
    let file = png_path();
    if std::env::var_os("SURFCACHE_BLESS").is_some() {
        write_png(&file, &frame);
        return;
    }
    let (w, h, want) =
        read_png(&file).expect("tests/images/builtin_160x120.png (SURFCACHE_BLESS=1 writes it)");
    assert_eq!((w, h), (W, H));
    let got = frame.to_rgb8();
    let differ = got
        .chunks(3)
        .zip(want.chunks(3))
        .filter(|(a, b)| a != b)
        .count();
    if differ > 0 {
        let actual = std::env::temp_dir().join("builtin_160x120.actual.png");
        write_png(&actual, &frame);
        panic!(
            "{differ} pixels differ from the golden image; this frame is in {}",
            actual.display()
        );
    }
}

#[test]
fn requests_replay_to_the_same_counts() {
    let (scene, path) = builtin();
    let config = CacheConfig::with_budget(256 << 10);
    let mut c = Cache::new(config.clone()).unwrap();
    let (_, stats, trace) = fly_through(scene, path, Some(&mut c), RenderOptions::default(), 40);
    let (hits, misses, rejects) = (
        sum(&stats, |s| s.hits),
        sum(&stats, |s| s.misses),
        sum(&stats, |s| s.rejects),
    );
    assert!(
        hits > 0 && misses > 0 && rejects > 0,
        "{hits} {misses} {rejects}"
    );
    assert_eq!(trace.len() as u64, sum(&stats, |s| s.requests));
    let s = c.stats();
    assert_eq!((s.hits, s.misses, s.rejects), (hits, misses, rejects));
    let mut kage = Kage::new(config).unwrap();
    let r = replay(&mut kage, &trace, false).summary;
    assert_eq!((r.hits, r.misses, r.rejects), (hits, misses, rejects));
    assert_eq!(r.evictions, sum(&stats, |s| s.evictions));
}

#[test]
fn bad_cameras_and_frames_are_errors() {
    let (scene, path) = builtin();
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let mut cam = Camera::new(path.sample(0.0), W, H);
    let mut frame = Frame::new(W, H);
    cam.fov_x = 0.0;
    assert!(r.render(None, &cam, &mut frame).is_err());
    let cam = Camera::new(path.sample(0.0), W, H);
    let mut wrong = Frame::new(W, H + 1);
    assert!(r.render(None, &cam, &mut wrong).is_err());
    // A camera far outside the scene sees nothing and draws the background.
    let mut far = cam;
    far.position.z += 1.0e6;
    let s = r.render(None, &far, &mut frame).unwrap();
    assert_eq!(s.visible, 0);
}

/// `render_into` with `u32` pixels renders `frames` frames of `path`
/// (1/10 s apart) as `render` does, with a renderer and a cache of its own:
/// every pixel `render`'s through [`xrgb8888`]. Returns the pixels
/// compared, and of those the sky's.
fn window_pixels_match(
    scene: &Scene,
    path: &CameraPath,
    (w, h): (u32, u32),
    frames: usize,
) -> (u64, u64) {
    let options = RenderOptions::default();
    let (mut a, mut b) = (
        Renderer::new(scene, options).unwrap(),
        Renderer::new(scene, options).unwrap(),
    );
    let (mut ca, mut cb) = (cache(8 << 20), cache(8 << 20));
    let mut frame = Frame::new(w, h);
    let mut window = vec![0xdead_beefu32; (w * h) as usize];
    let (mut compared, mut sky) = (0, 0);
    for (i, pose) in path.frames(10.0, frames).into_iter().enumerate() {
        let camera = Camera::new(pose, w, h);
        for r in [&mut a, &mut b] {
            r.set_time(i as f64 / 10.0);
        }
        let sa = a.render(Some(&mut ca), &camera, &mut frame).unwrap();
        // Every other frame asks for its buffer when texturing starts.
        let sb = if i % 2 == 0 {
            b.render_into(Some(&mut cb), &camera, &mut window).unwrap()
        } else {
            let pixels = &mut window[..];
            let buffer = move || Ok::<_, RenderError>(pixels);
            b.render_into_with(Some(&mut cb), &camera, buffer)
                .unwrap()
                .0
        };
        assert_eq!((sa.hits, sa.misses), (sb.hits, sb.misses), "frame {i}");
        let differ = frame
            .pixels
            .iter()
            .zip(&window)
            .filter(|&(&p, &q)| xrgb8888(p) != q)
            .count();
        assert_eq!(differ, 0, "frame {i}: {differ} pixels differ");
        compared += window.len() as u64;
        sky += sb.sky_pixels;
    }
    (compared, sky)
}

#[test]
fn window_pixels_are_the_frames_through_the_table() {
    let (scene, path) = builtin();
    let n = window_pixels_match(scene, path, (W, H), 40).0
        + window_pixels_match(scene, path, (640, 480), 8).0;
    assert_eq!(n, u64::from(W * H) * 40 + 640 * 480 * 8);
    // The wrong number of pixels is an error, not a panic.
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let cam = Camera::new(path.sample(0.0), W, H);
    let mut short = vec![0u32; (W * H - 1) as usize];
    assert!(r.render_into(None, &cam, &mut short).is_err());
    let n = short.len();
    let late = r.render_into_with(None, &cam, || Ok::<_, RenderError>(&mut short[..]));
    assert!(matches!(late, Err(RenderError::PixelCount { pixels, .. }) if pixels == n));
    // The buffer's own error comes back as it is.
    #[derive(Debug, PartialEq)]
    enum Window {
        Busy,
        Render(RenderError),
    }
    impl From<RenderError> for Window {
        fn from(e: RenderError) -> Window {
            Window::Render(e)
        }
    }
    let refused = r.render_into_with::<u32, &mut [u32], _>(None, &cam, || Err(Window::Busy));
    assert_eq!(refused.unwrap_err(), Window::Busy);
}

/// The same on a real map with much sky, which its own pass draws.
#[test]
fn window_pixels_of_a_map_with_sky_are_the_frames_through_the_table() {
    let Some(scene) = surfcache_world::test_data::openarena_scene(
        "window_pixels_of_a_map_with_sky_are_the_frames_through_the_table",
        "oa_ctf2",
    ) else {
        return;
    };
    let (_, path) = scene_tour(&scene).expect("oa_ctf2 has a tour");
    let (pixels, sky) = window_pixels_match(&scene, &path, (W, H), 40);
    assert!(
        sky > pixels / 100,
        "{sky} sky pixels of {pixels}: the sky pass untested"
    );
}

#[test]
fn oa_dm1_renders() {
    let Some(scene) = surfcache_world::test_data::openarena_scene("oa_dm1_renders", "oa_dm1")
    else {
        return;
    };
    let (_, path) = scene_tour(&scene).expect("oa_dm1 has a tour");
    let mut c = cache(2 << 20);
    let (_, stats, _) = fly_through(&scene, &path, Some(&mut c), RenderOptions::default(), 4);
    for s in &stats {
        assert!(s.visible > 20, "{s:?}");
        assert!(s.pixels_covered > u64::from(W * H) / 2, "{s:?}");
        assert_eq!(s.blend_errors, 0);
    }
    c.check_invariants().unwrap();
}
