//! The inverse kinematic model (section 1.3.2): joint velocities `qdot` for a desired operational
//! velocity `xdot = [v; omega]`, with `xdot = J(q) qdot`.
//!
//! * [`solve_regular`]: `qdot = J^-1 xdot` [1.35] for a square, regular J (LU).
//! * [`block_triangular_inverse`]: J^-1 of a block lower-triangular J [1.36]/[1.37], and
//!   [`rx90_inverse_jacobian_link3`], the closed form 3J6^-1 of Example 1.6.
//! * [`PseudoInverse`]: J^+ [1.38], computed as `J^T (J J^T)^+` from the eigen-decomposition of the
//!   6x6 symmetric `J J^T`, with a relative threshold on the singular values.
//! * [`InverseKinematics`]: a workspace for the pseudo-inverse solution [1.38], the null-space
//!   terms [1.39]-[1.41] and damped least squares.
//!
//! Jacobians are the `6 x n` [`Matrix6xX`] of [`crate::KinematicsData`] (any n); joint vectors
//! are slices of length n. Nothing here allocates after the workspace is built.

use nalgebra::{
    DMatrix, DVectorView, DVectorViewMut, Matrix3, Matrix6, Matrix6xX, MatrixXx6, SymmetricEigen,
    Vector6,
};

use crate::{Robot, RobotError};

/// The default relative threshold of [`PseudoInverse`]: a singular value sigma_i is kept when
/// `sigma_i > 1e-6 sigma_max` (ViSP's default).
pub const DEFAULT_RELATIVE_THRESHOLD: f64 = 1e-6;

fn check_finite<'a>(
    values: impl IntoIterator<Item = &'a f64>,
    what: &'static str,
) -> Result<(), RobotError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RobotError::NonFinite { what })
    }
}

fn check_len(expected: usize, got: usize) -> Result<(), RobotError> {
    if expected == got { Ok(()) } else { Err(RobotError::DofMismatch { expected, got }) }
}

/// `J J^T` of a 6 x n matrix, without allocating.
#[inline]
pub(crate) fn j_jt(j: &Matrix6xX<f64>) -> Matrix6<f64> {
    let mut a = Matrix6::zeros();
    for c in j.column_iter() {
        a.ger(1.0, &c, &c, 1.0);
    }
    a
}

/// The regular inverse kinematic model [1.35], `qdot = J^-1 xdot` (the book prints
/// `xdot = J^-1 qdot`, an OCR slip), for a square 6 x 6 J, by LU with partial pivoting.
///
/// Errors: [`RobotError::DofMismatch`] if J is not 6 x 6 or `qdot` has the wrong length,
/// [`RobotError::Singular`] if J is singular (a pivot below `1e-12` times the largest entry).
pub fn solve_regular(
    j: &Matrix6xX<f64>,
    xdot: &Vector6<f64>,
    qdot: &mut [f64],
) -> Result<(), RobotError> {
    check_len(6, j.ncols())?;
    check_len(6, qdot.len())?;
    check_finite(j.iter(), "Jacobian")?;
    check_finite(xdot.iter(), "operational velocity")?;
    let square: Matrix6<f64> = j.fixed_columns::<6>(0).into_owned();
    let lu = square.lu();
    let u = lu.u();
    let scale = square.amax();
    if scale == 0.0 || (0..6).any(|i| u[(i, i)].abs() <= 1e-12 * scale) {
        return Err(RobotError::Singular(
            "the Jacobian is singular: use the pseudo-inverse".into(),
        ));
    }
    let x =
        lu.solve(xdot).ok_or_else(|| RobotError::Singular("the Jacobian is singular".into()))?;
    qdot.copy_from_slice(x.as_slice());
    Ok(())
}

