//! # surfcache-view — a window on the surface-cache renderer
//!
//! `surfcache view` in a library: a window that shows the software
//! renderer of `surfcache-render` on its cache in real time, flown by hand
//! or by the tour of `surfcache run`, with a HUD (F1) and the live page
//! debugger (Tab) of `surfcache-debugger`.
//!
//! - [`flight`]: the keys and the camera they fly;
//! - [`hud`]: the HUD, its graph, the key help;
//! - [`panel`]: the live debugger, with what each frame used and built;
//! - [`present`]: a frame beside the debugger into the window's pixels;
//! - `app`: the window (winit) and its pixels (softbuffer), the frame loop
//!   (with the debugger hidden, the renderer textures straight into the
//!   window's buffer: [`surfcache_render::Renderer::render_into_with`]).
//!
//! The window is X11 only, and every system library (libX11, libxcb,
//! libxkbcommon, libXcursor, …) is opened when the window is, so the crate
//! builds on a machine without them; without a display, [`view`] returns
//! [`ViewError::NoDisplay`]. The other crates of the workspace do not
//! depend on this one: only the `surfcache` binary does, behind its `view`
//! feature.
//!
//! ```no_run
//! use surfcache::CacheConfig;
//! use surfcache_render::{Cache, RenderOptions, Renderer};
//! use surfcache_view::{CacheSource, ViewOptions, view};
//! use surfcache_world::{BuiltinOptions, builtin_scene};
//!
//! let (scene, path) = builtin_scene(&BuiltinOptions::default());
//! let renderer = Renderer::new(&scene, RenderOptions::default())?;
//! let cache = Cache::new(CacheConfig::with_budget(2 << 20))?;
//! let pool = surfcache_view::pool(0)?;
//! let summary = view(
//!     renderer,
//!     CacheSource::Keep(Box::new(cache)),
//!     &|t| path.sample(t),
//!     &pool,
//!     &mut |_frame| Ok(()),
//!     ViewOptions::default(),
//! )?;
//! println!("{} frames at {:.0} fps", summary.frames, summary.fps());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

use std::fmt;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use surfcache_render::{Cache, RenderError, Renderer};
use surfcache_world::CameraPose;
use winit::event_loop::EventLoop;
use winit::platform::x11::EventLoopBuilderExtX11;

mod app;
pub mod flight;
pub mod hud;
pub mod panel;
pub mod present;

pub use app::{layout, side_width};
/// One frame, as the recorder of [`view`] sees it (the render crate's, as
/// `surfcache run`'s frames are).
pub use surfcache_render::FrameRecord;

/// Where the live debugger is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DebuggerMode {
    /// Hidden.
    #[default]
    Off,
    /// On the right of the 3D view (the window grows to make room).
    Side,
    /// The whole window (the flight goes on unseen).
    Full,
}

impl DebuggerMode {
    /// Every mode, in the order Tab cycles through them.
    pub const ALL: [DebuggerMode; 3] = [DebuggerMode::Off, DebuggerMode::Side, DebuggerMode::Full];
}

impl fmt::Display for DebuggerMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DebuggerMode::Off => "off",
            DebuggerMode::Side => "side",
            DebuggerMode::Full => "full",
        })
    }
}

impl FromStr for DebuggerMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        DebuggerMode::ALL
            .into_iter()
            .find(|m| m.to_string() == s)
            .ok_or_else(|| format!("`{s}` is not a debugger mode: off, side or full"))
    }
}

/// How the viewer runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// The 3D view's size in pixels (the window's, without the debugger).
    /// Default value: 640 × 480.
    pub size: (u32, u32),
    /// The tour's frame rate when scripted: frame `i` shows the tour at
    /// `i / fps` seconds, as `surfcache run`'s frame `i`. Default value: 30.
    pub fps: f32,
    /// Start on the tour. Default value: false (flown by hand).
    pub autopilot: bool,
    /// Render this many frames, then stop (a scripted run: no input, the
    /// tour's clock steps by frames). Default value: none.
    pub frames: Option<u32>,
    /// After the last frame of a scripted run, write the window's pixels
    /// (read back from the window) to this PNG. Default value: none.
    pub screenshot: Option<PathBuf>,
    /// Show the HUD. Default value: true.
    pub hud: bool,
    /// Where the debugger starts. Default value: off.
    pub debugger: DebuggerMode,
    /// A click at this window pixel after the last frame of a scripted run
    /// (a script's way to select a surface in the debugger). Default
    /// value: none.
    pub click: Option<(u32, u32)>,
    /// The surface the debugger shows the details of from the start, by
    /// its key (as a trace writes it). Default value: none.
    pub select: Option<u64>,
    /// The window's title. Default value: "surfcache view".
    pub title: String,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            size: (640, 480),
            fps: 30.0,
            autopilot: false,
            frames: None,
            screenshot: None,
            hud: true,
            debugger: DebuggerMode::Off,
            click: None,
            select: None,
            title: "surfcache view".to_string(),
        }
    }
}

