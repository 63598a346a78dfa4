//! Image points: normalized [6.16], pixels [6.19] with zoom [6.20], depth ratio log(Z/Z*) and
//! polar coordinates.

use kinesight_camera::Intrinsics;
use kinesight_spatial::Pose;
use nalgebra::Vector3;

use super::model::to_camera;
use super::{Feature, Row, difference, point_rows, wrap_angle};
use crate::error::{ServoError, finite, positive_depth};

/// A 2-D point in normalized coordinates `(x, y) = (X/Z, Y/Z)` [6.12] with its depth `Z`
/// (estimated, or the desired depth for a desired feature), ViSP's `vpFeaturePoint`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImagePoint {
    /// Normalized x.
    pub x: f64,
    /// Normalized y.
    pub y: f64,
    /// Depth Z (m), used only by the interaction matrix.
    pub z: f64,
}

impl ImagePoint {
    /// From a measurement: normalized coordinates and a depth estimate (positive).
    pub fn new(x: f64, y: f64, z: f64) -> Result<Self, ServoError> {
        finite(x, "image point x")?;
        finite(y, "image point y")?;
        positive_depth(z, "image point")?;
        Ok(Self { x, y, z })
    }

    /// From pixel coordinates and a depth estimate, through the intrinsics [6.17].
    pub fn from_pixel(u: f64, v: f64, z: f64, camera: &Intrinsics) -> Result<Self, ServoError> {
        let (x, y) = camera.normalized_from_pixel(u, v);
        Self::new(x, y, z)
    }

    /// The projection [6.12] of a point given in the camera frame.
    pub fn from_camera_point(p: &Vector3<f64>) -> Result<Self, ServoError> {
        positive_depth(p.z, "projected point")?;
        Self::new(p.x / p.z, p.y / p.z, p.z)
    }

    /// The projection of the object point `object_point` seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        object_point: &Vector3<f64>,
    ) -> Result<Self, ServoError> {
        Self::from_camera_point(&to_camera(camera_from_object, object_point))
    }

    /// The interaction matrix [6.16].
    #[inline]
    pub fn rows(&self) -> [Row; 2] {
        // [6.16]
        point_rows(self.x, self.y, 1.0 / self.z)
    }
}

impl Feature for ImagePoint {
    fn dim(&self) -> usize {
        2
    }
    fn value(&self, out: &mut [f64]) {
        out[0] = self.x;
        out[1] = self.y;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        let r = self.rows();
        out[0] = r[0];
        out[1] = r[1];
    }
}

/// A 2-D point in pixels `(u, v)` with its depth, through pinhole intrinsics (no distortion):
/// `L_p = diag(fx, fy) L_x(x, y, Z)` with `(x, y)` from the pixels [6.17], [6.19].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelPoint {
    /// Pixel column.
    pub u: f64,
    /// Pixel row.
    pub v: f64,
    /// Depth Z (m).
    pub z: f64,
    /// The camera intrinsics.
    pub camera: Intrinsics,
}

impl PixelPoint {
    /// From a measurement: pixel coordinates and a depth estimate.
    pub fn new(u: f64, v: f64, z: f64, camera: Intrinsics) -> Result<Self, ServoError> {
        finite(u, "pixel u")?;
        finite(v, "pixel v")?;
        positive_depth(z, "pixel point")?;
        if !(camera.fx.is_finite() && camera.fy.is_finite() && camera.fx != 0.0 && camera.fy != 0.0)
        {
            return Err(ServoError::InvalidParameter {
                name: "intrinsics",
                reason: format!(
                    "focal lengths fx = {}, fy = {} must be finite and non-zero",
                    camera.fx, camera.fy
                ),
            });
        }
        Ok(Self { u, v, z, camera })
    }

    /// The image in pixels of the object point seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        object_point: &Vector3<f64>,
        camera: Intrinsics,
    ) -> Result<Self, ServoError> {
        let p = ImagePoint::from_model(camera_from_object, object_point)?;
        let (u, v) = camera.pixel_from_normalized(p.x, p.y);
        Self::new(u, v, p.z, camera)
    }

    /// The normalized point [6.17].
    pub fn normalized(&self) -> ImagePoint {
        let (x, y) = self.camera.normalized_from_pixel(self.u, self.v);
        ImagePoint { x, y, z: self.z }
    }

    /// The interaction matrix [6.19].
    pub fn rows(&self) -> [Row; 2] {
        let [mut a, mut b] = self.normalized().rows();
        a.iter_mut().for_each(|x| *x *= self.camera.fx);
        b.iter_mut().for_each(|x| *x *= self.camera.fy);
        [a, b]
    }

    /// The zoom column of [6.20]: `d(u, v)/dt = L_p v + zoom_column(f) * df/dt`, with `f` the
    /// metric focal length (so that `fx = f / l_x`).
    pub fn zoom_column(&self, focal_length: f64) -> [f64; 2] {
        // [6.20]
        [(self.u - self.camera.cx) / focal_length, (self.v - self.camera.cy) / focal_length]
    }
}

