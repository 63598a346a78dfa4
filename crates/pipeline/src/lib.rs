//! The servo pipeline: the stages of a [`kinesight_sim::scenario`] on threads.
//!
//! ```text
//!   robot ──state──▶ source ──frame──▶ perception ──measurement──▶ law ──command──▶ robot
//!                                                                   └──log──▶ sinks (rerun, ...)
//! ```
//!
//! Every arrow is a crossbeam channel. Two modes ([`Mode`]):
//!
//! * **lock-step**: each stage waits for its input; the robot advances exactly one frame period
//!   per command. The records are those of [`ClosedLoop`](kinesight_sim::scenario::ClosedLoop),
//!   identical run after run (only the wall-clock latencies differ).
//! * **real time**: the robot loop runs at its plant rate against the wall clock, the camera at
//!   its frame rate; between stages the latest message wins (channels of one slot, the older
//!   message dropped and counted), never an unbounded queue. A command older than
//!   [`PipelineConfig::stale_after`] (a stage fell behind) stops the arm, as lost features do.
//!
//! Safety: lost features stop the arm at the next control period (the law commands zero) and
//! end the run, stale frames and stale commands too; Ctrl-C ([`PipelineConfig::shutdown`]) and
//! a failing stage shut every thread down, the sinks are finished (recordings flushed) and the
//! run returns the stage's error.

#![warn(missing_docs)]

mod channel;
mod record;
mod rerun_sink;
mod run;
mod stats;

pub use channel::{Latest, LatestReceiver, latest};
/// The rerun logging layer the [`RerunSink`] uses (its options, viewers, entity paths).
pub use kinesight_viz as viz;
pub use record::RecordSink;
pub use rerun_sink::RerunSink;
pub use run::{
    Event, EventKind, FrameLog, Mode, PipelineConfig, PipelineError, RunInfo, Sink, SinkError,
    StageLatency, Summary, run,
};
pub use stats::{DropCounts, Percentiles};
