//! Vision then force: the eye-in-hand camera servos the arm onto a plate
//! carrying an AprilTag (IBVS on the corners the AprilTag 3 detector finds in rendered images,
//! the stages of [`ClosedLoop`](crate::ClosedLoop)), then the controller switches to force control on the same
//! plant: a guarded approach along the plate normal until the wrist sensor feels the plate,
//! then parallel hybrid control (Fig. 5.12) presses along the normal while sliding along the
//! plate.
//!
//! * Phase [`PressPhase::Vision`]: the closed loop of the scenario `approach` ([`ScenarioSpec`]),
//!   whose desired camera pose leaves the probe tip a few millimetres above the plate. The plate
//!   is the plane of target 0 (k_e, D_e, Coulomb friction of [`PlateSpec`]).
//! * [`PressPhase::Guarded`]: position control of every axis ([`ParallelHybrid`] with S = I),
//!   the tip driven along the inward normal at `approach_speed` from where the vision left it,
//!   until the sensed normal force exceeds `contact_threshold`. The tip meets the plate at a
//!   known, slow speed (millimetres per second) instead of under a force loop accelerating into
//!   free space, so the momentum the force loop absorbs at the switch is small.
//! * [`PressPhase::Press`]: S switches to the surface frame (force along the normal), the force
//!   set point ramps from the force felt at contact to `force` (quintic, with its rate and
//!   acceleration fed to the law) and settles.
//! * [`PressPhase::Slide`]: a quintic slide of `slide_length` along the plate, force held.
//! * [`PressPhase::Hold`]: the force held at rest at the end.
//!
//! The force phases' law is the parallel hybrid law of Fig. 5.12 (section B.12),
//! `tau = J^T (M_x [S F'_p + (I - S) F'_f] + C_x Xdot + G_x + (I - S) F_exd)`, plus, with
//! `compensate_friction`, `J^T S F` (F the sensed wrench). With an exact model the closed loop
//! is `J qdd + Jdot qd = S F'_p + (I - S) F'_f + M_x^-1 (F_ff - F)`: the plate's tangential
//! friction (on the position axes) reaches the normal axis through the off-diagonal terms of
//! M_x^-1, the disturbance f_per of section B.10; cancelling it with its measurement is B.10's
//! case 3/4 (`f_per_hat = f_per`).
//!
//! The plant is one [`Plant`] from start to end: the vision phase's arm
//! (computed torque at the control period on a plant stepping at `robot.plant_dt`) is handed,
//! state and clock included, to the [`ContactSimulation`] of the force phases. The plant models
//! the rigid bodies and the rotor inertias without the Puma's discontinuous Coulomb joint
//! friction (as crates/sim/tests/contact.rs does): the contact's friction is the plate's.
//!
//! Every control period of the force phases (and every camera frame of the vision phase) gives
//! a [`PressRecord`]: time, phase, tip position, true and sensed normal force, force error.

