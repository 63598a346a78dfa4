//! Task-space point-to-point motion (section 4.3): a straight-line translation
//! `P(t) = P_ini + r(t) (P_fin - P_ini)` [4.39] synchronised with a rotation, as two pseudo-joints
//! (translation distance D_t [4.35], rotation angle alpha) sharing one law r(t) of [`crate::ptp`].
//!
//! Orientation ([`Orientation`]):
//! * [`Orientation::ToolAxis`] (default): `R(t) = R_ini rot(u, r alpha)` [4.40], u and alpha from
//!   `R_ini^T R_fin` [4.36]-[4.38] (u in the end-effector frame);
//! * [`Orientation::BaseAxis`]: `R(t) = rot(u, r alpha) R_ini`, u from `R_fin R_ini^T` [4.42];
//! * [`Orientation::EulerZxz`]: `R(t) = rot(z, phi_ini + r dphi) rot(x, theta_ini + r dtheta)
//!   rot(z, psi_ini + r dpsi)` ([4.41] corrected: without the leading R_ini).
//!
//! [`axis_angle`] is the book's extraction [4.38] ([4.37] with n_z in its third row), with the
//! small-sine branches at alpha ~ 0 and alpha ~ pi (where the book's sign rule fails, the
//! largest diagonal component and the symmetric part are used).
//!
//! [`to_joint_space`] converts a line into a sampled joint trajectory through the robot's inverse
//! models (the closed-form RX-90 model when the robot has that structure, following one branch;
//! otherwise the numeric model seeded with the previous sample), checking joint limits,
//! singularities and branch jumps along the path and reporting each as an error with the path
//! parameter where it happens.

use kinesight_robot::dexterity::lowest_singular_value;
use kinesight_robot::igm::Rx90Igm;
use kinesight_robot::ik::{IkOptions, IkSolver};
use kinesight_robot::ikm::PseudoInverse;
use kinesight_robot::{Frame, Robot, RobotError};
use kinesight_spatial::{Pose, Rotation, Twist};
use nalgebra::{Translation3, Unit, Vector3, Vector6};
use std::f64::consts::PI;

use crate::error::{Result, TrajectoryError};
use crate::ptp::{KinematicLimits, MotionLaw, Profile};
use crate::sample::{JointSample, JointTrajectory};

/// The axis u (unit) and angle alpha in [0, pi] of a rotation, by [4.38]:
/// `C = (s_x + n_y + a_z - 1)/2`, `S = |(n_z - a_y, a_x - s_z, s_y - n_x)|/2`,
/// `alpha = atan2(S, C)`, `u = (n_z - a_y, a_x - s_z, s_y - n_x)/(2 S)`.
///
/// At alpha = 0 any axis works: (0, 0, 1) is returned. Near alpha = pi (S small, C < 0) the
/// book's diagonal identification `u_x² = (s_x - C)/(1 - C)` is used for the largest component
/// (taken positive, or with the sign of the antisymmetric part when it is still meaningful) and the
/// others come from the symmetric part, `u_x u_y = (n_x + s_y)/(2(1 - C))` etc.
pub fn axis_angle(r: &Rotation) -> (Vector3<f64>, f64) {
    let m = r.matrix();
    let (sx, sy, sz) = (m[(0, 0)], m[(1, 0)], m[(2, 0)]);
    let (nx, ny, nz) = (m[(0, 1)], m[(1, 1)], m[(2, 1)]);
    let (ax, ay, az) = (m[(0, 2)], m[(1, 2)], m[(2, 2)]);
    let w = Vector3::new(nz - ay, ax - sz, sy - nx);
    let c = 0.5 * (sx + ny + az - 1.0);
    let s = 0.5 * w.norm();
    let alpha = s.atan2(c);
    if s > 1e-6 || (c > 0.0 && s > 0.0) {
        // regular case, and small angles (the antisymmetric part is exact there)
        return (w / (2.0 * s), alpha);
    }
    if c > 0.0 {
        return (Vector3::z(), 0.0);
    }
    // alpha near pi: the symmetric part R + R^T = 2 (C I + (1 - C) u u^T)
    let k = 1.0 - c;
    let diag = [(sx - c) / k, (ny - c) / k, (az - c) / k];
    let i = (0..3).max_by(|&a, &b| diag[a].total_cmp(&diag[b])).unwrap_or(0);
    let ui = diag[i].max(0.0).sqrt();
    let sym = |a: usize, b: usize| (m[(a, b)] + m[(b, a)]) / (2.0 * k);
    let mut u = Vector3::zeros();
    u[i] = ui;
    for j in 0..3 {
        if j != i {
            u[j] = sym(i, j) / ui;
        }
    }
    // the sign: the antisymmetric part is 2 sin(alpha) u, still informative unless S = 0
    if w.dot(&u) < 0.0 {
        u = -u;
    }
    (u.normalize(), alpha)
}

