//! Identification data: joint samples, the processing of raw logs (section 1.6.2.4: zero-phase
//! low-pass of the positions, central differences [1.166]), simulation of samples, and the
//! stacked system `Y = W chi` grouped by joint [1.173]/[1.174] with parallel filtering and
//! decimation of Y and every column of W alike (section 1.6.3, pitfall P14).

use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsOptions, Robot};
use nalgebra::{DMatrix, DVector};

use super::signal::{
    Butterworth, central_difference, decimation_filter, median_period, resample_uniform,
};
use super::trajectory::FourierTrajectory;
use super::{IdentificationError, Progress};
use crate::base_parameters::BaseParameters;

/// Joint samples ready for the identification model: one row per instant, one column per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Samples {
    /// Time stamps (s), strictly increasing.
    pub time: Vec<f64>,
    /// Joint positions.
    pub q: DMatrix<f64>,
    /// Joint velocities.
    pub qd: DMatrix<f64>,
    /// Joint accelerations.
    pub qdd: DMatrix<f64>,
    /// Joint torques (measured, or computed from currents by [`super::signal::torques_from_currents`]).
    pub tau: DMatrix<f64>,
}

impl Samples {
    /// Number of instants.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q.ncols()
    }

    /// Checks the shapes and that every value is finite.
    pub fn check(&self) -> Result<(), IdentificationError> {
        let (e, n) = (self.time.len(), self.q.ncols());
        for (what, m) in [("qd", &self.qd), ("qdd", &self.qdd), ("tau", &self.tau), ("q", &self.q)]
        {
            if m.nrows() != e || m.ncols() != n {
                return Err(IdentificationError::Length {
                    what: format!("the samples' {what} ({} x {})", m.nrows(), m.ncols()),
                    expected: e * n,
                    got: m.nrows() * m.ncols(),
                });
            }
            if m.iter().any(|v| !v.is_finite()) {
                return Err(IdentificationError::NonFinite {
                    what: format!("the samples' {what}"),
                });
            }
        }
        if self.time.iter().any(|v| !v.is_finite()) {
            return Err(IdentificationError::NonFinite { what: "the time stamps".into() });
        }
        Ok(())
    }

    /// The samples with indices in `start..end`.
    pub fn range(&self, start: usize, end: usize) -> Self {
        let end = end.min(self.len());
        let start = start.min(end);
        let rows = end - start;
        Self {
            time: self.time[start..end].to_vec(),
            q: self.q.rows(start, rows).into_owned(),
            qd: self.qd.rows(start, rows).into_owned(),
            qdd: self.qdd.rows(start, rows).into_owned(),
            tau: self.tau.rows(start, rows).into_owned(),
        }
    }

    /// Splits into the first `fraction` of the samples (identification) and the rest (held out
    /// for validation).
    pub fn split(&self, fraction: f64) -> (Self, Self) {
        let k = ((self.len() as f64) * fraction.clamp(0.0, 1.0)).round() as usize;
        (self.range(0, k), self.range(k, self.len()))
    }
}

/// Simulated samples: the trajectory at `rate_hz` for `duration` s from t = 0 (analytic q, qd,
/// qdd) and the robot's inverse dynamic model with `options` (friction, rotor inertia) as torques.
pub fn simulate(
    robot: &Robot,
    trajectory: &FourierTrajectory,
    rate_hz: f64,
    duration: f64,
    options: DynamicsOptions,
) -> Result<Samples, IdentificationError> {
    if trajectory.dof() != robot.dof() {
        return Err(IdentificationError::Length {
            what: "the trajectory's joints".into(),
            expected: robot.dof(),
            got: trajectory.dof(),
        });
    }
    if !(rate_hz.is_finite() && rate_hz > 0.0 && duration.is_finite() && duration > 0.0) {
        return Err(IdentificationError::Option {
            name: "rate/duration",
            problem: format!("{rate_hz} Hz for {duration} s"),
        });
    }
    let count = (duration * rate_hz).round() as usize + 1;
    let time: Vec<f64> = (0..count).map(|k| k as f64 / rate_hz).collect();
    let (q, qd, qdd) = trajectory.sample(&time);
    let tau = inverse_dynamics(robot, &q, &qd, &qdd, options)?;
    Ok(Samples { time, q, qd, qdd, tau })
}