impl Feature for PixelPoint {
    fn dim(&self) -> usize {
        2
    }
    fn value(&self, out: &mut [f64]) {
        out[0] = self.u;
        out[1] = self.v;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        let r = self.rows();
        out[0] = r[0];
        out[1] = r[1];
    }
}

/// The depth feature `log(Z / Z*)` of 2 1/2-D servoing [6.73] (ViSP's `vpFeatureDepth`), with
/// `L = [0, 0, -1/Z, -y, x, 0]`. Its desired value is 0 (`Z = Z*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthFeature {
    /// Normalized x of the point.
    pub x: f64,
    /// Normalized y of the point.
    pub y: f64,
    /// Current depth Z.
    pub z: f64,
    /// Desired depth Z*.
    pub z_desired: f64,
}

impl DepthFeature {
    /// From the point's image coordinates, its depth and the desired depth (or the depth
    /// ratio `Z/Z*` estimated from a homography, with `z_desired = 1` and `z` the ratio times a
    /// coarse `Z*` for the interaction matrix).
    pub fn new(x: f64, y: f64, z: f64, z_desired: f64) -> Result<Self, ServoError> {
        finite(x, "depth feature x")?;
        finite(y, "depth feature y")?;
        positive_depth(z, "depth feature Z")?;
        positive_depth(z_desired, "depth feature Z*")?;
        Ok(Self { x, y, z, z_desired })
    }

    /// The desired feature: `s* = log(Z*/Z*) = 0`.
    pub fn desired(x: f64, y: f64, z_desired: f64) -> Result<Self, ServoError> {
        Self::new(x, y, z_desired, z_desired)
    }

    /// The feature of the object point seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        object_point: &Vector3<f64>,
        z_desired: f64,
    ) -> Result<Self, ServoError> {
        let p = ImagePoint::from_model(camera_from_object, object_point)?;
        Self::new(p.x, p.y, p.z, z_desired)
    }
}

impl Feature for DepthFeature {
    fn dim(&self) -> usize {
        1
    }
    fn value(&self, out: &mut [f64]) {
        out[0] = (self.z / self.z_desired).ln();
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        // d log Z / dt = Zdot / Z, Zdot = -vz - Y wx + X wy  (third row of [6.14])
        out[0] = [0.0, 0.0, -1.0 / self.z, -self.y, self.x, 0.0];
    }
}

/// An image point in polar coordinates `rho = sqrt(x^2 + y^2)`, `theta = atan2(y, x)` (ViSP's
/// `vpFeaturePointPolar`). Undefined at the image centre (`rho = 0`), which the constructors
/// report as an error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolarPoint {
    /// Distance to the principal point (normalized units).
    pub rho: f64,
    /// Polar angle.
    pub theta: f64,
    /// Depth Z (m).
    pub z: f64,
}

impl PolarPoint {
    /// From normalized coordinates and a depth.
    pub fn from_cartesian(x: f64, y: f64, z: f64) -> Result<Self, ServoError> {
        let p = ImagePoint::new(x, y, z)?;
        let rho = p.x.hypot(p.y);
        if rho < 1e-12 {
            return Err(ServoError::Degenerate {
                feature: "polar point",
                reason: "the point is at the image centre",
            });
        }
        Ok(Self { rho, theta: p.y.atan2(p.x), z })
    }

    /// The polar image of the object point seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        object_point: &Vector3<f64>,
    ) -> Result<Self, ServoError> {
        let p = ImagePoint::from_model(camera_from_object, object_point)?;
        Self::from_cartesian(p.x, p.y, p.z)
    }
}

impl Feature for PolarPoint {
    fn dim(&self) -> usize {
        2
    }
    fn value(&self, out: &mut [f64]) {
        out[0] = self.rho;
        out[1] = self.theta;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        out[0] = self.rho - desired.rho;
        out[1] = wrap_angle(self.theta - desired.theta);
    }
    fn interaction(&self, out: &mut [Row]) {
        // chain rule on [6.16]: d rho = c dx + s dy, d theta = (-s dx + c dy) / rho
        let (s, c) = self.theta.sin_cos();
        let [lx, ly] = point_rows(self.rho * c, self.rho * s, 1.0 / self.z);
        out[0] = super::combine(c, &lx, s, &ly);
        out[1] = super::combine(-s / self.rho, &lx, c / self.rho, &ly);
    }
}
