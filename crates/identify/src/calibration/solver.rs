//! Calibration solvers (section 1.4.4.3): iterated linear least squares on [1.60] and
//! Levenberg-Marquardt on [1.65], with the statistics [1.68]-[1.72].

use kinesight_robot::Robot;
use nalgebra::{DMatrix, DVector};

use super::identifiability::{ColumnSelection, condition_number, select_independent_columns};
use super::observations::{Assembler, Measurements, ResidualSummary, RowWeights};
use super::{CalibrationError, CalibrationModel};

/// How the non-linear least-squares problem [1.65] is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Iterate the linear model [1.60]: solve [1.66]/[1.67] by QR and update xi (good for rigid
    /// robots).
    #[default]
    IteratedLeastSquares,
    /// Levenberg-Marquardt with Marquardt's scaling (damping `lambda diag(W^T W)`).
    LevenbergMarquardt,
}

/// Which parameters to identify.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum ParameterChoice {
    /// The identifiable ones, by [`select_independent_columns`] on W at the start point, in the
    /// model's parameter order (betas last).
    ///
    /// For pose, position and known-plane measurements W's structure does not depend on the
    /// measured values. For autonomous pairs and plane differences it does: some columns are
    /// zero (or dependent) only when the pairs reach the same pose (the points lie on their
    /// planes) for the model evaluated, so with real measurements and the nominal model they are
    /// O(error) instead, and look identifiable. Determine the set from measurements consistent
    /// with the nominal model (simulated ones, e.g. pairs from
    /// [`other_configuration`](super::other_configuration) on the nominal robot) and pass
    /// [`ParameterChoice::Indices`].
    #[default]
    Identifiable,
    /// These indices (they must be identifiable).
    Indices(Vec<usize>),
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// The solver.
    pub method: Method,
    /// Which parameters to identify.
    pub parameters: ParameterChoice,
    /// The start point; `None` is the nominal parameter vector.
    pub initial: Option<DVector<f64>>,
    /// Row weights (see [`RowWeights`]).
    pub weights: RowWeights,
    /// The most linear solves.
    pub max_iterations: usize,
    /// Converged when the largest parameter update is at most this (m or rad).
    pub step_tolerance: f64,
    /// Converged when the cost changes by at most this fraction.
    pub cost_tolerance: f64,
    /// Initial Levenberg-Marquardt damping (relative to diag(W^T W)).
    pub initial_damping: f64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            method: Method::IteratedLeastSquares,
            parameters: ParameterChoice::Identifiable,
            initial: None,
            weights: RowWeights::default(),
            max_iterations: 50,
            step_tolerance: 1e-12,
            cost_tolerance: 1e-12,
            initial_damping: 1e-3,
        }
    }
}

/// One iteration's report for a progress callback (e.g. a command-line progress line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Iteration number; 0 is the start point.
    pub iteration: usize,
    /// The cost `|DeltaY|^2` (weighted) at the current parameters.
    pub cost: f64,
    /// The largest parameter update of this iteration (0 at the start point and for rejected
    /// Levenberg-Marquardt steps).
    pub step: f64,
    /// The Levenberg-Marquardt damping after this iteration (`None` for iterated least squares).
    pub damping: Option<f64>,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone)]
pub struct CalibrationResult {
    /// The identified complete parameter vector xi_hat (the non-identified parameters keep their
    /// start values).
    pub parameters: DVector<f64>,
    /// The indices of the identified parameters.
    pub identified: Vec<usize>,
    /// Their standard deviations sigma_j = sqrt(C(j, j)), C = sigma_rho^2 (W^T W)^-1
    /// [1.69]-[1.72], in the order of `identified`.
    pub std_dev: DVector<f64>,
    /// The estimated (weighted) residual standard deviation sigma_rho [1.69]/[1.72].
    pub sigma_rho: f64,
    /// The final (weighted) residual vector DeltaY - W Delta xi_hat = F(xi_hat).
    pub residuals: DVector<f64>,
    /// Unweighted residual statistics on the identification measurements.
    pub summary: ResidualSummary,
    /// Number of equations r.
    pub rows: usize,
    /// Linear solves done.
    pub iterations: usize,
    /// Whether a convergence test was met before `max_iterations`.
    pub converged: bool,
    /// cond_2(W) of the identified parameters' (weighted) columns at xi_hat [1.64].
    pub condition_number: f64,
    /// The cost `|DeltaY|^2` at the start and after each iteration.
    pub cost_history: Vec<f64>,
    /// The column selection, when the parameters were chosen automatically.
    pub selection: Option<ColumnSelection>,
}

