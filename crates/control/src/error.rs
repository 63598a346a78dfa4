//! Errors of the controllers.

use kinesight_robot::RobotError;

/// Everything that can go wrong when building or running a controller. Each variant names the
/// input or parameter at fault.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A model evaluation failed (wrong joint count, non-finite state, singular inertia...).
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// A vector of the wrong length.
    #[error("`{what}`: expected {expected} values, got {got}")]
    Length {
        /// The input.
        what: &'static str,
        /// The length the controller was built for.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A non-finite value in an input.
    #[error("`{what}` contains a non-finite value")]
    NonFinite {
        /// The input.
        what: &'static str,
    },
    /// A gain or model parameter out of its valid range.
    #[error("parameter `{name}` = {value}: {problem}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What the valid range is.
        problem: &'static str,
    },
    /// A matrix the law must invert is singular (a singular configuration or a degenerate model).
    #[error("singular matrix: {0}")]
    Singular(&'static str),
}

/// Checks a length.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), ControlError> {
    if expected == got { Ok(()) } else { Err(ControlError::Length { what, expected, got }) }
}

/// Checks that every value is finite.
pub(crate) fn check_finite<'a>(
    what: &'static str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), ControlError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite { what })
    }
}

/// Checks a length and finiteness at once.
pub(crate) fn check_vec(
    what: &'static str,
    expected: usize,
    v: &[f64],
) -> Result<(), ControlError> {
    check_len(what, expected, v.len())?;
    check_finite(what, v)
}

/// Checks that a parameter is finite and `> 0` (or `>= 0` when `allow_zero`).
pub(crate) fn check_positive(
    name: &'static str,
    value: f64,
    allow_zero: bool,
) -> Result<(), ControlError> {
    let ok = value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0));
    if ok {
        Ok(())
    } else {
        Err(ControlError::Parameter {
            name,
            value,
            problem: if allow_zero { "must be finite and >= 0" } else { "must be finite and > 0" },
        })
    }
}
