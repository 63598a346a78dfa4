//! Online, time-optimal, jerk-limited trajectory generation: from any current state (position,
//! velocity, acceleration) of each degree of freedom to any target state, under velocity,
//! acceleration and jerk limits (directional: min and max), with optional position limits, all
//! degrees of freedom synchronised to one duration, optionally through waypoints. This is the
//! problem Ruckig (Berscheid & Kröger, RSS 2021) solves; the method here is our own
//! (see `one_dof`): the feasible durations of each degree of freedom are found from the
//! extremal (maximum- and minimum-displacement) motions, and a synchronised degree of freedom
//! follows the convex blend of its two extremal motions of the common duration.
//!
//! * Time optimality: the limiting degree of freedom follows its unique time-optimal profile;
//!   the common duration is the smallest one feasible for every degree of freedom (the "blocked
//!   intervals" of durations some degree of freedom cannot take are skipped).
//! * Limits: states violating the velocity or acceleration limits are first braked back into
//!   them (as Ruckig does); from then on every limit holds (to rounding) by convexity.
//! * No jitter: [`OnlineGenerator`] continues its current trajectory when the input it is given
//!   is the state it predicted (the usual `output -> input` loop), so replanning at every cycle
//!   reproduces the same remaining motion exactly; it replans only when the target, the limits
//!   or the state change.
//! * Waypoints: [`Planner::plan`] with `OtgInput::waypoints` plans through intermediate positions
//!   with heuristic pass-through velocities refined by a few golden-section sweeps (not
//!   time-optimal over the whole path: Ruckig keeps that to its commercial version).
//!
//! Planning allocates nothing once a [`Planner`] and a [`JerkLimitedTrajectory`] exist (waypoint
//! plans allocate one segment per waypoint the first time).

mod one_dof;
mod phases;
mod roots;

use one_dof::{Oriented, brake};
use phases::Phases;

use crate::error::{Result, TrajectoryError};
use crate::sample::{JointSample, JointTrajectory};

/// The limits of one degree of freedom. The minima default to minus the maxima
/// ([`DofLimits::symmetric`]); positions are unbounded by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DofLimits {
    /// Upper velocity bound, > 0.
    pub max_velocity: f64,
    /// Lower velocity bound, < 0.
    pub min_velocity: f64,
    /// Upper acceleration bound, > 0.
    pub max_acceleration: f64,
    /// Lower acceleration bound, < 0.
    pub min_acceleration: f64,
    /// Jerk bound (symmetric), > 0.
    pub max_jerk: f64,
    /// Lower position bound (may be -infinity).
    pub min_position: f64,
    /// Upper position bound (may be +infinity).
    pub max_position: f64,
}

impl DofLimits {
    /// Symmetric velocity, acceleration and jerk limits, no position limits.
    pub fn symmetric(velocity: f64, acceleration: f64, jerk: f64) -> Self {
        Self {
            max_velocity: velocity,
            min_velocity: -velocity,
            max_acceleration: acceleration,
            min_acceleration: -acceleration,
            max_jerk: jerk,
            min_position: f64::NEG_INFINITY,
            max_position: f64::INFINITY,
        }
    }

    /// The same limits with position bounds.
    pub fn with_position(mut self, min: f64, max: f64) -> Self {
        self.min_position = min;
        self.max_position = max;
        self
    }

    fn check(&self, index: usize) -> Result<()> {
        let bad = |what: &'static str, value: f64, problem: &'static str| {
            Err(TrajectoryError::InvalidLimit { what, index, value, problem })
        };
        let positive = "must be finite and > 0";
        let negative = "must be finite and < 0";
        if !(self.max_velocity.is_finite() && self.max_velocity > 0.0) {
            return bad("max_velocity", self.max_velocity, positive);
        }
        if !(self.min_velocity.is_finite() && self.min_velocity < 0.0) {
            return bad("min_velocity", self.min_velocity, negative);
        }
        if !(self.max_acceleration.is_finite() && self.max_acceleration > 0.0) {
            return bad("max_acceleration", self.max_acceleration, positive);
        }
        if !(self.min_acceleration.is_finite() && self.min_acceleration < 0.0) {
            return bad("min_acceleration", self.min_acceleration, negative);
        }
        if !(self.max_jerk.is_finite() && self.max_jerk > 0.0) {
            return bad("max_jerk", self.max_jerk, positive);
        }
        if self.min_position.is_nan() || self.max_position.is_nan() {
            return bad("position limits", f64::NAN, "must not be NaN");
        }
        if !(self.min_position < self.max_position) {
            return bad("min_position", self.min_position, "must be below max_position");
        }
        Ok(())
    }
}

/// Position, velocity and acceleration of one degree of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DofState {
    /// Position.
    pub position: f64,
    /// Velocity.
    pub velocity: f64,
    /// Acceleration.
    pub acceleration: f64,
}

impl DofState {
    /// A state.
    pub fn new(position: f64, velocity: f64, acceleration: f64) -> Self {
        Self { position, velocity, acceleration }
    }

    /// At rest at `position`.
    pub fn at_rest(position: f64) -> Self {
        Self { position, velocity: 0.0, acceleration: 0.0 }
    }

    fn close_to(&self, other: &DofState, tolerance: f64) -> bool {
        let near = |a: f64, b: f64| (a - b).abs() <= tolerance * (1.0 + a.abs().max(b.abs()));
        near(self.position, other.position)
            && near(self.velocity, other.velocity)
            && near(self.acceleration, other.acceleration)
    }
}

/// The input of a plan: current and target states and limits of each degree of freedom.
#[derive(Debug, PartialEq)]
pub struct OtgInput {
    /// The current state of each degree of freedom.
    pub current: Vec<DofState>,
    /// The target state of each degree of freedom.
    pub target: Vec<DofState>,
    /// The limits of each degree of freedom.
    pub limits: Vec<DofLimits>,
    /// Intermediate positions to pass through (one vector of `dof` positions each), in order.
    pub waypoints: Vec<Vec<f64>>,
    /// The trajectory lasts at least this long (s). Default 0.
    pub minimum_duration: f64,
    /// When set, the duration is a multiple of this period (s), e.g. the control cycle.
    pub duration_discretization: Option<f64>,
}

