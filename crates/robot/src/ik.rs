//! The numeric inverse geometric model for any chain (section 1.2.3, "a numeric iterative
//! solution is the fallback"): damped least squares / Levenberg-Marquardt iterations of the
//! inverse differential model (section 1.3.2) on the pose error
//! `e = pose_error(target, current) = [t_d - t; theta_u(R_d R^T)]`, a world-frame 6-vector that
//! the world-frame Jacobian maps joint increments to (`e ~ J dq`).
//!
//! Step: `dq = J^T (J J^T + lambda I)^-1 e` (a 6x6 Cholesky solve, any n), or for n < 6 the equal
//! `(J^T J + lambda I)^-1 J^T e` (an n x n solve embedded in a 6x6 one), on the weighted error
//! `W e` and Jacobian `W J`. Joint limits are enforced by projection (a revolute joint that leaves
//! its range first tries the 2 pi-equivalent value, then is clamped). Seeded random restarts give
//! global convergence. [`IkSolver`] holds every buffer: solving allocates nothing.

use kinesight_spatial::{Pose, pose_error};
use nalgebra::{DVector, Matrix6, Matrix6xX, Vector6};
use std::f64::consts::{PI, TAU};

use crate::ikm::{j_jt, solve_spd};
use crate::{Frame, JointType, KinematicsData, Robot, RobotError};

/// How the damping lambda of the Levenberg-Marquardt step evolves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// A fixed lambda (damped least squares); every step is taken.
    Constant(f64),
    /// Marquardt's rule: a step that lowers the error is accepted and lambda is multiplied by
    /// `decrease`; one that does not is rejected and lambda multiplied by `increase`. The attempt
    /// stops as stalled when lambda would exceed `max`.
    Adaptive {
        /// Starting lambda.
        initial: f64,
        /// Floor of lambda.
        min: f64,
        /// Ceiling of lambda (stall).
        max: f64,
        /// Factor on a rejected step (> 1).
        increase: f64,
        /// Factor on an accepted step (< 1).
        decrease: f64,
    },
    /// Nielsen's gain-ratio rule (Madsen, Nielsen & Tingleff 2004): with
    /// `rho` = actual / predicted decrease of `|e|^2 / 2`, an accepted step (rho > 0) multiplies
    /// lambda by `max(1/3, 1 - (2 rho - 1)^3)`, a rejected one by `nu` (2, doubling at each
    /// consecutive rejection). The attempt stops as stalled when lambda would exceed `max`.
    GainRatio {
        /// Starting lambda.
        initial: f64,
        /// Floor of lambda.
        min: f64,
        /// Ceiling of lambda (stall).
        max: f64,
    },
    /// Sugihara's rule (2011, RTB's `ikine_LM` "sugihara"): `lambda = E + bias` with
    /// `E = e^T e / 2`; a step that does not lower the error is rejected and lambda multiplied
    /// by 10 until one does (stall after a factor 1e12).
    ErrorProportional {
        /// The constant part of lambda.
        bias: f64,
    },
}

impl Default for Damping {
    fn default() -> Self {
        Damping::GainRatio { initial: 1e-3, min: 1e-12, max: 1e8 }
    }
}

/// Options of [`IkSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Convergence when `||W e|| < tolerance` (m and rad stacked). Default 1e-10.
    pub tolerance: f64,
    /// Iterations (trial steps, accepted or not) per attempt. Default 200.
    pub max_iterations: usize,
    /// The damping strategy. Default [`Damping::GainRatio`] `{ initial: 1e-3, min: 1e-12, max: 1e8 }`.
    pub damping: Damping,
    /// Weights of the six error components `[x, y, z, rx, ry, rz]` (world frame); `[1, 1, 1, 0, 0,
    /// 0]` is a position-only task. Default all ones.
    pub weights: Vector6<f64>,
    /// Keep every iterate within the joint limits. Default true.
    pub enforce_limits: bool,
    /// The largest joint increment of one step (rad or m, infinity norm); larger steps are scaled
    /// down. Default 1.
    pub max_step: f64,
    /// Further attempts from random configurations (uniform within the limits, or in (-pi, pi]
    /// for a revolute joint without limits) when an attempt fails. Default 0.
    pub restarts: usize,
    /// Seed of the restart generator (the sequence restarts from it at every solve, so a solve is
    /// deterministic). Default 0x5EED.
    pub seed: u64,
    /// Reject targets farther from the first joint's frame than the chain's total reach with
    /// [`RobotError::Unreachable`] before iterating. Default true.
    pub check_reach: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 200,
            damping: Damping::default(),
            weights: Vector6::repeat(1.0),
            enforce_limits: true,
            max_step: 1.0,
            restarts: 0,
            seed: 0x5EED,
            check_reach: true,
        }
    }
}

