//! Base (minimal) inertial parameters (Dombre & Khalil, section 1.5.3 and 1.6.2.2).
//!
//! The inverse dynamic model is linear in the standard parameters chi ([1.154]/[1.155]: per joint
//! `[XX XY XZ YY YZ ZZ MX MY MZ M]`, then Ia, Fs, Fv and an optional offset, in the order of
//! [`RegressorLayout`]); some have no effect and others only act in fixed linear combinations.
//! The base parameters are the identifiable combinations: `W_all chi = W_base theta_base`.
//!
//! * [`numeric_base_parameters`]: the numeric method (section 1.6.2.2, "numeric QR"): the
//!   regressor is stacked at random states (seeded), columns are selected in priority order by
//!   their distance to the span of the columns already kept (incremental Gram-Schmidt with
//!   re-orthogonalisation; plain Householder QR misreports |R_ii| after dependent columns, pitfall
//!   P6), the rank is cross-checked with the singular values, and the grouping matrix `beta` with
//!   `W_dropped = W_kept beta` is computed by least squares, so that
//!   `W_all = W_base [I beta]` and `theta_base = chi_kept + beta chi_dropped`.
//! * [`closed_form_grouping`]: the symbolic method: Theorem 1.1 (revolute joints, [1.149]) and
//!   Theorem 1.2 (prismatic joints, [1.152]/[1.153]) applied for j = n down to 1 on the already
//!   grouped values, the Ia groupings of Example 1.8, and the elimination rules 1-7 of section
//!   1.6.2.2 (no-effect parameters of the first links), giving the grouped values (`ZZR1`,
//!   `XXR2`, ...). Where the book's rules are incomplete (prismatic joints between r1 and r2, the
//!   Ia groupings of a Cartesian robot, pitfall P7) the result says so; the numeric method is the
//!   ground truth.

use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{JointType, Robot};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::identification::IdentificationError;

/// Options of [`numeric_base_parameters`].
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameterOptions {
    /// Which columns the regressor has per joint (default: 10 inertial, Ia, Fs, Fv).
    pub layout: RegressorLayout,
    /// Number of random states stacked (each gives n rows). Default 40.
    pub samples: usize,
    /// Seed of the random states.
    pub seed: u64,
    /// Joint velocities are drawn in [-velocity, velocity] (rad/s or m/s). Default 2.
    pub velocity: f64,
    /// Joint accelerations are drawn in [-acceleration, acceleration]. Default 5.
    pub acceleration: f64,
    /// Relative tolerance: a column is kept iff its distance to the span of the kept columns,
    /// relative to its own norm, exceeds it. Default 1e-8.
    pub tolerance: f64,
    /// Priority order of the columns (preferred parameters first); `None` is the natural order.
    pub order: Option<Vec<usize>>,
}

impl Default for BaseParameterOptions {
    fn default() -> Self {
        Self {
            layout: RegressorLayout::default(),
            samples: 40,
            seed: 0x0ba5e,
            velocity: 2.0,
            acceleration: 5.0,
            tolerance: 1e-8,
            order: None,
        }
    }
}

/// The result of [`independent_columns`].
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnSelection {
    /// The columns kept (independent of the columns examined before them), in examination order.
    pub kept: Vec<usize>,
    /// The columns dropped (zero, or dependent on the columns kept before them).
    pub dropped: Vec<usize>,
    /// Per column (by index): its distance to the span of the kept columns examined before it,
    /// relative to its norm (1 for a column orthogonal to them, 0 for a zero column).
    pub distances: Vec<f64>,
    /// The relative tolerance used.
    pub tolerance: f64,
    /// The rank of the column-normalised matrix from its singular values (those above
    /// `tolerance * sigma_max`).
    pub svd_rank: usize,
    /// The singular values of the column-normalised matrix (zero columns left out), largest
    /// first.
    pub singular_values: Vec<f64>,
}

impl ColumnSelection {
    /// Whether the greedy rank equals the SVD rank (pitfall P6 cross-check).
    pub fn consistent(&self) -> bool {
        self.kept.len() == self.svd_rank
    }
}

