//! Trajectory generation under kinodynamic constraints: the seed's method (section 4.4,
//! [CHE 02]).
//!
//! A candidate is a *trajectory profile* `q~(xi)`, `xi = t/T` in [0, 1] [4.50] ([`Shape`]): the
//! asymmetric trapezoid [4.57] or smoothed trapezoid [4.58] with switching points
//! `0 < xi_a <= xi_b < 1` ([`TrapezoidShape`]), or clamped cubic splines through nodes
//! ([`SplineShape`]). Time scaling gives `q' = q~'/T`, `q'' = q~''/T²`, `q''' = q~'''/T³`, so the
//! kinematic limits bound T from below [4.53], and with `h(xi) = A(q~) q~'' + c(q~, q~')` (the
//! inverse dynamic model without gravity, q~' in the velocity slot) and `Q(q~)` the torque
//! limits `|h/T² + Q| <= Gamma_max` [4.48] give an interval `[T_L, T_R]` [4.54] by the corrected
//! Table 4.1 ([`torque_interval`]). The cost [4.49] with eta = 1 is
//! `F = T (S0 + S2/T² + S4/T⁴)` [4.55] ([`CostIntegrals`]; the S's are the digest's
//! reconstruction), minimised at `T_m` [4.56] and clipped to `[T_lower, T_upper]` (Fig. 4.9).
//! [`KinodynamicProblem::evaluate`] does all that for one candidate; the outer loop is a
//! stochastic search ([`random_search`], [`hill_climbing`], [`simulated_annealing`] with the
//! book's settings, Corana et al.'s step adjustment).
//!
//! [`ibm_scara`] is the 2-dof example of section 4.5.1 with the digest's inertia correction
//! (Izz1 = 1.5 kg m² about the joint axis: Table 4.2 as printed cannot give the published times).

use kinesight_robot::{
    DynamicsData, DynamicsOptions, JointType, LinkInertia, MdhParameters, Robot,
};

use crate::error::{Result, TrajectoryError, check_finite, check_positive};
use crate::sample::{JointSample, JointTrajectory};
use crate::spline::{CubicSpline, EndCondition};

/// A trajectory profile `q~(xi)` on `xi` in [0, 1], with derivatives with respect to xi.
pub trait Shape {
    /// The number of joints.
    fn dof(&self) -> usize;

    /// Writes `[q~, q~', q~'', q~''']` of every joint at `xi` into `out` (`dof` entries).
    fn eval(&self, xi: f64, out: &mut [[f64; 4]]);

    /// The ends of the polynomial pieces in (0, 1) (where derivatives may jump), sorted.
    fn breakpoints(&self) -> Vec<f64>;
}

/// Which trapezoid of section 4.4.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrapezoidKind {
    /// [4.57]: parabolic acceleration and deceleration pieces (the jerk is a Dirac).
    Trapezoidal,
    /// [4.58]: quartic pieces with C² junctions.
    Smoothed,
}

/// The asymmetric (smoothed) trapezoid of section 4.4.3 with switching points xi_a <= xi_b,
/// shared by all joints; `K = 1 + xi_b - xi_a`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrapezoidShape {
    kind: TrapezoidKind,
    start: Vec<f64>,
    displacement: Vec<f64>,
    xi_a: f64,
    xi_b: f64,
}

impl TrapezoidShape {
    /// The profile from `start` to `goal` (rest to rest); errors unless `0 < xi_a <= xi_b < 1`.
    pub fn new(
        kind: TrapezoidKind,
        start: &[f64],
        goal: &[f64],
        xi_a: f64,
        xi_b: f64,
    ) -> Result<Self> {
        check_finite("start", start, start.len())?;
        check_finite("goal", goal, start.len())?;
        if !(xi_a > 0.0 && xi_a <= xi_b && xi_b < 1.0) {
            return Err(TrajectoryError::InvalidInput(format!(
                "trapezoid switching points need 0 < xi_a <= xi_b < 1, got {xi_a}, {xi_b}"
            )));
        }
        Ok(Self {
            kind,
            start: start.to_vec(),
            displacement: start.iter().zip(goal).map(|(a, b)| b - a).collect(),
            xi_a,
            xi_b,
        })
    }

