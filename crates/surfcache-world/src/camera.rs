//! Camera paths: smooth, deterministic fly-throughs at walking speed.
//!
//! A path is one of two kinds, sampled the same way ([`CameraPath::sample`]):
//!
//! - a closed centripetal Catmull–Rom spline through waypoints (centripetal
//!   so that it never loops or cusps between unevenly spaced points),
//!   travelled at constant speed by an arc-length table, the view looking a
//!   fixed distance ahead along it ([`CameraPath::through`]; the built-in
//!   scene's path);
//! - a closed list of timed poses, interpolated linearly (position, yaw and
//!   pitch), the output of a map's tour through its playable space
//!   ([`crate::tour`]), which decides the timing: slower in bends, stops to
//!   turn in place.
//!
//! Conventions (Quake's): `z` is up; `yaw` is radians counter-clockwise from
//! `+x` in the `xy` plane; `pitch` is radians above the horizon.

use glam::Vec3;

use crate::entities::SpawnPoint;

/// How a path is travelled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathOptions {
    /// Speed along the path, world units per second.
    ///
    /// Default value: 200 (between Quake 3's walk and run, 320).
    pub speed: f32,
    /// Height of the eye above a spawn point's origin.
    ///
    /// Default value: 26 (Quake 3's view height above the player origin).
    pub eye_height: f32,
    /// How far ahead along the path the camera looks, world units.
    ///
    /// Default value: 96.
    pub look_ahead: f32,
    /// The largest pitch, radians either way.
    ///
    /// Default value: 0.5 (about 29°).
    pub max_pitch: f32,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions {
            speed: 200.0,
            eye_height: 26.0,
            look_ahead: 96.0,
            max_pitch: 0.5,
        }
    }
}

/// Where the camera is and where it looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    /// Eye position.
    pub position: Vec3,
    /// Radians counter-clockwise from `+x`.
    pub yaw: f32,
    /// Radians above the horizon.
    pub pitch: f32,
}

impl CameraPose {
    /// The unit view direction.
    pub fn forward(&self) -> Vec3 {
        Vec3::new(
            self.yaw.cos() * self.pitch.cos(),
            self.yaw.sin() * self.pitch.cos(),
            self.pitch.sin(),
        )
    }
}

const STEPS_PER_SEGMENT: usize = 64;

/// One timed pose of a keyed path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CameraKey {
    /// Seconds from the start of the lap; never decreases.
    pub time: f32,
    pub position: Vec3,
    /// Unwrapped along the lap (consecutive keys differ by less than π).
    pub yaw: f32,
    pub pitch: f32,
}

/// A closed camera path.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraPath {
    points: Vec<Vec3>,
    /// Cumulative arc length at each table entry (`STEPS_PER_SEGMENT` per
    /// segment, plus the end). Empty for a keyed path.
    table: Vec<f32>,
    options: PathOptions,
    /// The timed poses of a keyed path, the last at the lap's end (the
    /// first pose again); empty for a spline.
    keys: Vec<CameraKey>,
    /// Length of a keyed path's lap.
    keyed_length: f32,
}

impl CameraPath {
    /// A closed path through `waypoints` (at least two distinct ones; eye
    /// positions, used as they are). `None` if there are fewer.
    pub fn through(waypoints: &[Vec3], options: PathOptions) -> Option<CameraPath> {
        let mut points: Vec<Vec3> = Vec::with_capacity(waypoints.len());
        for &p in waypoints {
            if p.is_finite() && points.last().is_none_or(|q: &Vec3| q.distance(p) > 1e-3) {
                points.push(p);
            }
        }
        if points.len() > 2 && points[0].distance(*points.last().unwrap()) <= 1e-3 {
            points.pop();
        }
        if points.len() < 2 {
            return None;
        }
        let mut path = CameraPath {
            points,
            table: Vec::new(),
            options,
            keys: Vec::new(),
            keyed_length: 0.0,
        };
        let n = path.points.len();
        let mut table = Vec::with_capacity(n * STEPS_PER_SEGMENT + 1);
        let mut len = 0.0f32;
        let mut prev = path.point_at(0.0);
        table.push(0.0);
        for k in 1..=n * STEPS_PER_SEGMENT {
            let p = path.point_at(k as f32 / STEPS_PER_SEGMENT as f32);
            len += p.distance(prev);
            prev = p;
            table.push(len);
        }
        path.table = table;
        Some(path)
    }

