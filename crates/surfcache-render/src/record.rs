//! A fly-through recorded: each frame's [`FrameStats`] and its requests to
//! the cache as the rows of a trace (`surfcache_replay::Request`, the
//! format of `FORMATS.md`), in the order the renderer made them. What
//! `surfcache trace` writes, `surfcache view --record` writes of a flight
//! flown by hand, and the tests replay to check that a replay counts what
//! the render did. And the rows of `frames.csv`: a frame's statistics and
//! its camera. [`FlightLog`] writes both as a flight goes, for `surfcache
//! run` and `surfcache view` alike.

use std::fmt;
use std::io::{self, Write};
use std::time::Duration;

use surfcache_replay::{Request, TraceWriter};

use crate::flight::FrameRecord;
use crate::summary::FlightSummary;
use crate::{Camera, FrameStats, Renderer, SurfaceRequest};

/// The trace rows of one frame's requests.
pub fn trace_rows(frame: u64, requests: &[SurfaceRequest]) -> impl Iterator<Item = Request> + '_ {
    requests.iter().map(move |r| Request {
        frame,
        key: r.key.to_u64(),
        width: r.width,
        height: r.height,
    })
}

/// The frames of a flight so far.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    requests: Vec<Request>,
    frames: Vec<FrameStats>,
}

impl Recorder {
    /// Nothing recorded.
    pub fn new() -> Recorder {
        Recorder::default()
    }

    /// The frame `renderer` has just rendered, with the `stats` it returned.
    pub fn push(&mut self, renderer: &Renderer<'_>, stats: FrameStats) {
        self.add(renderer.requests(), stats);
    }

    /// The frame `f` of a flight (numbered by the recorder, as
    /// [`push`](Self::push)).
    pub fn record(&mut self, f: &FrameRecord<'_>) {
        self.add(f.requests, *f.stats);
    }

    fn add(&mut self, requests: &[SurfaceRequest], stats: FrameStats) {
        let frame = self.frames.len() as u64;
        self.requests.extend(trace_rows(frame, requests));
        self.frames.push(stats);
    }

    /// Every request, frame by frame.
    pub fn requests(&self) -> &[Request] {
        &self.requests
    }

    /// Every frame's statistics.
    pub fn frames(&self) -> &[FrameStats] {
        &self.frames
    }

    /// The flight summed up.
    pub fn summary(&self) -> FlightSummary {
        FlightSummary::of(&self.frames)
    }

    /// The requests and the frames' statistics.
    pub fn into_parts(self) -> (Vec<Request>, Vec<FrameStats>) {
        (self.requests, self.frames)
    }
}

/// The header of `frames.csv` (`surfcache run`'s, and `surfcache view
/// --camera-out`'s).
pub const FRAMES_CSV_HEADER: &str = "frame,candidates,back_faces,outside,drawn,visible,pixels_covered,sky_pixels,holes,gap_pixels,requests,hits,misses,rejects,coarser,direct,evictions,texels_built,texels_direct,waste_pct,free_pct,visibility_ms,build_ms,raster_ms,total_ms,cpu_ms,pixels_coarser,deferred,texels_deferred,deferral_age,build_budget,moves,rotated,cam_x,cam_y,cam_z,yaw,pitch";

/// One row of `frames.csv`: the frame's statistics, then where the camera
/// stood (world units) and looked (yaw counter-clockwise from +x, pitch
/// above the horizon, degrees).
pub fn frames_csv_row(
    w: &mut impl Write,
    i: u64,
    s: &FrameStats,
    camera: &Camera,
) -> std::io::Result<()> {
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    let p = camera.position;
    writeln!(
        w,
        "{i},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{},{},{},{},{:.2},{:.2},{:.2},{:.3},{:.3}",
        s.candidates,
        s.back_faces,
        s.outside,
        s.drawn,
        s.visible,
        s.pixels_covered,
        s.sky_pixels,
        s.holes,
        s.gap_pixels,
        s.requests,
        s.hits,
        s.misses,
        s.rejects,
        s.coarser,
        s.direct,
        s.evictions,
        s.texels_built,
        s.texels_direct,
        s.waste_pct,
        s.free_pct,
        ms(s.visibility),
        ms(s.build),
        ms(s.raster),
        ms(s.total),
        ms(s.cpu),
        s.pixels_coarser,
        s.deferred,
        s.texels_deferred,
        s.deferral_age,
        s.build_budget.map_or(String::new(), |b| b.to_string()),
        s.moves,
        s.rotated,
        p.x,
        p.y,
        p.z,
        camera.yaw.to_degrees(),
        camera.pitch.to_degrees()
    )
}

