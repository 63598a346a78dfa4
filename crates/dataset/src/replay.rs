//! Replay: every frame of a dataset through tag detection and pose, with a per-frame report, a
//! progress callback and a summary. A missing or corrupt frame is reported (by name) and
//! skipped; the run goes on.
//!
//! The reports are plain data (and JSON through [`FrameReport::to_json`]); logging them to rerun
//! is the viz crate's job.

use std::fmt;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use kinesight_camera::Camera;
use kinesight_spatial::pose_to_vector;
use kinesight_vision::pose::{PlanarPoses, PoseSolution, VvsSettings, tag_pose};
use kinesight_vision::{
    Backend, DetectorConfig, GrayImage, TagDetection, TagDetector, new_detector,
};
use nalgebra::Point2;
use serde_json::{Value, json};

use crate::error::DatasetError;
use crate::reader::Dataset;

/// Settings of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// The detector backend (default: the AprilTag 3 C library).
    pub backend: Backend,
    /// The detector's settings (default: tag36h11, decimation 2).
    pub detector: DetectorConfig,
    /// Side of the tags' outer black square, metres, for the poses. `None` (default): the
    /// dataset's own when it has one ([`Dataset::tag_size`]), else no poses.
    pub tag_size: Option<f64>,
    /// Settings of the pose refinement.
    pub vvs: VvsSettings,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            backend: Backend::C,
            detector: DetectorConfig::default(),
            tag_size: None,
            vvs: VvsSettings::default(),
        }
    }
}

/// A tag's pose in a frame.
#[derive(Debug, Clone, PartialEq)]
pub enum TagPose {
    /// No tag size was known: no pose computed.
    NotRequested,
    /// Both solutions of the planar ambiguity, the better first.
    Solved(PlanarPoses),
    /// The pose could not be computed (degenerate corners, a corner that cannot be
    /// undistorted); the reason.
    Failed(String),
}

/// One detected tag with its pose.
#[derive(Debug, Clone, PartialEq)]
pub struct TagObservation {
    /// The detection (corners in the project's pixel convention, as detected: distorted).
    pub detection: TagDetection,
    /// Its pose (from the undistorted corners).
    pub pose: TagPose,
}

/// Where a frame's time went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameTiming {
    /// Reading and decoding the frame.
    pub load: Duration,
    /// Tag detection.
    pub detect: Duration,
    /// Pose estimation of all its tags.
    pub pose: Duration,
}

impl FrameTiming {
    /// The sum of the three stages.
    pub fn total(&self) -> Duration {
        self.load + self.detect + self.pose
    }
}

/// What replay found in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameReport {
    /// The frame's position in the dataset's list (from 0).
    pub position: usize,
    /// The frame's index in the recording.
    pub index: u64,
    /// Its timestamp, seconds, if known.
    pub timestamp: Option<f64>,
    /// Its file, relative to the dataset folder.
    pub file: PathBuf,
    /// The tags detected, in the detector's order (family, id, position).
    pub tags: Vec<TagObservation>,
    /// Per-stage timing.
    pub timing: FrameTiming,
}

/// A frame replay could not use, and why.
#[derive(Debug)]
pub struct SkippedFrame {
    /// The frame's position in the dataset's list.
    pub position: usize,
    /// The frame's index in the recording.
    pub index: u64,
    /// Its file, relative to the dataset folder.
    pub file: PathBuf,
    /// Why it was skipped (the message names the file).
    pub error: DatasetError,
}

/// How far a replay has got, for progress bars.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Frames handled so far (processed or skipped), this one included.
    pub done: usize,
    /// Frames in the dataset.
    pub total: usize,
}

impl Progress {
    /// `done / total` (1 for an empty dataset).
    pub fn fraction(&self) -> f64 {
        if self.total == 0 { 1.0 } else { self.done as f64 / self.total as f64 }
    }

    /// A text progress bar `[#####.....] 5/10` with `width` cells.
    pub fn bar(&self, width: usize) -> String {
        let filled = ((self.fraction() * width as f64).round() as usize).min(width);
        format!(
            "[{}{}] {}/{}",
            "#".repeat(filled),
            ".".repeat(width - filled),
            self.done,
            self.total
        )
    }
}

