//! Joint-space point-to-point motion under kinematic limits (section 4.2):
//! `q(t) = q_ini + r(t) D`, `D = q_fin - q_ini` [4.1]/[4.2], with one normalised motion law
//! `r(t)`, `r(0) = 0`, `r(T) = 1`, shared by every joint (homothetic synchronisation [4.13]: all
//! joints start and stop together and the joint-space path is a straight line).
//!
//! Laws ([`MotionLaw`]): the quintic polynomial [4.3], the trapezoidal velocity profile
//! [4.9]-[4.12], the smoothed (C², jerk-bounded) trapezoid [4.23]-[4.34], and the double-S
//! trapezoidal-acceleration profile of Fig. 4.5b [CAS 84].
//!
//! Minimum times use the normalised form of the digest (proven equal to the book's
//! [4.20]-[4.22], see [`trapezoidal_sync_book`]): with `A = min_j ka_j/|D_j|` and
//! `V = min_j kv_j/|D_j|` over the moving joints, the normalised law must satisfy
//! `|r'| <= V`, `|r''| <= A` (and `|r'''| <= min_j kJ_j/|D_j|`), which bounds every joint by its own
//! limit.

use crate::error::{Result, TrajectoryError, check_finite, check_positive};
use crate::sample::{JointSample, JointTrajectory};

/// Per-joint kinematic limits: |q'| <= velocity, |q''| <= acceleration, and optionally
/// |q'''| <= jerk.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicLimits {
    /// kv_j (rad/s or m/s), > 0.
    pub velocity: Vec<f64>,
    /// ka_j (rad/s² or m/s²), > 0.
    pub acceleration: Vec<f64>,
    /// kJ_j (rad/s³ or m/s³), > 0, when the jerk is bounded.
    pub jerk: Option<Vec<f64>>,
}

impl KinematicLimits {
    /// Velocity and acceleration limits, no jerk limit.
    pub fn new(velocity: Vec<f64>, acceleration: Vec<f64>) -> Self {
        Self { velocity, acceleration, jerk: None }
    }

    /// Adds a jerk limit.
    pub fn with_jerk(mut self, jerk: Vec<f64>) -> Self {
        self.jerk = Some(jerk);
        self
    }

    /// The same limit on each of `dof` joints.
    pub fn uniform(dof: usize, velocity: f64, acceleration: f64, jerk: Option<f64>) -> Self {
        Self {
            velocity: vec![velocity; dof],
            acceleration: vec![acceleration; dof],
            jerk: jerk.map(|j| vec![j; dof]),
        }
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.velocity.len()
    }

    /// Checks `dof` entries, each finite and > 0.
    pub fn check(&self, dof: usize) -> Result<()> {
        check_positive("max_velocity", &self.velocity, dof)?;
        check_positive("max_acceleration", &self.acceleration, dof)?;
        if let Some(j) = &self.jerk {
            check_positive("max_jerk", j, dof)?;
        }
        Ok(())
    }

    /// The jerk limits, or an error naming `law` when there are none.
    fn jerk_or(&self, law: &'static str) -> Result<&[f64]> {
        self.jerk.as_deref().ok_or_else(|| {
            TrajectoryError::InvalidInput(format!("the {law} profile needs jerk limits"))
        })
    }
}

