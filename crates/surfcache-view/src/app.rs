//! The window and its frame loop (winit + softbuffer).
//!
//! One frame, on each redraw:
//!
//! ```text
//! layout (window size, debugger mode) ─► render size (with a cache that
//!   follows the size, a new cache when it changes)
//! ─► camera: the tour at its clock, or flown by hand
//! ─► renderer.render_into_with on the cache, writing 0x00RRGGBB pixels
//!    ├ debugger hidden: straight into the window's buffer
//!    └ debugger shown: into a frame of the view's size, then copied in
//! ─► the frame's requests to the recorder
//! ─► HUD, key help, live debugger ─► present (and, after the last frame
//!   of a scripted run, a screenshot)
//! ```
//!
//! With the debugger hidden the window's buffer is the frame: the
//! texturing pass writes the window's pixels as it samples the texels
//! (no conversion pass, no copy). softbuffer waits in `buffer_mut` for
//! the X server to have copied a surface's last frame out of its shared
//! memory, so the window has two surfaces, presented in turn (a frame is
//! drawn into one while the server copies the last out of the other),
//! and the buffer is asked for only when texturing starts. The passes run
//! on this thread, one of the pool's ([`crate::pool`]), with the pool's
//! workers.
//! (A pipeline that rendered frame N + 1 off screen while this thread
//! copied frame N in and presented it measured slower: `BENCHMARKS.md`,
//! "The viewer against `run`".)
//!
//! The window's size is the last one winit reported (`Resized`), not asked
//! of the X server each frame: that question is a round trip, which waits
//! behind the server's copy of the previous frame.
//!
//! A run with a frame count (`ViewOptions::frames`) is scripted: the tour's
//! clock steps `1 / fps` a frame, as `surfcache run`'s does, so its frames
//! are `run`'s frames; without one, the tour follows the wall clock. Its
//! last frame is presented before the screenshot.

use std::num::NonZeroU32;
use std::path::Path;
use std::rc::Rc;
use std::time::{Duration, Instant};

