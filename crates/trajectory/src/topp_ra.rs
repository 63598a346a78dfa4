//! Time-optimal path parameterisation by reachability analysis: TOPP-RA, H. Pham and Q.-C. Pham,
//! "A new approach to time-optimal path parameterization based on reachability analysis", IEEE
//! T-RO 34(3), 2018. The same discretised problem as the SOCP of [`crate::topp::parameterize`]
//! (same grid, same [`Discretization`], same limits, same [`ToppSolution`]), solved by two sweeps
//! of tiny 2-variable linear programs instead of one interior-point solve.
//!
//! # The discretised problem (Pham & Pham, section II)
//!
//! On the grid `s_0 < ... < s_N`, the state is `x_i = s'(s_i)^2` and the control
//! `u_i = s''` on interval `i`, with the exact integration step `x_{i+1} = x_i + 2 Delta_i u_i`
//! (`Delta_i = s_{i+1} - s_i`). The torque rows of [`PathDynamics`],
//! `tau = m u + beta x + g` with `|tau_j| <= tau_max_j`, divided by the bound (as topp.rs does), and the
//! optional joint-acceleration rows `q_s u + q_ss x` are linear in `(u_i, x_i)` at the first end
//! of interval `i`, and in `(u_i, x_{i+1})` at its second end for the
//! [`Discretization::Interpolation`] scheme (TOPP-RA's "interpolation": the same `u_i` at both
//! ends). Joint velocity limits bound `x_i <= v_j^2 / q_s,j^2`, and `x_i >= 0`.
//!
//! Here each stage is written in the plane `(x_i, x_{i+1})` instead of `(u_i, x_i)`
//! (`u_i = (x_{i+1} - x_i) / (2 Delta_i)`: the same polygon under an invertible linear map). A row
//! `-1 <= P x_i + Q x_{i+1} + c <= 1` with `Q != 0` becomes a band between two parallel lines,
//! `sigma x_i + l <= x_{i+1} <= sigma x_i + h`; a row with `Q = 0` bounds `x_i` alone. So the stage
//! polygon is `{ (x, y) : x in [x_a, x_b], L(x) <= y <= U(x) }` with `L` the upper envelope of the
//! lower lines (convex) and `U` the lower envelope of the upper lines (concave).
//!
//! # Backward pass: controllable sets (Pham & Pham, section III, the "one-step set")
//!
//! `K_N = {x_N}` (the end speed squared); `K_i = Q_i(K_{i+1})`, the set of `x_i` for which some
//! admissible `u_i` puts `x_{i+1}` in `K_{i+1}`: an interval `[min x_i, max x_i]` over the stage
//! polygon with `y in K_{i+1}`, i.e. the two LPs "max / min x subject to stage i's constraints and
//! `x_{i+1} in K_{i+1}`". With `K_{i+1}` added as one more band of slope 0, both are the ends of
//! `{x in [x_a, x_b] : D(x) = U(x) - L(x) >= 0}`, `D` concave piecewise linear. Each is found
//! exactly by a walk over the constraint lines (a 1-D simplex on the projection): from `x_b`
//! (resp. `x_a`), if `D(x) < 0`, the active pair of lines (the upper line achieving `U`, the lower
//! one achieving `L`) overestimates `D` everywhere (`D <= upper - lower` for any pair), so no `x`
//! between the current one and the pair's crossing is feasible: step to the crossing and repeat;
//! if the pair does not close the gap in the walking direction, the stage is empty. Each step
//! takes a new pair (O(rows) per step, 1 to 3 steps typically); the result is the LP's exact
//! vertex, not an iterate to a tolerance. The LPs are the same ones TOPP-RA hands to Seidel's
//! algorithm; the walk uses the special objective (max / min of one variable) to solve them
//! without a general 2-D LP.
//!
//! # Forward pass (Pham & Pham, Algorithm 1, the greedy forward step)
//!
//! From `x_0` (the start speed squared, which must lie in `K_0`), each step takes the largest
//! admissible `u_i` that keeps `x_{i+1}` in `K_{i+1}`: with `x_i` fixed, `x_{i+1} = U(x_i)` (the
//! `K_{i+1}` band is one of the upper lines). Nothing is shaved off for numerical margin (the
//! Python `toppra` lowers each `x_{i+1}` by 1e-8): the profile sits on its limits to rounding.
//!
//! # Optimality
//!
//! The greedy profile is the optimum of the discretised problem when `U` does not decrease
//! left of every `x_i` it is evaluated at (for `U` concave: its left derivative at `x_i`, the
//! slope of the binding line, is >= 0). Proof by induction: any feasible profile has
//! `x'_{i+1} <= U_i(x'_i)`; with `x'_i <= x_i` and `U_i` non-decreasing there,
//! `x'_{i+1} <= U_i(x_i) = x_{i+1}`; the profile is pointwise the largest, and the traversal time
//! `sum 2 Delta_i / (sqrt x_i + sqrt x_{i+1})` decreases in every `x_i`. In that plane a torque
//! row has slope `1 - 2 Delta_i beta_j / m_j` at the first end of an interval and
//! `m_j / (m_j + 2 Delta_i beta_j)` at the second; they are negative only where
//! `|beta_j / m_j| > 1 / (2 Delta_i)`, near a zero-inertia point (`m_j = 0`); an acceleration
//! row likewise near a joint reversal (`q_s,j = 0`). There the greedy step overshoots: a high
//! `x_i`, then a dip (chattering), and the profile is slower than the grid optimum. On the random
//! Puma paths of the tests, by 4e-7 to 9e-4 (up to 3e-3 seen, mostly with collocation), while
//! the certified cases equal the SOCP's optimum to 1e-10. This is TOPP-RA's published forward
//! pass; its optimality argument needs that monotonicity, which holds as `Delta -> 0` away from
//! those points. [`ReachabilityPlanner::uncertified_steps`] counts the forward steps where the
//! certificate fails (0: the result is the optimum of the discretised problem).
//!
//! # Allocation
//!
//! [`ReachabilityPlanner`] owns the per-stage lines and the controllable sets;
//! [`ReachabilityPlanner::plan`] allocates nothing once the planner and the output have held a
//! problem of that size (only an error message allocates).

