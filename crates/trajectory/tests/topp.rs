//! Time-optimal path parameterisation (SOCP, clarabel): an analytic bang-bang case, and a 6-dof
//! Puma 560 path with the Table 4.5 limits: torques never above their bounds at the constraint
//! points (checked with the robot's own inverse dynamics), some limit active on every interval
//! (the time-optimality certificate), the torque active wherever the velocity limit is not.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_robot::{DynamicsOptions, description};
use kinesight_trajectory::topp::{
    Discretization, ParameterizedTrajectory, PathDynamics, SplinePath, ToppLimits, ToppOptions,
    parameterize,
};
use kinesight_trajectory::{JointTrajectory, TrajectoryError};

use crate::common;
use common::topp_problems::{PUMA_TORQUE, PUMA_VELOCITY, one_joint_problem, puma_path};

#[test]
fn one_joint_bang_bang_is_exact() {
    // a single vertical-axis joint of inertia I, path q = L s: T = 2 sqrt(L I / tau_max)
    let (_robot, d, limits) = one_joint_problem();
    let sol = parameterize(&d, &limits, &ToppOptions::default()).unwrap();
    let exact = 2.0 * (1.5_f64 * 0.8 / 3.0).sqrt();
    assert!((sol.duration - exact).abs() < 1e-6 * exact, "{} vs {exact}", sol.duration);
    // with a velocity limit below the bang-bang peak: accelerate, cruise, brake; the switches fall
    // between grid points, so the grid optimum is slightly slower (by O(ds))
    let limits = ToppLimits { max_velocity: Some(vec![0.8]), ..limits };
    let sol = parameterize(&d, &limits, &ToppOptions::default()).unwrap();
    let acc = 3.0 / 0.8;
    let exact = 1.5 / 0.8 + 0.8 / acc;
    assert!(
        sol.duration >= exact * (1.0 - 1e-9) && sol.duration < exact * 1.001,
        "{} vs {exact}",
        sol.duration
    );
}

#[test]
fn puma_torque_limits_are_active_and_never_violated() {
    let robot = description::load("puma560").unwrap();
    let path = puma_path();
    let d = PathDynamics::compute(&robot, &path, 100).unwrap();
    let limits = ToppLimits {
        max_torque: PUMA_TORQUE.to_vec(),
        max_velocity: Some(PUMA_VELOCITY.to_vec()),
        max_acceleration: None,
    };
    for scheme in [Discretization::Interpolation, Discretization::Collocation] {
        let options = ToppOptions { discretization: scheme, ..ToppOptions::default() };
        let sol = parameterize(&d, &limits, &options).unwrap();
        println!(
            "{scheme:?}: T = {:.6} s, {} iterations, scale {:.3e}",
            sol.duration,
            sol.iterations,
            1.0 - sol.feasibility_scale
        );
        assert!(sol.duration > 0.1 && sol.duration < 10.0);
        let usage = sol.usage(&d, &limits, scheme);
        for (k, u) in usage.iter().enumerate() {
            assert!(u.torque <= 1.0 + 1e-12, "interval {k}: torque {}", u.torque);
            assert!(u.velocity <= 1.0 + 1e-12, "interval {k}: velocity {}", u.velocity);
            let binding = u.torque.max(u.velocity);
            assert!(binding > 1.0 - 1e-6, "interval {k}: nothing active ({u:?})");
            if u.velocity < 1.0 - 1e-6 {
                assert!(u.torque > 1.0 - 1e-6, "interval {k}: the torque does not bind ({u:?})");
            }
        }
        // independent check with the robot's own inverse dynamics at the constraint points
        let mut data = robot.dynamics_data();
        let n = 6;
        let mut worst = 0.0_f64;
        for k in 0..d.grid.len() - 1 {
            let points: &[usize] =
                if scheme == Discretization::Interpolation { &[k, k + 1] } else { &[k] };
            for &p in points {
                let b = sol.speed_squared[p];
                let a = sol.acceleration[k];
                let q = &d.q[p * n..(p + 1) * n];
                let qs = &d.qs[p * n..(p + 1) * n];
                let qss = &d.qss[p * n..(p + 1) * n];
                let qd: Vec<f64> = qs.iter().map(|x| x * b.sqrt()).collect();
                let qdd: Vec<f64> = (0..n).map(|j| qss[j] * b + qs[j] * a).collect();
                let options =
                    DynamicsOptions { gravity: true, friction: false, rotor_inertia: true };
                let tau = robot.inverse_dynamics(q, &qd, &qdd, None, options, &mut data).unwrap();
                for j in 0..n {
                    worst = worst.max(tau[j].abs() / PUMA_TORQUE[j]);
                }
            }
        }
        assert!(worst <= 1.0 + 1e-9, "{scheme:?}: torque ratio {worst}");
        // between the grid points (10x denser): small excursions of the discretised model
        let traj = ParameterizedTrajectory { path: &path, solution: sol.clone() };
        let mut dense = 0.0_f64;
        for k in 0..=1000 {
            let s = traj.sample(traj.duration() * k as f64 / 1000.0);
            let tau = robot
                .inverse_dynamics(
                    &s.position,
                    &s.velocity,
                    &s.acceleration,
                    None,
                    DynamicsOptions { friction: false, ..DynamicsOptions::default() },
                    &mut data,
                )
                .unwrap();
            for j in 0..n {
                dense = dense.max(tau[j].abs() / PUMA_TORQUE[j]);
            }
        }
        println!("{scheme:?}: largest torque ratio on a 10x denser time grid {dense:.5}");
        if scheme == Discretization::Interpolation {
            assert!(dense < 1.02, "dense torque ratio {dense}");
        }
    }
}

#[test]
fn bad_limits_and_infeasible_problems_are_errors() {
    let robot = description::load("puma560").unwrap();
    let d = PathDynamics::compute(&robot, &puma_path(), 20).unwrap();
    let mut limits =
        ToppLimits { max_torque: PUMA_TORQUE.to_vec(), max_velocity: None, max_acceleration: None };
    limits.max_torque[2] = -1.0;
    assert!(matches!(
        parameterize(&d, &limits, &ToppOptions::default()),
        Err(TrajectoryError::InvalidLimit { index: 2, .. })
    ));
    // joint 2 cannot even hold the arm against gravity
    limits.max_torque = PUMA_TORQUE.to_vec();
    limits.max_torque[1] = 1.0;
    assert!(matches!(
        parameterize(&d, &limits, &ToppOptions::default()),
        Err(TrajectoryError::Infeasible(_))
    ));
    assert!(PathDynamics::compute(&robot, &puma_path(), 1).is_err());
    assert!(SplinePath::through(&[vec![0.0; 6], vec![0.0; 6]]).is_err());
}
