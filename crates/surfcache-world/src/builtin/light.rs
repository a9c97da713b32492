//! The built-in scene's light, baked by ray casting: each illumination
//! sample is lit by each light within its radius whose segment to the
//! sample crosses no quad (hard shadows from pillars, crates and walls).
//! Samples are computed in parallel with rayon; the result depends on
//! nothing but the options.

use glam::Vec3;
use rayon::prelude::*;
use surfcache_texels::{IlluminationMap, LightSample, light_grid_size};

use super::layout::{Builder, Light, Quad};
use crate::illumination::LIGHT_RATIO;
use crate::scene::TexelRect;

/// The light factor at `p` on a surface facing `n`.
pub(super) fn light_at(
    p: Vec3,
    n: Vec3,
    lights: &[(Light, Vec<usize>)],
    quads: &[Quad],
    skip: usize,
) -> Vec3 {
    let mut c = Vec3::splat(0.08);
    let from = p + n * 0.5;
    for (l, near) in lights {
        let d = l.origin - from;
        let dist = d.length();
        if dist >= l.radius || dist < 1e-3 {
            continue;
        }
        let ndotl = n.dot(d) / dist;
        if ndotl <= 0.0 {
            continue;
        }
        if near
            .iter()
            .any(|&q| q != skip && quads[q].blocks(from, l.origin))
        {
            continue;
        }
        let fall = 1.0 - dist / l.radius;
        c += l.color * (1.9 * ndotl * fall * fall);
    }
    c
}

/// The illumination map of each piece (its rectangle and the index of its
/// quad in `b.quads`) at `d` texels per world unit.
pub(super) fn illumination(
    b: &Builder,
    pieces: &[(TexelRect, usize)],
    d: f32,
) -> Vec<IlluminationMap> {
    // Lights with the quads near enough to shadow them.
    let lights: Vec<(Light, Vec<usize>)> = b
        .lights
        .iter()
        .map(|l| {
            let near = b
                .quads
                .iter()
                .enumerate()
                .filter(|(_, q)| {
                    let (i, j) = q.others();
                    (q.coord - l.origin[q.axis]).abs() < l.radius
                        && l.origin[i] > q.lo.x - l.radius
                        && l.origin[i] < q.hi.x + l.radius
                        && l.origin[j] > q.lo.y - l.radius
                        && l.origin[j] < q.hi.y + l.radius
                })
                .map(|(k, _)| k)
                .collect();
            (*l, near)
        })
        .collect();

    pieces
        .par_iter()
        .map(|&(rect, quad)| {
            let q = &b.quads[quad];
            let (ru, rv) = q.texture_axes();
            let n = q.normal();
            let (i, j) = q.others();
            let (w, h) = light_grid_size(rect.width, rect.height, LIGHT_RATIO);
            let mut samples = Vec::with_capacity((w * h) as usize);
            for sj in 0..h {
                for si in 0..w {
                    let u = (rect.u0 + (si * LIGHT_RATIO) as i32) as f32 / d;
                    let v = (rect.v0 + (sj * LIGHT_RATIO) as i32) as f32 / d;
                    let mut p = ru * u + rv * v;
                    p[q.axis] = q.coord;
                    p[i] = p[i].clamp(q.lo.x + 0.5, q.hi.x - 0.5);
                    p[j] = p[j].clamp(q.lo.y + 0.5, q.hi.y - 0.5);
                    let c = light_at(p, n, &lights, &b.quads, quad);
                    samples.push(LightSample::from_rgb_f32(c.x, c.y, c.z));
                }
            }
            IlluminationMap::new(w, h, samples).expect("grid sized for a piece")
        })
        .collect()
}
