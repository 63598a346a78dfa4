//! Exciting trajectories (section 1.6.2.3): finite Fourier series per joint with analytic
//! velocities and accelerations, optimised for the condition number of the base regressor
//! ([1.164], or [1.165] with a-priori parameter magnitudes) under joint position, velocity and
//! acceleration limits.

use kinesight_robot::Robot;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{IdentificationError, Progress};
use crate::base_parameters::BaseParameters;

/// A finite Fourier series per joint (Swevers et al.; the form of Gaz et al. 2019):
/// `q_j(t) = q0_j + sum_l a_lj / (l w) sin(l w t) - b_lj / (l w) cos(l w t)`, l = 1..L, so that
/// `qd_j(t) = sum_l a_lj cos(l w t) + b_lj sin(l w t)`. The motion is periodic with period
/// `2 pi / w`.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierTrajectory {
    /// The fundamental pulsation w (rad/s).
    pub omega: f64,
    /// The offset q0 of each joint.
    pub q0: Vec<f64>,
    /// Per joint, the L coefficients a_l (of the velocity's cosines).
    pub a: Vec<Vec<f64>>,
    /// Per joint, the L coefficients b_l (of the velocity's sines).
    pub b: Vec<Vec<f64>>,
}

impl FourierTrajectory {
    /// A trajectory from its coefficients; every joint must have the same number of harmonics.
    pub fn new(
        omega: f64,
        q0: Vec<f64>,
        a: Vec<Vec<f64>>,
        b: Vec<Vec<f64>>,
    ) -> Result<Self, IdentificationError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(IdentificationError::Option {
                name: "omega",
                problem: format!("{omega} rad/s is not a positive pulsation"),
            });
        }
        let n = q0.len();
        for (what, c) in [("a", &a), ("b", &b)] {
            if c.len() != n {
                return Err(IdentificationError::Length {
                    what: format!("the Fourier coefficients {what}"),
                    expected: n,
                    got: c.len(),
                });
            }
        }
        let harmonics = a.first().map_or(0, Vec::len);
        for c in a.iter().chain(&b) {
            if c.len() != harmonics {
                return Err(IdentificationError::Length {
                    what: "the harmonics of a joint".into(),
                    expected: harmonics,
                    got: c.len(),
                });
            }
        }
        let finite = q0.iter().chain(a.iter().flatten()).chain(b.iter().flatten());
        if finite.into_iter().any(|v| !v.is_finite()) {
            return Err(IdentificationError::NonFinite { what: "the Fourier coefficients".into() });
        }
        Ok(Self { omega, q0, a, b })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q0.len()
    }

    /// Number of harmonics L.
    pub fn harmonics(&self) -> usize {
        self.a.first().map_or(0, Vec::len)
    }

    /// The period `2 pi / w` (s).
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega
    }

    /// q, qd and qdd at time t (analytic derivatives), written into the slices (length n; with
    /// shorter slices only their first joints are written).
    pub fn evaluate(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let count = self.dof().min(q.len()).min(qd.len()).min(qdd.len());
        for j in 0..count {
            let (mut p, mut v, mut acc) = (self.q0[j], 0.0, 0.0);
            for l in 0..self.harmonics() {
                let lw = (l + 1) as f64 * self.omega;
                let (s, c) = (lw * t).sin_cos();
                let (a, b) = (self.a[j][l], self.b[j][l]);
                p += (a * s - b * c) / lw;
                v += a * c + b * s;
                acc += lw * (-a * s + b * c);
            }
            q[j] = p;
            qd[j] = v;
            qdd[j] = acc;
        }
    }

    /// q, qd and qdd at the given times, one row per time.
    pub fn sample(&self, times: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let n = self.dof();
        let (mut q, mut qd, mut qdd) = (
            DMatrix::zeros(times.len(), n),
            DMatrix::zeros(times.len(), n),
            DMatrix::zeros(times.len(), n),
        );
        let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (k, &t) in times.iter().enumerate() {
            self.evaluate(t, &mut a, &mut b, &mut c);
            for j in 0..n {
                q[(k, j)] = a[j];
                qd[(k, j)] = b[j];
                qdd[(k, j)] = c[j];
            }
        }
        (q, qd, qdd)
    }

    /// Per joint over one period (on `points` samples): (min q, max q, max |qd|, max |qdd|).
    pub fn extrema(&self, points: usize) -> Vec<[f64; 4]> {
        let times: Vec<f64> =
            (0..points.max(2)).map(|k| k as f64 * self.period() / points.max(2) as f64).collect();
        let (q, qd, qdd) = self.sample(&times);
        (0..self.dof())
            .map(|j| {
                let col = q.column(j);
                [col.min(), col.max(), qd.column(j).amax(), qdd.column(j).amax()]
            })
            .collect()
    }
}

