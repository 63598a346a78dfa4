//! The robot plant: fixed-step integration of the direct dynamic model of `kinesight-robot`
//! ([1.88], `A(q) qdd = tau - C(q, qd) qd - Q(q) - tau_f(qd) - J^T f_e`), with joint limits as
//! hard stops, joint friction, actuator torque saturation and an optional payload.
//!
//! The integrator is semi-implicit (symplectic) Euler by default, one direct-dynamics
//! evaluation per step; classical RK4 (four evaluations) is the accurate alternative. The choice
//! is justified by the energy-drift test in `tests/plant.rs`: at 1 kHz both stay far inside the
//! derived drift bound over 10 s, semi-implicit Euler without secular growth (its energy error
//! oscillates at O(h)), and it is the only one that fits the 2 us step budget for 6 joints.
//!
//! Friction [1.108]: viscous friction and the offset enter the smooth dynamics explicitly;
//! Coulomb friction is implicit at the velocity level (a maximal-dissipation projection with the
//! inertia matrix, so joints stick when their holding torque lies within the Coulomb band and
//! never chatter about zero velocity). With Coulomb friction RK4 is split from it and is first
//! order.
//!
//! The plant owns a [`DynamicsData`] workspace and every buffer a step writes, so [`Plant::step`]
//! allocates nothing.

use kinesight_control::joint::JointError;
use kinesight_robot::{DynamicsData, DynamicsOptions, LinkInertia, Robot, RobotError};
use kinesight_spatial::Wrench;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Everything that can go wrong when building or stepping a plant (or a simulated robot).
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The robot model could not be evaluated.
    #[error("robot model: {0}")]
    Model(#[from] RobotError),
    /// A joint-level controller refused its inputs.
    #[error("joint controller: {0}")]
    Control(#[from] JointError),
    /// A configuration field with an unusable value.
    #[error("plant configuration: field `{field}`: {problem}")]
    Config {
        /// The field, e.g. `torque_limits[2]`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// An input vector of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which input.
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
    /// A joint position outside its limits while hard stops are on.
    #[error("q[{joint}] = {value} lies outside the joint limits [{lower}, {upper}]")]
    OutsideLimits {
        /// The joint (0-based).
        joint: usize,
        /// The value given.
        value: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// The state stopped being finite (a torque or a step far too large for the model).
    #[error("the simulation diverged at t = {time} s (non-finite state)")]
    Diverged {
        /// Simulated time of the failing step.
        time: f64,
    },
    /// A duration that is not a whole, positive number of plant steps.
    #[error("duration {duration} s is not a positive whole number of {dt} s steps")]
    Duration {
        /// The duration asked for.
        duration: f64,
        /// The plant step.
        dt: f64,
    },
}

pub(crate) fn check_vector(what: &'static str, v: &[f64], n: usize) -> Result<(), PlantError> {
    if v.len() != n {
        return Err(PlantError::Length { what, expected: n, got: v.len() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(PlantError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// The fixed-step integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Semi-implicit (symplectic) Euler: `qd += h qdd(q, qd)`, then `q += h qd` with the new
    /// velocity. First order, one direct-dynamics evaluation per step, bounded energy error.
    #[default]
    SemiImplicitEuler,
    /// Classical fourth-order Runge-Kutta on `(q, qd)` with the torque held over the step:
    /// four direct-dynamics evaluations per step, energy error O(h^4).
    Rk4,
}

/// What a joint limit does when the joint reaches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardStops {
    /// Whether the model's position limits act as hard stops.
    pub enabled: bool,
    /// Coefficient of restitution in [0, 1]: the velocity into the stop is reversed and scaled
    /// by it (0: the joint stops dead).
    pub restitution: f64,
}

impl Default for HardStops {
    fn default() -> Self {
        Self { enabled: true, restitution: 0.0 }
    }
}

/// A payload rigidly attached to the tool: a point mass or a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the tool frame E (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in the tool frame's axes (zero: a point mass).
    pub inertia_com: Matrix3<f64>,
}

impl Payload {
    /// A point mass at `com` (tool frame).
    pub fn point_mass(mass: f64, com: Vector3<f64>) -> Self {
        Self { mass, com, inertia_com: Matrix3::zeros() }
    }

    /// The payload's standard inertial parameters in the last link's frame R_n, about O_n
    /// (parallel-axis theorem [1.99], then the frame change of [1.140] by the tool frame E).
    pub fn in_last_link(&self, robot: &Robot) -> LinkInertia {
        let in_tool = LinkInertia::from_mass_com(self.mass, self.com, self.inertia_com);
        in_tool.transformed(robot.tool.rotation.matrix(), &robot.tool.translation.vector)
    }

    fn check(&self) -> Result<(), PlantError> {
        let bad = |field: &str, problem: &str| PlantError::Config {
            field: format!("payload.{field}"),
            problem: problem.into(),
        };
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return Err(bad("mass", "must be finite and >= 0"));
        }
        if !self.com.iter().all(|v| v.is_finite()) {
            return Err(bad("com", "must be finite"));
        }
        let i = &self.inertia_com;
        if !i.iter().all(|v| v.is_finite()) || (i - i.transpose()).amax() > 1e-12 * i.amax() {
            return Err(bad("inertia_com", "must be a finite symmetric matrix"));
        }
        Ok(())
    }
}

/// The plant's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// The fixed integration step (s); 1 ms (1 kHz) by default.
    pub dt: f64,
    /// The integration scheme.
    pub integrator: Integrator,
    /// Which terms the plant's dynamics includes (gravity, friction, rotor inertia: all on).
    pub options: DynamicsOptions,
    /// Actuator torque limits, one per joint (symmetric, `|tau_i| <= limit_i`). The robot
    /// descriptions carry no drive torque limits, so they are configured here; `None`: no
    /// saturation.
    pub torque_limits: Option<Vec<f64>>,
    /// Joint limits as hard stops.
    pub hard_stops: HardStops,
    /// A payload on the tool (it changes the plant's true model only).
    pub payload: Option<Payload>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            integrator: Integrator::default(),
            options: DynamicsOptions::default(),
            torque_limits: None,
            hard_stops: HardStops::default(),
            payload: None,
        }
    }
}

/// Where a joint stands with respect to its limits after the last step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LimitContact {
    /// Inside its range.
    #[default]
    Free,
    /// Held at its lower limit by the hard stop.
    Lower,
    /// Held at its upper limit by the hard stop.
    Upper,
}

