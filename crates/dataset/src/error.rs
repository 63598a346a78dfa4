//! The crate's error type, [`DatasetError`]: every variant names the file (and the line or field)
//! it is about.

use std::path::PathBuf;

/// What can go wrong writing, reading or replaying a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file or folder could not be read, written or created.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The folder has no camera file; a dataset without one is refused.
    #[error("dataset {dir} has no camera file: expected {expected} ({what})")]
    MissingCamera {
        /// The dataset folder.
        dir: PathBuf,
        /// The path of the camera file that was looked for.
        expected: PathBuf,
        /// What that file should hold.
        what: &'static str,
    },
    /// The camera file exists but is not a usable camera description.
    #[error("dataset camera file: {0}")]
    Camera(#[from] kinesight_camera::CameraError),
    /// The folder is not a dataset of any known layout.
    #[error("{path} is not a dataset: {reason}")]
    NotADataset {
        /// The folder (or file) given.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// A line of `frames.csv` is malformed.
    #[error("{path}: line {line}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The 1-based line number.
        line: usize,
        /// What is wrong with it (the column is named).
        message: String,
    },
    /// A field of a source file of another layout (ViSP's JSON files) is missing or malformed.
    #[error("{path}: field `{field}`: {message}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `detections[3].7.tag_corners`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A frame listed by the dataset does not exist.
    #[error("frame {index}: file {path} is missing")]
    MissingFrame {
        /// The frame's index.
        index: u64,
        /// The file that is not there.
        path: PathBuf,
    },
    /// A frame file exists but cannot be read or decoded.
    #[error("frame {index}: {source}")]
    CorruptFrame {
        /// The frame's index.
        index: u64,
        /// The decoder's error, which names the file.
        #[source]
        source: kinesight_vision::Error,
    },
    /// A frame's size differs from the camera's image size.
    #[error(
        "frame {index}: {path} is {width}x{height} pixels, the camera's images are \
         {camera_width}x{camera_height}"
    )]
    FrameSize {
        /// The frame's index.
        index: u64,
        /// The frame's file.
        path: PathBuf,
        /// The frame's width.
        width: usize,
        /// The frame's height.
        height: usize,
        /// The camera's image width.
        camera_width: u32,
        /// The camera's image height.
        camera_height: u32,
    },
    /// A value given to the writer or to replay is out of its range (the field is named).
    #[error("invalid {field}: {message}")]
    InvalidInput {
        /// The argument or field, e.g. `timestamp` or `joints`.
        field: &'static str,
        /// Why it is refused.
        message: String,
    },
    /// The writer would overwrite an existing dataset.
    #[error("{path} already exists; the recorder does not overwrite datasets")]
    AlreadyExists {
        /// The existing file.
        path: PathBuf,
    },
    /// A video file given where a dataset folder was expected: a video carries no camera
    /// model, so it is replayed with one given apart ([`crate::Replayer::run_video`]).
    #[error(
        "{path} is a video file, not a dataset folder: a video carries no camera model; replay \
         it with one (`kinesight replay VIDEO --camera FILE`)"
    )]
    VideoUnsupported {
        /// The file.
        path: PathBuf,
    },
    /// A video file or camera device could not be opened or read (the message names it).
    #[cfg(feature = "opencv")]
    #[error("{0}")]
    Video(#[source] kinesight_vision::CvError),
    /// The tag detector could not be created or failed on a frame.
    #[error("tag detector: {0}")]
    Detector(#[source] kinesight_vision::Error),
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetError::Io { path: path.into(), source }
    }

    pub(crate) fn invalid(field: &'static str, message: impl Into<String>) -> Self {
        DatasetError::InvalidInput { field, message: message.into() }
    }
}
