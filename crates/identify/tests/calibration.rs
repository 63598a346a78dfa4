//! Geometric calibration (Dombre & Khalil 1.4) on the Staubli RX-90 with a generic base Z and
//! tool E: the complete model against the robot crate's DGM, Psi against finite differences, the
//! identifiability of test vector D6, calibration from simulated measurements (noise-free and
//! noisy) by every method, and error compensation.

use std::collections::BTreeSet;
use std::f64::consts::PI;

use kinesight_identify::calibration::{
    CalibrationError, CalibrationModel, CalibrationOptions, CalibrationResult, CompensationOptions,
    ConfigurationPair, IgmOptions, Measurements, Method, ParameterChoice, ParameterKind, Plane,
    PlanePoint, PoseMeasurement, PositionMeasurement, RowWeights, SixParameters, calibrate,
    compensate, numeric_igm, other_configuration, select_independent_columns,
};
use kinesight_robot::{Frame, Joint, JointType, Robot, description};
use kinesight_spatial::{Pose, exp_so3, pose_from_translation_theta_u, theta_u};
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------------
// helpers

/// The RX-90 of Table 1.1 with a generic base and tool (D6: "Z and E generic").
fn rx90() -> Robot {
    let base = pose_from_translation_theta_u(
        Vector3::new(0.31, -0.22, 0.48),
        Vector3::new(0.21, -0.33, 0.42),
    );
    let tool = pose_from_translation_theta_u(
        Vector3::new(0.04, -0.03, 0.16),
        Vector3::new(0.31, 0.12, -0.23),
    );
    description::load("rx90").unwrap().with_base(base).with_tool(tool)
}

/// A configuration drawn uniformly within 90% of the joint limits.
fn random_q(rng: &mut ChaCha8Rng, robot: &Robot) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| {
            let l = j.limits.unwrap();
            let m = l.middle();
            let h = 0.45 * (l.upper - l.lower);
            rng.random_range(m - h..m + h)
        })
        .collect()
}

