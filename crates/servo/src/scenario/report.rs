//! The outcome of a run: its figures and the expectations checked against them.

use serde::Serialize;

/// One expectation and its outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What was checked.
    pub name: String,
    /// Whether it holds.
    pub passed: bool,
    /// Measured vs expected.
    pub detail: String,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// Scenario name.
    pub name: String,
    /// The number of iterations run (control law computations), the last one being the first
    /// whose error met the stop threshold. (ViSP's tutorials print the 0-based index of that
    /// iteration, one less.)
    pub iterations: usize,
    /// Whether the stop threshold was met.
    pub converged: bool,
    /// The last `||s - s*||^2`.
    pub final_sum_square: f64,
    /// The last `||s - s*||`.
    pub final_error_norm: f64,
    /// The final `camera_from_object` as `(t, theta-u)` (m, rad).
    pub final_pose: [f64; 6],
    /// The final theta-u in degrees.
    pub final_theta_u_deg: [f64; 3],
    /// The first command (iteration 0).
    pub first_command: Vec<f64>,
    /// The last command.
    pub final_command: Vec<f64>,
    /// The smallest rank of J1 seen.
    pub min_rank: usize,
    /// The largest condition number of J1 seen.
    pub max_condition_number: f64,
    /// `||s - s*||^2` per iteration.
    #[serde(skip)]
    pub sum_square_history: Vec<f64>,
    /// Arm only: the smallest distance of a joint to its limits over the run.
    pub min_joint_limit_margin: Option<f64>,
    /// The expectations and their outcome.
    pub checks: Vec<Check>,
    /// Set for a case known not to meet its reference (the reason).
    pub known_failure: Option<String>,
}

impl ScenarioReport {
    /// Whether every expectation holds (for a known failure: whether it still fails).
    pub fn passed(&self) -> bool {
        let all = self.checks.iter().all(|c| c.passed);
        if self.known_failure.is_some() { !all } else { all }
    }
}

impl std::fmt::Display for ScenarioReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = &self.final_pose;
        writeln!(
            f,
            "scenario {}: {} after {} iterations",
            self.name,
            if self.converged { "converged" } else { "stopped" },
            self.iterations
        )?;
        writeln!(
            f,
            "  final ||s - s*||^2 = {:.6e} (||s - s*|| = {:.6e})",
            self.final_sum_square, self.final_error_norm
        )?;
        writeln!(
            f,
            "  final cMo: t = ({:.6}, {:.6}, {:.6}) m, theta-u = ({:.4}, {:.4}, {:.4}) deg",
            p[0],
            p[1],
            p[2],
            self.final_theta_u_deg[0],
            self.final_theta_u_deg[1],
            self.final_theta_u_deg[2]
        )?;
        writeln!(
            f,
            "  min rank {}, max condition number {:.3e}",
            self.min_rank, self.max_condition_number
        )?;
        if let Some(m) = self.min_joint_limit_margin {
            writeln!(f, "  smallest joint-limit margin {m:.4}")?;
        }
        for c in &self.checks {
            writeln!(f, "  [{}] {}: {}", if c.passed { "ok" } else { "FAIL" }, c.name, c.detail)?;
        }
        if let Some(why) = &self.known_failure {
            writeln!(f, "  known not to meet its reference: {why}")?;
        }
        Ok(())
    }
}

/// A command against its expected value, component by component within `tol`.
pub(super) fn command_check(name: &str, got: &[f64], want: &[f64], tol: f64) -> Check {
    let dev = want.iter().zip(got).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    Check {
        name: name.into(),
        passed: want.len() == got.len() && dev <= tol,
        detail: format!("{got:?} vs {want:?} (max deviation {dev:.2e}, tolerance {tol:.1e})"),
    }
}
