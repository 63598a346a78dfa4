//! A synthetic camera: 8-bit gray images of planar targets through the camera models of
//! `kinesight-camera` (distortion included), with their exact ground truth.
//!
//! * [`Target`]: what is printed, in the target plane `z = 0`: AprilTags (from their family's
//!   code table, a [`FamilyLayout`]: `kinesight_vision::apriltag::family_layout` reads the C
//!   library's), chessboards, dot grids, line stripes, polygons, or the user's [`Primitive`]s.
//! * [`Scene`]: targets with their `camera_from_target` poses on a background;
//!   [`EyeInHand`] and [`EyeToHand`] compose those poses from the robot's `world_from_flange`.
//! * [`Renderer`]: renders a scene through a [`Camera`](kinesight_camera::Camera) with exact area
//!   coverage (anti-aliasing without supersampling), then optional blur, exposure and Gaussian
//!   noise ([`RenderSettings`]). Rendering a frame allocates nothing.
//! * [`FrameTruth`]: for every target its pose, projected feature points (tag corners in the
//!   detector's order, chessboard corners, dot centres), image lines `(rho, theta)` and the
//!   moments of the imaged regions, to measure perception against.
//!
//! Pixel convention: the project's (OpenCV's): pixel `(u, v)` covers
//! `[u - 1/2, u + 1/2] x [v - 1/2, v + 1/2]`, the ground truth uses the same coordinates.

mod geometry;
mod post;
mod raster;
mod scene;
mod target;
mod truth;

use kinesight_camera::CameraError;
use kinesight_stage::tag::TagLayoutError;

pub use kinesight_stage::tag::FamilyLayout;
pub use raster::{Frame, RenderSettings, Renderer};
pub use scene::{EyeInHand, EyeToHand, Scene, SceneObject, facing_pose};
pub use target::{
    CellGrid, Disc, Polygon, Primitive, Region, Stripe, TagStyle, Target, TargetKind,
};
pub use truth::{FrameTruth, ImageLine, TargetTruth, ground_truth};

/// Errors of the renderer; each names the setting, field or object at fault.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The camera model is not usable.
    #[error("renderer camera: {0}")]
    Camera(#[from] CameraError),
    /// A render setting is out of range.
    #[error("render setting `{name}`: {reason}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A target description is not valid.
    #[error("target field `{field}`: {reason}")]
    InvalidTarget {
        /// The field (`tag size`, `polygon vertices`, ...).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A tag id outside its family, or a family table that does not describe a grid.
    #[error("tag: {0}")]
    TagLayout(#[from] TagLayoutError),
    /// The image to render into does not have the camera's size.
    #[error("image is {}x{}, the camera's is {}x{}", found.0, found.1, expected.0, expected.1)]
    ImageSize {
        /// The camera's `(width, height)`.
        expected: (usize, usize),
        /// The image's.
        found: (usize, usize),
    },
    /// A target pose has a NaN or infinite entry.
    #[error("scene object {index}: camera_from_target is not finite")]
    NonFinitePose {
        /// Index in `Scene::objects`.
        index: usize,
    },
}

impl RenderError {
    pub(crate) fn invalid_target(field: &'static str, reason: String) -> Self {
        RenderError::InvalidTarget { field, reason }
    }
}
