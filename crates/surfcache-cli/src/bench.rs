//! `surfcache bench`, two measurements that need no harness:
//!
//! - `bench blend [--json] [--min-ms MS]`: blending throughput, the ratio to
//!   a copy of the same bytes and the speed-up over the reference, and every
//!   kernel this CPU runs side by side, measured in one run by
//!   `surfcache_texels::measure`;
//! - `bench cache [--json] [--workload W] [--cache-mb MB,…]`: the time of a
//!   hit and of a miss's placement against cache size
//!   (`surfcache_replay::measure`).

use std::io::Write;
use std::time::Duration;

use anyhow::Context;
use surfcache_texels::measure::{self, MeasureOptions};

/// Benchmarks that need no harness.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand, Debug)]
enum What {
    /// Blend texture × light into cache slots: 256x256, 64x64, 16x16, 1x256, 256x1 at mips 0 and 2.
    Blend {
        /// Print one JSON object `{"cases": [...]}` instead of a table.
        #[arg(long)]
        json: bool,
        /// Least time spent on each variant of each case, in milliseconds.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=60_000))]
        min_ms: u64,
    },
    /// Cost of a hit and of a miss's placement against cache size (2, 8, 16, 64 MiB).
    Cache {
        /// Print one JSON object `{"caches": [...]}` instead of a table.
        #[arg(long)]
        json: bool,
        /// Workloads: `synthetic` (the fly-through) and/or `small` (random small surfaces).
        #[arg(long, value_delimiter = ',', default_value = "synthetic,small", value_parser = ["synthetic", "small"])]
        workload: Vec<String>,
        /// Cache sizes in MiB.
        #[arg(long, value_delimiter = ',', default_value = "2,8,16,64", value_parser = clap::value_parser!(u16).range(1..=1024))]
        cache_mb: Vec<u16>,
    },
}

#[derive(serde::Serialize)]
struct Case {
    name: String,
    width: u32,
    height: u32,
    mip: u32,
    light_ratio: u32,
    texels_per_s: f64,
    ratio_to_memcpy: f64,
    speedup_over_reference: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    cycles_per_texel: Option<f64>,
    /// Every kernel this CPU runs, widest first (the first is the fast path).
    kernels: Vec<KernelCase>,
}

#[derive(serde::Serialize)]
struct KernelCase {
    kernel: &'static str,
    texels_per_s: f64,
    ratio_to_memcpy: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    cycles_per_texel: Option<f64>,
}

#[derive(serde::Serialize)]
struct Report {
    cases: Vec<Case>,
}

/// Runs `surfcache bench …`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Blend { json, min_ms } => blend(json, min_ms),
        What::Cache {
            json,
            workload,
            cache_mb,
        } => cache(json, &workload, &cache_mb),
    }
}

/// A progress bar over `n` measurements on stderr (hidden when stderr is
/// not a terminal), with a line saying what is measured and how long it may
/// take, so that a run of several seconds is not silent.
fn steps(n: usize, what: &str, unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    if !bar.is_hidden() {
        bar.println(format!(
            "{what}: {n} {unit} to measure; keep the machine quiet"
        ));
    }
    bar
}