    /// The normalised profile (D = 1, q_ini = 0): `[s, s', s'', s''']` at xi.
    fn unit(&self, xi: f64) -> [f64; 4] {
        let (xa, xb) = (self.xi_a, self.xi_b);
        let k = 1.0 + xb - xa;
        match self.kind {
            TrapezoidKind::Trapezoidal => {
                // [4.57]
                if xi < xa {
                    [xi * xi / (xa * k), 2.0 * xi / (xa * k), 2.0 / (xa * k), 0.0]
                } else if xi <= xb {
                    [(2.0 * xi - xa) / k, 2.0 / k, 0.0, 0.0]
                } else {
                    let u = 1.0 - xi;
                    let c = (1.0 - xb) * k;
                    [1.0 - u * u / c, 2.0 * u / c, -2.0 / c, 0.0]
                }
            }
            TrapezoidKind::Smoothed => {
                // [4.58]
                if xi < xa {
                    let (x2, x3) = (xa * xa, xa * xa * xa);
                    [
                        (2.0 * xi.powi(3) / x2 - xi.powi(4) / x3) / k,
                        (6.0 * xi * xi / x2 - 4.0 * xi.powi(3) / x3) / k,
                        (12.0 * xi / x2 - 12.0 * xi * xi / x3) / k,
                        (12.0 / x2 - 24.0 * xi / x3) / k,
                    ]
                } else if xi <= xb {
                    [(2.0 * xi - xa) / k, 2.0 / k, 0.0, 0.0]
                } else {
                    let u = 1.0 - xi;
                    let w = 1.0 - xb;
                    let (w2, w3) = (w * w, w * w * w);
                    [
                        1.0 - (2.0 * u.powi(3) / w2 - u.powi(4) / w3) / k,
                        (6.0 * u * u / w2 - 4.0 * u.powi(3) / w3) / k,
                        -(12.0 * u / w2 - 12.0 * u * u / w3) / k,
                        (12.0 / w2 - 24.0 * u / w3) / k,
                    ]
                }
            }
        }
    }

    /// The switching points.
    pub fn switching_points(&self) -> (f64, f64) {
        (self.xi_a, self.xi_b)
    }
}

impl Shape for TrapezoidShape {
    fn dof(&self) -> usize {
        self.start.len()
    }

    fn eval(&self, xi: f64, out: &mut [[f64; 4]]) {
        let [s, s1, s2, s3] = self.unit(xi.clamp(0.0, 1.0));
        for ((o, &q0), &d) in out.iter_mut().zip(&self.start).zip(&self.displacement) {
            *o = [q0 + s * d, s1 * d, s2 * d, s3 * d];
        }
    }

    fn breakpoints(&self) -> Vec<f64> {
        if self.xi_b > self.xi_a { vec![self.xi_a, self.xi_b] } else { vec![self.xi_a] }
    }
}

/// A direct profile `q~_j(xi)` (section 4.4.2.2, choice (ii)): one clamped cubic spline per joint
/// (q~' = 0 at both ends) through `(0, q_ini)`, the interior nodes, and `(1, q_fin)`.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineShape {
    splines: Vec<CubicSpline>,
    knots: Vec<f64>,
}

impl SplineShape {
    /// `knots` are the interior node abscissae (strictly increasing in (0, 1)), `nodes[k]` the
    /// configuration at `knots[k]`.
    pub fn new(start: &[f64], goal: &[f64], knots: &[f64], nodes: &[Vec<f64>]) -> Result<Self> {
        let n = start.len();
        check_finite("start", start, n)?;
        check_finite("goal", goal, n)?;
        if knots.len() != nodes.len() {
            return Err(TrajectoryError::DofMismatch {
                what: "spline nodes",
                expected: knots.len(),
                got: nodes.len(),
            });
        }
        let mut x = vec![0.0];
        x.extend_from_slice(knots);
        x.push(1.0);
        let splines = (0..n)
            .map(|j| {
                let mut y = vec![start[j]];
                for node in nodes {
                    check_finite("spline node", node, n)?;
                    y.push(node[j]);
                }
                y.push(goal[j]);
                CubicSpline::new(&x, &y, EndCondition::Clamped { start: 0.0, end: 0.0 })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { splines, knots: knots.to_vec() })
    }
}

impl Shape for SplineShape {
    fn dof(&self) -> usize {
        self.splines.len()
    }

    fn eval(&self, xi: f64, out: &mut [[f64; 4]]) {
        for (o, s) in out.iter_mut().zip(&self.splines) {
            *o = s.eval(xi.clamp(0.0, 1.0));
        }
    }

    fn breakpoints(&self) -> Vec<f64> {
        self.knots.clone()
    }
}

/// The torque bound of one joint at one sample as an interval of T, by the corrected Table 4.1:
/// with `a = 1 - Q`, `b = 1 + Q` (`h` and `Q` normalised by Gamma_max), `-b <= h/T² <= a`.
/// `None` when no T satisfies it.
pub fn torque_interval(h: f64, q: f64) -> Option<(f64, f64)> {
    let (a, b) = (1.0 - q, 1.0 + q);
    if h > 0.0 {
        if a <= 0.0 {
            return None;
        }
        let upper = if b >= 0.0 { f64::INFINITY } else { (h / -b).sqrt() };
        let lower = (h / a).sqrt();
        (lower <= upper).then_some((lower, upper))
    } else if h < 0.0 {
        if b <= 0.0 {
            return None;
        }
        let lower = (-h / b).sqrt();
        let upper = if a >= 0.0 { f64::INFINITY } else { (h / a).sqrt() }; // (book: swapped)
        (lower <= upper).then_some((lower, upper))
    } else if q.abs() <= 1.0 {
        Some((0.0, f64::INFINITY))
    } else {
        None
    }
}

/// The integrals of the cost [4.55] with eta = 1 (the digest's reconstruction of S0, S2, S4):
/// `S0 = mu + (1 - mu) ∫ΣQ²`, `S2 = 2 (1 - mu) ∫Σ h Q`, `S4 = (1 - mu) ∫Σ h²` (normalised
/// torques, optional joint weights inside the sums).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostIntegrals {
    /// S0 >= 0.
    pub s0: f64,
    /// S2, any sign.
    pub s2: f64,
    /// S4 >= 0.
    pub s4: f64,
}

