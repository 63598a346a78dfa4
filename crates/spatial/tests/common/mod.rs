//! Shared test helpers: proptest configuration and strategies, an independent 4x4 matrix
//! exponential, and comparison helpers.
#![allow(dead_code)]

use std::f64::consts::PI;

use kinesight_spatial::{Pose, Rotation, Twist, exp_so3, skew};
use nalgebra::{Matrix3, Matrix4, Translation3, Vector3, Vector6};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A deterministic proptest configuration: `cases` cases from a fixed seed, no persistence files.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x6b69_6e65_7369_6768),
        failure_persistence: None,
        ..Config::default()
    }
}

/// A unit vector, from a uniform point of the cube (far enough from the origin).
pub fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
        .prop_map(|(x, y, z)| Vector3::new(x, y, z))
        .prop_filter("too short to normalise", |v| v.norm() > 0.1)
        .prop_map(|v| v.normalize())
}

/// A vector with components in `[-r, r]`.
pub fn vector3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A rotation angle in `[0, pi]` with weight on the hard places: exactly 0, tiny (around 1e-9),
/// small, generic, near pi (pi - 1e-7 and closer) and exactly pi.
pub fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        2 => 0.0..1e-8f64,
        1 => Just(1e-9),
        2 => 1e-8..1e-3f64,
        8 => 0.0..PI,
        2 => (PI - 1e-6)..PI,
        1 => Just(PI - 1e-7),
        1 => Just(PI - 1e-12),
        1 => Just(PI),
    ]
}

/// An angle that stays away from pi (where theta-u is discontinuous).
pub fn angle_below_pi(margin: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        1 => 0.0..1e-6f64,
        6 => 0.0..(PI - margin),
    ]
}

/// A theta-u vector `theta * u` with `theta` from [`angle`].
pub fn theta_u_vector() -> impl Strategy<Value = Vector3<f64>> {
    (unit_vector(), angle()).prop_map(|(u, t)| u * t)
}

/// A rotation with its angle from [`angle`].
pub fn rotation() -> impl Strategy<Value = Rotation> {
    theta_u_vector().prop_map(|tu| exp_so3(&tu))
}

/// A pose with translation in `[-2, 2]^3` and rotation from [`rotation`].
pub fn pose() -> impl Strategy<Value = Pose> {
    (vector3(2.0), rotation()).prop_map(|(t, r)| Pose::from_parts(Translation3::from(t), r))
}

/// A twist with linear part in `[-2, 2]^3` and angular part of any angle in `[0, pi]`.
pub fn twist() -> impl Strategy<Value = Twist> {
    (vector3(2.0), theta_u_vector()).prop_map(|(v, w)| Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z))
}

/// The 4x4 matrix `[[ [w]x, v ], [0, 0]]` of a twist.
pub fn twist_matrix(xi: &Twist) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    let w = Vector3::new(xi[3], xi[4], xi[5]);
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&w));
    m[(0, 3)] = xi[0];
    m[(1, 3)] = xi[1];
    m[(2, 3)] = xi[2];
    m
}

/// The matrix exponential by scaling and squaring of a Taylor series: independent of the closed
/// forms under test.
pub fn expm4(m: &Matrix4<f64>) -> Matrix4<f64> {
    let norm = m.abs().row_sum().max();
    let mut k = 0;
    while norm / f64::from(1u32 << k) > 0.05 && k < 30 {
        k += 1;
    }
    let a = m / f64::from(1u32 << k);
    let mut term = Matrix4::identity();
    let mut sum = Matrix4::identity();
    for n in 1..=20 {
        term = term * a / f64::from(n);
        sum += term;
    }
    for _ in 0..k {
        sum = sum * sum;
    }
    sum
}

/// The largest absolute difference between two poses' homogeneous matrices.
pub fn pose_distance(a: &Pose, b: &Pose) -> f64 {
    (a.to_homogeneous() - b.to_homogeneous()).abs().max()
}

/// The largest absolute difference between two rotation matrices.
pub fn rotation_distance(a: &Rotation, b: &Rotation) -> f64 {
    (a.matrix() - b.matrix()).abs().max()
}

/// A pose from a 4x4 homogeneous matrix (its rotation block taken as is).
pub fn pose_from_homogeneous(h: &Matrix4<f64>) -> Pose {
    let r: Matrix3<f64> = h.fixed_view::<3, 3>(0, 0).into();
    let t = Vector3::new(h[(0, 3)], h[(1, 3)], h[(2, 3)]);
    Pose::from_parts(Translation3::from(t), Rotation::from_matrix_unchecked(r))
}