/// The inverse dynamic model at every row of (q, qd, qdd).
pub fn inverse_dynamics(
    robot: &Robot,
    q: &DMatrix<f64>,
    qd: &DMatrix<f64>,
    qdd: &DMatrix<f64>,
    options: DynamicsOptions,
) -> Result<DMatrix<f64>, IdentificationError> {
    let n = robot.dof();
    let mut data = robot.dynamics_data();
    let mut tau = DMatrix::zeros(q.nrows(), n);
    let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..q.nrows() {
        for j in 0..n {
            a[j] = q[(k, j)];
            b[j] = qd[(k, j)];
            c[j] = qdd[(k, j)];
        }
        let t = robot.inverse_dynamics(&a, &b, &c, None, options, &mut data)?;
        for j in 0..n {
            tau[(k, j)] = t[j];
        }
    }
    Ok(tau)
}

/// A raw joint log: time stamps, positions, optionally velocities, and torques, one row per
/// instant (the sampling may be irregular).
#[derive(Debug, Clone, PartialEq)]
pub struct RawLog {
    /// Time stamps (s), strictly increasing.
    pub time: Vec<f64>,
    /// Joint positions.
    pub q: DMatrix<f64>,
    /// Joint velocities, if logged.
    pub qd: Option<DMatrix<f64>>,
    /// Joint torques.
    pub tau: DMatrix<f64>,
}

/// Where the joint velocities come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VelocitySource {
    /// Central differences of the filtered positions [1.166] (the book's procedure).
    #[default]
    Differentiate,
    /// The logged velocities, filtered like the positions (falls back to differentiation when
    /// the log has none).
    Measured,
}

/// Options of [`process`].
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessingOptions {
    /// Cut-off of the zero-phase Butterworth low-pass on positions (and logged velocities), Hz;
    /// `None` filters nothing. The book does not give it: take 5-10 times the trajectory's
    /// highest harmonic, well below the torque ripple.
    pub cutoff_hz: Option<f64>,
    /// Order of the low-pass (applied forward and backward). Default 4.
    pub order: usize,
    /// Velocity source.
    pub velocity: VelocitySource,
    /// Samples dropped at each end after filtering and differentiation (edge effects and the
    /// one-sided differences there); `None` drops one period of the cut-off frequency (2 samples
    /// without a filter).
    pub trim: Option<usize>,
    /// Relative spread of the sampling periods above which the log is first resampled onto a
    /// uniform grid at its median period (linear interpolation). Default 0.05.
    pub resample_tolerance: f64,
}

impl Default for ProcessingOptions {
    fn default() -> Self {
        Self {
            cutoff_hz: Some(10.0),
            order: 4,
            velocity: VelocitySource::Differentiate,
            trim: None,
            resample_tolerance: 0.05,
        }
    }
}

