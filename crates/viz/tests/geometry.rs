//! The conversions at the rerun boundary against the project's own models: the pinhole matrix
//! projects as `Camera::project` does (half a pixel apart), quaternions rotate as the poses do,
//! back-projection onto a plane inverts projection through a distorted camera.

use kinesight_camera::{Camera, Distortion, Intrinsics, RadialTangential};
use kinesight_spatial::{Pose, exp_se3};
use kinesight_viz::geometry::{
    backproject_to_plane, from_rerun_pixel, pinhole_matrix, to_rerun_pixel, transform_parts,
};
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3, Vector6};

fn camera(distortion: Distortion) -> Camera {
    Camera::new(Intrinsics::new(600.0, 610.0, 321.3, 238.7), distortion, 640, 480).unwrap()
}

/// A deterministic pseudo-random sequence in [-1, 1) (no RNG crate needed).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn the_pinhole_matrix_projects_like_the_camera_half_a_pixel_over() {
    let cam = camera(Distortion::None);
    let k = pinhole_matrix(&cam.intrinsics);
    let mut seed = 1;
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let p = Point3::new(
            0.3 * lcg(&mut seed),
            0.3 * lcg(&mut seed),
            0.5 + 0.5 * lcg(&mut seed).abs(),
        );
        let (u, v) = cam.project(&p).unwrap();
        // rerun: column-major K times the point, divided by depth
        let x = [p.x as f32, p.y as f32, p.z as f32];
        let img: Vec<f32> = (0..3).map(|r| (0..3).map(|c| k[c][r] * x[c]).sum::<f32>()).collect();
        let (ur, vr) = from_rerun_pixel([img[0] / img[2], img[1] / img[2]]);
        worst = worst.max((ur - u).abs()).max((vr - v).abs());
    }
    // f32 arithmetic on ~600 px coordinates: a few 1e-4 px
    assert!(worst < 2e-3, "largest difference {worst} px");
    assert_eq!(to_rerun_pixel(0.0, 0.0), [0.5, 0.5], "pixel centres at integers -> rerun's +0.5");
}

#[test]
fn quaternions_rotate_points_as_the_poses_do() {
    let mut seed = 7;
    for i in 0..200 {
        let xi = Vector6::from_fn(|_, _| 2.0 * lcg(&mut seed));
        // include rotations near pi and past it, where q and -q swap
        let pose: Pose = exp_se3(&xi, if i % 2 == 0 { 1.0 } else { 1.6 });
        let (t, q) = transform_parts(&pose);
        assert!(q[3] >= 0.0, "w >= 0 picks one of q, -q");
        let uq = UnitQuaternion::from_quaternion(Quaternion::new(
            f64::from(q[3]),
            f64::from(q[0]),
            f64::from(q[1]),
            f64::from(q[2]),
        ));
        let p = Point3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
        let expected = pose * p;
        let got = uq * p + Vector3::new(f64::from(t[0]), f64::from(t[1]), f64::from(t[2]));
        assert!((got - expected).norm() < 1e-5, "{got} vs {expected}");
    }
}

#[test]
fn backprojection_onto_the_plane_inverts_projection_through_distortion() {
    let cam = camera(Distortion::RadialTangential(RadialTangential::new(
        -0.28, 0.09, 0.0012, -0.0007, -0.01,
    )));
    let mut seed = 3;
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let xi = Vector6::new(
            0.05 * lcg(&mut seed),
            0.05 * lcg(&mut seed),
            0.4 + 0.1 * lcg(&mut seed),
            std::f64::consts::PI + 0.3 * lcg(&mut seed),
            0.3 * lcg(&mut seed),
            0.3 * lcg(&mut seed),
        );
        let camera_from_plane =
            Pose::from_parts(xi.fixed_rows::<3>(0).into_owned().into(), exp_se3(&xi, 1.0).rotation);
        for _ in 0..4 {
            let p = Point3::new(0.05 * lcg(&mut seed), 0.05 * lcg(&mut seed), 0.0);
            let (u, v) = cam.project(&(camera_from_plane * p)).unwrap();
            let back = backproject_to_plane(&cam, u, v, &camera_from_plane).unwrap();
            worst = worst.max((back - p).norm());
        }
    }
    assert!(worst < 1e-9, "largest error {worst} m");
}

#[test]
fn backprojection_refuses_rays_that_miss_the_plane() {
    let cam = camera(Distortion::None);
    // the plane z = 0 of a frame whose z axis is the camera's x axis, through the camera centre:
    // the ray through the principal point lies in it
    let edge_on = Pose::from_parts(
        Vector3::zeros().into(),
        kinesight_spatial::Rotation::from_axis_angle(
            &Vector3::y_axis(),
            std::f64::consts::FRAC_PI_2,
        ),
    );
    assert!(backproject_to_plane(&cam, 321.3, 238.7, &edge_on).is_none());
    // a plane behind the camera
    let behind = Pose::from_parts(Vector3::new(0.0, 0.0, -1.0).into(), Default::default());
    assert!(backproject_to_plane(&cam, 300.0, 200.0, &behind).is_none());
    // in front: the principal ray meets z = 1 at (0, 0, 1)
    let front = Pose::from_parts(Vector3::new(0.0, 0.0, 1.0).into(), Default::default());
    let p = backproject_to_plane(&cam, 321.3, 238.7, &front).unwrap();
    assert!(p.coords.norm() < 1e-12, "{p}");
}
