//! Time-optimal path parameterisation by reachability analysis (TOPP-RA) against the SOCP of
//! `topp::parameterize` on the same discretised problems (the oracle: both are the grid optimum,
//! so the traversal times agree), plus an analytic bang-bang case. On every problem: torques
//! within their bounds at the constraint points, checked with the robot's own inverse dynamics;
//! some limit active on every interval, the torque (or acceleration) wherever the velocity is
//! not (the time-optimality certificate of the SOCP test); `x >= 0`, the boundary speeds as
//! given, every `x_i` inside the controllable set `K_i`.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_robot::{DynamicsOptions, Robot, description};
use kinesight_trajectory::TrajectoryError;
use kinesight_trajectory::topp::{
    self, Discretization, PathDynamics, SplinePath, ToppLimits, ToppOptions, ToppSolution,
};
use kinesight_trajectory::topp_ra::{self, ReachabilityPlanner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::common;
use common::topp_problems::{
    PUMA_TORQUE, PUMA_VELOCITY, one_joint_problem, puma_limits, puma_path, random_problem,
};

const ACTIVE: f64 = 1.0 - 1e-6;
/// The largest excess of an uncertified greedy profile over the optimum on the seeded problems
/// of these tests (measured 2.75e-3; not a bound in general).
const SEEDED_GAP: f64 = 5e-3;

/// The largest |tau_j| / tau_max_j and |qdd_j| / a_max_j over the constraint points of the scheme,
/// from the robot's inverse dynamics (not from the path coefficients the solvers used).
fn worst_ratios(
    robot: &Robot,
    d: &PathDynamics,
    sol: &ToppSolution,
    limits: &ToppLimits,
    scheme: Discretization,
) -> (f64, f64) {
    let n = d.dof();
    let mut data = robot.dynamics_data();
    let options = DynamicsOptions { gravity: true, friction: false, rotor_inertia: true };
    let (mut torque, mut accel) = (0.0_f64, 0.0_f64);
    for k in 0..d.len() - 1 {
        let points: &[usize] =
            if scheme == Discretization::Interpolation { &[k, k + 1] } else { &[k] };
        for &p in points {
            let b = sol.speed_squared[p];
            let a = sol.acceleration[k];
            let r = p * n..(p + 1) * n;
            let (q, qs, qss) = (&d.q[r.clone()], &d.qs[r.clone()], &d.qss[r]);
            let qd: Vec<f64> = qs.iter().map(|x| x * b.sqrt()).collect();
            let qdd: Vec<f64> = (0..n).map(|j| qss[j] * b + qs[j] * a).collect();
            let tau = robot.inverse_dynamics(q, &qd, &qdd, None, options, &mut data).unwrap();
            for j in 0..n {
                torque = torque.max(tau[j].abs() / limits.max_torque[j]);
                if let Some(amax) = &limits.max_acceleration {
                    accel = accel.max(qdd[j].abs() / amax[j]);
                }
            }
        }
    }
    (torque, accel)
}

/// What [`compare`] found.
struct Compared {
    ours: ToppSolution,
    socp: ToppSolution,
    /// ours / SOCP - 1 for the traversal time.
    rel: f64,
    /// Forward steps without the optimality certificate.
    uncertified: usize,
    /// Intervals where no limit is active and `K_{i+1}` bounds the step (accelerate-to-brake
    /// switches).
    switches: usize,
}

/// Solves with both methods and checks everything the module documentation promises:
/// feasibility (inverse dynamics at the constraint points, within 1e-9), the boundary speeds,
/// `x >= 0`, `x_i in K_i`, the dynamics equality; on every interval a limit is active, or the
/// step is bounded by `K_{i+1}` (with `strict`, the SOCP test's rule: some limit active on every
/// interval, the torque wherever the velocity is not). The traversal times: equal to 1e-6 when
/// the greedy profile is certified optimal (the SOCP's profile must need no rescaling);
/// otherwise ours is not below the SOCP optimum and within `max_gap` of it ([`SEEDED_GAP`] on
/// the seeded problems; see [`many_random_paths_match_the_socp`]).
fn compare(
    robot: &Robot,
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
    label: &str,
    strict: bool,
    max_gap: f64,
) -> Compared {
    let mut planner = ReachabilityPlanner::new();
    let ours = planner.solve(d, limits, options).unwrap();
    let uncertified = planner.uncertified_steps();
    let socp = topp::parameterize(d, limits, options).unwrap();
    let rel = ours.duration / socp.duration - 1.0;
    // boundary speeds, x >= 0, x_i in K_i
    let last = d.len() - 1;
    assert_eq!(ours.speed_squared[0], options.start_speed.powi(2), "{label}: x_0");
    assert_eq!(ours.speed_squared[last], options.end_speed.powi(2), "{label}: x_N");
    let sets = planner.controllable_sets();
    assert_eq!(sets.len(), d.len());
    for (i, (&x, &(lo, hi))) in ours.speed_squared.iter().zip(sets).enumerate() {
        assert!(x >= 0.0, "{label}: x_{i} = {x}");
        let margin = 1e-12 * (1.0 + hi);
        assert!(x >= lo - margin && x <= hi + margin, "{label}: x_{i} = {x} not in [{lo}, {hi}]");
    }
    // the dynamics equality x_{i+1} = x_i + 2 ds u_i, the times
    for k in 0..last {
        let ds = d.grid[k + 1] - d.grid[k];
        let step = ours.speed_squared[k] + 2.0 * ds * ours.acceleration[k];
        assert!((step - ours.speed_squared[k + 1]).abs() <= 1e-12 * (1.0 + step.abs()));
    }
    assert_eq!(ours.times[last], ours.duration);
    assert_eq!(ours.feasibility_scale, 1.0);
    // limits never exceeded (the robot's own inverse dynamics), and active everywhere
    let scheme = options.discretization;
    let (torque, accel) = worst_ratios(robot, d, &ours, limits, scheme);
    assert!(torque <= 1.0 + 1e-9, "{label}: torque ratio {torque}");
    assert!(accel <= 1.0 + 1e-9, "{label}: acceleration ratio {accel}");
    // the SOCP's profile too: it is the oracle, and a shorter infeasible one would pass as one
    let (torque, accel) = worst_ratios(robot, d, &socp, limits, scheme);
    assert!(torque <= 1.0 + 1e-9, "{label}: SOCP torque ratio {torque}");
    assert!(accel <= 1.0 + 1e-9, "{label}: SOCP acceleration ratio {accel}");
    let mut switches = 0;
    for (k, u) in ours.usage(d, limits, scheme).iter().enumerate() {
        assert!(u.torque <= 1.0 + 1e-9, "{label}, interval {k}: torque {}", u.torque);
        assert!(u.velocity <= 1.0 + 1e-9, "{label}, interval {k}: velocity {}", u.velocity);
        assert!(u.acceleration <= 1.0 + 1e-9, "{label}, interval {k}: accel {}", u.acceleration);
        let dynamic = u.torque.max(u.acceleration);
        let active = dynamic.max(u.velocity) > ACTIVE;
        if strict {
            assert!(active, "{label}, interval {k}: nothing active {u:?}");
            if u.velocity < ACTIVE {
                assert!(dynamic > ACTIVE, "{label}, interval {k}: the torque does not bind {u:?}");
            }
        } else if !active {
            let top = sets[k + 1].1;
            let next = ours.speed_squared[k + 1];
            assert!(
                next >= top - 1e-12 * (1.0 + top),
                "{label}, interval {k}: neither a limit nor K_{} binds ({u:?}, x = {next}, K top {top})",
                k + 1
            );
            switches += 1;
        }
    }
    // the SOCP keeps every binding row (screened, then certified): its profile needs no rescaling
    assert!(
        socp.feasibility_scale > 1.0 - 1e-6,
        "{label}: the SOCP profile was rescaled by {:.3e}",
        1.0 - socp.feasibility_scale
    );
    if uncertified == 0 {
        assert!(
            rel.abs() < 1e-6,
            "{label}: T = {:.12} (reachability) vs {:.12} (SOCP), relative {rel:.3e}",
            ours.duration,
            socp.duration
        );
    } else {
        // the greedy step overshoots where a row decreases with x_i (see topp_ra's "Optimality")
        assert!(
            rel > -1e-6 && rel < max_gap,
            "{label}: {uncertified} uncertified steps, rel {rel:.3e}"
        );
    }
    Compared { ours, socp, rel, uncertified, switches }
}

#[test]
fn one_joint_bang_bang_is_exact() {
    // a single vertical-axis joint of inertia I, path q = L s: T = 2 sqrt(L I / tau_max)
    let (robot, d, limits) = one_joint_problem();
    let sol = topp_ra::parameterize(&d, &limits, &ToppOptions::default()).unwrap();
    let exact = 2.0 * (1.5_f64 * 0.8 / 3.0).sqrt();
    // constant torque: the grid is exact here, to rounding
    assert!((sol.duration - exact).abs() < 1e-12 * exact, "{} vs {exact}", sol.duration);
    for (k, &u) in sol.acceleration.iter().enumerate() {
        let expected = if k < 25 { 3.0 / (0.8 * 1.5) } else { -3.0 / (0.8 * 1.5) };
        assert!((u - expected).abs() < 1e-9, "interval {k}: s'' = {u} vs {expected}");
    }
    let limits = ToppLimits { max_velocity: Some(vec![0.8]), ..limits };
    let c = compare(
        &robot,
        &d,
        &limits,
        &ToppOptions::default(),
        "one joint, velocity",
        true,
        SEEDED_GAP,
    );
    assert_eq!(c.uncertified, 0);
}

#[test]
fn puma_matches_the_socp_in_both_schemes() {
    let robot = description::load("puma560").unwrap();
    let d = PathDynamics::compute(&robot, &puma_path(), 100).unwrap();
    for scheme in [Discretization::Interpolation, Discretization::Collocation] {
        let options = ToppOptions { discretization: scheme, ..ToppOptions::default() };
        let Compared { ours, socp, rel, uncertified, .. } =
            compare(&robot, &d, &puma_limits(Some(1.0)), &options, "puma", true, SEEDED_GAP);
        assert_eq!(uncertified, 0);
        assert!(rel.abs() < 1e-6);
        println!(
            "puma {scheme:?}: T = {:.12} s (reachability), {:.12} s (SOCP), relative {rel:+.2e}",
            ours.duration, socp.duration
        );
        let largest = ours
            .speed_squared
            .iter()
            .zip(&socp.speed_squared)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("  largest |x_ours - x_socp| = {largest:.2e}");
    }
}

#[test]
fn velocity_limited_torque_limited_and_acceleration_limited() {
    let robot = description::load("puma560").unwrap();
    let puma = PathDynamics::compute(&robot, &puma_path(), 120).unwrap();
    // a straight joint-space line
    let line = SplinePath::through(&[
        vec![0.0, -0.6, 0.4, 0.0, 0.5, 0.0],
        vec![1.2, 0.2, -0.5, 0.8, -0.4, 1.0],
    ])
    .unwrap();
    let line = PathDynamics::compute(&robot, &line, 100).unwrap();
    // velocity-limited: slow joints, the velocity bound binds on most of the path
    let slow = ToppLimits {
        max_velocity: Some(PUMA_VELOCITY.iter().map(|v| v * 0.15).collect()),
        ..puma_limits(Some(1.0))
    };
    // torque-limited: no velocity limit
    let torque_only = puma_limits(None);
    // joint accelerations too
    let accel = ToppLimits {
        max_acceleration: Some(vec![8.0, 8.0, 10.0, 20.0, 20.0, 20.0]),
        ..puma_limits(Some(1.0))
    };
    for (label, d, limits) in [
        ("velocity-limited", &puma, slow),
        ("torque-limited", &line, torque_only),
        ("acceleration-limited, line", &line, accel.clone()),
        ("acceleration-limited", &puma, accel),
    ] {
        for scheme in [Discretization::Interpolation, Discretization::Collocation] {
            let options = ToppOptions { discretization: scheme, ..ToppOptions::default() };
            let c = compare(&robot, d, &limits, &options, label, false, SEEDED_GAP);
            let usage = c.ours.usage(d, &limits, scheme);
            let on_velocity = usage.iter().filter(|u| u.velocity > ACTIVE).count();
            let on_accel = usage.iter().filter(|u| u.acceleration > ACTIVE).count();
            println!(
                "{label} {scheme:?}: T = {:.9} s (SOCP {:.9}, relative {:+.2e}), velocity active on \
                 {on_velocity}, acceleration on {on_accel} of {} intervals, {} switch intervals",
                c.ours.duration,
                c.socp.duration,
                c.rel,
                usage.len(),
                c.switches
            );
            assert!(on_accel > 0 || limits.max_acceleration.is_none(), "{label}");
            match label {
                "velocity-limited" => assert!(on_velocity > usage.len() / 2),
                "torque-limited" => assert!(on_velocity == 0 && c.switches <= 1),
                _ => {}
            }
            if label == "acceleration-limited" {
                // the curved path reverses joints (q_s,j = 0): acceleration rows decrease with
                // x_i there, and the greedy step is not certified; compare() bounded the gap
                continue;
            }
            // every other one is certified: the grid optimum, to 1e-6 of the SOCP's
            assert_eq!(c.uncertified, 0, "{label}");
            assert!(c.rel.abs() < 1e-6, "{label}");
        }
    }
    // moving start and end
    let options = ToppOptions { start_speed: 0.4, end_speed: 0.7, ..ToppOptions::default() };
    let c =
        compare(&robot, &puma, &puma_limits(Some(1.0)), &options, "moving ends", true, SEEDED_GAP);
    assert!(c.uncertified == 0 && c.rel.abs() < 1e-6);
}

#[test]
fn random_paths_match_the_socp() {
    let robot = description::load("puma560").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2018);
    let (mut exact, mut uncertified, mut worst) = (0, 0, 0.0_f64);
    for case in 0..20 {
        let (d, limits, options, label) = random_problem(&mut rng, &robot, case);
        let c = compare(&robot, &d, &limits, &options, &label, false, SEEDED_GAP);
        println!(
            "{label}: T = {:.9} s, SOCP {:.9} s (rescaled by {:.2e}), relative {:+.2e}, {} uncertified steps",
            c.ours.duration,
            c.socp.duration,
            1.0 - c.socp.feasibility_scale,
            c.rel,
            c.uncertified
        );
        if c.uncertified == 0 {
            exact += 1;
            worst = worst.max(c.rel.abs());
        } else {
            uncertified += 1;
        }
    }
    println!(
        "{exact} certified cases equal to the SOCP (largest relative difference {worst:.2e}), \
         {uncertified} uncertified (ours slower)"
    );
    assert!(exact >= 12, "{exact}");
}

