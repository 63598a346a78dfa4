//! The robot plant: energy drift of the free plant for both integrators against derived bounds
//! (and their convergence orders), power balance with friction and torques, hard stops, torque
//! saturation, the payload as a point mass (J^T m g), computed-torque tracking through the
//! [`JointDriver`] trait, velocity commands with their tracking statistics, no allocation per step,
//! and errors that name the bad input.

use kinesight_control::joint::{
    ComputedTorque, FrictionVelocity, JointGains, JointReference, PdGravity,
};
use kinesight_robot::{DynamicsOptions, Frame, description};
use kinesight_sim::plant::{
    HardStops, Integrator, LimitContact, Payload, Plant, PlantConfig, PlantError,
};
use kinesight_sim::robot::{JointCommand, JointDriver, SimulatedRobot};
use kinesight_testkit::allocations;
use nalgebra::{DVector, Vector3};

/// A swing of the Puma 560 about its hanging rest configuration (q2 ~ -1.60, q3 ~ -1.52), free
/// (zero torque, no friction): 1.7 J of motion above the rest potential, no joint limit reached.
const Q0: [f64; 6] = [0.2, -1.40, -1.30, 0.3, 0.34, -0.3];
const QD0: [f64; 6] = [0.0, 0.3, -0.4, 0.1, -0.1, 0.2];

struct Drift {
    /// max_t |E(t) - E(0)| over the run.
    max: f64,
    /// The same over the first half.
    first_half: f64,
    /// max_t |qd^T Q(q)|: the largest rate of exchange between kinetic and potential energy.
    power: f64,
}