/// `rot(u, alpha)` (Rodrigues), u normalised here.
pub fn rotation_about(u: &Vector3<f64>, alpha: f64) -> Rotation {
    match Unit::try_new(*u, 1e-300) {
        Some(axis) => Rotation::from_axis_angle(&axis, alpha),
        None => Rotation::identity(),
    }
}

/// The z-x-z Euler angles `(phi, theta, psi)` of `R = rot(z, phi) rot(x, theta) rot(z, psi)`,
/// theta in [0, pi]; at theta = 0 or pi (gimbal lock) psi is set to 0.
pub fn euler_zxz(r: &Rotation) -> [f64; 3] {
    let m = r.matrix();
    let theta = m[(2, 2)].clamp(-1.0, 1.0).acos();
    let st = theta.sin();
    if st.abs() < 1e-12 {
        // R = rot(z, phi ± psi): take psi = 0
        let phi = m[(1, 0)].atan2(m[(0, 0)]);
        return [phi, theta, 0.0];
    }
    [m[(0, 2)].atan2(-m[(1, 2)]), theta, m[(2, 0)].atan2(m[(2, 1)])]
}

/// `rot(z, phi) rot(x, theta) rot(z, psi)`.
pub fn from_euler_zxz([phi, theta, psi]: [f64; 3]) -> Rotation {
    Rotation::from_axis_angle(&Vector3::z_axis(), phi)
        * Rotation::from_axis_angle(&Vector3::x_axis(), theta)
        * Rotation::from_axis_angle(&Vector3::z_axis(), psi)
}

/// How the orientation is interpolated (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Orientation {
    /// One rotation about an axis fixed in the end-effector frame [4.36]-[4.40].
    #[default]
    ToolAxis,
    /// One rotation about an axis fixed in the base frame [4.42].
    BaseAxis,
    /// Linear interpolation of z-x-z Euler angles ([4.41], corrected).
    EulerZxz,
}

/// Translation and rotation limits of a Cartesian motion (speeds of the tool origin and the
/// tool's angular speed about the interpolation axis, or of each Euler angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianLimits {
    /// m/s, > 0.
    pub linear_velocity: f64,
    /// m/s², > 0.
    pub linear_acceleration: f64,
    /// rad/s, > 0.
    pub angular_velocity: f64,
    /// rad/s², > 0.
    pub angular_acceleration: f64,
    /// m/s³ and rad/s³, when jerk-limited laws are used.
    pub jerk: Option<(f64, f64)>,
}

/// A straight-line Cartesian motion with its orientation interpolation and law r(t).
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianLine {
    start: Pose,
    goal: Pose,
    translation: Vector3<f64>,
    axis: Vector3<f64>,
    angle: f64,
    euler_start: [f64; 3],
    euler_delta: [f64; 3],
    orientation: Orientation,
    law: MotionLaw,
}

/// A Cartesian sample: pose, twist and (for the axis interpolations) acceleration, all in the
/// base frame of the poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianSample {
    /// The pose.
    pub pose: Pose,
    /// `[v; omega]` [4.43].
    pub twist: Twist,
    /// `[a; omega_dot]` (for Euler-angle interpolation, the angular part is computed by finite
    /// differences of omega).
    pub acceleration: Vector6<f64>,
}

