//! The camera: where the eye is, where it looks, and how view space maps to
//! pixels.
//!
//! Conventions are Quake's, as in `surfcache_world::camera`: `z` is up, `yaw`
//! is counter-clockwise from `+x`, `pitch` is above the horizon. View space
//! has `x` to the right, `y` up and `z` forward (the depth).
//!
//! A view-space point `(x, y, z)` lands on pixel
//!
//! ```text
//! sx = W/2 + fx · x / z        fx = (W/2) / tan(fov_x / 2)
//! sy = H/2 − fy · y / z        fy = fx · pixel_aspect
//! ```
//!
//! with pixel `(i, j)` covering `[i, i+1) × [j, j+1)` and sampled at its
//! centre. `pixel_aspect` is pixel width over pixel height: pixels twice as
//! tall as wide (0.5) show the same vertical angle with half the rows.

use std::fmt;

use surfcache_world::CameraPose;
use surfcache_world::glam::{DVec3, Vec3};

/// The largest frame side accepted.
pub const MAX_SIZE: u32 = 8192;

/// Distance of the near clipping plane, world units (Quake units: a player's
/// eye is 26 above its origin, so nothing is ever this close).
pub const NEAR: f32 = 1.0;

/// A camera: pose, field of view and resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, world units.
    pub position: Vec3,
    /// Radians counter-clockwise from `+x`.
    pub yaw: f32,
    /// Radians above the horizon.
    pub pitch: f32,
    /// Horizontal field of view, radians, in `(0, π)`. Default value: 90°.
    pub fov_x: f32,
    /// Frame width in pixels, `1..=8192`.
    pub width: u32,
    /// Frame height in pixels, `1..=8192`.
    pub height: u32,
    /// Pixel width over pixel height, positive. Default value: 1.0.
    pub pixel_aspect: f32,
}

/// Why a camera cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraError(String);

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CameraError {}

impl Camera {
    /// A camera at `pose` with a 90° horizontal field of view and square
    /// pixels.
    pub fn new(pose: CameraPose, width: u32, height: u32) -> Camera {
        Camera {
            position: pose.position,
            yaw: pose.yaw,
            pitch: pose.pitch,
            fov_x: std::f32::consts::FRAC_PI_2,
            width,
            height,
            pixel_aspect: 1.0,
        }
    }

    /// Checks every field; the renderer calls this before drawing.
    pub fn validate(&self) -> Result<(), CameraError> {
        if !(1..=MAX_SIZE).contains(&self.width) || !(1..=MAX_SIZE).contains(&self.height) {
            return Err(CameraError(format!(
                "frame size {}x{} is outside 1x1..={MAX_SIZE}x{MAX_SIZE}",
                self.width, self.height
            )));
        }
        if !(self.fov_x.is_finite() && self.fov_x > 0.0 && self.fov_x < 3.1) {
            return Err(CameraError(format!(
                "field of view {} rad is outside (0, 3.1)",
                self.fov_x
            )));
        }
        if !(self.pixel_aspect.is_finite() && (0.05..=20.0).contains(&self.pixel_aspect)) {
            return Err(CameraError(format!(
                "pixel aspect {} is outside 0.05..=20",
                self.pixel_aspect
            )));
        }
        if !(self.position.is_finite() && self.yaw.is_finite() && self.pitch.is_finite()) {
            return Err(CameraError("camera pose is not finite".into()));
        }
        Ok(())
    }

    /// The view transform and projection constants (call [`Camera::validate`]
    /// first).
    pub fn view(&self) -> View {
        let (sy, cy) = f64::from(self.yaw).sin_cos();
        let (sp, cp) = f64::from(self.pitch).sin_cos();
        let forward = DVec3::new(cy * cp, sy * cp, sp);
        let right = DVec3::new(sy, -cy, 0.0);
        let up = right.cross(forward);
        let half_w = f64::from(self.width) * 0.5;
        let half_h = f64::from(self.height) * 0.5;
        let fx = half_w / (f64::from(self.fov_x) * 0.5).tan();
        let fy = fx * f64::from(self.pixel_aspect);
        View {
            eye: self.position.as_dvec3(),
            right,
            up,
            forward,
            fx,
            fy,
            cx: half_w,
            cy: half_h,
            // One pixel of guard band: clipping never loses an edge pixel to
            // rounding; the rasterizer clamps to the frame.
            tan_x: (half_w + 1.0) / fx,
            tan_y: (half_h + 1.0) / fy,
            width: self.width,
            height: self.height,
        }
    }
}

