//! Growing polylines: feature tracks in the image and paths in the world.

use kinesight_spatial::Pose;
use nalgebra::Point3;
use rerun::EntityPath;

use crate::error::VizError;
use crate::geometry::{to_rerun_pixel, to_rerun_point};
use crate::recording::{Color, Recording};

/// The path of a frame's origin in 3-D (e.g. the camera's in the world).
#[derive(Debug, Clone)]
pub struct Track3 {
    path: EntityPath,
    points: Vec<[f32; 3]>,
    color: Color,
}

impl Track3 {
    /// An empty path logged at `path`.
    pub fn new(path: &str, color: Color) -> Self {
        Self { path: EntityPath::from(path), points: Vec::new(), color }
    }

    /// Adds the origin of `pose` (its translation).
    pub fn push(&mut self, pose: &Pose) {
        self.push_point(&Point3::from(pose.translation.vector));
    }

    /// Adds a point.
    pub fn push_point(&mut self, p: &Point3<f64>) {
        self.points.push(to_rerun_point(p));
    }

    /// The points so far.
    pub fn points(&self) -> &[[f32; 3]] {
        &self.points
    }

    /// Logs the whole path so far.
    pub fn log(&self, rec: &Recording) -> Result<(), VizError> {
        rec.log_polylines3d(self.path.clone(), [self.points.as_slice()], self.color)
    }
}

/// The tracks of a fixed number of image features (one polyline per feature), in rerun's pixel
/// convention.
#[derive(Debug, Clone)]
pub struct Track2 {
    path: EntityPath,
    strips: Vec<Vec<[f32; 2]>>,
    color: Color,
}

impl Track2 {
    /// No tracks yet, logged at `path`.
    pub fn new(path: &str, color: Color) -> Self {
        Self { path: EntityPath::from(path), strips: Vec::new(), color }
    }

    /// Adds one position per feature (pixels, the project's convention). The first call fixes
    /// the number of features; a call with another number starts the tracks again (the
    /// features changed).
    pub fn push(&mut self, pixels: &[(f64, f64)]) {
        if pixels.len() != self.strips.len() {
            self.strips = vec![Vec::new(); pixels.len()];
        }
        for (strip, &(u, v)) in self.strips.iter_mut().zip(pixels) {
            strip.push(to_rerun_pixel(u, v));
        }
    }

    /// The tracks so far (rerun pixels).
    pub fn strips(&self) -> &[Vec<[f32; 2]>] {
        &self.strips
    }

    /// Logs every track so far.
    pub fn log(&self, rec: &Recording) -> Result<(), VizError> {
        rec.log_polylines2d(self.path.clone(), self.strips.iter().map(Vec::as_slice), self.color)
    }
}