/// The inverse of a block lower-triangular `J = [[A, 0], [B, C]]` with 3 x 3 blocks [1.36]:
/// `J^-1 = [[A^-1, 0], [-C^-1 B A^-1, C^-1]]` [1.37] (the book prints the left-hand side as J).
/// A 6-dof arm with a spherical wrist has this form for the Jacobian of the wrist centre.
///
/// Errors: [`RobotError::Structure`] if the upper-right block is not zero (to `1e-12` of the
/// largest entry), [`RobotError::Singular`] if A or C is singular.
pub fn block_triangular_inverse(j: &Matrix6<f64>) -> Result<Matrix6<f64>, RobotError> {
    check_finite(j.iter(), "Jacobian")?;
    let scale = j.amax();
    if j.fixed_view::<3, 3>(0, 3).amax() > 1e-12 * scale {
        return Err(RobotError::Structure(
            "the Jacobian is not block lower-triangular (upper-right 3x3 block not zero)".into(),
        ));
    }
    let a: Matrix3<f64> = j.fixed_view::<3, 3>(0, 0).into_owned();
    let b: Matrix3<f64> = j.fixed_view::<3, 3>(3, 0).into_owned();
    let c: Matrix3<f64> = j.fixed_view::<3, 3>(3, 3).into_owned();
    let invert = |m: Matrix3<f64>, name: &str| {
        let det = m.determinant();
        if det.abs() <= 1e-12 * m.amax().powi(3) || !det.is_finite() {
            Err(RobotError::Singular(format!("block {name} of [1.36] is singular")))
        } else {
            m.try_inverse().ok_or_else(|| RobotError::Singular(format!("block {name} is singular")))
        }
    };
    let a_inv = invert(a, "A")?;
    let c_inv = invert(c, "C")?;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a_inv);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-c_inv * b * a_inv));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c_inv);
    Ok(out)
}

/// The closed-form inverse 3J6^-1 of the RX-90 Jacobian projected in frame 3 (Example 1.6, with
/// element (6,6) = S4/S5 where the book prints "S4/15"), for D3 = `d3`, RL4 = `rl4`.
///
/// [`RobotError::Singular`] at the elbow (C3 = 0), shoulder (S23 RL4 - C2 D3 = 0) and wrist
/// (S5 = 0) singularities (|.| below 1e-12).
pub fn rx90_inverse_jacobian_link3(
    d3: f64,
    rl4: f64,
    q: &[f64],
) -> Result<Matrix6<f64>, RobotError> {
    check_len(6, q.len())?;
    check_finite(q, "joint vector")?;
    let c2 = q[1].cos();
    let (s3, c3) = q[2].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let (s4, c4) = q[3].sin_cos();
    let (s5, c5) = q[4].sin_cos();
    let shoulder = s23 * rl4 - c2 * d3;
    let tiny = 1e-12;
    if (c3 * d3).abs() < tiny || shoulder.abs() < tiny || s5.abs() < tiny || rl4.abs() < tiny {
        return Err(RobotError::Singular(format!(
            "3J6 is singular: C3 D3 = {:.3e}, S23 RL4 - C2 D3 = {shoulder:.3e}, S5 = {s5:.3e}",
            c3 * d3
        )));
    }
    let v1 = 1.0 / shoulder;
    let v2 = -rl4 + s3 * d3;
    let v3 = 1.0 / (c3 * d3);
    let v4 = c4 * c5 / s5;
    let v5 = s4 * c5 / s5;
    let v6 = s3 / (c3 * rl4);
    let v7 = 1.0 / (s5 * rl4);
    let v8 = (-s23 * v4 - c23) * v1;
    #[rustfmt::skip]
    let m = Matrix6::new(
        0.0,            0.0,             v1,                   0.0,      0.0, 0.0,
        0.0,            v3,              0.0,                  0.0,      0.0, 0.0,
        -1.0 / rl4,     v2 * v3 / rl4,   0.0,                  0.0,      0.0, 0.0,
        -s4 * c5 * v7,  v5 * v6,         v8,                   v4,       1.0, -v5,
        c4 / rl4,       -c4 * v6,        -s23 * s4 * v1,       s4,       0.0, c4,
        s4 * v7,        -s4 * v6 / s5,   s23 * c4 * v1 / s5,   -c4 / s5, 0.0, s4 / s5,
    );
    Ok(m)
}