impl Clone for OtgInput {
    fn clone(&self) -> Self {
        Self {
            current: self.current.clone(),
            target: self.target.clone(),
            limits: self.limits.clone(),
            waypoints: self.waypoints.clone(),
            minimum_duration: self.minimum_duration,
            duration_discretization: self.duration_discretization,
        }
    }

    /// Field by field, reusing the vectors' memory (no allocation when the sizes match).
    fn clone_from(&mut self, source: &Self) {
        self.current.clone_from(&source.current);
        self.target.clone_from(&source.target);
        self.limits.clone_from(&source.limits);
        self.waypoints.clone_from(&source.waypoints);
        self.minimum_duration = source.minimum_duration;
        self.duration_discretization = source.duration_discretization;
    }
}

impl OtgInput {
    /// An input for `dof` degrees of freedom, at rest at 0 with the given limits on each.
    pub fn new(dof: usize, limits: DofLimits) -> Self {
        Self {
            current: vec![DofState::default(); dof],
            target: vec![DofState::default(); dof],
            limits: vec![limits; dof],
            waypoints: Vec::new(),
            minimum_duration: 0.0,
            duration_discretization: None,
        }
    }

    /// The number of degrees of freedom.
    pub fn dof(&self) -> usize {
        self.current.len()
    }

    fn check(&self) -> Result<()> {
        let n = self.current.len();
        for (what, len) in [("target", self.target.len()), ("limits", self.limits.len())] {
            if len != n {
                return Err(TrajectoryError::DofMismatch { what, expected: n, got: len });
            }
        }
        for (i, l) in self.limits.iter().enumerate() {
            l.check(i)?;
        }
        for (what, states) in [("current state", &self.current), ("target state", &self.target)] {
            for (index, s) in states.iter().enumerate() {
                for value in [s.position, s.velocity, s.acceleration] {
                    if !value.is_finite() {
                        return Err(TrajectoryError::NonFinite { what, index, value });
                    }
                }
            }
        }
        for w in &self.waypoints {
            crate::error::check_finite("waypoint", w, n)?;
        }
        if !(self.minimum_duration.is_finite() && self.minimum_duration >= 0.0) {
            return Err(TrajectoryError::InvalidInput(format!(
                "minimum_duration must be finite and >= 0, got {}",
                self.minimum_duration
            )));
        }
        if let Some(dt) = self.duration_discretization
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(TrajectoryError::InvalidInput(format!(
                "duration_discretization must be finite and > 0, got {dt}"
            )));
        }
        Ok(())
    }
}

/// The motion of one degree of freedom over one segment: an optional brake, then the blend
/// `lambda * hi + (1 - lambda) * lo` of two extremal profiles (one of them when lambda is 0 or 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct DofProfile {
    brake: Phases,
    hi: Phases,
    lo: Phases,
    lambda: f64,
    /// The duration of the main part (after the brake).
    main: f64,
    target: DofState,
}

impl DofProfile {
    #[inline]
    fn at(&self, t: f64) -> [f64; 4] {
        let tb = self.brake.duration();
        if t < tb {
            return self.brake.at(t);
        }
        self.main_at(t - tb)
    }

    /// The main part (after the brake) at local time `tau`.
    #[inline]
    fn main_at(&self, tau: f64) -> [f64; 4] {
        if tau >= self.main {
            return [self.target.position, self.target.velocity, self.target.acceleration, 0.0];
        }
        if self.lambda >= 1.0 {
            self.hi.at(tau)
        } else if self.lambda <= 0.0 {
            self.lo.at(tau)
        } else {
            let h = self.hi.at(tau);
            let l = self.lo.at(tau);
            let w = self.lambda;
            std::array::from_fn(|k| w * h[k] + (1.0 - w) * l[k])
        }
    }

    /// The exact velocity and acceleration extremes and the largest |jerk| of the main part
    /// (after the brake): on each piece between the breakpoints of both extremal profiles the
    /// blend's acceleration is linear, so the velocity is extremal at a piece end or where the
    /// acceleration vanishes.
    fn main_extremes(&self) -> DofExtremes {
        let [_, v0, a0, _] = self.main_at(0.0);
        let mut e = DofExtremes {
            min_velocity: v0,
            max_velocity: v0,
            min_acceleration: a0,
            max_acceleration: a0,
            max_jerk: 0.0,
        };
        let mut knots = [0.0; 16];
        knots[..8].copy_from_slice(&self.hi.cum);
        knots[8..].copy_from_slice(&self.lo.cum);
        knots.sort_by(f64::total_cmp);
        for w in knots.windows(2) {
            let (t0, t1) = (w[0], w[1].min(self.main));
            if !(t1 > t0) {
                continue;
            }
            let [_, v, a, j] = self.main_at(t0);
            let dt = t1 - t0;
            let v1 = v + dt * (a + 0.5 * j * dt);
            let a1 = a + j * dt;
            e.max_jerk = e.max_jerk.max(j.abs());
            e.min_velocity = e.min_velocity.min(v1);
            e.max_velocity = e.max_velocity.max(v1);
            e.min_acceleration = e.min_acceleration.min(a1);
            e.max_acceleration = e.max_acceleration.max(a1);
            if j != 0.0 {
                let s = -a / j;
                if s > 0.0 && s < dt {
                    let vz = v - 0.5 * a * a / j;
                    e.min_velocity = e.min_velocity.min(vz);
                    e.max_velocity = e.max_velocity.max(vz);
                }
            }
        }
        e
    }

    /// The largest difference between where the profile ends (integrated through its phases)
    /// and the target state.
    fn terminal_error(&self) -> f64 {
        let (hp, hv, ha) = if self.main > 0.0 {
            self.hi.end()
        } else {
            (self.hi.p[0], self.hi.v[0], self.hi.a[0])
        };
        let (lp, lv, la) = if self.main > 0.0 {
            self.lo.end()
        } else {
            (self.lo.p[0], self.lo.v[0], self.lo.a[0])
        };
        let w = self.lambda;
        let p = w * hp + (1.0 - w) * lp;
        let v = w * hv + (1.0 - w) * lv;
        let a = w * ha + (1.0 - w) * la;
        let t = &self.target;
        (p - t.position).abs().max((v - t.velocity).abs()).max((a - t.acceleration).abs())
    }

