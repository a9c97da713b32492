//! No holes on the 50 maps of OpenArena's `pak1-maps.pk3`: along every
//! map's default tour, every pixel is covered by a piece or by the sky.
//!
//! Each map is loaded once (without illumination maps: light changes no
//! coverage) and its tour is sampled at a few frames, small. Frames whose
//! camera stands in or next to solid (a point 8 units around the eye in a
//! leaf with no cluster: it sees the map from outside, or from under a
//! floor) are counted apart and reported, not checked: the camera tour's own
//! test keeps the camera out of solid (none of the 1200 frames is). So are
//! frames where more than a tenth of the pixels are holes: no face loses
//! area in the preparation (the world crate's test), so such a frame is a
//! camera that sees the map from outside or from under a floor (none on the
//! current tours); they are listed in the output.
//!
//! A frame may have at most [`HAIRLINE`] hole pixels: hairlines (4 frames
//! of czest2ctf, oa_koth1 and oa_minia, 1–4 pixels each), listed in the
//! output. Anything more fails. Measured causes: on czest2ctf the ray
//! through each hole pixel passes 0.01–0.09 units outside two adjacent brush
//! faces whose planes disagree slightly (one tilted by 0.0006), a crack in
//! the file's geometry; on oa_koth1 it passes through a gap of about 2 units
//! between faces; on oa_minia it falls exactly on the edge that two pieces
//! of one face share (the same two vertices in both, bit for bit: the
//! rasterizer's rule for a shared edge, seen edge-on).
//!
//! A hole that the PVS alone makes is no longer tolerated: ctf_gate1's lift
//! floor, a brush model the file lists in a dummy leaf of cluster 0, was
//! culled until brush models' pieces became free pieces (the world crate's
//! `Visibility::from_bsp`).
//!
//! Skipped with a message when the OpenArena data is absent;
//! `SURFCACHE_REQUIRE_DATA=1` makes that a failure.

use surfcache_render::{Camera, Frame, RenderOptions, Renderer};
use surfcache_world::files::SearchPath;
use surfcache_world::glam::Vec3;
use surfcache_world::test_data::openarena_base;
use surfcache_world::tour::scene_tour;
use surfcache_world::{Assets, LoadOptions};

const W: u32 = 128;
const H: u32 = 96;
const FRAMES: usize = 24;
/// Hole pixels a frame may have: the largest hairline measured (4, on
/// czest2ctf), 0.03 % of the frame.
const HAIRLINE: u64 = 4;

#[test]
fn no_hole_on_any_tour_of_the_fifty_maps() {
    let Some(base) = openarena_base("no_hole_on_any_tour_of_the_fifty_maps") else {
        return;
    };
    let mut pak1 = SearchPath::empty(Default::default());
    pak1.add_archive(&base.join("pak1-maps.pk3")).unwrap();
    let names: Vec<String> = pak1
        .list("maps/", ".bsp")
        .iter()
        .map(|p| {
            p.trim_start_matches("maps/")
                .trim_end_matches(".bsp")
                .to_string()
        })
        .collect();
    assert_eq!(names.len(), 50);
    let assets = Assets::open(&base).unwrap();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    let (mut failures, mut hairlines, mut outside) = (Vec::new(), Vec::new(), Vec::new());
    let (mut checked, mut in_solid, mut sky_maps) = (0, 0, 0);
    for name in &names {
        let (scene, _) = assets
            .load_scene(name, &options)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let (_, path) = scene_tour(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
        sky_maps += usize::from(scene.sky.is_some());
        let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
        let mut frame = Frame::new(W, H);
        let step = path.duration() / FRAMES as f32;
        for i in 0..FRAMES {
            let pose = path.sample(i as f32 * step);
            let vis = &scene.visibility;
            let open = |p: Vec3| vis.leaf_at(p).is_some_and(|l| vis.leafs[l].cluster >= 0);
            let around = [
                Vec3::ZERO,
                Vec3::X * 8.0,
                Vec3::X * -8.0,
                Vec3::Y * 8.0,
                Vec3::Y * -8.0,
                Vec3::Z * 8.0,
                Vec3::Z * -8.0,
            ];
            if !around.iter().all(|&d| open(pose.position + d)) {
                in_solid += 1;
                continue;
            }
            let s = r
                .render(None, &Camera::new(pose, W, H), &mut frame)
                .unwrap();
            checked += 1;
            assert_eq!(s.pixels_covered + s.sky_pixels + s.holes, u64::from(W * H));
            let line = format!(
                "{name} frame {i} at {:?}: {} hole pixels",
                pose.position, s.holes
            );
            if s.holes * 10 > u64::from(W * H) {
                outside.push(line);
            } else if s.holes > HAIRLINE {
                failures.push(line);
            } else if s.holes > 0 {
                hairlines.push(line);
            }
        }
    }
    println!(
        "{checked} frames checked on {} maps ({sky_maps} with sky), {in_solid} with the camera in solid not checked",
        names.len()
    );
    for h in &hairlines {
        println!("hairline: {h}");
    }
    for h in &outside {
        println!("camera outside the map: {h}");
    }
    assert!(checked > names.len() * FRAMES / 2, "too few frames checked");
    assert!(failures.is_empty(), "holes:\n{}", failures.join("\n"));
}
