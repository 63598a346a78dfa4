//! Recorded image sequences: the dataset format, a recorder, a reader (with an importer for
//! ViSP's AprilTag-grid sequence) and replay through tag detection and pose.
//!
//! The format (datasets/README.md, [`format`](mod@format)): a folder with `camera.yaml` (OpenCV
//! FileStorage or ROS camera_info), `frames.csv` (index, timestamp, file, optional ground-truth
//! `cMo` pose vector and joints) and the frames (PNG or JPEG, gray or colour; the recorder writes
//! 8-bit gray PNG under `frames/`).
//!
//! * [`DatasetWriter`]: `--record DIR` of any run. One PNG and one flushed CSV row per frame, so
//!   what was recorded survives a run that fails later.
//! * [`Dataset`]: opens a folder in the kinesight layout or ViSP's `rbt/sequence` layout
//!   ([`visp_rbt`], read in place or converted once with [`visp_rbt::convert`]); refuses one
//!   without a camera file, and a malformed `frames.csv` with the line and column.
//! * [`replay()`] / [`Replayer`]: `kinesight replay DIR`. Each frame through AprilTag detection
//!   and both tag poses, reported ([`FrameReport`]: index, timestamp, detections, poses,
//!   timing) to a progress callback; missing or corrupt frames are skipped with their name and
//!   the run goes on; a [`ReplaySummary`] at the end (frames, skipped with reasons, detection
//!   rate).
//!
//! * [`Replayer::run_video`] (feature `opencv`, on by default): the same replay on a video file
//!   or a live camera device (kinesight-vision's [`VideoReader`](kinesight_vision::VideoReader),
//!   OpenCV's videoio) with a camera model given apart, optionally recording what it reads as a
//!   dataset. [`Dataset::open`] refuses a video file ([`DatasetError::VideoUnsupported`]): it
//!   carries no camera model.
//!
//! * [`DatasetSource`] and [`RecordedArm`]: a recording as the closed loop's frame source and
//!   arm (its frames, timestamps and joint states), for `kinesight run --source DIR`.
//!
//! Conventions: pixels in OpenCV's convention (pixel centres at integer coordinates), poses
//! named for what they map (`camera_from_target` is ViSP's `cMo`), pose vectors
//! `(tx, ty, tz, theta-u)` [6.44], SI units.

#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate: it rejects NaN along with the out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod error;
pub mod format;
mod reader;
pub mod replay;
mod stages;
pub mod visp_rbt;
mod writer;

pub use error::DatasetError;
pub use format::FrameMeta;
pub use reader::{Dataset, Layout};
#[cfg(feature = "opencv")]
pub use replay::VideoReplay;
pub use replay::{
    FrameReport, FrameTiming, Progress, ReplayConfig, ReplayEvent, ReplaySummary, Replayer,
    SkippedFrame, TagObservation, TagPose, replay,
};
#[cfg(feature = "opencv")]
pub use stages::VideoFrameSource;
pub use stages::{DatasetSource, RecordedArm};
pub use writer::{DatasetWriter, FrameRow, WriterOptions};
