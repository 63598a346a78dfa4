//! General pose from 2-D/3-D correspondences: an initial solver (DLT for non-planar points,
//! IPPE for planar ones), RANSAC, VVS refinement and the pose covariance.

use kinesight_camera::Intrinsics;
use kinesight_spatial::{Pose, Rotation};
use nalgebra::{DMatrix, Matrix3, Matrix6, Point2, Point3, SMatrix, Translation3, Vector3};

use super::planar::{ippe, orthonormalize_rotation};
use super::vvs::{VvsSettings, pose_covariance, refine_pose_vvs, reprojection_rms};
use crate::PoseError;

/// Points whose spread across their best-fit plane is below this fraction of their spread along
/// it are treated as planar.
const PLANAR_RATIO: f64 = 1e-6;

/// The result of [`solve_pnp`] and [`solve_pnp_ransac`].
#[derive(Debug, Clone, PartialEq)]
pub struct PnpSolution {
    /// The pose of the object in the camera frame (ViSP's `cMo`).
    pub camera_from_object: Pose,
    /// RMS reprojection error on the inliers, pixels.
    pub reprojection_error: f64,
    /// Covariance of the pose ([`pose_covariance`]): the camera twist `(v, omega)` of the
    /// correction `cMo <- exp(v)^-1 cMo`, m^2 / rad^2, from the residual variance. Zero when the
    /// points are exactly matched or fewer than 4.
    pub covariance: Matrix6<f64>,
    /// Indices of the correspondences used (all for [`solve_pnp`]; the RANSAC inliers).
    pub inliers: Vec<usize>,
    /// Whether the object points were treated as planar (IPPE start) or not (DLT start).
    pub planar: bool,
    /// VVS iterations of the final refinement.
    pub iterations: usize,
}

/// The plane through `points` if they are (nearly) coplanar: `object_from_plane` maps plane
/// coordinates (`z = 0` on the plane, origin at the centroid) to object coordinates.
fn plane_frame(points: &[Point3<f64>]) -> Option<Pose> {
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (lmin, lmax) = (eig.eigenvalues[idx[0]], eig.eigenvalues[idx[2]]);
    if !(lmin.max(0.0).sqrt() <= PLANAR_RATIO * lmax.max(0.0).sqrt()) {
        return None;
    }
    // plane axes: largest spread -> x, then y, normal -> z (right-handed)
    let ex = eig.eigenvectors.column(idx[2]).into_owned();
    let ey = eig.eigenvectors.column(idx[1]).into_owned();
    let ez = ex.cross(&ey);
    let r = Rotation::from_matrix_unchecked(Matrix3::from_columns(&[ex, ey, ez]));
    Some(Pose::from_parts(Translation3::from(c), r))
}

/// The DLT pose (Hartley & Zisserman, algorithm 7.1, on normalized image coordinates): the
/// 3x4 matrix `[R | t]` up to scale from `n >= 6` non-coplanar points, its left 3x3 block
/// projected onto SO(3) (polar decomposition) and its scale removed from `t`.
fn dlt_pose(object: &[Point3<f64>], normalized: &[Point2<f64>]) -> Result<Pose, PoseError> {
    let n = object.len();
    if n < 6 {
        return Err(PoseError::NotEnoughPoints { method: "DLT pose", needed: 6, got: n });
    }
    // Normalize the 3-D points: centroid to the origin, mean distance sqrt(3).
    let c = object.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let md = object.iter().map(|p| (p.coords - c).norm()).sum::<f64>() / n as f64;
    if !(md > 0.0) {
        return Err(PoseError::Degenerate("coincident object points"));
    }
    let s = 3f64.sqrt() / md;
    let mut a = DMatrix::<f64>::zeros(2 * n, 12);
    for (i, (x3, m)) in object.iter().zip(normalized).enumerate() {
        let x = (x3.coords - c) * s;
        let xh = [x.x, x.y, x.z, 1.0];
        for k in 0..4 {
            a[(2 * i, k)] = xh[k];
            a[(2 * i, 8 + k)] = -m.x * xh[k];
            a[(2 * i + 1, 4 + k)] = xh[k];
            a[(2 * i + 1, 8 + k)] = -m.y * xh[k];
        }
    }
    let ata: SMatrix<f64, 12, 12> = SMatrix::from_iterator((a.transpose() * &a).iter().copied());
    let eig = ata.symmetric_eigen();
    let mut order: Vec<usize> = (0..12).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    if eig.eigenvalues[order[1]] <= 1e-12 * eig.eigenvalues[order[11]].max(1e-300) {
        return Err(PoseError::Degenerate("DLT: the points do not determine a projection"));
    }
    let p = eig.eigenvectors.column(order[0]);
    // P' maps normalized 3-D points: P = P' T with T = [s I, -s c; 0 1].
    let mut m = Matrix3::new(p[0], p[1], p[2], p[4], p[5], p[6], p[8], p[9], p[10]);
    let mut t = Vector3::new(p[3], p[7], p[11]);
    // undo the normalization: M X' + t = M s (X - c) + t = (s M) X + (t - s M c)
    t -= m * c * s;
    m *= s;
    if m.determinant() < 0.0 {
        m = -m;
        t = -t;
    }
    let svd = m.svd(false, false);
    let scale = svd.singular_values.mean();
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(PoseError::Degenerate("DLT: zero projection"));
    }
    let r = orthonormalize_rotation(&m);
    Ok(Pose::from_parts(Translation3::from(t / scale), r))
}

