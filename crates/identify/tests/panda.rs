//! The Franka Emika Panda: the published (feasible) parameters of Gaz et al. (RA-L 2019) in
//! calib/robots/panda.toml against the paper's tables, and identification from the paper's own
//! exciting-trajectory log (../shared/testdata/franka-panda-dynident, GPL-3.0, read in place;
//! set KINESIGHT_TESTDATA to another testdata folder).

use std::path::PathBuf;

use kinesight_identify::base_parameters::{
    BaseParameterOptions, BaseParameters, numeric_base_parameters,
};
use kinesight_identify::identification::consistent::is_physically_consistent;
#[cfg(feature = "sdp")]
use kinesight_identify::identification::consistent::{
    ConsistentOptions, base_feasibility, consistent_least_squares,
};
use kinesight_identify::identification::data::{self, Columns, Samples, StackOptions};
use kinesight_identify::identification::{
    LeastSquaresOptions, ProcessingOptions, VelocitySource, log, ordinary_least_squares,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, Robot, description};
use nalgebra::DMatrix;

/// Coulomb + viscous + offset per joint, no rotor inertia (the Panda's torque sensors are on the
/// link side of the gears).
const LAYOUT: RegressorLayout =
    RegressorLayout { rotor_inertia: false, friction: true, offset: true };

fn testdata() -> Option<PathBuf> {
    let matlab = kinesight_testkit::testdata("franka-panda-dynident/matlab")?;
    matlab.parent().map(PathBuf::from)
}

fn panda() -> Robot {
    description::load("panda").unwrap()
}

fn base(robot: &Robot, layout: RegressorLayout) -> BaseParameters {
    let options = BaseParameterOptions { layout, ..Default::default() };
    let base = numeric_base_parameters(robot, &options).unwrap();
    assert!(base.consistent());
    base
}

/// Gaz et al.'s friction model (supplementary Table I):
/// `phi1 / (1 + exp(-phi2 (qd + phi3))) - phi1 / (1 + exp(-phi2 phi3))`.
fn paper_friction(j: usize, qd: f64) -> f64 {
    const PHI1: [f64; 7] = [0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489];
    const PHI2: [f64; 7] = [5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336];
    const PHI3: [f64; 7] = [0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526];
    PHI1[j] / (1.0 + (-PHI2[j] * (qd + PHI3[j])).exp())
        - PHI1[j] / (1.0 + (-PHI2[j] * PHI3[j]).exp())
}

/// The paper's model (published p-hat with Newton-Euler, and its friction) along the samples.
fn paper_model(robot: &Robot, samples: &Samples) -> DMatrix<f64> {
    let mut tau = data::inverse_dynamics(
        robot,
        &samples.q,
        &samples.qd,
        &samples.qdd,
        DynamicsOptions::rigid_body(),
    )
    .unwrap();
    for k in 0..samples.len() {
        for j in 0..7 {
            tau[(k, j)] += paper_friction(j, samples.qd[(k, j)]);
        }
    }
    tau
}

fn rms_per_joint(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| ((a.column(j) - b.column(j)).norm_squared() / a.nrows() as f64).sqrt())
        .collect()
}

fn fmt(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(" ")
}

