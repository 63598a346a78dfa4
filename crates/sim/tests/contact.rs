//! Contact environments and the force-control figures of the chapter 4-5 digest (sections
//! B.9-B.14, test vectors in C.2): the mass-spring-damper step responses and impact, 1-dof force
//! control [5.38] in its four variants, external hybrid control with a P and a PI force loop,
//! the plane's friction and the wrist sensor.

use kinesight_control::{
    CartesianGains, CartesianTarget, ConstraintFrame, DecentralizedPid, ForceFeedforward,
    ForceGains, ForceLoop, ForceReference, ImpedanceParameters, ImplicitImpedance,
    MassSpringForceControl, ParallelHybrid, WrenchReference,
};
use kinesight_robot::{DynamicsOptions, description};
use kinesight_sim::contact::{
    ContactError, ContactSimulation, MassContact1d, Plane, WrenchSensor, max_step,
};
use kinesight_sim::plant::{Plant, PlantConfig};
use kinesight_spatial::{Pose, Wrench};
use nalgebra::{Translation3, UnitQuaternion, Vector3, Vector6};

/// Simulation 1 (Fig. 5.19): m = 0.01 kg, D = 1 N s/m, open-loop step f = 10 N on a bilateral
/// spring. Overshoot exp(-zeta pi / sqrt(1 - zeta^2)) with zeta = 5 / sqrt(k_e): 16.30 % at
/// k_e = 100 and 60.47 % at 1000; the steady-state force is 10 N in every case.
#[test]
fn mass_spring_damper_step_overshoot() {
    for (ke, overshoot, peak) in [(100.0, 16.30, 11.63), (1000.0, 60.47, 16.05)] {
        let mut plant = MassContact1d::new(0.01, 1.0, 0.0, ke, 0.0, 1e-5).unwrap().bilateral();
        plant.run(1e-5, 0.5, |_, _, _, _| 10.0).unwrap();
        let measured = (plant.peak_force() - 10.0) / 10.0 * 100.0;
        let zeta: f64 = 5.0 / f64::sqrt(ke);
        let analytic = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        println!(
            "k_e = {ke}: overshoot {measured:.4} % (analytic {analytic:.4} %, book {overshoot})"
        );
        assert!((measured - overshoot).abs() < 0.005, "overshoot {measured}");
        assert!((measured - analytic).abs() < 1e-3);
        assert!((plant.peak_force() - peak).abs() < 0.005);
        assert!(
            (plant.spring_force() - 10.0).abs() < 1e-6,
            "steady state {}",
            plant.spring_force()
        );
    }
    // Over-damped and critically damped cases: no overshoot.
    for ke in [10.0, 25.0] {
        let mut plant = MassContact1d::new(0.01, 1.0, 0.0, ke, 0.0, 1e-5).unwrap().bilateral();
        plant.run(1e-5, 2.0, |_, _, _, _| 10.0).unwrap();
        assert!(plant.peak_force() <= 10.0 + 1e-6, "k_e = {ke}: peak {}", plant.peak_force());
        assert!((plant.spring_force() - 10.0).abs() < 1e-3);
    }
}

