//! Errors of the robot models.

use std::path::PathBuf;

/// Everything that can go wrong when describing a robot or evaluating its models.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A robot file could not be read.
    #[error("cannot read robot file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A robot file is not valid TOML or does not match the schema (the message names the field).
    #[error("robot file {path}: {message}")]
    Parse {
        /// The file (or `<string>` for in-memory text).
        path: PathBuf,
        /// The parser's message, with line, column and field.
        message: String,
    },
    /// A field has a value the models cannot use (NaN, an inverted limit, a wrong length...).
    #[error("robot file {path}: field `{field}`: {problem}")]
    Field {
        /// The file (or `<string>`).
        path: PathBuf,
        /// The field's path, e.g. `joints[2].alpha`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A URDF file could not be turned into a serial chain.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A name that is neither a readable file nor a shipped robot.
    #[error("unknown robot `{name}`: no such file, and not a shipped robot (shipped: {shipped})")]
    UnknownRobot {
        /// What was asked for.
        name: String,
        /// The shipped robot names, comma separated.
        shipped: String,
    },
    /// A joint vector of the wrong length.
    #[error("expected {expected} joint values, got {got}")]
    DofMismatch {
        /// The robot's number of joints.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A non-finite value in a joint vector or a target.
    #[error("{what} contains a non-finite value")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A frame index that does not exist on this robot.
    #[error("frame {index} does not exist: the robot has links 0..={links}")]
    NoSuchFrame {
        /// The index asked for.
        index: usize,
        /// The last link index.
        links: usize,
    },
    /// A closed-form solver asked of a robot whose structure it does not fit.
    #[error("closed-form inverse geometric model not available for this robot: {0}")]
    Structure(String),
    /// A target pose outside the workspace.
    #[error("target unreachable: {0}")]
    Unreachable(String),
    /// A matrix that must be inverted is singular (or too close to singular).
    #[error("singular matrix: {0}")]
    Singular(String),
    /// An iterative solver that did not reach its tolerance.
    #[error(
        "inverse geometric model did not converge: residual {residual:.3e} after {iterations} iterations ({reason})"
    )]
    NotConverged {
        /// The final error norm (position in m and orientation in rad, stacked).
        residual: f64,
        /// Iterations used.
        iterations: usize,
        /// Why it stopped.
        reason: &'static str,
    },
}
