//! `surfcache check`: a replay's log read against its trace and pages, and
//! its summary against the recount of the log. The rules are those of
//! `FORMATS.md`.

use std::fs::File;
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use surfcache_replay::{Geometry, PageRow, Recount, check_log, read_log, read_pages};

use crate::replay::load_trace;

/// Flags of `surfcache check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The trace that was replayed.
    pub trace: PathBuf,
    /// The pages file the replay wrote.
    #[arg(long)]
    pub pages: PathBuf,
    /// The event log the replay wrote.
    #[arg(long)]
    pub log: PathBuf,
    /// The `--json` summary of the replay, compared with the recount
    /// (counts, `cache_texels` against the pages, `mean_waste_pct` against
    /// the waste recounted from the pages the log divides).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Read each page as a 2-D atlas (the peers etagere, etagere-bucketed,
    /// guillotiere, rows): surfaces at any row, no divisions, waste not
    /// recounted.
    #[arg(long)]
    pub atlas: bool,
}

/// How far the summary's `mean_waste_pct` may be from the recount: both are
/// the same sum of the same per-frame figures, so only float rounding (of a
/// figure written as text and read back) separates them.
const WASTE_TOLERANCE_PCT: f64 = 1e-9;

pub fn run(args: Args) -> Result<()> {
    let trace = load_trace(&args.trace)?;
    let pages =
        read_pages(open(&args.pages)?).with_context(|| format!("in {}", args.pages.display()))?;
    let events =
        read_log(open(&args.log)?).with_context(|| format!("in {}", args.log.display()))?;
    let geometry = if args.atlas {
        Geometry::Atlas
    } else {
        Geometry::Pages
    };
    let rc = check_log(&trace, &pages, &events, geometry)
        .map_err(|mut e| {
            if !args.atlas && e.why.contains("top row") {
                e.why += " (if the pages are 2-D atlases, as a peer's are, pass --atlas)";
            }
            e
        })
        .with_context(|| format!("in {}", args.log.display()))?;
    if let Some(path) = &args.summary {
        check_summary(path, trace.len() as u64, &pages, &rc)?;
    }
    writeln!(
        crate::output::stdout(),
        "ok: {} requests, {} hits, {} misses, {} rejects, {} evictions, {} moves \
         ({} texels), {} divisions, {} texels built, {} stored rotated, {} live",
        trace.len(),
        rc.hits,
        rc.misses,
        rc.rejects,
        rc.evictions,
        rc.moves,
        rc.moved_texels,
        rc.divisions,
        rc.texels_built,
        rc.rotated,
        rc.live
    )?;
    Ok(())
}

/// `path` opened for buffered reading, or an error naming it.
fn open(path: &Path) -> Result<BufReader<File>> {
    Ok(BufReader::new(
        File::open(path).with_context(|| format!("opening {}", path.display()))?,
    ))
}

/// Compares the replay's `--json` summary at `path` with the log's recount
/// `rc` of `requests` requests over `pages`: the contract's fields must be
/// there and agree; `moves`, `moved_texels` and `divisions` must agree where
/// present; `cache_texels` must be the pages' texels and `mean_waste_pct`
/// the recount's within [`WASTE_TOLERANCE_PCT`].
fn check_summary(path: &Path, requests: u64, pages: &[PageRow], rc: &Recount) -> Result<()> {
    let s: serde_json::Value = serde_json::from_reader(open(path)?)
        .with_context(|| format!("reading {}", path.display()))?;
    let field = |name: &str| s.get(name).and_then(serde_json::Value::as_u64);
    for (name, value) in [
        ("requests", requests),
        ("hits", rc.hits),
        ("misses", rc.misses),
        ("rejects", rc.rejects),
        ("evictions", rc.evictions),
        ("texels_built", rc.texels_built),
        ("pages", pages.len() as u64),
    ] {
        match s.get(name) {
            None => bail!(
                "{}: no field `{name}` (the log recounts {value})",
                path.display()
            ),
            Some(got) if got.as_u64() != Some(value) => bail!(
                "{}: field `{name}` is {got}, the log recounts {value}",
                path.display()
            ),
            Some(_) => {}
        }
    }
    // Beyond the fixed fields of the contract: compared where present.
    for (name, value) in [
        ("moves", rc.moves),
        ("moved_texels", rc.moved_texels),
        ("divisions", rc.divisions),
    ] {
        if let Some(got) = field(name)
            && got != value
        {
            bail!(
                "{}: field `{name}` is {got}, the log recounts {value}",
                path.display()
            );
        }
    }
    let Some(cache) = field("cache_texels") else {
        bail!("{}: no field `cache_texels`", path.display());
    };
    if !pages.is_empty() {
        let paged: u64 = pages
            .iter()
            .map(|p| u64::from(p.width) * u64::from(p.height))
            .sum();
        if paged != cache {
            bail!(
                "{}: field `cache_texels` is {cache}, the pages add up to {paged}",
                path.display()
            );
        }
    }
    if let Some(recount) = rc.mean_waste_pct(cache) {
        match s.get("mean_waste_pct") {
            Some(got)
                if got
                    .as_f64()
                    .is_some_and(|g| (g - recount).abs() <= WASTE_TOLERANCE_PCT) => {}
            got => bail!(
                "{}: field `mean_waste_pct` is {}, the log recounts {recount} \
                 (waste against the height of each surface's page)",
                path.display(),
                got.map_or_else(|| "missing".to_string(), ToString::to_string)
            ),
        }
    }
    Ok(())
}
