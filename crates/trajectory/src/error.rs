//! Errors of the trajectory generators.

use kinesight_robot::RobotError;

/// Everything that can go wrong when planning or evaluating a trajectory. Each variant names the
/// input at fault; no generator panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// Two inputs that must have one entry per joint (or per waypoint) differ in length.
    #[error("{what}: expected {expected} values, got {got}")]
    DofMismatch {
        /// Which input.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or an infinity where a finite number is required.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The entry (joint, waypoint...).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A kinematic or dynamic limit that is not usable (zero, negative, NaN, or min above max).
    #[error("{what}[{index}] = {value}: {problem}")]
    InvalidLimit {
        /// Which limit (`max_velocity`, `max_torque`...).
        what: &'static str,
        /// The joint.
        index: usize,
        /// The value given.
        value: f64,
        /// What a valid value is.
        problem: &'static str,
    },
    /// An input that is out of its valid range (a time grid that does not increase, a duration
    /// below zero...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The target (or an intermediate) state cannot be reached within the limits, e.g. a target
    /// velocity above the velocity limit.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// The motion would leave the position limits of a joint.
    #[error(
        "joint {joint} leaves its position limits [{min}, {max}] (reaches {reached} at t = {time:.6} s)"
    )]
    PositionLimit {
        /// The joint (0-based).
        joint: usize,
        /// The lower limit.
        min: f64,
        /// The upper limit.
        max: f64,
        /// The position reached.
        reached: f64,
        /// When.
        time: f64,
    },
    /// A Cartesian path that crosses a joint limit of the robot.
    #[error(
        "joint {joint} leaves its limits at path parameter r = {r:.6} (value {value:.6} rad or m)"
    )]
    JointLimitOnPath {
        /// The joint (0-based).
        joint: usize,
        /// Where along the path, in [0, 1].
        r: f64,
        /// The joint value the inverse model gave.
        value: f64,
    },
    /// A Cartesian path that passes through (or too near) a singular configuration.
    #[error(
        "singular configuration at path parameter r = {r:.6}: {measure} = {value:.3e} below {threshold:.3e}"
    )]
    SingularOnPath {
        /// Where along the path, in [0, 1].
        r: f64,
        /// Which dexterity measure tripped (`lowest singular value`, `wrist |S5|`...).
        measure: &'static str,
        /// Its value.
        value: f64,
        /// The threshold it fell below.
        threshold: f64,
    },
    /// A Cartesian path whose inverse-model solution jumps (a branch change): the joint motion
    /// between two path samples exceeds what the path allows.
    #[error(
        "the joint solution jumps by {jump:.4} rad at path parameter r = {r:.6} (branch change or unreachable pose)"
    )]
    BranchJump {
        /// Where along the path, in [0, 1].
        r: f64,
        /// The largest joint increment between two consecutive samples.
        jump: f64,
    },
    /// No trajectory satisfies every constraint (empty feasible set, infeasible SOCP...).
    #[error("infeasible: {0}")]
    Infeasible(String),
    /// A numerical solver failed (status other than solved).
    #[error("solver failed: {0}")]
    Solver(String),
    /// A robot model error (wrong joint count, non-finite joint values...).
    #[error(transparent)]
    Robot(#[from] RobotError),
}

/// Result alias of this crate.
pub type Result<T, E = TrajectoryError> = std::result::Result<T, E>;

/// Checks that `values` has `expected` finite entries.
pub(crate) fn check_finite(what: &'static str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(TrajectoryError::DofMismatch { what, expected, got: values.len() });
    }
    check_all_finite(what, values)
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_all_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(TrajectoryError::NonFinite { what, index, value: values[index] }),
        None => Ok(()),
    }
}

/// Checks that `values` has `expected` entries, each finite and > 0.
pub(crate) fn check_positive(what: &'static str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(TrajectoryError::DofMismatch { what, expected, got: values.len() });
    }
    for (index, &value) in values.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(TrajectoryError::InvalidLimit {
                what,
                index,
                value,
                problem: "must be finite and > 0",
            });
        }
    }
    Ok(())
}
