//! Decentralized control (section B.5): one PID per joint [5.17],
//! `tau_i = K_Pi e_i + K_Vi edot_i + K_Ii int e_i dt`, each joint modelled as
//! `tau_i = j_i qdd_i + f_vi qd_i + tau_ext,i` [5.16].
//!
//! With q_d constant the closed loop of one joint has the characteristic polynomial
//! `j s^3 + (f_v + K_V) s^2 + K_P s + K_I`; Routh's criterion: every coefficient > 0 and
//! `(f_v + K_V) K_P > j K_I` ([`routh_stable`]). A triple pole at `-omega` gives
//! `K_P = 3 j omega^2`, `K_I = j omega^3`, `K_V = 3 j omega - f_v` ([`triple_pole_gains`]).
//!
//! Anti-windup: conditional integration (the integrator holds while the output is saturated
//! and the error would drive it further) plus a bound on the integral term.

use nalgebra::DVector;

use crate::ControlError;
use crate::error::{check_positive, check_vec};

/// Routh's criterion for `j s^3 + (f_v + K_V) s^2 + K_P s + K_I`.
pub fn routh_stable(j: f64, fv: f64, kp: f64, kv: f64, ki: f64) -> bool {
    let (a3, a2, a1, a0) = (j, fv + kv, kp, ki);
    a3 > 0.0 && a2 > 0.0 && a1 > 0.0 && a0 > 0.0 && a2 * a1 > a3 * a0
}

/// The largest stable integral gain: `K_I < (f_v + K_V) K_P / j`.
pub fn routh_integral_limit(j: f64, fv: f64, kp: f64, kv: f64) -> f64 {
    (fv + kv) * kp / j
}

/// `(K_P, K_V, K_I)` placing the three closed-loop poles at `-omega` ([EXT] Khalil-Dombre).
pub fn triple_pole_gains(j: f64, fv: f64, omega: f64) -> Result<(f64, f64, f64), ControlError> {
    check_positive("j", j, false)?;
    check_positive("fv", fv, true)?;
    check_positive("omega", omega, false)?;
    let kv = 3.0 * j * omega - fv;
    if kv < 0.0 {
        return Err(ControlError::Parameter {
            name: "omega",
            value: omega,
            problem: "too slow for the joint's friction: K_V = 3 j omega - f_v would be < 0",
        });
    }
    Ok((3.0 * j * omega * omega, kv, j * omega.powi(3)))
}

/// A PID per joint [5.17] with torque saturation and anti-windup.
#[derive(Debug, Clone)]
pub struct DecentralizedPid {
    kp: DVector<f64>,
    kv: DVector<f64>,
    ki: DVector<f64>,
    torque_limit: DVector<f64>,
    integral_limit: DVector<f64>,
    integral: DVector<f64>,
    tau: DVector<f64>,
    /// Anti-windup on (default) or off (the plain integrator, for comparison).
    pub anti_windup: bool,
}

impl DecentralizedPid {
    /// Gains per joint (all >= 0), no saturation.
    pub fn new(kp: &[f64], kv: &[f64], ki: &[f64]) -> Result<Self, ControlError> {
        let n = kp.len();
        check_vec("kv", n, kv)?;
        check_vec("ki", n, ki)?;
        for (name, v) in [("kp", kp), ("kv", kv), ("ki", ki)] {
            for &x in v {
                check_positive(name, x, true)?;
            }
        }
        Ok(Self {
            kp: DVector::from_column_slice(kp),
            kv: DVector::from_column_slice(kv),
            ki: DVector::from_column_slice(ki),
            torque_limit: DVector::from_element(n, f64::INFINITY),
            integral_limit: DVector::from_element(n, f64::INFINITY),
            integral: DVector::zeros(n),
            tau: DVector::zeros(n),
            anti_windup: true,
        })
    }

    /// The same controller with symmetric torque limits `|tau_i| <= limit_i`.
    pub fn with_torque_limits(mut self, limits: &[f64]) -> Result<Self, ControlError> {
        check_vec("torque limits", self.dof(), limits)?;
        for &x in limits {
            check_positive("torque limit", x, false)?;
        }
        self.torque_limit.copy_from_slice(limits);
        Ok(self)
    }

    /// The same controller with bounds on each integral term `|K_I int e|`.
    pub fn with_integral_limits(mut self, limits: &[f64]) -> Result<Self, ControlError> {
        check_vec("integral limits", self.dof(), limits)?;
        for &x in limits {
            check_positive("integral limit", x, true)?;
        }
        self.integral_limit.copy_from_slice(limits);
        Ok(self)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.kp.len()
    }

    /// One period `dt`: the torques [5.17] (saturated), `e = q_d - q`, `edot = qd_d - qd`.
    pub fn torque(
        &mut self,
        q_desired: &[f64],
        qd_desired: &[f64],
        q: &[f64],
        qd: &[f64],
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        let n = self.dof();
        check_vec("q_desired", n, q_desired)?;
        check_vec("qd_desired", n, qd_desired)?;
        check_vec("q", n, q)?;
        check_vec("qd", n, qd)?;
        check_positive("dt", dt, false)?;
        for i in 0..n {
            let e = q_desired[i] - q[i];
            let e_dot = qd_desired[i] - qd[i];
            let pd = self.kp[i] * e + self.kv[i] * e_dot;
            let limit = self.torque_limit[i];
            // [5.17]
            let candidate = self.integral[i] + self.ki[i] * e * dt;
            if self.anti_windup {
                let unsaturated = pd + candidate;
                let pushing_out = unsaturated.abs() > limit && unsaturated.signum() == e.signum();
                if !pushing_out {
                    let bound = self.integral_limit[i];
                    self.integral[i] = candidate.clamp(-bound, bound);
                }
            } else {
                self.integral[i] = candidate;
            }
            self.tau[i] = (pd + self.integral[i]).clamp(-limit, limit);
        }
        Ok(&self.tau)
    }

    /// The integral terms `K_I int e`.
    pub fn integral(&self) -> &DVector<f64> {
        &self.integral
    }

    /// Clears the integrators.
    pub fn reset(&mut self) {
        self.integral.fill(0.0);
    }
}
