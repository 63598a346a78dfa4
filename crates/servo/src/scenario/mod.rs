//! Feature-level scenarios in TOML: a simulator (free-flying camera or eye-in-hand arm), the
//! initial and desired poses, the task (features built from a 3-D model), the stop rule and
//! the expected results. [`Scenario::run`] runs ViSP's loop (measure, compute the law, apply,
//! stop when `||s - s*||^2` is below the threshold) and [`ScenarioReport::checks`] compares the
//! outcome with the expectations.
//!
//! ```toml
//! name = "V2"
//! [simulator]
//! kind = "free-camera"          # dt = 0.04, max_linear_velocity = 1, max_angular_velocity_deg = 90
//! [initial]                     # camera_from_object (ViSP cMo): translation, theta-u in degrees
//! translation = [0.15, -0.1, 1.0]
//! theta_u_deg = [10, -10, 50]
//! [desired]
//! translation = [0, 0, 0.75]
//! [task]
//! interaction = "current"       # current | desired | mean
//! gain = 0.5                    # or { at_zero = 4, at_infinity = 0.4, slope_at_zero = 30 }
//! [[task.features]]
//! type = "points"
//! points = [[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]
//! [stop]
//! max_iterations = 1000
//! sum_square_below = 1e-4
//! [expect]
//! iterations = 192
//! ```

use std::path::Path;

use kinesight_spatial::{Pose, pose_to_vector};
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ServoError;
use crate::gain::Gain;
use crate::sim::{ArmCamera, FreeFlyingCamera};
mod features;
mod report;
mod spec;

use features::{build, build_desired, spec_selection};
use report::command_check;
pub use report::{Check, ScenarioReport};
pub use spec::*;

use crate::task::{ControlMode, FeatureId, Inversion, ServoTask};

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (V1, V2, ...).
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Where the reference comes from.
    #[serde(default)]
    pub reference: String,
    /// The simulator.
    pub simulator: SimulatorSpec,
    /// The initial `camera_from_object`.
    pub initial: PoseSpec,
    /// The desired `camera_from_object` (for the desired features).
    pub desired: PoseSpec,
    /// The task.
    pub task: TaskSpec,
    /// An optional secondary task.
    #[serde(default)]
    pub secondary: Option<SecondarySpec>,
    /// The stop rule.
    pub stop: StopSpec,
    /// The expectations.
    #[serde(default)]
    pub expect: ExpectSpec,
}

pub(super) fn bad(path: &str, message: impl Into<String>) -> ServoError {
    ServoError::Scenario { path: path.to_string(), message: message.into() }
}

