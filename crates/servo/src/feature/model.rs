//! 3-D models of the observed objects, in the object frame, for building features from a pose
//! (simulation, desired features).

use kinesight_spatial::Pose;
use nalgebra::Vector3;

use crate::error::ServoError;

/// A straight line in space: a point on it and its direction (any length but zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line3d {
    /// A point of the line.
    pub point: Vector3<f64>,
    /// Its direction.
    pub direction: Vector3<f64>,
}

impl Line3d {
    /// The line through `point` along `direction`.
    pub fn new(point: Vector3<f64>, direction: Vector3<f64>) -> Result<Self, ServoError> {
        if !(point.iter().chain(direction.iter()).all(|x| x.is_finite())) {
            return Err(ServoError::NonFinite { what: "3-D line" });
        }
        if direction.norm() == 0.0 {
            return Err(ServoError::Degenerate { feature: "3-D line", reason: "zero direction" });
        }
        Ok(Self { point, direction })
    }

    /// The line seen in the frame `a`, given `a_from_b` and the line in frame b.
    pub fn transformed(&self, a_from_b: &Pose) -> Line3d {
        Line3d {
            point: to_camera(a_from_b, &self.point),
            direction: a_from_b.rotation * self.direction,
        }
    }
}

/// A circle in space: centre, normal of its plane and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle3d {
    /// Centre.
    pub center: Vector3<f64>,
    /// Normal of the circle's plane (any length but zero).
    pub normal: Vector3<f64>,
    /// Radius (positive).
    pub radius: f64,
}

/// A sphere: centre and radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere3d {
    /// Centre.
    pub center: Vector3<f64>,
    /// Radius (positive).
    pub radius: f64,
}

/// An infinite circular cylinder: a point of its axis, the axis direction and the radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder3d {
    /// A point of the axis.
    pub point: Vector3<f64>,
    /// Axis direction (any length but zero).
    pub direction: Vector3<f64>,
    /// Radius (positive).
    pub radius: f64,
}

/// `camera_from_object * p` for a point given as a vector.
#[inline]
pub(crate) fn to_camera(camera_from_object: &Pose, p: &Vector3<f64>) -> Vector3<f64> {
    camera_from_object.rotation * p + camera_from_object.translation.vector
}
