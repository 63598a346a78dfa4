//! Task-space lines (section 4.3): the digest's axis-angle example (A.2), recovery at 0 and pi,
//! the three orientation interpolations, limits, and conversion to joint space through the
//! RX-90 closed-form and the Puma numeric inverse models with limit/singularity errors.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_robot::description;
use kinesight_spatial::{Pose, Rotation};
use kinesight_trajectory::ptp::Profile;
use kinesight_trajectory::sample::sampled_extremes;
use kinesight_trajectory::task_space::{
    CartesianLimits, CartesianLine, JointPathOptions, Orientation, axis_angle, euler_zxz,
    from_euler_zxz, rot_x, rotation_about, rotation_distance, to_joint_space,
};
use kinesight_trajectory::{JointTrajectory, TrajectoryError};
use nalgebra::{Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

fn assert_matrix(r: &Rotation, want: [[f64; 3]; 3], tol: f64) {
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (r.matrix()[(i, j)] - want[i][j]).abs() < tol,
                "R[{i}][{j}] = {}",
                r.matrix()[(i, j)]
            );
        }
    }
}

#[test]
fn axis_angle_worked_example() {
    // A.2: R_ini = rot(x, 30 deg), u = (1, 2, 2)/3, alpha = 1 rad
    let r_ini = rot_x(PI / 6.0);
    let u = Vector3::new(1.0, 2.0, 2.0) / 3.0;
    let r_fin = r_ini * rotation_about(&u, 1.0);
    assert_matrix(
        &r_fin,
        [
            [0.591380, -0.458826, 0.663136],
            [0.803705, 0.402453, -0.438280],
            [-0.065787, 0.792156, 0.606763],
        ],
        1e-6,
    );
    let (axis, alpha) = axis_angle(&(r_ini.inverse() * r_fin)); // [4.37]/[4.38]
    assert!((axis - u).norm() < 1e-12 && (alpha - 1.0).abs() < 1e-12);
    let start = Pose::from_parts(Translation3::new(0.1, 0.2, 0.3), r_ini);
    let goal = Pose::from_parts(Translation3::new(0.5, -0.1, 0.3), r_fin);
    let limits = CartesianLimits {
        linear_velocity: 0.5,
        linear_acceleration: 1.0,
        angular_velocity: 1.0,
        angular_acceleration: 2.0,
        jerk: None,
    };
    let line = CartesianLine::new(&start, &goal, Orientation::ToolAxis, Profile::Quintic, &limits)
        .unwrap();
    assert_matrix(
        &line.pose_at(0.5).rotation,
        [
            [0.891184, -0.292413, 0.346821],
            [0.446562, 0.700019, -0.557275],
            [-0.079827, 0.651512, 0.754427],
        ],
        1e-6,
    );
}

#[test]
fn axis_angle_recovers_random_rotations_including_zero_and_pi() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let angles = [0.0, 1e-12, 1e-8, 1e-5, 0.3, 2.0, PI - 1e-3, PI - 1e-6, PI - 1e-9, PI];
    for k in 0..500 {
        let u = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let alpha = if k < angles.len() * 20 {
            angles[k % angles.len()]
        } else {
            rng.random_range(0.0..PI)
        };
        let r = rotation_about(&u, alpha);
        let (axis, a) = axis_angle(&r);
        assert!((axis.norm() - 1.0).abs() < 1e-12, "unit axis");
        assert!((a - alpha).abs() < 1e-9, "alpha {a} vs {alpha}");
        // the recovered pair rebuilds the rotation (at pi, u and -u both do)
        let back = rotation_about(&axis, a);
        assert!(
            (back.matrix() - r.matrix()).abs().max() < 1e-9,
            "alpha {alpha}: {axis:?} vs {u:?}"
        );
        if alpha > 1e-6 && alpha < PI - 1e-3 {
            assert!((axis - u).norm() < 1e-8);
        }
    }
    // Euler z-x-z round trip, and at gimbal lock
    for _ in 0..100 {
        let e = [
            rng.random_range(-PI..PI),
            rng.random_range(0.01..PI - 0.01),
            rng.random_range(-PI..PI),
        ];
        let back = euler_zxz(&from_euler_zxz(e));
        for k in 0..3 {
            assert!((back[k] - e[k]).abs() < 1e-9);
        }
    }
    let locked = from_euler_zxz([0.4, 0.0, 0.3]);
    assert!((from_euler_zxz(euler_zxz(&locked)).matrix() - locked.matrix()).abs().max() < 1e-12);
}

