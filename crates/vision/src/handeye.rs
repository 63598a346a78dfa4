//! Hand-eye calibration, eye-in-hand and eye-to-hand: Tsai-Lenz or Park-Martin on the relative
//! motions, then a joint nonlinear refinement of both unknown transforms.
//!
//! Both setups are the loop `A_i X B_i = Y` with `B_i = cMo_i` the camera-to-target pose
//! measured in view `i` (for instance by [`crate::pose::tag_pose`]) and `rMe_i` the robot's
//! end-effector pose:
//!
//! | setup | `A_i` | `X` (returned as `camera`) | `Y` (returned as `target`) |
//! |---|---|---|---|
//! | [`HandEyeSetup::EyeInHand`] (camera on the flange) | `rMe_i` | `eMc` | `rMo` |
//! | [`HandEyeSetup::EyeToHand`] (camera fixed, target on the flange) | `rMe_i^-1` | `rMc` | `eMo` |
//!
//! For two views `i, j`: `(A_j^-1 A_i) X = X (B_j B_i^-1)`, the classic `A X = X B`.

use kinesight_spatial::{Pose, Rotation, exp_se3, log_so3, skew, theta_u};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Translation3, Vector3, Vector6};

use crate::PoseError;
use crate::pose::orthonormalize_rotation;

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandEyeSetup {
    /// The camera is on the end effector and looks at a fixed target: solves `eMc` and `rMo`.
    EyeInHand,
    /// The camera is fixed and looks at a target on the end effector: solves `rMc` and `eMo`.
    EyeToHand,
}

/// The closed-form rotation solver for `A X = X B`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandEyeMethod {
    /// Tsai & Lenz 1989: modified Rodrigues parameters `P = 2 sin(theta/2) u`, the linear system
    /// `[P_A + P_B]_x P' = P_B - P_A`, then `P = 2 P' / sqrt(1 + |P'|^2)`.
    Tsai,
    /// Park & Martin 1994: `R_X = (M^T M)^-1/2 M^T` with `M = sum beta_k alpha_k^T`,
    /// `alpha = log(R_A)`, `beta = log(R_B)` (computed as the polar factor of `M^T`).
    Park,
}

/// The result of [`calibrate_hand_eye`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEyeSolution {
    /// `X`: `eMc` (eye-in-hand, `ee_from_camera`) or `rMc` (eye-to-hand, `robot_from_camera`).
    pub camera: Pose,
    /// `Y`: `rMo` (eye-in-hand, `robot_from_object`) or `eMo` (eye-to-hand, `ee_from_object`).
    pub target: Pose,
    /// RMS over the views of the rotation angle of `Y^-1 A_i X B_i` (rad; 0 for perfect data).
    pub rotation_rms: f64,
    /// RMS over the views of the translation of `Y^-1 A_i X B_i` (m).
    pub translation_rms: f64,
}

/// Settings of [`calibrate_hand_eye`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEyeSettings {
    /// The closed-form solver (default Park).
    pub method: HandEyeMethod,
    /// Refine the rotation and translation of `X` jointly after the closed form (default true).
    pub refine: bool,
    /// Iteration limit of the refinement (default 50).
    pub max_iterations: usize,
}

impl Default for HandEyeSettings {
    fn default() -> Self {
        Self { method: HandEyeMethod::Park, refine: true, max_iterations: 50 }
    }
}

/// `2 sin(theta/2) u` of a rotation (Tsai's modified Rodrigues vector).
fn tsai_vector(r: &Rotation) -> Vector3<f64> {
    let tu = theta_u(r);
    let th = tu.norm();
    if th < 1e-15 { tu } else { tu * (2.0 * (0.5 * th).sin() / th) }
}

