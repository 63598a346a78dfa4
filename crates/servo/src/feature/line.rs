//! Straight lines `(rho, theta)` [6.24]-[6.31], the limbs of a cylinder, and segments.

use kinesight_spatial::Pose;
use nalgebra::Vector3;

use super::model::{Cylinder3d, Line3d, to_camera};
use super::{Feature, ImagePoint, Row, combine, point_rows, wrap_angle};
use crate::error::{ServoError, finite, positive_depth};

/// An image line `x cos(theta) + y sin(theta) - rho = 0` [6.27] (ViSP's `vpFeatureLine`), with
/// the plane `1/Z = A x + B y + C` [6.25] that gives the depth of its points (any plane
/// containing the 3-D line but not the optical centre, or the limb plane of a cylinder).
///
/// `(rho, theta)` and `(-rho, theta + pi)` are the same line. A task keeps the representation
/// of each line continuous in time: every new measurement is turned to the representation
/// closest to the previous one ([`Feature::align_to`]), so a detector's normalisation (e.g.
/// `rho >= 0`) cannot make theta jump by pi; the theta error is wrapped into `(-pi, pi]`.
/// The first measurement is taken as given, so current and desired lines must follow the same
/// convention (both from the model, or both from the same detector). Aligning to the desired
/// line instead (shortest rotation per line) is not done: for large rotations it asks each line
/// to go to its mirror image and the task falls into a local minimum (ViSP's case V21).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFeature {
    /// Signed distance of the line to the principal point.
    pub rho: f64,
    /// Angle of the line's normal.
    pub theta: f64,
    /// Depth plane coefficient A of `1/Z = A x + B y + C`.
    pub a: f64,
    /// Depth plane coefficient B.
    pub b: f64,
    /// Depth plane coefficient C.
    pub c: f64,
}

impl LineFeature {
    /// From a measurement `(rho, theta)` and the depth plane `1/Z = A x + B y + C`.
    pub fn new(rho: f64, theta: f64, a: f64, b: f64, c: f64) -> Result<Self, ServoError> {
        for (v, w) in [
            (rho, "line rho"),
            (theta, "line theta"),
            (a, "line plane A"),
            (b, "line plane B"),
            (c, "line plane C"),
        ] {
            finite(v, w)?;
        }
        Ok(Self { rho, theta, a, b, c })
    }

    /// From the two planes of [6.24] in the camera frame: `h1 = (A1, B1, C1, D1)`,
    /// `A1 X + B1 Y + C1 Z + D1 = 0` (must not contain the optical centre, `D1 != 0`), and
    /// `h2 = (A2, B2, C2)`, `A2 X + B2 Y + C2 Z = 0` (through the optical centre).
    pub fn from_planes(h1: [f64; 4], h2: [f64; 3]) -> Result<Self, ServoError> {
        if h1[3].abs() < 1e-300 {
            return Err(ServoError::Degenerate {
                feature: "line",
                reason: "plane h1 contains the optical centre (D1 = 0)",
            });
        }
        // [6.25]
        let (a, b, c) = (-h1[0] / h1[3], -h1[1] / h1[3], -h1[2] / h1[3]);
        Self::from_image_coefficients(h2[0], h2[1], h2[2], [a, b, c])
    }

    /// From the image line `a x + b y + c = 0` [6.26] and the depth plane `(A, B, C)`:
    /// `theta = atan2(b, a)`, `rho = -c / hypot(a, b)` [6.27].
    pub fn from_image_coefficients(
        a: f64,
        b: f64,
        c: f64,
        plane: [f64; 3],
    ) -> Result<Self, ServoError> {
        let n = a.hypot(b);
        if !(n > 1e-300) || !n.is_finite() {
            return Err(ServoError::Degenerate {
                feature: "line",
                reason: "the line projects to a point (it contains the optical centre)",
            });
        }
        Self::new(-c / n, b.atan2(a), plane[0], plane[1], plane[2])
    }

    /// The line through two image points, with the depth plane `(A, B, C)`.
    pub fn from_image_points(
        p1: (f64, f64),
        p2: (f64, f64),
        plane: [f64; 3],
    ) -> Result<Self, ServoError> {
        let (x1, y1) = p1;
        let (x2, y2) = p2;
        Self::from_image_coefficients(y1 - y2, x2 - x1, x1 * y2 - x2 * y1, plane)
    }