/// The identification criterion minimised by [`optimise_exciting_trajectory`].
#[derive(Debug, Clone, PartialEq)]
pub enum Criterion {
    /// cond(W) = sigma_max / sigma_min [1.164].
    Condition,
    /// cond(W diag(Z)) [1.165] with Z the a-priori magnitudes of the base parameters.
    ScaledCondition(Vec<f64>),
}

/// Options of [`optimise_exciting_trajectory`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationOptions {
    /// Number of harmonics L per joint. Default 5.
    pub harmonics: usize,
    /// Fundamental pulsation (rad/s). Default `2 pi / 10` (a 10 s period).
    pub omega: f64,
    /// Number of points per period at which the regressor is evaluated. Default 100.
    pub points: usize,
    /// Number of candidate trajectories evaluated after the initial ones. Default 200.
    pub iterations: usize,
    /// Number of random initial candidates. Default 10.
    pub initial: usize,
    /// Seed of the random search.
    pub seed: u64,
    /// Per-joint velocity limits (one value for all joints, or n values). Default 1.5 rad/s.
    pub velocity_limits: Vec<f64>,
    /// Per-joint acceleration limits (one value, or n). Default 4 rad/s^2.
    pub acceleration_limits: Vec<f64>,
    /// Distance kept from the joint limits (rad or m). Default 0.05.
    pub position_margin: f64,
    /// The criterion.
    pub criterion: Criterion,
}

impl Default for ExcitationOptions {
    fn default() -> Self {
        Self {
            harmonics: 5,
            omega: 2.0 * std::f64::consts::PI / 10.0,
            points: 100,
            iterations: 200,
            initial: 10,
            seed: 0xe8c1,
            velocity_limits: vec![1.5],
            acceleration_limits: vec![4.0],
            position_margin: 0.05,
            criterion: Criterion::Condition,
        }
    }
}

/// The result of [`optimise_exciting_trajectory`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitingTrajectory {
    /// The best trajectory (within the limits).
    pub trajectory: FourierTrajectory,
    /// Its criterion value.
    pub criterion: f64,
    /// The best criterion after each evaluation.
    pub history: Vec<f64>,
}

