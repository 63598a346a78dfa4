//! The complete geometric parameter set of Table 1.2 and the complete direct geometric model.
//!
//! The chain is written as frames -1 (world), 0, 1, ..., n, n+1 (tool); each frame k is reached
//! from frame k-1 by ([1.43])
//!
//! ```text
//! k-1Tk = Rot(y, beta_k) Rot(x, alpha_k) Trans(x, d_k) Rot(z, theta_k) Trans(z, r_k)
//! ```
//!
//! with the joint variable added to `theta_k` (revolute) or `r_k` (prismatic).
//!
//! * Frame 0 carries the first half of the base transform Z [1.44]: `Rot(z, gamma_z) Trans(z, b_z)`.
//! * When joint 1 has `alpha_1 = d_1 = beta_1 = 0` (the usual case), the second half of Z is merged
//!   with joint 1 ([1.45]): frame 1 has `alpha_z, d_z, theta_1' = theta_1 + theta_z,
//!   r_1' = r_1 + r_z, beta_1`. Otherwise a fixed frame (`alpha_z, d_z, theta_z, r_z, beta_z`)
//!   precedes joint 1 (`alpha_1, d_1, theta_1, r_1, beta_1`).
//! * The first half of the tool transform E [1.46], `Rot(z, gamma_e) Trans(z, b_e)`, is merged
//!   with joint n ([1.47]): `theta_n' = theta_n + gamma_e`, `r_n' = r_n + b_e`; frame n+1 has
//!   `alpha_E, d_E, theta_E, r_E, beta_{n+1}`.
//!
//! The parameter vector lists, frame by frame, `alpha, d, theta, r` of each frame (frame 0 has only
//! `theta_0 = gamma_z` and `r_0 = b_z`), then every `beta` in frame order: the beta columns come
//! last, as the identifiability analysis wants (section 1.4.4.2.1, pitfall P6). For a 6-joint robot
//! with the merged base this is `gamma_z, b_z, alpha_z, d_z, theta1', r1', alpha2, d2, theta2, r2,
//! ..., alpha6, d6, theta6', r6', alpha_E, d_E, theta_E, r_E, beta1, ..., beta7`: 37 parameters.

use kinesight_robot::{Joint, JointType, MdhParameters, Robot};
use kinesight_spatial::Pose;
use nalgebra::{DVector, Matrix3, Rotation3, Translation3, Vector3};

use super::CalibrationError;

/// What a geometric parameter is: one of the five elementary motions of [1.43].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParameterKind {
    /// Rotation about x_{k-1} (rad).
    Alpha,
    /// Translation along x_{k-1} (m).
    D,
    /// Rotation about z_k (rad).
    Theta,
    /// Translation along z_k (m).
    R,
    /// Rotation about y_{k-1} (rad), Hayati's parameter; nominally 0.
    Beta,
}

impl ParameterKind {
    /// Whether the parameter is an angle (rad) rather than a length (m).
    pub fn is_angle(self) -> bool {
        matches!(self, ParameterKind::Alpha | ParameterKind::Theta | ParameterKind::Beta)
    }
}

/// One parameter of the complete model.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Its name, e.g. `gamma_z`, `theta1'`, `beta2`, `d_E`.
    pub name: String,
    /// The elementary motion it describes.
    pub kind: ParameterKind,
    /// The chain frame it belongs to (0 = frame 0 of Table 1.2; see [`CalibrationModel::frames`]).
    pub frame: usize,
}

/// One frame of the complete chain: which parameters it has (indices into the parameter vector)
/// and which joint, if any, moves it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameParameters {
    /// Index of `beta`, if the frame has one.
    pub beta: Option<usize>,
    /// Index of `alpha`.
    pub alpha: Option<usize>,
    /// Index of `d`.
    pub d: Option<usize>,
    /// Index of `theta`.
    pub theta: Option<usize>,
    /// Index of `r`.
    pub r: Option<usize>,
    /// The joint (0-based) whose variable is added to theta (revolute) or r (prismatic).
    pub joint: Option<(usize, JointType)>,
}

/// The five values of one frame at a parameter vector (absent parameters are 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct FrameValues {
    pub beta: f64,
    pub alpha: f64,
    pub d: f64,
    pub theta: f64,
    pub r: f64,
}

