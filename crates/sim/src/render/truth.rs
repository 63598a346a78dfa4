//! Ground truth of a frame: poses, projected feature points, image lines and region moments,
//! all in the project's pixel convention (centres at integer coordinates) and computed through
//! the same camera model as the image.

use kinesight_camera::Camera;
use kinesight_spatial::Pose;
use kinesight_stage::moments::{Moments, polygon_moments};
use nalgebra::{Matrix2, Matrix3, Point2, Point3, Vector2};

use super::RenderError;
use super::scene::Scene;
use super::target::Region;

/// An image line `x cos(theta) + y sin(theta) = rho` [6.27] (ViSP's `vpFeatureLine`), `rho >= 0`,
/// `theta` in `(-pi, pi]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImageLine {
    /// `rho` in normalized coordinates (the visual-servoing feature).
    pub rho: f64,
    /// `theta`, normalized coordinates.
    pub theta: f64,
    /// `rho` in pixels: the line `u cos(theta_pixels) + v sin(theta_pixels) = rho_pixels` of the
    /// distortion-free image (with distortion the imaged line is curved; this is the line its
    /// undistorted points lie on).
    pub rho_pixels: f64,
    /// `theta` in pixels.
    pub theta_pixels: f64,
    /// The segment's two ends, projected (with distortion); NaN when not projectable.
    pub endpoints: [Point2<f64>; 2],
}

/// The ground truth of one target (the default: identity pose, nothing seen).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TargetTruth {
    /// The target's pose in the camera frame.
    pub camera_from_target: Pose,
    /// Whether the camera faces the printed side (the target is drawn only then).
    pub facing: bool,
    /// The target's [`object_points`](super::Target::object_points) projected: tag corners in
    /// the detector's order, chessboard inner corners, dot centres, polygon vertices. NaN for a
    /// point that does not project (behind the camera, outside the distortion model's range).
    pub points: Vec<Point2<f64>>,
    /// Whether every point projected and lies inside the image.
    pub points_in_image: bool,
    /// The image of the target's origin (a tag's centre); `None` when it does not project.
    pub centre: Option<Point2<f64>>,
    /// The image lines of the target's [`line_segments`](super::Target::line_segments).
    pub lines: Vec<ImageLine>,
    /// Moments (pixel coordinates, orders 0-3) of the images of the target's
    /// [`regions`](super::Target::regions): a dot's centroid is `centroid()` of its entry.
    /// Without distortion they are exact (a disc images to an ellipse, a polygon to a polygon);
    /// with distortion they are those of the boundary sampled at 1024 points (a dot) or 64 per
    /// edge (a polygon), projected. `None` when a region does not project entirely.
    pub regions: Vec<Option<Moments>>,
}

/// The ground truth of a frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameTruth {
    /// The camera's pose in the world, when the scene gives it.
    pub world_from_camera: Option<Pose>,
    /// One entry per scene object, in order.
    pub targets: Vec<TargetTruth>,
    boundary: Vec<(f64, f64)>,
}

const DISC_SAMPLES: usize = 1024;
const EDGE_SAMPLES: usize = 64;

/// Writes the ground truth of `scene` seen by `camera` into `truth`, reusing its buffers (no
/// allocation once they are large enough).
pub fn ground_truth(
    camera: &Camera,
    scene: &Scene,
    truth: &mut FrameTruth,
) -> Result<(), RenderError> {
    truth.world_from_camera = scene.world_from_camera;
    truth.targets.truncate(scene.objects.len());
    while truth.targets.len() < scene.objects.len() {
        truth.targets.push(TargetTruth::default());
    }
    let nan = Point2::new(f64::NAN, f64::NAN);
    let project = |p: Point3<f64>| camera.project(&p).map(|(u, v)| Point2::new(u, v));
    for (o, t) in scene.objects.iter().zip(truth.targets.iter_mut()) {
        let pose = o.camera_from_target;
        let r = pose.rotation.matrix();
        t.camera_from_target = pose;
        t.facing = pose.translation.vector.dot(&r.column(2)) < 0.0;
        t.points.clear();
        t.points_in_image = true;
        for p in &o.target.points {
            match project(pose * p) {
                Ok(q) => {
                    t.points_in_image &= camera.contains(q.x, q.y);
                    t.points.push(q);
                }
                Err(_) => {
                    t.points_in_image = false;
                    t.points.push(nan);
                }
            }
        }
        t.centre = project(pose * Point3::origin()).ok();
        t.lines.clear();
        for [a, b] in &o.target.lines {
            let (pa, pb) = (pose * a, pose * b);
            t.lines.push(image_line(camera, &pa, &pb));
        }
        t.regions.clear();
        for region in &o.target.regions {
            let m = region_moments(camera, &pose, region, &mut truth.boundary);
            t.regions.push(m);
        }
    }
    Ok(())
}

