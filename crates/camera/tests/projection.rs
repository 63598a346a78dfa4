//! Projection, Jacobians and unprojection, with oracles: central finite differences, round trips
//! `project(unproject(p)) = p` over whole images, an independent transcription of OpenCV's
//! documented formulas, analytic fold radii, and the error cases.

use kinesight_camera::{
    Camera, Distortion, Fisheye, Intrinsics, ProjectionError, RadialTangential, UndistortOptions,
    file,
};
use nalgebra::{Matrix2, Matrix2x3, Point3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn shipped(name: &str) -> Camera {
    file::load(name).unwrap_or_else(|e| panic!("{e}")).camera
}

fn rational() -> Camera {
    Camera {
        intrinsics: Intrinsics::new(520.0, 522.0, 318.5, 241.5),
        distortion: Distortion::RadialTangential(RadialTangential::rational(
            0.1, -0.05, 0.001, -0.0005, 0.01, 0.4, -0.02, 0.005,
        )),
        width: 640,
        height: 480,
    }
}

/// A RealSense T265-like fisheye (848x800, about 160 degrees across the diagonal).
fn fisheye() -> Camera {
    Camera {
        intrinsics: Intrinsics::new(285.0, 285.5, 424.0, 400.0),
        distortion: Distortion::Fisheye(Fisheye::new(-0.0022, 0.0367, -0.0347, 0.0055)),
        width: 848,
        height: 800,
    }
}

/// Every model, realistic coefficients.
fn cameras() -> Vec<(&'static str, Camera)> {
    let samples = shipped("opencv-samples-left");
    vec![
        ("pinhole", Camera { distortion: Distortion::None, ..samples }),
        ("opencv-samples-left", samples),
        ("euroc-mh01-cam0", shipped("euroc-mh01-cam0")),
        ("visp-circles", shipped("visp-circles")),
        ("rational", rational()),
        ("fisheye", fisheye()),
    ]
}

/// The distorted normalized radius beyond which pixels have no ray under the model: a fisheye's
/// image circle (85 degrees off axis here; the T265-like camera's image corners lie beyond 90
/// degrees) and the fold of a radial model (ViSP's one-term camera; tangential terms ignored,
/// they are small where it matters); infinite when there is none.
fn view_radius(camera: &Camera) -> f64 {
    match camera.distortion {
        Distortion::None => f64::INFINITY,
        Distortion::Fisheye(f) => {
            let t = 85f64.to_radians();
            t * (1.0 + f.k1 * t.powi(2) + f.k2 * t.powi(4) + f.k3 * t.powi(6) + f.k4 * t.powi(8))
        }
        Distortion::RadialTangential(rt) => {
            let r = rt.monotonic_radius(3.0);
            if r == 3.0 {
                return f64::INFINITY;
            }
            let radial = RadialTangential { p1: 0.0, p2: 0.0, ..rt };
            radial.distort(0.999 * r, 0.0).0
        }
    }
}

/// Whether a pixel has a ray under the model (see [`view_radius`]).
fn in_view(camera: &Camera, radius: f64, u: f64, v: f64) -> bool {
    let (xd, yd) = camera.intrinsics.normalized_from_pixel(u, v);
    xd.hypot(yd) < radius
}

/// A random point in front of the camera whose pixel lies in view on the image.
fn random_point(camera: &Camera, rng: &mut ChaCha8Rng) -> Point3<f64> {
    let (w, h) = (camera.width as f64, camera.height as f64);
    let radius = view_radius(camera);
    let (u, v) = loop {
        let (u, v) = (rng.random_range(-0.5..w - 0.5), rng.random_range(-0.5..h - 0.5));
        if in_view(camera, radius, u, v) {
            break (u, v);
        }
    };
    let (x, y) = camera.unproject(u, v).expect("inside the valid field of view");
    let z = rng.random_range(0.3..8.0);
    Point3::new(x * z, y * z, z)
}

fn max_abs<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

#[test]
fn jacobian_wrt_point_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (name, camera) in cameras() {
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let p = random_point(&camera, &mut rng);
            let ((u, v), j) = camera.project_with_jacobian(&p).unwrap();
            assert_eq!((u, v), camera.project(&p).unwrap());
            let mut fd = Matrix2x3::zeros();
            for k in 0..3 {
                let h = 1e-6 * p.z;
                let (mut a, mut b) = (p, p);
                a[k] += h;
                b[k] -= h;
                let (ua, va) = camera.project(&a).unwrap();
                let (ub, vb) = camera.project(&b).unwrap();
                fd[(0, k)] = (ua - ub) / (2.0 * h);
                fd[(1, k)] = (va - vb) / (2.0 * h);
            }
            let rel = max_abs(&(j - fd)) / max_abs(&j);
            worst = worst.max(rel);
        }
        eprintln!("{name}: worst relative Jacobian error {worst:.1e}");
        assert!(worst < 1e-7, "{name}: relative Jacobian error {worst:e}");
    }
}