fn limits() -> CartesianLimits {
    CartesianLimits {
        linear_velocity: 0.4,
        linear_acceleration: 1.5,
        angular_velocity: 1.2,
        angular_acceleration: 3.0,
        jerk: Some((20.0, 40.0)),
    }
}

#[test]
fn lines_follow_their_geometry_and_limits() {
    let start = Pose::from_parts(Translation3::new(0.6, 0.1, 0.4), rot_x(0.3));
    let r_goal = rotation_about(&Vector3::new(0.2, -1.0, 0.5), 1.4) * start.rotation;
    let goal = Pose::from_parts(Translation3::new(0.2, 0.5, 0.6), r_goal);
    for orientation in [Orientation::ToolAxis, Orientation::BaseAxis, Orientation::EulerZxz] {
        for profile in [Profile::Quintic, Profile::Trapezoidal, Profile::Smoothed, Profile::DoubleS]
        {
            let line = CartesianLine::new(&start, &goal, orientation, profile, &limits()).unwrap();
            assert_eq!(line.pose_at(0.0), start);
            assert_eq!(line.pose_at(1.0), goal);
            let t_end = line.duration();
            let mut peak_v = 0.0_f64;
            let mut peak_w = 0.0_f64;
            for k in 0..=2000 {
                let t = t_end * k as f64 / 2000.0;
                let s = line.sample(t);
                let r = line.law().eval(t)[0];
                // straight line [4.39]
                let p = start.translation.vector
                    + (goal.translation.vector - start.translation.vector) * r;
                assert!((s.pose.translation.vector - p).norm() < 1e-12);
                peak_v = peak_v.max(s.twist.fixed_rows::<3>(0).norm());
                peak_w = peak_w.max(s.twist.fixed_rows::<3>(3).norm());
                // omega is the derivative of the orientation (finite differences)
                if k > 0 && k < 2000 && orientation != Orientation::EulerZxz {
                    let h = 1e-6;
                    let r1 = line.sample(t + h).pose.rotation;
                    let r0 = line.sample(t - h).pose.rotation;
                    let (axis, angle) = axis_angle(&(r1 * r0.inverse()));
                    let w = axis * angle / (2.0 * h);
                    assert!(
                        (w - s.twist.fixed_rows::<3>(3)).norm() < 1e-5,
                        "{orientation:?}: omega"
                    );
                }
            }
            assert!(peak_v <= 0.4 * (1.0 + 1e-9), "{orientation:?} {profile:?}: v {peak_v}");
            if orientation != Orientation::EulerZxz {
                assert!(peak_w <= 1.2 * (1.0 + 1e-9), "{orientation:?} {profile:?}: w {peak_w}");
            }
        }
    }
    // the tool-axis and base-axis rotations differ in general but agree at the ends
    let a = CartesianLine::new(&start, &goal, Orientation::ToolAxis, Profile::Quintic, &limits())
        .unwrap();
    let b = CartesianLine::new(&start, &goal, Orientation::BaseAxis, Profile::Quintic, &limits())
        .unwrap();
    assert!((a.axis_angle().1 - b.axis_angle().1).abs() < 1e-12, "same angle");
    assert!(
        rotation_distance(&a.pose_at(0.5).rotation, &b.pose_at(0.5).rotation) < 1e-12,
        "same middle for a single rotation"
    );
}

fn rx90_limits() -> CartesianLimits {
    CartesianLimits {
        linear_velocity: 0.5,
        linear_acceleration: 2.0,
        angular_velocity: 1.5,
        angular_acceleration: 4.0,
        jerk: None,
    }
}

