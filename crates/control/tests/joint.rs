//! Joint-space control (section 5.2.3): computed torque with an exact model follows the analytic
//! critically damped error; with a mass mismatch it settles at the steady-state error [5.14] of
//! the digest's case (0.0109 m); an integral term removes it; PD + gravity; the law equals
//! `M^ tau' + H^` formed another way; no allocation per control step; errors name the input.
//!
//! The closed loops are integrated here with RK4 at 1 ms, the control law evaluated at every
//! stage (continuous-time control, as [5.11] assumes), so the simulated error can be compared
//! with the closed form to ~1e-9 rather than to the O(h) of a zero-order hold.

use kinesight_control::joint::{
    ComputedTorque, JointController, JointError, JointGains, JointReference, PdGravity,
    TrackingStats, VelocityTracker,
};
use kinesight_robot::{DynamicsOptions, JointType, LinkInertia, MdhParameters, Robot, description};
use kinesight_testkit::allocations;

/// The digest's vertical prismatic joint (B.3): a mass `m` lifted along z_0 = -g direction.
fn lift(mass: f64) -> Robot {
    let mut robot =
        Robot::from_mdh("lift", &[(JointType::Prismatic, MdhParameters::new(0.0, 0.0, 0.0, 0.0))]);
    robot.joints_mut()[0].inertia = LinkInertia { m: mass, ..LinkInertia::default() };
    robot
}

type Reference = dyn Fn(f64) -> (Vec<f64>, Vec<f64>, Vec<f64>);

/// Integrates `plant` under `controller` (evaluated at every RK4 stage) from `(q, qd)` for
/// `steps` steps of `h`; calls `observe(t, q, qd)` after each step.
#[allow(clippy::too_many_arguments)]
fn simulate(
    plant: &Robot,
    options: DynamicsOptions,
    controller: &mut dyn JointController,
    reference: &Reference,
    q: &mut [f64],
    qd: &mut [f64],
    h: f64,
    steps: usize,
    mut observe: impl FnMut(f64, &[f64], &[f64]),
) {
    let n = plant.dof();
    let mut data = plant.dynamics_data();
    let mut derivative = |t: f64, q: &[f64], qd: &[f64], dt: f64| -> Vec<f64> {
        let (rq, rqd, rqdd) = reference(t);
        let r = JointReference { q: &rq, qd: &rqd, qdd: &rqdd };
        let tau = controller.torque(q, qd, &r, dt).unwrap().to_vec();
        plant.forward_dynamics(q, qd, &tau, None, options, &mut data).unwrap().as_slice().to_vec()
    };
    for k in 0..steps {
        let t = k as f64 * h;
        let add = |x: &[f64], d: &[f64], c: f64| -> Vec<f64> {
            x.iter().zip(d).map(|(a, b)| a + c * b).collect()
        };
        // The integral term (if any) advances once per step: dt only at the first stage.
        let a1 = derivative(t, q, qd, h);
        let (q2, v2) = (add(q, qd, h / 2.0), add(qd, &a1, h / 2.0));
        let a2 = derivative(t + h / 2.0, &q2, &v2, 0.0);
        let (q3, v3) = (add(q, &v2, h / 2.0), add(qd, &a2, h / 2.0));
        let a3 = derivative(t + h / 2.0, &q3, &v3, 0.0);
        let (q4, v4) = (add(q, &v3, h), add(qd, &a3, h));
        let a4 = derivative(t + h, &q4, &v4, 0.0);
        for i in 0..n {
            q[i] += h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        observe(t + h, q, qd);
    }
}

fn smooth_reference(n: usize) -> Box<Reference> {
    // q_d(t) = q0 + a sin(w t + phi), per joint: C^infinity, as computed torque needs.
    Box::new(move |t: f64| {
        let mut out = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (a, w, phi, q0) = (0.3, 1.0 + 0.3 * i as f64, 0.5 * i as f64, 0.1 * i as f64);
            out.0[i] = q0 + a * (w * t + phi).sin();
            out.1[i] = a * w * (w * t + phi).cos();
            out.2[i] = -a * w * w * (w * t + phi).sin();
        }
        out
    })
}