/// A random configuration away from the singularities (smallest singular value of the world
/// Jacobian above 0.2): near the stretched-arm singularity the real robot reaches poses the
/// nominal one cannot.
fn well_conditioned_q(rng: &mut ChaCha8Rng, robot: &Robot) -> Vec<f64> {
    let mut data = robot.kinematics_data();
    loop {
        let q = random_q(rng, robot);
        let j = robot.jacobian(&q, &mut data, Frame::World).unwrap().clone();
        if j.svd(false, false).singular_values.min() > 0.2 {
            return q;
        }
    }
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // Box-Muller
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn names_of(model: &CalibrationModel, indices: &[usize]) -> BTreeSet<String> {
    indices.iter().map(|&i| model.parameters()[i].name.clone()).collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// Nominal-pose measurements (for identifiability only the configurations matter).
fn pose_measurements(robot: &Robot, qs: &[Vec<f64>]) -> Measurements {
    Measurements::Poses(
        qs.iter()
            .map(|q| PoseMeasurement { q: q.clone(), world_from_tool: robot.tool_pose(q).unwrap() })
            .collect(),
    )
}

fn position_measurements(robot: &Robot, qs: &[Vec<f64>]) -> Measurements {
    Measurements::Positions(
        qs.iter()
            .map(|q| PositionMeasurement {
                q: q.clone(),
                position: robot.tool_pose(q).unwrap().translation.vector,
            })
            .collect(),
    )
}

/// Guesses on the other branches of the RX-90 IGM: the exact wrist flip
/// (q4 + pi, -q5, q6 + pi) and shoulder / elbow guesses (q1 + pi, pi - q2, ...), combined.
fn branch_guesses(q: &[f64]) -> Vec<Vec<f64>> {
    let wrist = |q: &[f64]| vec![q[0], q[1], q[2], q[3] + PI, -q[4], q[5] + PI];
    let shoulder = |q: &[f64]| vec![q[0] + PI, PI - q[1], PI - q[2], q[3], q[4], q[5]];
    let elbow =
        |q: &[f64]| vec![q[0], q[1] + 0.9 * (PI / 2.0 - q[1]) * 2.0, -q[2], q[3], q[4], q[5]];
    let mut v = Vec::new();
    for base in [shoulder(q), elbow(q), elbow(&shoulder(q))] {
        v.push(base.clone());
        v.push(wrist(&base));
    }
    v.push(wrist(q));
    v
}

/// Pairs (q^a, q^b) of configurations at which `robot` has the same tool pose, q^b on another
/// IGM branch (numeric solve from a branch guess; the closed-form IGM of crates/robot was still
/// being written). `count` pairs, q^a random within the limits.
fn same_pose_pairs(rng: &mut ChaCha8Rng, robot: &Robot, count: usize) -> Vec<ConfigurationPair> {
    let opts = IgmOptions { tolerance: 1e-13, ..IgmOptions::default() };
    let mut pairs = Vec::new();
    let mut k = 0;
    while pairs.len() < count {
        let qa = random_q(rng, robot);
        let guesses = branch_guesses(&qa);
        let g = &guesses[k % guesses.len()];
        k += 1;
        if let Some(qb) = other_configuration(robot, &qa, g, 0.3, &opts).unwrap() {
            pairs.push(ConfigurationPair { a: qa, b: qb });
        }
    }
    pairs
}

/// Moves `q` so that the tool point of `robot` lies on the plane (Newton steps on n.P - h).
fn touch_plane(robot: &Robot, plane: &Plane, q: &mut [f64]) -> bool {
    let n = plane.normal / plane.normal.norm();
    let mut data = robot.kinematics_data();
    for _ in 0..50 {
        let p = robot.forward_kinematics(q, &mut data).unwrap().translation.vector;
        let e = plane.offset - n.dot(&p);
        if e.abs() < 1e-14 {
            return true;
        }
        let j = robot.jacobian(q, &mut data, Frame::World).unwrap();
        let g: Vec<f64> = (0..6).map(|c| n.dot(&j.fixed_view::<3, 1>(0, c))).collect();
        let g2: f64 = g.iter().map(|v| v * v).sum();
        for c in 0..6 {
            q[c] += g[c] * e / g2;
        }
    }
    false
}

/// Points on `planes` touched by `robot`, `per_plane` each.
fn plane_points(
    rng: &mut ChaCha8Rng,
    robot: &Robot,
    planes: &[Plane],
    per_plane: usize,
) -> Vec<PlanePoint> {
    let mut points = Vec::new();
    for (i, plane) in planes.iter().enumerate() {
        let mut got = 0;
        while got < per_plane {
            let mut q = random_q(rng, robot);
            if touch_plane(robot, plane, &mut q) && robot.within_limits(&q) {
                points.push(PlanePoint { plane: i, q });
                got += 1;
            }
        }
    }
    points
}

/// Planes through points the RX-90 reaches comfortably, with varied normals.
fn test_planes() -> Vec<Plane> {
    let p = |n: [f64; 3], point: [f64; 3]| {
        let n = Vector3::from(n).normalize();
        Plane { normal: n, offset: n.dot(&Vector3::from(point)) }
    };
    vec![
        p([0.1, 0.2, 1.0], [0.6, -0.1, 0.7]),
        p([1.0, 0.3, 0.2], [0.9, 0.0, 0.6]),
        p([0.2, 1.0, -0.3], [0.4, 0.5, 0.6]),
        p([-0.6, 0.5, 0.6], [0.2, -0.3, 1.2]),
    ]
}

/// The truth: the nominal vector with +-1 mm on every identifiable length and +-0.1 deg on every
/// identifiable angle (random signs).
fn perturbed(
    rng: &mut ChaCha8Rng,
    model: &CalibrationModel,
    identifiable: &[usize],
) -> DVector<f64> {
    let mut xi = model.nominal().clone();
    for &i in identifiable {
        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
        let magnitude =
            if model.parameters()[i].kind.is_angle() { 0.1f64.to_radians() } else { 1e-3 };
        xi[i] += sign * magnitude;
    }
    xi
}

fn max_error(result: &CalibrationResult, truth: &DVector<f64>) -> f64 {
    result.identified.iter().map(|&i| (result.parameters[i] - truth[i]).abs()).fold(0.0, f64::max)
}

fn print_result(label: &str, r: &CalibrationResult) {
    eprintln!(
        "{label}: {} parameters, {} rows, {} iterations (converged {}), cond(W) {:.1}, sigma_rho {:.3e}, \
         residual rms position {:.3e} m{}",
        r.identified.len(),
        r.rows,
        r.iterations,
        r.converged,
        r.condition_number,
        r.sigma_rho,
        r.summary.position_rms,
        r.summary.orientation_rms.map(|o| format!(", orientation {o:.3e} rad")).unwrap_or_default()
    );
}

// ---------------------------------------------------------------------------------------------
// the complete model

#[test]
fn parameter_set_is_table_1_2() {
    let model = CalibrationModel::new(&rx90()).unwrap();
    assert_eq!(model.len(), 37, "5n + 7 parameters for n = 6");
    assert!(model.base_merged());
    let expected: Vec<&str> = [
        "gamma_z", "b_z", "alpha_z", "d_z", "theta1'", "r1'", "alpha2", "d2", "theta2", "r2",
        "alpha3", "d3", "theta3", "r3", "alpha4", "d4", "theta4", "r4", "alpha5", "d5", "theta5",
        "r5", "alpha6", "d6", "theta6'", "r6'", "alpha_E", "d_E", "theta_E", "r_E", "beta1",
        "beta2", "beta3", "beta4", "beta5", "beta6", "beta7",
    ]
    .to_vec();
    assert_eq!(model.names(), expected);
    assert_eq!(model.index_of("d_E"), Some(27));
    assert_eq!(model.parameters()[model.index_of("beta2").unwrap()].kind, ParameterKind::Beta);
    // nominal values: Table 1.1 merged with Z and E
    let xi = model.nominal();
    let at = |name: &str| xi[model.index_of(name).unwrap()];
    assert!((at("alpha2") - PI / 2.0).abs() < 1e-15 && (at("d3") - 0.45).abs() < 1e-15);
    assert!((at("r4") - 0.45).abs() < 1e-15 && (at("alpha6") + PI / 2.0).abs() < 1e-15);
    assert!((at("theta1'") - model.nominal_base().theta).abs() < 1e-15);
    assert!((at("theta6'") - model.nominal_tool().gamma).abs() < 1e-15);
    // the 6-parameter forms rebuild Z and E
    let robot = rx90();
    for (six, pose) in [(model.nominal_base(), robot.base), (model.nominal_tool(), robot.tool)] {
        let back = six.pose();
        assert!((back.to_homogeneous() - pose.to_homogeneous()).norm() < 1e-13);
    }
}

#[test]
fn six_parameter_form_handles_parallel_z_axes() {
    // alpha = 0: gamma is chosen along the horizontal translation
    let pose = Pose::from_parts(
        nalgebra::Translation3::new(0.2, -0.1, 0.3),
        nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7),
    );
    let six = SixParameters::from_pose(&pose, "base").unwrap();
    assert_eq!(six.alpha, 0.0);
    assert!((six.pose().to_homogeneous() - pose.to_homogeneous()).norm() < 1e-14);
    // alpha = pi
    let flipped = pose
        * Pose::from_parts(
            nalgebra::Translation3::identity(),
            nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), PI),
        );
    let six = SixParameters::from_pose(&flipped, "tool").unwrap();
    assert!((six.pose().to_homogeneous() - flipped.to_homogeneous()).norm() < 1e-14);
    // identity
    let six = SixParameters::from_pose(&Pose::identity(), "base").unwrap();
    assert_eq!(six.pose(), Pose::identity());
}

