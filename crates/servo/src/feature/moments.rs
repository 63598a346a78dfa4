//! Image moments [6.33]-[6.40]: raw moments `m_ij` [6.36] and centred moments `mu_ij` [6.38] of
//! any order (up to [`MAX_MOMENT_ORDER`]), area and centroid ([6.34], reconstructed), the
//! orientation alpha [6.39]-[6.40], the normalized area and centroid features `an`, `xn`, `yn`
//! that decouple the translations (Tahri and Chaumette 2005, ViSP's
//! `vpFeatureMomentAreaNormalized` / `GravityCenterNormalized`), and ellipses (images of
//! circles and spheres).
//!
//! Moments of a polygon are computed in closed form by Green's theorem; the region is planar
//! (or has a planar limb surface) with depth `1/Z = A x + B y + C`.

use kinesight_spatial::Pose;
use nalgebra::Vector3;

use super::model::{Circle3d, Sphere3d, to_camera};
use super::{Feature, Row, combine, wrap_angle};
use crate::error::{ServoError, finite, positive_depth};

/// The highest moment order held ([6.36] is verified up to order 5; the interaction matrix of
/// an order-k moment needs the moments of order k + 1).
pub const MAX_MOMENT_ORDER: usize = 5;
const N: usize = MAX_MOMENT_ORDER + 1;

/// Binomial coefficients C(n, k) for n <= 2 N.
const fn binomials() -> [[f64; 2 * N + 1]; 2 * N + 1] {
    let mut c = [[0.0; 2 * N + 1]; 2 * N + 1];
    let mut n = 0;
    while n <= 2 * N {
        c[n][0] = 1.0;
        let mut k = 1;
        while k <= n {
            c[n][k] = c[n - 1][k - 1] + if k < n { c[n - 1][k] } else { 0.0 };
            k += 1;
        }
        n += 1;
    }
    c
}
const BINOMIAL: [[f64; 2 * N + 1]; 2 * N + 1] = binomials();

/// Moments `m[i][j]` of an image region for `i + j <= order` (entries of higher order are 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageMoments {
    /// The highest order held.
    pub order: usize,
    /// `m[i][j] = integral of x^i y^j over the region` [6.33].
    pub m: [[f64; N]; N],
    /// The centred moments `mu[i][j]` [6.37] (for polygons computed from the vertices shifted
    /// to the centroid, which avoids the cancellation of the binomial expansion).
    pub mu: [[f64; N]; N],
}

impl ImageMoments {
    /// From raw moments given by a measurement (e.g. a binary image): `m[i][j]` for
    /// `i + j <= order`; the rest is ignored.
    pub fn from_raw(order: usize, m: [[f64; N]; N]) -> Result<Self, ServoError> {
        if order > MAX_MOMENT_ORDER {
            return Err(ServoError::InvalidParameter {
                name: "moment order",
                reason: format!("{order} is above the maximum {MAX_MOMENT_ORDER}"),
            });
        }
        let mut out = Self { order, m: [[0.0; N]; N], mu: [[0.0; N]; N] };
        for i in 0..=order {
            for j in 0..=(order - i) {
                out.m[i][j] = finite(m[i][j], "image moment")?;
            }
        }
        if !(out.m[0][0] > 0.0) {
            return Err(ServoError::Degenerate {
                feature: "moments",
                reason: "the area m00 is not positive",
            });
        }
        out.mu = out.centred_from_raw();
        Ok(out)
    }

    /// The moments of the polygon with the given image vertices (normalized coordinates), up
    /// to `order`, by Green's theorem. The vertex order may be clockwise or counter-clockwise
    /// (a negative signed area flips every moment's sign). Errors on a zero-area polygon.
    pub fn from_polygon(vertices: &[(f64, f64)], order: usize) -> Result<Self, ServoError> {
        let mut out = Self { order, m: [[0.0; N]; N], mu: [[0.0; N]; N] };
        polygon_moments(vertices.iter().copied(), order, &mut out)?;
        Ok(out)
    }

    /// The moments of the image of a planar polygon (object-frame vertices) seen from
    /// `camera_from_object`, and its plane `(A, B, C)`; every vertex must be in front of the
    /// camera. Allocates nothing.
    pub fn from_polygon_model(
        camera_from_object: &Pose,
        vertices: &[Vector3<f64>],
        order: usize,
    ) -> Result<(Self, [f64; 3]), ServoError> {
        if vertices.len() < 3 {
            return Err(ServoError::Degenerate {
                feature: "polygon",
                reason: "fewer than 3 vertices",
            });
        }
        for v in vertices {
            positive_depth(to_camera(camera_from_object, v).z, "polygon vertex")?;
        }
        let projected = vertices.iter().map(|v| {
            let p = to_camera(camera_from_object, v);
            (p.x / p.z, p.y / p.z)
        });
        let mut out = Self { order, m: [[0.0; N]; N], mu: [[0.0; N]; N] };
        polygon_moments(projected, order, &mut out)?;
        // plane through the first three vertices (camera frame): n.X = n.P0
        let p0 = to_camera(camera_from_object, &vertices[0]);
        let mut n = Vector3::zeros();
        for k in 1..vertices.len() - 1 {
            let a = to_camera(camera_from_object, &vertices[k]) - p0;
            let b = to_camera(camera_from_object, &vertices[k + 1]) - p0;
            n += a.cross(&b);
        }
        let d = n.dot(&p0);
        if d.abs() < 1e-14 * n.norm() * p0.norm() {
            return Err(ServoError::Degenerate {
                feature: "polygon",
                reason: "its plane contains the optical centre",
            });
        }
        Ok((out, [n.x / d, n.y / d, n.z / d]))
    }

