//! Dexterity measures (section 3.6, digest B.6): the planar 2R reference table B.6.4, isotropy,
//! the book's [3.33] vectors as right singular vectors, RTB's Puma 560 manipulability values
//! (anchors 2.3), and the rank drops of the RX-90 (section 1.3.1.4).

// The tables are quoted digit for digit from the ch. 2-3 digest (B.6.4), not approximations of
// std's constants.
#![allow(clippy::approx_constant)]

use std::f64::consts::{FRAC_PI_2, PI, SQRT_2};

use kinesight_robot::dexterity::{
    asada, characteristic_length, condition_number, determinant, force_ellipsoid,
    force_manipulability, gram_determinant, inverse_condition_number, lowest_singular_value,
    manipulability, measures, rank, singular_values, velocity_ellipsoid,
};
use kinesight_robot::{Frame, JointType, MdhParameters, Robot, description};
use kinesight_spatial::Pose;
use nalgebra::{DMatrix, Matrix2, Translation3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A planar 2R with link lengths l1, l2 (the tool point at the end of link 2).
fn planar_2r(l1: f64, l2: f64) -> Robot {
    Robot::from_mdh(
        "2R",
        &[
            (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(0.0, l1, 0.0, 0.0)),
        ],
    )
    .with_tool(Pose::from_parts(Translation3::new(l2, 0.0, 0.0), nalgebra::Rotation3::identity()))
}

/// The 2 x 2 positional Jacobian [3.28] (rows x, y) projected in `frame`.
fn jacobian_2r(robot: &Robot, q: &[f64], frame: Frame) -> Matrix2<f64> {
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(q, &mut data, frame).unwrap();
    Matrix2::new(j[(0, 0)], j[(0, 1)], j[(1, 0)], j[(1, 1)])
}

/// Table B.6.4 (L1 = L2 = 1): theta2 (deg), sigma1, sigma2, k, w.
const TABLE: [(f64, f64, f64, f64, f64); 8] = [
    (0.0, 2.236067977, 0.0, f64::INFINITY, 0.0),
    (30.0, 2.163010912, 0.231159259, 9.357232409, 0.5),
    (60.0, 1.950070675, 0.444099496, 4.391067076, 0.866025404),
    (90.0, 1.618033989, 0.618033989, 2.618033989, 1.0),
    (120.0, 1.224744871, 0.707106781, 1.732050808, 0.866025404),
    (135.0, 1.073132185, 0.658918623, 1.628626280, 0.707106781),
    (150.0, 1.011804635, 0.494166544, 2.047497238, 0.5),
    (180.0, 1.0, 0.0, f64::INFINITY, 0.0),
];

#[test]
fn planar_2r_table_b_6_4() {
    let shipped = description::load("planar2r").unwrap();
    for robot in [shipped, planar_2r(1.0, 1.0)] {
        for (deg, s1, s2, k, w) in TABLE {
            for theta1 in [0.0, 0.7, -2.0, 3.0] {
                let j = jacobian_2r(&robot, &[theta1, deg.to_radians()], Frame::World);
                let sigma = singular_values(&j);
                assert!((sigma[0] - s1).abs() < 1e-9, "{deg} deg: sigma1 {}", sigma[0]);
                assert!((sigma[1] - s2).abs() < 1e-9, "{deg} deg: sigma2 {}", sigma[1]);
                assert!((manipulability(&j) - w).abs() < 1e-9, "{deg} deg: w");
                // w = |det J| = L1 L2 |S2| [3.26]/[3.34]
                assert!((determinant(&j).unwrap().abs() - w).abs() < 1e-9);
                assert!((gram_determinant(&j) - w * w).abs() < 1e-9);
                let kk = condition_number(&j);
                if k.is_finite() {
                    assert!((kk - k).abs() < 1e-8, "{deg} deg: k {kk}");
                    assert!((force_manipulability(&j) - 1.0 / w).abs() < 1e-8);
                    assert!((inverse_condition_number(&j) - 1.0 / k).abs() < 1e-9);
                    assert_eq!(rank(&j, None), 2);
                } else {
                    assert!(kk > 1e12, "{deg} deg: k {kk}");
                    assert_eq!(rank(&j, None), 1);
                }
                assert!((lowest_singular_value(&j) - s2).abs() < 1e-9);
                // the same values in frame 2 (2J = Rz(-(t1 + t2)) J, [3.29])
                let j2 = jacobian_2r(&robot, &[theta1, deg.to_radians()], Frame::Link(2));
                let book =
                    Matrix2::new(deg.to_radians().sin(), 0.0, 1.0 + deg.to_radians().cos(), 1.0);
                assert!((j2 - book).abs().max() < 1e-12, "[3.29] at {deg} deg: {j2}");
                let sigma2 = singular_values(&j2);
                assert!((sigma2 - &sigma).abs().max() < 1e-12);
            }
        }
    }
}

#[test]
fn planar_2r_optima() {
    let robot = planar_2r(1.0, 1.0);
    // the minimum k is phi at 131.81 deg, the maximum sigma_min 0.7071 at 120 deg
    let (mut best_k, mut best_k_at) = (f64::INFINITY, 0.0);
    let (mut best_s, mut best_s_at) = (0.0, 0.0);
    for i in 1..18000 {
        let t2 = (i as f64 * 0.01).to_radians();
        let j = jacobian_2r(&robot, &[0.3, t2], Frame::World);
        let m = measures(&j);
        if m.condition_number < best_k {
            (best_k, best_k_at) = (m.condition_number, t2.to_degrees());
        }
        if m.lowest_singular_value > best_s {
            (best_s, best_s_at) = (m.lowest_singular_value, t2.to_degrees());
        }
    }
    assert!(
        (best_k - 1.618034).abs() < 1e-6 && (best_k_at - 131.81).abs() < 0.01,
        "{best_k} at {best_k_at}"
    );
    assert!(
        (best_s - 0.7071068).abs() < 1e-7 && (best_s_at - 120.0).abs() < 0.01,
        "{best_s} at {best_s_at}"
    );
    // w(r) = (r / 2) sqrt(4 - r^2): maximal (1) at r = sqrt(2), i.e. theta2 = 90 deg
    for t2 in [0.3, 1.0, 2.0, 2.8] {
        let r = (2.0 + 2.0 * f64::cos(t2)).sqrt();
        let w = manipulability(&jacobian_2r(&robot, &[0.0, t2], Frame::World));
        assert!((w - r / 2.0 * (4.0 - r * r).sqrt()).abs() < 1e-12);
    }
}

/// Isotropy (digest B.6.2, with the corrected ratio L2 = (sqrt 2 / 2) L1): k = 1 at 135 deg.
#[test]
fn planar_2r_isotropic_configuration() {
    let robot = planar_2r(1.0, SQRT_2 / 2.0);
    let j = jacobian_2r(&robot, &[0.4, 135f64.to_radians()], Frame::World);
    let sigma = singular_values(&j);
    assert!((sigma[0] - SQRT_2 / 2.0).abs() < 1e-12 && (sigma[1] - SQRT_2 / 2.0).abs() < 1e-12);
    assert!((condition_number(&j) - 1.0).abs() < 1e-12);
    // w is half the maximum of the L1 = L2 = 1 arm
    assert!((manipulability(&j) - 0.5).abs() < 1e-12);
    // the book's literal L1 = (sqrt 2 / 2) L2 is not isotropic: k = 2.618
    let literal = planar_2r(SQRT_2 / 2.0, 1.0);
    let k = condition_number(&jacobian_2r(&literal, &[0.0, 135f64.to_radians()], Frame::World));
    assert!((k - 2.618).abs() < 1e-3, "{k}");
}

/// The book's "main axes" [3.33] are the right singular vectors V of 2J, not the ellipse axes U.
#[test]
fn book_vectors_3_33_are_the_right_singular_vectors() {
    let robot = planar_2r(1.0, 1.0);
    let (l1, l2) = (1.0f64, 1.0f64);
    for t2 in [0.3f64, 1.0, 1.7, 2.5, -1.2] {
        let j2 = jacobian_2r(&robot, &[0.2, t2], Frame::Link(2));
        let svd = nalgebra::SVD::new(j2, true, true);
        let (s1, s2) = (svd.singular_values[0], svd.singular_values[1]);
        let sign = (l2 + l1 * t2.cos()).signum();
        let d = s1 * s1 - s2 * s2;
        let v1 = nalgebra::Vector2::new(
            sign * ((s1 * s1 - l2 * l2) / d).sqrt(),
            ((l2 * l2 - s2 * s2) / d).sqrt(),
        );
        let v2 = nalgebra::Vector2::new(
            -sign * ((l2 * l2 - s2 * s2) / d).sqrt(),
            ((s1 * s1 - l2 * l2) / d).sqrt(),
        );
        let v_t = svd.v_t.unwrap();
        let u = svd.u.unwrap();
        let parallel = |a: &nalgebra::Vector2<f64>, b: nalgebra::Vector2<f64>| {
            (a.dot(&b).abs() - 1.0).abs() < 1e-9
        };
        assert!(parallel(&v1, v_t.row(0).transpose()), "t2 = {t2}: v1 = {v1:?}");
        assert!(parallel(&v2, v_t.row(1).transpose()), "t2 = {t2}: v2 = {v2:?}");
        // the ellipse axes are the columns of U, which differ
        assert!(!parallel(&v1, u.column(0).into_owned()));
        let ellipse = velocity_ellipsoid(&j2);
        for i in 0..2 {
            let axis = nalgebra::Vector2::new(ellipse.axes[(0, i)], ellipse.axes[(1, i)]);
            assert!(parallel(&axis, u.column(i).into_owned()));
        }
        if t2 == 1.0 {
            // digest example: v1 = (0.88309, 0.46920), U[:, 0] = +-(0.37633, 0.92649)
            assert!((v1 - nalgebra::Vector2::new(0.88309, 0.46920)).amax() < 1e-5);
            let axis = nalgebra::Vector2::new(ellipse.axes[(0, 0)], ellipse.axes[(1, 0)]);
            assert!(parallel(&axis, nalgebra::Vector2::new(0.37633, 0.92649).normalize()));
            assert!((axis.x.abs() - 0.37633).abs() < 1e-5);
        }
    }
}

#[test]
fn ellipsoids_from_the_svd() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for name in ["rx90", "panda", "planar3r"] {
        let robot = description::load(name).unwrap();
        let mut data = robot.kinematics_data();
        for _ in 0..50 {
            let q: Vec<f64> = (0..robot.dof()).map(|_| rng.random_range(-2.0..2.0)).collect();
            let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
            let v = velocity_ellipsoid(&j);
            let f = force_ellipsoid(&j);
            assert_eq!(v.axes.shape(), (6, 6));
            assert!((v.axes.transpose() * &v.axes - DMatrix::identity(6, 6)).amax() < 1e-12);
            // J J^T = U diag(sigma^2) U^T
            let jd = DMatrix::from_fn(6, robot.dof(), |r, c| j[(r, c)]);
            let jjt = &jd * jd.transpose();
            let rebuilt =
                &v.axes * DMatrix::from_diagonal(&v.semi_axes.map(|s| s * s)) * v.axes.transpose();
            assert!((rebuilt - &jjt).amax() < 1e-12 * jjt.amax().max(1.0), "{name}");
            assert_eq!(f.axes, v.axes);
            for i in 0..6 {
                assert!(
                    (f.semi_axes[i] * v.semi_axes[i] - 1.0).abs() < 1e-12 || v.semi_axes[i] < 1e-12,
                    "{name}"
                );
            }
            // semi-axes descend
            assert!(v.semi_axes.as_slice().windows(2).all(|w| w[0] >= w[1]));
            if robot.dof() < 6 {
                // a 6 x 3 Jacobian: three zero semi-axes, and w = 0
                assert!(v.semi_axes.rows(3, 3).amax() < 1e-12);
                assert_eq!(manipulability(&j), 0.0);
            }
        }
    }
}

