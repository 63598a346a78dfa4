//! The stages of the closed loop and the lock-step runner.
//!
//! The stages are separate so the pipeline can put each on its own thread: [`SceneSource`]
//! (render from the robot's state), [`Perception`] (detect and estimate), [`ServoLaw`] (features,
//! interaction matrix, joint velocities) and the [`SimulatedRobot`]. [`ClosedLoop`] runs them one
//! after the other, which is deterministic: the same scenario gives the same records.

use kinesight_camera::Camera;
use kinesight_robot::ik::{IkOptions, IkSolver};
use kinesight_robot::{Frame as JacobianFrame, KinematicsData, Robot as Model};
use kinesight_spatial::{Pose, pose_to_vector};
use nalgebra::{DVector, Matrix6xX, Vector3};
use serde::Serialize;

use super::ScenarioError;
use super::law::ServoLaw;
use super::perception::{Measurement, Perception};
use super::source::{Mounting, SceneSource};
use super::spec::{FaultPolicy, ScenarioSpec};
use crate::plant::PlantConfig;
use crate::robot::{JointCommand, Robot, SimulatedRobot};

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum StopReason {
    /// The image error fell below the threshold.
    Converged,
    /// `stop.max_iterations` frames went by.
    MaxIterations,
    /// Perception lost the features; the robot was commanded to stop at once.
    FeaturesLost {
        /// What perception said.
        reason: String,
    },
    /// The law's Jacobian lost rank (a singular configuration); the robot was stopped.
    SingularLaw {
        /// Its rank.
        rank: usize,
        /// The rank it needs.
        needed: usize,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged => write!(f, "converged"),
            StopReason::MaxIterations => write!(f, "iteration limit reached"),
            StopReason::FeaturesLost { reason } => write!(f, "features lost: {reason}"),
            StopReason::SingularLaw { rank, needed } => {
                write!(f, "singular law: rank {rank} of {needed}")
            }
        }
    }
}

/// One frame of a run (all values from the lock-step loop: identical run to run).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameRecord {
    /// Frame number.
    pub iteration: usize,
    /// Simulation time at the frame (s).
    pub time: f64,
    /// Largest image error against the desired image (pixels).
    pub image_error_px: f64,
    /// `||e||` of the task.
    pub error_norm: f64,
    /// True translation error `|t - t*|` of `camera_from_target` (m).
    pub translation_error: f64,
    /// True rotation error (deg).
    pub rotation_error_deg: f64,
    /// Estimated minus true pose (translation, m) when a tag pose was estimated.
    pub pose_estimate_error: Option<f64>,
    /// Joint positions.
    pub q: Vec<f64>,
    /// Joint velocities commanded by the law.
    pub qd_command: Vec<f64>,
    /// `|qd_cmd - qd|` of the joint-level loop at the frame (rad/s): how well the arm follows
    /// the previous command.
    pub velocity_tracking_error: f64,
    /// Why the arm is held still at this frame (`stop.on_fault = "wait"`), if it is.
    pub held: Option<String>,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// The scenario's name.
    pub name: String,
    /// Frames processed.
    pub iterations: usize,
    /// Why it ended.
    pub stop: StopReason,
    /// Whether it converged.
    pub converged: bool,
    /// Final image error (pixels).
    pub final_image_error_px: f64,
    /// Final true translation error of `camera_from_target` against the desired pose (m).
    pub final_translation_error: f64,
    /// Final true rotation error (deg).
    pub final_rotation_error_deg: f64,
    /// Largest joint-velocity tracking error of the computed-torque loop (rad/s).
    pub max_velocity_tracking_error: f64,
    /// RMS joint-velocity tracking error (rad/s).
    pub rms_velocity_tracking_error: f64,
    /// Plant steps in which a joint stop was hit.
    pub joint_limit_hits: u64,
    /// Every frame.
    pub frames: Vec<FrameRecord>,
}

/// The arm at a frame: what the source renders from and the law needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// Robot time (s).
    pub time: f64,
    /// Joint positions.
    pub q: DVector<f64>,
    /// Joint velocities.
    pub qd: DVector<f64>,
    /// Joint torques applied over the last plant step.
    pub tau: DVector<f64>,
    /// The flange (tool frame) in the world.
    pub world_from_flange: Pose,
    /// The tool Jacobian `eJe` (6 x n, tool frame).
    pub ee_jacobian: Matrix6xX<f64>,
    /// The joint-velocity tracking error of the last plant step (rad/s).
    pub velocity_tracking_error: f64,
}

