//! `kinesight identify`: dynamic identification from a joint log (Dombre & Khalil, section 1.6).
//!
//! The log is a CSV file (`t,q1..qn,[qd1..qdn],tau1..taun`, or currents `u1..un` with
//! `--current-gains`; see `kinesight::identify::identification::log`) or a Franka log folder
//! (Gaz et al.'s `exciting_traj_{time,positions,velocity,torques}.txt`). The pipeline: zero-phase
//! low-pass of the positions and central differences, the base parameters of the robot, the
//! stacked system with parallel filtering and decimation, least squares with relative standard
//! deviations (flagged above 10 %), the residual RMS per joint on the identification samples and
//! on the held-out last part of the log, and optionally the physically consistent (SDP) fit.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight::identify::base_parameters::{BaseParameterOptions, numeric_base_parameters};
use kinesight::identify::identification::consistent::{
    ConsistentOptions, base_feasibility, consistent_least_squares,
};
use kinesight::identify::identification::{
    Columns, LeastSquaresOptions, ProcessingOptions, Progress, RawLog, Samples, StackOptions,
    VelocitySource, WELL_IDENTIFIED_PERCENT, log, ordinary_least_squares, process, stack,
    weighted_least_squares,
};
use kinesight::robot::dynamics::RegressorLayout;
use kinesight::robot::{Robot, description};
use nalgebra::DVector;
use serde_json::{Value, json};

/// Arguments of `kinesight identify`.
#[derive(Args, Debug)]
pub struct IdentifyArgs {
    /// The robot: a shipped name (rx90, puma560, panda, ...) or a .toml / .urdf file.
    #[arg(long)]
    pub robot: String,
    /// The joint log: a CSV file with the header `t,q1..qn,[qd1..qdn],tau1..taun` (SI units;
    /// `u1..un` current references instead of torques with --current-gains), or a Franka log
    /// folder (`*_time.txt`, `*_positions.txt`, `*_velocity.txt`, `*_torques.txt`, one number per
    /// line, sample-major).
    #[arg(long)]
    pub log: PathBuf,
    /// Write the residual plot data here: a CSV `t, tau_measured_j, tau_predicted_j` per joint,
    /// over the whole processed log (identification and held-out samples).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also run the physically consistent identification (pseudo-inertias positive
    /// semidefinite, Ia, Fs, Fv >= 0; an SDP), regularised toward the robot file's parameters.
    #[arg(long)]
    pub consistent: bool,
    /// Print the results as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Ridge weight toward the robot file's parameters in the consistent fit, relative to the
    /// weakest identifiable curvature (default 1e-2; larger keeps the individual parameters
    /// nearer the file's, smaller fits the data more strictly).
    #[arg(long)]
    pub regularisation: Option<f64>,
    /// Cut-off of the zero-phase 4th-order Butterworth filter on positions (Hz); 0 filters
    /// nothing.
    #[arg(long, default_value_t = 10.0)]
    pub cutoff: f64,
    /// Decimation factor of the parallel filtering of torques and regressor columns; default:
    /// the largest keeping 500 equations per parameter (section 1.6.5).
    #[arg(long)]
    pub decimate: Option<usize>,
    /// Fraction of the log, at its end, held out for validation.
    #[arg(long, default_value_t = 0.25)]
    pub holdout: f64,
    /// Use the logged velocities (filtered) instead of differentiating the positions.
    #[arg(long)]
    pub measured_velocity: bool,
    /// Add a constant torque offset per joint to the model.
    #[arg(long)]
    pub offset: bool,
    /// Leave the rotor inertias Ia out of the model (e.g. link-side torque sensors).
    #[arg(long)]
    pub no_rotor_inertia: bool,
    /// Leave Coulomb and viscous friction out of the model.
    #[arg(long)]
    pub no_friction: bool,
    /// Weighted least squares per joint (weights 1/sigma_j from the ordinary fit).
    #[arg(long)]
    pub weighted: bool,
    /// Torque gains G_T = N Ka Kt per joint [1.168], comma separated, for logs of currents.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub current_gains: Option<Vec<f64>>,
}