/// A writer of a [`FlightLog`], named for its errors.
struct Named<W> {
    name: String,
    w: W,
}

type Sink<'w> = Box<dyn Write + 'w>;

/// What a flight writes as it goes, each frame in turn: the rows of
/// `frames.csv` (header first) and of a trace, each where asked for, and
/// every frame's statistics, kept for the summary.
#[derive(Default)]
pub struct FlightLog<'w> {
    csv: Option<Named<Sink<'w>>>,
    trace: Option<Named<TraceWriter<Sink<'w>>>>,
    frames: Vec<FrameStats>,
}

/// A write of a [`FlightLog`] failed.
#[derive(Debug)]
pub struct LogError {
    /// The output's name, as given to the log.
    pub output: String,
    /// Why.
    pub error: io::Error,
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.output, self.error)
    }
}

impl std::error::Error for LogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

fn named<W>(name: &str, w: W) -> Named<W> {
    Named {
        name: name.to_string(),
        w,
    }
}

fn fail(name: &str) -> impl FnOnce(io::Error) -> LogError + '_ {
    move |error| LogError {
        output: name.to_string(),
        error,
    }
}

impl<'w> FlightLog<'w> {
    /// Writes nothing, keeps the frames' statistics.
    pub fn new() -> FlightLog<'w> {
        FlightLog::default()
    }

    /// Also writes `frames.csv` to `w` (its header now), `name` naming it
    /// in errors.
    pub fn with_frames_csv(mut self, name: &str, mut w: impl Write + 'w) -> Result<Self, LogError> {
        writeln!(w, "{FRAMES_CSV_HEADER}").map_err(fail(name))?;
        self.csv = Some(named(name, Box::new(w)));
        Ok(self)
    }

    /// Also writes the requests as a trace to `w` (its header now).
    pub fn with_trace(mut self, name: &str, w: impl Write + 'w) -> Result<Self, LogError> {
        let t = TraceWriter::new(Box::new(w) as Sink<'w>).map_err(fail(name))?;
        self.trace = Some(named(name, t));
        Ok(self)
    }

    /// The frame `f`.
    pub fn push(&mut self, f: &FrameRecord<'_>) -> Result<(), LogError> {
        if let Some(Named { name, w }) = &mut self.csv {
            frames_csv_row(w, f.index, f.stats, f.camera).map_err(fail(name))?;
        }
        if let Some(Named { name, w }) = &mut self.trace {
            for r in trace_rows(f.index, f.requests) {
                w.push(&r).map_err(fail(name))?;
            }
        }
        self.frames.push(*f.stats);
        Ok(())
    }

    /// Every frame's statistics so far.
    pub fn frames(&self) -> &[FrameStats] {
        &self.frames
    }

    /// Flushes what it writes; returns every frame's statistics.
    pub fn finish(self) -> Result<Vec<FrameStats>, LogError> {
        if let Some(Named { name, mut w }) = self.csv {
            w.flush().map_err(fail(&name))?;
        }
        if let Some(Named { name, w }) = self.trace {
            w.finish().map_err(fail(&name))?;
        }
        Ok(self.frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfcache_world::CameraPose;

    #[test]
    fn a_frames_csv_row_has_a_field_for_every_column() {
        let pose = CameraPose {
            position: [1.0, 2.0, 3.0].into(),
            yaw: 0.5,
            pitch: -0.25,
        };
        let stats = FrameStats {
            build_budget: Some(4096),
            ..FrameStats::default()
        };
        let mut row = Vec::new();
        frames_csv_row(&mut row, 7, &stats, &Camera::new(pose, 64, 48)).unwrap();
        let row = String::from_utf8(row).unwrap();
        let fields: Vec<&str> = row.trim_end().split(',').collect();
        let columns: Vec<&str> = FRAMES_CSV_HEADER.split(',').collect();
        assert_eq!(fields.len(), columns.len(), "{row}");
        let at = |c: &str| fields[columns.iter().position(|&h| h == c).unwrap()];
        assert_eq!(
            (at("frame"), at("build_budget"), at("cam_z")),
            ("7", "4096", "3.00")
        );
    }
}
