//! Closed-form inverse geometric models (section 1.2.3): the RX-90 family by Paul's method
//! (Example 1.3, with the corrected sign of S2).
//!
//! [`Rx90Igm`] checks once that a [`Robot`] has the structure of Table 1.1 (six revolute joints,
//! alpha = (0, pi/2, 0, -pi/2, pi/2, -pi/2), every d and r zero except d3 = D3 and r4 = RL4, zero
//! offsets), then [`Rx90Igm::solve`] returns all 8 branches (2 theta1 x 2 elbow signs eps x 2 wrist
//! flips) of a target pose, without allocating.
//!
//! Branch `k` has posture `(k >> 2, (k >> 1) & 1, k & 1)` = (theta1 or theta1 + pi, eps = +1 or
//! -1, theta4 or theta4 + pi); see [`Posture`].

use kinesight_spatial::{Pose, sin_cos};
use std::f64::consts::{PI, TAU};

use crate::{JointType, Limits, Robot, RobotError};

/// Number of branches of the RX-90 inverse geometric model (2 x 2 x 2, Example 1.3).
pub const RX90_BRANCHES: usize = 8;

/// Which of the 8 RX-90 branches a solution is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Posture {
    /// `false`: theta1 = atan2(Py, Px); `true`: theta1' = theta1 + pi.
    pub shoulder_flipped: bool,
    /// The sign eps of the type-2 solution for theta2 (+1 or -1).
    pub eps: i8,
    /// `false`: theta4 = atan2(...); `true`: theta4' = theta4 + pi (then theta5' = -theta5,
    /// theta6' = theta6 + pi).
    pub wrist_flipped: bool,
}

impl Posture {
    /// The posture of branch `index` (0..8): bit 2 the shoulder, bit 1 eps (0: +1), bit 0 the wrist.
    pub fn of_branch(index: usize) -> Self {
        Self {
            shoulder_flipped: index & 4 != 0,
            eps: if index & 2 == 0 { 1 } else { -1 },
            wrist_flipped: index & 1 != 0,
        }
    }

    /// The branch index of this posture (the inverse of [`Posture::of_branch`]).
    pub fn branch(&self) -> usize {
        (usize::from(self.shoulder_flipped) << 2)
            | (usize::from(self.eps < 0) << 1)
            | usize::from(self.wrist_flipped)
    }
}

/// One branch of the closed-form IGM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IgmBranch {
    /// The joint values. Each angle is the 2 pi-representative closest to the reference
    /// configuration given to [`Rx90Igm::solve`] among those within the joint's limits (or closest
    /// overall when none is). Meaningless when `reachable` is false.
    pub q: [f64; 6],
    /// Whether this branch exists (the discriminant X^2 + Y^2 - Z^2 of the theta2 equation is not
    /// negative).
    pub reachable: bool,
    /// Whether `q` lies within every joint limit.
    pub within_limits: bool,
    /// Whether |S5| fell below the wrist tolerance: theta4 is then the reference's (or it plus pi)
    /// and only theta4 +- theta6 is determined by the pose.
    pub wrist_singular: bool,
}

impl IgmBranch {
    /// Reachable and within limits.
    #[inline]
    pub fn is_valid(&self) -> bool {
        self.reachable && self.within_limits
    }
}

/// All 8 branches of the RX-90 IGM for one target (index = [`Posture::branch`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IgmSolutions {
    /// The branches, indexed as [`Posture::of_branch`].
    pub branches: [IgmBranch; RX90_BRANCHES],
    /// Whether the wrist centre lay on z0 (Px^2 + Py^2 below the shoulder tolerance): theta1 is then
    /// the reference's (or it plus pi).
    pub shoulder_singular: bool,
}

impl IgmSolutions {
    /// The number of reachable branches (8, or 0 outside the workspace).
    pub fn reachable_count(&self) -> usize {
        self.branches.iter().filter(|b| b.reachable).count()
    }

    /// The number of branches that are reachable and within the joint limits.
    pub fn valid_count(&self) -> usize {
        self.branches.iter().filter(|b| b.is_valid()).count()
    }

    /// The valid branches (reachable, within limits), with their indices.
    pub fn valid(&self) -> impl Iterator<Item = (usize, &[f64; 6])> {
        self.branches.iter().enumerate().filter(|(_, b)| b.is_valid()).map(|(i, b)| (i, &b.q))
    }

