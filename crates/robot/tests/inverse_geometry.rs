//! Inverse geometric models: the closed-form RX-90 IGM of Example 1.3 (8 branches of the ch. 1
//! digest, round trips, singular and unreachable cases, structure checks) and the numeric IGM
//! (convergence rates from random starts on the Puma 560 and the Panda, limits, unreachable
//! targets).

use std::f64::consts::{PI, TAU};

use kinesight_robot::igm::{Posture, Rx90Igm};
use kinesight_robot::ik::{Damping, IkOptions, IkSolver};
use kinesight_robot::{JointType, MdhParameters, Robot, RobotError, description};
use kinesight_spatial::{Pose, pose_error};
use nalgebra::{Rotation3, Translation3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const Q_BOOK: [f64; 6] = [0.1, -0.5, 0.8, 0.3, 0.6, -0.2];

/// The 8 solutions of the digest for Q_BOOK (D3 = RL4 = 0.45).
const DIGEST_SOLUTIONS: [[f64; 6]; 8] = [
    [0.1, -0.5, 0.8, 0.3, 0.6, -0.2],
    [0.1, -0.5, 0.8, 3.4415926536, -0.6, 2.9415926536],
    [0.1, 1.8707963268, 2.3415926536, 0.7257520346, 2.8874513556, 0.7595449839],
    [0.1, 1.8707963268, 2.3415926536, 3.8673446882, -2.8874513556, -2.3820476697],
    [3.2415926536, 1.2707963268, 0.8, -2.415840619, 2.8874513556, 0.7595449839],
    [3.2415926536, 1.2707963268, 0.8, 0.7257520346, -2.8874513556, -2.3820476697],
    [3.2415926536, -2.6415926536, 2.3415926536, -2.8415926536, 0.6, -0.2],
    [3.2415926536, -2.6415926536, 2.3415926536, 0.3, -0.6, 2.9415926536],
];

/// Largest |a_k - b_k| modulo 2 pi.
fn angle_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (x - y).rem_euclid(TAU);
            d.min(TAU - d)
        })
        .fold(0.0, f64::max)
}

/// Largest entry of |T_a - T_b| (homogeneous matrices).
fn pose_distance(a: &Pose, b: &Pose) -> f64 {
    (a.to_homogeneous() - b.to_homogeneous()).abs().max()
}

fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| match j.limits {
            Some(l) => rng.random_range(l.lower..=l.upper),
            None => rng.random_range(-PI..PI),
        })
        .collect()
}

fn rx90() -> Robot {
    description::load("rx90").unwrap()
}

// ------------------------------------------------------------------------------------------------
// closed-form RX-90 IGM (Example 1.3)

#[test]
fn rx90_igm_gives_the_eight_digest_solutions() {
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    assert_eq!((igm.d3(), igm.rl4()), (0.45, 0.45));
    let target = robot.tool_pose(&Q_BOOK).unwrap();
    let solutions = igm.solve(&target, &[0.0; 6]).unwrap();
    assert!(!solutions.shoulder_singular);
    assert_eq!(solutions.reachable_count(), 8);
    let mut matched = [false; 8];
    for expected in &DIGEST_SOLUTIONS {
        let hits: Vec<usize> =
            (0..8).filter(|&i| angle_distance(&solutions.branches[i].q, expected) < 1e-9).collect();
        assert_eq!(hits.len(), 1, "digest solution {expected:?} matched by branches {hits:?}");
        assert!(!matched[hits[0]]);
        matched[hits[0]] = true;
    }
    // branch 0 (theta1 = atan2(Py, Px), eps = +1, theta4) is the original configuration
    assert!(angle_distance(&solutions.branches[0].q, &Q_BOOK) < 1e-12);
    for (i, b) in solutions.branches.iter().enumerate() {
        assert!(pose_distance(&robot.tool_pose(&b.q).unwrap(), &target) < 1e-12, "branch {i}");
        assert_eq!(Posture::of_branch(i).branch(), i);
    }
}

