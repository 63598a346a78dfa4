//! A recording as stages of the closed loop: [`DatasetSource`] gives its frames (its own
//! timestamps, its ground truth when recorded), [`RecordedArm`] its joint states, so that a
//! recorded run goes through perception, the law and the supervisor again (`kinesight run
//! --source DIR`) and the command the law would have sent is computed for every frame.

use kinesight_robot::{Frame as JacobianFrame, KinematicsData, Robot};
use kinesight_spatial::pose_from_vector;
use kinesight_stage::GrayImage;
use kinesight_stage::message::{ArmState, Command, Frame, Truth};
use kinesight_stage::stage::{Arm, ArmStatistics, FrameSource, StageError};
use nalgebra::DVector;

use crate::{Dataset, DatasetError};

/// The frames of a dataset, in the order of its `frames.csv`; the run ends after the last.
/// A missing or unreadable frame fails the run with its index and file (a replay that skipped
/// it would no longer be the recorded run).
#[derive(Debug)]
pub struct DatasetSource {
    dataset: Dataset,
    next: usize,
    frame: Frame,
}

impl DatasetSource {
    /// The source of `dataset`'s frames.
    pub fn new(dataset: Dataset) -> Self {
        let c = dataset.camera();
        let image = GrayImage::filled(c.width as usize, c.height as usize, 0);
        Self { dataset, next: 0, frame: Frame { index: 0, time: 0.0, image, truth: None } }
    }

    /// The dataset.
    pub fn dataset(&self) -> &Dataset {
        &self.dataset
    }
}

impl FrameSource for DatasetSource {
    /// The next recorded frame (the arm's state is not used: a recording cannot move), its time
    /// the recorded timestamp (the arm's time when the dataset has none).
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError> {
        let Some(meta) = self.dataset.frames().get(self.next) else { return Ok(None) };
        let (index, timestamp, truth) = (meta.index, meta.timestamp, meta.camera_from_target);
        self.frame.image = self.dataset.load_frame(self.next)?;
        self.next += 1;
        self.frame.index = index as usize;
        self.frame.time = timestamp.unwrap_or(arm.time);
        self.frame.truth = truth
            .map(|v| Truth { world_from_camera: None, camera_from_target: pose_from_vector(&v) });
        Ok(Some(&self.frame))
    }
}

/// The recorded joint states of a dataset as the loop's arm: at frame `k` (after `k` frame
/// periods of control steps) its state is the joints recorded with frame `k`, the flange pose and
/// the Jacobian those joints give on `model`. Commands are taken and ignored: what a law would
/// have sent is in the run's records.
#[derive(Debug, Clone)]
pub struct RecordedArm {
    model: Robot,
    kinematics: KinematicsData,
    joints: Vec<Vec<f64>>,
    times: Vec<Option<f64>>,
    control_period: f64,
    steps_per_frame: u64,
    steps: u64,
}

impl RecordedArm {
    /// The arm of `dataset`'s joints on `model`, its frames `frame_period` seconds apart and
    /// its control steps `control_period` seconds long. Errors when a frame has no joints or
    /// not `model.dof()` of them, or when the frame period is not a whole number of steps.
    pub fn new(
        dataset: &Dataset,
        model: Robot,
        frame_period: f64,
        control_period: f64,
    ) -> Result<Self, DatasetError> {
        let steps = frame_period / control_period;
        if !(control_period > 0.0 && steps >= 1.0) || (steps - steps.round()).abs() > 1e-6 {
            return Err(DatasetError::invalid(
                "frame period",
                format!("{frame_period} s is not a whole number of {control_period} s steps"),
            ));
        }
        let mut joints = Vec::with_capacity(dataset.len());
        for meta in dataset.frames() {
            match &meta.joints {
                Some(q) if q.len() == model.dof() => joints.push(q.clone()),
                Some(q) => {
                    return Err(DatasetError::invalid(
                        "joints",
                        format!(
                            "frame {} has {} joints, the robot {}",
                            meta.index,
                            q.len(),
                            model.dof()
                        ),
                    ));
                }
                None => {
                    return Err(DatasetError::invalid(
                        "joints",
                        format!("frame {} has no recorded joints", meta.index),
                    ));
                }
            }
        }
        if joints.is_empty() {
            return Err(DatasetError::invalid("frames", "the dataset has no frame"));
        }
        Ok(Self {
            kinematics: model.kinematics_data(),
            model,
            joints,
            times: dataset.frames().iter().map(|m| m.timestamp).collect(),
            control_period,
            steps_per_frame: steps.round() as u64,
            steps: 0,
        })
    }

