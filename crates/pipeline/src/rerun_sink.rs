//! `kinesight run --rrd/--spawn/--connect`: a sink streaming the run to rerun through
//! kinesight-viz, in the entity tree documented there (`kinesight_viz::paths`).
//!
//! Per frame: the image, detected and desired features and their tracks, the error vector and
//! `||e||`, the camera (pinhole and pose), the true and estimated target, the robot's links from
//! its forward model, the camera's path, the commanded camera twist, joint positions,
//! velocities, commands and torques, on the `frame` and `sim_time` timelines; the per-stage
//! latencies (wall clock) under `latency/`; the events as a text log.

use kinesight_camera::Camera;
use kinesight_stage::message::Measurement;
use kinesight_viz::paths::{
    CAMERA, CAMERA_PATH, DESIRED, DETECTED, ERROR, ERROR_NORM, EVENTS, IMAGE, IMAGE_ERROR,
    JOINT_COMMANDS, JOINT_POSITIONS, JOINT_TORQUES, JOINT_VELOCITIES, LATENCY_DECIDE,
    LATENCY_FRAME_TO_COMMAND, LATENCY_PERCEIVE, LATENCY_RENDER, POSE_ERROR, ROBOT, TARGET,
    TARGET_ESTIMATE, TARGET_OUTLINE, TRACKS, TWIST, WORLD,
};
use kinesight_viz::{
    Color, Recording, RecordingOptions, RobotView, Track2, Track3, VizError, geometry,
};

use crate::sink::{Event, EventKind, FrameLog, RunInfo, Sink, SinkError, Summary};

/// Axis length of the camera, target and tool frames (m).
const AXIS_LENGTH: f64 = 0.05;

/// Streams a run to rerun: an .rrd file, a viewer, or both ([`RecordingOptions`]).
#[derive(Debug)]
pub struct RerunSink {
    options: RecordingOptions,
    state: Option<State>,
}

#[derive(Debug)]
struct State {
    rec: Recording,
    camera: Camera,
    robot: Option<RobotView>,
    camera_path: Track3,
    tracks: Track2,
    /// Scratch: the detected features of a frame (pixels).
    pixels: Vec<(f64, f64)>,
    /// Scratch: scalar rows.
    values: Vec<f64>,
    error_named: usize,
}

impl RerunSink {
    /// A sink with these options (the recording opens when the run starts).
    pub fn new(options: RecordingOptions) -> Self {
        Self { options, state: None }
    }

    fn state(&mut self) -> Result<&mut State, SinkError> {
        self.state.as_mut().ok_or_else(|| "the rerun sink was not started".into())
    }
}

/// The image points of a measurement (pixels): a tag's corners, a region's centroid.
fn feature_pixels(m: &Measurement, camera: &Camera, out: &mut Vec<(f64, f64)>) {
    out.clear();
    match m {
        Measurement::Tag { corners, .. } => out.extend(corners.iter().map(|c| (c.x, c.y))),
        Measurement::Region { moments } => {
            if let Some((x, y)) = moments.centroid() {
                let k = &camera.intrinsics;
                // normalized to pixel coordinates [6.18] (distortion ignored, as the law does)
                out.push((k.fx * x + k.cx, k.fy * y + k.cy));
            }
        }
        // lost features, and measurements without points (lines): nothing to draw
        _ => {}
    }
}

fn event_level(kind: EventKind) -> &'static str {
    match kind {
        EventKind::Converged | EventKind::Resumed | EventKind::EndOfSource => "INFO",
        EventKind::MaxIterations | EventKind::Interrupted | EventKind::Holding => "WARN",
        EventKind::FeaturesLost
        | EventKind::Stale
        | EventKind::SingularLaw
        | EventKind::JointLimit
        | EventKind::StageFailed => "ERROR",
    }
}

impl State {
    fn start(options: &RecordingOptions, info: &RunInfo) -> Result<Self, VizError> {
        let mut options = options.clone();
        options.name.get_or_insert_with(|| info.name.clone());
        let rec = Recording::open(&options)?;
        rec.log_world_z_up(WORLD)?;
        let robot = info.model.as_ref().map(|m| RobotView::new(ROBOT, m));
        if let Some(robot) = &robot {
            robot.log_static(&rec, AXIS_LENGTH)?;
        }
        let outline = &info.target_outline;
        if outline.len() > 1 {
            // closed (a polygon) when it has more than 2 points, in the target's own frame
            let points: Vec<[f32; 3]> = outline
                .iter()
                .chain(outline.first().filter(|_| outline.len() > 2))
                .map(geometry::to_rerun_point)
                .collect();
            rec.log_polylines3d_static(TARGET_OUTLINE, [points.as_slice()], Color::TARGET)?;
        }
        rec.log_axes(CAMERA, AXIS_LENGTH)?;
        rec.log_axes(TARGET, AXIS_LENGTH)?;
        rec.log_axes(TARGET_ESTIMATE, 0.5 * AXIS_LENGTH)?;
        rec.log_pinhole(IMAGE, &info.camera)?;
        let mut pixels = Vec::new();
        feature_pixels(&info.desired, &info.camera, &mut pixels);
        rec.log_points2d_static(DESIRED, pixels.iter().copied(), Color::DESIRED, 4.0)?;
        rec.log_series_names(TWIST, &["vx", "vy", "vz", "wx", "wy", "wz"])?;
        rec.log_series_names(POSE_ERROR, &["translation_mm", "rotation_deg"])?;
        let n = info.model.as_ref().map_or(0, |m| m.dof());
        for (path, symbol) in [
            (JOINT_POSITIONS, "q"),
            (JOINT_VELOCITIES, "qd"),
            (JOINT_COMMANDS, "qd_cmd"),
            (JOINT_TORQUES, "tau"),
        ] {
            let names: Vec<String> = (1..=n).map(|j| format!("{symbol}_{j}")).collect();
            rec.log_series_names(path, &names)?;
        }
        Ok(Self {
            rec,
            camera: info.camera,
            robot,
            camera_path: Track3::new(CAMERA_PATH, Color::PATH),
            tracks: Track2::new(TRACKS, Color::TRACK),
            pixels,
            values: Vec::with_capacity(16),
            error_named: 0,
        })
    }

