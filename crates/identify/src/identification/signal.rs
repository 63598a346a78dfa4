//! Signal processing for identification data (section 1.6.2.4-1.6.2.5, 1.6.3, 1.6.5):
//! Butterworth low-pass filters applied forward and backward (zero phase, Matlab's `butter` +
//! `filtfilt`), central differences [1.166], decimation, resampling onto a uniform grid, and
//! torques from motor currents [1.167]/[1.168].

use nalgebra::DMatrix;

use super::IdentificationError;

/// One second-order section in transposed direct form II, `a0 = 1`:
/// `H(z) = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// Numerator coefficients.
    pub b: [f64; 3],
    /// Denominator coefficients a1, a2.
    pub a: [f64; 2],
}

impl Biquad {
    /// The steady-state gain H(1).
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }

    /// The state after a constant input of 1 forever (scipy's `lfilter_zi`).
    fn unit_state(&self) -> [f64; 2] {
        let g = self.dc_gain();
        let s2 = self.b[2] - self.a[1] * g;
        let s1 = self.b[1] - self.a[0] * g + s2;
        [s1, s2]
    }

    #[inline]
    fn run(&self, x: &mut [f64], mut s: [f64; 2]) {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        for v in x.iter_mut() {
            let input = *v;
            let y = b0 * input + s[0];
            s[0] = b1 * input - a1 * y + s[1];
            s[1] = b2 * input - a2 * y;
            *v = y;
        }
    }
}

/// A digital Butterworth low-pass filter as a cascade of second-order sections (bilinear
/// transform with pre-warping, as Matlab's `butter`).
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    /// The sections, applied in order.
    pub sections: Vec<Biquad>,
    /// The cut-off relative to the sampling rate (fc / fs).
    pub normalised_cutoff: f64,
}

