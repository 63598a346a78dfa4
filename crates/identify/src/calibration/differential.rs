//! The generalised differential model [1.48]-[1.54]: `DeltaX = Psi(q, xi) Delta xi`, with
//! `DeltaX = [dP_{n+1}; delta_{n+1}]` the tool's position and orientation error in R_{-1} (the
//! world frame) and `Psi` 6 x N_par.
//!
//! The orientation error delta is the one of [1.76]: to first order `R(xi + Delta xi) =
//! (I + [delta]x) R(xi)`, i.e. delta is the theta-u vector of `R' R^T`.

use kinesight_spatial::Pose;
use nalgebra::{DVector, Matrix3, Matrix6xX, Rotation3, Translation3, Vector3};

use super::model::{rot_x, rot_y, rot_z, with_joint};
use super::{CalibrationError, CalibrationModel};

/// The axes and points of one chain frame after a forward pass, in R_{-1}.
#[derive(Debug, Clone, Copy, Default)]
struct FrameAxes {
    /// Origin of the previous frame, P_{k-1}.
    previous_origin: Vector3<f64>,
    /// y_{k-1} (n_{k-1}): the beta axis.
    previous_y: Vector3<f64>,
    /// The alpha axis and d direction: Rot(y, beta) x_{k-1} (s_{k-1} when beta = 0).
    x_axis: Vector3<f64>,
    /// z_k (a_k): the theta axis and r direction.
    z_axis: Vector3<f64>,
    /// Origin P_k.
    origin: Vector3<f64>,
}

/// A workspace for [`CalibrationModel::psi_into`]: one forward pass's frames (sized once per model,
/// then reused without allocating).
#[derive(Debug, Clone)]
pub struct DifferentialData {
    frames: Vec<FrameAxes>,
    /// The tool pose `world_from_tool` of the last evaluation.
    pub world_from_tool: Pose,
}

impl CalibrationModel {
    /// A workspace sized for this model.
    pub fn differential_data(&self) -> DifferentialData {
        DifferentialData {
            frames: vec![FrameAxes::default(); self.frames().len()],
            world_from_tool: Pose::identity(),
        }
    }

    /// Runs the complete DGM at (`xi`, `q`) and writes `Psi` (6 x N_par, in R_{-1}) into `psi`.
    /// Returns the tool pose. Checks nothing (the callers have).
    pub(crate) fn psi_unchecked(
        &self,
        xi: &DVector<f64>,
        q: &[f64],
        data: &mut DifferentialData,
        psi: &mut Matrix6xX<f64>,
    ) -> Pose {
        let mut rotation = Matrix3::<f64>::identity();
        let mut origin = Vector3::<f64>::zeros();
        for (k, (spec, axes)) in self.frames().iter().zip(data.frames.iter_mut()).enumerate() {
            let v = self.frame_values(xi, k);
            let (theta, r) = with_joint(spec, v, q);
            axes.previous_origin = origin;
            axes.previous_y = rotation.column(1).into_owned();
            rotation *= rot_y(v.beta);
            axes.x_axis = rotation.column(0).into_owned();
            rotation *= rot_x(v.alpha);
            origin += axes.x_axis * v.d;
            rotation *= rot_z(theta);
            axes.z_axis = rotation.column(2).into_owned();
            origin += axes.z_axis * r;
            axes.origin = origin;
        }
        let tool = origin;
        let mut set = |index: Option<usize>, v: Vector3<f64>, w: Vector3<f64>| {
            if let Some(i) = index {
                let mut c = psi.column_mut(i);
                c.fixed_rows_mut::<3>(0).copy_from(&v);
                c.fixed_rows_mut::<3>(3).copy_from(&w);
            }
        };
        for (spec, a) in self.frames().iter().zip(&data.frames) {
            let l_previous = tool - a.previous_origin; // L_{k-1,n+1}  [1.54]
            let l = tool - a.origin; // L_{k,n+1}
            let zero = Vector3::zeros();
            set(spec.beta, a.previous_y.cross(&l_previous), a.previous_y); // [1.49]
            set(spec.alpha, a.x_axis.cross(&l_previous), a.x_axis); // [1.50]
            set(spec.d, a.x_axis, zero); // [1.51]
            set(spec.theta, a.z_axis.cross(&l), a.z_axis); // [1.52]
            set(spec.r, a.z_axis, zero); // [1.53]
        }
        data.world_from_tool =
            Pose::from_parts(Translation3::from(tool), Rotation3::from_matrix_unchecked(rotation));
        data.world_from_tool
    }

    /// The generalised differential model Psi(q, xi) [1.49]-[1.54] into `psi` (6 x N_par, rows
    /// `[dP; delta]` in R_{-1}), using the workspace `data`; returns the tool pose
    /// `world_from_tool` of the complete DGM.
    ///
    /// For a nonzero beta the alpha axis and the d direction are the intermediate axis
    /// `Rot(y, beta) x_{k-1}` (the formulas of the book assume the nominal beta = 0).
    pub fn psi_into(
        &self,
        xi: &DVector<f64>,
        q: &[f64],
        data: &mut DifferentialData,
        psi: &mut Matrix6xX<f64>,
    ) -> Result<Pose, CalibrationError> {
        self.check_parameters(xi)?;
        self.nominal_robot().check_joints(q)?;
        if psi.ncols() != self.len() || data.frames.len() != self.frames().len() {
            return Err(CalibrationError::ParameterCount {
                expected: self.len(),
                got: psi.ncols(),
            });
        }
        Ok(self.psi_unchecked(xi, q, data, psi))
    }

    /// Convenience form of [`CalibrationModel::psi_into`] that allocates: returns Psi (6 x N_par).
    pub fn psi(&self, xi: &DVector<f64>, q: &[f64]) -> Result<Matrix6xX<f64>, CalibrationError> {
        let mut data = self.differential_data();
        let mut psi = Matrix6xX::zeros(self.len());
        self.psi_into(xi, q, &mut data, &mut psi)?;
        Ok(psi)
    }
}
