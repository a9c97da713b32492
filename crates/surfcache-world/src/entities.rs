//! The entity lump: `{ "key" "value" … }` blocks of text.
//!
//! Only what scenes need is pulled out: spawn points (where players start,
//! hence where camera paths go) and point lights. The parser never fails:
//! text that is not a well-formed block is skipped, since the entity lump
//! does not affect what is drawn.

use glam::Vec3;
use serde::Serialize;

/// One entity: its key/value pairs in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Entity {
    /// Pairs as written (keys may repeat; the first wins in [`Entity::get`]).
    pub pairs: Vec<(String, String)>,
}

impl Entity {
    /// The first value of `key`.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.pairs
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }

    /// The entity's class name (`""` if none).
    pub fn classname(&self) -> &str {
        self.get("classname").unwrap_or("")
    }

    /// `origin` parsed as three numbers.
    pub fn origin(&self) -> Option<Vec3> {
        parse_vec3(self.get("origin")?)
    }
}

/// A place where a player may start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpawnPoint {
    /// Position (the player's origin, 24 units above the feet in Quake 3).
    pub origin: [f32; 3],
    /// Facing, degrees counter-clockwise from +x.
    pub angle: f32,
}

/// A point light as the map's `light` entities describe it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position.
    pub origin: Vec3,
    /// Intensity (`light` key; 300 when absent).
    pub intensity: f32,
    /// Colour (`_color`; white when absent), channels 0..=1.
    pub color: Vec3,
}

/// Class names that mark a spawn point.
pub const SPAWN_CLASSES: [&str; 6] = [
    "info_player_deathmatch",
    "info_player_start",
    "team_ctf_redspawn",
    "team_ctf_bluespawn",
    "team_ctf_redplayer",
    "team_ctf_blueplayer",
];

fn parse_vec3(s: &str) -> Option<Vec3> {
    let mut it = s.split_ascii_whitespace().map(|t| t.parse::<f32>().ok());
    let v = Vec3::new(it.next()??, it.next()??, it.next()??);
    v.is_finite().then_some(v)
}

/// Splits entity text into entities.
pub fn parse_entities(text: &str) -> Vec<Entity> {
    let mut out = Vec::new();
    let mut tokens = Tokens {
        s: text.as_bytes(),
        pos: 0,
    };
    let mut current: Option<Entity> = None;
    let mut key: Option<String> = None;
    while let Some(tok) = tokens.next() {
        match (tok, current.as_mut()) {
            (Tok::Open, _) => {
                current = Some(Entity::default());
                key = None;
            }
            (Tok::Close, Some(_)) => {
                out.extend(current.take());
            }
            (Tok::Str(s), Some(e)) => match key.take() {
                None => key = Some(s),
                Some(k) => e.pairs.push((k, s)),
            },
            _ => {}
        }
    }
    out
}

/// The spawn points of a list of entities, in file order.
pub fn spawn_points(entities: &[Entity]) -> Vec<SpawnPoint> {
    entities
        .iter()
        .filter(|e| {
            SPAWN_CLASSES
                .iter()
                .any(|c| e.classname().eq_ignore_ascii_case(c))
        })
        .filter_map(|e| {
            let o = e.origin()?;
            let angle = e
                .get("angle")
                .and_then(|a| a.trim().parse().ok())
                .unwrap_or(0.0f32);
            Some(SpawnPoint {
                origin: o.to_array(),
                angle: if angle.is_finite() { angle } else { 0.0 },
            })
        })
        .collect()
}

/// The other places a map names for players and cameras, in file order:
/// `info_player_intermission` and any other `info_player_*`, other
/// intermission points (`*_intermission`), `team_*` entities (spawn points
/// of other modes, flags and bases) and any other class with `spawn` in its
/// name, with an origin, leaving out the [`SPAWN_CLASSES`]. A tour stops there when a map has
/// fewer than two spawn points (a map made for another mode).
pub fn waypoints(entities: &[Entity]) -> Vec<SpawnPoint> {
    entities
        .iter()
        .filter(|e| {
            let c = e.classname().to_ascii_lowercase();
            (c.starts_with("info_player_")
                || c.starts_with("team_")
                || c.ends_with("_intermission")
                || c.contains("spawn"))
                && !SPAWN_CLASSES.contains(&c.as_str())
        })
        .filter_map(|e| {
            Some(SpawnPoint {
                origin: e.origin()?.to_array(),
                angle: 0.0,
            })
        })
        .collect()
}

/// The point lights of a list of entities.
pub fn point_lights(entities: &[Entity]) -> Vec<PointLight> {
    entities
        .iter()
        .filter(|e| e.classname().eq_ignore_ascii_case("light"))
        .filter_map(|e| {
            Some(PointLight {
                origin: e.origin()?,
                intensity: e
                    .get("light")
                    .and_then(|v| v.trim().parse().ok())
                    .unwrap_or(300.0),
                color: e.get("_color").and_then(parse_vec3).unwrap_or(Vec3::ONE),
            })
        })
        .collect()
}

enum Tok {
    Open,
    Close,
    Str(String),
}

struct Tokens<'a> {
    s: &'a [u8],
    pos: usize,
}

impl Tokens<'_> {
    fn next(&mut self) -> Option<Tok> {
        let s = self.s;
        while self.pos < s.len() {
            match s[self.pos] {
                b'{' => {
                    self.pos += 1;
                    return Some(Tok::Open);
                }
                b'}' => {
                    self.pos += 1;
                    return Some(Tok::Close);
                }
                b'"' => {
                    let start = self.pos + 1;
                    let end = s[start..]
                        .iter()
                        .position(|&c| c == b'"')
                        .map_or(s.len(), |p| start + p);
                    self.pos = (end + 1).min(s.len());
                    return Some(Tok::Str(
                        String::from_utf8_lossy(&s[start..end]).into_owned(),
                    ));
                }
                _ => self.pos += 1,
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spawn_points_and_lights() {
        let text = r#"{ "classname" "worldspawn" }
{ "classname" "info_player_deathmatch" "origin" "10 20 30" "angle" "90" }
{ "classname" "light" "origin" "0 0 64" "light" "200" "_color" "1 0.5 0" }
{ "origin" "1 2" "classname" "info_player_start" }"#;
        let e = parse_entities(text);
        assert_eq!(e.len(), 4);
        let s = spawn_points(&e);
        assert_eq!(
            s,
            vec![SpawnPoint {
                origin: [10.0, 20.0, 30.0],
                angle: 90.0
            }]
        );
        let l = point_lights(&e);
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].intensity, 200.0);
        assert_eq!(l[0].color, Vec3::new(1.0, 0.5, 0.0));
    }

    #[test]
    fn waypoints_are_the_other_named_places() {
        let e = parse_entities(
            r#"{ "classname" "info_player_deathmatch" "origin" "1 1 1" }
{ "classname" "info_player_intermission" "origin" "2 2 2" }
{ "classname" "team_CTF_redflag" "origin" "3 3 3" }
{ "classname" "info_alien_intermission" "origin" "4 4 4" }
{ "classname" "team_human_spawn" "origin" "5 5 5" }
{ "classname" "weapon_rocketlauncher" "origin" "6 6 6" }
{ "classname" "info_player_start" }"#,
        );
        let w: Vec<f32> = waypoints(&e).iter().map(|p| p.origin[0]).collect();
        assert_eq!(w, [2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn garbage_is_skipped() {
        assert!(parse_entities("}}} \"a\" { \"unterminated").is_empty());
    }
}