/// Simulation 2 (Fig. 5.20/5.21): a 0.3 m gap before a k_e = 100 N/m wall, D always acting,
/// 10 N applied. Free flight x(t) = 10 t - 0.1 (1 - e^(-100 t)); contact at 0.0398 s and
/// 9.81 m/s, peak spring force 12.93 N (0.129 m), equilibrium 0.4 m and 10 N.
#[test]
fn impact_after_a_gap() {
    let mut plant = MassContact1d::new(0.01, 1.0, 0.3, 100.0, 0.0, 1e-6).unwrap();
    plant.run(1e-6, 1.0, |_, _, _, _| 10.0).unwrap();
    let (t, v) = plant.first_contact().expect("the mass reaches the wall");
    // The free-flight oracle: solve 10 t - 0.1 (1 - exp(-100 t)) = 0.3 by Newton.
    let mut ta: f64 = 0.04;
    for _ in 0..20 {
        let f = 10.0 * ta - 0.1 * (1.0 - (-100.0 * ta).exp()) - 0.3;
        ta -= f / (10.0 - 10.0 * (-100.0 * ta).exp());
    }
    let va = 10.0 * (1.0 - (-100.0 * ta).exp());
    println!(
        "contact at {t:.6} s (analytic {ta:.6}), {v:.4} m/s (analytic {va:.4}), peak {:.4} N, \
         x = {:.6}, F = {:.6}",
        plant.peak_force(),
        plant.position(),
        plant.spring_force()
    );
    assert!((t - ta).abs() < 2e-6 && (t - 0.0398).abs() < 5e-5);
    assert!((v - va).abs() < 1e-3 && (v - 9.81).abs() < 0.005);
    assert!((plant.peak_force() - 12.93).abs() < 0.005);
    assert!((plant.peak_force() / 100.0 - 0.129).abs() < 5e-4);
    assert!((plant.position() - 0.4).abs() < 1e-6);
    assert!((plant.spring_force() - 10.0).abs() < 1e-4);
    assert_eq!(plant.contact_losses(), 0, "with these parameters contact is never lost");
}

/// A stiff wall with a step too long for it is refused (dt << 2 / omega_n).
#[test]
fn stiff_contact_needs_a_short_step() {
    let bound = max_step(1e6, 1.0);
    assert!((bound - 2e-4).abs() < 1e-12);
    let err = MassContact1d::new(1.0, 0.0, 0.0, 1e6, 0.0, 1e-3).unwrap_err();
    assert!(matches!(err, ContactError::StiffStep { .. }), "{err}");
    assert!(MassContact1d::new(1.0, 0.0, 0.0, 1e6, 0.0, 1e-5).is_ok());
}

/// 1-dof force control [5.38]: m = 1, k_e = 100, k_pf = 100, k_vf = 20, f_per = 2, f_ed = 10.
/// Steady-state e_f = 2 (measured feedforward), 1 (desired), 0.25 (desired, f_hat_per = 1.5),
/// 0 (f_hat_per = f_per). Controller at 1 kHz, zero-order hold, physics at 10 kHz.
#[test]
fn one_dof_force_control_four_cases() {
    let cases = [
        (ForceFeedforward::Measured, 0.0, 2.0),
        (ForceFeedforward::Desired, 0.0, 1.0),
        (ForceFeedforward::Desired, 1.5, 0.25),
        (ForceFeedforward::Desired, 2.0, 0.0),
    ];
    let f_per = 2.0;
    for (feedforward, estimate, expected) in cases {
        let law = MassSpringForceControl::new(1.0, 100.0, 100.0, 20.0, feedforward)
            .unwrap()
            .with_disturbance_estimate(estimate);
        assert!((law.steady_state_error(f_per) - expected).abs() < 1e-12);
        let mut plant = MassContact1d::new(1.0, 0.0, 0.0, 100.0, 0.0, 1e-4).unwrap().bilateral();
        let reference = ForceReference::constant(10.0);
        plant.run(1e-3, 5.0, |_, _, v, fe| law.force(&reference, fe, 100.0 * v) - f_per).unwrap();
        let e = 10.0 - plant.contact_force();
        println!("{feedforward:?}, f_hat_per = {estimate}: e_f = {e:.6} (book {expected})");
        assert!((e - expected).abs() < 1e-3, "e_f = {e}, expected {expected}");
    }
}

