//! Local performance measures, dexterity (Dombre & Khalil section 3.6; digest B.6): singular
//! values and rank, the manipulability of Yoshikawa [3.25]-[3.27], the isotropy index (condition
//! number) [3.35] and its characteristic-length form, the lowest singular value, and the velocity
//! and force ellipsoids.
//!
//! Every function takes any `m x n` nalgebra matrix (a [`nalgebra::DMatrix`], the
//! [`nalgebra::Matrix6xX`] of [`crate::KinematicsData`], or a view such as `j.fixed_rows::<3>(0)`
//! for the translational rows). These are analysis functions: they **allocate** (an SVD of a copy
//! of J), unlike the models of [`crate::geometry`], [`crate::jacobian`], [`crate::ik`] and
//! [`crate::ikm`].
//!
//! Conventions (those of Peter Corke's Robotics Toolbox `manipulability`): the Yoshikawa measure
//! of the whole end effector is that of the full 6 x n Jacobian; the translational and rotational
//! measures are those of its first three and last three rows.

use nalgebra::{DMatrix, DVector, Dim, Matrix, RawStorage, SVD, SymmetricEigen};

/// A copy of `j` as a [`DMatrix`].
fn to_dmatrix<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> DMatrix<f64> {
    DMatrix::from_fn(j.nrows(), j.ncols(), |r, c| j[(r, c)])
}

/// The singular values of J, `min(m, n)` of them, in descending order (sigma_i = sqrt of the
/// eigenvalues of `J J^T`, [3.23]).
pub fn singular_values<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> DVector<f64> {
    let m = to_dmatrix(j);
    if m.is_empty() {
        return DVector::zeros(0);
    }
    SVD::new(m, false, false).singular_values
}

/// The rank of J: the number of singular values above `tolerance`, by default
/// `max(m, n) * f64::EPSILON * sigma_max` (the convention of numpy's `matrix_rank`). Its drop
/// below the maximum rank is the order of a singularity (section 1.3.1.4).
pub fn rank<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    tolerance: Option<f64>,
) -> usize {
    let sigma = singular_values(j);
    let sigma_max = sigma.iter().copied().fold(0.0, f64::max);
    let tol = tolerance.unwrap_or(j.nrows().max(j.ncols()) as f64 * f64::EPSILON * sigma_max);
    sigma.iter().filter(|&&s| s > tol).count()
}

/// det(J) of a square J (LU), `None` when J is not square.
pub fn determinant<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> Option<f64> {
    (j.nrows() == j.ncols()).then(|| to_dmatrix(j).determinant())
}

/// det(J J^T), zero at the singularities of a redundant arm (section 1.3.1.4).
pub fn gram_determinant<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> f64 {
    let m = to_dmatrix(j);
    (&m * m.transpose()).determinant()
}

/// Yoshikawa's manipulability `w = sqrt(det(J J^T))` [3.25], equal to `|det J|` for a square J
/// [3.26], computed as the product of the singular values (0 when m > n: `J J^T` is then
/// singular). Proportional to the volume of the velocity ellipsoid; 0 at singularities.
pub fn manipulability<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> f64 {
    if j.nrows() > j.ncols() {
        return 0.0;
    }
    singular_values(j).iter().product()
}

/// The force manipulability `w_f = 1 / sqrt(det(J J^T))` [3.27] (infinite at singularities).
pub fn force_manipulability<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> f64 {
    1.0 / manipulability(j)
}

/// The lowest singular value sigma_min of J (the shortest semi-axis of the velocity ellipsoid,
/// section 3.6.4): the most reliable measure of the distance to a singularity. For m > n this is
/// the smallest of the n singular values.
pub fn lowest_singular_value<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> f64 {
    singular_values(j).iter().copied().fold(f64::INFINITY, f64::min)
}