#[test]
fn computed_torque_with_an_exact_model_follows_the_critically_damped_error() {
    // Puma 560 with friction and rotor inertia in both the plant and the (exact) model.
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let omega = 10.0;
    let mut ct =
        ComputedTorque::new(robot.clone(), options, JointGains::critically_damped(6, omega))
            .unwrap();
    let reference = smooth_reference(6);
    let (r0, rd0, _) = reference(0.0);
    // Initial errors e0 and de0 per joint; joint 0 is the digest's case (e0 = 0.1, de0 = 0).
    let e0 = [0.1, -0.05, 0.08, 0.2, -0.1, 0.05];
    let de0 = [0.0, 0.3, -0.2, 0.0, 0.5, -0.4];
    let mut q: Vec<f64> = (0..6).map(|i| r0[i] - e0[i]).collect();
    let mut qd: Vec<f64> = (0..6).map(|i| rd0[i] - de0[i]).collect();
    let mut worst = 0.0f64;
    let mut at_0_1 = f64::NAN;
    simulate(&robot, options, &mut ct, &*reference, &mut q, &mut qd, 1e-3, 1000, |t, q, _| {
        let (r, _, _) = reference(t);
        for i in 0..6 {
            // e(t) = (e0 + (de0 + w e0) t) exp(-w t) ([5.11] with Kp = w^2, Kv = 2w).
            let analytic = (e0[i] + (de0[i] + omega * e0[i]) * t) * (-omega * t).exp();
            worst = worst.max((r[i] - q[i] - analytic).abs());
        }
        if (t - 0.1).abs() < 1e-9 {
            at_0_1 = r[0] - q[0];
        }
    });
    println!("exact model: max |e - e_analytic| over 1 s = {worst:.2e}, e0(0.1) = {at_0_1:.7}");
    assert!((at_0_1 - 0.0735759).abs() < 1e-6, "e(0.1) = {at_0_1}, digest 0.0735759");
    assert!(worst < 1e-7, "simulated error departs from the closed form by {worst:.2e}");
}

#[test]
fn computed_torque_with_a_mass_mismatch_settles_at_the_digest_error() {
    // Digest B.3: vertical prismatic joint, m = 2 kg, m^ = 1.8 kg, g = 9.81, Kp = 100
    // (Kv = 20, critically damped): e_ss = (m - m^) g / (m^ Kp) = 0.0109 m.
    let plant = lift(2.0);
    let options = DynamicsOptions::rigid_body();
    let mut ct =
        ComputedTorque::new(lift(1.8), options, JointGains::critically_damped(1, 10.0)).unwrap();
    let hold = |_t: f64| (vec![0.5], vec![0.0], vec![0.0]);
    let (mut q, mut qd) = (vec![0.5], vec![0.0]);
    simulate(&plant, options, &mut ct, &hold, &mut q, &mut qd, 1e-3, 3000, |_, _, _| {});
    let e = 0.5 - q[0];
    let expected = 0.2 * 9.81 / (1.8 * 100.0);
    println!("mismatch: e_ss = {e:.6} m (digest 0.0109, [5.14] {expected:.6})");
    assert!((e - 0.0109).abs() <= 0.02 * 0.0109, "e_ss = {e}");
    assert!((e - expected).abs() < 1e-6, "e_ss = {e}, [5.14] gives {expected}");
    assert!(qd[0].abs() < 1e-6, "not settled: qd = {}", qd[0]);

    // The integral term removes it: triple pole at -10 rad/s.
    let mut pid =
        ComputedTorque::new(lift(1.8), options, JointGains::triple_pole(1, 10.0)).unwrap();
    let (mut q, mut qd) = (vec![0.5], vec![0.0]);
    simulate(&plant, options, &mut pid, &hold, &mut q, &mut qd, 1e-3, 5000, |_, _, _| {});
    println!("with the integral term: e(5 s) = {:.2e} m", 0.5 - q[0]);
    assert!((0.5 - q[0]).abs() < 1e-6, "integral term left e = {}", 0.5 - q[0]);
    // ... and the integral then holds exactly the missing gravity: M^ Ki int(e) = (m - m^) g.
    let held = 1.8 * 1000.0 * pid.integral()[0];
    assert!((held - 0.2 * 9.81).abs() < 1e-4, "integral holds {held} N");
}