/// External hybrid control (section B.13): wall k_e = 1e4 N/m at 0, X_d = 0.005 m, F_d = 5 N,
/// a fast inner position loop (a PID servo, so x = X_d* at equilibrium). A P-only force loop
/// (k_f = 1e-4 m/N) settles at F = k_e (X_d + k_f F_d) / (1 + k_e k_f) = 27.5 N; with an
/// integral term it settles at 5.000 N.
#[test]
fn external_hybrid_p_versus_pi() {
    for (ki, expected) in [(0.0, 27.5), (5e-3, 5.0)] {
        let axes = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut clf =
            ForceLoop::new(Vector6::from_element(1e-4), Vector6::from_element(ki), axes, 0.1)
                .unwrap();
        // Inner loop: triple pole at -60 rad/s on a 1 kg mass, relative to the wall's own
        // stiffness (the servo sees k_e as an extra spring and still settles: integral action).
        let mut servo = DecentralizedPid::new(&[3.0 * 3600.0], &[180.0], &[216000.0]).unwrap();
        let mut plant = MassContact1d::new(1.0, 0.0, 0.0, 1e4, 0.0, 1e-4).unwrap();
        let (x_d, f_d, dt) = (0.005, 5.0, 1e-3);
        plant
            .run(dt, 20.0, |_, x, v, fe| {
                let err = Vector6::new(f_d - fe, 0.0, 0.0, 0.0, 0.0, 0.0);
                let dx = clf.update(&err, fe > 0.0, dt);
                servo.torque(&[x_d + dx[0]], &[0.0], &[x], &[v], dt).unwrap()[0]
            })
            .unwrap();
        let f = plant.contact_force();
        println!("external hybrid, K_I = {ki}: F = {f:.6} N (book {expected})");
        assert!((f - expected).abs() < 1e-3, "F = {f}");
    }
}

/// The force loop's integrator freezes while contact is lost, and resumes on contact.
#[test]
fn force_loop_freezes_without_contact() {
    let axes = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let mut clf = ForceLoop::new(Vector6::zeros(), Vector6::from_element(1e-3), axes, 1.0).unwrap();
    let e = Vector6::new(3.0, 3.0, 10.0, 0.0, 0.0, 0.0);
    for _ in 0..100 {
        clf.update(&e, true, 1e-3);
    }
    let held = clf.integral()[2];
    assert!((held - 1e-3 * 10.0 * 0.1).abs() < 1e-12);
    for _ in 0..1000 {
        let dx = clf.update(&e, false, 1e-3);
        assert_eq!(dx[2], held);
        assert_eq!(dx[0], 0.0, "a position axis gets no correction");
    }
    assert!(clf.is_frozen());
    clf.update(&e, true, 1e-3);
    assert!(clf.integral()[2] > held);
}

