//! `surfcache sweep`: every allocator at every cache size on each trace,
//! as a table, a CSV file and a PNG plot per trace (or one JSON object).
//!
//! A trace is a file in the trace format of `FORMATS.md`, whatever wrote it
//! (`surfcache synth`, or `surfcache trace` for a real fly-through), or a
//! map, whose fly-through is recorded on the spot (300 frames at 640×480,
//! the `direct` fallback, the map looked up in the default base folder);
//! with none, the synthetic fly-through of `surfcache synth` with its
//! defaults is generated in memory. `kage` and `pow2` run with the defaults of the cache
//! flags of `surfcache replay` (layout, policy, gap rule, height step, search
//! depth); only the size changes.
//!
//! Columns of the table printed, per allocator and size:
//! - **miss %**, **reject %**: misses, and rejects, each as a share of
//!   requests, in columns of their own: a reject is drawn uncached (it costs
//!   what a miss costs or more) but is not a miss, and allocators reject in
//!   different measure: one sum can put the offline limit (`fluid-belady`)
//!   above an allocator that misses more than it, when it rejects more. The
//!   CSV's `miss_pct`, the JSON's `miss_pct` and the plot are misses plus
//!   rejects, as they always were;
//! - **built %**: texels built into the cache (areas of the inserts), as a
//!   share of the texels requested (rejected surfaces are not built, so
//!   compare this with the rejects column);
//! - **waste %**, **free %**: the summary's means over frames; for `pow2` the
//!   waste includes the columns its slots round up (`mean_rounding_pct`), so
//!   the CSV calls the column `held_waste_pct`;
//! - **ns/req**: wall time of the replay loop per request, the fastest of
//!   `--repeat` runs (run on a quiet machine for figures worth quoting).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::Parser;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use serde::Serialize;
use surfcache::mib;
use surfcache_peers::AllocatorKind;
use surfcache_render::summary::percent;
use surfcache_replay::{Request, Summary, SynthParams, synth};
use surfcache_world::Assets;

use crate::map::MapArg;
use crate::options::{CacheArgs, UsageError, parse_mb};
use crate::output;
use crate::replay::{allocator_parser, load_trace};

/// Flags of `surfcache sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Traces (CSV `frame,key,width,height`), or maps (`oa_dm1`, a `.bsp`,
    /// or `builtin`) whose 300-frame fly-through is recorded as `surfcache
    /// trace MAP --frames 300 --fallback direct` would. None: the synthetic
    /// fly-through (`surfcache synth` defaults).
    pub traces: Vec<PathBuf>,
    /// Texel density of the maps' fly-throughs recorded here: `native` or
    /// `ideal:D` (see `surfcache run --density`); traces are replayed as they are.
    #[arg(long, default_value = "native", value_parser = crate::options::parse_density)]
    pub density: surfcache_world::DensityMode,
    /// Cache sizes in MiB, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,2,4,8,16,32",
        value_parser = parse_mb
    )]
    pub cache_mb: Vec<f64>,
    /// Allocators, comma-separated (default: all of `replay --allocator`).
    #[arg(long, value_delimiter = ',', value_parser = allocator_parser())]
    pub allocators: Vec<AllocatorKind>,
    /// Folder for the plots (`sweep-NAME.png`) and tables (`sweep-NAME.csv`);
    /// created if missing.
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
    /// Print every result as one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Replay each allocator and size this many times and keep the fastest
    /// (the counts are the same every time); for steadier ns/req.
    #[arg(long, default_value = "1", value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
}

/// The cache flags at their defaults, as `surfcache replay` has them.
#[derive(Parser)]
struct Defaults {
    #[command(flatten)]
    cache: CacheArgs,
}

/// One trace to sweep.
struct Workload {
    /// Name in tables and file names.
    name: String,
    trace: Vec<Request>,
}

