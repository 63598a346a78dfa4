//! Impedance control (section B.9): the desired behaviour `F = M_d Edd + D_d Edot + K_d E`
//! [5.32], `E = X_d - X`, with F the wrench the robot exerts on the environment (world frame,
//! at the tool origin).
//!
//! * [`ImplicitImpedance`]: no force sensor, no dynamic model: `tau = J^T (D_d Edot + K_d E) +
//!   G(q)` [5.33]. Its special cases are active stiffness control (K_d only, [SAL 80]) and
//!   damping (admittance) control (D_d only, [WHI 77]): [`ImpedanceParameters::stiffness`] and
//!   [`ImpedanceParameters::damping`].
//! * [`ExplicitImpedance`]: force sensor and full model, in joint space [5.35] or in Cartesian
//!   space (the digest's corrected form); with an exact model the closed loop is exactly [5.32].

use kinesight_robot::{DynamicsOptions, Robot};
use kinesight_spatial::pose_error;
use nalgebra::{DVector, Matrix6, Vector6};

use crate::ControlError;
use crate::error::check_finite;
use crate::task::{CartesianTarget, TaskDynamics};

/// Diagonal desired impedance: inertia M_d, damping D_d, stiffness K_d.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceParameters {
    /// Desired apparent inertia M_d (kg, kg m^2); must be > 0 for the explicit laws.
    pub inertia: Vector6<f64>,
    /// Desired damping D_d (N s/m, N m s/rad).
    pub damping: Vector6<f64>,
    /// Desired stiffness K_d (N/m, N m/rad).
    pub stiffness: Vector6<f64>,
}

impl ImpedanceParameters {
    /// From the three diagonals; every entry finite and >= 0.
    pub fn new(
        inertia: Vector6<f64>,
        damping: Vector6<f64>,
        stiffness: Vector6<f64>,
    ) -> Result<Self, ControlError> {
        for (name, v) in [("inertia", &inertia), ("damping", &damping), ("stiffness", &stiffness)] {
            for &x in v.iter() {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(ControlError::Parameter {
                        name,
                        value: x,
                        problem: "must be >= 0",
                    });
                }
            }
        }
        Ok(Self { inertia, damping, stiffness })
    }

    /// Active stiffness control [SAL 80]: K_d only.
    pub fn stiffness(stiffness: Vector6<f64>) -> Result<Self, ControlError> {
        Self::new(Vector6::zeros(), Vector6::zeros(), stiffness)
    }

    /// Damping (admittance) control [WHI 77]: D_d only.
    pub fn damping(damping: Vector6<f64>) -> Result<Self, ControlError> {
        Self::new(Vector6::zeros(), damping, Vector6::zeros())
    }

    /// `M_d Edd + D_d Edot + K_d E - F`: the residual of [5.32] (zero when the behaviour holds).
    pub fn residual(
        &self,
        e: &Vector6<f64>,
        e_dot: &Vector6<f64>,
        e_ddot: &Vector6<f64>,
        wrench: &Vector6<f64>,
    ) -> Vector6<f64> {
        self.inertia.component_mul(e_ddot)
            + self.damping.component_mul(e_dot)
            + self.stiffness.component_mul(e)
            - wrench
    }
}

/// Implicit impedance [5.33]: a Cartesian PD plus gravity compensation, no force sensor.
#[derive(Debug, Clone)]
pub struct ImplicitImpedance {
    /// D_d and K_d (M_d is not used).
    pub parameters: ImpedanceParameters,
    task: TaskDynamics,
    tau: DVector<f64>,
    error: Vector6<f64>,
}

impl ImplicitImpedance {
    /// A controller for `robot`.
    pub fn new(robot: &Robot, parameters: ImpedanceParameters) -> Self {
        Self {
            parameters,
            task: TaskDynamics::new(robot, DynamicsOptions::rigid_body()),
            tau: DVector::zeros(robot.dof()),
            error: Vector6::zeros(),
        }
    }

