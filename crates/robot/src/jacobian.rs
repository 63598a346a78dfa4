//! The kinematic Jacobian (section 1.3.1.2): `[V; omega] = J(q) qdot`, for any point fixed to the
//! last link and any projection frame.

use nalgebra::{Matrix3, Matrix6xX};

use crate::{KinematicsData, Robot, RobotError};

/// A frame of the robot: where a Jacobian's point sits, or the frame it is projected in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// The world frame R_f (before the base transform Z).
    World,
    /// The robot base frame R_0.
    Base,
    /// Link frame R_j, j = 1..=n (`Link(0)` is the base frame).
    Link(usize),
    /// The tool frame R_E.
    Tool,
}

impl Robot {
    /// The Jacobian of the tool frame (velocity of O_E and angular velocity) projected in
    /// `expressed_in` ([1.29], then the change of projection frame [1.26]). Runs the forward model;
    /// the result is left in `data.jacobian`.
    pub fn jacobian<'d>(
        &self,
        q: &[f64],
        data: &'d mut KinematicsData,
        expressed_in: Frame,
    ) -> Result<&'d Matrix6xX<f64>, RobotError> {
        self.jacobian_of_point(q, data, Frame::Tool, expressed_in)
    }

    /// The Jacobian of the origin of `point`, taken as fixed to the last link, projected in
    /// `expressed_in` ([1.29] and [1.26]; with `point = Link(j)` this is the iJ_{n,j} of [1.30]).
    pub fn jacobian_of_point<'d>(
        &self,
        q: &[f64],
        data: &'d mut KinematicsData,
        point: Frame,
        expressed_in: Frame,
    ) -> Result<&'d Matrix6xX<f64>, RobotError> {
        self.forward_kinematics(q, data)?;
        self.jacobian_from_poses(data, point, expressed_in)?;
        Ok(&data.jacobian)
    }

    /// The Jacobian from the link poses already in `data` (after [`Robot::forward_kinematics`]),
    /// so that one forward pass serves several Jacobians.
    pub fn jacobian_from_poses(
        &self,
        data: &mut KinematicsData,
        point: Frame,
        expressed_in: Frame,
    ) -> Result<(), RobotError> {
        self.check_data(data)?;
        let p = self.frame_rotation_origin(data, point)?.1;
        let projection = self.frame_rotation_origin(data, expressed_in)?.0.transpose();
        let KinematicsData { world_from_link, jacobian, .. } = data;
        for (k, (joint, link)) in self.joints().iter().zip(world_from_link.iter()).enumerate() {
            let m = link.rotation.matrix();
            let a = m.column(2).into_owned();
            // column k of [1.29]: [sigma a + sigmabar a x (p - p_k); sigmabar a]
            let (v, w) = match joint.joint_type {
                crate::JointType::Revolute => (a.cross(&(p - link.translation.vector)), a),
                crate::JointType::Prismatic => (a, nalgebra::Vector3::zeros()),
            };
            let mut column = jacobian.column_mut(k);
            column.fixed_rows_mut::<3>(0).copy_from(&(projection * v));
            column.fixed_rows_mut::<3>(3).copy_from(&(projection * w));
        }
        Ok(())
    }

    /// The rotation (world_R_frame) and origin (in world coordinates) of a frame.
    fn frame_rotation_origin(
        &self,
        data: &KinematicsData,
        frame: Frame,
    ) -> Result<(Matrix3<f64>, nalgebra::Vector3<f64>), RobotError> {
        let pose = match frame {
            Frame::World => return Ok((Matrix3::identity(), nalgebra::Vector3::zeros())),
            Frame::Base => self.base,
            Frame::Link(j) => self.world_from_frame(data, j)?,
            Frame::Tool => data.world_from_tool,
        };
        Ok((*pose.rotation.matrix(), pose.translation.vector))
    }
}
