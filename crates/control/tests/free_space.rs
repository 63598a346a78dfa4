//! Free-space laws: decentralized PID against Routh's condition, sliding mode's reaching time
//! and decay, twisting, adaptive computed torque (Craig-Hsu-Sastry) and the actuator layer.

use crate::common;

use kinesight_control::joint::JointReference;
use kinesight_control::{
    Actuators, AdaptiveComputedTorque, DecentralizedPid, SlidingGains, SlidingMode, Twisting,
    routh_integral_limit, routh_stable, triple_pole_gains,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, JointDrive, JointType, LinkInertia, MdhParameters, Robot};
use nalgebra::{DMatrix, DVector, Vector3};

/// j qdd + f_v qd = tau under a PID at 10 kHz (zero-order hold, RK4 inside); returns the
/// largest |e| over the first and the last 3 s of a 30 s run after a 0.1 rad step.
fn pid_run(j: f64, fv: f64, kp: f64, kv: f64, ki: f64) -> (f64, f64) {
    let mut pid = DecentralizedPid::new(&[kp], &[kv], &[ki]).unwrap();
    let (mut q, mut v) = (0.0f64, 0.0f64);
    let dt = 1e-4;
    let (mut first, mut last) = (0.0f64, 0.0f64);
    let steps = 300_000;
    for k in 0..steps {
        let tau = pid.torque(&[0.1], &[0.0], &[q], &[v], dt).unwrap()[0];
        let f = |v: f64| (tau - fv * v) / j;
        let (a1, a2) = (f(v), f(v + 0.5 * dt * f(v)));
        let a3 = f(v + 0.5 * dt * a2);
        let a4 = f(v + dt * a3);
        q += dt / 6.0 * (v + 2.0 * (v + 0.5 * dt * a1) + 2.0 * (v + 0.5 * dt * a2) + (v + dt * a3));
        v += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        let e = (0.1 - q).abs();
        if k < 30_000 {
            first = first.max(e);
        }
        if k >= steps - 30_000 {
            last = last.max(e);
        }
        if !q.is_finite() || e > 1e6 {
            return (first, f64::INFINITY);
        }
    }
    (first, last)
}

/// Routh: `(f_v + K_V) K_P > j K_I`. j = 1, f_v = 0.5, K_P = 100, K_V = 10: K_I < 1050.
/// At 0.8 x the limit the simulated error dies out; at 1.25 x it grows.
#[test]
fn pid_stability_matches_routh() {
    let (j, fv, kp, kv) = (1.0, 0.5, 100.0, 10.0);
    let limit = routh_integral_limit(j, fv, kp, kv);
    assert!((limit - 1050.0).abs() < 1e-12);
    for (factor, stable) in [(0.8, true), (1.25, false)] {
        let ki = factor * limit;
        assert_eq!(routh_stable(j, fv, kp, kv, ki), stable);
        let (first, last) = pid_run(j, fv, kp, kv, ki);
        println!("K_I = {ki}: max |e| first 3 s {first:.3e}, last 3 s {last:.3e}");
        if stable {
            assert!(last < 1e-3 * first, "predicted stable: {first} -> {last}");
        } else {
            assert!(last > 10.0 * first, "predicted unstable: {first} -> {last}");
        }
    }
    // Triple pole at -omega: j s^3 + (f_v + K_V) s^2 + K_P s + K_I = j (s + omega)^3.
    let (kp, kv, ki) = triple_pole_gains(0.5, 0.2, 30.0).unwrap();
    assert!((0.2 + kv - 3.0 * 0.5 * 30.0).abs() < 1e-12);
    assert!((kp - 3.0 * 0.5 * 900.0).abs() < 1e-9 && (ki - 0.5 * 27000.0).abs() < 1e-9);
    assert!(routh_stable(0.5, 0.2, kp, kv, ki));
}

