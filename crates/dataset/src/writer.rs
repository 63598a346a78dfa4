//! The recorder: [`DatasetWriter`] writes a dataset frame by frame, so that whatever was recorded
//! survives a run that fails later.
//!
//! Each frame is encoded to `frames/NNNNNN.png.part`, renamed to `frames/NNNNNN.png` once
//! complete, and only then is its row appended to `frames.csv` in one `write` call (the file is
//! unbuffered, so the row is in the operating system's hands when `write_frame` returns). A crash
//! can therefore leave at most an orphan frame file, never a row whose frame is incomplete.
//! [`WriterOptions::sync_each_frame`] adds an `fsync` per frame, against power loss.

use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use image::ImageEncoder as _;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use kinesight_camera::{Camera, CameraFile, FileFormat};
use kinesight_spatial::Pose;
use kinesight_vision::GrayImage;
use nalgebra::Vector6;

use crate::error::DatasetError;
use crate::format::{
    CAMERA_FILE, FORMAT_VERSION, FRAMES_CSV, FRAMES_DIR, VERSION_COMMENT, check_file_name, header,
    push_row,
};

/// Settings of a [`DatasetWriter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriterOptions {
    /// Number of joint columns `q1..qn` in `frames.csv` (0: no joints recorded). Default 0.
    pub joints: usize,
    /// Also the joint velocities commanded at each frame (`qd_cmd1..qd_cmdn`, format 2).
    /// Default false (format 1).
    pub commands: bool,
    /// `fsync` the frame and `frames.csv` after every frame (survives power loss, costs a few
    /// milliseconds per frame). Default false: rows are flushed to the OS only.
    pub sync_each_frame: bool,
}

/// What is known about a frame besides its pixels, for [`DatasetWriter::write_frame`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameRow<'a> {
    /// The frame's index; `None` (default) takes the one after the last frame written (0 for
    /// the first). It must be greater than the last one.
    pub index: Option<u64>,
    /// When the frame was taken, seconds (non-decreasing along the recording).
    pub timestamp: Option<f64>,
    /// Ground-truth `camera_from_target` as a pose vector `(t, theta-u)` (ViSP's `cMo`).
    pub camera_from_target: Option<Vector6<f64>>,
    /// The robot's joint positions (as many as [`WriterOptions::joints`]).
    pub joints: Option<&'a [f64]>,
    /// The joint velocities commanded at the frame (as many as the joints; with
    /// [`WriterOptions::commands`]).
    pub command: Option<&'a [f64]>,
}

impl<'a> FrameRow<'a> {
    /// A frame taken at `timestamp` seconds.
    pub fn at(timestamp: f64) -> Self {
        Self { timestamp: Some(timestamp), ..Self::default() }
    }

    /// With ground truth: the pose of the target in the camera (`cMo`), stored as its pose vector
    /// (translation, theta-u [6.44]).
    pub fn with_pose(self, camera_from_target: &Pose) -> Self {
        self.with_pose_vector(kinesight_spatial::pose_to_vector(camera_from_target))
    }

    /// With ground truth given as a pose vector `(tx, ty, tz, theta-u)`, stored exactly.
    pub fn with_pose_vector(self, camera_from_target: Vector6<f64>) -> Self {
        Self { camera_from_target: Some(camera_from_target), ..self }
    }

    /// With the robot's joint positions.
    pub fn with_joints(self, joints: &'a [f64]) -> Self {
        Self { joints: Some(joints), ..self }
    }

    /// With the joint velocities commanded at the frame.
    pub fn with_command(self, command: &'a [f64]) -> Self {
        Self { command: Some(command), ..self }
    }

    /// With an explicit frame index.
    pub fn with_index(self, index: u64) -> Self {
        Self { index: Some(index), ..self }
    }
}

/// Writes a dataset (datasets/README.md): the camera file at creation, then one PNG and one
/// `frames.csv` row per [`write_frame`](Self::write_frame).
///
/// The per-frame buffers (the PNG bytes and the CSV row) are kept and reused from frame to frame.
#[derive(Debug)]
pub struct DatasetWriter {
    dir: PathBuf,
    csv_path: PathBuf,
    csv: File,
    camera: Camera,
    options: WriterOptions,
    last_index: Option<u64>,
    last_timestamp: Option<f64>,
    frames: usize,
    row: String,
    png: Vec<u8>,
}

