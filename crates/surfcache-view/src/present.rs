//! The renderer's pixels into the window's.
//!
//! The renderer writes the window's `0x00RRGGBB` pixels itself
//! ([`surfcache_render::Renderer::render_into`] with `u32`: each texel
//! through a table of all 65 536 colours as the texturing pass samples it,
//! exactly the colours `surfcache run` writes to its PNG files, which is
//! what lets a screenshot be compared with `run`'s frame pixel for pixel).
//! With the debugger hidden it renders straight into the window's buffer;
//! beside the debugger the 3D view is narrower than the window, and its
//! frame is copied in here, row by row.

/// Writes the `frame_width`-pixel-wide `frame` into the top-left corner of
/// `dst`, a buffer `dst_width` pixels wide (at least the frame's width)
/// and tall enough for the frame's rows; columns and rows of `dst` beyond
/// the frame are left as they are.
pub fn copy_frame(frame: &[u32], frame_width: usize, dst: &mut [u32], dst_width: usize) {
    if frame_width == 0 || dst_width < frame_width {
        return;
    }
    for (d, s) in dst.chunks_mut(dst_width).zip(frame.chunks(frame_width)) {
        d[..frame_width].copy_from_slice(s);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copy_fills_the_corner_only() {
        let frame: Vec<u32> = (0..6).map(|i| i * 4099).collect();
        let mut dst = vec![7u32; 5 * 3];
        copy_frame(&frame, 3, &mut dst, 5);
        for y in 0..3 {
            for x in 0..5 {
                let want = if x < 3 && y < 2 { frame[y * 3 + x] } else { 7 };
                assert_eq!(dst[y * 5 + x], want, "({x}, {y})");
            }
        }
    }
}