    /// The target's feature points in its own frame, from the true pose and their true pixels
    /// (back-projected onto the target plane), logged once as a closed polyline.
    fn scalars(
        &mut self,
        path: &str,
        values: impl IntoIterator<Item = f64>,
    ) -> Result<(), VizError> {
        self.values.clear();
        self.values.extend(values);
        // a lost frame has no error: leave a gap rather than a made-up value
        if self.values.is_empty() || self.values.iter().any(|v| !v.is_finite()) {
            return Ok(());
        }
        self.rec.log_scalars(path, &self.values)
    }

    fn frame(&mut self, log: &FrameLog) -> Result<(), VizError> {
        let r = &log.record;
        self.rec.set_time(r.iteration as u64, r.time)?;
        let image = &log.frame.image;
        self.rec.log_gray_image(IMAGE, image.width(), image.height(), image.as_slice())?;
        feature_pixels(&log.measurement, &self.camera, &mut self.pixels);
        self.rec.log_points2d(DETECTED, self.pixels.iter().copied(), Color::DETECTED, 4.0)?;
        if !self.pixels.is_empty() {
            self.tracks.push(&self.pixels);
        }
        self.tracks.log(&self.rec)?;
        if let Some(robot) = &mut self.robot {
            robot.log(&self.rec, log.arm.q.as_slice())?;
        }
        if let Some(truth) = &log.frame.truth
            && let Some(world_from_camera) = &truth.world_from_camera
        {
            self.rec.log_pose(CAMERA, world_from_camera)?;
            self.camera_path.push(world_from_camera);
            self.camera_path.log(&self.rec)?;
            self.rec.log_pose(TARGET, &(world_from_camera * truth.camera_from_target))?;
        }
        if let Measurement::Tag { camera_from_target, .. } = &log.measurement {
            self.rec.log_pose(TARGET_ESTIMATE, camera_from_target)?;
        }
        if log.error.len() != self.error_named && !log.error.is_empty() {
            let names: Vec<String> = (1..=log.error.len()).map(|k| format!("e_{k}")).collect();
            self.rec.log_series_names(ERROR, &names)?;
            self.error_named = log.error.len();
        }
        self.scalars(ERROR, log.error.iter().copied())?;
        self.scalars(ERROR_NORM, [r.error_norm])?;
        self.scalars(IMAGE_ERROR, [r.image_error_px])?;
        self.scalars(POSE_ERROR, [1e3 * r.translation_error, r.rotation_error_deg])?;
        self.scalars(TWIST, log.camera_twist.into_iter().flatten())?;
        self.scalars(JOINT_POSITIONS, log.arm.q.iter().copied())?;
        self.scalars(JOINT_VELOCITIES, log.arm.qd.iter().copied())?;
        self.scalars(JOINT_COMMANDS, r.qd_command.iter().copied())?;
        self.scalars(JOINT_TORQUES, log.arm.tau.iter().copied())?;
        // wall clock, by nature: kept apart under latency/
        let l = log.latency;
        self.scalars(LATENCY_RENDER, [1e3 * l.render])?;
        self.scalars(LATENCY_PERCEIVE, [1e3 * l.perceive])?;
        self.scalars(LATENCY_DECIDE, [1e3 * l.decide])?;
        self.scalars(LATENCY_FRAME_TO_COMMAND, [1e3 * l.frame_to_command])
    }
}

impl Sink for RerunSink {
    fn start(&mut self, info: &RunInfo) -> Result<(), SinkError> {
        self.state = Some(State::start(&self.options, info)?);
        Ok(())
    }

    fn frame(&mut self, log: &FrameLog) -> Result<(), SinkError> {
        Ok(self.state()?.frame(log)?)
    }

    fn event(&mut self, event: &Event) -> Result<(), SinkError> {
        let state = self.state()?;
        if let Some(frame) = event.frame {
            state.rec.set_time(frame as u64, event.time)?;
        }
        state.rec.log_text(EVENTS, &event.message, event_level(event.kind))?;
        Ok(())
    }

    fn finish(&mut self, _summary: Option<&Summary>) -> Result<(), SinkError> {
        if let Some(state) = self.state.take() {
            state.rec.finish()?;
        }
        Ok(())
    }
}