    /// The image of the 3-D line `line` (object frame) seen from `camera_from_object`. The
    /// depth plane is the plane containing the line and perpendicular to the plane through the
    /// optical centre (`[6.31]` does not depend on that choice).
    pub fn from_model(camera_from_object: &Pose, line: &Line3d) -> Result<Self, ServoError> {
        let l = line.transformed(camera_from_object);
        Self::from_camera_line(&l.point, &l.direction)
    }

    /// The image of a 3-D line given in the camera frame.
    pub fn from_camera_line(
        point: &Vector3<f64>,
        direction: &Vector3<f64>,
    ) -> Result<Self, ServoError> {
        let d = direction.normalize();
        // h2: the plane through C and the line
        let n = point.cross(&d);
        if n.norm() < 1e-12 * point.norm().max(1e-300) {
            return Err(ServoError::Degenerate {
                feature: "line",
                reason: "the 3-D line passes through the optical centre",
            });
        }
        // h1: contains the line, normal m = d x n (perpendicular to both); m.X = m.P
        let m = d.cross(&n);
        let mp = m.dot(point);
        let plane = [m.x / mp, m.y / mp, m.z / mp];
        Self::from_image_coefficients(n.x, n.y, n.z, plane)
    }

    /// `lambda_rho` and `lambda_theta` of [6.31].
    #[inline]
    fn lambdas(&self) -> (f64, f64, f64, f64) {
        let (s, c) = self.theta.sin_cos();
        let lr = -self.a * self.rho * c - self.b * self.rho * s - self.c;
        let lt = -self.a * s + self.b * c;
        (lr, lt, s, c)
    }
}

impl Feature for LineFeature {
    fn dim(&self) -> usize {
        2
    }
    fn value(&self, out: &mut [f64]) {
        out[0] = self.rho;
        out[1] = self.theta;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        out[0] = self.rho - desired.rho;
        out[1] = wrap_angle(self.theta - desired.theta);
    }
    fn interaction(&self, out: &mut [Row]) {
        // [6.31]
        let (lr, lt, s, c) = self.lambdas();
        let r = self.rho;
        out[0] = [lr * c, lr * s, -lr * r, (1.0 + r * r) * s, -(1.0 + r * r) * c, 0.0];
        out[1] = [lt * c, lt * s, -lt * r, -r * c, -r * s, -1.0];
    }
    fn align_to(&mut self, desired: &Self) {
        // (rho, theta) ~ (-rho, theta + pi): keep the representation closest to the desired one
        let direct = wrap_angle(self.theta - desired.theta).abs();
        let flipped = wrap_angle(self.theta + std::f64::consts::PI - desired.theta).abs();
        if flipped < direct {
            self.rho = -self.rho;
            self.theta = wrap_angle(self.theta + std::f64::consts::PI);
        }
    }
}

/// The two limb lines (apparent contours) of a cylinder seen from `camera_from_object`, with
/// the limb plane `p^T X = |p|^2 - R^2` as depth plane (`p` the perpendicular from the optical
/// centre to the axis): `(A, B, C) = p / (|p|^2 - R^2)`.
///
/// Errors when the camera is inside the cylinder or on its surface (no limbs).
pub fn cylinder_limbs(
    camera_from_object: &Pose,
    cylinder: &Cylinder3d,
) -> Result<[LineFeature; 2], ServoError> {
    if !(cylinder.radius > 0.0) || cylinder.direction.norm() == 0.0 {
        return Err(ServoError::InvalidParameter {
            name: "cylinder",
            reason: format!(
                "radius {} must be positive and the direction non-zero",
                cylinder.radius
            ),
        });
    }
    let x0 = to_camera(camera_from_object, &cylinder.point);
    let a = (camera_from_object.rotation * cylinder.direction).normalize();
    let p = x0 - a * a.dot(&x0);
    let d2 = p.norm_squared();
    let r = cylinder.radius;
    if d2 <= r * r * (1.0 + 1e-12) {
        return Err(ServoError::Degenerate {
            feature: "cylinder limbs",
            reason: "the camera is inside or on the cylinder",
        });
    }
    let d = d2.sqrt();
    let k = d2 - r * r;
    let plane = [p.x / k, p.y / k, p.z / k];
    let ph = p / d;
    let side = a.cross(&ph);
    let beta = (1.0 - r * r / d2).sqrt();
    // tangent planes through C: n = (R/d) p^ +- beta (a x p^), n.X = 0
    let n1 = ph * (r / d) + side * beta;
    let n2 = ph * (r / d) - side * beta;
    Ok([
        LineFeature::from_image_coefficients(n1.x, n1.y, n1.z, plane)?,
        LineFeature::from_image_coefficients(n2.x, n2.y, n2.z, plane)?,
    ])
}

