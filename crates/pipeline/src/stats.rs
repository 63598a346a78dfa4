//! Latency percentiles and drop counters.

use serde::Serialize;

/// Percentiles of a set of durations (seconds), nearest-rank.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Percentiles {
    /// Samples.
    pub count: usize,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Of `samples` (sorted in place); zeros when empty.
    pub fn of(samples: &mut [f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        samples.sort_by(f64::total_cmp);
        let n = samples.len();
        // nearest rank: the smallest value with at least p % of the samples at or below it
        let rank = |p: f64| samples[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        Self { count: n, p50: rank(0.50), p90: rank(0.90), p99: rank(0.99), max: samples[n - 1] }
    }
}

/// Messages dropped between stages (real-time mode; zero in lock step).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct DropCounts {
    /// Robot states the camera had not taken yet when a newer one came.
    pub states: u64,
    /// Frames perception was still busy for.
    pub frames: u64,
    /// Measurements the law was still busy for.
    pub measurements: u64,
    /// Commands the robot loop had not applied yet.
    pub commands: u64,
    /// Log messages the sinks could not keep up with.
    pub logs: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let p = Percentiles::of(&mut v);
        assert_eq!((p.count, p.p50, p.p90, p.p99, p.max), (100, 50.0, 90.0, 99.0, 100.0));
        let mut one = [3.0];
        assert_eq!(Percentiles::of(&mut one).p99, 3.0);
        assert_eq!(Percentiles::of(&mut []).count, 0);
    }
}