/// The isotropy index (condition number) `k = sigma_max / sigma_min` [3.35] over the `min(m, n)`
/// singular values: 1 in an isotropic configuration, infinite at singularities. Only meaningful
/// when all rows share one unit; see [`characteristic_length`] otherwise.
pub fn condition_number<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> f64 {
    condition_of(&singular_values(j))
}

fn condition_of(sigma: &DVector<f64>) -> f64 {
    let max = sigma.iter().copied().fold(0.0, f64::max);
    let min = sigma.iter().copied().fold(f64::INFINITY, f64::min);
    if min > 0.0 { max / min } else { f64::INFINITY }
}

/// The inverse of the condition number, `1 / k` in [0, 1] (a bounded isotropy index).
pub fn inverse_condition_number<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> f64 {
    1.0 / condition_number(j)
}

/// The result of [`characteristic_length`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CharacteristicLength {
    /// The characteristic length L (m) that minimises the condition number.
    pub length: f64,
    /// The condition number of the dimensionless Jacobian at that L.
    pub condition_number: f64,
}

/// The characteristic length [ANG 97, CHA 02] of a Jacobian that mixes units: the `L > 0`
/// minimising the condition number [3.35] of J with its first `position_rows` rows divided by L
/// (rows 0..3 for a Jacobian `[v; omega]`). A scan of log L over `[1e-4, 1e4]` followed by a
/// golden-section search on log L around the best sample.
///
/// Where J is singular for every L the condition number is infinite and `length` is 1.
pub fn characteristic_length<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    position_rows: usize,
) -> CharacteristicLength {
    let base = to_dmatrix(j);
    let rows = position_rows.min(base.nrows());
    let mut scaled = base.clone();
    let mut k_of = |log_l: f64| {
        let inv = (-log_l).exp();
        scaled.copy_from(&base);
        for r in 0..rows {
            scaled.row_mut(r).scale_mut(inv);
        }
        condition_of(&SVD::new(scaled.clone(), false, false).singular_values)
    };
    let (lo, hi) = (1e-4f64.ln(), 1e4f64.ln());
    let samples = 81;
    let step = (hi - lo) / (samples - 1) as f64;
    let mut best = (0, f64::INFINITY);
    for i in 0..samples {
        let k = k_of(lo + step * i as f64);
        if k < best.1 {
            best = (i, k);
        }
    }
    if !best.1.is_finite() {
        return CharacteristicLength { length: 1.0, condition_number: f64::INFINITY };
    }
    // golden section on [x_{i-1}, x_{i+1}]
    let mut a = lo + step * (best.0 as f64 - 1.0);
    let mut b = lo + step * (best.0 as f64 + 1.0);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (k_of(c), k_of(d));
    for _ in 0..80 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = k_of(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = k_of(d);
        }
        if (b - a).abs() < 1e-12 {
            break;
        }
    }
    let (x, k) = if fc < fd { (c, fc) } else { (d, fd) };
    let (x, k) = if k <= best.1 { (x, k) } else { (lo + step * best.0 as f64, best.1) };
    CharacteristicLength { length: x.exp(), condition_number: k }
}

/// An ellipsoid of operational space: principal axes (unit columns) and semi-axis lengths, in
/// descending order of the velocity ellipsoid's semi-axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipsoid {
    /// m x m orthonormal matrix whose column i is the i-th principal axis.
    pub axes: DMatrix<f64>,
    /// The m semi-axis lengths, matching the columns of `axes`.
    pub semi_axes: DVector<f64>,
}

fn left_singular<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> (DMatrix<f64>, DVector<f64>) {
    let (m, n) = j.shape();
    // Pad with zero columns when m > n so that U is complete (m x m) and the missing semi-axes
    // are zero; the padding does not change J J^T.
    let padded = DMatrix::from_fn(m, n.max(m), |r, c| if c < n { j[(r, c)] } else { 0.0 });
    let svd = SVD::new(padded, true, false);
    let u = svd.u.expect("U requested");
    (u.columns(0, m).into_owned(), svd.singular_values.rows(0, m).into_owned())
}

