//! The IBSP reader on arbitrary bytes: an error or a map, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = surfcache_world::bsp::Bsp::parse(data);
});