use softbuffer::{Context, SoftBufferError, Surface};
use surfcache_debugger::{Canvas, Rect, colors};
use surfcache_render::{Cache, Camera, FramePixels, FrameStats, Renderer, SurfaceKey, TourClock};
use surfcache_world::CameraPose;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{DeviceEvent, DeviceId, ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::PhysicalKey;
use winit::window::{CursorGrabMode, Window, WindowId};

use crate::flight::{Held, Key, fly, key, look};
use crate::hud::{History, HudData, Sample, draw_help, draw_hud};
use crate::panel::LiveDebugger;
use crate::present::copy_frame;
use crate::{CacheSource, DebuggerMode, FrameRecord, ViewError, ViewOptions, ViewSummary};

/// Seconds the key help stays up at start (any key but `H` hides it sooner).
const HELP_SECONDS: f64 = 12.0;

/// The narrowest 3D view beside the debugger, pixels.
const MIN_VIEW: u32 = 64;

/// Width of the debugger beside a view `height` pixels tall.
pub fn side_width(height: u32) -> u32 {
    height.max(400)
}

/// Where the 3D view and the debugger go in a `width × height` window, and
/// the size the renderer draws at (`last` in full-window mode, where the
/// view is hidden but the flight goes on).
pub fn layout(
    width: u32,
    height: u32,
    mode: DebuggerMode,
    last: (u32, u32),
) -> (Option<Rect>, Option<Rect>, (u32, u32)) {
    let whole = Rect::new(0, 0, width, height);
    match mode {
        DebuggerMode::Off => (Some(whole), None, (width, height)),
        DebuggerMode::Full => (None, Some(whole), last),
        DebuggerMode::Side => {
            // The panel's width, unless that leaves the view too narrow to
            // fly by: then half and half.
            let panel = if width >= side_width(height) + MIN_VIEW {
                side_width(height)
            } else {
                width / 2
            };
            let view = width - panel;
            (
                Some(Rect::new(0, 0, view, height)),
                Some(Rect::new(view as i32, 0, panel, height)),
                (view, height),
            )
        }
    }
}

type Follow<'h> = Box<dyn FnMut(u32, u32) -> Result<Cache, String> + 'h>;

type WindowSurface = Surface<Rc<Window>, Rc<Window>>;

/// What is drawn over the frame: the HUD (its numbers taken before the
/// next frame changes them), the key help.
#[derive(Clone, Copy)]
struct Overlay {
    hud: Option<HudData>,
    help: bool,
}

/// Draws `frame` (its pixels and size) into the view of the window's
/// buffer (`size`), with the overlay (the HUD's graph from `history`)
/// and, where the panel is, whatever `draw_panel` draws there, and
/// presents it.
fn draw_window(
    surface: &mut WindowSurface,
    (frame, (fw, fh)): (&[u32], (u32, u32)),
    size: (u32, u32),
    view: Option<Rect>,
    (overlay, history): (Overlay, &History),
    draw_panel: impl FnOnce(&mut Canvas<'_>),
) -> Result<(), ViewError> {
    let (w, h) = size;
    let (Some(nw), Some(nh)) = (NonZeroU32::new(w), NonZeroU32::new(h)) else {
        return Ok(());
    };
    surface
        .resize(nw, nh)
        .map_err(|e| window_err("sizing the window's buffer", e))?;
    let mut buffer = surface
        .buffer_mut()
        .map_err(|e| window_err("getting the window's buffer", e))?;
    let mut canvas = Canvas::new(&mut buffer, w, h)
        .ok_or_else(|| ViewError::Window("the window's buffer has another size".into()))?;
    if let Some(v) = view {
        if fw <= w && fh <= h && frame.len() == fw as usize * fh as usize {
            copy_frame(frame, fw as usize, canvas.pixels_mut(), w as usize);
            // The frame fills the view except for a frame or two after a
            // resize; the rest is background.
            let (vw, vh) = (v.w.min(w), v.h.min(h));
            if fw < vw {
                canvas.fill(Rect::new(fw as i32, 0, vw - fw, vh), colors::BACKGROUND);
            }
            if fh < vh {
                canvas.fill(
                    Rect::new(0, fh as i32, fw.min(vw), vh - fh),
                    colors::BACKGROUND,
                );
            }
        } else {
            canvas.fill(v, colors::BACKGROUND);
        }
        if let Some(data) = &overlay.hud {
            draw_hud(&mut canvas, v, data, history);
        }
    }
    draw_panel(&mut canvas);
    if overlay.help {
        draw_help(&mut canvas, Rect::new(0, 0, w, h));
    }
    buffer
        .present()
        .map_err(|e| window_err("presenting the frame", e))
}

fn window_err(what: &str, e: SoftBufferError) -> ViewError {
    ViewError::Window(format!("{what}: {e}"))
}

/// Everything that happens to the hooks of one frame.
pub(crate) struct Hooks<'h> {
    pub tour: &'h dyn Fn(f32) -> CameraPose,
    pub sink: &'h mut dyn FnMut(&FrameRecord<'_>) -> Result<(), String>,
    pub pool: &'h rayon::ThreadPool,
}

pub(crate) struct App<'s, 'h> {
    renderer: Renderer<'s>,
    /// The light `L` turns on and off.
    carried: surfcache_render::DynamicLight,
    cache: Cache,
    /// Makes the cache for a new render size, when the cache follows it.
    follow: Option<Follow<'h>>,
    hooks: Hooks<'h>,
    options: ViewOptions,
    window: Option<Rc<Window>>,
    /// The window's pixel buffer the next frame is drawn into, and the
    /// other one: two softbuffer surfaces on the one window, presented in
    /// turn ([`App::turn`]).
    surface: Option<WindowSurface>,
    spare: Option<WindowSurface>,
    /// The window's inner size, as winit last reported it.
    size: (u32, u32),
    /// The last frame rendered off the window (beside the debugger), its
    /// size, and whether it has been presented.
    frame: Vec<u32>,
    frame_size: (u32, u32),
    shown: bool,
    /// The last frame was rendered straight into the window's buffer
    /// (`frame` does not hold it).
    direct: bool,
    /// The frame the next render off the window draws into.
    back: Vec<u32>,
    /// The size the renderer draws at (the cache's, when it follows).
    render_size: (u32, u32),
    mode: DebuggerMode,
    hud: bool,
    help_until: Option<f64>,
    autopilot: bool,
    tour_step: u64,
    tour_clock: f64,
    pose: CameraPose,
    held: Held,
    captured: bool,
    cursor: (f64, f64),
    /// Frames rendered, and of those, by the current cache.
    index: u64,
    cache_frame: u64,
    started: Instant,
    first_frame: Option<Instant>,
    last_frame: Option<Instant>,
    history: History,
    stats: FrameStats,
    frame_ms: f64,
    debugger: LiveDebugger,
    pub summary: ViewSummary,
    pub error: Option<ViewError>,
    done: bool,
}