use kinesight_control::joint::{ComputedTorque, FrictionVelocity, JointController, JointGains};
use kinesight_control::{
    CartesianGains, CartesianTarget, ConstraintFrame, ControlError, ForceGains, ParallelHybrid,
    WrenchReference,
};
use kinesight_robot::{DynamicsOptions, Frame, KinematicsData, Robot as Model};
use kinesight_servo::scenario::PoseSpec;
use kinesight_spatial::{Pose, Rotation, Wrench};
use nalgebra::{Matrix3, Translation3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use kinesight_sim::contact::{ContactError, ContactSimulation, Plane, WrenchSensor};
use kinesight_sim::plant::{Plant, PlantConfig, PlantError};
use kinesight_sim::robot::{JointDriver as _, SimulatedRobot};
use kinesight_stage::message::StopReason;

use super::spec::{FeatureKind, Mount, PatternSpec, ScenarioSpec};
use super::{ScenarioError, SimLoop, build_loop};
use crate::lock_step::{ScenarioReport, StageFailure};
use crate::supervisor::FrameRecord;

/// The shipped vision-then-force scenario (the TOML form of [`PressSpec`]).
pub const PRESS_PLATE: &str = r#"
name = "press-plate"
description = """Vision then force: IBVS brings the probe of a Puma 560 to 5 mm above a plate \
carrying an AprilTag, then a guarded approach and parallel hybrid control press 10 N while \
sliding 5 cm"""
probe = { translation = [0.0, 0.0, 0.2] }

[approach]
name = "press-plate-approach"
[approach.robot]
file = "puma560"
start = { q = [0.0, 0.5, -2.0, 0.0, -1.0, 0.0], desired_from_camera = { translation = [0.02, -0.015, -0.06], theta_u_deg = [3, -3, 8] } }
plant_dt = 1e-4
controller_omega = 40.0
[approach.camera]
file = "visp-apriltag"
flange_from_camera = { translation = [0.05, 0.0, 0.0] }
[[approach.targets]]
pattern = { kind = "apriltag", family = "36h11", id = 0, size = 0.06 }
seen_from = { q = [0.0, 0.5, -2.0, 0.0, -1.0, 0.0], camera_from_target = { translation = [0.0, 0.0, 0.205], theta_u_deg = [180, 0, 0] } }
[approach.servo]
features = "tag-corners"
desired = { translation = [0.0, 0.0, 0.205], theta_u_deg = [180, 0, 0] }
interaction = "current"
gain = { at_zero = 2.0, at_infinity = 0.6, slope_at_zero = 30.0 }
[approach.stop]
max_iterations = 400
feature_error_px = 0.1

[plate]
stiffness = 5e4
damping = 20.0
friction = 0.2
slip_velocity = 5e-3

[sensor]
noise_force = 0.05
noise_torque = 0.005
seed = 3
filter_time = 1e-3

[force]
control_period = 1e-3
approach_speed = 0.005
contact_threshold = 1.0
max_guarded_travel = 0.02
force = 10.0
ramp_time = 0.3
settle_time = 0.5
slide_length = 0.05
slide_time = 3.0
hold_time = 0.5
position_omega = 40.0
kp = 4000.0
kv = 150.0
ki = 1e5
"#;

/// A vision-then-force scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressSpec {
    /// Short name.
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The probe tip (the contact point and the force-controlled tool frame) in the flange frame
    /// of `approach` (the robot description's tool frame).
    pub probe: PoseSpec,
    /// The image-based approach: an eye-in-hand scenario on an AprilTag.
    pub approach: ScenarioSpec,
    /// The plate (the plane of target 0).
    pub plate: PlateSpec,
    /// The wrist force/torque sensor.
    pub sensor: SensorSpec,
    /// The force phases.
    pub force: ForceSpec,
}

/// The plate's contact model ([`Plane`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateSpec {
    /// k_e (N/m).
    pub stiffness: f64,
    /// D_e (N s/m).
    pub damping: f64,
    /// Coulomb coefficient mu.
    pub friction: f64,
    /// Regularisation velocity of the Coulomb law (m/s).
    pub slip_velocity: f64,
}

/// The wrist sensor ([`WrenchSensor`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Force noise standard deviation (N).
    pub noise_force: f64,
    /// Torque noise standard deviation (N m).
    pub noise_torque: f64,
    /// Noise seed.
    pub seed: u64,
    /// First-order filter time constant (s).
    pub filter_time: f64,
}

/// The guarded approach and the hybrid force phases.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    /// Control period of the task-space laws (s), a whole number of plant steps.
    pub control_period: f64,
    /// Speed of the guarded approach along the plate normal (m/s).
    pub approach_speed: f64,
    /// Sensed normal force that ends the guarded approach (N).
    pub contact_threshold: f64,
    /// Travel after which the guarded approach gives up (m).
    pub max_guarded_travel: f64,
    /// The force to press with (N, robot on the plate).
    pub force: f64,
    /// Duration of the force set point's ramp (s).
    pub ramp_time: f64,
    /// Time in contact after the ramp before the slide (s).
    pub settle_time: f64,
    /// Slide length along the plate (m).
    pub slide_length: f64,
    /// Slide duration (s).
    pub slide_time: f64,
    /// Time the force is held at rest after the slide (s).
    pub hold_time: f64,
    /// Position loop natural frequency (rad/s), critically damped.
    pub position_omega: f64,
    /// Force loop K_pf (1/s^2).
    pub kp: f64,
    /// Force loop K_vf (1/s).
    pub kv: f64,
    /// Force loop K_if (1/s^3).
    pub ki: f64,
    /// Compensate the sensed contact force on the position-controlled axes (the plate's
    /// friction) by `J^T S F` while force-controlled (see the module documentation).
    #[serde(default = "default_true")]
    pub compensate_friction: bool,
}

