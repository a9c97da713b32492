//! One frame, stage by stage, and what it measured.

use std::fmt;
use std::ops::DerefMut;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use surfcache::{Stats, SurfaceCache};
use surfcache_texels::{IlluminationMap, LightSample, MipParams, Rgb565, select_mip};
use surfcache_world::glam::Vec3;
use surfcache_world::{Piece, Plane, Scene, TexelMap, TexelRect, TextureId};

use crate::budget::{BuildBudget, Deferrals};
use crate::camera::{Camera, CameraError};
use crate::change::{DynamicLight, LightTrail, Motion, PlacedLight, Variants, motion_of};
use crate::clip::{Culled, ScreenPolygon, setup};
use crate::gaps::fill_gaps;
use crate::key::{MAX_MIPS, MAX_PIECES, SurfaceKey};
use crate::pixel::FramePixel;
use crate::raster::{Coverage, Draw, Paint, Runs, Source, Texturing, id_pass, texture_pass};
use crate::sky::sky_pass;
use crate::surfaces::{
    Decision, Fallback, Keys, Requested, Requests, Sources, SurfaceRequest, Wanted, blend_direct,
    blend_misses, visible_part,
};

/// The surface cache a renderer textures from: RGB565 texels keyed by
/// [`SurfaceKey`].
pub type Cache = SurfaceCache<SurfaceKey, Rgb565>;

/// How a renderer draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Perspective correction along spans. Default value: [`Texturing::Affine16`].
    pub texturing: Texturing,
    /// Rows per band of the parallel passes. Default value: 16.
    pub band_rows: u32,
    /// Added to `log2` of texels per pixel before choosing the level:
    /// positive is blurrier and cheaper. Default value: 0.
    pub mip_bias: f32,
    /// Cache only the part of a piece inside the view frustum, widened to
    /// whole blocks of this many texels (at the piece's level) so that it
    /// changes only when the view crosses a block edge; 0 caches the whole
    /// piece. Default value: 0.
    pub visible_block: u16,
    /// What to do when the cache refuses a surface. Default value:
    /// [`Fallback::default`].
    pub fallback: Fallback,
    /// Texels a frame may blend into the cache ([`crate::budget`]); misses
    /// past it are drawn coarser and built in later frames, the surfaces
    /// covering most pixels first. Only [`BuildBudget::Unlimited`] makes
    /// the same requests as `surfcache replay` replays. Default value:
    /// [`BuildBudget::Unlimited`] (`surfcache run` uses
    /// [`BuildBudget::Auto`]).
    pub build_budget: BuildBudget,
    /// Colour of pixels no piece covers. Default value: a dark blue.
    pub background: Rgb565,
    /// Fill the map's own gaps (pixels no piece and no sky covers: where
    /// the map file has no face, a crack between faces or a face its
    /// compiler left out) from the nearest covered pixel of their row or
    /// column, counted in [`FrameStats::gap_pixels`]; `false` draws them
    /// in `background`, counted as [`FrameStats::holes`]. Default value:
    /// `true`.
    pub fill_gaps: bool,
    /// Animate what the scene's shaders animate ([`crate::change`]): the
    /// frames of `animMap` textures and the `tcMod scroll` of base stages,
    /// at the renderer's time ([`Renderer::set_time`]); `false` draws every
    /// surface still, as before they were animated (the same requests).
    /// Default value: `true`.
    pub animate: bool,
    /// A point light the camera carries ([`DynamicLight`]): the surfaces it
    /// reaches are lit by it and rebuilt as it moves. Default value: `None`.
    pub dlight: Option<DynamicLight>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            texturing: Texturing::default(),
            band_rows: 16,
            mip_bias: 0.0,
            visible_block: 0,
            fallback: Fallback::default(),
            build_budget: BuildBudget::default(),
            background: Rgb565::from_rgb8(20, 24, 40),
            fill_gaps: true,
            animate: true,
            dlight: None,
        }
    }
}

/// A frame: `width × height` RGB565 pixels, row major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub pixels: Vec<Rgb565>,
}

impl Frame {
    /// A black frame.
    pub fn new(width: u32, height: u32) -> Frame {
        Frame {
            width,
            height,
            pixels: vec![Rgb565::BLACK; width as usize * height as usize],
        }
    }

    /// The pixels as 8-bit RGB, row major (for PNG files).
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| p.to_rgb8()).collect()
    }
}

