//! Direct geometric and kinematic models against external references: the book's Examples 1.2
//! and 1.5 (values re-derived in the ch. 1 digest), Peter Corke's Robotics Toolbox (anchors §2.3),
//! and finite differences.

// Reference tables are quoted digit for digit from the spec, not approximations of std's constants.
#![allow(clippy::approx_constant)]

use kinesight_robot::{Frame, Robot, description};
use kinesight_spatial::{Pose, rotation_error};
use nalgebra::{DMatrix, Matrix4, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn homogeneous(p: &Pose) -> Matrix4<f64> {
    p.to_homogeneous()
}

fn assert_close(actual: &DMatrix<f64>, expected: &DMatrix<f64>, tol: f64, what: &str) {
    assert_eq!(actual.shape(), expected.shape(), "{what}: shape");
    let diff = (actual - expected).abs().max();
    assert!(
        diff <= tol,
        "{what}: max |diff| = {diff:e} > {tol:e}\nactual {actual:.6}\nexpected {expected:.6}"
    );
}

fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| match j.limits {
            Some(l) => rng.random_range(l.lower..=l.upper),
            None => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        })
        .collect()
}

const Q_BOOK: [f64; 6] = [0.1, -0.5, 0.8, 0.3, 0.6, -0.2];

#[test]
fn rx90_forward_model_matches_example_1_2() {
    let robot = description::load("rx90").unwrap();
    // q = 0: 0T6 = [I | (D3, 0, RL4)]
    let t0 = robot.tool_pose(&[0.0; 6]).unwrap();
    let expected0 =
        Matrix4::new(1., 0., 0., 0.45, 0., 1., 0., 0., 0., 0., 1., 0.45, 0., 0., 0., 1.);
    assert!((homogeneous(&t0) - expected0).abs().max() < 1e-15);
    let t = robot.tool_pose(&Q_BOOK).unwrap();
    #[rustfmt::skip]
    let expected = Matrix4::new(
        0.6227260341, -0.2577057044, -0.7387828209, 0.2606195106,
        0.1119737319, 0.9638370086, -0.2418265993, 0.0261491731,
        0.7743863182, 0.0678674496, 0.6290626673, 0.2141599277,
        0.0, 0.0, 0.0, 1.0);
    assert!((homogeneous(&t) - expected).abs().max() < 1e-10);
}

/// Example 1.2's symbolic 0T6, evaluated independently of the chain product.
#[test]
fn rx90_forward_model_matches_symbolic_0t6() {
    let robot = description::load("rx90").unwrap();
    let (d3, rl4) = (0.45, 0.45);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for _ in 0..1000 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.2..3.2)).collect();
        let (s, c): (Vec<f64>, Vec<f64>) = q.iter().map(|v| v.sin_cos()).unzip();
        let (s1, s2, s4, s5, s6) = (s[0], s[1], s[3], s[4], s[5]);
        let (c1, c2, c4, c5, c6) = (c[0], c[1], c[3], c[4], c[5]);
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        #[rustfmt::skip]
        let expected = Matrix4::new(
            c1 * (c23 * (c4 * c5 * c6 - s4 * s6) - s23 * s5 * c6) - s1 * (s4 * c5 * c6 + c4 * s6),
            c1 * (-c23 * (c4 * c5 * s6 + s4 * c6) + s23 * s5 * s6) + s1 * (s4 * c5 * s6 - c4 * c6),
            -c1 * (c23 * c4 * s5 + s23 * c5) + s1 * s4 * s5,
            -c1 * (s23 * rl4 - c2 * d3),
            s1 * (c23 * (c4 * c5 * c6 - s4 * s6) - s23 * s5 * c6) + c1 * (s4 * c5 * c6 + c4 * s6),
            s1 * (-c23 * (c4 * c5 * s6 + s4 * c6) + s23 * s5 * s6) - c1 * (s4 * c5 * s6 - c4 * c6),
            -s1 * (c23 * c4 * s5 + s23 * c5) - c1 * s4 * s5,
            -s1 * (s23 * rl4 - c2 * d3),
            s23 * (c4 * c5 * c6 - s4 * s6) + c23 * s5 * c6,
            -s23 * (c4 * c5 * s6 + s4 * c6) - c23 * s5 * s6,
            -s23 * c4 * s5 + c23 * c5,
            c23 * rl4 + s2 * d3,
            0.0, 0.0, 0.0, 1.0);
        let t = robot.tool_pose(&q).unwrap();
        assert!((homogeneous(&t) - expected).abs().max() < 1e-12, "q = {q:?}");
    }
}

