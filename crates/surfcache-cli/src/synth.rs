//! `surfcache synth`: a synthetic fly-through trace.

use std::path::PathBuf;

use anyhow::Result;
use surfcache_replay::{SynthParams, synth};

use crate::output::Output;

/// Flags of `surfcache synth`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Where to write the trace (`-`: stdout).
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
    let out = Output::open(&args.out)?;
    let shown = Output::describe(&args.out);
    let trace = synth(&SynthParams {
        seed: args.seed,
        frames: args.frames,
        surfaces: args.surfaces,
    });
    out.write_trace(&shown, &trace)?;
    note!(
        "wrote {} requests in {} frames to {shown}",
        trace.len(),
        args.frames,
    );
    Ok(())
}