/// The six parameters of a base or tool transform in the form of [1.44]/[1.46]:
/// `Rot(z, gamma) Trans(z, b) Rot(x, alpha) Trans(x, d) Rot(z, theta) Trans(z, r)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SixParameters {
    /// Rotation about the first z axis (rad).
    pub gamma: f64,
    /// Translation along the first z axis (m).
    pub b: f64,
    /// Rotation about the intermediate x axis (rad).
    pub alpha: f64,
    /// Translation along the intermediate x axis (m).
    pub d: f64,
    /// Rotation about the final z axis (rad).
    pub theta: f64,
    /// Translation along the final z axis (m).
    pub r: f64,
}

/// Below this |sin(alpha)| the decomposition takes alpha = 0 (or pi) exactly.
const SIN_ALPHA_SNAP: f64 = 1e-9;
/// The largest reconstruction error accepted by the decomposition.
const DECOMPOSITION_TOLERANCE: f64 = 1e-9;

impl SixParameters {
    /// The transform `Rot(z, gamma) Trans(z, b) Rot(x, alpha) Trans(x, d) Rot(z, theta) Trans(z, r)`.
    pub fn pose(&self) -> Pose {
        elementary(0.0, 0.0, 0.0, self.gamma, self.b)
            * elementary(0.0, self.alpha, self.d, self.theta, self.r)
    }

    /// Writes a rigid transform in the 6-parameter form.
    ///
    /// The rotation is `Rot(z, gamma) Rot(x, alpha) Rot(z, theta)` with alpha in [0, pi]; the
    /// translation `b z + d x' + r z''` then follows. When z'' is parallel to z (|sin alpha| below
    /// 1e-9) alpha is taken as 0 or pi exactly and gamma is chosen so that x' points along the
    /// horizontal part of the translation. An alpha close to (but not at) 0 gives a large r: the
    /// parametrisation is then ill-conditioned, as for nearly parallel joint axes.
    pub fn from_pose(pose: &Pose, which: &'static str) -> Result<Self, CalibrationError> {
        let m = pose.rotation.matrix();
        let t = pose.translation.vector;
        if m.iter().chain(t.iter()).any(|v| !v.is_finite()) {
            return Err(CalibrationError::NonFinite { what: format!("the {which} transform") });
        }
        let sin_alpha = m[(0, 2)].hypot(m[(1, 2)]);
        let p = if sin_alpha < SIN_ALPHA_SNAP {
            let flipped = m[(2, 2)] < 0.0;
            let alpha = if flipped { std::f64::consts::PI } else { 0.0 };
            let horizontal = t.x.hypot(t.y);
            let (gamma, d) =
                if horizontal > 0.0 { (t.y.atan2(t.x), horizontal) } else { (0.0, 0.0) };
            let yaw = m[(1, 0)].atan2(m[(0, 0)]);
            let theta = if flipped { gamma - yaw } else { yaw - gamma };
            Self { gamma, b: t.z, alpha, d, theta, r: 0.0 }
        } else {
            let gamma = m[(0, 2)].atan2(-m[(1, 2)]);
            let theta = m[(2, 0)].atan2(m[(2, 1)]);
            let alpha = sin_alpha.atan2(m[(2, 2)]);
            let (sg, cg) = gamma.sin_cos();
            let x1 = Vector3::new(cg, sg, 0.0);
            let y1 = Vector3::new(-sg, cg, 0.0);
            // t = b z + d x' + r z'', with z'' . y' = -sin(alpha) and z'' . x' = 0
            let r = -t.dot(&y1) / sin_alpha;
            let d = t.dot(&x1);
            let b = t.z - r * alpha.cos();
            Self { gamma, b, alpha, d, theta, r }
        };
        let back = p.pose();
        let error = (back.translation.vector - t).norm() + (back.rotation.matrix() - m).norm();
        if error > DECOMPOSITION_TOLERANCE {
            return Err(CalibrationError::Decomposition {
                which,
                problem: format!("reconstruction error {error:.3e}"),
            });
        }
        Ok(p)
    }
}

/// `Rot(y, beta) Rot(x, alpha) Trans(x, d) Rot(z, theta) Trans(z, r)` [1.43].
pub(crate) fn elementary(beta: f64, alpha: f64, d: f64, theta: f64, r: f64) -> Pose {
    let rotation = Rotation3::from_axis_angle(&Vector3::y_axis(), beta)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), alpha);
    let placement =
        Pose::from_parts(Translation3::from(rotation * Vector3::new(d, 0.0, 0.0)), rotation);
    placement
        * Pose::from_parts(
            Translation3::new(0.0, 0.0, r),
            Rotation3::from_axis_angle(&Vector3::z_axis(), theta),
        )
}