/// Random search for an exciting trajectory: random initial coefficient vectors, then a (1+1)
/// evolution strategy with the 1/5 success rule on the 2 n L coefficients. Every candidate is made
/// feasible by scaling each joint's harmonics so that its range (around the middle of the joint
/// limits, minus the margin), velocity and acceleration limits hold on a fine grid (with a 2 %
/// safety factor); the criterion is evaluated on the base regressor at `points` instants of one
/// period. Seeded and deterministic.
pub fn optimise_exciting_trajectory(
    robot: &Robot,
    base: &BaseParameters,
    options: &ExcitationOptions,
    mut progress: Option<&mut dyn FnMut(Progress)>,
) -> Result<ExcitingTrajectory, IdentificationError> {
    let n = robot.dof();
    if n == 0 {
        return Err(IdentificationError::NoJoints);
    }
    if base.dof != n {
        return Err(IdentificationError::Length {
            what: "the base parameters' joints".into(),
            expected: n,
            got: base.dof,
        });
    }
    if options.harmonics == 0 || options.points * n < base.count() {
        return Err(IdentificationError::Option {
            name: "harmonics/points",
            problem: format!(
                "need at least one harmonic and points * n >= {} base parameters",
                base.count()
            ),
        });
    }
    if let Criterion::ScaledCondition(z) = &options.criterion
        && z.len() != base.count()
    {
        return Err(IdentificationError::Length {
            what: "the a-priori magnitudes Z".into(),
            expected: base.count(),
            got: z.len(),
        });
    }
    let vmax = per_joint(&options.velocity_limits, n, "velocity_limits")?;
    let amax = per_joint(&options.acceleration_limits, n, "acceleration_limits")?;
    let mut centre = Vec::with_capacity(n);
    let mut half_range = Vec::with_capacity(n);
    for joint in robot.joints() {
        let (lo, hi) = match joint.limits {
            Some(l) => (l.lower, l.upper),
            None => (-std::f64::consts::PI, std::f64::consts::PI),
        };
        let h = 0.5 * (hi - lo) - options.position_margin;
        if h.is_nan() || h <= 0.0 {
            return Err(IdentificationError::Option {
                name: "position_margin",
                problem: format!(
                    "{} leaves no room within the limits of joint `{}`",
                    options.position_margin, joint.name
                ),
            });
        }
        centre.push(0.5 * (lo + hi));
        half_range.push(h);
    }
    let mut evaluator = Evaluator::new(robot, base, options)?;
    let l = options.harmonics;
    let dim = 2 * n * l;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let limits = Limits { centre, half_range, vmax, amax };
    let total = options.initial.max(1) + options.iterations;
    let mut history = Vec::with_capacity(total);
    let mut best: Option<(Vec<f64>, FourierTrajectory, f64)> = None;
    for k in 0..options.initial.max(1) {
        let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
        let traj = feasible(&x, options, &limits)?;
        let cost = evaluator.cost(&traj)?;
        if best.as_ref().is_none_or(|b| cost < b.2) {
            best = Some((x, traj, cost));
        }
        history.push(best.as_ref().map_or(f64::INFINITY, |b| b.2));
        if let Some(p) = progress.as_deref_mut() {
            p(Progress { stage: "exciting trajectory", done: k + 1, total });
        }
    }
    let Some((mut x_best, mut traj_best, mut cost_best)) = best else {
        return Err(IdentificationError::Option {
            name: "initial",
            problem: "no candidate".into(),
        });
    };
    let mut sigma = 0.3;
    for k in 0..options.iterations {
        let candidate: Vec<f64> =
            x_best.iter().map(|v| v + sigma * standard_normal(&mut rng)).collect();
        let traj = feasible(&candidate, options, &limits)?;
        let cost = evaluator.cost(&traj)?;
        if cost < cost_best {
            x_best = candidate;
            traj_best = traj;
            cost_best = cost;
            sigma *= 1.5;
        } else {
            sigma *= 1.5f64.powf(-0.25);
        }
        sigma = sigma.clamp(1e-4, 2.0);
        history.push(cost_best);
        if let Some(p) = progress.as_deref_mut() {
            p(Progress {
                stage: "exciting trajectory",
                done: options.initial.max(1) + k + 1,
                total,
            });
        }
    }
    Ok(ExcitingTrajectory { trajectory: traj_best, criterion: cost_best, history })
}

struct Limits {
    centre: Vec<f64>,
    half_range: Vec<f64>,
    vmax: Vec<f64>,
    amax: Vec<f64>,
}

fn per_joint(v: &[f64], n: usize, name: &'static str) -> Result<Vec<f64>, IdentificationError> {
    let out = match v.len() {
        1 => vec![v[0]; n],
        len if len == n => v.to_vec(),
        len => {
            return Err(IdentificationError::Length { what: name.into(), expected: n, got: len });
        }
    };
    if out.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(IdentificationError::Option { name, problem: "must be positive".into() });
    }
    Ok(out)
}

/// A Box-Muller standard normal.
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// The trajectory of coefficient vector x (a, then b, joint-major), scaled into the limits.
fn feasible(
    x: &[f64],
    options: &ExcitationOptions,
    limits: &Limits,
) -> Result<FourierTrajectory, IdentificationError> {
    let n = limits.centre.len();
    let l = options.harmonics;
    let mut a: Vec<Vec<f64>> = (0..n).map(|j| x[j * l..(j + 1) * l].to_vec()).collect();
    let mut b: Vec<Vec<f64>> = (0..n).map(|j| x[(n + j) * l..(n + j + 1) * l].to_vec()).collect();
    let raw = FourierTrajectory::new(options.omega, vec![0.0; n], a.clone(), b.clone())?;
    // A grid fine enough for the highest harmonic: 40 points per its period.
    let extrema = raw.extrema(40 * l);
    for j in 0..n {
        let [lo, hi, v, acc] = extrema[j];
        let amplitude = 0.5 * (hi - lo);
        let mut s: f64 = 0.98;
        if amplitude > 0.0 {
            s = s.min(0.98 * limits.half_range[j] / amplitude);
        }
        if v > 0.0 {
            s = s.min(0.98 * limits.vmax[j] / v);
        }
        if acc > 0.0 {
            s = s.min(0.98 * limits.amax[j] / acc);
        }
        for c in a[j].iter_mut().chain(b[j].iter_mut()) {
            *c *= s;
        }
    }
    // Centre each joint's motion in its range: q0 = centre - mid(min q, max q).
    let mut q0 = vec![0.0; n];
    let scaled = FourierTrajectory::new(options.omega, q0.clone(), a.clone(), b.clone())?;
    for (j, e) in scaled.extrema(40 * l).iter().enumerate() {
        q0[j] = limits.centre[j] - 0.5 * (e[0] + e[1]);
    }
    FourierTrajectory::new(options.omega, q0, a, b)
}