/// The velocity (manipulability) ellipsoid `xdot^T (J J^T)^-1 xdot <= 1` [3.22], the image of
/// `||qdot|| <= 1`: axes are the columns of U in the SVD `J = U S V^T` (the eigenvectors of
/// `J J^T`), semi-axes the singular values sigma_i.
///
/// Not the book's vectors [3.33]: those are the right singular vectors V (joint space), digest
/// B.6.1.
pub fn velocity_ellipsoid<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> Ellipsoid {
    let (axes, semi_axes) = left_singular(j);
    Ellipsoid { axes, semi_axes }
}

/// The force ellipsoid `f^T (J J^T) f <= 1`, the wrenches balanced by `||tau|| <= 1`: the same axes
/// as the velocity ellipsoid, semi-axes `1 / sigma_i` (infinite along singular directions).
pub fn force_ellipsoid<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
) -> Ellipsoid {
    let (axes, sigma) = left_singular(j);
    Ellipsoid { axes, semi_axes: sigma.map(|s| 1.0 / s) }
}

/// Asada's dynamic manipulability as in Peter Corke's Robotics Toolbox: with the operational
/// inertia `Mx = J^+T M J^+` restricted to the operational `rows` (0..6 for all, 0..3 for the
/// translation, 3..6 for the rotation), the ratio of its smallest to largest eigenvalue; 0 when J
/// is rank-deficient. `mass` is the n x n joint-space inertia matrix A(q).
///
/// Not in the book's section 3.6; given for comparison with RTB (`manipulability(method="asada")`).
pub fn asada<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    j: &Matrix<f64, R, C, S>,
    mass: &DMatrix<f64>,
    rows: std::ops::Range<usize>,
) -> f64 {
    let jd = to_dmatrix(j);
    let (m, n) = jd.shape();
    if mass.shape() != (n, n)
        || rows.end > m
        || rows.is_empty()
        || rank(&jd, None) < m.min(n)
        || m > n
    {
        return 0.0;
    }
    let Ok(pinv) = jd.clone().pseudo_inverse(1e-12) else {
        return 0.0;
    };
    let mx = pinv.transpose() * mass * &pinv;
    let sub = mx.view((rows.start, rows.start), (rows.len(), rows.len())).into_owned();
    let sym = (&sub + sub.transpose()) * 0.5;
    let e = SymmetricEigen::new(sym).eigenvalues;
    let max = e.max();
    if max > 0.0 { e.min() / max } else { 0.0 }
}

/// The measures of [`measures`], from one SVD.
#[derive(Debug, Clone, PartialEq)]
pub struct Measures {
    /// Singular values, descending (min(m, n) of them).
    pub singular_values: DVector<f64>,
    /// Rank (default tolerance of [`rank`]).
    pub rank: usize,
    /// Manipulability w [3.25]/[3.26].
    pub manipulability: f64,
    /// Condition number k [3.35].
    pub condition_number: f64,
    /// Lowest singular value (section 3.6.4).
    pub lowest_singular_value: f64,
}

/// Singular values, rank, manipulability, condition number and lowest singular value of J from one
/// SVD.
pub fn measures<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(j: &Matrix<f64, R, C, S>) -> Measures {
    let sigma = singular_values(j);
    let sigma_max = sigma.iter().copied().fold(0.0, f64::max);
    let tol = j.nrows().max(j.ncols()) as f64 * f64::EPSILON * sigma_max;
    Measures {
        rank: sigma.iter().filter(|&&s| s > tol).count(),
        manipulability: if j.nrows() > j.ncols() { 0.0 } else { sigma.iter().product() },
        condition_number: condition_of(&sigma),
        lowest_singular_value: sigma.iter().copied().fold(f64::INFINITY, f64::min),
        singular_values: sigma,
    }
}
