//! Twist and wrench transforms [6.6]: composition, inverse, the transport rule, the adjoint
//! identity with the exponential map, wrench duality and power invariance.

use crate::common;

use common::*;
use kinesight_spatial::{
    Pose, Twist, Wrench, exp_se3, twist_transform, twist_transform_inverse, wrench_transform,
};
use nalgebra::{Matrix6, Vector3, Vector6};
use proptest::prelude::*;

fn split(x: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (x.fixed_rows::<3>(0).into_owned(), x.fixed_rows::<3>(3).into_owned())
}

#[test]
fn identity_pose_gives_identity_transforms() {
    assert_eq!(twist_transform(&Pose::identity()), Matrix6::identity());
    assert_eq!(twist_transform_inverse(&Pose::identity()), Matrix6::identity());
    assert_eq!(wrench_transform(&Pose::identity()), Matrix6::identity());
}

#[test]
fn pure_translation_worked_example() {
    // b is 1 m along x of a; b spins at 1 rad/s about z with its origin still: the point O_a,
    // 1 m behind O_b, moves at 1 m/s along -y.
    let a_from_b = Pose::translation(1.0, 0.0, 0.0);
    let twist_b = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let twist_a = twist_transform(&a_from_b) * twist_b;
    assert!((twist_a - Twist::new(0.0, -1.0, 0.0, 0.0, 0.0, 1.0)).norm() < 1e-15);
    // a 1 N force along y at O_b has a moment of 1 N m about z at O_a
    let wrench_a = wrench_transform(&a_from_b) * Wrench::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
    assert!((wrench_a - Wrench::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0)).norm() < 1e-15);
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn twist_transforms_compose(a_from_b in pose(), b_from_c in pose()) {
        let composed = twist_transform(&a_from_b) * twist_transform(&b_from_c);
        let direct = twist_transform(&(a_from_b * b_from_c));
        prop_assert!((composed - direct).abs().max() < 1e-13);
        let composed = wrench_transform(&a_from_b) * wrench_transform(&b_from_c);
        let direct = wrench_transform(&(a_from_b * b_from_c));
        prop_assert!((composed - direct).abs().max() < 1e-13);
    }

    #[test]
    fn twist_transform_inverse_is_the_inverse(a_from_b in pose()) {
        let v = twist_transform(&a_from_b);
        let vi = twist_transform_inverse(&a_from_b);
        prop_assert!((v * vi - Matrix6::identity()).abs().max() < 1e-14);
        prop_assert!((vi * v - Matrix6::identity()).abs().max() < 1e-14);
        prop_assert!((vi - twist_transform(&a_from_b.inverse())).abs().max() < 1e-14);
    }

    #[test]
    fn transport_rule(a_from_b in pose(), twist_b in twist(), x_b in vector3(3.0)) {
        // the velocity field of the rigid motion, in b: x_dot = v_B + w x (x - O_B), O_B = 0
        let (v_b, w_b) = split(&twist_b);
        let twist_a = twist_transform(&a_from_b) * twist_b;
        let (v_a, w_a) = split(&twist_a);
        let r = a_from_b.rotation.matrix();
        prop_assert!((w_a - r * w_b).norm() < 1e-14);
        // v_A = v_B + w x (O_A - O_B), all in a: O_A = 0, O_B = t
        let t = a_from_b.translation.vector;
        prop_assert!((v_a - (r * v_b + w_a.cross(&(-t)))).norm() < 1e-13);
        // any point x: its velocity from either description agrees (expressed in a)
        let x_a = a_from_b * nalgebra::Point3::from(x_b);
        let from_b = r * (v_b + w_b.cross(&x_b));
        let from_a = v_a + w_a.cross(&x_a.coords);
        prop_assert!((from_a - from_b).norm() < 1e-12);
    }

    #[test]
    fn twist_transform_is_the_adjoint_of_the_exponential(
        a_from_b in pose(), twist_b in twist(), dt in 0.0..1.0f64
    ) {
        // a_from_b exp(dt xi_b) b_from_a = exp(dt V xi_b)
        let twist_a = twist_transform(&a_from_b) * twist_b;
        let conj = a_from_b * exp_se3(&twist_b, dt) * a_from_b.inverse();
        prop_assert!(pose_distance(&conj, &exp_se3(&twist_a, dt)) < 1e-12);
    }

    #[test]
    fn wrench_transform_is_the_inverse_transpose(a_from_b in pose()) {
        let w = wrench_transform(&a_from_b);
        let v_inv_t = twist_transform(&a_from_b).try_inverse().unwrap().transpose();
        prop_assert!((w - v_inv_t).abs().max() < 1e-12);
        prop_assert!((w - twist_transform_inverse(&a_from_b).transpose()).abs().max() < 1e-14);
    }

    #[test]
    fn power_is_frame_invariant(a_from_b in pose(), twist_b in twist(), f in vector3(5.0), tau in vector3(5.0)) {
        let wrench_b = Wrench::new(f.x, f.y, f.z, tau.x, tau.y, tau.z);
        let twist_a = twist_transform(&a_from_b) * twist_b;
        let wrench_a = wrench_transform(&a_from_b) * wrench_b;
        let p_b = wrench_b.dot(&twist_b);
        let p_a = wrench_a.dot(&twist_a);
        prop_assert!((p_a - p_b).abs() < 1e-12 * (1.0 + p_b.abs()), "{p_a} vs {p_b}");
    }

    #[test]
    fn wrench_moment_is_taken_about_the_new_origin(a_from_b in pose(), f in vector3(5.0), tau in vector3(5.0)) {
        // tau_A = tau_B + (O_B - O_A) x f, in a: O_B - O_A = t
        let (wf, wt) = split(&(wrench_transform(&a_from_b) * Wrench::new(f.x, f.y, f.z, tau.x, tau.y, tau.z)));
        let r = a_from_b.rotation.matrix();
        prop_assert!((wf - r * f).norm() < 1e-13);
        prop_assert!((wt - (r * tau + a_from_b.translation.vector.cross(&(r * f)))).norm() < 1e-12);
    }
}
