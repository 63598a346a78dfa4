//! Lens distortion models, acting on normalized coordinates.
//!
//! A distortion model maps undistorted normalized coordinates `(x, y) = (X/Z, Y/Z)` [6.12] to
//! distorted ones `(x_d, y_d)`; the intrinsics then give pixels `u = cx + fx x_d`, `v = cy + fy y_d`
//! [6.18]. The book's [6.17]-[6.19] ignore distortion; with a model, [6.17] applies to the
//! distorted coordinates and undistortion inverts the model iteratively.
//!
//! * [`RadialTangential`]: OpenCV's pinhole model (ROS `plumb_bob`, and `rational_polynomial` when
//!   k4-k6 are used), coefficients in OpenCV's order `(k1, k2, p1, p2[, k3[, k4, k5, k6]])`:
//!   `r^2 = x^2 + y^2`,
//!   `x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)`,
//!   `y_d = y (1 + ...) / (1 + ...) + p1 (r^2 + 2 y^2) + 2 p2 x y`.
//! * [`Fisheye`]: OpenCV's `cv::fisheye` equidistant model (ROS `equidistant`, Kannala-Brandt with
//!   four terms): `r = sqrt(x^2 + y^2)`, `theta = atan(r)`,
//!   `theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)`,
//!   `(x_d, y_d) = (theta_d / r) (x, y)`.
//!
//! Every function here is allocation-free.

use nalgebra::Matrix2;

use crate::error::ProjectionError;

/// OpenCV's radial-tangential ("plumb bob") distortion, with the rational terms k4-k6.
///
/// Coefficients are in OpenCV's order; a 5-coefficient OpenCV vector `(k1, k2, p1, p2, k3)` has
/// `k4 = k5 = k6 = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RadialTangential {
    /// Radial coefficient of r^2 (numerator).
    pub k1: f64,
    /// Radial coefficient of r^4 (numerator).
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
    /// Radial coefficient of r^6 (numerator).
    pub k3: f64,
    /// Rational model: coefficient of r^2 in the denominator.
    pub k4: f64,
    /// Rational model: coefficient of r^4 in the denominator.
    pub k5: f64,
    /// Rational model: coefficient of r^6 in the denominator.
    pub k6: f64,
}

/// OpenCV's fisheye (equidistant, `cv::fisheye`) distortion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fisheye {
    /// Coefficient of theta^3.
    pub k1: f64,
    /// Coefficient of theta^5.
    pub k2: f64,
    /// Coefficient of theta^7.
    pub k3: f64,
    /// Coefficient of theta^9.
    pub k4: f64,
}

/// A camera's lens distortion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Distortion {
    /// The ideal pinhole: `(x_d, y_d) = (x, y)`.
    #[default]
    None,
    /// OpenCV's radial-tangential model (ROS `plumb_bob` / `rational_polynomial`).
    RadialTangential(RadialTangential),
    /// OpenCV's fisheye model (ROS `equidistant`).
    Fisheye(Fisheye),
}

/// Stopping rule of iterative undistortion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UndistortOptions {
    /// Largest accepted residual `|distort(x) - x_d|` (infinity norm, normalized coordinates),
    /// relative to `max(1, |x_d|)`. Newton's method converges quadratically, so the returned
    /// residual is usually far below it.
    pub tolerance: f64,
    /// Newton iterations allowed.
    pub max_iterations: usize,
}

impl Default for UndistortOptions {
    /// `tolerance = 1e-12`, `max_iterations = 30`.
    fn default() -> Self {
        Self { tolerance: 1e-12, max_iterations: 30 }
    }
}

impl RadialTangential {
    /// The 5-coefficient model `(k1, k2, p1, p2, k3)` (ROS `plumb_bob`).
    pub fn new(k1: f64, k2: f64, p1: f64, p2: f64, k3: f64) -> Self {
        Self { k1, k2, p1, p2, k3, ..Self::default() }
    }

