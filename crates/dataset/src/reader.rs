//! Reading datasets: [`Dataset::open`] takes a folder in the kinesight layout or in one of the
//! layouts an importer knows ([`Layout`]).

use std::path::{Path, PathBuf};

use kinesight_camera::{Camera, CameraFile};
use kinesight_vision::GrayImage;

use crate::error::DatasetError;
use crate::format::{CAMERA_FILE, FRAMES_CSV, FrameMeta, parse_frames};
use crate::visp_rbt::{self, VispRbtSequence};

/// File extensions taken for videos (refused until the OpenCV reader exists).
pub(crate) const VIDEO_EXTENSIONS: &[&str] =
    &["mp4", "avi", "mkv", "mov", "webm", "mpg", "mpeg", "m4v"];

/// The layout a dataset was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The kinesight format (datasets/README.md): `camera.yaml`, `frames.csv`, frame files.
    Kinesight,
    /// ViSP's RGB-D AprilTag-grid sequence (visp-images `rbt/sequence`): `cam.json`,
    /// `color_image_NNNN.png`, `apriltag_data.json` (see [`crate::visp_rbt`]).
    VispRbt,
}

/// A dataset: its camera and its frame list; frames are loaded one at a time.
#[derive(Debug, Clone)]
pub struct Dataset {
    dir: PathBuf,
    layout: Layout,
    camera: CameraFile,
    joints: usize,
    frames: Vec<FrameMeta>,
    visp: Option<VispRbtSequence>,
}

impl Dataset {
    /// Opens a dataset folder, recognising its layout: `frames.csv` makes it a kinesight
    /// dataset, `color_image_*.png` with `cam.json` or `apriltag_data.json` a ViSP sequence.
    /// A video file is refused ([`DatasetError::VideoUnsupported`]): it has no camera model;
    /// [`crate::Replayer::run_video`] replays it with one.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let path = path.as_ref();
        if path.is_file() {
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_lowercase();
            if VIDEO_EXTENSIONS.contains(&ext.as_str()) {
                return Err(DatasetError::VideoUnsupported { path: path.to_path_buf() });
            }
            return Err(DatasetError::NotADataset {
                path: path.to_path_buf(),
                reason: "a dataset is a folder (holding frames.csv and camera.yaml)".into(),
            });
        }
        if !path.is_dir() {
            return Err(DatasetError::NotADataset {
                path: path.to_path_buf(),
                reason: "no such folder".into(),
            });
        }
        if path.join(FRAMES_CSV).exists() {
            Self::open_kinesight(path)
        } else if visp_rbt::looks_like(path) {
            Self::open_visp_rbt(path)
        } else {
            Err(DatasetError::NotADataset {
                path: path.to_path_buf(),
                reason: format!(
                    "no {FRAMES_CSV} (kinesight layout) and no color_image_*.png with \
                     apriltag_data.json or cam.json (ViSP rbt layout)"
                ),
            })
        }
    }

    /// Opens a dataset in the kinesight layout. Refuses it without `camera.yaml`, and with a
    /// malformed `frames.csv` (the error names the line and the column). Frame files are not
    /// checked here: a missing or corrupt one is reported when it is loaded.
    pub fn open_kinesight(dir: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let dir = dir.as_ref().to_path_buf();
        let csv_path = dir.join(FRAMES_CSV);
        let text =
            std::fs::read_to_string(&csv_path).map_err(|e| DatasetError::io(&csv_path, e))?;
        let camera_path = dir.join(CAMERA_FILE);
        if !camera_path.is_file() {
            return Err(DatasetError::MissingCamera {
                dir,
                expected: camera_path,
                what: "an OpenCV FileStorage or ROS camera_info YAML with image_width, \
                       image_height, camera_matrix and distortion_coefficients",
            });
        }
        let camera = kinesight_camera::file::load_file(&camera_path)?;
        let (joints, frames) = parse_frames(&text)
            .map_err(|(line, message)| DatasetError::Csv { path: csv_path, line, message })?;
        Ok(Self { dir, layout: Layout::Kinesight, camera, joints, frames, visp: None })
    }

    /// Opens ViSP's AprilTag-grid sequence in place ([`crate::visp_rbt`]).
    pub fn open_visp_rbt(dir: impl AsRef<Path>) -> Result<Self, DatasetError> {
        let dir = dir.as_ref().to_path_buf();
        let seq = VispRbtSequence::open(&dir)?;
        let camera = CameraFile::new(seq.camera);
        let frames = seq.frames.clone();
        Ok(Self { dir, layout: Layout::VispRbt, camera, joints: 0, frames, visp: Some(seq) })
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The layout it was read from.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera.camera
    }

    /// The camera file as read (with its name and ROS fields, if any).
    pub fn camera_file(&self) -> &CameraFile {
        &self.camera
    }

    /// Number of joint columns (0 when no joints are recorded).
    pub fn joint_count(&self) -> usize {
        self.joints
    }

    /// The frames, in recording order.
    pub fn frames(&self) -> &[FrameMeta] {
        &self.frames
    }

    /// Number of frames listed.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether no frame is listed.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The ViSP sequence's extra data (tag size, reference detections), for that layout.
    pub fn visp_rbt(&self) -> Option<&VispRbtSequence> {
        self.visp.as_ref()
    }

    /// The side of the scene's tags in metres, when the dataset says it (the ViSP layout does).
    pub fn tag_size(&self) -> Option<f64> {
        self.visp.as_ref().and_then(|s| s.tag_size)
    }

    /// The path of the `position`-th frame's file (`position` counts listed frames from 0;
    /// panics past the end, like slice indexing).
    pub fn frame_path(&self, position: usize) -> PathBuf {
        self.dir.join(&self.frames[position].file)
    }

    /// Loads the `position`-th frame as a gray image. A missing file, an undecodable one and
    /// one whose size is not the camera's are errors that name the frame's file; `position`
    /// past the end is [`DatasetError::InvalidInput`].
    pub fn load_frame(&self, position: usize) -> Result<GrayImage, DatasetError> {
        let Some(meta) = self.frames.get(position) else {
            return Err(DatasetError::invalid(
                "position",
                format!("{position} is past the last of {} frames", self.frames.len()),
            ));
        };
        let path = self.dir.join(&meta.file);
        if !path.is_file() {
            return Err(DatasetError::MissingFrame { index: meta.index, path });
        }
        let image = kinesight_vision::load_gray(&path)
            .map_err(|source| DatasetError::CorruptFrame { index: meta.index, source })?;
        let cam = self.camera();
        if (image.width(), image.height()) != (cam.width as usize, cam.height as usize) {
            return Err(DatasetError::FrameSize {
                index: meta.index,
                path,
                width: image.width(),
                height: image.height(),
                camera_width: cam.width,
                camera_height: cam.height,
            });
        }
        Ok(image)
    }
}