#[test]
fn rx90_jacobians_match_example_1_5() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    #[rustfmt::skip]
    let j0 = DMatrix::from_row_slice(6, 6, &[
        -0.0261491731, -0.2130900201, -0.4277537037, 0., 0., 0.,
        0.2606195106, -0.0213803173, -0.0429185276, 0., 0., 0.,
        0., 0.2619280599, -0.132984093, 0., 0., 0.,
        0., 0.0998334166, 0.0998334166, -0.2940438366, 0.3762853122, -0.7387828209,
        0., -0.9950041653, -0.9950041653, -0.0295027919, -0.9223786923, -0.2418265993,
        1., 0., 0., 0.9553364891, 0.0873321925, 0.6290626673]);
    let j = robot.jacobian(&Q_BOOK, &mut data, Frame::Base).unwrap().clone();
    assert_close(&DMatrix::from_iterator(6, 6, j.iter().copied()), &j0, 1e-9, "0J6");
    #[rustfmt::skip]
    let j3 = DMatrix::from_row_slice(6, 6, &[
        0., -0.1271897591, -0.45, 0., 0., 0.,
        0., 0.3135180192, 0., 0., 0., 0.,
        -0.2619280599, 0., 0., 0., 0., 0.,
        0.2955202067, 0., 0., 0., 0.2955202067, -0.5394235581,
        0.9553364891, 0., 0., 1., 0., 0.8253356149,
        0., 1., 1., 0., 0.9553364891, 0.1668632604]);
    let j = robot.jacobian(&Q_BOOK, &mut data, Frame::Link(3)).unwrap();
    let j = DMatrix::from_iterator(6, 6, j.iter().copied());
    assert_close(&j, &j3, 1e-9, "3J6");
    assert!((j.determinant() - 0.020865586178478626).abs() < 1e-12);
}

/// det(3J6) = -C3 D3 RL4 S5 (S23 RL4 - C2 D3) (section 1.3.1.4).
#[test]
fn rx90_jacobian_determinant_formula() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..1000 {
        let q = random_q(&robot, &mut rng);
        let j = robot.jacobian(&q, &mut data, Frame::Link(3)).unwrap();
        let det = DMatrix::from_iterator(6, 6, j.iter().copied()).determinant();
        let (d3, rl4) = (0.45, 0.45);
        let formula =
            -q[2].cos() * d3 * rl4 * q[4].sin() * ((q[1] + q[2]).sin() * rl4 - q[1].cos() * d3);
        assert!((det - formula).abs() < 1e-12, "q = {q:?}: {det} vs {formula}");
    }
}

/// Central differences of the forward model: the linear rows against dP/dq, the angular rows
/// against the rotation increment R(q + h) R(q - h)^T / 2h.
fn check_against_finite_differences(robot: &Robot, seed: u64) {
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 1e-6;
    for _ in 0..1000 {
        let q = random_q(robot, &mut rng);
        let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
        for k in 0..robot.dof() {
            let mut plus = q.clone();
            let mut minus = q.clone();
            plus[k] += h;
            minus[k] -= h;
            let tp = robot.tool_pose(&plus).unwrap();
            let tm = robot.tool_pose(&minus).unwrap();
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let w = rotation_error(&tp.rotation, &tm.rotation) / (2.0 * h);
            let fd = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
            let diff = (j.column(k) - fd).abs().max();
            assert!(diff < 1e-7, "{}: q = {q:?}, column {k}: |J - FD| = {diff:e}", robot.name);
        }
    }
}

#[test]
fn jacobians_match_finite_differences() {
    for (seed, name) in ["rx90", "puma560", "panda", "planar3r"].iter().enumerate() {
        check_against_finite_differences(&description::load(name).unwrap(), seed as u64);
    }
}

