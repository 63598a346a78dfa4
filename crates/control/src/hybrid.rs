//! Force control in constrained space (sections B.11-B.13).
//!
//! * [`ConstraintFrame`]: the task frame of Mason's natural constraints and the selection
//!   matrix S (1 on position-controlled axes, `I - S` force-controlled), with the 6x6 block
//!   rotation that maps twists and wrenches between it and the world.
//! * [`ParallelHybrid`]: dynamic parallel hybrid position/force control (Fig. 5.12, the digest's
//!   reconstruction): `F'_p = Xdd_d + K_vx Edot + K_px E`,
//!   `F'_f = K_e^-1 (Fdd_exd + K_vf Edot_f + K_pf E_f + K_if int E_f)`,
//!   `F = M_x [S F'_p + (I - S) F'_f] + C_x Xdot + G_x + F_x + (I - S) F_exd`, `tau = J^T F`, all
//!   in the constraint frame. With S = I it is the non-linear decoupling in constrained space of
//!   Fig. 5.10 (F_exd fed forward in full by [`ParallelHybrid::feedforward_all`]). The force
//!   integrator is frozen while contact is lost.
//! * [`VelocityForceHybrid`]: the velocity/force variant with a joint position loop (Figs
//!   5.14/5.15): `Delta X = R [S V_d dt + (I - S) CLF(E_f)]` counted from the last reached
//!   position, `q_d* = q + J^-1 Delta X` (J^+ when redundant or singular), then any joint servo.
//! * [`ExternalHybrid`]: the external structure (Fig. 5.17): the force loop CLF turns the force
//!   error into a position correction, `X_d* = X_d + (I - S) CLF(F_exd - F_ex)`, fed to any
//!   position loop (Cartesian, or joint through [`ExternalHybrid::joint_reference`]).
//!
//! Wrenches are what the robot exerts on the environment (F of [5.34]); in the force-controlled
//! directions the environment is modelled as `F = K_e X` ([5.37]), so the force rate is
//! estimated from the velocity, `Fdot = K_e Xdot`, noise-free.

use kinesight_robot::ikm::PseudoInverse;
use kinesight_robot::{DynamicsOptions, Frame, KinematicsData, Robot};
use kinesight_spatial::{Pose, Rotation, Wrench, exp_so3, pose_error};
use nalgebra::{DVector, Vector3, Vector6};

use crate::ControlError;
use crate::error::{check_finite, check_positive};
use crate::force::ForceLoop;
use crate::operational::CartesianGains;
use crate::task::{CartesianTarget, TaskDynamics, resolve_twist};

/// The constraint frame and the selection matrix S.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintFrame {
    /// The constraint frame's axes in the world (`world_R_constraint`).
    pub rotation: Rotation,
    /// diag(S): 1 on position-controlled axes, 0 on force-controlled ones
    /// (`[x, y, z, rx, ry, rz]` of the constraint frame).
    pub selection: Vector6<f64>,
}

impl ConstraintFrame {
    /// A frame with its selection; the entries of S must be 0 or 1.
    pub fn new(rotation: Rotation, selection: Vector6<f64>) -> Result<Self, ControlError> {
        for &s in selection.iter() {
            if s != 0.0 && s != 1.0 {
                return Err(ControlError::Parameter {
                    name: "selection",
                    value: s,
                    problem: "selection entries must be 0 or 1",
                });
            }
        }
        Ok(Self { rotation, selection })
    }

    /// A surface-following frame: force control along the constraint z axis (the surface
    /// normal), position control of the other five axes.
    pub fn surface(rotation: Rotation) -> Self {
        Self { rotation, selection: Vector6::new(1.0, 1.0, 0.0, 1.0, 1.0, 1.0) }
    }

    /// `I - S`.
    pub fn force_axes(&self) -> Vector6<f64> {
        Vector6::from_element(1.0) - self.selection
    }

