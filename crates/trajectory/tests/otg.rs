//! Online jerk-limited generation: reference durations from Ruckig 0.19 (PyPI), 10 000 random
//! state-to-state problems within limits and on target, replanning without jitter, waypoints,
//! position limits, brakes and bad input.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_trajectory::otg::{
    self, DofLimits, DofState, JerkLimitedTrajectory, OnlineGenerator, OtgInput, OtgStatus,
    Planner, independent_durations,
};
use kinesight_trajectory::{JointTrajectory, TrajectoryError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `(p0, v0, a0, pf, vf, af, v_max, a_max, j_max)` per degree of freedom.
type Row = (f64, f64, f64, f64, f64, f64, f64, f64, f64);

fn input(rows: &[Row]) -> OtgInput {
    let mut inp = OtgInput::new(rows.len(), DofLimits::symmetric(1.0, 1.0, 1.0));
    for (i, r) in rows.iter().enumerate() {
        inp.current[i] = DofState::new(r.0, r.1, r.2);
        inp.target[i] = DofState::new(r.3, r.4, r.5);
        inp.limits[i] = DofLimits::symmetric(r.6, r.7, r.8);
    }
    inp
}

/// Durations computed by `ruckig` 0.19.4 (PyPI) on the same inputs (`trajectory.duration` and
/// `independent_min_durations`).
#[test]
fn durations_match_ruckig_reference_values() {
    let cases: [(&str, Vec<Row>, f64, Vec<f64>); 4] = [
        (
            "rest to rest",
            vec![(0., 0., 0., 1., 0., 0., 1., 1., 1.)],
            3.1748021039363987,
            vec![3.1748021039363987],
        ),
        (
            "general states",
            vec![
                (0.0, 0.8, -0.5, 1.2, 0.3, 0.2, 1.5, 2.0, 8.0),
                (-0.5, -1.0, 0.9, 0.4, 0.0, 0.0, 1.2, 1.5, 5.0),
                (1.0, 0.0, 0.0, -1.0, -0.5, -0.4, 2.0, 3.0, 12.0),
            ],
            2.699483733752314,
            vec![1.3555018387746576, 2.699483733752314, 1.7667444444444445],
        ),
        (
            "blocked interval: synchronised duration above every independent one",
            vec![(0., 0.95, 0., 0.3, 0.95, 0., 1., 1., 1.), (0., 0., 0., 3., 0., 0., 1., 1., 1.)],
            5.585144316419511,
            vec![0.3147636326600145, 5.0],
        ),
        (
            "overshoot and come back",
            vec![(0., 1., 0., 0.2, 0., 0., 1., 1., 1.)],
            3.9957282982931943,
            vec![3.9957282982931943],
        ),
    ];
    for (name, rows, duration, independent) in cases {
        let inp = input(&rows);
        let traj = otg::plan(&inp).unwrap();
        assert!(
            (traj.duration() - duration).abs() < 1e-9,
            "{name}: {} vs {duration}",
            traj.duration()
        );
        for (a, b) in independent_durations(&inp).unwrap().iter().zip(&independent) {
            assert!((a - b).abs() < 1e-9, "{name}: independent {a} vs {b}");
        }
    }
}

fn random_safe_state(rng: &mut ChaCha8Rng, l: &DofLimits, kind: usize) -> DofState {
    loop {
        let p = rng.random_range(-2.0..2.0);
        if kind == 2 {
            return DofState::at_rest(p);
        }
        let v = rng.random_range(l.min_velocity..l.max_velocity);
        let a =
            if kind == 1 { 0.0 } else { rng.random_range(l.min_acceleration..l.max_acceleration) };
        let stop = v + a * a.abs() / (2.0 * l.max_jerk);
        if stop <= l.max_velocity && stop >= l.min_velocity {
            return DofState::new(p, v, a);
        }
    }
}

fn random_limits(rng: &mut ChaCha8Rng) -> DofLimits {
    let mut l = DofLimits::symmetric(
        rng.random_range(0.2..4.0),
        rng.random_range(0.2..8.0),
        rng.random_range(0.5..60.0),
    );
    if rng.random_bool(0.3) {
        // directional limits
        l.min_velocity = -rng.random_range(0.2..4.0);
        l.min_acceleration = -rng.random_range(0.2..8.0);
    }
    l
}

/// 10 000 random problems (1 to 7 degrees of freedom; general, zero-acceleration and rest states;
/// directional limits on 30 % of the axes): every trajectory stays within its limits to 1e-9
/// (exact extremes of the polynomial pieces), its profiles end on the target to 1e-8, every
/// degree of freedom needs the common duration at most, and the duration is at least the
/// slowest independent one.
#[test]
fn ten_thousand_random_problems_within_limits_and_on_target() {
    let mut rng = ChaCha8Rng::seed_from_u64(2021);
    let mut planner = Planner::new(7);
    let mut traj = JerkLimitedTrajectory::new(7);
    let mut worst_violation = 0.0_f64;
    let mut worst_terminal = 0.0_f64;
    for case in 0..10_000 {
        let n = 1 + case % 7;
        let kind = (case / 7) % 3;
        let mut inp = OtgInput::new(n, DofLimits::symmetric(1.0, 1.0, 1.0));
        for i in 0..n {
            let l = random_limits(&mut rng);
            inp.limits[i] = l;
            inp.current[i] = random_safe_state(&mut rng, &l, kind);
            loop {
                let target_kind = if kind == 0 && rng.random_bool(0.5) { 1 } else { kind };
                let t = random_safe_state(&mut rng, &l, target_kind);
                let back = t.velocity - t.acceleration * t.acceleration.abs() / (2.0 * l.max_jerk);
                if back <= l.max_velocity && back >= l.min_velocity {
                    inp.target[i] = t;
                    break;
                }
            }
        }
        planner.plan(&inp, &mut traj).unwrap_or_else(|e| panic!("case {case}: {e}\n{inp:?}"));
        let independent = independent_durations(&inp).unwrap();
        let slowest = independent.iter().cloned().fold(0.0, f64::max);
        assert!(
            traj.duration() >= slowest - 1e-12,
            "case {case}: shorter than a degree of freedom alone"
        );
        for (i, l) in inp.limits.iter().enumerate() {
            let e = traj.extremes(i).unwrap();
            let violation = (e.max_velocity - l.max_velocity)
                .max(l.min_velocity - e.min_velocity)
                .max(e.max_acceleration - l.max_acceleration)
                .max(l.min_acceleration - e.min_acceleration)
                .max(e.max_jerk - l.max_jerk);
            worst_violation = worst_violation.max(violation);
            assert!(
                violation <= 1e-9,
                "case {case}, dof {i}: limits exceeded by {violation}\n{inp:?}"
            );
        }
        let terminal = traj.terminal_error();
        worst_terminal = worst_terminal.max(terminal);
        assert!(terminal <= 1e-8, "case {case}: ends {terminal} from the target\n{inp:?}");
        let end = traj.sample(traj.duration());
        for i in 0..n {
            assert_eq!(end.position[i], inp.target[i].position);
            assert_eq!(end.velocity[i], inp.target[i].velocity);
        }
    }
    println!(
        "worst limit violation {worst_violation:.3e}, worst terminal error {worst_terminal:.3e}"
    );
}

/// The usual control loop (output fed back as the next current state) follows one trajectory:
/// a single plan, and every output equals that trajectory sampled at k cycles.
#[test]
fn feeding_the_output_back_follows_one_trajectory_exactly() {
    let mut inp = input(&[
        (0.0, 0.8, -0.5, 1.2, 0.3, 0.2, 1.5, 2.0, 8.0),
        (-0.5, -1.0, 0.9, 0.4, 0.0, 0.0, 1.2, 1.5, 5.0),
        (1.0, 0.0, 0.0, -1.0, -0.5, -0.4, 2.0, 3.0, 12.0),
    ]);
    let reference = otg::plan(&inp).unwrap();
    let cycle = 0.001;
    let mut generator = OnlineGenerator::new(3, cycle).unwrap();
    let mut next = vec![DofState::default(); 3];
    let mut expected = vec![DofState::default(); 3];
    let mut k = 0;
    loop {
        let status = generator.update(&inp, &mut next).unwrap();
        k += 1;
        reference.state_at(k as f64 * cycle, &mut expected);
        for (a, b) in next.iter().zip(&expected) {
            assert!(
                (a.position - b.position).abs() < 1e-12 && (a.velocity - b.velocity).abs() < 1e-12
            );
        }
        inp.current.copy_from_slice(&next);
        if status == OtgStatus::Finished {
            break;
        }
    }
    assert_eq!(generator.replans(), 1, "replanned although the input was the predicted state");
    assert_eq!(inp.current, inp.target);
    // a new target triggers a new plan
    inp.target[0].position = 0.0;
    generator.update(&inp, &mut next).unwrap();
    assert_eq!(generator.replans(), 2);
}

/// Replanning from scratch from a sampled state: a single degree of freedom reproduces the
/// remaining time-optimal motion (Bellman: the tail of the unique optimum is optimal), and a
/// synchronised plan keeps its remaining duration.
#[test]
fn fresh_replanning_reproduces_the_remaining_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..200 {
        let l = random_limits(&mut rng);
        let mut inp = OtgInput::new(1, l);
        inp.current[0] = random_safe_state(&mut rng, &l, 0);
        inp.target[0] = random_safe_state(&mut rng, &l, 1);
        let first = otg::plan(&inp).unwrap();
        let t = first.duration() * rng.random_range(0.1..0.9);
        let mut s = vec![DofState::default()];
        first.state_at(t, &mut s);
        inp.current[0] = s[0];
        let second = otg::plan(&inp).unwrap();
        assert!(
            (second.duration() - (first.duration() - t)).abs() < 1e-8,
            "case {case}: duration {} vs {} - {t}: {inp:?}",
            second.duration(),
            first.duration()
        );
        for k in 0..=50 {
            let tau = second.duration() * k as f64 / 50.0;
            let a = first.sample(t + tau);
            let b = second.sample(tau);
            assert!((a.position[0] - b.position[0]).abs() < 1e-7, "case {case}: position at {tau}");
            assert!((a.velocity[0] - b.velocity[0]).abs() < 1e-7, "case {case}: velocity at {tau}");
        }
    }
    // several degrees of freedom: the same remaining duration
    for case in 0..200 {
        let n = 2 + case % 5;
        let mut inp = OtgInput::new(n, DofLimits::symmetric(1.0, 1.0, 1.0));
        for i in 0..n {
            let l = random_limits(&mut rng);
            inp.limits[i] = l;
            inp.current[i] = random_safe_state(&mut rng, &l, 1);
            inp.target[i] = random_safe_state(&mut rng, &l, 2);
        }
        let first = otg::plan(&inp).unwrap();
        let t = first.duration() * rng.random_range(0.1..0.9);
        first.state_at(t, &mut inp.current);
        let second = otg::plan(&inp).unwrap();
        assert!(
            (second.duration() - (first.duration() - t)).abs() < 1e-7 * (1.0 + first.duration()),
            "case {case}: {} vs {}",
            second.duration(),
            first.duration() - t
        );
    }
}