    /// `(p_min, t_min, p_max, t_max)` over the whole motion (exact; for a blend, on the
    /// sub-intervals where both extremal profiles are polynomial).
    fn position_extremes(&self) -> (f64, f64, f64, f64) {
        let (mut lo_p, mut lo_t, mut hi_p, mut hi_t) = self.brake.position_extremes();
        if self.brake.duration() == 0.0 {
            (lo_p, lo_t, hi_p, hi_t) = (f64::INFINITY, 0.0, f64::NEG_INFINITY, 0.0);
        }
        let tb = self.brake.duration();
        let mut consider = |p: f64, t: f64| {
            if p < lo_p {
                lo_p = p;
                lo_t = t;
            }
            if p > hi_p {
                hi_p = p;
                hi_t = t;
            }
        };
        if self.lambda >= 1.0 || self.lambda <= 0.0 {
            let ph = if self.lambda >= 1.0 { &self.hi } else { &self.lo };
            let (a, ta, b, tbb) = ph.position_extremes();
            consider(a, ta + tb);
            consider(b, tbb + tb);
            return (lo_p, lo_t, hi_p, hi_t);
        }
        // merge the breakpoints of both profiles; the blend is a cubic on each piece
        let mut knots = [0.0; 16];
        knots[..8].copy_from_slice(&self.hi.cum);
        knots[8..].copy_from_slice(&self.lo.cum);
        knots.sort_by(f64::total_cmp);
        for w in knots.windows(2) {
            let (t0, t1) = (w[0], w[1].min(self.main));
            if !(t1 > t0) {
                continue;
            }
            let [ps, v, a, j] = self.main_at(t0);
            consider(ps, tb + t0);
            let [pe, ..] = self.main_at(t1);
            consider(pe, tb + t1);
            // on the piece v(s) = v + a s + (j/2) s², from its start
            let mut roots = [f64::NAN; 2];
            if j == 0.0 {
                if a != 0.0 {
                    roots[0] = -v / a;
                }
            } else {
                let disc = a * a - 2.0 * j * v;
                if disc >= 0.0 {
                    let q = -0.5 * (a + a.signum() * disc.sqrt());
                    roots = [2.0 * q / j, if q != 0.0 { v / q } else { f64::NAN }];
                }
            }
            for s in roots {
                if s > 0.0 && s < t1 - t0 {
                    let [p, ..] = self.main_at(t0 + s);
                    consider(p, tb + t0 + s);
                }
            }
        }
        (lo_p, lo_t, hi_p, hi_t)
    }
}

/// The exact extremes of one degree of freedom over a trajectory (after any brake).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DofExtremes {
    /// The lowest velocity.
    pub min_velocity: f64,
    /// The highest velocity.
    pub max_velocity: f64,
    /// The lowest acceleration.
    pub min_acceleration: f64,
    /// The highest acceleration.
    pub max_acceleration: f64,
    /// The largest |jerk|.
    pub max_jerk: f64,
}

/// The most boundary durations kept per degree of freedom (both orientations, every active-set
/// case: at most a few are distinct in practice).
const MAX_ROOTS: usize = 16;

/// What step 1 found for one degree of freedom.
#[derive(Debug, Clone, Copy, Default)]
struct DofSolution {
    /// The brake before the main motion (empty when the state is within the limits).
    brake: Phases,
    /// The state after the brake.
    start: DofState,
    /// The minimum duration of the main motion.
    t_min: f64,
    /// The distinct durations of the extremal profiles that reach the target, sorted: the
    /// boundaries of the set of feasible main-motion durations (`roots[0] = t_min`). Between
    /// two of them feasibility does not change; past the last one every duration is feasible.
    roots: [f64; MAX_ROOTS],
    n_roots: usize,
    /// At rest at the target already: stays there whatever the duration.
    still: bool,
    /// The time-optimal main motion (phase durations of the UDDU pattern) and its orientation.
    optimal: [f64; 7],
    optimal_dir: f64,
    /// The orientation whose extremal profiles are not enumerated yet (they bound blocked
    /// intervals only: computed when a candidate duration turns out infeasible).
    pending: Option<Oriented>,
}

impl DofSolution {
    /// Adds the durations of the extremal profiles of `o` to the sorted boundary list.
    fn add_roots(&mut self, o: &Oriented) {
        let mut found = [0.0; MAX_ROOTS];
        let mut count = 0;
        o.target_profiles(&mut |ph: Phases| {
            if count < MAX_ROOTS {
                found[count] = ph.duration();
                count += 1;
            }
        });
        for &t in &found[..count] {
            self.insert_root(t);
        }
    }

    /// Inserts a boundary duration, keeping the list sorted and without near-duplicates.
    fn insert_root(&mut self, t: f64) {
        let n = self.n_roots;
        let at = self.roots[..n].partition_point(|&r| r < t);
        let close = |r: f64| (r - t).abs() <= 1e-10 * (1.0 + t);
        if (at < n && close(self.roots[at]))
            || (at > 0 && close(self.roots[at - 1]))
            || n >= MAX_ROOTS
        {
            return;
        }
        self.roots.copy_within(at..n, at + 1);
        self.roots[at] = t;
        self.n_roots += 1;
    }
}

/// A multi-degree-of-freedom jerk-limited trajectory: one or more segments (several with
/// waypoints), every degree of freedom synchronised on each.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JerkLimitedTrajectory {
    /// `segments[s][dof]`; only the first `n_segments` are in use (the rest are kept allocated).
    segments: Vec<Vec<DofProfile>>,
    /// Start time of each segment, plus the end time.
    starts: Vec<f64>,
    n_segments: usize,
    dof: usize,
}

impl JerkLimitedTrajectory {
    /// An empty trajectory for `dof` degrees of freedom (plans into it reuse its memory).
    pub fn new(dof: usize) -> Self {
        Self {
            segments: vec![vec![DofProfile::default(); dof]],
            starts: vec![0.0, 0.0],
            n_segments: 0,
            dof,
        }
    }