impl CostIntegrals {
    /// `F(T) = T (S0 + S2/T² + S4/T⁴)` [4.55].
    pub fn cost(&self, t: f64) -> f64 {
        t * (self.s0 + self.s2 / (t * t) + self.s4 / (t * t * t * t))
    }

    /// The unconstrained minimiser [4.56], the root of `S0 T⁴ - S2 T² - 3 S4 = 0`, by the
    /// numerically stable form for the sign of S2; infinity when S0 = 0 (F keeps decreasing).
    pub fn minimiser(&self) -> f64 {
        let (s0, s2, s4) = (self.s0, self.s2, self.s4);
        if s0 <= 0.0 {
            return f64::INFINITY;
        }
        let root = (s2 * s2 + 12.0 * s0 * s4).sqrt();
        let t2 = if s2 >= 0.0 { (s2 + root) / (2.0 * s0) } else { 6.0 * s4 / (root - s2) };
        t2.sqrt()
    }
}

/// The problem data: the robot's dynamics, the limits and the cost weights.
#[derive(Debug, Clone)]
pub struct KinodynamicProblem<'r> {
    robot: &'r Robot,
    /// kv per joint.
    pub max_velocity: Vec<f64>,
    /// ka per joint, if bounded.
    pub max_acceleration: Option<Vec<f64>>,
    /// kJ per joint, if bounded.
    pub max_jerk: Option<Vec<f64>>,
    /// Gamma_max per joint.
    pub max_torque: Vec<f64>,
    /// mu in [0, 1]: 1 is minimum time, 0 minimum effort (with eta = 1) [4.49].
    pub mu: f64,
    /// Joint weights w_i inside the cost sums (default 1).
    pub weights: Vec<f64>,
    /// Dynamic model options (friction off: the book neglects it in the bounds).
    pub dynamics: DynamicsOptions,
    /// Samples per polynomial piece for the maxima and the quadratures (even). Default 64.
    pub samples_per_piece: usize,
    /// The largest T accepted when the torque limits leave it unbounded and mu = 0 (s).
    /// Default 1000.
    pub max_duration: f64,
}

/// Everything computed for one candidate profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// The chosen duration T_q (s).
    pub duration: f64,
    /// Its cost F_q = F(T_q) (for mu = 1, F_q = T_q).
    pub cost: f64,
    /// T_V [4.53a].
    pub t_velocity: f64,
    /// T_A [4.53b] (0 without acceleration limits).
    pub t_acceleration: f64,
    /// T_J [4.53c] (0 without jerk limits; infinite for a trapezoid [4.57]).
    pub t_jerk: f64,
    /// T_L and T_R of the torque limits [4.54].
    pub t_torque: (f64, f64),
    /// The cost integrals.
    pub integrals: CostIntegrals,
}

impl<'r> KinodynamicProblem<'r> {
    /// Minimum time under velocity and torque limits (mu = 1), no acceleration or jerk limit.
    pub fn new(robot: &'r Robot, max_velocity: &[f64], max_torque: &[f64]) -> Result<Self> {
        let n = robot.dof();
        check_positive("max_velocity", max_velocity, n)?;
        check_positive("max_torque", max_torque, n)?;
        Ok(Self {
            robot,
            max_velocity: max_velocity.to_vec(),
            max_acceleration: None,
            max_jerk: None,
            max_torque: max_torque.to_vec(),
            mu: 1.0,
            weights: vec![1.0; n],
            dynamics: DynamicsOptions { gravity: true, friction: false, rotor_inertia: true },
            samples_per_piece: 64,
            max_duration: 1000.0,
        })
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        self.robot
    }

    fn check(&self) -> Result<()> {
        let n = self.robot.dof();
        check_positive("max_velocity", &self.max_velocity, n)?;
        check_positive("max_torque", &self.max_torque, n)?;
        if let Some(a) = &self.max_acceleration {
            check_positive("max_acceleration", a, n)?;
        }
        if let Some(j) = &self.max_jerk {
            check_positive("max_jerk", j, n)?;
        }
        if !(0.0..=1.0).contains(&self.mu) {
            return Err(TrajectoryError::InvalidInput(format!(
                "mu must be in [0, 1], got {}",
                self.mu
            )));
        }
        Ok(())
    }