/// A normalised motion law r(t) on [0, T]: r(0) = 0, r(T) = 1, r' = r'' = 0 at both ends (except
/// for the trapezoid's acceleration, which jumps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionLaw {
    /// The fifth-order polynomial [4.3]: `r = 10 x^3 - 15 x^4 + 6 x^5`, x = t/T. C², jerk
    /// bounded (60/T³ at the ends).
    Quintic {
        /// T (s).
        duration: f64,
    },
    /// The trapezoidal velocity profile [4.10] (bang-coast-bang acceleration). C¹.
    Trapezoidal {
        /// T (s).
        duration: f64,
        /// tau, the acceleration (and deceleration) time (s), 0 < tau <= T/2.
        accel_time: f64,
    },
    /// The smoothed trapezoid [4.34]: quartic acceleration and deceleration phases (a parabolic
    /// acceleration bump, Fig. 4.5a). C², jerk bounded (6 V/tau_s² at the phase ends).
    Smoothed {
        /// T_s (s).
        duration: f64,
        /// tau_s, the acceleration time (s), 0 < tau_s <= T_s/2.
        accel_time: f64,
    },
    /// The double-S profile (trapezoidal acceleration, Fig. 4.5b [CAS 84]): seven phases of
    /// constant jerk ±jerk or 0. C², the time-optimal rest-to-rest law under velocity,
    /// acceleration and jerk bounds.
    DoubleS {
        /// The jerk-ramp time Tj (s).
        jerk_time: f64,
        /// The acceleration-phase time Ta >= 2 Tj (s).
        accel_time: f64,
        /// The cruise time Tv >= 0 (s).
        cruise_time: f64,
        /// The normalised jerk r''' of the ramps (1/s³).
        jerk: f64,
    },
}

impl MotionLaw {
    /// The duration T.
    pub fn duration(&self) -> f64 {
        match *self {
            MotionLaw::Quintic { duration }
            | MotionLaw::Trapezoidal { duration, .. }
            | MotionLaw::Smoothed { duration, .. } => duration,
            MotionLaw::DoubleS { accel_time, cruise_time, .. } => 2.0 * accel_time + cruise_time,
        }
    }

    /// `[r, r', r'', r''']` at time `t` (clamped to [0, T]).
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let duration = self.duration();
        if !(duration > 0.0) {
            return [if t > 0.0 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0];
        }
        if !(t > 0.0) {
            return [0.0, 0.0, 0.0, 0.0];
        }
        if t >= duration {
            return [1.0, 0.0, 0.0, 0.0];
        }
        match *self {
            MotionLaw::Quintic { duration: big_t } => {
                // [4.3] and its derivatives (digest A.1.1)
                let x = t / big_t;
                let r = x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
                let v = 30.0 * x * x * (x - 1.0) * (x - 1.0) / big_t;
                let a = 60.0 * x * (x - 1.0) * (2.0 * x - 1.0) / (big_t * big_t);
                let j = (360.0 * x * x - 360.0 * x + 60.0) / (big_t * big_t * big_t);
                [r, v, a, j]
            }
            MotionLaw::Trapezoidal { duration: big_t, accel_time: tau } => {
                // [4.10] with D = 1
                let k = tau * (big_t - tau);
                if t <= tau {
                    [t * t / (2.0 * k), t / k, 1.0 / k, 0.0]
                } else if t <= big_t - tau {
                    [(2.0 * t - tau) / (2.0 * (big_t - tau)), 1.0 / (big_t - tau), 0.0, 0.0]
                } else {
                    let u = big_t - t;
                    [1.0 - u * u / (2.0 * k), u / k, -1.0 / k, 0.0]
                }
            }
            MotionLaw::Smoothed { duration: big_t, accel_time: tau } => {
                // [4.34] with D = 1: g(t) = (2t³/tau² - t⁴/tau³) / (2(T - tau))
                let c = 1.0 / (2.0 * (big_t - tau));
                let g = |s: f64| -> [f64; 4] {
                    let (t2, t3) = (tau * tau, tau * tau * tau);
                    [
                        c * (2.0 * s * s * s / t2 - s * s * s * s / t3),
                        c * (6.0 * s * s / t2 - 4.0 * s * s * s / t3),
                        c * (12.0 * s / t2 - 12.0 * s * s / t3),
                        c * (12.0 / t2 - 24.0 * s / t3),
                    ]
                };
                if t <= tau {
                    g(t)
                } else if t <= big_t - tau {
                    [(2.0 * t - tau) / (2.0 * (big_t - tau)), 1.0 / (big_t - tau), 0.0, 0.0]
                } else {
                    let [r, v, a, j] = g(big_t - t);
                    [1.0 - r, v, -a, j]
                }
            }
            MotionLaw::DoubleS { jerk_time, accel_time, cruise_time, jerk } => {
                let v_lim = jerk * jerk_time * (accel_time - jerk_time);
                if t <= accel_time {
                    double_s_accel(t, jerk_time, accel_time, jerk)
                } else if t <= accel_time + cruise_time {
                    [v_lim * accel_time / 2.0 + v_lim * (t - accel_time), v_lim, 0.0, 0.0]
                } else {
                    let [r, v, a, j] = double_s_accel(duration - t, jerk_time, accel_time, jerk);
                    [1.0 - r, v, -a, j]
                }
            }
        }
    }

    /// The maxima of `|r'|`, `|r''|` and `|r'''|` (closed forms: [4.4], [4.5], [4.29] and the
    /// digest's derived jerk maxima). The trapezoid's jerk is a Dirac: infinity.
    pub fn maxima(&self) -> [f64; 3] {
        match *self {
            MotionLaw::Quintic { duration: t } => [
                15.0 / (8.0 * t),                // [4.4]
                10.0 / (3.0_f64.sqrt() * t * t), // [4.5]
                60.0 / (t * t * t),              // [DERIVED]
            ],
            MotionLaw::Trapezoidal { duration: t, accel_time: tau } => {
                [1.0 / (t - tau), 1.0 / (tau * (t - tau)), f64::INFINITY]
            }
            MotionLaw::Smoothed { duration: t, accel_time: tau } => {
                let v = 1.0 / (t - tau);
                [v, 1.5 * v / tau, 6.0 * v / (tau * tau)] // [4.29], [DERIVED]
            }
            MotionLaw::DoubleS { jerk_time, accel_time, jerk, .. } => {
                [jerk * jerk_time * (accel_time - jerk_time), jerk * jerk_time, jerk]
            }
        }
    }
}