/// What one frame did and how long each stage took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Pieces in the potentially visible set of the camera's cluster.
    pub candidates: u64,
    /// Of those, dropped as back faces.
    pub back_faces: u64,
    /// Of those, dropped by the frustum (or covering no pixel row).
    pub outside: u64,
    /// Pieces rasterized in the id and depth pass.
    pub drawn: u64,
    /// Pieces owning at least one pixel: the exact visible set. Only these
    /// request a surface.
    pub visible: u64,
    /// Pixels covered by some piece.
    pub pixels_covered: u64,
    /// Pixels covered by the sky (drawn outside the cache).
    pub sky_pixels: u64,
    /// Pixels covered by no piece and no sky, where the map's file has no
    /// face (a gap between its faces), filled from the nearest covered
    /// pixel ([`RenderOptions::fill_gaps`]).
    pub gap_pixels: u64,
    /// Pixels covered by nothing and not filled: drawn in
    /// [`RenderOptions::background`]. 0 for a camera inside a closed map
    /// with the gaps filled.
    pub holes: u64,
    /// Requests made to the cache (a fallback to a coarser level is one more).
    pub requests: u64,
    /// Requests found in the cache.
    pub hits: u64,
    /// Requests placed and built.
    pub misses: u64,
    /// Requests refused (nothing could be evicted).
    pub rejects: u64,
    /// Pieces drawn at a level coarser than their exact one: after a reject,
    /// or deferred by the build budget.
    pub coarser: u64,
    /// Pixels of those pieces: the pixels drawn coarser than their exact level.
    pub pixels_coarser: u64,
    /// Pieces blended uncached (after rejects, or every piece without a cache).
    pub direct: u64,
    /// Surfaces evicted.
    pub evictions: u64,
    /// Surfaces the cache moved (in-page compaction, re-division), copying
    /// their texels.
    pub moves: u64,
    /// Pieces drawn from a slot stored rotated (`u` and `v` swapped,
    /// [`surfcache::CacheConfig::rotate`]).
    pub rotated: u64,
    /// Texels blended into the cache (the misses' areas).
    pub texels_built: u64,
    /// Of the misses, surfaces rebuilt because they changed: built before
    /// in another state (an animation's other frame, another scroll
    /// phase, with or without the dynamic light), not new surfaces.
    pub changed: u64,
    /// Visible pieces that changed this frame: drawn in a state other than
    /// still (animated, scrolled or lit).
    pub moving: u64,
    /// Of those, pieces the dynamic light reached.
    pub lit: u64,
    /// Texels blended outside the cache.
    pub texels_direct: u64,
    /// The build budget of the frame in texels (`None`: no limit); with
    /// [`BuildBudget::Auto`], as the deadline raised it.
    pub build_budget: Option<u64>,
    /// Misses left for a later frame by the build budget (drawn coarser,
    /// or lit from an earlier place of the light).
    pub deferred: u64,
    /// Of those, lit surfaces drawn at their exact level lit from an
    /// earlier place of the dynamic light, within
    /// [`crate::STALE_REACH`] tolerances from the camera.
    pub stale: u64,
    /// Texels of those misses at their exact levels.
    pub texels_deferred: u64,
    /// The most consecutive frames, counting this one, that a piece visible
    /// in this frame has been drawn coarser than its exact level (0: every
    /// piece drawn exact).
    pub deferral_age: u32,
    /// Blends refused by the texels crate (never for valid pieces; drawn grey).
    pub blend_errors: u64,
    /// Waste of the cache at the end of the frame, % of its texels.
    pub waste_pct: f64,
    /// Free texels of the cache at the end of the frame, %.
    pub free_pct: f64,
    /// Culling, the id and depth pass, gathering the visible set.
    pub visibility: Duration,
    /// Mip levels, requests, placement and blending.
    pub build: Duration,
    /// Texturing the frame.
    pub raster: Duration,
    /// The whole frame (for [`Renderer::render_into_with`], without the
    /// wait for its pixels).
    pub total: Duration,
    /// The process's CPU time over the same span, every thread's: the work
    /// the frame did, without the time the machine gave other processes
    /// (a frame whose `total` is far above its `cpu` / threads waited for
    /// a core). Zero where the system cannot tell.
    pub cpu: Duration,
}