/// The simulated arm stage: the plant under computed torque, and its forward model.
#[derive(Debug, Clone)]
pub struct Arm {
    /// The plant and its joint-level controller.
    pub robot: SimulatedRobot,
    model: Model,
    kinematics: KinematicsData,
    steps_per_frame: usize,
}

impl Arm {
    /// The state the other stages see.
    pub fn state(&mut self) -> Result<ArmState, ScenarioError> {
        let q = self.robot.state().q.clone();
        let world_from_flange =
            *self.model.forward_kinematics(q.as_slice(), &mut self.kinematics)?;
        let ee_jacobian =
            self.model.jacobian(q.as_slice(), &mut self.kinematics, JacobianFrame::Tool)?.clone();
        let state = self.robot.plant().state();
        Ok(ArmState {
            time: state.time,
            q,
            qd: state.qd.clone(),
            tau: state.tau.clone(),
            world_from_flange,
            ee_jacobian,
            velocity_tracking_error: self.robot.velocity_tracking().last,
        })
    }

    /// Commands joint velocities and lets one frame period pass (the plant's steps).
    pub fn follow(&mut self, qd: &[f64]) -> Result<(), ScenarioError> {
        self.robot.command(JointCommand::Velocity(qd))?;
        for _ in 0..self.steps_per_frame {
            self.robot.step()?;
        }
        Ok(())
    }

    /// Commands joint velocities and lets one plant step pass (real-time loops).
    pub fn step_once(&mut self, qd: Option<&[f64]>) -> Result<(), ScenarioError> {
        if let Some(qd) = qd {
            self.robot.command(JointCommand::Velocity(qd))?;
        }
        self.robot.step()?;
        Ok(())
    }

    /// Plant steps per camera frame.
    pub fn steps_per_frame(&self) -> usize {
        self.steps_per_frame
    }

    /// The robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

/// What the supervisor decided for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Joint velocities to command (zero when the run stops for safety).
    pub qd: DVector<f64>,
    /// The frame's record.
    pub record: FrameRecord,
    /// Why the run ends after this frame, if it does.
    pub stop: Option<StopReason>,
}

/// The per-frame logic around the law: safety stop when the features are lost, saturation,
/// convergence and the iteration limit, and the frame's record.
#[derive(Debug, Clone)]
pub struct Supervisor {
    threshold_px: f64,
    max_iterations: usize,
    max_joint_velocity: Option<Vec<f64>>,
    desired_pose: Pose,
    iteration: usize,
    on_fault: FaultPolicy,
}

impl Supervisor {
    /// Decides the command for a measurement of the frame taken at `arm`, whose true
    /// `camera_from_target` (of the servoed target) is `truth`.
    pub fn decide(
        &mut self,
        law: &mut ServoLaw,
        measurement: &Measurement,
        arm: &ArmState,
        truth: &Pose,
    ) -> Result<Decision, ScenarioError> {
        let (te, re) = pose_error(truth, &self.desired_pose);
        let mut record = FrameRecord {
            iteration: self.iteration,
            time: arm.time,
            image_error_px: law.image_error_px(measurement),
            error_norm: f64::NAN,
            translation_error: te,
            rotation_error_deg: re,
            pose_estimate_error: match measurement {
                Measurement::Tag { camera_from_target, .. } => {
                    Some((camera_from_target.translation.vector - truth.translation.vector).norm())
                }
                _ => None,
            },
            q: arm.q.iter().copied().collect(),
            qd_command: Vec::new(),
            velocity_tracking_error: arm.velocity_tracking_error,
            held: None,
        };
        self.iteration += 1;
        let mut qd = DVector::zeros(arm.q.len());
        let mut stop = None;
        if let Measurement::Lost { reason } = measurement {
            // safety: the arm is commanded to stop within this control period
            stop = Some(StopReason::FeaturesLost { reason: reason.clone() });
        } else {
            qd.copy_from(law.joint_velocities(
                measurement,
                &arm.world_from_flange,
                &arm.ee_jacobian,
            )?);
            if let Some(max) = &self.max_joint_velocity {
                kinesight_servo::saturate_velocities(qd.as_mut_slice(), max);
            }
            record.error_norm = law.task().error().norm();
            let d = law.task().diagnostics();
            if d.rank_deficient {
                // the pseudo-inverse dropped directions: do not move along what is left
                qd.fill(0.0);
                let needed = d.task_dim.min(d.dof).min(6);
                stop = Some(StopReason::SingularLaw { rank: d.rank, needed });
            } else if record.image_error_px < self.threshold_px {
                stop = Some(StopReason::Converged);
                qd.fill(0.0);
            }
        }
        if self.on_fault == FaultPolicy::Wait
            && let Some(fault @ (StopReason::FeaturesLost { .. } | StopReason::SingularLaw { .. })) =
                &stop
        {
            record.held = Some(fault.to_string());
            stop = None;
        }
        if stop.is_none() && self.iteration >= self.max_iterations {
            stop = Some(StopReason::MaxIterations);
        }
        record.qd_command = qd.iter().copied().collect();
        Ok(Decision { qd, record, stop })
    }

