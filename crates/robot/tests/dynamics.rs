//! Dynamic models against Peter Corke's Robotics Toolbox (anchors §2.3, 4 decimals, friction and
//! motor inertia included as in RTB), the book's Example 1.7, and physical identities.

use kinesight_robot::{DynamicsOptions, Frame, JointDrive, LinkInertia, Robot, description};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

const QN: [f64; 6] = [0.0, PI / 4.0, PI, 0.0, PI / 4.0, 0.0];

fn puma() -> Robot {
    description::load("puma560").unwrap()
}

fn assert_vec(actual: &[f64], expected: &[f64], tol: f64, what: &str) {
    let diff = actual.iter().zip(expected).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(diff <= tol, "{what}: |diff| = {diff:e}\n actual   {actual:?}\n expected {expected:?}");
}

fn assert_mat(actual: &DMatrix<f64>, expected: &[f64], tol: f64, what: &str) {
    let e = DMatrix::from_row_slice(actual.nrows(), actual.ncols(), expected);
    let diff = (actual - &e).abs().max();
    assert!(diff <= tol, "{what}: |diff| = {diff:e}\n actual {actual:.5}\n expected {e:.5}");
}

/// A robot with random (physically valid) inertial parameters, friction and rotor inertia.
fn randomised(robot: &Robot, rng: &mut ChaCha8Rng) -> Robot {
    let mut robot = robot.clone();
    for joint in robot.joints_mut() {
        let m = rng.random_range(0.5..5.0);
        let com = Vector3::new(
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
        );
        let a = Matrix3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        let inertia = a * a.transpose() + Matrix3::identity() * 0.01;
        joint.inertia = LinkInertia::from_mass_com(m, com, inertia);
        joint.drive = JointDrive::khalil(
            rng.random_range(0.0..0.5),
            rng.random_range(0.0..1.0),
            rng.random_range(0.0..1.0),
        );
    }
    robot
}

