//! Time-optimal path parameterisation (the "OMPGPC" problem of section 4.4 solved exactly on a
//! grid) as the second-order cone program of Verscheure, Demeulenaere, Swevers, De Schutter and
//! Diehl (IEEE TAC 2009), solved with clarabel.
//!
//! Along a geometric path `q(s)`, `s` in [0, 1], the joint torques are linear in
//! `b = s'^2` and `a = s''` [Verscheure (7)]:
//! `tau(s) = m(s) a + beta(s) b + g(s)` with `m = A(q) q_s`, `beta = A(q) q_ss + c(q, q_s)`,
//! `g = Q(q)`, three inverse-dynamics calls per grid point ([`PathDynamics`]). On the grid
//! `s_0 < ... < s_N`: `b_{k+1} - b_k = 2 (s_{k+1} - s_k) a_k`, and the traversal time with
//! constant `a` on each interval is `sum 2 ds_k / (sqrt(b_k) + sqrt(b_{k+1}))`. With
//! `c_k <= sqrt(b_k)` and `d_k >= 1 / (c_k + c_{k+1})` (two rotated cones written as
//! 3-dimensional second-order cones), the problem
//! `min sum 2 ds_k d_k` under the linear torque, joint-velocity (`q_s² b <= v_max²`) and
//! joint-acceleration (`q_s a + q_ss b`) bounds is convex: one SOCP, its global optimum.
//!
//! Constraints are imposed per interval at both of its ends ([`Discretization::Interpolation`],
//! TOPP-RA's "interpolation" scheme, the default) or at its start only
//! ([`Discretization::Collocation`]). After the solve, `a` is recomputed from `b` (so the
//! dynamics equality holds exactly) and the profile is scaled by the largest factor <= 1 that
//! puts every constraint point within its bound, so no limit is exceeded on the grid (the
//! interior-point solution may sit a few 1e-9 outside).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use kinesight_robot::{DynamicsOptions, Robot};

use crate::error::{Result, TrajectoryError, check_finite, check_positive};
use crate::sample::{JointSample, JointTrajectory};
use crate::spline::{CubicSpline, EndCondition};

/// A geometric path `q(s)`, `s` in [0, 1], with its first two derivatives.
pub trait GeometricPath {
    /// The number of joints.
    fn dof(&self) -> usize;

    /// Writes `q(s)`, `q_s(s)` and `q_ss(s)`.
    fn eval(&self, s: f64, q: &mut [f64], qs: &mut [f64], qss: &mut [f64]);
}

/// A path of cubic splines through waypoints, parameterised by normalised chord length.
#[derive(Debug, Clone, PartialEq)]
pub struct SplinePath {
    splines: Vec<CubicSpline>,
    knots: Vec<f64>,
}

impl SplinePath {
    /// Natural cubic splines (zero `q_ss` at the ends) through `waypoints` (at least two,
    /// distinct consecutive points), knots at the cumulative joint-space chord lengths scaled to
    /// [0, 1].
    pub fn through(waypoints: &[Vec<f64>]) -> Result<Self> {
        if waypoints.len() < 2 {
            return Err(TrajectoryError::InvalidInput(format!(
                "a path needs at least 2 waypoints, got {}",
                waypoints.len()
            )));
        }
        let n = waypoints[0].len();
        let mut knots = vec![0.0];
        for w in waypoints.windows(2) {
            check_finite("waypoint", &w[1], n)?;
            let d: f64 = w[0].iter().zip(&w[1]).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            if !(d > 0.0) {
                return Err(TrajectoryError::InvalidInput(
                    "two consecutive waypoints are equal".into(),
                ));
            }
            knots.push(knots.last().copied().unwrap_or(0.0) + d);
        }
        let total = knots[knots.len() - 1];
        knots.iter_mut().for_each(|k| *k /= total);
        let splines = (0..n)
            .map(|j| {
                let y: Vec<f64> = waypoints.iter().map(|w| w[j]).collect();
                CubicSpline::new(&knots, &y, EndCondition::Natural)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { splines, knots })
    }

    /// The knots (waypoint parameters).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
}

impl GeometricPath for SplinePath {
    fn dof(&self) -> usize {
        self.splines.len()
    }

