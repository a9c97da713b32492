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
//! No hole pixel is tolerated that the renderer could have covered. A
//! frame with holes is re-rendered on another background to find them, and
//! the ray through each one is cast against every triangle of the map file
//! (every surface and shader, patches as tessellated): a hole whose ray
//! crosses a triangle facing it (by its winding, as the engine culls) is
//! the renderer's and fails. A hole whose ray passes more than
//! [`MAP_CRACK`] outside every such triangle is a hole in the map itself,
//! which Quake 3 shows too (it draws the file's triangles as stored); such
//! frames must be listed in [`MAP_HOLES`], with the measured proof, and
//! the test prints the nearest triangles for each of their pixels.
//!
//! Fixed causes: oa_minia's frame 4 missed a pixel where a floor's edge
//! lies up to 1/8 unit below the wall above it; the floor's vertical
//! T-junction sliver that closes the crack was oriented by its vertex
//! normals (lying in its plane, they could not tell) and came out facing
//! away; slivers standing across their normals now take their front from
//! the winding (the world crate's `build_faces`). The rasterizer's crack
//! guard took up to `guard × slope` pixels past the corner of a nearly
//! horizontal edge (clip.rs: now held to the edge's own extent).
//!
//! A hole that the PVS alone makes is no longer tolerated: ctf_gate1's lift
//! floor, a brush model the file lists in a dummy leaf of cluster 0, was
//! culled until brush models' pieces became free pieces (the world crate's
//! `Visibility::from_bsp`).
//!
//! Skipped with a message when the OpenArena data is absent;
//! `SURFCACHE_REQUIRE_DATA=1` makes that a failure.

use surfcache_render::{Camera, Frame, RenderOptions, Renderer, View};
use surfcache_texels::Rgb565;
use surfcache_world::bsp::{Bsp, SurfaceType};
use surfcache_world::glam::{DVec3, Vec3};
use surfcache_world::patch::tessellate_surface;
use surfcache_world::test_data::{openarena_base, pak1_maps};
use surfcache_world::tour::scene_tour;
use surfcache_world::{Assets, BuiltinOptions, LoadOptions, builtin_scene};

const W: u32 = 128;
const H: u32 = 96;
const FRAMES: usize = 24;
/// A hole's ray passing this far (world units) outside every triangle of
/// the file facing it is a hole in the map; nearer, it is the renderer's:
/// twice the spacing of `f32` positions below 16384 (1/1024 of a unit).
const MAP_CRACK: f64 = 0.002;

/// The frames with holes in the map itself, as measured: map, frame, hole
/// pixels, and why.
const MAP_HOLES: [(&str, usize, u64, &str); 3] = [
    (
        "czest2ctf",
        19,
        1,
        "the arch's sloped faces of surfaces 5271 and 5318 (blocks11b) do not \
         meet: 5271's top edge runs at z 99.75 along y 9494.25, 5318's bottom \
         edge from (128, 9494.25, 99.75) to (272, 9494.25, 99.875) (a plane \
         tilted by 0.0006): a wedge crack 0 to 0.125 units wide; the ray \
         crosses it at x = 267, 0.069 and 0.054 outside the two",
    ),
    (
        "czest2ctf",
        22,
        4,
        "the same arch on the map's other half: surface 6565's edges lie \
         0.056 to 0.111 units off those of 6183 (at z 118.25) and 6182 (at \
         z 99.75); the four rays pass 0.005 to 0.09 outside both sides",
    ),
    (
        "oa_koth1",
        2,
        1,
        "the ramp of surface 1877 (blocks18d, x -64..-48, rising from \
         (y -1584, z -192) to (y -1648, z -128)) has no face on its west \
         side x = -64 in front of the wall y = -1600: the ray crosses that \
         plane at (-64, -1591, -188.8), under the ramp, 1.88 units beside \
         its edge, and meets solid at (-43.3, -1628.2, -192) with no \
         triangle of the file in between",
    ),
];

/// The file's triangles: positions, and whether either side counts as
/// its front (patches: our tessellation's winding is not the engine's).
fn file_triangles(bsp: &Bsp) -> Vec<([DVec3; 3], bool, usize)> {
    let mut out = Vec::new();
    for (si, s) in bsp.surfaces.iter().enumerate() {
        let vs = bsp.surface_vertices(s);
        if s.surface_type == SurfaceType::Patch {
            let t = tessellate_surface(bsp, s);
            for tri in &t.triangles {
                let p = tri.map(|i| t.vertices[i as usize].position.as_dvec3());
                out.push((p, true, si));
            }
        } else {
            for c in bsp.surface_indexes(s).chunks_exact(3) {
                let p = [0, 1, 2].map(|k| vs[c[k] as usize].position.as_dvec3());
                out.push((p, false, si));
            }
        }
    }
    out
}

