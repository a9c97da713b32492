//! The trace parser on arbitrary bytes: an error or a trace, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(trace) = surfcache_replay::read_trace(data) {
        assert!(trace.windows(2).all(|w| w[0].frame <= w[1].frame));
        assert!(trace.iter().all(|r| (1..=256).contains(&r.width) && (1..=256).contains(&r.height)));
    }
    let _ = surfcache_replay::read_log(data);
    let _ = surfcache_replay::read_pages(data);
});
