//! The sky, drawn outside the surface cache.
//!
//! Sky surfaces have no texture mapping of their own: what they show
//! depends only on the direction of the view ray. Their polygons go through
//! the id and depth pass like pieces (so that nearer walls hide them and
//! their pixels count as covered), and every pixel they own is then coloured
//! here, from the ray's direction:
//!
//! - a **far box** (`skyParms` with six images): the ray's largest axis picks
//!   the face, the other two components over it give the texel, with the
//!   faces oriented as Quake 3 lays them out (`_rt` towards `+x`, `_lf`
//!   towards `−x`, `_bk` towards `+y`, `_ft` towards `−y`, `_up`, `_dn`);
//! - else the **cloud layer**: the ray meets a dome (a sphere of radius
//!   [`DOME_RADIUS`] whose top is the cloud height above the eye), and the
//!   angles of that point, seen from the dome's centre, are the texture
//!   coordinates, times the stage's `tcMod scale`, moved by its
//!   `tcMod scroll` × time;
//! - else (the images are missing) a plain [`SKY_COLOUR`].
//!
//! The sky is point-sampled from mip 0. A far box costs a few arithmetic
//! operations and a division a pixel; a cloud layer finds the dome exactly
//! every few pixels and steps between (`cloud_run`). The sky reads no cache
//! slot and makes no request, so it does not enter the cache's statistics.

use rayon::prelude::*;
use surfcache_texels::texture::wrap;
use surfcache_texels::{MipLevel, Rgb565, Texture};
use surfcache_world::glam::DVec3;
use surfcache_world::{Sky, SkyClouds};

use crate::camera::View;
use crate::pixel::FramePixel;
use crate::raster::{NONE, Runs};

/// The radius of the cloud dome, world units (Quake 3's value).
pub const DOME_RADIUS: f64 = 4096.0;

/// The colour of a sky whose images are missing.
pub const SKY_COLOUR: Rgb565 = Rgb565::from_rgb8(110, 140, 190);

/// For each far-box side (`+x, −x, +y, −y, +z, −z`): which image
/// (`_rt _bk _lf _ft _up _dn` order), and for the face coordinates
/// `(s, t)` and the distance `d`, which ray component (1-based, signed)
/// gives each: `s = ray[a]·sign / ray[c]·sign`, and so on.
const SIDES: [(usize, [i8; 3]); 6] = [
    (0, [-2, 3, 1]),  // +x: _rt
    (2, [2, 3, -1]),  // -x: _lf
    (1, [1, 3, 2]),   // +y: _bk
    (3, [-1, 3, -2]), // -y: _ft
    (4, [-2, -1, 3]), // +z: _up
    (5, [-2, 1, -3]), // -z: _dn
];

/// What a ray sees of the far box: (image, u, v) with `u, v` in `0..1`
/// from the image's top left.
pub(crate) fn far_box_texel(d: DVec3) -> (usize, f64, f64) {
    let a = d.abs();
    let side = if a.x >= a.y && a.x >= a.z {
        usize::from(d.x < 0.0)
    } else if a.y >= a.z {
        2 + usize::from(d.y < 0.0)
    } else {
        4 + usize::from(d.z < 0.0)
    };
    let (image, map) = SIDES[side];
    let pick = |k: i8| {
        let c = [d.x, d.y, d.z][(k.unsigned_abs() - 1) as usize];
        if k < 0 { -c } else { c }
    };
    let dist = pick(map[2]).max(1e-12);
    let (s, t) = (pick(map[0]) / dist, pick(map[1]) / dist);
    (
        image,
        ((s + 1.0) * 0.5).clamp(0.0, 1.0),
        (1.0 - (t + 1.0) * 0.5).clamp(0.0, 1.0),
    )
}

