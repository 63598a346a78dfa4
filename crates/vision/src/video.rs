//! Video files and camera devices through OpenCV's videoio (feature `opencv`).
//!
//! * [`VideoReader`]: frames of a video file (any container and codec the system OpenCV's
//!   backends read: FFmpeg, GStreamer, its own MJPEG) or of a live camera device
//!   (`/dev/video<N>` through V4L2), decoded into 8-bit gray [`GrayImage`]s, with their
//!   timestamps. A file or a device that cannot be opened is an error naming it.
//! * [`VideoWriter`]: gray frames into a video file (Motion-JPEG in an AVI container by default,
//!   which OpenCV writes without any external codec).
//!
//! Colour frames are converted to gray with OpenCV's `BGR2GRAY` (ITU-R BT.601 weights, as
//! [`crate::image::rgb_to_gray`]). The reader keeps its decode buffers between frames: after
//! the first frame the Rust side allocates nothing per frame.

use std::path::{Path, PathBuf};

use opencv::core::{Mat, Size};
use opencv::prelude::*;
use opencv::{imgproc, videoio};

use crate::GrayImage;
use crate::cv::{CvContext, CvError, gray_mat, positive};

/// Where frames come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VideoSource {
    /// A video file.
    File(PathBuf),
    /// A camera device by index (`/dev/video<N>` on Linux).
    Device(u32),
    /// A GStreamer pipeline ending in `appsink` (a network or industrial camera, a test source).
    GStreamer(String),
}

impl std::fmt::Display for VideoSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VideoSource::File(path) => write!(f, "video file {}", path.display()),
            VideoSource::Device(index) => write!(f, "camera device {index} (/dev/video{index})"),
            VideoSource::GStreamer(pipeline) => write!(f, "GStreamer pipeline `{pipeline}`"),
        }
    }
}

/// Frames of a video file or a camera device, as gray images.
pub struct VideoReader {
    capture: videoio::VideoCapture,
    source: VideoSource,
    frame: Mat,
    gray: Mat,
    read: u64,
    fps: Option<f64>,
}

impl std::fmt::Debug for VideoReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoReader")
            .field("source", &self.source)
            .field("frames_read", &self.read)
            .field("fps", &self.fps)
            .finish()
    }
}

impl VideoReader {
    /// Opens a video file. Refused: a path that is not a file, a file no backend can decode.
    pub fn open_file(path: impl AsRef<Path>) -> Result<Self, CvError> {
        let path = path.as_ref();
        let source = VideoSource::File(path.to_path_buf());
        if !path.is_file() {
            return Err(CvError::BadInput {
                name: source.to_string(),
                reason: "no such file".into(),
            });
        }
        let name = path.to_str().ok_or_else(|| CvError::BadInput {
            name: source.to_string(),
            reason: "the path is not valid UTF-8 (OpenCV takes UTF-8 paths)".into(),
        })?;
        let capture = videoio::VideoCapture::from_file(name, videoio::CAP_ANY)
            .call("VideoCapture::VideoCapture")?;
        Self::opened(capture, source, "no OpenCV backend could decode it (container or codec)")
    }

    /// Opens camera device `index` (`/dev/video<index>`). Refused with a clear error when no
    /// such device exists or it cannot be opened (busy, no permission).
    pub fn open_device(index: u32) -> Result<Self, CvError> {
        let source = VideoSource::Device(index);
        let id = i32::try_from(index).map_err(|_| CvError::BadInput {
            name: source.to_string(),
            reason: "index too large".into(),
        })?;
        let capture =
            videoio::VideoCapture::new(id, videoio::CAP_ANY).call("VideoCapture::VideoCapture")?;
        let reason = if cfg!(target_os = "linux")
            && !Path::new(&format!("/dev/video{index}")).exists()
        {
            format!("/dev/video{index} does not exist: is a camera connected?")
        } else {
            "OpenCV could not open it (in use by another program, or no permission?)".to_string()
        };
        Self::opened(capture, source, &reason)
    }