/// 400 more random problems (seed 7), in release: `cargo test --release -p kinesight-trajectory
/// --test topp_ra -- --ignored`. Everything of [`compare`] except the gap bound: an
/// uncertified greedy profile can be far from the optimum on a coarse grid (measured: 183 of the
/// 400 uncertified, a median gap of 1.8e-4, the 90th percentile 0.77%, at worst 8.7%).
#[test]
#[ignore = "long: 400 problems, run in release"]
fn many_random_paths_match_the_socp() {
    let robot = description::load("puma560").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut gaps = Vec::new();
    for case in 0..400 {
        let (d, limits, options, label) = random_problem(&mut rng, &robot, case);
        let c = compare(&robot, &d, &limits, &options, &label, false, 1.0);
        if c.uncertified > 0 {
            gaps.push(c.rel);
        }
    }
    gaps.sort_by(f64::total_cmp);
    let at = |q: f64| gaps.get(((gaps.len() as f64 - 1.0) * q) as usize).copied().unwrap_or(0.0);
    println!(
        "{} of 400 with uncertified steps: gap median {:.2e}, p90 {:.2e}, max {:.2e}",
        gaps.len(),
        at(0.5),
        at(0.9),
        at(1.0)
    );
}

#[test]
fn a_reused_planner_gives_the_fresh_result() {
    let robot = description::load("puma560").unwrap();
    let mut planner = ReachabilityPlanner::with_capacity(150, 6);
    let mut out = planner
        .solve(
            &PathDynamics::compute(&robot, &puma_path(), 150).unwrap(),
            &puma_limits(Some(1.0)),
            &ToppOptions::default(),
        )
        .unwrap();
    for (points, scheme) in
        [(40, Discretization::Collocation), (100, Discretization::Interpolation)]
    {
        let d = PathDynamics::compute(&robot, &puma_path(), points).unwrap();
        let options = ToppOptions { discretization: scheme, ..ToppOptions::default() };
        planner.plan(&d, &puma_limits(Some(1.0)), &options, &mut out).unwrap();
        assert_eq!(out, topp_ra::parameterize(&d, &puma_limits(Some(1.0)), &options).unwrap());
        assert!(planner.lp_steps() >= 2 * (points - 1));
    }
}