/// One allocator at one size.
#[derive(Serialize)]
struct Run {
    /// The `--allocator` name (the summary's `allocator` may say more).
    name: String,
    cache_mb: f64,
    /// Misses plus rejects, % of requests.
    miss_pct: f64,
    /// Texels built, % of texels requested.
    built_pct: f64,
    #[serde(flatten)]
    summary: Summary,
}

#[derive(Serialize)]
struct TraceResult {
    trace: String,
    requests: u64,
    frames: u64,
    texels_requested: u64,
    runs: Vec<Run>,
}

#[derive(Serialize)]
struct SweepJson<'a> {
    traces: &'a [TraceResult],
}

pub fn run(args: Args) -> Result<()> {
    sweep(args, &mut crate::output::stdout())
}

/// The sweep, with the tables or the JSON written to `out`.
fn sweep(args: Args, out: &mut dyn Write) -> Result<()> {
    let mut sizes = args.cache_mb.clone();
    sizes.sort_by(f64::total_cmp);
    sizes.dedup();
    let mut names = if args.allocators.is_empty() {
        AllocatorKind::ALL.to_vec()
    } else {
        args.allocators.clone()
    };
    names.dedup();
    let labels: Vec<String> = names.iter().map(ToString::to_string).collect();
    let base = Defaults::try_parse_from(["sweep"])
        .context("default cache flags")?
        .cache;
    // Every allocator at every size is built once on no trace before any
    // replay, so that a size a peer cannot have fails at once; the output
    // folder is made before any work too.
    let configs = sizes
        .iter()
        .map(|&mb| {
            with_size(&base, mb)
                .checked_config()
                .with_context(|| format!("at {mb} MiB"))
        })
        .collect::<Result<Vec<_>>>()?;
    surfcache_peers::sweep::check(&names, &configs).map_err(|e| {
        UsageError::new(
            format!(
                "--cache-mb {} with --allocators {}",
                mib(e.budget_bytes),
                e.kind
            ),
            e.error.to_string(),
        )
    })?;
    output::create_dir(&args.out)?;
    let workloads = workloads(&args.traces, args.density)?;
    let progress = std::io::stderr().is_terminal();
    let mut results = Vec::new();
    for w in &workloads {
        let texels_requested: u64 = w
            .trace
            .iter()
            .map(|r| u64::from(r.width) * u64::from(r.height))
            .sum();
        let points =
            surfcache_peers::sweep::sweep(&w.trace, &names, &configs, args.repeat, |kind, c| {
                if progress {
                    let _ = write!(
                        std::io::stderr().lock(),
                        "\r\x1b[K{}: {kind} at {} MiB",
                        w.name,
                        mib(c.budget_bytes)
                    );
                }
            })?;
        let runs: Vec<Run> = points
            .into_iter()
            .map(|p| Run {
                name: p.kind.to_string(),
                cache_mb: mib(p.budget_bytes),
                miss_pct: percent(p.summary.misses + p.summary.rejects, p.summary.requests),
                built_pct: percent(p.summary.texels_built, texels_requested),
                summary: p.summary,
            })
            .collect();
        if progress {
            let _ = write!(std::io::stderr().lock(), "\r\x1b[K");
        }
        let result = TraceResult {
            trace: w.name.clone(),
            requests: w.trace.len() as u64,
            frames: runs.first().map_or(0, |r| r.summary.frames),
            texels_requested,
            runs,
        };
        let csv = args.out.join(format!("sweep-{}.csv", w.name));
        let mut table = output::Pending::create(&csv)?;
        write_table(&mut table, &result, ',')
            .with_context(|| format!("writing {}", csv.display()))?;
        table.commit()?;
        let png = args.out.join(format!("sweep-{}.png", w.name));
        plot(&png, &result, &labels)?;
        if !args.json {
            write_table(&mut *out, &result, ' ')?;
            writeln!(out)?;
        }
        note!("wrote {} and {}", png.display(), csv.display());
        results.push(result);
    }
    if args.json {
        serde_json::to_writer(&mut *out, &SweepJson { traces: &results })?;
        writeln!(out)?;
    }
    Ok(())
}

