//! The dataset format (datasets/README.md): file names, the `frames.csv` header and its rows.
//!
//! ```text
//! DIR/camera.yaml        the camera (OpenCV FileStorage or ROS camera_info YAML)
//! DIR/frames.csv         one row per frame
//! DIR/frames/000000.png  the frames (PNG or JPEG, gray or colour)
//! ```
//!
//! `frames.csv` starts with the comment `# kinesight dataset format 1` (or `2`), then the header
//! `index,timestamp,file,cMo_tx,cMo_ty,cMo_tz,cMo_tux,cMo_tuy,cMo_tuz[,q1,...,qn]` (version 2:
//! then `[,qd_cmd1,...,qd_cmdn]`, the joint velocities commanded at the frame), then one row per
//! frame. Lines starting with `#` are comments. Numbers are written in Rust's shortest
//! round-trip form, so reading gives back exactly the `f64` that was written. Empty cells are
//! unknown values: a timestamp, the ground-truth pose (all six or none), the joints or the
//! command (all or none).

use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

use nalgebra::Vector6;

/// The camera file's name in a dataset folder.
pub const CAMERA_FILE: &str = "camera.yaml";
/// The frame list's name in a dataset folder.
pub const FRAMES_CSV: &str = "frames.csv";
/// The sub-folder the recorder writes frames to.
pub const FRAMES_DIR: &str = "frames";
/// The newest format version, which this crate writes when commands are recorded (version 1
/// otherwise, byte for byte what earlier readers read) and reads with version 1.
pub const FORMAT_VERSION: u32 = 2;
/// The first line of `frames.csv` (without the version number).
pub(crate) const VERSION_COMMENT: &str = "# kinesight dataset format";
/// The fixed columns of `frames.csv`, before the joints `q1..qn`.
pub const FIXED_COLUMNS: [&str; 9] =
    ["index", "timestamp", "file", "cMo_tx", "cMo_ty", "cMo_tz", "cMo_tux", "cMo_tuy", "cMo_tuz"];

/// One frame of a dataset, as listed in `frames.csv` (or by an importer).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMeta {
    /// The frame's index in the recording (strictly increasing along the file; not necessarily
    /// contiguous).
    pub index: u64,
    /// When the frame was taken, seconds (any origin, non-decreasing), if known.
    pub timestamp: Option<f64>,
    /// The frame's file, relative to the dataset folder.
    pub file: PathBuf,
    /// Ground truth, if known: the pose vector `(tx, ty, tz, theta-u)` of `camera_from_target`
    /// (ViSP's `cMo`; metres and radians), the target being the scene's reference object.
    pub camera_from_target: Option<Vector6<f64>>,
    /// The robot's joint positions when the frame was taken, if known (radians or metres).
    pub joints: Option<Vec<f64>>,
    /// The joint velocities commanded at the frame, if recorded (format 2).
    pub command: Option<Vec<f64>>,
    /// Where the frame is described: the 1-based line of `frames.csv` (0 for importers).
    pub line: usize,
}

impl FrameMeta {
    /// The ground-truth `camera_from_target` as a pose, if known.
    pub fn camera_from_target_pose(&self) -> Option<kinesight_spatial::Pose> {
        self.camera_from_target.as_ref().map(kinesight_spatial::pose_from_vector)
    }
}

/// The header line of `frames.csv` for `joints` joint columns (and as many command columns
/// with `commands`), without the newline.
pub(crate) fn header(joints: usize, commands: bool) -> String {
    let mut h = FIXED_COLUMNS.join(",");
    for j in 1..=joints {
        let _ = write!(h, ",q{j}");
    }
    for j in (1..=joints).filter(|_| commands) {
        let _ = write!(h, ",qd_cmd{j}");
    }
    h
}

/// Writes a number so that `str::parse::<f64>` gives it back exactly (`{:?}` is Rust's shortest
/// round-trip form, switching to exponents for very large and very small magnitudes).
#[inline]
pub(crate) fn push_f64(out: &mut String, x: f64) {
    let _ = write!(out, "{x:?}");
}

