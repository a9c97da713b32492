//! Rewrites an OpenArena map as other games ship theirs (see
//! `surfcache_world::fixtures`): `rewrite_map BASE MAP OUT LAYOUT [SPAWNS]`
//! with LAYOUT one of `external`, `deluxe`, `deluxe-key`, `512`, `missing`
//! and SPAWNS one of `all` (the default), `one`, `none`. OUT becomes a base
//! folder for `surfcache --base OUT`.

use std::process::ExitCode;

use surfcache_world::Assets;
use surfcache_world::fixtures::{Layout, Spawns, rewrite_map};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: rewrite_map BASE MAP OUT external|deluxe|deluxe-key|512|missing [all|one|none]";
    let (Some(base), Some(map), Some(out), Some(layout)) =
        (args.first(), args.get(1), args.get(2), args.get(3))
    else {
        eprintln!("{usage}");
        return ExitCode::from(2);
    };
    let layout = match layout.as_str() {
        "external" => Layout::External,
        "deluxe" => Layout::Deluxe { key: false },
        "deluxe-key" => Layout::Deluxe { key: true },
        "512" => Layout::Scaled { scale: 4 },
        "missing" => Layout::Missing,
        other => {
            eprintln!("unknown layout `{other}`; {usage}");
            return ExitCode::from(2);
        }
    };
    let spawns = match args.get(4).map_or("all", String::as_str) {
        "all" => Spawns::All,
        "one" => Spawns::One,
        "none" => Spawns::None,
        other => {
            eprintln!("unknown spawn choice `{other}`; {usage}");
            return ExitCode::from(2);
        }
    };
    let result = Assets::open(base)
        .and_then(|assets| rewrite_map(&assets, map, out.as_ref(), layout, spawns));
    match result {
        Ok(r) => {
            println!(
                "{}: map {} with {} light-map files, {} images and scripts copied",
                r.base.display(),
                r.map,
                r.lightmap_files,
                r.copied
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
