//! The simulated robot as the loop's arm stage: a [`SimulatedRobot`] (the plant under a
//! joint-level controller) with its forward model, giving the state the other stages see
//! (flange pose, tool Jacobian) and following joint-velocity commands.

use kinesight_control::joint::{ComputedTorque, JointController};
use kinesight_robot::{Frame as JacobianFrame, KinematicsData, Robot as Model};
use kinesight_stage::message::{ArmState, Command};
use kinesight_stage::stage::{Arm, ArmStatistics, StageError};

use crate::plant::PlantError;
use crate::robot::{JointCommand, JointDriver, SimulatedRobot};

/// A simulated robot and the model its flange pose and Jacobian come from.
#[derive(Debug, Clone)]
pub struct SimulatedArm<C: JointController = ComputedTorque> {
    /// The plant and its joint-level controller.
    pub robot: SimulatedRobot<C>,
    model: Model,
    kinematics: KinematicsData,
    zero: Vec<f64>,
}

impl<C: JointController> SimulatedArm<C> {
    /// The arm of `robot`, whose flange pose and Jacobian come from `model` (errors when their
    /// joint counts differ).
    pub fn new(robot: SimulatedRobot<C>, model: Model) -> Result<Self, PlantError> {
        if model.dof() != robot.dof() {
            return Err(PlantError::Config {
                field: "model".into(),
                problem: format!("has {} joints, the robot {}", model.dof(), robot.dof()),
            });
        }
        let zero = vec![0.0; model.dof()];
        Ok(Self { robot, kinematics: model.kinematics_data(), model, zero })
    }

    /// The robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

impl<C: JointController + Send> Arm for SimulatedArm<C> {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn state(&mut self) -> Result<ArmState, StageError> {
        let q = self.robot.state().q.clone();
        let world_from_flange =
            *self.model.forward_kinematics(q.as_slice(), &mut self.kinematics)?;
        let ee_jacobian =
            self.model.jacobian(q.as_slice(), &mut self.kinematics, JacobianFrame::Tool)?.clone();
        let state = self.robot.plant().state();
        Ok(ArmState {
            time: state.time,
            q,
            qd: state.qd.clone(),
            tau: state.tau.clone(),
            world_from_flange,
            ee_jacobian,
            velocity_tracking_error: self.robot.velocity_tracking().last,
        })
    }

    fn control_period(&self) -> f64 {
        self.robot.plant().dt()
    }

    fn command(&mut self, command: Command<'_>) -> Result<(), StageError> {
        let qd = match command {
            Command::JointVelocity(qd) => qd,
            Command::Stop => &self.zero,
        };
        self.robot.command(JointCommand::Velocity(qd))?;
        Ok(())
    }

    fn step(&mut self) -> Result<(), StageError> {
        self.robot.step()?;
        Ok(())
    }

    fn statistics(&self) -> ArmStatistics {
        let tracking = self.robot.velocity_tracking();
        ArmStatistics {
            max_velocity_tracking_error: tracking.max,
            rms_velocity_tracking_error: tracking.rms(),
            joint_limit_hits: self.robot.plant().events().limit_hits,
        }
    }
}