/// Cloud texture coordinates (before scale and scroll) of a ray: the angles
/// of the point where it meets the dome, from the dome's centre.
pub(crate) fn cloud_coords(d: DVec3, cloud_height: f64) -> (f64, f64) {
    let d = d.normalize_or(DVec3::Z);
    // The dome's centre is `below` under the eye; its top is the clouds.
    let below = DOME_RADIUS - cloud_height.clamp(1.0, DOME_RADIUS - 1.0);
    // |t·d + below·z|² = R², the positive root.
    let b = below * d.z;
    let t = -b + (b * b + DOME_RADIUS * DOME_RADIUS - below * below).sqrt();
    let p = (d * t + DVec3::Z * below) / DOME_RADIUS;
    (dome_acos(p.x), dome_acos(p.y))
}

/// `x.acos()` for `x` clamped to `-1..=1`, within 3·10⁻⁸ radian: the
/// polynomial of Abramowitz and Stegun (4.4.46) times `√(1 − |x|)`, and
/// `π −` that for a negative `x`. A third of libm's cost; on a 1920-wide
/// cloud dome (some 200 texels a radian) the error is 10⁻⁵ texel.
fn dome_acos(x: f64) -> f64 {
    const A: [f64; 8] = [
        1.570_796_305_0,
        -0.214_598_801_6,
        0.088_978_987_4,
        -0.050_174_304_6,
        0.030_891_881_0,
        -0.017_088_125_6,
        0.006_670_090_1,
        -0.001_262_491_1,
    ];
    let a = x.abs().min(1.0);
    let poly = A.iter().rev().fold(0.0, |acc, &c| acc * a + c);
    let r = (1.0 - a).sqrt() * poly;
    if x < 0.0 { std::f64::consts::PI - r } else { r }
}

/// Colours the pixels of `color` whose run's id is in `first_sky..` (and
/// not [`NONE`]) with the sky seen along their rays.
pub(crate) fn sky_pass<P: FramePixel>(
    sky: &Sky,
    view: &View,
    time: f64,
    runs: &Runs,
    first_sky: u32,
    band_rows: u32,
    color: &mut [P],
) {
    let w = view.width as usize;
    let band = band_rows.max(1) as usize * w;
    let step = anchor_step(view.fx);
    color
        .par_chunks_mut(band)
        .enumerate()
        .for_each(|(b, color)| {
            let y0 = b * band / w;
            for (r, row) in color.chunks_mut(w).enumerate() {
                let y = y0 + r;
                let yc = y as f64 + 0.5;
                for run in runs.row(y) {
                    if run.id < first_sky || run.id == NONE {
                        continue;
                    }
                    let x0 = usize::from(run.x0);
                    let pixels = &mut row[x0..usize::from(run.x1)];
                    let ray = |k: usize| {
                        let xc = (x0 + k) as f64 + 0.5;
                        view.forward + view.right * ((xc - view.cx) / view.fx)
                            - view.up * ((yc - view.cy) / view.fy)
                    };
                    match (&sky.far_box, &sky.clouds) {
                        (Some(faces), _) => far_box_run(faces, step, pixels, ray),
                        (None, Some(clouds)) => cloud_run(sky, clouds, time, 2 * step, pixels, ray),
                        (None, None) => pixels.fill(P::from_rgb565(SKY_COLOUR)),
                    }
                }
            }
        });
}

/// Pixels between two exactly computed sky texels along a run, on a view
/// whose focal length is [`ANCHOR_STEP_FOCAL`] pixels (640 wide at 90°).
const ANCHOR_STEP: usize = 8;

/// The focal length at which anchors are [`ANCHOR_STEP`] pixels apart; a
/// longer one spaces them by as many more pixels, so that they stay the same
/// angle apart (1/40 radian at the view's centre) whatever the frame size.
const ANCHOR_STEP_FOCAL: f64 = 320.0;

/// The anchor spacing of [`cloud_run`] and [`far_box_run`] for a view of
/// focal length `fx`.
fn anchor_step(fx: f64) -> usize {
    ((ANCHOR_STEP as f64 * fx / ANCHOR_STEP_FOCAL) as usize).clamp(ANCHOR_STEP, 64)
}

/// Fraction bits of the texel coordinates stepped between anchors.
const FRACTION: u32 = 16;

/// `1 << FRACTION`, as a float.
const ONE: f64 = (1u32 << FRACTION) as f64;

