//! The inverse kinematic model (section 1.3.2): regular inverse [1.35], block-triangular inverse
//! [1.37] and Example 1.6's closed-form 3J6^-1, pseudo-inverse [1.38] against an SVD, the
//! null-space terms [1.39]-[1.41] and damped least squares; the tests of the ch. 1 digest.

use kinesight_robot::ikm::{
    InverseKinematics, PseudoInverse, block_triangular_inverse, joint_limit_distance,
    joint_limit_gradient, rx90_inverse_jacobian_link3, solve_regular,
};
use kinesight_robot::{Frame, Robot, RobotError, description};
use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const Q_BOOK: [f64; 6] = [0.1, -0.5, 0.8, 0.3, 0.6, -0.2];

fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| match j.limits {
            Some(l) => rng.random_range(l.lower..=l.upper),
            None => rng.random_range(-3.1..3.1),
        })
        .collect()
}

fn random_vector6(rng: &mut ChaCha8Rng) -> Vector6<f64> {
    Vector6::from_fn(|_, _| rng.random_range(-1.0..1.0))
}

fn dmatrix(j: &Matrix6xX<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(6, j.ncols(), |r, c| j[(r, c)])
}

/// J qdot for a joint slice.
fn apply(j: &Matrix6xX<f64>, qdot: &[f64]) -> Vector6<f64> {
    j * DVector::from_column_slice(qdot)
}

#[test]
fn pseudo_inverse_matches_an_svd_pseudo_inverse() {
    for name in ["rx90", "puma560", "panda", "planar2r", "planar3r"] {
        let robot = description::load(name).unwrap();
        let mut data = robot.kinematics_data();
        let mut pinv = PseudoInverse::new(robot.dof());
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            let q = random_q(&robot, &mut rng);
            let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
            let jd = dmatrix(&j);
            let svd = jd.clone().svd(false, false);
            let sigma = &svd.singular_values;
            // skip near-singular draws, where the threshold decides the answer
            if sigma.min() < 1e-3 * sigma.max() {
                continue;
            }
            let reference = jd.pseudo_inverse(1e-12).unwrap();
            let ours = pinv.compute(&j).unwrap();
            let scale = reference.amax();
            let diff = (DMatrix::from_fn(robot.dof(), 6, |r, c| ours[(r, c)]) - &reference).amax();
            worst = worst.max(diff / scale);
            assert_eq!(pinv.rank(), robot.dof().min(6), "{name}");
            for i in 0..sigma.len() {
                assert!((pinv.singular_values()[i] - sigma[i]).abs() < 1e-7 * sigma[0], "{name}");
            }
        }
        println!("{name}: max relative |J+ - svd pinv| = {worst:e}");
        assert!(worst < 1e-8, "{name}: {worst:e}");
    }
}

/// J (I - J^+ J) = 0 and the null-space term leaves J qdot unchanged ([1.39], digest tests).
#[test]
fn null_space_projection_leaves_the_task_unchanged() {
    let robot = description::load("panda").unwrap();
    let n = robot.dof();
    let mut data = robot.kinematics_data();
    let mut ikm = InverseKinematics::new(n);
    let mut projector = DMatrix::zeros(n, n);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..500 {
        let q = random_q(&robot, &mut rng);
        let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
        // J^+ from J J^T has a relative error of about eps k^2 (k = sigma_max / sigma_min):
        // keep to k < 1e3 for 1e-10 tolerances
        let sigma = dmatrix(&j).svd(false, false).singular_values;
        if sigma.min() < 1e-3 * sigma.max() {
            continue;
        }
        ikm.null_space_projector(&j, &mut projector).unwrap();
        let jp = dmatrix(&j) * &projector;
        assert!(jp.amax() < 1e-10, "J (I - J+ J) = {:e}", jp.amax());
        // the projector is symmetric and idempotent
        assert!((&projector * &projector - &projector).amax() < 1e-10);
        assert!((&projector - projector.transpose()).amax() < 1e-10);

        let xdot = random_vector6(&mut rng);
        let z: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut plain = vec![0.0; n];
        let mut with_z = vec![0.0; n];
        ikm.solve(&j, &xdot, &mut plain).unwrap();
        ikm.solve_with_null_space(&j, &xdot, &z, &mut with_z).unwrap();
        assert!((apply(&j, &plain) - xdot).amax() < 1e-10);
        assert!((apply(&j, &with_z) - apply(&j, &plain)).amax() < 1e-10);
        // with_z - plain is the projection of z
        let expected = &projector * DVector::from_column_slice(&z);
        for k in 0..n {
            assert!((with_z[k] - plain[k] - expected[k]).abs() < 1e-10);
        }
        // J^+ xdot is the minimum-norm solution
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        assert!(norm(&plain) <= norm(&with_z) + 1e-12);
    }
}