/// The cache the viewer renders on.
pub enum CacheSource<'a> {
    /// This cache, whatever the window's size.
    Keep(Box<Cache>),
    /// A new cache for each render size (`width`, `height`): a cache that
    /// follows the size of the window. An `Err` is a message.
    FollowSize(Box<dyn FnMut(u32, u32) -> Result<Cache, String> + 'a>),
}

/// What a flight did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ViewSummary {
    /// Frames shown.
    pub frames: u64,
    /// Seconds from the start of the first frame to the end of the last.
    pub seconds: f64,
    /// Of those, the renderer's.
    pub render_seconds: f64,
    /// The window's seconds beside the renderer's: waiting for the
    /// window's buffer (for the X server to have copied the last frame
    /// out; with the debugger hidden, while the frame's first stages run,
    /// so the two may add up to more than `seconds`), copying the frame in
    /// beside the debugger, drawing the HUD and debugger, and presenting.
    pub present_seconds: f64,
    /// Requests to the cache.
    pub requests: u64,
    /// Hits.
    pub hits: u64,
    /// Misses (surfaces built).
    pub misses: u64,
    /// Rejects.
    pub rejects: u64,
    /// Texels built.
    pub texels_built: u64,
    /// The last render size.
    pub width: u32,
    /// The last render size.
    pub height: u32,
}

impl ViewSummary {
    /// Frames per second, everything included.
    pub fn fps(&self) -> f64 {
        if self.seconds > 0.0 && self.frames > 1 {
            // `seconds` spans the frames from the first's start.
            self.frames as f64 / self.seconds
        } else {
            0.0
        }
    }
}

/// Why the viewer could not run.
#[derive(Debug)]
pub enum ViewError {
    /// No display to open a window on.
    NoDisplay(String),
    /// The window or its pixels failed.
    Window(String),
    /// The cache for a new size could not be made.
    Cache(String),
    /// The renderer refused a frame.
    Render(RenderError),
    /// The recorder failed (its message).
    Record(String),
    /// The screenshot could not be written.
    Screenshot {
        /// Where it was going.
        path: PathBuf,
        /// Why.
        error: String,
    },
}

/// What to install for the window on Debian and Ubuntu.
pub const DISPLAY_PACKAGES: &str =
    "libx11-6 libx11-xcb1 libxcb1 libxkbcommon-x11-0 libxcursor1 libxrandr2 libxi6";

impl fmt::Display for ViewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ViewError::NoDisplay(why) => write!(
                f,
                "cannot open a window: {why}. The viewer needs an X11 display: run it on a \
                 desktop (X11, or Wayland with XWayland), over `ssh -X`, or headless under \
                 `xvfb-run -a surfcache view …`; a machine without the display libraries needs \
                 `apt-get install {DISPLAY_PACKAGES}` (and `xvfb` for xvfb-run)"
            ),
            ViewError::Window(e) => write!(f, "window: {e}"),
            ViewError::Cache(e) => write!(f, "cache for the new window size: {e}"),
            ViewError::Render(e) => write!(f, "rendering: {e}"),
            ViewError::Record(e) => write!(f, "recording: {e}"),
            ViewError::Screenshot { path, error } => {
                write!(f, "screenshot {}: {error}", path.display())
            }
        }
    }
}

impl std::error::Error for ViewError {}

impl From<RenderError> for ViewError {
    fn from(e: RenderError) -> ViewError {
        ViewError::Render(e)
    }
}

/// Runs `f`, turning a panic into `Err` with its message and keeping the
/// panic hook quiet meanwhile: winit panics where a system library it
/// opens at run time is missing (libxkbcommon-x11), and the viewer
/// reports that as [`ViewError::NoDisplay`] instead.
fn without_panic<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = std::panic::catch_unwind(AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    r.map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a window library failed".to_string())
    })
}

/// A thread pool for [`view`]: `threads` workers (0: one per core) and,
/// as one more, the calling thread, which must be the one that calls
/// [`view`] (the window's) and must not be a thread of another pool.
///
/// The window thread, a thread of the pool, runs each frame's passes
/// itself with the workers, instead of handing the render to a worker
/// and sleeping until it is over: two waits for the scheduler a frame
/// fewer, which on a machine whose cores are busy were a large part of
/// the viewer's frame (`BENCHMARKS.md`, "The viewer against `run`"); and
/// the window's buffer, which cannot leave its thread, is asked for by
/// the renderer when texturing starts. (With another pool the buffer is
/// taken before the render.) The pool is not freed
/// before the process ends (rayon keeps a pool that a thread of the
/// caller's joined).
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    let workers = match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(workers + 1)
        .use_current_thread()
        .build()
}