fn random_vec(n: usize, scale: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

#[test]
fn puma560_inverse_dynamics_matches_rtb_rne() {
    let robot = puma();
    let mut data = robot.dynamics_data();
    let all = DynamicsOptions::default();
    let z = [0.0; 6];
    let ones = [1.0; 6];
    // (qd, qdd, options, RTB's torques)
    type Case<'a> = (&'a [f64], &'a [f64], DynamicsOptions, [f64; 6]);
    let cases: [Case; 5] = [
        (&z, &z, all, [0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0]),
        (&z, &ones, all, [3.35311, 36.0025, 7.42596, 0.190043, 0.203441, 0.194133]),
        (&ones, &ones, all, [32.4952, 60.867, 17.7436, 1.45452, 1.29911, 0.713781]),
        (&ones, &z, all, [29.1421, 56.5044, 16.3528, 1.26448, 1.12392, 0.519648]),
        (
            &ones,
            &ones,
            DynamicsOptions { gravity: false, ..all },
            [32.4952, 29.2271, 11.7085, 1.45452, 1.27086, 0.713781],
        ),
    ];
    for (qd, qdd, options, expected) in cases {
        let tau = robot.inverse_dynamics(&QN, qd, qdd, None, options, &mut data).unwrap();
        assert_vec(tau.as_slice(), &expected, 1e-4, &format!("rne(qn, {qd:?}, {qdd:?})"));
    }
    let fext = Vector6::new(1.0, 2.0, 3.0, 1.0, 2.0, 3.0);
    let tau = robot.inverse_dynamics(&QN, &z, &z, Some(&fext), all, &mut data).unwrap();
    assert_vec(
        tau.as_slice(),
        &[0.642756, 29.0866, 4.70321, 2.82843, -1.97175, 3.0],
        1e-4,
        "rne fext",
    );
    let g = robot.gravity_torques(&QN, &mut data).unwrap();
    assert_vec(g.as_slice(), &[0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0], 1e-4, "gravload");
}

#[test]
fn puma560_inertia_matrix_matches_rtb() {
    let robot = puma();
    let mut data = robot.dynamics_data();
    let m = robot.inertia_matrix(&QN, DynamicsOptions::default(), &mut data).unwrap();
    #[rustfmt::skip]
    let expected = [
        3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000,
        -0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000,
        0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000,
        -0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000,
        0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000,
        -0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941];
    assert_mat(m, &expected, 1e-4, "inertia(qn)");
    // itorque(qn, qdd) = M qdd
    let qdd = DVector::from_row_slice(&[1.0, 2.0, 3.0, 1.0, 2.0, 3.0]);
    let it = m * qdd;
    assert_vec(it.as_slice(), &[3.1500, 9.4805, 3.6189, 0.1901, 0.3519, 0.5823], 1e-4, "itorque");
}

#[test]
fn puma560_coriolis_matches_rtb() {
    let robot = puma();
    let mut data = robot.dynamics_data();
    let qd = [1.0, 2.0, 3.0, 1.0, 2.0, 3.0];
    let c = robot.coriolis_matrix(&QN, &qd, &mut data).unwrap();
    #[rustfmt::skip]
    let expected = [
        -0.1735, -2.0494, -0.1178, -0.0002, -0.0045, 0.0001,
        0.6274, 1.1572, 1.9287, -0.0015, -0.0003, -0.0000,
        -0.3608, -0.7734, -0.0018, -0.0009, -0.0064, -0.0000,
        0.0011, 0.0005, -0.0001, 0.0002, 0.0002, -0.0001,
        -0.0002, 0.0028, 0.0046, -0.0002, -0.0000, -0.0000,
        0.0001, 0.0000, 0.0000, 0.0000, 0.0000, 0.0];
    assert_mat(c, &expected, 1e-4, "coriolis(qn, qd)");
}

#[test]
fn puma560_direct_dynamics_matches_rtb_accel() {
    let robot = puma();
    let mut data = robot.dynamics_data();
    let qd = [0.1, 0.2, 0.8, 0.2, 0.5, 1.0];
    let tau = [1.0, 3.2, 1.8, 0.1, 0.7, 4.6];
    let expected = [-7.4102, -9.8432, -10.9694, -4.4314, -0.9881, 21.0228];
    let qdd = robot
        .forward_dynamics(&QN, &qd, &tau, None, DynamicsOptions::default(), &mut data)
        .unwrap();
    assert_vec(qdd.as_slice(), &expected, 1e-4, "accel (CRBA + Cholesky)");
    let qdd = robot
        .forward_dynamics_aba(&QN, &qd, &tau, None, DynamicsOptions::default(), &mut data)
        .unwrap();
    assert_vec(qdd.as_slice(), &expected, 1e-4, "accel (ABA)");
}

#[test]
fn puma560_operational_space_inertia_matches_rtb() {
    let robot = puma();
    let mut kin = robot.kinematics_data();
    let mut data = robot.dynamics_data();
    let lambda = robot.operational_space_inertia(&QN, &mut kin, &mut data, Frame::Base).unwrap();
    #[rustfmt::skip]
    let expected = [
        17.2954, -2.7542, -9.6233, -0.0000, 0.2795, 0.0000,
        -2.7542, 12.1909, 1.2459, -0.3254, -0.0703, -0.9652,
        -9.6233, 1.2459, 13.3348, -0.0000, 0.2767, -0.0000,
        -0.0000, -0.3254, -0.0000, 0.1941, 0.0000, 0.1941,
        0.2795, -0.0703, 0.2767, 0.0000, 0.1713, 0.0000,
        0.0000, -0.9652, -0.0000, 0.1941, 0.0000, 0.5791];
    let lambda = DMatrix::from_iterator(6, 6, lambda.iter().copied());
    assert_mat(&lambda, &expected, 1e-4, "inertia_x(qn)");
}

/// ddm(q, qd, idm(q, qd, qdd)) = qdd, both direct models, with friction, rotor inertia, gravity
/// and a tool wrench, on the Puma, the Panda-like 7R (random inertias) and the RX-90.
#[test]
fn direct_dynamics_inverts_inverse_dynamics() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for name in ["puma560", "rx90", "panda"] {
        let base = description::load(name).unwrap();
        for _ in 0..200 {
            let robot = randomised(&base, &mut rng);
            let n = robot.dof();
            let mut data = robot.dynamics_data();
            let q = random_vec(n, 3.0, &mut rng);
            let qd = random_vec(n, 2.0, &mut rng);
            let qdd = random_vec(n, 5.0, &mut rng);
            let w = Vector6::from_iterator(random_vec(6, 3.0, &mut rng));
            let options = DynamicsOptions::default();
            let tau = robot
                .inverse_dynamics(&q, &qd, &qdd, Some(&w), options, &mut data)
                .unwrap()
                .clone();
            let a = robot
                .forward_dynamics(&q, &qd, tau.as_slice(), Some(&w), options, &mut data)
                .unwrap()
                .clone();
            assert_vec(a.as_slice(), &qdd, 1e-10, &format!("{name} CRBA+Cholesky"));
            let b = robot
                .forward_dynamics_aba(&q, &qd, tau.as_slice(), Some(&w), options, &mut data)
                .unwrap();
            assert_vec(b.as_slice(), &qdd, 1e-10, &format!("{name} ABA"));
        }
    }
}

