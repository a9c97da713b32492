//! Building a frame's surfaces: the mip level of each visible piece, its
//! request to the cache, the fallback when the cache says no, and blending
//! the misses in parallel.
//!
//! # Mip level
//!
//! From the depth `z` of the piece's nearest *visible* point (the largest
//! `1/z` among its pixels in the id pass), its texel density `ρ` (texels per
//! world unit at mip 0), the frame width `W`, the horizontal field of view
//! `fov` and the pixel aspect `a`, a pixel covers
//!
//! ```text
//! ratio = ρ · 2 · z · tan(fov / 2) / W · max(1, 1/a)
//! ```
//!
//! texels of mip 0 along its longer side, and the level is
//! `floor(log2(ratio) + bias)`, clamped to the texture's levels
//! ([`surfcache_texels::select_mip`]). Every visible pixel of the piece then
//! gets at least one texel.
//!
//! # The surface at a level
//!
//! A piece covers the rectangle `[u0, u0 + w) × [v0, v0 + h)` of texel space
//! at mip 0. At level `m` its surface is the smallest whole-texel rectangle
//! holding it, `[⌊u0 / 2^m⌋, ⌈(u0 + w) / 2^m⌉)` (likewise in `v`): at most
//! 256 × 256, and only what the piece covers. The illumination map starts
//! at `u0 / 2^m`, which may be a fraction of a texel right of the surface's
//! first column; the light is registered to that column (an offset of less
//! than one texel at level `m`, where a light sample spans `4 / 2^m` texels).
//!
//! # Requests and fallback
//!
//! Requests go in piece order, one lookup each, and a placement on a miss,
//! exactly the replay loop of `surfcache replay`, so a trace of them
//! replays to the same hits, misses and rejects. All misses are placed
//! before any is blended; then the pages that received surfaces are filled
//! in parallel through [`surfcache::SurfaceCache::pages_mut`], one task per
//! page, with no `unsafe`.
//!
//! When placement fails ([`surfcache::InsertError::NoRoom`]: everything that
//! could make room is in use this frame), the piece asks for the next
//! coarser level (each attempt is a request and, if refused, a reject),
//! while [`Fallback::Coarser`] allows. A piece refused at every level it may
//! try is blended *directly*: into a buffer of the frame, outside the cache,
//! and drawn from there. Either way it is drawn, never a hole; the counts are
//! in [`crate::FrameStats`] (`coarser`, `direct`).

use rayon::prelude::*;
use surfcache::{Placement, SurfaceCache};
use surfcache_texels::{BlendRequest, IlluminationMap, Rgb565, blend};
use surfcache_world::{Scene, TexelRect};

use crate::key::{MAX_MIPS, SurfaceKey};

/// What a renderer does when the cache refuses a surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fallback {
    /// Ask again up to this many levels coarser (each a request), then
    /// blend the piece uncached. Default value: `Coarser(2)`.
    Coarser(u32),
    /// Blend the piece uncached at once.
    Direct,
}

impl Default for Fallback {
    fn default() -> Self {
        Fallback::Coarser(2)
    }
}

/// A piece's surface at one level: origin in texels of that level and size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LevelRect {
    /// Texture column of the surface's first texel at this level.
    pub su: i32,
    /// Texture row of the surface's first texel at this level.
    pub sv: i32,
    /// Width, `1..=256`.
    pub width: u16,
    /// Height, `1..=256`.
    pub height: u16,
}

/// The surface of a piece covering `rect` at mip 0, at level `mip`
/// (formula in the [module doc](self)).
pub fn rect_at_mip(rect: &TexelRect, mip: u32) -> LevelRect {
    let m = mip.min(30);
    let lo = |a: i32| i64::from(a) >> m;
    let hi = |a: i32, n: u32| -((-(i64::from(a) + i64::from(n))) >> m);
    let su = lo(rect.u0);
    let sv = lo(rect.v0);
    let w = (hi(rect.u0, rect.width) - su).clamp(1, 256) as u16;
    let h = (hi(rect.v0, rect.height) - sv).clamp(1, 256) as u16;
    LevelRect {
        su: su as i32,
        sv: sv as i32,
        width: w,
        height: h,
    }
}