    /// Evaluates one candidate (section 4.4.2.4, steps 3-6): the bounds on T, the cost integrals,
    /// `T_q = clamp(T_m, T_lower, T_upper)` and `F_q`. `None` when the profile is infeasible
    /// (an empty interval, or a torque bound no T satisfies). Maxima are taken on
    /// `samples_per_piece` points per polynomial piece, then refined by golden-section search
    /// around the largest sample (sampled maxima under-estimate otherwise).
    pub fn evaluate(
        &self,
        shape: &dyn Shape,
        data: &mut DynamicsData,
    ) -> Result<Option<Evaluation>> {
        self.check()?;
        let n = self.robot.dof();
        if shape.dof() != n {
            return Err(TrajectoryError::DofMismatch {
                what: "profile",
                expected: n,
                got: shape.dof(),
            });
        }
        let mut grid = vec![0.0];
        grid.extend(shape.breakpoints());
        grid.push(1.0);
        let m = self.samples_per_piece.max(2) & !1;
        let mut ev = Scratch::new(n);
        // bounds on T over every sample; integrals by Simpson's rule on every piece
        let mut t_v = 0.0_f64;
        let mut t_a = 0.0_f64;
        let mut t_j = 0.0_f64;
        let mut t_l = 0.0_f64;
        let mut t_r = f64::INFINITY;
        let mut integrals = [0.0_f64; 3]; // ∫ΣQ², ∫Σ hQ, ∫Σ h²
        // the largest torque bound of each piece, to refine: (T_L, bracket lo, bracket hi)
        let mut worst = [(f64::NEG_INFINITY, 0.0, 0.0); 64];
        for (p, piece) in grid.windows(2).enumerate() {
            let (x0, x1) = (piece[0], piece[1]);
            if !(x1 > x0) {
                continue;
            }
            let h = (x1 - x0) / m as f64;
            for k in 0..=m {
                // stay inside the piece at its ends (one-sided derivatives)
                let xi = if k == 0 {
                    x0 + 1e-12 * (x1 - x0)
                } else if k == m {
                    x1 - 1e-12 * (x1 - x0)
                } else {
                    x0 + k as f64 * h
                };
                let Some(bounds) = self.sample(shape, xi, data, &mut ev)? else {
                    return Ok(None);
                };
                t_v = t_v.max(bounds.velocity);
                t_a = t_a.max(bounds.acceleration);
                t_j = t_j.max(bounds.jerk);
                t_r = t_r.min(bounds.torque.1);
                if bounds.torque.0 > t_l {
                    t_l = bounds.torque.0;
                }
                let w = &mut worst[p.min(63)];
                if bounds.torque.0 > w.0 {
                    *w = (bounds.torque.0, (xi - h).max(x0), (xi + h).min(x1));
                }
                let weight = if k == 0 || k == m {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                for (acc, v) in integrals.iter_mut().zip(bounds.integrands) {
                    *acc += weight * h / 3.0 * v;
                }
            }
        }
        // refine the torque maximum of every piece (golden section on its bracket)
        for &(value, lo, hi) in worst.iter().take(grid.len() - 1) {
            if !(value > 0.0) {
                continue;
            }
            let (mut a, mut b) = (lo, hi);
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            let f = |xi: f64, data: &mut DynamicsData, ev: &mut Scratch| -> Result<f64> {
                Ok(self.sample(shape, xi, data, ev)?.map_or(f64::INFINITY, |b| b.torque.0))
            };
            let mut c = b - phi * (b - a);
            let mut d = a + phi * (b - a);
            let mut fc = f(c, data, &mut ev)?;
            let mut fd = f(d, data, &mut ev)?;
            for _ in 0..30 {
                if fc > fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - phi * (b - a);
                    fc = f(c, data, &mut ev)?;
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + phi * (b - a);
                    fd = f(d, data, &mut ev)?;
                }
            }
            t_l = t_l.max(fc.max(fd));
        }
        let mu = self.mu;
        let integrals = CostIntegrals {
            s0: mu + (1.0 - mu) * integrals[0],
            s2: 2.0 * (1.0 - mu) * integrals[1],
            s4: (1.0 - mu) * integrals[2],
        };
        let lower = t_v.max(t_a).max(t_j).max(t_l);
        let upper = t_r.min(if integrals.s0 > 0.0 { f64::INFINITY } else { self.max_duration });
        if !(lower <= upper) || !lower.is_finite() {
            return Ok(None);
        }
        let duration = integrals.minimiser().clamp(lower, upper); // Fig. 4.9
        Ok(Some(Evaluation {
            duration,
            cost: integrals.cost(duration),
            t_velocity: t_v,
            t_acceleration: t_a,
            t_jerk: t_j,
            t_torque: (t_l, t_r),
            integrals,
        }))
    }

