//! One degree of freedom of the jerk-limited generator.
//!
//! The method (ours): for a duration T, the terminal positions reachable with the terminal
//! velocity and acceleration fixed form an interval `[P_lo(T), P_hi(T)]`, because the constraints
//! (|jerk| <= J, acceleration and velocity bounds) are convex in the jerk function and the
//! dynamics are linear. By Pontryagin's principle the maximum-displacement motion `P_hi` has
//! the jerk pattern `+J, (a_max), -J, (v_max), -J, (a_min), +J` ("UDDU"), bracketed phases being
//! constraint arcs; `P_lo` is its mirror image. Hence:
//!
//! * the boundaries of the set of feasible durations are the durations of the UDDU (and mirrored)
//!   profiles that reach the full target: each is a root of one polynomial per set of active
//!   constraints (a quartic, a quadratic or a closed form, derived by
//!   `scripts/derive_otg_polynomials.py` with sympy), so the minimum time and the blocked
//!   intervals of the feasible set come out exactly ([`Oriented::target_profiles`]);
//! * for any feasible T, the convex blend `lambda * hi + (1 - lambda) * lo` of the two extremal
//!   motions of duration T with `lambda = (p_f - P_lo)/(P_hi - P_lo)` reaches the target exactly
//!   and respects every limit (convexity) ([`Oriented::farthest`]).
//!
//! Everything here works in the "up" orientation with the start at p = 0; the down direction is
//! the mirror image (negated state and swapped limits).

use super::phases::Phases;
use super::roots::{quartic_roots_in_two, roots_in};

/// Limits in one orientation: the cruise velocity `vmax` (> 0), the lower velocity bound `vmin`
/// (< 0), the plateau accelerations `amax` (> 0) and `-aneg` (aneg > 0), the jerk `jerk` (> 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Up {
    pub vmax: f64,
    pub vmin: f64,
    pub amax: f64,
    pub aneg: f64,
    pub jerk: f64,
}

/// A problem in one orientation, from `(0, v0, a0)` to `(dist, vf, af)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Oriented {
    pub v0: f64,
    pub a0: f64,
    pub vf: f64,
    pub af: f64,
    pub dist: f64,
    pub lim: Up,
}

/// The UDDU jerk pattern, in units of J.
const UDDU: [f64; 7] = [1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0];

