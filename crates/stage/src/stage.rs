//! The stage traits. A closed loop (`kinesight-pipeline`) runs one of each, on one thread in
//! lock step or on their own threads: a [`FrameSource`] gives the frame seen at the arm's
//! state, [`Perception`] measures it, the [`Law`] turns the measurement into joint velocities,
//! and the [`Arm`] follows them.
//!
//! Errors cross the stage boundary as a boxed [`StageError`]; the runner names the stage that
//! failed, and the typed error stays reachable through `downcast_ref`.

use crate::image::GrayImage;
use crate::message::{ArmState, Command, Frame, Measurement};

/// A stage's error, as the runner receives it.
pub type StageError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Frames: a simulated camera, a recording, a video file or a live camera.
pub trait FrameSource: Send {
    /// The frame seen when the arm is at `arm` (a simulated camera renders from it; a recording
    /// or a real camera gives its next frame), or `None` when the source has no more.
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError>;
}

/// Detection and estimation: one image in, one measurement out.
pub trait Perception: Send {
    /// Measures one image ([`Measurement::Lost`] when nothing usable is in it).
    fn measure(&mut self, image: &GrayImage) -> Result<Measurement, StageError>;
}

/// What a law computed for one measurement (borrowed from the law's workspace).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOutput<'a> {
    /// The joint velocities to command.
    pub joint_velocities: &'a [f64],
    /// The task error `e = s - s*`.
    pub error: &'a [f64],
    /// `Some((rank, needed))` when the task's Jacobian lost rank: the command is not to be
    /// followed.
    pub singular: Option<(usize, usize)>,
}

/// A control law: from a measurement and the arm's state to joint velocities.
pub trait Law: Send {
    /// The command for `measurement`, taken with the arm at `arm` (not [`Measurement::Lost`]).
    fn command(
        &mut self,
        measurement: &Measurement,
        arm: &ArmState,
    ) -> Result<LawOutput<'_>, StageError>;

    /// The largest image error of `measurement` against the desired one (pixels; infinite
    /// when lost).
    fn image_error_px(&self, measurement: &Measurement) -> f64;

    /// The camera twist (camera frame, `[v; omega]`) that joint velocities `qd` give at `arm`,
    /// for logging; `None` where the law has no camera twist.
    fn camera_twist(&self, qd: &[f64], arm: &ArmState) -> Option<[f64; 6]>;

    /// The measurement of the desired image.
    fn desired(&self) -> &Measurement;
}

/// How well an arm followed its commands over a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmStatistics {
    /// Largest joint-velocity tracking error (rad/s).
    pub max_velocity_tracking_error: f64,
    /// RMS joint-velocity tracking error (rad/s).
    pub rms_velocity_tracking_error: f64,
    /// Control steps in which a joint stop was hit.
    pub joint_limit_hits: u64,
}

impl ArmStatistics {
    /// Of an arm that follows no command (a recording, the camera alone): NaN errors, no hit.
    pub const UNTRACKED: ArmStatistics = ArmStatistics {
        max_velocity_tracking_error: f64::NAN,
        rms_velocity_tracking_error: f64::NAN,
        joint_limit_hits: 0,
    };
}

/// An arm: its state out, commands in, one control step at a time.
pub trait Arm: Send {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// The state the other stages see.
    fn state(&mut self) -> Result<ArmState, StageError>;

    /// The control period (s): the time one [`Arm::step`] advances.
    fn control_period(&self) -> f64;

    /// Sets the command followed from the next step on.
    fn command(&mut self, command: Command<'_>) -> Result<(), StageError>;

    /// Lets one control period pass.
    fn step(&mut self) -> Result<(), StageError>;

    /// Tracking statistics so far.
    fn statistics(&self) -> ArmStatistics;
}

impl<T: FrameSource + ?Sized> FrameSource for Box<T> {
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError> {
        (**self).frame(arm)
    }
}

impl<T: Perception + ?Sized> Perception for Box<T> {
    fn measure(&mut self, image: &GrayImage) -> Result<Measurement, StageError> {
        (**self).measure(image)
    }
}

impl<T: Law + ?Sized> Law for Box<T> {
    fn command(
        &mut self,
        measurement: &Measurement,
        arm: &ArmState,
    ) -> Result<LawOutput<'_>, StageError> {
        (**self).command(measurement, arm)
    }
    fn image_error_px(&self, measurement: &Measurement) -> f64 {
        (**self).image_error_px(measurement)
    }
    fn camera_twist(&self, qd: &[f64], arm: &ArmState) -> Option<[f64; 6]> {
        (**self).camera_twist(qd, arm)
    }
    fn desired(&self) -> &Measurement {
        (**self).desired()
    }
}

impl<T: Arm + ?Sized> Arm for Box<T> {
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn state(&mut self) -> Result<ArmState, StageError> {
        (**self).state()
    }
    fn control_period(&self) -> f64 {
        (**self).control_period()
    }
    fn command(&mut self, command: Command<'_>) -> Result<(), StageError> {
        (**self).command(command)
    }
    fn step(&mut self) -> Result<(), StageError> {
        (**self).step()
    }
    fn statistics(&self) -> ArmStatistics {
        (**self).statistics()
    }
}
