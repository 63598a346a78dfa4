//! Shared test support: robots and a fixed-step RK4 on the direct dynamic model.

#![allow(dead_code)]

pub mod laws;

use kinesight_robot::{
    DynamicsData, DynamicsOptions, JointDrive, JointType, LinkInertia, MdhParameters, Robot,
};
use kinesight_spatial::Wrench;
use nalgebra::{DVector, Vector3};

/// A 2R arm in a vertical plane (joint axes along world z, gravity along -y), links 1 m,
/// masses 2 and 1 kg at mid-link, rotor inertia 0.01.
pub fn vertical_2r() -> Robot {
    let mut robot = Robot::from_mdh(
        "vertical 2R",
        &[
            (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(0.0, 1.0, 0.0, 0.0)),
        ],
    )
    .with_tool(kinesight_spatial::Pose::translation(1.0, 0.0, 0.0));
    robot.gravity = Vector3::new(0.0, -9.81, 0.0);
    for (j, m) in [(0, 2.0), (1, 1.0)] {
        let joint = &mut robot.joints_mut()[j];
        joint.inertia = LinkInertia::from_mass_com(
            m,
            Vector3::new(0.5, 0.0, 0.0),
            nalgebra::Matrix3::from_diagonal(&Vector3::new(0.001, m / 12.0, m / 12.0)),
        );
        joint.drive = JointDrive::khalil(0.01, 0.0, 0.0);
    }
    robot
}

/// The direct dynamic model's state derivative, the torque from `control` at each stage
/// (a continuous-time controller) or held (`control` returning the same value).
pub struct Rk4 {
    pub data: DynamicsData,
    pub options: DynamicsOptions,
}

impl Rk4 {
    pub fn new(robot: &Robot, options: DynamicsOptions) -> Self {
        Self { data: robot.dynamics_data(), options }
    }

    pub fn accel(
        &mut self,
        robot: &Robot,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        wrench: Option<&Wrench>,
    ) -> DVector<f64> {
        robot
            .forward_dynamics(
                q.as_slice(),
                qd.as_slice(),
                tau.as_slice(),
                wrench,
                self.options,
                &mut self.data,
            )
            .unwrap()
            .clone()
    }

    /// One RK4 step with the torque evaluated by `torque(q, qd)` at every stage.
    pub fn step(
        &mut self,
        robot: &Robot,
        q: &mut DVector<f64>,
        qd: &mut DVector<f64>,
        h: f64,
        mut torque: impl FnMut(&DVector<f64>, &DVector<f64>) -> DVector<f64>,
    ) {
        let t1 = torque(q, qd);
        let a1 = self.accel(robot, q, qd, &t1, None);
        let (q2, v2) = (&*q + qd.clone() * (0.5 * h), &*qd + &a1 * (0.5 * h));
        let t2 = torque(&q2, &v2);
        let a2 = self.accel(robot, &q2, &v2, &t2, None);
        let (q3, v3) = (&*q + &v2 * (0.5 * h), &*qd + &a2 * (0.5 * h));
        let t3 = torque(&q3, &v3);
        let a3 = self.accel(robot, &q3, &v3, &t3, None);
        let (q4, v4) = (&*q + &v3 * h, &*qd + &a3 * h);
        let t4 = torque(&q4, &v4);
        let a4 = self.accel(robot, &q4, &v4, &t4, None);
        *q += (qd.clone() + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        *qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
    }
}
