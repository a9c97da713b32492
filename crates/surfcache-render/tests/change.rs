//! Surfaces that change (`surfcache_render::change`), on the built-in
//! scene with an animation, a scroll or the carried light added: each
//! surface's cached texels against a reference blended apart, the keys of
//! what changes against those of what does not, and the hits when a state
//! comes back.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::OnceLock;

use surfcache::CacheConfig;
use surfcache_render::change::LIGHT_STEP;
use surfcache_render::{
    Cache, Camera, DynamicLight, Frame, FrameStats, RenderOptions, Renderer, SurfaceKey,
    SurfaceRequest, rect_at_mip,
};
use surfcache_texels::{BlendRequest, IlluminationMap, Rgb565, Texture, blend_reference};
use surfcache_world::glam::{DMat3, DVec3, Vec3};
use surfcache_world::{
    Animation, BuiltinOptions, CameraPath, CameraPose, Scene, SceneTexture, TextureId,
    builtin_scene,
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
    r.set_time(seconds);
    let mut f = Frame::new(W, H);
    let stats = r
        .render(Some(cache), &Camera::new(pose(), W, H), &mut f)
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
    let light = DynamicLight::new([255.0, 200.0, 120.0], 150.0).unwrap();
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
    // The light at the centre of the camera's cell of the light's grid.
    let at = ((pose().position / LIGHT_STEP).floor() + 0.5) * LIGHT_STEP;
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
