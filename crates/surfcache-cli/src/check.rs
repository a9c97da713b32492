//! `surfcache check`: a replay's log read against its trace and pages.

use std::fs::File;
use std::io::{BufReader, Write};
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use surfcache_replay::{check_log, read_log, read_pages};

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
    /// The `--json` summary of the replay, compared with the recount.
    #[arg(long)]
    pub summary: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let trace = load_trace(&args.trace)?;
    let open = |p: &PathBuf| -> Result<BufReader<File>> {
        Ok(BufReader::new(
            File::open(p).with_context(|| format!("opening {}", p.display()))?,
        ))
    };
    let pages =
        read_pages(open(&args.pages)?).with_context(|| format!("in {}", args.pages.display()))?;
    let events =
        read_log(open(&args.log)?).with_context(|| format!("in {}", args.log.display()))?;
    let rc =
        check_log(&trace, &pages, &events).with_context(|| format!("in {}", args.log.display()))?;
    if let Some(path) = &args.summary {
        let s: serde_json::Value = serde_json::from_reader(open(path)?)
            .with_context(|| format!("reading {}", path.display()))?;
        for (field, value) in [
            ("requests", trace.len() as u64),
            ("hits", rc.hits),
            ("misses", rc.misses),
            ("rejects", rc.rejects),
            ("evictions", rc.evictions),
            ("texels_built", rc.texels_built),
            ("pages", pages.len() as u64),
        ] {
            match s.get(field) {
                None => bail!("summary has no field `{field}` (the log recounts {value})"),
                Some(got) if got.as_u64() != Some(value) => {
                    bail!("summary field `{field}` is {got}, the log recounts {value}")
                }
                Some(_) => {}
            }
        }
    }
    writeln!(
        std::io::stdout().lock(),
        "ok: {} requests, {} hits, {} misses, {} rejects, {} evictions, {} moves, {} texels built, {} live",
        trace.len(),
        rc.hits,
        rc.misses,
        rc.rejects,
        rc.evictions,
        rc.moves,
        rc.texels_built,
        rc.live
    )?;
    Ok(())
}