#[test]
fn jacobian_wrt_normalized_coordinates_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (name, camera) in cameras() {
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let p = random_point(&camera, &mut rng);
            let (x, y) = (p.x / p.z, p.y / p.z);
            let (_, j) = camera.project_normalized_with_jacobian(x, y).unwrap();
            let (_, dj) = camera.distortion.distort_with_jacobian(x, y);
            let h = 1e-6;
            let mut fd = Matrix2::zeros();
            let mut fd_distortion = Matrix2::zeros();
            for k in 0..2 {
                let (dx, dy) = if k == 0 { (h, 0.0) } else { (0.0, h) };
                let (ua, va) = camera.project_normalized(x + dx, y + dy).unwrap();
                let (ub, vb) = camera.project_normalized(x - dx, y - dy).unwrap();
                fd[(0, k)] = (ua - ub) / (2.0 * h);
                fd[(1, k)] = (va - vb) / (2.0 * h);
                let (xa, ya) = camera.distortion.distort(x + dx, y + dy);
                let (xb, yb) = camera.distortion.distort(x - dx, y - dy);
                fd_distortion[(0, k)] = (xa - xb) / (2.0 * h);
                fd_distortion[(1, k)] = (ya - yb) / (2.0 * h);
            }
            worst = worst.max(max_abs(&(j - fd)) / max_abs(&j));
            worst = worst.max(max_abs(&(dj - fd_distortion)) / max_abs(&dj));
        }
        eprintln!("{name}: worst relative Jacobian error {worst:.1e}");
        assert!(worst < 1e-7, "{name}: relative Jacobian error {worst:e}");
    }
}

#[test]
fn fisheye_jacobian_is_exact_near_the_optical_axis() {
    // Near r = 0 the Jacobian tends to the identity scaled by nothing: theta_d / r -> 1.
    let f = fisheye().distortion;
    let ((xd, yd), j) = f.distort_with_jacobian(0.0, 0.0);
    assert_eq!((xd, yd), (0.0, 0.0));
    assert_eq!(j, Matrix2::identity());
    let (_, j) = f.distort_with_jacobian(1e-9, -2e-9);
    assert!((j - Matrix2::identity()).abs().max() < 1e-15, "{j}");
}

#[test]
fn pinhole_jacobian_is_the_books() {
    // Without distortion, d(u,v)/d(X,Y,Z) = diag(fx, fy) [[1/Z, 0, -X/Z^2], [0, 1/Z, -Y/Z^2]]
    // ([6.13] scaled as in [6.19]).
    let k = Intrinsics::new(600.0, 590.0, 320.0, 240.0);
    let camera = Camera::pinhole(k, 640, 480).unwrap();
    let p = Point3::new(0.3, -0.2, 1.7);
    let ((u, v), j) = camera.project_with_jacobian(&p).unwrap();
    assert_eq!((u, v), k.pixel_from_normalized(p.x / p.z, p.y / p.z));
    let z = p.z;
    let book = k.pixel_jacobian()
        * Matrix2x3::new(1.0 / z, 0.0, -p.x / (z * z), 0.0, 1.0 / z, -p.y / (z * z));
    assert!((j - book).abs().max() < 1e-12, "{j} vs {book}");
    let (_, jn) = camera.project_normalized_with_jacobian(0.1, 0.2).unwrap();
    assert_eq!(jn, Matrix2::new(600.0, 0.0, 0.0, 590.0));
}

/// The grid of pixels every `step` px over the image (in view), its last row and column included.
fn image_grid(camera: &Camera, step: f64) -> Vec<(f64, f64)> {
    let (w, h) = (camera.width as f64 - 1.0, camera.height as f64 - 1.0);
    let mut pixels = Vec::new();
    let mut u = 0.0f64;
    loop {
        let mut v = 0.0f64;
        loop {
            pixels.push((u.min(w), v.min(h)));
            if v >= h {
                break;
            }
            v += step;
        }
        if u >= w {
            break;
        }
        u += step;
    }
    let radius = view_radius(camera);
    pixels.retain(|&(u, v)| in_view(camera, radius, u, v));
    pixels
}

