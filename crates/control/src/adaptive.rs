//! Adaptive computed torque, Craig-Hsu-Sastry [CRA 87] (section B.8).
//!
//! The law is computed torque [5.12] on the current estimate P_hat,
//! `tau = M_hat (qdd_d + K_v edot + K_p e) + H_hat`, whose closed loop is
//! `edd + K_v edot + K_p e = M_hat^-1 Phi P_tilde` ([5.30] with the digest's M_hat^-1 fix,
//! `Phi(q, qd, qdd)` the regressor [5.31] of `kinesight-robot`, linear in the standard
//! parameters). The update is `dP_hat/dt = Q Phi^T M_hat^-1 e1`, `e1 = edot + psi e`; asymptotic
//! stability asks `(s + psi) / (s^2 + k_v s + k_p)` strictly positive real: `0 < psi < k_v`.
//!
//! Parameter projection keeps M_hat positive definite: each parameter is clamped into
//! `[lower, upper]` (by default the mass and the diagonal inertia terms at >= 0 and the rotor
//! inertia Ia at >= a positive floor, which with the link inertias' contribution keeps
//! `M_hat >= diag(Ia_min) > 0`), and an update whose M_hat fails its Cholesky factorisation is
//! refused (the previous estimate is kept).
//!
//! Speed: the update needs only `Phi^T z` (z = M_hat^-1 e1), never Phi itself. Column-wise
//! `Phi^T z` is the power of joint rates z through the unit-parameter Newton-Euler wrenches, so
//! it is evaluated in one forward pass: the link kinematics of [1.124]-[1.128] beside the
//! spatial velocity `s_j` that the rates z give link j, `(Phi^T z)_(j, k) = s_j . dF_j/dK_jk`.
//! That is O(n) instead of the O(n^2) regressor and its n x 13n matrix.

use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{DynamicsData, DynamicsOptions, JointType, LinkInertia, Robot};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The constant part of one joint's transform, `placement * Rot(z, theta) * Trans(z, r)`.
#[derive(Debug, Clone, Copy)]
struct JointGeometry {
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    theta: f64,
    r: f64,
    revolute: bool,
}

use crate::ControlError;
use crate::error::{check_positive, check_vec};
use crate::linalg::{cholesky_in_place, cholesky_solve_in_place};

/// The Craig-Hsu-Sastry adaptive controller: its estimate, gains and workspace.
#[derive(Debug, Clone)]
pub struct AdaptiveComputedTorque {
    estimate: Robot,
    layout: RegressorLayout,
    options: DynamicsOptions,
    kp: DVector<f64>,
    kv: DVector<f64>,
    psi: DVector<f64>,
    gain: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    parameters: DVector<f64>,
    previous: DVector<f64>,
    geometry: Vec<JointGeometry>,
    gravity: Vector3<f64>,
    /// `Phi^T M_hat^-1 e1`, one entry per parameter.
    phi_z: DVector<f64>,
    /// `|j-1Pj|` at the last q, for the update's positive-definiteness bound.
    offsets: DVector<f64>,
    /// n-vector of scratch (columns of L^-1).
    scratch: DVector<f64>,
    data: DynamicsData,
    factor: DMatrix<f64>,
    e1: DVector<f64>,
    accel: DVector<f64>,
    tau: DVector<f64>,
    refused: u64,
}