    /// A path through the spawn points, at eye height, in a nearest-neighbour
    /// tour from the first one. `clear(a, b)` says whether the segment from
    /// `a` to `b` stays in open space; the tour prefers clear steps and takes
    /// the nearest one otherwise. `None` with fewer than two spawn points.
    pub fn from_spawn_points(
        spawns: &[SpawnPoint],
        options: PathOptions,
        clear: impl Fn(Vec3, Vec3) -> bool,
    ) -> Option<CameraPath> {
        let eyes: Vec<Vec3> = spawns
            .iter()
            .map(|s| Vec3::from(s.origin) + Vec3::Z * options.eye_height)
            .collect();
        if eyes.is_empty() {
            return None;
        }
        let mut left: Vec<usize> = (1..eyes.len()).collect();
        let mut order = vec![0usize];
        while !left.is_empty() {
            let here = eyes[*order.last().unwrap()];
            let by_distance = |&&a: &&usize, &&b: &&usize| {
                eyes[a].distance(here).total_cmp(&eyes[b].distance(here))
            };
            let pick = left
                .iter()
                .filter(|&&i| clear(here, eyes[i]))
                .min_by(by_distance)
                .or_else(|| left.iter().min_by(by_distance))
                .copied()
                .expect("non-empty");
            left.retain(|&i| i != pick);
            order.push(pick);
        }
        let waypoints: Vec<Vec3> = order.iter().map(|&i| eyes[i]).collect();
        Self::through(&waypoints, options)
    }

    /// A keyed path: `keys` cover one lap, the last being the first again
    /// at the lap's end; `corners` are reported as its waypoints.
    pub(crate) fn from_keys(keys: Vec<CameraKey>, corners: Vec<Vec3>, length: f32) -> CameraPath {
        debug_assert!(keys.len() >= 2 && keys.windows(2).all(|w| w[0].time <= w[1].time));
        CameraPath {
            points: corners,
            table: Vec::new(),
            options: PathOptions::default(),
            keys,
            keyed_length: length,
        }
    }

    /// The waypoints (a tour's: the corners of its route).
    pub fn waypoints(&self) -> &[Vec3] {
        &self.points
    }

    /// Length of one lap, world units.
    pub fn length(&self) -> f32 {
        if self.keys.is_empty() {
            *self.table.last().expect("table is never empty")
        } else {
            self.keyed_length
        }
    }

    /// Seconds for one lap.
    pub fn duration(&self) -> f32 {
        match self.keys.last() {
            None => self.length() / self.options.speed,
            Some(k) => k.time,
        }
    }

    /// The spline at parameter `s` (segment index + fraction), wrapping.
    fn point_at(&self, s: f32) -> Vec3 {
        let n = self.points.len();
        let s = s.rem_euclid(n as f32);
        let i = (s.floor() as usize).min(n - 1);
        let t = s - i as f32;
        let p = |k: isize| self.points[(i as isize + k).rem_euclid(n as isize) as usize];
        centripetal(p(-1), p(0), p(1), p(2), t)
    }

    /// The spline parameter at arc length `d` (wrapping).
    fn param_at(&self, d: f32) -> f32 {
        let len = self.length();
        let d = if len > 0.0 { d.rem_euclid(len) } else { 0.0 };
        let k = self
            .table
            .partition_point(|&x| x <= d)
            .clamp(1, self.table.len() - 1);
        let (a, b) = (self.table[k - 1], self.table[k]);
        let f = if b > a { (d - a) / (b - a) } else { 0.0 };
        ((k - 1) as f32 + f) / STEPS_PER_SEGMENT as f32
    }

    /// The pose `seconds` into the path (wrapping after a lap). Yaw is in
    /// `(-π, π]`.
    pub fn sample(&self, seconds: f32) -> CameraPose {
        if !self.keys.is_empty() {
            return self.sample_keys(seconds);
        }
        let d = seconds * self.options.speed;
        let position = self.point_at(self.param_at(d));
        let ahead = self.point_at(self.param_at(d + self.options.look_ahead));
        let dir = ahead - position;
        let flat = dir.truncate().length();
        let yaw = if flat > 1e-6 { dir.y.atan2(dir.x) } else { 0.0 };
        let pitch = dir
            .z
            .atan2(flat.max(1e-6))
            .clamp(-self.options.max_pitch, self.options.max_pitch);
        CameraPose {
            position,
            yaw,
            pitch,
        }
    }

