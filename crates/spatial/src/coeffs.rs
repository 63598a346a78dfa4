//! The scalar coefficients of the SO(3)/SE(3) series, each accurate (to about one ulp in relative
//! terms) for every angle in `[0, pi]`: closed forms away from zero, Taylor series near zero where
//! the closed forms cancel.

/// Below this angle the cancelling closed forms switch to their Taylor series. At 0.05 rad the
/// first neglected term is below 1e-20 relative, and the closed forms above it lose at most about
/// three digits to cancellation, on terms that are themselves multiplied by `theta^2`.
const SERIES_BELOW: f64 = 0.05;

/// `sin(theta) / theta`.
#[inline]
pub(crate) fn sinc(theta: f64) -> f64 {
    if theta.abs() < 1e-4 {
        let t2 = theta * theta;
        1.0 - t2 / 6.0 * (1.0 - t2 / 20.0)
    } else {
        theta.sin() / theta
    }
}

/// `(1 - cos(theta)) / theta^2`, computed as `sinc(theta/2)^2 / 2` (no cancellation anywhere).
#[inline]
pub(crate) fn one_minus_cos_over_t2(theta: f64) -> f64 {
    let s = sinc(0.5 * theta);
    0.5 * s * s
}

/// `(theta - sin(theta)) / theta^3 = (1 - sinc(theta)) / theta^2` (ViSP's `msinc`).
#[inline]
pub(crate) fn t_minus_sin_over_t3(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta.abs() < SERIES_BELOW {
        // 1/6 - t^2/120 + t^4/5040 - t^6/362880
        1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0 - t2 / 362_880.0))
    } else {
        (theta - theta.sin()) / (t2 * theta)
    }
}

/// `(1 - (theta/2) cot(theta/2)) / theta^2 = (1 - sinc(theta) / sinc^2(theta/2)) / theta^2`, the
/// `[u]x^2` coefficient of `L_omega` and of the inverse SE(3) left Jacobian. Finite on `[0, 2 pi)`.
#[inline]
pub(crate) fn one_minus_half_cot_over_t2(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta.abs() < SERIES_BELOW {
        // x cot x = 1 - x^2/3 - x^4/45 - 2 x^6/945 - x^8/4725, x = theta/2
        1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30_240.0 + t2 / 1_209_600.0))
    } else {
        let h = 0.5 * theta;
        (1.0 - h * h.cos() / h.sin()) / t2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The series and the closed forms agree where both are accurate.
    #[test]
    fn series_match_closed_forms_at_the_switch() {
        for &t in &[0.02_f64, 0.049, 0.051, 0.08] {
            let a = (t - t.sin()) / (t * t * t);
            let t2 = t * t;
            let b = 1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0 - t2 / 362_880.0));
            assert!((a - b).abs() < 1e-12, "msinc at {t}: {a} vs {b}");
            let h = 0.5 * t;
            let c = (1.0 - h * h.cos() / h.sin()) / t2;
            let d = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30_240.0 + t2 / 1_209_600.0));
            assert!((c - d).abs() < 1e-11, "cot coefficient at {t}: {c} vs {d}");
        }
        // the sinc form of the L_omega coefficient, as the book writes it
        for &t in &[0.3_f64, 1.0, 2.0, 3.0] {
            let s2 = sinc(0.5 * t);
            let book = (1.0 - sinc(t) / (s2 * s2)) / (t * t);
            assert!((book - one_minus_half_cot_over_t2(t)).abs() < 1e-14);
        }
        assert_eq!(sinc(0.0), 1.0);
        assert_eq!(one_minus_cos_over_t2(0.0), 0.5);
        assert_eq!(t_minus_sin_over_t3(0.0), 1.0 / 6.0);
        assert_eq!(one_minus_half_cot_over_t2(0.0), 1.0 / 12.0);
    }
}
