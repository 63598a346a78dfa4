//! The task-space quantities every operational-space law needs, on one reusable workspace:
//! the tool pose, the world-frame Jacobian J, `Jdot qd`, the inertia matrix M, the bias torques H
//! and the resolution of a task acceleration into joint accelerations (J^-1, or J^+ for
//! redundant and singular arms).
//!
//! Conventions: X is the tool frame's pose in the world frame; Xdot = J qd with J the geometric
//! Jacobian projected in the world frame, rows `[v; omega]` (velocity of the tool origin, angular
//! velocity); the pose error is [`kinesight_spatial::pose_error`] (position difference and the
//! theta-u of `R_d R^T`), whose rate is the twist difference to first order, so the geometric
//! Jacobian is consistent with it (the pitfall of section B.4 of the digest).

use kinesight_robot::ikm::PseudoInverse;
use kinesight_robot::{DynamicsData, DynamicsOptions, Frame, JointType, KinematicsData, Robot};
use kinesight_spatial::{Pose, Twist};
use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

use crate::ControlError;
use crate::error::check_vec;
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};

/// A desired motion of the tool frame: pose, twist and acceleration, all in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianTarget {
    /// `X_d`, world_from_tool desired.
    pub pose: Pose,
    /// `Xdot_d = [v_d; omega_d]`.
    pub twist: Twist,
    /// `Xddot_d`.
    pub acceleration: Vector6<f64>,
}

impl CartesianTarget {
    /// A target at rest at `pose`.
    pub fn at_rest(pose: Pose) -> Self {
        Self { pose, twist: Twist::zeros(), acceleration: Vector6::zeros() }
    }

    /// Checks that every component is finite.
    pub fn check(&self) -> Result<(), ControlError> {
        let finite = self.pose.translation.vector.iter().all(|v| v.is_finite())
            && self.pose.rotation.matrix().iter().all(|v| v.is_finite());
        if !finite {
            return Err(ControlError::NonFinite { what: "target pose" });
        }
        crate::error::check_finite("target twist", self.twist.iter())?;
        crate::error::check_finite("target acceleration", self.acceleration.iter())
    }
}

/// `Jdot qd` of the tool frame, in the world frame (the tool's spatial acceleration at zero joint
/// acceleration and no gravity), from the link poses in `kinematics` (after
/// [`Robot::forward_kinematics`] at the same q). O(n): the forward recursion of link velocities
/// and accelerations [1.124]-[1.128] written in world coordinates,
/// `wd_j = wd_{j-1} + qd_j w_{j-1} x a_j` (revolute),
/// `vd_j = vd_{j-1} + wd_{j-1} x d + w_{j-1} x (w_{j-1} x d) + 2 w_{j-1} x qd_j a_j` (prismatic).
pub fn jdot_qd(robot: &Robot, kinematics: &KinematicsData, qd: &[f64]) -> Vector6<f64> {
    let mut w = Vector3::zeros();
    let mut wd = Vector3::zeros();
    let mut vd = Vector3::zeros();
    let mut p_prev = robot.base.translation.vector;
    for ((joint, link), &qdj) in robot.joints().iter().zip(&kinematics.world_from_link).zip(qd) {
        let a = link.rotation.matrix().column(2).into_owned();
        let p = link.translation.vector;
        let d = p - p_prev;
        // Point O_j as carried by link j-1, then the joint's own motion.
        vd += wd.cross(&d) + w.cross(&w.cross(&d));
        match joint.joint_type {
            JointType::Revolute => {
                wd += w.cross(&a) * qdj;
                w += a * qdj;
            }
            JointType::Prismatic => {
                vd += w.cross(&a) * (2.0 * qdj);
            }
        }
        p_prev = p;
    }
    let d = kinematics.world_from_tool.translation.vector - p_prev;
    vd += wd.cross(&d) + w.cross(&w.cross(&d));
    Vector6::new(vd.x, vd.y, vd.z, wd.x, wd.y, wd.z)
}

/// `out = J^-1 dx` for a square, regular J (one 6x6 LU), else `J^+ dx` through `pinv` (the
/// minimum-norm solution, section B.1). Returns whether the pseudo-inverse was used.
pub fn resolve_twist(
    j: &nalgebra::Matrix6xX<f64>,
    pinv: &mut PseudoInverse,
    dx: &Vector6<f64>,
    out: &mut [f64],
    singular_threshold: f64,
) -> Result<bool, ControlError> {
    crate::error::check_len("joint output", j.ncols(), out.len())?;
    if j.ncols() == 6 {
        let lu = j.fixed_columns::<6>(0).into_owned().lu();
        let u = lu.u();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for i in 0..6 {
            lo = lo.min(u[(i, i)].abs());
            hi = hi.max(u[(i, i)].abs());
        }
        if hi > 0.0
            && lo > singular_threshold * hi
            && let Some(x) = lu.solve(dx)
        {
            out.copy_from_slice(x.as_slice());
            return Ok(false);
        }
    }
    pinv.compute(j)?;
    pinv.apply(dx, out)?;
    Ok(true)
}