fn rotation_tsai(motions: &[(Pose, Pose)]) -> Result<Rotation, PoseError> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (a, b) in motions {
        let pa = tsai_vector(&a.rotation);
        let pb = tsai_vector(&b.rotation);
        let m = skew(&(pa + pb));
        ata += m.transpose() * m;
        atb += m.transpose() * (pb - pa);
    }
    let p1 = ata.try_inverse().ok_or(PoseError::HandEye(
        "the motions' rotation axes are parallel (need two non-parallel)".into(),
    ))? * atb;
    let p = p1 * (2.0 / (1.0 + p1.norm_squared()).sqrt());
    let n2 = p.norm_squared();
    let m = Matrix3::identity() * (1.0 - 0.5 * n2)
        + (p * p.transpose() + skew(&p) * (4.0 - n2).max(0.0).sqrt()) * 0.5;
    Ok(orthonormalize_rotation(&m))
}

fn rotation_park(motions: &[(Pose, Pose)]) -> Result<Rotation, PoseError> {
    let mut m = Matrix3::zeros();
    for (a, b) in motions {
        let alpha = log_so3(&a.rotation);
        let beta = log_so3(&b.rotation);
        m += beta * alpha.transpose();
    }
    // rank check: two non-parallel axes make M of rank >= 2
    let sv = m.svd(false, false).singular_values;
    let mut s: Vec<f64> = sv.iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    if !(s[1] > 1e-9 * s[0].max(1e-300)) {
        return Err(PoseError::HandEye(
            "the motions' rotation axes are parallel (need two non-parallel)".into(),
        ));
    }
    Ok(orthonormalize_rotation(&m.transpose()))
}

/// `(R_A - I) t_X = R_X t_B - t_A`, least squares over the motions.
fn translation_ls(motions: &[(Pose, Pose)], rx: &Rotation) -> Result<Vector3<f64>, PoseError> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (a, b) in motions {
        let c = a.rotation.matrix() - Matrix3::identity();
        let d = rx * b.translation.vector - a.translation.vector;
        ata += c.transpose() * c;
        atb += c.transpose() * d;
    }
    ata.try_inverse().map(|inv| inv * atb).ok_or(PoseError::HandEye(
        "translation undetermined (rotations about parallel axes)".into(),
    ))
}

/// The mean of poses: rotation = the rotation nearest to the sum of the matrices (chordal L2
/// mean), translation = the mean.
fn mean_pose(poses: &[Pose]) -> Pose {
    let mut m = Matrix3::zeros();
    let mut t = Vector3::zeros();
    for p in poses {
        m += p.rotation.matrix();
        t += p.translation.vector;
    }
    let n = poses.len() as f64;
    Pose::from_parts(Translation3::from(t / n), orthonormalize_rotation(&m))
}

/// Residuals of [`refine`] for `X`: per motion pair, ViSP's `vpHandEyeCalibration::
/// calibrationErrVVS` terms `R_X thetau(B) - thetau(A)` (rotation, rad) and
/// `(R_A - I) t_X - R_X t_B + t_A` (translation, m).
fn motion_residuals(x: &Pose, motions: &[(Pose, Pose)]) -> DVector<f64> {
    let mut r = DVector::zeros(6 * motions.len());
    let rx = x.rotation.matrix();
    for (k, (a, b)) in motions.iter().enumerate() {
        let rot = rx * theta_u(&b.rotation) - theta_u(&a.rotation);
        let tr = (a.rotation.matrix() - Matrix3::identity()) * x.translation.vector
            - rx * b.translation.vector
            + a.translation.vector;
        r.fixed_rows_mut::<3>(6 * k).copy_from(&rot);
        r.fixed_rows_mut::<3>(6 * k + 3).copy_from(&tr);
    }
    r
}