/// Processes a raw log into samples (section 1.6.2.4): resampling onto a uniform grid when the
/// time stamps are irregular, zero-phase low-pass filtering of q (4th-order Butterworth forward
/// and backward), qd and qdd by central differences [1.166]. Torques are left unfiltered here:
/// they are filtered with the regressor columns, in parallel, by [`stack`] (pitfall P14).
pub fn process(raw: &RawLog, options: &ProcessingOptions) -> Result<Samples, IdentificationError> {
    let (e, n) = (raw.time.len(), raw.q.ncols());
    if raw.q.nrows() != e || raw.tau.nrows() != e || raw.tau.ncols() != n {
        return Err(IdentificationError::Length {
            what: "the log's rows (q, tau)".into(),
            expected: e,
            got: raw.q.nrows().min(raw.tau.nrows()),
        });
    }
    if let Some(qd) = &raw.qd
        && (qd.nrows() != e || qd.ncols() != n)
    {
        return Err(IdentificationError::Length {
            what: "the log's velocity rows".into(),
            expected: e,
            got: qd.nrows(),
        });
    }
    for (what, m) in [("q", Some(&raw.q)), ("tau", Some(&raw.tau)), ("qd", raw.qd.as_ref())] {
        if m.is_some_and(|m| m.iter().any(|v| !v.is_finite())) {
            return Err(IdentificationError::NonFinite { what: format!("the log's {what}") });
        }
    }
    let period = median_period(&raw.time)?;
    let spread =
        raw.time.windows(2).map(|w| ((w[1] - w[0]) / period - 1.0).abs()).fold(0.0, f64::max);
    // Columns: q, then qd if any, then tau.
    let with_qd = raw.qd.is_some() && options.velocity == VelocitySource::Measured;
    let width = n * (2 + usize::from(with_qd));
    let mut all = DMatrix::zeros(e, width);
    all.columns_mut(0, n).copy_from(&raw.q);
    if with_qd && let Some(qd) = &raw.qd {
        all.columns_mut(n, n).copy_from(qd);
    }
    all.columns_mut(width - n, n).copy_from(&raw.tau);
    let (time, all) = if spread > options.resample_tolerance {
        resample_uniform(&raw.time, &all, period)?
    } else {
        (raw.time.clone(), all)
    };
    let e = time.len();
    let trim = options.trim.unwrap_or(match options.cutoff_hz {
        Some(fc) if fc > 0.0 => ((1.0 / (period * fc)).ceil() as usize).max(2),
        _ => 2,
    });
    let needed = 2 * trim + 3;
    if e < needed {
        return Err(IdentificationError::SignalTooShort { what: "the log".into(), len: e, needed });
    }
    let filter = match options.cutoff_hz {
        Some(fc) => Some(Butterworth::lowpass(options.order, fc, 1.0 / period)?),
        None => None,
    };
    let mut scratch = Vec::new();
    let mut smooth = |col: Vec<f64>| -> Result<Vec<f64>, IdentificationError> {
        let mut col = col;
        if let Some(f) = &filter {
            f.filtfilt_in_place(&mut col, &mut scratch)?;
        }
        Ok(col)
    };
    let (mut q, mut qd, mut qdd) =
        (DMatrix::zeros(e, n), DMatrix::zeros(e, n), DMatrix::zeros(e, n));
    for j in 0..n {
        let qj = smooth(all.column(j).iter().cloned().collect())?;
        let qdj = if with_qd {
            smooth(all.column(n + j).iter().cloned().collect())?
        } else {
            central_difference(&qj, period)?
        };
        let qddj = central_difference(&qdj, period)?;
        for k in 0..e {
            q[(k, j)] = qj[k];
            qd[(k, j)] = qdj[k];
            qdd[(k, j)] = qddj[k];
        }
    }
    let tau = all.columns(width - n, n).into_owned();
    let samples = Samples { time, q, qd, qdd, tau };
    Ok(samples.range(trim, e - trim))
}

/// Which columns the stacked regressor has.
#[derive(Debug, Clone, Copy)]
pub enum Columns<'a> {
    /// The base parameters' columns (ordinary and weighted least squares).
    Base(&'a BaseParameters),
    /// All standard columns of a layout (physically consistent identification).
    Standard(RegressorLayout),
}

/// Options of [`stack`].
#[derive(Debug, Clone, PartialEq)]
pub struct StackOptions {
    /// Decimation factor R of the parallel filtering (1: no filtering or decimation).
    pub decimation: usize,
    /// Order of the zero-phase Butterworth anti-aliasing filter (cut-off `0.8 (fs/2) / R`, as
    /// Matlab's `decimate`). Default 4 (8 with the backward pass).
    pub filter_order: usize,
}

impl Default for StackOptions {
    fn default() -> Self {
        Self { decimation: 1, filter_order: 4 }
    }
}

impl StackOptions {
    /// The decimation of the book's rule r >= 500 c (section 1.6.5): the largest factor that
    /// keeps at least `500 * parameters` equations from `samples * dof` (at least 1).
    pub fn for_rule_of_500(samples: usize, dof: usize, parameters: usize) -> Self {
        let rows = samples * dof;
        let factor = (rows / (500 * parameters.max(1))).max(1);
        Self { decimation: factor, ..Self::default() }
    }
}

