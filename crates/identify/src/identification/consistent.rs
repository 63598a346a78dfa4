//! Physically consistent identification (Wensing, Kim & Slotine, RA-L 2017; Sousa & Cortesao,
//! IJRR 2014): the least-squares fit with every link's 4x4 pseudo-inertia constrained positive
//! semidefinite, solved as a semidefinite program by clarabel.
//!
//! Per link, in terms of Khalil's standard parameters about O_j in R_j (`I` the inertia tensor
//! [1.89], `h = MS_j`, `m = M_j`):
//! `J_pseudo = [[0.5 tr(I) I3 - I, h], [h^T, m]] = int [r; 1][r; 1]^T dm >= 0`,
//! which holds iff the link is a real mass distribution (positive mass, positive semi-definite
//! inertia about the centre of mass, and the triangle inequalities of its principal moments).
//!
//! Ordinary least squares works on the base parameters, which carry no such constraint: on
//! noisy or short data it returns base values that no physical robot has (negative masses or
//! moments, negative friction; [`base_feasibility`] measures how far, in standard deviations),
//! and a standard set lifted from them is not usable in a Newton-Euler model. The consistent fit
//! therefore works on the standard parameters (the regressor with all standard columns):
//!
//! * the objective `1/2 ||W chi - Y||^2` enters clarabel as its quadratic objective
//!   (`P = W^T W`, `q = -W^T Y`), in columns scaled to unit norm, scaled by `r / Y^T Y`, and
//!   shifted to the unconstrained optimum so that the solver's absolute tolerances are relative
//!   to the data;
//! * the constraints are one `PSDTriangleConeT(4)` per link (`J_pseudo - margin I4 >= 0`) and a
//!   non-negative cone for Ia, Fs and Fv;
//! * W^T W is singular (the standard parameters are not all identifiable), so a ridge on its
//!   null space only, `lambda ||N^T D^-1 (chi - chi_nominal)||^2`, with lambda relative to the
//!   weakest identifiable curvature (1e-2 with nominal values, 1e-8 without), keeps the program
//!   bounded and the individual parameters near the nominal ones; it trades no measurable misfit
//!   (on the Panda log the held-out RMS is the same to 3 decimals from 1e-8 to 1e-1);
//! * a second stage then moves in the null space of W only (the fit unchanged) to the standard
//!   parameters closest, relatively, to the nominal values under the same constraints.
//!
//! It is always feasible: chi with `J_pseudo = 2 margin I4` for every link and zero friction
//! satisfies every constraint; an iterate the solver cannot refine further is used when it
//! satisfies the constraints, and the status says so.

use kinesight_robot::LinkInertia;
#[cfg(feature = "sdp")]
use nalgebra::DMatrix;
use nalgebra::{DVector, Matrix3, Matrix4, Vector3};

use super::IdentificationError;
#[cfg(feature = "sdp")]
use super::data::IdentificationSystem;
#[cfg(feature = "sdp")]
use crate::base_parameters::BaseParameters;

/// The 4x4 pseudo-inertia of a link from its standard parameters about O_j:
/// `[[0.5 tr(I) I3 - I, MS], [MS^T, M]]` (the second moments `int r r^T dm` in the top-left).
pub fn pseudo_inertia(k: &LinkInertia) -> Matrix4<f64> {
    let i = k.inertia_tensor();
    let sigma = Matrix3::identity() * (0.5 * i.trace()) - i;
    let h: Vector3<f64> = k.first_moment();
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
    j.fixed_view_mut::<3, 1>(0, 3).copy_from(&h);
    j.fixed_view_mut::<1, 3>(3, 0).copy_from(&h.transpose());
    j[(3, 3)] = k.m;
    j
}

/// The smallest eigenvalue of the pseudo-inertia (positive for a physically consistent link
/// with a non-degenerate mass distribution).
pub fn min_pseudo_inertia_eigenvalue(k: &LinkInertia) -> f64 {
    pseudo_inertia(k).symmetric_eigenvalues().min()
}

/// Whether a link's parameters are physically consistent: positive mass and positive definite
/// pseudo-inertia.
pub fn is_physically_consistent(k: &LinkInertia) -> bool {
    k.m > 0.0 && min_pseudo_inertia_eigenvalue(k) > 0.0
}

