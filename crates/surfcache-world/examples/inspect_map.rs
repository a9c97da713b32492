//! Prints the inspect report of maps (without the CLI): `inspect_map [MAP…]`;
//! no argument inspects every map of the base folder, one line each.

use std::time::Instant;

use surfcache_world::inspect::InspectReport;
use surfcache_world::{Assets, LoadOptions, default_base};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let base = default_base(None).ok_or("no base folder: set SURFCACHE_BASE")?;
    let assets = Assets::open(base)?;
    let maps: Vec<String> = std::env::args().skip(1).collect();
    let options = LoadOptions {
        illumination: false,
        ..LoadOptions::default()
    };
    if maps.is_empty() {
        for name in assets.map_names() {
            let t = Instant::now();
            let m = match assets.prepare(&name, &options) {
                Ok(m) => m,
                Err(e) => {
                    println!("{name:16} ERROR {e}");
                    continue;
                }
            };
            let r = InspectReport::new(&m, 0);
            println!(
                "{name:16} faces {:6} pieces {:6} area {:8.1}M p50 {:.2} max {:?} warn {:?} {:.0} ms",
                r.faces,
                r.pieces,
                r.texel_area_mip0 as f64 / 1e6,
                r.density.p50,
                r.max_piece,
                r.warnings,
                t.elapsed().as_secs_f64() * 1e3
            );
        }
    }
    for name in maps {
        let m = assets.prepare(&name, &options)?;
        print!("{}", InspectReport::new(&m, 0).to_text());
    }
    Ok(())
}