/// Appends a `frames.csv` row (with its newline) to `out`: `row`'s values, `joint_count` joint
/// columns and, with `commands`, as many command columns.
pub(crate) fn push_row(
    out: &mut String,
    index: u64,
    file: &str,
    row: &crate::FrameRow<'_>,
    joint_count: usize,
    commands: bool,
) {
    let _ = write!(out, "{index},");
    if let Some(t) = row.timestamp {
        push_f64(out, t);
    }
    out.push(',');
    out.push_str(file);
    for k in 0..6 {
        out.push(',');
        if let Some(p) = &row.camera_from_target {
            push_f64(out, p[k]);
        }
    }
    let groups: &[Option<&[f64]>] =
        if commands { &[row.joints, row.command] } else { &[row.joints] };
    for group in groups {
        for k in 0..joint_count {
            out.push(',');
            if let Some(v) = group {
                push_f64(out, v[k]);
            }
        }
    }
    out.push('\n');
}

/// Checks a frame file name for `frames.csv`: relative, inside the dataset (no `..`), `/`
/// separators, and none of the characters the CSV reader does not unquote (`,` `"` newlines).
pub(crate) fn check_file_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("the file name is empty".into());
    }
    if let Some(c) = name.chars().find(|c| matches!(c, ',' | '"' | '\n' | '\r' | '\\')) {
        return Err(format!("file name {name:?} contains {c:?}, which the format does not allow"));
    }
    if name.trim() != name {
        return Err(format!("file name {name:?} has leading or trailing spaces"));
    }
    let path = Path::new(name);
    if !path.components().all(|c| matches!(c, Component::Normal(_) | Component::CurDir)) {
        return Err(format!(
            "file name {name:?} must be a relative path inside the dataset (no `/` at the start, \
             no `..`)"
        ));
    }
    Ok(())
}

/// Parses `frames.csv`: the joint count (from the header) and the frames. `Err((line, message))`
/// names the 1-based line.
pub(crate) fn parse_frames(text: &str) -> Result<(usize, Vec<FrameMeta>), (usize, String)> {
    let mut joints: Option<(usize, bool)> = None;
    let mut version = 1;
    let mut frames: Vec<FrameMeta> = Vec::new();
    let mut last_time: Option<(f64, usize)> = None;
    for (n, raw) in text.split('\n').enumerate() {
        let line_no = n + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        if line.trim().is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix('#') {
            if let Some(v) = check_version_comment(comment).map_err(|m| (line_no, m))? {
                version = v;
            }
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let Some((joint_count, commands)) = joints else {
            let (n, commands) = parse_header(&cells).map_err(|m| (line_no, m))?;
            if commands && version < 2 {
                return Err((line_no, "command columns `qd_cmd..` need format version 2".into()));
            }
            joints = Some((n, commands));
            continue;
        };
        let frame = parse_row(&cells, joint_count, commands, line_no).map_err(|m| (line_no, m))?;
        if let Some(prev) = frames.last()
            && frame.index <= prev.index
        {
            return Err((
                line_no,
                format!(
                    "column `index`: {} does not follow {} (line {}); indices must increase",
                    frame.index, prev.index, prev.line
                ),
            ));
        }
        if let Some(t) = frame.timestamp {
            if let Some((t0, l0)) = last_time
                && t < t0
            {
                return Err((
                    line_no,
                    format!("column `timestamp`: {t} is earlier than {t0} on line {l0}"),
                ));
            }
            last_time = Some((t, line_no));
        }
        frames.push(frame);
    }
    match joints {
        Some((j, _)) => Ok((j, frames)),
        None => Err((1, format!("no header line (`{}...`)", FIXED_COLUMNS.join(",")))),
    }
}

/// The version a comment gives, if it is the version comment.
fn check_version_comment(comment: &str) -> Result<Option<u32>, String> {
    let Some(rest) = comment.trim().strip_prefix(&VERSION_COMMENT[2..]) else {
        return Ok(None);
    };
    match rest.trim().parse::<u32>() {
        Ok(v @ 1..=FORMAT_VERSION) => Ok(Some(v)),
        Ok(v) => Err(format!(
            "format version {v}: this reader knows versions 1 to {FORMAT_VERSION} only"
        )),
        Err(_) => Err(format!("unreadable format version {:?}", rest.trim())),
    }
}

/// The joint count and whether the command columns follow the joints.
fn parse_header(cells: &[&str]) -> Result<(usize, bool), String> {
    for (k, expected) in FIXED_COLUMNS.iter().enumerate() {
        match cells.get(k).map(|c| c.trim()) {
            Some(c) if c == *expected => {}
            Some(c) => {
                return Err(format!("header column {}: expected `{expected}`, found `{c}`", k + 1));
            }
            None => return Err(format!("header: column `{expected}` is missing")),
        }
    }
    let rest = &cells[FIXED_COLUMNS.len()..];
    let joints = rest.iter().take_while(|c| !c.trim().starts_with("qd_cmd")).count();
    for (j, cell) in rest[..joints].iter().enumerate() {
        let expected = format!("q{}", j + 1);
        if cell.trim() != expected {
            return Err(format!(
                "header column {}: expected joint column `{expected}`, found `{}`",
                FIXED_COLUMNS.len() + j + 1,
                cell.trim()
            ));
        }
    }
    let commands = &rest[joints..];
    if !commands.is_empty() && commands.len() != joints {
        return Err(format!(
            "header: {} command columns for {joints} joints (give one per joint or none)",
            commands.len()
        ));
    }
    for (j, cell) in commands.iter().enumerate() {
        let expected = format!("qd_cmd{}", j + 1);
        if cell.trim() != expected {
            return Err(format!(
                "header column {}: expected command column `{expected}`, found `{}`",
                FIXED_COLUMNS.len() + joints + j + 1,
                cell.trim()
            ));
        }
    }
    Ok((joints, !commands.is_empty()))
}

fn parse_number(cell: &str, column: &str) -> Result<Option<f64>, String> {
    let cell = cell.trim();
    if cell.is_empty() {
        return Ok(None);
    }
    match cell.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(Some(x)),
        Ok(x) => Err(format!("column `{column}`: {x} is not finite")),
        Err(_) => Err(format!("column `{column}`: `{cell}` is not a number")),
    }
}

