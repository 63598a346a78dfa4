//! The kinodynamic method of section 4.4: the corrected Table 4.1, T_m [4.56], the cost identity,
//! the trapezoid profiles [4.57]/[4.58], and the IBM SCARA example (Table 4.3 with the digest's
//! inertia correction): 5.997 s (trapezoidal) and 6.255 s (smoothed), within 1 %.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_robot::DynamicsOptions;
use kinesight_trajectory::JointTrajectory;
use kinesight_trajectory::kinodynamic::{
    Annealing, Bounds, CostIntegrals, HillClimbing, IBM_SCARA_LIMITS, KinodynamicProblem, Shape,
    TrapezoidKind, TrapezoidShape, hill_climbing, ibm_scara, optimize_spline, optimize_trapezoid,
    random_search, simulated_annealing, torque_interval,
};

#[test]
fn table_4_1_corrected_one_row_each() {
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12 || (a.is_infinite() && b.is_infinite());
    let check = |h: f64, q: f64, want: Option<(f64, f64)>| {
        let got = torque_interval(h, q);
        match (got, want) {
            (None, None) => {}
            (Some(g), Some(w)) => {
                assert!(close(g.0, w.0) && close(g.1, w.1), "h {h} Q {q}: {g:?} vs {w:?}")
            }
            _ => panic!("h {h} Q {q}: {got:?} vs {want:?}"),
        }
    };
    let inf = f64::INFINITY;
    check(1.0, 1.5, None); // h > 0, a < 0
    check(1.0, 0.5, Some(((1.0f64 / 0.5).sqrt(), inf))); // h > 0, a >= 0, b >= 0
    check(1.0, -1.5, Some(((1.0f64 / 2.5).sqrt(), (1.0f64 / 0.5).sqrt()))); // h > 0, b < 0
    check(-1.0, -1.5, None); // h < 0, b < 0
    check(-1.0, 0.5, Some(((1.0f64 / 1.5).sqrt(), inf))); // h < 0, b >= 0, a >= 0
    check(-2.0, 1.5, Some((0.8f64.sqrt(), 2.0))); // h < 0, a < 0: the row the book swaps (C.2)
    check(0.0, 0.5, Some((0.0, inf)));
    check(0.0, 1.5, None);
}

#[test]
fn t_m_algebra_and_cost_identity() {
    // C.2: S0 = 1, S2 = -2, S4 = 3 gives T_m = sqrt(2.16228) = 1.470469 in both forms
    let c = CostIntegrals { s0: 1.0, s2: -2.0, s4: 3.0 };
    let t = c.minimiser();
    assert!((t - 1.470469).abs() < 1e-6);
    assert!((c.s0 * t.powi(4) - c.s2 * t * t - 3.0 * c.s4).abs() < 1e-12);
    let first_form = ((c.s2 + (c.s2 * c.s2 + 12.0 * c.s0 * c.s4).sqrt()) / (2.0 * c.s0)).sqrt();
    assert!((first_form - t).abs() < 1e-12);
    // Q = 0 (horizontal robot), interior optimum: F_q = (4/3) mu T_q; the book's pair satisfies it
    assert!((4.0_f64 / 3.0 * 0.5 * 5.275 - 3.517).abs() < 1e-3);
    let robot = ibm_scara();
    let (kv, gmax) = IBM_SCARA_LIMITS;
    let mut problem = KinodynamicProblem::new(&robot, &kv, &gmax).unwrap();
    problem.mu = 0.5;
    let shape =
        TrapezoidShape::new(TrapezoidKind::Trapezoidal, &[0.0, 1.2], &[2.0, 2.3], 0.45, 0.8)
            .unwrap();
    let e = problem.evaluate(&shape, &mut robot.dynamics_data()).unwrap().unwrap();
    assert!(e.duration > e.t_torque.0, "interior optimum");
    assert!(e.integrals.s2.abs() < 1e-12, "no gravity: S2 = 0");
    assert!((e.cost - 4.0 / 3.0 * 0.5 * e.duration).abs() < 1e-9 * e.cost);
}