/// Every branch reproduces T = FK(q) and the original q is among them, for 1000 random q within
/// the limits; also with non-trivial base and tool frames ([1.11]).
#[test]
fn rx90_igm_round_trips_on_random_poses() {
    let base = Pose::from_parts(
        Translation3::new(0.3, -0.2, 0.5),
        Rotation3::from_euler_angles(0.1, -0.2, 0.7),
    );
    let tool = Pose::from_parts(
        Translation3::new(0.0, 0.02, 0.15),
        Rotation3::from_euler_angles(0.0, 0.3, -0.4),
    );
    for robot in [rx90(), rx90().with_base(base).with_tool(tool)] {
        let igm = Rx90Igm::new(&robot).unwrap();
        let mut data = robot.kinematics_data();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut worst_pose: f64 = 0.0;
        for _ in 0..1000 {
            let q = random_q(&robot, &mut rng);
            let target = *robot.forward_kinematics(&q, &mut data).unwrap();
            let reference: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
            let solutions = igm.solve(&target, &reference).unwrap();
            assert_eq!(solutions.reachable_count(), 8, "q = {q:?}");
            let mut found = false;
            for b in &solutions.branches {
                let t = robot.forward_kinematics(&b.q, &mut data).unwrap();
                let d = pose_distance(t, &target);
                worst_pose = worst_pose.max(d);
                assert!(d < 1e-9, "q = {q:?}: branch {:?} misses the pose by {d:e}", b.q);
                found |= angle_distance(&b.q, &q) < 1e-9;
            }
            assert!(found, "q = {q:?} not among {:?}", solutions.branches.map(|b| b.q));
            // with q as the reference, the nearest valid branch is q itself
            let solutions = igm.solve(&target, &q).unwrap();
            let nearest = solutions.nearest(&q).expect("the original is valid");
            let qn = solutions.branches[nearest].q;
            assert!(qn.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9), "{qn:?} vs {q:?}");
        }
        assert!(worst_pose < 1e-12, "worst pose error {worst_pose:e}");
    }
}

#[test]
fn rx90_igm_branches_report_joint_limits() {
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    // theta5 = 2.0 rad (114.6 deg) is inside [-105, 120] deg, its wrist flip -2.0 is not
    let q = [0.2, -0.3, 0.5, 0.4, 2.0, 0.1];
    let target = robot.tool_pose(&q).unwrap();
    let solutions = igm.solve(&target, &q).unwrap();
    assert!(solutions.branches[0].within_limits);
    assert!(angle_distance(&solutions.branches[0].q, &q) < 1e-12);
    assert!(!solutions.branches[1].within_limits, "{:?}", solutions.branches[1]);
    for b in &solutions.branches {
        assert_eq!(b.within_limits, robot.within_limits(&b.q), "{b:?}");
    }
    assert!(solutions.valid_count() < 8);
    // representatives are the 2 pi-equivalents nearest the reference: q4 = 3.0 from -3.0 is -3.28
    let q = [0.2, -0.3, 0.5, 3.0, 0.7, -3.0];
    let target = robot.tool_pose(&q).unwrap();
    let reference = [0.2, -0.3, 0.5, -3.0, 0.7, 3.0];
    let nearest = igm.solve_nearest(&target, &reference).unwrap();
    assert!((nearest[3] - (3.0 - TAU)).abs() < 1e-12, "{nearest:?}");
    assert!((nearest[5] - (TAU - 3.0)).abs() < 1e-12, "{nearest:?}");
    assert!(pose_distance(&robot.tool_pose(&nearest).unwrap(), &target) < 1e-12);
}