/// The rows of `svec(J_pseudo)` (upper triangle, column-major, off-diagonals times sqrt 2, as
/// clarabel's `PSDTriangleConeT`) as linear functions of `[XX XY XZ YY YZ ZZ MX MY MZ M]`.
pub fn pseudo_inertia_svec_map() -> [[f64; 10]; 10] {
    let r2 = std::f64::consts::SQRT_2;
    let mut m = [[0.0; 10]; 10];
    // (0,0) = sigma_xx = (-XX + YY + ZZ)/2
    m[0][0] = -0.5;
    m[0][3] = 0.5;
    m[0][5] = 0.5;
    // (0,1) = sigma_xy = -XY
    m[1][1] = -r2;
    // (1,1) = sigma_yy = (XX - YY + ZZ)/2
    m[2][0] = 0.5;
    m[2][3] = -0.5;
    m[2][5] = 0.5;
    // (0,2) = -XZ
    m[3][2] = -r2;
    // (1,2) = -YZ
    m[4][4] = -r2;
    // (2,2) = (XX + YY - ZZ)/2
    m[5][0] = 0.5;
    m[5][3] = 0.5;
    m[5][5] = -0.5;
    // (0,3), (1,3), (2,3) = MX, MY, MZ
    m[6][6] = r2;
    m[7][7] = r2;
    m[8][8] = r2;
    // (3,3) = M
    m[9][9] = 1.0;
    m
}

/// Options of [`consistent_least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct ConsistentOptions {
    /// Weight of the ridge toward the nominal values on the null space of W, relative to the
    /// weakest identifiable curvature of the (scaled) least-squares objective. `None`: 1e-2 with
    /// nominal values (the data hardly distinguish the fits it trades, and the standard
    /// parameters stay plausible), 1e-8 without (a ridge toward zero is no prior; it only keeps
    /// the program bounded).
    pub regularisation: Option<f64>,
    /// Nominal standard parameters (in the system's layout); `None` is zero.
    pub nominal: Option<Vec<f64>>,
    /// Strictness: `J_pseudo - margin I4 >= 0` (kg m^2 and kg). Default 1e-8.
    pub margin: f64,
    /// Constrain Ia, Fs and Fv to be non-negative. Default true.
    pub nonnegative_drive: bool,
    /// Interior-point iteration limit. Default 200.
    pub max_iterations: u32,
    /// Print clarabel's iteration log.
    pub verbose: bool,
}

impl Default for ConsistentOptions {
    fn default() -> Self {
        Self {
            regularisation: None,
            nominal: None,
            margin: 1e-8,
            nonnegative_drive: true,
            max_iterations: 200,
            verbose: false,
        }
    }
}

/// The result of [`consistent_least_squares`].
#[derive(Debug, Clone, PartialEq)]
pub struct ConsistentEstimate {
    /// The standard parameters' names.
    pub names: Vec<String>,
    /// The identified standard parameters (layout order).
    pub values: DVector<f64>,
    /// The identified links (standard parameters about O_j).
    pub links: Vec<LinkInertia>,
    /// The smallest pseudo-inertia eigenvalue of each link (all >= margin).
    pub min_eigenvalues: Vec<f64>,
    /// ||Y - W chi||.
    pub residual_norm: f64,
    /// ||Y - W chi|| / ||Y||.
    pub relative_error: f64,
    /// The solver's status.
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Solver time (s).
    pub solve_time: f64,
}

