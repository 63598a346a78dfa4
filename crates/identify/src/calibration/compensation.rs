//! Error compensation (section 1.4.6, Figure 1.8) and the numeric inverse geometric model it uses.
//!
//! 1. q = IGM of the nominal robot at the desired pose X^d (here numeric: damped Newton steps with
//!    the nominal robot's Jacobian);
//! 2. DeltaX = X^d - f(xi_hat, q) with the complete identified DGM;
//! 3. Delta q = J^+ DeltaX (the identified robot's Jacobian, in R_{-1});
//! 4. command q + Delta q (optionally repeating 2-3).

use kinesight_robot::{Frame, JointType, Robot};
use kinesight_spatial::{Pose, pose_error};
use nalgebra::{DMatrix, DVector, Vector6};

use super::CalibrationError;

/// Options of [`numeric_igm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IgmOptions {
    /// The most iterations.
    pub max_iterations: usize,
    /// Converged when the pose-error norm (m and rad stacked) is at most this.
    pub tolerance: f64,
    /// Initial damping of the damped least-squares steps (rad/m scale).
    pub initial_damping: f64,
}

impl Default for IgmOptions {
    fn default() -> Self {
        Self { max_iterations: 200, tolerance: 1e-12, initial_damping: 1e-3 }
    }
}

/// A solution of [`numeric_igm`].
#[derive(Debug, Clone, PartialEq)]
pub struct IgmSolution {
    /// The joint values.
    pub q: Vec<f64>,
    /// The final pose-error norm.
    pub residual: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// The numeric inverse geometric model: damped Gauss-Newton (Levenberg-Marquardt) steps
/// `Delta q = J^T (J J^T + lambda^2 I)^-1 e` on the pose error `e = pose_error(X^d, f(q))` of
/// `robot`, from `q0`; the damping shrinks after each accepted step and grows after a rejected
/// one. Ignores joint limits. Fails when the tolerance is not reached.
pub fn numeric_igm(
    robot: &Robot,
    desired: &Pose,
    q0: &[f64],
    options: &IgmOptions,
) -> Result<IgmSolution, CalibrationError> {
    robot.check_joints(q0)?;
    check_pose(desired)?;
    let n = robot.dof();
    let mut data = robot.kinematics_data();
    let mut q = q0.to_vec();
    let mut trial = q.clone();
    let mut error = pose_error(desired, robot.forward_kinematics(&q, &mut data)?);
    let mut norm = error.norm();
    let mut lambda = options.initial_damping;
    let mut iterations = 0;
    while norm > options.tolerance && iterations < options.max_iterations {
        iterations += 1;
        let j = DMatrix::from_column_slice(
            6,
            n,
            robot.jacobian(&q, &mut data, Frame::World)?.as_slice(),
        );
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * (lambda * lambda);
        let e = DVector::from_column_slice(error.as_slice());
        let Some(y) = jjt.cholesky().map(|c| c.solve(&e)) else {
            lambda *= 10.0;
            continue;
        };
        let dq = j.transpose() * y;
        for k in 0..n {
            trial[k] = q[k] + dq[k];
        }
        let e_trial = pose_error(desired, robot.forward_kinematics(&trial, &mut data)?);
        let n_trial = e_trial.norm();
        if n_trial < norm {
            q.copy_from_slice(&trial);
            error = e_trial;
            norm = n_trial;
            lambda = (lambda * 0.1).max(1e-12);
        } else {
            lambda *= 10.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    if norm > options.tolerance {
        return Err(CalibrationError::IgmNotConverged { residual: norm, iterations });
    }
    Ok(IgmSolution { q, residual: norm, iterations })
}

/// Another configuration of `robot` reaching the tool pose of `q`: the numeric IGM started from
/// `start` (e.g. a guess on another branch of the IGM), kept only if it converged to a
/// configuration at least `min_distance` from `q` (revolute differences taken modulo 2 pi).
/// For autonomous calibration pairs ([1.79]-[1.82], pitfall P8).
pub fn other_configuration(
    robot: &Robot,
    q: &[f64],
    start: &[f64],
    min_distance: f64,
    options: &IgmOptions,
) -> Result<Option<Vec<f64>>, CalibrationError> {
    let target = robot.tool_pose(q)?;
    match numeric_igm(robot, &target, start, options) {
        Ok(s) => {
            let d = configuration_distance(robot, q, &s.q);
            Ok((d >= min_distance).then_some(s.q))
        }
        Err(CalibrationError::IgmNotConverged { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The Euclidean distance between two configurations, revolute differences wrapped to
/// (-pi, pi].
pub fn configuration_distance(robot: &Robot, a: &[f64], b: &[f64]) -> f64 {
    robot
        .joints()
        .iter()
        .zip(a.iter().zip(b))
        .map(|(j, (x, y))| {
            let d = y - x;
            let d = match j.joint_type {
                JointType::Revolute => {
                    d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round()
                }
                JointType::Prismatic => d,
            };
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

/// Options of [`compensate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensationOptions {
    /// The numeric nominal IGM's options.
    pub igm: IgmOptions,
    /// Number of differential corrections (1 is Figure 1.8's single step).
    pub corrections: usize,
}

impl Default for CompensationOptions {
    fn default() -> Self {
        Self { igm: IgmOptions::default(), corrections: 1 }
    }
}

/// The result of [`compensate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Compensation {
    /// The nominal IGM's solution q.
    pub nominal_q: Vec<f64>,
    /// The joint command q + Delta q.
    pub q: Vec<f64>,
    /// The pose error `X^d - f(xi_hat, q)` of the identified robot at the nominal solution
    /// (`[dP; theta-u]`, R_{-1}).
    pub error_before: Vector6<f64>,
    /// The pose error of the identified robot at the command.
    pub error_after: Vector6<f64>,
}

/// Error compensation (section 1.4.6): the nominal IGM of `desired` (numeric, from `q0`), then
/// `options.corrections` differential corrections `Delta q = J^+ (X^d - f(xi_hat, q))` with the
/// complete `identified` robot (its DGM and Jacobian, in R_{-1}).
pub fn compensate(
    nominal: &Robot,
    identified: &Robot,
    desired: &Pose,
    q0: &[f64],
    options: &CompensationOptions,
) -> Result<Compensation, CalibrationError> {
    if nominal.dof() != identified.dof() {
        return Err(kinesight_robot::RobotError::DofMismatch {
            expected: nominal.dof(),
            got: identified.dof(),
        }
        .into());
    }
    let nominal_q = numeric_igm(nominal, desired, q0, &options.igm)?.q;
    let n = identified.dof();
    let mut data = identified.kinematics_data();
    let mut q = nominal_q.clone();
    let error_before = pose_error(desired, identified.forward_kinematics(&q, &mut data)?);
    let mut error = error_before;
    for _ in 0..options.corrections {
        let j = DMatrix::from_column_slice(
            6,
            n,
            identified.jacobian(&q, &mut data, Frame::World)?.as_slice(),
        );
        let e = DVector::from_column_slice(error.as_slice());
        let dq = j.svd(true, true).solve(&e, 1e-12).map_err(|m| CalibrationError::Option {
            name: "compensation",
            problem: m.to_string(),
        })?;
        for k in 0..n {
            q[k] += dq[k];
        }
        error = pose_error(desired, identified.forward_kinematics(&q, &mut data)?);
    }
    Ok(Compensation { nominal_q, q, error_before, error_after: error })
}

fn check_pose(p: &Pose) -> Result<(), CalibrationError> {
    if p.translation.vector.iter().chain(p.rotation.matrix().iter()).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(CalibrationError::NonFinite { what: "the desired pose".into() })
    }
}
