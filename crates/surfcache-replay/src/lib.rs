//! Traces of surface requests and what is done with them: the trace format,
//! the replay loop every allocator runs behind ([`ReplayAllocator`]), the
//! event log and pages files, the consistency check of a log, a synthetic
//! fly-through, a glyph-atlas workload (module `glyphs`, with the
//! `glyphs` feature), and the references with no geometry (fluid LRU and Belady).
//!
//! The file formats are contracts that other tools read; `FORMATS.md` at the
//! root of the repository specifies them, with the rules [`check_log`]
//! verifies.

mod allocators;
mod check;
#[cfg(feature = "glyphs")]
pub mod glyphs;
pub mod measure;
mod replay;
mod synth;
mod trace;

pub use allocators::{Fluid, FluidOrder, Kage};
pub use check::{CheckError, Geometry, Recount, check_log, read_log, read_pages};
pub use replay::{
    Event, Occupancy, PageRow, Replay, ReplayAllocator, SideEffect, Spot, Summary, replay,
    write_log, write_pages,
};
pub use synth::{SynthParams, synth};
pub use trace::{MAX_SIDE, Request, TraceError, TraceWriter, read_trace, write_trace};