#[test]
fn published_parameters_reproduce_the_papers_dynamic_coefficients() {
    // Table III, column pi(p-hat): the base parameters of the retrieved feasible set, in the
    // paper's order (4 decimals); its "----" entries (XYR3, XZ6) are absent there.
    let robot = panda();
    let base =
        base(&robot, RegressorLayout { rotor_inertia: false, friction: false, offset: false });
    assert_eq!(base.count(), 43, "43 dynamic coefficients: {:?}", base.base_names());
    let theta = base.base_values_of(&robot).unwrap();
    let names = base.base_names();
    let value = |name: &str| {
        let k = names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("{name} not in {names:?}"));
        theta[k]
    };
    let table: [(&str, f64); 41] = [
        ("ZZR1", 0.0373),
        ("XXR2", 0.9896),
        ("XY2", -0.0040),
        ("XZ2", 0.0103),
        ("YZ2", 0.0008),
        ("ZZR2", 1.0358),
        ("XXR3", 0.0116),
        ("XZ3", -0.0055),
        ("YZ3", -0.0044),
        ("ZZR3", 0.1245),
        ("XXR4", 0.5408),
        ("XYR4", 0.1388),
        ("XZ4", 0.0039),
        ("YZ4", -0.0016),
        ("ZZR4", 0.6325),
        ("XXR5", -0.0075),
        ("XY5", -0.0015),
        ("XZ5", -0.0046),
        ("YZ5", 0.0022),
        ("ZZR5", 0.0276),
        ("XXR6", -0.0009),
        ("XYR6", 0.0055),
        ("YZ6", -0.0001),
        ("ZZR6", 0.0304),
        ("XXR7", 0.0024),
        ("XY7", -0.0004),
        ("XZ7", -0.0017),
        ("YZ7", -0.0005),
        ("ZZ7", 0.0049),
        ("MX2", -0.0020),
        ("MYR2", -3.1043),
        ("MXR3", 0.6842),
        ("MYR3", 0.0282),
        ("MXR4", -0.4901),
        ("MYR4", 1.7207),
        ("MX5", -0.0147),
        ("MYR5", 0.0824),
        ("MXR6", 0.1650),
        ("MYR6", -0.0688),
        ("MX7", 0.0077),
        ("MY7", -0.0031),
    ];
    // XZ7 and YZ7 are about O7, which is on joint 7 in the paper and on the flange here
    // (r7 = 0.107): move link 7 to the paper's frame for them.
    let link7 = robot.joints()[6]
        .inertia
        .transformed(&nalgebra::Matrix3::identity(), &nalgebra::Vector3::new(0.0, 0.0, 0.107));
    // Four printed values disagree with the paper's own expressions evaluated on its Tables VIII
    // and IX (e.g. MYR5 = c5y m5 - c6z m6 = 0.0679, printed 0.0824); our identification on the
    // same log gives XXR5 0.024, ZZR5 0.021, MYR5 0.083, YZ6 0.009 (see the held-out test).
    let inconsistent = ["XXR5", "ZZR5", "MYR5", "YZ6"];
    let mut worst: f64 = 0.0;
    for (name, published) in table {
        let ours = match name {
            "XZ7" => link7.xz,
            "YZ7" => link7.yz,
            _ => value(name),
        };
        let err = (ours - published).abs();
        if inconsistent.contains(&name) {
            println!("{name}: ours {ours:.4}, printed {published} (inconsistent in the paper)");
            continue;
        }
        worst = worst.max(err);
        assert!(err < 1.5e-4, "{name}: ours {ours:.5}, published {published}");
    }
    println!("Table III pi(p-hat): 37 coefficients agree within {worst:.1e}");
    assert!(names.iter().any(|n| n == "XYR3") && names.iter().any(|n| n == "XZ6"));
    // Every published link is physically consistent.
    assert!(robot.joints().iter().all(|j| is_physically_consistent(&j.inertia)));
}

struct Data {
    robot: Robot,
    samples: Samples,
}

fn load(velocity: VelocitySource) -> Option<Data> {
    let folder = testdata()?;
    let robot = panda();
    let raw = log::read_franka_log(&folder, 7).unwrap();
    assert_eq!(raw.time.len(), 20544);
    let processing = ProcessingOptions { cutoff_hz: Some(5.0), velocity, ..Default::default() };
    let samples = data::process(&raw, &processing).unwrap();
    Some(Data { robot, samples })
}

#[test]
fn published_parameters_predict_the_gravity_torques_at_rest() {
    let Some(folder) = testdata() else { return };
    let raw = log::read_franka_log(&folder, 7).unwrap();
    let robot = panda();
    let mut data = robot.dynamics_data();
    // The log starts at rest (|qd| < 3e-3 rad/s over the first 15 samples, 17 ms).
    let rest = 15;
    let qd0 = raw.qd.as_ref().unwrap().rows(0, rest).amax();
    assert!(qd0 < 3e-3, "{qd0}");
    let mut measured = [0.0; 7];
    let mut predicted = [0.0; 7];
    for k in 0..rest {
        let q: Vec<f64> = raw.q.row(k).iter().cloned().collect();
        let g = robot.gravity_torques(&q, &mut data).unwrap();
        for j in 0..7 {
            measured[j] += raw.tau[(k, j)] / rest as f64;
            predicted[j] += g[j] / rest as f64;
        }
    }
    let diff: Vec<f64> = (0..7).map(|j| measured[j] - predicted[j]).collect();
    println!(
        "at rest: measured {}\n         gravity  {}\n         diff     {}",
        fmt(&measured),
        fmt(&predicted),
        fmt(&diff)
    );
    for j in 0..7 {
        // Static friction and sensor offsets (the paper's Coulomb levels reach 1.3 Nm; our
        // identified offsets 0.25 Nm) are all that separates them: observed within 0.52 Nm.
        assert!(
            diff[j].abs() < 0.6,
            "joint {}: measured {} vs gravity {}",
            j + 1,
            measured[j],
            predicted[j]
        );
    }
}

