//! `surfcache replay`: a trace through one allocator, with the pages, the
//! event log and the summary of `FORMATS.md`.

use std::fs::File;
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::builder::TypedValueParser as _;
use surfcache_peers::{AllocatorKind, BuildError};
use surfcache_replay::{
    ReplayAllocator, Request, Summary, read_trace, replay, write_log, write_pages,
};

use crate::options::{CacheArgs, DEFAULT_MB, UsageError};
use crate::output::Pending;

/// Flags of `surfcache replay`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The trace (CSV `frame,key,width,height`).
    pub trace: PathBuf,
    #[command(flatten)]
    pub cache: CacheArgs,
    /// The allocator: ours (kage, pow2), a reference (fluid-lru,
    /// fluid-belady), or a peer on one atlas of the same bytes.
    #[arg(long, default_value = "kage", value_parser = allocator_parser())]
    pub allocator: AllocatorKind,
    /// Write the pages (`page,y,height,width`) here.
    #[arg(long)]
    pub pages: Option<PathBuf>,
    /// Write the event log (`event,frame,key,page,x,y,width,height`) here.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Draw the pages at the end (the article's Figure 3) into this PNG
    /// (allocators kage and pow2).
    #[arg(long)]
    pub debugger: Option<PathBuf>,
}

/// Reads a trace file, naming it in errors.
pub fn load_trace(path: &Path) -> Result<Vec<Request>> {
    let file = File::open(path).with_context(|| format!("opening trace {}", path.display()))?;
    read_trace(BufReader::new(file)).with_context(|| format!("in {}", path.display()))
}

/// `--allocator`'s parser: the names of [`AllocatorKind::ALL`], listed in
/// the help and in the error for another.
pub fn allocator_parser() -> impl clap::builder::TypedValueParser<Value = AllocatorKind> {
    clap::builder::PossibleValuesParser::new(AllocatorKind::ALL.map(AllocatorKind::name))
        .map(|s| s.parse::<AllocatorKind>().expect("one of the listed names"))
}

/// Builds `kind` with the cache flags, a bad budget or shape being an
/// error naming the flags.
pub fn allocator(
    kind: AllocatorKind,
    cache: &CacheArgs,
    trace: &[Request],
) -> Result<Box<dyn ReplayAllocator>> {
    let config = cache.checked_config()?;
    let budget = config.budget_bytes;
    kind.build(config, trace).map_err(|e| match e {
        BuildError::Config(e) => cache.build_error(e, budget),
        BuildError::Size(e) => UsageError::new(
            format!(
                "--cache-mb {} with --allocator {kind}",
                surfcache::mib(budget)
            ),
            e.to_string(),
        )
        .into(),
    })
}

pub fn run(args: Args) -> Result<()> {
    // Flags and outputs first, then the work.
    args.cache.check(Some(DEFAULT_MB))?;
    args.cache.checked_config()?;
    if args.debugger.is_some() && !args.allocator.is_kage() {
        return Err(UsageError::new(
            format!("--debugger with --allocator {}", args.allocator),
            "the debugger draws the pages of kage or pow2 only",
        )
        .into());
    }
    let debugger = args.debugger.as_deref().map(Pending::create).transpose()?;
    let pages_out = args.pages.as_deref().map(Pending::create).transpose()?;
    let log_out = args.log.as_deref().map(Pending::create).transpose()?;
    let trace = load_trace(&args.trace)?;
    let mut alloc = allocator(args.allocator, &args.cache, &trace)?;
    let result = replay(alloc.as_mut(), &trace, args.log.is_some());
    if let (Some(path), Some(out)) = (&args.debugger, debugger) {
        // Replay again through the concrete cache, whose pages can be drawn.
        let config = args.cache.checked_config()?;
        let budget = config.budget_bytes;
        let mut kage = args
            .allocator
            .kage(config)
            .expect("checked: kage or pow2")
            .map_err(|e| args.cache.build_error(e, budget))?;
        replay(&mut kage, &trace, false);
        let atlas = kage.atlas();
        let drawn = crate::debugger::write_debugger(out, atlas.pages(), atlas.class_stats())?;
        note!(
            "drew {drawn} of {} pages to {}",
            atlas.pages().len(),
            path.display()
        );
    }
    if let (Some(path), Some(mut out)) = (&args.pages, pages_out) {
        write_pages(&mut out, &alloc.pages())
            .with_context(|| format!("writing {}", path.display()))?;
        out.commit()?;
    }
    if let (Some(path), Some(mut out)) = (&args.log, log_out) {
        write_log(&mut out, &result.events)
            .with_context(|| format!("writing {}", path.display()))?;
        out.commit()?;
    }
    // The size is not in the JSON summary (a fixed format): with `--json`,
    // a size nobody asked for is said on stderr.
    let size = CacheSizeUsed {
        mb: args.cache.fixed_mb()?,
        defaulted: args.cache.cache_mb.is_none(),
    };
    let mut out = crate::output::stdout();
    if args.json {
        if size.defaulted {
            note!("replay: a cache of {size}");
        }
        serde_json::to_writer(&mut out, &result.summary)?;
        writeln!(out)?;
    } else {
        print_summary(&mut out, &result.summary, size)?;
    }
    out.flush()?;
    Ok(())
}

/// The cache size a replay used, as the summary says it.
#[derive(Clone, Copy)]
struct CacheSizeUsed {
    /// MiB.
    mb: f64,
    /// No `--cache-mb`: the default.
    defaulted: bool,
}

impl std::fmt::Display for CacheSizeUsed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.defaulted {
            write!(f, "{} MiB, the default (--cache-mb MB sets it)", self.mb)
        } else {
            write!(f, "{} MiB (--cache-mb)", self.mb)
        }
    }
}

fn print_summary(out: &mut impl Write, s: &Summary, size: CacheSizeUsed) -> std::io::Result<()> {
    writeln!(out, "allocator        {}", s.allocator)?;
    writeln!(out, "frames           {}", s.frames)?;
    writeln!(out, "requests         {}", s.requests)?;
    writeln!(
        out,
        "hits             {} ({:.2} %)",
        s.hits,
        100.0 * s.hit_rate
    )?;
    writeln!(out, "misses           {}", s.misses)?;
    writeln!(out, "rejects          {}", s.rejects)?;
    writeln!(out, "evictions        {}", s.evictions)?;
    writeln!(
        out,
        "moves            {} ({} texels copied)",
        s.moves, s.moved_texels
    )?;
    writeln!(out, "divisions        {}", s.divisions)?;
    writeln!(out, "texels built     {}", s.texels_built)?;
    writeln!(out, "mean waste       {:.2} %", s.mean_waste_pct)?;
    writeln!(out, "mean free        {:.2} %", s.mean_free_pct)?;
    if s.mean_rounding_pct > 0.0 {
        writeln!(out, "mean rounding    {:.2} %", s.mean_rounding_pct)?;
    }
    writeln!(out, "cache size       {size}")?;
    writeln!(
        out,
        "cache            {} texels in {} pages",
        s.cache_texels, s.pages
    )?;
    writeln!(out, "ns per request   {:.1}", s.ns_per_request)
}