    /// The moments (up to order 5, exact) of the region bounded by the ellipse with centre
    /// `(xc, yc)` and normalized centred second moments `n_ij = mu_ij / a`; its area is
    /// `a = 4 pi sqrt(n20 n02 - n11^2)`.
    pub fn from_ellipse(
        xc: f64,
        yc: f64,
        n20: f64,
        n11: f64,
        n02: f64,
    ) -> Result<Self, ServoError> {
        let det = n20 * n02 - n11 * n11;
        if !(det > 0.0) || !det.is_finite() {
            return Err(ServoError::Degenerate {
                feature: "ellipse",
                reason: "the second moments are not positive definite",
            });
        }
        let a = 4.0 * std::f64::consts::PI * det.sqrt();
        // centred moments of a uniform ellipse (affine image of a disc): order 2 = a n,
        // order 4 = (2/3) a (n n + n n + n n) symmetrised, odd orders 0
        let mut mu = [[0.0; N]; N];
        mu[0][0] = a;
        mu[2][0] = a * n20;
        mu[1][1] = a * n11;
        mu[0][2] = a * n02;
        mu[4][0] = 2.0 * a * n20 * n20;
        mu[3][1] = 2.0 * a * n20 * n11;
        mu[2][2] = (2.0 / 3.0) * a * (n20 * n02 + 2.0 * n11 * n11);
        mu[1][3] = 2.0 * a * n11 * n02;
        mu[0][4] = 2.0 * a * n02 * n02;
        Ok(Self { order: MAX_MOMENT_ORDER, m: raw_from_centred(&mu, MAX_MOMENT_ORDER, xc, yc), mu })
    }

    /// The area `a = m00`.
    pub fn area(&self) -> f64 {
        self.m[0][0]
    }

    /// The centroid `(xg, yg) = (m10 / m00, m01 / m00)`.
    pub fn centroid(&self) -> (f64, f64) {
        (self.m[1][0] / self.m[0][0], self.m[0][1] / self.m[0][0])
    }

    /// The centred moments `mu[i][j]` [6.37] for `i + j <= order`.
    pub fn centred(&self) -> [[f64; N]; N] {
        self.mu
    }

    /// The centred moments by the binomial expansion of the raw ones.
    fn centred_from_raw(&self) -> [[f64; N]; N] {
        let (xg, yg) = self.centroid();
        let mut mu = [[0.0; N]; N];
        for p in 0..=self.order {
            for q in 0..=(self.order - p) {
                let mut s = 0.0;
                for k in 0..=p {
                    for l in 0..=q {
                        s += BINOMIAL[p][k]
                            * BINOMIAL[q][l]
                            * (-xg).powi((p - k) as i32)
                            * (-yg).powi((q - l) as i32)
                            * self.m[k][l];
                    }
                }
                mu[p][q] = s;
            }
        }
        mu[1][0] = 0.0;
        mu[0][1] = 0.0;
        mu
    }
}

/// Raw moments from centred moments and the centroid.
fn raw_from_centred(mu: &[[f64; N]; N], order: usize, xg: f64, yg: f64) -> [[f64; N]; N] {
    let mut m = [[0.0; N]; N];
    for p in 0..=order {
        for q in 0..=(order - p) {
            let mut s = 0.0;
            for k in 0..=p {
                for l in 0..=q {
                    s += BINOMIAL[p][k]
                        * BINOMIAL[q][l]
                        * xg.powi((p - k) as i32)
                        * yg.powi((q - l) as i32)
                        * mu[k][l];
                }
            }
            m[p][q] = s;
        }
    }
    m
}

/// The moments up to `order` of the polygon with the given vertices, by Green's theorem:
/// `m_pq = 1 / ((p+q+2)(p+q+1) C(p+q, p)) sum_k a_k sum_i sum_j C(i+j, i) C(p+q-i-j, q-j)
/// x_k^i x_{k+1}^(p-i) y_k^j y_{k+1}^(q-j)`, `a_k = x_k y_{k+1} - x_{k+1} y_k`. For `order <= 3`
/// the expanded form of [`polygon_moments_order3`] is used. Writes into `out` (allocates
/// nothing).
pub fn polygon_moments<I>(
    vertices: I,
    order: usize,
    out: &mut ImageMoments,
) -> Result<(), ServoError>
where
    I: Iterator<Item = (f64, f64)> + Clone,
{
    raw_polygon_moments(vertices.clone(), order, out)?;
    // centred moments: the moments of the polygon shifted to its centroid
    let (xg, yg) = out.centroid();
    let mut shifted = ImageMoments { order, m: [[0.0; N]; N], mu: [[0.0; N]; N] };
    raw_polygon_moments(vertices.map(|(x, y)| (x - xg, y - yg)), order, &mut shifted)?;
    out.mu = shifted.m;
    out.mu[1][0] = 0.0;
    out.mu[0][1] = 0.0;
    Ok(())
}