/// Anti-windup: a saturated step with a large integral gain overshoots far less with
/// conditional integration than with the plain integrator.
#[test]
fn pid_anti_windup_limits_overshoot() {
    let run = |anti_windup: bool| {
        let mut pid = DecentralizedPid::new(&[400.0], &[40.0], &[2000.0])
            .unwrap()
            .with_torque_limits(&[20.0])
            .unwrap();
        pid.anti_windup = anti_windup;
        let (mut q, mut v, dt) = (0.0f64, 0.0f64, 1e-4);
        let mut peak = 0.0f64;
        for _ in 0..50_000 {
            let tau = pid.torque(&[1.0], &[0.0], &[q], &[v], dt).unwrap()[0];
            assert!(tau.abs() <= 20.0);
            v += dt * tau;
            q += dt * v;
            peak = peak.max(q);
        }
        (peak - 1.0, q)
    };
    let (with, q_with) = run(true);
    let (without, _) = run(false);
    println!("overshoot with anti-windup {with:.4} rad, without {without:.4} rad");
    assert!(with < 0.5 * without, "{with} vs {without}");
    assert!((q_with - 1.0).abs() < 1e-3);
}

/// One link in a vertical plane: m = 1 kg, MX = 0.5, ZZ = 1/3, Ia = 0.01.
fn pendulum(mx: f64) -> Robot {
    let mut robot =
        Robot::from_mdh("link", &[(JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0))]);
    robot.gravity = Vector3::new(0.0, -9.81, 0.0);
    let j = &mut robot.joints_mut()[0];
    j.inertia = LinkInertia { zz: 1.0 / 3.0, mx, m: 1.0, ..LinkInertia::default() };
    j.drive = JointDrive::khalil(0.01, 0.0, 0.0);
    robot
}

/// Sliding mode with a gravity model error (MX 0.5 estimated 0.3, M exact): |F| <= gamma =
/// 0.2 g / M. With kappa = gamma + eta the surface is reached within |s(0)| / eta, then e decays
/// like e^(-lambda t) to within the boundary layer.
#[test]
fn sliding_mode_reaches_the_surface_in_time() {
    let truth = pendulum(0.5);
    let estimate = pendulum(0.3);
    let m = 1.0 / 3.0 + 0.01;
    let gamma = 0.2 * 9.81 / m;
    let (lambda, eta, boundary) = (5.0, 2.0, 0.01);
    let gains =
        SlidingGains::from_bounds(&[lambda], &[0.0], &[0.0], &[gamma], eta, &[boundary]).unwrap();
    let mut smc = SlidingMode::new(&estimate, gains, DynamicsOptions::default()).unwrap();
    let mut sim = common::Rk4::new(&truth, DynamicsOptions::default());
    let mut q = DVector::from_element(1, 0.3);
    let mut qd = DVector::zeros(1);
    let q_d = [0.8];
    let s0 = lambda * (q_d[0] - q[0]);
    let bound = s0.abs() / eta;
    let dt = 1e-4;
    let mut reached = None;
    let mut e_reach = 0.0;
    let mut worst_decay = f64::NEG_INFINITY;
    for k in 1..=30_000 {
        let reference = JointReference { q: &q_d, qd: &[0.0], qdd: &[0.0] };
        let tau = smc.torque(&estimate, q.as_slice(), qd.as_slice(), &reference).unwrap().clone();
        sim.step(&truth, &mut q, &mut qd, dt, |_, _| tau.clone());
        let t = k as f64 * dt;
        let e = q_d[0] - q[0];
        let s = -qd[0] + lambda * e;
        match reached {
            None if s.abs() <= boundary => {
                reached = Some(t);
                e_reach = e;
            }
            Some(tr) => {
                let envelope = e_reach.abs() * (-lambda * (t - tr)).exp() + boundary / lambda;
                worst_decay = worst_decay.max(e.abs() - envelope);
            }
            None => {}
        }
    }
    let tr = reached.expect("the surface is reached");
    println!(
        "reached |s| <= {boundary} at {tr:.4} s (bound |s0|/eta = {bound:.4} s); worst excess over the e^(-lambda t) envelope {worst_decay:.2e}"
    );
    assert!(tr <= bound, "reaching time {tr} > {bound}");
    assert!(worst_decay <= 1e-6, "{worst_decay}");
    // Without the switching term the gravity error leaves a steady-state error.
    let no_switch =
        SlidingGains::from_bounds(&[lambda], &[0.0], &[0.0], &[0.0], 1e-9, &[boundary]).unwrap();
    let mut plain = SlidingMode::new(&estimate, no_switch, DynamicsOptions::default()).unwrap();
    let (mut q, mut qd) = (DVector::from_element(1, 0.3), DVector::zeros(1));
    for _ in 0..30_000 {
        let reference = JointReference { q: &q_d, qd: &[0.0], qdd: &[0.0] };
        let tau = plain.torque(&estimate, q.as_slice(), qd.as_slice(), &reference).unwrap().clone();
        sim.step(&truth, &mut q, &mut qd, dt, |_, _| tau.clone());
    }
    assert!((q_d[0] - q[0]).abs() > 0.05, "the model error shows without switching");
}