fn default_true() -> bool {
    true
}

/// What can go wrong with a vision-then-force scenario.
#[derive(Debug, thiserror::Error)]
pub enum PressError {
    /// The scenario text or a field is invalid.
    #[error("press scenario {origin}: {message}")]
    Spec {
        /// The file (or the name given to a string).
        origin: String,
        /// The field and what is wrong with it.
        message: String,
    },
    /// The image-based approach.
    #[error("approach: {0}")]
    Scenario(#[from] ScenarioError),
    /// The contact simulation.
    #[error("contact: {0}")]
    Contact(#[from] ContactError),
    /// The plant.
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    /// A control law.
    #[error("control: {0}")]
    Control(#[from] ControlError),
    /// The robot model.
    #[error("robot: {0}")]
    Robot(#[from] kinesight_robot::RobotError),
    /// A stage of the vision phase failed.
    #[error("vision phase: {0}")]
    Stage(#[from] StageFailure),
}

/// The phase a record belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressPhase {
    /// Image-based approach.
    Vision,
    /// Position-controlled approach along the normal until contact is sensed.
    Guarded,
    /// Force control: the set point ramps up and settles.
    Press,
    /// Force control while sliding.
    Slide,
    /// Force held at rest.
    Hold,
}

/// One record: a camera frame of the vision phase or a control period of the force phases.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressRecord {
    /// Simulation time (s), at the end of the period.
    pub time: f64,
    /// The phase.
    pub phase: PressPhase,
    /// The probe tip in the world (m).
    pub tip_position: [f64; 3],
    /// Signed distance of the tip from the plate surface (m), < 0 inside it.
    pub clearance: f64,
    /// True normal force of the plate (N).
    pub normal_force: f64,
    /// Sensed force along the inward normal (N, robot on plate; noisy and filtered).
    pub measured_force: f64,
    /// Force set point (N) while force-controlled.
    pub force_reference: Option<f64>,
    /// Force error `F_d - F_measured` along the normal (N) while force-controlled.
    pub force_error: Option<f64>,
    /// Distance slid along the slide axis since contact (m).
    pub slid: f64,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum PressOutcome {
    /// Every phase ran.
    Completed,
    /// The vision phase ended without converging.
    VisionStopped {
        /// Why it ended.
        stop: StopReason,
    },
    /// The guarded approach travelled `max_guarded_travel` without feeling the plate.
    NoContact,
}

/// The outcome of a vision-then-force run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressReport {
    /// The scenario's name.
    pub name: String,
    /// How it ended.
    pub outcome: PressOutcome,
    /// The vision phase's report (its frames included).
    pub vision: ScenarioReport,
    /// Tip-to-plate distance the desired camera pose gives (m).
    pub designed_gap: f64,
    /// Tip-to-plate distance when the vision phase ended (m).
    pub gap_at_switch: f64,
    /// Smallest clearance during the vision phase (m): positive, the vision never touched.
    pub min_clearance_during_vision: f64,
    /// Time the vision phase ended (s).
    pub vision_end: f64,
    /// Time the sensor felt the plate (s).
    pub contact_at: Option<f64>,
    /// The largest true normal force from contact to the start of the slide, at any physics
    /// step (N): the force at the switch from free motion to contact.
    pub peak_force_at_switch: f64,
    /// Smallest and largest true normal force during the slide (N).
    pub slide_force_range: (f64, f64),
    /// Largest |F - F_d| of the true normal force during the slide (N).
    pub slide_force_error: f64,
    /// Distance slid along the slide axis (m).
    pub slid: f64,
    /// Every record, in time order.
    pub records: Vec<PressRecord>,
}

/// A parsed and checked vision-then-force scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct PressScenario {
    /// The description.
    pub spec: PressSpec,
    /// Where it came from, for errors.
    pub origin: String,
}

fn spec_error(origin: &str, message: impl Into<String>) -> PressError {
    PressError::Spec { origin: origin.to_string(), message: message.into() }
}

impl PressScenario {
    /// The shipped scenario ([`PRESS_PLATE`]).
    pub fn plate() -> Result<Self, PressError> {
        Self::from_toml_str(PRESS_PLATE, "press-plate")
    }

    /// Reads and checks a scenario file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, PressError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| spec_error(&origin, format!("cannot read: {e}")))?;
        Self::from_toml_str(&text, &origin)
    }

    /// Parses and checks a scenario; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, PressError> {
        let deserializer =
            toml::Deserializer::parse(text).map_err(|e| spec_error(origin, e.to_string()))?;
        let spec: PressSpec = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let field = e.path().to_string();
            let message = e.into_inner().to_string();
            spec_error(
                origin,
                if field == "." { message } else { format!("field `{field}`: {message}") },
            )
        })?;
        spec.validate(origin)?;
        Ok(Self { spec, origin: origin.to_string() })
    }

    /// Runs every phase.
    pub fn run(&self) -> Result<PressReport, PressError> {
        PressRun::new(&self.spec, &self.origin)?.run()
    }
}

