//! The joint-space trajectory interface shared by every generator: a duration and a sampler of
//! position, velocity, acceleration and jerk.

use crate::error::{Result, TrajectoryError};

/// The state of every joint at one instant: position, velocity, acceleration and jerk
/// (rad or m, and their time derivatives).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointSample {
    /// Positions q.
    pub position: Vec<f64>,
    /// Velocities q'.
    pub velocity: Vec<f64>,
    /// Accelerations q''.
    pub acceleration: Vec<f64>,
    /// Jerks q''' (for a profile whose jerk is a Dirac, such as the trapezoid, the jerk between
    /// the switching instants: zero).
    pub jerk: Vec<f64>,
}

impl JointSample {
    /// A sample of `dof` joints, all zero.
    pub fn zeros(dof: usize) -> Self {
        Self {
            position: vec![0.0; dof],
            velocity: vec![0.0; dof],
            acceleration: vec![0.0; dof],
            jerk: vec![0.0; dof],
        }
    }

    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.position.len()
    }

    /// Resizes every vector to `dof` entries (allocates only when growing).
    pub fn resize(&mut self, dof: usize) {
        self.position.resize(dof, 0.0);
        self.velocity.resize(dof, 0.0);
        self.acceleration.resize(dof, 0.0);
        self.jerk.resize(dof, 0.0);
    }

    /// Writes joint `j`'s four values.
    #[inline]
    pub(crate) fn set(&mut self, j: usize, [p, v, a, jerk]: [f64; 4]) {
        self.position[j] = p;
        self.velocity[j] = v;
        self.acceleration[j] = a;
        self.jerk[j] = jerk;
    }
}

/// A joint-space trajectory: `q(t)` for `t` in `[0, duration]`.
pub trait JointTrajectory {
    /// The number of joints.
    fn dof(&self) -> usize;

    /// The duration T (s); the trajectory starts at t = 0.
    fn duration(&self) -> f64;

    /// Writes the state at time `t` into `out` (resized to [`JointTrajectory::dof`] entries,
    /// which allocates only the first time). Times outside `[0, T]` are clamped: before 0 the
    /// start, after T the final state (with zero jerk).
    fn sample_into(&self, t: f64, out: &mut JointSample);

    /// The state at time `t` (allocating form of [`JointTrajectory::sample_into`]).
    fn sample(&self, t: f64) -> JointSample {
        let mut out = JointSample::zeros(self.dof());
        self.sample_into(t, &mut out);
        out
    }
}

/// Samples a trajectory at `rate` Hz from 0 to its duration; the last sample is at exactly T.
/// Errors if `rate` is not finite and > 0, or if it would give more than 10^8 samples.
pub fn sample_uniform(
    trajectory: &dyn JointTrajectory,
    rate: f64,
) -> Result<Vec<(f64, JointSample)>> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(TrajectoryError::InvalidInput(format!(
            "sampling rate must be finite and > 0 Hz, got {rate}"
        )));
    }
    let duration = trajectory.duration();
    let steps = (duration * rate).ceil();
    if !(steps.is_finite() && steps < 1e8) {
        return Err(TrajectoryError::InvalidInput(format!(
            "{duration} s at {rate} Hz gives too many samples"
        )));
    }
    let steps = steps as usize;
    let mut out = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = (k as f64 / rate).min(duration);
        out.push((t, trajectory.sample(t)));
    }
    Ok(out)
}

/// The largest |velocity|, |acceleration| and |jerk| of each joint, seen when sampling at `rate`
/// Hz (plus both ends): a check of a trajectory against its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Extremes {
    /// max |q'| per joint.
    pub velocity: Vec<f64>,
    /// max |q''| per joint.
    pub acceleration: Vec<f64>,
    /// max |q'''| per joint.
    pub jerk: Vec<f64>,
}

/// Samples `trajectory` at `rate` Hz and returns the per-joint extremes (see [`Extremes`]).
/// Allocates three vectors; `rate` is clamped to at least 1 Hz.
pub fn sampled_extremes(trajectory: &dyn JointTrajectory, rate: f64) -> Extremes {
    let n = trajectory.dof();
    let mut e = Extremes { velocity: vec![0.0; n], acceleration: vec![0.0; n], jerk: vec![0.0; n] };
    let rate = if rate.is_finite() { rate.max(1.0) } else { 1.0 };
    let duration = trajectory.duration();
    let steps = ((duration * rate).ceil() as usize).min(100_000_000);
    let mut s = JointSample::zeros(n);
    for k in 0..=steps {
        let t = (k as f64 / rate).min(duration);
        trajectory.sample_into(t, &mut s);
        for j in 0..n {
            e.velocity[j] = e.velocity[j].max(s.velocity[j].abs());
            e.acceleration[j] = e.acceleration[j].max(s.acceleration[j].abs());
            e.jerk[j] = e.jerk[j].max(s.jerk[j].abs());
        }
    }
    e
}