#[test]
fn pd_plus_gravity_settles_with_the_gravity_error_over_kp() {
    let plant = lift(2.0);
    let options = DynamicsOptions::rigid_body();
    let gains = JointGains::new(&[400.0], &[60.0], &[0.0]);
    let hold = |_t: f64| (vec![0.2], vec![0.0], vec![0.0]);
    for (estimate, expected) in [(2.0, 0.0), (1.8, 0.2 * 9.81 / 400.0)] {
        let mut pd = PdGravity::new(lift(estimate), gains.clone()).unwrap();
        let (mut q, mut qd) = (vec![0.0], vec![0.0]);
        simulate(&plant, options, &mut pd, &hold, &mut q, &mut qd, 1e-3, 4000, |_, _, _| {});
        let e = 0.2 - q[0];
        println!("PD + gravity, m^ = {estimate}: e_ss = {e:.3e} (Kp^-1 (G - G^) = {expected:.3e})");
        assert!((e - expected).abs() < 1e-8, "m^ = {estimate}: e = {e}, expected {expected}");
    }
    // On the Puma (exact gravity, no friction) the arm reaches a set point from rest.
    let robot = description::load("puma560").unwrap();
    let q_target = [0.3, -0.6, 0.4, 0.2, 0.5, -0.3];
    let gains = PdGravity::gains_for(&robot, &q_target, 15.0).unwrap();
    let mut pd = PdGravity::new(robot.clone(), gains).unwrap();
    let options = DynamicsOptions { friction: false, ..DynamicsOptions::default() };
    let target = move |_t: f64| (q_target.to_vec(), vec![0.0; 6], vec![0.0; 6]);
    let (mut q, mut qd) = (vec![0.0; 6], vec![0.0; 6]);
    simulate(&robot, options, &mut pd, &target, &mut q, &mut qd, 1e-3, 4000, |_, _, _| {});
    let e = q.iter().zip(&q_target).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("PD + gravity on the Puma: |e| after 4 s = {e:.2e} rad");
    assert!(e < 1e-6, "|e| = {e}");
}

#[test]
fn computed_torque_is_the_estimated_inertia_times_the_command_plus_the_bias() {
    // [5.12] formed independently: A^(q) tau' (CRBA) + C^ qd + G^ + tau^_f (Newton-Euler at
    // zero acceleration), on a model whose parameters differ from any plant's.
    let mut estimate = description::load("rx90").unwrap();
    estimate.joints_mut()[2].inertia.m *= 1.3;
    let options = DynamicsOptions::default();
    let gains = JointGains::new(
        &[100.0, 120.0, 90.0, 60.0, 50.0, 40.0],
        &[20.0, 22.0, 19.0, 15.0, 14.0, 13.0],
        &[5.0, 0.0, 3.0, 0.0, 1.0, 0.0],
    );
    let mut ct = ComputedTorque::new(estimate.clone(), options, gains.clone()).unwrap();
    let q = [0.1, -0.4, 0.9, 0.3, -0.7, 0.2];
    let qd = [0.3, -0.2, 0.5, -0.1, 0.4, 0.6];
    let r = JointReference {
        q: &[0.2, -0.3, 1.0, 0.1, -0.5, 0.0],
        qd: &[0.1, 0.0, 0.2, 0.3, -0.2, 0.1],
        qdd: &[1.0, -2.0, 0.5, 0.0, 3.0, -1.0],
    };
    let dt = 1e-3;
    let tau = ct.torque(&q, &qd, &r, dt).unwrap().to_vec();
    let mut data = estimate.dynamics_data();
    let a = estimate.inertia_matrix(&q, options, &mut data).unwrap().clone();
    let h = estimate.bias_torques(&q, &qd, options, &mut data).unwrap().clone();
    for i in 0..6 {
        let mut expected = h[i];
        for j in 0..6 {
            let e = r.q[j] - q[j];
            let v =
                r.qdd[j] + gains.kv[j] * (r.qd[j] - qd[j]) + gains.kp[j] * e + gains.ki[j] * e * dt;
            expected += a[(i, j)] * v;
        }
        assert!((tau[i] - expected).abs() < 1e-9 * (1.0 + expected.abs()), "joint {i}");
    }
}