    fn eval(&self, s: f64, q: &mut [f64], qs: &mut [f64], qss: &mut [f64]) {
        for (j, sp) in self.splines.iter().enumerate() {
            let [p, d1, d2, _] = sp.eval(s.clamp(0.0, 1.0));
            q[j] = p;
            qs[j] = d1;
            qss[j] = d2;
        }
    }
}

/// The path coefficients on a grid: `q_s`, `q_ss` and the torque coefficients
/// `tau = m a + beta b + g` at every grid point (point-major, `dof` values each).
#[derive(Debug, Clone, PartialEq)]
pub struct PathDynamics {
    dof: usize,
    /// The grid `s_0 = 0 < ... < s_N = 1`.
    pub grid: Vec<f64>,
    /// `q(s_k)`.
    pub q: Vec<f64>,
    /// `q_s(s_k)`.
    pub qs: Vec<f64>,
    /// `q_ss(s_k)`.
    pub qss: Vec<f64>,
    /// `m(s_k) = A(q) q_s`.
    pub m: Vec<f64>,
    /// `beta(s_k) = A(q) q_ss + c(q, q_s)`.
    pub beta: Vec<f64>,
    /// `g(s_k) = Q(q)`.
    pub g: Vec<f64>,
}

impl PathDynamics {
    /// Evaluates the path and the robot's inverse dynamics (rigid body and rotor inertia,
    /// gravity; friction is left out: viscous friction is not linear in b) on `points` evenly
    /// spaced grid points.
    pub fn compute(robot: &Robot, path: &dyn GeometricPath, points: usize) -> Result<Self> {
        if points < 2 {
            return Err(TrajectoryError::InvalidInput(format!(
                "the grid needs at least 2 points, got {points}"
            )));
        }
        let grid: Vec<f64> = (0..points).map(|k| k as f64 / (points - 1) as f64).collect();
        Self::on_grid(robot, path, &grid)
    }

    /// The same on a given grid (strictly increasing, from 0 to 1).
    pub fn on_grid(robot: &Robot, path: &dyn GeometricPath, grid: &[f64]) -> Result<Self> {
        let n = robot.dof();
        if path.dof() != n {
            return Err(TrajectoryError::DofMismatch {
                what: "path",
                expected: n,
                got: path.dof(),
            });
        }
        if grid.len() < 2 || grid.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(TrajectoryError::InvalidInput(
                "the grid must have >= 2 strictly increasing points".into(),
            ));
        }
        let options = DynamicsOptions { gravity: true, friction: false, rotor_inertia: true };
        let no_gravity = DynamicsOptions { gravity: false, ..options };
        let mut data = robot.dynamics_data();
        let len = grid.len() * n;
        let mut out = Self {
            dof: n,
            grid: grid.to_vec(),
            q: vec![0.0; len],
            qs: vec![0.0; len],
            qss: vec![0.0; len],
            m: vec![0.0; len],
            beta: vec![0.0; len],
            g: vec![0.0; len],
        };
        let zero = vec![0.0; n];
        for (k, &s) in grid.iter().enumerate() {
            let r = k * n..(k + 1) * n;
            path.eval(s, &mut out.q[r.clone()], &mut out.qs[r.clone()], &mut out.qss[r.clone()]);
            let (q, qs, qss) = (&out.q[r.clone()], &out.qs[r.clone()], &out.qss[r.clone()]);
            let m = robot.inverse_dynamics(q, &zero, qs, None, no_gravity, &mut data)?;
            out.m[r.clone()].copy_from_slice(m.as_slice());
            let beta = robot.inverse_dynamics(q, qs, qss, None, no_gravity, &mut data)?;
            out.beta[r.clone()].copy_from_slice(beta.as_slice());
            let g = robot.gravity_torques(q, &mut data)?;
            out.g[r].copy_from_slice(g.as_slice());
        }
        Ok(out)
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The number of grid points.
    pub fn len(&self) -> usize {
        self.grid.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.grid.is_empty()
    }
}

/// Where the constraints are imposed on each grid interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretization {
    /// At both ends of each interval, with the interval's `a` (TOPP-RA's "interpolation").
    #[default]
    Interpolation,
    /// At the start of each interval only (TOPP-RA's "collocation").
    Collocation,
}

