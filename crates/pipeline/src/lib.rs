//! The closed loop: any frame source, perception, law and arm (the stage traits of
//! `kinesight-stage`) with the [`Supervisor`], in lock step on one thread ([`ClosedLoop`]) or on
//! threads ([`run`]); and the simulated scenarios that build such loops from a TOML file
//! ([`scenario`]).
//!
//! ```text
//!   arm ──state──▶ source ──frame──▶ perception ──measurement──▶ law ──command──▶ arm
//!                                                                 └──log──▶ sinks (rerun, ...)
//! ```
//!
//! On threads every arrow is a crossbeam channel. Two modes ([`Mode`]):
//!
//! * **lock-step**: each stage waits for its input; the arm advances exactly one frame period
//!   per command. The records are those of [`ClosedLoop`], identical run after run (only the
//!   wall-clock latencies differ).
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
// `!(x > 0.0)` is deliberate: it rejects NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod channel;
mod free_camera;
mod lock_step;
mod record;
#[cfg(feature = "rerun")]
mod rerun_sink;
mod run;
pub mod scenario;
mod sink;
mod stats;
mod supervisor;
mod threads;

pub use channel::{Latest, LatestReceiver, latest};
pub use free_camera::FreeCamera;
/// The rerun logging layer the [`RerunSink`] uses (its options, viewers, entity paths).
#[cfg(feature = "rerun")]
pub use kinesight_viz as viz;
pub use lock_step::{ClosedLoop, ScenarioReport, StageFailure, Stages};
pub use record::RecordSink;
#[cfg(feature = "rerun")]
pub use rerun_sink::RerunSink;
pub use run::{Mode, PipelineConfig, PipelineError, run};
pub use sink::{
    Event, EventKind, FrameLog, LatencySummary, RunInfo, Sink, SinkError, StageLatency, Summary,
};
pub use stats::{DropCounts, Percentiles};
pub use supervisor::{Decision, FaultPolicy, FrameRecord, Supervisor, SupervisorConfig};
