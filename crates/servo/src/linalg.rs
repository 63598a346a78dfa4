//! Allocation-free singular value decomposition and pseudo-inverse with a relative threshold.
//!
//! The decomposition is a one-sided (Hestenes) Jacobi SVD: accurate to high relative precision,
//! so a rank drop shows as a singular value at the 1e-16 level instead of the square root of the
//! machine precision that a normal-equations approach would give. It works in place in buffers
//! allocated once for a given matrix shape, so a control loop with a constant task size
//! allocates nothing.

use nalgebra::{DMatrix, DVector};

use crate::error::ServoError;

/// ViSP's default relative pseudo-inverse threshold: a singular value `s_i` is kept when
/// `s_i > 1e-6 * s_max`.
pub const DEFAULT_PINV_THRESHOLD: f64 = 1e-6;

/// At most this many Jacobi sweeps (convergence is quadratic; 6x6 to 8x6 matrices take 5 to 8).
const MAX_SWEEPS: usize = 60;

/// Workspace and result of the SVD / pseudo-inverse of an `m x n` matrix.
///
/// After [`PseudoInverse::compute`]: the singular values in decreasing order, the rank
/// (singular values above `threshold * s_max`), the pseudo-inverse `A^+` (n x m) with the
/// singular directions dropped, and the projector `A^+ A` onto the row space of `A` (n x n).
#[derive(Debug, Clone)]
pub struct PseudoInverse {
    rows: usize,
    cols: usize,
    /// Working matrix: `A` (m x n) when m >= n, else `A^T`; its columns are orthogonalised.
    w: DMatrix<f64>,
    /// The accumulated rotations (p x p, p = min(m, n)).
    v: DMatrix<f64>,
    /// Squared column norms of `w` during the sweeps.
    norms: Vec<f64>,
    /// Singular values, unsorted, then sorted into `sorted`.
    sigma: Vec<f64>,
    order: Vec<usize>,
    sorted: DVector<f64>,
    pinv: DMatrix<f64>,
    row_projector: DMatrix<f64>,
    rank: usize,
    threshold: f64,
    sweeps: usize,
    /// Start the sweeps from the previous right singular vectors (see `set_warm_start`).
    warm_start: bool,
    /// Whether `v` holds the rotations of a previous decomposition of this shape.
    have_v: bool,
    /// Warm starts since the last start from the identity.
    warm_count: usize,
    /// Scratch copy of the matrix for the warm start (m x p).
    a_copy: Vec<f64>,
    /// The last input (column-major), to skip the decomposition when it did not change (a
    /// desired interaction matrix).
    last_input: Vec<f64>,
}

impl PseudoInverse {
    /// A workspace for `rows x cols` matrices.
    pub fn new(rows: usize, cols: usize) -> Self {
        let mut s = Self {
            rows: 0,
            cols: 0,
            w: DMatrix::zeros(0, 0),
            v: DMatrix::zeros(0, 0),
            norms: Vec::new(),
            sigma: Vec::new(),
            order: Vec::new(),
            sorted: DVector::zeros(0),
            pinv: DMatrix::zeros(0, 0),
            row_projector: DMatrix::zeros(0, 0),
            rank: 0,
            threshold: DEFAULT_PINV_THRESHOLD,
            sweeps: 0,
            warm_start: true,
            have_v: false,
            warm_count: 0,
            a_copy: Vec::new(),
            last_input: Vec::new(),
        };
        s.resize(rows, cols);
        s
    }

    /// Sizes the buffers (allocates only when the shape changes).
    fn resize(&mut self, rows: usize, cols: usize) {
        if rows == self.rows && cols == self.cols {
            return;
        }
        let (m, p) = if rows >= cols { (rows, cols) } else { (cols, rows) };
        self.rows = rows;
        self.cols = cols;
        self.w = DMatrix::zeros(m, p);
        self.v = DMatrix::zeros(p, p);
        self.norms = vec![0.0; p];
        self.sigma = vec![0.0; p];
        self.order = (0..p).collect();
        self.a_copy = vec![0.0; m * p];
        self.last_input = vec![f64::NAN; m * p];
        self.have_v = false;
        self.sorted = DVector::zeros(p);
        self.pinv = DMatrix::zeros(cols, rows);
        self.row_projector = DMatrix::zeros(cols, cols);
    }