#[test]
fn waypoints_are_passed_within_limits() {
    let l = DofLimits::symmetric(1.0, 2.0, 10.0);
    let mut inp = OtgInput::new(3, l);
    inp.current = vec![DofState::at_rest(0.0); 3];
    inp.target = vec![DofState::at_rest(1.0), DofState::at_rest(-1.0), DofState::at_rest(0.5)];
    inp.waypoints = vec![vec![0.5, 0.2, 1.0], vec![1.5, -0.5, 1.2], vec![1.2, -0.8, 0.6]];
    let traj = otg::plan(&inp).unwrap();
    assert_eq!(traj.segment_count(), 4);
    let times = traj.segment_times().to_vec();
    for (k, w) in inp.waypoints.iter().enumerate() {
        let s = traj.sample(times[k + 1]);
        for i in 0..3 {
            assert!((s.position[i] - w[i]).abs() < 1e-9, "waypoint {k}, dof {i}");
        }
    }
    for i in 0..3 {
        let e = traj.extremes(i).unwrap();
        assert!(e.max_velocity <= 1.0 + 1e-9 && e.min_velocity >= -1.0 - 1e-9);
        assert!(e.max_acceleration <= 2.0 + 1e-9 && e.min_acceleration >= -2.0 - 1e-9);
        assert!(e.max_jerk <= 10.0 + 1e-9);
    }
    // faster than stopping at every waypoint
    let mut stop_and_go = 0.0;
    let mut points = vec![vec![0.0; 3]];
    points.extend(inp.waypoints.iter().cloned());
    points.push(inp.target.iter().map(|s| s.position).collect());
    for w in points.windows(2) {
        let mut seg = OtgInput::new(3, l);
        seg.current = w[0].iter().map(|&p| DofState::at_rest(p)).collect();
        seg.target = w[1].iter().map(|&p| DofState::at_rest(p)).collect();
        stop_and_go += otg::plan(&seg).unwrap().duration();
    }
    assert!(traj.duration() < stop_and_go, "{} vs stop-and-go {stop_and_go}", traj.duration());
    // the online generator follows it without replanning
    let mut generator = OnlineGenerator::new(3, 0.002).unwrap();
    let mut next = vec![DofState::default(); 3];
    while generator.update(&inp, &mut next).unwrap() == OtgStatus::Working {
        inp.current.copy_from_slice(&next);
    }
    assert_eq!(generator.replans(), 1);
}