    /// A world 6-vector (twist or wrench, linear part first) in constraint axes.
    pub fn to_constraint(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let r = self.rotation.matrix();
        let a = r.tr_mul(&v.fixed_rows::<3>(0));
        let b = r.tr_mul(&v.fixed_rows::<3>(3));
        Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
    }

    /// A constraint-axes 6-vector in world axes.
    pub fn to_world(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let r = self.rotation.matrix();
        let a = r * v.fixed_rows::<3>(0);
        let b = r * v.fixed_rows::<3>(3);
        Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
    }
}

/// A wrench set-point (constraint frame) and its first two derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WrenchReference {
    /// F_exd.
    pub wrench: Wrench,
    /// Fdot_exd.
    pub rate: Wrench,
    /// Fddot_exd.
    pub acceleration: Wrench,
}

impl WrenchReference {
    /// A constant set-point.
    pub fn constant(wrench: Wrench) -> Self {
        Self { wrench, ..Self::default() }
    }
}

/// Force-loop gains of the parallel hybrid law (constraint frame, per axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceGains {
    /// K_pf (1/s^2).
    pub kp: Vector6<f64>,
    /// K_vf (1/s).
    pub kv: Vector6<f64>,
    /// K_if (1/s^3), integral action on the force error.
    pub ki: Vector6<f64>,
    /// K_e, the environment stiffness the law assumes (N/m); design for the stiffest.
    pub stiffness: Vector6<f64>,
}

/// Dynamic parallel hybrid position/force control (Fig. 5.12) with its workspace.
#[derive(Debug, Clone)]
pub struct ParallelHybrid {
    /// Position gains.
    pub position_gains: CartesianGains,
    /// Force gains.
    pub force_gains: ForceGains,
    /// The constraint frame and S.
    pub frame: ConstraintFrame,
    /// Feed F_exd forward on every axis (Fig. 5.10) instead of `(I - S) F_exd`.
    pub feedforward_all: bool,
    /// Normal-force magnitude below which contact counts as lost (N); the force integrator
    /// freezes then.
    pub contact_threshold: f64,
    task: TaskDynamics,
    integral: Vector6<f64>,
    force_error: Vector6<f64>,
    in_contact: bool,
}

impl ParallelHybrid {
    /// A controller for `robot`.
    pub fn new(
        robot: &Robot,
        position_gains: CartesianGains,
        force_gains: ForceGains,
        frame: ConstraintFrame,
        options: DynamicsOptions,
    ) -> Result<Self, ControlError> {
        for (i, &k) in force_gains.stiffness.iter().enumerate() {
            if frame.selection[i] == 0.0 {
                check_positive("stiffness (K_e)", k, false)?;
            }
        }
        Ok(Self {
            position_gains,
            force_gains,
            frame,
            feedforward_all: false,
            contact_threshold: 0.1,
            task: TaskDynamics::new(robot, options),
            integral: Vector6::zeros(),
            force_error: Vector6::zeros(),
            in_contact: false,
        })
    }

