//! A serial robot's links from its forward model.

use kinesight_robot::{KinematicsData, Robot};
use nalgebra::Point3;
use rerun::EntityPath;

use crate::error::VizError;
use crate::geometry::to_rerun_point;
use crate::recording::{Color, Recording};

/// Logs a robot at `ROOT`: `ROOT/base` (static), `ROOT/link_<j>` (j = 1..n) and `ROOT/tool`
/// (their world poses from the direct geometric model [1.10] `world_from_tool = Z 0T1(q1) ...
/// n-1Tn(qn) E`) and `ROOT/skeleton`, a polyline through the base, link and tool origins.
///
/// The model's workspace, the entity paths and the skeleton's buffer are made once, so logging
/// a configuration costs the forward kinematics and the rerun messages only.
#[derive(Debug, Clone)]
pub struct RobotView {
    model: Robot,
    data: KinematicsData,
    base: EntityPath,
    links: Vec<EntityPath>,
    tool: EntityPath,
    skeleton_path: EntityPath,
    skeleton: Vec<[f32; 3]>,
}

impl RobotView {
    /// A view of `model` under the entity `root` (e.g. `world/robot`).
    pub fn new(root: &str, model: &Robot) -> Self {
        let root = root.trim_end_matches('/');
        Self {
            model: model.clone(),
            data: model.kinematics_data(),
            base: EntityPath::from(format!("{root}/base")),
            links: (1..=model.dof())
                .map(|j| EntityPath::from(format!("{root}/link_{j}")))
                .collect(),
            tool: EntityPath::from(format!("{root}/tool")),
            skeleton_path: EntityPath::from(format!("{root}/skeleton")),
            skeleton: Vec::with_capacity(model.dof() + 2),
        }
    }

    /// The robot model.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// The entity path of link frame `j` (1..=n).
    pub fn link_path(&self, j: usize) -> Option<&EntityPath> {
        j.checked_sub(1).and_then(|i| self.links.get(i))
    }

    /// What does not change: the base pose and axes on every frame (`axis_length` m).
    pub fn log_static(&self, rec: &Recording, axis_length: f64) -> Result<(), VizError> {
        rec.log_pose_static(self.base.clone(), &self.model.base)?;
        rec.log_axes(self.base.clone(), axis_length)?;
        for link in &self.links {
            rec.log_axes(link.clone(), 0.5 * axis_length)?;
        }
        rec.log_axes(self.tool.clone(), axis_length)
    }

    /// Computes the forward model at `q` and updates the skeleton (no logging).
    pub fn update(&mut self, q: &[f64]) -> Result<(), VizError> {
        self.model.forward_kinematics(q, &mut self.data)?;
        self.skeleton.clear();
        self.skeleton.push(to_rerun_point(&Point3::from(self.model.base.translation.vector)));
        for pose in &self.data.world_from_link {
            self.skeleton.push(to_rerun_point(&Point3::from(pose.translation.vector)));
        }
        self.skeleton
            .push(to_rerun_point(&Point3::from(self.data.world_from_tool.translation.vector)));
        Ok(())
    }

    /// The workspace of the last [`RobotView::update`]: every link's world pose and the tool's.
    pub fn kinematics(&self) -> &KinematicsData {
        &self.data
    }

    /// The skeleton of the last [`RobotView::update`]: base origin, link origins 1..n, tool
    /// origin (world, m).
    pub fn skeleton(&self) -> &[[f32; 3]] {
        &self.skeleton
    }

    /// Logs the robot at joint positions `q` (at the recording's current time).
    pub fn log(&mut self, rec: &Recording, q: &[f64]) -> Result<(), VizError> {
        self.update(q)?;
        for (path, pose) in self.links.iter().zip(&self.data.world_from_link) {
            rec.log_pose(path.clone(), pose)?;
        }
        rec.log_pose(self.tool.clone(), &self.data.world_from_tool)?;
        rec.log_polylines3d(self.skeleton_path.clone(), [self.skeleton.as_slice()], Color::ROBOT)
    }
}
