//! Feature-level scenarios in TOML: a simulator (free-flying camera or eye-in-hand arm), the
//! initial and desired poses, the task (features built from a 3-D model), the stop rule and
//! the expected results. [`Scenario::run`] runs ViSP's loop (measure, compute the law, apply,
//! stop when `||s - s*||^2` is below the threshold) and [`ScenarioReport::checks`] compares the
//! outcome with the expectations.
//!
//! ```toml
//! name = "V2"
//! [simulator]
//! kind = "free-camera"          # dt = 0.04, max_linear_velocity = 1, max_angular_velocity_deg = 90
//! [initial]                     # camera_from_object (ViSP cMo): translation, theta-u in degrees
//! translation = [0.15, -0.1, 1.0]
//! theta_u_deg = [10, -10, 50]
//! [desired]
//! translation = [0, 0, 0.75]
//! [task]
//! interaction = "current"       # current | desired | mean
//! gain = 0.5                    # or { at_zero = 4, at_infinity = 0.4, slope_at_zero = 30 }
//! [[task.features]]
//! type = "points"
//! points = [[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]
//! [stop]
//! max_iterations = 1000
//! sum_square_below = 1e-4
//! [expect]
//! iterations = 192
//! ```

use std::path::Path;

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, pose_from_translation_theta_u, pose_to_vector};
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ServoError;
use crate::feature::model::{Circle3d, Cylinder3d, Line3d, Sphere3d};
use crate::feature::{
    DepthFeature, EllipseFeature, ImagePoint, LineFeature, MomentFeature, MomentKind, PixelPoint,
    Point3dFeature, PolarPoint, RotationKind, SegmentFeature, Selection, ThetaUFeature,
    TranslationFeature, TranslationKind, VisualFeature, cylinder_limbs,
};
use crate::gain::Gain;
use crate::sim::{ArmCamera, FreeFlyingCamera};
use crate::task::{
    ControlMode, FeatureId, InteractionChoice, Inversion, JointLimitParams, ServoTask,
};

/// A pose `camera_from_object` as translation and theta-u (degrees, or radians with
/// `theta_u`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Translation (m).
    pub translation: [f64; 3],
    /// theta-u in degrees (ViSP's `vpMath::rad(...)` arguments).
    #[serde(default)]
    pub theta_u_deg: [f64; 3],
    /// theta-u in radians (added to `theta_u_deg`, for values given in radians).
    #[serde(default)]
    pub theta_u: [f64; 3],
}

impl PoseSpec {
    /// The pose.
    pub fn pose(&self) -> Pose {
        let tu = Vector3::from(self.theta_u_deg).map(f64::to_radians) + Vector3::from(self.theta_u);
        pose_from_translation_theta_u(Vector3::from(self.translation), tu)
    }
}

fn default_dt() -> f64 {
    0.04
}
fn default_linear() -> f64 {
    1.0
}
fn default_angular() -> f64 {
    90.0
}

/// The simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SimulatorSpec {
    /// ViSP's `vpSimulatorCamera`: `world_from_camera = I` initially, the object at the initial
    /// `camera_from_object`.
    FreeCamera {
        /// Sampling period (s).
        #[serde(default = "default_dt")]
        dt: f64,
        /// Saturation of each linear component (m/s).
        #[serde(default = "default_linear")]
        max_linear_velocity: f64,
        /// Saturation of each angular component (deg/s).
        #[serde(default = "default_angular")]
        max_angular_velocity_deg: f64,
    },
    /// An eye-in-hand arm of `kinesight-robot` (joint-velocity control, [6.5]).
    Arm {
        /// A shipped robot name (`panda`, `puma560`, `rx90`) or a description file.
        robot: String,
        /// Initial joint values.
        q0: Vec<f64>,
        /// The camera pose in the tool frame.
        #[serde(default)]
        ee_from_camera: PoseSpec,
        /// Sampling period (s).
        #[serde(default = "default_dt")]
        dt: f64,
        /// Joint velocity limits (common-factor saturation), if any.
        #[serde(default)]
        max_joint_velocity: Option<Vec<f64>>,
    },
}

/// The gain: a number or the three adaptive parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GainSpec {
    /// Constant.
    Constant(f64),
    /// Adaptive (ViSP's `vpAdaptiveGain(at_zero, at_infinity, slope_at_zero)`).
    Adaptive {
        /// lambda(0).
        at_zero: f64,
        /// lambda(inf).
        at_infinity: f64,
        /// lambda'(0).
        slope_at_zero: f64,
    },
}

fn default_threshold() -> f64 {
    crate::DEFAULT_PINV_THRESHOLD
}

/// How `J1` is inverted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InversionSpec {
    /// Pseudo-inverse.
    #[default]
    PseudoInverse,
    /// Transpose.
    Transpose,
}