    /// Frames decided so far.
    pub fn iterations(&self) -> usize {
        self.iteration
    }
}

/// Every stage of a scenario, for a caller (the pipeline) that runs them on threads.
#[derive(Debug)]
pub struct Stages {
    /// The scenario's name.
    pub name: String,
    /// The camera and scene.
    pub source: SceneSource,
    /// Detector and pose.
    pub perception: Perception,
    /// The visual task.
    pub law: ServoLaw,
    /// Safety, convergence, records.
    pub supervisor: Supervisor,
    /// The arm.
    pub arm: Arm,
    /// The camera's frame period (s).
    pub frame_period: f64,
}

impl Stages {
    /// The report of a run from its records and the arm's statistics.
    pub fn report(&self, frames: Vec<FrameRecord>, stop: StopReason) -> ScenarioReport {
        ScenarioReport::new(&self.name, frames, stop, &self.arm)
    }
}

impl ScenarioReport {
    /// The report of a run from its records and the arm's statistics.
    pub fn new(name: &str, frames: Vec<FrameRecord>, stop: StopReason, arm: &Arm) -> Self {
        let last = frames.last().cloned().unwrap_or(FrameRecord {
            iteration: 0,
            time: 0.0,
            image_error_px: f64::NAN,
            error_norm: f64::NAN,
            translation_error: f64::NAN,
            rotation_error_deg: f64::NAN,
            pose_estimate_error: None,
            q: Vec::new(),
            qd_command: Vec::new(),
            velocity_tracking_error: f64::NAN,
            held: None,
        });
        let tracking = arm.robot.velocity_tracking();
        ScenarioReport {
            name: name.to_string(),
            iterations: frames.len(),
            converged: stop == StopReason::Converged,
            final_image_error_px: last.image_error_px,
            final_translation_error: last.translation_error,
            final_rotation_error_deg: last.rotation_error_deg,
            max_velocity_tracking_error: tracking.max,
            rms_velocity_tracking_error: tracking.rms(),
            joint_limit_hits: arm.robot.plant().events().limit_hits,
            stop,
            frames,
        }
    }
}

/// The stages in lock step on one thread: deterministic, the same records run after run.
#[derive(Debug)]
pub struct ClosedLoop {
    /// The stages.
    pub stages: Stages,
}