/// The joint refinement of the rotation and translation of `X` on `A X = X B` for every pair of
/// views: Gauss-Newton on [`motion_residuals`] (ViSP's `calibrationVVS` cost, rotation errors in
/// radians and translation errors in metres), `X <- X exp(dx)`, central-difference Jacobian.
fn refine(x0: Pose, motions: &[(Pose, Pose)], max_iterations: usize) -> Pose {
    let mut x = x0;
    let mut r = motion_residuals(&x, motions);
    let h = 1e-7;
    for _ in 0..max_iterations {
        let mut jac = DMatrix::<f64>::zeros(r.len(), 6);
        for k in 0..6 {
            let mut d = Vector6::zeros();
            d[k] = h;
            let col = (motion_residuals(&(x * exp_se3(&d, 1.0)), motions)
                - motion_residuals(&(x * exp_se3(&(-d), 1.0)), motions))
                / (2.0 * h);
            jac.set_column(k, &col);
        }
        let jtj: Matrix6<f64> = Matrix6::from_iterator((jac.transpose() * &jac).iter().copied());
        let jtr: Vector6<f64> = Vector6::from_iterator((jac.transpose() * &r).iter().copied());
        let Some(step) = jtj.cholesky().map(|c| c.solve(&(-jtr))) else { break };
        let xn = x * exp_se3(&step, 1.0);
        let rn = motion_residuals(&xn, motions);
        if rn.norm_squared() > r.norm_squared() {
            break;
        }
        (x, r) = (xn, rn);
        if step.amax() < 1e-12 {
            break;
        }
    }
    x
}

/// Hand-eye calibration from `robot_from_ee[i]` (`rMe_i`, the robot's forward kinematics) and
/// `camera_from_object[i]` (`cMo_i`, the measured target pose) of the same views (at least 3,
/// with rotations about at least two non-parallel axes between them).
///
/// The closed-form solver runs on the relative motions of every pair of views; the translation
/// follows from `(R_A - I) t_X = R_X t_B - t_A` (least squares); then, if `settings.refine`, the
/// rotation and translation of `X` are refined jointly on the residuals of `A X = X B` over all
/// pairs (ViSP's `vpHandEyeCalibration::calibrationVVS` cost); `Y` is the mean of `A_i X B_i`
/// (chordal mean of the rotations). ViSP's `vpHandEyeCalibration::calibrate` follows the same
/// plan.
pub fn calibrate_hand_eye(
    setup: HandEyeSetup,
    robot_from_ee: &[Pose],
    camera_from_object: &[Pose],
    settings: &HandEyeSettings,
) -> Result<HandEyeSolution, PoseError> {
    if robot_from_ee.len() != camera_from_object.len() {
        return Err(PoseError::HandEye(format!(
            "{} robot poses but {} camera poses",
            robot_from_ee.len(),
            camera_from_object.len()
        )));
    }
    if robot_from_ee.len() < 3 {
        return Err(PoseError::HandEye(format!(
            "at least 3 views are needed, got {}",
            robot_from_ee.len()
        )));
    }
    let finite = |p: &Pose| p.to_homogeneous().iter().all(|v| v.is_finite());
    if !robot_from_ee.iter().chain(camera_from_object).all(finite) {
        return Err(PoseError::NonFinite("hand-eye pose"));
    }
    let views: Vec<(Pose, Pose)> = robot_from_ee
        .iter()
        .zip(camera_from_object)
        .map(|(re, co)| {
            let a = match setup {
                HandEyeSetup::EyeInHand => *re,
                HandEyeSetup::EyeToHand => re.inverse(),
            };
            (a, *co)
        })
        .collect();
    let mut motions = Vec::new();
    for i in 0..views.len() {
        for j in i + 1..views.len() {
            let (ai, bi) = &views[i];
            let (aj, bj) = &views[j];
            motions.push((aj.inverse() * ai, bj * bi.inverse()));
        }
    }
    let rx = match settings.method {
        HandEyeMethod::Tsai => rotation_tsai(&motions)?,
        HandEyeMethod::Park => rotation_park(&motions)?,
    };
    let tx = translation_ls(&motions, &rx)?;
    let mut x = Pose::from_parts(Translation3::from(tx), rx);
    if settings.refine {
        x = refine(x, &motions, settings.max_iterations);
    }
    let ys: Vec<Pose> = views.iter().map(|(a, b)| a * x * b).collect();
    let y = mean_pose(&ys);
    let (mut sr, mut st) = (0.0, 0.0);
    for (a, b) in &views {
        let e = y.inverse() * a * x * b;
        sr += theta_u(&e.rotation).norm_squared();
        st += e.translation.vector.norm_squared();
    }
    let n = views.len() as f64;
    Ok(HandEyeSolution {
        camera: x,
        target: y,
        rotation_rms: (sr / n).sqrt(),
        translation_rms: (st / n).sqrt(),
    })
}