    /// The bounds and integrands at one sample.
    fn sample(
        &self,
        shape: &dyn Shape,
        xi: f64,
        data: &mut DynamicsData,
        s: &mut Scratch,
    ) -> Result<Option<SampleBounds>> {
        shape.eval(xi, &mut s.q);
        for (j, v) in s.q.iter().enumerate() {
            s.pos[j] = v[0];
            s.vel[j] = v[1];
            s.acc[j] = v[2];
        }
        let mut out = SampleBounds {
            velocity: 0.0,
            acceleration: 0.0,
            jerk: 0.0,
            torque: (0.0, f64::INFINITY),
            integrands: [0.0; 3],
        };
        for (j, v) in s.q.iter().enumerate() {
            out.velocity = out.velocity.max(v[1].abs() / self.max_velocity[j]); // [4.53a]
            if let Some(a) = &self.max_acceleration {
                out.acceleration = out.acceleration.max((v[2].abs() / a[j]).sqrt()); // [4.53b]
            }
            if let Some(k) = &self.max_jerk {
                out.jerk = out.jerk.max((v[3].abs() / k[j]).cbrt()); // [4.53c]
            }
        }
        // h = A q~'' + c(q~, q~') without gravity; Q = gravity
        let no_gravity = DynamicsOptions { gravity: false, ..self.dynamics };
        let h = self.robot.inverse_dynamics(&s.pos, &s.vel, &s.acc, None, no_gravity, data)?;
        s.h.copy_from_slice(h.as_slice());
        if self.dynamics.gravity {
            let g = self.robot.gravity_torques(&s.pos, data)?;
            s.g.copy_from_slice(g.as_slice());
        } else {
            s.g.iter_mut().for_each(|x| *x = 0.0);
        }
        for j in 0..s.h.len() {
            let hb = s.h[j] / self.max_torque[j];
            let qb = s.g[j] / self.max_torque[j];
            let Some((lo, hi)) = torque_interval(hb, qb) else {
                return Ok(None);
            };
            out.torque = (out.torque.0.max(lo), out.torque.1.min(hi));
            let w = self.weights[j];
            out.integrands[0] += w * qb * qb;
            out.integrands[1] += w * hb * qb;
            out.integrands[2] += w * hb * hb;
        }
        Ok(Some(out))
    }
}

struct SampleBounds {
    velocity: f64,
    acceleration: f64,
    jerk: f64,
    torque: (f64, f64),
    integrands: [f64; 3],
}

struct Scratch {
    q: Vec<[f64; 4]>,
    pos: Vec<f64>,
    vel: Vec<f64>,
    acc: Vec<f64>,
    h: Vec<f64>,
    g: Vec<f64>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            q: vec![[0.0; 4]; n],
            pos: vec![0.0; n],
            vel: vec![0.0; n],
            acc: vec![0.0; n],
            h: vec![0.0; n],
            g: vec![0.0; n],
        }
    }
}

/// A time-scaled profile `q(t) = q~(t/T)` [4.50].
#[derive(Debug, Clone)]
pub struct ScaledTrajectory<S: Shape> {
    /// The profile.
    pub shape: S,
    /// T (s).
    pub duration: f64,
}

impl<S: Shape> JointTrajectory for ScaledTrajectory<S> {
    fn dof(&self) -> usize {
        self.shape.dof()
    }

    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        let n = self.shape.dof();
        out.resize(n);
        let big_t = self.duration;
        let xi = if big_t > 0.0 { (t / big_t).clamp(0.0, 1.0) } else { 1.0 };
        let mut v = vec![[0.0; 4]; n];
        self.shape.eval(xi, &mut v);
        for (j, x) in v.iter().enumerate() {
            // chain rule of the time scaling
            out.set(
                j,
                [x[0], x[1] / big_t, x[2] / (big_t * big_t), x[3] / (big_t * big_t * big_t)],
            );
        }
    }
}

/// A small, seeded, portable random generator (xoshiro256**, seeded by SplitMix64) so that the
/// stochastic searches are reproducible without a dependency.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// The generator for `seed`.
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Self { s: [next(), next(), next(), next()] }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        (result >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// A box of the search space.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// Lower bounds.
    pub lower: Vec<f64>,
    /// Upper bounds.
    pub upper: Vec<f64>,
}

impl Bounds {
    fn check(&self) -> Result<()> {
        if self.lower.len() != self.upper.len() || self.lower.is_empty() {
            return Err(TrajectoryError::InvalidInput(
                "bounds need one lower and one upper value per variable".into(),
            ));
        }
        for (i, (l, u)) in self.lower.iter().zip(&self.upper).enumerate() {
            if !(l.is_finite() && u.is_finite() && l < u) {
                return Err(TrajectoryError::InvalidInput(format!(
                    "bound {i}: [{l}, {u}] is not a finite interval"
                )));
            }
        }
        Ok(())
    }

    fn clamp(&self, x: &mut [f64]) {
        for ((v, l), u) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = v.clamp(*l, *u);
        }
    }

    fn random(&self, rng: &mut Rng) -> Vec<f64> {
        self.lower.iter().zip(&self.upper).map(|(l, u)| rng.range(*l, *u)).collect()
    }
}

/// The result of a search: the best point, its score, and how many evaluations it took.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// The best point found.
    pub x: Vec<f64>,
    /// Its score (infinity if nothing feasible was found).
    pub score: f64,
    /// Evaluations of the objective.
    pub evaluations: usize,
}

