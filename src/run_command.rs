//! `kinesight run --scenario FILE [--json]`: runs a feature-level visual servoing scenario
//! (crates/servo/scenarios/*.toml: the ViSP cases V1-V24) and prints the iteration count, the
//! final error, the final pose and the checks against the scenario's expectations, readably or
//! as JSON. Exits non-zero when an expectation is not met.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight_servo::scenario::Scenario;

/// Arguments of `kinesight run`.
#[derive(Args)]
pub struct RunArgs {
    /// The scenario file (TOML, see crates/servo/scenarios).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the scenario and prints its report.
pub fn run(args: RunArgs) -> Result<()> {
    let scenario = Scenario::from_file(&args.scenario)?;
    let report =
        scenario.run().with_context(|| format!("running scenario {}", args.scenario.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    if !report.passed() {
        bail!(
            "scenario {} ({}) does not meet its expectations",
            report.name,
            args.scenario.display()
        );
    }
    Ok(())
}
