//! From a scenario file to the stages of its loop: the simulated camera and its scene, the
//! perception and the law the features need, the simulated arm under computed torque, and the
//! supervisor.

use kinesight_camera::Camera;
use kinesight_control::joint::{
    ComputedTorque, FrictionVelocity, JointController, JointGains, PdGravity,
};
use kinesight_robot::Robot as Model;
use kinesight_robot::ik::{IkOptions, IkSolver};
use kinesight_servo::stage::{LawConfig, ServoLaw, TargetGeometry};
use kinesight_sim::plant::{Plant, PlantConfig, PlantError};
use kinesight_sim::render::{RenderSettings, Renderer, Target};
use kinesight_sim::robot::SimulatedRobot;
use kinesight_sim::{PlacedTarget, SceneSource, SimulatedArm};
use kinesight_spatial::{Pose, Twist};
use kinesight_stage::TagFamily;
use kinesight_stage::message::Mounting;
use kinesight_stage::stage::Perception as _;
use kinesight_vision::perception::{PerceptionTarget, TargetPerception};

use super::ScenarioError;
use super::spec::{ControllerKind, FeatureKind, Mount, PatternSpec, ScenarioSpec};
use crate::lock_step::{ClosedLoop, Stages};
use crate::supervisor::{Supervisor, SupervisorConfig};

/// Gray level of the scene behind the targets.
pub const BACKGROUND: u8 = 160;
/// The sheet a polygon or square is printed on, as a margin around it (fraction of its size).
const SHEET_MARGIN: f64 = 0.5;

/// The stages of a simulated scenario.
pub type SimStages = Stages<SceneSource, TargetPerception, ServoLaw, SimArm>;
/// The lock-step loop of a simulated scenario.
pub type SimLoop = ClosedLoop<SceneSource, TargetPerception, ServoLaw, SimArm>;
/// The simulated arm of a scenario, under the joint-level controller it names.
pub type SimArm = SimulatedArm<Box<dyn JointController + Send>>;

/// Checks the scenario ([`ScenarioSpec::validate`]), builds every stage and measures the
/// desired image; `origin` names the scenario in errors.
pub fn build_loop(spec: &ScenarioSpec, origin: &str) -> Result<SimLoop, ScenarioError> {
    spec.validate(origin)?;
    let model = load_model(spec, origin)?;
    let camera = Camera::load(&spec.camera.file)?;
    let config = PlantConfig { dt: spec.robot.plant_dt, ..PlantConfig::default() };
    let gains = JointGains::critically_damped(model.dof(), spec.robot.controller_omega);
    let controller: Box<dyn JointController + Send> = match spec.robot.controller {
        ControllerKind::ComputedTorque => Box::new(
            ComputedTorque::new(model.clone(), config.options, gains)
                .map_err(PlantError::from)?
                .with_friction_velocity(FrictionVelocity::Reference),
        ),
        ControllerKind::PdGravity => {
            Box::new(PdGravity::new(model.clone(), gains).map_err(PlantError::from)?)
        }
    };
    let mut robot = SimulatedRobot::new(Plant::new(model.clone(), config)?, controller, 1)?;
    let mut source = scene_source(spec, origin, camera, &model)?;
    let q0 = initial_joints(spec, origin, &model, &source)?;
    robot.set_state(&q0, &vec![0.0; model.dof()])?;
    let mounting = source.mounting();
    let (perception, law, supervisor) = servo_stages(
        spec,
        origin,
        camera,
        &mut source,
        mounting,
        model.dof(),
        Some(joint_limits(&model)),
    )?;
    let arm = SimulatedArm::new(robot, model.clone())?;
    let mut stages = Stages::new(
        spec.name.clone(),
        source,
        perception,
        law,
        arm,
        supervisor,
        camera,
        Some(model),
        1.0 / spec.camera.frame_rate,
    )
    .map_err(ScenarioError::Setup)?;
    stages.target_outline = target_outline(&stages.source);
    Ok(ClosedLoop::new(stages))
}