    /// The number of segments (1 + the number of waypoints).
    pub fn segment_count(&self) -> usize {
        self.n_segments
    }

    /// The start time of each segment and the end time.
    pub fn segment_times(&self) -> &[f64] {
        &self.starts[..=self.n_segments]
    }

    fn reset(&mut self, dof: usize, segments: usize) {
        self.dof = dof;
        if self.segments.len() < segments {
            self.segments.resize(segments, vec![DofProfile::default(); dof]);
        }
        for s in &mut self.segments[..segments] {
            s.resize(dof, DofProfile::default());
        }
        self.starts.resize(self.starts.len().max(segments + 1), 0.0);
        self.n_segments = segments;
    }

    /// Writes the state of every degree of freedom at time `t` into `out` (clamped to [0, T]).
    pub fn state_at(&self, t: f64, out: &mut [DofState]) {
        let (s, tau) = self.locate(t);
        for (o, d) in out.iter_mut().zip(&self.segments[s][..self.dof]) {
            let [p, v, a, _] = d.at(tau);
            *o = DofState { position: p, velocity: v, acceleration: a };
        }
    }

    /// The segment and local time of `t`.
    #[inline]
    fn locate(&self, t: f64) -> (usize, f64) {
        if self.n_segments == 0 {
            return (0, 0.0);
        }
        let t = t.clamp(0.0, self.starts[self.n_segments]);
        let mut s = 0;
        while s + 1 < self.n_segments && t >= self.starts[s + 1] {
            s += 1;
        }
        (s, t - self.starts[s])
    }

    /// Per degree of freedom, the position extremes over the whole trajectory
    /// `(min, time of min, max, time of max)` (exact, from the polynomial pieces).
    pub fn position_extremes(&self, dof: usize) -> (f64, f64, f64, f64) {
        let mut out = (f64::INFINITY, 0.0, f64::NEG_INFINITY, 0.0);
        for s in 0..self.n_segments {
            if let Some(d) = self.segments[s].get(dof) {
                let (a, ta, b, tb) = d.position_extremes();
                if a < out.0 {
                    out.0 = a;
                    out.1 = ta + self.starts[s];
                }
                if b > out.2 {
                    out.2 = b;
                    out.3 = tb + self.starts[s];
                }
            }
        }
        out
    }

    /// The exact velocity, acceleration and jerk extremes of degree of freedom `dof` over the
    /// whole trajectory, brakes excluded.
    pub fn extremes(&self, dof: usize) -> Option<DofExtremes> {
        let mut out: Option<DofExtremes> = None;
        for s in &self.segments[..self.n_segments] {
            let e = s.get(dof)?.main_extremes();
            out = Some(match out {
                None => e,
                Some(o) => DofExtremes {
                    min_velocity: o.min_velocity.min(e.min_velocity),
                    max_velocity: o.max_velocity.max(e.max_velocity),
                    min_acceleration: o.min_acceleration.min(e.min_acceleration),
                    max_acceleration: o.max_acceleration.max(e.max_acceleration),
                    max_jerk: o.max_jerk.max(e.max_jerk),
                },
            });
        }
        out
    }

    /// The duration of the brake of degree of freedom `dof` at the start (0 when its initial
    /// state was within the limits).
    pub fn brake_duration(&self, dof: usize) -> f64 {
        self.segments.first().and_then(|s| s.get(dof)).map_or(0.0, |d| d.brake.duration())
    }

    /// The largest mismatch, over every degree of freedom and segment, between the end of the
    /// integrated profile and its target state (the sampler returns the target exactly at the
    /// end; this measures how close the profile itself gets).
    pub fn terminal_error(&self) -> f64 {
        self.segments[..self.n_segments]
            .iter()
            .flat_map(|s| s[..self.dof].iter().map(|d| d.terminal_error()))
            .fold(0.0, f64::max)
    }

    /// The blend weight of each degree of freedom on segment `segment` (1 or 0: a single
    /// time-optimal or extremal profile; in between: a synchronised blend).
    pub fn blend_weights(&self, segment: usize) -> Vec<f64> {
        self.segments
            .get(segment)
            .map(|s| s[..self.dof].iter().map(|d| d.lambda).collect())
            .unwrap_or_default()
    }
}

impl JointTrajectory for JerkLimitedTrajectory {
    fn dof(&self) -> usize {
        self.dof
    }

    fn duration(&self) -> f64 {
        if self.n_segments == 0 { 0.0 } else { self.starts[self.n_segments] }
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        out.resize(self.dof);
        if self.n_segments == 0 {
            return;
        }
        let (s, tau) = self.locate(t);
        for (j, d) in self.segments[s][..self.dof].iter().enumerate() {
            out.set(j, d.at(tau));
        }
    }
}

/// Options of the waypoint planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointOptions {
    /// Golden-section sweeps over the pass-through speed of each waypoint. Default 2.
    pub refinement_sweeps: usize,
    /// Golden-section iterations per waypoint and sweep. Default 12.
    pub refinement_iterations: usize,
}

impl Default for WaypointOptions {
    fn default() -> Self {
        Self { refinement_sweeps: 2, refinement_iterations: 12 }
    }
}

/// The planner: per-degree-of-freedom scratch reused by every plan.
#[derive(Debug, Clone)]
pub struct Planner {
    solutions: Vec<DofSolution>,
    /// Options of waypoint plans.
    pub waypoint_options: WaypointOptions,
    /// Scratch for waypoint plans.
    segment_input: Option<Box<OtgInput>>,
}

/// Whether a state is inside the safe set: within the limits and not bound to overshoot them.
fn is_safe(s: &DofState, l: &DofLimits) -> bool {
    let (v, a, j) = (s.velocity, s.acceleration, l.max_jerk);
    let tol = 1e-12 * (l.max_velocity - l.min_velocity);
    let tol_a = 1e-12 * (l.max_acceleration - l.min_acceleration);
    a <= l.max_acceleration + tol_a
        && a >= l.min_acceleration - tol_a
        && v <= l.max_velocity + tol
        && v >= l.min_velocity - tol
        && (a <= 0.0 || v + a * a / (2.0 * j) <= l.max_velocity + tol)
        && (a >= 0.0 || v - a * a / (2.0 * j) >= l.min_velocity - tol)
}