#[cfg(feature = "sdp")]
mod solver {
    use super::*;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };

    /// A dense matrix as CSC (only the upper triangle when `upper`), dropping exact zeros.
    fn csc(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
        let (rows, cols) = m.shape();
        let mut colptr = Vec::with_capacity(cols + 1);
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        colptr.push(0);
        for j in 0..cols {
            let last = if upper { (j + 1).min(rows) } else { rows };
            for i in 0..last {
                let v = m[(i, j)];
                if v != 0.0 {
                    rowval.push(i);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(rows, cols, colptr, rowval, nzval)
    }

    pub(super) struct Problem {
        pub p: DMatrix<f64>,
        pub q: DVector<f64>,
        pub a: DMatrix<f64>,
        pub b: Vec<f64>,
        pub psd: usize,
        pub zero: usize,
        pub nonnegative: usize,
    }

    pub(super) fn run(
        problem: &Problem,
        max_iterations: u32,
        verbose: bool,
    ) -> Result<(Vec<f64>, SolverStatus, u32, f64), IdentificationError> {
        let p = csc(&problem.p, true);
        let a = csc(&problem.a, false);
        let mut cones = Vec::new();
        if problem.zero > 0 {
            cones.push(SupportedConeT::ZeroConeT(problem.zero));
        }
        for _ in 0..problem.psd {
            cones.push(SupportedConeT::PSDTriangleConeT(4));
        }
        if problem.nonnegative > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(problem.nonnegative));
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(verbose)
            .max_iter(max_iterations)
            .build()
            .map_err(|e| IdentificationError::Solver { status: format!("settings: {e}") })?;
        let mut solver =
            DefaultSolver::new(&p, problem.q.as_slice(), &a, &problem.b, &cones, settings)
                .map_err(|e| IdentificationError::Solver { status: format!("set-up: {e}") })?;
        solver.solve();
        let s = &solver.solution;
        Ok((s.x.clone(), s.status, s.iterations, s.solve_time))
    }

    /// Appends the PSD rows of every link (`-M x + s = -margin svec(I4)`, in scaled variables
    /// x = D z) and the non-negative rows of the drive parameters to A and b. Rows are ordered:
    /// equalities (already in `a`), PSD cones, non-negative cone.
    pub(super) fn add_constraints(
        a: &mut Vec<Vec<f64>>,
        b: &mut Vec<f64>,
        dof: usize,
        per_joint: usize,
        scale: &[f64],
        margin: f64,
        nonnegative: &[usize],
    ) -> usize {
        let map = pseudo_inertia_svec_map();
        let c = dof * per_joint;
        for j in 0..dof {
            for (row, coefficients) in map.iter().enumerate() {
                let mut r = vec![0.0; c];
                for (k, v) in coefficients.iter().enumerate() {
                    let col = j * per_joint + k;
                    r[col] = -v * scale[col];
                }
                a.push(r);
                // Diagonal entries of svec (positions 0, 2, 5, 9) carry the margin.
                b.push(if matches!(row, 0 | 2 | 5 | 9) { -margin } else { 0.0 });
            }
        }
        for &k in nonnegative {
            let mut r = vec![0.0; c];
            r[k] = -scale[k];
            a.push(r);
            b.push(0.0);
        }
        nonnegative.len()
    }

    pub(super) fn dense(rows: &[Vec<f64>], cols: usize) -> DMatrix<f64> {
        DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j])
    }

    pub(super) fn status_text(s: SolverStatus) -> String {
        format!("{s:?}")
    }

    pub(super) fn solved(s: SolverStatus) -> bool {
        matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved)
    }
}

/// The indices of the drive parameters constrained non-negative: Ia, Fs and Fv of each joint.
#[cfg(feature = "sdp")]
fn drive_indices(layout: kinesight_robot::dynamics::RegressorLayout, dof: usize) -> Vec<usize> {
    let p = layout.per_joint();
    let mut out = Vec::new();
    for j in 0..dof {
        let mut k = j * p + 10;
        if layout.rotor_inertia {
            out.push(k);
            k += 1;
        }
        if layout.friction {
            out.push(k);
            out.push(k + 1);
        }
    }
    out
}

/// Whether standard parameters satisfy the constraints of the consistent fit: every
/// pseudo-inertia's smallest eigenvalue above `margin`, and Ia, Fs, Fv non-negative (to 1e-12
/// of their scale).
#[cfg(feature = "sdp")]
fn acceptable(
    values: &DVector<f64>,
    layout: kinesight_robot::dynamics::RegressorLayout,
    dof: usize,
    margin: f64,
) -> bool {
    let p = layout.per_joint();
    if values.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let links_ok = (0..dof).all(|j| {
        let k = LinkInertia::from_array(&std::array::from_fn(|e| values[j * p + e]));
        min_pseudo_inertia_eigenvalue(&k) > margin
    });
    let scale = values.amax().max(1.0);
    links_ok && drive_indices(layout, dof).iter().all(|&i| values[i] >= -1e-12 * scale)
}

