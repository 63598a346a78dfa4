//! Adaptive computed torque, Craig-Hsu-Sastry [CRA 87] (section B.8).
//!
//! The law is computed torque [5.12] on the current estimate P_hat,
//! `tau = M_hat (qdd_d + K_v edot + K_p e) + H_hat`, whose closed loop is
//! `edd + K_v edot + K_p e = M_hat^-1 Phi P_tilde` ([5.30] with the digest's M_hat^-1 fix,
//! `Phi(q, qd, qdd)` the regressor [5.31] of `kinesight-robot`, linear in the standard
//! parameters). The update is `dP_hat/dt = Q Phi^T M_hat^-1 e1`, `e1 = edot + psi e`; asymptotic
//! stability asks `(s + psi) / (s^2 + k_v s + k_p)` strictly positive real: `0 < psi < k_v`.
//!
//! Parameter projection keeps M_hat positive definite: each parameter is clamped into
//! `[lower, upper]` (by default the mass and the diagonal inertia terms at >= 0 and the rotor
//! inertia Ia at >= a positive floor, which with the link inertias' contribution keeps
//! `M_hat >= diag(Ia_min) > 0`), and an update whose M_hat fails its Cholesky factorisation is
//! refused (the previous estimate is kept).

use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsData, DynamicsOptions, LinkInertia, Robot};
use nalgebra::{DMatrix, DVector};

use crate::ControlError;
use crate::error::{check_positive, check_vec};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};

/// The Craig-Hsu-Sastry adaptive controller: its estimate, gains and workspace.
#[derive(Debug, Clone)]
pub struct AdaptiveComputedTorque {
    estimate: Robot,
    layout: RegressorLayout,
    options: DynamicsOptions,
    kp: DVector<f64>,
    kv: DVector<f64>,
    psi: DVector<f64>,
    gain: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    parameters: DVector<f64>,
    previous: DVector<f64>,
    regressor: DMatrix<f64>,
    data: DynamicsData,
    factor: DMatrix<f64>,
    e1: DVector<f64>,
    accel: DVector<f64>,
    tau: DVector<f64>,
    refused: u64,
}

impl AdaptiveComputedTorque {
    /// A controller starting from the model `initial` (its parameters are P_hat(0)), with
    /// joint gains `kp`, `kv`, filter `psi` (SPR: `0 < psi < kv`), and adaptation gains `gain`
    /// (one per regressor column, >= 0). `rotor_floor` > 0 is the smallest Ia allowed.
    pub fn new(
        initial: &Robot,
        layout: RegressorLayout,
        kp: &[f64],
        kv: &[f64],
        psi: &[f64],
        gain: &[f64],
        rotor_floor: f64,
    ) -> Result<Self, ControlError> {
        let n = initial.dof();
        let p = n * layout.per_joint();
        check_vec("kp", n, kp)?;
        check_vec("kv", n, kv)?;
        check_vec("psi", n, psi)?;
        check_vec("gain", p, gain)?;
        for i in 0..n {
            check_positive("kp", kp[i], false)?;
            if !(psi[i] > 0.0 && psi[i] < kv[i]) {
                return Err(ControlError::Parameter {
                    name: "psi",
                    value: psi[i],
                    problem: "strict positive realness needs 0 < psi < kv",
                });
            }
        }
        for &g in gain {
            check_positive("gain", g, true)?;
        }
        if layout.rotor_inertia {
            check_positive("rotor_floor", rotor_floor, false)?;
        }
        let parameters = DVector::from_vec(layout.parameters(initial));
        let per = layout.per_joint();
        let mut lower = DVector::from_element(p, f64::NEG_INFINITY);
        let upper = DVector::from_element(p, f64::INFINITY);
        for j in 0..n {
            let base = j * per;
            for k in [0, 3, 5, 9] {
                lower[base + k] = 0.0; // XX, YY, ZZ, M
            }
            if layout.rotor_inertia {
                lower[base + 10] = rotor_floor;
            }
            if layout.friction {
                let f = base + 10 + usize::from(layout.rotor_inertia);
                lower[f] = 0.0;
                lower[f + 1] = 0.0;
            }
        }
        let options = DynamicsOptions {
            gravity: true,
            friction: layout.friction || layout.offset,
            rotor_inertia: layout.rotor_inertia,
        };
        let mut me = Self {
            estimate: initial.clone(),
            layout,
            options,
            kp: DVector::from_column_slice(kp),
            kv: DVector::from_column_slice(kv),
            psi: DVector::from_column_slice(psi),
            gain: DVector::from_column_slice(gain),
            lower,
            upper,
            previous: parameters.clone(),
            parameters,
            regressor: initial.regressor_matrix(layout),
            data: initial.dynamics_data(),
            factor: DMatrix::zeros(n, n),
            e1: DVector::zeros(n),
            accel: DVector::zeros(n),
            tau: DVector::zeros(n),
            refused: 0,
        };
        me.project();
        me.write_estimate();
        Ok(me)
    }

