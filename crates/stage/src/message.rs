//! The messages between the stages: a [`Frame`] from the source, the [`ArmState`] of the arm, a
//! [`Measurement`] from perception, a [`Command`] to the arm, and why a loop stops
//! ([`StopReason`]).

use kinesight_spatial::Pose;
use nalgebra::{DVector, Matrix6xX, Point2};
use serde::{Serialize, Serializer};

use crate::image::GrayImage;
use crate::moments::Moments;

/// Where the camera is: on the flange (eye-in-hand) or fixed in the world (eye-to-hand, the
/// target then rides on the flange).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mounting {
    /// The camera on the flange.
    EyeInHand {
        /// The camera in the flange frame (`eMc`).
        flange_from_camera: Pose,
    },
    /// The camera fixed in the world.
    EyeToHand {
        /// The camera in the world (`fMc`).
        world_from_camera: Pose,
    },
}

/// What a source knows for sure about a frame (a simulated camera does; a real one does not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// The camera in the world, when known.
    pub world_from_camera: Option<Pose>,
    /// The servoed target in the camera frame.
    pub camera_from_target: Pose,
}

/// One image from a source.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The frame's number from its source (0 first).
    pub index: usize,
    /// When it was taken, on the loop's clock (s): the arm's time for a simulated camera, the
    /// recorded time for a recording.
    pub time: f64,
    /// The image.
    pub image: GrayImage,
    /// The ground truth, when the source has it.
    pub truth: Option<Truth>,
}

/// The arm at a frame: what a simulated camera renders from and the law needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// Robot time (s).
    pub time: f64,
    /// Joint positions.
    pub q: DVector<f64>,
    /// Joint velocities.
    pub qd: DVector<f64>,
    /// Joint torques applied over the last control step.
    pub tau: DVector<f64>,
    /// The flange (tool frame) in the world.
    pub world_from_flange: Pose,
    /// The tool Jacobian `eJe` (6 x n, tool frame).
    pub ee_jacobian: Matrix6xX<f64>,
    /// The joint-velocity tracking error of the last control step (rad/s).
    pub velocity_tracking_error: f64,
}

/// Why perception found nothing usable in an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LostReason {
    /// The servoed tag is not among the detections.
    TagNotDetected {
        /// Its id.
        id: u32,
    },
    /// Fewer lines than the target has edges.
    TooFewLines {
        /// Lines found.
        found: usize,
        /// Lines needed.
        needed: usize,
    },
    /// No region darker than the threshold.
    NoRegion,
    /// The frame was too old when the law got it (real time): not to be servoed on.
    StaleFrame {
        /// Its age.
        age: std::time::Duration,
    },
}

impl std::fmt::Display for LostReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LostReason::TagNotDetected { id } => write!(f, "tag {id} not detected"),
            LostReason::TooFewLines { found, needed } => {
                write!(f, "{found} lines found, the square needs {needed}")
            }
            LostReason::NoRegion => write!(f, "no dark region in the image"),
            LostReason::StaleFrame { age } => {
                write!(f, "stale frame ({:.1} ms old)", age.as_secs_f64() * 1e3)
            }
        }
    }
}

impl Serialize for LostReason {
    /// As its message (`"tag 0 not detected"`).
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// What perception made of one image.
#[derive(Debug, Clone, PartialEq)]
pub enum Measurement {
    /// The servoed tag: its corners (pixels, detector order) and the better pose solution.
    Tag {
        /// Corners, pixels.
        corners: [Point2<f64>; 4],
        /// `camera_from_target`, refined by VVS.
        camera_from_target: Pose,
        /// RMS reprojection error of that pose, pixels.
        reprojection_error: f64,
    },
    /// The moments of the dark region, in normalized coordinates `x = (u - cx) / fx`,
    /// `y = (v - cy) / fy` (orders 0-3).
    Region {
        /// The raw moments `m_ij`.
        moments: Moments,
    },
    /// The 4 edges of the square (the 4 strongest lines), sorted by `theta`.
    Lines {
        /// `(rho, theta)` in normalized coordinates, the normal from dark to bright, and the
        /// line's end points (undistorted pixels).
        lines: [(f64, f64, [Point2<f64>; 2]); 4],
        /// The same lines in undistorted pixels `(rho_px, theta_px)`.
        pixel_lines: [(f64, f64); 4],
    },
    /// Nothing usable in the image.
    Lost {
        /// Why.
        reason: LostReason,
    },
}

/// What the arm is told to do for the next control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command<'a> {
    /// Follow these joint velocities (rad/s or m/s), one per joint.
    JointVelocity(&'a [f64]),
    /// Stop: zero joint velocities.
    Stop,
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum StopReason {
    /// The image error fell below the threshold.
    Converged,
    /// The iteration limit went by.
    MaxIterations,
    /// Perception lost the features; the arm was commanded to stop at once.
    FeaturesLost {
        /// What perception said.
        reason: LostReason,
    },
    /// The law's Jacobian lost rank (a singular configuration); the arm was stopped.
    SingularLaw {
        /// Its rank.
        rank: usize,
        /// The rank it needs.
        needed: usize,
    },
    /// A joint reached one of its position limits; the arm was stopped.
    JointLimit {
        /// The joint (0-based).
        joint: usize,
        /// Its position (rad or m).
        position: f64,
    },
    /// The source has no more frames (the end of a recording).
    EndOfSource,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged => write!(f, "converged"),
            StopReason::MaxIterations => write!(f, "iteration limit reached"),
            StopReason::FeaturesLost { reason } => write!(f, "features lost: {reason}"),
            StopReason::SingularLaw { rank, needed } => {
                write!(f, "singular law: rank {rank} of {needed}")
            }
            StopReason::JointLimit { joint, position } => {
                write!(f, "joint {} at its limit (q = {position})", joint + 1)
            }
            StopReason::EndOfSource => write!(f, "end of the source"),
        }
    }
}
