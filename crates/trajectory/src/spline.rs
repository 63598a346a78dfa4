//! Cubic splines (C²) through via points, with natural (`y'' = 0`) or clamped (given `y'`) end
//! conditions: MATLAB's `csape` with the two end conditions the book uses (section 4.4.2.2:
//! natural splines for the paths p(r), clamped ones for the motion profiles r(xi) and for
//! via-point trajectories).
//!
//! [`CubicSpline`] is one scalar spline; [`SplineTrajectory`] is one per joint on shared time
//! knots, either at given times or at the smallest uniform time scale that respects velocity,
//! acceleration and jerk limits ([`SplineTrajectory::time_scaled`]).

use crate::error::{Result, TrajectoryError, check_all_finite, check_finite};
use crate::ptp::{KinematicLimits, trapezoidal_law};
use crate::sample::{JointSample, JointTrajectory};

/// The end conditions of a cubic spline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndCondition {
    /// Zero second derivative at both ends.
    Natural,
    /// Given first derivatives at the start and at the end.
    Clamped {
        /// y'(x_0).
        start: f64,
        /// y'(x_n).
        end: f64,
    },
}

/// A scalar cubic spline: on `[x_i, x_{i+1}]`, `y = c0 + c1 s + c2 s² + c3 s³` with `s = x - x_i`.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    knots: Vec<f64>,
    coefficients: Vec<[f64; 4]>,
    /// The value at the last knot (returned exactly there).
    last_value: f64,
}