impl CartesianLine {
    /// The minimum-time line from `start` to `goal` with the given law kind: translation and
    /// rotation are two pseudo-joints `D = (D_t, alpha)` (or `(D_t, |dphi|, |dtheta|, |dpsi|)`
    /// for Euler angles) with limits `(linear, angular)`, synchronised by [`Profile::law`].
    pub fn new(
        start: &Pose,
        goal: &Pose,
        orientation: Orientation,
        profile: Profile,
        limits: &CartesianLimits,
    ) -> Result<Self> {
        for (what, p) in [("start pose", start), ("goal pose", goal)] {
            if let Some(index) = p.to_homogeneous().iter().position(|v| !v.is_finite()) {
                return Err(TrajectoryError::NonFinite { what, index, value: f64::NAN });
            }
        }
        let translation = goal.translation.vector - start.translation.vector;
        let (axis, angle) = match orientation {
            Orientation::ToolAxis => axis_angle(&(start.rotation.inverse() * goal.rotation)), // [4.37]
            Orientation::BaseAxis => axis_angle(&(goal.rotation * start.rotation.inverse())), // [4.42]
            Orientation::EulerZxz => (Vector3::z(), 0.0),
        };
        let euler_start = euler_zxz(&start.rotation);
        let euler_goal = euler_zxz(&goal.rotation);
        let euler_delta: [f64; 3] = std::array::from_fn(|k| euler_goal[k] - euler_start[k]);
        let mut d = vec![translation.norm()]; // [4.35]
        let lin = (limits.linear_velocity, limits.linear_acceleration, limits.jerk.map(|j| j.0));
        let ang = (limits.angular_velocity, limits.angular_acceleration, limits.jerk.map(|j| j.1));
        let mut l = vec![lin];
        match orientation {
            Orientation::EulerZxz => {
                for e in euler_delta {
                    d.push(e);
                    l.push(ang);
                }
            }
            _ => {
                d.push(angle);
                l.push(ang);
            }
        }
        let mut k =
            KinematicLimits::new(l.iter().map(|x| x.0).collect(), l.iter().map(|x| x.1).collect());
        if l.iter().all(|x| x.2.is_some()) {
            k = k.with_jerk(l.iter().map(|x| x.2.unwrap_or(1.0)).collect());
        }
        let law = profile.law(&d, &k)?;
        Ok(Self {
            start: *start,
            goal: *goal,
            translation,
            axis,
            angle,
            euler_start,
            euler_delta,
            orientation,
            law,
        })
    }

    /// The duration.
    pub fn duration(&self) -> f64 {
        self.law.duration()
    }

    /// The law r(t).
    pub fn law(&self) -> &MotionLaw {
        &self.law
    }

    /// The interpolation axis u and angle alpha (zero for Euler-angle interpolation).
    pub fn axis_angle(&self) -> (Vector3<f64>, f64) {
        (self.axis, self.angle)
    }

    /// The pose at path parameter `r` in [0, 1] (exactly the start at 0 and the goal at 1).
    pub fn pose_at(&self, r: f64) -> Pose {
        if r <= 0.0 {
            return self.start;
        }
        if r >= 1.0 {
            return self.goal;
        }
        let p = self.start.translation.vector + self.translation * r; // [4.39]
        let rotation = match self.orientation {
            Orientation::ToolAxis => {
                self.start.rotation * rotation_about(&self.axis, r * self.angle)
            } // [4.40]
            Orientation::BaseAxis => {
                rotation_about(&self.axis, r * self.angle) * self.start.rotation
            } // [4.42]
            Orientation::EulerZxz => from_euler_zxz(std::array::from_fn(|k| {
                self.euler_start[k] + r * self.euler_delta[k]
            })),
        };
        Pose::from_parts(Translation3::from(p), rotation)
    }

