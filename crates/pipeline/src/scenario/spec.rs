//! The scenario file: what is simulated, what is servoed, when to stop.

use kinesight_servo::scenario::{GainSpec, PoseSpec};
pub use kinesight_servo::stage::FeatureKind;
use kinesight_servo::task::InteractionChoice;
use serde::{Deserialize, Serialize};

use super::ScenarioError;
pub use crate::supervisor::FaultPolicy;

/// A closed-loop, image-based scenario (one TOML file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name (reports, recordings).
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The arm and its joint-level controller.
    pub robot: RobotSpec,
    /// The camera, where it is mounted and how its images are degraded.
    pub camera: CameraSpec,
    /// The scene's targets (at least one).
    pub targets: Vec<TargetSpec>,
    /// The visual task.
    pub servo: ServoSpec,
    /// When the run ends.
    pub stop: StopSpec,
}

/// The simulated arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// A shipped robot name (`puma560`, `panda`, `rx90`) or a description file.
    pub file: String,
    /// Initial joint values (rad or m). Give this or `start`.
    #[serde(default)]
    pub q0: Option<Vec<f64>>,
    /// Eye-in-hand: start with the camera displaced from its desired pose, the joints found by
    /// numeric inverse kinematics from `start.q`.
    #[serde(default)]
    pub start: Option<StartSpec>,
    /// Plant integration step (s); 1 kHz by default.
    #[serde(default = "default_plant_dt")]
    pub plant_dt: f64,
    /// The joint-level controller between the law's joint velocities and the torques:
    /// `computed-torque` (default, [5.12]) or `pd-gravity` (PD + gravity compensation), both on
    /// the exact model.
    #[serde(default)]
    pub controller: ControllerKind,
    /// Natural frequency of the joint-level loop (rad/s), critically damped.
    #[serde(default = "default_omega")]
    pub controller_omega: f64,
    /// Joint velocity limits for the servo's commands (rad/s or m/s); none by default.
    #[serde(default)]
    pub max_joint_velocity: Option<Vec<f64>>,
}

fn default_plant_dt() -> f64 {
    0.001
}
fn default_omega() -> f64 {
    40.0
}

/// The joint-level controller of the simulated arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Computed torque [5.12], its friction estimate at the reference velocity.
    #[default]
    ComputedTorque,
    /// PD with gravity compensation.
    PdGravity,
}

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mount {
    /// On the flange, through `flange_from_camera` (the target is fixed in the world).
    #[default]
    EyeInHand,
    /// Fixed in the world at `world_from_camera`, observing a target on the flange.
    EyeToHand,
}

/// The camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// A shipped camera name (calib/cameras) or a YAML file.
    pub file: String,
    /// Eye-in-hand (default) or eye-to-hand.
    #[serde(default)]
    pub mount: Mount,
    /// Eye-in-hand: the camera in the flange frame (the hand-eye transform).
    #[serde(default)]
    pub flange_from_camera: Option<PoseSpec>,
    /// Eye-to-hand: the camera in the world frame. Give this or `seen_from`.
    #[serde(default)]
    pub world_from_camera: Option<PoseSpec>,
    /// Eye-to-hand: place the camera where it sees the first target at `camera_from_target` when
    /// the arm is at joints `q`.
    #[serde(default)]
    pub seen_from: Option<SeenFrom>,
    /// Frames per second; the plant runs `1 / (frame_rate * plant_dt)` steps per frame.
    #[serde(default = "default_frame_rate")]
    pub frame_rate: f64,
    /// Standard deviation of the additive Gaussian image noise (gray levels).
    #[serde(default)]
    pub noise_sigma: f64,
    /// Seed of the image noise.
    #[serde(default)]
    pub seed: u64,
}

fn default_frame_rate() -> f64 {
    25.0
}

