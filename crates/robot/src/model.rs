//! The robot description: a serial chain of revolute and prismatic joints in the
//! Khalil-Kleinfinger (modified Denavit-Hartenberg) convention, with base frame Z and tool frame E.

use kinesight_spatial::Pose;
use nalgebra::{DMatrix, DVector, Rotation3, Translation3, Vector3};

use crate::RobotError;
use crate::inertia::{JointDrive, LinkInertia};

/// The type of a joint: `sigma = 0` revolute, `sigma = 1` prismatic ([1.2]).
/// (Fixed frames, `sigma = 2`, are folded into the next joint's placement when a chain is built.)
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about z_j; the joint variable is theta_j.
    Revolute,
    /// Translation along z_j; the joint variable is r_j.
    Prismatic,
}

impl JointType {
    /// Khalil's sigma: 0 for revolute, 1 for prismatic.
    pub fn sigma(self) -> u8 {
        match self {
            JointType::Revolute => 0,
            JointType::Prismatic => 1,
        }
    }
}

/// Position limits of one joint (rad or m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest joint value.
    pub lower: f64,
    /// Highest joint value.
    pub upper: f64,
}

impl Limits {
    /// Whether `q` lies within the limits (inclusive).
    #[inline]
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower && q <= self.upper
    }

    /// The middle of the range.
    #[inline]
    pub fn middle(&self) -> f64 {
        0.5 * (self.lower + self.upper)
    }
}

/// Khalil-Kleinfinger parameters of frame j relative to frame j-1 ([1.3], with beta of [1.43]):
/// `j-1Tj = Rot(y, beta) Rot(x, alpha) Trans(x, d) Rot(z, theta) Trans(z, r)`.
/// For a revolute joint `theta` is added to the joint variable (an offset); for a prismatic joint
/// `r` is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MdhParameters {
    /// Rotation about y_{j-1}, used by calibration; nominally 0 ([1.43]).
    pub beta: f64,
    /// Angle from z_{j-1} to z_j about x_{j-1}.
    pub alpha: f64,
    /// Distance from z_{j-1} to z_j along x_{j-1}.
    pub d: f64,
    /// Angle from x_{j-1} to x_j about z_j (constant part).
    pub theta: f64,
    /// Distance from x_{j-1} to x_j along z_j (constant part).
    pub r: f64,
}

impl MdhParameters {
    /// Parameters without beta.
    pub fn new(alpha: f64, d: f64, theta: f64, r: f64) -> Self {
        Self { beta: 0.0, alpha, d, theta, r }
    }

    /// The constant placement `Rot(y, beta) Rot(x, alpha) Trans(x, d)`.
    pub fn placement(&self) -> Pose {
        let rotation = Rotation3::from_axis_angle(&Vector3::y_axis(), self.beta)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.alpha);
        Pose::from_parts(Translation3::from(rotation * Vector3::new(self.d, 0.0, 0.0)), rotation)
    }
}

/// Standard (distal) Denavit-Hartenberg parameters of link j:
/// `j-1Tj = Rot(z, theta) Trans(z, d) Trans(x, a) Rot(x, alpha)`, as in Peter Corke's `RevoluteDH`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DhParameters {
    /// Offset along z_{j-1} (the joint variable of a prismatic joint is added to it).
    pub d: f64,
    /// Link length along x_j.
    pub a: f64,
    /// Link twist about x_j.
    pub alpha: f64,
    /// Angle about z_{j-1} (the joint variable of a revolute joint is added to it).
    pub theta: f64,
}

/// How the constant placement of a joint is evaluated (chosen once, when the joint is built).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Placement {
    /// `Rot(x, alpha) Trans(x, d)`: 12 products instead of a full 3x3 product.
    RotXTransX { cos_alpha: f64, sin_alpha: f64, d: f64 },
    /// Any rigid transform.
    General(Pose),
}

