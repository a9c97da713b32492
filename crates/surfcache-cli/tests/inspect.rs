//! `surfcache inspect MAP --scene`: what preparing a real map costs.

mod common;

use common::{ok, surfcache};

#[test]
fn inspect_scene_reports_the_preparation_cost() {
    let Some(base) = surfcache_world::test_data::openarena_base("inspect_scene") else {
        return;
    };
    let base = base.to_str().unwrap();
    let json = ok(&surfcache(&[
        "inspect", "oa_dm1", "--base", base, "--scene", "--json",
    ]));
    let r: serde_json::Value = serde_json::from_str(&json).unwrap();
    let c = &r["preparation"];
    let seconds = c["seconds"].as_f64().unwrap();
    let parts = ["prepare_seconds", "scene_seconds", "tour_seconds"]
        .map(|k| c[k].as_f64().unwrap_or_else(|| panic!("{k} in {c}")));
    assert!(parts.iter().all(|&p| p >= 0.0) && parts.iter().sum::<f64>() <= seconds + 1e-6);
    // The preparation bounds (5 s, 600 MB) with room for a loaded machine: a
    // regression to the old cost (seconds and hundreds of MB on the large
    // maps) shows as memory first, which load does not change.
    assert!(seconds < 20.0, "{c}");
    if cfg!(target_os = "linux") {
        let rss = c["peak_rss_mb"].as_f64().unwrap();
        assert!(rss > 1.0 && rss < 600.0, "{c}");
        assert!(c["cpu_seconds"].as_f64().unwrap() >= 0.0, "{c}");
    }
    assert!(c["light_samples"].as_u64().unwrap() > 0, "{c}");
    assert!(c["texture_texels"].as_u64().unwrap() > 0, "{c}");
    // Without --scene, only the preparation step runs and nothing is timed.
    let json = ok(&surfcache(&["inspect", "oa_dm1", "--base", base, "--json"]));
    let r: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(r.get("preparation").is_none());
    let text = ok(&surfcache(&[
        "inspect", "oa_dm1", "--base", base, "--scene",
    ]));
    assert!(text.contains("preparation: "), "{text}");
}