    /// The 8-coefficient rational model `(k1, k2, p1, p2, k3, k4, k5, k6)` (ROS
    /// `rational_polynomial`).
    #[allow(clippy::too_many_arguments)]
    pub fn rational(
        k1: f64,
        k2: f64,
        p1: f64,
        p2: f64,
        k3: f64,
        k4: f64,
        k5: f64,
        k6: f64,
    ) -> Self {
        Self { k1, k2, p1, p2, k3, k4, k5, k6 }
    }

    /// From an OpenCV coefficient vector of length 4, 5 or 8 (`None` for other lengths).
    pub fn from_coefficients(c: &[f64]) -> Option<Self> {
        match *c {
            [k1, k2, p1, p2] => Some(Self::new(k1, k2, p1, p2, 0.0)),
            [k1, k2, p1, p2, k3] => Some(Self::new(k1, k2, p1, p2, k3)),
            [k1, k2, p1, p2, k3, k4, k5, k6] => {
                Some(Self::rational(k1, k2, p1, p2, k3, k4, k5, k6))
            }
            _ => None,
        }
    }

    /// The coefficients in OpenCV's order `(k1, k2, p1, p2, k3, k4, k5, k6)`.
    pub fn coefficients(&self) -> [f64; 8] {
        [self.k1, self.k2, self.p1, self.p2, self.k3, self.k4, self.k5, self.k6]
    }

    /// Whether the rational terms k4-k6 are used (then files say `rational_polynomial`).
    pub fn is_rational(&self) -> bool {
        self.k4 != 0.0 || self.k5 != 0.0 || self.k6 != 0.0
    }

    /// Whether every coefficient is zero (the model is the identity).
    pub fn is_zero(&self) -> bool {
        self.coefficients().iter().all(|&c| c == 0.0)
    }

    /// Distorted normalized coordinates of `(x, y)` (module docs' formula).
    #[inline]
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let num = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let den = 1.0 + r2 * (self.k4 + r2 * (self.k5 + r2 * self.k6));
        let radial = num / den;
        let xy = x * y;
        (
            x * radial + 2.0 * self.p1 * xy + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * xy,
        )
    }

    /// Distorted coordinates, the Jacobian `d(x_d, y_d)/d(x, y)` and the radial factor.
    #[inline]
    fn distort_full(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>, f64) {
        let r2 = x * x + y * y;
        let num = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let den = 1.0 + r2 * (self.k4 + r2 * (self.k5 + r2 * self.k6));
        let dnum = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        let dden = self.k4 + r2 * (2.0 * self.k5 + 3.0 * self.k6 * r2);
        let inv_den = 1.0 / den;
        let radial = num * inv_den;
        // d radial / d r^2
        let dradial = (dnum - radial * dden) * inv_den;
        let xy = x * y;
        let d = (
            x * radial + 2.0 * self.p1 * xy + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * xy,
        );
        // d(r^2)/dx = 2x: the Jacobian is symmetric.
        let off = 2.0 * xy * dradial + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dradial + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            off,
            off,
            radial + 2.0 * y * y * dradial + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (d, j, radial)
    }

    /// Distorted coordinates and the Jacobian `d(x_d, y_d)/d(x, y)`.
    #[inline]
    pub fn distort_with_jacobian(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>) {
        let (d, j, _) = self.distort_full(x, y);
        (d, j)
    }

    /// The largest radius `r` (normalized coordinates, scanned up to `r_max`) below which the
    /// radial map `r -> r (1 + k1 r^2 + ...)/(1 + k4 r^2 + ...)` is increasing, i.e. where the
    /// radial part of the model is invertible; `r_max` when it is increasing on the whole range.
    /// Tangential terms are ignored. Not a hot path (a scan and a bisection).
    pub fn monotonic_radius(&self, r_max: f64) -> f64 {
        let slope = |r: f64| {
            let rad = RadialTangential { p1: 0.0, p2: 0.0, ..*self };
            rad.distort_full(r, 0.0).1[(0, 0)]
        };
        let steps = 4000;
        let mut prev = 0.0;
        for i in 1..=steps {
            let r = r_max * i as f64 / steps as f64;
            let s = slope(r);
            if s.is_nan() || s <= 0.0 {
                let (mut lo, mut hi) = (prev, r);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if slope(mid) > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return lo;
            }
            prev = r;
        }
        r_max
    }
}

