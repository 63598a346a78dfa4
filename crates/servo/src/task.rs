//! The visual servoing task (ViSP's `vpServo`): stacked features with selections, the choice of
//! interaction matrix, its (pseudo-)inversion, the control law in camera or joint space, eye-in-
//! hand or eye-to-hand, projection operators for secondary tasks, and per-iteration diagnostics.
//!
//! The law is `v = -lambda(||e1||_inf) e1`, `e1 = J1^+ (s - s*)`, with the task Jacobian
//!
//! | mode | `J1` | |
//! |---|---|---|
//! | [`ControlMode::EyeInHandCamera`] | `L` | `v` = camera twist |
//! | [`ControlMode::EyeInHandJoint`] | `L cVe eJe` | [6.5]; `v` = joint velocities |
//! | [`ControlMode::EyeToHand`] | `-L cVe eJe` | [6.9] |
//! | [`ControlMode::EyeToHandBase`] | `-L cVf fVe eJe` | [6.10] |
//! | [`ControlMode::EyeToHandBaseJacobian`] | `-L cVf [[I, [f_t_e]x], [0, I]] fJe` | [6.11] |
//!
//! Buffers are allocated when features are added or a Jacobian of a new size is given; a loop
//! with a constant task then allocates nothing per iteration.

use kinesight_spatial::{Twist, skew};
use nalgebra::{DMatrix, DVector, Dim, Matrix, Matrix6, RawStorage, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ServoError;
use crate::feature::{Feature, Row, Selection, VisualFeature};
use crate::gain::Gain;
use crate::linalg::{DEFAULT_PINV_THRESHOLD, PseudoInverse};

/// Which interaction matrix `L^` the law uses ([6.77], [6.82], [6.86]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InteractionChoice {
    /// `L(s)`, recomputed every iteration from the current features [6.82].
    Current,
    /// `L(s*)`, from the desired features (ViSP's default) [6.77]; computed once and kept
    /// until a desired feature changes.
    #[default]
    Desired,
    /// `(L(s) + L(s*)) / 2` [6.86].
    Mean,
    /// A matrix given with [`ServoTask::set_user_interaction`].
    User,
}

/// How `J1` is inverted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Inversion {
    /// Moore-Penrose pseudo-inverse keeping the singular values above `threshold * s_max`.
    PseudoInverse {
        /// Relative threshold (ViSP: 1e-6).
        threshold: f64,
    },
    /// The transpose `J1^T` (a gradient law).
    Transpose,
}

impl Default for Inversion {
    fn default() -> Self {
        Inversion::PseudoInverse { threshold: DEFAULT_PINV_THRESHOLD }
    }
}

/// What the law commands and how the features depend on it (ViSP's `vpServoType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    /// Eye-in-hand, output = camera twist (6): `J1 = L`.
    #[default]
    EyeInHandCamera,
    /// Eye-in-hand, output = joint velocities: `J1 = L cVe eJe` [6.5]. Needs
    /// [`ServoTask::set_camera_from_ee`] and [`ServoTask::set_ee_jacobian`].
    EyeInHandJoint,
    /// Eye-to-hand, features on the end-effector: `J1 = -L cVe eJe` [6.9], cVe from the
    /// estimated pose of the end-effector in the camera frame (update it every iteration).
    EyeToHand,
    /// Eye-to-hand with a static camera: `J1 = -L cVf fVe eJe` [6.10]. Needs
    /// [`ServoTask::set_camera_from_base`], [`ServoTask::set_base_from_ee`],
    /// [`ServoTask::set_ee_jacobian`].
    EyeToHandBase,
    /// Eye-to-hand with the base-frame Jacobian (velocity of the end-effector origin):
    /// `J1 = -L cVf [[I, [f_t_e]x], [0, I]] fJe` [6.11]. Needs
    /// [`ServoTask::set_camera_from_base`] and [`ServoTask::set_base_jacobian`].
    EyeToHandBaseJacobian,
}

/// A handle to a feature added to a task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FeatureId(pub usize);

/// What a user needs to see a singularity or a local minimum coming, refreshed by every
/// control law computation.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Number of control law computations so far.
    pub iteration: usize,
    /// Task dimension k (selected feature components).
    pub task_dim: usize,
    /// Controlled degrees of freedom n (columns of J1).
    pub dof: usize,
    /// Rank of J1 (singular values above the threshold).
    pub rank: usize,
    /// `true` when `rank < min(k, n, 6)` (the largest rank `J1 = L ...` can have): a singular
    /// configuration, whose directions the pseudo-inverse dropped.
    pub rank_deficient: bool,
    /// Singular values of J1, largest first (`min(k, n)` of them).
    pub singular_values: DVector<f64>,
    /// `s_1 / s_r` of J1 with `r = min(k, n, 6)` (infinite at a singularity).
    pub condition_number: f64,
    /// `||s - s*||`.
    pub error_norm: f64,
    /// `||s - s*||^2` (ViSP's `getError().sumSquare()`).
    pub error_sum_square: f64,
    /// `||e1||_inf`, what the adaptive gain is evaluated on.
    pub e1_inf_norm: f64,
    /// The gain used.
    pub gain: f64,
    /// `dim Ker J1 = n - rank` (the class of the virtual link when J1 = L, [6.87]).
    pub kernel_dim: usize,
}

impl Diagnostics {
    fn new() -> Self {
        Self {
            iteration: 0,
            task_dim: 0,
            dof: 0,
            rank: 0,
            rank_deficient: false,
            singular_values: DVector::zeros(0),
            condition_number: 1.0,
            error_norm: 0.0,
            error_sum_square: 0.0,
            e1_inf_norm: 0.0,
            gain: 0.0,
            kernel_dim: 0,
        }
    }
}