fn raw_polygon_moments<I>(
    vertices: I,
    order: usize,
    out: &mut ImageMoments,
) -> Result<(), ServoError>
where
    I: Iterator<Item = (f64, f64)>,
{
    if order > MAX_MOMENT_ORDER {
        return Err(ServoError::InvalidParameter {
            name: "moment order",
            reason: format!("{order} is above {MAX_MOMENT_ORDER}"),
        });
    }
    out.order = order;
    out.m = [[0.0; N]; N];
    if order <= 3 {
        let m = polygon_moments_order3(vertices)?;
        let idx = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3)];
        for (k, &(i, j)) in idx.iter().enumerate() {
            if i + j <= order {
                out.m[i][j] = m[k];
            }
        }
        return Ok(());
    }
    let mut first = None;
    let mut prev: Option<(f64, f64)> = None;
    let mut count = 0;
    let edge = |p0: (f64, f64), p1: (f64, f64), m: &mut [[f64; N]; N]| {
        let (x0, y0) = p0;
        let (x1, y1) = p1;
        let a = x0 * y1 - x1 * y0;
        let mut px0 = [1.0; N];
        let mut px1 = [1.0; N];
        let mut py0 = [1.0; N];
        let mut py1 = [1.0; N];
        for k in 1..N {
            px0[k] = px0[k - 1] * x0;
            px1[k] = px1[k - 1] * x1;
            py0[k] = py0[k - 1] * y0;
            py1[k] = py1[k - 1] * y1;
        }
        for p in 0..=order {
            for q in 0..=(order - p) {
                let mut s = 0.0;
                for i in 0..=p {
                    for j in 0..=q {
                        s += BINOMIAL[i + j][i]
                            * BINOMIAL[p + q - i - j][q - j]
                            * px0[i]
                            * px1[p - i]
                            * py0[j]
                            * py1[q - j];
                    }
                }
                m[p][q] += a * s;
            }
        }
    };
    for v in vertices {
        if !(v.0.is_finite() && v.1.is_finite()) {
            return Err(ServoError::NonFinite { what: "polygon vertex" });
        }
        match prev {
            None => first = Some(v),
            Some(p) => edge(p, v, &mut out.m),
        }
        prev = Some(v);
        count += 1;
    }
    if count < 3 {
        return Err(ServoError::Degenerate { feature: "polygon", reason: "fewer than 3 vertices" });
    }
    edge(prev.unwrap(), first.unwrap(), &mut out.m);
    for p in 0..=order {
        for q in 0..=(order - p) {
            let n = (p + q) as f64;
            out.m[p][q] /= (n + 2.0) * (n + 1.0) * BINOMIAL[p + q][p];
        }
    }
    orient(out)
}

/// Makes the area positive (clockwise polygons) and rejects zero-area polygons.
fn orient(out: &mut ImageMoments) -> Result<(), ServoError> {
    if out.m[0][0] < 0.0 {
        for row in out.m.iter_mut() {
            for x in row.iter_mut() {
                *x = -*x;
            }
        }
    }
    if !(out.m[0][0] > 0.0) {
        return Err(ServoError::Degenerate { feature: "polygon", reason: "zero area" });
    }
    Ok(())
}

