//! Errors of base-parameter computation and dynamic identification.

use std::path::PathBuf;

use kinesight_robot::RobotError;

/// Everything that can go wrong when computing base parameters, processing data, or identifying.
#[derive(Debug, thiserror::Error)]
pub enum IdentificationError {
    /// An error of the robot models (a joint vector of the wrong length, a non-finite value...).
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The robot has no joints.
    #[error("the robot has no joints: nothing to identify")]
    NoJoints,
    /// A joint that was not described by Khalil-Kleinfinger parameters (or has a beta).
    #[error(
        "joint {joint} (`{name}`) has no plain Khalil-Kleinfinger parameters (built from a URDF \
         or a general placement, or with beta != 0); the closed-form grouping of Theorems 1.1/1.2 \
         needs an MDH chain: use the numeric base parameters instead"
    )]
    NotMdh {
        /// The joint's index, 1-based.
        joint: usize,
        /// The joint's name.
        name: String,
    },
    /// An input of the wrong size.
    #[error("{what} has {got} values, {expected} expected")]
    Length {
        /// Which input.
        what: String,
        /// The size needed.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// An input with NaN or infinite values.
    #[error("{what} contains a non-finite value")]
    NonFinite {
        /// Which input.
        what: String,
    },
    /// An option with a value that cannot be used.
    #[error("option `{name}`: {problem}")]
    Option {
        /// The option's name.
        name: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// Fewer equations than parameters (or than the statistics need).
    #[error(
        "too few equations: {rows} rows for {parameters} parameters (the statistics [1.160] need \
         more rows than parameters; the book's rule is at least 500 per parameter)"
    )]
    TooFewEquations {
        /// The number of scalar equations.
        rows: usize,
        /// The number of parameters.
        parameters: usize,
    },
    /// The regressor of the chosen parameters is rank deficient.
    #[error(
        "the regressor of the {columns} chosen parameters has numeric rank {rank} (condition \
         number {condition:.3e}): the trajectory does not excite them; use base parameters \
         (`numeric_base_parameters`) and an exciting trajectory"
    )]
    RankDeficient {
        /// Numeric rank.
        rank: usize,
        /// Number of columns.
        columns: usize,
        /// sigma_max / sigma_min.
        condition: f64,
    },
    /// A signal too short for the filter or the differentiation.
    #[error("{what}: {len} samples are too few (at least {needed} needed)")]
    SignalTooShort {
        /// Which signal.
        what: String,
        /// Its length.
        len: usize,
        /// The minimum length.
        needed: usize,
    },
    /// A data file that cannot be used.
    #[error("{}{}: {problem}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Log {
        /// The file.
        path: PathBuf,
        /// The 1-based line, if the problem is on one.
        line: Option<usize>,
        /// What is wrong.
        problem: String,
    },
    /// A file that cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The conic solver did not return a usable solution.
    #[error("the semidefinite program was not solved: {status}")]
    Solver {
        /// The solver's status.
        status: String,
    },
}
