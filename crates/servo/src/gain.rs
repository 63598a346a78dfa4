//! The control gain lambda: constant or adaptive (ViSP's `vpAdaptiveGain`).

use serde::{Deserialize, Serialize};

use crate::error::ServoError;

/// The gain `lambda` of `v = -lambda J+ e`.
///
/// The adaptive gain is ViSP's `lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf`,
/// evaluated (as `vpServo` does) on `x = ||e1||_inf`, the infinity norm of `e1 = J+ (s - s*)`,
/// not on the feature error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gain {
    /// A constant gain.
    Constant(f64),
    /// The adaptive gain.
    Adaptive {
        /// The gain at zero, lambda(0).
        at_zero: f64,
        /// The gain at infinity, lambda(inf).
        at_infinity: f64,
        /// The slope at zero, lambda'(0).
        slope_at_zero: f64,
    },
}

impl Gain {
    /// ViSP's default adaptive gain (1.666, 0.1666, 1.666).
    pub const VISP_DEFAULT_ADAPTIVE: Gain =
        Gain::Adaptive { at_zero: 1.666, at_infinity: 0.1666, slope_at_zero: 1.666 };

    /// A constant gain; errors unless finite and non-negative.
    pub fn constant(lambda: f64) -> Result<Gain, ServoError> {
        if !(lambda >= 0.0 && lambda.is_finite()) {
            return Err(ServoError::InvalidParameter {
                name: "gain",
                reason: format!("{lambda} must be finite and >= 0"),
            });
        }
        Ok(Gain::Constant(lambda))
    }

    /// An adaptive gain; errors unless every parameter is finite and the gains are >= 0.
    pub fn adaptive(
        at_zero: f64,
        at_infinity: f64,
        slope_at_zero: f64,
    ) -> Result<Gain, ServoError> {
        if ![at_zero, at_infinity, slope_at_zero].iter().all(|x| x.is_finite())
            || at_zero < 0.0
            || at_infinity < 0.0
        {
            return Err(ServoError::InvalidParameter {
                name: "adaptive gain",
                reason: format!(
                    "({at_zero}, {at_infinity}, {slope_at_zero}) must be finite with gains >= 0"
                ),
            });
        }
        Ok(Gain::Adaptive { at_zero, at_infinity, slope_at_zero })
    }

    /// The gain for the quantity `x` (the task passes `||e1||_inf`).
    #[inline]
    pub fn value(&self, x: f64) -> f64 {
        match *self {
            Gain::Constant(c) => c,
            Gain::Adaptive { at_zero, at_infinity, slope_at_zero } => {
                // vpAdaptiveGain::initStandard: a = l0 - linf, b = l0' / a (0 if a ~ 0), c = linf
                let a = at_zero - at_infinity;
                let b = if a.abs() <= f64::EPSILON { 0.0 } else { slope_at_zero / a };
                a * (-b * x).exp() + at_infinity
            }
        }
    }
}

impl Default for Gain {
    fn default() -> Self {
        Gain::Constant(0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_gain_limits_and_slope() {
        let g = Gain::adaptive(4.0, 0.4, 30.0).unwrap();
        assert!((g.value(0.0) - 4.0).abs() < 1e-15);
        assert!((g.value(1e6) - 0.4).abs() < 1e-15);
        let h = 1e-7;
        let slope = (g.value(h) - g.value(0.0)) / h;
        assert!((slope + 30.0).abs() < 1e-3, "{slope}");
        assert_eq!(Gain::Constant(0.5).value(3.0), 0.5);
        assert!(Gain::constant(f64::NAN).is_err());
    }
}