impl Fisheye {
    /// The model with coefficients `(k1, k2, k3, k4)`.
    pub fn new(k1: f64, k2: f64, k3: f64, k4: f64) -> Self {
        Self { k1, k2, k3, k4 }
    }

    /// The coefficients `(k1, k2, k3, k4)`.
    pub fn coefficients(&self) -> [f64; 4] {
        [self.k1, self.k2, self.k3, self.k4]
    }

    /// `theta_d(theta)` and its derivative.
    #[inline]
    fn theta_d(&self, theta: f64) -> (f64, f64) {
        let t2 = theta * theta;
        let poly = 1.0 + t2 * (self.k1 + t2 * (self.k2 + t2 * (self.k3 + t2 * self.k4)));
        let dpoly = 1.0
            + t2 * (3.0 * self.k1
                + t2 * (5.0 * self.k2 + t2 * (7.0 * self.k3 + t2 * 9.0 * self.k4)));
        (theta * poly, dpoly)
    }

    /// Distorted normalized coordinates of `(x, y)` (module docs' formula).
    #[inline]
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r = x.hypot(y);
        if r == 0.0 {
            return (x, y);
        }
        let (td, _) = self.theta_d(r.atan());
        let s = td / r;
        (s * x, s * y)
    }

    /// Distorted coordinates, Jacobian, the scale `theta_d / r` and `d theta_d / d theta`.
    #[inline]
    fn distort_full(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>, f64, f64) {
        let r = x.hypot(y);
        if r == 0.0 {
            return ((x, y), Matrix2::identity(), 1.0, 1.0);
        }
        let theta = r.atan();
        let (td, dtd) = self.theta_d(theta);
        let s = td / r;
        // d theta / d r = 1 / (1 + r^2); d(s a)/da = s + (a/r)^2 (theta_d' theta' - s):
        // written with the unit direction n = (x, y)/r there is no 1/r^3 cancellation.
        let c = dtd / (1.0 + r * r) - s;
        let (nx, ny) = (x / r, y / r);
        let j = Matrix2::new(s + c * nx * nx, c * nx * ny, c * nx * ny, s + c * ny * ny);
        ((s * x, s * y), j, s, dtd)
    }

    /// Distorted coordinates and the Jacobian `d(x_d, y_d)/d(x, y)`.
    #[inline]
    pub fn distort_with_jacobian(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>) {
        let (d, j, _, _) = self.distort_full(x, y);
        (d, j)
    }
}

impl Distortion {
    /// Whether this is the ideal pinhole (no distortion).
    pub fn is_none(&self) -> bool {
        matches!(self, Distortion::None)
    }