/// Opens the window and flies until it is closed (`Q`, or the window's
/// close button) or, scripted, until the last frame. `tour(t)` is the
/// camera of the tour at `t` seconds; `record` sees every frame (its `Err`
/// stops the flight). The renderer is the one flown; its options are
/// the caller's. `pool` is best one of [`pool`], made on this thread.
pub fn view<'s>(
    renderer: Renderer<'s>,
    cache: CacheSource<'_>,
    tour: &dyn Fn(f32) -> CameraPose,
    pool: &rayon::ThreadPool,
    record: &mut dyn FnMut(&FrameRecord<'_>) -> Result<(), String>,
    options: ViewOptions,
) -> Result<ViewSummary, ViewError> {
    let (w, h) = options.size;
    if !(1..=surfcache_render::camera::MAX_SIZE).contains(&w)
        || !(1..=surfcache_render::camera::MAX_SIZE).contains(&h)
    {
        return Err(ViewError::Window(format!("a view of {w}x{h} pixels")));
    }
    let event_loop = without_panic(|| EventLoop::builder().with_any_thread(true).build())
        .map_err(ViewError::NoDisplay)?
        .map_err(|e| ViewError::NoDisplay(os_message(&e.to_string())))?;
    let hooks = app::Hooks {
        tour,
        sink: record,
        pool,
    };
    let mut app = app::App::new(renderer, cache, hooks, options)?;
    let ran = without_panic(|| event_loop.run_app(&mut app));
    match ran {
        Err(p) => return Err(ViewError::Window(p)),
        Ok(Err(e)) => return Err(ViewError::Window(e.to_string())),
        Ok(Ok(())) => {}
    }
    match app.error.take() {
        Some(e) => Err(e),
        None => Ok(app.summary),
    }
}

/// A winit error without its "os error at SOURCE-FILE:LINE: " prefix,
/// which names a file of the machine that built the binary.
fn os_message(s: &str) -> String {
    let msg = match s.strip_prefix("os error at ") {
        Some(rest) => rest.split_once(": ").map_or(rest, |(_, m)| m),
        None => s,
    };
    msg.trim_end_matches('.').to_string()
}

/// Writes `0x00RRGGBB` pixels (the top byte is ignored) as an RGB PNG,
/// whole or not at all: to `NAME.partial` beside it, renamed when complete
/// (as the command line's other outputs).
pub fn write_png(path: &Path, width: u32, height: u32, pixels: &[u32]) -> std::io::Result<()> {
    if pixels.len() as u64 != u64::from(width) * u64::from(height) {
        return Err(std::io::Error::other(format!(
            "{} pixels for a {width}x{height} picture",
            pixels.len()
        )));
    }
    let mut partial = path.file_name().unwrap_or_default().to_os_string();
    partial.push(".partial");
    let partial = path.with_file_name(partial);
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    let rgb: Vec<u8> = pixels
        .iter()
        .flat_map(|&p| [(p >> 16) as u8, (p >> 8) as u8, p as u8])
        .collect();
    w.write_image_data(&rgb).map_err(std::io::Error::other)?;
    w.finish().map_err(std::io::Error::other)?;
    let written = std::fs::write(&partial, &bytes).and_then(|()| std::fs::rename(&partial, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debugger_modes_round_trip() {
        for m in DebuggerMode::ALL {
            assert_eq!(m.to_string().parse::<DebuggerMode>(), Ok(m));
        }
        assert!(
            "beside"
                .parse::<DebuggerMode>()
                .unwrap_err()
                .contains("off, side or full")
        );
    }

    #[test]
    fn a_panic_becomes_its_message() {
        assert_eq!(without_panic(|| 3), Ok(3));
        let e = without_panic(|| -> u32 { panic!("no libxkbcommon") }).unwrap_err();
        assert_eq!(e, "no libxkbcommon");
    }

    #[test]
    fn os_errors_lose_the_source_file() {
        assert_eq!(
            os_message("os error at /src/x11/mod.rs:788: Failed to open connection to X server"),
            "Failed to open connection to X server"
        );
        assert_eq!(os_message("DISPLAY is not set."), "DISPLAY is not set");
    }

    #[test]
    fn png_round_trip() {
        let dir = std::env::temp_dir().join(format!("surfcache-view-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.png");
        let px = [0xff12_3456u32, 0x0000_00ff, 0x00ff_0000, 0x0000_ff00];
        write_png(&path, 2, 2, &px).unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (2, 2));
        assert_eq!(
            &buf[..12],
            &[0x12, 0x34, 0x56, 0, 0, 255, 255, 0, 0, 0, 255, 0]
        );
        assert!(write_png(&path, 3, 2, &px).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