/// Basic random search (appendix of chapter 4): uniform draws in the box, keep the best.
pub fn random_search(
    f: &mut dyn FnMut(&[f64]) -> f64,
    bounds: &Bounds,
    iterations: usize,
    seed: u64,
) -> Result<SearchResult> {
    bounds.check()?;
    let mut rng = Rng::new(seed);
    let mut best =
        SearchResult { x: bounds.random(&mut rng), score: f64::INFINITY, evaluations: 0 };
    best.score = f(&best.x);
    best.evaluations = 1;
    for _ in 1..iterations {
        let x = bounds.random(&mut rng);
        let s = f(&x);
        best.evaluations += 1;
        if s < best.score {
            best.x = x;
            best.score = s;
        }
    }
    Ok(best)
}

/// Options of [`hill_climbing`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillClimbing {
    /// The neighbourhood size delta, as a fraction of each bound's width.
    pub step: f64,
    /// Draws.
    pub iterations: usize,
    /// Variable-size variant: the step is multiplied by this factor (< 1) after every
    /// `patience` draws without improvement (1: fixed size).
    pub shrink: f64,
    /// Draws without improvement before the step shrinks.
    pub patience: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for HillClimbing {
    fn default() -> Self {
        Self { step: 0.1, iterations: 500, shrink: 0.7, patience: 20, seed: 1 }
    }
}

/// Hill climbing (appendix): draws in a neighbourhood of the current best (uniform, half-width
/// `step` times the bounds' width), re-centred on improvement; with `shrink < 1` the
/// neighbourhood shrinks when the search stalls (the variable-size variant).
pub fn hill_climbing(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    bounds: &Bounds,
    o: &HillClimbing,
) -> Result<SearchResult> {
    bounds.check()?;
    let mut rng = Rng::new(o.seed);
    let mut best = SearchResult { x: x0.to_vec(), score: f(x0), evaluations: 1 };
    let mut step = o.step;
    let mut stall = 0;
    for _ in 1..o.iterations {
        let mut x: Vec<f64> = best
            .x
            .iter()
            .zip(bounds.lower.iter().zip(&bounds.upper))
            .map(|(v, (l, u))| v + step * (u - l) * rng.range(-1.0, 1.0))
            .collect();
        bounds.clamp(&mut x);
        let s = f(&x);
        best.evaluations += 1;
        if s < best.score {
            best.x = x;
            best.score = s;
            stall = 0;
        } else {
            stall += 1;
            if stall >= o.patience.max(1) {
                step *= o.shrink;
                stall = 0;
            }
        }
    }
    Ok(best)
}

/// Options of [`simulated_annealing`]: the book's settings (section 4.5) are the defaults, read as
/// Corana et al.'s continuous annealing (digest A.3.7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Annealing {
    /// Temperature reduction factor r_T (0.9).
    pub reduction: f64,
    /// Step adjustments at one temperature, N_T (5).
    pub loops_at_temperature: usize,
    /// Loops (each over every variable) before a step adjustment, N_S (15).
    pub loops_before_step_adjustment: usize,
    /// Temperature levels (2 for the trapezoidal profiles, 70 for splines in the book).
    pub temperature_steps: usize,
    /// Corana's step-adjustment constant c (2).
    pub step_factor: f64,
    /// The initial step of each variable, as a fraction of its bound width (0.25).
    pub initial_step: f64,
    /// Random moves sampled to set Theta0 = -M / ln 0.5 from the median M of the positive
    /// increases (20).
    pub initial_samples: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for Annealing {
    fn default() -> Self {
        Self {
            reduction: 0.9,
            loops_at_temperature: 5,
            loops_before_step_adjustment: 15,
            temperature_steps: 2,
            step_factor: 2.0,
            initial_step: 0.25,
            initial_samples: 20,
            seed: 1,
        }
    }
}