/// The acceleration phase of the double-S law on [0, Ta], `[r, r', r'', r''']`.
fn double_s_accel(t: f64, tj: f64, ta: f64, jerk: f64) -> [f64; 4] {
    let a_lim = jerk * tj;
    let v_lim = a_lim * (ta - tj);
    if t <= tj {
        [jerk * t * t * t / 6.0, jerk * t * t / 2.0, jerk * t, jerk]
    } else if t <= ta - tj {
        let s = t - tj;
        [
            jerk * tj * tj * tj / 6.0 + jerk * tj * tj / 2.0 * s + a_lim * s * s / 2.0,
            jerk * tj * tj / 2.0 + a_lim * s,
            a_lim,
            0.0,
        ]
    } else {
        // mirror of the start: the phase is symmetric about Ta/2, r(Ta) = v_lim Ta / 2
        let w = ta - t;
        [
            v_lim * ta / 2.0 - v_lim * w + jerk * w * w * w / 6.0,
            v_lim - jerk * w * w / 2.0,
            jerk * w,
            -jerk,
        ]
    }
}

/// The normalised limits of a motion `D` under `limits`: `(V, A, J)` with
/// `V = min kv_j/|D_j|` etc. over the joints with `D_j != 0` (infinity when none moves; J is
/// infinity without jerk limits).
fn normalised_limits(d: &[f64], limits: &KinematicLimits) -> (f64, f64, f64) {
    let mut v = f64::INFINITY;
    let mut a = f64::INFINITY;
    let mut jerk = f64::INFINITY;
    for (j, &dj) in d.iter().enumerate() {
        let m = dj.abs();
        if m == 0.0 {
            continue;
        }
        v = v.min(limits.velocity[j] / m);
        a = a.min(limits.acceleration[j] / m);
        if let Some(k) = &limits.jerk {
            jerk = jerk.min(k[j] / m);
        }
    }
    (v, a, jerk)
}

