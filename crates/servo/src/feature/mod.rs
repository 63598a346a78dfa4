//! Visual features: value `s`, error `s - s*` and interaction matrix `L_s` with
//! `ds/dt = L_s v` for the camera twist `v = [v; omega]` expressed in the camera frame ([6.2]).
//!
//! Every feature is built either from measurements (normalized image coordinates, pixels, a
//! pose estimate, image moments: what the vision crate produces) or from a 3-D model and the
//! pose `camera_from_object` (for simulation and for the desired value `s*`).
//!
//! | type | s | equation |
//! |---|---|---|
//! | [`ImagePoint`] | (x, y) normalized | [6.16] |
//! | [`PixelPoint`] | (u, v) pixels | [6.19], zoom [6.20] |
//! | [`DepthFeature`] | log(Z/Z*) | 2 1/2-D [6.73] |
//! | [`PolarPoint`] | (rho, theta) of a point | ViSP `vpFeaturePointPolar` |
//! | [`Point3dFeature`] | (X, Y, Z) | [6.51] |
//! | [`TranslationFeature`] | c*_t_c, c_t_c*, c_t_o, o_t_c | [6.51]-[6.54] |
//! | [`ThetaUFeature`] | theta-u of c*_R_c or c_R_c* | [6.45]-[6.50], sign corrected |
//! | [`PlaneFeature`] | (u, D) | [6.58] |
//! | [`LineFeature`] | (rho, theta) | [6.27], [6.31] |
//! | [`SegmentFeature`] | (xc, yc, l, alpha) or normalized | ViSP `vpFeatureSegment` |
//! | [`MomentFeature`] | m_ij, mu_ij, a, (xg, yg), alpha, an, (xn, yn) | [6.34]-[6.40] |
//! | [`EllipseFeature`] | (xc, yc, n20, n11, n02) | moments of a conic (circle, sphere) |
//! | [`GenericFeature`] | user value and L | |

use crate::error::ServoError;

mod generic;
mod line;
mod moments;
mod point;
mod spatial;

pub mod model;

pub use generic::GenericFeature;
pub use line::{LineFeature, SegmentFeature, cylinder_limbs};
pub use moments::{
    EllipseFeature, ImageMoments, MAX_MOMENT_ORDER, MomentFeature, MomentKind, polygon_moments,
    polygon_moments_order3,
};
pub use point::{DepthFeature, ImagePoint, PixelPoint, PolarPoint};
pub use spatial::{
    PlaneFeature, Point3dFeature, RotationKind, ThetaUFeature, TranslationFeature, TranslationKind,
};

/// One row of an interaction matrix: the coefficients of `[vx, vy, vz, wx, wy, wz]`.
pub type Row = [f64; 6];

/// The largest dimension of a built-in feature (the ellipse, 5); a [`GenericFeature`] may be
/// larger.
pub const MAX_BUILTIN_DIM: usize = 5;

/// What every visual feature provides. All methods write into caller-provided slices of length
/// [`Feature::dim`], so that a task evaluates its features without allocating.
pub trait Feature {
    /// Number of components of `s`.
    fn dim(&self) -> usize;
    /// Writes `s` into `out` (`out.len() == dim()`).
    fn value(&self, out: &mut [f64]);
    /// Writes the error `s - s*` into `out`; angles are wrapped into `(-pi, pi]`.
    fn error(&self, desired: &Self, out: &mut [f64]);
    /// Writes the interaction matrix rows `L_s` into `out` (`out.len() == dim()`).
    fn interaction(&self, out: &mut [Row]);
    /// Picks, among the equivalent representations of the measurement, the one closest to
    /// `reference` (the (rho, theta) ~ (-rho, theta + pi) ambiguity of lines; a task passes the
    /// previous measurement). The default does nothing.
    fn align_to(&mut self, _reference: &Self) {}
}

/// Which components of a feature enter the task (ViSP's `select` masks): bit `i` selects
/// component `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Selection(pub u32);

impl Selection {
    /// Every component.
    pub const ALL: Selection = Selection(u32::MAX);

    /// Only component `i`.
    pub const fn only(i: usize) -> Selection {
        Selection(1 << i)
    }

    /// The components listed.
    pub fn of(components: &[usize]) -> Selection {
        Selection(components.iter().fold(0, |m, &i| m | (1 << i)))
    }

    /// Whether component `i` is selected.
    #[inline]
    pub fn contains(self, i: usize) -> bool {
        i < 32 && self.0 & (1 << i) != 0
    }

