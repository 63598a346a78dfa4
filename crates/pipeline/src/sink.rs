//! What the sinks get: the run's description before the first frame, one [`FrameLog`] per frame,
//! the [`Event`]s, and the [`Summary`] at the end; and the [`Sink`] trait.

use serde::Serialize;

use kinesight_stage::message::{ArmState, Frame, Measurement};

use crate::lock_step::ScenarioReport;
use crate::run::Mode;
use crate::stats::{DropCounts, Percentiles};
use crate::supervisor::FrameRecord;

/// What the sinks get before the first frame.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// The scenario's name.
    pub name: String,
    /// The camera model.
    pub camera: kinesight_camera::Camera,
    /// The measurement of the desired image.
    pub desired: Measurement,
    /// The robot model, when the arm has one (links for the 3-D view).
    pub model: Option<kinesight_robot::Robot>,
    /// Frame period (s).
    pub frame_period: f64,
    /// The mode.
    pub mode: Mode,
    /// The servoed target's outline in its own frame (empty when unknown).
    pub target_outline: Vec<nalgebra::Point3<f64>>,
}

/// Wall-clock time spent in each stage for one frame (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StageLatency {
    /// The source stage: rendering (simulated camera), reading and decoding (a recording, a
    /// video, a camera).
    pub render: f64,
    /// Detection and pose.
    pub perceive: f64,
    /// Features, interaction matrix and law.
    pub decide: f64,
    /// From the start of rendering to the command being sent to the robot.
    pub frame_to_command: f64,
}

/// Everything logged for one frame.
#[derive(Debug, Clone)]
pub struct FrameLog {
    /// The deterministic record (errors, joints, command).
    pub record: FrameRecord,
    /// The arm when the frame was taken.
    pub arm: ArmState,
    /// The image and its ground truth (when the source has it).
    pub frame: Frame,
    /// What perception measured.
    pub measurement: Measurement,
    /// The task error vector `e = s - s*`.
    pub error: Vec<f64>,
    /// The camera twist the law asked for (camera frame, `[v; omega]`), when computed.
    pub camera_twist: Option<[f64; 6]>,
    /// Stage latencies.
    pub latency: StageLatency,
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// The error fell below the threshold.
    Converged,
    /// The iteration limit.
    MaxIterations,
    /// Perception lost the features: the arm was stopped.
    FeaturesLost,
    /// A frame or a command was too old: the arm was stopped.
    Stale,
    /// The law lost rank: the arm was stopped.
    SingularLaw,
    /// A fault (`stop.on_fault = "wait"`): the arm is held still until it clears.
    Holding,
    /// The fault cleared: servoing goes on.
    Resumed,
    /// The run was interrupted (Ctrl-C): the arm was stopped.
    Interrupted,
    /// A stage failed: the arm was stopped.
    StageFailed,
    /// A joint reached a position limit: the arm was stopped.
    JointLimit,
    /// The source has no more frames (the end of a recording).
    EndOfSource,
}

/// A logged event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Robot time (s).
    pub time: f64,
    /// The frame it concerns.
    pub frame: Option<usize>,
    /// What.
    pub kind: EventKind,
    /// Details.
    pub message: String,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Records and final errors (deterministic in lock step).
    pub report: ScenarioReport,
    /// Events in order (deterministic in lock step).
    pub events: Vec<Event>,
    /// The mode.
    pub mode: Mode,
    /// Per-stage latency percentiles (wall clock).
    pub latency: LatencySummary,
    /// Messages dropped between stages.
    pub dropped: DropCounts,
    /// Wall-clock duration of the run (s).
    pub wall_time: f64,
}

/// Latency percentiles of each stage (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LatencySummary {
    /// The source stage (rendering, or reading a recording, a video, a camera).
    pub render: Percentiles,
    /// Detection and pose.
    pub perceive: Percentiles,
    /// The law.
    pub decide: Percentiles,
    /// From frame to command.
    pub frame_to_command: Percentiles,
}

/// A sink's error.
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Where the frames go (a rerun recording, a dataset writer, a test).
pub trait Sink: Send {
    /// Before the first frame.
    fn start(&mut self, _info: &RunInfo) -> Result<(), SinkError> {
        Ok(())
    }
    /// One frame.
    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError>;
    /// An event.
    fn event(&mut self, _event: &Event) -> Result<(), SinkError> {
        Ok(())
    }
    /// After the last frame, also after an error or an interruption: flush.
    fn finish(&mut self, _summary: Option<&Summary>) -> Result<(), SinkError> {
        Ok(())
    }
}