impl DatasetWriter {
    /// Creates the dataset folder `dir` (and its parents), writes `camera.yaml` (OpenCV
    /// FileStorage layout) and the header of `frames.csv`. Refuses a folder that already holds a
    /// `frames.csv`.
    pub fn create(
        dir: impl AsRef<Path>,
        camera: &Camera,
        options: WriterOptions,
    ) -> Result<Self, DatasetError> {
        let dir = dir.as_ref().to_path_buf();
        camera.validate()?;
        let frames_dir = dir.join(FRAMES_DIR);
        std::fs::create_dir_all(&frames_dir).map_err(|e| DatasetError::io(&frames_dir, e))?;
        let csv_path = dir.join(FRAMES_CSV);
        let mut csv =
            OpenOptions::new().write(true).create_new(true).open(&csv_path).map_err(|e| match e
                .kind()
            {
                std::io::ErrorKind::AlreadyExists => {
                    DatasetError::AlreadyExists { path: csv_path.clone() }
                }
                _ => DatasetError::io(&csv_path, e),
            })?;
        // frames.csv is claimed first (create_new), so an existing dataset's camera file is
        // never overwritten; if the camera cannot be written, the claim is withdrawn.
        if let Err(e) = CameraFile::new(*camera).save(&dir.join(CAMERA_FILE), FileFormat::OpenCv) {
            drop(csv);
            let _ = std::fs::remove_file(&csv_path);
            return Err(e.into());
        }
        // format 1 unless commands are recorded: what earlier readers read, byte for byte
        let version = if options.commands { FORMAT_VERSION } else { 1 };
        let head =
            format!("{VERSION_COMMENT} {version}\n{}\n", header(options.joints, options.commands));
        csv.write_all(head.as_bytes()).map_err(|e| DatasetError::io(&csv_path, e))?;
        if options.sync_each_frame {
            csv.sync_data().map_err(|e| DatasetError::io(&csv_path, e))?;
        }
        Ok(Self {
            dir,
            csv_path,
            csv,
            camera: *camera,
            options,
            last_index: None,
            last_timestamp: None,
            frames: 0,
            row: String::with_capacity(256),
            png: Vec::new(),
        })
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> usize {
        self.frames
    }

    /// Records a frame: checks the record, writes `frames/NNNNNN.png` (lossless: reading it back
    /// gives these pixels) and appends its row to `frames.csv`. Returns the frame's index.
    ///
    /// The image must have the camera's size; timestamps must not decrease; joints must number
    /// [`WriterOptions::joints`]; every value must be finite.
    pub fn write_frame(
        &mut self,
        image: &GrayImage,
        record: &FrameRow<'_>,
    ) -> Result<u64, DatasetError> {
        let index = self.check(record)?;
        let (w, h) = (image.width(), image.height());
        if (w, h) != (self.camera.width as usize, self.camera.height as usize) {
            return Err(DatasetError::invalid(
                "image",
                format!(
                    "frame {index} is {w}x{h} pixels, the camera's images are {}x{}",
                    self.camera.width, self.camera.height
                ),
            ));
        }
        self.png.clear();
        // `Fast` (fdeflate) with adaptive filtering: measured on ViSP's 640x480 frames it is
        // both the quickest (about 2 ms) and the smallest (117 kB; `Default` 124 kB in 58 ms,
        // `Best` 121 kB in 188 ms).
        PngEncoder::new_with_quality(&mut self.png, CompressionType::Fast, FilterType::Adaptive)
            .write_image(image.as_slice(), w as u32, h as u32, image::ExtendedColorType::L8)
            .map_err(|e| DatasetError::invalid("image", format!("PNG encoding failed: {e}")))?;
        let name = format!("{FRAMES_DIR}/{index:06}.png");
        let bytes = std::mem::take(&mut self.png);
        let written = self.store(&name, &bytes);
        self.png = bytes;
        written?;
        self.append_row(index, record, &name)?;
        Ok(index)
    }

    /// Records a frame from an existing PNG or JPEG file, copied byte for byte (after checking
    /// that it decodes to an image of the camera's size) to `frames/NNNNNN.png` or `.jpg`. For
    /// importers of other layouts and for recordings whose frames are already encoded.
    pub fn copy_frame(
        &mut self,
        source: impl AsRef<Path>,
        record: &FrameRow<'_>,
    ) -> Result<u64, DatasetError> {
        let source = source.as_ref();
        let index = self.check(record)?;
        let bytes = std::fs::read(source).map_err(|e| DatasetError::io(source, e))?;
        let image = kinesight_vision::image::decode_gray(&bytes).map_err(|e| {
            DatasetError::invalid("source frame", format!("{}: {e}", source.display()))
        })?;
        if (image.width(), image.height())
            != (self.camera.width as usize, self.camera.height as usize)
        {
            return Err(DatasetError::FrameSize {
                index,
                path: source.to_path_buf(),
                width: image.width(),
                height: image.height(),
                camera_width: self.camera.width,
                camera_height: self.camera.height,
            });
        }
        let ext = if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) { "jpg" } else { "png" };
        let name = format!("{FRAMES_DIR}/{index:06}.{ext}");
        self.store(&name, &bytes)?;
        self.append_row(index, record, &name)?;
        Ok(index)
    }