/// Order-respecting selection of the independent columns of `w` (section 1.6.2.2, pitfall P6).
///
/// Columns whose norm is below `rows * cols * eps * max_norm` are zero (no effect). The others
/// are normalised; column i is kept iff its distance to the span of the columns kept before it
/// exceeds `tolerance` (classical Gram-Schmidt applied twice, "twice is enough"). `order` lists
/// the columns in priority order (`None`: left to right).
pub fn independent_columns(
    w: &DMatrix<f64>,
    order: Option<&[usize]>,
    tolerance: f64,
) -> Result<ColumnSelection, IdentificationError> {
    let (rows, cols) = w.shape();
    if rows == 0 || cols == 0 || rows < cols {
        return Err(IdentificationError::TooFewEquations { rows, parameters: cols });
    }
    if w.iter().any(|v| !v.is_finite()) {
        return Err(IdentificationError::NonFinite { what: "the regressor".into() });
    }
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(IdentificationError::Option {
            name: "tolerance",
            problem: format!("{tolerance} is not in (0, 1)"),
        });
    }
    let natural: Vec<usize> = (0..cols).collect();
    let order = order.unwrap_or(&natural);
    check_order(order, cols)?;
    let norms: Vec<f64> = (0..cols).map(|i| w.column(i).norm()).collect();
    let max_norm = norms.iter().cloned().fold(0.0, f64::max);
    let zero = rows as f64 * cols as f64 * f64::EPSILON * max_norm;
    let mut basis: Vec<DVector<f64>> = Vec::with_capacity(cols);
    let mut distances = vec![0.0; cols];
    let (mut kept, mut dropped) = (Vec::new(), Vec::new());
    for &i in order {
        if norms[i] <= zero {
            dropped.push(i);
            continue;
        }
        let mut v = w.column(i) / norms[i];
        for _ in 0..2 {
            for b in &basis {
                let c = b.dot(&v);
                v.axpy(-c, b, 1.0);
            }
        }
        let d = v.norm();
        distances[i] = d;
        if d > tolerance && basis.len() < rows {
            basis.push(v / d);
            kept.push(i);
        } else {
            dropped.push(i);
        }
    }
    let nonzero: Vec<usize> = (0..cols).filter(|&i| norms[i] > zero).collect();
    let mut normalised = DMatrix::zeros(rows, nonzero.len());
    for (k, &i) in nonzero.iter().enumerate() {
        normalised.set_column(k, &(w.column(i) / norms[i]));
    }
    let mut singular_values: Vec<f64> = if nonzero.is_empty() {
        Vec::new()
    } else {
        normalised.svd(false, false).singular_values.iter().cloned().collect()
    };
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let smax = singular_values.first().copied().unwrap_or(0.0);
    let svd_rank = singular_values.iter().filter(|&&s| s > tolerance * smax).count();
    Ok(ColumnSelection { kept, dropped, distances, tolerance, svd_rank, singular_values })
}

fn check_order(order: &[usize], cols: usize) -> Result<(), IdentificationError> {
    let mut seen = vec![false; cols];
    for &i in order {
        if i >= cols || seen[i] {
            return Err(IdentificationError::Option {
                name: "order",
                problem: format!("column {i} is out of range (0..{cols}) or repeated"),
            });
        }
        seen[i] = true;
    }
    if order.len() != cols {
        return Err(IdentificationError::Length {
            what: "the column order".into(),
            expected: cols,
            got: order.len(),
        });
    }
    Ok(())
}

/// The base parameters of a robot in one regressor layout: which standard columns are kept and
/// how the dropped ones group into them.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    /// The regressor layout of the standard parameters.
    pub layout: RegressorLayout,
    /// Number of joints.
    pub dof: usize,
    /// Names of all standard parameters, in layout order (`XX1`, ..., `Fv6`).
    pub names: Vec<String>,
    /// Indices (into the standard parameters) of the kept columns, in increasing order.
    pub kept: Vec<usize>,
    /// Indices of the dropped columns, in increasing order.
    pub dropped: Vec<usize>,
    /// The grouping matrix (kept x dropped): `W_dropped = W_kept beta`, hence
    /// `theta_base = chi_kept + beta chi_dropped`.
    pub beta: DMatrix<f64>,
    /// The column selection this came from.
    pub selection: ColumnSelection,
}

impl BaseParameters {
    /// Number of base parameters b.
    pub fn count(&self) -> usize {
        self.kept.len()
    }

    /// Number of standard parameters c.
    pub fn standard_count(&self) -> usize {
        self.names.len()
    }

    /// Whether the greedy rank agrees with the SVD rank.
    pub fn consistent(&self) -> bool {
        self.selection.consistent()
    }

    /// Whether base parameter `k` (an index into [`BaseParameters::kept`]) groups other
    /// parameters.
    pub fn is_grouped(&self, k: usize) -> bool {
        self.beta.row(k).iter().any(|&v| v != 0.0)
    }

