//! Least-squares identification (section 1.6.2.1): `chi_hat = W^+ Y` [1.158] computed by QR,
//! with the statistics [1.159]-[1.163] (sigma_rho, covariance, standard deviations, relative
//! standard deviations %sigma) and the 10 % threshold; weighted least squares per joint
//! [GAU 01]; sequential identification by link blocks [1.175]-[1.178].
//!
//! The QR factorisation is a tall-skinny QR (chunks of rows folded into the running R, in cache)
//! of the column-scaled `[W D^-1 | Y]` ("condition the elements of W properly", after [1.158]):
//! its last column gives `Q^T Y` and the residual norm directly, and the singular values of the
//! small R give the rank and the condition number.

use nalgebra::{DMatrix, DVector};

use super::IdentificationError;
use super::data::IdentificationSystem;

/// How the least-squares problem [1.158] is factorised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LsMethod {
    /// Householder QR of the column-scaled `[W | Y]`, by chunks of rows (tall-skinny QR).
    #[default]
    Qr,
    /// Cholesky of the column-scaled normal matrix `W^T W` (one fast matrix product), with one
    /// step of iterative refinement on the true residual (corrected semi-normal equations): as
    /// accurate as QR while the scaled condition number is well below 1e8, about twice as fast.
    NormalEquations,
}

/// Options of the least-squares solvers.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastSquaresOptions {
    /// The factorisation.
    pub method: LsMethod,
    /// The scaled regressor is rank deficient when `sigma_min / sigma_max` is below this.
    /// Default 1e-10.
    pub rank_tolerance: f64,
    /// Re-estimations of the joint weights in [`weighted_least_squares`] after the first
    /// ordinary estimate (1 is Gautier's one-step method). Default 3.
    pub weighting_iterations: usize,
}

impl Default for LeastSquaresOptions {
    fn default() -> Self {
        Self { method: LsMethod::Qr, rank_tolerance: 1e-10, weighting_iterations: 3 }
    }
}

/// A least-squares estimate with its statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The parameters' names.
    pub names: Vec<String>,
    /// chi_hat [1.158].
    pub values: DVector<f64>,
    /// sigma_chi_j [1.162].
    pub std: DVector<f64>,
    /// sigma_chi_j r% = 100 sigma / |chi_hat| [1.163].
    pub relative_std: DVector<f64>,
    /// C_chi_hat = sigma_rho^2 (W^T W)^-1 [1.161].
    pub covariance: DMatrix<f64>,
    /// sigma_rho [1.160].
    pub sigma_rho: f64,
    /// ||Y - W chi_hat||.
    pub residual_norm: f64,
    /// ||Y - W chi_hat|| / ||Y||.
    pub relative_error: f64,
    /// Number of equations r.
    pub rows: usize,
    /// cond(W) [1.164].
    pub condition: f64,
    /// The condition number of W with unit-norm columns.
    pub scaled_condition: f64,
}

/// The well-identified threshold of section 1.6.5 (%sigma < 10).
pub const WELL_IDENTIFIED_PERCENT: f64 = 10.0;

impl Estimate {
    /// Indices of the parameters whose relative standard deviation exceeds `threshold_percent`
    /// (poorly excited or without significant effect: candidates for removal, giving the
    /// essential parameters [PHA 91]).
    pub fn poorly_identified(&self, threshold_percent: f64) -> Vec<usize> {
        (0..self.values.len())
            .filter(|&i| self.relative_std[i].is_nan() || self.relative_std[i] > threshold_percent)
            .collect()
    }

    /// A text table: name, value, sigma, %sigma, and a `*` where %sigma > `threshold_percent`.
    pub fn table(&self, threshold_percent: f64) -> String {
        let width = self.names.iter().map(String::len).max().unwrap_or(4).max(9);
        let mut s =
            format!("{:<width$} {:>14} {:>12} {:>9}\n", "parameter", "value", "sigma", "%sigma");
        for i in 0..self.values.len() {
            let flag = if self.relative_std[i] <= threshold_percent { "" } else { " *" };
            s.push_str(&format!(
                "{:<width$} {:>14.6e} {:>12.4e} {:>9.2}{flag}\n",
                self.names[i], self.values[i], self.std[i], self.relative_std[i]
            ));
        }
        let flagged = self.poorly_identified(threshold_percent).len();
        s.push_str(&format!(
            "{} parameters, {} equations, cond(W) = {:.4e} (scaled {:.4e}), sigma_rho = {:.4e}, \
             relative error {:.3} %; {flagged} with %sigma > {threshold_percent} (marked *)\n",
            self.values.len(),
            self.rows,
            self.condition,
            self.scaled_condition,
            self.sigma_rho,
            100.0 * self.relative_error
        ));
        s
    }
}

