//! The simulated camera as a frame source: renders its scene from the arm's flange pose, the
//! camera on the flange (eye-in-hand) or fixed in the world looking at targets on the flange
//! (eye-to-hand), the targets still or moving with constant twists.

use kinesight_camera::Camera;
use kinesight_spatial::{Pose, Twist, exp_se3};
use kinesight_stage::GrayImage;
use kinesight_stage::message::{ArmState, Frame, Mounting, Truth};
use kinesight_stage::stage::{FrameSource, StageError};

use crate::render::{
    EyeInHand, EyeToHand, FrameTruth, RenderError, Renderer, Scene, Target, ground_truth,
};

/// A target and where it is at t = 0.
#[derive(Debug, Clone)]
pub struct PlacedTarget {
    /// What is printed.
    pub target: Target,
    /// Eye-in-hand: `world_from_target`; eye-to-hand: `flange_from_target`.
    pub pose: Pose,
    /// A constant twist of the target (world frame, `[v; omega]`): `T(t) = exp(V t) T(0)`.
    pub velocity: Option<Twist>,
}

/// The simulated camera and its scene: renders a frame from the arm's flange pose. Target 0 is
/// the servoed one, whose true pose each frame carries. Rendering allocates nothing.
#[derive(Debug, Clone)]
pub struct SceneSource {
    renderer: Renderer,
    scene: Scene,
    mounting: Mounting,
    placements: Vec<(Pose, Option<Twist>)>,
    frame: Frame,
    truth: FrameTruth,
    next_index: usize,
}

impl SceneSource {
    /// A camera (`renderer`) mounted as `mounting`, looking at `targets` on a `background`
    /// gray level. Errors without a target, or for a non-finite pose or twist.
    pub fn new(
        renderer: Renderer,
        background: u8,
        mounting: Mounting,
        targets: Vec<PlacedTarget>,
    ) -> Result<Self, RenderError> {
        if targets.is_empty() {
            return Err(RenderError::invalid_target("targets", "at least one is needed".into()));
        }
        let mut scene = Scene::new(background);
        let mut placements = Vec::with_capacity(targets.len());
        for t in targets {
            let finite = t.pose.to_homogeneous().iter().all(|x| x.is_finite())
                && t.velocity.is_none_or(|v| v.iter().all(|x| x.is_finite()));
            if !finite {
                return Err(RenderError::invalid_target(
                    "target placement",
                    "pose and velocity must be finite".into(),
                ));
            }
            scene.add(t.target, Pose::identity());
            placements.push((t.pose, t.velocity));
        }
        let camera = renderer.camera();
        let image = GrayImage::filled(camera.width as usize, camera.height as usize, background);
        let frame = Frame { index: 0, time: 0.0, image, truth: None };
        Ok(Self {
            renderer,
            scene,
            mounting,
            placements,
            frame,
            truth: FrameTruth::default(),
            next_index: 0,
        })
    }

    /// The last rendered frame.
    pub fn last_frame(&self) -> &Frame {
        &self.frame
    }

    /// The full ground truth of the last rendered frame (every target's pose, points, lines
    /// and region moments).
    pub fn ground_truth(&self) -> &FrameTruth {
        &self.truth
    }

    /// Target `k` (0: the servoed one).
    pub fn target(&self, k: usize) -> Option<&Target> {
        self.scene.objects.get(k).map(|o| &o.target)
    }

    /// The camera model.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// Where the camera is.
    pub fn mounting(&self) -> Mounting {
        self.mounting
    }

    /// Target `k`'s pose at time `t` (`k` past the last target: the last one's):
    /// `world_from_target` (eye-in-hand) or `flange_from_target` (eye-to-hand).
    pub fn placement(&self, k: usize, t: f64) -> Pose {
        let (pose, velocity) = &self.placements[k.min(self.placements.len() - 1)];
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
            Mounting::EyeInHand { flange_from_camera } => {
                EyeInHand { flange_from_camera }.camera_from_target(world_from_flange, &placement)
            }
            Mounting::EyeToHand { world_from_camera } => {
                EyeToHand { world_from_camera, flange_from_target: placement }
                    .camera_from_target(world_from_flange)
            }
        }
    }

    /// The camera in the world at this flange pose.
    pub fn world_from_camera(&self, world_from_flange: &Pose) -> Pose {
        match self.mounting {
            Mounting::EyeInHand { flange_from_camera } => {
                EyeInHand { flange_from_camera }.world_from_camera(world_from_flange)
            }
            Mounting::EyeToHand { world_from_camera } => world_from_camera,
        }
    }

    /// Renders the scene at time `t` with the flange at `world_from_flange`.
    pub fn render(&mut self, t: f64, world_from_flange: &Pose) -> Result<&Frame, RenderError> {
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                self.camera_from_target(k, t, world_from_flange);
        }
        self.scene.world_from_camera = Some(self.world_from_camera(world_from_flange));
        self.draw(t)
    }

    /// Renders the scene as seen with target 0 at `camera_from_target0` (the others keep their
    /// place relative to it, at t = 0): the desired image.
    pub fn render_relative(&mut self, camera_from_target0: &Pose) -> Result<&Frame, RenderError> {
        let target0_inverse = self.placement(0, 0.0).inverse();
        for k in 0..self.placements.len() {
            self.scene.objects[k].camera_from_target =
                camera_from_target0 * target0_inverse * self.placement(k, 0.0);
        }
        self.scene.world_from_camera = None;
        self.draw(0.0)
    }

    fn draw(&mut self, t: f64) -> Result<&Frame, RenderError> {
        self.renderer.render(&self.scene, &mut self.frame.image)?;
        ground_truth(self.renderer.camera(), &self.scene, &mut self.truth)?;
        self.frame.time = t;
        self.frame.truth = Some(Truth {
            world_from_camera: self.truth.world_from_camera,
            camera_from_target: self.truth.targets[0].camera_from_target,
        });
        Ok(&self.frame)
    }
}

impl FrameSource for SceneSource {
    /// Renders the frame the camera sees at the arm's time and flange pose; never ends.
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError> {
        self.render(arm.time, &arm.world_from_flange)?;
        self.frame.index = self.next_index;
        self.next_index += 1;
        Ok(Some(&self.frame))
    }
}