    /// The base parameters' names: the kept standard names, with `R` before the joint number
    /// when the parameter is a grouping (`ZZR1`, `XXR2`, as in Example 1.8).
    pub fn base_names(&self) -> Vec<String> {
        self.kept
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let name = &self.names[i];
                if self.is_grouped(k) { grouped_name(name) } else { name.clone() }
            })
            .collect()
    }

    /// The names of the kept standard parameters (without the `R` of a grouping).
    pub fn kept_names(&self) -> Vec<String> {
        self.kept.iter().map(|&i| self.names[i].clone()).collect()
    }

    /// The joint (0-based) whose link or drive base parameter `k` belongs to.
    pub fn joint_of(&self, k: usize) -> usize {
        self.kept[k] / self.layout.per_joint()
    }

    /// The base parameter values of a standard parameter vector: `chi_kept + beta chi_dropped`.
    pub fn base_values(&self, chi: &[f64]) -> Result<DVector<f64>, IdentificationError> {
        if chi.len() != self.names.len() {
            return Err(IdentificationError::Length {
                what: "the standard parameter vector".into(),
                expected: self.names.len(),
                got: chi.len(),
            });
        }
        let dropped =
            DVector::from_iterator(self.dropped.len(), self.dropped.iter().map(|&i| chi[i]));
        let kept = DVector::from_iterator(self.kept.len(), self.kept.iter().map(|&i| chi[i]));
        Ok(kept + &self.beta * dropped)
    }

    /// The base parameter values of a robot's own standard parameters.
    pub fn base_values_of(&self, robot: &Robot) -> Result<DVector<f64>, IdentificationError> {
        self.base_values(&self.layout.parameters(robot))
    }

    /// The grouping matrix K (b x c) with `theta_base = K chi`.
    pub fn grouping_matrix(&self) -> DMatrix<f64> {
        let mut k = DMatrix::zeros(self.kept.len(), self.names.len());
        for (r, &i) in self.kept.iter().enumerate() {
            k[(r, i)] = 1.0;
        }
        for (c, &i) in self.dropped.iter().enumerate() {
            for r in 0..self.kept.len() {
                k[(r, i)] = self.beta[(r, c)];
            }
        }
        k
    }

    /// The kept columns of a regressor with all standard columns (any number of rows).
    pub fn select_columns(
        &self,
        w_all: &DMatrix<f64>,
    ) -> Result<DMatrix<f64>, IdentificationError> {
        if w_all.ncols() != self.names.len() {
            return Err(IdentificationError::Length {
                what: "the regressor's columns".into(),
                expected: self.names.len(),
                got: w_all.ncols(),
            });
        }
        Ok(w_all.select_columns(&self.kept))
    }

    /// The grouping relations as text, one per grouped base parameter:
    /// `ZZR1 = ZZ1 + 1 Ia1 + 1 YY2 + 0.2025 M3 + ...`.
    pub fn relations(&self) -> Vec<String> {
        let names = self.base_names();
        let mut out = Vec::new();
        for (k, &i) in self.kept.iter().enumerate() {
            if !self.is_grouped(k) {
                continue;
            }
            let mut s = format!("{} = {}", names[k], self.names[i]);
            for (c, &d) in self.dropped.iter().enumerate() {
                let b = self.beta[(k, c)];
                if b != 0.0 {
                    let sign = if b < 0.0 { '-' } else { '+' };
                    s.push_str(&format!(
                        " {sign} {} {}",
                        format_coefficient(b.abs()),
                        self.names[d]
                    ));
                }
            }
            out.push(s);
        }
        out
    }
}

fn format_coefficient(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// `ZZ1` -> `ZZR1`: an `R` before the trailing joint number.
fn grouped_name(name: &str) -> String {
    let digits = name.chars().rev().take_while(|c| c.is_ascii_digit()).count();
    let (stem, number) = name.split_at(name.len() - digits);
    format!("{stem}R{number}")
}

/// Random states for identifiability: q within the joint limits (else [-pi, pi] for revolute and
/// [-0.5, 0.5] m for prismatic joints), qd and qdd uniform within the given bounds.
pub fn random_states(
    robot: &Robot,
    samples: usize,
    velocity: f64,
    acceleration: f64,
    seed: u64,
) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (v, a) = (velocity.abs().max(f64::MIN_POSITIVE), acceleration.abs().max(f64::MIN_POSITIVE));
    (0..samples)
        .map(|_| {
            let q = robot
                .joints()
                .iter()
                .map(|j| {
                    let (lo, hi) = match (j.limits, j.joint_type) {
                        (Some(l), _) if l.upper > l.lower => (l.lower, l.upper),
                        (_, JointType::Revolute) => (-std::f64::consts::PI, std::f64::consts::PI),
                        (_, JointType::Prismatic) => (-0.5, 0.5),
                    };
                    rng.random_range(lo..hi)
                })
                .collect();
            let qd = (0..robot.dof()).map(|_| rng.random_range(-v..v)).collect();
            let qdd = (0..robot.dof()).map(|_| rng.random_range(-a..a)).collect();
            (q, qd, qdd)
        })
        .collect()
}

