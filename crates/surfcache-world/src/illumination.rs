//! Illumination maps: a piece's light at one sample every `R` texels.
//!
//! Sample `(i, j)` of a piece's map lies on the corner of texel
//! `(u0 + R·i, v0 + R·j)` of its rectangle (the texels crate's convention),
//! so a `W × H` piece has `ceil(W/R) + 1` × `ceil(H/R) + 1` samples.
//!
//! # The ratio `R`
//!
//! The article's ratio is 4 ([`LIGHT_RATIO`]), and it is the finest used.
//! A Quake 3 light map is coarse (a light-map texel usually spans 16 world
//! units, 16 to 64 texels of a detailed texture), and sampling it every 4
//! texels stores up to 256 samples for each of its texels, which hold
//! nothing the bilinear read between two of them does not: on the 50
//! OpenArena maps that was 95 % of the preparation time and most of its
//! memory (czest3ctf: 180 M samples, 360 MB, 9 s of one core). A face's
//! ratio is therefore the largest power of two up to 16 (the largest the
//! blender takes, and Quake's own) with which two neighbouring samples are
//! no further apart than one light-map texel (`face_ratio`); all pieces
//! of a face share it, so their samples stay on one grid. Vertex-lit faces,
//! whose light is linear across the face, take 16.
//!
//! For a map's face, each sample's texel position is taken to light-map
//! coordinates by the face's affine texel→light-map map, and the light map
//! (128 × 128 in the file's lump, any size as an external image) is read
//! bilinearly there, at its own resolution, with the coordinates clamped to the
//! face's own light-map rectangle so that its neighbours in the atlas never
//! bleed in. The colour is then brightened as Quake 3 does it: each channel
//! shifted left by 2 bits (×4), and a colour whose largest channel passes
//! 255 scaled down as a whole so that its hue is kept. The result, over 255,
//! is the light factor (1.0: the texel unchanged).

use glam::{DVec2, DVec3};
use surfcache_texels::{IlluminationMap, LightSample, light_grid_size};

use crate::bsp::Lightmap;
use crate::lightmaps::LightmapSet;
use crate::prepare::PVert;
use crate::scene::TexelRect;

/// Texels at mip 0 per light sample along each axis: the article's, and the
/// finest a face gets (`face_ratio` may choose a coarser one).
pub const LIGHT_RATIO: u32 = 4;

/// The coarsest ratio a face gets (the blender's largest, Quake's own).
pub const MAX_FACE_RATIO: u32 = surfcache_texels::light::MAX_LIGHT_RATIO;

/// Quake 3's over-bright shift for light maps (`r_mapOverBrightBits`).
pub const OVERBRIGHT_SHIFT: u32 = 2;

/// Brightens a light-map colour: ×4, then scaled down as a whole if a
/// channel passes 255. Returns factors in `0..=1`.
pub fn overbright(rgb: [f32; 3]) -> [f32; 3] {
    let s = (1u32 << OVERBRIGHT_SHIFT) as f32;
    let mut c = rgb.map(|x| x * s);
    let max = c[0].max(c[1]).max(c[2]);
    if max > 255.0 {
        let k = 255.0 / max;
        c = c.map(|x| x * k);
    }
    c.map(|x| x / 255.0)
}

/// The affine map from texel space to light-map texels over one piece, and
/// the light-map rectangle it must stay in.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LightLookup {
    /// `lm = origin + du · (u - uv0.x) + dv · (v - uv0.y)`.
    uv0: DVec2,
    origin: DVec2,
    du: DVec2,
    dv: DVec2,
    lo: DVec2,
    hi: DVec2,
    /// The same for the vertex colour.
    rgb0: DVec3,
    rgb_du: DVec3,
    rgb_dv: DVec3,
    /// Texels per sample ([`face_ratio`]; [`LIGHT_RATIO`] until set).
    ratio: u32,
}

