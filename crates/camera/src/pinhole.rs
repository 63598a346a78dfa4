//! The pinhole model without distortion.

use nalgebra::{Matrix2, Matrix3};

use crate::error::CameraError;

/// Pinhole intrinsics in pixels: `u = cx + fx x`, `v = cy + fy y` for normalized coordinates
/// `(x, y) = (X/Z, Y/Z)` ([6.12], [6.17]). ViSP's `px, py, u0, v0` are `fx, fy, cx, cy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length in pixels along u (ViSP's px).
    pub fx: f64,
    /// Focal length in pixels along v (ViSP's py).
    pub fy: f64,
    /// Principal point, u coordinate (ViSP's u0).
    pub cx: f64,
    /// Principal point, v coordinate (ViSP's v0).
    pub cy: f64,
}

impl Intrinsics {
    /// Intrinsics from focal lengths and principal point, all in pixels.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self { fx, fy, cx, cy }
    }

    /// Pixel coordinates of normalized coordinates [6.17].
    #[inline]
    pub fn pixel_from_normalized(&self, x: f64, y: f64) -> (f64, f64) {
        (self.cx + self.fx * x, self.cy + self.fy * y)
    }

    /// Normalized coordinates of pixel coordinates [6.18].
    #[inline]
    pub fn normalized_from_pixel(&self, u: f64, v: f64) -> (f64, f64) {
        ((u - self.cx) / self.fx, (v - self.cy) / self.fy)
    }

    /// The camera matrix `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Intrinsics of a camera matrix `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, checked with
    /// [`Intrinsics::validate`]. A non-zero skew `K[0][1]`, a last row other than `(0, 0, 1)` or
    /// a non-zero `K[1][0]` is an error: the models here have no skew.
    pub fn from_matrix(k: &Matrix3<f64>) -> Result<Self, CameraError> {
        let names =
            [["fx", "skew", "cx"], ["K[1][0]", "fy", "cy"], ["K[2][0]", "K[2][1]", "K[2][2]"]];
        for (r, row) in names.iter().enumerate() {
            for (c, name) in row.iter().enumerate() {
                if !k[(r, c)].is_finite() {
                    return Err(CameraError::invalid(name, format!("not finite ({})", k[(r, c)])));
                }
            }
        }
        let scale = k[(0, 0)].abs().max(k[(1, 1)].abs()).max(1.0);
        if k[(0, 1)].abs() > 1e-12 * scale {
            return Err(CameraError::invalid(
                "skew",
                format!("K[0][1] = {} (skew is not supported)", k[(0, 1)]),
            ));
        }
        for (r, c, want) in [(1, 0, 0.0), (2, 0, 0.0), (2, 1, 0.0), (2, 2, 1.0)] {
            if k[(r, c)] != want {
                return Err(CameraError::invalid(
                    names[r][c],
                    format!("K[{r}][{c}] = {}, expected {want}", k[(r, c)]),
                ));
            }
        }
        let i = Self::new(k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]);
        i.validate()?;
        Ok(i)
    }

    /// Checks that the focal lengths are finite and positive and the principal point finite.
    pub fn validate(&self) -> Result<(), CameraError> {
        for (name, f) in [("fx", self.fx), ("fy", self.fy)] {
            if !(f.is_finite() && f > 0.0) {
                return Err(CameraError::invalid(
                    name,
                    format!("focal length must be finite and positive, found {f}"),
                ));
            }
        }
        for (name, c) in [("cx", self.cx), ("cy", self.cy)] {
            if !c.is_finite() {
                return Err(CameraError::invalid(
                    name,
                    format!("principal point must be finite, found {c}"),
                ));
            }
        }
        Ok(())
    }

    /// `d(u, v)/d(x, y) = diag(fx, fy)`, the factor of the pixel interaction matrix
    /// `L_{x_p} = diag(fx, fy) L_x` [6.19].
    #[inline]
    pub fn pixel_jacobian(&self) -> Matrix2<f64> {
        Matrix2::new(self.fx, 0.0, 0.0, self.fy)
    }
}