/// Ordinary least squares [1.158] on a system, with the statistics of [1.159]-[1.163].
pub fn ordinary_least_squares(
    system: &IdentificationSystem,
    options: &LeastSquaresOptions,
) -> Result<Estimate, IdentificationError> {
    solve(&system.w, &system.y, None, &system.names, options)
}

/// Least squares of `w x = y` with optional row weights (each row multiplied by its weight
/// before solving), with the statistics of [1.159]-[1.163] of the weighted system.
pub fn solve(
    w: &DMatrix<f64>,
    y: &DVector<f64>,
    row_weights: Option<&[f64]>,
    names: &[String],
    options: &LeastSquaresOptions,
) -> Result<Estimate, IdentificationError> {
    let (r, c) = w.shape();
    if y.len() != r {
        return Err(IdentificationError::Length { what: "Y".into(), expected: r, got: y.len() });
    }
    if names.len() != c {
        return Err(IdentificationError::Length {
            what: "the parameter names".into(),
            expected: c,
            got: names.len(),
        });
    }
    if let Some(wt) = row_weights
        && wt.len() != r
    {
        return Err(IdentificationError::Length {
            what: "the row weights".into(),
            expected: r,
            got: wt.len(),
        });
    }
    if r <= c || c == 0 {
        return Err(IdentificationError::TooFewEquations { rows: r, parameters: c });
    }
    if w.iter().chain(y.iter()).any(|v| !v.is_finite())
        || row_weights.is_some_and(|wt| wt.iter().any(|v| !v.is_finite()))
    {
        return Err(IdentificationError::NonFinite { what: "the system W, Y".into() });
    }
    // Column scaling D: unit-norm columns of the (weighted) W. The normal equations get them
    // from the diagonal of W^T W, computed first.
    let gram = match options.method {
        LsMethod::NormalEquations => Some(weighted_gram(w, y, row_weights)),
        LsMethod::Qr => None,
    };
    let norms: Vec<f64> = match &gram {
        Some((g, _)) => (0..c).map(|k| g[(k, k)].max(0.0).sqrt()).collect(),
        None => (0..c)
            .map(|k| {
                let col = w.column(k);
                match row_weights {
                    None => col.norm(),
                    Some(wt) => {
                        col.iter().zip(wt).map(|(v, s)| (v * s) * (v * s)).sum::<f64>().sqrt()
                    }
                }
            })
            .collect(),
    };
    if norms.contains(&0.0) {
        return Err(IdentificationError::RankDeficient {
            rank: c - norms.iter().filter(|v| **v == 0.0).count(),
            columns: c,
            condition: f64::INFINITY,
        });
    }
    let ynorm = match row_weights {
        None => y.norm(),
        Some(wt) => y.iter().zip(wt).map(|(v, s)| (v * s) * (v * s)).sum::<f64>().sqrt(),
    };
    let (rr, z, qr_residual) = match options.method {
        LsMethod::Qr => {
            let r_aug = tall_skinny_r(w, y, row_weights, &norms);
            let rr = r_aug.view((0, 0), (c, c)).into_owned();
            let z = r_aug.view((0, c), (c, 1)).column(0).into_owned();
            let residual = r_aug[(c, c)].abs();
            (rr, z, Some(residual))
        }
        LsMethod::NormalEquations => {
            let Some((mut g, mut wy)) = gram else {
                return Err(IdentificationError::Option {
                    name: "method",
                    problem: "internal: no normal matrix".into(),
                });
            };
            for i in 0..c {
                wy[i] /= norms[i];
                for j in 0..c {
                    g[(i, j)] /= norms[i] * norms[j];
                }
            }
            let Some(cholesky) = g.cholesky() else {
                return Err(IdentificationError::RankDeficient {
                    rank: c - 1,
                    columns: c,
                    condition: f64::INFINITY,
                });
            };
            // R = L^T, so that R^T R = W^T W and z = R^-T W^T Y, as from a QR.
            let rr = cholesky.l().transpose();
            let Some(z) = cholesky.l().solve_lower_triangular(&wy) else {
                return Err(IdentificationError::RankDeficient {
                    rank: c - 1,
                    columns: c,
                    condition: f64::INFINITY,
                });
            };
            (rr, z, None)
        }
    };
    let svd = rr.clone().svd(false, false);
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    let scaled_condition = if smin > 0.0 { smax / smin } else { f64::INFINITY };
    let condition = {
        let mut unscaled = rr.clone();
        for (k, norm) in norms.iter().enumerate() {
            unscaled.column_mut(k).scale_mut(*norm);
        }
        let s = unscaled.svd(false, false).singular_values;
        if s.min() > 0.0 { s.max() / s.min() } else { f64::INFINITY }
    };
    if smin.is_nan() || smin <= options.rank_tolerance * smax {
        let rank =
            svd.singular_values.iter().filter(|&&s| s > options.rank_tolerance * smax).count();
        return Err(IdentificationError::RankDeficient { rank, columns: c, condition });
    }
    let Some(mut xs) = rr.solve_upper_triangular(&z) else {
        return Err(IdentificationError::RankDeficient { rank: c - 1, columns: c, condition });
    };
    let residual_norm = match qr_residual {
        Some(residual) => residual,
        None => {
            // One step of iterative refinement on the true residual: dx = (R^T R)^-1 W^T rho.
            let rho = scaled_residual(w, y, row_weights, &norms, &xs);
            let g = scaled_transpose_product(w, &rho, row_weights, &norms);
            let correction =
                rr.tr_solve_upper_triangular(&g).and_then(|t| rr.solve_upper_triangular(&t));
            if let Some(dx) = correction {
                xs += dx;
            }
            scaled_residual(w, y, row_weights, &norms, &xs).norm()
        }
    };
    // (R^T R)^-1 = R^-1 R^-T
    let Some(rinv) = rr.solve_upper_triangular(&DMatrix::identity(c, c)) else {
        return Err(IdentificationError::RankDeficient { rank: c - 1, columns: c, condition });
    };
    let sigma2 = residual_norm * residual_norm / (r - c) as f64; // [1.160]
    let mut covariance = &rinv * rinv.transpose() * sigma2; // [1.161]
    let mut values = xs;
    for k in 0..c {
        values[k] /= norms[k];
    }
    for i in 0..c {
        for j in 0..c {
            covariance[(i, j)] /= norms[i] * norms[j];
        }
    }
    let std = DVector::from_fn(c, |i, _| covariance[(i, i)].max(0.0).sqrt()); // [1.162]
    let relative_std = DVector::from_fn(c, |i, _| {
        // [1.163]
        if values[i] != 0.0 { 100.0 * std[i] / values[i].abs() } else { f64::INFINITY }
    });
    Ok(Estimate {
        names: names.to_vec(),
        values,
        std,
        relative_std,
        covariance,
        sigma_rho: sigma2.sqrt(),
        residual_norm,
        relative_error: if ynorm > 0.0 { residual_norm / ynorm } else { residual_norm },
        rows: r,
        condition,
        scaled_condition,
    })
}

