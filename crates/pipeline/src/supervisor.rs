//! The supervisor: the per-frame logic around the law. It stops the arm at once when the
//! features are lost or the law turns singular (or holds it, `on_fault = wait`, until they come
//! back), saturates the joint velocities, detects convergence and the iteration limit, and
//! writes the frame's record.

use kinesight_spatial::{Pose, pose_to_vector};
use kinesight_stage::message::{ArmState, Measurement, StopReason, Truth};
use kinesight_stage::stage::{Law, StageError};
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};

/// What a fault (features lost, a singular law) does after the arm is stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultPolicy {
    /// End the run.
    #[default]
    Stop,
    /// Hold the arm and go on measuring.
    Wait,
}

/// The supervisor's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SupervisorConfig {
    /// Converged when the image error falls below this (pixels).
    pub threshold_px: f64,
    /// Frames at most (at least 1).
    pub max_iterations: usize,
    /// Joint velocity limits of the commands, one per joint (none: no saturation).
    pub max_joint_velocity: Option<Vec<f64>>,
    /// The joints' position limits `[lower, upper]` (infinite where a joint has none): a joint
    /// at or past one stops the arm (none: no check).
    pub joint_limits: Option<Vec<[f64; 2]>>,
    /// The desired `camera_from_target`, against which the true pose errors are recorded.
    pub desired_pose: Pose,
    /// What a fault does.
    pub on_fault: FaultPolicy,
}

/// One frame of a run (in lock step identical run to run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Frame number.
    pub iteration: usize,
    /// Arm time at the frame (s).
    pub time: f64,
    /// Largest image error against the desired image (pixels).
    pub image_error_px: f64,
    /// `||e||` of the task.
    pub error_norm: f64,
    /// True translation error `|t - t*|` of `camera_from_target` (m; NaN without ground truth).
    pub translation_error: f64,
    /// True rotation error (deg; NaN without ground truth).
    pub rotation_error_deg: f64,
    /// Estimated minus true pose (translation, m) when a tag pose was estimated and the truth
    /// is known.
    pub pose_estimate_error: Option<f64>,
    /// Joint positions.
    pub q: Vec<f64>,
    /// Joint velocities commanded by the law.
    pub qd_command: Vec<f64>,
    /// `|qd_cmd - qd|` of the joint-level loop at the frame (rad/s): how well the arm follows
    /// the previous command.
    pub velocity_tracking_error: f64,
    /// Why the arm is held still at this frame (`on_fault = "wait"`), if it is.
    pub held: Option<String>,
}

impl FrameRecord {
    /// A record of nothing (NaN errors), for a run without frames.
    pub fn empty() -> Self {
        FrameRecord {
            iteration: 0,
            time: 0.0,
            image_error_px: f64::NAN,
            error_norm: f64::NAN,
            translation_error: f64::NAN,
            rotation_error_deg: f64::NAN,
            pose_estimate_error: None,
            q: Vec::new(),
            qd_command: Vec::new(),
            velocity_tracking_error: f64::NAN,
            held: None,
        }
    }
}

/// What the supervisor decided for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Joint velocities to command (zero when the run stops for safety).
    pub qd: DVector<f64>,
    /// The task error `e = s - s*` (empty when nothing was computed).
    pub error: Vec<f64>,
    /// The frame's record.
    pub record: FrameRecord,
    /// Why the run ends after this frame, if it does.
    pub stop: Option<StopReason>,
}

/// The supervisor (module docs).
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: SupervisorConfig,
    iteration: usize,
}

impl Supervisor {
    /// A supervisor; errors for a threshold that is not positive, no iteration, or a velocity
    /// limit that is not positive.
    pub fn new(config: SupervisorConfig) -> Result<Self, StageError> {
        if !(config.threshold_px.is_finite() && config.threshold_px > 0.0) {
            return Err(format!("threshold {} px must be finite and > 0", config.threshold_px))?;
        }
        if config.max_iterations == 0 {
            return Err("max_iterations must be > 0".into());
        }
        if let Some(v) = &config.max_joint_velocity
            && v.iter().any(|x| !(*x > 0.0))
        {
            return Err(format!("joint velocity limits {v:?} must be > 0"))?;
        }
        if let Some(limits) = &config.joint_limits
            && limits.iter().any(|[l, u]| !(l <= u))
        {
            return Err(format!("joint limits {limits:?}: each needs lower <= upper"))?;
        }
        Ok(Self { config, iteration: 0 })
    }

