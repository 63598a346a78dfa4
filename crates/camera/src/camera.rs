//! A calibrated camera: intrinsics, distortion and image size; projection and unprojection.

use nalgebra::{Matrix2, Matrix2x3, Point3, Unit, Vector3};

use crate::distortion::{Distortion, UndistortOptions};
use crate::error::{CameraError, ProjectionError};
use crate::pinhole::Intrinsics;

/// A calibrated camera: pinhole intrinsics [6.17]-[6.18], a lens distortion model and the image
/// size the calibration belongs to.
///
/// Pixels follow the project's convention (OpenCV's): the centre of the top-left pixel is
/// `(0, 0)`, so the image covers `[-0.5, width - 0.5] x [-0.5, height - 0.5]`.
///
/// Projection chain: `(X, Y, Z)` -> `(x, y) = (X/Z, Y/Z)` [6.12] -> distortion `(x_d, y_d)` ->
/// `(u, v) = (cx + fx x_d, cy + fy y_d)` [6.18]. Unprojection inverts it: [6.17] then iterative
/// undistortion. All of these allocate nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Focal lengths and principal point, in pixels.
    pub intrinsics: Intrinsics,
    /// The lens distortion.
    pub distortion: Distortion,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// A camera, checked with [`Camera::validate`].
    pub fn new(
        intrinsics: Intrinsics,
        distortion: Distortion,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        let camera = Self { intrinsics, distortion, width, height };
        camera.validate()?;
        Ok(camera)
    }

    /// A distortion-free camera (ViSP's `perspectiveProjWithoutDistortion`), checked.
    pub fn pinhole(intrinsics: Intrinsics, width: u32, height: u32) -> Result<Self, CameraError> {
        Self::new(intrinsics, Distortion::None, width, height)
    }

    /// Checks the intrinsics ([`Intrinsics::validate`]), a non-zero image size and finite
    /// distortion coefficients.
    pub fn validate(&self) -> Result<(), CameraError> {
        self.intrinsics.validate()?;
        if self.width == 0 {
            return Err(CameraError::invalid("width", "image width must be positive"));
        }
        if self.height == 0 {
            return Err(CameraError::invalid("height", "image height must be positive"));
        }
        let (c, n) = self.distortion.coefficients();
        const RT: [&str; 8] = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"];
        const FE: [&str; 4] = ["k1", "k2", "k3", "k4"];
        for (i, &v) in c[..n].iter().enumerate() {
            if !v.is_finite() {
                let name =
                    if matches!(self.distortion, Distortion::Fisheye(_)) { FE[i] } else { RT[i] };
                return Err(CameraError::invalid(
                    name,
                    format!("distortion coefficient is not finite ({v})"),
                ));
            }
        }
        Ok(())
    }

    /// Whether pixel `(u, v)` lies on the image, `[-0.5, width - 0.5) x [-0.5, height - 0.5)`.
    #[inline]
    pub fn contains(&self, u: f64, v: f64) -> bool {
        (-0.5..self.width as f64 - 0.5).contains(&u)
            && (-0.5..self.height as f64 - 0.5).contains(&v)
    }

    /// Pixel of a point in the camera frame: [6.12], distortion, [6.18].
    ///
    /// Errors: [`ProjectionError::BehindCamera`] for `Z <= 0`,
    /// [`ProjectionError::OutsideValidRegion`] where the distortion model folds over (a point far
    /// outside the field of view would otherwise land on a wrong pixel), and
    /// [`ProjectionError::NotFinite`]. The fold test is local (the sign of the distortion
    /// Jacobian's determinant): a polynomial that folds and unfolds again far outside the image
    /// passes it there; [`RadialTangential::monotonic_radius`](crate::RadialTangential::monotonic_radius)
    /// bounds the valid field for such models.
    #[inline]
    pub fn project(&self, point: &Point3<f64>) -> Result<(f64, f64), ProjectionError> {
        let (x, y) = normalized_of(point)?;
        self.project_normalized(x, y)
    }

    /// Pixel of a point and the Jacobian `d(u, v)/d(X, Y, Z)`:
    /// `diag(fx, fy) D [[1/Z, 0, -X/Z^2], [0, 1/Z, -Y/Z^2]]`, with `D = d(x_d, y_d)/d(x, y)` the
    /// distortion Jacobian and the last factor [6.13]'s. Errors as [`Camera::project`].
    #[inline]
    pub fn project_with_jacobian(
        &self,
        point: &Point3<f64>,
    ) -> Result<((f64, f64), Matrix2x3<f64>), ProjectionError> {
        let (x, y) = normalized_of(point)?;
        let (pixel, jn) = self.project_normalized_with_jacobian(x, y)?;
        let iz = 1.0 / point.z;
        // jn times [6.13]'s d(x, y)/d(X, Y, Z) = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]], written out.
        let (a, b, c, d) = (jn[(0, 0)] * iz, jn[(0, 1)] * iz, jn[(1, 0)] * iz, jn[(1, 1)] * iz);
        Ok((pixel, Matrix2x3::new(a, b, -(a * x + b * y), c, d, -(c * x + d * y))))
    }

    /// Pixel of undistorted normalized coordinates `(x, y)`: distortion then [6.18]. Errors
    /// where the distortion model folds over and for non-finite values.
    #[inline]
    pub fn project_normalized(&self, x: f64, y: f64) -> Result<(f64, f64), ProjectionError> {
        Ok(self.project_normalized_with_jacobian(x, y)?.0)
    }

    /// Pixel of undistorted normalized coordinates and the Jacobian `d(u, v)/d(x, y) =
    /// diag(fx, fy) D` (reduces to [6.19]'s `diag(fx, fy)` without distortion).
    #[inline]
    pub fn project_normalized_with_jacobian(
        &self,
        x: f64,
        y: f64,
    ) -> Result<((f64, f64), Matrix2<f64>), ProjectionError> {
        if !(x.is_finite() && y.is_finite()) {
            return Err(ProjectionError::NotFinite);
        }
        let ((xd, yd), d) = self.distortion.distort_checked(x, y)?;
        let k = &self.intrinsics;
        let pixel = k.pixel_from_normalized(xd, yd);
        let j =
            Matrix2::new(k.fx * d[(0, 0)], k.fx * d[(0, 1)], k.fy * d[(1, 0)], k.fy * d[(1, 1)]);
        Ok((pixel, j))
    }

    /// Undistorted normalized coordinates `(x, y)` of a pixel: [6.17] then iterative
    /// undistortion (residual below 1e-12; see [`Distortion::undistort_with`]). The ray through
    /// the pixel is `(x, y, 1)`.
    #[inline]
    pub fn unproject(&self, u: f64, v: f64) -> Result<(f64, f64), ProjectionError> {
        self.unproject_with(u, v, &UndistortOptions::default())
    }

    /// [`Camera::unproject`] with explicit stopping rules.
    #[inline]
    pub fn unproject_with(
        &self,
        u: f64,
        v: f64,
        options: &UndistortOptions,
    ) -> Result<(f64, f64), ProjectionError> {
        let (xd, yd) = self.intrinsics.normalized_from_pixel(u, v);
        self.distortion.undistort_with(xd, yd, options)
    }

    /// The unit ray (camera frame) through a pixel: `(x, y, 1) / |(x, y, 1)|`.
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> Result<Unit<Vector3<f64>>, ProjectionError> {
        let (x, y) = self.unproject(u, v)?;
        Ok(Unit::new_normalize(Vector3::new(x, y, 1.0)))
    }

    /// The pixel of the same ray in the distortion-free camera with the same intrinsics (what
    /// `cv::undistortPoints(src, dst, K, D, noArray(), K)` returns): unproject, then [6.18].
    #[inline]
    pub fn undistort_pixel(&self, u: f64, v: f64) -> Result<(f64, f64), ProjectionError> {
        let (x, y) = self.unproject(u, v)?;
        Ok(self.intrinsics.pixel_from_normalized(x, y))
    }

    /// [`Camera::undistort_pixel`] for many pixels. `out` is cleared and filled with one result
    /// per pixel, reusing its capacity (no allocation once it is large enough).
    pub fn undistort_points(
        &self,
        pixels: &[(f64, f64)],
        out: &mut Vec<Result<(f64, f64), ProjectionError>>,
    ) {
        out.clear();
        out.extend(pixels.iter().map(|&(u, v)| self.undistort_pixel(u, v)));
    }

    /// [`Camera::unproject`] for many pixels: undistorted normalized coordinates, one result per
    /// pixel, into `out` (cleared first, capacity reused).
    pub fn unproject_points(
        &self,
        pixels: &[(f64, f64)],
        out: &mut Vec<Result<(f64, f64), ProjectionError>>,
    ) {
        out.clear();
        out.extend(pixels.iter().map(|&(u, v)| self.unproject(u, v)));
    }
}

/// `(X/Z, Y/Z)` [6.12], for points in front of the camera.
#[inline]
fn normalized_of(p: &Point3<f64>) -> Result<(f64, f64), ProjectionError> {
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return Err(ProjectionError::NotFinite);
    }
    if p.z <= 0.0 {
        return Err(ProjectionError::BehindCamera { z: p.z });
    }
    Ok((p.x / p.z, p.y / p.z))
}