/// The initial pose of `object` seen at `image`, and whether the points were planar.
fn initial_pose(
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> Result<(Pose, bool), PoseError> {
    if let Some(object_from_plane) = plane_frame(object) {
        let plane_from_object = object_from_plane.inverse();
        let on_plane: Vec<Point3<f64>> = object
            .iter()
            .map(|p| {
                let q = plane_from_object * p;
                Point3::new(q.x, q.y, 0.0)
            })
            .collect();
        let [best, _] = ippe(&on_plane, image, k)?;
        Ok((best.camera_from_object * plane_from_object, true))
    } else {
        let normalized: Vec<Point2<f64>> = image
            .iter()
            .map(|m| {
                let (x, y) = k.normalized_from_pixel(m.x, m.y);
                Point2::new(x, y)
            })
            .collect();
        Ok((dlt_pose(object, &normalized)?, false))
    }
}

fn check_input(object: &[Point3<f64>], image: &[Point2<f64>]) -> Result<(), PoseError> {
    if object.len() != image.len() {
        return Err(PoseError::LengthMismatch { object: object.len(), image: image.len() });
    }
    if object.iter().any(|p| !p.coords.iter().all(|c| c.is_finite()))
        || image.iter().any(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(PoseError::NonFinite("PnP point"));
    }
    Ok(())
}

fn covariance_or_zero(
    pose: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
) -> Matrix6<f64> {
    pose_covariance(pose, object, image, k).unwrap_or_else(|_| Matrix6::zeros())
}

/// The pose of `object` (3-D, object frame) seen at `image` (pixels, OpenCV convention, no
/// distortion): DLT (>= 6 non-coplanar points) or IPPE (>= 4 coplanar points, the better of the
/// two solutions), then VVS ([`refine_pose_vvs`]), then the covariance. Every correspondence is
/// used; see [`solve_pnp_ransac`] for data with outliers.
pub fn solve_pnp(
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
    settings: &VvsSettings,
) -> Result<PnpSolution, PoseError> {
    check_input(object, image)?;
    if object.len() < 4 {
        return Err(PoseError::NotEnoughPoints { method: "PnP", needed: 4, got: object.len() });
    }
    let (init, planar) = initial_pose(object, image, k)?;
    let (pose, rep) = refine_pose_vvs(&init, object, image, k, settings)?;
    Ok(PnpSolution {
        camera_from_object: pose,
        reprojection_error: rep.rms_error,
        covariance: covariance_or_zero(&pose, object, image, k),
        inliers: (0..object.len()).collect(),
        planar,
        iterations: rep.iterations,
    })
}

/// Settings of [`solve_pnp_ransac`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacSettings {
    /// A correspondence is an inlier when its reprojection error is below this (pixels;
    /// default 2).
    pub threshold: f64,
    /// Iteration limit (default 500).
    pub max_iterations: usize,
    /// Stop early once this probability of having drawn an all-inlier sample is reached
    /// (default 0.99; the usual `log(1 - p) / log(1 - w^k)` bound).
    pub confidence: f64,
    /// Minimum consensus (default: the sample size, 4 planar or 6 non-planar).
    pub min_inliers: Option<usize>,
    /// Seed of the sampler (the result is deterministic for a seed).
    pub seed: u64,
    /// The VVS refinement of the consensus.
    pub vvs: VvsSettings,
}