/// Physically consistent least squares on a system with all standard columns
/// ([`super::data::Columns::Standard`]), see the module documentation.
#[cfg(feature = "sdp")]
pub fn consistent_least_squares(
    system: &IdentificationSystem,
    options: &ConsistentOptions,
) -> Result<ConsistentEstimate, IdentificationError> {
    let layout = system.layout;
    let (n, p) = (system.dof, layout.per_joint());
    let c = n * p;
    if system.columns.len() != c || system.columns.iter().enumerate().any(|(i, &k)| i != k) {
        return Err(IdentificationError::Option {
            name: "system",
            problem: "the consistent fit needs all standard columns (Columns::Standard)".into(),
        });
    }
    if system.rows() <= c {
        return Err(IdentificationError::TooFewEquations { rows: system.rows(), parameters: c });
    }
    let epsilon =
        options.regularisation.unwrap_or(if options.nominal.is_some() { 1e-2 } else { 1e-8 });
    if !(epsilon.is_finite() && epsilon > 0.0) {
        return Err(IdentificationError::Option {
            name: "regularisation",
            problem: format!("{epsilon} must be positive (W^T W is singular)"),
        });
    }
    if !(options.margin.is_finite() && options.margin >= 0.0) {
        return Err(IdentificationError::Option {
            name: "margin",
            problem: format!("{} must be non-negative", options.margin),
        });
    }
    let nominal = match &options.nominal {
        Some(v) if v.len() != c => {
            return Err(IdentificationError::Length {
                what: "the nominal parameters".into(),
                expected: c,
                got: v.len(),
            });
        }
        Some(v) if v.iter().any(|x| !x.is_finite()) => {
            return Err(IdentificationError::NonFinite { what: "the nominal parameters".into() });
        }
        Some(v) => DVector::from_column_slice(v),
        None => DVector::zeros(c),
    };
    if system.w.iter().chain(system.y.iter()).any(|v| !v.is_finite()) {
        return Err(IdentificationError::NonFinite { what: "the system W, Y".into() });
    }
    let (g, wy) = super::least_squares::weighted_gram(&system.w, &system.y, None);
    let yy = system.y.norm_squared();
    // Scaling x = D z with unit-norm columns; columns without effect (norm below 1e-10 of the
    // largest: structural zeros up to rounding) keep their physical units.
    let max_diag = (0..c).map(|i| g[(i, i)]).fold(0.0, f64::max);
    let scale: Vec<f64> = (0..c)
        .map(|i| if g[(i, i)] > 1e-20 * max_diag { 1.0 / g[(i, i)].sqrt() } else { 1.0 })
        .collect();
    let pz = DMatrix::from_fn(c, c, |i, j| g[(i, j)] * scale[i] * scale[j]);
    let rhs = DVector::from_fn(c, |i, _| wy[i] * scale[i]);
    // The objective is scaled by kappa = r / Y^T Y (the mean squared torque), so the solver's
    // absolute tolerances (1e-8) are relative to the data whatever its units and length.
    let kappa = system.rows() as f64 / yy.max(f64::MIN_POSITIVE);
    // The ridge acts on the null space of W only (the standard parameters' structural
    // dependencies: eigenvalues of the scaled W^T W below 1e-12 of the largest), with a weight
    // `regularisation` times the data's weakest identifiable curvature, so the identifiable
    // combinations are not biased beyond that relative order.
    let eigen = pz.clone().symmetric_eigen();
    let top = eigen.eigenvalues.max().max(f64::MIN_POSITIVE);
    let weakest =
        eigen.eigenvalues.iter().filter(|&&ev| ev > 1e-12 * top).fold(top, |a, &b| a.min(b));
    let lambda = epsilon * kappa * weakest;
    let z_nominal = DVector::from_fn(c, |i, _| nominal[i] / scale[i]);
    let null: Vec<bool> = eigen.eigenvalues.iter().map(|&ev| ev <= 1e-12 * top).collect();
    let v = &eigen.eigenvectors;
    // P = V diag(d) V^T with d = kappa ev (+ lambda on the null space).
    let d: Vec<f64> = eigen
        .eigenvalues
        .iter()
        .zip(&null)
        .map(|(&ev, &is_null)| if is_null { lambda + kappa * ev.max(0.0) } else { kappa * ev })
        .collect();
    let p_total = v * DMatrix::from_diagonal(&DVector::from_column_slice(&d)) * v.transpose();
    // The program is solved for delta = z - z_star, the unconstrained optimum of the scaled
    // objective, so its objective 1/2 delta^T P delta is zero when z_star is feasible.
    let mut projected = v.transpose() * &rhs * kappa;
    let nominal_part = v.transpose() * &z_nominal;
    for k in 0..c {
        if null[k] {
            projected[k] += lambda * nominal_part[k];
        }
        projected[k] /= d[k];
    }
    let z_star = v * projected;
    let p_total = (&p_total + p_total.transpose()) * 0.5;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let nonneg = if options.nonnegative_drive { drive_indices(layout, n) } else { Vec::new() };
    let count = solver::add_constraints(&mut a, &mut b, n, p, &scale, options.margin, &nonneg);
    let a = solver::dense(&a, c);
    let shifted_b: Vec<f64> = (DVector::from_vec(b) - &a * &z_star).iter().cloned().collect();
    let problem = solver::Problem {
        p: p_total.clone(),
        q: DVector::zeros(c),
        a,
        b: shifted_b,
        psd: n,
        zero: 0,
        nonnegative: count,
    };
    let (delta, status, iterations, solve_time) =
        solver::run(&problem, options.max_iterations, options.verbose)?;
    let z1 = DVector::from_fn(c, |i, _| z_star[i] + delta[i]);
    let mut values = DVector::from_fn(c, |i, _| z1[i] * scale[i]);
    // An iterate the solver could not refine further is still used when it satisfies every
    // constraint (interior-point iterates are strictly feasible); the status says so.
    let mut status_text = if solver::solved(status) {
        solver::status_text(status)
    } else if acceptable(&values, layout, n, 0.0) {
        format!("{} (reduced accuracy, feasible iterate)", solver::status_text(status))
    } else {
        return Err(IdentificationError::Solver { status: solver::status_text(status) });
    };
    // Second stage: with the fit fixed (moves in the null space of W only, z = z1 + N nu),
    // the standard parameters closest to the nominal ones, in relative terms:
    // min 1/2 sum_i ((x_i - x_nom,i) / s_i)^2 with s_i = |x_nom,i| + a floor per kind of
    // parameter (0.01 kg, 1e-3 kg m, 1e-4 kg m^2, 1e-3 for the drive parameters), under the same
    // constraints. nu = 0 is feasible, so a point always exists; if the solver still fails, the
    // first stage's solution stands.
    let null_columns: Vec<usize> = (0..c).filter(|&k| null[k]).collect();
    if !null_columns.is_empty() {
        let basis = v.select_columns(&null_columns);
        let m = null_columns.len();
        let floor = |i: usize| match i % p {
            0..=5 => 1e-4,
            6..=8 => 1e-3,
            9 => 1e-2,
            _ => 1e-3,
        };
        let weight: Vec<f64> = (0..c).map(|i| 1.0 / (nominal[i].abs() + floor(i))).collect();
        // x = D (z1 + N nu): the weighted deviation is B nu - t.
        let bmat = DMatrix::from_fn(c, m, |i, k| weight[i] * scale[i] * basis[(i, k)]);
        let t = DVector::from_fn(c, |i, _| weight[i] * (nominal[i] - z1[i] * scale[i]));
        let b1 = DVector::from_column_slice(&problem.b) - &problem.a * &(&z1 - &z_star);
        let projection = solver::Problem {
            p: bmat.transpose() * &bmat,
            q: -(bmat.transpose() * &t),
            a: &problem.a * &basis,
            b: b1.iter().cloned().collect(),
            psd: n,
            zero: 0,
            nonnegative: count,
        };
        match solver::run(&projection, options.max_iterations, options.verbose) {
            Ok((nu, s2, _, _)) if solver::solved(s2) => {
                let z2 = &z1 + &basis * DVector::from_vec(nu);
                let candidate = DVector::from_fn(c, |i, _| z2[i] * scale[i]);
                if acceptable(&candidate, layout, n, 0.0) {
                    values = candidate;
                    status_text.push_str("; nominal projection ");
                    status_text.push_str(&solver::status_text(s2));
                } else {
                    status_text.push_str("; nominal projection infeasible, first stage kept");
                }
            }
            Ok((_, s2, _, _)) => {
                status_text.push_str(&format!(
                    "; nominal projection {}, first stage kept",
                    solver::status_text(s2)
                ));
            }
            Err(e) => status_text.push_str(&format!("; nominal projection failed ({e})")),
        }
    }
    let links: Vec<LinkInertia> = (0..n)
        .map(|j| {
            let k: [f64; 10] = std::array::from_fn(|e| values[j * p + e]);
            LinkInertia::from_array(&k)
        })
        .collect();
    let min_eigenvalues = links.iter().map(min_pseudo_inertia_eigenvalue).collect();
    let residual_norm = (&system.y - &system.w * &values).norm();
    Ok(ConsistentEstimate {
        names: system.names.clone(),
        values,
        links,
        min_eigenvalues,
        residual_norm,
        relative_error: if yy > 0.0 { residual_norm / yy.sqrt() } else { residual_norm },
        status: status_text,
        iterations,
        solve_time,
    })
}

