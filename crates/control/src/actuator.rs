//! The actuator layer (section B.2, [5.2]-[5.8]): rotor inertia, motor friction, a (possibly
//! coupled) transmission, a current amplifier and saturation.
//!
//! * Motor [5.2]: `tau_m = J_m qdd_m + f_m qd_m + C_m`.
//! * Transmission [5.3]: `qd_m = N qd`; [5.4] with the power-balance fix `C_m = N^-T tau`.
//! * Motor-side model [5.5]: `tau_m = M' qdd + H'`, `M' = J_m N + N^-T M`,
//!   `H' = f_m N qd + N^-T H`.
//! * Electrical [5.6]-[5.8]: `U_m = r_m I_m + L_m dI_m/dt + E_m`, `E_m = K_e qd_m`,
//!   `tau_m = K_c I_m`; a current amplifier makes `I_m = U_ev / K_v`, so the controller's number
//!   maps to a torque proportionally.

use nalgebra::{DMatrix, DVector};

use crate::ControlError;
use crate::error::{check_positive, check_vec};

/// The motors, gears and amplifiers of n joints.
#[derive(Debug, Clone)]
pub struct Actuators {
    /// N (n x n): `qd_m = N qd`.
    pub gear: DMatrix<f64>,
    gear_inverse_transpose: DMatrix<f64>,
    /// J_m (rotor inertias, kg m^2).
    pub rotor_inertia: DVector<f64>,
    /// f_m (motor viscous friction, N m s/rad).
    pub motor_friction: DVector<f64>,
    /// K_c (torque constants, N m/A).
    pub torque_constant: DVector<f64>,
    /// K_v (amplifier gains, V/A: `U_ev = K_v I_m`).
    pub amplifier_gain: DVector<f64>,
    /// Current limits |I_m| <= I_max (A).
    pub current_limit: DVector<f64>,
    /// r_m (ohm), L_m (H), K_e (V s/rad).
    pub electrical: (DVector<f64>, DVector<f64>, DVector<f64>),
    scratch: DVector<f64>,
    scratch2: DVector<f64>,
}

impl Actuators {
    /// Diagonal gears `N = diag(ratios)` (ratios non-zero) and the motor constants.
    pub fn diagonal(
        ratios: &[f64],
        rotor_inertia: &[f64],
        motor_friction: &[f64],
        torque_constant: &[f64],
        current_limit: &[f64],
    ) -> Result<Self, ControlError> {
        let n = ratios.len();
        let mut gear = DMatrix::zeros(n, n);
        for (i, &r) in ratios.iter().enumerate() {
            gear[(i, i)] = r;
        }
        Self::coupled(gear, rotor_inertia, motor_friction, torque_constant, current_limit)
    }

