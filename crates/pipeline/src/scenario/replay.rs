//! A recording through a scenario's perception, law and supervisor: the frames and timestamps
//! of a dataset, its joint states as the arm when it has them (no arm otherwise: the camera
//! alone, [`FreeCamera`]), and per frame the command the law would have sent.
//!
//! The scenario gives what a recording cannot: the servoed target, the features and the law,
//! the desired pose (the desired image is rendered through the dataset's camera, as the
//! simulated scenario renders it), the robot model the joints are read on, the stop settings.

use kinesight_camera::Camera;
use kinesight_dataset::{Dataset, DatasetSource, RecordedArm};
use kinesight_servo::stage::ServoLaw;
use kinesight_spatial::Pose;
use kinesight_stage::message::Mounting;
use kinesight_stage::stage::{Arm, FrameSource};
use kinesight_vision::perception::TargetPerception;
use serde::Serialize;

use super::build::{joint_limits, load_model, scene_source, servo_stages, target_outline};
use super::{ScenarioError, ScenarioSpec};
use crate::free_camera::FreeCamera;
use crate::lock_step::{ClosedLoop, ScenarioReport, Stages};

/// The loop of a replay: recorded (or live) frames, the scenario's perception and law, the
/// recorded joints or no arm.
pub type ReplayLoop<S = DatasetSource> = ClosedLoop<S, TargetPerception, ServoLaw, Box<dyn Arm>>;

/// The loop that replays `dataset` through the scenario `spec` (`origin` names it in errors).
/// With joints recorded for every frame (as many as the scenario's robot has), the arm is
/// [`RecordedArm`] and the law's command joint velocities; without, the arm is the camera
/// alone and the command its twist.
pub fn build_replay(
    spec: &ScenarioSpec,
    origin: &str,
    dataset: Dataset,
) -> Result<ReplayLoop, ScenarioError> {
    spec.validate(origin)?;
    let model = load_model(spec, origin)?;
    let frame_period = 1.0 / spec.camera.frame_rate;
    let arm = if dataset.joint_count() > 0 {
        Some(RecordedArm::new(&dataset, model, frame_period, spec.robot.plant_dt)?)
    } else {
        None
    };
    let camera = *dataset.camera();
    let name = format!("{} (replay of {})", spec.name, dataset.dir().display());
    build_on_source(spec, origin, name, DatasetSource::new(dataset), camera, arm)
}

/// The loop of the scenario's perception, law and supervisor on any frame source (a video
/// file, a live camera) seen through `camera`, with `arm` (recorded joints) or the camera alone.
pub fn build_on_source<S: FrameSource>(
    spec: &ScenarioSpec,
    origin: &str,
    name: String,
    source: S,
    camera: Camera,
    arm: Option<RecordedArm>,
) -> Result<ReplayLoop<S>, ScenarioError> {
    spec.validate(origin)?;
    let model = load_model(spec, origin)?;
    // the simulated scene, through the source's camera, only to render the desired image
    let mut scene = scene_source(spec, origin, camera, &model)?;
    let frame_period = 1.0 / spec.camera.frame_rate;
    let (arm, mounting, model): (Box<dyn Arm>, Mounting, _) = match arm {
        Some(arm) => (Box::new(arm), scene.mounting(), Some(model)),
        None => {
            let camera_only = Mounting::EyeInHand { flange_from_camera: Pose::identity() };
            let arm = FreeCamera::new(frame_period).map_err(ScenarioError::Setup)?;
            (Box::new(arm), camera_only, None)
        }
    };
    let limits = model.as_ref().map(joint_limits);
    let (perception, law, supervisor) =
        servo_stages(spec, origin, camera, &mut scene, mounting, arm.dof(), limits)?;
    let mut stages =
        Stages::new(name, source, perception, law, arm, supervisor, camera, model, frame_period)
            .map_err(ScenarioError::Setup)?;
    stages.target_outline = target_outline(&scene);
    Ok(ClosedLoop::new(stages))
}

/// How a replay's commands compare with those its recording holds (format 2 datasets).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandComparison {
    /// Frames whose recorded command was compared.
    pub frames: usize,
    /// The largest difference of a joint velocity, replayed minus recorded (rad/s or m/s).
    pub max_difference: f64,
}

/// The replay's commands (`report`, frame by frame in the dataset's order) against the ones the
/// dataset recorded; `None` when it recorded none. A frame whose command has another length
/// (the camera alone against recorded joints) counts as an infinite difference.
pub fn compare_commands(report: &ScenarioReport, dataset: &Dataset) -> Option<CommandComparison> {
    let mut frames = 0;
    let mut max_difference = 0.0f64;
    for (record, meta) in report.frames.iter().zip(dataset.frames()) {
        let Some(recorded) = &meta.command else { continue };
        frames += 1;
        if recorded.len() != record.qd_command.len() {
            max_difference = f64::INFINITY;
            continue;
        }
        for (a, b) in record.qd_command.iter().zip(recorded) {
            max_difference = max_difference.max((a - b).abs());
        }
    }
    (frames > 0).then_some(CommandComparison { frames, max_difference })
}