/// Shoulder singularity: the wrist centre on z0 (S23 RL4 - C2 D3 = 0); theta1 is the reference's.
#[test]
fn rx90_igm_shoulder_singularity_uses_the_reference_theta1() {
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    // S(q2 + q3) = C(q2) with D3 = RL4: q3 = pi/2 - 2 q2
    let q = [0.4, 0.3, PI / 2.0 - 0.6, 0.5, 0.8, -0.3];
    let target = robot.tool_pose(&q).unwrap();
    let p = target.translation.vector;
    assert!(p.x.hypot(p.y) < 1e-15);
    for theta1 in [0.4, 1.3, -2.0] {
        let mut reference = q;
        reference[0] = theta1;
        let solutions = igm.solve(&target, &reference).unwrap();
        assert!(solutions.shoulder_singular);
        assert_eq!(solutions.reachable_count(), 8);
        for b in &solutions.branches {
            assert!(pose_distance(&robot.tool_pose(&b.q).unwrap(), &target) < 1e-12, "{b:?}");
            let d1 = angle_distance(&[b.q[0]], &[theta1]);
            let d1_flipped = angle_distance(&[b.q[0]], &[theta1 + PI]);
            assert!(d1 < 1e-12 || d1_flipped < 1e-12);
        }
        if theta1 == 0.4 {
            assert!(solutions.branches.iter().any(|b| angle_distance(&b.q, &q) < 1e-9));
        }
    }
}

/// Wrist singularity S5 = 0: theta4 is the reference's, theta6 completes theta4 + theta6.
#[test]
fn rx90_igm_wrist_singularity_keeps_the_reference_theta4() {
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    let q = [0.3, -0.4, 0.9, 0.7, 0.0, -0.5];
    let target = robot.tool_pose(&q).unwrap();
    for theta4 in [0.7, -1.0, 2.5] {
        let mut reference = q;
        reference[3] = theta4;
        let solutions = igm.solve(&target, &reference).unwrap();
        assert_eq!(solutions.reachable_count(), 8);
        let singular: Vec<bool> = solutions.branches.iter().map(|b| b.wrist_singular).collect();
        // the original shoulder/elbow (branches 0, 1) has S5 = 0; the others are regular
        assert!(singular[0] && singular[1], "{singular:?}");
        for b in &solutions.branches {
            assert!(pose_distance(&robot.tool_pose(&b.q).unwrap(), &target) < 1e-12, "{b:?}");
        }
        let b0 = solutions.branches[0].q;
        assert!(angle_distance(&[b0[3]], &[theta4]) < 1e-12);
        // theta4 + theta6 is what the pose fixes
        assert!(angle_distance(&[b0[3] + b0[5]], &[q[3] + q[5]]) < 1e-12);
        if theta4 == 0.7 {
            assert!(angle_distance(&b0, &q) < 1e-12);
        }
    }
}

#[test]
fn rx90_igm_reports_unreachable_targets() {
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    // the wrist centre is at most D3 + RL4 = 0.9 m from the shoulder
    let far = Pose::from_parts(Translation3::new(0.8, 0.3, 0.5), Rotation3::identity());
    let solutions = igm.solve(&far, &[0.0; 6]).unwrap();
    assert_eq!(solutions.reachable_count(), 0);
    assert_eq!(solutions.nearest(&[0.0; 6]), None);
    assert!(matches!(igm.solve_nearest(&far, &[0.0; 6]), Err(RobotError::Unreachable(_))));
    // the inner boundary: with D3 = RL4, every point but the origin's neighbourhood is reachable,
    // and the fully stretched arm sits on the outer boundary (discriminant 0 to rounding)
    let stretched = robot.tool_pose(&[0.2, -0.3, 0.0, 0.1, 0.5, 0.2]).unwrap();
    let solutions = igm.solve(&stretched, &[0.0; 6]).unwrap();
    assert_eq!(solutions.reachable_count(), 8);
    for b in &solutions.branches {
        assert!(pose_distance(&robot.tool_pose(&b.q).unwrap(), &stretched) < 1e-7, "{b:?}");
    }
    // bad input
    assert!(matches!(igm.solve(&far, &[0.0; 5]), Err(RobotError::DofMismatch { .. })));
    assert!(matches!(igm.solve(&far, &[f64::NAN; 6]), Err(RobotError::NonFinite { .. })));
}