/// The minimum-time quintic law [4.6]: `T = max_j max(15|D_j|/(8 kv_j), sqrt(10|D_j|/(√3 ka_j)))`
/// and, with jerk limits, `T >= (60|D_j|/kJ_j)^(1/3)` (derived in the digest).
pub fn quintic_law(d: &[f64], limits: &KinematicLimits) -> MotionLaw {
    let (v, a, j) = normalised_limits(d, limits);
    let t = (15.0 / (8.0 * v)).max((10.0 / (3.0_f64.sqrt() * a)).sqrt()).max((60.0 / j).cbrt());
    MotionLaw::Quintic { duration: if t.is_finite() { t } else { 0.0 } }
}

/// The minimum-time synchronised trapezoid, normalised form of the digest:
/// `V = min(min_j kv_j/|D_j|, sqrt(A))` (which includes the cap [4.8]), `tau = V/A`,
/// `T = tau + 1/V` ([4.12] for the normalised joint).
pub fn trapezoidal_law(d: &[f64], limits: &KinematicLimits) -> MotionLaw {
    let (v, a, _) = normalised_limits(d, limits);
    if !a.is_finite() {
        return MotionLaw::Trapezoidal { duration: 0.0, accel_time: 0.0 };
    }
    let v = v.min(a.sqrt());
    let tau = v / a;
    MotionLaw::Trapezoidal { duration: tau + 1.0 / v, accel_time: tau }
}

/// The minimum-time synchronised smoothed trapezoid. Without jerk limits, the digest's form
/// `V = min(min_j kv_j/|D_j|, sqrt(2A/3))` (the cap [4.33]), `tau_s = 1.5 V/A` [4.30],
/// `T_s = tau_s + 1/V` [4.32]. With jerk limits the peak jerk `6 V/tau_s²` (derived in the digest) must stay
/// below `Jn = min_j kJ_j/|D_j|` too: `V = min(V, sqrt(2A/3), (Jn/6)^(1/3))`,
/// `tau_s = max(1.5 V/A, sqrt(6 V/Jn))` (T decreases with V on that range, so this is the minimum).
pub fn smoothed_law(d: &[f64], limits: &KinematicLimits) -> MotionLaw {
    let (v, a, j) = normalised_limits(d, limits);
    if !a.is_finite() {
        return MotionLaw::Smoothed { duration: 0.0, accel_time: 0.0 };
    }
    let v = v.min((2.0 * a / 3.0).sqrt()).min((j / 6.0).cbrt());
    let tau = (1.5 * v / a).max((6.0 * v / j).sqrt());
    // tau <= 1/V by the caps; guard the rounding so that the cruise is never negative
    let tau = tau.min(1.0 / v);
    MotionLaw::Smoothed { duration: tau + 1.0 / v, accel_time: tau }
}

/// The minimum-time double-S law for a unit rest-to-rest move under normalised limits (V, A, J)
/// (Biagiotti & Melchiorri's case analysis of the [CAS 84] profile).
pub fn double_s_law(d: &[f64], limits: &KinematicLimits) -> Result<MotionLaw> {
    limits.jerk_or("double-S")?;
    let (v, a, j) = normalised_limits(d, limits);
    if !a.is_finite() {
        return Ok(MotionLaw::DoubleS {
            jerk_time: 0.0,
            accel_time: 0.0,
            cruise_time: 0.0,
            jerk: 0.0,
        });
    }
    // velocity limit reached?
    let (mut tj, mut ta) = if v * j >= a * a {
        (a / j, a / j + v / a)
    } else {
        ((v / j).sqrt(), 2.0 * (v / j).sqrt())
    };
    let mut tv = 1.0 / v - ta;
    if tv < 0.0 {
        tv = 0.0;
        tj = a / j;
        ta = 0.5 * (tj + (tj * tj + 4.0 / a).sqrt());
        if ta < 2.0 * tj {
            tj = (0.5 / j).cbrt();
            ta = 2.0 * tj;
        }
    }
    Ok(MotionLaw::DoubleS { jerk_time: tj, accel_time: ta, cruise_time: tv, jerk: j })
}