/// `S (Y - W D^-1 x)` for scaled parameters x (S the row weights).
fn scaled_residual(
    w: &DMatrix<f64>,
    y: &DVector<f64>,
    row_weights: Option<&[f64]>,
    norms: &[f64],
    xs: &DVector<f64>,
) -> DVector<f64> {
    let x = DVector::from_fn(xs.len(), |k, _| xs[k] / norms[k]);
    let mut rho = y.clone();
    rho.gemv(-1.0, w, &x, 1.0);
    if let Some(wt) = row_weights {
        for (v, s) in rho.iter_mut().zip(wt) {
            *v *= s;
        }
    }
    rho
}

/// `(S W D^-1)^T v`.
fn scaled_transpose_product(
    w: &DMatrix<f64>,
    v: &DVector<f64>,
    row_weights: Option<&[f64]>,
    norms: &[f64],
) -> DVector<f64> {
    let sv = match row_weights {
        None => v.clone(),
        Some(wt) => DVector::from_fn(v.len(), |i, _| v[i] * wt[i]),
    };
    let mut g = DVector::zeros(w.ncols());
    g.gemv_tr(1.0, w, &sv, 0.0);
    for (k, n) in norms.iter().enumerate() {
        g[k] /= n;
    }
    g
}

/// `(S W)^T (S W)` and `(S W)^T S Y` (S the row weights, if any) by chunks of rows: a
/// transposed copy of each chunk feeds a fast matrix product.
pub fn weighted_gram(
    w: &DMatrix<f64>,
    y: &DVector<f64>,
    row_weights: Option<&[f64]>,
) -> (DMatrix<f64>, DVector<f64>) {
    const CHUNK: usize = 1024;
    let (r, c) = w.shape();
    let mut g = DMatrix::zeros(c, c);
    let mut wy = DVector::zeros(c);
    let mut start = 0;
    while start < r {
        let len = CHUNK.min(r - start);
        let block = w.rows(start, len);
        match row_weights {
            None => {
                let bt = block.transpose();
                g.gemm(1.0, &bt, &block, 1.0);
                wy.gemv(1.0, &bt, &y.rows(start, len), 1.0);
            }
            Some(wt) => {
                let mut scaled = block.into_owned();
                let mut yb = y.rows(start, len).into_owned();
                for i in 0..len {
                    scaled.row_mut(i).scale_mut(wt[start + i]);
                    yb[i] *= wt[start + i];
                }
                let bt = scaled.transpose();
                g.gemm(1.0, &bt, &scaled, 1.0);
                wy.gemv(1.0, &bt, &yb, 1.0);
            }
        }
        start += len;
    }
    (g, wy)
}