/// Evaluates the criterion on the base regressor (allocated once).
struct Evaluator<'a> {
    robot: &'a Robot,
    base: &'a BaseParameters,
    times: Vec<f64>,
    data: kinesight_robot::DynamicsData,
    w: DMatrix<f64>,
    stacked: DMatrix<f64>,
    scale: Option<Vec<f64>>,
}

impl<'a> Evaluator<'a> {
    fn new(
        robot: &'a Robot,
        base: &'a BaseParameters,
        options: &ExcitationOptions,
    ) -> Result<Self, IdentificationError> {
        let period = 2.0 * std::f64::consts::PI / options.omega;
        let times =
            (0..options.points).map(|k| k as f64 * period / options.points as f64).collect();
        let scale = match &options.criterion {
            Criterion::Condition => None,
            Criterion::ScaledCondition(z) => {
                if z.iter().any(|v| !v.is_finite()) {
                    return Err(IdentificationError::NonFinite { what: "Z".into() });
                }
                Some(z.clone())
            }
        };
        Ok(Self {
            robot,
            base,
            times,
            data: robot.dynamics_data(),
            w: robot.regressor_matrix(base.layout),
            stacked: DMatrix::zeros(options.points * robot.dof(), base.count()),
            scale,
        })
    }

    fn cost(&mut self, traj: &FourierTrajectory) -> Result<f64, IdentificationError> {
        let n = self.robot.dof();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (k, &t) in self.times.iter().enumerate() {
            traj.evaluate(t, &mut q, &mut qd, &mut qdd);
            self.robot.regressor(&q, &qd, &qdd, self.base.layout, &mut self.data, &mut self.w)?;
            for (c, &i) in self.base.kept.iter().enumerate() {
                let z = self.scale.as_ref().map_or(1.0, |z| z[c]);
                for r in 0..n {
                    self.stacked[(k * n + r, c)] = self.w[(r, i)] * z;
                }
            }
        }
        let s = self.stacked.clone().svd(false, false).singular_values;
        let (smax, smin) = (s.max(), s.min());
        Ok(if smin > 0.0 && smax.is_finite() { smax / smin } else { f64::INFINITY })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_are_analytic() {
        let t = FourierTrajectory::new(
            0.7,
            vec![0.1, -0.2],
            vec![vec![0.3, -0.1], vec![0.2, 0.05]],
            vec![vec![-0.2, 0.15], vec![0.1, -0.3]],
        )
        .unwrap();
        let (mut q, mut qd, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let (mut qp, mut qdp, mut qddp) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let (mut qm, mut qdm, mut qddm) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let h = 1e-5;
        t.evaluate(1.3, &mut q, &mut qd, &mut qdd);
        t.evaluate(1.3 + h, &mut qp, &mut qdp, &mut qddp);
        t.evaluate(1.3 - h, &mut qm, &mut qdm, &mut qddm);
        for j in 0..2 {
            assert!(((qp[j] - qm[j]) / (2.0 * h) - qd[j]).abs() < 1e-8);
            assert!(((qdp[j] - qdm[j]) / (2.0 * h) - qdd[j]).abs() < 1e-8);
        }
        assert!(FourierTrajectory::new(0.0, vec![0.0], vec![vec![1.0]], vec![vec![1.0]]).is_err());
        assert!(FourierTrajectory::new(1.0, vec![0.0], vec![vec![1.0]], vec![vec![]]).is_err());
    }
}
