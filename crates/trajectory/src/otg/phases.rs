//! A one-dimensional jerk-limited motion of up to seven phases of constant jerk, with the state
//! at every phase boundary precomputed so that sampling is a short scan and a cubic.

/// Up to seven phases of constant jerk from an initial state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Phases {
    /// Phase durations (s), >= 0.
    pub t: [f64; 7],
    /// Phase jerks.
    pub j: [f64; 7],
    /// Cumulative times: `cum[k]` is the start of phase k, `cum[7]` the duration.
    pub cum: [f64; 8],
    /// Position at the start of each phase (`[7]`: the end).
    pub p: [f64; 8],
    /// Velocity at the phase starts.
    pub v: [f64; 8],
    /// Acceleration at the phase starts.
    pub a: [f64; 8],
}

impl Phases {
    /// Integrates the phases from `(p0, v0, a0)`.
    #[inline]
    pub fn new(t: [f64; 7], j: [f64; 7], p0: f64, v0: f64, a0: f64) -> Self {
        let mut s = Self { t, j, ..Self::default() };
        s.p[0] = p0;
        s.v[0] = v0;
        s.a[0] = a0;
        for k in 0..7 {
            let (dt, jk) = (t[k], j[k]);
            s.cum[k + 1] = s.cum[k] + dt;
            s.p[k + 1] = s.p[k] + dt * (s.v[k] + dt * (s.a[k] * 0.5 + dt * jk * (1.0 / 6.0)));
            s.v[k + 1] = s.v[k] + dt * (s.a[k] + dt * jk * 0.5);
            s.a[k + 1] = s.a[k] + dt * jk;
        }
        s
    }

    /// A motion at rest (all phases empty) at `(p, v, a)`; with `v` or `a` non-zero it is only
    /// meaningful as a zero-duration motion.
    pub fn still(p: f64, v: f64, a: f64) -> Self {
        Self::new([0.0; 7], [0.0; 7], p, v, a)
    }

    /// The duration.
    #[inline]
    pub fn duration(&self) -> f64 {
        self.cum[7]
    }

    /// `(p, v, a)` at the end.
    #[inline]
    pub fn end(&self) -> (f64, f64, f64) {
        (self.p[7], self.v[7], self.a[7])
    }

    /// `[p, v, a, jerk]` at time `t` from the start (right-continuous: at a phase boundary, the
    /// jerk of the phase that starts there); before 0 the start (zero jerk), after the end the end
    /// state continued at constant acceleration (zero jerk).
    #[inline]
    pub fn at(&self, t: f64) -> [f64; 4] {
        if !(t >= 0.0) {
            return [self.p[0], self.v[0], self.a[0], 0.0];
        }
        let mut k = 0;
        while k < 7 && t >= self.cum[k + 1] {
            k += 1;
        }
        if k == 7 {
            let dt = t - self.cum[7];
            let (p, v, a) = (self.p[7], self.v[7], self.a[7]);
            return [p + dt * (v + dt * a * 0.5), v + dt * a, a, 0.0];
        }
        let dt = t - self.cum[k];
        let jk = self.j[k];
        [
            self.p[k] + dt * (self.v[k] + dt * (self.a[k] * 0.5 + dt * jk * (1.0 / 6.0))),
            self.v[k] + dt * (self.a[k] + dt * jk * 0.5),
            self.a[k] + dt * jk,
            jk,
        ]
    }

    /// The extremes of velocity and acceleration over the motion: `(v_min, v_max, a_min, a_max)`
    /// (exact: the velocity is extremal at the ends of a phase or where the acceleration crosses
    /// zero inside one).
    pub fn extremes(&self) -> (f64, f64, f64, f64) {
        let mut v_min = self.v[0];
        let mut v_max = self.v[0];
        let mut a_min = self.a[0];
        let mut a_max = self.a[0];
        for k in 0..7 {
            if self.t[k] <= 0.0 {
                continue;
            }
            let (v1, a1) = (self.v[k + 1], self.a[k + 1]);
            v_min = v_min.min(v1);
            v_max = v_max.max(v1);
            a_min = a_min.min(a1);
            a_max = a_max.max(a1);
            let (a0, jk) = (self.a[k], self.j[k]);
            if jk != 0.0 && (a0 < 0.0) != (a1 < 0.0) && a0 != 0.0 && a1 != 0.0 {
                let v_zero = self.v[k] - a0 * a0 / (2.0 * jk);
                v_min = v_min.min(v_zero);
                v_max = v_max.max(v_zero);
            }
        }
        (v_min, v_max, a_min, a_max)
    }

    /// The extremes of position: `(p_min, t_at_min, p_max, t_at_max)` (exact: where the velocity
    /// vanishes inside a phase, a quadratic, or at the phase ends).
    pub fn position_extremes(&self) -> (f64, f64, f64, f64) {
        let mut out = (self.p[0], 0.0, self.p[0], 0.0);
        let mut consider = |p: f64, t: f64| {
            if p < out.0 {
                out.0 = p;
                out.1 = t;
            }
            if p > out.2 {
                out.2 = p;
                out.3 = t;
            }
        };
        for k in 0..7 {
            if self.t[k] <= 0.0 {
                continue;
            }
            consider(self.p[k + 1], self.cum[k + 1]);
            // v(s) = v_k + a_k s + j s²/2 = 0
            let (v, a, jk) = (self.v[k], self.a[k], self.j[k]);
            let mut roots = [f64::NAN; 2];
            if jk == 0.0 {
                if a != 0.0 {
                    roots[0] = -v / a;
                }
            } else {
                let disc = a * a - 2.0 * jk * v;
                if disc >= 0.0 {
                    let q = -(a + a.signum() * disc.sqrt());
                    if q != 0.0 {
                        roots[0] = q / (0.5 * jk);
                        roots[1] = v / q;
                    } else {
                        roots[0] = 0.0;
                    }
                }
            }
            for s in roots {
                if s > 0.0 && s < self.t[k] {
                    let [p, ..] = self.at(self.cum[k] + s);
                    consider(p, self.cum[k] + s);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn propagation_matches_sampling() {
        let ph = Phases::new(
            [0.5, 0.2, 0.7, 0.0, 0.3, 0.1, 0.4],
            [2.0, 0.0, -2.0, 0.0, -2.0, 0.0, 2.0],
            0.3,
            -0.1,
            0.2,
        );
        let [p, v, a, _] = ph.at(ph.duration() - 1e-15);
        let (pe, ve, ae) = ph.end();
        assert!((p - pe).abs() < 1e-12 && (v - ve).abs() < 1e-12 && (a - ae).abs() < 1e-12);
        // velocity is the derivative of position (central difference)
        let t = 0.9;
        let h = 1e-6;
        let d = (ph.at(t + h)[0] - ph.at(t - h)[0]) / (2.0 * h);
        assert!((d - ph.at(t)[1]).abs() < 1e-8);
        let (vmin, vmax, ..) = ph.extremes();
        let mut sampled = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=20000 {
            let [_, v, ..] = ph.at(ph.duration() * i as f64 / 20000.0);
            sampled = (sampled.0.min(v), sampled.1.max(v));
        }
        assert!(vmin <= sampled.0 + 1e-12 && vmax >= sampled.1 - 1e-12);
        assert!((vmin - sampled.0).abs() < 1e-6 && (vmax - sampled.1).abs() < 1e-6);
    }
}