/// The plant's state after the last step.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Simulated time (s).
    pub time: f64,
    /// Joint positions.
    pub q: DVector<f64>,
    /// Joint velocities.
    pub qd: DVector<f64>,
    /// Joint accelerations of the last step (from the direct dynamic model).
    pub qdd: DVector<f64>,
    /// The torques applied in the last step, after saturation.
    pub tau: DVector<f64>,
    /// Each joint's contact with its hard stops.
    pub contact: Vec<LimitContact>,
    /// Whether each joint's torque was saturated in the last step.
    pub saturated: Vec<bool>,
}

impl JointState {
    fn new(n: usize) -> Self {
        Self {
            time: 0.0,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            qdd: DVector::zeros(n),
            tau: DVector::zeros(n),
            contact: vec![LimitContact::Free; n],
            saturated: vec![false; n],
        }
    }
}

/// Counters of the events since the plant was built (or since [`Plant::set_state`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlantEvents {
    /// Steps taken.
    pub steps: u64,
    /// Times a joint came into contact with a hard stop (each new contact counts once).
    pub limit_hits: u64,
    /// Steps in which at least one torque was saturated.
    pub saturated_steps: u64,
}

/// Energies of the plant's state (J).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Kinetic energy `1/2 qd^T A(q) qd` [1.100] (rotor energy included when the plant's
    /// dynamics include rotor inertia).
    pub kinetic: f64,
    /// Potential energy [1.107], zero at the base origin.
    pub potential: f64,
}

