//! The blend benchmark's destination is laid out as the cache lays out its
//! arena: one definition of the row pitch, checked here against the other.

use surfcache::CacheConfig;
use surfcache_texels::measure::SLOT_STRIDE;

#[test]
fn the_benchmark_blends_at_the_cache_default_pitch() {
    assert_eq!(SLOT_STRIDE, CacheConfig::default().stride());
}
