//! The stages of a closed loop and the lock-step runner.
//!
//! [`Stages`] holds one stage of each kind (the traits of `kinesight-stage`): a frame source,
//! perception, a law, an arm, and the [`Supervisor`]. [`ClosedLoop`] runs them one after the
//! other on the caller's thread, which is deterministic: the same stages give the same records;
//! [`run`](crate::run()) runs the same stages on threads.

use kinesight_camera::Camera;
use kinesight_robot::Robot as Model;
use kinesight_stage::message::{Command, StopReason};
use kinesight_stage::stage::{Arm, ArmStatistics, FrameSource, Law, Perception, StageError};
use nalgebra::Point3;
use serde::Serialize;

use crate::supervisor::{Decision, FrameRecord, Supervisor};

/// A stage's failure, named.
#[derive(Debug, thiserror::Error)]
#[error("{stage} stage: {source}")]
pub struct StageFailure {
    /// The stage (`source`, `perception`, `law`, `arm`).
    pub stage: &'static str,
    /// Its error (typed underneath: `downcast_ref`).
    pub source: StageError,
}

pub(crate) fn failed(stage: &'static str) -> impl Fn(StageError) -> StageFailure {
    move |source| StageFailure { stage, source }
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// The scenario's name.
    pub name: String,
    /// Frames processed.
    pub iterations: usize,
    /// Why it ended.
    pub stop: StopReason,
    /// Whether it converged.
    pub converged: bool,
    /// Final image error (pixels).
    pub final_image_error_px: f64,
    /// Final true translation error of `camera_from_target` against the desired pose (m; NaN
    /// without ground truth).
    pub final_translation_error: f64,
    /// Final true rotation error (deg; NaN without ground truth).
    pub final_rotation_error_deg: f64,
    /// Largest joint-velocity tracking error of the arm (rad/s).
    pub max_velocity_tracking_error: f64,
    /// RMS joint-velocity tracking error (rad/s).
    pub rms_velocity_tracking_error: f64,
    /// Control steps in which a joint stop was hit.
    pub joint_limit_hits: u64,
    /// Every frame.
    pub frames: Vec<FrameRecord>,
}

impl ScenarioReport {
    /// The report of a run from its records and the arm's statistics.
    pub fn new(name: &str, frames: Vec<FrameRecord>, stop: StopReason, arm: ArmStatistics) -> Self {
        let last = frames.last().cloned().unwrap_or_else(FrameRecord::empty);
        ScenarioReport {
            name: name.to_string(),
            iterations: frames.len(),
            converged: stop == StopReason::Converged,
            final_image_error_px: last.image_error_px,
            final_translation_error: last.translation_error,
            final_rotation_error_deg: last.rotation_error_deg,
            max_velocity_tracking_error: arm.max_velocity_tracking_error,
            rms_velocity_tracking_error: arm.rms_velocity_tracking_error,
            joint_limit_hits: arm.joint_limit_hits,
            stop,
            frames,
        }
    }
}

/// One stage of each kind, for [`ClosedLoop`] or the threads of [`run`](crate::run()).
#[derive(Debug)]
pub struct Stages<S, P, L, A> {
    /// The scenario's name.
    pub name: String,
    /// The frames.
    pub source: S,
    /// Detection and estimation.
    pub perception: P,
    /// The law.
    pub law: L,
    /// The arm.
    pub arm: A,
    /// Safety, convergence, records.
    pub supervisor: Supervisor,
    /// The camera's model (for the sinks).
    pub camera: Camera,
    /// The arm's model, when it has one (links for the 3-D view).
    pub model: Option<Model>,
    /// The servoed target's outline in its own frame, for the 3-D view (empty when unknown).
    pub target_outline: Vec<Point3<f64>>,
    frame_period: f64,
    steps_per_frame: usize,
}