/// A planar target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// What is drawn.
    pub pattern: PatternSpec,
    /// Eye-in-hand: the target in the world frame; eye-to-hand: in the flange frame. Give this
    /// or `seen_from`.
    #[serde(default)]
    pub pose: Option<PoseSpec>,
    /// Eye-in-hand: place the target where the camera sees it at `camera_from_target` when the
    /// arm is at joints `q` (a reachable goal by construction).
    #[serde(default)]
    pub seen_from: Option<SeenFrom>,
    /// A constant twist of the target (world frame, `[v; omega]`), for tracking scenarios.
    #[serde(default)]
    pub velocity: Option<[f64; 6]>,
}

/// A start given by the camera's displacement from its desired pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// Where the inverse kinematics starts.
    pub q: Vec<f64>,
    /// The start camera pose in the desired camera frame (ViSP's `cdMc`).
    pub desired_from_camera: PoseSpec,
}

/// A target placement by what the camera sees at a joint configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeenFrom {
    /// The joint configuration.
    pub q: Vec<f64>,
    /// The target in the camera frame there.
    pub camera_from_target: PoseSpec,
}

/// The pattern of a target (the target frame's origin at its centre, z along its normal,
/// pointing away from the side that is drawn).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PatternSpec {
    /// An AprilTag.
    Apriltag {
        /// Family name (`36h11`, `25h9`, ...).
        family: String,
        /// Tag id.
        id: u32,
        /// Edge of the black square (m).
        size: f64,
    },
    /// A black square on white: its 4 edges as lines.
    Square {
        /// Edge (m).
        size: f64,
    },
    /// A filled black polygon on white (vertices in the target plane, m).
    Polygon {
        /// Vertices `(x, y)`, counter-clockwise.
        vertices: Vec<[f64; 2]>,
    },
}

/// The visual features and the law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// The features (and thereby the law).
    pub features: FeatureKind,
    /// The desired pose of the target in the camera frame (`camera_from_target`); the desired
    /// features are measured on the image rendered there ("teach by showing").
    pub desired: PoseSpec,
    /// Interaction matrix: `desired` (default), `current` or `mean`.
    #[serde(default)]
    pub interaction: InteractionChoice,
    /// The gain (a number or the adaptive triple).
    pub gain: GainSpec,
    /// Feed-forward of the target motion by the integrator [6.101] with this gain `mu`
    /// (tracking a moving target without steady-state error); none by default.
    #[serde(default)]
    pub tracking_mu: Option<f64>,
}

/// When the run ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    /// Frames at most.
    pub max_iterations: usize,
    /// Converged when the largest image error of the features falls below this (pixels; for
    /// points the corner error, for lines rho times f, for PBVS the reprojected corners).
    pub feature_error_px: f64,
    /// When the features are lost or the law is singular: `stop` (default) ends the run,
    /// `wait` holds the arm still (zero joint velocities) until they come back or the
    /// iteration limit.
    #[serde(default)]
    pub on_fault: FaultPolicy,
}

fn finite_positive(origin: &str, field: &str, x: f64) -> Result<(), ScenarioError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::spec(origin, format!("field `{field}`: {x} must be finite and > 0")))
    }
}