#[test]
fn igm_rejects_robots_without_the_rx90_structure() {
    for name in ["puma560", "panda", "planar2r", "planar3r"] {
        let robot = description::load(name).unwrap();
        assert!(matches!(Rx90Igm::new(&robot), Err(RobotError::Structure(_))), "{name}");
    }
    let mut rows: Vec<(JointType, MdhParameters)> = [
        (0.0, 0.0, 0.0),
        (PI / 2.0, 0.0, 0.0),
        (0.0, 0.45, 0.0),
        (-PI / 2.0, 0.0, 0.45),
        (PI / 2.0, 0.0, 0.0),
        (-PI / 2.0, 0.0, 0.0),
    ]
    .iter()
    .map(|&(alpha, d, r)| (JointType::Revolute, MdhParameters::new(alpha, d, 0.0, r)))
    .collect();
    assert!(Rx90Igm::new(&Robot::from_mdh("rx90-like", &rows)).is_ok());
    let check = |rows: &[(JointType, MdhParameters)], needle: &str| match Rx90Igm::new(
        &Robot::from_mdh("variant", rows),
    ) {
        Err(RobotError::Structure(m)) => assert!(m.contains(needle), "{m:?} lacks {needle:?}"),
        other => panic!("expected a Structure error naming {needle:?}, got {other:?}"),
    };
    rows[1].1.d = 0.1;
    check(&rows, "joint 2: d");
    rows[1].1.d = 0.0;
    rows[4].1.alpha = -PI / 2.0;
    check(&rows, "joint 5: alpha");
    rows[4].1.alpha = PI / 2.0;
    rows[5].1.theta = 0.2;
    check(&rows, "joint 6: theta");
    rows[5].1.theta = 0.0;
    rows[2].0 = JointType::Prismatic;
    check(&rows, "joint 3 is not revolute");
    rows[2].0 = JointType::Revolute;
    rows[3].1.r = 0.0;
    check(&rows, "RL4");
}

// ------------------------------------------------------------------------------------------------
// numeric IGM

/// Runs `trials` random problems (target = FK(q_random within limits), start random within
/// limits); returns the success rate, checking every success.
fn convergence_rate(name: &str, options: IkOptions, trials: usize, seed: u64) -> f64 {
    let robot = description::load(name).unwrap();
    let mut solver = IkSolver::new(&robot, options);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ok = 0;
    let mut iterations = 0;
    for _ in 0..trials {
        let q_true = random_q(&robot, &mut rng);
        let target = robot.tool_pose(&q_true).unwrap();
        let mut q = random_q(&robot, &mut rng);
        match solver.solve(&robot, &target, &mut q) {
            Ok(report) => {
                ok += 1;
                iterations += report.iterations;
                assert!(report.residual < 1e-10, "{report:?}");
                let reached = robot.tool_pose(&q).unwrap();
                assert!(pose_error(&target, &reached).norm() < 1e-10);
                assert!(robot.within_limits(&q), "{name}: {q:?} outside the limits");
            }
            Err(RobotError::NotConverged { residual, .. }) => {
                assert!(residual >= 1e-10);
                let (best, _) = solver.best();
                assert!(robot.within_limits(best), "{name}: best iterate outside the limits");
            }
            Err(e) => panic!("{name}: unexpected error {e}"),
        }
    }
    let rate = ok as f64 / trials as f64;
    println!(
        "{name}: restarts {}, damping {:?}: {ok}/{trials} converged ({:.1} %), {:.1} iterations on average",
        options.restarts,
        options.damping,
        100.0 * rate,
        iterations as f64 / ok.max(1) as f64
    );
    rate
}

#[test]
fn ik_converges_from_random_starts_puma560() {
    let single = convergence_rate("puma560", IkOptions::default(), 500, 21);
    assert!(single > 0.35, "rate without restarts {single}");
    let some =
        convergence_rate("puma560", IkOptions { restarts: 20, ..IkOptions::default() }, 500, 22);
    assert!(some >= 0.97, "rate with 20 restarts {some}");
    let many =
        convergence_rate("puma560", IkOptions { restarts: 50, ..IkOptions::default() }, 500, 22);
    assert!(many >= 0.998, "rate with 50 restarts {many}");
}

