//! Trajectory generation (Dombre & Khalil, chapter 4), on the robot models of `kinesight-robot`.
//!
//! * [`ptp`]: joint-space point-to-point motion under kinematic limits (section 4.2): the quintic
//!   [4.3], trapezoidal [4.9]-[4.12] and smoothed-trapezoidal [4.23]-[4.34] laws and the double-S
//!   (Fig. 4.5b), each at its minimum time with every joint synchronised [4.13]-[4.22].
//! * [`spline`]: natural and clamped cubic splines, via-point trajectories.
//! * [`otg`]: online, time-optimal, jerk-limited motion from any state (position, velocity,
//!   acceleration) to any target state, per-degree-of-freedom limits and position limits,
//!   synchronised to one duration, through waypoints, without jitter when replanned (the problem
//!   Ruckig solves).
//! * [`task_space`]: straight-line Cartesian motion with axis-angle, fixed-axis or Euler-angle
//!   orientation interpolation (section 4.3), converted to joint space through the robot's
//!   inverse models with joint-limit and singularity checks.
//! * [`kinodynamic`]: the seed's stochastic minimum-time / minimum-effort method under torque
//!   limits (section 4.4): profiles, bounds on T (the corrected Table 4.1), the cost [4.55],
//!   random search, hill climbing and simulated annealing.
//! * [`topp`]: time-optimal path parameterisation under torque, velocity and acceleration limits
//!   as the second-order cone program of Verscheure et al. (2009), solved with clarabel.
//! * [`topp_ra`]: the same discretised problem by reachability analysis (TOPP-RA, Pham & Pham,
//!   2018): controllable sets by exact 2-variable LPs backwards, a greedy forward pass;
//!   allocation-free, the same [`topp::ToppSolution`].
//!
//! Every generator returns a [`JointTrajectory`] (duration and sampler). Equations are cited by
//! the book's numbers (`[4.12]`); "derived" and "fix" refer to the digest's reconstructions.

#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose throughout: it rejects NaN together with the out-of-range
// values, which `x <= 0.0` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// The unit tests share fixtures with the integration tests, which name the crate.
#[cfg(test)]
extern crate self as kinesight_trajectory;

mod error;
pub mod kinodynamic;
pub mod otg;
pub mod ptp;
pub mod sample;
pub mod spline;
pub mod task_space;
pub mod topp;
pub mod topp_ra;

pub use error::{Result, TrajectoryError};
pub use ptp::{KinematicLimits, MotionLaw, PointToPoint, Profile};
pub use sample::{JointSample, JointTrajectory};
pub use spline::{CubicSpline, EndCondition, SplineEnds, SplineTrajectory};