impl ClosedLoop {
    /// Checks the scenario ([`ScenarioSpec::validate`]), builds every stage and measures the
    /// desired image.
    pub fn new(spec: &ScenarioSpec, origin: &str) -> Result<Self, ScenarioError> {
        spec.validate(origin)?;
        let model = kinesight_robot::description::load(&spec.robot.file)?;
        if let Some(v) = &spec.robot.max_joint_velocity
            && v.len() != model.dof()
        {
            return Err(ScenarioError::spec(
                origin,
                format!("field `robot.max_joint_velocity`: {} values for {}", v.len(), model.dof()),
            ));
        }
        let camera = Camera::load(&spec.camera.file)?;
        let config = PlantConfig { dt: spec.robot.plant_dt, ..PlantConfig::default() };
        let mut robot = SimulatedRobot::with_computed_torque(
            model.clone(),
            config,
            spec.robot.controller_omega,
        )?;
        let source = SceneSource::new(spec, camera, &model)?;
        let q0 = initial_joints(spec, origin, &model, &source)?;
        robot.set_state(&q0, &vec![0.0; model.dof()])?;
        let mut source = source;
        let mut perception = Perception::new(spec, camera)?;
        let desired_pose = spec.servo.desired.pose();
        let desired_frame = source.render_relative(&desired_pose)?;
        let desired = perception.measure(&desired_frame.image)?;
        let law = ServoLaw::new(spec, camera, desired, source.mounting, model.dof())?;
        let frame_period = 1.0 / spec.camera.frame_rate;
        let steps_per_frame = (frame_period / spec.robot.plant_dt).round() as usize;
        let supervisor = Supervisor {
            threshold_px: spec.stop.feature_error_px,
            max_iterations: spec.stop.max_iterations,
            max_joint_velocity: spec.robot.max_joint_velocity.clone(),
            desired_pose,
            iteration: 0,
            on_fault: spec.stop.on_fault,
        };
        let arm = Arm { robot, kinematics: model.kinematics_data(), model, steps_per_frame };
        Ok(Self {
            stages: Stages {
                name: spec.name.clone(),
                source,
                perception,
                law,
                supervisor,
                arm,
                frame_period,
            },
        })
    }

    /// One frame: render, measure, decide, let the plant follow for one frame period (not
    /// after the last frame).
    pub fn step(&mut self) -> Result<Decision, ScenarioError> {
        let s = &mut self.stages;
        let arm = s.arm.state()?;
        let frame = s.source.render(arm.time, &arm.world_from_flange)?;
        let truth = frame.truth.targets[0].camera_from_target;
        let measurement = s.perception.measure(&frame.image)?;
        let decision = s.supervisor.decide(&mut s.law, &measurement, &arm, &truth)?;
        if !matches!(decision.stop, Some(StopReason::Converged)) {
            s.arm.follow(decision.qd.as_slice())?;
        }
        Ok(decision)
    }

    /// Runs to the end.
    pub fn run(mut self) -> Result<ScenarioReport, ScenarioError> {
        let mut frames = Vec::new();
        let stop = loop {
            let decision = self.step()?;
            frames.push(decision.record);
            if let Some(s) = decision.stop {
                break s;
            }
        };
        Ok(self.stages.report(frames, stop))
    }

    /// Hands the stages over (to run them on threads).
    pub fn into_stages(self) -> Stages {
        self.stages
    }
}

/// `robot.q0`, or the joints where the camera sees target 0 at `robot.start`.
fn initial_joints(
    spec: &ScenarioSpec,
    origin: &str,
    model: &Model,
    source: &SceneSource,
) -> Result<Vec<f64>, ScenarioError> {
    let (q, field) = match (&spec.robot.q0, &spec.robot.start) {
        (Some(q0), _) => (q0.clone(), "robot.q0"),
        (None, Some(start)) => (start.q.clone(), "robot.start.q"),
        (None, None) => {
            return Err(ScenarioError::spec(
                origin,
                "field `robot`: give exactly one of `q0` and `start`",
            ));
        }
    };
    if q.len() != model.dof() {
        return Err(ScenarioError::spec(
            origin,
            format!("field `{field}`: {} values for a robot of {} joints", q.len(), model.dof()),
        ));
    }
    let (Some(start), Mounting::EyeInHand(mount)) = (&spec.robot.start, source.mounting) else {
        return Ok(q);
    };
    let world_from_camera = source.placement(0, 0.0)
        * spec.servo.desired.pose().inverse()
        * start.desired_from_camera.pose();
    let world_from_flange = world_from_camera * mount.flange_from_camera.inverse();
    let mut solver = IkSolver::new(model, IkOptions::default());
    let mut q = q;
    solver.solve(model, &world_from_flange, &mut q).map_err(|e| {
        ScenarioError::spec(origin, format!("field `robot.start`: no joint solution: {e}"))
    })?;
    Ok(q)
}

/// `(|t - t*|, angle of R*^T R in degrees)`.
fn pose_error(actual: &Pose, desired: &Pose) -> (f64, f64) {
    let t = (actual.translation.vector - desired.translation.vector).norm();
    let v = pose_to_vector(&(desired.inverse() * actual));
    (t, Vector3::new(v[3], v[4], v[5]).norm().to_degrees())
}
