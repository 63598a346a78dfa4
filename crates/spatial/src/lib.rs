//! SE(3) and SO(3) on nalgebra, in the conventions of the whole project.
//!
//! * A pose is a [`Pose`] (`nalgebra::IsometryMatrix3<f64>`, rotation stored as a matrix) named for
//!   what it maps: `world_from_camera` takes camera coordinates to world coordinates (ViSP's `wMc`).
//! * Twists are [`Twist`] = `[v; omega]` and wrenches [`Wrench`] = `[f; tau]`, 6-vectors whose frame
//!   the variable name says (`camera_twist`, `ee_wrench`).
//! * Pose vectors are `(tx, ty, tz, theta-u)` as in ViSP.

use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Vector3, Vector6};

/// A rigid transform, SE(3), with its rotation stored as a 3x3 matrix.
pub type Pose = IsometryMatrix3<f64>;
/// A rotation, SO(3), stored as a 3x3 matrix.
pub type Rotation = Rotation3<f64>;
/// A velocity screw `[v; omega]` (linear velocity of the frame origin, then angular velocity).
pub type Twist = Vector6<f64>;
/// A wrench `[f; tau]` (force, then moment about the frame origin).
pub type Wrench = Vector6<f64>;

/// The skew-symmetric matrix of `a`: `skew(a) * b = a x b` (book footnote: hat(a)).
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}