use crate::error::{Result, TrajectoryError};
use crate::topp::{
    Discretization, PathDynamics, ToppLimits, ToppOptions, ToppSolution, speed_bound,
};

/// The bound on `x = s'^2` used when no velocity limit bounds it: reaching it means that no
/// limit bounds the path speed on that stage (an error).
const X_CAP: f64 = 1e12;

/// Relative size, against the magnitudes of the terms, of the gap accepted at a vertex where the
/// walk can make no more progress in floating point (rounding, not a tolerance on the problem).
const ROUNDING: f64 = 1e-13;

/// One stage row in the `(x_i, x_{i+1}) = (x, y)` plane: `slope x + lower <= y <= slope x + upper`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Band {
    slope: f64,
    lower: f64,
    upper: f64,
}

impl Band {
    /// A row that does not involve `y` (its bound on `x` is kept apart).
    const FREE: Band = Band { slope: 0.0, lower: f64::NEG_INFINITY, upper: f64::INFINITY };
}

/// The envelopes `U(x)` and `L(x)` of a stage at one `x`, with the bands achieving them.
struct Envelope {
    upper: f64,
    lower: f64,
    upper_band: Band,
    lower_band: Band,
}

/// Evaluates `U(x)` and `L(x)` over `bands`; the last band (the `K_{i+1}` bounds, always finite)
/// starts both. Ties are broken towards the one-sided derivative in direction `dir` (`U`'s is the
/// smallest `dir * slope` among its active lines, `L`'s the largest).
fn envelope(bands: &[Band], x: f64, dir: f64) -> Envelope {
    let (last, rest) = bands.split_last().expect("a stage has its K band");
    let mut e = Envelope {
        upper: last.slope * x + last.upper,
        lower: last.slope * x + last.lower,
        upper_band: *last,
        lower_band: *last,
    };
    for b in rest {
        let sx = b.slope * x;
        let up = sx + b.upper;
        if up < e.upper || (up == e.upper && dir * b.slope < dir * e.upper_band.slope) {
            e.upper = up;
            e.upper_band = *b;
        }
        let lo = sx + b.lower;
        if lo > e.lower || (lo == e.lower && dir * b.slope > dir * e.lower_band.slope) {
            e.lower = lo;
            e.lower_band = *b;
        }
    }
    e
}