/// The complete geometric model of a serial robot for calibration (Table 1.2): the parameter
/// list with names, the nominal values, and what is needed to rebuild a [`Robot`] for any
/// parameter vector.
#[derive(Debug, Clone)]
pub struct CalibrationModel {
    nominal_robot: Robot,
    parameters: Vec<Parameter>,
    nominal: DVector<f64>,
    frames: Vec<FrameParameters>,
    base: SixParameters,
    tool: SixParameters,
    merged_base: bool,
}

/// Builds the parameter list and the frames in the documented order.
struct Builder {
    parameters: Vec<Parameter>,
    values: Vec<f64>,
    betas: Vec<(String, usize, f64)>,
    frames: Vec<FrameParameters>,
}

impl Builder {
    fn push(&mut self, name: String, kind: ParameterKind, value: f64) -> Option<usize> {
        let frame = self.frames.len();
        self.parameters.push(Parameter { name, kind, frame });
        self.values.push(value);
        Some(self.parameters.len() - 1)
    }

    /// Adds a frame with alpha, d, theta, r (and a beta, numbered later).
    fn frame(
        &mut self,
        names: [String; 5],
        values: FrameValues,
        joint: Option<(usize, JointType)>,
    ) {
        let [beta, alpha, d, theta, r] = names;
        let f = FrameParameters {
            beta: None,
            alpha: self.push(alpha, ParameterKind::Alpha, values.alpha),
            d: self.push(d, ParameterKind::D, values.d),
            theta: self.push(theta, ParameterKind::Theta, values.theta),
            r: self.push(r, ParameterKind::R, values.r),
            joint,
        };
        self.betas.push((beta, self.frames.len(), values.beta));
        self.frames.push(f);
    }
}

impl CalibrationModel {
    /// The complete model of `robot`, with its base `robot.base` (Z) and tool `robot.tool` (E)
    /// written in the 6-parameter forms [1.44]/[1.46] and merged per [1.45]/[1.47].
    ///
    /// Every joint must carry Khalil-Kleinfinger parameters (`Joint::mdh`); the nominal betas may
    /// be nonzero (the differential model uses the exact intermediate axes).
    ///
    /// A base (or tool) whose two z axes are parallel with no x offset, e.g. the identity, is
    /// representable but degenerate: its 6-parameter form then has no parameter for a translation
    /// along y (Table 1.2 has no beta or d in row 0), so one base (tool) direction is not
    /// identifiable. The RX-90's full-pose rank is 30 with a generic Z and E and 28 with identity
    /// ones; measure the base and tool placement roughly first and give it as the nominal.
    pub fn new(robot: &Robot) -> Result<Self, CalibrationError> {
        let n = robot.dof();
        if n == 0 {
            return Err(CalibrationError::NoJoints);
        }
        let mut mdh = Vec::with_capacity(n);
        for (j, joint) in robot.joints().iter().enumerate() {
            let p = joint.mdh.ok_or_else(|| CalibrationError::NotMdh {
                joint: j + 1,
                name: joint.name.clone(),
            })?;
            if ![p.beta, p.alpha, p.d, p.theta, p.r].iter().all(|v| v.is_finite()) {
                return Err(CalibrationError::NonFinite {
                    what: format!("the parameters of joint {} (`{}`)", j + 1, joint.name),
                });
            }
            mdh.push((joint.joint_type, p));
        }
        let base = SixParameters::from_pose(&robot.base, "base")?;
        let tool = SixParameters::from_pose(&robot.tool, "tool")?;
        let p1 = mdh[0].1;
        let merged_base = p1.alpha == 0.0 && p1.d == 0.0 && p1.beta == 0.0;

        let mut b = Builder {
            parameters: Vec::new(),
            values: Vec::new(),
            betas: Vec::new(),
            frames: Vec::new(),
        };
        // frame 0: Rot(z, gamma_z) Trans(z, b_z)  [1.45]
        let f0 = FrameParameters {
            theta: b.push("gamma_z".into(), ParameterKind::Theta, base.gamma),
            r: b.push("b_z".into(), ParameterKind::R, base.b),
            ..FrameParameters::default()
        };
        b.frames.push(f0);
        if !merged_base {
            b.frame(
                ["beta_z", "alpha_z", "d_z", "theta_z", "r_z"].map(String::from),
                FrameValues {
                    beta: 0.0,
                    alpha: base.alpha,
                    d: base.d,
                    theta: base.theta,
                    r: base.r,
                },
                None,
            );
        }
        for (j, (joint_type, p)) in mdh.iter().enumerate() {
            let k = j + 1;
            let mut values =
                FrameValues { beta: p.beta, alpha: p.alpha, d: p.d, theta: p.theta, r: p.r };
            let mut names = [
                format!("beta{k}"),
                format!("alpha{k}"),
                format!("d{k}"),
                format!("theta{k}"),
                format!("r{k}"),
            ];
            let mut primed = false;
            if j == 0 && merged_base {
                values.alpha = base.alpha;
                values.d = base.d;
                values.theta += base.theta;
                values.r += base.r;
                names[1] = "alpha_z".into();
                names[2] = "d_z".into();
                primed = true;
            }
            if j == n - 1 {
                values.theta += tool.gamma;
                values.r += tool.b;
                primed = true;
            }
            if primed {
                names[3].push('\'');
                names[4].push('\'');
            }
            b.frame(names, values, Some((j, *joint_type)));
        }
        b.frame(
            [
                format!("beta{}", n + 1),
                "alpha_E".into(),
                "d_E".into(),
                "theta_E".into(),
                "r_E".into(),
            ],
            FrameValues { beta: 0.0, alpha: tool.alpha, d: tool.d, theta: tool.theta, r: tool.r },
            None,
        );
        // the betas last, in frame order
        let betas = std::mem::take(&mut b.betas);
        for (name, frame, beta) in betas {
            b.parameters.push(Parameter { name, kind: ParameterKind::Beta, frame });
            b.values.push(beta);
            b.frames[frame].beta = Some(b.parameters.len() - 1);
        }
        Ok(Self {
            nominal_robot: robot.clone(),
            parameters: b.parameters,
            nominal: DVector::from_vec(b.values),
            frames: b.frames,
            base,
            tool,
            merged_base,
        })
    }

