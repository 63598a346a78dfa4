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
//!
//! # Screening (what makes it fast)
//!
//! Of the `2 x dof` two-sided rows per interval, one or two bind at the optimum, and on a
//! velocity-limited stretch `b_k = xmax_k` is a constant. The reachability analysis of
//! [`crate::topp_ra`] (tens of microseconds) gives a profile at or near the optimum (the optimum
//! itself where it is certified; over 400 random Puma paths otherwise a median 2e-4 and at worst
//! 9% slower, on coarse grids). So the first SOCP gets only the row sides within a normalised
//! slack of 0.1 of their bound on that profile, and takes the points where it sits on its
//! velocity bound as constants (their `b`, `c` and, between two of them, `d` leave the
//! problem). On the Puma benchmark path that is 87 of 2376 row sides and 130 of 295 variables.
//! The result is certified for the full problem:
//! - every left-out row holds (the optimum of a relaxation that is feasible is optimal);
//! - every fixed point's velocity bound has a non-negative multiplier, computed from the KKT
//!   stationarity in `b_k` with clarabel's row duals (so the restriction lost nothing).
//!
//! If either fails, the SOCP is solved again: a wrong multiplier sign releases the fixed points,
//! a violated row adds the row sides near that solution (a cutting-plane step); after four
//! screened solves, under every row.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use kinesight_robot::{DynamicsOptions, Robot};

use crate::error::{Result, TrajectoryError, check_finite, check_positive};
use crate::sample::{JointSample, JointTrajectory};
use crate::spline::{CubicSpline, EndCondition};
use crate::topp_ra::ReachabilityPlanner;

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
    /// clarabel's iterations, summed over the solves of [`parameterize`] (one, unless the
    /// screened problem was not certified).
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
                    "the gravity torque of joint index {j} ({:.3} N m) exceeds its bound {} at grid \
                     index {k} (s = {s:.4})",
                    d.g[k * n + j],
                    limits.max_torque[j],
                )));
            }
        }
    }
    Ok(())
}

/// The velocity bound on `b` at grid point `k`: `min_j v_j² / q_s,j²` (infinity where no joint
/// moves or without velocity limits).
pub(crate) fn speed_bound(d: &PathDynamics, limits: &ToppLimits, k: usize) -> f64 {
    let n = d.dof;
    let mut bound = f64::INFINITY;
    if let Some(v) = &limits.max_velocity {
        for (&vj, &qs) in v.iter().zip(&d.qs[k * n..(k + 1) * n]) {
            if qs != 0.0 {
                bound = bound.min(vj * vj / (qs * qs));
            }
        }
    }
    bound
}

/// [`speed_bound`] at every grid point.
fn speed_bounds(d: &PathDynamics, limits: &ToppLimits) -> Vec<f64> {
    (0..d.grid.len()).map(|k| speed_bound(d, limits, k)).collect()
}

/// The value `coef_a a_k + coef_b b_p + offset` of a row on a profile (`a` from `b`).
fn row_value(d: &PathDynamics, r: &Row, b: &[f64]) -> f64 {
    let k = r.interval;
    let a = (b[k + 1] - b[k]) / (2.0 * (d.grid[k + 1] - d.grid[k]));
    r.coef_a * a + r.coef_b * b[r.point] + r.offset
}

/// The constraints of one SOCP solve.
#[derive(Default)]
struct Screened {
    /// Row sides `sign * value <= 1`.
    sides: Vec<(Row, f64)>,
    /// Per row (in the order of `constraint_rows`), whether its upper and lower sides are
    /// among `sides`.
    kept: Vec<[bool; 2]>,
    /// Inner grid points whose velocity bound `b_k <= xmax_k` is a constraint.
    speed_points: Vec<usize>,
    /// Inner grid points whose `b_k` is fixed at its velocity bound `xmax_k`: a restriction,
    /// which the dual check of [`solve_socp`] certifies.
    fixed: Vec<usize>,
}