    /// The angular velocity for the path rate `rd` at `r` (base frame) [4.43].
    fn omega(&self, r: f64, rd: f64) -> Vector3<f64> {
        match self.orientation {
            // omega_E = u rd alpha, in R0: R_ini u rd alpha (rot(u, .) u = u)
            Orientation::ToolAxis => self.start.rotation * self.axis * (rd * self.angle),
            Orientation::BaseAxis => self.axis * (rd * self.angle),
            Orientation::EulerZxz => {
                let [phi, theta, _] = std::array::from_fn::<f64, 3, _>(|k| {
                    self.euler_start[k] + r * self.euler_delta[k]
                });
                let rz = Rotation::from_axis_angle(&Vector3::z_axis(), phi);
                let rx = Rotation::from_axis_angle(&Vector3::x_axis(), theta);
                let [dphi, dtheta, dpsi] = self.euler_delta.map(|d| d * rd);
                Vector3::z() * dphi + rz * Vector3::x() * dtheta + rz * rx * Vector3::z() * dpsi
            }
        }
    }

    /// Pose, twist and acceleration at time `t` (clamped to [0, T]).
    pub fn sample(&self, t: f64) -> CartesianSample {
        let [r, rd, rdd, _] = self.law.eval(t);
        let pose = self.pose_at(r);
        let omega = self.omega(r, rd);
        let alpha_dot = match self.orientation {
            Orientation::EulerZxz => {
                let h = 1e-6 * self.duration().max(1e-9);
                let [r2, rd2, ..] = self.law.eval(t + h);
                let [r1, rd1, ..] = self.law.eval(t - h);
                (self.omega(r2, rd2) - self.omega(r1, rd1)) / (2.0 * h)
            }
            _ => self.omega(r, rdd),
        };
        let v = self.translation * rd;
        let a = self.translation * rdd;
        CartesianSample {
            pose,
            twist: Vector6::new(v.x, v.y, v.z, omega.x, omega.y, omega.z),
            acceleration: Vector6::new(a.x, a.y, a.z, alpha_dot.x, alpha_dot.y, alpha_dot.z),
        }
    }
}

/// Options of [`to_joint_space`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPathOptions {
    /// Samples per second of the joint trajectory (and of the checks). Default 1000.
    pub rate: f64,
    /// The smallest singular value of the Jacobian accepted along the path (mixed units: m and
    /// rad, as ViSP and RTB use them). Default 1e-3.
    pub min_singular_value: f64,
    /// The largest joint increment between two samples (rad or m) before the solution is taken
    /// to have jumped branch. Default 0.2.
    pub max_joint_step: f64,
}

impl Default for JointPathOptions {
    fn default() -> Self {
        Self { rate: 1000.0, min_singular_value: 1e-3, max_joint_step: 0.2 }
    }
}

/// A joint trajectory known at evenly spaced samples (positions and velocities), interpolated
/// by cubic Hermite polynomials (C¹).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledJointTrajectory {
    dof: usize,
    period: f64,
    duration: f64,
    /// Sample times (the last one at exactly the duration).
    times: Vec<f64>,
    /// Positions, sample-major (`q[k * dof + j]`).
    q: Vec<f64>,
    /// Velocities, sample-major.
    qd: Vec<f64>,
}

impl SampledJointTrajectory {
    /// The number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Sample k: `(t, q, qdot)`.
    pub fn sample_at(&self, k: usize) -> Option<(f64, &[f64], &[f64])> {
        let t = *self.times.get(k)?;
        let n = self.dof;
        Some((t, &self.q[k * n..(k + 1) * n], &self.qd[k * n..(k + 1) * n]))
    }
}