/// The (c+1) x (c+1) triangular factor of `[W D^-1 | Y]` (rows weighted), by chunks of rows.
fn tall_skinny_r(
    w: &DMatrix<f64>,
    y: &DVector<f64>,
    row_weights: Option<&[f64]>,
    norms: &[f64],
) -> DMatrix<f64> {
    const CHUNK: usize = 1024;
    let (r, c) = w.shape();
    let m = c + 1;
    let mut rfac = DMatrix::<f64>::zeros(0, m);
    let mut start = 0;
    while start < r {
        let end = (start + CHUNK).min(r);
        let rows = end - start;
        let top = rfac.nrows();
        let mut block = DMatrix::<f64>::zeros(top + rows, m);
        block.view_mut((0, 0), (top, m)).copy_from(&rfac);
        for (k, norm) in norms.iter().enumerate() {
            let inv = 1.0 / norm;
            let src = &w.as_slice()[k * r + start..k * r + end];
            let mut dst = block.column_mut(k);
            match row_weights {
                None => {
                    for (i, v) in src.iter().enumerate() {
                        dst[top + i] = v * inv;
                    }
                }
                Some(wt) => {
                    for (i, v) in src.iter().enumerate() {
                        dst[top + i] = v * inv * wt[start + i];
                    }
                }
            }
        }
        for i in 0..rows {
            let s = row_weights.map_or(1.0, |wt| wt[start + i]);
            block[(top + i, c)] = y[start + i] * s;
        }
        let qr = block.qr();
        let rk = qr.r();
        rfac = rk.rows(0, m.min(rk.nrows())).into_owned();
        start = end;
    }
    if rfac.nrows() < m {
        let mut padded = DMatrix::zeros(m, m);
        padded.view_mut((0, 0), (rfac.nrows(), m)).copy_from(&rfac);
        rfac = padded;
    }
    rfac
}

/// The result of [`weighted_least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedEstimate {
    /// The weighted estimate (its sigma_rho is that of the weighted system, close to 1).
    pub estimate: Estimate,
    /// The first, ordinary estimate.
    pub ordinary: Estimate,
    /// The per-joint error standard deviations sigma_j (from the residuals of the last
    /// weighted estimate), whose inverses are the weights.
    pub joint_sigma: Vec<f64>,
}

/// Weighted least squares per joint [GAU 01]: an ordinary estimate, then each joint's error
/// standard deviation `sigma_j^2 = ||rho_j||^2 / (e - b/n)` (its share of the r - b degrees of
/// freedom), and the least squares of the rows weighted by 1/sigma_j. The residuals of the first,
/// ordinary estimate carry part of the noisiest joints' error into the others, so the weights are
/// re-estimated from the weighted residuals `options.weighting_iterations` times. The covariance
/// is that of the weighted system: `sigma_w^2 (W^T S^-2 W)^-1`.
pub fn weighted_least_squares(
    system: &IdentificationSystem,
    options: &LeastSquaresOptions,
) -> Result<WeightedEstimate, IdentificationError> {
    let ordinary = ordinary_least_squares(system, options)?;
    let e = system.instants;
    let dof_share = e as f64 - system.w.ncols() as f64 / system.dof as f64;
    let sigmas = |values: &DVector<f64>| -> Vec<f64> {
        let residual = &system.y - &system.w * values;
        (0..system.dof)
            .map(|i| (residual.rows(i * e, e).norm_squared() / dof_share.max(1.0)).sqrt())
            .collect()
    };
    let mut joint_sigma = sigmas(&ordinary.values);
    let mut estimate = ordinary.clone();
    for _ in 0..options.weighting_iterations.max(1) {
        let floor = joint_sigma.iter().cloned().fold(0.0, f64::max) * 1e-12;
        let floor = if floor > 0.0 { floor } else { 1.0 };
        let weights: Vec<f64> =
            (0..system.rows()).map(|row| 1.0 / joint_sigma[row / e].max(floor)).collect();
        estimate = solve(&system.w, &system.y, Some(&weights), &system.names, options)?;
        let next = sigmas(&estimate.values);
        let change = next
            .iter()
            .zip(&joint_sigma)
            .map(|(a, b)| (a - b).abs() / b.max(floor))
            .fold(0.0, f64::max);
        joint_sigma = next;
        if change < 1e-3 {
            break;
        }
    }
    Ok(WeightedEstimate { estimate, ordinary, joint_sigma })
}

