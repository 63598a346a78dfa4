//! The [`JointDriver`] trait (state, joint velocity / position / torque commands, limits) that the
//! simulated plant implements and a real driver can implement later, and [`SimulatedRobot`]: a
//! [`Plant`] driven by a joint-level controller of `kinesight-control` (computed torque by
//! default), so a visual servo's joint-velocity commands are followed through the dynamics, not
//! by an ideal integrator.

use kinesight_control::joint::{
    ComputedTorque, FrictionVelocity, JointController, JointGains, JointReference, TrackingStats,
    VelocityTracker,
};
use kinesight_robot::Robot as Model;
use kinesight_spatial::Wrench;
use nalgebra::DVector;

use crate::plant::{JointState, Plant, PlantConfig, PlantError, check_vector, steps_in};

/// A joint-level command.
#[derive(Debug, Clone, Copy)]
pub enum JointCommand<'a> {
    /// Joint velocities (rad/s or m/s), held until the next command.
    Velocity(&'a [f64]),
    /// A joint position set point (zero desired velocity and acceleration).
    Position(&'a [f64]),
    /// A full reference (position, velocity, acceleration) for trajectory tracking.
    Reference(JointReference<'a>),
    /// Joint torques applied directly (no joint-level controller).
    Torque(&'a [f64]),
}

/// The limits a robot reports, one entry per joint (infinite where there is none).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLimits {
    /// Lowest joint positions.
    pub lower: Vec<f64>,
    /// Highest joint positions.
    pub upper: Vec<f64>,
    /// Largest joint speeds.
    pub velocity: Vec<f64>,
    /// Largest joint torques.
    pub torque: Vec<f64>,
}

/// A robot at the joint level: what the servo loop sees of a simulated plant or a real arm.
pub trait JointDriver {
    /// What can go wrong with a command or while time passes.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of joints.
    fn dof(&self) -> usize;

    /// The latest measured state.
    fn state(&self) -> &JointState;

    /// Position, velocity and torque limits.
    fn limits(&self) -> &RobotLimits;

    /// Sets the command, held until the next one.
    fn command(&mut self, command: JointCommand<'_>) -> Result<(), Self::Error>;

    /// Lets `duration` seconds of robot time pass under the latest command (the simulator
    /// integrates; a driver waits for its next cycles).
    fn advance(&mut self, duration: f64) -> Result<(), Self::Error>;
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Torque,
    Velocity,
    Reference,
}

/// A [`Plant`] with a joint-level controller between the command and the torques.
///
/// Velocity commands go through a [`VelocityTracker`] (the command is integrated into a position
/// reference and tracked), position and reference commands straight to the controller, torque
/// commands to the plant. The controller runs every `decimation` plant steps with its torque held
/// in between (zero-order hold), on its own estimated model.
#[derive(Debug, Clone)]
pub struct SimulatedRobot<C: JointController = ComputedTorque> {
    plant: Plant,
    controller: C,
    tracker: VelocityTracker,
    limits: RobotLimits,
    mode: Mode,
    decimation: u64,
    q_ref: DVector<f64>,
    qd_ref: DVector<f64>,
    qdd_ref: DVector<f64>,
    tau: DVector<f64>,
    tool_wrench: Option<Wrench>,
    position_stats: TrackingStats,
}

impl SimulatedRobot<ComputedTorque> {
    /// A plant on the true model `model` with a computed-torque controller on the same model
    /// (an exact estimate), critically damped at `omega` rad/s, its friction estimate taken at
    /// the reference velocity (so stiction does not hold the joints at velocity reversals).
    pub fn with_computed_torque(
        model: Model,
        config: PlantConfig,
        omega: f64,
    ) -> Result<Self, PlantError> {
        let gains = JointGains::critically_damped(model.dof(), omega);
        let controller = ComputedTorque::new(model.clone(), config.options, gains)?
            .with_friction_velocity(FrictionVelocity::Reference);
        Self::new(Plant::new(model, config)?, controller, 1)
    }
}

impl<C: JointController> SimulatedRobot<C> {
    /// A simulated robot from a plant and a controller running every `decimation` plant steps;
    /// it starts holding its current position.
    pub fn new(plant: Plant, controller: C, decimation: u64) -> Result<Self, PlantError> {
        let n = plant.dof();
        if controller.dof() != n {
            return Err(PlantError::Config {
                field: "controller".into(),
                problem: format!("controls {} joints, the plant has {n}", controller.dof()),
            });
        }
        if decimation == 0 {
            return Err(PlantError::Config {
                field: "decimation".into(),
                problem: "must be >= 1".into(),
            });
        }
        let limits = RobotLimits {
            lower: plant.lower_limits().to_vec(),
            upper: plant.upper_limits().to_vec(),
            velocity: vec![f64::INFINITY; n],
            torque: plant.torque_limits().to_vec(),
        };
        let q_ref = plant.state().q.clone();
        Ok(Self {
            plant,
            controller,
            tracker: VelocityTracker::new(n),
            limits,
            mode: Mode::Reference,
            decimation,
            q_ref,
            qd_ref: DVector::zeros(n),
            qdd_ref: DVector::zeros(n),
            tau: DVector::zeros(n),
            tool_wrench: None,
            position_stats: TrackingStats::default(),
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, mutably (to set its state or payload).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The joint-level controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The joint-level controller, mutably.
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// Sets the plant's state and holds that position; resets the controller and statistics.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), PlantError> {
        self.plant.set_state(q, qd)?;
        self.q_ref.copy_from_slice(q);
        self.qd_ref.fill(0.0);
        self.qdd_ref.fill(0.0);
        self.mode = Mode::Reference;
        self.controller.reset();
        self.tracker.restart();
        self.tracker.reset_stats();
        self.position_stats.reset();
        Ok(())
    }

    /// The wrench the tool exerts on the environment (tool frame, about the tool origin), applied
    /// in every following step until changed; see [`Plant::step_with_wrench`].
    pub fn set_tool_wrench(&mut self, wrench: Option<Wrench>) {
        self.tool_wrench = wrench;
    }

    /// Statistics of the joint-velocity tracking error `|qd_cmd - qd|` (rad/s) under velocity
    /// commands.
    pub fn velocity_tracking(&self) -> &TrackingStats {
        self.tracker.stats()
    }

    /// The velocity tracker (command, integrated reference, per-joint error).
    pub fn velocity_tracker(&self) -> &VelocityTracker {
        &self.tracker
    }

    /// Statistics of the position tracking error `|q_d - q|` (rad) under position and reference
    /// commands.
    pub fn position_tracking(&self) -> &TrackingStats {
        &self.position_stats
    }

    /// Forgets the tracking statistics.
    pub fn reset_tracking(&mut self) {
        self.tracker.reset_stats();
        self.position_stats.reset();
    }

    /// One plant step (the controller runs first when its period has come).
    pub fn step(&mut self) -> Result<&JointState, PlantError> {
        if self.plant.events().steps.is_multiple_of(self.decimation) {
            self.control()?;
        }
        let wrench = self.tool_wrench;
        self.plant.step_with_wrench(self.tau.as_slice(), wrench.as_ref())
    }

    fn control(&mut self) -> Result<(), PlantError> {
        let dt = self.plant.dt() * self.decimation as f64;
        let state = self.plant.state();
        let (q, qd) = (state.q.as_slice(), state.qd.as_slice());
        match self.mode {
            Mode::Torque => {}
            Mode::Velocity => {
                let tau = self.tracker.torque(&mut self.controller, q, qd, dt)?;
                self.tau.copy_from_slice(tau);
            }
            Mode::Reference => {
                let mut squares = 0.0;
                for i in 0..q.len() {
                    squares += (self.q_ref[i] - q[i]).powi(2);
                }
                self.position_stats.record(squares.sqrt());
                let reference = JointReference {
                    q: self.q_ref.as_slice(),
                    qd: self.qd_ref.as_slice(),
                    qdd: self.qdd_ref.as_slice(),
                };
                let tau = self.controller.torque(q, qd, &reference, dt)?;
                self.tau.copy_from_slice(tau);
            }
        }
        Ok(())
    }
}

impl<C: JointController> JointDriver for SimulatedRobot<C> {
    type Error = PlantError;

    fn dof(&self) -> usize {
        self.plant.dof()
    }

    fn state(&self) -> &JointState {
        self.plant.state()
    }

    fn limits(&self) -> &RobotLimits {
        &self.limits
    }

    fn command(&mut self, command: JointCommand<'_>) -> Result<(), PlantError> {
        let n = self.plant.dof();
        match command {
            JointCommand::Velocity(qd) => {
                self.tracker.set_command(qd)?;
                if self.mode != Mode::Velocity {
                    self.tracker.restart();
                    self.mode = Mode::Velocity;
                }
            }
            JointCommand::Position(q) => {
                check_vector("position command", q, n)?;
                self.q_ref.copy_from_slice(q);
                self.qd_ref.fill(0.0);
                self.qdd_ref.fill(0.0);
                self.mode = Mode::Reference;
            }
            JointCommand::Reference(r) => {
                check_vector("reference.q", r.q, n)?;
                check_vector("reference.qd", r.qd, n)?;
                check_vector("reference.qdd", r.qdd, n)?;
                self.q_ref.copy_from_slice(r.q);
                self.qd_ref.copy_from_slice(r.qd);
                self.qdd_ref.copy_from_slice(r.qdd);
                self.mode = Mode::Reference;
            }
            JointCommand::Torque(tau) => {
                check_vector("torque command", tau, n)?;
                self.tau.copy_from_slice(tau);
                self.mode = Mode::Torque;
            }
        }
        Ok(())
    }

    fn advance(&mut self, duration: f64) -> Result<(), PlantError> {
        let steps = steps_in(duration, self.plant.dt())?;
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }
}
