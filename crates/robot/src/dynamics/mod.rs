//! Dynamic models (section 1.5): inverse dynamics by the modified Newton-Euler recursion, the
//! inertia matrix by composite bodies, Coriolis/centrifugal terms, gravity, energies, direct
//! dynamics (inertia matrix + Cholesky, and the articulated-body recursion) and the
//! operational-space inertia.
//!
//! Every recursion runs in the link frames R_j (Khalil's practical form [1.124]-[1.134]) on the
//! preallocated buffers of a [`DynamicsData`], so no call allocates.

mod aba;
mod crba;
mod energy;
mod regressor;
mod rnea;

pub use crba::{cholesky_in_place, cholesky_solve_in_place};
pub use regressor::RegressorLayout;

use kinesight_spatial::Wrench;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

use crate::model::Placement;
use crate::{JointType, LinkInertia, Robot, RobotError};

/// Which terms the inverse dynamic model includes (all on by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DynamicsOptions {
    /// Gravity, through `0Vdot0 = -g` [1.120].
    pub gravity: bool,
    /// Coulomb and viscous friction [1.108] and the torque offset.
    pub friction: bool,
    /// Rotor inertia `Ia qddot` [1.110].
    pub rotor_inertia: bool,
}

impl Default for DynamicsOptions {
    fn default() -> Self {
        Self { gravity: true, friction: true, rotor_inertia: true }
    }
}

impl DynamicsOptions {
    /// Rigid bodies only: gravity on, friction and rotor inertia off.
    pub fn rigid_body() -> Self {
        Self { gravity: true, friction: false, rotor_inertia: false }
    }
}

/// Per-call workspace of the dynamic models, sized for one robot by [`Robot::dynamics_data`].
#[derive(Debug, Clone)]
pub struct DynamicsData {
    /// `j-1Rj` for j = 1..n, at the last configuration evaluated.
    pub(crate) rotation: Vec<Matrix3<f64>>,
    /// `j-1Pj`, the origin of R_j in R_{j-1}.
    pub(crate) position: Vec<Vector3<f64>>,
    pub(crate) omega: Vec<Vector3<f64>>,
    pub(crate) omega_dot: Vec<Vector3<f64>>,
    pub(crate) accel: Vec<Vector3<f64>>,
    pub(crate) force: Vec<Vector3<f64>>,
    pub(crate) moment: Vec<Vector3<f64>>,
    /// Composite bodies (CRBA), one per link, in R_j about O_j.
    pub(crate) composite: Vec<LinkInertia>,
    /// Articulated-body inertias (ABA), `[v; omega]` ordering, in R_j about O_j.
    pub(crate) articulated: Vec<Matrix6<f64>>,
    /// ABA bias forces, then spatial accelerations.
    pub(crate) bias: Vec<Vector6<f64>>,
    /// ABA velocity-product accelerations c_i.
    pub(crate) velocity_product: Vec<Vector6<f64>>,
    /// ABA U_i = I^A_i S_i.
    pub(crate) u_vectors: Vec<Vector6<f64>>,
    /// n-vectors of scratch (ABA D_i and u_i, unit velocities of the Coriolis matrix).
    pub(crate) scalars: DVector<f64>,
    pub(crate) scalars2: DVector<f64>,
    /// Cholesky factor of the inertia matrix (n x n).
    pub(crate) factor: DMatrix<f64>,
    /// n x 6 scratch for the operational-space inertia.
    pub(crate) n_by_6: DMatrix<f64>,
    /// Velocity products of the Coriolis matrix (n x n).
    pub(crate) quadratic: DMatrix<f64>,
    /// Joint torques: the output of [`Robot::inverse_dynamics`] and friends.
    pub tau: DVector<f64>,
    /// Joint accelerations: the output of the direct dynamic models.
    pub qdd: DVector<f64>,
    /// The inertia matrix A(q) (n x n), the output of [`Robot::inertia_matrix`].
    pub inertia: DMatrix<f64>,
    /// The Coriolis/centrifugal matrix C(q, qdot) (n x n), output of [`Robot::coriolis_matrix`].
    pub coriolis: DMatrix<f64>,
}