/// All of a group of cells or none: `Ok(None)` when all are empty.
fn parse_group(
    cells: &[&str],
    names: &dyn Fn(usize) -> String,
) -> Result<Option<Vec<f64>>, String> {
    let values = cells
        .iter()
        .enumerate()
        .map(|(k, c)| parse_number(c, &names(k)))
        .collect::<Result<Vec<_>, _>>()?;
    if values.iter().all(Option::is_none) {
        return Ok(None);
    }
    if let Some(k) = values.iter().position(Option::is_none) {
        return Err(format!(
            "column `{}` is empty while others of its group are set (give all or none)",
            names(k)
        ));
    }
    Ok(Some(values.into_iter().flatten().collect()))
}

fn parse_row(
    cells: &[&str],
    joints: usize,
    commands: bool,
    line: usize,
) -> Result<FrameMeta, String> {
    let expected = FIXED_COLUMNS.len() + if commands { 2 * joints } else { joints };
    if cells.len() != expected {
        return Err(format!("{} columns, the header has {expected}", cells.len()));
    }
    let index_cell = cells[0].trim();
    let index = index_cell
        .parse::<u64>()
        .map_err(|_| format!("column `index`: `{index_cell}` is not a non-negative integer"))?;
    let timestamp = parse_number(cells[1], "timestamp")?;
    let file = cells[2].trim();
    check_file_name(file).map_err(|m| format!("column `file`: {m}"))?;
    let pose = parse_group(&cells[3..9], &|k| FIXED_COLUMNS[3 + k].to_string())?
        .map(|v| Vector6::from_column_slice(&v));
    let command = match commands {
        true => parse_group(&cells[9 + joints..], &|k| format!("qd_cmd{}", k + 1))?,
        false => None,
    };
    let joints = parse_group(&cells[9..9 + joints], &|k| format!("q{}", k + 1))?;
    Ok(FrameMeta {
        index,
        timestamp,
        file: PathBuf::from(file),
        camera_from_target: pose,
        joints,
        command,
        line,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_exactly() {
        for x in [0.1, -0.0, 1e-300, 5e-324, 1.7976931348623157e308, 1.0 / 3.0, 123456789.125] {
            let mut s = String::new();
            push_f64(&mut s, x);
            let y: f64 = s.parse().unwrap();
            assert_eq!(x.to_bits(), y.to_bits(), "{s}");
        }
    }

    #[test]
    fn file_names() {
        assert!(check_file_name("frames/000001.png").is_ok());
        for bad in ["", "/abs.png", "../up.png", "a,b.png", " a.png", "a\\b.png", "x/../../y.png"] {
            assert!(check_file_name(bad).is_err(), "{bad:?}");
        }
    }
}
