//! No holes on the 50 maps of OpenArena's `pak1-maps.pk3`: along every
//! map's default tour (the 600 frames of `surfcache run`), every pixel is
//! covered by a piece, by the sky, or by the fill of a gap in the map's own
//! geometry (the render crate's `gaps` module).
//!
//! Each map is loaded once (without illumination maps: light changes no
//! coverage) and every frame of its tour is rendered small. No frame may
//! leave a hole (a pixel that nothing covers and the fill could not reach).
//!
//! The fill must never hide a face the renderer lost. Every frame with gap
//! pixels is rendered again with the fill off, on two backgrounds, to find
//! them, and the ray through each one is cast against every triangle of the
//! map file (every surface and shader, patches as tessellated): a gap whose
//! ray crosses a triangle facing it (by its winding, as the engine culls),
//! more than [`MAP_CRACK`] inside its edges and in front of the solid the
//! gap opens into, is the renderer's and fails. A ray outside every such
//! triangle is a gap in the map itself, which Quake 3 shows too (it draws
//! the file's triangles as stored), and one within [`MAP_CRACK`] of an edge
//! is on it to the precision of the file's positions; the test prints,
//! per map, how many gap pixels it proved of how many it found, and the
//! nearest triangles of one of them. Frames whose camera stands next to solid (a point 8 units
//! around the eye in a leaf with no cluster) and frames where more than a
//! tenth of the pixels are gaps (the map seen from outside) would fill
//! what is not a crack; they fail too.
//!
//! How many gap pixels it proves: not every one. Every gap pixel of every
//! frame is found and counted, but at most [`PROOFS_PER_FRAME`] a frame
//! are cast against the file (each is a ray against every triangle of the
//! map), taken every `ceil(gaps / 24)`-th in scan order;
//! `SURFCACHE_HOLES_PROVE_ALL=1` casts every one (slow). Why that is enough
//! for what it guards, a face the renderer lost and the fill painted over:
//! a lost face leaves a region of gap pixels, and one with a run of
//! `ceil(gaps / 24)` of them in a row has a sample in it; that is at most
//! 52 pixels at 128×96, since a frame with more than a tenth of its pixels
//! in gaps fails on its own. A smaller lost face can pass in one frame; the
//! tour shows each place over many frames from moving eyes, each sampled
//! anew. Two limits remain: a face lost in a frame where it is smaller than
//! that run in every frame would pass, and the excuse "behind solid" (a
//! triangle the ray reaches only through a wall) trusts the world crate's
//! own `Solid::segment_sees`.
//!
//! The gaps found so far, all in the maps' files: pul1ctf's quarter-disc
//! floor patches stop 16 units short of the curved walls around them, the
//! ray passing into the floor's solid with no face; czest2ctf's arch faces
//! of surfaces 5271 and 5318 (blocks11b) do not meet, a wedge crack 0 to
//! 0.125 units wide; oa_koth1's ramp of surface 1877 (blocks18d) has no
//! face on its west side in front of the wall y = −1600.
//!
//! Fixed causes of holes of the renderer's own: oa_minia's frame 4 missed a
//! pixel where a floor's edge lies up to 1/8 unit below the wall above it;
//! the floor's vertical T-junction sliver that closes the crack was
//! oriented by its vertex normals (lying in its plane, they could not tell)
//! and came out facing away; slivers standing across their normals now take
//! their front from the winding (the world crate's `build_faces`). The
//! rasterizer's crack guard took up to `guard × slope` pixels past the
//! corner of a nearly horizontal edge (clip.rs: now held to the edge's own
//! extent). A hole that the PVS alone made: ctf_gate1's lift floor, a brush
//! model the file lists in a dummy leaf of cluster 0, was culled until
//! brush models' pieces became free pieces (the world crate's
//! `Visibility::from_bsp`).
//!
//! Skipped with a message when the OpenArena data is absent;
//! `SURFCACHE_REQUIRE_DATA=1` makes that a failure. `SURFCACHE_HOLES_MAPS`
//! checks other maps instead, `SURFCACHE_HOLES_SIZE` a larger frame (see
//! the test), `SURFCACHE_HOLES_PROVE_ALL` every gap pixel.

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
/// `surfcache run`'s default tour: 600 frames at 30 per second.
const FRAMES: usize = 600;
const FPS: f32 = 30.0;
/// Gap pixels proved per frame at most (evenly spread over the frame's in
/// scan order; see the module doc for why that is enough, and
/// `SURFCACHE_HOLES_PROVE_ALL` to prove every one).
const PROOFS_PER_FRAME: usize = 24;
/// A gap's ray crossing a triangle of the file facing it more than this
/// far (world units) inside its edges is the renderer's hole; nearer, it
/// is on the edge to the file's precision: twice the spacing of `f32`
/// positions below 16384 (1/1024 of a unit). (At 640×480, czest2ctf's arch
/// crack has rays 0.0013–0.002 outside one side and 0.05 outside the
/// other, oa_dm6 0.0007 inside an edge with nothing beyond it.)
const MAP_CRACK: f64 = 0.002;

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
/// the eye along `dir` crosses it, and where; `None` if it does not reach its plane
/// or the triangle faces away (Quake 3 winds clockwise seen from the front).
fn crossing(view: &View, dir: DVec3, p: [DVec3; 3], both_sides: bool) -> Option<(f64, DVec3)> {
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
    let outside = (0..3)
        .map(|k| {
            let e = (p[(k + 1) % 3] - p[k]).normalize();
            (hit - p[k]).dot(e.cross(n))
        })
        .fold(f64::NEG_INFINITY, f64::max);
    Some((outside, hit))
}