/// The grid index an error message names.
fn named_index(e: &TrajectoryError) -> usize {
    let text = e.to_string();
    let at = text.find("grid index ").unwrap_or_else(|| panic!("no grid index in '{text}'"));
    text[at + 11..].chars().take_while(char::is_ascii_digit).collect::<String>().parse().unwrap()
}

#[test]
fn infeasible_problems_are_errors_that_name_the_grid_index() {
    let robot = description::load("puma560").unwrap();
    let d = PathDynamics::compute(&robot, &puma_path(), 50).unwrap();
    let options = ToppOptions::default();
    // bad limits
    let mut limits = puma_limits(None);
    limits.max_torque[2] = -1.0;
    assert!(matches!(
        topp_ra::parameterize(&d, &limits, &options),
        Err(TrajectoryError::InvalidLimit { index: 2, .. })
    ));
    // joint 2 cannot even hold the arm against gravity: at the first grid point
    limits.max_torque = PUMA_TORQUE.to_vec();
    limits.max_torque[1] = 1.0;
    let e = topp_ra::parameterize(&d, &limits, &options).unwrap_err();
    assert!(matches!(e, TrajectoryError::Infeasible(_)), "{e}");
    assert_eq!(named_index(&e), 0, "{e}");
    // an end speed no torque can hold at the end of the path: K_{N-1} is empty
    let fast_end = ToppOptions { end_speed: 20.0, ..options };
    let e = topp_ra::parameterize(&d, &puma_limits(None), &fast_end).unwrap_err();
    println!("{e}");
    assert!(matches!(e, TrajectoryError::Infeasible(_)), "{e}");
    assert!(e.to_string().contains("controllable set"), "{e}");
    assert_eq!(named_index(&e), d.len() - 2, "{e}");
    assert!(topp::parameterize(&d, &puma_limits(None), &fast_end).is_err());
    // a start speed from which the arm cannot stop by the end: 0 not reachable, x_0 not in K_0
    let fast_start = ToppOptions { start_speed: 30.0, ..options };
    let e = topp_ra::parameterize(&d, &puma_limits(None), &fast_start).unwrap_err();
    println!("{e}");
    assert!(matches!(e, TrajectoryError::Infeasible(_)), "{e}");
    assert_eq!(named_index(&e), 0, "{e}");
    assert!(topp::parameterize(&d, &puma_limits(None), &fast_start).is_err());
    // start speed above the velocity bound
    let e = topp_ra::parameterize(&d, &puma_limits(Some(1.0)), &fast_start).unwrap_err();
    assert_eq!(named_index(&e), 0, "{e}");
    // bad speeds
    let negative = ToppOptions { start_speed: -1.0, ..options };
    assert!(matches!(
        topp_ra::parameterize(&d, &puma_limits(Some(1.0)), &negative),
        Err(TrajectoryError::InvalidInput(_))
    ));
}