fn free_swing(integrator: Integrator, dt: f64, duration: f64) -> Drift {
    let robot = description::load("puma560").unwrap();
    let config = PlantConfig {
        dt,
        integrator,
        options: DynamicsOptions { friction: false, ..DynamicsOptions::default() },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(robot.clone(), config).unwrap();
    plant.set_state(&Q0, &QD0).unwrap();
    let e0 = plant.energy().unwrap().total();
    let mut data = robot.dynamics_data();
    let steps = (duration / dt).round() as usize;
    let mut drift = Drift { max: 0.0, first_half: 0.0, power: 0.0 };
    for k in 0..steps {
        plant.step(&[0.0; 6]).unwrap();
        let e = plant.energy().unwrap().total();
        drift.max = drift.max.max((e - e0).abs());
        if k < steps / 2 {
            drift.first_half = drift.max;
        }
        let state = plant.state();
        let g = robot.gravity_torques(state.q.as_slice(), &mut data).unwrap();
        drift.power = drift.power.max(g.dot(&state.qd).abs());
    }
    assert_eq!(plant.events().limit_hits, 0, "the free swing must not reach a joint limit");
    drift
}

#[test]
fn free_plant_energy_drift_semi_implicit_euler() {
    // Bound. Semi-implicit (symplectic) Euler conserves, up to O(h^2), the modified energy
    // H~ = H - (h/2) qd^T dH/dq (backward error analysis, Hairer-Lubich-Wanner IX.3), so
    // E(t) - E(0) = (h/2) [qd^T dH/dq](t) - (h/2) [qd^T dH/dq](0) + O(h^2): a bounded O(h)
    // oscillation, no secular drift. With |qd^T dH/dq| dominated by the gravity power
    // |qd^T Q(q)| (the kinetic part is second order in the small velocities of this swing),
    // |E(t) - E(0)| <= h max_t |qd^T Q(q)|.
    let h = 1e-3;
    let d = free_swing(Integrator::SemiImplicitEuler, h, 10.0);
    let bound = h * d.power;
    println!(
        "semi-implicit Euler, h = 1 ms, 10 s: drift {:.3e} J (first 5 s {:.3e}), bound h max|qd.Q| = {bound:.3e} J",
        d.max, d.first_half
    );
    assert!(d.max < bound, "energy drift {:.3e} J above the bound {bound:.3e} J", d.max);
    // No secular growth: the second 5 s add little to the first.
    assert!(d.max < 1.25 * d.first_half, "drift grows: {:.3e} then {:.3e}", d.first_half, d.max);
    // First order: halving the step halves the drift.
    let d2 = free_swing(Integrator::SemiImplicitEuler, 2.0 * h, 10.0);
    let ratio = d2.max / d.max;
    println!("semi-implicit Euler drift ratio (2h / h) = {ratio:.3}");
    assert!((1.7..2.3).contains(&ratio), "drift ratio {ratio}, expected ~2 (first order)");
}

#[test]
fn free_plant_energy_drift_rk4() {
    // Bound. RK4's local error is C h^5 with C ~ |E_motion| w^5 / 120 for a motion of
    // frequency w, so the drift over T is at most (T / h) C h^5 = T w^5 h^4 E_motion / 120.
    // This swing has w <= 10 rad/s (the wrist pendulum; the arm is slower) and E_motion = 1.7 J:
    // 10 * 1e5 * 1e-12 * 1.7 / 120 = 1.4e-8 J at h = 1 ms, plus round-off on E ~ 110 J,
    // 1e4 steps * 4 stages * 110 * 2.2e-16 ~ 1e-9 J. Bound: 2e-8 J.
    let d = free_swing(Integrator::Rk4, 1e-3, 10.0);
    println!("RK4, h = 1 ms, 10 s: drift {:.3e} J", d.max);
    assert!(d.max < 2e-8, "RK4 energy drift {:.3e} J", d.max);
    // At least fourth order (at steps large enough for truncation to dominate round-off):
    // doubling h multiplies the drift by 2^4 = 16 or more (this swing shows ~24).
    let (a, b) = (free_swing(Integrator::Rk4, 2e-3, 4.0), free_swing(Integrator::Rk4, 4e-3, 4.0));
    let ratio = b.max / a.max;
    println!("RK4 drift ratio (4 ms / 2 ms) = {ratio:.2}");
    assert!((14.0..40.0).contains(&ratio), "drift ratio {ratio}, expected >= 16 (fourth order)");
}

#[test]
fn power_balance_with_friction_and_torques() {
    // dE/dt = tau^T qd - tau_f(qd)^T qd: the energy change equals the work of the applied
    // torques minus the friction work (RK4, trapezoidal quadrature of the powers, O(h^2)).
    // With viscous friction only the balance holds to the quadrature error; with Coulomb
    // friction (implicit, split from the smooth step: first order) to O(h).
    let puma = description::load("puma560").unwrap();
    let mut viscous_only = puma.clone();
    for j in viscous_only.joints_mut() {
        j.drive.coulomb_positive = 0.0;
        j.drive.coulomb_negative = 0.0;
    }
    for (robot, tolerance) in [(viscous_only, 1e-4), (puma, 1e-3)] {
        let config = PlantConfig {
            integrator: Integrator::Rk4,
            hard_stops: HardStops { enabled: false, restitution: 0.0 },
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(robot.clone(), config).unwrap();
        plant.set_state(&Q0, &[0.5, 0.8, -0.6, 1.0, -1.0, 1.5]).unwrap();
        let tau = [5.0, -10.0, 3.0, 0.5, -0.2, 0.1];
        let power = |plant: &Plant| {
            let s = plant.state();
            let mut friction = [0.0; 6];
            robot.friction_torques(s.qd.as_slice(), &mut friction).unwrap();
            (0..6).map(|i| (tau[i] - friction[i]) * s.qd[i]).sum::<f64>()
        };
        let e0 = plant.energy().unwrap().total();
        let (mut work, mut p_prev) = (0.0, power(&plant));
        for _ in 0..500 {
            plant.step(&tau).unwrap();
            let p = power(&plant);
            work += 0.5 * (p + p_prev) * plant.dt();
            p_prev = p;
        }
        let de = plant.energy().unwrap().total() - e0;
        let relative = (de - work).abs() / work.abs();
        println!(
            "power balance over 0.5 s: dE = {de:.6} J, work = {work:.6} J, rel. {relative:.1e}"
        );
        assert!(de < -0.3, "friction must dissipate: dE = {de}");
        assert!(relative < tolerance, "dE {de} vs work {work}");
    }
}

#[test]
fn coulomb_friction_holds_a_joint_inside_its_band() {
    // Gravity off; torques inside every joint's Coulomb band leave the arm exactly at rest
    // (stiction); above the band on joint 1 it breaks away and keeps accelerating.
    let robot = description::load("puma560").unwrap();
    let band: Vec<f64> = robot
        .joints()
        .iter()
        .map(|j| j.drive.coulomb_positive.min(-j.drive.coulomb_negative))
        .collect();
    let config = PlantConfig {
        options: DynamicsOptions { gravity: false, ..DynamicsOptions::default() },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(robot.clone(), config).unwrap();
    plant.set_state(&Q0, &[0.0; 6]).unwrap();
    let inside: Vec<f64> =
        band.iter().enumerate().map(|(i, b)| 0.3 * b * (-1f64).powi(i as i32)).collect();
    plant.run(&inside, 1.0).unwrap();
    let s = plant.state();
    assert_eq!(s.qd.amax(), 0.0, "held joints moved: {:?}", s.qd.as_slice());
    assert_eq!(s.q.as_slice(), &Q0);
    let mut above = inside.clone();
    above[0] = robot.joints()[0].drive.coulomb_positive + 5.0;
    plant.run(&above, 0.2).unwrap();
    let v1 = plant.state().qd[0];
    plant.run(&above, 0.2).unwrap();
    println!(
        "Coulomb bands {band:.3?}; joint 1 above its band: qd = {v1:.4} then {:.4}",
        plant.state().qd[0]
    );
    assert!(v1 > 0.05 && plant.state().qd[0] > v1, "joint 1 must break away and accelerate");
}

#[test]
fn hard_stops_clamp_and_report() {
    // Joint 1 of the Puma (vertical axis, gravity off) driven into its upper limit (160 deg).
    let robot = description::load("puma560").unwrap();
    let upper = robot.joints()[0].limits.unwrap().upper;
    for restitution in [0.0, 0.5] {
        let config = PlantConfig {
            options: DynamicsOptions { gravity: false, friction: false, rotor_inertia: true },
            hard_stops: HardStops { enabled: true, restitution },
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(robot.clone(), config).unwrap();
        plant
            .set_state(&[upper - 0.05, 0.0, 0.0, 0.0, 0.0, 0.0], &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        let mut hit = None;
        for _ in 0..100 {
            let before = plant.state().qd[0];
            let s = plant.step(&[0.0; 6]).unwrap();
            if s.contact[0] == LimitContact::Upper {
                hit = Some((before, s.qd[0], s.q[0]));
                break;
            }
        }
        let (before, after, q) = hit.expect("the joint reaches its stop");
        println!("restitution {restitution}: qd {before:.4} -> {after:.4} at q = {q}");
        assert_eq!(q, upper);
        assert!((after + restitution * before).abs() < 0.02 * before.abs(), "qd after {after}");
        assert_eq!(plant.events().limit_hits, 1);
        assert!(plant.model().within_limits(plant.state().q.as_slice()));
    }
    // Pushed against the stop, the joint stays there: one hit, zero velocity.
    let config = PlantConfig {
        options: DynamicsOptions { gravity: false, friction: false, rotor_inertia: true },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(robot, config).unwrap();
    let mut contacts = 0;
    let mut last = LimitContact::Free;
    for _ in 0..3000 {
        let c = plant.step(&[50.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap().contact[0];
        if c != last && c != LimitContact::Free {
            contacts += 1;
        }
        last = c;
    }
    let s = plant.state();
    assert_eq!((s.q[0], s.qd[0], s.contact[0]), (upper, 0.0, LimitContact::Upper));
    assert_eq!(contacts, 1, "joint 1 must come to the stop once and stay");
}

#[test]
fn torque_saturation_clamps_the_applied_torques() {
    let robot = description::load("puma560").unwrap();
    let limits = vec![97.6, 186.4, 89.4, 24.2, 20.1, 21.3];
    let config = PlantConfig { torque_limits: Some(limits.clone()), ..PlantConfig::default() };
    let mut plant = Plant::new(robot.clone(), config).unwrap();
    // Moving joints (no velocity reversal within the step), so that the plant's implicit
    // Coulomb friction equals the model's sign(qd) friction.
    let q = [0.1, -0.5, 0.3, 0.0, 0.4, 0.0];
    let qd = [0.5, -0.4, 0.3, 0.6, -0.5, 0.4];
    plant.set_state(&q, &qd).unwrap();
    let asked = [500.0, -10.0, -300.0, 1.0, 0.0, 30.0];
    let s = plant.step(&asked).unwrap().clone();
    let applied = [97.6, -10.0, -89.4, 1.0, 0.0, 21.3];
    assert_eq!(s.tau.as_slice(), &applied);
    assert_eq!(s.saturated, vec![true, false, true, false, false, true]);
    assert_eq!(plant.events().saturated_steps, 1);
    // The acceleration is the direct dynamics at the saturated torques.
    let mut data = robot.dynamics_data();
    let qdd = robot
        .forward_dynamics(&q, &qd, &applied, None, DynamicsOptions::default(), &mut data)
        .unwrap();
    assert!((qdd - &s.qdd).amax() < 1e-9, "{:?} vs {:?}", qdd.as_slice(), s.qdd.as_slice());
}

#[test]
fn payload_point_mass_adds_j_transpose_m_g() {
    // A point mass m at the tool origin adds -J_v^T m g to the gravity torques, J_v the linear
    // rows of the tool Jacobian in the world frame: holding the arm with the bare gravity
    // torques plus that term leaves it at rest; without the payload term it falls.
    let robot = description::load("puma560").unwrap();
    let mass = 2.5;
    let payload = Payload::point_mass(mass, Vector3::zeros());
    let q = [0.3, -0.6, 0.4, 0.2, 0.5, -0.3];
    let mut data = robot.dynamics_data();
    let bare = robot.gravity_torques(&q, &mut data).unwrap().clone();
    let mut kinematics = robot.kinematics_data();
    let j = robot.jacobian(&q, &mut kinematics, Frame::World).unwrap();
    let weight = robot.gravity * mass;
    let extra = DVector::from_iterator(
        6,
        (0..6).map(|c| -(0..3).map(|r| j[(r, c)] * weight[r]).sum::<f64>()),
    );
    let hold = &bare + &extra;
    let config = PlantConfig {
        options: DynamicsOptions { friction: false, ..DynamicsOptions::default() },
        payload: Some(payload),
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(robot, config).unwrap();
    plant.set_state(&q, &[0.0; 6]).unwrap();
    let qdd = plant.step(hold.as_slice()).unwrap().qdd.amax();
    println!("payload {mass} kg: extra torques {:.3?}, |qdd| held = {qdd:.2e}", extra.as_slice());
    assert!(extra.amax() > 1.0);
    assert!(qdd < 1e-9, "held arm accelerates at {qdd}");
    plant.set_payload(None).unwrap();
    plant.set_state(&q, &[0.0; 6]).unwrap();
    let qdd = plant.step(hold.as_slice()).unwrap().qdd.amax();
    assert!(qdd > 0.1, "without the payload the same torques must accelerate the arm");
}

fn smooth(t: f64, i: usize) -> (f64, f64, f64) {
    let (a, w, phi) = (0.4, 0.8 + 0.2 * i as f64, 0.3 * i as f64);
    let c = Q0[i];
    (c + a * (w * t + phi).sin(), a * w * (w * t + phi).cos(), -a * w * w * (w * t + phi).sin())
}

#[test]
fn computed_torque_tracks_a_smooth_reference_below_1e4_rad() {
    // Puma 560 plant (friction, rotor inertia, gravity, semi-implicit Euler at 1 kHz) with an
    // exact computed-torque model, controller at 1 kHz with zero-order hold, w = 20 rad/s.
    let robot = description::load("puma560").unwrap();
    let mut sim =
        SimulatedRobot::with_computed_torque(robot, PlantConfig::default(), 20.0).unwrap();
    let (mut q, mut qd, mut qdd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
    for i in 0..6 {
        (q[i], qd[i], qdd[i]) = smooth(0.0, i);
    }
    sim.set_state(&q, &qd).unwrap();
    let mut worst = 0.0f64;
    for k in 0..5000 {
        let t = k as f64 * 1e-3;
        for i in 0..6 {
            (q[i], qd[i], qdd[i]) = smooth(t, i);
        }
        sim.command(JointCommand::Reference(JointReference { q: &q, qd: &qd, qdd: &qdd })).unwrap();
        sim.advance(1e-3).unwrap();
        let s = sim.state();
        for i in 0..6 {
            worst = worst.max((smooth(s.time, i).0 - s.q[i]).abs());
        }
    }
    let stats = sim.position_tracking();
    println!(
        "computed torque, 5 s smooth reference: max |e| = {worst:.2e} rad (controller-side max {:.2e}, rms {:.2e})",
        stats.max,
        stats.rms()
    );
    assert!(worst < 1e-4, "joint tracking error {worst:.2e} rad");
    assert_eq!(sim.plant().events().limit_hits, 0);
}

#[test]
fn velocity_commands_are_followed_through_the_dynamics() {
    // A servo-like velocity command, piecewise constant at 50 Hz, followed by computed torque
    // (w = 30 rad/s, friction estimate at the command velocity) on the Puma, first with an
    // exact model, then with a 1.5 kg payload the controller does not know.
    //
    // The command steps every 20 ms by at most |dv| = 0.2 * 2 * 0.02 * |(1, 0.7, ..., -0.5)|
    // = 0.0112 rad/s. After a velocity step the critically damped error is
    // dv (1 - w t) exp(-w t), down to 0.22 dv after 20 ms, so with an exact model the error
    // stays below dv / (1 - 0.22) = 1.3 dv.
    let step: f64 =
        0.2 * 2.0 * 0.02 * (0..6).map(|i| (1.0 - 0.3 * i as f64).powi(2)).sum::<f64>().sqrt();
    let robot = description::load("puma560").unwrap();
    let mut exact_max = 0.0;
    for payload in [0.0, 1.5] {
        let config = PlantConfig {
            payload: Some(Payload::point_mass(payload, Vector3::new(0.0, 0.0, 0.05))),
            ..PlantConfig::default()
        };
        let gains = JointGains::critically_damped(6, 30.0);
        let controller = ComputedTorque::new(robot.clone(), config.options, gains)
            .unwrap()
            .with_friction_velocity(FrictionVelocity::Reference);
        let plant = Plant::new(robot.clone(), config).unwrap();
        let mut sim = SimulatedRobot::new(plant, controller, 1).unwrap();
        sim.set_state(&Q0, &[0.0; 6]).unwrap();
        // 0.5 s hold with a zero velocity command, then 1 s of a changing command.
        sim.command(JointCommand::Velocity(&[0.0; 6])).unwrap();
        sim.advance(0.5).unwrap();
        sim.reset_tracking();
        let mut integrated = sim.velocity_tracker().position_reference().to_vec();
        for k in 0..50 {
            let t = k as f64 * 0.02;
            let v: Vec<f64> =
                (0..6).map(|i| 0.2 * (2.0 * t).sin() * (1.0 - 0.3 * i as f64)).collect();
            sim.command(JointCommand::Velocity(&v)).unwrap();
            sim.advance(0.02).unwrap();
            for i in 0..6 {
                integrated[i] += 0.02 * v[i];
            }
        }
        let stats = *sim.velocity_tracking();
        let reference = sim.velocity_tracker().position_reference();
        let drift =
            reference.iter().zip(&integrated).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let q = &sim.state().q;
        let lag = q.iter().zip(reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!(
            "velocity tracking, unknown payload {payload} kg: last {:.3e}, max {:.3e}, rms {:.3e} rad/s (command step {step:.3e}); position lag {lag:.2e} rad",
            stats.last,
            stats.max,
            stats.rms()
        );
        assert_eq!(stats.count, 1000);
        assert!(drift < 1e-12, "the reference must integrate the commands exactly: {drift}");
        if payload == 0.0 {
            exact_max = stats.max;
            assert!(stats.max < 1.5 * step, "max {} vs command step {step}", stats.max);
            assert!(stats.rms() < 0.5 * step, "rms {} vs command step {step}", stats.rms());
            assert!(lag < 1e-3, "position lag {lag}");
        } else {
            // The unknown payload shows, and stays bounded.
            assert!(stats.max > 1.5 * exact_max, "the payload must show: {}", stats.max);
            assert!(stats.max < 0.1 && lag < 5e-3, "max {}, lag {lag}", stats.max);
        }
    }
}

#[test]
fn pd_gravity_robot_holds_with_a_payload_error_of_kp_inverse_times_the_payload_torque() {
    // PD + gravity on the bare model, plant with a 2 kg payload at the tool: the steady state
    // solves Kp e = G_true(q) - G^(q) (friction is zero at rest), checked at the final q.
    let robot = description::load("puma560").unwrap();
    let target = [0.3, -0.6, 0.4, 0.2, 0.5, -0.3];
    let gains = PdGravity::gains_for(&robot, &target, 20.0).unwrap();
    let pd = PdGravity::new(robot.clone(), gains.clone()).unwrap();
    // No friction in the plant: Coulomb stiction would hold the arm anywhere in its band.
    let config = PlantConfig {
        payload: Some(Payload::point_mass(2.0, Vector3::zeros())),
        options: DynamicsOptions { friction: false, ..DynamicsOptions::default() },
        ..PlantConfig::default()
    };
    let plant = Plant::new(robot.clone(), config).unwrap();
    let true_model = plant.model().clone();
    let mut sim = SimulatedRobot::new(plant, pd, 1).unwrap();
    sim.set_state(&target, &[0.0; 6]).unwrap();
    sim.command(JointCommand::Position(&target)).unwrap();
    sim.advance(4.0).unwrap();
    let q = sim.state().q.clone();
    let mut data = robot.dynamics_data();
    let g_hat = robot.gravity_torques(q.as_slice(), &mut data).unwrap().clone();
    let g_true = true_model.gravity_torques(q.as_slice(), &mut data).unwrap().clone();
    let mut worst = 0.0f64;
    for i in 0..6 {
        let predicted = (g_true[i] - g_hat[i]) / gains.kp[i];
        worst = worst.max((target[i] - q[i] - predicted).abs());
    }
    let e = (0..6).map(|i| (target[i] - q[i]).abs()).fold(0.0, f64::max);
    println!(
        "PD + gravity with an unknown payload: |e| = {e:.3e} rad, |e - Kp^-1 dG| = {worst:.2e}"
    );
    assert!(e > 1e-3, "the payload must show");
    assert!(worst < 1e-6 * (1.0 + e), "steady state departs from Kp^-1 (G - G^) by {worst}");
}

#[test]
fn a_plant_step_does_not_allocate() {
    let robot = description::load("puma560").unwrap();
    for integrator in [Integrator::SemiImplicitEuler, Integrator::Rk4] {
        let config = PlantConfig {
            integrator,
            torque_limits: Some(vec![50.0; 6]),
            payload: Some(Payload::point_mass(1.0, Vector3::zeros())),
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(robot.clone(), config).unwrap();
        plant.set_state(&Q0, &QD0).unwrap();
        let wrench = nalgebra::Vector6::new(1.0, 0.0, -2.0, 0.0, 0.1, 0.0);
        let (count, _) = allocations(|| {
            for _ in 0..100 {
                plant.step(&[1.0; 6]).unwrap();
                plant.step_with_wrench(&[100.0; 6], Some(&wrench)).unwrap();
                plant.energy().unwrap();
            }
        });
        assert_eq!(count, 0, "{integrator:?}: plant steps allocated {count} times");
    }
    let mut sim =
        SimulatedRobot::with_computed_torque(robot, PlantConfig::default(), 20.0).unwrap();
    sim.set_state(&Q0, &[0.0; 6]).unwrap();
    let (count, _) = allocations(|| {
        for _ in 0..10 {
            sim.command(JointCommand::Velocity(&[0.1; 6])).unwrap();
            sim.advance(0.005).unwrap();
            sim.command(JointCommand::Position(&Q0)).unwrap();
            sim.advance(0.005).unwrap();
            sim.command(JointCommand::Torque(&[0.0; 6])).unwrap();
            sim.advance(0.001).unwrap();
        }
    });
    assert_eq!(count, 0, "simulated robot steps allocated {count} times");
}

#[test]
fn bad_inputs_are_errors_that_name_them() {
    let robot = description::load("puma560").unwrap();
    let bad = |config: PlantConfig| Plant::new(robot.clone(), config).unwrap_err().to_string();
    let e = bad(PlantConfig { dt: 0.0, ..PlantConfig::default() });
    assert!(e.contains("`dt`"), "{e}");
    let e = bad(PlantConfig { torque_limits: Some(vec![1.0; 5]), ..PlantConfig::default() });
    assert!(e.contains("`torque_limits`"), "{e}");
    let mut limits = vec![1.0; 6];
    limits[4] = -1.0;
    let e = bad(PlantConfig { torque_limits: Some(limits), ..PlantConfig::default() });
    assert!(e.contains("`torque_limits[4]`"), "{e}");
    let e = bad(PlantConfig {
        hard_stops: HardStops { enabled: true, restitution: 1.5 },
        ..PlantConfig::default()
    });
    assert!(e.contains("restitution"), "{e}");
    let e = bad(PlantConfig {
        payload: Some(Payload::point_mass(-1.0, Vector3::zeros())),
        ..PlantConfig::default()
    });
    assert!(e.contains("payload.mass"), "{e}");

    let mut plant = Plant::new(robot.clone(), PlantConfig::default()).unwrap();
    let e = plant.step(&[0.0; 5]).unwrap_err();
    assert!(matches!(e, PlantError::Length { what: "tau", expected: 6, got: 5 }), "{e}");
    let e = plant.step(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]).unwrap_err();
    assert!(matches!(e, PlantError::NonFinite { what: "tau", index: 1 }), "{e}");
    let e = plant.set_state(&[0.0, 0.0, 3.0, 0.0, 0.0, 0.0], &[0.0; 6]).unwrap_err();
    assert!(matches!(e, PlantError::OutsideLimits { joint: 2, .. }), "{e}");
    let e = plant.run(&[0.0; 6], 0.0015).unwrap_err();
    assert!(matches!(e, PlantError::Duration { .. }), "{e}");

    let mut sim =
        SimulatedRobot::with_computed_torque(robot, PlantConfig::default(), 20.0).unwrap();
    let e = sim.command(JointCommand::Velocity(&[0.0; 7])).unwrap_err();
    assert!(e.to_string().contains("velocity command: expected 6 values, got 7"), "{e}");
    let e = sim.command(JointCommand::Position(&[f64::INFINITY; 6])).unwrap_err();
    assert!(e.to_string().contains("position command[0]"), "{e}");
}