    /// The index of the valid branch closest to `q` (Euclidean joint distance), if any.
    pub fn nearest(&self, q: &[f64]) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, qi) in self.valid() {
            let d: f64 = qi.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum();
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best.map(|(i, _)| i)
    }
}

/// The closed-form IGM of an RX-90-type arm (Example 1.3, Paul's method), built once per robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Rx90Igm {
    d3: f64,
    rl4: f64,
    base_inverse: Pose,
    tool_inverse: Pose,
    limits: [Option<Limits>; 6],
    /// Px^2 + Py^2 (m^2) below which the wrist centre is taken to lie on z0 (shoulder singularity).
    /// Default 1e-12 (1 um).
    pub shoulder_tolerance: f64,
    /// |S5| below which the wrist is taken as singular (axes 4 and 6 aligned). Default 1e-10.
    pub wrist_tolerance: f64,
}

/// Table 1.1: the alpha of each joint.
const ALPHA: [f64; 6] = [0.0, PI / 2.0, 0.0, -PI / 2.0, PI / 2.0, -PI / 2.0];
/// Tolerance on the Table 1.1 parameters when checking a robot's structure.
const STRUCTURE_TOLERANCE: f64 = 1e-9;

impl Rx90Igm {
    /// Checks that `robot` has the RX-90 structure of Table 1.1 and reads D3 = d3 and RL4 = r4 from
    /// it; the base and tool frames Z and E may be anything ([1.11]). Returns
    /// [`RobotError::Structure`] naming the first parameter that differs.
    pub fn new(robot: &Robot) -> Result<Self, RobotError> {
        if robot.dof() != 6 {
            return Err(RobotError::Structure(format!(
                "the RX-90 model needs 6 joints, `{}` has {}",
                robot.name,
                robot.dof()
            )));
        }
        let mut d3 = 0.0;
        let mut rl4 = 0.0;
        let mut limits = [None; 6];
        for (k, joint) in robot.joints().iter().enumerate() {
            let j = k + 1;
            if joint.joint_type != JointType::Revolute {
                return Err(RobotError::Structure(format!("joint {j} is not revolute")));
            }
            let p = joint.mdh.ok_or_else(|| {
                RobotError::Structure(format!(
                    "joint {j} has no Khalil-Kleinfinger parameters (built from a general placement)"
                ))
            })?;
            let differs = |name: &str, value: f64, expected: f64| {
                if (value - expected).abs() > STRUCTURE_TOLERANCE {
                    Err(RobotError::Structure(format!(
                        "joint {j}: {name} = {value} where Table 1.1 has {expected}"
                    )))
                } else {
                    Ok(())
                }
            };
            differs("beta", p.beta, 0.0)?;
            differs("alpha", p.alpha, ALPHA[k])?;
            differs("theta (offset)", p.theta, 0.0)?;
            if j == 3 {
                d3 = p.d;
            } else {
                differs("d", p.d, 0.0)?;
            }
            if j == 4 {
                rl4 = p.r;
            } else {
                differs("r", p.r, 0.0)?;
            }
            limits[k] = joint.limits;
        }
        if d3 == 0.0 || rl4 == 0.0 || !d3.is_finite() || !rl4.is_finite() {
            return Err(RobotError::Structure(format!(
                "D3 = d3 = {d3} and RL4 = r4 = {rl4} must both be non-zero"
            )));
        }
        Ok(Self {
            d3,
            rl4,
            base_inverse: robot.base.inverse(),
            tool_inverse: robot.tool.inverse(),
            limits,
            shoulder_tolerance: 1e-12,
            wrist_tolerance: 1e-10,
        })
    }

    /// D3 (d3 of Table 1.1), m.
    pub fn d3(&self) -> f64 {
        self.d3
    }

    /// RL4 (r4 of Table 1.1), m.
    pub fn rl4(&self) -> f64 {
        self.rl4
    }