/// Parameters of ViSP's joint-limit avoidance (`secondaryTaskJointLimitAvoidance`, Marey and
/// Chaumette 2010).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimitParams {
    /// Activation threshold in `[0, 1/2]`: the task starts at `q_l0 = q_min + rho dq`.
    pub rho: f64,
    /// In `(0, 1]`: full activation at `q_l1 = q_l0 -+ rho rho1 dq`.
    pub rho1: f64,
    /// In `[0, 1]`: relative magnitude of the avoidance vs the primary task.
    pub lambda_tune: f64,
}

impl Default for JointLimitParams {
    fn default() -> Self {
        Self { rho: 0.1, rho1: 0.3, lambda_tune: 0.7 }
    }
}

#[derive(Debug, Clone)]
struct Entry {
    current: VisualFeature,
    desired: VisualFeature,
    selection: Selection,
    rows: usize,
    /// The last line measurement, to keep the (rho, theta) representation continuous.
    last_line: Option<crate::feature::LineFeature>,
}

#[derive(Debug, Clone)]
struct Workspace {
    k: usize,
    n: usize,
    s: DVector<f64>,
    s_star: DVector<f64>,
    error: DVector<f64>,
    l_cur: DMatrix<f64>,
    l_star: DMatrix<f64>,
    l_star_valid: bool,
    l_hat: DMatrix<f64>,
    scratch_rows: Vec<Row>,
    scratch_a: Vec<f64>,
    scratch_b: Vec<f64>,
    m6: DMatrix<f64>,
    robot: DMatrix<f64>,
    j1: DMatrix<f64>,
    pinv: PseudoInverse,
    j1p: DMatrix<f64>,
    e1: DVector<f64>,
    v: DVector<f64>,
    wpw: DMatrix<f64>,
    i_wpw: DMatrix<f64>,
    p_large: DMatrix<f64>,
    jte: DVector<f64>,
    sec: DVector<f64>,
    tmp_n: DVector<f64>,
    e1_initial: DVector<f64>,
}

impl Workspace {
    fn new() -> Self {
        Self {
            k: usize::MAX,
            n: usize::MAX,
            s: DVector::zeros(0),
            s_star: DVector::zeros(0),
            error: DVector::zeros(0),
            l_cur: DMatrix::zeros(0, 6),
            l_star: DMatrix::zeros(0, 6),
            l_star_valid: false,
            l_hat: DMatrix::zeros(0, 6),
            scratch_rows: Vec::new(),
            scratch_a: Vec::new(),
            scratch_b: Vec::new(),
            m6: DMatrix::zeros(6, 6),
            robot: DMatrix::zeros(6, 0),
            j1: DMatrix::zeros(0, 0),
            pinv: PseudoInverse::new(0, 0),
            j1p: DMatrix::zeros(0, 0),
            e1: DVector::zeros(0),
            v: DVector::zeros(0),
            wpw: DMatrix::zeros(0, 0),
            i_wpw: DMatrix::zeros(0, 0),
            p_large: DMatrix::zeros(0, 0),
            jte: DVector::zeros(0),
            sec: DVector::zeros(0),
            tmp_n: DVector::zeros(0),
            e1_initial: DVector::zeros(0),
        }
    }

    /// Sizes every buffer for a k-dimensional task with n controlled dof (allocates only when
    /// the size changes).
    fn ensure(&mut self, k: usize, n: usize, max_rows: usize) {
        if self.k != k {
            self.s = DVector::zeros(k);
            self.s_star = DVector::zeros(k);
            self.error = DVector::zeros(k);
            self.l_cur = DMatrix::zeros(k, 6);
            self.l_star = DMatrix::zeros(k, 6);
            self.l_star_valid = false;
            self.l_hat = DMatrix::zeros(k, 6);
        }
        if self.scratch_rows.len() < max_rows {
            self.scratch_rows = vec![[0.0; 6]; max_rows];
            self.scratch_a = vec![0.0; max_rows];
            self.scratch_b = vec![0.0; max_rows];
        }
        if self.k != k || self.n != n {
            self.robot = DMatrix::zeros(6, n);
            self.j1 = DMatrix::zeros(k, n);
            self.pinv = PseudoInverse::new(k, n);
            self.j1p = DMatrix::zeros(n, k);
            self.e1 = DVector::zeros(n);
            self.v = DVector::zeros(n);
            self.wpw = DMatrix::zeros(n, n);
            self.i_wpw = DMatrix::zeros(n, n);
            self.p_large = DMatrix::zeros(n, n);
            self.jte = DVector::zeros(n);
            self.sec = DVector::zeros(n);
            self.tmp_n = DVector::zeros(n);
            self.e1_initial = DVector::zeros(n);
        }
        self.k = k;
        self.n = n;
    }
}

/// A visual servoing task: see the [module documentation](self).
#[derive(Debug, Clone)]
pub struct ServoTask {
    mode: ControlMode,
    interaction: InteractionChoice,
    inversion: Inversion,
    gain: Gain,
    mu: f64,
    camera_dof: [bool; 6],
    entries: Vec<Entry>,
    c_v_e: Option<Matrix6<f64>>,
    c_v_f: Option<Matrix6<f64>>,
    f_v_e: Option<Matrix6<f64>>,
    e_j_e: Option<DMatrix<f64>>,
    f_j_e: Option<DMatrix<f64>>,
    base_t_ee: Vector3<f64>,
    user_l: Option<DMatrix<f64>>,
    ws: Workspace,
    diagnostics: Diagnostics,
    computed: bool,
    e1_initial_set: bool,
    warm_start: bool,
}