impl LightLookup {
    /// From a piece's vertices and its face's light-map rectangle (in
    /// light-map texels).
    pub fn new(verts: &[PVert], lo: DVec2, hi: DVec2) -> LightLookup {
        let mut best = None;
        let mut best_area = 1e-9;
        for k in 1..verts.len().saturating_sub(1) {
            let (a, b, c) = (verts[0], verts[k], verts[k + 1]);
            let (e1, e2) = (b.uv - a.uv, c.uv - a.uv);
            let det = e1.perp_dot(e2);
            if det.abs() > best_area {
                best_area = det.abs();
                // Solve [e1 e2] * M = [l1 l2] for the 2x2 M (columns du, dv).
                let (l1, l2) = (b.lm - a.lm, c.lm - a.lm);
                let inv = 1.0 / det;
                let du = (l1 * e2.y - l2 * e1.y) * inv;
                let dv = (l2 * e1.x - l1 * e2.x) * inv;
                let (c1, c2) = (b.rgb - a.rgb, c.rgb - a.rgb);
                let cu = (c1 * e2.y - c2 * e1.y) * inv;
                let cv = (c2 * e1.x - c1 * e2.x) * inv;
                best = Some((a.uv, a.lm, du, dv, a.rgb, cu, cv));
            }
        }
        let (uv0, origin, du, dv, rgb0, rgb_du, rgb_dv) = best.unwrap_or_else(|| {
            let n = verts.len().max(1) as f64;
            let lm = verts.iter().map(|v| v.lm).sum::<DVec2>() / n;
            let rgb = verts.iter().map(|v| v.rgb).sum::<DVec3>() / n;
            (
                DVec2::ZERO,
                lm,
                DVec2::ZERO,
                DVec2::ZERO,
                rgb,
                DVec3::ZERO,
                DVec3::ZERO,
            )
        });
        LightLookup {
            uv0,
            origin,
            du,
            dv,
            lo,
            hi,
            rgb0,
            rgb_du,
            rgb_dv,
            ratio: LIGHT_RATIO,
        }
    }

    /// The same lookup with one sample every `ratio` texels.
    pub fn with_ratio(self, ratio: u32) -> LightLookup {
        debug_assert!(ratio.is_power_of_two() && (LIGHT_RATIO..=MAX_FACE_RATIO).contains(&ratio));
        LightLookup { ratio, ..self }
    }

    /// The interpolated vertex colour at texel `uv` (0..=255 per channel).
    fn color_at(&self, uv: DVec2) -> [f32; 3] {
        let d = uv - self.uv0;
        let c = (self.rgb0 + self.rgb_du * d.x + self.rgb_dv * d.y)
            .clamp(DVec3::ZERO, DVec3::splat(255.0));
        [c.x as f32, c.y as f32, c.z as f32]
    }

    fn at(&self, uv: DVec2) -> DVec2 {
        let d = uv - self.uv0;
        let lm = self.origin + self.du * d.x + self.dv * d.y;
        // Texel centres of the face's rectangle bound the bilinear read.
        let lo = self.lo + 0.5;
        let hi = (self.hi - 0.5).max(lo);
        lm.clamp(lo, hi)
    }
}

/// The ratio of a face read from a light map through `lookup` (see the
/// module doc): the largest power of two in `LIGHT_RATIO..=MAX_FACE_RATIO`
/// whose step along either texture axis moves at most one light-map texel.
pub(crate) fn face_ratio(lookup: &LightLookup) -> u32 {
    let step = lookup.du.length().max(lookup.dv.length());
    let mut r = MAX_FACE_RATIO;
    while r > LIGHT_RATIO && f64::from(r) * step > 1.0 {
        r /= 2;
    }
    r
}

/// Texels at mip 0 per light-map texel along the denser of the face's two
/// texture axes, as `lookup` maps them (`None` where it maps every texel to
/// one light-map texel: a degenerate face).
pub(crate) fn texels_per_luxel(lookup: &LightLookup) -> Option<f32> {
    let step = lookup.du.length().max(lookup.dv.length());
    (step > 0.0 && step.is_finite()).then(|| (1.0 / step) as f32)
}

