//! `kinesight robot info|fk|jacobian|ik`: the robot models from the command line, readable or as
//! JSON (`--json`) for scripts.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use kinesight::robot::igm::Rx90Igm;
use kinesight::robot::ik::{IkOptions, IkSolver};
use kinesight::robot::{DynamicsOptions, Frame, JointType, Robot, description, dexterity};
use kinesight::spatial::{Pose, pose_from_vector, theta_u};
use nalgebra::{DMatrix, DVector, Matrix4, Vector6};
use serde_json::{Value, json};

/// The robot subcommands.
#[derive(Subcommand)]
pub enum RobotCommand {
    /// The description: joints, parameters, limits, base and tool frames.
    Info(RobotArg),
    /// The direct geometric model: the tool pose (and every link frame with --all).
    Fk {
        #[command(flatten)]
        robot: RobotArg,
        #[command(flatten)]
        q: JointArg,
        /// Print every link frame too.
        #[arg(long)]
        all: bool,
    },
    /// The kinematic Jacobian, its rank, singular values and dexterity measures.
    Jacobian {
        #[command(flatten)]
        robot: RobotArg,
        #[command(flatten)]
        q: JointArg,
        /// Projection frame: base, world, tool or link:N.
        #[arg(long, default_value = "base", value_parser = parse_frame)]
        frame: Frame,
        /// The point whose velocity the Jacobian gives: tool or link:N (fixed to the last link).
        #[arg(long, default_value = "tool", value_parser = parse_frame)]
        point: Frame,
    },
    /// The dynamic model at one state: torques (with --qdd) or accelerations (with --tau), and
    /// the inertia matrix A, the Coriolis/centrifugal torques C qd and the gravity torques Q.
    Dynamics {
        #[command(flatten)]
        robot: RobotArg,
        #[command(flatten)]
        q: JointArg,
        /// Joint velocities (default zero).
        #[arg(long, allow_hyphen_values = true, value_parser = parse_joints)]
        qd: Option<Values>,
        /// Joint accelerations: print the inverse dynamic model's torques.
        #[arg(long, allow_hyphen_values = true, value_parser = parse_joints, conflicts_with = "tau")]
        qdd: Option<Values>,
        /// Joint torques: print the direct dynamic model's accelerations.
        #[arg(long, allow_hyphen_values = true, value_parser = parse_joints)]
        tau: Option<Values>,
        /// Leave friction out.
        #[arg(long)]
        no_friction: bool,
        /// Leave gravity out.
        #[arg(long)]
        no_gravity: bool,
        /// Leave the rotor inertias out.
        #[arg(long)]
        no_rotor_inertia: bool,
    },
    /// The inverse geometric model: joint values that put the tool at a target pose.
    Ik {
        #[command(flatten)]
        robot: RobotArg,
        /// Target world_from_tool as a pose vector tx,ty,tz,tux,tuy,tuz (m, rad; theta-u as ViSP).
        #[arg(long, allow_hyphen_values = true, value_parser = parse_pose)]
        target: Pose,
        /// closed (all branches, RX-90-type arms), numeric (any chain), or auto.
        #[arg(long, default_value = "auto")]
        method: String,
        /// The current joint values: the numeric solver's start, the closed form's fallback at
        /// singularities (default: the middle of the joint limits).
        #[arg(long, allow_hyphen_values = true, value_parser = parse_joints)]
        start: Option<Values>,
    },
}

