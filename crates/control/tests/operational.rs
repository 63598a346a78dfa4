//! Operational-space control (Fig. 5.6): the law against its joint form
//! `M J^-1 (F' - Jdot qd) + H` and the Fig. 5.6 structure `J^T (M_x F' + C_x Xdot + G_x + F_x)`
//! with M_x from `kinesight-robot`; M_x symmetric positive definite; `Jdot qd` against finite
//! differences; the exact-model closed loop against the analytic critically damped error;
//! redundant (Panda) and singular (Puma, wrist) cases through the pseudo-inverse.

use crate::common;

use kinesight_control::{CartesianGains, CartesianTarget, OperationalSpaceController, jdot_qd};
use kinesight_robot::{DynamicsOptions, Frame, description};
use kinesight_spatial::{Pose, pose_error};
use nalgebra::{DMatrix, DVector, Translation3, UnitQuaternion, Vector6};

fn state(n: usize, k: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|i| 0.3 + 0.37 * ((i + 3 * k) as f64).sin()).collect();
    let qd = (0..n).map(|i| 0.8 * ((2 * i + k) as f64).cos()).collect();
    (q, qd)
}

fn target_near(pose: &Pose) -> CartesianTarget {
    let d = Pose::from_parts(
        Translation3::new(0.02, -0.03, 0.01),
        UnitQuaternion::from_euler_angles(0.05, -0.04, 0.08).to_rotation_matrix(),
    );
    CartesianTarget {
        pose: d * pose,
        twist: Vector6::new(0.1, 0.0, -0.05, 0.0, 0.2, 0.1),
        acceleration: Vector6::new(0.5, -0.2, 0.1, 0.3, 0.0, -0.4),
    }
}

#[test]
fn jdot_qd_matches_finite_differences() {
    for name in ["puma560", "panda", "rx90"] {
        let robot = description::load(name).unwrap();
        let mut kin = robot.kinematics_data();
        for k in 0..5 {
            let (q, qd) = state(robot.dof(), k);
            robot.forward_kinematics(&q, &mut kin).unwrap();
            let analytic = jdot_qd(&robot, &kin, &qd);
            let h = 1e-6;
            let jac = |s: f64| {
                let qs: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * b).collect();
                let mut k2 = robot.kinematics_data();
                robot.jacobian(&qs, &mut k2, Frame::World).unwrap().clone()
            };
            let jd = (jac(h) - jac(-h)) / (2.0 * h);
            let numeric = jd * DVector::from_column_slice(&qd);
            let err = (Vector6::from_iterator(numeric.iter().copied()) - analytic).amax();
            assert!(err < 1e-7 * (1.0 + analytic.amax()), "{name}: Jdot qd error {err}");
        }
    }
}

#[test]
fn law_equals_its_joint_form_and_the_operational_space_structure() {
    let robot = description::load("puma560").unwrap();
    let gains = CartesianGains::critically_damped(20.0, 15.0).unwrap();
    let mut osc = OperationalSpaceController::new(&robot, gains, DynamicsOptions::default());
    let mut worst = 0.0f64;
    for k in 0..20 {
        let (q, qd) = state(6, k);
        let pose = robot.tool_pose(&q).unwrap();
        let target = target_near(&pose);
        let tau = osc.torque(&robot, &q, &qd, &target).unwrap().clone();
        let f1 = *osc.command();
        // Independent evaluation: M, H, J from kinesight-robot, nalgebra's LU.
        let mut kin = robot.kinematics_data();
        let mut data = robot.dynamics_data();
        let j = DMatrix::from_iterator(
            6,
            6,
            robot.jacobian(&q, &mut kin, Frame::World).unwrap().iter().copied(),
        );
        let jdqd = jdot_qd(&robot, &kin, &qd);
        let h = robot.bias_torques(&q, &qd, DynamicsOptions::default(), &mut data).unwrap().clone();
        let m = robot.inertia_matrix(&q, DynamicsOptions::default(), &mut data).unwrap().clone();
        let rhs = DVector::from_iterator(6, (f1 - jdqd).iter().copied());
        let y = j.clone().lu().solve(&rhs).unwrap();
        let reference = &m * y + &h;
        let scale = 1.0 + reference.amax();
        let err = (&tau - &reference).amax() / scale;
        worst = worst.max(err);
        assert!(err < 1e-9, "joint form differs by {err}");
        // Fig. 5.6: tau = J^T (M_x F' + mu), M_x = (J M^-1 J^T)^-1 from the robot crate.
        let lambda =
            robot.operational_space_inertia(&q, &mut kin, &mut data, Frame::World).unwrap();
        assert!((lambda - lambda.transpose()).amax() < 1e-9 * lambda.amax(), "M_x symmetric");
        let eig = lambda.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "M_x positive definite: {eig}");
        let (mx, mu) = osc.task_mut().operational_space_model().unwrap();
        assert!((mx - lambda).amax() < 1e-8 * lambda.amax());
        let jinv_t = j.transpose().lu().solve(&h).unwrap();
        let mu_ref = Vector6::from_iterator(jinv_t.iter().copied()) - lambda * jdqd;
        assert!((mu - mu_ref).amax() < 1e-8 * (1.0 + mu_ref.amax()));
        let f = lambda * f1 + mu;
        let tau_fig = j.transpose() * DVector::from_iterator(6, f.iter().copied());
        assert!((&tau - tau_fig).amax() / scale < 1e-8);
    }
    println!("largest relative difference law / M J^-1 (F' - Jdot qd) + H: {worst:.2e}");
}