impl Default for RansacSettings {
    fn default() -> Self {
        Self {
            threshold: 2.0,
            max_iterations: 500,
            confidence: 0.99,
            min_inliers: None,
            seed: 0x5eed,
            vvs: VvsSettings::default(),
        }
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a small, seeded generator for sampling.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0), by Lemire's multiply-shift (bias below 2^-32 for small n).
    fn below(&mut self, n: usize) -> usize {
        (((self.next() >> 32) * n as u64) >> 32) as usize
    }
}

fn inliers_of(
    pose: &Pose,
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
    threshold: f64,
) -> Vec<usize> {
    let t2 = threshold * threshold;
    (0..object.len())
        .filter(|&i| {
            let p = pose * object[i];
            if !(p.z > 0.0) {
                return false;
            }
            let (u, v) = k.pixel_from_normalized(p.x / p.z, p.y / p.z);
            (u - image[i].x).powi(2) + (v - image[i].y).powi(2) < t2
        })
        .collect()
}

/// [`solve_pnp`] robust to outliers: RANSAC (Fischler & Bolles 1981) over minimal samples (4
/// points for a planar object, solved by IPPE; 6 otherwise, by the DLT), scored by the number
/// of correspondences within `settings.threshold` pixels; the best consensus is re-solved,
/// refined by VVS, its inliers recomputed, and refined again.
pub fn solve_pnp_ransac(
    object: &[Point3<f64>],
    image: &[Point2<f64>],
    k: &Intrinsics,
    settings: &RansacSettings,
) -> Result<PnpSolution, PoseError> {
    check_input(object, image)?;
    if !(settings.threshold > 0.0 && settings.threshold.is_finite()) {
        return Err(PoseError::NonFinite("RANSAC threshold (must be positive)"));
    }
    let planar = plane_frame(object).is_some();
    let sample_size = if planar { 4 } else { 6 };
    let n = object.len();
    if n < sample_size {
        return Err(PoseError::NotEnoughPoints {
            method: "PnP RANSAC",
            needed: sample_size,
            got: n,
        });
    }
    let needed = settings.min_inliers.unwrap_or(sample_size).max(sample_size);
    let mut rng = SplitMix64(settings.seed);
    let mut best: Vec<usize> = Vec::new();
    let mut limit = settings.max_iterations;
    let mut iterations = 0;
    let mut sample = [0usize; 6];
    let mut obj_s = [Point3::origin(); 6];
    let mut img_s = [Point2::origin(); 6];
    while iterations < limit {
        iterations += 1;
        // draw `sample_size` distinct indices
        let mut m = 0;
        while m < sample_size {
            let i = rng.below(n);
            if !sample[..m].contains(&i) {
                sample[m] = i;
                m += 1;
            }
        }
        for j in 0..sample_size {
            obj_s[j] = object[sample[j]];
            img_s[j] = image[sample[j]];
        }
        let Ok((pose, _)) = initial_pose(&obj_s[..sample_size], &img_s[..sample_size], k) else {
            continue;
        };
        let inl = inliers_of(&pose, object, image, k, settings.threshold);
        if inl.len() > best.len() {
            best = inl;
            let w = best.len() as f64 / n as f64;
            let denom = (1.0 - w.powi(sample_size as i32)).ln();
            if denom < 0.0 {
                let bound = ((1.0 - settings.confidence).ln() / denom).ceil();
                if bound.is_finite() && bound >= 0.0 {
                    limit = limit.min(bound as usize);
                }
            } else {
                limit = iterations; // every point is an inlier
            }
        }
    }
    if best.len() < needed {
        return Err(PoseError::NoConsensus { needed, iterations });
    }
    let mut inliers = best;
    let mut result = None;
    for _ in 0..2 {
        let o: Vec<Point3<f64>> = inliers.iter().map(|&i| object[i]).collect();
        let m: Vec<Point2<f64>> = inliers.iter().map(|&i| image[i]).collect();
        let (init, _) = initial_pose(&o, &m, k)?;
        let (pose, rep) = refine_pose_vvs(&init, &o, &m, k, &settings.vvs)?;
        result = Some((pose, rep, o, m));
        let again = inliers_of(&pose, object, image, k, settings.threshold);
        if again == inliers || again.len() < needed {
            break;
        }
        inliers = again;
    }
    let Some((pose, rep, o, m)) = result else { unreachable!("the loop runs at least once") };
    Ok(PnpSolution {
        camera_from_object: pose,
        reprojection_error: reprojection_rms(&pose, &o, &m, k),
        covariance: covariance_or_zero(&pose, &o, &m, k),
        inliers,
        planar,
        iterations: rep.iterations,
    })
}