    /// Number of parameters N_par (5n + 7 with the merged base: 37 for a 6-joint robot).
    pub fn len(&self) -> usize {
        self.parameters.len()
    }

    /// Whether the model has no parameters (never: a model has at least one joint).
    pub fn is_empty(&self) -> bool {
        self.parameters.is_empty()
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.nominal_robot.dof()
    }

    /// The parameters, in the order of the parameter vector.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// The parameters' names, in order.
    pub fn names(&self) -> Vec<&str> {
        self.parameters.iter().map(|p| p.name.as_str()).collect()
    }

    /// The index of the parameter called `name`, if any.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// The nominal parameter vector xi.
    pub fn nominal(&self) -> &DVector<f64> {
        &self.nominal
    }

    /// The nominal robot the model was built from.
    pub fn nominal_robot(&self) -> &Robot {
        &self.nominal_robot
    }

    /// The chain frames 0..=n+1 (n+2 of them with the merged base, else n+3 with the fixed frame
    /// of Z's second half after frame 0).
    pub fn frames(&self) -> &[FrameParameters] {
        &self.frames
    }

    /// The nominal base transform in the 6-parameter form [1.44].
    pub fn nominal_base(&self) -> &SixParameters {
        &self.base
    }

    /// The nominal tool transform in the 6-parameter form [1.46].
    pub fn nominal_tool(&self) -> &SixParameters {
        &self.tool
    }

    /// Whether Z's second half is merged with joint 1 ([1.45], joint 1 has alpha = d = beta = 0).
    pub fn base_merged(&self) -> bool {
        self.merged_base
    }

    /// Checks a parameter vector: length and finiteness.
    pub fn check_parameters(&self, xi: &DVector<f64>) -> Result<(), CalibrationError> {
        if xi.len() != self.len() {
            return Err(CalibrationError::ParameterCount { expected: self.len(), got: xi.len() });
        }
        if let Some(i) = xi.iter().position(|v| !v.is_finite()) {
            return Err(CalibrationError::NonFinite {
                what: format!("the parameter vector (at `{}`)", self.parameters[i].name),
            });
        }
        Ok(())
    }