#[test]
fn project_of_unproject_is_the_identity_over_the_image() {
    let mut all: Vec<(String, Camera)> =
        cameras().into_iter().map(|(n, c)| (n.to_owned(), c)).collect();
    all.extend(file::shipped_names().map(|n| (n.to_owned(), shipped(n))));
    for (name, camera) in all {
        let mut worst = 0.0f64;
        for (u, v) in image_grid(&camera, 4.0) {
            let (x, y) =
                camera.unproject(u, v).unwrap_or_else(|e| panic!("{name} ({u}, {v}): {e}"));
            let (pu, pv) = camera.project_normalized(x, y).unwrap();
            worst = worst.max((pu - u).abs().max((pv - v).abs()));
            // The ray is (x, y, 1) normalized; projecting a point on it gives the pixel back.
            let ray = camera.ray(u, v).unwrap();
            let (ru, rv) = camera.project(&Point3::from(ray.into_inner() * 3.0)).unwrap();
            worst = worst.max((ru - u).abs().max((rv - v).abs()));
        }
        eprintln!("{name}: worst round trip error {worst:.1e} px");
        assert!(worst < 1e-9, "{name}: round trip error {worst:e} px");
    }
}

#[test]
fn unproject_of_project_recovers_the_direction() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for (name, camera) in cameras() {
        for _ in 0..300 {
            let z = rng.random_range(0.5..4.0);
            // Normalized coordinates well inside the field of view of each model.
            let (x, y) = (rng.random_range(-0.5..0.5), rng.random_range(-0.4..0.4));
            let (u, v) = camera.project(&Point3::new(x * z, y * z, z)).unwrap();
            let (ux, uy) = camera.unproject(u, v).unwrap();
            assert!(
                (ux - x).abs() < 1e-12 && (uy - y).abs() < 1e-12,
                "{name}: ({x}, {y}) -> ({ux}, {uy})"
            );
        }
    }
}

#[test]
fn undistortion_converges_to_its_tolerance() {
    // The residual left by the default options, over the image, in normalized coordinates.
    for (name, camera) in cameras() {
        let mut worst = 0.0f64;
        for (u, v) in image_grid(&camera, 8.0) {
            let (xd, yd) = camera.intrinsics.normalized_from_pixel(u, v);
            let (x, y) = camera.distortion.undistort(xd, yd).unwrap();
            let (rx, ry) = camera.distortion.distort(x, y);
            worst = worst.max((rx - xd).abs().max((ry - yd).abs()));
        }
        eprintln!("{name}: worst undistortion residual {worst:.1e}");
        assert!(worst <= 1e-12, "{name}: residual {worst:e}");
    }
    // One iteration is not enough for the strongly distorted corner of the OpenCV camera.
    let camera = shipped("opencv-samples-left");
    let one = UndistortOptions { tolerance: 1e-12, max_iterations: 1 };
    match camera.unproject_with(0.0, 0.0, &one) {
        Err(ProjectionError::NotConverged { iterations: 1, residual }) => assert!(residual > 1e-12),
        other => panic!("{other:?}"),
    }
}

/// OpenCV's documented pinhole model (calib3d, "Detailed Description"), transcribed as written
/// there, term by term, independently of the crate's Horner form:
/// x'' = x' (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) + 2 p1 x' y' + p2 (r^2 + 2 x'^2)
/// y'' = y' (...) / (...) + p1 (r^2 + 2 y'^2) + 2 p2 x' y',  u = fx x'' + cx,  v = fy y'' + cy.
fn opencv_documented_pinhole(k: &Intrinsics, d: &[f64; 8], p: &Point3<f64>) -> (f64, f64) {
    let [k1, k2, p1, p2, k3, k4, k5, k6] = *d;
    let xp = p.x / p.z;
    let yp = p.y / p.z;
    let r2 = xp.powi(2) + yp.powi(2);
    let r4 = r2.powi(2);
    let r6 = r2.powi(3);
    let radial = (1.0 + k1 * r2 + k2 * r4 + k3 * r6) / (1.0 + k4 * r2 + k5 * r4 + k6 * r6);
    let xpp = xp * radial + 2.0 * p1 * xp * yp + p2 * (r2 + 2.0 * xp.powi(2));
    let ypp = yp * radial + p1 * (r2 + 2.0 * yp.powi(2)) + 2.0 * p2 * xp * yp;
    (k.fx * xpp + k.cx, k.fy * ypp + k.cy)
}

