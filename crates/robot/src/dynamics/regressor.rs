//! The identification model: the regressor W(q, qd, qdd) with `W chi = Gamma`, linear in the
//! standard parameters (section 1.6, built by the unit-parameter Newton-Euler of [1.170]).

use nalgebra::{DMatrix, Vector3, Vector6};

use crate::{DynamicsData, JointType, Robot, RobotError};

/// Which parameters the regressor has per joint, after the ten inertial ones
/// `[XX XY XZ YY YZ ZZ MX MY MZ M]`: rotor inertia Ia, Coulomb Fs (symmetric, `sign(qd)`),
/// viscous Fv (`qd`) and a torque offset (`1`), in that order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RegressorLayout {
    /// A column for Ia (`qdd_j`).
    pub rotor_inertia: bool,
    /// Columns for Fs and Fv.
    pub friction: bool,
    /// A column for a constant torque offset.
    pub offset: bool,
}

impl Default for RegressorLayout {
    /// Khalil's 13 parameters per joint: 10 inertial, Ia, Fs, Fv.
    fn default() -> Self {
        Self { rotor_inertia: true, friction: true, offset: false }
    }
}

impl RegressorLayout {
    /// Number of parameters per joint.
    pub fn per_joint(&self) -> usize {
        10 + usize::from(self.rotor_inertia)
            + 2 * usize::from(self.friction)
            + usize::from(self.offset)
    }

    /// The parameter names of joint `j` (1-based in the names, e.g. `ZZ3`, `Fv2`).
    pub fn names(&self, j: usize) -> Vec<String> {
        let mut names: Vec<String> =
            crate::LinkInertia::NAMES.iter().map(|n| format!("{n}{j}")).collect();
        if self.rotor_inertia {
            names.push(format!("Ia{j}"));
        }
        if self.friction {
            names.push(format!("Fs{j}"));
            names.push(format!("Fv{j}"));
        }
        if self.offset {
            names.push(format!("Off{j}"));
        }
        names
    }

    /// The standard parameter vector chi of a robot in this layout (Coulomb taken as the mean of
    /// the two directions' magnitudes).
    pub fn parameters(&self, robot: &Robot) -> Vec<f64> {
        let mut chi = Vec::with_capacity(robot.dof() * self.per_joint());
        for joint in robot.joints() {
            chi.extend_from_slice(&joint.inertia.to_array());
            if self.rotor_inertia {
                chi.push(joint.drive.ia);
            }
            if self.friction {
                chi.push(0.5 * (joint.drive.coulomb_positive - joint.drive.coulomb_negative));
                chi.push(joint.drive.viscous);
            }
            if self.offset {
                chi.push(joint.drive.offset);
            }
        }
        chi
    }
}

impl Robot {
    /// A regressor matrix sized for this robot and layout (n x n * per_joint).
    pub fn regressor_matrix(&self, layout: RegressorLayout) -> DMatrix<f64> {
        DMatrix::zeros(self.dof(), self.dof() * layout.per_joint())
    }

