//! Energies [1.100]/[1.107], the Coriolis/centrifugal matrix [1.94] and the operational-space
//! inertia.

use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3};

use super::crba::{cholesky_solve_in_place, factor_inertia};
use crate::{DynamicsData, DynamicsOptions, Frame, JointType, KinematicsData, Robot, RobotError};

impl Robot {
    /// Kinetic energy `E = 1/2 sum_j [w^T J w + M V^T V + 2 MS^T (V x w)]` [1.100] with the link
    /// velocities of [1.104]-[1.105], plus the rotor energy `1/2 Ia qd^2` (so that
    /// `E = 1/2 qd^T A qd` with the A of [`Robot::inertia_matrix`]).
    pub fn kinetic_energy(
        &self,
        q: &[f64],
        qd: &[f64],
        data: &mut DynamicsData,
    ) -> Result<f64, RobotError> {
        self.check_state(&[("q", q), ("qd", qd)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let mut w_prev = Vector3::zeros();
        let mut v_prev = Vector3::zeros();
        let mut energy = 0.0;
        for (j, joint) in self.joints().iter().enumerate() {
            let rt = data.rotation[j].transpose();
            let mut w = rt * w_prev;
            let mut v = rt * (v_prev + w_prev.cross(&data.position[j]));
            match joint.joint_type {
                JointType::Revolute => w.z += qd[j],
                JointType::Prismatic => v.z += qd[j],
            }
            let k = &joint.inertia;
            energy += 0.5
                * (w.dot(&(k.inertia_tensor() * w))
                    + k.m * v.dot(&v)
                    + 2.0 * k.first_moment().dot(&v.cross(&w)))
                + 0.5 * joint.drive.ia * qd[j] * qd[j];
            w_prev = w;
            v_prev = v;
        }
        Ok(energy)
    }

    /// Potential energy `U = -sum_j 0g^T (M_j 0P_j + 0R_j jMS_j)` [1.107b], zero at the base
    /// origin.
    pub fn potential_energy(&self, q: &[f64], data: &mut DynamicsData) -> Result<f64, RobotError> {
        self.check_state(&[("q", q)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let g = self.base_gravity();
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        let mut energy = 0.0;
        for (j, joint) in self.joints().iter().enumerate() {
            p += r * data.position[j];
            r *= data.rotation[j];
            let k = &joint.inertia;
            energy -= g.dot(&(p * k.m + r * k.first_moment()));
        }
        Ok(energy)
    }

    /// The Coriolis/centrifugal matrix C(q, qd) of the Christoffel form [1.94], so that
    /// `C qd` is the velocity term of the inverse dynamics and `dA/dt - 2C` is skew-symmetric.
    ///
    /// The velocity terms are a quadratic form `h_i = sum_jk c_ijk qd_j qd_k` whose symmetric
    /// coefficients are the Christoffel symbols; they are sampled by n(n+1)/2 Newton-Euler
    /// passes with unit velocities (as Peter Corke's toolbox does). Left in `data.coriolis`.
    pub fn coriolis_matrix<'d>(
        &self,
        q: &[f64],
        qd: &[f64],
        data: &'d mut DynamicsData,
    ) -> Result<&'d DMatrix<f64>, RobotError> {
        self.check_state(&[("q", q), ("qd", qd)])?;
        self.check_dynamics_data(data)?;
        self.local_transforms(q, data);
        let n = self.dof();
        let velocity_only =
            DynamicsOptions { gravity: false, friction: false, rotor_inertia: false };
        let zero = Vector3::zeros();
        let mut unit = std::mem::take(&mut data.scalars);
        unit.fill(0.0);
        // quadratic[(i, j)] = c_ijj.
        for j in 0..n {
            unit[j] = 1.0;
            self.newton_euler(unit.as_slice(), None, &zero, None, velocity_only, data);
            data.quadratic.set_column(j, &data.tau);
            unit[j] = 0.0;
        }
        data.coriolis.fill(0.0);
        for j in 0..n {
            for i in 0..n {
                data.coriolis[(i, j)] += data.quadratic[(i, j)] * qd[j];
            }
            for k in j + 1..n {
                unit[j] = 1.0;
                unit[k] = 1.0;
                self.newton_euler(unit.as_slice(), None, &zero, None, velocity_only, data);
                unit[j] = 0.0;
                unit[k] = 0.0;
                for i in 0..n {
                    // c_ijk = (h(e_j + e_k) - h(e_j) - h(e_k)) / 2, symmetric in (j, k).
                    let c = 0.5 * (data.tau[i] - data.quadratic[(i, j)] - data.quadratic[(i, k)]);
                    data.coriolis[(i, k)] += c * qd[j];
                    data.coriolis[(i, j)] += c * qd[k];
                }
            }
        }
        data.scalars = unit;
        Ok(&data.coriolis)
    }

    /// The operational-space inertia `Lambda = (J A^-1 J^T)^-1` of the tool frame, with J the
    /// Jacobian projected in `expressed_in` and A the inertia matrix (rotor inertia included);
    /// for a square, regular J this is `J^-T A J^-1`. An error at a singular configuration.
    pub fn operational_space_inertia(
        &self,
        q: &[f64],
        kinematics: &mut KinematicsData,
        data: &mut DynamicsData,
        expressed_in: Frame,
    ) -> Result<Matrix6<f64>, RobotError> {
        self.jacobian(q, kinematics, expressed_in)?;
        self.inertia_matrix(q, DynamicsOptions::default(), data)?;
        factor_inertia(data)?;
        let j = &kinematics.jacobian;
        // X = A^-1 J^T, one column at a time.
        let mut column = std::mem::take(&mut data.scalars);
        for c in 0..6 {
            column.copy_from(&j.row(c).transpose());
            cholesky_solve_in_place(&data.factor, &mut column);
            data.n_by_6.set_column(c, &column);
        }
        data.scalars = column;
        let x = &data.n_by_6;
        let inverse: Matrix6<f64> = Matrix6::from_fn(|r, c| {
            j.row(r).iter().zip(x.column(c).iter()).map(|(a, b)| a * b).sum()
        });
        inverse.try_inverse().filter(|m| m.iter().all(|v| v.is_finite())).ok_or_else(|| {
            RobotError::Structure("J A^-1 J^T is singular: the configuration is singular".into())
        })
    }
}