/// OpenCV's documented fisheye model (cv::fisheye "Detailed Description"):
/// a = x/z, b = y/z, r^2 = a^2 + b^2, theta = atan(r),
/// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
/// x' = (theta_d / r) a, y' = (theta_d / r) b, u = fx x' + cx, v = fy y' + cy (alpha = 0).
fn opencv_documented_fisheye(k: &Intrinsics, d: &[f64; 4], p: &Point3<f64>) -> (f64, f64) {
    let [k1, k2, k3, k4] = *d;
    let a = p.x / p.z;
    let b = p.y / p.z;
    let r = (a * a + b * b).sqrt();
    let theta = r.atan();
    let theta_d = theta
        * (1.0 + k1 * theta.powi(2) + k2 * theta.powi(4) + k3 * theta.powi(6) + k4 * theta.powi(8));
    let xp = (theta_d / r) * a;
    let yp = (theta_d / r) * b;
    (k.fx * xp + k.cx, k.fy * yp + k.cy)
}

#[test]
fn projection_follows_opencvs_documented_formulas() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for (name, camera) in cameras() {
        let mut worst = 0.0f64;
        for _ in 0..500 {
            let p = random_point(&camera, &mut rng);
            let (u, v) = camera.project(&p).unwrap();
            let (ru, rv) = match camera.distortion {
                Distortion::None => opencv_documented_pinhole(&camera.intrinsics, &[0.0; 8], &p),
                Distortion::RadialTangential(rt) => {
                    opencv_documented_pinhole(&camera.intrinsics, &rt.coefficients(), &p)
                }
                Distortion::Fisheye(f) => {
                    opencv_documented_fisheye(&camera.intrinsics, &f.coefficients(), &p)
                }
            };
            worst = worst.max((u - ru).abs().max((v - rv).abs()));
        }
        assert!(worst < 1e-9, "{name}: {worst:e} px from the documented formula");
    }
}

#[test]
fn a_few_projections_by_hand() {
    // A point on the optical axis lands on the principal point whatever the distortion.
    for (name, camera) in cameras() {
        let (u, v) = camera.project(&Point3::new(0.0, 0.0, 2.0)).unwrap();
        assert_eq!((u, v), (camera.intrinsics.cx, camera.intrinsics.cy), "{name}");
    }
    // k1 only, on the x axis: x_d = x (1 + k1 x^2); x = 0.5, k1 = -0.2 -> 0.5 * 0.95 = 0.475.
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0);
    let camera = Camera::new(
        k,
        Distortion::RadialTangential(RadialTangential::new(-0.2, 0.0, 0.0, 0.0, 0.0)),
        640,
        480,
    )
    .unwrap();
    let (u, v) = camera.project(&Point3::new(1.0, 0.0, 2.0)).unwrap();
    assert!((u - (320.0 + 500.0 * 0.475)).abs() < 1e-12 && v == 240.0, "({u}, {v})");
    // p2 only at (x, y) = (0.5, 0): x_d = x + p2 (r^2 + 2 x^2) = 0.5 + 0.01 * 0.75, y_d = 0.
    let camera = Camera {
        distortion: Distortion::RadialTangential(RadialTangential::new(0.0, 0.0, 0.0, 0.01, 0.0)),
        ..camera
    };
    let (u, v) = camera.project_normalized(0.5, 0.0).unwrap();
    assert!((u - (320.0 + 500.0 * 0.5075)).abs() < 1e-12 && v == 240.0, "({u}, {v})");
    // Equidistant fisheye without coefficients: r_d = atan(r); at 45 degrees r = 1, r_d = pi/4.
    let camera = Camera { distortion: Distortion::Fisheye(Fisheye::default()), ..camera };
    let (u, v) = camera.project(&Point3::new(1.0, 0.0, 1.0)).unwrap();
    assert!((u - (320.0 + 500.0 * std::f64::consts::FRAC_PI_4)).abs() < 1e-12 && v == 240.0);
}

