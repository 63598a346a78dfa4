//! Joint-space control (Dombre & Khalil, section 5.2.3): computed torque (nonlinear decoupling)
//! [5.9]-[5.12] on an *estimated* model, with an optional integral term and critical-damping
//! gains, PD + gravity compensation, and a joint-velocity command wrapper that turns the velocity
//! commands of a visual servo into computed-torque references and keeps tracking statistics.
//!
//! Every controller owns its workspace (a [`DynamicsData`] of its estimated model and the
//! vectors it writes), so one control step allocates nothing.

use kinesight_robot::{DynamicsData, DynamicsOptions, Robot, RobotError};
use nalgebra::DVector;

/// Everything that can go wrong in a joint-space controller.
#[derive(Debug, thiserror::Error)]
pub enum JointError {
    /// The estimated model could not be evaluated.
    #[error("estimated model: {0}")]
    Model(#[from] RobotError),
    /// An input vector of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which input (`q`, `reference.qd`, `gains.kp`, ...).
        what: &'static str,
        /// The number of joints.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or infinite input.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The first bad entry.
        index: usize,
    },
    /// A gain that is negative (or not finite).
    #[error("gain {what}[{index}] = {value} must be finite and >= 0")]
    BadGain {
        /// `kp`, `kv` or `ki`.
        what: &'static str,
        /// The joint.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A control period that is negative or not finite.
    #[error("control period dt = {0} must be finite and >= 0")]
    BadPeriod(f64),
    /// A law of the other modules behind [`JointController`] ([`crate::joint_laws`]) failed.
    #[error(transparent)]
    Law(#[from] crate::ControlError),
}

fn check_vector(what: &'static str, v: &[f64], n: usize) -> Result<(), JointError> {
    if v.len() != n {
        return Err(JointError::Length { what, expected: n, got: v.len() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(JointError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn check_period(dt: f64) -> Result<(), JointError> {
    if dt.is_finite() && dt >= 0.0 { Ok(()) } else { Err(JointError::BadPeriod(dt)) }
}

/// Diagonal gains of the outer loop [5.10] (plus the integral term of section 5.2.3):
/// `tau' = qdd_d + Kv edot + Kp e + Ki int(e)`, one entry per joint.
///
/// For [`ComputedTorque`] they are acceleration gains (1/s^2, 1/s, 1/s^3); for [`PdGravity`]
/// torque gains (N m / rad, N m s / rad).
#[derive(Debug, Clone, PartialEq)]
pub struct JointGains {
    /// Proportional gains Kp.
    pub kp: DVector<f64>,
    /// Derivative gains Kv.
    pub kv: DVector<f64>,
    /// Integral gains Ki (zero: no integral term).
    pub ki: DVector<f64>,
}

impl JointGains {
    /// Gains from per-joint slices (checked by [`JointGains::check`] when a controller is built).
    pub fn new(kp: &[f64], kv: &[f64], ki: &[f64]) -> Self {
        Self {
            kp: DVector::from_column_slice(kp),
            kv: DVector::from_column_slice(kv),
            ki: DVector::from_column_slice(ki),
        }
    }

    /// Critically damped gains for a closed-loop natural frequency `omega` on every joint:
    /// `Kp = omega^2`, `Kv = 2 omega` ([5.11]: `s^2 + Kv s + Kp = (s + omega)^2`), no integral.
    pub fn critically_damped(dof: usize, omega: f64) -> Self {
        Self::critically_damped_per_joint(&vec![omega; dof])
    }

    /// Critically damped gains with one natural frequency per joint.
    pub fn critically_damped_per_joint(omega: &[f64]) -> Self {
        Self {
            kp: DVector::from_iterator(omega.len(), omega.iter().map(|w| w * w)),
            kv: DVector::from_iterator(omega.len(), omega.iter().map(|w| 2.0 * w)),
            ki: DVector::zeros(omega.len()),
        }
    }

    /// PID gains with a triple closed-loop pole at `-omega` (critically damped with the integral
    /// term): `s^3 + Kv s^2 + Kp s + Ki = (s + omega)^3`, so `Kv = 3 omega`, `Kp = 3 omega^2`,
    /// `Ki = omega^3`.
    pub fn triple_pole(dof: usize, omega: f64) -> Self {
        Self {
            kp: DVector::from_element(dof, 3.0 * omega * omega),
            kv: DVector::from_element(dof, 3.0 * omega),
            ki: DVector::from_element(dof, omega * omega * omega),
        }
    }

    /// The same gains scaled joint by joint (e.g. by the diagonal of an inertia matrix, to turn
    /// acceleration gains into torque gains for [`PdGravity`]).
    pub fn scaled(&self, scale: &[f64]) -> Result<Self, JointError> {
        check_vector("scale", scale, self.dof())?;
        let s = DVector::from_column_slice(scale);
        Ok(Self {
            kp: self.kp.component_mul(&s),
            kv: self.kv.component_mul(&s),
            ki: self.ki.component_mul(&s),
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.kp.len()
    }

    /// Checks the lengths against `dof` and that every gain is finite and non-negative.
    pub fn check(&self, dof: usize) -> Result<(), JointError> {
        for (what, v) in [("kp", &self.kp), ("kv", &self.kv), ("ki", &self.ki)] {
            if v.len() != dof {
                return Err(JointError::Length { what, expected: dof, got: v.len() });
            }
            if let Some(index) = v.iter().position(|g| !(g.is_finite() && *g >= 0.0)) {
                return Err(JointError::BadGain { what, index, value: v[index] });
            }
        }
        Ok(())
    }
}

/// A desired joint motion at one instant: position, velocity and acceleration (a C^2 reference
/// is what computed torque needs).
#[derive(Debug, Clone, Copy)]
pub struct JointReference<'a> {
    /// Desired positions q_d.
    pub q: &'a [f64],
    /// Desired velocities qdot_d.
    pub qd: &'a [f64],
    /// Desired accelerations qddot_d (feedforward).
    pub qdd: &'a [f64],
}

impl JointReference<'_> {
    fn check(&self, n: usize) -> Result<(), JointError> {
        check_vector("reference.q", self.q, n)?;
        check_vector("reference.qd", self.qd, n)?;
        check_vector("reference.qdd", self.qdd, n)
    }
}

/// A joint-level controller: from the measured state and a reference, the joint torques.
///
/// `dt` is the time since the previous call (the control period), used by integral terms.
pub trait JointController: std::fmt::Debug {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// The torque command for measured `q`, `qd` and the reference, left in the controller's
    /// workspace. Allocates nothing.
    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError>;

    /// Clears the controller's internal state (integral terms).
    fn reset(&mut self);
}

/// At which velocity a controller evaluates its friction estimate `tau^_f`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionVelocity {
    /// The measured velocity `qd`, as [5.12] writes it. Coulomb friction is then zero at rest,
    /// so a joint held by stiction waits for the feedback to break it away.
    #[default]
    Measured,
    /// The reference velocity `qd_d` (a common practice against stick-slip at velocity
    /// reversals: the feedforward leads the breakaway).
    Reference,
}

/// Computed torque in joint space with an estimated model ([5.12]):
/// `tau = M^(q) (qdd_d + Kv edot + Kp e + Ki int(e)) + C^(q, qd) qd + G^(q) + tau^_f(qd)`,
/// `e = q_d - q`.
///
/// The estimated model is its own [`Robot`] (its inertial parameters, friction and payload may
/// differ from the plant's, to study mismatch [5.13]-[5.14]); `options` selects which terms of
/// it the law compensates. The whole law is one Newton-Euler evaluation of the estimated model
/// at the acceleration `tau'` ([5.9]: `tau = alpha tau' + beta` with `alpha = M^`,
/// `beta = H^`), so no inertia matrix is formed.
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    model: Robot,
    options: DynamicsOptions,
    gains: JointGains,
    friction_velocity: FrictionVelocity,
    data: DynamicsData,
    integral: DVector<f64>,
    acceleration: DVector<f64>,
    error: DVector<f64>,
    friction: DVector<f64>,
    tau: DVector<f64>,
}

impl ComputedTorque {
    /// A controller on the estimated model `model` with the terms `options` selects.
    pub fn new(
        model: Robot,
        options: DynamicsOptions,
        gains: JointGains,
    ) -> Result<Self, JointError> {
        let n = model.dof();
        gains.check(n)?;
        Ok(Self {
            data: model.dynamics_data(),
            model,
            options,
            gains,
            friction_velocity: FrictionVelocity::default(),
            integral: DVector::zeros(n),
            acceleration: DVector::zeros(n),
            error: DVector::zeros(n),
            friction: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Evaluates the friction estimate at the measured (default) or the reference velocity.
    pub fn with_friction_velocity(mut self, at: FrictionVelocity) -> Self {
        self.friction_velocity = at;
        self
    }

    /// The estimated model.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &JointGains {
        &self.gains
    }

    /// Replaces the gains.
    pub fn set_gains(&mut self, gains: JointGains) -> Result<(), JointError> {
        gains.check(self.model.dof())?;
        self.gains = gains;
        Ok(())
    }

    /// The position error `e = q_d - q` of the last call.
    pub fn error(&self) -> &[f64] {
        self.error.as_slice()
    }

    /// The integral of the position error.
    pub fn integral(&self) -> &[f64] {
        self.integral.as_slice()
    }

    /// The decoupled acceleration command `tau'` of the last call ([5.10]).
    pub fn acceleration(&self) -> &[f64] {
        self.acceleration.as_slice()
    }
}

impl JointController for ComputedTorque {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        let n = self.model.dof();
        check_vector("q", q, n)?;
        check_vector("qd", qd, n)?;
        reference.check(n)?;
        check_period(dt)?;
        let g = &self.gains;
        for i in 0..n {
            let e = reference.q[i] - q[i];
            let edot = reference.qd[i] - qd[i];
            self.error[i] = e;
            if g.ki[i] != 0.0 {
                self.integral[i] += e * dt;
            }
            // [5.10] with the integral term of section 5.2.3.
            self.acceleration[i] =
                reference.qdd[i] + g.kv[i] * edot + g.kp[i] * e + g.ki[i] * self.integral[i];
        }
        // [5.12]: M^ tau' + C^ qd + G^ + tau^_f, by the estimated model's Newton-Euler.
        if self.options.friction && self.friction_velocity == FrictionVelocity::Reference {
            let rigid = DynamicsOptions { friction: false, ..self.options };
            let tau = self.model.inverse_dynamics(
                q,
                qd,
                self.acceleration.as_slice(),
                None,
                rigid,
                &mut self.data,
            )?;
            self.tau.copy_from(tau);
            self.model.friction_torques(reference.qd, self.friction.as_mut_slice())?;
            self.tau += &self.friction;
            return Ok(self.tau.as_slice());
        }
        let tau = self.model.inverse_dynamics(
            q,
            qd,
            self.acceleration.as_slice(),
            None,
            self.options,
            &mut self.data,
        )?;
        Ok(tau.as_slice())
    }

    fn reset(&mut self) {
        self.integral.fill(0.0);
        self.error.fill(0.0);
        self.acceleration.fill(0.0);
    }
}

/// PD control with gravity compensation (Takegaki-Arimoto): `tau = Kp e + Kv edot + G^(q)`,
/// `e = q_d - q`, with torque gains and the gravity torques of the estimated model (friction
/// compensation `tau^_f(qd)` too when `compensate_friction` is set). Globally asymptotically
/// stable for a constant reference with an exact gravity model; a gravity error `G - G^` leaves
/// the steady-state error `Kp^-1 (G - G^)`. The reference acceleration is ignored.
#[derive(Debug, Clone)]
pub struct PdGravity {
    model: Robot,
    gains: JointGains,
    compensate_friction: bool,
    data: DynamicsData,
    tau: DVector<f64>,
    friction: DVector<f64>,
    integral: DVector<f64>,
}

impl PdGravity {
    /// A controller with torque gains `gains` (an integral term too when `gains.ki` is not zero).
    pub fn new(model: Robot, gains: JointGains) -> Result<Self, JointError> {
        let n = model.dof();
        gains.check(n)?;
        Ok(Self {
            data: model.dynamics_data(),
            model,
            gains,
            compensate_friction: false,
            tau: DVector::zeros(n),
            friction: DVector::zeros(n),
            integral: DVector::zeros(n),
        })
    }

    /// Torque gains giving the closed-loop frequency `omega` (critically damped) for the
    /// inertia seen at configuration `q`: `Kp_i = omega^2 A_ii(q)`, `Kv_i = 2 omega A_ii(q)`
    /// (the decoupled approximation of section 5.2.5).
    pub fn gains_for(model: &Robot, q: &[f64], omega: f64) -> Result<JointGains, JointError> {
        let mut data = model.dynamics_data();
        let a = model.inertia_matrix(q, DynamicsOptions::default(), &mut data)?;
        let diagonal: Vec<f64> = (0..model.dof()).map(|i| a[(i, i)]).collect();
        JointGains::critically_damped(model.dof(), omega).scaled(&diagonal)
    }

    /// Also compensate the estimated friction `tau^_f(qd)`.
    pub fn with_friction_compensation(mut self, on: bool) -> Self {
        self.compensate_friction = on;
        self
    }

    /// The estimated model.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &JointGains {
        &self.gains
    }
}

impl JointController for PdGravity {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reference: &JointReference<'_>,
        dt: f64,
    ) -> Result<&[f64], JointError> {
        let n = self.model.dof();
        check_vector("q", q, n)?;
        check_vector("qd", qd, n)?;
        reference.check(n)?;
        check_period(dt)?;
        let gravity = self.model.gravity_torques(q, &mut self.data)?;
        self.tau.copy_from(gravity);
        if self.compensate_friction {
            self.model.friction_torques(qd, self.friction.as_mut_slice())?;
            self.tau += &self.friction;
        }
        let g = &self.gains;
        for i in 0..n {
            let e = reference.q[i] - q[i];
            if g.ki[i] != 0.0 {
                self.integral[i] += e * dt;
            }
            self.tau[i] +=
                g.kp[i] * e + g.kv[i] * (reference.qd[i] - qd[i]) + g.ki[i] * self.integral[i];
        }
        Ok(self.tau.as_slice())
    }

    fn reset(&mut self) {
        self.integral.fill(0.0);
    }
}

/// Running statistics of a tracking error norm: last, maximum and root mean square.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingStats {
    /// The last value recorded.
    pub last: f64,
    /// The largest value recorded.
    pub max: f64,
    sum_squares: f64,
    /// Number of values recorded.
    pub count: u64,
}

impl TrackingStats {
    /// Records one value.
    pub fn record(&mut self, value: f64) {
        self.last = value;
        self.max = self.max.max(value);
        self.sum_squares += value * value;
        self.count += 1;
    }

    /// The root mean square of the values recorded (0 before the first).
    pub fn rms(&self) -> f64 {
        if self.count == 0 { 0.0 } else { (self.sum_squares / self.count as f64).sqrt() }
    }

    /// Forgets everything recorded.
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// Follows joint-velocity commands (a visual servo's output) through a [`JointController`]:
/// the command is integrated into a position reference, `q_ref(t + dt) = q_ref(t) + qd_cmd dt`,
/// anchored at the measured configuration when tracking starts, and the controller tracks
/// `(q_ref, qd_cmd, 0)`. So the servo is layered on the dynamics, and the position reference
/// keeps the integrated motion free of drift.
///
/// The velocity tracking error `|qd_cmd - qd|` (Euclidean norm, rad/s) is measured at every
/// control step and kept as [`TrackingStats`], so a pipeline can log it.
#[derive(Debug, Clone)]
pub struct VelocityTracker {
    command: DVector<f64>,
    q_ref: DVector<f64>,
    zeros: DVector<f64>,
    error: DVector<f64>,
    anchored: bool,
    stats: TrackingStats,
}

impl VelocityTracker {
    /// A tracker for `dof` joints, with a zero command.
    pub fn new(dof: usize) -> Self {
        Self {
            command: DVector::zeros(dof),
            q_ref: DVector::zeros(dof),
            zeros: DVector::zeros(dof),
            error: DVector::zeros(dof),
            anchored: false,
            stats: TrackingStats::default(),
        }
    }

    /// Sets the commanded joint velocities (held until the next command).
    pub fn set_command(&mut self, qd: &[f64]) -> Result<(), JointError> {
        check_vector("velocity command", qd, self.command.len())?;
        self.command.copy_from_slice(qd);
        Ok(())
    }

    /// The commanded joint velocities.
    pub fn command(&self) -> &[f64] {
        self.command.as_slice()
    }

    /// The integrated position reference.
    pub fn position_reference(&self) -> &[f64] {
        self.q_ref.as_slice()
    }

    /// Re-anchors the position reference at the next control step (call when switching to
    /// velocity control).
    pub fn restart(&mut self) {
        self.anchored = false;
    }

    /// The per-joint velocity error `qd_cmd - qd` of the last control step.
    pub fn error(&self) -> &[f64] {
        self.error.as_slice()
    }

    /// The velocity tracking statistics (norm of the error, rad/s).
    pub fn stats(&self) -> &TrackingStats {
        &self.stats
    }

    /// Forgets the statistics.
    pub fn reset_stats(&mut self) {
        self.stats.reset();
    }

    /// One control step: records the velocity error, asks `controller` for the torque that
    /// tracks the reference at this instant, then advances the reference by `dt`.
    pub fn torque<'c, C: JointController>(
        &mut self,
        controller: &'c mut C,
        q: &[f64],
        qd: &[f64],
        dt: f64,
    ) -> Result<&'c [f64], JointError> {
        let n = self.command.len();
        check_vector("q", q, n)?;
        check_vector("qd", qd, n)?;
        check_period(dt)?;
        if !self.anchored {
            self.q_ref.copy_from_slice(q);
            self.anchored = true;
        }
        let mut squares = 0.0;
        for i in 0..n {
            let e = self.command[i] - qd[i];
            self.error[i] = e;
            squares += e * e;
        }
        self.stats.record(squares.sqrt());
        let reference = JointReference {
            q: self.q_ref.as_slice(),
            qd: self.command.as_slice(),
            qdd: self.zeros.as_slice(),
        };
        let tau = controller.torque(q, qd, &reference, dt)?;
        self.q_ref.axpy(dt, &self.command, 1.0);
        Ok(tau)
    }
}
