//! Camera models (Dombre & Khalil ch. 6, [6.12] and [6.17]-[6.19]), without OpenCV.
//!
//! Pixel convention, for the whole project: OpenCV's. Pixel centres sit at integer coordinates,
//! `(0, 0)` is the centre of the top-left pixel, u grows to the right and v downwards; camera
//! matrices use this convention. Backends that report another convention (the AprilTag 3 C
//! library reports corners +0.5 px from it) convert at their boundary.
//!
//! * [`Intrinsics`]: the pinhole `u = cx + fx x`, `v = cy + fy y` [6.18] and its inverse [6.17].
//! * [`Distortion`]: OpenCV's radial-tangential model ([`RadialTangential`], k1-k6, p1, p2) and
//!   its fisheye model ([`Fisheye`], k1-k4), with Jacobians and iterative undistortion.
//! * [`Camera`]: intrinsics + distortion + image size; `project` (with the Jacobian
//!   `d(u, v)/d(X, Y, Z)`), `unproject`, `ray`, `undistort_points`. None of them allocates.
//! * [`file`](mod@file): OpenCV FileStorage YAML and ROS camera_info YAML, read and written; the cameras
//!   shipped in `calib/cameras/` ([`file::load`]`("opencv-samples-left")`).

#![warn(missing_docs)]

mod camera;
mod distortion;
mod error;
pub mod file;
mod pinhole;

pub use camera::Camera;
pub use distortion::{Distortion, Fisheye, RadialTangential, UndistortOptions};
pub use error::{CameraError, ProjectionError};
pub use file::{CameraFile, FileFormat};
pub use pinhole::Intrinsics;