/// The stacked identification system `Y = W chi + rho` [1.156], rows grouped by joint
/// [1.173]/[1.174]: rows `i*e .. (i+1)*e` are joint i's equations at the e instants.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentificationSystem {
    /// The regressor W (n e x b).
    pub w: DMatrix<f64>,
    /// The torques Y (n e).
    pub y: DVector<f64>,
    /// Number of joints n.
    pub dof: usize,
    /// Number of instants e (after decimation).
    pub instants: usize,
    /// The time of each instant.
    pub time: Vec<f64>,
    /// The parameters' names, one per column.
    pub names: Vec<String>,
    /// For each column, its index among the layout's standard parameters.
    pub columns: Vec<usize>,
    /// For each column, the joint (0-based) of its link or drive.
    pub column_joint: Vec<usize>,
    /// The regressor layout.
    pub layout: RegressorLayout,
}

impl IdentificationSystem {
    /// Number of equations r = n e.
    pub fn rows(&self) -> usize {
        self.w.nrows()
    }

    /// Joint i's rows of W.
    pub fn joint_rows(&self, i: usize) -> std::ops::Range<usize> {
        i * self.instants..(i + 1) * self.instants
    }

    /// The predicted torques `W values`.
    pub fn predict(&self, values: &DVector<f64>) -> Result<DVector<f64>, IdentificationError> {
        if values.len() != self.w.ncols() {
            return Err(IdentificationError::Length {
                what: "the parameter vector".into(),
                expected: self.w.ncols(),
                got: values.len(),
            });
        }
        Ok(&self.w * values)
    }

    /// The prediction errors on this system: residual RMS per joint and the relative error
    /// `||Y - W values|| / ||Y||` (direct or cross validation, section 1.6.5).
    pub fn validate(&self, values: &DVector<f64>) -> Result<Validation, IdentificationError> {
        let predicted = self.predict(values)?;
        let residual = &self.y - &predicted;
        let rms = (0..self.dof)
            .map(|i| {
                let r = residual.rows(i * self.instants, self.instants);
                (r.norm_squared() / self.instants.max(1) as f64).sqrt()
            })
            .collect();
        let measured_rms = (0..self.dof)
            .map(|i| {
                let y = self.y.rows(i * self.instants, self.instants);
                (y.norm_squared() / self.instants.max(1) as f64).sqrt()
            })
            .collect();
        let ynorm = self.y.norm();
        Ok(Validation {
            rms,
            measured_rms,
            relative_error: if ynorm > 0.0 { residual.norm() / ynorm } else { residual.norm() },
            predicted,
        })
    }
}

/// Prediction errors of an identified model on a system (see [`IdentificationSystem::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    /// Residual RMS per joint (Nm or N).
    pub rms: Vec<f64>,
    /// RMS of the measured torques per joint, for scale.
    pub measured_rms: Vec<f64>,
    /// `||Y - W chi|| / ||Y||`.
    pub relative_error: f64,
    /// The predicted torques, rows as in the system.
    pub predicted: DVector<f64>,
}