impl Robot {
    /// A dynamics workspace sized for this robot.
    pub fn dynamics_data(&self) -> DynamicsData {
        let n = self.dof();
        DynamicsData {
            rotation: vec![Matrix3::identity(); n],
            position: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            omega_dot: vec![Vector3::zeros(); n],
            accel: vec![Vector3::zeros(); n],
            force: vec![Vector3::zeros(); n],
            moment: vec![Vector3::zeros(); n],
            composite: vec![LinkInertia::default(); n],
            articulated: vec![Matrix6::zeros(); n],
            bias: vec![Vector6::zeros(); n],
            velocity_product: vec![Vector6::zeros(); n],
            u_vectors: vec![Vector6::zeros(); n],
            factor: DMatrix::zeros(n, n),
            n_by_6: DMatrix::zeros(n, 6),
            scalars: DVector::zeros(n),
            scalars2: DVector::zeros(n),
            quadratic: DMatrix::zeros(n, n),
            tau: DVector::zeros(n),
            qdd: DVector::zeros(n),
            inertia: DMatrix::zeros(n, n),
            coriolis: DMatrix::zeros(n, n),
        }
    }

    /// Gravity expressed in the base frame R0: `0g = Z^T g`.
    #[inline]
    pub fn base_gravity(&self) -> Vector3<f64> {
        self.base.rotation.inverse_transform_vector(&self.gravity)
    }

    /// The base-frame gravity the options ask for (zero with `gravity: false`).
    #[inline]
    pub(crate) fn gravity_for(&self, options: DynamicsOptions) -> Vector3<f64> {
        if options.gravity { self.base_gravity() } else { Vector3::zeros() }
    }

    /// The external wrench the tool applies on the environment, given in the tool frame at the
    /// tool origin, expressed in R_n with the moment about O_n (f_en of [1.111]).
    pub(crate) fn tool_wrench_in_last_frame(
        &self,
        tool_wrench: &Wrench,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let r = self.tool.rotation.matrix();
        let f = r * tool_wrench.fixed_rows::<3>(0);
        let m = r * tool_wrench.fixed_rows::<3>(3) + self.tool.translation.vector.cross(&f);
        (f, m)
    }

    pub(crate) fn check_dynamics_data(&self, data: &DynamicsData) -> Result<(), RobotError> {
        if data.rotation.len() == self.dof() {
            Ok(())
        } else {
            Err(RobotError::DofMismatch { expected: self.dof(), got: data.rotation.len() })
        }
    }

    /// Fills `j-1Rj` and `j-1Pj` for every joint at `q` ([1.3]).
    pub(crate) fn local_transforms(&self, q: &[f64], data: &mut DynamicsData) {
        for (((joint, &qj), r_out), p_out) in
            self.joints().iter().zip(q).zip(&mut data.rotation).zip(&mut data.position)
        {
            let (theta, r) = joint.theta_r(qj);
            let (st, ct) = kinesight_spatial::sin_cos(theta);
            match joint.placement {
                Placement::RotXTransX { cos_alpha: ca, sin_alpha: sa, d } => {
                    // [1.3]
                    *r_out =
                        Matrix3::new(ct, -st, 0.0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca);
                    *p_out = Vector3::new(d, -r * sa, r * ca);
                }
                Placement::General(p) => {
                    let m = p.rotation.matrix();
                    let (x, y, z) = (m.column(0), m.column(1), m.column(2));
                    let mut out = Matrix3::zeros();
                    out.set_column(0, &(x * ct + y * st));
                    out.set_column(1, &(y * ct - x * st));
                    out.set_column(2, &z.into_owned());
                    *r_out = out;
                    *p_out = p.translation.vector + z * r;
                }
            }
        }
    }

    pub(crate) fn check_state(&self, vectors: &[(&'static str, &[f64])]) -> Result<(), RobotError> {
        for (what, v) in vectors {
            if v.len() != self.dof() {
                return Err(RobotError::DofMismatch { expected: self.dof(), got: v.len() });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(RobotError::NonFinite { what });
            }
        }
        Ok(())
    }
}

/// `sigma_j`-weighted projection on z: `(sigma f + sigmabar m) . a` with a = z ([1.134]).
#[inline]
pub(crate) fn joint_component(joint_type: JointType, f: &Vector3<f64>, m: &Vector3<f64>) -> f64 {
    match joint_type {
        JointType::Revolute => m.z,
        JointType::Prismatic => f.z,
    }
}
