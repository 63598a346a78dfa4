//! Direct dynamics by the articulated-body recursion (Featherstone), in the link frames with
//! spatial vectors ordered `[v; omega]` for motions and `[f; m]` for forces, about O_j.

use kinesight_spatial::{Wrench, skew};
use nalgebra::{DVector, Matrix3, Matrix6, Vector3, Vector6};

use crate::{DynamicsData, DynamicsOptions, JointType, LinkInertia, Robot, RobotError};

/// The 6x6 spatial inertia of a body about O in `[v; omega]` ordering:
/// `[[M I, -hat(MS)], [hat(MS), J]]` (momentum `M v + omega x MS`, angular momentum about O
/// `J omega + MS x v`).
fn spatial_inertia(k: &LinkInertia) -> Matrix6<f64> {
    let c = skew(&k.first_moment());
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * k.m));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&c);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&k.inertia_tensor());
    out
}

/// Motion cross product `v x u` for `[v; omega]` twists.
#[inline]
fn motion_cross(v: &Vector6<f64>, u: &Vector6<f64>) -> Vector6<f64> {
    let (lin, ang) = (v.fixed_rows::<3>(0), v.fixed_rows::<3>(3));
    let (ul, ua) = (u.fixed_rows::<3>(0), u.fixed_rows::<3>(3));
    let l = ang.cross(&ul) + lin.cross(&ua);
    let a = ang.cross(&ua);
    Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
}

/// Force cross product `v x* f` for a `[v; omega]` twist and an `[f; m]` wrench.
#[inline]
fn force_cross(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (lin, ang) = (v.fixed_rows::<3>(0), v.fixed_rows::<3>(3));
    let (fl, fm) = (f.fixed_rows::<3>(0), f.fixed_rows::<3>(3));
    let l = ang.cross(&fl);
    let m = ang.cross(&fm) + lin.cross(&fl);
    Vector6::new(l.x, l.y, l.z, m.x, m.y, m.z)
}

/// Child-from-parent motion transform `iX_lambda` applied to a parent twist:
/// `v_i = R^T (v + omega x p)`, `omega_i = R^T omega`.
#[inline]
fn motion_to_child(r: &Matrix3<f64>, p: &Vector3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let lin = v.fixed_rows::<3>(0) + v.fixed_rows::<3>(3).cross(p);
    let l = r.tr_mul(&lin);
    let a = r.tr_mul(&v.fixed_rows::<3>(3).into_owned());
    Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
}

/// Parent-from-child force transform: `f = R f_i`, `m = R m_i + p x (R f_i)`.
#[inline]
fn force_to_parent(r: &Matrix3<f64>, p: &Vector3<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let fl = r * f.fixed_rows::<3>(0);
    let m = r * f.fixed_rows::<3>(3) + p.cross(&fl);
    Vector6::new(fl.x, fl.y, fl.z, m.x, m.y, m.z)
}

/// The 6x6 child-from-parent motion transform, for the inertia projection `X^T I X`.
fn motion_transform(r: &Matrix3<f64>, p: &Vector3<f64>) -> Matrix6<f64> {
    let rt = r.transpose();
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
    x.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-rt * skew(p)));
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
    x
}

#[inline]
fn axis(joint_type: JointType) -> Vector6<f64> {
    match joint_type {
        JointType::Revolute => Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
        JointType::Prismatic => Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
    }
}

impl Robot {
    /// Direct dynamics [1.88] by the articulated-body algorithm: O(n), no inertia matrix.
    /// Same inputs and result (`data.qdd`) as [`Robot::forward_dynamics`].
    pub fn forward_dynamics_aba<'d>(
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
        let n = self.dof();
        // Pass 1: velocities, velocity-product accelerations, rigid-body bias forces.
        let mut v_parent = Vector6::zeros();
        for (i, (joint, &qdi)) in self.joints().iter().zip(qd).enumerate() {
            let s = axis(joint.joint_type);
            let vj = s * qdi;
            let v = motion_to_child(&data.rotation[i], &data.position[i], &v_parent) + vj;
            let inertia = spatial_inertia(&joint.inertia);
            data.velocity_product[i] = motion_cross(&v, &vj);
            data.bias[i] = force_cross(&v, &(inertia * v));
            data.articulated[i] = inertia;
            v_parent = v;
        }
        if let Some(w) = tool_wrench {
            // The environment pushes back with -f_en: p_n = v x* I v + f_en.
            let (f, m) = self.tool_wrench_in_last_frame(w);
            data.bias[n - 1] += Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z);
        }
        // Pass 2: articulated inertias, tip to base.
        for i in (0..n).rev() {
            let joint = &self.joints()[i];
            let s = axis(joint.joint_type);
            let ia = &data.articulated[i];
            let u = ia * s;
            let mut d = s.dot(&u);
            if options.rotor_inertia {
                d += joint.drive.ia;
            }
            let mut ui = tau[i] - s.dot(&data.bias[i]);
            if options.friction {
                ui -= joint.drive.friction(qd[i]);
            }
            data.u_vectors[i] = u;
            data.scalars[i] = d;
            data.scalars2[i] = ui;
            if i > 0 {
                let ia_child = ia - u * u.transpose() / d;
                let p_child = data.bias[i] + ia_child * data.velocity_product[i] + u * (ui / d);
                let x = motion_transform(&data.rotation[i], &data.position[i]);
                let projected = x.transpose() * ia_child * x;
                data.articulated[i - 1] += projected;
                let pf = force_to_parent(&data.rotation[i], &data.position[i], &p_child);
                data.bias[i - 1] += pf;
            }
        }
        // Pass 3: accelerations, base to tip; gravity as a base acceleration -g.
        let g = self.gravity_for(options);
        let mut a_parent = Vector6::new(-g.x, -g.y, -g.z, 0.0, 0.0, 0.0);
        for i in 0..n {
            let s = axis(self.joints()[i].joint_type);
            let a = motion_to_child(&data.rotation[i], &data.position[i], &a_parent)
                + data.velocity_product[i];
            let qdd = (data.scalars2[i] - data.u_vectors[i].dot(&a)) / data.scalars[i];
            data.qdd[i] = qdd;
            a_parent = a + s * qdd;
        }
        Ok(&data.qdd)
    }
}
