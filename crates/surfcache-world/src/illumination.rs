//! Illumination maps: a piece's light at one sample every 4 texels.
//!
//! Sample `(i, j)` of a piece's map lies on the corner of texel
//! `(u0 + 4i, v0 + 4j)` of its rectangle (the texels crate's convention),
//! so a `W × H` piece has `ceil(W/4) + 1` × `ceil(H/4) + 1` samples.
//!
//! For a map's face, each sample's texel position is taken to light-map
//! coordinates by the face's affine texel→light-map map, and the 128 × 128
//! light map is read bilinearly there, with the coordinates clamped to the
//! face's own light-map rectangle so that its neighbours in the atlas never
//! bleed in. The colour is then brightened as Quake 3 does it: each channel
//! shifted left by 2 bits (×4), and a colour whose largest channel passes
//! 255 scaled down as a whole so that its hue is kept. The result, over 255,
//! is the light factor (1.0: the texel unchanged).

use glam::{DVec2, DVec3};
use surfcache_texels::{IlluminationMap, LightSample, light_grid_size};

use crate::bsp::{LIGHTMAP_SIZE, Lightmap};
use crate::prepare::PVert;
use crate::scene::TexelRect;

/// Texels at mip 0 per light sample along each axis.
pub const LIGHT_RATIO: u32 = 4;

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
        }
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

fn bilinear(map: &Lightmap, p: DVec2) -> [f32; 3] {
    let max = (LIGHTMAP_SIZE - 1) as f64;
    let x = (p.x - 0.5).clamp(0.0, max);
    let y = (p.y - 0.5).clamp(0.0, max);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = (
        (x0 + 1).min(LIGHTMAP_SIZE - 1),
        (y0 + 1).min(LIGHTMAP_SIZE - 1),
    );
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let t = |x, y| map.texel(x, y).map(f32::from);
    let (a, b, c, d) = (t(x0, y0), t(x1, y0), t(x0, y1), t(x1, y1));
    std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bottom = c[k] + (d[k] - c[k]) * fx;
        top + (bottom - top) * fy
    })
}

/// The illumination map of a map piece, from its face's light map.
pub(crate) fn from_lightmap(
    rect: TexelRect,
    lookup: &LightLookup,
    map: &Lightmap,
) -> IlluminationMap {
    let (w, h) = light_grid_size(rect.width, rect.height, LIGHT_RATIO);
    let mut samples = Vec::with_capacity(w as usize * h as usize);
    for j in 0..h {
        for i in 0..w {
            let uv = DVec2::new(
                f64::from(rect.u0) + f64::from(i * LIGHT_RATIO),
                f64::from(rect.v0) + f64::from(j * LIGHT_RATIO),
            );
            let [r, g, b] = overbright(bilinear(map, lookup.at(uv)));
            samples.push(LightSample::from_rgb_f32(r, g, b));
        }
    }
    IlluminationMap::new(w, h, samples)
        .expect("grid sized by light_grid_size for a piece of at most 256x256")
}

/// The illumination map of a vertex-lit piece (light map index -3): the
/// vertex colours, interpolated over the piece and brightened like a light
/// map.
pub(crate) fn from_vertex_colors(rect: TexelRect, lookup: &LightLookup) -> IlluminationMap {
    let (w, h) = light_grid_size(rect.width, rect.height, LIGHT_RATIO);
    let mut samples = Vec::with_capacity(w as usize * h as usize);
    for j in 0..h {
        for i in 0..w {
            let uv = DVec2::new(
                f64::from(rect.u0) + f64::from(i * LIGHT_RATIO),
                f64::from(rect.v0) + f64::from(j * LIGHT_RATIO),
            );
            let [r, g, b] = overbright(lookup.color_at(uv));
            samples.push(LightSample::from_rgb_f32(r, g, b));
        }
    }
    IlluminationMap::new(w, h, samples)
        .expect("grid sized by light_grid_size for a piece of at most 256x256")
}

#[cfg(test)]
mod tests {
    use super::*;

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