/// One step of [`sequential_least_squares`]: the joints whose equations are used; the
/// parameters of their links and drives are identified.
#[derive(Debug, Clone, PartialEq)]
pub struct SequentialStep {
    /// Joints (0-based).
    pub joints: Vec<usize>,
}

/// The result of [`sequential_least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct SequentialEstimate {
    /// The estimate of each step (its own parameters, with their statistics).
    pub steps: Vec<Estimate>,
    /// All parameters together, in the system's column order, with the standard deviations of
    /// the step that identified them (the uncertainty carried over from earlier steps is not
    /// propagated, which is why errors accumulate, pitfall P17).
    pub values: DVector<f64>,
    /// Standard deviations per parameter (from its step).
    pub std: DVector<f64>,
    /// Relative standard deviations per parameter (%).
    pub relative_std: DVector<f64>,
}

/// Sequential identification by link blocks [1.175]-[1.178]: the regressor is block upper
/// triangular by links (joint i's torque depends on the parameters of links i..n only, property
/// (c)), so the last block (e.g. the wrist) is identified from its joints' equations
/// `Y_n = W_nn chi^n` [1.177], then each earlier block from
/// `Y_k - W_k,known chi_known = W_kk chi^k` [1.178]. Each step must use joints whose equations
/// involve only its own parameters and those already identified.
pub fn sequential_least_squares(
    system: &IdentificationSystem,
    steps: &[SequentialStep],
    options: &LeastSquaresOptions,
) -> Result<SequentialEstimate, IdentificationError> {
    let c = system.w.ncols();
    let mut known = vec![false; c];
    let mut values = DVector::zeros(c);
    let mut std = DVector::from_element(c, f64::NAN);
    let mut relative_std = DVector::from_element(c, f64::NAN);
    let mut results = Vec::with_capacity(steps.len());
    for (s, step) in steps.iter().enumerate() {
        if step.joints.iter().any(|&j| j >= system.dof) {
            return Err(IdentificationError::Option {
                name: "steps",
                problem: format!("step {} names a joint beyond the robot's {}", s + 1, system.dof),
            });
        }
        let params: Vec<usize> = (0..c)
            .filter(|&k| !known[k] && step.joints.contains(&system.column_joint[k]))
            .collect();
        let rows: Vec<usize> = step.joints.iter().flat_map(|&i| system.joint_rows(i)).collect();
        // Every unknown column outside this step must vanish on these rows.
        for k in (0..c).filter(|k| !known[*k] && !params.contains(k)) {
            if rows.iter().any(|&r| system.w[(r, k)] != 0.0) {
                return Err(IdentificationError::Option {
                    name: "steps",
                    problem: format!(
                        "step {} uses equations that involve `{}`, which is neither identified \
                         yet nor part of the step: identify the links beyond first",
                        s + 1,
                        system.names[k]
                    ),
                });
            }
        }
        let mut w = DMatrix::zeros(rows.len(), params.len());
        let mut y = DVector::zeros(rows.len());
        for (a, &r) in rows.iter().enumerate() {
            let mut known_part = 0.0;
            for k in (0..c).filter(|k| known[*k]) {
                known_part += system.w[(r, k)] * values[k];
            }
            y[a] = system.y[r] - known_part;
            for (b, &k) in params.iter().enumerate() {
                w[(a, b)] = system.w[(r, k)];
            }
        }
        let names: Vec<String> = params.iter().map(|&k| system.names[k].clone()).collect();
        let estimate = solve(&w, &y, None, &names, options)?;
        for (b, &k) in params.iter().enumerate() {
            values[k] = estimate.values[b];
            std[k] = estimate.std[b];
            relative_std[k] = estimate.relative_std[b];
            known[k] = true;
        }
        results.push(estimate);
    }
    if let Some(k) = known.iter().position(|k| !k) {
        return Err(IdentificationError::Option {
            name: "steps",
            problem: format!("`{}` is in no step", system.names[k]),
        });
    }
    Ok(SequentialEstimate { steps: results, values, std, relative_std })
}