impl<'s, 'h> App<'s, 'h> {
    pub fn new(
        renderer: Renderer<'s>,
        source: CacheSource<'h>,
        hooks: Hooks<'h>,
        options: ViewOptions,
    ) -> Result<App<'s, 'h>, ViewError> {
        let (w, h) = options.size;
        let (cache, follow) = match source {
            CacheSource::Keep(cache) => (*cache, None),
            CacheSource::FollowSize(mut f) => (f(w, h).map_err(ViewError::Cache)?, Some(f)),
        };
        let pose = (hooks.tour)(0.0);
        let mut debugger = LiveDebugger::default();
        debugger.select(options.select.map(SurfaceKey::from_u64));
        let scripted = options.frames.is_some();
        Ok(App {
            carried: renderer
                .options()
                .dlight
                .unwrap_or(crate::flight::CARRIED_LIGHT),
            renderer,
            cache,
            follow,
            hooks,
            frame: Vec::new(),
            frame_size: (0, 0),
            shown: true,
            direct: false,
            back: Vec::new(),
            render_size: (w, h),
            size: (w, h),
            mode: options.debugger,
            hud: options.hud,
            help_until: (!scripted).then_some(HELP_SECONDS),
            autopilot: options.autopilot,
            tour_step: 0,
            tour_clock: 0.0,
            pose,
            held: Held::default(),
            captured: false,
            cursor: (0.0, 0.0),
            index: 0,
            cache_frame: 0,
            started: Instant::now(),
            first_frame: None,
            last_frame: None,
            history: History::default(),
            stats: FrameStats::default(),
            frame_ms: 0.0,
            debugger,
            summary: ViewSummary {
                width: w,
                height: h,
                ..ViewSummary::default()
            },
            error: None,
            done: false,
            window: None,
            surface: None,
            spare: None,
            options,
        })
    }

    fn scripted(&self) -> bool {
        self.options.frames.is_some()
    }

    /// The tour's clock when scripted: `run`'s.
    fn tour_clock(&self) -> TourClock {
        TourClock {
            fps: self.options.fps,
        }
    }

