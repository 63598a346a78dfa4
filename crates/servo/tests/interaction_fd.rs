//! Every interaction matrix against central finite differences of its feature under small
//! camera motions through the SE(3) exponential, at 1000 random poses: relative error (Frobenius)
//! <= 1e-6.
//!
//! A camera twist `xi` held for time `h` moves the camera to `world_from_camera exp(h xi)`, so
//! the object is seen from `exp(h xi)^-1 camera_from_object`; column k of `L` is
//! the five-point central difference of `s(t e_k)` (differences taken with the feature's own
//! error, which wraps angles).

use kinesight_camera::Intrinsics;
use kinesight_servo::ServoError;
use kinesight_servo::feature::model::{Circle3d, Cylinder3d, Line3d, Sphere3d};
use kinesight_servo::feature::{
    DepthFeature, EllipseFeature, Feature, ImageMoments, ImagePoint, LineFeature, MomentFeature,
    MomentKind, PixelPoint, PlaneFeature, Point3dFeature, PolarPoint, RotationKind, SegmentFeature,
    ThetaUFeature, TranslationFeature, TranslationKind, cylinder_limbs, interaction_matrix,
};
use kinesight_spatial::{Pose, Twist, exp_se3, exp_so3};
use nalgebra::{DMatrix, Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const POSES: usize = 1000;
const H: f64 = 1e-4;
const TOL: f64 = 1e-6;

/// A random camera_from_object with the object origin 0.6-2.0 m in front of the camera, tilted by
/// at most `max_tilt` rad.
fn random_pose(rng: &mut ChaCha8Rng, max_tilt: f64) -> Pose {
    let z = rng.random_range(0.6..2.0);
    let t = Vector3::new(rng.random_range(-0.25..0.25) * z, rng.random_range(-0.25..0.25) * z, z);
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let angle = rng.random_range(0.0..max_tilt);
    let r = exp_so3(&(axis.normalize() * angle));
    Pose::from_parts(Translation3::from(t), r)
}

fn fd_check<F: Feature>(
    name: &str,
    pose: &Pose,
    make: &dyn Fn(&Pose) -> Result<F, ServoError>,
) -> Result<f64, ServoError> {
    let f0 = make(pose)?;
    let l = interaction_matrix(&f0);
    let n = f0.dim();
    let mut fd = DMatrix::zeros(n, 6);
    let mut e = vec![0.0; n];
    // five-point stencil: f' = (8 (d(h) - d(-h)) - (d(2h) - d(-2h))) / 12h, with d(t) = s(t) - s(0)
    // taken by the feature's own error (angles wrapped, lines aligned)
    let mut d = |xi: &Twist, t: f64| -> Result<Vec<f64>, ServoError> {
        let mut f = make(&(exp_se3(xi, t).inverse() * pose))?;
        f.align_to(&f0);
        f.error(&f0, &mut e);
        Ok(e.clone())
    };
    for k in 0..6 {
        let mut xi = Twist::zeros();
        xi[k] = 1.0;
        let (p1, m1, p2, m2) = (d(&xi, H)?, d(&xi, -H)?, d(&xi, 2.0 * H)?, d(&xi, -2.0 * H)?);
        for i in 0..n {
            fd[(i, k)] = (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * H);
        }
    }
    let rel = (&fd - &l).norm() / l.norm().max(1e-300);
    assert!(
        rel <= TOL,
        "{name}: relative error {rel:e} at pose {pose}\nanalytic {l}\nfinite differences {fd}"
    );
    Ok(rel)
}

/// Runs `check` at POSES random poses, skipping configurations where the feature is undefined
/// (reported as errors, never NaN), and requires that most poses were usable.
fn run<F: Feature>(
    name: &str,
    seed: u64,
    max_tilt: f64,
    make: &dyn Fn(&Pose) -> Result<F, ServoError>,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut used = 0;
    let mut worst = 0.0f64;
    for _ in 0..POSES {
        let pose = random_pose(&mut rng, max_tilt);
        match fd_check(name, &pose, make) {
            Ok(r) => {
                used += 1;
                worst = worst.max(r);
            }
            Err(_) => continue,
        }
    }
    assert!(used >= POSES * 9 / 10, "{name}: only {used} of {POSES} poses usable");
    eprintln!("{name}: {used} poses, worst relative error {worst:.2e}");
}

#[test]
fn image_points() {
    let p = Vector3::new(0.12, -0.07, 0.05);
    run("image point [6.16]", 1, 0.8, &|c| ImagePoint::from_model(c, &p));
    let k = Intrinsics::new(800.0, 780.0, 320.0, 240.0);
    run("pixel point [6.19]", 2, 0.8, &|c| PixelPoint::from_model(c, &p, k));
    run("depth log(Z/Z*)", 3, 0.8, &|c| DepthFeature::from_model(c, &p, 0.8));
    run("polar point", 4, 0.8, &|c| PolarPoint::from_model(c, &Vector3::new(0.3, -0.2, 0.0)));
}

#[test]
fn three_d_features() {
    let p = Vector3::new(0.1, 0.2, -0.05);
    run("3-D point [6.51]", 5, 1.5, &|c| Point3dFeature::from_model(c, &p));
    let desired = Pose::from_parts(
        Translation3::new(0.05, -0.02, 0.8),
        exp_so3(&Vector3::new(0.1, -0.2, 0.3)),
    );
    for (i, kind) in [
        TranslationKind::DesiredFromCurrent,
        TranslationKind::CurrentFromDesired,
        TranslationKind::ObjectInCamera,
        TranslationKind::CameraInObject,
    ]
    .into_iter()
    .enumerate()
    {
        run(&format!("translation {kind:?}"), 10 + i as u64, 1.5, &|c| {
            TranslationFeature::from_model(kind, c, &desired)
        });
    }
    for (i, kind) in
        [RotationKind::DesiredFromCurrent, RotationKind::CurrentFromDesired].into_iter().enumerate()
    {
        // away from theta = pi, where theta-u is ambiguous
        run(&format!("theta-u {kind:?}"), 20 + i as u64, 2.6, &|c| {
            let f = ThetaUFeature::from_model(kind, c, &desired)?;
            if f.theta_u.norm() > 2.9 {
                return Err(ServoError::Degenerate { feature: "test", reason: "near pi" });
            }
            Ok(f)
        });
    }
    run("plane [6.58]", 30, 1.0, &|c| {
        PlaneFeature::from_model(c, &Vector3::new(0.1, -0.2, 1.0), -0.05)
    });
}

#[test]
fn lines_limbs_segments() {
    let line = Line3d::new(Vector3::new(0.05, -0.1, 0.02), Vector3::new(1.0, 0.3, -0.2)).unwrap();
    run("line [6.31]", 40, 1.0, &|c| LineFeature::from_model(c, &line));
    let cyl = Cylinder3d {
        point: Vector3::new(0.0, 0.0, 0.0),
        direction: Vector3::new(0.0, 1.0, 0.0),
        radius: 0.1,
    };
    run("cylinder limb 1", 41, 1.0, &|c| cylinder_limbs(c, &cyl).map(|l| l[0]));
    run("cylinder limb 2", 42, 1.0, &|c| cylinder_limbs(c, &cyl).map(|l| l[1]));
    let (a, b) = (Vector3::new(-0.1, 0.05, 0.0), Vector3::new(0.12, -0.03, 0.04));
    run("segment", 43, 1.0, &|c| SegmentFeature::from_model(c, &a, &b, false));
    run("segment normalized", 44, 1.0, &|c| SegmentFeature::from_model(c, &a, &b, true));
}

fn pentagon() -> Vec<Vector3<f64>> {
    [(0.1, 0.0), (0.05, 0.09), (-0.07, 0.06), (-0.09, -0.05), (0.03, -0.1)]
        .iter()
        .map(|&(x, y)| Vector3::new(x, y, 0.0))
        .collect()
}

#[test]
fn moments() {
    let poly = pentagon();
    let mut seed = 50;
    for i in 0..=4usize {
        for j in 0..=(4 - i) {
            seed += 1;
            run(&format!("m_{i}{j} [6.36]"), seed, 1.0, &|c| {
                MomentFeature::from_polygon_model(MomentKind::Raw { i, j }, c, &poly)
            });
            if i + j >= 2 {
                run(&format!("mu_{i}{j} [6.38]"), seed + 100, 1.0, &|c| {
                    MomentFeature::from_polygon_model(MomentKind::Centred { i, j }, c, &poly)
                });
            }
        }
    }
    run("area [6.34]", 80, 1.0, &|c| MomentFeature::from_polygon_model(MomentKind::Area, c, &poly));
    run("centroid [6.34]", 81, 1.0, &|c| {
        MomentFeature::from_polygon_model(MomentKind::Centroid, c, &poly)
    });
    run("alpha [6.40]", 82, 1.0, &|c| {
        MomentFeature::from_polygon_model(MomentKind::Orientation, c, &poly)
    });
    let nk = MomentKind::AreaNormalized { area_desired: 0.02, depth_desired: 0.9 };
    run("an", 83, 1.0, &|c| MomentFeature::from_polygon_model(nk, c, &poly));
    let ck = MomentKind::CentroidNormalized { area_desired: 0.02, depth_desired: 0.9 };
    run("xn, yn", 84, 1.0, &|c| MomentFeature::from_polygon_model(ck, c, &poly));
}

#[test]
fn ellipses() {
    let circle = Circle3d {
        center: Vector3::new(0.02, -0.03, 0.0),
        normal: Vector3::new(0.1, 0.2, 1.0),
        radius: 0.1,
    };
    run("circle ellipse", 90, 1.0, &|c| EllipseFeature::from_circle(c, &circle));
    let sphere = Sphere3d { center: Vector3::new(0.03, 0.02, 0.01), radius: 0.1 };
    run("sphere ellipse", 91, 1.0, &|c| EllipseFeature::from_sphere(c, &sphere));
    // the general-position sphere through the [6.34] formulas with the limb plane (digest A.11.1)
    run("sphere area", 92, 1.0, &|c| {
        let e = EllipseFeature::from_sphere(c, &sphere)?;
        MomentFeature::new(MomentKind::Area, e.moments()?, e.plane)
    });
    run("sphere centroid", 93, 1.0, &|c| {
        let e = EllipseFeature::from_sphere(c, &sphere)?;
        MomentFeature::new(MomentKind::Centroid, e.moments()?, e.plane)
    });
}

/// The ellipse moments equal the polygon moments of a fine polygon inscribed in it, and the
/// order-3 fast path equals the general Green formula.
#[test]
fn moment_computations_agree() {
    let (xc, yc, n20, n11, n02) = (0.1, -0.05, 0.004, 0.001, 0.002);
    let e = ImageMoments::from_ellipse(xc, yc, n20, n11, n02).unwrap();
    // boundary: (p - c)^T M (p - c) = 1 with M = (4 N)^-1
    let nm = nalgebra::Matrix2::new(n20, n11, n11, n02) * 4.0;
    let chol = nm.cholesky().unwrap().l();
    let k = 20000;
    let poly: Vec<(f64, f64)> = (0..k)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
            let p = chol * nalgebra::Vector2::new(t.cos(), t.sin());
            (xc + p.x, yc + p.y)
        })
        .collect();
    let m = ImageMoments::from_polygon(&poly, 5).unwrap();
    for i in 0..=5 {
        for j in 0..=(5 - i) {
            let rel = (m.m[i][j] - e.m[i][j]).abs() / e.m[0][0];
            assert!(rel < 1e-6, "m{i}{j}: {} vs {}", m.m[i][j], e.m[i][j]);
        }
    }
    let fast = ImageMoments::from_polygon(&poly[..7], 3).unwrap();
    let mut slow = ImageMoments::from_polygon(&poly[..7], 4).unwrap();
    slow.order = 3;
    for i in 0..=3 {
        for j in 0..=(3 - i) {
            assert!((fast.m[i][j] - slow.m[i][j]).abs() < 1e-15, "m{i}{j}");
        }
    }
    // a unit square [0,1]^2: m_ij = 1 / ((i+1)(j+1)); clockwise order gives the same
    let sq = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)];
    for order in [3, 5] {
        let m = ImageMoments::from_polygon(&sq, order).unwrap();
        for i in 0..=order {
            for j in 0..=(order - i) {
                assert!(
                    (m.m[i][j] - 1.0 / ((i + 1) * (j + 1)) as f64).abs() < 1e-14,
                    "square m{i}{j} order {order}"
                );
            }
        }
    }
}