#[test]
fn complete_dgm_equals_the_robot_crates_dgm_for_any_parameters() {
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst: f64 = 0.0;
    for trial in 0..20 {
        // trial 0: the nominal parameters, which must give back the original robot
        let mut xi = model.nominal().clone();
        if trial > 0 {
            for v in xi.iter_mut() {
                *v += rng.random_range(-0.05..0.05);
            }
        }
        let rebuilt = model.to_robot(&xi).unwrap();
        for _ in 0..5 {
            let q = random_q(&mut rng, &robot);
            let a = model.pose(&xi, &q).unwrap().to_homogeneous();
            let b = rebuilt.tool_pose(&q).unwrap().to_homogeneous();
            worst = worst.max((a - b).norm());
            if trial == 0 {
                worst = worst.max((robot.tool_pose(&q).unwrap().to_homogeneous() - a).norm());
            }
        }
    }
    eprintln!("complete DGM vs Robot::tool_pose: max difference {worst:.2e}");
    assert!(worst < 1e-13, "{worst}");
}

/// The largest difference between Psi and central differences (h = 1e-6) of the robot crate's
/// DGM of the rebuilt robot, at the nominal parameters and at perturbed ones (nonzero betas).
fn psi_finite_difference_error(robot: &Robot, seed: u64) -> f64 {
    let model = CalibrationModel::new(robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for trial in 0..2 {
        let mut xi = model.nominal().clone();
        if trial == 1 {
            for v in xi.iter_mut() {
                *v += rng.random_range(-0.03..0.03);
            }
        }
        for _ in 0..8 {
            let q = random_q(&mut rng, robot);
            let psi = model.psi(&xi, &q).unwrap();
            for i in 0..model.len() {
                let (mut plus, mut minus) = (xi.clone(), xi.clone());
                plus[i] += h;
                minus[i] -= h;
                // finite differences through the robot crate's DGM (an independent forward model)
                let tp = model.to_robot(&plus).unwrap().tool_pose(&q).unwrap();
                let tm = model.to_robot(&minus).unwrap().tool_pose(&q).unwrap();
                let dp = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let delta = theta_u(&(tp.rotation * tm.rotation.inverse())) / (2.0 * h);
                let col = psi.column(i);
                let e = (col.fixed_rows::<3>(0) - dp)
                    .amax()
                    .max((col.fixed_rows::<3>(3) - delta).amax());
                worst = worst.max(e);
            }
        }
    }
    worst
}

#[test]
fn psi_equals_central_finite_differences_of_the_complete_dgm() {
    let worst = psi_finite_difference_error(&rx90(), 2);
    eprintln!("Psi vs central differences (h = 1e-6), RX-90: max error {worst:.2e}");
    assert!(worst < 1e-7, "{worst}");
}

/// An RPR robot whose joint 1 has alpha, d != 0 (Z's second half is then a fixed frame, not merged
/// per [1.45]) with a prismatic joint, generic base and tool.
fn rpr() -> Robot {
    let rows = [
        (JointType::Revolute, kinesight_robot::MdhParameters::new(0.3, 0.1, 0.0, 0.2)),
        (JointType::Prismatic, kinesight_robot::MdhParameters::new(-PI / 2.0, 0.3, 0.1, 0.0)),
        (JointType::Revolute, kinesight_robot::MdhParameters::new(PI / 2.0, 0.05, 0.0, 0.1)),
    ];
    let mut robot = Robot::from_mdh("rpr", &rows);
    for (j, l) in robot.joints_mut().iter_mut().zip([(-2.5, 2.5), (0.1, 0.6), (-2.5, 2.5)]) {
        j.limits = Some(kinesight_robot::Limits { lower: l.0, upper: l.1 });
    }
    robot
        .with_base(pose_from_translation_theta_u(
            Vector3::new(0.1, 0.2, 0.3),
            Vector3::new(-0.2, 0.4, 0.1),
        ))
        .with_tool(pose_from_translation_theta_u(
            Vector3::new(0.02, 0.05, 0.1),
            Vector3::new(0.1, -0.3, 0.2),
        ))
}

#[test]
fn unmerged_base_and_prismatic_joints() {
    let robot = rpr();
    let model = CalibrationModel::new(&robot).unwrap();
    assert!(!model.base_merged());
    assert_eq!(
        model.len(),
        2 + 4 + 4 * 3 + 4 + 5,
        "frame 0, Z's fixed frame, 3 joints, tool, 5 betas"
    );
    assert_eq!(
        &model.names()[2..10],
        &["alpha_z", "d_z", "theta_z", "r_z", "alpha1", "d1", "theta1", "r1"]
    );
    assert_eq!(model.names()[model.len() - 5], "beta_z");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..10 {
        let q = random_q(&mut rng, &robot);
        let a = model.pose(model.nominal(), &q).unwrap().to_homogeneous();
        assert!((a - robot.tool_pose(&q).unwrap().to_homogeneous()).norm() < 1e-14);
    }
    let worst = psi_finite_difference_error(&robot, 4);
    eprintln!(
        "Psi vs central differences (h = 1e-6), RPR with unmerged base: max error {worst:.2e}"
    );
    assert!(worst < 1e-7, "{worst}");
    // at most 4 n_r + 2 n_p + 6 identifiable parameters [EVE 89]: 16 here
    let qs: Vec<Vec<f64>> = (0..40).map(|_| random_q(&mut rng, &robot)).collect();
    let (w, _) =
        model.observation_matrix(model.nominal(), &pose_measurements(&robot, &qs)).unwrap();
    let s = select_independent_columns(&w, None, None).unwrap();
    eprintln!(
        "RPR full pose: rank {} (SVD {}), dropped {:?}",
        s.rank(),
        s.svd_rank,
        names_of(&model, &s.dropped)
    );
    assert_eq!((s.rank(), s.svd_rank), (16, 16));
}

// ---------------------------------------------------------------------------------------------
// identifiability (D6)

#[test]
fn greedy_selection_avoids_the_householder_pitfall() {
    // W = [e1, e1, e2]: column 2 is independent, yet a Householder QR without pivoting gives
    // R_22 = 0 because the dependent column 1 "used up" a basis direction (pitfall P6).
    let mut w = DMatrix::<f64>::zeros(5, 3);
    w[(0, 0)] = 1.0;
    w[(0, 1)] = 1.0;
    w[(1, 2)] = 1.0;
    let r = w.clone().qr().r();
    assert!(r[(2, 2)].abs() < 1e-15, "plain QR misreports: R_22 = {}", r[(2, 2)]);
    let s = select_independent_columns(&w, None, None).unwrap();
    assert_eq!(s.kept, vec![0, 2]);
    assert_eq!(s.dropped, vec![1]);
    assert_eq!(s.svd_rank, 2);
    // the order decides which of two dependent columns is kept
    let s = select_independent_columns(&w, Some(&[1, 0, 2]), None).unwrap();
    assert_eq!(s.kept, vec![1, 2]);
    // bad input is an error
    assert!(select_independent_columns(&w, Some(&[0, 0, 1]), None).is_err());
    let mut bad = w.clone();
    bad[(0, 0)] = f64::NAN;
    assert!(select_independent_columns(&bad, None, None).is_err());
}

fn d6_configurations() -> (Robot, CalibrationModel, Vec<Vec<f64>>) {
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let qs = (0..40).map(|_| random_q(&mut rng, &robot)).collect();
    (robot, model, qs)
}

#[test]
fn d6_full_pose_rank_30() {
    let (robot, model, qs) = d6_configurations();
    let (w, _) =
        model.observation_matrix(model.nominal(), &pose_measurements(&robot, &qs)).unwrap();
    let s = select_independent_columns(&w, None, None).unwrap();
    eprintln!(
        "D6 full pose: rank {} (SVD {}), dropped {:?}, tau {:.2e}",
        s.rank(),
        s.svd_rank,
        names_of(&model, &s.dropped),
        s.threshold
    );
    assert_eq!(s.rank(), 30);
    assert_eq!(s.svd_rank, 30);
    assert_eq!(
        names_of(&model, &s.dropped),
        set(&["r3", "beta1", "beta2", "beta4", "beta5", "beta6", "beta7"])
    );
    assert!(s.kept.contains(&model.index_of("beta3").unwrap()), "z2 || z3: beta3 is identifiable");
}

#[test]
fn d6_position_only_rank_27() {
    let (robot, model, qs) = d6_configurations();
    let (w, _) =
        model.observation_matrix(model.nominal(), &position_measurements(&robot, &qs)).unwrap();
    let s = select_independent_columns(&w, None, None).unwrap();
    eprintln!(
        "D6 position only: rank {} (SVD {}), dropped {:?}",
        s.rank(),
        s.svd_rank,
        names_of(&model, &s.dropped)
    );
    assert_eq!(s.rank(), 27);
    assert_eq!(s.svd_rank, 27);
    assert_eq!(
        names_of(&model, &s.dropped),
        set(&["r3", "beta1", "beta2", "beta4", "beta5", "beta6", "beta7", "d_E", "theta_E", "r_E"])
    );
}

#[test]
fn d6_autonomous_pairs_lose_the_base_parameters() {
    let (robot, model, _) = d6_configurations();
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let pairs = same_pose_pairs(&mut rng, &robot, 40);
    let base = ["gamma_z", "b_z", "alpha_z", "d_z", "theta1'", "r1'"];
    for (label, m) in [
        ("frame-frame", Measurements::FramePairs(pairs.clone())),
        ("point-point", Measurements::PointPairs(pairs.clone())),
    ] {
        let (w, _) = model.observation_matrix(model.nominal(), &m).unwrap();
        let s = select_independent_columns(&w, None, None).unwrap();
        let dropped = names_of(&model, &s.dropped);
        eprintln!(
            "D6 {label} with IGM pairs: rank {} (SVD {}), dropped {dropped:?}",
            s.rank(),
            s.svd_rank
        );
        assert_eq!(s.rank(), s.svd_rank);
        for b in base {
            assert!(dropped.contains(b), "{label}: {b} should not be identifiable");
            // their W columns are zero: the base is the same for q^a and q^b
            assert!(w.column(model.index_of(b).unwrap()).amax() < 1e-9);
        }
    }
    // pitfall P8: independent random pairs (not the same pose) would wrongly make the base
    // identifiable
    let qs: Vec<ConfigurationPair> = (0..40)
        .map(|_| ConfigurationPair { a: random_q(&mut rng, &robot), b: random_q(&mut rng, &robot) })
        .collect();
    let (w, _) = model.observation_matrix(model.nominal(), &Measurements::FramePairs(qs)).unwrap();
    let s = select_independent_columns(&w, None, None).unwrap();
    assert!(s.kept.contains(&model.index_of("alpha_z").unwrap()));
}

// ---------------------------------------------------------------------------------------------
// calibration from simulated measurements

struct Setup {
    robot: Robot,
    model: CalibrationModel,
    truth: DVector<f64>,
    real: Robot,
}

/// The model, the identifiable set for `kind`'s measurements at the nominal, and a truth with
/// errors on all of them.
fn setup(seed: u64, identifiable_from: impl Fn(&Robot, &[Vec<f64>]) -> Measurements) -> Setup {
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let qs: Vec<Vec<f64>> = (0..40).map(|_| random_q(&mut rng, &robot)).collect();
    let (w, _) =
        model.observation_matrix(model.nominal(), &identifiable_from(&robot, &qs)).unwrap();
    let kept = select_independent_columns(&w, None, None).unwrap().kept;
    let truth = perturbed(&mut rng, &model, &kept);
    let real = model.to_robot(&truth).unwrap();
    Setup { robot, model, truth, real }
}

#[test]
fn full_pose_calibration_recovers_the_errors_noise_free() {
    let s = setup(10, pose_measurements);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let qs: Vec<Vec<f64>> = (0..50).map(|_| random_q(&mut rng, &s.robot)).collect();
    let m = pose_measurements(&s.real, &qs);
    let held_out: Vec<Vec<f64>> = (0..30).map(|_| random_q(&mut rng, &s.robot)).collect();
    let validation = pose_measurements(&s.real, &held_out);
    for method in [Method::IteratedLeastSquares, Method::LevenbergMarquardt] {
        let mut costs = Vec::new();
        let mut cb = |p: &kinesight_identify::calibration::Progress| costs.push(p.cost);
        let options = CalibrationOptions { method, ..CalibrationOptions::default() };
        let r = calibrate(&s.model, &m, &options, Some(&mut cb)).unwrap();
        print_result(&format!("full pose, noise-free, {method:?}"), &r);
        let err = max_error(&r, &s.truth);
        let before = s.model.residual_summary(s.model.nominal(), &validation).unwrap();
        let after = s.model.residual_summary(&r.parameters, &validation).unwrap();
        eprintln!(
            "  max |xi_hat - xi_true| = {err:.2e}; held-out position rms {:.3e} -> {:.3e} m, orientation rms {:.3e} -> {:.3e} rad; costs {:?}",
            before.position_rms,
            after.position_rms,
            before.orientation_rms.unwrap(),
            after.orientation_rms.unwrap(),
            costs.iter().map(|c| format!("{c:.1e}")).collect::<Vec<_>>()
        );
        assert_eq!(r.identified.len(), 30);
        assert!(r.converged);
        assert!(err < 1e-8, "{err}");
        assert!(after.position_max < 1e-9 && after.orientation_max.unwrap() < 1e-9);
        assert!(before.position_rms > 1e-3);
        assert!(
            costs.len() >= 2 && costs.last().unwrap() < &(costs[0] * 1e-12),
            "progress reported"
        );
    }
}

#[test]
fn position_calibration_recovers_the_errors_noise_free() {
    let s = setup(20, position_measurements);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let qs: Vec<Vec<f64>> = (0..60).map(|_| random_q(&mut rng, &s.robot)).collect();
    let m = position_measurements(&s.real, &qs);
    for method in [Method::IteratedLeastSquares, Method::LevenbergMarquardt] {
        let options = CalibrationOptions { method, ..CalibrationOptions::default() };
        let r = calibrate(&s.model, &m, &options, None).unwrap();
        print_result(&format!("position only, noise-free, {method:?}"), &r);
        let err = max_error(&r, &s.truth);
        eprintln!("  max |xi_hat - xi_true| = {err:.2e}");
        assert_eq!(r.identified.len(), 27);
        assert!(err < 1e-8, "{err}");
    }
}

/// Simulated noisy measurements of the real robot: position noise sigma_p per axis and an
/// orientation error of sigma_o per theta-u component.
fn noisy_poses(
    rng: &mut ChaCha8Rng,
    real: &Robot,
    qs: &[Vec<f64>],
    sigma_p: f64,
    sigma_o: f64,
) -> Measurements {
    Measurements::Poses(
        qs.iter()
            .map(|q| {
                let mut t = real.tool_pose(q).unwrap();
                t.translation.vector +=
                    Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * sigma_p;
                let e = Vector3::new(gaussian(rng), gaussian(rng), gaussian(rng)) * sigma_o;
                t.rotation = exp_so3(&e) * t.rotation;
                PoseMeasurement { q: q.clone(), world_from_tool: t }
            })
            .collect(),
    )
}

/// Checks that every identified parameter is within 3 sigma of the truth and that the fraction
/// within 1 sigma is plausible for a normal distribution (68%).
fn check_statistics(
    label: &str,
    r: &CalibrationResult,
    truth: &DVector<f64>,
    model: &CalibrationModel,
) {
    let mut within1 = 0;
    let mut worst: (f64, &str) = (0.0, "");
    for (k, &i) in r.identified.iter().enumerate() {
        let z = (r.parameters[i] - truth[i]).abs() / r.std_dev[k];
        if z <= 1.0 {
            within1 += 1;
        }
        if z > worst.0 {
            worst = (z, &model.parameters()[i].name);
        }
    }
    let fraction = within1 as f64 / r.identified.len() as f64;
    let (smin, smax) =
        r.std_dev.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    eprintln!(
        "  {label}: sigma_rho {:.3e}, std devs {smin:.2e} .. {smax:.2e}, within 1 sigma {within1}/{} ({:.0}%), worst |error|/sigma {:.2} ({})",
        r.sigma_rho,
        r.identified.len(),
        100.0 * fraction,
        worst.0,
        worst.1
    );
    assert!(worst.0 < 3.0, "{label}: {} is {:.2} sigma from the truth", worst.1, worst.0);
    assert!((0.45..=0.92).contains(&fraction), "{label}: fraction within 1 sigma {fraction}");
}

#[test]
fn noisy_full_pose_calibration_is_within_three_sigma() {
    let s = setup(30, pose_measurements);
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (sigma_p, sigma_o) = (0.05e-3, 0.01f64.to_radians());
    let qs: Vec<Vec<f64>> = (0..80).map(|_| random_q(&mut rng, &s.robot)).collect();
    let m = noisy_poses(&mut rng, &s.real, &qs, sigma_p, sigma_o);
    let held_out: Vec<Vec<f64>> = (0..30).map(|_| random_q(&mut rng, &s.robot)).collect();
    let validation = pose_measurements(&s.real, &held_out);
    // weights 1/sigma make C_rho = I, as [1.68] assumes
    let weights = RowWeights { position: 1.0 / sigma_p, orientation: 1.0 / sigma_o };
    for method in [Method::IteratedLeastSquares, Method::LevenbergMarquardt] {
        let options = CalibrationOptions { method, weights, ..CalibrationOptions::default() };
        let r = calibrate(&s.model, &m, &options, None).unwrap();
        print_result(&format!("full pose, noisy, weighted, {method:?}"), &r);
        let after = s.model.residual_summary(&r.parameters, &validation).unwrap();
        let before = s.model.residual_summary(s.model.nominal(), &validation).unwrap();
        eprintln!(
            "  held-out (noise-free truth) position rms {:.3e} -> {:.3e} m, orientation rms {:.3e} -> {:.3e} rad",
            before.position_rms,
            after.position_rms,
            before.orientation_rms.unwrap(),
            after.orientation_rms.unwrap()
        );
        assert!(r.converged);
        assert!(
            (r.sigma_rho - 1.0).abs() < 0.15,
            "sigma_rho {} should be about 1 with 1/sigma weights",
            r.sigma_rho
        );
        check_statistics(&format!("{method:?}"), &r, &s.truth, &s.model);
        assert!(after.position_rms < 0.05 * before.position_rms);
    }
    // unweighted (the book's form): sigma_rho is the pooled residual level in mixed units
    let r = calibrate(&s.model, &m, &CalibrationOptions::default(), None).unwrap();
    print_result("full pose, noisy, unweighted", &r);
    let pooled = ((3.0 * sigma_p * sigma_p + 3.0 * sigma_o * sigma_o) / 6.0).sqrt();
    assert!((r.sigma_rho / pooled - 1.0).abs() < 0.15, "{} vs {pooled}", r.sigma_rho);
}

#[test]
fn noisy_position_calibration_is_within_three_sigma() {
    let s = setup(40, position_measurements);
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let sigma_p = 0.05e-3;
    let qs: Vec<Vec<f64>> = (0..100).map(|_| random_q(&mut rng, &s.robot)).collect();
    let m = Measurements::Positions(
        qs.iter()
            .map(|q| PositionMeasurement {
                q: q.clone(),
                position: s.real.tool_pose(q).unwrap().translation.vector
                    + Vector3::new(gaussian(&mut rng), gaussian(&mut rng), gaussian(&mut rng))
                        * sigma_p,
            })
            .collect(),
    );
    let r = calibrate(&s.model, &m, &CalibrationOptions::default(), None).unwrap();
    print_result("position only, noisy", &r);
    assert!((r.sigma_rho / sigma_p - 1.0).abs() < 0.15, "sigma_rho {}", r.sigma_rho);
    check_statistics("position", &r, &s.truth, &s.model);
}

#[test]
fn autonomous_calibration_recovers_its_identifiable_subset() {
    // identifiable set of frame-frame pairs at the nominal, errors on those only
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(50);
    let nominal_pairs = same_pose_pairs(&mut rng, &robot, 40);
    for frames in [true, false] {
        let wrap = |p: Vec<ConfigurationPair>| {
            if frames { Measurements::FramePairs(p) } else { Measurements::PointPairs(p) }
        };
        let (w, _) =
            model.observation_matrix(model.nominal(), &wrap(nominal_pairs.clone())).unwrap();
        let kept = select_independent_columns(&w, None, None).unwrap().kept;
        let truth = perturbed(&mut rng, &model, &kept);
        let real = model.to_robot(&truth).unwrap();
        // the real robot reaches the same location in q^a and q^b
        let pairs = same_pose_pairs(&mut rng, &real, 60);
        let m = wrap(pairs);
        // The set comes from pairs consistent for the nominal model: with the real pairs, the
        // nominal W's base columns are O(error) instead of zero and would look identifiable.
        let options = CalibrationOptions {
            parameters: ParameterChoice::Indices(kept.clone()),
            ..Default::default()
        };
        let r = calibrate(&model, &m, &options, None).unwrap();
        let label = if frames { "frame-frame" } else { "point-point" };
        print_result(&format!("autonomous {label}, noise-free"), &r);
        let err = max_error(&r, &truth);
        eprintln!(
            "  max |xi_hat - xi_true| = {err:.2e} over {:?}",
            names_of(&model, &r.identified).len()
        );
        assert_eq!(r.identified, kept);
        assert!(err < 1e-8, "{label}: {err}");
    }
}

#[test]
fn plane_calibration_recovers_its_identifiable_subset() {
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(70);
    let planes = test_planes();
    // identifiability with 1..=4 planes
    let mut ranks = Vec::new();
    for k in 1..=4 {
        let pts = plane_points(&mut rng, &robot, &planes[..k], 60);
        let (w, _) = model
            .observation_matrix(
                model.nominal(),
                &Measurements::PlanePoints { planes: planes[..k].to_vec(), points: pts },
            )
            .unwrap();
        let s = select_independent_columns(&w, None, None).unwrap();
        assert_eq!(s.rank(), s.svd_rank);
        ranks.push(s.rank());
    }
    eprintln!(
        "plane method ranks with 1, 2, 3, 4 known planes: {ranks:?} (position measurement: 27)"
    );
    assert!(ranks.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(
        ranks[3], 27,
        "4 planes match position measurement for an all-revolute robot [BES 00]"
    );

    // calibration with 4 known planes
    let pts = plane_points(&mut rng, &robot, &planes, 40);
    let nominal_m = Measurements::PlanePoints { planes: planes.clone(), points: pts };
    let (w, _) = model.observation_matrix(model.nominal(), &nominal_m).unwrap();
    let kept = select_independent_columns(&w, None, None).unwrap().kept;
    let truth = perturbed(&mut rng, &model, &kept);
    let real = model.to_robot(&truth).unwrap();
    let m = Measurements::PlanePoints {
        planes: planes.clone(),
        points: plane_points(&mut rng, &real, &planes, 50),
    };
    let r = calibrate(&model, &m, &CalibrationOptions::default(), None).unwrap();
    print_result("4 known planes, noise-free", &r);
    let err = max_error(&r, &truth);
    eprintln!("  max |xi_hat - xi_true| = {err:.2e}");
    assert_eq!(r.identified, kept);
    assert!(err < 1e-8, "{err}");

    // d' unknown, removed by differences: the identifiable subset of the differenced model
    let normals: Vec<Vector3<f64>> = planes.iter().map(|p| p.normal).collect();
    let pts = plane_points(&mut rng, &robot, &planes, 40);
    let (w, _) = model
        .observation_matrix(
            model.nominal(),
            &Measurements::PlaneDifferences { normals: normals.clone(), points: pts },
        )
        .unwrap();
    let sel = select_independent_columns(&w, None, None).unwrap();
    eprintln!(
        "plane differences (4 planes, d' unknown): rank {} (SVD {}), dropped {:?}",
        sel.rank(),
        sel.svd_rank,
        names_of(&model, &sel.dropped)
    );
    let truth = perturbed(&mut rng, &model, &sel.kept);
    let real = model.to_robot(&truth).unwrap();
    let m = Measurements::PlaneDifferences {
        normals,
        points: plane_points(&mut rng, &real, &planes, 50),
    };
    for method in [Method::IteratedLeastSquares, Method::LevenbergMarquardt] {
        // the set from consistent (nominal) data, as for the autonomous methods
        let options = CalibrationOptions {
            method,
            parameters: ParameterChoice::Indices(sel.kept.clone()),
            ..Default::default()
        };
        let r = calibrate(&model, &m, &options, None).unwrap();
        print_result(&format!("plane differences, noise-free, {method:?}"), &r);
        let err = max_error(&r, &truth);
        eprintln!("  max |xi_hat - xi_true| = {err:.2e}");
        assert_eq!(r.identified, sel.kept);
        assert!(err < 1e-8, "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// compensation

#[test]
fn compensation_reduces_the_pose_error() {
    let s = setup(80, pose_measurements);
    let mut rng = ChaCha8Rng::seed_from_u64(81);
    // [position before, after 1, after 2, after 3 corrections], orientation the same; max and rms
    let mut max_p = [0.0f64; 4];
    let mut max_o = [0.0f64; 4];
    let mut sum_p = [0.0f64; 4];
    let count = 20;
    for _ in 0..count {
        let q_true = well_conditioned_q(&mut rng, &s.robot);
        let desired = s.real.tool_pose(&q_true).unwrap();
        // the current configuration: near the target's
        let q0: Vec<f64> = q_true.iter().map(|v| v + rng.random_range(-0.1..0.1)).collect();
        for k in 1..=3 {
            let options = CompensationOptions { corrections: k, ..Default::default() };
            let c = compensate(&s.robot, &s.real, &desired, &q0, &options).unwrap();
            // the nominal IGM solves the nominal robot exactly
            let nominal_pose = s.robot.tool_pose(&c.nominal_q).unwrap();
            assert!(kinesight_spatial::pose_error(&desired, &nominal_pose).norm() < 1e-11);
            let (p0, o0) = (
                c.error_before.fixed_rows::<3>(0).norm(),
                c.error_before.fixed_rows::<3>(3).norm(),
            );
            let (p, o) =
                (c.error_after.fixed_rows::<3>(0).norm(), c.error_after.fixed_rows::<3>(3).norm());
            if k == 1 {
                max_p[0] = max_p[0].max(p0);
                max_o[0] = max_o[0].max(o0);
                sum_p[0] += p0 * p0;
            }
            max_p[k] = max_p[k].max(p);
            max_o[k] = max_o[k].max(o);
            sum_p[k] += p * p;
        }
    }
    let rms: Vec<String> =
        sum_p.iter().map(|v| format!("{:.2e}", (v / count as f64).sqrt())).collect();
    eprintln!(
        "compensation over {count} poses (0, 1, 2, 3 corrections): max position error {:?} m, rms {rms:?} m, max orientation error {:?} rad",
        max_p.map(|v| format!("{v:.2e}")),
        max_o.map(|v| format!("{v:.2e}"))
    );
    assert!(max_p[0] > 1e-3, "the uncompensated error is millimetres");
    // one differential correction (Figure 1.8): first-order, so the residual is second order
    assert!(max_p[1] < max_p[0] / 30.0 && max_o[1] < max_o[0] / 10.0);
    // repeated corrections converge quadratically
    assert!(max_p[2] < max_p[1] / 100.0 && max_p[3] < 1e-10 && max_o[3] < 1e-10);
}

#[test]
fn numeric_igm_reaches_reachable_poses() {
    let robot = rx90();
    let mut rng = ChaCha8Rng::seed_from_u64(90);
    for _ in 0..10 {
        let q = random_q(&mut rng, &robot);
        let target = robot.tool_pose(&q).unwrap();
        let start: Vec<f64> = q.iter().map(|v| v + rng.random_range(-0.3..0.3)).collect();
        let s = numeric_igm(&robot, &target, &start, &IgmOptions::default()).unwrap();
        assert!(s.residual < 1e-12);
    }
    // an unreachable pose fails cleanly
    let far = Pose::from_parts(
        nalgebra::Translation3::new(5.0, 0.0, 0.0),
        nalgebra::Rotation3::identity(),
    );
    let e = numeric_igm(&robot, &far, &[0.1; 6], &IgmOptions::default()).unwrap_err();
    assert!(matches!(e, CalibrationError::IgmNotConverged { .. }), "{e}");
}

// ---------------------------------------------------------------------------------------------
// bad input

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let robot = rx90();
    let model = CalibrationModel::new(&robot).unwrap();
    let q = vec![0.1, -0.4, 0.7, 0.3, 0.6, -0.2];
    let one = pose_measurements(&robot, std::slice::from_ref(&q));
    // too few equations
    let e = calibrate(&model, &one, &CalibrationOptions::default(), None).unwrap_err();
    assert!(matches!(e, CalibrationError::TooFewEquations { .. }), "{e}");
    assert!(e.to_string().contains("too few equations"), "{e}");
    // empty
    let e = calibrate(&model, &Measurements::Poses(vec![]), &CalibrationOptions::default(), None)
        .unwrap_err();
    assert!(matches!(e, CalibrationError::TooFewEquations { .. }), "{e}");
    // wrong joint-vector length
    let bad = Measurements::Poses(vec![PoseMeasurement {
        q: vec![0.0; 5],
        world_from_tool: Pose::identity(),
    }]);
    let e = calibrate(&model, &bad, &CalibrationOptions::default(), None).unwrap_err();
    assert!(e.to_string().contains("measurement 0") && e.to_string().contains("expected 6"), "{e}");
    // NaN joint value and NaN measurement
    let mut qn = q.clone();
    qn[2] = f64::NAN;
    let bad =
        Measurements::Positions(vec![PositionMeasurement { q: qn, position: Vector3::zeros() }]);
    assert!(calibrate(&model, &bad, &CalibrationOptions::default(), None).is_err());
    let bad = Measurements::Positions(vec![PositionMeasurement {
        q: q.clone(),
        position: Vector3::new(f64::NAN, 0.0, 0.0),
    }]);
    let e = calibrate(&model, &bad, &CalibrationOptions::default(), None).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
    // NaN / wrong-length parameter vector
    let mut xi = model.nominal().clone();
    xi[3] = f64::NAN;
    let e = model.pose(&xi, &q).unwrap_err();
    assert!(e.to_string().contains("d_z"), "{e}");
    assert!(matches!(
        model.to_robot(&DVector::zeros(3)),
        Err(CalibrationError::ParameterCount { expected: 37, got: 3 })
    ));
    let options = CalibrationOptions { initial: Some(DVector::zeros(36)), ..Default::default() };
    assert!(calibrate(&model, &one, &options, None).is_err());
    // bad plane index and zero normal
    let bad = Measurements::PlanePoints {
        planes: vec![Plane::from_normalised(0.0, 0.0, -1.0)],
        points: vec![PlanePoint { plane: 3, q: q.clone() }],
    };
    let e = calibrate(&model, &bad, &CalibrationOptions::default(), None).unwrap_err();
    assert!(e.to_string().contains("plane index 3"), "{e}");
    let bad = Measurements::PlaneDifferences { normals: vec![Vector3::zeros()], points: vec![] };
    assert!(calibrate(&model, &bad, &CalibrationOptions::default(), None).is_err());
    // explicit non-identifiable parameters give a rank error
    let qs: Vec<Vec<f64>> = {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        (0..20).map(|_| random_q(&mut rng, &robot)).collect()
    };
    let m = pose_measurements(&robot, &qs);
    let r3 = model.index_of("r3").unwrap();
    let r2 = model.index_of("r2").unwrap();
    let options = CalibrationOptions {
        parameters: ParameterChoice::Indices(vec![r2, r3]),
        ..Default::default()
    };
    let e = calibrate(&model, &m, &options, None).unwrap_err();
    assert!(matches!(e, CalibrationError::RankDeficient { rank: 1, columns: 2, .. }), "{e}");
    let options = CalibrationOptions {
        parameters: ParameterChoice::Indices(vec![r2, r2]),
        ..Default::default()
    };
    assert!(matches!(
        calibrate(&model, &m, &options, None),
        Err(CalibrationError::ParameterIndex { .. })
    ));
    // bad options
    let options = CalibrationOptions {
        weights: RowWeights { position: f64::NAN, orientation: 1.0 },
        ..Default::default()
    };
    assert!(matches!(calibrate(&model, &m, &options, None), Err(CalibrationError::Option { .. })));
    // a robot without MDH parameters
    let urdf_like = Robot::new(
        "x",
        vec![Joint::from_placement("j", JointType::Revolute, Pose::identity(), 0.0, 0.0)],
    );
    let e = CalibrationModel::new(&urdf_like).unwrap_err();
    assert!(e.to_string().contains("Khalil-Kleinfinger"), "{e}");
    assert!(matches!(
        CalibrationModel::new(&Robot::new("empty", vec![])),
        Err(CalibrationError::NoJoints)
    ));
    // a non-finite desired pose for compensation
    let mut p = Pose::identity();
    p.translation.vector.x = f64::INFINITY;
    assert!(compensate(&robot, &robot, &p, &q, &CompensationOptions::default()).is_err());
}