/// The surfaces one frame asks for at their exact levels
/// ([`Renderer::working_set`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkingSet {
    /// Visible pieces (one surface each).
    pub surfaces: u64,
    /// Texels of their surfaces.
    pub texels: u64,
    /// Pixels of the frame.
    pub pixels: u64,
    /// Pixels some piece covers.
    pub pixels_covered: u64,
}

impl WorkingSet {
    /// Texels per pixel of the frame: the scene's density as the frame sees it.
    pub fn texels_per_pixel(&self) -> f64 {
        if self.pixels == 0 {
            0.0
        } else {
            self.texels as f64 / self.pixels as f64
        }
    }
}

/// Why a frame could not be rendered.
#[derive(Clone, Debug, PartialEq)]
pub enum RenderError {
    /// The camera is unusable.
    Camera(CameraError),
    /// The frame's size is not the camera's.
    FrameSize {
        /// The camera's size.
        camera: (u32, u32),
        /// The frame's size.
        frame: (u32, u32),
    },
    /// The scene has more pieces than a key can name.
    TooManyPieces(usize),
    /// The pixel buffer of [`Renderer::render_into`] is not the camera's
    /// size.
    PixelCount {
        /// The camera's size.
        camera: (u32, u32),
        /// The buffer's length.
        pixels: usize,
    },
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::Camera(e) => write!(f, "camera: {e}"),
            RenderError::FrameSize { camera, frame } => write!(
                f,
                "the frame is {}x{} but the camera renders {}x{}",
                frame.0, frame.1, camera.0, camera.1
            ),
            RenderError::TooManyPieces(n) => write!(
                f,
                "the scene has {n} pieces; a surface key names at most {MAX_PIECES}"
            ),
            RenderError::PixelCount { camera, pixels } => {
                write!(f, "{pixels} pixels for a {}x{} camera", camera.0, camera.1)
            }
        }
    }
}

impl std::error::Error for RenderError {}

/// The lists a frame fills after visibility, kept by the renderer from
/// frame to frame: cleared, not reallocated.
#[derive(Default)]
struct Scratch<'s> {
    /// The visible pieces' wishes, in polygon order.
    wanted: Vec<Wanted<'s>>,
    /// How each polygon of the frame is drawn (`None`: not visible, or sky).
    decisions: Vec<Option<Decision>>,
    /// What the requests left: the misses and the uncached surfaces to
    /// blend, the trace, the counts.
    requested: Requested,
    /// Each uncached surface's offset in `direct`.
    offsets: Vec<usize>,
    /// The uncached surfaces' texels.
    direct: Vec<Rgb565>,
    /// Each polygon's draw (`None`: not drawn from a surface).
    draws: Vec<Option<Draw>>,
}

/// A software renderer of one scene.
///
/// Holds the per-frame buffers (the id pass's runs, the lists of the
/// surfaces' requests and builds, the uncached surfaces' texels) and the
/// potentially visible set of the last cluster, so that frames after the
/// first allocate little.
pub struct Renderer<'s> {
    scene: &'s Scene,
    options: RenderOptions,
    /// Mip levels of each piece's texture; 0 for a piece that cannot be drawn
    /// (texture id out of range).
    levels: Vec<u32>,
    unlit: IlluminationMap,
    /// The cluster whose PVS `pvs_list` is (`None`: not computed yet).
    pvs_cluster: Option<i32>,
    pvs_list: Vec<u32>,
    runs: Runs,
    scratch: Scratch<'s>,
    /// The sky's polygons as pieces (for culling and the id pass).
    sky_pieces: Vec<Piece>,
    /// Seconds since the start, for the sky's scrolling clouds.
    time: f64,
    /// Pieces drawn coarser than their exact level, and for how long.
    deferrals: Deferrals<u32>,
    /// The variants of the pieces that change ([`crate::change`]).
    variants: Variants,
    /// Where the dynamic light stands ([`crate::change`]).
    light: LightTrail,
}