/// The result of [`base_feasibility`].
#[cfg(feature = "sdp")]
#[derive(Debug, Clone, PartialEq)]
pub struct Feasibility {
    /// Whether some physically consistent standard parameter set (PSD pseudo-inertias,
    /// non-negative Ia, Fs, Fv) has these base parameters: `distance <= 1e-2` (the solver's
    /// accuracy on the distance is about 1e-4).
    pub feasible: bool,
    /// The weighted distance `||(theta_nearest - theta) / w||` from the given base parameters
    /// to the nearest physically realisable ones (in standard deviations when the weights are
    /// the estimate's standard deviations).
    pub distance: f64,
    /// The nearest realisable base parameters.
    pub nearest: DVector<f64>,
    /// A physically consistent standard parameter set with those base parameters.
    pub standard: DVector<f64>,
    /// The solver's status.
    pub status: String,
}

/// The distance of base parameter values to the physically realisable ones (Sousa & Cortesao's
/// question): `min ||(K chi - theta) / w||` subject to `J_pseudo(chi_j) >= 0` for every link
/// and `Ia, Fs, Fv >= 0`, K the grouping matrix of `base`. `weights` default to
/// `|theta_i| + 1e-3 max |theta|` (a relative distance); pass an estimate's standard deviations
/// to measure it in sigmas. Always feasible, so the answer is a distance, never a solver
/// failure on an infeasible program: ordinary least squares on noisy or short data returns
/// values at a positive distance.
#[cfg(feature = "sdp")]
pub fn base_feasibility(
    base: &BaseParameters,
    theta: &DVector<f64>,
    weights: Option<&DVector<f64>>,
) -> Result<Feasibility, IdentificationError> {
    let b_count = base.count();
    if theta.len() != b_count {
        return Err(IdentificationError::Length {
            what: "the base parameter values".into(),
            expected: b_count,
            got: theta.len(),
        });
    }
    if theta.iter().any(|v| !v.is_finite()) {
        return Err(IdentificationError::NonFinite { what: "the base parameter values".into() });
    }
    let w = match weights {
        Some(w) if w.len() != b_count => {
            return Err(IdentificationError::Length {
                what: "the weights".into(),
                expected: b_count,
                got: w.len(),
            });
        }
        Some(w) if w.iter().any(|v| !(v.is_finite() && *v > 0.0)) => {
            return Err(IdentificationError::Option {
                name: "weights",
                problem: "must be positive and finite".into(),
            });
        }
        Some(w) => w.clone(),
        None => {
            let top = theta.amax().max(f64::MIN_POSITIVE);
            theta.map(|v| v.abs() + 1e-3 * top)
        }
    };
    // Distances below 1e-6 of the values are rounding: floor the weights there.
    let top = theta.amax().max(f64::MIN_POSITIVE);
    let w = DVector::from_fn(b_count, |i, _| w[i].max(1e-6 * (theta[i].abs() + 1e-3 * top)));
    let (n, p) = (base.dof, base.layout.per_joint());
    let c = n * p;
    let k = base.grouping_matrix();
    // Weighted map and target: ||Kw chi - t||, Kw = W^-1 K, t = W^-1 theta.
    let kw = DMatrix::from_fn(b_count, c, |i, j| k[(i, j)] / w[i]);
    let t = DVector::from_fn(b_count, |i, _| theta[i] / w[i]);
    // chi0 = Kw^+ t fits exactly; solve for delta = chi - chi0. The ridge on the null space of K
    // (1e-8 of the weakest curvature of the distance) keeps the program bounded without
    // changing the distance.
    let svd = kw.clone().svd(true, true);
    let Ok(chi0) = svd.solve(&t, 1e-12) else {
        return Err(IdentificationError::Solver { status: "pseudo-inverse of K".into() });
    };
    let Some(v_t) = svd.v_t.as_ref() else {
        return Err(IdentificationError::Solver { status: "SVD of K".into() });
    };
    let smax = svd.singular_values.max();
    let weakest =
        svd.singular_values.iter().filter(|&&s| s > 1e-12 * smax).fold(smax, |a, &b| a.min(b));
    let ridge_weight = 1e-8 * weakest * weakest;
    let mut ridge = DMatrix::identity(c, c) * ridge_weight;
    for (r, s) in svd.singular_values.iter().enumerate() {
        if *s > 1e-12 * smax {
            let v = v_t.row(r).transpose();
            ridge -= &v * v.transpose() * ridge_weight;
        }
    }
    let mut a: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let nonneg = drive_indices(base.layout, n);
    let scale = vec![1.0; c];
    let count = solver::add_constraints(&mut a, &mut b, n, p, &scale, 0.0, &nonneg);
    let a = solver::dense(&a, c);
    let shifted_b: Vec<f64> = (DVector::from_vec(b) - &a * &chi0).iter().cloned().collect();
    // The objective is half the squared distance (in units of the weights), so the solver's
    // absolute tolerance 1e-8 is a distance accuracy of about 1e-4.
    let problem = solver::Problem {
        p: kw.transpose() * &kw + ridge,
        q: DVector::zeros(c),
        a,
        b: shifted_b,
        psd: n,
        zero: 0,
        nonnegative: count,
    };
    let (delta, status, _, _) = solver::run(&problem, 200, false)?;
    let candidate = &chi0 + DVector::from_column_slice(&delta);
    if !solver::solved(status) && !acceptable(&candidate, base.layout, n, 0.0) {
        return Err(IdentificationError::Solver { status: solver::status_text(status) });
    }
    let standard = candidate;
    let nearest = &k * &standard;
    let distance = (&kw * &standard - &t).norm();
    Ok(Feasibility {
        feasible: distance <= 1e-2,
        distance,
        nearest,
        standard,
        status: solver::status_text(status),
    })
}