impl IkOptions {
    /// The default options with a position-only task (weights `[1, 1, 1, 0, 0, 0]`).
    pub fn position_only() -> Self {
        Self { weights: Vector6::new(1.0, 1.0, 1.0, 0.0, 0.0, 0.0), ..Self::default() }
    }
}

/// What a successful solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// Iterations (trial steps) over all attempts.
    pub iterations: usize,
    /// Attempts made (1 + restarts used).
    pub attempts: usize,
    /// The final `||W e||`.
    pub residual: f64,
}

/// The numeric IGM workspace: options plus every n-sized buffer and a [`KinematicsData`], built
/// once per robot. [`IkSolver::solve`] then allocates nothing.
#[derive(Debug, Clone)]
pub struct IkSolver {
    /// The options (may be changed between solves).
    pub options: IkOptions,
    data: KinematicsData,
    q: DVector<f64>,
    trial: DVector<f64>,
    dq: DVector<f64>,
    best: DVector<f64>,
    best_residual: f64,
    /// The Jacobian with the columns of the joints blocked at a limit zeroed.
    active: Matrix6xX<f64>,
}

/// An attempt stops as stalled when its squared error fell by less than 0.1 % over this many
/// iterations.
const STALL_WINDOW: usize = 20;

impl IkSolver {
    /// A solver for `robot` with `options`.
    pub fn new(robot: &Robot, options: IkOptions) -> Self {
        let n = robot.dof();
        Self {
            options,
            data: robot.kinematics_data(),
            q: DVector::zeros(n),
            trial: DVector::zeros(n),
            dq: DVector::zeros(n),
            best: DVector::zeros(n),
            best_residual: f64::INFINITY,
            active: Matrix6xX::zeros(n),
        }
    }

    /// The best iterate of the last solve (the solution after a success) and its residual.
    pub fn best(&self) -> (&[f64], f64) {
        (self.best.as_slice(), self.best_residual)
    }

