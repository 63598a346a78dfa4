//! The hot paths allocate nothing: project (with and without the Jacobian), unproject, ray and
//! undistort_points into a vector with enough capacity, for every distortion model. A counting
//! global allocator, per thread, checks it.

use kinesight_camera::{Camera, Distortion, Fisheye, Intrinsics, RadialTangential};
use kinesight_testkit::allocations;
use nalgebra::Point3;

#[test]
fn the_counter_counts() {
    let (n, v) = allocations(|| vec![1.0f64; 10]);
    assert_eq!(n, 1);
    drop(v);
}

#[test]
fn projection_and_unprojection_do_not_allocate() {
    let k = Intrinsics::new(535.9, 535.9, 342.3, 235.6);
    let models = [
        Distortion::None,
        Distortion::RadialTangential(RadialTangential::new(
            -0.266, -0.0386, 1.8e-3, -2.8e-4, 0.238,
        )),
        Distortion::RadialTangential(RadialTangential::rational(
            0.1, -0.05, 1e-3, -5e-4, 0.01, 0.4, -0.02, 0.005,
        )),
        Distortion::Fisheye(Fisheye::new(-0.0022, 0.0367, -0.0347, 0.0055)),
    ];
    let pixels: Vec<(f64, f64)> = (0..50).map(|i| (i as f64 * 12.0, i as f64 * 9.0)).collect();
    let mut out = Vec::with_capacity(pixels.len());
    for d in models {
        let camera = Camera::new(k, d, 640, 480).unwrap();
        let (n, _) = allocations(|| {
            let mut sum = 0.0;
            for &(u, v) in &pixels {
                let (x, y) = camera.unproject(u, v).unwrap();
                let p = Point3::new(2.0 * x, 2.0 * y, 2.0);
                let (pu, _) = camera.project(&p).unwrap();
                let ((_, pv), j) = camera.project_with_jacobian(&p).unwrap();
                let ray = camera.ray(u, v).unwrap();
                let (uu, _) = camera.undistort_pixel(u, v).unwrap();
                let _ = camera.project(&Point3::new(0.0, 0.0, -1.0)).unwrap_err();
                sum += pu + pv + j[(0, 0)] + ray.x + uu;
            }
            camera.undistort_points(&pixels, &mut out);
            sum
        });
        assert_eq!(n, 0, "{d:?}");
        assert!(out.iter().all(Result::is_ok));
    }
}