#[test]
fn position_limits_are_kept_or_reported() {
    // moving fast towards the limit: stopping needs v²/(2a) + ... beyond it
    let l = DofLimits::symmetric(2.0, 1.0, 5.0).with_position(-1.0, 1.0);
    let mut inp = OtgInput::new(1, l);
    inp.current[0] = DofState::new(0.5, 1.5, 0.0);
    inp.target[0] = DofState::at_rest(0.9);
    match otg::plan(&inp) {
        Err(TrajectoryError::PositionLimit { joint: 0, reached, .. }) => assert!(reached > 1.0),
        other => panic!("expected a position-limit error, got {other:?}"),
    }
    // slow enough: planned and within the limits
    inp.current[0] = DofState::new(0.0, 0.5, 0.0);
    let traj = otg::plan(&inp).unwrap();
    let (lo, _, hi, _) = traj.position_extremes(0);
    assert!(lo >= -1.0 && hi <= 1.0 + 1e-12);
    // a target outside the position limits
    inp.target[0] = DofState::at_rest(1.5);
    assert!(matches!(otg::plan(&inp), Err(TrajectoryError::Unreachable(_))));
}

#[test]
fn states_beyond_the_limits_are_braked_first() {
    let l = DofLimits::symmetric(1.0, 1.0, 2.0);
    for (v0, a0) in [(1.5, 0.0), (0.9, 0.9), (0.5, 1.6), (-1.4, -1.2), (1.2, -0.3)] {
        let mut inp = OtgInput::new(1, l);
        inp.current[0] = DofState::new(0.0, v0, a0);
        inp.target[0] = DofState::at_rest(3.0);
        let traj = otg::plan(&inp).unwrap();
        assert!(traj.brake_duration(0) > 0.0, "({v0}, {a0}) needs a brake");
        let e = traj.extremes(0).unwrap();
        assert!(
            e.max_velocity <= 1.0 + 1e-9 && e.min_velocity >= -1.0 - 1e-9,
            "({v0}, {a0}): {e:?}"
        );
        assert!(e.max_acceleration <= 1.0 + 1e-9 && e.min_acceleration >= -1.0 - 1e-9);
        assert!(traj.terminal_error() < 1e-8);
    }
}

