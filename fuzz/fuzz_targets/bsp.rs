//! The IBSP reader on arbitrary bytes, and on whatever it accepts the whole
//! preparation to a rendered frame: the pieces (polygons in texel space,
//! density, splitting), `finish` (textures, illumination maps, the solid
//! grid), the camera tour, and one 32 × 24 frame at the tour's start. An
//! error or a picture, never a panic, a hang or an allocation the bytes do
//! not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;
use surfcache::CacheConfig;
use surfcache_render::{Cache, Camera, Frame, RenderOptions, Renderer};
use surfcache_world::{Assets, LoadOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(bsp) = surfcache_world::bsp::Bsp::parse(data) else {
        return;
    };
    let assets = Assets::none();
    let options = LoadOptions::default();
    let Ok(prepared) = assets.prepare_bsp("fuzz".into(), bsp, &options) else {
        return;
    };
    let (scene, _) = assets.finish(prepared, &options);
    let Ok((_, path)) = surfcache_world::tour::scene_tour(&scene) else {
        return;
    };
    let (Ok(mut cache), Ok(mut renderer)) = (
        Cache::new(CacheConfig::with_budget(1 << 20)),
        Renderer::new(&scene, RenderOptions::default()),
    ) else {
        return;
    };
    let mut frame = Frame::new(32, 24);
    if let Some(&pose) = path.frames(30.0, 1).first() {
        let _ = renderer.render(Some(&mut cache), &Camera::new(pose, 32, 24), &mut frame);
    }
});
