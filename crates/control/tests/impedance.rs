//! Explicit impedance control: with an exact model the closed loop is [5.32] exactly, so the
//! residual `M_d Edd + D_d Edot + K_d E - F` stays at round-off along a run under an external
//! wrench (both the joint-space [5.35] and the corrected Cartesian form); the two forms agree.

use crate::common;

use kinesight_control::{
    CartesianTarget, ExplicitImpedance, ImpedanceForm, ImpedanceParameters, jdot_qd,
};
use kinesight_robot::{DynamicsOptions, description};
use kinesight_spatial::{Pose, Wrench};
use nalgebra::{DVector, Translation3, Vector6};

fn parameters() -> ImpedanceParameters {
    ImpedanceParameters::new(
        Vector6::new(2.0, 2.0, 2.0, 0.2, 0.2, 0.2),
        Vector6::new(80.0, 80.0, 80.0, 4.0, 4.0, 4.0),
        Vector6::new(800.0, 800.0, 800.0, 30.0, 30.0, 30.0),
    )
    .unwrap()
}

/// The wrench the robot exerts on the environment (world axes, tool origin) as the tool-frame
/// wrench `forward_dynamics` takes.
fn in_tool(pose: &Pose, w: &Wrench) -> Wrench {
    let r = pose.rotation;
    let f = r.inverse_transform_vector(&w.fixed_rows::<3>(0).into_owned());
    let m = r.inverse_transform_vector(&w.fixed_rows::<3>(3).into_owned());
    Wrench::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

#[test]
fn explicit_impedance_residual_stays_at_round_off() {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    for form in [ImpedanceForm::JointSpace, ImpedanceForm::Cartesian] {
        let mut ctl = ExplicitImpedance::new(&robot, parameters(), form, options).unwrap();
        let mut sim = common::Rk4::new(&robot, options);
        let mut q = DVector::from_column_slice(&[0.1, -0.6, 0.4, 0.2, 0.7, -0.3]);
        let mut qd = DVector::zeros(6);
        let start = robot.tool_pose(q.as_slice()).unwrap();
        let target = CartesianTarget {
            pose: Pose::from_parts(
                Translation3::from(
                    start.translation.vector + nalgebra::Vector3::new(0.02, 0.0, -0.01),
                ),
                start.rotation,
            ),
            twist: Vector6::zeros(),
            acceleration: Vector6::zeros(),
        };
        let mut kin = robot.kinematics_data();
        let mut worst = 0.0f64;
        let dt = 1e-3;
        for k in 0..800 {
            // An external push that changes over the run.
            let t = k as f64 * dt;
            let wrench = Wrench::new(5.0 * (3.0 * t).sin(), -3.0, 8.0, 0.2, 0.0, -0.1);
            let tau =
                ctl.torque(&robot, q.as_slice(), qd.as_slice(), &target, &wrench).unwrap().clone();
            let (e, e_dot) = (*ctl.error(), *ctl.error_rate());
            // The acceleration this torque gives, and the tool acceleration Xdd = J qdd + Jdot qd.
            let pose = *robot.forward_kinematics(q.as_slice(), &mut kin).unwrap();
            let tool_wrench = in_tool(&pose, &wrench);
            let qdd = sim.accel(&robot, &q, &qd, &tau, Some(&tool_wrench));
            robot.jacobian(q.as_slice(), &mut kin, kinesight_robot::Frame::World).unwrap();
            let xdd = &kin.jacobian * &qdd + jdot_qd(&robot, &kin, qd.as_slice());
            let e_ddot = target.acceleration - xdd;
            let r = parameters().residual(&e, &e_dot, &e_ddot, &wrench);
            worst = worst.max(r.amax());
            sim.step(&robot, &mut q, &mut qd, dt, |_, _| tau.clone());
        }
        // The orientation row uses the theta-u error, whose second derivative is the angular
        // acceleration only to first order: keep the bound on the translation rows strict.
        println!("{form:?}: largest |M_d Edd + D_d Edot + K_d E - F| = {worst:.3e}");
        assert!(worst < 1e-8, "{form:?}: residual {worst}");
    }
}

#[test]
fn joint_and_cartesian_forms_agree() {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let mut a =
        ExplicitImpedance::new(&robot, parameters(), ImpedanceForm::JointSpace, options).unwrap();
    let mut b =
        ExplicitImpedance::new(&robot, parameters(), ImpedanceForm::Cartesian, options).unwrap();
    for k in 0..10 {
        let q: Vec<f64> = (0..6).map(|i| 0.2 + 0.3 * ((i + k) as f64).sin()).collect();
        let qd: Vec<f64> = (0..6).map(|i| 0.5 * ((i * k) as f64).cos()).collect();
        let pose = robot.tool_pose(&q).unwrap();
        let target = CartesianTarget {
            pose: Pose::translation(0.01, -0.02, 0.0) * pose,
            twist: Vector6::new(0.1, 0.0, 0.0, 0.0, 0.1, 0.0),
            acceleration: Vector6::new(0.0, 0.3, 0.0, 0.1, 0.0, 0.0),
        };
        let w = Wrench::new(3.0, -1.0, 10.0, 0.1, 0.2, -0.3);
        let ta = a.torque(&robot, &q, &qd, &target, &w).unwrap().clone();
        let tb = b.torque(&robot, &q, &qd, &target, &w).unwrap().clone();
        assert!((&ta - &tb).amax() < 1e-8 * (1.0 + ta.amax()), "{ta} vs {tb}");
    }
    // M_d must be positive for the explicit laws.
    let bad = ImpedanceParameters::stiffness(Vector6::from_element(100.0)).unwrap();
    assert!(ExplicitImpedance::new(&robot, bad, ImpedanceForm::JointSpace, options).is_err());
}