    /// Solves `world_from_tool(q) = target`, starting from `q` and writing the solution into it.
    ///
    /// On success `q` holds a configuration with `||W e|| < tolerance` (within the limits when
    /// they are enforced; the start is first projected into them). On failure `q` is unchanged
    /// and [`IkSolver::best`] gives the best iterate. Errors: [`RobotError::DofMismatch`] /
    /// [`RobotError::NonFinite`] on bad input, [`RobotError::Unreachable`] when the target is
    /// beyond the chain's reach (see [`IkOptions::check_reach`]), [`RobotError::NotConverged`]
    /// (with the best residual) otherwise.
    pub fn solve(
        &mut self,
        robot: &Robot,
        target: &Pose,
        q: &mut [f64],
    ) -> Result<IkReport, RobotError> {
        robot.check_joints(q)?;
        robot.check_data(&self.data)?;
        if self.q.len() != robot.dof() {
            return Err(RobotError::DofMismatch { expected: self.q.len(), got: robot.dof() });
        }
        if !target.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(RobotError::NonFinite { what: "target pose" });
        }
        let o = self.options;
        let tolerance_ok = o.tolerance > 0.0 && o.tolerance.is_finite();
        if !tolerance_ok || !o.weights.iter().all(|w| w.is_finite() && *w >= 0.0) {
            return Err(RobotError::NonFinite { what: "IK options (tolerance > 0, weights >= 0)" });
        }
        if o.check_reach && o.weights.fixed_rows::<3>(0).iter().all(|w| *w > 0.0) {
            self.check_reach(robot, target)?;
        }
        self.best_residual = f64::INFINITY;
        let mut rng = SplitMix64(o.seed);
        let mut iterations = 0;
        self.q.as_mut_slice().copy_from_slice(q);
        if o.enforce_limits {
            project(robot, self.q.as_mut_slice());
        }
        let mut last_reason = "maximum iterations reached";
        for attempt in 0..=o.restarts {
            if attempt > 0 {
                random_configuration(robot, &mut rng, self.q.as_mut_slice());
            }
            let (converged, used, reason) = self.attempt(robot, target)?;
            iterations += used;
            if converged {
                q.copy_from_slice(self.best.as_slice());
                return Ok(IkReport {
                    iterations,
                    attempts: attempt + 1,
                    residual: self.best_residual,
                });
            }
            last_reason = reason;
        }
        Err(RobotError::NotConverged {
            residual: self.best_residual,
            iterations,
            reason: last_reason,
        })
    }

    /// One attempt from `self.q`: (converged, iterations, reason of failure).
    fn attempt(
        &mut self,
        robot: &Robot,
        target: &Pose,
    ) -> Result<(bool, usize, &'static str), RobotError> {
        let o = self.options;
        // GainRatio's growth factor, ErrorProportional's factor after rejected steps
        let (mut nu, mut boost) = (2.0, 1.0);
        let mut e = self.error(robot, target, false)?;
        let mut norm2 = e.norm_squared();
        self.note_best(norm2.sqrt());
        let mut lambda = match o.damping {
            Damping::Constant(l) => l,
            Damping::Adaptive { initial, .. } | Damping::GainRatio { initial, .. } => initial,
            Damping::ErrorProportional { bias } => 0.5 * norm2 + bias,
        };
        // whether data.jacobian is the (weighted) Jacobian of self.q
        let mut jacobian_fresh = false;
        let mut window_start = norm2;
        for it in 0..o.max_iterations {
            if norm2.sqrt() < o.tolerance {
                return Ok((true, it, ""));
            }
            if !jacobian_fresh {
                // the link poses in self.data are those of self.q (its FK was the last one run)
                robot.jacobian_from_poses(&mut self.data, Frame::Tool, Frame::World)?;
                for (r, w) in o.weights.iter().enumerate() {
                    if *w != 1.0 {
                        self.data.jacobian.row_mut(r).scale_mut(*w);
                    }
                }
                jacobian_fresh = true;
            }
            let mut trial = None;
            if self.step(robot, &e, lambda) {
                let big = self.dq.amax();
                if big > o.max_step {
                    self.dq *= o.max_step / big;
                }
                self.trial.copy_from(&self.q);
                self.trial += &self.dq;
                if o.enforce_limits {
                    project(robot, self.trial.as_mut_slice());
                }
                let trial_e = self.error(robot, target, true)?;
                trial = Some((trial_e, trial_e.norm_squared()));
            }
            let better = trial.is_some_and(|(_, n2)| n2 < norm2);
            const STALLED: &str = "stalled: damping at its maximum";
            match o.damping {
                Damping::Constant(_) => {}
                Damping::Adaptive { min, max, increase, decrease, .. } => {
                    if better {
                        lambda = (lambda * decrease).max(min);
                    } else {
                        lambda *= increase;
                        if lambda > max {
                            return Ok((false, it + 1, STALLED));
                        }
                    }
                }
                Damping::GainRatio { min, max, .. } => {
                    let rho = match trial {
                        Some((_, trial_norm2)) if better => {
                            // predicted decrease of |e|^2 / 2 for the step h actually taken
                            // (after scaling and projection): (J h).e - |J h|^2 / 2
                            self.dq.copy_from(&self.trial);
                            self.dq -= &self.q;
                            let jh = &self.data.jacobian * &self.dq;
                            let predicted = jh.dot(&e) - 0.5 * jh.norm_squared();
                            let actual = 0.5 * (norm2 - trial_norm2);
                            if predicted > 0.0 { actual / predicted } else { 0.0 }
                        }
                        _ => 0.0,
                    };
                    if rho > 0.0 {
                        lambda =
                            (lambda * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3))).max(min);
                        nu = 2.0;
                    } else {
                        lambda *= nu;
                        nu *= 2.0;
                        if lambda > max {
                            return Ok((false, it + 1, STALLED));
                        }
                    }
                }
                Damping::ErrorProportional { bias } => {
                    if better {
                        boost = 1.0;
                        lambda = 0.5 * trial.map_or(norm2, |(_, n2)| n2) + bias;
                    } else {
                        boost *= 10.0;
                        if boost > 1e12 {
                            return Ok((false, it + 1, STALLED));
                        }
                        lambda = (0.5 * norm2 + bias) * boost;
                    }
                }
            }
            match trial {
                Some((trial_e, trial_norm2))
                    if better || matches!(o.damping, Damping::Constant(_)) =>
                {
                    // accept: self.data now holds the link poses of the new self.q
                    std::mem::swap(&mut self.q, &mut self.trial);
                    e = trial_e;
                    norm2 = trial_norm2;
                    self.note_best(norm2.sqrt());
                    jacobian_fresh = false;
                }
                // a constant lambda that leaves J J^T + lambda I singular
                None if matches!(o.damping, Damping::Constant(_)) => {
                    return Ok((false, it + 1, "stalled: J J^T + lambda I is singular"));
                }
                // rejected: the Jacobian of self.q is still in data.jacobian, only the link poses
                // are the trial's, and they are not needed until the next accepted step
                _ => {}
            }
            if (it + 1) % STALL_WINDOW == 0 {
                if norm2 > 0.999 * window_start {
                    return Ok((false, it + 1, "stalled: the error no longer decreases"));
                }
                window_start = norm2;
            }
        }
        Ok((norm2.sqrt() < o.tolerance, o.max_iterations, "maximum iterations reached"))
    }

    /// The step `self.dq` from `self.q` for the error `e`: the LM step, with limits enforced on
    /// the joints that the step would push past a limit they already sit on removed from the
    /// problem (their Jacobian column zeroed, a simple active set), so that the other joints
    /// still reduce the error fully instead of the projection cancelling part of the step.
    fn step(&mut self, robot: &Robot, e: &Vector6<f64>, lambda: f64) -> bool {
        if !self.options.enforce_limits {
            return lm_step(&self.data.jacobian, e, lambda, &mut self.dq);
        }
        self.active.copy_from(&self.data.jacobian);
        for _ in 0..=robot.dof() {
            if !lm_step(&self.active, e, lambda, &mut self.dq) {
                return false;
            }
            let mut blocked = false;
            for (k, joint) in robot.joints().iter().enumerate() {
                let Some(l) = joint.limits else { continue };
                // a revolute joint with a range of 2 pi or more wraps instead of blocking
                if joint.joint_type == JointType::Revolute && l.upper - l.lower >= TAU {
                    continue;
                }
                let (v, d) = (self.q[k], self.dq[k]);
                if ((v <= l.lower && d < 0.0) || (v >= l.upper && d > 0.0))
                    && self.active.column(k).iter().any(|x| *x != 0.0)
                {
                    self.active.column_mut(k).fill(0.0);
                    blocked = true;
                }
            }
            if !blocked {
                break;
            }
        }
        true
    }

    /// The weighted error of `self.q` (or of `self.trial`); runs the forward model.
    fn error(
        &mut self,
        robot: &Robot,
        target: &Pose,
        of_trial: bool,
    ) -> Result<Vector6<f64>, RobotError> {
        let q = if of_trial { self.trial.as_slice() } else { self.q.as_slice() };
        let pose = robot.forward_kinematics(q, &mut self.data)?;
        Ok(pose_error(target, pose).component_mul(&self.options.weights))
    }

    fn note_best(&mut self, residual: f64) {
        if residual < self.best_residual {
            self.best_residual = residual;
            self.best.copy_from(&self.q);
        }
    }

    /// [`RobotError::Unreachable`] when the target position is farther from the origin of frame 1
    /// (fixed for a revolute joint 1) than the sum of the distances between consecutive frame
    /// origins and the tool offset. Skipped when a prismatic joint has no limits.
    fn check_reach(&self, robot: &Robot, target: &Pose) -> Result<(), RobotError> {
        let joints = robot.joints();
        let Some(first) = joints.first() else {
            return Ok(());
        };
        if first.joint_type != JointType::Revolute {
            return Ok(());
        }
        // |O_{k+1} - O_k| for joints 2..n (frame 1's origin is fixed), then the tool offset
        let mut reach = robot.tool.translation.vector.norm();
        for joint in &joints[1..] {
            let placement = joint.placement();
            let axis = placement.rotation * nalgebra::Vector3::z();
            let offset = placement.translation.vector;
            reach += match joint.joint_type {
                JointType::Revolute => (offset + axis * joint.r).norm(),
                JointType::Prismatic => match joint.limits {
                    Some(l) => {
                        offset.norm() + (l.lower + joint.r).abs().max((l.upper + joint.r).abs())
                    }
                    None => return Ok(()),
                },
            };
        }
        // origin of frame 1: Z * placement_1 * Trans(z, r1), independent of q1 (revolute)
        let o1 = robot.base * first.transform(0.0);
        let distance = (target.translation.vector - o1.translation.vector).norm();
        if distance > reach * (1.0 + 1e-9) + 1e-12 {
            return Err(RobotError::Unreachable(format!(
                "the target is {distance:.4} m from the first joint frame, beyond the chain's reach of {reach:.4} m"
            )));
        }
        Ok(())
    }
}