/// The robot of the scenario, its joint velocity limits checked against it.
pub(super) fn load_model(spec: &ScenarioSpec, origin: &str) -> Result<Model, ScenarioError> {
    let model = kinesight_robot::description::load(&spec.robot.file)?;
    if let Some(v) = &spec.robot.max_joint_velocity
        && v.len() != model.dof()
    {
        return Err(ScenarioError::spec(
            origin,
            format!("field `robot.max_joint_velocity`: {} values for {}", v.len(), model.dof()),
        ));
    }
    Ok(model)
}

/// The model's joint position limits, infinite where a joint has none.
pub(super) fn joint_limits(model: &Model) -> Vec<[f64; 2]> {
    let inf = f64::INFINITY;
    model.joints().iter().map(|j| j.limits.map_or([-inf, inf], |l| [l.lower, l.upper])).collect()
}

/// Target 0's outline in its own frame (the 3-D view).
pub(super) fn target_outline(source: &SceneSource) -> Vec<nalgebra::Point3<f64>> {
    source.target(0).map(|t| t.object_points().to_vec()).unwrap_or_default()
}

/// Perception, the law (its desired features measured on the image `source` renders at the
/// desired pose) and the supervisor of the scenario, for a camera mounted as `mounting` on an
/// arm of `dof` joints.
pub(super) fn servo_stages(
    spec: &ScenarioSpec,
    origin: &str,
    camera: Camera,
    source: &mut SceneSource,
    mounting: Mounting,
    dof: usize,
    joint_limits: Option<Vec<[f64; 2]>>,
) -> Result<(TargetPerception, ServoLaw, Supervisor), ScenarioError> {
    let mut perception = TargetPerception::new(camera, perception_target(spec)?)?;
    let desired_pose = spec.servo.desired.pose();
    let desired_frame = source.render_relative(&desired_pose)?;
    let desired = perception.measure(&desired_frame.image).map_err(ScenarioError::Setup)?;
    let law_config = LawConfig {
        features: spec.servo.features,
        target: match &spec.targets[0].pattern {
            PatternSpec::Apriltag { size, .. } => TargetGeometry::Tag { size: *size },
            PatternSpec::Square { size } => TargetGeometry::Square { size: *size },
            PatternSpec::Polygon { vertices } => {
                TargetGeometry::Polygon { vertices: vertices.clone() }
            }
        },
        desired: desired_pose,
        interaction: spec.servo.interaction,
        gain: spec.servo.gain,
        tracking_mu: spec.servo.tracking_mu,
    };
    let law = ServoLaw::new(&law_config, camera, desired, mounting, dof)
        .map_err(|e| ScenarioError::spec(origin, format!("the law: {e}")))?;
    let supervisor = Supervisor::new(SupervisorConfig {
        threshold_px: spec.stop.feature_error_px,
        max_iterations: spec.stop.max_iterations,
        max_joint_velocity: spec.robot.max_joint_velocity.clone(),
        joint_limits,
        desired_pose,
        on_fault: spec.stop.on_fault,
    })
    .map_err(ScenarioError::Setup)?;
    Ok((perception, law, supervisor))
}

fn perception_target(spec: &ScenarioSpec) -> Result<PerceptionTarget, ScenarioError> {
    Ok(match (&spec.targets[0].pattern, spec.servo.features) {
        (PatternSpec::Apriltag { family, id, size }, _) => {
            PerceptionTarget::Tag { family: family.parse::<TagFamily>()?, id: *id, size: *size }
        }
        (_, FeatureKind::SquareLines) => PerceptionTarget::SquareLines,
        _ => PerceptionTarget::DarkRegion { threshold: BACKGROUND / 2 },
    })
}

