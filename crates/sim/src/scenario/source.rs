//! The simulated camera stage: renders the scenario's scene from the arm's flange pose.

use kinesight_camera::Camera;
use kinesight_robot::Robot as Model;
use kinesight_spatial::{Pose, Twist, exp_se3};
use kinesight_vision::TagFamily;

use super::ScenarioError;
use super::spec::{Mount, PatternSpec, ScenarioSpec};
use crate::render::{EyeInHand, EyeToHand, Frame, RenderSettings, Renderer, Scene, Target};

/// Gray level of the scene behind the targets.
pub(super) const BACKGROUND: u8 = 160;
/// The sheet a polygon or square is printed on, as a margin around it (fraction of its size).
const SHEET_MARGIN: f64 = 0.5;

/// Where the targets are: in the world (eye-in-hand) or on the flange (eye-to-hand).
#[derive(Debug, Clone, Copy)]
pub(super) enum Mounting {
    EyeInHand(EyeInHand),
    EyeToHand { world_from_camera: Pose },
}

/// The simulated camera and its scene: renders a frame from the robot's flange pose.
#[derive(Debug, Clone)]
pub struct SceneSource {
    renderer: Renderer,
    scene: Scene,
    pub(super) mounting: Mounting,
    /// Per target: its pose at t = 0 (`world_from_target`, or `flange_from_target` eye-to-hand)
    /// and its constant world twist.
    placements: Vec<(Pose, Option<Twist>)>,
    frame: Frame,
}

impl SceneSource {
    pub(super) fn new(
        spec: &ScenarioSpec,
        camera: Camera,
        model: &Model,
    ) -> Result<Self, ScenarioError> {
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
                    &spec.name,
                    format!("field `{field}`: {} values for {} joints", q.len(), model.dof()),
                ));
            }
            Ok(*model.forward_kinematics(q, &mut kinematics)?)
        };
        let mounting = match spec.camera.mount {
            Mount::EyeInHand => Mounting::EyeInHand(EyeInHand {
                flange_from_camera: spec.camera.flange_from_camera.unwrap_or_default().pose(),
            }),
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
                            &spec.name,
                            "field `camera.world_from_camera`: an eye-to-hand camera needs it or \
                             `camera.seen_from`",
                        ));
                    }
                },
            },
        };
        let mut scene = Scene::new(BACKGROUND);
        let mut placements = Vec::new();
        for (k, t) in spec.targets.iter().enumerate() {
            scene.add(target_of(&t.pattern)?, Pose::identity());
            let pose = match (&t.pose, &t.seen_from, mounting) {
                (Some(p), _, _) => p.pose(),
                (None, Some(seen), Mounting::EyeInHand(m)) => {
                    let world_from_flange =
                        flange_at(&format!("targets[{k}].seen_from.q"), &seen.q)?;
                    m.world_from_camera(&world_from_flange) * seen.camera_from_target.pose()
                }
                _ => {
                    return Err(ScenarioError::spec(
                        &spec.name,
                        format!(
                            "field `targets[{k}]`: give `pose`, or `seen_from` with an \
                             eye-in-hand camera"
                        ),
                    ));
                }
            };
            placements.push((pose, t.velocity.map(|v| Twist::from_column_slice(&v))));
        }
        let frame = renderer.new_frame();
        Ok(Self { renderer, scene, mounting, placements, frame })
    }

    /// The last rendered frame.
    pub fn last_frame(&self) -> &Frame {
        &self.frame
    }

    /// The camera model.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// Target `k`'s pose at time `t`: `world_from_target` (eye-in-hand) or
    /// `flange_from_target` (eye-to-hand).
    pub(super) fn placement(&self, k: usize, t: f64) -> Pose {
        let (pose, velocity) = &self.placements[k];
        match velocity {
            // a constant twist in the world frame: T(t) = exp(V t) T(0)
            Some(v) => exp_se3(v, t) * pose,
            None => *pose,
        }
    }

    /// The true `camera_from_target` of target `k` at time `t` with the flange at
    /// `world_from_flange`.
    pub fn camera_from_target(&self, k: usize, t: f64, world_from_flange: &Pose) -> Pose {
        let placement = self.placement(k, t);
        match self.mounting {
            Mounting::EyeInHand(m) => m.camera_from_target(world_from_flange, &placement),
            Mounting::EyeToHand { world_from_camera } => {
                EyeToHand { world_from_camera, flange_from_target: placement }
                    .camera_from_target(world_from_flange)
            }
        }
    }

    /// The camera in the world at this flange pose.
    pub fn world_from_camera(&self, world_from_flange: &Pose) -> Pose {
        match self.mounting {
            Mounting::EyeInHand(m) => m.world_from_camera(world_from_flange),
            Mounting::EyeToHand { world_from_camera } => world_from_camera,
        }
    }

    /// Renders the scene at time `t` with the flange at `world_from_flange`.
    pub fn render(&mut self, t: f64, world_from_flange: &Pose) -> Result<&Frame, ScenarioError> {
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                self.camera_from_target(k, t, world_from_flange);
        }
        self.scene.world_from_camera = Some(self.world_from_camera(world_from_flange));
        self.renderer.render_frame(&self.scene, &mut self.frame)?;
        Ok(&self.frame)
    }

    /// Renders the scene as seen with target 0 at `camera_from_target0` (the others keep their
    /// place relative to it, at t = 0): the desired image.
    pub fn render_relative(&mut self, camera_from_target0: &Pose) -> Result<&Frame, ScenarioError> {
        let target0_inverse = self.placement(0, 0.0).inverse();
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                camera_from_target0 * target0_inverse * self.placement(k, 0.0);
        }
        self.scene.world_from_camera = None;
        self.renderer.render_frame(&self.scene, &mut self.frame)?;
        Ok(&self.frame)
    }
}

fn target_of(pattern: &PatternSpec) -> Result<Target, ScenarioError> {
    Ok(match pattern {
        PatternSpec::Apriltag { family, id, size } => {
            let family: TagFamily = family.parse()?;
            Target::tag(family, *id, *size)?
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