/// The constraint sides whose normalised slack is below `margin` on any of `profiles` (`b` per
/// grid point; all sides for an infinite margin) and the velocity bounds within `margin`
/// (relative) of any; with `fix`, the inner points where the first profile sits on its velocity
/// bound are fixed there instead.
fn screen(
    rows: &[Row],
    xmax: &[f64],
    d: &PathDynamics,
    profiles: &[&[f64]],
    margin: f64,
    fix: bool,
) -> Screened {
    let mut out = Screened::default();
    for r in rows {
        // the smallest slack of each side over the profiles
        let (mut upper, mut lower) = (f64::INFINITY, f64::INFINITY);
        for b in profiles {
            let v = row_value(d, r, b);
            upper = upper.min(1.0 - v);
            lower = lower.min(1.0 + v);
        }
        out.kept.push([upper < margin, lower < margin]);
        for (sign, slack) in [(1.0, upper), (-1.0, lower)] {
            if slack < margin {
                out.sides.push((*r, sign));
            }
        }
    }
    for k in (1..xmax.len() - 1).filter(|&k| xmax[k].is_finite()) {
        if fix && profiles[0][k] >= (1.0 - 1e-9) * xmax[k] {
            out.fixed.push(k);
        } else if profiles.iter().any(|b| b[k] > (1.0 - margin) * xmax[k]) {
            out.speed_points.push(k);
        }
    }
    out
}

/// The largest violation by the profile `b` of a constraint that the SOCP of `screened` did
/// not impose: normalised rows, how far `|value|` exceeds 1; velocity, how far `b / xmax`
/// exceeds 1; 0 when none is violated. A kept side between two known points (ends or fixed)
/// has no variable, so it is checked here too; the other kept sides are the solver's to meet
/// (to its tolerance; the final scaling absorbs the rest).
fn left_out_violation(
    rows: &[Row],
    xmax: &[f64],
    d: &PathDynamics,
    b: &[f64],
    screened: &Screened,
) -> f64 {
    let last = b.len() - 1;
    let mut known = vec![false; b.len()];
    known[0] = true;
    known[last] = true;
    for &k in &screened.fixed {
        known[k] = true;
    }
    let mut worst: f64 = 0.0;
    for (r, kept) in rows.iter().zip(&screened.kept) {
        let imposed = !(known[r.interval] && known[r.interval + 1]);
        let v = row_value(d, r, b);
        for (excess, kept) in [(v - 1.0, kept[0]), (-v - 1.0, kept[1])] {
            if excess > worst && !(kept && imposed) {
                worst = excess;
            }
        }
    }
    let mut imposed = known;
    for &k in &screened.speed_points {
        imposed[k] = true;
    }
    for k in (1..last).filter(|&k| !imposed[k]) {
        worst = worst.max(b[k] / xmax[k] - 1.0);
    }
    worst
}

/// Rows kept in the first solves: those within this normalised slack of their bound on the
/// reachability profile. Where that profile is certified it is the optimum, so the rows that
/// bind are among them with a wide margin; where it is not, the cutting-plane rounds add the
/// rows it missed.
const SCREEN_MARGIN: f64 = 0.1;

/// Screened solves (the first, then releases of the fixed points and cutting-plane steps)
/// before solving under every row.
const SCREEN_ROUNDS: usize = 4;

/// How far a screened solution may exceed a left-out constraint before a fuller problem is
/// solved instead (about the interior-point tolerance).
const SCREEN_VIOLATION: f64 = 1e-7;

/// How negative the multiplier of a fixed velocity bound may be, relative to the traversal
/// time's derivative at that point, before the point is released (interior-point duals are
/// accurate to about the solver tolerance).
const DUAL_TOLERANCE: f64 = 1e-6;

/// One SOCP solve.
struct SocpSolution {
    /// `b` at every grid point.
    b: Vec<f64>,
    /// clarabel's iterations.
    iterations: u32,
    /// The most negative multiplier of a fixed velocity bound, relative (0 if none).
    dual_violation: f64,
}