impl PressSpec {
    /// Checks the values serde cannot, the approach scenario included.
    pub fn validate(&self, origin: &str) -> Result<(), PressError> {
        self.approach.validate(origin).map_err(|e| match e {
            ScenarioError::Spec { message, .. } => {
                spec_error(origin, message.replace("field `", "field `approach."))
            }
            other => PressError::Scenario(other),
        })?;
        let bad = |field: &str, message: &str| {
            Err(spec_error(origin, format!("field `{field}`: {message}")))
        };
        if self.approach.camera.mount != Mount::EyeInHand {
            return bad("approach.camera.mount", "the approach needs an eye-in-hand camera");
        }
        if self.approach.servo.features != FeatureKind::TagCorners
            || !matches!(self.approach.targets[0].pattern, PatternSpec::Apriltag { .. })
        {
            return bad("approach.servo.features", "the approach is IBVS on tag corners");
        }
        if self.approach.targets[0].velocity.is_some() {
            return bad("approach.targets[0].velocity", "the plate does not move");
        }
        let p = &self.probe;
        if p.translation.iter().chain(&p.theta_u_deg).chain(&p.theta_u).any(|v| !v.is_finite()) {
            return bad("probe", "must be finite");
        }
        let positive = [
            ("plate.stiffness", self.plate.stiffness),
            ("plate.slip_velocity", self.plate.slip_velocity),
            ("sensor.filter_time", self.sensor.filter_time),
            ("force.control_period", self.force.control_period),
            ("force.approach_speed", self.force.approach_speed),
            ("force.contact_threshold", self.force.contact_threshold),
            ("force.max_guarded_travel", self.force.max_guarded_travel),
            ("force.force", self.force.force),
            ("force.ramp_time", self.force.ramp_time),
            ("force.slide_time", self.force.slide_time),
            ("force.position_omega", self.force.position_omega),
            ("force.kp", self.force.kp),
            ("force.kv", self.force.kv),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, &format!("{v} must be finite and > 0"));
            }
        }
        let non_negative = [
            ("plate.damping", self.plate.damping),
            ("plate.friction", self.plate.friction),
            ("sensor.noise_force", self.sensor.noise_force),
            ("sensor.noise_torque", self.sensor.noise_torque),
            ("force.settle_time", self.force.settle_time),
            ("force.slide_length", self.force.slide_length),
            ("force.hold_time", self.force.hold_time),
            ("force.ki", self.force.ki),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, &format!("{v} must be finite and >= 0"));
            }
        }
        if self.force.contact_threshold >= self.force.force {
            return bad("force.contact_threshold", "must be below `force.force`");
        }
        let steps = self.force.control_period / self.approach.robot.plant_dt;
        if (steps - steps.round()).abs() > 1e-9 * steps || steps.round() < 1.0 {
            return bad(
                "force.control_period",
                &format!(
                    "must be a whole number of plant steps (approach.robot.plant_dt = {})",
                    self.approach.robot.plant_dt
                ),
            );
        }
        let frame = 1.0 / (self.approach.camera.frame_rate * self.force.control_period);
        if (frame - frame.round()).abs() > 1e-9 * frame || frame.round() < 1.0 {
            return bad(
                "force.control_period",
                "the camera's frame period must be a whole number of control periods",
            );
        }
        let gap = self.designed_gap();
        if !(gap > 0.0) {
            return bad(
                "approach.servo.desired",
                &format!("the desired camera pose puts the probe tip {:.4} m into the plate", -gap),
            );
        }
        if gap > self.force.max_guarded_travel {
            return bad(
                "force.max_guarded_travel",
                &format!("is shorter than the designed gap {gap:.4} m"),
            );
        }
        Ok(())
    }

    /// The tip's distance from the plate at the desired camera pose (m), on the camera's side.
    pub fn designed_gap(&self) -> f64 {
        let flange_from_camera = self.approach.camera.flange_from_camera.unwrap_or_default().pose();
        let target_from_camera = self.approach.servo.desired.pose().inverse();
        let target_from_tip = target_from_camera * flange_from_camera.inverse() * self.probe.pose();
        let side = target_from_camera.translation.vector.z.signum();
        side * target_from_tip.translation.vector.z
    }
}

