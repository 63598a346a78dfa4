//! The scenario file's sections, as serde reads them (`[simulator]`, `[task]`, `[expect]`, ...).

use kinesight_spatial::{Pose, pose_from_translation_theta_u};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::task::{ControlMode, InteractionChoice, JointLimitParams};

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
