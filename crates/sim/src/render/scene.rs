//! Scenes (targets with their poses in the camera frame) and the hand-eye compositions that give
//! those poses for a camera on the flange (eye-in-hand) or a target on the flange (eye-to-hand).

use kinesight_spatial::{Pose, Rotation};
use nalgebra::{Translation3, Unit, Vector3};

use super::target::Target;

/// A target and where it is: `camera_from_target` maps target coordinates to camera
/// coordinates (ViSP's `cMo`).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// The target.
    pub target: Target,
    /// Its pose in the camera frame.
    pub camera_from_target: Pose,
}

/// What one camera sees: targets (painted in order, a later one over an earlier one) in front of
/// a uniform background.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Gray level (reflectance, 0-255) of everything no target covers.
    pub background: u8,
    /// The camera's pose in the world, when known; copied to the ground truth.
    pub world_from_camera: Option<Pose>,
    /// The targets.
    pub objects: Vec<SceneObject>,
}

impl Scene {
    /// An empty scene on a `background` gray level.
    pub fn new(background: u8) -> Self {
        Self { background, world_from_camera: None, objects: Vec::new() }
    }

    /// Adds a target at `camera_from_target`; returns its index in [`Scene::objects`].
    pub fn add(&mut self, target: Target, camera_from_target: Pose) -> usize {
        self.objects.push(SceneObject { target, camera_from_target });
        self.objects.len() - 1
    }
}

/// A camera mounted on the robot's flange (eye-in-hand): `flange_from_camera` is the hand-eye
/// transform (ViSP's `eMc`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeInHand {
    /// The camera's pose in the flange frame.
    pub flange_from_camera: Pose,
}

impl EyeInHand {
    /// `world_from_camera = world_from_flange * flange_from_camera`.
    pub fn world_from_camera(&self, world_from_flange: &Pose) -> Pose {
        world_from_flange * self.flange_from_camera
    }

    /// `camera_from_target = (world_from_flange * flange_from_camera)^-1 * world_from_target`.
    pub fn camera_from_target(&self, world_from_flange: &Pose, world_from_target: &Pose) -> Pose {
        self.world_from_camera(world_from_flange).inverse() * world_from_target
    }
}

/// A fixed camera looking at a target carried by the flange (eye-to-hand).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeToHand {
    /// The camera's pose in the world (ViSP's `fMc` for a fixed camera).
    pub world_from_camera: Pose,
    /// The target's pose in the flange frame (ViSP's `eMo`).
    pub flange_from_target: Pose,
}

impl EyeToHand {
    /// `world_from_target = world_from_flange * flange_from_target`.
    pub fn world_from_target(&self, world_from_flange: &Pose) -> Pose {
        world_from_flange * self.flange_from_target
    }

    /// `camera_from_target = world_from_camera^-1 * world_from_flange * flange_from_target`.
    pub fn camera_from_target(&self, world_from_flange: &Pose) -> Pose {
        self.world_from_camera.inverse() * self.world_from_target(world_from_flange)
    }
}

/// A pose looking at a target's printed face: the target's z axis towards the camera, its y axis
/// up in the image, rolled by `roll` about the optical axis, tilted by `tilt` about the in-plane
/// axis at angle `tilt_axis` from x, the target's origin at `t` in the camera frame (radians,
/// metres).
pub fn facing_pose(t: Vector3<f64>, roll: f64, tilt: f64, tilt_axis: f64) -> Pose {
    let face = Rotation::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    let roll = Rotation::from_axis_angle(&Vector3::z_axis(), roll);
    let axis = Unit::new_normalize(Vector3::new(tilt_axis.cos(), tilt_axis.sin(), 0.0));
    let tilt = Rotation::from_axis_angle(&axis, tilt);
    Pose::from_parts(Translation3::from(t), tilt * face * roll)
}
