//! `kinesight plan`: a joint-space trajectory for a robot, point to point or time-optimal along
//! a path through via points, printed as its duration and samples (text or JSON), and with
//! `--rrd`/`--spawn`/`--connect` streamed to rerun (the robot's links at every sample, the
//! tool's path, joint positions, velocities, accelerations and torques).
//!
//! ```text
//! kinesight plan --robot rx90 --goal 0.5,-0.3,1.0,0,0.8,0 --profile jerk-limited --rate 100
//! kinesight plan --robot puma560 --goal 2.2,0.1,-0.9,0.4,-0.6,2 --via 0.9,-0.2,0.2,0.6,0.9,0.7 \
//!     --profile time-optimal --max-torque 97.6,186.4,89.4,24.2,20.1,21.3 --max-velocity 6.5 \
//!     --max-acceleration 50
//! ```

use anyhow::{Context, bail};
use kinesight_robot::{DynamicsOptions, Robot, description};
use kinesight_trajectory::otg::{self, DofLimits, DofState, OtgInput};
use kinesight_trajectory::ptp::{KinematicLimits, PointToPoint};
use kinesight_trajectory::sample::sample_uniform;
use kinesight_trajectory::topp::{
    Discretization, ParameterizedTrajectory, PathDynamics, SplinePath, ToppLimits, ToppOptions,
    ToppSolution,
};
use kinesight_trajectory::{JointSample, JointTrajectory};
use kinesight_trajectory::{topp, topp_ra};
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
    /// Time-optimal along natural cubic splines through the start, the `--via` points and the
    /// goal, under the torque (`--max-torque`), velocity and acceleration limits (section 4.4's
    /// problem on a grid of `--points`).
    TimeOptimal,
}

/// The solver of `--profile time-optimal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ToppSolver {
    /// The second-order cone program (clarabel): the optimum of the discretised problem.
    Socp,
    /// Reachability analysis (TOPP-RA): ten times faster; where a limit's bound decreases with
    /// the speed its greedy profile can be slower than the optimum (by a median 2e-4 on random
    /// paths, up to 9% on coarse grids).
    Reachability,
}

