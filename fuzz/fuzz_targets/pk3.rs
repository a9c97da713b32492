//! A pk3 (zip) archive from arbitrary bytes, opened and every member read
//! under the reader's byte limits: errors, never panics or huge allocations.
#![no_main]

use libfuzzer_sys::fuzz_target;
use surfcache_world::{ReadLimits, SearchPath};

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("surfcache-fuzz-pk3-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("input.pk3");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let mut search = SearchPath::empty(ReadLimits::default());
    if search.add_archive(&path).is_ok() {
        for name in search.list("", "") {
            let _ = search.read(&name);
        }
    }
});