/// The plane: normal force `k delta + D deltadot`, none outside, never pulling (unilateral);
/// sliding friction mu F_n against the tangential velocity.
#[test]
fn plane_forces_and_friction() {
    let plane = Plane::new(Vector3::new(0.0, 0.0, 0.1), Vector3::new(0.0, 0.0, 2.0), 1e4, 50.0)
        .unwrap()
        .with_friction(0.3, 1e-4)
        .unwrap();
    let out = plane.force(&Vector3::new(0.0, 0.0, 0.2), &Vector3::zeros());
    assert!(!out.in_contact && out.force == Vector3::zeros());
    let c = plane.force(&Vector3::new(1.0, 2.0, 0.099), &Vector3::new(0.5, 0.0, -0.01));
    let fn_ = 1e4 * 0.001 + 50.0 * 0.01;
    assert!((c.normal_force - fn_).abs() < 1e-9);
    assert!((c.force.z - fn_).abs() < 1e-9);
    assert!((c.force.x + 0.3 * fn_).abs() < 1e-9 && c.force.y.abs() < 1e-12);
    // Leaving fast: the damper would pull, the unilateral contact does not.
    let leaving = plane.force(&Vector3::new(0.0, 0.0, 0.0999), &Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(leaving.normal_force, 0.0);
    assert!(Plane::new(Vector3::zeros(), Vector3::zeros(), 1.0, 0.0).is_err());
    assert!(Plane::new(Vector3::zeros(), Vector3::z(), -1.0, 0.0).is_err());
}

/// The wrist sensor: with a tool of 1.5 kg at 0.1 m along the sensor's z, any orientation, the
/// compensated output is the contact force alone, expressed in world axes at the tool origin
/// (the sign flipped to the robot's force on the environment); the raw reading carries the
/// weight; the filter converges to the input with its time constant; the noise has the stated
/// standard deviation.
#[test]
fn wrist_sensor_frames_gravity_filter_noise() {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let flange_from_sensor = Pose::from_parts(
        Translation3::new(0.0, 0.0, 0.02),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7).to_rotation_matrix(),
    );
    let mut sensor = WrenchSensor::ideal()
        .mounted_at(flange_from_sensor)
        .with_tool(1.5, Vector3::new(0.0, 0.0, 0.1))
        .unwrap();
    let world_from_flange = Pose::from_parts(
        Translation3::new(0.4, -0.1, 0.5),
        UnitQuaternion::from_euler_angles(2.5, 0.3, -1.0).to_rotation_matrix(),
    );
    let world_from_tool = world_from_flange * Pose::translation(0.0, 0.0, 0.15);
    let f_env = Vector3::new(1.0, -2.0, 12.0);
    let out = sensor.measure(&world_from_flange, &world_from_tool, &f_env, &g, 1e-3);
    for i in 0..3 {
        assert!((out[i] + f_env[i]).abs() < 1e-12, "{out}");
        assert!(out[i + 3].abs() < 1e-12, "moment about the tool origin must vanish: {out}");
    }
    // Raw force magnitude: |f_env + m g| in the sensor frame.
    let raw = sensor.raw();
    let expected = (f_env + g * 1.5).norm();
    assert!((raw.fixed_rows::<3>(0).norm() - expected).abs() < 1e-12);

    // First-order filter: a step reaches 1 - e^-1 of its value after one time constant.
    let mut filtered = WrenchSensor::ideal().with_filter(0.01).unwrap();
    let pose = Pose::identity();
    filtered.measure(&pose, &pose, &Vector3::zeros(), &g, 1e-4);
    let mut last = Vector6::zeros();
    for _ in 0..100 {
        last = filtered.measure(&pose, &pose, &Vector3::new(0.0, 0.0, 10.0), &g, 1e-4);
    }
    let reached = -last[2] / 10.0;
    assert!((reached - (1.0 - (-1.0f64).exp())).abs() < 0.01, "{reached}");

    // Noise: standard deviation within 3 % over 20 000 samples, deterministic per seed.
    let mut noisy = WrenchSensor::ideal().with_noise(0.5, 0.02, 7).unwrap();
    let (mut s, mut s2) = (0.0, 0.0);
    let n = 20_000;
    let mut first = 0.0;
    for k in 0..n {
        let w = noisy.measure(&pose, &pose, &Vector3::zeros(), &g, 1e-3);
        if k == 0 {
            first = w[0];
        }
        s += w[0];
        s2 += w[0] * w[0];
    }
    let mean = s / n as f64;
    let std = (s2 / n as f64 - mean * mean).sqrt();
    assert!((std - 0.5).abs() < 0.015 && mean.abs() < 0.02, "std {std}, mean {mean}");
    let mut again = WrenchSensor::ideal().with_noise(0.5, 0.02, 7).unwrap();
    assert_eq!(again.measure(&pose, &pose, &Vector3::zeros(), &g, 1e-3)[0], first);
}

/// The Puma's rigid bodies and rotor inertias, without its (discontinuous) Coulomb friction.
fn no_friction() -> DynamicsOptions {
    DynamicsOptions { gravity: true, friction: false, rotor_inertia: true }
}

fn puma_plant(q: &[f64], dt: f64) -> Plant {
    let robot = description::load("puma560").unwrap();
    let config = PlantConfig { dt, options: no_friction(), ..PlantConfig::default() };
    let mut plant = Plant::new(robot, config).unwrap();
    plant.set_state(q, &[0.0; 6]).unwrap();
    plant
}

