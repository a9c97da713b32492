//! `surfcache maps [--base DIR] [--json]`: the map names a base folder
//! holds (`maps/NAME.bsp` in its `.pk3` files or loose beside them), the
//! names `run`, `trace`, `view`, `inspect` and `sweep` take.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;

/// Flags of `surfcache maps`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder of `.pk3` files (default: `$SURFCACHE_BASE`, else
    /// Debian's OpenArena folder if it exists).
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// Print one JSON object `{"base": DIR, "maps": [NAME, …]}` instead of
    /// one name a line.
    #[arg(long)]
    pub json: bool,
}

#[derive(serde::Serialize)]
struct Listing<'a> {
    base: String,
    maps: &'a [String],
}

/// Runs `surfcache maps`.
pub fn run(args: Args) -> Result<()> {
    let (base, assets) = crate::map::open_base(args.base.as_deref(), "to list the maps of")?;
    let mut names = assets.map_names();
    names.sort();
    names.dedup();
    let mut out = crate::output::stdout();
    if args.json {
        let listing = Listing {
            base: base.display().to_string(),
            maps: &names,
        };
        serde_json::to_writer(&mut out, &listing)?;
        writeln!(out)?;
    } else {
        for name in &names {
            writeln!(out, "{name}")?;
        }
        if names.is_empty() {
            note!("{} holds no maps/*.bsp", base.display());
        }
    }
    out.flush()?;
    Ok(())
}
