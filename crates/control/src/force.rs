//! Force control building blocks (sections B.10, B.13, B.14).
//!
//! * [`MassSpringForceControl`]: 1-dof force control of a mass on a spring [5.38], with the
//!   anticipative (Fig. 5.8, `f_hat_e = f_ed`) or classical (Fig. 5.9, measured `f_e`) feedforward
//!   and a disturbance estimate.
//! * [`ForceLoop`]: the outer force loop CLF of external hybrid control, a per-axis PI on the
//!   force error `E_f = F_exd - F_ex` (note e_f = f_ed - f_e, the digest's erratum) with a
//!   selection of force-controlled axes, an output limit and the integrator frozen when contact
//!   is lost (the windup pitfall of section B.14).

use nalgebra::Vector6;

use crate::ControlError;
use crate::error::check_positive;

/// A force set-point and its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceReference {
    /// `f_ed` (N).
    pub force: f64,
    /// `fdot_ed` (N/s).
    pub rate: f64,
    /// `fddot_ed` (N/s^2).
    pub acceleration: f64,
}

impl ForceReference {
    /// A constant set-point.
    pub fn constant(force: f64) -> Self {
        Self { force, rate: 0.0, acceleration: 0.0 }
    }
}

/// Which force the 1-dof law feeds forward (`f_hat_e` of [5.38]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceFeedforward {
    /// The measured contact force f_e (the classical structure, Fig. 5.9).
    Measured,
    /// The desired force f_ed (the anticipative structure, Fig. 5.8), noise-free.
    Desired,
}

/// 1-dof force control of a mass m attached to a spring k_e [5.36]-[5.38]:
/// `f = m k_e^-1 (fdd_ed + k_vf edot_f + k_pf e_f) + f_hat_e + f_hat_per`, `e_f = f_ed - f_e`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassSpringForceControl {
    /// Mass m (kg).
    pub mass: f64,
    /// Environment stiffness k_e (N/m) the law assumes (design for the stiffest expected).
    pub stiffness: f64,
    /// k_pf (1/s^2).
    pub kp: f64,
    /// k_vf (1/s).
    pub kv: f64,
    /// Which force is fed forward.
    pub feedforward: ForceFeedforward,
    /// The disturbance estimate f_hat_per (N).
    pub disturbance_estimate: f64,
}

impl MassSpringForceControl {
    /// A law with the measured or desired feedforward and no disturbance estimate.
    pub fn new(
        mass: f64,
        stiffness: f64,
        kp: f64,
        kv: f64,
        feedforward: ForceFeedforward,
    ) -> Result<Self, ControlError> {
        check_positive("mass", mass, false)?;
        check_positive("stiffness", stiffness, false)?;
        check_positive("kp", kp, true)?;
        check_positive("kv", kv, true)?;
        Ok(Self { mass, stiffness, kp, kv, feedforward, disturbance_estimate: 0.0 })
    }

    /// The same law with a disturbance estimate f_hat_per.
    pub fn with_disturbance_estimate(mut self, f_per: f64) -> Self {
        self.disturbance_estimate = f_per;
        self
    }

    /// The actuator force f [5.38] from the reference and the measured force and its rate.
    pub fn force(&self, reference: &ForceReference, measured: f64, measured_rate: f64) -> f64 {
        let e = reference.force - measured;
        let e_dot = reference.rate - measured_rate;
        let f_hat = match self.feedforward {
            ForceFeedforward::Measured => measured,
            ForceFeedforward::Desired => reference.force,
        };
        // [5.38]
        self.mass / self.stiffness * (reference.acceleration + self.kv * e_dot + self.kp * e)
            + f_hat
            + self.disturbance_estimate
    }

    /// The steady-state force error the closed loop reaches under a constant disturbance
    /// `f_per` when the true stiffness is the assumed one (section B.10's four cases):
    /// measured feedforward `(f_per - f_hat_per) / (m k_e^-1 k_pf)`, desired feedforward
    /// `(f_per - f_hat_per) / (1 + m k_e^-1 k_pf)`.
    pub fn steady_state_error(&self, f_per: f64) -> f64 {
        let a = self.mass / self.stiffness * self.kp;
        let d = f_per - self.disturbance_estimate;
        match self.feedforward {
            ForceFeedforward::Measured => d / a,
            ForceFeedforward::Desired => d / (1.0 + a),
        }
    }
}

/// The outer force loop (CLF) of external hybrid control (section B.13):
/// `Delta X_d = (I - S) (K_P E_f + K_I int E_f)`, a position correction per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLoop {
    /// Proportional compliance K_P per axis (m/N, rad/(N m)).
    pub kp: Vector6<f64>,
    /// Integral gain K_I per axis (m/(N s)); zero for a P-only CLF.
    pub ki: Vector6<f64>,
    /// 1 on force-controlled axes (`I - S`), 0 on position-controlled ones.
    pub force_axes: Vector6<f64>,
    /// Bound on each component of the correction (m, rad); the integrator stops growing there.
    pub limit: f64,
    integral: Vector6<f64>,
    frozen: bool,
}

impl ForceLoop {
    /// A PI loop on the axes where `force_axes` is 1.
    pub fn new(
        kp: Vector6<f64>,
        ki: Vector6<f64>,
        force_axes: Vector6<f64>,
        limit: f64,
    ) -> Result<Self, ControlError> {
        for (name, v) in [("kp", &kp), ("ki", &ki)] {
            for &x in v.iter() {
                check_positive(name, x, true)?;
            }
        }
        for &x in force_axes.iter() {
            if x != 0.0 && x != 1.0 {
                return Err(ControlError::Parameter {
                    name: "force_axes",
                    value: x,
                    problem: "selection entries must be 0 or 1",
                });
            }
        }
        check_positive("limit", limit, false)?;
        Ok(Self { kp, ki, force_axes, limit, integral: Vector6::zeros(), frozen: false })
    }

    /// One period `dt`: the correction `Delta X_d` from the force error `F_exd - F_ex`. While
    /// `in_contact` is false the integrator is frozen (it neither grows nor is reset).
    pub fn update(&mut self, error: &Vector6<f64>, in_contact: bool, dt: f64) -> Vector6<f64> {
        self.frozen = !in_contact;
        let mut out = Vector6::zeros();
        for i in 0..6 {
            if self.force_axes[i] == 0.0 {
                continue;
            }
            let p = self.kp[i] * error[i];
            if in_contact && self.ki[i] != 0.0 {
                let next = self.integral[i] + self.ki[i] * error[i] * dt;
                // conditional integration: stop at the output limit (anti-windup)
                if (p + next).abs() <= self.limit || next.abs() < self.integral[i].abs() {
                    self.integral[i] = next;
                }
            }
            out[i] = (p + self.integral[i]).clamp(-self.limit, self.limit);
        }
        out
    }

    /// The integral state.
    pub fn integral(&self) -> &Vector6<f64> {
        &self.integral
    }

    /// Whether the last update had the integrator frozen (no contact).
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Clears the integrator.
    pub fn reset(&mut self) {
        self.integral = Vector6::zeros();
    }
}
