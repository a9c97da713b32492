//! The IBSP reader on arbitrary bytes, and the preparation step (polygons
//! in texel space, density, splitting) on whatever it accepts: an error or
//! a map, never a panic, a hang or an allocation the bytes do not justify.
#![no_main]

use libfuzzer_sys::fuzz_target;
use surfcache_world::{Assets, LoadOptions};

fuzz_target!(|data: &[u8]| {
    if let Ok(bsp) = surfcache_world::bsp::Bsp::parse(data) {
        let assets = Assets::none();
        let _ = assets.prepare_bsp("fuzz".into(), bsp, &LoadOptions::default());
    }
});