impl CubicSpline {
    /// The interpolating spline through `(knots[i], values[i])`, knots strictly increasing, at
    /// least two of them. Solves the tridiagonal system for the knot second derivatives (Thomas
    /// algorithm, diagonally dominant so no pivoting is needed).
    pub fn new(knots: &[f64], values: &[f64], end: EndCondition) -> Result<Self> {
        let n = knots.len();
        if n < 2 {
            return Err(TrajectoryError::InvalidInput(format!(
                "a spline needs at least 2 knots, got {n}"
            )));
        }
        check_finite("spline knots", knots, n)?;
        check_finite("spline values", values, n)?;
        if let Some(i) = knots.windows(2).position(|w| !(w[1] > w[0])) {
            return Err(TrajectoryError::InvalidInput(format!(
                "spline knots must increase strictly: knot {} = {} is not above knot {} = {}",
                i + 1,
                knots[i + 1],
                i,
                knots[i]
            )));
        }
        if let EndCondition::Clamped { start, end } = end {
            check_all_finite("spline end slopes", &[start, end])?;
        }
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (values[i + 1] - values[i]) / h[i]).collect();
        // tridiagonal system sub[i] M[i-1] + diag[i] M[i] + sup[i] M[i+1] = rhs[i]
        let mut sub = vec![0.0; n];
        let mut diag = vec![1.0; n];
        let mut sup = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        for i in 1..n - 1 {
            sub[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            sup[i] = h[i];
            rhs[i] = 6.0 * (slope[i] - slope[i - 1]);
        }
        match end {
            EndCondition::Natural => {} // M_0 = M_n = 0 (diag 1, rhs 0)
            EndCondition::Clamped { start, end } => {
                diag[0] = 2.0 * h[0];
                sup[0] = h[0];
                rhs[0] = 6.0 * (slope[0] - start);
                sub[n - 1] = h[n - 2];
                diag[n - 1] = 2.0 * h[n - 2];
                rhs[n - 1] = 6.0 * (end - slope[n - 2]);
            }
        }
        // Thomas algorithm
        for i in 1..n {
            let w = sub[i] / diag[i - 1];
            diag[i] -= w * sup[i - 1];
            rhs[i] -= w * rhs[i - 1];
        }
        let mut m = vec![0.0; n];
        m[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (rhs[i] - sup[i] * m[i + 1]) / diag[i];
        }
        let coefficients = (0..n - 1)
            .map(|i| {
                [
                    values[i],
                    slope[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0,
                    m[i] / 2.0,
                    (m[i + 1] - m[i]) / (6.0 * h[i]),
                ]
            })
            .collect();
        Ok(Self { knots: knots.to_vec(), coefficients, last_value: values[n - 1] })
    }

    /// The knots.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The polynomial coefficients `[c0, c1, c2, c3]` of each piece.
    pub fn coefficients(&self) -> &[[f64; 4]] {
        &self.coefficients
    }

    /// The piece containing `x` (clamped to the end pieces).
    #[inline]
    fn piece(&self, x: f64) -> usize {
        let last = self.coefficients.len() - 1;
        // partition_point: the number of interior knots <= x
        self.knots[1..=last].partition_point(|k| *k <= x).min(last)
    }

    /// `[y, y', y'', y''']` at `x`; outside the knots the end pieces are extended.
    pub fn eval(&self, x: f64) -> [f64; 4] {
        let i = self.piece(x);
        let [c0, c1, c2, c3] = self.coefficients[i];
        let s = x - self.knots[i];
        let at_end = x == self.knots[self.knots.len() - 1];
        [
            if at_end { self.last_value } else { c0 + s * (c1 + s * (c2 + s * c3)) },
            c1 + s * (2.0 * c2 + s * 3.0 * c3),
            2.0 * c2 + 6.0 * c3 * s,
            6.0 * c3,
        ]
    }

    /// The exact maxima of `|y'|`, `|y''|` and `|y'''|` over the knot range (y' is quadratic on
    /// each piece: its extremum is at an end or at `s = -c2/(3 c3)`; y'' is linear).
    pub fn derivative_maxima(&self) -> [f64; 3] {
        let mut out = [0.0_f64; 3];
        for (i, &[_, c1, c2, c3]) in self.coefficients.iter().enumerate() {
            let h = self.knots[i + 1] - self.knots[i];
            let d1 = |s: f64| c1 + s * (2.0 * c2 + s * 3.0 * c3);
            let mut v = d1(0.0).abs().max(d1(h).abs());
            if c3 != 0.0 {
                let s = -c2 / (3.0 * c3);
                if s > 0.0 && s < h {
                    v = v.max(d1(s).abs());
                }
            }
            out[0] = out[0].max(v);
            out[1] = out[1].max((2.0 * c2).abs().max((2.0 * c2 + 6.0 * c3 * h).abs()));
            out[2] = out[2].max((6.0 * c3).abs());
        }
        out
    }
}

/// The end conditions of a multi-joint spline trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum SplineEnds {
    /// Natural splines (zero acceleration at both ends, free velocity).
    Natural,
    /// Clamped splines with zero velocity at both ends (start and stop at rest).
    Rest,
    /// Clamped splines with the given start and end velocities (one per joint).
    Clamped {
        /// q'(t_0).
        start: Vec<f64>,
        /// q'(t_n).
        end: Vec<f64>,
    },
}

/// A joint-space trajectory through via points: one [`CubicSpline`] per joint on shared time
/// knots (class 2 of section 4.1: two points through via points).
#[derive(Debug, Clone, PartialEq)]
pub struct SplineTrajectory {
    times: Vec<f64>,
    splines: Vec<CubicSpline>,
}