    /// Decomposes `a` and forms its pseudo-inverse, keeping the singular values above
    /// `threshold * s_max` (ViSP's relative threshold; [`DEFAULT_PINV_THRESHOLD`]).
    ///
    /// Errors if `a` holds a NaN or an infinity. A zero matrix gives rank 0 and a zero
    /// pseudo-inverse. Allocates only when the shape of `a` differs from the last call.
    pub fn compute(&mut self, a: &DMatrix<f64>, threshold: f64) -> Result<(), ServoError> {
        if a.as_slice().iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "matrix to pseudo-invert" });
        }
        if !(threshold >= 0.0 && threshold.is_finite()) {
            return Err(ServoError::InvalidParameter {
                name: "pseudo-inverse threshold",
                reason: format!("{threshold} is not a finite non-negative number"),
            });
        }
        self.resize(a.nrows(), a.ncols());
        if self.have_v && threshold == self.threshold && a.as_slice() == self.last_input.as_slice()
        {
            // same matrix as the last call (e.g. L(s*)): the results are already there
            return Ok(());
        }
        self.last_input.copy_from_slice(a.as_slice());
        self.threshold = threshold;
        let transposed = a.nrows() < a.ncols();
        if transposed {
            a.transpose_to(&mut self.w);
        } else {
            self.w.as_mut_slice().copy_from_slice(a.as_slice());
        }
        self.jacobi();
        self.finish(transposed);
        self.have_v = true;
        Ok(())
    }

    /// In a control loop the matrix changes little from one call to the next: starting the
    /// Jacobi sweeps from the previous right singular vectors (`W = A V_prev`, already nearly
    /// orthogonal) takes one or two sweeps instead of five or six. The result is the same (the
    /// same convergence test); every 256 calls the sweeps restart from the identity so that
    /// rounding in `V` cannot accumulate. On by default.
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
    }

    /// One-sided Jacobi: rotate pairs of columns of `w` until all are mutually orthogonal.
    fn jacobi(&mut self) {
        let m = self.w.nrows();
        let p = self.w.ncols();
        self.sweeps = 0;
        let warm = self.warm_start && self.have_v && self.warm_count < 256 && p > 0 && m > 0;
        let v = self.v.as_mut_slice();
        let w = self.w.as_mut_slice();
        if warm {
            // W = A V_prev
            self.warm_count += 1;
            self.a_copy.copy_from_slice(w);
            let a = &self.a_copy;
            for j in 0..p {
                let col = &mut w[j * m..(j + 1) * m];
                col.fill(0.0);
                for q in 0..p {
                    let f = v[j * p + q];
                    for (x, y) in col.iter_mut().zip(&a[q * m..(q + 1) * m]) {
                        *x += f * y;
                    }
                }
            }
        } else {
            self.warm_count = 0;
            v.fill(0.0);
            for k in 0..p {
                v[k * p + k] = 1.0;
            }
        }
        if p == 0 || m == 0 {
            return;
        }
        for (k, n) in self.norms.iter_mut().enumerate() {
            *n = dot(&w[k * m..(k + 1) * m], &w[k * m..(k + 1) * m]);
        }
        // cyclic-by-rows ordering (fewer sweeps here than a round-robin one)
        for _ in 0..MAX_SWEEPS {
            self.sweeps += 1;
            let mut rotated = false;
            for i in 0..p.saturating_sub(1) {
                for j in (i + 1)..p {
                    let (left, right) = w.split_at_mut(j * m);
                    let ci = &mut left[i * m..(i + 1) * m];
                    let cj = &mut right[..m];
                    let gamma = dot(ci, cj);
                    let (alpha, beta) = (self.norms[i], self.norms[j]);
                    if gamma == 0.0 || gamma * gamma <= 1e-30 * (alpha * beta) {
                        continue;
                    }
                    rotated = true;
                    let zeta = (beta - alpha) / (2.0 * gamma);
                    // t = sign(zeta) / (|zeta| + sqrt(1 + zeta^2)) (the smaller rotation)
                    let az = zeta.abs();
                    let t = if az > 1e150 {
                        0.5 / zeta
                    } else {
                        zeta.signum() / (az + (1.0 + az * az).sqrt())
                    };
                    let c = 1.0 / (1.0 + t * t).sqrt();
                    let s = c * t;
                    rotate(ci, cj, c, s);
                    self.norms[i] = alpha - t * gamma;
                    self.norms[j] = beta + t * gamma;
                    let (vl, vr) = v.split_at_mut(j * p);
                    rotate(&mut vl[i * p..(i + 1) * p], &mut vr[..p], c, s);
                }
            }
            // refresh the norms (the updates drift by rounding)
            for (k, n) in self.norms.iter_mut().enumerate() {
                *n = dot(&w[k * m..(k + 1) * m], &w[k * m..(k + 1) * m]);
            }
            if !rotated {
                break;
            }
        }
    }

    /// Singular values, rank, pseudo-inverse and row-space projector from the rotated columns.
    fn finish(&mut self, transposed: bool) {
        let m = self.w.nrows();
        let p = self.w.ncols();
        for k in 0..p {
            self.sigma[k] = self.norms[k].max(0.0).sqrt();
        }
        let sigma = &self.sigma;
        for (k, o) in self.order.iter_mut().enumerate() {
            *o = k;
        }
        self.order.sort_unstable_by(|&a, &b| sigma[b].total_cmp(&sigma[a]));
        for (k, &o) in self.order.iter().enumerate() {
            self.sorted[k] = self.sigma[o];
        }
        let s_max = if p > 0 { self.sorted[0] } else { 0.0 };
        let cut = self.threshold * s_max;
        self.rank = self.sorted.iter().filter(|&&s| s > cut && s > 0.0).count();
        // A^+ = sum over kept k of (1 / s_k^2) * [v_k w_k^T] (not transposed, n x m)
        //                                   or [w_k v_k^T] (transposed, A = V S U^T)
        self.pinv.as_mut_slice().fill(0.0);
        let (n_out, m_out) = (self.cols, self.rows);
        let full_column_rank = self.rank == n_out;
        let proj = self.row_projector.as_mut_slice();
        proj.fill(0.0);
        if full_column_rank {
            // A^+ A = I
            for k in 0..n_out {
                proj[k * n_out + k] = 1.0;
            }
        }
        for &k in self.order.iter().take(self.rank) {
            let inv = 1.0 / self.norms[k];
            let wk = &self.w.as_slice()[k * m..(k + 1) * m];
            let vk = &self.v.as_slice()[k * p..(k + 1) * p];
            // the column-space vector of A^T (length n) and of A (length m)
            let (row_vec, col_vec): (&[f64], &[f64]) = if transposed { (wk, vk) } else { (vk, wk) };
            // row_vec = sigma * (unit right singular vector) when transposed, unit when not
            let pinv = self.pinv.as_mut_slice();
            for c in 0..m_out {
                let f = col_vec[c] * inv;
                let col = &mut pinv[c * n_out..(c + 1) * n_out];
                for (r, x) in col.iter_mut().enumerate() {
                    *x += row_vec[r] * f;
                }
            }
            if full_column_rank {
                continue;
            }
            // row projector: unit right singular vectors r_k r_k^T
            let scale = if transposed { inv } else { 1.0 };
            let proj = self.row_projector.as_mut_slice();
            for c in 0..n_out {
                let f = row_vec[c] * scale;
                let col = &mut proj[c * n_out..(c + 1) * n_out];
                for (r, x) in col.iter_mut().enumerate() {
                    *x += row_vec[r] * f;
                }
            }
        }
    }

    /// The pseudo-inverse `A^+` (n x m) from the last [`compute`](Self::compute).
    pub fn pinv(&self) -> &DMatrix<f64> {
        &self.pinv
    }

    /// `A^+ A` (n x n), the orthogonal projector onto the row space of `A` (ViSP's `WpW`).
    pub fn row_space_projector(&self) -> &DMatrix<f64> {
        &self.row_projector
    }

    /// The singular values, largest first (`min(m, n)` of them).
    pub fn singular_values(&self) -> &DVector<f64> {
        &self.sorted
    }

    /// The number of Jacobi sweeps the last decomposition took.
    pub fn sweeps(&self) -> usize {
        self.sweeps
    }

    /// The number of singular values above `threshold * s_max`.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// `s_max / s_min` over all `min(m, n)` singular values (infinite when `s_min = 0`, 1 for
    /// an empty matrix).
    pub fn condition_number(&self) -> f64 {
        self.condition_number_of(self.sorted.len())
    }

    /// `s_1 / s_r` over the `r` largest singular values (for a matrix whose rank cannot exceed
    /// `r`, such as `J1 = L cVe eJe` with a 6-column `L`).
    pub fn condition_number_of(&self, r: usize) -> f64 {
        let r = r.min(self.sorted.len());
        if r == 0 {
            return 1.0;
        }
        let (max, min) = (self.sorted[0], self.sorted[r - 1]);
        if min > 0.0 { max / min } else { f64::INFINITY }
    }
}

