//! Pose of a planar target from its homography, with both solutions of the planar ambiguity:
//! IPPE (Collins & Bartoli, "Infinitesimal Plane-Based Pose Estimation", IJCV 2014), then VVS.

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, Rotation};
use nalgebra::{Matrix2, Matrix3, Point2, Point3, Translation3, Vector2, Vector3};

use super::homography::homography_dlt;
use super::vvs::{VvsSettings, refine_pose_vvs, reprojection_rms};
use super::{PlanarPoses, PoseSolution};
use crate::PoseError;

/// The two rotations of IPPE (Collins & Bartoli 2014, section 3; OpenCV's
/// `IPPE::PoseSolver::computeRotations`) from the Jacobian `j` of the plane-to-normalized-image
/// homography at the object origin and the image `(p, q)` of that origin.
///
/// With `Rv` the rotation taking the z axis to the viewing ray `(p, q, 1)`, `J = B A`, where
/// `B = [[1, 0, -p], [0, 1, -q]] Rv[:, 0..2]` and `A = Rv^T R[:, 0..2]` (top 2x2) divided by the
/// depth of the origin. The largest singular value `gamma` of `A` is `1 / depth`; `A / gamma` is
/// the top of two orthonormal columns whose third row is `+-(b0, b1)`: the two solutions.
fn ippe_rotations(j: &Matrix2<f64>, p: f64, q: f64) -> Option<(Rotation, Rotation, f64)> {
    // Rv: rotation about z x v by the angle between z and v = (p, q, 1)/|.|.
    let v = Vector3::new(p, q, 1.0).normalize();
    let s = (v.x * v.x + v.y * v.y).sqrt();
    let rv = if s < 1e-15 {
        Matrix3::identity()
    } else {
        let axis = Vector3::new(-v.y / s, v.x / s, 0.0);
        let k = kinesight_spatial::skew(&axis);
        Matrix3::identity() + k * s + k * k * (1.0 - v.z)
    };
    let b = Matrix2::new(
        rv[(0, 0)] - p * rv[(2, 0)],
        rv[(0, 1)] - p * rv[(2, 1)],
        rv[(1, 0)] - q * rv[(2, 0)],
        rv[(1, 1)] - q * rv[(2, 1)],
    );
    let a = b.try_inverse()? * j;
    // largest singular value of A, from A A^T
    let (a00, a01, a10, a11) = (a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
    let ata00 = a00 * a00 + a01 * a01;
    let ata01 = a00 * a10 + a01 * a11;
    let ata11 = a10 * a10 + a11 * a11;
    let gamma2 =
        0.5 * (ata00 + ata11 + ((ata00 - ata11) * (ata00 - ata11) + 4.0 * ata01 * ata01).sqrt());
    if !(gamma2 > 0.0 && gamma2.is_finite()) {
        return None;
    }
    let gamma = gamma2.sqrt();
    let r = a / gamma;
    let b0 = (1.0 - r[(0, 0)].powi(2) - r[(1, 0)].powi(2)).max(0.0).sqrt();
    let mut b1 = (1.0 - r[(0, 1)].powi(2) - r[(1, 1)].powi(2)).max(0.0).sqrt();
    // orthogonal columns: r00 r01 + r10 r11 + b0 b1 = 0
    if -(r[(0, 0)] * r[(0, 1)] + r[(1, 0)] * r[(1, 1)]) < 0.0 {
        b1 = -b1;
    }
    let build = |b0: f64, b1: f64| {
        let c0 = Vector3::new(r[(0, 0)], r[(1, 0)], b0);
        let c1 = Vector3::new(r[(0, 1)], r[(1, 1)], b1);
        let m = Matrix3::from_columns(&[c0, c1, c0.cross(&c1)]);
        orthonormalize_rotation(&(rv * m))
    };
    Some((build(b0, b1), build(-b0, -b1), gamma))
}

/// The rotation nearest to `m` (polar decomposition by SVD), with determinant +1.
pub fn orthonormalize_rotation(m: &Matrix3<f64>) -> Rotation {
    let svd = m.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Rotation::identity();
    };
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        let mut u2 = u;
        u2.column_mut(2).neg_mut();
        r = u2 * vt;
    }
    Rotation::from_matrix_unchecked(r)
}

/// The translation minimizing the algebraic error `sum |[x_i]_x (R X_i + t)|` (linear in `t`) for
/// normalized image points `(x_i, y_i)`: the 3x3 normal equations of
/// `t_x - x_i t_z = x_i (R X_i)_z - (R X_i)_x` and the same in y.
fn translation_for(
    r: &Rotation,
    object: &[Point3<f64>],
    normalized: &[Point2<f64>],
) -> Option<Vector3<f64>> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (x3, m) in object.iter().zip(normalized) {
        let rx = r * x3.coords;
        let rows = [
            (Vector3::new(1.0, 0.0, -m.x), m.x * rx.z - rx.x),
            (Vector3::new(0.0, 1.0, -m.y), m.y * rx.z - rx.y),
        ];
        for (a, b) in rows {
            ata += a * a.transpose();
            atb += a * b;
        }
    }
    ata.cholesky().map(|c| c.solve(&atb))
}