/// The task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// `eye-in-hand-camera` (free camera) or `eye-in-hand-joint` (arm, or a free camera with
    /// cVe = eJe = I as ViSP's `EYEINHAND_L_cVe_eJe` examples).
    #[serde(default)]
    pub mode: ControlMode,
    /// Interaction matrix: `current`, `desired` (default, as ViSP), `mean`.
    #[serde(default)]
    pub interaction: InteractionChoice,
    /// `pseudo-inverse` (default) or `transpose`.
    #[serde(default)]
    pub inversion: InversionSpec,
    /// Relative pseudo-inverse threshold.
    #[serde(default = "default_threshold")]
    pub pinv_threshold: f64,
    /// The gain.
    pub gain: GainSpec,
    /// Continuous sequencing (`computeControlLaw(iter * dt)`) with this mu.
    #[serde(default)]
    pub continuous_mu: Option<f64>,
    /// The camera dof the task may use.
    #[serde(default)]
    pub camera_dof: Option<[bool; 6]>,
    /// The features, built from the model at the current and desired poses.
    pub features: Vec<FeatureSpec>,
}

/// A 3-D line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// A point of the line (object frame).
    pub point: [f64; 3],
    /// Its direction.
    pub direction: [f64; 3],
}

/// A feature (or a group of features of one kind) built from a 3-D model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum FeatureSpec {
    /// One normalized image point [6.16] per object point; `desired` overrides s* with
    /// `(x*, y*, Z*)` per point (default: projected at the desired pose).
    Points {
        /// Object points.
        points: Vec<[f64; 3]>,
        /// Explicit desired `(x, y, Z)`.
        #[serde(default)]
        desired: Option<Vec<[f64; 3]>>,
        /// Components of each point to use (0 = x, 1 = y).
        #[serde(default)]
        selection: Option<Vec<usize>>,
    },
    /// Pixel points [6.19] with intrinsics `(fx, fy, cx, cy)`.
    PixelPoints {
        /// Object points.
        points: Vec<[f64; 3]>,
        /// `(fx, fy, cx, cy)`.
        intrinsics: [f64; 4],
    },
    /// Polar image points.
    PolarPoints {
        /// Object points.
        points: Vec<[f64; 3]>,
    },
    /// A 3-D point [6.51]; `desired` overrides s* (camera-frame coordinates).
    Point3d {
        /// The object point.
        point: [f64; 3],
        /// Explicit desired camera-frame point.
        #[serde(default)]
        desired: Option<[f64; 3]>,
        /// Components (0 = X, 1 = Y, 2 = Z).
        #[serde(default)]
        selection: Option<Vec<usize>>,
    },
    /// `log(Z/Z*)` of an object point.
    DepthLog {
        /// The object point.
        point: [f64; 3],
    },
    /// theta-u of `cdRc` or `cRcd`.
    ThetaU {
        /// `cdRc` or `cRcd`.
        rotation: String,
        /// Components (0, 1, 2 = theta u_x, u_y, u_z).
        #[serde(default)]
        selection: Option<Vec<usize>>,
    },
    /// A translation: `cdMc`, `cMcd`, `cMo` or `oMc`.
    Translation {
        /// Which.
        translation: String,
        /// Components.
        #[serde(default)]
        selection: Option<Vec<usize>>,
    },
    /// Image lines (rho, theta) of 3-D lines [6.31].
    Lines {
        /// The lines.
        lines: Vec<LineSpec>,
    },
    /// The two limb lines of a cylinder.
    Cylinder {
        /// A point of the axis.
        point: [f64; 3],
        /// Axis direction.
        direction: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// The ellipse of a circle.
    Circle {
        /// Centre.
        center: [f64; 3],
        /// Normal of its plane.
        normal: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// The ellipse of a sphere (5 features, rank 3).
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// Area and centroid `(a, xg, yg)` of the image of a sphere ([6.34], bearing link [6.88]).
    SphereMoments {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
        /// Desired distance of the sphere centre on the optical axis (default: from the desired
        /// pose).
        #[serde(default)]
        desired_depth: Option<f64>,
    },
    /// Segments between pairs of object points.
    Segments {
        /// Pairs of end points.
        segments: Vec<[[f64; 3]; 2]>,
        /// Normalized variant (ViSP's `setNormalized(true)`).
        #[serde(default)]
        normalized: bool,
    },
    /// Moment features of a planar polygon: any of `a`, `xg`, `yg` (centroid), `alpha`, `an`,
    /// `xn` (normalized centroid).
    PolygonMoments {
        /// Vertices (object frame, coplanar).
        vertices: Vec<[f64; 3]>,
        /// Which features.
        features: Vec<String>,
        /// Desired depth Z* for `an`, `xn`.
        #[serde(default)]
        desired_depth: Option<f64>,
    },
}

/// A secondary task added to the primary command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecondarySpec {
    /// The desired secondary motion (ViSP's `de2dt`), n components.
    #[serde(default)]
    pub de2dt: Option<Vec<f64>>,
    /// Start once `||s - s*||^2` fell below this (latched).
    #[serde(default)]
    pub start_when_sum_square_below: Option<f64>,
    /// Start after this iteration.
    #[serde(default)]
    pub start_after_iteration: Option<usize>,
    /// Use the large projection operator.
    #[serde(default)]
    pub large_projection: bool,
    /// ViSP's joint-limit avoidance (arm only), with these parameters.
    #[serde(default)]
    pub joint_limit_avoidance: Option<JointLimitParams>,
}