    /// Decides the command for a measurement of the frame taken with the arm at `arm`, whose
    /// ground truth (when the source has it) is `truth`.
    pub fn decide<L: Law + ?Sized>(
        &mut self,
        law: &mut L,
        measurement: &Measurement,
        arm: &ArmState,
        truth: Option<&Truth>,
    ) -> Result<Decision, StageError> {
        let (te, re) = truth.map_or((f64::NAN, f64::NAN), |t| {
            pose_error(&t.camera_from_target, &self.config.desired_pose)
        });
        let mut record = FrameRecord {
            iteration: self.iteration,
            time: arm.time,
            image_error_px: law.image_error_px(measurement),
            error_norm: f64::NAN,
            translation_error: te,
            rotation_error_deg: re,
            pose_estimate_error: match (measurement, truth) {
                (Measurement::Tag { camera_from_target, .. }, Some(t)) => Some(
                    (camera_from_target.translation.vector
                        - t.camera_from_target.translation.vector)
                        .norm(),
                ),
                _ => None,
            },
            q: arm.q.iter().copied().collect(),
            qd_command: Vec::new(),
            velocity_tracking_error: arm.velocity_tracking_error,
            held: None,
        };
        self.iteration += 1;
        let mut qd = DVector::zeros(arm.q.len());
        let mut error = Vec::new();
        let mut stop = None;
        let at_limit = self.config.joint_limits.as_ref().and_then(|limits| {
            arm.q.iter().zip(limits).position(|(q, [l, u])| *q <= *l || *q >= *u)
        });
        if let Some(joint) = at_limit {
            // safety first: a joint on its stop is not servoed further
            stop = Some(StopReason::JointLimit { joint, position: arm.q[joint] });
        } else if let Measurement::Lost { reason } = measurement {
            // safety: the arm is commanded to stop within this control period
            stop = Some(StopReason::FeaturesLost { reason: *reason });
        } else {
            let out = law.command(measurement, arm)?;
            if out.joint_velocities.len() != qd.len() {
                return Err(format!(
                    "the law gave {} joint velocities for {} joints",
                    out.joint_velocities.len(),
                    qd.len()
                ))?;
            }
            qd.copy_from_slice(out.joint_velocities);
            error.extend_from_slice(out.error);
            if let Some(max) = &self.config.max_joint_velocity {
                kinesight_servo::saturate_velocities(qd.as_mut_slice(), max);
            }
            record.error_norm =
                nalgebra::DVectorView::from_slice(out.error, out.error.len()).norm();
            if let Some((rank, needed)) = out.singular {
                // the pseudo-inverse dropped directions: do not move along what is left
                qd.fill(0.0);
                stop = Some(StopReason::SingularLaw { rank, needed });
            } else if record.image_error_px < self.config.threshold_px {
                stop = Some(StopReason::Converged);
                qd.fill(0.0);
            }
        }
        if self.config.on_fault == FaultPolicy::Wait
            && let Some(fault @ (StopReason::FeaturesLost { .. } | StopReason::SingularLaw { .. })) =
                &stop
        {
            record.held = Some(fault.to_string());
            stop = None;
        }
        if stop.is_none() && self.iteration >= self.config.max_iterations {
            stop = Some(StopReason::MaxIterations);
        }
        record.qd_command = qd.iter().copied().collect();
        Ok(Decision { qd, error, record, stop })
    }

    /// Frames decided so far.
    pub fn iterations(&self) -> usize {
        self.iteration
    }
}

/// `(|t - t*|, angle of R*^T R in degrees)`.
fn pose_error(actual: &Pose, desired: &Pose) -> (f64, f64) {
    let t = (actual.translation.vector - desired.translation.vector).norm();
    let v = pose_to_vector(&(desired.inverse() * actual));
    (t, Vector3::new(v[3], v[4], v[5]).norm().to_degrees())
}