/// The camera's mounting and the scene of the scenario's targets.
pub(super) fn scene_source(
    spec: &ScenarioSpec,
    origin: &str,
    camera: Camera,
    model: &Model,
) -> Result<SceneSource, ScenarioError> {
    let settings = RenderSettings {
        noise_sigma: spec.camera.noise_sigma,
        seed: spec.camera.seed,
        ..RenderSettings::default()
    };
    let renderer = Renderer::new(camera, settings)?;
    let mut kinematics = model.kinematics_data();
    let mut flange_at = |field: &str, q: &[f64]| -> Result<Pose, ScenarioError> {
        if q.len() != model.dof() {
            return Err(ScenarioError::spec(
                origin,
                format!("field `{field}`: {} values for {} joints", q.len(), model.dof()),
            ));
        }
        Ok(*model.forward_kinematics(q, &mut kinematics)?)
    };
    let mounting = match spec.camera.mount {
        Mount::EyeInHand => Mounting::EyeInHand {
            flange_from_camera: spec.camera.flange_from_camera.unwrap_or_default().pose(),
        },
        Mount::EyeToHand => Mounting::EyeToHand {
            world_from_camera: match (&spec.camera.world_from_camera, &spec.camera.seen_from) {
                (Some(p), _) => p.pose(),
                (None, Some(seen)) => {
                    let flange_from_target = spec.targets[0].pose.unwrap_or_default().pose();
                    flange_at("camera.seen_from.q", &seen.q)?
                        * flange_from_target
                        * seen.camera_from_target.pose().inverse()
                }
                (None, None) => {
                    return Err(ScenarioError::spec(
                        origin,
                        "field `camera.world_from_camera`: an eye-to-hand camera needs it or \
                         `camera.seen_from`",
                    ));
                }
            },
        },
    };
    let mut targets = Vec::with_capacity(spec.targets.len());
    for (k, t) in spec.targets.iter().enumerate() {
        let pose = match (&t.pose, &t.seen_from, mounting) {
            (Some(p), _, _) => p.pose(),
            (None, Some(seen), Mounting::EyeInHand { flange_from_camera }) => {
                let world_from_flange = flange_at(&format!("targets[{k}].seen_from.q"), &seen.q)?;
                world_from_flange * flange_from_camera * seen.camera_from_target.pose()
            }
            _ => {
                return Err(ScenarioError::spec(
                    origin,
                    format!(
                        "field `targets[{k}]`: give `pose`, or `seen_from` with an eye-in-hand \
                         camera"
                    ),
                ));
            }
        };
        targets.push(PlacedTarget {
            target: target_of(&t.pattern)?,
            pose,
            velocity: t.velocity.map(|v| Twist::from_column_slice(&v)),
        });
    }
    Ok(SceneSource::new(renderer, BACKGROUND, mounting, targets)?)
}

fn target_of(pattern: &PatternSpec) -> Result<Target, ScenarioError> {
    Ok(match pattern {
        PatternSpec::Apriltag { family, id, size } => {
            let layout = kinesight_vision::apriltag::family_layout(family.parse::<TagFamily>()?)?;
            Target::tag(layout, *id, *size)?
        }
        PatternSpec::Square { size } => {
            let h = 0.5 * size;
            let s = h * (1.0 + 2.0 * SHEET_MARGIN);
            Target::polygon(&[[-h, -h], [h, -h], [h, h], [-h, h]], 0, Some(([-s, s, -s, s], 255)))?
        }
        PatternSpec::Polygon { vertices } => {
            let r = vertices.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
            let s = r * (1.0 + SHEET_MARGIN);
            Target::polygon(vertices, 0, Some(([-s, s, -s, s], 255)))?
        }
    })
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
    let (Some(start), Mounting::EyeInHand { flange_from_camera }) =
        (&spec.robot.start, source.mounting())
    else {
        return Ok(q);
    };
    let world_from_camera = source.placement(0, 0.0)
        * spec.servo.desired.pose().inverse()
        * start.desired_from_camera.pose();
    let world_from_flange = world_from_camera * flange_from_camera.inverse();
    let mut solver = IkSolver::new(model, IkOptions::default());
    let mut q = q;
    solver.solve(model, &world_from_flange, &mut q).map_err(|e| {
        ScenarioError::spec(origin, format!("field `robot.start`: no joint solution: {e}"))
    })?;
    Ok(q)
}
