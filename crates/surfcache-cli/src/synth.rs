//! `surfcache synth`: a synthetic fly-through trace.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result};
use surfcache_replay::{SynthParams, synth, write_trace};

/// Flags of `surfcache synth`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write the trace.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the generator.
    #[arg(long, default_value = "1")]
    pub seed: u64,
    /// Frames of the fly-through.
    #[arg(long, default_value = "2000", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub frames: u32,
    /// Surfaces in the field.
    #[arg(long, default_value = "3300", value_parser = clap::value_parser!(u32).range(1..=10_000_000))]
    pub surfaces: u32,
}

pub fn run(args: Args) -> Result<()> {
    let trace = synth(&SynthParams {
        seed: args.seed,
        frames: args.frames,
        surfaces: args.surfaces,
    });
    let file =
        File::create(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    write_trace(BufWriter::new(file), &trace)
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {} requests in {} frames to {}",
        trace.len(),
        args.frames,
        args.out.display()
    );
    Ok(())
}
