//! The recording stream and typed logging of the project's values.

use std::path::PathBuf;
use std::time::Duration;

use kinesight_camera::Camera;
use kinesight_spatial::Pose;
use nalgebra::Point3;
use rerun::archetypes::{
    Image, LineStrips2D, LineStrips3D, Pinhole, Points2D, Points3D, Scalars, SeriesLines, TextLog,
    Transform3D, TransformAxes3D, ViewCoordinates,
};
use rerun::log::{Chunk, LogMsg};
use rerun::sink::{FileSink, GrpcSink, LogSink, MemorySinkStorage};
use rerun::{EntityPath, RecordingStream, RecordingStreamBuilder};

use crate::error::VizError;
use crate::geometry::{pinhole_matrix, to_rerun_pixel, to_rerun_point, transform_parts};
use crate::paths::{FRAME_TIMELINE, SIM_TIME_TIMELINE};
use crate::viewer::rerun_executable;

/// An RGBA colour (8 bits per channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Color(pub [u8; 4]);

impl Color {
    /// Detected features.
    pub const DETECTED: Color = Color([40, 220, 80, 255]);
    /// Desired features.
    pub const DESIRED: Color = Color([240, 60, 60, 255]);
    /// Feature tracks.
    pub const TRACK: Color = Color([250, 200, 40, 255]);
    /// The robot's skeleton.
    pub const ROBOT: Color = Color([170, 170, 190, 255]);
    /// The camera's path.
    pub const PATH: Color = Color([80, 160, 255, 255]);
    /// Targets.
    pub const TARGET: Color = Color([230, 230, 230, 255]);

    fn rerun(self) -> rerun::components::Color {
        let [r, g, b, a] = self.0;
        rerun::components::Color::from_unmultiplied_rgba(r, g, b, a)
    }
}

/// A viewer to stream to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Viewer {
    /// Spawn a viewer ([`rerun_executable`] finds it) and stream to it; a viewer already
    /// listening on rerun's default port is reused.
    Spawn,
    /// Stream to a running viewer at this URL (`rerun+http://HOST:PORT/proxy`).
    Connect(String),
}

impl Viewer {
    /// Rerun's default URL (`rerun+http://127.0.0.1:9876/proxy`).
    pub const DEFAULT_URL: &'static str = rerun::DEFAULT_CONNECT_URL;
}

/// Where a [`Recording`] goes and what it is called.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingOptions {
    /// The application id (the viewer groups recordings by it).
    pub application_id: String,
    /// A fixed recording id (random when `None`).
    pub recording_id: Option<String>,
    /// The recording's name shown in the viewer.
    pub name: Option<String>,
    /// Write an .rrd file here.
    pub rrd: Option<PathBuf>,
    /// Stream to a viewer as well.
    pub viewer: Option<Viewer>,
    /// How long [`Recording::finish`] waits for a viewer to take the data.
    pub viewer_flush_timeout: Duration,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        Self {
            application_id: "kinesight".into(),
            recording_id: None,
            name: None,
            rrd: None,
            viewer: None,
            viewer_flush_timeout: Duration::from_secs(10),
        }
    }
}

/// A rerun recording: its stream and the timelines of a run.
///
/// Time is per thread in rerun: set it ([`Recording::set_time`]) and log from the same thread.
/// Rerun's automatic wall-clock `log_time` timeline is off, so what is logged depends only on the
/// values and the `frame` and `sim_time` timelines.
#[derive(Debug)]
pub struct Recording {
    stream: RecordingStream,
    viewer: bool,
    flush_timeout: Duration,
}

/// The messages of an in-memory recording (tests).
pub struct MemoryRecording(MemorySinkStorage);

impl std::fmt::Debug for MemoryRecording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MemoryRecording").field("messages", &self.0.num_msgs()).finish()
    }
}

