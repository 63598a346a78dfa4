//! Visual servoing (Dombre & Khalil, chapter 6, F. Chaumette; ViSP's `vpServo` semantics).
//!
//! * [`feature`]: visual features with value, error and interaction matrix — image points
//!   (normalized [6.16], pixels [6.19], zoom [6.20], polar), depth `log(Z/Z*)`, 3-D points
//!   [6.51], translations and theta-u [6.45]-[6.54] (sign-corrected `L_omega`), planes [6.58],
//!   lines [6.31] and cylinder limbs, segments, image moments [6.34]-[6.40] with the
//!   normalized area/centroid features, ellipses (circles, spheres), and a generic feature.
//!   Each is built from measurements or from a 3-D model and a pose.
//! * [`ServoTask`]: stacking with per-feature selection, the current / desired / mean / user
//!   interaction matrix, pseudo-inverse with a relative threshold or transpose, eye-in-hand
//!   (camera twist, or joint velocities through `cVe eJe` [6.5]) and eye-to-hand
//!   ([6.9]-[6.11]), constant / adaptive gains ([`Gain`]), continuous sequencing, secondary
//!   tasks with the classical and the large projection operators, joint-limit avoidance, the
//!   hybrid task [6.92]-[6.100], feed-forward of a target-motion estimate, and per-iteration
//!   [`Diagnostics`] (rank, singular values, condition number, `||e||`).
//! * [`laws`]: the closed-form PBVS and 2 1/2-D laws [6.70]-[6.76].
//! * [`tracking`]: the integrator [6.101] and a Kalman estimate of the target motion [6.102].
//! * [`sim`]: a free-flying camera with ViSP's semantics and an eye-in-hand arm.
//! * [`scenario`]: TOML scenario files (the ViSP cases V1-V24), run and checked.
//! * [`stage`]: the closed loop's law stage ([`stage::ServoLaw`], a `kinesight_stage::Law`):
//!   features from a measurement, the task, joint velocities through the arm's Jacobian.
//!
//! Conventions: the camera twist is `[v; omega]` in the camera frame; poses are named
//! `a_from_b` (`camera_from_object` is ViSP's `cMo`); the simulator applies
//! `world_from_camera <- world_from_camera exp(v dt)`.

#![warn(missing_docs)]
// `!(x > 0.0)` is the NaN-rejecting guard used throughout (a NaN fails it); the numeric kernels
// index several arrays with one loop variable, as the equations do.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod error;
pub mod feature;
pub mod gain;
pub mod laws;
pub mod linalg;
pub mod scenario;
pub mod sim;
pub mod stage;
pub mod task;
pub mod tracking;

pub use error::ServoError;
pub use feature::{Feature, Selection, VisualFeature};
pub use gain::Gain;
pub use linalg::{DEFAULT_PINV_THRESHOLD, PseudoInverse};
pub use sim::{ArmCamera, FreeFlyingCamera, saturate_velocities};
pub use task::{
    ControlMode, Diagnostics, FeatureId, InteractionChoice, Inversion, JointLimitParams, ServoTask,
    joint_limit_gradient,
};
pub use tracking::{IntegralEstimator, KalmanVelocityEstimator};
