//! Inverse dynamics by the modified (Khalil-Kleinfinger) Newton-Euler recursion, projected in
//! the link frames ([1.124]-[1.134]).

use kinesight_spatial::Wrench;
use nalgebra::{DVector, Vector3};

use super::joint_component;
use crate::{DynamicsData, DynamicsOptions, Robot, RobotError};

impl Robot {
    /// The inverse dynamic model [1.87]: joint torques
    /// `Gamma = A(q) qdd + C(q, qd) qd + Q(q) + friction + J^T f_e`, with the terms `options` selects. `tool_wrench` is the wrench the
    /// tool exerts on the environment, in the tool frame about the tool origin ([1.111]).
    pub fn inverse_dynamics<'d>(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tool_wrench: Option<&Wrench>,
        options: DynamicsOptions,
        data: &'d mut DynamicsData,
    ) -> Result<&'d DVector<f64>, RobotError> {
        self.check_state(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let gravity = self.gravity_for(options);
        let wrench = tool_wrench.map(|w| self.tool_wrench_in_last_frame(w));
        self.newton_euler(qd, Some(qdd), &gravity, wrench, options, data);
        Ok(&data.tau)
    }

    /// The gravity torques Q(q) [1.95]: the inverse dynamics at rest, without friction.
    pub fn gravity_torques<'d>(
        &self,
        q: &[f64],
        data: &'d mut DynamicsData,
    ) -> Result<&'d DVector<f64>, RobotError> {
        self.check_state(&[("q", q)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        self.newton_euler_at_rest(&self.base_gravity(), data);
        Ok(&data.tau)
    }

    /// The bias torques `C(q, qd) qd + Q(q)` (+ friction if `options.friction`): the inverse
    /// dynamics at zero acceleration, as direct dynamics needs them.
    pub fn bias_torques<'d>(
        &self,
        q: &[f64],
        qd: &[f64],
        options: DynamicsOptions,
        data: &'d mut DynamicsData,
    ) -> Result<&'d DVector<f64>, RobotError> {
        self.check_state(&[("q", q), ("qd", qd)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let gravity = self.gravity_for(options);
        self.newton_euler(qd, None, &gravity, None, options, data);
        Ok(&data.tau)
    }

    /// The friction torques (Coulomb, viscous and offset [1.108]) at joint velocities `qd`,
    /// written into `out`.
    pub fn friction_torques(&self, qd: &[f64], out: &mut [f64]) -> Result<(), RobotError> {
        self.check_state(&[("qd", qd)])?;
        for ((joint, &v), o) in self.joints().iter().zip(qd).zip(out.iter_mut()) {
            *o = joint.drive.friction(v);
        }
        Ok(())
    }

    /// The recursion itself, on transforms already in `data`. `qdd = None` means zero
    /// acceleration. The result is left in `data.tau`.
    pub(crate) fn newton_euler(
        &self,
        qd: &[f64],
        qdd: Option<&[f64]>,
        gravity: &Vector3<f64>,
        wrench: Option<(Vector3<f64>, Vector3<f64>)>,
        options: DynamicsOptions,
        data: &mut DynamicsData,
    ) {
        let n = self.dof();
        self.link_accelerations(qd, qdd, gravity, data);
        for j in 0..n {
            let k = &self.joints()[j].inertia;
            let (w, wd, vd) = (data.omega[j], data.omega_dot[j], data.accel[j]);
            let ms = k.first_moment();
            let jt = k.inertia_tensor();
            // [1.129], [1.130]
            data.force[j] = vd * k.m + wd.cross(&ms) + w.cross(&w.cross(&ms));
            data.moment[j] = jt * wd + w.cross(&(jt * w)) + ms.cross(&vd);
        }
        // Backward recursion [1.131]-[1.134].
        let (mut f_next, mut m_next) = wrench.unwrap_or((Vector3::zeros(), Vector3::zeros()));
        let mut rotation_next = nalgebra::Matrix3::identity();
        let mut position_next = Vector3::zeros();
        for j in (0..n).rev() {
            let joint = &self.joints()[j];
            let f_child = rotation_next * f_next;
            let f = data.force[j] + f_child;
            let m = data.moment[j] + rotation_next * m_next + position_next.cross(&f_child);
            let mut tau = joint_component(joint.joint_type, &f, &m);
            if options.friction {
                tau += joint.drive.friction(qd[j]);
            }
            if options.rotor_inertia
                && let Some(a) = qdd
            {
                tau += joint.drive.ia * a[j];
            }
            data.tau[j] = tau;
            f_next = f;
            m_next = m;
            rotation_next = data.rotation[j];
            position_next = data.position[j];
        }
        // The last link's external wrench enters as f_{n+1} expressed in R_n: with
        // rotation_next = I and position_next = 0 at j = n it is added to f_n, m_n ([1.131]).
    }

    /// Gravity-only recursion (qd = qdd = 0): accelerations are all `-g` rotated, no velocity
    /// products.
    fn newton_euler_at_rest(&self, gravity: &Vector3<f64>, data: &mut DynamicsData) {
        let n = self.dof();
        let mut vd = -gravity;
        for j in 0..n {
            vd = data.rotation[j].transpose() * vd;
            let k = &self.joints()[j].inertia;
            data.force[j] = vd * k.m;
            data.moment[j] = k.first_moment().cross(&vd);
        }
        let mut f_next = Vector3::zeros();
        let mut m_next = Vector3::zeros();
        for j in (0..n).rev() {
            let (f, m) = if j + 1 < n {
                let f_child = data.rotation[j + 1] * f_next;
                (
                    data.force[j] + f_child,
                    data.moment[j]
                        + data.rotation[j + 1] * m_next
                        + data.position[j + 1].cross(&f_child),
                )
            } else {
                (data.force[j], data.moment[j])
            };
            data.tau[j] = joint_component(self.joints()[j].joint_type, &f, &m);
            f_next = f;
            m_next = m;
        }
    }
}
