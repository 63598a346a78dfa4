//! Pose estimation from 2-D/3-D point correspondences.
//!
//! * [`tag_pose`] / [`planar_pose`]: a planar target (a tag's 4 corners, or any points on
//!   `z = 0`), homography-based (IPPE), returning **both** solutions of the planar ambiguity
//!   with their reprojection errors ([`PlanarPoses`]), each refined by VVS.
//! * [`solve_pnp`]: general correspondences: an initial pose by the DLT (non-planar points, at
//!   least 6) or IPPE (planar points, at least 4), refined by VVS, with a covariance.
//! * [`solve_pnp_ransac`]: the same with RANSAC against outliers.
//! * [`refine_pose_vvs`], [`pose_covariance`], [`reprojection_rms`]: the building blocks.
//!
//! Poses are `camera_from_object` (ViSP's `cMo`): `X_camera = cMo * X_object`. Image points are
//! pixels in OpenCV's convention; the intrinsics are `kinesight_camera::Intrinsics` (no
//! distortion: undistort the points first).

mod homography;
mod planar;
mod pnp;
mod vvs;

use kinesight_camera::Intrinsics;
use kinesight_spatial::Pose;
use nalgebra::{Point2, Point3};

pub use kinesight_stage::tag::tag_object_points;

pub use homography::{apply_homography, homography_dlt};
pub use planar::{orthonormalize_rotation, planar_pose};
pub use pnp::{PnpSolution, RansacSettings, solve_pnp, solve_pnp_ransac};
pub use vvs::{VvsReport, VvsSettings, pose_covariance, refine_pose_vvs, reprojection_rms};

use crate::PoseError;

/// A pose with its RMS pixel reprojection error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSolution {
    /// The pose of the object in the camera frame (ViSP's `cMo`).
    pub camera_from_object: Pose,
    /// RMS reprojection error, pixels: `sqrt(sum_i |pi(cMo X_i) - m_i|^2 / n)`.
    pub reprojection_error: f64,
}

/// The two poses of a planar target (the planar ambiguity), the better first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPoses {
    /// The solution with the smaller reprojection error.
    pub best: PoseSolution,
    /// The other solution of the ambiguity.
    pub second: PoseSolution,
}

impl PlanarPoses {
    /// `second.reprojection_error / best.reprojection_error`: large (say > 2) when the ambiguity
    /// is resolved, near 1 when it is not (infinite when `best` is exact).
    pub fn ambiguity_ratio(&self) -> f64 {
        self.second.reprojection_error / self.best.reprojection_error
    }
}

/// Both poses of a tag of side `tag_size` (metres) from its 4 corners (pixels, OpenCV
/// convention, the order of [`crate::TagDetection::corners`]): [`planar_pose`] on
/// [`tag_object_points`].
pub fn tag_pose(
    corners: &[Point2<f64>; 4],
    k: &Intrinsics,
    tag_size: f64,
    settings: &VvsSettings,
) -> Result<PlanarPoses, PoseError> {
    if !(tag_size.is_finite() && tag_size > 0.0) {
        return Err(PoseError::NonFinite("tag size (must be finite and positive)"));
    }
    planar_pose(&tag_object_points(tag_size), corners, k, settings)
}

/// Projects `object` (object frame) to pixels through `camera_from_object` and `k`; `None` for
/// points not in front of the camera.
pub fn project_points(
    camera_from_object: &Pose,
    object: &[Point3<f64>],
    k: &Intrinsics,
) -> Vec<Option<Point2<f64>>> {
    object
        .iter()
        .map(|x| {
            let p = camera_from_object * x;
            (p.z > 0.0).then(|| {
                let (u, v) = k.pixel_from_normalized(p.x / p.z, p.y / p.z);
                Point2::new(u, v)
            })
        })
        .collect()
}
