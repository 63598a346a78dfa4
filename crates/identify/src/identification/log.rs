//! Joint log files: the CSV format of `kinesight identify`, the Franka (Gaz et al. 2019) folder
//! format, and the residual CSV written for plots.
//!
//! # CSV log
//!
//! ```text
//! # comments start with '#'
//! t,q1,q2,...,qn,qd1,...,qdn,tau1,...,taun
//! 0.000,0.1,...
//! ```
//!
//! One header line, then one row per instant, comma-separated, SI units (s, rad or m, rad/s,
//! Nm or N). Columns may come in any order; names are case-insensitive: `t` (or `time`), `q1..qn`
//! (required), `qd1..qdn` (optional logged velocities), and either `tau1..taun` (joint torques) or
//! `u1..un` (current references, converted by [1.167] with per-joint gains `G_T` [1.168]).
//!
//! # Franka folder
//!
//! The `rbt_log` folder of Gaz et al.'s exciting trajectory
//! (`exciting_traj_{time,positions,velocity,torques}.txt`): one number per line, sample-major,
//! n values per sample (the time file has one per sample). The folder itself, or a folder with
//! `rbt_log/` or `matlab/data/Exciting_Traj/Trajectory_1/rbt_log/` inside, is accepted.

use std::path::{Path, PathBuf};

use nalgebra::DMatrix;

use super::IdentificationError;
use super::data::RawLog;
use super::signal::torques_from_currents;

fn log_error(path: &Path, line: Option<usize>, problem: impl Into<String>) -> IdentificationError {
    IdentificationError::Log { path: path.to_path_buf(), line, problem: problem.into() }
}

fn read(path: &Path) -> Result<String, IdentificationError> {
    std::fs::read_to_string(path)
        .map_err(|source| IdentificationError::Io { path: path.to_path_buf(), source })
}

/// Reads a CSV log of a robot with `dof` joints (see the module documentation). `gains` are the
/// torque gains G_T per joint, needed when the log has currents `u1..un` instead of torques.
pub fn read_csv_log(
    path: &Path,
    dof: usize,
    gains: Option<&[f64]>,
) -> Result<RawLog, IdentificationError> {
    parse_csv_log(&read(path)?, path, dof, gains)
}

/// Parses a CSV log; `path` names it in error messages.
pub fn parse_csv_log(
    text: &str,
    path: &Path,
    dof: usize,
    gains: Option<&[f64]>,
) -> Result<RawLog, IdentificationError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(log_error(path, None, "empty file: a header `t,q1..qn,tau1..taun` is needed"));
    };
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_ascii_lowercase()).collect();
    let find = |name: &str| names.iter().position(|n| n == name);
    let time = find("t").or_else(|| find("time")).ok_or_else(|| {
        log_error(path, Some(header_line), "no time column (`t` or `time`) in the header")
    })?;
    let series = |prefix: &str,
                  required: bool|
     -> Result<Option<Vec<usize>>, IdentificationError> {
        let found: Vec<Option<usize>> = (1..=dof).map(|j| find(&format!("{prefix}{j}"))).collect();
        match found.iter().filter(|f| f.is_some()).count() {
            0 if !required => Ok(None),
            k if k == dof => Ok(Some(found.into_iter().flatten().collect())),
            _ => Err(log_error(
                path,
                Some(header_line),
                format!("the header needs all of {prefix}1..{prefix}{dof} for a {dof}-joint robot"),
            )),
        }
    };
    let q_cols = series("q", true)?.unwrap_or_default();
    let qd_cols = series("qd", false)?;
    let tau_cols = series("tau", false)?;
    let u_cols = series("u", false)?;
    let (torque_cols, currents) = match (tau_cols, u_cols) {
        (Some(t), None) => (t, false),
        (None, Some(u)) => (u, true),
        (Some(_), Some(_)) => {
            return Err(log_error(
                path,
                Some(header_line),
                "give torques `tau` or currents `u`, not both",
            ));
        }
        (None, None) => {
            return Err(log_error(
                path,
                Some(header_line),
                format!("no torque columns: give tau1..tau{dof} (or currents u1..u{dof})"),
            ));
        }
    };
    if currents && gains.is_none() {
        return Err(log_error(
            path,
            Some(header_line),
            "the log has currents u1..un: torque gains G_T = N Ka Kt [1.168] are needed",
        ));
    }
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (line, text) in lines {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(log_error(
                path,
                Some(line),
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let mut row = Vec::with_capacity(fields.len());
        for (f, name) in fields.iter().zip(&names) {
            let v: f64 = f.parse().map_err(|_| {
                log_error(path, Some(line), format!("`{f}` (column `{name}`) is not a number"))
            })?;
            if !v.is_finite() {
                return Err(log_error(path, Some(line), format!("column `{name}` is not finite")));
            }
            row.push(v);
        }
        rows.push(row);
    }
    if rows.len() < 2 {
        return Err(log_error(
            path,
            None,
            format!("{} data rows: a log needs at least 2", rows.len()),
        ));
    }
    let e = rows.len();
    let column = |cols: &[usize]| DMatrix::from_fn(e, cols.len(), |k, j| rows[k][cols[j]]);
    let time: Vec<f64> = rows.iter().map(|r| r[time]).collect();
    let q = column(&q_cols);
    let qd = qd_cols.map(|c| column(&c));
    let mut tau = column(&torque_cols);
    if currents && let Some(g) = gains {
        tau = torques_from_currents(&tau, g)?;
    }
    Ok(RawLog { time, q, qd, tau })
}

/// Finds the folder holding `*_positions.txt` among `dir`, `dir/rbt_log` and
/// `dir/matlab/data/Exciting_Traj/Trajectory_1/rbt_log`.
pub fn find_franka_folder(dir: &Path) -> Option<PathBuf> {
    let candidates = [
        dir.to_path_buf(),
        dir.join("rbt_log"),
        dir.join("matlab/data/Exciting_Traj/Trajectory_1/rbt_log"),
    ];
    candidates.into_iter().find(|d| prefixed(d).is_some())
}

/// The common prefix of the four files in a folder (`exciting_traj_` for Gaz et al.'s).
fn prefixed(dir: &Path) -> Option<String> {
    let entries = std::fs::read_dir(dir).ok()?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if let Some(prefix) = name.strip_suffix("positions.txt") {
            return Some(prefix.to_string());
        }
    }
    None
}

