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
    /// Re-map every face to square texels at this density (texels per
    /// world unit, in (0, 16]) instead of the map's own mapping.
    #[arg(long, value_parser = parse_density)]
    pub ideal_density: Option<f32>,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `--ideal-density`: in (0, the loader's largest density].
fn parse_density(s: &str) -> Result<f32, String> {
    let max = LoadOptions::default().max_density;
    match s.parse::<f32>() {
        Ok(d) if d > 0.0 && d <= max => Ok(d),
        _ => Err(format!(
            "`{s}` is not a density in (0, {max}] texels per world unit"
        )),
    }
}

/// Runs `surfcache inspect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let map = MapArg::parse(&args.map)?;
    let assets = map.open_assets(args.base.as_deref())?;
    let options = LoadOptions {
        density: args
            .ideal_density
            .map_or(DensityMode::Native, DensityMode::Ideal),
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