#[test]
fn velocity_tracker_integrates_the_command_and_keeps_statistics() {
    // A unit-mass free joint (no gravity) under computed torque: a constant velocity command
    // from rest is reached with the critically damped transient, and q follows the reference.
    let mut plant = lift(1.0);
    plant.gravity = nalgebra::Vector3::zeros();
    let options = DynamicsOptions::rigid_body();
    let omega = 20.0;
    let mut ct =
        ComputedTorque::new(plant.clone(), options, JointGains::critically_damped(1, omega))
            .unwrap();
    let mut tracker = VelocityTracker::new(1);
    tracker.set_command(&[0.5]).unwrap();
    let (mut q, mut qd) = (0.0, 0.0);
    let h = 1e-4;
    let mut data = plant.dynamics_data();
    let mut errors = Vec::new();
    for _ in 0..10000 {
        // Semi-implicit Euler with the torque held over the step.
        let tau = tracker.torque(&mut ct, &[q], &[qd], h).unwrap()[0];
        errors.push(0.5 - qd);
        let qdd = plant.forward_dynamics(&[q], &[qd], &[tau], None, options, &mut data).unwrap()[0];
        qd += h * qdd;
        q += h * qd;
    }
    let stats = tracker.stats();
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    println!(
        "velocity tracking: last {:.2e}, max {:.3}, rms {:.4} rad/s; q(1 s) = {q:.5}",
        stats.last,
        stats.max,
        stats.rms()
    );
    assert_eq!(stats.count, 10000);
    assert!((stats.max - 0.5).abs() < 1e-12, "max {} (the step itself)", stats.max);
    assert!((stats.rms() - rms).abs() < 1e-12);
    assert!(stats.last < 1e-6, "last {}", stats.last);
    // Position error (q_ref - q) decays like the critically damped response to the velocity
    // step: e(t) = de0 t exp(-w t) with de0 = 0.5, so q(1) = 0.5 - 0.5 exp(-20) to O(h).
    assert!((q - 0.5).abs() < 1e-4, "q(1) = {q}");
    assert!((tracker.position_reference()[0] - 0.5).abs() < 1e-12);
}

#[test]
fn tracking_stats_last_max_rms() {
    let mut s = TrackingStats::default();
    assert_eq!(s.rms(), 0.0);
    for v in [3.0, 4.0, 0.0] {
        s.record(v);
    }
    assert_eq!((s.last, s.max, s.count), (0.0, 4.0, 3));
    assert!((s.rms() - (25.0f64 / 3.0).sqrt()).abs() < 1e-15);
}