/// Both IPPE poses of points `object` on the plane `z = 0` of the object frame seen at
/// `image` (pixels), before refinement, sorted by RMS reprojection error.
pub(crate) fn ippe(
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> Result<[PoseSolution; 2], PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch { object: object.len(), image: image.len() });
    }
    if object.len() < 4 {
        return Err(PoseError::NotEnoughPoints {
            method: "planar pose",
            needed: 4,
            got: object.len(),
        });
    }
    if object.iter().any(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        || image.iter().any(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(PoseError::NonFinite("planar pose point"));
    }
    let scale = object.iter().map(|p| p.coords.xy().norm()).fold(0.0, f64::max);
    if object.iter().any(|p| p.z.abs() > 1e-9 * scale.max(1e-300)) {
        return Err(PoseError::Degenerate("planar pose object points must lie on z = 0"));
    }
    // Centre the model: IPPE evaluates the homography's Jacobian at the object origin.
    let n = object.len() as f64;
    let c = object.iter().fold(Vector2::zeros(), |a, p| a + p.coords.xy()) / n;
    let src: Vec<Point2<f64>> = object.iter().map(|p| Point2::from(p.coords.xy() - c)).collect();
    let normalized: Vec<Point2<f64>> = image
        .iter()
        .map(|m| {
            let (x, y) = k.normalized_from_pixel(m.x, m.y);
            Point2::new(x, y)
        })
        .collect();
    let h = homography_dlt(&src, &normalized)?;
    // image of the origin and Jacobian there
    let (p, q) = (h[(0, 2)] / h[(2, 2)], h[(1, 2)] / h[(2, 2)]);
    let j = Matrix2::new(
        (h[(0, 0)] - h[(2, 0)] * p) / h[(2, 2)],
        (h[(0, 1)] - h[(2, 1)] * p) / h[(2, 2)],
        (h[(1, 0)] - h[(2, 0)] * q) / h[(2, 2)],
        (h[(1, 1)] - h[(2, 1)] * q) / h[(2, 2)],
    );
    let (r1, r2, _) = ippe_rotations(&j, p, q).ok_or(PoseError::Degenerate("IPPE rotations"))?;
    let centred: Vec<Point3<f64>> = src.iter().map(|s| Point3::new(s.x, s.y, 0.0)).collect();
    let cvec = Vector3::new(c.x, c.y, 0.0);
    let solve = |r: Rotation| -> Result<PoseSolution, PoseError> {
        let t = translation_for(&r, &centred, &normalized)
            .ok_or(PoseError::Degenerate("planar pose translation"))?;
        // centred frame -> object frame: X_centred = X - c
        let pose = Pose::from_parts(Translation3::from(t - r * cvec), r);
        let err = reprojection_rms(&pose, object, image, k);
        Ok(PoseSolution { camera_from_object: pose, reprojection_error: err })
    };
    let (a, b) = (solve(r1)?, solve(r2)?);
    Ok(if a.reprojection_error <= b.reprojection_error { [a, b] } else { [b, a] })
}

/// Both poses of a planar target: object points on the plane `z = 0` of the object frame (at
/// least 4, no three collinear) seen at `image` (pixels, OpenCV convention).
///
/// The homography of the plane is decomposed by IPPE into the two poses of the planar ambiguity
/// (the two orientations that give nearly the same image of a small or distant plane), each is
/// refined by VVS ([`refine_pose_vvs`]), and the two are returned with their RMS reprojection
/// errors, the better first. For a well-observed target the second's error is much larger; for a
/// small, fronto-parallel or distant one they are close and either may be right. If both
/// refinements converge to the same pose, the two solutions are equal.
pub fn planar_pose(
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
    settings: &VvsSettings,
) -> Result<PlanarPoses, PoseError> {
    let [a, b] = ippe(object, image, k)?;
    let refine = |s: PoseSolution| -> PoseSolution {
        match refine_pose_vvs(&s.camera_from_object, object, image, k, settings) {
            Ok((pose, rep)) if rep.rms_error <= s.reprojection_error => {
                PoseSolution { camera_from_object: pose, reprojection_error: rep.rms_error }
            }
            _ => s,
        }
    };
    let (a, b) = (refine(a), refine(b));
    let (best, second) = if a.reprojection_error <= b.reprojection_error { (a, b) } else { (b, a) };
    Ok(PlanarPoses { best, second })
}
