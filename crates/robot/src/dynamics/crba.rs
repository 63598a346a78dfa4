//! The inertia matrix A(q) by composite rigid bodies, and direct dynamics through it.

use kinesight_spatial::Wrench;
use nalgebra::{DMatrix, DVector, Vector3};

use super::joint_component;
use crate::{DynamicsData, DynamicsOptions, JointType, Robot, RobotError};

impl Robot {
    /// The inertia matrix A(q) [1.91] (symmetric positive definite), by the composite rigid body
    /// algorithm in the link frames; the rotor inertias Ia are added on the diagonal [1.110]
    /// when `options.rotor_inertia` is set. The result is left in `data.inertia`.
    pub fn inertia_matrix<'d>(
        &self,
        q: &[f64],
        options: DynamicsOptions,
        data: &'d mut DynamicsData,
    ) -> Result<&'d DMatrix<f64>, RobotError> {
        self.check_state(&[("q", q)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        self.composite_inertia_matrix(options.rotor_inertia, data);
        Ok(&data.inertia)
    }

    /// CRBA on the transforms already in `data`.
    pub(crate) fn composite_inertia_matrix(&self, rotor: bool, data: &mut DynamicsData) {
        let n = self.dof();
        // Composite bodies, tip to base: C_i = K_i + (C_{i+1} expressed in R_i about O_i).
        for i in (0..n).rev() {
            let own = self.joints()[i].inertia;
            data.composite[i] = if i + 1 < n {
                own.add(
                    &data.composite[i + 1]
                        .transformed(&data.rotation[i + 1], &data.position[i + 1]),
                )
            } else {
                own
            };
        }
        for i in (0..n).rev() {
            let joint = &self.joints()[i];
            let c = &data.composite[i];
            let ms = c.first_moment();
            let z = Vector3::z();
            // The wrench on composite i for a unit acceleration of joint i ([1.129]-[1.130]
            // with zero velocity): revolute wd = z, prismatic vd = z.
            let (mut f, mut m) = match joint.joint_type {
                JointType::Revolute => (z.cross(&ms), c.inertia_tensor() * z),
                JointType::Prismatic => (z * c.m, ms.cross(&z)),
            };
            let mut diagonal = joint_component(joint.joint_type, &f, &m);
            if rotor {
                diagonal += joint.drive.ia;
            }
            data.inertia[(i, i)] = diagonal;
            for k in (0..i).rev() {
                // Carry the wrench into R_k ([1.131]-[1.133] without the link terms).
                let r = &data.rotation[k + 1];
                let fk = r * f;
                m = r * m + data.position[k + 1].cross(&fk);
                f = fk;
                let a = joint_component(self.joints()[k].joint_type, &f, &m);
                data.inertia[(k, i)] = a;
                data.inertia[(i, k)] = a;
            }
        }
    }

    /// Direct dynamics [1.88] by `A(q) qdd = tau - (C qd + Q + friction - J^T f_e)`: the inertia
    /// matrix, a Cholesky factorisation and the bias torques from Newton-Euler. For 6-7 joints
    /// this is cheaper than the articulated-body recursion (the default). The result is left in
    /// `data.qdd`.
    pub fn forward_dynamics<'d>(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        tool_wrench: Option<&Wrench>,
        options: DynamicsOptions,
        data: &'d mut DynamicsData,
    ) -> Result<&'d DVector<f64>, RobotError> {
        self.check_state(&[("q", q), ("qd", qd), ("tau", tau)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let gravity = self.gravity_for(options);
        let wrench = tool_wrench.map(|w| self.tool_wrench_in_last_frame(w));
        self.newton_euler(qd, None, &gravity, wrench, options, data);
        self.composite_inertia_matrix(options.rotor_inertia, data);
        for (i, t) in tau.iter().enumerate() {
            data.qdd[i] = t - data.tau[i];
        }
        factor_inertia(data)?;
        cholesky_solve_in_place(&data.factor, &mut data.qdd);
        Ok(&data.qdd)
    }
}

/// Factors `data.inertia` into `data.factor` (Cholesky), or says why it cannot.
pub(crate) fn factor_inertia(data: &mut DynamicsData) -> Result<(), RobotError> {
    data.factor.copy_from(&data.inertia);
    if cholesky_in_place(&mut data.factor) {
        Ok(())
    } else {
        Err(RobotError::Structure(
            "the inertia matrix is not positive definite (check the inertial parameters)".into(),
        ))
    }
}

/// Cholesky factorisation `A = L L^T` in place (L in the lower triangle); false if A is not
/// positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L L^T x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}
