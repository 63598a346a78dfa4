//! Twist and wrench transforms between frames [6.6].

use nalgebra::Matrix6;

use crate::Pose;
use crate::so3::skew;

/// The twist transform of `a_from_b = (R, t)` [6.6]: `[[R, skew(t) R], [0, R]]`.
///
/// It maps a twist `[v; omega]` expressed in frame b, with `v` the velocity of the origin `O_b`,
/// to the same rigid motion expressed in frame a, with the velocity taken at `O_a`
/// (transport rule `v_A = v_B + omega x (O_A - O_B)`).
#[inline]
pub fn twist_transform(a_from_b: &Pose) -> Matrix6<f64> {
    // [6.6]
    let r = a_from_b.rotation.matrix();
    let tr = skew(&a_from_b.translation.vector) * r;
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    m
}

/// The inverse of [`twist_transform`]`(a_from_b)`, i.e. `twist_transform(&a_from_b.inverse())`,
/// computed directly: `[[R^T, -R^T skew(t)], [0, R^T]]`. It maps twists in a (at `O_a`) to twists
/// in b (at `O_b`).
#[inline]
pub fn twist_transform_inverse(a_from_b: &Pose) -> Matrix6<f64> {
    // [6.6] for b_from_a = (R^T, -R^T t): skew(-R^T t) R^T = -R^T skew(t) R R^T = -R^T skew(t)
    let rt = a_from_b.rotation.matrix().transpose();
    let tr = -(rt * skew(&a_from_b.translation.vector));
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
    m
}

/// The wrench transform of `a_from_b = (R, t)`: `[[R, 0], [skew(t) R, R]]`.
///
/// It maps a wrench `[f; tau]` expressed in frame b, with the moment about `O_b`, to the same
/// wrench expressed in frame a with the moment about `O_a` (`tau_A = tau_B + (O_B - O_A) x f`).
/// It is the inverse-transpose of [`twist_transform`], so power is frame-invariant:
/// `wrench_a . twist_a == wrench_b . twist_b`.
#[inline]
pub fn wrench_transform(a_from_b: &Pose) -> Matrix6<f64> {
    // dual of [6.6]: (V^-1)^T
    let r = a_from_b.rotation.matrix();
    let tr = skew(&a_from_b.translation.vector) * r;
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&tr);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
    m
}