/// The regressor with all standard columns stacked at the given states (n rows per state).
pub fn stacked_regressor(
    robot: &Robot,
    layout: RegressorLayout,
    states: &[(Vec<f64>, Vec<f64>, Vec<f64>)],
) -> Result<DMatrix<f64>, IdentificationError> {
    let n = robot.dof();
    let mut data = robot.dynamics_data();
    let mut w = robot.regressor_matrix(layout);
    let mut stacked = DMatrix::zeros(states.len() * n, w.ncols());
    for (s, (q, qd, qdd)) in states.iter().enumerate() {
        robot.regressor(q, qd, qdd, layout, &mut data, &mut w)?;
        stacked.rows_mut(s * n, n).copy_from(&w);
    }
    Ok(stacked)
}

/// The numeric base parameters of `robot` (section 1.6.2.2 with pitfall P6).
///
/// The regressor is stacked at `options.samples` random states; the kept columns are the
/// independent ones in priority order ([`independent_columns`]); `beta` solves
/// `W_kept beta = W_dropped` by least squares (QR of the column-normalised W_kept), and entries
/// below 1e-9 of the columns' scale ratio are rounding and set to zero.
pub fn numeric_base_parameters(
    robot: &Robot,
    options: &BaseParameterOptions,
) -> Result<BaseParameters, IdentificationError> {
    let n = robot.dof();
    if n == 0 {
        return Err(IdentificationError::NoJoints);
    }
    let layout = options.layout;
    let c = n * layout.per_joint();
    if options.samples * n < c {
        return Err(IdentificationError::Option {
            name: "samples",
            problem: format!(
                "{} states give {} rows for {c} parameters: take at least {}",
                options.samples,
                options.samples * n,
                c.div_ceil(n)
            ),
        });
    }
    if !(options.velocity.is_finite() && options.acceleration.is_finite())
        || options.velocity == 0.0
        || options.acceleration == 0.0
    {
        return Err(IdentificationError::Option {
            name: "velocity/acceleration",
            problem: "must be finite and non-zero".into(),
        });
    }
    let states =
        random_states(robot, options.samples, options.velocity, options.acceleration, options.seed);
    let w = stacked_regressor(robot, layout, &states)?;
    let selection = independent_columns(&w, options.order.as_deref(), options.tolerance)?;
    let mut kept = selection.kept.clone();
    kept.sort_unstable();
    let mut dropped = selection.dropped.clone();
    dropped.sort_unstable();
    let beta = grouping_coefficients(&w, &kept, &dropped);
    let names = (1..=n).flat_map(|j| layout.names(j)).collect();
    Ok(BaseParameters { layout, dof: n, names, kept, dropped, beta, selection })
}

/// Least-squares `beta` with `W_kept beta = W_dropped`, with rounding-level entries zeroed.
fn grouping_coefficients(w: &DMatrix<f64>, kept: &[usize], dropped: &[usize]) -> DMatrix<f64> {
    let rows = w.nrows();
    let kept_norms: Vec<f64> = kept.iter().map(|&i| w.column(i).norm()).collect();
    let mut wk = DMatrix::zeros(rows, kept.len());
    for (k, &i) in kept.iter().enumerate() {
        wk.set_column(k, &(w.column(i) / kept_norms[k]));
    }
    let mut beta = DMatrix::zeros(kept.len(), dropped.len());
    if kept.is_empty() || dropped.is_empty() {
        return beta;
    }
    let qr = wk.qr();
    let r = qr.r();
    let max_norm = (0..w.ncols()).map(|i| w.column(i).norm()).fold(0.0, f64::max);
    let zero = rows as f64 * w.ncols() as f64 * f64::EPSILON * max_norm;
    for (c, &d) in dropped.iter().enumerate() {
        let dn = w.column(d).norm();
        // A zero column (no effect, as `independent_columns` judged it) groups into nothing.
        if dn <= zero {
            continue;
        }
        let mut rhs = w.column(d) / dn;
        qr.q_tr_mul(&mut rhs);
        let top = rhs.rows(0, kept.len()).into_owned();
        let Some(x) = r.solve_upper_triangular(&top) else {
            continue;
        };
        for k in 0..kept.len() {
            // x_k is the coefficient of the normalised columns: beta = x dn / |w_k|.
            let v = x[k] * dn / kept_norms[k];
            beta[(k, c)] = if x[k].abs() < 1e-9 { 0.0 } else { v };
        }
    }
    beta
}

