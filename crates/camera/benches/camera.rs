//! Camera model hot paths, one point per call: projection with the 2x3 Jacobian and
//! unprojection (iterative undistortion to 1e-12), for the shipped OpenCV sample camera
//! (radial-tangential, k1-k3), the EuRoC camera (k1, k2, p1, p2), a rational model and a
//! fisheye model. Points cycle through a fixed set spread over the image.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::{Camera, Distortion, Fisheye, Intrinsics, RadialTangential, file};
use nalgebra::Point3;

fn cameras() -> Vec<(&'static str, Camera)> {
    let samples = file::load("opencv-samples-left").expect("shipped camera").camera;
    let euroc = file::load("euroc-mh01-cam0").expect("shipped camera").camera;
    let rational = Camera {
        distortion: Distortion::RadialTangential(RadialTangential::rational(
            0.1, -0.05, 0.001, -0.0005, 0.01, 0.4, -0.02, 0.005,
        )),
        ..samples
    };
    let fisheye = Camera {
        intrinsics: Intrinsics::new(285.0, 285.5, 424.0, 400.0),
        distortion: Distortion::Fisheye(Fisheye::new(-0.0022, 0.0367, -0.0347, 0.0055)),
        width: 848,
        height: 800,
    };
    let pinhole = Camera { distortion: Distortion::None, ..samples };
    vec![
        ("pinhole", pinhole),
        ("opencv-samples-left", samples),
        ("euroc-mh01-cam0", euroc),
        ("rational", rational),
        ("fisheye", fisheye),
    ]
}

/// Pixels on a 16x12 grid over the image, and the 3-D points (depth 2 m) that project there
/// (the fisheye's corners, beyond 90 degrees, have no ray and are left out).
fn workload(camera: &Camera) -> (Vec<(f64, f64)>, Vec<Point3<f64>>) {
    let mut pixels = Vec::new();
    let mut points = Vec::new();
    for i in 0..16 {
        for j in 0..12 {
            let u = (i as f64 + 0.5) / 16.0 * (camera.width as f64 - 1.0);
            let v = (j as f64 + 0.5) / 12.0 * (camera.height as f64 - 1.0);
            if let Ok((x, y)) = camera.unproject(u, v) {
                pixels.push((u, v));
                points.push(Point3::new(2.0 * x, 2.0 * y, 2.0));
            }
        }
    }
    (pixels, points)
}

fn bench(c: &mut Criterion) {
    for (name, camera) in cameras() {
        let (pixels, points) = workload(&camera);
        let mut group = c.benchmark_group(name);
        let mut k = 0;
        group.bench_function("project", |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                black_box(camera.project(black_box(&points[k])))
            })
        });
        group.bench_function("project_with_jacobian", |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                black_box(camera.project_with_jacobian(black_box(&points[k])))
            })
        });
        group.bench_function("unproject", |b| {
            b.iter(|| {
                k = (k + 1) % pixels.len();
                let (u, v) = pixels[k];
                black_box(camera.unproject(black_box(u), black_box(v)))
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
