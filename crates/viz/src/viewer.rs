//! Finding the rerun viewer and CLI.

use std::path::PathBuf;

use crate::error::VizError;

/// The environment variable naming the rerun executable (viewer and CLI).
pub const RERUN_ENV: &str = "KINESIGHT_RERUN";
/// The rerun version the SDK here speaks; the viewer and CLI must match it.
pub const RERUN_VERSION: &str = "0.36.3";
/// The venv `cargo xtask install` puts rerun-sdk in, under the home directory.
pub const VENV_DIR: &str = ".cache/kinesight/rerun-venv";

/// The rerun executable: `$KINESIGHT_RERUN` when set (it must exist), else
/// `~/.cache/kinesight/rerun-venv/bin/rerun` when it exists, else `rerun` on `PATH`.
pub fn rerun_executable() -> Result<PathBuf, VizError> {
    let not_found = || VizError::ViewerNotFound {
        env: RERUN_ENV,
        version: RERUN_VERSION,
        venv: format!("~/{VENV_DIR}"),
    };
    if let Some(path) = std::env::var_os(RERUN_ENV).filter(|p| !p.is_empty()) {
        let path = PathBuf::from(path);
        return if path.is_file() { Ok(path) } else { Err(not_found()) };
    }
    if let Some(home) = std::env::var_os("HOME") {
        let path = PathBuf::from(home).join(VENV_DIR).join("bin").join("rerun");
        if path.is_file() {
            return Ok(path);
        }
    }
    let path = std::env::var_os("PATH").ok_or_else(not_found)?;
    std::env::split_paths(&path)
        .map(|d| d.join("rerun"))
        .find(|p| p.is_file())
        .ok_or_else(not_found)
}