/// What the progress callback of [`Replayer::run`] is told after each frame.
#[derive(Debug, Clone, Copy)]
pub enum ReplayEvent<'a> {
    /// A frame was processed.
    Frame(&'a FrameReport),
    /// A frame was skipped.
    Skipped(&'a SkippedFrame),
}

/// The outcome of a replay.
#[derive(Debug, Default)]
pub struct ReplaySummary {
    /// Frames in the dataset.
    pub frames: usize,
    /// Frames processed.
    pub processed: usize,
    /// Frames skipped, with the reasons.
    pub skipped: Vec<SkippedFrame>,
    /// Processed frames with at least one detection.
    pub frames_with_detections: usize,
    /// Detections in all frames.
    pub detections: usize,
    /// Poses that could not be computed.
    pub pose_failures: usize,
    /// Time spent per stage, summed over the processed frames.
    pub timing: FrameTiming,
    /// Wall-clock time of the whole replay.
    pub elapsed: Duration,
}

impl ReplaySummary {
    fn add(&mut self, report: &FrameReport) {
        self.processed += 1;
        self.detections += report.tags.len();
        self.frames_with_detections += usize::from(!report.tags.is_empty());
        self.pose_failures +=
            report.tags.iter().filter(|t| matches!(t.pose, TagPose::Failed(_))).count();
        self.timing.load += report.timing.load;
        self.timing.detect += report.timing.detect;
        self.timing.pose += report.timing.pose;
    }

    /// The fraction of processed frames with at least one detection (`None` when no frame was
    /// processed).
    pub fn detection_rate(&self) -> Option<f64> {
        (self.processed > 0).then(|| self.frames_with_detections as f64 / self.processed as f64)
    }

    /// The summary as JSON (`frames`, `processed`, `skipped: [{index, file, reason}]`,
    /// `detection_rate`, timings in milliseconds).
    pub fn to_json(&self) -> Value {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let per_frame = |d: Duration| {
            if self.processed == 0 { None } else { Some(ms(d) / self.processed as f64) }
        };
        json!({
            "frames": self.frames,
            "processed": self.processed,
            "skipped": self.skipped.iter().map(|s| json!({
                "index": s.index,
                "file": s.file.display().to_string(),
                "reason": s.error.to_string(),
            })).collect::<Vec<_>>(),
            "frames_with_detections": self.frames_with_detections,
            "detections": self.detections,
            "detection_rate": self.detection_rate(),
            "pose_failures": self.pose_failures,
            "mean_ms": {
                "load": per_frame(self.timing.load),
                "detect": per_frame(self.timing.detect),
                "pose": per_frame(self.timing.pose),
            },
            "elapsed_ms": ms(self.elapsed),
        })
    }
}

impl fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} frames: {} processed, {} skipped; {} detections; detection rate ",
            self.frames,
            self.processed,
            self.skipped.len(),
            self.detections
        )?;
        match self.detection_rate() {
            Some(r) => write!(f, "{:.1}%", 100.0 * r)?,
            None => f.write_str("n/a")?,
        }
        if self.processed > 0 {
            let n = self.processed as f64;
            write!(
                f,
                "; mean per frame: load {:.2} ms, detect {:.2} ms, pose {:.2} ms",
                self.timing.load.as_secs_f64() * 1e3 / n,
                self.timing.detect.as_secs_f64() * 1e3 / n,
                self.timing.pose.as_secs_f64() * 1e3 / n
            )?;
        }
        for s in &self.skipped {
            write!(f, "\n  skipped frame {} ({}): {}", s.index, s.file.display(), s.error)?;
        }
        Ok(())
    }
}

fn pose_json(p: &PoseSolution) -> Value {
    let v = pose_to_vector(&p.camera_from_object);
    json!({
        "translation": [v[0], v[1], v[2]],
        "theta_u": [v[3], v[4], v[5]],
        "reprojection_error_px": p.reprojection_error,
    })
}

impl FrameReport {
    /// The report as one JSON object: `index`, `timestamp`, `file`, `tags: [{family, id,
    /// hamming, decision_margin, corners, poses}]` (poses `camera_from_tag` as translation and
    /// theta-u, the better first), `timing_ms`.
    pub fn to_json(&self) -> Value {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let tags: Vec<Value> = self
            .tags
            .iter()
            .map(|t| {
                let d = &t.detection;
                let poses = match &t.pose {
                    TagPose::NotRequested => Value::Null,
                    TagPose::Solved(p) => json!([pose_json(&p.best), pose_json(&p.second)]),
                    TagPose::Failed(reason) => json!({ "error": reason }),
                };
                json!({
                    "family": d.family.short_name(),
                    "id": d.id,
                    "hamming": d.hamming,
                    "decision_margin": d.decision_margin,
                    "corners": d.corners.iter().map(|c| [c.x, c.y]).collect::<Vec<_>>(),
                    "poses": poses,
                })
            })
            .collect();
        json!({
            "position": self.position,
            "index": self.index,
            "timestamp": self.timestamp,
            "file": self.file.display().to_string(),
            "tags": tags,
            "timing_ms": {
                "load": ms(self.timing.load),
                "detect": ms(self.timing.detect),
                "pose": ms(self.timing.pose),
            },
        })
    }
}

/// A detector and the pose settings, kept across frames (and across datasets).
#[derive(Debug)]
pub struct Replayer {
    detector: Box<dyn TagDetector + Send>,
    config: ReplayConfig,
}