impl Planner {
    /// A planner for `dof` degrees of freedom.
    pub fn new(dof: usize) -> Self {
        Self {
            solutions: vec![DofSolution::default(); dof],
            waypoint_options: WaypointOptions::default(),
            segment_input: None,
        }
    }

    /// Plans the time-optimal synchronised trajectory of `input` into `out` (allocation-free
    /// without waypoints once `out` has the right size).
    ///
    /// Errors: bad input ([`TrajectoryError::DofMismatch`], [`TrajectoryError::NonFinite`],
    /// [`TrajectoryError::InvalidLimit`]); a target outside the limits, or one that cannot be
    /// approached within them ([`TrajectoryError::Unreachable`]); a motion that must leave the
    /// position limits ([`TrajectoryError::PositionLimit`]).
    pub fn plan(&mut self, input: &OtgInput, out: &mut JerkLimitedTrajectory) -> Result<()> {
        input.check()?;
        if !input.waypoints.is_empty() {
            return self.plan_waypoints(input, out);
        }
        out.reset(input.dof(), 1);
        out.starts[0] = 0.0;
        let duration = self.plan_segment(input, &mut out.segments[0])?;
        out.starts[1] = duration;
        check_position_limits(input, out)
    }

    /// One segment, on validated input: returns its duration.
    fn plan_segment(&mut self, input: &OtgInput, profiles: &mut [DofProfile]) -> Result<f64> {
        let n = input.dof();
        if self.solutions.len() != n {
            self.solutions.resize(n, DofSolution::default());
        }
        // step 1: every degree of freedom on its own
        let mut duration = input.minimum_duration;
        for i in 0..n {
            let sol = solve_dof(i, &input.current[i], &input.target[i], &input.limits[i])?;
            duration = duration.max(sol.brake.duration() + sol.t_min);
            self.solutions[i] = sol;
        }
        // synchronisation and step 2 together: the smallest duration at which every degree of
        // freedom has a motion. A degree of freedom infeasible at the candidate duration (inside
        // one of its "blocked intervals") moves it to its next boundary duration.
        let budget: usize = 2 * MAX_ROOTS * n + 2;
        for _ in 0..budget {
            if let Some(dt) = input.duration_discretization {
                duration = (duration / dt * (1.0 - 1e-12)).ceil() * dt;
            }
            let mut moved = false;
            for (i, profile) in profiles.iter_mut().enumerate().take(n) {
                let sol = &mut self.solutions[i];
                if let Some(p) = profile_for(sol, &input.target[i], &input.limits[i], duration) {
                    *profile = p;
                    continue;
                }
                // inside a blocked interval: its end is among the boundaries of both orientations
                if let Some(o) = sol.pending.take() {
                    sol.add_roots(&o);
                }
                let tb = sol.brake.duration();
                let main = duration - tb;
                let next =
                    sol.roots[..sol.n_roots].iter().find(|&&r| r > main + 1e-12 * (1.0 + main));
                match next {
                    Some(&r) => {
                        duration = r + tb;
                        moved = true;
                        break;
                    }
                    None => {
                        return Err(TrajectoryError::Infeasible(format!(
                            "degree of freedom {i}: no profile of duration {main} s (numerical failure)"
                        )));
                    }
                }
            }
            if !moved {
                return Ok(duration);
            }
        }
        Err(TrajectoryError::Infeasible(
            "no duration is feasible for every degree of freedom".into(),
        ))
    }

    fn plan_waypoints(&mut self, input: &OtgInput, out: &mut JerkLimitedTrajectory) -> Result<()> {
        let n = input.dof();
        let m = input.waypoints.len();
        let mut seg = self.segment_input.take().map(|b| *b).unwrap_or_else(|| input.clone());
        seg.clone_from(input);
        seg.waypoints.clear();
        seg.minimum_duration = 0.0;
        // the states at the waypoints: positions given, velocities chosen, zero acceleration
        let mut states: Vec<Vec<DofState>> = Vec::with_capacity(m + 2);
        states.push(input.current.clone());
        for w in &input.waypoints {
            states.push(w.iter().map(|&p| DofState::at_rest(p)).collect());
        }
        states.push(input.target.clone());
        // rest-to-rest segment durations, for the heuristic speeds
        let mut rest_durations = vec![0.0; m + 1];
        let mut scratch = vec![DofProfile::default(); n];
        for k in 0..=m {
            for (i, (from, to)) in states[k].iter().zip(&states[k + 1]).enumerate() {
                seg.current[i] = DofState::at_rest(from.position);
                seg.target[i] = DofState::at_rest(to.position);
            }
            rest_durations[k] = self.plan_segment(&seg, &mut scratch)?;
        }
        // heuristic: the smaller average speed of the two neighbouring segments, zero when the
        // direction reverses
        let mut nominal = vec![vec![0.0; n]; m];
        for k in 1..=m {
            for i in 0..n {
                let d1 = states[k][i].position - states[k - 1][i].position;
                let d2 = states[k + 1][i].position - states[k][i].position;
                if d1 * d2 > 0.0 && rest_durations[k - 1] > 0.0 && rest_durations[k] > 0.0 {
                    let speed =
                        (d1.abs() / rest_durations[k - 1]).min(d2.abs() / rest_durations[k]);
                    nominal[k - 1][i] = d1.signum() * speed;
                }
            }
        }
        let set_speed = |states: &mut Vec<Vec<DofState>>, k: usize, scale: f64| {
            for i in 0..n {
                let l = &input.limits[i];
                let v = (nominal[k - 1][i] * scale).clamp(l.min_velocity, l.max_velocity);
                states[k][i].velocity = v;
            }
        };
        let mut scales = vec![1.0; m];
        for k in 1..=m {
            set_speed(&mut states, k, 1.0);
        }
        let mut total_of = |planner: &mut Planner, states: &Vec<Vec<DofState>>, k: usize| {
            // the two segments around waypoint k
            let mut total = 0.0;
            for s in [k - 1, k] {
                seg.current.clone_from(&states[s]);
                seg.target.clone_from(&states[s + 1]);
                match planner.plan_segment(&seg, &mut scratch) {
                    Ok(t) => total += t,
                    Err(_) => return f64::INFINITY,
                }
            }
            total
        };
        let opts = self.waypoint_options;
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..opts.refinement_sweeps {
            for k in 1..=m {
                if nominal[k - 1].iter().all(|v| *v == 0.0) {
                    continue;
                }
                let (mut a, mut b) = (0.0, 2.0);
                let mut x1 = b - phi * (b - a);
                let mut x2 = a + phi * (b - a);
                set_speed(&mut states, k, x1);
                let mut f1 = total_of(self, &states, k);
                set_speed(&mut states, k, x2);
                let mut f2 = total_of(self, &states, k);
                for _ in 0..opts.refinement_iterations {
                    if f1 <= f2 {
                        b = x2;
                        x2 = x1;
                        f2 = f1;
                        x1 = b - phi * (b - a);
                        set_speed(&mut states, k, x1);
                        f1 = total_of(self, &states, k);
                    } else {
                        a = x1;
                        x1 = x2;
                        f1 = f2;
                        x2 = a + phi * (b - a);
                        set_speed(&mut states, k, x2);
                        f2 = total_of(self, &states, k);
                    }
                }
                set_speed(&mut states, k, scales[k - 1]);
                let f_current = total_of(self, &states, k);
                let (x, f) = if f1 <= f2 { (x1, f1) } else { (x2, f2) };
                if f < f_current {
                    scales[k - 1] = x;
                }
                set_speed(&mut states, k, scales[k - 1]);
            }
        }
        // final plan, segment by segment
        out.reset(n, m + 1);
        out.starts[0] = 0.0;
        for s in 0..=m {
            seg.current.clone_from(&states[s]);
            seg.target.clone_from(&states[s + 1]);
            if s == m {
                seg.minimum_duration = (input.minimum_duration - out.starts[s]).max(0.0);
            }
            let t = self.plan_segment(&seg, &mut out.segments[s])?;
            out.starts[s + 1] = out.starts[s] + t;
        }
        self.segment_input = Some(Box::new(seg));
        check_position_limits(input, out)
    }
}