#[test]
fn trapezoid_profiles_are_continuous_with_their_closed_form_maxima() {
    let (xa, xb) = (0.3, 0.55);
    let k = 1.0 + xb - xa;
    for kind in [TrapezoidKind::Trapezoidal, TrapezoidKind::Smoothed] {
        let s = TrapezoidShape::new(kind, &[0.5], &[2.0], xa, xb).unwrap();
        let d = 1.5;
        let mut v = [[0.0; 4]];
        let mut max = [0.0_f64; 3];
        let n = 100_000;
        for i in 0..=n {
            s.eval(i as f64 / n as f64, &mut v);
            for m in 0..3 {
                max[m] = max[m].max(v[0][m + 1].abs());
            }
        }
        s.eval(0.0, &mut v);
        assert!(v[0][0] == 0.5 && v[0][1] == 0.0);
        s.eval(1.0, &mut v);
        assert!((v[0][0] - 2.0).abs() < 1e-15 && v[0][1].abs() < 1e-15);
        assert!((max[0] - 2.0 * d / k).abs() < 1e-9, "{kind:?}: max q~'");
        for x in [xa, xb] {
            let (mut a, mut b) = ([[0.0; 4]], [[0.0; 4]]);
            s.eval(x - 1e-9, &mut a);
            s.eval(x + 1e-9, &mut b);
            assert!(
                (a[0][0] - b[0][0]).abs() < 1e-8 && (a[0][1] - b[0][1]).abs() < 1e-7,
                "C1 at {x}"
            );
            if kind == TrapezoidKind::Smoothed {
                assert!((a[0][2] - b[0][2]).abs() < 1e-6, "C2 at {x}");
            }
        }
        match kind {
            TrapezoidKind::Trapezoidal => {
                let acc = 2.0 * d / (k * xa.min(1.0 - xb));
                assert!((max[1] - acc).abs() < 1e-9);
            }
            TrapezoidKind::Smoothed => {
                let acc = (3.0 * d / (k * xa)).max(3.0 * d / (k * (1.0 - xb)));
                let jerk = (12.0 * d / (k * xa * xa)).max(12.0 * d / (k * (1.0 - xb).powi(2)));
                assert!((max[1] - acc).abs() < 1e-6 && (max[2] - jerk).abs() < 1e-6);
            }
        }
    }
    assert!(TrapezoidShape::new(TrapezoidKind::Trapezoidal, &[0.0], &[1.0], 0.6, 0.5).is_err());
}

/// Table 4.3 with the corrected model (digest A.4.1): the trapezoid's best switching points give
/// 5.997 s (book 5.97), the smoothed one's 6.255 s (book 6.30). The book's annealing settings
/// (2 temperature steps, 5 x 15 loops) plus a short hill-climbing polish.
#[test]
fn scara_free_motion_trapezoids_reproduce_table_4_3() {
    let robot = ibm_scara();
    let (kv, gmax) = IBM_SCARA_LIMITS;
    let problem = KinodynamicProblem::new(&robot, &kv, &gmax).unwrap();
    let (start, goal) = ([0.0, 1.2], [2.0, 2.3]);
    for (kind, ours, book) in
        [(TrapezoidKind::Trapezoidal, 5.997, 5.97), (TrapezoidKind::Smoothed, 6.255, 6.30)]
    {
        let sol =
            optimize_trapezoid(&problem, kind, &start, &goal, &Annealing::default(), 200).unwrap();
        let t = sol.evaluation.duration;
        println!(
            "{kind:?}: T = {t:.4} s at xi = {:?} ({} evaluations)",
            sol.search.x, sol.search.evaluations
        );
        assert!((t - ours).abs() / ours < 0.01, "{kind:?}: {t} vs the digest's {ours}");
        assert!((t - book).abs() / book < 0.01, "{kind:?}: {t} vs the book's {book}");
        // replay: velocities and torques within the limits, joint-1 torque active
        let traj = &sol.trajectory;
        let mut data = robot.dynamics_data();
        let mut peak = [0.0_f64; 2];
        for k in 0..=4000 {
            let s = traj.sample(traj.duration() * k as f64 / 4000.0);
            let tau = robot
                .inverse_dynamics(
                    &s.position,
                    &s.velocity,
                    &s.acceleration,
                    None,
                    DynamicsOptions::rigid_body(),
                    &mut data,
                )
                .unwrap();
            for j in 0..2 {
                assert!(s.velocity[j].abs() <= kv[j] * (1.0 + 1e-9));
                assert!(tau[j].abs() <= gmax[j] * (1.0 + 1e-6), "joint {j} torque {}", tau[j]);
                peak[j] = peak[j].max(tau[j].abs() / gmax[j]);
            }
        }
        assert!(peak[0] > 0.999, "joint-1 torque binds ({})", peak[0]);
    }
}