impl Replayer {
    /// A replayer with these settings; refuses invalid detector settings and a tag size that
    /// is not a positive length.
    pub fn new(config: ReplayConfig) -> Result<Self, DatasetError> {
        if let Some(s) = config.tag_size
            && !(s.is_finite() && s > 0.0)
        {
            return Err(DatasetError::invalid("tag_size", format!("{s} is not a positive length")));
        }
        let detector = new_detector(config.backend, config.detector.clone())
            .map_err(DatasetError::Detector)?;
        Ok(Self { detector, config })
    }

    /// The settings.
    pub fn config(&self) -> &ReplayConfig {
        &self.config
    }

    /// Detection and pose on one image seen by `camera` (tags of side `tag_size` metres; no
    /// poses when `None`). Returns the tags and the detect and pose durations.
    pub fn process_image(
        &mut self,
        image: &GrayImage,
        camera: &Camera,
        tag_size: Option<f64>,
    ) -> Result<(Vec<TagObservation>, Duration, Duration), DatasetError> {
        let t0 = Instant::now();
        let detections = self.detector.detect(image).map_err(DatasetError::Detector)?;
        let t1 = Instant::now();
        let tags = detections
            .into_iter()
            .map(|detection| {
                let pose = match tag_size {
                    None => TagPose::NotRequested,
                    Some(s) => self.pose(&detection, camera, s),
                };
                TagObservation { detection, pose }
            })
            .collect();
        Ok((tags, t1 - t0, t1.elapsed()))
    }

    /// Both poses of a tag: corners undistorted with the camera, then IPPE + VVS
    /// (`kinesight_vision::pose::tag_pose`).
    fn pose(&self, det: &TagDetection, camera: &Camera, tag_size: f64) -> TagPose {
        let mut corners = det.corners;
        if !camera.distortion.is_none() {
            for c in corners.iter_mut() {
                match camera.undistort_pixel(c.x, c.y) {
                    Ok((u, v)) => *c = Point2::new(u, v),
                    Err(e) => {
                        return TagPose::Failed(format!(
                            "corner ({:.2}, {:.2}) cannot be undistorted: {e}",
                            c.x, c.y
                        ));
                    }
                }
            }
        }
        match tag_pose(&corners, &camera.intrinsics, tag_size, &self.config.vvs) {
            Ok(p) => TagPose::Solved(p),
            Err(e) => TagPose::Failed(e.to_string()),
        }
    }

    /// Loads and processes the `position`-th frame of `dataset`.
    pub fn process_frame(
        &mut self,
        dataset: &Dataset,
        position: usize,
    ) -> Result<FrameReport, DatasetError> {
        let t0 = Instant::now();
        let image = dataset.load_frame(position)?;
        let load = t0.elapsed();
        let tag_size = self.config.tag_size.or(dataset.tag_size());
        let (tags, detect, pose) = self.process_image(&image, dataset.camera(), tag_size)?;
        let meta = &dataset.frames()[position];
        Ok(FrameReport {
            position,
            index: meta.index,
            timestamp: meta.timestamp,
            file: meta.file.clone(),
            tags,
            timing: FrameTiming { load, detect, pose },
        })
    }

    /// Replays every frame of `dataset` in order, calling `on_event` after each one. Frames that
    /// are missing, corrupt or of the wrong size are skipped and listed in the summary.
    pub fn run(
        &mut self,
        dataset: &Dataset,
        mut on_event: impl FnMut(Progress, ReplayEvent<'_>),
    ) -> ReplaySummary {
        let start = Instant::now();
        let total = dataset.len();
        let mut summary = ReplaySummary { frames: total, ..ReplaySummary::default() };
        for position in 0..total {
            let progress = Progress { done: position + 1, total };
            match self.process_frame(dataset, position) {
                Ok(report) => {
                    summary.add(&report);
                    on_event(progress, ReplayEvent::Frame(&report));
                }
                Err(error) => {
                    let meta = &dataset.frames()[position];
                    let skipped = SkippedFrame {
                        position,
                        index: meta.index,
                        file: meta.file.clone(),
                        error,
                    };
                    on_event(progress, ReplayEvent::Skipped(&skipped));
                    summary.skipped.push(skipped);
                }
            }
        }
        summary.elapsed = start.elapsed();
        summary
    }
}

/// How [`Replayer::run_video`] reads: how many frames, when to stop, where to record.
#[cfg(feature = "opencv")]
#[derive(Debug, Default)]
pub struct VideoReplay<'a> {
    /// Stop after this many frames (`None`: to the end of the file; a device runs until
    /// `stop`).
    pub max_frames: Option<usize>,
    /// Raised by another thread (Ctrl-C) to end the replay after the current frame.
    pub stop: Option<&'a std::sync::atomic::AtomicBool>,
    /// Record every frame read (the pixels as read, with their timestamps) as a dataset.
    pub record: Option<&'a mut crate::DatasetWriter>,
}