/// When to stop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    /// Iteration budget.
    pub max_iterations: usize,
    /// Stop when `||s - s*||^2` is below this (checked after the command is applied, with the
    /// error it was computed from, as ViSP's examples do).
    #[serde(default)]
    pub sum_square_below: Option<f64>,
}

fn default_percent() -> f64 {
    5.0
}
fn default_pose_tol_m() -> f64 {
    1e-3
}
fn default_pose_tol_deg() -> f64 {
    0.1
}

/// Expected results.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectSpec {
    /// The final `||s - s*||^2` must be below this.
    #[serde(default)]
    pub final_sum_square_below: Option<f64>,
    /// The reference iteration count (number of control law computations until the stop).
    #[serde(default)]
    pub iterations: Option<usize>,
    /// Tolerance on the iteration count, percent.
    #[serde(default = "default_percent")]
    pub iterations_tolerance_percent: f64,
    /// Reference `||s - s*||^2` at given iterations (0 = the first computation).
    #[serde(default)]
    pub sum_square_at: Vec<(usize, f64)>,
    /// Tolerance on those, percent.
    #[serde(default = "default_percent")]
    pub sum_square_tolerance_percent: f64,
    /// The final `camera_from_object`.
    #[serde(default)]
    pub final_pose: Option<PoseSpec>,
    /// Tolerance on the final translation (m).
    #[serde(default = "default_pose_tol_m")]
    pub final_pose_tolerance_m: f64,
    /// Tolerance on the final rotation (deg).
    #[serde(default = "default_pose_tol_deg")]
    pub final_pose_tolerance_deg: f64,
    /// `||s - s*||^2` must not increase from this iteration on.
    #[serde(default)]
    pub monotone_from: Option<usize>,
    /// The first command (the law's output at iteration 0).
    #[serde(default)]
    pub first_command: Option<Vec<f64>>,
    /// Tolerance on the first command (absolute).
    #[serde(default)]
    pub first_command_tolerance: Option<f64>,
    /// The final command.
    #[serde(default)]
    pub final_command: Option<Vec<f64>>,
    /// Tolerance on the final command (absolute).
    #[serde(default)]
    pub final_command_tolerance: Option<f64>,
    /// The final translation of `camera_from_object` (when the rotation is not determined by
    /// the features), within `final_pose_tolerance_m`.
    #[serde(default)]
    pub final_translation: Option<[f64; 3]>,
    /// Arm only: the joints must stay at least this far (rad or m) inside their limits.
    #[serde(default)]
    pub min_joint_limit_margin: Option<f64>,
    /// A case that is known not to meet its reference: the reason. The scenario then passes
    /// only if some check fails (so that a fix is noticed).
    #[serde(default)]
    pub known_failure: Option<String>,
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (V1, V2, ...).
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Where the reference comes from.
    #[serde(default)]
    pub reference: String,
    /// The simulator.
    pub simulator: SimulatorSpec,
    /// The initial `camera_from_object`.
    pub initial: PoseSpec,
    /// The desired `camera_from_object` (for the desired features).
    pub desired: PoseSpec,
    /// The task.
    pub task: TaskSpec,
    /// An optional secondary task.
    #[serde(default)]
    pub secondary: Option<SecondarySpec>,
    /// The stop rule.
    pub stop: StopSpec,
    /// The expectations.
    #[serde(default)]
    pub expect: ExpectSpec,
}

/// One expectation and its outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What was checked.
    pub name: String,
    /// Whether it holds.
    pub passed: bool,
    /// Measured vs expected.
    pub detail: String,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// Scenario name.
    pub name: String,
    /// The number of iterations run (control law computations), the last one being the first
    /// whose error met the stop threshold. (ViSP's tutorials print the 0-based index of that
    /// iteration, one less.)
    pub iterations: usize,
    /// Whether the stop threshold was met.
    pub converged: bool,
    /// The last `||s - s*||^2`.
    pub final_sum_square: f64,
    /// The last `||s - s*||`.
    pub final_error_norm: f64,
    /// The final `camera_from_object` as `(t, theta-u)` (m, rad).
    pub final_pose: [f64; 6],
    /// The final theta-u in degrees.
    pub final_theta_u_deg: [f64; 3],
    /// The first command (iteration 0).
    pub first_command: Vec<f64>,
    /// The last command.
    pub final_command: Vec<f64>,
    /// The smallest rank of J1 seen.
    pub min_rank: usize,
    /// The largest condition number of J1 seen.
    pub max_condition_number: f64,
    /// `||s - s*||^2` per iteration.
    #[serde(skip)]
    pub sum_square_history: Vec<f64>,
    /// Arm only: the smallest distance of a joint to its limits over the run.
    pub min_joint_limit_margin: Option<f64>,
    /// The expectations and their outcome.
    pub checks: Vec<Check>,
    /// Set for a case known not to meet its reference (the reason).
    pub known_failure: Option<String>,
}

impl ScenarioReport {
    /// Whether every expectation holds (for a known failure: whether it still fails).
    pub fn passed(&self) -> bool {
        let all = self.checks.iter().all(|c| c.passed);
        if self.known_failure.is_some() { !all } else { all }
    }
}