impl Butterworth {
    /// A low-pass filter of order 1..=12 with cut-off `cutoff_hz` (-3 dB) at sampling rate
    /// `sample_rate_hz` (`0 < cutoff < sample_rate / 2`).
    pub fn lowpass(
        order: usize,
        cutoff_hz: f64,
        sample_rate_hz: f64,
    ) -> Result<Self, IdentificationError> {
        if !(1..=12).contains(&order) {
            return Err(IdentificationError::Option {
                name: "filter order",
                problem: format!("{order} is not in 1..=12"),
            });
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(IdentificationError::Option {
                name: "sample rate",
                problem: format!("{sample_rate_hz} Hz is not a positive number"),
            });
        }
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < 0.5 * sample_rate_hz) {
            return Err(IdentificationError::Option {
                name: "cut-off frequency",
                problem: format!(
                    "{cutoff_hz} Hz must lie strictly between 0 and the Nyquist frequency {} Hz",
                    0.5 * sample_rate_hz
                ),
            });
        }
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let mut sections = Vec::with_capacity(order.div_ceil(2));
        if order % 2 == 1 {
            let norm = 1.0 / (1.0 + k);
            sections.push(Biquad { b: [k * norm, k * norm, 0.0], a: [(k - 1.0) * norm, 0.0] });
        }
        for i in 0..order / 2 {
            let angle = std::f64::consts::PI * (2 * i + 1) as f64 / (2 * order) as f64;
            let q = 1.0 / (2.0 * angle.sin());
            let norm = 1.0 / (1.0 + k / q + k * k);
            let b0 = k * k * norm;
            sections.push(Biquad {
                b: [b0, 2.0 * b0, b0],
                a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            });
        }
        Ok(Self { sections, normalised_cutoff: cutoff_hz / sample_rate_hz })
    }

    /// The magnitude of the frequency response at `frequency_hz`.
    pub fn magnitude(&self, frequency_hz: f64, sample_rate_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * frequency_hz / sample_rate_hz;
        let (s1, c1) = w.sin_cos();
        let (s2, c2) = (2.0 * w).sin_cos();
        self.sections
            .iter()
            .map(|s| {
                let nr = s.b[0] + s.b[1] * c1 + s.b[2] * c2;
                let ni = -s.b[1] * s1 - s.b[2] * s2;
                let dr = 1.0 + s.a[0] * c1 + s.a[1] * c2;
                let di = -s.a[0] * s1 - s.a[1] * s2;
                ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
            })
            .product()
    }

    /// The number of samples of edge padding used by [`Butterworth::filtfilt`]: scipy's default
    /// (three times the number of coefficients), or six periods of the cut-off frequency when
    /// longer, so that the transient of a sloped edge dies out within the padding.
    pub fn padding(&self) -> usize {
        let coefficients = 3 * (2 * self.sections.len() + 1);
        let periods = (6.0 / self.normalised_cutoff).ceil() as usize;
        coefficients.max(periods)
    }

    /// Causal filtering in place from a zero state.
    pub fn filter(&self, x: &mut [f64]) {
        for s in &self.sections {
            s.run(x, [0.0, 0.0]);
        }
    }

    /// Zero-phase filtering (forward then backward, Matlab's `filtfilt`). The signal is extended
    /// at both ends over [`Butterworth::padding`] samples by a quadratic fitted to its first (last)
    /// samples plus the point-reflected deviation from that quadratic, so value, slope and
    /// curvature continue across the edge (plain odd reflection, scipy's default, flips the
    /// curvature and spoils second derivatives near the edges); each pass starts from the steady
    /// state of its first sample.
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, IdentificationError> {
        let mut out = x.to_vec();
        let mut scratch = Vec::new();
        self.filtfilt_in_place(&mut out, &mut scratch)?;
        Ok(out)
    }

    /// [`Butterworth::filtfilt`] in place, with a reusable scratch buffer.
    pub fn filtfilt_in_place(
        &self,
        x: &mut [f64],
        scratch: &mut Vec<f64>,
    ) -> Result<(), IdentificationError> {
        let n = x.len();
        let minimum = 3 * (2 * self.sections.len() + 1);
        if n <= minimum {
            return Err(IdentificationError::SignalTooShort {
                what: "zero-phase filtering".into(),
                len: n,
                needed: minimum + 1,
            });
        }
        let pad = self.padding().min(n - 1);
        // The quadratic is fitted over one period of the cut-off frequency.
        let window = ((1.0 / self.normalised_cutoff).ceil() as usize).clamp(3, n);
        scratch.clear();
        scratch.reserve(n + 2 * pad);
        // Left edge: t = -k, k = pad..1.
        let left = quadratic_fit(x[..window].iter().copied());
        scratch.extend((0..pad).map(|i| {
            let k = (pad - i) as f64;
            let deviation = x[pad - i] - left.at(k);
            left.at(-k) - deviation
        }));
        scratch.extend_from_slice(x);
        // Right edge: t = k past the last sample, in reversed time.
        let right = quadratic_fit(x[n - window..].iter().rev().copied());
        scratch.extend((1..=pad).map(|k| {
            let deviation = x[n - 1 - k] - right.at(k as f64);
            right.at(-(k as f64)) - deviation
        }));
        self.zero_state_pass(scratch);
        scratch.reverse();
        self.zero_state_pass(scratch);
        scratch.reverse();
        x.copy_from_slice(&scratch[pad..pad + n]);
        Ok(())
    }

    /// One pass starting from the steady state of the first sample.
    fn zero_state_pass(&self, x: &mut [f64]) {
        let mut level = x[0];
        for s in &self.sections {
            let [s1, s2] = s.unit_state();
            s.run(x, [s1 * level, s2 * level]);
            level *= s.dc_gain();
        }
    }
}

/// A quadratic `c0 + c1 t + c2 t^2` in the sample index t.
#[derive(Debug, Clone, Copy)]
struct Quadratic([f64; 3]);

impl Quadratic {
    #[inline]
    fn at(&self, t: f64) -> f64 {
        self.0[0] + t * (self.0[1] + t * self.0[2])
    }
}

/// Least-squares quadratic through the samples at t = 0, 1, 2, ... (at least 3).
fn quadratic_fit(samples: impl Iterator<Item = f64>) -> Quadratic {
    // Normal equations in u = t / scale for conditioning.
    let values: Vec<f64> = samples.collect();
    let m = values.len();
    let scale = (m.max(2) - 1) as f64;
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for (i, v) in values.iter().enumerate() {
        let u = i as f64 / scale;
        let p = nalgebra::Vector3::new(1.0, u, u * u);
        a += p * p.transpose();
        b += p * *v;
    }
    let c = a.lu().solve(&b).unwrap_or_else(|| nalgebra::Vector3::new(values[0], 0.0, 0.0));
    Quadratic([c[0], c[1] / scale, c[2] / (scale * scale)])
}