impl Scenario {
    /// Reads a scenario file; errors name the file and the field.
    pub fn from_file(path: &Path) -> Result<Scenario, ServoError> {
        let p = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| bad(&p, format!("cannot read: {e}")))?;
        Self::from_toml_str(&text, &p)
    }

    /// Parses a scenario; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ServoError> {
        let s: Scenario = toml::from_str(text).map_err(|e| bad(origin, e.to_string()))?;
        s.validate(origin)?;
        Ok(s)
    }

    fn validate(&self, origin: &str) -> Result<(), ServoError> {
        if self.task.features.is_empty() {
            return Err(bad(origin, "task.features: at least one feature is needed"));
        }
        if self.stop.max_iterations == 0 {
            return Err(bad(origin, "stop.max_iterations: must be > 0"));
        }
        if let SimulatorSpec::Arm { .. } = self.simulator
            && self.task.mode == ControlMode::EyeInHandCamera
        {
            return Err(bad(
                origin,
                "task.mode: an arm simulator needs mode = \"eye-in-hand-joint\"",
            ));
        }
        if !matches!(self.task.mode, ControlMode::EyeInHandCamera | ControlMode::EyeInHandJoint) {
            return Err(bad(
                origin,
                "task.mode: scenarios run eye-in-hand-camera or eye-in-hand-joint",
            ));
        }
        Ok(())
    }

    /// Runs the scenario.
    pub fn run(&self) -> Result<ScenarioReport, ServoError> {
        let origin = self.name.as_str();
        let desired_pose = self.desired.pose();
        let initial_pose = self.initial.pose();
        let mut sim = match &self.simulator {
            SimulatorSpec::FreeCamera { dt, max_linear_velocity, max_angular_velocity_deg } => {
                let mut c = FreeFlyingCamera::new(Pose::identity());
                c.dt = *dt;
                c.max_linear = *max_linear_velocity;
                c.max_angular = max_angular_velocity_deg.to_radians();
                Sim::Free { camera: c, world_from_object: initial_pose }
            }
            SimulatorSpec::Arm { robot, q0, ee_from_camera, dt, max_joint_velocity } => {
                let robot = kinesight_robot::description::load(robot)?;
                let mut arm = ArmCamera::new(robot, q0, ee_from_camera.pose(), *dt)?;
                arm.max_joint_velocity = max_joint_velocity.clone();
                let w_c = arm.world_from_camera()?;
                Sim::Arm { world_from_object: w_c * initial_pose, arm: Box::new(arm) }
            }
        };
        let dt = sim.dt();
        let mut task = ServoTask::new(self.task.mode);
        task.set_interaction(self.task.interaction);
        task.set_inversion(match self.task.inversion {
            InversionSpec::PseudoInverse => {
                Inversion::PseudoInverse { threshold: self.task.pinv_threshold }
            }
            InversionSpec::Transpose => Inversion::Transpose,
        })?;
        task.set_gain(match self.task.gain {
            GainSpec::Constant(c) => Gain::constant(c)?,
            GainSpec::Adaptive { at_zero, at_infinity, slope_at_zero } => {
                Gain::adaptive(at_zero, at_infinity, slope_at_zero)?
            }
        });
        if let Some(mu) = self.task.continuous_mu {
            task.set_mu(mu)?;
        }
        if let Some(dof) = self.task.camera_dof {
            task.set_camera_dof(dof);
        }
        if let Sim::Free { .. } = sim
            && self.task.mode == ControlMode::EyeInHandJoint
        {
            // ViSP's EYEINHAND_L_cVe_eJe examples with the free camera: cVe = eJe = I
            task.set_camera_from_ee(nalgebra::Matrix6::identity());
            task.set_ee_jacobian(&nalgebra::DMatrix::identity(6, 6))?;
        }
        if let Sim::Arm { arm, .. } = &mut sim {
            task.set_camera_from_ee(arm.camera_from_ee_twist());
            let j = arm.ee_jacobian()?.clone();
            task.set_ee_jacobian(&j)?;
        }
        let camera_from_object = sim.camera_from_object()?;
        let mut ids: Vec<Vec<FeatureId>> = Vec::new();
        for (k, spec) in self.task.features.iter().enumerate() {
            let current = build(spec, &camera_from_object, &desired_pose)
                .map_err(|e| bad(origin, format!("task.features[{k}]: {e}")))?;
            let desired = build_desired(spec, &desired_pose)
                .map_err(|e| bad(origin, format!("task.features[{k}] (desired): {e}")))?;
            let selection = spec_selection(spec);
            let mut group = Vec::new();
            for (c, d) in current.into_iter().zip(desired) {
                group.push(
                    task.add_feature(c, d, selection)
                        .map_err(|e| bad(origin, format!("task.features[{k}]: {e}")))?,
                );
            }
            ids.push(group);
        }
        let n = task.dof()?;
        let secondary_de2dt = match &self.secondary {
            Some(SecondarySpec { de2dt: Some(d), .. }) if d.len() != n => {
                return Err(bad(
                    origin,
                    format!("secondary.de2dt: {} components for {n} dof", d.len()),
                ));
            }
            Some(SecondarySpec { de2dt: Some(d), .. }) => Some(d.clone()),
            _ => None,
        };
        let mut secondary_on = false;
        let mut history = Vec::new();
        let mut converged = false;
        let mut iterations = 0;
        let mut min_rank = usize::MAX;
        let mut first_command = Vec::new();
        let mut max_cond = 0.0f64;
        let mut command = DVector::zeros(n);
        let mut prev_q: Option<DVector<f64>> = None;
        let mut margin: Option<f64> = None;
        for iter in 0..self.stop.max_iterations {
            if let Sim::Arm { arm, .. } = &sim {
                let (lo, hi) = arm.joint_limits();
                let m = arm
                    .joints()
                    .iter()
                    .zip(lo.iter().zip(&hi))
                    .map(|(q, (l, h))| (q - l).min(h - q))
                    .fold(f64::INFINITY, f64::min);
                margin = Some(margin.map_or(m, |x: f64| x.min(m)));
            }
            iterations = iter + 1;
            let c_m_o = sim.camera_from_object()?;
            for (spec, group) in self.task.features.iter().zip(&ids) {
                let fs = build(spec, &c_m_o, &desired_pose)
                    .map_err(|e| bad(origin, format!("iteration {iter}: {e}")))?;
                for (f, id) in fs.into_iter().zip(group) {
                    task.set_current(*id, f)?;
                }
            }
            if let Sim::Arm { arm, .. } = &mut sim {
                let j = arm.ee_jacobian()?;
                task.set_ee_jacobian(j)?;
            }
            let v = match self.task.continuous_mu {
                Some(_) => task.compute_control_law_at(iter as f64 * dt)?,
                None => task.compute_control_law()?,
            };
            command.copy_from(v);
            if iter == 0 {
                first_command = command.iter().copied().collect();
            }
            let d = task.diagnostics().clone();
            min_rank = min_rank.min(d.rank);
            max_cond = max_cond.max(d.condition_number);
            history.push(d.error_sum_square);
            if let Some(sec) = &self.secondary {
                let start = sec.start_when_sum_square_below.is_some_and(|t| d.error_sum_square < t)
                    || sec.start_after_iteration.is_some_and(|i| iter > i)
                    || (sec.start_when_sum_square_below.is_none()
                        && sec.start_after_iteration.is_none());
                secondary_on |= start;
                if secondary_on {
                    if let Some(de2dt) = &secondary_de2dt {
                        let s = task.secondary_task(de2dt, sec.large_projection)?;
                        command += s;
                    }
                    if let (Some(params), Sim::Arm { arm, .. }) = (sec.joint_limit_avoidance, &sim)
                    {
                        let q = arm.joints().clone();
                        let dq = match &prev_q {
                            Some(p) => (&q - p) / dt,
                            None => DVector::zeros(n),
                        };
                        let (qmin, qmax) = arm.joint_limits();
                        let s = task.joint_limit_avoidance(
                            q.as_slice(),
                            dq.as_slice(),
                            &qmin,
                            &qmax,
                            params,
                        )?;
                        command += s;
                    }
                }
            }
            if let Sim::Arm { arm, .. } = &sim {
                prev_q = Some(arm.joints().clone());
            }
            sim.apply(&command)?;
            if let Some(t) = self.stop.sum_square_below
                && d.error_sum_square < t
            {
                converged = true;
                break;
            }
        }
        let final_c_m_o = sim.camera_from_object()?;
        let pv = pose_to_vector(&final_c_m_o);
        let final_sum_square = *history.last().unwrap_or(&f64::NAN);
        let mut report = ScenarioReport {
            name: self.name.clone(),
            iterations,
            converged,
            final_sum_square,
            final_error_norm: final_sum_square.sqrt(),
            final_pose: [pv[0], pv[1], pv[2], pv[3], pv[4], pv[5]],
            final_theta_u_deg: [pv[3].to_degrees(), pv[4].to_degrees(), pv[5].to_degrees()],
            first_command,
            final_command: command.iter().copied().collect(),
            min_rank,
            max_condition_number: max_cond,
            sum_square_history: history,
            min_joint_limit_margin: margin,
            checks: Vec::new(),
            known_failure: self.expect.known_failure.clone(),
        };
        report.checks = self.check(&report, &final_c_m_o);
        Ok(report)
    }

    fn check(&self, r: &ScenarioReport, final_c_m_o: &Pose) -> Vec<Check> {
        let e = &self.expect;
        let mut out = Vec::new();
        if let Some(t) = self.stop.sum_square_below {
            out.push(Check {
                name: "convergence".into(),
                passed: r.converged,
                detail: format!(
                    "||s - s*||^2 = {:.3e} (threshold {t:.1e}) after {} iterations",
                    r.final_sum_square, r.iterations
                ),
            });
        }
        if let Some(t) = e.final_sum_square_below {
            out.push(Check {
                name: "final error".into(),
                passed: r.final_sum_square < t,
                detail: format!("||s - s*||^2 = {:.3e} < {t:.1e}", r.final_sum_square),
            });
        }
        if let Some(n) = e.iterations {
            let dev = 100.0 * (r.iterations as f64 - n as f64).abs() / n as f64;
            out.push(Check {
                name: "iteration count".into(),
                passed: dev <= e.iterations_tolerance_percent,
                detail: format!(
                    "{} vs reference {n} ({dev:.1}% off, tolerance {}%)",
                    r.iterations, e.iterations_tolerance_percent
                ),
            });
        }
        for &(k, v) in &e.sum_square_at {
            let got = r.sum_square_history.get(k).copied().unwrap_or(f64::NAN);
            let dev = 100.0 * (got - v).abs() / v.abs();
            out.push(Check {
                name: format!("||s - s*||^2 at iteration {k}"),
                passed: dev <= e.sum_square_tolerance_percent,
                detail: format!("{got:.5e} vs reference {v:.5e} ({dev:.2}% off)"),
            });
        }
        if let Some(p) = &e.final_pose {
            let want = p.pose();
            let dt = (final_c_m_o.translation.vector - want.translation.vector).norm();
            let dr = kinesight_spatial::theta_u(&(want.rotation.inverse() * final_c_m_o.rotation))
                .norm()
                .to_degrees();
            out.push(Check {
                name: "final pose".into(),
                passed: dt <= e.final_pose_tolerance_m && dr <= e.final_pose_tolerance_deg,
                detail: format!("{dt:.2e} m and {dr:.2e} deg from the expected cMo"),
            });
        }
        if let Some(t) = e.final_translation {
            let dt = (final_c_m_o.translation.vector - Vector3::from(t)).norm();
            out.push(Check {
                name: "final translation".into(),
                passed: dt <= e.final_pose_tolerance_m,
                detail: format!(
                    "{dt:.2e} m from the expected c_t_o (tolerance {:.1e})",
                    e.final_pose_tolerance_m
                ),
            });
        }
        if let Some(want) = e.min_joint_limit_margin {
            let got = r.min_joint_limit_margin.unwrap_or(f64::NAN);
            out.push(Check {
                name: "joint limits".into(),
                passed: got >= want,
                detail: format!("smallest margin {got:.4} (required {want})"),
            });
        }
        if let Some(from) = e.monotone_from {
            let h = &r.sum_square_history;
            let bad_at = (from.max(1)..h.len()).find(|&k| h[k] > h[k - 1] * (1.0 + 1e-9) + 1e-300);
            out.push(Check {
                name: format!("monotone decrease from iteration {from}"),
                passed: bad_at.is_none(),
                detail: match bad_at {
                    None => "||s - s*||^2 never increases".into(),
                    Some(k) => {
                        format!("increases at iteration {k}: {:.3e} -> {:.3e}", h[k - 1], h[k])
                    }
                },
            });
        }
        if let Some(want) = &e.first_command {
            let tol = e.first_command_tolerance.unwrap_or(1e-9);
            out.push(command_check("first command", &r.first_command, want, tol));
        }
        if let Some(want) = &e.final_command {
            let tol = e.final_command_tolerance.unwrap_or(1e-3);
            out.push(command_check("final command", &r.final_command, want, tol));
        }
        out
    }
}

enum Sim {
    Free { camera: FreeFlyingCamera, world_from_object: Pose },
    Arm { arm: Box<ArmCamera>, world_from_object: Pose },
}

impl Sim {
    fn dt(&self) -> f64 {
        match self {
            Sim::Free { camera, .. } => camera.dt,
            Sim::Arm { arm, .. } => arm.dt,
        }
    }
    fn camera_from_object(&mut self) -> Result<Pose, ServoError> {
        match self {
            Sim::Free { camera, world_from_object } => {
                Ok(camera.world_from_camera.inverse() * *world_from_object)
            }
            Sim::Arm { arm, world_from_object } => {
                Ok(arm.world_from_camera()?.inverse() * *world_from_object)
            }
        }
    }
    fn apply(&mut self, v: &DVector<f64>) -> Result<(), ServoError> {
        match self {
            Sim::Free { camera, .. } => {
                if v.len() != 6 {
                    return Err(ServoError::Dimension {
                        what: "camera twist",
                        expected: 6,
                        got: v.len(),
                    });
                }
                camera.apply(&kinesight_spatial::Twist::from_column_slice(v.as_slice()))?;
            }
            Sim::Arm { arm, .. } => {
                arm.apply(v)?;
            }
        }
        Ok(())
    }
}