/// The result of [`closed_form_grouping`]: grouped values in the layout's positions.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedFormGrouping {
    /// The layout of `values` and `eliminated`.
    pub layout: RegressorLayout,
    /// Names of the standard parameters.
    pub names: Vec<String>,
    /// The grouped values (`ZZR1`, `XXR2`, ... in the positions of ZZ1, XX2, ...); eliminated
    /// parameters are 0; friction and offsets are copied.
    pub values: Vec<f64>,
    /// Per standard parameter: eliminated (grouped into others or without effect).
    pub eliminated: Vec<bool>,
    /// Per standard parameter: whether its value was changed by a grouping.
    pub grouped: Vec<bool>,
    /// r1: the first revolute joint (0-based), if any.
    pub r1: Option<usize>,
    /// r2: the first revolute joint after r1 whose axis is not parallel to r1's (0-based).
    pub r2: Option<usize>,
    /// The cases the book's theorems and rules do not cover for this robot; when it is not
    /// empty, trust [`numeric_base_parameters`] instead.
    pub notes: Vec<String>,
}

impl ClosedFormGrouping {
    /// The indices of the remaining (base) parameters.
    pub fn kept(&self) -> Vec<usize> {
        (0..self.values.len()).filter(|&i| !self.eliminated[i]).collect()
    }

    /// The base parameter values, in the order of [`ClosedFormGrouping::kept`].
    pub fn base_values(&self) -> Vec<f64> {
        self.kept().iter().map(|&i| self.values[i]).collect()
    }

    /// The names of the base parameters (`R` before the joint number when grouped).
    pub fn base_names(&self) -> Vec<String> {
        self.kept()
            .iter()
            .map(
                |&i| {
                    if self.grouped[i] {
                        grouped_name(&self.names[i])
                    } else {
                        self.names[i].clone()
                    }
                },
            )
            .collect()
    }

    /// Whether the theorems and rules cover this robot completely.
    pub fn exact(&self) -> bool {
        self.notes.is_empty()
    }
}

// Indices into the ten inertial parameters [XX XY XZ YY YZ ZZ MX MY MZ M].
const XX: usize = 0;
const XY: usize = 1;
const XZ: usize = 2;
const YY: usize = 3;
const YZ: usize = 4;
const ZZ: usize = 5;
const MX: usize = 6;
const MY: usize = 7;
const MZ: usize = 8;
const M: usize = 9;
const IA: usize = 10;

