//! Dynamic identification of serial robots (Dombre & Khalil, section 1.6).
//!
//! The pipeline, module by module:
//!
//! * [`trajectory`]: exciting trajectories, finite Fourier series per joint with analytic
//!   derivatives, optimised for cond(W_base) [1.164]/[1.165] under position, velocity and
//!   acceleration limits (seeded random search).
//! * [`signal`]: zero-phase Butterworth low-pass (forward-backward with edge padding),
//!   central differences [1.166], decimation, resampling, torques from currents [1.167]/[1.168].
//! * [`data`]: samples, the processing of raw logs (filter q, differentiate twice), simulated
//!   samples, and the stacked system `Y = W chi` grouped by joint [1.173] with parallel filtering
//!   and decimation of Y and every column of W (pitfall P14).
//! * [`least_squares`]: ordinary least squares [1.158] by QR, sigma_rho, covariance and relative
//!   standard deviations [1.159]-[1.163] with the 10 % threshold; weighted least squares per joint;
//!   sequential identification by link blocks [1.175]-[1.178]; validation by prediction error.
//! * [`consistent`]: physically consistent identification: the least-squares fit with every
//!   link's pseudo-inertia positive semidefinite, a semidefinite program solved by clarabel
//!   (feature `sdp`, on by default), and the feasibility test of a set of base parameters.
//! * [`log`]: the CSV and Franka log formats and the residual CSV.
//!
//! Typical use:
//!
//! ```no_run
//! use kinesight_identify::base_parameters::{numeric_base_parameters, BaseParameterOptions};
//! use kinesight_identify::identification::{data, least_squares, log};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let robot = kinesight_robot::description::load("panda")?;
//! let base = numeric_base_parameters(&robot, &BaseParameterOptions::default())?;
//! let raw = log::read_csv_log(std::path::Path::new("log.csv"), robot.dof(), None)?;
//! let samples = data::process(&raw, &data::ProcessingOptions::default())?;
//! let system = data::stack(&robot, &samples, data::Columns::Base(&base),
//!     &data::StackOptions { decimation: 5, ..Default::default() }, None)?;
//! let estimate = least_squares::ordinary_least_squares(&system, &Default::default())?;
//! println!("{}", estimate.table(least_squares::WELL_IDENTIFIED_PERCENT));
//! # Ok(()) }
//! ```

pub mod consistent;
pub mod data;
mod error;
pub mod least_squares;
pub mod log;
pub mod signal;
pub mod trajectory;

pub use data::{
    Columns, IdentificationSystem, ProcessingOptions, RawLog, Samples, StackOptions, Validation,
    VelocitySource, process, simulate, stack,
};
pub use error::IdentificationError;
pub use least_squares::{
    Estimate, LeastSquaresOptions, LsMethod, SequentialEstimate, SequentialStep,
    WELL_IDENTIFIED_PERCENT, WeightedEstimate, ordinary_least_squares, sequential_least_squares,
    weighted_least_squares,
};
pub use trajectory::{
    Criterion, ExcitationOptions, ExcitingTrajectory, FourierTrajectory,
    optimise_exciting_trajectory,
};

/// Progress of a long computation, passed to the callbacks of [`optimise_exciting_trajectory`]
/// and [`stack`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress<'a> {
    /// What is being computed.
    pub stage: &'a str,
    /// Units done.
    pub done: usize,
    /// Units in all.
    pub total: usize,
}
