//! Surfaces that change (`surfcache_render::change`), on the built-in
//! scene with an animation, a scroll or the carried light added: each
//! surface's cached texels against a reference blended apart, the keys of
//! what changes against those of what does not, and the hits when a state
//! comes back.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::OnceLock;

use surfcache::CacheConfig;
use surfcache_render::{
    BuildBudget, Cache, Camera, DynamicLight, Frame, FrameStats, RenderOptions, Renderer,
    STALE_REACH, SurfaceKey, SurfaceRequest, rect_at_mip,
};
use surfcache_texels::{
    BlendRequest, IlluminationMap, MipLevel, Rgb565, Texture, blend_reference,
    blend_texels_reference,
};
use surfcache_world::glam::{DMat3, DVec3, Vec3};
use surfcache_world::{
    Animation, BuiltinOptions, CameraPath, CameraPose, Scene, SceneTexture, TcMod, TextureId, Wave,
    WaveFunc, builtin_scene,
};

const W: u32 = 200;
const H: u32 = 150;

fn builtin() -> &'static (Scene, CameraPath) {
    static SCENE: OnceLock<(Scene, CameraPath)> = OnceLock::new();
    SCENE.get_or_init(|| builtin_scene(&BuiltinOptions::default()))
}

fn cache() -> Cache {
    Cache::new(CacheConfig::with_budget(64 << 20)).unwrap()
}

fn pose() -> CameraPose {
    builtin().1.sample(2.0)
}

/// One frame at `seconds` from `pose()`: its statistics and requests.
fn frame(
    r: &mut Renderer<'_>,
    cache: &mut Cache,
    seconds: f64,
) -> (FrameStats, Vec<SurfaceRequest>) {
    frame_from(r, cache, seconds, pose())
}

/// One frame at `seconds` from `at`: its statistics and requests.
fn frame_from(
    r: &mut Renderer<'_>,
    cache: &mut Cache,
    seconds: f64,
    at: CameraPose,
) -> (FrameStats, Vec<SurfaceRequest>) {
    r.set_time(seconds);
    let mut f = Frame::new(W, H);
    let stats = r
        .render(Some(cache), &Camera::new(at, W, H), &mut f)
        .unwrap();
    (stats, r.requests().to_vec())
}

/// The texture most of the first frame's visible pieces have.
fn most_seen_texture(scene: &Scene) -> TextureId {
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let (_, requests) = frame(&mut r, &mut cache(), 0.0);
    let mut count: BTreeMap<u32, u32> = BTreeMap::new();
    for q in &requests {
        *count
            .entry(scene.pieces[q.key.piece() as usize].texture.0)
            .or_default() += 1;
    }
    let (&t, _) = count.iter().max_by_key(|(_, n)| **n).unwrap();
    TextureId(t)
}

