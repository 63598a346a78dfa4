//! The pinhole model without distortion.

use nalgebra::Matrix3;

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
}