impl ServoTask {
    /// An empty task in `mode`, with ViSP's defaults: desired interaction matrix,
    /// pseudo-inverse with relative threshold 1e-6, constant gain 0.5 (ViSP has none), mu = 4.
    pub fn new(mode: ControlMode) -> Self {
        Self {
            mode,
            interaction: InteractionChoice::Desired,
            inversion: Inversion::default(),
            gain: Gain::default(),
            mu: 4.0,
            camera_dof: [true; 6],
            entries: Vec::new(),
            c_v_e: None,
            c_v_f: None,
            f_v_e: None,
            e_j_e: None,
            f_j_e: None,
            base_t_ee: Vector3::zeros(),
            user_l: None,
            ws: Workspace::new(),
            diagnostics: Diagnostics::new(),
            computed: false,
            e1_initial_set: false,
            warm_start: true,
        }
    }

    /// The control mode.
    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    /// Sets the interaction matrix choice.
    pub fn set_interaction(&mut self, choice: InteractionChoice) {
        self.interaction = choice;
    }

    /// The interaction matrix choice.
    pub fn interaction(&self) -> InteractionChoice {
        self.interaction
    }

    /// Sets the inversion (pseudo-inverse with its threshold, or transpose).
    pub fn set_inversion(&mut self, inversion: Inversion) -> Result<(), ServoError> {
        if let Inversion::PseudoInverse { threshold } = inversion
            && !(0.0..1.0).contains(&threshold)
        {
            return Err(ServoError::InvalidParameter {
                name: "pseudo-inverse threshold",
                reason: format!("{threshold} not in [0, 1)"),
            });
        }
        self.inversion = inversion;
        Ok(())
    }