/// How a piece is lit: from its face's light map, from its vertex colours
/// (light-map index [`crate::load::LIGHTMAP_BY_VERTEX`]), or flat where its
/// light map is missing.
#[derive(Clone, Debug)]
pub(crate) enum PieceLight {
    /// From the light map of this key ([`LightmapSet::get_key`]).
    Lightmap {
        key: u32,
        lookup: LightLookup,
    },
    Vertex {
        lookup: LightLookup,
    },
    /// The light map is missing ([`crate::lightmaps`]): the engine's
    /// identity light, the texture unchanged.
    Flat {
        lookup: LightLookup,
    },
}

impl PieceLight {
    /// The samples of the illumination map of the piece of rectangle
    /// `rect` (what [`illumination`](Self::illumination) allocates).
    pub(crate) fn samples(&self, rect: TexelRect) -> u64 {
        let (PieceLight::Lightmap { lookup, .. }
        | PieceLight::Vertex { lookup }
        | PieceLight::Flat { lookup }) = self;
        let (w, h) = light_grid_size(rect.width, rect.height, lookup.ratio);
        u64::from(w) * u64::from(h)
    }

    /// The illumination map of the piece of rectangle `rect`.
    pub(crate) fn illumination(&self, rect: TexelRect, lightmaps: &LightmapSet) -> IlluminationMap {
        match self {
            PieceLight::Lightmap { key, lookup } => match lightmaps.get_key(*key) {
                Some(map) => from_lightmap(rect, lookup, map),
                None => flat(rect, lookup),
            },
            PieceLight::Vertex { lookup } => from_vertex_colors(rect, lookup),
            PieceLight::Flat { lookup } => flat(rect, lookup),
        }
    }
}

/// Bilinear RGB at light-map texel position `p` of a `width × height` map
/// (texel centres at `+0.5`), clamped to its edge texels.
fn bilinear(rgb: &[u8], width: usize, height: usize, p: DVec2) -> [f32; 3] {
    let (last_x, last_y) = (width - 1, height - 1);
    let x = (p.x - 0.5).clamp(0.0, last_x as f64);
    let y = (p.y - 0.5).clamp(0.0, last_y as f64);
    // Non-negative after the clamp: truncation is the floor (and is inlined,
    // where `floor` is a libm call on the baseline x86-64 target). The
    // `min`s change no value; they let the compiler drop the bounds checks.
    let (x0, y0) = ((x as usize).min(last_x), (y as usize).min(last_y));
    let (x1, y1) = ((x0 + 1).min(last_x), (y0 + 1).min(last_y));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let t = |x: usize, y: usize| {
        let i = (y * width + x) * 3;
        [rgb[i], rgb[i + 1], rgb[i + 2]].map(f32::from)
    };
    let (a, b, c, d) = (t(x0, y0), t(x1, y0), t(x0, y1), t(x1, y1));
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bottom = c[k] + (d[k] - c[k]) * fx;
        top + (bottom - top) * fy
    })
}

/// The illumination map of a map piece, from its face's light map (of any
/// size: its own resolution, read bilinearly).
pub(crate) fn from_lightmap(
    rect: TexelRect,
    lookup: &LightLookup,
    map: &Lightmap,
) -> IlluminationMap {
    let (rgb, w, h) = (map.rgb(), map.width(), map.height());
    sampled(rect, lookup, |uv| bilinear(rgb, w, h, lookup.at(uv)))
}

/// The illumination map of a piece whose light map is missing: the
/// identity light, a factor of 1 (before the over-bright shift: a quarter
/// of full scale, which the shift brings to 1).
pub(crate) fn flat(rect: TexelRect, lookup: &LightLookup) -> IlluminationMap {
    let identity = 255.0 / (1u32 << OVERBRIGHT_SHIFT) as f32;
    sampled(rect, lookup, |_| [identity; 3])
}