#[test]
fn ik_converges_from_random_starts_panda() {
    let single = convergence_rate("panda", IkOptions::default(), 500, 31);
    assert!(single > 0.35, "rate without restarts {single}");
    let some =
        convergence_rate("panda", IkOptions { restarts: 20, ..IkOptions::default() }, 500, 32);
    assert!(some >= 0.97, "rate with 20 restarts {some}");
    let many =
        convergence_rate("panda", IkOptions { restarts: 50, ..IkOptions::default() }, 500, 32);
    assert!(many >= 0.998, "rate with 50 restarts {many}");
}

#[test]
fn ik_damping_strategies_all_converge_near_the_solution() {
    for damping in [
        Damping::default(),
        Damping::Adaptive { initial: 1e-3, min: 1e-12, max: 1e8, increase: 10.0, decrease: 0.1 },
        Damping::Constant(1e-6),
        Damping::ErrorProportional { bias: 1e-6 },
    ] {
        for name in ["rx90", "puma560", "panda"] {
            let robot = description::load(name).unwrap();
            let mut solver = IkSolver::new(&robot, IkOptions { damping, ..IkOptions::default() });
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let (mut worst_iterations, mut total, mut failed) = (0, 0, 0);
            for _ in 0..200 {
                let q_true = random_q(&robot, &mut rng);
                let target = robot.tool_pose(&q_true).unwrap();
                let mut q: Vec<f64> =
                    q_true.iter().map(|v| v + rng.random_range(-0.1..0.1)).collect();
                robot.clamp_to_limits(&mut q);
                match solver.solve(&robot, &target, &mut q) {
                    Ok(report) => {
                        worst_iterations = worst_iterations.max(report.iterations);
                        total += report.iterations;
                        assert!(report.residual < 1e-10);
                    }
                    Err(RobotError::NotConverged { residual, reason, .. }) => {
                        println!("  {name} {damping:?}: {reason}, residual {residual:e}");
                        failed += 1
                    }
                    Err(e) => panic!("{e}"),
                }
            }
            let mean = total as f64 / (200 - failed) as f64;
            println!(
                "{name} {damping:?}: {failed} failures, {mean:.1} iterations on average, at most {worst_iterations}, from q_true + 0.1 rad"
            );
            // The default converges every time. The others may miss draws next to a singularity
            // (Puma 560 with sigma_min = 7e-5 at the solution), where convergence is linear, and
            // a constant lambda = 1e-6 converges only linearly, at the rate
            // lambda / (sigma_min^2 + lambda), wherever sigma_min^2 is not >> lambda.
            let allowed = match damping {
                Damping::GainRatio { .. } => 0,
                Damping::Adaptive { .. } => 1,
                _ => 6,
            };
            assert!(failed <= allowed, "{name} {damping:?}: {failed} failures");
            assert!(
                mean < 12.0 && worst_iterations < 200,
                "{name} {damping:?}: {mean} {worst_iterations}"
            );
        }
    }
}

#[test]
fn ik_never_leaves_the_joint_limits() {
    // Tight limits around a configuration: the target stays reachable, iterates must stay inside.
    let mut robot = description::load("puma560").unwrap();
    for j in robot.joints_mut() {
        j.limits = Some(kinesight_robot::Limits { lower: -0.8, upper: 0.8 });
    }
    let mut solver = IkSolver::new(&robot, IkOptions { restarts: 10, ..IkOptions::default() });
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut ok = 0;
    for _ in 0..200 {
        let q_true = random_q(&robot, &mut rng);
        let target = robot.tool_pose(&q_true).unwrap();
        let mut q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.0..3.0)).collect();
        if solver.solve(&robot, &target, &mut q).is_ok() {
            ok += 1;
            assert!(robot.within_limits(&q), "{q:?}");
        } else {
            assert!(robot.within_limits(solver.best().0));
        }
    }
    println!("puma560 with limits +-0.8 rad: {ok}/200 converged");
    assert!(ok >= 190);
}

