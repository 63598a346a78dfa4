//! SE(3): the exponential and logarithm in ViSP's camera-update convention, integration of a
//! constant body twist, pose vectors `(t, theta-u)` and pose errors.

use nalgebra::{Matrix3, Translation3, Vector3, Vector6};

use crate::coeffs::{one_minus_cos_over_t2, one_minus_half_cot_over_t2, sinc, t_minus_sin_over_t3};
use crate::so3::{exp_so3, skew};
use crate::theta_u::theta_u;
use crate::{Pose, Rotation, Twist};

/// The SE(3) left Jacobian `V(u)` of `u = theta * axis`, in ViSP's form
/// `sinc(th) I + (1 - cos th)/th^2 [u]x + (1 - sinc(th))/th^2 u u^T`
/// (equal to `I + (1 - cos th)/th^2 [u]x + (th - sin th)/th^3 [u]x^2`).
#[inline]
fn se3_v(u: &Vector3<f64>) -> Matrix3<f64> {
    let theta = u.norm();
    let sinc = sinc(theta);
    let mcosc = one_minus_cos_over_t2(theta);
    let msinc = t_minus_sin_over_t3(theta);
    let (x, y, z) = (u.x, u.y, u.z);
    Matrix3::new(
        sinc + x * x * msinc,
        x * y * msinc - z * mcosc,
        x * z * msinc + y * mcosc,
        x * y * msinc + z * mcosc,
        sinc + y * y * msinc,
        y * z * msinc - x * mcosc,
        x * z * msinc - y * mcosc,
        y * z * msinc + x * mcosc,
        sinc + z * z * msinc,
    )
}

/// The displacement produced by the constant body twist `v = [v; omega]` (expressed in the moving
/// frame) applied for `dt` seconds: `exp` of the 4x4 twist matrix `[[ [omega dt]x, v dt ], [0, 0]]`.
///
/// This is ViSP's `vpExponentialMap::direct(v, dt)`: with `u = omega dt`, the rotation is
/// `exp([u]x)` and the translation `V(u) (v dt)`. The camera update is
/// `world_from_camera_next = world_from_camera * exp_se3(v, dt)` ([`integrate_twist`]).
#[inline]
pub fn exp_se3(v: &Twist, dt: f64) -> Pose {
    let lin = Vector3::new(v[0], v[1], v[2]) * dt;
    let u = Vector3::new(v[3], v[4], v[5]) * dt;
    let r = exp_so3(&u);
    let t = se3_v(&u) * lin;
    Pose::from_parts(Translation3::from(t), r)
}

/// `pose * exp_se3(v, dt)`: the pose after the body twist `v` (expressed in the frame `pose` maps
/// from, e.g. the camera twist for `pose = world_from_camera`) is held for `dt` seconds.
#[inline]
pub fn integrate_twist(pose: &Pose, v: &Twist, dt: f64) -> Pose {
    pose * exp_se3(v, dt)
}

/// The SE(3) logarithm: the twist `xi = [v; omega]` with `exp_se3(&xi, 1.0) == p`, `|omega|` in
/// `[0, pi]`. Robust near `theta = 0` (series) and `theta = pi` (robust theta-u; `V` stays
/// invertible there).
#[inline]
pub fn log_se3(p: &Pose) -> Twist {
    let w = theta_u(&p.rotation);
    let theta = w.norm();
    let s = skew(&w);
    // V^-1 = I - [w]x / 2 + (1 - (th/2) cot(th/2)) / th^2 [w]x^2
    let v_inv = Matrix3::identity() - s * 0.5 + s * s * one_minus_half_cot_over_t2(theta);
    let v = v_inv * p.translation.vector;
    Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

/// The pose of a ViSP pose vector `p = (tx, ty, tz, theta-u)` (`vpPoseVector`): translation
/// `p[0..3]`, rotation `rotation_from_theta_u(p[3..6])`.
#[inline]
pub fn pose_from_vector(p: &Vector6<f64>) -> Pose {
    pose_from_translation_theta_u(Vector3::new(p[0], p[1], p[2]), Vector3::new(p[3], p[4], p[5]))
}

/// The ViSP pose vector `(tx, ty, tz, theta-u)` of `pose`, theta in `[0, pi]`; the inverse of
/// [`pose_from_vector`].
#[inline]
pub fn pose_to_vector(pose: &Pose) -> Vector6<f64> {
    let t = pose.translation.vector;
    let tu = theta_u(&pose.rotation);
    Vector6::new(t.x, t.y, t.z, tu.x, tu.y, tu.z)
}

/// The pose with translation `t` and rotation `rotation_from_theta_u(tu)`.
#[inline]
pub fn pose_from_translation_theta_u(t: Vector3<f64>, tu: Vector3<f64>) -> Pose {
    Pose::from_parts(Translation3::from(t), exp_so3(&tu))
}

/// The orientation error used by IK: `theta_u(desired * actual^T)`, the axis-angle of the rotation
/// that takes `actual` to `desired`, expressed in the base frame (the frame both rotations map
/// to). Rotating `actual` by angular velocity `e` (base frame) for one second,
/// `exp([e]x) * actual`, gives `desired`.
#[inline]
pub fn rotation_error(desired: &Rotation, actual: &Rotation) -> Vector3<f64> {
    theta_u(&(desired * actual.inverse()))
}

/// The pose error `[t_d - t; rotation_error(R_d, R)]`, a base-frame 6-vector: to first order it is
/// the base-frame twist (linear velocity of the tool point, angular velocity) that moves `actual`
/// to `desired` in one second.
#[inline]
pub fn pose_error(desired: &Pose, actual: &Pose) -> Vector6<f64> {
    let dt = desired.translation.vector - actual.translation.vector;
    let e = rotation_error(&desired.rotation, &actual.rotation);
    Vector6::new(dt.x, dt.y, dt.z, e.x, e.y, e.z)
}