    /// Fills `w` (from [`Robot::regressor_matrix`]) with W(q, qd, qdd), so that
    /// `W * layout.parameters(robot) = inverse_dynamics(q, qd, qdd)` (gravity on, no tool wrench).
    pub fn regressor(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        layout: RegressorLayout,
        data: &mut DynamicsData,
        w: &mut DMatrix<f64>,
    ) -> Result<(), RobotError> {
        self.check_state(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
        self.check_dynamics_data(data)?;
        let n = self.dof();
        let p = layout.per_joint();
        if w.nrows() != n || w.ncols() != n * p {
            return Err(RobotError::DofMismatch { expected: n * p, got: w.ncols() });
        }
        self.local_transforms(q, data);
        // Kinematic pass only: velocities and accelerations of every link, in its frame.
        self.link_accelerations(qd, Some(qdd), &self.base_gravity(), data);
        w.fill(0.0);
        // Joint i's unit motion screw [v; omega] carried into frame j (for i <= j):
        // tau_i = sum_{j >= i} s_i^(j) . wrench_j, the power form of [1.131]-[1.134], so each
        // pair costs one 6-vector transform instead of carrying ten wrenches down the chain.
        let axes = &mut data.u_vectors;
        for j in 0..n {
            let (r, pos) = (&data.rotation[j], &data.position[j]);
            for axis in axes.iter_mut().take(j) {
                let v = axis.fixed_rows::<3>(0) + axis.fixed_rows::<3>(3).cross(pos);
                let lin = r.tr_mul(&v);
                let ang = r.tr_mul(&axis.fixed_rows::<3>(3).into_owned());
                *axis = Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z);
            }
            axes[j] = match self.joints()[j].joint_type {
                JointType::Revolute => Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                JointType::Prismatic => Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
            };
            let (wv, wd, vd) = (data.omega[j], data.omega_dot[j], data.accel[j]);
            // d(F, M)/dK for K = [XX XY XZ YY YZ ZZ MX MY MZ M] ([1.129]-[1.130]): the tensor
            // parameters only give moments, M only a force.
            let (w1, w2, w3) = (wv.x, wv.y, wv.z);
            let (a1, a2, a3) = (wd.x, wd.y, wd.z);
            // E_ab wd + w x (E_ab w) for the unit symmetric tensors E_XX, E_XY, ..., E_ZZ.
            let mut moments = [
                Vector3::new(a1, w1 * w3, -w1 * w2),
                Vector3::new(a2 - w1 * w3, a1 + w2 * w3, w1 * w1 - w2 * w2),
                Vector3::new(a3 + w1 * w2, w3 * w3 - w1 * w1, a1 - w2 * w3),
                Vector3::new(-w2 * w3, a2, w1 * w2),
                Vector3::new(w2 * w2 - w3 * w3, a3 - w1 * w2, a2 + w1 * w3),
                Vector3::new(w2 * w3, -w1 * w3, a3),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
            ];
            // MS columns: U e_k (U = hat(wd) + hat(w) hat(w), [1.127]) and e_k x vd.
            let u = kinesight_spatial::skew(&wd) + kinesight_spatial::skew(&wv).pow(2);
            let forces =
                [u.column(0).into_owned(), u.column(1).into_owned(), u.column(2).into_owned(), vd];
            moments[6] = Vector3::new(0.0, -vd.z, vd.y);
            moments[7] = Vector3::new(vd.z, 0.0, -vd.x);
            moments[8] = Vector3::new(-vd.y, vd.x, 0.0);
            let column = j * p;
            for (i, axis) in axes.iter().enumerate().take(j + 1) {
                let (lin, ang) = (axis.fixed_rows::<3>(0), axis.fixed_rows::<3>(3));
                for k in 0..6 {
                    w[(i, column + k)] = ang.dot(&moments[k]);
                }
                for k in 0..3 {
                    w[(i, column + 6 + k)] = lin.dot(&forces[k]) + ang.dot(&moments[6 + k]);
                }
                w[(i, column + 9)] = lin.dot(&forces[3]);
            }
            let mut c = column + 10;
            if layout.rotor_inertia {
                w[(j, c)] = qdd[j];
                c += 1;
            }
            if layout.friction {
                w[(j, c)] = if qd[j] > 0.0 {
                    1.0
                } else if qd[j] < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                w[(j, c + 1)] = qd[j];
                c += 2;
            }
            if layout.offset {
                w[(j, c)] = 1.0;
            }
        }
        Ok(())
    }

    /// The forward (kinematic) half of Newton-Euler ([1.124]-[1.128]): omega, omega_dot and the
    /// acceleration of O_j (with `0Vdot0 = -g` [1.120]) of every link, in its own frame, into
    /// `data`, on the transforms already there. `qdd = None` means zero accelerations.
    pub(crate) fn link_accelerations(
        &self,
        qd: &[f64],
        qdd: Option<&[f64]>,
        gravity: &Vector3<f64>,
        data: &mut DynamicsData,
    ) {
        let mut w_prev = Vector3::zeros();
        let mut wd_prev = Vector3::zeros();
        let mut vd_prev = -gravity;
        for j in 0..self.dof() {
            let qddj = qdd.map_or(0.0, |a| a[j]);
            let rt = data.rotation[j].transpose();
            let p = &data.position[j];
            let w_in = rt * w_prev; // [1.124]
            // U_{j-1} P_j = wd x P + w x (w x P), of the previous link [1.127]-[1.128]
            let up = wd_prev.cross(p) + w_prev.cross(&w_prev.cross(p));
            let mut vd = rt * (vd_prev + up);
            let qdj = qd[j];
            let (w, wd) = match self.joints()[j].joint_type {
                // [1.125], [1.126]: wd = R^T wd_prev + qdd a + w_in x qd a
                JointType::Revolute => (
                    Vector3::new(w_in.x, w_in.y, w_in.z + qdj),
                    rt * wd_prev + Vector3::new(w_in.y * qdj, -w_in.x * qdj, qddj),
                ),
                JointType::Prismatic => {
                    // [1.128]: + qdd a + 2 w_in x qd a
                    vd += Vector3::new(2.0 * w_in.y * qdj, -2.0 * w_in.x * qdj, qddj);
                    (w_in, rt * wd_prev)
                }
            };
            data.omega[j] = w;
            data.omega_dot[j] = wd;
            data.accel[j] = vd;
            w_prev = w;
            wd_prev = wd;
            vd_prev = vd;
        }
    }
}