#[test]
fn ik_reports_unreachable_and_unconverged_targets() {
    let robot = description::load("puma560").unwrap();
    let mut solver = IkSolver::new(&robot, IkOptions { restarts: 3, ..IkOptions::default() });
    let far = Pose::from_parts(Translation3::new(5.0, 0.0, 0.7), Rotation3::identity());
    let mut q = [0.0; 6];
    assert!(matches!(solver.solve(&robot, &far, &mut q), Err(RobotError::Unreachable(_))));
    // without the reach test it fails to converge
    solver.options.check_reach = false;
    match solver.solve(&robot, &far, &mut q) {
        Err(RobotError::NotConverged { residual, .. }) => assert!(residual > 4.0),
        other => panic!("{other:?}"),
    }
    assert_eq!(q, [0.0; 6], "q is left unchanged on failure");
    // within the reach sphere but not reachable: the wrist centre keeps 0.15 m from z0
    solver.options.check_reach = true;
    let on_axis = Pose::from_parts(Translation3::new(0.0, 0.0, 1.0), Rotation3::identity());
    match solver.solve(&robot, &on_axis, &mut q) {
        Err(RobotError::NotConverged { residual, iterations, .. }) => {
            assert!(residual > 0.1, "{residual}");
            assert!(iterations > 0);
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        solver.solve(&robot, &on_axis, &mut [0.0; 5]),
        Err(RobotError::DofMismatch { .. })
    ));
}

#[test]
fn ik_position_only_and_planar_tasks() {
    // Panda, position only: 4 redundant dof
    let robot = description::load("panda").unwrap();
    let mut solver = IkSolver::new(&robot, IkOptions::position_only());
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for _ in 0..100 {
        let target = robot.tool_pose(&random_q(&robot, &mut rng)).unwrap();
        let mut q = vec![0.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.0];
        solver.solve(&robot, &target, &mut q).unwrap();
        let reached = robot.tool_pose(&q).unwrap();
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-10);
    }
    // planar 3R (n < 6): x, y and the rotation about z
    let robot = description::load("planar3r").unwrap();
    let options = IkOptions {
        weights: nalgebra::Vector6::new(1.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        restarts: 5,
        ..IkOptions::default()
    };
    let mut solver = IkSolver::new(&robot, options);
    for _ in 0..200 {
        let q_true: Vec<f64> = (0..3).map(|_| rng.random_range(-3.0..3.0)).collect();
        let target = robot.tool_pose(&q_true).unwrap();
        let mut q = vec![0.1, 0.2, 0.3];
        let report = solver.solve(&robot, &target, &mut q).unwrap();
        assert!(report.residual < 1e-10);
        assert!(pose_error(&target, &robot.tool_pose(&q).unwrap()).norm() < 1e-10);
    }
}

#[test]
fn ik_restarts_are_deterministic() {
    let robot = description::load("panda").unwrap();
    let options = IkOptions { restarts: 10, max_iterations: 15, ..IkOptions::default() };
    let target = robot.tool_pose(&[1.0, -1.0, 2.0, -2.5, -2.0, 3.0, 1.0]).unwrap();
    let mut first = [0.0; 7];
    let r1 = IkSolver::new(&robot, options).solve(&robot, &target, &mut first);
    let mut second = [0.0; 7];
    let r2 = IkSolver::new(&robot, options).solve(&robot, &target, &mut second);
    assert_eq!(format!("{r1:?}"), format!("{r2:?}"));
    assert_eq!(first, second);
}

#[test]
fn ik_agrees_with_the_closed_form_igm() {
    // From a start near one IGM branch, the numeric IGM lands on that branch.
    let robot = rx90();
    let igm = Rx90Igm::new(&robot).unwrap();
    let mut solver = IkSolver::new(&robot, IkOptions::default());
    let target = robot.tool_pose(&Q_BOOK).unwrap();
    let solutions = igm.solve(&target, &Q_BOOK).unwrap();
    for (i, b) in solutions.valid() {
        let mut q: Vec<f64> = b.iter().map(|v| v + 0.05).collect();
        solver.solve(&robot, &target, &mut q).unwrap();
        assert!(angle_distance(&q, b) < 1e-8, "branch {i}: {q:?} vs {b:?}");
    }
}
