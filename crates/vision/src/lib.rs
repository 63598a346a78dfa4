//! Image processing for visual servoing: AprilTag detection, pose estimation, hand-eye
//! calibration and region moments.
//!
//! * [`apriltag`]: one detector interface ([`TagDetector`]) with two backends, the AprilTag 3 C
//!   library ([`CTagDetector`]) and kornia-apriltag ([`KorniaTagDetector`], feature `kornia`).
//! * [`pose`]: planar pose from a tag's 4 corners with both solutions of the planar ambiguity
//!   (IPPE on the homography, refined by virtual visual servoing); general PnP from 2-D/3-D
//!   correspondences (DLT for non-planar points, IPPE for planar ones, RANSAC, VVS) with a pose
//!   covariance.
//! * [`handeye`]: eye-in-hand and eye-to-hand calibration (Tsai-Lenz, Park-Martin, then a joint
//!   nonlinear refinement).
//! * [`moments`]: thresholding, connected components and region moments up to order 3.
//! * [`image`](mod@image): 8-bit gray images, loaded from PNG and JPEG files.
//! * [`perception`]: the closed loop's perception stage (a tag and its pose, the edges of a
//!   square, a region's moments).
//! * On OpenCV (feature `opencv`): [`calib`] (chessboard calibration), [`klt`] (corners and
//!   tracking), [`lines`], [`video`] (video files and camera devices in, video files out).
//!
//! Conventions (those of the whole project): pixel centres at integer coordinates (OpenCV's;
//! every backend is converted at its boundary); poses are `kinesight_spatial::Pose` named for
//! what they map (`camera_from_object` is ViSP's `cMo`); SI units and radians.

#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it rejects NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod apriltag;
#[cfg(feature = "opencv")]
pub mod calib;
#[cfg(feature = "opencv")]
pub mod cv;
mod error;
pub mod handeye;
pub mod image;
#[cfg(feature = "opencv")]
pub mod klt;
#[cfg(feature = "opencv")]
pub mod lines;
pub mod moments;
pub mod perception;
pub mod pose;
#[cfg(feature = "opencv")]
pub mod video;

#[cfg(feature = "kornia")]
pub use apriltag::KorniaTagDetector;
pub use apriltag::{
    Backend, CTagDetector, DetectorConfig, TagDetection, TagDetector, TagFamily, new_detector,
};
#[cfg(feature = "opencv")]
pub use calib::{CalibrationReport, Chessboard, calibrate, calibrate_from_images, find_chessboard};
#[cfg(feature = "opencv")]
pub use cv::CvError;
pub use error::{Error, PoseError};
pub use image::{GrayImage, JpegDecoder, load_gray, load_gray_with};
#[cfg(feature = "opencv")]
pub use klt::{CornerDetector, KltTracker};
#[cfg(feature = "opencv")]
pub use lines::{ImageLine, LineDetector};
#[cfg(feature = "opencv")]
pub use video::{VideoReader, VideoSource, VideoWriter};
