//! The real-map data for tests, found or not in one place.
//!
//! Tests that need OpenArena's maps (Debian's packages, see the crate
//! README) call [`openarena_base`]. On a machine without the data they skip,
//! saying so on stderr; where `SURFCACHE_REQUIRE_DATA=1` is set (CI, which
//! installs the packages) a missing data set fails the test instead, so
//! that a failed install cannot pass as a run of skipped tests.

use std::path::PathBuf;

use crate::files::SearchPath;
use crate::load::default_base;

/// The environment variable that turns a skip for missing data into a
/// failure.
pub const REQUIRE_DATA_ENV: &str = "SURFCACHE_REQUIRE_DATA";

/// The base folder of OpenArena's pk3 files ([`default_base`]) if it holds
/// `pak1-maps.pk3`, the 50 maps the real-map tests use. Otherwise `None`,
/// after a line on stderr naming `test` — or a panic where
/// [`REQUIRE_DATA_ENV`] is `1`.
pub fn openarena_base(test: &str) -> Option<PathBuf> {
    let base = default_base(None);
    if let Some(b) = base.as_ref().filter(|b| b.join("pak1-maps.pk3").is_file()) {
        return Some(b.clone());
    }
    let looked = base.map_or_else(
        || "no base folder (set SURFCACHE_BASE or install the packages)".to_string(),
        |b| format!("no pak1-maps.pk3 in {}", b.display()),
    );
    let required = std::env::var_os(REQUIRE_DATA_ENV).is_some_and(|v| v == "1");
    assert!(
        !required,
        "{test}: {REQUIRE_DATA_ENV}=1 but the OpenArena data is missing: {looked}"
    );
    eprintln!(
        "{test} skipped: OpenArena's maps not found ({looked}); install openarena-081-maps \
         openarena-081-textures openarena-data openarena-081-misc"
    );
    None
}

/// `map` loaded as a scene with the default options, from
/// [`openarena_base`] (`None` where that skips).
///
/// # Panics
/// If the map does not load: the data is there.
pub fn openarena_scene(test: &str, map: &str) -> Option<crate::Scene> {
    let base = openarena_base(test)?;
    let assets = crate::Assets::open(base).unwrap_or_else(|e| panic!("{test}: {e}"));
    let (scene, _) = assets
        .load_scene(map, &crate::LoadOptions::default())
        .unwrap_or_else(|e| panic!("{test}: {map}: {e}"));
    Some(scene)
}

/// The names of the maps in `base`'s `pak1-maps.pk3` (as `maps/NAME.bsp`
/// lists them), in the archive's sorted order.
///
/// # Panics
/// If the archive cannot be read: [`openarena_base`] found it.
pub fn pak1_maps(base: &std::path::Path) -> Vec<String> {
    let mut pak1 = SearchPath::empty(Default::default());
    pak1.add_archive(&base.join("pak1-maps.pk3"))
        .unwrap_or_else(|e| panic!("pak1-maps.pk3: {e}"));
    pak1.list("maps/", ".bsp")
        .iter()
        .map(|p| {
            p.trim_start_matches("maps/")
                .trim_end_matches(".bsp")
                .to_string()
        })
        .collect()
}