    fn sample_keys(&self, seconds: f32) -> CameraPose {
        let keys = &self.keys;
        let lap = self.duration();
        let t = if lap > 0.0 && seconds.is_finite() {
            seconds.rem_euclid(lap)
        } else {
            0.0
        };
        let k = keys
            .partition_point(|key| key.time <= t)
            .clamp(1, keys.len() - 1);
        let (a, b) = (&keys[k - 1], &keys[k]);
        let f = if b.time > a.time {
            ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let yaw = a.yaw + (b.yaw - a.yaw) * f;
        let yaw = {
            let w = (yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
                - std::f32::consts::PI;
            if w <= -std::f32::consts::PI {
                w + std::f32::consts::TAU
            } else {
                w
            }
        };
        CameraPose {
            position: a.position.lerp(b.position, f),
            yaw,
            pitch: a.pitch + (b.pitch - a.pitch) * f,
        }
    }

    /// The lap as continuous pieces of polyline, for checking it against
    /// the map: a spline is one piece, its points every `1/64` of a segment;
    /// a keyed path is split where it cuts (two keys at one time, at two
    /// places), its points being the keys.
    pub fn pieces(&self) -> Vec<Vec<Vec3>> {
        if self.keys.is_empty() {
            let n = self.points.len() * STEPS_PER_SEGMENT;
            return vec![
                (0..=n)
                    .map(|k| self.point_at(k as f32 / STEPS_PER_SEGMENT as f32))
                    .collect(),
            ];
        }
        let mut out = vec![vec![self.keys[0].position]];
        for w in self.keys.windows(2) {
            if w[1].time <= w[0].time && w[1].position != w[0].position {
                out.push(Vec::new());
            }
            out.last_mut().expect("non-empty").push(w[1].position);
        }
        out
    }

    /// Poses for `frames` frames at `fps` frames per second from the start.
    pub fn frames(&self, fps: f32, frames: usize) -> Vec<CameraPose> {
        (0..frames).map(|f| self.sample(f as f32 / fps)).collect()
    }
}

/// Centripetal Catmull–Rom (α = ½) between `p1` and `p2`, Barry–Goldman form.
fn centripetal(p0: Vec3, p1: Vec3, p2: Vec3, p3: Vec3, t: f32) -> Vec3 {
    let knot = |a: Vec3, b: Vec3| a.distance(b).sqrt().max(1e-4);
    let t0 = 0.0;
    let t1 = t0 + knot(p0, p1);
    let t2 = t1 + knot(p1, p2);
    let t3 = t2 + knot(p2, p3);
    let t = t1 + (t2 - t1) * t;
    let lerp = |a: Vec3, b: Vec3, ta: f32, tb: f32| {
        a * ((tb - t) / (tb - ta)) + b * ((t - ta) / (tb - ta))
    };
    let a1 = lerp(p0, p1, t0, t1);
    let a2 = lerp(p1, p2, t1, t2);
    let a3 = lerp(p2, p3, t2, t3);
    let b1 = lerp(a1, a2, t0, t2);
    let b2 = lerp(a2, a3, t1, t3);
    lerp(b1, b2, t1, t2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_waypoints_at_constant_speed() {
        let pts = [
            Vec3::ZERO,
            Vec3::new(1000.0, 0.0, 0.0),
            Vec3::new(1000.0, 1000.0, 0.0),
            Vec3::new(0.0, 1000.0, 0.0),
        ];
        let path = CameraPath::through(&pts, PathOptions::default()).unwrap();
        assert!(path.length() > 3000.0 && path.length() < 4500.0);
        assert!(path.sample(0.0).position.distance(Vec3::ZERO) < 1e-3);
        // Constant speed: consecutive frames move about speed / fps.
        let f = path.frames(50.0, 200);
        for w in f.windows(2) {
            let step = w[0].position.distance(w[1].position);
            assert!((step - 4.0).abs() < 0.2, "{step}");
        }
        // Deterministic.
        assert_eq!(f, path.frames(50.0, 200));
        // Looks along the path: at the start, roughly toward +x.
        assert!(f[0].forward().x > 0.7);
    }

    #[test]
    fn spawn_tour_and_degenerate_input() {
        let s = |x: f32, y: f32| SpawnPoint {
            origin: [x, y, 0.0],
            angle: 0.0,
        };
        assert!(
            CameraPath::from_spawn_points(&[s(0.0, 0.0)], PathOptions::default(), |_, _| true)
                .is_none()
        );
        let p = CameraPath::from_spawn_points(
            &[s(0.0, 0.0), s(500.0, 0.0), s(100.0, 0.0)],
            PathOptions::default(),
            |_, _| true,
        )
        .unwrap();
        assert_eq!(p.waypoints()[1], Vec3::new(100.0, 0.0, 26.0));
        assert_eq!(p.sample(0.0).position.z, 26.0);
    }
}
