//! Direct geometric model (DGM, section 1.2.2): `world_from_tool = Z 0T1(q1) ... n-1Tn(qn) E`.

use kinesight_spatial::Pose;
use nalgebra::{Matrix3, Matrix6xX, Rotation3, Translation3, Vector3};

use crate::model::Placement;
use crate::{Robot, RobotError};

/// Per-call workspace of the kinematic models (the "Data" of a model/data split): allocated once
/// per robot by [`Robot::kinematics_data`], then reused so that evaluating the models allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct KinematicsData {
    /// `world_from_link[j-1]` is the pose of frame R_j (j = 1..n) in the world frame, after
    /// the last [`Robot::forward_kinematics`].
    pub world_from_link: Vec<Pose>,
    /// The tool frame R_E in the world frame.
    pub world_from_tool: Pose,
    /// The last Jacobian computed, 6 x n, rows `[v; omega]`.
    pub jacobian: Matrix6xX<f64>,
}

impl Robot {
    /// A workspace sized for this robot.
    pub fn kinematics_data(&self) -> KinematicsData {
        KinematicsData {
            world_from_link: vec![Pose::identity(); self.dof()],
            world_from_tool: Pose::identity(),
            jacobian: Matrix6xX::zeros(self.dof()),
        }
    }

    /// The direct geometric model [1.4]/[1.10]: fills every link frame of `data` and returns
    /// the tool pose `world_from_tool = Z 0Tn(q) E`.
    pub fn forward_kinematics<'d>(
        &self,
        q: &[f64],
        data: &'d mut KinematicsData,
    ) -> Result<&'d Pose, RobotError> {
        self.check_joints(q)?;
        self.check_data(data)?;
        let mut rotation = *self.base.rotation.matrix();
        let mut translation = self.base.translation.vector;
        for ((joint, &qj), out) in self.joints().iter().zip(q).zip(&mut data.world_from_link) {
            // placement: Rot(x, alpha) Trans(x, d), or a general constant transform.
            match joint.placement {
                Placement::RotXTransX { cos_alpha, sin_alpha, d } => {
                    let y = rotation.column(1).into_owned();
                    let z = rotation.column(2).into_owned();
                    if d != 0.0 {
                        translation += rotation.column(0) * d;
                    }
                    rotation.set_column(1, &(y * cos_alpha + z * sin_alpha));
                    rotation.set_column(2, &(z * cos_alpha - y * sin_alpha));
                }
                Placement::General(p) => {
                    translation += rotation * p.translation.vector;
                    rotation *= p.rotation.matrix();
                }
            }
            // motion: Rot(z, theta) Trans(z, r)  [1.3]
            let (theta, r) = joint.theta_r(qj);
            let (s, c) = kinesight_spatial::sin_cos(theta);
            let x = rotation.column(0).into_owned();
            let y = rotation.column(1).into_owned();
            rotation.set_column(0, &(x * c + y * s));
            rotation.set_column(1, &(y * c - x * s));
            if r != 0.0 {
                translation += rotation.column(2) * r;
            }
            *out = pose(&rotation, &translation);
        }
        let flange = pose(&rotation, &translation);
        // Most tables put the tool at the flange; skip the product then (12 comparisons are
        // cheaper than the 36 products).
        data.world_from_tool =
            if self.tool == Pose::identity() { flange } else { flange * self.tool };
        Ok(&data.world_from_tool)
    }

    /// Convenience form of [`Robot::forward_kinematics`] that allocates its own workspace.
    pub fn tool_pose(&self, q: &[f64]) -> Result<Pose, RobotError> {
        let mut data = self.kinematics_data();
        self.forward_kinematics(q, &mut data).copied()
    }

    /// The pose of frame R_j in the world frame for j = 0..=n (0 is the base frame Z), from the
    /// last forward kinematics held in `data`.
    pub fn world_from_frame(&self, data: &KinematicsData, j: usize) -> Result<Pose, RobotError> {
        match j {
            0 => Ok(self.base),
            j if j <= self.dof() => Ok(data.world_from_link[j - 1]),
            index => Err(RobotError::NoSuchFrame { index, links: self.dof() }),
        }
    }

    pub(crate) fn check_data(&self, data: &KinematicsData) -> Result<(), RobotError> {
        if data.world_from_link.len() == self.dof() && data.jacobian.ncols() == self.dof() {
            Ok(())
        } else {
            Err(RobotError::DofMismatch { expected: self.dof(), got: data.world_from_link.len() })
        }
    }
}

#[inline]
fn pose(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> Pose {
    Pose::from_parts(Translation3::from(*translation), Rotation3::from_matrix_unchecked(*rotation))
}
