//! The error types of the crate: [`Error`] for images and detectors, [`PoseError`] for pose
//! estimation and hand-eye calibration.

use std::path::PathBuf;

/// Errors of image loading and tag detection. Each names what it is about (the file, the setting,
/// the family, the backend).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An image file could not be read.
    #[error("cannot read image {path}")]
    ImageRead {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An image file was read but could not be decoded.
    #[error("cannot decode image {path}: {reason}")]
    ImageDecode {
        /// The file (or `<memory>` for a buffer).
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// A pixel buffer does not match the image size it is given with.
    #[error(transparent)]
    ImageSize(#[from] kinesight_stage::image::ImageSizeError),
    /// A tag family name that is not one of the known families.
    #[error(
        "unknown tag family {0:?} (known: 16h5, 25h9, 36h10, 36h11, circle21h7, circle49h12, \
         custom48h12, standard41h12, standard52h13)"
    )]
    UnknownFamily(String),
    /// A family's code table is not usable, or an id is not in it.
    #[error(transparent)]
    TagLayout(#[from] kinesight_stage::tag::TagLayoutError),
    /// A backend name that is neither `c` nor `kornia`.
    #[error("unknown AprilTag backend {0:?} (known: c, kornia)")]
    UnknownBackend(String),
    /// The family exists but the backend cannot detect it.
    #[error("tag family {family} is not supported by the {backend} backend")]
    UnsupportedFamily {
        /// The family's canonical name.
        family: &'static str,
        /// The backend's name.
        backend: &'static str,
    },
    /// A detector setting out of its range, or not supported by the backend.
    #[error("invalid detector setting {name} for the {backend} backend: {reason}")]
    InvalidSetting {
        /// The setting's field name in [`crate::apriltag::DetectorConfig`].
        name: &'static str,
        /// The backend's name.
        backend: &'static str,
        /// Why it is refused.
        reason: String,
    },
    /// The backend itself failed (allocation, internal error).
    #[error("{backend} AprilTag backend failed: {reason}")]
    Backend {
        /// The backend's name.
        backend: &'static str,
        /// What it said.
        reason: String,
    },
}

/// Errors of pose estimation and hand-eye calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// Fewer correspondences than the method needs.
    #[error("{method} needs at least {needed} point correspondences, got {got}")]
    NotEnoughPoints {
        /// The method.
        method: &'static str,
        /// The minimum.
        needed: usize,
        /// What was given.
        got: usize,
    },
    /// The 3-D and 2-D point lists differ in length.
    #[error("{object} object points but {image} image points")]
    LengthMismatch {
        /// Number of object (3-D) points.
        object: usize,
        /// Number of image (2-D) points.
        image: usize,
    },
    /// A coordinate or parameter is NaN or infinite.
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
    /// The points do not determine a pose (collinear, coincident, all at one depth...).
    #[error("degenerate configuration: {0}")]
    Degenerate(&'static str),
    /// RANSAC found no model with enough inliers.
    #[error("RANSAC found no pose with at least {needed} inliers in {iterations} iterations")]
    NoConsensus {
        /// Inliers required.
        needed: usize,
        /// Iterations run.
        iterations: usize,
    },
    /// Hand-eye calibration input is unusable.
    #[error("hand-eye calibration: {0}")]
    HandEye(String),
}

impl From<kinesight_stage::tag::UnknownFamilyError> for Error {
    fn from(e: kinesight_stage::tag::UnknownFamilyError) -> Self {
        Error::UnknownFamily(e.0)
    }
}