impl std::fmt::Display for ScenarioReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = &self.final_pose;
        writeln!(
            f,
            "scenario {}: {} after {} iterations",
            self.name,
            if self.converged { "converged" } else { "stopped" },
            self.iterations
        )?;
        writeln!(
            f,
            "  final ||s - s*||^2 = {:.6e} (||s - s*|| = {:.6e})",
            self.final_sum_square, self.final_error_norm
        )?;
        writeln!(
            f,
            "  final cMo: t = ({:.6}, {:.6}, {:.6}) m, theta-u = ({:.4}, {:.4}, {:.4}) deg",
            p[0],
            p[1],
            p[2],
            self.final_theta_u_deg[0],
            self.final_theta_u_deg[1],
            self.final_theta_u_deg[2]
        )?;
        writeln!(
            f,
            "  min rank {}, max condition number {:.3e}",
            self.min_rank, self.max_condition_number
        )?;
        if let Some(m) = self.min_joint_limit_margin {
            writeln!(f, "  smallest joint-limit margin {m:.4}")?;
        }
        for c in &self.checks {
            writeln!(f, "  [{}] {}: {}", if c.passed { "ok" } else { "FAIL" }, c.name, c.detail)?;
        }
        if let Some(why) = &self.known_failure {
            writeln!(f, "  known not to meet its reference: {why}")?;
        }
        Ok(())
    }
}

fn bad(path: &str, message: impl Into<String>) -> ServoError {
    ServoError::Scenario { path: path.to_string(), message: message.into() }
}

