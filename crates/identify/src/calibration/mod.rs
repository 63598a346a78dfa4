//! Geometric calibration (Dombre & Khalil, section 1.4).
//!
//! * [`CalibrationModel`] ([`model`](mod@model)): the complete parameter set of Table 1.2 — base Z
//!   in the 6-parameter form [1.44] merged with joint 1 per [1.45], per joint
//!   `(beta, alpha, d, theta, r)` [1.43], tool E in the 6-parameter form [1.46] merged with joint n
//!   per [1.47] — with names, nominal values, the complete DGM and the rebuilt
//!   [`kinesight_robot::Robot`] for any parameter vector.
//! * [`differential`]: the generalised differential model Psi [1.49]-[1.54] (6 x N_par, in R_{-1}).
//! * [`identifiability`]: order-respecting independent-column selection with an SVD cross-check
//!   (section 1.4.4.2.1, pitfall P6), and cond(W) [1.64].
//! * [`observations`]: the measurement kinds of section 1.4.5 (poses, positions, autonomous
//!   frame-frame and point-point pairs, points on known planes, plane differences) and the
//!   linearised system [1.60].
//! * [`solver`]: [`calibrate`] by iterated linear least squares or Levenberg-Marquardt, with
//!   sigma_rho, the parameters' standard deviations [1.68]-[1.72], cond(W), residuals and a progress
//!   callback.
//! * [`compensation`]: a numeric IGM and the error compensation of section 1.4.6.
//!
//! Units are SI (m, rad); the mixed units of W are fine for robots of 1-2 m (pitfall P13); use
//! [`RowWeights`] for mixed measurement noise levels.

pub mod compensation;
pub mod differential;
mod error;
pub mod identifiability;
pub mod model;
pub mod observations;
pub mod solver;

pub use compensation::{
    Compensation, CompensationOptions, IgmOptions, IgmSolution, compensate, configuration_distance,
    numeric_igm, other_configuration,
};
pub use differential::DifferentialData;
pub use error::CalibrationError;
pub use identifiability::{ColumnSelection, condition_number, select_independent_columns};
pub use model::{CalibrationModel, FrameParameters, Parameter, ParameterKind, SixParameters};
pub use observations::{
    ConfigurationPair, Measurements, Plane, PlanePoint, PoseMeasurement, PositionMeasurement,
    ResidualSummary, RowWeights,
};
pub use solver::{
    CalibrationOptions, CalibrationResult, Method, ParameterChoice, Progress, calibrate,
};