/// The links of a standard parameter vector in a layout (the first ten entries of each joint).
pub fn links_of(
    values: &[f64],
    layout: kinesight_robot::dynamics::RegressorLayout,
) -> Result<Vec<LinkInertia>, IdentificationError> {
    let p = layout.per_joint();
    if !values.len().is_multiple_of(p) {
        return Err(IdentificationError::Length {
            what: "the standard parameter vector".into(),
            expected: values.len().div_ceil(p) * p,
            got: values.len(),
        });
    }
    Ok(values.chunks(p).map(|c| LinkInertia::from_array(&std::array::from_fn(|e| c[e]))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inertia_of_a_point_mass() {
        // A point mass m at r: J_pseudo = m [r; 1][r; 1]^T (rank one, PSD, not PD).
        let m = 2.0;
        let r = Vector3::new(0.1, -0.2, 0.3);
        let k = LinkInertia::from_mass_com(m, r, Matrix3::zeros());
        let j = pseudo_inertia(&k);
        let v = nalgebra::Vector4::new(r.x, r.y, r.z, 1.0);
        assert!((j - v * v.transpose() * m).abs().max() < 1e-12);
        assert!(min_pseudo_inertia_eigenvalue(&k).abs() < 1e-12);
        // A solid box is consistent; a negative mass is not.
        let boxed = LinkInertia::from_mass_com(
            1.0,
            r,
            Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.25)),
        );
        assert!(is_physically_consistent(&boxed));
        let negative = LinkInertia { m: -1.0, ..boxed };
        assert!(!is_physically_consistent(&negative));
        // Triangle inequality violated: Ixx > Iyy + Izz.
        let bad = LinkInertia::from_mass_com(
            1.0,
            r,
            Matrix3::from_diagonal(&Vector3::new(0.5, 0.2, 0.25)),
        );
        assert!(!is_physically_consistent(&bad));
    }

    #[test]
    fn svec_map_matches_the_matrix() {
        let k = LinkInertia::from_array(&[0.3, 0.01, -0.02, 0.25, 0.03, 0.2, 0.1, -0.2, 0.05, 2.0]);
        let j = pseudo_inertia(&k);
        let map = pseudo_inertia_svec_map();
        let x = k.to_array();
        let r2 = std::f64::consts::SQRT_2;
        let expected = [
            j[(0, 0)],
            r2 * j[(0, 1)],
            j[(1, 1)],
            r2 * j[(0, 2)],
            r2 * j[(1, 2)],
            j[(2, 2)],
            r2 * j[(0, 3)],
            r2 * j[(1, 3)],
            r2 * j[(2, 3)],
            j[(3, 3)],
        ];
        for (row, e) in map.iter().zip(expected) {
            let v: f64 = row.iter().zip(&x).map(|(a, b)| a * b).sum();
            assert!((v - e).abs() < 1e-12);
        }
    }
}