    /// The flight's clock, seconds: frames over fps when scripted (so that
    /// flashes last the same frames in every run), else the wall clock.
    fn clock(&self) -> f64 {
        if self.scripted() {
            self.tour_clock().time(self.index)
        } else {
            self.started.elapsed().as_secs_f64()
        }
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ViewError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        self.done = true;
        event_loop.exit();
    }

    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewError> {
        let (w, h) = self.options.size;
        let extra = if self.mode == DebuggerMode::Side {
            side_width(h)
        } else {
            0
        };
        let attrs = Window::default_attributes()
            .with_title(self.options.title.clone())
            .with_inner_size(PhysicalSize::new(w + extra, h));
        let window = Rc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| ViewError::Window(format!("creating the window: {e}")))?,
        );
        let context = Context::new(window.clone())
            .map_err(|e| ViewError::Window(format!("connecting softbuffer to the display: {e}")))?;
        let surface = || {
            Surface::new(&context, window.clone())
                .map_err(|e| ViewError::Window(format!("creating the window's pixel buffer: {e}")))
        };
        self.surface = Some(surface()?);
        self.spare = Some(surface()?);
        let size = window.inner_size();
        self.size = (size.width, size.height);
        self.window = Some(window);
        Ok(())
    }

    /// After a present, the other surface for the next frame. softbuffer
    /// keeps one shared-memory segment a surface and, in `buffer_mut`,
    /// waits for the X server to have copied that surface's last frame out
    /// of it; with two in turn, a frame is drawn into one while the server
    /// copies the last frame out of the other, and the wait is for the
    /// frame before (long done).
    fn turn(&mut self) {
        if self.spare.is_some() {
            std::mem::swap(&mut self.surface, &mut self.spare);
        }
    }

    fn capture(&mut self, on: bool) {
        let Some(w) = &self.window else { return };
        if on {
            let grabbed = w
                .set_cursor_grab(CursorGrabMode::Locked)
                .or_else(|_| w.set_cursor_grab(CursorGrabMode::Confined))
                .is_ok();
            w.set_cursor_visible(!grabbed);
            self.captured = grabbed;
        } else {
            let _ = w.set_cursor_grab(CursorGrabMode::None);
            w.set_cursor_visible(true);
            self.captured = false;
        }
    }

    fn window_size(&self) -> (u32, u32) {
        self.size
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, k: Key, down: bool, repeat: bool) {
        if let Key::Move(m) = k {
            self.held.set(m, down);
            if down && self.held.moving() && self.autopilot {
                self.autopilot = false; // take over where the tour was
            }
            return;
        }
        if !down || repeat {
            return;
        }
        if k != Key::Help {
            self.help_until = None;
        }
        match k {
            Key::Move(_) => {}
            Key::Autopilot => self.autopilot = !self.autopilot,
            Key::Hud => self.hud = !self.hud,
            Key::Light => {
                let mut o = *self.renderer.options();
                o.dlight = match o.dlight {
                    Some(_) => None,
                    None => Some(self.carried),
                };
                self.renderer.set_options(o);
            }
            Key::Help => {
                self.help_until = match self.help_until {
                    Some(_) => None,
                    None => Some(f64::INFINITY),
                }
            }
            Key::Release => self.capture(false),
            Key::Quit => {
                self.done = true;
                event_loop.exit();
            }
            Key::Debugger => {
                let (w, h) = self.window_size();
                let last = self.render_size;
                let next = match self.mode {
                    DebuggerMode::Off => DebuggerMode::Side,
                    DebuggerMode::Side => DebuggerMode::Full,
                    DebuggerMode::Full => DebuggerMode::Off,
                };
                // Grow and shrink the window so the 3D view keeps its size
                // (a window manager may refuse: then the view gives way).
                if let Some(win) = &self.window {
                    match (self.mode, next) {
                        (DebuggerMode::Off, DebuggerMode::Side) => {
                            let _ = win.request_inner_size(PhysicalSize::new(w + side_width(h), h));
                        }
                        (DebuggerMode::Full, DebuggerMode::Off) => {
                            let _ = win.request_inner_size(PhysicalSize::new(last.0, last.1));
                        }
                        _ => {}
                    }
                }
                self.mode = next;
            }
        }
    }

    fn click(&mut self, x: f64, y: f64) {
        let (w, h) = self.window_size();
        let (view, panel, _) = layout(w, h, self.mode, self.render_size);
        let (x, y) = (x as i32, y as i32);
        if let Some(p) = panel.filter(|p| p.contains(x, y)) {
            self.debugger.click(&self.cache, p, x, y);
        } else if view.is_some_and(|v| v.contains(x, y)) {
            self.capture(true);
        }
    }

    /// The camera of the next frame, with the frame buffer (and, when it
    /// follows the size, the cache) for its render size; `None` while the
    /// window is minimised.
    fn prepare(&mut self, dt: f64) -> Result<Option<Camera>, ViewError> {
        let (w, h) = self.window_size();
        let (_, _, (rw, rh)) = layout(w, h, self.mode, self.render_size);
        if rw == 0 || rh == 0 {
            return Ok(None); // minimised
        }
        if (rw, rh) != self.render_size {
            self.render_size = (rw, rh);
            if let Some(follow) = self.follow.as_mut() {
                self.cache = follow(rw, rh).map_err(ViewError::Cache)?;
                self.cache_frame = 0;
                self.debugger.reset();
            }
        }
        if self.autopilot {
            self.pose = if self.scripted() {
                let clock = self.tour_clock();
                (self.hooks.tour)(clock.tour_time(self.tour_step))
            } else {
                self.tour_clock += dt;
                (self.hooks.tour)(self.tour_clock as f32)
            };
            self.tour_step += 1;
        } else {
            self.pose = fly(self.pose, self.held, dt as f32);
        }
        // The scene's clock (the sky's clouds), as `run`'s: frames over fps
        // when scripted, else the wall clock.
        self.renderer.set_time(self.clock());
        Ok(Some(Camera::new(self.pose, rw, rh)))
    }

    /// The overlay of the frame last rendered.
    fn overlay(&self) -> Overlay {
        let hud = self.hud.then(|| {
            let st = self.cache.stats();
            HudData {
                fps: self.history.fps(),
                frame_ms: self.frame_ms,
                render_ms: self.stats.total.as_secs_f64() * 1000.0,
                requests: self.stats.requests,
                hits: self.stats.hits,
                requests_total: self.summary.requests,
                hits_total: self.summary.hits,
                texels_built: self.stats.texels_built,
                texels_deferred: self.stats.texels_deferred,
                rejects: self.stats.rejects,
                rejects_total: self.summary.rejects,
                waste_pct: self.stats.waste_pct,
                free_pct: self.stats.free_pct,
                cache_texels: st.cache_texels,
                texel_bytes: 2,
                pages: st.pages,
                size: (self.summary.width, self.summary.height),
                autopilot: self.autopilot,
            }
        });
        Overlay {
            hud,
            help: self.help_until.is_some_and(|t| self.clock() < t),
        }
    }

    /// Renders the next frame and presents it: with the debugger hidden,
    /// straight into the window's buffer; beside it, into a frame of its
    /// own, copied into the window after.
    fn step(&mut self, dt: f64) -> Result<(), ViewError> {
        let Some(camera) = self.prepare(dt)? else {
            return Ok(());
        };
        let (w, h) = self.window_size();
        let (_, panel, _) = layout(w, h, self.mode, self.render_size);
        if panel.is_none()
            && self.render_size == (w, h)
            && let Some(mut surface) = self.surface.take()
        {
            let drawn = self.draw_direct(&mut surface, &camera);
            self.surface = Some(surface);
            drawn?;
            self.turn();
            return Ok(());
        }
        let (rw, rh) = self.render_size;
        self.back.resize(rw as usize * rh as usize, 0);
        let (renderer, cache, back) = (&mut self.renderer, &mut self.cache, &mut self.back);
        let stats = self
            .hooks
            .pool
            .install(|| renderer.render_into(Some(cache), &camera, back))
            .map_err(ViewError::Render)?;
        std::mem::swap(&mut self.frame, &mut self.back);
        self.frame_size = self.render_size;
        self.shown = false;
        self.direct = false;
        let frame = std::mem::take(&mut self.frame);
        let recorded = self.rendered(&camera, stats, FramePixels::Xrgb8888(&frame));
        self.frame = frame;
        recorded?;
        self.compose()
    }

    /// A frame rendered straight into the window's buffer (the window's
    /// size), then the recorder, the overlay over it, and the present.
    /// The buffer is asked for only when the texturing pass needs it
    /// ([`Renderer::render_into_with`]): softbuffer waits there for the X
    /// server to have copied this surface's last frame (the one before
    /// last, [`App::turn`]) out of it.
    fn draw_direct(
        &mut self,
        surface: &mut WindowSurface,
        camera: &Camera,
    ) -> Result<(), ViewError> {
        let (w, h) = self.render_size;
        let (Some(nw), Some(nh)) = (NonZeroU32::new(w), NonZeroU32::new(h)) else {
            return Ok(());
        };
        surface
            .resize(nw, nh)
            .map_err(|e| window_err("sizing the window's buffer", e))?;
        let mut waited = Duration::ZERO;
        let wait = &mut waited;
        let buffer_of = move || {
            let surface = surface; // moved in: the buffer borrows it
            let asked = Instant::now();
            let buffer = surface
                .buffer_mut()
                .map_err(|e| window_err("getting the window's buffer", e));
            *wait = asked.elapsed();
            buffer
        };
        let (renderer, cache) = (&mut self.renderer, &mut self.cache);
        let (stats, mut buffer) = if self.hooks.pool.current_thread_index().is_some() {
            // This thread is one of the pool's: the passes run on it.
            renderer.render_into_with(Some(cache), camera, buffer_of)?
        } else {
            // The window's buffer stays on this thread; the render goes to
            // the pool with the buffer in hand.
            let mut buffer = buffer_of()?;
            let pixels: &mut [u32] = &mut buffer;
            let stats = self
                .hooks
                .pool
                .install(|| renderer.render_into(Some(cache), camera, pixels))?;
            (stats, buffer)
        };
        self.shown = true;
        self.direct = true;
        self.rendered(camera, stats, FramePixels::Xrgb8888(&buffer))?;
        let start = Instant::now();
        let overlay = self.overlay();
        let mut canvas = Canvas::new(&mut buffer, w, h)
            .ok_or_else(|| ViewError::Window("the window's buffer has another size".into()))?;
        let whole = Rect::new(0, 0, w, h);
        if let Some(data) = &overlay.hud {
            draw_hud(&mut canvas, whole, data, &self.history);
        }
        if overlay.help {
            draw_help(&mut canvas, whole);
        }
        buffer
            .present()
            .map_err(|e| window_err("presenting the frame", e))?;
        self.summary.present_seconds += (waited + start.elapsed()).as_secs_f64();
        Ok(())
    }

    /// The bookkeeping of a frame just rendered: the recorder, the
    /// debugger's record of what it used and built, the summary.
    fn rendered(
        &mut self,
        camera: &Camera,
        stats: FrameStats,
        pixels: FramePixels<'_>,
    ) -> Result<(), ViewError> {
        (self.hooks.sink)(&FrameRecord {
            index: self.index,
            camera,
            stats: &stats,
            requests: self.renderer.requests(),
            pixels,
            autopilot: self.autopilot,
        })
        .map_err(ViewError::Record)?;
        let track = self.mode != DebuggerMode::Off;
        let now = self.clock();
        self.debugger
            .end_frame(&self.cache, self.cache_frame, now, track);
        self.cache_frame += 1;
        self.index += 1;
        let s = &mut self.summary;
        s.frames += 1;
        s.requests += stats.requests;
        s.hits += stats.hits;
        s.misses += stats.misses;
        s.rejects += stats.rejects;
        s.texels_built += stats.texels_built;
        s.render_seconds += stats.total.as_secs_f64();
        (s.width, s.height) = self.render_size;
        self.stats = stats;
        Ok(())
    }

    /// Draws the window's pixels from the last frame rendered off the
    /// window and presents them. (A frame rendered into the window is
    /// presented as it is drawn: with the debugger hidden nothing else in
    /// the window changes until the next frame.)
    fn compose(&mut self) -> Result<(), ViewError> {
        let start = Instant::now();
        let (w, h) = self.window_size();
        let (view, panel, _) = layout(w, h, self.mode, self.render_size);
        let clock = self.clock();
        let overlay = self.overlay();
        let Some(surface) = self.surface.as_mut() else {
            return Ok(());
        };
        let (debugger, cache) = (&self.debugger, &self.cache);
        let frame = self.cache_frame.saturating_sub(1);
        // A frame that went to the window is not kept: the view is redrawn
        // as background until the next.
        let pixels = if self.direct {
            &[][..]
        } else {
            &self.frame[..]
        };
        draw_window(
            surface,
            (pixels, self.frame_size),
            (w, h),
            view,
            (overlay, &self.history),
            |canvas| {
                if let Some(p) = panel {
                    debugger.draw(canvas, p, cache, frame, clock);
                }
            },
        )?;
        self.shown = true;
        self.turn();
        self.summary.present_seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    fn screenshot(&mut self, path: &Path) -> Result<(), ViewError> {
        let (w, h) = self.window_size();
        let surface = self
            .surface
            .as_mut()
            .ok_or_else(|| ViewError::Window("no window to take a screenshot of".into()))?;
        let pixels = surface.fetch().map_err(|e| ViewError::Screenshot {
            path: path.to_path_buf(),
            error: format!("reading the window's pixels back: {e}"),
        })?;
        crate::write_png(path, w, h, &pixels).map_err(|e| ViewError::Screenshot {
            path: path.to_path_buf(),
            error: e.to_string(),
        })
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) {
        let start = Instant::now();
        let dt = self
            .last_frame
            .map_or(0.0, |t| (start - t).as_secs_f64().min(0.1));
        self.first_frame.get_or_insert(start);
        if let Err(e) = self.step(dt) {
            return self.fail(event_loop, e);
        }
        let end = Instant::now();
        self.frame_ms = (end - start).as_secs_f64() * 1000.0;
        self.summary.seconds = (end - self.first_frame.unwrap_or(start)).as_secs_f64();
        self.history.push(Sample {
            at: (end - self.started).as_secs_f64(),
            frame_ms: self.frame_ms as f32,
            texels_built: self.stats.texels_built,
        });
        self.last_frame = Some(start);
        if self
            .options
            .frames
            .is_some_and(|n| self.index >= u64::from(n))
        {
            self.finish(event_loop);
        }
    }

    /// The end of a scripted run: the last frame shown, the click (and a
    /// composition after it), the screenshot.
    fn finish(&mut self, event_loop: &ActiveEventLoop) {
        let result = (|| {
            if !self.shown {
                self.compose()?;
            }
            if let Some((x, y)) = self.options.click {
                self.click(f64::from(x), f64::from(y));
                // The debugger shows what was clicked; without it the window
                // stays as the last frame left it.
                if !self.direct {
                    self.compose()?;
                }
            }
            if let Some(path) = self.options.screenshot.clone() {
                self.screenshot(&path)?;
            }
            Ok(())
        })();
        if let Err(e) = result {
            return self.fail(event_loop, e);
        }
        self.done = true;
        event_loop.exit();
    }
}