impl Energy {
    /// Kinetic plus potential energy.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// The simulated robot: the true model (with its payload), the integrator and its workspace.
#[derive(Debug, Clone)]
pub struct Plant {
    model: Robot,
    /// The last link's inertia without the payload.
    bare_last_link: LinkInertia,
    config: PlantConfig,
    torque_limits: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    /// Coulomb levels per joint, (for qd > 0, for qd < 0), zero without friction.
    coulomb: Vec<(f64, f64)>,
    any_coulomb: bool,
    /// Dynamics options of the smooth part of a step (friction is applied by the plant).
    smooth_options: DynamicsOptions,
    data: DynamicsData,
    state: JointState,
    events: PlantEvents,
    // Scratch of one step: RK4 stages (k_q = qd, k_qd = qdd) and the stage state.
    stage_q: DVector<f64>,
    stage_qd: DVector<f64>,
    k_qd: [DVector<f64>; 4],
    k_qdd: [DVector<f64>; 4],
    previous_qd: DVector<f64>,
    tau_effective: DVector<f64>,
    free_velocity: DVector<f64>,
    /// Cholesky factor of the inertia matrix, for the all-sliding Coulomb solution.
    factor: DMatrix<f64>,
    coulomb_torque: DVector<f64>,
}

impl Plant {
    /// A plant for the true model `model` at rest at `q = 0` (clamped into the limits when hard
    /// stops are on).
    pub fn new(model: Robot, config: PlantConfig) -> Result<Self, PlantError> {
        let n = model.dof();
        if n == 0 {
            return Err(PlantError::Config { field: "model".into(), problem: "no joints".into() });
        }
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(PlantError::Config {
                field: "dt".into(),
                problem: format!("{} must be finite and > 0", config.dt),
            });
        }
        let r = config.hard_stops.restitution;
        if !(0.0..=1.0).contains(&r) {
            return Err(PlantError::Config {
                field: "hard_stops.restitution".into(),
                problem: format!("{r} must lie in [0, 1]"),
            });
        }
        let torque_limits = match &config.torque_limits {
            None => DVector::from_element(n, f64::INFINITY),
            Some(l) => {
                if l.len() != n {
                    return Err(PlantError::Config {
                        field: "torque_limits".into(),
                        problem: format!("expected {n} values, got {}", l.len()),
                    });
                }
                if let Some(i) = l.iter().position(|v| v.is_nan() || *v <= 0.0) {
                    return Err(PlantError::Config {
                        field: format!("torque_limits[{i}]"),
                        problem: format!("{} must be > 0", l[i]),
                    });
                }
                DVector::from_column_slice(l)
            }
        };
        let lower = DVector::from_iterator(
            n,
            model.joints().iter().map(|j| j.limits.map_or(f64::NEG_INFINITY, |l| l.lower)),
        );
        let upper = DVector::from_iterator(
            n,
            model.joints().iter().map(|j| j.limits.map_or(f64::INFINITY, |l| l.upper)),
        );
        let mut coulomb = vec![(0.0, 0.0); n];
        if config.options.friction {
            for (i, j) in model.joints().iter().enumerate() {
                let (p, m) = (j.drive.coulomb_positive, j.drive.coulomb_negative);
                if !(p >= 0.0 && m <= 0.0) {
                    return Err(PlantError::Config {
                        field: format!("model.joints[{i}].drive"),
                        problem: format!(
                            "Coulomb friction ({p} for qd > 0, {m} for qd < 0) must oppose motion"
                        ),
                    });
                }
                coulomb[i] = (p, m);
            }
        }
        let any_coulomb = coulomb.iter().any(|&(p, m)| p != 0.0 || m != 0.0);
        let smooth_options = DynamicsOptions { friction: false, ..config.options };
        let bare_last_link = model.joints()[n - 1].inertia;
        let data = model.dynamics_data();
        let zeros = || DVector::zeros(n);
        let payload = config.payload;
        let mut plant = Self {
            model,
            bare_last_link,
            config,
            torque_limits,
            lower,
            upper,
            coulomb,
            any_coulomb,
            smooth_options,
            data,
            state: JointState::new(n),
            events: PlantEvents::default(),
            stage_q: zeros(),
            stage_qd: zeros(),
            k_qd: std::array::from_fn(|_| zeros()),
            k_qdd: std::array::from_fn(|_| zeros()),
            previous_qd: zeros(),
            tau_effective: zeros(),
            free_velocity: zeros(),
            factor: DMatrix::zeros(n, n),
            coulomb_torque: zeros(),
        };
        plant.set_payload(payload)?;
        if plant.config.hard_stops.enabled {
            for i in 0..n {
                plant.state.q[i] = plant.state.q[i].clamp(plant.lower[i], plant.upper[i]);
            }
        }
        Ok(plant)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The plant's true model, payload included.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The integration step (s).
    pub fn dt(&self) -> f64 {
        self.config.dt
    }

    /// The torque limits in force (infinite where there are none).
    pub fn torque_limits(&self) -> &[f64] {
        self.torque_limits.as_slice()
    }

    /// Lower joint limits (-inf where there are none).
    pub fn lower_limits(&self) -> &[f64] {
        self.lower.as_slice()
    }