/// The texels the cache holds for `key`, row by row.
fn cached(cache: &Cache, key: SurfaceKey) -> Vec<Rgb565> {
    let s = cache.peek(&key).expect("the surface is cached");
    let (w, h) = s.size();
    (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .map(|(u, v)| *s.texel(u, v))
        .collect()
}

/// The texels of `key`'s surface blended by the reference from `texture`
/// and `light`, the texture's origin moved by `shift` texels of the level.
fn reference(
    scene: &Scene,
    key: SurfaceKey,
    texture: &Texture,
    light: &IlluminationMap,
    shift: (i32, i32),
) -> Vec<Rgb565> {
    let piece = &scene.pieces[key.piece() as usize];
    let r = rect_at_mip(&piece.rect, key.mip());
    let (w, h) = (u32::from(r.width), u32::from(r.height));
    let mut out = vec![Rgb565::BLACK; (w * h) as usize];
    let req = BlendRequest::whole(
        texture,
        light,
        key.mip(),
        r.su + shift.0,
        r.sv + shift.1,
        w,
        h,
    );
    blend_reference(&req, &mut out, w as usize).unwrap();
    out
}

/// `t` with each texel changed by `f`.
fn recoloured(t: &Texture, f: impl Fn([u8; 3]) -> [u8; 3]) -> Texture {
    let l = t.level(0).unwrap();
    Texture::from_fn(t.width(), t.height(), |x, y| {
        f(l.texels()[(y * t.width() + x) as usize].to_rgb8())
    })
    .unwrap()
}

#[test]
fn an_animated_texture_cycles_through_its_frames_images() {
    let (base, _) = builtin();
    let mut scene = base.clone();
    let t = most_seen_texture(&scene);
    let first = scene.textures[t.0 as usize].texture.clone();
    let n = scene.textures.len() as u32;
    let frames = [
        first.clone(),
        recoloured(&first, |[r, g, b]| [255 - r, 255 - g, 255 - b]),
        recoloured(&first, |[r, g, b]| [g, b, r]),
    ];
    for (k, f) in frames[1..].iter().enumerate() {
        scene.textures.push(SceneTexture::still(
            format!("frame {}", k + 2),
            f.clone(),
            true,
        ));
    }
    // Two frames a second: frame 0 at 0 s, 1 at 0.5 s, 2 at 1 s, 0 at 1.5 s…
    scene.textures[t.0 as usize].animation = Some(Animation {
        frequency: 2.0,
        frames: vec![t, TextureId(n), TextureId(n + 1)],
    });
    let mut c = cache();
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let mut keys: HashMap<(u32, usize), SurfaceKey> = HashMap::new();
    for (step, k) in [0usize, 1, 2, 0, 1, 2].into_iter().enumerate() {
        let (stats, requests) = frame(&mut r, &mut c, step as f64 * 0.5);
        let mut animated = 0;
        for q in &requests {
            let piece = &scene.pieces[q.key.piece() as usize];
            if piece.texture != t {
                assert_eq!(q.key.variant(), 0, "a still piece keeps its key");
                continue;
            }
            animated += 1;
            assert_eq!(q.key.variant() == 0, k == 0, "frame {k}: {:?}", q.key);
            let light = &scene.illumination[q.key.piece() as usize];
            assert_eq!(
                cached(&c, q.key),
                reference(&scene, q.key, &frames[k], light, (0, 0)),
                "step {step}: {:?} holds frame {k}'s image",
                q.key
            );
            let old = *keys.entry((q.key.piece(), k)).or_insert(q.key);
            assert_eq!(old, q.key, "frame {k} of a piece has one key");
        }
        assert!(animated > 0, "the animated texture is seen");
        if step >= 3 {
            // Every frame's surface is cached: the second cycle only hits.
            assert_eq!(
                (stats.misses, stats.hits),
                (0, stats.requests),
                "step {step}"
            );
        } else if step > 0 {
            assert_eq!(
                stats.misses, animated,
                "step {step}: the new frame is built"
            );
            assert_eq!(stats.changed, animated, "and counted as changed");
        }
    }
    // Not animated: the first frame, whatever the time.
    let mut still = Renderer::new(
        &scene,
        RenderOptions {
            animate: false,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let mut c = cache();
    let (_, a) = frame(&mut still, &mut c, 0.0);
    let (stats, b) = frame(&mut still, &mut c, 0.5);
    assert_eq!(a, b);
    assert!(b.iter().all(|q| q.key.variant() == 0));
    assert_eq!(stats.hits, stats.requests);
}

#[test]
fn a_scrolled_stage_is_its_texture_moved_under_the_light() {
    let (base, _) = builtin();
    let mut scene = base.clone();
    let t = most_seen_texture(&scene);
    let scroll = [0.25f32, -0.125];
    scene.textures[t.0 as usize].scroll = scroll;
    let texture = scene.textures[t.0 as usize].texture.clone();
    let mut c = cache();
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let mut moved = 0;
    for seconds in [0.0, 0.7, 1.3, 4.1] {
        let (_, requests) = frame(&mut r, &mut c, seconds);
        for q in requests
            .iter()
            .filter(|q| scene.pieces[q.key.piece() as usize].texture == t)
        {
            let m = q.key.mip();
            let level = texture.level(m as usize).unwrap();
            // Whole texels of the level, modulo its size.
            let phase = |s: f32, size0: u32, n: u32| -> i32 {
                let x = f64::from(s) * seconds * f64::from(size0) / f64::from(1u32 << m);
                x.floor().rem_euclid(f64::from(n)) as i32
            };
            let du = phase(scroll[0], texture.width(), level.width());
            let dv = phase(scroll[1], texture.height(), level.height());
            let light = &scene.illumination[q.key.piece() as usize];
            let want = reference(&scene, q.key, &texture, light, (du, dv));
            assert_eq!(cached(&c, q.key), want, "{seconds} s: {:?}", q.key);
            if (du, dv) != (0, 0) {
                moved += 1;
                assert_ne!(q.key.variant(), 0);
                assert_ne!(
                    want,
                    reference(&scene, q.key, &texture, light, (0, 0)),
                    "the scroll moves the picture"
                );
            }
        }
    }
    assert!(moved > 0, "some surface has scrolled");
}

/// World position of texel `(u, v)` of a piece's texel space, on its plane.
fn world_of(scene: &Scene, piece: u32, u: f64, v: f64) -> DVec3 {
    let p = &scene.pieces[piece as usize];
    let m = &p.texel_map;
    let rows = DMat3::from_cols(
        m.u_axis.as_dvec3(),
        m.v_axis.as_dvec3(),
        p.plane.normal.as_dvec3(),
    )
    .transpose();
    let rhs = DVec3::new(
        u - f64::from(m.u_offset),
        v - f64::from(m.v_offset),
        f64::from(p.plane.dist),
    );
    rows.inverse() * rhs
}

/// Whether a light at `at` of `radius` reaches one of `piece`'s light
/// samples (sample `(i, j)` on texel `(u0 + R·i, v0 + R·j)`).
fn within_reach(scene: &Scene, piece: u32, at: Vec3, radius: f32) -> bool {
    let p = &scene.pieces[piece as usize];
    let map = &scene.illumination[piece as usize];
    let r = f64::from(map.ratio());
    (0..map.height()).any(|j| {
        (0..map.width()).any(|i| {
            let u = f64::from(p.rect.u0) + r * f64::from(i);
            let v = f64::from(p.rect.v0) + r * f64::from(j);
            world_of(scene, piece, u, v).distance(at.as_dvec3()) < f64::from(radius)
        })
    })
}

#[test]
fn the_carried_light_brightens_exactly_what_it_reaches_then_they_hit_again() {
    let (scene, _) = builtin();
    let light = carried_light();
    let mut c = cache();
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let (_, still) = frame(&mut r, &mut c, 0.0);
    let still_keys: BTreeMap<u32, SurfaceKey> =
        still.iter().map(|q| (q.key.piece(), q.key)).collect();
    let unlit: HashMap<u32, Vec<Rgb565>> = still
        .iter()
        .map(|q| (q.key.piece(), cached(&c, q.key)))
        .collect();

    r.set_options(RenderOptions {
        dlight: Some(light),
        ..RenderOptions::default()
    });
    let (stats, lit) = frame(&mut r, &mut c, 0.0);
    // The light where it was placed: at the camera, in a first frame.
    let at = r.light_position().unwrap();
    assert!(at.distance(pose().position) <= light.tolerance());
    let reached: BTreeSet<u32> = still_keys
        .keys()
        .copied()
        .filter(|&p| within_reach(scene, p, at, light.radius))
        .collect();
    let relit: BTreeSet<u32> = lit
        .iter()
        .filter(|q| q.key.variant() != 0)
        .map(|q| q.key.piece())
        .collect();
    assert_eq!(relit, reached, "lit: exactly the pieces within the radius");
    assert!(!reached.is_empty() && reached.len() < still_keys.len());
    assert_eq!(stats.lit, reached.len() as u64);
    assert_eq!(
        stats.misses,
        reached.len() as u64,
        "each lit surface built once"
    );
    assert_eq!(stats.changed, stats.misses, "rebuilt because it changed");
    let mut brighter = 0;
    for q in &lit {
        let p = q.key.piece();
        let texels = cached(&c, q.key);
        if !reached.contains(&p) {
            assert_eq!(q.key, still_keys[&p], "an unlit piece keeps its key");
            assert_eq!(texels, unlit[&p], "and its texels");
            continue;
        }
        assert_eq!(q.key.still(), still_keys[&p]);
        for (a, b) in texels.iter().zip(&unlit[&p]) {
            assert!(
                a.r5() >= b.r5() && a.g6() >= b.g6() && a.b5() >= b.b5(),
                "the light only adds: {a:?} < {b:?} in {:?}",
                q.key
            );
        }
        brighter += usize::from(texels != unlit[&p]);
    }
    assert!(brighter * 2 > reached.len(), "most lit surfaces brighten");

    // The same place lit again: the lit versions hit.
    let (stats, again) = frame(&mut r, &mut c, 0.0);
    assert_eq!(again, lit);
    assert_eq!(stats.hits, stats.requests);

    // The light gone: the ordinary keys again, every one a hit.
    r.set_options(RenderOptions::default());
    let (stats, after) = frame(&mut r, &mut c, 0.0);
    assert_eq!(after, still);
    assert_eq!((stats.misses, stats.hits), (0, stats.requests));
}

/// The light the carried-light tests carry.
fn carried_light() -> DynamicLight {
    DynamicLight::new([255.0, 200.0, 120.0], 150.0).unwrap()
}

/// The built-in scene's renderer carrying `light`, with `options` otherwise.
fn carrying(light: DynamicLight, options: RenderOptions) -> Renderer<'static> {
    Renderer::new(
        &builtin().0,
        RenderOptions {
            dlight: Some(light),
            ..options
        },
    )
    .unwrap()
}

#[test]
fn the_carried_light_rebuilds_only_when_moved_past_its_tolerance() {
    let light = carried_light();
    let mut c = cache();
    let mut r = carrying(light, RenderOptions::default());
    let at = |x: f32| {
        let mut p = pose();
        p.position.x += x;
        p
    };
    let mut shot = |r: &mut Renderer<'_>, p: CameraPose| frame_from(r, &mut c, 0.0, p).0;
    let first = shot(&mut r, at(0.0));
    assert!(first.lit > 0);
    let start = r.light_position().unwrap();
    let (mut last, mut placed) = (start, 1);
    for i in 1..=24 {
        let p = at(i as f32);
        let st = shot(&mut r, p);
        let now = r.light_position().unwrap();
        assert!(now.distance(p.position) <= light.tolerance());
        if now == last {
            assert_eq!(
                st.changed, 0,
                "frame {i}: the light stayed, nothing rebuilt"
            );
        } else {
            placed += 1;
        }
        last = now;
    }
    // 24 units against a tolerance of 6.4 (green: 150 / 30 · 255 / 200),
    // a place every 12 units or so: a few places, not 24.
    assert!((2..=4).contains(&placed), "{placed} places");
    // Back where it started: the first place, and every surface a hit.
    let back = shot(&mut r, at(0.0));
    assert_eq!(r.light_position(), Some(start));
    assert_eq!((back.misses, back.hits), (0, back.requests));
}

/// Within a build budget, a placing's rebuilds are spread: the lit
/// surfaces that wait are drawn at their exact level from their versions
/// lit from the last place, while it is within `STALE_REACH` tolerances of
/// the camera, and are all rebuilt before it leaves; none is drawn coarser.
#[test]
fn a_waiting_lit_surface_is_drawn_lit_from_the_last_place() {
    let light = carried_light();
    let mut c = cache();
    let mut r = carrying(
        light,
        RenderOptions {
            // Every miss but the waiting lit ones built at once.
            build_budget: BuildBudget::Texels(1 << 40),
            ..RenderOptions::default()
        },
    );
    let at = |x: f32| {
        let mut p = pose();
        p.position.x += x;
        p
    };
    let (first, lit) = frame_from(&mut r, &mut c, 0.0, at(0.0));
    assert!(first.lit > 0 && first.stale == 0);
    let place = r.light_position().unwrap();
    let from_first: BTreeSet<SurfaceKey> = lit
        .iter()
        .filter(|q| q.key.variant() != 0)
        .map(|q| q.key)
        .collect();
    let reach = STALE_REACH * light.tolerance();
    // A unit a frame: the light stays for 6 frames, is placed ahead, stays
    // for about 12 more, and is placed again.
    let (mut stale_frames, mut spread, mut last, mut rebuilt) = (0, 0, None, false);
    for x in 1..40 {
        let p = at(x as f32);
        let (st, requests) = frame_from(&mut r, &mut c, 0.0, p);
        assert_eq!(st.coarser, 0, "at {x}: nothing drawn coarser");
        let now = r.light_position().unwrap();
        if now == place {
            assert_eq!((st.stale, st.changed), (0, 0), "at {x}: the light stayed");
            continue;
        }
        if last.is_some_and(|l| l != now) {
            break;
        }
        last = Some(now);
        let drawn_stale = requests
            .iter()
            .filter(|q| from_first.contains(&q.key))
            .count() as u64;
        assert_eq!(st.stale, drawn_stale, "at {x}: drawn from the last place");
        if st.stale > 0 {
            assert!(
                place.distance(p.position) <= reach,
                "at {x}: the last place is out of reach"
            );
            stale_frames += 1;
            spread += u64::from(st.misses > 0);
        } else {
            // Every lit surface rebuilt, before the last place left reach.
            assert!(place.distance(p.position) <= reach + 1.0);
            rebuilt = true;
            break;
        }
    }
    assert!(
        rebuilt && stale_frames >= 2 && spread >= 2,
        "rebuilt {rebuilt}: spread over {stale_frames} frames, {spread} of them building"
    );
}

/// The reference texel of `piece`'s surface at level `m`: texel
/// `(sx, sy)` of the texture's level (wrapping) under the light at `(i, j)`
/// of the surface.
fn texel_under_light(
    scene: &Scene,
    piece: u32,
    texture: &Texture,
    m: u32,
    (sx, sy): (i64, i64),
    (i, j): (u32, u32),
) -> Rgb565 {
    let level = texture.level(m as usize).unwrap();
    let req = BlendRequest {
        texture,
        light: &scene.illumination[piece as usize],
        mip: m,
        u0: sx.rem_euclid(i64::from(level.width())) as i32,
        v0: sy.rem_euclid(i64::from(level.height())) as i32,
        width: 1,
        height: 1,
        light_u0: i as i32,
        light_v0: j as i32,
    };
    let mut out = [Rgb565::BLACK];
    blend_reference(&req, &mut out, 1).unwrap();
    out[0]
}

/// What a check of moved surfaces found.
#[derive(Debug, Default)]
struct Moved {
    /// Texels checked.
    texels: u64,
    /// Texels equal to the reference at the exact motion's source texel.
    exact: u64,
    /// Texels whose exact source shows another texel than the still one.
    moved: u64,
    /// Surfaces checked.
    surfaces: u64,
}

/// Renders `scene` at each of `times` and checks every cached surface of
/// texture `t` against the reference of its texture moved exactly:
/// `exact(seconds, piece, (s, t))` gives where the texture coordinates
/// `(s, t)` (the texture spanning `[0, 1)`) of a texel's centre show the
/// texture from. A texel that is not the reference there must be the
/// reference at a source texel at most `slack` texels away on each axis.
fn check_moved(
    scene: &Scene,
    t: TextureId,
    times: &[f64],
    slack: i64,
    exact: impl Fn(f64, u32, (f64, f64)) -> (f64, f64),
) -> Moved {
    let texture = scene.textures[t.0 as usize].texture.clone();
    let mut c = cache();
    let mut r = Renderer::new(scene, RenderOptions::default()).unwrap();
    let mut found = Moved::default();
    for &seconds in times {
        let (_, requests) = frame(&mut r, &mut c, seconds);
        for q in requests
            .iter()
            .filter(|q| scene.pieces[q.key.piece() as usize].texture == t)
        {
            assert_ne!(q.key.variant(), 0, "a moving stage is a variant");
            let (p, m) = (q.key.piece(), q.key.mip());
            let level = texture.level(m as usize).unwrap();
            let (lw, lh) = (f64::from(level.width()), f64::from(level.height()));
            let rect = rect_at_mip(&scene.pieces[p as usize].rect, m);
            assert_eq!((q.width, q.height), (rect.width, rect.height));
            let texels = cached(&c, q.key);
            found.surfaces += 1;
            for j in 0..u32::from(rect.height) {
                for i in 0..u32::from(rect.width) {
                    let (x, y) = (
                        i64::from(rect.su) + i64::from(i),
                        i64::from(rect.sv) + i64::from(j),
                    );
                    let st = ((x as f64 + 0.5) / lw, (y as f64 + 0.5) / lh);
                    let (s1, t1) = exact(seconds, p, st);
                    let src = ((s1 * lw).floor() as i64, (t1 * lh).floor() as i64);
                    let got = texels[(j * u32::from(rect.width) + i) as usize];
                    let at = |d: (i64, i64)| {
                        texel_under_light(scene, p, &texture, m, (src.0 + d.0, src.1 + d.1), (i, j))
                    };
                    found.texels += 1;
                    found.moved += u64::from(src != (x, y));
                    if got == at((0, 0)) {
                        found.exact += 1;
                        continue;
                    }
                    let near = (-slack..=slack)
                        .flat_map(|dy| (-slack..=slack).map(move |dx| (dx, dy)))
                        .any(|d| got == at(d));
                    assert!(
                        near,
                        "{seconds} s: {:?} texel ({i}, {j}) is no texel within {slack} of {src:?}",
                        q.key
                    );
                }
            }
        }
    }
    assert!(found.surfaces > 0, "the moving texture is seen");
    found
}

/// `scene` with texture `t`'s base stage given the `tcMod`s `mods`.
fn with_mods(t: TextureId, mods: Vec<TcMod>) -> Scene {
    let mut scene = builtin().0.clone();
    scene.textures[t.0 as usize].tc_mods = mods;
    scene
}

/// `(s, t)` turned by `degrees` about the texture's centre, as Quake 3's
/// `tcMod rotate` turns texture coordinates.
fn turned((s, t): (f64, f64), degrees: f64) -> (f64, f64) {
    let (sin, cos) = degrees.to_radians().sin_cos();
    let (ds, dt) = (s - 0.5, t - 0.5);
    (0.5 + cos * ds - sin * dt, 0.5 + sin * ds + cos * dt)
}

#[test]
fn a_rotated_stage_is_its_texture_turned_about_its_centre() {
    let t = most_seen_texture(&builtin().0);
    // 90 degrees a second: Quake 3 turns the coordinates by -90 t degrees.
    let scene = with_mods(t, vec![TcMod::Rotate(90.0)]);
    let exact = |seconds: f64, _, st| turned(st, -90.0 * seconds);
    // Whole quarter turns are steps of every rotation's quantization:
    // exactly the turned texture.
    let quarter = check_moved(&scene, t, &[0.0, 1.0, 2.0, 3.0, 5.0], 0, exact);
    assert_eq!(quarter.exact, quarter.texels);
    assert!(quarter.moved * 2 > quarter.texels, "{quarter:?}");
    // Between: at most about a texel off the exact turn.
    let between = check_moved(&scene, t, &[0.3, 1.37, 2.9], 1, exact);
    assert!(between.moved * 2 > between.texels, "{between:?}");
    assert!(between.exact * 4 >= between.texels * 3, "{between:?}");
}

#[test]
fn a_stretched_stage_is_its_texture_scaled_about_its_centre() {
    let t = most_seen_texture(&builtin().0);
    // A square wave of 2 then 1: the coordinates scaled by 1/2, then by 1.
    let square = Wave {
        func: WaveFunc::Square,
        base: 1.5,
        amplitude: 0.5,
        phase: 0.0,
        frequency: 1.0,
    };
    let scene = with_mods(t, vec![TcMod::Stretch(square)]);
    let exact = |seconds: f64, _, (s, t): (f64, f64)| {
        let p = 1.0 / square.at(seconds);
        (0.5 + p * (s - 0.5), 0.5 + p * (t - 0.5))
    };
    let halves = check_moved(&scene, t, &[0.25, 0.75, 1.1, 1.6], 0, exact);
    assert_eq!(halves.exact, halves.texels);
    assert!(halves.moved > 0);
    // A sine: the factor quantized, about a texel off at most.
    let sine = Wave {
        func: WaveFunc::Sin,
        base: 1.0,
        amplitude: 0.2,
        ..square
    };
    let scene = with_mods(t, vec![TcMod::Scale([2.0, 2.0]), TcMod::Stretch(sine)]);
    let exact = |seconds: f64, _, (s, t): (f64, f64)| {
        // The texel map holds the scale already (the chain starts from
        // the surface's coordinates over it): after the scale, they are
        // the surface's own.
        let p = 1.0 / sine.at(seconds);
        (0.5 + p * (s - 0.5), 0.5 + p * (t - 0.5))
    };
    let sin = check_moved(&scene, t, &[0.1, 0.4, 0.9], 1, exact);
    assert!(
        sin.moved * 2 > sin.texels && sin.exact * 4 >= sin.texels * 3,
        "{sin:?}"
    );
}

#[test]
fn a_turbulent_stage_is_its_texture_waved_by_world_position() {
    let (base, _) = builtin();
    let t = most_seen_texture(base);
    let turb = Wave {
        func: WaveFunc::Sin,
        base: 0.0,
        amplitude: 0.05,
        phase: 0.125,
        frequency: 0.5,
    };
    let scene = with_mods(t, vec![TcMod::Turb(turb)]);
    let size = {
        let x = &scene.textures[t.0 as usize].texture;
        (f64::from(x.width()), f64::from(x.height()))
    };
    let exact = |seconds: f64, piece: u32, (s, t): (f64, f64)| {
        // The texel's centre in the world (texel space at mip 0).
        let w = world_of(&scene, piece, s * size.0, t * size.1);
        let now = 0.125 + 0.5 * seconds;
        let wave = |x: f64| 0.05 * (std::f64::consts::TAU * (x / 1024.0 + now)).sin();
        (s + wave(w.x + w.z), t + wave(w.y))
    };
    let found = check_moved(&scene, t, &[0.0, 0.5, 1.3], 1, exact);
    assert!(found.moved * 2 > found.texels, "{found:?}");
    assert!(found.exact * 4 >= found.texels * 3, "{found:?}");
}

#[test]
fn a_wave_coloured_stage_scales_its_texture_before_the_light() {
    let (base, _) = builtin();
    let t = most_seen_texture(base);
    let mut scene = base.clone();
    // A sawtooth from 0 to 1 a second: 8/32 at 0.25 s, 0.8 → 26/32 at 0.8 s.
    scene.textures[t.0 as usize].rgb_wave = Some(Wave {
        func: WaveFunc::Sawtooth,
        base: 0.0,
        amplitude: 1.0,
        phase: 0.0,
        frequency: 1.0,
    });
    let texture = scene.textures[t.0 as usize].texture.clone();
    let mut c = cache();
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let mut keys: BTreeSet<SurfaceKey> = BTreeSet::new();
    for (seconds, k) in [(0.25, 8u16), (0.8, 26), (1.25, 8), (1.999, 32)] {
        let (_, requests) = frame(&mut r, &mut c, seconds);
        let mut seen = 0;
        for q in requests
            .iter()
            .filter(|q| scene.pieces[q.key.piece() as usize].texture == t)
        {
            seen += 1;
            assert_ne!(q.key.variant(), 0);
            let m = q.key.mip();
            let level = texture.level(m as usize).unwrap();
            let piece = &scene.pieces[q.key.piece() as usize];
            let rect = rect_at_mip(&piece.rect, m);
            let (w, h) = (u32::from(rect.width), u32::from(rect.height));
            let scaled = |c: u16| (c * k + 16) >> 5;
            let tinted: Vec<Rgb565> = (0..i64::from(h))
                .flat_map(|y| (0..i64::from(w)).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let c = level.texel_wrapped(i64::from(rect.su) + x, i64::from(rect.sv) + y);
                    Rgb565::from_channels(scaled(c.r5()), scaled(c.g6()), scaled(c.b5()))
                })
                .collect();
            let apart = MipLevel::from_texels(w, h, tinted).unwrap();
            let light = &scene.illumination[q.key.piece() as usize];
            let req = BlendRequest {
                u0: 0,
                v0: 0,
                ..BlendRequest::whole(&texture, light, m, 0, 0, w, h)
            };
            let mut want = vec![Rgb565::BLACK; (w * h) as usize];
            blend_texels_reference(&req, &apart, &mut want, w as usize).unwrap();
            assert_eq!(
                cached(&c, q.key),
                want,
                "{seconds} s: {:?} at {k}/32",
                q.key
            );
            if k < 32 {
                assert_ne!(want, reference(&scene, q.key, &texture, light, (0, 0)));
            }
            keys.insert(q.key);
        }
        assert!(seen > 0);
    }
    // 0.25 s and 1.25 s are one state: the second cycle finds its keys.
    let (stats, _) = frame(&mut r, &mut c, 2.25);
    assert_eq!((stats.misses, stats.hits), (0, stats.requests));
}

/// A rotation's cycle is a bounded set of keys: frames at the same times of
/// two turns make the same requests, the second turn all hits.
#[test]
fn a_rotation_cycle_is_a_bounded_set_of_keys_that_comes_back() {
    let t = most_seen_texture(&builtin().0);
    // A turn in 8 s, looked at 40 times a turn.
    let scene = with_mods(t, vec![TcMod::Rotate(45.0), TcMod::Scroll([0.0, 0.25])]);
    let mut c = cache();
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let times: Vec<f64> = (0..40).map(|k| f64::from(k) * 0.2).collect();
    let mut first = Vec::new();
    let mut keys: BTreeMap<u32, BTreeSet<SurfaceKey>> = BTreeMap::new();
    for &s in &times {
        let (_, q) = frame(&mut r, &mut c, s);
        for q in &q {
            keys.entry(q.key.piece()).or_default().insert(q.key);
        }
        first.push(q);
    }
    for (k, &s) in times.iter().enumerate() {
        let (stats, q) = frame(&mut r, &mut c, s + 8.0);
        assert_eq!(q, first[k], "{s} s and a turn later");
        assert_eq!((stats.misses, stats.hits), (0, stats.requests), "{s} s");
    }
    let moving = keys
        .iter()
        .filter(|(p, _)| scene.pieces[**p as usize].texture == t)
        .map(|(_, k)| k.len())
        .max()
        .unwrap();
    assert!(
        (2..=40).contains(&moving),
        "{moving} keys a piece in a turn"
    );
}

/// `--animate false`: every request is the still scene's, whatever the
/// stages do.
#[test]
fn not_animated_every_stage_is_still() {
    let (base, _) = builtin();
    let t = most_seen_texture(base);
    let mut scene = with_mods(
        t,
        vec![
            TcMod::Rotate(30.0),
            TcMod::Stretch(Wave {
                func: WaveFunc::Sin,
                base: 1.0,
                amplitude: 0.1,
                phase: 0.0,
                frequency: 1.0,
            }),
            TcMod::Turb(Wave {
                func: WaveFunc::Sin,
                base: 0.0,
                amplitude: 0.1,
                phase: 0.0,
                frequency: 1.0,
            }),
        ],
    );
    for tex in &mut scene.textures {
        tex.rgb_wave = Some(Wave {
            func: WaveFunc::Triangle,
            base: 0.5,
            amplitude: 0.5,
            phase: 0.0,
            frequency: 1.0,
        });
    }
    let still = RenderOptions {
        animate: false,
        ..RenderOptions::default()
    };
    let mut a = Renderer::new(base, still).unwrap();
    let mut b = Renderer::new(&scene, still).unwrap();
    let (mut ca, mut cb) = (cache(), cache());
    for s in [0.0, 0.4, 1.7] {
        let (_, qa) = frame(&mut a, &mut ca, s);
        let (_, qb) = frame(&mut b, &mut cb, s);
        assert_eq!(qa, qb, "{s} s");
        assert!(qb.iter().all(|q| q.key.variant() == 0));
        for q in &qb {
            assert_eq!(cached(&ca, q.key), cached(&cb, q.key));
        }
    }
    // Animated, every piece changes (every texture's colour waves).
    let mut r = Renderer::new(&scene, RenderOptions::default()).unwrap();
    let (_, q) = frame(&mut r, &mut cache(), 0.4);
    assert!(q.iter().all(|q| q.key.variant() != 0));
}