/// Dot product with four partial sums (a plain sum is a serial chain of dependent adds).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[inline]
fn rotate(a: &mut [f64], b: &mut [f64], c: f64, s: f64) {
    for (x, y) in a.iter_mut().zip(b.iter_mut()) {
        let (xi, yi) = (*x, *y);
        *x = c * xi - s * yi;
        *y = s * xi + c * yi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(a: &DMatrix<f64>) {
        let mut p = PseudoInverse::new(a.nrows(), a.ncols());
        p.compute(a, 1e-12).unwrap();
        let reference = a.clone().pseudo_inverse(1e-12).unwrap();
        assert!((p.pinv() - &reference).norm() < 1e-10 * (1.0 + reference.norm()), "{a}");
        let svd = a.clone().svd(false, false);
        let mut s: Vec<f64> = svd.singular_values.iter().copied().collect();
        s.sort_by(|x, y| y.total_cmp(x));
        for (x, y) in s.iter().zip(p.singular_values().iter()) {
            assert!((x - y).abs() < 1e-12 * s[0]);
        }
        let wpw = &reference * a;
        assert!((p.row_space_projector() - wpw).norm() < 1e-10);
    }

    #[test]
    fn matches_nalgebra_for_tall_wide_and_rank_deficient_matrices() {
        check(&DMatrix::from_fn(8, 6, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * j as f64));
        check(&DMatrix::from_fn(2, 6, |i, j| (i as f64 + 1.0) * (j as f64 - 2.5) + 0.3 * i as f64));
        check(&DMatrix::from_fn(6, 7, |i, j| ((i + 2 * j) as f64).sin()));
        // rank 2, 5 x 4
        let u = DMatrix::from_fn(5, 2, |i, j| (i + j) as f64 + 1.0);
        let v = DMatrix::from_fn(2, 4, |i, j| (i as f64 - j as f64) * 0.5 + 1.0);
        let a = &u * &v;
        check(&a);
        let mut p = PseudoInverse::new(5, 4);
        p.compute(&a, DEFAULT_PINV_THRESHOLD).unwrap();
        assert_eq!(p.rank(), 2);
        assert!(p.singular_values()[2] < 1e-13 * p.singular_values()[0]);
    }

    #[test]
    fn warm_start_gives_the_same_result() {
        let mut warm = PseudoInverse::new(8, 6);
        let mut cold = PseudoInverse::new(8, 6);
        cold.set_warm_start(false);
        for k in 0..600 {
            let t = k as f64 * 0.01;
            let a = DMatrix::from_fn(8, 6, |i, j| {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + (t + i as f64).sin() * 0.3 * (j as f64 + 1.0)
            });
            warm.compute(&a, 1e-6).unwrap();
            cold.compute(&a, 1e-6).unwrap();
            assert!((warm.pinv() - cold.pinv()).norm() < 1e-12 * cold.pinv().norm());
            assert!(
                (warm.singular_values() - cold.singular_values()).norm()
                    < 1e-12 * cold.singular_values()[0]
            );
            if k > 0 && k % 256 != 0 {
                assert!(warm.sweeps() <= cold.sweeps(), "{} vs {}", warm.sweeps(), cold.sweeps());
            }
        }
    }

    #[test]
    fn zero_and_non_finite() {
        let mut p = PseudoInverse::new(3, 6);
        p.compute(&DMatrix::zeros(3, 6), 1e-6).unwrap();
        assert_eq!(p.rank(), 0);
        assert!(p.pinv().iter().all(|&x| x == 0.0));
        assert_eq!(p.condition_number(), f64::INFINITY);
        let mut a = DMatrix::zeros(3, 6);
        a[(1, 1)] = f64::NAN;
        assert!(p.compute(&a, 1e-6).is_err());
    }
}