    /// The values of frame `k` at `xi` (absent parameters are 0).
    pub(crate) fn frame_values(&self, xi: &DVector<f64>, k: usize) -> FrameValues {
        let f = &self.frames[k];
        let get = |i: Option<usize>| i.map_or(0.0, |i| xi[i]);
        FrameValues {
            beta: get(f.beta),
            alpha: get(f.alpha),
            d: get(f.d),
            theta: get(f.theta),
            r: get(f.r),
        }
    }

    /// The complete direct geometric model [1.42]: `world_from_tool = Z 0Tn(q) E` at parameters
    /// `xi` (frame -1 is the world frame).
    pub fn pose(&self, xi: &DVector<f64>, q: &[f64]) -> Result<Pose, CalibrationError> {
        self.check_parameters(xi)?;
        self.nominal_robot.check_joints(q)?;
        let mut pose = Pose::identity();
        for k in 0..self.frames.len() {
            let v = self.frame_values(xi, k);
            let (theta, r) = with_joint(&self.frames[k], v, q);
            pose *= elementary(v.beta, v.alpha, v.d, theta, r);
        }
        Ok(pose)
    }

    /// The robot of parameters `xi`: joints with their nominal names, types and limits, the base
    /// Z and the tool E rebuilt from the 6-parameter forms. Its `tool_pose(q)` equals
    /// [`CalibrationModel::pose`]`(xi, q)`.
    ///
    /// The merged parameters are split with the nominal values: joint 1 gets the offsets
    /// `theta1' - theta_z` and `r1' - r_z` (nominal theta_z, r_z), joint n `theta_n' - gamma_e`
    /// and `r_n' - b_e`, so that the identified robot's base, tool and joint offsets stay close to
    /// the nominal ones; beta_1 (of the merged base) goes into Z, beta_{n+1} into E.
    pub fn to_robot(&self, xi: &DVector<f64>) -> Result<Robot, CalibrationError> {
        self.check_parameters(xi)?;
        let n = self.dof();
        let v0 = self.frame_values(xi, 0);
        let mut base = elementary(0.0, 0.0, 0.0, v0.theta, v0.r);
        let first_joint_frame = if self.merged_base { 1 } else { 2 };
        if self.merged_base {
            let v1 = self.frame_values(xi, 1);
            base *= elementary(v1.beta, v1.alpha, v1.d, self.base.theta, self.base.r);
        } else {
            let v = self.frame_values(xi, 1);
            base *= elementary(v.beta, v.alpha, v.d, v.theta, v.r);
        }
        let mut joints = Vec::with_capacity(n);
        for (j, nominal) in self.nominal_robot.joints().iter().enumerate() {
            let v = self.frame_values(xi, first_joint_frame + j);
            let mut p =
                MdhParameters { beta: v.beta, alpha: v.alpha, d: v.d, theta: v.theta, r: v.r };
            if j == 0 && self.merged_base {
                p.beta = 0.0;
                p.alpha = 0.0;
                p.d = 0.0;
                p.theta -= self.base.theta;
                p.r -= self.base.r;
            }
            if j == n - 1 {
                p.theta -= self.tool.gamma;
                p.r -= self.tool.b;
            }
            let mut joint = Joint::from_mdh(nominal.name.clone(), nominal.joint_type, p);
            joint.limits = nominal.limits;
            joints.push(joint);
        }
        let ve = self.frame_values(xi, self.frames.len() - 1);
        let tool = elementary(0.0, 0.0, 0.0, self.tool.gamma, self.tool.b)
            * elementary(ve.beta, ve.alpha, ve.d, ve.theta, ve.r);
        let mut robot =
            Robot::new(self.nominal_robot.name.clone(), joints).with_base(base).with_tool(tool);
        robot.encoder = self.nominal_robot.encoder.clone();
        Ok(robot)
    }
}

/// (theta, r) of a frame with the joint variable added.
#[inline]
pub(crate) fn with_joint(frame: &FrameParameters, v: FrameValues, q: &[f64]) -> (f64, f64) {
    match frame.joint {
        Some((j, JointType::Revolute)) => (v.theta + q[j], v.r),
        Some((j, JointType::Prismatic)) => (v.theta, v.r + q[j]),
        None => (v.theta, v.r),
    }
}

/// `Rot(y, a)` and friends as 3x3 matrices (used by the differential model's forward pass).
#[inline]
pub(crate) fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// `Rot(x, a)` as a 3x3 matrix.
#[inline]
pub(crate) fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// `Rot(z, a)` as a 3x3 matrix.
#[inline]
pub(crate) fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