/// Arguments of `kinesight plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// The robot: a shipped name (rx90, puma560, panda, ...) or a .toml / .urdf file.
    #[arg(long)]
    pub robot: String,
    /// The goal configuration, comma-separated joint values (rad or m; "pi/2" and "90deg" are
    /// accepted).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true,
          value_parser = joint_value)]
    pub goal: Vec<f64>,
    /// The start configuration (default: 0 for each joint, or the middle of its limits when 0 is
    /// outside them).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = joint_value)]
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
    /// A via point of `--profile time-optimal` (comma-separated joint values, like --goal);
    /// repeat the flag for more, in order.
    #[arg(long, allow_hyphen_values = true)]
    pub via: Vec<String>,
    /// Torque (or force) limits of `--profile time-optimal` (N m or N): one value for every
    /// joint, or one per joint.
    #[arg(long, value_delimiter = ',')]
    pub max_torque: Option<Vec<f64>>,
    /// Grid points of `--profile time-optimal`.
    #[arg(long, default_value_t = 100)]
    pub points: usize,
    /// The solver of `--profile time-optimal`.
    #[arg(long, value_enum, default_value_t = ToppSolver::Socp)]
    pub topp_solver: ToppSolver,
    /// Stream the samples to rerun (`--rrd PATH`, `--spawn`, `--connect [URL]`; none by
    /// default).
    #[command(flatten)]
    pub rerun: crate::run_command::RerunArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One joint value: a number, "pi/2" or "90deg" (the robot description's syntax).
fn joint_value(text: &str) -> Result<f64, String> {
    description::parse_number(text.trim()).ok_or_else(|| format!("`{text}` is not a number"))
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
    let time_optimal = args.profile == PlanProfile::TimeOptimal;
    if !time_optimal && (!args.via.is_empty() || args.max_torque.is_some()) {
        bail!("--via and --max-torque belong to --profile time-optimal");
    }
    // the path outlives the trajectory that borrows it
    let path = if time_optimal { Some(path_through(&robot, &start, &args)?) } else { None };
    let mut topp_report = None;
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
        PlanProfile::TimeOptimal => {
            let path = path.as_ref().expect("built above for time-optimal");
            let torque = args.max_torque.as_deref().context(
                "--profile time-optimal needs --max-torque (one value or one per joint)",
            )?;
            let limits = ToppLimits {
                max_torque: per_joint("max-torque", torque, n)?,
                max_velocity: Some(velocity.clone()),
                max_acceleration: Some(acceleration.clone()),
            };
            let (solution, report) = time_optimal_solution(&robot, path, &limits, &args)?;
            topp_report = Some(report);
            Box::new(ParameterizedTrajectory { path, solution })
        }
    };
    let samples = sample_uniform(trajectory.as_ref(), args.rate)?;
    let torques = sample_torques(&robot, &samples)?;
    if let Some(options) = args.rerun.options_if_asked() {
        log(&robot, &samples, &torques, &options).context("streaming to rerun")?;
    }
    let profile = clap::ValueEnum::to_possible_value(&args.profile)
        .map_or_else(|| format!("{:?}", args.profile), |v| v.get_name().to_string());
    if args.json {
        let rows: Vec<_> = samples
            .iter()
            .zip(&torques)
            .map(|((t, s), tau): (&(f64, JointSample), &Vec<f64>)| {
                json!({
                    "t": t, "q": s.position, "qd": s.velocity, "qdd": s.acceleration, "tau": tau
                })
            })
            .collect();
        let out = json!({
            "robot": robot.name,
            "profile": profile,
            "start": start,
            "goal": args.goal,
            "duration": trajectory.duration(),
            "rate": args.rate,
            "time_optimal": topp_report,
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
        if let Some(r) = &topp_report {
            println!(
                "time-optimal: {} on {} grid points ({} iterations); largest use of the \
                 torque / velocity / acceleration limits {:.6} / {:.6} / {:.6}",
                r["solver"].as_str().unwrap_or("?"),
                r["points"],
                r["iterations"],
                r["torque_usage"].as_f64().unwrap_or(f64::NAN),
                r["velocity_usage"].as_f64().unwrap_or(f64::NAN),
                r["acceleration_usage"].as_f64().unwrap_or(f64::NAN),
            );
        }
        let header: Vec<String> = (1..=n).map(|j| format!("q{j}")).collect();
        println!("{:>10}  {}", "t", header.iter().map(|h| format!("{h:>10}")).collect::<String>());
        for (t, s) in &samples {
            let q: String = s.position.iter().map(|v| format!("{v:>10.5}")).collect();
            println!("{t:>10.4}  {q}");
        }
    }
    Ok(())
}

/// The path of `--profile time-optimal`: natural cubic splines through the start, the via
/// points and the goal, checked against the joint limits on a fine grid.
fn path_through(robot: &Robot, start: &[f64], args: &PlanArgs) -> anyhow::Result<SplinePath> {
    let mut waypoints = vec![start.to_vec()];
    for (i, text) in args.via.iter().enumerate() {
        let q = text
            .split(',')
            .map(joint_value)
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow::anyhow!("--via {} (`{text}`): {e}", i + 1))?;
        check_configuration(robot, &format!("via {}", i + 1), &q)?;
        waypoints.push(q);
    }
    waypoints.push(args.goal.clone());
    let path = SplinePath::through(&waypoints)?;
    let n = robot.dof();
    let (mut q, mut qs, mut qss) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..=1000 {
        let s = k as f64 / 1000.0;
        kinesight_trajectory::topp::GeometricPath::eval(&path, s, &mut q, &mut qs, &mut qss);
        for (j, joint) in robot.joints().iter().enumerate() {
            if let Some(l) = joint.limits
                && !l.contains(q[j])
            {
                bail!(
                    "the spline through the via points takes joint {} to {:.4}, outside its \
                     limits [{}, {}], at s = {s:.3}: move or add via points",
                    j + 1,
                    q[j],
                    l.lower,
                    l.upper
                );
            }
        }
    }
    Ok(path)
}

/// Solves `--profile time-optimal` and reports the solver, its effort and how much of each
/// limit the profile uses (1 = active somewhere).
fn time_optimal_solution(
    robot: &Robot,
    path: &SplinePath,
    limits: &ToppLimits,
    args: &PlanArgs,
) -> anyhow::Result<(ToppSolution, serde_json::Value)> {
    if args.points < 3 {
        bail!("--points must be at least 3, got {}", args.points);
    }
    let d = PathDynamics::compute(robot, path, args.points)?;
    let options = ToppOptions::default();
    let solution = match args.topp_solver {
        ToppSolver::Socp => topp::parameterize(&d, limits, &options)?,
        ToppSolver::Reachability => topp_ra::parameterize(&d, limits, &options)?,
    };
    let usage = solution.usage(&d, limits, Discretization::default());
    let largest = |f: fn(&topp::IntervalUsage) -> f64| usage.iter().map(f).fold(0.0, f64::max);
    let solver = clap::ValueEnum::to_possible_value(&args.topp_solver)
        .map_or_else(|| format!("{:?}", args.topp_solver), |v| v.get_name().to_string());
    let report = json!({
        "solver": solver,
        "points": args.points,
        "iterations": solution.iterations,
        "torque_usage": largest(|u| u.torque),
        "velocity_usage": largest(|u| u.velocity),
        "acceleration_usage": largest(|u| u.acceleration),
    });
    Ok((solution, report))
}

/// The joint torques each sample needs: the inverse dynamics with gravity and rotor inertia,
/// without friction (what `--max-torque` bounds).
fn sample_torques(robot: &Robot, samples: &[(f64, JointSample)]) -> anyhow::Result<Vec<Vec<f64>>> {
    let options = DynamicsOptions { gravity: true, friction: false, rotor_inertia: true };
    let mut data = robot.dynamics_data();
    samples
        .iter()
        .map(|(_, s)| {
            let tau = robot.inverse_dynamics(
                &s.position,
                &s.velocity,
                &s.acceleration,
                None,
                options,
                &mut data,
            )?;
            Ok(tau.as_slice().to_vec())
        })
        .collect()
}

/// Streams the samples: `frame` = sample number, `sim_time` = its time.
fn log(
    robot: &Robot,
    samples: &[(f64, JointSample)],
    torques: &[Vec<f64>],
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
        (paths::JOINT_TORQUES, "tau"),
    ] {
        let names: Vec<String> = (1..=n).map(|j| format!("{symbol}_{j}")).collect();
        rec.log_series_names(path, &names)?;
    }
    let mut tool_path = Track3::new(TOOL_PATH, Color::PATH);
    for (k, ((t, s), tau)) in samples.iter().zip(torques).enumerate() {
        rec.set_time(k as u64, *t)?;
        view.log(&rec, &s.position)?;
        tool_path.push(&view.kinematics().world_from_tool);
        tool_path.log(&rec)?;
        rec.log_scalars(paths::JOINT_POSITIONS, &s.position)?;
        rec.log_scalars(paths::JOINT_VELOCITIES, &s.velocity)?;
        rec.log_scalars(JOINT_ACCELERATIONS, &s.acceleration)?;
        rec.log_scalars(paths::JOINT_TORQUES, tau)?;
    }
    rec.finish()?;
    Ok(())
}

/// Joint accelerations of a plan.
const JOINT_ACCELERATIONS: &str = "plots/joints/qdd";
/// The tool's path of a plan.
const TOOL_PATH: &str = "world/tool_path";