/// The per-call workspace of the task-space laws, built once per robot. [`TaskDynamics::update`]
/// evaluates every model at (q, qd); the solvers then reuse it. Nothing allocates after
/// [`TaskDynamics::new`].
#[derive(Debug, Clone)]
pub struct TaskDynamics {
    /// Forward kinematics and the world-frame Jacobian of the last update.
    pub kinematics: KinematicsData,
    /// Inertia matrix M (in `dynamics.inertia`) of the last full update.
    pub dynamics: DynamicsData,
    /// Which terms the (estimated) model H includes.
    pub options: DynamicsOptions,
    /// Relative pivot size below which the square J counts as singular and J^+ is used.
    pub singular_threshold: f64,
    pinv: PseudoInverse,
    jdot_qd: Vector6<f64>,
    twist: Twist,
    bias: DVector<f64>,
    qdd: DVector<f64>,
    tau: DVector<f64>,
    factor: DMatrix<f64>,
    n_by_6: DMatrix<f64>,
    column: DVector<f64>,
    used_pinv: bool,
}

impl TaskDynamics {
    /// A workspace for `robot`, whose model H includes the terms `options` selects.
    pub fn new(robot: &Robot, options: DynamicsOptions) -> Self {
        let n = robot.dof();
        Self {
            kinematics: robot.kinematics_data(),
            dynamics: robot.dynamics_data(),
            options,
            singular_threshold: 1e-9,
            pinv: PseudoInverse::new(n),
            jdot_qd: Vector6::zeros(),
            twist: Twist::zeros(),
            bias: DVector::zeros(n),
            qdd: DVector::zeros(n),
            tau: DVector::zeros(n),
            factor: DMatrix::zeros(n, n),
            n_by_6: DMatrix::zeros(n, 6),
            column: DVector::zeros(n),
            used_pinv: false,
        }
    }

    /// The number of joints this workspace was built for.
    pub fn dof(&self) -> usize {
        self.bias.len()
    }

    /// Kinematics only: tool pose, J, `Xdot = J qd` and `Jdot qd` at (q, qd).
    pub fn update_kinematics(
        &mut self,
        robot: &Robot,
        q: &[f64],
        qd: &[f64],
    ) -> Result<(), ControlError> {
        check_vec("q", self.dof(), q)?;
        check_vec("qd", self.dof(), qd)?;
        robot.jacobian(q, &mut self.kinematics, Frame::World)?;
        self.jdot_qd = jdot_qd(robot, &self.kinematics, qd);
        let j = &self.kinematics.jacobian;
        let mut t = Twist::zeros();
        for (c, &v) in qd.iter().enumerate() {
            t += j.column(c) * v;
        }
        self.twist = t;
        Ok(())
    }

    /// Kinematics plus the dynamic model of `robot` (which may be an estimate): M(q) and
    /// H(q, qd) = C qd + G + friction ([5.1]).
    pub fn update(&mut self, robot: &Robot, q: &[f64], qd: &[f64]) -> Result<(), ControlError> {
        self.update_kinematics(robot, q, qd)?;
        robot.bias_torques(q, qd, self.options, &mut self.dynamics)?;
        self.bias.copy_from(&self.dynamics.tau);
        robot.inertia_matrix(q, self.options, &mut self.dynamics)?;
        Ok(())
    }

    /// The tool pose X of the last update.
    pub fn pose(&self) -> &Pose {
        &self.kinematics.world_from_tool
    }

    /// `Xdot = J qd` of the last update.
    pub fn twist(&self) -> &Twist {
        &self.twist
    }

    /// `Jdot qd` of the last update.
    pub fn jdot_qd(&self) -> &Vector6<f64> {
        &self.jdot_qd
    }

    /// The inertia matrix M of the last [`TaskDynamics::update`].
    pub fn inertia(&self) -> &DMatrix<f64> {
        &self.dynamics.inertia
    }

    /// The bias torques H of the last [`TaskDynamics::update`].
    pub fn bias(&self) -> &DVector<f64> {
        &self.bias
    }

