//! Simulation: the robot plant, joint-level controllers, a synthetic camera and the stages a
//! closed loop runs them as.
//!
//! * [`robot`]: the [`JointDriver`](robot::JointDriver) trait a simulated plant and a real
//!   driver implement, and [`SimulatedRobot`](robot::SimulatedRobot).
//! * [`plant`]: fixed-step integration of the direct dynamic model of `kinesight-robot`.
//! * [`contact`]: contact environments (walls, planes) and a wrist force/torque sensor.
//! * [`render`]: a synthetic camera rendering 8-bit images of planar targets.
//! * [`arm`] and [`source`]: the simulated robot and camera as the loop's arm and frame
//!   source (the stage traits of `kinesight-stage`).

#![warn(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod arm;
pub mod contact;
pub mod plant;
pub mod render;
pub mod robot;
pub mod source;

pub use arm::SimulatedArm;
pub use source::{PlacedTarget, SceneSource};
