//! Point-to-point profiles (section 4.2) and via-point splines: the digest's worked examples
//! (A.1.2, A.1.3, C.2), limits at 10 kHz, exact boundary conditions, synchronisation.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_trajectory::ptp::{
    self, KinematicLimits, MotionLaw, PointToPoint, quintic_joint_times, trapezoidal_joint_times,
    trapezoidal_sync_book,
};
use kinesight_trajectory::sample::sampled_extremes;
use kinesight_trajectory::spline::{CubicSpline, EndCondition, SplineEnds, SplineTrajectory};
use kinesight_trajectory::{JointTrajectory, TrajectoryError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const Q_INI: [f64; 3] = [0.1, 0.2, -0.3];
const Q_FIN: [f64; 3] = [1.3, -0.4, 1.7]; // D = (1.2, -0.6, 2.0)

fn book_limits() -> KinematicLimits {
    KinematicLimits::new(vec![1.0, 2.0, 1.5], vec![5.0, 0.5, 3.0])
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn assert_vec(got: &[f64], want: &[f64], tol: f64, what: &str) {
    for (g, w) in got.iter().zip(want) {
        assert!(close(*g, *w, tol), "{what}: got {got:?}, want {want:?}");
    }
}

#[test]
fn trapezoid_worked_example() {
    let l = book_limits();
    let d = [1.2, -0.6, 2.0];
    // per joint: [4.7]/[4.8] cap joint 2, [4.12]
    let per_joint = trapezoidal_joint_times(&d, &l);
    let tau: Vec<f64> = per_joint.iter().map(|x| x.0).collect();
    let t: Vec<f64> = per_joint.iter().map(|x| x.1).collect();
    assert_vec(&tau, &[0.2, 1.095445, 0.5], 1e-6, "tau_j");
    assert_vec(&t, &[1.4, 2.190890, 1.833333], 1e-6, "T_j");
    // synchronised: the book's [4.22] and the normalised form agree
    let (lambda, nu, tau_book, t_book) = trapezoidal_sync_book(&d, &l);
    assert!(close(lambda, 0.9, 1e-12) && close(nu, 0.2, 1e-12));
    let p = PointToPoint::trapezoidal(&Q_INI, &Q_FIN, &l).unwrap();
    let MotionLaw::Trapezoidal { duration, accel_time } = *p.law() else { panic!() };
    assert!(close(accel_time, 0.9, 1e-12) && close(tau_book, 0.9, 1e-12));
    assert!(close(duration, 2.233333, 1e-6) && close(t_book, duration, 1e-12));
    assert!(duration > 2.190890, "synchronisation costs time here (T > max T_j)");
    // the tabulated positions
    let at = |t: f64| p.sample(t).position;
    assert_vec(&at(0.45), &[0.20125, 0.149375, -0.13125], 1e-9, "q(tau/2)");
    assert_vec(&at(0.9), &[0.505, -0.0025, 0.375], 1e-9, "q(tau)");
    assert_vec(&at(duration / 2.0), &[0.7, -0.1, 0.7], 1e-9, "q(T/2)");
    assert_vec(&at(duration - 0.45), &[1.19875, -0.349375, 1.53125], 1e-9, "q(T - tau/2)");
    assert_eq!(at(duration), Q_FIN.to_vec());
    let mid = p.sample(duration / 2.0);
    assert_vec(&mid.velocity, &[0.9, -0.45, 1.5], 1e-9, "peak velocity");
    assert_vec(&p.sample(0.3).acceleration, &[1.0, -0.5, 1.666667], 1e-6, "acceleration");
}

#[test]
fn synchronisation_can_cost_time() {
    // C.2: D = (1, 1), kv = (0.5, 100), ka = (100, 1): T_j = (2.005, 2.0), synchronised T = 2.5
    let l = KinematicLimits::new(vec![0.5, 100.0], vec![100.0, 1.0]);
    let t: Vec<f64> = trapezoidal_joint_times(&[1.0, 1.0], &l).iter().map(|x| x.1).collect();
    assert_vec(&t, &[2.005, 2.0], 1e-12, "T_j");
    let law = ptp::trapezoidal_law(&[1.0, 1.0], &l);
    let MotionLaw::Trapezoidal { duration, accel_time } = law else { panic!() };
    assert!(close(accel_time, 0.5, 1e-12) && close(duration, 2.5, 1e-12));
    let (_, _, tau, big_t) = trapezoidal_sync_book(&[1.0, 1.0], &l);
    assert!(close(tau, 0.5, 1e-12) && close(big_t, 2.5, 1e-12));
}

#[test]
fn smoothed_worked_example() {
    let p = PointToPoint::smoothed(&Q_INI, &Q_FIN, &book_limits()).unwrap();
    let MotionLaw::Smoothed { duration, accel_time } = *p.law() else { panic!() };
    assert!(close(accel_time, 1.341641, 1e-6), "tau_s = {accel_time}");
    assert!(close(duration, 2.683282, 1e-6), "T_s = {duration}");
    let at = |t: f64| p.sample(t);
    assert_vec(&at(accel_time / 2.0).position, &[0.2125, 0.14375, -0.1125], 1e-9, "q(tau_s/2)");
    assert_vec(&at(accel_time).position, &[0.7, -0.1, 0.7], 1e-9, "q(tau_s)");
    assert_vec(&at(accel_time).velocity, &[0.894427, -0.447214, 1.490712], 1e-6, "peak velocity");
    assert_vec(&at(accel_time / 2.0).acceleration, &[1.0, -0.5, 1.666667], 1e-6, "peak acc");
    assert_eq!(at(duration).position, Q_FIN.to_vec());
}

#[test]
fn quintic_worked_example_and_maxima() {
    let l = book_limits();
    let d = [1.2, -0.6, 2.0];
    assert_vec(&quintic_joint_times(&d, &l), &[2.25, 2.632148, 2.5], 1e-6, "T_j");
    let p = PointToPoint::quintic(&Q_INI, &Q_FIN, &l).unwrap();
    let t = p.duration();
    assert!(close(t, 2.632148, 1e-6), "T = {t}");
    // C.2: r(T/2) = 1/2, max r' = 15/(8T) at T/2 [4.4], max r'' = 10/(sqrt(3) T²) at
    // x = 1/2 - sqrt(3)/6 [4.5]
    let law = *p.law();
    let [r, v, ..] = law.eval(t / 2.0);
    assert!(close(r, 0.5, 1e-15) && close(v, 15.0 / (8.0 * t), 1e-14));
    let x = 0.5 - 3f64.sqrt() / 6.0;
    let [_, _, a, _] = law.eval(x * t);
    assert!(close(a, 10.0 / (3f64.sqrt() * t * t), 1e-13));
    // joint 2 is the limiting one: its acceleration reaches ka exactly
    let peak = sampled_extremes(&p, 1e4);
    assert!(close(peak.acceleration[1], 0.5, 1e-6));
}

/// Every law, several random motions: limits respected at 10 kHz, exact boundary conditions,
/// every joint ends at T (not before), and the law is minimal (some limit is active).
#[test]
fn every_profile_respects_its_limits_and_ends_together() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for case in 0..40 {
        let n = 1 + case % 6;
        let start: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let goal: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
        let l = KinematicLimits::new(
            (0..n).map(|_| rng.random_range(0.3..3.0)).collect(),
            (0..n).map(|_| rng.random_range(0.3..6.0)).collect(),
        )
        .with_jerk((0..n).map(|_| rng.random_range(1.0..40.0)).collect());
        let no_jerk = KinematicLimits::new(l.velocity.clone(), l.acceleration.clone());
        let laws = [
            ("quintic", PointToPoint::quintic(&start, &goal, &no_jerk).unwrap(), false, true),
            (
                "trapezoidal",
                PointToPoint::trapezoidal(&start, &goal, &no_jerk).unwrap(),
                false,
                false,
            ),
            ("smoothed", PointToPoint::smoothed(&start, &goal, &no_jerk).unwrap(), false, true),
            ("smoothed+jerk", PointToPoint::smoothed(&start, &goal, &l).unwrap(), true, true),
            ("quintic+jerk", PointToPoint::quintic(&start, &goal, &l).unwrap(), true, true),
            ("double-S", PointToPoint::double_s(&start, &goal, &l).unwrap(), true, true),
        ];
        for (name, p, jerk_limited, c2) in &laws {
            let t = p.duration();
            let e = sampled_extremes(p, 1e4);
            let mut active = 0.0_f64;
            for j in 0..n {
                let (kv, ka) = (l.velocity[j], l.acceleration[j]);
                assert!(e.velocity[j] <= kv * (1.0 + 1e-12), "{name}: joint {j} velocity");
                assert!(e.acceleration[j] <= ka * (1.0 + 1e-12), "{name}: joint {j} acceleration");
                active = active.max(e.velocity[j] / kv).max(e.acceleration[j] / ka);
                if *jerk_limited {
                    let kj = l.jerk.as_ref().unwrap()[j];
                    assert!(e.jerk[j] <= kj * (1.0 + 1e-12), "{name}: joint {j} jerk");
                    active = active.max(e.jerk[j] / kj);
                }
            }
            // minimal: a limit is reached (up to the 10 kHz sampling of the maxima)
            assert!(active > 1.0 - 1e-3, "{name}: no limit active ({active})");
            // exact boundary conditions
            let s0 = p.sample(0.0);
            let s1 = p.sample(t);
            assert_eq!(s0.position, start, "{name}: q(0)");
            assert_eq!(s1.position, goal, "{name}: q(T)");
            assert!(s0.velocity.iter().chain(&s1.velocity).all(|v| *v == 0.0), "{name}: q'");
            if *c2 {
                assert!(s0.acceleration.iter().chain(&s1.acceleration).all(|a| *a == 0.0));
            }
            // synchronised: every moving joint is still moving just before T
            let before = p.sample(t * (1.0 - 1e-6));
            for j in 0..n {
                if goal[j] != start[j] {
                    let moving = before.velocity[j] != 0.0 || before.position[j] != goal[j];
                    assert!(moving, "{name}: joint {j} ended early");
                }
            }
        }
    }
}

#[test]
fn smoothed_acceleration_is_continuous_and_428_matches_434() {
    let p =
        PointToPoint::smoothed(&Q_INI, &Q_FIN, &KinematicLimits::new(vec![1.0; 3], vec![5.0; 3]))
            .unwrap();
    let MotionLaw::Smoothed { duration: ts, accel_time: tau } = *p.law() else { panic!() };
    let law = *p.law();
    for t in [tau, ts - tau] {
        let a = law.eval(t - 1e-9)[2];
        let b = law.eval(t + 1e-9)[2];
        assert!((a - b).abs() < 1e-6, "acceleration jumps at {t}");
    }
    // [4.28], deceleration branch in the kv form, equals the last branch of [4.34]
    let v = 1.0 / (ts - tau); // lambda kv for D = 1
    for k in 1..10 {
        let t = ts - tau + tau * k as f64 / 10.0;
        let q428 = 1.0
            + 0.5
                * ((t - tau - ts) * (t + tau - ts).powi(3) / tau.powi(3)
                    + (2.0 * t + tau - 2.0 * ts))
                * v;
        assert!((q428 - law.eval(t)[0]).abs() < 1e-12);
    }
}

#[test]
fn bad_input_is_an_error() {
    let l = KinematicLimits::new(vec![1.0, -1.0], vec![1.0, 1.0]);
    assert!(matches!(
        PointToPoint::trapezoidal(&[0.0, 0.0], &[1.0, 1.0], &l),
        Err(TrajectoryError::InvalidLimit { what: "max_velocity", index: 1, .. })
    ));
    let l = KinematicLimits::uniform(2, 1.0, f64::NAN, None);
    assert!(PointToPoint::quintic(&[0.0, 0.0], &[1.0, 1.0], &l).is_err());
    let l = KinematicLimits::uniform(2, 1.0, 1.0, None);
    assert!(matches!(
        PointToPoint::quintic(&[0.0, f64::NAN], &[1.0, 1.0], &l),
        Err(TrajectoryError::NonFinite { .. })
    ));
    assert!(PointToPoint::quintic(&[0.0], &[1.0, 1.0], &l).is_err());
    assert!(PointToPoint::double_s(&[0.0, 0.0], &[1.0, 1.0], &l).is_err(), "needs jerk limits");
    // no motion: a zero-duration trajectory at the start
    let p = PointToPoint::trapezoidal(&[0.5, 0.5], &[0.5, 0.5], &l).unwrap();
    assert_eq!(p.duration(), 0.0);
    assert_eq!(p.sample(1.0).position, vec![0.5, 0.5]);
}

#[test]
fn natural_spline_known_values_and_continuity() {
    // (0,0), (1,1), (2,0): M1 = -3, y(0.5) = 0.6875
    let s = CubicSpline::new(&[0.0, 1.0, 2.0], &[0.0, 1.0, 0.0], EndCondition::Natural).unwrap();
    assert!(close(s.eval(0.5)[0], 0.6875, 1e-15));
    assert!(close(s.eval(1.0)[2], -3.0, 1e-14));
    assert_eq!(s.eval(0.0)[2], 0.0);
    assert!(close(s.eval(2.0)[2], 0.0, 1e-14));
    // C² across an interior knot of a random natural spline
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut x = vec![0.0];
    for _ in 0..7 {
        x.push(x.last().unwrap() + rng.random_range(0.2..1.5));
    }
    let y: Vec<f64> = x.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
    let s = CubicSpline::new(&x, &y, EndCondition::Natural).unwrap();
    for k in 1..x.len() - 1 {
        let (a, b) = (s.eval(x[k] - 1e-9), s.eval(x[k] + 1e-9));
        for d in 0..3 {
            assert!((a[d] - b[d]).abs() < 1e-6, "derivative {d} jumps at knot {k}");
        }
        assert_eq!(s.eval(x[k])[0], y[k], "interpolation at knot {k}");
    }
}

#[test]
fn clamped_spline_reproduces_a_cubic() {
    // a cubic with its exact end slopes is its own clamped spline
    let f = |x: f64| 0.3 - 1.2 * x + 0.5 * x * x + 0.25 * x * x * x;
    let df = |x: f64| -1.2 + x + 0.75 * x * x;
    let x = [-1.0, -0.2, 0.5, 1.7, 2.0];
    let y: Vec<f64> = x.iter().map(|&x| f(x)).collect();
    let s =
        CubicSpline::new(&x, &y, EndCondition::Clamped { start: df(-1.0), end: df(2.0) }).unwrap();
    for k in 0..=30 {
        let t = -1.0 + 3.0 * k as f64 / 30.0;
        assert!(close(s.eval(t)[0], f(t), 1e-12) && close(s.eval(t)[1], df(t), 1e-12));
    }
    assert!(CubicSpline::new(&[0.0, 0.0], &[1.0, 2.0], EndCondition::Natural).is_err());
    assert!(CubicSpline::new(&[0.0], &[1.0], EndCondition::Natural).is_err());
}

#[test]
fn via_point_trajectory_is_time_scaled_to_its_limits() {
    let points =
        vec![vec![0.0, 0.0, 0.0], vec![0.8, -0.4, 0.3], vec![1.2, 0.5, -0.2], vec![0.4, 1.0, 0.6]];
    let l = KinematicLimits::new(vec![1.0, 1.5, 2.0], vec![2.0, 3.0, 2.5]).with_jerk(vec![20.0; 3]);
    for ends in [SplineEnds::Rest, SplineEnds::Natural] {
        let traj = SplineTrajectory::time_scaled(&points, &ends, &l).unwrap();
        let e = sampled_extremes(&traj, 1e4);
        let mut active = 0.0_f64;
        for j in 0..3 {
            assert!(e.velocity[j] <= l.velocity[j] * (1.0 + 1e-9));
            assert!(e.acceleration[j] <= l.acceleration[j] * (1.0 + 1e-9));
            assert!(e.jerk[j] <= 20.0 * (1.0 + 1e-9));
            active = active
                .max(e.velocity[j] / l.velocity[j])
                .max(e.acceleration[j] / l.acceleration[j]);
        }
        assert!(active > 0.999 || e.jerk.iter().any(|j| *j > 20.0 * 0.999));
        // through every via point at its knot
        for (k, t) in traj.times().iter().enumerate() {
            assert_vec(&traj.sample(*t).position, &points[k], 1e-12, "via point");
        }
        if ends == SplineEnds::Rest {
            assert!(traj.sample(0.0).velocity.iter().all(|v| v.abs() < 1e-14));
            assert!(traj.sample(traj.duration()).velocity.iter().all(|v| v.abs() < 1e-12));
        }
    }
    assert!(SplineTrajectory::time_scaled(&points[..1], &SplineEnds::Rest, &l).is_err());
}
