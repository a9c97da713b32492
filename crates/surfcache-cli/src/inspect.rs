//! `surfcache inspect MAP`: what the preparation step makes of one map.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use surfcache_world::inspect::{InspectReport, PreparationCost};
use surfcache_world::tour::scene_tour;
use surfcache_world::{DensityMode, LoadOptions};

use crate::map::MapArg;

/// Arguments of `surfcache inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A `.bsp` file, or a map name (`oa_dm1`) looked up as `maps/NAME.bsp`
    /// in the base folder (`surfcache maps` lists them); `builtin`, the
    /// built-in scene, has no map file to report on.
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
    /// Also load the scene as `run` does (decode the textures, build the
    /// illumination maps and the camera tour) and report what the whole
    /// preparation cost: seconds per stage and the peak resident memory.
    #[arg(long)]
    pub scene: bool,
}

/// Runs `surfcache inspect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    let map = MapArg::parse(&args.map)?;
    if map == MapArg::Builtin {
        anyhow::bail!(
            "`builtin` is the built-in scene, made in code: it has no map file whose \
             preparation inspect could report (`surfcache run builtin` flies through it)"
        );
    }
    let assets = map.open_assets(args.base.as_deref())?;
    let options = LoadOptions {
        density: args.density,
        illumination: args.scene,
        ..LoadOptions::default()
    };
    let prepared = assets.prepare(&map.as_loader_arg(), &options)?;
    let prepared_at = start.elapsed();
    let scripted = prepared
        .bsp
        .shaders
        .iter()
        .filter(|s| assets.shaders().get(&s.name).is_some())
        .count() as u64;
    let mut report = InspectReport::new(&prepared, scripted);
    if args.scene {
        let name = prepared.name.clone();
        let (scene, _) = assets.finish(prepared, &options);
        let scene_at = start.elapsed();
        let (tour, _) =
            scene_tour(&scene).with_context(|| format!("map `{name}`: no camera tour"))?;
        let toured_at = start.elapsed();
        let mut cost = PreparationCost {
            seconds: toured_at.as_secs_f64(),
            prepare_seconds: prepared_at.as_secs_f64(),
            scene_seconds: (scene_at - prepared_at).as_secs_f64(),
            tour_seconds: (toured_at - scene_at).as_secs_f64(),
            cpu_seconds: PreparationCost::cpu_seconds(),
            peak_rss_mb: PreparationCost::peak_rss_bytes().map(|b| b as f64 / 1e6),
            tour_made_from: Some(tour.made_from),
            tour_stops: tour.stops as u64,
            ..PreparationCost::default()
        };
        cost.count_scene(&scene);
        report.preparation = Some(cost);
    }
    use std::io::Write;
    let mut out = crate::output::stdout();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        out.write_all(report.to_text().as_bytes())?;
    }
    out.flush()?;
    Ok(())
}