impl MemoryRecording {
    /// The data chunks logged so far (flushes first), taking them out of the store.
    pub fn take_chunks(&self) -> Result<Vec<Chunk>, VizError> {
        let mut chunks = Vec::new();
        for msg in self.0.take() {
            if let LogMsg::ArrowMsg(_, arrow) = msg {
                chunks.push(
                    Chunk::from_arrow_msg(&arrow)
                        .map_err(|e| VizError::input("memory recording", e.to_string()))?,
                );
            }
        }
        Ok(chunks)
    }
}

fn builder(options: &RecordingOptions) -> Result<RecordingStreamBuilder, VizError> {
    let id = rerun::ApplicationId::try_new(options.application_id.clone())
        .map_err(|e| VizError::input("application id", e.to_string()))?;
    let mut b = RecordingStreamBuilder::new(id);
    if let Some(id) = &options.recording_id {
        b = b.recording_id(id.clone());
    }
    if let Some(name) = &options.name {
        b = b.recording_name(name.clone());
    }
    Ok(b)
}

fn grpc_sink(url: &str) -> Result<GrpcSink, VizError> {
    let uri: rerun::external::re_uri::RedapUri =
        url.parse().map_err(|e: rerun::external::re_uri::Error| VizError::Url {
            url: url.into(),
            reason: e.to_string(),
        })?;
    match uri {
        rerun::external::re_uri::RedapUri::Proxy(proxy) => Ok(GrpcSink::new(proxy)),
        _ => Err(VizError::Url {
            url: url.into(),
            reason: "not a proxy URL (rerun+http://HOST:PORT/proxy)".into(),
        }),
    }
}

impl Recording {
    /// Opens a recording to the file and/or viewer of `options` (with neither: an error).
    pub fn open(options: &RecordingOptions) -> Result<Self, VizError> {
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = &options.rrd {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
                && !dir.is_dir()
            {
                return Err(VizError::input(
                    "rrd path",
                    format!("{}: folder {} does not exist", path.display(), dir.display()),
                ));
            }
            let sink = FileSink::new(path)
                .map_err(|source| VizError::File { path: path.clone(), source })?;
            sinks.push(Box::new(sink));
        }
        match &options.viewer {
            None => {}
            Some(Viewer::Connect(url)) => sinks.push(Box::new(grpc_sink(url)?)),
            Some(Viewer::Spawn) => {
                let executable = rerun_executable()?;
                let opts = rerun::SpawnOptions {
                    executable_path: Some(executable.to_string_lossy().into_owned()),
                    ..rerun::SpawnOptions::default()
                };
                let info = rerun::spawn(&opts)
                    .map_err(|source| VizError::Spawn { executable: executable.clone(), source })?;
                sinks.push(Box::new(grpc_sink(&format!(
                    "rerun+http://127.0.0.1:{}/proxy",
                    info.port
                ))?));
            }
        }
        if sinks.is_empty() {
            return Err(VizError::input("recording options", "neither an rrd file nor a viewer"));
        }
        let stream = builder(options)?.set_sinks(sinks)?;
        Ok(Self::with_stream(stream, options.viewer.is_some(), options.viewer_flush_timeout))
    }

    /// A recording kept in memory, and its store (tests, benchmarks).
    pub fn memory(options: &RecordingOptions) -> Result<(Self, MemoryRecording), VizError> {
        let (stream, storage) = builder(options)?.memory()?;
        Ok((
            Self::with_stream(stream, false, options.viewer_flush_timeout),
            MemoryRecording(storage),
        ))
    }

    fn with_stream(stream: RecordingStream, viewer: bool, flush_timeout: Duration) -> Self {
        stream.set_log_time_enabled(false);
        stream.set_log_tick_enabled(false);
        Self { stream, viewer, flush_timeout }
    }

    /// The rerun stream (for archetypes this crate does not wrap).
    pub fn stream(&self) -> &RecordingStream {
        &self.stream
    }

    /// Sets the timelines for what this thread logs next: `frame` = `frame`, `sim_time` =
    /// `sim_time` seconds (negative or non-finite times are refused).
    pub fn set_time(&self, frame: u64, sim_time: f64) -> Result<(), VizError> {
        if !(sim_time >= 0.0) || !sim_time.is_finite() {
            return Err(VizError::input("simulation time", format!("{sim_time} s")));
        }
        self.stream.set_time_sequence(FRAME_TIMELINE, frame as i64);
        self.stream.set_duration_secs(SIM_TIME_TIMELINE, sim_time);
        Ok(())
    }