impl<'s> Renderer<'s> {
    /// A renderer of `scene`.
    pub fn new(scene: &'s Scene, options: RenderOptions) -> Result<Renderer<'s>, RenderError> {
        if scene.pieces.len() > MAX_PIECES as usize {
            return Err(RenderError::TooManyPieces(scene.pieces.len()));
        }
        let levels = scene
            .pieces
            .iter()
            .map(|p| {
                scene
                    .textures
                    .get(p.texture.0 as usize)
                    .map_or(0, |t| (t.texture.level_count() as u32).min(MAX_MIPS))
            })
            .collect();
        let unlit = IlluminationMap::uniform(4, 1, 1, LightSample::ONE)
            .expect("a 1x1 uniform map is valid");
        let sky_pieces = scene.sky.as_ref().map_or_else(Vec::new, |sky| {
            sky.polygons
                .iter()
                .filter_map(|poly| sky_piece(poly))
                .collect()
        });
        Ok(Renderer {
            scene,
            options,
            levels,
            unlit,
            pvs_cluster: None,
            pvs_list: Vec::new(),
            runs: Runs::default(),
            scratch: Scratch::default(),
            sky_pieces,
            time: 0.0,
            deferrals: Deferrals::new(),
            variants: Variants::default(),
            light: LightTrail::default(),
        })
    }

    /// Sets the time of the next frames, in seconds (the sky's clouds
    /// scroll with it, animated textures and scrolled stages change with
    /// it, [`RenderOptions::animate`]). Default value: 0.
    pub fn set_time(&mut self, seconds: f64) {
        self.time = seconds;
    }

    /// The options.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// Changes the options (takes effect from the next frame).
    pub fn set_options(&mut self, options: RenderOptions) {
        self.options = options;
    }

    /// Where the carried light ([`RenderOptions::dlight`]) stood in the last
    /// frame: near the camera, within the light's
    /// [tolerance](DynamicLight::tolerance) of it ([`crate::change`]).
    /// `None` while the options have no light or before its first frame.
    pub fn light_position(&self) -> Option<Vec3> {
        self.options.dlight.and(self.light.position())
    }

    /// The requests of the last frame, in order: what `surfcache trace`
    /// writes.
    pub fn requests(&self) -> &[SurfaceRequest] {
        &self.scratch.requested.trace
    }

    /// Renders one frame into `frame` (sized as the camera). With a cache,
    /// surfaces come from it (a new cache frame is begun); without one, every
    /// visible surface is blended for this frame alone (the renderer the
    /// cache exists to beat).
    pub fn render(
        &mut self,
        cache: Option<&mut Cache>,
        camera: &Camera,
        frame: &mut Frame,
    ) -> Result<FrameStats, RenderError> {
        if (frame.width, frame.height) != (camera.width, camera.height) {
            camera.validate().map_err(RenderError::Camera)?;
            return Err(RenderError::FrameSize {
                camera: (camera.width, camera.height),
                frame: (frame.width, frame.height),
            });
        }
        self.render_into(cache, camera, &mut frame.pixels)
    }

    /// [`Renderer::render`] into `pixels` (`camera.width × camera.height`,
    /// row major) of any [`FramePixel`]: the same frame, each pixel written
    /// by the texturing pass as it samples the texel. With `u32` the
    /// pixels are `0x00RRGGBB`, exactly [`Rgb565::to_rgb8`] of what
    /// `render` writes ([`crate::pixel`]): a window's pixels (softbuffer's
    /// buffer, say) with no conversion pass after the frame.
    pub fn render_into<P: FramePixel>(
        &mut self,
        cache: Option<&mut Cache>,
        camera: &Camera,
        pixels: &mut [P],
    ) -> Result<FrameStats, RenderError> {
        if pixels.len() != camera.width as usize * camera.height as usize {
            camera.validate().map_err(RenderError::Camera)?;
            return Err(RenderError::PixelCount {
                camera: (camera.width, camera.height),
                pixels: pixels.len(),
            });
        }
        self.render_into_with(cache, camera, || Ok::<_, RenderError>(pixels))
            .map(|(stats, _)| stats)
    }

    /// [`Renderer::render_into`], asking `pixels` for the buffer only when
    /// the texturing pass needs it, after visibility and the surfaces'
    /// builds; returns the buffer with the frame's statistics. A window
    /// whose buffer is busy until the display server has copied the last
    /// frame out of it (softbuffer's shared memory on X11) is then waited
    /// for while the frame's first stages run. The wait is left out of
    /// [`FrameStats::raster`] and [`FrameStats::total`]. A buffer of the
    /// wrong size is [`RenderError::PixelCount`], after the cache has had
    /// its frame.
    pub fn render_into_with<P, T, E>(
        &mut self,
        mut cache: Option<&mut Cache>,
        camera: &Camera,
        pixels: impl FnOnce() -> Result<T, E>,
    ) -> Result<(FrameStats, T), E>
    where
        P: FramePixel,
        T: DerefMut<Target = [P]>,
        E: From<RenderError>,
    {
        let started = Instant::now();
        let cpu_started = cpu_time::ProcessTime::try_now().ok();
        camera.validate().map_err(RenderError::Camera)?;
        let mut st = FrameStats::default();
        let (polys, coverage, first_sky) = self.visibility(camera, &mut st);
        let t_vis = Instant::now();
        st.visibility = t_vis - started;

        let before = cache.as_ref().map(|c| c.stats());
        self.build(
            cache.as_deref_mut(),
            camera,
            &polys,
            &coverage,
            first_sky,
            &mut st,
        );
        let t_build = Instant::now();
        st.build = t_build - t_vis;

        let mut target = pixels()?;
        let t_pixels = Instant::now();
        let pixels: &mut [P] = &mut target;
        if pixels.len() != camera.width as usize * camera.height as usize {
            return Err(RenderError::PixelCount {
                camera: (camera.width, camera.height),
                pixels: pixels.len(),
            }
            .into());
        }
        self.texture(cache.as_deref(), camera, pixels);
        if st.sky_pixels > 0 {
            self.sky(camera, first_sky, pixels);
        }
        if self.options.fill_gaps && st.holes > 0 {
            self.gaps(camera, &mut st, pixels);
        }
        st.raster = Instant::now() - t_pixels;
        st.total = st.visibility + st.build + st.raster;
        st.cpu = cpu_started
            .and_then(|t| t.try_elapsed().ok())
            .unwrap_or_default();

        self.statistics(cache.as_deref(), before, &mut st);
        Ok((st, target))
    }

    /// Requests and building: a new frame of `cache`, a level and a
    /// request per visible piece of `polys` (those before `first_sky`),
    /// the pieces drawn coarser than their exact level, the misses blended
    /// into the cache and the uncached surfaces into the frame's buffer,
    /// then each polygon's [`Draw`] (counts into `st`).
    fn build(
        &mut self,
        mut cache: Option<&mut Cache>,
        camera: &Camera,
        polys: &[ScreenPolygon],
        coverage: &[Coverage],
        first_sky: usize,
        st: &mut FrameStats,
    ) {
        if let Some(c) = cache.as_deref_mut() {
            c.begin_frame();
        }
        let budget = self
            .options
            .build_budget
            .texels(camera.width, camera.height);
        // The dynamic light of this frame, placed near the camera.
        let dlight = self.light.place(self.options.dlight, camera.position);
        self.want(camera, &polys[..first_sky], coverage, dlight.as_ref(), st);
        self.scratch.decisions.clear();
        self.scratch.decisions.resize(polys.len(), None);
        st.build_budget = self.decide(cache.as_deref_mut(), budget, dlight);
        self.mark_coarser(st);
        st.blend_errors = self.blend(cache.as_deref_mut(), dlight);
        // Only a cached decision reads the arena, and there is one only
        // with a cache.
        let arena_stride = cache.as_ref().map(|c| c.stride());
        st.rotated = self.draw(polys, arena_stride);
    }

    /// Blends the frame's misses into their slots in `cache` and its
    /// uncached surfaces into the direct buffer, lit by `dlight`. Returns
    /// the number of refused blends.
    fn blend(&mut self, cache: Option<&mut Cache>, dlight: Option<PlacedLight>) -> u64 {
        let sources = Sources {
            scene: self.scene,
            unlit: &self.unlit,
            dlight,
        };
        let s = &mut self.scratch;
        let cached = cache.map_or(0, |c| blend_misses(c, &mut s.requested.jobs, &sources));
        cached + blend_direct(&s.requested.direct, &mut s.offsets, &mut s.direct, &sources)
    }

    /// Each polygon's [`Draw`] from its decision, cache slots read
    /// `arena_stride` texels a row. Returns the number drawn from rotated
    /// slots.
    fn draw(&mut self, polys: &[ScreenPolygon], arena_stride: Option<usize>) -> u64 {
        let s = &mut self.scratch;
        s.draws.clear();
        s.draws.extend(
            polys
                .iter()
                .zip(&s.decisions)
                .map(|(p, d)| draw_of(p, (*d)?, arena_stride, &s.offsets)),
        );
        s.decisions
            .iter()
            .filter(|d| matches!(d, Some(Decision::Cached { placement, .. }) if placement.rotated))
            .count() as u64
    }

    /// What each visible piece of `pieces` wants this frame: its level, its
    /// motion (at `dlight`), into the scratch's wanted list in polygon
    /// order (counts the moving and lit pieces into `st`).
    fn want(
        &mut self,
        camera: &Camera,
        pieces: &[ScreenPolygon],
        coverage: &[Coverage],
        dlight: Option<&PlacedLight>,
        st: &mut FrameStats,
    ) {
        let scene = self.scene;
        let animate = self.options.animate;
        self.scratch.wanted.clear();
        for (i, (p, c)) in pieces.iter().zip(coverage).enumerate() {
            if c.pixels == 0 {
                continue;
            }
            let piece = &scene.pieces[p.piece as usize];
            let levels = self.levels[p.piece as usize];
            let mip = self.mip_of(piece.density, c, camera, levels);
            let motion = if animate || dlight.is_some() {
                motion_of(scene, p.piece, self.time, animate, dlight)
            } else {
                Motion::still(piece)
            };
            st.moving += u64::from(!motion.is_still());
            st.lit += u64::from(motion.light.is_some());
            self.scratch.wanted.push(Wanted {
                at: i,
                piece: p.piece,
                motion,
                rect: &piece.rect,
                seen: p.seen,
                mip,
                levels,
                coverage: u64::from(c.pixels),
            });
        }
    }

    /// Decides how each wanted surface is drawn: requested from `cache`
    /// (within `budget` texels of builds, if any), or without a cache
    /// blended outside one; a lit surface waiting for its build may be
    /// drawn lit from an earlier place of `dlight`. Returns the frame's
    /// build budget.
    fn decide(
        &mut self,
        cache: Option<&mut Cache>,
        budget: Option<u64>,
        dlight: Option<PlacedLight>,
    ) -> Option<u64> {
        let s = &mut self.scratch;
        s.requested.clear();
        let block = self.options.visible_block;
        let Some(cache) = cache else {
            for w in &s.wanted {
                s.decisions[w.at] = Some(s.requested.direct(self.scene, w, w.exact(), block));
            }
            return budget;
        };
        let mut requests = Requests {
            cache,
            keys: Keys {
                scene: self.scene,
                variants: &mut self.variants,
                light: dlight,
            },
            block,
            fallback: self.options.fallback,
            out: &mut s.requested,
        };
        let Some(budget) = budget else {
            for w in &s.wanted {
                s.decisions[w.at] = Some(requests.request(w));
            }
            return None;
        };
        let deadline =
            (self.options.build_budget == BuildBudget::Auto).then_some(BuildBudget::AUTO_DEADLINE);
        Some(requests.within_budget(
            &s.wanted,
            budget,
            deadline,
            &self.deferrals,
            &mut s.decisions,
        ))
    }

    /// Pieces drawn coarser than their exact level, for whatever reason (a
    /// reject, or the budget), and for how many frames in a row (counts
    /// into `st`).
    fn mark_coarser(&mut self, st: &mut FrameStats) {
        for w in &self.scratch.wanted {
            if let Some(d) = self.scratch.decisions[w.at]
                && d.mip() > w.exact()
            {
                st.coarser += 1;
                st.pixels_coarser += w.coverage;
                self.deferrals.mark(w.piece);
            }
        }
        st.deferral_age = self.deferrals.end_frame();
    }

    /// Textures the frame from the id pass's runs and the frame's draws.
    fn texture<P: FramePixel>(&self, cache: Option<&Cache>, camera: &Camera, pixels: &mut [P]) {
        let paint = Paint {
            draws: &self.scratch.draws,
            arena: cache.map_or(&[], |c| c.arena()),
            direct: &self.scratch.direct,
            texturing: self.options.texturing,
            background: self.options.background,
        };
        texture_pass(&self.runs, &paint, camera.width, self.band(camera), pixels);
    }

    /// Draws the sky over the pixels of the polygons from `first_sky` on.
    fn sky<P: FramePixel>(&self, camera: &Camera, first_sky: usize, pixels: &mut [P]) {
        if let Some(sky) = &self.scene.sky {
            sky_pass(
                sky,
                &camera.view(),
                self.time,
                &self.runs,
                first_sky as u32,
                self.band(camera),
                pixels,
            );
        }
    }

    /// Fills the map's gaps from the nearest covered pixels (counts the
    /// gaps, and the holes left, into `st`).
    fn gaps<P: FramePixel>(&self, camera: &Camera, st: &mut FrameStats, pixels: &mut [P]) {
        let f = fill_gaps(&self.runs, camera.width as usize, pixels);
        st.gap_pixels = f.gaps;
        st.holes = f.holes;
    }

    /// The frame's statistics from its requests and from the cache's
    /// counters `before` it; ends the frame of the surfaces' variants.
    fn statistics(&mut self, cache: Option<&Cache>, before: Option<Stats>, st: &mut FrameStats) {
        let n = &self.scratch.requested.counts;
        st.requests = n.requests;
        st.hits = n.hits;
        st.misses = n.misses;
        st.rejects = n.rejects;
        st.deferred = n.deferred;
        st.stale = n.stale;
        st.texels_deferred = n.texels_deferred;
        st.direct = n.direct;
        st.texels_built = n.texels_built;
        st.changed = n.changed;
        st.texels_direct = n.texels_direct;
        if let (Some(c), Some(before)) = (cache, before) {
            let after = c.stats();
            st.evictions = after.evictions - before.evictions;
            st.moves = after.moves - before.moves;
            st.waste_pct = after.waste_pct();
            st.free_pct = after.free_pct();
            self.variants.end_frame(c);
        }
    }

    /// Rows per band of the parallel passes, for `camera`'s frame.
    fn band(&self, camera: &Camera) -> u32 {
        self.options.band_rows.clamp(1, camera.height)
    }

    /// Visibility: PVS, back faces, frustum, then the id and depth pass.
    /// Returns the drawn polygons and their coverage (counts into `st`).
    fn visibility(
        &mut self,
        camera: &Camera,
        st: &mut FrameStats,
    ) -> (Vec<ScreenPolygon>, Vec<Coverage>, usize) {
        let scene = self.scene;
        let view = camera.view();
        self.update_pvs(camera.position);
        let levels = &self.levels;
        st.candidates = self.pvs_list.len() as u64;
        let setups: Vec<Result<ScreenPolygon, Culled>> = self
            .pvs_list
            .par_iter()
            .with_min_len(64)
            .map(|&id| match scene.pieces.get(id as usize) {
                Some(p) if levels[id as usize] > 0 => setup(id, p, &view),
                _ => Err(Culled::Outside),
            })
            .collect();
        let mut polys = Vec::with_capacity(setups.len());
        for s in setups {
            match s {
                Ok(p) => polys.push(p),
                Err(Culled::BackFace) => st.back_faces += 1,
                Err(Culled::Outside) => st.outside += 1,
            }
        }
        st.drawn = polys.len() as u64;
        // The sky's polygons go through the same pass, after the pieces:
        // ids from `first_sky` on are sky.
        let first_sky = polys.len();
        polys.extend(
            self.sky_pieces
                .par_iter()
                .filter_map(|p| setup(u32::MAX, p, &view).ok())
                .collect::<Vec<_>>(),
        );
        let band = self.band(camera);
        let coverage = id_pass(&polys, camera.width, camera.height, band, &mut self.runs);
        let (pieces, sky) = coverage.split_at(first_sky);
        st.visible = pieces.iter().filter(|c| c.pixels > 0).count() as u64;
        st.pixels_covered = pieces.iter().map(|c| u64::from(c.pixels)).sum();
        st.sky_pixels = sky.iter().map(|c| u64::from(c.pixels)).sum();
        st.holes =
            u64::from(camera.width) * u64::from(camera.height) - st.pixels_covered - st.sky_pixels;
        (polys, coverage, first_sky)
    }

    /// What a frame from `camera` asks the cache for, without a cache and
    /// without drawing: the visible pieces' surfaces at their exact levels
    /// (the frame's *working set*). [`crate::sizing`] sizes a cache from it.
    pub fn working_set(&mut self, camera: &Camera) -> Result<WorkingSet, RenderError> {
        camera.validate().map_err(RenderError::Camera)?;
        let mut st = FrameStats::default();
        let (polys, coverage, first_sky) = self.visibility(camera, &mut st);
        let mut ws = WorkingSet {
            pixels: u64::from(camera.width) * u64::from(camera.height),
            pixels_covered: st.pixels_covered,
            ..WorkingSet::default()
        };
        for (p, c) in polys[..first_sky].iter().zip(&coverage) {
            if c.pixels == 0 {
                continue;
            }
            let piece = &self.scene.pieces[p.piece as usize];
            let levels = self.levels[p.piece as usize];
            let mip = self.mip_of(piece.density, c, camera, levels);
            let r = visible_part(&piece.rect, mip, &p.seen, self.options.visible_block);
            ws.surfaces += 1;
            ws.texels += u64::from(r.width) * u64::from(r.height);
        }
        Ok(ws)
    }

    fn mip_of(&self, density: f32, c: &Coverage, camera: &Camera, levels: u32) -> u32 {
        let distance = if c.max_inv_z > 0.0 {
            1.0 / c.max_inv_z
        } else {
            f32::INFINITY
        };
        select_mip(&MipParams {
            distance,
            texel_density: density,
            screen_width: camera.width,
            fov_x: camera.fov_x,
            pixel_aspect: camera.pixel_aspect,
            levels,
            bias: self.options.mip_bias,
        })
        .level
    }

    /// The PVS of the camera's cluster, kept while the camera stays in it
    /// (outside every cluster, every piece, recomputed each frame).
    fn update_pvs(&mut self, eye: Vec3) {
        let vis = &self.scene.visibility;
        let cluster = vis.leaf_at(eye).map_or(-1, |l| vis.leafs[l].cluster);
        if self.pvs_cluster != Some(cluster) || cluster < 0 {
            self.pvs_list = vis.visible_pieces(eye);
            self.pvs_cluster = Some(cluster);
        }
    }
}

/// How polygon `p` is drawn from its surface, decided as `d`: the texel
/// buffer, offset and stride of the surface (a cache slot `arena_stride`
/// texels a row, or job `index` of the direct surfaces at its `offsets`),
/// and the texture-coordinate forms at its level.
fn draw_of(
    p: &ScreenPolygon,
    d: Decision,
    arena_stride: Option<usize>,
    offsets: &[usize],
) -> Option<Draw> {
    let (mip, rect, source, offset, stride, rotated) = match d {
        Decision::Cached {
            mip,
            rect,
            placement,
        } => (
            mip,
            rect,
            Source::Arena,
            placement.y as usize * arena_stride? + usize::from(placement.x),
            arena_stride?,
            placement.rotated,
        ),
        Decision::Direct { mip, rect, index } => (
            mip,
            rect,
            Source::Direct,
            offsets[index],
            usize::from(rect.width),
            false,
        ),
    };
    let (s_z, t_z) = p.setup.surface_forms(
        mip,
        rect.su + i32::from(rect.x),
        rect.sv + i32::from(rect.y),
    );
    let (width, height) = (u32::from(rect.width), u32::from(rect.height));
    // A rotated slot stores texel (s, t) at column t, row s: the rasterizer
    // samples it with the two forms and the two sizes swapped, so its loops
    // never ask which kind of slot it reads.
    let (s_z, t_z, width, height) = if rotated {
        (t_z, s_z, height, width)
    } else {
        (s_z, t_z, width, height)
    };
    Some(Draw {
        inv_z: p.inv_z,
        s_z,
        t_z,
        source,
        offset,
        stride,
        width,
        height,
    })
}

/// A sky polygon as a piece for culling and the id pass: seen from both
/// sides (a sky brush's faces point into the map, and a camera that strays
/// outside should still see sky, not holes), with no texture mapping.
fn sky_piece(polygon: &[Vec3]) -> Option<Piece> {
    if polygon.len() < 3 {
        return None;
    }
    let mut n = Vec3::ZERO;
    for k in 1..polygon.len() - 1 {
        n += (polygon[k] - polygon[0]).cross(polygon[k + 1] - polygon[0]);
    }
    let normal = n.try_normalize()?;
    Some(Piece {
        texture: TextureId(u32::MAX),
        polygon: polygon.to_vec(),
        texel_map: TexelMap {
            u_axis: Vec3::ZERO,
            u_offset: 0.0,
            v_axis: Vec3::ZERO,
            v_offset: 0.0,
        },
        rect: TexelRect {
            u0: 0,
            v0: 0,
            width: 1,
            height: 1,
        },
        density: 0.0,
        plane: Plane {
            normal,
            dist: normal.dot(polygon[0]),
        },
        two_sided: true,
        surface: u32::MAX,
    })
}
