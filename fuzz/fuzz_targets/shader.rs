//! The shader-script and entity readers on arbitrary text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut table = surfcache_world::shader::ShaderTable::new();
    table.add_script(&text);
    let entities = surfcache_world::entities::parse_entities(&text);
    let _ = surfcache_world::entities::spawn_points(&entities);
    let _ = surfcache_world::entities::point_lights(&entities);
});
