//! SE(3) and SO(3) on nalgebra, in the conventions of the whole project.
//!
//! * A pose is a [`Pose`] (`nalgebra::IsometryMatrix3<f64>`, rotation stored as a matrix) named for
//!   what it maps: `world_from_camera` takes camera coordinates to world coordinates (ViSP's `wMc`).
//! * Twists are [`Twist`] = `[v; omega]` and wrenches [`Wrench`] = `[f; tau]`, 6-vectors whose frame
//!   the variable name says (`camera_twist`, `ee_wrench`).
//! * Pose vectors are `(tx, ty, tz, theta-u)` as in ViSP.
//! * Everything is `f64`, SI units, radians. The functions allocate nothing (fixed-size nalgebra
//!   types only).
//!
//! Modules, all re-exported at the crate root:
//!
//! * [`so3`]: `skew`, `unskew`, the SO(3) exponential and logarithm.
//! * [`theta_u`](mod@theta_u): the theta-u (axis-angle) representation [6.44] and its interaction matrix
//!   `L_omega` [6.46]/[6.47].
//! * [`se3`]: the SE(3) exponential and logarithm in ViSP's camera-update convention, twist
//!   integration, pose vectors and pose errors.
//! * [`transform`]: twist and wrench transforms [6.6].
//! * [`trig`]: a fast `sin_cos` for the recursions of the robot models.

#![warn(missing_docs)]

use nalgebra::{IsometryMatrix3, Rotation3, Vector6};

mod coeffs;
pub mod se3;
pub mod so3;
pub mod theta_u;
pub mod transform;
pub mod trig;

pub use se3::{
    exp_se3, integrate_twist, log_se3, pose_error, pose_from_translation_theta_u, pose_from_vector,
    pose_to_vector, rotation_error,
};
pub use so3::{exp_so3, log_so3, skew, unskew};
pub use theta_u::{l_omega, l_omega_inverse, rotation_from_theta_u, theta_u};
pub use transform::{twist_transform, twist_transform_inverse, wrench_transform};
pub use trig::sin_cos;

/// A rigid transform, SE(3), with its rotation stored as a 3x3 matrix.
pub type Pose = IsometryMatrix3<f64>;
/// A rotation, SO(3), stored as a 3x3 matrix.
pub type Rotation = Rotation3<f64>;
/// A velocity screw `[v; omega]` (linear velocity of the frame origin, then angular velocity).
pub type Twist = Vector6<f64>;
/// A wrench `[f; tau]` (force, then moment about the frame origin).
pub type Wrench = Vector6<f64>;