    /// Starts each pseudo-inverse from the previous right singular vectors (on by default; see
    /// [`crate::PseudoInverse::set_warm_start`]). The command is the same either way.
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
        self.ws.pinv.set_warm_start(on);
    }

    /// Sets the gain.
    pub fn set_gain(&mut self, gain: Gain) {
        self.gain = gain;
    }

    /// The gain.
    pub fn gain(&self) -> Gain {
        self.gain
    }

    /// Sets mu, the decay rate of the continuous-sequencing term (ViSP's `setMu`, default 4).
    pub fn set_mu(&mut self, mu: f64) -> Result<(), ServoError> {
        if !(mu >= 0.0 && mu.is_finite()) {
            return Err(ServoError::InvalidParameter {
                name: "mu",
                reason: format!("{mu} must be finite and >= 0"),
            });
        }
        self.mu = mu;
        Ok(())
    }

    /// Selects the camera-frame degrees of freedom the task may use (ViSP's `setCameraDoF`):
    /// `J1 = L cJc cVa aJe` with `cJc = diag(dof)`.
    pub fn set_camera_dof(&mut self, dof: [bool; 6]) {
        self.camera_dof = dof;
    }

    /// `cVe`, the twist transform from the end-effector frame to the camera frame
    /// (`twist_transform(&camera_from_ee)`, [6.6]).
    pub fn set_camera_from_ee(&mut self, c_v_e: Matrix6<f64>) {
        self.c_v_e = Some(c_v_e);
    }

    /// `cVf`, the twist transform from the robot base (fixed) frame to the camera frame.
    pub fn set_camera_from_base(&mut self, c_v_f: Matrix6<f64>) {
        self.c_v_f = Some(c_v_f);
    }

    /// `fVe`, the twist transform from the end-effector frame to the base frame [6.10].
    pub fn set_base_from_ee(&mut self, f_v_e: Matrix6<f64>) {
        self.f_v_e = Some(f_v_e);
    }

    /// `eJe`, the robot Jacobian expressed in the end-effector frame (6 x n). Allocates only
    /// when the number of joints changes.
    pub fn set_ee_jacobian<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        e_j_e: &Matrix<f64, R, C, S>,
    ) -> Result<(), ServoError> {
        set_jacobian(&mut self.e_j_e, e_j_e, "end-effector Jacobian eJe")
    }

    /// `fJe`, the base-frame Jacobian of the end-effector (velocity of its origin), and
    /// `f_t_e`, the end-effector origin in the base frame, for [6.11].
    pub fn set_base_jacobian<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        f_j_e: &Matrix<f64, R, C, S>,
        base_t_ee: Vector3<f64>,
    ) -> Result<(), ServoError> {
        set_jacobian(&mut self.f_j_e, f_j_e, "base-frame Jacobian fJe")?;
        self.base_t_ee = base_t_ee;
        Ok(())
    }

    /// Sets the interaction matrix used with [`InteractionChoice::User`] (k x 6).
    pub fn set_user_interaction(&mut self, l: &DMatrix<f64>) -> Result<(), ServoError> {
        if l.ncols() != 6 {
            return Err(ServoError::Dimension {
                what: "user interaction matrix columns",
                expected: 6,
                got: l.ncols(),
            });
        }
        match &mut self.user_l {
            Some(m) if m.shape() == l.shape() => m.copy_from(l),
            slot => *slot = Some(l.clone()),
        }
        Ok(())
    }

    /// Adds a feature with its desired value and the selected components. Errors if the kinds
    /// differ or the selection is empty.
    pub fn add_feature(
        &mut self,
        current: impl Into<VisualFeature>,
        desired: impl Into<VisualFeature>,
        selection: Selection,
    ) -> Result<FeatureId, ServoError> {
        let current = current.into();
        let desired = desired.into();
        current.compatible(&desired)?;
        let rows = selection.count(current.dim())?;
        self.entries.push(Entry { current, desired, selection, rows, last_line: None });
        self.ws.l_star_valid = false;
        self.computed = false;
        Ok(FeatureId(self.entries.len() - 1))
    }

    /// Replaces the current value of a feature (no allocation, except for a
    /// [`crate::feature::GenericFeature`] of a new size, which is refused).
    pub fn set_current(
        &mut self,
        id: FeatureId,
        feature: impl Into<VisualFeature>,
    ) -> Result<(), ServoError> {
        let feature = feature.into();
        let entry = self.entry_mut(id)?;
        feature.compatible(&entry.desired)?;
        entry.current = feature;
        Ok(())
    }

    /// Replaces the desired value of a feature (the desired interaction matrix is recomputed).
    pub fn set_desired(
        &mut self,
        id: FeatureId,
        feature: impl Into<VisualFeature>,
    ) -> Result<(), ServoError> {
        let feature = feature.into();
        let entry = self.entry_mut(id)?;
        entry.current.compatible(&feature)?;
        entry.desired = feature;
        self.ws.l_star_valid = false;
        Ok(())
    }

    /// The current value of a feature.
    pub fn current(&self, id: FeatureId) -> Option<&VisualFeature> {
        self.entries.get(id.0).map(|e| &e.current)
    }

    /// The desired value of a feature.
    pub fn desired(&self, id: FeatureId) -> Option<&VisualFeature> {
        self.entries.get(id.0).map(|e| &e.desired)
    }

    fn entry_mut(&mut self, id: FeatureId) -> Result<&mut Entry, ServoError> {
        let n = self.entries.len();
        self.entries.get_mut(id.0).ok_or(ServoError::Dimension {
            what: "feature id",
            expected: n,
            got: id.0,
        })
    }

    /// The task dimension k (selected components of all features).
    pub fn dimension(&self) -> usize {
        self.entries.iter().map(|e| e.rows).sum()
    }

    /// The number of controlled degrees of freedom n (columns of J1).
    pub fn dof(&self) -> Result<usize, ServoError> {
        match self.mode {
            ControlMode::EyeInHandCamera => Ok(6),
            ControlMode::EyeInHandJoint | ControlMode::EyeToHand | ControlMode::EyeToHandBase => {
                self.e_j_e
                    .as_ref()
                    .map(|j| j.ncols())
                    .ok_or(ServoError::Missing { what: "the end-effector Jacobian eJe" })
            }
            ControlMode::EyeToHandBaseJacobian => self
                .f_j_e
                .as_ref()
                .map(|j| j.ncols())
                .ok_or(ServoError::Missing { what: "the base-frame Jacobian fJe" }),
        }
    }

    /// Computes `s`, `s*`, `s - s*` and the interaction matrix `L^` (and, when needed, `L(s*)`).
    fn evaluate(&mut self) -> Result<(), ServoError> {
        if self.entries.is_empty() {
            return Err(ServoError::EmptyTask);
        }
        let k = self.dimension();
        let n = self.dof()?;
        let max_rows = self.entries.iter().map(|e| e.current.dim()).max().unwrap_or(0);
        self.ws.ensure(k, n, max_rows);
        self.ws.pinv.set_warm_start(self.warm_start);
        let need_current =
            matches!(self.interaction, InteractionChoice::Current | InteractionChoice::Mean);
        let need_star =
            matches!(self.interaction, InteractionChoice::Desired | InteractionChoice::Mean)
                && !self.ws.l_star_valid;
        let ws = &mut self.ws;
        let mut row = 0;
        for entry in self.entries.iter_mut() {
            if let VisualFeature::Line(line) = &mut entry.current {
                // (rho, theta) ~ (-rho, theta + pi): keep each line's representation continuous
                // in time (a detector may flip it, e.g. when the line crosses the image centre);
                // the first measurement is taken as given, in the convention of the desired one
                if let Some(last) = &entry.last_line {
                    crate::feature::Feature::align_to(line, last);
                }
                entry.last_line = Some(*line);
            }
            let d = entry.current.dim();
            let sel = entry.selection;
            let (a, b) = (&mut ws.scratch_a[..d], &mut ws.scratch_b[..d]);
            entry.current.value(a);
            entry.desired.value(b);
            for (r, i) in (0..d).filter(|&i| sel.contains(i)).enumerate() {
                ws.s[row + r] = a[i];
                ws.s_star[row + r] = b[i];
            }
            entry.current.error(&entry.desired, a);
            for (r, i) in (0..d).filter(|&i| sel.contains(i)).enumerate() {
                ws.error[row + r] = a[i];
            }
            if need_current {
                entry.current.interaction(&mut ws.scratch_rows[..d]);
                copy_rows(&ws.scratch_rows[..d], sel, &mut ws.l_cur, row);
            }
            if need_star {
                entry.desired.interaction(&mut ws.scratch_rows[..d]);
                copy_rows(&ws.scratch_rows[..d], sel, &mut ws.l_star, row);
            }
            row += entry.rows;
        }
        if need_star {
            ws.l_star_valid = true;
        }
        match self.interaction {
            InteractionChoice::Current => {
                ws.l_hat.as_mut_slice().copy_from_slice(ws.l_cur.as_slice())
            }
            InteractionChoice::Desired => {
                ws.l_hat.as_mut_slice().copy_from_slice(ws.l_star.as_slice())
            }
            InteractionChoice::Mean => {
                for ((h, c), d) in ws
                    .l_hat
                    .as_mut_slice()
                    .iter_mut()
                    .zip(ws.l_cur.as_slice())
                    .zip(ws.l_star.as_slice())
                {
                    *h = 0.5 * (c + d);
                }
            }
            InteractionChoice::User => {
                let l = self
                    .user_l
                    .as_ref()
                    .ok_or(ServoError::Missing { what: "the user interaction matrix" })?;
                if l.nrows() != k {
                    return Err(ServoError::Dimension {
                        what: "user interaction matrix rows",
                        expected: k,
                        got: l.nrows(),
                    });
                }
                ws.l_hat.copy_from(l);
            }
        }
        if ws.error.as_slice().iter().chain(ws.s.as_slice()).any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "feature error" });
        }
        if ws.l_hat.as_slice().iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "interaction matrix" });
        }
        for (c, &on) in self.camera_dof.iter().enumerate() {
            if !on {
                ws.l_hat.column_mut(c).fill(0.0);
            }
        }
        Ok(())
    }

    /// `J1 = sign L^ cVa aJe` into the workspace.
    fn task_jacobian(&mut self) -> Result<(), ServoError> {
        let ws = &mut self.ws;
        let (sign, m6): (f64, Option<Matrix6<f64>>) = match self.mode {
            ControlMode::EyeInHandCamera => (1.0, None),
            ControlMode::EyeInHandJoint => {
                (1.0, Some(self.c_v_e.ok_or(ServoError::Missing { what: "cVe" })?))
            }
            ControlMode::EyeToHand => {
                (-1.0, Some(self.c_v_e.ok_or(ServoError::Missing { what: "cVe" })?))
            }
            ControlMode::EyeToHandBase => {
                let cvf = self.c_v_f.ok_or(ServoError::Missing { what: "cVf" })?;
                let fve = self.f_v_e.ok_or(ServoError::Missing { what: "fVe" })?;
                // [6.10]
                (-1.0, Some(cvf * fve))
            }
            ControlMode::EyeToHandBaseJacobian => {
                let cvf = self.c_v_f.ok_or(ServoError::Missing { what: "cVf" })?;
                // [6.11]: transport the velocity of O_e to the base origin
                let mut t = Matrix6::identity();
                t.fixed_view_mut::<3, 3>(0, 3).copy_from(&skew(&self.base_t_ee));
                (-1.0, Some(cvf * t))
            }
        };
        match m6 {
            None => {
                ws.j1.as_mut_slice().copy_from_slice(ws.l_hat.as_slice());
                if sign != 1.0 {
                    ws.j1 *= sign;
                }
            }
            Some(m) => {
                if m.iter().any(|x| !x.is_finite()) {
                    return Err(ServoError::NonFinite { what: "twist transform" });
                }
                let jac = match self.mode {
                    ControlMode::EyeToHandBaseJacobian => self.f_j_e.as_ref(),
                    _ => self.e_j_e.as_ref(),
                }
                .ok_or(ServoError::Missing { what: "the robot Jacobian" })?;
                if jac.iter().any(|x| !x.is_finite()) {
                    return Err(ServoError::NonFinite { what: "robot Jacobian" });
                }
                ws.m6.copy_from(&m);
                // (nalgebra's gemm goes through matrixmultiply, which allocates packing buffers)
                matmul(&mut ws.robot, 1.0, &ws.m6, jac);
                matmul(&mut ws.j1, sign, &ws.l_hat, &ws.robot);
            }
        }
        Ok(())
    }

    /// The primary law: `e1 = J1^+ e`, `v = -lambda(||e1||_inf) e1` (+ the continuous
    /// sequencing term), projection operators and diagnostics.
    fn law(
        &mut self,
        sequencing: Option<(f64, Option<&[f64]>)>,
    ) -> Result<&DVector<f64>, ServoError> {
        self.evaluate()?;
        self.task_jacobian()?;
        let threshold = match self.inversion {
            Inversion::PseudoInverse { threshold } => threshold,
            Inversion::Transpose => DEFAULT_PINV_THRESHOLD,
        };
        let ws = &mut self.ws;
        ws.pinv.compute(&ws.j1, threshold)?;
        let n = ws.n;
        let rank = ws.pinv.rank();
        match self.inversion {
            Inversion::PseudoInverse { .. } => {
                ws.j1p.as_mut_slice().copy_from_slice(ws.pinv.pinv().as_slice())
            }
            Inversion::Transpose => ws.j1.transpose_to(&mut ws.j1p),
        }
        // e1 = J1^+ e (ViSP multiplies by WpW when rank < n; J1^+ already maps into the row
        // space, so WpW J1^+ = J1^+)
        ws.e1.gemv(1.0, &ws.j1p, &ws.error, 0.0);
        // (the projector is the identity at full column rank)
        ws.wpw.as_mut_slice().copy_from_slice(ws.pinv.row_space_projector().as_slice());
        let e1_inf = ws.e1.amax();
        let lambda = self.gain.value(e1_inf);
        for (v, e) in ws.v.as_mut_slice().iter_mut().zip(ws.e1.as_slice()) {
            *v = -lambda * e;
        }
        if let Some((t, e_dot_init)) = sequencing {
            // Mansard-Chaumette continuous sequencing (ViSP computeControlLaw(t[, e_dot_init]))
            if !self.e1_initial_set || t.abs() < f64::EPSILON || ws.e1_initial.len() != n {
                ws.e1_initial.copy_from(&ws.e1);
                self.e1_initial_set = true;
            }
            let decay = (-self.mu * t).exp();
            ws.v.axpy(lambda * decay, &ws.e1_initial, 1.0);
            if let Some(ed) = e_dot_init {
                if ed.len() != n {
                    return Err(ServoError::Dimension {
                        what: "e_dot_init",
                        expected: n,
                        got: ed.len(),
                    });
                }
                for (v, &x) in ws.v.iter_mut().zip(ed) {
                    *v += x * decay;
                }
            }
        }
        // projection operators: I - WpW and the large projection operator (Marey 2010)
        for ((d, w), col) in ws
            .i_wpw
            .as_mut_slice()
            .chunks_exact_mut(n)
            .zip(ws.wpw.as_slice().chunks_exact(n))
            .zip(0..n)
        {
            for r in 0..n {
                d[r] = if r == col { 1.0 - w[r] } else { -w[r] };
            }
        }
        let norm_e = ws.error.norm();
        let (e0, e1b) = (0.1, 0.7);
        let sig = if norm_e > e1b {
            1.0
        } else if norm_e >= e0 {
            1.0 / (1.0 + (-12.0 * ((norm_e - e0) / (e1b - e0)) + 6.0).exp())
        } else {
            0.0
        };
        ws.jte.gemv_tr(1.0, &ws.j1, &ws.error, 0.0);
        let pp = ws.jte.norm_squared();
        // P = sig P_norm_e + (1 - sig) (I - W+W), P_norm_e = I - J1^T e e^T J1 / (e^T J1 J1^T e)
        // (at e^T J1 = 0, where ViSP divides 0 by 0, P_norm_e = I)
        let f = if pp > f64::MIN_POSITIVE { -1.0 / pp } else { 0.0 };
        let jte = ws.jte.as_slice();
        let iw = ws.i_wpw.as_slice();
        for ((pc, iwc), c) in
            ws.p_large.as_mut_slice().chunks_exact_mut(n).zip(iw.chunks_exact(n)).zip(0..n)
        {
            let fc = f * jte[c];
            for r in 0..n {
                let pn = if r == c { 1.0 } else { 0.0 } + fc * jte[r];
                pc[r] = sig * pn + (1.0 - sig) * iwc[r];
            }
        }
        if ws.v.as_slice().iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "control law output" });
        }
        // diagnostics
        let d = &mut self.diagnostics;
        d.iteration += 1;
        d.task_dim = ws.k;
        d.dof = n;
        d.rank = rank;
        // J1 = L ... has rank at most min(k, n, 6)
        let full = ws.k.min(n).min(6);
        d.rank_deficient = rank < full;
        if d.singular_values.len() != ws.pinv.singular_values().len() {
            d.singular_values = ws.pinv.singular_values().clone();
        } else {
            d.singular_values.as_mut_slice().copy_from_slice(ws.pinv.singular_values().as_slice());
        }
        d.condition_number = ws.pinv.condition_number_of(full);
        d.error_sum_square = ws.error.norm_squared();
        d.error_norm = d.error_sum_square.sqrt();
        d.e1_inf_norm = e1_inf;
        d.gain = lambda;
        d.kernel_dim = n - rank;
        self.computed = true;
        Ok(&self.ws.v)
    }

    /// Computes the control law `v = -lambda(||e1||_inf) J1^+ (s - s*)` (ViSP's
    /// `computeControlLaw()`): the camera twist or the joint velocities. At a singular
    /// configuration the dropped directions get no command and the rank drop is reported in
    /// [`ServoTask::diagnostics`]; the result is never NaN (non-finite inputs are errors).
    pub fn compute_control_law(&mut self) -> Result<&DVector<f64>, ServoError> {
        self.law(None)
    }

    /// The law with continuous sequencing at time `t` (ViSP's `computeControlLaw(t)`):
    /// `v = -lambda e1 + lambda e1(0) exp(-mu t)`; `e1(0)` is stored at the first call and
    /// whenever `t = 0`.
    pub fn compute_control_law_at(&mut self, t: f64) -> Result<&DVector<f64>, ServoError> {
        self.law(Some((t, None)))
    }

    /// ViSP's `computeControlLaw(t, e_dot_init)`:
    /// `v = -lambda e1 + (e_dot_init + lambda e1(0)) exp(-mu t)`.
    pub fn compute_control_law_at_with_rate(
        &mut self,
        t: f64,
        e_dot_init: &[f64],
    ) -> Result<&DVector<f64>, ServoError> {
        self.law(Some((t, Some(e_dot_init))))
    }

    /// [`compute_control_law`](Self::compute_control_law) as a camera twist (camera modes with 6
    /// dof only).
    pub fn compute_camera_twist(&mut self) -> Result<Twist, ServoError> {
        let v = self.compute_control_law()?;
        if v.len() != 6 {
            return Err(ServoError::Dimension { what: "camera twist", expected: 6, got: v.len() });
        }
        Ok(Twist::from_column_slice(v.as_slice()))
    }

    /// The last command (after a control law computation).
    pub fn command(&self) -> Result<&DVector<f64>, ServoError> {
        self.require("the command")?;
        Ok(&self.ws.v)
    }

    fn require(&self, what: &'static str) -> Result<(), ServoError> {
        if self.computed { Ok(()) } else { Err(ServoError::NotComputed { what }) }
    }

    /// Adds the feed-forward of an estimate of `de/dt` (the target motion seen in the
    /// features, [6.64], [6.101]-[6.102]): `v -= J1^+ de_dt`. Returns the new command.
    pub fn add_feedforward(&mut self, de_dt: &[f64]) -> Result<&DVector<f64>, ServoError> {
        self.require("add_feedforward")?;
        let ws = &mut self.ws;
        if de_dt.len() != ws.k {
            return Err(ServoError::Dimension {
                what: "de/dt estimate",
                expected: ws.k,
                got: de_dt.len(),
            });
        }
        if de_dt.iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "de/dt estimate" });
        }
        for r in 0..ws.n {
            let mut acc = 0.0;
            for (c, &x) in de_dt.iter().enumerate() {
                acc += ws.j1p[(r, c)] * x;
            }
            ws.v[r] -= acc;
        }
        Ok(&self.ws.v)
    }

    /// The secondary task `(I - W+W) de2dt` (classical projection operator; errors when no dof
    /// is free) or `P de2dt` (large projection operator). ViSP's `secondaryTask(de2dt,
    /// useLargeProjectionOperator)`; `de2dt` is the desired secondary motion, added to the
    /// primary command by the caller.
    pub fn secondary_task(
        &mut self,
        de2dt: &[f64],
        large_projection: bool,
    ) -> Result<&DVector<f64>, ServoError> {
        self.secondary(None, de2dt, large_projection)
    }

    /// `-lambda (I - W+W) e2 + (I - W+W) de2dt`, or with `P` (ViSP's `secondaryTask(e2, de2dt,
    /// ...)`; lambda is the primary task's gain).
    pub fn secondary_task_with_error(
        &mut self,
        e2: &[f64],
        de2dt: &[f64],
        large_projection: bool,
    ) -> Result<&DVector<f64>, ServoError> {
        self.secondary(Some(e2), de2dt, large_projection)
    }

    fn secondary(
        &mut self,
        e2: Option<&[f64]>,
        de2dt: &[f64],
        large: bool,
    ) -> Result<&DVector<f64>, ServoError> {
        self.require("a secondary task")?;
        let n = self.ws.n;
        check_len(de2dt, n, "de2dt")?;
        if let Some(e2) = e2 {
            check_len(e2, n, "e2")?;
        }
        if !large && self.diagnostics.rank == n {
            return Err(ServoError::NoFreeDof { rank: self.diagnostics.rank, dof: n });
        }
        let lambda = self.diagnostics.gain;
        let ws = &mut self.ws;
        for (i, t) in ws.tmp_n.iter_mut().enumerate() {
            *t = de2dt[i] - e2.map_or(0.0, |e| lambda * e[i]);
        }
        let p = if large { &ws.p_large } else { &ws.i_wpw };
        ws.sec.gemv(1.0, p, &ws.tmp_n, 0.0);
        Ok(&self.ws.sec)
    }

    /// ViSP's joint-limit avoidance (`secondaryTaskJointLimitAvoidance`, Marey and Chaumette
    /// 2010) through the large projection operator: for each joint beyond its activation
    /// threshold, `q2 -= lambda_l (1 + lambda_tune) b P g_i` with a sigmoid `lambda_l` and
    /// `b = |dq_i| / |(P g_i)_i|`. Add the result to the primary joint velocities.
    pub fn joint_limit_avoidance(
        &mut self,
        q: &[f64],
        dq: &[f64],
        q_min: &[f64],
        q_max: &[f64],
        params: JointLimitParams,
    ) -> Result<&DVector<f64>, ServoError> {
        self.require("joint limit avoidance")?;
        let n = self.ws.n;
        for (v, w) in [(q, "q"), (dq, "dq"), (q_min, "q_min"), (q_max, "q_max")] {
            check_len(v, n, w)?;
        }
        let JointLimitParams { rho, rho1, lambda_tune } = params;
        let ws = &mut self.ws;
        ws.sec.fill(0.0);
        for i in 0..n {
            let range = q_max[i] - q_min[i];
            let l0_min = q_min[i] + rho * range;
            let l0_max = q_max[i] - rho * range;
            let l1_min = l0_min - rho * rho1 * range;
            let l1_max = l0_max + rho * rho1 * range;
            let g = if q[i] < l0_min {
                -1.0
            } else if q[i] > l0_max {
                1.0
            } else {
                continue;
            };
            // P g_i = g * column i of P
            let pg_ii = g * ws.p_large[(i, i)];
            if pg_ii.abs() <= f64::MIN_POSITIVE {
                continue;
            }
            let b = dq[i].abs() / pg_ii.abs();
            if !(b < 1.0) {
                // a big ratio b: the avoidance is not activated for this joint
                continue;
            }
            let lambda_l = if q[i] < l1_min || q[i] > l1_max {
                1.0
            } else if q[i] >= l0_max && q[i] <= l1_max {
                1.0 / (1.0 + (-12.0 * ((q[i] - l0_max) / (l1_max - l0_max)) + 6.0).exp())
            } else {
                1.0 / (1.0 + (-12.0 * ((q[i] - l0_min) / (l1_min - l0_min)) + 6.0).exp())
            };
            let f = -lambda_l * (1.0 + lambda_tune) * b * g;
            for r in 0..n {
                ws.sec[r] += f * ws.p_large[(r, i)];
            }
        }
        Ok(&self.ws.sec)
    }

    /// The hybrid task law [6.92], [6.97], [6.100]: with `W = J1` (Ker W = Ker L, [6.93]) and
    /// the projector `P = I - W+W`, `e = W+ e1 + P e2` and
    /// `v = -lambda e - (W+ de1/dt + P de2/dt)`, where `e1 = s - s*` ([6.98]: with the task's
    /// choice of L, `W+ e1 = J1+ (s - s*)`), `e2` the secondary task (e.g. the gradient of a
    /// cost) and `de1dt`, `de2dt` the known or estimated time derivatives (None = 0). Call
    /// after a control law computation; returns the new command (the primary one is replaced).
    pub fn hybrid_control_law(
        &mut self,
        e2: &[f64],
        de2dt: Option<&[f64]>,
        de1dt: Option<&[f64]>,
    ) -> Result<&DVector<f64>, ServoError> {
        self.require("the hybrid law")?;
        let n = self.ws.n;
        check_len(e2, n, "e2")?;
        if let Some(d) = de2dt {
            check_len(d, n, "de2/dt")?;
        }
        let lambda = self.diagnostics.gain;
        let ws = &mut self.ws;
        // v = -lambda W+ e1 (already in v) - lambda P e2 - P de2/dt
        for (i, t) in ws.tmp_n.iter_mut().enumerate() {
            *t = -lambda * e2[i] - de2dt.map_or(0.0, |d| d[i]);
        }
        ws.v.gemv(1.0, &ws.i_wpw, &ws.tmp_n, 1.0);
        if let Some(d1) = de1dt {
            return self.add_feedforward(d1);
        }
        Ok(&self.ws.v)
    }

    /// The diagnostics of the last control law computation.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The error `s - s*` (after a control law computation).
    pub fn error(&self) -> &DVector<f64> {
        &self.ws.error
    }

    /// The stacked current features `s`.
    pub fn features(&self) -> &DVector<f64> {
        &self.ws.s
    }

    /// The stacked desired features `s*`.
    pub fn desired_features(&self) -> &DVector<f64> {
        &self.ws.s_star
    }

    /// The interaction matrix `L^` used by the last law (k x 6; camera dof switched off are
    /// zero columns).
    pub fn interaction_matrix(&self) -> &DMatrix<f64> {
        &self.ws.l_hat
    }

    /// The task Jacobian `J1` (k x n).
    pub fn task_jacobian_matrix(&self) -> &DMatrix<f64> {
        &self.ws.j1
    }

    /// The inverse used for `J1` (pseudo-inverse or transpose, n x k).
    pub fn task_jacobian_inverse(&self) -> &DMatrix<f64> {
        &self.ws.j1p
    }

    /// `W+W` (n x n), the projector onto the row space of `J1`.
    pub fn wpw(&self) -> &DMatrix<f64> {
        &self.ws.wpw
    }

    /// The classical projection operator `I - W+W` (n x n).
    pub fn projector(&self) -> &DMatrix<f64> {
        &self.ws.i_wpw
    }

    /// The large projection operator `P` (n x n).
    pub fn large_projector(&self) -> &DMatrix<f64> {
        &self.ws.p_large
    }

    /// `e1 = J1^+ (s - s*)`.
    pub fn e1(&self) -> &DVector<f64> {
        &self.ws.e1
    }
}

