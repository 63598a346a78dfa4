//! The theta-u representation of rotations [6.44] and the interaction matrix `L_omega` of the
//! theta-u visual feature [6.46]/[6.47].

use nalgebra::{Matrix3, Vector3};

use crate::Rotation;
use crate::coeffs::{one_minus_cos_over_t2, one_minus_half_cot_over_t2, t_minus_sin_over_t3};
use crate::so3::{exp_so3, skew, unskew};

/// Above this cosine (`theta` below 120 degrees) theta-u comes from the antisymmetric part of `R`
/// ([6.44]), where `theta / sin(theta)` is at most 2.42; below it from the symmetric part, where
/// `1 - cos(theta)` is at least 1.5.
const ANTISYMMETRIC_ABOVE_COS: f64 = -0.5;

/// The theta-u vector of `r`: `theta * u` with `theta` in `[0, pi]` and `u` the unit rotation axis,
/// so that [`rotation_from_theta_u`] of it gives back `r`.
///
/// Robust everywhere: `theta = atan2(|unskew(R)|, (tr R - 1) / 2)`; near `theta = 0` the axis comes
/// from the antisymmetric part with a Taylor series of `theta / sin(theta)`; near `theta = pi`
/// (where [6.44] divides by `sinc(theta) -> 0`) from the column of the symmetric part with the
/// largest diagonal element, with its sign taken from the antisymmetric part (for `theta = pi`
/// exactly both signs describe the same rotation; the one with a positive largest component is
/// returned).
#[inline]
pub fn theta_u(r: &Rotation) -> Vector3<f64> {
    let m = r.matrix();
    // [u]x sin(theta) = (R - R^T) / 2
    let a = unskew(m);
    let s = a.norm();
    let c = (0.5 * (m.trace() - 1.0)).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if c > ANTISYMMETRIC_ABOVE_COS {
        // [6.44]: theta u = unskew(R - R^T) / (2 sinc(theta)); theta / |a| = theta / sin(theta)
        if s < 1e-6 {
            // theta / sin(theta) = 1 + theta^2/6 + ..., theta = s to within s^3/6
            a * (1.0 + s * s / 6.0)
        } else {
            a * (theta / s)
        }
    } else {
        // (R + R^T)/2 - cos(theta) I = (1 - cos(theta)) u u^T
        let d = Vector3::new(m[(0, 0)] - c, m[(1, 1)] - c, m[(2, 2)] - c);
        let k = if d.x >= d.y && d.x >= d.z {
            0
        } else if d.y >= d.z {
            1
        } else {
            2
        };
        let mut col = Vector3::new(
            0.5 * (m[(0, k)] + m[(k, 0)]),
            0.5 * (m[(1, k)] + m[(k, 1)]),
            0.5 * (m[(2, k)] + m[(k, 2)]),
        );
        col[k] = d[k];
        let mut u = col / col.norm();
        // sin(theta) >= 0 on [0, pi], so a = sin(theta) u points along u.
        if u.dot(&a) < 0.0 {
            u = -u;
        }
        u * theta
    }
}

/// The rotation of a theta-u vector, `exp([theta u]x)`: the inverse of [`theta_u`].
#[inline]
pub fn rotation_from_theta_u(tu: &Vector3<f64>) -> Rotation {
    exp_so3(tu)
}

/// The interaction matrix of the theta-u feature: for `tu = theta_u(R)` of the rotation
/// `R = c*_R_c` and `omega` the camera angular velocity expressed in the current camera frame
/// (so `R(t + dt) = R(t) exp([omega]x dt)`), `d(tu)/dt = l_omega(tu) * omega`.
///
/// `L_omega = I + (theta/2) [u]x + (1 - sinc(theta) / sinc^2(theta/2)) [u]x^2`, with
/// `det(L_omega) = 1 / sinc^2(theta/2)`; `L_omega = I` at `theta = 0`. (It is the inverse of the
/// right Jacobian of SO(3).)
#[inline]
pub fn l_omega(theta_u: &Vector3<f64>) -> Matrix3<f64> {
    // [6.46] with the sign corrected (ch. 6 digest A.7.2): the book prints the transpose,
    // I - (theta/2)[u]x + ..., which is d(tu)/dt for omega expressed in the desired frame c*
    // (left perturbation); for omega in the current camera frame the [u]x term is +.
    // With w = theta u: (theta/2)[u]x = [w]x / 2, and [u]x^2 = [w]x^2 / theta^2.
    let theta = theta_u.norm();
    let w = skew(theta_u);
    Matrix3::identity() + w * 0.5 + w * w * one_minus_half_cot_over_t2(theta)
}

/// The inverse of [`l_omega`]:
/// `L_omega^-1 = I - (theta/2) sinc^2(theta/2) [u]x + (1 - sinc(theta)) [u]x^2`, computed in closed
/// form (no matrix inversion); `L_omega^-1 * tu = tu` [6.48]. (It is the right Jacobian of SO(3).)
#[inline]
pub fn l_omega_inverse(theta_u: &Vector3<f64>) -> Matrix3<f64> {
    // [6.47] with the sign corrected (ch. 6 digest A.7.2): the transpose of the printed matrix.
    // With w = theta u: (theta/2) sinc^2(theta/2) [u]x = (1 - cos theta)/theta^2 [w]x and
    // (1 - sinc theta) [u]x^2 = (theta - sin theta)/theta^3 [w]x^2.
    let theta = theta_u.norm();
    let w = skew(theta_u);
    Matrix3::identity() - w * one_minus_cos_over_t2(theta) + w * w * t_minus_sin_over_t3(theta)
}