/// Checks every degree of freedom against its position limits.
fn check_position_limits(input: &OtgInput, out: &JerkLimitedTrajectory) -> Result<()> {
    for (i, l) in input.limits.iter().enumerate() {
        if l.min_position == f64::NEG_INFINITY && l.max_position == f64::INFINITY {
            continue;
        }
        let tol = 1e-9 * (1.0 + l.max_position.abs().max(l.min_position.abs()).min(1e12));
        let (lo, t_lo, hi, t_hi) = out.position_extremes(i);
        let (reached, time) = if lo < l.min_position - tol {
            (lo, t_lo)
        } else if hi > l.max_position + tol {
            (hi, t_hi)
        } else {
            continue;
        };
        return Err(TrajectoryError::PositionLimit {
            joint: i,
            min: l.min_position,
            max: l.max_position,
            reached,
            time,
        });
    }
    Ok(())
}

/// Step 1 for degree of freedom `i`: brake, minimum duration and blocked intervals.
fn solve_dof(
    i: usize,
    current: &DofState,
    target: &DofState,
    l: &DofLimits,
) -> Result<DofSolution> {
    let j = l.max_jerk;
    // the target must be inside the safe set seen backwards in time
    let (vf, af) = (target.velocity, target.acceleration);
    let tol = 1e-12 * (l.max_velocity - l.min_velocity);
    if vf > l.max_velocity + tol
        || vf < l.min_velocity - tol
        || af > l.max_acceleration
        || af < l.min_acceleration
        || (af > 0.0 && vf - af * af / (2.0 * j) < l.min_velocity - tol)
        || (af < 0.0 && vf + af * af / (2.0 * j) > l.max_velocity + tol)
    {
        return Err(TrajectoryError::Unreachable(format!(
            "degree of freedom {i}: target velocity {vf} and acceleration {af} are outside the \
             limits, or cannot be reached without leaving them"
        )));
    }
    for (what, p) in [("current", current.position), ("target", target.position)] {
        if p < l.min_position || p > l.max_position {
            return Err(TrajectoryError::Unreachable(format!(
                "degree of freedom {i}: {what} position {p} is outside [{}, {}]",
                l.min_position, l.max_position
            )));
        }
    }
    let mut sol = DofSolution::default();
    // brake into the safe set
    let (bt, bj) = brake(
        current.velocity,
        current.acceleration,
        l.max_velocity,
        l.min_velocity,
        l.max_acceleration,
        l.min_acceleration,
        j,
    );
    sol.brake = Phases::new(bt, bj, current.position, current.velocity, current.acceleration);
    let (p, v, a) = sol.brake.end();
    sol.start = DofState::new(p, v, a);
    if !is_safe(&sol.start, l) {
        return Err(TrajectoryError::Unreachable(format!(
            "degree of freedom {i}: the state (v, a) = ({}, {}) cannot be braked back within the \
             limits",
            current.velocity, current.acceleration
        )));
    }
    let s = sol.start;
    let dist = target.position - s.position;
    let scale_v = l.max_velocity - l.min_velocity;
    let scale_a = l.max_acceleration - l.min_acceleration;
    let at_target = dist.abs() <= 1e-14 * (1.0 + s.position.abs())
        && (v - vf).abs() <= 1e-14 * scale_v
        && (a - af).abs() <= 1e-14 * scale_a;
    if at_target {
        sol.still = v == 0.0 && a == 0.0 && vf == 0.0 && af == 0.0;
        sol.t_min = 0.0;
        sol.n_roots = 1;
        if sol.still {
            return Ok(sol);
        }
        // moving through the target: any positive duration needs a loop out and back, whose
        // feasible durations start at the next extremal profile found below
    }
    let oriented = |dir: f64| {
        Oriented::new(
            dir,
            v,
            a,
            dist,
            vf,
            af,
            l.max_velocity,
            l.min_velocity,
            l.max_acceleration,
            l.min_acceleration,
            j,
        )
    };
    let (up, down) = (oriented(1.0), oriented(-1.0));
    // When the initial and final accelerations do not have the same strict sign, the durations
    // that reach (v_f, a_f) at all form one interval [T_v, inf) (the peak of the velocity pulse
    // moves monotonically with T), so the time-optimal motion is a profile of the orientation
    // towards the target seen from where the time-optimal velocity change ends (P_lo and P_hi
    // start together there); the other orientation only bounds blocked intervals and is
    // enumerated lazily. With a0 a_f > 0 that set can have a gap; there, at the boundary, and
    // when moving through the target, both orientations are enumerated.
    let pv = up.velocity_change_position();
    // (a generous band: near the boundary the profiles of one orientation degenerate)
    let tol = 1e-6 * (1.0 + dist.abs() + pv.abs());
    let ambiguous = at_target || a * af > 0.0 || (dist - pv).abs() <= tol;
    let (first, pending): (&[(f64, &Oriented)], Option<Oriented>) = if ambiguous {
        (&[(1.0, &up), (-1.0, &down)], None)
    } else if dist > pv {
        (&[(1.0, &up)], Some(down))
    } else {
        (&[(-1.0, &down)], Some(up))
    };
    let mut durations = [0.0; MAX_ROOTS];
    let mut count = 0;
    let mut best = (f64::INFINITY, [0.0; 7], 1.0);
    for &(dir, o) in first {
        o.target_profiles(&mut |ph: Phases| {
            if count < MAX_ROOTS {
                durations[count] = ph.duration();
                count += 1;
            }
            if ph.duration() < best.0 {
                best = (ph.duration(), ph.t, dir);
            }
        });
    }
    (_, sol.optimal, sol.optimal_dir) = best;
    sol.pending = pending;
    if at_target {
        for &t in &durations[..count] {
            sol.insert_root(t);
        }
        return Ok(sol);
    }
    if count == 0 {
        // safety net: the other orientation
        if let Some(o) = sol.pending.take() {
            let dir = if o.dist == dist { 1.0 } else { -1.0 };
            o.target_profiles(&mut |ph: Phases| {
                if count < MAX_ROOTS {
                    durations[count] = ph.duration();
                    count += 1;
                }
                if ph.duration() < best.0 {
                    best = (ph.duration(), ph.t, dir);
                }
            });
            (_, sol.optimal, sol.optimal_dir) = best;
        }
    }
    if count == 0 {
        return Err(TrajectoryError::Infeasible(format!(
            "degree of freedom {i}: no jerk-limited profile found from (p, v, a) = ({}, {v}, {a}) \
             to ({}, {vf}, {af})",
            s.position, target.position
        )));
    }
    sol.t_min = best.0;
    for &t in &durations[..count] {
        sol.insert_root(t);
    }
    Ok(sol)
}