    /// Ends the recording: `fsync`s `frames.csv` and returns the number of frames written.
    /// Dropping the writer without calling it loses nothing already written but the `fsync`.
    pub fn finish(self) -> Result<usize, DatasetError> {
        self.csv.sync_all().map_err(|e| DatasetError::io(&self.csv_path, e))?;
        Ok(self.frames)
    }

    /// Checks a record; returns the frame's index.
    fn check(&self, record: &FrameRow<'_>) -> Result<u64, DatasetError> {
        let index = match (record.index, self.last_index) {
            (Some(i), Some(last)) if i <= last => {
                return Err(DatasetError::invalid(
                    "index",
                    format!("{i} does not follow the last frame's index {last}"),
                ));
            }
            (Some(i), _) => i,
            (None, Some(last)) => last.checked_add(1).ok_or_else(|| {
                DatasetError::invalid("index", "the last index is u64::MAX".to_string())
            })?,
            (None, None) => 0,
        };
        if let Some(t) = record.timestamp {
            if !t.is_finite() {
                return Err(DatasetError::invalid("timestamp", format!("{t} is not finite")));
            }
            if let Some(t0) = self.last_timestamp
                && t < t0
            {
                return Err(DatasetError::invalid(
                    "timestamp",
                    format!("{t} s is earlier than the previous frame's {t0} s"),
                ));
            }
        }
        if let Some(p) = &record.camera_from_target
            && let Some(k) = p.iter().position(|x| !x.is_finite())
        {
            return Err(DatasetError::invalid(
                "camera_from_target",
                format!("component {k} is {}", p[k]),
            ));
        }
        if let Some(q) = record.joints {
            if q.len() != self.options.joints {
                return Err(DatasetError::invalid(
                    "joints",
                    format!(
                        "{} values, the dataset was created with {} joint columns",
                        q.len(),
                        self.options.joints
                    ),
                ));
            }
            if let Some(k) = q.iter().position(|x| !x.is_finite()) {
                return Err(DatasetError::invalid("joints", format!("q{} is {}", k + 1, q[k])));
            }
        }
        if let Some(u) = record.command {
            if !self.options.commands {
                return Err(DatasetError::invalid(
                    "command",
                    "the dataset was created without command columns (WriterOptions::commands)",
                ));
            }
            if u.len() != self.options.joints {
                return Err(DatasetError::invalid(
                    "command",
                    format!("{} values for {} joint columns", u.len(), self.options.joints),
                ));
            }
            if let Some(k) = u.iter().position(|x| !x.is_finite()) {
                return Err(DatasetError::invalid(
                    "command",
                    format!("qd_cmd{} is {}", k + 1, u[k]),
                ));
            }
        }
        Ok(index)
    }

    /// Writes a frame file under a temporary name, then renames it into place.
    fn store(&self, name: &str, bytes: &[u8]) -> Result<(), DatasetError> {
        debug_assert!(check_file_name(name).is_ok());
        let path = self.dir.join(name);
        let part = self.dir.join(format!("{name}.part"));
        let mut f = File::create(&part).map_err(|e| DatasetError::io(&part, e))?;
        f.write_all(bytes).map_err(|e| DatasetError::io(&part, e))?;
        if self.options.sync_each_frame {
            f.sync_data().map_err(|e| DatasetError::io(&part, e))?;
        }
        drop(f);
        std::fs::rename(&part, &path).map_err(|e| DatasetError::io(&path, e))
    }

    fn append_row(
        &mut self,
        index: u64,
        record: &FrameRow<'_>,
        name: &str,
    ) -> Result<(), DatasetError> {
        self.row.clear();
        push_row(&mut self.row, index, name, record, self.options.joints, self.options.commands);
        self.csv.write_all(self.row.as_bytes()).map_err(|e| DatasetError::io(&self.csv_path, e))?;
        if self.options.sync_each_frame {
            self.csv.sync_data().map_err(|e| DatasetError::io(&self.csv_path, e))?;
        }
        self.last_index = Some(index);
        if record.timestamp.is_some() {
            self.last_timestamp = record.timestamp;
        }
        self.frames += 1;
        Ok(())
    }
}