/// The illumination map of a vertex-lit piece (light map index -3): the
/// vertex colours, interpolated over the piece and brightened like a light
/// map.
pub(crate) fn from_vertex_colors(rect: TexelRect, lookup: &LightLookup) -> IlluminationMap {
    sampled(rect, lookup, |uv| lookup.color_at(uv))
}

/// The illumination map of a piece whose light at texel `uv` (mip 0) is
/// `light(uv)`, brightened: one sample every `lookup.ratio` texels.
fn sampled(
    rect: TexelRect,
    lookup: &LightLookup,
    light: impl Fn(DVec2) -> [f32; 3],
) -> IlluminationMap {
    let r = lookup.ratio;
    let (w, h) = light_grid_size(rect.width, rect.height, r);
    let mut samples = Vec::with_capacity(w as usize * h as usize);
    for j in 0..h {
        for i in 0..w {
            let uv = DVec2::new(
                f64::from(rect.u0) + f64::from(i * r),
                f64::from(rect.v0) + f64::from(j * r),
            );
            let [r, g, b] = overbright(light(uv));
            samples.push(LightSample::from_rgb_f32(r, g, b));
        }
    }
    IlluminationMap::with_ratio(r, w, h, samples)
        .expect("grid sized by light_grid_size for a piece of at most 256x256, ratio a power of two up to 16")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lookup(texels_per_lm: f64) -> LightLookup {
        let v = |u: f64, v: f64| PVert {
            pos: DVec3::ZERO,
            uv: DVec2::new(u, v),
            lm: DVec2::new(u, v) / texels_per_lm,
            rgb: DVec3::ZERO,
        };
        let verts = [v(0.0, 0.0), v(256.0, 0.0), v(256.0, 256.0)];
        LightLookup::new(&verts, DVec2::ZERO, DVec2::splat(128.0))
    }

    #[test]
    fn a_face_samples_its_light_map_no_coarser_than_one_texel() {
        // Quake 3's usual 16 texels per light-map texel: Quake's ratio.
        assert_eq!(face_ratio(&lookup(16.0)), 16);
        assert_eq!(face_ratio(&lookup(64.0)), 16);
        assert_eq!(face_ratio(&lookup(15.9)), 8);
        assert_eq!(face_ratio(&lookup(8.0)), 8);
        assert_eq!(face_ratio(&lookup(7.0)), 4);
        // Never finer than the article's 4.
        assert_eq!(face_ratio(&lookup(1.0)), 4);
        // A coarser grid still holds the light map's values at its samples.
        let mut rgb = vec![0u8; crate::bsp::LIGHTMAP_BYTES];
        for (i, c) in rgb.iter_mut().enumerate() {
            *c = (i * 37 % 64) as u8;
        }
        let map = Lightmap::from_lump(rgb).unwrap();
        let rect = TexelRect {
            u0: 0,
            v0: 0,
            width: 256,
            height: 256,
        };
        let fine = from_lightmap(rect, &lookup(16.0), &map);
        let coarse = from_lightmap(rect, &lookup(16.0).with_ratio(16), &map);
        assert_eq!((fine.ratio(), coarse.ratio()), (4, 16));
        assert_eq!((coarse.width(), coarse.height()), (17, 17));
        for j in 0..17 {
            for i in 0..17 {
                assert_eq!(
                    coarse.samples()[j * 17 + i],
                    fine.samples()[(4 * j) * 65 + 4 * i]
                );
            }
        }
    }

    #[test]
    fn overbright_keeps_hue() {
        assert_eq!(overbright([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]);
        let c = overbright([32.0, 16.0, 8.0]);
        assert!((c[0] - 128.0 / 255.0).abs() < 1e-6);
        // 100*4 = 400 > 255: scaled to 255 keeping ratios 2:1.
        let c = overbright([100.0, 50.0, 0.0]);
        assert!((c[0] - 1.0).abs() < 1e-6 && (c[1] - 0.5).abs() < 1e-6);
    }
}