/// Simulated annealing (appendix, Metropolis acceptance, geometric cooling), Corana's
/// variant: each loop proposes `x_k + U(-1, 1) v_k` for every variable in turn; after N_S loops each
/// step v_k grows or shrinks with its acceptance ratio; after N_T adjustments the temperature is
/// multiplied by r_T. Infeasible points score +infinity (never accepted, kept out of the Theta0
/// median); the best point ever seen is returned.
pub fn simulated_annealing(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    bounds: &Bounds,
    o: &Annealing,
) -> Result<SearchResult> {
    bounds.check()?;
    if x0.len() != bounds.lower.len() {
        return Err(TrajectoryError::DofMismatch {
            what: "annealing start",
            expected: bounds.lower.len(),
            got: x0.len(),
        });
    }
    let dims = x0.len();
    let mut rng = Rng::new(o.seed);
    let mut x = x0.to_vec();
    bounds.clamp(&mut x);
    let mut fx = f(&x);
    let mut evaluations = 1;
    let mut best = SearchResult { x: x.clone(), score: fx, evaluations: 0 };
    let mut v: Vec<f64> =
        bounds.lower.iter().zip(&bounds.upper).map(|(l, u)| o.initial_step * (u - l)).collect();
    // Theta0 from the median of the positive increases of random moves
    let mut increases = Vec::new();
    for _ in 0..o.initial_samples {
        let mut y = x.clone();
        for k in 0..dims {
            y[k] += v[k] * rng.range(-1.0, 1.0);
        }
        bounds.clamp(&mut y);
        let fy = f(&y);
        evaluations += 1;
        if fy.is_finite() && fx.is_finite() && fy > fx {
            increases.push(fy - fx);
        }
        if fy < best.score {
            best.x = y.clone();
            best.score = fy;
        }
        if !fx.is_finite() && fy.is_finite() {
            x = y;
            fx = fy;
        }
    }
    increases.sort_by(f64::total_cmp);
    let median = increases.get(increases.len() / 2).copied().unwrap_or(1e-3 * fx.abs().max(1e-9));
    let mut theta = -median / 0.5f64.ln();
    let mut accepted = vec![0usize; dims];
    for _ in 0..o.temperature_steps {
        for _ in 0..o.loops_at_temperature {
            for _ in 0..o.loops_before_step_adjustment {
                for k in 0..dims {
                    let mut y = x.clone();
                    y[k] += v[k] * rng.range(-1.0, 1.0);
                    if y[k] < bounds.lower[k] || y[k] > bounds.upper[k] {
                        y[k] = rng.range(bounds.lower[k], bounds.upper[k]);
                    }
                    let fy = f(&y);
                    evaluations += 1;
                    let delta = fy - fx;
                    // Metropolis
                    let accept =
                        fy.is_finite() && (delta <= 0.0 || rng.uniform() < (-delta / theta).exp());
                    if accept {
                        x = y;
                        fx = fy;
                        accepted[k] += 1;
                        if fx < best.score {
                            best.x = x.clone();
                            best.score = fx;
                        }
                    }
                }
            }
            // step adjustment (Corana: c = 2, target ratio 0.4-0.6)
            for k in 0..dims {
                let ratio = accepted[k] as f64 / o.loops_before_step_adjustment as f64;
                if ratio > 0.6 {
                    v[k] *= 1.0 + o.step_factor * (ratio - 0.6) / 0.4;
                } else if ratio < 0.4 {
                    v[k] /= 1.0 + o.step_factor * (0.4 - ratio) / 0.4;
                }
                v[k] = v[k].min(bounds.upper[k] - bounds.lower[k]);
                accepted[k] = 0;
            }
        }
        theta *= o.reduction;
    }
    best.evaluations = evaluations;
    Ok(best)
}

/// The result of a kinodynamic optimisation.
#[derive(Debug, Clone)]
pub struct KinodynamicSolution<S: Shape> {
    /// The best profile scaled to its duration.
    pub trajectory: ScaledTrajectory<S>,
    /// Its evaluation.
    pub evaluation: Evaluation,
    /// The search's parameters of the best profile and the evaluations made.
    pub search: SearchResult,
}

/// Optimises the switching points `(xi_a, xi_b)` of a (smoothed) trapezoid (section 4.4.3) by
/// simulated annealing from (1/3, 2/3), then polishes the best point by variable-size hill
/// climbing (`polish` draws; 0 for the book's annealing alone).
pub fn optimize_trapezoid(
    problem: &KinodynamicProblem,
    kind: TrapezoidKind,
    start: &[f64],
    goal: &[f64],
    annealing: &Annealing,
    polish: usize,
) -> Result<KinodynamicSolution<TrapezoidShape>> {
    problem.check()?;
    let mut data = problem.robot.dynamics_data();
    // validate the inputs once
    TrapezoidShape::new(kind, start, goal, 1.0 / 3.0, 2.0 / 3.0)?;
    let eps = 1e-3;
    let bounds = Bounds { lower: vec![eps, eps], upper: vec![1.0 - eps, 1.0 - eps] };
    let mut failure: Option<TrajectoryError> = None;
    let mut score = |x: &[f64]| -> f64 {
        let Ok(shape) = TrapezoidShape::new(kind, start, goal, x[0], x[1]) else {
            return f64::INFINITY; // xi_a > xi_b: not a trapezoid
        };
        match problem.evaluate(&shape, &mut data) {
            Ok(Some(e)) => e.cost,
            Ok(None) => f64::INFINITY,
            Err(e) => {
                failure.get_or_insert(e);
                f64::INFINITY
            }
        }
    };
    let mut search = simulated_annealing(&mut score, &[1.0 / 3.0, 2.0 / 3.0], &bounds, annealing)?;
    if polish > 0 {
        let o = HillClimbing {
            step: 0.02,
            iterations: polish,
            shrink: 0.6,
            patience: 10,
            seed: annealing.seed ^ 0x5A5A,
        };
        let polished = hill_climbing(&mut score, &search.x, &bounds, &o)?;
        let evaluations = search.evaluations + polished.evaluations;
        if polished.score < search.score {
            search = polished;
        }
        search.evaluations = evaluations;
    }
    if let Some(e) = failure {
        return Err(e);
    }
    if !search.score.is_finite() {
        return Err(TrajectoryError::Infeasible("no feasible trapezoid found".into()));
    }
    let shape = TrapezoidShape::new(kind, start, goal, search.x[0], search.x[1])?;
    let evaluation = problem
        .evaluate(&shape, &mut data)?
        .ok_or_else(|| TrajectoryError::Infeasible("the best trapezoid is infeasible".into()))?;
    Ok(KinodynamicSolution {
        trajectory: ScaledTrajectory { shape, duration: evaluation.duration },
        evaluation,
        search,
    })
}