/// RTB `Puma560().manipulability(qn)`: Yoshikawa on the full 6x6 jacob0 = 0.0786, on its three
/// translational rows 0.111181 and on its three rotational rows 2.44949; Asada (from RTB's
/// `inertia(qn)`, motor inertia included) 0.0044, 0.2094 and 0.1716.
#[test]
fn rtb_puma560_manipulability_at_qn() {
    let robot = description::load("puma560").unwrap();
    let qn = [0.0, PI / 4.0, PI, 0.0, PI / 4.0, 0.0];
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(&qn, &mut data, Frame::Base).unwrap().clone();
    let yoshikawa = manipulability(&j);
    let trans = manipulability(&j.fixed_rows::<3>(0));
    let rot = manipulability(&j.fixed_rows::<3>(3));
    println!("Puma qn: Yoshikawa {yoshikawa:.6}, trans {trans:.6}, rot {rot:.6}");
    assert!((yoshikawa - 0.0786).abs() < 5e-5, "{yoshikawa}");
    assert!((trans - 0.111181).abs() < 5e-7, "{trans}");
    assert!((rot - 2.44949).abs() < 5e-6, "{rot}");
    #[rustfmt::skip]
    let inertia = DMatrix::from_row_slice(6, 6, &[
        3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000,
        -0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000,
        0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000,
        -0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000,
        0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000,
        -0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941]);
    let all = asada(&j, &inertia, 0..6);
    let a_trans = asada(&j, &inertia, 0..3);
    let a_rot = asada(&j, &inertia, 3..6);
    println!("Puma qn: Asada {all:.6}, trans {a_trans:.6}, rot {a_rot:.6}");
    // the inertia matrix is only known to 4 decimals
    assert!((all - 0.0044).abs() < 1e-4, "{all}");
    assert!((a_trans - 0.2094).abs() < 1e-3, "{a_trans}");
    assert!((a_rot - 0.1716).abs() < 1e-3, "{a_rot}");
    // asada(qz) = 0: qz is singular
    let jz = robot.jacobian(&[0.0; 6], &mut data, Frame::Base).unwrap().clone();
    assert_eq!(asada(&jz, &inertia, 0..6), 0.0);
}