/// How far outside triangle `p` (in its plane, world units) the ray from
/// the eye along `dir` crosses it; `None` if it does not reach its plane
/// or the triangle faces away (Quake 3 winds clockwise seen from the front).
fn crossing(view: &View, dir: DVec3, p: [DVec3; 3], both_sides: bool) -> Option<f64> {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize()?;
    let denom = n.dot(dir);
    // The counter-clockwise normal points away from the front.
    if denom.abs() < 1e-12 || (!both_sides && denom < 0.0) {
        return None;
    }
    let t = (p[0] - view.eye).dot(n) / denom;
    if t <= 0.0 {
        return None;
    }
    let hit = view.eye + dir * t;
    Some(
        (0..3)
            .map(|k| {
                let e = (p[(k + 1) % 3] - p[k]).normalize();
                (hit - p[k]).dot(e.cross(n))
            })
            .fold(f64::NEG_INFINITY, f64::max),
    )
}

/// The pixels that no piece and no sky covers, found by rendering again on
/// two backgrounds.
fn hole_pixels(r: &mut Renderer, camera: &Camera) -> Vec<(u32, u32)> {
    let frames = [Rgb565(0xF81F), Rgb565(0x07E0)].map(|background| {
        let mut f = Frame::new(camera.width, camera.height);
        r.set_options(RenderOptions {
            background,
            ..RenderOptions::default()
        });
        r.render(None, camera, &mut f).unwrap();
        f
    });
    r.set_options(RenderOptions::default());
    let [a, b] = &frames;
    (0..camera.height)
        .flat_map(|y| (0..camera.width).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let i = (y * camera.width + x) as usize;
            a.pixels[i] != b.pixels[i]
        })
        .collect()
}

#[test]
fn no_hole_on_any_tour_of_the_fifty_maps() {
    let Some(base) = openarena_base("no_hole_on_any_tour_of_the_fifty_maps") else {
        return;
    };
    let names = pak1_maps(&base);
    assert_eq!(names.len(), 50);
    let assets = Assets::open(&base).unwrap();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    let (mut failures, mut map_holes, mut outside) = (Vec::new(), Vec::new(), Vec::new());
    let bsp_of = |name: &str| assets.read_bsp(name).unwrap().1;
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
                continue;
            }
            if s.holes == 0 {
                continue;
            }
            // Each hole is the map's or the renderer's.
            let camera = Camera::new(pose, W, H);
            let view = camera.view();
            let tris = file_triangles(&bsp_of(name));
            let mut proof = Vec::new();
            for (x, y) in hole_pixels(&mut r, &camera) {
                let sx = (f64::from(x) + 0.5 - view.cx) / view.fx;
                let sy = -(f64::from(y) + 0.5 - view.cy) / view.fy;
                let dir = view.right * sx + view.up * sy + view.forward;
                let mut near: Vec<(f64, usize)> = tris
                    .iter()
                    .filter_map(|&(p, both, si)| Some((crossing(&view, dir, p, both)?, si)))
                    .collect();
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                let nearest: Vec<String> = near
                    .iter()
                    .take(2)
                    .map(|(d, si)| format!("{d:.4} outside surface {si}"))
                    .collect();
                let pixel = format!("pixel {x},{y}: {}", nearest.join(", "));
                if near.first().is_some_and(|n| n.0 <= MAP_CRACK) {
                    failures.push(format!("{line}: the file covers {pixel}"));
                } else {
                    proof.push(pixel);
                }
            }
            match MAP_HOLES.iter().find(|h| (h.0, h.1) == (name.as_str(), i)) {
                Some(h) if s.holes <= h.2 => {
                    map_holes.push(format!("{line} ({}): {}", h.3, proof.join("; ")))
                }
                _ if !proof.is_empty() => failures.push(format!(
                    "{line}, in the map (not listed in MAP_HOLES): {}",
                    proof.join("; ")
                )),
                _ => {}
            }
        }
    }
    println!(
        "{checked} frames checked on {} maps ({sky_maps} with sky), {in_solid} with the camera in solid not checked",
        names.len()
    );
    for h in &map_holes {
        println!("hole in the map: {h}");
    }
    for h in &outside {
        println!("camera outside the map: {h}");
    }
    assert!(checked > names.len() * FRAMES / 2, "too few frames checked");
    assert!(failures.is_empty(), "holes:\n{}", failures.join("\n"));
}

/// The built-in scene's tour, every frame at 160×90: no hole at all (its
/// rooms are closed and it has no sky). Its sampled PVS once missed a
/// corridor seen through a room at an angle (328 hole pixels at this size,
/// 20 526 at 1280×720, frames 297–299).
#[test]
fn no_hole_on_the_builtin_tour() {
    let (scene, path) = builtin_scene(&BuiltinOptions::default());
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let (w, h) = (160, 90);
    let mut frame = Frame::new(w, h);
    let holes: Vec<(usize, u64)> = path
        .frames(30.0, 300)
        .into_iter()
        .enumerate()
        .filter_map(|(i, pose)| {
            let s = r
                .render(None, &Camera::new(pose, w, h), &mut frame)
                .unwrap();
            (s.holes > 0).then_some((i, s.holes))
        })
        .collect();
    assert!(holes.is_empty(), "(frame, hole pixels): {holes:?}");
}
