//! `kinesight`: the command-line application.

mod calibrate_command;
mod detect_command;
mod identify_command;
mod plan_command;
mod press_command;
mod replay_command;
mod robot_command;
mod run_command;

use clap::{Parser, Subcommand};

/// Vision-guided robot control: robot models today; the servo pipeline as it lands.
#[derive(Parser)]
#[command(name = "kinesight", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Geometric and kinematic models of a serial robot (a shipped name or a .toml/.urdf file).
    Robot {
        #[command(subcommand)]
        command: robot_command::RobotCommand,
    },
    /// Dynamic identification from a joint log: base parameters with relative standard
    /// deviations, residuals, and optionally the physically consistent fit.
    Identify(identify_command::IdentifyArgs),
    /// AprilTag detection in images: ids, corners and, with a camera, both pose solutions.
    Detect(detect_command::DetectArgs),
    /// Camera calibration from chessboard images: intrinsics, distortion, per-view errors.
    Calibrate(calibrate_command::CalibrateArgs),
    /// Run a closed-loop scenario (arm, rendered camera, detector, visual law, computed torque)
    /// through the threaded pipeline, or a feature-level one, and report the convergence.
    Run(run_command::RunArgs),
    /// Replay a recorded dataset or a video file through tag detection and pose.
    Replay(replay_command::ReplayArgs),
    /// Read a live camera device (`--camera 0`) through tag detection and pose, optionally
    /// recording it as a dataset; until `--frames` or Ctrl-C.
    Capture(replay_command::CaptureArgs),
    /// The vision-then-force scenario: IBVS onto a plate, then press 10 N while sliding 5 cm
    /// (hybrid force/position control), streamed to rerun.
    Press(press_command::PressArgs),
    /// Plan a joint trajectory to a goal (quintic, trapezoidal, smoothed, jerk-limited, double-S, or
    /// time-optimal under torque limits along a path through via points).
    Plan(plan_command::PlanArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Robot { command } => robot_command::run(command),
        Command::Identify(args) => identify_command::run(args),
        Command::Detect(args) => detect_command::run(args),
        Command::Calibrate(args) => calibrate_command::run(args),
        Command::Run(args) => run_command::run(args),
        Command::Replay(args) => replay_command::run(args),
        Command::Capture(args) => {
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = stop.clone();
            // a second Ctrl-C is not caught again: the default handler ends the process
            let _ =
                ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst));
            replay_command::capture(args, stop)
        }
        Command::Press(args) => press_command::run(args),
        Command::Plan(args) => plan_command::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