impl Scenario {
    /// Reads a scenario file; errors name the file and the field.
    pub fn from_file(path: &Path) -> Result<Scenario, ServoError> {
        let p = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| bad(&p, format!("cannot read: {e}")))?;
        Self::from_toml_str(&text, &p)
    }

    /// Parses a scenario; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ServoError> {
        let s: Scenario = toml::from_str(text).map_err(|e| bad(origin, e.to_string()))?;
        s.validate(origin)?;
        Ok(s)
    }

    fn validate(&self, origin: &str) -> Result<(), ServoError> {
        if self.task.features.is_empty() {
            return Err(bad(origin, "task.features: at least one feature is needed"));
        }
        if self.stop.max_iterations == 0 {
            return Err(bad(origin, "stop.max_iterations: must be > 0"));
        }
        if let SimulatorSpec::Arm { .. } = self.simulator
            && self.task.mode == ControlMode::EyeInHandCamera
        {
            return Err(bad(
                origin,
                "task.mode: an arm simulator needs mode = \"eye-in-hand-joint\"",
            ));
        }
        if !matches!(self.task.mode, ControlMode::EyeInHandCamera | ControlMode::EyeInHandJoint) {
            return Err(bad(
                origin,
                "task.mode: scenarios run eye-in-hand-camera or eye-in-hand-joint",
            ));
        }
        Ok(())
    }

    /// Runs the scenario.
    pub fn run(&self) -> Result<ScenarioReport, ServoError> {
        let origin = self.name.as_str();
        let desired_pose = self.desired.pose();
        let initial_pose = self.initial.pose();
        let mut sim = match &self.simulator {
            SimulatorSpec::FreeCamera { dt, max_linear_velocity, max_angular_velocity_deg } => {
                let mut c = FreeFlyingCamera::new(Pose::identity());
                c.dt = *dt;
                c.max_linear = *max_linear_velocity;
                c.max_angular = max_angular_velocity_deg.to_radians();
                Sim::Free { camera: c, world_from_object: initial_pose }
            }
            SimulatorSpec::Arm { robot, q0, ee_from_camera, dt, max_joint_velocity } => {
                let robot = kinesight_robot::description::load(robot)?;
                let mut arm = ArmCamera::new(robot, q0, ee_from_camera.pose(), *dt)?;
                arm.max_joint_velocity = max_joint_velocity.clone();
                let w_c = arm.world_from_camera()?;
                Sim::Arm { world_from_object: w_c * initial_pose, arm: Box::new(arm) }
            }
        };
        let dt = sim.dt();
        let mut task = ServoTask::new(self.task.mode);
        task.set_interaction(self.task.interaction);
        task.set_inversion(match self.task.inversion {
            InversionSpec::PseudoInverse => {
                Inversion::PseudoInverse { threshold: self.task.pinv_threshold }
            }
            InversionSpec::Transpose => Inversion::Transpose,
        })?;
        task.set_gain(match self.task.gain {
            GainSpec::Constant(c) => Gain::constant(c)?,
            GainSpec::Adaptive { at_zero, at_infinity, slope_at_zero } => {
                Gain::adaptive(at_zero, at_infinity, slope_at_zero)?
            }
        });
        if let Some(mu) = self.task.continuous_mu {
            task.set_mu(mu)?;
        }
        if let Some(dof) = self.task.camera_dof {
            task.set_camera_dof(dof);
        }
        if let Sim::Free { .. } = sim
            && self.task.mode == ControlMode::EyeInHandJoint
        {
            // ViSP's EYEINHAND_L_cVe_eJe examples with the free camera: cVe = eJe = I
            task.set_camera_from_ee(nalgebra::Matrix6::identity());
            task.set_ee_jacobian(&nalgebra::DMatrix::identity(6, 6))?;
        }
        if let Sim::Arm { arm, .. } = &mut sim {
            task.set_camera_from_ee(arm.camera_from_ee_twist());
            let j = arm.ee_jacobian()?.clone();
            task.set_ee_jacobian(&j)?;
        }
        let camera_from_object = sim.camera_from_object()?;
        let mut ids: Vec<Vec<FeatureId>> = Vec::new();
        for (k, spec) in self.task.features.iter().enumerate() {
            let current = build(spec, &camera_from_object, &desired_pose)
                .map_err(|e| bad(origin, format!("task.features[{k}]: {e}")))?;
            let desired = build_desired(spec, &desired_pose)
                .map_err(|e| bad(origin, format!("task.features[{k}] (desired): {e}")))?;
            let selection = spec_selection(spec);
            let mut group = Vec::new();
            for (c, d) in current.into_iter().zip(desired) {
                group.push(
                    task.add_feature(c, d, selection)
                        .map_err(|e| bad(origin, format!("task.features[{k}]: {e}")))?,
                );
            }
            ids.push(group);
        }
        let n = task.dof()?;
        let secondary_de2dt = match &self.secondary {
            Some(SecondarySpec { de2dt: Some(d), .. }) if d.len() != n => {
                return Err(bad(
                    origin,
                    format!("secondary.de2dt: {} components for {n} dof", d.len()),
                ));
            }
            Some(SecondarySpec { de2dt: Some(d), .. }) => Some(d.clone()),
            _ => None,
        };
        let mut secondary_on = false;
        let mut history = Vec::new();
        let mut converged = false;
        let mut iterations = 0;
        let mut min_rank = usize::MAX;
        let mut first_command = Vec::new();
        let mut max_cond = 0.0f64;
        let mut command = DVector::zeros(n);
        let mut prev_q: Option<DVector<f64>> = None;
        let mut margin: Option<f64> = None;
        for iter in 0..self.stop.max_iterations {
            if let Sim::Arm { arm, .. } = &sim {
                let (lo, hi) = arm.joint_limits();
                let m = arm
                    .joints()
                    .iter()
                    .zip(lo.iter().zip(&hi))
                    .map(|(q, (l, h))| (q - l).min(h - q))
                    .fold(f64::INFINITY, f64::min);
                margin = Some(margin.map_or(m, |x: f64| x.min(m)));
            }
            iterations = iter + 1;
            let c_m_o = sim.camera_from_object()?;
            for (spec, group) in self.task.features.iter().zip(&ids) {
                let fs = build(spec, &c_m_o, &desired_pose)
                    .map_err(|e| bad(origin, format!("iteration {iter}: {e}")))?;
                for (f, id) in fs.into_iter().zip(group) {
                    task.set_current(*id, f)?;
                }
            }
            if let Sim::Arm { arm, .. } = &mut sim {
                let j = arm.ee_jacobian()?;
                task.set_ee_jacobian(j)?;
            }
            let v = match self.task.continuous_mu {
                Some(_) => task.compute_control_law_at(iter as f64 * dt)?,
                None => task.compute_control_law()?,
            };
            command.copy_from(v);
            if iter == 0 {
                first_command = command.iter().copied().collect();
            }
            let d = task.diagnostics().clone();
            min_rank = min_rank.min(d.rank);
            max_cond = max_cond.max(d.condition_number);
            history.push(d.error_sum_square);
            if let Some(sec) = &self.secondary {
                let start = sec.start_when_sum_square_below.is_some_and(|t| d.error_sum_square < t)
                    || sec.start_after_iteration.is_some_and(|i| iter > i)
                    || (sec.start_when_sum_square_below.is_none()
                        && sec.start_after_iteration.is_none());
                secondary_on |= start;
                if secondary_on {
                    if let Some(de2dt) = &secondary_de2dt {
                        let s = task.secondary_task(de2dt, sec.large_projection)?;
                        command += s;
                    }
                    if let (Some(params), Sim::Arm { arm, .. }) = (sec.joint_limit_avoidance, &sim)
                    {
                        let q = arm.joints().clone();
                        let dq = match &prev_q {
                            Some(p) => (&q - p) / dt,
                            None => DVector::zeros(n),
                        };
                        let (qmin, qmax) = arm.joint_limits();
                        let s = task.joint_limit_avoidance(
                            q.as_slice(),
                            dq.as_slice(),
                            &qmin,
                            &qmax,
                            params,
                        )?;
                        command += s;
                    }
                }
            }
            if let Sim::Arm { arm, .. } = &sim {
                prev_q = Some(arm.joints().clone());
            }
            sim.apply(&command)?;
            if let Some(t) = self.stop.sum_square_below
                && d.error_sum_square < t
            {
                converged = true;
                break;
            }
        }
        let final_c_m_o = sim.camera_from_object()?;
        let pv = pose_to_vector(&final_c_m_o);
        let final_sum_square = *history.last().unwrap_or(&f64::NAN);
        let mut report = ScenarioReport {
            name: self.name.clone(),
            iterations,
            converged,
            final_sum_square,
            final_error_norm: final_sum_square.sqrt(),
            final_pose: [pv[0], pv[1], pv[2], pv[3], pv[4], pv[5]],
            final_theta_u_deg: [pv[3].to_degrees(), pv[4].to_degrees(), pv[5].to_degrees()],
            first_command,
            final_command: command.iter().copied().collect(),
            min_rank,
            max_condition_number: max_cond,
            sum_square_history: history,
            min_joint_limit_margin: margin,
            checks: Vec::new(),
            known_failure: self.expect.known_failure.clone(),
        };
        report.checks = self.check(&report, &final_c_m_o);
        Ok(report)
    }

    fn check(&self, r: &ScenarioReport, final_c_m_o: &Pose) -> Vec<Check> {
        let e = &self.expect;
        let mut out = Vec::new();
        if let Some(t) = self.stop.sum_square_below {
            out.push(Check {
                name: "convergence".into(),
                passed: r.converged,
                detail: format!(
                    "||s - s*||^2 = {:.3e} (threshold {t:.1e}) after {} iterations",
                    r.final_sum_square, r.iterations
                ),
            });
        }
        if let Some(t) = e.final_sum_square_below {
            out.push(Check {
                name: "final error".into(),
                passed: r.final_sum_square < t,
                detail: format!("||s - s*||^2 = {:.3e} < {t:.1e}", r.final_sum_square),
            });
        }
        if let Some(n) = e.iterations {
            let dev = 100.0 * (r.iterations as f64 - n as f64).abs() / n as f64;
            out.push(Check {
                name: "iteration count".into(),
                passed: dev <= e.iterations_tolerance_percent,
                detail: format!(
                    "{} vs reference {n} ({dev:.1}% off, tolerance {}%)",
                    r.iterations, e.iterations_tolerance_percent
                ),
            });
        }
        for &(k, v) in &e.sum_square_at {
            let got = r.sum_square_history.get(k).copied().unwrap_or(f64::NAN);
            let dev = 100.0 * (got - v).abs() / v.abs();
            out.push(Check {
                name: format!("||s - s*||^2 at iteration {k}"),
                passed: dev <= e.sum_square_tolerance_percent,
                detail: format!("{got:.5e} vs reference {v:.5e} ({dev:.2}% off)"),
            });
        }
        if let Some(p) = &e.final_pose {
            let want = p.pose();
            let dt = (final_c_m_o.translation.vector - want.translation.vector).norm();
            let dr = kinesight_spatial::theta_u(&(want.rotation.inverse() * final_c_m_o.rotation))
                .norm()
                .to_degrees();
            out.push(Check {
                name: "final pose".into(),
                passed: dt <= e.final_pose_tolerance_m && dr <= e.final_pose_tolerance_deg,
                detail: format!("{dt:.2e} m and {dr:.2e} deg from the expected cMo"),
            });
        }
        if let Some(t) = e.final_translation {
            let dt = (final_c_m_o.translation.vector - Vector3::from(t)).norm();
            out.push(Check {
                name: "final translation".into(),
                passed: dt <= e.final_pose_tolerance_m,
                detail: format!(
                    "{dt:.2e} m from the expected c_t_o (tolerance {:.1e})",
                    e.final_pose_tolerance_m
                ),
            });
        }
        if let Some(want) = e.min_joint_limit_margin {
            let got = r.min_joint_limit_margin.unwrap_or(f64::NAN);
            out.push(Check {
                name: "joint limits".into(),
                passed: got >= want,
                detail: format!("smallest margin {got:.4} (required {want})"),
            });
        }
        if let Some(from) = e.monotone_from {
            let h = &r.sum_square_history;
            let bad_at = (from.max(1)..h.len()).find(|&k| h[k] > h[k - 1] * (1.0 + 1e-9) + 1e-300);
            out.push(Check {
                name: format!("monotone decrease from iteration {from}"),
                passed: bad_at.is_none(),
                detail: match bad_at {
                    None => "||s - s*||^2 never increases".into(),
                    Some(k) => {
                        format!("increases at iteration {k}: {:.3e} -> {:.3e}", h[k - 1], h[k])
                    }
                },
            });
        }
        if let Some(want) = &e.first_command {
            let tol = e.first_command_tolerance.unwrap_or(1e-9);
            out.push(command_check("first command", &r.first_command, want, tol));
        }
        if let Some(want) = &e.final_command {
            let tol = e.final_command_tolerance.unwrap_or(1e-3);
            out.push(command_check("final command", &r.final_command, want, tol));
        }
        out
    }
}

