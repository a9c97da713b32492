//! The fly-through of a map: its spawn points toured at walking speed, by
//! steps that stay in open space.
//!
//! The spawn points are joined where the straight step between them is
//! open (every point 8 units apart along it is in a leaf of some cluster);
//! the tour is a depth-first walk of that graph from the first spawn point,
//! nearest neighbours first, going back along the way it came when a branch
//! ends, so that every step of the walk is an open one. Spawn points the
//! first one cannot reach by open steps are left out; when none can be
//! reached, the nearest-neighbour tour of
//! [`CameraPath::from_spawn_points`] is taken instead. The spline through
//! the waypoints cuts corners a little, so a camera may still graze a wall.

use surfcache_world::glam::Vec3;
use surfcache_world::{CameraPath, PathOptions, Scene, Visibility};

/// The closed camera path through the scene's spawn points (see the
/// [module doc](self)). `None` with fewer than two spawn points.
pub fn spawn_tour(scene: &Scene) -> Option<CameraPath> {
    let vis = &scene.visibility;
    let options = PathOptions::default();
    let eyes: Vec<Vec3> = scene
        .spawn_points
        .iter()
        .map(|s| Vec3::from(s.origin) + Vec3::Z * options.eye_height)
        .filter(|p| p.is_finite())
        .collect();
    let n = eyes.len();
    // Neighbours by open steps, nearest first.
    let mut next: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if open_segment(vis, eyes[i], eyes[j]) {
                next[i].push(j);
                next[j].push(i);
            }
        }
    }
    for (i, list) in next.iter_mut().enumerate() {
        list.sort_by(|&a, &b| {
            eyes[a]
                .distance(eyes[i])
                .total_cmp(&eyes[b].distance(eyes[i]))
        });
    }
    // Depth-first walk from spawn point 0, returning along the tree.
    let mut seen = vec![false; n];
    let mut walk = Vec::new();
    if n > 0 {
        let mut stack = vec![(0usize, 0usize)];
        seen[0] = true;
        walk.push(0);
        while let Some(&mut (node, ref mut k)) = stack.last_mut() {
            if let Some(&m) = next[node][*k..].iter().find(|&&m| !seen[m]) {
                *k = next[node].iter().position(|&x| x == m).unwrap_or(0) + 1;
                seen[m] = true;
                walk.push(m);
                stack.push((m, 0));
            } else {
                stack.pop();
                if let Some(&(parent, _)) = stack.last() {
                    walk.push(parent);
                }
            }
        }
    }
    let waypoints: Vec<Vec3> = walk.iter().map(|&i| eyes[i]).collect();
    CameraPath::through(&waypoints, options).or_else(|| {
        CameraPath::from_spawn_points(&scene.spawn_points, options, |a, b| open_segment(vis, a, b))
    })
}

/// Whether every point of `a → b`, sampled 8 units apart, is in open space.
pub fn open_segment(vis: &Visibility, a: Vec3, b: Vec3) -> bool {
    if vis.leafs.is_empty() {
        return true;
    }
    let steps = ((a.distance(b) / 8.0).ceil() as usize).clamp(1, 4096);
    (0..=steps).all(|i| {
        let p = a.lerp(b, i as f32 / steps as f32);
        vis.leaf_at(p).is_some_and(|l| vis.leafs[l].cluster >= 0)
    })
}
