//! SE(3): exp/log round trips, exp_se3 against the 4x4 matrix exponential (and ViSP's
//! vpExponentialMap::direct), twist integration, pose vectors and pose errors.

use crate::common;

use std::f64::consts::PI;

use common::*;
use kinesight_spatial::{
    Pose, Twist, exp_se3, exp_so3, integrate_twist, log_se3, pose_error,
    pose_from_translation_theta_u, pose_from_vector, pose_to_vector, rotation_error, skew, theta_u,
};
use nalgebra::{Matrix3, Translation3, Vector3, Vector6};
use proptest::prelude::*;

/// ViSP's `vpExponentialMap::direct(v, delta_t)` transcribed component by component from its
/// source (translation part), with `vpMath::sinc/mcosc/msinc` written out.
fn visp_direct(v: &Twist, delta_t: f64) -> Pose {
    let v_dt = v * delta_t;
    let u = [v_dt[3], v_dt[4], v_dt[5]];
    let theta = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    let (si, co) = (theta.sin(), theta.cos());
    let sinc = si / theta;
    let mcosc = (1.0 - co) / (theta * theta);
    let msinc = (1.0 - sinc) / (theta * theta);
    let dt0 = v_dt[0] * (sinc + u[0] * u[0] * msinc)
        + v_dt[1] * (u[0] * u[1] * msinc - u[2] * mcosc)
        + v_dt[2] * (u[0] * u[2] * msinc + u[1] * mcosc);
    let dt1 = v_dt[0] * (u[0] * u[1] * msinc + u[2] * mcosc)
        + v_dt[1] * (sinc + u[1] * u[1] * msinc)
        + v_dt[2] * (u[1] * u[2] * msinc - u[0] * mcosc);
    let dt2 = v_dt[0] * (u[0] * u[2] * msinc - u[1] * mcosc)
        + v_dt[1] * (u[1] * u[2] * msinc + u[0] * mcosc)
        + v_dt[2] * (sinc + u[2] * u[2] * msinc);
    // vpRotationMatrix::buildFrom(theta-u): Rodrigues
    let w = Vector3::new(u[0], u[1], u[2]);
    let k = skew(&w);
    let r = Matrix3::identity() + k * (si / theta) + k * k * mcosc;
    Pose::from_parts(
        Translation3::new(dt0, dt1, dt2),
        kinesight_spatial::Rotation::from_matrix_unchecked(r),
    )
}

#[test]
fn visp_reference_direct_exponential_map() {
    // vpExponentialMap::direct(v = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6), dt = 1)
    let v = Vector6::new(0.1, 0.2, 0.3, 0.4, 0.5, 0.6);
    let oracle = pose_from_homogeneous(&expm4(&twist_matrix(&v)));
    let ours = exp_se3(&v, 1.0);
    assert!(pose_distance(&ours, &oracle) < 1e-14, "{ours} vs {oracle}");
    let visp = visp_direct(&v, 1.0);
    assert!(pose_distance(&ours, &visp) < 1e-14, "{ours} vs {visp}");
    // the same displacement from half the velocity held twice as long
    assert!(pose_distance(&exp_se3(&(v * 0.5), 2.0), &oracle) < 1e-14);
    // and ViSP's sampling time
    let visp = visp_direct(&v, 0.04);
    assert!(pose_distance(&exp_se3(&v, 0.04), &visp) < 1e-15);
}

#[test]
fn visp_v_matrix_is_the_standard_left_jacobian() {
    // V = sinc I + (1-cos)/th^2 [u]x + (1 - sinc)/th^2 u u^T
    //   = I + (1-cos)/th^2 [u]x + (th - sin)/th^3 [u]x^2
    // checked through exp_se3's translation for lin = e_i (columns of V)
    for u in [
        Vector3::new(0.4, 0.5, 0.6),
        Vector3::new(-1.5, 0.2, 2.0),
        Vector3::new(0.0, 0.0, PI),
        Vector3::new(1e-3, -2e-3, 5e-4),
    ] {
        let th = u.norm();
        let k = skew(&u);
        let standard = Matrix3::identity()
            + k * ((1.0 - th.cos()) / (th * th))
            + k * k * ((th - th.sin()) / (th * th * th));
        let visp = Matrix3::identity() * (th.sin() / th)
            + k * ((1.0 - th.cos()) / (th * th))
            + u * u.transpose() * ((1.0 - th.sin() / th) / (th * th));
        assert!((standard - visp).abs().max() < 1e-12);
        let mut ours = Matrix3::zeros();
        for i in 0..3 {
            let mut xi = Vector6::new(0.0, 0.0, 0.0, u.x, u.y, u.z);
            xi[i] = 1.0;
            ours.set_column(i, &exp_se3(&xi, 1.0).translation.vector);
        }
        assert!((ours - standard).abs().max() < 1e-12, "{ours} vs {standard}");
    }
}