/// The first feasible `x` met walking from `from` towards `to` (`dir` = +1: rightwards, the
/// minimum; -1: leftwards, the maximum), i.e. one of the two stage LPs; `None` if there is none.
/// See the module documentation for why each step is exact.
fn walk(bands: &[Band], from: f64, to: f64, dir: f64, steps: &mut usize) -> Option<f64> {
    let mut x = from;
    // each step takes a new pair of lines: this bound is never reached in exact arithmetic
    for _ in 0..bands.len() * bands.len() + 2 {
        *steps += 1;
        let e = envelope(bands, x, dir);
        let gap = e.upper - e.lower;
        if gap >= 0.0 {
            return Some(x);
        }
        let (bu, bl) = (e.upper_band, e.lower_band);
        let rounding = ROUNDING
            * ((bu.slope * x).abs() + bu.upper.abs() + (bl.slope * x).abs() + bl.lower.abs());
        // the rate at which the pair's gap closes along dir
        let rate = dir * (bu.slope - bl.slope);
        if !(rate > 0.0) {
            return (gap >= -rounding).then_some(x);
        }
        // the pair's crossing
        let mut next = (bl.lower - bu.upper) / (bu.slope - bl.slope);
        if dir * (next - to) > 0.0 {
            next = to;
        }
        if !(dir * (next - x) > 0.0) {
            return (gap >= -rounding).then_some(x);
        }
        x = next;
    }
    let e = envelope(bands, x, dir);
    (e.upper >= e.lower - ROUNDING * (1.0 + e.upper.abs() + e.lower.abs())).then_some(x)
}

/// The workspace of the reachability-analysis parameterisation: the stage lines, the
/// controllable sets of the last plan. Allocate once, plan many times.
#[derive(Debug, Clone, Default)]
pub struct ReachabilityPlanner {
    /// Bands per stage (rows of one interval, plus the `K_{i+1}` band last).
    stride: usize,
    /// Stage-major bands, `stride` per stage.
    bands: Vec<Band>,
    /// The bounds on `x_i` alone per stage: `[0, x_max,i]` and the rows without `x_{i+1}`.
    x_range: Vec<(f64, f64)>,
    /// `K_0..K_N` of the last plan.
    controllable: Vec<(f64, f64)>,
    /// Line-pair evaluations of the last plan.
    steps: usize,
    /// Forward steps of the last plan bounded by a decreasing line.
    uncertified: usize,
}

impl ReachabilityPlanner {
    /// An empty planner (its buffers grow to the first problem's size).
    pub fn new() -> Self {
        Self::default()
    }

    /// A planner sized for `points` grid points and `dof` joints (with acceleration limits and
    /// the interpolation scheme, the largest case), so that `plan` never allocates up to that size.
    pub fn with_capacity(points: usize, dof: usize) -> Self {
        let stride = 4 * dof + 1;
        Self {
            stride: 0,
            bands: Vec::with_capacity(points.saturating_sub(1) * stride),
            x_range: Vec::with_capacity(points),
            controllable: Vec::with_capacity(points),
            steps: 0,
            uncertified: 0,
        }
    }

    /// The controllable sets `K_i = [min x_i, max x_i]` (`x = s'^2`) of the last successful plan,
    /// one per grid point: the squared path speeds from which the end state can still be reached
    /// within the limits.
    pub fn controllable_sets(&self) -> &[(f64, f64)] {
        &self.controllable
    }

    /// How many envelope evaluations (walk steps of the stage LPs, forward steps excluded) the
    /// last plan took: about 2 per LP when the first guess is the vertex.
    pub fn lp_steps(&self) -> usize {
        self.steps
    }