/// Twisting drives s and sdot to (about) zero under the same model error, with a continuous
/// torque (|u| <= 1 once settled).
#[test]
fn twisting_converges() {
    let truth = pendulum(0.5);
    let estimate = pendulum(0.3);
    let mut tw =
        Twisting::new(&estimate, &[5.0], &[8.0], 40.0, 120.0, DynamicsOptions::default()).unwrap();
    let mut sim = common::Rk4::new(&truth, DynamicsOptions::default());
    let mut q = DVector::from_element(1, 0.3);
    let mut qd = DVector::zeros(1);
    let q_d = [0.8];
    let dt = 1e-4;
    let mut late = 0.0f64;
    for k in 0..40_000 {
        let reference = JointReference { q: &q_d, qd: &[0.0], qdd: &[0.0] };
        let tau =
            tw.torque(&estimate, q.as_slice(), qd.as_slice(), &reference, dt).unwrap().clone();
        sim.step(&truth, &mut q, &mut qd, dt, |_, _| tau.clone());
        if k >= 30_000 {
            late = late.max(tw.surface()[0].abs());
            assert!(tw.control()[0].abs() <= 1.0 + 1e-9);
        }
    }
    println!("twisting: max |s| over the last second {late:.2e}, e = {:.2e}", q_d[0] - q[0]);
    assert!(late < 1e-3, "{late}");
    assert!((q_d[0] - q[0]).abs() < 1e-3);
}

/// Craig-Hsu-Sastry on the vertical 2R with every inertial parameter 40 % low: the adaptive
/// law tracks a sinusoid far better than the same computed torque without adaptation, and
/// M_hat stays positive definite.
#[test]
fn adaptive_computed_torque_reduces_tracking_error() {
    let truth = common::vertical_2r();
    let mut initial = truth.clone();
    for joint in initial.joints_mut() {
        let k = joint.inertia.to_array().map(|v| 0.6 * v);
        joint.inertia = LinkInertia::from_array(&k);
    }
    let layout = RegressorLayout { rotor_inertia: true, friction: false, offset: false };
    let run = |gain: f64| {
        let p = 2 * layout.per_joint();
        let mut ctl = AdaptiveComputedTorque::new(
            &initial,
            layout,
            &[100.0, 100.0],
            &[20.0, 20.0],
            &[5.0, 5.0],
            &vec![gain; p],
            1e-3,
        )
        .unwrap();
        let mut sim = common::Rk4::new(&truth, DynamicsOptions::default());
        let mut q = DVector::from_column_slice(&[0.0, 0.4]);
        let mut qd = DVector::from_column_slice(&[1.0, 0.0]);
        let mut qdd = DVector::zeros(2);
        let dt = 1e-3;
        let mut sum = 0.0;
        let mut count = 0;
        for k in 0..10_000 {
            let t = k as f64 * dt;
            let q_d = [0.5 * (2.0 * t).sin(), 0.4 * (1.5 * t).cos()];
            let qd_d = [(2.0 * t).cos(), -0.6 * (1.5 * t).sin()];
            let qdd_d = [-2.0 * (2.0 * t).sin(), -0.9 * (1.5 * t).cos()];
            let tau = ctl
                .torque(q.as_slice(), qd.as_slice(), qdd.as_slice(), &q_d, &qd_d, &qdd_d, dt)
                .unwrap()
                .clone();
            qdd = sim.accel(&truth, &q, &qd, &tau, None);
            sim.step(&truth, &mut q, &mut qd, dt, |_, _| tau.clone());
            if t >= 8.0 {
                sum += (q_d[0] - q[0]).powi(2) + (q_d[1] - q[1]).powi(2);
                count += 1;
            }
        }
        ((sum / count as f64).sqrt(), ctl.refused_updates())
    };
    let (fixed, _) = run(0.0);
    let (adaptive, refused) = run(1.0);
    println!(
        "RMS tracking error over 8-10 s: fixed model {fixed:.3e} rad, adaptive {adaptive:.3e} rad ({refused} refused updates)"
    );
    assert!(adaptive < 0.05 * fixed, "{adaptive} vs {fixed}");
    assert_eq!(refused, 0, "M_hat stayed positive definite without refusals");
}