    /// Upper joint limits (+inf where there are none).
    pub fn upper_limits(&self) -> &[f64] {
        self.upper.as_slice()
    }

    /// The state after the last step.
    pub fn state(&self) -> &JointState {
        &self.state
    }

    /// The event counters.
    pub fn events(&self) -> &PlantEvents {
        &self.events
    }

    /// Attaches (or with `None` removes) the payload: the last link's inertial parameters become
    /// the bare link's plus the payload's ([`Payload::in_last_link`]).
    pub fn set_payload(&mut self, payload: Option<Payload>) -> Result<(), PlantError> {
        let n = self.dof();
        let mut last = self.bare_last_link;
        if let Some(p) = &payload {
            p.check()?;
            last = last.add(&p.in_last_link(&self.model));
        }
        self.model.joints_mut()[n - 1].inertia = last;
        self.config.payload = payload;
        Ok(())
    }

    /// Sets the time to 0, the state to `(q, qd)` at rest acceleration, and clears the events.
    /// With hard stops on, `q` must lie within the limits.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), PlantError> {
        let n = self.dof();
        check_vector("q", q, n)?;
        check_vector("qd", qd, n)?;
        if self.config.hard_stops.enabled {
            for (joint, &value) in q.iter().enumerate() {
                let (lower, upper) = (self.lower[joint], self.upper[joint]);
                if !(lower..=upper).contains(&value) {
                    return Err(PlantError::OutsideLimits { joint, value, lower, upper });
                }
            }
        }
        self.state.time = 0.0;
        self.state.q.copy_from_slice(q);
        self.state.qd.copy_from_slice(qd);
        self.state.qdd.fill(0.0);
        self.state.tau.fill(0.0);
        self.state.contact.fill(LimitContact::Free);
        self.state.saturated.fill(false);
        self.events = PlantEvents::default();
        Ok(())
    }

    /// One integration step of `dt` under the joint torques `tau` (saturated to the limits,
    /// held constant over the step).
    pub fn step(&mut self, tau: &[f64]) -> Result<&JointState, PlantError> {
        self.step_with_wrench(tau, None)
    }

    /// One step with an external wrench: `tool_wrench` is the wrench the tool exerts on the
    /// environment ([1.111]), in the tool frame about the tool origin (the environment pushes
    /// back with its opposite), constant over the step. A contact model passes the opposite of
    /// the force it computes on the tool.
    pub fn step_with_wrench(
        &mut self,
        tau: &[f64],
        tool_wrench: Option<&Wrench>,
    ) -> Result<&JointState, PlantError> {
        let n = self.dof();
        check_vector("tau", tau, n)?;
        if let Some(w) = tool_wrench
            && let Some(index) = w.iter().position(|v| !v.is_finite())
        {
            return Err(PlantError::NonFinite { what: "tool_wrench", index });
        }
        // Actuator saturation.
        let mut saturated = false;
        for i in 0..n {
            let limit = self.torque_limits[i];
            let t = tau[i].clamp(-limit, limit);
            self.state.saturated[i] = t != tau[i];
            saturated |= t != tau[i];
            self.state.tau[i] = t;
        }
        if saturated {
            self.events.saturated_steps += 1;
        }
        self.previous_qd.copy_from(&self.state.qd);
        let h = self.config.dt;
        match self.config.integrator {
            Integrator::SemiImplicitEuler => {
                self.acceleration(None, tool_wrench)?;
                // Symplectic Euler: velocity first (Coulomb friction implicit), then the
                // position with the new velocity.
                self.state.qd.axpy(h, &self.state.qdd, 1.0);
                self.coulomb_friction(h);
                self.state.q.axpy(h, &self.state.qd, 1.0);
            }
            Integrator::Rk4 => {
                self.rk4(h, tool_wrench)?;
                // The Coulomb velocity change, applied over the step (first-order splitting).
                if self.coulomb_friction(h) {
                    for i in 0..n {
                        self.state.q[i] += h * (self.state.qd[i] - self.free_velocity[i]);
                    }
                }
            }
        }
        for i in 0..n {
            self.state.qdd[i] = (self.state.qd[i] - self.previous_qd[i]) / h;
        }
        self.hard_stops();
        self.state.time += h;
        self.events.steps += 1;
        if !(self.state.q.iter().chain(self.state.qd.iter()).all(|v| v.is_finite())) {
            return Err(PlantError::Diverged { time: self.state.time });
        }
        Ok(&self.state)
    }

