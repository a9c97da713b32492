//! `surfcache inspect MAP`: what the preparation step makes of one map.

use std::path::PathBuf;

use surfcache_world::inspect::InspectReport;
use surfcache_world::{DensityMode, LoadOptions};

use crate::map::MapArg;

/// Arguments of `surfcache inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A `.bsp` file, or a map name (`oa_dm1`) looked up as `maps/NAME.bsp`
    /// in the base folder.
    pub map: String,
    /// The folder of `.pk3` files (default: `$SURFCACHE_BASE`, else
    /// Debian's OpenArena folder if it exists).
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// Texel density: `native` (the map's own mapping) or `ideal:D` (every
    /// face re-mapped to square texels at D texels per world unit).
    #[arg(long, default_value = "native", value_parser = crate::options::parse_density)]
    pub density: DensityMode,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs `surfcache inspect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let map = MapArg::parse(&args.map)?;
    let assets = map.open_assets(args.base.as_deref())?;
    let options = LoadOptions {
        density: args.density,
        illumination: false,
        ..LoadOptions::default()
    };
    let prepared = assets.prepare(&map.as_loader_arg(), &options)?;
    let scripted = prepared
        .bsp
        .shaders
        .iter()
        .filter(|s| assets.shaders().get(&s.name).is_some())
        .count() as u64;
    let report = InspectReport::new(&prepared, scripted);
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        out.write_all(report.to_text().as_bytes())?;
    }
    out.flush()?;
    Ok(())
}
