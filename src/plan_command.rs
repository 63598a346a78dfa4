//! `kinesight plan`: a joint-space point-to-point trajectory for a robot, printed as its duration
//! and samples (text or JSON), and with `--rrd`/`--spawn`/`--connect` streamed to rerun (the
//! robot's links at every sample, the tool's path, joint positions, velocities and
//! accelerations).
//!
//! ```text
//! kinesight plan --robot rx90 --goal 0.5,-0.3,1.0,0,0.8,0 --profile jerk-limited --rate 100
//! ```

use anyhow::{Context, bail};
use kinesight_robot::{Robot, description};
use kinesight_trajectory::otg::{self, DofLimits, DofState, OtgInput};
use kinesight_trajectory::ptp::{KinematicLimits, PointToPoint};
use kinesight_trajectory::sample::sample_uniform;
use kinesight_trajectory::{JointSample, JointTrajectory};
use serde_json::json;

/// The motion law of `kinesight plan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanProfile {
    /// Fifth-order polynomial [4.3] (C², zero velocity and acceleration at both ends).
    Quintic,
    /// Trapezoidal velocity [4.9]-[4.12] (C¹).
    Trapezoidal,
    /// Smoothed trapezoid [4.23]-[4.34] (C², jerk-bounded; jerk-limited when --max-jerk is given).
    Smoothed,
    /// Time-optimal jerk-limited motion of each joint, synchronised (the online generator).
    JerkLimited,
    /// Double-S (trapezoidal acceleration, Fig. 4.5b): homothetic, jerk-limited.
    DoubleS,
}

/// Arguments of `kinesight plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The robot: a shipped name (rx90, puma560, panda, ...) or a .toml / .urdf file.
    #[arg(long)]
    pub robot: String,
    /// The goal configuration, comma-separated joint values (rad or m).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true, required = true)]
    pub goal: Vec<f64>,
    /// The start configuration (default: 0 for each joint, or the middle of its limits when 0 is
    /// outside them).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub start: Option<Vec<f64>>,
    /// The motion law.
    #[arg(long, value_enum, default_value_t = PlanProfile::Smoothed)]
    pub profile: PlanProfile,
    /// Sampling rate of the printed samples (Hz).
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// Velocity limit (rad/s or m/s): one value for every joint, or one per joint.
    #[arg(long, value_delimiter = ',', default_value = "1.0")]
    pub max_velocity: Vec<f64>,
    /// Acceleration limit (rad/s² or m/s²): one value, or one per joint.
    #[arg(long, value_delimiter = ',', default_value = "2.0")]
    pub max_acceleration: Vec<f64>,
    /// Jerk limit (rad/s³ or m/s³): one value, or one per joint (needed by jerk-limited and
    /// double-s; default 10 for them).
    #[arg(long, value_delimiter = ',')]
    pub max_jerk: Option<Vec<f64>>,
    /// Stream the samples to rerun (`--rrd PATH`, `--spawn`, `--connect [URL]`; none by
    /// default).
    #[command(flatten)]
    pub rerun: crate::run_command::RerunArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One value per joint from a list of one or `dof` values.
fn per_joint(what: &str, values: &[f64], dof: usize) -> anyhow::Result<Vec<f64>> {
    let v = match values.len() {
        1 => vec![values[0]; dof],
        n if n == dof => values.to_vec(),
        n => bail!("--{what}: give one value or {dof} (one per joint), not {n}"),
    };
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        bail!("--{what}: limits must be finite and > 0, got {x}");
    }
    Ok(v)
}

/// The default start: 0, or the middle of the limits when 0 is outside them.
fn default_start(robot: &Robot) -> Vec<f64> {
    robot
        .joints()
        .iter()
        .map(|j| match j.limits {
            Some(l) if !l.contains(0.0) => l.middle(),
            _ => 0.0,
        })
        .collect()
}

fn check_configuration(robot: &Robot, what: &str, q: &[f64]) -> anyhow::Result<()> {
    if q.len() != robot.dof() {
        bail!("--{what}: `{}` has {} joints, got {} values", robot.name, robot.dof(), q.len());
    }
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        bail!("--{what}: value {} is not finite", i + 1);
    }
    for (i, (joint, &v)) in robot.joints().iter().zip(q).enumerate() {
        if let Some(l) = joint.limits
            && !l.contains(v)
        {
            bail!(
                "--{what}: joint {} = {v} is outside its limits [{}, {}]",
                i + 1,
                l.lower,
                l.upper
            );
        }
    }
    Ok(())
}