/// The image line of the 3-D line through `a` and `b` (camera frame): the plane through the
/// optical centre and the line has normal `n = a x b`, and the line is `n . (x, y, 1) = 0`,
/// i.e. `theta = atan2(n_y, n_x)`, `rho = -n_z / |(n_x, n_y)|` [6.27]; in pixels
/// `x = (u - c_x) / f_x` [6.17] gives the coefficients `(n_x / f_x, n_y / f_y, n_z - n_x c_x / f_x
/// - n_y c_y / f_y)`.
fn image_line(camera: &Camera, a: &Point3<f64>, b: &Point3<f64>) -> ImageLine {
    let n = a.coords.cross(&b.coords);
    let k = &camera.intrinsics;
    let (rho, theta) = rho_theta(n.x, n.y, n.z);
    let (rho_pixels, theta_pixels) =
        rho_theta(n.x / k.fx, n.y / k.fy, n.z - n.x * k.cx / k.fx - n.y * k.cy / k.fy);
    let nan = Point2::new(f64::NAN, f64::NAN);
    let end = |p: &Point3<f64>| camera.project(p).map(|(u, v)| Point2::new(u, v)).unwrap_or(nan);
    ImageLine { rho, theta, rho_pixels, theta_pixels, endpoints: [end(a), end(b)] }
}

/// `(rho, theta)` of the line `a x + b y + c = 0`, `rho >= 0`, `theta` in `(-pi, pi]`.
fn rho_theta(a: f64, b: f64, c: f64) -> (f64, f64) {
    let norm = a.hypot(b);
    let (mut rho, mut theta) = (-c / norm, b.atan2(a));
    if rho < 0.0 {
        rho = -rho;
        theta =
            if theta <= 0.0 { theta + std::f64::consts::PI } else { theta - std::f64::consts::PI };
    }
    (rho, theta)
}

fn region_moments(
    camera: &Camera,
    pose: &Pose,
    region: &Region,
    boundary: &mut Vec<(f64, f64)>,
) -> Option<Moments> {
    let undistorted = camera.distortion.is_none();
    boundary.clear();
    match region {
        Region::Disc(c, r) => {
            if undistorted {
                return ellipse_moments(camera, pose, *c, *r);
            }
            for i in 0..DISC_SAMPLES {
                let a = std::f64::consts::TAU * i as f64 / DISC_SAMPLES as f64;
                let p = Point3::new(c[0] + r * a.cos(), c[1] + r * a.sin(), 0.0);
                boundary.push(camera.project(&(pose * p)).ok()?);
            }
        }
        Region::Polygon(v) => {
            let steps = if undistorted { 1 } else { EDGE_SAMPLES };
            for i in 0..v.len() {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                for s in 0..steps {
                    let f = s as f64 / steps as f64;
                    let p = Point3::new(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), 0.0);
                    boundary.push(camera.project(&(pose * p)).ok()?);
                }
            }
        }
    }
    Some(polygon_moments(boundary))
}

/// Exact moments of the image of a disc through a pinhole camera: the circle's conic `C` maps
/// to `C' = H^-T C H^-1` with `H = K [r1 r2 t]`; for `C' = [[M, d], [d^T, f]]` the ellipse is
/// `(p - p_c)^T S (p - p_c) <= 1` with `p_c = -M^-1 d`, `S = M / (d^T M^-1 d - f)`, area
/// `pi / sqrt(det S)`, second central moments `area S^-1 / 4` and third ones 0 (central
/// symmetry). `None` when the image is not an ellipse (the disc crosses the vanishing line).
fn ellipse_moments(camera: &Camera, pose: &Pose, c: [f64; 2], r: f64) -> Option<Moments> {
    let rot = pose.rotation.matrix();
    let t = pose.translation.vector;
    let hn = Matrix3::from_columns(&[rot.column(0).into(), rot.column(1).into(), t]);
    let h = camera.intrinsics.matrix() * hn;
    let hinv = h.try_inverse()?;
    let conic = Matrix3::new(
        1.0,
        0.0,
        -c[0],
        0.0,
        1.0,
        -c[1],
        -c[0],
        -c[1],
        c[0] * c[0] + c[1] * c[1] - r * r,
    );
    let ci = hinv.transpose() * conic * hinv;
    let m = Matrix2::new(ci[(0, 0)], ci[(0, 1)], ci[(1, 0)], ci[(1, 1)]);
    let d = Vector2::new(ci[(0, 2)], ci[(1, 2)]);
    let minv = m.try_inverse()?;
    let pc = -(minv * d);
    let scale = d.dot(&(minv * d)) - ci[(2, 2)];
    let s = m / scale;
    if !(s[(0, 0)] > 0.0 && s.determinant() > 0.0) {
        return None;
    }
    let area = std::f64::consts::PI / s.determinant().sqrt();
    let sinv = s.try_inverse()?;
    let (mu20, mu11, mu02) =
        (0.25 * area * sinv[(0, 0)], 0.25 * area * sinv[(0, 1)], 0.25 * area * sinv[(1, 1)]);
    let (uc, vc) = (pc.x, pc.y);
    let mut mo = Moments::default();
    mo.m[0][0] = area;
    mo.m[1][0] = area * uc;
    mo.m[0][1] = area * vc;
    mo.m[2][0] = mu20 + area * uc * uc;
    mo.m[1][1] = mu11 + area * uc * vc;
    mo.m[0][2] = mu02 + area * vc * vc;
    mo.m[3][0] = 3.0 * uc * mu20 + area * uc.powi(3);
    mo.m[2][1] = 2.0 * uc * mu11 + vc * mu20 + area * uc * uc * vc;
    mo.m[1][2] = 2.0 * vc * mu11 + uc * mu02 + area * uc * vc * vc;
    mo.m[0][3] = 3.0 * vc * mu02 + area * vc.powi(3);
    Some(mo)
}