#[test]
fn fold_radius_of_a_k1_model_is_analytic() {
    // r_d = r (1 + k1 r^2) is increasing while 1 + 3 k1 r^2 > 0: up to r = 1/sqrt(-3 k1).
    let k1 = -0.3;
    let rt = RadialTangential::new(k1, 0.0, 0.0, 0.0, 0.0);
    let r_star = 1.0 / (-3.0 * k1).sqrt();
    assert!((rt.monotonic_radius(5.0) - r_star).abs() < 1e-12);
    let camera = Camera::new(
        Intrinsics::new(500.0, 500.0, 320.0, 240.0),
        Distortion::RadialTangential(rt),
        640,
        480,
    )
    .unwrap();
    // Inside the fold: fine; beyond: the model folds over and projection refuses.
    assert!(camera.project_normalized(0.99 * r_star, 0.0).is_ok());
    assert_eq!(
        camera.project_normalized(1.01 * r_star, 0.0),
        Err(ProjectionError::OutsideValidRegion)
    );
    // Pixels beyond the largest distorted radius r* (1 + k1 r*^2) have no preimage.
    let rd_max = r_star * (1.0 + k1 * r_star * r_star);
    let far = 320.0 + 500.0 * 1.05 * rd_max;
    assert!(camera.unproject(far, 240.0).is_err());
    assert!(camera.unproject(320.0 + 500.0 * 0.95 * rd_max, 240.0).is_ok());
    // The shipped cameras do not fold within twice their image's field.
    for name in ["opencv-samples-left", "euroc-mh01-cam0"] {
        let Distortion::RadialTangential(rt) = shipped(name).distortion else { panic!() };
        assert_eq!(rt.monotonic_radius(2.0), 2.0, "{name}");
    }
}

#[test]
fn visps_one_term_camera_folds_before_the_image_corners() {
    // ViSP's calibration of OpenCV's left*.jpg, kud = k1 = -0.2673 alone: r (1 + k1 r^2) peaks
    // at r* = 1/sqrt(-3 k1) = 1.117, distorted radius 0.745; the top-left pixel sits at
    // distorted radius 0.776, so no ray maps there under this model (ViSP converts pixels with
    // its separate kdu model instead).
    let camera = shipped("opencv-samples-left-visp");
    let Distortion::RadialTangential(rt) = camera.distortion else { panic!() };
    let r_star = 1.0 / (-3.0 * rt.k1).sqrt();
    assert!((rt.monotonic_radius(3.0) - r_star).abs() < 1e-12);
    let (xd, yd) = camera.intrinsics.normalized_from_pixel(0.0, 0.0);
    assert!(xd.hypot(yd) > r_star * (1.0 + rt.k1 * r_star * r_star));
    assert!(camera.unproject(0.0, 0.0).is_err());
    let grid = image_grid(&camera, 1.0);
    let total = camera.width as usize * camera.height as usize;
    let lost = total - grid.len();
    assert!(lost > 0 && lost < total / 50, "{lost} of {total} pixels beyond the fold");
    // OpenCV's calibration of the same images (k1-k3) has no fold at all.
    assert!(camera_has_no_fold(&shipped("opencv-samples-left")));
}

fn camera_has_no_fold(camera: &Camera) -> bool {
    let Distortion::RadialTangential(rt) = camera.distortion else { return true };
    rt.monotonic_radius(3.0) == 3.0
}

#[test]
fn fisheye_beyond_ninety_degrees_is_refused() {
    let camera = fisheye();
    let f = camera.intrinsics.fx;
    // theta_d(pi/2) for this model: a pixel farther than that from the centre has no ray in front.
    let Distortion::Fisheye(fe) = camera.distortion else { panic!() };
    let t = std::f64::consts::FRAC_PI_2;
    let td =
        t * (1.0 + fe.k1 * t.powi(2) + fe.k2 * t.powi(4) + fe.k3 * t.powi(6) + fe.k4 * t.powi(8));
    let inside = camera.unproject(424.0 + 0.99 * td * f, 400.0);
    assert!(inside.is_ok(), "{inside:?}");
    let beyond = camera.unproject(424.0 + 1.01 * td * f, 400.0);
    assert!(beyond.is_err(), "{beyond:?}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    for (name, camera) in cameras() {
        assert_eq!(
            camera.project(&Point3::new(0.1, 0.1, -1.0)),
            Err(ProjectionError::BehindCamera { z: -1.0 }),
            "{name}"
        );
        assert_eq!(
            camera.project(&Point3::new(0.1, 0.1, 0.0)),
            Err(ProjectionError::BehindCamera { z: 0.0 })
        );
        assert_eq!(
            camera.project(&Point3::new(f64::NAN, 0.1, 1.0)),
            Err(ProjectionError::NotFinite)
        );
        assert_eq!(camera.project_normalized(f64::INFINITY, 0.0), Err(ProjectionError::NotFinite));
        assert_eq!(camera.unproject(f64::NAN, 3.0), Err(ProjectionError::NotFinite));
        assert!(camera.project_with_jacobian(&Point3::new(0.0, 0.0, -2.0)).is_err());
        assert!(camera.ray(f64::NAN, 0.0).is_err());
    }
    // A rational model whose denominator vanishes: 1 + k4 r^2 = 0 at r = 1.
    let camera = Camera {
        distortion: Distortion::RadialTangential(RadialTangential::rational(
            0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0,
        )),
        ..rational()
    };
    assert!(camera.project_normalized(1.0, 0.0).is_err());
    assert!(camera.project_normalized(0.3, 0.0).is_ok());
}