/// The per-joint (unsynchronised) minimum times of the quintic law [4.6]:
/// `T_j = max(15|D_j|/(8 kv_j), sqrt(10|D_j|/(√3 ka_j)))`.
pub fn quintic_joint_times(d: &[f64], limits: &KinematicLimits) -> Vec<f64> {
    d.iter()
        .enumerate()
        .map(|(j, dj)| {
            let m = dj.abs();
            (15.0 * m / (8.0 * limits.velocity[j]))
                .max((10.0 * m / (3.0_f64.sqrt() * limits.acceleration[j])).sqrt())
        })
        .collect()
}

/// The per-joint (unsynchronised) trapezoid: the saturation test [4.7], the cap [4.8] and
/// `tau_j = kv_j/ka_j`, `T_j = kv_j/ka_j + |D_j|/kv_j` [4.12]. Returns `(tau_j, T_j)` per joint
/// (zeros for a joint that does not move).
pub fn trapezoidal_joint_times(d: &[f64], limits: &KinematicLimits) -> Vec<(f64, f64)> {
    d.iter()
        .enumerate()
        .map(|(j, dj)| {
            let m = dj.abs();
            if m == 0.0 {
                return (0.0, 0.0);
            }
            let ka = limits.acceleration[j];
            let kv = limits.velocity[j].min((m * ka).sqrt()); // [4.7]/[4.8]
            (kv / ka, kv / ka + m / kv)
        })
        .collect()
}

/// The book's synchronised trapezoid [4.20]-[4.22] with the cap [4.8] applied first, joint 1
/// being the first joint that moves: returns `(lambda_1, nu_1, tau, T)` (all zero when no joint
/// moves). Kept to cross-check the normalised form [`trapezoidal_law`], which gives the same tau
/// and T.
pub fn trapezoidal_sync_book(d: &[f64], limits: &KinematicLimits) -> (f64, f64, f64, f64) {
    let capped: Vec<f64> = d
        .iter()
        .enumerate()
        .map(|(j, dj)| limits.velocity[j].min((dj.abs() * limits.acceleration[j]).sqrt()))
        .collect();
    let Some(r) = d.iter().position(|x| *x != 0.0) else {
        return (0.0, 0.0, 0.0, 0.0);
    };
    let (d1, kv1, ka1) = (d[r].abs(), capped[r], limits.acceleration[r]);
    let mut lambda: f64 = 1.0;
    let mut nu: f64 = 1.0;
    for (j, dj) in d.iter().enumerate() {
        if j == r || *dj == 0.0 {
            continue;
        }
        lambda = lambda.min(capped[j] * d1 / (kv1 * dj.abs())); // [4.22]
        nu = nu.min(limits.acceleration[j] * d1 / (ka1 * dj.abs()));
    }
    let tau = lambda * kv1 / (nu * ka1); // [4.21]
    (lambda, nu, tau, tau + d1 / (lambda * kv1)) // [4.15]
}

/// Which motion law to use, for generators that take any (task-space lines, the CLI).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// [`quintic_law`].
    Quintic,
    /// [`trapezoidal_law`].
    Trapezoidal,
    /// [`smoothed_law`].
    Smoothed,
    /// [`double_s_law`] (needs jerk limits).
    DoubleS,
}

