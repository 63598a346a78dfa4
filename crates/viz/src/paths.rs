//! The entity paths of a servo run (the tree is documented at the crate root).

/// The 3-D world (right-handed, z up).
pub const WORLD: &str = "world";
/// The robot's root: `world/robot/base`, `world/robot/link_<j>`, `world/robot/tool`,
/// `world/robot/skeleton` below it ([`crate::RobotView`]).
pub const ROBOT: &str = "world/robot";
/// The camera's pose in the world.
pub const CAMERA: &str = "world/camera";
/// The pinhole and the image.
pub const IMAGE: &str = "world/camera/image";
/// Detected features (pixels).
pub const DETECTED: &str = "world/camera/image/detected";
/// Desired features (pixels, static).
pub const DESIRED: &str = "world/camera/image/desired";
/// The detected features' tracks.
pub const TRACKS: &str = "world/camera/image/tracks";
/// The estimated `camera_from_target`.
pub const TARGET_ESTIMATE: &str = "world/camera/target_estimate";
/// The camera's path in the world.
pub const CAMERA_PATH: &str = "world/camera_path";
/// The target's true pose in the world.
pub const TARGET: &str = "world/target";
/// The target's feature points in its own frame.
pub const TARGET_OUTLINE: &str = "world/target/outline";
/// `||e||`.
pub const ERROR_NORM: &str = "plots/error_norm";
/// The largest image-point error (pixels).
pub const IMAGE_ERROR: &str = "plots/image_error_px";
/// The error vector `e = s - s*`.
pub const ERROR: &str = "plots/error";
/// True pose errors: translation (mm), rotation (deg).
pub const POSE_ERROR: &str = "plots/pose_error";
/// The commanded camera twist.
pub const TWIST: &str = "plots/twist";
/// Joint positions.
pub const JOINT_POSITIONS: &str = "plots/joints/q";
/// Joint velocities.
pub const JOINT_VELOCITIES: &str = "plots/joints/qd";
/// Commanded joint velocities.
pub const JOINT_COMMANDS: &str = "plots/joints/qd_command";
/// Joint torques.
pub const JOINT_TORQUES: &str = "plots/joints/tau";
/// Wall-clock latency of rendering (ms).
pub const LATENCY_RENDER: &str = "latency/render";
/// Wall-clock latency of perception (ms).
pub const LATENCY_PERCEIVE: &str = "latency/perceive";
/// Wall-clock latency of the law (ms).
pub const LATENCY_DECIDE: &str = "latency/decide";
/// Wall-clock latency from frame to command (ms).
pub const LATENCY_FRAME_TO_COMMAND: &str = "latency/frame_to_command";
/// Every wall-clock entity (drop these to compare two lock-step runs).
pub const LATENCY: [&str; 4] =
    [LATENCY_RENDER, LATENCY_PERCEIVE, LATENCY_DECIDE, LATENCY_FRAME_TO_COMMAND];
/// Events (text log).
pub const EVENTS: &str = "events";

/// The frame-number timeline (sequence).
pub const FRAME_TIMELINE: &str = "frame";
/// The simulation-time timeline (duration).
pub const SIM_TIME_TIMELINE: &str = "sim_time";