/// Runs `kinesight plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let robot = description::load(&args.robot)
        .with_context(|| format!("loading robot `{}`", args.robot))?;
    let n = robot.dof();
    let start = args.start.clone().unwrap_or_else(|| default_start(&robot));
    check_configuration(&robot, "start", &start)?;
    check_configuration(&robot, "goal", &args.goal)?;
    if !(args.rate.is_finite() && args.rate > 0.0) {
        bail!("--rate must be finite and > 0, got {}", args.rate);
    }
    let velocity = per_joint("max-velocity", &args.max_velocity, n)?;
    let acceleration = per_joint("max-acceleration", &args.max_acceleration, n)?;
    let jerk = match &args.max_jerk {
        Some(j) => Some(per_joint("max-jerk", j, n)?),
        None => matches!(args.profile, PlanProfile::JerkLimited | PlanProfile::DoubleS)
            .then(|| vec![10.0; n]),
    };
    let mut limits = KinematicLimits::new(velocity.clone(), acceleration.clone());
    if let Some(j) = &jerk {
        limits = limits.with_jerk(j.clone());
    }
    let trajectory: Box<dyn JointTrajectory> = match args.profile {
        PlanProfile::Quintic => Box::new(PointToPoint::quintic(&start, &args.goal, &limits)?),
        PlanProfile::Trapezoidal => {
            Box::new(PointToPoint::trapezoidal(&start, &args.goal, &limits)?)
        }
        PlanProfile::Smoothed => Box::new(PointToPoint::smoothed(&start, &args.goal, &limits)?),
        PlanProfile::DoubleS => Box::new(PointToPoint::double_s(&start, &args.goal, &limits)?),
        PlanProfile::JerkLimited => {
            let jerk = jerk.clone().unwrap_or_else(|| vec![10.0; n]);
            let mut input = OtgInput::new(n, DofLimits::symmetric(1.0, 1.0, 1.0));
            for i in 0..n {
                input.current[i] = DofState::at_rest(start[i]);
                input.target[i] = DofState::at_rest(args.goal[i]);
                let mut l = DofLimits::symmetric(velocity[i], acceleration[i], jerk[i]);
                if let Some(lim) = robot.joints()[i].limits {
                    l = l.with_position(lim.lower, lim.upper);
                }
                input.limits[i] = l;
            }
            Box::new(otg::plan(&input)?)
        }
    };
    let samples = sample_uniform(trajectory.as_ref(), args.rate)?;
    if let Some(options) = args.rerun.options_if_asked() {
        log(&robot, &samples, &options).context("streaming to rerun")?;
    }
    let profile = clap::ValueEnum::to_possible_value(&args.profile)
        .map_or_else(|| format!("{:?}", args.profile), |v| v.get_name().to_string());
    if args.json {
        let rows: Vec<_> = samples
            .iter()
            .map(|(t, s): &(f64, JointSample)| {
                json!({ "t": t, "q": s.position, "qd": s.velocity, "qdd": s.acceleration })
            })
            .collect();
        let out = json!({
            "robot": robot.name,
            "profile": profile,
            "start": start,
            "goal": args.goal,
            "duration": trajectory.duration(),
            "rate": args.rate,
            "samples": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("robot: {} ({n} joints), profile: {profile}", robot.name);
        println!(
            "duration: {:.6} s ({} samples at {} Hz)",
            trajectory.duration(),
            samples.len(),
            args.rate
        );
        let header: Vec<String> = (1..=n).map(|j| format!("q{j}")).collect();
        println!("{:>10}  {}", "t", header.iter().map(|h| format!("{h:>10}")).collect::<String>());
        for (t, s) in &samples {
            let q: String = s.position.iter().map(|v| format!("{v:>10.5}")).collect();
            println!("{t:>10.4}  {q}");
        }
    }
    Ok(())
}

/// Streams the samples: `frame` = sample number, `sim_time` = its time.
fn log(
    robot: &Robot,
    samples: &[(f64, JointSample)],
    options: &kinesight_pipeline::viz::RecordingOptions,
) -> anyhow::Result<()> {
    use kinesight_pipeline::viz::{Color, Recording, RobotView, Track3, paths};
    let mut options = options.clone();
    options.name.get_or_insert_with(|| format!("plan {}", robot.name));
    let rec = Recording::open(&options)?;
    rec.log_world_z_up(paths::WORLD)?;
    let mut view = RobotView::new(paths::ROBOT, robot);
    view.log_static(&rec, 0.05)?;
    let n = robot.dof();
    for (path, symbol) in [
        (paths::JOINT_POSITIONS, "q"),
        (paths::JOINT_VELOCITIES, "qd"),
        (JOINT_ACCELERATIONS, "qdd"),
    ] {
        let names: Vec<String> = (1..=n).map(|j| format!("{symbol}_{j}")).collect();
        rec.log_series_names(path, &names)?;
    }
    let mut tool_path = Track3::new(TOOL_PATH, Color::PATH);
    for (k, (t, s)) in samples.iter().enumerate() {
        rec.set_time(k as u64, *t)?;
        view.log(&rec, &s.position)?;
        tool_path.push(&view.kinematics().world_from_tool);
        tool_path.log(&rec)?;
        rec.log_scalars(paths::JOINT_POSITIONS, &s.position)?;
        rec.log_scalars(paths::JOINT_VELOCITIES, &s.velocity)?;
        rec.log_scalars(JOINT_ACCELERATIONS, &s.acceleration)?;
    }
    rec.finish()?;
    Ok(())
}

/// Joint accelerations of a plan.
const JOINT_ACCELERATIONS: &str = "plots/joints/qdd";
/// The tool's path of a plan.
const TOOL_PATH: &str = "world/tool_path";