/// The ten moments of order <= 3 of a polygon, `[m00, m10, m01, m20, m11, m02, m30, m21, m12,
/// m03]`, by the expanded Green's theorem formulas (area positive whatever the vertex order).
pub fn polygon_moments_order3<I>(vertices: I) -> Result<[f64; 10], ServoError>
where
    I: Iterator<Item = (f64, f64)>,
{
    let mut s = [0.0; 10];
    let mut first = None;
    let mut prev: Option<(f64, f64)> = None;
    let mut count = 0usize;
    #[inline(always)]
    fn edge(s: &mut [f64; 10], (x0, y0): (f64, f64), (x1, y1): (f64, f64)) {
        let a = x0 * y1 - x1 * y0;
        let (xx0, xx1, yy0, yy1) = (x0 * x0, x1 * x1, y0 * y0, y1 * y1);
        let x01 = x0 * x1;
        let y01 = y0 * y1;
        s[0] += a;
        s[1] += a * (x0 + x1);
        s[2] += a * (y0 + y1);
        s[3] += a * (xx0 + x01 + xx1);
        s[4] += a * (2.0 * x0 * y0 + x0 * y1 + x1 * y0 + 2.0 * x1 * y1);
        s[5] += a * (yy0 + y01 + yy1);
        s[6] += a * (xx0 + xx1) * (x0 + x1);
        s[7] += a * (xx0 * (3.0 * y0 + y1) + 2.0 * x01 * (y0 + y1) + xx1 * (y0 + 3.0 * y1));
        s[8] += a * (yy0 * (3.0 * x0 + x1) + 2.0 * y01 * (x0 + x1) + yy1 * (x0 + 3.0 * x1));
        s[9] += a * (yy0 + yy1) * (y0 + y1);
    }
    for v in vertices {
        match prev {
            None => first = Some(v),
            Some(p) => edge(&mut s, p, v),
        }
        prev = Some(v);
        count += 1;
    }
    if count < 3 {
        return Err(ServoError::Degenerate { feature: "polygon", reason: "fewer than 3 vertices" });
    }
    edge(&mut s, prev.unwrap(), first.unwrap());
    // x^3 terms: (x0^2 + x1^2)(x0 + x1) = x0^3 + x0^2 x1 + x0 x1^2 + x1^3
    const SCALE: [f64; 10] = [
        0.5,
        1.0 / 6.0,
        1.0 / 6.0,
        1.0 / 12.0,
        1.0 / 24.0,
        1.0 / 12.0,
        1.0 / 20.0,
        1.0 / 60.0,
        1.0 / 60.0,
        1.0 / 20.0,
    ];
    let sign = if s[0] < 0.0 { -1.0 } else { 1.0 };
    for (x, k) in s.iter_mut().zip(SCALE) {
        *x *= k * sign;
    }
    if !s.iter().all(|x| x.is_finite()) {
        return Err(ServoError::NonFinite { what: "polygon moments" });
    }
    if !(s[0] > 0.0) {
        return Err(ServoError::Degenerate { feature: "polygon", reason: "zero area" });
    }
    Ok(s)
}

/// Which moment-based feature a [`MomentFeature`] is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MomentKind {
    /// The raw moment `m_ij` [6.36] (needs moments of order i + j + 1).
    Raw {
        /// Power of x.
        i: usize,
        /// Power of y.
        j: usize,
    },
    /// The centred moment `mu_ij` [6.38] (needs order i + j + 1).
    Centred {
        /// Power of x.
        i: usize,
        /// Power of y.
        j: usize,
    },
    /// The area `a = m00` ([6.34], first row).
    Area,
    /// The centroid `(xg, yg)` ([6.34], rows 2-3); 2 components.
    Centroid,
    /// The orientation `alpha = 1/2 atan2(2 mu11, mu20 - mu02)` [6.39]-[6.40], defined modulo
    /// pi (the error is wrapped into `(-pi/2, pi/2]`); undefined (an error) when
    /// `mu20 = mu02` and `mu11 = 0` (a square, a disc).
    Orientation,
    /// `an = Z* sqrt(a* / a)`, with the desired area `a*` and depth `Z*`.
    AreaNormalized {
        /// The desired area a*.
        area_desired: f64,
        /// The desired depth Z*.
        depth_desired: f64,
    },
    /// `(xn, yn) = an (xg, yg)`; 2 components.
    CentroidNormalized {
        /// The desired area a*.
        area_desired: f64,
        /// The desired depth Z*.
        depth_desired: f64,
    },
}

impl MomentKind {
    fn required_order(&self) -> usize {
        match *self {
            MomentKind::Raw { i, j } | MomentKind::Centred { i, j } => i + j + 1,
            MomentKind::Area | MomentKind::AreaNormalized { .. } => 1,
            MomentKind::Centroid | MomentKind::CentroidNormalized { .. } => 2,
            MomentKind::Orientation => 3,
        }
    }
    fn dim(&self) -> usize {
        match self {
            MomentKind::Centroid | MomentKind::CentroidNormalized { .. } => 2,
            _ => 1,
        }
    }
}

/// A feature computed from the moments of an image region and the plane `1/Z = A x + B y + C`
/// of the region (or of its limb surface).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentFeature {
    /// Which feature.
    pub kind: MomentKind,
    /// The raw moments.
    pub moments: ImageMoments,
    /// `(A, B, C)` of `1/Z = A x + B y + C`.
    pub plane: [f64; 3],
}

