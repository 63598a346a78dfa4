//! Conversions at the rerun boundary and the geometry the 3-D view needs.
//!
//! * Pixels: the project's convention puts pixel centres at integer coordinates (OpenCV's);
//!   rerun's puts the first pixel's centre at `(0.5, 0.5)`. [`to_rerun_pixel`] adds half a pixel.
//! * The pinhole: rerun's `image_from_camera` is the intrinsic matrix `K` of [6.18] (column
//!   major), its principal point shifted by the same half pixel ([`pinhole_matrix`]).
//! * Poses: a [`Pose`] named `parent_from_child` becomes a rerun transform with the same
//!   meaning (rerun's default relation): translation and unit quaternion ([`transform_parts`]).
//! * [`backproject_to_plane`]: the point of a plane seen at a pixel (ray-plane intersection).

use kinesight_camera::{Camera, Intrinsics};
use kinesight_spatial::Pose;
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// Offset from the project's pixel coordinates to rerun's (pixels).
pub const RERUN_PIXEL_OFFSET: f64 = 0.5;

/// A pixel `(u, v)` in the project's convention as rerun's 2-D position.
#[inline]
pub fn to_rerun_pixel(u: f64, v: f64) -> [f32; 2] {
    [(u + RERUN_PIXEL_OFFSET) as f32, (v + RERUN_PIXEL_OFFSET) as f32]
}

/// The inverse of [`to_rerun_pixel`].
#[inline]
pub fn from_rerun_pixel(p: [f32; 2]) -> (f64, f64) {
    (f64::from(p[0]) - RERUN_PIXEL_OFFSET, f64::from(p[1]) - RERUN_PIXEL_OFFSET)
}

/// Rerun's `image_from_camera` for these intrinsics, column major: `K` of [6.18]
/// (`u = fx x + cx`, `v = fy y + cy`) with the principal point in rerun's pixel convention.
pub fn pinhole_matrix(k: &Intrinsics) -> [[f32; 3]; 3] {
    let [cx, cy] = to_rerun_pixel(k.cx, k.cy);
    [[k.fx as f32, 0.0, 0.0], [0.0, k.fy as f32, 0.0], [cx, cy, 1.0]]
}

/// A pose as rerun's translation and quaternion `[x, y, z, w]` (unit, `w >= 0`).
pub fn transform_parts(pose: &Pose) -> ([f32; 3], [f32; 4]) {
    let t = pose.translation.vector;
    let q = UnitQuaternion::from_rotation_matrix(&pose.rotation);
    // q and -q are the same rotation: pick w >= 0 so equal rotations log equal values
    let c = if q.w < 0.0 { -q.coords } else { q.coords };
    ([t.x as f32, t.y as f32, t.z as f32], [c.x as f32, c.y as f32, c.z as f32, c.w as f32])
}

/// A 3-D point as rerun's position.
#[inline]
pub fn to_rerun_point(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// The point of the plane `z = 0` of frame P seen at pixel `(u, v)`, in P's coordinates, with
/// the plane at `camera_from_plane`: the ray `X = s d` (`d` the unit ray through the pixel,
/// distortion removed, [6.17]) meets the plane `n . (X - t) = 0` (`n` the plane's z axis and `t`
/// its origin in the camera frame) at `s = (n . t) / (n . d)`; `None` when the ray is parallel to
/// the plane, meets it behind the camera, or the pixel cannot be unprojected.
pub fn backproject_to_plane(
    camera: &Camera,
    u: f64,
    v: f64,
    camera_from_plane: &Pose,
) -> Option<Point3<f64>> {
    let d = camera.ray(u, v).ok()?;
    let n: Vector3<f64> = camera_from_plane.rotation.matrix().column(2).into_owned();
    let t = camera_from_plane.translation.vector;
    let denominator = n.dot(&d);
    if denominator.abs() < 1e-12 {
        return None;
    }
    let s = n.dot(&t) / denominator;
    if !(s > 0.0) || !s.is_finite() {
        return None;
    }
    let in_camera = Point3::from(d.into_inner() * s);
    let mut p = camera_from_plane.inverse_transform_point(&in_camera);
    p.z = 0.0; // on the plane by construction; drop the rounding
    Some(p)
}
