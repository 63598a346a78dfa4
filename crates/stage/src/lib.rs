//! The closed loop's vocabulary: the messages that travel between its stages and the traits a
//! stage implements, so that any frame source (a simulated camera, a recording, a video file, a
//! live camera), any arm (a simulated robot, recorded joint states, none), any perception and
//! any law plug into the same loop (`kinesight-pipeline`).
//!
//! * [`image`]: the 8-bit gray image a frame carries.
//! * [`tag`]: AprilTag families, their code layouts and a tag's 3-D corners.
//! * [`moments`]: the region moments a measurement carries, and those of a polygon.
//! * [`message`]: frames, arm states, measurements, commands, why a loop stops.
//! * [`stage`]: the stage traits ([`FrameSource`], [`Arm`], [`Perception`], [`Law`]).
//!
//! Conventions (those of the whole project): pixel centres at integer coordinates (OpenCV's);
//! poses are `kinesight_spatial::Pose` named for what they map; SI units and radians.

#![warn(missing_docs)]

pub mod image;
pub mod message;
pub mod moments;
pub mod stage;
pub mod tag;

pub use image::GrayImage;
pub use message::{ArmState, Command, Frame, LostReason, Measurement, Mounting, StopReason, Truth};
pub use stage::{Arm, ArmStatistics, FrameSource, Law, LawOutput, Perception, StageError};
pub use tag::{FamilyLayout, TagFamily};