fn blend(json: bool, min_ms: u64) -> anyhow::Result<()> {
    let options = MeasureOptions {
        min_time: Duration::from_millis(min_ms),
    };
    let specs = measure::standard_cases();
    let bar = steps(specs.len(), "bench blend", "cases");
    let mut cases = Vec::with_capacity(specs.len());
    for spec in specs {
        cases.extend(measure::run_blend_cases(
            std::slice::from_ref(&spec),
            &options,
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut out = crate::output::stdout();
    if json {
        let report = Report {
            cases: cases
                .into_iter()
                .map(|c| Case {
                    name: c.name,
                    width: c.width,
                    height: c.height,
                    mip: c.mip,
                    light_ratio: c.light_ratio,
                    texels_per_s: c.texels_per_s,
                    ratio_to_memcpy: c.ratio_to_memcpy,
                    speedup_over_reference: c.speedup_over_reference,
                    cycles_per_texel: c.cycles_per_texel,
                    kernels: c
                        .kernels
                        .iter()
                        .map(|k| KernelCase {
                            kernel: k.kernel.name(),
                            texels_per_s: k.texels_per_s,
                            ratio_to_memcpy: k.ratio_to_memcpy,
                            cycles_per_texel: k.cycles_per_texel,
                        })
                        .collect(),
                })
                .collect(),
        };
        serde_json::to_writer(&mut out, &report).context("writing JSON")?;
        writeln!(out)?;
    } else {
        let kernels: Vec<&str> = cases
            .first()
            .map(|c| c.kernels.iter().map(|k| k.kernel.name()).collect())
            .unwrap_or_default();
        write!(
            out,
            "{:<22} {:>12} {:>10} {:>12} {:>13}",
            "case", "Mtexels/s", "x memcpy", "x reference", "cycles/texel"
        )?;
        for (i, k) in kernels.iter().enumerate() {
            write!(out, " {:>13}", format!("{k} c/t"))?;
            if i > 0 {
                write!(out, " {:>15}", format!("{k}/{}", kernels[0]))?;
            }
        }
        writeln!(out)?;
        let cycles = |c: Option<f64>| c.map_or_else(|| "-".to_string(), |x| format!("{x:.2}"));
        for c in cases {
            write!(
                out,
                "{:<22} {:>12.1} {:>10.2} {:>12.1} {:>13}",
                c.name,
                c.texels_per_s / 1e6,
                c.ratio_to_memcpy,
                c.speedup_over_reference,
                cycles(c.cycles_per_texel)
            )?;
            for (i, k) in c.kernels.iter().enumerate() {
                write!(out, " {:>13}", cycles(k.cycles_per_texel))?;
                if i > 0 {
                    write!(out, " {:>15.2}", c.texels_per_s / k.texels_per_s)?;
                }
            }
            writeln!(out)?;
        }
        writeln!(
            out,
            "fast path: the {} kernel; x memcpy: fast-path time over copy_from_slice of the same bytes; x reference: reference time over fast-path time; K c/t: kernel K's cycles a texel; K/{}: K's time over the fast path's",
            kernels.first().unwrap_or(&"-"),
            kernels.first().unwrap_or(&"-"),
        )?;
    }
    Ok(())
}

fn cache(json: bool, workloads: &[String], sizes: &[u16]) -> anyhow::Result<()> {
    use surfcache_replay::measure;
    let mut rows = Vec::new();
    let bar = steps(workloads.len() * sizes.len(), "bench cache", "caches");
    for name in workloads {
        // The fly-through is the same at every size; the small-surface
        // workload scales its key pool with the cache.
        let fixed = (name == "synthetic")
            .then(|| measure::workload(name, 0))
            .flatten();
        for &mb in sizes {
            let trace = match &fixed {
                Some(t) => t.clone(),
                None => measure::workload(name, usize::from(mb)).context("unknown workload")?,
            };
            bar.set_message(format!("{name} at {mb} MiB"));
            rows.push(measure::measure(name, usize::from(mb), &trace));
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    let mut out = crate::output::stdout();
    if json {
        serde_json::to_writer(&mut out, &serde_json::json!({ "caches": rows }))?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(
        out,
        "{:<10} {:>5} {:>8} {:>7} {:>8} {:>8} {:>9} {:>9} {:>11} {:>9}",
        "workload",
        "MiB",
        "live",
        "hit %",
        "hit p50",
        "hit p99",
        "miss p50",
        "miss p99",
        "requests/s",
        "probe p50"
    )?;
    for r in rows {
        writeln!(
            out,
            "{:<10} {:>5} {:>8} {:>7.2} {:>8.0} {:>8.0} {:>9.0} {:>9.0} {:>11.0} {:>9.0}",
            r.workload,
            r.cache_mb,
            r.live_surfaces,
            100.0 * r.hit_rate,
            r.hit_ns_p50,
            r.hit_ns_p99,
            r.miss_ns_p50,
            r.miss_ns_p99,
            r.requests_per_s,
            r.hashmap_ns_p50
        )?;
    }
    writeln!(
        out,
        "times in ns per request (timer cost subtracted); misses place without writing texels; probe: a bare FxHashMap probe of the live keys"
    )?;
    Ok(())
}