fn with_size(base: &CacheArgs, mb: f64) -> CacheArgs {
    CacheArgs {
        cache_mb: Some(crate::options::CacheMb::MiB(mb)),
        ..base.clone()
    }
}

/// What one argument of `sweep` names.
enum Source {
    /// A trace file.
    Trace(PathBuf),
    /// A map (`None`: the built-in scene), flown through on the spot.
    Map(Option<MapArg>),
}

impl Source {
    /// Tells a trace from a map, checking either before any work: `builtin`
    /// is the built-in scene, a `.bsp` file or a name without a folder is a
    /// map, any other file is a trace.
    fn of(path: &Path) -> Result<Source> {
        let given = path.to_string_lossy();
        if given == crate::map::BUILTIN {
            return Ok(Source::Map(None));
        }
        let is_bsp = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bsp"));
        if path.is_file() && !is_bsp {
            return Ok(Source::Trace(path.to_path_buf()));
        }
        if path.components().count() > 1 && !is_bsp && !path.exists() {
            bail!(
                "{given}: no such file; sweep takes trace files (CSV frame,key,width,height), \
                 `.bsp` files, map names such as oa_dm1, or `builtin`"
            );
        }
        if path.is_dir() {
            bail!(
                "{given} is a folder; sweep takes trace files (CSV frame,key,width,height), \
                 `.bsp` files, map names such as oa_dm1, or `builtin`"
            );
        }
        Ok(Source::Map(Some(MapArg::parse(&given)?)))
    }
}

/// A [`Source`] ready to be read or flown.
enum Opened {
    Trace(PathBuf),
    Map(Box<Option<(MapArg, Assets)>>),
}

/// The fly-through of a map (or of the built-in scene) as `surfcache trace
/// MAP --frames 300` records it: with its `direct` fallback a refused surface
/// asks for nothing more, so the trace does not depend on the cache it was
/// recorded with.
fn map_trace(
    map: Option<(MapArg, Assets)>,
    density: surfcache_world::DensityMode,
) -> Result<Vec<Request>> {
    let name = map.as_ref().map(|(m, _)| m.as_loader_arg());
    let density = crate::options::density_flag(density);
    let mut argv = vec![
        "trace",
        "--frames",
        "300",
        "--fallback",
        "direct",
        "--density",
        &density,
    ];
    argv.extend(name.as_deref());
    let fly = Fly::try_parse_from(argv).map_err(|e| anyhow!("{e}"))?.fly;
    let (trace, _) = crate::trace::record(&fly, map).with_context(|| {
        format!(
            "flying through {}",
            name.as_deref().unwrap_or("the built-in scene")
        )
    })?;
    Ok(trace)
}

/// The fly-through flags at their defaults.
#[derive(Parser)]
struct Fly {
    #[command(flatten)]
    fly: crate::run::FlyArgs,
}

/// The traces or maps named, or the synthetic trace; names made safe and
/// unique for file names. Every argument is checked before any is loaded or
/// flown through, and a trace without requests is an error.
fn workloads(paths: &[PathBuf], density: surfcache_world::DensityMode) -> Result<Vec<Workload>> {
    if paths.is_empty() {
        return Ok(vec![Workload {
            name: "synthetic".into(),
            trace: synth(&SynthParams::default()),
        }]);
    }
    // Every map found (its base folder opened) before any is flown.
    let mut sources = Vec::new();
    for p in paths {
        sources.push(match Source::of(p)? {
            Source::Trace(t) => Opened::Trace(t),
            Source::Map(None) => Opened::Map(Box::new(None)),
            Source::Map(Some(m)) => {
                let assets = m.open_assets(None)?;
                Opened::Map(Box::new(Some((m, assets))))
            }
        });
    }
    let mut out: Vec<Workload> = Vec::new();
    for (path, source) in paths.iter().zip(sources) {
        let trace = match source {
            Opened::Trace(p) => load_trace(&p)?,
            Opened::Map(map) => map_trace(*map, density)?,
        };
        if trace.is_empty() {
            bail!(
                "{}: the trace has no requests: nothing to sweep",
                path.display()
            );
        }
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut name: String = stem
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if name.is_empty() {
            name = "trace".into();
        }
        let taken = |n: &str| out.iter().any(|w| w.name == n);
        if taken(&name) {
            let mut i = 2;
            while taken(&format!("{name}-{i}")) {
                i += 1;
            }
            name = format!("{name}-{i}");
        }
        out.push(Workload { name, trace });
    }
    Ok(out)
}