/// Texel coordinates stepped linearly along `out` in 16.16 fixed point from
/// `(u, v)` by `(du, dv)` a pixel, each placed in its image by `fit` (a wrap
/// or a clamp): two adds, two fits and a load a pixel.
#[inline(always)]
fn step_texels<P: FramePixel>(
    out: &mut [P],
    level: &MipLevel<Rgb565>,
    (mut u, mut v): (i64, i64),
    (du, dv): (i64, i64),
    fit: impl Fn(i64, u32) -> usize,
) {
    let (w, h) = (level.width(), level.height());
    let texels = level.texels();
    for c in out {
        let (x, y) = (fit(u >> FRACTION, w), fit(v >> FRACTION, h));
        *c = P::from_rgb565(texels[y * w as usize + x]);
        u += du;
        v += dv;
    }
}

/// Fills a run of `pixels` from anchors every `step` pixels and at the
/// run's last pixel: `anchor(k)` is what pixel `k`'s ray sees, `segment`
/// fills the pixels from one anchor up to the next (`(a, b)` the two
/// anchors, `span` the pixels between them), and the run's last pixel gets
/// its anchor's `exact` colour.
fn anchored_run<P: FramePixel, A: Copy>(
    pixels: &mut [P],
    step: usize,
    anchor: impl Fn(usize) -> A,
    mut segment: impl FnMut(&mut [P], usize, A, A, f64),
    exact: impl Fn(A) -> Rgb565,
) {
    let n = pixels.len();
    let mut k = 0;
    let mut a = anchor(0);
    while k < n {
        let end = (k + step).min(n - 1);
        let last = if end == n - 1 { end } else { end - 1 };
        let b = if end > k { anchor(end) } else { a };
        segment(&mut pixels[k..=last], k, a, b, (end - k).max(1) as f64);
        if last == n - 1 && last > k {
            pixels[last] = P::from_rgb565(exact(b));
        }
        k = last + 1;
        a = b;
    }
}

/// A run of far-box pixels: the texel is computed exactly (as
/// [`sky_colour`]) every `step` pixels and at the run's last pixel, and
/// stepped linearly between two anchors on the same side (the rays between
/// them stay on it: a side is a convex cone). Between anchors on two sides,
/// every pixel is exact. Like a software renderer's 16-pixel perspective
/// spans, the linear steps follow the face's perspective within a fraction
/// of a texel.
fn far_box_run<P: FramePixel>(
    faces: &[Texture; 6],
    step: usize,
    pixels: &mut [P],
    ray: impl Fn(usize) -> DVec3,
) {
    let segment = |out: &mut [P], k: usize, a: (usize, f64, f64), b: (usize, f64, f64), span| {
        if a.0 != b.0 {
            for (i, c) in out.iter_mut().enumerate() {
                *c = P::from_rgb565(far_box_colour(faces, far_box_texel(ray(k + i))));
            }
            return;
        }
        let level = &faces[a.0].levels()[0];
        let (w, h) = (f64::from(level.width()), f64::from(level.height()));
        // The anchor's texel exactly as `far_box_colour` finds it.
        let start = ((a.1 * w * ONE) as i64, (a.2 * h * ONE) as i64);
        let slope = (
            ((b.1 - a.1) * w * ONE / span) as i64,
            ((b.2 - a.2) * h * ONE / span) as i64,
        );
        let clamp = |c: i64, size: u32| (c.max(0) as usize).min(size as usize - 1);
        step_texels(out, level, start, slope, clamp);
    };
    anchored_run(
        pixels,
        step,
        |k| far_box_texel(ray(k)),
        segment,
        |b| far_box_colour(faces, b),
    );
}

/// The far box's texel at [`far_box_texel`]'s `(image, u, v)`.
fn far_box_colour(faces: &[Texture; 6], (i, u, v): (usize, f64, f64)) -> Rgb565 {
    let level = &faces[i].levels()[0];
    let (w, h) = (f64::from(level.width()), f64::from(level.height()));
    let x = ((u * w) as i64).min(level.width() as i64 - 1);
    let y = ((v * h) as i64).min(level.height() as i64 - 1);
    level.texel_wrapped(x, y)
}

