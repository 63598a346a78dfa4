//! Plane-to-image homographies by the normalized DLT (Hartley & Zisserman, Multiple View
//! Geometry, 2nd ed., algorithm 4.2).

use nalgebra::{DMatrix, Matrix3, Point2, SMatrix, SVector};

use crate::PoseError;

/// Hartley's similarity normalization of a point set: centroid to the origin, mean distance to
/// the origin `sqrt(2)`. Returns `T` with `x_normalized = T x`, or `None` if all points coincide.
fn normalization(points: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let c = points.iter().fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords) / n;
    let mean_dist = points.iter().map(|p| (p.coords - c).norm()).sum::<f64>() / n;
    if !(mean_dist > 1e-300 && mean_dist.is_finite()) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean_dist;
    Some(Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0))
}

#[inline]
fn apply(t: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    // T is a similarity: no division needed.
    Point2::new(t[(0, 0)] * p.x + t[(0, 2)], t[(1, 1)] * p.y + t[(1, 2)])
}

/// The homography `H` with `dst_i ~ H src_i` (homogeneous), from `n >= 4` correspondences, by
/// the normalized DLT: exact for 4 points (an 8x8 linear solve, `h33 = 1` in normalized
/// coordinates), least squares on the algebraic error for more (the right singular vector of the
/// `2n x 9` system with the smallest singular value). `H` is scaled so that `H[(2, 2)] = 1` when
/// possible.
///
/// Errors: fewer than 4 points, different lengths, non-finite coordinates, or a degenerate
/// configuration (coincident or collinear points).
pub fn homography_dlt(src: &[Point2<f64>], dst: &[Point2<f64>]) -> Result<Matrix3<f64>, PoseError> {
    if src.len() != dst.len() {
        return Err(PoseError::LengthMismatch { object: src.len(), image: dst.len() });
    }
    if src.len() < 4 {
        return Err(PoseError::NotEnoughPoints {
            method: "homography DLT",
            needed: 4,
            got: src.len(),
        });
    }
    if src.iter().chain(dst).any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(PoseError::NonFinite("homography point"));
    }
    let degenerate = PoseError::Degenerate("coincident points for the homography");
    let ts = normalization(src).ok_or(degenerate.clone())?;
    let td = normalization(dst).ok_or(degenerate)?;
    let hn = if src.len() == 4 {
        // Exactly determined: refuse three collinear points in either set (normalized
        // coordinates have unit scale, so the area threshold is absolute).
        for (pts, t) in [(src, &ts), (dst, &td)] {
            let q: [Point2<f64>; 4] = std::array::from_fn(|i| apply(t, &pts[i]));
            for (i, j, k) in [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)] {
                let (a, b) = (q[j] - q[i], q[k] - q[i]);
                if (a.x * b.y - a.y * b.x).abs() < 1e-9 {
                    return Err(PoseError::Degenerate(
                        "three of the four homography points are collinear",
                    ));
                }
            }
        }
        // A h = b with h = (h11 .. h32), h33 = 1:
        //   x' = (h11 x + h12 y + h13) / (h31 x + h32 y + 1), same for y'.
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for i in 0..4 {
            let p = apply(&ts, &src[i]);
            let q = apply(&td, &dst[i]);
            let (r0, r1) = (2 * i, 2 * i + 1);
            a[(r0, 0)] = p.x;
            a[(r0, 1)] = p.y;
            a[(r0, 2)] = 1.0;
            a[(r0, 6)] = -p.x * q.x;
            a[(r0, 7)] = -p.y * q.x;
            b[r0] = q.x;
            a[(r1, 3)] = p.x;
            a[(r1, 4)] = p.y;
            a[(r1, 5)] = 1.0;
            a[(r1, 6)] = -p.x * q.y;
            a[(r1, 7)] = -p.y * q.y;
            b[r1] = q.y;
        }
        let h = a
            .lu()
            .solve(&b)
            .ok_or(PoseError::Degenerate("three of the four homography points are collinear"))?;
        Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0)
    } else {
        let n = src.len();
        let mut a = DMatrix::<f64>::zeros(2 * n, 9);
        for i in 0..n {
            let p = apply(&ts, &src[i]);
            let q = apply(&td, &dst[i]);
            let r0 = 2 * i;
            let row0 = [p.x, p.y, 1.0, 0.0, 0.0, 0.0, -q.x * p.x, -q.x * p.y, -q.x];
            let row1 = [0.0, 0.0, 0.0, p.x, p.y, 1.0, -q.y * p.x, -q.y * p.y, -q.y];
            for c in 0..9 {
                a[(r0, c)] = row0[c];
                a[(r0 + 1, c)] = row1[c];
            }
        }
        // Smallest right singular vector of A: the eigenvector of A^T A with the smallest
        // eigenvalue (fine after normalization; 9x9, no allocation beyond A).
        let ata: SMatrix<f64, 9, 9> = SMatrix::from_iterator((a.transpose() * &a).iter().copied());
        let eig = ata.symmetric_eigen();
        let (imin, _) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))
            .ok_or(PoseError::Degenerate("homography eigen decomposition"))?;
        let h = eig.eigenvectors.column(imin);
        // rank check: the second smallest eigenvalue must be clearly non-zero
        let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        if ev[1] <= 1e-12 * ev[8].max(1e-300) {
            return Err(PoseError::Degenerate("collinear homography points"));
        }
        Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8])
    };
    let td_inv = td.try_inverse().ok_or(PoseError::Degenerate("normalization"))?;
    let mut h = td_inv * hn * ts;
    if h[(2, 2)].abs() > 1e-12 * h.norm() {
        h /= h[(2, 2)];
    }
    if !h.iter().all(|x| x.is_finite()) {
        return Err(PoseError::Degenerate("non-finite homography"));
    }
    Ok(h)
}