/// The table, aligned with spaces for people or separated by commas.
fn write_table(mut w: impl Write, r: &TraceResult, sep: char) -> std::io::Result<()> {
    let header = [
        "MiB",
        "allocator",
        "miss %",
        "reject %",
        "misses",
        "rejects",
        "built %",
        "texels built",
        "waste %",
        "free %",
        "ns/req",
    ];
    let widths = [6, 17, 7, 8, 9, 8, 7, 13, 7, 6, 7];
    if sep == ' ' {
        writeln!(
            w,
            "{}: {} requests, {} frames, {} texels requested",
            r.trace, r.requests, r.frames, r.texels_requested
        )?;
    }
    let line = |w: &mut dyn Write, cells: &[String]| -> std::io::Result<()> {
        if sep == ' ' {
            let mut s = String::new();
            for (i, (c, width)) in cells.iter().zip(widths).enumerate() {
                if i == 1 {
                    s.push_str(&format!(" {c:<width$}"));
                } else {
                    s.push_str(&format!(" {c:>width$}"));
                }
            }
            writeln!(w, "{}", s.trim_end())
        } else {
            let head: Vec<&str> = cells.iter().map(String::as_str).collect();
            writeln!(w, "{}", head.join(","))
        }
    };
    let names: Vec<String> = if sep == ' ' {
        header.iter().map(|s| s.to_string()).collect()
    } else {
        [
            "cache_mb",
            "allocator",
            "miss_pct",
            "misses",
            "rejects",
            "built_pct",
            "texels_built",
            "held_waste_pct",
            "mean_free_pct",
            "ns_per_request",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    line(&mut w, &names)?;
    for run in &r.runs {
        let s = &run.summary;
        // The table for people has misses and rejects apart; the CSV keeps
        // its columns (misses plus rejects in `miss_pct`).
        let shares = if sep == ' ' {
            vec![
                format!("{:.3}", percent(s.misses, s.requests)),
                format!("{:.3}", percent(s.rejects, s.requests)),
            ]
        } else {
            vec![format!("{:.3}", run.miss_pct)]
        };
        let mut cells = vec![format!("{}", run.cache_mb), run.name.clone()];
        cells.extend(shares);
        cells.extend([
            s.misses.to_string(),
            s.rejects.to_string(),
            format!("{:.3}", run.built_pct),
            s.texels_built.to_string(),
            format!("{:.2}", s.held_waste_pct()),
            format!("{:.2}", s.mean_free_pct),
            format!("{:.1}", s.ns_per_request),
        ]);
        line(&mut w, &cells)?;
    }
    w.flush()
}

/// Plot size in pixels.
const PLOT: (u32, u32) = (1500, 960);

/// One line per allocator: colour, width.
fn style_of(name: &str) -> (RGBColor, u32) {
    let Ok(kind) = name.parse::<AllocatorKind>() else {
        return (RGBColor(90, 90, 90), 2);
    };
    match kind {
        AllocatorKind::Kage => (RGBColor(200, 30, 30), 4),
        AllocatorKind::Pow2 => (RGBColor(240, 140, 40), 2),
        AllocatorKind::FluidLru => (RGBColor(120, 120, 120), 2),
        AllocatorKind::FluidBelady => (RGBColor(0, 0, 0), 2),
        AllocatorKind::Etagere => (RGBColor(30, 90, 200), 2),
        AllocatorKind::EtagereBucketed => (RGBColor(110, 170, 240), 2),
        AllocatorKind::Guillotiere => (RGBColor(40, 150, 70), 2),
        AllocatorKind::Rows => (RGBColor(150, 60, 170), 2),
    }
}

/// Which number a panel shows.
struct Metric {
    title: &'static str,
    log: bool,
    value: fn(&Run) -> f64,
}

const METRICS: [Metric; 5] = [
    Metric {
        title: "misses + rejects, % of requests",
        log: true,
        value: |r| r.miss_pct,
    },
    Metric {
        title: "texels built, % of texels requested",
        log: true,
        value: |r| r.built_pct,
    },
    Metric {
        title: "waste, % of cache (mean over frames)",
        log: false,
        value: |r| r.summary.held_waste_pct(),
    },
    Metric {
        title: "free, % of cache (mean over frames)",
        log: false,
        value: |r| r.summary.mean_free_pct,
    },
    Metric {
        title: "ns per request",
        log: true,
        value: |r| r.summary.ns_per_request,
    },
];

/// DejaVu Sans, embedded, as plotters' "sans-serif" (no system fonts).
fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| anyhow!("the embedded DejaVu Sans font does not load"))
}