#[cfg(feature = "opencv")]
impl Replayer {
    /// Replays a video file or a live camera device seen by `camera` (tags of the configured
    /// size; no poses without one), calling `on_event` after each frame. Frames whose size is
    /// not the camera's are skipped with the reason; so is a frame the backend fails to decode,
    /// up to [`MAX_READ_ERRORS`] in a row, which end the replay. A frame's `file` is the
    /// source's name and the frame's index (`clip.avi#12`, `/dev/video0#12`).
    pub fn run_video(
        &mut self,
        reader: &mut kinesight_vision::VideoReader,
        camera: &Camera,
        options: VideoReplay<'_>,
        mut on_event: impl FnMut(Progress, ReplayEvent<'_>),
    ) -> ReplaySummary {
        use kinesight_vision::VideoSource;
        use std::sync::atomic::Ordering;

        let start = Instant::now();
        let stem = match reader.source() {
            VideoSource::File(path) => path.to_string_lossy().into_owned(),
            VideoSource::Device(index) => format!("/dev/video{index}"),
            VideoSource::GStreamer(_) => "gstreamer".to_string(),
        };
        let announced = reader.frame_count();
        let total = match (options.max_frames, announced) {
            (Some(m), Some(n)) => m.min(n),
            (m, n) => m.or(n).unwrap_or(0),
        };
        let mut record = options.record;
        let mut summary = ReplaySummary::default();
        let mut image = GrayImage::filled(camera.width as usize, camera.height as usize, 0);
        let mut errors_in_a_row = 0;
        let mut position = 0usize;
        while options.max_frames.is_none_or(|m| position < m)
            && !options.stop.is_some_and(|s| s.load(Ordering::SeqCst))
        {
            let index = position as u64;
            let file = PathBuf::from(format!("{stem}#{index}"));
            let progress = Progress { done: position + 1, total: total.max(position + 1) };
            let t0 = Instant::now();
            let outcome = match reader.read(&mut image) {
                Ok(None) => break,
                Ok(Some(timestamp)) => {
                    let load = t0.elapsed();
                    self.video_frame(&image, camera, timestamp, load, &mut record)
                        .map(|(tags, timing)| FrameReport {
                            position,
                            index,
                            timestamp: Some(timestamp),
                            file: file.clone(),
                            tags,
                            timing,
                        })
                        .map_err(|e| (e, false))
                }
                Err(e) => Err((DatasetError::Video(e), true)),
            };
            position += 1;
            match outcome {
                Ok(report) => {
                    errors_in_a_row = 0;
                    summary.add(&report);
                    on_event(progress, ReplayEvent::Frame(&report));
                }
                Err((error, read_error)) => {
                    let skipped = SkippedFrame { position: position - 1, index, file, error };
                    on_event(progress, ReplayEvent::Skipped(&skipped));
                    summary.skipped.push(skipped);
                    errors_in_a_row = if read_error { errors_in_a_row + 1 } else { 0 };
                    if errors_in_a_row >= MAX_READ_ERRORS {
                        break;
                    }
                }
            }
        }
        summary.frames = position;
        summary.elapsed = start.elapsed();
        summary
    }

    /// One frame read from a video: the camera's size, recorded if asked, then detection and
    /// pose.
    fn video_frame(
        &mut self,
        image: &GrayImage,
        camera: &Camera,
        timestamp: f64,
        load: Duration,
        record: &mut Option<&mut crate::DatasetWriter>,
    ) -> Result<(Vec<TagObservation>, FrameTiming), DatasetError> {
        if let Some(writer) = record {
            writer.write_frame(image, &crate::FrameRow::at(timestamp))?;
        }
        if (image.width(), image.height()) != (camera.width as usize, camera.height as usize) {
            return Err(DatasetError::invalid(
                "video frame",
                format!(
                    "{}x{} pixels, the camera's images are {}x{}",
                    image.width(),
                    image.height(),
                    camera.width,
                    camera.height
                ),
            ));
        }
        let (tags, detect, pose) = self.process_image(image, camera, self.config.tag_size)?;
        Ok((tags, FrameTiming { load, detect, pose }))
    }
}

/// Read errors in a row that end a video replay (a device that stopped, a broken file).
#[cfg(feature = "opencv")]
pub const MAX_READ_ERRORS: usize = 10;

/// Replays `dataset` with `config` (the library entry point of `kinesight replay DIR`):
/// [`Replayer::new`] then [`Replayer::run`].
pub fn replay(
    dataset: &Dataset,
    config: ReplayConfig,
    on_event: impl FnMut(Progress, ReplayEvent<'_>),
) -> Result<ReplaySummary, DatasetError> {
    Ok(Replayer::new(config)?.run(dataset, on_event))
}
