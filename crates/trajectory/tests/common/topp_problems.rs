//! The time-optimal parameterisation problems shared by the TOPP tests, the benchmark and the
//! toppra comparison (included with `#[path]` where a target cannot `mod common`): the Puma 560
//! benchmark path with the torque and velocity limits of Table 4.5, and seeded random paths.

#![allow(dead_code)] // each including target uses a part

use kinesight_robot::{JointType, LinkInertia, MdhParameters, Robot};
use kinesight_trajectory::topp::{
    Discretization, PathDynamics, SplinePath, ToppLimits, ToppOptions,
};
use rand::Rng;

/// Puma 560 torque limits, Table 4.5 (N m).
pub const PUMA_TORQUE: [f64; 6] = [97.6, 186.4, 89.4, 24.2, 20.1, 21.3];
/// Puma 560 joint velocity limits, Table 4.5 (rad/s).
pub const PUMA_VELOCITY: [f64; 6] = [6.5, 6.5, 6.5, 4.5, 4.5, 4.5];

/// The benchmark path: natural cubic splines through 4 Puma configurations.
pub fn puma_path() -> SplinePath {
    SplinePath::through(&[
        vec![0.0, -0.6, 0.4, 0.0, 0.5, 0.0],
        vec![0.9, -0.2, 0.2, 0.6, 0.9, 0.7],
        vec![1.6, 0.3, -0.5, 1.1, 0.2, 1.4],
        vec![2.2, 0.1, -0.9, 0.4, -0.6, 2.0],
    ])
    .unwrap()
}

/// The Table 4.5 torque limits and, if `velocity_scale` is given, the velocity limits scaled
/// by it (1.5: the torque limits bind almost everywhere).
pub fn puma_limits(velocity_scale: Option<f64>) -> ToppLimits {
    ToppLimits {
        max_torque: PUMA_TORQUE.to_vec(),
        max_velocity: velocity_scale.map(|s| PUMA_VELOCITY.iter().map(|v| v * s).collect()),
        max_acceleration: None,
    }
}

/// A random Puma problem: a spline through 2 to 5 random configurations, 30 to 159 grid
/// points, scaled torque limits, velocity limits (70%) and acceleration limits (30%), either
/// scheme. Returns the problem and a label naming it.
pub fn random_problem(
    rng: &mut impl Rng,
    robot: &Robot,
    case: usize,
) -> (PathDynamics, ToppLimits, ToppOptions, String) {
    let (path, points, limits, options, label) = random_path(rng, case);
    (PathDynamics::compute(robot, &path, points).unwrap(), limits, options, label)
}

/// [`random_problem`] before the path dynamics: the path and the number of grid points.
pub fn random_path(
    rng: &mut impl Rng,
    case: usize,
) -> (SplinePath, usize, ToppLimits, ToppOptions, String) {
    let waypoints: Vec<Vec<f64>> = (0..rng.random_range(2..6))
        .map(|_| (0..6).map(|_| rng.random_range(-1.5..1.5)).collect())
        .collect();
    let path = SplinePath::through(&waypoints).unwrap();
    let points = rng.random_range(30..160);
    let torque_scale = rng.random_range(0.8..1.5);
    let limits = ToppLimits {
        max_torque: PUMA_TORQUE.iter().map(|t| t * torque_scale).collect(),
        max_velocity: rng
            .random_bool(0.7)
            .then(|| PUMA_VELOCITY.iter().map(|v| v * rng.random_range(0.2..1.2)).collect()),
        max_acceleration: rng
            .random_bool(0.3)
            .then(|| (0..6).map(|_| rng.random_range(5.0..40.0)).collect()),
    };
    let discretization = if rng.random_bool(0.5) {
        Discretization::Interpolation
    } else {
        Discretization::Collocation
    };
    let options = ToppOptions { discretization, ..ToppOptions::default() };
    let label = format!("case {case} ({points} points, {discretization:?})");
    (path, points, limits, options, label)
}

/// A single vertical-axis joint of inertia 0.8 kg m² moved from 0.2 to 1.7 rad (path
/// q = 0.2 + 1.5 s) under a 3 N m torque bound, on 51 grid points: bang-bang in
/// T = 2 sqrt(1.5 * 0.8 / 3) s. Returns the robot, the path coefficients and the limits.
pub fn one_joint_problem() -> (Robot, PathDynamics, ToppLimits) {
    let mut robot = Robot::from_mdh(
        "one joint",
        &[(JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0))],
    );
    robot.joints_mut()[0].inertia = LinkInertia { zz: 0.8, m: 1.0, ..LinkInertia::default() };
    let path = SplinePath::through(&[vec![0.2], vec![1.7]]).unwrap();
    let d = PathDynamics::compute(&robot, &path, 51).unwrap();
    let limits = ToppLimits { max_torque: vec![3.0], max_velocity: None, max_acceleration: None };
    (robot, d, limits)
}
