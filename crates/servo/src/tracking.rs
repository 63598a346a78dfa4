//! Target tracking: estimates of the target-motion term `de/dt` for the feed-forward of
//! [6.64] ([`crate::ServoTask::add_feedforward`]): an integrator [6.101] and a Kalman filter on
//! the finite-difference estimate [6.102].

use nalgebra::{DMatrix, DVector};

use crate::error::ServoError;

/// The integrator of [6.101]: `I_{k+1} = I_k + mu e_k`, `I_0 = 0`, used as the estimate of
/// `de/dt`. Removes the tracking error for a target moving at constant velocity.
#[derive(Debug, Clone)]
pub struct IntegralEstimator {
    mu: f64,
    integral: DVector<f64>,
}

impl IntegralEstimator {
    /// An integrator for a task of dimension `dim` with gain `mu` (> 0; the loop is stable for
    /// `mu < lambda` with the usual gains).
    pub fn new(dim: usize, mu: f64) -> Result<Self, ServoError> {
        if !(mu >= 0.0 && mu.is_finite()) {
            return Err(ServoError::InvalidParameter {
                name: "integrator gain mu",
                reason: format!("{mu} must be finite and >= 0"),
            });
        }
        Ok(Self { mu, integral: DVector::zeros(dim) })
    }

    /// The current estimate `I_k`.
    pub fn estimate(&self) -> &DVector<f64> {
        &self.integral
    }

    /// `I_{k+1} = I_k + mu e_k` [6.101]; returns `I_{k+1}`.
    pub fn update(&mut self, error: &DVector<f64>) -> Result<&DVector<f64>, ServoError> {
        if error.len() != self.integral.len() {
            return Err(ServoError::Dimension {
                what: "integrator error",
                expected: self.integral.len(),
                got: error.len(),
            });
        }
        if error.iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "integrator error" });
        }
        self.integral.axpy(self.mu, error, 1.0);
        Ok(&self.integral)
    }

    /// Back to `I = 0`.
    pub fn reset(&mut self) {
        self.integral.fill(0.0);
    }
}

/// The estimate [6.102] `de/dt ^ = (e_k - e_{k-1}) / dt - J1 v_{k-1}` (the variation of the
/// error not explained by the command applied over the last period), smoothed per component
/// by a constant-velocity Kalman filter (state `(d, d')`, `F = [[1, dt], [0, 1]]`, `H = [1, 0]`,
/// white-acceleration process noise of intensity `q`, measurement variance `r`).
///
/// Per iteration: compute the law, [`update`](Self::update) with the new error, add the
/// estimate as feed-forward, then [`record_command`](Self::record_command) with the task
/// Jacobian and the command actually applied.
#[derive(Debug, Clone)]
pub struct KalmanVelocityEstimator {
    dt: f64,
    q: f64,
    r: f64,
    state: Vec<[f64; 2]>,
    cov: Vec<[[f64; 2]; 2]>,
    prev_error: DVector<f64>,
    explained: DVector<f64>,
    estimate: DVector<f64>,
    have_prev: bool,
}

impl KalmanVelocityEstimator {
    /// A filter for a task of dimension `dim`, sampling period `dt`, process noise intensity `q`
    /// and measurement variance `r`.
    pub fn new(dim: usize, dt: f64, q: f64, r: f64) -> Result<Self, ServoError> {
        for (v, n) in
            [(dt, "Kalman dt"), (q, "Kalman process noise q"), (r, "Kalman measurement variance r")]
        {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ServoError::InvalidParameter {
                    name: n,
                    reason: format!("{v} must be finite and > 0"),
                });
            }
        }
        Ok(Self {
            dt,
            q,
            r,
            state: vec![[0.0; 2]; dim],
            cov: vec![[[1.0, 0.0], [0.0, 1.0]]; dim],
            prev_error: DVector::zeros(dim),
            explained: DVector::zeros(dim),
            estimate: DVector::zeros(dim),
            have_prev: false,
        })
    }

    /// Stores `J1 v`, the error variation the applied command `v` explains over the next
    /// period, and the current error.
    pub fn record_command(
        &mut self,
        error: &DVector<f64>,
        task_jacobian: &DMatrix<f64>,
        applied: &DVector<f64>,
    ) -> Result<(), ServoError> {
        let k = self.state.len();
        if task_jacobian.nrows() != k || task_jacobian.ncols() != applied.len() || error.len() != k
        {
            return Err(ServoError::Dimension {
                what: "Kalman estimator J1 v",
                expected: k,
                got: task_jacobian.nrows(),
            });
        }
        self.explained.gemv(1.0, task_jacobian, applied, 0.0);
        self.prev_error.copy_from(error);
        self.have_prev = true;
        Ok(())
    }

    /// Filters the new measurement [6.102] from `error` (the error at this iteration) and
    /// returns the estimate of `de/dt` (zero until a command was recorded).
    pub fn update(&mut self, error: &DVector<f64>) -> Result<&DVector<f64>, ServoError> {
        let k = self.state.len();
        if error.len() != k {
            return Err(ServoError::Dimension {
                what: "Kalman estimator error",
                expected: k,
                got: error.len(),
            });
        }
        if error.iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "Kalman estimator error" });
        }
        if !self.have_prev {
            return Ok(&self.estimate);
        }
        let dt = self.dt;
        let (q11, q12, q22) = (self.q * dt * dt * dt / 3.0, self.q * dt * dt / 2.0, self.q * dt);
        for i in 0..k {
            // [6.102]
            let z = (error[i] - self.prev_error[i]) / dt - self.explained[i];
            let [d, dd] = self.state[i];
            let p = self.cov[i];
            // predict
            let xp = [d + dt * dd, dd];
            let p00 = p[0][0] + dt * (p[1][0] + p[0][1]) + dt * dt * p[1][1] + q11;
            let p01 = p[0][1] + dt * p[1][1] + q12;
            let p11 = p[1][1] + q22;
            // update
            let s = p00 + self.r;
            let (k0, k1) = (p00 / s, p01 / s);
            let innov = z - xp[0];
            self.state[i] = [xp[0] + k0 * innov, xp[1] + k1 * innov];
            self.cov[i] =
                [[(1.0 - k0) * p00, (1.0 - k0) * p01], [(1.0 - k0) * p01, p11 - k1 * p01]];
            self.estimate[i] = self.state[i][0];
        }
        Ok(&self.estimate)
    }

    /// The last estimate of `de/dt`.
    pub fn estimate(&self) -> &DVector<f64> {
        &self.estimate
    }
}