/// The limits of the parameterisation (per joint).
#[derive(Debug, Clone, PartialEq)]
pub struct ToppLimits {
    /// Upper torque bounds (> 0); the lower bounds are their negatives.
    pub max_torque: Vec<f64>,
    /// Joint velocity bounds, if any.
    pub max_velocity: Option<Vec<f64>>,
    /// Joint acceleration bounds, if any.
    pub max_acceleration: Option<Vec<f64>>,
}

/// Options of [`parameterize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToppOptions {
    /// Where constraints are imposed. Default [`Discretization::Interpolation`].
    pub discretization: Discretization,
    /// Path speed s' at the start (default 0: at rest).
    pub start_speed: f64,
    /// Path speed s' at the end (default 0).
    pub end_speed: f64,
    /// clarabel's gap and feasibility tolerances. Default 1e-9.
    pub tolerance: f64,
    /// clarabel's iteration limit. Default 100.
    pub max_iterations: u32,
    /// Print clarabel's iterations and timers. Default false.
    pub verbose: bool,
}

impl Default for ToppOptions {
    fn default() -> Self {
        Self {
            discretization: Discretization::Interpolation,
            start_speed: 0.0,
            end_speed: 0.0,
            tolerance: 1e-9,
            max_iterations: 100,
            verbose: false,
        }
    }
}

/// The optimal parameterisation on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ToppSolution {
    /// The grid.
    pub grid: Vec<f64>,
    /// `b_k = s'(s_k)^2`.
    pub speed_squared: Vec<f64>,
    /// `a_k = s''` on interval k.
    pub acceleration: Vec<f64>,
    /// Time at each grid point.
    pub times: Vec<f64>,
    /// The traversal time (s).
    pub duration: f64,
    /// clarabel's iterations.
    pub iterations: u32,
    /// The scale factor applied after the solve to sit exactly within the bounds (<= 1; 1 - a
    /// few 1e-9 typically).
    pub feasibility_scale: f64,
}

/// How close each constraint came to its bound on one grid interval (largest |value|/bound over
/// joints and the interval's constraint points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalUsage {
    /// Torque.
    pub torque: f64,
    /// Joint velocity (at the interval's ends).
    pub velocity: f64,
    /// Joint acceleration.
    pub acceleration: f64,
}

/// The constraint matrix of `A x + s = rhs` as triplets.
#[derive(Default)]
struct Triplets {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    rhs: Vec<f64>,
    rows: usize,
}

impl Triplets {
    /// Appends the row `sum coef x_col + s = rhs`.
    fn row(&mut self, entries: &[(usize, f64)], rhs: f64) {
        for &(col, coef) in entries {
            if coef != 0.0 {
                self.i.push(self.rows);
                self.j.push(col);
                self.v.push(coef);
            }
        }
        self.rhs.push(rhs);
        self.rows += 1;
    }
}

/// A constraint row `lo <= coef_a a + coef_b b + c <= hi` on interval `k`'s `a` and the grid
/// point `point`'s `b`, already normalised by the bound.
#[derive(Clone, Copy)]
struct Row {
    interval: usize,
    point: usize,
    coef_a: f64,
    coef_b: f64,
    offset: f64,
    kind: u8, // 0 torque, 1 acceleration
}