    /// Advances by `duration` (a whole number of steps) under constant torques.
    pub fn run(&mut self, tau: &[f64], duration: f64) -> Result<&JointState, PlantError> {
        let steps = steps_in(duration, self.config.dt)?;
        for _ in 0..steps {
            self.step(tau)?;
        }
        Ok(&self.state)
    }

    /// The energies of the current state (allocation-free).
    pub fn energy(&mut self) -> Result<Energy, PlantError> {
        let q = self.state.q.as_slice();
        let qd = self.state.qd.as_slice();
        let mut kinetic = self.model.kinetic_energy(q, qd, &mut self.data)?;
        if !self.config.options.rotor_inertia {
            kinetic -= self
                .model
                .joints()
                .iter()
                .zip(qd)
                .map(|(j, v)| 0.5 * j.drive.ia * v * v)
                .sum::<f64>();
        }
        let potential = if self.config.options.gravity {
            self.model.potential_energy(q, &mut self.data)?
        } else {
            0.0
        };
        Ok(Energy { kinetic, potential })
    }

    /// The smooth part of the dynamics at the state (or at the RK4 stage state): direct
    /// dynamics [1.88] under the applied torques minus the viscous friction and offset [1.108]
    /// (explicit), without Coulomb friction; into `state.qdd` or the stage buffers.
    fn acceleration(
        &mut self,
        stage: Option<usize>,
        tool_wrench: Option<&Wrench>,
    ) -> Result<(), PlantError> {
        let (q, qd) = match stage {
            None => (self.state.q.as_slice(), self.state.qd.as_slice()),
            Some(_) => (self.stage_q.as_slice(), self.stage_qd.as_slice()),
        };
        self.tau_effective.copy_from(&self.state.tau);
        if self.config.options.friction {
            for (i, joint) in self.model.joints().iter().enumerate() {
                self.tau_effective[i] -= joint.drive.viscous * qd[i] + joint.drive.offset;
            }
        }
        let qdd = self.model.forward_dynamics(
            q,
            qd,
            self.tau_effective.as_slice(),
            tool_wrench,
            self.smooth_options,
            &mut self.data,
        )?;
        match stage {
            None => self.state.qdd.copy_from(qdd),
            Some(k) => {
                self.k_qdd[k].copy_from(qdd);
                self.k_qd[k].copy_from(&self.stage_qd);
            }
        }
        Ok(())
    }