/// Exact model, continuous-time control (the law at every RK4 stage): each translation error
/// follows `e(t) = (e0 + (edot0 + w e0) t) e^(-w t)` (section B.3's critically damped solution).
#[test]
fn closed_loop_follows_the_critically_damped_solution() {
    let robot = description::load("puma560").unwrap();
    let omega = 12.0;
    let gains = CartesianGains::critically_damped(omega, omega).unwrap();
    let mut osc = OperationalSpaceController::new(&robot, gains, DynamicsOptions::default());
    let mut sim = common::Rk4::new(&robot, DynamicsOptions::default());
    let mut q = DVector::from_column_slice(&[0.1, -0.6, 0.4, 0.2, 0.7, -0.3]);
    let mut qd = DVector::zeros(6);
    let start = robot.tool_pose(q.as_slice()).unwrap();
    let target = CartesianTarget::at_rest(Pose::from_parts(
        Translation3::from(start.translation.vector + nalgebra::Vector3::new(0.03, -0.02, 0.04)),
        start.rotation,
    ));
    let e0 = pose_error(&target.pose, &start);
    let h = 1e-3;
    let mut worst = 0.0f64;
    for step in 1..=500 {
        sim.step(&robot, &mut q, &mut qd, h, |q, qd| {
            osc.torque(&robot, q.as_slice(), qd.as_slice(), &target).unwrap().clone()
        });
        let t = step as f64 * h;
        let e = pose_error(&target.pose, &robot.tool_pose(q.as_slice()).unwrap());
        for i in 0..3 {
            let analytic = e0[i] * (1.0 + omega * t) * (-omega * t).exp();
            worst = worst.max((e[i] - analytic).abs());
        }
    }
    println!("largest deviation from the analytic error: {worst:.2e} m");
    assert!(worst < 1e-7, "{worst}");
}

/// Redundant (Panda, 7 dof): the law achieves the commanded task acceleration
/// `J qdd + Jdot qd = F'` exactly (minimum-norm joint acceleration). Singular (Puma, q5 = 0):
/// the pseudo-inverse keeps the torque finite.
#[test]
fn redundant_and_singular_arms() {
    let panda = description::load("panda").unwrap();
    let gains = CartesianGains::critically_damped(10.0, 10.0).unwrap();
    let mut osc = OperationalSpaceController::new(&panda, gains, DynamicsOptions::default());
    let mut data = panda.dynamics_data();
    for k in 0..5 {
        let (q, qd) = state(7, k);
        let target = target_near(&panda.tool_pose(&q).unwrap());
        let tau = osc.torque(&panda, &q, &qd, &target).unwrap().clone();
        assert!(osc.task().used_pseudo_inverse());
        let qdd = panda
            .forward_dynamics(&q, &qd, tau.as_slice(), None, DynamicsOptions::default(), &mut data)
            .unwrap()
            .clone();
        let j = &osc.task().kinematics.jacobian;
        let xdd = j * qdd + osc.task().jdot_qd();
        let err = (xdd - osc.command()).amax();
        assert!(err < 1e-8 * (1.0 + osc.command().amax()), "task acceleration error {err}");
    }
    let puma = description::load("puma560").unwrap();
    let mut osc = OperationalSpaceController::new(&puma, gains, DynamicsOptions::default());
    let q = [0.2, -0.5, 0.3, 0.4, 0.0, 0.1];
    let target = target_near(&puma.tool_pose(&q).unwrap());
    let tau = osc.torque(&puma, &q, &[0.0; 6], &target).unwrap();
    assert!(tau.iter().all(|t| t.is_finite()));
    assert!(osc.task().used_pseudo_inverse(), "the wrist singularity takes the J^+ path");
}

#[test]
fn bad_inputs_are_errors() {
    let robot = description::load("puma560").unwrap();
    let gains = CartesianGains::critically_damped(10.0, 10.0).unwrap();
    let mut osc = OperationalSpaceController::new(&robot, gains, DynamicsOptions::default());
    let target = CartesianTarget::at_rest(Pose::identity());
    assert!(osc.torque(&robot, &[0.0; 5], &[0.0; 6], &target).is_err());
    assert!(osc.torque(&robot, &[f64::NAN; 6], &[0.0; 6], &target).is_err());
    assert!(CartesianGains::critically_damped(-1.0, 1.0).is_err());
}