    /// The number of selected components of a feature of dimension `dim`, or an error if the
    /// selection picks none of them or a component beyond `dim` (other than through `ALL`).
    pub fn count(self, dim: usize) -> Result<usize, ServoError> {
        if self != Selection::ALL && dim < 32 && self.0 >> dim != 0 {
            return Err(ServoError::BadSelection { mask: self.0, dim });
        }
        let n = (0..dim).filter(|&i| self.contains(i)).count();
        if n == 0 { Err(ServoError::BadSelection { mask: self.0, dim }) } else { Ok(n) }
    }
}

impl std::ops::BitOr for Selection {
    type Output = Selection;
    fn bitor(self, rhs: Selection) -> Selection {
        Selection(self.0 | rhs.0)
    }
}

/// Wraps an angle into `(-pi, pi]`.
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut r = a % (2.0 * PI);
    if r > PI {
        r -= 2.0 * PI;
    } else if r <= -PI {
        r += 2.0 * PI;
    }
    r
}

/// Any visual feature, for stacking heterogeneous features in one task.
///
/// Held by value (the moment variant is the large one, a few hundred bytes): boxing it would
/// allocate at every new measurement.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum VisualFeature {
    /// Normalized image point [6.16].
    Point(ImagePoint),
    /// Pixel image point [6.19].
    Pixel(PixelPoint),
    /// Depth ratio log(Z/Z*).
    Depth(DepthFeature),
    /// Polar coordinates of an image point.
    Polar(PolarPoint),
    /// 3-D point [6.51].
    Point3d(Point3dFeature),
    /// Translation of a pose [6.51]-[6.54].
    Translation(TranslationFeature),
    /// theta-u of a rotation [6.45]-[6.50].
    ThetaU(ThetaUFeature),
    /// 3-D plane [6.58].
    Plane(PlaneFeature),
    /// Image line (rho, theta) [6.31].
    Line(LineFeature),
    /// Image segment.
    Segment(SegmentFeature),
    /// A moment-based feature [6.34]-[6.40].
    Moment(MomentFeature),
    /// Ellipse (xc, yc, n20, n11, n02).
    Ellipse(EllipseFeature),
    /// User-given value and interaction matrix.
    Generic(GenericFeature),
}

macro_rules! dispatch {
    ($self:expr, $f:ident => $body:expr) => {
        match $self {
            VisualFeature::Point($f) => $body,
            VisualFeature::Pixel($f) => $body,
            VisualFeature::Depth($f) => $body,
            VisualFeature::Polar($f) => $body,
            VisualFeature::Point3d($f) => $body,
            VisualFeature::Translation($f) => $body,
            VisualFeature::ThetaU($f) => $body,
            VisualFeature::Plane($f) => $body,
            VisualFeature::Line($f) => $body,
            VisualFeature::Segment($f) => $body,
            VisualFeature::Moment($f) => $body,
            VisualFeature::Ellipse($f) => $body,
            VisualFeature::Generic($f) => $body,
        }
    };
}

macro_rules! dispatch_pair {
    ($a:expr, $b:expr, $x:ident, $y:ident => $body:expr) => {
        match ($a, $b) {
            (VisualFeature::Point($x), VisualFeature::Point($y)) => $body,
            (VisualFeature::Pixel($x), VisualFeature::Pixel($y)) => $body,
            (VisualFeature::Depth($x), VisualFeature::Depth($y)) => $body,
            (VisualFeature::Polar($x), VisualFeature::Polar($y)) => $body,
            (VisualFeature::Point3d($x), VisualFeature::Point3d($y)) => $body,
            (VisualFeature::Translation($x), VisualFeature::Translation($y)) => $body,
            (VisualFeature::ThetaU($x), VisualFeature::ThetaU($y)) => $body,
            (VisualFeature::Plane($x), VisualFeature::Plane($y)) => $body,
            (VisualFeature::Line($x), VisualFeature::Line($y)) => $body,
            (VisualFeature::Segment($x), VisualFeature::Segment($y)) => $body,
            (VisualFeature::Moment($x), VisualFeature::Moment($y)) => $body,
            (VisualFeature::Ellipse($x), VisualFeature::Ellipse($y)) => $body,
            (VisualFeature::Generic($x), VisualFeature::Generic($y)) => $body,
            _ => {}
        }
    };
}