impl CalibrationResult {
    /// The identified robot (see [`CalibrationModel::to_robot`]).
    pub fn robot(&self, model: &CalibrationModel) -> Result<Robot, CalibrationError> {
        model.to_robot(&self.parameters)
    }

    /// Residual statistics of the identified parameters on other measurements (validation on
    /// configurations not used for identification, section 1.4.4.3).
    pub fn validate(
        &self,
        model: &CalibrationModel,
        measurements: &Measurements,
    ) -> Result<ResidualSummary, CalibrationError> {
        model.residual_summary(&self.parameters, measurements)
    }

    /// The identified errors Delta xi = xi_hat - xi_nominal (all parameters).
    pub fn corrections(&self, model: &CalibrationModel) -> DVector<f64> {
        &self.parameters - model.nominal()
    }
}

/// Least squares `min |b - A x|` by Householder QR; also returns R^-1 row norms when asked.
/// Fails when A (columns) is rank deficient.
fn least_squares(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    iteration: usize,
) -> Result<(DVector<f64>, DMatrix<f64>), CalibrationError> {
    let (rows, cols) = a.shape();
    let qr = a.clone().qr();
    let r = qr.r();
    let max = r.diagonal().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = rows.max(cols) as f64 * f64::EPSILON * max;
    let rank = r.diagonal().iter().filter(|v| v.abs() > tol).count();
    if rank < cols || max == 0.0 {
        return Err(CalibrationError::RankDeficient { rank, columns: cols, iteration });
    }
    let mut qtb = b.clone();
    qr.q_tr_mul(&mut qtb);
    let top = qtb.rows(0, cols).into_owned();
    let x = r.solve_upper_triangular(&top).ok_or(CalibrationError::RankDeficient {
        rank,
        columns: cols,
        iteration,
    })?;
    Ok((x, r))
}

/// sigma_j = sigma_rho |row j of R^-1| (W = Q R, so (W^T W)^-1 = R^-1 R^-T) [1.70]/[1.71].
fn standard_deviations(r: &DMatrix<f64>, sigma_rho: f64) -> DVector<f64> {
    let c = r.ncols();
    let inv = r
        .solve_upper_triangular(&DMatrix::identity(c, c))
        .unwrap_or_else(|| DMatrix::from_element(c, c, f64::INFINITY));
    DVector::from_iterator(c, (0..c).map(|j| sigma_rho * inv.row(j).norm()))
}