    /// The number of forward steps of the last plan whose largest `x_{i+1}` was set by a row
    /// that decreases with `x_i` (a line of negative slope in the `(x_i, x_{i+1})` plane). When it
    /// is 0, the profile is the exact optimum of the discretised problem (see "Optimality" in
    /// the module documentation); otherwise it can be slower than the optimum (the SOCP's): over
    /// 400 random Puma paths (`many_random_paths_match_the_socp` in tests/topp_ra.rs), 183
    /// had uncertified steps, and there the profile was a median 1.8e-4 and at the 90th
    /// percentile 0.77% slower, at worst 8.7% (on coarse grids).
    pub fn uncertified_steps(&self) -> usize {
        self.uncertified
    }

    /// Solves the time-optimal parameterisation (see the module documentation) into `out`,
    /// allocating nothing once `out` and `self` have held a problem of this size.
    ///
    /// The options are those of the SOCP: `discretization`, `start_speed` and `end_speed` are
    /// used; `tolerance`, `max_iterations` and `verbose` (clarabel's) are ignored. In `out`,
    /// `iterations` is 0 and `feasibility_scale` is 1 (the profile is not scaled: it sits on the
    /// limits to rounding).
    ///
    /// Errors: bad limits ([`TrajectoryError::InvalidLimit`]); a gravity torque above its bound,
    /// start/end speeds above the velocity bound, an empty controllable set or a start speed
    /// outside `K_0` ([`TrajectoryError::Infeasible`], naming the grid index); a stage whose speed
    /// no limit bounds ([`TrajectoryError::InvalidInput`]).
    pub fn plan(
        &mut self,
        d: &PathDynamics,
        limits: &ToppLimits,
        options: &ToppOptions,
        out: &mut ToppSolution,
    ) -> Result<()> {
        let points = d.len();
        check_inputs(d, limits, options)?;
        let intervals = points - 1;
        let (b_start, b_end) = (options.start_speed.powi(2), options.end_speed.powi(2));
        self.build_stages(d, limits, options.discretization)?;
        let first_bound = speed_bound(d, limits, 0);
        if b_start > first_bound {
            return Err(TrajectoryError::Infeasible(format!(
                "the start path speed {} exceeds the velocity bound {} at grid index 0",
                options.start_speed,
                first_bound.sqrt()
            )));
        }
        let last_bound = speed_bound(d, limits, intervals);
        if b_end > last_bound {
            return Err(TrajectoryError::Infeasible(format!(
                "the end path speed {} exceeds the velocity bound {} at grid index {intervals}",
                options.end_speed,
                last_bound.sqrt()
            )));
        }
        self.backward(b_end)?;
        let (lo, hi) = self.controllable[0];
        let margin = ROUNDING * (1.0 + hi);
        if b_start > hi + margin || b_start < lo - margin {
            return Err(TrajectoryError::Infeasible(format!(
                "the start speed squared {b_start} is not controllable: K_0 = [{lo}, {hi}] at grid \
                 index 0 (the end speed cannot be reached from it within the limits)"
            )));
        }
        self.forward(d, b_start, b_end, out)
    }

    /// The allocating form of [`plan`](Self::plan).
    pub fn solve(
        &mut self,
        d: &PathDynamics,
        limits: &ToppLimits,
        options: &ToppOptions,
    ) -> Result<ToppSolution> {
        let mut out = ToppSolution {
            grid: Vec::new(),
            speed_squared: Vec::new(),
            acceleration: Vec::new(),
            times: Vec::new(),
            duration: 0.0,
            iterations: 0,
            feasibility_scale: 1.0,
        };
        self.plan(d, limits, options, &mut out)?;
        Ok(out)
    }

