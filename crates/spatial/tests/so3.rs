//! SO(3): skew/unskew, exp/log and theta-u round trips, including angles near 0 and near pi.

use crate::common;

use std::f64::consts::PI;

use common::*;
use kinesight_spatial::{Rotation, exp_so3, log_so3, rotation_from_theta_u, skew, theta_u, unskew};
use nalgebra::{Matrix3, Vector3, Vector6};
use proptest::prelude::*;

#[test]
fn skew_is_the_cross_product_and_unskew_inverts_it() {
    let a = Vector3::new(0.3, -1.2, 2.5);
    let b = Vector3::new(-0.7, 0.4, 1.1);
    assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
    assert_eq!(unskew(&skew(&a)), a);
    // the symmetric part is ignored
    let sym = Matrix3::new(1.0, 2.0, 3.0, 2.0, 5.0, 6.0, 3.0, 6.0, 9.0);
    assert!((unskew(&(skew(&a) + sym)) - a).norm() < 1e-15);
}

#[test]
fn exp_so3_of_zero_is_the_identity_exactly() {
    assert_eq!(exp_so3(&Vector3::zeros()), Rotation::identity());
    assert_eq!(theta_u(&Rotation::identity()), Vector3::zeros());
    assert_eq!(log_so3(&Rotation::identity()), Vector3::zeros());
}

#[test]
fn exp_so3_matches_the_matrix_exponential() {
    for w in [
        Vector3::new(1e-9, -2e-9, 3e-9),
        Vector3::new(0.01, 0.02, -0.03),
        Vector3::new(0.4, 0.5, 0.6),
        Vector3::new(-1.0, 2.0, 0.5),
        Vector3::new(0.0, 0.0, PI),
        Vector3::new(1.0, 1.0, 1.0).normalize() * (PI - 1e-7),
    ] {
        let h = expm4(&twist_matrix(&Vector6::new(0.0, 0.0, 0.0, w.x, w.y, w.z)));
        let r = exp_so3(&w);
        let d = (h.fixed_view::<3, 3>(0, 0) - r.matrix()).abs().max();
        assert!(d < 1e-14, "exp_so3({w:?}) off by {d}");
    }
}

#[test]
fn theta_u_at_the_edges() {
    // tiny angles: theta-u is the angle vector itself to full relative precision
    for t in [1e-300, 1e-12, 1e-9, 1e-7, 1e-5] {
        let w = Vector3::new(0.6, -0.8, 0.0) * t;
        let tu = theta_u(&exp_so3(&w));
        assert!((tu - w).norm() <= 1e-15 * t, "theta {t}: {tu:?}");
    }
    // near pi: the [6.44] formula would lose everything here
    let u = Vector3::new(2.0, -3.0, 6.0) / 7.0;
    for t in [PI - 1e-3, PI - 1e-7, PI - 1e-10] {
        let tu = theta_u(&exp_so3(&(u * t)));
        assert!((tu - u * t).norm() < 1e-14, "theta {t}: {tu:?}");
    }
    // exactly pi, both axis signs: same rotation, theta = pi, axis up to sign
    for s in [1.0, -1.0] {
        let r = exp_so3(&(u * (s * PI)));
        let tu = theta_u(&r);
        assert!((tu.norm() - PI).abs() < 1e-15);
        assert!((tu.normalize().dot(&u).abs() - 1.0).abs() < 1e-15);
        assert!(rotation_distance(&rotation_from_theta_u(&tu), &r) < 1e-15);
    }
    // half turns about the coordinate axes
    for k in 0..3 {
        let mut m = -Matrix3::identity();
        m[(k, k)] = 1.0;
        let tu = theta_u(&Rotation::from_matrix_unchecked(m));
        let mut expected = Vector3::zeros();
        expected[k] = PI;
        assert_eq!(tu, expected);
    }
}

#[test]
fn theta_u_of_a_rotation_not_built_by_exp_so3() {
    // nalgebra's own axis-angle construction as a second opinion
    let axis = nalgebra::Unit::new_normalize(Vector3::new(-0.2, 0.9, 0.4));
    for t in [0.0, 1e-9, 0.3, 2.0, 3.0, PI - 1e-7] {
        let r = Rotation::from_axis_angle(&axis, t);
        assert!((theta_u(&r) - axis.into_inner() * t).norm() < 1e-14, "theta {t}");
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn rotation_from_theta_u_inverts_theta_u(r in rotation()) {
        let tu = theta_u(&r);
        prop_assert!(tu.norm() <= PI * (1.0 + 4.0 * f64::EPSILON));
        prop_assert!(rotation_distance(&rotation_from_theta_u(&tu), &r) < 1e-14);
        prop_assert!(rotation_distance(&exp_so3(&log_so3(&r)), &r) < 1e-14);
    }

    #[test]
    fn theta_u_inverts_rotation_from_theta_u(u in unit_vector(), t in angle()) {
        let tu = u * t;
        let back = theta_u(&rotation_from_theta_u(&tu));
        if t < PI - 1e-9 {
            prop_assert!((back - tu).norm() < 1e-14 * (1.0 + t), "{tu:?} -> {back:?}");
            prop_assert!((log_so3(&exp_so3(&tu)) - tu).norm() < 1e-14 * (1.0 + t));
        } else {
            // at a half turn u and -u are the same rotation
            prop_assert!((back.norm() - t).abs() < 1e-14);
            prop_assert!((back.normalize().dot(&u).abs() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn exp_so3_is_orthonormal_and_fixes_its_axis(tu in theta_u_vector()) {
        let r = exp_so3(&tu);
        let m = r.matrix();
        prop_assert!((m.transpose() * m - Matrix3::identity()).abs().max() < 1e-14);
        prop_assert!((m.determinant() - 1.0).abs() < 1e-14);
        prop_assert!((m * tu - tu).norm() < 1e-14);
        prop_assert!((m.trace() - (1.0 + 2.0 * tu.norm().cos())).abs() < 1e-14);
    }

    #[test]
    fn exp_so3_of_minus_is_the_inverse(tu in theta_u_vector()) {
        let r = exp_so3(&tu) * exp_so3(&-tu);
        prop_assert!(rotation_distance(&r, &Rotation::identity()) < 1e-14);
    }
}