impl MomentFeature {
    /// From measured moments and the region's plane. Errors when the moments are of too low an
    /// order for the feature's interaction matrix, the area is not positive, or the feature is
    /// undefined (the orientation of a shape with `mu20 = mu02`, `mu11 = 0`).
    pub fn new(
        kind: MomentKind,
        moments: ImageMoments,
        plane: [f64; 3],
    ) -> Result<Self, ServoError> {
        for p in plane {
            finite(p, "moment plane")?;
        }
        if moments.order < kind.required_order() {
            return Err(ServoError::InvalidParameter {
                name: "moment order",
                reason: format!(
                    "{kind:?} needs moments of order {}, got {}",
                    kind.required_order(),
                    moments.order
                ),
            });
        }
        if kind.required_order() > MAX_MOMENT_ORDER {
            return Err(ServoError::InvalidParameter {
                name: "moment order",
                reason: format!("{kind:?} needs more than order {MAX_MOMENT_ORDER}"),
            });
        }
        if !(moments.area() > 0.0) {
            return Err(ServoError::Degenerate {
                feature: "moments",
                reason: "the area is not positive",
            });
        }
        if let MomentKind::AreaNormalized { area_desired, depth_desired }
        | MomentKind::CentroidNormalized { area_desired, depth_desired } = kind
            && !(area_desired > 0.0
                && depth_desired > 0.0
                && area_desired.is_finite()
                && depth_desired.is_finite())
        {
            return Err(ServoError::InvalidParameter {
                name: "normalized moment",
                reason: format!(
                    "desired area {area_desired} and depth {depth_desired} must be positive"
                ),
            });
        }
        let centred = moments.mu;
        let f = Self { kind, moments, plane };
        if kind == MomentKind::Orientation {
            let (d20, d11) = (centred[2][0] - centred[0][2], centred[1][1]);
            let delta = d20 * d20 + 4.0 * d11 * d11;
            let scale = centred[2][0] + centred[0][2];
            if !(delta > 1e-16 * scale * scale) {
                return Err(ServoError::Degenerate {
                    feature: "moment orientation alpha",
                    reason: "mu20 = mu02 and mu11 = 0 (a symmetric shape): alpha is undefined",
                });
            }
        }
        Ok(f)
    }

    /// The feature of a planar polygon (object-frame vertices) seen from `camera_from_object`.
    pub fn from_polygon_model(
        kind: MomentKind,
        camera_from_object: &Pose,
        vertices: &[Vector3<f64>],
    ) -> Result<Self, ServoError> {
        let order = kind.required_order().clamp(3, MAX_MOMENT_ORDER);
        let (m, plane) = ImageMoments::from_polygon_model(camera_from_object, vertices, order)?;
        Self::new(kind, m, plane)
    }

    fn area_centroid(&self) -> (f64, f64, f64, f64) {
        let a = self.moments.area();
        let (xg, yg) = self.moments.centroid();
        let inv_zg = self.plane[0] * xg + self.plane[1] * yg + self.plane[2];
        (a, xg, yg, inv_zg)
    }

    /// L_a ([6.34], first row).
    fn area_row(&self) -> Row {
        let (a, xg, yg, inv_zg) = self.area_centroid();
        let [pa, pb, pc] = self.plane;
        [-a * pa, -a * pb, a * (3.0 * inv_zg - pc), 3.0 * a * yg, -3.0 * a * xg, 0.0]
    }

    /// L_xg, L_yg ([6.34], rows 2-3).
    fn centroid_rows(&self) -> [Row; 2] {
        let (a, xg, yg, inv_zg) = self.area_centroid();
        let (n20, n11, n02) =
            (self.moments.mu[2][0] / a, self.moments.mu[1][1] / a, self.moments.mu[0][2] / a);
        centroid_rows(xg, yg, inv_zg, n20, n11, n02, &self.plane)
    }

    fn an(&self, area_desired: f64, depth_desired: f64) -> f64 {
        depth_desired * (area_desired / self.moments.area()).sqrt()
    }

    fn alpha(&self) -> f64 {
        let mu = &self.moments.mu;
        0.5 * (2.0 * mu[1][1]).atan2(mu[2][0] - mu[0][2])
    }
}

/// [6.34] rows of the centroid.
fn centroid_rows(
    xg: f64,
    yg: f64,
    inv_zg: f64,
    n20: f64,
    n11: f64,
    n02: f64,
    plane: &[f64; 3],
) -> [Row; 2] {
    let [pa, pb, _] = *plane;
    let e1 = 4.0 * (pa * n20 + pb * n11);
    let e2 = 4.0 * (pa * n11 + pb * n02);
    [
        [-inv_zg, 0.0, xg * inv_zg + e1, xg * yg + 4.0 * n11, -(1.0 + xg * xg + 4.0 * n20), yg],
        [0.0, -inv_zg, yg * inv_zg + e2, 1.0 + yg * yg + 4.0 * n02, -xg * yg - 4.0 * n11, -xg],
    ]
}

/// [6.36]: the interaction matrix of the raw moment m_ij.
fn raw_row(i: usize, j: usize, m: &[[f64; N]; N], plane: &[f64; 3]) -> Row {
    let [a, b, c] = *plane;
    let get = |p: isize, q: isize| if p < 0 || q < 0 { 0.0 } else { m[p as usize][q as usize] };
    let (ii, jj) = (i as isize, j as isize);
    let (fi, fj) = (i as f64, j as f64);
    let k = fi + fj + 3.0;
    let mij = m[i][j];
    [
        -fi * (a * mij + b * get(ii - 1, jj + 1) + c * get(ii - 1, jj)) - a * mij,
        -fj * (a * get(ii + 1, jj - 1) + b * mij + c * get(ii, jj - 1)) - b * mij,
        k * (a * get(ii + 1, jj) + b * get(ii, jj + 1) + c * mij) - c * mij,
        k * get(ii, jj + 1) + fj * get(ii, jj - 1),
        -k * get(ii + 1, jj) - fi * get(ii - 1, jj),
        fi * get(ii - 1, jj + 1) - fj * get(ii + 1, jj - 1),
    ]
}

