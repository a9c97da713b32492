//! Choosing the mip level of a polygon.
//!
//! The article picks "an exact mip map level choice based upon the distance of
//! a surface to the view, the texel density of that surface, the resolution,
//! aspect ratio, the field of view". This is that choice as a pure function.
//!
//! # Formula
//!
//! At depth `z` along the view axis, a screen `W` pixels wide with a
//! horizontal field of view `fov` spans `2 · z · tan(fov / 2)` world units, so
//! one pixel is `2 · z · tan(fov / 2) / W` units wide and
//! `(2 · z · tan(fov / 2) / W) / aspect` units tall (`aspect` = pixel width /
//! pixel height). With `density` texels per world unit, a pixel covers
//!
//! ```text
//! ratio = density · 2 · z · tan(fov / 2) / W · max(1, 1 / aspect)
//! ```
//!
//! texels along its longer side, and the level is
//! `floor(log2(ratio) + bias)`, clamped to `0..levels`.
//!
//! Use the depth of the polygon's nearest point: the level then holds at
//! least one texel per pixel everywhere on the polygon.
//!
//! # The perspective curve
//!
//! `ratio` grows linearly with `z`, so the level goes up by one each time the
//! distance doubles: the switch from level `m` to `m + 1` happens at
//! `z_m = z_0 · 2^m`. Few polygons, the nearest, keep level 0, and most of the
//! scene falls quickly to coarse levels, which is what keeps the cache small.

/// What [`select_mip`] needs to know about a polygon and the view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipParams {
    /// Depth of the polygon's nearest point along the view axis, world units.
    pub distance: f32,
    /// Texels (at mip 0) per world unit on the polygon.
    pub texel_density: f32,
    /// Screen width in pixels.
    pub screen_width: u32,
    /// Horizontal field of view, radians.
    pub fov_x: f32,
    /// Pixel width divided by pixel height (1.0 for square pixels).
    pub pixel_aspect: f32,
    /// How many mip levels the texture has (the level is at most this − 1).
    pub levels: u32,
    /// Added to `log2(ratio)` before flooring: positive is blurrier (and
    /// cheaper to cache), negative sharper. Default value: 0.0.
    pub bias: f32,
}

/// The result of [`select_mip`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipChoice {
    /// Texels at mip 0 covered by one pixel along its longer side (0.0 when
    /// the input could not give a meaningful ratio).
    pub texels_per_pixel: f32,
    /// The chosen level, `0..levels` (0 when `levels` is 0).
    pub level: u32,
}

/// Chooses the mip level (formula in the [module doc](self)).
///
/// Never panics. Inputs that give no meaningful ratio (a distance or density
/// that is zero, negative or not finite, a zero screen width, a field of view
/// outside `(0, π)`, a non-positive aspect) give level 0: the polygon is then
/// drawn at full detail rather than dropped.
pub fn select_mip(p: &MipParams) -> MipChoice {
    let level0 = MipChoice {
        texels_per_pixel: 0.0,
        level: 0,
    };
    let valid = p.distance.is_finite()
        && p.distance > 0.0
        && p.texel_density.is_finite()
        && p.texel_density > 0.0
        && p.screen_width > 0
        && p.fov_x > 0.0
        && p.fov_x < core::f32::consts::PI
        && p.pixel_aspect.is_finite()
        && p.pixel_aspect > 0.0;
    if !valid {
        return level0;
    }
    let pixel_world = 2.0 * p.distance * (p.fov_x * 0.5).tan() / p.screen_width as f32;
    let ratio = p.texel_density * pixel_world * (1.0 / p.pixel_aspect).max(1.0);
    if !ratio.is_finite() || ratio <= 0.0 {
        return level0;
    }
    let bias = if p.bias.is_finite() { p.bias } else { 0.0 };
    let l = (ratio.log2() + bias).floor();
    let max = p.levels.saturating_sub(1);
    let level = if l <= 0.0 {
        0
    } else if l >= max as f32 {
        max
    } else {
        l as u32
    };
    MipChoice {
        texels_per_pixel: ratio,
        level,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(distance: f32) -> MipParams {
        MipParams {
            distance,
            texel_density: 2.0,
            screen_width: 640,
            fov_x: core::f32::consts::FRAC_PI_2,
            pixel_aspect: 1.0,
            levels: 9,
            bias: 0.0,
        }
    }

    #[test]
    fn level_doubles_with_distance() {
        // 90° fov, 640 px: a pixel is z / 320 units; density 2: ratio = z / 160.
        let c = select_mip(&params(160.0));
        assert!((c.texels_per_pixel - 1.0).abs() < 1e-5);
        assert_eq!(c.level, 0);
        assert_eq!(select_mip(&params(330.0)).level, 1);
        assert_eq!(select_mip(&params(650.0)).level, 2);
        assert_eq!(select_mip(&params(1300.0)).level, 3);
        assert_eq!(select_mip(&params(50.0)).level, 0);
        assert_eq!(select_mip(&params(1.0e9)).level, 8);
    }

    #[test]
    fn aspect_and_bias() {
        let mut p = params(330.0);
        p.pixel_aspect = 0.5; // pixels twice as tall as wide
        assert_eq!(select_mip(&p).level, 2);
        let mut p = params(330.0);
        p.bias = -1.0;
        assert_eq!(select_mip(&p).level, 0);
    }

    #[test]
    fn bad_input_gives_level_zero() {
        for d in [0.0, -5.0, f32::NAN, f32::INFINITY] {
            assert_eq!(select_mip(&params(d)).level, 0);
        }
        let mut p = params(1000.0);
        p.fov_x = 4.0;
        assert_eq!(select_mip(&p).level, 0);
        let mut p = params(1000.0);
        p.levels = 0;
        assert_eq!(select_mip(&p).level, 0);
        let mut p = params(1000.0);
        p.bias = f32::NAN;
        assert_eq!(select_mip(&p).level, 2);
    }
}
