//! Benchmarks of the trajectory generators (criterion, release profile):
//!
//! * `ptp`: planning and sampling synchronised 6-dof point-to-point laws;
//! * `otg`: the online jerk-limited generator, 6 degrees of freedom, random general states (the
//!   Ruckig benchmark setting) and rest-to-rest, plus one continuing online cycle. Before the
//!   criterion runs, the per-plan latency distribution (mean, p50, p99, p99.9, max) over 100 000
//!   random problems is printed, since rare slow cases matter for real time;
//! * `kinodynamic`: the seed's simulated annealing on the SCARA example (trapezoidal profile);
//! * `topp`: the time-optimal path parameterisation of a 6-dof Puma 560 path, 100 grid points,
//!   torque + velocity limits: the SOCP (clarabel) and the reachability analysis (TOPP-RA), each
//!   with the path dynamics and alone.
//!
//! `cargo bench -p kinesight-trajectory -- --warm-up-time 1 --measurement-time 3`

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

#[path = "../tests/common/topp_problems.rs"]
mod topp_problems;

use criterion::Criterion;
use kinesight_trajectory::otg::{
    DofLimits, DofState, JerkLimitedTrajectory, OnlineGenerator, OtgInput, Planner,
};
use kinesight_trajectory::ptp::{KinematicLimits, PointToPoint};
use kinesight_trajectory::{JointSample, JointTrajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

fn random_state(rng: &mut ChaCha8Rng, l: &DofLimits, rest: bool) -> DofState {
    loop {
        let p = rng.random_range(-2.0..2.0);
        if rest {
            return DofState::at_rest(p);
        }
        let v = rng.random_range(l.min_velocity..l.max_velocity);
        let a = rng.random_range(l.min_acceleration..l.max_acceleration);
        let stop = v + a * a.abs() / (2.0 * l.max_jerk);
        let back = v - a * a.abs() / (2.0 * l.max_jerk);
        if stop.abs() <= l.max_velocity && back.abs() <= l.max_velocity {
            return DofState::new(p, v, a);
        }
    }
}

fn random_inputs(count: usize, dof: usize, rest: bool, seed: u64) -> Vec<OtgInput> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut inp = OtgInput::new(dof, DofLimits::symmetric(1.0, 1.0, 1.0));
            for i in 0..dof {
                let l = DofLimits::symmetric(
                    rng.random_range(0.5..3.0),
                    rng.random_range(0.5..5.0),
                    rng.random_range(1.0..20.0),
                );
                inp.limits[i] = l;
                inp.current[i] = random_state(&mut rng, &l, rest);
                inp.target[i] = random_state(&mut rng, &l, rest);
            }
            inp
        })
        .collect()
}

/// Per-plan latency distribution over many random 6-dof problems.
fn latency_percentiles() {
    for (name, rest) in [("general states", false), ("rest to rest", true)] {
        let inputs = random_inputs(100_000, 6, rest, 99);
        let mut planner = Planner::new(6);
        let mut traj = JerkLimitedTrajectory::new(6);
        // warm up
        for inp in inputs.iter().take(2000) {
            planner.plan(inp, &mut traj).unwrap();
        }
        // each plan timed three times: the single shot (what a control loop sees, preemptions
        // included) and the best of three (the algorithm's own cost)
        let mut single = Vec::with_capacity(inputs.len());
        let mut best = Vec::with_capacity(inputs.len());
        for inp in &inputs {
            let mut b = f64::INFINITY;
            for k in 0..3 {
                let start = Instant::now();
                planner.plan(black_box(inp), &mut traj).unwrap();
                let t = start.elapsed().as_secs_f64() * 1e6;
                if k == 0 {
                    single.push(t);
                }
                b = b.min(t);
            }
            best.push(b);
        }
        for (what, times) in [("single shot", &mut single), ("best of 3", &mut best)] {
            times.sort_by(f64::total_cmp);
            let mean = times.iter().sum::<f64>() / times.len() as f64;
            let q = |p: f64| times[((times.len() - 1) as f64 * p) as usize];
            println!(
                "otg 6-dof {name}, 100000 plans, {what}: mean {mean:.2} us, p50 {:.2}, p99 {:.2}, p99.9 {:.2}, max {:.2} us",
                q(0.5),
                q(0.99),
                q(0.999),
                times[times.len() - 1]
            );
        }
    }
}

fn bench_ptp(c: &mut Criterion) {
    let start = [0.1, -0.4, 0.7, 1.2, -1.0, 0.3];
    let goal = [1.3, 0.5, -0.9, 0.2, 1.4, -2.0];
    let l = KinematicLimits::new(
        vec![1.0, 1.2, 1.5, 2.0, 2.0, 3.0],
        vec![3.0, 3.0, 4.0, 6.0, 6.0, 8.0],
    );
    let mut g = c.benchmark_group("ptp");
    g.bench_function("trapezoidal_plan_6dof", |b| {
        b.iter(|| PointToPoint::trapezoidal(black_box(&start), black_box(&goal), &l).unwrap())
    });
    let p = PointToPoint::smoothed(&start, &goal, &l).unwrap();
    let mut s = JointSample::zeros(6);
    g.bench_function("smoothed_sample_6dof", |b| {
        b.iter(|| p.sample_into(black_box(0.37 * p.duration()), &mut s))
    });
    g.finish();
}