fn numbers(path: &Path) -> Result<Vec<f64>, IdentificationError> {
    let text = read(path)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        for token in line.split_whitespace() {
            let v: f64 = token
                .parse()
                .map_err(|_| log_error(path, Some(i + 1), format!("`{token}` is not a number")))?;
            if !v.is_finite() {
                return Err(log_error(path, Some(i + 1), "not a finite number"));
            }
            out.push(v);
        }
    }
    Ok(out)
}

/// Reads a Franka log folder (see the module documentation) of a `dof`-joint robot.
pub fn read_franka_log(dir: &Path, dof: usize) -> Result<RawLog, IdentificationError> {
    let folder = find_franka_folder(dir).ok_or_else(|| {
        log_error(dir, None, "no `*positions.txt` here, in `rbt_log/`, or in `matlab/data/Exciting_Traj/Trajectory_1/rbt_log/`")
    })?;
    let prefix = prefixed(&folder).unwrap_or_default();
    let file = |kind: &str| folder.join(format!("{prefix}{kind}.txt"));
    let time = numbers(&file("time"))?;
    let e = time.len();
    let matrix = |kind: &str| -> Result<DMatrix<f64>, IdentificationError> {
        let path = file(kind);
        let v = numbers(&path)?;
        if v.len() != e * dof {
            return Err(log_error(
                &path,
                None,
                format!("{} values, expected {e} samples x {dof} joints = {}", v.len(), e * dof),
            ));
        }
        Ok(DMatrix::from_row_slice(e, dof, &v))
    };
    let q = matrix("positions")?;
    let tau = matrix("torques")?;
    let qd = if file("velocity").exists() { Some(matrix("velocity")?) } else { None };
    Ok(RawLog { time, q, qd, tau })
}

/// Writes the residual plot data: a CSV with `t, tau_measured_j, tau_predicted_j` per joint
/// (`measured` and `predicted` in the system's joint-major row order, `e` instants per joint).
pub fn write_residual_csv(
    path: &Path,
    time: &[f64],
    measured: &[f64],
    predicted: &[f64],
    dof: usize,
) -> Result<(), IdentificationError> {
    let e = time.len();
    if measured.len() != e * dof || predicted.len() != e * dof {
        return Err(IdentificationError::Length {
            what: "the residual data".into(),
            expected: e * dof,
            got: measured.len().min(predicted.len()),
        });
    }
    let mut out = String::from("t");
    for j in 1..=dof {
        out.push_str(&format!(",tau_measured_{j},tau_predicted_{j}"));
    }
    out.push('\n');
    for k in 0..e {
        out.push_str(&format!("{}", time[k]));
        for j in 0..dof {
            out.push_str(&format!(",{},{}", measured[j * e + k], predicted[j * e + k]));
        }
        out.push('\n');
    }
    std::fs::write(path, out)
        .map_err(|source| IdentificationError::Io { path: path.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_log_parses_and_names_errors() {
        let text = "# a log\nt,q1,q2,tau1,tau2\n0,0.1,0.2,1,2\n0.01,0.11,0.21,1.1,2.1\n";
        let log = parse_csv_log(text, Path::new("x.csv"), 2, None).unwrap();
        assert_eq!(log.time, vec![0.0, 0.01]);
        assert_eq!(log.q[(1, 1)], 0.21);
        assert!(log.qd.is_none());
        assert_eq!(log.tau[(1, 0)], 1.1);
        let currents = "t,q1,u1\n0,0,1\n1,0,2\n";
        let log = parse_csv_log(currents, Path::new("u.csv"), 1, Some(&[3.0])).unwrap();
        assert_eq!(log.tau[(1, 0)], 6.0);
        assert!(parse_csv_log(currents, Path::new("u.csv"), 1, None).is_err());
        let bad = "t,q1,tau1\n0,0,1\n1,x,2\n";
        let e = parse_csv_log(bad, Path::new("bad.csv"), 1, None).unwrap_err().to_string();
        assert!(e.contains("bad.csv:3") && e.contains("`x`"), "{e}");
        assert!(parse_csv_log("t,q1\n0,1\n1,2\n", Path::new("n.csv"), 1, None).is_err());
        assert!(parse_csv_log("t,q1,tau1\n0,1,2,3\n", Path::new("n.csv"), 1, None).is_err());
    }
}