    /// All 8 branches for the target `world_from_tool` (Example 1.3 on 0T6 = Z^-1 U E^-1, [1.11]).
    ///
    /// `reference` (6 values, e.g. the current configuration) supplies theta1 at the shoulder
    /// singularity and theta4 at the wrist singularity, and picks each angle's 2 pi-representative
    /// (see [`IgmBranch::q`]). Errors only on bad input (wrong length, non-finite values); an
    /// unreachable target gives branches with `reachable == false`. Allocates nothing.
    pub fn solve(
        &self,
        world_from_tool: &Pose,
        reference: &[f64],
    ) -> Result<IgmSolutions, RobotError> {
        if reference.len() != 6 {
            return Err(RobotError::DofMismatch { expected: 6, got: reference.len() });
        }
        if !reference.iter().all(|v| v.is_finite()) {
            return Err(RobotError::NonFinite { what: "reference joint vector" });
        }
        let t = world_from_tool.to_homogeneous();
        if !t.iter().all(|v| v.is_finite()) {
            return Err(RobotError::NonFinite { what: "target pose" });
        }
        // [1.11]: 0T6 = Z^-1 fTE^d E^-1
        let u0 = self.base_inverse * world_from_tool * self.tool_inverse;
        let m = u0.rotation.matrix();
        let (sx, sy, sz) = (m[(0, 0)], m[(1, 0)], m[(2, 0)]);
        let (nx, ny, nz) = (m[(0, 1)], m[(1, 1)], m[(2, 1)]);
        let (ax, ay, az) = (m[(0, 2)], m[(1, 2)], m[(2, 2)]);
        let p = u0.translation.vector;
        let (px, py, pz) = (p.x, p.y, p.z);
        let (d3, rl4) = (self.d3, self.rl4);
        // atan2 is invariant to a positive scale: divide by RL4 through its sign only.
        let rl4_sign = rl4.signum();

        let unreachable = IgmBranch {
            q: [0.0; 6],
            reachable: false,
            within_limits: false,
            wrist_singular: false,
        };
        let mut out = IgmSolutions {
            branches: [unreachable; RX90_BRANCHES],
            shoulder_singular: px * px + py * py < self.shoulder_tolerance,
        };
        // theta1 = atan2(Py, Px) and its sine and cosine (no trigonometric call)
        let (theta1_base, s1_base, c1_base) = if out.shoulder_singular {
            let (s, c) = sin_cos(reference[0]);
            (reference[0], s, c)
        } else {
            let r = (px * px + py * py).sqrt();
            (py.atan2(px), py / r, px / r)
        };
        let u_base = c1_base * ax + s1_base * ay;
        let w_base = s1_base * ax - c1_base * ay;
        let (us_base, ws_base) = (c1_base * sx + s1_base * sy, s1_base * sx - c1_base * sy);
        let (un_base, wn_base) = (c1_base * nx + s1_base * ny, s1_base * nx - c1_base * ny);
        for shoulder in 0..2 {
            // theta1' = theta1 + pi: S1 and C1 change sign, and so do every C1 (.) + S1 (.)
            let sign1 = if shoulder == 0 { 1.0 } else { -1.0 };
            let theta1 = theta1_base + PI * shoulder as f64;
            let b1 = sign1 * (px * c1_base + py * s1_base);
            let (u, w) = (sign1 * u_base, sign1 * w_base);
            let (us, ws) = (sign1 * us_base, sign1 * ws_base);
            let (un, wn) = (sign1 * un_base, sign1 * wn_base);
            // type 2: X S2 + Y C2 = Z
            let x = -2.0 * pz * d3;
            let y = -2.0 * b1 * d3;
            let z = rl4 * rl4 - d3 * d3 - pz * pz - b1 * b1;
            let x2y2 = x * x + y * y;
            let scale = x2y2.max(z * z).max(f64::MIN_POSITIVE);
            let mut discriminant = x2y2 - z * z;
            if discriminant < 0.0 {
                if discriminant > -1e-12 * scale {
                    discriminant = 0.0; // on the workspace boundary, to rounding
                } else {
                    continue; // no real theta2: both eps branches of this theta1 are unreachable
                }
            }
            let root = discriminant.sqrt();
            for (e, eps) in [1.0, -1.0].into_iter().enumerate() {
                let (s2, c2) = if x2y2 <= 1e-24 * (d3 * d3 * d3 * d3) {
                    // Pz = B1 = 0: wrist centre on the shoulder; theta2 free when Z = 0 (D3 = RL4).
                    if z.abs() > 1e-12 * rl4 * rl4 {
                        continue;
                    }
                    sin_cos(reference[1])
                } else {
                    // Example 1.3 with the corrected sign of S2 (errata: +eps Y, not -eps Y)
                    ((x * z + eps * y * root) / x2y2, (y * z - eps * x * root) / x2y2)
                };
                let theta2 = s2.atan2(c2);
                // S3 RL4 = -Pz S2 - B1 C2 + D3, C3 RL4 = -B1 S2 + Pz C2
                let n3 = rl4_sign * (-pz * s2 - b1 * c2 + d3);
                let d3c = rl4_sign * (-b1 * s2 + pz * c2);
                let theta3 = n3.atan2(d3c);
                let h3 = (n3 * n3 + d3c * d3c).sqrt();
                let (s3, c3) = (n3 / h3, d3c / h3);
                let (s23, c23) = (s2 * c3 + c2 * s3, c2 * c3 - s2 * s3);
                // theta4 = atan2(S1 ax - C1 ay, -C23 (C1 ax + S1 ay) - S23 az) = atan2(S4 S5, C4 S5)
                let num4 = w;
                let den4 = -c23 * u - s23 * az;
                let h4 = (num4 * num4 + den4 * den4).sqrt();
                let wrist_singular = h4 < self.wrist_tolerance;
                let (theta4, s4, c4) = if wrist_singular {
                    let (s, c) = sin_cos(reference[3]);
                    (reference[3], s, c)
                } else {
                    (num4.atan2(den4), num4 / h4, den4 / h4)
                };
                let s5 = -c4 * (c23 * u + s23 * az) + s4 * w;
                let c5 = -s23 * u + c23 * az;
                let theta5 = s5.atan2(c5);
                let s6 = -c4 * ws - s4 * (c23 * us + s23 * sz);
                let c6 = -c4 * wn - s4 * (c23 * un + s23 * nz);
                let theta6 = s6.atan2(c6);
                // theta4' = theta4 + pi, theta5' = -theta5, theta6' = theta6 + pi
                let wrists = [[theta4, theta5, theta6], [theta4 + PI, -theta5, theta6 + PI]];
                for (wrist, [t4, t5, t6]) in wrists.into_iter().enumerate() {
                    let raw = [theta1, theta2, theta3, t4, t5, t6];
                    let mut q = [0.0; 6];
                    let mut within_limits = true;
                    for k in 0..6 {
                        let (v, ok) = representative(raw[k], reference[k], self.limits[k]);
                        q[k] = v;
                        within_limits &= ok;
                    }
                    out.branches[shoulder * 4 + e * 2 + wrist] =
                        IgmBranch { q, reachable: true, within_limits, wrist_singular };
                }
            }
        }
        Ok(out)
    }