/// A command against its expected value, component by component within `tol`.
fn command_check(name: &str, got: &[f64], want: &[f64], tol: f64) -> Check {
    let dev = want.iter().zip(got).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    Check {
        name: name.into(),
        passed: want.len() == got.len() && dev <= tol,
        detail: format!("{got:?} vs {want:?} (max deviation {dev:.2e}, tolerance {tol:.1e})"),
    }
}

enum Sim {
    Free { camera: FreeFlyingCamera, world_from_object: Pose },
    Arm { arm: Box<ArmCamera>, world_from_object: Pose },
}

impl Sim {
    fn dt(&self) -> f64 {
        match self {
            Sim::Free { camera, .. } => camera.dt,
            Sim::Arm { arm, .. } => arm.dt,
        }
    }
    fn camera_from_object(&mut self) -> Result<Pose, ServoError> {
        match self {
            Sim::Free { camera, world_from_object } => {
                Ok(camera.world_from_camera.inverse() * *world_from_object)
            }
            Sim::Arm { arm, world_from_object } => {
                Ok(arm.world_from_camera()?.inverse() * *world_from_object)
            }
        }
    }
    fn apply(&mut self, v: &DVector<f64>) -> Result<(), ServoError> {
        match self {
            Sim::Free { camera, .. } => {
                if v.len() != 6 {
                    return Err(ServoError::Dimension {
                        what: "camera twist",
                        expected: 6,
                        got: v.len(),
                    });
                }
                camera.apply(&kinesight_spatial::Twist::from_column_slice(v.as_slice()))?;
            }
            Sim::Arm { arm, .. } => {
                arm.apply(v)?;
            }
        }
        Ok(())
    }
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn spec_selection(spec: &FeatureSpec) -> Selection {
    match spec {
        FeatureSpec::Points { selection: Some(s), .. }
        | FeatureSpec::Point3d { selection: Some(s), .. }
        | FeatureSpec::ThetaU { selection: Some(s), .. }
        | FeatureSpec::Translation { selection: Some(s), .. } => Selection::of(s),
        _ => Selection::ALL,
    }
}

fn rotation_kind(s: &str) -> Result<RotationKind, ServoError> {
    match s {
        "cdRc" => Ok(RotationKind::DesiredFromCurrent),
        "cRcd" => Ok(RotationKind::CurrentFromDesired),
        other => Err(ServoError::InvalidParameter {
            name: "rotation",
            reason: format!("{other:?}: expected \"cdRc\" or \"cRcd\""),
        }),
    }
}

fn translation_kind(s: &str) -> Result<TranslationKind, ServoError> {
    match s {
        "cdMc" => Ok(TranslationKind::DesiredFromCurrent),
        "cMcd" => Ok(TranslationKind::CurrentFromDesired),
        "cMo" => Ok(TranslationKind::ObjectInCamera),
        "oMc" => Ok(TranslationKind::CameraInObject),
        other => Err(ServoError::InvalidParameter {
            name: "translation",
            reason: format!("{other:?}: expected \"cdMc\", \"cMcd\", \"cMo\" or \"oMc\""),
        }),
    }
}

fn sphere_moment_features(
    c_m_o: &Pose,
    center: &[f64; 3],
    radius: f64,
) -> Result<Vec<VisualFeature>, ServoError> {
    let e = EllipseFeature::from_sphere(c_m_o, &Sphere3d { center: v3(center), radius })?;
    let m = e.moments()?;
    Ok(vec![
        MomentFeature::new(MomentKind::Area, m, e.plane)?.into(),
        MomentFeature::new(MomentKind::Centroid, m, e.plane)?.into(),
    ])
}

fn polygon_kinds(
    features: &[String],
    vertices: &[Vector3<f64>],
    desired_pose: &Pose,
    desired_depth: Option<f64>,
) -> Result<Vec<MomentKind>, ServoError> {
    let need_desired = features.iter().any(|f| f == "an" || f == "xn");
    let (area_desired, depth_desired) = if need_desired {
        let z = desired_depth.ok_or(ServoError::InvalidParameter {
            name: "desired_depth",
            reason: "needed by an / xn".into(),
        })?;
        let (m, _) = crate::feature::ImageMoments::from_polygon_model(desired_pose, vertices, 3)?;
        (m.area(), z)
    } else {
        (1.0, 1.0)
    };
    features
        .iter()
        .map(|f| match f.as_str() {
            "a" => Ok(MomentKind::Area),
            "xg" => Ok(MomentKind::Centroid),
            "alpha" => Ok(MomentKind::Orientation),
            "an" => Ok(MomentKind::AreaNormalized { area_desired, depth_desired }),
            "xn" => Ok(MomentKind::CentroidNormalized { area_desired, depth_desired }),
            other => Err(ServoError::InvalidParameter {
                name: "polygon moment feature",
                reason: format!("{other:?}: expected a, xg, alpha, an or xn"),
            }),
        })
        .collect()
}

/// The features of a spec seen from `c_m_o` (the desired pose is needed by the
/// displacement-based features).
fn build(
    spec: &FeatureSpec,
    c_m_o: &Pose,
    desired_pose: &Pose,
) -> Result<Vec<VisualFeature>, ServoError> {
    Ok(match spec {
        FeatureSpec::Points { points, .. } => points
            .iter()
            .map(|p| ImagePoint::from_model(c_m_o, &v3(p)).map(Into::into))
            .collect::<Result<_, _>>()?,
        FeatureSpec::PixelPoints { points, intrinsics } => {
            let k = Intrinsics::new(intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3]);
            points
                .iter()
                .map(|p| PixelPoint::from_model(c_m_o, &v3(p), k).map(Into::into))
                .collect::<Result<_, _>>()?
        }
        FeatureSpec::PolarPoints { points } => points
            .iter()
            .map(|p| PolarPoint::from_model(c_m_o, &v3(p)).map(Into::into))
            .collect::<Result<_, _>>()?,
        FeatureSpec::Point3d { point, .. } => {
            vec![Point3dFeature::from_model(c_m_o, &v3(point))?.into()]
        }
        FeatureSpec::DepthLog { point } => {
            let zd = (desired_pose.rotation * v3(point) + desired_pose.translation.vector).z;
            vec![DepthFeature::from_model(c_m_o, &v3(point), zd)?.into()]
        }
        FeatureSpec::ThetaU { rotation, .. } => {
            vec![ThetaUFeature::from_model(rotation_kind(rotation)?, c_m_o, desired_pose)?.into()]
        }
        FeatureSpec::Translation { translation, .. } => {
            vec![
                TranslationFeature::from_model(
                    translation_kind(translation)?,
                    c_m_o,
                    desired_pose,
                )?
                .into(),
            ]
        }
        FeatureSpec::Lines { lines } => lines
            .iter()
            .map(|l| {
                LineFeature::from_model(c_m_o, &Line3d::new(v3(&l.point), v3(&l.direction))?)
                    .map(Into::into)
            })
            .collect::<Result<_, _>>()?,
        FeatureSpec::Cylinder { point, direction, radius } => {
            let [a, b] = cylinder_limbs(
                c_m_o,
                &Cylinder3d { point: v3(point), direction: v3(direction), radius: *radius },
            )?;
            vec![a.into(), b.into()]
        }
        FeatureSpec::Circle { center, normal, radius } => {
            vec![
                EllipseFeature::from_circle(
                    c_m_o,
                    &Circle3d { center: v3(center), normal: v3(normal), radius: *radius },
                )?
                .into(),
            ]
        }
        FeatureSpec::Sphere { center, radius } => vec![
            EllipseFeature::from_sphere(c_m_o, &Sphere3d { center: v3(center), radius: *radius })?
                .into(),
        ],
        FeatureSpec::SphereMoments { center, radius, .. } => {
            sphere_moment_features(c_m_o, center, *radius)?
        }
        FeatureSpec::Segments { segments, normalized } => segments
            .iter()
            .map(|[a, b]| {
                SegmentFeature::from_model(c_m_o, &v3(a), &v3(b), *normalized).map(Into::into)
            })
            .collect::<Result<_, _>>()?,
        FeatureSpec::PolygonMoments { vertices, features, desired_depth } => {
            let vs: Vec<Vector3<f64>> = vertices.iter().map(v3).collect();
            let kinds = polygon_kinds(features, &vs, desired_pose, *desired_depth)?;
            kinds
                .into_iter()
                .map(|k| MomentFeature::from_polygon_model(k, c_m_o, &vs).map(Into::into))
                .collect::<Result<_, _>>()?
        }
    })
}

