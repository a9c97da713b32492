//! A fly-through frame by frame: the tour's clock, the loop that renders
//! a tour's frames, and what each frame hands to whoever records it.
//!
//! `surfcache run` and `surfcache trace` fly a tour with [`fly`];
//! `surfcache view` renders its frames in a window's event loop instead,
//! but reads the tour with the same [`TourClock`] and hands each frame to
//! its recorder as the same [`FrameRecord`], so that the viewer's frame `i`
//! is `run`'s frame `i` and one [`FlightLog`](crate::record::FlightLog)
//! writes what either records.
//!
//! ```text
//! frame i ─► TourClock: the path at i / fps s, the scene's clock at i / fps
//!         ─► Renderer::render on the pool ─► FrameRecord ─► the recorder
//! ```

use surfcache_world::{CameraPath, CameraPose};

use crate::{Cache, Camera, Frame, FrameStats, RenderError, Renderer, SurfaceRequest};

/// A tour's clock: frame `i` shows the path at `i / fps` seconds, and the
/// scene (the sky's clouds) at the same time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TourClock {
    /// Frames per second of the clock: the time step between frames, not a
    /// speed limit.
    pub fps: f32,
}

impl TourClock {
    /// The scene's time of frame `i`, seconds.
    pub fn time(&self, i: u64) -> f64 {
        i as f64 / f64::from(self.fps)
    }

    /// The tour's time of frame `i`, seconds (what the path is sampled at).
    pub fn tour_time(&self, i: u64) -> f32 {
        i as f32 / self.fps
    }

    /// Where `path` is at frame `i`.
    pub fn pose(&self, path: &CameraPath, i: u64) -> CameraPose {
        path.sample(self.tour_time(i))
    }

    /// The camera of frame `i`, `width × height` pixels.
    pub fn camera(&self, path: &CameraPath, i: u64, width: u32, height: u32) -> Camera {
        Camera::new(self.pose(path, i), width, height)
    }
}

/// One frame, as a recorder sees it.
#[derive(Clone, Copy, Debug)]
pub struct FrameRecord<'a> {
    /// Frames before it.
    pub index: u64,
    /// Its camera.
    pub camera: &'a Camera,
    /// What it did.
    pub stats: &'a FrameStats,
    /// Its requests to the cache, in order (what a trace records).
    pub requests: &'a [SurfaceRequest],
    /// Its pixels.
    pub pixels: FramePixels<'a>,
    /// Whether the tour flew it (false: flown by hand).
    pub autopilot: bool,
}

/// A frame's pixels, as the renderer wrote them.
#[derive(Clone, Copy, Debug)]
pub enum FramePixels<'a> {
    /// RGB565 ([`Renderer::render`]): [`fly`]'s, `surfcache run`'s.
    Rgb565(&'a Frame),
    /// `0x00RRGGBB`, row major, the camera's size
    /// ([`Renderer::render_into`] with `u32`): `surfcache view` draws
    /// straight into its window's pixels.
    Xrgb8888(&'a [u32]),
}

/// Renders frames `0..frames` of the tour on `path` at `clock`, each into
/// `frame` (whose size is the cameras'), on `cache` (`None`: uncached), in
/// `pool`, and hands each to `record`; the first `Err`, of the renderer or
/// of `record`, stops the flight.
pub fn fly<E: From<RenderError>>(
    renderer: &mut Renderer<'_>,
    mut cache: Option<&mut Cache>,
    (path, clock): (&CameraPath, TourClock),
    frames: u64,
    frame: &mut Frame,
    pool: &rayon::ThreadPool,
    mut record: impl FnMut(&FrameRecord<'_>) -> Result<(), E>,
) -> Result<(), E> {
    let (width, height) = (frame.width, frame.height);
    for i in 0..frames {
        let camera = clock.camera(path, i, width, height);
        renderer.set_time(clock.time(i));
        let stats = pool.install(|| renderer.render(cache.as_deref_mut(), &camera, frame))?;
        record(&FrameRecord {
            index: i,
            camera: &camera,
            stats: &stats,
            requests: renderer.requests(),
            pixels: FramePixels::Rgb565(frame),
            autopilot: true,
        })?;
    }
    Ok(())
}