/// [6.38]: the interaction matrix of the centred moment mu_ij (with `n_ij = mu_ij / a`).
#[allow(clippy::too_many_arguments)]
fn centred_row(
    i: usize,
    j: usize,
    mu: &[[f64; N]; N],
    a: f64,
    xg: f64,
    yg: f64,
    plane: &[f64; 3],
) -> Row {
    let [pa, pb, pc] = *plane;
    let get = |p: isize, q: isize| if p < 0 || q < 0 { 0.0 } else { mu[p as usize][q as usize] };
    let (ii, jj) = (i as isize, j as isize);
    let (fi, fj) = (i as f64, j as f64);
    let (n20, n11, n02) = (mu[2][0] / a, mu[1][1] / a, mu[0][2] / a);
    let mij = mu[i][j];
    let vx = -(fi + 1.0) * pa * mij - fi * pb * get(ii - 1, jj + 1);
    let vy = -fj * pa * get(ii + 1, jj - 1) - (fj + 1.0) * pb * mij;
    let wx = (fi + fj + 3.0) * get(ii, jj + 1)
        + fi * xg * get(ii - 1, jj + 1)
        + (fi + 2.0 * fj + 3.0) * yg * mij
        - 4.0 * fi * n11 * get(ii - 1, jj)
        - 4.0 * fj * n02 * get(ii, jj - 1);
    let wy = -(fi + fj + 3.0) * get(ii + 1, jj)
        - (2.0 * fi + fj + 3.0) * xg * mij
        - fj * yg * get(ii + 1, jj - 1)
        + 4.0 * fi * n20 * get(ii - 1, jj)
        + 4.0 * fj * n11 * get(ii, jj - 1);
    let vz = -pa * wy + pb * wx + (fi + fj + 2.0) * pc * mij;
    let wz = fi * get(ii - 1, jj + 1) - fj * get(ii + 1, jj - 1);
    [vx, vy, vz, wx, wy, wz]
}

/// [6.40]: the interaction matrix of the orientation alpha.
fn alpha_row(mu: &[[f64; N]; N], xg: f64, yg: f64, plane: &[f64; 3]) -> Row {
    let [pa, pb, _] = *plane;
    let (m20, m11, m02) = (mu[2][0], mu[1][1], mu[0][2]);
    let (m30, m21, m12, m03) = (mu[3][0], mu[2][1], mu[1][2], mu[0][3]);
    let delta = (m20 - m02) * (m20 - m02) + 4.0 * m11 * m11;
    let a = m11 * (m20 + m02) / delta;
    let b = (2.0 * m11 * m11 + m02 * (m02 - m20)) / delta;
    let c = (2.0 * m11 * m11 + m20 * (m20 - m02)) / delta;
    let d = 5.0 * (m12 * (m20 - m02) + m11 * (m03 - m21)) / delta;
    let e = 5.0 * (m21 * (m02 - m20) + m11 * (m30 - m12)) / delta;
    let wx = -b * xg + a * yg + d;
    let wy = a * xg - c * yg + e;
    [a * pa + b * pb, -c * pa - a * pb, -pa * wy + pb * wx, wx, wy, -1.0]
}