impl VisualFeature {
    /// The kind's name, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            VisualFeature::Point(_) => "image point",
            VisualFeature::Pixel(_) => "pixel point",
            VisualFeature::Depth(_) => "depth log(Z/Z*)",
            VisualFeature::Polar(_) => "polar point",
            VisualFeature::Point3d(_) => "3-D point",
            VisualFeature::Translation(_) => "translation",
            VisualFeature::ThetaU(_) => "theta-u",
            VisualFeature::Plane(_) => "plane",
            VisualFeature::Line(_) => "line",
            VisualFeature::Segment(_) => "segment",
            VisualFeature::Moment(_) => "moment",
            VisualFeature::Ellipse(_) => "ellipse",
            VisualFeature::Generic(_) => "generic",
        }
    }

    /// Whether `other` is a feature of the same kind and dimension (what a task entry needs
    /// between current and desired).
    pub fn compatible(&self, other: &VisualFeature) -> Result<(), ServoError> {
        let same_kind = std::mem::discriminant(self) == std::mem::discriminant(other);
        let same_sub = match (self, other) {
            (VisualFeature::Translation(a), VisualFeature::Translation(b)) => a.kind == b.kind,
            (VisualFeature::ThetaU(a), VisualFeature::ThetaU(b)) => a.kind == b.kind,
            (VisualFeature::Moment(a), VisualFeature::Moment(b)) => a.kind == b.kind,
            (VisualFeature::Segment(a), VisualFeature::Segment(b)) => a.normalized == b.normalized,
            _ => true,
        };
        if !same_kind || !same_sub || self.dim() != other.dim() {
            return Err(ServoError::KindMismatch { current: self.kind(), desired: other.kind() });
        }
        Ok(())
    }
}

impl Feature for VisualFeature {
    fn dim(&self) -> usize {
        dispatch!(self, f => f.dim())
    }
    fn value(&self, out: &mut [f64]) {
        dispatch!(self, f => f.value(out))
    }
    /// Kinds must match (checked when a task entry is made); a mismatch writes nothing.
    fn error(&self, desired: &Self, out: &mut [f64]) {
        dispatch_pair!(self, desired, a, b => a.error(b, out))
    }
    fn interaction(&self, out: &mut [Row]) {
        dispatch!(self, f => f.interaction(out))
    }
    fn align_to(&mut self, desired: &Self) {
        dispatch_pair!(self, desired, a, b => a.align_to(b))
    }
}

macro_rules! from_impl {
    ($t:ty, $v:ident) => {
        impl From<$t> for VisualFeature {
            fn from(f: $t) -> Self {
                VisualFeature::$v(f)
            }
        }
    };
}
from_impl!(ImagePoint, Point);
from_impl!(PixelPoint, Pixel);
from_impl!(DepthFeature, Depth);
from_impl!(PolarPoint, Polar);
from_impl!(Point3dFeature, Point3d);
from_impl!(TranslationFeature, Translation);
from_impl!(ThetaUFeature, ThetaU);
from_impl!(PlaneFeature, Plane);
from_impl!(LineFeature, Line);
from_impl!(SegmentFeature, Segment);
from_impl!(MomentFeature, Moment);
from_impl!(EllipseFeature, Ellipse);
from_impl!(GenericFeature, Generic);

/// Default `s - s*` for features without angles.
#[inline]
pub(crate) fn difference<F: Feature>(current: &F, desired: &F, out: &mut [f64]) {
    let n = current.dim();
    let mut s = [0.0; MAX_BUILTIN_DIM];
    let mut d = [0.0; MAX_BUILTIN_DIM];
    current.value(&mut s[..n]);
    desired.value(&mut d[..n]);
    for i in 0..n {
        out[i] = s[i] - d[i];
    }
}

/// Convenience for tests and one-off use: the interaction matrix as an allocated `dim x 6`
/// matrix.
pub fn interaction_matrix<F: Feature>(f: &F) -> nalgebra::DMatrix<f64> {
    let n = f.dim();
    let mut rows = vec![[0.0; 6]; n];
    f.interaction(&mut rows);
    nalgebra::DMatrix::from_fn(n, 6, |i, j| rows[i][j])
}

/// Convenience for tests and one-off use: the value as an allocated vector.
pub fn value_vector<F: Feature>(f: &F) -> nalgebra::DVector<f64> {
    let mut v = vec![0.0; f.dim()];
    f.value(&mut v);
    nalgebra::DVector::from_vec(v)
}

/// The interaction matrix rows of an image point [6.16].
#[inline]
pub(crate) fn point_rows(x: f64, y: f64, inv_z: f64) -> [Row; 2] {
    [
        [-inv_z, 0.0, x * inv_z, x * y, -(1.0 + x * x), y],
        [0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x],
    ]
}

/// `a * r1 + b * r2`.
#[inline]
pub(crate) fn combine(a: f64, r1: &Row, b: f64, r2: &Row) -> Row {
    let mut out = [0.0; 6];
    for k in 0..6 {
        out[k] = a * r1[k] + b * r2[k];
    }
    out
}