/// A symmetric positive definite; A qdd + C qd + Q = NE; dA/dt - 2C skew-symmetric; the tool
/// wrench enters as J^T f_e [1.111]; E = 1/2 qd^T A qd; Q = dU/dq.
#[test]
fn lagrangian_identities_hold() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for name in ["puma560", "rx90", "panda"] {
        let base = description::load(name).unwrap();
        for _ in 0..50 {
            let robot = randomised(&base, &mut rng);
            let n = robot.dof();
            let mut data = robot.dynamics_data();
            let mut kin = robot.kinematics_data();
            let q = random_vec(n, 3.0, &mut rng);
            let qd = random_vec(n, 2.0, &mut rng);
            let qdd = random_vec(n, 5.0, &mut rng);
            let rigid = DynamicsOptions { friction: false, ..DynamicsOptions::default() };
            let a = robot.inertia_matrix(&q, rigid, &mut data).unwrap().clone();
            assert!((&a - a.transpose()).abs().max() < 1e-12);
            assert!(a.clone().cholesky().is_some(), "{name}: A not positive definite");
            let c = robot.coriolis_matrix(&q, &qd, &mut data).unwrap().clone();
            let g = robot.gravity_torques(&q, &mut data).unwrap().clone();
            let tau =
                robot.inverse_dynamics(&q, &qd, &qdd, None, rigid, &mut data).unwrap().clone();
            let qd_v = DVector::from_column_slice(&qd);
            let lagrange = &a * DVector::from_column_slice(&qdd) + &c * &qd_v + &g;
            assert!((&lagrange - &tau).abs().max() < 1e-10, "{name}: A qdd + C qd + Q != NE");
            // dA/dt by central differences along qd.
            let h = 1e-6;
            let step =
                |s: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(x, v)| x + s * h * v).collect() };
            let ap = robot.inertia_matrix(&step(1.0), rigid, &mut data).unwrap().clone();
            let am = robot.inertia_matrix(&step(-1.0), rigid, &mut data).unwrap().clone();
            let adot = (ap - am) / (2.0 * h);
            let n_matrix = &adot - &c * 2.0;
            assert!(
                (&n_matrix + n_matrix.transpose()).abs().max() < 1e-6,
                "{name}: Adot - 2C not skew"
            );
            // Kinetic energy.
            let e = robot.kinetic_energy(&q, &qd, &mut data).unwrap();
            assert!((e - 0.5 * qd_v.dot(&(&a * &qd_v))).abs() < 1e-10 * (1.0 + e.abs()));
            // Q = dU/dq.
            for k in 0..n {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[k] += h;
                qm[k] -= h;
                let du = (robot.potential_energy(&qp, &mut data).unwrap()
                    - robot.potential_energy(&qm, &mut data).unwrap())
                    / (2.0 * h);
                assert!(
                    (du - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()),
                    "{name}: dU/dq{k} = {du} vs Q = {}",
                    g[k]
                );
            }
            // Tool wrench: NE(q, 0, 0, w, no gravity) = J^T w with J in the tool frame.
            let w = Vector6::from_iterator(random_vec(6, 3.0, &mut rng));
            let zero = vec![0.0; n];
            let none = DynamicsOptions { gravity: false, friction: false, rotor_inertia: false };
            let tau_w = robot
                .inverse_dynamics(&q, &zero, &zero, Some(&w), none, &mut data)
                .unwrap()
                .clone();
            let j = robot.jacobian(&q, &mut kin, Frame::Tool).unwrap();
            let jt_w = j.transpose() * w;
            assert!((tau_w - jt_w).abs().max() < 1e-10, "{name}: wrench != J^T f");
        }
    }
}