/// Builds the identification system from samples: the regressor at every instant
/// (unit-parameter Newton-Euler [1.170]), arranged by joint [1.173]; with `decimation > 1`, Y_i
/// and every column of W_i are low-pass filtered with the same zero-phase filter and decimated
/// (parallel filtering, section 1.6.3). Columns of a joint block that are identically zero
/// (the links before the joint, by the block-triangular structure [1.175]) are skipped by the
/// filter. Progress is
/// reported about every 1000 instants.
pub fn stack(
    robot: &Robot,
    samples: &Samples,
    columns: Columns,
    options: &StackOptions,
    mut progress: Option<&mut dyn FnMut(Progress)>,
) -> Result<IdentificationSystem, IdentificationError> {
    samples.check()?;
    let n = robot.dof();
    if n == 0 {
        return Err(IdentificationError::NoJoints);
    }
    if samples.dof() != n {
        return Err(IdentificationError::Length {
            what: "the samples' joints".into(),
            expected: n,
            got: samples.dof(),
        });
    }
    if options.decimation == 0 {
        return Err(IdentificationError::Option {
            name: "decimation",
            problem: "0 is not a factor".into(),
        });
    }
    let (layout, cols, names) = match columns {
        Columns::Base(base) => {
            if base.dof != n {
                return Err(IdentificationError::Length {
                    what: "the base parameters' joints".into(),
                    expected: n,
                    got: base.dof,
                });
            }
            (base.layout, base.kept.clone(), base.base_names())
        }
        Columns::Standard(layout) => {
            let c = n * layout.per_joint();
            let names: Vec<String> = (1..=n).flat_map(|j| layout.names(j)).collect();
            (layout, (0..c).collect(), names)
        }
    };
    let e = samples.len();
    let b = cols.len();
    let per_joint = layout.per_joint();
    let mut w = DMatrix::zeros(n * e, b);
    let mut y = DVector::zeros(n * e);
    let mut data = robot.dynamics_data();
    let mut phi = robot.regressor_matrix(layout);
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    // Regressors of a chunk of instants are buffered, then written column by column: each
    // (column, joint) pair is a contiguous run of W (column-major), so the writes stream.
    const CHUNK: usize = 64;
    let width = phi.ncols();
    let mut buffer = vec![0.0; CHUNK * n * width];
    let last_joint: Vec<usize> = cols.iter().map(|&col| (col / per_joint).min(n - 1)).collect();
    let mut start = 0;
    while start < e {
        let len = CHUNK.min(e - start);
        for kk in 0..len {
            let k = start + kk;
            for j in 0..n {
                q[j] = samples.q[(k, j)];
                qd[j] = samples.qd[(k, j)];
                qdd[j] = samples.qdd[(k, j)];
            }
            robot.regressor(&q, &qd, &qdd, layout, &mut data, &mut phi)?;
            buffer[kk * n * width..(kk + 1) * n * width].copy_from_slice(phi.as_slice());
        }
        for j in 0..n {
            y.rows_mut(j * e + start, len).copy_from(&samples.tau.view((start, j), (len, 1)));
        }
        for (c, &col) in cols.iter().enumerate() {
            // Rows of joints beyond the column's link are structurally zero [1.175].
            let column = &mut w.as_mut_slice()[c * n * e..(c + 1) * n * e];
            for i in 0..=last_joint[c] {
                let run = &mut column[i * e + start..i * e + start + len];
                for (kk, v) in run.iter_mut().enumerate() {
                    // phi is column-major n x width: entry (i, col) at col * n + i.
                    *v = buffer[kk * n * width + col * n + i];
                }
            }
        }
        start += len;
        if let Some(p) = progress.as_deref_mut()
            && (start % 1024 < CHUNK || start == e)
        {
            p(Progress { stage: "regressor", done: start, total: e });
        }
    }
    let mut time = samples.time.clone();
    let (w, y, instants) = if options.decimation > 1 {
        let r = options.decimation;
        let filter = decimation_filter(r, options.filter_order)?;
        let kept = e.div_ceil(r);
        let mut wd = DMatrix::zeros(n * kept, b);
        let mut yd = DVector::zeros(n * kept);
        let mut scratch = Vec::new();
        let mut buffer = vec![0.0; e];
        for i in 0..n {
            buffer.copy_from_slice(y.rows(i * e, e).as_slice());
            filter.filtfilt_in_place(&mut buffer, &mut scratch)?;
            for (s, v) in buffer.iter().step_by(r).enumerate() {
                yd[i * kept + s] = *v;
            }
            for c in 0..b {
                let column = &w.column(c);
                let slice = &column.as_slice()[i * e..(i + 1) * e];
                if slice.iter().all(|v| *v == 0.0) {
                    continue;
                }
                buffer.copy_from_slice(slice);
                filter.filtfilt_in_place(&mut buffer, &mut scratch)?;
                for (s, v) in buffer.iter().step_by(r).enumerate() {
                    wd[(i * kept + s, c)] = *v;
                }
            }
            if let Some(p) = progress.as_deref_mut() {
                p(Progress { stage: "parallel filtering", done: i + 1, total: n });
            }
        }
        time = time.into_iter().step_by(r).collect();
        (wd, yd, kept)
    } else {
        (w, y, e)
    };
    let column_joint = cols.iter().map(|&c| c / per_joint).collect();
    Ok(IdentificationSystem {
        w,
        y,
        dof: n,
        instants,
        time,
        names,
        columns: cols,
        column_joint,
        layout,
    })
}
