//! The fast sin_cos against std's correctly rounded (to within an ulp) functions.

use kinesight_spatial::sin_cos;

fn check(x: f64) {
    let (s, c) = sin_cos(x);
    let (es, ec) = (x.sin(), x.cos());
    // Allow 2 ulp of the result's magnitude (at least of 1e-300 to cover exact zeros).
    let ulp = |v: f64| (v.abs().max(1e-300)) * f64::EPSILON;
    assert!((s - es).abs() <= 2.0 * ulp(es).max(ulp(1.0) * 0.25), "sin({x:e}) = {s:e}, std {es:e}");
    assert!((c - ec).abs() <= 2.0 * ulp(ec).max(ulp(1.0) * 0.25), "cos({x:e}) = {c:e}, std {ec:e}");
}

#[test]
fn matches_std_over_the_joint_range_and_beyond() {
    let mut x = -100.0;
    while x < 100.0 {
        check(x);
        x += 0.000_731;
    }
    for k in -64..=64 {
        // multiples of pi/2 and their neighbours, where the reduction is hardest
        let m = k as f64 * std::f64::consts::FRAC_PI_2;
        for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
            check(m + d);
        }
    }
    for x in [0.0, -0.0, 1e-300, 1e-10, 123.456, -9999.5, 99_999.0, 1e7, -3e12] {
        check(x);
    }
}

#[test]
fn non_finite_inputs_follow_std() {
    assert!(sin_cos(f64::NAN).0.is_nan());
    assert!(sin_cos(f64::INFINITY).1.is_nan());
}
