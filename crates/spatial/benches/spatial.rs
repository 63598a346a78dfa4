//! Timings of the hot spatial functions.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_spatial::{
    Pose, Twist, exp_se3, exp_so3, l_omega, log_se3, theta_u, twist_transform,
};
use nalgebra::{Translation3, Vector3};

fn bench(c: &mut Criterion) {
    let generic = exp_so3(&Vector3::new(0.4, -0.9, 1.3));
    let near_pi = exp_so3(&(Vector3::new(2.0, -3.0, 6.0) / 7.0 * (std::f64::consts::PI - 1e-3)));
    let pose = Pose::from_parts(Translation3::new(0.3, -0.2, 1.1), generic);
    let twist = Twist::new(0.1, 0.2, 0.3, 0.4, 0.5, 0.6);
    let tu = theta_u(&generic);

    c.bench_function("theta_u", |b| b.iter(|| theta_u(black_box(&generic))));
    c.bench_function("theta_u near pi", |b| b.iter(|| theta_u(black_box(&near_pi))));
    c.bench_function("exp_so3", |b| b.iter(|| exp_so3(black_box(&tu))));
    c.bench_function("exp_se3", |b| b.iter(|| exp_se3(black_box(&twist), black_box(0.04))));
    c.bench_function("log_se3", |b| b.iter(|| log_se3(black_box(&pose))));
    c.bench_function("twist_transform", |b| b.iter(|| twist_transform(black_box(&pose))));
    c.bench_function("l_omega", |b| b.iter(|| l_omega(black_box(&tu))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