/// One request of a frame, as the trace records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SurfaceRequest {
    /// The surface.
    pub key: SurfaceKey,
    /// Width in texels.
    pub width: u16,
    /// Height in texels.
    pub height: u16,
}

/// A surface to blend: where from, where to.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Job {
    pub piece: u32,
    pub mip: u32,
    pub rect: LevelRect,
    /// Cache placement (for a miss), unused for a direct surface.
    pub placement: Placement,
}

/// How one visible piece will be drawn.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Decision {
    /// From this cache placement (a hit or a miss being built).
    Cached {
        mip: u32,
        rect: LevelRect,
        placement: Placement,
    },
    /// From the frame's direct buffer: job `index` of the direct list.
    Direct {
        mip: u32,
        rect: LevelRect,
        index: usize,
    },
}

/// Counters of the request loop.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct RequestCounts {
    pub requests: u64,
    pub hits: u64,
    pub misses: u64,
    pub rejects: u64,
    pub coarser: u64,
    pub direct: u64,
    pub texels_built: u64,
    pub texels_direct: u64,
}

/// Asks the cache for piece `piece`'s surface at `mip`, falling back as
/// `fallback` says; misses go to `jobs`, uncached surfaces to `direct`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn request(
    cache: &mut SurfaceCache<SurfaceKey, Rgb565>,
    piece: u32,
    rect: &TexelRect,
    mip: u32,
    levels: u32,
    fallback: Fallback,
    jobs: &mut Vec<Job>,
    direct: &mut Vec<Job>,
    trace: &mut Vec<SurfaceRequest>,
    n: &mut RequestCounts,
) -> Decision {
    let levels = levels.clamp(1, MAX_MIPS);
    let extra = match fallback {
        Fallback::Coarser(k) => k,
        Fallback::Direct => 0,
    };
    let first = mip.min(levels - 1);
    let last = first.saturating_add(extra).min(levels - 1);
    for m in first..=last {
        let r = rect_at_mip(rect, m);
        let Some(key) = SurfaceKey::new(
            piece,
            m,
            crate::key::SurfaceRect {
                x: 0,
                y: 0,
                width: r.width,
                height: r.height,
            },
        ) else {
            break;
        };
        n.requests += 1;
        trace.push(SurfaceRequest {
            key,
            width: r.width,
            height: r.height,
        });
        if let Some(s) = cache.get(&key) {
            n.hits += 1;
            n.coarser += u64::from(m > first);
            return Decision::Cached {
                mip: m,
                rect: r,
                placement: s.placement,
            };
        }
        match cache.place(key, r.width, r.height) {
            Ok(placement) => {
                n.misses += 1;
                n.texels_built += u64::from(r.width) * u64::from(r.height);
                n.coarser += u64::from(m > first);
                jobs.push(Job {
                    piece,
                    mip: m,
                    rect: r,
                    placement,
                });
                return Decision::Cached {
                    mip: m,
                    rect: r,
                    placement,
                };
            }
            Err(_) => n.rejects += 1,
        }
    }
    direct_job(piece, rect, first, direct, n)
}

/// Schedules piece `piece` for blending outside the cache at `mip`.
pub(crate) fn direct_job(
    piece: u32,
    rect: &TexelRect,
    mip: u32,
    direct: &mut Vec<Job>,
    n: &mut RequestCounts,
) -> Decision {
    let r = rect_at_mip(rect, mip);
    n.direct += 1;
    n.texels_direct += u64::from(r.width) * u64::from(r.height);
    direct.push(Job {
        piece,
        mip,
        rect: r,
        placement: Placement {
            page: 0,
            x: 0,
            y: 0,
            width: r.width,
            height: r.height,
        },
    });
    Decision::Direct {
        mip,
        rect: r,
        index: direct.len() - 1,
    }
}

/// What blending needs of the scene.
pub(crate) struct Sources<'a> {
    /// The scene (every piece's texture id checked against its textures).
    pub scene: &'a Scene,
    /// The light of pieces without an illumination map.
    pub unlit: &'a IlluminationMap,
}