    /// Writes every stage's bands and `x` bounds (the discretised constraints of topp.rs, in the
    /// `(x_i, x_{i+1})` plane).
    fn build_stages(
        &mut self,
        d: &PathDynamics,
        limits: &ToppLimits,
        scheme: Discretization,
    ) -> Result<()> {
        let n = d.dof();
        let points = d.len();
        let intervals = points - 1;
        let ends = match scheme {
            Discretization::Interpolation => 2,
            Discretization::Collocation => 1,
        };
        let rows = ends * n * if limits.max_acceleration.is_some() { 2 } else { 1 };
        self.stride = rows + 1;
        self.bands.clear();
        self.bands.resize(intervals * self.stride, Band::FREE);
        self.x_range.clear();
        self.x_range.resize(points, (0.0, 0.0));
        for k in 0..intervals {
            let ds = d.grid[k + 1] - d.grid[k];
            let bands = &mut self.bands[k * self.stride..(k + 1) * self.stride];
            let mut range = (0.0, speed_bound(d, limits, k));
            let mut slot = 0;
            for end in 0..ends {
                let p = k + end;
                for j in 0..n {
                    let i = p * n + j;
                    let t = limits.max_torque[j];
                    // torque row [Verscheure (7)], normalised by its bound as in topp.rs
                    let torque = (d.m[i] / t, d.beta[i] / t, d.g[i] / t);
                    let accel = limits.max_acceleration.as_ref().map(|a| {
                        let a = a[j];
                        (d.qs[i] / a, d.qss[i] / a, 0.0)
                    });
                    for (coef_a, coef_b, offset) in std::iter::once(torque).chain(accel) {
                        // coef_a u + coef_b x_p + offset with u = (y - x) / (2 ds)
                        let w = coef_a / (2.0 * ds);
                        let (px, qy) = if end == 0 { (coef_b - w, w) } else { (-w, coef_b + w) };
                        bands[slot] = row_band(px, qy, offset, &mut range);
                        slot += 1;
                    }
                }
            }
            if !(range.0 <= range.1) {
                return Err(TrajectoryError::Infeasible(format!(
                    "no path speed satisfies the limits at grid index {k} (s = {:.4}): x in [{}, {}]",
                    d.grid[k], range.0, range.1
                )));
            }
            self.x_range[k] = range;
        }
        self.x_range[intervals] = (0.0, speed_bound(d, limits, intervals));
        Ok(())
    }

    /// The backward pass: `K_N = {b_end}`, `K_i = Q_i(K_{i+1})` by the two stage LPs.
    fn backward(&mut self, b_end: f64) -> Result<()> {
        let intervals = self.x_range.len() - 1;
        self.controllable.clear();
        self.controllable.resize(intervals + 1, (0.0, 0.0));
        self.controllable[intervals] = (b_end, b_end);
        self.steps = 0;
        for k in (0..intervals).rev() {
            let (lo, hi) = self.controllable[k + 1];
            let bands = &mut self.bands[k * self.stride..(k + 1) * self.stride];
            bands[self.stride - 1] = Band { slope: 0.0, lower: lo, upper: hi };
            let bands = &*bands;
            let (xa, xb) = self.x_range[k];
            let start = xb.min(X_CAP);
            let empty = || {
                TrajectoryError::Infeasible(format!(
                    "the controllable set K_{k} is empty at grid index {k}: no admissible \
                     s''(s) from there keeps s'^2 at index {} within [{lo}, {hi}]",
                    k + 1
                ))
            };
            let top = walk(bands, start, xa, -1.0, &mut self.steps).ok_or_else(empty)?;
            if top >= X_CAP {
                return Err(TrajectoryError::InvalidInput(format!(
                    "no limit bounds the path speed at grid index {k}"
                )));
            }
            let bottom = walk(bands, xa, top, 1.0, &mut self.steps).ok_or_else(empty)?;
            self.controllable[k] = (bottom.min(top), top);
        }
        Ok(())
    }