#[test]
fn rx90_line_in_joint_space_matches_the_pose() {
    let robot = description::load("rx90").unwrap();
    let q0 = [0.2, -0.5, 1.0, 0.3, 0.8, -0.4];
    let q1 = [0.6, -0.3, 0.7, -0.2, 1.1, 0.3];
    let (p0, p1) = (robot.tool_pose(&q0).unwrap(), robot.tool_pose(&q1).unwrap());
    let line =
        CartesianLine::new(&p0, &p1, Orientation::ToolAxis, Profile::Smoothed, &rx90_limits())
            .unwrap();
    let traj = to_joint_space(&robot, &line, &q0, &JointPathOptions::default()).unwrap();
    for (i, &q) in traj.sample_at(0).unwrap().1.iter().enumerate() {
        assert!((q - q0[i]).abs() < 1e-9, "start on the branch of q0");
    }
    for k in (0..traj.len()).step_by(37) {
        let (t, q, _) = traj.sample_at(k).unwrap();
        let want = line.sample(t).pose;
        let got = robot.tool_pose(q).unwrap();
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
        assert!(rotation_distance(&got.rotation, &want.rotation) < 1e-9);
    }
    let end = traj.sample(traj.duration()).position;
    for i in 0..6 {
        assert!((end[i] - q1[i]).abs() < 1e-9, "ends at q1");
    }
    // q' = J^-1 V agrees with the derivative of the samples
    let e = sampled_extremes(&traj, 1e4);
    assert!(e.velocity.iter().all(|v| v.is_finite() && *v < 10.0));
    let (t, _, qd) = traj.sample_at(traj.len() / 2).unwrap();
    let h = 1e-5;
    let (a, b) = (traj.sample(t + h).position, traj.sample(t - h).position);
    for j in 0..6 {
        assert!(((a[j] - b[j]) / (2.0 * h) - qd[j]).abs() < 1e-4, "joint {j} velocity");
    }
}

#[test]
fn rx90_paths_report_limits_singularities_and_bad_input() {
    let robot = description::load("rx90").unwrap();
    // around the back of the base: joint 1 must pass +-180 deg, beyond its +-160 deg limit
    let qa = [2.6, -0.4, 1.2, 0.0, 0.7, 0.0];
    let qb = [-2.6, -0.4, 1.2, 0.0, 0.7, 0.0];
    let (pa, pb) = (robot.tool_pose(&qa).unwrap(), robot.tool_pose(&qb).unwrap());
    let line =
        CartesianLine::new(&pa, &pb, Orientation::ToolAxis, Profile::Quintic, &rx90_limits())
            .unwrap();
    match to_joint_space(&robot, &line, &qa, &JointPathOptions::default()) {
        Err(TrajectoryError::JointLimitOnPath { joint: 0, r, .. }) => assert!(r > 0.0 && r < 1.0),
        other => panic!("expected a joint-1 limit error, got {other:?}"),
    }
    // a pure rotation of joint 5 through zero: the wrist singularity
    let qa = [0.3, -0.4, 0.9, 0.0, 0.3, 0.0];
    let qb = [0.3, -0.4, 0.9, 0.0, -0.3, 0.0];
    let (pa, pb) = (robot.tool_pose(&qa).unwrap(), robot.tool_pose(&qb).unwrap());
    let line =
        CartesianLine::new(&pa, &pb, Orientation::ToolAxis, Profile::Quintic, &rx90_limits())
            .unwrap();
    match to_joint_space(&robot, &line, &qa, &JointPathOptions::default()) {
        Err(TrajectoryError::SingularOnPath { r, .. }) => {
            assert!((r - 0.5).abs() < 0.05, "near the middle: {r}")
        }
        other => panic!("expected a singularity error, got {other:?}"),
    }
    // bad input
    let opts = JointPathOptions { rate: f64::NAN, ..JointPathOptions::default() };
    assert!(to_joint_space(&robot, &line, &qa, &opts).is_err());
    assert!(to_joint_space(&robot, &line, &qa[..5], &JointPathOptions::default()).is_err());
    let bad = CartesianLimits { linear_velocity: -1.0, ..rx90_limits() };
    assert!(matches!(
        CartesianLine::new(&pa, &pb, Orientation::ToolAxis, Profile::Quintic, &bad),
        Err(TrajectoryError::InvalidLimit { .. })
    ));
}

#[test]
fn puma_line_through_the_numeric_inverse_model() {
    let robot = description::load("puma560").unwrap();
    let q0 = [0.1, -0.6, 0.3, 0.2, 0.7, -0.3];
    let q1 = [0.5, -0.4, 0.1, -0.1, 0.9, 0.2];
    let (p0, p1) = (robot.tool_pose(&q0).unwrap(), robot.tool_pose(&q1).unwrap());
    let line =
        CartesianLine::new(&p0, &p1, Orientation::BaseAxis, Profile::Trapezoidal, &rx90_limits())
            .unwrap();
    let opts = JointPathOptions { rate: 200.0, ..JointPathOptions::default() };
    let traj = to_joint_space(&robot, &line, &q0, &opts).unwrap();
    for k in 0..traj.len() {
        let (t, q, _) = traj.sample_at(k).unwrap();
        let want = line.sample(t).pose;
        let got = robot.tool_pose(q).unwrap();
        assert!((got.translation.vector - want.translation.vector).norm() < 1e-8);
        assert!(rotation_distance(&got.rotation, &want.rotation) < 1e-8);
    }
}
