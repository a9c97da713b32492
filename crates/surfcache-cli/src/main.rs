//! `surfcache`: the command-line front of the surface cache.
//!
//! Each subcommand lives in a module of its own; this file only parses the
//! command line and maps errors to exit codes (1 for a failed job, 2 for a bad
//! command line, 0 and silence for a closed pipe).
//!
//! No subcommand (`view` included) prints with `println!` or `eprintln!`,
//! which panic when the stream is closed: results go through
//! `output::stdout()`, a locked writer whose errors are returned (a closed
//! stdout ends the command quietly), and notes on stderr go through
//! `note!`, which drops a write to a closed stderr. An error is printed once
//! as `error: ` and its causes, each said once ([`describe`]).

/// A line on stderr; a closed stderr is not an error (nor a panic).
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod bench;
mod check;
mod debugger;
mod glyphs;
mod inspect;
mod map;
mod maps;
mod options;
mod output;
mod replay;
mod run;
mod sweep;
mod synth;
mod trace;
mod view;

/// The KAGE surface cache: replay traces, render maps, inspect, benchmark.
#[derive(Parser, Debug)]
#[command(name = "surfcache", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fly through a map (default: the built-in scene) with the software renderer on the cache: frames, debugger picture, CSV, JSON.
    Run(run::Args),
    /// Fly through a map in a window, by hand or on run's tour, with a HUD (F1) and the live page debugger (Tab).
    View(view::Args),
    /// Write the surface requests of `run`'s fly-through as a trace.
    Trace(trace::Args),
    /// Replay a request trace through a cache and report hits, misses and waste.
    Replay(replay::Args),
    /// Report what the preparation step makes of a map: surfaces, faces, pieces, texels, textures.
    Inspect(inspect::Args),
    /// List the map names the base folder holds, one a line.
    Maps(maps::Args),
    /// Write a synthetic fly-through trace.
    Synth(synth::Args),
    /// Write a glyph-atlas trace: a document viewer scrolling and zooming through real text in real fonts.
    Glyphs(glyphs::Args),
    /// Check a replay's event log against its trace and pages.
    Check(check::Args),
    /// Measure the blend (`bench blend`) or a cache hit's and miss's cost (`bench cache`).
    Bench(bench::Args),
    /// Replay traces through every allocator at several cache sizes: a table and a plot per trace.
    Sweep(sweep::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return match e.kind() {
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                    ExitCode::SUCCESS
                }
                _ => ExitCode::from(2),
            };
        }
    };
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::View(args) => view::run(args),
        Command::Trace(args) => trace::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Maps(args) => maps::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Glyphs(args) => glyphs::run(args),
        Command::Check(args) => check::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Sweep(args) => sweep::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            note!("error: {}", describe(&e));
            if e.downcast_ref::<options::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// The error and its causes, `context: cause: cause`, each said once: a
/// cause whose text the link before it already holds is left out (an error
/// that writes its source into its own message and also returns it from
/// `source()`, as many do, would otherwise print it twice).
fn describe(e: &anyhow::Error) -> String {
    let mut text = String::new();
    let mut last = String::new();
    for cause in e.chain() {
        let message = cause.to_string();
        if message.is_empty() || (!last.is_empty() && last.contains(&message)) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&message);
        last = message;
    }
    text
}

/// A reader that closed our stdout early (`surfcache … | head`) is not an
/// error, whether the write was ours or serde_json's.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        let kind = c
            .downcast_ref::<std::io::Error>()
            .map(std::io::Error::kind)
            .or_else(|| {
                c.downcast_ref::<serde_json::Error>()
                    .and_then(serde_json::Error::io_error_kind)
            });
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::describe;

    /// An error that writes its source into its message and returns it.
    #[derive(Debug)]
    struct Repeats(std::io::Error);

    impl std::fmt::Display for Repeats {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "reading the trace: {}", self.0)
        }
    }

    impl std::error::Error for Repeats {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::other("Is a directory");
        let e = anyhow::Error::new(Repeats(io)).context("in t.csv");
        assert_eq!(describe(&e), "in t.csv: reading the trace: Is a directory");
        // Causes that say something new are all kept, as `{:#}` has them.
        let e = anyhow::anyhow!("disk full").context("writing a.csv");
        assert_eq!(describe(&e), format!("{e:#}"));
    }
}