/// Peter Corke's RTB-Python Puma560 (anchors §2.3, 4 decimals): fkine(qz), fkine(qr), fkine(qn).
#[test]
fn puma560_forward_model_matches_rtb() {
    let robot = description::load("puma560").unwrap();
    let pi = std::f64::consts::PI;
    let qn = [0.0, pi / 4.0, pi, 0.0, pi / 4.0, 0.0];
    let t = robot.tool_pose(&qn).unwrap();
    #[rustfmt::skip]
    let expected = Matrix4::new(0., 0., 1., 0.5963, 0., 1., 0., -0.1501, -1., 0., 0., 0.6575, 0., 0., 0., 1.);
    assert!((homogeneous(&t) - expected).abs().max() < 5e-5, "{t}");
    let t = robot.tool_pose(&[0.0; 6]).unwrap();
    assert!((t.rotation.matrix() - nalgebra::Matrix3::identity()).abs().max() < 1e-12);
    assert!(
        (t.translation.vector - nalgebra::Vector3::new(0.4521, -0.1500, 1.1036)).abs().max() < 5e-5
    );
    let qr = [0.0, pi / 2.0, -pi / 2.0, 0.0, 0.0, 0.0];
    let t = robot.tool_pose(&qr).unwrap();
    assert!((t.rotation.matrix() - nalgebra::Matrix3::identity()).abs().max() < 1e-12);
    assert!(
        (t.translation.vector - nalgebra::Vector3::new(0.0203, -0.1500, 1.5354)).abs().max() < 5e-5
    );
}

/// RTB-Python `jacob0(qn)` for the Puma560 (anchors §2.3, 4 decimals).
#[test]
fn puma560_base_jacobian_matches_rtb() {
    let robot = description::load("puma560").unwrap();
    let pi = std::f64::consts::PI;
    let qn = [0.0, pi / 4.0, pi, 0.0, pi / 4.0, 0.0];
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(&qn, &mut data, Frame::Base).unwrap();
    #[rustfmt::skip]
    let expected = DMatrix::from_row_slice(6, 6, &[
        0.1501, 0.0144, 0.3197, 0., 0., 0.,
        0.5963, 0., 0., 0., 0., 0.,
        0., 0.5963, 0.2910, 0., 0., 0.,
        0., 0., 0., 0.7071, 0., 1.,
        0., -1., -1., 0., -1., 0.,
        1., 0., 0., -0.7071, 0., 0.]);
    assert_close(&DMatrix::from_iterator(6, 6, j.iter().copied()), &expected, 5e-5, "jacob0(qn)");
}

/// RTB-Python Panda ETS model (`test_Robot.py`, decimal = 6): fkine(q1) and jacob0(q1).
#[test]
fn panda_matches_rtb_ets_values() {
    let robot = description::load("panda").unwrap();
    let q1 = [1.4, 0.2, 1.8, 0.7, 0.1, 3.1, 2.9];
    let t = robot.tool_pose(&q1).unwrap();
    #[rustfmt::skip]
    let expected = Matrix4::new(
        -0.50827907, -0.57904589, 0.63746234, 0.44682295,
        0.83014553, -0.52639462, 0.18375824, 0.16168396,
        0.22915229, 0.62258699, 0.74824773, 0.96798113,
        0., 0., 0., 1.);
    assert!((homogeneous(&t) - expected).abs().max() < 1e-6, "{t}");
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(&q1, &mut data, Frame::Base).unwrap();
    #[rustfmt::skip]
    let expected = DMatrix::from_row_slice(6, 7, &[
        -1.61683957e-01, 1.07925929e-01, -3.41453006e-02, 3.35029257e-01, -1.07195463e-02, 1.03187865e-01, 0.,
        4.46822947e-01, 6.25741987e-01, 4.16474664e-01, -8.04745724e-02, 7.78257566e-02, -1.17720983e-02, 0.,
        0., -2.35276631e-01, -8.20187641e-02, -5.14076923e-01, -9.98040745e-03, -2.02626953e-01, 0.,
        1.29458954e-16, -9.85449730e-01, 3.37672585e-02, -6.16735653e-02, 6.68449878e-01, -1.35361558e-01, 6.37462344e-01,
        9.07021273e-18, 1.69967143e-01, 1.95778638e-01, 9.79165111e-01, 1.84470262e-01, 9.82748279e-01, 1.83758244e-01,
        1., -2.26036604e-17, 9.80066578e-01, -1.93473657e-01, 7.20517510e-01, -1.26028049e-01, 7.48247732e-01]);
    assert_close(&DMatrix::from_iterator(6, 7, j.iter().copied()), &expected, 1e-6, "jacob0(q1)");
}