    /// The frame the arm is at (the last one once the recording is over).
    fn frame(&self) -> usize {
        ((self.steps / self.steps_per_frame) as usize).min(self.joints.len() - 1)
    }
}

impl Arm for RecordedArm {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn state(&mut self) -> Result<ArmState, StageError> {
        let k = self.frame();
        let q = DVector::from_column_slice(&self.joints[k]);
        let world_from_flange =
            *self.model.forward_kinematics(&self.joints[k], &mut self.kinematics)?;
        let ee_jacobian = self
            .model
            .jacobian(&self.joints[k], &mut self.kinematics, JacobianFrame::Tool)?
            .clone();
        let n = self.model.dof();
        Ok(ArmState {
            time: self.times[k].unwrap_or(self.steps as f64 * self.control_period),
            q,
            qd: DVector::zeros(n),
            tau: DVector::zeros(n),
            world_from_flange,
            ee_jacobian,
            velocity_tracking_error: f64::NAN,
        })
    }

    fn control_period(&self) -> f64 {
        self.control_period
    }

    fn command(&mut self, command: Command<'_>) -> Result<(), StageError> {
        if let Command::JointVelocity(qd) = command
            && qd.len() != self.model.dof()
        {
            return Err(format!("{} joint velocities for {} joints", qd.len(), self.model.dof()))?;
        }
        Ok(())
    }

    fn step(&mut self) -> Result<(), StageError> {
        self.steps += 1;
        Ok(())
    }

    fn statistics(&self) -> ArmStatistics {
        ArmStatistics::UNTRACKED
    }
}

/// The frames of a video file or a live camera (OpenCV's videoio, feature `opencv`), with the
/// container's timestamps (a device's: the loop's clock); the run ends when the file does, or
/// when a device stops delivering. A frame whose size is not the camera model's is an error.
#[cfg(feature = "opencv")]
pub struct VideoFrameSource {
    reader: kinesight_vision::VideoReader,
    size: (usize, usize),
    frame: Frame,
}

#[cfg(feature = "opencv")]
impl VideoFrameSource {
    /// The frames of `reader`, taken with a camera of `width` x `height` pixels.
    pub fn new(reader: kinesight_vision::VideoReader, width: usize, height: usize) -> Self {
        let image = GrayImage::filled(width, height, 0);
        Self {
            reader,
            size: (width, height),
            frame: Frame { index: 0, time: 0.0, image, truth: None },
        }
    }
}

#[cfg(feature = "opencv")]
impl std::fmt::Debug for VideoFrameSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VideoFrameSource").field("source", self.reader.source()).finish()
    }
}

#[cfg(feature = "opencv")]
impl FrameSource for VideoFrameSource {
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError> {
        let index = self.reader.frames_read() as usize;
        let Some(time) = self.reader.read(&mut self.frame.image)? else { return Ok(None) };
        let (w, h) = (self.frame.image.width(), self.frame.image.height());
        if (w, h) != self.size {
            return Err(format!(
                "{} frame {index} is {w}x{h}, the camera model {}x{}",
                self.reader.source(),
                self.size.0,
                self.size.1
            )
            .into());
        }
        self.frame.index = index;
        self.frame.time = match self.reader.source() {
            kinesight_vision::VideoSource::File(_) => time,
            // a live source: the loop's clock
            kinesight_vision::VideoSource::Device(_)
            | kinesight_vision::VideoSource::GStreamer(_) => arm.time,
        };
        Ok(Some(&self.frame))
    }
}
