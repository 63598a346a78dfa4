//! Dynamic identification on simulated data (section 1.6): an RX-90 with random physically valid
//! parameters along an optimised exciting trajectory. Oracles: exact recovery of the base
//! parameters on noise-free data, the least-squares statistics on noisy data (the true values
//! within 3 sigma), the block-triangular structure (sequential identification), the data pipeline
//! (filtering, differentiation, parallel decimation), and physical consistency of the SDP fit.

use kinesight_identify::base_parameters::{
    BaseParameterOptions, BaseParameters, numeric_base_parameters,
};
#[cfg(feature = "sdp")]
use kinesight_identify::identification::consistent::{
    ConsistentOptions, base_feasibility, consistent_least_squares, is_physically_consistent,
};
use kinesight_identify::identification::data::{self, Columns, RawLog, StackOptions};
use kinesight_identify::identification::{
    ExcitationOptions, FourierTrajectory, LeastSquaresOptions, LsMethod, ProcessingOptions,
    SequentialStep, least_squares, optimise_exciting_trajectory, ordinary_least_squares,
    sequential_least_squares, weighted_least_squares,
};
use kinesight_robot::{DynamicsOptions, JointDrive, LinkInertia, Robot, description};
use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn randomised(robot: &Robot, seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut robot = robot.clone();
    for joint in robot.joints_mut() {
        let m = rng.random_range(1.0..5.0);
        let com = Vector3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        let a = Matrix3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        joint.inertia =
            LinkInertia::from_mass_com(m, com, a * a.transpose() + Matrix3::identity() * 0.02);
        joint.drive = JointDrive::khalil(
            rng.random_range(0.2..0.5),
            rng.random_range(0.5..2.0),
            rng.random_range(0.5..2.0),
        );
    }
    robot
}

struct Setup {
    robot: Robot,
    base: BaseParameters,
    trajectory: FourierTrajectory,
}

fn setup(seed: u64) -> Setup {
    let robot = randomised(&description::load("rx90").unwrap(), seed);
    let base = numeric_base_parameters(&robot, &BaseParameterOptions::default()).unwrap();
    let options =
        ExcitationOptions { iterations: 30, initial: 5, points: 60, seed, ..Default::default() };
    let excitation = optimise_exciting_trajectory(&robot, &base, &options, None).unwrap();
    Setup { robot, base, trajectory: excitation.trajectory }
}

fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

#[test]
fn exciting_trajectory_respects_the_limits_and_improves_the_condition_number() {
    let robot = randomised(&description::load("rx90").unwrap(), 1);
    let base = numeric_base_parameters(&robot, &BaseParameterOptions::default()).unwrap();
    let options =
        ExcitationOptions { iterations: 40, initial: 4, points: 60, seed: 5, ..Default::default() };
    let mut calls = 0;
    let mut progress = |_p: kinesight_identify::identification::Progress| calls += 1;
    let result =
        optimise_exciting_trajectory(&robot, &base, &options, Some(&mut progress)).unwrap();
    assert_eq!(calls, 44);
    assert!(result.criterion < result.history[0], "{} !< {}", result.criterion, result.history[0]);
    assert!(result.criterion.is_finite() && result.criterion < 1e4, "cond {}", result.criterion);
    for (j, e) in result.trajectory.extrema(2000).iter().enumerate() {
        let l = robot.joints()[j].limits.unwrap();
        assert!(e[0] >= l.lower + 0.04 && e[1] <= l.upper - 0.04, "joint {j}: range {e:?}");
        assert!(e[2] <= 1.5 * 1.001 && e[3] <= 4.0 * 1.001, "joint {j}: {e:?}");
    }
    // Deterministic.
    let again = optimise_exciting_trajectory(&robot, &base, &options, None).unwrap();
    assert_eq!(again.trajectory, result.trajectory);
}