/// Central differences [1.166]: `xd(k) = (x(k+1) - x(k-1)) / (2T)`, one-sided at both ends.
pub fn central_difference(x: &[f64], period: f64) -> Result<Vec<f64>, IdentificationError> {
    if x.len() < 3 {
        return Err(IdentificationError::SignalTooShort {
            what: "central differences".into(),
            len: x.len(),
            needed: 3,
        });
    }
    if !(period.is_finite() && period > 0.0) {
        return Err(IdentificationError::Option {
            name: "sampling period",
            problem: format!("{period} s is not a positive number"),
        });
    }
    let n = x.len();
    let mut out = Vec::with_capacity(n);
    out.push((x[1] - x[0]) / period);
    out.extend((1..n - 1).map(|k| (x[k + 1] - x[k - 1]) / (2.0 * period)));
    out.push((x[n - 1] - x[n - 2]) / period);
    Ok(out)
}

/// The anti-aliasing filter of a decimation by `factor` (zero-phase Butterworth of `order`,
/// cut-off `0.8 (fs/2) / factor` as Matlab's `decimate`), at a normalised sample rate of 1.
pub fn decimation_filter(factor: usize, order: usize) -> Result<Butterworth, IdentificationError> {
    if factor < 2 {
        return Err(IdentificationError::Option {
            name: "decimation factor",
            problem: format!("{factor}: a decimation filter needs a factor of 2 or more"),
        });
    }
    Butterworth::lowpass(order, 0.4 / factor as f64, 1.0)
}

/// Decimation (section 1.6.3): zero-phase low-pass by [`decimation_filter`], then every
/// `factor`-th sample from the first. `factor = 1` returns the signal unchanged.
pub fn decimate(x: &[f64], factor: usize, order: usize) -> Result<Vec<f64>, IdentificationError> {
    if factor == 0 {
        return Err(IdentificationError::Option {
            name: "decimation factor",
            problem: "0 is not a factor".into(),
        });
    }
    if factor == 1 {
        return Ok(x.to_vec());
    }
    let filter = decimation_filter(factor, order)?;
    let filtered = filter.filtfilt(x)?;
    Ok(filtered.into_iter().step_by(factor).collect())
}

/// Checks that `time` is finite and strictly increasing; returns the median sampling period.
pub fn median_period(time: &[f64]) -> Result<f64, IdentificationError> {
    if time.len() < 2 {
        return Err(IdentificationError::SignalTooShort {
            what: "time stamps".into(),
            len: time.len(),
            needed: 2,
        });
    }
    let mut dt = Vec::with_capacity(time.len() - 1);
    for (k, w) in time.windows(2).enumerate() {
        let d = w[1] - w[0];
        if !(d.is_finite() && d > 0.0) {
            return Err(IdentificationError::Option {
                name: "time",
                problem: format!(
                    "time stamps must increase strictly: t[{}] = {} then t[{}] = {}",
                    k,
                    w[0],
                    k + 1,
                    w[1]
                ),
            });
        }
        dt.push(d);
    }
    dt.sort_by(f64::total_cmp);
    Ok(dt[dt.len() / 2])
}

/// Linear interpolation of the columns of `values` (one row per time stamp) onto the uniform
/// grid `time[0] + k period`, k = 0.. while within `time`. Returns the grid and the values.
pub fn resample_uniform(
    time: &[f64],
    values: &DMatrix<f64>,
    period: f64,
) -> Result<(Vec<f64>, DMatrix<f64>), IdentificationError> {
    if values.nrows() != time.len() {
        return Err(IdentificationError::Length {
            what: "the values to resample".into(),
            expected: time.len(),
            got: values.nrows(),
        });
    }
    median_period(time)?;
    if !(period.is_finite() && period > 0.0) {
        return Err(IdentificationError::Option {
            name: "resampling period",
            problem: format!("{period} s is not a positive number"),
        });
    }
    let (t0, t1) = (time[0], time[time.len() - 1]);
    let count = ((t1 - t0) / period + 1e-9).floor() as usize + 1;
    let grid: Vec<f64> = (0..count).map(|k| t0 + k as f64 * period).collect();
    let mut out = DMatrix::zeros(count, values.ncols());
    let mut seg = 0;
    for (k, &t) in grid.iter().enumerate() {
        while seg + 2 < time.len() && time[seg + 1] < t {
            seg += 1;
        }
        let (ta, tb) = (time[seg], time[seg + 1]);
        let u = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        for c in 0..values.ncols() {
            out[(k, c)] = values[(seg, c)] * (1.0 - u) + values[(seg + 1, c)] * u;
        }
    }
    Ok((grid, out))
}