    /// Opens a GStreamer pipeline through OpenCV's GStreamer backend (Debian's OpenCV has it);
    /// it must end in `appsink`, e.g. `videotestsrc is-live=true ! video/x-raw,width=640,
    /// height=480,framerate=25/1 ! videoconvert ! appsink`. Refused with a clear error when
    /// GStreamer cannot play it (a missing plugin, a malformed pipeline).
    pub fn open_gstreamer(pipeline: &str) -> Result<Self, CvError> {
        let source = VideoSource::GStreamer(pipeline.to_string());
        let capture = videoio::VideoCapture::from_file(pipeline, videoio::CAP_GSTREAMER)
            .call("VideoCapture::VideoCapture")?;
        let reason = "GStreamer could not play it (a malformed pipeline, a missing plugin, or no \
                      appsink at its end?)";
        Self::opened(capture, source, reason)
    }

    fn opened(
        capture: videoio::VideoCapture,
        source: VideoSource,
        reason: &str,
    ) -> Result<Self, CvError> {
        if !capture.is_opened().call("VideoCapture::isOpened")? {
            return Err(CvError::BadInput { name: source.to_string(), reason: reason.into() });
        }
        let fps = capture.get(videoio::CAP_PROP_FPS).call("VideoCapture::get(CAP_PROP_FPS)")?;
        Ok(Self {
            capture,
            source,
            frame: Mat::default(),
            gray: Mat::default(),
            read: 0,
            fps: (fps.is_finite() && fps > 0.0).then_some(fps),
        })
    }

    /// What is read.
    pub fn source(&self) -> &VideoSource {
        &self.source
    }

    /// The frame rate the container or the device reports, if any.
    pub fn fps(&self) -> Option<f64> {
        self.fps
    }

    /// The number of frames the container announces (files; `None` for devices and when
    /// unknown). An estimate for some containers: read until [`VideoReader::read`] says the end.
    pub fn frame_count(&self) -> Option<usize> {
        let n = self.capture.get(videoio::CAP_PROP_FRAME_COUNT).ok()?;
        (n.is_finite() && n >= 1.0).then_some(n as usize)
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.read
    }

    /// Reads the next frame into `out` (resized to the frame's size if needed) and returns its
    /// timestamp in seconds (the container's for files when it has one, else frame index / fps,
    /// else the index); `None` at the end of a file or when a device stops delivering.
    pub fn read(&mut self, out: &mut GrayImage) -> Result<Option<f64>, CvError> {
        if !self.capture.read(&mut self.frame).call("VideoCapture::read")? || self.frame.empty() {
            return Ok(None);
        }
        let position_ms = match &self.source {
            VideoSource::File(_) => self.capture.get(videoio::CAP_PROP_POS_MSEC).ok(),
            VideoSource::Device(_) | VideoSource::GStreamer(_) => None,
        };
        let index = self.read;
        self.read += 1;
        let gray = match self.frame.channels() {
            1 => &self.frame,
            3 => {
                imgproc::cvt_color_def(&self.frame, &mut self.gray, imgproc::COLOR_BGR2GRAY)
                    .call("cvtColor(BGR2GRAY)")?;
                &self.gray
            }
            4 => {
                imgproc::cvt_color_def(&self.frame, &mut self.gray, imgproc::COLOR_BGRA2GRAY)
                    .call("cvtColor(BGRA2GRAY)")?;
                &self.gray
            }
            c => {
                return Err(CvError::BadImage {
                    name: "video frame",
                    reason: format!("{c} channels (1, 3 or 4 expected)"),
                });
            }
        };
        if gray.depth() != opencv::core::CV_8U {
            return Err(CvError::BadImage {
                name: "video frame",
                reason: format!("OpenCV depth {} (8-bit frames expected)", gray.depth()),
            });
        }
        let (w, h) = (gray.cols() as usize, gray.rows() as usize);
        if out.width() != w || out.height() != h {
            *out = GrayImage::filled(w, h, 0);
        }
        let dst = out.as_mut_slice();
        for v in 0..h {
            let row = gray.at_row::<u8>(v as i32).call("Mat::at_row")?;
            dst[v * w..(v + 1) * w].copy_from_slice(&row[..w]);
        }
        let by_index = self.fps.map_or(index as f64, |fps| index as f64 / fps);
        // FFmpeg reports the decoded frame's presentation time; 0 when a backend does not know
        let time =
            position_ms.filter(|ms| ms.is_finite() && *ms > 0.0).map_or(by_index, |ms| ms / 1e3);
        Ok(Some(time))
    }
}