/// An image segment between two points with known depths (ViSP's `vpFeatureSegment`):
/// `s = (xc, yc, l, alpha)` (centre, length, orientation `atan2(y2 - y1, x2 - x1)`), or with
/// `normalized` `s = (xc/l, yc/l, 1/l, alpha)`. The interaction matrix is the exact chain rule
/// through the two end points' [6.16]; the alpha error is wrapped into `(-pi, pi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentFeature {
    /// First end point.
    pub p1: ImagePoint,
    /// Second end point.
    pub p2: ImagePoint,
    /// Normalized variant.
    pub normalized: bool,
}

impl SegmentFeature {
    /// From the two measured end points (normalized coordinates and depths).
    pub fn new(p1: ImagePoint, p2: ImagePoint, normalized: bool) -> Result<Self, ServoError> {
        finite(p1.x, "segment")?;
        positive_depth(p1.z, "segment end point 1")?;
        positive_depth(p2.z, "segment end point 2")?;
        if (p2.x - p1.x).hypot(p2.y - p1.y) < 1e-12 {
            return Err(ServoError::Degenerate {
                feature: "segment",
                reason: "the end points coincide in the image",
            });
        }
        Ok(Self { p1, p2, normalized })
    }

    /// The segment between two object points seen from `camera_from_object`.
    pub fn from_model(
        camera_from_object: &Pose,
        a: &Vector3<f64>,
        b: &Vector3<f64>,
        normalized: bool,
    ) -> Result<Self, ServoError> {
        Self::new(
            ImagePoint::from_model(camera_from_object, a)?,
            ImagePoint::from_model(camera_from_object, b)?,
            normalized,
        )
    }

    /// Length, orientation and centre.
    fn geometry(&self) -> (f64, f64, f64, f64, f64) {
        let dx = self.p2.x - self.p1.x;
        let dy = self.p2.y - self.p1.y;
        let l = dx.hypot(dy);
        (0.5 * (self.p1.x + self.p2.x), 0.5 * (self.p1.y + self.p2.y), l, dy.atan2(dx), 0.0)
    }
}

impl Feature for SegmentFeature {
    fn dim(&self) -> usize {
        4
    }
    fn value(&self, out: &mut [f64]) {
        let (xc, yc, l, alpha, _) = self.geometry();
        if self.normalized {
            out[0] = xc / l;
            out[1] = yc / l;
            out[2] = 1.0 / l;
        } else {
            out[0] = xc;
            out[1] = yc;
            out[2] = l;
        }
        out[3] = alpha;
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        let mut s = [0.0; 4];
        let mut d = [0.0; 4];
        self.value(&mut s);
        desired.value(&mut d);
        for i in 0..3 {
            out[i] = s[i] - d[i];
        }
        out[3] = wrap_angle(s[3] - d[3]);
    }
    fn interaction(&self, out: &mut [Row]) {
        let (xc, yc, l, alpha, _) = self.geometry();
        let (s, c) = alpha.sin_cos();
        let [lx1, ly1] = point_rows(self.p1.x, self.p1.y, 1.0 / self.p1.z);
        let [lx2, ly2] = point_rows(self.p2.x, self.p2.y, 1.0 / self.p2.z);
        let lxc = combine(0.5, &lx1, 0.5, &lx2);
        let lyc = combine(0.5, &ly1, 0.5, &ly2);
        // l = |p2 - p1|: dl = c (dx2 - dx1) + s (dy2 - dy1)
        let dlx = combine(1.0, &lx2, -1.0, &lx1);
        let dly = combine(1.0, &ly2, -1.0, &ly1);
        let ll = combine(c, &dlx, s, &dly);
        // alpha = atan2(dy, dx): d alpha = (-s d(dx) + c d(dy)) / l
        let la = combine(-s / l, &dlx, c / l, &dly);
        if self.normalized {
            // xn = xc / l: dxn = dxc / l - xc dl / l^2;  ln = 1 / l: dln = -dl / l^2
            out[0] = combine(1.0 / l, &lxc, -xc / (l * l), &ll);
            out[1] = combine(1.0 / l, &lyc, -yc / (l * l), &ll);
            out[2] = combine(-1.0 / (l * l), &ll, 0.0, &ll);
        } else {
            out[0] = lxc;
            out[1] = lyc;
            out[2] = ll;
        }
        out[3] = la;
    }
}
