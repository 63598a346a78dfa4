//! `kinesight`: the command-line application.

mod robot_command;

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
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Robot { command } => robot_command::run(command),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
