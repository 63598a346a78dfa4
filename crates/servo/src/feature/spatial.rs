//! 3-D features: points [6.51], translations [6.51]-[6.54], theta-u [6.45]-[6.50] (sign
//! corrected) and planes [6.58].

use kinesight_spatial::{Pose, l_omega, skew, theta_u};
use nalgebra::{Matrix3, Vector3};

use super::model::to_camera;
use super::{Feature, Row, difference};
use crate::error::ServoError;

fn check_vec(v: &Vector3<f64>, what: &'static str) -> Result<(), ServoError> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(ServoError::NonFinite { what }) }
}

fn check_pose(p: &Pose, what: &'static str) -> Result<(), ServoError> {
    if p.translation.vector.iter().chain(p.rotation.matrix().iter()).all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ServoError::NonFinite { what })
    }
}

/// The rows `[-I3, [X]x]` of a scene-fixed 3-D point seen in the camera frame [6.51].
fn point3d_rows(p: &Vector3<f64>) -> [Row; 3] {
    let s = skew(p);
    let mut out = [[0.0; 6]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        row[i] = -1.0;
        for j in 0..3 {
            row[3 + j] = s[(i, j)];
        }
    }
    out
}

/// Rows `[R, 0]` ([6.53], [6.54]).
fn rotation_rows(r: &Matrix3<f64>) -> [Row; 3] {
    let mut out = [[0.0; 6]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for j in 0..3 {
            row[j] = r[(i, j)];
        }
    }
    out
}

/// A 3-D point `X = (X, Y, Z)` expressed in the camera frame (ViSP's `vpFeaturePoint3D`), with
/// `L = [-I3, [X]x]` [6.51].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point3dFeature {
    /// The point in the camera frame.
    pub point: Vector3<f64>,
}

impl Point3dFeature {
    /// From a measured (reconstructed) point in the camera frame.
    pub fn new(point: Vector3<f64>) -> Result<Self, ServoError> {
        check_vec(&point, "3-D point")?;
        Ok(Self { point })
    }

    /// The object point `object_point` seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        object_point: &Vector3<f64>,
    ) -> Result<Self, ServoError> {
        Self::new(to_camera(camera_from_object, object_point))
    }
}

impl Feature for Point3dFeature {
    fn dim(&self) -> usize {
        3
    }
    fn value(&self, out: &mut [f64]) {
        out.copy_from_slice(self.point.as_slice());
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        // [6.51]
        out.copy_from_slice(&point3d_rows(&self.point));
    }
}

/// Which translation a [`TranslationFeature`] holds (ViSP's `vpFeatureTranslation` types, plus
/// the object-frame camera position [6.53]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TranslationKind {
    /// `c*_t_c`, the current camera origin in the desired camera frame (ViSP `cdMc`):
    /// `L = [c*_R_c, 0]` [6.54]; desired value 0. Gives a straight-line camera path.
    DesiredFromCurrent,
    /// `c_t_c*`, the desired camera origin in the current frame (ViSP `cMcd`): a scene-fixed
    /// point, `L = [-I3, [t]x]` [6.51]; desired value 0.
    CurrentFromDesired,
    /// `c_t_o`, the object origin in the camera frame (ViSP `cMo`): `L = [-I3, [t]x]` [6.51].
    ObjectInCamera,
    /// `o_t_c`, the camera origin in the object frame: `L = [o_R_c, 0]` [6.53].
    CameraInObject,
}

/// The translation of a pose (see [`TranslationKind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TranslationFeature {
    /// Which translation.
    pub kind: TranslationKind,
    /// Its value.
    pub t: Vector3<f64>,
    /// The rotation its interaction matrix needs (`c*_R_c` or `o_R_c`; unused otherwise).
    pub rotation: Matrix3<f64>,
}

impl TranslationFeature {
    /// From a pose estimate: `pose` is `c*_M_c`, `c_M_c*`, `c_M_o` or `o_M_c` according to
    /// `kind`.
    pub fn from_pose(kind: TranslationKind, pose: &Pose) -> Result<Self, ServoError> {
        check_pose(pose, "translation feature pose")?;
        Ok(Self { kind, t: pose.translation.vector, rotation: *pose.rotation.matrix() })
    }

    /// The desired value (zero translation for the `c*`-relative kinds; for `ObjectInCamera`
    /// and `CameraInObject` build it with [`from_pose`](Self::from_pose) at the desired pose).
    pub fn zero(kind: TranslationKind) -> Self {
        Self { kind, t: Vector3::zeros(), rotation: Matrix3::identity() }
    }

    /// From the current `camera_from_object` and the desired `desired_camera_from_object`.
    pub fn from_model(
        kind: TranslationKind,
        camera_from_object: &Pose,
        desired_camera_from_object: &Pose,
    ) -> Result<Self, ServoError> {
        let pose = match kind {
            TranslationKind::DesiredFromCurrent => {
                desired_camera_from_object * camera_from_object.inverse()
            }
            TranslationKind::CurrentFromDesired => {
                camera_from_object * desired_camera_from_object.inverse()
            }
            TranslationKind::ObjectInCamera => *camera_from_object,
            TranslationKind::CameraInObject => camera_from_object.inverse(),
        };
        Self::from_pose(kind, &pose)
    }
}

