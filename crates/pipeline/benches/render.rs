//! The synthetic camera: one 640x480 frame (background fill, rasterisation with exact area
//! coverage) with one 36h11 tag about 200 px across and tilted 30 degrees, through the pinhole
//! camera and through the distorted opencv-samples-left camera; the same with Gaussian noise
//! and blur; a chessboard frame; and the ground truth alone.

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_camera::{Camera, Distortion};
use kinesight_sim::render::{RenderSettings, Renderer, Scene, Target, ground_truth};
use kinesight_spatial::{Pose, Rotation};
use kinesight_vision::TagFamily;
use kinesight_vision::apriltag::family_layout;
use nalgebra::{Translation3, Unit, Vector3};

fn facing(t: Vector3<f64>, roll: f64, tilt: f64) -> Pose {
    let face = Rotation::from_axis_angle(&Vector3::x_axis(), PI);
    let roll = Rotation::from_axis_angle(&Vector3::z_axis(), roll);
    let axis = Unit::new_normalize(Vector3::new(0.6, 0.8, 0.0));
    Pose::from_parts(Translation3::from(t), Rotation::from_axis_angle(&axis, tilt) * face * roll)
}

fn bench(c: &mut Criterion) {
    let distorted = Camera::load("opencv-samples-left").expect("shipped camera");
    let pinhole = Camera { distortion: Distortion::None, ..distorted };
    let mut tag = Scene::new(128);
    // 0.08 m at 0.21 m with f = 536 px: about 200 px across.
    tag.add(
        Target::tag(family_layout(TagFamily::Tag36h11).unwrap(), 42, 0.08).unwrap(),
        facing(Vector3::new(0.01, -0.005, 0.21), 0.4, 30f64.to_radians()),
    );
    let mut board = Scene::new(128);
    board.add(
        Target::chessboard(9, 6, 0.025, 0.02).unwrap(),
        facing(Vector3::new(0.0, 0.0, 0.45), 0.1, 25f64.to_radians()),
    );
    let noisy = RenderSettings { noise_sigma: 2.0, blur_sigma: 0.8, ..Default::default() };
    for (name, camera, settings, scene) in [
        ("render 640x480 one tag, pinhole", pinhole, RenderSettings::default(), &tag),
        ("render 640x480 one tag, distorted", distorted, RenderSettings::default(), &tag),
        ("render 640x480 one tag, pinhole, noise + blur", pinhole, noisy, &tag),
        ("render 640x480 chessboard 9x6, distorted", distorted, RenderSettings::default(), &board),
    ] {
        let mut renderer = Renderer::new(camera, settings).unwrap();
        let mut image = renderer.new_image();
        c.bench_function(name, |b| {
            b.iter(|| renderer.render(black_box(scene), &mut image).unwrap());
        });
    }
    let mut truth = Default::default();
    c.bench_function("ground truth one tag, distorted", |b| {
        b.iter(|| ground_truth(&distorted, black_box(&tag), &mut truth).unwrap());
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
