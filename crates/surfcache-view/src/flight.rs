//! Flying by hand: the keys, what they do, and the camera they move.
//!
//! The camera flies freely (no collision, as Quake's `noclip`): `W`/`S`
//! along the view, `A`/`D` sideways, `Space`/`C` straight up and down, at
//! the tour's 200 units a second, four times that with `Shift`. The mouse
//! turns the view while it is captured. Conventions are the world's: `z`
//! up, yaw counter-clockwise from `+x`, pitch above the horizon.

use surfcache_world::CameraPose;
use surfcache_world::glam::Vec3;
use winit::keyboard::KeyCode;

/// Units per second, as the tour (`PathOptions::default().speed`).
pub const SPEED: f32 = 200.0;
/// Speed factor while `Shift` is held.
pub const FAST: f32 = 4.0;
/// Radians per pixel of mouse motion.
pub const MOUSE: f32 = 0.0025;
/// The largest pitch either way, radians (just short of straight up).
pub const MAX_PITCH: f32 = 1.5;

/// A direction of flight held down by a key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Move {
    /// Along the view.
    Forward,
    /// Against the view.
    Back,
    /// To the left, level.
    Left,
    /// To the right, level.
    Right,
    /// Straight up.
    Up,
    /// Straight down.
    Down,
    /// Faster.
    Fast,
}

/// What a key does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// Held: fly.
    Move(Move),
    /// Toggle the autopilot (the tour of `surfcache run`).
    Autopilot,
    /// Toggle the HUD.
    Hud,
    /// Cycle the debugger: beside the view, full window, off.
    Debugger,
    /// Show or hide the key help.
    Help,
    /// Toggle the light the camera carries (`--dlight`, or
    /// [`CARRIED_LIGHT`] without one).
    Light,
    /// Release the mouse.
    Release,
    /// Quit.
    Quit,
}

/// The key bound to a physical key (by position, so WASD is where it is on
/// any keyboard layout).
pub fn key(code: KeyCode) -> Option<Key> {
    use KeyCode as K;
    Some(match code {
        K::KeyW | K::ArrowUp => Key::Move(Move::Forward),
        K::KeyS | K::ArrowDown => Key::Move(Move::Back),
        K::KeyA | K::ArrowLeft => Key::Move(Move::Left),
        K::KeyD | K::ArrowRight => Key::Move(Move::Right),
        K::Space => Key::Move(Move::Up),
        K::KeyC => Key::Move(Move::Down),
        K::ShiftLeft | K::ShiftRight => Key::Move(Move::Fast),
        K::KeyP => Key::Autopilot,
        K::F1 => Key::Hud,
        K::Tab => Key::Debugger,
        K::KeyH => Key::Help,
        K::KeyL => Key::Light,
        K::Escape => Key::Release,
        K::KeyQ => Key::Quit,
        _ => return None,
    })
}

/// The light `L` turns on where `--dlight` gave none: warm white, 300
/// world units across (a player's height is 56).
pub const CARRIED_LIGHT: surfcache_render::DynamicLight = surfcache_render::DynamicLight {
    color: [255.0, 220.0, 180.0],
    radius: 300.0,
};

/// The key help: what to press, what it does. Shown at start and by `H`,
/// and printed by the README; [`key`] is the binding it describes.
pub const HELP: &[(&str, &str)] = &[
    ("W A S D, arrows", "fly"),
    ("mouse", "look (click to capture, Esc releases)"),
    ("Shift", "faster"),
    ("Space / C", "up / down"),
    ("P", "autopilot: the tour of `run`"),
    ("F1", "HUD"),
    ("L", "the light the camera carries, on and off"),
    ("Tab", "debugger: beside, full window, off"),
    ("click a surface", "in the debugger: key, size, mip, age"),
    ("H", "this help"),
    ("Q", "quit"),
];

/// The directions held down.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Held {
    bits: u8,
}

impl Held {
    fn bit(m: Move) -> u8 {
        1 << m as u8
    }

    /// Presses or releases `m`.
    pub fn set(&mut self, m: Move, down: bool) {
        if down {
            self.bits |= Self::bit(m);
        } else {
            self.bits &= !Self::bit(m);
        }
    }

    /// Whether `m` is held.
    pub fn has(&self, m: Move) -> bool {
        self.bits & Self::bit(m) != 0
    }

    /// Whether a direction (not only `Shift`) is held.
    pub fn moving(&self) -> bool {
        self.bits & !Self::bit(Move::Fast) != 0
    }

    /// Releases everything (the window lost the focus).
    pub fn clear(&mut self) {
        self.bits = 0;
    }
}