/// Implicit impedance [5.33] on the Puma 560 against a wall (k_e = 8000 N/m) through the tool
/// point: K_d = 2000 N/m, x_d 0.01 m behind the wall surface. The static equilibrium is two
/// springs in series: penetration 0.002 m, force 16 N (section B.9).
#[test]
fn implicit_impedance_against_a_wall() {
    let q0 = [0.0, -0.5, 0.3, 0.0, 0.6, 0.0];
    let plant = puma_plant(&q0, 1e-4);
    let model = plant.model().clone();
    let p0 = model.tool_pose(&q0).unwrap();
    let wall =
        Plane::new(p0.translation.vector, Vector3::new(-1.0, 0.0, 0.0), 8000.0, 0.0).unwrap();
    let mut sim = ContactSimulation::new(plant, vec![wall], WrenchSensor::ideal(), 1e-3).unwrap();
    let target = CartesianTarget::at_rest(Pose::translation(0.01, 0.0, 0.0) * p0);
    let parameters = ImpedanceParameters::new(
        Vector6::zeros(),
        Vector6::new(150.0, 150.0, 150.0, 10.0, 10.0, 10.0),
        Vector6::new(2000.0, 2000.0, 2000.0, 300.0, 300.0, 300.0),
    )
    .unwrap();
    let mut ctl = ImplicitImpedance::new(&model, parameters);
    for _ in 0..3000 {
        let s = sim.plant().state();
        let tau = ctl.torque(&model, s.q.as_slice(), s.qd.as_slice(), &target).unwrap().clone();
        sim.step(tau.as_slice()).unwrap();
    }
    let x = sim.tool_pose().translation.x - p0.translation.x;
    let f = sim.normal_forces()[0];
    println!("implicit impedance: penetration {x:.6} m, force {f:.4} N (book 0.002 m, 16 N)");
    assert!((x - 0.002).abs() < 2e-6, "penetration {x}");
    assert!((f - 16.0).abs() < 0.02, "force {f}");
}

/// The vision-then-force scenario without vision: from 5 mm above a plate (k_e = 5e4 N/m,
/// mu = 0.2), parallel hybrid control (Fig. 5.12) presses 10 N along the plate normal while
/// sliding 5 cm, through a noisy, filtered wrist sensor; the force holds 10 +- 0.5 N during
/// the slide. The peak force at the switch from free motion to contact is reported.
#[test]
fn press_and_slide_on_a_plate() {
    let q0 = [0.0, -0.5, 0.3, 0.0, 0.6, 0.0];
    let plant = puma_plant(&q0, 1e-4);
    let model = plant.model().clone();
    let p0 = model.tool_pose(&q0).unwrap();
    // The constraint frame is the tool frame at the start: z_c along the approach, into the plate.
    let r = p0.rotation;
    let z = r * Vector3::z();
    let plate = Plane::new(p0.translation.vector + z * 0.005, -z, 5e4, 20.0)
        .unwrap()
        .with_friction(0.2, 5e-3)
        .unwrap();
    let sensor =
        WrenchSensor::ideal().with_noise(0.05, 0.005, 3).unwrap().with_filter(1e-3).unwrap();
    let mut sim = ContactSimulation::new(plant, vec![plate], sensor, 1e-3).unwrap();
    let frame = ConstraintFrame::surface(r);
    let force_gains = ForceGains {
        kp: Vector6::from_element(4000.0),
        kv: Vector6::from_element(150.0),
        ki: Vector6::from_element(1e5),
        stiffness: Vector6::from_element(5e4),
    };
    let gains = CartesianGains::critically_damped(40.0, 40.0).unwrap();
    let mut ctl = ParallelHybrid::new(&model, gains, force_gains, frame, no_friction()).unwrap();
    let force = WrenchReference::constant(Wrench::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0));
    let x_axis = r * Vector3::x();
    let dt = 1e-3;
    let (mut contact_at, mut peak_at_switch) = (None, 0.0f64);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (t_slide, slide) = (1.0, 3.0);
    let steps = 5000;
    for k in 0..steps {
        let t = k as f64 * dt;
        // Quintic 5 cm slide along x_c over [t_slide, t_slide + slide].
        let u = ((t - t_slide) / slide).clamp(0.0, 1.0);
        let (s, sd, sdd) = (
            u.powi(3) * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u).powi(2) / slide,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (slide * slide),
        );
        let d = x_axis * 0.05;
        let target = CartesianTarget {
            pose: Pose::from_parts(Translation3::from(p0.translation.vector + d * s), p0.rotation),
            twist: Vector6::new(d.x * sd, d.y * sd, d.z * sd, 0.0, 0.0, 0.0),
            acceleration: Vector6::new(d.x * sdd, d.y * sdd, d.z * sdd, 0.0, 0.0, 0.0),
        };
        let st = sim.plant().state();
        let measured = *sim.measured_wrench();
        let tau = ctl
            .torque(&model, st.q.as_slice(), st.qd.as_slice(), &target, &force, &measured, dt)
            .unwrap()
            .clone();
        sim.step(tau.as_slice()).unwrap();
        let fn_ = sim.normal_forces()[0];
        if contact_at.is_none() && fn_ > 0.0 {
            contact_at = Some(t);
            sim.reset_peak();
        }
        if let Some(tc) = contact_at
            && t < tc + 0.3
        {
            peak_at_switch = peak_at_switch.max(sim.peak_normal_force());
        }
        if t >= t_slide && t <= t_slide + slide {
            lo = lo.min(fn_);
            hi = hi.max(fn_);
        }
    }
    let travelled = (sim.tool_pose().translation.vector - p0.translation.vector).dot(&x_axis);
    println!(
        "press and slide: contact at {:.3} s, peak force at the switch {peak_at_switch:.2} N, \
         force during the slide {lo:.3}..{hi:.3} N, slid {travelled:.4} m",
        contact_at.unwrap_or(f64::NAN)
    );
    assert!(contact_at.is_some_and(|t| t < t_slide), "contact before the slide starts");
    assert!(lo >= 9.5 && hi <= 10.5, "force {lo}..{hi}");
    assert!((travelled - 0.05).abs() < 1e-3, "slid {travelled}");
}