/// A run of cloud-sky pixels. The dome's coordinates (two square roots and
/// two arc cosines a ray, some 100 ns) are computed exactly every `step`
/// pixels and at the run's last pixel, whose texels are exactly
/// [`sky_colour`]'s. Between anchors the texel coordinates, scale and
/// scroll applied, step linearly in 16.16 fixed point: two adds, two masks
/// and a load a pixel. Anchors 1/20 radian apart (`2 × step` of a far
/// box's, whose anchors cost a fifth and whose mapping bends more) keep the
/// interpolation well under a texel from the exact dome.
fn cloud_run<P: FramePixel>(
    sky: &Sky,
    clouds: &SkyClouds,
    time: f64,
    step: usize,
    pixels: &mut [P],
    ray: impl Fn(usize) -> DVec3,
) {
    let height = f64::from(sky.cloud_height);
    let level = &clouds.texture.levels()[0];
    let (w, h) = (f64::from(level.width()), f64::from(level.height()));
    let segment = |out: &mut [P], _, a: (f64, f64), b: (f64, f64), span| {
        // The anchor's texel exactly as `turns_texel` finds it (the fixed
        // point's integer part of `fraction × size` is its truncation).
        let start = (
            (unit_fraction(a.0) * w * ONE) as i64,
            (unit_fraction(a.1) * h * ONE) as i64,
        );
        let slope = (
            ((b.0 - a.0) * w * ONE / span) as i64,
            ((b.1 - a.1) * h * ONE / span) as i64,
        );
        step_texels(out, level, start, slope, wrap);
    };
    anchored_run(
        pixels,
        step,
        |k| cloud_turns(clouds, time, cloud_coords(ray(k), height)),
        segment,
        |b| turns_texel(level, b),
    );
}

/// Texture coordinates, in turns, of dome coordinates `(s, t)` (of
/// [`cloud_coords`]): the layer's scale, and its scroll at `time` seconds.
fn cloud_turns(c: &SkyClouds, time: f64, (s, t): (f64, f64)) -> (f64, f64) {
    (
        s * f64::from(c.scale[0]) + f64::from(c.scroll[0]) * time,
        t * f64::from(c.scale[1]) + f64::from(c.scroll[1]) * time,
    )
}

/// The texel of mip level `level` at texture coordinates `(s, t)` in turns.
fn turns_texel(level: &MipLevel<Rgb565>, (s, t): (f64, f64)) -> Rgb565 {
    let x = (unit_fraction(s) * f64::from(level.width())) as i64;
    let y = (unit_fraction(t) * f64::from(level.height())) as i64;
    level.texel_wrapped(x, y)
}

/// The cloud texel at dome coordinates `(s, t)` (of [`cloud_coords`]), with
/// the layer's scale and its scroll at `time` seconds.
fn cloud_texel(c: &SkyClouds, s: f64, t: f64, time: f64) -> Rgb565 {
    turns_texel(&c.texture.levels()[0], cloud_turns(c, time, (s, t)))
}

/// `v.rem_euclid(1.0)`, bit for bit, without its `fmod` call (a loop in
/// software, a fifth of a cloud-sky frame's instructions): below 2^52 the
/// integer part comes from a truncating conversion, and `v` minus it is
/// exact, as `fmod`'s result is; a negative one is then lifted by 1 as in
/// `rem_euclid`. Larger, infinite or NaN values take `rem_euclid` itself.
#[inline]
fn unit_fraction(v: f64) -> f64 {
    if v.abs() < 4_503_599_627_370_496.0 {
        // `fmod`'s result, whose sign (also of a zero) is `v`'s.
        let r = (v - (v as i64) as f64).copysign(v);
        if r < 0.0 { r + 1.0 } else { r }
    } else {
        v.rem_euclid(1.0)
    }
}