/// [1.40] with phi = ||q - q_mid||^2 and alpha < 0: the self-motion decreases phi, alpha > 0
/// increases it, and the end effector stays put.
#[test]
fn gradient_projection_decreases_the_joint_limit_criterion() {
    let robot = description::load("panda").unwrap();
    let n = robot.dof();
    let mut data = robot.kinematics_data();
    let mut ikm = InverseKinematics::new(n);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for alpha in [-0.5, 0.5] {
        for _ in 0..20 {
            let mut q = random_q(&robot, &mut rng);
            // stay away from the limits so that alpha > 0 does not run into them
            for (v, j) in q.iter_mut().zip(robot.joints()) {
                let l = j.limits.unwrap();
                *v = l.middle() + 0.5 * (*v - l.middle());
            }
            let start = robot.tool_pose(&q).unwrap();
            let mut phi = joint_limit_distance(&robot, &q).unwrap();
            let (mut grad, mut qdot) = (vec![0.0; n], vec![0.0; n]);
            let dt = 0.01;
            for _ in 0..100 {
                let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
                joint_limit_gradient(&robot, &q, &mut grad).unwrap();
                ikm.solve_with_gradient(&j, &Vector6::zeros(), alpha, &grad, &mut qdot).unwrap();
                for (v, d) in q.iter_mut().zip(&qdot) {
                    *v += dt * d;
                }
                let next = joint_limit_distance(&robot, &q).unwrap();
                if alpha < 0.0 {
                    assert!(next <= phi + 1e-12, "phi rose from {phi} to {next}");
                } else {
                    assert!(next >= phi - 1e-12, "phi fell from {phi} to {next}");
                }
                phi = next;
            }
            let end = robot.tool_pose(&q).unwrap();
            // first-order integration of a self-motion: the pose drifts by O(dt^2) per step
            assert!(kinesight_spatial::pose_error(&start, &end).norm() < 1e-2);
        }
    }
}

/// At the RX-90 wrist singularity (S5 = 0) J^+ reproduces a velocity in Im(J) exactly and gives
/// qdot = 0 for one in Im(J)^perp (digest 1.3.2.3).
#[test]
fn pseudo_inverse_at_the_wrist_singularity() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    let mut ikm = InverseKinematics::new(6);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..100 {
        let mut q = random_q(&robot, &mut rng);
        q[4] = 0.0;
        let j = robot.jacobian(&q, &mut data, Frame::Base).unwrap().clone();
        let mut qdot = [0.0; 6];
        assert!(matches!(
            solve_regular(&j, &Vector6::zeros(), &mut qdot),
            Err(RobotError::Singular(_))
        ));
        let svd = dmatrix(&j).svd(true, false);
        let u = svd.u.unwrap();
        assert!(svd.singular_values[5] < 1e-12 * svd.singular_values[0]);
        // skip draws that are also close to the elbow or shoulder singularity (a second small
        // singular value), where J^+ from J J^T loses accuracy (relative error ~ eps k^2)
        if svd.singular_values[4] < 1e-2 * svd.singular_values[0] {
            continue;
        }
        // Im(J)
        let qdot_any: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let in_image = apply(&j, &qdot_any);
        ikm.solve(&j, &in_image, &mut qdot).unwrap();
        assert_eq!(ikm.pseudo_inverse().rank(), 5);
        assert!((apply(&j, &qdot) - in_image).amax() < 1e-10, "not reproduced");
        // Im(J)^perp: the left singular vector of the zero singular value
        let perp = Vector6::from_fn(|r, _| u[(r, 5)]);
        ikm.solve(&j, &perp, &mut qdot).unwrap();
        assert!(qdot.iter().all(|v| v.abs() < 1e-10), "{qdot:?}");
        // a mix: J qdot is the projection onto Im(J)
        ikm.solve(&j, &(in_image + perp * 0.3), &mut qdot).unwrap();
        assert!((apply(&j, &qdot) - in_image).amax() < 1e-10);
    }
}