    fn log(
        &self,
        path: impl Into<EntityPath>,
        data: &impl rerun::AsComponents,
    ) -> Result<(), VizError> {
        Ok(self.stream.log(path, data)?)
    }

    fn log_static(
        &self,
        path: impl Into<EntityPath>,
        data: &impl rerun::AsComponents,
    ) -> Result<(), VizError> {
        Ok(self.stream.log_static(path, data)?)
    }

    /// The world's axes: right-handed, z up (static).
    pub fn log_world_z_up(&self, path: impl Into<EntityPath>) -> Result<(), VizError> {
        self.log_static(path, &ViewCoordinates::RIGHT_HAND_Z_UP())
    }

    /// An 8-bit gray image, row major, `width * height` bytes.
    pub fn log_gray_image(
        &self,
        path: impl Into<EntityPath>,
        width: usize,
        height: usize,
        pixels: &[u8],
    ) -> Result<(), VizError> {
        if pixels.len() != width.saturating_mul(height) || width == 0 {
            return Err(VizError::input(
                "image",
                format!("{} bytes for {width}x{height} pixels", pixels.len()),
            ));
        }
        let (w, h) = (u32::try_from(width), u32::try_from(height));
        let (Ok(w), Ok(h)) = (w, h) else {
            return Err(VizError::input("image", format!("{width}x{height} is too large")));
        };
        self.log(path, &Image::from_l8(pixels, [w, h]))
    }

    /// The camera's pinhole (intrinsics [6.18] and resolution; distortion is not represented),
    /// static: log the image at the same path, the camera's pose at its parent.
    pub fn log_pinhole(
        &self,
        path: impl Into<EntityPath>,
        camera: &Camera,
    ) -> Result<(), VizError> {
        let pinhole = Pinhole::new(pinhole_matrix(&camera.intrinsics))
            .with_resolution([camera.width as f32, camera.height as f32]);
        self.log_static(path, &pinhole)
    }

    /// A pose `parent_from_child`: the transform of the entity at `path` in its parent's frame.
    pub fn log_pose(
        &self,
        path: impl Into<EntityPath>,
        parent_from_child: &Pose,
    ) -> Result<(), VizError> {
        self.log(path, &pose_transform(parent_from_child)?)
    }

    /// [`Recording::log_pose`], static.
    pub fn log_pose_static(
        &self,
        path: impl Into<EntityPath>,
        parent_from_child: &Pose,
    ) -> Result<(), VizError> {
        self.log_static(path, &pose_transform(parent_from_child)?)
    }

    /// Axes of this length (m) drawn at the entity's frame (static).
    pub fn log_axes(&self, path: impl Into<EntityPath>, length: f64) -> Result<(), VizError> {
        self.log_static(path, &TransformAxes3D::new(length as f32))
    }

    /// Image points (pixels, the project's convention).
    pub fn log_points2d(
        &self,
        path: impl Into<EntityPath>,
        pixels: impl IntoIterator<Item = (f64, f64)>,
        color: Color,
        radius_px: f32,
    ) -> Result<(), VizError> {
        self.log(path, &points2d(pixels, color, radius_px))
    }

    /// [`Recording::log_points2d`], static.
    pub fn log_points2d_static(
        &self,
        path: impl Into<EntityPath>,
        pixels: impl IntoIterator<Item = (f64, f64)>,
        color: Color,
        radius_px: f32,
    ) -> Result<(), VizError> {
        self.log_static(path, &points2d(pixels, color, radius_px))
    }