impl Feature for TranslationFeature {
    fn dim(&self) -> usize {
        3
    }
    fn value(&self, out: &mut [f64]) {
        out.copy_from_slice(self.t.as_slice());
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        let rows = match self.kind {
            // [6.54]
            TranslationKind::DesiredFromCurrent => rotation_rows(&self.rotation),
            // [6.51]
            TranslationKind::CurrentFromDesired | TranslationKind::ObjectInCamera => {
                point3d_rows(&self.t)
            }
            // [6.53]
            TranslationKind::CameraInObject => rotation_rows(&self.rotation),
        };
        out.copy_from_slice(&rows);
    }
}

/// Which rotation a [`ThetaUFeature`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RotationKind {
    /// theta-u of `c*_R_c` (ViSP `cdRc`): `L = [0, L_omega]` with the corrected
    /// `L_omega = I + (theta/2)[u]x + (1 - sinc(theta)/sinc^2(theta/2))[u]x^2` ([6.46], erratum).
    DesiredFromCurrent,
    /// theta-u of `c_R_c*` (ViSP `cRcd`): `L = [0, -L_omega^book(theta, u')]` with `u'` this
    /// rotation's own axis ([6.49]).
    CurrentFromDesired,
}

/// The theta-u vector of a rotation [6.44]; its desired value is 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThetaUFeature {
    /// Which rotation.
    pub kind: RotationKind,
    /// `theta * u`, theta in `[0, pi]`.
    pub theta_u: Vector3<f64>,
}

impl ThetaUFeature {
    /// From a rotation estimate: `c*_R_c` or `c_R_c*` according to `kind` (the rotation of
    /// `pose`).
    pub fn from_pose(kind: RotationKind, pose: &Pose) -> Result<Self, ServoError> {
        check_pose(pose, "theta-u feature pose")?;
        Ok(Self { kind, theta_u: theta_u(&pose.rotation) })
    }

    /// From a measured theta-u vector.
    pub fn new(kind: RotationKind, theta_u: Vector3<f64>) -> Result<Self, ServoError> {
        check_vec(&theta_u, "theta-u")?;
        Ok(Self { kind, theta_u })
    }

    /// The desired value, zero rotation.
    pub fn zero(kind: RotationKind) -> Self {
        Self { kind, theta_u: Vector3::zeros() }
    }

    /// From the current `camera_from_object` and the desired `desired_camera_from_object`.
    pub fn from_model(
        kind: RotationKind,
        camera_from_object: &Pose,
        desired_camera_from_object: &Pose,
    ) -> Result<Self, ServoError> {
        let pose = match kind {
            RotationKind::DesiredFromCurrent => {
                desired_camera_from_object * camera_from_object.inverse()
            }
            RotationKind::CurrentFromDesired => {
                camera_from_object * desired_camera_from_object.inverse()
            }
        };
        Self::from_pose(kind, &pose)
    }

    /// The 3x3 angular block of the interaction matrix.
    pub fn angular_block(&self) -> Matrix3<f64> {
        match self.kind {
            // [6.45]/[6.46] with the sign of the [u]x term corrected (ch. 6 digest A.7.2)
            RotationKind::DesiredFromCurrent => l_omega(&self.theta_u),
            // [6.49]: -L_omega^book(theta, u') = -l_omega(-theta u')
            RotationKind::CurrentFromDesired => -l_omega(&(-self.theta_u)),
        }
    }
}

impl Feature for ThetaUFeature {
    fn dim(&self) -> usize {
        3
    }
    fn value(&self, out: &mut [f64]) {
        out.copy_from_slice(self.theta_u.as_slice());
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        let m = self.angular_block();
        for (i, row) in out.iter_mut().enumerate().take(3) {
            *row = [0.0, 0.0, 0.0, m[(i, 0)], m[(i, 1)], m[(i, 2)]];
        }
    }
}

/// A scene plane `u^T X + D = 0` in the camera frame (unit normal `u` pointing from the plane
/// toward the camera, `D > 0`): `s = (u, D)`, `L = [[0, [u]x], [u^T, 0]]` [6.58].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFeature {
    /// Unit normal in the camera frame.
    pub normal: Vector3<f64>,
    /// The offset D of `u^T X + D = 0`.
    pub d: f64,
}

impl PlaneFeature {
    /// From a measured plane `normal^T X + d = 0` (the normal is normalised).
    pub fn new(normal: Vector3<f64>, d: f64) -> Result<Self, ServoError> {
        check_vec(&normal, "plane normal")?;
        crate::error::finite(d, "plane offset")?;
        let n = normal.norm();
        if n == 0.0 {
            return Err(ServoError::Degenerate { feature: "plane", reason: "zero normal" });
        }
        Ok(Self { normal: normal / n, d: d / n })
    }

    /// The object plane `normal^T X + d = 0` (object frame) seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        normal: &Vector3<f64>,
        d: f64,
    ) -> Result<Self, ServoError> {
        // a point of the plane: X0 = -d n / |n|^2
        let n_c = camera_from_object.rotation * normal;
        let x0 = to_camera(camera_from_object, &(-d * normal / normal.norm_squared()));
        Self::new(n_c, -n_c.dot(&x0))
    }
}

impl Feature for PlaneFeature {
    fn dim(&self) -> usize {
        4
    }
    fn value(&self, out: &mut [f64]) {
        out[..3].copy_from_slice(self.normal.as_slice());
        out[3] = self.d;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        // [6.58]
        let s = skew(&self.normal);
        for (i, row) in out.iter_mut().enumerate().take(3) {
            *row = [0.0, 0.0, 0.0, s[(i, 0)], s[(i, 1)], s[(i, 2)]];
        }
        out[3] = [self.normal.x, self.normal.y, self.normal.z, 0.0, 0.0, 0.0];
    }
}