    /// The ROS `distortion_model` name: `plumb_bob` (also for [`Distortion::None`], with zero
    /// coefficients), `rational_polynomial` or `equidistant`.
    pub fn model_name(&self) -> &'static str {
        match self {
            Distortion::None => "plumb_bob",
            Distortion::RadialTangential(rt) if rt.is_rational() => "rational_polynomial",
            Distortion::RadialTangential(_) => "plumb_bob",
            Distortion::Fisheye(_) => "equidistant",
        }
    }

    /// The coefficient vector as files store it: 5 for `plumb_bob` (and `None`), 8 for
    /// `rational_polynomial`, 4 for `equidistant`. Returns the array and the used length.
    pub fn coefficients(&self) -> ([f64; 8], usize) {
        match self {
            Distortion::None => ([0.0; 8], 5),
            Distortion::RadialTangential(rt) => {
                (rt.coefficients(), if rt.is_rational() { 8 } else { 5 })
            }
            Distortion::Fisheye(f) => {
                let mut c = [0.0; 8];
                c[..4].copy_from_slice(&f.coefficients());
                (c, 4)
            }
        }
    }

    /// Distorted normalized coordinates of undistorted `(x, y)`.
    #[inline]
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        match self {
            Distortion::None => (x, y),
            Distortion::RadialTangential(rt) => rt.distort(x, y),
            Distortion::Fisheye(f) => f.distort(x, y),
        }
    }

    /// Distorted coordinates and the Jacobian `d(x_d, y_d)/d(x, y)`.
    #[inline]
    pub fn distort_with_jacobian(&self, x: f64, y: f64) -> ((f64, f64), Matrix2<f64>) {
        match self {
            Distortion::None => ((x, y), Matrix2::identity()),
            Distortion::RadialTangential(rt) => rt.distort_with_jacobian(x, y),
            Distortion::Fisheye(f) => f.distort_with_jacobian(x, y),
        }
    }

    /// Distorted coordinates and Jacobian, or [`ProjectionError::OutsideValidRegion`] where the
    /// model folds over (radial factor or Jacobian determinant not positive; fisheye:
    /// `d theta_d / d theta <= 0`), or [`ProjectionError::NotFinite`].
    #[inline]
    pub fn distort_checked(
        &self,
        x: f64,
        y: f64,
    ) -> Result<((f64, f64), Matrix2<f64>), ProjectionError> {
        let (d, j) = match self {
            Distortion::None => ((x, y), Matrix2::identity()),
            Distortion::RadialTangential(rt) => {
                let (d, j, radial) = rt.distort_full(x, y);
                if !(radial > 0.0 && j.determinant() > 0.0) {
                    return Err(if radial.is_finite() {
                        ProjectionError::OutsideValidRegion
                    } else {
                        ProjectionError::NotFinite
                    });
                }
                (d, j)
            }
            Distortion::Fisheye(f) => {
                let (d, j, s, dtd) = f.distort_full(x, y);
                if !(s > 0.0 && dtd > 0.0) {
                    return Err(if s.is_finite() {
                        ProjectionError::OutsideValidRegion
                    } else {
                        ProjectionError::NotFinite
                    });
                }
                (d, j)
            }
        };
        if d.0.is_finite() && d.1.is_finite() && j.iter().all(|v| v.is_finite()) {
            Ok((d, j))
        } else {
            Err(ProjectionError::NotFinite)
        }
    }

    /// Undistorted normalized coordinates of distorted `(x_d, y_d)`, with the default
    /// [`UndistortOptions`] (residual below 1e-12).
    #[inline]
    pub fn undistort(&self, xd: f64, yd: f64) -> Result<(f64, f64), ProjectionError> {
        self.undistort_with(xd, yd, &UndistortOptions::default())
    }

    /// Undistorted normalized coordinates of distorted `(x_d, y_d)`.
    ///
    /// Radial-tangential: Newton's method on the 2-D map with its analytic Jacobian, started at
    /// `(x_d, y_d)`, with step halving when the residual grows (OpenCV's `undistortPoints` runs
    /// a fixed-point iteration, 5 iterations by default, far from 1e-12 on strong distortion).
    /// Fisheye: Newton's method on `theta_d(theta) = |(x_d, y_d)|` as in `cv::fisheye`, then
    /// `r = tan(theta)`. Errors: [`ProjectionError::NotConverged`] when the tolerance is not
    /// reached, [`ProjectionError::OutsideValidRegion`] when the solution lies where the model
    /// folds over (or at `theta >= 90` degrees), [`ProjectionError::NotFinite`] for NaN input.
    pub fn undistort_with(
        &self,
        xd: f64,
        yd: f64,
        options: &UndistortOptions,
    ) -> Result<(f64, f64), ProjectionError> {
        if !(xd.is_finite() && yd.is_finite()) {
            return Err(ProjectionError::NotFinite);
        }
        match self {
            Distortion::None => Ok((xd, yd)),
            Distortion::RadialTangential(rt) => undistort_radial_tangential(rt, xd, yd, options),
            Distortion::Fisheye(f) => undistort_fisheye(f, xd, yd, options),
        }
    }
}