impl Oriented {
    /// The problem seen in orientation `dir` (+1: as given; -1: mirrored).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dir: f64,
        v0: f64,
        a0: f64,
        dist: f64,
        vf: f64,
        af: f64,
        vmax: f64,
        vmin: f64,
        amax: f64,
        amin: f64,
        jerk: f64,
    ) -> Self {
        if dir > 0.0 {
            Self { v0, a0, vf, af, dist, lim: Up { vmax, vmin, amax, aneg: -amin, jerk } }
        } else {
            Self {
                v0: -v0,
                a0: -a0,
                vf: -vf,
                af: -af,
                dist: -dist,
                lim: Up { vmax: -vmin, vmin: -vmax, amax: -amin, aneg: amax, jerk },
            }
        }
    }

    /// The jerks of the UDDU pattern in this orientation.
    #[inline]
    fn jerks(&self) -> [f64; 7] {
        UDDU.map(|u| u * self.lim.jerk)
    }

    /// Clamps rounding-sized negative durations to zero, integrates, and checks the terminal
    /// velocity and acceleration (and position when `position` is set) and every limit.
    fn validate(&self, mut t: [f64; 7], position: bool) -> Option<Phases> {
        let l = &self.lim;
        let time_scale = (l.amax + l.aneg) / l.jerk;
        let total: f64 = t.iter().map(|x| x.abs()).sum();
        let tol_t = 1e-9 * time_scale + 1e-12 * total;
        for x in &mut t {
            if !(*x >= -tol_t) {
                return None; // negative, or NaN
            }
            *x = x.max(0.0);
        }
        let ph = Phases::new(t, self.jerks(), 0.0, self.v0, self.a0);
        let (p, v, a) = ph.end();
        let v_scale = l.vmax - l.vmin;
        let a_scale = l.amax + l.aneg;
        if (v - self.vf).abs() > 1e-9 * v_scale || (a - self.af).abs() > 1e-9 * a_scale {
            return None;
        }
        if position {
            let p_scale = self.dist.abs().max(v_scale * ph.duration()).max(1e-300);
            if (p - self.dist).abs() > 1e-8 * p_scale {
                return None;
            }
        }
        let (v_min, v_max, a_min, a_max) = ph.extremes();
        let tol_v = 1e-12 * v_scale;
        let tol_a = 1e-12 * a_scale;
        if v_max > l.vmax + tol_v
            || v_min < l.vmin - tol_v
            || a_max > l.amax + tol_a
            || a_min < -l.aneg - tol_a
        {
            return None;
        }
        Some(ph)
    }

    /// A cheap necessary condition on the peak accelerations of a candidate (rejects most invalid
    /// roots before they are integrated).
    #[inline]
    fn peaks_ok(&self, a1: f64, a2: f64) -> bool {
        let tol = 1e-9 * (self.lim.amax + self.lim.aneg);
        a1 <= self.lim.amax + tol
            && a2 >= -self.lim.aneg - tol
            && a1 >= self.a0 - tol
            && a2 <= self.af + tol
            && a1 >= a2 - tol
    }

    /// The phase durations of the velocity-limited UDDU profile: the time-optimal pulse from
    /// `(v0, a0)` up to `(vmax, 0)`, a cruise of `cruise` s, and the pulse down to `(vf, af)`
    /// (plateaus when the peak acceleration would exceed its bound).
    fn velocity_limited(&self, cruise: f64) -> [f64; 7] {
        let (j, l) = (self.lim.jerk, &self.lim);
        let mut t = [0.0; 7];
        // pulse 1: (2 a1² - a0²)/(2J) = vmax - v0
        let a1 = (j * (l.vmax - self.v0) + 0.5 * self.a0 * self.a0).max(0.0).sqrt();
        if a1 <= l.amax {
            t[0] = (a1 - self.a0) / j;
            t[2] = a1 / j;
        } else {
            t[0] = (l.amax - self.a0) / j;
            t[1] = (l.vmax - self.v0 - (2.0 * l.amax * l.amax - self.a0 * self.a0) / (2.0 * j))
                / l.amax;
            t[2] = l.amax / j;
        }
        t[3] = cruise;
        // pulse 2: (2 a2² - af²)/(2J) = vmax - vf, a2 = -|a2|
        let a2 = (j * (l.vmax - self.vf) + 0.5 * self.af * self.af).max(0.0).sqrt();
        if a2 <= l.aneg {
            t[4] = a2 / j;
            t[6] = (self.af + a2) / j;
        } else {
            t[4] = l.aneg / j;
            t[5] = (l.vmax - self.vf - (2.0 * l.aneg * l.aneg - self.af * self.af) / (2.0 * j))
                / l.aneg;
            t[6] = (self.af + l.aneg) / j;
        }
        t
    }

    /// The phases (UDDU pattern) of the time-optimal change from `(v0, a0)` to `(vf, af)` with
    /// the position free: one pulse up (+J, a_max plateau, -J: phases 0-2) or down (-J, a_min
    /// plateau, +J: phases 4-6).
    pub fn velocity_change(&self) -> [f64; 7] {
        let (j, l) = (self.lim.jerk, &self.lim);
        let (a0, af) = (self.a0, self.af);
        let dv = self.vf - self.v0;
        // the velocity change of the direct ramp from a0 to af
        let direct = (af - a0).abs() * (af + a0) / (2.0 * j);
        let mut t = [0.0; 7];
        let squares = 0.5 * (a0 * a0 + af * af);
        if dv >= direct {
            // up: (2 ap² - a0² - af²)/(2J) = dv
            let ap = (j * dv + squares).max(0.0).sqrt();
            if ap <= l.amax {
                t[0] = (ap - a0) / j;
                t[2] = (ap - af) / j;
            } else {
                t[0] = (l.amax - a0) / j;
                t[1] = (dv - (l.amax * l.amax - squares) / j) / l.amax;
                t[2] = (l.amax - af) / j;
            }
        } else {
            // down: (a0² + af² - 2 at²)/(2J) = dv, trough -at
            let at = (squares - j * dv).max(0.0).sqrt();
            if at <= l.aneg {
                t[4] = (a0 + at) / j;
                t[6] = (af + at) / j;
            } else {
                t[4] = (a0 + l.aneg) / j;
                t[5] = (-dv - (l.aneg * l.aneg - squares) / j) / l.aneg;
                t[6] = (af + l.aneg) / j;
            }
        }
        t
    }

    /// The position reached by [`Oriented::velocity_change`]: the target lies beyond it (in this
    /// orientation) exactly when the time-optimal motion is a profile of this orientation.
    pub fn velocity_change_position(&self) -> f64 {
        Phases::new(self.velocity_change(), self.jerks(), 0.0, self.v0, self.a0).p[7]
    }

    /// Every UDDU profile that reaches the full target, whatever its duration (step 1): calls
    /// `found` with each valid one.
    pub fn target_profiles(&self, found: &mut impl FnMut(Phases)) {
        let (j, l) = (self.lim.jerk, self.lim);
        let (v0, a0, vf, af, p) = (self.v0, self.a0, self.vf, self.af, self.dist);
        let (ah, al) = (l.amax, l.aneg);
        let slack = 1e-9 * (ah + al);
        let mut roots = [0.0; 4];
        let mut push = |t: [f64; 7]| {
            if let Some(ph) = self.validate(t, true) {
                found(ph);
            }
        };

        // No constraint active: +J, -J, +J with peaks a1, a2. With h = a1 - a2 (J times the
        // middle ramp), a1 + a2 = K/h and the position condition is the depressed quartic
        // h^4 + 4(2 J v0 + K - a0²) h² + c1 h - K² = 0 (scripts/derive_otg_polynomials.py).
        let k = j * (vf - v0) + 0.5 * (a0 * a0 - af * af);
        let c1 = -(2.0 / 3.0)
            * (6.0 * j * j * p + 6.0 * j * a0 * v0
                - 6.0 * j * af * v0
                - 6.0 * k * af
                - 2.0 * a0 * a0 * a0
                + 3.0 * a0 * a0 * af
                - af * af * af);
        let quartic = [1.0, 0.0, 4.0 * (2.0 * j * v0 + k - a0 * a0), c1, -k * k];
        // h = a1 - a2 >= a0 - af (t0, t6 >= 0) and <= a_max + a_neg
        let n = roots_in(&quartic, (a0 - af).max(0.0) - slack, ah + al + slack, &mut roots);
        for &h in &roots[..n] {
            if h > 0.0 {
                let a1 = 0.5 * (h + k / h);
                let a2 = 0.5 * (k / h - h);
                if self.peaks_ok(a1, a2) {
                    push([(a1 - a0) / j, 0.0, h / j, 0.0, 0.0, 0.0, (af - a2) / j]);
                }
            }
        }

        // a1 = a_max (plateau t1): quartic in a2 (scripts/derive_otg_polynomials.py)
        let e0 = -12.0 * ah * ah * j * v0 - 12.0 * ah * ah * j * vf
            + 6.0 * ah * ah * a0 * a0
            + 6.0 * ah * ah * af * af
            + 24.0 * ah * j * j * p
            + 24.0 * ah * j * a0 * v0
            - 24.0 * ah * j * af * vf
            - 8.0 * ah * a0 * a0 * a0
            + 8.0 * ah * af * af * af
            + 12.0 * j * j * (v0 * v0 - vf * vf)
            - 12.0 * j * a0 * a0 * v0
            + 12.0 * j * af * af * vf
            + 3.0 * (a0 * a0 * a0 * a0 - af * af * af * af);
        let w = 2.0 * j * vf - af * af;
        let quartic = [4.0, -8.0 * ah, 4.0 * (ah * ah + w), -8.0 * ah * w, -e0 / 3.0];
        // t1 >= 0 needs a2² >= r0
        let r0 = ah * ah + j * (v0 - vf) - 0.5 * a0 * a0 + 0.5 * af * af;
        let (lo, hi) = (-al - slack, af.min(ah) + slack);
        let n = if r0 > 0.0 {
            let m = r0.sqrt() * (1.0 - 1e-9);
            quartic_roots_in_two(&quartic, (lo, hi.min(-m)), (lo.max(m), hi), &mut roots)
        } else {
            roots_in(&quartic, lo, hi, &mut roots)
        };
        for &a2 in &roots[..n] {
            if !self.peaks_ok(ah, a2) {
                continue;
            }
            let t1 =
                (-ah * ah - j * v0 + j * vf + 0.5 * a0 * a0 + a2 * a2 - 0.5 * af * af) / (ah * j);
            push([(ah - a0) / j, t1, (ah - a2) / j, 0.0, 0.0, 0.0, (af - a2) / j]);
        }

        // a2 = -a_neg (plateau t5): quartic in a1 (scripts/derive_otg_polynomials.py)
        let e1 = 12.0 * al * al * j * v0 + 12.0 * al * al * j * vf
            - 6.0 * al * al * a0 * a0
            - 6.0 * al * al * af * af
            - 24.0 * al * j * j * p
            - 24.0 * al * j * a0 * v0
            + 24.0 * al * j * af * vf
            + 8.0 * al * a0 * a0 * a0
            - 8.0 * al * af * af * af
            + 12.0 * j * j * (v0 * v0 - vf * vf)
            - 12.0 * j * a0 * a0 * v0
            + 12.0 * j * af * af * vf
            + 3.0 * (a0 * a0 * a0 * a0 - af * af * af * af);
        let w = 2.0 * j * v0 - a0 * a0;
        let quartic = [4.0, 8.0 * al, 4.0 * (al * al + w), 8.0 * al * w, e1 / 3.0];
        // t5 >= 0 needs a1² >= r1
        let r1 = al * al - j * (v0 - vf) + 0.5 * a0 * a0 - 0.5 * af * af;
        let (lo, hi) = (a0.max(-al) - slack, ah + slack);
        let n = if r1 > 0.0 {
            let m = r1.sqrt() * (1.0 - 1e-9);
            quartic_roots_in_two(&quartic, (lo, hi.min(-m)), (lo.max(m), hi), &mut roots)
        } else {
            roots_in(&quartic, lo, hi, &mut roots)
        };
        for &a1 in &roots[..n] {
            if !self.peaks_ok(a1, -al) {
                continue;
            }
            let t5 =
                (-al * al + j * v0 - j * vf - 0.5 * a0 * a0 + a1 * a1 + 0.5 * af * af) / (al * j);
            push([(a1 - a0) / j, 0.0, (a1 + al) / j, 0.0, 0.0, t5, (af + al) / j]);
        }

        // both plateaus: quadratic in t1 (scripts/derive_otg_polynomials.py)
        let q2 = ah * (ah + al) / (2.0 * al);
        let q1 = (ah + al) * (2.0 * ah * ah + ah * al + 2.0 * j * v0 - a0 * a0) / (2.0 * al * j);
        let q0 = (12.0 * ah.powi(4)
            + 24.0 * ah.powi(3) * al
            + 12.0 * ah * ah * al * al
            + 24.0 * ah * ah * j * v0
            - 12.0 * ah * ah * a0 * a0
            + 48.0 * ah * al * j * v0
            - 24.0 * ah * al * a0 * a0
            + 12.0 * al * al * j * v0
            + 12.0 * al * al * j * vf
            - 6.0 * al * al * a0 * a0
            - 6.0 * al * al * af * af
            - 24.0 * al * j * j * p
            - 24.0 * al * j * a0 * v0
            + 24.0 * al * j * af * vf
            + 8.0 * al * a0 * a0 * a0
            - 8.0 * al * af * af * af
            + 12.0 * j * j * (v0 * v0 - vf * vf)
            - 12.0 * j * a0 * a0 * v0
            + 12.0 * j * af * af * vf
            + 3.0 * (a0.powi(4) - af.powi(4)))
            / (24.0 * al * j * j);
        for t1 in quadratic(q2, q1, q0) {
            let t5 = (ah * ah + ah * j * t1 - al * al + j * v0 - j * vf - 0.5 * a0 * a0
                + 0.5 * af * af)
                / (al * j);
            push([(ah - a0) / j, t1, (ah + al) / j, 0.0, 0.0, t5, (af + al) / j]);
        }

        // velocity limit reached: the cruise takes up the remaining distance
        let t = self.velocity_limited(0.0);
        let pulses = Phases::new(t, self.jerks(), 0.0, v0, a0).p[7];
        push(self.velocity_limited((p - pulses) / l.vmax));
    }

    /// The UDDU profile of duration `duration` ending at `(vf, af)` that goes farthest (the
    /// maximum-displacement motion, whose end position is P_hi(T)), if `duration` is feasible for
    /// the terminal velocity and acceleration.
    pub fn farthest(&self, duration: f64) -> Option<Phases> {
        let (j, l) = (self.lim.jerk, self.lim);
        let (v0, a0, vf, af) = (self.v0, self.a0, self.vf, self.af);
        let (ah, al) = (l.amax, l.aneg);
        let big_t = duration;
        let mut best: Option<Phases> = None;
        let mut push = |t: [f64; 7]| {
            if let Some(ph) = self.validate(t, false)
                && best.is_none_or(|b| ph.p[7] > b.p[7])
            {
                best = Some(ph);
            }
        };
        let k = j * (vf - v0) + 0.5 * (a0 * a0 - af * af);
        // no constraint: a1 - a2 = S = (J T + a0 - af)/2, a1 + a2 = K/S
        let s = 0.5 * (j * big_t + a0 - af);
        if s > 0.0 {
            let a1 = 0.5 * (s + k / s);
            let a2 = 0.5 * (k / s - s);
            if self.peaks_ok(a1, a2) {
                push([(a1 - a0) / j, 0.0, s / j, 0.0, 0.0, 0.0, (af - a2) / j]);
            }
        }
        // a1 = a_max: a2² - 2 a_max a2 - C0 = 0 (scripts/derive_otg_polynomials.py)
        let c0 = 0.5
            * (-2.0 * ah * ah + 2.0 * ah * j * big_t + 2.0 * ah * a0 - 2.0 * ah * af
                + 2.0 * j * (v0 - vf)
                - a0 * a0
                + af * af);
        let disc = ah * ah + c0;
        if disc >= 0.0 {
            let a2 = ah - disc.sqrt();
            let t1 = big_t - (2.0 * ah - a0 + af - 2.0 * a2) / j;
            if t1 >= -1e-9 * big_t && self.peaks_ok(ah, a2) {
                push([(ah - a0) / j, t1, (ah - a2) / j, 0.0, 0.0, 0.0, (af - a2) / j]);
            }
        }
        // a2 = -a_neg: a1² + 2 a_neg a1 + C1 = 0 (scripts/derive_otg_polynomials.py)
        let c1 = 0.5
            * (2.0 * al * al - 2.0 * al * j * big_t - 2.0 * al * a0
                + 2.0 * al * af
                + 2.0 * j * (v0 - vf)
                - a0 * a0
                + af * af);
        let disc = al * al - c1;
        if disc >= 0.0 {
            let a1 = -al + disc.sqrt();
            let t5 = big_t - (2.0 * a1 - a0 + 2.0 * al + af) / j;
            if t5 >= -1e-9 * big_t && self.peaks_ok(a1, -al) {
                push([(a1 - a0) / j, 0.0, (a1 + al) / j, 0.0, 0.0, t5, (af + al) / j]);
            }
        }
        // both plateaus: linear (scripts/derive_otg_polynomials.py)
        let w = 0.5 * (a0 * a0 - af * af) + j * (vf - v0);
        let t1 = (-(ah + al) * (ah + al) + al * j * big_t + al * (a0 - af) + w) / (j * (ah + al));
        let t5 = (-ah * ah - 2.0 * ah * al - al * al + ah * j * big_t + ah * (a0 - af) - w)
            / (j * (ah + al));
        if t1 >= -1e-9 * big_t && t5 >= -1e-9 * big_t {
            push([(ah - a0) / j, t1, (ah + al) / j, 0.0, 0.0, t5, (af + al) / j]);
        }
        // velocity limit: the cruise takes up the remaining time
        let t = self.velocity_limited(0.0);
        let rest: f64 = t.iter().sum();
        if big_t - rest >= -1e-9 * big_t {
            push(self.velocity_limited(big_t - rest));
        }
        best
    }
}