#[test]
fn scara_mixed_cost_and_spline_profile() {
    let robot = ibm_scara();
    let (kv, gmax) = IBM_SCARA_LIMITS;
    let mut problem = KinodynamicProblem::new(&robot, &kv, &gmax).unwrap();
    problem.mu = 0.5;
    // digest: mu = 0.5, eta = 1, trapezoid: F_q = 4.552, T_q = T_m = 6.828
    let sol = optimize_trapezoid(
        &problem,
        TrapezoidKind::Trapezoidal,
        &[0.0, 1.2],
        &[2.0, 2.3],
        &Annealing::default(),
        200,
    )
    .unwrap();
    assert!((sol.evaluation.cost - 4.552).abs() / 4.552 < 0.01, "F = {}", sol.evaluation.cost);
    assert!(
        (sol.evaluation.duration - 6.828).abs() / 6.828 < 0.01,
        "T = {}",
        sol.evaluation.duration
    );
    // spline with two interior nodes at 1/3 and 2/3 (4 unknowns): the digest's 4.397 s
    // (book: 4.29 s, PMP 4.23 s); fewer temperature steps than the book's 70 keep the test short
    problem.mu = 1.0;
    problem.samples_per_piece = 32;
    let annealing = Annealing { temperature_steps: 20, ..Annealing::default() };
    let sol = optimize_spline(
        &problem,
        &[0.0, 1.2],
        &[2.0, 2.3],
        &[1.0 / 3.0, 2.0 / 3.0],
        &annealing,
        300,
    )
    .unwrap();
    let t = sol.evaluation.duration;
    println!("spline: T = {t:.4} s ({} evaluations)", sol.search.evaluations);
    assert!(t < 5.0 && t > 4.1, "spline T = {t}");
}

#[test]
fn stochastic_searches_find_a_known_minimum() {
    // Rosenbrock-like bowl with minimum 0 at (0.3, 0.7)
    let mut f = |x: &[f64]| (x[0] - 0.3).powi(2) + 10.0 * (x[1] - 0.7 - 0.2 * (x[0] - 0.3)).powi(2);
    let b = Bounds { lower: vec![0.0, 0.0], upper: vec![1.0, 1.0] };
    let r = random_search(&mut f, &b, 2000, 3).unwrap();
    assert!(r.score < 1e-3 && r.evaluations == 2000);
    let h = hill_climbing(&mut f, &[0.9, 0.1], &b, &HillClimbing::default()).unwrap();
    assert!(h.score < 1e-6, "hill climbing {}", h.score);
    let a = Annealing { temperature_steps: 20, ..Annealing::default() };
    let s = simulated_annealing(&mut f, &[0.9, 0.1], &b, &a).unwrap();
    assert!(s.score < 1e-3, "annealing {}", s.score);
    // reproducible
    assert_eq!(simulated_annealing(&mut f, &[0.9, 0.1], &b, &a).unwrap(), s);
    assert!(random_search(&mut f, &Bounds { lower: vec![1.0], upper: vec![0.0] }, 10, 1).is_err());
}
