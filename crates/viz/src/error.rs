//! Errors of the logging layer.

use std::path::PathBuf;

/// What went wrong while setting up or writing a recording; each names its input.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The recording stream could not be created.
    #[error("rerun recording: {0}")]
    Recording(#[from] rerun::RecordingStreamError),
    /// The .rrd file could not be created.
    #[error("rrd file {path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        source: rerun::sink::FileSinkError,
    },
    /// The viewer URL is not a rerun proxy URL (`rerun+http://HOST:PORT/proxy`).
    #[error("viewer URL `{url}`: {reason}")]
    Url {
        /// The URL given.
        url: String,
        /// Why it is refused.
        reason: String,
    },
    /// No rerun viewer executable was found to spawn.
    #[error(
        "no rerun viewer found: set {env} to its path, run `cargo xtask install` (it installs \
         rerun-sdk=={version} into {venv}), or put `rerun` on PATH"
    )]
    ViewerNotFound {
        /// The environment variable consulted.
        env: &'static str,
        /// The version wanted.
        version: &'static str,
        /// The venv `cargo xtask install` makes.
        venv: String,
    },
    /// The viewer could not be spawned.
    #[error("spawning the rerun viewer {executable}: {source}")]
    Spawn {
        /// The executable.
        executable: PathBuf,
        /// Why.
        source: rerun::SpawnError,
    },
    /// Flushing the recording to its sinks failed or timed out.
    #[error("flushing the recording: {0}")]
    Flush(String),
    /// A value to log has the wrong size or is not finite.
    #[error("{what}: {reason}")]
    Input {
        /// The value (`image`, `joint positions`, ...).
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The robot model refused the joint vector.
    #[error("robot model: {0}")]
    Robot(#[from] kinesight_robot::RobotError),
}

impl VizError {
    pub(crate) fn input(what: &'static str, reason: impl Into<String>) -> Self {
        VizError::Input { what, reason: reason.into() }
    }
}