/// Step 2 for one degree of freedom: its motion over the common `duration` (brake included),
/// or `None` when that duration is infeasible for it (`dist` outside `[P_lo(T), P_hi(T)]`).
fn profile_for(
    sol: &DofSolution,
    target: &DofState,
    l: &DofLimits,
    duration: f64,
) -> Option<DofProfile> {
    let s = &sol.start;
    let main = (duration - sol.brake.duration()).max(0.0);
    let mut out = DofProfile {
        brake: sol.brake,
        lambda: 1.0,
        main,
        target: *target,
        ..DofProfile::default()
    };
    if sol.still || main == 0.0 {
        out.hi = Phases::still(s.position, s.velocity, s.acceleration);
        out.lo = out.hi;
        out.main = 0.0;
        if sol.still {
            out.main = main;
        }
        return (sol.still || sol.t_min == 0.0).then_some(out);
    }
    let dist = target.position - s.position;
    let oriented = |dir: f64| {
        Oriented::new(
            dir,
            s.velocity,
            s.acceleration,
            dist,
            target.velocity,
            target.acceleration,
            l.max_velocity,
            l.min_velocity,
            l.max_acceleration,
            l.min_acceleration,
            l.max_jerk,
        )
    };
    let jerks_up = [1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0].map(|u: f64| u * l.max_jerk);
    let actual = |t: [f64; 7], dir: f64| {
        Phases::new(t, jerks_up.map(|x| dir * x), s.position, s.velocity, s.acceleration)
    };
    // the limiting degree of freedom: its time-optimal motion itself
    if (main - sol.t_min).abs() <= 1e-12 * (1.0 + main) {
        out.hi = actual(sol.optimal, sol.optimal_dir);
        out.lo = out.hi;
        return Some(out);
    }
    if main < sol.t_min {
        return None;
    }
    let tol = 1e-9 * (1.0 + dist.abs());
    let (hi, lo) = (oriented(1.0).farthest(main), oriented(-1.0).farthest(main));
    match (hi, lo) {
        (Some(hi), Some(lo)) => {
            let (p_hi, p_lo) = (hi.p[7], -lo.p[7]);
            if p_hi < dist - tol || p_lo > dist + tol {
                return None; // inside a blocked interval
            }
            out.hi = actual(hi.t, 1.0);
            out.lo = actual(lo.t, -1.0);
            let span = p_hi - p_lo;
            out.lambda = if span > 1e-15 * (1.0 + dist.abs()) {
                ((dist - p_lo) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
        }
        // at a boundary of the feasible set, rounding may leave only the extremal motion
        (Some(hi), None) if (hi.p[7] - dist).abs() <= tol => {
            out.hi = actual(hi.t, 1.0);
            out.lo = out.hi;
        }
        (None, Some(lo)) if (-lo.p[7] - dist).abs() <= tol => {
            out.hi = actual(lo.t, -1.0);
            out.lo = out.hi;
        }
        _ => return None,
    }
    Some(out)
}

/// What [`OnlineGenerator::update`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OtgStatus {
    /// The trajectory continues.
    Working,
    /// The target is reached (the output is the target state).
    Finished,
}

/// The online generator: call [`OnlineGenerator::update`] once per control cycle with the
/// current input; it returns the state one cycle ahead. It replans only when the input differs
/// from what its trajectory predicts (new target, new limits, or a state that is not the one it
/// output), so feeding its output back as the next current state follows one trajectory
/// exactly. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct OnlineGenerator {
    planner: Planner,
    trajectory: JerkLimitedTrajectory,
    planned_for: OtgInput,
    predicted: Vec<DofState>,
    has_plan: bool,
    cycle: f64,
    time: f64,
    replans: usize,
    /// Relative tolerance under which a current state equals the predicted one. Default 1e-12.
    pub tolerance: f64,
}