/// The pseudo-inverse J^+ of a 6 x n Jacobian [1.38], computed without allocation from the
/// eigen-decomposition `J J^T = U diag(lambda) U^T` of the 6x6 symmetric `J J^T`:
/// `J^+ = J^T (J J^T)^+ = sum_i (J^T u_i) u_i^T / sigma_i^2` over the singular values
/// `sigma_i > relative_threshold * sigma_max`. This is the Moore-Penrose inverse of J truncated to
/// those singular values (valid for any n, redundant or not, regular or singular).
///
/// For accuracy sigma_i is taken as `|u_i^T J|` (the norm of a row of `U^T J`, relative error
/// about `eps * sigma_max / sigma_i`) rather than `sqrt(lambda_i)` (relative error
/// `eps * (sigma_max / sigma_i)^2`). The eigenvectors of `J J^T` still carry absolute errors of
/// about `eps sigma_max^2 / gap`, so J^+ itself is accurate to about `eps k^2` relative
/// (k = sigma_max / sigma_min): 1e-10 at k = 1e3. An SVD of J is more accurate near
/// singularities (and allocates for a runtime n).
#[derive(Debug, Clone)]
pub struct PseudoInverse {
    pinv: MatrixXx6<f64>,
    /// `U^T J`, whose row i is sigma_i v_i^T.
    rows: Matrix6xX<f64>,
    singular_values: Vector6<f64>,
    rank: usize,
    /// sigma_i is kept when `sigma_i > relative_threshold * sigma_max`;
    /// default [`DEFAULT_RELATIVE_THRESHOLD`].
    pub relative_threshold: f64,
}

impl PseudoInverse {
    /// A workspace for robots with `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self {
            pinv: MatrixXx6::zeros(dof),
            rows: Matrix6xX::zeros(dof),
            singular_values: Vector6::zeros(),
            rank: 0,
            relative_threshold: DEFAULT_RELATIVE_THRESHOLD,
        }
    }

    /// Computes J^+ of `j` (6 x dof) [1.38] and returns it (dof x 6).
    pub fn compute(&mut self, j: &Matrix6xX<f64>) -> Result<&MatrixXx6<f64>, RobotError> {
        let n = self.pinv.nrows();
        check_len(n, j.ncols())?;
        check_finite(j.iter(), "Jacobian")?;
        let eigen = SymmetricEigen::new(j_jt(j));
        let u = &eigen.eigenvectors;
        // row i of U^T J is sigma_i v_i^T
        u.tr_mul_to(j, &mut self.rows);
        let mut sigma = Vector6::zeros();
        for i in 0..6 {
            sigma[i] = self.rows.row(i).norm();
        }
        let sigma_max = sigma.max();
        let cut = self.relative_threshold * sigma_max;
        self.pinv.fill(0.0);
        let mut rank = 0;
        for i in 0..6 {
            if sigma[i] > cut && sigma[i] > 0.0 {
                rank += 1;
                let inv2 = 1.0 / (sigma[i] * sigma[i]);
                // J^+ += (sigma_i v_i) u_i^T / sigma_i^2
                for c in 0..6 {
                    let uc = u[(c, i)] * inv2;
                    for r in 0..n {
                        self.pinv[(r, c)] += self.rows[(i, r)] * uc;
                    }
                }
            }
        }
        self.singular_values = sigma;
        sort_descending(&mut self.singular_values);
        self.rank = rank;
        Ok(&self.pinv)
    }

    /// The last J^+ computed (dof x 6).
    pub fn matrix(&self) -> &MatrixXx6<f64> {
        &self.pinv
    }

    /// The rank of the last J (singular values kept).
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The 6 singular values of the last J, in descending order (about zero past n).
    pub fn singular_values(&self) -> &Vector6<f64> {
        &self.singular_values
    }

    /// `qdot = J^+ xdot` with the last J^+ computed.
    pub fn apply(&self, xdot: &Vector6<f64>, qdot: &mut [f64]) -> Result<(), RobotError> {
        check_len(self.pinv.nrows(), qdot.len())?;
        let n = qdot.len();
        DVectorViewMut::from_slice(qdot, n).gemv(1.0, &self.pinv, xdot, 0.0);
        Ok(())
    }
}