#[test]
fn validation_names_the_parameter() {
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0);
    let err = |c: Result<Camera, kinesight_camera::CameraError>| c.unwrap_err().to_string();
    assert!(err(Camera::pinhole(Intrinsics { fx: -1.0, ..k }, 640, 480)).contains("`fx`"));
    assert!(err(Camera::pinhole(Intrinsics { fy: f64::NAN, ..k }, 640, 480)).contains("`fy`"));
    assert!(err(Camera::pinhole(Intrinsics { cx: f64::INFINITY, ..k }, 640, 480)).contains("`cx`"));
    assert!(err(Camera::pinhole(k, 0, 480)).contains("`width`"));
    assert!(err(Camera::pinhole(k, 640, 0)).contains("`height`"));
    let nan_k3 = Distortion::RadialTangential(RadialTangential::new(0.1, 0.0, 0.0, 0.0, f64::NAN));
    assert!(err(Camera::new(k, nan_k3, 640, 480)).contains("`k3`"));
    let nan_k4 = Distortion::Fisheye(Fisheye::new(0.0, 0.0, 0.0, f64::NAN));
    assert!(err(Camera::new(k, nan_k4, 640, 480)).contains("`k4`"));
    let mut m = k.matrix();
    m[(0, 1)] = 0.5;
    assert!(Intrinsics::from_matrix(&m).unwrap_err().to_string().contains("skew"));
    assert_eq!(Intrinsics::from_matrix(&k.matrix()).unwrap(), k);
}

#[test]
fn pixel_normalized_conversions_are_inverse() {
    // [6.17] and [6.18].
    let k = Intrinsics::new(615.1674805, 615.1675415, 312.1889954, 243.4373779);
    let (x, y) = k.normalized_from_pixel(100.0, 400.0);
    assert!((x - (100.0 - k.cx) / k.fx).abs() < 1e-15 && (y - (400.0 - k.cy) / k.fy).abs() < 1e-15);
    let (u, v) = k.pixel_from_normalized(x, y);
    assert!((u - 100.0).abs() < 1e-12 && (v - 400.0).abs() < 1e-12);
}

#[test]
fn undistort_points_is_unproject_then_the_ideal_camera() {
    let camera = shipped("opencv-samples-left");
    let pixels: Vec<(f64, f64)> = image_grid(&camera, 40.0);
    let mut out = Vec::new();
    camera.undistort_points(&pixels, &mut out);
    assert_eq!(out.len(), pixels.len());
    for (&(u, v), r) in pixels.iter().zip(&out) {
        let (x, y) = camera.unproject(u, v).unwrap();
        assert_eq!(*r, Ok(camera.intrinsics.pixel_from_normalized(x, y)));
        assert_eq!(*r, camera.undistort_pixel(u, v));
    }
    // Barrel distortion: undistorted corners move outwards.
    let (u, v) = camera.undistort_pixel(0.0, 0.0).unwrap();
    assert!(u < 0.0 && v < 0.0, "({u}, {v})");
    let mut normalized = Vec::new();
    camera.unproject_points(&[(0.0, 0.0), (f64::NAN, 1.0)], &mut normalized);
    assert!(normalized[0].is_ok() && normalized[1] == Err(ProjectionError::NotFinite));
    assert!(
        camera.contains(0.0, 0.0) && camera.contains(-0.5, 479.4) && !camera.contains(639.5, 0.0)
    );
}
