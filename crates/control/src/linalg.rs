//! Small allocation-free linear algebra on preallocated buffers.

// Allocation-free Cholesky on preallocated matrices: the robot crate's (direct dynamics).
pub(crate) use kinesight_robot::dynamics::{cholesky_in_place, cholesky_solve_in_place};

/// `sat(x)`: x clamped into [-1, 1] (the boundary-layer replacement of sign).
#[inline]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// `sign(x)` with `sign(0) = 0`.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