/// The view transform of a frame, in `f64` for the per-piece setup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye position.
    pub eye: DVec3,
    /// View `+x` in world space.
    pub right: DVec3,
    /// View `+y` in world space.
    pub up: DVec3,
    /// View `+z` (the depth axis) in world space.
    pub forward: DVec3,
    /// Horizontal focal length in pixels.
    pub fx: f64,
    /// Vertical focal length in pixels.
    pub fy: f64,
    /// Screen centre, pixels.
    pub cx: f64,
    /// Screen centre, pixels.
    pub cy: f64,
    /// Half-width of the clipping frustum at depth 1.
    pub tan_x: f64,
    /// Half-height of the clipping frustum at depth 1.
    pub tan_y: f64,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
}

impl View {
    /// A world point in view space.
    #[inline]
    pub fn to_view(&self, p: DVec3) -> DVec3 {
        let d = p - self.eye;
        DVec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// A world direction (or gradient) in view space.
    #[inline]
    pub fn dir_to_view(&self, d: DVec3) -> DVec3 {
        DVec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// The pixel a view-space point with `z > 0` lands on (continuous).
    #[inline]
    pub fn project(&self, v: DVec3) -> (f64, f64) {
        (self.cx + self.fx * v.x / v.z, self.cy - self.fy * v.y / v.z)
    }

    /// Coefficients `(a, b, c)` of `a·sx + b·sy + c`, the screen-linear form
    /// of `g · (x/z, y/z, 1)` for a view-space vector `g`: what `g · V / z`
    /// is at pixel `(sx, sy)` for any point `V` on the ray through it.
    #[inline]
    pub fn screen_linear(&self, g: DVec3) -> [f64; 3] {
        [
            g.x / self.fx,
            -g.y / self.fy,
            g.z - g.x * self.cx / self.fx + g.y * self.cy / self.fy,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(yaw: f32, pitch: f32) -> Camera {
        Camera::new(
            CameraPose {
                position: Vec3::new(10.0, 20.0, 30.0),
                yaw,
                pitch,
            },
            640,
            480,
        )
    }

    #[test]
    fn forward_point_lands_in_the_centre() {
        let c = camera(0.7, 0.2);
        let v = c.view();
        let p = v.eye + v.forward * 100.0;
        let (sx, sy) = v.project(v.to_view(p));
        assert!((sx - 320.0).abs() < 1e-9 && (sy - 240.0).abs() < 1e-9);
        // Up is up, right is right.
        let (_, sy) = v.project(v.to_view(p + DVec3::Z * 10.0));
        assert!(sy < 240.0);
        let c = camera(0.0, 0.0);
        let v = c.view();
        // Looking along +x, -y is to the right.
        let (sx, _) = v.project(v.to_view(v.eye + DVec3::new(100.0, -10.0, 0.0)));
        assert!(sx > 320.0);
    }

    #[test]
    fn fov_edge_lands_on_the_frame_edge() {
        let v = camera(0.0, 0.0).view();
        // 90°: at depth 100 the right edge is 100 to the right.
        let (sx, _) = v.project(DVec3::new(100.0, 0.0, 100.0));
        assert!((sx - 640.0).abs() < 1e-4);
    }

    #[test]
    fn screen_linear_matches_projection() {
        let v = camera(1.1, -0.3).view();
        let g = DVec3::new(0.3, -0.7, 2.0);
        let p = DVec3::new(37.0, -12.0, 80.0);
        let (sx, sy) = v.project(p);
        let [a, b, c] = v.screen_linear(g);
        let want = g.dot(p) / p.z;
        assert!((a * sx + b * sy + c - want).abs() < 1e-9);
    }

    #[test]
    fn bad_cameras_are_errors() {
        let mut c = camera(0.0, 0.0);
        c.width = 0;
        assert!(c.validate().is_err());
        let mut c = camera(0.0, 0.0);
        c.fov_x = f32::NAN;
        assert!(c.validate().is_err());
        let mut c = camera(0.0, 0.0);
        c.position.x = f32::INFINITY;
        assert!(c.validate().is_err());
        assert!(camera(0.0, 0.0).validate().is_ok());
    }
}