/// RX-90: det(3J6) at the book's q, and the rank drops to 5 at C3 = 0, S23 RL4 - C2 D3 = 0 and
/// S5 = 0 (section 1.3.1.4), in any projection frame.
#[test]
fn rx90_rank_and_singularities() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    let q = [0.1, -0.5, 0.8, 0.3, 0.6, -0.2];
    let j3 = robot.jacobian(&q, &mut data, Frame::Link(3)).unwrap().clone();
    assert!((determinant(&j3).unwrap() - 0.020865586178478626).abs() < 1e-12);
    assert!((manipulability(&j3) - 0.020865586178478626).abs() < 1e-12);
    assert_eq!(rank(&j3, None), 6);
    let singular = [
        // (with D3 = RL4, q3 = +pi/2 is also a shoulder singularity: S23 = C2)
        ("elbow C3 = 0", [0.1, -0.5, -FRAC_PI_2, 0.3, 0.6, -0.2]),
        ("shoulder", [0.1, 0.3, FRAC_PI_2 - 0.6, 0.3, 0.6, -0.2]),
        ("wrist S5 = 0", [0.1, -0.5, 0.8, 0.3, 0.0, -0.2]),
    ];
    for (what, q) in singular {
        for frame in [Frame::Base, Frame::Link(3), Frame::Tool] {
            let j = robot.jacobian(&q, &mut data, frame).unwrap().clone();
            assert_eq!(rank(&j, None), 5, "{what} in {frame:?}");
            assert!(manipulability(&j) < 1e-14, "{what}");
            assert!(lowest_singular_value(&j) < 1e-14, "{what}");
            assert!(condition_number(&j) > 1e13, "{what}");
            assert!(rank(&j, Some(1e-3)) == 5);
        }
    }
}