/// The Levenberg-Marquardt step into `dq`; false when the system is not positive definite.
fn lm_step(j: &Matrix6xX<f64>, e: &Vector6<f64>, lambda: f64, dq: &mut DVector<f64>) -> bool {
    let n = j.ncols();
    if n >= 6 {
        // dq = J^T (J J^T + lambda I)^-1 e
        let a = j_jt(j) + Matrix6::identity() * lambda;
        let Some(y) = solve_spd(a, e) else {
            return false;
        };
        dq.gemv_tr(1.0, j, &y, 0.0);
    } else {
        // dq = (J^T J + lambda I)^-1 J^T e, the n x n system in the top-left of a 6x6 one
        let mut a = Matrix6::identity();
        let mut g = Vector6::zeros();
        for r in 0..n {
            g[r] = j.column(r).dot(e);
            for c in 0..n {
                a[(r, c)] = j.column(r).dot(&j.column(c)) + if r == c { lambda } else { 0.0 };
            }
        }
        let Some(x) = solve_spd(a, &g) else {
            return false;
        };
        dq.copy_from(&x.rows(0, n));
    }
    dq.iter().all(|v| v.is_finite())
}

/// Projects `q` into the joint limits: a revolute joint outside its range takes the 2 pi-equivalent
/// value when that is inside, and is clamped otherwise.
fn project(robot: &Robot, q: &mut [f64]) {
    for (joint, v) in robot.joints().iter().zip(q.iter_mut()) {
        let Some(l) = joint.limits else { continue };
        if l.contains(*v) {
            continue;
        }
        if joint.joint_type == JointType::Revolute {
            let shifted = if *v > l.upper { *v - TAU } else { *v + TAU };
            if l.contains(shifted) {
                *v = shifted;
                continue;
            }
        }
        *v = v.clamp(l.lower, l.upper);
    }
}

/// A random configuration: uniform within the limits, uniform in (-pi, pi] for a revolute joint
/// without limits, unchanged for a prismatic joint without limits.
fn random_configuration(robot: &Robot, rng: &mut SplitMix64, q: &mut [f64]) {
    for (joint, v) in robot.joints().iter().zip(q.iter_mut()) {
        match (joint.limits, joint.joint_type) {
            (Some(l), _) => *v = l.lower + (l.upper - l.lower) * rng.next_f64(),
            (None, JointType::Revolute) => *v = -PI + TAU * rng.next_f64(),
            (None, JointType::Prismatic) => {}
        }
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny seeded generator for the restarts, so the crate
/// needs no random-number dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}