#[test]
fn noise_free_identification_recovers_the_base_parameters() {
    let s = setup(21);
    let samples = data::simulate(
        &s.robot,
        &s.trajectory,
        50.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    let estimate = ordinary_least_squares(&system, &LeastSquaresOptions::default()).unwrap();
    let truth = s.base.base_values_of(&s.robot).unwrap();
    let scale = truth.amax();
    let worst = (0..truth.len())
        .map(|i| (estimate.values[i] - truth[i]).abs() / truth[i].abs().max(1e-3 * scale))
        .fold(0.0, f64::max);
    assert!(worst < 1e-8, "relative recovery error {worst:e}");
    assert!(estimate.relative_error < 1e-10);
    // The normal equations with refinement give the same estimate and statistics.
    let normal = LeastSquaresOptions { method: LsMethod::NormalEquations, ..Default::default() };
    let fast = ordinary_least_squares(&system, &normal).unwrap();
    let diff = (&fast.values - &estimate.values).amax() / scale;
    assert!(diff < 1e-10, "normal equations vs QR: {diff:e}");
    assert!((fast.condition / estimate.condition - 1.0).abs() < 1e-6);
    // The second trajectory predicts the torques exactly too (cross validation, 1.6.5).
    let other = setup(22).trajectory;
    let validation_samples =
        data::simulate(&s.robot, &other, 50.0, 5.0, DynamicsOptions::default()).unwrap();
    let validation = data::stack(
        &s.robot,
        &validation_samples,
        Columns::Base(&s.base),
        &StackOptions::default(),
        None,
    )
    .unwrap()
    .validate(&estimate.values)
    .unwrap();
    assert!(validation.rms.iter().all(|r| *r < 1e-8), "{:?}", validation.rms);
    println!("noise-free: max relative error {worst:.2e}, cond(W) {:.1}", estimate.condition);
}

#[test]
fn noisy_identification_brackets_the_truth_within_three_sigma() {
    let s = setup(31);
    let mut samples = data::simulate(
        &s.robot,
        &s.trajectory,
        40.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let noise = 0.5;
    for v in samples.tau.iter_mut() {
        *v += noise * gaussian(&mut rng);
    }
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    let estimate = ordinary_least_squares(&system, &LeastSquaresOptions::default()).unwrap();
    let truth = s.base.base_values_of(&s.robot).unwrap();
    assert!((estimate.sigma_rho / noise - 1.0).abs() < 0.05, "sigma_rho {}", estimate.sigma_rho);
    let z: Vec<f64> =
        (0..truth.len()).map(|i| (estimate.values[i] - truth[i]) / estimate.std[i]).collect();
    let within1 = z.iter().filter(|v| v.abs() <= 1.0).count() as f64 / z.len() as f64;
    assert!(z.iter().all(|v| v.abs() < 3.0), "normalised errors {z:?}");
    assert!((0.5..0.86).contains(&within1), "fraction within 1 sigma {within1}");
    // The covariance [1.161] is calibrated: over 30 noise realisations on the same regressor,
    // the normalised errors fall within 1, 2 and 3 sigma at the Gaussian rates.
    let clean = data::simulate(
        &s.robot,
        &s.trajectory,
        40.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let clean =
        data::stack(&s.robot, &clean, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    let mut all = Vec::new();
    for seed in 0..30 {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let y = clean.y.map(|v| v + noise * gaussian(&mut rng));
        let e =
            least_squares::solve(&clean.w, &y, None, &clean.names, &LeastSquaresOptions::default())
                .unwrap();
        all.extend((0..truth.len()).map(|i| ((e.values[i] - truth[i]) / e.std[i]).abs()));
    }
    let rate = |k: f64| all.iter().filter(|v| **v <= k).count() as f64 / all.len() as f64;
    println!(
        "coverage over 30 x {} estimates: 1 sigma {:.3}, 2 sigma {:.3}, 3 sigma {:.4}",
        truth.len(),
        rate(1.0),
        rate(2.0),
        rate(3.0)
    );
    assert!(
        (rate(1.0) - 0.683).abs() < 0.04 && (rate(2.0) - 0.954).abs() < 0.02 && rate(3.0) > 0.99
    );
    // %sigma [1.163] and the 10 % threshold: the table flags exactly the poorly identified.
    let flagged = estimate.poorly_identified(10.0);
    let table = estimate.table(10.0);
    assert_eq!(table.lines().filter(|l| l.ends_with(" *")).count(), flagged.len());
    println!("{table}");
    println!(
        "noisy: {} of {} within 1 sigma, max |z| {:.2}",
        (within1 * z.len() as f64).round(),
        z.len(),
        z.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    );
}

#[test]
fn weighted_least_squares_finds_the_joint_noise_levels() {
    let s = setup(41);
    let mut samples = data::simulate(
        &s.robot,
        &s.trajectory,
        40.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(78);
    let levels = [2.0, 2.0, 1.0, 0.05, 0.05, 0.02];
    for k in 0..samples.len() {
        for (j, l) in levels.iter().enumerate() {
            samples.tau[(k, j)] += l * gaussian(&mut rng);
        }
    }
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    let weighted = weighted_least_squares(&system, &LeastSquaresOptions::default()).unwrap();
    for (j, l) in levels.iter().enumerate() {
        assert!(
            (weighted.joint_sigma[j] / l - 1.0).abs() < 0.15,
            "joint {j}: {} vs {l}",
            weighted.joint_sigma[j]
        );
    }
    let truth = s.base.base_values_of(&s.robot).unwrap();
    let e = &weighted.estimate;
    assert!((e.sigma_rho - 1.0).abs() < 0.1);
    for i in 0..truth.len() {
        assert!(
            (e.values[i] - truth[i]).abs() < 3.5 * e.std[i],
            "{}: {} vs {} +- {}",
            e.names[i],
            e.values[i],
            truth[i],
            e.std[i]
        );
    }
    // Weighting helps the wrist parameters, measured with little noise.
    let wrist: Vec<usize> = (0..truth.len()).filter(|&i| s.base.joint_of(i) >= 3).collect();
    let sum = |est: &kinesight_identify::identification::Estimate| {
        wrist.iter().map(|&i| est.std[i]).sum::<f64>()
    };
    assert!(
        sum(e) < 0.5 * sum(&weighted.ordinary),
        "weighted {} vs ordinary {}",
        sum(e),
        sum(&weighted.ordinary)
    );
}

#[test]
fn sequential_identification_follows_the_block_triangular_structure() {
    let s = setup(51);
    let samples = data::simulate(
        &s.robot,
        &s.trajectory,
        40.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    let steps =
        [SequentialStep { joints: vec![3, 4, 5] }, SequentialStep { joints: vec![0, 1, 2] }];
    let sequential =
        sequential_least_squares(&system, &steps, &LeastSquaresOptions::default()).unwrap();
    let truth = s.base.base_values_of(&s.robot).unwrap();
    assert_eq!(sequential.steps.len(), 2);
    let wrist = (0..truth.len()).filter(|&i| s.base.joint_of(i) >= 3).count();
    assert_eq!(sequential.steps[0].values.len(), wrist);
    let worst = (0..truth.len())
        .map(|i| (sequential.values[i] - truth[i]).abs() / (1.0 + truth[i].abs()))
        .fold(0.0, f64::max);
    assert!(worst < 1e-8, "{worst:e}");
    // The shoulder first is refused: its equations involve the wrist's parameters.
    let wrong =
        [SequentialStep { joints: vec![0, 1, 2] }, SequentialStep { joints: vec![3, 4, 5] }];
    assert!(sequential_least_squares(&system, &wrong, &LeastSquaresOptions::default()).is_err());
}

#[test]
fn processed_measurements_with_parallel_decimation_identify_well() {
    let s = setup(61);
    let rate = 500.0;
    let period = s.trajectory.period();
    let clean =
        data::simulate(&s.robot, &s.trajectory, rate, period, DynamicsOptions::default()).unwrap();
    // Encoders quantise q (1e-5 rad); the torques carry white noise and a 60 Hz ripple.
    let mut rng = ChaCha8Rng::seed_from_u64(62);
    let q = clean.q.map(|v| (v / 1e-5).round() * 1e-5);
    let mut tau = clean.tau.clone();
    for k in 0..tau.nrows() {
        for j in 0..tau.ncols() {
            tau[(k, j)] += 0.3 * gaussian(&mut rng)
                + 0.5 * (2.0 * std::f64::consts::PI * 60.0 * clean.time[k] + j as f64).sin();
        }
    }
    let raw = RawLog { time: clean.time.clone(), q, qd: None, tau };
    let processing = ProcessingOptions { cutoff_hz: Some(10.0), ..Default::default() };
    let samples = data::process(&raw, &processing).unwrap();
    // Differentiation is accurate in the interior.
    let interior = 50..samples.len() - 50;
    let offset = (samples.time[0] * rate).round() as usize;
    let mut qd_err: f64 = 0.0;
    let mut qdd_err: f64 = 0.0;
    for k in interior {
        for j in 0..6 {
            qd_err = qd_err.max((samples.qd[(k, j)] - clean.qd[(k + offset, j)]).abs());
            qdd_err = qdd_err.max((samples.qdd[(k, j)] - clean.qdd[(k + offset, j)]).abs());
        }
    }
    assert!(qd_err < 2e-3 && qdd_err < 5e-2, "qd error {qd_err}, qdd error {qdd_err}");
    let stack = StackOptions { decimation: 10, ..Default::default() };
    let mut stages = Vec::new();
    let mut progress =
        |p: kinesight_identify::identification::Progress| stages.push(p.stage.to_string());
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &stack, Some(&mut progress))
            .unwrap();
    assert!(stages.iter().any(|s| s == "parallel filtering"));
    assert_eq!(system.instants, samples.len().div_ceil(10));
    let estimate = ordinary_least_squares(&system, &LeastSquaresOptions::default()).unwrap();
    let truth = s.base.base_values_of(&s.robot).unwrap();
    // The well-identified parameters are close to the truth; prediction is good on new data.
    for i in 0..truth.len() {
        if estimate.relative_std[i] < 2.0 {
            assert!(
                (estimate.values[i] - truth[i]).abs()
                    < 0.05 * truth[i].abs() + 4.0 * estimate.std[i],
                "{}: {} vs {}",
                estimate.names[i],
                estimate.values[i],
                truth[i]
            );
        }
    }
    let other = setup(62).trajectory;
    let check = data::simulate(&s.robot, &other, 50.0, 6.0, DynamicsOptions::default()).unwrap();
    let v = data::stack(&s.robot, &check, Columns::Base(&s.base), &StackOptions::default(), None)
        .unwrap()
        .validate(&estimate.values)
        .unwrap();
    for (j, r) in v.rms.iter().enumerate() {
        assert!(
            *r < 0.05 * v.measured_rms[j].max(1.0),
            "joint {j}: RMS {r} of {}",
            v.measured_rms[j]
        );
    }
    println!("processed data: held-out RMS {:?}", v.rms);
}

#[cfg(feature = "sdp")]
fn standard_system(
    s: &Setup,
    samples: &kinesight_identify::identification::Samples,
) -> kinesight_identify::identification::IdentificationSystem {
    data::stack(&s.robot, samples, Columns::Standard(s.base.layout), &StackOptions::default(), None)
        .unwrap()
}

#[cfg(feature = "sdp")]
#[test]
fn consistent_identification_is_feasible_and_physical() {
    let s = setup(71);
    let samples = data::simulate(
        &s.robot,
        &s.trajectory,
        40.0,
        s.trajectory.period(),
        DynamicsOptions::default(),
    )
    .unwrap();
    let system = standard_system(&s, &samples);
    let fit = consistent_least_squares(&system, &ConsistentOptions::default()).unwrap();
    for (j, link) in fit.links.iter().enumerate() {
        assert!(link.m > 0.0 && is_physically_consistent(link), "link {}: {link:?}", j + 1);
        assert!(fit.min_eigenvalues[j] >= 0.9e-8, "{:?}", fit.min_eigenvalues);
    }
    // The true parameters are consistent, so the fit reproduces the true base parameters.
    let truth = s.base.base_values_of(&s.robot).unwrap();
    let theta = s.base.base_values(fit.values.as_slice()).unwrap();
    let scale = truth.amax();
    for i in 0..truth.len() {
        assert!(
            (theta[i] - truth[i]).abs() < 1e-4 * scale,
            "{}: {} vs {}",
            s.base.base_names()[i],
            theta[i],
            truth[i]
        );
    }
    assert!(fit.relative_error < 1e-4, "{}", fit.relative_error);
    let truth_feasibility = base_feasibility(&s.base, &truth, None).unwrap();
    assert!(truth_feasibility.feasible, "{}", truth_feasibility.distance);
}

#[cfg(feature = "sdp")]
#[test]
fn consistent_identification_repairs_what_least_squares_gets_wrong() {
    // A light wrist link without friction, short noisy data: ordinary least squares returns base
    // parameters that no physical robot has; the SDP fit stays physical.
    let mut robot = randomised(&description::load("rx90").unwrap(), 81);
    let wrist = robot.joints_mut().last_mut().unwrap();
    wrist.inertia = LinkInertia::from_mass_com(
        0.05,
        Vector3::new(0.0, 0.0, 0.01),
        Matrix3::from_diagonal(&Vector3::new(2e-5, 2e-5, 1e-5)),
    );
    wrist.drive = JointDrive::khalil(1e-4, 0.0, 0.0);
    let base = numeric_base_parameters(&robot, &BaseParameterOptions::default()).unwrap();
    let options = ExcitationOptions {
        iterations: 20,
        initial: 4,
        points: 60,
        seed: 81,
        ..Default::default()
    };
    let trajectory =
        optimise_exciting_trajectory(&robot, &base, &options, None).unwrap().trajectory;
    let mut samples =
        data::simulate(&robot, &trajectory, 20.0, 3.0, DynamicsOptions::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(82);
    for v in samples.tau.iter_mut() {
        *v += 0.5 * gaussian(&mut rng);
    }
    let ols_system =
        data::stack(&robot, &samples, Columns::Base(&base), &StackOptions::default(), None)
            .unwrap();
    let ols = ordinary_least_squares(&ols_system, &LeastSquaresOptions::default()).unwrap();
    let names = base.base_names();
    let value = |n: &str| ols.values[names.iter().position(|x| x == n).unwrap()];
    let negative: Vec<&str> =
        ["ZZ6", "Ia6", "Fs6", "Fv6"].into_iter().filter(|n| value(n) < 0.0).collect();
    let feasibility = base_feasibility(&base, &ols.values, Some(&ols.std)).unwrap();
    assert!(!feasibility.feasible, "OLS base parameters should be unrealisable here");
    assert!(feasibility.distance > 0.5, "distance {} sigma", feasibility.distance);
    assert!(!negative.is_empty(), "expected a negative ZZ6/Ia6/Fs6/Fv6 from OLS");
    let system = data::stack(
        &robot,
        &samples,
        Columns::Standard(base.layout),
        &StackOptions::default(),
        None,
    )
    .unwrap();
    let fit = consistent_least_squares(&system, &ConsistentOptions::default()).unwrap();
    assert!(fit.links.iter().all(|l| l.m > 0.0 && is_physically_consistent(l)));
    let theta = base.base_values(fit.values.as_slice()).unwrap();
    assert!(base_feasibility(&base, &theta, Some(&ols.std)).unwrap().feasible);
    let drive: Vec<f64> = (0..6)
        .flat_map(|j| [fit.values[j * 13 + 10], fit.values[j * 13 + 11], fit.values[j * 13 + 12]])
        .collect();
    assert!(drive.iter().all(|v| *v >= -1e-7), "{drive:?}");
    // The physical fit costs little in residual.
    assert!(
        fit.residual_norm < 1.05 * ols.residual_norm,
        "{} vs {}",
        fit.residual_norm,
        ols.residual_norm
    );
    println!(
        "OLS negative: {negative:?}; OLS distance to realisable: {:.2} sigma; SDP residual {:.4} vs OLS {:.4}",
        feasibility.distance, fit.residual_norm, ols.residual_norm
    );
}

#[test]
fn bad_inputs_are_errors() {
    let s = setup(91);
    let samples =
        data::simulate(&s.robot, &s.trajectory, 10.0, 0.4, DynamicsOptions::default()).unwrap();
    let system =
        data::stack(&s.robot, &samples, Columns::Base(&s.base), &StackOptions::default(), None)
            .unwrap();
    // 5 instants x 6 joints = 30 rows for 52 parameters: an error, not a panic.
    assert!(ordinary_least_squares(&system, &LeastSquaresOptions::default()).is_err());
    let mut broken = samples.clone();
    broken.tau[(0, 0)] = f64::NAN;
    assert!(
        data::stack(&s.robot, &broken, Columns::Base(&s.base), &StackOptions::default(), None)
            .is_err()
    );
    assert!(
        data::stack(
            &s.robot,
            &samples,
            Columns::Base(&s.base),
            &StackOptions { decimation: 0, ..Default::default() },
            None
        )
        .is_err()
    );
    let raw = RawLog {
        time: vec![0.0, 0.0, 1.0],
        q: DMatrix::zeros(3, 6),
        qd: None,
        tau: DMatrix::zeros(3, 6),
    };
    assert!(data::process(&raw, &ProcessingOptions::default()).is_err());
    #[cfg(feature = "sdp")]
    {
        let system = standard_system(&s, &samples);
        let bad = ConsistentOptions { nominal: Some(vec![0.0; 3]), ..Default::default() };
        assert!(consistent_least_squares(&system, &bad).is_err());
        assert!(base_feasibility(&s.base, &nalgebra::DVector::zeros(3), None).is_err());
    }
}
