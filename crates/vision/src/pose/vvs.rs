//! Pose refinement by virtual visual servoing (Marchand & Chaumette 2002; ViSP's
//! `vpPose::poseVirtualVS`): a virtual camera is servoed, with the point interaction matrix,
//! until the projections of the object points match the measured image points. It is
//! Gauss-Newton on the reprojection error, parameterized by the camera twist.

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, exp_se3};
use nalgebra::{Matrix6, Point2, Point3, Vector6};

use crate::PoseError;

/// Settings of [`refine_pose_vvs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VvsSettings {
    /// Iteration limit (default 50; Gauss-Newton from a closed-form start needs 3 to 6).
    pub max_iterations: usize,
    /// Stop when every component of the twist step is below this (m or rad; default 1e-10).
    pub step_tolerance: f64,
}

impl Default for VvsSettings {
    fn default() -> Self {
        Self { max_iterations: 50, step_tolerance: 1e-10 }
    }
}

/// What [`refine_pose_vvs`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VvsReport {
    /// Gauss-Newton iterations run.
    pub iterations: usize,
    /// Whether the step fell below the tolerance before the iteration limit.
    pub converged: bool,
    /// RMS reprojection error at the returned pose, pixels:
    /// `sqrt(sum_i |pi(cMo X_i) - m_i|^2 / n)`.
    pub rms_error: f64,
}

/// Normal equations of the pixel reprojection error at `camera_from_object`:
/// `J^T J`, `J^T e` and `sum e^2`, with `e_i = K pi(cMo X_i) - m_i` and
/// `J_i = diag(fx, fy) L_i`, `L_i` the interaction matrix of the normalized point
/// `(x, y) = (X/Z, Y/Z)` [6.19]:
///
/// ```text
/// L = [ -1/Z   0    x/Z   x y     -(1 + x^2)   y ]
///     [  0   -1/Z   y/Z   1 + y^2   -x y      -x ]
/// ```
///
/// (`ds/dt = L v` for the camera twist `v = (v, omega)` expressed in the camera frame).
/// Returns `None` if a point is not in front of the camera.
pub(crate) fn normal_equations(
    camera_from_object: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> Option<(Matrix6<f64>, Vector6<f64>, f64)> {
    let mut jtj = Matrix6::zeros();
    let mut jte = Vector6::zeros();
    let mut sse = 0.0;
    for (x3, m) in object.iter().zip(image) {
        let p = camera_from_object * x3;
        if !(p.z > 1e-12) {
            return None;
        }
        let iz = 1.0 / p.z;
        let (x, y) = (p.x * iz, p.y * iz);
        let eu = k.fx * x + k.cx - m.x;
        let ev = k.fy * y + k.cy - m.y;
        sse += eu * eu + ev * ev;
        let lu = Vector6::new(-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y) * k.fx;
        let lv = Vector6::new(0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x) * k.fy;
        jtj += lu * lu.transpose() + lv * lv.transpose();
        jte += lu * eu + lv * ev;
    }
    Some((jtj, jte, sse))
}

/// The RMS pixel reprojection error of `object` seen by `camera_from_object` against `image`
/// (infinite if a point is behind the camera).
pub fn reprojection_rms(
    camera_from_object: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> f64 {
    if object.is_empty() {
        return 0.0;
    }
    let mut sse = 0.0;
    for (x3, m) in object.iter().zip(image) {
        let p = camera_from_object * x3;
        if !(p.z > 1e-12) {
            return f64::INFINITY;
        }
        let (u, v) = k.pixel_from_normalized(p.x / p.z, p.y / p.z);
        sse += (u - m.x).powi(2) + (v - m.y).powi(2);
    }
    (sse / object.len() as f64).sqrt()
}

/// Solves `jtj x = rhs` (Cholesky, falling back to SVD's pseudo-inverse when `jtj` is not
/// positive definite).
fn solve6(jtj: &Matrix6<f64>, rhs: &Vector6<f64>) -> Option<Vector6<f64>> {
    if let Some(ch) = jtj.cholesky() {
        return Some(ch.solve(rhs));
    }
    jtj.svd(true, true).solve(rhs, 1e-12 * jtj.norm()).ok()
}

/// Refines `initial` (`camera_from_object`, ViSP's `cMo`) by virtual visual servoing on the pixel
/// reprojection error of `object` (3-D, object frame) against `image` (pixels, OpenCV
/// convention), at least 3 points (4 for a unique pose).
///
/// Each iteration solves `v = -(J^T J)^-1 J^T e` (the Gauss-Newton step; ViSP's control law
/// `v = -lambda L^+ e` with `lambda = 1`) and moves the virtual camera by it:
/// `cMo <- exp(v)^-1 cMo` (ViSP: `cMo = vpExponentialMap::direct(v).inverse() * cMo`). A step
/// that would increase the error is halved (up to 10 times); the loop stops when the step is
/// below `settings.step_tolerance` or after `settings.max_iterations`. Allocates nothing.
pub fn refine_pose_vvs(
    initial: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
    settings: &VvsSettings,
) -> Result<(Pose, VvsReport), PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch { object: object.len(), image: image.len() });
    }
    if object.len() < 3 {
        return Err(PoseError::NotEnoughPoints { method: "VVS", needed: 3, got: object.len() });
    }
    let mut pose = *initial;
    let (mut jtj, mut jte, mut sse) = normal_equations(&pose, object, image, k)
        .ok_or(PoseError::Degenerate("a point is behind the initial camera"))?;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iterations {
        iterations += 1;
        let Some(step) = solve6(&jtj, &(-jte)) else { break };
        if !step.iter().all(|s| s.is_finite()) {
            break;
        }
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..10 {
            let candidate = exp_se3(&(step * scale), 1.0).inverse() * pose;
            if let Some(ne) = normal_equations(&candidate, object, image, k)
                && ne.2 <= sse
            {
                accepted = Some((candidate, ne));
                break;
            }
            scale *= 0.5;
        }
        let Some((candidate, ne)) = accepted else {
            // No step decreases the error: a minimum up to rounding.
            converged = true;
            break;
        };
        pose = candidate;
        (jtj, jte, sse) = ne;
        if step.amax() * scale < settings.step_tolerance {
            converged = true;
            break;
        }
    }
    let rms_error = (sse / object.len() as f64).sqrt();
    Ok((pose, VvsReport { iterations, converged, rms_error }))
}