impl Sources<'_> {
    fn request(&self, job: &Job) -> BlendRequest<'_> {
        let p = job.piece as usize;
        let texture = self.scene.texture_of(&self.scene.pieces[p]);
        let light = self.scene.illumination.get(p).unwrap_or(self.unlit);
        BlendRequest::sub_rect(
            texture,
            light,
            job.mip,
            (job.rect.su, job.rect.sv),
            (0, 0),
            u32::from(job.rect.width),
            u32::from(job.rect.height),
        )
    }

    /// Blends into `dst`; a refused blend (which valid pieces never cause)
    /// leaves a flat grey surface and counts one error.
    fn blend_into(&self, job: &Job, dst: &mut [Rgb565], stride: usize) -> u64 {
        match blend(&self.request(job), dst, stride) {
            Ok(()) => 0,
            Err(_) => {
                for v in 0..usize::from(job.rect.height) {
                    let row = v * stride;
                    if let Some(r) = dst.get_mut(row..row + usize::from(job.rect.width)) {
                        r.fill(Rgb565::from_rgb8(128, 128, 128));
                    }
                }
                1
            }
        }
    }
}

/// Blends the frame's misses into their slots, one parallel task per page.
/// Returns the number of refused blends.
pub(crate) fn blend_misses(
    cache: &mut SurfaceCache<SurfaceKey, Rgb565>,
    jobs: &mut [Job],
    src: &Sources<'_>,
) -> u64 {
    if jobs.is_empty() {
        return 0;
    }
    jobs.sort_unstable_by_key(|j| (j.placement.page, j.placement.x));
    let mut pages = cache.pages_mut();
    pages.sort_unstable_by_key(|p| p.index);
    let mut work = Vec::new();
    let mut rest: &[Job] = jobs;
    let mut pages = pages.into_iter();
    while let Some(first) = rest.first() {
        let page = first.placement.page;
        let n = rest.iter().take_while(|j| j.placement.page == page).count();
        let (mine, tail) = rest.split_at(n);
        rest = tail;
        if let Some(p) = pages.by_ref().find(|p| p.index == page) {
            work.push((p, mine));
        }
    }
    work.into_par_iter()
        .map(|(mut page, mine)| {
            let mut errors = 0;
            for j in mine {
                let s = page.surface(&j.placement);
                errors += src.blend_into(j, s.texels, s.stride);
            }
            errors
        })
        .sum()
}

/// Blends the uncached surfaces into `buffer` (resized), each at its own
/// offset with its width as stride, in parallel. Returns the offsets and the
/// number of refused blends.
pub(crate) fn blend_direct(
    jobs: &[Job],
    buffer: &mut Vec<Rgb565>,
    src: &Sources<'_>,
) -> (Vec<usize>, u64) {
    let mut offsets = Vec::with_capacity(jobs.len());
    let mut total = 0usize;
    for j in jobs {
        offsets.push(total);
        total += usize::from(j.rect.width) * usize::from(j.rect.height);
    }
    buffer.clear();
    buffer.resize(total, Rgb565::BLACK);
    let mut slices = Vec::with_capacity(jobs.len());
    let mut rest: &mut [Rgb565] = buffer;
    for j in jobs {
        let (mine, tail) =
            rest.split_at_mut(usize::from(j.rect.width) * usize::from(j.rect.height));
        slices.push(mine);
        rest = tail;
    }
    let errors = jobs
        .par_iter()
        .zip(slices.into_par_iter())
        .map(|(j, dst)| src.blend_into(j, dst, usize::from(j.rect.width)))
        .sum();
    (offsets, errors)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(u0: i32, v0: i32, width: u32, height: u32) -> TexelRect {
        TexelRect {
            u0,
            v0,
            width,
            height,
        }
    }

    #[test]
    fn level_rects_cover_the_piece() {
        let r = rect(-5, 7, 256, 3);
        assert_eq!(
            rect_at_mip(&r, 0),
            LevelRect {
                su: -5,
                sv: 7,
                width: 256,
                height: 3
            }
        );
        // [-5, 251) at level 2: [-2, 63), 65 wide; [7, 10): [1, 3).
        assert_eq!(
            rect_at_mip(&r, 2),
            LevelRect {
                su: -2,
                sv: 1,
                width: 65,
                height: 2
            }
        );
        let tiny = rect_at_mip(&rect(i32::MAX - 3, i32::MIN, 256, 256), 12);
        assert_eq!((tiny.width, tiny.height), (2, 1));
        let r = rect_at_mip(&rect(1000, 1000, 1, 1), 40);
        assert_eq!((r.width, r.height), (1, 1));
    }
}