fn constraint_rows(d: &PathDynamics, limits: &ToppLimits, scheme: Discretization) -> Vec<Row> {
    let n = d.dof;
    let intervals = d.grid.len() - 1;
    let mut rows = Vec::with_capacity(intervals * n * 4);
    for k in 0..intervals {
        let points: &[usize] = match scheme {
            Discretization::Interpolation => &[k, k + 1],
            Discretization::Collocation => &[k],
        };
        for &p in points {
            for j in 0..n {
                let i = p * n + j;
                let t = limits.max_torque[j];
                rows.push(Row {
                    interval: k,
                    point: p,
                    coef_a: d.m[i] / t,
                    coef_b: d.beta[i] / t,
                    offset: d.g[i] / t,
                    kind: 0,
                });
                if let Some(acc) = &limits.max_acceleration {
                    let a = acc[j];
                    rows.push(Row {
                        interval: k,
                        point: p,
                        coef_a: d.qs[i] / a,
                        coef_b: d.qss[i] / a,
                        offset: 0.0,
                        kind: 1,
                    });
                }
            }
        }
    }
    rows
}

/// The checks both TOPP solvers make: positive limits of the right length, finite
/// non-negative boundary speeds, gravity torques within the torque bounds at every grid point
/// (the path cannot be held still there: no parameterisation exists).
pub(crate) fn check_problem(
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
) -> Result<()> {
    let n = d.dof;
    check_positive("max_torque", &limits.max_torque, n)?;
    if let Some(v) = &limits.max_velocity {
        check_positive("max_velocity", v, n)?;
    }
    if let Some(a) = &limits.max_acceleration {
        check_positive("max_acceleration", a, n)?;
    }
    for (what, v) in [("start_speed", options.start_speed), ("end_speed", options.end_speed)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(TrajectoryError::InvalidInput(format!(
                "{what} must be finite and >= 0, got {v}"
            )));
        }
    }
    for (k, s) in d.grid.iter().enumerate() {
        for j in 0..n {
            if d.g[k * n + j].abs() > limits.max_torque[j] {
                return Err(TrajectoryError::Infeasible(format!(
                    "the gravity torque of joint {j} ({:.3} N m) exceeds its bound {} at grid \
                     index {k} (s = {s:.4})",
                    d.g[k * n + j],
                    limits.max_torque[j],
                )));
            }
        }
    }
    Ok(())
}

/// Drops the constraint rows that cannot bind: the rows of one (interval, grid point) pair are
/// half-planes in the plane (a_k, b_p), whose intersection (with b_p in [0, b_max]) is a convex
/// polygon; a row that touches none of its vertices is redundant. Exact: the feasible set does
/// not change. Typically keeps a third of the 4 x dof rows per pair.
fn prune_rows(rows: Vec<Row>, xmax: &[f64]) -> (Vec<Row>, Vec<bool>) {
    const BIG: f64 = 1e9;
    let mut kept = Vec::with_capacity(rows.len() / 2);
    // whether the velocity bound b_p <= xmax_p touches some polygon of point p
    let mut speed_binds = vec![false; xmax.len()];
    let mut start = 0;
    while start < rows.len() {
        let (k, p) = (rows[start].interval, rows[start].point);
        let mut end = start;
        while end < rows.len() && rows[end].interval == k && rows[end].point == p {
            end += 1;
        }
        // half-planes sign (coef_a a + coef_b b) <= 1 - sign offset, both signs
        let mut poly: Vec<(f64, f64)> =
            vec![(-BIG, 0.0), (BIG, 0.0), (BIG, xmax[p].min(BIG)), (-BIG, xmax[p].min(BIG))];
        let half = |r: &Row, sign: f64| (sign * r.coef_a, sign * r.coef_b, 1.0 - sign * r.offset);
        for r in &rows[start..end] {
            for sign in [1.0, -1.0] {
                let (ca, cb, g) = half(r, sign);
                let mut out = Vec::with_capacity(poly.len() + 1);
                for i in 0..poly.len() {
                    let (a0, b0) = poly[i];
                    let (a1, b1) = poly[(i + 1) % poly.len()];
                    let f0 = ca * a0 + cb * b0 - g;
                    let f1 = ca * a1 + cb * b1 - g;
                    if f0 <= 0.0 {
                        out.push((a0, b0));
                    }
                    if (f0 < 0.0) != (f1 < 0.0) && f0 != f1 {
                        let t = f0 / (f0 - f1);
                        out.push((a0 + t * (a1 - a0), b0 + t * (b1 - b0)));
                    }
                }
                poly = out;
            }
        }
        for r in rows[start..end].iter() {
            let touches = [1.0, -1.0].iter().any(|&sign| {
                let (ca, cb, g) = half(r, sign);
                // Vertices clipped out of the +-BIG box carry absolute errors near BIG * eps
                // (about 2e-7): a tolerance below that drops rows that bind (seen without
                // binding velocity limits, the SOCP then rescaled its profile by up to 78%).
                // Keeping a redundant row costs a little time, never the answer.
                let scale = 1e-6 * (1.0 + g.abs());
                poly.iter().any(|&(a, b)| {
                    ca * a + cb * b - g > -scale * (1.0 + (ca * a).abs() + (cb * b).abs())
                })
            });
            if touches || poly.is_empty() {
                kept.push(*r);
            }
        }
        let top = poly.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
        if poly.is_empty() || top >= xmax[p] * (1.0 - 1e-9) {
            speed_binds[p] = true;
        }
        start = end;
    }
    (kept, speed_binds)
}