#[test]
fn minimum_duration_and_discretisation() {
    let mut inp =
        input(&[(0., 0., 0., 1., 0., 0., 1., 1., 1.), (0., 0.3, 0., -0.5, 0., 0., 1., 1., 1.)]);
    inp.duration_discretization = Some(0.01);
    let traj = otg::plan(&inp).unwrap();
    let k = traj.duration() / 0.01;
    assert!((k - k.round()).abs() < 1e-9 && traj.duration() >= 3.1748021039363987);
    inp.duration_discretization = None;
    inp.minimum_duration = 10.0;
    let traj = otg::plan(&inp).unwrap();
    assert!((traj.duration() - 10.0).abs() < 1e-12);
    assert!(traj.terminal_error() < 1e-8);
}

#[test]
fn bad_input_is_an_error() {
    let mut inp = OtgInput::new(2, DofLimits::symmetric(1.0, 1.0, 1.0));
    inp.limits[1].max_jerk = -1.0;
    assert!(matches!(
        otg::plan(&inp),
        Err(TrajectoryError::InvalidLimit { what: "max_jerk", index: 1, .. })
    ));
    inp.limits[1].max_jerk = 1.0;
    inp.current[0].velocity = f64::NAN;
    assert!(matches!(otg::plan(&inp), Err(TrajectoryError::NonFinite { .. })));
    inp.current[0].velocity = 0.0;
    inp.target[0].velocity = 2.0; // above the velocity limit
    assert!(matches!(otg::plan(&inp), Err(TrajectoryError::Unreachable(_))));
    inp.target[0] = DofState::new(1.0, 0.9, -0.9); // reachable only by exceeding v_max before
    assert!(matches!(otg::plan(&inp), Err(TrajectoryError::Unreachable(_))));
    inp.target.pop();
    assert!(matches!(otg::plan(&inp), Err(TrajectoryError::DofMismatch { .. })));
    assert!(OnlineGenerator::new(2, 0.0).is_err());
}

/// A degree of freedom already at its target while moving (v = v_f != 0) must loop out and back
/// to take the common duration of another one.
#[test]
fn moving_through_the_target_loops_when_synchronised() {
    let mut inp = input(&[
        (0.0, 0.5, 0.0, 0.0, 0.5, 0.0, 1.0, 1.0, 1.0),
        (0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 1.0, 1.0, 1.0),
    ]);
    let traj = otg::plan(&inp).unwrap();
    assert!(traj.duration() >= 5.0 - 1e-12, "{}", traj.duration());
    assert!(traj.terminal_error() < 1e-8);
    let e = traj.extremes(0).unwrap();
    assert!(e.max_velocity <= 1.0 + 1e-9 && e.min_velocity >= -1.0 - 1e-9);
    // alone, it takes no time
    inp.current.pop();
    inp.target.pop();
    inp.limits.pop();
    assert_eq!(otg::plan(&inp).unwrap().duration(), 0.0);
}