/// [6.34] with n_ij = 0, A = B = 0, C = 1/Z reduces exactly to [6.16] (digest test 2).
#[test]
fn centroid_of_a_point_is_the_point_matrix() {
    let (x, y, z) = (0.2, -0.1, 1.3);
    let e = EllipseFeature::new(x, y, 1e-100, 0.0, 1e-100, [0.0, 0.0, 1.0 / z]).unwrap();
    let l = interaction_matrix(&e);
    let p = interaction_matrix(&ImagePoint::new(x, y, z).unwrap());
    for r in 0..2 {
        for c in 0..6 {
            assert!((l[(r, c)] - p[(r, c)]).abs() < 1e-15);
        }
    }
}

/// The lines' (rho, theta) ambiguity: a line and its flipped representation give the same error
/// after alignment, and the flipped interaction matrix is (-L_rho, L_theta).
#[test]
fn line_representation_alignment() {
    let l = LineFeature::new(0.2, 0.3, 0.1, -0.2, 1.1).unwrap();
    let mut flipped = LineFeature::new(-0.2, 0.3 + std::f64::consts::PI, 0.1, -0.2, 1.1).unwrap();
    let la = interaction_matrix(&l);
    let lf = interaction_matrix(&flipped);
    for c in 0..6 {
        assert!((la[(0, c)] + lf[(0, c)]).abs() < 1e-14);
        assert!((la[(1, c)] - lf[(1, c)]).abs() < 1e-14);
    }
    let desired = LineFeature::new(0.25, 0.35, 0.0, 0.0, 1.0).unwrap();
    flipped.align_to(&desired);
    let mut e1 = [0.0; 2];
    let mut e2 = [0.0; 2];
    flipped.error(&desired, &mut e1);
    l.error(&desired, &mut e2);
    assert!((e1[0] - e2[0]).abs() < 1e-14 && (e1[1] - e2[1]).abs() < 1e-14, "{e1:?} {e2:?}");
}