    /// The same controller with explicit parameter bounds (one per regressor column).
    pub fn with_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, ControlError> {
        let p = self.parameters.len();
        crate::error::check_len("lower", p, lower.len())?;
        crate::error::check_len("upper", p, upper.len())?;
        for i in 0..p {
            if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
                return Err(ControlError::Parameter {
                    name: "lower/upper",
                    value: lower[i],
                    problem: "bounds must satisfy lower <= upper",
                });
            }
        }
        self.lower.copy_from_slice(lower);
        self.upper.copy_from_slice(upper);
        self.project();
        self.write_estimate();
        Ok(self)
    }

    fn project(&mut self) {
        for i in 0..self.parameters.len() {
            self.parameters[i] = self.parameters[i].clamp(self.lower[i], self.upper[i]);
        }
    }

    /// Copies P_hat into the estimated robot.
    fn write_estimate(&mut self) {
        let per = self.layout.per_joint();
        let layout = self.layout;
        for (j, joint) in self.estimate.joints_mut().iter_mut().enumerate() {
            let p = &self.parameters.as_slice()[j * per..(j + 1) * per];
            let mut k = [0.0; 10];
            k.copy_from_slice(&p[..10]);
            joint.inertia = LinkInertia::from_array(&k);
            let mut c = 10;
            if layout.rotor_inertia {
                joint.drive.ia = p[c];
                c += 1;
            }
            if layout.friction {
                joint.drive.coulomb_positive = p[c];
                joint.drive.coulomb_negative = -p[c];
                joint.drive.viscous = p[c + 1];
                c += 2;
            }
            if layout.offset {
                joint.drive.offset = p[c];
            }
        }
    }

    /// Factors M_hat(q) into `self.factor`; false if it is not positive definite.
    fn factor_inertia(&mut self, q: &[f64]) -> Result<bool, ControlError> {
        let m = self.estimate.inertia_matrix(q, self.options, &mut self.data)?;
        self.factor.copy_from(m);
        Ok(cholesky_in_place(&mut self.factor))
    }

    /// One period `dt`: the torque on the current estimate, then the adaptation step with the
    /// measured joint acceleration `qdd` (the regressor needs it).
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        let n = self.tau.len();
        for (what, v) in
            [("q", q), ("qd", qd), ("qdd", qdd), ("q_d", q_d), ("qd_d", qd_d), ("qdd_d", qdd_d)]
        {
            check_vec(what, n, v)?;
        }
        check_positive("dt", dt, false)?;
        // Adaptation: dP_hat/dt = Q Phi^T M_hat^-1 e1.
        if !self.factor_inertia(q)? {
            return Err(ControlError::Singular("the estimated inertia matrix M_hat"));
        }
        for i in 0..n {
            let e = q_d[i] - q[i];
            self.e1[i] = (qd_d[i] - qd[i]) + self.psi[i] * e;
        }
        cholesky_solve_in_place(&self.factor, &mut self.e1);
        self.estimate.regressor(q, qd, qdd, self.layout, &mut self.data, &mut self.regressor)?;
        self.previous.copy_from(&self.parameters);
        for c in 0..self.parameters.len() {
            if self.gain[c] != 0.0 {
                let phi_z = self.regressor.column(c).dot(&self.e1);
                self.parameters[c] += dt * self.gain[c] * phi_z;
            }
        }
        self.project();
        self.write_estimate();
        if !self.factor_inertia(q)? {
            self.parameters.copy_from(&self.previous);
            self.write_estimate();
            self.refused += 1;
        }
        // [5.12] on the estimate: M_hat (qdd_d + K_v edot + K_p e) + H_hat.
        for i in 0..n {
            self.accel[i] =
                qdd_d[i] + self.kv[i] * (qd_d[i] - qd[i]) + self.kp[i] * (q_d[i] - q[i]);
        }
        let tau = self.estimate.inverse_dynamics(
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

    /// The current estimate P_hat (standard parameters in the layout's order).
    pub fn parameters(&self) -> &DVector<f64> {
        &self.parameters
    }

    /// The current estimated robot.
    pub fn estimate(&self) -> &Robot {
        &self.estimate
    }

    /// How many updates were refused because M_hat lost positive definiteness.
    pub fn refused_updates(&self) -> u64 {
        self.refused
    }
}