/// Optimises a direct spline profile (section 4.4.2.2, choice (ii); the book's "cubic spline with
/// free nodes"): clamped splines through nodes at the fixed abscissae `knots`, whose ordinates
/// (one per joint and node) are the unknowns, bounded to `[min - span, max + span]` of each
/// joint's motion (span = |D_j|, at least 0.5 rad). Annealing from the straight line, then
/// hill-climbing polish.
pub fn optimize_spline(
    problem: &KinodynamicProblem,
    start: &[f64],
    goal: &[f64],
    knots: &[f64],
    annealing: &Annealing,
    polish: usize,
) -> Result<KinodynamicSolution<SplineShape>> {
    problem.check()?;
    let n = problem.robot.dof();
    check_finite("start", start, n)?;
    check_finite("goal", goal, n)?;
    let mut data = problem.robot.dynamics_data();
    let mut x0 = Vec::new();
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for &k in knots {
        for j in 0..n {
            x0.push(start[j] + k * (goal[j] - start[j]));
            let span = (goal[j] - start[j]).abs().max(0.5);
            lower.push(start[j].min(goal[j]) - span);
            upper.push(start[j].max(goal[j]) + span);
        }
    }
    let bounds = Bounds { lower, upper };
    let nodes_of = |x: &[f64]| -> Vec<Vec<f64>> { x.chunks(n).map(|c| c.to_vec()).collect() };
    SplineShape::new(start, goal, knots, &nodes_of(&x0))?;
    let mut failure: Option<TrajectoryError> = None;
    let mut score = |x: &[f64]| -> f64 {
        let Ok(shape) = SplineShape::new(start, goal, knots, &nodes_of(x)) else {
            return f64::INFINITY;
        };
        match problem.evaluate(&shape, &mut data) {
            Ok(Some(e)) => e.cost,
            Ok(None) => f64::INFINITY,
            Err(e) => {
                failure.get_or_insert(e);
                f64::INFINITY
            }
        }
    };
    let mut search = simulated_annealing(&mut score, &x0, &bounds, annealing)?;
    if polish > 0 {
        let o = HillClimbing {
            step: 0.02,
            iterations: polish,
            shrink: 0.6,
            patience: 10,
            seed: annealing.seed ^ 0xA5A5,
        };
        let polished = hill_climbing(&mut score, &search.x, &bounds, &o)?;
        let evaluations = search.evaluations + polished.evaluations;
        if polished.score < search.score {
            search = polished;
        }
        search.evaluations = evaluations;
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let shape = SplineShape::new(start, goal, knots, &nodes_of(&search.x))?;
    let evaluation = problem
        .evaluate(&shape, &mut data)?
        .ok_or_else(|| TrajectoryError::Infeasible("no feasible spline profile found".into()))?;
    Ok(KinodynamicSolution {
        trajectory: ScaledTrajectory { shape, duration: evaluation.duration },
        evaluation,
        search,
    })
}

/// The horizontal IBM SCARA of section 4.5.1 (Table 4.2) with the digest's correction
/// (A.4.1): Izz1 = 1.5 kg m² (a lost decimal point) and both Izz about the joint axes
/// (Khalil's ZZ_j), so that `A11 = 10.4 + 7 cos q2`, `A12 = 4 + 3.5 cos q2`, `A22 = 4`.
/// Link lengths 0.7 and 0.625 m (the tool at the tip); both axes vertical (no gravity torque).
/// Limits of [LAZ 96]: kv = (1.2, 2) rad/s, Gamma_max = (3.5, 3.5) N m.
pub fn ibm_scara() -> Robot {
    let mut robot = Robot::from_mdh(
        "IBM SCARA (section 4.5.1, corrected inertia)",
        &[
            (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(0.0, 0.7, 0.0, 0.0)),
        ],
    )
    .with_tool(kinesight_spatial::Pose::translation(0.625, 0.0, 0.0));
    let joints = robot.joints_mut();
    // link 1: m = 5 kg, centre of mass 0.35 m out; ZZ1 about the joint axis 1.5 kg m²
    joints[0].inertia = LinkInertia { zz: 1.5, mx: 5.0 * 0.35, m: 5.0, ..LinkInertia::default() };
    // link 2: m = 10 kg, centre of mass 0.5 m out; ZZ2 about the joint axis 4 kg m²
    joints[1].inertia = LinkInertia { zz: 4.0, mx: 10.0 * 0.5, m: 10.0, ..LinkInertia::default() };
    robot
}

/// The limits of [`ibm_scara`]: `(kv, Gamma_max)`.
pub const IBM_SCARA_LIMITS: ([f64; 2], [f64; 2]) = ([1.2, 2.0], [3.5, 3.5]);