impl ApplicationHandler for App<'_, '_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        event_loop.set_control_flow(ControlFlow::Poll);
        if let Err(e) = self.open(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        if self.done {
            return;
        }
        match event {
            WindowEvent::CloseRequested => {
                self.done = true;
                event_loop.exit();
            }
            WindowEvent::Resized(size) => self.size = (size.width, size.height),
            WindowEvent::RedrawRequested => self.redraw(event_loop),
            WindowEvent::Focused(false) => {
                self.held.clear();
                self.capture(false);
            }
            // A scripted run takes no input: its frames are the tour's.
            _ if self.scripted() => {}
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key
                    && let Some(k) = key(code)
                {
                    let down = event.state == ElementState::Pressed;
                    self.key(event_loop, k, down, event.repeat);
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor = (position.x, position.y);
            }
            WindowEvent::MouseInput {
                state: ElementState::Pressed,
                button: MouseButton::Left,
                ..
            } => self.click(self.cursor.0, self.cursor.1),
            _ => {}
        }
    }

    fn device_event(&mut self, _: &ActiveEventLoop, _: DeviceId, event: DeviceEvent) {
        if let DeviceEvent::MouseMotion { delta } = event
            && self.captured
            && !self.scripted()
        {
            self.autopilot = false;
            self.pose = look(self.pose, delta.0, delta.1);
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if !self.done
            && let Some(w) = &self.window
        {
            w.request_redraw();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_debugger_beside_takes_the_right_of_the_window() {
        let (v, p, size) = layout(1120, 480, DebuggerMode::Side, (1, 1));
        assert_eq!(v, Some(Rect::new(0, 0, 640, 480)));
        assert_eq!(p, Some(Rect::new(640, 0, 480, 480)));
        assert_eq!(size, (640, 480));
        // A narrow window splits in half.
        let (v, p, _) = layout(500, 480, DebuggerMode::Side, (1, 1));
        assert_eq!(v.unwrap().w + p.unwrap().w, 500);
        assert_eq!(v.unwrap().w, 250);
    }

    #[test]
    fn full_window_keeps_rendering_at_the_last_size() {
        let (v, p, size) = layout(800, 600, DebuggerMode::Full, (320, 200));
        assert_eq!(
            (v, p, size),
            (None, Some(Rect::new(0, 0, 800, 600)), (320, 200))
        );
        let (v, p, size) = layout(800, 600, DebuggerMode::Off, (320, 200));
        assert_eq!(
            (v, p, size),
            (Some(Rect::new(0, 0, 800, 600)), None, (800, 600))
        );
    }
}