#[test]
fn regular_inverse_solves_the_square_case() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut ikm = InverseKinematics::new(6);
    for _ in 0..500 {
        let q = random_q(&robot, &mut rng);
        let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
        if dmatrix(&j).svd(false, false).singular_values.min() < 1e-3 {
            continue;
        }
        let xdot = random_vector6(&mut rng);
        let mut qdot = [0.0; 6];
        solve_regular(&j, &xdot, &mut qdot).unwrap();
        assert!((apply(&j, &qdot) - xdot).amax() < 1e-10);
        // for a regular square J, J^+ = J^-1
        let mut qdot_pinv = [0.0; 6];
        ikm.solve(&j, &xdot, &mut qdot_pinv).unwrap();
        let scale = qdot.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for k in 0..6 {
            assert!((qdot[k] - qdot_pinv[k]).abs() < 1e-8 * scale);
        }
    }
    // a 7-dof Jacobian is not square
    let panda = description::load("panda").unwrap();
    let mut data = panda.kinematics_data();
    let j = panda.jacobian(&[0.1; 7], &mut data, Frame::World).unwrap().clone();
    let mut qdot = [0.0; 7];
    assert!(matches!(
        solve_regular(&j, &Vector6::zeros(), &mut qdot),
        Err(RobotError::DofMismatch { .. })
    ));
}

/// Example 1.6: the closed-form 3J6^-1 (with (6,6) = S4/S5) equals the numeric inverse of 3J6,
/// and so does the block-triangular inverse [1.37].
#[test]
fn example_1_6_closed_form_inverse_matches_the_numeric_one() {
    let robot = description::load("rx90").unwrap();
    let mut data = robot.kinematics_data();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut checked = 0;
    let mut qs: Vec<Vec<f64>> = vec![Q_BOOK.to_vec()];
    qs.extend((0..1000).map(|_| random_q(&robot, &mut rng)));
    for q in qs {
        let j3 = robot.jacobian(&q, &mut data, Frame::Link(3)).unwrap();
        let j3: Matrix6<f64> = j3.fixed_columns::<6>(0).into_owned();
        let numeric = match j3.try_inverse() {
            Some(m) if j3.determinant().abs() > 1e-4 => m,
            _ => continue,
        };
        let closed = rx90_inverse_jacobian_link3(0.45, 0.45, &q).unwrap();
        let scale = numeric.amax();
        assert!((closed - numeric).amax() < 1e-10 * scale, "q = {q:?}");
        assert!((closed * j3 - Matrix6::identity()).amax() < 1e-9 * scale, "q = {q:?}");
        let block = block_triangular_inverse(&j3).unwrap();
        assert!((block - numeric).amax() < 1e-10 * scale, "q = {q:?}");
        checked += 1;
    }
    assert!(checked > 900, "{checked}");
    // the singular cases
    for q in [
        [0.1, -0.5, -std::f64::consts::FRAC_PI_2, 0.3, 0.6, -0.2], // C3 = 0
        [0.1, -0.5, 0.8, 0.3, 0.0, -0.2],                          // S5 = 0
        [0.1, 0.3, std::f64::consts::FRAC_PI_2 - 0.6, 0.3, 0.6, -0.2], // shoulder
    ] {
        assert!(matches!(
            rx90_inverse_jacobian_link3(0.45, 0.45, &q),
            Err(RobotError::Singular(_))
        ));
    }
    // with a tool offset the tool point is no longer the wrist centre: not block triangular
    let offset = kinesight_spatial::Pose::translation(0.0, 0.0, 0.1);
    let tooled = robot.clone().with_tool(offset);
    let j0 = tooled.jacobian(&Q_BOOK, &mut data, Frame::Base).unwrap();
    let j0: Matrix6<f64> = j0.fixed_columns::<6>(0).into_owned();
    assert!(matches!(block_triangular_inverse(&j0), Err(RobotError::Structure(_))));
}