    /// One period `dt`: the torques from the motion target, the force reference (constraint
    /// frame) and the measured wrench (world axes about the tool origin).
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        target: &CartesianTarget,
        force: &WrenchReference,
        measured: &Wrench,
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        target.check()?;
        check_finite("measured wrench", measured.iter())?;
        check_finite("force reference", force.wrench.iter().chain(force.rate.iter()))?;
        check_positive("dt", dt, false)?;
        self.task.update(model, q, qd)?;
        let c = self.frame;
        let e = c.to_constraint(&pose_error(&target.pose, self.task.pose()));
        let e_dot = c.to_constraint(&(target.twist - self.task.twist()));
        let xdd_d = c.to_constraint(&target.acceleration);
        let f = c.to_constraint(measured);
        let xdot = c.to_constraint(self.task.twist());
        let g = &self.position_gains;
        let fg = &self.force_gains;
        // F'_p
        let fp = xdd_d + g.kv.component_mul(&e_dot) + g.kp.component_mul(&e);
        let s = c.selection;
        let force_axes = c.force_axes();
        self.force_error = (force.wrench - f).component_mul(&force_axes);
        let normal = f.component_mul(&force_axes).norm();
        self.in_contact = normal > self.contact_threshold;
        if self.in_contact {
            self.integral += self.force_error * dt;
        }
        let mut accel = Vector6::zeros();
        for i in 0..6 {
            if s[i] == 1.0 {
                accel[i] = fp[i];
            } else {
                // Fdot = K_e Xdot ([5.37]); E_f' = Fdot_exd - Fdot.
                let ef_dot = force.rate[i] - fg.stiffness[i] * xdot[i];
                accel[i] = (force.acceleration[i]
                    + fg.kv[i] * ef_dot
                    + fg.kp[i] * self.force_error[i]
                    + fg.ki[i] * self.integral[i])
                    / fg.stiffness[i];
            }
        }
        let feedforward = if self.feedforward_all {
            force.wrench
        } else {
            force.wrench.component_mul(&force_axes)
        };
        let accel_world = c.to_world(&accel);
        self.task.torque_for_task_acceleration(&accel_world)?;
        self.task.add_jacobian_transpose(&c.to_world(&feedforward));
        let tau = self.task.torque();
        check_finite("torque", tau.iter())?;
        Ok(tau)
    }

    /// The force error E_f (constraint frame, force axes) of the last call.
    pub fn force_error(&self) -> &Vector6<f64> {
        &self.force_error
    }

    /// Whether the last call saw contact (the integrator ran).
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// The force integral state.
    pub fn integral(&self) -> &Vector6<f64> {
        &self.integral
    }

    /// Clears the force integrator.
    pub fn reset(&mut self) {
        self.integral = Vector6::zeros();
    }

    /// The workspace of the last call.
    pub fn task(&self) -> &TaskDynamics {
        &self.task
    }
}

/// Adds a world 6-vector displacement (translation, rotation vector) to a pose:
/// the translation added, the rotation pre-multiplied by `exp([dtheta]x)`.
pub fn displace(pose: &Pose, delta: &Vector6<f64>) -> Pose {
    let dp = Vector3::new(delta[0], delta[1], delta[2]);
    let dr = exp_so3(&Vector3::new(delta[3], delta[4], delta[5]));
    Pose::from_parts((pose.translation.vector + dp).into(), dr * pose.rotation)
}

/// The external hybrid structure (section B.13, Fig. 5.17).
#[derive(Debug, Clone)]
pub struct ExternalHybrid {
    /// The constraint frame; S selects the axes the force loop may correct (`I - S`).
    pub frame: ConstraintFrame,
    /// CLF, on the constraint frame's axes.
    pub force_loop: ForceLoop,
    /// Normal-force magnitude below which contact counts as lost (N).
    pub contact_threshold: f64,
    correction: Vector6<f64>,
    pinv: PseudoInverse,
    kinematics: KinematicsData,
    q_ref: DVector<f64>,
}

impl ExternalHybrid {
    /// A structure for `robot` (the joint variant needs its Jacobian); the force loop's axes are
    /// set to `I - S`.
    pub fn new(robot: &Robot, frame: ConstraintFrame, mut force_loop: ForceLoop) -> Self {
        force_loop.force_axes = frame.force_axes();
        Self {
            frame,
            force_loop,
            contact_threshold: 0.1,
            correction: Vector6::zeros(),
            pinv: PseudoInverse::new(robot.dof()),
            kinematics: robot.kinematics_data(),
            q_ref: DVector::zeros(robot.dof()),
        }
    }

