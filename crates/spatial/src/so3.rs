//! SO(3): the skew-symmetric ("hat") map and its inverse, and the exponential and logarithm of
//! rotations.

use nalgebra::{Matrix3, Vector3};

use crate::Rotation;
use crate::coeffs::{one_minus_cos_over_t2, sinc};

/// The skew-symmetric matrix of `a`: `skew(a) * b = a x b` (book footnote: hat(a)).
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The vector of the antisymmetric part of `m`: `unskew(skew(a)) == a`, and for any `m`,
/// `unskew(m) == unskew((m - m^T) / 2)` (the symmetric part is ignored).
#[inline]
pub fn unskew(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// The SO(3) exponential: the rotation by angle `|w|` about the axis `w / |w|` (Rodrigues'
/// formula), `exp([w]x)`. Accurate for tiny angles (Taylor series of the coefficients) and exact
/// identity for `w = 0`.
#[inline]
pub fn exp_so3(w: &Vector3<f64>) -> Rotation {
    // Rodrigues: R = I + sinc(th) [w]x + (1 - cos th)/th^2 [w]x^2
    //              = cos(th) I + sinc(th) [w]x + (1 - cos th)/th^2 w w^T   (as [w]x^2 = w w^T - th^2 I)
    let theta = w.norm();
    let a = sinc(theta);
    let b = one_minus_cos_over_t2(theta);
    let c = theta.cos();
    let (x, y, z) = (w.x, w.y, w.z);
    let m = Matrix3::new(
        c + b * x * x,
        b * x * y - a * z,
        b * x * z + a * y,
        b * x * y + a * z,
        c + b * y * y,
        b * y * z - a * x,
        b * x * z - a * y,
        b * y * z + a * x,
        c + b * z * z,
    );
    Rotation::from_matrix_unchecked(m)
}

/// The SO(3) logarithm, as the theta-u vector (`theta * u`, `theta` in `[0, pi]`) such that
/// `exp_so3(log_so3(r)) == r`. The same function as [`crate::theta_u()`].
#[inline]
pub fn log_so3(r: &Rotation) -> Vector3<f64> {
    crate::theta_u::theta_u(r)
}