#[test]
fn gains_place_the_poles() {
    // Critically damped: s^2 + Kv s + Kp has the double root -w; triple pole: (s + w)^3.
    let w = 7.0;
    let g = JointGains::critically_damped(3, w);
    for i in 0..3 {
        let p = |s: f64| s * s + g.kv[i] * s + g.kp[i];
        let dp = |s: f64| 2.0 * s + g.kv[i];
        assert!(p(-w).abs() < 1e-12 && dp(-w).abs() < 1e-12);
    }
    let g = JointGains::triple_pole(2, w);
    let p = |s: f64| s.powi(3) + g.kv[0] * s * s + g.kp[0] * s + g.ki[0];
    let d2 = |s: f64| 6.0 * s + 2.0 * g.kv[0];
    assert!(p(-w).abs() < 1e-9 && d2(-w).abs() < 1e-12);
}

#[test]
fn control_steps_do_not_allocate() {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let mut ct =
        ComputedTorque::new(robot.clone(), options, JointGains::triple_pole(6, 10.0)).unwrap();
    let gains = PdGravity::gains_for(&robot, &[0.0; 6], 10.0).unwrap();
    let mut pd = PdGravity::new(robot.clone(), gains).unwrap().with_friction_compensation(true);
    let mut tracker = VelocityTracker::new(6);
    tracker.set_command(&[0.1, -0.2, 0.3, 0.1, 0.0, -0.1]).unwrap();
    let q = [0.1, -0.4, 0.9, 0.3, -0.7, 0.2];
    let qd = [0.3, -0.2, 0.5, -0.1, 0.4, 0.6];
    let r = JointReference { q: &[0.2; 6], qd: &[0.1; 6], qdd: &[1.0; 6] };
    let (count, sum) = allocations(|| {
        let mut sum = 0.0;
        for _ in 0..10 {
            sum += ct.torque(&q, &qd, &r, 1e-3).unwrap()[0];
            sum += pd.torque(&q, &qd, &r, 1e-3).unwrap()[0];
            sum += tracker.torque(&mut ct, &q, &qd, 1e-3).unwrap()[0];
            sum += tracker.torque(&mut pd, &q, &qd, 1e-3).unwrap()[0];
        }
        sum
    });
    assert!(sum.is_finite());
    assert_eq!(count, 0, "control steps allocated {count} times");
}

#[test]
fn bad_inputs_are_errors_that_name_them() {
    let robot = description::load("puma560").unwrap();
    let options = DynamicsOptions::default();
    let mut bad = JointGains::critically_damped(6, 10.0);
    bad.kv[3] = -1.0;
    let e = ComputedTorque::new(robot.clone(), options, bad).unwrap_err();
    assert!(matches!(e, JointError::BadGain { what: "kv", index: 3, .. }), "{e}");
    let e = ComputedTorque::new(robot.clone(), options, JointGains::critically_damped(5, 1.0))
        .unwrap_err();
    assert!(matches!(e, JointError::Length { what: "kp", expected: 6, got: 5 }), "{e}");

    let mut ct =
        ComputedTorque::new(robot.clone(), options, JointGains::critically_damped(6, 10.0))
            .unwrap();
    let ok = [0.0; 6];
    let r = JointReference { q: &ok, qd: &ok, qdd: &ok };
    let e = ct.torque(&[0.0; 5], &ok, &r, 1e-3).unwrap_err();
    assert!(e.to_string().contains("q: expected 6 values, got 5"), "{e}");
    let nan = [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0];
    let r_bad = JointReference { q: &ok, qd: &nan, qdd: &ok };
    let e = ct.torque(&ok, &ok, &r_bad, 1e-3).unwrap_err();
    assert!(matches!(e, JointError::NonFinite { what: "reference.qd", index: 2 }), "{e}");
    let e = ct.torque(&ok, &ok, &r, -1.0).unwrap_err();
    assert!(matches!(e, JointError::BadPeriod(_)), "{e}");
    let mut tracker = VelocityTracker::new(6);
    let e = tracker.set_command(&[0.0; 7]).unwrap_err();
    assert!(e.to_string().contains("velocity command"), "{e}");
}