/// Calibrates the geometric parameters of `model` from `measurements` (section 1.4.4).
///
/// Identifies the parameters chosen by `options.parameters` (by default the identifiable ones at
/// the start point), by iterated linear least squares or Levenberg-Marquardt, and returns them
/// with their statistics. `progress`, when given, is called at the start point and after each
/// iteration.
pub fn calibrate(
    model: &CalibrationModel,
    measurements: &Measurements,
    options: &CalibrationOptions,
    mut progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<CalibrationResult, CalibrationError> {
    check_options(options)?;
    let mut xi = options.initial.clone().unwrap_or_else(|| model.nominal().clone());
    model.check_parameters(&xi)?;
    measurements.check(model)?;
    let rows = measurements.rows();
    let weights = options.weights;
    let mut assembler = Assembler::new(model, weights);

    let (columns, selection) = match &options.parameters {
        ParameterChoice::Identifiable => {
            let all: Vec<usize> = (0..model.len()).collect();
            let mut w = DMatrix::zeros(rows, all.len());
            let mut dy = DVector::zeros(rows);
            assembler.assemble(&xi, measurements, &all, &mut w, &mut dy, None);
            if rows == 0 {
                return Err(CalibrationError::TooFewEquations { rows, parameters: model.len() });
            }
            let s = select_independent_columns(&w, None, None)?;
            (s.kept.clone(), Some(s))
        }
        ParameterChoice::Indices(indices) => {
            let mut seen = vec![false; model.len()];
            for &i in indices {
                if i >= model.len() || seen[i] {
                    return Err(CalibrationError::ParameterIndex { index: i, count: model.len() });
                }
                seen[i] = true;
            }
            (indices.clone(), None)
        }
    };
    let c = columns.len();
    if c == 0 {
        return Err(CalibrationError::NothingIdentifiable);
    }
    if rows <= c {
        return Err(CalibrationError::TooFewEquations { rows, parameters: c });
    }

    let mut w = DMatrix::zeros(rows, c);
    let mut dy = DVector::zeros(rows);
    assembler.assemble(&xi, measurements, &columns, &mut w, &mut dy, None);
    let mut cost = dy.norm_squared();
    if !cost.is_finite() {
        return Err(CalibrationError::Diverged { iteration: 0 });
    }
    let mut history = vec![cost];
    let mut report = |p: Progress| {
        if let Some(f) = progress.as_deref_mut() {
            f(&p)
        }
    };
    let lm = options.method == Method::LevenbergMarquardt;
    let mut lambda = options.initial_damping;
    report(Progress { iteration: 0, cost, step: 0.0, damping: lm.then_some(lambda) });

    let mut iterations = 0;
    let mut converged = false;
    let mut w_try = DMatrix::zeros(rows, c);
    let mut dy_try = DVector::zeros(rows);
    let mut xi_try = xi.clone();
    while iterations < options.max_iterations {
        iterations += 1;
        let delta = if lm {
            // [W; sqrt(lambda) D] delta = [DeltaY; 0], D = diag(|w_j|)
            let mut a = DMatrix::zeros(rows + c, c);
            a.rows_mut(0, rows).copy_from(&w);
            for j in 0..c {
                a[(rows + j, j)] = (lambda * w.column(j).norm_squared()).sqrt();
            }
            let mut b = DVector::zeros(rows + c);
            b.rows_mut(0, rows).copy_from(&dy);
            least_squares(&a, &b, iterations)?.0
        } else {
            least_squares(&w, &dy, iterations)?.0 // [1.66]/[1.67]
        };
        let step = delta.amax();
        xi_try.copy_from(&xi);
        for (k, &j) in columns.iter().enumerate() {
            xi_try[j] += delta[k];
        }
        if xi_try.iter().any(|v| !v.is_finite()) {
            return Err(CalibrationError::Diverged { iteration: iterations });
        }
        assembler.assemble(&xi_try, measurements, &columns, &mut w_try, &mut dy_try, None);
        let cost_try = dy_try.norm_squared();
        if !cost_try.is_finite() {
            return Err(CalibrationError::Diverged { iteration: iterations });
        }
        let accepted = !lm || cost_try <= cost;
        if accepted {
            std::mem::swap(&mut xi, &mut xi_try);
            std::mem::swap(&mut w, &mut w_try);
            std::mem::swap(&mut dy, &mut dy_try);
            let change = (cost - cost_try).abs();
            cost = cost_try;
            history.push(cost);
            if lm {
                lambda = (lambda / 10.0).max(1e-15);
            }
            report(Progress { iteration: iterations, cost, step, damping: lm.then_some(lambda) });
            if step <= options.step_tolerance || change <= options.cost_tolerance * cost {
                converged = true;
                break;
            }
        } else {
            lambda *= 10.0;
            history.push(cost);
            report(Progress { iteration: iterations, cost, step: 0.0, damping: Some(lambda) });
            if lambda > 1e12 {
                // no descent step left: a stationary point within rounding
                converged = true;
                break;
            }
        }
    }

    // statistics at xi_hat [1.69]-[1.72]
    let (_, r) = least_squares(&w, &dy, 0)?;
    let sigma_rho = (cost / (rows - c) as f64).sqrt();
    let std_dev = standard_deviations(&r, sigma_rho);
    let condition_number = condition_number(&w);
    let summary = model.residual_summary(&xi, measurements)?;
    Ok(CalibrationResult {
        parameters: xi,
        identified: columns,
        std_dev,
        sigma_rho,
        residuals: dy,
        summary,
        rows,
        iterations,
        converged,
        condition_number,
        cost_history: history,
        selection,
    })
}

fn check_options(o: &CalibrationOptions) -> Result<(), CalibrationError> {
    let positive = |name: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(CalibrationError::Option {
                name,
                problem: format!("{v} is not a finite positive number"),
            })
        }
    };
    let non_negative = |name: &'static str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(CalibrationError::Option {
                name,
                problem: format!("{v} is not a finite non-negative number"),
            })
        }
    };
    positive("weights.position", o.weights.position)?;
    positive("weights.orientation", o.weights.orientation)?;
    non_negative("step_tolerance", o.step_tolerance)?;
    non_negative("cost_tolerance", o.cost_tolerance)?;
    positive("initial_damping", o.initial_damping)?;
    if o.max_iterations == 0 {
        return Err(CalibrationError::Option {
            name: "max_iterations",
            problem: "must be at least 1".into(),
        });
    }
    Ok(())
}