/// Runs `kinesight identify`.
pub fn run(args: IdentifyArgs) -> Result<()> {
    let robot = description::load(&args.robot)
        .with_context(|| format!("loading robot `{}`", args.robot))?;
    let n = robot.dof();
    if !(0.0..0.9).contains(&args.holdout) {
        bail!("--holdout {} must be in [0, 0.9)", args.holdout);
    }
    if !(args.cutoff.is_finite() && args.cutoff >= 0.0) {
        bail!("--cutoff {} must be a non-negative frequency", args.cutoff);
    }
    let layout = RegressorLayout {
        rotor_inertia: !args.no_rotor_inertia,
        friction: !args.no_friction,
        offset: args.offset,
    };
    eprintln!("identify: reading {}", args.log.display());
    let raw = read_log(&args.log, n, args.current_gains.as_deref())?;
    let processing = ProcessingOptions {
        cutoff_hz: (args.cutoff > 0.0).then_some(args.cutoff),
        velocity: if args.measured_velocity {
            VelocitySource::Measured
        } else {
            VelocitySource::Differentiate
        },
        ..ProcessingOptions::default()
    };
    let samples = process(&raw, &processing).context("processing the log")?;
    eprintln!(
        "identify: {} samples of {} joints over {:.2} s",
        samples.len(),
        n,
        samples.time.last().unwrap_or(&0.0) - samples.time.first().unwrap_or(&0.0)
    );
    eprintln!("identify: base parameters of `{}`", robot.name);
    let base =
        numeric_base_parameters(&robot, &BaseParameterOptions { layout, ..Default::default() })
            .context("computing the base parameters")?;
    if !base.consistent() {
        eprintln!(
            "identify: warning: column selection rank {} differs from the SVD rank {}",
            base.count(),
            base.selection.svd_rank
        );
    }
    let (train, test) = if args.holdout > 0.0 {
        samples.split(1.0 - args.holdout)
    } else {
        (samples.clone(), samples.range(0, 0))
    };
    let stack_options = match args.decimate {
        Some(0) => bail!("--decimate 0 is not a factor"),
        Some(r) => StackOptions { decimation: r, ..StackOptions::default() },
        None => StackOptions::for_rule_of_500(train.len(), n, base.count()),
    };
    eprintln!(
        "identify: stacking {} instants (decimation {}) for {} base parameters",
        train.len(),
        stack_options.decimation,
        base.count()
    );
    let mut progress = stderr_progress();
    let system = stack(&robot, &train, Columns::Base(&base), &stack_options, Some(&mut progress))
        .context("building the identification system")?;
    let ls = LeastSquaresOptions::default();
    let (estimate, joint_sigma) = if args.weighted {
        let w = weighted_least_squares(&system, &ls).context("weighted least squares")?;
        (w.estimate, Some(w.joint_sigma))
    } else {
        (ordinary_least_squares(&system, &ls).context("least squares")?, None)
    };
    let fit = system.validate(&estimate.values)?;
    let held_out = if test.len() > 2 {
        let s = stack(&robot, &test, Columns::Base(&base), &StackOptions::default(), None)?;
        Some(s.validate(&estimate.values)?)
    } else {
        None
    };

    let consistent = if args.consistent {
        eprintln!(
            "identify: physically consistent fit (SDP, {} standard parameters)",
            n * layout.per_joint()
        );
        let standard =
            stack(&robot, &train, Columns::Standard(layout), &stack_options, Some(&mut progress))?;
        let options = ConsistentOptions {
            nominal: Some(layout.parameters(&robot)),
            regularisation: args.regularisation,
            ..Default::default()
        };
        let sdp =
            consistent_least_squares(&standard, &options).context("consistent identification")?;
        let theta = base.base_values(sdp.values.as_slice())?;
        let feasibility = base_feasibility(&base, &estimate.values, Some(&estimate.std))
            .map_err(|e| {
                eprintln!("identify: warning: feasibility of the least-squares estimate: {e}")
            })
            .ok();
        let sdp_held_out = if test.len() > 2 {
            let s = stack(&robot, &test, Columns::Base(&base), &StackOptions::default(), None)?;
            Some(s.validate(&theta)?)
        } else {
            None
        };
        Some((sdp, theta, feasibility, sdp_held_out))
    } else {
        None
    };

    if let Some(path) = &args.out {
        write_residuals(path, &robot, &base, &samples, &estimate.values)?;
        eprintln!("identify: residual plot data written to {}", path.display());
    }

    if args.json {
        let poor = estimate.poorly_identified(WELL_IDENTIFIED_PERCENT);
        let parameters: Vec<Value> = (0..estimate.values.len())
            .map(|i| {
                json!({
                    "name": estimate.names[i],
                    "value": estimate.values[i],
                    "sigma": estimate.std[i],
                    "relative_sigma_percent": finite_or_null(estimate.relative_std[i]),
                    "poorly_identified": poor.contains(&i),
                })
            })
            .collect();
        let mut out = json!({
            "robot": robot.name,
            "samples": samples.len(),
            "identification_samples": train.len(),
            "held_out_samples": test.len(),
            "decimation": stack_options.decimation,
            "equations": estimate.rows,
            "method": if args.weighted { "weighted least squares" } else { "ordinary least squares" },
            "parameters": parameters,
            "condition_number": estimate.condition,
            "sigma_rho": estimate.sigma_rho,
            "relative_error": estimate.relative_error,
            "rms": {
                "identification": fit.rms,
                "held_out": held_out.as_ref().map(|v| v.rms.clone()),
            },
            "joint_sigma": joint_sigma,
            "relations": base.relations(),
        });
        if let Some((sdp, theta, feasibility, sdp_held_out)) = &consistent {
            out["consistent"] = json!({
                "status": sdp.status,
                "iterations": sdp.iterations,
                "base_values": theta.as_slice(),
                "masses": sdp.links.iter().map(|l| l.m).collect::<Vec<_>>(),
                "min_pseudo_inertia_eigenvalues": sdp.min_eigenvalues,
                "relative_error": sdp.relative_error,
                "held_out_rms": sdp_held_out.as_ref().map(|v| v.rms.clone()),
                "least_squares_distance_sigma": feasibility.as_ref().map(|f| f.distance),
            });
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }

    println!(
        "{} ({} joints): {} base parameters from {} instants (decimation {}), {}",
        robot.name,
        n,
        base.count(),
        train.len(),
        stack_options.decimation,
        if args.weighted { "weighted least squares" } else { "ordinary least squares" }
    );
    print!("{}", estimate.table(WELL_IDENTIFIED_PERCENT));
    print_rms("residual RMS per joint, identification", &fit.rms);
    if let Some(v) = &held_out {
        print_rms(&format!("residual RMS per joint, held out ({} samples)", test.len()), &v.rms);
    }
    if let Some(s) = &joint_sigma {
        print_rms("joint error sigma (weights 1/sigma)", s);
    }
    if let Some((sdp, theta, feasibility, sdp_held_out)) = &consistent {
        println!("physically consistent fit: {} in {} iterations", sdp.status, sdp.iterations);
        if let Some(f) = feasibility {
            println!(
                "the least-squares estimate is {:.2} sigma from the nearest physically consistent one",
                f.distance
            );
        }
        let masses: Vec<f64> = sdp.links.iter().map(|l| l.m).collect();
        print_rms("link masses (kg)", &masses);
        print_rms("smallest pseudo-inertia eigenvalues", &sdp.min_eigenvalues);
        println!("{:<12} {:>14} {:>14}", "parameter", "least squares", "consistent");
        for (i, name) in estimate.names.iter().enumerate() {
            println!("{name:<12} {:>14.6e} {:>14.6e}", estimate.values[i], theta[i]);
        }
        if let Some(v) = sdp_held_out {
            print_rms("residual RMS per joint, held out, consistent fit", &v.rms);
        }
    }
    Ok(())
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn print_rms(title: &str, values: &[f64]) {
    let list: Vec<String> = values.iter().map(|v| format!("{v:.4}")).collect();
    println!("{title}: {}", list.join(" "));
}

fn stderr_progress() -> impl FnMut(Progress) {
    let mut last = 0usize;
    move |p: Progress| {
        let percent = (100 * p.done).checked_div(p.total).unwrap_or(100);
        if percent >= last + 25 || p.done == p.total {
            eprintln!("identify: {} {percent} %", p.stage);
            last = if p.done == p.total { 0 } else { percent };
        }
    }
}

fn read_log(path: &Path, n: usize, gains: Option<&[f64]>) -> Result<RawLog> {
    if path.is_dir() {
        Ok(log::read_franka_log(path, n)?)
    } else {
        Ok(log::read_csv_log(path, n, gains)?)
    }
}

/// The model's torques at every processed sample (no decimation), against the measured ones.
fn write_residuals(
    path: &Path,
    robot: &Robot,
    base: &kinesight::identify::base_parameters::BaseParameters,
    samples: &Samples,
    values: &DVector<f64>,
) -> Result<()> {
    let system = stack(robot, samples, Columns::Base(base), &StackOptions::default(), None)?;
    let predicted = system.predict(values)?;
    log::write_residual_csv(
        path,
        &system.time,
        system.y.as_slice(),
        predicted.as_slice(),
        system.dof,
    )
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