    /// The joint accelerations of the last [`TaskDynamics::solve_task_acceleration`].
    pub fn joint_acceleration(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// The torques of the last [`TaskDynamics::torque_for_task_acceleration`].
    pub fn torque(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Whether the last resolution went through the pseudo-inverse (redundant arm, fewer than 6
    /// joints, or a singular square J).
    pub fn used_pseudo_inverse(&self) -> bool {
        self.used_pinv
    }

    /// The joint accelerations that give the tool acceleration `xdd`: `qdd = J^-1 (xdd - Jdot
    /// qd)` (Fig. 5.6), with J^+ in place of J^-1 when J is not square or is singular (section
    /// B.1: the minimum-norm solution).
    pub fn solve_task_acceleration(
        &mut self,
        xdd: &Vector6<f64>,
    ) -> Result<&DVector<f64>, ControlError> {
        crate::error::check_finite("task acceleration", xdd.iter())?;
        let rhs = xdd - self.jdot_qd;
        let j = &self.kinematics.jacobian;
        self.used_pinv = true;
        if j.ncols() == 6 {
            let square: Matrix6<f64> = j.fixed_columns::<6>(0).into_owned();
            let lu = square.lu();
            let u = lu.u();
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for i in 0..6 {
                lo = lo.min(u[(i, i)].abs());
                hi = hi.max(u[(i, i)].abs());
            }
            if hi > 0.0
                && lo > self.singular_threshold * hi
                && let Some(x) = lu.solve(&rhs)
            {
                for i in 0..6 {
                    self.qdd[i] = x[i];
                }
                self.used_pinv = false;
            }
        }
        if self.used_pinv {
            self.pinv.compute(j)?;
            let n = self.dof();
            self.pinv.apply(&rhs, &mut self.qdd.as_mut_slice()[..n])?;
        }
        Ok(&self.qdd)
    }

    /// `tau = M J^-1 (xdd - Jdot qd) + H`: the joint form of the operational-space decoupling
    /// `tau = J^T (M_x xdd + C_x Xdot + G_x + F_x)` (section B.4), plus `extra_torque` (e.g. a
    /// force feedforward J^T F). Needs a full [`TaskDynamics::update`].
    pub fn torque_for_task_acceleration(
        &mut self,
        xdd: &Vector6<f64>,
    ) -> Result<&DVector<f64>, ControlError> {
        self.solve_task_acceleration(xdd)?;
        self.tau.gemv(1.0, &self.dynamics.inertia, &self.qdd, 0.0);
        self.tau += &self.bias;
        Ok(&self.tau)
    }

    /// Adds `J^T w` to the last torque (a wrench at the tool origin in the world frame).
    pub fn add_jacobian_transpose(&mut self, w: &Vector6<f64>) {
        self.tau.gemv_tr(1.0, &self.kinematics.jacobian, w, 1.0);
    }

    /// The operational-space model of [5.15] at the last update: `M_x = (J M^-1 J^T)^-1`
    /// (`= J^-T M J^-1` for a square regular J) and `mu = C_x Xdot + G_x + F_x =
    /// Jbar^T H - M_x Jdot qd` with `Jbar^T = M_x J M^-1` (`= J^-T` when J is square).
    pub fn operational_space_model(
        &mut self,
    ) -> Result<(Matrix6<f64>, Vector6<f64>), ControlError> {
        if self.kinematics.jacobian.ncols() == 6 {
            // Square J: M_x = J^-T M J^-1 and Jbar^T = J^-T directly (one 6x6 LU).
            let j: Matrix6<f64> = self.kinematics.jacobian.fixed_columns::<6>(0).into_owned();
            if let Some(jinv) = j.try_inverse().filter(|m| m.iter().all(|v| v.is_finite())) {
                let m: Matrix6<f64> = self.dynamics.inertia.fixed_view::<6, 6>(0, 0).into_owned();
                let mx = jinv.transpose() * m * jinv;
                let mx = 0.5 * (mx + mx.transpose());
                let h = nalgebra::Vector6::from_column_slice(self.bias.as_slice());
                return Ok((mx, jinv.transpose() * h - mx * self.jdot_qd));
            }
        }
        self.factor.copy_from(&self.dynamics.inertia);
        if !cholesky_in_place(&mut self.factor) {
            return Err(ControlError::Singular("the inertia matrix M is not positive definite"));
        }
        let j = &self.kinematics.jacobian;
        for c in 0..6 {
            for (k, v) in self.column.iter_mut().enumerate() {
                *v = j[(c, k)];
            }
            cholesky_solve_in_place(&self.factor, &mut self.column);
            self.n_by_6.set_column(c, &self.column);
        }
        // (J M^-1 J^T)
        let x = &self.n_by_6;
        let inverse = Matrix6::from_fn(|r, c| {
            j.row(r).iter().zip(x.column(c).iter()).map(|(a, b)| a * b).sum::<f64>()
        });
        let mx = inverse
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .ok_or(ControlError::Singular("J M^-1 J^T: the configuration is singular"))?;
        // J M^-1 H
        self.column.copy_from(&self.bias);
        cholesky_solve_in_place(&self.factor, &mut self.column);
        let mut jmh = Vector6::zeros();
        for (c, &v) in self.column.iter().enumerate() {
            jmh += j.column(c) * v;
        }
        let mx = 0.5 * (mx + mx.transpose());
        Ok((mx, mx * (jmh - self.jdot_qd)))
    }
}
