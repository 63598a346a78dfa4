//! Stages made of a few lines each, none of them simulated: a source that replays `frames`
//! copies of one small image, a perception that reads a point off the image's first pixel, a
//! proportional law on that point, and a pure integrator for an arm. They drive the loop's
//! machinery (the supervisor, the lock-step runner, the threads) without rendering, detection
//! or dynamics, so that what is measured or checked is the loop itself.

use kinesight_camera::{Camera, Intrinsics};
use kinesight_pipeline::{Stages, Supervisor, SupervisorConfig};
use kinesight_spatial::Pose;
use kinesight_stage::GrayImage;
use kinesight_stage::message::{ArmState, Command, Frame, LostReason, Measurement};
use kinesight_stage::stage::{
    Arm, ArmStatistics, FrameSource, Law, LawOutput, Perception, StageError,
};
use nalgebra::{DVector, Matrix6xX, Point2};

/// `frames` frames of an 8x8 image whose pixel (0, 0) holds `value(k)` for frame `k`.
pub struct ToySource {
    frames: usize,
    value: fn(usize) -> u8,
    next: usize,
    frame: Frame,
}

impl ToySource {
    pub fn new(frames: usize, value: fn(usize) -> u8) -> Self {
        let frame = Frame { index: 0, time: 0.0, image: GrayImage::filled(8, 8, 0), truth: None };
        Self { frames, value, next: 0, frame }
    }
}

impl FrameSource for ToySource {
    fn frame(&mut self, arm: &ArmState) -> Result<Option<&Frame>, StageError> {
        let k = self.next;
        if k >= self.frames {
            return Ok(None);
        }
        self.next += 1;
        self.frame.index = k;
        self.frame.time = arm.time;
        self.frame.image.as_mut_slice()[0] = (self.value)(k);
        Ok(Some(&self.frame))
    }
}

/// The first pixel's value as a point `(value, 0)`; 0 means nothing in view; 255 fails.
pub struct ToyPerception;

/// The toy perception's failure.
#[derive(Debug, thiserror::Error)]
#[error("the toy perception saw 255")]
pub struct SawSaturated;

impl Perception for ToyPerception {
    fn measure(&mut self, image: &GrayImage) -> Result<Measurement, StageError> {
        match image.as_slice()[0] {
            0 => Ok(Measurement::Lost { reason: LostReason::NoRegion }),
            255 => Err(SawSaturated.into()),
            v => Ok(Measurement::Tag {
                corners: [Point2::new(v as f64, 0.0); 4],
                camera_from_target: Pose::identity(),
                reprojection_error: 0.0,
            }),
        }
    }
}

/// `qd = -gain (x - x*)` on every joint; singular when the point is at 200.
pub struct ToyLaw {
    pub desired: Measurement,
    pub gain: f64,
    qd: Vec<f64>,
    error: [f64; 1],
}

impl ToyLaw {
    pub fn new(dof: usize, desired_x: f64, gain: f64) -> Self {
        let desired = Measurement::Tag {
            corners: [Point2::new(desired_x, 0.0); 4],
            camera_from_target: Pose::identity(),
            reprojection_error: 0.0,
        };
        Self { desired, gain, qd: vec![0.0; dof], error: [0.0] }
    }

    fn x(m: &Measurement) -> Option<f64> {
        match m {
            Measurement::Tag { corners, .. } => Some(corners[0].x),
            _ => None,
        }
    }
}

impl Law for ToyLaw {
    fn command(&mut self, m: &Measurement, _arm: &ArmState) -> Result<LawOutput<'_>, StageError> {
        let x = Self::x(m).ok_or("the toy law needs a point")?;
        self.error[0] = x - Self::x(&self.desired).unwrap_or(0.0);
        self.qd.fill(-self.gain * self.error[0]);
        let singular = (x == 200.0).then_some((0, 1));
        Ok(LawOutput { joint_velocities: &self.qd, error: &self.error, singular })
    }

    fn image_error_px(&self, m: &Measurement) -> f64 {
        match (Self::x(m), Self::x(&self.desired)) {
            (Some(x), Some(d)) => (x - d).abs(),
            _ => f64::INFINITY,
        }
    }

    fn camera_twist(&self, _qd: &[f64], _arm: &ArmState) -> Option<[f64; 6]> {
        None
    }

    fn desired(&self) -> &Measurement {
        &self.desired
    }
}

/// `q += qd dt` each step, at `dt` = 1 ms.
pub struct ToyArm {
    q: DVector<f64>,
    qd: DVector<f64>,
    time: f64,
    steps: u64,
}

impl ToyArm {
    pub fn new(dof: usize) -> Self {
        Self { q: DVector::zeros(dof), qd: DVector::zeros(dof), time: 0.0, steps: 0 }
    }
}

impl Arm for ToyArm {
    fn dof(&self) -> usize {
        self.q.len()
    }

    fn state(&mut self) -> Result<ArmState, StageError> {
        Ok(ArmState {
            time: self.time,
            q: self.q.clone(),
            qd: self.qd.clone(),
            tau: DVector::zeros(self.q.len()),
            world_from_flange: Pose::identity(),
            ee_jacobian: Matrix6xX::zeros(self.q.len()),
            velocity_tracking_error: 0.0,
        })
    }

    fn control_period(&self) -> f64 {
        1e-3
    }

    fn command(&mut self, command: Command<'_>) -> Result<(), StageError> {
        match command {
            Command::JointVelocity(qd) if qd.len() == self.q.len() => self.qd.copy_from_slice(qd),
            Command::JointVelocity(qd) => return Err(format!("{} velocities", qd.len()).into()),
            Command::Stop => self.qd.fill(0.0),
        }
        Ok(())
    }

    fn step(&mut self) -> Result<(), StageError> {
        self.q += &self.qd * 1e-3;
        self.steps += 1;
        self.time = self.steps as f64 * 1e-3;
        Ok(())
    }

    fn statistics(&self) -> ArmStatistics {
        ArmStatistics::default()
    }
}

/// The toy stages: `frames` frames at 25 Hz (40 arm steps each), a 2-joint arm, the point
/// servoed to x = 10 (converged within 0.5 px), at most `max_iterations` frames.
pub fn toy_stages(
    frames: usize,
    value: fn(usize) -> u8,
    max_iterations: usize,
) -> Stages<ToySource, ToyPerception, ToyLaw, ToyArm> {
    let supervisor = Supervisor::new(SupervisorConfig {
        threshold_px: 0.5,
        max_iterations,
        max_joint_velocity: None,
        joint_limits: None,
        desired_pose: Pose::identity(),
        on_fault: Default::default(),
    })
    .unwrap();
    let camera = Camera::pinhole(Intrinsics::new(100.0, 100.0, 4.0, 4.0), 8, 8).unwrap();
    Stages::new(
        "toy",
        ToySource::new(frames, value),
        ToyPerception,
        ToyLaw::new(2, 10.0, 1.0),
        ToyArm::new(2),
        supervisor,
        camera,
        None,
        0.04,
    )
    .unwrap()
}