/// The velocity bound on b at every grid point: `min_j v_j² / q_s,j²` (infinity where the path
/// does not move a joint).
fn speed_bounds(d: &PathDynamics, limits: &ToppLimits) -> Vec<f64> {
    let n = d.dof;
    (0..d.grid.len())
        .map(|k| {
            let mut bound = f64::INFINITY;
            if let Some(v) = &limits.max_velocity {
                for (&vj, &qs) in v.iter().zip(&d.qs[k * n..(k + 1) * n]) {
                    if qs != 0.0 {
                        bound = bound.min(vj * vj / (qs * qs));
                    }
                }
            }
            bound
        })
        .collect()
}

/// Solves the time-optimal parameterisation SOCP (see the module documentation).
///
/// Errors: bad limits ([`TrajectoryError::InvalidLimit`]); a gravity torque above its bound at
/// some grid point, or start/end speeds above the velocity bound ([`TrajectoryError::Infeasible`]);
/// a solver status other than solved ([`TrajectoryError::Solver`]).
pub fn parameterize(
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
) -> Result<ToppSolution> {
    check_problem(d, limits, options)?;
    let points = d.grid.len();
    let intervals = points - 1;
    let xmax = speed_bounds(d, limits);
    let (b_start, b_end) = (options.start_speed.powi(2), options.end_speed.powi(2));
    if points < 3 {
        return Err(TrajectoryError::InvalidInput("the grid needs at least 3 points".into()));
    }
    if b_start > xmax[0] || b_end > xmax[points - 1] {
        return Err(TrajectoryError::Infeasible(
            "the start or end path speed exceeds the velocity bounds".into(),
        ));
    }
    let rows = constraint_rows(d, limits, options.discretization);
    let (active, speed_binds) = prune_rows(rows.clone(), &xmax);
    // Variables: b_1..b_{N-1}, c_1..c_{N-1} (c_k <= sqrt(b_k)), d_0..d_{N-1}; b_0, b_N and
    // c_0 = sqrt(b_0), c_N = sqrt(b_N) are constants (keeping them as variables would pin cone
    // points to the cone boundary and stall the interior-point method). a_k is eliminated:
    // a_k = (b_{k+1} - b_k) / (2 ds_k).
    let inner = points - 2;
    let nvars = 2 * inner + intervals;
    let ib = |k: usize| k - 1; // k in 1..N
    let ic = |k: usize| inner + k - 1;
    let id = |k: usize| 2 * inner + k;
    let b_const = |k: usize| {
        if k == 0 {
            Some(b_start)
        } else if k == points - 1 {
            Some(b_end)
        } else {
            None
        }
    };
    let mut m = Triplets::default();
    // b <= xmax at the inner points where it can bind (b >= 0 follows from c_k² <= b_k)
    for k in 1..points - 1 {
        if xmax[k].is_finite() && speed_binds[k] {
            m.row(&[(ib(k), 1.0)], xmax[k]);
        }
    }
    // coef_a (b_{k+1} - b_k)/(2 ds) + coef_b b_p + offset in [-1, 1]
    for r in &active {
        let k = r.interval;
        let w = r.coef_a / (2.0 * (d.grid[k + 1] - d.grid[k]));
        let terms = [(k + 1, w), (k, -w), (r.point, r.coef_b)];
        for sign in [1.0, -1.0] {
            let mut entries = [(0, 0.0); 3];
            let mut count = 0;
            let mut rhs = 1.0 - sign * r.offset;
            for &(p, coef) in &terms {
                match b_const(p) {
                    Some(value) => rhs -= sign * coef * value,
                    None => {
                        entries[count] = (ib(p), sign * coef);
                        count += 1;
                    }
                }
            }
            m.row(&entries[..count], rhs);
        }
    }
    let nonneg_rows = m.rows;
    // (b_k + 1, 2 c_k, b_k - 1) for c_k² <= b_k
    for k in 1..points - 1 {
        m.row(&[(ib(k), -1.0)], 1.0);
        m.row(&[(ic(k), -2.0)], 0.0);
        m.row(&[(ib(k), -1.0)], -1.0);
    }
    // (e + d, 2, e - d), e = c_k + c_{k+1}, for d_k e >= 1
    for k in 0..intervals {
        let mut constant = 0.0;
        let mut entries = Vec::with_capacity(3);
        for p in [k, k + 1] {
            match b_const(p) {
                Some(value) => constant += value.sqrt(),
                None => entries.push((ic(p), -1.0)),
            }
        }
        let mut first = entries.clone();
        first.push((id(k), -1.0));
        m.row(&first, constant);
        m.row(&[], 2.0);
        let mut last = entries;
        last.push((id(k), 1.0));
        m.row(&last, constant);
    }
    let a = CscMatrix::new_from_triplets(m.rows, nvars, m.i, m.j, m.v);
    let p = CscMatrix::zeros((nvars, nvars));
    let mut q = vec![0.0; nvars];
    for k in 0..intervals {
        q[id(k)] = 2.0 * (d.grid[k + 1] - d.grid[k]);
    }
    let mut cones = vec![SupportedConeT::NonnegativeConeT(nonneg_rows)];
    cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), inner + intervals));
    let settings = DefaultSettings {
        verbose: options.verbose,
        tol_gap_abs: options.tolerance,
        tol_gap_rel: options.tolerance,
        tol_feas: options.tolerance,
        max_iter: options.max_iterations,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &m.rhs, &cones, settings)
        .map_err(|e| TrajectoryError::Solver(format!("clarabel set-up: {e:?}")))?;
    solver.solve();
    if options.verbose
        && let Some(t) = &solver.timers
    {
        t.print();
    }
    let sol = &solver.solution;
    if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(match sol.status {
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                TrajectoryError::Infeasible(
                    "no parameterisation satisfies the limits (primal infeasible)".into(),
                )
            }
            s => TrajectoryError::Solver(format!("clarabel status {s:?}")),
        });
    }
    let mut b: Vec<f64> =
        (0..points).map(|k| b_const(k).unwrap_or_else(|| sol.x[ib(k)].max(0.0))).collect();
    // the largest scale within every bound
    let accel_of = |b: &[f64]| -> Vec<f64> {
        (0..intervals).map(|k| (b[k + 1] - b[k]) / (2.0 * (d.grid[k + 1] - d.grid[k]))).collect()
    };
    let mut acc = accel_of(&b);
    let mut scale: f64 = 1.0;
    for r in &rows {
        let dynamic = r.coef_a * acc[r.interval] + r.coef_b * b[r.point];
        if dynamic + r.offset > 1.0 && dynamic > 0.0 {
            scale = scale.min((1.0 - r.offset) / dynamic);
        }
        if dynamic + r.offset < -1.0 && dynamic < 0.0 {
            scale = scale.min((-1.0 - r.offset) / dynamic);
        }
    }
    for k in 0..points {
        if b[k] > xmax[k] {
            scale = scale.min(xmax[k] / b[k]);
        }
    }
    if scale < 1.0 {
        // the boundary speeds are fixed: only scale when they are zero (the usual case)
        b.iter_mut().for_each(|x| *x *= scale);
        b[0] = b_start;
        b[points - 1] = b_end;
        acc = accel_of(&b);
    }
    let mut times = vec![0.0; points];
    for k in 0..intervals {
        let ds = d.grid[k + 1] - d.grid[k];
        let speed = b[k].sqrt() + b[k + 1].sqrt();
        if !(speed > 0.0) {
            return Err(TrajectoryError::Solver(format!(
                "the path speed vanishes on interval {k}"
            )));
        }
        times[k + 1] = times[k] + 2.0 * ds / speed;
    }
    Ok(ToppSolution {
        grid: d.grid.clone(),
        duration: times[points - 1],
        times,
        speed_squared: b,
        acceleration: acc,
        iterations: sol.iterations,
        feasibility_scale: scale,
    })
}