/// A quintic `s(u) = 10u^3 - 15u^4 + 6u^5` with its first two derivatives in time, for
/// `u = (t - t0) / duration` clamped into [0, 1].
fn quintic(t: f64, t0: f64, duration: f64) -> (f64, f64, f64) {
    let u = ((t - t0) / duration).clamp(0.0, 1.0);
    (
        u.powi(3) * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u).powi(2) / duration,
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration),
    )
}

/// A run's state: the closed loop of the vision phase, then the contact simulation.
struct PressRun {
    spec: PressSpec,
    name: String,
    closed: SimLoop,
    probe_model: Model,
    kinematics: KinematicsData,
    /// The plate's point and outward normal.
    plate: Plane,
    options: DynamicsOptions,
}

impl PressRun {
    fn new(spec: &PressSpec, origin: &str) -> Result<Self, PressError> {
        spec.validate(origin)?;
        let mut closed = build_loop(&spec.approach, origin)?;
        let model = closed.stages.arm.model().clone();
        let mut probe_model = model.clone();
        probe_model.tool = model.tool * spec.probe.pose();
        // One plant for both phases: the rigid bodies and rotor inertias (no joint Coulomb
        // friction), stepping at plant_dt, computed torque every control period.
        let options = DynamicsOptions { gravity: true, friction: false, rotor_inertia: true };
        let dt = spec.approach.robot.plant_dt;
        let config = PlantConfig { dt, options, ..PlantConfig::default() };
        let decimation = (spec.force.control_period / dt).round() as u64;
        let gains =
            JointGains::critically_damped(model.dof(), spec.approach.robot.controller_omega);
        let controller = ComputedTorque::new(model.clone(), options, gains)
            .map_err(PlantError::from)?
            .with_friction_velocity(FrictionVelocity::Reference);
        let controller: Box<dyn JointController + Send> = Box::new(controller);
        let mut robot =
            SimulatedRobot::new(Plant::new(probe_model.clone(), config)?, controller, decimation)?;
        let q0: Vec<f64> = closed.stages.arm.robot.state().q.iter().copied().collect();
        robot.set_state(&q0, &vec![0.0; q0.len()])?;
        closed.stages.arm.robot = robot;
        // The plate: the plane of target 0, its outward normal on the camera's side.
        let mut kinematics = model.kinematics_data();
        let flange = *model.forward_kinematics(&q0, &mut kinematics)?;
        let source = &closed.stages.source;
        let world_from_target =
            source.world_from_camera(&flange) * source.camera_from_target(0, 0.0, &flange);
        let camera_side =
            spec.approach.servo.desired.pose().inverse().translation.vector.z.signum();
        let normal = world_from_target.rotation * Vector3::z() * camera_side;
        let p = spec.plate;
        let plate =
            Plane::new(world_from_target.translation.vector, normal, p.stiffness, p.damping)?
                .with_friction(p.friction, p.slip_velocity)?;
        Ok(Self {
            spec: spec.clone(),
            name: spec.name.clone(),
            closed,
            kinematics: probe_model.kinematics_data(),
            probe_model,
            plate,
            options,
        })
    }

    fn tip(&mut self, q: &[f64]) -> Result<Vector3<f64>, PressError> {
        Ok(self.probe_model.forward_kinematics(q, &mut self.kinematics)?.translation.vector)
    }