fn bench_otg(c: &mut Criterion) {
    let mut g = c.benchmark_group("otg");
    for (name, rest) in [("plan_6dof_general", false), ("plan_6dof_rest_to_rest", true)] {
        let inputs = random_inputs(1024, 6, rest, 5);
        let mut planner = Planner::new(6);
        let mut traj = JerkLimitedTrajectory::new(6);
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % inputs.len();
                planner.plan(black_box(&inputs[k]), &mut traj).unwrap();
            })
        });
    }
    // one cycle of the online loop that continues its plan (the common case)
    let mut inp = random_inputs(1, 6, false, 11).remove(0);
    let mut generator = OnlineGenerator::new(6, 0.001).unwrap();
    let mut next = vec![DofState::default(); 6];
    g.bench_function("online_cycle_continue_6dof", |b| {
        b.iter(|| {
            if generator.update(&inp, &mut next).unwrap()
                == kinesight_trajectory::otg::OtgStatus::Finished
            {
                inp = random_inputs(1, 6, false, 11).remove(0);
            } else {
                inp.current.copy_from_slice(&next);
            }
        })
    });
    let traj = {
        let mut t = JerkLimitedTrajectory::new(6);
        Planner::new(6).plan(&random_inputs(1, 6, false, 12)[0], &mut t).unwrap();
        t
    };
    let mut s = JointSample::zeros(6);
    g.bench_function("sample_6dof", |b| {
        b.iter(|| traj.sample_into(black_box(0.41 * traj.duration()), &mut s))
    });
    g.finish();
}

fn bench_kinodynamic(c: &mut Criterion) {
    use kinesight_trajectory::kinodynamic::{
        Annealing, IBM_SCARA_LIMITS, KinodynamicProblem, TrapezoidKind, TrapezoidShape, ibm_scara,
        optimize_trapezoid,
    };
    let robot = ibm_scara();
    let (kv, gmax) = IBM_SCARA_LIMITS;
    let problem = KinodynamicProblem::new(&robot, &kv, &gmax).unwrap();
    let mut g = c.benchmark_group("kinodynamic");
    let shape =
        TrapezoidShape::new(TrapezoidKind::Trapezoidal, &[0.0, 1.2], &[2.0, 2.3], 0.38, 0.7)
            .unwrap();
    let mut data = robot.dynamics_data();
    g.bench_function("scara_evaluate_one_trapezoid", |b| {
        b.iter(|| problem.evaluate(black_box(&shape), &mut data).unwrap())
    });
    g.sample_size(10);
    g.bench_function("scara_trapezoid_annealing_book_settings", |b| {
        b.iter(|| {
            optimize_trapezoid(
                &problem,
                TrapezoidKind::Trapezoidal,
                &[0.0, 1.2],
                &[2.0, 2.3],
                &Annealing::default(),
                200,
            )
            .unwrap()
        })
    });
    g.finish();
}

fn bench_topp(c: &mut Criterion) {
    use kinesight_trajectory::topp::{PathDynamics, ToppOptions, parameterize};
    use kinesight_trajectory::topp_ra::ReachabilityPlanner;
    let robot = kinesight_robot::description::load("puma560").unwrap();
    let path = topp_problems::puma_path();
    let limits = topp_problems::puma_limits(Some(1.0));
    let mut g = c.benchmark_group("topp");
    g.sample_size(30);
    g.bench_function("puma_6dof_100_points_dynamics_and_socp", |b| {
        b.iter(|| {
            let d = PathDynamics::compute(&robot, &path, 100).unwrap();
            parameterize(&d, &limits, &ToppOptions::default()).unwrap()
        })
    });
    let d = PathDynamics::compute(&robot, &path, 100).unwrap();
    g.bench_function("puma_6dof_100_points_path_dynamics", |b| {
        b.iter(|| PathDynamics::compute(&robot, black_box(&path), 100).unwrap())
    });
    g.bench_function("puma_6dof_100_points_socp_only", |b| {
        b.iter(|| parameterize(black_box(&d), &limits, &ToppOptions::default()).unwrap())
    });
    // the same problem by reachability analysis, with a reused planner and output
    let mut planner = ReachabilityPlanner::with_capacity(100, 6);
    let mut out = planner.solve(&d, &limits, &ToppOptions::default()).unwrap();
    g.bench_function("puma_6dof_100_points_reachability", |b| {
        b.iter(|| {
            let d = PathDynamics::compute(&robot, &path, 100).unwrap();
            planner.plan(&d, &limits, &ToppOptions::default(), &mut out).unwrap();
        })
    });
    g.bench_function("puma_6dof_100_points_reachability_only", |b| {
        b.iter(|| {
            planner.plan(black_box(&d), &limits, &ToppOptions::default(), &mut out).unwrap();
        })
    });
    g.finish();
}

fn main() {
    latency_percentiles();
    let mut c = Criterion::default().configure_from_args();
    bench_ptp(&mut c);
    bench_otg(&mut c);
    bench_kinodynamic(&mut c);
    bench_topp(&mut c);
    c.final_summary();
}
