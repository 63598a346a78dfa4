//! Errors of geometric calibration.

use kinesight_robot::RobotError;

/// Everything that can go wrong when building a calibration model, assembling measurements or
/// solving.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// An error of the robot models (a joint vector of the wrong length, a non-finite value...).
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The robot has no joints.
    #[error("the robot has no joints: nothing to calibrate")]
    NoJoints,
    /// A joint that was not described by Khalil-Kleinfinger parameters.
    #[error(
        "joint {joint} (`{name}`) has no Khalil-Kleinfinger parameters (it was built from a URDF or \
         a general placement); calibration needs an MDH chain"
    )]
    NotMdh {
        /// The joint's index, 1-based.
        joint: usize,
        /// The joint's name.
        name: String,
    },
    /// A nominal value that is NaN or infinite.
    #[error("{what} contains a non-finite value")]
    NonFinite {
        /// Which input.
        what: String,
    },
    /// A parameter vector of the wrong length.
    #[error("parameter vector has {got} values, the calibration model has {expected}")]
    ParameterCount {
        /// The model's number of parameters.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A parameter index beyond the model's parameters, or given twice.
    #[error(
        "parameter index {index} is out of range or repeated (the model has {count} parameters)"
    )]
    ParameterIndex {
        /// The index given.
        index: usize,
        /// The model's number of parameters.
        count: usize,
    },
    /// The base or tool transform cannot be written in the 6-parameter form [1.44]/[1.46].
    #[error(
        "the {which} transform cannot be written as Rot(z)Trans(z)Rot(x)Trans(x)Rot(z)Trans(z): {problem}"
    )]
    Decomposition {
        /// `base` or `tool`.
        which: &'static str,
        /// What went wrong.
        problem: String,
    },
    /// A measurement that cannot be used.
    #[error("measurement {index}: {problem}")]
    Measurement {
        /// The measurement's index in its list.
        index: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// Fewer equations than the statistics need.
    #[error(
        "too few equations: {rows} rows for {parameters} parameters (the statistics [1.69] need \
         more rows than parameters; take more configurations)"
    )]
    TooFewEquations {
        /// The number of scalar equations.
        rows: usize,
        /// The number of parameters to identify.
        parameters: usize,
    },
    /// No parameter is identifiable from the measurements.
    #[error("no parameter is identifiable from these measurements")]
    NothingIdentifiable,
    /// The observation matrix of the chosen parameters is rank deficient.
    #[error(
        "the observation matrix W of the {columns} chosen parameters has rank {rank} at iteration \
         {iteration}: choose only identifiable parameters (see `select_independent_columns`) or \
         better configurations; for autonomous pairs and plane differences take the identifiable \
         set from measurements consistent with the nominal model (e.g. simulated), since W's \
         structural zeros hold only for consistent measurements"
    )]
    RankDeficient {
        /// Numeric rank of W.
        rank: usize,
        /// Number of columns.
        columns: usize,
        /// The iteration (1-based linear solve; 0 for the final statistics).
        iteration: usize,
    },
    /// An option with a value the solvers cannot use.
    #[error("option `{name}`: {problem}")]
    Option {
        /// The option's name.
        name: &'static str,
        /// What is wrong.
        problem: String,
    },
    /// The numeric inverse geometric model did not reach its tolerance.
    #[error(
        "numeric inverse geometric model did not converge: pose error {residual:.3e} after {iterations} iterations"
    )]
    IgmNotConverged {
        /// The final pose-error norm.
        residual: f64,
        /// Iterations used.
        iterations: usize,
    },
    /// The cost became non-finite during the iterations.
    #[error("the solver diverged: non-finite cost at iteration {iteration}")]
    Diverged {
        /// The iteration.
        iteration: usize,
    },
}