impl Feature for MomentFeature {
    fn dim(&self) -> usize {
        self.kind.dim()
    }
    fn value(&self, out: &mut [f64]) {
        match self.kind {
            MomentKind::Raw { i, j } => out[0] = self.moments.m[i][j],
            MomentKind::Centred { i, j } => out[0] = self.moments.mu[i][j],
            MomentKind::Area => out[0] = self.moments.area(),
            MomentKind::Centroid => {
                let (xg, yg) = self.moments.centroid();
                out[0] = xg;
                out[1] = yg;
            }
            MomentKind::Orientation => out[0] = self.alpha(),
            MomentKind::AreaNormalized { area_desired, depth_desired } => {
                out[0] = self.an(area_desired, depth_desired)
            }
            MomentKind::CentroidNormalized { area_desired, depth_desired } => {
                let an = self.an(area_desired, depth_desired);
                let (xg, yg) = self.moments.centroid();
                out[0] = an * xg;
                out[1] = an * yg;
            }
        }
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        let mut s = [0.0; 2];
        let mut d = [0.0; 2];
        let n = self.dim();
        self.value(&mut s[..n]);
        desired.value(&mut d[..n]);
        for k in 0..n {
            out[k] = s[k] - d[k];
        }
        if self.kind == MomentKind::Orientation {
            // alpha is defined modulo pi
            out[0] = 0.5 * wrap_angle(2.0 * out[0]);
        }
    }
    fn interaction(&self, out: &mut [Row]) {
        let (a, xg, yg, _) = self.area_centroid();
        match self.kind {
            MomentKind::Raw { i, j } => out[0] = raw_row(i, j, &self.moments.m, &self.plane),
            MomentKind::Centred { i, j } => {
                out[0] = centred_row(i, j, &self.moments.mu, a, xg, yg, &self.plane)
            }
            MomentKind::Area => out[0] = self.area_row(),
            MomentKind::Centroid => out.copy_from_slice(&self.centroid_rows()),
            MomentKind::Orientation => out[0] = alpha_row(&self.moments.mu, xg, yg, &self.plane),
            MomentKind::AreaNormalized { area_desired, depth_desired } => {
                // an = Z* sqrt(a*/a): L_an = -an / (2a) L_a
                let an = self.an(area_desired, depth_desired);
                let la = self.area_row();
                out[0] = combine(-an / (2.0 * a), &la, 0.0, &la);
            }
            MomentKind::CentroidNormalized { area_desired, depth_desired } => {
                // (xn, yn) = an (xg, yg): L_xn = xg L_an + an L_xg
                let an = self.an(area_desired, depth_desired);
                let la = self.area_row();
                let lan = combine(-an / (2.0 * a), &la, 0.0, &la);
                let [lx, ly] = self.centroid_rows();
                out[0] = combine(xg, &lan, an, &lx);
                out[1] = combine(yg, &lan, an, &ly);
            }
        }
    }
}

/// An ellipse in the image (ViSP's `vpFeatureEllipse`): centre `(xc, yc)` and normalized centred
/// second moments `n_ij = mu_ij / a` of the region it bounds, with the plane
/// `1/Z = A x + B y + C` of the circle (or of the sphere's limb). The interaction matrix is
/// [6.34] for the centre and [6.38] for `n_ij` (odd centred moments of an ellipse vanish):
/// ViSP's rows with its `mu_ij = 4 n_ij`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipseFeature {
    /// Centre x.
    pub xc: f64,
    /// Centre y.
    pub yc: f64,
    /// `mu20 / a`.
    pub n20: f64,
    /// `mu11 / a`.
    pub n11: f64,
    /// `mu02 / a`.
    pub n02: f64,
    /// `(A, B, C)` of `1/Z = A x + B y + C`.
    pub plane: [f64; 3],
}

impl EllipseFeature {
    /// From a measured ellipse (centre and normalized second moments) and its plane.
    pub fn new(
        xc: f64,
        yc: f64,
        n20: f64,
        n11: f64,
        n02: f64,
        plane: [f64; 3],
    ) -> Result<Self, ServoError> {
        for v in [xc, yc, n20, n11, n02, plane[0], plane[1], plane[2]] {
            finite(v, "ellipse")?;
        }
        if !(n20 * n02 - n11 * n11 > 0.0 && n20 > 0.0) {
            return Err(ServoError::Degenerate {
                feature: "ellipse",
                reason: "the second moments are not positive definite (degenerate conic)",
            });
        }
        Ok(Self { xc, yc, n20, n11, n02, plane })
    }

    /// From the conic `[x y 1] Q [x y 1]^T = 0` of the ellipse's boundary and the plane.
    pub fn from_conic(q: &nalgebra::Matrix3<f64>, plane: [f64; 3]) -> Result<Self, ServoError> {
        // Q = [[Q2, q], [q^T, q0]]: centre c = -Q2^-1 q, (p - c)^T (Q2 / f) (p - c) = 1 with
        // f = q^T Q2^-1 q - q0; the normalized second moments are M^-1 / 4 with M = Q2 / f.
        let q2 = nalgebra::Matrix2::new(
            q[(0, 0)],
            0.5 * (q[(0, 1)] + q[(1, 0)]),
            0.5 * (q[(0, 1)] + q[(1, 0)]),
            q[(1, 1)],
        );
        let qv =
            nalgebra::Vector2::new(0.5 * (q[(0, 2)] + q[(2, 0)]), 0.5 * (q[(1, 2)] + q[(2, 1)]));
        let inv = q2.try_inverse().ok_or(ServoError::Degenerate {
            feature: "ellipse",
            reason: "the conic is not an ellipse",
        })?;
        let c = -(inv * qv);
        let f = qv.dot(&(inv * qv)) - q[(2, 2)];
        let m = q2 / f;
        if !(m[(0, 0)] > 0.0 && m.determinant() > 0.0) {
            return Err(ServoError::Degenerate {
                feature: "ellipse",
                reason: "the conic is not a real ellipse",
            });
        }
        let n = m
            .try_inverse()
            .ok_or(ServoError::Degenerate { feature: "ellipse", reason: "degenerate conic" })?
            / 4.0;
        Self::new(c.x, c.y, n[(0, 0)], n[(0, 1)], n[(1, 1)], plane)
    }

