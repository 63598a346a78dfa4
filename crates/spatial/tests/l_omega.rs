//! The theta-u interaction matrix L_omega [6.46] (sign corrected), its inverse [6.47], [6.48],
//! its determinant, and the finite-difference oracle.

use crate::common;

use std::f64::consts::PI;

use common::*;
use kinesight_spatial::{exp_so3, l_omega, l_omega_inverse, theta_u};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

/// `sin(x) / x`, plainly (the tests avoid x = 0).
fn sinc(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.sin() / x }
}

/// The central difference of `theta_u(R exp([omega]x s))` at `s = 0`.
fn fd_right(r: &kinesight_spatial::Rotation, omega: &Vector3<f64>, h: f64) -> Vector3<f64> {
    (theta_u(&(r * exp_so3(&(omega * h)))) - theta_u(&(r * exp_so3(&(omega * -h))))) / (2.0 * h)
}

#[test]
fn identity_at_zero() {
    assert_eq!(l_omega(&Vector3::zeros()), Matrix3::identity());
    assert_eq!(l_omega_inverse(&Vector3::zeros()), Matrix3::identity());
    for t in [1e-300, 1e-12, 1e-9] {
        let tu = Vector3::new(0.0, 0.6, 0.8) * t;
        let l = l_omega(&tu);
        assert!(l.iter().all(|x| x.is_finite()));
        assert!((l - Matrix3::identity()).abs().max() <= t);
        assert!((l_omega_inverse(&tu) - Matrix3::identity()).abs().max() <= t);
    }
}

#[test]
fn the_printed_sign_is_the_left_perturbation() {
    // The book's printed [6.46], I - (theta/2)[u]x + ..., is the transpose of l_omega: it gives
    // d(theta u)/dt for omega expressed in the desired frame (R(t + dt) = exp([omega]x dt) R), not
    // for the camera angular velocity in the current frame.
    let r = exp_so3(&Vector3::new(0.7, -1.1, 0.9));
    let tu = theta_u(&r);
    let omega = Vector3::new(0.3, 0.5, -0.2);
    let h = 1e-5;
    let right = fd_right(&r, &omega, h);
    let left = (theta_u(&(exp_so3(&(omega * h)) * r)) - theta_u(&(exp_so3(&(omega * -h)) * r)))
        / (2.0 * h);
    let l = l_omega(&tu);
    assert!((right - l * omega).norm() < 1e-8);
    assert!((left - l.transpose() * omega).norm() < 1e-8);
    assert!((right - l.transpose() * omega).norm() > 1e-2, "the two conventions must differ");
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn l_omega_times_its_inverse_is_the_identity(tu in theta_u_vector()) {
        let l = l_omega(&tu);
        let li = l_omega_inverse(&tu);
        prop_assert!((l * li - Matrix3::identity()).abs().max() < 1e-13);
        prop_assert!((li * l - Matrix3::identity()).abs().max() < 1e-13);
        prop_assert!((l.try_inverse().unwrap() - li).abs().max() < 1e-12);
    }

    #[test]
    fn l_omega_inverse_fixes_theta_u(tu in theta_u_vector()) {
        // [6.48]
        prop_assert!((l_omega_inverse(&tu) * tu - tu).norm() < 1e-14);
        prop_assert!((l_omega(&tu) * tu - tu).norm() < 1e-14);
    }

    #[test]
    fn l_omega_determinant(tu in theta_u_vector()) {
        let s = sinc(tu.norm() / 2.0);
        let det = l_omega(&tu).determinant();
        prop_assert!((det - 1.0 / (s * s)).abs() < 1e-12 * det, "{det} vs {}", 1.0 / (s * s));
        prop_assert!((l_omega_inverse(&tu).determinant() - s * s).abs() < 1e-13);
    }

    #[test]
    fn l_omega_matches_the_book_formula(tu in theta_u_vector()) {
        // I3 + (theta/2)[u]x + (1 - sinc(theta)/sinc^2(theta/2)) [u]x^2, written with theta and u
        let theta = tu.norm();
        prop_assume!(theta > 1e-3);
        let u = tu / theta;
        let k = kinesight_spatial::skew(&u);
        let s2 = sinc(theta / 2.0);
        let book = Matrix3::identity() + k * (theta / 2.0) + k * k * (1.0 - sinc(theta) / (s2 * s2));
        let book_inv = Matrix3::identity() - k * (theta / 2.0 * s2 * s2) + k * k * (1.0 - sinc(theta));
        prop_assert!((l_omega(&tu) - book).abs().max() < 1e-12);
        prop_assert!((l_omega_inverse(&tu) - book_inv).abs().max() < 1e-12);
    }

    /// THE ORACLE: d(theta u)/dt = L_omega omega for R(t + dt) = R exp([omega]x dt).
    #[test]
    fn l_omega_matches_finite_differences(
        u in unit_vector(), t in angle_below_pi(0.05), omega in vector3(1.0)
    ) {
        let r = exp_so3(&(u * t));
        let h = 1e-5;
        let fd = fd_right(&r, &omega, h);
        let predicted = l_omega(&theta_u(&r)) * omega;
        prop_assert!((fd - predicted).norm() < 1e-6, "theta {t}: {fd:?} vs {predicted:?}");
        // and the inverse maps the measured rate back to omega
        prop_assert!((l_omega_inverse(&theta_u(&r)) * fd - omega).norm() < 1e-6);
    }
}

#[test]
fn finite_differences_close_to_pi_and_at_zero() {
    let omega = Vector3::new(0.2, -0.4, 0.9);
    for t in [0.0, 1e-9, 1e-4, 1.0, 2.5, PI - 0.05] {
        let r = exp_so3(&(Vector3::new(3.0, 4.0, 12.0) / 13.0 * t));
        let fd = fd_right(&r, &omega, 1e-6);
        assert!((fd - l_omega(&theta_u(&r)) * omega).norm() < 1e-6, "theta {t}");
    }
}