/// The closed-form base parameters of a revolute/prismatic MDH chain (section 1.5.3).
///
/// `chi` holds the standard parameters in `layout`. For j = n down to 1, on the already grouped
/// values (pitfall P5):
/// * revolute j: Theorem 1.1 [1.149] groups YY_j, MZ_j and M_j into link j-1
///   (`XXR_j = XX_j - YY_j`, ...); into "link 0" the terms are dropped;
/// * prismatic j: Theorem 1.2 [1.153] groups the inertia tensor into link j-1:
///   `j-1JR_{j-1} = j-1J_{j-1} + j-1R_j jJ_j jR_{j-1}` (equivalent to [1.152]).
///
/// Then the rotor inertias group as in Example 1.8 (rule 7: `ZZR_j += Ia_j` for j = r1 and for
/// j = r2 orthogonal to r1; `MR_j += Ia_j` for the first prismatic joint when it is orthogonal to
/// g and first or aligned with the revolute axes before it), and the no-effect parameters of links
/// 1..r2-1 are eliminated by rules 2-6 (rule 5's "along" read as collinear, pitfall P7). Axis
/// relations are evaluated at a generic configuration.
pub fn closed_form_grouping(
    robot: &Robot,
    chi: &[f64],
    layout: RegressorLayout,
) -> Result<ClosedFormGrouping, IdentificationError> {
    let n = robot.dof();
    if n == 0 {
        return Err(IdentificationError::NoJoints);
    }
    let p = layout.per_joint();
    if chi.len() != n * p {
        return Err(IdentificationError::Length {
            what: "the standard parameter vector".into(),
            expected: n * p,
            got: chi.len(),
        });
    }
    if chi.iter().any(|v| !v.is_finite()) {
        return Err(IdentificationError::NonFinite { what: "the standard parameters".into() });
    }
    let mut mdh = Vec::with_capacity(n);
    for (j, joint) in robot.joints().iter().enumerate() {
        match joint.mdh {
            Some(m) if m.beta == 0.0 => mdh.push(m),
            _ => {
                return Err(IdentificationError::NotMdh { joint: j + 1, name: joint.name.clone() });
            }
        }
    }
    let types: Vec<JointType> = robot.joints().iter().map(|j| j.joint_type).collect();
    // Per link: the ten inertial parameters and Ia.
    let mut k: Vec<[f64; 11]> = (0..n)
        .map(|j| {
            let mut v = [0.0; 11];
            v[..10].copy_from_slice(&chi[j * p..j * p + 10]);
            if layout.rotor_inertia {
                v[IA] = chi[j * p + 10];
            }
            v
        })
        .collect();
    let mut eliminated = vec![[false; 11]; n];
    let mut grouped = vec![[false; 11]; n];

    // Axes in R0 at a generic configuration.
    let geometry = AxisGeometry::new(robot);
    let g = robot.base_gravity();
    let r1 = types.iter().position(|t| *t == JointType::Revolute);
    let r2 = r1.and_then(|r1| {
        (r1 + 1..n).find(|&j| types[j] == JointType::Revolute && !geometry.parallel(j, r1))
    });
    let r2_or_end = r2.unwrap_or(n);
    for j in (0..n).rev() {
        let (alpha, d, r, theta) = (mdh[j].alpha, mdh[j].d, mdh[j].r, mdh[j].theta);
        match types[j] {
            JointType::Revolute => {
                // Theorem 1.1 [1.149].
                let (yy, mz, m) = (k[j][YY], k[j][MZ], k[j][M]);
                k[j][XX] -= yy;
                if yy != 0.0 {
                    grouped[j][XX] = true;
                }
                k[j][YY] = 0.0;
                k[j][MZ] = 0.0;
                k[j][M] = 0.0;
                for e in [YY, MZ, M] {
                    eliminated[j][e] = true;
                }
                if j > 0 {
                    let (sa, ca) = (snap(alpha.sin()), snap(alpha.cos()));
                    let add = [
                        yy + 2.0 * r * mz + r * r * m,
                        d * sa * mz + d * r * sa * m,
                        -d * ca * mz - d * r * ca * m,
                        ca * ca * yy + 2.0 * r * ca * ca * mz + (d * d + r * r * ca * ca) * m,
                        ca * sa * yy + 2.0 * r * ca * sa * mz + r * r * ca * sa * m,
                        sa * sa * yy + 2.0 * r * sa * sa * mz + (d * d + r * r * sa * sa) * m,
                        d * m,
                        -sa * mz - r * sa * m,
                        ca * mz + r * ca * m,
                        m,
                    ];
                    for (e, v) in add.iter().enumerate() {
                        k[j - 1][e] += v;
                        grouped[j - 1][e] |= *v != 0.0;
                    }
                }
            }
            JointType::Prismatic => {
                if let Some(r1) = r1
                    && r1 < j
                    && j < r2_or_end
                {
                    prismatic_between(
                        &mut k,
                        &mut eliminated,
                        &mut grouped,
                        &geometry,
                        j,
                        r1,
                        &mdh[j],
                    );
                }
                // Theorem 1.2 in the tensor form [1.153].
                let jj = Matrix3::new(
                    k[j][XX], k[j][XY], k[j][XZ], k[j][XY], k[j][YY], k[j][YZ], k[j][XZ], k[j][YZ],
                    k[j][ZZ],
                );
                for e in XX..=ZZ {
                    k[j][e] = 0.0;
                    eliminated[j][e] = true;
                }
                if j > 0 {
                    let rot = (Rotation3::from_axis_angle(&Vector3::x_axis(), alpha)
                        * Rotation3::from_axis_angle(&Vector3::z_axis(), theta))
                    .into_inner();
                    let rot = rot.map(snap);
                    let t = rot * jj * rot.transpose();
                    let prev = &mut k[j - 1];
                    let add = [t[(0, 0)], t[(0, 1)], t[(0, 2)], t[(1, 1)], t[(1, 2)], t[(2, 2)]];
                    for (e, v) in add.iter().enumerate() {
                        prev[e] += v;
                        if *v != 0.0 {
                            grouped[j - 1][e] = true;
                        }
                    }
                }
            }
        }
    }

    let mut notes = Vec::new();
    for j in 0..n {
        match types[j] {
            JointType::Prismatic => {
                if r1.is_none_or(|r1| j < r1) {
                    // rule 6
                    for e in [MX, MY, MZ] {
                        eliminated[j][e] = true;
                    }
                }
            }
            JointType::Revolute => {
                let Some(r1v) = r1 else { continue };
                if r1v <= j && j < r2_or_end {
                    // rule 4
                    for e in [XX, XY, XZ, YZ] {
                        eliminated[j][e] = true;
                    }
                    // rule 5 (collinear reading)
                    let all_parallel = (0..j).all(|i| geometry.parallel(i, r1v));
                    if geometry.collinear(j, r1v) && all_parallel && geometry.parallel_to(r1v, &g) {
                        eliminated[j][MX] = true;
                        eliminated[j][MY] = true;
                    }
                }
            }
        }
    }
    // Rule 7 and the Ia groupings of Example 1.8.
    if layout.rotor_inertia {
        if let Some(r1) = r1 {
            k[r1][ZZ] += k[r1][IA];
            eliminated[r1][IA] = true;
            grouped[r1][ZZ] |= k[r1][IA] != 0.0;
        }
        if let (Some(r1), Some(r2)) = (r1, r2)
            && geometry.orthogonal(r2, r1)
        {
            k[r2][ZZ] += k[r2][IA];
            eliminated[r2][IA] = true;
            grouped[r2][ZZ] |= k[r2][IA] != 0.0;
        }
        if let Some(p1) = types.iter().position(|t| *t == JointType::Prismatic)
            && p1 < r2_or_end
            && geometry.orthogonal_to(p1, &g)
        {
            let aligned = (0..p1)
                .filter(|&i| types[i] == JointType::Revolute)
                .all(|i| geometry.parallel(i, p1));
            if p1 == 0 || aligned {
                k[p1][M] += k[p1][IA];
                eliminated[p1][IA] = true;
                grouped[p1][M] |= k[p1][IA] != 0.0;
            }
        }
    }
    let leading_prismatic = types.iter().take_while(|t| **t == JointType::Prismatic).count();
    if leading_prismatic >= 2 {
        notes.push(format!(
            "{leading_prismatic} prismatic joints come first: the numeric method may also group \
             their rotor inertias with the masses (pitfall P7), which the rules do not cover"
        ));
    }
    if layout.offset {
        notes.push(
            "torque offsets: a constant column can be collinear with the gravity term of a \
             prismatic joint, which the rules do not cover"
                .into(),
        );
    }

    let mut values = Vec::with_capacity(n * p);
    let mut elim = Vec::with_capacity(n * p);
    let mut grp = Vec::with_capacity(n * p);
    for j in 0..n {
        for e in 0..10 {
            values.push(if eliminated[j][e] { 0.0 } else { k[j][e] });
            elim.push(eliminated[j][e]);
            grp.push(grouped[j][e] && !eliminated[j][e]);
        }
        let mut extra = 10;
        if layout.rotor_inertia {
            values.push(if eliminated[j][IA] { 0.0 } else { k[j][IA] });
            elim.push(eliminated[j][IA]);
            grp.push(false);
            extra += 1;
        }
        for e in extra..p {
            values.push(chi[j * p + e]);
            elim.push(false);
            grp.push(false);
        }
    }
    let names = (1..=n).flat_map(|j| layout.names(j)).collect();
    Ok(ClosedFormGrouping { layout, names, values, eliminated: elim, grouped: grp, r1, r2, notes })
}