/// The real roots of `a x² + b x + c` (NaN where there is none), by the stable formula.
fn quadratic(a: f64, b: f64, c: f64) -> [f64; 2] {
    if a == 0.0 {
        return [if b != 0.0 { -c / b } else { f64::NAN }, f64::NAN];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [f64::NAN; 2];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return [0.0, f64::NAN];
    }
    [q / a, c / q]
}

/// A brake that brings a state violating (or bound to violate) the velocity or acceleration
/// limits back into the safe set as fast as the jerk allows, as Ruckig does: the acceleration
/// first returns within its bound (jerk -J), then, when the velocity is over its bound or bound
/// to overshoot it, a pulse -J, (a_min), +J brings it back to `(v_max, 0)`. The limits are
/// exceeded during the brake (unavoidably); from its end on they hold. Returns the phase
/// durations and jerks (unused phases empty), in the actual orientation.
pub(crate) fn brake(
    v0: f64,
    a0: f64,
    vmax: f64,
    vmin: f64,
    amax: f64,
    amin: f64,
    jerk: f64,
) -> ([f64; 7], [f64; 7]) {
    let mut out_t = [0.0; 7];
    let mut out_j = [0.0; 7];
    let tol = 1e-12 * (vmax - vmin);
    let upper = |v: f64, a: f64| {
        a > amax || v > vmax + tol || (a > 0.0 && v + a * a / (2.0 * jerk) > vmax + tol)
    };
    let lower = |v: f64, a: f64| {
        a < amin || v < vmin - tol || (a < 0.0 && v - a * a / (2.0 * jerk) < vmin - tol)
    };
    // work on the upper side: mirror a lower violation
    let (dir, mut v, mut a, vh, ah, al) = if upper(v0, a0) {
        (1.0, v0, a0, vmax, amax, -amin)
    } else if lower(v0, a0) {
        (-1.0, -v0, -a0, -vmin, -amin, amax)
    } else {
        return (out_t, out_j);
    };
    let mut k = 0;
    let mut add = |dt: f64, j_up: f64| {
        out_t[k] = dt.max(0.0);
        out_j[k] = dir * j_up;
        k += 1;
    };
    if a > ah {
        let dt = (a - ah) / jerk;
        v += a * dt - 0.5 * jerk * dt * dt;
        a = ah;
        add(dt, -jerk);
    }
    if v > vh + tol || (a > 0.0 && v + a * a / (2.0 * jerk) > vh + tol) {
        if a >= 0.0 || v - a * a / (2.0 * jerk) >= vh {
            // pulse from (v, a) to (vmax, 0): (a² - 2 a2²)/(2J) = vmax - v
            let a2 = (0.5 * a * a + jerk * (v - vh)).max(0.0).sqrt();
            if a2 <= al {
                add((a + a2) / jerk, -jerk);
                add(a2 / jerk, jerk);
            } else {
                add((a + al) / jerk, -jerk);
                add(((a * a - 2.0 * al * al) / (2.0 * jerk) + v - vh) / al, 0.0);
                add(al / jerk, jerk);
            }
        } else {
            // decelerating already, and bringing the acceleration to zero ends below v_max
            add(-a / jerk, jerk);
        }
    }
    (out_t, out_j)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(dist: f64, v0: f64, a0: f64, vf: f64, af: f64) -> Oriented {
        Oriented::new(1.0, v0, a0, dist, vf, af, 1.0, -1.0, 1.0, -1.0, 1.0)
    }

    fn min_time(o: &Oriented) -> f64 {
        let mut best = f64::INFINITY;
        o.target_profiles(&mut |ph| best = best.min(ph.duration()));
        let m = Oriented::new(-1.0, o.v0, o.a0, o.dist, o.vf, o.af, 1.0, -1.0, 1.0, -1.0, 1.0);
        m.target_profiles(&mut |ph| best = best.min(ph.duration()));
        best
    }

    #[test]
    fn rest_to_rest_reference_values() {
        // V = A = J = 1, 1 m: no limit reached, T = 4 (1/2)^(1/3)... = 3.174802 (ruckig 0.19)
        assert!((min_time(&problem(1.0, 0.0, 0.0, 0.0, 0.0)) - 3.1748021039363987).abs() < 1e-12);
        // 10 m: both limits reached, T = 10/V + V/A + A/J = 12
        assert!((min_time(&problem(10.0, 0.0, 0.0, 0.0, 0.0)) - 12.0).abs() < 1e-12);
    }

    #[test]
    fn the_minimum_time_profile_is_the_farthest_one() {
        let o = problem(0.7, 0.3, -0.4, -0.2, 0.5);
        let t = min_time(&o);
        let far = o.farthest(t).expect("feasible");
        assert!((far.p[7] - o.dist).abs() < 1e-9, "{} vs {}", far.p[7], o.dist);
        // slightly shorter: the target is out of reach
        assert!(o.farthest(t - 1e-6).is_none_or(|f| f.p[7] < o.dist));
    }
}