    /// A coupled transmission N (e.g. the Puma's wrist).
    pub fn coupled(
        gear: DMatrix<f64>,
        rotor_inertia: &[f64],
        motor_friction: &[f64],
        torque_constant: &[f64],
        current_limit: &[f64],
    ) -> Result<Self, ControlError> {
        let n = gear.nrows();
        crate::error::check_len("gear columns", n, gear.ncols())?;
        crate::error::check_finite("gear", gear.iter())?;
        for (what, v) in [
            ("rotor_inertia", rotor_inertia),
            ("motor_friction", motor_friction),
            ("torque_constant", torque_constant),
            ("current_limit", current_limit),
        ] {
            check_vec(what, n, v)?;
        }
        for i in 0..n {
            check_positive("rotor_inertia", rotor_inertia[i], true)?;
            check_positive("motor_friction", motor_friction[i], true)?;
            check_positive("torque_constant", torque_constant[i], false)?;
            check_positive("current_limit", current_limit[i], false)?;
        }
        let inverse = gear.clone().try_inverse().ok_or(ControlError::Singular("gear matrix N"))?;
        Ok(Self {
            gear_inverse_transpose: inverse.transpose(),
            gear,
            rotor_inertia: DVector::from_column_slice(rotor_inertia),
            motor_friction: DVector::from_column_slice(motor_friction),
            torque_constant: DVector::from_column_slice(torque_constant),
            amplifier_gain: DVector::from_element(n, 1.0),
            current_limit: DVector::from_column_slice(current_limit),
            electrical: (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)),
            scratch: DVector::zeros(n),
            scratch2: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.gear.nrows()
    }

    /// Motor velocities `qd_m = N qd` [5.3].
    pub fn motor_velocity(&self, qd: &DVector<f64>, out: &mut DVector<f64>) {
        out.gemv(1.0, &self.gear, qd, 0.0);
    }

    /// The joint torque delivered by motor torques `tau_m` at joint motion (qd, qdd):
    /// `tau = N^T (tau_m - J_m N qdd - f_m N qd)` ([5.2] with [5.4] fixed).
    pub fn joint_torque(
        &mut self,
        tau_m: &DVector<f64>,
        qd: &DVector<f64>,
        qdd: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        self.scratch.gemv(1.0, &self.gear, qdd, 0.0);
        self.scratch2.gemv(1.0, &self.gear, qd, 0.0);
        for i in 0..self.dof() {
            self.scratch[i] = tau_m[i]
                - self.rotor_inertia[i] * self.scratch[i]
                - self.motor_friction[i] * self.scratch2[i];
        }
        out.gemv_tr(1.0, &self.gear, &self.scratch, 0.0);
    }

    /// The motor torques that deliver joint torque `tau` at (qd, qdd):
    /// `tau_m = J_m N qdd + f_m N qd + N^-T tau` ([5.5] when tau = M qdd + H).
    pub fn motor_torque(
        &mut self,
        tau: &DVector<f64>,
        qd: &DVector<f64>,
        qdd: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        self.scratch.gemv(1.0, &self.gear, qdd, 0.0);
        self.scratch2.gemv(1.0, &self.gear, qd, 0.0);
        out.gemv(1.0, &self.gear_inverse_transpose, tau, 0.0);
        for i in 0..self.dof() {
            *out.index_mut(i) +=
                self.rotor_inertia[i] * self.scratch[i] + self.motor_friction[i] * self.scratch2[i];
        }
    }

    /// The motor-side inertia `M' = J_m N + N^-T M` [5.5].
    pub fn motor_side_inertia(&self, m: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        out.gemm(1.0, &self.gear_inverse_transpose, m, 0.0);
        for i in 0..self.dof() {
            for j in 0..self.dof() {
                out[(i, j)] += self.rotor_inertia[i] * self.gear[(i, j)];
            }
        }
    }

    /// Current commands for motor torques `tau_m` [5.8], saturated at the current limits;
    /// `tau_m` is overwritten with the torque actually produced. Returns whether any saturated.
    pub fn currents(&self, tau_m: &mut DVector<f64>, current: &mut DVector<f64>) -> bool {
        let mut saturated = false;
        for i in 0..self.dof() {
            let want = tau_m[i] / self.torque_constant[i];
            let limit = self.current_limit[i];
            let got = want.clamp(-limit, limit);
            saturated |= got != want;
            current[i] = got;
            tau_m[i] = self.torque_constant[i] * got;
        }
        saturated
    }

    /// The amplifier input for a current: `U_ev = K_v I_m`.
    pub fn amplifier_input(&self, current: &DVector<f64>, out: &mut DVector<f64>) {
        for i in 0..self.dof() {
            out[i] = self.amplifier_gain[i] * current[i];
        }
    }

    /// Motor voltages `U_m = r_m I_m + L_m dI_m/dt + K_e qd_m` [5.6]-[5.7].
    pub fn voltage(
        &self,
        current: &DVector<f64>,
        current_rate: &DVector<f64>,
        motor_velocity: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        let (r, l, ke) = &self.electrical;
        for i in 0..self.dof() {
            out[i] = r[i] * current[i] + l[i] * current_rate[i] + ke[i] * motor_velocity[i];
        }
    }
}