/// The gradient `e2 = dh/dq` of the classical joint-limit cost (Marchand and Chaumette's
/// formulation, digest A.14): `h = beta/2 sum_i (q_i - q_i^{max,l})^2` above
/// `q_i^{max,l} = q_max - rho dq_i`, `(q_i - q_i^{min,l})^2` below `q_i^{min,l} = q_min + rho dq_i`,
/// 0 in between (`dq_i = q_max - q_min`, `0 < rho < 1/2`). Use it as `e2` in
/// [`ServoTask::secondary_task_with_error`] (`-lambda (I - W+W) e2`). Joints with infinite
/// limits contribute 0. Writes into `out`.
pub fn joint_limit_gradient(
    q: &[f64],
    q_min: &[f64],
    q_max: &[f64],
    rho: f64,
    beta: f64,
    out: &mut [f64],
) -> Result<(), ServoError> {
    let n = q.len();
    for (v, w) in [(q_min, "q_min"), (q_max, "q_max")] {
        if v.len() != n {
            return Err(ServoError::Dimension { what: w, expected: n, got: v.len() });
        }
    }
    if out.len() != n {
        return Err(ServoError::Dimension {
            what: "joint limit gradient output",
            expected: n,
            got: out.len(),
        });
    }
    if !(rho > 0.0 && rho < 0.5) {
        return Err(ServoError::InvalidParameter {
            name: "rho",
            reason: format!("{rho} not in (0, 1/2)"),
        });
    }
    for i in 0..n {
        let range = q_max[i] - q_min[i];
        out[i] = if !range.is_finite() {
            0.0
        } else if q[i] > q_max[i] - rho * range {
            beta * (q[i] - (q_max[i] - rho * range))
        } else if q[i] < q_min[i] + rho * range {
            beta * (q[i] - (q_min[i] + rho * range))
        } else {
            0.0
        };
    }
    Ok(())
}