    /// `tau = J^T (D_d Edot + K_d E) + G(q)` [5.33], with G from `model`.
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        target: &CartesianTarget,
    ) -> Result<&DVector<f64>, ControlError> {
        target.check()?;
        self.task.update_kinematics(model, q, qd)?;
        self.error = pose_error(&target.pose, self.task.pose());
        let e_dot = target.twist - self.task.twist();
        let f = self.parameters.damping.component_mul(&e_dot)
            + self.parameters.stiffness.component_mul(&self.error);
        let g = model.gravity_torques(q, &mut self.task.dynamics)?;
        self.tau.copy_from(g);
        self.tau.gemv_tr(1.0, &self.task.kinematics.jacobian, &f, 1.0);
        Ok(&self.tau)
    }

    /// The pose error E of the last call.
    pub fn error(&self) -> &Vector6<f64> {
        &self.error
    }

    /// The workspace of the last call.
    pub fn task(&self) -> &TaskDynamics {
        &self.task
    }
}

/// Which algebraic form of the explicit impedance law to evaluate (both give the same torque
/// for a square regular J).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImpedanceForm {
    /// [5.35]: `tau = M J^-1 (Xdd_d + M_d^-1 (D_d Edot + K_d E - F) - Jdot qd) + H + J^T F`.
    JointSpace,
    /// The corrected Cartesian form: `tau = J^T [M_x Xdd_d + M_x M_d^-1 (D_d Edot + K_d E)
    /// + (I - M_x M_d^-1) F + H_x]`, `H_x = C_x Xdot + G_x + F_x`.
    Cartesian,
}

/// Explicit impedance control with a force sensor and the full dynamic model (section B.9).
#[derive(Debug, Clone)]
pub struct ExplicitImpedance {
    /// M_d (> 0), D_d, K_d.
    pub parameters: ImpedanceParameters,
    /// Which form to evaluate.
    pub form: ImpedanceForm,
    task: TaskDynamics,
    tau: DVector<f64>,
    error: Vector6<f64>,
    error_rate: Vector6<f64>,
}

impl ExplicitImpedance {
    /// A controller for `robot`; every M_d entry must be > 0.
    pub fn new(
        robot: &Robot,
        parameters: ImpedanceParameters,
        form: ImpedanceForm,
        options: DynamicsOptions,
    ) -> Result<Self, ControlError> {
        for &m in parameters.inertia.iter() {
            crate::error::check_positive("inertia (M_d)", m, false)?;
        }
        Ok(Self {
            parameters,
            form,
            task: TaskDynamics::new(robot, options),
            tau: DVector::zeros(robot.dof()),
            error: Vector6::zeros(),
            error_rate: Vector6::zeros(),
        })
    }

    /// The joint torques at (q, qd) towards `target`, given the measured wrench `wrench` the
    /// robot exerts on the environment (world frame, at the tool origin).
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        target: &CartesianTarget,
        wrench: &Vector6<f64>,
    ) -> Result<&DVector<f64>, ControlError> {
        target.check()?;
        check_finite("wrench", wrench.iter())?;
        self.task.update(model, q, qd)?;
        self.error = pose_error(&target.pose, self.task.pose());
        self.error_rate = target.twist - self.task.twist();
        let p = &self.parameters;
        let spring =
            p.damping.component_mul(&self.error_rate) + p.stiffness.component_mul(&self.error);
        match self.form {
            ImpedanceForm::JointSpace => {
                // [5.35]
                let xdd = target.acceleration + (spring - wrench).component_div(&p.inertia);
                self.task.torque_for_task_acceleration(&xdd)?;
                self.task.add_jacobian_transpose(wrench);
                self.tau.copy_from(self.task.torque());
            }
            ImpedanceForm::Cartesian => {
                let (mx, hx) = self.task.operational_space_model()?;
                let md_inv = Matrix6::from_diagonal(&p.inertia.map(|m| 1.0 / m));
                let f = mx * target.acceleration
                    + mx * (md_inv * spring)
                    + (Matrix6::identity() - mx * md_inv) * wrench
                    + hx;
                self.tau.gemv_tr(1.0, &self.task.kinematics.jacobian, &f, 0.0);
            }
        }
        check_finite("torque", self.tau.iter())?;
        Ok(&self.tau)
    }

    /// The pose error E of the last call.
    pub fn error(&self) -> &Vector6<f64> {
        &self.error
    }

    /// The error rate Edot of the last call.
    pub fn error_rate(&self) -> &Vector6<f64> {
        &self.error_rate
    }

    /// The workspace of the last call.
    pub fn task(&self) -> &TaskDynamics {
        &self.task
    }
}