/// The desired features of a spec.
fn build_desired(
    spec: &FeatureSpec,
    desired_pose: &Pose,
) -> Result<Vec<VisualFeature>, ServoError> {
    Ok(match spec {
        FeatureSpec::Points { desired: Some(d), points, .. } => {
            if d.len() != points.len() {
                return Err(ServoError::Dimension {
                    what: "desired points",
                    expected: points.len(),
                    got: d.len(),
                });
            }
            d.iter()
                .map(|p| ImagePoint::new(p[0], p[1], p[2]).map(Into::into))
                .collect::<Result<_, _>>()?
        }
        FeatureSpec::Point3d { desired: Some(d), .. } => vec![Point3dFeature::new(v3(d))?.into()],
        FeatureSpec::DepthLog { point } => {
            let p = ImagePoint::from_model(desired_pose, &v3(point))?;
            vec![DepthFeature::desired(p.x, p.y, p.z)?.into()]
        }
        FeatureSpec::ThetaU { rotation, .. } => {
            vec![ThetaUFeature::zero(rotation_kind(rotation)?).into()]
        }
        FeatureSpec::Translation { translation, .. } => {
            let kind = translation_kind(translation)?;
            match kind {
                TranslationKind::DesiredFromCurrent | TranslationKind::CurrentFromDesired => {
                    vec![TranslationFeature::zero(kind).into()]
                }
                _ => vec![TranslationFeature::from_model(kind, desired_pose, desired_pose)?.into()],
            }
        }
        FeatureSpec::SphereMoments { center, radius, desired_depth: Some(z) } => {
            // the sphere centred on the optical axis at distance z
            let pose = Pose::from_parts(
                nalgebra::Translation3::new(0.0, 0.0, *z)
                    * nalgebra::Translation3::from(-v3(center)),
                nalgebra::Rotation3::identity(),
            );
            sphere_moment_features(&pose, center, *radius)?
        }
        other => build(other, desired_pose, desired_pose)?,
    })
}