/// One moving joint and the constant transform that precedes it.
///
/// Frame j relative to frame j-1 is `placement * Rot(z, theta_j) * Trans(z, r_j)`, where
/// `theta_j = q + theta` for a revolute joint and `r_j = q + r` for a prismatic one.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// The joint's name.
    pub name: String,
    /// Revolute or prismatic.
    pub joint_type: JointType,
    placement_pose: Pose,
    pub(crate) placement: Placement,
    /// Constant rotation about z_j (the offset of a revolute joint).
    pub theta: f64,
    /// Constant translation along z_j (the offset of a prismatic joint).
    pub r: f64,
    /// Position limits, if any.
    pub limits: Option<Limits>,
    /// The Khalil-Kleinfinger parameters, when the joint was described by them.
    pub mdh: Option<MdhParameters>,
    /// The standard inertial parameters of link j, in R_j about O_j (zero when not described).
    pub inertia: LinkInertia,
    /// Rotor inertia, friction and gear ratio of joint j (zero friction when not described).
    pub drive: JointDrive,
}

impl Joint {
    /// A joint from its Khalil-Kleinfinger parameters [1.3].
    pub fn from_mdh(name: impl Into<String>, joint_type: JointType, p: MdhParameters) -> Self {
        let mut joint = Self::from_placement(name, joint_type, p.placement(), p.theta, p.r);
        if p.beta == 0.0 {
            joint.placement = Placement::RotXTransX {
                cos_alpha: p.alpha.cos(),
                sin_alpha: p.alpha.sin(),
                d: p.d,
            };
        }
        joint.mdh = Some(p);
        joint
    }

    /// A joint after an arbitrary constant placement (URDF joints, folded fixed frames).
    pub fn from_placement(
        name: impl Into<String>,
        joint_type: JointType,
        placement: Pose,
        theta: f64,
        r: f64,
    ) -> Self {
        Self {
            name: name.into(),
            joint_type,
            placement_pose: placement,
            placement: Placement::General(placement),
            theta,
            r,
            limits: None,
            mdh: None,
            inertia: LinkInertia::default(),
            drive: JointDrive { gear_ratio: 1.0, ..JointDrive::default() },
        }
    }

    /// The same joint with position limits.
    pub fn with_limits(mut self, lower: f64, upper: f64) -> Self {
        self.limits = Some(Limits { lower, upper });
        self
    }

    /// The constant transform from frame j-1 to the joint's axis frame, before the joint motion.
    pub fn placement(&self) -> &Pose {
        &self.placement_pose
    }

    /// A copy with `prefix` applied before the placement (folds a fixed frame into this joint).
    pub(crate) fn preceded_by(&self, prefix: &Pose) -> Self {
        let mut joint = Self::from_placement(
            self.name.clone(),
            self.joint_type,
            prefix * self.placement_pose,
            self.theta,
            self.r,
        );
        joint.limits = self.limits;
        joint.inertia = self.inertia;
        joint.drive = self.drive;
        joint
    }

    /// The transform from frame j-1 to frame j at joint value `q` ([1.3]).
    pub fn transform(&self, q: f64) -> Pose {
        let (theta, r) = self.theta_r(q);
        self.placement_pose
            * Pose::from_parts(
                Translation3::new(0.0, 0.0, r),
                Rotation3::from_axis_angle(&Vector3::z_axis(), theta),
            )
    }

    /// (theta_j, r_j) at joint value `q`.
    #[inline]
    pub(crate) fn theta_r(&self, q: f64) -> (f64, f64) {
        match self.joint_type {
            JointType::Revolute => (q + self.theta, self.r),
            JointType::Prismatic => (self.theta, q + self.r),
        }
    }
}

/// The mapping from encoder (motor) readings to joint values: `q = Kc qc + q0` (section 1.2.1).
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderMap {
    /// The (possibly coupled) n x n gain matrix Kc.
    pub kc: DMatrix<f64>,
    /// The offset q0.
    pub q0: DVector<f64>,
}

impl EncoderMap {
    /// Joint values from encoder values: `q = Kc qc + q0`.
    pub fn joints_from_encoders(&self, qc: &[f64]) -> Result<DVector<f64>, RobotError> {
        check_len(self.q0.len(), qc.len())?;
        Ok(&self.kc * DVector::from_column_slice(qc) + &self.q0)
    }

    /// Encoder values from joint values: `qc = Kc^-1 (q - q0)`.
    pub fn encoders_from_joints(&self, q: &[f64]) -> Result<DVector<f64>, RobotError> {
        check_len(self.q0.len(), q.len())?;
        let rhs = DVector::from_column_slice(q) - &self.q0;
        self.kc.clone().lu().solve(&rhs).ok_or_else(|| RobotError::Field {
            path: "<encoder>".into(),
            field: "encoder.kc".into(),
            problem: "the matrix is singular".into(),
        })
    }
}

