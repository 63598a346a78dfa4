//! Simulation: the robot plant, joint-level controllers, a synthetic camera and scenarios.
//!
//! * [`robot`]: the [`Robot`](robot::Robot) trait a simulated plant and a real driver implement.
//! * [`plant`]: fixed-step integration of the direct dynamic model of `kinesight-robot`.
//! * [`contact`]: contact environments (walls, planes) and a wrist force/torque sensor.
//! * [`render`]: a synthetic camera rendering 8-bit images of planar targets.

#![warn(missing_docs)]
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod contact;
pub mod plant;
pub mod render;
pub mod robot;
pub mod scenario;