/// Damped least squares: J^T (J J^T + lambda^2 I)^-1 xdot tends to J^+ xdot as lambda -> 0 at a
/// regular configuration and stays bounded at a singular one.
#[test]
fn damped_least_squares() {
    let robot = description::load("panda").unwrap();
    let mut data = robot.kinematics_data();
    let mut ikm = InverseKinematics::new(7);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        let q = random_q(&robot, &mut rng);
        let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
        if dmatrix(&j).svd(false, false).singular_values.min() < 1e-2 {
            continue;
        }
        let xdot = random_vector6(&mut rng);
        let (mut dls, mut pinv) = ([0.0; 7], [0.0; 7]);
        ikm.solve_damped(&j, &xdot, 1e-6, &mut dls).unwrap();
        ikm.solve(&j, &xdot, &mut pinv).unwrap();
        for k in 0..7 {
            assert!((dls[k] - pinv[k]).abs() < 1e-6 * (1.0 + pinv[k].abs()));
        }
        // larger damping: smaller joint velocities, larger task error
        let mut damped = [0.0; 7];
        ikm.solve_damped(&j, &xdot, 0.5, &mut damped).unwrap();
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(norm(&damped) < norm(&pinv));
    }
    // RX-90 at the wrist singularity: lambda = 0 fails, lambda > 0 gives a bounded answer
    let rx90 = description::load("rx90").unwrap();
    let mut data = rx90.kinematics_data();
    let j =
        rx90.jacobian(&[0.2, -0.3, 0.6, 0.4, 0.0, 0.1], &mut data, Frame::World).unwrap().clone();
    let mut ikm = InverseKinematics::new(6);
    let mut qdot = [0.0; 6];
    let xdot = Vector6::new(0.0, 0.0, 0.0, 0.3, -0.2, 0.5);
    assert!(matches!(ikm.solve_damped(&j, &xdot, 0.0, &mut qdot), Err(RobotError::Singular(_))));
    ikm.solve_damped(&j, &xdot, 0.05, &mut qdot).unwrap();
    assert!(qdot.iter().all(|v| v.abs() < 50.0), "{qdot:?}");
}

#[test]
fn inverse_kinematic_model_rejects_bad_input() {
    let robot = description::load("panda").unwrap();
    let mut data = robot.kinematics_data();
    let j = robot.jacobian(&[0.1; 7], &mut data, Frame::World).unwrap().clone();
    let mut ikm = InverseKinematics::new(6);
    let mut qdot = [0.0; 7];
    assert!(matches!(
        ikm.solve(&j, &Vector6::zeros(), &mut qdot),
        Err(RobotError::DofMismatch { .. })
    ));
    let mut ikm = InverseKinematics::new(7);
    assert!(matches!(
        ikm.solve(&j, &Vector6::repeat(f64::NAN), &mut qdot),
        Err(RobotError::NonFinite { .. })
    ));
    let mut bad = j.clone();
    bad[(0, 0)] = f64::INFINITY;
    assert!(matches!(
        ikm.solve(&bad, &Vector6::zeros(), &mut qdot),
        Err(RobotError::NonFinite { .. })
    ));
    assert!(matches!(
        ikm.solve_with_gradient(&j, &Vector6::zeros(), -1.0, &[0.0; 6], &mut qdot),
        Err(RobotError::DofMismatch { .. })
    ));
    // a zero Jacobian has rank 0 and J^+ = 0
    let mut pinv = PseudoInverse::new(7);
    let zero = pinv.compute(&Matrix6xX::zeros(7)).unwrap();
    assert_eq!(zero.amax(), 0.0);
    assert_eq!(pinv.rank(), 0);
}
