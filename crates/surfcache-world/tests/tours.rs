//! The default tour of every map of OpenArena's `pak1-maps.pk3` stays in
//! empty space, visits at least 6 spawn points (or all) and turns at a
//! bounded rate.
//!
//! The check is independent of the planner's collision code: it reads the
//! brushes and the BSP tree straight from the file and tests points along
//! the whole lap, one unit apart, against every solid brush's planes and
//! against the tree's leafs (a leaf with no cluster is outside the map).
//! Only the map file is read (no textures), once per map.
//!
//! Skipped with a message where the data is absent; fails then if
//! `SURFCACHE_REQUIRE_DATA=1`.

use std::time::Instant;

use surfcache_world::bsp::Bsp;
use surfcache_world::files::SearchPath;
use surfcache_world::glam::Vec3;
use surfcache_world::solid::CONTENTS_SOLID;
use surfcache_world::test_data::openarena_base;
use surfcache_world::{Solid, TourOptions, entities, tour};

fn pak1() -> Option<SearchPath> {
    let base = openarena_base("tours")?;
    let mut s = SearchPath::empty(Default::default());
    s.add_archive(&base.join("pak1-maps.pk3")).unwrap();
    Some(s)
}

/// The solid brushes as plane lists, read from the file.
fn solid_brushes(bsp: &Bsp) -> Vec<Vec<(Vec3, f32)>> {
    bsp.brushes
        .iter()
        .filter(|b| bsp.shaders[b.shader as usize].content_flags & CONTENTS_SOLID != 0)
        .map(|b| {
            bsp.brush_sides[b.first_side as usize..(b.first_side + b.num_sides) as usize]
                .iter()
                .map(|s| {
                    let p = bsp.planes[s.plane as usize];
                    (p.normal, p.dist)
                })
                .collect()
        })
        .collect()
}

fn in_brush(brush: &[(Vec3, f32)], p: Vec3) -> bool {
    !brush.is_empty() && brush.iter().all(|&(n, d)| n.dot(p) - d < 0.0)
}

fn leaf_cluster(bsp: &Bsp, p: Vec3) -> i32 {
    let mut node = 0i32;
    loop {
        let n = &bsp.nodes[node as usize];
        let pl = bsp.planes[n.plane as usize];
        node = n.children[usize::from(pl.normal.dot(p) - pl.dist < 0.0)];
        if node < 0 {
            return bsp.leafs[(-(node + 1)) as usize].cluster;
        }
    }
}

fn wrap(a: f32) -> f32 {
    (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

#[test]
fn every_tour_of_pak1_stays_in_empty_space() {
    let Some(pak1) = pak1() else { return };
    let started = Instant::now();
    let names: Vec<String> = pak1
        .list("maps/", ".bsp")
        .iter()
        .map(|p| p["maps/".len()..p.len() - ".bsp".len()].to_string())
        .collect();
    assert_eq!(names.len(), 50, "{names:?}");
    let options = TourOptions::default();
    let mut failures = Vec::new();
    for name in &names {
        let bsp = Bsp::parse(&pak1.read(&format!("maps/{name}.bsp")).unwrap()).unwrap();
        let spawns = entities::spawn_points(&entities::parse_entities(&bsp.entities));
        let solid = Solid::from_bsp(&bsp);
        let t = Instant::now();
        let planned = match tour::plan(&solid, &spawns, &options) {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{name}: no tour: {e}"));
                continue;
            }
        };
        let path = planned.camera_path(&solid);
        let plan_ms = t.elapsed().as_secs_f64() * 1000.0;

        // Points one unit apart along the whole lap.
        // Points one unit apart along every piece of the lap (a tour cuts
        // where no walk joins two spawn points: nothing is between).
        let mut points = Vec::new();
        for piece in path.pieces() {
            points.push(piece[0]);
            for w in piece.windows(2) {
                let steps = (w[0].distance(w[1]).ceil() as usize).max(1);
                points.extend((1..=steps).map(|s| w[0].lerp(w[1], s as f32 / steps as f32)));
            }
        }
        let brushes = solid_brushes(&bsp);
        let in_solid = points
            .iter()
            .find(|&&p| leaf_cluster(&bsp, p) < 0 || brushes.iter().any(|b| in_brush(b, p)));
        if let Some(p) = in_solid {
            failures.push(format!("{name}: the path is in solid at {p}"));
        }

        // Spawn points passed (within 8 units of their xy, near their height).
        let visited = spawns
            .iter()
            .filter(|s| {
                let o = Vec3::from(s.origin);
                points.iter().any(|p| {
                    p.truncate().distance(o.truncate()) <= 8.0 && (p.z - o.z).abs() <= 160.0
                })
            })
            .count();
        let wanted = spawns.len().min(options.min_spawns);
        if visited < wanted {
            failures.push(format!(
                "{name}: the tour passes {visited} of {} spawn points",
                spawns.len()
            ));
        }

        // The view turns at most turn_rate between frames at 30 fps.
        let fps = 30.0;
        let frames = (path.duration() * fps).ceil() as usize + 1;
        let poses = path.frames(fps, frames);
        let fastest = poses
            .windows(2)
            .map(|w| {
                wrap(w[1].yaw - w[0].yaw)
                    .abs()
                    .max((w[1].pitch - w[0].pitch).abs())
            })
            .fold(0.0f32, f32::max)
            * fps;
        if fastest > options.turn_rate * 1.01 + 1e-3 {
            failures.push(format!("{name}: the view turns at {fastest:.2} rad/s"));
        }
        println!(
            "{name:16} {visited:2}/{:2} spawn points ({} planned, {} cuts), lap {:6.0} units {:5.1} s, {:6} standing places, planned in {plan_ms:4.0} ms",
            spawns.len(),
            planned.visits.len(),
            planned.cuts(),
            path.length(),
            path.duration(),
            planned.standing_places,
        );
    }
    println!("50 maps in {:.1} s", started.elapsed().as_secs_f64());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