fn sort_descending(v: &mut Vector6<f64>) {
    let s = v.as_mut_slice();
    s.sort_unstable_by(|a, b| b.total_cmp(a));
}

/// A workspace for the inverse kinematic model of a robot with n joints: the pseudo-inverse
/// solution [1.38], the null-space terms [1.39]-[1.41] and damped least squares. Built once;
/// every method then runs without allocating.
#[derive(Debug, Clone)]
pub struct InverseKinematics {
    pinv: PseudoInverse,
}

impl InverseKinematics {
    /// A workspace for robots with `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self { pinv: PseudoInverse::new(dof) }
    }

    /// The pseudo-inverse workspace (J^+ of the last call, rank, threshold).
    pub fn pseudo_inverse(&self) -> &PseudoInverse {
        &self.pinv
    }

    /// Mutable access to the pseudo-inverse workspace (e.g. to set its threshold).
    pub fn pseudo_inverse_mut(&mut self) -> &mut PseudoInverse {
        &mut self.pinv
    }

    fn dof(&self) -> usize {
        self.pinv.pinv.nrows()
    }

    /// `qdot = J^+ xdot` [1.38]: the least-squares solution of minimum norm (exact when `xdot`
    /// lies in Im(J), zero when it lies in Im(J)^perp).
    pub fn solve(
        &mut self,
        j: &Matrix6xX<f64>,
        xdot: &Vector6<f64>,
        qdot: &mut [f64],
    ) -> Result<(), RobotError> {
        check_finite(xdot.iter(), "operational velocity")?;
        check_len(self.dof(), qdot.len())?;
        self.pinv.compute(j)?;
        self.pinv.apply(xdot, qdot)
    }

    /// `qdot = J^+ xdot + (I_n - J^+ J) z` [1.39], for any n-vector `z`. Computed as
    /// `z + J^+ (xdot - J z)`, without forming the n x n projector.
    pub fn solve_with_null_space(
        &mut self,
        j: &Matrix6xX<f64>,
        xdot: &Vector6<f64>,
        z: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), RobotError> {
        self.solve_projected(j, xdot, 1.0, z, qdot)
    }

    /// `qdot = J^+ xdot + alpha (I_n - J^+ J) grad(phi)` [1.40]/[1.41]: alpha < 0 makes the
    /// self-motion decrease phi, alpha > 0 increase it (e.g. `grad` from
    /// [`joint_limit_gradient`]).
    pub fn solve_with_gradient(
        &mut self,
        j: &Matrix6xX<f64>,
        xdot: &Vector6<f64>,
        alpha: f64,
        grad: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), RobotError> {
        self.solve_projected(j, xdot, alpha, grad, qdot)
    }

    fn solve_projected(
        &mut self,
        j: &Matrix6xX<f64>,
        xdot: &Vector6<f64>,
        alpha: f64,
        z: &[f64],
        qdot: &mut [f64],
    ) -> Result<(), RobotError> {
        let n = self.dof();
        check_len(n, z.len())?;
        check_len(n, qdot.len())?;
        check_finite(xdot.iter(), "operational velocity")?;
        check_finite(z, "secondary-task vector")?;
        if !alpha.is_finite() {
            return Err(RobotError::NonFinite { what: "gain alpha" });
        }
        self.pinv.compute(j)?;
        let z = DVectorView::from_slice(z, n);
        // [1.39]: J^+ xdot + (I - J^+ J) alpha z = alpha z + J^+ (xdot - J alpha z)
        let residual: Vector6<f64> = xdot - (j * z) * alpha;
        let mut out = DVectorViewMut::from_slice(qdot, n);
        out.copy_from(&z);
        out.gemv(1.0, &self.pinv.pinv, &residual, alpha);
        Ok(())
    }

    /// The null-space projector `I_n - J^+ J` of [1.39], written into `out` (n x n; resized if
    /// needed: the only call here that may allocate).
    pub fn null_space_projector(
        &mut self,
        j: &Matrix6xX<f64>,
        out: &mut DMatrix<f64>,
    ) -> Result<(), RobotError> {
        let n = self.dof();
        self.pinv.compute(j)?;
        if out.shape() != (n, n) {
            *out = DMatrix::zeros(n, n);
        }
        out.fill_with_identity();
        out.gemm(-1.0, &self.pinv.pinv, j, 1.0);
        Ok(())
    }

    /// Damped least squares, `qdot = J^T (J J^T + lambda^2 I)^-1 xdot` (6x6 Cholesky solve).
    ///
    /// Not in the book (the digest finds no "damped" anywhere in it): this is the standard
    /// singularity-robust inverse of the literature (Nakamura & Hanafusa 1986, Wampler 1986).
    /// It trades exactness (`J qdot != xdot` for lambda > 0) for bounded `qdot` near singularities.
    /// [`RobotError::Singular`] when lambda = 0 and `J J^T` is singular.
    pub fn solve_damped(
        &mut self,
        j: &Matrix6xX<f64>,
        xdot: &Vector6<f64>,
        lambda: f64,
        qdot: &mut [f64],
    ) -> Result<(), RobotError> {
        let n = self.dof();
        check_len(n, j.ncols())?;
        check_len(n, qdot.len())?;
        check_finite(j.iter(), "Jacobian")?;
        check_finite(xdot.iter(), "operational velocity")?;
        if !lambda.is_finite() {
            return Err(RobotError::NonFinite { what: "damping lambda" });
        }
        let a = j_jt(j) + Matrix6::identity() * (lambda * lambda);
        let y = solve_spd(a, xdot).ok_or_else(|| {
            RobotError::Singular(
                "J J^T + lambda^2 I is not positive definite: increase lambda".into(),
            )
        })?;
        DVectorViewMut::from_slice(qdot, n).gemv_tr(1.0, j, &y, 0.0);
        Ok(())
    }
}