impl ScenarioSpec {
    /// Checks what serde cannot: values in range, the fields each mount and feature set need.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |field: &str, message: String| {
            Err(ScenarioError::spec(origin, format!("field `{field}`: {message}")))
        };
        match (&self.robot.q0, &self.robot.start) {
            (Some(q0), None) if q0.iter().any(|q| !q.is_finite()) => {
                return bad("robot.q0", "every value must be finite".into());
            }
            (Some(_), None) => {}
            (None, Some(_)) if self.camera.mount == Mount::EyeInHand => {}
            (None, Some(_)) => {
                return bad("robot.start", "only for eye-in-hand cameras; give `q0`".into());
            }
            _ => return bad("robot", "give exactly one of `q0` and `start`".into()),
        }
        finite_positive(origin, "robot.plant_dt", self.robot.plant_dt)?;
        finite_positive(origin, "robot.controller_omega", self.robot.controller_omega)?;
        finite_positive(origin, "camera.frame_rate", self.camera.frame_rate)?;
        let steps = 1.0 / (self.camera.frame_rate * self.robot.plant_dt);
        if (steps - steps.round()).abs() > 1e-9 || steps < 1.0 {
            return bad(
                "camera.frame_rate",
                format!(
                    "the frame period must be a whole number of plant steps \
                     ({} Hz at plant_dt {} s gives {steps})",
                    self.camera.frame_rate, self.robot.plant_dt
                ),
            );
        }
        if !(self.camera.noise_sigma.is_finite() && self.camera.noise_sigma >= 0.0) {
            return bad("camera.noise_sigma", format!("{} must be >= 0", self.camera.noise_sigma));
        }
        match self.camera.mount {
            Mount::EyeInHand if self.camera.flange_from_camera.is_none() => {
                return bad("camera.flange_from_camera", "an eye-in-hand camera needs it".into());
            }
            Mount::EyeToHand
                if self.camera.world_from_camera.is_some() == self.camera.seen_from.is_some() =>
            {
                return bad(
                    "camera.world_from_camera",
                    "an eye-to-hand camera needs exactly one of it and `camera.seen_from`".into(),
                );
            }
            Mount::EyeInHand if self.camera.seen_from.is_some() => {
                return bad("camera.seen_from", "only for eye-to-hand cameras".into());
            }
            _ => {}
        }
        if self.targets.is_empty() {
            return bad("targets", "at least one target is needed".into());
        }
        for (k, t) in self.targets.iter().enumerate() {
            match &t.pattern {
                PatternSpec::Apriltag { family, size, .. } => {
                    if family.parse::<kinesight_stage::TagFamily>().is_err() {
                        return bad(
                            &format!("targets[{k}].pattern.family"),
                            format!("unknown tag family {family:?}"),
                        );
                    }
                    finite_positive(origin, &format!("targets[{k}].pattern.size"), *size)?;
                }
                PatternSpec::Square { size } => {
                    finite_positive(origin, &format!("targets[{k}].pattern.size"), *size)?;
                }
                PatternSpec::Polygon { vertices } => {
                    if vertices.len() < 3 {
                        return bad(
                            &format!("targets[{k}].pattern.vertices"),
                            "a polygon needs at least 3 vertices".into(),
                        );
                    }
                }
            }
            match (&t.pose, &t.seen_from, self.camera.mount) {
                (Some(_), None, _) | (None, Some(_), Mount::EyeInHand) => {}
                (None, Some(_), Mount::EyeToHand) => {
                    return bad(
                        &format!("targets[{k}].seen_from"),
                        "only for eye-in-hand cameras; give `pose` (flange_from_target)".into(),
                    );
                }
                _ => {
                    return bad(
                        &format!("targets[{k}]"),
                        "give exactly one of `pose` and `seen_from`".into(),
                    );
                }
            }
            if t.velocity.is_some_and(|v| v.iter().any(|x| !x.is_finite())) {
                return bad(&format!("targets[{k}].velocity"), "must be finite".into());
            }
        }
        let first = &self.targets[0].pattern;
        let needs = match self.servo.features {
            FeatureKind::TagCorners | FeatureKind::Pbvs | FeatureKind::TwoHalfD => {
                matches!(first, PatternSpec::Apriltag { .. }).then_some(()).ok_or("an apriltag")
            }
            FeatureKind::SquareLines => {
                matches!(first, PatternSpec::Square { .. }).then_some(()).ok_or("a square")
            }
            FeatureKind::PolygonMoments => {
                matches!(first, PatternSpec::Polygon { .. }).then_some(()).ok_or("a polygon")
            }
        };
        if let Err(what) = needs {
            return bad(
                "targets[0].pattern",
                format!(
                    "features {:?} servo on the first target, which must be {what}",
                    self.servo.features
                ),
            );
        }
        if self.servo.features == FeatureKind::PolygonMoments
            && self.camera.mount == Mount::EyeToHand
        {
            return bad("servo.features", "polygon moments are servoed eye-in-hand only".into());
        }
        if let Some(mu) = self.servo.tracking_mu {
            finite_positive(origin, "servo.tracking_mu", mu)?;
        }
        if self.stop.max_iterations == 0 {
            return bad("stop.max_iterations", "must be > 0".into());
        }
        finite_positive(origin, "stop.feature_error_px", self.stop.feature_error_px)?;
        Ok(())
    }
}