    /// Classical RK4 on `x = (q, qd)`, `x' = (qd, qdd(q, qd, tau))` for the smooth dynamics.
    fn rk4(&mut self, h: f64, tool_wrench: Option<&Wrench>) -> Result<(), PlantError> {
        self.stage_q.copy_from(&self.state.q);
        self.stage_qd.copy_from(&self.state.qd);
        self.acceleration(Some(0), tool_wrench)?;
        for (k, c) in [(1, 0.5 * h), (2, 0.5 * h), (3, h)] {
            self.stage_q.copy_from(&self.state.q);
            self.stage_q.axpy(c, &self.k_qd[k - 1], 1.0);
            self.stage_qd.copy_from(&self.state.qd);
            self.stage_qd.axpy(c, &self.k_qdd[k - 1], 1.0);
            self.acceleration(Some(k), tool_wrench)?;
        }
        let w = h / 6.0;
        let (kq, kv) = (&self.k_qd, &self.k_qdd);
        for i in 0..self.dof() {
            self.state.q[i] += w * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            self.state.qd[i] += w * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
        Ok(())
    }

    /// Coulomb friction, implicit at the velocity level (stiction included): from the
    /// friction-free velocity `v*` of the step, the new velocity minimises
    /// `1/2 (v - v*)^T A (v - v*) + h sum_i c_i(v_i)`, `c_i(v) = Fs+ v` for `v > 0` and
    /// `Fs- v` for `v < 0` (maximal dissipation; its optimality condition is
    /// `A (v - v*) / h = -tau_c` with `tau_c` in the Coulomb set of [1.108], which is
    /// `[Fs-, Fs+]` at rest). Solved by projected Gauss-Seidel (coordinate descent, convergent
    /// for A positive definite) with A the inertia matrix the last direct-dynamics call left in
    /// the workspace. A joint whose holding torque lies within its Coulomb band stays at rest.
    /// Returns whether any Coulomb friction acted (then `free_velocity` holds `v*`).
    fn coulomb_friction(&mut self, h: f64) -> bool {
        if !self.any_coulomb {
            return false;
        }
        let n = self.dof();
        self.free_velocity.copy_from(&self.state.qd);
        // Fast path, every Coulomb joint sliding on: v = v* - h A^-1 tau_c(sign v*), the
        // optimum whenever no velocity changes sign (or starts from rest).
        if self.sliding_solution(h) {
            return true;
        }
        self.state.qd.copy_from(&self.free_velocity);
        let a = &self.data.inertia;
        let (v_star, v) = (&self.free_velocity, &mut self.state.qd);
        for _sweep in 0..50 {
            let mut change = 0.0f64;
            let mut scale = 0.0f64;
            for i in 0..n {
                let mut coupling = 0.0;
                for j in 0..n {
                    if j != i {
                        coupling += a[(i, j)] * (v[j] - v_star[j]);
                    }
                }
                let aii = a[(i, i)];
                let r = v_star[i] - coupling / aii;
                let (fp, fm) = self.coulomb[i];
                let new = if r > h * fp / aii {
                    r - h * fp / aii
                } else if r < h * fm / aii {
                    r - h * fm / aii
                } else {
                    0.0
                };
                change = change.max((new - v[i]).abs());
                scale = scale.max(new.abs());
                v[i] = new;
            }
            if change <= 1e-14 * (1.0 + scale) {
                break;
            }
        }
        true
    }

    /// The all-sliding Coulomb solution into `state.qd`, if it is consistent (every Coulomb
    /// joint keeps the sign of its free velocity, none of which is zero).
    fn sliding_solution(&mut self, h: f64) -> bool {
        let n = self.dof();
        for i in 0..n {
            let (fp, fm) = self.coulomb[i];
            let v = self.free_velocity[i];
            self.coulomb_torque[i] = if v > 0.0 {
                fp
            } else if v < 0.0 {
                fm
            } else if fp == 0.0 && fm == 0.0 {
                0.0
            } else {
                return false;
            };
        }
        // Cholesky of A (n^3 / 6 products), then A x = tau_c.
        let (l, a) = (&mut self.factor, &self.data.inertia);
        for j in 0..n {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= l[(j, k)] * l[(j, k)];
            }
            if d.is_nan() || d <= 0.0 {
                return false;
            }
            let d = d.sqrt();
            l[(j, j)] = d;
            for i in j + 1..n {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(j, k)];
                }
                l[(i, j)] = s / d;
            }
        }
        let x = &mut self.coulomb_torque;
        for i in 0..n {
            let mut s = x[i];
            for k in 0..i {
                s -= l[(i, k)] * x[k];
            }
            x[i] = s / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[(k, i)] * x[k];
            }
            x[i] = s / l[(i, i)];
        }
        for i in 0..n {
            let v = self.free_velocity[i] - h * x[i];
            let (fp, fm) = self.coulomb[i];
            if (fp != 0.0 || fm != 0.0) && v * self.free_velocity[i] <= 0.0 {
                return false;
            }
            self.state.qd[i] = v;
        }
        true
    }

    /// Joint limits as hard stops: clamp q and remove (or restitute) the velocity into the stop.
    fn hard_stops(&mut self) {
        if !self.config.hard_stops.enabled {
            return;
        }
        let e = self.config.hard_stops.restitution;
        for i in 0..self.dof() {
            let q = self.state.q[i];
            let contact = if q <= self.lower[i] {
                self.state.q[i] = self.lower[i];
                if self.state.qd[i] < 0.0 {
                    self.state.qd[i] *= -e;
                }
                LimitContact::Lower
            } else if q >= self.upper[i] {
                self.state.q[i] = self.upper[i];
                if self.state.qd[i] > 0.0 {
                    self.state.qd[i] *= -e;
                }
                LimitContact::Upper
            } else {
                LimitContact::Free
            };
            if contact != LimitContact::Free && self.state.contact[i] != contact {
                self.events.limit_hits += 1;
            }
            self.state.contact[i] = contact;
        }
    }
}

/// The number of steps of `dt` in `duration`, which must be a positive whole multiple (to 1e-9).
pub(crate) fn steps_in(duration: f64, dt: f64) -> Result<u64, PlantError> {
    let steps = (duration / dt).round();
    if !(duration.is_finite() && steps >= 1.0 && (steps * dt - duration).abs() <= 1e-9 * duration) {
        return Err(PlantError::Duration { duration, dt });
    }
    Ok(steps as u64)
}
