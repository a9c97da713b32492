//! The fly-through of a map: its spawn points toured at walking speed.

use surfcache_world::glam::Vec3;
use surfcache_world::{CameraPath, PathOptions, Scene, Visibility};

/// A closed camera path through the scene's spawn points, preferring steps
/// that stay in open space (every point 8 units apart along the step is in
/// a leaf of some cluster). `None` with fewer than two spawn points.
pub fn spawn_tour(scene: &Scene) -> Option<CameraPath> {
    let vis = &scene.visibility;
    CameraPath::from_spawn_points(&scene.spawn_points, PathOptions::default(), |a, b| {
        open_segment(vis, a, b)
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