/// Example 1.7: the 3-dof RX-90 shoulder's A and Q in closed form.
#[test]
fn rx90_shoulder_matches_example_1_7() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let full = description::load("rx90").unwrap();
    let d3 = 0.45;
    for _ in 0..100 {
        let mut robot = Robot::new("shoulder", full.joints()[..3].to_vec());
        let mut k = Vec::new();
        for joint in robot.joints_mut() {
            let p: [f64; 10] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            joint.inertia = LinkInertia::from_array(&p);
            joint.drive = JointDrive::khalil(rng.random_range(0.0..1.0), 0.0, 0.0);
            k.push((joint.inertia, joint.drive.ia));
        }
        let q = random_vec(3, 3.0, &mut rng);
        let mut data = robot.dynamics_data();
        let a = robot.inertia_matrix(&q, DynamicsOptions::default(), &mut data).unwrap().clone();
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let (l1, l2, l3) = (k[0].0, k[1].0, k[2].0);
        let (ia1, ia2, ia3) = (k[0].1, k[1].1, k[2].1);
        let a11 = ia1
            + l1.zz
            + s2 * s2 * l2.xx
            + 2.0 * c2 * s2 * l2.xy
            + c2 * c2 * l2.yy
            + s23 * s23 * l3.xx
            + 2.0 * c23 * s23 * l3.xy
            + c23 * c23 * l3.yy
            + 2.0 * c2 * c23 * d3 * l3.mx
            - 2.0 * c2 * s23 * d3 * l3.my
            + c2 * c2 * d3 * d3 * l3.m;
        let a12 = s2 * l2.xz + c2 * l2.yz + s23 * l3.xz + c23 * l3.yz - s2 * d3 * l3.mz;
        let a13 = s23 * l3.xz + c23 * l3.yz;
        let a22 =
            ia2 + l2.zz + l3.zz + 2.0 * c3 * d3 * l3.mx - 2.0 * s3 * d3 * l3.my + d3 * d3 * l3.m;
        let a23 = l3.zz + c3 * d3 * l3.mx - s3 * d3 * l3.my;
        let a33 = ia3 + l3.zz;
        let expected = [a11, a12, a13, a12, a22, a23, a13, a23, a33];
        assert_mat(&a, &expected, 1e-12, "Example 1.7 A");
        let g3 = -9.81;
        let q2 = -g3 * (c2 * l2.mx - s2 * l2.my + c23 * l3.mx - s23 * l3.my + d3 * c2 * l3.m);
        let q3 = -g3 * (c23 * l3.mx - s23 * l3.my);
        let g = robot.gravity_torques(&q, &mut data).unwrap();
        assert_vec(g.as_slice(), &[0.0, q2, q3], 1e-12, "Example 1.7 Q");
    }
}

/// Power balance: along a simulated motion under joint torques (no friction),
/// d/dt (E + U) = qd^T tau, i.e. E + U - integral(qd^T tau) stays constant.
#[test]
fn power_balance_along_a_simulated_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let robot = randomised(&puma(), &mut rng);
    let options = DynamicsOptions { friction: false, ..DynamicsOptions::default() };
    let mut data = robot.dynamics_data();
    let n = robot.dof();
    let mut q = random_vec(n, 1.0, &mut rng);
    let mut qd = random_vec(n, 1.0, &mut rng);
    let torque = |t: f64| -> Vec<f64> { (0..n).map(|i| (t * (1.0 + i as f64)).sin()).collect() };
    let energy = |q: &[f64], qd: &[f64], data: &mut kinesight_robot::DynamicsData| {
        robot.kinetic_energy(q, qd, data).unwrap() + robot.potential_energy(q, data).unwrap()
    };
    let e0 = energy(&q, &qd, &mut data);
    let (dt, steps) = (1e-3, 2000);
    let mut work = 0.0;
    let accel = |q: &[f64], qd: &[f64], t: f64, data: &mut kinesight_robot::DynamicsData| {
        robot.forward_dynamics(q, qd, &torque(t), None, options, data).unwrap().as_slice().to_vec()
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        // RK4 on (q, qd, work) with dwork/dt = qd . tau.
        let power = |qd: &[f64], t: f64| qd.iter().zip(torque(t)).map(|(a, b)| a * b).sum::<f64>();
        let a1 = accel(&q, &qd, t, &mut data);
        let p1 = power(&qd, t);
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * qd[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * a1[i]).collect();
        let a2 = accel(&q2, &v2, t + 0.5 * dt, &mut data);
        let p2 = power(&v2, t + 0.5 * dt);
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * v2[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * a2[i]).collect();
        let a3 = accel(&q3, &v3, t + 0.5 * dt, &mut data);
        let p3 = power(&v3, t + 0.5 * dt);
        let q4: Vec<f64> = (0..n).map(|i| q[i] + dt * v3[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| qd[i] + dt * a3[i]).collect();
        let a4 = accel(&q4, &v4, t + dt, &mut data);
        let p4 = power(&v4, t + dt);
        for i in 0..n {
            q[i] += dt / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        work += dt / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4);
    }
    let e1 = energy(&q, &qd, &mut data);
    let balance = e1 - e0 - work;
    assert!(
        balance.abs() < 1e-8 * (1.0 + work.abs() + e0.abs()),
        "energy balance off by {balance:e} (work {work})"
    );
    assert!(work.abs() > 1e-2, "the test must do work to mean something");
}