    fn run(mut self) -> Result<PressReport, PressError> {
        let designed_gap = self.spec.designed_gap();
        let mut records = Vec::new();
        // Phase 1: vision.
        let mut frames: Vec<FrameRecord> = Vec::new();
        let mut min_clearance = f64::INFINITY;
        let stop = loop {
            // The frame's instant: the arm as the camera sees it.
            let state = self.closed.stages.arm.robot.state();
            let (time, q): (f64, Vec<f64>) = (state.time, state.q.iter().copied().collect());
            let tip = self.tip(&q)?;
            let clearance = -self.plate.penetration(&tip);
            min_clearance = min_clearance.min(clearance);
            records.push(PressRecord {
                time,
                phase: PressPhase::Vision,
                tip_position: tip.into(),
                clearance,
                normal_force: 0.0,
                measured_force: 0.0,
                force_reference: None,
                force_error: None,
                slid: 0.0,
            });
            let Some(decision) = self.closed.step()? else { break StopReason::EndOfSource };
            frames.push(decision.record);
            if let Some(s) = decision.stop {
                break s;
            }
        };
        // Where the vision left the tip (after the last frame's motion, if any).
        let q: Vec<f64> = self.closed.stages.arm.robot.state().q.iter().copied().collect();
        let tip = self.tip(&q)?;
        let gap_at_switch = -self.plate.penetration(&tip);
        min_clearance = min_clearance.min(gap_at_switch);
        let vision = self.closed.stages.report(frames, stop.clone());
        let vision_end = self.closed.stages.arm.robot.state().time;
        let mut report = PressReport {
            name: self.name.clone(),
            outcome: PressOutcome::Completed,
            vision,
            designed_gap,
            gap_at_switch,
            min_clearance_during_vision: min_clearance,
            vision_end,
            contact_at: None,
            peak_force_at_switch: 0.0,
            slide_force_range: (f64::NAN, f64::NAN),
            slide_force_error: f64::NAN,
            slid: 0.0,
            records: Vec::new(),
        };
        if stop != StopReason::Converged {
            report.outcome = PressOutcome::VisionStopped { stop };
            report.records = records;
            return Ok(report);
        }
        self.force_phases(&mut report, &mut records)?;
        report.records = records;
        Ok(report)
    }

