//! Dynamic control in operational space (section B.4, Fig. 5.6).
//!
//! `F' = Xdd_d + K_vx Edot + K_px E`, `E = X_d - X` (the book's K_yx is K_vx);
//! `F = M_x F' + C_x Xdot + G_x + F_x`, `tau = J^T F`, evaluated in its joint form
//! `tau = M J^-1 (F' - Jdot qd) + H` (identical for a square regular J; J^+ for redundant and
//! singular arms, the minimum-norm joint acceleration of section B.1). With an exact model the
//! closed loop is `Edd + K_vx Edot + K_px E = 0` per component.

use kinesight_robot::{DynamicsOptions, Robot};
use kinesight_spatial::pose_error;
use nalgebra::{DVector, Vector6};

use crate::ControlError;
use crate::error::check_finite;
use crate::task::{CartesianTarget, TaskDynamics};

/// Diagonal Cartesian PD gains `K_px`, `K_vx` (translation rows 0-2, rotation rows 3-5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianGains {
    /// Position gains K_px (1/s^2).
    pub kp: Vector6<f64>,
    /// Velocity gains K_vx (1/s).
    pub kv: Vector6<f64>,
}

impl CartesianGains {
    /// Gains from their diagonals; every entry must be finite and >= 0.
    pub fn new(kp: Vector6<f64>, kv: Vector6<f64>) -> Result<Self, ControlError> {
        for (name, v) in [("kp", &kp), ("kv", &kv)] {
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
        Ok(Self { kp, kv })
    }

    /// Critical damping `K_p = w^2`, `K_v = 2 w` (section B.3), with natural frequency
    /// `omega_translation` on rows 0-2 and `omega_rotation` on rows 3-5 (rad/s).
    pub fn critically_damped(
        omega_translation: f64,
        omega_rotation: f64,
    ) -> Result<Self, ControlError> {
        crate::error::check_positive("omega_translation", omega_translation, false)?;
        crate::error::check_positive("omega_rotation", omega_rotation, false)?;
        let (a, b) = (omega_translation, omega_rotation);
        Ok(Self {
            kp: Vector6::new(a * a, a * a, a * a, b * b, b * b, b * b),
            kv: Vector6::new(2.0 * a, 2.0 * a, 2.0 * a, 2.0 * b, 2.0 * b, 2.0 * b),
        })
    }
}

/// The operational-space controller of Fig. 5.6 with its workspace.
#[derive(Debug, Clone)]
pub struct OperationalSpaceController {
    /// `K_px`, `K_vx`.
    pub gains: CartesianGains,
    task: TaskDynamics,
    error: Vector6<f64>,
    error_rate: Vector6<f64>,
    command: Vector6<f64>,
}

impl OperationalSpaceController {
    /// A controller for `robot` (the model it will be given), whose H includes the terms
    /// `options` selects.
    pub fn new(robot: &Robot, gains: CartesianGains, options: DynamicsOptions) -> Self {
        Self {
            gains,
            task: TaskDynamics::new(robot, options),
            error: Vector6::zeros(),
            error_rate: Vector6::zeros(),
            command: Vector6::zeros(),
        }
    }

    /// The joint torques at (q, qd) towards `target`, with `model` the (estimated) dynamic model.
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        target: &CartesianTarget,
    ) -> Result<&DVector<f64>, ControlError> {
        target.check()?;
        self.task.update(model, q, qd)?;
        self.error = pose_error(&target.pose, self.task.pose());
        self.error_rate = target.twist - self.task.twist();
        // F' = Xdd_d + K_vx Edot + K_px E
        self.command = target.acceleration
            + self.gains.kv.component_mul(&self.error_rate)
            + self.gains.kp.component_mul(&self.error);
        check_finite("F'", self.command.iter())?;
        let command = self.command;
        self.task.torque_for_task_acceleration(&command)
    }

    /// The pose error E of the last call.
    pub fn error(&self) -> &Vector6<f64> {
        &self.error
    }

    /// The error rate `Edot = Xdot_d - Xdot` of the last call.
    pub fn error_rate(&self) -> &Vector6<f64> {
        &self.error_rate
    }

    /// The decoupled acceleration command F' of the last call.
    pub fn command(&self) -> &Vector6<f64> {
        &self.command
    }

    /// The task-space workspace (J, M, H, M_x) of the last call.
    pub fn task(&self) -> &TaskDynamics {
        &self.task
    }

    /// Mutable access to the workspace (e.g. [`TaskDynamics::operational_space_model`]).
    pub fn task_mut(&mut self) -> &mut TaskDynamics {
        &mut self.task
    }
}
