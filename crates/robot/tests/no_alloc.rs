//! The hot paths allocate nothing once their workspace exists: forward kinematics and Jacobians
//! with a reused [`KinematicsData`], the closed-form RX-90 IGM, the numeric IGM with a reused
//! [`IkSolver`] (including restarts and joint limits), the pseudo-inverse and the inverse
//! kinematic model. A counting global allocator, per thread, checks it.

use kinesight_robot::igm::Rx90Igm;
use kinesight_robot::ik::{Damping, IkOptions, IkSolver};
use kinesight_robot::ikm::{InverseKinematics, PseudoInverse, joint_limit_gradient, solve_regular};
use kinesight_robot::{Frame, description};
use kinesight_testkit::allocations;
use nalgebra::Vector6;

#[test]
fn the_counter_counts() {
    let (n, v) = allocations(|| vec![1.0f64; 10]);
    assert_eq!(n, 1);
    drop(v);
}

#[test]
fn forward_kinematics_and_jacobians_do_not_allocate() {
    for name in ["rx90", "puma560", "panda", "planar3r"] {
        let robot = description::load(name).unwrap();
        let mut data = robot.kinematics_data();
        let q: Vec<f64> = (0..robot.dof()).map(|i| 0.1 + 0.2 * i as f64).collect();
        let (n, _) = allocations(|| {
            for frame in [Frame::World, Frame::Base, Frame::Link(3), Frame::Tool] {
                robot.forward_kinematics(&q, &mut data).unwrap();
                robot.jacobian(&q, &mut data, frame).unwrap();
                robot.jacobian_from_poses(&mut data, Frame::Link(2), frame).unwrap();
            }
        });
        assert_eq!(n, 0, "{name}: forward kinematics / Jacobians allocated {n} times");
    }
}

#[test]
fn closed_form_igm_does_not_allocate() {
    let robot = description::load("rx90").unwrap();
    let igm = Rx90Igm::new(&robot).unwrap();
    let q = [0.1, -0.5, 0.8, 0.3, 0.6, -0.2];
    let target = robot.tool_pose(&q).unwrap();
    let singular =
        robot.tool_pose(&[0.1, 0.3, std::f64::consts::FRAC_PI_2 - 0.6, 0.3, 0.0, -0.2]).unwrap();
    let (n, count) = allocations(|| {
        let s = igm.solve(&target, &q).unwrap();
        let t = igm.solve(&singular, &q).unwrap();
        let nearest = igm.solve_nearest(&target, &q).unwrap();
        s.valid_count() + t.valid_count() + s.nearest(&nearest).unwrap()
    });
    assert!(count > 0);
    assert_eq!(n, 0, "the IGM allocated {n} times");
}

#[test]
fn numeric_ik_does_not_allocate() {
    for name in ["rx90", "puma560", "panda", "planar3r"] {
        let robot = description::load(name).unwrap();
        let dof = robot.dof();
        let q_true: Vec<f64> = (0..dof).map(|i| 0.3 - 0.15 * i as f64).collect();
        let target = robot.tool_pose(&q_true).unwrap();
        for damping in [
            Damping::default(),
            Damping::Adaptive {
                initial: 1e-3,
                min: 1e-12,
                max: 1e8,
                increase: 10.0,
                decrease: 0.1,
            },
            Damping::Constant(1e-4),
            Damping::ErrorProportional { bias: 1e-6 },
        ] {
            let options = IkOptions {
                damping,
                restarts: 3,
                weights: if dof < 6 {
                    Vector6::new(1.0, 1.0, 0.0, 0.0, 0.0, 1.0)
                } else {
                    Vector6::repeat(1.0)
                },
                ..IkOptions::default()
            };
            let mut solver = IkSolver::new(&robot, options);
            let mut q: Vec<f64> = q_true.iter().map(|v| v + 0.1).collect();
            let mut far = vec![2.0; dof];
            let (n, ok) = allocations(|| {
                let a = solver.solve(&robot, &target, &mut q).is_ok();
                let b = solver.solve(&robot, &target, &mut far).is_ok();
                a && b
            });
            assert!(ok, "{name} {damping:?}");
            assert_eq!(n, 0, "{name} {damping:?}: the IK solve allocated {n} times");
        }
    }
}

#[test]
fn pseudo_inverse_and_inverse_kinematics_do_not_allocate() {
    for name in ["rx90", "panda", "planar3r"] {
        let robot = description::load(name).unwrap();
        let dof = robot.dof();
        let mut data = robot.kinematics_data();
        let q: Vec<f64> = (0..dof).map(|i| 0.2 + 0.1 * i as f64).collect();
        robot.jacobian(&q, &mut data, Frame::World).unwrap();
        let j = data.jacobian.clone();
        let mut pinv = PseudoInverse::new(dof);
        let mut ikm = InverseKinematics::new(dof);
        let xdot = Vector6::new(0.1, -0.2, 0.05, 0.3, 0.0, -0.1);
        let (mut qdot, mut grad) = (vec![0.0; dof], vec![0.0; dof]);
        let (n, _) = allocations(|| {
            pinv.compute(&j).unwrap();
            pinv.apply(&xdot, &mut qdot).unwrap();
            ikm.solve(&j, &xdot, &mut qdot).unwrap();
            joint_limit_gradient(&robot, &q, &mut grad).unwrap();
            ikm.solve_with_gradient(&j, &xdot, -0.5, &grad, &mut qdot).unwrap();
            ikm.solve_with_null_space(&j, &xdot, &grad, &mut qdot).unwrap();
            ikm.solve_damped(&j, &xdot, 0.01, &mut qdot).unwrap();
            if dof == 6 {
                solve_regular(&j, &xdot, &mut qdot).unwrap();
            }
        });
        assert_eq!(n, 0, "{name}: the inverse kinematic model allocated {n} times");
    }
}