    /// The image of a circle (object frame) seen from `camera_from_object`. Errors when the
    /// circle is seen edge-on or is not in front of the camera.
    pub fn from_circle(camera_from_object: &Pose, circle: &Circle3d) -> Result<Self, ServoError> {
        let x0 = to_camera(camera_from_object, &circle.center);
        let nn = camera_from_object.rotation * circle.normal;
        if !(circle.radius > 0.0) || nn.norm() == 0.0 {
            return Err(ServoError::InvalidParameter {
                name: "circle",
                reason: format!("radius {} must be positive, normal non-zero", circle.radius),
            });
        }
        let n = nn.normalize();
        positive_depth(x0.z, "circle centre")?;
        let d = n.dot(&x0);
        if d.abs() < 1e-12 * x0.norm() {
            return Err(ServoError::Degenerate {
                feature: "circle",
                reason: "seen edge-on (its plane contains the optical centre)",
            });
        }
        // rays X = s (x, y, 1) on the circle: (n.X0)^2 |d|^2 - 2 (n.X0)(d.X0)(n.d) + (|X0|^2 - R^2)(n.d)^2 = 0
        let k = x0.norm_squared() - circle.radius * circle.radius;
        let q = nalgebra::Matrix3::identity() * (d * d)
            - (x0 * n.transpose() + n * x0.transpose()) * d
            + n * n.transpose() * k;
        Self::from_conic(&q, [n.x / d, n.y / d, n.z / d])
    }

    /// The image of a sphere seen from `camera_from_object`, with the limb plane
    /// `X0.X = |X0|^2 - R^2` as depth plane: `(A, B, C) = X0 / (|X0|^2 - R^2)`. Errors when the
    /// camera is inside the sphere or the sphere is not entirely in front.
    pub fn from_sphere(camera_from_object: &Pose, sphere: &Sphere3d) -> Result<Self, ServoError> {
        let x0 = to_camera(camera_from_object, &sphere.center);
        let r = sphere.radius;
        if !(r > 0.0) {
            return Err(ServoError::InvalidParameter {
                name: "sphere",
                reason: format!("radius {r} must be positive"),
            });
        }
        let k = x0.norm_squared() - r * r;
        if !(k > 0.0) {
            return Err(ServoError::Degenerate {
                feature: "sphere",
                reason: "the camera is inside the sphere",
            });
        }
        if !(x0.z > r) {
            return Err(ServoError::NotInFront {
                what: "sphere (its image is not an ellipse)",
                depth: x0.z - r,
            });
        }
        // tangent cone: d^T (X0 X0^T - k I) d = 0
        let q = x0 * x0.transpose() - nalgebra::Matrix3::identity() * k;
        Self::from_conic(&q, [x0.x / k, x0.y / k, x0.z / k])
    }

    /// The area `4 pi sqrt(n20 n02 - n11^2)` of the ellipse.
    pub fn area(&self) -> f64 {
        4.0 * std::f64::consts::PI * (self.n20 * self.n02 - self.n11 * self.n11).sqrt()
    }

    /// The moments of the region the ellipse bounds (up to order 5).
    pub fn moments(&self) -> Result<ImageMoments, ServoError> {
        ImageMoments::from_ellipse(self.xc, self.yc, self.n20, self.n11, self.n02)
    }
}

impl Feature for EllipseFeature {
    fn dim(&self) -> usize {
        5
    }
    fn value(&self, out: &mut [f64]) {
        out.copy_from_slice(&[self.xc, self.yc, self.n20, self.n11, self.n02]);
    }
    fn error(&self, desired: &Self, out: &mut [f64]) {
        super::difference(self, desired, out)
    }
    fn interaction(&self, out: &mut [Row]) {
        // centred moments of the region with unit area (the rows of n_ij do not depend on a)
        let mut mu = [[0.0; N]; N];
        mu[0][0] = 1.0;
        mu[2][0] = self.n20;
        mu[1][1] = self.n11;
        mu[0][2] = self.n02;
        let (xg, yg) = (self.xc, self.yc);
        let [pa, pb, pc] = self.plane;
        let inv_zg = pa * xg + pb * yg + pc;
        let [rx, ry] = centroid_rows(xg, yg, inv_zg, self.n20, self.n11, self.n02, &self.plane);
        out[0] = rx;
        out[1] = ry;
        // L_a / a ([6.34])
        let la = [-pa, -pb, 3.0 * inv_zg - pc, 3.0 * yg, -3.0 * xg, 0.0];
        for (k, &(i, j, n)) in
            [(2, 0, self.n20), (1, 1, self.n11), (0, 2, self.n02)].iter().enumerate()
        {
            // n_ij = mu_ij / a: L_n = (L_mu - n L_a) / a, [6.38]
            let lmu = centred_row(i, j, &mu, 1.0, xg, yg, &self.plane);
            out[2 + k] = combine(1.0, &lmu, -n, &la);
        }
    }
}
