//! Numeric identifiability (section 1.4.4.2.1): which columns of the observation matrix W are
//! independent, in the order given.
//!
//! The book's QR test [1.61]/[1.62] (parameter i is identifiable iff |R_ii| >= tau) is implemented
//! by its intent (pitfall P6): column i is kept iff its distance to the span of the columns kept
//! before it exceeds tau. Householder QR without pivoting can report a tiny |R_ii| for an
//! independent column once earlier columns are dependent; the greedy selection cannot. The
//! distances come from an incremental Gram-Schmidt with re-orthogonalisation ("twice is enough"),
//! and the rank is cross-checked with the singular values of W.

use nalgebra::{DMatrix, DVector};

use super::CalibrationError;

/// The result of [`select_independent_columns`].
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSelection {
    /// The columns kept (identifiable), in the order they were examined.
    pub kept: Vec<usize>,
    /// The columns dropped (not identifiable given the columns before them).
    pub dropped: Vec<usize>,
    /// For each column of W (by index), its distance to the span of the kept columns examined
    /// before it (the |R_ii| of an order-respecting QR).
    pub distances: Vec<f64>,
    /// The threshold used: tau = r c eps max_i |w_i| ([1.62] with max |R_ii| bounded by the
    /// largest column norm, times the number of columns c for the growth of rounding; r = number
    /// of rows), or the tolerance given.
    pub threshold: f64,
    /// The rank of W from its singular values (those above max(r, c) eps sigma_max).
    pub svd_rank: usize,
    /// The singular values of W, largest first.
    pub singular_values: Vec<f64>,
}

impl ColumnSelection {
    /// The number of identifiable parameters b (the number of kept columns).
    pub fn rank(&self) -> usize {
        self.kept.len()
    }

    /// Whether the greedy rank agrees with the SVD rank.
    pub fn consistent(&self) -> bool {
        self.kept.len() == self.svd_rank
    }
}

/// Order-respecting selection of the independent columns of `w`.
///
/// `order` lists the columns in priority order (the parameters easiest to update in the nominal
/// models first; betas last); `None` examines them left to right. Each column is kept iff its
/// distance to the span of the kept columns exceeds `tau = r c eps max_i |w_i|` ([1.62], with
/// max |R_ii| bounded by the largest column norm and a factor c = number of columns for the growth
/// of rounding in the dependency coefficients); `tolerance` overrides tau. Only identifiability
/// of columns with comparable scales is meaningful: mixed units (m, rad) are fine for robots of
/// 1-2 m (pitfall P13).
pub fn select_independent_columns(
    w: &DMatrix<f64>,
    order: Option<&[usize]>,
    tolerance: Option<f64>,
) -> Result<ColumnSelection, CalibrationError> {
    let (rows, cols) = w.shape();
    if rows == 0 || cols == 0 {
        return Err(CalibrationError::TooFewEquations { rows, parameters: cols });
    }
    if w.iter().any(|v| !v.is_finite()) {
        return Err(CalibrationError::NonFinite { what: "the observation matrix W".into() });
    }
    let natural: Vec<usize> = (0..cols).collect();
    let order = order.unwrap_or(&natural);
    let mut seen = vec![false; cols];
    for &i in order {
        if i >= cols || seen[i] {
            return Err(CalibrationError::ParameterIndex { index: i, count: cols });
        }
        seen[i] = true;
    }
    if let Some(t) = tolerance
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(CalibrationError::Option {
            name: "tolerance",
            problem: format!("{t} is not a finite non-negative number"),
        });
    }

    // tau [1.62] with max_i |R_ii| bounded by the largest column norm (|R_ii| <= |w_i|, with
    // equality for the first column examined), times the number of columns c: the distance of a
    // structurally dependent column is the rounding of W amplified by the dependency's
    // coefficients, which the book's r eps max |R_ii| does not cover when r is small (one plane,
    // 60 rows: d_E's distance was 1.4e-13 against r eps max |w_i| = 1.0e-13, while the independent
    // columns were above 0.1).
    let max_norm = (0..cols).map(|i| w.column(i).norm()).fold(0.0, f64::max);
    let threshold = tolerance.unwrap_or(rows as f64 * cols as f64 * f64::EPSILON * max_norm);
    let mut basis: Vec<DVector<f64>> = Vec::with_capacity(cols.min(rows));
    let mut distances = vec![0.0; cols];
    let mut kept = Vec::new();
    let mut dropped = Vec::new();
    for &i in order {
        let mut v = w.column(i).into_owned();
        // classical Gram-Schmidt, twice ("twice is enough")
        for _ in 0..2 {
            for b in &basis {
                let c = b.dot(&v);
                v.axpy(-c, b, 1.0);
            }
        }
        let dist = v.norm();
        distances[i] = dist;
        if dist > threshold && basis.len() < rows {
            basis.push(v / dist);
            kept.push(i);
        } else {
            dropped.push(i);
        }
    }

    let singular_values = {
        let mut s: Vec<f64> = w.clone().svd(false, false).singular_values.iter().cloned().collect();
        s.sort_by(|a, b| b.total_cmp(a));
        s
    };
    let smax = singular_values.first().copied().unwrap_or(0.0);
    let svd_tol = rows.max(cols) as f64 * f64::EPSILON * smax;
    let svd_rank = singular_values.iter().filter(|&&s| s > svd_tol).count();
    Ok(ColumnSelection { kept, dropped, distances, threshold, svd_rank, singular_values })
}

/// The 2-norm condition number sigma_max / sigma_min of `w` [1.64] (infinite when rank deficient).
pub fn condition_number(w: &DMatrix<f64>) -> f64 {
    if w.is_empty() {
        return f64::INFINITY;
    }
    let s = w.clone().svd(false, false).singular_values;
    let max = s.max();
    let min = s.min();
    if min > 0.0 { max / min } else { f64::INFINITY }
}