/// RTB-Python Panda DH model (`models/DH/Panda.py`, 4 decimals): fkine([1..7]) and jacobe([1..7]).
#[test]
fn panda_matches_rtb_dh_values() {
    let robot = description::load("panda").unwrap();
    let q = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    let t = robot.tool_pose(&q).unwrap();
    #[rustfmt::skip]
    let expected = Matrix4::new(
        -0.8583, 0.1178, 0.4994, 0.1372,
        0.1980, 0.9739, 0.1106, 0.3246,
        -0.4734, 0.1938, -0.8593, 0.4436,
        0., 0., 0., 1.);
    assert!((homogeneous(&t) - expected).abs().max() < 5e-5, "{t}");
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(&q, &mut data, Frame::Tool).unwrap();
    #[rustfmt::skip]
    let expected = DMatrix::from_row_slice(6, 7, &[
        0.3058, 0.1315, -0.2364, -0.0323, 0.0018, 0.2095, 0.,
        0.0954, 0.0303, -0.0721, 0.1494, -0.0258, 0.0144, 0.,
        -0.1469, 0.3385, 0.0506, 0.0847, -0.0000, -0.0880, 0.,
        -0.4734, 0.8292, -0.0732, 0.8991, -0.2788, -0.0685, 0.,
        0.1938, 0.4271, 0.7224, 0.3461, -0.0191, 0.9976, 0.,
        -0.8593, -0.3605, 0.6876, -0.2679, -0.9602, 0.0000, 1.0000]);
    assert_close(
        &DMatrix::from_iterator(6, 7, j.iter().copied()),
        &expected,
        5e-5,
        "jacobe([1..7])",
    );
}

/// RTB `test_fkine` / `test_jacobe`: mixed prismatic and revolute standard-DH links.
#[test]
fn small_dh_chains_match_rtb() {
    use kinesight_robot::{DhParameters, JointType::*};
    let dh = |theta: f64, a: f64| DhParameters { theta, a, ..Default::default() };
    let robot = Robot::from_standard_dh(
        "rtb fkine",
        &[
            (Prismatic, dh(0., 0.)),
            (Revolute, dh(0., 0.)),
            (Prismatic, dh(2., 0.)),
            (Revolute, dh(0., 0.)),
        ],
    );
    let t = robot.tool_pose(&[1., 2., 3., 4.]).unwrap();
    #[rustfmt::skip]
    let expected = Matrix4::new(
        -0.14550003, -0.98935825, 0., 0.,
        0.98935825, -0.14550003, 0., 0.,
        0., 0., 1., 4.,
        0., 0., 0., 1.);
    assert!((homogeneous(&t) - expected).abs().max() < 1e-8, "{t}");

    let robot = Robot::from_standard_dh(
        "rtb jacobe",
        &[
            (Prismatic, dh(4., 0.)),
            (Revolute, dh(0., 2.)),
            (Prismatic, dh(2., 0.)),
            (Revolute, dh(0., 0.)),
        ],
    );
    let mut data = robot.kinematics_data();
    #[rustfmt::skip]
    let je = DMatrix::from_row_slice(6, 4, &[
        0., -0.5588, 0., 0., 0., 1.9203, 0., 0., 1., 0., 1., 0.,
        0., 0., 0., 0., 0., 0., 0., 0., 0., 1., 0., 1.]);
    let j = robot.jacobian(&[1., 2., 3., 4.], &mut data, Frame::Tool).unwrap();
    assert_close(&DMatrix::from_iterator(6, 4, j.iter().copied()), &je, 5e-5, "jacobe");
    let mut j0 = je.clone();
    j0[(0, 1)] = 0.5588;
    let j = robot.jacobian(&[1., 2., 3., 4.], &mut data, Frame::Base).unwrap();
    assert_close(&DMatrix::from_iterator(6, 4, j.iter().copied()), &j0, 5e-5, "jacob0");
}

/// Example 1.4: the planar 3R Jacobian in closed form.
#[test]
fn planar3r_jacobian_matches_example_1_4() {
    let robot = description::load("planar3r").unwrap();
    let (l1, l2, l3) = (1.0, 0.8, 0.5);
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100 {
        let q = random_q(&robot, &mut rng);
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let (s123, c123) = (q[0] + q[1] + q[2]).sin_cos();
        let j = robot.jacobian(&q, &mut data, Frame::Base).unwrap();
        let expected = [
            [-s1 * l1 - s12 * l2 - s123 * l3, -s12 * l2 - s123 * l3, -s123 * l3],
            [c1 * l1 + c12 * l2 + c123 * l3, c12 * l2 + c123 * l3, c123 * l3],
        ];
        for (r, row) in expected.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                assert!((j[(r, c)] - value).abs() < 1e-12);
            }
        }
        // the angular row about z is (1, 1, 1)
        assert!((j.row(5) - nalgebra::RowDVector::from_element(3, 1.0)).abs().max() < 1e-15);
    }
}