#[test]
fn bad_inputs_are_errors() {
    let robot = puma();
    let mut data = robot.dynamics_data();
    assert!(
        robot
            .inverse_dynamics(
                &[0.0; 5],
                &[0.0; 6],
                &[0.0; 6],
                None,
                DynamicsOptions::default(),
                &mut data
            )
            .is_err()
    );
    let mut q = QN;
    q[2] = f64::NAN;
    let e = robot.gravity_torques(&q, &mut data).unwrap_err().to_string();
    assert!(e.contains("non-finite"), "{e}");
}

/// RTB `test_friction`: RevoluteDH(B = 3, G = 2, Tc = [2, -1]) x 4 at qd = [1, 2, 3, 4] gives
/// friction = -|G|(B|G| qd + Tc) = [-16, -28, -40, -52]: the torque friction applies, the
/// negative of the torque the joint must supply, which is what ours returns.
#[test]
fn friction_matches_rtb() {
    let drive = JointDrive::from_motor(2.0, 0.0, 3.0, [2.0, -1.0]);
    let ours: Vec<f64> = [1.0, 2.0, 3.0, 4.0].iter().map(|&v| -drive.friction(v)).collect();
    assert_vec(&ours, &[-16.0, -28.0, -40.0, -52.0], 1e-12, "friction");
    assert_eq!(drive.friction(0.0), 0.0);
    // qd = -1: -|G|(B|G| qd + Tc-) = -2 (3 * 2 * (-1) - 1) = 14
    assert_eq!(-drive.friction(-1.0), 14.0);
}

/// W(q, qd, qdd) chi = Gamma for random parameters, with rotor inertia, friction and offsets.
#[test]
fn regressor_times_parameters_is_the_inverse_dynamics() {
    use kinesight_robot::dynamics::RegressorLayout;
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    for name in ["puma560", "rx90", "panda", "planar2r"] {
        let base = description::load(name).unwrap();
        for layout in
            [RegressorLayout::default(), RegressorLayout { offset: true, ..Default::default() }]
        {
            for _ in 0..50 {
                let mut robot = randomised(&base, &mut rng);
                for joint in robot.joints_mut() {
                    joint.drive.offset =
                        if layout.offset { rng.random_range(-1.0..1.0) } else { 0.0 };
                }
                let n = robot.dof();
                let mut data = robot.dynamics_data();
                let mut w = robot.regressor_matrix(layout);
                let q = random_vec(n, 3.0, &mut rng);
                let qd = random_vec(n, 2.0, &mut rng);
                let qdd = random_vec(n, 5.0, &mut rng);
                robot.regressor(&q, &qd, &qdd, layout, &mut data, &mut w).unwrap();
                let chi = DVector::from_vec(layout.parameters(&robot));
                let tau = robot
                    .inverse_dynamics(&q, &qd, &qdd, None, DynamicsOptions::default(), &mut data)
                    .unwrap();
                let diff = (&w * &chi - tau).abs().max();
                assert!(diff < 1e-10, "{name}: |W chi - tau| = {diff:e}");
            }
        }
    }
}