/// The pixels that no piece and no sky covers, found by rendering again
/// with the fill off on two backgrounds.
fn gap_pixels(r: &mut Renderer, camera: &Camera) -> Vec<(u32, u32)> {
    let frames = [Rgb565(0xF81F), Rgb565(0x07E0)].map(|background| {
        let mut f = Frame::new(camera.width, camera.height);
        r.set_options(RenderOptions {
            background,
            fill_gaps: false,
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
    // Other maps (the held-out ones of `scripts/heldout.sh`, say) with
    // `SURFCACHE_BASE=DIR SURFCACHE_HOLES_MAPS=a,b,…` (or `all`: every map
    // of the base folder).
    let assets = Assets::open(&base).unwrap();
    // A larger frame with `SURFCACHE_HOLES_SIZE=WxH` (CI keeps it small).
    let (w, h) = std::env::var("SURFCACHE_HOLES_SIZE").map_or((W, H), |s| {
        let (a, b) = s.split_once('x').expect("SURFCACHE_HOLES_SIZE is WxH");
        (a.parse().unwrap(), b.parse().unwrap())
    });
    let names = match std::env::var("SURFCACHE_HOLES_MAPS") {
        Ok(list) if list == "all" => assets.map_names(),
        Ok(list) => list.split(',').map(str::to_string).collect(),
        Err(_) => {
            let names = pak1_maps(&base);
            assert_eq!(names.len(), 50);
            names
        }
    };
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    let prove_all = std::env::var_os("SURFCACHE_HOLES_PROVE_ALL").is_some();
    let mut failures = Vec::new();
    let (mut frames, mut sky_maps, mut gap_frames) = (0, 0, 0);
    for name in &names {
        let (scene, _) = assets
            .load_scene(name, &options)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let (_, path) = scene_tour(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
        sky_maps += usize::from(scene.sky.is_some());
        let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
        let mut frame = Frame::new(w, h);
        let mut tris = None;
        let (mut proved, mut found, mut example) = (0, 0, None);
        for (i, pose) in path.frames(FPS, FRAMES).into_iter().enumerate() {
            let camera = Camera::new(pose, w, h);
            let s = r.render(None, &camera, &mut frame).unwrap();
            frames += 1;
            assert_eq!(
                s.pixels_covered + s.sky_pixels + s.gap_pixels + s.holes,
                u64::from(w * h)
            );
            let line = format!("{name} frame {i} at {:?}", pose.position);
            if s.holes > 0 {
                failures.push(format!("{line}: {} hole pixels", s.holes));
            }
            if s.gap_pixels == 0 {
                continue;
            }
            gap_frames += 1;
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
                failures.push(format!("{line}: the camera is next to solid and sees gaps"));
                continue;
            }
            if s.gap_pixels * 10 > u64::from(w * h) {
                failures.push(format!(
                    "{line}: {} gap pixels, the map seen from outside",
                    s.gap_pixels
                ));
                continue;
            }
            // Each gap is the map's, or the renderer's hole filled over.
            let view = camera.view();
            let tris =
                tris.get_or_insert_with(|| file_triangles(&assets.read_bsp(name).unwrap().1));
            let gaps = gap_pixels(&mut r, &camera);
            assert_eq!(gaps.len() as u64, s.gap_pixels, "{line}");
            found += gaps.len();
            let step = if prove_all {
                1
            } else {
                gaps.len().div_ceil(PROOFS_PER_FRAME)
            };
            for &(x, y) in gaps.iter().step_by(step) {
                let sx = (f64::from(x) + 0.5 - view.cx) / view.fx;
                let sy = -(f64::from(y) + 0.5 - view.cy) / view.fy;
                let dir = view.right * sx + view.up * sy + view.forward;
                // A triangle behind solid (a face of the far side of a
                // wall the gap opens into) is hidden, as in the game.
                let seen = |hit: DVec3| {
                    let back = hit - dir.normalize() * 0.25;
                    scene.solid.segment_sees(view.eye.as_vec3(), back.as_vec3())
                };
                let mut near: Vec<(f64, usize)> = tris
                    .iter()
                    .filter_map(|&(p, both, si)| {
                        let (d, hit) = crossing(&view, dir, p, both)?;
                        (d >= -MAP_CRACK || seen(hit)).then_some((d, si))
                    })
                    .collect();
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                let nearest: Vec<String> = near
                    .iter()
                    .take(2)
                    .map(|(d, si)| format!("{d:.4} outside surface {si}"))
                    .collect();
                let pixel = format!("{line}, pixel {x},{y}: {}", nearest.join(", "));
                if near.first().is_some_and(|n| n.0 < -MAP_CRACK) {
                    failures.push(format!("the file covers {pixel}"));
                } else {
                    proved += 1;
                    example.get_or_insert(pixel);
                }
            }
        }
        if let Some(e) = example {
            println!("{name}: {proved} of {found} gap pixels proved in the map, e.g. {e}");
        }
    }
    println!(
        "{frames} frames of {} maps ({sky_maps} with sky), {gap_frames} with gaps in the map filled",
        names.len()
    );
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