fn plot(path: &Path, r: &TraceResult, names: &[String]) -> Result<()> {
    register_font()?;
    let (w, h) = PLOT;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(&mut buf, r, names).map_err(|e| anyhow!("drawing {}: {e}", path.display()))?;
    let img = image::RgbImage::from_raw(w, h, buf).context("plot buffer size")?;
    output::write_png(path, &img)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn draw(buf: &mut [u8], r: &TraceResult, names: &[String]) -> DrawResult {
    let root = BitMapBackend::with_buffer(buf, PLOT).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "surfcache sweep: {} ({} requests, {} frames)",
        r.trace, r.requests, r.frames
    );
    let root = root.titled(&title, ("sans-serif", 26))?;
    let panels = root.split_evenly((2, 3));
    // x: log2 of the size, labelled in MiB.
    let (lo, hi) = r.runs.iter().fold((f64::MAX, f64::MIN), |(lo, hi), run| {
        let x = run.cache_mb.log2();
        (lo.min(x), hi.max(x))
    });
    let pad = if hi - lo < 1.0 { 0.5 } else { 0.15 };
    let x_range = (lo - pad)..(hi + pad);
    for (area, metric) in panels.iter().zip(&METRICS) {
        let series: Vec<(&String, Vec<(f64, f64)>)> = names
            .iter()
            .map(|name| {
                let points = r
                    .runs
                    .iter()
                    .filter(|run| &run.name == name)
                    .map(|run| (run.cache_mb.log2(), (metric.value)(run)))
                    .filter(|&(_, y)| y.is_finite() && (!metric.log || y > 0.0))
                    .collect();
                (name, points)
            })
            .collect();
        let ys = series.iter().flat_map(|(_, p)| p.iter().map(|&(_, y)| y));
        let (ymin, ymax) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
        if ymin > ymax {
            continue;
        }
        if metric.log {
            // plotters labels a log axis from the first power of ten in
            // range: keep one in range (starting lower if need be), and ask
            // for enough labels to get all nine steps of each decade (only
            // 1, 2 and 5 are written out).
            let mut start = ymin / 1.3;
            let end = ymax * 1.4;
            if 10f64.powf(start.log10().ceil()) > end {
                start = 10f64.powf(start.log10().floor());
            }
            let decades = (end / start).log10().floor().max(1.0) as usize;
            let y = Y {
                labels: 12 * decades,
                format: log_label,
            };
            panel(
                area,
                metric.title,
                x_range.clone(),
                (start..end).log_scale(),
                y,
                &series,
            )?;
        } else {
            let top = if ymax > 0.0 { ymax * 1.08 } else { 1.0 };
            let y = Y {
                labels: 10,
                format: number_label,
            };
            panel(area, metric.title, x_range.clone(), 0.0..top, y, &series)?;
        }
    }
    legend(&panels[5], names)?;
    root.present()?;
    Ok(())
}