impl<S: FrameSource, P: Perception, L: Law, A: Arm> Stages<S, P, L, A> {
    /// The stages of a loop whose camera runs at one frame per `frame_period` seconds. Errors
    /// unless the period is a whole number (at least 1) of the arm's control periods.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: impl Into<String>,
        source: S,
        perception: P,
        law: L,
        arm: A,
        supervisor: Supervisor,
        camera: Camera,
        model: Option<Model>,
        frame_period: f64,
    ) -> Result<Self, StageError> {
        let dt = arm.control_period();
        let steps = frame_period / dt;
        if !(frame_period.is_finite() && dt > 0.0 && steps >= 1.0)
            || (steps - steps.round()).abs() > 1e-6
        {
            return Err(format!(
                "the frame period {frame_period} s is not a whole number of the arm's control \
                 period {dt} s"
            )
            .into());
        }
        if model.as_ref().is_some_and(|m| m.dof() != arm.dof()) {
            return Err("the arm's model and the arm have different joint counts".into());
        }
        Ok(Self {
            name: name.into(),
            source,
            perception,
            law,
            arm,
            supervisor,
            camera,
            model,
            target_outline: Vec::new(),
            frame_period,
            steps_per_frame: steps.round() as usize,
        })
    }

    /// The camera's frame period (s).
    pub fn frame_period(&self) -> f64 {
        self.frame_period
    }

    /// The arm's control steps per frame.
    pub fn steps_per_frame(&self) -> usize {
        self.steps_per_frame
    }

    /// The report of a run from its records and the arm's statistics.
    pub fn report(&self, frames: Vec<FrameRecord>, stop: StopReason) -> ScenarioReport {
        ScenarioReport::new(&self.name, frames, stop, self.arm.statistics())
    }

    /// Commands joint velocities (none: stop) and lets one frame period pass.
    pub fn follow(&mut self, qd: Option<&[f64]>) -> Result<(), StageError> {
        self.arm.command(qd.map_or(Command::Stop, Command::JointVelocity))?;
        for _ in 0..self.steps_per_frame {
            self.arm.step()?;
        }
        Ok(())
    }
}

/// The stages in lock step on one thread: deterministic, the same records run after run.
#[derive(Debug)]
pub struct ClosedLoop<S, P, L, A> {
    /// The stages.
    pub stages: Stages<S, P, L, A>,
}

impl<S: FrameSource, P: Perception, L: Law, A: Arm> ClosedLoop<S, P, L, A> {
    /// The loop of these stages.
    pub fn new(stages: Stages<S, P, L, A>) -> Self {
        Self { stages }
    }

    /// One frame: take the arm's state, the frame seen there, measure, decide, let the arm
    /// follow for one frame period (not after the converged frame). `None` when the source has
    /// no more frames.
    pub fn step(&mut self) -> Result<Option<Decision>, StageFailure> {
        let s = &mut self.stages;
        let arm = s.arm.state().map_err(failed("arm"))?;
        let Some(frame) = s.source.frame(&arm).map_err(failed("source"))? else {
            return Ok(None);
        };
        let truth = frame.truth;
        let measurement = s.perception.measure(&frame.image).map_err(failed("perception"))?;
        let decision = s
            .supervisor
            .decide(&mut s.law, &measurement, &arm, truth.as_ref())
            .map_err(failed("law"))?;
        if !matches!(decision.stop, Some(StopReason::Converged)) {
            s.follow(Some(decision.qd.as_slice())).map_err(failed("arm"))?;
        }
        Ok(Some(decision))
    }

    /// Runs to the end.
    pub fn run(mut self) -> Result<ScenarioReport, StageFailure> {
        let mut frames = Vec::new();
        let stop = loop {
            let Some(decision) = self.step()? else { break StopReason::EndOfSource };
            frames.push(decision.record);
            if let Some(s) = decision.stop {
                break s;
            }
        };
        Ok(self.stages.report(frames, stop))
    }

    /// Hands the stages over (to run them on threads).
    pub fn into_stages(self) -> Stages<S, P, L, A> {
        self.stages
    }
}
