//! A cache that fits the frame: its size from the frame's pixels and the
//! scene's density, as Quake sized its surface cache from the screen.
//!
//! A frame's surfaces at exact mip levels hold a few texels per pixel: the
//! level is chosen so that every visible pixel gets at least one texel along
//! each side (less than two, except where a texture runs out of levels), and
//! a piece's surface is the whole piece, of which the frame may show only a
//! part. The scene decides how many: the measured *density* `d`, texels of
//! the working set per pixel of the frame ([`crate::WorkingSet`]). The cache
//! holds
//!
//! ```text
//! texels = max(FLOOR_TEXELS, HEADROOM · d · width · height)
//! bytes  = 2 · texels            (16-bit texels)
//! ```
//!
//! — bytes proportional to pixels, with a floor, the constant of
//! proportionality measured on the scene rather than fitted once. `HEADROOM`
//! pays for what a cache of exactly one frame's surfaces lacks: the waste
//! above surfaces in pages taller than they are, the free ends of pages,
//! pages of one height class while another runs short, and the surfaces of
//! the frames just before, which the next turn of the camera asks for again.
//!
//! [`measure_density`] takes `d` as the largest density of frames sampled
//! along a camera path (a working set costs an id pass, no blending);
//! [`auto_cache_bytes`] is the formula. What the rule gives, and the rejects
//! it leaves, are measured in `BENCHMARKS.md` ("A cache that fits the frame").

use crate::camera::Camera;
use crate::renderer::{RenderError, Renderer};

/// Cache texels per working-set texel.
pub const HEADROOM: f64 = 4.0;

/// The smallest cache, in texels: 1 MiB of 16-bit texels (Quake's floor was
/// the cache of a 320×240 screen).
pub const FLOOR_TEXELS: u64 = 1 << 19;

/// The cache size, in bytes of 16-bit texels, for frames of `width × height`
/// of a scene whose frames hold `density` texels per pixel (formula in the
/// [module doc](self)). A density that is not a positive number counts as 0
/// (the floor).
pub fn auto_cache_bytes(width: u32, height: u32, density: f64) -> usize {
    let density = if density.is_finite() && density > 0.0 {
        density
    } else {
        0.0
    };
    let pixels = f64::from(width) * f64::from(height);
    let texels = ((HEADROOM * density * pixels).ceil() as u64).max(FLOOR_TEXELS);
    // Whole rows of 256 texels.
    let texels = texels.div_ceil(256) * 256;
    usize::try_from(texels * 2).unwrap_or(usize::MAX)
}

/// The density of a scene along a path: the largest texels per pixel among
/// the working sets of `cameras` (0 for none). Each costs a visibility pass.
pub fn measure_density<'c>(
    renderer: &mut Renderer<'_>,
    cameras: impl IntoIterator<Item = &'c Camera>,
) -> Result<f64, RenderError> {
    let mut density: f64 = 0.0;
    for camera in cameras {
        density = density.max(renderer.working_set(camera)?.texels_per_pixel());
    }
    Ok(density)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_grow_with_pixels_above_the_floor() {
        let floor = (FLOOR_TEXELS * 2) as usize;
        assert_eq!(auto_cache_bytes(320, 240, 0.0), floor);
        assert_eq!(auto_cache_bytes(320, 240, f64::NAN), floor);
        assert_eq!(auto_cache_bytes(64, 64, 3.0), floor);
        // 640×480 at 3 texels a pixel: HEADROOM · 3 · 307 200 texels in
        // whole rows, 2 bytes each.
        let texels = (HEADROOM * 3.0 * 307_200.0).ceil() as usize;
        assert_eq!(auto_cache_bytes(640, 480, 3.0), texels.div_ceil(256) * 512);
        let hd = auto_cache_bytes(1920, 1080, 3.0);
        assert_eq!(hd, auto_cache_bytes(640, 480, 3.0) * 27 / 4);
        assert_eq!(hd % 512, 0, "whole rows");
    }
}