/// How a panel's y axis is labelled.
struct Y {
    labels: usize,
    format: fn(f64) -> String,
}

fn panel<R>(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    x_range: std::ops::Range<f64>,
    y_range: R,
    y: Y,
    series: &[(&String, Vec<(f64, f64)>)],
) -> DrawResult
where
    R: AsRangedCoord<Value = f64>,
    R::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // One label per doubling: plotters then puts them on whole log2 steps.
    let x_labels = (x_range.end - x_range.start).round() as usize + 1;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 19))
        .margin(12)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(x_range, y_range)?;
    chart
        .configure_mesh()
        .x_desc("cache, MiB")
        .x_labels(x_labels)
        .x_label_formatter(&|v| mib_label(*v))
        .y_labels(y.labels)
        .y_label_formatter(&|v| (y.format)(*v))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()?;
    // The references first, ours last (on top).
    let mut order: Vec<&(&String, Vec<(f64, f64)>)> = series.iter().collect();
    order.sort_by_key(|(name, _)| name.as_str() == "kage");
    for (name, points) in order {
        let (color, width) = style_of(name);
        chart.draw_series(LineSeries::new(
            points.iter().copied(),
            color.stroke_width(width),
        ))?;
        chart.draw_series(
            points
                .iter()
                .map(|&p| Circle::new(p, width + 1, color.filled())),
        )?;
    }
    Ok(())
}

/// 2^v MiB as a label: whole numbers plain, fractions with two digits.
fn mib_label(v: f64) -> String {
    let mb = v.exp2();
    if (mb - mb.round()).abs() < 1e-6 {
        format!("{}", mb.round())
    } else {
        format!("{mb:.2}")
    }
}

/// A label on a log axis: 1, 2 and 5 times a power of ten, others blank.
fn log_label(v: f64) -> String {
    if v <= 0.0 {
        return String::new();
    }
    let mantissa = v / 10f64.powf(v.log10().floor());
    let m = mantissa.round();
    if (mantissa - m).abs() < 1e-6 && matches!(m as u32, 1 | 2 | 5) {
        number_label(v)
    } else {
        String::new()
    }
}