/// Rules 2 and 3 with their grouping relations, for a prismatic joint j between r1 and r2.
///
/// Link j only rotates about axes parallel to a_r1, so the component of its first moment along
/// a_r1 has no effect. Not parallel to a_r1 (rule 3, with `a = ja_r1`): MS_j minus its component
/// along a_r1 is what acts, so MZ_j (if a_z != 0), else MY_j (if a_y != 0), else MX_j is
/// eliminated and the other two absorb it (`MX -= MZ a_x / a_z`, ...). Parallel (rule 2): MZ_j
/// has no effect, and the horizontal first moment `c = j-1Rj (MX_j, MY_j, 0)` moves with link
/// j-1 as a rigid part of it (the translation is along the rotation axes), so it groups into
/// link j-1 by [1.140] with `j-1Pj = (d_j, 0, +-r_j)`: `MX += c_x`, `MY += c_y`,
/// `ZZ += 2 d c_x`, `YY += 2 d c_x`, `XY -= d c_y` (the terms in the variable r_j land in XZ and
/// YZ of links that rotate about parallel axes only, where they have no effect, rule 4).
fn prismatic_between(
    k: &mut [[f64; 11]],
    eliminated: &mut [[bool; 11]],
    grouped: &mut [[bool; 11]],
    geometry: &AxisGeometry,
    j: usize,
    r1: usize,
    mdh: &kinesight_robot::MdhParameters,
) {
    if geometry.parallel(j, r1) {
        let rot = (Rotation3::from_axis_angle(&Vector3::x_axis(), mdh.alpha)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), mdh.theta))
        .into_inner()
        .map(snap);
        let c = rot * Vector3::new(k[j][MX], k[j][MY], 0.0);
        let d = mdh.d;
        let add = [(MX, c.x), (MY, c.y), (ZZ, 2.0 * d * c.x), (YY, 2.0 * d * c.x), (XY, -d * c.y)];
        for (e, v) in add {
            k[j - 1][e] += v;
            grouped[j - 1][e] |= v != 0.0;
        }
        for e in [MX, MY, MZ] {
            k[j][e] = 0.0;
            eliminated[j][e] = true;
        }
    } else {
        let a = geometry.rotation[j].transpose() * geometry.axis(r1);
        let a = a.map(snap);
        if a.z.abs() > AXIS_TOLERANCE {
            let mz = k[j][MZ];
            k[j][MX] -= mz * a.x / a.z;
            k[j][MY] -= mz * a.y / a.z;
            grouped[j][MX] |= mz * a.x != 0.0;
            grouped[j][MY] |= mz * a.y != 0.0;
            k[j][MZ] = 0.0;
            eliminated[j][MZ] = true;
        } else if a.y.abs() > AXIS_TOLERANCE {
            let my = k[j][MY];
            k[j][MX] -= my * a.x / a.y;
            grouped[j][MX] |= my * a.x != 0.0;
            k[j][MY] = 0.0;
            eliminated[j][MY] = true;
        } else {
            k[j][MX] = 0.0;
            eliminated[j][MX] = true;
        }
    }
}