impl Profile {
    /// The minimum-time synchronised law of this kind for the motion `d` under `limits`.
    pub fn law(self, d: &[f64], limits: &KinematicLimits) -> Result<MotionLaw> {
        check_finite("displacement", d, d.len())?;
        limits.check(d.len())?;
        Ok(match self {
            Profile::Quintic => quintic_law(d, limits),
            Profile::Trapezoidal => trapezoidal_law(d, limits),
            Profile::Smoothed => smoothed_law(d, limits),
            Profile::DoubleS => double_s_law(d, limits)?,
        })
    }
}

/// A synchronised point-to-point motion `q(t) = q_ini + r(t) D` [4.1].
#[derive(Debug, Clone, PartialEq)]
pub struct PointToPoint {
    start: Vec<f64>,
    goal: Vec<f64>,
    displacement: Vec<f64>,
    law: MotionLaw,
}

impl PointToPoint {
    /// A motion from `start` to `goal` along the given law (its duration is used as is).
    pub fn new(start: &[f64], goal: &[f64], law: MotionLaw) -> Result<Self> {
        check_finite("start", start, start.len())?;
        check_finite("goal", goal, start.len())?;
        let duration = law.duration();
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(TrajectoryError::InvalidInput(format!(
                "motion law duration must be finite and >= 0, got {duration}"
            )));
        }
        Ok(Self {
            start: start.to_vec(),
            goal: goal.to_vec(),
            displacement: start.iter().zip(goal).map(|(a, b)| b - a).collect(),
            law,
        })
    }

    fn checked(start: &[f64], goal: &[f64], limits: &KinematicLimits) -> Result<Vec<f64>> {
        check_finite("start", start, start.len())?;
        check_finite("goal", goal, start.len())?;
        limits.check(start.len())?;
        Ok(start.iter().zip(goal).map(|(a, b)| b - a).collect())
    }

    /// The minimum-time quintic motion ([`quintic_law`]).
    pub fn quintic(start: &[f64], goal: &[f64], limits: &KinematicLimits) -> Result<Self> {
        let d = Self::checked(start, goal, limits)?;
        Self::new(start, goal, quintic_law(&d, limits))
    }

    /// The minimum-time synchronised trapezoidal motion ([`trapezoidal_law`]).
    pub fn trapezoidal(start: &[f64], goal: &[f64], limits: &KinematicLimits) -> Result<Self> {
        let d = Self::checked(start, goal, limits)?;
        Self::new(start, goal, trapezoidal_law(&d, limits))
    }

    /// The minimum-time synchronised smoothed trapezoid ([`smoothed_law`]; jerk-bounded too when
    /// `limits.jerk` is set).
    pub fn smoothed(start: &[f64], goal: &[f64], limits: &KinematicLimits) -> Result<Self> {
        let d = Self::checked(start, goal, limits)?;
        Self::new(start, goal, smoothed_law(&d, limits))
    }

    /// The minimum-time synchronised double-S motion ([`double_s_law`]); needs jerk limits.
    pub fn double_s(start: &[f64], goal: &[f64], limits: &KinematicLimits) -> Result<Self> {
        let d = Self::checked(start, goal, limits)?;
        Self::new(start, goal, double_s_law(&d, limits)?)
    }

    /// The motion law.
    pub fn law(&self) -> &MotionLaw {
        &self.law
    }

    /// `D = q_fin - q_ini`.
    pub fn displacement(&self) -> &[f64] {
        &self.displacement
    }

    /// The start configuration.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// The goal configuration.
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }
}

impl JointTrajectory for PointToPoint {
    fn dof(&self) -> usize {
        self.start.len()
    }

    fn duration(&self) -> f64 {
        self.law.duration()
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        out.resize(self.dof());
        let [r, v, a, jerk] = self.law.eval(t);
        for (j, &d) in self.displacement.iter().enumerate() {
            // past the middle, measure from the goal so that q(T) = q_fin exactly
            let q = if r <= 0.5 { self.start[j] + r * d } else { self.goal[j] - (1.0 - r) * d };
            out.set(j, [q, v * d, a * d, jerk * d]);
        }
    }
}