/// Gray frames into a video file.
pub struct VideoWriter {
    writer: videoio::VideoWriter,
    path: PathBuf,
    width: usize,
    height: usize,
    color: Mat,
    written: u64,
}

impl std::fmt::Debug for VideoWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoWriter")
            .field("path", &self.path)
            .field("size", &(self.width, self.height))
            .field("written", &self.written)
            .finish()
    }
}

impl VideoWriter {
    /// A Motion-JPEG AVI (`.avi`) of `width` x `height` frames at `fps`.
    pub fn mjpeg(
        path: impl AsRef<Path>,
        width: usize,
        height: usize,
        fps: f64,
    ) -> Result<Self, CvError> {
        Self::create(path, *b"MJPG", width, height, fps)
    }

    /// A video with the codec `fourcc` (e.g. `*b"MJPG"`, `*b"XVID"`, `*b"mp4v"`), as the system
    /// OpenCV's writers support it.
    pub fn create(
        path: impl AsRef<Path>,
        fourcc: [u8; 4],
        width: usize,
        height: usize,
        fps: f64,
    ) -> Result<Self, CvError> {
        let path = path.as_ref();
        positive(fps, "fps")?;
        let size = |n: usize, name: &'static str| {
            i32::try_from(n).ok().filter(|n| *n > 0).ok_or_else(|| CvError::InvalidParameter {
                name,
                reason: format!("{n} (must be between 1 and {})", i32::MAX),
            })
        };
        let frame_size = Size::new(size(width, "width")?, size(height, "height")?);
        let [a, b, c, d] = fourcc.map(char::from);
        let code = videoio::VideoWriter::fourcc(a, b, c, d).call("VideoWriter::fourcc")?;
        let name = path.to_str().ok_or_else(|| CvError::BadInput {
            name: format!("video file {}", path.display()),
            reason: "the path is not valid UTF-8 (OpenCV takes UTF-8 paths)".into(),
        })?;
        let writer = videoio::VideoWriter::new(name, code, fps, frame_size, true)
            .call("VideoWriter::VideoWriter")?;
        if !writer.is_opened().call("VideoWriter::isOpened")? {
            return Err(CvError::BadInput {
                name: format!("video file {}", path.display()),
                reason: format!(
                    "OpenCV cannot write it with codec {} (folder missing, or no writer for \
                     this codec and container)",
                    String::from_utf8_lossy(&fourcc)
                ),
            });
        }
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            width,
            height,
            color: Mat::default(),
            written: 0,
        })
    }

    /// Appends a frame (of the size given at creation).
    pub fn write(&mut self, image: &GrayImage) -> Result<(), CvError> {
        if (image.width(), image.height()) != (self.width, self.height) {
            return Err(CvError::BadImage {
                name: "video frame",
                reason: format!(
                    "{}x{} for a {}x{} video",
                    image.width(),
                    image.height(),
                    self.width,
                    self.height
                ),
            });
        }
        let gray = gray_mat(image, "video frame")?;
        // the codecs take 3-channel frames everywhere; gray ones only with some backends
        imgproc::cvt_color_def(&gray, &mut self.color, imgproc::COLOR_GRAY2BGR)
            .call("cvtColor(GRAY2BGR)")?;
        self.writer.write(&self.color).call("VideoWriter::write")?;
        self.written += 1;
        Ok(())
    }

    /// Frames written.
    pub fn frames_written(&self) -> u64 {
        self.written
    }

    /// Closes the file (also done on drop, without the error).
    pub fn finish(mut self) -> Result<(), CvError> {
        self.writer.release().call("VideoWriter::release")
    }
}