#[test]
fn exp_log_se3_at_the_edges() {
    assert_eq!(exp_se3(&Twist::zeros(), 1.0), Pose::identity());
    assert_eq!(log_se3(&Pose::identity()), Twist::zeros());
    let axis = Vector3::new(1.0, -2.0, 2.0) / 3.0;
    let lin = Vector3::new(0.3, -0.1, 0.8);
    for t in [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 1.0, PI - 1e-3, PI - 1e-7, PI - 1e-12, PI] {
        let w = axis * t;
        let xi = Vector6::new(lin.x, lin.y, lin.z, w.x, w.y, w.z);
        let p = exp_se3(&xi, 1.0);
        let oracle = pose_from_homogeneous(&expm4(&twist_matrix(&xi)));
        assert!(pose_distance(&p, &oracle) < 1e-13, "theta {t}");
        let back = log_se3(&p);
        assert!(pose_distance(&exp_se3(&back, 1.0), &p) < 1e-14, "theta {t}");
        if t < PI - 1e-9 {
            assert!((back - xi).norm() < 1e-13, "theta {t}: {back:?} vs {xi:?}");
        }
    }
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn exp_se3_matches_the_matrix_exponential(xi in twist(), dt in 0.01..2.0f64) {
        let oracle = pose_from_homogeneous(&expm4(&twist_matrix(&(xi * dt))));
        prop_assert!(pose_distance(&exp_se3(&xi, dt), &oracle) < 1e-10);
    }

    #[test]
    fn exp_se3_inverts_log_se3(p in pose()) {
        let xi = log_se3(&p);
        prop_assert!(xi.fixed_rows::<3>(3).norm() <= PI * (1.0 + 4.0 * f64::EPSILON));
        prop_assert!(pose_distance(&exp_se3(&xi, 1.0), &p) < 1e-13);
    }

    #[test]
    fn log_se3_inverts_exp_se3(v in vector3(2.0), u in unit_vector(), t in angle_below_pi(1e-6)) {
        let w = u * t;
        let xi = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
        let back = log_se3(&exp_se3(&xi, 1.0));
        prop_assert!((back - xi).norm() < 1e-13, "{xi:?} -> {back:?}");
    }

    #[test]
    fn exp_se3_scales_with_dt(xi in twist(), dt in 0.0..3.0f64) {
        prop_assert!(pose_distance(&exp_se3(&xi, dt), &exp_se3(&(xi * dt), 1.0)) < 1e-14);
    }

    #[test]
    fn integrating_in_steps_is_integrating_at_once(
        p in pose(), xi in twist(), dt in 0.0..1.0f64, n in 1usize..20
    ) {
        let mut q = p;
        let h = dt / n as f64;
        for _ in 0..n {
            q = integrate_twist(&q, &xi, h);
        }
        let once = integrate_twist(&p, &xi, dt);
        prop_assert!(pose_distance(&q, &once) < 1e-12);
        prop_assert!(pose_distance(&once, &(p * exp_se3(&xi, dt))) == 0.0);
    }

    #[test]
    fn pose_vectors_round_trip(p in pose()) {
        let v = pose_to_vector(&p);
        prop_assert!(pose_distance(&pose_from_vector(&v), &p) < 1e-14);
        let q = pose_from_translation_theta_u(
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        );
        prop_assert!(pose_distance(&q, &p) < 1e-14);
    }

    #[test]
    fn pose_vectors_round_trip_from_the_vector(t in vector3(2.0), u in unit_vector(), a in angle()) {
        let tu = u * a;
        let v = Vector6::new(t.x, t.y, t.z, tu.x, tu.y, tu.z);
        let back = pose_to_vector(&pose_from_vector(&v));
        prop_assert_eq!(back.fixed_rows::<3>(0).into_owned(), t);
        if a < PI - 1e-9 {
            prop_assert!((back - v).norm() < 1e-14 * (1.0 + a));
        } else {
            prop_assert!((back.fixed_rows::<3>(3).norm() - a).abs() < 1e-14);
        }
    }

    #[test]
    fn rotation_error_rotates_actual_onto_desired(d in rotation(), a in rotation()) {
        let e = rotation_error(&d, &a);
        prop_assert!(rotation_distance(&(exp_so3(&e) * a), &d) < 1e-14);
        prop_assert!((e - theta_u(&(d * a.inverse()))).norm() == 0.0);
    }

    #[test]
    fn pose_error_is_the_base_frame_twist_to_the_goal(
        actual in pose(), v in vector3(1.0), w in vector3(1.0), dt in 0.0..1.0f64
    ) {
        // move `actual` by the base-frame twist [v; w] (v: velocity of the tool point) for dt
        let desired = Pose::from_parts(
            Translation3::from(actual.translation.vector + v * dt),
            exp_so3(&(w * dt)) * actual.rotation,
        );
        let e = pose_error(&desired, &actual);
        let expected = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z) * dt;
        prop_assert!((e - expected).norm() < 1e-14);
        prop_assert!(pose_error(&actual, &actual) == Vector6::zeros());
    }
}