fn undistort_radial_tangential(
    rt: &RadialTangential,
    xd: f64,
    yd: f64,
    options: &UndistortOptions,
) -> Result<(f64, f64), ProjectionError> {
    let tol = options.tolerance * xd.abs().max(yd.abs()).max(1.0);
    // One evaluation of the model (value and Jacobian) per iteration: at each accepted iterate
    // it gives both the residual and the next Newton matrix.
    let (mut x, mut y) = (xd, yd);
    let ((dx, dy), mut j, mut radial) = rt.distort_full(x, y);
    let (mut ex, mut ey) = (dx - xd, dy - yd);
    let mut norm = ex.abs().max(ey.abs());
    let mut iterations = 0;
    while norm.is_nan() || norm > tol {
        if iterations == options.max_iterations || !norm.is_finite() {
            return Err(ProjectionError::NotConverged { iterations, residual: norm });
        }
        iterations += 1;
        let det = j.determinant();
        if det.is_nan() || det <= 0.0 {
            return Err(ProjectionError::OutsideValidRegion);
        }
        // Newton step J^-1 e (explicit 2x2 inverse), halved while the residual grows.
        let sx = (j[(1, 1)] * ex - j[(0, 1)] * ey) / det;
        let sy = (j[(0, 0)] * ey - j[(1, 0)] * ex) / det;
        let mut alpha = 1.0;
        loop {
            let (nx, ny) = (x - alpha * sx, y - alpha * sy);
            let ((dx, dy), nj, nradial) = rt.distort_full(nx, ny);
            let (nex, ney) = (dx - xd, dy - yd);
            let n = nex.abs().max(ney.abs());
            if n < norm || alpha < 1e-3 {
                (x, y, ex, ey, norm, j, radial) = (nx, ny, nex, ney, n, nj, nradial);
                break;
            }
            alpha *= 0.5;
        }
    }
    // The solution must lie where the model is invertible, or it is one of several preimages.
    let det = j.determinant();
    if !(radial > 0.0 && det > 0.0) {
        return Err(ProjectionError::OutsideValidRegion);
    }
    // One more Newton step: the residual test stops up to `tol` away, one step more lands at
    // rounding level (quadratic convergence). Kept only if it does not make things worse.
    if norm > 0.0 {
        let nx = x - (j[(1, 1)] * ex - j[(0, 1)] * ey) / det;
        let ny = y - (j[(0, 0)] * ey - j[(1, 0)] * ex) / det;
        let (dx, dy) = rt.distort(nx, ny);
        if (dx - xd).abs().max((dy - yd).abs()) <= norm {
            return Ok((nx, ny));
        }
    }
    Ok((x, y))
}

fn undistort_fisheye(
    f: &Fisheye,
    xd: f64,
    yd: f64,
    options: &UndistortOptions,
) -> Result<(f64, f64), ProjectionError> {
    let td = xd.hypot(yd);
    if td == 0.0 {
        return Ok((xd, yd));
    }
    let tol = options.tolerance * td.max(1.0);
    let mut theta = td;
    let mut iterations = 0;
    loop {
        let (value, slope) = f.theta_d(theta);
        let residual = value - td;
        if residual.abs() <= tol {
            // One more Newton step, as for the radial-tangential model, if it helps.
            if residual != 0.0 && slope > 0.0 {
                let polished = theta - residual / slope;
                if (f.theta_d(polished).0 - td).abs() <= residual.abs() {
                    theta = polished;
                }
            }
            break;
        }
        if iterations == options.max_iterations || !residual.is_finite() {
            return Err(ProjectionError::NotConverged { iterations, residual: residual.abs() });
        }
        if slope.is_nan() || slope <= 0.0 {
            return Err(ProjectionError::OutsideValidRegion);
        }
        iterations += 1;
        theta -= residual / slope;
    }
    let (_, slope) = f.theta_d(theta);
    if !((0.0..std::f64::consts::FRAC_PI_2).contains(&theta) && slope > 0.0) {
        return Err(ProjectionError::OutsideValidRegion);
    }
    let scale = theta.tan() / td;
    Ok((xd * scale, yd * scale))
}