fn number_label(v: f64) -> String {
    if v >= 100.0 || v == v.round() {
        format!("{v:.0}")
    } else if v >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn legend(area: &DrawingArea<BitMapBackend<'_>, Shift>, names: &[String]) -> DrawResult {
    let font = ("sans-serif", 20).into_font();
    for (i, name) in names.iter().enumerate() {
        let y = 60 + 36 * i as i32;
        let (color, width) = style_of(name);
        area.draw(&PathElement::new(
            vec![(40, y), (100, y)],
            color.stroke_width(width),
        ))?;
        area.draw(&Circle::new((70, y), width + 1, color.filled()))?;
        area.draw(&Text::new(name.as_str(), (115, y - 11), font.clone()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::allocator;
    use std::fs::{self, File};
    use surfcache_replay::replay;
    use surfcache_replay::write_trace;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("surfcache-sweep-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn args(traces: Vec<PathBuf>, out: &Path, cache_mb: Vec<f64>, allocators: &[&str]) -> Args {
        let allocators = allocators.iter().map(|s| s.parse().unwrap()).collect();
        Args {
            traces,
            density: surfcache_world::DensityMode::Native,
            cache_mb,
            allocators,
            out: out.to_path_buf(),
            json: true,
            repeat: 1,
        }
    }

    fn sweep_quietly(args: Args) -> Result<()> {
        sweep(args, &mut Vec::new())
    }

    #[test]
    fn a_small_trace_gives_a_table_and_a_plot_for_every_allocator() {
        let dir = scratch("small");
        // About 1.4 MiB of surfaces: every size evicts.
        let trace = synth(&SynthParams {
            seed: 3,
            frames: 60,
            surfaces: 1200,
        });
        let path = dir.join("small fly.csv");
        write_trace(File::create(&path).unwrap(), &trace).unwrap();
        let mut out = Vec::new();
        let sizes = [1.0, 0.25, 0.5];
        // No --allocators: every one.
        sweep(args(vec![path], &dir, sizes.to_vec(), &[]), &mut out).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&out).unwrap();
        let runs = json["traces"][0]["runs"].as_array().unwrap();
        let all = AllocatorKind::ALL.len();
        assert_eq!(runs.len(), sizes.len() * all);
        assert_eq!(runs[0]["name"], "kage");
        assert_eq!(runs[0]["cache_mb"], 0.25, "sizes sorted");
        assert_eq!(runs[0]["requests"], trace.len() as u64);
        // What must hold of the numbers, not only their shape: the offline
        // limit misses no more than LRU of the same bytes, and neither
        // misses more in a larger cache.
        let cost = |name: &str, mb: f64| {
            let r = runs
                .iter()
                .find(|r| r["name"] == name && r["cache_mb"] == mb)
                .unwrap_or_else(|| panic!("{name} at {mb} MiB"));
            r["misses"].as_u64().unwrap() + r["rejects"].as_u64().unwrap()
        };
        let mut sorted = sizes;
        sorted.sort_by(f64::total_cmp);
        for &mb in &sorted {
            assert!(
                cost("fluid-belady", mb) <= cost("fluid-lru", mb),
                "Belady above LRU at {mb} MiB"
            );
        }
        for pair in sorted.windows(2) {
            for name in ["fluid-lru", "fluid-belady"] {
                assert!(
                    cost(name, pair[1]) <= cost(name, pair[0]),
                    "{name}: more misses at {} MiB than at {} MiB",
                    pair[1],
                    pair[0]
                );
            }
        }
        assert!(cost("fluid-belady", 0.25) > cost("fluid-belady", 1.0));
        // Every allocator the sweep builds writes a log that passes the check.
        let base = Defaults::try_parse_from(["sweep"]).unwrap().cache;
        for &mb in &sorted {
            for kind in AllocatorKind::ALL {
                let mut alloc = allocator(kind, &with_size(&base, mb), &trace).unwrap();
                let r = replay(alloc.as_mut(), &trace, true);
                let rc =
                    surfcache_replay::check_log(&trace, &alloc.pages(), &r.events, kind.geometry())
                        .unwrap_or_else(|e| panic!("{kind} at {mb} MiB: {e}"));
                assert_eq!(rc.misses + rc.rejects, cost(kind.name(), mb), "{kind}");
            }
        }
        // The name is made safe for a file name.
        let csv = fs::read_to_string(dir.join("sweep-small_fly.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + sizes.len() * all);
        assert!(lines[0].starts_with("cache_mb,allocator,miss_pct"));
        for kind in AllocatorKind::ALL {
            assert!(
                lines
                    .iter()
                    .any(|l| l.starts_with(&format!("0.25,{kind},"))),
                "{kind}"
            );
        }
        let png = image::open(dir.join("sweep-small_fly.png")).unwrap();
        assert_eq!((png.width(), png.height()), PLOT);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_traces_and_sizes_are_errors_before_any_replay() {
        let dir = scratch("bad");
        let missing = dir.join("oa_dm1");
        let e = sweep_quietly(args(vec![missing], &dir, vec![1.0], &["kage"])).unwrap_err();
        assert!(format!("{e:#}").contains("oa_dm1: no such file"), "{e:#}");
        let broken = dir.join("broken.csv");
        fs::write(&broken, "frame,key,width,height\n0,1,300,2\n").unwrap();
        assert!(sweep_quietly(args(vec![broken], &dir, vec![1.0], &["kage"])).is_err());
        // etagere's coordinates are 16-bit: 4096 MiB is refused up front.
        let e = sweep_quietly(args(vec![], &dir, vec![4096.0], &["etagere"])).unwrap_err();
        assert!(
            format!("{e:#}").contains("--cache-mb 4096 with --allocators etagere"),
            "{e:#}"
        );
        assert!(!dir.join("sweep-synthetic.png").exists());
        fs::remove_dir_all(&dir).unwrap();
    }
}