/// The robot argument shared by every subcommand.
#[derive(Args)]
pub struct RobotArg {
    /// A shipped robot (rx90, puma560, panda, planar2r, planar3r) or a .toml / .urdf file.
    pub robot: String,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Joint values.
#[derive(Args)]
pub struct JointArg {
    /// Joint values, comma separated (rad or m; "pi/2" and "90deg" are accepted).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_joints)]
    pub q: Values,
}

/// A list of numbers given as one comma-separated argument.
#[derive(Clone, Debug)]
pub struct Values(pub Vec<f64>);

fn parse_joints(text: &str) -> std::result::Result<Values, String> {
    parse_numbers(text).map(Values)
}

fn parse_numbers(text: &str) -> std::result::Result<Vec<f64>, String> {
    text.split([',', ' '])
        .filter(|s| !s.is_empty())
        .map(|s| description::parse_number(s).ok_or_else(|| format!("`{s}` is not a number")))
        .collect()
}

fn parse_pose(text: &str) -> std::result::Result<Pose, String> {
    let v = parse_numbers(text)?;
    if v.len() != 6 {
        return Err(format!("a pose vector has 6 values (tx,ty,tz,tux,tuy,tuz), got {}", v.len()));
    }
    Ok(pose_from_vector(&Vector6::from_column_slice(&v)))
}

fn parse_frame(text: &str) -> std::result::Result<Frame, String> {
    match text {
        "base" => Ok(Frame::Base),
        "world" => Ok(Frame::World),
        "tool" => Ok(Frame::Tool),
        other => other
            .strip_prefix("link:")
            .and_then(|n| n.parse().ok())
            .map(Frame::Link)
            .ok_or_else(|| format!("`{other}`: expected base, world, tool or link:N")),
    }
}

fn load(arg: &RobotArg) -> Result<Robot> {
    description::load(&arg.robot).with_context(|| format!("loading robot `{}`", arg.robot))
}

/// Runs one robot subcommand.
pub fn run(command: RobotCommand) -> Result<()> {
    match command {
        RobotCommand::Info(arg) => info(&load(&arg)?, arg.json),
        RobotCommand::Fk { robot, q, all } => fk(&load(&robot)?, &q.q.0, all, robot.json),
        RobotCommand::Jacobian { robot, q, frame, point } => {
            jacobian(&load(&robot)?, &q.q.0, frame, point, robot.json)
        }
        RobotCommand::Dynamics {
            robot,
            q,
            qd,
            qdd,
            tau,
            no_friction,
            no_gravity,
            no_rotor_inertia,
        } => {
            let options = DynamicsOptions {
                gravity: !no_gravity,
                friction: !no_friction,
                rotor_inertia: !no_rotor_inertia,
            };
            dynamics(
                &load(&robot)?,
                &q.q.0,
                qd.map(|v| v.0),
                qdd.map(|v| v.0),
                tau.map(|v| v.0),
                options,
                robot.json,
            )
        }
        RobotCommand::Ik { robot, target, method, start } => {
            ik(&load(&robot)?, &target, &method, start.map(|v| v.0), robot.json)
        }
    }
}

fn info(robot: &Robot, json: bool) -> Result<()> {
    if json {
        let joints: Vec<Value> = robot
            .joints()
            .iter()
            .map(|j| {
                json!({
                    "name": j.name,
                    "sigma": j.joint_type.sigma(),
                    "mdh": j.mdh.map(|p| json!({"beta": p.beta, "alpha": p.alpha, "d": p.d, "theta": p.theta, "r": p.r})),
                    "placement": matrix_rows(&j.placement().to_homogeneous()),
                    "theta": j.theta,
                    "r": j.r,
                    "limits": j.limits.map(|l| [l.lower, l.upper]),
                })
            })
            .collect();
        let out = json!({
            "name": robot.name,
            "dof": robot.dof(),
            "joints": joints,
            "base": matrix_rows(&robot.base.to_homogeneous()),
            "tool": matrix_rows(&robot.tool.to_homogeneous()),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{}: {} joints", robot.name, robot.dof());
    println!(
        "{:>3} {:<9} {:>5} {:>10} {:>10} {:>10} {:>10} {:>10}   limits",
        "j", "name", "sigma", "beta", "alpha", "d", "theta", "r"
    );
    for (i, j) in robot.joints().iter().enumerate() {
        let limits = j
            .limits
            .map(|l| match j.joint_type {
                JointType::Revolute => {
                    format!("[{:.1}, {:.1}] deg", l.lower.to_degrees(), l.upper.to_degrees())
                }
                JointType::Prismatic => format!("[{:.4}, {:.4}] m", l.lower, l.upper),
            })
            .unwrap_or_else(|| "none".into());
        match j.mdh {
            Some(p) => println!(
                "{:>3} {:<9} {:>5} {:>10.6} {:>10.6} {:>10.6} {:>10.6} {:>10.6}   {limits}",
                i + 1,
                j.name,
                j.joint_type.sigma(),
                p.beta,
                p.alpha,
                p.d,
                p.theta,
                p.r
            ),
            None => {
                println!(
                    "{:>3} {:<9} {:>5}  placement {}, then theta {:.6}, r {:.6}   {limits}",
                    i + 1,
                    j.name,
                    j.joint_type.sigma(),
                    pose_text(j.placement()),
                    j.theta,
                    j.r
                );
            }
        }
    }
    println!("base Z (world_from_base): {}", pose_text(&robot.base));
    println!("tool E (flange_from_tool): {}", pose_text(&robot.tool));
    Ok(())
}

fn fk(robot: &Robot, q: &[f64], all: bool, json: bool) -> Result<()> {
    let mut data = robot.kinematics_data();
    let tool = *robot.forward_kinematics(q, &mut data)?;
    if json {
        let mut out = pose_json(&tool);
        out["robot"] = json!(robot.name);
        out["q"] = json!(q);
        if all {
            out["world_from_link"] =
                data.world_from_link.iter().map(pose_json).collect::<Vec<_>>().into();
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!("{} at q = {}", robot.name, vector_text(q));
    if all {
        for (j, pose) in data.world_from_link.iter().enumerate() {
            println!("world_from_link{}: {}", j + 1, pose_text(pose));
        }
    }
    println!("world_from_tool =\n{}", matrix_text(&tool.to_homogeneous()));
    println!("position (m):  {}", vector_text(tool.translation.vector.as_slice()));
    println!("theta-u (rad): {}", vector_text(theta_u(&tool.rotation).as_slice()));
    let (r, p, y) = tool.rotation.euler_angles();
    println!("rpy (rad):     {}", vector_text(&[r, p, y]));
    Ok(())
}

fn jacobian(robot: &Robot, q: &[f64], frame: Frame, point: Frame, json: bool) -> Result<()> {
    let mut data = robot.kinematics_data();
    let j = robot.jacobian_of_point(q, &mut data, point, frame)?;
    let j = DMatrix::from_iterator(6, robot.dof(), j.iter().copied());
    let measures = dexterity::measures(&j);
    let determinant = dexterity::determinant(&j);
    if json {
        let out = json!({
            "robot": robot.name,
            "q": q,
            "frame": format!("{frame:?}"),
            "point": format!("{point:?}"),
            "jacobian": (0..6).map(|r| j.row(r).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
            "singular_values": measures.singular_values.as_slice(),
            "rank": measures.rank,
            "determinant": determinant,
            "lowest_singular_value": measures.lowest_singular_value,
            "manipulability": measures.manipulability,
            "condition_number": measures.condition_number,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} at q = {}: Jacobian of the {point:?} origin, projected in {frame:?} (rows v, omega)",
        robot.name,
        vector_text(q)
    );
    println!("{}", matrix_text(&j));
    println!("singular values: {}", vector_text(measures.singular_values.as_slice()));
    println!("rank: {}", measures.rank);
    if let Some(det) = determinant {
        println!("det: {det:.10}");
    }
    println!("manipulability sqrt(det(J J^T)): {:.10}", measures.manipulability);
    println!("condition number: {:.6}", measures.condition_number);
    println!("lowest singular value: {:.10}", measures.lowest_singular_value);
    Ok(())
}

fn dynamics(
    robot: &Robot,
    q: &[f64],
    qd: Option<Vec<f64>>,
    qdd: Option<Vec<f64>>,
    tau: Option<Vec<f64>>,
    options: DynamicsOptions,
    json: bool,
) -> Result<()> {
    let n = robot.dof();
    let qd = qd.unwrap_or_else(|| vec![0.0; n]);
    let mut data = robot.dynamics_data();
    let inertia = robot.inertia_matrix(q, options, &mut data)?.clone();
    let zero = vec![0.0; n];
    let no_gravity = DynamicsOptions { gravity: false, friction: false, ..options };
    let coriolis = robot.inverse_dynamics(q, &qd, &zero, None, no_gravity, &mut data)?.clone();
    let gravity = if options.gravity {
        robot.gravity_torques(q, &mut data)?.clone()
    } else {
        DVector::zeros(n)
    };
    let mut friction = vec![0.0; n];
    if options.friction {
        robot.friction_torques(&qd, &mut friction)?;
    }
    let (label, result) = match (&qdd, &tau) {
        (Some(qdd), None) => {
            ("tau", robot.inverse_dynamics(q, &qd, qdd, None, options, &mut data)?.clone())
        }
        (None, Some(tau)) => {
            ("qdd", robot.forward_dynamics(q, &qd, tau, None, options, &mut data)?.clone())
        }
        _ => bail!("give --qdd (inverse dynamics) or --tau (direct dynamics)"),
    };
    if json {
        let out = json!({
            "robot": robot.name,
            "q": q,
            "qd": qd,
            "qdd": qdd,
            "tau": tau,
            label: result.as_slice(),
            "inertia_matrix": (0..n).map(|r| inertia.row(r).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
            "coriolis_torques": coriolis.as_slice(),
            "gravity_torques": gravity.as_slice(),
            "friction_torques": friction,
            "options": {"gravity": options.gravity, "friction": options.friction, "rotor_inertia": options.rotor_inertia},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} at q = {}, qd = {} (gravity {}, friction {}, rotor inertia {})",
        robot.name,
        vector_text(q),
        vector_text(&qd),
        on_off(options.gravity),
        on_off(options.friction),
        on_off(options.rotor_inertia)
    );
    match label {
        "tau" => println!("tau (N m | N) = {}", vector_text(result.as_slice())),
        _ => println!("qdd (rad/s^2 | m/s^2) = {}", vector_text(result.as_slice())),
    }
    println!("inertia matrix A(q) =\n{}", matrix_text(&inertia));
    println!("C(q, qd) qd = {}", vector_text(coriolis.as_slice()));
    println!("Q(q)        = {}", vector_text(gravity.as_slice()));
    println!("friction    = {}", vector_text(&friction));
    Ok(())
}

fn on_off(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

fn ik(
    robot: &Robot,
    target: &Pose,
    method: &str,
    start: Option<Vec<f64>>,
    json: bool,
) -> Result<()> {
    let start = match start {
        Some(q) => {
            robot.check_joints(&q)?;
            q
        }
        None => robot.joints().iter().map(|j| j.limits.map_or(0.0, |l| l.middle())).collect(),
    };
    let closed = match method {
        "closed" => Some(Rx90Igm::new(robot)?),
        "auto" => Rx90Igm::new(robot).ok(),
        "numeric" => None,
        other => bail!("unknown method `{other}`: closed, numeric or auto"),
    };
    if let Some(igm) = closed {
        let solutions = igm.solve(target, &start)?;
        let nearest = solutions.nearest(&start);
        if json {
            let branches: Vec<Value> = solutions
                .branches
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    json!({
                        "branch": i,
                        "q": b.q,
                        "reachable": b.reachable,
                        "within_limits": b.within_limits,
                        "wrist_singular": b.wrist_singular,
                    })
                })
                .collect();
            let out = json!({
                "robot": robot.name,
                "method": "closed",
                "branches": branches,
                "shoulder_singular": solutions.shoulder_singular,
                "nearest": nearest,
            });
            println!("{}", serde_json::to_string_pretty(&out)?);
            return Ok(());
        }
        println!(
            "{}: closed-form IGM (Paul's method, Example 1.3), {} of 8 branches reachable, {} within limits",
            robot.name,
            solutions.reachable_count(),
            solutions.valid_count()
        );
        if solutions.shoulder_singular {
            println!("shoulder singularity: theta1 taken from the start configuration");
        }
        for (i, b) in solutions.branches.iter().enumerate() {
            let status = match (b.reachable, b.within_limits) {
                (false, _) => "unreachable",
                (true, false) => "outside the joint limits",
                (true, true) => "ok",
            };
            let mark = if Some(i) == nearest { "  <- nearest to the start" } else { "" };
            let wrist = if b.wrist_singular { " (wrist singular)" } else { "" };
            println!("  branch {i}: {} {status}{wrist}{mark}", vector_text(&b.q));
        }
        if solutions.reachable_count() == 0 {
            bail!("the target is outside the workspace");
        }
        return Ok(());
    }
    let mut solver = IkSolver::new(robot, IkOptions { restarts: 20, ..IkOptions::default() });
    let mut q = start.clone();
    let report = solver.solve(robot, target, &mut q)?;
    if json {
        let out = json!({
            "robot": robot.name,
            "method": "numeric",
            "q": q,
            "residual": report.residual,
            "iterations": report.iterations,
            "attempts": report.attempts,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{}: numeric IGM (damped least squares, joint limits enforced) from {}",
        robot.name,
        vector_text(&start)
    );
    println!("q = {}", vector_text(&q));
    println!(
        "residual {:.3e} after {} iterations ({} attempt(s))",
        report.residual, report.iterations, report.attempts
    );
    Ok(())
}

fn matrix_rows(m: &Matrix4<f64>) -> Vec<Vec<f64>> {
    (0..4).map(|r| m.row(r).iter().copied().collect()).collect()
}

fn pose_json(pose: &Pose) -> Value {
    json!({
        "matrix": matrix_rows(&pose.to_homogeneous()),
        "position": pose.translation.vector.as_slice(),
        "theta_u": theta_u(&pose.rotation).as_slice(),
    })
}

fn vector_text(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.6}")).collect();
    format!("[{}]", items.join(", "))
}

fn pose_text(p: &Pose) -> String {
    format!(
        "t = {}, theta-u = {}",
        vector_text(p.translation.vector.as_slice()),
        vector_text(theta_u(&p.rotation).as_slice())
    )
}

fn matrix_text<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> String {
    (0..m.nrows())
        .map(|r| {
            let cells: Vec<String> =
                (0..m.ncols()).map(|c| format!("{:>13.9}", m[(r, c)])).collect();
            format!("  [{}]", cells.join(" "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}
