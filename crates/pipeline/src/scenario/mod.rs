//! Closed-loop scenarios: an arm (the `kinesight_sim` plant under computed torque), a camera
//! rendering real images (`kinesight_sim::render`), the AprilTag detector and pose
//! estimation of `kinesight-vision`, and a visual task of `kinesight-servo`, run in lock step.
//!
//! A scenario is one TOML file ([`ScenarioSpec`]); its errors name the file and the field:
//!
//! ```toml
//! name = "ibvs-apriltag"
//! [robot]
//! file = "puma560"
//! q0 = [0.0, -0.6, 0.2, 0.0, -0.9, 0.0]
//! [camera]
//! file = "visp-apriltag"                  # calib/cameras, or a YAML path
//! flange_from_camera = { translation = [0, 0, 0.05] }
//! [[targets]]
//! pattern = { kind = "apriltag", family = "36h11", id = 0, size = 0.1 }
//! pose = { translation = [0.6, 0.0, -0.2], theta_u_deg = [0, 0, 0] }
//! [servo]
//! features = "tag-corners"
//! desired = { translation = [0, 0, 0.4], theta_u_deg = [180, 0, 0] }
//! gain = 0.6
//! [stop]
//! max_iterations = 300
//! feature_error_px = 0.1
//! ```
//!
//! Each frame ([`ClosedLoop::step`](crate::ClosedLoop::step)): the renderer draws the scene
//! from the camera's true pose, the detector measures it, the law turns the feature error into
//! joint velocities through the arm's Jacobian, and the plant follows them for one frame period
//! at its own rate (40 steps of 1 ms at 25 Hz) through the computed-torque controller. The
//! desired features are measured on an image rendered at the desired pose (teach by showing),
//! so a detector bias common to both images cancels, as it does on a real cell.

mod build;
mod press;
mod replay;
mod spec;

pub use build::{BACKGROUND, SimArm, SimLoop, SimStages, build_loop};
pub use press::{
    ForceSpec, PRESS_PLATE, PlateSpec, PressError, PressOutcome, PressPhase, PressRecord,
    PressReport, PressScenario, PressSpec, SensorSpec,
};
pub use replay::{CommandComparison, ReplayLoop, build_on_source, build_replay, compare_commands};
pub use spec::{
    CameraSpec, ControllerKind, FaultPolicy, FeatureKind, Mount, PatternSpec, RobotSpec,
    ScenarioSpec, SeenFrom, ServoSpec, StartSpec, StopSpec, TargetSpec,
};

use std::path::Path;

/// What can go wrong with a scenario: its file, or a stage of the loop.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file is unreadable or a field is invalid.
    #[error("scenario {origin}: {message}")]
    Spec {
        /// The file (or the name given to a string).
        origin: String,
        /// The field and what is wrong with it.
        message: String,
    },
    /// The robot description.
    #[error("robot: {0}")]
    Robot(#[from] kinesight_robot::RobotError),
    /// The camera file.
    #[error("camera: {0}")]
    Camera(#[from] kinesight_camera::CameraError),
    /// A pixel that cannot be unprojected.
    #[error("camera model: {0}")]
    Projection(#[from] kinesight_camera::ProjectionError),
    /// The plant or its controller.
    #[error("plant: {0}")]
    Plant(#[from] kinesight_sim::plant::PlantError),
    /// The renderer.
    #[error("renderer: {0}")]
    Render(#[from] kinesight_sim::render::RenderError),
    /// The tag family or its code table.
    #[error("tags: {0}")]
    Vision(#[from] kinesight_vision::Error),
    /// A tag family name.
    #[error("tags: {0}")]
    Family(#[from] kinesight_stage::tag::UnknownFamilyError),
    /// The perception stage.
    #[error("perception: {0}")]
    Perception(#[from] kinesight_vision::perception::PerceptionError),
    /// The recording replayed.
    #[error("dataset: {0}")]
    Dataset(#[from] kinesight_dataset::DatasetError),
    /// A stage that refused its set-up (or failed measuring the desired image).
    #[error("{0}")]
    Setup(kinesight_stage::StageError),
    /// A stage failed while running.
    #[error(transparent)]
    Run(#[from] crate::lock_step::StageFailure),
}

impl ScenarioError {
    pub(crate) fn spec(origin: &str, message: impl Into<String>) -> Self {
        ScenarioError::Spec { origin: origin.to_string(), message: message.into() }
    }
}

/// The scenarios of `calib/scenarios`, embedded: `(name, TOML text)`.
pub const SHIPPED: &[(&str, &str)] = &[
    ("ibvs-apriltag", include_str!("../../../../calib/scenarios/ibvs-apriltag.toml")),
    ("pbvs-apriltag", include_str!("../../../../calib/scenarios/pbvs-apriltag.toml")),
    ("two-half-d-apriltag", include_str!("../../../../calib/scenarios/two-half-d-apriltag.toml")),
    ("eye-to-hand-apriltag", include_str!("../../../../calib/scenarios/eye-to-hand-apriltag.toml")),
    ("tracking-apriltag", include_str!("../../../../calib/scenarios/tracking-apriltag.toml")),
    ("moments-polygon", include_str!("../../../../calib/scenarios/moments-polygon.toml")),
    ("lines-square", include_str!("../../../../calib/scenarios/lines-square.toml")),
];

/// The default scenario: IBVS on the 4 corners of an AprilTag.
pub const DEFAULT: &str = "ibvs-apriltag";

/// A parsed and checked scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The description.
    pub spec: ScenarioSpec,
    /// Where it came from (a path, or the name given to a string), for errors.
    pub origin: String,
}

impl Scenario {
    /// A shipped scenario by name (see [`SHIPPED`]), or a scenario file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        match SHIPPED.iter().find(|(name, _)| *name == name_or_path) {
            Some((name, text)) => {
                Self::from_toml_str(text, &format!("calib/scenarios/{name}.toml"))
            }
            None => Self::from_file(Path::new(name_or_path)),
        }
    }

    /// Reads and checks a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::spec(&origin, format!("cannot read: {e}")))?;
        Self::from_toml_str(&text, &origin)
    }

    /// Parses and checks a scenario; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let deserializer = toml::Deserializer::parse(text)
            .map_err(|e| ScenarioError::spec(origin, e.to_string()))?;
        let spec: ScenarioSpec = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let field = e.path().to_string();
            let message = e.into_inner().to_string();
            ScenarioError::spec(
                origin,
                if field == "." { message } else { format!("field `{field}`: {message}") },
            )
        })?;
        spec.validate(origin)?;
        Ok(Scenario { spec, origin: origin.to_string() })
    }

    /// Builds the closed loop (loads the robot and camera, renders and measures the desired
    /// image).
    pub fn build(&self) -> Result<SimLoop, ScenarioError> {
        build_loop(&self.spec, &self.origin)
    }

    /// Builds and runs the loop to its end.
    pub fn run(&self) -> Result<crate::ScenarioReport, ScenarioError> {
        Ok(self.build()?.run()?)
    }
}
