//! Every joint-space law through the one `JointController` call: on the vertical 2R with its
//! inertial parameters 30 % low (the estimate the model-based laws run on), each drives the arm
//! from rest at (0, 0.4) to the set point (0.5, -0.3), the torque held over 1 ms periods and
//! the truth integrated by RK4.

use kinesight_control::adaptive::AdaptiveComputedTorque;
use kinesight_control::joint::{
    ComputedTorque, JointController, JointGains, JointReference, PdGravity,
};
use kinesight_control::{
    AdaptiveJoint, DecentralizedPid, OnModel, SlidingGains, SlidingMode, Twisting,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, LinkInertia, Robot};
use nalgebra::DVector;

use crate::common;

const SET_POINT: [f64; 2] = [0.5, -0.3];

/// Runs `controller` for `seconds` and returns the final joints and |qd|_inf.
fn settle(
    controller: &mut dyn JointController,
    truth: &Robot,
    seconds: f64,
) -> (DVector<f64>, f64) {
    let mut sim = common::Rk4::new(truth, DynamicsOptions::default());
    let mut q = DVector::from_column_slice(&[0.0, 0.4]);
    let mut qd = DVector::zeros(2);
    let dt = 1e-3;
    let reference = JointReference { q: &SET_POINT, qd: &[0.0; 2], qdd: &[0.0; 2] };
    for _ in 0..(seconds / dt).round() as usize {
        let tau = DVector::from_column_slice(
            controller.torque(q.as_slice(), qd.as_slice(), &reference, dt).unwrap(),
        );
        sim.step(truth, &mut q, &mut qd, dt, |_, _| tau.clone());
    }
    let v = qd.amax();
    (q, v)
}

/// The steady-state error of a law without integral action whose gravity model is `low`:
/// at rest `kp e = W (G - G_hat)`, with `W = M_hat^-1` for computed torque [5.12] and `W = I`
/// for PD + gravity.
fn gravity_error(
    truth: &Robot,
    low: &Robot,
    q: &[f64],
    kp: f64,
    through_inertia: bool,
) -> DVector<f64> {
    let g = truth.gravity_torques(q, &mut truth.dynamics_data()).unwrap().clone();
    let g_hat = low.gravity_torques(q, &mut low.dynamics_data()).unwrap().clone();
    let mut w = (g - g_hat) / kp;
    if through_inertia {
        let mut data = low.dynamics_data();
        let m = low.inertia_matrix(q, DynamicsOptions::default(), &mut data).unwrap().clone();
        w = m.lu().solve(&w).unwrap();
    }
    w
}

fn estimate(truth: &Robot) -> Robot {
    let mut low = truth.clone();
    for joint in low.joints_mut() {
        joint.inertia = LinkInertia::from_array(&joint.inertia.to_array().map(|v| 0.7 * v));
    }
    low
}

#[test]
fn every_joint_law_reaches_a_set_point_through_the_one_call() {
    let truth = common::vertical_2r();
    let low = estimate(&truth);
    let options = DynamicsOptions::default();
    let layout = RegressorLayout { rotor_inertia: true, friction: false, offset: false };
    let adaptive = AdaptiveComputedTorque::new(
        &low,
        layout,
        &[100.0, 100.0],
        &[20.0, 20.0],
        &[5.0, 5.0],
        &vec![1.0; 2 * layout.per_joint()],
        1e-3,
    )
    .unwrap();
    let sliding =
        SlidingGains::from_bounds(&[5.0; 2], &[0.0; 2], &[0.0; 2], &[20.0; 2], 2.0, &[0.05; 2])
            .unwrap();
    // (law, seconds, the bound on |e| at the end: zero with integral action, adaptation or
    // twisting; the boundary layer phi / lambda for sliding mode; the gravity error for the
    // two laws without integral action, checked below against its closed form)
    let mut laws: Vec<(&str, Box<dyn JointController>, f64, f64)> = vec![
        (
            "computed torque",
            Box::new(
                ComputedTorque::new(low.clone(), options, JointGains::critically_damped(2, 20.0))
                    .unwrap(),
            ),
            3.0,
            f64::INFINITY,
        ),
        (
            "PD + gravity",
            Box::new(PdGravity::new(low.clone(), JointGains::critically_damped(2, 20.0)).unwrap()),
            3.0,
            f64::INFINITY,
        ),
        (
            "decentralized PID",
            Box::new(
                DecentralizedPid::new(&[400.0, 200.0], &[40.0, 20.0], &[800.0, 400.0]).unwrap(),
            ),
            6.0,
            1e-3,
        ),
        (
            "sliding mode",
            Box::new(OnModel::new(SlidingMode::new(&low, sliding, options).unwrap(), low.clone())),
            4.0,
            1.2e-2,
        ),
        (
            "twisting",
            Box::new(OnModel::new(
                Twisting::new(&low, &[5.0; 2], &[8.0; 2], 40.0, 120.0, options).unwrap(),
                low.clone(),
            )),
            6.0,
            1e-3,
        ),
        // checked below against the same law without adaptation
        ("adaptive computed torque", Box::new(AdaptiveJoint::new(adaptive)), 10.0, f64::INFINITY),
    ];
    for (name, law, seconds, tolerance) in &mut laws {
        assert_eq!(law.dof(), 2, "{name}");
        let (q, v) = settle(law.as_mut(), &truth, *seconds);
        let e = DVector::from_column_slice(&SET_POINT) - &q;
        println!(
            "{name}: e = {:.2e}, {:.2e} rad, |qd| = {v:.2e} rad/s after {seconds} s",
            e[0], e[1]
        );
        assert!(e.amax() < *tolerance && v < 1e-3, "{name}: e = {e:?}, |qd| = {v}");
        let predicted = match *name {
            "computed torque" => Some(gravity_error(&truth, &low, q.as_slice(), 400.0, true)),
            "PD + gravity" => Some(gravity_error(&truth, &low, q.as_slice(), 400.0, false)),
            _ => None,
        };
        if *name == "adaptive computed torque" {
            // the fixed 30 %-low model would stop at W (G - G_hat) / kp, kp = 100
            let fixed = gravity_error(&truth, &low, q.as_slice(), 100.0, true).amax();
            assert!(e.amax() < 0.1 * fixed, "{name}: |e| {} against {fixed} unadapted", e.amax());
        }
        if let Some(p) = predicted {
            assert!(p.amax() > 1e-3, "{name}: a visible steady-state error");
            assert!((&e - &p).amax() < 1e-3 * p.amax(), "{name}: e = {e:?}, predicted {p:?}");
        }
        // the one error type: a wrong length is an error naming the input, for every law
        let reference = JointReference { q: &SET_POINT, qd: &[0.0; 2], qdd: &[0.0; 2] };
        assert!(law.torque(&[0.0], &[0.0, 0.0], &reference, 1e-3).is_err(), "{name}");
        law.reset();
    }
}
