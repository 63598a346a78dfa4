//! Sliding-mode control (sections B.6-B.7).
//!
//! First order [5.18]-[5.29]: surfaces `s = edot + Lambda e` [5.18], `e = q_d - q`; the law
//! `tau = M_hat (qdd_d + Lambda edot) + H_hat + M_hat [(phi_i |e_i| + sigma_i |edot_i| + kappa_i)
//! sign(s_i)]_i` (the digest's corrected final law), with `sign` replaced by `sat(s / Phi)` in a
//! boundary layer Phi [SLO 91]. Gain rule (from the sliding condition [5.20] under the bound
//! [5.28] `|F_i| <= alpha_i |e_i| + beta_i |edot_i| + gamma_i`): `phi >= alpha`, `sigma >= beta`,
//! `kappa >= gamma + eta`, which gives `s sdot <= -eta |s|` and a reaching time
//! `<= |s(0)| / eta`.
//!
//! Second order, twisting [LEV 93]: the same surface and equivalent control, the switching part
//! replaced by `U_i u_i` with `u` driven by `udot = -u` if `|u| > 1`, else
//! `udot = V_m sign(s)` if `s sdot <= 0`, `V_M sign(s)` if `s sdot > 0` (signs written for this
//! surface, where `sdot = F - U u`), `sdot` estimated by a finite difference.

use kinesight_robot::{DynamicsData, DynamicsOptions, Robot};
use nalgebra::DVector;

use crate::ControlError;
use crate::error::{check_positive, check_vec};
pub use crate::joint::JointReference;
use crate::linalg::{sat, sign};

/// Per-joint gains of the first-order sliding-mode law.
#[derive(Debug, Clone, PartialEq)]
pub struct SlidingGains {
    /// lambda_i > 0: surface slopes [5.18] (corner frequency lambda / 2 pi).
    pub lambda: DVector<f64>,
    /// phi_i >= 0: switching gain on |e_i|.
    pub phi: DVector<f64>,
    /// sigma_i >= 0: switching gain on |edot_i|.
    pub sigma: DVector<f64>,
    /// kappa_i > 0: constant switching gain.
    pub kappa: DVector<f64>,
    /// Boundary-layer widths Phi_i (0: the discontinuous sign).
    pub boundary: DVector<f64>,
}

impl SlidingGains {
    /// The gain rule from the uncertainty bound [5.28] (alpha, beta, gamma per joint) and the
    /// reaching rate eta > 0: `phi = alpha`, `sigma = beta`, `kappa = gamma + eta`.
    pub fn from_bounds(
        lambda: &[f64],
        alpha: &[f64],
        beta: &[f64],
        gamma: &[f64],
        eta: f64,
        boundary: &[f64],
    ) -> Result<Self, ControlError> {
        let n = lambda.len();
        for (what, v) in
            [("alpha", alpha), ("beta", beta), ("gamma", gamma), ("boundary", boundary)]
        {
            check_vec(what, n, v)?;
            for &x in v {
                check_positive(what, x, true)?;
            }
        }
        for &l in lambda {
            check_positive("lambda", l, false)?;
        }
        check_positive("eta", eta, false)?;
        Ok(Self {
            lambda: DVector::from_column_slice(lambda),
            phi: DVector::from_column_slice(alpha),
            sigma: DVector::from_column_slice(beta),
            kappa: DVector::from_iterator(n, gamma.iter().map(|g| g + eta)),
            boundary: DVector::from_column_slice(boundary),
        })
    }
}

/// The first-order sliding-mode controller with its workspace.
#[derive(Debug, Clone)]
pub struct SlidingMode {
    /// The gains.
    pub gains: SlidingGains,
    /// Which terms H_hat includes.
    pub options: DynamicsOptions,
    data: DynamicsData,
    surface: DVector<f64>,
    accel: DVector<f64>,
    tau: DVector<f64>,
}