/// Characteristic length: k(L) is minimal at the returned L, and L scales with the robot.
#[test]
fn characteristic_length_minimises_the_condition_number() {
    let robot = description::load("rx90").unwrap();
    let scaled = Robot::from_mdh(
        "rx90 x2",
        &[
            (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(FRAC_PI_2, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(0.0, 0.9, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(-FRAC_PI_2, 0.0, 0.0, 0.9)),
            (JointType::Revolute, MdhParameters::new(FRAC_PI_2, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(-FRAC_PI_2, 0.0, 0.0, 0.0)),
        ],
    );
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for _ in 0..30 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-2.0..2.0)).collect();
        let j = robot.jacobian(&q, &mut data, Frame::Tool).unwrap().clone();
        if lowest_singular_value(&j) < 1e-2 {
            continue;
        }
        let best = characteristic_length(&j, 3);
        let k_at = |l: f64| {
            let mut m = DMatrix::from_fn(6, 6, |r, c| j[(r, c)]);
            for r in 0..3 {
                m.row_mut(r).scale_mut(1.0 / l);
            }
            condition_number(&m)
        };
        assert!((k_at(best.length) - best.condition_number).abs() < 1e-9 * best.condition_number);
        for factor in [0.9, 0.99, 1.01, 1.1, 10.0, 0.1] {
            assert!(
                k_at(best.length * factor) >= best.condition_number * (1.0 - 1e-9),
                "L = {best:?}"
            );
        }
        assert!(best.condition_number <= condition_number(&j) + 1e-9);
        // the same configuration of an arm twice the size: L doubles, k is unchanged
        let j2 = scaled.jacobian(&q, &mut scaled.kinematics_data(), Frame::Tool).unwrap().clone();
        let best2 = characteristic_length(&j2, 3);
        assert!(
            (best2.condition_number - best.condition_number).abs() < 1e-6 * best.condition_number
        );
        assert!((best2.length / best.length - 2.0).abs() < 1e-4, "{best:?} {best2:?}");
    }
    // singular everywhere: k infinite
    let j = robot.jacobian(&[0.0; 6], &mut data, Frame::Tool).unwrap().clone();
    assert!(characteristic_length(&j, 3).condition_number > 1e12);
}