/// The SPR condition psi < k_v is enforced.
#[test]
fn adaptive_refuses_a_non_spr_filter() {
    let robot = common::vertical_2r();
    let layout = RegressorLayout::default();
    let p = 2 * layout.per_joint();
    let bad = AdaptiveComputedTorque::new(
        &robot,
        layout,
        &[100.0; 2],
        &[20.0; 2],
        &[25.0; 2],
        &vec![1.0; p],
        1e-3,
    );
    assert!(bad.is_err());
}

/// The actuator layer: power balance `tau_m . qd_m = tau . qd` through a coupled transmission
/// (the [5.4] fix `C_m = N^-T tau`), the motor-side model [5.5], current saturation [5.8].
#[test]
fn actuator_layer() {
    let gear = DMatrix::from_row_slice(3, 3, &[-76.0, 0.0, 0.0, 5.0, 71.9, 0.0, -3.1, 8.2, 76.7]);
    let mut act =
        Actuators::coupled(gear.clone(), &[0.0; 3], &[0.0; 3], &[0.2; 3], &[5.0; 3]).unwrap();
    let qd = DVector::from_column_slice(&[0.3, -1.2, 0.7]);
    let qdd = DVector::from_column_slice(&[1.0, 2.0, -0.5]);
    let tau_m = DVector::from_column_slice(&[0.4, -0.1, 0.25]);
    let mut tau = DVector::zeros(3);
    act.joint_torque(&tau_m, &qd, &qdd, &mut tau);
    let mut qd_m = DVector::zeros(3);
    act.motor_velocity(&qd, &mut qd_m);
    let p_motor = tau_m.dot(&qd_m);
    let p_joint = tau.dot(&qd);
    assert!((p_motor - p_joint).abs() < 1e-12 * p_motor.abs().max(1.0), "{p_motor} vs {p_joint}");
    // With rotor inertia and friction: motor_torque inverts joint_torque, and equals M' qdd + H'.
    let mut act = Actuators::coupled(
        gear.clone(),
        &[2e-4, 3e-4, 1e-4],
        &[1e-3, 8e-4, 5e-4],
        &[0.2; 3],
        &[5.0; 3],
    )
    .unwrap();
    let m = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.1, 0.3, 1.5, 0.2, 0.1, 0.2, 0.8]);
    let h = DVector::from_column_slice(&[3.0, -1.0, 0.5]);
    let joint = &m * &qdd + &h;
    let mut motor = DVector::zeros(3);
    act.motor_torque(&joint, &qd, &qdd, &mut motor);
    let mut back = DVector::zeros(3);
    act.joint_torque(&motor, &qd, &qdd, &mut back);
    assert!((&back - &joint).amax() < 1e-10);
    let mut m_prime = DMatrix::zeros(3, 3);
    act.motor_side_inertia(&m, &mut m_prime);
    let n_inv_t = gear.clone().try_inverse().unwrap().transpose();
    let fm = DVector::from_column_slice(&[1e-3, 8e-4, 5e-4]);
    let h_prime = fm.component_mul(&(&gear * &qd)) + &n_inv_t * &h;
    assert!((&m_prime * &qdd + h_prime - &motor).amax() < 1e-12);
    // Saturation at 5 A (1 N m with K_c = 0.2).
    let mut want = DVector::from_column_slice(&[0.5, -3.0, 1.0]);
    let mut current = DVector::zeros(3);
    assert!(act.currents(&mut want, &mut current));
    assert_eq!(current.as_slice(), &[2.5, -5.0, 5.0]);
    assert_eq!(want.as_slice(), &[0.5, -1.0, 1.0]);
    assert!(Actuators::diagonal(&[0.0, 1.0], &[0.0; 2], &[0.0; 2], &[1.0; 2], &[1.0; 2]).is_err());
}