    /// Image polylines (pixels already in rerun's convention, as [`crate::Track2`] keeps them).
    pub fn log_polylines2d<'a>(
        &self,
        path: impl Into<EntityPath>,
        strips: impl IntoIterator<Item = &'a [[f32; 2]]>,
        color: Color,
    ) -> Result<(), VizError> {
        let strips = LineStrips2D::new(strips.into_iter().map(|s| s.iter().copied()))
            .with_colors([color.rerun()]);
        self.log(path, &strips)
    }

    /// 3-D points (m) in the entity's frame.
    pub fn log_points3d(
        &self,
        path: impl Into<EntityPath>,
        points: impl IntoIterator<Item = Point3<f64>>,
        color: Color,
        radius: f32,
    ) -> Result<(), VizError> {
        let points = Points3D::new(points.into_iter().map(|p| to_rerun_point(&p)))
            .with_colors([color.rerun()])
            .with_radii([radius]);
        self.log(path, &points)
    }

    /// 3-D polylines (m) in the entity's frame.
    pub fn log_polylines3d<'a>(
        &self,
        path: impl Into<EntityPath>,
        strips: impl IntoIterator<Item = &'a [[f32; 3]]>,
        color: Color,
    ) -> Result<(), VizError> {
        self.log(path, &polylines3d(strips, color))
    }

    /// [`Recording::log_polylines3d`], static.
    pub fn log_polylines3d_static<'a>(
        &self,
        path: impl Into<EntityPath>,
        strips: impl IntoIterator<Item = &'a [[f32; 3]]>,
        color: Color,
    ) -> Result<(), VizError> {
        self.log_static(path, &polylines3d(strips, color))
    }

    /// One sample of each of the series at `path` (one series per value; name them with
    /// [`Recording::log_series_names`]). Non-finite values are refused.
    pub fn log_scalars(&self, path: impl Into<EntityPath>, values: &[f64]) -> Result<(), VizError> {
        let path = path.into();
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(VizError::input("scalars", format!("{path}: {v} is not finite")));
        }
        self.log(path, &Scalars::new(values.iter().copied()))
    }

    /// The names of the series at `path` (static).
    pub fn log_series_names<S: AsRef<str>>(
        &self,
        path: impl Into<EntityPath>,
        names: &[S],
    ) -> Result<(), VizError> {
        let lines = SeriesLines::new().with_names(names.iter().map(|n| n.as_ref().to_owned()));
        self.log_static(path, &lines)
    }

    /// A text entry at a level (`"INFO"`, `"WARN"`, `"ERROR"`, ...).
    pub fn log_text(
        &self,
        path: impl Into<EntityPath>,
        text: &str,
        level: &str,
    ) -> Result<(), VizError> {
        self.log(path, &TextLog::new(text).with_level(level))
    }

    /// Flushes every sink (a viewer is given [`RecordingOptions::viewer_flush_timeout`]) and
    /// closes the recording: the .rrd file gets its footer.
    pub fn finish(self) -> Result<(), VizError> {
        let r = if self.viewer {
            self.stream.flush_with_timeout(self.flush_timeout)
        } else {
            self.stream.flush_blocking()
        };
        r.map_err(|e| VizError::Flush(e.to_string()))?;
        self.stream.disconnect();
        Ok(())
    }
}

fn pose_transform(pose: &Pose) -> Result<Transform3D, VizError> {
    let (t, q) = transform_parts(pose);
    if t.iter().chain(&q).any(|x| !x.is_finite()) {
        return Err(VizError::input("pose", format!("not finite: {pose:?}")));
    }
    Ok(Transform3D::from_translation_rotation(t, rerun::Quaternion::from_xyzw(q)))
}

fn points2d(pixels: impl IntoIterator<Item = (f64, f64)>, color: Color, radius: f32) -> Points2D {
    Points2D::new(pixels.into_iter().map(|(u, v)| to_rerun_pixel(u, v)))
        .with_colors([color.rerun()])
        .with_radii([rerun::components::Radius::new_ui_points(radius)])
}

fn polylines3d<'a>(strips: impl IntoIterator<Item = &'a [[f32; 3]]>, color: Color) -> LineStrips3D {
    LineStrips3D::new(strips.into_iter().map(|s| s.iter().copied())).with_colors([color.rerun()])
}