impl AdaptiveComputedTorque {
    /// A controller starting from the model `initial` (its parameters are P_hat(0)), with
    /// joint gains `kp`, `kv`, filter `psi` (SPR: `0 < psi < kv`), and adaptation gains `gain`
    /// (one per regressor column, >= 0). `rotor_floor` > 0 is the smallest Ia allowed.
    pub fn new(
        initial: &Robot,
        layout: RegressorLayout,
        kp: &[f64],
        kv: &[f64],
        psi: &[f64],
        gain: &[f64],
        rotor_floor: f64,
    ) -> Result<Self, ControlError> {
        let n = initial.dof();
        let p = n * layout.per_joint();
        check_vec("kp", n, kp)?;
        check_vec("kv", n, kv)?;
        check_vec("psi", n, psi)?;
        check_vec("gain", p, gain)?;
        for i in 0..n {
            check_positive("kp", kp[i], false)?;
            if !(psi[i] > 0.0 && psi[i] < kv[i]) {
                return Err(ControlError::Parameter {
                    name: "psi",
                    value: psi[i],
                    problem: "strict positive realness needs 0 < psi < kv",
                });
            }
        }
        for &g in gain {
            check_positive("gain", g, true)?;
        }
        if layout.rotor_inertia {
            check_positive("rotor_floor", rotor_floor, false)?;
        }
        let parameters = DVector::from_vec(layout.parameters(initial));
        let per = layout.per_joint();
        let mut lower = DVector::from_element(p, f64::NEG_INFINITY);
        let upper = DVector::from_element(p, f64::INFINITY);
        for j in 0..n {
            let base = j * per;
            for k in [0, 3, 5, 9] {
                lower[base + k] = 0.0; // XX, YY, ZZ, M
            }
            if layout.rotor_inertia {
                lower[base + 10] = rotor_floor;
            }
            if layout.friction {
                let f = base + 10 + usize::from(layout.rotor_inertia);
                lower[f] = 0.0;
                lower[f + 1] = 0.0;
            }
        }
        let options = DynamicsOptions {
            gravity: true,
            friction: layout.friction || layout.offset,
            rotor_inertia: layout.rotor_inertia,
        };
        let mut me = Self {
            estimate: initial.clone(),
            layout,
            options,
            kp: DVector::from_column_slice(kp),
            kv: DVector::from_column_slice(kv),
            psi: DVector::from_column_slice(psi),
            gain: DVector::from_column_slice(gain),
            lower,
            upper,
            previous: parameters.clone(),
            phi_z: DVector::zeros(p),
            offsets: DVector::zeros(n),
            scratch: DVector::zeros(n),
            parameters,
            geometry: initial
                .joints()
                .iter()
                .map(|joint| JointGeometry {
                    rotation: *joint.placement().rotation.matrix(),
                    translation: joint.placement().translation.vector,
                    theta: joint.theta,
                    r: joint.r,
                    revolute: joint.joint_type == JointType::Revolute,
                })
                .collect(),
            gravity: initial.base_gravity(),
            data: initial.dynamics_data(),
            factor: DMatrix::zeros(n, n),
            e1: DVector::zeros(n),
            accel: DVector::zeros(n),
            tau: DVector::zeros(n),
            refused: 0,
        };
        me.project();
        me.write_estimate();
        Ok(me)
    }