    /// The forward pass: the greedy largest `x_{i+1}` within the stage and `K_{i+1}`.
    fn forward(
        &mut self,
        d: &PathDynamics,
        b_start: f64,
        b_end: f64,
        out: &mut ToppSolution,
    ) -> Result<()> {
        let points = d.len();
        let intervals = points - 1;
        out.grid.clear();
        out.grid.extend_from_slice(&d.grid);
        out.speed_squared.clear();
        out.speed_squared.resize(points, 0.0);
        out.acceleration.clear();
        out.acceleration.resize(intervals, 0.0);
        out.times.clear();
        out.times.resize(points, 0.0);
        let b = &mut out.speed_squared;
        b[0] = b_start;
        self.uncertified = 0;
        for k in 0..intervals {
            let bands = &self.bands[k * self.stride..(k + 1) * self.stride];
            // dir = -1: on ties, the line that stays active to the left (U's left derivative)
            let e = envelope(bands, b[k], -1.0);
            if e.upper_band.slope < 0.0 {
                self.uncertified += 1;
            }
            let slack = 1e-9 * (1.0 + e.upper.abs() + e.lower.abs());
            if !(e.upper >= e.lower - slack) {
                return Err(TrajectoryError::Solver(format!(
                    "the forward pass left the controllable set at grid index {k} (s'^2 = {}, \
                     K = [{}, {}])",
                    b[k], self.controllable[k].0, self.controllable[k].1
                )));
            }
            b[k + 1] = e.upper.max(0.0);
        }
        b[intervals] = b_end;
        for k in 0..intervals {
            let ds = d.grid[k + 1] - d.grid[k];
            // as in topp.rs: a from b, so that x_{i+1} = x_i + 2 Delta_i u_i holds exactly
            out.acceleration[k] = (b[k + 1] - b[k]) / (2.0 * ds);
            let speed = b[k].sqrt() + b[k + 1].sqrt();
            if !(speed > 0.0) {
                return Err(TrajectoryError::Infeasible(format!(
                    "the path speed vanishes on interval {k} (grid indices {k} and {})",
                    k + 1
                )));
            }
            out.times[k + 1] = out.times[k] + 2.0 * ds / speed;
        }
        out.duration = out.times[intervals];
        out.iterations = 0;
        out.feasibility_scale = 1.0;
        Ok(())
    }
}

/// The band of the row `-1 <= px x + qy y + offset <= 1`, or [`Band::FREE`] with the row's bound
/// put into `range` when `qy = 0`.
fn row_band(px: f64, qy: f64, offset: f64, range: &mut (f64, f64)) -> Band {
    if qy != 0.0 {
        let inv = 1.0 / qy;
        let (c1, c2) = ((-1.0 - offset) * inv, (1.0 - offset) * inv);
        return Band { slope: -px * inv, lower: c1.min(c2), upper: c1.max(c2) };
    }
    if px != 0.0 {
        let (c1, c2) = ((-1.0 - offset) / px, (1.0 - offset) / px);
        range.0 = range.0.max(c1.min(c2));
        range.1 = range.1.min(c1.max(c2));
    } else if offset.abs() > 1.0 {
        range.1 = f64::NEG_INFINITY;
    }
    Band::FREE
}

/// The checks of topp.rs's `parameterize` (limits, boundary speeds, gravity torques), plus the
/// consistency of the path coefficients' lengths.
fn check_inputs(d: &PathDynamics, limits: &ToppLimits, options: &ToppOptions) -> Result<()> {
    let (n, points) = (d.dof(), d.len());
    let len = points * n;
    if points < 2
        || [&d.q, &d.qs, &d.qss, &d.m, &d.beta, &d.g].iter().any(|v| v.len() != len)
        || d.grid.windows(2).any(|w| !(w[1] > w[0]))
    {
        return Err(TrajectoryError::InvalidInput(
            "the path dynamics need >= 2 strictly increasing grid points and dof values per point"
                .into(),
        ));
    }
    crate::topp::check_problem(d, limits, options)
}

/// Solves the time-optimal parameterisation by reachability analysis with a fresh
/// [`ReachabilityPlanner`] (the allocating form; see [`ReachabilityPlanner::plan`]).
pub fn parameterize(
    d: &PathDynamics,
    limits: &ToppLimits,
    options: &ToppOptions,
) -> Result<ToppSolution> {
    ReachabilityPlanner::new().solve(d, limits, options)
}