impl OnlineGenerator {
    /// A generator for `dof` degrees of freedom at the control period `cycle` (s, > 0).
    pub fn new(dof: usize, cycle: f64) -> Result<Self> {
        if !(cycle.is_finite() && cycle > 0.0) {
            return Err(TrajectoryError::InvalidInput(format!(
                "control cycle must be finite and > 0 s, got {cycle}"
            )));
        }
        Ok(Self {
            planner: Planner::new(dof),
            trajectory: JerkLimitedTrajectory::new(dof),
            planned_for: OtgInput::new(dof, DofLimits::symmetric(1.0, 1.0, 1.0)),
            predicted: vec![DofState::default(); dof],
            has_plan: false,
            cycle,
            time: 0.0,
            replans: 0,
            tolerance: 1e-12,
        })
    }

    /// One control cycle: plans (or continues the current plan) and writes the state one cycle
    /// ahead into `next`.
    pub fn update(&mut self, input: &OtgInput, next: &mut [DofState]) -> Result<OtgStatus> {
        if next.len() != input.dof() {
            return Err(TrajectoryError::DofMismatch {
                what: "output states",
                expected: input.dof(),
                got: next.len(),
            });
        }
        let consistent = self.has_plan
            && self.planned_for.target == input.target
            && self.planned_for.limits == input.limits
            && self.planned_for.waypoints == input.waypoints
            && self.planned_for.duration_discretization == input.duration_discretization
            && self.predicted.len() == input.dof()
            && self
                .predicted
                .iter()
                .zip(&input.current)
                .all(|(p, c)| p.close_to(c, self.tolerance));
        if !consistent {
            self.has_plan = false;
            self.planner.plan(input, &mut self.trajectory)?;
            self.planned_for.clone_from(input);
            self.has_plan = true;
            self.time = 0.0;
            self.replans += 1;
        }
        self.time += self.cycle;
        self.predicted.resize(input.dof(), DofState::default());
        self.trajectory.state_at(self.time, &mut self.predicted);
        next.copy_from_slice(&self.predicted);
        Ok(if self.time >= self.trajectory.duration() {
            OtgStatus::Finished
        } else {
            OtgStatus::Working
        })
    }

    /// The trajectory being followed.
    pub fn trajectory(&self) -> &JerkLimitedTrajectory {
        &self.trajectory
    }

    /// The time along the current trajectory of the last output.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// How many times the generator has planned.
    pub fn replans(&self) -> usize {
        self.replans
    }
}

/// Plans one trajectory (allocating form of [`Planner::plan`]).
pub fn plan(input: &OtgInput) -> Result<JerkLimitedTrajectory> {
    let mut out = JerkLimitedTrajectory::new(input.dof());
    Planner::new(input.dof()).plan(input, &mut out)?;
    Ok(out)
}

/// The minimum duration of each degree of freedom alone (brake included), without
/// synchronisation.
pub fn independent_durations(input: &OtgInput) -> Result<Vec<f64>> {
    input.check()?;
    (0..input.dof())
        .map(|i| {
            solve_dof(i, &input.current[i], &input.target[i], &input.limits[i])
                .map(|s| s.brake.duration() + s.t_min)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimum duration with one orientation enumerated (plus the lazy rules) equals the
    /// one of both orientations, on random states and on states sampled along trajectories
    /// (where the remaining motion often sits on a case boundary).
    #[test]
    fn lazy_orientation_gives_the_full_minimum() {
        let mut seed = 0x1234_5678_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let full_minimum = |s: &DofState, t: &DofState, l: &DofLimits| -> f64 {
            let mut best = f64::INFINITY;
            for dir in [1.0, -1.0] {
                let o = Oriented::new(
                    dir,
                    s.velocity,
                    s.acceleration,
                    t.position - s.position,
                    t.velocity,
                    t.acceleration,
                    l.max_velocity,
                    l.min_velocity,
                    l.max_acceleration,
                    l.min_acceleration,
                    l.max_jerk,
                );
                o.target_profiles(&mut |ph| best = best.min(ph.duration()));
            }
            best
        };
        let mut checked = 0;
        for case in 0..20_000 {
            let l = DofLimits::symmetric(0.3 + 3.0 * rnd(), 0.3 + 6.0 * rnd(), 0.5 + 40.0 * rnd());
            let state = |rnd: &mut dyn FnMut() -> f64, zero_a: bool| loop {
                let v = (2.0 * rnd() - 1.0) * l.max_velocity;
                let a = if zero_a { 0.0 } else { (2.0 * rnd() - 1.0) * l.max_acceleration };
                let s = DofState::new(4.0 * rnd() - 2.0, v, a);
                if is_safe(&s, &l)
                    && (s.velocity - s.acceleration * s.acceleration.abs() / (2.0 * l.max_jerk))
                        .abs()
                        <= l.max_velocity
                {
                    return s;
                }
            };
            let current = state(&mut rnd, case % 3 == 0);
            let target = state(&mut rnd, case % 2 == 0);
            let Ok(sol) = solve_dof(0, &current, &target, &l) else { continue };
            let full = full_minimum(&sol.start, &target, &l);
            assert!(
                (sol.t_min - full).abs() <= 1e-9 * (1.0 + full),
                "case {case}: {} vs {full}",
                sol.t_min
            );
            // a state along the time-optimal motion
            let mut input = OtgInput::new(1, l);
            input.current[0] = current;
            input.target[0] = target;
            let traj = plan(&input).unwrap();
            let mut mid = [DofState::default()];
            traj.state_at(traj.duration() * rnd(), &mut mid);
            let sol = solve_dof(0, &mid[0], &target, &l).unwrap();
            let full = full_minimum(&sol.start, &target, &l);
            assert!(
                (sol.t_min - full).abs() <= 1e-9 * (1.0 + full),
                "case {case} (mid): {} vs {full}",
                sol.t_min
            );
            checked += 1;
        }
        assert!(checked > 19_000);
    }
}
