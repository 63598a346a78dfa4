//! The error type of the crate.

use thiserror::Error;

/// Everything that can go wrong while building features, running a task or loading a scenario.
///
/// Bad input is an error that names what was wrong; a singular interaction matrix is *not* an
/// error (the pseudo-inverse drops the singular directions and the rank drop is reported in the
/// [`crate::Diagnostics`]), but a configuration where a feature itself is undefined is.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ServoError {
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// What was not finite (a feature, a matrix, an input vector).
        what: &'static str,
    },
    /// A depth that must be positive (a point in front of the camera) is not.
    #[error("{what}: depth {depth} is not positive (the point is not in front of the camera)")]
    NotInFront {
        /// Which point or quantity.
        what: &'static str,
        /// The offending depth.
        depth: f64,
    },
    /// A feature is undefined at this configuration (e.g. the orientation of a symmetric shape,
    /// the polar angle of a point at the image centre, a line through the optical centre).
    #[error("degenerate {feature}: {reason}")]
    Degenerate {
        /// The feature.
        feature: &'static str,
        /// Why it is undefined here.
        reason: &'static str,
    },
    /// Two vectors or matrices do not have matching sizes.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dimension {
        /// What was being sized.
        what: &'static str,
        /// The expected size.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// The current and desired features of one task entry are of different kinds.
    #[error("feature kinds differ: current is {current}, desired is {desired}")]
    KindMismatch {
        /// Kind of the current feature.
        current: &'static str,
        /// Kind of the desired feature.
        desired: &'static str,
    },
    /// No feature was added to the task.
    #[error("the task has no feature")]
    EmptyTask,
    /// A selection picks no component of the feature, or a component it does not have.
    #[error("selection {mask:#b} is invalid for a feature of dimension {dim}")]
    BadSelection {
        /// The selection mask.
        mask: u32,
        /// The feature's dimension.
        dim: usize,
    },
    /// A matrix the control mode needs (cVe, eJe, ...) was never set.
    #[error("the control mode needs {what}, which was not set")]
    Missing {
        /// The missing matrix.
        what: &'static str,
    },
    /// The classical projection operator leaves no free degree of freedom (rank J1 = n).
    #[error("no degree of freedom is free for a secondary task (task rank {rank} = {dof} dof)")]
    NoFreeDof {
        /// The rank of the task Jacobian.
        rank: usize,
        /// The number of controlled degrees of freedom.
        dof: usize,
    },
    /// The control law was asked for something before `compute_control_law` ran.
    #[error("{what} needs compute_control_law to run first")]
    NotComputed {
        /// What was asked.
        what: &'static str,
    },
    /// A parameter is out of its valid range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A scenario file could not be read or is invalid.
    #[error("scenario {path}: {message}")]
    Scenario {
        /// The file.
        path: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The robot model failed (eye-in-hand arm variant).
    #[error("robot model: {0}")]
    Robot(String),
}

impl From<kinesight_robot::RobotError> for ServoError {
    fn from(e: kinesight_robot::RobotError) -> Self {
        ServoError::Robot(e.to_string())
    }
}

/// Returns `Err(NonFinite)` when `x` is NaN or infinite.
#[inline]
pub(crate) fn finite(x: f64, what: &'static str) -> Result<f64, ServoError> {
    if x.is_finite() { Ok(x) } else { Err(ServoError::NonFinite { what }) }
}

/// Returns `Err(NotInFront)` unless `z` is finite and positive.
#[inline]
pub(crate) fn positive_depth(z: f64, what: &'static str) -> Result<f64, ServoError> {
    if !z.is_finite() {
        Err(ServoError::NonFinite { what })
    } else if z <= 0.0 {
        Err(ServoError::NotInFront { what, depth: z })
    } else {
        Ok(z)
    }
}
