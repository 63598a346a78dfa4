//! Rerun logging of the project's types (the rerun SDK is used here only).
//!
//! * [`Recording`]: a rerun recording stream writing to an `.rrd` file, a spawned viewer
//!   ([`Viewer::Spawn`]), a running viewer ([`Viewer::Connect`]), any two of them at once, or
//!   memory (tests); two timelines, `frame` (sequence) and `sim_time` (duration), and no
//!   wall-clock `log_time` timeline, so that a lock-step run logs the same data run after run.
//! * Typed logging on [`Recording`]: 8-bit gray images, cameras (pinhole from
//!   [`kinesight_camera::Camera`], pose from a [`kinesight_spatial::Pose`]), poses and axes, 2-D
//!   points, 3-D points and polylines, scalar time series with their names, text events.
//! * [`RobotView`]: a serial robot's links from its forward model [1.10] (one transform per link
//!   frame, a skeleton through the frame origins); [`Track2`] and [`Track3`]: growing
//!   polylines (feature tracks in the image, the camera's path in the world).
//! * [`geometry`]: the conversions at the boundary (pixel convention, pinhole matrix, poses to
//!   rerun transforms) and the back-projection of pixels onto a plane (to draw a target seen in
//!   an image in 3-D).
//! * [`rerun_executable`]: finds the rerun viewer/CLI (`KINESIGHT_RERUN`, the venv made by
//!   `cargo xtask install`, or `PATH`).
//!
//! # Entity paths
//!
//! The servo pipeline's sink (kinesight-pipeline's `RerunSink`) logs this tree; the constants
//! are in [`paths`]. "static" entries are logged once, the others once per frame on both
//! timelines.
//!
//! ```text
//! world                          view coordinates: right-handed, z up (static)
//! world/robot/base               Transform3D world_from_base + axes (static)
//! world/robot/link_<j>           Transform3D world_from_link_j, j = 1..n (axes static)
//! world/robot/tool               Transform3D world_from_tool (axes static)
//! world/robot/skeleton           LineStrips3D through the base, link and tool origins
//! world/camera                   Transform3D world_from_camera (axes static)
//! world/camera/image             Pinhole (static) + Image: the frame the camera took
//! world/camera/image/detected    Points2D: the features perception measured (empty when lost)
//! world/camera/image/desired     Points2D: the desired features (static)
//! world/camera/image/tracks      LineStrips2D: each detected feature's path so far
//! world/camera/target_estimate   Transform3D camera_from_target as estimated (tags; axes static)
//! world/camera_path              LineStrips3D: the camera's origin so far
//! world/target                   Transform3D world_from_target, the true pose (axes static)
//! world/target/outline           LineStrips3D: the target's feature points in its own frame
//! plots/error_norm               Scalars ||e||
//! plots/image_error_px           Scalars: largest image-point error (pixels)
//! plots/error                    Scalars e = s - s* (one series per component, named e_1..)
//! plots/pose_error               Scalars: true translation (mm) and rotation (deg) errors
//! plots/twist                    Scalars: the commanded camera twist (vx vy vz wx wy wz)
//! plots/joints/q                 Scalars: joint positions q_1..q_n
//! plots/joints/qd                Scalars: joint velocities
//! plots/joints/qd_command        Scalars: joint velocities the law commanded
//! plots/joints/tau               Scalars: joint torques
//! latency/render                 Scalars (ms), WALL CLOCK: rendering
//! latency/perceive               Scalars (ms), WALL CLOCK: detection and pose
//! latency/decide                 Scalars (ms), WALL CLOCK: features, interaction matrix, law
//! latency/frame_to_command       Scalars (ms), WALL CLOCK: frame taken to command sent
//! events                         TextLog: convergence, safety stops, interruptions
//! ```
//!
//! Everything outside `latency/` is a function of the simulation only: in lock step two runs
//! log the same values at the same times (`rerun rrd compare` agrees once `latency/` is
//! dropped); the recording id and the recording's start time are the only other differences.
//! The `latency/` series are wall-clock durations by nature, logged on the same timelines.
//!
//! # Conventions at the boundary
//!
//! The project puts pixel centres at integer coordinates (OpenCV's convention); rerun puts the
//! centre of the first pixel at `(0.5, 0.5)`. Every 2-D position and the pinhole's principal
//! point are shifted by `+0.5` px here ([`geometry::to_rerun_pixel`]), so points land on the
//! pixels they name. The pinhole is the camera's intrinsics without its distortion (rerun has no
//! distortion model): 2-D overlays are exact, 3-D objects projected by the viewer into a
//! distorted image are off by the distortion. Rerun stores `f32`: positions are rounded to about
//! 1e-7 relative.

#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate: it rejects NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod error;
pub mod geometry;
pub mod paths;
mod recording;
mod robot;
mod track;
mod viewer;

pub use error::VizError;
pub use recording::{Color, MemoryRecording, Recording, RecordingOptions, Viewer};
pub use robot::RobotView;
pub use track::{Track2, Track3};
pub use viewer::{RERUN_ENV, RERUN_VERSION, VENV_DIR, rerun_executable};

/// The rerun SDK this crate logs with (for advanced use: custom archetypes).
pub use rerun;