#[test]
fn identification_on_the_panda_log_predicts_held_out_torques() {
    let Some(Data { robot, samples }) = load(VelocitySource::Differentiate) else { return };
    let base = base(&robot, LAYOUT);
    assert_eq!(base.count(), 43 + 21);
    let (train, test) = samples.split(0.75);
    let stack = StackOptions::for_rule_of_500(train.len(), 7, base.count());
    let system = data::stack(&robot, &train, Columns::Base(&base), &stack, None).unwrap();
    let estimate = ordinary_least_squares(&system, &LeastSquaresOptions::default()).unwrap();
    println!("{}", estimate.table(10.0));
    let held_out =
        data::stack(&robot, &test, Columns::Base(&base), &StackOptions::default(), None).unwrap();
    let ours = held_out.validate(&estimate.values).unwrap();
    let paper = rms_per_joint(&test.tau, &paper_model(&robot, &test));
    let published = held_out.validate(&base.base_values_of(&robot).unwrap()).unwrap();
    println!("held-out RMS per joint (Nm), last 25 % of the log:");
    println!("  OLS (ours)                 {}", fmt(&ours.rms));
    println!("  paper's model (p-hat+sigm.) {}", fmt(&paper));
    println!("  p-hat without friction      {}", fmt(&published.rms));
    println!("  measured torque RMS         {}", fmt(&ours.measured_rms));
    println!(
        "  cond(W) {:.1}, relative error {:.2} %",
        estimate.condition,
        100.0 * estimate.relative_error
    );
    // The logged velocities (filtered) instead of differentiated positions.
    let measured = load(VelocitySource::Measured).unwrap().samples;
    let (train_m, test_m) = measured.split(0.75);
    let system_m = data::stack(&robot, &train_m, Columns::Base(&base), &stack, None).unwrap();
    let estimate_m = ordinary_least_squares(&system_m, &LeastSquaresOptions::default()).unwrap();
    let held_out_m =
        data::stack(&robot, &test_m, Columns::Base(&base), &StackOptions::default(), None).unwrap();
    println!(
        "  OLS, logged velocities      {}",
        fmt(&held_out_m.validate(&estimate_m.values).unwrap().rms)
    );
    // Our linear model (Coulomb + viscous + offset) predicts the held-out torques at least as
    // well as the paper's identified model with its sigmoidal friction.
    for (j, (r, p)) in ours.rms.iter().zip(&paper).enumerate() {
        assert!(*p < 1.0, "the paper's model, joint {}: {p}", j + 1);
        assert!(*r < 1.0 && *r <= p + 0.01, "joint {}: ours {r} vs paper {p}", j + 1);
    }
}

#[cfg(feature = "sdp")]
#[test]
fn consistent_identification_on_the_panda_log() {
    let Some(Data { robot, samples }) = load(VelocitySource::Differentiate) else { return };
    let base = base(&robot, LAYOUT);
    let (train, test) = samples.split(0.75);
    let stack = StackOptions::for_rule_of_500(train.len(), 7, base.count());
    let system = data::stack(&robot, &train, Columns::Standard(LAYOUT), &stack, None).unwrap();
    let nominal = LAYOUT.parameters(&robot);
    let fit = consistent_least_squares(
        &system,
        &ConsistentOptions { nominal: Some(nominal), ..Default::default() },
    )
    .unwrap();
    // Is the ordinary estimate physically realisable?
    let ols_system = data::stack(&robot, &train, Columns::Base(&base), &stack, None).unwrap();
    let ols = ordinary_least_squares(&ols_system, &LeastSquaresOptions::default()).unwrap();
    let feasibility = base_feasibility(&base, &ols.values, Some(&ols.std)).unwrap();
    println!(
        "OLS base estimate: {:.2} sigma from the nearest physically consistent one",
        feasibility.distance
    );
    assert!(
        fit.links.iter().all(|l| l.m > 0.0 && is_physically_consistent(l)),
        "{:?}",
        fit.min_eigenvalues
    );
    let held_out =
        data::stack(&robot, &test, Columns::Standard(LAYOUT), &StackOptions::default(), None)
            .unwrap();
    let v = held_out.validate(&fit.values).unwrap();
    println!(
        "SDP: status {}, {} iterations, {:.1} ms; held-out RMS {}",
        fit.status,
        fit.iterations,
        1e3 * fit.solve_time,
        fmt(&v.rms)
    );
    println!("SDP masses {}", fmt(&fit.links.iter().map(|l| l.m).collect::<Vec<_>>()));
    assert!(v.rms.iter().all(|r| *r < 1.0));
}