/// The covariance of the pose at (a minimum of the reprojection error) `camera_from_object`:
/// `Sigma = s^2 (J^T J)^-1` with `s^2 = sum e^2 / (2n - 6)` the pixel noise variance estimated
/// from the residuals (ViSP's `vpMatrix::computeCovarianceMatrixVVS`). It is the covariance of the
/// camera twist `(v, omega)` (m, rad; camera frame) of the correction `cMo <- exp(v)^-1 cMo`.
/// Needs at least 4 points.
pub fn pose_covariance(
    camera_from_object: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> Result<Matrix6<f64>, PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch { object: object.len(), image: image.len() });
    }
    if object.len() < 4 {
        return Err(PoseError::NotEnoughPoints {
            method: "pose covariance",
            needed: 4,
            got: object.len(),
        });
    }
    let (jtj, _, sse) = normal_equations(camera_from_object, object, image, k)
        .ok_or(PoseError::Degenerate("a point is behind the camera"))?;
    let dof = (2 * object.len() - 6) as f64;
    let inv = jtj
        .try_inverse()
        .ok_or(PoseError::Degenerate("singular information matrix (points on a line?)"))?;
    Ok(inv * (sse / dof))
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinesight_spatial::pose_from_vector;

    /// The Gauss-Newton Jacobian (pixel interaction matrix) against central finite differences
    /// of the projection under the update `cMo <- exp(v)^-1 cMo`.
    #[test]
    fn interaction_matrix_matches_finite_differences() {
        let k = Intrinsics::new(600.0, 620.0, 320.0, 240.0);
        let pose = pose_from_vector(&Vector6::new(0.1, -0.05, 0.8, 0.4, -0.3, 0.2));
        let x = Point3::new(0.05, 0.02, -0.03);
        // J^T J from one point has rank 2; recover J from the normal equations with two
        // residual choices: J^T e for e = (1, 0) and (0, 1) gives J's rows.
        let proj = |p: &Pose| {
            let c = p * x;
            k.pixel_from_normalized(c.x / c.z, c.y / c.z)
        };
        let (u0, v0) = proj(&pose);
        let rows = |target: (f64, f64)| {
            let img = [Point2::new(target.0, target.1)];
            normal_equations(&pose, &[x], &img, &k).unwrap().1
        };
        // e_u = 1, e_v = 0 -> J^T e = J_u
        let ju = rows((u0 - 1.0, v0));
        let jv = rows((u0, v0 - 1.0));
        let h = 1e-6;
        for i in 0..6 {
            let mut d = Vector6::zeros();
            d[i] = h;
            let (up, vp) = proj(&(exp_se3(&d, 1.0).inverse() * pose));
            let (um, vm) = proj(&(exp_se3(&(-d), 1.0).inverse() * pose));
            let (du, dv) = ((up - um) / (2.0 * h), (vp - vm) / (2.0 * h));
            assert!((du - ju[i]).abs() < 1e-4 * (1.0 + du.abs()), "u, {i}: {du} vs {}", ju[i]);
            assert!((dv - jv[i]).abs() < 1e-4 * (1.0 + dv.abs()), "v, {i}: {dv} vs {}", jv[i]);
        }
    }
}