fn set_jacobian<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    slot: &mut Option<DMatrix<f64>>,
    j: &Matrix<f64, R, C, S>,
    what: &'static str,
) -> Result<(), ServoError> {
    if j.nrows() != 6 {
        return Err(ServoError::Dimension { what, expected: 6, got: j.nrows() });
    }
    if j.ncols() == 0 {
        return Err(ServoError::Dimension { what, expected: 1, got: 0 });
    }
    if !matches!(slot, Some(m) if m.shape() == j.shape()) {
        *slot = Some(DMatrix::zeros(6, j.ncols()));
    }
    if let Some(m) = slot {
        for c in 0..j.ncols() {
            for r in 0..6 {
                m[(r, c)] = j[(r, c)];
            }
        }
    }
    Ok(())
}

/// `out = alpha a b` for small matrices, without allocating.
fn matmul(out: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert!(b.nrows() == k && out.nrows() == m && out.ncols() == n);
    let (a, b) = (a.as_slice(), b.as_slice());
    let o = out.as_mut_slice();
    for j in 0..n {
        let col = &mut o[j * m..(j + 1) * m];
        col.fill(0.0);
        for p in 0..k {
            let f = alpha * b[j * k + p];
            if f != 0.0 {
                for (x, &y) in col.iter_mut().zip(&a[p * m..(p + 1) * m]) {
                    *x += f * y;
                }
            }
        }
    }
}

fn check_len(v: &[f64], n: usize, what: &'static str) -> Result<(), ServoError> {
    if v.len() != n {
        return Err(ServoError::Dimension { what, expected: n, got: v.len() });
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(ServoError::NonFinite { what });
    }
    Ok(())
}

fn copy_rows(rows: &[Row], sel: Selection, out: &mut DMatrix<f64>, start: usize) {
    let mut r = start;
    for (i, row) in rows.iter().enumerate() {
        if sel.contains(i) {
            for (c, &x) in row.iter().enumerate() {
                out[(r, c)] = x;
            }
            r += 1;
        }
    }
}
