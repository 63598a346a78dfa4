//! Shared helpers of the integration tests: where the test data is, and small parsers.

#![allow(dead_code)]

pub mod chessboard;

use nalgebra::Point2;

pub use kinesight_testkit::testdata;

/// Returns from the test when the test data is absent.
#[macro_export]
macro_rules! require_testdata {
    ($sub:expr) => {
        match common::testdata($sub) {
            Some(d) => d,
            None => return,
        }
    };
}

/// Parses the floats of a text, ignoring everything that is not part of a number.
pub fn floats(s: &str) -> Vec<f64> {
    s.split(|c: char| {
        !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e' || c == 'E' || c == '+')
    })
    .filter(|t| !t.is_empty())
    .filter_map(|t| t.parse().ok())
    .collect()
}

/// Largest coordinate difference between two corner sets.
pub fn max_corner_diff(a: &[Point2<f64>; 4], b: &[Point2<f64>; 4]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p.x - q.x).abs().max((p.y - q.y).abs())).fold(0.0, f64::max)
}