/// The sky's colour along direction `d` at `time` seconds.
pub fn sky_colour(sky: &Sky, d: DVec3, time: f64) -> Rgb565 {
    if let Some(faces) = &sky.far_box {
        return far_box_colour(faces, far_box_texel(d));
    }
    if let Some(c) = &sky.clouds {
        let (s, t) = cloud_coords(d, f64::from(sky.cloud_height));
        return cloud_texel(c, s, t, time);
    }
    SKY_COLOUR
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_box_sides_and_orientation() {
        // Straight along each axis: the centre of the right image.
        for (d, image) in [
            (DVec3::X, 0),
            (DVec3::NEG_X, 2),
            (DVec3::Y, 1),
            (DVec3::NEG_Y, 3),
            (DVec3::Z, 4),
            (DVec3::NEG_Z, 5),
        ] {
            let (i, u, v) = far_box_texel(d);
            assert_eq!(i, image, "{d}");
            assert!((u - 0.5).abs() < 1e-12 && (v - 0.5).abs() < 1e-12);
        }
        // Looking along +x, up is the top of the image and +y (left) its left.
        let (_, u, v) = far_box_texel(DVec3::new(1.0, 0.0, 0.5));
        assert!((v - 0.25).abs() < 1e-12 && (u - 0.5).abs() < 1e-12);
        let (_, u, _) = far_box_texel(DVec3::new(1.0, 0.5, 0.0));
        assert!((u - 0.25).abs() < 1e-12);
        // Neighbouring sides meet: just either side of the +x/+y edge, the
        // coordinates are at the images' facing borders.
        let (a, ua, _) = far_box_texel(DVec3::new(1.0, 0.999, 0.0));
        let (b, ub, _) = far_box_texel(DVec3::new(0.999, 1.0, 0.0));
        assert_eq!((a, b), (0, 1));
        assert!(ua < 0.001 && ub > 0.999, "{ua} {ub}");
    }

    #[test]
    fn interpolated_cloud_runs_match_the_exact_sky() {
        let texture = surfcache_texels::Texture::from_fn(64, 64, |x, y| {
            [(x * 4) as u8, (y * 4) as u8, ((x ^ y) * 4) as u8]
        })
        .unwrap();
        let sky = Sky {
            shader: "test".into(),
            polygons: Vec::new(),
            far_box: None,
            clouds: Some(SkyClouds {
                texture,
                scale: [3.0, 2.0],
                scroll: [0.1, 0.05],
            }),
            cloud_height: 512.0,
        };
        let clouds = sky.clouds.as_ref().unwrap();
        let time = 1.25;
        // A row of a view looking up at the dome, 640 wide at 90° and 1920
        // wide (anchors 24 pixels apart, the same angle), runs of every
        // length from 1 to 80 pixels.
        for (width, fx) in [(640.0, 320.0), (1920.0, 960.0)] {
            let step = 2 * anchor_step(fx);
            assert_eq!(step, 2 * ANCHOR_STEP * fx as usize / 320);
            let ray = |x: usize| DVec3::new(1.0, (x as f64 - width / 2.0) / (fx * 1.25), 0.6);
            let (mut differ, mut total) = (0, 0);
            let mut x0 = 0;
            for len in 1..=80 {
                let mut got = vec![Rgb565(0); len];
                cloud_run(&sky, clouds, time, step, &mut got, |k| ray(x0 + k));
                for (k, &c) in got.iter().enumerate() {
                    let exact = sky_colour(&sky, ray(x0 + k), time);
                    if k % step == 0 || k == len - 1 {
                        assert_eq!(c, exact, "anchor {k} of a run of {len} ({width} wide)");
                    }
                    differ += usize::from(c != exact);
                    total += 1;
                }
                x0 = (x0 + len) % (width as usize - 80);
            }
            assert!(
                differ * 200 <= total,
                "{width} wide: {differ} of {total} pixels differ"
            );
        }
    }

    #[test]
    fn stepped_far_box_runs_match_the_exact_sky() {
        // Six 128×128 faces whose every texel differs from its neighbours,
        // so that a texel off by one shows.
        let faces: [Texture; 6] = std::array::from_fn(|i| {
            Texture::from_fn(128, 128, |x, y| {
                let v = (x * 7 + y * 13 + i as u32 * 101) as u8;
                [v, v.wrapping_mul(3), (x ^ y) as u8]
            })
            .unwrap()
        });
        let sky = Sky {
            shader: "test".into(),
            polygons: Vec::new(),
            far_box: Some(Box::new(faces.clone())),
            clouds: None,
            cloud_height: 512.0,
        };
        let mut rng = crate::test_rng::Rng(0x9e37_79b9_7f4a_7c15);
        for (width, fx) in [(640usize, 320.0), (1920, 960.0)] {
            let step = anchor_step(fx);
            let (mut differ, mut total) = (0, 0);
            for _ in 0..200 {
                // A row of a view looking anywhere, tilted up or down.
                let yaw = rng.unit() * std::f64::consts::TAU;
                let pitch = (rng.unit() - 0.5) * 3.0;
                let forward = DVec3::new(
                    yaw.cos() * pitch.cos(),
                    yaw.sin() * pitch.cos(),
                    pitch.sin(),
                );
                let right = DVec3::new(yaw.sin(), -yaw.cos(), 0.0);
                let row_up = (rng.unit() - 0.5) * 1.5;
                let up = right.cross(forward);
                let ray = |x: usize| {
                    forward + right * ((x as f64 + 0.5 - width as f64 / 2.0) / fx) + up * row_up
                };
                let x0 = (rng.next() % (width as u64 - 200)) as usize;
                let len = 1 + (rng.next() % 200) as usize;
                let mut got = vec![Rgb565(0); len];
                far_box_run(&faces, step, &mut got, |k| ray(x0 + k));
                for (k, &c) in got.iter().enumerate() {
                    let exact = sky_colour(&sky, ray(x0 + k), 0.0);
                    if k % step == 0 || k == len - 1 {
                        assert_eq!(c, exact, "anchor {k} of a run of {len} ({width} wide)");
                    }
                    differ += usize::from(c != exact);
                    total += 1;
                }
            }
            assert!(
                differ * 100 <= total,
                "{width} wide: {differ} of {total} pixels differ"
            );
        }
    }

    #[test]
    fn dome_acos_is_within_3e8_of_acos() {
        let mut worst = 0.0f64;
        for i in -200_000..=200_000 {
            let x = f64::from(i) / 200_000.0;
            worst = worst.max((dome_acos(x) - x.acos()).abs());
        }
        assert!(worst < 3e-8, "{worst:e}");
        assert_eq!(dome_acos(1.5), 0.0);
        assert!((dome_acos(-1.5) - std::f64::consts::PI).abs() < 3e-8);
    }

    #[test]
    fn unit_fraction_is_rem_euclid_bit_for_bit() {
        let mut v = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            -0.5,
            -1e-300,
            1e-300,
            -3.0,
            2.999_999_999_999_999_6,
            -2.999_999_999_999_999_6,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e20,
            -1e20,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // Every exponent, both signs, and the dome's own range.
            v.push(f64::from_bits(x));
            v.push((x % 2_000_001) as f64 / 1000.0 - 1000.0);
        }
        for v in v {
            let (a, b) = (unit_fraction(v), v.rem_euclid(1.0));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{v:e}: {a:e} against {b:e}"
            );
        }
    }

    #[test]
    fn clouds_straight_up_are_the_dome_top_and_move_away_from_it() {
        let (s, t) = cloud_coords(DVec3::Z, 512.0);
        let half_pi = std::f64::consts::FRAC_PI_2;
        // Within `dome_acos`'s error.
        assert!((s - half_pi).abs() < 3e-8 && (t - half_pi).abs() < 3e-8);
        let (s2, _) = cloud_coords(DVec3::new(1.0, 0.0, 1.0), 512.0);
        let (s3, _) = cloud_coords(DVec3::new(1.0, 0.0, 0.2), 512.0);
        assert!(s3 < s2 && s2 < s, "{s3} {s2} {s}");
        // Below the horizon the ray still meets the dome (no NaN).
        let (s4, t4) = cloud_coords(DVec3::new(0.3, 0.2, -1.0), 512.0);
        assert!(s4.is_finite() && t4.is_finite());
    }
}