impl ToppSolution {
    /// How close each constraint comes to its bound on every interval (1 = active), at the
    /// constraint points of `scheme`.
    pub fn usage(
        &self,
        d: &PathDynamics,
        limits: &ToppLimits,
        scheme: Discretization,
    ) -> Vec<IntervalUsage> {
        let intervals = self.grid.len() - 1;
        let mut out =
            vec![IntervalUsage { torque: 0.0, velocity: 0.0, acceleration: 0.0 }; intervals];
        for r in constraint_rows(d, limits, scheme) {
            let v = (r.coef_a * self.acceleration[r.interval]
                + r.coef_b * self.speed_squared[r.point]
                + r.offset)
                .abs();
            let u = &mut out[r.interval];
            if r.kind == 0 {
                u.torque = u.torque.max(v);
            } else {
                u.acceleration = u.acceleration.max(v);
            }
        }
        let xmax = speed_bounds(d, limits);
        for (k, u) in out.iter_mut().enumerate() {
            for p in [k, k + 1] {
                if xmax[p].is_finite() {
                    u.velocity = u.velocity.max((self.speed_squared[p] / xmax[p]).sqrt());
                }
            }
        }
        out
    }

    /// The path parameter and its derivatives `(s, s', s'')` at time `t` (constant s'' on each
    /// interval).
    pub fn path_state(&self, t: f64) -> (f64, f64, f64) {
        let last = self.grid.len() - 1;
        let t = t.clamp(0.0, self.duration);
        let k = self.times.partition_point(|x| *x <= t).clamp(1, last) - 1;
        let tau = t - self.times[k];
        let sd = self.speed_squared[k].sqrt();
        let a = self.acceleration[k];
        let s = (self.grid[k] + sd * tau + 0.5 * a * tau * tau).min(self.grid[k + 1]);
        (s, sd + a * tau, a)
    }
}

/// A path followed with a parameterisation: `q(t) = q(s(t))`, `q' = q_s s'`,
/// `q'' = q_ss s'² + q_s s''` (the jerk is not defined: reported as 0).
pub struct ParameterizedTrajectory<'p> {
    /// The path.
    pub path: &'p dyn GeometricPath,
    /// The parameterisation.
    pub solution: ToppSolution,
}

impl JointTrajectory for ParameterizedTrajectory<'_> {
    fn dof(&self) -> usize {
        self.path.dof()
    }

    fn duration(&self) -> f64 {
        self.solution.duration
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        let n = self.path.dof();
        out.resize(n);
        let (s, sd, sdd) = self.solution.path_state(t);
        let (mut q, mut qs, mut qss) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.path.eval(s, &mut q, &mut qs, &mut qss);
        for j in 0..n {
            out.set(j, [q[j], qs[j] * sd, qss[j] * sd * sd + qs[j] * sdd, 0.0]);
        }
    }
}
