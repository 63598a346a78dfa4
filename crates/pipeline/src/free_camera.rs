//! No arm: the camera alone, for a recording without joint states. Its six "joints" are the
//! camera twist (camera frame, `[v; omega]`; the flange is the camera, the tool Jacobian the
//! identity), so the law's joint velocities are the camera velocity it asks for. It never moves.

use kinesight_spatial::Pose;
use kinesight_stage::message::{ArmState, Command};
use kinesight_stage::stage::{Arm, ArmStatistics, StageError};
use nalgebra::{DVector, Matrix6xX};

/// The camera as a 6-dof arm that stays where it is (module docs).
#[derive(Debug, Clone)]
pub struct FreeCamera {
    period: f64,
    steps: u64,
}

impl FreeCamera {
    /// A camera whose control period is `period` seconds (one step per frame at that period).
    /// Errors unless the period is positive and finite.
    pub fn new(period: f64) -> Result<Self, StageError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(format!("period {period} s must be finite and > 0").into());
        }
        Ok(Self { period, steps: 0 })
    }
}

impl Arm for FreeCamera {
    fn dof(&self) -> usize {
        6
    }

    fn state(&mut self) -> Result<ArmState, StageError> {
        Ok(ArmState {
            time: self.steps as f64 * self.period,
            q: DVector::zeros(6),
            qd: DVector::zeros(6),
            tau: DVector::zeros(6),
            world_from_flange: Pose::identity(),
            ee_jacobian: Matrix6xX::identity(6),
            velocity_tracking_error: f64::NAN,
        })
    }

    fn control_period(&self) -> f64 {
        self.period
    }

    fn command(&mut self, command: Command<'_>) -> Result<(), StageError> {
        match command {
            Command::JointVelocity(v) if v.len() != 6 => {
                Err(format!("a camera twist has 6 components, not {}", v.len()).into())
            }
            _ => Ok(()),
        }
    }

    fn step(&mut self) -> Result<(), StageError> {
        self.steps += 1;
        Ok(())
    }

    fn statistics(&self) -> ArmStatistics {
        ArmStatistics::UNTRACKED
    }
}