/// Solves the SOCP of the module documentation under the constraints of `screened`, with the
/// velocity-bound points of `screened.fixed` as constants, and checks that fixing them was
/// optimal: `mu_k = -(dT/db_k + sum_r z_r dg_r/db_k) >= 0` at each, the multiplier the
/// velocity bound would need for the KKT conditions of the full problem to hold (stationarity
/// in `b_k`, with clarabel's row duals `z_r`).
fn solve_socp(
    d: &PathDynamics,
    screened: &Screened,
    xmax: &[f64],
    options: &ToppOptions,
) -> Result<SocpSolution> {
    let points = d.grid.len();
    let intervals = points - 1;
    let ds = |k: usize| d.grid[k + 1] - d.grid[k];
    // The known b: the ends and the fixed points. The rest are variables: b_k and c_k
    // (c_k <= sqrt(b_k)) per free point, d_k per interval with a free end. Keeping the ends as
    // variables would pin cone points to the cone boundary and stall the interior-point method.
    // a_k is eliminated: a_k = (b_{k+1} - b_k) / (2 ds_k).
    let mut known = vec![None; points];
    known[0] = Some(options.start_speed.powi(2));
    known[points - 1] = Some(options.end_speed.powi(2));
    for &k in &screened.fixed {
        known[k] = Some(xmax[k]);
    }
    let free: Vec<usize> = (0..points).filter(|&k| known[k].is_none()).collect();
    let mut ib = vec![usize::MAX; points];
    for (i, &k) in free.iter().enumerate() {
        ib[k] = i;
    }
    let ic = |k: usize| free.len() + ib[k];
    let mut id = vec![usize::MAX; intervals];
    let mut nvars = 2 * free.len();
    for k in 0..intervals {
        if known[k].is_none() || known[k + 1].is_none() {
            id[k] = nvars;
            nvars += 1;
        }
    }
    let mut m = Triplets::default();
    // b <= xmax (b >= 0 follows from c_k² <= b_k)
    for &k in &screened.speed_points {
        m.row(&[(ib[k], 1.0)], xmax[k]);
    }
    let speed_rows = m.rows;
    // sign (coef_a (b_{k+1} - b_k)/(2 ds) + coef_b b_p + offset) <= 1; the sides on known
    // points only are left to the check of the result
    let mut side_rows = Vec::with_capacity(screened.sides.len());
    for (s, (r, sign)) in screened.sides.iter().enumerate() {
        let k = r.interval;
        let w = r.coef_a / (2.0 * ds(k));
        let terms = [(k + 1, w), (k, -w), (r.point, r.coef_b)];
        let mut entries = [(0, 0.0); 3];
        let mut count = 0;
        let mut rhs = 1.0 - sign * r.offset;
        for &(p, coef) in &terms {
            match known[p] {
                Some(value) => rhs -= sign * coef * value,
                None => {
                    entries[count] = (ib[p], sign * coef);
                    count += 1;
                }
            }
        }
        if count > 0 {
            m.row(&entries[..count], rhs);
            side_rows.push(s);
        }
    }
    let nonneg_rows = m.rows;
    // (b_k + 1, 2 c_k, b_k - 1) for c_k² <= b_k
    for &k in &free {
        m.row(&[(ib[k], -1.0)], 1.0);
        m.row(&[(ic(k), -2.0)], 0.0);
        m.row(&[(ib[k], -1.0)], -1.0);
    }
    // (e + d, 2, e - d), e = c_k + c_{k+1}, for d_k e >= 1
    let mut time_cones = 0;
    for k in (0..intervals).filter(|&k| id[k] != usize::MAX) {
        let mut constant = 0.0;
        let mut entries = [(0, 0.0); 3];
        let mut count = 0;
        for p in [k, k + 1] {
            match known[p] {
                Some(value) => constant += value.sqrt(),
                None => {
                    entries[count] = (ic(p), -1.0);
                    count += 1;
                }
            }
        }
        entries[count] = (id[k], -1.0);
        m.row(&entries[..count + 1], constant);
        m.row(&[], 2.0);
        entries[count] = (id[k], 1.0);
        m.row(&entries[..count + 1], constant);
        time_cones += 1;
    }
    // The objective in units of the mean grid step: coefficients of order 1 instead of 2 / N,
    // which took 21 iterations instead of 17 on the torque-limited Puma path (the duals scale
    // with it, and are scaled back for the check below).
    let objective_scale = intervals as f64 / (d.grid[points - 1] - d.grid[0]);
    let mut b: Vec<f64> = known.iter().map(|v| v.unwrap_or(0.0)).collect();
    let mut iterations = 0;
    let mut z = Vec::new();
    if nvars > 0 {
        let a = CscMatrix::new_from_triplets(m.rows, nvars, m.i, m.j, m.v);
        let p = CscMatrix::zeros((nvars, nvars));
        let mut q = vec![0.0; nvars];
        for k in (0..intervals).filter(|&k| id[k] != usize::MAX) {
            q[id[k]] = 2.0 * ds(k) * objective_scale;
        }
        let mut cones = vec![SupportedConeT::NonnegativeConeT(nonneg_rows)];
        cones.extend(std::iter::repeat_n(
            SupportedConeT::SecondOrderConeT(3),
            free.len() + time_cones,
        ));
        let settings = DefaultSettings {
            verbose: options.verbose,
            tol_gap_abs: options.tolerance,
            tol_gap_rel: options.tolerance,
            tol_feas: options.tolerance,
            max_iter: options.max_iterations,
            // The rows are normalised by their bounds and b is of order 1: the residuals meet
            // the tolerance without refinement, which took 40% of the solve, nor equilibration,
            // which took 10% and one more iteration (measured on the Puma benchmark path).
            iterative_refinement_enable: false,
            equilibrate_enable: false,
            // No row has an infinite bound: nothing to presolve.
            presolve_enable: false,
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
        for &k in &free {
            b[k] = sol.x[ib[k]].max(0.0);
        }
        iterations = sol.iterations;
        z = sol.z[speed_rows..nonneg_rows].iter().map(|z| z / objective_scale).collect();
    }
    let mut dual_violation: f64 = 0.0;
    if !screened.fixed.is_empty() {
        // dT/db_k for T = sum 2 ds_k / (sqrt b_k + sqrt b_{k+1}), then + sum_r z_r dg_r/db_k
        let mut time_gradient = vec![0.0; points];
        for k in 0..intervals {
            let (u, v) = (b[k].sqrt(), b[k + 1].sqrt());
            let f = -ds(k) / ((u + v) * (u + v));
            if u > 0.0 {
                time_gradient[k] += f / u;
            }
            if v > 0.0 {
                time_gradient[k + 1] += f / v;
            }
        }
        let mut gradient = time_gradient.clone();
        for (&s, &zr) in side_rows.iter().zip(&z) {
            let (r, sign) = &screened.sides[s];
            let w = r.coef_a / (2.0 * ds(r.interval));
            gradient[r.interval + 1] += zr * sign * w;
            gradient[r.interval] -= zr * sign * w;
            gradient[r.point] += zr * sign * r.coef_b;
        }
        for &k in &screened.fixed {
            // mu_k = -gradient[k] must be >= 0
            dual_violation = dual_violation.max(gradient[k] / time_gradient[k].abs());
        }
    }
    Ok(SocpSolution { b, iterations, dual_violation })
}

/// Solves the time-optimal parameterisation SOCP (see the module documentation).
///
/// The reachability analysis of [`crate::topp_ra`] runs first (microseconds): it checks the
/// problem, names the grid index of an infeasibility, and its near-optimal profile says which
/// constraints can bind. The SOCP is solved under those (about a tenth of all), with the points
/// where that profile sits on its velocity bound fixed there. The result is then certified
/// against the full problem: every constraint it left out holds, and every fixed velocity bound
/// has the multiplier sign the KKT conditions need. If not, the SOCP is solved again: without
/// the fixed points if a multiplier had the wrong sign, with the rows near its last solution
/// added if a left-out row was violated (four solves at most), and at last under every row.
/// Either way the result is the optimum of the full problem.
///
/// Errors: bad limits ([`TrajectoryError::InvalidLimit`]); a gravity torque above its bound at
/// some grid point, start/end speeds above the velocity bound or no feasible parameterisation
/// ([`TrajectoryError::Infeasible`]); a stage no limit bounds ([`TrajectoryError::InvalidInput`]);
/// a solver status other than solved ([`TrajectoryError::Solver`]).
pub fn parameterize(
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
) -> Result<ToppSolution> {
    if d.grid.len() < 3 {
        return Err(TrajectoryError::InvalidInput("the grid needs at least 3 points".into()));
    }
    let reference = ReachabilityPlanner::new().solve(d, limits, options)?;
    parameterize_near(d, limits, options, &reference.speed_squared)
}

/// [`parameterize`] with the constraints screened on the profile `reference` (`b` per grid
/// point), whatever its quality: a poor one only costs the fuller solves.
fn parameterize_near(
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
    reference: &[f64],
) -> Result<ToppSolution> {
    let points = d.grid.len();
    let intervals = points - 1;
    let xmax = speed_bounds(d, limits);
    let (b_start, b_end) = (options.start_speed.powi(2), options.end_speed.powi(2));
    let rows = constraint_rows(d, limits, options.discretization);
    // Rounds, each certified or followed by the next: the screened problem with the points
    // fixed; a fixed bound with a multiplier of the wrong sign releases them all; a violated
    // left-out row adds the sides near that solution (a cutting-plane step). An unsolvable
    // relaxation (too few rows: unbounded), or no certificate in SCREEN_ROUNDS rounds, leads to
    // the full problem.
    let mut profiles: Vec<Vec<f64>> = vec![reference.to_vec()];
    let mut fix = true;
    let mut iterations = 0;
    let mut found = None;
    for _ in 0..SCREEN_ROUNDS {
        let views: Vec<&[f64]> = profiles.iter().map(Vec::as_slice).collect();
        let screened = screen(&rows, &xmax, d, &views, SCREEN_MARGIN, fix);
        let Ok(s) = solve_socp(d, &screened, &xmax, options) else { break };
        iterations += s.iterations;
        let multipliers_hold = s.dual_violation <= DUAL_TOLERANCE;
        let feasible = left_out_violation(&rows, &xmax, d, &s.b, &screened) <= SCREEN_VIOLATION;
        if multipliers_hold && feasible {
            found = Some(s.b);
            break;
        }
        fix &= multipliers_hold;
        if !feasible {
            profiles.push(s.b);
        }
    }
    let mut b = match found {
        Some(b) => b,
        None => {
            let all = screen(&rows, &xmax, d, &[reference], f64::INFINITY, false);
            let s = solve_socp(d, &all, &xmax, options)?;
            iterations += s.iterations;
            s.b
        }
    };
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
        iterations,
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

#[cfg(test)]
#[path = "../tests/common/topp_problems.rs"]
mod topp_problems;

#[cfg(test)]
mod tests {
    use super::topp_problems::{puma_limits, puma_path, random_problem};
    use super::*;
    use kinesight_robot::description;

    /// The benchmark problem (velocity limits scaled), 100 points.
    fn puma(velocity_scale: f64) -> (PathDynamics, ToppLimits) {
        let robot = description::load("puma560").unwrap();
        let d = PathDynamics::compute(&robot, &puma_path(), 100).unwrap();
        (d, puma_limits(Some(velocity_scale)))
    }

    fn duration(d: &PathDynamics, b: &[f64]) -> f64 {
        (0..b.len() - 1)
            .map(|k| 2.0 * (d.grid[k + 1] - d.grid[k]) / (b[k].sqrt() + b[k + 1].sqrt()))
            .sum()
    }

    /// The SOCP under every row and velocity bound, nothing fixed: the reference optimum.
    fn full(d: &PathDynamics, limits: &ToppLimits, options: &ToppOptions) -> Vec<f64> {
        let xmax = speed_bounds(d, limits);
        let rows = constraint_rows(d, limits, options.discretization);
        let all = screen(&rows, &xmax, d, &[&vec![0.0; d.len()]], f64::INFINITY, false);
        solve_socp(d, &all, &xmax, options).unwrap().b
    }

    #[test]
    fn the_screened_solve_is_certified_on_the_benchmark_path() {
        for scale in [1.0, 1.5] {
            for scheme in [Discretization::Interpolation, Discretization::Collocation] {
                let (d, limits) = puma(scale);
                let options = ToppOptions { discretization: scheme, ..ToppOptions::default() };
                let reference = ReachabilityPlanner::new().solve(&d, &limits, &options).unwrap();
                let xmax = speed_bounds(&d, &limits);
                let rows = constraint_rows(&d, &limits, scheme);
                let screened =
                    screen(&rows, &xmax, &d, &[&reference.speed_squared], SCREEN_MARGIN, true);
                let s = solve_socp(&d, &screened, &xmax, &options).unwrap();
                let label = format!("velocity x{scale}, {scheme:?}");
                assert!(s.dual_violation <= DUAL_TOLERANCE, "{label}: {}", s.dual_violation);
                let violation = left_out_violation(&rows, &xmax, &d, &s.b, &screened);
                assert!(violation <= SCREEN_VIOLATION, "{label}: {violation}");
                let (t, t_full) = (duration(&d, &s.b), duration(&d, &full(&d, &limits, &options)));
                assert!((t / t_full - 1.0).abs() < 1e-8, "{label}: {t} vs {t_full}");
                println!(
                    "{label}: {} of {} row sides, {} fixed points; T = {t:.9} s (full {t_full:.9})",
                    screened.sides.len(),
                    2 * rows.len(),
                    screened.fixed.len()
                );
                if scale == 1.0 {
                    assert!(screened.fixed.len() > 40, "{label}");
                }
            }
        }
    }

    #[test]
    fn any_reference_profile_gives_the_full_optimum() {
        let (d, limits) = puma(1.0);
        let options = ToppOptions::default();
        let t_full = duration(&d, &full(&d, &limits, &options));
        let ra = ReachabilityPlanner::new().solve(&d, &limits, &options).unwrap().speed_squared;
        let xmax = speed_bounds(&d, &limits);
        let references: [(&str, Vec<f64>); 3] = [
            // no row near its bound, no fixed point: the relaxation is unbounded
            ("zero", vec![0.0; d.len()]),
            // every point fixed at its velocity bound: infeasible
            ("velocity bounds", xmax.clone()),
            // rows screened at the wrong speeds
            ("half", ra.iter().map(|b| 0.5 * b).collect()),
        ];
        for (label, reference) in references {
            let sol = parameterize_near(&d, &limits, &options, &reference).unwrap();
            assert!((sol.duration / t_full - 1.0).abs() < 1e-8, "{label}: {}", sol.duration);
            assert!(sol.feasibility_scale > 1.0 - 1e-6, "{label}");
        }
    }

    #[test]
    fn the_certificate_is_never_wrong_and_the_dual_check_can_fire() {
        use rand::SeedableRng;
        let robot = description::load("puma560").unwrap();
        // the random problems of tests/topp_ra.rs (same seed and draws)
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2018);
        let (mut certified, mut rejected) = (0, 0);
        for case in 0..20 {
            let (d, limits, options, _) = random_problem(&mut rng, &robot, case);
            let reference = ReachabilityPlanner::new().solve(&d, &limits, &options).unwrap();
            let xmax = speed_bounds(&d, &limits);
            let rows = constraint_rows(&d, &limits, options.discretization);
            let t_full = duration(&d, &full(&d, &limits, &options));
            for fix in [true, false] {
                let screened =
                    screen(&rows, &xmax, &d, &[&reference.speed_squared], SCREEN_MARGIN, fix);
                let Ok(s) = solve_socp(&d, &screened, &xmax, &options) else { continue };
                let t = duration(&d, &s.b);
                let feasible =
                    left_out_violation(&rows, &xmax, &d, &s.b, &screened) <= SCREEN_VIOLATION;
                let label = format!("case {case}, fix {fix}: T = {t:.9} s, full {t_full:.9} s");
                if feasible && s.dual_violation <= DUAL_TOLERANCE {
                    assert!((t / t_full - 1.0).abs() < 1e-8, "{label}");
                    certified += 1;
                } else if feasible {
                    // a feasible restriction the check rejects: here it is slower
                    println!("{label}: rejected (dual {:.2e})", s.dual_violation);
                    assert!(t > t_full * (1.0 + 1e-6), "{label}");
                    rejected += 1;
                }
            }
        }
        println!("{certified} certified solves, {rejected} rejected by the dual check");
        assert!(certified >= 30 && rejected >= 1, "{certified} {rejected}");
    }
}