    /// One period: the corrected target `X_d* = X_d + R (I - S) CLF(F_exd - F_ex)`, for any
    /// Cartesian position loop (variant (i)). `desired` is in the constraint frame, `measured`
    /// in world axes about the tool origin.
    pub fn corrected_target(
        &mut self,
        target: &CartesianTarget,
        desired: &Wrench,
        measured: &Wrench,
        dt: f64,
    ) -> Result<CartesianTarget, ControlError> {
        target.check()?;
        check_finite("measured wrench", measured.iter())?;
        check_finite("desired wrench", desired.iter())?;
        let f = self.frame.to_constraint(measured);
        let axes = self.frame.force_axes();
        let in_contact = f.component_mul(&axes).norm() > self.contact_threshold;
        let error = desired - f;
        self.correction = self.frame.to_world(&self.force_loop.update(&error, in_contact, dt));
        Ok(CartesianTarget { pose: displace(&target.pose, &self.correction), ..*target })
    }

    /// The world-frame correction `Delta X_d` of the last call.
    pub fn correction(&self) -> &Vector6<f64> {
        &self.correction
    }

    /// Variant (ii) 1: `q_d* = q_d + J^+(q_d) Delta X_d` with the last correction, for any joint
    /// servo.
    pub fn joint_reference(
        &mut self,
        robot: &Robot,
        q_d: &[f64],
    ) -> Result<&DVector<f64>, ControlError> {
        robot.jacobian(q_d, &mut self.kinematics, Frame::World)?;
        resolve_twist(
            &self.kinematics.jacobian,
            &mut self.pinv,
            &self.correction,
            self.q_ref.as_mut_slice(),
            1e-9,
        )?;
        for (r, &q) in self.q_ref.iter_mut().zip(q_d) {
            *r += q;
        }
        Ok(&self.q_ref)
    }
}

/// The velocity/force hybrid variant with a joint position loop (Figs 5.14/5.15).
#[derive(Debug, Clone)]
pub struct VelocityForceHybrid {
    /// The constraint frame and S.
    pub frame: ConstraintFrame,
    /// The force loop (its axes are set to `I - S`).
    pub force_loop: ForceLoop,
    /// Normal-force magnitude below which contact counts as lost (N).
    pub contact_threshold: f64,
    pinv: PseudoInverse,
    kinematics: KinematicsData,
    q_ref: DVector<f64>,
}

impl VelocityForceHybrid {
    /// A structure for `robot`.
    pub fn new(robot: &Robot, frame: ConstraintFrame, mut force_loop: ForceLoop) -> Self {
        force_loop.force_axes = frame.force_axes();
        Self {
            frame,
            force_loop,
            contact_threshold: 0.1,
            pinv: PseudoInverse::new(robot.dof()),
            kinematics: robot.kinematics_data(),
            q_ref: DVector::zeros(robot.dof()),
        }
    }

    /// One period `dt`: `Delta X = R [S V_d dt + (I - S) CLF(F_exd - F_ex)]` from the reached
    /// position q (Fig. 5.15), `q_d* = q + J^+ Delta X`. `velocity` and `desired` are in the
    /// constraint frame, `measured` in world axes about the tool origin.
    pub fn joint_reference(
        &mut self,
        robot: &Robot,
        q: &[f64],
        velocity: &Vector6<f64>,
        desired: &Wrench,
        measured: &Wrench,
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        check_finite("velocity", velocity.iter())?;
        check_finite("measured wrench", measured.iter())?;
        let f = self.frame.to_constraint(measured);
        let axes = self.frame.force_axes();
        let in_contact = f.component_mul(&axes).norm() > self.contact_threshold;
        let force_part = self.force_loop.update(&(desired - f), in_contact, dt);
        let dx =
            self.frame.to_world(&(velocity.component_mul(&self.frame.selection) * dt + force_part));
        robot.jacobian(q, &mut self.kinematics, Frame::World)?;
        resolve_twist(
            &self.kinematics.jacobian,
            &mut self.pinv,
            &dx,
            self.q_ref.as_mut_slice(),
            1e-9,
        )?;
        for (r, &qi) in self.q_ref.iter_mut().zip(q) {
            *r += qi;
        }
        Ok(&self.q_ref)
    }
}