impl JointTrajectory for SampledJointTrajectory {
    fn dof(&self) -> usize {
        self.dof
    }

    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample_into(&self, t: f64, out: &mut JointSample) {
        let n = self.dof;
        out.resize(n);
        if self.times.is_empty() {
            return;
        }
        let last = self.times.len() - 1;
        let t = t.clamp(0.0, self.duration);
        let k = ((t / self.period) as usize).min(last.saturating_sub(1));
        if last == 0 {
            for j in 0..n {
                out.set(j, [self.q[j], self.qd[j], 0.0, 0.0]);
            }
            return;
        }
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let h = t1 - t0;
        let s = ((t - t0) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        for j in 0..n {
            let (p0, p1) = (self.q[k * n + j], self.q[(k + 1) * n + j]);
            let (m0, m1) = (self.qd[k * n + j] * h, self.qd[(k + 1) * n + j] * h);
            // Hermite basis and derivatives
            let p = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
                + (s3 - 2.0 * s2 + s) * m0
                + (-2.0 * s3 + 3.0 * s2) * p1
                + (s3 - s2) * m1;
            let dp = (6.0 * s2 - 6.0 * s) * p0
                + (3.0 * s2 - 4.0 * s + 1.0) * m0
                + (-6.0 * s2 + 6.0 * s) * p1
                + (3.0 * s2 - 2.0 * s) * m1;
            let ddp = (12.0 * s - 6.0) * p0
                + (6.0 * s - 4.0) * m0
                + (-12.0 * s + 6.0) * p1
                + (6.0 * s - 2.0) * m1;
            let dddp = 12.0 * p0 + 6.0 * m0 - 12.0 * p1 + 6.0 * m1;
            let q = if s == 1.0 { p1 } else { p };
            out.set(j, [q, dp / h, ddp / (h * h), dddp / (h * h * h)]);
        }
    }
}

/// The inverse model used along a path.
enum Inverse {
    Rx90(Rx90Igm),
    Numeric(IkSolver),
}

/// Converts a Cartesian line into joint space: at every sample (at `options.rate`), the inverse
/// geometric model gives q (the RX-90 closed form on the branch of `q_start`, or the numeric model
/// seeded with the previous sample), and the inverse kinematic model q' = J^-1 [v; omega]
/// ([1.35], the pseudo-inverse when J is not square).
///
/// Errors, each with the path parameter r where it happens: [`TrajectoryError::JointLimitOnPath`]
/// (a joint leaves its limits), [`TrajectoryError::SingularOnPath`] (the lowest singular value of
/// J falls below `options.min_singular_value`, or the RX-90 wrist or shoulder is singular),
/// [`TrajectoryError::BranchJump`] (two samples more than `max_joint_step` apart), and
/// [`TrajectoryError::Unreachable`] (a pose outside the workspace, or a numeric solve that does
/// not converge).
pub fn to_joint_space(
    robot: &Robot,
    path: &CartesianLine,
    q_start: &[f64],
    options: &JointPathOptions,
) -> Result<SampledJointTrajectory> {
    robot.check_joints(q_start)?;
    if !(options.rate.is_finite() && options.rate > 0.0) {
        return Err(TrajectoryError::InvalidInput(format!(
            "sampling rate must be finite and > 0, got {}",
            options.rate
        )));
    }
    let n = robot.dof();
    let mut inverse = match Rx90Igm::new(robot) {
        Ok(igm) => Inverse::Rx90(igm),
        Err(_) => Inverse::Numeric(IkSolver::new(
            robot,
            IkOptions { enforce_limits: false, restarts: 0, ..IkOptions::default() },
        )),
    };
    let duration = path.duration();
    let steps = ((duration * options.rate).ceil() as usize).max(1);
    let period = duration / steps as f64;
    let mut data = robot.kinematics_data();
    let mut pinv = PseudoInverse::new(n);
    let mut q = q_start.to_vec();
    let mut previous = q_start.to_vec();
    let mut branch: Option<usize> = None;
    let mut out = SampledJointTrajectory {
        dof: n,
        period: if duration > 0.0 { period } else { 1.0 },
        duration,
        times: Vec::with_capacity(steps + 1),
        q: Vec::with_capacity((steps + 1) * n),
        qd: Vec::with_capacity((steps + 1) * n),
    };
    let mut qd = vec![0.0; n];
    for k in 0..=steps {
        let t = if k == steps { duration } else { k as f64 * period };
        let sample = path.sample(t);
        let r = path.law.eval(t)[0];
        match &mut inverse {
            Inverse::Rx90(igm) => {
                let solutions = igm.solve(&sample.pose, &previous)?;
                let b = match branch {
                    Some(b) => b,
                    None => {
                        // the branch of the start configuration: the reachable one nearest to it
                        let mut best = None;
                        for (i, br) in solutions.branches.iter().enumerate() {
                            if br.reachable {
                                let d: f64 =
                                    br.q.iter().zip(q_start).map(|(a, b)| (a - b).powi(2)).sum();
                                if best.is_none_or(|(_, bd)| d < bd) {
                                    best = Some((i, d));
                                }
                            }
                        }
                        let (i, _) = best.ok_or_else(|| {
                            TrajectoryError::Unreachable(format!(
                                "the start pose (r = {r:.6}) is outside the workspace"
                            ))
                        })?;
                        branch = Some(i);
                        i
                    }
                };
                let br = &solutions.branches[b];
                if !br.reachable {
                    return Err(TrajectoryError::Unreachable(format!(
                        "the path leaves the workspace at r = {r:.6}"
                    )));
                }
                if solutions.shoulder_singular || br.wrist_singular {
                    return Err(TrajectoryError::SingularOnPath {
                        r,
                        measure: if br.wrist_singular {
                            "wrist |S5|"
                        } else {
                            "shoulder Px²+Py²"
                        },
                        value: 0.0,
                        threshold: if br.wrist_singular {
                            igm.wrist_tolerance
                        } else {
                            igm.shoulder_tolerance
                        },
                    });
                }
                q.copy_from_slice(&br.q);
            }
            Inverse::Numeric(solver) => {
                q.copy_from_slice(&previous);
                match solver.solve(robot, &sample.pose, &mut q) {
                    Ok(_) => {}
                    Err(RobotError::NotConverged { residual, .. }) => {
                        return Err(TrajectoryError::Unreachable(format!(
                            "the numeric inverse model does not converge at r = {r:.6} (residual {residual:.3e})"
                        )));
                    }
                    Err(RobotError::Unreachable(m)) => {
                        return Err(TrajectoryError::Unreachable(format!("at r = {r:.6}: {m}")));
                    }
                    Err(e) => return Err(e.into()),
                }
            }
        }
        // joint limits
        for (j, joint) in robot.joints().iter().enumerate() {
            if let Some(l) = joint.limits
                && !l.contains(q[j])
            {
                return Err(TrajectoryError::JointLimitOnPath { joint: j, r, value: q[j] });
            }
        }
        // continuity
        if k > 0 {
            let jump = q.iter().zip(&previous).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            if jump > options.max_joint_step {
                return Err(TrajectoryError::BranchJump { r, jump });
            }
        }
        // singularity and joint velocities (world-frame Jacobian, world-frame twist)
        let jac = robot.jacobian(&q, &mut data, Frame::World)?;
        let sigma = lowest_singular_value(jac);
        if sigma < options.min_singular_value {
            return Err(TrajectoryError::SingularOnPath {
                r,
                measure: "lowest singular value of J",
                value: sigma,
                threshold: options.min_singular_value,
            });
        }
        pinv.compute(jac)?;
        pinv.apply(&sample.twist, &mut qd)?;
        out.times.push(t);
        out.q.extend_from_slice(&q);
        out.qd.extend_from_slice(&qd);
        previous.copy_from_slice(&q);
    }
    Ok(out)
}

/// Convenience: `rot(x, angle)`.
pub fn rot_x(angle: f64) -> Rotation {
    Rotation::from_axis_angle(&Vector3::x_axis(), angle)
}

/// The angle between two rotations (rad, in [0, pi]).
pub fn rotation_distance(a: &Rotation, b: &Rotation) -> f64 {
    axis_angle(&(a.inverse() * b)).1.clamp(0.0, PI)
}