    /// The same controller with explicit parameter bounds (one per regressor column).
    pub fn with_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, ControlError> {
        let p = self.parameters.len();
        crate::error::check_len("lower", p, lower.len())?;
        crate::error::check_len("upper", p, upper.len())?;
        for i in 0..p {
            if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
                return Err(ControlError::Parameter {
                    name: "lower/upper",
                    value: lower[i],
                    problem: "bounds must satisfy lower <= upper",
                });
            }
        }
        self.lower.copy_from_slice(lower);
        self.upper.copy_from_slice(upper);
        self.project();
        self.write_estimate();
        Ok(self)
    }

    fn project(&mut self) {
        for i in 0..self.parameters.len() {
            self.parameters[i] = self.parameters[i].clamp(self.lower[i], self.upper[i]);
        }
    }

    /// Copies P_hat into the estimated robot.
    fn write_estimate(&mut self) {
        let per = self.layout.per_joint();
        let layout = self.layout;
        for (j, joint) in self.estimate.joints_mut().iter_mut().enumerate() {
            let p = &self.parameters.as_slice()[j * per..(j + 1) * per];
            let mut k = [0.0; 10];
            k.copy_from_slice(&p[..10]);
            joint.inertia = LinkInertia::from_array(&k);
            let mut c = 10;
            if layout.rotor_inertia {
                joint.drive.ia = p[c];
                c += 1;
            }
            if layout.friction {
                joint.drive.coulomb_positive = p[c];
                joint.drive.coulomb_negative = -p[c];
                joint.drive.viscous = p[c + 1];
                c += 2;
            }
            if layout.offset {
                joint.drive.offset = p[c];
            }
        }
    }

    /// Factors M_hat(q) into `self.factor`; false if it is not positive definite.
    fn factor_inertia(&mut self, q: &[f64]) -> Result<bool, ControlError> {
        let m = self.estimate.inertia_matrix(q, self.options, &mut self.data)?;
        self.factor.copy_from(m);
        Ok(cholesky_in_place(&mut self.factor))
    }

    /// `phi_z = Phi(q, qd, qdd)^T z` with `z = self.e1` ([5.31], section 1.6's regressor),
    /// without forming Phi: `(Phi^T z)_c = sum_i z_i Phi_ic` and `Phi_ic` for a parameter of link
    /// j is `s_i^(j) . dF_j/dK` (joint i's unit screw carried into frame j, i <= j), so the sum
    /// is `s_j . dF_j/dK` with `s_j = sum_(i <= j) z_i s_i^(j)` the spatial velocity rates z give
    /// link j, built by the velocity recursion [1.124]-[1.125] beside the link accelerations.
    fn regressor_transpose_times_e1(&mut self, q: &[f64], qd: &[f64], qdd: &[f64]) {
        let per = self.layout.per_joint();
        let layout = self.layout;
        let z = &self.e1;
        let y = self.phi_z.as_mut_slice();
        let mut w_prev = Vector3::zeros();
        let mut wd_prev = Vector3::zeros();
        let mut vd_prev = -self.gravity; // 0Vdot0 = -g [1.120]
        let (mut s_lin, mut s_ang) = (Vector3::zeros(), Vector3::zeros());
        for (j, g) in self.geometry.iter().enumerate() {
            // j-1Rj, j-1Pj [1.3]
            let (theta, r) = if g.revolute { (q[j] + g.theta, g.r) } else { (g.theta, q[j] + g.r) };
            let (st, ct) = kinesight_spatial::sin_cos(theta);
            let (cx, cy, cz) = (g.rotation.column(0), g.rotation.column(1), g.rotation.column(2));
            let rot = Matrix3::from_columns(&[cx * ct + cy * st, cy * ct - cx * st, cz.into()]);
            let p = g.translation + cz * r;
            self.offsets[j] = p.norm();
            // [1.124]-[1.128]
            let w_in = rot.tr_mul(&w_prev);
            let up = wd_prev.cross(&p) + w_prev.cross(&w_prev.cross(&p));
            let mut vd = rot.tr_mul(&(vd_prev + up));
            let (qdj, qddj, zj) = (qd[j], qdd[j], z[j]);
            let lin_in = rot.tr_mul(&(s_lin + s_ang.cross(&p)));
            let ang_in = rot.tr_mul(&s_ang);
            let (w, wd) = if g.revolute {
                s_lin = lin_in;
                s_ang = Vector3::new(ang_in.x, ang_in.y, ang_in.z + zj);
                (
                    Vector3::new(w_in.x, w_in.y, w_in.z + qdj),
                    rot.tr_mul(&wd_prev) + Vector3::new(w_in.y * qdj, -w_in.x * qdj, qddj),
                )
            } else {
                vd += Vector3::new(2.0 * w_in.y * qdj, -2.0 * w_in.x * qdj, qddj);
                s_lin = Vector3::new(lin_in.x, lin_in.y, lin_in.z + zj);
                s_ang = ang_in;
                (w_in, rot.tr_mul(&wd_prev))
            };
            // The tensor parameters give the moment E_ab wd + w x (E_ab w) ([1.130]); with
            // u = s_ang and c = u x w its power is u^T E_ab wd + c^T E_ab w.
            let (u, c) = (s_ang, s_ang.cross(&w));
            let out = &mut y[j * per..(j + 1) * per];
            out[0] = u.x * wd.x + c.x * w.x;
            out[1] = u.x * wd.y + u.y * wd.x + c.x * w.y + c.y * w.x;
            out[2] = u.x * wd.z + u.z * wd.x + c.x * w.z + c.z * w.x;
            out[3] = u.y * wd.y + c.y * w.y;
            out[4] = u.y * wd.z + u.z * wd.y + c.y * w.z + c.z * w.y;
            out[5] = u.z * wd.z + c.z * w.z;
            // MS: force U e_k (U = hat(wd) + hat(w)^2 [1.127]) and moment e_k x vd [1.129]-[1.130]:
            // s_lin . U e_k + s_ang . (e_k x vd) = (U^T s_lin + vd x s_ang)_k.
            let ut_s = s_lin.cross(&wd) + w.cross(&w.cross(&s_lin));
            let ms = ut_s + vd.cross(&s_ang);
            out[6] = ms.x;
            out[7] = ms.y;
            out[8] = ms.z;
            out[9] = s_lin.dot(&vd); // M: force vd
            let mut k = 10;
            if layout.rotor_inertia {
                out[k] = zj * qddj;
                k += 1;
            }
            if layout.friction {
                let sign = if qdj > 0.0 {
                    1.0
                } else if qdj < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                out[k] = zj * sign;
                out[k + 1] = zj * qdj;
                k += 2;
            }
            if layout.offset {
                out[k] = zj;
            }
            w_prev = w;
            wd_prev = wd;
            vd_prev = vd;
        }
    }

    /// Whether the update `dP = parameters - previous` provably keeps M_hat(q) positive
    /// definite, so that its second factorisation can be skipped (it is needed for nothing
    /// else). M is linear in P: `M(P + dP) = M(P) + D`, `D = sum_j J_j^T I(dP_j) J_j +
    /// diag(dIa)` (J_j the 6 x n Jacobian of link j in R_j, I the 6 x 6 spatial inertia). With
    /// `lambda_min(M) = sigma_min(L)^2 >= 1 / |L^-1|_F^2` from the factor of M(P) already in
    /// `self.factor`, and `|D|_2 <= sum_j |I(dP_j)|_F |J_j|_F^2 + max |dIa_j|`,
    /// `|J_j|_F^2 <= sum_(i <= j) (1 + d_ij^2)` (revolute i; 1 if prismatic),
    /// `d_ij = |O_j - O_i| <= sum_(k = i+1..j) |k-1Pk|`, the update is accepted when
    /// `|D|_2 <= lambda_min / 2`; the bound also asks `lambda_min > 1e-9 trace(M)`, so whenever it
    /// holds the floating-point factorisation would have succeeded too. Otherwise the caller
    /// factors M(P + dP) as before: the result is the same, only cheaper when the bound holds.
    fn update_provably_keeps_inertia_positive(&mut self) -> bool {
        self.inertia_update_bound().is_some_and(|(change, lambda)| change <= 0.5 * lambda)
    }

    /// `(bound on |D|_2, bound on lambda_min(M(P)))` of
    /// [`Self::update_provably_keeps_inertia_positive`], or None when M(P) is too close to
    /// singular for the bound to be trusted.
    fn inertia_update_bound(&mut self) -> Option<(f64, f64)> {
        let n = self.factor.nrows();
        let l = &self.factor;
        // |L^-1|_F^2 column by column (L x = e_c), and trace(M) = |L|_F^2.
        let (mut inv_f2, mut trace) = (0.0, 0.0);
        for c in 0..n {
            let x = self.scratch.as_mut_slice();
            for i in c..n {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for k in c..i {
                    s -= l[(i, k)] * x[k];
                }
                x[i] = s / l[(i, i)];
                inv_f2 += x[i] * x[i];
                trace += l[(i, c)] * l[(i, c)];
            }
        }
        let lambda = 1.0 / inv_f2;
        if !(lambda > 1e-9 * trace) {
            return None;
        }
        let per = self.layout.per_joint();
        let mut bound = 0.0;
        let mut max_rotor: f64 = 0.0;
        for j in 0..n {
            let d = |k: usize| self.parameters[j * per + k] - self.previous[j * per + k];
            // |I(dK)|_F^2 = |dJ|_F^2 + 2 * 2 |dMS|^2 + 3 dM^2 ([[M 1, -hat(MS)], [hat(MS), J]]).
            let (xx, xy, xz, yy, yz, zz) = (d(0), d(1), d(2), d(3), d(4), d(5));
            let ms2 = d(6) * d(6) + d(7) * d(7) + d(8) * d(8);
            let spatial = (xx * xx
                + yy * yy
                + zz * zz
                + 2.0 * (xy * xy + xz * xz + yz * yz)
                + 4.0 * ms2
                + 3.0 * d(9) * d(9))
            .sqrt();
            if self.layout.rotor_inertia {
                max_rotor = max_rotor.max(d(10).abs());
            }
            if spatial == 0.0 {
                continue;
            }
            // |J_j|_F^2 bound, walking i from j down to the base.
            let (mut jac, mut dist) = (0.0, 0.0);
            for i in (0..=j).rev() {
                jac += if self.geometry[i].revolute { 1.0 + dist * dist } else { 1.0 };
                dist += self.offsets[i];
            }
            bound += spatial * jac;
        }
        Some((bound + max_rotor, lambda))
    }

    /// One period `dt`: the torque on the current estimate, then the adaptation step with the
    /// measured joint acceleration `qdd` (the regressor needs it).
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        dt: f64,
    ) -> Result<&DVector<f64>, ControlError> {
        let n = self.tau.len();
        for (what, v) in
            [("q", q), ("qd", qd), ("qdd", qdd), ("q_d", q_d), ("qd_d", qd_d), ("qdd_d", qdd_d)]
        {
            check_vec(what, n, v)?;
        }
        check_positive("dt", dt, false)?;
        // Adaptation: dP_hat/dt = Q Phi^T M_hat^-1 e1.
        if !self.factor_inertia(q)? {
            return Err(ControlError::Singular("the estimated inertia matrix M_hat"));
        }
        for i in 0..n {
            let e = q_d[i] - q[i];
            self.e1[i] = (qd_d[i] - qd[i]) + self.psi[i] * e;
        }
        cholesky_solve_in_place(&self.factor, &mut self.e1);
        self.regressor_transpose_times_e1(q, qd, qdd);
        self.previous.copy_from(&self.parameters);
        for c in 0..self.parameters.len() {
            if self.gain[c] != 0.0 {
                self.parameters[c] += dt * self.gain[c] * self.phi_z[c];
            }
        }
        self.project();
        self.write_estimate();
        if !self.update_provably_keeps_inertia_positive() && !self.factor_inertia(q)? {
            self.parameters.copy_from(&self.previous);
            self.write_estimate();
            self.refused += 1;
        }
        // [5.12] on the estimate: M_hat (qdd_d + K_v edot + K_p e) + H_hat.
        for i in 0..n {
            self.accel[i] =
                qdd_d[i] + self.kv[i] * (qd_d[i] - qd[i]) + self.kp[i] * (q_d[i] - q[i]);
        }
        let tau = self.estimate.inverse_dynamics(
            q,
            qd,
            self.accel.as_slice(),
            None,
            self.options,
            &mut self.data,
        )?;
        self.tau.copy_from(tau);
        Ok(&self.tau)
    }

    /// The current estimate P_hat (standard parameters in the layout's order).
    pub fn parameters(&self) -> &DVector<f64> {
        &self.parameters
    }

    /// The current estimated robot.
    pub fn estimate(&self) -> &Robot {
        &self.estimate
    }

    /// How many updates were refused because M_hat lost positive definiteness.
    pub fn refused_updates(&self) -> u64 {
        self.refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinesight_robot::{JointDrive, MdhParameters, description};
    use kinesight_spatial::Pose;

    /// A 4-joint arm with two prismatic joints, a general (beta != 0) placement, a base and
    /// gravity off the axes: every branch of the one-pass `Phi^T z`.
    fn mixed_robot() -> Robot {
        let mut beta = MdhParameters::new(0.4, 0.2, 0.1, 0.05);
        beta.beta = 0.3;
        let mut robot = Robot::from_mdh(
            "mixed",
            &[
                (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.2, 0.3)),
                (JointType::Prismatic, MdhParameters::new(-1.2, 0.1, 0.4, 0.2)),
                (JointType::Revolute, beta),
                (JointType::Prismatic, MdhParameters::new(0.7, 0.3, -0.2, 0.1)),
            ],
        )
        .with_base(Pose::from_parts(
            nalgebra::Translation3::new(0.1, 0.2, 0.3),
            nalgebra::Rotation3::from_euler_angles(0.2, -0.4, 0.9),
        ));
        robot.gravity = Vector3::new(0.3, -1.0, -9.7);
        for (j, joint) in robot.joints_mut().iter_mut().enumerate() {
            let f = 1.0 + j as f64;
            joint.inertia = LinkInertia::from_array(&[
                0.3 * f,
                -0.02,
                0.01 * f,
                0.25,
                0.03,
                0.2 + 0.1 * f,
                0.1,
                -0.2 * f,
                0.15,
                2.0 + f,
            ]);
            joint.drive = JointDrive::khalil(0.01 * f, 0.2, 0.1);
        }
        robot
    }

    /// The controller both tests use: kp 100, kv 20, psi 5, unit adaptation gains, rotor floor
    /// 1e-4.
    fn controller(robot: &Robot, layout: RegressorLayout) -> AdaptiveComputedTorque {
        let n = robot.dof();
        let p = n * layout.per_joint();
        let (kp, kv, psi) = (vec![100.0; n], vec![20.0; n], vec![5.0; n]);
        AdaptiveComputedTorque::new(robot, layout, &kp, &kv, &psi, &vec![1.0; p], 1e-4).unwrap()
    }

    /// `Phi^T z` from the one forward pass equals the full regressor's transpose times z
    /// (kinesight-robot's `Robot::regressor`, itself checked against inverse dynamics there).
    #[test]
    fn one_pass_product_matches_the_regressor() {
        let layout = RegressorLayout { rotor_inertia: true, friction: true, offset: true };
        for robot in [description::load("puma560").unwrap(), mixed_robot()] {
            let n = robot.dof();
            let mut ctl = controller(&robot, layout);
            let mut data = robot.dynamics_data();
            let mut w = robot.regressor_matrix(layout);
            let mut worst = 0.0f64;
            for k in 0..20 {
                let x = |i: usize, a: f64| (a * (k * 7 + i * 3) as f64 + 0.3).sin();
                let q: Vec<f64> = (0..n).map(|i| 1.5 * x(i, 0.37)).collect();
                // One zero rate: sign(0) = 0 in the Coulomb column.
                let qd: Vec<f64> =
                    (0..n).map(|i| if i == k % n { 0.0 } else { 2.0 * x(i, 0.91) }).collect();
                let qdd: Vec<f64> = (0..n).map(|i| 5.0 * x(i, 1.3)).collect();
                let z: Vec<f64> = (0..n).map(|i| x(i, 2.1)).collect();
                ctl.e1.copy_from_slice(&z);
                ctl.regressor_transpose_times_e1(&q, &qd, &qdd);
                robot.regressor(&q, &qd, &qdd, layout, &mut data, &mut w).unwrap();
                let expected = w.transpose() * DVector::from_column_slice(&z);
                let scale = expected.amax().max(1.0);
                worst = worst.max((&ctl.phi_z - &expected).amax() / scale);
            }
            println!("{}: worst relative |Phi^T z - W^T z| {worst:.2e}", robot.name);
            assert!(worst < 1e-12, "{worst}");
        }
    }

    /// The bounds behind skipping the second factorisation hold: for updates of every size,
    /// the true `|M(P + dP) - M(P)|_2` (two CRBA evaluations, eigenvalues) stays under the bound
    /// and the true `lambda_min(M(P))` over its lower bound; small updates are accepted, large
    /// ones left to the factorisation.
    #[test]
    fn positive_definiteness_bound_is_sound() {
        let layout = RegressorLayout::default();
        for robot in [description::load("puma560").unwrap(), mixed_robot()] {
            let n = robot.dof();
            let p = n * layout.per_joint();
            let mut ctl = controller(&robot, layout);
            let options = ctl.options;
            let mut data = robot.dynamics_data();
            let (mut accepted, mut tightest) = (0, f64::INFINITY);
            for k in 0..40 {
                let x = |i: usize, a: f64| (a * (k * 7 + i * 3) as f64 + 0.3).sin();
                let q: Vec<f64> = (0..n).map(|i| 1.5 * x(i, 0.37)).collect();
                let qd: Vec<f64> = (0..n).map(|i| 2.0 * x(i, 0.91)).collect();
                ctl.factor_inertia(&q).unwrap();
                ctl.regressor_transpose_times_e1(&q, &qd, &qd);
                let m_old = ctl.estimate.inertia_matrix(&q, options, &mut data).unwrap().clone();
                ctl.previous.copy_from(&ctl.parameters);
                let size = 10f64.powi(-((k % 8) as i32));
                for c in 0..p {
                    ctl.parameters[c] += size * x(c, 1.7);
                }
                ctl.write_estimate();
                let m_new = ctl.estimate.inertia_matrix(&q, options, &mut data).unwrap().clone();
                let change = (&m_new - &m_old).symmetric_eigenvalues().amax();
                let lambda = m_old.symmetric_eigenvalues().min();
                let (bound, lower) = ctl.inertia_update_bound().unwrap();
                assert!(change <= bound * (1.0 + 1e-12), "|D| {change} over its bound {bound}");
                assert!(lambda >= lower * (1.0 - 1e-12), "lambda {lambda} under {lower}");
                tightest = tightest.min(bound / change);
                if bound <= 0.5 * lower {
                    accepted += 1;
                    assert!(m_new.clone().cholesky().is_some());
                }
                // Back to P for the next state.
                ctl.parameters.copy_from(&ctl.previous);
                ctl.write_estimate();
            }
            println!(
                "{}: {accepted} of 40 updates certified, bound / true |D| >= {tightest:.1}",
                robot.name
            );
            assert!((10..40).contains(&accepted), "{accepted}");
        }
    }
}