    /// The valid branch (reachable, within limits) closest to `current`: a convenience form of
    /// [`Rx90Igm::solve`] and [`IgmSolutions::nearest`]. [`RobotError::Unreachable`] when no branch
    /// exists or none is within the joint limits.
    pub fn solve_nearest(
        &self,
        world_from_tool: &Pose,
        current: &[f64],
    ) -> Result<[f64; 6], RobotError> {
        let solutions = self.solve(world_from_tool, current)?;
        match solutions.nearest(current) {
            Some(i) => Ok(solutions.branches[i].q),
            None if solutions.reachable_count() == 0 => Err(RobotError::Unreachable(
                "the wrist centre is outside the RX-90 workspace (X^2 + Y^2 - Z^2 < 0)".into(),
            )),
            None => Err(RobotError::Unreachable(format!(
                "all {} branches violate the joint limits",
                solutions.reachable_count()
            ))),
        }
    }
}

/// The 2 pi-representative of `angle` closest to `reference` among those within `limits` (or
/// closest overall when none is, then `false`).
fn representative(angle: f64, reference: f64, limits: Option<Limits>) -> (f64, bool) {
    // closest to the reference overall
    let closest = angle + TAU * round((reference - angle) * (1.0 / TAU));
    let Some(l) = limits else {
        return (closest, true);
    };
    if l.contains(closest) {
        return (closest, true);
    }
    // otherwise the nearest ones on either side
    let mut best: Option<f64> = None;
    for k in [-1.0, 1.0, -2.0, 2.0] {
        let v = closest + TAU * k;
        if l.contains(v) && best.is_none_or(|b| (v - reference).abs() < (b - reference).abs()) {
            best = Some(v);
        }
    }
    match best {
        Some(v) => (v, true),
        None => (wrap_to_pi(angle), false),
    }
}

/// Rounds to the nearest integer (ties to even) for |x| < 2^51, without a libm call (`f64::round`
/// is one on x86-64 without SSE4.1).
#[inline(always)]
fn round(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    if x.abs() < 2e15 { (x + MAGIC) - MAGIC } else { x.round() }
}

/// `angle` wrapped to (-pi, pi].
#[inline]
pub(crate) fn wrap_to_pi(angle: f64) -> f64 {
    let a = angle - TAU * (angle / TAU).round();
    if a <= -PI { a + TAU } else { a }
}
