//! The reference blend: the formula of the [module doc](super), one texel at
//! a time, with nothing precomputed. Slow and plain on purpose; the fast path
//! is tested against it.

use super::{BlendError, BlendRequest, modulate_channel, validate, validate_texels};
use crate::format::Rgb565;
use crate::light::{IlluminationMap, LightSample, WIDENING};
use crate::texture::MipLevel;

/// Blends `request` into `dst` the slow, obvious way: output texel `(u, v)`
/// goes to `dst[v * stride + u]`.
///
/// Gives exactly the same texels as [`blend`](super::blend).
pub fn blend_reference(
    request: &BlendRequest<'_>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    let level = validate(request, dst.len(), stride)?;
    reference_from(request, level, dst, stride);
    Ok(())
}

/// [`blend_reference`] with the texture texels taken from `texels` in
/// place of `request.texture`'s level `request.mip` (not read), the slow
/// way: what [`blend_texels`](super::blend_texels) gives.
pub fn blend_texels_reference(
    request: &BlendRequest<'_>,
    texels: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
) -> Result<(), BlendError> {
    validate_texels(request, dst.len(), stride)?;
    reference_from(request, texels, dst, stride);
    Ok(())
}

/// The reference's loop over a validated request reading `level`.
fn reference_from(
    request: &BlendRequest<'_>,
    level: &MipLevel<Rgb565>,
    dst: &mut [Rgb565],
    stride: usize,
) {
    for v in 0..request.height {
        for u in 0..request.width {
            let texel = level.texel_wrapped(
                i64::from(request.u0) + i64::from(u),
                i64::from(request.v0) + i64::from(v),
            );
            let light = light_at(
                request.light,
                request.mip,
                i64::from(request.light_u0) + i64::from(u),
                i64::from(request.light_v0) + i64::from(v),
            );
            dst[v as usize * stride + u as usize] = Rgb565::from_channels(
                modulate_channel(texel.r5(), light[0], Rgb565::MAX_RB),
                modulate_channel(texel.g6(), light[1], Rgb565::MAX_G),
                modulate_channel(texel.b5(), light[2], Rgb565::MAX_RB),
            );
        }
    }
}

/// The light at texel `(s, t)` of level `mip`, measured from the map's
/// origin: red, green, blue with 14 fractional bits.
pub(crate) fn light_at(map: &IlluminationMap, mip: u32, s: i64, t: i64) -> [u16; 3] {
    let r = map.ratio_log2();
    if mip >= r {
        let p = mip - r;
        let y = widened(map, map.sample_clamped(s << p, t << p), 2 * r);
        return [y[0] as u16, y[1] as u16, y[2] as u16];
    }
    let k = r - mip;
    let size = 1i64 << k;
    let (i, fx) = (s >> k, s & (size - 1));
    let (j, fy) = (t >> k, t & (size - 1));
    let corners = [
        (i, j, (size - fx) * (size - fy)),
        (i + 1, j, fx * (size - fy)),
        (i, j + 1, (size - fx) * fy),
        (i + 1, j + 1, fx * fy),
    ];
    let mut sum = [0i64; 3];
    for (ci, cj, weight) in corners {
        let y = widened(map, map.sample_clamped(ci, cj), 2 * mip);
        for c in 0..3 {
            sum[c] += weight * y[c];
        }
    }
    sum.map(|x| x as u16)
}

/// A sample's channels, widened for the map's ratio and shifted up by `shift`.
fn widened(map: &IlluminationMap, s: LightSample, shift: u32) -> [i64; 3] {
    let t = &WIDENING[map.ratio_log2() as usize];
    [
        i64::from(t.rb[s.r5() as usize]) << shift,
        i64::from(t.g[s.g6() as usize]) << shift,
        i64::from(t.rb[s.b5() as usize]) << shift,
    ]
}
