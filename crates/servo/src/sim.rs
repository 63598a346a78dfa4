//! Feature-level simulators: a free-flying camera with ViSP's `vpSimulatorCamera` semantics and
//! an eye-in-hand arm through the robot models of `kinesight-robot`.

use kinesight_robot::{Frame, KinematicsData, Robot};
use kinesight_spatial::{Pose, Twist, integrate_twist, twist_transform};
use nalgebra::{DMatrix, DVector, Matrix6};

use crate::error::ServoError;

/// ViSP's velocity saturation (`vpRobot::saturateVelocities`): if any `|v_i|` exceeds
/// `max_i`, every component is scaled by the one common factor `min_i(max_i / |v_i|)`, so the
/// direction of the command is kept. Returns the factor (1 when nothing saturates).
pub fn saturate_velocities(v: &mut [f64], max: &[f64]) -> f64 {
    let mut scale = 1.0f64;
    for (x, m) in v.iter().zip(max) {
        let (a, m) = (x.abs(), m.abs());
        if a > m {
            scale = scale.min(m / a);
        }
    }
    if scale < 1.0 {
        v.iter_mut().for_each(|x| *x *= scale);
    }
    scale
}

/// A free-flying camera (ViSP's `vpSimulatorCamera`): a camera twist `v` (camera frame) is
/// saturated by one common factor (1 m/s, 90 deg/s by default) and applied for `dt` (0.04 s)
/// through the SE(3) exponential: `world_from_camera <- world_from_camera exp(v dt)`.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeFlyingCamera {
    /// The camera pose in the world (ViSP's `wMc`).
    pub world_from_camera: Pose,
    /// Sampling period (s).
    pub dt: f64,
    /// Largest linear velocity component (m/s).
    pub max_linear: f64,
    /// Largest angular velocity component (rad/s).
    pub max_angular: f64,
}

impl FreeFlyingCamera {
    /// ViSP's defaults: dt = 0.04 s, 1 m/s, 90 deg/s.
    pub fn new(world_from_camera: Pose) -> Self {
        Self { world_from_camera, dt: 0.04, max_linear: 1.0, max_angular: 90f64.to_radians() }
    }

    /// Applies the camera twist for one period; returns the twist actually applied.
    pub fn apply(&mut self, v: &Twist) -> Result<Twist, ServoError> {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "camera twist" });
        }
        let mut sat = *v;
        let m = [
            self.max_linear,
            self.max_linear,
            self.max_linear,
            self.max_angular,
            self.max_angular,
            self.max_angular,
        ];
        saturate_velocities(sat.as_mut_slice(), &m);
        self.world_from_camera = integrate_twist(&self.world_from_camera, &sat, self.dt);
        Ok(sat)
    }

    /// The camera pose in the world.
    pub fn position(&self) -> &Pose {
        &self.world_from_camera
    }
}

/// An eye-in-hand arm: a camera rigidly mounted on the tool frame of a robot of
/// `kinesight-robot`, driven by joint velocities (integrated by Euler steps of `dt`, optionally
/// saturated by one common factor). Provides `eJe` (the Jacobian expressed in the tool frame)
/// and `cVe` for [`crate::ControlMode::EyeInHandJoint`] ([6.5]).
#[derive(Debug, Clone)]
pub struct ArmCamera {
    robot: Robot,
    data: KinematicsData,
    q: DVector<f64>,
    ee_from_camera: Pose,
    /// Sampling period (s).
    pub dt: f64,
    /// Optional joint velocity limits (common-factor saturation).
    pub max_joint_velocity: Option<Vec<f64>>,
    jacobian: DMatrix<f64>,
}

impl ArmCamera {
    /// A camera at `ee_from_camera` on the tool frame of `robot`, at joint values `q0`.
    pub fn new(
        robot: Robot,
        q0: &[f64],
        ee_from_camera: Pose,
        dt: f64,
    ) -> Result<Self, ServoError> {
        robot.check_joints(q0)?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(ServoError::InvalidParameter {
                name: "dt",
                reason: format!("{dt} must be > 0"),
            });
        }
        let data = robot.kinematics_data();
        let n = robot.dof();
        Ok(Self {
            jacobian: DMatrix::zeros(6, n),
            robot,
            data,
            q: DVector::from_column_slice(q0),
            ee_from_camera,
            dt,
            max_joint_velocity: None,
        })
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The joint values.
    pub fn joints(&self) -> &DVector<f64> {
        &self.q
    }

    /// The camera pose in the world: `world_from_tool(q) * ee_from_camera`.
    pub fn world_from_camera(&mut self) -> Result<Pose, ServoError> {
        let t = *self.robot.forward_kinematics(self.q.as_slice(), &mut self.data)?;
        Ok(t * self.ee_from_camera)
    }

    /// `cVe = twist_transform(camera_from_ee)` [6.6].
    pub fn camera_from_ee_twist(&self) -> Matrix6<f64> {
        twist_transform(&self.ee_from_camera.inverse())
    }

    /// `eJe`: the tool-frame Jacobian (velocity of the tool origin and angular velocity, both
    /// in the tool frame) at the current joints (6 x n).
    pub fn ee_jacobian(&mut self) -> Result<&DMatrix<f64>, ServoError> {
        let j = self.robot.jacobian(self.q.as_slice(), &mut self.data, Frame::Tool)?;
        self.jacobian.copy_from(j);
        Ok(&self.jacobian)
    }

    /// Applies joint velocities for one period (saturated if limits are set); returns the
    /// saturation factor.
    pub fn apply(&mut self, qdot: &DVector<f64>) -> Result<f64, ServoError> {
        let n = self.q.len();
        if qdot.len() != n {
            return Err(ServoError::Dimension {
                what: "joint velocities",
                expected: n,
                got: qdot.len(),
            });
        }
        if qdot.iter().any(|x| !x.is_finite()) {
            return Err(ServoError::NonFinite { what: "joint velocities" });
        }
        let mut scale = 1.0f64;
        if let Some(max) = &self.max_joint_velocity {
            for (x, m) in qdot.iter().zip(max) {
                if x.abs() > m.abs() {
                    scale = scale.min(m.abs() / x.abs());
                }
            }
        }
        self.q.axpy(self.dt * scale, qdot, 1.0);
        Ok(scale)
    }

    /// The joint limits `(q_min, q_max)` of the robot (infinite where a joint has none).
    pub fn joint_limits(&self) -> (Vec<f64>, Vec<f64>) {
        self.robot
            .joints()
            .iter()
            .map(|j| j.limits.map_or((f64::NEG_INFINITY, f64::INFINITY), |l| (l.lower, l.upper)))
            .unzip()
    }
}