impl SplineTrajectory {
    /// Splines through `points[k]` (one configuration per knot, all of one length) at
    /// `times[k]` (strictly increasing; shifted so that the trajectory starts at t = 0).
    pub fn new(times: &[f64], points: &[Vec<f64>], ends: &SplineEnds) -> Result<Self> {
        if times.len() != points.len() {
            return Err(TrajectoryError::DofMismatch {
                what: "via-point times",
                expected: points.len(),
                got: times.len(),
            });
        }
        let Some(first) = points.first() else {
            return Err(TrajectoryError::InvalidInput("no via points".into()));
        };
        let dof = first.len();
        for p in points {
            check_finite("via point", p, dof)?;
        }
        check_all_finite("via-point times", times)?;
        let t0 = times[0];
        let knots: Vec<f64> = times.iter().map(|t| t - t0).collect();
        let mut splines = Vec::with_capacity(dof);
        for j in 0..dof {
            let values: Vec<f64> = points.iter().map(|p| p[j]).collect();
            let end = match ends {
                SplineEnds::Natural => EndCondition::Natural,
                SplineEnds::Rest => EndCondition::Clamped { start: 0.0, end: 0.0 },
                SplineEnds::Clamped { start, end } => {
                    check_finite("start velocity", start, dof)?;
                    check_finite("end velocity", end, dof)?;
                    EndCondition::Clamped { start: start[j], end: end[j] }
                }
            };
            splines.push(CubicSpline::new(&knots, &values, end)?);
        }
        Ok(Self { times: knots, splines })
    }

    /// Splines through `points` at the smallest uniform time scale that keeps every joint within
    /// `limits` (velocity, acceleration and, when given, jerk; ends `Natural` or `Rest` only, for
    /// which scaling the times by s scales the k-th derivative by s^-k exactly).
    ///
    /// The knot spacing starts from the synchronised minimum-time trapezoid of each segment
    /// ([`trapezoidal_law`]), then all times are scaled by
    /// `s = max_j max(max|q'_j|/kv_j, sqrt(max|q''_j|/ka_j), cbrt(max|q'''_j|/kJ_j))`, so the
    /// binding limit is met with equality.
    pub fn time_scaled(
        points: &[Vec<f64>],
        ends: &SplineEnds,
        limits: &KinematicLimits,
    ) -> Result<Self> {
        if matches!(ends, SplineEnds::Clamped { .. }) {
            return Err(TrajectoryError::InvalidInput(
                "time scaling keeps only natural or rest end conditions (a clamped slope would \
                 change with the scale)"
                    .into(),
            ));
        }
        if points.len() < 2 {
            return Err(TrajectoryError::InvalidInput(format!(
                "a via-point trajectory needs at least 2 points, got {}",
                points.len()
            )));
        }
        let dof = points[0].len();
        limits.check(dof)?;
        let mut times = vec![0.0; points.len()];
        for k in 1..points.len() {
            check_finite("via point", &points[k], dof)?;
            let d: Vec<f64> = points[k].iter().zip(&points[k - 1]).map(|(b, a)| b - a).collect();
            let step = trapezoidal_law(&d, limits).duration();
            // a repeated point still needs a knot interval: use a small share of the limits' scale
            times[k] = times[k - 1] + if step > 0.0 { step } else { 1e-3 };
        }
        let unit = Self::new(&times, points, ends)?;
        let mut scale: f64 = 0.0;
        for (j, s) in unit.splines.iter().enumerate() {
            let [v, a, jerk] = s.derivative_maxima();
            scale = scale.max(v / limits.velocity[j]).max((a / limits.acceleration[j]).sqrt());
            if let Some(kj) = &limits.jerk {
                scale = scale.max((jerk / kj[j]).cbrt());
            }
        }
        if !(scale > 0.0 && scale.is_finite()) {
            return Ok(unit); // no motion at all
        }
        let scaled: Vec<f64> = times.iter().map(|t| t * scale).collect();
        Self::new(&scaled, points, ends)
    }

    /// The time knots (starting at 0).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The spline of joint `j`.
    pub fn spline(&self, j: usize) -> Option<&CubicSpline> {
        self.splines.get(j)
    }
}

impl JointTrajectory for SplineTrajectory {
    fn dof(&self) -> usize {
        self.splines.len()
    }

    fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        out.resize(self.dof());
        let t = t.clamp(0.0, self.duration());
        for (j, s) in self.splines.iter().enumerate() {
            out.set(j, s.eval(t));
        }
    }
}