/// The camera's pose `dt` seconds of flight later with `held` down.
pub fn fly(pose: CameraPose, held: Held, dt: f32) -> CameraPose {
    let axis = |plus: Move, minus: Move| f32::from(held.has(plus)) - f32::from(held.has(minus));
    let (sy, cy) = pose.yaw.sin_cos();
    let forward = pose.forward();
    let right = Vec3::new(sy, -cy, 0.0);
    let dir = forward * axis(Move::Forward, Move::Back)
        + right * axis(Move::Right, Move::Left)
        + Vec3::Z * axis(Move::Up, Move::Down);
    let speed = if held.has(Move::Fast) {
        SPEED * FAST
    } else {
        SPEED
    };
    CameraPose {
        position: pose.position + dir.normalize_or_zero() * speed * dt.max(0.0),
        ..pose
    }
}

/// The pose turned by a mouse motion of `(dx, dy)` pixels (right and down
/// are positive): right turns right, down looks down.
pub fn look(pose: CameraPose, dx: f64, dy: f64) -> CameraPose {
    let yaw = (pose.yaw - dx as f32 * MOUSE).rem_euclid(std::f32::consts::TAU);
    let pitch = (pose.pitch - dy as f32 * MOUSE).clamp(-MAX_PITCH, MAX_PITCH);
    CameraPose { yaw, pitch, ..pose }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(yaw: f32) -> CameraPose {
        CameraPose {
            position: Vec3::ZERO,
            yaw,
            pitch: 0.0,
        }
    }

    fn held(ms: &[Move]) -> Held {
        let mut h = Held::default();
        for &m in ms {
            h.set(m, true);
        }
        h
    }

    #[test]
    fn keys_fly_where_the_view_points() {
        let p = fly(pose(0.0), held(&[Move::Forward]), 0.5);
        assert!((p.position - Vec3::new(100.0, 0.0, 0.0)).length() < 1e-3);
        // Facing +y, the right hand is +x.
        let p = fly(pose(std::f32::consts::FRAC_PI_2), held(&[Move::Right]), 1.0);
        assert!(
            (p.position - Vec3::new(200.0, 0.0, 0.0)).length() < 1e-2,
            "{p:?}"
        );
        let p = fly(pose(1.0), held(&[Move::Up, Move::Fast]), 1.0);
        assert!((p.position - Vec3::new(0.0, 0.0, 800.0)).length() < 1e-2);
        // Opposite keys cancel; diagonals are not faster.
        assert_eq!(
            fly(pose(0.0), held(&[Move::Left, Move::Right]), 1.0).position,
            Vec3::ZERO
        );
        let d = fly(pose(0.0), held(&[Move::Forward, Move::Left]), 1.0).position;
        assert!((d.length() - SPEED).abs() < 1e-3);
    }

    #[test]
    fn held_keys_come_and_go() {
        let mut h = held(&[Move::Fast]);
        assert!(!h.moving());
        h.set(Move::Down, true);
        assert!(h.moving() && h.has(Move::Down));
        h.set(Move::Down, false);
        assert!(!h.has(Move::Down) && h.has(Move::Fast));
        h.clear();
        assert_eq!(h, Held::default());
    }

    #[test]
    fn the_mouse_turns_and_pitch_stops_short_of_vertical() {
        let p = look(pose(0.0), 100.0, 0.0);
        assert!(
            (p.yaw - (std::f32::consts::TAU - 0.25)).abs() < 1e-4,
            "turned right"
        );
        let p = look(pose(0.0), 0.0, 1e6);
        assert_eq!(p.pitch, -MAX_PITCH);
        assert_eq!(look(pose(0.0), 0.0, -1e6).pitch, MAX_PITCH);
    }

    #[test]
    fn every_binding_is_in_the_help() {
        use KeyCode as K;
        let bound = [
            K::KeyW,
            K::KeyA,
            K::KeyS,
            K::KeyD,
            K::ArrowUp,
            K::Space,
            K::KeyC,
            K::ShiftLeft,
            K::KeyP,
            K::F1,
            K::Tab,
            K::KeyH,
            K::KeyL,
            K::Escape,
            K::KeyQ,
        ];
        let help: String = HELP.iter().map(|(k, d)| format!("{k} {d} ")).collect();
        for code in bound {
            let name = match code {
                K::KeyW => "W",
                K::KeyA => "A",
                K::KeyS => "S",
                K::KeyD => "D",
                K::ArrowUp => "arrows",
                K::Space => "Space",
                K::KeyC => "C",
                K::ShiftLeft => "Shift",
                K::KeyP => "P",
                K::F1 => "F1",
                K::Tab => "Tab",
                K::KeyH => "H",
                K::KeyL => "L",
                K::Escape => "Esc",
                K::KeyQ => "Q",
                _ => unreachable!(),
            };
            assert!(key(code).is_some(), "{code:?} is bound");
            assert!(help.contains(name), "{name} is in the help");
        }
        assert_eq!(key(K::KeyZ), None);
    }
}