    /// Phases 2-5 on the vision phase's plant.
    fn force_phases(
        &mut self,
        report: &mut PressReport,
        records: &mut Vec<PressRecord>,
    ) -> Result<(), PressError> {
        let f = self.spec.force;
        let s = self.spec.sensor;
        let plant = self.closed.stages.arm.robot.plant().clone();
        let sensor = WrenchSensor::ideal()
            .with_noise(s.noise_force, s.noise_torque, s.seed)?
            .with_filter(s.filter_time)?;
        let mut sim = ContactSimulation::new(plant, vec![self.plate], sensor, f.control_period)?;
        let model = self.probe_model.clone();
        let start = *sim.tool_pose();
        // Constraint frame: z_c along the inward normal, x_c the tool's x projected on the plate.
        let z = -self.plate.normal.into_inner();
        let x_tool = start.rotation * Vector3::x();
        let x = (x_tool - z * x_tool.dot(&z)).normalize();
        let y = z.cross(&x);
        let rotation = Rotation::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let all_position = ConstraintFrame::new(rotation, Vector6::from_element(1.0))?;
        let surface = ConstraintFrame::surface(rotation);
        let force_gains = ForceGains {
            kp: Vector6::from_element(f.kp),
            kv: Vector6::from_element(f.kv),
            ki: Vector6::from_element(f.ki),
            stiffness: Vector6::from_element(self.spec.plate.stiffness),
        };
        let gains = CartesianGains::critically_damped(f.position_omega, f.position_omega)?;
        let mut ctl = ParallelHybrid::new(&model, gains, force_gains, all_position, self.options)?;
        let dt = f.control_period;
        let t0 = sim.plant().state().time;
        let mut phase = PressPhase::Guarded;
        // (time, position along z_c, sensed force) at contact.
        let mut contact: Option<(f64, Vector3<f64>, f64)> = None;
        let (mut lo, mut hi, mut worst) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        let mut peak = 0.0f64;
        let slide_axis = x * f.slide_length;
        let mut tau = nalgebra::DVector::<f64>::zeros(model.dof());
        let mut jacobian = model.kinematics_data();
        loop {
            let t = sim.plant().state().time;
            let (target, force) = match contact {
                None => {
                    // Guarded: the tip driven along z_c at approach_speed from where it was.
                    let travel = f.approach_speed * (t - t0);
                    if travel > f.max_guarded_travel {
                        report.outcome = PressOutcome::NoContact;
                        break;
                    }
                    let position = start.translation.vector + z * travel;
                    let v = z * f.approach_speed;
                    let target = CartesianTarget {
                        pose: Pose::from_parts(Translation3::from(position), start.rotation),
                        twist: Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0),
                        acceleration: Vector6::zeros(),
                    };
                    (target, WrenchReference::default())
                }
                Some((tc, at, fc)) => {
                    let slide_start = tc + f.ramp_time + f.settle_time;
                    let (u, ud, udd) = quintic(t, slide_start, f.slide_time);
                    let (r, rd, rdd) = quintic(t, tc, f.ramp_time);
                    let df = f.force - fc;
                    let force = WrenchReference {
                        wrench: Wrench::new(0.0, 0.0, fc + df * r, 0.0, 0.0, 0.0),
                        rate: Wrench::new(0.0, 0.0, df * rd, 0.0, 0.0, 0.0),
                        acceleration: Wrench::new(0.0, 0.0, df * rdd, 0.0, 0.0, 0.0),
                    };
                    let target = CartesianTarget {
                        pose: Pose::from_parts(
                            Translation3::from(at + slide_axis * u),
                            start.rotation,
                        ),
                        twist: {
                            let v = slide_axis * ud;
                            Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0)
                        },
                        acceleration: {
                            let a = slide_axis * udd;
                            Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0)
                        },
                    };
                    phase = if t < slide_start {
                        PressPhase::Press
                    } else if t < slide_start + f.slide_time {
                        PressPhase::Slide
                    } else if t < slide_start + f.slide_time + f.hold_time {
                        PressPhase::Hold
                    } else {
                        break;
                    };
                    (target, force)
                }
            };
            let measured = *sim.measured_wrench();
            let state = sim.plant().state();
            tau.copy_from(ctl.torque(
                &model,
                state.q.as_slice(),
                state.qd.as_slice(),
                &target,
                &force,
                &measured,
                dt,
            )?);
            if contact.is_some() && f.compensate_friction {
                // + J^T S F: the sensed force on the position axes (friction) cancelled.
                let w = surface
                    .to_world(&surface.to_constraint(&measured).component_mul(&surface.selection));
                let j = model.jacobian(state.q.as_slice(), &mut jacobian, Frame::World)?;
                tau += j.tr_mul(&w);
            }
            sim.step(tau.as_slice())?;
            let tip = sim.tool_pose().translation.vector;
            let normal_force = sim.normal_forces()[0];
            let measured_force = sim.measured_wrench().fixed_rows::<3>(0).dot(&z);
            let time = sim.plant().state().time;
            let force_controlled = contact.is_some();
            if phase == PressPhase::Press {
                peak = peak.max(sim.peak_normal_force());
            }
            if phase == PressPhase::Slide {
                lo = lo.min(normal_force);
                hi = hi.max(normal_force);
                worst = worst.max((normal_force - f.force).abs());
            }
            let slid = contact.map_or(0.0, |(_, at, _)| (tip - at).dot(&x));
            records.push(PressRecord {
                time,
                phase,
                tip_position: tip.into(),
                clearance: -self.plate.penetration(&tip),
                normal_force,
                measured_force,
                force_reference: force_controlled.then_some(force.wrench[2]),
                force_error: force_controlled.then(|| ctl.force_error()[2]),
                slid,
            });
            if contact.is_none() && measured_force > f.contact_threshold {
                // The switch: force control along z_c from the next period on.
                contact = Some((time, tip, measured_force));
                report.contact_at = Some(time);
                ctl.frame = surface;
                ctl.reset();
                // Every physics step's force so far (the impact) counts for the switch.
                peak = peak.max(sim.peak_normal_force());
                sim.reset_peak();
            }
        }
        report.peak_force_at_switch = peak;
        report.slide_force_range = (lo, hi);
        report.slide_force_error = worst;
        report.slid = records.last().map_or(0.0, |r| r.slid);
        Ok(())
    }
}