/// Solves `a x = b` for a symmetric positive-definite 6x6 `a` (Cholesky); `None` if `a` is not
/// positive definite to working precision.
#[inline]
pub(crate) fn solve_spd(a: Matrix6<f64>, b: &Vector6<f64>) -> Option<Vector6<f64>> {
    let scale = a.diagonal().max();
    let chol = a.cholesky()?;
    let l = chol.l_dirty();
    // (written so that a NaN pivot also fails)
    if !(0..6).all(|i| l[(i, i)] * l[(i, i)] > 1e-14 * scale) {
        return None;
    }
    Some(chol.solve(b))
}

/// The joint-limit criterion `phi(q) = sum_j (q_j - q_mid,j)^2` over the joints with limits (the
/// distance from the middle of the ranges, an example criterion of [1.40]).
pub fn joint_limit_distance(robot: &Robot, q: &[f64]) -> Result<f64, RobotError> {
    robot.check_joints(q)?;
    Ok(robot
        .joints()
        .iter()
        .zip(q)
        .filter_map(|(j, &v)| j.limits.map(|l| (v - l.middle()).powi(2)))
        .sum())
}

/// The gradient [1.41] of [`joint_limit_distance`]: `grad_j = 2 (q_j - q_mid,j)` (0 for joints
/// without limits), written into `grad`.
pub fn joint_limit_gradient(robot: &Robot, q: &[f64], grad: &mut [f64]) -> Result<(), RobotError> {
    robot.check_joints(q)?;
    check_len(robot.dof(), grad.len())?;
    for ((j, &v), g) in robot.joints().iter().zip(q).zip(grad.iter_mut()) {
        *g = j.limits.map_or(0.0, |l| 2.0 * (v - l.middle()));
    }
    Ok(())
}
