//! kinesight: vision-guided robot control in Rust.
//!
//! This crate is the application and a facade over the layer crates: `kinesight::spatial`
//! (SE(3)/SO(3)), `kinesight::robot` (serial chains and their models), `kinesight::identify`
//! (calibration and identification), `kinesight::camera` (camera models and files) and
//! `kinesight::vision` (AprilTags, pose, hand-eye, moments) and `kinesight::servo` (visual
//! features, interaction matrices, tasks and control laws), `kinesight::trajectory` (profiles,
//! online jerk-limited motion, task-space paths, kinodynamic and time-optimal planning),
//! `kinesight::control` (joint, operational-space and force control), `kinesight::stage` (the closed
//! loop's messages and stage traits), `kinesight::sim` (robot plant, contact, synthetic camera,
//! the simulated arm and camera stages), `kinesight::dataset` (recorded sequences) and
//! `kinesight::pipeline` (the closed loop in lock step or on threads, and the scenarios).

pub use kinesight_camera as camera;
pub use kinesight_control as control;
pub use kinesight_dataset as dataset;
pub use kinesight_identify as identify;
pub use kinesight_pipeline as pipeline;
pub use kinesight_robot as robot;
pub use kinesight_servo as servo;
pub use kinesight_sim as sim;
pub use kinesight_spatial as spatial;
pub use kinesight_stage as stage;
pub use kinesight_trajectory as trajectory;
pub use kinesight_vision as vision;