/// The contact plant at 10 kHz (Puma 560 against a plate, semi-implicit Euler, the tool point's
/// kinematics and the plane every physics step, the wrist sensor every 1 ms) runs at least 20x
/// faster than real time on one core. Timing: run it in release,
/// `cargo test --release -p kinesight-sim --test contact -- --ignored realtime --nocapture`.
#[test]
#[ignore = "timing: run in release"]
fn contact_plant_realtime_factor() {
    let q0 = [0.0, -0.5, 0.3, 0.0, 0.6, 0.0];
    let plant = puma_plant(&q0, 1e-4);
    let model = plant.model().clone();
    let p0 = model.tool_pose(&q0).unwrap();
    let z = p0.rotation * Vector3::z();
    let plate = Plane::new(p0.translation.vector + z * 0.001, -z, 5e4, 20.0)
        .unwrap()
        .with_friction(0.2, 5e-3)
        .unwrap();
    let mut sim = ContactSimulation::new(plant, vec![plate], WrenchSensor::ideal(), 1e-3).unwrap();
    let mut data = model.dynamics_data();
    let mut tau = vec![0.0; 6];
    let simulated = 5.0;
    let start = std::time::Instant::now();
    for _ in 0..(simulated / 1e-3) as usize {
        // Gravity compensation plus a push along the approach axis (the plant, not the law, is
        // timed here).
        let q = sim.plant().state().q.clone();
        let g = model.gravity_torques(q.as_slice(), &mut data).unwrap();
        tau.copy_from_slice(g.as_slice());
        tau[1] += 2.0;
        sim.step(&tau).unwrap();
    }
    let wall = start.elapsed().as_secs_f64();
    let factor = simulated / wall;
    println!(
        "contact plant at 10 kHz: {simulated} s simulated in {wall:.3} s: {factor:.1}x real time"
    );
    assert!(factor >= 20.0, "{factor}");
}