impl SlidingMode {
    /// A controller for `robot`.
    pub fn new(
        robot: &Robot,
        gains: SlidingGains,
        options: DynamicsOptions,
    ) -> Result<Self, ControlError> {
        let n = robot.dof();
        crate::error::check_len("sliding gains", n, gains.lambda.len())?;
        Ok(Self {
            gains,
            options,
            data: robot.dynamics_data(),
            surface: DVector::zeros(n),
            accel: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// The torques at (q, qd) towards `reference`, with `model` the estimated model.
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
    ) -> Result<&DVector<f64>, ControlError> {
        let n = self.tau.len();
        check_vec("q_d", n, reference.q)?;
        check_vec("qd_d", n, reference.qd)?;
        check_vec("qdd_d", n, reference.qdd)?;
        check_vec("q", n, q)?;
        check_vec("qd", n, qd)?;
        let g = &self.gains;
        for i in 0..n {
            let e = reference.q[i] - q[i];
            let e_dot = reference.qd[i] - qd[i];
            let s = e_dot + g.lambda[i] * e; // [5.18]
            self.surface[i] = s;
            let switch = if g.boundary[i] > 0.0 { sat(s / g.boundary[i]) } else { sign(s) };
            // [5.29] inside the equivalent control [5.24]
            let dv = (g.phi[i] * e.abs() + g.sigma[i] * e_dot.abs() + g.kappa[i]) * switch;
            self.accel[i] = reference.qdd[i] + g.lambda[i] * e_dot + dv;
        }
        // M_hat a + H_hat, by the inverse dynamic model of the estimate.
        let tau = model.inverse_dynamics(
            q,
            qd,
            self.accel.as_slice(),
            None,
            self.options,
            &mut self.data,
        )?;
        self.tau.copy_from(tau);
        Ok(&self.tau)
    }

    /// The surfaces s of the last call.
    pub fn surface(&self) -> &DVector<f64> {
        &self.surface
    }
}

/// The twisting (second-order sliding-mode) controller.
#[derive(Debug, Clone)]
pub struct Twisting {
    /// Surface slopes lambda_i.
    pub lambda: DVector<f64>,
    /// Switching amplitudes U_i (joint accelerations, rad/s^2).
    pub amplitude: DVector<f64>,
    /// V_m (while `s sdot <= 0`).
    pub v_min: f64,
    /// V_M > V_m (while `s sdot > 0`).
    pub v_max: f64,
    /// Which terms H_hat includes.
    pub options: DynamicsOptions,
    data: DynamicsData,
    u: DVector<f64>,
    surface: DVector<f64>,
    started: bool,
    accel: DVector<f64>,
    tau: DVector<f64>,
}

impl Twisting {
    /// A controller for `robot`; requires `v_max > v_min > 0`.
    pub fn new(
        robot: &Robot,
        lambda: &[f64],
        amplitude: &[f64],
        v_min: f64,
        v_max: f64,
        options: DynamicsOptions,
    ) -> Result<Self, ControlError> {
        let n = robot.dof();
        check_vec("lambda", n, lambda)?;
        check_vec("amplitude", n, amplitude)?;
        check_positive("v_min", v_min, false)?;
        if !(v_max > v_min) {
            return Err(ControlError::Parameter {
                name: "v_max",
                value: v_max,
                problem: "twisting needs V_M > V_m",
            });
        }
        Ok(Self {
            lambda: DVector::from_column_slice(lambda),
            amplitude: DVector::from_column_slice(amplitude),
            v_min,
            v_max,
            options,
            data: robot.dynamics_data(),
            u: DVector::zeros(n),
            surface: DVector::zeros(n),
            started: false,
            accel: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// One period `dt`.
    pub fn torque(
        &mut self,
        model: &Robot,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        let n = self.tau.len();
        check_vec("q_d", n, reference.q)?;
        check_vec("qd_d", n, reference.qd)?;
        check_vec("qdd_d", n, reference.qdd)?;
        check_vec("q", n, q)?;
        check_vec("qd", n, qd)?;
        check_positive("dt", dt, false)?;
        let first = !self.started;
        self.started = true;
        for i in 0..n {
            let e = reference.q[i] - q[i];
            let e_dot = reference.qd[i] - qd[i];
            let s = e_dot + self.lambda[i] * e;
            let s_prev = self.surface[i];
            let s_dot = if first { 0.0 } else { (s - s_prev) / dt };
            self.surface[i] = s;
            let u = self.u[i];
            let u_dot = if u.abs() > 1.0 {
                -u
            } else if s * s_dot <= 0.0 {
                self.v_min * sign(s)
            } else {
                self.v_max * sign(s)
            };
            self.u[i] = u + u_dot * dt;
            self.accel[i] =
                reference.qdd[i] + self.lambda[i] * e_dot + self.amplitude[i] * self.u[i];
        }
        let tau = model.inverse_dynamics(
            q,
            qd,
            self.accel.as_slice(),
            None,
            self.options,
            &mut self.data,
        )?;
        self.tau.copy_from(tau);
        Ok(&self.tau)
    }

    /// The surfaces of the last call.
    pub fn surface(&self) -> &DVector<f64> {
        &self.surface
    }

    /// The internal controls u (|u| <= 1 once settled).
    pub fn control(&self) -> &DVector<f64> {
        &self.u
    }

    /// Starts over: the internal controls and the surfaces' history cleared.
    pub fn reset(&mut self) {
        self.u.fill(0.0);
        self.surface.fill(0.0);
        self.started = false;
    }
}
