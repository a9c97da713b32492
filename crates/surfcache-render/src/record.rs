//! A fly-through recorded: each frame's [`FrameStats`] and its requests to
//! the cache as the rows of a trace (`surfcache_replay::Request`, the
//! format of `FORMATS.md`), in the order the renderer made them. What
//! `surfcache trace` writes, `surfcache view --record` writes of a flight
//! flown by hand, and the tests replay to check that a replay counts what
//! the render did.

use surfcache_replay::Request;

use crate::summary::FlightSummary;
use crate::{FrameStats, Renderer, SurfaceRequest};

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
        let frame = self.frames.len() as u64;
        self.requests.extend(trace_rows(frame, renderer.requests()));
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