/// The torque gain of joint j [1.168]: `G_T = N K_a K_T` (gear ratio, amplifier gain (A/V or
/// A per unit of the current reference), motor torque constant (Nm/A)).
pub fn torque_gain(gear_ratio: f64, amplifier_gain: f64, torque_constant: f64) -> f64 {
    gear_ratio * amplifier_gain * torque_constant
}

/// Joint torques from current references [1.167]: `Gamma_j = G_Tj u_j`, column j of `currents`
/// (one row per sample) times `gains[j]`.
pub fn torques_from_currents(
    currents: &DMatrix<f64>,
    gains: &[f64],
) -> Result<DMatrix<f64>, IdentificationError> {
    if gains.len() != currents.ncols() {
        return Err(IdentificationError::Length {
            what: "the torque gains".into(),
            expected: currents.ncols(),
            got: gains.len(),
        });
    }
    if gains.iter().any(|g| !g.is_finite()) {
        return Err(IdentificationError::NonFinite { what: "the torque gains".into() });
    }
    let mut out = currents.clone();
    for (j, g) in gains.iter().enumerate() {
        out.column_mut(j).scale_mut(*g);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_response() {
        let f = Butterworth::lowpass(4, 10.0, 1000.0).unwrap();
        assert_eq!(f.sections.len(), 2);
        assert!((f.magnitude(0.0, 1000.0) - 1.0).abs() < 1e-12);
        // -3 dB at the cut-off, -80 dB/decade beyond.
        assert!((f.magnitude(10.0, 1000.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        assert!(f.magnitude(100.0, 1000.0) < 2e-4);
        let f3 = Butterworth::lowpass(3, 50.0, 1000.0).unwrap();
        assert!((f3.magnitude(50.0, 1000.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        assert!(Butterworth::lowpass(4, 600.0, 1000.0).is_err());
        assert!(Butterworth::lowpass(0, 10.0, 1000.0).is_err());
    }

    #[test]
    fn filtfilt_has_no_lag_and_keeps_edges() {
        let f = Butterworth::lowpass(4, 20.0, 1000.0).unwrap();
        let x: Vec<f64> = (0..2000).map(|k| 1.0 + (2.0 * 0.001 * k as f64).sin()).collect();
        let y = f.filtfilt(&x).unwrap();
        let err = |r: std::ops::Range<usize>| r.map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max);
        assert!(err(100..1900) < 1e-6, "filtfilt of a slow sine: {}", err(100..1900));
        assert!(err(0..2000) < 2e-4, "filtfilt of a slow sine, edges: {}", err(0..2000));
        assert!(f.filtfilt(&x[..10]).is_err());
    }

    #[test]
    fn central_differences_are_exact_for_quadratics() {
        let x: Vec<f64> = (0..10).map(|k| (0.1 * k as f64).powi(2)).collect();
        let d = central_difference(&x, 0.1).unwrap();
        for (k, v) in d.iter().enumerate().skip(1).take(8) {
            assert!((v - 2.0 * 0.1 * k as f64).abs() < 1e-12);
        }
    }

    #[test]
    fn resampling_and_decimation() {
        let t = [0.0, 0.4, 1.0, 1.5, 2.0];
        let v = DMatrix::from_column_slice(5, 1, &[0.0, 0.4, 1.0, 1.5, 2.0]);
        let (g, r) = resample_uniform(&t, &v, 0.5).unwrap();
        assert_eq!(g.len(), 5);
        for (k, gk) in g.iter().enumerate() {
            assert!((r[(k, 0)] - gk).abs() < 1e-12);
        }
        assert!(resample_uniform(&[0.0, 0.0, 1.0], &DMatrix::zeros(3, 1), 0.5).is_err());
        let x = vec![1.0; 100];
        let d = decimate(&x, 4, 4).unwrap();
        assert_eq!(d.len(), 25);
        assert!(d.iter().all(|v| (v - 1.0).abs() < 1e-12));
    }

    #[test]
    fn torque_from_current() {
        let u = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
        let g = [torque_gain(100.0, 2.0, 0.1), 1.0];
        let t = torques_from_currents(&u, &g).unwrap();
        assert_eq!(t[(1, 0)], 60.0);
        assert_eq!(t[(1, 1)], 4.0);
        assert!(torques_from_currents(&u, &[1.0]).is_err());
    }
}