fn check_len(expected: usize, got: usize) -> Result<(), RobotError> {
    if expected == got { Ok(()) } else { Err(RobotError::DofMismatch { expected, got }) }
}

/// A serial robot: joints 1..n, the base frame `Z` (world_from_base, [1.10]) and the tool frame
/// `E` (flange_from_tool): `world_from_tool = Z * 0Tn(q) * E`.
///
/// This is the constant model; per-call workspaces are [`crate::KinematicsData`].
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The robot's name.
    pub name: String,
    joints: Vec<Joint>,
    /// Z: the robot base frame R0 in the world frame.
    pub base: Pose,
    /// E: the tool frame in the last link's frame Rn.
    pub tool: Pose,
    /// The encoder mapping, if the description gives one.
    pub encoder: Option<EncoderMap>,
    /// Gravity acceleration in the world frame (default `[0, 0, -9.81]`).
    pub gravity: Vector3<f64>,
}

impl Robot {
    /// A robot from its joints, with identity base and tool frames.
    pub fn new(name: impl Into<String>, joints: Vec<Joint>) -> Self {
        Self {
            name: name.into(),
            joints,
            base: Pose::identity(),
            tool: Pose::identity(),
            encoder: None,
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    /// A robot from a Khalil-Kleinfinger table, one row per joint.
    pub fn from_mdh(name: impl Into<String>, rows: &[(JointType, MdhParameters)]) -> Self {
        let joints = rows
            .iter()
            .enumerate()
            .map(|(i, (t, p))| Joint::from_mdh(format!("joint{}", i + 1), *t, *p))
            .collect();
        Self::new(name, joints)
    }

    /// A robot from a standard Denavit-Hartenberg table.
    ///
    /// The chain `prod_j Rot(z, theta_j) Trans(z, d_j) Trans(x, a_j) Rot(x, alpha_j)` is regrouped
    /// exactly into Khalil-Kleinfinger rows (alpha_j, d_j) := (alpha_{j-1}, a_{j-1}),
    /// (theta_j, r_j) := (theta_j, d_j), with the last `Trans(x, a_n) Rot(x, alpha_n)` as the tool
    /// frame. The end-effector pose and base-frame Jacobians are those of the DH table; link frame j
    /// here sits on joint axis j (the DH frame j is this frame times `Trans(x, a_j) Rot(x, alpha_j)`).
    pub fn from_standard_dh(name: impl Into<String>, rows: &[(JointType, DhParameters)]) -> Self {
        let mut previous = (0.0, 0.0);
        let mut mdh = Vec::with_capacity(rows.len());
        for (t, p) in rows {
            mdh.push((*t, MdhParameters::new(previous.0, previous.1, p.theta, p.d)));
            previous = (p.alpha, p.a);
        }
        let mut robot = Self::from_mdh(name, &mdh);
        robot.tool = MdhParameters::new(previous.0, previous.1, 0.0, 0.0).placement();
        robot
    }

    /// The same robot with the base frame Z.
    pub fn with_base(mut self, world_from_base: Pose) -> Self {
        self.base = world_from_base;
        self
    }

    /// The same robot with the tool frame E.
    pub fn with_tool(mut self, flange_from_tool: Pose) -> Self {
        self.tool = flange_from_tool;
        self
    }

    /// Number of joints n.
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joints, 1..n in order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Mutable access to the joints (e.g. to set limits).
    pub fn joints_mut(&mut self) -> &mut [Joint] {
        &mut self.joints
    }

    /// Checks that `q` has one finite value per joint.
    #[inline]
    pub fn check_joints(&self, q: &[f64]) -> Result<(), RobotError> {
        check_len(self.dof(), q.len())?;
        if q.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(RobotError::NonFinite { what: "joint vector" })
        }
    }

    /// Whether every joint value lies within its limits (joints without limits always do).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        self.joints.iter().zip(q).all(|(j, &v)| j.limits.is_none_or(|l| l.contains(v)))
    }

    /// Clamps `q` into the joint limits in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (j, v) in self.joints.iter().zip(q.iter_mut()) {
            if let Some(l) = j.limits {
                *v = v.clamp(l.lower, l.upper);
            }
        }
    }
}
