//! # surfcache-render — a software renderer on the KAGE surface cache
//!
//! What the cache exists for: every pixel textured from a lit surface that
//! was blended once and kept. One frame, one module a stage:
//!
//! ```text
//! camera ─► clip: PVS of the eye's cluster, back faces, frustum, projection
//!        ─► raster (id pass): piece ids + 1/z depth, in parallel bands
//!             = each row's runs of one piece, the exact visible set and
//!               each piece's nearest visible depth
//!        ─► surfaces: exact mip per visible piece ─► key (piece, mip, rect)
//!             ─► cache: hit │ miss: place all │ reject: coarser, or uncached
//!             ─► blend the misses, one parallel task per cache page
//!        ─► raster (texture pass): the id pass's runs textured from the
//!             slots (stride 264), perspective-correct, in parallel bands
//! ```
//!
//! - [`camera`]: the pose, field of view, resolution and projection.
//! - [`key`]: [`SurfaceKey`], which names everything that decides a
//!   surface's texels and packs into the trace's `u64`.
//! - [`change`]: surfaces that change (animated textures, scrolled stages,
//!   a [`DynamicLight`] the camera carries) as variants of their keys.
//! - `clip`: culling and the screen-space setup of a piece.
//! - [`raster`]: the id and depth pass, and the texturing pass
//!   ([`Texturing`]: per pixel, or Quake's affine runs of 16).
//! - [`pixel`]: what the texturing pass writes ([`FramePixel`]): RGB565
//!   ([`Renderer::render`]), or a window's `0x00RRGGBB`
//!   ([`Renderer::render_into`] with `u32`, no conversion pass).
//! - [`surfaces`]: mip selection (formula there), the rectangle at a level,
//!   the requests and the [`Fallback`], parallel blending.
//! - [`budget`]: the per-frame build budget ([`BuildBudget`],
//!   [`FrameBudget`], [`Deferrals`]): misses built by screen coverage while
//!   it lasts, the others drawn coarser and built in later frames.
//! - [`sizing`]: a cache that fits the frame, from its pixels and the
//!   scene's density ([`Renderer::working_set`]).
//! - [`Renderer`]: a frame, stage by stage, with its [`FrameStats`].
//! - [`summary`]: a flight's frames summed up ([`FlightSummary`], the
//!   numbers of `surfcache run`'s summary, with [`Percentiles`]).
//! - [`flight`]: a tour frame by frame ([`TourClock`], [`fly`], each
//!   frame a [`FrameRecord`]).
//! - [`record`]: a fly-through's requests as trace rows ([`Recorder`]),
//!   and what a flight writes as it goes ([`FlightLog`]: `frames.csv`, a
//!   trace).
//! - [`names`]: the options' words (`Display` and `FromStr`).
//!
//! ```no_run
//! use surfcache::CacheConfig;
//! use surfcache_render::{Cache, Camera, Frame, RenderOptions, Renderer};
//! use surfcache_world::{BuiltinOptions, builtin_scene};
//!
//! let (scene, path) = builtin_scene(&BuiltinOptions::default());
//! let mut cache = Cache::new(CacheConfig::with_budget(2 << 20))?;
//! let mut renderer = Renderer::new(&scene, RenderOptions::default())?;
//! let mut frame = Frame::new(640, 480);
//! for pose in path.frames(30.0, 100) {
//!     let stats = renderer.render(Some(&mut cache), &Camera::new(pose, 640, 480), &mut frame)?;
//!     println!("{} visible, {} hits, {} misses", stats.visible, stats.hits, stats.misses);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(unsafe_code)]

pub mod budget;
pub mod camera;
pub mod change;
mod clip;
pub mod flight;
mod gaps;
pub mod key;
pub mod names;
pub mod pixel;
pub mod raster;
pub mod record;
mod renderer;
pub mod sizing;
pub mod sky;
pub mod summary;
pub mod surfaces;
#[cfg(test)]
mod test_rng;

pub use budget::{BuildBudget, Deferrals, FrameBudget, Miss, plan_builds};
pub use camera::{Camera, CameraError, View};
pub use change::{DynamicLight, REFRESH_FRAMES, STALE_REACH};
pub use flight::{FramePixels, FrameRecord, TourClock, fly};
pub use key::{SurfaceKey, SurfaceRect};
pub use pixel::{FramePixel, xrgb8888};
pub use raster::Texturing;
pub use record::{FlightLog, LogError, Recorder, trace_rows};
pub use renderer::{Cache, Frame, FrameStats, RenderError, RenderOptions, Renderer, WorkingSet};
pub use summary::{FlightSummary, Percentiles, PercentilesMs, StageMs};
pub use surfaces::{Fallback, LevelRect, SurfaceRequest, UvBounds, rect_at_mip, visible_part};