const AXIS_TOLERANCE: f64 = 1e-9;

/// Rounds the sines and cosines of the usual angles (0, pi/2, ...) to their exact values, so that
/// a zero term of Theorem 1.1/1.2 stays zero.
fn snap(v: f64) -> f64 {
    if v.abs() < 1e-12 {
        0.0
    } else if (v.abs() - 1.0).abs() < 1e-12 {
        v.signum()
    } else {
        v
    }
}

/// Joint axes (z_j) and origins in R0 at a generic configuration.
struct AxisGeometry {
    rotation: Vec<Matrix3<f64>>,
    origin: Vec<Vector3<f64>>,
}

impl AxisGeometry {
    fn new(robot: &Robot) -> Self {
        let mut pose = kinesight_spatial::Pose::identity();
        let mut rotation = Vec::with_capacity(robot.dof());
        let mut origin = Vec::with_capacity(robot.dof());
        for (j, joint) in robot.joints().iter().enumerate() {
            // A generic configuration: no accidental alignments.
            let q = match joint.joint_type {
                JointType::Revolute => 0.37 + 0.61 * j as f64,
                JointType::Prismatic => 0.13 + 0.07 * j as f64,
            };
            pose *= joint.transform(q);
            rotation.push(*pose.rotation.matrix());
            origin.push(pose.translation.vector);
        }
        Self { rotation, origin }
    }

    fn axis(&self, j: usize) -> Vector3<f64> {
        self.rotation[j].column(2).into_owned()
    }

    fn parallel(&self, a: usize, b: usize) -> bool {
        self.axis(a).cross(&self.axis(b)).norm() < AXIS_TOLERANCE
    }

    fn orthogonal(&self, a: usize, b: usize) -> bool {
        self.axis(a).dot(&self.axis(b)).abs() < AXIS_TOLERANCE
    }

    fn collinear(&self, a: usize, b: usize) -> bool {
        self.parallel(a, b)
            && (self.origin[a] - self.origin[b]).cross(&self.axis(b)).norm() < AXIS_TOLERANCE
    }

    fn parallel_to(&self, a: usize, v: &Vector3<f64>) -> bool {
        v.norm() > 0.0 && self.axis(a).cross(&v.normalize()).norm() < AXIS_TOLERANCE
    }

    fn orthogonal_to(&self, a: usize, v: &Vector3<f64>) -> bool {
        v.norm() == 0.0 || self.axis(a).dot(&v.normalize()).abs() < AXIS_TOLERANCE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grouped_names() {
        assert_eq!(grouped_name("ZZ1"), "ZZR1");
        assert_eq!(grouped_name("XX12"), "XXR12");
        assert_eq!(format_coefficient(0.2025), "0.2025");
        assert_eq!(format_coefficient(1.0), "1");
    }

    #[test]
    fn selection_rejects_bad_input() {
        let w = DMatrix::from_element(2, 3, 1.0);
        assert!(matches!(
            independent_columns(&w, None, 1e-8),
            Err(IdentificationError::TooFewEquations { .. })
        ));
        let mut w = DMatrix::identity(4, 3);
        assert!(independent_columns(&w, Some(&[0, 0, 1]), 1e-8).is_err());
        assert!(independent_columns(&w, None, 2.0).is_err());
        w[(0, 0)] = f64::NAN;
        assert!(independent_columns(&w, None, 1e-8).is_err());
    }

    #[test]
    fn selection_respects_order_after_dependent_columns() {
        // Columns: a, 2a, 0, b: greedy keeps a and b, drops 2a and the zero column (P6).
        let w = DMatrix::from_column_slice(
            4,
            4,
            &[1.0, 2.0, 0.0, 1.0, 2.0, 4.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0],
        );
        let s = independent_columns(&w, None, 1e-8).unwrap();
        assert_eq!(s.kept, vec![0, 3]);
        assert_eq!(s.dropped, vec![1, 2]);
        assert!(s.consistent());
        let s = independent_columns(&w, Some(&[1, 0, 2, 3]), 1e-8).unwrap();
        assert_eq!(s.kept, vec![1, 3]);
    }
}