/// `H p` dehomogenized.
#[inline]
pub fn apply_homography(h: &Matrix3<f64>, p: &Point2<f64>) -> Point2<f64> {
    let w = h[(2, 0)] * p.x + h[(2, 1)] * p.y + h[(2, 2)];
    Point2::new(
        (h[(0, 0)] * p.x + h[(0, 1)] * p.y + h[(0, 2)]) / w,
        (h[(1, 0)] * p.x + h[(1, 1)] * p.y + h[(1, 2)]) / w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h_true() -> Matrix3<f64> {
        Matrix3::new(1.2, 0.1, 3.0, -0.2, 0.9, -1.0, 0.01, -0.02, 1.0)
    }

    #[test]
    fn four_and_more_points_recover_a_homography() {
        let src: Vec<Point2<f64>> =
            [(0.0, 0.0), (2.0, 0.1), (2.2, 1.9), (-0.1, 2.0), (1.0, 1.0), (0.5, 1.7)]
                .iter()
                .map(|&(x, y)| Point2::new(x, y))
                .collect();
        let dst: Vec<_> = src.iter().map(|p| apply_homography(&h_true(), p)).collect();
        for n in [4, 6] {
            let h = homography_dlt(&src[..n], &dst[..n]).unwrap();
            assert!((h - h_true()).norm() < 1e-9, "n = {n}: {h}");
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let p = Point2::new(1.0, 1.0);
        assert!(matches!(homography_dlt(&[p; 3], &[p; 3]), Err(PoseError::NotEnoughPoints { .. })));
        assert!(matches!(homography_dlt(&[p; 4], &[p; 4]), Err(PoseError::Degenerate(_))));
        assert!(matches!(homography_dlt(&[p; 4], &[p; 5]), Err(PoseError::LengthMismatch { .. })));
        let line: Vec<_> = (0..4).map(|i| Point2::new(i as f64, 2.0 * i as f64)).collect();
        assert!(homography_dlt(&line, &line).is_err());
        let nan = [Point2::new(f64::NAN, 0.0), p, p, p];
        assert!(matches!(homography_dlt(&nan, &nan), Err(PoseError::NonFinite(_))));
    }
}
